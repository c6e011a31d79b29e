"""`tools/marv animate LOG --out FILE.gif`: the chain moving on its path, as in the paper's video.

Frames are taken every `speed / fps` seconds of run time (default: 4x real time at 10 frames
per second), drawn with matplotlib (Agg) and written as a GIF with Pillow (nothing else
needed), or as an MP4 through ffmpeg when it is installed. `frame_times()` says exactly which
run times become frames (the tests count them in the GIF).
"""
from __future__ import annotations

import argparse
import math
import shutil
import sys
from pathlib import Path
from typing import Any, Callable

import numpy as np

from marvtools import geometry
from marvtools.logread import LogReadError, RunLog, read_log
from marvtools.plot import BODY_COLOURS, is_reversing, new_figure

FORMATS = (".gif", ".mp4")
HOLD_LAST_MS = 1500


class AnimateError(RuntimeError):
    """The animation cannot be written (e.g. .mp4 without ffmpeg)."""


def frame_times(t0: float, t1: float, fps: float, speed: float,
                max_frames: int | None = None) -> np.ndarray:
    """Run times of the frames: t0, t0 + speed/fps, ... and t1 itself (the final pose: a
    jackknife ends the run), at most max_frames (then spread evenly over [t0, t1])."""
    if fps <= 0 or speed <= 0:
        raise ValueError("fps and speed must be > 0")
    step = speed / fps
    span = max(t1 - t0, 0.0)
    n = int(math.floor(span / step + 1e-9)) + 1
    times = t0 + step * np.arange(n)
    if t1 - times[-1] > 1e-9:
        times = np.append(times, t1)
    if max_frames is not None and len(times) > max_frames:
        return np.linspace(t0, t1, max(max_frames, 2)) if span > 0 else times[:1]
    return times


def state_index(t_state: np.ndarray, times: np.ndarray) -> np.ndarray:
    """For each frame time, the last state at or before it."""
    idx = np.searchsorted(t_state, times + 1e-9, side="right") - 1
    return np.clip(idx, 0, len(t_state) - 1)


def frame_plan(run: RunLog, fps: float, speed: float,
               max_frames: int | None = None) -> dict[str, Any]:
    """What the animation shows (pure): frame times, state indices, fixed axis limits."""
    st = run.require_state()
    t = st["t"]
    times = frame_times(float(t[0]), float(t[-1]), fps, speed, max_frames)
    idx = state_index(t, times)
    vehicle = geometry.Vehicle.from_scenario(run.info.scenario, run.n_trailers)
    pts = [np.column_stack([st["x"].ravel(), st["y"].ravel()]),
           np.column_stack([st["xc"], st["yc"]])]
    path = None
    try:
        px, py = geometry.sample_path(run.info.path_spec, around=np.vstack(pts))
        path = np.column_stack([px, py])
        pts.append(path)
    except geometry.PathSpecError:
        pass
    allp = np.vstack(pts)
    margin = 0.5
    lo, hi = allp.min(axis=0) - margin, allp.max(axis=0) + margin
    return {"times": times, "index": idx, "vehicle": vehicle, "path": path,
            "limits": (float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1])),
            "reversing": is_reversing(run)}


def figure_size(limits: tuple[float, float, float, float], width: float = 6.0
                ) -> tuple[float, float]:
    """Inches: `width` wide, as tall as the scene's aspect needs (plus title and labels)."""
    x0, x1, y0, y1 = limits
    aspect = (y1 - y0) / (x1 - x0) if x1 > x0 else 1.0
    return width, round(min(max(width * aspect, 2.5), 1.5 * width) + 0.8, 2)


