site_name: cubestudy
site_description: >-
  FEM + DEM workbench for a concrete cube crushed between two steel platens
  (Yu, Tung & Weng 2008) and the diagnosis of its sim-to-real gap
docs_dir: docs
strict: true

theme:
  name: material
  font: false          # no web fonts: the site opens offline, as the reports do
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

# Broken links, missing pages and missing anchors are warnings, and --strict
# (also set above) turns every warning into a failed build.
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

markdown_extensions:
  - toc:
      permalink: true
  - admonition
  - tables
  - attr_list
  - def_list
  - pymdownx.superfences
  - pymdownx.details

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_if_no_docstring: false
            show_submodules: false
            filters: ["!^_"]
            members_order: source
            heading_level: 2
            merge_init_into_class: true
            separate_signature: true
            show_signature_annotations: false

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - User guide:
      - The elastic cube and platen conditions: fem.md
      - Damage past the peak: damage.md
      - Plastic limit loads: plasticity.md
      - The 2-D DEM: dem.md
      - The 3-D DEM kernels: dem3d.md
      - Crack events: events.md
      - Studies and calibration: studies.md
      - Lab data: lab.md
      - The sim-to-real diagnosis: diagnosis.md
      - The report: report.md
      - Command line: cli.md
      - Benchmarks: benchmarks.md
      - Design and import rules: design.md
  - Measured results:
      - measured/index.md
      - Blind twins: measured/twins.md
      - Real-data checks: measured/bam-checks.md
      - Benchmarks: measured/benchmarks.md
      - Fault-injection suite: measured/faults.md
  - API reference:
      - fem: reference/fem.md
      - dem: reference/dem.md
      - curves: reference/curves.md
      - compare.cli: reference/compare-cli.md
      - compare.lab: reference/compare-lab.md
      - compare.studies: reference/compare-studies.md
      - compare.gap: reference/compare-gap.md
      - reports: reference/reports.md
      - Shared modules: reference/shared.md
