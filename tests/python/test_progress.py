"""marvtools.progress: bars on a terminal (tqdm), nothing at all elsewhere; and the live run's
bar (`tools/marv run`), seen on a real pseudo-terminal."""
from __future__ import annotations

import io
import json
import os
import pty
import re
import select
import subprocess
import sys
import time
from pathlib import Path

import pytest

from marvtools import ROOT, build_dir, progress


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_quiet_when_not_a_terminal(monkeypatch):
    monkeypatch.delenv("MARV_PROGRESS", raising=False)
    s = io.StringIO()
    with progress.bar(total=3, desc="sweep", unit="run", stream=s) as b:
        for _ in range(3):
            b.update()
    with progress.stage("demo: x", stream=s):
        pass
    with progress.clock(0.3, "[run] x", stream=s, interval_s=0.05):
        time.sleep(0.35)
    assert s.getvalue() == ""


def test_a_bar_on_a_terminal(monkeypatch):
    monkeypatch.delenv("MARV_PROGRESS", raising=False)
    s = _Tty()
    with progress.bar(total=3, desc="sweep", unit="run", stream=s) as b:
        for _ in range(3):
            b.update()
    text = s.getvalue()
    assert "sweep" in text and "3/3" in text and "100%" in text


def test_forced_off_and_on(monkeypatch):
    monkeypatch.setenv("MARV_PROGRESS", "0")
    assert not progress.enabled(_Tty())
    monkeypatch.setenv("MARV_PROGRESS", "1")
    assert progress.enabled(io.StringIO())


def test_the_clock_follows_the_wall_clock(monkeypatch):
    monkeypatch.delenv("MARV_PROGRESS", raising=False)
    s = _Tty()
    with progress.clock(2.0, "[run] x", stream=s, interval_s=0.05):
        time.sleep(1.1)
    frames = [f for f in s.getvalue().replace("\n", "\r").split("\r") if "[run] x" in f]
    # the bar moved while the block ran: it showed 1 s of 2 before the end (the block ended
    # at 1.1 s, so the last frame shows 1/2 s, not 2/2: the bar does not pretend)
    assert any(" 1/2 s" in f for f in frames), frames
    assert not any(" 2/2 s" in f for f in frames), frames


SIM = build_dir() / "sim_host" / "marv_sim"
CTL = build_dir() / "firmware" / "port" / "linux" / "marv_controller"


@pytest.mark.skipif(not (SIM.exists() and CTL.exists()), reason="programs not built")
def test_a_live_run_shows_a_bar_on_a_terminal_only(tmp_path: Path):
    scen = ROOT / "scenarios" / "paper_a_perp.json"
    env = dict(os.environ, MARV_NO_SETUP="1", PYTHONPATH=str(ROOT / "tools"),
               LCM_DEFAULT_URL=f"udpm://239.255.76.67:{7500 + os.getpid() % 200}?ttl=0")
    env.pop("MARV_PROGRESS", None)
    cmd = [sys.executable, "-m", "marvtools", "run", str(scen), "--bus", "pty",
           "--duration", "3"]
    # stderr on a pseudo-terminal: a bar; stdout (a pipe) keeps the result lines alone
    master, slave = pty.openpty()
    p = subprocess.Popen([*cmd, "--out", str(tmp_path / "tty")], stdout=subprocess.PIPE,
                         stderr=slave, text=True, env=env, cwd=ROOT)
    os.close(slave)
    seen = b""
    while True:
        r, _, _ = select.select([master], [], [], 30)
        if not r:
            break
        try:
            chunk = os.read(master, 4096)
        except OSError:
            break
        if not chunk:
            break
        seen += chunk
    out, _ = p.communicate(timeout=60)
    os.close(master)
    assert p.returncode == 0, out
    tty_text = seen.decode(errors="replace")
    assert "[run] paper_a_perp" in tty_text and "/3 s" in tty_text, tty_text
    assert "paper_a_perp [paper]:" in out and "%|" not in out
    # not a terminal: no bar anywhere
    r = subprocess.run([*cmd, "--out", str(tmp_path / "pipe")], capture_output=True, text=True,
                       env=env, cwd=ROOT, timeout=60)
    assert r.returncode == 0, r.stderr
    assert "%|" not in r.stderr and "/3 s" not in r.stderr, r.stderr
    assert json.loads((tmp_path / "pipe" / "result.json").read_text())["sim_time_s"] == \
        pytest.approx(3.0, abs=0.05)


def test_a_stage_line_moves_while_the_stage_runs(monkeypatch):
    monkeypatch.delenv("MARV_PROGRESS", raising=False)
    s = _Tty()
    with progress.stage("demo: x", stream=s, interval_s=0.1):
        time.sleep(2.3)
    frames = [f for f in s.getvalue().replace("\n", "\r").split("\r") if "demo: x" in f]
    # refreshed while it ran: the elapsed time went past 00:01 before the stage ended
    assert any("00:02" in f for f in frames), frames
    assert re.search(r"demo: x \(2\.\d s\)", s.getvalue()), frames
