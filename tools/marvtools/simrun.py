"""Batch runs of the simulator: `tools/marv sim`, `sweep` and the helpers `paper` and `bench` use.

Every run is the C program `marv_sim batch` (sim_host/src/sim_main.c): the plant and the real
controller core in lockstep. Scenario files are validated by the C parser (one
implementation of the contract); Python only reads them to count and name the cases.

A sweep runs on this machine's cores (threads that each wait on one `marv_sim` process) or, with
--dask ADDRESS, on a Dask cluster started with Dask's own commands (docs/dask.md): each task
carries its case's JSON text and runs the worker host's own marv_sim (dask_run), after a
preflight (dask_check_*) that turns a cluster unable to run marv's tasks into one message.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import tempfile
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path
from typing import Any, Iterable, Sequence

from marvtools import ROOT, build_dir, progress as progress_bars

RESULT_KEYS = ("name", "method", "jackknife", "jackknife_time_s", "max_abs_gamma_deg",
               "rms_cross_track_m", "final_cross_track_m", "progress_m", "sim_time_s",
               "completed")

# A run is completed when it did not jackknife, was not stopped by the supervisor, and travelled
# at least this share of |speed| x duration along the path in the direction of the speed's sign
# (computed by marv_sim: the result's "completed"; sim_host/include/marv_sim/batch.h).
COMPLETED_FRACTION = 0.7


class SimError(Exception):
    """A run could not be done (bad scenario, missing program); carries the exit code."""

    def __init__(self, message: str, code: int = 2) -> None:
        super().__init__(message)
        self.code = code

    def __reduce__(self) -> tuple[Any, ...]:
        # keeps the exit code when the error comes back pickled from a Dask worker
        return (SimError, (str(self), self.code))


def sim_binary(preset: str | None = None) -> Path:
    exe = build_dir(preset) / "sim_host" / "marv_sim"
    if not exe.exists():
        hint = f"tools/marv build --preset {preset}" if preset else "tools/marv build"
        raise SimError(f"{exe} is not built: run `{hint}` first", 2)
    return exe


#: The controller cores a batch run can use (--core): the float32 core (build/default, or
#: $MARV_BUILD_DIR) and the fixed-point Q16.16 one (the `fixed` preset: build/fixed, or
#: $MARV_FIXED_BUILD_DIR), built from the same sources (docs/fixed-point.md).
CORES = ("float", "fixed")


def core_build_dir(core: str) -> Path:
    """The build folder of a core's marv_sim."""
    if core == "fixed":
        env = os.environ.get("MARV_FIXED_BUILD_DIR")
        return Path(env).resolve() if env else build_dir("fixed")
    if core != "float":
        raise SimError(f"--core {core}: unknown core (one of {', '.join(CORES)})", 2)
    return build_dir()


def core_binary(core: str = "float", build: bool = False) -> Path:
    """marv_sim of the core; build=True first builds the fixed preset when core is fixed and
    no $MARV_FIXED_BUILD_DIR names another tree (a no-op when it is up to date)."""
    d = core_build_dir(core)
    if core == "fixed" and build and not os.environ.get("MARV_FIXED_BUILD_DIR"):
        from marvtools import setup_env

        try:
            setup_env.build("fixed")
        except setup_env.SetupError as e:
            raise SimError(f"building the fixed-point core (preset fixed) failed: {e}", 2) from None
    exe = d / "sim_host" / "marv_sim"
    if not exe.exists():
        raise SimError(f"{exe} is not built: run `tools/marv build --preset "
                       f"{'fixed' if core == 'fixed' else 'default'}` first", 2)
    return exe


