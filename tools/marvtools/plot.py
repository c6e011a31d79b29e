"""`tools/marv plot LOG`: the figures of a run, from its LCM log.

Five figures (file names LOGSTEM_<key>.<format>, written next to the log or into --out):
  trajectory    the path, the control point's and the tractor's trajectories, snapshots of the
                chain drawn to scale every few seconds (the paper's Fig. 3), each labelled with
                its time where the label can be read (`place_time_labels`)
  hitch_angles  every hitch angle against time, the jackknife bounds dashed (Fig. 4)
  gains         K1, ku, kw against time (Fig. 5)
  tracking      cross-track error; commanded against actual u0 and omega0
  wheels        wheel speed commands (and the actual wheel speeds)

The data of each figure comes from a pure function (`trajectory_data`, `hitch_data`,
`gains_data`, `tracking_data`, `wheel_data`: RunLog -> dict of arrays, None when the log lacks
the channel) that the tests check; the `draw_*` functions only draw it.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any, Callable

import numpy as np

from marvtools import geometry
from marvtools.logread import LogReadError, RunLog, read_log

FIGURES = ("trajectory", "hitch_angles", "gains", "tracking", "wheels")
FORMATS = ("png", "svg", "pdf")
NICE_INTERVALS_S = (0.5, 1, 2, 5, 10, 15, 20, 30, 60, 120, 300, 600, 1800, 3600)


# ---------------------------------------------------------------------------------------------
# Data of each figure (pure)
# ---------------------------------------------------------------------------------------------

def snapshot_interval(duration_s: float, max_snapshots: int = 10,
                      min_spacing_s: float = 0.0) -> float:
    """The smallest 'nice' interval >= min_spacing_s with at most max_snapshots after t0."""
    for dt in NICE_INTERVALS_S:
        if duration_s / dt <= max_snapshots and dt >= min_spacing_s:
            return float(dt)
    return float(max(math.ceil(duration_s / max_snapshots), math.ceil(min_spacing_s)))


def chain_length_m(vehicle: geometry.Vehicle) -> float:
    """Front of the tractor to the control point, stretched out."""
    return (geometry.TRACTOR_LENGTH_M / 2 + vehicle.L0 + sum(vehicle.L) + sum(vehicle.Lh)
            + vehicle.b)


def is_reversing(run: RunLog) -> bool:
    """The scenario's "drive" when it has one, else the sign of its speed (negative reverses),
    else the tractor's mean speed."""
    drive = run.info.scenario.get("drive")
    if drive in ("reverse", "forward"):
        return drive == "reverse"
    speed = run.info.speed_mps
    if speed is not None and speed != 0:
        return speed < 0
    st = run.state
    return st is None or float(np.mean(st["u0"])) <= 0.0


