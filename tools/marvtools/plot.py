"""`tools/marv plot LOG`: the figures of a run, from its LCM log.

Five figures (file names LOGSTEM_<key>.<format>, written next to the log or into --out):
  trajectory    the path, the control point's and the tractor's trajectories, snapshots of the
                chain drawn to scale every few seconds (the paper's Fig. 3)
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
        x0, y0 = snap["shapes"].axle_points[0]
        ax.annotate(f"{snap['t']:.0f} s", (x0, y0), xytext=(4, 4), textcoords="offset points",
                    fontsize=7, color="0.2")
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
    return fig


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
