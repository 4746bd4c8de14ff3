"""The units of a run's outputs, for a scene that gave quantities with units (``[units]``).

``series.csv`` stays in the model's (dimensionless) values, whatever the scene: that is the output
contract. Beside it, ``series_units.csv`` says for each column the unit it converts to and the factor
that converts it: value in `unit` = value in series.csv × `factor` (time × T, lengths × R, speeds ×
R/T, myosin × m0, the total myosin × m0 R^d, areas × R², counts × 1). The pictures read it to label
their axes in those units.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

from femfib.scene.data import Scene

__all__ = ["SERIES_UNITS", "column_dimension", "series_units", "series_units_csv", "read_series_units"]

SERIES_UNITS = "series_units.csv"

_BY_NAME = {
    "time": (0, 1, 0),
    "dt": (0, 1, 0),
    "max_speed": (1, -1, 0),
    "network_speed": (1, -1, 0),
    "fiber_speed": (1, -1, 0),
    "iterations": (0, 0, 0),
    "myosin_substeps": (0, 0, 0),
    "area": (2, 0, 0),
    "perimeter": (1, 0, 0),
    "centroid_x": (1, 0, 0),
    "centroid_y": (1, 0, 0),
}


def column_dimension(column: str, d: int = 2):
    """(length, time, force) exponents of a series column, or ("myosin", k): m0 · R^k."""
    if column.startswith("length:"):
        return (1, 0, 0)
    if column in ("max_bound_myosin", "max_free_myosin"):
        return ("myosin", 0)
    if column in ("total_myosin", "myosin_outflow"):  # ∫ (m + b) over the cell
        return ("myosin", d)
    return _BY_NAME.get(column)


def series_units(scene: Scene, columns) -> list[tuple[str, str, float]]:
    """(column, unit, factor) for each column of the series of a scene with units."""
    u = scene.units
    out = []
    for c in columns:
        dim = column_dimension(c, scene.dimension)
        if dim is None or dim == (0, 0, 0):
            out.append((c, "1", 1.0))
        elif dim[0] == "myosin":
            area, unit = u.factor((dim[1], 0, 0)) if dim[1] else (1.0, "")
            if "m0" in u.scales:
                m0 = u.scales["m0"]
                q = m0 * area
                text = f"{m0.units:~P}" + (f"·{unit}" if unit else "")
                out.append((c, text, float(q.magnitude)))
            else:  # no density scale: in units of m0
                out.append((c, "m0" + (f"·{unit}" if unit else ""), area))
        else:
            factor, unit = u.factor(dim)
            out.append((c, unit, factor))
    return out


def series_units_csv(scene: Scene, columns) -> str:
    """series_units.csv's text: a header, then (column, unit, factor) rows."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["column", "unit", "factor"])
    for c, unit, factor in series_units(scene, columns):
        w.writerow([c, unit, repr(factor)])
    return buf.getvalue()


def read_series_units(folder: str | Path) -> dict[str, tuple[str, float]]:
    """column → (unit, factor) of an output folder's series_units.csv ({} when it has none)."""
    p = Path(folder) / SERIES_UNITS
    if not p.exists():
        return {}
    with open(p, newline="") as f:
        return {r["column"]: (r["unit"], float(r["factor"])) for r in csv.DictReader(f)}
