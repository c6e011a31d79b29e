"""`tools/marv bench`: performance figures, printed and written as JSON. Figures, not tests.

- batch: real-time factor of the paper's lemniscate at 1 kHz RK4 on one core, and the
  controller step's median/p99 cost on this host (the C program marv_bench, release build);
- sweep: wall time of a seeded 1,000-case, 60-s sweep under both methods on all cores, and the
  peak resident memory of one worker process;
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
}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", metavar="OUT", help="also write the figures here")
    p.add_argument("--cases", type=int, default=1000, metavar="N",
                   help="cases of the sweep benchmark (default 1000)")
    p.add_argument("--no-sweep", action="store_true", help="skip the sweep benchmark")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="sweep workers (default: all cores)")


def bench_batch() -> dict[str, Any]:
    from marvtools import setup_env

    setup_env.build("release")
    exe = build_dir("release") / "sim_host" / "marv_bench"
    r = subprocess.run([str(exe), str(ROOT / "scenarios" / "bench_lemniscate.json")],
                       capture_output=True, text=True, check=True)
    return json.loads(r.stdout)


def worker_maxrss_kib(cases_file: str) -> int:
    """Peak resident memory of one sweep worker process (`marv_sim batch` on one case of the
    sweep's file), as the process itself reads it (VmHWM) just before it exits."""
    from marvtools import simrun

    r = subprocess.run([str(simrun.sim_binary()), "batch", cases_file, "--index", "0",
                        "--jsonl", "--memory"], capture_output=True, text=True, check=True)
    return int(json.loads(r.stderr.strip().splitlines()[-1])["vm_hwm_kib"])


def bench_sweep(n: int, workers: int | None) -> dict[str, Any]:
    from marvtools import simrun

    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / "cases.json"
        f.write_text(json.dumps(simrun.random_cases(n, seed=2026, duration=60.0)))
        t0 = time.monotonic()
        res = simrun.run_sweep(str(f), ["fixed", "paper"], workers=workers)
        wall = time.monotonic() - t0
        maxrss = worker_maxrss_kib(str(f))
    return {
        "sweep_cases": n,
        "sweep_runs": len(res),
        "sweep_workers": workers or os.cpu_count(),
        "sweep_wall_s": round(wall, 2),
        "worker_maxrss_mib": round(maxrss / 1024.0, 2),
        "summary": simrun.summarise(res),
    }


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


def main(args: argparse.Namespace) -> int:
    figures: dict[str, Any] = {"host": os.uname().nodename, "cores": os.cpu_count(), "goals": GOALS}
    print("[bench] batch speed and controller step cost (release build) ...")
    figures["batch"] = bench_batch()
    b = figures["batch"]
    print(f"  batch: {b['scenario']} {b['sim_time_s']:.0f} s simulated in {b['batch_wall_s_median'] * 1e3:.1f} ms "
          f"-> {b['realtime_factor']:.0f}x real time (goal >= 2000x) at RK4 dt {b['rk4_dt_s']} s")
    print(f"  controller step: median {b['step_ns_median']:.0f} ns, p99 {b['step_ns_p99']:.0f} ns")
    if not args.no_sweep:
        print(f"[bench] sweep of {args.cases} random 60-s cases x 2 methods ...")
        figures["sweep"] = bench_sweep(args.cases, args.workers)
        s = figures["sweep"]
        print(f"  sweep: {s['sweep_runs']} runs on {s['sweep_workers']} workers in {s['sweep_wall_s']} s "
              f"(goal <= 60 s for 1000 cases); peak memory per worker {s['worker_maxrss_mib']} MiB "
              f"(goal <= 20 MiB)")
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
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(figures, indent=1) + "\n")
        print(f"[bench] wrote {args.json}")
    return 0
