"""The programs are valgrind-clean in a short live run (issue 15): marv_sim live and
marv_controller, both under memcheck, close the loop over SLCAN on a pty for 5 s with LCM
publishing: no invalid access, no use of uninitialised memory, no definitely lost block,
and the run itself is whole (every period commanded)."""
from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from marvtools import build_dir

SIM = build_dir() / "sim_host" / "marv_sim"
CTL = build_dir() / "firmware" / "port" / "linux" / "marv_controller"
pytestmark = [
    pytest.mark.skipif(shutil.which("valgrind") is None, reason="no valgrind (tools/marv setup)"),
    pytest.mark.skipif(not (SIM.exists() and CTL.exists()), reason="programs not built"),
]

VG = ["valgrind", "--error-exitcode=99", "--leak-check=full", "--errors-for-leak-kinds=definite",
      "--track-origins=yes"]
CIRCLE = {
    "name": "vg_circle", "path": {"type": "circle", "r_m": 3.0}, "speed_mps": -0.35,
    "duration_s": 5, "method": "best", "sensors": "encoders",
    "initial": {"x_m": 3.3, "y_m": 0.0, "heading_deg": 90.0, "gamma1_deg": 0.0, "gamma2_deg": 0.0},
}


def _summary(text: str) -> tuple[int, int]:
    """(errors, definitely lost bytes) from memcheck's report."""
    err = re.findall(r"ERROR SUMMARY: (\d+) errors", text)
    lost = re.findall(r"definitely lost: ([\d,]+) bytes", text)
    assert err, text[-2000:]
    return int(err[-1]), int(lost[-1].replace(",", "")) if lost else 0


def test_live_run_under_memcheck(tmp_path: Path) -> None:
    scen = tmp_path / "circle.json"
    scen.write_text(json.dumps(CIRCLE))
    url = f"udpm://239.255.76.67:{7100 + os.getpid() % 200}?ttl=0"
    sim = subprocess.Popen([*VG, str(SIM), "live", str(scen), "--bus", "pty", "--lcm", url,
                            "--stats", "--json", str(tmp_path / "res.json")],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    ctl = None
    try:
        assert sim.stdout is not None
        first = sim.stdout.readline().split()
        assert first[:1] == ["PTY"], first
        ctl = subprocess.Popen([*VG, str(CTL), "--serial", first[1], "--scenario", str(scen),
                                "--duration", "7"], stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True)
        sim_out, sim_err = sim.communicate(timeout=180)
        ctl_out, _ = ctl.communicate(timeout=60)
    finally:
        for p in (ctl, sim):
            if p is not None and p.poll() is None:
                p.kill()
                p.wait()
    assert sim.returncode == 0, sim_err[-2000:]
    assert ctl.returncode == 0, ctl_out[-2000:]
    assert _summary(sim_err) == (0, 0), sim_err[-3000:]
    assert _summary(ctl_out) == (0, 0), ctl_out[-3000:]
    res = json.loads((tmp_path / "res.json").read_text())
    assert res["sim_time_s"] == pytest.approx(5.0, abs=0.05) and not res["jackknife"]
    stats = [json.loads(ln) for ln in sim_err.splitlines() if ln.startswith("{")][-1]
    # 10 Hz for ~5 s even under memcheck, every frame good
    assert stats["wheel_cmd"]["accepted"] >= 40, stats
    assert stats["wheel_cmd"]["bad_crc"] == stats["wheel_cmd"]["stale"] == 0, stats
