"""Command line: `femfib run [SCENE] [--out DIR]`, `femfib check SCENE`, `femfib validate SCENE`, `femfib schema`,
`femfib scenes`, `femfib plot DIR`, `femfib mask IMAGE --out PREVIEW.png`, `femfib trace IMAGE --out FIBERS.toml`."""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from pathlib import Path

from femfib import __version__
from femfib.io.output import OutputError, resolved_toml
from femfib.model import load_scene
from femfib.scene.checks import SceneError
from femfib.stepping.stepper import SimulationError
from femfib.tools.sweep import SweepError


def _scene_source(name: str | None) -> tuple[Path, str]:
    """(scene file, stem) for a scene argument: a TOML file, or a built-in scene's name (also when a
    folder of that name, such as an earlier `--out NAME`, is in the way). SceneError with one line,
    and the built-in scenes whose names are like it, when neither."""
    import difflib

    from femfib.io.run import builtin_scenes

    builtins = builtin_scenes()
    if name is None:
        return builtins["default"], "default"
    p = Path(name)
    if name in builtins and not p.is_file():
        return builtins[name], name
    if p.is_dir():
        inner = p / "scene.toml"
        hint = f"; the scene of the run in it is {inner}" if inner.is_file() else ""
        raise SceneError(f"'{name}' is a folder, not a scene file{hint}")
    if not p.exists():
        like = [n for n in builtins if n.startswith(name) or name.startswith(n)]
        like += [n for n in difflib.get_close_matches(name, list(builtins), n=3, cutoff=0.6) if n not in like]
        hint = (
            f"; built-in scenes with a name like it: {', '.join(like)}"
            if like
            else " and no built-in scene has that name (`femfib scenes` lists them)"
        )
        raise SceneError(f"scene file '{name}' does not exist{hint}")
    return p, p.stem


def _resolve_scene(name: str | None):
    src, stem = _scene_source(name)
    return load_scene(src), stem


def _cmd_run(args) -> int:
    from femfib.io.run import simulate

    scene, stem = _resolve_scene(args.scene)
    out = Path(args.out) if args.out else Path("femfib-output") / stem
    steps = (
        f"adaptive steps to t = {scene.time.end:g}"
        if scene.time.adaptive is not None
        else f"{scene.time.n_steps} steps"
    )
    print(
        f"femfib: running scene '{scene.name}' ({scene.solver.method}, {steps}, "
        f"physics: {', '.join(k for k, v in scene.physics.items() if v)})",
        flush=True,
    )
    try:
        run = simulate(
            scene,
            out=out,
            progress=None if not args.quiet else False,
            overwrite=args.overwrite,
            log=lambda line: print(line, file=sys.stderr, flush=True),
            checkpoint_seconds=args.checkpoint_every,
            keep_checkpoint=args.keep_checkpoint,
            verbose=args.verbose,
        )
    except SimulationError as e:
        print(f"femfib: run stopped: {e}", file=sys.stderr)
        if not args.no_plot and (out / "series.csv").exists():
            _picture(out, "picture of the last good state (marked failed)")
        print(f"femfib: everything saved up to the last good state is in {out.resolve()}", file=sys.stderr)
        return 3
    except KeyboardInterrupt as e:
        print(f"femfib: run interrupted ({e or 'SIGINT'}); continue it with: femfib restart {out}", file=sys.stderr)
        return 130
    print(
        f"femfib: {run.status} at t = {run.series['time'][-1]:g} in {run.wall_time:.1f} s; {_final_values(run.series)}"
    )
    if not args.no_plot:
        _picture(out, "picture of the final state")
    print(f"femfib: output written to {out.resolve()}")
    return 0


def _final_values(series: dict) -> str:
    """The last row's max speed and the lengths of the fibers that exist at the end (a cut fiber's
    pieces, not the fiber itself, whose column is empty from the cut on)."""
    import math

    last = {k: float(v[-1]) for k, v in series.items() if len(v)}
    parts = [f"max speed {last['max_speed']:.4g}"] if math.isfinite(last.get("max_speed", math.nan)) else []
    parts += [f"{k} {v:.4g}" for k, v in last.items() if k.startswith("length:") and math.isfinite(v)]
    return "; ".join(parts)