def load_cases(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The cases of a scenario file (one scenario or {"cases": [...]}), unvalidated."""
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as e:
        raise SimError(f"cannot read {p}: {e.strerror}", 2) from e
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as e:
        raise SimError(f"scenario error: {p}:{e.lineno}:{e.colno}: {e.msg}", 2) from e
    if isinstance(doc, dict) and "cases" in doc:
        cases = doc["cases"]
        if not isinstance(cases, list) or not cases:
            raise SimError(f"scenario error: {p}: cases: must be a non-empty array", 2)
        return cases
    if isinstance(doc, dict):
        return [doc]
    raise SimError(f"scenario error: {p}: must be an object", 2)


def check_file(path: str | os.PathLike[str], exe: Path | None = None) -> None:
    """Validates the whole file with the C parser; raises SimError with its message."""
    exe = exe or sim_binary()
    checker = exe.parent / "marv_scenario_check"
    if not checker.exists():
        raise SimError(f"{checker} is not built (it checks scenario files next to {exe.name})", 2)
    r = subprocess.run([str(checker), str(path)], capture_output=True, text=True)
    if r.returncode != 0:
        raise SimError((r.stderr or r.stdout).strip() or f"{path}: invalid scenario", 2)


def run_case(file: str, index: int, method: str | None, speed: float | None = None,
             exe: str | None = None, log: str | None = None) -> dict[str, Any]:
    """One batch run; returns the result dict (with "index"). Raises SimError on failure."""
    cmd = [exe or str(sim_binary()), "batch", file, "--index", str(index), "--jsonl"]
    if method:
        cmd += ["--method", method]
    if speed is not None:
        cmd += ["--speed", repr(float(speed))]
    if log:
        cmd += ["--log", log]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise SimError(r.stderr.strip() or f"marv_sim exited {r.returncode}", r.returncode)
    res = json.loads(r.stdout.strip().splitlines()[-1])
    res["index"] = index
    return res


def case_texts(path: str | os.PathLike[str]) -> list[str]:
    """The JSON text of a file holding each case alone, case by case: {**rest, "cases": [case]}
    for a {"cases": [...]} file (the cases unchanged: a case holds all its keys, its seed
    included), the file's own text for a file of one scenario."""
    text = Path(path).read_text()
    doc = json.loads(text)
    if not (isinstance(doc, dict) and "cases" in doc):
        return [text]
    rest = {k: v for k, v in doc.items() if k != "cases"}
    return [json.dumps({**rest, "cases": [case]}) for case in doc["cases"]]


def split_cases(path: str | os.PathLike[str], folder: Path) -> list[str]:
    """One file per case of a {"cases": [...]} file (case_texts), so that each run's process
    parses its own case only: from a 1000-case file the parse was a third of a 60-s run's time."""
    out = []
    for i, text in enumerate(case_texts(path)):
        f = folder / f"case_{i:06d}.json"
        f.write_text(text)
        out.append(str(f))
    return out


#: Most cases one `marv_sim batch` process of a local sweep runs (a chunk). One process per run
#: cost as much as the run itself (a 60-s case takes ~19 ms at ~3,000x real time; starting a
#: process from Python and reading its answer took about as long on 2 cores): chunks keep the
#: runs ~2x faster per core, and small chunks keep the cores evenly loaded to the end.
CHUNK_MAX = 25


def chunk_size(n_cases: int, workers: int) -> int:
    """Cases per chunk: at least 8 chunks per worker, at most CHUNK_MAX cases in one."""
    return max(1, min(CHUNK_MAX, math.ceil(n_cases / (8 * max(1, workers)))))


def write_chunks(path: str | os.PathLike[str], indices: Sequence[int], size: int,
                 folder: Path) -> list[tuple[str, list[int]]]:
    """Files of `size` consecutive selected cases each: [(file, [case index, ...]), ...]. Each
    file is {**rest, "cases": [those cases]}: every case keeps all its keys, its seed included,
    so a case gives the same result in a chunk as alone (test_simrun checks it)."""
    doc = json.loads(Path(path).read_text())
    if not (isinstance(doc, dict) and "cases" in doc):
        return [(str(path), [0])] if list(indices) == [0] else []
    rest = {k: v for k, v in doc.items() if k != "cases"}
    out = []
    idx = list(indices)
    for k in range(0, len(idx), size):
        group = idx[k:k + size]
        f = folder / f"chunk_{k // size:05d}.json"
        f.write_text(json.dumps({**rest, "cases": [doc["cases"][i] for i in group]}))
        out.append((str(f), group))
    return out


def run_chunk(file: str, indices: Sequence[int], method: str | None, speed: float | None,
              exe: str, on_result: Any = None,
              running: "_Running | None" = None) -> list[dict[str, Any]]:
    """Every case of a chunk file in one `marv_sim batch --jsonl` process; result k gets
    "index" indices[k]. on_result(result) is called as each line arrives (progress). Raises
    SimError when the process fails or gives another number of results than cases."""
    cmd = [exe, "batch", file, "--jsonl"]
    if method:
        cmd += ["--method", method]
    if speed is not None:
        cmd += ["--speed", repr(float(speed))]
    out: list[dict[str, Any]] = []
    with tempfile.TemporaryFile(mode="w+") as err:
        with subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=err, text=True) as proc:
            if running is not None and not running.add(proc):
                proc.kill()
                raise SimError("the sweep was stopped", 130)
            assert proc.stdout is not None
            for line in proc.stdout:
                line = line.strip()
                if not line:
                    continue
                if len(out) >= len(indices):
                    proc.kill()
                    raise SimError(f"marv_sim gave more results than the {len(indices)} "
                                   f"case(s) of {file}", 2)
                try:
                    res = json.loads(line)
                except json.JSONDecodeError:
                    res = None
                if not isinstance(res, dict) or not all(k in res for k in RESULT_KEYS):
                    proc.kill()
                    raise SimError(f"marv_sim printed a line that is no result (a JSON object "
                                   f"with {', '.join(RESULT_KEYS)}): {line[:120]!r}", 2)
                res["index"] = indices[len(out)]
                out.append(res)
                if on_result is not None:
                    on_result(res)
            code = proc.wait()
            if running is not None:
                running.discard(proc)
        if code != 0:
            err.seek(0)
            raise SimError(err.read().strip() or f"marv_sim exited {code}", code)
    if len(out) != len(indices):
        raise SimError(f"marv_sim gave {len(out)} result(s) for the {len(indices)} case(s) "
                       f"of {file}", 2)
    return out


