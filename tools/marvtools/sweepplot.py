"""The figures of a sweep (`tools/marv sweep CASES --json OUT`), for `tools/marv report`.

A sweep file is {"cases": [result, ...], "summary": {method: {...}}} (simrun.sweep_main): one
result per case and method, with index (the case's position in CASES), name, method,
jackknife, final_mode ("fault": stopped by the supervisor), completed and max_abs_gamma_deg.
Three figures, PNG, written as <stem>_<key>.png (stem: the sweep file's):

  outcome_map       the starts on the path, one panel per method: the control point of each
                    case with an arrow along the chain's heading, coloured by its outcome
  completion_bins   completed share per bin of the start's heading relative to reversing along
                    the path and per bin of its distance from the path, per method
  max_gamma         histogram of each run's largest |gamma| per method, the jackknife line

The starts (x, y, heading, path) are not in the results: they come from the cases file,
matched by index and name (`find_cases`). A start's heading deviation and offset are those of
marvtools.cases (simrun.lemniscate_start): the start was drawn as a path point at parameter t,
an offset along the left normal there and a deviation of the heading from the tangent +T (the
reversing direction for the negative speed of the case sets). For a case of `tools/marv cases`
(named <set>_s<seed>_<k>, with its seed) the draw is repeated and checked against the file's
pose, which gives these numbers exactly; for any other case the nearest point of the path stands
in for the drawn one (the path's direction of travel reversed for a negative speed).

The data of each figure comes from a pure function (`outcome_map_data`, `completion_bins_data`,
`max_gamma_data`) that the tests check; the draw_* functions only draw it.
"""
from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

SWEEP_FIGURES = ("outcome_map", "completion_bins", "max_gamma")
OUTCOMES = ("completed", "jackknife", "stopped", "short", "unknown")
OUTCOME_LABELS = {
    "completed": "completed",
    "jackknife": "jackknife",
    "stopped": "stopped by the supervisor",
    "short": "not completed (short progress)",
    "unknown": "no jackknife (completion not recorded)",
}
OUTCOME_COLOURS = {"completed": "#2ca02c", "jackknife": "#d62728", "stopped": "#ff7f0e",
                   "short": "#9467bd", "unknown": "0.5"}
METHOD_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2")
DEFAULT_JACKKNIFE_DEG = 90.0
ARROW_M = 0.3                       # heading arrows of the outcome map, metres
CASE_NAME = re.compile(r"^(?P<set>[a-z]+)_s(?P<seed>\d+)_(?P<k>\d+)$")


class SweepError(ValueError):
    """A sweep file whose content is not a sweep's (says which case and which field)."""


# ---------------------------------------------------------------------------------------------
# Reading and checking
# ---------------------------------------------------------------------------------------------

def is_sweep(obj: Any) -> bool:
    """A sweep output's shape: an object with a "cases" list and a "summary"."""
    return isinstance(obj, dict) and isinstance(obj.get("cases"), list) and "summary" in obj


def looks_like_sweep_text(text: str) -> bool:
    """For a file that does not parse: does it start as a sweep output would (an object of
    "cases" holding results; a sweep cut short lacks its "summary", which comes last)?"""
    head = text.lstrip()[:400]
    return (head.startswith("{") and '"cases"' in head
            and ('"summary"' in text or '"max_abs_gamma_deg"' in text or '"jackknife"' in text))


