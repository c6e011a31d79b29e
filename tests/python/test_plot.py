"""tools/marv plot: the data going into each figure, checked against logs of known content."""
from __future__ import annotations

import math

import numpy as np
import pytest

from marvtools import geometry, lcmtypes

pytestmark = pytest.mark.skipif(
    not lcmtypes.available(),
    reason=f"no generated LCM types in {lcmtypes.python_dir()} (build tree missing: "
           "run tools/marv build)")

from logfactory import B, L, L0, LH, circle_log, k1_profile, run_tool  # noqa: E402
from marvtools import plot  # noqa: E402
from marvtools.logread import read_log  # noqa: E402

R = 1.75


@pytest.fixture(scope="module")
def circle(tmp_path_factory):
    d = tmp_path_factory.mktemp("plot")
    c = circle_log(d / "ring.lcmlog", radius=R, duration_s=30.0, rate_hz=10.0,
                   gammas_deg=(15.0, -25.0), jackknife_after_s=27.0,
                   extra_scenario={"jackknife_deg": 85.0})
    return c, read_log(c.path)


# --- figure 1: path, trajectories, chain snapshots -------------------------------------------

def test_trajectory_control_point_and_path_have_the_known_radius(circle):
    _, run = circle
    d = plot.trajectory_data(run)
    assert np.allclose(np.hypot(d["control"][:, 0], d["control"][:, 1]), R, atol=1e-12)
    assert np.allclose(np.hypot(d["path"][:, 0], d["path"][:, 1]), R, atol=1e-12)
    # the path is the whole circle (counter-clockwise), the run covers 0.35 * 30 m of it
    angles = np.unwrap(np.arctan2(d["path"][:, 1], d["path"][:, 0]))
    assert angles[-1] - angles[0] == pytest.approx(2 * math.pi)
    arc = np.sum(np.hypot(*np.diff(d["control"], axis=0).T))
    assert arc == pytest.approx(0.35 * 30.0, rel=1e-3)
    # with constant hitch angles the tractor runs on a circle too, outside the control point's
    rt = np.hypot(d["tractor"][:, 0], d["tractor"][:, 1])
    assert np.ptp(rt) < 1e-9 and rt[0] > R
    assert "circle_test" in d["title"] and "paper" in d["title"]
    assert d["path_label"] == f"circle r = {R} m"


def test_snapshots_are_drawn_to_scale(circle):
    c, run = circle
    d = plot.trajectory_data(run)
    snaps = d["snapshots"]
    assert 3 <= len(snaps) <= 10
    times = [s["t"] for s in snaps]
    assert times[0] == 0.0 and times[-1] == pytest.approx(30.0)
    assert np.allclose(np.diff(times[:-1]), d["snapshot_every_s"])
    for s in snaps:
        sh = s["shapes"]
        k = s["index"]
        exp = c.states[k]
        a, h = sh.axle_points, sh.hitches
        assert np.allclose(a[:, 0], exp["x"]) and np.allclose(a[:, 1], exp["y"])
        # every length of the chain: L0, L1, L1_0, L2, b (docs/controller.md)
        assert np.linalg.norm(a[0] - h[0]) == pytest.approx(L0)
        assert np.linalg.norm(h[0] - a[1]) == pytest.approx(L[0])
        assert np.linalg.norm(a[1] - h[1]) == pytest.approx(LH[0])
        assert np.linalg.norm(h[1] - a[2]) == pytest.approx(L[1])
        assert np.linalg.norm(a[2] - sh.control) == pytest.approx(B)
        assert np.hypot(*sh.control) == pytest.approx(R)
        # the tractor body is the P3-DX's 455 x 381 mm rectangle around its axle
        body = sh.bodies[0]
        sides = sorted(np.linalg.norm(body - np.roll(body, 1, axis=0), axis=1))
        assert sides == pytest.approx([0.381, 0.381, 0.455, 0.455])
        assert np.allclose(body.mean(axis=0), a[0])
        assert len(sh.bodies) == 3 and len(sh.wheels) == 6
        # each hitch joins two links: the front element's and the trailer's drawbar
        ends = [bar[1] for bar in sh.bars]
        for hitch in h:
            assert sum(np.linalg.norm(e - hitch) < 1e-9 for e in ends) == 2
    assert d["jackknife"]["t"] == pytest.approx(27.0)


