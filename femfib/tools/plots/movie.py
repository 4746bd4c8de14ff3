"""Every saved frame of a run as a movie: the map of ``femfib plot --kind myosin`` per frame, on one
colour range and one arrow scale for the whole movie, as an MP4 (imageio-ffmpeg's encoder) or a GIF."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from femfib.io.folder import frames
from femfib.tools.plots.frame import draw_outline, frame_limits
from femfib.tools.plots.overview import map_figure, mark_failed
from femfib.tools.plots.style import pooled_limits, pyplot, styled
from femfib.tools.plots.units import time_text
from femfib.tools.plots.view import RunView, frame_of_folder

__all__ = ["movie", "write_gif"]


@styled
def movie(folder: Path, path: Path | None = None, gif: bool = False, fps: int = 10, log=None) -> Path:
    """Every saved frame (myosin map, arrows, fibers, outline; a 3D run's two sections) as an MP4
    (imageio-ffmpeg's encoder) or a GIF (when asked, or when no MP4 encoder works; 1/fps s a frame).
    One colour range for the whole movie (:func:`~femfib.tools.plots.style.colour_limits` of every
    frame, pooled: the highest robust top, the run's maximum on the bar) and one arrow scale (the
    run's typical speed). Written to a temporary name, then renamed."""
    folder = Path(folder)
    fr = frames(folder)
    if not fr:
        raise FileNotFoundError(f"'{folder}' has no saved frames (fields.pvd): nothing to animate")
    if fps <= 0:
        raise ValueError(f"--fps must be positive, got {fps}")
    view = RunView.of_folder(folder)
    plt = pyplot()
    # two passes over the frames (the range first), so that a long run's frames are never all in memory
    limits = pooled_limits(frame_limits(frame_of_folder(folder, i)) for i in range(len(fr)))
    note = "(one range for every frame)" if limits is not None else ""
    images = []
    for i in range(len(fr)):
        f = frame_of_folder(folder, i)
        title = f"{view.name}   {time_text(view, f['t'], '.4g')}"
        fig, axes = map_figure(f, view, title, limits=limits, note=note)
        if f["points"] is None:
            draw_outline(axes[0], view.scene)
        if view.failed and i == len(fr) - 1:
            axes[0].set_title(f"{title} ({view.status_word})", color="tab:red", loc="left")
            mark_failed(axes, view)
        fig.set_dpi(100)
        fig.canvas.draw()
        img = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
        plt.close(fig)
        images.append(img[: img.shape[0] // 2 * 2, : img.shape[1] // 2 * 2])  # even sizes for yuv420p
    target = Path(path) if path else folder / ("movie.gif" if gif else "movie.mp4")
    if not gif and target.suffix.lower() != ".gif":
        try:
            import imageio_ffmpeg

            tmp = target.with_name(f".{target.stem}.tmp{target.suffix}")
            h, w = images[0].shape[:2]
            writer = imageio_ffmpeg.write_frames(
                str(tmp),
                (w, h),
                fps=fps,
                codec="libx264",
                pix_fmt_out="yuv420p",
                macro_block_size=2,
                ffmpeg_log_level="error",
            )
            writer.send(None)
            for img in images:
                writer.send(np.ascontiguousarray(img))
            writer.close()
            tmp.replace(target)
            return target
        except Exception as e:  # no working encoder: fall back to a GIF beside it
            if log is not None:
                log(f"femfib: no MP4 encoder worked ({type(e).__name__}: {e}); writing a GIF instead")
            target = target.with_suffix(".gif")
    write_gif(target, images, fps)
    return target


def write_gif(target: Path, images, fps: float) -> Path:
    """A looping GIF of RGB frames at `fps` (Pillow's frame duration is in milliseconds)."""
    from PIL import Image

    target = Path(target)
    tmp = target.with_name(f".{target.stem}.tmp.gif")
    ims = [Image.fromarray(np.asarray(im, dtype=np.uint8)) for im in images]
    ims[0].save(tmp, save_all=True, append_images=ims[1:], duration=round(1000.0 / fps), loop=0, format="GIF")
    tmp.replace(target)
    return target
