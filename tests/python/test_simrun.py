"""Tests of the batch tools: tools/marv sim, sweep (shards, merge, dask), the random cases and
the summary statistics, against the real marv_sim program."""
from __future__ import annotations

import json
import math
import re
import os
import subprocess
import sys
from pathlib import Path

import pytest

from marvtools import ROOT, build_dir, simrun

EXE = build_dir() / "sim_host" / "marv_sim"
needs_sim = pytest.mark.skipif(not EXE.exists(), reason=f"{EXE} not built")

MARV = [str(ROOT / "tools" / "marv")]
ENV = dict(os.environ, MARV_NO_SETUP="1")

CIRCLE = {
    "name": "circle", "path": {"type": "circle", "r_m": 3.0}, "speed_mps": -0.35,
    "duration_s": 30, "method": "paper",
    "initial": {"x_m": 3.2, "y_m": 0.0, "heading_deg": 90.0, "gamma1_deg": 0.0, "gamma2_deg": 0.0},
}


def marv(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "marvtools", *args], capture_output=True,
                          text=True, env=dict(ENV, PYTHONPATH=str(ROOT / "tools")), cwd=ROOT)


def test_percentile_matches_numpy() -> None:
    np = pytest.importorskip("numpy")
    xs = [3.0, 1.0, 4.0, 1.5, 9.0, 2.6, 5.3]
    for q in (0, 25, 50, 95, 100):
        assert simrun._percentile(xs, q) == pytest.approx(float(np.percentile(xs, q)))


def test_summarise_counts_and_statistics() -> None:
    rs = [
        {"method": "fixed", "jackknife": True, "max_abs_gamma_deg": [90.0, 50.0], "rms_cross_track_m": 1.0},
        {"method": "fixed", "jackknife": False, "max_abs_gamma_deg": [30.0, 40.0], "rms_cross_track_m": 0.2},
        {"method": "paper", "jackknife": False, "max_abs_gamma_deg": [20.0, 10.0], "rms_cross_track_m": 0.1},
        {"method": "paper", "jackknife": False, "max_abs_gamma_deg": [60.0, 70.0], "rms_cross_track_m": 0.3},
    ]
    s = simrun.summarise(rs)
    assert s["fixed"]["cases"] == 2 and s["fixed"]["jackknife_free"] == 1
    assert s["fixed"]["jackknife_free_rate"] == 0.5
    assert s["fixed"]["max_abs_gamma_deg_median"] == pytest.approx(65.0)   # of 90 and 40
    assert s["fixed"]["rms_cross_track_m_median"] == pytest.approx(0.2)    # jackknifed excluded
    assert s["paper"]["max_abs_gamma_deg_median"] == pytest.approx(45.0)   # of 20 and 70
    assert s["paper"]["max_abs_gamma_deg_p95"] == pytest.approx(20 + 0.95 * 50)
    table = simrun.format_table(s)
    assert "fixed" in table and "50%" in table and "100%" in table
    # results without the "completed" field (an older marv_sim): not counted, shown as n/a
    assert s["fixed"]["completed"] is None and s["fixed"]["completed_rate"] is None
    assert "n/a" in table


def test_summarise_completed_is_the_results_field() -> None:
    """"completed" counts the result's own field (which also needs the progress), apart from
    the jackknife-free and stopped counts; the completed rms is over the completed runs."""
    def res(jk: bool, mode: str, completed: bool, rms: float) -> dict:
        return {"method": "paper", "jackknife": jk, "final_mode": mode, "completed": completed,
                "max_abs_gamma_deg": [10.0, 20.0], "rms_cross_track_m": rms}

    rs = [res(True, "following", False, 1.0),      # jackknife
          res(False, "fault", False, 0.5),         # stopped by the supervisor
          res(False, "following", False, 0.4),     # neither, but too short: not completed
          res(False, "following", True, 0.01),
          res(False, "done", True, 0.03)]
    s = simrun.summarise(rs)["paper"]
    assert s["cases"] == 5
    assert s["jackknife"] == 1 and s["jackknife_free"] == 4 and s["stopped"] == 1
    assert s["completed"] == 2 and s["completed_rate"] == pytest.approx(0.4)
    assert s["rms_cross_track_m_median_completed"] == pytest.approx(0.02)
    assert s["rms_cross_track_m_median"] == pytest.approx((0.4 + 0.03) / 2)   # of 4 jackknife-free
    table = simrun.format_table({"paper": s})
    assert " 2 ( 40%)" in table and " 4 ( 80%)" in table


