"""Pictures of a run: the only part of femfib that imports matplotlib (lazily, Agg backend).

One figure style for every picture, drawn from what the output folder holds (the overview a run
draws is the one `femfib plot` draws from its folder), one module per kind:
:mod:`~femfib.tools.plots.overview` (the overview and a frame's map), :mod:`~femfib.tools.plots.series`
(the time series; lengths and curvature), :mod:`~femfib.tools.plots.line` (velocity along a line),
:mod:`~femfib.tools.plots.movie`, :mod:`~femfib.tools.plots.compare`, :mod:`~femfib.tools.plots.fit`,
:mod:`~femfib.tools.plots.mask`, :mod:`~femfib.tools.plots.trace` (traced fibers over their image); what
they share in :mod:`~femfib.tools.plots.style` (fonts, colours, colour limits),
:mod:`~femfib.tools.plots.frame` (one frame on an axis; 3D sections) and
:mod:`~femfib.tools.plots.view` (a run as the pictures see it). The folder's readers are
:mod:`femfib.io.folder`'s (re-exported here under their old names).

- the myosin map shows the field as stored: per cell (FD cells, FEM DG values); its colour range is
  one rule everywhere (:func:`~femfib.tools.plots.style.colour_limits`: up to a high area-weighted
  percentile, so that one element's peak does not hide the rest, the true maximum on the bar), fixed
  over a movie and shared by compare's two runs and by a 3D frame's two sections;
- flow arrows on one scale per run (the run's typical largest speed), with a scale key; none where the
  speed is below the solver's tolerance times that speed (solver noise), none outside the domain;
- one colour per fiber in every picture (by its place in the scene; an ablation's pieces keep it),
  :func:`fiber_colours` for one's own plots; the other lines black, grey and the flow's cyan;
- the time series on separate, labelled axes, lines that coincide drawn interleaved and labelled,
  the events marked, the saved rows marked where they are few;
- fonts a slide shows (the overview is 1920 × 1080 px); a run that failed says so in red.

May import: everything but the command line.
"""

from femfib.io.folder import frames, read_frame, read_series
from femfib.tools.plots.compare import compare_figure
from femfib.tools.plots.fit import fit_figure
from femfib.tools.plots.frame import draw_frame, draw_outline, is_3d, sections_3d
from femfib.tools.plots.line import velocity_along_line
from femfib.tools.plots.mask import mask_preview
from femfib.tools.plots.movie import movie, write_gif
from femfib.tools.plots.overview import myosin_map, overview, overview_from_folder
from femfib.tools.plots.series import curvature, lengths_and_curvature, panel_kinds
from femfib.tools.plots.style import (
    FIBER_COLOURS,
    ColourLimits,
    base_name,
    colour_limits,
    fiber_colours,
    pyplot,
    save_figure,
)
from femfib.tools.plots.trace import trace_preview

__all__ = [
    "overview",
    "overview_from_folder",
    "draw_frame",
    "draw_outline",
    "mask_preview",
    "trace_preview",
    "FIBER_COLOURS",
    "fiber_colours",
    "colour_limits",
    "ColourLimits",
    "myosin_map",
    "lengths_and_curvature",
    "velocity_along_line",
    "movie",
    "write_gif",
    "compare_figure",
    "fit_figure",
    "read_series",
    "read_frame",
    "frames",
    "is_3d",
    "sections_3d",
    "panel_kinds",
    "curvature",
    "base_name",
    "pyplot",
    "save_figure",
]
