"""The paper's scenarios as tests: outcomes asserted against docs/reproduction.md.

Literal reading (scenarios/paper_{a,b,c}.json, the chain facing the direction its rear point
must travel): every case jackknifes within 2 s with and without the gain adjustment (the
paper's claim does not reproduce; the chain must fold past 90 deg to turn round).
Perpendicular start (scenarios/paper_{a,b,c}_perp.json): with the adjustment all three complete
the 90-s run with max|gamma| below 80 deg and millimetre tracking; without it every case fails
(jackknife, or the supervisor's predictive jackknife stop) within 2 s: the paper's claim.
Our method `best` completes all six (issue 12), the literal ones included.
"""
from __future__ import annotations

import pytest

from marvtools import ROOT, build_dir, simrun

EXE = build_dir() / "sim_host" / "marv_sim"
pytestmark = pytest.mark.skipif(not EXE.exists(), reason=f"{EXE} not built")


def run(name: str, method: str) -> dict:
    return simrun.run_case(str(ROOT / "scenarios" / f"{name}.json"), 0, method, exe=str(EXE))


@pytest.mark.parametrize("case", ["a", "b", "c"])
@pytest.mark.parametrize("method", ["paper", "fixed"])
def test_literal_configurations_jackknife_with_both_methods(case: str, method: str) -> None:
    r = run(f"paper_{case}", method)
    assert r["jackknife"] is True
    assert 0.5 < r["jackknife_time_s"] < 2.0
    assert max(r["max_abs_gamma_deg"]) >= 90.0


@pytest.mark.parametrize("case", ["a", "b", "c"])
def test_perpendicular_configurations_succeed_with_the_adjustment(case: str) -> None:
    r = run(f"paper_{case}_perp", "paper")
    assert r["jackknife"] is False and r["final_mode"] == "following"
    assert r["sim_time_s"] == pytest.approx(90.0)
    assert 60.0 < max(r["max_abs_gamma_deg"]) < 80.0       # "very close to 90 deg" at the start
    assert r["rms_cross_track_m"] < 0.005
    assert r["progress_m"] < -28.0                           # ~0.35 m/s for 90 s
    assert r["gain_active_steps"] > 0 and r["min_K1"] < 0.8  # the gains did drop


@pytest.mark.parametrize("case", ["a", "b", "c"])
def test_perpendicular_configurations_fail_without_it(case: str) -> None:
    r = run(f"paper_{case}_perp", "fixed")
    failed_at = r["jackknife_time_s"] if r["jackknife"] else r["fault_time_s"]
    assert r["jackknife"] or r["final_mode"] == "fault"
    assert 0.5 < failed_at < 2.0
    assert abs(r["progress_m"]) < 1.0


@pytest.mark.parametrize("name", [f"paper_{c}{s}" for s in ("", "_perp") for c in "abc"])
def test_best_completes_all_six(name: str) -> None:
    r = run(name, "best")
    assert r["completed"] is True
    assert r["jackknife"] is False and r["final_mode"] == "following"
    assert r["sim_time_s"] == pytest.approx(90.0)
    # no hitch comes within 15 deg of the jackknife limit (90 deg)
    assert max(r["max_abs_gamma_deg"]) < 75.0
    assert r["rms_cross_track_m"] < 0.005
    assert r["progress_m"] < -0.7 * 0.35 * 90.0
