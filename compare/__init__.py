"""The workbench around the engines: the command line (``cli``), lab records (``lab``), the studies that run
fem and dem (``studies``), the sim-to-real diagnosis (``gap``), the execution layer (``runs``) and the ledger of
the paper's numbers (``paper``). The import rules between them: docs/design.md and .importlinter."""
