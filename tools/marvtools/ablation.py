"""`tools/marv ablation`: which part of the method `best` buys what (issue 12).

The parts are the rows `best_no_<part>` of the method table (`marv_sim methods`: the C
method table is the one place they are defined; each switches one MARV_BEST_OFF_* part off).
For every cell (set, speed, trailers) of --cells it generates the cases as `tools/marv cases`
(the same --seed in every cell), runs them under `best` and every `best_no_<part>` (as
`tools/marv results`) and writes:

- DIR/cases/<cell>.json, DIR/runs/<cell>.json: as `tools/marv results`;
- DIR/ablation.json: {"config", "command", "parts": [{"method", "part", "description"}],
  "cells": [{"set", "speed_mps", "trailers", "methods": {M: {...results' keys...,
  "delta_completed_points"}}}]}, the delta in percentage points against `best`;
- DIR/ablation.md: the completed rate of best per cell, then per part the change in points
  (and the median rms cross-track against best's);
- DIR/ablation_completed.png and DIR/ablation_rms.png: the same as bar charts, a group of
  bars per part, a bar per cell.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Sequence

from marvtools import ROOT, cases, results, simrun

DEFAULT_N = 500
DEFAULT_SEED = 1
# the cells where the parts differ: reversing from any heading at the paper's speed and the
# top speed, three trailers, and the near set at the top speed
DEFAULT_CELLS = (("any", 0.35, 2), ("any", 0.75, 2), ("any", 0.35, 3), ("near", 0.75, 2))
PREFIX = "best_no_"


def cell_type(text: str) -> tuple[str, float, int]:
    parts = text.split(":")
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(
            f"cells: '{text}' is not SET:SPEED:TRAILERS (e.g. any:0.35:2)")
    return (cases.set_type(parts[0]), cases.speed_type(parts[1]), cases.trailers_type(parts[2]))


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--n", type=cases.n_type, default=DEFAULT_N, metavar="N",
                   help=f"cases per cell (default {DEFAULT_N})")
    p.add_argument("--seed", type=cases.seed_type, default=DEFAULT_SEED, metavar="S",
                   help=f"seed of the case sets (default {DEFAULT_SEED})")
    p.add_argument("--cells", type=cases.list_type(cell_type, "cells"),
                   default=list(DEFAULT_CELLS), metavar="SET:V:N,...",
                   help="cells as set:speed:trailers (default: "
                   + ",".join(f"{s}:{v:g}:{t}" for s, v, t in DEFAULT_CELLS) + ")")
    p.add_argument("--parts", type=cases.list_type(results.method_type, "parts"), default=None,
                   metavar="P1,P2", help="only these parts (default: every best_no_<part> of "
                   "the method table)")
    p.add_argument("--duration", type=cases.duration_type, default=cases.DEFAULT_DURATION,
                   metavar="S", help=f"duration of every case (default {cases.DEFAULT_DURATION:g} s)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="parallel processes (default: all cores)")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="output folder (default: out/ablation)")


def method_table(exe: Path | None = None) -> list[tuple[str, str]]:
    """(name, description) of every method, from `marv_sim methods`."""
    exe = exe or simrun.sim_binary()
    r = subprocess.run([str(exe), "methods"], capture_output=True, text=True, timeout=30)
    if r.returncode != 0:
        raise simrun.SimError(f"marv_sim methods failed: {r.stderr.strip()}", 1)
    rows = []
    for line in r.stdout.splitlines():
        name, _, desc = line.partition("\t")
        if name:
            rows.append((name, desc))
    return rows


def ablation_parts(selected: Sequence[str] | None = None) -> list[dict[str, str]]:
    rows = [(n, d) for n, d in method_table() if n.startswith(PREFIX)]
    known = {n[len(PREFIX):] for n, _ in rows}
    if selected is not None:
        unknown = [p for p in selected if p not in known]
        if unknown:
            raise simrun.SimError(f"--parts: unknown part(s) {', '.join(unknown)} (one of: "
                                  f"{', '.join(sorted(known))})", 2)
        rows = [(n, d) for n, d in rows if n[len(PREFIX):] in selected]
    return [{"method": n, "part": n[len(PREFIX):],
             "description": d.replace("ablation of best: ", "")} for n, d in rows]


def command_line(cfg: dict[str, Any]) -> str:
    return (f"tools/marv ablation --n {cfg['n']} --seed {cfg['seed']} --cells "
            + ",".join(f"{c['set']}:{c['speed_mps']:g}:{c['trailers']}" for c in cfg["cells"])
            + (f" --parts {','.join(cfg['parts'])}" if cfg.get("parts") else "")
            + f" --duration {cfg['duration_s']:g}")


def cell_label(c: dict[str, Any]) -> str:
    return f"{c['set']} {c['speed_mps']:g} m/s, {c['trailers']} tr."


def run_ablation(out: Path, *, n: int, seed: int, cells: Sequence[tuple[str, float, int]],
                 parts: Sequence[str] | None = None, duration: float = 60.0,
                 workers: int | None = None, progress: bool = True,
                 log: Any = None, figures: bool = True) -> dict[str, Any]:
    info = ablation_parts(parts)
    methods = ["best"] + [p["method"] for p in info]
    cfg = {"n": n, "seed": seed, "duration_s": duration,
           "cells": [{"set": s, "speed_mps": v, "trailers": t} for s, v, t in cells],
           "parts": None if parts is None else list(parts)}
    done = []
    for s, v, t in cells:
        cell = results.run_cell(out, s, v, t, n=n, seed=seed, methods=methods,
                                duration=duration, workers=workers, progress=progress,
                                log=log, label="ablation")
        base = cell["methods"]["best"]["completed_rate"]
        for m in methods:
            r = cell["methods"][m]["completed_rate"]
            cell["methods"][m]["delta_completed_points"] = (
                None if r is None or base is None else round(100.0 * (r - base), 2))
        done.append(cell)
    doc = {"config": cfg, "completed": results.COMPLETED_TEXT, "command": command_line(cfg),
           "parts": info, "cells": done}
    (out / "ablation.json").write_text(json.dumps(doc, indent=1) + "\n")
    (out / "ablation.md").write_text(markdown(doc))
    if figures:
        plot_completed(doc, out / "ablation_completed.png")
        plot_rms(doc, out / "ablation_rms.png")
    return doc


def _pts(x: float | None) -> str:
    return "n/a" if x is None else f"{x:+.1f}"


def _rms(x: float | None) -> str:
    return "n/a" if x is None else f"{1000 * x:.2f}"


def markdown(doc: dict[str, Any]) -> str:
    cfg, cells = doc["config"], doc["cells"]
    head = "| part switched off | " + " | ".join(cell_label(c) for c in cells) + " |"
    rule = "|---|" + "---|" * len(cells)
    lines = [
        "# Ablation of `best`",
        "",
        f"{cfg['n']} cases per cell (seed {cfg['seed']}), {cfg['duration_s']:g} s each, ideal "
        "sensors, default drive limits; every run once with `best` and once per part with "
        "that part switched off (`best_no_<part>`, the method table). "
        f"*completed*: {doc['completed']}.",
        "",
        f"Made with `{doc['command']}`.",
        "",
        "Completed with `best`, and the change in percentage points without each part "
        "(negative: the part buys that many points):",
        "",
        head, rule,
        "| **best** | " + " | ".join(
            results._pct(c["methods"]["best"]["completed_rate"]) for c in cells) + " |",
    ]
    for p in doc["parts"]:
        lines.append(f"| {p['part']}: {p['description']} | " + " | ".join(
            _pts(c["methods"][p["method"]]["delta_completed_points"]) for c in cells) + " |")
    lines += ["", "Jackknifes (of the cases per cell):", "", head, rule,
              "| **best** | " + " | ".join(str(c["methods"]["best"]["jackknife"])
                                          for c in cells) + " |"]
    for p in doc["parts"]:
        lines.append(f"| {p['part']} | " + " | ".join(
            str(c["methods"][p["method"]]["jackknife"]) for c in cells) + " |")
    lines += ["", "Median rms cross-track of the completed runs, mm:", "", head, rule,
              "| **best** | " + " | ".join(
                  _rms(c["methods"]["best"]["rms_cross_track_m_median_completed"])
                  for c in cells) + " |"]
    for p in doc["parts"]:
        lines.append(f"| {p['part']} | " + " | ".join(
            _rms(c["methods"][p["method"]]["rms_cross_track_m_median_completed"])
            for c in cells) + " |")
    return "\n".join(lines) + "\n"


def _bars(doc: dict[str, Any], path: Path, value: Any, ylabel: str, title: str,
          zero_line: bool) -> None:
    from marvtools import plot

    parts, cells = doc["parts"], doc["cells"]
    fig = plot.new_figure(11.0, 5.0)
    ax = fig.add_subplot(1, 1, 1)
    width = 0.8 / max(1, len(cells))
    colours = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b")
    for j, c in enumerate(cells):
        xs = [i + (j - (len(cells) - 1) / 2) * width for i in range(len(parts))]
        ys = [value(c, p) for p in parts]
        ax.bar(xs, [0.0 if y is None else y for y in ys], width=width * 0.95,
               color=colours[j % len(colours)], label=cell_label(c))
    ax.set_xticks(range(len(parts)))
    ax.set_xticklabels([p["part"] for p in parts], rotation=30, ha="right")
    if zero_line:
        ax.axhline(0.0, color="black", lw=0.8)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize="small")
    fig.savefig(path, dpi=100)


def plot_completed(doc: dict[str, Any], path: Path) -> None:
    _bars(doc, path,
          lambda c, p: c["methods"][p["method"]]["delta_completed_points"],
          "completed without the part - with it (points)",
          f"Ablation of best: what each part buys ({doc['config']['n']} cases per cell)", True)


def plot_rms(doc: dict[str, Any], path: Path) -> None:
    def ratio(c: dict[str, Any], p: dict[str, str]) -> float | None:
        a = c["methods"][p["method"]]["rms_cross_track_m_median_completed"]
        b = c["methods"]["best"]["rms_cross_track_m_median_completed"]
        return None if a is None or not b else a / b

    _bars(doc, path, ratio, "median rms cross-track without the part / with it",
          "Ablation of best: tracking (1 = no change)", False)


def main(args: argparse.Namespace) -> int:
    if args.workers is not None and args.workers < 1:
        print("tools/marv ablation: --workers must be >= 1", file=sys.stderr)
        return 2
    out = Path(args.out) if args.out else ROOT / "out" / "ablation"
    t0 = time.monotonic()
    try:
        run_ablation(out, n=args.n, seed=args.seed, cells=args.cells, parts=args.parts,
                     duration=args.duration, workers=args.workers, log=sys.stdout)
    except simrun.SimError as e:
        print(f"tools/marv ablation: {e}", file=sys.stderr)
        return e.code
    print(f"[ablation] {time.monotonic() - t0:.1f} s; wrote {out / 'ablation.json'}, "
          f"{out / 'ablation.md'}, {out / 'ablation_completed.png'} and "
          f"{out / 'ablation_rms.png'}")
    return 0
