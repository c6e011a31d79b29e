"""`tools/marv results`: the completed-rate table of the method comparison (issue 12).

For every cell (set, speed, trailers) it generates the case set (marvtools.cases, the same
--seed for every cell: the same path points and offsets throughout), runs it under every
method with simrun.run_sweep (all cores by default) and writes:

- DIR/cases/<cell>.json: the cases of the cell (a scenario file);
- DIR/runs/<cell>.json: the sweep output, {"cases": [...results...], "summary": {...}};
- DIR/results.json: {"config": {...}, "cells": [{"set", "speed_mps", "trailers", "cases_file",
  "runs_file", "methods": {M: {"cases", "completed", "completed_rate", "jackknife",
  "stopped", "rms_cross_track_m_median_completed"}}}]};
- DIR/results.md: the table (rows set x speed x trailers, a column per method with
  "completed %"), then the outcome counts per method.

<cell> is <set>_v<speed>_t<trailers>, e.g. near_v0.35_t2. "completed" is the result's own
field (docs/simulator.md): no jackknife, not stopped by the supervisor, and progress >= 70 %
of |speed| x duration along the path in the reversing direction.
"""
from __future__ import annotations

import argparse
import json
import re
import sys
import time
from pathlib import Path
from typing import Any, Sequence

from marvtools import ROOT, cases, simrun

DEFAULT_METHODS = ("fixed", "paper", "best")
DEFAULT_SPEEDS = (0.35, 0.5, 0.75)
DEFAULT_TRAILERS = (2, 3)
DEFAULT_SETS = ("near", "any")
DEFAULT_N = 1000
DEFAULT_SEED = 1

SET_TEXT = {
    "near": "heading within 60 deg of the reversing direction, <= 1 m off the path",
    "any": "heading uniform over 360 deg, <= 1 m off the path",
}
COMPLETED_TEXT = ("no jackknife, not stopped by the supervisor, and progress >= 70 % of "
                  "|speed| x duration along the path in the reversing direction")
CELL_KEYS = ("cases", "completed", "completed_rate", "jackknife", "stopped",
             "rms_cross_track_m_median_completed")


def method_type(text: str) -> str:
    if not re.fullmatch(r"[A-Za-z0-9_]+", text):
        raise argparse.ArgumentTypeError(f"methods: not a method name: '{text}'")
    return text


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--n", type=cases.n_type, default=DEFAULT_N, metavar="N",
                   help=f"cases per cell (default {DEFAULT_N})")
    p.add_argument("--seed", type=cases.seed_type, default=DEFAULT_SEED, metavar="S",
                   help=f"seed of the case sets, the same for every cell (default {DEFAULT_SEED})")
    p.add_argument("--methods", type=cases.list_type(method_type, "methods"),
                   default=list(DEFAULT_METHODS), metavar="M1,M2",
                   help="methods to compare (default: fixed,paper,best)")
    p.add_argument("--speeds", type=cases.list_type(cases.speed_type, "speeds"),
                   default=list(DEFAULT_SPEEDS), metavar="V1,V2",
                   help="reversing speeds in m/s, each in (0, 2] (default: 0.35,0.5,0.75)")
    p.add_argument("--trailers", type=cases.list_type(cases.trailers_type, "trailers"),
                   default=list(DEFAULT_TRAILERS), metavar="N1,N2",
                   help="trailer counts, each in 1..4 (default: 2,3)")
    p.add_argument("--sets", type=cases.list_type(cases.set_type, "sets"),
                   default=list(DEFAULT_SETS), metavar="S1,S2",
                   help="case sets: near, any (default: near,any)")
    p.add_argument("--duration", type=cases.duration_type, default=cases.DEFAULT_DURATION,
                   metavar="S", help=f"duration of every case (default {cases.DEFAULT_DURATION:g} s)")
    cases.add_sensor_arguments(p)
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="parallel processes (default: all cores)")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="output folder (default: out/results)")


def cell_name(set_name: str, speed: float, trailers: int) -> str:
    return f"{set_name}_v{speed:g}_t{trailers}"


def command_line(cfg: dict[str, Any]) -> str:
    return (f"tools/marv results --n {cfg['n']} --seed {cfg['seed']} "
            f"--methods {','.join(cfg['methods'])} "
            f"--speeds {','.join(f'{v:g}' for v in cfg['speeds'])} "
            f"--trailers {','.join(str(t) for t in cfg['trailers'])} "
            f"--sets {','.join(cfg['sets'])} --duration {cfg['duration_s']:g}"
            + (f" --sensors {cfg['sensors']}" if "sensors" in cfg else "")
            + (f" --hitch-noise {cfg['hitch_noise_counts']:g}"
               if cfg.get("hitch_noise_counts") else ""))