def test_shards_partition_the_cases() -> None:
    n = 23
    parts = [simrun.shard_indices(n, (k, 4)) for k in range(1, 5)]
    flat = sorted(i for p in parts for i in p)
    assert flat == list(range(n))
    assert max(len(p) for p in parts) - min(len(p) for p in parts) <= 1
    with pytest.raises(Exception):
        simrun.parse_shard("0/3")
    with pytest.raises(Exception):
        simrun.parse_shard("4/3")
    assert simrun.parse_shard("2/3") == (2, 3)


def test_random_cases_respect_the_bounds() -> None:
    doc = simrun.random_cases(200, seed=5, max_offset=1.0, max_heading_dev_deg=60.0)
    assert doc == simrun.random_cases(200, seed=5, max_offset=1.0, max_heading_dev_deg=60.0)
    a = 2.0
    ts = [i * 2 * math.pi / 4000 for i in range(4000)]
    pts = [simrun.lemniscate(a, t) for t in ts]
    for c in doc["cases"]:
        x, y = c["initial"]["x_m"], c["initial"]["y_m"]
        # distance to the path within 1 m (dense sampling)
        d, k = min((math.hypot(x - p[0], y - p[1]), i) for i, p in enumerate(pts))
        assert d <= 1.0 + 1e-6
    # tangent of the lemniscate is a unit vector and matches a finite difference
    x0, y0, tx, ty = simrun.lemniscate(a, 0.7)
    x1, y1, _, _ = simrun.lemniscate(a, 0.7 + 1e-6)
    n = math.hypot(x1 - x0, y1 - y0)
    assert (tx, ty) == pytest.approx(((x1 - x0) / n, (y1 - y0) / n), abs=1e-5)


@needs_sim
def test_sim_runs_and_writes_result_and_log(tmp_path: Path) -> None:
    f = tmp_path / "circle.json"
    f.write_text(json.dumps(CIRCLE))
    out, log = tmp_path / "r.json", tmp_path / "r.lcmlog"
    r = marv("sim", str(f), "--json", str(out), "--log", str(log))
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("circle [paper]: no jackknife")
    res = json.loads(out.read_text())
    for key in simrun.RESULT_KEYS:
        assert key in res
    assert res["jackknife"] is False and res["jackknife_time_s"] is None
    assert len(res["max_abs_gamma_deg"]) == 2
    assert res["sim_time_s"] == pytest.approx(30.0)
    assert log.stat().st_size > 10000


@needs_sim
def test_sim_method_override(tmp_path: Path) -> None:
    f = tmp_path / "c.json"
    f.write_text(json.dumps(CIRCLE))
    r = simrun.run_case(str(f), 0, "fixed")
    assert r["method"] == "fixed" and r["gain_active_steps"] == 0
    bad = marv("sim", str(f), "--method", "nonsense")
    assert bad.returncode == 2 and "unknown method" in bad.stderr


@pytest.mark.parametrize("doc,needle", [
    ({**CIRCLE, "colour": "red"}, "colour: unknown key"),
    ({**CIRCLE, "duration_s": -1}, "duration_s"),
    ({k: v for k, v in CIRCLE.items() if k != "path"}, "path"),
    ({**CIRCLE, "speed_mps": "fast"}, "speed_mps"),
])
@needs_sim
def test_sim_rejects_broken_scenarios(tmp_path: Path, doc: dict, needle: str) -> None:
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(doc))
    r = marv("sim", str(f))
    assert r.returncode == 2
    assert needle in r.stderr and "Traceback" not in r.stderr


@needs_sim
def test_sim_rejects_syntax_error_and_missing_file(tmp_path: Path) -> None:
    f = tmp_path / "bad.json"
    f.write_text('{"name": "x",,}')
    r = marv("sim", str(f))
    assert r.returncode == 2 and ":1:" in r.stderr
    r = marv("sim", str(tmp_path / "nope.json"))
    assert r.returncode == 2 and "cannot open" in r.stderr


