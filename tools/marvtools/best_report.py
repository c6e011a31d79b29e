"""The tables of docs/best.md from `tools/marv results` and `tools/marv ablation` output:
completed rates and the issue's goals, the steady-state RMS cross-track of `paper` and `best`
on the cases both complete, and `best` with encoders and hitch noise against ideal sensors.

    python3 -m marvtools.best_report RESULTS_DIR [--encoders ENC_DIR]

Reads DIR/results.json and DIR/runs/<cell>.json (the per-case results); prints Markdown.
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path
from typing import Any

# the goals for best: (set, speed, trailers) -> completed rate
GOALS = {("near", 0.35, 2): 0.99, ("near", 0.5, 2): 0.99, ("near", 0.75, 2): 0.95,
         ("any", 0.35, 2): 0.95, ("any", 0.5, 2): 0.95, ("any", 0.35, 3): 0.90}


def load(d: Path) -> dict[str, Any]:
    return json.loads((d / "results.json").read_text())


def runs(d: Path, cell: dict[str, Any]) -> list[dict[str, Any]]:
    f = Path(cell["runs_file"])
    if not f.is_absolute():
        f = d / "runs" / f.name
    return json.loads(f.read_text())["cases"]


def key(c: dict[str, Any]) -> tuple[str, float, int]:
    return (c["set"], float(c["speed_mps"]), int(c["trailers"]))


def pct(x: float | None) -> str:
    return "-" if x is None else f"{100.0 * x:.1f} %"


def rate(m: dict[str, Any], method: str) -> float | None:
    """A method's completed rate in a cell, None when the cell lacks it."""
    v = m.get(method, {}).get("completed_rate")
    return float(v) if isinstance(v, (int, float)) else None


def table(doc: dict[str, Any]) -> tuple[str, list[str]]:
    methods = doc["config"]["methods"]
    lines = ["| set | speed | trailers | " + " | ".join(methods) + " | best: jackknife / stopped |",
             "|---|---|---|" + "---|" * len(methods) + "---|"]
    fails = []
    for c in doc["cells"]:
        m = c["methods"]
        b = m.get("best", {})
        lines.append(f"| {c['set']} | {c['speed_mps']} | {c['trailers']} | "
                     + " | ".join(pct(rate(m, x)) for x in methods)
                     + f" | {b.get('jackknife', '-')} / {b.get('stopped', '-')} |")
        g = GOALS.get(key(c))
        r = rate(m, "best")
        if g is not None and (r is None or r < g):
            fails.append(f"{key(c)}: {pct(r)} < {pct(g)}")
    return "\n".join(lines), fails


def goals(doc: dict[str, Any]) -> str:
    by = {key(c): rate(c["methods"], "best") for c in doc["cells"]}
    lines = ["| goal | measured | met |", "|---|---|---|"]
    for k, g in GOALS.items():
        v = by.get(k)
        lines.append(f"| {k[0]} set, {k[1]} m/s, {k[2]} trailers: >= {pct(g)} | "
                     f"{pct(v) if v is not None else '-'} | "
                     f"{'yes' if v is not None and v >= g else 'NO'} |")
    return "\n".join(lines)


def rms(d: Path, doc: dict[str, Any]) -> tuple[str, list[str]]:
    lines = ["| set | speed | trailers | both complete | paper median / mean | best median / mean "
             "| best <= paper (cases) |", "|---|---|---|---|---|---|---|"]
    worse = []
    for c in doc["cells"]:
        if not {"paper", "best"} <= set(c["methods"]):
            continue
        by: dict[int, dict[str, dict[str, Any]]] = {}
        for r in runs(d, c):
            by.setdefault(r["index"], {})[r["method"]] = r
        pairs = [(v["paper"]["rms_cross_track_m"], v["best"]["rms_cross_track_m"])
                 for v in by.values() if "paper" in v and "best" in v
                 and v["paper"]["completed"] and v["best"]["completed"]]
        if not pairs:
            continue
        p = [a for a, _ in pairs]
        b = [x for _, x in pairs]
        le = sum(1 for a, x in pairs if x <= a + 1e-6)
        pm, bm = statistics.median(p), statistics.median(b)
        lines.append(f"| {c['set']} | {c['speed_mps']} | {c['trailers']} | {len(pairs)} | "
                     f"{pm * 1e3:.2f} / {statistics.fmean(p) * 1e3:.2f} mm | "
                     f"{bm * 1e3:.2f} / {statistics.fmean(b) * 1e3:.2f} mm | {le} |")
        if bm > pm or statistics.fmean(b) > statistics.fmean(p):
            worse.append(str(key(c)))
    return "\n".join(lines), worse


def encoders(doc: dict[str, Any], enc: dict[str, Any]) -> tuple[str, list[str]]:
    for k in ("n", "seed", "duration_s"):
        a, b = doc.get("config", {}).get(k), enc.get("config", {}).get(k)
        if a != b:
            raise ValueError(f"the two result sets differ in {k} ({a} and {b}): not comparable")
    ideal = {key(c): rate(c["methods"], "best") for c in doc["cells"]}
    lines = ["| set | speed | trailers | ideal | encoders, 1 count noise | difference |",
             "|---|---|---|---|---|---|"]
    off = []
    for c in enc["cells"]:
        k = key(c)
        a, e = ideal.get(k), rate(c["methods"], "best")
        if a is None or e is None:
            continue
        lines.append(f"| {k[0]} | {k[1]} | {k[2]} | {pct(a)} | {pct(e)} | "
                     f"{100.0 * (e - a):+.1f} points |")
        if abs(e - a) > 0.01 + 1e-9:
            off.append(f"{k}: {100.0 * (e - a):+.1f} points")
    return "\n".join(lines), off


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python3 -m marvtools.best_report", description=__doc__)
    ap.add_argument("results", type=Path)
    ap.add_argument("--encoders", type=Path)
    a = ap.parse_args(argv)
    try:
        doc = load(a.results)
        t, fails = table(doc)
        print("## Completed\n\n" + t + "\n")
        print("## Goals\n\n" + goals(doc) + "\n")
        r, worse = rms(a.results, doc)
        print("## RMS cross-track, both complete\n\n" + r + "\n")
        print(f"cells where best's median or mean is worse than paper's: {worse or 'none'}\n")
        if a.encoders:
            e, off = encoders(doc, load(a.encoders))
            print("## Encoders\n\n" + e + "\n")
            print(f"cells more than 1 point apart: {off or 'none'}\n")
        print(f"goals missed: {fails or 'none'}")
    except (OSError, KeyError, ValueError, TypeError) as e:
        print(f"best_report: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
