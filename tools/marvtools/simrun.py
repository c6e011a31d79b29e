"""Batch runs of the simulator: `tools/marv sim`, `sweep` and the helpers `paper` and `bench` use.

Every run is the C program `marv_sim batch` (sim_host/src/sim_main.c): the plant and the real
controller core in lockstep. Scenario files are validated by the C parser (one
implementation of the contract); Python only reads them to count and name the cases.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import tempfile
import sys
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path
from typing import Any, Iterable, Sequence

from marvtools import ROOT, build_dir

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


def sim_binary(preset: str | None = None) -> Path:
    exe = build_dir(preset) / "sim_host" / "marv_sim"
    if not exe.exists():
        raise SimError(f"{exe} is not built: run `tools/marv build` first", 2)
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


def split_cases(path: str | os.PathLike[str], folder: Path) -> list[str]:
    """One file per case of a {"cases": [...]} file, so that each run's process parses its own
    case only: from a 1000-case file the parse was a third of a 60-s run's time. The cases are
    unchanged (a case holds all its keys, its seed included)."""
    doc = json.loads(Path(path).read_text())
    rest = {k: v for k, v in doc.items() if k != "cases"}
    out = []
    for i, case in enumerate(doc["cases"]):
        f = folder / f"case_{i:06d}.json"
        f.write_text(json.dumps({**rest, "cases": [case]}))
        out.append(str(f))
    return out


def _run_split(file: str, index: int, method: str | None, speed: float | None,
               exe: str | None) -> dict[str, Any]:
    res = run_case(file, 0, method, speed, exe)
    res["index"] = index  # its index in the whole file
    return res


def summary_line(r: dict[str, Any]) -> str:
    g = "/".join(f"{x:.1f}" for x in r["max_abs_gamma_deg"])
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


def sim_main(args: argparse.Namespace) -> int:
    try:
        exe = sim_binary()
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
        gmax = [max(r["max_abs_gamma_deg"]) for r in rs]
        rms = [r["rms_cross_track_m"] for r in rs if not r["jackknife"]]
        ok = sum(1 for r in rs if not r["jackknife"])
        stopped = sum(1 for r in rs if not r["jackknife"] and r.get("final_mode") == "fault")
        known = all("completed" in r for r in rs)
        done = sum(1 for r in rs if r.get("completed") is True) if known else None
        rms_done = [r["rms_cross_track_m"] for r in rs if r.get("completed") is True]
        out[m] = {
            "cases": len(rs),
            "jackknife_free": ok,
            "jackknife_free_rate": ok / len(rs),
            "jackknife": len(rs) - ok,
            "stopped": stopped,
            "completed": done,
            "completed_rate": done / len(rs) if done is not None else None,
            "max_abs_gamma_deg_median": _percentile(gmax, 50),
            "max_abs_gamma_deg_p95": _percentile(gmax, 95),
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
                   help="run the cases on an existing Dask cluster (scheduler address)")
    p.add_argument("--merge", nargs="+", metavar="SHARD.json",
                   help="combine the outputs of shards (instead of running) into --json OUT")
    p.add_argument("--json", metavar="OUT", help="write {\"cases\": [...], \"summary\": {...}}")


class Progress:
    """A one-line progress counter on stderr, only on a terminal."""

    def __init__(self, total: int, label: str = "sweep") -> None:
        self.total, self.label, self.done = total, label, 0
        self.tty = sys.stderr.isatty()
        self.t0 = time.monotonic()

    def step(self) -> None:
        self.done += 1
        if self.tty and (self.done == self.total or self.done % 10 == 0):
            el = time.monotonic() - self.t0
            print(f"\r[{self.label}] {self.done}/{self.total} runs, {el:.1f} s", end="",
                  file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.tty:
            print(file=sys.stderr)


def run_sweep(file: str, methods: Sequence[str], *, speed: float | None = None,
              workers: int | None = None, shard: tuple[int, int] | None = None,
              dask_address: str | None = None, progress: bool = True) -> list[dict[str, Any]]:
    """Runs every selected case under every method; results sorted by (index, method)."""
    exe = sim_binary()
    check_file(file, exe)
    cases = load_cases(file)
    jobs = [(i, m) for i in shard_indices(len(cases), shard) for m in methods]
    prog = Progress(len(jobs)) if progress else None
    results: list[dict[str, Any]] = []
    if dask_address:
        from dask.distributed import Client  # type: ignore[import-not-found]

        with Client(dask_address) as client:
            futs = [client.submit(run_case, os.path.abspath(file), i, m, speed, str(exe),
                                  pure=False) for i, m in jobs]
            for fut in as_completed_dask(futs):
                results.append(fut.result())
                if prog:
                    prog.step()
    else:
        n = workers or os.cpu_count() or 1
        # Threads only wait on child processes here: each run is its own `marv_sim` process,
        # given a file with its case alone (split_cases) when the file has several
        tmp = tempfile.TemporaryDirectory(prefix="marv-sweep-")
        split = split_cases(file, Path(tmp.name)) if len(cases) > 1 else None
        pool = ThreadPoolExecutor(max_workers=n)
        try:
            if split is not None:
                futs = [pool.submit(_run_split, split[i], i, m, speed, str(exe)) for i, m in jobs]
            else:
                futs = [pool.submit(run_case, file, i, m, speed, str(exe)) for i, m in jobs]
            for fut in as_completed(futs):
                results.append(fut.result())
                if prog:
                    prog.step()
        except BaseException:
            pool.shutdown(wait=False, cancel_futures=True)   # no new runs after a failure/Ctrl-C
            tmp.cleanup()
            raise
        pool.shutdown(wait=True)
        tmp.cleanup()
    if prog:
        prog.close()
    order = {m: k for k, m in enumerate(methods)}
    results.sort(key=lambda r: (r["index"], order.get(r["method"], 99)))
    return results


def as_completed_dask(futs: list[Any]) -> Iterable[Any]:
    from dask.distributed import as_completed as dask_as_completed  # type: ignore[import-not-found]

    return dask_as_completed(futs)


def merge_outputs(files: Sequence[str]) -> list[dict[str, Any]]:
    results: list[dict[str, Any]] = []
    seen: set[tuple[int, str]] = set()
    for f in files:
        try:
            doc = json.loads(Path(f).read_text())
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
            t0 = time.monotonic()
            results = run_sweep(args.cases, methods, speed=args.speed, workers=args.workers,
                                shard=args.shard, dask_address=args.dask)
            wall = time.monotonic() - t0
            print(f"[sweep] {len(results)} runs in {wall:.1f} s")
    except SimError as e:
        print(f"tools/marv sweep: {e}", file=sys.stderr)
        return e.code
    summary = summarise(results)
    print(format_table(summary))
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps({"cases": results, "summary": summary}, indent=1) + "\n")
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