@needs_sim
def test_sweep_shards_merge_to_the_full_sweep(tmp_path: Path) -> None:
    cases = simrun.random_cases(12, seed=3, duration=10.0)
    f = tmp_path / "cases.json"
    f.write_text(json.dumps(cases))
    full = tmp_path / "full.json"
    # the default methods: fixed, paper and best
    r = marv("sweep", str(f), "--workers", "2", "--json", str(full))
    assert r.returncode == 0, r.stderr
    assert "jackknife-free" in r.stdout
    shards = []
    for k in (1, 2, 3):
        s = tmp_path / f"s{k}.json"
        r = marv("sweep", str(f), "--shard", f"{k}/3", "--json", str(s))
        assert r.returncode == 0, r.stderr
        shards.append(str(s))
    merged = tmp_path / "merged.json"
    r = marv("sweep", "--merge", *shards, "--json", str(merged))
    assert r.returncode == 0, r.stderr
    a, b = json.loads(full.read_text()), json.loads(merged.read_text())
    # the output names its cases file, relative to itself (tools/marv report reads it)
    assert a["cases_file"] == "cases.json" and (full.parent / a["cases_file"]).samefile(f)
    assert len(a["cases"]) == 36
    assert {c["method"] for c in a["cases"]} == {"fixed", "paper", "best"}
    key = lambda r: (r["index"], r["method"])  # noqa: E731
    assert sorted(a["cases"], key=key) == sorted(b["cases"], key=key)
    assert a["summary"] == b["summary"]
    # a shard output merged twice is refused
    r = marv("sweep", "--merge", shards[0], shards[0], "--json", str(merged))
    assert r.returncode == 2 and "twice" in r.stderr


@needs_sim
def test_sweep_runs_chunks_of_cases_with_the_same_results_as_each_case_alone(tmp_path: Path) -> None:
    """run_sweep runs chunks of cases in one marv_sim process each (write_chunks, run_chunk):
    every result equals marv_sim's run of that case alone (--index on the whole file)."""
    cases = simrun.random_cases(7, seed=11, duration=8.0)
    f = tmp_path / "cases.json"
    f.write_text(json.dumps(cases))
    swept = simrun.run_sweep(str(f), ["paper", "best"], workers=2, progress=False)
    assert [(r["index"], r["method"]) for r in swept] == \
        [(i, m) for i in range(7) for m in ("paper", "best")]
    for r in swept:
        direct = simrun.run_case(str(f), r["index"], r["method"])
        assert r == direct, (r["index"], r["method"])
    split = simrun.split_cases(f, tmp_path)
    assert len(split) == 7
    one = json.loads(Path(split[3]).read_text())
    assert one == {"cases": [cases["cases"][3]]}


@needs_sim
def test_a_chunk_of_several_cases_gives_each_cases_own_result(tmp_path: Path) -> None:
    """Several cases in one marv_sim process (workers=1: chunks of 2, and a shard's chunk of
    3 selected cases run directly): each result equals that case run alone, index by index, so
    nothing of one case leaks into the next in the same process."""
    cases = simrun.random_cases(12, seed=5, duration=6.0)
    f = tmp_path / "cases.json"
    f.write_text(json.dumps(cases))
    assert simrun.chunk_size(12, 1) == 2
    swept = simrun.run_sweep(str(f), ["best"], workers=1, progress=False)
    assert [r["index"] for r in swept] == list(range(12))
    for r in swept:
        assert r == simrun.run_case(str(f), r["index"], "best"), r["index"]
    idx = simrun.shard_indices(12, (2, 4))                       # 1, 5, 9
    (file, group), = simrun.write_chunks(f, idx, 3, tmp_path)
    got = simrun.run_chunk(file, group, "paper", None, str(simrun.sim_binary()))
    assert [r["index"] for r in got] == [1, 5, 9]
    for r in got:
        assert r == simrun.run_case(str(f), r["index"], "paper"), r["index"]