def _number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def validate_sweep(doc: Any, name: str) -> None:
    """Raises SweepError naming the first thing in `doc` that a sweep output cannot hold."""
    if not is_sweep(doc):
        raise SweepError(f"{name}: not a sweep output (needs \"cases\": [...] and \"summary\")")
    summary = doc["summary"]
    if not isinstance(summary, dict) or not all(isinstance(v, dict) for v in summary.values()):
        raise SweepError(f"{name}: summary: must be an object of one object per method")
    if not doc["cases"]:
        raise SweepError(f"{name}: cases: empty")
    for k, r in enumerate(doc["cases"]):
        where = f"{name}: cases[{k}]"
        if not isinstance(r, dict):
            raise SweepError(f"{where}: must be a result object")
        if not isinstance(r.get("name"), str) or not r["name"]:
            raise SweepError(f"{where}: name: missing or not a string")
        if not isinstance(r.get("method"), str) or not r["method"]:
            raise SweepError(f"{where} ({r['name']}): method: missing or not a string")
        if not isinstance(r.get("jackknife"), bool):
            raise SweepError(f"{where} ({r['name']}): jackknife: missing or not true/false")
        g = r.get("max_abs_gamma_deg")
        if not (isinstance(g, list) and g and all(_number(x) for x in g)):
            raise SweepError(f"{where} ({r['name']}): max_abs_gamma_deg: missing or not a "
                             "non-empty list of numbers")
        if "index" in r and not (isinstance(r["index"], int) and not isinstance(r["index"], bool)
                                 and r["index"] >= 0):
            raise SweepError(f"{where} ({r['name']}): index: not an integer >= 0")
        if r.get("completed") is not None and not isinstance(r["completed"], bool):
            raise SweepError(f"{where} ({r['name']}): completed: not true/false")


def load_sweep(path: Path) -> dict[str, Any]:
    """The parsed, checked sweep file (SweepError when unreadable or malformed)."""
    try:
        doc = json.loads(Path(path).read_text())
    except OSError as exc:
        raise SweepError(f"{path}: cannot read: {exc.strerror}") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise SweepError(f"{Path(path).name}: not valid JSON ({exc})") from None
    validate_sweep(doc, Path(path).name)
    return doc


def outcome(r: dict[str, Any]) -> str:
    """completed / jackknife / stopped (by the supervisor) / short (no jackknife, not stopped,
    too little progress) / unknown (a result without "completed")."""
    if r.get("jackknife"):
        return "jackknife"
    if r.get("final_mode") == "fault":
        return "stopped"
    if r.get("completed") is True:
        return "completed"
    if r.get("completed") is False:
        return "short"
    return "unknown"


def methods_of(results: Sequence[dict[str, Any]]) -> list[str]:
    """The methods in the order of their first appearance."""
    return list(dict.fromkeys(str(r["method"]) for r in results))


# ---------------------------------------------------------------------------------------------
# The starts: from the cases file
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Start:
    x_m: float              # control point
    y_m: float
    heading_deg: float      # the chain's heading (the way the tractor faces)
    offset_m: float | None  # signed, along the left normal of the path point
    dev_deg: float | None   # heading minus the reversing direction, in [-180, 180)
    path: dict[str, Any] | None
    exact: bool             # offset and deviation from the repeated draw of tools/marv cases


def is_case_file(obj: Any) -> bool:
    """A scenario file with cases that have start poses (tools/marv cases writes these)."""
    return (isinstance(obj, dict) and isinstance(obj.get("cases"), list) and bool(obj["cases"])
            and all(isinstance(c, dict) and isinstance(c.get("initial"), dict)
                    for c in obj["cases"]))


def match_cases(results: Sequence[dict[str, Any]], cases: Sequence[dict[str, Any]]
                ) -> dict[int, dict[str, Any]] | None:
    """Result position -> its case, when `cases` is the file the sweep ran (every result's
    index holds a case of its name; results without index are matched by name); else None."""
    by_name: dict[str, dict[str, Any]] = {}
    for c in cases:
        if isinstance(c.get("name"), str):
            by_name.setdefault(c["name"], c)
    out = {}
    for k, r in enumerate(results):
        i = r.get("index")
        if isinstance(i, int) and not isinstance(i, bool):
            if not (0 <= i < len(cases)) or cases[i].get("name") != r["name"]:
                return None
            out[k] = cases[i]
        elif r["name"] in by_name:
            out[k] = by_name[r["name"]]
        else:
            return None
    return out


def find_cases(sweep_file: Path, doc: dict[str, Any], candidates: Sequence[Path]
               ) -> tuple[Path | None, dict[int, dict[str, Any]] | None]:
    """The cases file of a sweep: the file its "cases_file" names (relative to the sweep
    file), else the first of `candidates` (e.g. DIR/*.json) that matches. (None, None) when
    none does."""
    tried: list[Path] = []
    ref = doc.get("cases_file")
    if isinstance(ref, str) and ref:
        p = Path(ref)
        tried.append(p if p.is_absolute() else sweep_file.parent / p)
    tried += [c for c in candidates if c.resolve() != sweep_file.resolve()]
    for f in tried:
        try:
            obj = json.loads(f.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError):
            continue
        if not is_case_file(obj):
            continue
        m = match_cases(doc["cases"], obj["cases"])
        if m is not None:
            return f, m
    return None, None