class _Fig:
    """A result's figure for a summary line: marv_sim writes null for a non-finite value
    (JSON has no inf/nan), which prints as n/a whatever the format."""

    def __init__(self, v: Any) -> None:
        self.v = v

    def __format__(self, spec: str) -> str:
        return "n/a" if self.v is None else format(self.v, spec)


def summary_line(res: dict[str, Any]) -> str:
    r = {k: (_Fig(v) if k not in ("name", "method", "final_mode", "faults", "jackknife",
                                  "completed") and not isinstance(v, (list, dict)) else v)
         for k, v in res.items()}
    g = "/".join(f"{_Fig(x):.1f}" for x in res["max_abs_gamma_deg"])
    if r["jackknife"]:
        return (f"{r['name']} [{r['method']}]: JACKKNIFE at {r['jackknife_time_s']:.1f} s; "
                f"max|gamma| {g} deg; progress {r['progress_m']:.2f} m")
    if r.get("final_mode") == "fault":
        return (f"{r['name']} [{r['method']}]: no jackknife, but STOPPED by the supervisor "
                f"(faults 0x{r['faults']:x}) at {r['fault_time_s']:.1f} s of {r['sim_time_s']:.1f} s; "
                f"max|gamma| {g} deg; progress {r['progress_m']:.2f} m; "
                f"cross-track final {r['final_cross_track_m']:.3f} m")
    short = ("" if r.get("completed", True) else
             "; NOT completed (progress below 70 % of speed x duration)")
    return (f"{r['name']} [{r['method']}]: no jackknife, {r['sim_time_s']:.1f} s; max|gamma| {g} deg; "
            f"rms cross-track {r['rms_cross_track_m']:.3f} m (final {r['final_cross_track_m']:.3f} m); "
            f"progress {r['progress_m']:.2f} m{short}")


# --------------------------------------------------------------------------------------------
# sim


def add_sim_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", metavar="SCENARIO.json", help="one scenario or {\"cases\": [...]}")
    p.add_argument("--method", metavar="M", help="override the gain-adjustment method "
                   "(fixed, paper, paper_rad, paper_compound, best)")
    p.add_argument("--case", metavar="NAME", help="run only this case of a multi-case file")
    p.add_argument("--speed", type=float, metavar="MPS", help="override speed_mps")
    p.add_argument("--json", metavar="OUT", help="write the result JSON here")
    p.add_argument("--log", metavar="OUT.lcmlog",
                   help="write an LCM log (same channels and types as a live run)")
    p.add_argument("--core", choices=CORES, default="float",
                   help="the controller core: float (float32, default) or fixed (Q16.16, the "
                   "fixed preset's build, built first if needed)")


def sim_main(args: argparse.Namespace) -> int:
    try:
        exe = core_binary(getattr(args, "core", "float"), build=True)
    except SimError as e:
        print(f"tools/marv sim: {e}", file=sys.stderr)
        return e.code
    cmd = [str(exe), "batch", args.scenario]
    for opt, val in (("--method", args.method), ("--case", args.case), ("--json", args.json),
                     ("--log", args.log)):
        if val:
            cmd += [opt, val]
    if args.speed is not None:
        cmd += ["--speed", repr(args.speed)]
    for out in (args.json, args.log):
        if out:
            Path(out).parent.mkdir(parents=True, exist_ok=True)
    return subprocess.run(cmd).returncode


# --------------------------------------------------------------------------------------------
# sweep


def _percentile(xs: Sequence[float], q: float) -> float:
    """Linear-interpolation percentile (numpy's default), without numpy."""
    if not xs:
        return math.nan
    s = sorted(xs)
    pos = (len(s) - 1) * q / 100.0
    lo = math.floor(pos)
    hi = min(lo + 1, len(s) - 1)
    return s[lo] + (s[hi] - s[lo]) * (pos - lo)