def trajectory_data(run: RunLog, snapshot_every_s: float | None = None,
                    max_snapshots: int = 10) -> dict[str, Any]:
    """Path, control-point and tractor trajectories, chain snapshots (Fig. 3)."""
    st = run.require_state()
    t = st["t"]
    vehicle = geometry.Vehicle.from_scenario(run.info.scenario, run.n_trailers)
    reversing = is_reversing(run)
    control = np.column_stack([st["xc"], st["yc"]])
    tractor = np.column_stack([st["x"][:, 0], st["y"][:, 0]])
    path = None
    path_note = ""
    try:
        px, py = geometry.sample_path(run.info.path_spec, around=np.vstack([control, tractor]))
        path = np.column_stack([px, py])
    except geometry.PathSpecError as exc:
        path_note = f"path not drawn: {exc}"
    duration = float(t[-1] - t[0])
    # snapshots about one chain length apart along the control point's way, so they seldom overlap
    travelled = float(np.sum(np.hypot(np.diff(control[:, 0]), np.diff(control[:, 1]))))
    spacing = chain_length_m(vehicle) * duration / travelled if travelled > 1e-9 else 0.0
    dt = snapshot_every_s or snapshot_interval(duration, max_snapshots, spacing)
    times = [float(x) for x in np.arange(t[0], t[-1] + 1e-9, dt)]
    if t[-1] - times[-1] > 1e-9:             # the final pose too (a jackknife ends the run)
        if len(times) > 1 and t[-1] - times[-1] < 0.25 * dt:
            times.pop()                      # too close to the last regular one
        times.append(float(t[-1]))
    snapshots = []
    for ts in times:
        k = min(int(np.searchsorted(t, ts - 1e-9)), len(t) - 1)
        shapes = geometry.chain_shapes(st["x"][k], st["y"][k], st["psi"][k], vehicle,
                                       control=(st["xc"][k], st["yc"][k]), reversing=reversing)
        snapshots.append({"t": float(t[k]), "index": k, "shapes": shapes})
    jk = np.flatnonzero(st["jackknife"])
    jackknife_at = None
    if len(jk):
        k = int(jk[0])
        jackknife_at = {"t": float(t[k]), "control": control[k].copy()}
    return {"title": f"{run.info.title()}: path and trajectories",
            "path": path, "path_label": geometry.describe_path(run.info.path_spec),
            "path_note": path_note, "control": control, "tractor": tractor,
            "snapshots": snapshots, "snapshot_every_s": float(dt), "vehicle": vehicle,
            "jackknife": jackknife_at}


def hitch_data(run: RunLog) -> dict[str, Any]:
    """Hitch angles in degrees and the jackknife bounds (Fig. 4)."""
    st = run.require_state()
    limit = run.info.jackknife_deg
    jk = np.flatnonzero(st["jackknife"])
    return {"title": f"{run.info.title()}: hitch angles",
            "t": st["t"], "gamma_deg": np.degrees(st["gamma"]),
            "labels": [f"\u03b3{i + 1}" for i in range(st["gamma"].shape[1])],
            "limit_deg": limit, "bounds_deg": (limit, -limit),
            "jackknife_t": float(st["t"][jk[0]]) if len(jk) else None}


def gains_data(run: RunLog) -> dict[str, Any] | None:
    """K1, ku, kw as the controller used them (Fig. 5); None without MARV_CTRL_STATUS."""
    c = run.ctrl
    if c is None or len(c["t"]) == 0:
        return None
    return {"title": f"{run.info.title()}: controller gains",
            "t": c["t"], "K1": c["K1"], "ku": c["ku"], "kw": c["kw"], "K2": c["K2"]}


def tracking_data(run: RunLog) -> dict[str, Any]:
    """Cross-track error; commanded (controller) against actual (plant) u0 and omega0."""
    st = run.require_state()
    c = run.ctrl
    has = c is not None and len(c["t"]) > 0
    return {"title": f"{run.info.title()}: tracking and tractor velocities",
            "t_ctrl": c["t"] if has else None,
            "cross_track_m": c["cross_track_m"] if has else None,
            "u0ref_mps": c["u0ref"] if has else None,
            "w0ref_dps": np.degrees(c["w0ref"]) if has else None,
            "t_state": st["t"], "u0_mps": st["u0"], "w0_dps": np.degrees(st["w0"])}


def wheel_data(run: RunLog) -> dict[str, Any] | None:
    """Wheel speed set-points (MARV_WHEEL_CMD) and the actual wheel speeds (MARV_STATE)."""
    w, st = run.wheel, run.state
    if (w is None or len(w["t"]) == 0) and st is None:
        return None
    has = w is not None and len(w["t"]) > 0
    return {"title": f"{run.info.title()}: wheel commands",
            "t_cmd": w["t"] if has else None, "left_mps": w["left"] if has else None,
            "right_mps": w["right"] if has else None,
            "enable": w["enable"] if has else None,
            "t_state": st["t"] if st is not None else None,
            "left_actual_mps": st["wheel_left"] if st is not None else None,
            "right_actual_mps": st["wheel_right"] if st is not None else None}


DATA: dict[str, Callable[[RunLog], dict[str, Any] | None]] = {
    "trajectory": trajectory_data, "hitch_angles": hitch_data, "gains": gains_data,
    "tracking": tracking_data, "wheels": wheel_data,
}


