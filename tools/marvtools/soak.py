"""`tools/marv soak --minutes N`: one long live run, watched (issue 15). Not part of the suite.

It runs `tools/marv run` on the benchmark lemniscate (scenarios/bench_lemniscate.json, the
chain backing round and round the paper's path) for N minutes on a bus of this host (default
the pty pair: SLCAN, no kernel CAN needed; `--bus vcan0` for a SocketCAN interface), and while
it runs samples the resident memory (VmRSS) of each of its processes (marv_sim, marv_controller,
lcm-logger) every `--sample-s` seconds. At the end it reports, and writes DIR/soak.json:

- frames lost: the WHEEL_CMD stream at the drive (the counter's `missed`, and every rejection
  by reason) and the WHEEL_ODOM/HITCH streams at the controller (its `missed`);
- memory growth of each process: RSS after the first minute (start-up done) and at the end,
  and the least-squares slope over the rest of the run in KiB per hour (a leak shows as a
  steady slope; allocator noise as a few KiB of steps);
- timing percentiles: control-period jitter, schedule lateness and sensor-to-command latency
  (marvtools.bench.live_timing, the same figures as `tools/marv bench`).

A terminal shows a progress bar of the run's time; nothing else is printed until the end.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

from marvtools import OUT, ROOT, progress

PROGRAMS = ("marv_sim", "marv_controller", "lcm-logger")
SCENARIO = ROOT / "scenarios" / "bench_lemniscate.json"


class SoakError(RuntimeError):
    def __init__(self, message: str, code: int = 1) -> None:
        super().__init__(message)
        self.code = code


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--minutes", type=float, required=True, metavar="N",
                   help="length of the live run in minutes (e.g. 30)")
    p.add_argument("--bus", default="pty", metavar="BUS",
                   help="a bus of this host: pty (default) or a SocketCAN interface; the "
                        "processes must run here to be measured, so not a guest")
    p.add_argument("--scenario", default=str(SCENARIO), metavar="FILE",
                   help="the scenario (default scenarios/bench_lemniscate.json)")
    p.add_argument("--sample-s", type=float, default=5.0, metavar="S",
                   help="memory sampling interval (default 5 s)")
    p.add_argument("--out", metavar="DIR", help="output folder (default out/soak)")


def rss_kib(pid: int) -> int | None:
    """VmRSS of a process in KiB (None if it is gone)."""
    try:
        text = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return None
    m = re.search(r"^VmRSS:\s+(\d+) kB", text, re.M)
    return int(m.group(1)) if m else None


def descendants(pid: int) -> dict[int, str]:
    """pid -> name of every process below `pid` (from /proc: PPid and the executable name)."""
    parent: dict[int, int] = {}
    name: dict[int, str] = {}
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            st = (d / "status").read_text()
        except OSError:
            continue
        m = re.search(r"^PPid:\s+(\d+)", st, re.M)
        n = re.search(r"^Name:\s+(\S+)", st, re.M)
        if m and n:
            parent[int(d.name)] = int(m.group(1))
            name[int(d.name)] = n.group(1)
    out: dict[int, str] = {}
    frontier = [pid]
    while frontier:
        p = frontier.pop()
        for c, pp in parent.items():
            if pp == p and c not in out:
                out[c] = name[c]
                frontier.append(c)
    return out


def slope_per_hour(samples: list[tuple[float, int]]) -> float:
    """Least-squares slope of (t_s, kib) in KiB per hour (0 with fewer than 2 samples)."""
    if len(samples) < 2:
        return 0.0
    n = len(samples)
    mt = sum(t for t, _ in samples) / n
    mk = sum(k for _, k in samples) / n
    var = sum((t - mt) ** 2 for t, _ in samples)
    if var <= 0.0:
        return 0.0
    cov = sum((t - mt) * (k - mk) for t, k in samples)
    return cov / var * 3600.0


def memory_summary(samples: dict[str, list[tuple[float, int]]],
                   warmup_s: float = 60.0) -> dict[str, Any]:
    """Per program: RSS after the warm-up and at the end, growth, slope, peak (KiB)."""
    out: dict[str, Any] = {}
    for prog, xs in samples.items():
        if not xs:
            continue
        after = [s for s in xs if s[0] >= warmup_s] or xs[-1:]
        out[prog] = {
            "samples": len(xs),
            "rss_start_kib": xs[0][1],
            "rss_after_warmup_kib": after[0][1],
            "rss_end_kib": xs[-1][1],
            "rss_peak_kib": max(k for _, k in xs),
            "growth_after_warmup_kib": xs[-1][1] - after[0][1],
            "slope_kib_per_hour": round(slope_per_hour(after), 1),
        }
    return out


def controller_missed(text: str) -> dict[str, int]:
    """The controller's receive counts per stream ("WHEEL_ODOM: ... N missed")."""
    out: dict[str, int] = {}
    for stream in ("WHEEL_ODOM", "HITCH"):
        m = re.findall(rf"{stream}\b[^\n]*?(\d+) missed", text)
        if m:
            out[stream] = int(m[-1])
    return out