def summarise(results: Iterable[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per method: cases, outcome counts and rates, median and p95 of max|gamma|, median rms.

    - jackknife_free: runs without a jackknife of the plant;
    - stopped: runs without a jackknife that the supervisor stopped (final mode "fault");
    - completed: the result's own "completed" (no jackknife, not stopped, and >= 70 % of
      |speed| x duration travelled the right way along the path). Results written before that
      field existed have none: then completed, completed_rate and the completed rms are None;
    - rms_cross_track_m_median: over the runs without a jackknife;
      rms_cross_track_m_median_completed: over the completed runs.
    """
    by: dict[str, list[dict[str, Any]]] = {}
    for r in results:
        by.setdefault(r["method"], []).append(r)
    out: dict[str, dict[str, Any]] = {}
    for m, rs in by.items():
        # a figure marv_sim could not give (null: non-finite) is left out of the statistics
        gmax = [max(g) for g in ([x for x in r["max_abs_gamma_deg"] if x is not None]
                                 for r in rs) if g]
        rms = [r["rms_cross_track_m"] for r in rs
               if not r["jackknife"] and r["rms_cross_track_m"] is not None]
        ok = sum(1 for r in rs if not r["jackknife"])
        stopped = sum(1 for r in rs if not r["jackknife"] and r.get("final_mode") == "fault")
        known = all("completed" in r for r in rs)
        done = sum(1 for r in rs if r.get("completed") is True) if known else None
        rms_done = [r["rms_cross_track_m"] for r in rs
                    if r.get("completed") is True and r["rms_cross_track_m"] is not None]
        out[m] = {
            "cases": len(rs),
            "jackknife_free": ok,
            "jackknife_free_rate": ok / len(rs),
            "jackknife": len(rs) - ok,
            "stopped": stopped,
            "completed": done,
            "completed_rate": done / len(rs) if done is not None else None,
            "max_abs_gamma_deg_median": _percentile(gmax, 50) if gmax else None,
            "max_abs_gamma_deg_p95": _percentile(gmax, 95) if gmax else None,
            "rms_cross_track_m_median": _percentile(rms, 50) if rms else None,
            "rms_cross_track_m_median_completed": (_percentile(rms_done, 50)
                                                   if known and rms_done else None),
        }
    return out


def format_table(summary: dict[str, dict[str, Any]]) -> str:
    head = (f"{'method':<16}{'cases':>7}{'jackknife-free':>16}{'stopped':>9}{'completed':>14}"
            f"{'max|g| med':>12}{'max|g| p95':>12}{'rms med (m)':>13}")
    lines = [head, "-" * len(head)]
    for m, s in summary.items():
        rms = s["rms_cross_track_m_median"]
        done = (f"{s['completed']:>7} ({100 * s['completed_rate']:3.0f}%)"
                if s["completed"] is not None else f"{'n/a':>14}")
        lines.append(f"{m:<16}{s['cases']:>7}{s['jackknife_free']:>9} ({100 * s['jackknife_free_rate']:3.0f}%)"
                     f"{s['stopped']:>9}{done}"
                     f"{s['max_abs_gamma_deg_median']:>12.1f}{s['max_abs_gamma_deg_p95']:>12.1f}"
                     f"{(f'{rms:.4f}' if rms is not None else 'n/a'):>13}")
    lines.append("completed: no jackknife, not stopped by the supervisor, and >= 70 % of "
                 "|speed| x duration travelled along the path")
    return "\n".join(lines)


def parse_shard(text: str) -> tuple[int, int]:
    try:
        k_s, n_s = text.split("/")
        k, n = int(k_s), int(n_s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--shard: expected K/N, got '{text}'") from None
    if not (n >= 1 and 1 <= k <= n):
        raise argparse.ArgumentTypeError(f"--shard: need 1 <= K <= N, got '{text}'")
    return k, n


def shard_indices(count: int, shard: tuple[int, int] | None) -> list[int]:
    """The case indices of shard K/N: every N-th case starting at K-1 (balanced slices)."""
    if shard is None:
        return list(range(count))
    k, n = shard
    return list(range(k - 1, count, n))


def add_sweep_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("cases", metavar="CASES.json", nargs="?",
                   help="a scenario file with {\"cases\": [...]} (or one scenario)")
    p.add_argument("--methods", default="fixed,paper,best", metavar="M1,M2",
                   help="comma-separated methods to run every case under "
                   "(default: fixed,paper,best)")
    p.add_argument("--speed", type=float, metavar="MPS", help="override every case's speed_mps")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="parallel processes (default: all cores)")
    p.add_argument("--shard", type=parse_shard, metavar="K/N",
                   help="run only the K-th of N slices (1-based), for batch schedulers")
    p.add_argument("--dask", metavar="ADDRESS",
                   help="run the cases on a running Dask cluster: its scheduler's address, "
                   "e.g. tcp://HOST:8786 (set-up: docs/dask.md)")
    p.add_argument("--dask-timeout", type=float, default=DASK_TIMEOUT_S, metavar="S",
                   help="with --dask: seconds to wait for the scheduler to answer and for a "
                   f"first worker (default {DASK_TIMEOUT_S:g})")
    p.add_argument("--merge", nargs="+", metavar="SHARD.json",
                   help="combine the outputs of shards (instead of running) into --json OUT")
    p.add_argument("--json", metavar="OUT", help="write {\"cases\": [...], \"summary\": {...}}")
    p.add_argument("--core", choices=CORES, default="float",
                   help="the controller core of every run: float (default) or fixed (Q16.16; "
                   "on a Dask cluster each worker runs its own checkout's fixed build)")


def run_sweep(file: str, methods: Sequence[str], *, speed: float | None = None,
              workers: int | None = None, shard: tuple[int, int] | None = None,
              dask_address: str | None = None, progress: bool = True,
              dask_timeout: float | None = None,
              dask_runs: dict[str, int] | None = None,
              core: str = "float") -> list[dict[str, Any]]:
    """Runs every selected case under every method; results sorted by (index, method).

    progress: a bar on stderr when it is a terminal (marvtools.progress), else nothing.
    With dask_address the runs go to that Dask cluster (dask_timeout: seconds for the scheduler
    to answer and for a first worker); dask_runs, if given, is filled with the number of runs
    each worker did (by its name, or its address when it has none). core: "float" or "fixed"
    (CORES), the controller core of every run.
    """
    exe = core_binary(core, build=not dask_address)
    check_file(file, exe)
    cases = load_cases(file)
    jobs = [(i, m) for i in shard_indices(len(cases), shard) for m in methods]

    def new_bar() -> Any:
        return (progress_bars.bar(total=len(jobs), desc="sweep", unit="run") if progress
                else _NoProgress())

    if dask_address:
        results = _sweep_on_dask(dask_address, file, jobs, methods, speed, new_bar,
                                 DASK_TIMEOUT_S if dask_timeout is None else dask_timeout,
                                 dask_runs, core)
    else:
        results = _sweep_here(file, jobs, len(cases), speed, exe, new_bar, workers)
    other = {str(r.get("core")) for r in results if r.get("core") not in (None, core)}
    if other:
        raise SimError(f"the runs were made by the {', '.join(sorted(other))} core, not the "
                       f"{core} one asked for (a build folder of the other preset in "
                       "$MARV_BUILD_DIR / $MARV_FIXED_BUILD_DIR?)", 2)
    order = {m: k for k, m in enumerate(methods)}
    results.sort(key=lambda r: (r["index"], order.get(r["method"], 99)))
    return results


class _NoProgress:
    """progress=False: no bar, whatever the terminal or MARV_PROGRESS say."""

    def update(self, k: int = 1) -> None:
        pass

    def __enter__(self) -> "_NoProgress":
        return self

    def __exit__(self, *exc: Any) -> None:
        pass


class _Running:
    """The marv_sim processes of a local sweep that are running: when the sweep stops (a
    failed run, Ctrl-C, SIGTERM) they are killed at once instead of finishing their chunks."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._procs: set[subprocess.Popen[str]] = set()
        self._stopped = False

    def add(self, proc: subprocess.Popen[str]) -> bool:
        with self._lock:
            if self._stopped:
                return False
            self._procs.add(proc)
            return True

    def discard(self, proc: subprocess.Popen[str]) -> None:
        with self._lock:
            self._procs.discard(proc)

    def kill_all(self) -> None:
        with self._lock:
            self._stopped = True
            procs = list(self._procs)
        for p in procs:
            try:
                p.kill()
            except OSError:
                pass


def _sweep_here(file: str, jobs: list[tuple[int, str]], n_cases: int, speed: float | None,
                exe: Path, new_bar: Any, workers: int | None) -> list[dict[str, Any]]:
    n = workers or os.cpu_count() or 1
    results: list[dict[str, Any]] = []
    # Threads only wait on child processes here: each chunk of cases (write_chunks) is one
    # `marv_sim batch` process under one method; the bar moves as each run's line arrives.
    methods = list(dict.fromkeys(m for _, m in jobs))
    indices = {m: [i for i, mm in jobs if mm == m] for m in methods}
    tmp = tempfile.TemporaryDirectory(prefix="marv-sweep-")
    pool = ThreadPoolExecutor(max_workers=n)
    running = _Running()
    try:
        with new_bar() as bar:
            lock = threading.Lock()

            def tick(_res: dict[str, Any]) -> None:
                with lock:
                    bar.update()

            futs = []
            for k, m in enumerate(methods):
                folder = Path(tmp.name) / f"m{k:04d}"
                folder.mkdir()
                size = chunk_size(len(indices[m]), n)
                for f, group in write_chunks(file, indices[m], size, folder):
                    futs.append(pool.submit(run_chunk, f, group, m, speed, str(exe), tick,
                                            running))
            for fut in as_completed(futs):
                results.extend(fut.result())
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)   # no new runs after a failure/Ctrl-C
        running.kill_all()                               # and none left running
        pool.shutdown(wait=True)
        tmp.cleanup()
        raise
    pool.shutdown(wait=True)
    tmp.cleanup()
    return results


