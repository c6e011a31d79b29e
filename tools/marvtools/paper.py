"""`tools/marv paper`: the paper's three initial configurations (Fig. 3 a, b, c) in two
readings, each with gain adjustment ("paper"), without it ("fixed") and with our method
("best", docs/best.md), in batch mode.

Writes DIR/paper.json (the result contract per run), DIR/paper.md (a table), one LCM log per
run (DIR/logs/), and figures (path and trajectories, hitch angles with the +-90 deg jackknife
bounds, gains) through the plotting tools; ends with the HTML/Markdown report of DIR.
The scenario files are scenarios/paper_{a,b,c}.json; docs/reproduction.md explains every number.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any, Sequence

from marvtools import OUT, ROOT
from marvtools.simrun import SimError, run_case, sim_binary, summary_line

# Two readings of the paper's Fig. 3 (docs/reproduction.md): the literal one (the chain aligned
# and facing the direction its rear point must travel, psi_2 = -90 deg at (2, 0): it must turn
# round) and the one that reproduces the paper's claims (the chain perpendicular to the path,
# psi_2 = 180 deg).
SETS = {
    "literal": ("paper_a", "paper_b", "paper_c"),
    "perpendicular": ("paper_a_perp", "paper_b_perp", "paper_c_perp"),
}
SCENARIOS = SETS["literal"] + SETS["perpendicular"]
METHODS = ("paper", "fixed", "best")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", metavar="DIR", default=None, help="output folder (default: out/paper)")
    p.add_argument("--methods", default=",".join(METHODS), metavar="M1,M2",
                   help="methods to run (default: paper,fixed,best)")
    p.add_argument("--no-figures", action="store_true", help="skip the figures and the report")


def outcome(r: dict[str, Any]) -> str:
    if r["jackknife"]:
        return f"jackknife at {r['jackknife_time_s']:.1f} s"
    if r.get("final_mode") == "fault":
        return f"stopped by the supervisor at {r['fault_time_s']:.1f} s"
    return "completed"


def markdown_table(results: Sequence[dict[str, Any]]) -> str:
    rows = ["| scenario | method | outcome | max abs gamma (deg) | rms cross-track (m) "
            "| final cross-track (m) | progress (m) | sim time (s) |",
            "|---|---|---|---|---|---|---|---|"]
    for r in results:
        g = " / ".join(f"{x:.1f}" for x in r["max_abs_gamma_deg"])
        rows.append(f"| {r['name']} | {r['method']} | {outcome(r)} "
                    f"| {g} | {r['rms_cross_track_m']:.3f} | {r['final_cross_track_m']:.3f} "
                    f"| {r['progress_m']:.2f} | {r['sim_time_s']:.1f} |")
    return "\n".join(rows) + "\n"


def run_paper(out: Path, methods: Sequence[str], figures: bool = True) -> list[dict[str, Any]]:
    exe = str(sim_binary())
    logs = out / "logs"
    logs.mkdir(parents=True, exist_ok=True)
    results = []
    for name in SCENARIOS:
        scen = ROOT / "scenarios" / f"{name}.json"
        for m in methods:
            log = logs / f"{name}_{m}.lcmlog"
            r = run_case(str(scen), 0, m, exe=exe, log=str(log))
            r["log"] = str(log.relative_to(out))
            results.append(r)
            print(summary_line(r))
    (out / "paper.json").write_text(json.dumps({"cases": results}, indent=1) + "\n")
    md = ["# The paper's three initial configurations, batch mode", "",
          "a: control point on the path (2, 0); b: inside (1.5, 0); c: outside (2.5, 0); the "
          "chain aligned. Each with gain adjustment (`paper`), without it (`fixed`) and with our "
          "method (`best`, docs/best.md). See docs/reproduction.md for the setup and the "
          "analysis.", ""]
    for set_name, names in SETS.items():
        rows = [r for r in results if r["name"] in names]
        if rows:
            what = ("psi_2 = -90 deg: facing the direction the rear point must travel"
                    if set_name == "literal" else "psi_2 = 180 deg: perpendicular to the path")
            md += [f"## {set_name} ({what})", "", markdown_table(rows)]
    (out / "paper.md").write_text("\n".join(md))
    if figures:
        try:
            from marvtools import plot  # the plotting tools (issue 6)
        except ImportError:
            plot = None  # type: ignore[assignment]
        if plot is not None and hasattr(plot, "plot_log"):
            for r in results:
                plot.plot_log(out / r["log"], out / "figures" / f"{r['name']}_{r['method']}")
    return results


def main(args: argparse.Namespace) -> int:
    out = Path(args.out) if args.out else OUT / "paper"
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    try:
        run_paper(out, methods, figures=not args.no_figures)
    except SimError as e:
        print(f"tools/marv paper: {e}", file=sys.stderr)
        return e.code
    print(f"[paper] wrote {out / 'paper.json'} and {out / 'paper.md'}")
    if not args.no_figures:
        try:
            from marvtools import report
        except ImportError:
            report = None  # type: ignore[assignment]
        if report is not None and hasattr(report, "write_report"):
            print(f"[paper] report: {report.write_report(out)}")
    return 0