def _wrap_deg(a: float) -> float:
    return (a + 180.0) % 360.0 - 180.0


def _pose(case: dict[str, Any]) -> tuple[float, float, float] | None:
    ini = case.get("initial") or {}
    try:
        return float(ini["x_m"]), float(ini["y_m"]), float(ini["heading_deg"])
    except (KeyError, TypeError, ValueError):
        return None


class _Draws:
    """The seeded draws of tools/marv cases, repeated once per (set, seed)."""

    def __init__(self) -> None:
        self._cache: dict[tuple[str, int], list[dict[str, float]]] = {}

    def start(self, set_name: str, seed: int, k: int) -> dict[str, float] | None:
        from marvtools import cases

        if set_name not in cases.SETS or k < 1 or k > cases.MAX_N:
            return None
        have = self._cache.get((set_name, seed), [])
        if len(have) < k:
            have = cases.draw_starts(set_name, max(k, 2 * len(have)), seed)
            self._cache[(set_name, seed)] = have
        return have[k - 1]


def _drawn_start(case: dict[str, Any], pose: tuple[float, float, float],
                 draws: _Draws) -> dict[str, float] | None:
    """The draw of tools/marv cases that made this case, if it is one (checked on the pose)."""
    from marvtools import cases

    m = CASE_NAME.match(str(case.get("name", "")))
    path = case.get("path")
    if m is None or not isinstance(path, dict) or path.get("type") != "lemniscate" \
            or path.get("a_m") != cases.LEMNISCATE_A_M:
        return None
    seed, k = int(m["seed"]), int(m["k"])
    if case.get("seed") not in (None, seed * 1_000_000 + k):
        return None
    st = draws.start(m["set"], seed, k)
    if st is None:
        return None
    x, y, h = pose
    if (abs(round(st["x_m"], 6) - x) > 1e-9 or abs(round(st["y_m"], 6) - y) > 1e-9
            or abs(round(st["heading_deg"], 4) - h) > 1e-7):
        return None
    return st


def nearest_on_path(path: dict[str, Any], x: float, y: float, flip: bool = False
                    ) -> tuple[float, float] | None:
    """(signed offset along the left normal, heading of the reversing direction in degrees)
    at the point of the sampled path nearest to (x, y); None without a usable path."""
    from marvtools import geometry

    try:
        px, py = geometry.sample_path(path, n=4001, around=np.array([[x, y]]))
    except geometry.PathSpecError:
        return None
    pts = np.column_stack([px, py])
    seg = np.diff(pts, axis=0)
    keep = np.hypot(seg[:, 0], seg[:, 1]) > 1e-12
    a, seg = pts[:-1][keep], seg[keep]
    if not len(seg):
        return None
    rel = np.array([x, y]) - a
    u = np.clip(np.einsum("ij,ij->i", rel, seg) / np.einsum("ij,ij->i", seg, seg), 0.0, 1.0)
    foot = a + seg * u[:, None]
    d = np.hypot(*(np.array([x, y]) - foot).T)
    k = int(np.argmin(d))
    tx, ty = seg[k] / np.hypot(*seg[k])
    off = float((x - foot[k, 0]) * -ty + (y - foot[k, 1]) * tx)
    # the reference heading is the tangent +T, as for the case sets (simrun.random_cases:
    # with a negative speed the control point moves along -T and the reversing chain faces +T);
    # flip: a case that reverses with a positive speed ("drive": "reverse") faces -T
    ref = math.degrees(math.atan2(ty, tx)) + (180.0 if flip else 0.0)
    return off, ref


