"""Arguments of the run-inspection sub-commands (plot, animate, report, spy).

Standard library only: cli.py builds every sub-parser on each start, before the venv exists.
The commands themselves are marvtools.plot, .animate, .report and .spy.
"""
from __future__ import annotations

import argparse
import textwrap


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0: {text!r}")
    return value


def _frames(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1: {text!r}")
    return value


def _animation_file(text: str) -> str:
    if not text.lower().endswith((".gif", ".mp4")):
        raise argparse.ArgumentTypeError(f"{text!r}: the file must end in .gif or .mp4")
    return text


def _partial(p: argparse.ArgumentParser) -> None:
    p.add_argument("--partial", action="store_true",
                   help="use the events before a truncated or corrupt tail instead of refusing "
                        "the log")


def args_plot(p: argparse.ArgumentParser) -> None:
    p.add_argument("log", metavar="LOG", help="LCM log of a run (tools/marv sim --log, run --log)")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="folder for the figures (default: the log's folder); files are "
                        "LOGSTEM_{trajectory,hitch_angles,gains,tracking,wheels}.FORMAT")
    p.add_argument("--format", choices=("png", "svg", "pdf"), default="png",
                   help="file format (default: png)")
    _partial(p)
    p.epilog = textwrap.fill("Figures: path with the control point's and the tractor's trajectories and the "
                "chain drawn to scale (paper Fig. 3); hitch angles with the jackknife bounds "
                "(Fig. 4); K1, ku, kw (Fig. 5); cross-track error and commanded vs actual u0, "
                "omega0; wheel commands. Exit 2 for a missing, truncated or corrupt log or one "
                "without marv's channels.", 79)


def args_animate(p: argparse.ArgumentParser) -> None:
    p.add_argument("log", metavar="LOG", help="LCM log of a run")
    p.add_argument("--out", metavar="FILE", required=True, type=_animation_file,
                   help="FILE.gif (Pillow) or FILE.mp4 (needs ffmpeg)")
    p.add_argument("--fps", type=_positive, default=10.0, help="frames per second (default 10)")
    p.add_argument("--speed", type=_positive, default=4.0,
                   help="run seconds per second of animation (default 4: 4x real time)")
    p.add_argument("--dpi", type=_positive, default=80.0,
                   help="resolution; frames are 6 inches wide (default 80 dpi: 480 pixels)")
    p.add_argument("--max-frames", type=_frames, default=1500,
                   help="at most this many frames, spread over the run (default 1500)")
    _partial(p)


def args_report(p: argparse.ArgumentParser) -> None:
    p.add_argument("dir", metavar="DIR",
                   help="folder with result files (*.json), logs (*.lcmlog) and figures")
    p.add_argument("--no-plots", action="store_true",
                   help="do not make the figures of logs that have none yet")
    p.add_argument("--title", default=None, help="page title (default: 'marv runs: DIR')")
    p.epilog = textwrap.fill("Writes DIR/report.html and DIR/report.md and prints their paths.", 79)


def args_spy(p: argparse.ArgumentParser) -> None:
    p.add_argument("--log", metavar="LOG", default=None,
                   help="also start lcm-logplayer-gui on LOG (with --screenshot: play LOG)")
    p.add_argument("--lcm-url", metavar="URL", default=None,
                   help="LCM URL (default: $LCM_DEFAULT_URL, else udpm://239.255.76.67:7667?ttl=0)")
    p.add_argument("--check", action="store_true",
                   help="headless self-test: the jar's fingerprints match Python and C, and "
                        "lcm-spy under Xvfb decodes every marv type")
    p.add_argument("--screenshot", metavar="PNG", default=None,
                   help="headless: run lcm-spy under Xvfb with sample messages (or --log) and "
                        "save a screenshot")
    p.add_argument("--no-build", action="store_true",
                   help="do not build the jar of marv's types even if it is missing or stale")
