"""`tools/marv report DIR`: one HTML page (DIR/report.html) and its Markdown twin (DIR/report.md)
with the summary table and the figures of a set of runs.

Inputs, all in DIR itself:
  *.json     run results (issue 4's contract): one result object, or {"cases": [...]} (a sweep
             file may add "summary"); per case name, method, jackknife, jackknife_time_s,
             max_abs_gamma_deg (list, one per hitch), rms_cross_track_m, final_cross_track_m,
             progress_m, sim_time_s. JSON files that hold no results (scenario files) are
             skipped.
  *.lcmlog   run logs: their figures (tools/marv plot) are made when DIR has none of them yet.
  *.png, *.svg, *.gif   figures, in DIR or any folder below it (the tools write them to
             DIR/figures/<run>/), grouped by run (the file name up to the last "_<figure>");
             a run's figures are shown under its row of the table, the others after it.

A sweep output (`tools/marv sweep CASES --json DIR/X.json`: {"cases": [...], "summary": {...}})
gets a section of its own: its summary table and its figures (marvtools.sweepplot: outcome map
of the starts, completed share per start bin, max|gamma| histograms), drawn into
DIR/figures/sweep/X_<figure>.png. The starts come from the cases file the sweep ran, found
among DIR/*.json (matched by index and name). A sweep output that does not parse or whose
results lack what the figures need is an error (ReportError: exit 2), not a skipped file.

    from marvtools.report import write_report
    page = write_report(Path("out/paper"))       # -> out/paper/report.html
"""
from __future__ import annotations

import argparse
import datetime as _dt
import html
import json
import math
import os
import statistics
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

from marvtools import sweepplot
from marvtools.plot import FIGURES

REPORT_HTML = "report.html"
REPORT_MD = "report.md"
COLUMNS = ("name", "method", "jackknife", "jackknife_time_s", "max_abs_gamma_deg",
           "rms_cross_track_m", "final_cross_track_m", "progress_m", "sim_time_s")
HEADERS = {"name": "case", "method": "method", "jackknife": "jackknife",
           "jackknife_time_s": "jackknife at (s)", "max_abs_gamma_deg": "max |\u03b3| (deg)",
           "rms_cross_track_m": "RMS cross-track (m)", "final_cross_track_m": "final cross-track (m)",
           "progress_m": "progress (m)", "sim_time_s": "sim time (s)"}
RESULT_MARKERS = ("rms_cross_track_m", "max_abs_gamma_deg", "jackknife", "final_cross_track_m")
FIGURE_EXTS = (".png", ".svg", ".gif")
FIGURE_ORDER = {key: i for i, key in enumerate(FIGURES)}
SWEEP_FIGURE_DIR = Path("figures") / "sweep"
LONG_TABLE = 60            # a results table longer than this is folded (<details>)


class ReportError(Exception):
    """DIR cannot be reported on (missing, not a folder, a malformed sweep output)."""


@dataclass
class SweepSection:
    file: Path                                     # DIR/X.json
    doc: dict[str, Any]                            # its content (checked)
    figures: list[Path] = field(default_factory=list)
    cases_file: Path | None = None                 # where its starts came from
    notes: list[str] = field(default_factory=list)


@dataclass
class ReportInputs:
    rows: list[dict[str, Any]] = field(default_factory=list)      # (source file, result)
    summaries: list[tuple[str, dict[str, Any]]] = field(default_factory=list)
    figures: dict[str, list[Path]] = field(default_factory=dict)  # run -> files
    notes: list[str] = field(default_factory=list)                # skipped inputs and why
    sweeps: list[SweepSection] = field(default_factory=list)
    skipped: dict[str, str] = field(default_factory=dict)         # file name -> note


def is_result(obj: Any) -> bool:
    return isinstance(obj, dict) and "name" in obj and any(k in obj for k in RESULT_MARKERS)


def results_of(obj: Any) -> tuple[list[dict[str, Any]], dict[str, Any] | None]:
    """The result objects of a parsed JSON file, and its sweep summary if any."""
    if is_result(obj):
        return [obj], None
    if isinstance(obj, dict) and isinstance(obj.get("cases"), list):
        rows = [c for c in obj["cases"] if is_result(c)]
        summary = obj.get("summary") if isinstance(obj.get("summary"), dict) else None
        return rows, summary
    if isinstance(obj, list):
        return [c for c in obj if is_result(c)], None
    return [], None