# ---------------------------------------------------------------------------------------------
# Drawing (matplotlib, object-oriented: no pyplot state, no display needed)
# ---------------------------------------------------------------------------------------------

def new_figure(width: float = 8.0, height: float = 6.0) -> Any:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


BODY_COLOURS = ("#d62728", "#1f77b4", "#2ca02c", "#9467bd", "#8c564b")


def draw_chain(ax: Any, shapes: geometry.ChainShapes, alpha: float = 1.0,
               zorder: float = 3) -> list[Any]:
    """Draw one pose; returns the artists (animate.py updates them in place)."""
    from matplotlib.patches import Polygon

    artists: list[Any] = []
    for i, body in enumerate(shapes.bodies):
        colour = BODY_COLOURS[0] if i == 0 else BODY_COLOURS[1 + (i - 1) % 4]
        artists.append(ax.add_patch(Polygon(body, closed=True, facecolor=colour,
                                            edgecolor="black", alpha=0.25 * alpha + 0.1,
                                            lw=0.8, zorder=zorder)))
    for wheel in shapes.wheels:
        artists.append(ax.add_patch(Polygon(wheel, closed=True, facecolor="0.25",
                                            edgecolor="0.1", alpha=alpha, lw=0.5,
                                            zorder=zorder + 0.1)))
    for seg in shapes.axles + shapes.bars:
        artists += ax.plot(seg[:, 0], seg[:, 1], color="black", lw=1.0, alpha=alpha,
                           zorder=zorder + 0.2)
    if len(shapes.hitches):
        artists += ax.plot(shapes.hitches[:, 0], shapes.hitches[:, 1], "o", ms=3.5,
                           mfc="white", mec="black", alpha=alpha, zorder=zorder + 0.3)
    artists += ax.plot([shapes.control[0]], [shapes.control[1]], "o", ms=3.5, color="#ff7f0e",
                       mec="black", mew=0.5, alpha=alpha, zorder=zorder + 0.4)
    return artists


def draw_trajectory(d: dict[str, Any]) -> Any:
    fig = new_figure(8, 7)
    ax = fig.add_subplot()
    if d["path"] is not None:
        ax.plot(d["path"][:, 0], d["path"][:, 1], "--", color="0.45", lw=1.2,
                label=f"path ({d['path_label']})")
    ax.plot(d["control"][:, 0], d["control"][:, 1], color="#ff7f0e", lw=1.6,
            label="control point (b behind the last axle)")
    ax.plot(d["tractor"][:, 0], d["tractor"][:, 1], color=BODY_COLOURS[0], lw=1.0,
            label="tractor (axle midpoint)")
    ax.plot(*d["control"][0], "s", color="#ff7f0e", mec="black", ms=6, label="start")
    for snap in d["snapshots"]:
        draw_chain(ax, snap["shapes"], alpha=0.9)
    if d["jackknife"] is not None:
        ax.plot(*d["jackknife"]["control"], "X", color="red", ms=10, mec="black",
                label=f"jackknife at {d['jackknife']['t']:.1f} s")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, alpha=0.3)
    note = f"chain drawn to scale every {d['snapshot_every_s']:g} s and at the end"
    if d["path_note"]:
        note += f"; {d['path_note']}"
    ax.set_title(f"{d['title']}\n{note}", fontsize=10)
    ax.legend(loc="best", fontsize=8)
    # the drawings are clipped to the axes: the layout need not measure each of them
    for artist in ax.lines + ax.patches:
        if artist.get_clip_on():
            artist.set_in_layout(False)
    place_time_labels(fig, ax, [(f"{snap['t']:.0f} s", snap["shapes"].axle_points[0])
                                for snap in d["snapshots"]],
                      avoid_lines=[d["control"], d["tractor"]],
                      avoid_path=d["path"],
                      avoid_shapes=[b for snap in d["snapshots"] for b in snap["shapes"].bodies])
    return fig