def _picture(folder: Path, what: str) -> None:
    """overview.png of an output folder (the same picture `femfib plot` draws); a picture is a
    convenience: a failure to draw it is one line, never the end of a run."""
    try:
        from femfib.tools.plots import overview_from_folder

        png = overview_from_folder(folder)
        print(f"femfib: {what}: {png.resolve()}")
    except Exception as e:  # noqa: BLE001
        print(f"femfib: (no overview picture: {type(e).__name__}: {e})", file=sys.stderr)


def _cmd_check(args) -> int:
    from femfib.validate import check_scene

    scene, _ = _resolve_scene(args.scene)
    findings = check_scene(scene)  # what `femfib validate` finds beyond load_scene's errors
    for f in findings:
        print(f"{args.scene}: {f}", file=sys.stderr)
    if any(f.level == "error" for f in findings):
        return 2
    sys.stdout.write(resolved_toml(scene, versions=False))
    return 0


def _cmd_scenes(args) -> int:
    from femfib.io.run import builtin_scenes

    for name, path in sorted(builtin_scenes().items()):
        first = next((ln.lstrip("# ").strip() for ln in path.read_text().splitlines() if ln.startswith("#")), "")
        print(f"{name:22s} {first}")
    return 0


def _cmd_plot(args) -> int:
    from femfib.tools import plots

    folder = Path(args.folder)
    if not (folder / "series.csv").exists():
        raise FileNotFoundError(f"'{folder}' is not a femfib output folder (no series.csv)")
    n = len(plots.frames(folder))
    if n and not -n <= args.frame < n:
        raise FileNotFoundError(
            f"'{folder}' has no frame {args.frame}: it saved {n} frames (0 to {n - 1}; -1 is the last)"
        )
    kinds = ["overview", "myosin", "lengths", "line"] if args.kind == "all" else [args.kind]
    line = args.line
    if line is not None and len(line) not in (4, 6):
        raise FileNotFoundError(f"--line takes X0 Y0 X1 Y1 (a 3D run's: X0 Y0 Z0 X1 Y1 Z1), got {len(line)} numbers")
    for kind in kinds:
        try:
            if kind == "overview":
                png = plots.overview_from_folder(folder, frame=args.frame)
            elif kind == "myosin":
                png = plots.myosin_map(folder, frame=args.frame)
            elif kind == "lengths":
                png = plots.lengths_and_curvature(folder)
            else:
                ends = (line[: len(line) // 2], line[len(line) // 2 :]) if line else (None, None)
                png = plots.velocity_along_line(folder, *ends, frame=args.frame)
        except (ValueError, IndexError, FileNotFoundError) as e:
            if args.kind != "all":
                raise FileNotFoundError(f"cannot draw '{kind}' for {folder}: {e}") from None
            print(f"femfib: no '{kind}' picture for {folder}: {e}", file=sys.stderr)
            continue
        print(f"femfib: wrote {png.resolve()}")
    return 0


def _cmd_mask(args) -> int:
    from femfib.geometry.mask import outline_points, read_mask_image, trace_mask
    from femfib.scene.data import Domain
    from femfib.tools.plots import mask_preview

    dom = Domain(
        shape="mask",
        file=str(Path(args.image).resolve()),
        pixel_size=args.pixel_size,
        origin=tuple(args.origin),
        threshold=args.threshold,
        invert=args.invert,
    )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        t = trace_mask(dom)
        pts = outline_points(dom, args.mesh_size, warn=False)
    for text in dict.fromkeys(str(w.message) for w in caught):  # tracing and resampling warn alike: once
        print(f"femfib: warning: {text}", file=sys.stderr)
    img = read_mask_image(dom.file)
    H, W = img.shape
    s, (x0, y0) = dom.pixel_size, dom.origin
    out = Path(args.out) if args.out else Path(args.image).with_suffix(".outline.png")
    from femfib.geometry.outline import signed_area

    area = signed_area(pts)
    spacing = args.mesh_size if args.mesh_size is not None else 4 * s
    mask_preview(
        img,
        t.outline,
        pts,
        out,
        (x0, x0 + s * W, y0, y0 + s * H),
        title=f"{Path(args.image).name}: {W}×{H} px, pixel {s:g}; outline area {area:.4g}",
    )
    print(
        f"femfib: traced {Path(args.image).name}: {t.n_regions} region(s), {t.n_holes} hole(s) in the cell, "
        f"{'touches' if t.touches_border else 'clear of'} the border; outline area {area:.6g}, "
        f"{len(pts)} points at spacing {spacing:g}"
    )
    import json

    # a scene file reads `file` relative to itself: the image's path as seen from the folder the
    # scene goes in (--scene-dir), absolute without one
    image = Path(args.image).resolve()
    file = os.path.relpath(image, Path(args.scene_dir).resolve()) if args.scene_dir else str(image)
    where = f"a scene file in {args.scene_dir}" if args.scene_dir else "a scene file anywhere"
    print(
        f"femfib: as the domain of {where}:\n"
        f'[domain]\nshape = "mask"\nfile = {json.dumps(file, ensure_ascii=False)}\npixel_size = {s!r}\n'
        f"origin = [{x0!r}, {y0!r}]\nthreshold = {dom.threshold!r}\ninvert = {'true' if dom.invert else 'false'}"
    )
    print(f"femfib: wrote {out.resolve()}")
    return 0


def _cmd_trace(args) -> int:
    import numpy as np

    from femfib.io.files import atomic_write
    from femfib.scene.toml import to_toml
    from femfib.tools.plots import trace_preview
    from femfib.tools.trace_scene import trace_image

    out = Path(args.out)
    if out.suffix != ".toml":
        raise FileNotFoundError(f"--out '{out}' is a scene file: give it the suffix .toml")
    if not out.parent.is_dir():
        raise FileNotFoundError(f"--out '{out}': the folder '{out.parent}' does not exist")
    if args.pixel_size <= 0:
        raise FileNotFoundError(f"--pixel-size must be > 0, got {args.pixel_size}")
    try:
        traced = trace_image(
            args.image,
            args.pixel_size,
            tuple(args.origin),
            min_length=args.min_length,
            mask=args.mask,
            scene_dir=out.parent,
            width=args.width,
            threshold=args.threshold,
            filter=args.filter,
        )
    except (ValueError, SceneError) as e:  # an unreadable image or mask: about the file, not a scene
        raise FileNotFoundError(str(e)) from None
    tr, s = traced.trace, args.pixel_size
    what = "a scene (the mask's domain, a network, the fibers inside)" if args.mask else "[[fiber]] tables"
    head = [
        f"# fibers traced in {Path(args.image).name} by femfib trace: pixel size {s:g}, origin "
        f"[{args.origin[0]:g}, {args.origin[1]:g}], width {args.width:g} px, {args.filter} filter",
        "# (pixel (r, c) of an H-row image at (x0 + s (c + 0.5), y0 + s (H - r - 0.5)), as a mask domain maps it)",
    ]
    if not args.mask:
        head.append("# paste the [[fiber]] tables into a scene, or give the fibers their KE, Fs, ... here")
    atomic_write(out, ("\n".join(head) + "\n" + to_toml(traced.data)).encode())
    png = out.with_suffix(".png")
    lengths = [float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1))) for p in traced.fibers.values()]
    trace_preview(
        traced.image,
        traced.fibers,
        png,
        traced.extent,
        outline=traced.outline,
        title=f"{Path(args.image).name}: {len(lengths)} fibers traced",
    )
    longest = f"; longest {max(lengths):.4g}, shortest {min(lengths):.4g}" if lengths else ""
    print(
        f"femfib: traced {Path(args.image).name}: {len(lengths)} fibers{longest} (scene units), "
        f"{tr.n_junctions} junctions in the skeleton"
    )
    if not lengths:
        print(
            "femfib: warning: no fiber found: lower --threshold, or set --width to the fibers' width in pixels",
            file=sys.stderr,
        )
    print(f"femfib: wrote {what} to {out.resolve()}; picture {png.resolve()}")
    return 0


