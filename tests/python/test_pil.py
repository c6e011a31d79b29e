"""Processor in the loop: the Cortex-M firmware marv_fw (built with the scenario's mission)
runs in qemu-system-arm with its UART on a pty, and marv_sim live plays the robot on the other
end of that serial line (SLCAN). `tools/marv run --controller qemu-m4` does it all; the result
must match batch mode within the live tolerances (same jackknife outcome, max |gamma| within
3 deg, final cross-track within 5 cm), with the same result JSON and LCM log as a run with the
Linux controller. Real time: 30 s of run plus the firmware build (once)."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from marvtools import ROOT, build_dir, simrun

SIM = build_dir() / "sim_host" / "marv_sim"
HAVE_TOOLS = all(shutil.which(t) for t in ("arm-none-eabi-gcc", "qemu-system-arm"))
pytestmark = [
    pytest.mark.skipif(not SIM.exists(), reason="marv_sim not built"),
    pytest.mark.skipif(not HAVE_TOOLS, reason="arm-none-eabi-gcc or qemu-system-arm missing "
                                              "(Debian: gcc-arm-none-eabi, qemu-system-arm)"),
]


def private_lcm_url() -> str:
    return f"udpm://239.255.76.67:{7500 + os.getpid() % 200}?ttl=0"


def marv_run(*args: str, timeout: float = 400) -> subprocess.CompletedProcess[str]:
    """`tools/marv run ...` in its own process group: on a timeout the whole group (the driver,
    qemu, marv_sim, lcm-logger) is killed, so no run outlives the test."""
    env = dict(os.environ, MARV_NO_SETUP="1", PYTHONPATH=str(ROOT / "tools"))
    p = subprocess.Popen([sys.executable, "-m", "marvtools", "run", *args],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                         cwd=ROOT, start_new_session=True)
    try:
        out, err = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        kill_tree(p.pid)
        out, err = p.communicate()
        pytest.fail(f"tools/marv run did not end within {timeout} s: {out[-500:]} {err[-500:]}")
    return subprocess.CompletedProcess(p.args, p.returncode, out, err)


def kill_tree(pid: int) -> None:
    """The driver's group, then every process it started in a session of its own."""
    import signal

    children = subprocess.run(["pgrep", "-P", str(pid)], capture_output=True, text=True).stdout
    for child in children.split():
        kill_tree(int(child))
    for sig_target in (lambda: os.killpg(pid, signal.SIGKILL), lambda: os.kill(pid, signal.SIGKILL)):
        try:
            sig_target()
        except (ProcessLookupError, PermissionError):
            pass


def read_channels(path: Path) -> dict[str, int]:
    import lcm

    counts: dict[str, int] = {}
    for ev in lcm.EventLog(str(path), "r"):
        counts[ev.channel] = counts.get(ev.channel, 0) + 1
    return counts


def pil(tmp_path: Path, controller: str, duration: float) -> tuple[dict, dict]:
    scen = json.loads((ROOT / "scenarios" / "paper_a_perp.json").read_text())
    scen["duration_s"] = duration
    # on a bus the controller gets encoder counts (the simulator turns ideal into encoders):
    # the batch run it is compared with gets them too
    scen["sensors"] = "encoders"
    path = tmp_path / "paper_a_perp.json"
    path.write_text(json.dumps(scen))
    r = marv_run(str(path), "--controller", controller, "--out", str(tmp_path / "run"),
                 "--lcm", private_lcm_url())
    assert r.returncode == 0, r.stdout + r.stderr
    assert "paper_a_perp [paper]:" in r.stdout
    live = json.loads((tmp_path / "run" / "result.json").read_text())
    # the log ends on a whole event (the logger stopped cleanly): no repair
    assert "log_note" not in live and "[run] note" not in r.stderr, r.stderr
    batch = simrun.run_case(str(path), 0, None)
    return live, batch


