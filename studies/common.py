"""Helpers shared by the studies: presets, paper numbers, output folders, CSV."""

from __future__ import annotations

import argparse
import csv
import tomllib
from pathlib import Path

STUDIES = Path(__file__).resolve().parent


def paper_numbers(study_file: str | Path) -> dict:
    """The `<name>.paper.toml` beside a study script."""
    p = Path(study_file)
    return tomllib.loads(p.with_suffix(".paper.toml").read_text())


def output_dir(study_file: str | Path, out: str | Path | None, preset: str) -> Path:
    """`out` if given, else studies/<name>/output/<preset>; created."""
    p = Path(study_file)
    d = Path(out) if out is not None else p.parent / "output" / preset
    d.mkdir(parents=True, exist_ok=True)
    return d


def write_csv(path: Path, rows: list[dict]):
    if not rows:
        return
    cols = list(rows[0])
    for r in rows[1:]:
        cols += [c for c in r if c not in cols]
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        w.writerows(rows)
    tmp.replace(path)


def cli(description: str, presets=("coarse", "paper")):
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--preset", choices=presets, default=presets[0])
    ap.add_argument("--method", choices=("fd", "fem"), default="fd")
    ap.add_argument("--out", default=None, help="output folder (default: studies/<name>/output/<preset>)")
    return ap


def fd_study_main(study_file, doc: str, presets, run, write, summary, argv=None):
    """The command line of a finite-difference network study: run a preset, write, summarise."""
    args = cli(doc.splitlines()[0], presets=tuple(presets)).parse_args(argv)
    if args.method != "fd":
        raise SystemExit("only the finite-difference solver is wired into this study so far (--method fd)")
    results = run(args.preset)
    out = output_dir(study_file, args.out, args.preset)
    write(results, out)
    print(summary(results))
    print(f"wrote {out}")
    return results


def public(row: dict) -> dict:
    """A result row without its private (underscore) entries: arrays kept for plots, not CSVs."""
    return {k: v for k, v in row.items() if not k.startswith("_")}