def load_results(folder: Path, inputs: ReportInputs) -> None:
    for f in sorted(folder.glob("*.json")):
        try:
            text = f.read_text()
            obj = json.loads(text)
        except (OSError, UnicodeDecodeError) as exc:
            inputs.notes.append(f"{f.name}: skipped, not readable JSON ({exc})")
            continue
        except json.JSONDecodeError as exc:
            if sweepplot.looks_like_sweep_text(text):
                raise ReportError(f"{f.name}: a sweep output that is not valid JSON "
                                  f"(line {exc.lineno}, column {exc.colno}: {exc.msg})") from None
            inputs.notes.append(f"{f.name}: skipped, not readable JSON ({exc})")
            continue
        if sweepplot.is_sweep(obj):
            try:
                sweepplot.validate_sweep(obj, f.name)
            except sweepplot.SweepError as exc:
                raise ReportError(f"malformed sweep output: {exc}") from None
            inputs.sweeps.append(SweepSection(file=f, doc=obj))
        rows, summary = results_of(obj)
        if not rows:
            inputs.skipped[f.name] = f"{f.name}: skipped, no run results in it"
            continue
        for r in rows:
            inputs.rows.append({"_file": f.name, **r})
        if summary:
            inputs.summaries.append((f.name, summary))


def figure_group(path: Path) -> tuple[str, int]:
    """('paper_a_fixed', 1) for paper_a_fixed_hitch_angles.png; unknown suffix: (stem, 99)."""
    stem = path.stem
    for key in FIGURES:
        if stem.endswith("_" + key):
            return stem[: -len(key) - 1], FIGURE_ORDER[key]
    return stem, 99


#: Screenshots of a page (tools/marv browse, the demo) end so: never a figure of a run.
SCREENSHOT_SUFFIX = ".screenshot.png"


def find_figures(folder: Path, exclude: frozenset[Path] = frozenset()) -> dict[str, list[Path]]:
    """The figures in `folder` and below it, per run (hidden folders and `exclude`, the
    sweeps' figures, are skipped)."""
    groups: dict[str, list[tuple[int, Path]]] = {}
    for f in sorted(folder.rglob("*")):
        rel = f.relative_to(folder).parts
        if any(part.startswith(".") for part in rel) or f in exclude or \
                f.name.endswith(SCREENSHOT_SUFFIX):
            continue
        if f.suffix.lower() in FIGURE_EXTS and f.is_file():
            run, order = figure_group(f)
            groups.setdefault(run, []).append((order, f))
    return {run: [f for _, f in sorted(items, key=lambda x: (x[0], x[1].name))]
            for run, items in sorted(groups.items())}


def make_missing_figures(folder: Path, inputs: ReportInputs) -> None:
    """Plot every DIR/*.lcmlog that has no figure in DIR yet (PNG)."""
    from marvtools.lcmtypes import TypesNotBuilt
    from marvtools.logread import LogReadError
    from marvtools.plot import plot_log

    for log in sorted(folder.glob("*.lcmlog")):
        names = {f"{log.stem}_{key}{ext}" for key in FIGURES for ext in FIGURE_EXTS + (".pdf",)}
        # its figures may sit in DIR or in a sub-folder (DIR/figures/<run>/, as the demo
        # writes them): drawn once, wherever they are
        if any(f.name in names for fs in find_figures(folder).values() for f in fs) or \
                any((folder / n).exists() for n in names):
            continue
        try:
            plot_log(log, folder, "png", notes=inputs.notes)
        except (LogReadError, TypesNotBuilt) as exc:
            inputs.notes.append(f"{log.name}: no figures ({exc})")


def sweep_figure_files(folder: Path, sw: SweepSection) -> list[Path]:
    """Where the figures of a sweep go (whether they exist or not)."""
    return [folder / SWEEP_FIGURE_DIR / f"{sw.file.stem}_{key}.png"
            for key in sweepplot.SWEEP_FIGURES]


