"""`tools/marv demo`: the main job, as a list of stages.

The full demo (issues 4-6) runs the paper's three scenarios in closed loop on the CAN bus,
then draws the plots and writes the summary table. Until those exist, the stages that have no
implementation yet are listed as planned, with their issue, and the demo runs the rest.

Adding a stage: write `def stage_x(ctx: Context) -> str` (returns a one-line result, raises
StageFailed on failure; files go under ctx.out) and put `Stage("name", stage_x)` into STAGES
(in place of the planned entry, or at the place in the order it needs: the stages run one after
the other, each may use the files of those before it). On a terminal each stage shows a line
with its elapsed time while it runs (marvtools.progress), nothing otherwise; the one line per
stage that the demo prints is the same either way.
"""
from __future__ import annotations

import argparse
import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from marvtools import OUT, ROOT, build_dir, progress


class StageFailed(RuntimeError):
    pass


@dataclass
class Context:
    out: Path
    build: Path
    bus: str = "auto"
    live_duration: float = 30.0
    files: list[Path] = field(default_factory=list)   # files the stages wrote (for the summary)
    reports: list[Path] = field(default_factory=list)  # the HTML reports written, in order

    def rel(self, p: Path) -> str:
        try:
            return str(p.relative_to(ROOT))
        except ValueError:
            return str(p)


@dataclass(frozen=True)
class Stage:
    name: str
    run: Callable[[Context], str] | None = None
    issue: int | None = None          # for a planned stage: the issue that brings it
    planned: str = ""                 # what the planned stage will do


# ---------------------------------------------------------------------------------------------
# Stages that exist
# ---------------------------------------------------------------------------------------------

# Programs later issues add; the demo reports which of them the build has.
PROGRAMS = {
    "marv_sim": "plant simulator (issue 4)",
    "marv_controller": "controller's Linux port (issue 5)",
}


def stage_build(ctx: Context) -> str:
    if not (ctx.build / "build.ninja").exists():
        raise StageFailed(f"{ctx.rel(ctx.build)} is not configured (run tools/marv build)")
    libs = [Path(lib).stem.removeprefix("lib") for lib in
            ("firmware/libmarv_core.a", "lcm_types/libmarv_lcm_types.a")
            if (ctx.build / lib).exists()]
    built, missing = [], []
    for prog, what in PROGRAMS.items():
        if any(p.is_file() for p in ctx.build.rglob(prog)):
            built.append(prog)
        else:
            missing.append(f"{prog}, the {what}")
    text = f"{ctx.rel(ctx.build)}: built {', '.join(libs + built) or 'nothing'}"
    if missing:
        text += "; not there yet: " + "; ".join(missing)
    return text


def stage_lcm(ctx: Context) -> str:
    """Write an LCM log with marv's types (as the runs will) and read it back."""
    import lcm  # from .venv

    from marvtools import lcmtypes

    marv = lcmtypes.import_types()
    log_path = ctx.out / "selfcheck.lcmlog"
    log_path.unlink(missing_ok=True)
    info = marv.run_info_t()
    info.utime = 0
    info.scenario_name = "selfcheck"
    info.method = "none"
    info.scenario_json = "{}"
    info.source = "batch"
    log = lcm.EventLog(str(log_path), "w", overwrite=True)
    log.write_event(0, "MARV_RUN_INFO", info.encode())
    n_states = 10
    for k in range(n_states):
        s = marv.state_t()
        s.utime = k * 100_000
        s.t_s = k * 0.1
        s.n_trailers, s.n_elements = 2, 3
        x0 = -0.035 * k  # reversing straight along -x at 0.35 m/s
        s.x = [x0, x0 - 0.755, x0 - 1.49]
        s.y = [0.0, 0.0, 0.0]
        s.psi = [0.0, 0.0, 0.0]
        s.gamma = [0.0, 0.0]
        s.u0, s.w0 = -0.35, 0.0
        s.wheel_left_mps = s.wheel_right_mps = -0.35
        s.xc, s.yc = x0 - 1.69, 0.0
        s.jackknife = False
        log.write_event(s.utime, "MARV_STATE", s.encode())
    log.close()
    counts: dict[str, int] = {}
    for ev in lcm.EventLog(str(log_path), "r"):
        counts[ev.channel] = counts.get(ev.channel, 0) + 1
        if ev.channel == "MARV_STATE":
            marv.state_t.decode(ev.data)
    if counts != {"MARV_RUN_INFO": 1, "MARV_STATE": n_states}:
        raise StageFailed(f"read back {counts} from {ctx.rel(log_path)}")
    ctx.files.append(log_path)
    jar = lcmtypes.jar_path()
    java = f", Java jar {ctx.rel(jar)}" if jar.exists() else ", no Java jar (no JDK)"
    return (f"LCM types ok: wrote and read back {ctx.rel(log_path)} "
            f"({1 + n_states} events){java}")