# ---------------------------------------------------------------------------------------------
# Time labels of the chain snapshots: greedy placement that keeps every label readable
# ---------------------------------------------------------------------------------------------

TIME_LABEL_GID = "snapshot-time"          # the labels (tests find them by this gid)
TIME_LEADER_GID = "snapshot-time-leader"  # the thin line from a moved label to its snapshot
LABEL_FONTSIZE = 7
LABEL_PAD = 0.2                           # the label's white box, in font sizes
# candidate offsets (points) from the snapshot's tractor axle: rings of growing radius, each
# tried at 12 directions starting up-right (where the labels used to sit)
LABEL_RADII_PT = (5.0, 10.0, 16.0, 24.0, 34.0, 46.0, 60.0, 76.0, 95.0, 120.0)
LABEL_ANGLES_DEG = tuple(45.0 + 30.0 * k for k in range(12))
# soft costs of a candidate: what it covers, against how far it moves from its snapshot
COST_PATH = 60.0          # crossing the reference path line
COST_LINE = 20.0          # crossing the control point's or the tractor's trajectory
COST_SHAPE = 6.0          # covering a chain drawing (per body)
COST_PER_PT = 0.5         # per point of distance from the snapshot


def _alignment(angle_deg: float) -> tuple[str, str, float, float]:
    """ha, va and the fractions (of width, height) of the box left of / below the point."""
    c, s = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    ha, fx = ("left", 0.0) if c > 0.3 else ("right", 1.0) if c < -0.3 else ("center", 0.5)
    va, fy = ("bottom", 0.0) if s > 0.3 else ("top", 1.0) if s < -0.3 else ("center", 0.5)
    return ha, va, fx, fy


def _boxes_overlap(a: tuple[float, float, float, float],
                   b: tuple[float, float, float, float]) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def _segments_near(line: np.ndarray, region: tuple[float, float, float, float]) -> Any:
    """The segments of a polyline (display coordinates) whose bounding boxes meet `region`, as
    one matplotlib Path of separate segments; None when there are none."""
    from matplotlib.path import Path as MplPath

    a, b = line[:-1], line[1:]
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    keep = ((lo[:, 0] <= region[2]) & (hi[:, 0] >= region[0]) & (lo[:, 1] <= region[3])
            & (hi[:, 1] >= region[1]))
    n = int(keep.sum())
    if not n:
        return None
    verts = np.empty((2 * n, 2))
    verts[0::2], verts[1::2] = a[keep], b[keep]
    return MplPath(verts, np.tile([MplPath.MOVETO, MplPath.LINETO], n))