def starts_of(results: Sequence[dict[str, Any]], matched: dict[int, dict[str, Any]] | None
              ) -> list[Start | None]:
    """One Start per result (None where its case or pose is unknown)."""
    out: list[Start | None] = []
    draws = _Draws()
    memo: dict[int, Start | None] = {}
    for k, _ in enumerate(results):
        case = matched.get(k) if matched else None
        if case is None:
            out.append(None)
            continue
        if id(case) in memo:            # the same case under another method
            out.append(memo[id(case)])
            continue
        pose = _pose(case)
        st: Start | None = None
        if pose is not None:
            path = case.get("path") if isinstance(case.get("path"), dict) else None
            drawn = _drawn_start(case, pose, draws)
            if drawn is not None:
                st = Start(*pose, offset_m=drawn["offset_m"], dev_deg=_wrap_deg(drawn["dev_deg"]),
                           path=path, exact=True)
            else:
                speed = case.get("speed_mps")
                flip = _number(speed) and speed > 0 and case.get("drive") == "reverse"
                near = nearest_on_path(path, pose[0], pose[1], bool(flip)) if path else None
                st = Start(*pose, offset_m=near[0] if near else None,
                           dev_deg=_wrap_deg(pose[2] - near[1]) if near else None,
                           path=path, exact=False)
        memo[id(case)] = st
        out.append(st)
    return out


# ---------------------------------------------------------------------------------------------
# Data of each figure (pure)
# ---------------------------------------------------------------------------------------------

def outcome_map_data(results: Sequence[dict[str, Any]], starts: Sequence[Start | None]
                     ) -> dict[str, Any] | None:
    """Per method: the start points, headings and outcomes of its runs; the paths to draw.
    None when no start is known."""
    if not any(s is not None for s in starts):
        return None
    panels = {}
    for m in methods_of(results):
        rows = [(r, s) for r, s in zip(results, starts) if r["method"] == m and s is not None]
        panels[m] = {"x": np.array([s.x_m for _, s in rows]),
                     "y": np.array([s.y_m for _, s in rows]),
                     "heading_deg": np.array([s.heading_deg for _, s in rows]),
                     "outcome": [outcome(r) for r, _ in rows],
                     "missing": sum(1 for r, s in zip(results, starts)
                                    if r["method"] == m and s is None)}
    paths = []
    for s in starts:
        if s is not None and s.path is not None and s.path not in paths:
            paths.append(s.path)
    return {"methods": list(panels), "panels": panels, "paths": paths[:4]}


def bin_edges(values: Sequence[float], step: float, least: float) -> np.ndarray:
    """0, step, 2 step, ... up to the largest value (at least `least`), rounded up."""
    top = max([least] + [float(v) for v in values])
    n = max(1, int(math.ceil(top / step - 1e-9)))
    return np.round(np.arange(n + 1) * step, 9)


