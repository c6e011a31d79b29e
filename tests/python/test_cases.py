"""`tools/marv cases` (the seeded case sets near/any) and `tools/marv results` (the table
driver): distributions, determinism, valid 3-trailer cases, usage errors, a small closed-loop
check of the near set, and the results files on a tiny configuration."""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from marvtools import ROOT, build_dir, cases, simrun

EXE = build_dir() / "sim_host" / "marv_sim"
needs_sim = pytest.mark.skipif(not EXE.exists(), reason=f"{EXE} not built")
ENV = dict(os.environ, MARV_NO_SETUP="1", PYTHONPATH=str(ROOT / "tools"))
A = 2.0
N = 2000
# chi-square with 3 degrees of freedom: P(X > 16.27) = 0.001
CHI2_3_P001 = 16.27


def marv(*args: str, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "marvtools", *args], capture_output=True,
                          text=True, env=ENV, cwd=ROOT, timeout=timeout)


def wrap_deg(x: float) -> float:
    return (x + 180.0) % 360.0 - 180.0


def tangent_deg(t: float) -> float:
    _, _, tx, ty = simrun.lemniscate(A, t)
    return math.degrees(math.atan2(ty, tx))


def chi2_uniform(counts: list[int]) -> float:
    e = sum(counts) / len(counts)
    return sum((c - e) ** 2 / e for c in counts)


