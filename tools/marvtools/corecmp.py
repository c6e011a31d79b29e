"""The fixed-point core against the float one (issue 13, docs/fixed-point.md).

`tools/marv corecmp` runs the same scenarios with both builds of the controller core (the
`default` tree's marv_sim: float32; the `fixed` tree's: Q16.16, the same sources) and reports
- per paper scenario and method: whether the outcome is the same (jackknife, completed), and the
  largest distance between the two runs' control points (the plant's true control point, from
  the runs' LCM logs, sample by sample at 50 Hz while both runs last);
- on a sweep of seeded starts: the share of runs whose outcome is the same.
Goals: the same outcome on >= 98 % of the runs, the control point within 1 cm on the paper
scenarios.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
from pathlib import Path
from typing import Any, Sequence

from marvtools import ROOT, logread, simrun

PAPER_SCENARIOS = ("paper_a", "paper_a_perp", "paper_b", "paper_b_perp", "paper_c",
                   "paper_c_perp")
GOAL_SAME_OUTCOME = 0.98
GOAL_CONTROL_POINT_M = 0.01


def outcome(res: dict[str, Any]) -> tuple[bool, bool]:
    """What must agree: (jackknife, completed)."""
    return bool(res.get("jackknife")), bool(res.get("completed"))


def run_logged(exe: Path, scenario: Path, method: str, log: Path, core: str) -> dict[str, Any]:
    """One batch run of `core`'s marv_sim with its LCM log; the result record."""
    import subprocess

    r = subprocess.run([str(exe), "batch", str(scenario), "--method", method, "--jsonl",
                        "--log", str(log)], capture_output=True, text=True)
    if r.returncode != 0:
        raise simrun.SimError(f"{exe} batch {scenario.name} --method {method}: "
                              f"{r.stderr.strip() or f'exit {r.returncode}'}", 2)
    line = r.stdout.strip().splitlines()[-1]
    res = json.loads(line)
    check_core(res, core, exe)
    return res


def check_core(res: dict[str, Any], core: str, where: Any) -> None:
    """A run of the other core than asked for (a build folder of the other preset, e.g. a wrong
    $MARV_FIXED_BUILD_DIR) would compare a core with itself: an error."""
    if res.get("core") != core:
        raise simrun.SimError(f"{where}: its result says core {res.get('core')!r}, expected "
                              f"{core!r} (a build folder of the other preset?)", 2)


def control_point_gap(log_a: Path, log_b: Path) -> tuple[float, int]:
    """The largest distance (m) between the two logs' control points over the samples both
    have (the same 50 Hz state period, from t = 0), and the number of samples compared."""
    a = logread.read_log(log_a).require_state()
    b = logread.read_log(log_b).require_state()
    n = min(len(a["t"]), len(b["t"]))
    worst = 0.0
    for k in range(n):
        if abs(float(a["t"][k]) - float(b["t"][k])) > 1e-6:
            raise simrun.SimError(f"{log_a} and {log_b}: state sample {k} at different times "
                                  f"({a['t'][k]} s, {b['t'][k]} s)", 2)
        d = math.hypot(float(a["xc"][k]) - float(b["xc"][k]),
                       float(a["yc"][k]) - float(b["yc"][k]))
        worst = max(worst, d)
    return worst, n


def compare_paper(methods: Sequence[str], scenarios: Sequence[str] = PAPER_SCENARIOS,
                  float_exe: Path | None = None,
                  fixed_exe: Path | None = None) -> list[dict[str, Any]]:
    float_exe = float_exe or simrun.core_binary("float")
    fixed_exe = fixed_exe or simrun.core_binary("fixed")
    rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory(prefix="marv-corecmp-") as d:
        for name in scenarios:
            sc = ROOT / "scenarios" / f"{name}.json"
            for m in methods:
                la, lb = Path(d) / f"{name}-{m}-float.lcmlog", Path(d) / f"{name}-{m}-fixed.lcmlog"
                ra = run_logged(float_exe, sc, m, la, "float")
                rb = run_logged(fixed_exe, sc, m, lb, "fixed")
                gap, n = control_point_gap(la, lb)
                rows.append({"scenario": name, "method": m, "float": outcome(ra),
                             "fixed": outcome(rb), "same_outcome": outcome(ra) == outcome(rb),
                             "control_point_max_gap_m": gap, "samples": n,
                             "float_core": ra.get("core"), "fixed_core": rb.get("core"),
                             "max_abs_gamma_deg": {"float": ra.get("max_abs_gamma_deg"),
                                                   "fixed": rb.get("max_abs_gamma_deg")}})
    return rows