def _bin_counts(values: Sequence[float], done: Sequence[bool], edges: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """(runs, completed runs) per bin [e_i, e_i+1), the last bin closed."""
    idx = np.clip(np.searchsorted(edges, np.asarray(values, float), side="right") - 1,
                  0, len(edges) - 2)
    total = np.bincount(idx, minlength=len(edges) - 1)
    ok = np.bincount(idx, weights=np.asarray(done, float), minlength=len(edges) - 1)
    return total.astype(int), ok.astype(int)


def completion_bins_data(results: Sequence[dict[str, Any]], starts: Sequence[Start | None],
                         heading_step_deg: float | None = None,
                         offset_step_m: float = 0.2) -> dict[str, Any] | None:
    """Completed share per bin of |heading deviation from reversing| (deg) and of |offset|
    (m, the distance from the path), per method. None when no start has both."""
    keep = [(r, s) for r, s in zip(results, starts)
            if s is not None and s.dev_deg is not None and s.offset_m is not None]
    if not keep:
        return None
    devs = [abs(s.dev_deg) for _, s in keep]
    offs = [abs(s.offset_m) for _, s in keep]
    if heading_step_deg is None:
        heading_step_deg = 15.0 if max(devs) <= 60.0 else 30.0
    h_edges = bin_edges(devs, heading_step_deg, heading_step_deg)
    o_edges = bin_edges(offs, offset_step_m, 1.0)
    out: dict[str, Any] = {"methods": [], "heading_edges_deg": h_edges,
                           "offset_edges_m": o_edges, "heading": {}, "offset": {},
                           "exact": sum(1 for _, s in keep if s.exact),
                           "nearest": sum(1 for _, s in keep if not s.exact)}
    for m in methods_of([r for r, _ in keep]):
        rows = [(r, s) for r, s in keep if r["method"] == m]
        done = [r.get("completed") is True for r, _ in rows]
        for key, vals, edges in (("heading", [abs(s.dev_deg) for _, s in rows], h_edges),
                                 ("offset", [abs(s.offset_m) for _, s in rows], o_edges)):
            total, ok = _bin_counts(vals, done, edges)
            with np.errstate(invalid="ignore", divide="ignore"):
                rate = np.where(total > 0, 100.0 * ok / np.maximum(total, 1), np.nan)
            out[key][m] = {"runs": total, "completed": ok, "rate_pct": rate}
        out["methods"].append(m)
    return out


def max_gamma_data(results: Sequence[dict[str, Any]], cases: dict[int, dict[str, Any]] | None
                   = None, step_deg: float = 5.0) -> dict[str, Any]:
    """Per method: each run's largest |gamma_i| (deg); common bin edges; the jackknife limit
    (the cases' jackknife_deg when they all give the same one, else 90)."""
    worst = {m: np.array([max(r["max_abs_gamma_deg"]) for r in results if r["method"] == m])
             for m in methods_of(results)}
    limits = {float(c["jackknife_deg"]) for c in (cases or {}).values()
              if _number(c.get("jackknife_deg"))}
    limit = limits.pop() if len(limits) == 1 else DEFAULT_JACKKNIFE_DEG
    top = max([limit + step_deg] + [float(v.max()) for v in worst.values() if len(v)])
    least = min([limit] + [float(v.min()) for v in worst.values() if len(v)])
    start = max(0.0, math.floor(least / 10.0) * 10.0 - 10.0)
    edges = np.arange(start, top + step_deg, step_deg)
    return {"methods": list(worst), "worst_deg": worst, "edges_deg": edges, "limit_deg": limit}


# ---------------------------------------------------------------------------------------------
# Drawing
# ---------------------------------------------------------------------------------------------

def _grid(n: int) -> tuple[int, int]:
    cols = min(n, 3)
    return int(math.ceil(n / cols)), cols


def draw_outcome_map(d: dict[str, Any], title: str) -> Any:
    from matplotlib.lines import Line2D

    from marvtools import geometry
    from marvtools.plot import new_figure

    n = len(d["methods"])
    rows, cols = _grid(n)
    # the same limits in every panel: the starts, their arrows and the paths
    every = np.vstack([np.column_stack([p["x"], p["y"]]) for p in d["panels"].values()]
                      + [np.zeros((0, 2))])
    paths = []
    for spec in d["paths"]:
        try:
            paths.append(np.column_stack(geometry.sample_path(spec, around=every)))
        except geometry.PathSpecError:
            continue
    pts = np.vstack([every] + paths)
    lo, hi = pts.min(axis=0) - ARROW_M * 1.2, pts.max(axis=0) + ARROW_M * 1.2
    aspect = float(np.clip((hi[1] - lo[1]) / max(hi[0] - lo[0], 1e-9), 0.3, 2.0))
    panel_w = 5.0 if cols > 1 else 7.0
    fig = new_figure(panel_w * cols, (0.8 * panel_w * aspect + 0.7) * rows + 1.0)
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False)).ravel()
    for ax in axes[n:]:
        ax.set_visible(False)
    for ax, m in zip(axes, d["methods"]):
        p = d["panels"][m]
        for path in paths:
            ax.plot(path[:, 0], path[:, 1], "--", color="0.45", lw=1.0, zorder=1)
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        counts = {}
        for o in OUTCOMES:
            sel = np.array([x == o for x in p["outcome"]], bool)
            counts[o] = int(sel.sum())
            if not sel.any():
                continue
            h = np.radians(p["heading_deg"][sel])
            ax.scatter(p["x"][sel], p["y"][sel], s=7, color=OUTCOME_COLOURS[o], zorder=3)
            ax.quiver(p["x"][sel], p["y"][sel], ARROW_M * np.cos(h), ARROW_M * np.sin(h),
                      color=OUTCOME_COLOURS[o], angles="xy", scale_units="xy", scale=1.0,
                      width=0.004, headwidth=4, headlength=4.5, zorder=4, gid=f"outcome:{o}",
                      label=OUTCOME_LABELS[o])
        ax.set_aspect("equal", adjustable="box")
        ax.grid(True, alpha=0.3)
        done = counts["completed"]
        total = len(p["outcome"])
        ax.set_title(f"{m}: {done} of {total} completed", fontsize=10)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
    present = [o for o in OUTCOMES
               if any(o in d["panels"][m]["outcome"] for m in d["methods"])]
    handles = [Line2D([], [], color=OUTCOME_COLOURS[o], marker=r"$\rightarrow$", ms=12, lw=0)
               for o in present]
    fig.legend(handles, [OUTCOME_LABELS[o] for o in present], loc="outside lower center",
               ncols=min(len(present), 4), fontsize=8)
    fig.suptitle(f"{title}\nstarts (control point) with the chain's heading, by outcome; "
                 "dashed: the path", fontsize=10)
    return fig