def sweep_figures(folder: Path, inputs: ReportInputs, generate: bool) -> None:
    """Each sweep's figures (drawn anew when `generate`, else those already there) and the
    cases file its starts came from."""
    candidates = sorted(folder.glob("*.json"))
    out = folder / SWEEP_FIGURE_DIR
    for sw in inputs.sweeps:
        if generate:
            try:
                made = sweepplot.plot_sweep(sw.file, out, candidates, doc=sw.doc)
            except sweepplot.SweepError as exc:
                raise ReportError(f"malformed sweep output: {exc}") from None
            sw.figures, sw.cases_file, sw.notes = made.files, made.cases_file, made.notes
            for stale in sweep_figure_files(folder, sw):
                if stale not in sw.figures:    # e.g. an outcome map from before the cases
                    stale.unlink(missing_ok=True)  # file went away
        else:
            sw.cases_file, _ = sweepplot.find_cases(sw.file, sw.doc, candidates)
            sw.figures = [f for f in sweep_figure_files(folder, sw) if f.is_file()]
        if sw.cases_file is not None and sw.cases_file.parent == folder:
            inputs.skipped[sw.cases_file.name] = (f"{sw.cases_file.name}: no run results; the "
                                                  f"start poses of {sw.file.name}'s cases")


def collect(folder: Path, generate: bool = True) -> ReportInputs:
    inputs = ReportInputs()
    load_results(folder, inputs)
    sweep_figures(folder, inputs, generate)
    inputs.notes += list(inputs.skipped.values())
    for sw in inputs.sweeps:
        inputs.notes += sw.notes
    if generate:
        make_missing_figures(folder, inputs)
    inputs.figures = find_figures(folder, frozenset(f for sw in inputs.sweeps
                                                    for f in sweep_figure_files(folder, sw)))
    return inputs


# ---------------------------------------------------------------------------------------------
# Formatting
# ---------------------------------------------------------------------------------------------

def fmt_cell(key: str, value: Any) -> str:
    """Text of one table cell ('-' for missing or null)."""
    if value is None:
        return "\u2013"
    if key == "jackknife":
        return "yes" if value else "no"
    if key == "max_abs_gamma_deg":
        vals = value if isinstance(value, list) else [value]
        return ", ".join(fmt_number(v, 1) for v in vals)
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, (int, float)):
        digits = 1 if key in ("jackknife_time_s", "sim_time_s") else \
            2 if key == "progress_m" else 3
        return fmt_number(value, digits)
    return str(value)


def fmt_number(v: Any, digits: int) -> str:
    if not isinstance(v, (int, float)) or isinstance(v, bool):
        return str(v)
    if math.isnan(v) or math.isinf(v):
        return str(v)
    return f"{v:.{digits}f}"


def run_key(row: dict[str, Any], figures: dict[str, list[Path]]) -> str | None:
    """The figure group of a result row: its name with its method (how the tools name a run's
    log and figures, e.g. paper_a_best), or its name alone (live runs: paper_a_best_live)."""
    name, method = str(row.get("name", "")), row.get("method")
    for key in ((f"{name}_{method}" if method else None), name):
        if key and key in figures:
            return key
    return None


def table_rows(rows: list[dict[str, Any]]) -> list[list[str]]:
    return [[fmt_cell(k, r.get(k)) for k in COLUMNS] for r in rows]


def method_summary(rows: list[dict[str, Any]]) -> list[list[str]]:
    """Per method: cases, jackknife-free, median of the worst |gamma|, median RMS error."""
    out = []
    methods = sorted({str(r.get("method", "?")) for r in rows})
    for m in methods:
        rs = [r for r in rows if str(r.get("method", "?")) == m]
        free = sum(1 for r in rs if not r.get("jackknife"))
        worst = [max(r["max_abs_gamma_deg"]) if isinstance(r.get("max_abs_gamma_deg"), list)
                 and r["max_abs_gamma_deg"] else r.get("max_abs_gamma_deg") for r in rs]
        worst = [w for w in worst if isinstance(w, (int, float))]
        rms = [r["rms_cross_track_m"] for r in rs
               if isinstance(r.get("rms_cross_track_m"), (int, float))]
        out.append([m, str(len(rs)), f"{free} ({100 * free / len(rs):.0f} %)",
                    fmt_number(statistics.median(worst), 1) if worst else "\u2013",
                    fmt_number(statistics.median(rms), 3) if rms else "\u2013"])
    return out