# --------------------------------------------------------------------------------------------
# sweeps on a Dask cluster (docs/dask.md)
#
# The scheduler and every worker must import marvtools (the scheduler unpickles the task graph,
# which names marvtools.simrun.dask_run): the set-up installs it into .venv, so a cluster
# started with `.venv/bin/dask scheduler` / `.venv/bin/dask worker` of a set-up checkout has
# it. A task carries its case's JSON text (not a path: the worker may be another host) and
# runs the worker's own marv_sim (sim_binary() there: its checkout's build tree, or
# $MARV_BUILD_DIR/sim_host/marv_sim when the worker was started with MARV_BUILD_DIR set).

#: Default of --dask-timeout: seconds for the scheduler to answer, and for a first worker.
DASK_TIMEOUT_S = 10.0

DASK_DOC = "docs/dask.md"


def dask_check_worker(methods: Sequence[str], core: str = "float") -> dict[str, Any]:
    """Runs on each worker (the sweep's preflight, client.run): can it run marv's tasks?

    Returns where it runs and "problem": None, or what stops it (no built marv_sim, a marv_sim
    that does not run or lacks a method of the sweep)."""
    import socket

    info: dict[str, Any] = {"host": socket.gethostname(), "root": str(ROOT), "problem": None}
    try:
        exe = core_binary(core)
    except SimError:
        exe = core_build_dir(core) / "sim_host" / "marv_sim"
        env = os.environ.get("MARV_FIXED_BUILD_DIR" if core == "fixed" else "MARV_BUILD_DIR")
        if core == "fixed" and not env:
            info["problem"] = (f"no built fixed-point marv_sim on host {info['host']}: {exe} "
                               "does not exist (run `tools/marv build --preset fixed` in that "
                               "checkout)")
            return info
        how = (f"the worker's MARV_BUILD_DIR is {env}: set it to a build folder" if env else
               "run `tools/marv setup` or `tools/marv build` in that checkout, or start the "
               "worker with MARV_BUILD_DIR set to a build folder")
        info["problem"] = f"no built marv_sim on host {info['host']}: {exe} does not exist ({how})"
        return info
    info["marv_sim"] = str(exe)
    try:
        r = subprocess.run([str(exe), "methods"], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired) as e:
        info["problem"] = f"{exe} on host {info['host']} does not run: {e}"
        return info
    if r.returncode != 0:
        info["problem"] = (f"{exe} on host {info['host']} does not run (`marv_sim methods` "
                           f"exited {r.returncode}: {r.stderr.strip()[:200]})")
        return info
    known = {ln.split("\t", 1)[0] for ln in r.stdout.splitlines() if ln.strip()}
    missing = [m for m in methods if m not in known]
    if missing:
        info["problem"] = (f"{exe} on host {info['host']} lacks method(s) "
                           f"{', '.join(missing)} (a build of another version? update and "
                           "rebuild that checkout)")
    return info


