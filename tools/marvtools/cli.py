"""The `tools/marv` command line: one entry point, one sub-command per job.

Adding a sub-command: give it a `Command` in COMMANDS below with a handler "module:function"
(imported only when the command runs, so `--help` stays fast and works before set-up) and
`needs_env=True` if it needs the project's environment (Debian packages, .venv, a build). Such
a command first runs the set-up (marvtools.setup_env.ensure) with the Python that started it,
then re-executes itself with .venv/bin/python; the handler always runs inside the venv.

MARV_NO_SETUP=1 skips the set-up and runs the handler in the current Python (for a developer
who manages the environment by hand).

Exit codes: 0 success, 1 failure of the job, 2 usage error (argparse) or a command that is
not implemented yet.
"""
from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

from marvtools import HOST_PRESETS, ROOT, VENV, __version__, inspect_args, venv_python

ArgAdder = Callable[[argparse.ArgumentParser], None]


@dataclass(frozen=True)
class Command:
    name: str
    help: str                       # the one line shown by `tools/marv --help`
    description: str = ""           # the longer text of `tools/marv NAME --help`
    handler: str | None = None      # "module:function(args) -> int"; None: not implemented
    issue: int | None = None        # the issue that brings a not-yet-implemented command
    needs_env: bool = False         # ensure the set-up, then run inside .venv
    add_arguments: ArgAdder | None = field(default=None, compare=False)


def _preset_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--preset", choices=HOST_PRESETS, default="default",
                   help="CMake preset (CMakePresets.json) to build and use (default: default)")


def _args_demo(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", metavar="DIR", default=None,
                   help="folder for the demo's files (default: out/demo)")
    p.add_argument("--bus", default="auto", metavar="BUS",
                   help="bus of the live runs, as for `tools/marv run` (default: auto)")
    p.add_argument("--live-duration", type=float, default=30.0, metavar="S",
                   help="length of each live run in seconds (default 30; the scenarios are 90)")


def _args_test(p: argparse.ArgumentParser) -> None:
    _preset_arg(p)
    p.add_argument("-R", "--ctest-regex", metavar="REGEX",
                   help="run only the ctest tests matching REGEX (ctest -R)")
    p.add_argument("-k", "--pytest-k", metavar="EXPR",
                   help="run only the pytest tests matching EXPR (pytest -k)")
    p.add_argument("--no-ctest", action="store_true", help="skip the ctest part")
    p.add_argument("--no-pytest", action="store_true", help="skip the pytest part")
    p.add_argument("-j", "--jobs", type=int, default=None, metavar="N",
                   help="parallel ctest jobs (default: number of cores)")


def _args_setup(p: argparse.ArgumentParser) -> None:
    p.add_argument("--skip-apt", action="store_true",
                   help="do not check or install Debian packages (also: MARV_SKIP_APT=1)")
    p.add_argument("--reinstall-python", action="store_true",
                   help="reinstall the Python packages even if tools/requirements.txt is unchanged")
    p.add_argument("--reconfigure", action="store_true",
                   help="run the CMake configure step again even if build/default exists")
    p.add_argument("--no-build", action="store_true", help="stop after the CMake configure step")


def _args_build(p: argparse.ArgumentParser) -> None:
    _preset_arg(p)
    p.add_argument("--reconfigure", action="store_true",
                   help="run the CMake configure step again before building")
    p.add_argument("-t", "--target", action="append", metavar="TARGET",
                   help="build only TARGET (repeatable)")


def _simrun_args(p: argparse.ArgumentParser, adder: str) -> None:
    getattr(importlib.import_module("marvtools.simrun"), adder)(p)


def _module_args(p: argparse.ArgumentParser, module: str) -> None:
    importlib.import_module(module).add_arguments(p)


def _args_planned(p: argparse.ArgumentParser) -> None:
    p.add_argument("args", nargs=argparse.REMAINDER, help=argparse.SUPPRESS)