# ----------------------------------------------------------------------------- validate, sweep


def _cmd_validate(args) -> int:
    from femfib.validate import validate

    try:
        src, _ = _scene_source(args.scene)
    except SceneError as e:
        print(f"{args.scene}: error: {e}", file=sys.stderr)
        return 2
    where = f"{src}: "
    args.warning_prefix = (where, sys.stdout)  # warnings while reading the scene: validate's lines
    _, findings = validate(Path(src), estimate=True)
    for f in findings:
        print(where + str(f), file=sys.stderr if f.level == "error" else sys.stdout)
    return 2 if any(f.level == "error" for f in findings) else 0


def _cmd_schema(args) -> int:
    import json

    from femfib.scene.schema import json_schema

    sys.stdout.write(json.dumps(json_schema(), indent=2) + "\n")
    return 0


def _cmd_sweep(args) -> int:
    from femfib.tools.sweep import run_sweep

    if args.workers is not None and args.scheduler:
        print("femfib: give --workers or --scheduler, not both", file=sys.stderr)
        return 2
    rows = run_sweep(
        args.sweep,
        args.out,
        workers=args.workers or 2,
        scheduler=args.scheduler,
        progress=None if not args.quiet else False,
        check=True,  # a point validate refuses stops the sweep before any point runs
    )
    failed = [r for r in rows if r["status"] not in ("completed", "steady")]
    print(
        f"femfib: {len(rows)} points, {len(rows) - len(failed)} finished, {len(failed)} failed; "
        f"summary in {(Path(args.out) / 'summary.csv').resolve()}"
    )
    for r in failed:
        print(f"femfib: {r['point']} {r['status']}: {r.get('error', '')}", file=sys.stderr)
    return 0 if not failed else 4


