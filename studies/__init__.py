"""femfib's studies: one folder per figure of the paper (and per cell-shape study).

Each folder `studies/<name>/` holds `<name>.py` (importable; `run(preset=...)` returns results
keyed by source, `main()` writes CSV and PNG to an output folder), `<name>.paper.toml` (the
paper's numbers), and scene/sweep files where useful. `studies/common.py` has the shared helpers.
"""