def test_snapshot_interval_is_a_nice_number():
    assert plot.snapshot_interval(90.0) == 10.0
    assert plot.snapshot_interval(90.0, min_spacing_s=12.0) == 15.0
    assert plot.snapshot_interval(8.0) == 1.0


def test_lemniscate_line_polyline_paths():
    x, y = geometry.sample_path({"type": "lemniscate", "a_m": 2.0})
    # the Bernoulli lemniscate: (x^2 + y^2)^2 = a^2 (x^2 - y^2), half-width a
    assert np.allclose((x**2 + y**2) ** 2, 4.0 * (x**2 - y**2), atol=1e-12)
    assert x.max() == pytest.approx(2.0) and x.min() == pytest.approx(-2.0)
    around = np.array([[0.0, 0.0], [5.0, 5.0]])
    x, y = geometry.sample_path({"type": "line", "x0_m": 1.0, "y0_m": 0.0,
                                 "heading_deg": 90.0}, around=around)
    assert np.allclose(x, 1.0) and y.min() <= -1.0 and y.max() >= 6.0
    x, y = geometry.sample_path({"type": "polyline", "points": [[0, 0], [1, 0], [1, 2]]})
    assert list(x) == [0, 1, 1] and list(y) == [0, 0, 2]
    with pytest.raises(geometry.PathSpecError):
        geometry.sample_path({"type": "spiral"})
    with pytest.raises(geometry.PathSpecError):
        geometry.sample_path(None)


# --- figure 2: hitch angles --------------------------------------------------------------------

def test_hitch_angles_and_jackknife_bounds(circle):
    _, run = circle
    d = plot.hitch_data(run)
    assert d["gamma_deg"].shape == (301, 2)
    assert np.allclose(d["gamma_deg"][:, 0], 15.0) and np.allclose(d["gamma_deg"][:, 1], -25.0)
    assert d["labels"] == ["\u03b31", "\u03b32"]
    assert d["bounds_deg"] == (85.0, -85.0)           # the scenario's jackknife_deg
    assert d["jackknife_t"] == pytest.approx(27.0)


def test_default_bounds_are_90_deg(tmp_path):
    c = circle_log(tmp_path / "plain.lcmlog", duration_s=2.0)
    d = plot.hitch_data(read_log(c.path))
    assert d["bounds_deg"] == (90.0, -90.0) and d["jackknife_t"] is None


# --- figure 3: gains ---------------------------------------------------------------------------

def test_gains_follow_the_known_profile(circle):
    _, run = circle
    d = plot.gains_data(run)
    t = d["t"]
    assert np.allclose(d["K1"], [k1_profile(x) for x in t])
    inside = (t >= 5.0) & (t < 10.0)
    # eqs 26-28 at omega0ref = 30 deg/s: K1 0.8/1.45, ku 4/7, kw 4/4
    assert np.allclose(d["K1"][inside], 0.8 / 1.45) and np.allclose(d["K1"][~inside], 0.8)
    assert np.allclose(d["ku"][inside], 4.0 / 7.0) and np.allclose(d["ku"][~inside], 4.0)
    assert np.allclose(d["kw"][inside], 1.0) and np.allclose(d["kw"][~inside], 4.0)
    assert inside.sum() == 50


def test_no_ctrl_status_no_gains_figure(tmp_path):
    c = circle_log(tmp_path / "noctrl.lcmlog", duration_s=2.0, with_ctrl=False)
    run = read_log(c.path)
    assert plot.gains_data(run) is None
    notes: list[str] = []
    files = plot.plot_run(run, tmp_path / "figs", "png", notes)
    assert [f.name for f in files] == ["noctrl_trajectory.png", "noctrl_hitch_angles.png",
                                       "noctrl_tracking.png", "noctrl_wheels.png"]
    assert any("MARV_CTRL_STATUS" in n for n in notes)
    assert plot.tracking_data(run)["cross_track_m"] is None


