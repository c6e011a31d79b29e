"""`tools/marv bench`: performance figures, printed and written as JSON. Figures, not tests.

- batch: real-time factor of the paper's lemniscate at 1 kHz RK4 on one core, and the
  controller step's median/p99 cost on this host (the C program marv_bench, release build);
- sweep: wall time of a seeded 1,000-case, 60-s sweep under fixed and paper on all cores, the
  peak resident memory of one worker process, and then the same cases under best alone; for
  each: the real-time factor per core (simulated seconds / (wall x workers));
- cross: the microcontroller budgets (flash, RAM, stack, instructions per step) when the
  Cortex-M tooling is present (tests/cross).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from marvtools import ROOT, build_dir

GOALS = {
    "realtime_factor": ">= 2000",
    "sweep_wall_s": "<= 60 (1000 cases x 60 s x 2 methods)",
    "worker_maxrss_mib": "<= 20",
    "sweep_realtime_per_core": ">= 2000 (issue 12: the batch sweep, every method)",
}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", metavar="OUT", help="also write the figures here")
    p.add_argument("--cases", type=int, default=1000, metavar="N",
                   help="cases of the sweep benchmark (default 1000)")
    p.add_argument("--no-sweep", action="store_true", help="skip the sweep benchmark")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="sweep workers (default: all cores)")
    p.add_argument("--live-duration", type=float, default=60.0, metavar="S",
                   help="length of the live timing runs (default 60 s)")
    p.add_argument("--live-bus", action="append", metavar="BUS",
                   help="buses for the live timing runs (default: a host CAN interface (vcan0) "
                        "where the kernel has SocketCAN, pty, and a guest's vcan0 when one can "
                        "be started; repeatable)")
    p.add_argument("--live-rt-priority", type=int, metavar="N",
                   default=50 if os.geteuid() == 0 else 0,
                   help="real-time priority of marv_sim and marv_controller in the live runs "
                        "(SCHED_FIFO; default 50 as root, else 0 = normal scheduling)")
    p.add_argument("--no-live", action="store_true", help="skip the live timing runs")


def bench_batch(method: str | None = None) -> dict[str, Any]:
    """marv_bench on scenarios/bench_lemniscate.json (its method, paper), or on a copy of it
    with another method."""
    import tempfile

    from marvtools import setup_env

    setup_env.build("release")
    exe = build_dir("release") / "sim_host" / "marv_bench"
    scen = ROOT / "scenarios" / "bench_lemniscate.json"
    with tempfile.TemporaryDirectory() as tmp:
        if method is not None:
            doc = json.loads(scen.read_text())
            doc["method"] = method
            scen = Path(tmp) / f"bench_lemniscate_{method}.json"
            scen.write_text(json.dumps(doc))
        r = subprocess.run([str(exe), str(scen)], capture_output=True, text=True, check=True)
    out = json.loads(r.stdout)
    out["method"] = method or "paper"
    return out


def worker_maxrss_kib(cases_file: str) -> int:
    """Peak resident memory of one sweep worker process (`marv_sim batch` on one case of the
    sweep's file), as the process itself reads it (VmHWM) just before it exits."""
    from marvtools import simrun

    r = subprocess.run([str(simrun.sim_binary()), "batch", cases_file, "--index", "0",
                        "--jsonl", "--memory"], capture_output=True, text=True, check=True)
    return int(json.loads(r.stderr.strip().splitlines()[-1])["vm_hwm_kib"])


def _sweep_figures(f: Path, methods: list[str], workers: int | None) -> dict[str, Any]:
    from marvtools import simrun

    n_workers = workers or os.cpu_count() or 1
    t0 = time.monotonic()
    res = simrun.run_sweep(str(f), methods, workers=workers, progress=False)
    wall = time.monotonic() - t0
    simulated = sum(float(r["sim_time_s"]) for r in res)
    return {
        "sweep_runs": len(res),
        "sweep_workers": n_workers,
        "sweep_wall_s": round(wall, 2),
        "sweep_sim_s": round(simulated, 1),
        "sweep_realtime_per_core": round(simulated / (wall * n_workers), 1) if wall > 0 else None,
        "summary": simrun.summarise(res),
    }


def bench_sweep(n: int, workers: int | None) -> dict[str, Any]:
    """The sweep figures: fixed + paper together (the old wall-time goal), then best alone."""
    from marvtools import simrun

    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / "cases.json"
        f.write_text(json.dumps(simrun.random_cases(n, seed=2026, duration=60.0)))
        out = {"sweep_cases": n, **_sweep_figures(f, ["fixed", "paper"], workers)}
        out["best"] = _sweep_figures(f, ["best"], workers)
        out["worker_maxrss_mib"] = round(worker_maxrss_kib(str(f)) / 1024.0, 2)
    return out


def _pct(xs: list[float], q: float) -> float:
    from marvtools.simrun import _percentile

    return round(_percentile(xs, q), 3)


def live_timing(out: Path) -> dict[str, Any]:
    """Control-period jitter and sensor-to-command latency of a live run (its folder).

    Period: the intervals between consecutive WHEEL_CMD frames as the simulator received them
    (bus time stamps: the kernel's on SocketCAN), against 100 ms. Schedule: the start of each
    control step against its absolute deadline (with the sensor-synchronised step, the default,
    this includes the wait for the next sensor frames, up to one 20-ms sensor period).
    Sensor-to-command: from the receive time stamp of the newest sensor frame the step used to
    the sending of its command; and, on the bus's own time stamps, to the simulator's receive
    time stamp of that command (the first WHEEL_CMD received at or after the send, within 50
    ms; on SocketCAN both ends are kernel stamps)."""
    import bisect

    import lcm

    from marvtools import lcmtypes

    marv = lcmtypes.import_types()
    utimes = []
    for ev in lcm.EventLog(str(out / "run.lcmlog"), "r"):
        if ev.channel == "MARV_WHEEL_CMD":
            utimes.append(marv.wheel_cmd_t.decode(ev.data).utime)
    periods = [abs((b - a) / 1000.0 - 100.0) for a, b in zip(utimes, utimes[1:])]
    rows = [list(map(int, ln.split())) for ln in (out / "timing.txt").read_text().splitlines()
            if ln.strip()]
    sched = [(r[1] - r[0]) / 1000.0 for r in rows]
    lat = [(r[2] - r[3]) / 1000.0 for r in rows if r[3] > 0]
    lat_bus = []
    rx = sorted(utimes)
    for r in rows:
        i = bisect.bisect_left(rx, r[2])
        if r[3] > 0 and i < len(rx) and rx[i] - r[2] <= 50000:
            lat_bus.append((rx[i] - r[3]) / 1000.0)
    res = json.loads((out / "result.json").read_text())
    return {
        "bus": res.get("bus"), "commands": len(utimes),
        "period_jitter_ms": {"p50": _pct(periods, 50), "p99": _pct(periods, 99),
                             "max": round(max(periods), 3) if periods else None},
        "schedule_lateness_ms": {"p50": _pct(sched, 50), "p99": _pct(sched, 99),
                                 "max": round(max(sched), 3) if sched else None},
        "sensor_to_command_ms": {"p50": _pct(lat, 50), "p99": _pct(lat, 99)},
        "sensor_to_command_bus_ms": {"p50": _pct(lat_bus, 50), "p99": _pct(lat_bus, 99),
                                     "n": len(lat_bus)},
        "frames_lost": {k: v for k, v in res.get("bus_stats", {}).get("wheel_cmd", {}).items()
                        if k != "accepted"},
        "commands_accepted": res.get("bus_stats", {}).get("wheel_cmd", {}).get("accepted"),
        "outcome": {k: res[k] for k in ("jackknife", "max_abs_gamma_deg", "final_mode")},
    }


NO_HOST_VCAN = ("no host vcan: this kernel has no SocketCAN (CONFIG_CAN), or vcan0 cannot be "
                "created (not root, no vcan module)")


def bench_live(duration: float, buses: list[str] | None, rt_priority: int = 0) -> dict[str, Any]:
    from marvtools import guest

    figures: dict[str, Any] = {}
    if not buses:
        buses = []
        from marvtools import liverun

        host = liverun.host_can_bus()
        if host is not None:
            buses.append(host)
        else:
            figures["host_vcan"] = {"error": NO_HOST_VCAN}
        buses.append("pty")
        backend, _ = guest.available()
        if backend is not None:
            buses.append(backend)
    for bus in buses:
        out = ROOT / "out" / "bench" / f"live_{bus}"
        rt = ["--rt-priority", str(rt_priority)] if rt_priority > 0 else []
        r = subprocess.run([sys.executable, "-m", "marvtools", "run",
                            str(ROOT / "scenarios" / "bench_lemniscate.json"), "--bus", bus,
                            "--duration", str(duration), "--out", str(out), *rt],
                           capture_output=True, text=True,
                           env=dict(os.environ, MARV_NO_SETUP="1",
                                    PYTHONPATH=str(ROOT / "tools")))
        if r.returncode != 0:
            figures[bus] = {"error": (r.stderr or r.stdout).strip()[-400:]}
            continue
        figures[bus] = live_timing(out)
        figures[bus]["rt_priority"] = rt_priority
    return figures


def bench_cross() -> dict[str, Any] | None:
    import shutil

    script = ROOT / "tools" / "bench_cross.py"
    if not script.exists() or shutil.which("arm-none-eabi-gcc") is None:
        return None
    r = subprocess.run([sys.executable, str(script), "--json"], capture_output=True, text=True)
    if r.returncode != 0:
        return {"error": (r.stderr or r.stdout).strip()[-500:]}
    try:
        return json.loads(r.stdout)
    except json.JSONDecodeError:
        return {"error": "budgets.py printed no JSON"}


def bench_firmware() -> dict[str, Any]:
    """The controller firmware's budgets per core (marvtools.firmware.budgets)."""
    import shutil

    from marvtools import firmware

    out: dict[str, Any] = {}
    if shutil.which("arm-none-eabi-gcc") is None or shutil.which("qemu-system-arm") is None:
        return {"all": {"error": "arm-none-eabi-gcc or qemu-system-arm missing"}}
    print("[bench] controller firmware marv_fw: sizes, node step under qemu -icount ...")
    for name, target in firmware.TARGETS.items():
        for method in (None, "best"):  # the mission's (paper), then best
            key = name if method is None else f"{name}-{method}"
            try:
                out[key] = firmware.budgets(target, method=method)
            except (firmware.FirmwareError, subprocess.SubprocessError) as e:
                out[key] = {"error": str(e)}
            if target.cpu.startswith("cortex-m0"):
                # the M0+ runs the fixed-point core; its float build next to it (issue 13)
                try:
                    out[f"{key}-float"] = firmware.budgets(target, method=method, fixed=False)
                except (firmware.FirmwareError, subprocess.SubprocessError) as e:
                    out[f"{key}-float"] = {"error": str(e)}
    return out


def main(args: argparse.Namespace) -> int:
    figures: dict[str, Any] = {"host": os.uname().nodename, "cores": os.cpu_count(), "goals": GOALS}
    print("[bench] batch speed and controller step cost (release build) ...")
    figures["batch"] = bench_batch()
    figures["batch_best"] = bench_batch("best")
    for b in (figures["batch"], figures["batch_best"]):
        print(f"  batch ({b['method']}): {b['scenario']} {b['sim_time_s']:.0f} s simulated in "
              f"{b['batch_wall_s_median'] * 1e3:.1f} ms -> {b['realtime_factor']:.0f}x real time "
              f"(goal >= 2000x) at RK4 dt {b['rk4_dt_s']} s")
    b = figures["batch"]
    print(f"  controller step: median {b['step_ns_median']:.0f} ns, p99 {b['step_ns_p99']:.0f} ns")
    if not args.no_sweep:
        print(f"[bench] sweep of {args.cases} random 60-s cases x 2 methods ...")
        figures["sweep"] = bench_sweep(args.cases, args.workers)
        s = figures["sweep"]
        print(f"  sweep: {s['sweep_runs']} runs on {s['sweep_workers']} workers in {s['sweep_wall_s']} s "
              f"(goal <= 60 s for 1000 cases); peak memory per worker {s['worker_maxrss_mib']} MiB "
              f"(goal <= 20 MiB)")
        sb = s["best"]
        print(f"  sweep real time per core: fixed+paper {s['sweep_realtime_per_core']}x, "
              f"best {sb['sweep_realtime_per_core']}x ({sb['sweep_runs']} runs in "
              f"{sb['sweep_wall_s']} s) (goal >= 2000x)")
    if not args.no_live:
        print(f"[bench] live timing: {args.live_duration:.0f}-s closed-loop runs on the bus ...")
        if not 0 <= args.live_rt_priority <= 99:
            print("tools/marv bench: --live-rt-priority: 0..99", file=sys.stderr)
            return 2
        rt = args.live_rt_priority
        print(f"  (marv_sim and marv_controller "
              f"{'as SCHED_FIFO priority ' + str(rt) if rt else 'at normal priority'})")
        figures["live"] = bench_live(args.live_duration, args.live_bus, rt)
        for bus, f in figures["live"].items():
            if "error" in f:
                print(f"  {bus}: {f['error']}")
                continue
            pj, sl, lt = f["period_jitter_ms"], f["schedule_lateness_ms"], f["sensor_to_command_ms"]
            print(f"  {bus} ({f['bus']}): {f['commands']} commands; period jitter vs 100 ms p50 "
                  f"{pj['p50']} p99 {pj['p99']} max {pj['max']} ms (goal p99 <= 1 ms on a host "
                  f"vcan); step lateness p50 {sl['p50']} p99 {sl['p99']} ms; sensor-to-command "
                  f"p50 {lt['p50']} p99 {lt['p99']} ms (goal p99 <= 2 ms), on bus stamps p50 "
                  f"{f['sensor_to_command_bus_ms']['p50']} p99 "
                  f"{f['sensor_to_command_bus_ms']['p99']} ms; rejected frames "
                  f"{f['frames_lost']}")
    cross = bench_cross()
    if cross is not None:
        figures["cross"] = cross
        for cpu, e in cross.get("cpus", {}).items():
            if "error" in e:
                print(f"  {cpu}: {e['error']}")
                continue
            st = e.get("stack", {}).get("marv_controller_step", {})
            print(f"  {cpu}: core flash {e.get('core_flash_bytes')} B (goal <= 24576), static RAM "
                  f"{e.get('core_static_ram_bytes')} B + controller state "
                  f"{e.get('controller_state_bytes')} B (goal <= 2048), worst stack "
                  f"{st.get('bytes')} B ({st.get('bytes_small_arguments')} B without libm's "
                  f"large-argument path; goal <= 1024), heap {e.get('heap', {}).get('heap_bytes')}, "
                  f"instructions/step median {e.get('insn_per_step_median')} max after the first "
                  f"{e.get('insn_per_step_max_after_first')} (goal <= 10000 on M4F), replay max rel "
                  f"diff {e.get('replay', {}).get('max_rel_outputs')}")
    figures["firmware"] = bench_firmware()
    for name, e in figures["firmware"].items():
        if "error" in e:
            print(f"  marv_fw {name}: {e['error']}")
            continue
        goal = " (goals on the M4F: flash <= 49152 B, RAM <= 8192 B with the stack, node step " \
               "<= 12000 instructions)" if name == "qemu-m4" else ""
        if name == "qemu-m4-best":
            goal = " (goal on the M4F: node step <= 20000 instructions with best)"
        print(f"  marv_fw {e['label']} method {e['method']}: flash {e['flash_bytes']} B, RAM {e['ram_bytes']} B "
              f"({e['static_ram_bytes']} static + {e['stack_reserved_bytes']} stack, "
              f"{e['stack_used_bytes']} used); node step (pair in, control step, frames out) "
              f"median {e['node_step_insn_p50']} mean {e['node_step_insn_mean']} p99 "
              f"{e['node_step_insn_p99']} max {e['node_step_insn_max']} instructions over "
              f"{e['steps']} steps (in {e['step_in_insn_mean']}, node {e['step_node_insn_mean']}, "
              f"out {e['step_out_insn_mean']}); whole period mean {e['period_insn_mean']}{goal}")
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(figures, indent=1) + "\n")
        print(f"[bench] wrote {args.json}")
    return 0
