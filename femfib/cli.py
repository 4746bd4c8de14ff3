"""Command line: `femfib run [SCENE] [--out DIR]`, `femfib check SCENE`, `femfib scenes`, `femfib plot DIR`,
`femfib mask IMAGE --out PREVIEW.png`."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .output import to_toml
from .scene import SceneError, load_scene, scene_to_dict


def _resolve_scene(name: str | None):
    from .run import builtin_scenes

    if name is None:
        return load_scene(builtin_scenes()["default"]), "default"
    p = Path(name)
    if not p.exists() and name in builtin_scenes():
        return load_scene(builtin_scenes()[name]), name
    return load_scene(p), p.stem


def _cmd_run(args) -> int:
    from .run import simulate
    from .simulation import SimulationError

    scene, stem = _resolve_scene(args.scene)
    out = Path(args.out) if args.out else Path("femfib-output") / stem
    print(f"femfib: running scene '{scene.name}' ({scene.solver.method}, {scene.time.n_steps} steps, "
          f"physics: {', '.join(k for k, v in scene.physics.items() if v)})", flush=True)
    try:
        run = simulate(scene, out=out, progress=None if not args.quiet else False)
    except SimulationError as e:
        print(f"femfib: run stopped: {e}", file=sys.stderr)
        print(f"femfib: everything saved up to the last good state is in {out.resolve()}", file=sys.stderr)
        return 3
    s = run.series
    last = {k: float(v[-1]) for k, v in s.items()}
    print(f"femfib: {run.status} at t = {last['time']:g} in {run.wall_time:.1f} s; max speed {last['max_speed']:.4g}"
          + "".join(f"; {k} {v:.4g}" for k, v in last.items() if k.startswith("length:")))
    if not args.no_plot:
        try:
            from .plots import overview

            png = overview(run, out / "overview.png")
            print(f"femfib: picture of the final state: {png.resolve()}")
        except Exception as e:  # a picture is a convenience: never fail a finished run over it
            print(f"femfib: (no overview picture: {e})", file=sys.stderr)
    print(f"femfib: output written to {out.resolve()}")
    return 0


def _cmd_check(args) -> int:
    scene, _ = _resolve_scene(args.scene)
    d = scene_to_dict(scene)
    d["physics"] = scene.physics
    sys.stdout.write(to_toml(d))
    return 0


def _cmd_scenes(args) -> int:
    from .run import builtin_scenes

    for name, path in sorted(builtin_scenes().items()):
        first = next((ln.lstrip("# ").strip() for ln in path.read_text().splitlines() if ln.startswith("#")), "")
        print(f"{name:22s} {first}")
    return 0


def _cmd_plot(args) -> int:
    from .plots import overview_from_folder

    png = overview_from_folder(Path(args.folder))
    print(f"femfib: wrote {png.resolve()}")
    return 0


def _cmd_mask(args) -> int:
    import warnings

    from .mask import outline_points, read_mask_image, trace_mask
    from .plots import mask_preview
    from .scene import Domain

    dom = Domain(shape="mask", file=str(Path(args.image).resolve()), pixel_size=args.pixel_size,
                 origin=tuple(args.origin), threshold=args.threshold, invert=args.invert)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        t = trace_mask(dom)
        pts = outline_points(dom, args.mesh_size, warn=False)
    for w in caught:
        print(f"femfib: warning: {w.message}", file=sys.stderr)
    img = read_mask_image(dom.file)
    H, W = img.shape
    s, (x0, y0) = dom.pixel_size, dom.origin
    out = Path(args.out) if args.out else Path(args.image).with_suffix(".outline.png")
    from .outline import signed_area

    area = signed_area(pts)
    spacing = args.mesh_size if args.mesh_size is not None else 4 * s
    mask_preview(img, t.outline, pts, out, (x0, x0 + s * W, y0, y0 + s * H),
                 title=f"{Path(args.image).name}: {W}×{H} px, pixel {s:g}; outline area {area:.4g}")
    print(f"femfib: traced {Path(args.image).name}: {t.n_regions} region(s), {t.n_holes} hole(s) in the cell, "
          f"{'touches' if t.touches_border else 'clear of'} the border; outline area {area:.6g}, "
          f"{len(pts)} points at spacing {spacing:g}")
    print("femfib: as a scene's domain:\n"
          f"[domain]\nshape = \"mask\"\nfile = \"{args.image}\"\npixel_size = {s!r}\norigin = [{x0!r}, {y0!r}]\n"
          f"threshold = {dom.threshold!r}\ninvert = {'true' if dom.invert else 'false'}")
    print(f"femfib: wrote {out.resolve()}")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="femfib", description="Contractile stress fibers in bulk actomyosin networks.")
    sub = ap.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run a scene (default: the built-in default scene)")
    r.add_argument("scene", nargs="?", help="scene TOML file or built-in scene name (see `femfib scenes`)")
    r.add_argument("--out", help="output folder (default: femfib-output/<scene>)")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.add_argument("--no-plot", action="store_true", help="do not draw overview.png")
    r.set_defaults(func=_cmd_run)
    c = sub.add_parser("check", help="validate a scene and print it with every default filled in")
    c.add_argument("scene")
    c.set_defaults(func=_cmd_check)
    s = sub.add_parser("scenes", help="list the built-in scenes")
    s.set_defaults(func=_cmd_scenes)
    p = sub.add_parser("plot", help="draw overview.png of an output folder")
    p.add_argument("folder")
    p.set_defaults(func=_cmd_plot)
    mk = sub.add_parser("mask", help="trace a microscopy mask's outline and draw it over the image")
    mk.add_argument("image", help="PNG or TIFF mask (grey or colour, 8 or 16 bit)")
    mk.add_argument("--pixel-size", type=float, default=1.0, help="side of a pixel in scene units (default 1)")
    mk.add_argument("--origin", type=float, nargs=2, default=(0.0, 0.0), metavar=("X0", "Y0"),
                    help="scene coordinates of the image's lower-left corner (default 0 0)")
    mk.add_argument("--threshold", type=float, default=0.5, help="foreground: value > threshold (default 0.5)")
    mk.add_argument("--invert", action="store_true", help="foreground: value < threshold")
    mk.add_argument("--mesh-size", type=float, default=None,
                    help="spacing of the meshed outline's points (default: 4 pixels)")
    mk.add_argument("--out", help="preview PNG (default: IMAGE.outline.png)")
    mk.set_defaults(func=_cmd_mask)
    args = ap.parse_args(argv)
    try:
        return args.func(args)
    except SceneError as e:
        print(f"femfib: bad scene: {e}", file=sys.stderr)
        return 2
    except FileNotFoundError as e:
        print(f"femfib: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