# --- figures 4 and 5: tracking, wheels ---------------------------------------------------------

def test_tracking_and_wheel_data(circle):
    _, run = circle
    d = plot.tracking_data(run)
    w = 0.35 / R
    assert np.allclose(d["cross_track_m"], 0.01 * np.sin(d["t_ctrl"]))
    assert np.allclose(d["u0ref_mps"], -0.35 * 1.02) and np.allclose(d["u0_mps"], -0.35)
    assert np.allclose(d["w0ref_dps"], math.degrees(w * 1.1))
    assert np.allclose(d["w0_dps"], math.degrees(w))
    wd = plot.wheel_data(run)
    assert np.allclose(wd["left_mps"], -0.35 + 0.1 * wd["t_cmd"] / 30.0)
    assert np.allclose(wd["right_mps"], -0.40)
    assert wd["enable"][:-1].all() and not wd["enable"][-1]
    assert np.allclose(wd["left_actual_mps"], -0.30)


# --- files -------------------------------------------------------------------------------------

def test_plot_log_writes_the_five_figures(circle, tmp_path):
    from PIL import Image

    c, _ = circle
    files = plot.plot_log(c.path, tmp_path, "png")
    assert [f.name for f in files] == [f"ring_{k}.png" for k in plot.FIGURES]
    for f in files:
        with Image.open(f) as im:
            assert im.width >= 600 and im.height >= 400
    svg = plot.plot_log(c.path, tmp_path, "svg")
    assert all(f.read_text().lstrip().startswith("<?xml") for f in svg)


def test_plot_command(tmp_path):
    c = circle_log(tmp_path / "cli.lcmlog", duration_s=3.0)
    r = run_tool("plot", str(c.path), "--out", str(tmp_path / "figs"), "--format", "pdf")
    assert r.returncode == 0, r.stderr
    printed = r.stdout.split()
    assert printed == [str(tmp_path / "figs" / f"cli_{k}.pdf") for k in plot.FIGURES]
    assert all((tmp_path / "figs" / f"cli_{k}.pdf").read_bytes()[:4] == b"%PDF"
               for k in plot.FIGURES)


def test_plot_command_usage_errors():
    assert run_tool("plot").returncode == 2
    r = run_tool("plot", "x.lcmlog", "--format", "gif")
    assert r.returncode == 2 and "invalid choice" in r.stderr


def test_reversing_from_the_drive_key_else_the_speed_sign():
    from types import SimpleNamespace

    from marvtools.logread import RunInfo

    def run(scenario):
        return SimpleNamespace(info=RunInfo(scenario=scenario), state=None)

    assert plot.is_reversing(run({"speed_mps": -0.35}))
    assert not plot.is_reversing(run({"speed_mps": 0.35}))
    # "drive" wins over the speed's sign: a polyline backed from its first waypoint
    assert plot.is_reversing(run({"speed_mps": 0.35, "drive": "reverse"}))
    assert not plot.is_reversing(run({"speed_mps": -0.35, "drive": "forward"}))


# --- time labels of the snapshots: each one readable -------------------------------------------

def _label_boxes(fig, dpi=None):
    """Window extents (from the figure's renderer) of the snapshot time labels, and the axes'."""
    if dpi is not None:
        fig.set_dpi(dpi)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    ax = fig.axes[0]
    labels = [t for t in ax.texts if t.get_gid() == plot.TIME_LABEL_GID]
    return labels, [t.get_window_extent(renderer) for t in labels], ax.get_window_extent(renderer)


def _overlapping(boxes):
    return [(i, j) for i in range(len(boxes)) for j in range(i + 1, len(boxes))
            if boxes[i].overlaps(boxes[j])]


