"""`tools/marv soak`: the analysis (memory slope, warm-up, the controller's counts), its usage
errors, and a short real run (12 s) whose report holds every figure. The 30-minute soak itself
is not part of the suite (figures in docs/faults.md and the issue's notes)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from marvtools import ROOT, build_dir, soak


def test_slope_is_the_least_squares_fit():
    # 2 KiB every 60 s = 120 KiB/h exactly, with noise that sums to zero around the line
    xs = [(60.0 * k, 1000 + 2 * k + (1 if k % 2 else -1)) for k in range(20)]
    assert soak.slope_per_hour(xs) == pytest.approx(120.0, rel=0.05)
    assert soak.slope_per_hour([(0.0, 5)]) == 0.0
    assert soak.slope_per_hour([(1.0, 5), (1.0, 9)]) == 0.0      # no time spread


def test_memory_summary_skips_the_warm_up():
    xs = [(0.0, 100), (30.0, 900), (60.0, 1000), (120.0, 1000), (180.0, 1010)]
    m = soak.memory_summary({"marv_sim": xs})["marv_sim"]
    assert m["rss_start_kib"] == 100 and m["rss_after_warmup_kib"] == 1000
    assert m["rss_end_kib"] == 1010 and m["growth_after_warmup_kib"] == 10
    assert m["rss_peak_kib"] == 1010 and m["samples"] == 5
    assert m["slope_kib_per_hour"] == pytest.approx(10 / 120 * 3600 * 0.857, rel=0.2)


def test_controller_counts_are_read_per_stream():
    text = ("marv_controller: received WHEEL_ODOM 902 ok, 3 missed, 1 resyncs (rejected: ...), "
            "HITCH 900 ok, 7 missed, 1 resyncs (rejected: 0 length)\n")
    assert soak.controller_missed(text) == {"WHEEL_ODOM": 3, "HITCH": 7}


def _marv(*args: str, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, MARV_NO_SETUP="1", PYTHONPATH=str(ROOT / "tools"))
    return subprocess.run([sys.executable, "-m", "marvtools", "soak", *args], capture_output=True,
                          text=True, env=env, cwd=ROOT, timeout=timeout)


@pytest.mark.parametrize("args,words", [
    (["--minutes", "0"], "--minutes must be > 0"),
    (["--minutes", "1", "--bus", "uml"], "measures its processes on this host"),
    (["--minutes", "1", "--scenario", "/no/such.json"], "no such file"),
    ([], "--minutes"),
])
def test_usage_errors(args, words):
    r = _marv(*args)
    assert r.returncode == 2 and words in r.stderr and "Traceback" not in r.stderr, r.stderr


@pytest.mark.skipif(not (build_dir() / "sim_host" / "marv_sim").exists(), reason="not built")
def test_a_short_soak_reports_every_figure(tmp_path: Path):
    r = _marv("--minutes", "0.2", "--sample-s", "1", "--out", str(tmp_path))
    assert r.returncode == 0, r.stdout + r.stderr
    rep = json.loads((tmp_path / "soak.json").read_text())
    assert rep["outcome"]["sim_time_s"] == pytest.approx(12.0, abs=0.1)
    w = rep["frames"]["wheel_cmd_at_drive"]
    assert w["accepted"] >= 115 and w["missed"] == 0 and w["bad_crc"] == 0
    assert rep["frames"]["missed_at_controller"] == {"WHEEL_ODOM": 0, "HITCH": 0}
    # each process was sampled about once a second, and its RSS is a plausible size
    for prog in ("marv_sim", "marv_controller", "lcm-logger"):
        m = rep["memory"][prog]
        assert m["samples"] >= 8, (prog, m)
        assert 500 < m["rss_end_kib"] < 200_000, (prog, m)
    assert rep["timing"]["sensor_to_command_ms"]["p50"] is not None
    assert "soak: 0.2 min on pty" in r.stdout and "memory marv_controller" in r.stdout