def latency_ms(log: Path) -> dict[str, float]:
    """Sensor frame sent -> the next WHEEL_CMD received, at the simulator (MARV_CAN stamps):
    what the serial line and the firmware added to the loop."""
    import lcm

    from marvtools import lcmtypes

    marv = lcmtypes.import_types()
    last, lat = None, []
    for ev in lcm.EventLog(str(log), "r"):
        if ev.channel != "MARV_CAN":
            continue
        m = marv.can_frame_t.decode(ev.data)
        if not m.rx and m.id in (0x110, 0x120):
            last = m.utime
        elif m.rx and m.id == 0x100 and last is not None:
            lat.append((m.utime - last) / 1000.0)
    lat.sort()
    if not lat:
        return {"n": 0}
    return {"n": len(lat), "p50": lat[len(lat) // 2], "p99": lat[int(len(lat) * 0.99)],
            "max": lat[-1]}


def check_matches_batch(live: dict, batch: dict, duration: float,
                        gamma_tol_deg: float = 3.0) -> None:
    lat = latency_ms(Path(live["log"]))
    why = f"live {live} batch {batch}; sensor-to-command latency {lat}"
    for key in simrun.RESULT_KEYS:
        assert key in live
    assert live["jackknife"] == batch["jackknife"], why
    for g_live, g_batch in zip(live["max_abs_gamma_deg"], batch["max_abs_gamma_deg"]):
        assert abs(g_live - g_batch) <= gamma_tol_deg, why
    assert abs(live["final_cross_track_m"] - batch["final_cross_track_m"]) <= 0.05, why
    assert live["sim_time_s"] == pytest.approx(duration, abs=0.05)
    # the firmware's clock keeps real time: one control step per 100 ms of the simulator's
    # (the host's) clock, within the start and the end (a clock that lost ticks under a loaded
    # host made 257 steps in 30 s)
    assert abs(live["control_steps"] - round(duration * 10)) <= 3, why
    print(f"max|gamma| live {live['max_abs_gamma_deg']} batch {batch['max_abs_gamma_deg']}; "
          f"final cross-track live {live['final_cross_track_m']:.4f} batch "
          f"{batch['final_cross_track_m']:.4f} m; sensor-to-command {lat}")


def test_pil_cortex_m4_paper_a_perp_matches_batch(tmp_path: Path) -> None:
    live, batch = pil(tmp_path, "qemu-m4", 30.0)
    check_matches_batch(live, batch, 30.0)
    assert live["controller"] == "qemu-m4"
    # the drive took every command, none lost or rejected on the serial line
    stats = live["bus_stats"]["wheel_cmd"]
    assert stats["accepted"] >= 290                    # 10 Hz for 30 s
    assert stats["bad_crc"] == stats["bad_len"] == stats["stale"] == stats["repeated"] == 0
    # the firmware's own figures (its last report, at most 5 s before the end of the run): it
    # stepped at 10 Hz on every sensor pair, no frame lost or damaged on the line
    fw = live["firmware"]
    assert fw["board"] == "mps2-an386" and fw["steps"] >= 240, fw
    assert fw["core"] == "float", fw
    assert fw["odom_bad_crc"] == fw["hitch_bad_crc"] == fw["rx_overruns"] == 0, fw
    assert fw["odom_missed"] == fw["hitch_missed"] == 0, fw
    assert fw["faults"] == 0 and fw["skipped_periods"] == 0, fw
    assert live["controller_stopped"] == "by the driver at the end of the run"
    # the LCM log holds the run as a Linux-controller run's does
    counts = read_channels(Path(live["log"]))
    assert counts.get("MARV_STATE", 0) >= 50 * 29
    assert counts.get("MARV_WHEEL_CMD", 0) >= 290
    assert counts.get("MARV_CTRL_STATUS", 0) >= 290


def test_pil_cortex_m0_keeps_real_time(tmp_path: Path) -> None:
    """The M0+ image (the fixed-point core, issue 13: ~78k instructions a step) under qemu: it
    keeps the 10 Hz schedule (no period skipped, a command every step, the loop delay bounded)
    and gives the batch outcome. Its step takes 0.5-16 ms of host time under qemu (16 measured
    on a loaded machine with the soft-float image), a longer loop delay than the M4F's, hence
    5 deg on max |gamma| (measured: 0.1 to 3.1 deg)."""
    live, batch = pil(tmp_path, "qemu-m0", 20.0)
    check_matches_batch(live, batch, 20.0, gamma_tol_deg=5.0)
    assert live["firmware"]["core"] == "fixed", live["firmware"]
    assert live["bus_stats"]["wheel_cmd"]["accepted"] >= 190
    lat = latency_ms(Path(live["log"]))
    assert lat["n"] >= 190 and lat["max"] < 50.0, lat
    fw = live["firmware"]
    why = json.dumps(fw, sort_keys=True)  # the whole report (pytest shortens a dict)
    assert fw["board"] == "microbit" and fw["steps"] >= 140, why
    assert fw["skipped_periods"] == 0 and fw["faults"] == 0, why
    assert fw["odom_missed"] == 0 and fw["hitch_missed"] == 0 and fw["rx_overruns"] == 0, why


def test_pil_rejects_other_buses(tmp_path: Path) -> None:
    r = marv_run(str(ROOT / "scenarios" / "paper_a_perp.json"), "--controller", "qemu-m4",
                 "--bus", "vcan0", "--out", str(tmp_path / "x"), timeout=60)
    assert r.returncode == 2
    assert "--bus must be auto or pty" in r.stderr