def _old_placement(fig, d):
    """The placement before issue 14: every label 4 points up-right of its tractor axle."""
    ax = fig.axes[0]
    for t in [t for t in ax.texts if t.get_gid() in (plot.TIME_LABEL_GID, plot.TIME_LEADER_GID)]:
        t.remove()
    for snap in d["snapshots"]:
        x0, y0 = snap["shapes"].axle_points[0]
        ax.annotate(f"{snap['t']:.0f} s", (x0, y0), xytext=(4, 4), textcoords="offset points",
                    fontsize=7, color="0.2", gid=plot.TIME_LABEL_GID)


@pytest.fixture(scope="module")
def paper_b_perp(tmp_path_factory):
    """paper_b_perp under paper (90 s, three laps: snapshots 30 s apart sit at the same places)."""
    from marvtools import ROOT, simrun

    try:
        simrun.sim_binary()
    except simrun.SimError as exc:
        pytest.skip(str(exc))
    log = tmp_path_factory.mktemp("bperp") / "paper_b_perp_paper.lcmlog"
    simrun.run_case(str(ROOT / "scenarios" / "paper_b_perp.json"), 0, "paper", log=str(log))
    return read_log(log)


def test_time_labels_of_paper_b_perp_do_not_overlap(paper_b_perp):
    d = plot.trajectory_data(paper_b_perp)
    assert len(d["snapshots"]) == 10                  # 0, 10, ..., 90 s
    fig = plot.draw_trajectory(d)
    labels, boxes, axes_box = _label_boxes(fig)
    assert [t.get_text() for t in labels] == [f"{s['t']:.0f} s" for s in d["snapshots"]]
    assert _overlapping(boxes) == []
    for b in boxes:                                    # inside the axes, off its edges
        assert axes_box.x0 <= b.x0 and b.x1 <= axes_box.x1
        assert axes_box.y0 <= b.y0 and b.y1 <= axes_box.y1
    # the legend stays where it was, off the labels
    renderer = fig.canvas.get_renderer()
    legend = fig.axes[0].get_legend().get_window_extent(renderer)
    assert not any(legend.overlaps(b) for b in boxes)
    # at the resolution the files are written with too
    _, boxes120, _ = _label_boxes(fig, dpi=120)
    assert _overlapping(boxes120) == []
    # the old placement overlapped here (e.g. 40 s and 70 s, 20 s, 50 s and 80 s)
    fig_old = plot.draw_trajectory(d)
    _old_placement(fig_old, d)
    _, old_boxes, _ = _label_boxes(fig_old)
    assert len(_overlapping(old_boxes)) >= 3


def test_labels_at_one_place_are_spread_out():
    """Eight labels anchored at the same point (the worst case) all get boxes of their own,
    inside the axes, and each moved label has a leader line to the point."""
    fig = plot.new_figure(5, 4)
    ax = fig.add_subplot()
    ax.set_xlim(-1, 1)
    ax.set_ylim(-1, 1)
    line = np.column_stack([np.linspace(-1, 1, 50), np.zeros(50)])
    ax.plot(line[:, 0], line[:, 1])
    labels = plot.place_time_labels(fig, ax, [(f"{k} s", (0.9, 0.0)) for k in range(8)],
                                    avoid_path=line)
    assert len(labels) == 8
    _, boxes, axes_box = _label_boxes(fig)
    assert _overlapping(boxes) == []
    assert all(axes_box.x0 <= b.x0 and b.x1 <= axes_box.x1 for b in boxes)
    # none of them crosses the path line when there is room off it
    from matplotlib.path import Path as MplPath

    path_disp = MplPath(ax.transData.transform(line))
    assert not any(path_disp.intersects_bbox(b, filled=False) for b in boxes)
    # a leader line for each label whose box ends more than 6 points from the point
    px, py = ax.transData.transform((0.9, 0.0))
    to_pt = 72.0 / fig.dpi
    far = [b for b in boxes
           if math.hypot(min(max(px, b.x0), b.x1) - px, min(max(py, b.y0), b.y1) - py) * to_pt
           > 9.0]
    leaders = [t for t in ax.texts if t.get_gid() == plot.TIME_LEADER_GID]
    assert len(far) >= 5 and len(far) <= len(leaders) <= 8
