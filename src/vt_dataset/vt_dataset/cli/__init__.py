"""``vt-dataset``: one module per verb (record, export, accept, stats, characterize, validate)."""