def dask_check_scheduler() -> dict[str, Any]:
    """Runs on the scheduler (client.run_on_scheduler): that it runs at all shows marvtools is
    importable there."""
    import socket

    return {"host": socket.gethostname(), "root": str(ROOT)}


def dask_run(case_text: str, index: int, method: str | None,
             speed: float | None, core: str = "float") -> tuple[dict[str, Any], str]:
    """One run on a Dask worker: its case's JSON text into a temporary file, the worker's own
    marv_sim on it. Returns (the result, with the case's index in the whole file; the worker's
    name, or its address)."""
    exe = core_binary(core)
    with tempfile.TemporaryDirectory(prefix="marv-task-") as d:
        f = Path(d) / "case.json"
        f.write_text(case_text)
        res = run_case(str(f), 0, method, speed, str(exe))
    res["index"] = index
    try:
        from distributed import get_worker  # type: ignore[import-not-found]

        w = get_worker()
        who = str(w.name) if w.name is not None else str(w.address)
    except (ImportError, ValueError):
        who = "?"
    return res, who


def _remote_error(e: BaseException) -> str:
    """One line for an error that came back from the cluster."""
    import re

    missing = re.search(r"No module named '[^']+'", str(e))
    if missing:
        return missing.group(0)
    lines = str(e).strip().splitlines()
    para = lines[:lines.index("")] if "" in lines else lines      # its first paragraph
    first = " ".join(ln.strip() for ln in para)[:300]
    if type(e) is Exception and first:    # client.run's wrapper of a remote error: its repr
        return first
    return f"{type(e).__name__}: {first}".rstrip(": ")


def _not_importable(e: BaseException) -> bool:
    t = str(e)
    return (isinstance(e, ImportError) or "ModuleNotFoundError" in t or
            "No module named" in t or "deserializ" in t)


def _dask_preflight(client: Any, address: str, methods: Sequence[str],
                    core: str = "float") -> None:
    """Raises SimError (exit 2) with every problem found, unless the scheduler and all workers
    can run marv's tasks."""
    problems: list[str] = []
    try:
        client.run_on_scheduler(dask_check_scheduler)
    except Exception as e:   # noqa: BLE001  (whatever came back: it cannot run our code)
        if _not_importable(e):
            problems.append("the scheduler cannot import marvtools "
                            f"({_remote_error(e)}): start it with `.venv/bin/dask scheduler` "
                            "of a checkout where `tools/marv setup` has run")
        else:
            problems.append(f"the scheduler cannot run marv's code ({_remote_error(e)})")
    info = client.scheduler_info()
    names = {addr: (str(w.get("name")) if w.get("name") not in (None, "") else addr)
             for addr, w in info.get("workers", {}).items()}
    answers = client.run(dask_check_worker, list(methods), core, on_error="return")
    for addr in sorted(answers):
        a = answers[addr]
        name = names.get(addr, addr)
        label = f"worker {name}" + (f" ({addr})" if name != addr else "")
        if isinstance(a, BaseException):
            if _not_importable(a):
                problems.append(f"{label} cannot import marvtools ({_remote_error(a)}): start it "
                                "with `.venv/bin/dask worker ADDRESS` of a checkout where "
                                "`tools/marv setup` has run")
            else:
                problems.append(f"{label} cannot run marv's code ({_remote_error(a)})")
        elif isinstance(a, dict) and a.get("problem"):
            problems.append(f"{label}: {a['problem']}")
    if problems:
        raise SimError(f"the Dask cluster at {address} cannot run marv's tasks:\n  "
                       + "\n  ".join(problems) + f"\n(what each host needs: {DASK_DOC})", 2)