def _bin_labels(edges: np.ndarray, unit: str, digits: int) -> list[str]:
    return [f"{a:.{digits}f}\u2013{b:.{digits}f}{unit}" for a, b in zip(edges[:-1], edges[1:])]


def draw_completion_bins(d: dict[str, Any], title: str) -> Any:
    from marvtools.plot import new_figure

    fig = new_figure(12, 4.8)
    axes = fig.subplots(1, 2, sharey=True)
    methods = d["methods"]
    width = 0.8 / max(len(methods), 1)
    for ax, key, edges, what, unit, digits in (
            (axes[0], "heading", d["heading_edges_deg"],
             "|heading \u2212 reversing direction| (deg)", "\u00b0", 0),
            (axes[1], "offset", d["offset_edges_m"], "distance from the path |offset| (m)", "",
             1)):
        x = np.arange(len(edges) - 1)
        for j, m in enumerate(methods):
            cell = d[key][m]
            bars = ax.bar(x - 0.4 + width * (j + 0.5), cell["rate_pct"], width,
                          color=METHOD_COLOURS[j % len(METHOD_COLOURS)], label=m,
                          gid=f"{key}:{m}")
            for b, k, n in zip(bars, cell["completed"], cell["runs"]):
                if n:
                    ax.annotate(f"{k}/{n}", (b.get_x() + b.get_width() / 2, b.get_height()),
                                xytext=(0, 2), textcoords="offset points", ha="center",
                                va="bottom", fontsize=6, rotation=90, color="0.25")
        ax.set_xticks(x, _bin_labels(edges, unit, digits), fontsize=8)
        ax.set_xlabel(what)
        ax.set_ylim(0, 118)
        ax.set_yticks(range(0, 101, 20))
        ax.grid(True, axis="y", alpha=0.3)
    axes[0].set_ylabel("completed (% of the runs in the bin)")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside right upper", fontsize=8, title="method",
               title_fontsize=8)
    how = (f"heading deviation and offset as drawn by tools/marv cases ({d['exact']} runs)"
           if not d["nearest"] else
           f"heading deviation and offset: {d['exact']} runs as drawn by tools/marv cases, "
           f"{d['nearest']} from the nearest point of the path")
    fig.suptitle(f"{title}: completed share per bin of the start (labels: completed/runs)\n{how}",
                 fontsize=10)
    return fig


def draw_max_gamma(d: dict[str, Any], title: str) -> Any:
    from marvtools.plot import new_figure

    n = len(d["methods"])
    fig = new_figure(8, 1.9 * n + 1.2)
    axes = np.atleast_1d(fig.subplots(n, 1, sharex=True, squeeze=False)).ravel()
    for j, (ax, m) in enumerate(zip(axes, d["methods"])):
        v = d["worst_deg"][m]
        ax.hist(v, bins=d["edges_deg"], color=METHOD_COLOURS[j % len(METHOD_COLOURS)],
                edgecolor="white", lw=0.5, gid=f"hist:{m}")
        ax.axvline(d["limit_deg"], color="red", ls="--", lw=1.2, gid="jackknife_line",
                   label=f"jackknife {d['limit_deg']:g} deg")
        over = int(np.sum(v >= d["limit_deg"]))
        ax.set_title(f"{m}: {len(v)} runs, {over} reached {d['limit_deg']:g} deg", fontsize=9,
                     loc="left")
        ax.set_ylabel("runs")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper left", fontsize=8)
    axes[-1].set_xlabel("largest |\u03b3\u1d62| of the run (deg)")
    fig.suptitle(f"{title}: max |\u03b3| per run", fontsize=10)
    return fig