def stage_paper_batch(ctx: Context) -> str:
    """The paper's three initial configurations in both readings, with and without gain
    adjustment and with our method best (batch)."""
    from marvtools import paper
    from marvtools.simrun import SimError

    out = ctx.out / "paper"
    try:
        results = paper.run_paper(out, paper.METHODS, figures=False)
    except SimError as e:
        raise StageFailed(str(e)) from e
    ctx.files += [out / "paper.json", out / "paper.md"]
    done = sum(1 for r in results if paper.outcome(r) == "completed")
    return (f"{len(results)} runs, {done} completed without jackknife; table "
            f"{ctx.rel(out / 'paper.md')}, logs in {ctx.rel(out / 'logs')}/")


def stage_paper_live(ctx: Context) -> str:
    """The paper's three configurations live: marv_sim and marv_controller over a real bus,
    logged. The perpendicular start (the one that reproduces the paper) with the gain
    adjustment, and the literal start, which only our method `best` completes, with best."""
    import subprocess
    import sys

    from marvtools import liverun, paper

    out = ctx.out / "paper"
    try:
        kind, spec = liverun.choose_bus(ctx.bus)
    except liverun.RunError as e:
        raise StageFailed(str(e)) from e
    lines = []
    runs = [(name, "paper") for name in paper.SETS["perpendicular"]] + \
        [(name, "best") for name in paper.SETS["literal"]]
    for name, method in runs:
        run_out = out / "live" / f"{name}_{method}"
        cmd = [sys.executable, "-m", "marvtools", "run", str(ROOT / "scenarios" / f"{name}.json"),
               "--bus", ctx.bus, "--method", method, "--duration", str(ctx.live_duration),
               "--out", str(run_out),
               "--log", str(out / "logs" / f"{name}_{method}_live.lcmlog")]
        r = subprocess.run(cmd, capture_output=True, text=True,
                           env=dict(os.environ, MARV_NO_SETUP="1", PYTHONPATH=str(ROOT / "tools")))
        if r.returncode != 0:
            raise StageFailed(f"{name} [{method}]: {(r.stderr or r.stdout).strip()[-300:]}")
        summary = [ln for ln in r.stdout.splitlines() if ln.startswith(name)]
        progress.echo(f"  live: {summary[-1] if summary else name}")
        res = json.loads((run_out / "result.json").read_text())
        res["name"] = f"{name}_{method}_live"
        (out / f"{name}_{method}_live.json").write_text(json.dumps(res, indent=1) + "\n")
        lines.append(res)
    done = sum(1 for r in lines if not r["jackknife"] and r.get("final_mode") != "fault")
    where = f"a Linux guest ({spec}) with vcan0" if kind == "guest" else spec
    return (f"{len(lines)} live runs of {ctx.live_duration:.0f} s on {where} (paper: "
            f"{', '.join(paper.SETS['perpendicular'])}; best: "
            f"{', '.join(paper.SETS['literal'])}): {done} completed; "
            f"logs in {ctx.rel(out / 'logs')}/")


# the sweep stage: generated starts under every method (its own report in OUT/sweep/)
SWEEP_SET = "any"          # heading uniform over 360 deg, <= 1 m off the path (tools/marv cases)
SWEEP_N = 100
SWEEP_SEED = 14
SWEEP_METHODS = ("fixed", "paper", "best")
SWEEP_DIR = "sweep"


def stage_sweep(ctx: Context) -> str:
    """SWEEP_N seeded starts of the set `any` (tools/marv cases) under every method, in
    parallel (tools/marv sweep), and the sweep's report with its figures: out/demo/sweep/."""
    from marvtools import cases, report, simrun

    out = ctx.out / SWEEP_DIR
    out.mkdir(parents=True, exist_ok=True)
    cases_file = out / "cases.json"
    cases_file.write_text(cases.dumps(cases.case_set(SWEEP_SET, SWEEP_N, SWEEP_SEED)))
    t0 = time.monotonic()
    try:
        results = simrun.run_sweep(str(cases_file), SWEEP_METHODS)
    except simrun.SimError as e:
        raise StageFailed(str(e)) from e
    wall = time.monotonic() - t0
    summary = simrun.summarise(results)
    sweep_file = out / "sweep.json"
    sweep_file.write_text(json.dumps({"cases": results, "summary": summary}, indent=1) + "\n")
    (out / "sweep.txt").write_text(simrun.format_table(summary) + "\n")
    try:
        page = report.write_report(out, title=f"marv demo: {SWEEP_N} generated starts "
                                              f"(set {SWEEP_SET}, seed {SWEEP_SEED}) x "
                                              f"{', '.join(SWEEP_METHODS)}")
    except report.ReportError as exc:
        raise StageFailed(str(exc)) from None
    figures = sorted((out / report.SWEEP_FIGURE_DIR).glob("sweep_*.png"))
    if len(figures) != len(report.sweepplot.SWEEP_FIGURES):
        raise StageFailed(f"the sweep report has {len(figures)} figures, expected "
                          f"{len(report.sweepplot.SWEEP_FIGURES)}")
    ctx.files += [sweep_file, page]
    ctx.reports.append(page)
    rates = ", ".join(f"{m} {100 * s['completed_rate']:.0f} %" for m, s in summary.items()
                      if s.get("completed_rate") is not None)
    return (f"{len(results)} runs ({SWEEP_N} starts of the set {SWEEP_SET} x "
            f"{', '.join(SWEEP_METHODS)}) in {wall:.1f} s: completed {rates}; "
            f"{len(figures)} figures; report {ctx.rel(page)}")