def _connect(client_cls: Any, address: str, timeout: float) -> Any:
    """Client(address) within one overall deadline. Dask's own timeout covers the TCP connect
    but not a peer that accepts and never speaks its protocol (the dashboard's port, printed
    next to the scheduler's, or any other server): there the handshake would wait for ever."""
    import threading

    box: dict[str, Any] = {}

    def connect() -> None:
        try:
            box["client"] = client_cls(address, timeout=timeout)
        except BaseException as e:          # handed to the caller's thread
            box["error"] = e

    th = threading.Thread(target=connect, name="marv-dask-connect", daemon=True)
    th.start()
    th.join(timeout + 2.0)
    if th.is_alive():
        raise TimeoutError(f"the peer accepted the connection but did not answer as a Dask "
                           f"scheduler within {timeout:g} s (a dashboard or other port?)")
    if "error" in box:
        raise box["error"]
    return box["client"]


def _sweep_on_dask(address: str, file: str, jobs: list[tuple[int, str]], methods: Sequence[str],
                   speed: float | None, new_bar: Any, timeout: float,
                   runs_per_worker: dict[str, int] | None,
                   core: str = "float") -> list[dict[str, Any]]:
    try:
        from dask.distributed import Client  # type: ignore[import-not-found]
        from distributed import as_completed as dask_as_completed  # type: ignore[import-not-found]
    except ImportError as e:
        raise SimError(f"--dask needs the Python package dask[distributed] ({e}): run "
                       "`tools/marv setup`", 2) from None
    texts = case_texts(file)
    try:
        client = _connect(Client, address, timeout)
    except (ValueError, TypeError) as e:
        raise SimError(f"--dask {address}: not a Dask scheduler address ({_remote_error(e)}); "
                       "expected tcp://HOST:PORT, as `dask scheduler` prints it", 2) from None
    except (OSError, TimeoutError) as e:
        raise SimError(f"--dask {address}: no Dask scheduler answers there within {timeout:g} s "
                       f"({_remote_error(e)}); start one with `.venv/bin/dask scheduler` "
                       f"(see {DASK_DOC}) and check the address and port", 2) from None
    results: list[dict[str, Any]] = []
    with client:
        try:
            client.wait_for_workers(1, timeout=timeout)
        except (TimeoutError, OSError) as e:
            raise SimError(f"--dask {address}: the scheduler has no workers (none joined within "
                           f"{timeout:g} s); start them with `.venv/bin/dask worker {address}` "
                           f"(see {DASK_DOC})", 2) from None
        _dask_preflight(client, address, methods, core)
        futs = [client.submit(dask_run, texts[i], i, m, speed, core, pure=False)
                for i, m in jobs]
        try:
            with new_bar() as bar:     # only now: no bar before an error of the checks above
                for fut in dask_as_completed(futs):
                    res, who = fut.result()
                    results.append(res)
                    if runs_per_worker is not None:
                        runs_per_worker[who] = runs_per_worker.get(who, 0) + 1
                    bar.update()
        except SimError:
            raise
        except Exception as e:  # noqa: BLE001  (mapped below, or re-raised)
            from distributed import CancelledError, KilledWorker  # type: ignore[import-not-found]
            from distributed.comm.core import CommClosedError  # type: ignore[import-not-found]

            if _not_importable(e):
                raise SimError(f"a run failed on the Dask cluster at {address}: the scheduler "
                               "or a worker could not load marv's task, most likely a worker "
                               "without marvtools that joined after the check "
                               f"({_remote_error(e)}); see {DASK_DOC}", 2) from None
            if isinstance(e, (KilledWorker, CancelledError, CommClosedError, OSError,
                              TimeoutError)):
                raise SimError(f"the Dask cluster at {address} lost runs ({_remote_error(e)}): "
                               "did a worker or the scheduler stop?", 2) from None
            raise
    return results


def merge_outputs(files: Sequence[str]) -> list[dict[str, Any]]:
    results: list[dict[str, Any]] = []
    seen: set[tuple[int, str]] = set()
    for f in files:
        try:
            doc = json.loads(Path(f).read_text())
        except UnicodeDecodeError as e:
            raise SimError(f"--merge: {f} is not a sweep output (not UTF-8 text: byte "
                           f"{e.start} is 0x{e.object[e.start]:02x})", 2) from e
        except (OSError, json.JSONDecodeError) as e:
            raise SimError(f"--merge: cannot read {f}: {e}", 2) from e
        if not isinstance(doc, dict) or not isinstance(doc.get("cases"), list):
            raise SimError(f"--merge: {f} is not a sweep output (no \"cases\" list)", 2)
        for r in doc["cases"]:
            key = (r.get("index", -1), r.get("method", ""))
            if key in seen:
                raise SimError(f"--merge: case {key[0]} under {key[1]} appears twice ({f})", 2)
            seen.add(key)
            results.append(r)
    cores = sorted({str(r["core"]) for r in results if r.get("core") is not None})
    if len(cores) > 1:
        raise SimError(f"--merge: the shards ran different controller cores ({', '.join(cores)})",
                       2)
    results.sort(key=lambda r: (r.get("index", -1), r.get("method", "")))
    return results