def run_cell(out: Path, set_name: str, speed: float, tr: int, *, n: int, seed: int,
             methods: Sequence[str], duration: float = 60.0, workers: int | None = None,
             progress: bool = True, log: Any = None, label: str = "results",
             sensors: str = "ideal", hitch_noise: float = 0.0) -> dict[str, Any]:
    """One cell: writes DIR/cases/<cell>.json and DIR/runs/<cell>.json; returns the cell's
    entry of results.json."""
    (out / "cases").mkdir(parents=True, exist_ok=True)
    (out / "runs").mkdir(parents=True, exist_ok=True)
    name = cell_name(set_name, speed, tr)
    cf = out / "cases" / f"{name}.json"
    cf.write_text(cases.dumps(cases.case_set(set_name, n, seed, trailers=tr, speed=speed,
                                             duration=duration, sensors=sensors,
                                             hitch_noise=hitch_noise)))
    t0 = time.monotonic()
    rs = simrun.run_sweep(str(cf), methods, workers=workers, progress=progress)
    wall = time.monotonic() - t0
    summary = simrun.summarise(rs)
    rf = out / "runs" / f"{name}.json"
    rf.write_text(json.dumps({"cases": rs, "summary": summary}, indent=1) + "\n")
    per = {m: {k: summary[m][k] for k in CELL_KEYS} for m in methods}
    if log is not None:
        rates = ", ".join(f"{m} {100 * per[m]['completed_rate']:.1f} %" for m in methods)
        print(f"[{label}] {set_name} {speed:g} m/s {tr} trailers: completed {rates} "
              f"({len(rs)} runs, {wall:.1f} s)", file=log, flush=True)
    return {"set": set_name, "speed_mps": speed, "trailers": tr,
            "cases_file": str(cf.relative_to(out)), "runs_file": str(rf.relative_to(out)),
            "methods": per}


def run_results(out: Path, *, n: int, seed: int, methods: Sequence[str], speeds: Sequence[float],
                trailers: Sequence[int], sets: Sequence[str], duration: float = 60.0,
                workers: int | None = None, progress: bool = True,
                log: Any = None, sensors: str = "ideal",
                hitch_noise: float = 0.0) -> dict[str, Any]:
    """Runs every cell and writes the files; returns the results.json document."""
    cfg = {"n": n, "seed": seed, "methods": list(methods), "speeds": list(speeds),
           "trailers": list(trailers), "sets": list(sets), "duration_s": duration}
    if sensors != "ideal" or hitch_noise > 0.0:
        cfg["sensors"] = sensors
        cfg["hitch_noise_counts"] = hitch_noise
    cells = [run_cell(out, set_name, speed, tr, n=n, seed=seed, methods=methods,
                      duration=duration, workers=workers, progress=progress, log=log,
                      sensors=sensors, hitch_noise=hitch_noise)
             for set_name in sets for speed in speeds for tr in trailers]
    doc = {"config": cfg,
           "completed": COMPLETED_TEXT,
           "command": command_line(cfg),
           "cells": cells}
    (out / "results.json").write_text(json.dumps(doc, indent=1) + "\n")
    (out / "results.md").write_text(markdown(doc))
    return doc


def sensors_text(cfg: dict[str, Any]) -> str:
    if cfg.get("sensors", "ideal") == "ideal":
        return "ideal sensors"
    noise = cfg.get("hitch_noise_counts", 0.0)
    return ("the controller fed from the simulated wheel and hitch encoders"
            + (f" (hitch noise {noise:g} count std)" if noise else ""))


def _pct(x: float | None) -> str:
    return "n/a" if x is None else f"{100 * x:.1f} %"


def markdown(doc: dict[str, Any]) -> str:
    cfg = doc["config"]
    methods = cfg["methods"]
    lines = [
        "# Completed rates",
        "",
        f"{cfg['n']} cases per cell (seed {cfg['seed']}: the same starts in every cell), "
        f"{cfg['duration_s']:g} s each, the paper's lemniscate (a = 2 m), a straight chain at the "
        f"start, {sensors_text(cfg)}, default drive limits. Sets: "
        + "; ".join(f"**{s}**: {SET_TEXT[s]}" for s in cfg["sets"]) + ".",
        "",
        f"*completed*: {doc['completed']}.",
        "",
        f"Made with `{doc['command']}`.",
        "",
        "| set | speed (m/s) | trailers | " + " | ".join(methods) + " |",
        "|---|---|---|" + "---|" * len(methods),
    ]
    for c in doc["cells"]:
        lines.append(f"| {c['set']} | {c['speed_mps']:g} | {c['trailers']} | "
                     + " | ".join(_pct(c["methods"][m]["completed_rate"]) for m in methods) + " |")
    lines += [
        "",
        "Outcomes per method (median rms cross-track over the method's completed cases):",
        "",
        "| set | speed (m/s) | trailers | method | cases | completed | jackknife | stopped "
        "| median rms cross-track (m) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for c in doc["cells"]:
        for m in methods:
            s = c["methods"][m]
            rms = s["rms_cross_track_m_median_completed"]
            lines.append(f"| {c['set']} | {c['speed_mps']:g} | {c['trailers']} | {m} | {s['cases']} "
                         f"| {s['completed']} | {s['jackknife']} | {s['stopped']} "
                         f"| {'n/a' if rms is None else f'{rms:.4f}'} |")
    return "\n".join(lines) + "\n"


def main(args: argparse.Namespace) -> int:
    if args.workers is not None and args.workers < 1:
        print("tools/marv results: --workers must be >= 1", file=sys.stderr)
        return 2
    err = cases.sensor_arguments_error(args)
    if err:
        print(f"tools/marv results: {err}", file=sys.stderr)
        return 2
    out = Path(args.out) if args.out else ROOT / "out" / "results"
    t0 = time.monotonic()
    try:
        run_results(out, n=args.n, seed=args.seed, methods=args.methods, speeds=args.speeds,
                    trailers=args.trailers, sets=args.sets, duration=args.duration,
                    workers=args.workers, log=sys.stdout, sensors=args.sensors,
                    hitch_noise=args.hitch_noise)
    except simrun.SimError as e:
        print(f"tools/marv results: {e}", file=sys.stderr)
        return e.code
    print(f"[results] {time.monotonic() - t0:.1f} s; wrote {out / 'results.json'} and "
          f"{out / 'results.md'}")
    return 0