def place_time_labels(fig: Any, ax: Any, labels: list[tuple[str, Any]],
                      avoid_lines: list[np.ndarray] = (), avoid_path: np.ndarray | None = None,
                      avoid_shapes: list[np.ndarray] = ()) -> list[Any]:
    """Put each (text, anchor in data coordinates) label near its anchor where it can be read.

    Greedy, in the given order: for each label, every candidate offset (LABEL_RADII_PT x
    LABEL_ANGLES_DEG) gets the text's real extent from the renderer (after the figure's layout
    is done, so the axes' position and limits are final). A candidate is allowed when its box
    lies inside the axes, off the legend, and overlaps no label placed before it; of those, the
    one with the smallest cost wins (crossing the path, a trajectory or a chain drawing, and
    the distance moved). Should no candidate be allowed, the least-overlapping one is taken.
    A label moved away from its snapshot gets a thin leader line to it.
    Returns the label artists (gid TIME_LABEL_GID)."""
    from matplotlib.path import Path as MplPath
    from matplotlib.transforms import Bbox

    if not labels:
        return []
    # the layout (constrained) and the equal aspect as drawing would make them, then kept so:
    # the labels are placed for them (and saving need not lay the figure out again)
    renderer = fig.canvas.get_renderer()
    engine = fig.get_layout_engine()
    if engine is not None:
        engine.execute(fig)
    for a in fig.axes:
        a.apply_aspect()
    fig.set_layout_engine("none")
    legend = ax.get_legend()
    legend_box = None
    if legend is not None:
        # freeze the legend where "best" put it: the labels must not make it move onto them
        lb = legend.get_window_extent(renderer)
        x0, y0 = ax.transAxes.inverted().transform((lb.x0, lb.y0))
        legend.set_loc((float(x0), float(y0)))
        legend_box = (lb.x0, lb.y0, lb.x1, lb.y1)
    to_px = fig.dpi / 72.0
    pad_px = LABEL_PAD * LABEL_FONTSIZE * to_px + 1.0
    axes_box = ax.get_window_extent(renderer)
    trans = ax.transData
    path_px = (trans.transform(np.asarray(avoid_path, float))
               if avoid_path is not None and len(avoid_path) > 1 else None)
    lines_px = [trans.transform(np.asarray(line, float))
                for line in avoid_lines if line is not None and len(line) > 1]
    shapes_px = [trans.transform(np.asarray(poly, float)) for poly in avoid_shapes]
    placed: list[tuple[float, float, float, float]] = []
    artists = []
    for text, anchor in labels:
        ann = ax.annotate(text, xy=(float(anchor[0]), float(anchor[1])), xytext=(0.0, 0.0),
                          textcoords="offset points", fontsize=LABEL_FONTSIZE, color="0.15",
                          ha="left", va="bottom", zorder=10, gid=TIME_LABEL_GID,
                          annotation_clip=False,
                          bbox=dict(boxstyle=f"round,pad={LABEL_PAD}", fc="white", ec="0.6",
                                    lw=0.5, alpha=0.85))
        ann.set_in_layout(False)
        ext = ann.get_window_extent(renderer)
        w, h = ext.width, ext.height
        ax_px, ay_px = trans.transform((float(anchor[0]), float(anchor[1])))
        # only what lies within reach of this label's candidates matters
        reach = LABEL_RADII_PT[-1] * to_px + w + h + 2 * pad_px
        region = (ax_px - reach, ay_px - reach, ax_px + reach, ay_px + reach)
        path_disp = _segments_near(path_px, region) if path_px is not None else None
        lines_disp = [q for q in (_segments_near(line, region) for line in lines_px)
                      if q is not None]
        shapes_disp = [(MplPath(poly, closed=True), (*poly.min(axis=0), *poly.max(axis=0)))
                       for poly in shapes_px]
        shapes_disp = [(sh, sb) for sh, sb in shapes_disp if _boxes_overlap(sb, region)]
        best = None
        for r in LABEL_RADII_PT:
            # the costs only grow with the radius: a free spot on this ring is the best
            if best is not None and best[0] == (0, COST_PER_PT * best[6]):
                break
            for angle in LABEL_ANGLES_DEG:
                dx = r * math.cos(math.radians(angle))
                dy = r * math.sin(math.radians(angle))
                ha, va, fx, fy = _alignment(angle)
                x0 = ax_px + dx * to_px - fx * w
                y0 = ay_px + dy * to_px - fy * h
                box = (x0 - pad_px, y0 - pad_px, x0 + w + pad_px, y0 + h + pad_px)
                hard = sum(_boxes_overlap(box, p) for p in placed)
                inside = (box[0] >= axes_box.x0 and box[2] <= axes_box.x1
                          and box[1] >= axes_box.y0 and box[3] <= axes_box.y1)
                hard += 0 if inside else 1
                if legend_box is not None and _boxes_overlap(box, legend_box):
                    hard += 1
                bb = Bbox.from_extents(*box)
                cost = COST_PER_PT * r
                if path_disp is not None and path_disp.intersects_bbox(bb, filled=False):
                    cost += COST_PATH
                cost += COST_LINE * sum(line.intersects_bbox(bb, filled=False)
                                        for line in lines_disp)
                cost += COST_SHAPE * sum(sh.intersects_bbox(bb, filled=True)
                                         for sh, sb in shapes_disp if _boxes_overlap(sb, box))
                key = (hard, cost)
                if best is None or key < best[0]:
                    best = (key, dx, dy, ha, va, box, r)
        assert best is not None
        _, dx, dy, ha, va, box, _ = best
        ann.xyann = (dx, dy)
        ann.set_ha(ha)
        ann.set_va(va)
        placed.append(box)
        artists.append(ann)
        # a leader line when the box sits clearly away from its snapshot
        nx = min(max(ax_px, box[0]), box[2])
        ny = min(max(ay_px, box[1]), box[3])
        gap_pt = math.hypot(nx - ax_px, ny - ay_px) / to_px
        if gap_pt > 6.0:
            lead = ax.annotate("", xy=(float(anchor[0]), float(anchor[1])),
                               xytext=((nx - ax_px) / to_px, (ny - ay_px) / to_px),
                               textcoords="offset points", zorder=9.5, gid=TIME_LEADER_GID,
                               annotation_clip=False,
                               arrowprops=dict(arrowstyle="-", color="0.35", lw=0.6,
                                               shrinkA=0.0, shrinkB=1.5))
            lead.set_in_layout(False)
    return artists