# ---------------------------------------------------------------------------------------------
# Files
# ---------------------------------------------------------------------------------------------

@dataclass
class SweepFigures:
    files: list[Path]
    cases_file: Path | None
    notes: list[str]
    starts: list[Start | None]


def plot_sweep(sweep_file: Path, out_dir: Path, candidates: Sequence[Path] = (),
               doc: dict[str, Any] | None = None, dpi: int = 110) -> SweepFigures:
    """Write the sweep's figures (PNG) to out_dir as <stem>_<key>.png."""
    sweep_file = Path(sweep_file)
    if doc is None:
        doc = load_sweep(sweep_file)
    results = doc["cases"]
    cases_file, matched = find_cases(sweep_file, doc, candidates)
    starts = starts_of(results, matched)
    notes = []
    if cases_file is None:
        notes.append(f"{sweep_file.name}: no cases file with its start poses found (put the "
                     "CASES.json the sweep ran into this folder): no outcome map, no completion "
                     "by start bin")
    out_dir.mkdir(parents=True, exist_ok=True)
    title = f"sweep {sweep_file.name}"
    figs = []
    om = outcome_map_data(results, starts)
    if om is not None:
        figs.append(("outcome_map", draw_outcome_map(om, title)))
    cb = completion_bins_data(results, starts)
    if cb is not None:
        figs.append(("completion_bins", draw_completion_bins(cb, title)))
        if cb["nearest"]:
            notes.append(f"{sweep_file.name}: {cb['nearest']} runs' heading and offset from "
                         "the nearest point of the path (their cases are not from "
                         "tools/marv cases)")
    figs.append(("max_gamma", draw_max_gamma(max_gamma_data(results, matched), title)))
    files = []
    for key, fig in figs:
        f = out_dir / f"{sweep_file.stem}_{key}.png"
        fig.savefig(f, format="png", dpi=dpi)
        files.append(f)
    return SweepFigures(files, cases_file, notes, starts)


def summary_rows(summary: dict[str, dict[str, Any]]) -> list[list[str]]:
    """The sweep's own summary as table cells, one row per method (see SUMMARY_HEADERS)."""

    def count(s: dict[str, Any], key: str, rate: str | None = None) -> str:
        n, cases = s.get(key), s.get("cases")
        if not _number(n):
            return "\u2013"
        r = s.get(rate) if rate else None
        if not _number(r) and _number(cases) and cases:
            r = n / cases
        return f"{n:.0f} ({100 * r:.0f} %)" if _number(r) else f"{n:.0f}"

    def num(s: dict[str, Any], key: str, digits: int) -> str:
        v = s.get(key)
        return f"{v:.{digits}f}" if _number(v) else "\u2013"

    rows = []
    for m, s in summary.items():
        short = None
        if all(_number(s.get(k)) for k in ("cases", "completed", "jackknife", "stopped")):
            short = s["cases"] - s["completed"] - s["jackknife"] - s["stopped"]
        rows.append([str(m), num(s, "cases", 0), count(s, "completed", "completed_rate"),
                     count(s, "jackknife"), count(s, "stopped"),
                     count({**s, "short": short}, "short"),
                     num(s, "max_abs_gamma_deg_median", 1), num(s, "max_abs_gamma_deg_p95", 1),
                     num(s, "rms_cross_track_m_median_completed", 4)])
    return rows


SUMMARY_HEADERS = ["method", "cases", "completed", "jackknife", "stopped by the supervisor",
                   "not completed (short progress)", "median max |\u03b3| (deg)",
                   "p95 max |\u03b3| (deg)", "median RMS cross-track, completed (m)"]
