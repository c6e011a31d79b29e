"""A `tools/marv` command killed with SIGTERM (a `kill`, a CI job's timeout) stops the
processes it started before it exits (exit 143), like after Ctrl-C: a live run's marv_sim,
marv_controller and lcm-logger run in sessions of their own and would otherwise keep running
(found when a soak was stopped with `kill`)."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from marvtools import ROOT, build_dir

SIM = build_dir() / "sim_host" / "marv_sim"
pytestmark = pytest.mark.skipif(not SIM.exists(), reason="marv_sim not built")


def children(pid: int) -> dict[int, str]:
    out = {}
    for p in Path("/proc").iterdir():
        if not p.name.isdigit():
            continue
        try:
            stat = (p / "stat").read_text()
        except OSError:
            continue
        name = stat[stat.index("(") + 1:stat.rindex(")")]
        ppid = int(stat[stat.rindex(")") + 2:].split()[1])
        if ppid == pid:
            out[int(p.name)] = name
    return out


def alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat[stat.rindex(")") + 2] != "Z"


def test_sigterm_stops_a_live_runs_processes(tmp_path: Path) -> None:
    env = dict(os.environ, MARV_NO_SETUP="1", PYTHONPATH=str(ROOT / "tools"))
    url = f"udpm://239.255.76.67:{7300 + os.getpid() % 150}?ttl=0"
    p = subprocess.Popen([sys.executable, "-m", "marvtools", "run", "scenarios/paper_a_perp.json",
                          "--bus", "pty", "--duration", "60", "--lcm", url,
                          "--out", str(tmp_path / "run")], cwd=ROOT, env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 30
        kids: dict[int, str] = {}
        while time.monotonic() < deadline:
            kids = children(p.pid)
            if {"marv_sim", "marv_controller"} <= set(kids.values()) and \
                    any(n.startswith("lcm-logger") for n in kids.values()):
                break
            assert p.poll() is None, p.communicate()
            time.sleep(0.2)
        else:
            pytest.fail(f"the run's processes did not all start: {kids}")
        time.sleep(1.0)
        p.send_signal(signal.SIGTERM)
        out, err = p.communicate(timeout=30)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and any(alive(k) for k in kids):
        time.sleep(0.1)
    left = {k: n for k, n in kids.items() if alive(k)}
    for k in left:   # never leave them behind, whatever the outcome
        os.kill(k, signal.SIGKILL)
    assert not left, f"still running after the SIGTERM: {left}"
    assert p.returncode == 143, (out, err)
    assert "terminated (SIGTERM)" in err