def _cmd_movie(args) -> int:
    from femfib.tools.plots import movie

    folder = Path(args.folder)
    if not (folder / "series.csv").exists():
        raise FileNotFoundError(f"'{folder}' is not a femfib output folder (no series.csv)")
    out = movie(
        folder,
        Path(args.out) if args.out else None,
        gif=args.gif,
        fps=args.fps,
        log=lambda line: print(line, file=sys.stderr),
    )
    print(f"femfib: wrote {out.resolve()}")
    return 0


def _cmd_compare(args) -> int:
    from femfib.tools.compare import compare, table_text

    scene, stem = _resolve_scene(args.scene)
    out = Path(args.out) if args.out else Path("femfib-output") / f"{stem}-compare"
    print(f"femfib: running '{scene.name}' with FEM and with FD", flush=True)
    try:
        rows, png = compare(
            scene,
            out,
            progress=None if not args.quiet else False,
            overwrite=args.overwrite,
            log=lambda line: print(line, file=sys.stderr),
            verbose=args.verbose,
        )
    except SimulationError as e:
        print(f"femfib: a run of the comparison stopped: {e}", file=sys.stderr)
        return 3
    print(table_text(rows))
    print(f"femfib: figure {png.resolve()}; table {(out / 'differences.csv').resolve()}")
    return 0


def _cmd_restart(args) -> int:
    from femfib.io.run import NothingToDo, restart

    folder = Path(args.folder)
    try:
        run = restart(
            folder,
            progress=None if not args.quiet else False,
            log=lambda line: print(line, file=sys.stderr, flush=True),
            checkpoint_seconds=args.checkpoint_every,
            keep_checkpoint=args.keep_checkpoint,
            verbose=args.verbose,
        )
    except NothingToDo as e:
        print(f"femfib: {e}")
        return 0
    except SimulationError as e:
        print(f"femfib: run stopped: {e}", file=sys.stderr)
        if not args.no_plot:
            _picture(folder, "picture of the last good state (marked failed)")
        return 3
    except KeyboardInterrupt as e:
        print(f"femfib: run interrupted ({e or 'SIGINT'}); continue it with: femfib restart {folder}", file=sys.stderr)
        return 130
    last = {k: float(v[-1]) for k, v in run.series.items()}
    if not args.no_plot:
        _picture(folder, "picture of the final state")
    print(
        f"femfib: {run.status} at t = {last['time']:g}; wall time {run.wall_time:.1f} s in all; "
        f"output in {folder.resolve()}"
    )
    return 0


VERBOSE_HELP = (
    "what the automatic choices (coupling, stiff forces) chose with the estimates behind them, "
    "as the run's scene.toml records them (default: in words, each decision once)"
)