def quadrant(deg: float) -> int:
    return int(((deg + 360.0) % 360.0) // 90.0) % 4


def check_geometry(doc: dict, starts: list[dict]) -> None:
    """Each case is its draw: the control point = path point at t + offset along the left
    normal, the heading = tangent direction + deviation (recomputed here from the path)."""
    assert len(doc["cases"]) == len(starts)
    for c, st in zip(doc["cases"], starts):
        x, y, tx, ty = simrun.lemniscate(A, st["t"])
        ini = c["initial"]
        assert ini["x_m"] == pytest.approx(x - st["offset_m"] * ty, abs=2e-6)
        assert ini["y_m"] == pytest.approx(y + st["offset_m"] * tx, abs=2e-6)
        assert wrap_deg(ini["heading_deg"] - tangent_deg(st["t"]) - st["dev_deg"]) == \
            pytest.approx(0.0, abs=2e-4)
        assert math.hypot(ini["x_m"] - x, ini["y_m"] - y) <= 1.0 + 1e-6


def test_near_set_distribution() -> None:
    doc = cases.case_set("near", N, seed=11)
    starts = cases.draw_starts("near", N, seed=11)
    check_geometry(doc, starts)
    # every heading within 60 deg of the reversing direction (+T for the negative speed)
    rel = [wrap_deg(c["initial"]["heading_deg"] - tangent_deg(st["t"]))
           for c, st in zip(doc["cases"], starts)]
    assert max(abs(r) for r in rel) <= 60.0 + 1e-3
    assert all(c["speed_mps"] == -0.35 for c in doc["cases"])
    # both signs, about half each, and spread over the whole +-60
    neg = sum(1 for r in rel if r < 0)
    assert 0.45 * N < neg < 0.55 * N
    assert min(rel) < -57.0 and max(rel) > 57.0
    # offsets: within 1 m, spread over [-1, 1] (4 equal bins, uniform)
    offs = [st["offset_m"] for st in starts]
    assert max(abs(o) for o in offs) <= 1.0
    assert min(offs) < -0.98 and max(offs) > 0.98
    bins = [0, 0, 0, 0]
    for o in offs:
        bins[min(3, int((o + 1.0) / 0.5))] += 1
    assert chi2_uniform(bins) < CHI2_3_P001, bins
    # the path points cover the whole lemniscate (both lobes)
    assert 0.4 * N < sum(1 for st in starts if simrun.lemniscate(A, st["t"])[0] > 0) < 0.6 * N
    # a straight chain, two trailers
    for c in doc["cases"]:
        assert c["initial"]["gamma1_deg"] == 0.0 and c["initial"]["gamma2_deg"] == 0.0
        assert "gamma3_deg" not in c["initial"]


def test_any_set_distribution() -> None:
    doc = cases.case_set("any", N, seed=12)
    starts = cases.draw_starts("any", N, seed=12)
    check_geometry(doc, starts)
    heads = [c["initial"]["heading_deg"] for c in doc["cases"]]
    assert all(-180.0 <= h < 180.0 for h in heads)
    rel = [wrap_deg(h - tangent_deg(st["t"])) for h, st in zip(heads, starts)]
    for angles in (heads, rel):       # absolute, and relative to the reversing direction
        counts = [0, 0, 0, 0]
        for h in angles:
            counts[quadrant(h)] += 1
        assert min(counts) > 0.2 * N, counts
        assert chi2_uniform(counts) < CHI2_3_P001, counts
    # anti-aligned starts are there too (the hard ones)
    assert sum(1 for r in rel if abs(r) > 150.0) > 0.1 * N
    offs = [st["offset_m"] for st in starts]
    assert max(abs(o) for o in offs) <= 1.0 and min(offs) < -0.98 and max(offs) > 0.98


def test_sets_share_the_starts_of_a_seed() -> None:
    """The same seed: the same path points and offsets in near and any (paired sets), and the
    near set's starts are simrun.random_cases' (the reproduction's sweep)."""
    near, anyset = cases.draw_starts("near", 50, 5), cases.draw_starts("any", 50, 5)
    assert [(s["t"], s["offset_m"]) for s in near] == [(s["t"], s["offset_m"]) for s in anyset]
    rc = simrun.random_cases(50, seed=5)["cases"]
    nc = cases.case_set("near", 50, 5)["cases"]
    assert [c["initial"] for c in rc] == [c["initial"] for c in nc]


def test_cases_command_is_deterministic() -> None:
    a = marv("cases", "--set", "near", "--n", "40", "--seed", "7")
    b = marv("cases", "--set", "near", "--n", "40", "--seed", "7")
    assert a.returncode == 0, a.stderr
    assert a.stdout == b.stdout
    doc = json.loads(a.stdout)
    names = [c["name"] for c in doc["cases"]]
    assert names[0] == "near_s7_0001" and names[-1] == "near_s7_0040"
    assert len(set(names)) == 40
    seeds = [c["seed"] for c in doc["cases"]]
    assert len(set(seeds)) == 40
    # the command prints what case_set builds
    assert doc == cases.case_set("near", 40, 7)
    other = marv("cases", "--set", "near", "--n", "40", "--seed", "8")
    assert other.returncode == 0 and other.stdout != a.stdout
    fast = json.loads(marv("cases", "--set", "any", "--n", "3", "--seed", "7", "--speed", "0.75",
                           "--duration", "20").stdout)
    assert [c["speed_mps"] for c in fast["cases"]] == [-0.75] * 3
    assert [c["duration_s"] for c in fast["cases"]] == [20.0] * 3
    assert fast["cases"][0]["name"] == "any_s7_0001"


@pytest.mark.parametrize("args,needle", [
    (["--set", "far", "--n", "3", "--seed", "1"], "--set"),
    (["--set", "near", "--n", "0", "--seed", "1"], "--n"),
    (["--set", "near", "--n", "-4", "--seed", "1"], "--n"),
    (["--set", "near", "--n", "ten", "--seed", "1"], "--n"),
    (["--set", "near", "--n", "3", "--seed", "1", "--speed", "0"], "--speed"),
    (["--set", "near", "--n", "3", "--seed", "1", "--speed", "-0.35"], "--speed"),
    (["--set", "near", "--n", "3", "--seed", "1", "--speed", "2.5"], "--speed"),
    (["--set", "near", "--n", "3", "--seed", "1", "--speed", "fast"], "--speed"),
    (["--set", "near", "--n", "3", "--seed", "1", "--speed", "nan"], "--speed"),
    (["--set", "near", "--n", "3", "--seed", "1", "--trailers", "0"], "--trailers"),
    (["--set", "near", "--n", "3", "--seed", "1", "--trailers", "5"], "--trailers"),
    (["--set", "near", "--n", "3", "--seed", "1", "--trailers", "2.5"], "--trailers"),
    (["--set", "near", "--n", "3", "--seed", "x"], "--seed"),
    (["--set", "near", "--n", "3", "--seed", "1", "--duration", "0"], "--duration"),
    (["--n", "3", "--seed", "1"], "--set"),
    (["--set", "near", "--n", "3", "--seed", "1", "--colour", "red"], "--colour"),
    (["--set", "near", "--n", "3", "--seed", "1", "--sensors", "lidar"], "--sensors"),
    (["--set", "near", "--n", "3", "--seed", "1", "--sensors", "encoders", "--hitch-noise",
      "-1"], "--hitch-noise"),
])
def test_cases_bad_arguments_exit_2(args: list[str], needle: str) -> None:
    r = marv("cases", *args)
    assert r.returncode == 2, (r.stdout, r.stderr)
    # (an unknown option is the top-level parser's: "usage: tools/marv [-h] ...")
    assert "usage: tools/marv" in r.stderr and needle in r.stderr
    assert "Traceback" not in r.stderr and r.stdout == ""


def test_hitch_noise_needs_the_encoders() -> None:
    r = marv("cases", "--set", "near", "--n", "3", "--seed", "1", "--hitch-noise", "1")
    assert r.returncode == 2 and "--hitch-noise needs --sensors encoders" in r.stderr
    assert r.stdout == ""


@needs_sim
def test_encoder_cases_feed_the_controller_from_the_encoders(tmp_path: Path) -> None:
    r = marv("cases", "--set", "near", "--n", "2", "--seed", "5", "--duration", "10",
             "--sensors", "encoders", "--hitch-noise", "1")
    assert r.returncode == 0, r.stderr
    enc = json.loads(r.stdout)
    ideal = cases.case_set("near", 2, 5, duration=10.0)
    for a, b in zip(enc["cases"], ideal["cases"]):
        assert a["sensors"] == "encoders" and a["noise"] == {"hitch_counts_std": 1.0}
        assert {k: v for k, v in a.items() if k not in ("sensors", "noise")} == b
    fe, fi = tmp_path / "e.json", tmp_path / "i.json"
    fe.write_text(r.stdout)
    fi.write_text(cases.dumps(ideal))
    re_, ri = simrun.run_case(str(fe), 0, "best"), simrun.run_case(str(fi), 0, "best")
    # the same start, another estimate: close, but not the same run
    assert re_["rms_cross_track_m"] != ri["rms_cross_track_m"]
    assert abs(re_["progress_m"] - ri["progress_m"]) < 0.2


def test_three_trailer_cases_are_valid_vehicles() -> None:
    doc = cases.case_set("any", 5, seed=3, trailers=3)
    for c in doc["cases"]:
        v = c["vehicle"]
        assert v["n_trailers"] == 3 and len(v["L_m"]) == 3 and len(v["Lh_m"]) == 2
        assert [c["initial"][f"gamma{i}_deg"] for i in (1, 2, 3)] == [0.0, 0.0, 0.0]
    one = cases.case_set("near", 2, seed=3, trailers=1)["cases"][0]
    assert one["vehicle"] == {"n_trailers": 1, "L_m": [0.455]}


@needs_sim
@pytest.mark.parametrize("trailers", [1, 3, 4])
def test_cases_load_and_run_in_batch(tmp_path: Path, trailers: int) -> None:
    f = tmp_path / "c.json"
    r = marv("cases", "--set", "near", "--n", "3", "--seed", "4", "--trailers", str(trailers),
             "--duration", "20")
    assert r.returncode == 0, r.stderr
    f.write_text(r.stdout)
    simrun.check_file(str(f))          # the C parser accepts the whole file
    for i in range(3):
        res = simrun.run_case(str(f), i, "paper")
        assert res["name"] == f"near_s4_{i + 1:04d}"
        assert len(res["max_abs_gamma_deg"]) == trailers
        assert isinstance(res["completed"], bool)
        assert res["sim_time_s"] <= 20.0 + 1e-9


@needs_sim
def test_near_set_completes_most_with_paper(tmp_path: Path) -> None:
    """50 near cases at 0.35 m/s under `paper` (the issue measured ~90 % on 200 cases with
    <= 0.8 m offsets; these go up to 1 m): most complete, and every completed run went the
    reversing way along the path by at least 70 % of 0.35 x 60 m."""
    f = tmp_path / "near.json"
    f.write_text(cases.dumps(cases.case_set("near", 50, seed=1)))
    rs = simrun.run_sweep(str(f), ["paper"], progress=False)
    s = simrun.summarise(rs)["paper"]
    assert s["completed_rate"] >= 0.7, s
    for r in rs:
        if r["completed"]:
            assert not r["jackknife"] and r["final_mode"] != "fault"
            assert -r["progress_m"] >= 0.7 * 0.35 * 60.0


@needs_sim
def test_results_on_a_tiny_configuration(tmp_path: Path) -> None:
    out = tmp_path / "res"
    r = marv("results", "--n", "10", "--seed", "3", "--speeds", "0.35", "--trailers", "2",
             "--workers", "2", "--out", str(out), timeout=300)
    assert r.returncode == 0, r.stderr
    doc = json.loads((out / "results.json").read_text())
    # the default methods: fixed, paper and best
    assert doc["config"] == {"n": 10, "seed": 3, "methods": ["fixed", "paper", "best"],
                             "speeds": [0.35],
                             "trailers": [2], "sets": ["near", "any"], "duration_s": 60.0}
    assert [(c["set"], c["speed_mps"], c["trailers"]) for c in doc["cells"]] == \
        [("near", 0.35, 2), ("any", 0.35, 2)]
    md = (out / "results.md").read_text()
    assert "| set | speed (m/s) | trailers | fixed | paper | best |" in md
    for c in doc["cells"]:
        # the cell's cases are the generator's, and its counts are those of its runs
        assert json.loads((out / c["cases_file"]).read_text()) == \
            cases.case_set(c["set"], 10, 3, trailers=2, speed=0.35)
        runs = json.loads((out / c["runs_file"]).read_text())["cases"]
        assert len(runs) == 30
        for m in ("fixed", "paper", "best"):
            mine = [x for x in runs if x["method"] == m]
            s = c["methods"][m]
            assert s["cases"] == 10
            assert s["completed"] == sum(1 for x in mine if x["completed"])
            assert s["jackknife"] == sum(1 for x in mine if x["jackknife"])
            assert s["stopped"] == sum(1 for x in mine
                                       if not x["jackknife"] and x["final_mode"] == "fault")
            assert s["completed_rate"] == pytest.approx(s["completed"] / 10)
            done = sorted(x["rms_cross_track_m"] for x in mine if x["completed"])
            if done:
                assert s["rms_cross_track_m_median_completed"] == pytest.approx(
                    simrun._percentile(done, 50))
        row = (f"| {c['set']} | 0.35 | 2 | {100 * c['methods']['fixed']['completed_rate']:.1f} % "
               f"| {100 * c['methods']['paper']['completed_rate']:.1f} % "
               f"| {100 * c['methods']['best']['completed_rate']:.1f} % |")
        assert row in md, md
    assert "completed" in r.stdout and "results.md" in r.stdout


@pytest.mark.parametrize("args,needle", [
    (["--speeds", "0.35,0"], "--speeds"),
    (["--speeds", "0.35,,0.5"], "--speeds"),
    (["--speeds", "0.35,0.35"], "--speeds"),
    (["--trailers", "2,7"], "--trailers"),
    (["--sets", "near,far"], "--sets"),
    (["--methods", "paper,"], "--methods"),
    (["--n", "0"], "--n"),
])
def test_results_bad_arguments_exit_2(args: list[str], needle: str) -> None:
    r = marv("results", *args)
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert "usage: tools/marv results" in r.stderr and needle in r.stderr
    assert "Traceback" not in r.stderr


@needs_sim
def test_results_unknown_method_is_reported(tmp_path: Path) -> None:
    r = marv("results", "--n", "1", "--speeds", "0.35", "--trailers", "2", "--sets", "near",
             "--methods", "nonsense", "--duration", "5", "--out", str(tmp_path / "r"))
    assert r.returncode == 2
    assert "unknown method" in r.stderr and "Traceback" not in r.stderr
