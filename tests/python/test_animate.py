"""tools/marv animate: frame timing, the GIF's frames, the command."""
from __future__ import annotations

import io

import numpy as np
import pytest

from marvtools import lcmtypes

pytestmark = pytest.mark.skipif(
    not lcmtypes.available(),
    reason=f"no generated LCM types in {lcmtypes.python_dir()} (build tree missing: "
           "run tools/marv build)")

from logfactory import circle_log, run_tool  # noqa: E402
from marvtools import animate  # noqa: E402
from marvtools.logread import read_log  # noqa: E402


def test_frame_times():
    t = animate.frame_times(0.0, 10.0, fps=5, speed=2)       # 0.4 s of run per frame
    assert len(t) == 26 and t[0] == 0.0 and t[-1] == pytest.approx(10.0)
    assert np.allclose(np.diff(t), 0.4)
    assert len(animate.frame_times(0.0, 10.0, fps=10, speed=1)) == 101
    t = animate.frame_times(2.0, 2.95, fps=10, speed=1)        # 2.0 .. 2.9, and the end
    assert len(t) == 11 and t[-1] == 2.95 and t[-2] == pytest.approx(2.9)
    capped = animate.frame_times(0.0, 100.0, fps=10, speed=1, max_frames=50)
    assert len(capped) == 50 and capped[-1] == 100.0
    with pytest.raises(ValueError):
        animate.frame_times(0, 1, fps=0, speed=1)


def test_state_index_takes_the_last_state_not_after_the_frame():
    ts = np.array([0.0, 0.1, 0.2, 0.3])
    assert list(animate.state_index(ts, np.array([0.0, 0.05, 0.1, 0.29, 5.0]))) == [0, 0, 1, 2, 3]


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("anim")
    return circle_log(d / "short.lcmlog", duration_s=4.0, rate_hz=20.0)


def test_gif_has_the_expected_frames(short_run, tmp_path):
    from PIL import Image

    run = read_log(short_run.path)
    out = tmp_path / "a.gif"
    seen = []
    n = animate.animate_run(run, out, fps=5, speed=1, dpi=50,
                            progress=lambda done, total: seen.append((done, total)))
    assert n == 21                                            # 0, 0.2, ..., 4.0 s
    assert seen[0] == (1, 21) and seen[-1] == (21, 21)
    with Image.open(out) as im:
        assert im.format == "GIF" and im.n_frames == 21
        w, h = animate.figure_size(animate.frame_plan(run, 5, 1)["limits"])
        assert w == 6.0 and im.width == 300 and abs(im.height - 50 * h) <= 1   # 50 dpi
        assert im.info["duration"] == 200
        im.seek(20)
        assert im.info["duration"] == animate.HOLD_LAST_MS          # the final pose lingers
        im.seek(0)
        first = np.asarray(im.convert("RGB"), dtype=int)
        im.seek(20)
        last = np.asarray(im.convert("RGB"), dtype=int)
    assert (np.abs(first - last).sum(axis=2) > 0).mean() > 0.005    # the chain moved


def test_frame_plan_covers_the_chain_and_the_path(short_run):
    run = read_log(short_run.path)
    plan = animate.frame_plan(run, fps=5, speed=1)
    x0, x1, y0, y1 = plan["limits"]
    st = run.state
    assert x0 < st["x"].min() and x1 > st["x"].max() and y0 < st["y"].min() and y1 > st["y"].max()
    assert x0 < -2.0 and x1 > 2.0                              # the whole circle r = 2
    assert list(plan["index"][:3]) == [0, 4, 8]                # 20 Hz states, 0.2 s frames


def test_mp4_without_ffmpeg_says_so(short_run, tmp_path, monkeypatch):
    monkeypatch.setattr(animate, "ffmpeg_available", lambda: False)
    with pytest.raises(animate.AnimateError, match="ffmpeg"):
        animate.animate_run(read_log(short_run.path), tmp_path / "a.mp4")


@pytest.mark.skipif(not animate.ffmpeg_available(), reason="ffmpeg not installed")
def test_mp4(short_run, tmp_path):
    out = tmp_path / "a.mp4"
    animate.animate_run(read_log(short_run.path), out, fps=5, speed=2, dpi=40)
    assert out.stat().st_size > 1000


def test_progress_only_on_a_terminal(monkeypatch):
    monkeypatch.setattr("sys.stderr", io.StringIO())
    assert animate._terminal_progress("x") is None

    class Tty(io.StringIO):
        def isatty(self):
            return True

    tty = Tty()
    monkeypatch.setattr("sys.stderr", tty)
    show = animate._terminal_progress("animate")
    show(1, 4)
    show(4, 4)
    assert tty.getvalue() == "\ranimate: frame 1/4 (25%)\ranimate: frame 4/4 (100%)\n"


def test_animate_command(short_run, tmp_path):
    from PIL import Image

    out = tmp_path / "sub" / "c.gif"
    r = run_tool("animate", str(short_run.path), "--out", str(out), "--fps", "4", "--speed",
                 "2", "--dpi", "40")
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith(f"{out} (9 frames")            # 0, 0.5, ..., 4.0 s
    assert "frame" not in r.stderr                             # no progress without a terminal
    with Image.open(out) as im:
        assert im.n_frames == 9


@pytest.mark.parametrize("args", [["--out", "x.png"], ["--fps", "0", "--out", "x.gif"], []])
def test_animate_usage_errors(short_run, args):
    r = run_tool("animate", str(short_run.path), *args)
    assert r.returncode == 2 and "usage: tools/marv animate" in r.stderr


def test_animate_bad_log_exits_2(tmp_path):
    r = run_tool("animate", str(tmp_path / "none.lcmlog"), "--out", str(tmp_path / "x.gif"))
    assert r.returncode == 2 and "no such file" in r.stderr