COMMANDS: tuple[Command, ...] = (
    Command("demo", "the main job: run the project end to end and show the results",
            "Set up what is missing, build, then: the paper's three initial configurations in\n"
            "batch mode (two readings, with and without the gain adjustment), the same three\n"
            "live on a CAN bus (marv_sim and marv_controller over vcan, in a Linux guest where\n"
            "this kernel has no CAN; --bus pty for SLCAN), and the figures, summary table and\n"
            "HTML report. Files go to out/demo/ (or --out DIR); it prints the report's path.",
            handler="marvtools.demo:main", needs_env=True, add_arguments=_args_demo),
    Command("test", "every test (ctest: C unit, integration; pytest), one summary",
            "Set up what is missing, build, run ctest (JUnit XML) and pytest on tests/python\n"
            "(JUnit XML), then print the results per suite, every skip with its reason, and\n"
            "one closing line 'N passed, N failed' (', N skipped' when there are skips).\n"
            "Exit 0 only if nothing failed and at least one test ran.",
            handler="marvtools.testrun:main", needs_env=True, add_arguments=_args_test),
    Command("setup", "install what is missing (apt, .venv), configure and build",
            "The set-up that demo, test and the other commands run by themselves:\n"
            "  1. Debian packages with apt-get, only those that are missing (needs root or sudo)\n"
            "  2. the virtual environment .venv/ with the pinned tools/requirements.txt\n"
            "     (reinstalled only when that file changes)\n"
            "  3. CMake configure of build/default (only when it is not configured yet)\n"
            "  4. build with the 'default' preset\n"
            "Logs of each step are in build/setup-logs/. MARV_SKIP_APT=1 skips step 1.",
            handler="marvtools.setup_env:main", add_arguments=_args_setup),
    Command("build", "configure if needed and build a preset (default, release, asan)",
            "Configure the preset's build folder build/<preset> if it is not configured yet,\n"
            "then build it with `cmake --build --preset <preset>` (the output is shown).",
            handler="marvtools.setup_env:build_main", needs_env=True, add_arguments=_args_build),
    # Planned: names and one-line help as the issues give them; each prints
    # "not implemented yet (issue N)" and exits 2 until its issue fills in handler and arguments.
    Command("sim", "one batch run of a scenario in the simulator",
            "Run SCENARIO.json (one scenario, or every case of {\"cases\": [...]}) in batch mode:\n"
            "the plant and the real controller core in lockstep, no bus. Prints one summary line\n"
            "per case; --json writes the result (the contract of docs/simulator.md), --log an LCM\n"
            "log with the same channels and types as a live run. Exit 2 on an invalid scenario.",
            handler="marvtools.simrun:sim_main", needs_env=True,
            add_arguments=lambda p: _simrun_args(p, "add_sim_arguments")),
    Command("sweep", "every case under every method, in parallel",
            "Run every case of CASES.json under every method of --methods in parallel processes\n"
            "(default: all cores), print a table per method (jackknife-free, stopped and\n"
            "completed rates, median and 95th-percentile max |gamma|, median rms cross-track)\n"
            "and write\n"
            "{\"cases\": [...], \"summary\": {...}} to --json. --shard K/N runs one slice;\n"
            "--merge combines shard outputs; --dask ADDRESS runs on a Dask cluster.",
            handler="marvtools.simrun:sweep_main", needs_env=True,
            add_arguments=lambda p: _simrun_args(p, "add_sweep_arguments")),
    Command("cases", "seeded sets of start configurations (near, any)",
            "Print {\"cases\": [...]} on stdout: N seeded starts on the paper's lemniscate\n"
            "(a = 2 m), the chain straight, the control point <= 1 m off the path, and the heading\n"
            "within 60 deg of the reversing direction (--set near) or uniform over 360 deg\n"
            "(--set any). The cases reverse at --speed V (speed_mps = -V). The same arguments\n"
            "give byte-identical output. Example:\n"
            "  tools/marv cases --set near --n 200 --seed 7 > near.json\n"
            "  tools/marv sweep near.json --methods fixed,paper",
            handler="marvtools.cases:main",
            add_arguments=lambda p: _module_args(p, "marvtools.cases")),
    Command("results", "completed rates per set, speed, trailers and method",
            "For every (set, speed, trailers): generate the cases (as `tools/marv cases`, the\n"
            "same --seed in every cell), run them under every method in parallel (as `sweep`),\n"
            "and write DIR/results.json (per cell and method: cases, completed, completed rate,\n"
            "jackknife, stopped, median rms cross-track of the completed cases), DIR/results.md\n"
            "(a row per set x speed x trailers, a column per method), the case files\n"
            "DIR/cases/*.json and the sweep outputs DIR/runs/*.json (default DIR: out/results).",
            handler="marvtools.results:main", needs_env=True,
            add_arguments=lambda p: _module_args(p, "marvtools.results")),
    Command("ablation", "which part of the method best buys what",
            "For every cell SET:SPEED:TRAILERS of --cells: generate the cases (as `cases`), run\n"
            "them under best and under every best_no_<part> of the method table (best with one\n"
            "part switched off), and write DIR/ablation.json, DIR/ablation.md (completed rate of\n"
            "best, the change in points without each part, jackknifes, rms cross-track) and the\n"
            "bar charts DIR/ablation_completed.png and DIR/ablation_rms.png (default DIR:\n"
            "out/ablation).",
            handler="marvtools.ablation:main", needs_env=True,
            add_arguments=lambda p: _module_args(p, "marvtools.ablation")),
    Command("paper", "reproduce the paper's scenarios, and run them with best",
            "Run the paper's six scenarios (scenarios/paper_{a,b,c}.json and paper_{a,b,c}_perp)\n"
            "without gain adjustment (fixed), with it (paper) and with our method best; write\n"
            "DIR/paper.json, DIR/paper.md, the logs and figures (default DIR: out/paper).",
            handler="marvtools.paper:main", needs_env=True,
            add_arguments=lambda p: _module_args(p, "marvtools.paper")),
    Command("run", "a live closed loop on a CAN bus, logged",
            "Run SCENARIO live: marv_sim (the plant as the robot's drive and hitch encoders) and\n"
            "marv_controller talk only over a bus; lcm-logger records the LCM traffic. Prints the\n"
            "same summary line as batch mode and writes the same result JSON (OUT/result.json).\n"
            "--bus auto: an existing CAN interface, else vcan0 created here, else a Linux guest\n"
            "with vcan (user-mode-linux or KVM); --bus pty: SLCAN over a pseudo-terminal pair.",
            handler="marvtools.liverun:main", needs_env=True,
            add_arguments=lambda p: _module_args(p, "marvtools.liverun")),
    Command("plot", "figures of a run from its LCM log",
            "Figures of a run from its LCM log (paper Figs. 3-5 and more); prints the files.",
            handler="marvtools.plot:main", needs_env=True, add_arguments=inspect_args.args_plot),
    Command("animate", "animate the chain on its path from an LCM log",
            "The chain moving on its path, from an LCM log: a GIF (or MP4 with ffmpeg).",
            handler="marvtools.animate:main", needs_env=True,
            add_arguments=inspect_args.args_animate),
    Command("report", "an HTML/Markdown page of runs: table, figures",
            "One HTML page and its Markdown twin with the results table and the figures of\n"
            "the runs in DIR (figures of DIR/*.lcmlog are made when missing).",
            handler="marvtools.report:main", needs_env=True,
            add_arguments=inspect_args.args_report),
    Command("browse", "open a page in headless Chromium: images loaded, screenshot",
            "Open PAGE.html in headless Chromium (as a person would see it): report how many\n"
            "images loaded (naturalWidth > 0) and save a screenshot with --screenshot.\n"
            "Exit 0: every image loaded; 1: some did not; 2: no browser, no page.",
            handler="marvtools.browser:main", needs_env=True,
            add_arguments=lambda p: _module_args(p, "marvtools.browser")),
    Command("spy", "lcm-spy with marv's message types",
            "Build the Java jar of marv's LCM types if needed, put it on CLASSPATH and start\n"
            "lcm-spy (and lcm-logplayer-gui with --log). --check: headless self-test.",
            handler="marvtools.spy:main", needs_env=True, add_arguments=inspect_args.args_spy),
    Command("soak", "a long live run, watched: frames lost, memory growth, timing",
            "One live run of --minutes N on a bus of this host (default the pty pair), with\n"
            "the resident memory of marv_sim, marv_controller and lcm-logger sampled while it\n"
            "runs: frames lost, memory growth per process, timing percentiles (DIR/soak.json).",
            handler="marvtools.soak:main", needs_env=True,
            add_arguments=lambda p: _module_args(p, "marvtools.soak")),
    Command("lint", "static analysis of firmware/: cppcheck, MISRA C:2012, tidy",
            "cppcheck with its MISRA C:2012 addon on the core and the Cortex-M port (rules\n"
            "disapplied: firmware/misra-deviations.txt), cppcheck on the Linux port and the\n"
            "mission loader, clang-tidy (firmware/.clang-tidy) on every firmware/ file of the\n"
            "host tree. Exit 0: no finding; 1: findings (printed); 2: a checker is missing.\n"
            "docs/static-analysis.md.",
            handler="marvtools.lint:main", needs_env=True,
            add_arguments=lambda p: _module_args(p, "marvtools.lint")),
    Command("corecmp", "the fixed-point core against the float one",
            "Run the paper's six scenarios under --methods with both builds of the controller\n"
            "core (float32: build/default; Q16.16: build/fixed, built first if needed) and print\n"
            "per run whether the outcome (jackknife, completed) is the same and the largest\n"
            "distance between the two control point trajectories; --cases also compares a sweep.\n"
            "Exit 0 when the goals hold (>= 98 % same outcome, <= 1 cm): docs/fixed-point.md.",
            handler="marvtools.corecmp:main", needs_env=True,
            add_arguments=lambda p: _module_args(p, "marvtools.corecmp")),
    Command("bench", "performance figures: speed, step cost, timing",
            "Measure and print (and with --json write) the performance figures: batch real-time\n"
            "factor at 1 kHz RK4, controller step cost, a 1,000-case sweep's wall time and the\n"
            "peak memory per worker, and the microcontroller budgets where the tooling exists.",
            handler="marvtools.bench:main", needs_env=True,
            add_arguments=lambda p: _module_args(p, "marvtools.bench")),
)