def draw_hitch(d: dict[str, Any]) -> Any:
    fig = new_figure(8, 4.5)
    ax = fig.add_subplot()
    for k, label in enumerate(d["labels"]):
        ax.plot(d["t"], d["gamma_deg"][:, k], lw=1.4, label=label)
    hi, lo = d["bounds_deg"]
    ax.axhline(hi, ls="--", color="red", lw=1.0, label=f"jackknife \u00b1{d['limit_deg']:g} deg")
    ax.axhline(lo, ls="--", color="red", lw=1.0)
    if d["jackknife_t"] is not None:
        ax.axvline(d["jackknife_t"], ls=":", color="red", lw=1.0,
                   label=f"jackknife at {d['jackknife_t']:.1f} s")
    span = max(float(np.nanmax(np.abs(d["gamma_deg"]))) if d["gamma_deg"].size else 0.0,
               d["limit_deg"])
    ax.set_ylim(-1.1 * span, 1.1 * span)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("hitch angle (deg)")
    ax.grid(True, alpha=0.3)
    ax.set_title(d["title"], fontsize=10)
    ax.legend(loc="best", fontsize=8)
    return fig


def draw_gains(d: dict[str, Any]) -> Any:
    fig = new_figure(8, 6)
    axes = fig.subplots(3, 1, sharex=True)
    for ax, key, colour in zip(axes, ("K1", "ku", "kw"), ("C0", "C1", "C2")):
        ax.step(d["t"], d[key], where="post", color=colour, lw=1.4, label=key)
        ax.set_ylabel(f"{key} (m/s)" if key == "K1" else f"{key} (1/s)")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
        lo, hi = float(np.min(d[key])), float(np.max(d[key]))
        pad = max(0.05 * (hi - lo), 0.05 * abs(hi), 1e-3)
        ax.set_ylim(min(0.0, lo - pad), hi + pad)
    axes[-1].set_xlabel("time (s)")
    axes[0].set_title(d["title"], fontsize=10)
    return fig


def draw_tracking(d: dict[str, Any]) -> Any:
    fig = new_figure(8, 7)
    axes = fig.subplots(3, 1, sharex=True)
    ax = axes[0]
    if d["cross_track_m"] is not None:
        ax.plot(d["t_ctrl"], d["cross_track_m"], color="C0", lw=1.4, label="cross-track error")
    else:
        ax.text(0.5, 0.5, "no MARV_CTRL_STATUS in the log", ha="center", va="center",
                transform=ax.transAxes)
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.set_ylabel("cross-track (m)")
    ax = axes[1]
    if d["u0ref_mps"] is not None:
        ax.step(d["t_ctrl"], d["u0ref_mps"], "--", where="post", color="C3", lw=1.2,
                label="u0 commanded (held between control steps)")
    ax.plot(d["t_state"], d["u0_mps"], color="C0", lw=1.2, label="u0 actual")
    ax.set_ylabel("u0 (m/s)")
    ax = axes[2]
    if d["w0ref_dps"] is not None:
        ax.step(d["t_ctrl"], d["w0ref_dps"], "--", where="post", color="C3", lw=1.2,
                label="\u03c90 commanded")
    ax.plot(d["t_state"], d["w0_dps"], color="C0", lw=1.2, label="\u03c90 actual")
    ax.set_ylabel("\u03c90 (deg/s)")
    axes[-1].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="best", fontsize=8)
    axes[0].set_title(d["title"], fontsize=10)
    return fig