class _GifSink:
    """Frames -> palette images (one palette for the whole GIF, little memory) -> GIF."""

    def __init__(self, out: Path, fps: float):
        self.out, self.fps = out, fps
        self.frames: list[Any] = []
        self.palette: Any = None

    def add(self, rgba: np.ndarray) -> None:
        from PIL import Image

        img = Image.fromarray(rgba[:, :, :3].copy(), "RGB")
        if self.palette is None:
            self.palette = img.quantize(colors=192, method=Image.Quantize.MEDIANCUT)
        self.frames.append(img.quantize(palette=self.palette, dither=Image.Dither.NONE))

    def close(self) -> None:
        first, rest = self.frames[0], self.frames[1:]
        frame_ms = max(20, int(round(1000 / self.fps)))
        durations = [frame_ms] * len(self.frames)
        durations[-1] = max(frame_ms, HOLD_LAST_MS)          # linger on the final pose
        first.save(self.out, save_all=True, append_images=rest, loop=0,
                   duration=durations if len(durations) > 1 else frame_ms, optimize=False)


class _FfmpegSink:
    """Raw RGBA frames piped to ffmpeg (H.264, yuv420p: plays everywhere)."""

    def __init__(self, out: Path, fps: float, width: int, height: int):
        import subprocess

        cmd = ["ffmpeg", "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgba",
               "-s", f"{width}x{height}", "-r", f"{fps:g}", "-i", "-",
               "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-pix_fmt", "yuv420p",
               "-vcodec", "libx264", str(out)]
        self.proc = subprocess.Popen(cmd, stdin=subprocess.PIPE)

    def add(self, rgba: np.ndarray) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.write(np.ascontiguousarray(rgba).tobytes())

    def close(self) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.close()
        if self.proc.wait() != 0:
            raise AnimateError(f"ffmpeg failed (exit {self.proc.returncode})")


def ffmpeg_available() -> bool:
    return shutil.which("ffmpeg") is not None