SUMMARY_HEADERS = ["method", "cases", "jackknife-free", "median max |\u03b3| (deg)",
                   "median RMS cross-track (m)"]

CSS = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 1200px; color: #222; }
table { border-collapse: collapse; margin: 1em 0; font-size: 0.92em; }
th, td { border: 1px solid #bbb; padding: 0.3em 0.6em; text-align: right; }
th { background: #eee; } td:first-child, td:nth-child(2) { text-align: left; }
tr.jk td { background: #fde4e1; }
figure { display: inline-block; margin: 0.5em; vertical-align: top; }
figure img { max-width: 560px; border: 1px solid #ddd; }
tr.figs td { text-align: left; background: #fafafa; }
tr.figs figure img { max-width: 360px; }
figcaption { font-size: 0.85em; color: #555; }
.notes { color: #666; font-size: 0.85em; }
section.sweep figure img { max-width: 100%; }
section.sweep figure { display: block; }
"""


def figures_html(folder: Path, files: list[Path]) -> str:
    e = html.escape
    out = []
    for f in files:
        rel = f.relative_to(folder).as_posix()
        out.append(f"<figure><a href=\"{e(rel)}\"><img src=\"{e(rel)}\" alt=\"{e(f.stem)}\">"
                   f"</a><figcaption>{e(f.name)}</figcaption></figure>")
    return "".join(out)


def _rel_link(folder: Path, target: Path) -> str:
    return Path(os.path.relpath(Path(target).resolve(), folder)).as_posix()


def sweep_intro(folder: Path, sw: SweepSection) -> str:
    """One sentence: how many cases under which methods, and where the starts came from."""
    results = sw.doc["cases"]
    methods = sweepplot.methods_of(results)
    n_cases = len({(r.get("index"), r["name"]) for r in results})
    text = (f"{len(results)} runs: {n_cases} cases under {len(methods)} method"
            f"{'s' if len(methods) != 1 else ''} ({', '.join(methods)}).")
    if sw.cases_file is not None:
        text += f" Start poses from {_rel_link(folder, sw.cases_file)}."
    else:
        text += " No cases file with the start poses was found in this folder."
    return text


def sweep_html(folder: Path, sw: SweepSection) -> list[str]:
    e = html.escape
    name = sw.file.name
    parts = [f"<section class=\"sweep\" data-sweep=\"{e(name)}\">",
             f"<h2>Sweep {e(name)}</h2>", f"<p>{e(sweep_intro(folder, sw))}</p>",
             f"<h3>Summary of {e(name)}</h3>",
             "<table class=\"sweep-summary\"><tr>"
             + "".join(f"<th>{e(h)}</th>" for h in sweepplot.SUMMARY_HEADERS) + "</tr>"]
    for row in sweepplot.summary_rows(sw.doc["summary"]):
        parts.append("<tr>" + "".join(f"<td>{e(c)}</td>" for c in row) + "</tr>")
    parts.append("</table>")
    parts.append("<p class=\"notes\">Completed: no jackknife, not stopped by the supervisor, "
                 "and at least 70 % of |speed| x duration travelled along the path; the rest "
                 "of the runs without a jackknife are short of progress. Heading: the chain's "
                 "(the way the tractor faces) against the reversing direction along the path at "
                 "the start's path point; offset: the start's distance from that point (as "
                 "<code>tools/marv cases</code> draws them).</p>")
    if sw.figures:
        parts.append("<div class=\"figs\">" + figures_html(folder, sw.figures) + "</div>")
    else:
        parts.append("<p>No figures of this sweep (run the report without --no-plots).</p>")
    parts.append("</section>")
    return parts


def render_html(folder: Path, inputs: ReportInputs, title: str,
                links: Sequence[tuple[str, Path]] = ()) -> str:
    e = html.escape
    now = _dt.datetime.now().strftime("%Y-%m-%d %H:%M")
    parts = [f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
             f"<title>{e(title)}</title><style>{CSS}</style></head><body>",
             f"<h1>{e(title)}</h1>",
             f"<p>Folder <code>{e(str(folder))}</code>, written {now} by "
             "<code>tools/marv report</code>.</p>"]
    if links:
        parts.append("<p class=\"links\">See also: " + ", ".join(
            f"<a href=\"{e(_rel_link(folder, target))}\">{e(text)}</a>"
            for text, target in links) + ".</p>")
    parts.append("<h2>Results</h2>")
    if inputs.rows:
        if len({r.get("method") for r in inputs.rows}) > 1 or len(inputs.rows) > 10:
            parts.append("<table><tr>" + "".join(f"<th>{e(h)}</th>" for h in SUMMARY_HEADERS)
                         + "</tr>")
            for row in method_summary(inputs.rows):
                parts.append("<tr>" + "".join(f"<td>{e(c)}</td>" for c in row) + "</tr>")
            parts.append("</table>")
        folded = len(inputs.rows) > LONG_TABLE
        if folded:
            parts.append(f"<details><summary>every run ({len(inputs.rows)} rows)</summary>")
        parts.append("<table><tr>" + "".join(f"<th>{e(HEADERS[k])}</th>" for k in COLUMNS)
                     + "</tr>")
        shown: set[str] = set()
        for r, cells in zip(inputs.rows, table_rows(inputs.rows)):
            cls = ' class="jk"' if r.get("jackknife") else ""
            parts.append(f"<tr{cls}>" + "".join(f"<td>{e(c)}</td>" for c in cells) + "</tr>")
            key = run_key(r, inputs.figures)
            if key is not None and key not in shown:
                shown.add(key)
                parts.append(f"<tr class=\"figs\" data-run=\"{e(key)}\"><td colspan=\"{len(COLUMNS)}\">"
                             + figures_html(folder, inputs.figures[key]) + "</td></tr>")
        parts.append("</table>")
        if folded:
            parts.append("</details>")
        files = sorted({r["_file"] for r in inputs.rows})
        parts.append(f"<p class=\"notes\">From {', '.join(e(f) for f in files)}. Jackknife: "
                     "some |\u03b3<sub>i</sub>| reached the limit (the run stops there); RMS "
                     "cross-track over the second half of the run.</p>")
    else:
        parts.append("<p>No run results (*.json) in this folder.</p>")
    for sw in inputs.sweeps:
        parts += sweep_html(folder, sw)
    shown_runs = {run_key(r, inputs.figures) for r in inputs.rows}
    rest = {run: files for run, files in inputs.figures.items() if run not in shown_runs}
    parts.append("<h2>Figures</h2>")
    if not inputs.figures and any(sw.figures for sw in inputs.sweeps):
        parts.append("<p>No figures of single runs; the sweep's are in its section.</p>")
    elif not inputs.figures:
        parts.append("<p>No figures in this folder.</p>")
    elif not rest:
        parts.append("<p>Every run's figures are under its row of the table.</p>")
    for run, files in rest.items():
        parts.append(f"<h3>{e(run)}</h3><div class=\"figs\" data-run=\"{e(run)}\">"
                     + figures_html(folder, files) + "</div>")
    if inputs.notes:
        parts.append("<h2>Notes</h2><ul class=\"notes\">"
                     + "".join(f"<li>{e(n)}</li>" for n in inputs.notes) + "</ul>")
    parts.append("</body></html>\n")
    return "\n".join(parts)


def _md_escape(text: str) -> str:
    return text.replace("|", "\\|")


def sweep_markdown(folder: Path, sw: SweepSection) -> list[str]:
    lines = [f"## Sweep {sw.file.name}", "", sweep_intro(folder, sw), "",
             f"### Summary of {sw.file.name}", "",
             "| " + " | ".join(_md_escape(h) for h in sweepplot.SUMMARY_HEADERS) + " |",
             "|" + "---|" * len(sweepplot.SUMMARY_HEADERS)]
    lines += ["| " + " | ".join(_md_escape(c) for c in row) + " |"
              for row in sweepplot.summary_rows(sw.doc["summary"])]
    lines.append("")
    lines += [f"![{f.stem}]({f.relative_to(folder).as_posix()})" for f in sw.figures]
    if not sw.figures:
        lines.append("No figures of this sweep (run the report without --no-plots).")
    lines.append("")
    return lines


def render_markdown(folder: Path, inputs: ReportInputs, title: str,
                    links: Sequence[tuple[str, Path]] = ()) -> str:
    lines = [f"# {title}", "", f"Folder `{folder}`, written by `tools/marv report`.", ""]
    if links:
        lines += ["See also: " + ", ".join(f"[{text}]({_rel_link(folder, target)})"
                                           for text, target in links) + ".", ""]
    lines += ["## Results", ""]
    if inputs.rows:
        if len({r.get("method") for r in inputs.rows}) > 1 or len(inputs.rows) > 10:
            lines += ["| " + " | ".join(_md_escape(h) for h in SUMMARY_HEADERS) + " |",
                      "|" + "---|" * len(SUMMARY_HEADERS)]
            lines += ["| " + " | ".join(_md_escape(c) for c in row) + " |"
                      for row in method_summary(inputs.rows)]
            lines.append("")
        lines += ["| " + " | ".join(_md_escape(HEADERS[k]) for k in COLUMNS) + " |",
                  "|" + "---|" * len(COLUMNS)]
        lines += ["| " + " | ".join(_md_escape(c) for c in cells) + " |"
                  for cells in table_rows(inputs.rows)]
    else:
        lines.append("No run results (*.json) in this folder.")
    lines.append("")
    for sw in inputs.sweeps:
        lines += sweep_markdown(folder, sw)
    lines += ["## Figures", ""]
    if not inputs.figures and any(sw.figures for sw in inputs.sweeps):
        lines.append("No figures of single runs; the sweep's are in its section.")
    elif not inputs.figures:
        lines.append("No figures in this folder.")
    # in the table's order first, then the runs without a row
    order = [k for k in dict.fromkeys(run_key(r, inputs.figures) for r in inputs.rows) if k]
    order += [k for k in inputs.figures if k not in order]
    for run in order:
        files = inputs.figures[run]
        lines += [f"### {run}", ""]
        lines += [f"![{f.stem}]({f.relative_to(folder).as_posix()})" for f in files]
        lines.append("")
    if inputs.notes:
        lines += ["## Notes", ""] + [f"- {n}" for n in inputs.notes]
    return "\n".join(lines).rstrip() + "\n"


def write_report(folder: str | Path, generate: bool = True, title: str | None = None,
                 links: Sequence[tuple[str, str | Path]] = ()) -> Path:
    """Write DIR/report.html and DIR/report.md; returns the HTML page's path.

    generate: make the figures of DIR/*.lcmlog that DIR has none of yet, and draw the sweeps'.
    links: (text, file) pairs the page links to near its top (e.g. another report)."""
    d = Path(folder)
    if not d.exists():
        raise ReportError(f"{d}: no such folder")
    if not d.is_dir():
        raise ReportError(f"{d}: not a folder")
    d = d.resolve()
    inputs = collect(d, generate=generate)
    page_title = title or f"marv runs: {d.name}"
    page = d / REPORT_HTML
    ls = [(text, Path(target)) for text, target in links]
    page.write_text(render_html(d, inputs, page_title, ls), encoding="utf-8")
    (d / REPORT_MD).write_text(render_markdown(d, inputs, page_title, ls), encoding="utf-8")
    return page


def main(args: argparse.Namespace) -> int:
    """`tools/marv report`."""
    try:
        page = write_report(args.dir, generate=not args.no_plots, title=args.title)
    except ReportError as exc:
        print(f"tools/marv report: error: {exc}", file=sys.stderr)
        return 2
    except PermissionError as exc:
        print(f"tools/marv report: error: {args.dir}: cannot write the report or its figures "
              f"there ({exc.filename}: {exc.strerror})", file=sys.stderr)
        return 2
    inputs_md = page.with_name(REPORT_MD)
    print(page)
    print(inputs_md)
    return 0