COMMANDS_BY_NAME = {c.name: c for c in COMMANDS}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="tools/marv",
        description="marv: controller firmware, plant simulator and tools for a tractor "
                    "reversing a chain of trailers.",
        epilog="The two main commands: `tools/marv demo` and `tools/marv test`. "
               "`tools/marv SUB --help` documents each sub-command.",
    )
    parser.add_argument("--version", action="version", version=f"marv {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="SUB", title="sub-commands")
    for cmd in COMMANDS:
        help_line = cmd.help if cmd.issue is None else f"{cmd.help} (planned, issue {cmd.issue})"
        description = cmd.description or cmd.help
        if cmd.issue is not None:
            description = f"{cmd.help}.\nNot implemented yet (issue {cmd.issue}).\n{description}"
        p = sub.add_parser(cmd.name, help=help_line, description=description,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        if cmd.add_arguments is not None:
            cmd.add_arguments(p)
        elif cmd.issue is not None:
            _args_planned(p)
    return parser


def in_project_venv() -> bool:
    try:
        return os.path.samefile(sys.prefix, VENV)
    except OSError:
        return False


def _reexec_in_venv(argv: Sequence[str]) -> int:
    """Run the set-up with this (system) Python, then replace this process by the venv's."""
    from marvtools import setup_env

    rc = setup_env.ensure_or_report()
    if rc != 0:
        return rc
    py = venv_python()
    env = dict(os.environ)
    tools = str(ROOT / "tools")
    paths = [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p and p != tools]
    env["PYTHONPATH"] = os.pathsep.join([tools, *paths])
    env["MARV_SETUP_DONE"] = "1"
    sys.stdout.flush()
    sys.stderr.flush()
    os.execve(str(py), [str(py), "-m", "marvtools", *argv], env)
    return 1  # not reached


def _run_handler(cmd: Command, args: argparse.Namespace) -> int:
    assert cmd.handler is not None
    module_name, func_name = cmd.handler.split(":")
    func = getattr(importlib.import_module(module_name), func_name)
    rc = func(args)
    return int(rc or 0)


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread (a KeyboardInterrupt, so that the code that cleans up
    after Ctrl-C cleans up after a SIGTERM too)."""


def _sigterm(signum: int, frame: Any) -> None:
    raise Terminated()


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help(sys.stderr)
        return 2
    cmd = COMMANDS_BY_NAME[args.command]
    if cmd.handler is None:
        print(f"tools/marv {cmd.name}: not implemented yet (issue {cmd.issue})", file=sys.stderr)
        return 2
    if cmd.needs_env and not in_project_venv() and os.environ.get("MARV_NO_SETUP") != "1":
        rc = _reexec_in_venv(argv)   # returns only when the set-up failed
        if cmd.name == "test":
            print("tools/marv test: the set-up failed, nothing was tested")
            print("0 passed, 1 failed")
        return rc
    # SIGTERM (a `kill`, a CI timeout, a service stop) ends the command like Ctrl-C: as an
    # exception in the main thread, so every `finally` runs and stops the processes a command
    # started in sessions of their own (marv_sim, marv_controller, lcm-logger, qemu), instead of
    # Python's default of dying at once and leaving them running.
    signal.signal(signal.SIGTERM, _sigterm)
    try:
        return _run_handler(cmd, args)
    except Terminated:
        print(f"tools/marv {cmd.name}: terminated (SIGTERM)", file=sys.stderr)
        return 143
    except KeyboardInterrupt:
        print(f"tools/marv {cmd.name}: interrupted", file=sys.stderr)
        return 130