def compare_sweep(cases: str, methods: Sequence[str],
                  workers: int | None = None) -> dict[str, Any]:
    fl = simrun.run_sweep(cases, methods, workers=workers, progress=False, core="float")
    fx = simrun.run_sweep(cases, methods, workers=workers, progress=False, core="fixed")
    for rs, core in ((fl, "float"), (fx, "fixed")):
        for r in rs:
            check_core(r, core, f"{cases} case {r.get('index')}")
    by = {(r["index"], r["method"]): r for r in fl}
    per: dict[str, dict[str, int]] = {m: {"runs": 0, "same": 0} for m in methods}
    differ: list[dict[str, Any]] = []
    for r in fx:
        a = by[(r["index"], r["method"])]
        p = per[r["method"]]
        p["runs"] += 1
        if outcome(a) == outcome(r):
            p["same"] += 1
        else:
            differ.append({"index": r["index"], "method": r["method"], "float": outcome(a),
                           "fixed": outcome(r)})
    runs = sum(p["runs"] for p in per.values())
    same = sum(p["same"] for p in per.values())
    return {"cases": cases, "runs": runs, "same": same,
            "same_share": same / runs if runs else 0.0, "per_method": per, "differ": differ}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--methods", default="fixed,paper,best", metavar="M1,M2",
                   help="methods to compare under (default: fixed,paper,best)")
    p.add_argument("--cases", metavar="CASES.json",
                   help="also compare a sweep of these cases (e.g. `tools/marv cases --set any "
                   "--n 1000 --seed 1`)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="parallel processes of the sweep (default: all cores)")
    p.add_argument("--json", metavar="OUT", help="write the figures as JSON")


def main(args: argparse.Namespace) -> int:
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    try:
        simrun.core_binary("fixed", build=True)
        rows = compare_paper(methods)
        sweep = compare_sweep(args.cases, methods, args.workers) if args.cases else None
    except (simrun.SimError, logread.LogReadError) as e:
        print(f"tools/marv corecmp: {e}", file=sys.stderr)
        return getattr(e, "code", 2)
    print(f"{'scenario':<14} {'method':<7} {'float':<15} {'fixed':<15} {'control point gap':>18}")
    for r in rows:
        def word(o: tuple[bool, bool]) -> str:
            return "jackknife" if o[0] else ("completed" if o[1] else "not completed")
        print(f"{r['scenario']:<14} {r['method']:<7} {word(r['float']):<15} "
              f"{word(r['fixed']):<15} {r['control_point_max_gap_m'] * 1000:>15.2f} mm")
    same = sum(r["same_outcome"] for r in rows)
    gap = max(r["control_point_max_gap_m"] for r in rows)
    ok = same / len(rows) >= GOAL_SAME_OUTCOME and gap <= GOAL_CONTROL_POINT_M
    print(f"paper scenarios: same outcome {same}/{len(rows)}; largest control point gap "
          f"{gap * 1000:.2f} mm (goals: >= {GOAL_SAME_OUTCOME:.0%}, <= "
          f"{GOAL_CONTROL_POINT_M * 1000:.0f} mm)")
    if sweep is not None:
        print(f"sweep {sweep['cases']}: same outcome {sweep['same']}/{sweep['runs']} "
              f"({sweep['same_share']:.1%}); per method: " +
              ", ".join(f"{m} {p['same']}/{p['runs']}" for m, p in sweep["per_method"].items()))
        ok = ok and sweep["same_share"] >= GOAL_SAME_OUTCOME
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps({"paper": rows, "sweep": sweep,
                                               "goals_met": ok}, indent=1) + "\n")
    print("goals met" if ok else "goals NOT met")
    return 0 if ok else 1