def draw_wheels(d: dict[str, Any]) -> Any:
    fig = new_figure(8, 4.5)
    ax = fig.add_subplot()
    if d["t_cmd"] is not None:
        ax.step(d["t_cmd"], d["left_mps"], where="post", color="C0", lw=1.3,
                label="left command")
        ax.step(d["t_cmd"], d["right_mps"], where="post", color="C1", lw=1.3,
                label="right command")
        off = ~d["enable"]
        if off.any():
            ax.fill_between(d["t_cmd"], 0, 1, where=off, step="post", color="0.85",
                            transform=ax.get_xaxis_transform(), label="drive disabled")
    if d["t_state"] is not None:
        ax.plot(d["t_state"], d["left_actual_mps"], ":", color="C0", lw=1.0, label="left actual")
        ax.plot(d["t_state"], d["right_actual_mps"], ":", color="C1", lw=1.0,
                label="right actual")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("wheel surface speed (m/s)")
    ax.grid(True, alpha=0.3)
    ax.set_title(d["title"], fontsize=10)
    ax.legend(loc="best", fontsize=8)
    return fig


DRAW: dict[str, Callable[[dict[str, Any]], Any]] = {
    "trajectory": draw_trajectory, "hitch_angles": draw_hitch, "gains": draw_gains,
    "tracking": draw_tracking, "wheels": draw_wheels,
}


def figure_path(log: Path, out_dir: Path, key: str, fmt: str) -> Path:
    return out_dir / f"{log.stem}_{key}.{fmt}"


def plot_run(run: RunLog, out_dir: Path, fmt: str = "png",
             notes: list[str] | None = None) -> list[Path]:
    """Write every figure the log has data for; returns the files (notes: what was skipped)."""
    if fmt not in FORMATS:
        raise ValueError(f"format {fmt!r}: one of {', '.join(FORMATS)}")
    run.require_state()
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for key in FIGURES:
        data = DATA[key](run)
        if data is None:
            if notes is not None:
                notes.append(f"{key}: skipped, the log has no "
                             f"{'MARV_CTRL_STATUS' if key == 'gains' else 'MARV_WHEEL_CMD'}")
            continue
        fig = DRAW[key](data)
        path = figure_path(run.path, out_dir, key, fmt)
        fig.savefig(path, format=fmt, dpi=120)
        written.append(path)
    return written


def plot_log(log: str | Path, out_dir: str | Path | None = None, fmt: str = "png",
             strict: bool = True, notes: list[str] | None = None) -> list[Path]:
    """Read `log` and write its figures into out_dir (default: the log's folder)."""
    run = read_log(log, strict=strict)
    if notes is not None:
        notes += [w for w in (run.info.warning, run.partial) if w]
    out = Path(out_dir) if out_dir is not None else Path(log).resolve().parent
    return plot_run(run, out, fmt, notes)


def main(args: argparse.Namespace) -> int:
    """`tools/marv plot`."""
    from marvtools.lcmtypes import TypesNotBuilt

    notes: list[str] = []
    try:
        files = plot_log(args.log, args.out, args.format, strict=not args.partial, notes=notes)
    except LogReadError as exc:
        print(f"tools/marv plot: error: {exc}", file=sys.stderr)
        return 2
    except TypesNotBuilt as exc:
        print(f"tools/marv plot: {exc}", file=sys.stderr)
        return 1
    for note in notes:
        print(f"tools/marv plot: note: {note}", file=sys.stderr)
    for f in files:
        print(f)
    return 0