def run_soak(minutes: float, bus: str, scenario: str, out: Path,
             sample_s: float = 5.0) -> dict[str, Any]:
    if not minutes > 0:
        raise SoakError("--minutes must be > 0", 2)
    if bus in ("uml", "kvm", "tcg", "guest", "auto"):
        raise SoakError(f"--bus {bus}: the soak measures its processes on this host; use pty "
                        "or a SocketCAN interface of this host", 2)
    if not Path(scenario).is_file():
        raise SoakError(f"{scenario}: no such file", 2)
    duration = minutes * 60.0
    out.mkdir(parents=True, exist_ok=True)
    cmd = [sys.executable, "-m", "marvtools", "run", scenario, "--bus", bus,
           "--duration", repr(duration), "--out", str(out)]
    env = dict(os.environ, MARV_NO_SETUP="1", PYTHONPATH=str(ROOT / "tools"),
               MARV_PROGRESS="0")
    samples: dict[str, list[tuple[float, int]]] = {p: [] for p in PROGRAMS}
    stop = threading.Event()
    with open(out / "soak-run.txt", "w") as log:
        t0 = time.monotonic()
        run = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env, cwd=ROOT)

        def sample() -> None:
            while not stop.is_set():
                t = time.monotonic() - t0
                for pid, name in descendants(run.pid).items():
                    prog = "lcm-logger" if name.startswith("lcm-logger") else name
                    if prog in samples:
                        k = rss_kib(pid)
                        if k is not None:
                            samples[prog].append((round(t, 1), k))
                stop.wait(sample_s)

        th = threading.Thread(target=sample, daemon=True)
        th.start()
        try:
            with progress.clock(duration + 2.0, f"[soak] {minutes:g} min on {bus}"):
                rc = run.wait()
        except KeyboardInterrupt:
            run.terminate()
            run.wait()
            raise
        finally:
            stop.set()
            th.join()
    if rc != 0:
        raise SoakError(f"the live run failed (exit {rc}): "
                        f"{(out / 'soak-run.txt').read_text()[-600:].strip()}", rc)
    from marvtools import bench

    timing = bench.live_timing(out)
    ctl = controller_missed((out / "controller.txt").read_text(errors="replace"))
    res = json.loads((out / "result.json").read_text())
    report = {
        "minutes": minutes, "bus": bus, "scenario": str(scenario),
        "frames": {"wheel_cmd_at_drive": {**timing["frames_lost"],
                                          "accepted": timing["commands_accepted"]},
                   "missed_at_controller": ctl},
        "memory": memory_summary(samples),
        "timing": {k: timing[k] for k in ("period_jitter_ms", "schedule_lateness_ms",
                                          "sensor_to_command_ms", "sensor_to_command_bus_ms")},
        "outcome": {"jackknife": res["jackknife"], "final_mode": res.get("final_mode"),
                    "sim_time_s": res["sim_time_s"], "log_note": res.get("log_note", "")},
        "load_avg": list(os.getloadavg()),
    }
    (out / "soak.json").write_text(json.dumps(report, indent=1) + "\n")
    return report


def format_report(r: dict[str, Any]) -> str:
    f = r["frames"]
    w = f["wheel_cmd_at_drive"]
    lines = [f"soak: {r['minutes']:g} min on {r['bus']}: sim time {r['outcome']['sim_time_s']:.1f} s, "
             f"jackknife {'yes' if r['outcome']['jackknife'] else 'no'}, "
             f"final mode {r['outcome']['final_mode']}",
             f"  frames: WHEEL_CMD accepted {w.get('accepted')}, missed {w.get('missed', 0)}, "
             f"rejected " + ", ".join(f"{k} {v}" for k, v in w.items()
                                      if k not in ("accepted", "missed")) +
             "; at the controller missed " +
             ", ".join(f"{k} {v}" for k, v in f["missed_at_controller"].items())]
    for prog, m in r["memory"].items():
        lines.append(f"  memory {prog}: RSS {m['rss_after_warmup_kib']} KiB after the first minute -> "
                     f"{m['rss_end_kib']} KiB at the end (growth {m['growth_after_warmup_kib']:+d} "
                     f"KiB, slope {m['slope_kib_per_hour']:+.1f} KiB/h, peak {m['rss_peak_kib']} "
                     f"KiB, {m['samples']} samples)")
    t = r["timing"]
    lines.append(f"  timing: period jitter p50/p99/max {t['period_jitter_ms']['p50']}/"
                 f"{t['period_jitter_ms']['p99']}/{t['period_jitter_ms']['max']} ms; sensor to "
                 f"command p50/p99 {t['sensor_to_command_ms']['p50']}/"
                 f"{t['sensor_to_command_ms']['p99']} ms (bus stamps "
                 f"{t['sensor_to_command_bus_ms']['p50']}/{t['sensor_to_command_bus_ms']['p99']}"
                 f" ms); schedule lateness p99 {t['schedule_lateness_ms']['p99']} ms")
    return "\n".join(lines)


def main(args: argparse.Namespace) -> int:
    out = Path(args.out).resolve() if args.out else OUT / "soak"
    try:
        report = run_soak(args.minutes, args.bus, str(Path(args.scenario).resolve()), out,
                          sample_s=args.sample_s)
    except SoakError as exc:
        print(f"tools/marv soak: error: {exc}", file=sys.stderr)
        return exc.code if exc.code in (1, 2) else 1
    print(format_report(report))
    print(f"[soak] {out / 'soak.json'}")
    return 0
