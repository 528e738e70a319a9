"""The report package: one HTML shell (``html``) for every page the workbench writes: the main report of a results
folder, the diagnosis page and the twins page. Pages are written into the user's output folder, never into the
repository."""