def test_a_chunk_whose_program_prints_no_result_is_a_sim_error(tmp_path: Path) -> None:
    """A line that is JSON but no result object (42, null, an object without the result's
    keys) is a SimError with exit code 2, never a traceback or a record without its keys."""
    for line in ("42", "null", '{"name": "x"}', "not json"):
        fake = tmp_path / "fake_sim"
        fake.write_text(f"#!/bin/sh\necho '{line}'\n")
        fake.chmod(0o755)
        with pytest.raises(simrun.SimError) as e:
            simrun.run_chunk(str(tmp_path / "any.json"), [0], "paper", None, str(fake))
        assert e.value.code == 2 and "no result" in str(e.value), line


def test_a_failing_chunk_stops_the_other_chunks_at_once(tmp_path: Path) -> None:
    """When one chunk fails, the sweep kills the marv_sim processes still running (as after
    Ctrl-C or SIGTERM) instead of waiting for their chunks: here a 30-s one."""
    import time as _time

    f = tmp_path / "cases.json"
    f.write_text(json.dumps({"cases": [{"name": "slow"}, {"name": "bad"}]}))
    fake = tmp_path / "fake_sim"
    fake.write_text('#!/bin/sh\nif grep -q slow "$2"; then exec sleep 30; fi\necho broken\n')
    fake.chmod(0o755)
    t0 = _time.monotonic()
    with pytest.raises(simrun.SimError):
        simrun._sweep_here(str(f), [(0, "paper"), (1, "paper")], 2, None, fake,
                           lambda: simrun._NoProgress(), 2)
    assert _time.monotonic() - t0 < 10


def test_summaries_leave_out_figures_marv_sim_could_not_give() -> None:
    """marv_sim writes null for a non-finite figure: the summary and the summary line take
    them as missing, not as a crash."""
    r = {"name": "c", "method": "paper", "jackknife": False, "jackknife_time_s": None,
         "max_abs_gamma_deg": [None, 12.0], "rms_cross_track_m": None,
         "final_cross_track_m": 0.01, "progress_m": -1.0, "sim_time_s": 5.0, "completed": True}
    s = simrun.summarise([r, dict(r, max_abs_gamma_deg=[20.0, 30.0], rms_cross_track_m=0.02)])
    assert s["paper"]["max_abs_gamma_deg_median"] == pytest.approx(21.0)
    assert s["paper"]["rms_cross_track_m_median"] == pytest.approx(0.02)
    line = simrun.summary_line(r)
    assert "max|gamma| n/a/12.0 deg" in line and "rms cross-track n/a m" in line


def test_chunks_hold_the_selected_cases_in_order(tmp_path: Path) -> None:
    """A shard's indices (every N-th case) cut into chunks of `size`: each chunk file holds
    exactly its cases, keys unchanged, and the top-level keys of the file."""
    doc = {"note": "x", "cases": [{"name": f"c{i}", "seed": i} for i in range(11)]}
    f = tmp_path / "cases.json"
    f.write_text(json.dumps(doc))
    idx = simrun.shard_indices(11, (2, 3))          # 1, 4, 7, 10
    chunks = simrun.write_chunks(f, idx, 3, tmp_path)
    assert [g for _, g in chunks] == [[1, 4, 7], [10]]
    for file, group in chunks:
        got = json.loads(Path(file).read_text())
        assert got == {"note": "x", "cases": [doc["cases"][i] for i in group]}
    # sizes: >= 8 chunks per worker while the cases allow it, never more than CHUNK_MAX
    assert simrun.chunk_size(1000, 2) == simrun.CHUNK_MAX
    assert simrun.chunk_size(64, 2) == 4
    assert simrun.chunk_size(3, 8) == 1


@needs_sim
def test_a_failing_chunk_is_a_sim_error_with_marv_sims_message(tmp_path: Path) -> None:
    exe = str(simrun.sim_binary())
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"cases": [{"name": "x", "speed_mps": "fast"}]}))
    with pytest.raises(simrun.SimError) as e:
        simrun.run_chunk(str(bad), [0], "paper", None, exe)
    assert e.value.code == 2 and "cases[0].path: missing required key" in str(e.value)
    # a chunk said to hold more cases than it gives results for is refused, never short
    good = tmp_path / "good.json"
    good.write_text(json.dumps({"cases": simrun.random_cases(1, seed=3, duration=2.0)["cases"]}))
    with pytest.raises(simrun.SimError, match="1 result"):
        simrun.run_chunk(str(good), [0, 1], "paper", None, exe)
    assert [r["index"] for r in simrun.run_chunk(str(good), [5], "paper", None, exe)] == [5]