_EPILOG = {
    "restart": "example:\n  femfib run long.toml --out long     # Ctrl-C, SIGTERM, or even SIGKILL ...\n"
    "  femfib restart long                 # ... continues from long/restart.npz\n\n"
    "The series and frames saved after the checkpoint are recomputed: the folder ends as an\n"
    "uninterrupted run's would. restart.npz is data (nothing in it runs code); a folder holding\n"
    "only an older femfib's checkpoint.pkl is refused without opening it.",
    "run": "examples:\n  femfib run                                  # the built-in default scene\n"
    "  femfib run my_scene.toml --out results      # writes results/series.csv, fields.pvd, ...\n\n"
    "The scene is validated first. Rerunning into the same folder replaces that run; a folder\n"
    "holding another scene's run needs --overwrite. Ctrl-C (or SIGTERM) saves a checkpoint:\n"
    "continue with `femfib restart DIR`.",
    "check": "example:\n  femfib check my_scene.toml > resolved.toml   # every default filled in",
    "scenes": "example:\n  femfib scenes && femfib run default",
    "plot": "examples:\n  femfib plot femfib-output/default                 # overview.png (as before)\n"
    "  femfib plot femfib-output/default --kind myosin   # myosin map, flow arrows, fibers, outline\n"
    "  femfib plot femfib-output/default --kind lengths  # L(t) and largest curvature of each fiber\n"
    "  femfib plot femfib-output/default --kind line --line 0 0.5 1 0.5   # velocity along a line\n"
    "  femfib plot femfib-output/spread-cell --kind line --line 0.1 0.5 0.01 0.9 0.5 0.01   # in 3D\n"
    "  femfib plot femfib-output/default --kind all",
    "movie": "examples:\n  femfib movie femfib-output/default          # movie.mp4 (imageio-ffmpeg)\n"
    "  femfib movie femfib-output/default --gif    # movie.gif\n\n"
    "A GIF is written instead when no MP4 encoder works.",
    "compare": "example:\n"
    "  femfib compare my_scene.toml --out cmp    # cmp/fem, cmp/fd, cmp/compare.png, cmp/differences.csv\n\n"
    "The scene must be a rectangle (the finite-difference solver's domain); the FEM run uses\n"
    "solver.mesh_size and solver.order, the FD run solver.grid.",
    "mask": "examples:\n  femfib mask cell.png --pixel-size 0.004          # cell.outline.png beside the image\n"
    "  femfib mask cell.tif --pixel-size 0.1 --invert --out preview.png   # dark cell on a light field\n"
    '  femfib mask data/cell.png --pixel-size 0.004 --scene-dir scenes   # file = "../data/cell.png"\n\n'
    "Prints the traced regions and holes and the [domain] table to paste into a scene; the\n"
    "preview shows the traced outline (sub-pixel) and the smoothed one the mesh goes through.\n"
    "A scene file reads `file` relative to its own folder: the table's `file` is the image's\n"
    "absolute path, or its path relative to --scene-dir, so that it works where the table goes.",
    "trace": "examples:\n  femfib trace actin.png --pixel-size 0.1 --out fibers.toml            # [[fiber]] tables\n"
    "  femfib trace actin.tif --pixel-size 0.1 --mask cell.png --out cell.toml   # a whole scene\n\n"
    "Finds bright line-like fibers (a ridge filter at the fibers' --width, a skeleton whose junctions\n"
    "split fibers, pairing the branches that continue each other straight), smooths and resamples\n"
    "them and writes them in scene coordinates, pixels mapped as a mask domain maps them; also\n"
    "FILE.png, the fibers over the image. With --mask (a mask of the same image): the mask's domain,\n"
    "a network, and the fibers inside the cell.",
    "validate": "example:\n  femfib validate my_scene.toml    # a line per error, warning or note; exit 2 on error\n\n"
    "Prints one line per finding (file, level, key, reason): every error of the scene at once,\n"
    "its warnings, and, where fibers with a viscous or myosin force sit in a network under\n"
    "coupling = auto or fpi, a note with the coupling estimate at t = 0 (what auto will choose,\n"
    "or whether FPI converges). A scene with no finding prints nothing. Exit status 2 when there\n"
    "is an error, 0 otherwise (warnings and notes included).",
    "schema": "example:\n  femfib schema > femfib-scene.schema.json   # for an editor's TOML/JSON schema support\n\n"
    "The JSON Schema (draft 2020-12) of a scene file: every key by its TOML name, with its type,\n"
    "bounds, default and a one-line description.",
    "sweep": "example:\n  femfib sweep studies/fig3a_myosin_sweep/coarse_top.toml --out sweep-out --workers 2\n"
    "  femfib sweep my_sweep.toml --out sweep-out --scheduler tcp://10.0.0.5:8786\n\n"
    "Each point runs in DIR/point_NNNN; DIR/summary.csv has one row per point. A rerun skips\n"
    "the points already finished.",
}


# ----------------------------------------------------------------------------- fit