def sweep_main(args: argparse.Namespace) -> int:
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    try:
        if args.merge:
            if args.cases:
                raise SimError("--merge takes shard outputs, not a CASES file", 2)
            results = merge_outputs(args.merge)
        else:
            if not args.cases:
                raise SimError("a CASES.json file is required (or --merge)", 2)
            if not methods:
                raise SimError("--methods: no method given", 2)
            if args.workers is not None and args.workers < 1:
                raise SimError("--workers must be >= 1", 2)
            if args.dask_timeout <= 0:
                raise SimError("--dask-timeout must be > 0", 2)
            t0 = time.monotonic()
            per_worker: dict[str, int] = {}
            results = run_sweep(args.cases, methods, speed=args.speed, workers=args.workers,
                                shard=args.shard, dask_address=args.dask,
                                dask_timeout=args.dask_timeout, dask_runs=per_worker,
                                core=getattr(args, "core", "float"))
            wall = time.monotonic() - t0
            print(f"[sweep] {len(results)} runs in {wall:.1f} s")
            if args.dask:
                print(f"[sweep] on the Dask cluster {args.dask}: runs per worker: "
                      + ", ".join(f"{w} {n}" for w, n in sorted(per_worker.items())))
    except SimError as e:
        print(f"tools/marv sweep: {e}", file=sys.stderr)
        return e.code
    summary = summarise(results)
    print(format_table(summary))
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        doc: dict[str, Any] = {"cases": results, "summary": summary}
        if args.cases:
            # where the starts came from (relative to the output, as `tools/marv report`
            # resolves it), for the sweep's outcome map
            doc["cases_file"] = os.path.relpath(os.path.abspath(args.cases),
                                                os.path.dirname(os.path.abspath(args.json)))
        Path(args.json).write_text(json.dumps(doc, indent=1) + "\n")
        print(f"[sweep] wrote {args.json}")
    return 0


# --------------------------------------------------------------------------------------------
# random cases (the seeded sweep of the reproduction, and the benchmark)


def lemniscate(a: float, t: float) -> tuple[float, float, float, float]:
    """Point and unit tangent (towards increasing t) of the Bernoulli lemniscate."""
    s, c = math.sin(t), math.cos(t)
    d = 1.0 + s * s
    x, y = a * c / d, a * s * c / d
    dx = (-a * s * d - a * c * 2 * s * c) / (d * d)
    dy = (a * (c * c - s * s) * d - a * s * c * 2 * s * c) / (d * d)
    n = math.hypot(dx, dy)
    return x, y, dx / n, dy / n


def lemniscate_start(rng: Any, a: float, max_offset: float,
                     max_heading_dev_deg: float) -> dict[str, float]:
    """One seeded start near the paper's lemniscate (the draws random_cases and the case sets
    share, in this order): a path parameter t uniform over [-pi, pi), a normal offset uniform
    over [-max_offset, max_offset] (positive to the left of the tangent), and a heading
    deviation uniform over [-max_heading_dev_deg, max_heading_dev_deg] from the tangent +T
    (the reversing direction for a negative speed, see random_cases). Returns t, offset_m,
    dev_deg and the start itself: x_m, y_m (the control point) and heading_deg in [-180, 180).
    """
    t = rng.uniform(-math.pi, math.pi)
    x, y, tx, ty = lemniscate(a, t)
    off = rng.uniform(-max_offset, max_offset)
    dev = rng.uniform(-max_heading_dev_deg, max_heading_dev_deg)
    heading = math.degrees(math.atan2(ty, tx)) + dev
    heading = (heading + 180.0) % 360.0 - 180.0
    return {"t": t, "offset_m": off, "dev_deg": dev, "x_m": x - off * ty, "y_m": y + off * tx,
            "heading_deg": heading}


def random_cases(n: int, seed: int, *, a: float = 2.0, speed: float = -0.35,
                 duration: float = 60.0, max_offset: float = 1.0,
                 max_heading_dev_deg: float = 60.0) -> dict[str, Any]:
    """Seeded random initial configurations on the paper's lemniscate.

    The control point lies within `max_offset` of the path (a random path point plus a random
    normal offset); the chain is aligned, its heading within +-max_heading_dev_deg of the
    reversing direction: with speed < 0 the point travels along speed * T, and a reversing
    chain faces the opposite way, so its heading is the direction of -sign(speed) * T, i.e. of
    +T for the paper's negative speed (and of +T too for forward driving with speed > 0).
    The case sets of `tools/marv cases` (marvtools.cases) draw their starts the same way.
    """
    import random

    rng = random.Random(seed)
    cases = []
    for k in range(n):
        st = lemniscate_start(rng, a, max_offset, max_heading_dev_deg)
        cases.append({
            "name": f"rand_{seed}_{k:04d}",
            "path": {"type": "lemniscate", "a_m": a},
            "speed_mps": speed,
            "duration_s": duration,
            "initial": {"x_m": round(st["x_m"], 6), "y_m": round(st["y_m"], 6),
                        "heading_deg": round(st["heading_deg"], 4), "gamma1_deg": 0.0,
                        "gamma2_deg": 0.0},
            "method": "paper",
            "seed": seed * 100000 + k,
        })
    return {"cases": cases}
