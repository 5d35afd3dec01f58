"""Command-line tools of vt_runtime (one module per verb)."""