_FIT_EPILOG = (
    "example:\n"
    "  femfib fit studies/ablation_inference/passive_recoil.toml studies/ablation_inference/passive_recoil.csv \\\n"
    "      --fit KE,Fs --out fit-out\n"
    "  femfib fit cell.toml recoil.csv --fit fiber.left.KE,xi --bounds KE=0.01:10 --scheduler tcp://host:8786\n\n"
    "DATA.csv: a 'time' column (from the first cut unless --absolute-time) and columns named like\n"
    "series.csv's (length:<piece>) or node positions x:<fiber>:<node>, y:<fiber>:<node> (negative\n"
    "nodes count from the end: x:left.0:-1 is a cut end); optional sigma:<column>. The scene's values\n"
    "of the fitted keys are the starting values. Writes DIR/fit.toml, fit.csv, fit.png."
)


def _cmd_fit(args) -> int:
    from femfib.tools.fit import FitError, fit, parse_bounds
    from femfib.tools.fit_report import summary_text, write_fit

    if args.workers is not None and args.scheduler:
        print("femfib: give --workers or --scheduler, not both", file=sys.stderr)
        return 2
    where = f"{args.data}: "
    try:
        scene, _ = _resolve_scene(args.scene)
        result = fit(
            scene,
            args.data,
            args.fit,
            bounds=parse_bounds(args.bounds),
            absolute_time=args.absolute_time,
            workers=args.workers or 2,
            scheduler=args.scheduler,
            progress=None if not args.quiet else False,
            rel_step=args.step,
            max_runs=args.max_runs,
            profile=args.profile,
            log=lambda line: print(line, file=sys.stderr, flush=True),
        )
    except FitError as e:
        msg = str(e)
        print(f"femfib fit: {msg if msg.startswith(args.data) else where + msg}", file=sys.stderr)
        return 2
    path = write_fit(result, args.out)
    print(summary_text(result))
    print(f"femfib: wrote {path.resolve()}, fit.csv, fit.png")
    return 0