@needs_sim
def test_sweep_speed_override(tmp_path: Path) -> None:
    f = tmp_path / "c.json"
    f.write_text(json.dumps({"cases": [CIRCLE]}))
    slow = simrun.run_sweep(str(f), ["fixed"], speed=-0.2, progress=False)[0]
    fast = simrun.run_sweep(str(f), ["fixed"], speed=-0.35, progress=False)[0]
    # progress over 30 s scales with the speed (both follow the circle)
    assert abs(slow["progress_m"]) == pytest.approx(0.2 / 0.35 * abs(fast["progress_m"]), rel=0.1)


@needs_sim
def test_sweep_on_a_local_dask_cluster(tmp_path: Path) -> None:
    distributed = pytest.importorskip("dask.distributed")
    cases = simrun.random_cases(4, seed=9, duration=5.0)
    f = tmp_path / "cases.json"
    f.write_text(json.dumps(cases))
    local = simrun.run_sweep(str(f), ["fixed", "paper"], workers=2, progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        runs: dict[str, int] = {}
        remote = simrun.run_sweep(str(f), ["fixed", "paper"], dask_address=cluster.scheduler_address,
                                  progress=False, dask_runs=runs)
    assert remote == local
    assert sum(runs.values()) == 8 and len(runs) <= 2     # the runs each worker did


def _sweep_cli(f: Path, **env: str) -> subprocess.CompletedProcess[str]:
    e = {k: v for k, v in ENV.items() if k != "MARV_PROGRESS"}
    e.update(env, PYTHONPATH=str(ROOT / "tools"))
    return subprocess.run([sys.executable, "-m", "marvtools", "sweep", str(f), "--methods",
                           "fixed,paper", "--workers", "2"], capture_output=True, text=True,
                          env=e, cwd=ROOT)


@needs_sim
def test_sweep_progress_is_a_tqdm_bar_on_demand_and_silent_otherwise(tmp_path: Path) -> None:
    """The sweep's progress is marvtools.progress's: with MARV_PROGRESS=1 a tqdm bar on stderr
    (desc "sweep", unit "run", up to 6/6 for 3 cases x 2 methods); with stderr not a terminal
    (a pipe, here) nothing at all on stderr. stdout is the same table either way."""
    f = tmp_path / "c.json"
    f.write_text(json.dumps(simrun.random_cases(3, seed=2, duration=3.0)))
    shown = _sweep_cli(f, MARV_PROGRESS="1")
    assert shown.returncode == 0, shown.stderr
    assert re.search(r"sweep: 100%\|[^|\n]*\| 6/6 \[", shown.stderr), shown.stderr
    assert "run/s]" in shown.stderr                      # tqdm's rate, in the sweep's unit
    quiet = _sweep_cli(f)
    assert quiet.returncode == 0 and quiet.stderr == ""
    drop_time = lambda out: [ln for ln in out.splitlines() if " runs in " not in ln]  # noqa: E731
    assert drop_time(quiet.stdout) == drop_time(shown.stdout)


@needs_sim
def test_run_sweep_progress_false_shows_nothing_even_when_forced(tmp_path: Path, monkeypatch,
                                                                 capsys) -> None:
    f = tmp_path / "c.json"
    f.write_text(json.dumps(simrun.random_cases(2, seed=2, duration=2.0)))
    monkeypatch.setenv("MARV_PROGRESS", "1")
    simrun.run_sweep(str(f), ["fixed"], workers=2, progress=False)
    assert capsys.readouterr().err == ""
    simrun.run_sweep(str(f), ["fixed"], workers=2)           # progress=True: the bar
    assert "2/2" in capsys.readouterr().err
    monkeypatch.delenv("MARV_PROGRESS")
    simrun.run_sweep(str(f), ["fixed"], workers=2)           # captured stderr: no terminal
    assert capsys.readouterr().err == ""