def animate_run(run: RunLog, out: Path, fps: float = 10.0, speed: float = 4.0,
                dpi: float = 80.0, max_frames: int | None = 1500,
                progress: Callable[[int, int], None] | None = None) -> int:
    """Write the animation; returns the number of frames."""
    suffix = out.suffix.lower()
    if suffix not in FORMATS:
        raise AnimateError(f"{out}: the output must end in .gif or .mp4")
    if suffix == ".mp4" and not ffmpeg_available():
        raise AnimateError("writing .mp4 needs ffmpeg, which is not installed "
                           "(apt-get install ffmpeg), or write a .gif instead")
    from matplotlib.patches import Polygon

    plan = frame_plan(run, fps, speed, max_frames)
    st = run.state
    assert st is not None
    x0, x1, y0, y1 = plan["limits"]
    fig = new_figure(*figure_size(plan["limits"]))
    fig.set_dpi(dpi)
    ax = fig.add_subplot()
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, alpha=0.3)
    ax.set_title(run.info.title(), fontsize=10)
    if plan["path"] is not None:
        ax.plot(plan["path"][:, 0], plan["path"][:, 1], "--", color="0.45", lw=1.0,
                label=f"path ({geometry.describe_path(run.info.path_spec)})")
    (trace_c,) = ax.plot([], [], color="#ff7f0e", lw=1.5, label="control point")
    (trace_t,) = ax.plot([], [], color=BODY_COLOURS[0], lw=0.8, label="tractor")
    ax.legend(loc="upper right", fontsize=7)
    text = ax.text(0.02, 0.02, "", transform=ax.transAxes, fontsize=8, family="monospace",
                   va="bottom", bbox={"facecolor": "white", "alpha": 0.8, "lw": 0})

    vehicle, rev = plan["vehicle"], plan["reversing"]
    k0 = int(plan["index"][0])
    shapes = geometry.chain_shapes(st["x"][k0], st["y"][k0], st["psi"][k0], vehicle,
                                   control=(st["xc"][k0], st["yc"][k0]), reversing=rev)
    bodies = [ax.add_patch(Polygon(b, closed=True, facecolor=BODY_COLOURS[0 if i == 0 else
                                                                          1 + (i - 1) % 4],
                                   edgecolor="black", alpha=0.45, lw=0.8, zorder=3))
              for i, b in enumerate(shapes.bodies)]
    wheels = [ax.add_patch(Polygon(w, closed=True, facecolor="0.25", edgecolor="0.1", lw=0.5,
                                   zorder=3.1)) for w in shapes.wheels]
    links = [ax.plot([], [], color="black", lw=1.0, zorder=3.2)[0]
             for _ in shapes.axles + shapes.bars]
    (hitch_pts,) = ax.plot([], [], "o", ms=3.5, mfc="white", mec="black", zorder=3.3)
    (ctrl_pt,) = ax.plot([], [], "o", ms=4, color="#ff7f0e", mec="black", zorder=3.4)

    animated = [*bodies, *wheels, *links, hitch_pts, ctrl_pt, trace_c, trace_t, text]
    for a in animated:
        a.set_animated(True)
    canvas = fig.canvas
    canvas.draw()                      # the static part, once
    fig.set_layout_engine("none")      # laid out once: the frames only move artists
    background = canvas.copy_from_bbox(fig.bbox)
    width, height = canvas.get_width_height()
    sink: Any = _FfmpegSink(out, fps, width, height) if suffix == ".mp4" else _GifSink(out, fps)
    limit = run.info.jackknife_deg
    n = len(plan["times"])
    try:
        for f, k in enumerate(plan["index"]):
            k = int(k)
            sh = geometry.chain_shapes(st["x"][k], st["y"][k], st["psi"][k], vehicle,
                                       control=(st["xc"][k], st["yc"][k]), reversing=rev)
            for patch, poly in zip(bodies, sh.bodies):
                patch.set_xy(poly)
            for patch, poly in zip(wheels, sh.wheels):
                patch.set_xy(poly)
            for line, seg in zip(links, sh.axles + sh.bars):
                line.set_data(seg[:, 0], seg[:, 1])
            hitch_pts.set_data(sh.hitches[:, 0], sh.hitches[:, 1])
            ctrl_pt.set_data([sh.control[0]], [sh.control[1]])
            trace_c.set_data(st["xc"][: k + 1], st["yc"][: k + 1])
            trace_t.set_data(st["x"][: k + 1, 0], st["y"][: k + 1, 0])
            gam = "  ".join(f"\u03b3{i + 1} {math.degrees(g):+6.1f}\u00b0"
                            for i, g in enumerate(st["gamma"][k]))
            jk = "  JACKKNIFE" if st["jackknife"][k] else ""
            text.set_text(f"t = {st['t'][k]:6.2f} s   {gam}   (limit \u00b1{limit:g}\u00b0){jk}")
            canvas.restore_region(background)
            for a in (trace_t, trace_c, *bodies, *wheels, *links, hitch_pts, ctrl_pt, text):
                ax.draw_artist(a)
            sink.add(np.asarray(canvas.buffer_rgba()))
            if progress is not None:
                progress(f + 1, n)
    except BaseException:
        if isinstance(sink, _FfmpegSink):
            sink.proc.kill()
        raise
    sink.close()
    return n


def _terminal_progress(label: str) -> Callable[[int, int], None] | None:
    if not sys.stderr.isatty():
        return None

    def show(done: int, total: int) -> None:
        end = "\n" if done == total else ""
        print(f"\r{label}: frame {done}/{total} ({100 * done // total}%)", end=end,
              file=sys.stderr, flush=True)

    return show


def main(args: argparse.Namespace) -> int:
    """`tools/marv animate`."""
    from marvtools.lcmtypes import TypesNotBuilt

    out = Path(args.out)
    try:
        run = read_log(args.log, strict=not args.partial)
        run.require_state()
        out.parent.mkdir(parents=True, exist_ok=True)
        n = animate_run(run, out, fps=args.fps, speed=args.speed, dpi=args.dpi,
                        max_frames=args.max_frames,
                        progress=_terminal_progress("tools/marv animate"))
    except LogReadError as exc:
        print(f"tools/marv animate: error: {exc}", file=sys.stderr)
        return 2
    except AnimateError as exc:
        print(f"tools/marv animate: error: {exc}", file=sys.stderr)
        return 1
    except TypesNotBuilt as exc:
        print(f"tools/marv animate: {exc}", file=sys.stderr)
        return 1
    print(f"{out} ({n} frames, {args.fps:g} fps, {args.speed:g}x real time)")
    return 0