def stage_report(ctx: Context) -> str:
    """Figures of every run (paths, hitch angles with the +-90 deg bounds, gains, tracking,
    wheel commands) and the HTML/Markdown report with the summary table."""
    from marvtools import plot, report

    out = ctx.out / "paper"
    logs = sorted((out / "logs").glob("*.lcmlog"))
    if not logs:
        raise StageFailed(f"no logs in {ctx.rel(out / 'logs')}")
    from marvtools import logread

    n = 0
    for log in logs:
        try:
            n += len(plot.plot_log(log, out / "figures" / log.stem))
        except logread.LogReadError as exc:
            raise StageFailed(str(exc)) from None
    links = []
    sweep_page = ctx.out / SWEEP_DIR / report.REPORT_HTML
    if sweep_page.exists():
        links.append((f"the sweep of {SWEEP_N} generated starts under "
                      f"{', '.join(SWEEP_METHODS)}", sweep_page))
    try:
        page = report.write_report(out, links=links)
    except (logread.LogReadError, report.ReportError) as exc:
        raise StageFailed(str(exc)) from None
    ctx.files.append(page)
    ctx.reports.append(page)
    linked = f", linked to {ctx.rel(sweep_page)}" if links else ""
    return f"{n} figures of {len(logs)} runs; report {ctx.rel(page)}{linked}"


def stage_browser(ctx: Context) -> str:
    """Each report the demo wrote, opened in headless Chromium as a person would: every image
    must load (naturalWidth > 0); a screenshot of each page's top is kept next to it
    (report.screenshot.png, which a later report does not take for a figure)."""
    from marvtools import browser

    if not ctx.reports:
        raise StageFailed("no report was written")
    if browser.find_chromium() is None:
        raise StageFailed("no Chromium here (Debian package `chromium`; `tools/marv setup` "
                          "installs it)")
    parts = []
    for page in ctx.reports:
        from marvtools.report import SCREENSHOT_SUFFIX

        shot = page.with_name(page.stem + SCREENSHOT_SUFFIX)
        try:
            check = browser.check_page(page, shot)
        except browser.BrowserError as exc:
            raise StageFailed(f"{ctx.rel(page)}: {exc}") from None
        if check.broken or not check.images:
            raise StageFailed(f"{ctx.rel(page)}: {check.summary()}")
        ctx.files.append(shot)
        parts.append(f"{ctx.rel(page)}: {check.loaded}/{len(check.images)} images loaded, "
                     f"screenshot {ctx.rel(shot)}")
    return "; ".join(parts)


STAGES: tuple[Stage, ...] = (
    Stage("build", stage_build),
    Stage("lcm types", stage_lcm),
    Stage("paper scenarios, batch", stage_paper_batch),
    Stage("paper scenarios, live on the CAN bus", stage_paper_live),
    Stage("sweep of generated starts", stage_sweep),
    Stage("plots, summary table, report", stage_report),
    Stage("reports in a browser", stage_browser),
)


def main(args: argparse.Namespace) -> int:
    out = Path(args.out).resolve() if getattr(args, "out", None) else OUT / "demo"
    out.mkdir(parents=True, exist_ok=True)
    ctx = Context(out=out, build=build_dir("default"), bus=getattr(args, "bus", "auto") or "auto",
                  live_duration=float(getattr(args, "live_duration", 30.0) or 30.0))
    print(f"marv demo: files go to {ctx.rel(out)}/")
    done = failed = 0
    planned = []
    for stage in STAGES:
        if stage.run is None:
            planned.append(stage)
            print(f"[demo] {stage.name}: planned (issue {stage.issue}): {stage.planned}")
            continue
        t0 = time.monotonic()
        error = None
        with progress.stage(f"demo: {stage.name}"):
            try:
                result = stage.run(ctx)
            except StageFailed as exc:
                error = exc
        if error is not None:
            failed += 1
            print(f"[demo] {stage.name}: FAILED: {error}", flush=True)
            continue
        done += 1
        print(f"[demo] {stage.name}: {result} ({time.monotonic() - t0:.1f} s)", flush=True)
    issues = ", ".join(str(s.issue) for s in planned)
    print(f"demo: {done} stage(s) ran, {failed} failed, {len(planned)} planned"
          + (f" (issues {issues})" if planned else ""))
    if planned:
        print("Some stages are still planned.")
    if ctx.files:
        print(f"files in {ctx.rel(out)}/: " + ", ".join(p.name for p in ctx.files))
    return 1 if failed else 0