def _add_fit_parser(sub) -> None:
    f = sub.add_parser(
        "fit",
        help="fit scene parameters to measured recoil data (network-corrected)",
        epilog=_FIT_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    f.add_argument("scene", help="scene TOML file (everything known, the ablation, starting values)")
    f.add_argument("data", help="DATA.csv: time, length:<piece> or x:/y:<fiber>:<node>, optional sigma:<column>")
    f.add_argument(
        "--fit",
        required=True,
        metavar="NAMES",
        help="comma-separated keys to fit: short names (KE, xi, Fs) or paths (fiber.left.KE, network.mu)",
    )
    f.add_argument("--out", required=True, help="output folder (fit.toml, fit.csv, fit.png)")
    f.add_argument(
        "--bounds",
        action="append",
        metavar="NAME=LO:HI",
        help="bounds of a fitted parameter, e.g. KE=0.01:10 (repeat or comma-separate)",
    )
    f.add_argument("--absolute-time", action="store_true", help="data times are the run's times, not from the cut")
    f.add_argument("--profile", action="store_true", help="also profile-likelihood 95 %% intervals (more runs)")
    f.add_argument("--workers", type=int, help="local worker processes (default 2)")
    f.add_argument("--scheduler", help="address of a running dask scheduler, e.g. tcp://host:8786")
    f.add_argument("--step", type=float, default=5e-3, help="relative forward-difference step (default 5e-3)")
    f.add_argument("--max-runs", type=int, default=200, help="cap on the optimiser's forward runs (default 200)")
    f.add_argument("--quiet", action="store_true", help="no progress bar")
    f.set_defaults(func=_cmd_fit)


def _add_origin(parser) -> None:
    """--origin X0 Y0: where an image's lower-left corner is in scene coordinates (mask, trace)."""
    parser.add_argument(
        "--origin",
        type=float,
        nargs=2,
        default=(0.0, 0.0),
        metavar=("X0", "Y0"),
        help="scene coordinates of the image's lower-left corner (default 0 0)",
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="femfib", description="Contractile stress fibers in bulk actomyosin networks.")
    ap.add_argument("--version", action="version", version=f"femfib {__version__}")
    sub = ap.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run a scene (default: the built-in default scene)")
    r.add_argument("scene", nargs="?", help="scene TOML file or built-in scene name (see `femfib scenes`)")
    r.add_argument("--out", help="output folder (default: femfib-output/<scene>)")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.add_argument("--verbose", action="store_true", help=VERBOSE_HELP)
    r.add_argument("--no-plot", action="store_true", help="do not draw overview.png")
    r.add_argument("--overwrite", action="store_true", help="replace a folder holding another scene's run")
    r.add_argument(
        "--keep-checkpoint",
        action="store_true",
        help="keep restart.npz when the run completes (by default it is removed: nothing is left to continue)",
    )
    r.add_argument(
        "--checkpoint-every",
        type=float,
        default=30.0,
        metavar="SECONDS",
        help="wall time between checkpoints (default 30)",
    )
    r.set_defaults(func=_cmd_run)
    c = sub.add_parser("check", help="validate a scene and print it with every default filled in")
    c.add_argument("scene")
    c.set_defaults(func=_cmd_check)
    s = sub.add_parser("scenes", help="list the built-in scenes")
    s.set_defaults(func=_cmd_scenes)
    p = sub.add_parser(
        "plot",
        help="draw overview.png (or another figure kind) of an output folder",
        epilog=_EPILOG["plot"],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("folder")
    p.add_argument(
        "--kind",
        choices=("overview", "myosin", "lengths", "line", "all"),
        default="overview",
        help="overview (default), myosin map, fiber lengths and curvature, velocity along a line, or all",
    )
    p.add_argument("--frame", type=int, default=-1, help="saved frame to draw (default: the last)")
    p.add_argument(
        "--line",
        type=float,
        nargs="+",
        metavar="X",
        help="the segment for --kind line: X0 Y0 X1 Y1, a 3D run's X0 Y0 Z0 X1 Y1 Z1 (default: the "
        "horizontal mid-line, in 3D at the fibers' height)",
    )
    p.set_defaults(func=_cmd_plot)
    mk = sub.add_parser("mask", help="trace a microscopy mask's outline and draw it over the image")
    mk.add_argument("image", help="PNG or TIFF mask (grey or colour, 8 or 16 bit)")
    mk.add_argument("--pixel-size", type=float, default=1.0, help="side of a pixel in scene units (default 1)")
    _add_origin(mk)
    mk.add_argument("--threshold", type=float, default=0.5, help="foreground: value > threshold (default 0.5)")
    mk.add_argument("--invert", action="store_true", help="foreground: value < threshold")
    mk.add_argument(
        "--mesh-size", type=float, default=None, help="spacing of the meshed outline's points (default: 4 pixels)"
    )
    mk.add_argument("--out", help="preview PNG (default: IMAGE.outline.png)")
    mk.add_argument(
        "--scene-dir",
        metavar="DIR",
        help="the folder of the scene file the printed [domain] table goes in: its `file` is then the "
        "image's path relative to DIR (a scene file reads paths relative to itself); default: absolute",
    )
    mk.set_defaults(func=_cmd_mask)
    tc = sub.add_parser("trace", help="trace the stress fibers of an actin image into [[fiber]] tables (or a scene)")
    tc.add_argument("image", help="PNG or TIFF image, bright fibers on a darker background")
    tc.add_argument("--pixel-size", type=float, required=True, help="side of a pixel in scene units")
    _add_origin(tc)
    tc.add_argument("--min-length", type=float, help="shortest fiber kept, in scene units (default: 10 pixels)")
    tc.add_argument("--mask", help="a mask of the cell (same size): write a whole scene with the mask's domain")
    tc.add_argument("--width", type=float, default=3.0, help="the fibers' width in pixels (default 3)")
    tc.add_argument(
        "--threshold", type=float, default=1.0, help="foreground: ridge response above this many noise levels"
    )
    tc.add_argument("--filter", choices=("sato", "meijering", "frangi"), default="sato", help="the ridge filter")
    tc.add_argument("--out", required=True, help="the scene file to write (FILE.toml; the picture goes to FILE.png)")
    tc.set_defaults(func=_cmd_trace)
    raw = argparse.RawDescriptionHelpFormatter
    v = sub.add_parser(
        "validate",
        help="check a scene: errors, warnings and the coupling note, one line each (exit 2 on error)",
        epilog=_EPILOG["validate"],
        formatter_class=raw,
    )
    v.add_argument("scene", help="scene TOML file or built-in scene name")
    v.set_defaults(func=_cmd_validate)
    sc = sub.add_parser(
        "schema",
        help="print the JSON Schema of a scene file (every key, its type, bounds, default, description)",
        epilog=_EPILOG["schema"],
        formatter_class=raw,
    )
    sc.set_defaults(func=_cmd_schema)
    w = sub.add_parser(
        "sweep",
        help="run every point of a sweep file on dask; DIR/summary.csv",
        epilog=_EPILOG["sweep"],
        formatter_class=raw,
    )
    w.add_argument("sweep", help="sweep TOML file (base, combine, [[vary]] key/values)")
    w.add_argument("--out", required=True, help="output folder (one subfolder per point)")
    w.add_argument("--workers", type=int, help="local worker processes (default 2)")
    w.add_argument("--scheduler", help="address of a running dask scheduler, e.g. tcp://host:8786")
    w.add_argument("--quiet", action="store_true", help="no progress bar")
    w.set_defaults(func=_cmd_sweep)
    mv = sub.add_parser(
        "movie", help="every saved frame as movie.mp4 (or .gif)", epilog=_EPILOG["movie"], formatter_class=raw
    )
    mv.add_argument("folder")
    mv.add_argument("--gif", action="store_true", help="write a GIF instead of an MP4")
    mv.add_argument("--fps", type=int, default=10, help="frames per second (default 10)")
    mv.add_argument("--out", help="movie file (default: FOLDER/movie.mp4 or movie.gif)")
    mv.set_defaults(func=_cmd_movie)
    cp = sub.add_parser(
        "compare",
        help="run a scene with FEM and with FD; a figure and a table of differences",
        epilog=_EPILOG["compare"],
        formatter_class=raw,
    )
    cp.add_argument("scene", help="scene TOML file or built-in scene name")
    cp.add_argument("--out", help="output folder (default: femfib-output/<scene>-compare)")
    cp.add_argument("--overwrite", action="store_true", help="replace a folder holding another scene's runs")
    cp.add_argument("--quiet", action="store_true", help="no progress bar")
    cp.add_argument("--verbose", action="store_true", help=VERBOSE_HELP)
    cp.set_defaults(func=_cmd_compare)
    rs = sub.add_parser("restart", help="continue an interrupted or killed run from its checkpoint")
    rs.add_argument("folder", help="the run's output folder")
    rs.add_argument("--quiet", action="store_true", help="no progress bar")
    rs.add_argument("--verbose", action="store_true", help=VERBOSE_HELP)
    rs.add_argument("--no-plot", action="store_true", help="do not draw overview.png")
    rs.add_argument("--keep-checkpoint", action="store_true", help="keep restart.npz when the run completes")
    rs.add_argument(
        "--checkpoint-every",
        type=float,
        default=30.0,
        metavar="SECONDS",
        help="wall time between checkpoints (default 30)",
    )
    rs.set_defaults(func=_cmd_restart)
    _add_fit_parser(sub)
    for name, parser in sub.choices.items():  # every command's --help ends with an example
        if parser.epilog is None and name in _EPILOG:
            parser.epilog, parser.formatter_class = _EPILOG[name], raw
    args = ap.parse_args(argv)
    with warnings.catch_warnings():
        warnings.showwarning = _warning_printer(args)
        return _run_command(args)


def _warning_printer(args):
    """Python warnings as one `femfib: warning: …` line each on stderr (in `validate`, as its own
    `FILE: warning: …` lines on stdout), each text once per command."""
    seen: set[str] = set()

    def show(message, category, filename, lineno, file=None, line=None):
        text = " ".join(str(message).split())
        if text in seen:
            return
        seen.add(text)
        where, stream = getattr(args, "warning_prefix", None) or ("femfib: ", sys.stderr)
        print(f"{where}warning: {text}", file=stream, flush=True)

    return show


def _run_command(args) -> int:
    try:
        return args.func(args)
    except SceneError as e:
        where = f" {args.scene}" if getattr(args, "scene", None) else ""
        print(f"femfib: bad scene{where}: {e}", file=sys.stderr)
        return 2
    except (SweepError, OutputError) as e:
        print(f"femfib: {e}", file=sys.stderr)
        return 2
    except FileNotFoundError as e:
        print(f"femfib: {e}", file=sys.stderr)
        return 2
    except OSError as e:  # a folder where a file was expected, no permission, a full disk
        name = f"'{e.filename}': " if getattr(e, "filename", None) else ""
        print(f"femfib: {name}{e.strerror or e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("femfib: interrupted", file=sys.stderr)
        return 130
    except Exception as e:  # noqa: BLE001 — a bug of femfib's, not the user's: one line, the traceback on request
        if os.environ.get("FEMFIB_TRACEBACK"):
            raise
        print(
            f"femfib: internal error ({type(e).__name__}: {e}); please report it with the command and scene "
            "(FEMFIB_TRACEBACK=1 shows the traceback)",
            file=sys.stderr,
        )
        return 1


if __name__ == "__main__":
    sys.exit(main())
