"""Live closed loop over a real transport on this host: SLCAN on a pseudo-terminal pair (no CAN
in the kernel needed). marv_sim live and marv_controller are separate processes that talk only
over the line; lcm-logger records the run. Checks: the outcome matches batch mode for the same
scenario (same jackknife flag, max |gamma| within 3 deg, final cross-track within 5 cm); killing
marv_controller makes the drive stop within 300 ms; the log is readable by the plot tools.
These run in real time (about 30 s in all)."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from marvtools import ROOT, build_dir, simrun

SIM = build_dir() / "sim_host" / "marv_sim"
CTL = build_dir() / "firmware" / "port" / "linux" / "marv_controller"
pytestmark = pytest.mark.skipif(not (SIM.exists() and CTL.exists()),
                                reason="marv_sim / marv_controller not built")

# the chain backs round the circle r = 3 m from a start 0.3 m outside it (a turn-in manoeuvre)
CIRCLE = {
    "name": "live_circle", "path": {"type": "circle", "r_m": 3.0}, "speed_mps": -0.35,
    "duration_s": 12, "method": "paper", "sensors": "encoders",
    "initial": {"x_m": 3.3, "y_m": 0.0, "heading_deg": 90.0, "gamma1_deg": 0.0, "gamma2_deg": 0.0},
}


def private_lcm_url() -> str:
    """A multicast port of this test process alone, so that no other run's traffic mixes in."""
    return f"udpm://239.255.76.67:{7700 + os.getpid() % 200}?ttl=0"


def marv_run(*args: str, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, MARV_NO_SETUP="1", PYTHONPATH=str(ROOT / "tools"))
    return subprocess.run([sys.executable, "-m", "marvtools", "run", *args], capture_output=True,
                          text=True, env=env, cwd=ROOT, timeout=timeout)


def read_log(path: Path) -> dict[str, list]:
    import lcm

    from marvtools import lcmtypes

    marv = lcmtypes.import_types()
    types = {"MARV_STATE": marv.state_t, "MARV_WHEEL_CMD": marv.wheel_cmd_t}
    out: dict[str, list] = {k: [] for k in types}
    for ev in lcm.EventLog(str(path), "r"):
        if ev.channel in types:
            out[ev.channel].append((ev.timestamp, types[ev.channel].decode(ev.data)))
    return out


def live_pair(scen: Path, *sim_args: str) -> tuple[int, str, str]:
    """marv_sim live (with sim_args) and marv_controller on a pty pair, the controller stopped
    when the simulator says the run is over: (simulator exit code, its stderr, the
    controller's output)."""
    sim = subprocess.Popen([str(SIM), "live", str(scen), "--bus", "pty", *sim_args],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    ctl = None
    try:
        assert sim.stdout is not None
        pty = sim.stdout.readline().split()[1]
        ctl = subprocess.Popen([str(CTL), "--serial", pty, "--scenario", str(scen)],
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        for line in sim.stdout:
            if line.startswith("marv_sim: run over"):
                ctl.send_signal(signal.SIGTERM)
        _, err = sim.communicate(timeout=60)
        ctl_out, _ = ctl.communicate(timeout=10)
    finally:
        for p in (ctl, sim):
            if p is not None and p.poll() is None:
                p.kill()
                p.wait()
    return sim.returncode, err, ctl_out


def test_live_over_pty_matches_batch(tmp_path: Path) -> None:
    scen = tmp_path / "circle.json"
    scen.write_text(json.dumps(CIRCLE))
    r = marv_run(str(scen), "--bus", "pty", "--out", str(tmp_path / "run"), "--lcm",
                 private_lcm_url())
    assert r.returncode == 0, r.stderr + r.stdout
    assert "live_circle [paper]: no jackknife" in r.stdout
    live = json.loads((tmp_path / "run" / "result.json").read_text())
    batch = simrun.run_case(str(scen), 0, None)
    for key in simrun.RESULT_KEYS:
        assert key in live
    assert live["jackknife"] == batch["jackknife"]
    for g_live, g_batch in zip(live["max_abs_gamma_deg"], batch["max_abs_gamma_deg"]):
        assert abs(g_live - g_batch) <= 3.0, (live, batch)
    assert abs(live["final_cross_track_m"] - batch["final_cross_track_m"]) <= 0.05
    assert live["sim_time_s"] == pytest.approx(12.0, abs=0.05)
    stats = live["bus_stats"]["wheel_cmd"]
    assert stats["accepted"] >= 115                    # 10 Hz for 12 s
    assert stats["bad_crc"] == stats["bad_len"] == stats["stale"] == stats["repeated"] == 0
    assert stats["missed"] == 0                        # no command lost on the line
    ctl_out = (tmp_path / "run" / "controller.txt").read_text()
    assert "WHEEL_ODOM" in ctl_out and ctl_out.count(", 0 missed") == 2, ctl_out
    # 1 resync per stream: the first frame (the node's checkers keep one receive clock from
    # init on; the start of the control clock does not restart them); a second one only where
    # the machine stalled a process for more than the 100-ms receiver timeout (seen once on a
    # fresh machine at load 5-10), never a missed frame
    import re

    resyncs = [int(n) for n in re.findall(r", 0 missed, (\d+) resyncs", ctl_out)]
    assert len(resyncs) == 2 and all(1 <= n <= 2 for n in resyncs), ctl_out
    assert live["controller_exit"] == 0                # stopped by SIGTERM, commanded a stop
    # the logger was stopped between events: its log ends whole, no repair was needed
    assert "log_note" not in live and "[run] note" not in r.stderr, r.stderr
    from marvtools import logread

    logread.read_log(tmp_path / "run" / "run.lcmlog", strict=True)
    # the log holds the whole run and the plotting tools read it
    log = read_log(tmp_path / "run" / "run.lcmlog")
    assert len(log["MARV_STATE"]) >= 50 * 11           # >= 50 Hz
    assert len(log["MARV_WHEEL_CMD"]) >= 115
    from marvtools import plot

    figs = plot.plot_log(tmp_path / "run" / "run.lcmlog", tmp_path / "fig")
    assert len(figs) == 5


def test_killing_the_controller_stops_the_drive_within_300_ms(tmp_path: Path) -> None:
    from marvtools.liverun import _lcm_logger

    logger = _lcm_logger()       # the program itself: it stops cleanly on SIGINT (the .venv
    # wrapper's subprocess.call would kill it, and take longer than the wait below on a
    # loaded machine: seen on a fresh machine)
    scen = tmp_path / "circle.json"
    scen.write_text(json.dumps({**CIRCLE, "duration_s": 6}))
    url = private_lcm_url()
    log = tmp_path / "kill.lcmlog"
    lg = subprocess.Popen([str(logger), "-f", "-l", url, str(log)], stdout=subprocess.DEVNULL,
                          stderr=subprocess.DEVNULL)
    time.sleep(0.3)
    sim = subprocess.Popen([str(SIM), "live", str(scen), "--bus", "pty", "--lcm", url],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert sim.stdout is not None
        pty = sim.stdout.readline().split()[1]
        ctl = subprocess.Popen([str(CTL), "--serial", pty, "--scenario", str(scen)],
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(3.0)
        ctl.send_signal(signal.SIGKILL)              # no chance to command a stop
        ctl.wait()
        out, err = sim.communicate(timeout=30)
        assert sim.returncode == 0, err
        assert "closed by the peer" in err
    finally:
        for p in (sim,):
            if p.poll() is None:
                p.kill()
        time.sleep(0.3)
        lg.send_signal(signal.SIGINT)
        lg.wait(timeout=20)
    data = read_log(log)
    t_last_cmd = data["MARV_WHEEL_CMD"][-1][0]
    moving_before = [s for t, s in data["MARV_STATE"] if t < t_last_cmd]
    assert any(abs(s.u_drive_mps) > 0.05 for s in moving_before)
    stopped = [t for t, s in data["MARV_STATE"]
               if t > t_last_cmd and s.u_drive_mps == 0.0 and s.w_drive_rps == 0.0]
    assert stopped, "the drive never stopped"
    delay_ms = (stopped[0] - t_last_cmd) / 1000.0
    # 300 ms watchdog; MARV_STATE is sampled every 20 ms
    assert delay_ms <= 300.0 + 25.0, delay_ms
    # and it stays stopped
    assert all(s.u_drive_mps == 0.0 for t, s in data["MARV_STATE"] if t > stopped[0])


def test_run_reports_a_missing_interface(tmp_path: Path) -> None:
    r = marv_run(str(ROOT / "scenarios" / "paper_a_perp.json"), "--bus", "nosuchcan0",
                 "--out", str(tmp_path))
    assert r.returncode == 2 and "no such network interface" in r.stderr


def test_run_rejects_a_broken_scenario(tmp_path: Path) -> None:
    f = tmp_path / "bad.json"
    f.write_text('{"name": "x"}')
    r = marv_run(str(f), "--bus", "pty", "--out", str(tmp_path / "o"))
    assert r.returncode == 2, r.stdout + r.stderr
    assert "scenario error" in r.stderr and "Traceback" not in r.stderr


def _vmlck_kb(pid: int) -> int:
    for ln in Path(f"/proc/{pid}/status").read_text().splitlines():
        if ln.startswith("VmLck:"):
            return int(ln.split()[1])
    return -1


def test_rt_priority_makes_both_programs_real_time_tasks(tmp_path: Path) -> None:
    """--rt-priority N: while the loop runs, both processes are SCHED_FIFO at N with their
    memory locked (the kernel's own view: sched_getscheduler, /proc/PID/status VmLck)."""
    import resource

    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    except PermissionError:
        pytest.skip("this user may not use SCHED_FIFO (not root, no CAP_SYS_NICE)")
    soft, _ = resource.getrlimit(resource.RLIMIT_MEMLOCK)
    cap_eff = next((int(ln.split()[1], 16) for ln in
                    Path("/proc/self/status").read_text().splitlines()
                    if ln.startswith("CapEff:")), 0)
    if soft != resource.RLIM_INFINITY and not cap_eff & (1 << 14):       # CAP_IPC_LOCK
        pytest.skip(f"locked-memory limit {soft} B and no CAP_IPC_LOCK: mlockall would fail")
    scen = tmp_path / "circle.json"
    scen.write_text(json.dumps({**CIRCLE, "duration_s": 3}))
    sim = subprocess.Popen([str(SIM), "live", str(scen), "--bus", "pty", "--lcm", "memq://",
                            "--rt-priority", "12"], stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True)
    ctl = None
    try:
        assert sim.stdout is not None
        pty = sim.stdout.readline().split()[1]
        ctl = subprocess.Popen([str(CTL), "--serial", pty, "--scenario", str(scen),
                                "--rt-priority", "11"], stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True)
        time.sleep(1.5)
        assert ctl.poll() is None and sim.poll() is None
        for p, prio in ((sim, 12), (ctl, 11)):
            assert os.sched_getscheduler(p.pid) == os.SCHED_FIFO
            assert os.sched_getparam(p.pid).sched_priority == prio
            assert _vmlck_kb(p.pid) > 100, _vmlck_kb(p.pid)   # its pages are locked
        _, err = sim.communicate(timeout=30)
        assert sim.returncode == 0, err
        assert "running as SCHED_FIFO priority 12, memory locked" in err
    finally:
        for p in (ctl, sim):
            if p is not None and p.poll() is None:
                p.kill()
                p.wait()
    ctl_out = ctl.stdout.read() if ctl.stdout else ""
    assert "running as SCHED_FIFO priority 11, memory locked" in ctl_out


def test_rt_priority_refused_is_a_clear_error(tmp_path: Path) -> None:
    scen = ROOT / "scenarios" / "paper_a_perp.json"
    for prog, args in ((CTL, ["--serial", "/dev/null", "--scenario", str(scen)]),
                       (SIM, ["live", str(scen), "--bus", "pty"])):
        r = subprocess.run([str(prog), *args, "--rt-priority", "0"], capture_output=True,
                           text=True, timeout=30)
        assert r.returncode == 2 and "--rt-priority: an integer 1..99" in r.stderr, r.stderr
        if os.geteuid() != 0:
            continue
        # without the privilege (as nobody): the reason and what would permit it, exit 1
        try:
            r = subprocess.run([str(prog), *args, "--rt-priority", "20"], capture_output=True,
                               text=True, timeout=30, user=65534, group=65534, extra_groups=[])
        except PermissionError:
            continue        # this checkout is not readable by nobody (e.g. under /root)
        if r.returncode == 2 and "ermission denied" in r.stderr:
            continue        # nor is its scenario file
        assert r.returncode == 1, r.stdout + r.stderr
        assert "cannot switch to SCHED_FIFO (priority 20): Operation not permitted" in r.stderr
        assert "CAP_SYS_NICE" in r.stderr and "Traceback" not in r.stderr
    r = subprocess.run([str(SIM), "batch", str(scen), "--rt-priority", "5"],
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and "live-mode options" in r.stderr


def test_bursts_of_late_sensor_frames_do_not_trip_the_controller(tmp_path: Path) -> None:
    """Fault injection: every second the simulator holds its sensor frames back for 60 ms and
    then sends them in one burst (a stalled drive or USB adapter). A regression test of the
    whole live path under bursts: no fault, no frame lost, the batch outcome. (How much a
    burst would disturb processing-time stamps depends on where it falls against the
    control deadlines, so the stamping itself is checked deterministically by
    tests/unit/test_controller.c and test_protocol.c.)"""
    scen = tmp_path / "circle.json"
    scen.write_text(json.dumps(CIRCLE))
    res = tmp_path / "live.json"
    rc, err, ctl_out = live_pair(scen, "--lcm", "memq://", "--json", str(res), "--stats",
                                 "--sensor-stall", "1000:60")
    assert rc == 0, err
    stats = json.loads([ln for ln in err.splitlines() if ln.startswith("{")][-1])
    assert stats["sensor_stalls"]["stalls"] >= 10 and stats["sensor_stalls"]["frames_held"] >= 40
    assert "faults" not in ctl_out, ctl_out             # never stopped by the supervisor
    assert ctl_out.count(", 0 missed, 1 resyncs") == 2, ctl_out   # and no frame lost
    live = json.loads(res.read_text())
    batch = simrun.run_case(str(scen), 0, None)
    assert live["jackknife"] == batch["jackknife"] is False
    assert live["final_mode"] == "following", live
    for g_live, g_batch in zip(live["max_abs_gamma_deg"], batch["max_abs_gamma_deg"]):
        assert abs(g_live - g_batch) <= 3.0, (live, batch)
    assert abs(live["final_cross_track_m"] - batch["final_cross_track_m"]) <= 0.05


def test_a_paused_simulator_catches_up_with_correct_samples(tmp_path: Path) -> None:
    """Fault injection: every second the simulator process stops for 150 ms (as a guest or a
    drive that is not scheduled). Catching up, it must send each 20-ms sensor frame with the
    sample of its own instant (late, in a burst), not several samples of one 5-ms plant tick
    under consecutive counters; and the controller must get through it without a fault."""
    import lcm

    from marvtools import lcmtypes

    marv = lcmtypes.import_types()
    scen = tmp_path / "circle.json"
    scen.write_text(json.dumps(CIRCLE))
    log, res = tmp_path / "pause.lcmlog", tmp_path / "live.json"
    rc, err, ctl_out = live_pair(scen, "--lcm", f"file://{log}?mode=w", "--json", str(res),
                                 "--stats", "--pause", "1000:150")
    assert rc == 0, err
    assert json.loads([ln for ln in err.splitlines() if ln.startswith("{")][-1])["pauses"] >= 10
    sent = []
    for ev in lcm.EventLog(str(log), "r"):
        if ev.channel == "MARV_CAN":
            f = marv.can_frame_t.decode(ev.data)
            if f.id == 0x110 and not f.rx:
                sent.append((f.utime, int.from_bytes(bytes(f.data)[0:3], "little")))
    steps = [((b[0] - a[0]) / 1000.0, abs((b[1] - a[1] + 2**23) % 2**24 - 2**23))
             for a, b in zip(sent, sent[1:])]
    normal = sorted(d for gap, d in steps if 15.0 < gap < 25.0)
    burst = [d for gap, d in steps if gap < 2.0]
    ref = normal[len(normal) // 2]                   # ticks per 20 ms at the usual speed
    assert len(burst) >= 40, len(burst)              # 12 pauses x ~6 frames caught up
    assert all(0.5 * ref < d < 1.5 * ref for d in burst), (ref, burst)
    assert "faults" not in ctl_out, ctl_out
    live = json.loads(res.read_text())
    batch = simrun.run_case(str(scen), 0, None)
    assert live["final_mode"] == "following" and live["jackknife"] is False
    for g_live, g_batch in zip(live["max_abs_gamma_deg"], batch["max_abs_gamma_deg"]):
        assert abs(g_live - g_batch) <= 3.0, (live, batch)


def _write_log(path: Path, n: int) -> None:
    import lcm

    log = lcm.EventLog(str(path), "w", overwrite=True)
    for i in range(n):
        log.write_event(1000 + i, "MARV_X", bytes([i % 256]) * 40)
    log.close()


def test_a_log_cut_in_the_middle_of_its_last_event_is_repaired(tmp_path: Path) -> None:
    """A logger stopped in the middle of a write leaves a partial event at the end: run cuts
    it off (and says so); a whole log, or one damaged before its end, is left as it is."""
    import lcm

    from marvtools import liverun

    log = tmp_path / "cut.lcmlog"
    _write_log(log, 50)
    whole = log.read_bytes()
    assert liverun.repair_log_tail(log) == "" and log.read_bytes() == whole
    for cut in (17, 40):                    # inside the next event's header, inside its data
        _write_log(log, 51)
        data = log.read_bytes()
        event = (len(data) - len(whole))
        log.write_bytes(data[:len(whole) + min(cut, event - 1)])
        note = liverun.repair_log_tail(log)
        assert "incomplete event" in note and "50 events kept" in note, note
        assert log.read_bytes() == whole
        assert sum(1 for _ in lcm.EventLog(str(log), "r")) == 50
    bad = bytearray(whole)
    bad[25 * (len(whole) // 50)] ^= 0xFF    # the sync word of event 26: damage in the middle,
    # not a logger stopped mid-write, so not ours to cut
    log.write_bytes(bytes(bad))
    liverun.repair_log_tail(log)
    assert len(log.read_bytes()) == len(whole)


def test_the_demo_report_stage_says_which_log_is_damaged(tmp_path: Path) -> None:
    from marvtools import demo

    logs = tmp_path / "paper" / "logs"
    logs.mkdir(parents=True)
    _write_log(logs / "broken.lcmlog", 5)
    data = (logs / "broken.lcmlog").read_bytes()
    (logs / "broken.lcmlog").write_bytes(data[:-10])
    ctx = demo.Context(out=tmp_path, build=build_dir())
    with pytest.raises(demo.StageFailed, match="broken.lcmlog: truncated or corrupt log"):
        demo.stage_report(ctx)


def test_simulator_gives_up_without_a_controller(tmp_path: Path) -> None:
    """No controller on the line: marv_sim live waits for the first command for 10 s (its run
    clock starts with it), then says so and fails instead of waiting for ever."""
    scen = tmp_path / "circle.json"
    scen.write_text(json.dumps(CIRCLE))
    t0 = time.monotonic()
    r = subprocess.run([str(SIM), "live", str(scen), "--bus", "pty", "--lcm", "memq://"],
                       capture_output=True, text=True, timeout=60)
    waited = time.monotonic() - t0
    assert r.returncode == 1, r.stderr
    assert "no valid WHEEL_CMD from the controller within 10 s" in r.stderr
    assert 9.5 <= waited <= 20.0, waited


@pytest.mark.parametrize("text, key", [
    ('{"name": "m", "path": {"type": "circle", "r_m": 3}, "speed_mps": -0.3, "duration_s": 5}',
     "initial"),                                                     # a required key missing
    ('{"name": "m", "path": {"type": "circle", "r_m": -3}, "speed_mps": -0.3, "duration_s": 5,'
     ' "initial": {"x_m": 3, "y_m": 0, "heading_deg": 90}}', "path.r_m"),
    ('{"name": "m", "path": {"type": "circle", "r_m": 3}, "speed_mps": "fast", "duration_s": 5,'
     ' "initial": {"x_m": 3, "y_m": 0, "heading_deg": 90}}', "speed_mps"),
    ('{"name": "m", "path": {"type": "circle", "r_m": 3}, "speed_mps": -0.3, "duration_s": 5,'
     ' "initial": {"x_m": 3, "y_m": 0, "heading_deg": 90}, "drive": "sideways"}', "drive"),
    ('{"name": "m", "colour": "red"}', "colour"),                    # an unknown key
    ('{"name": "m", "path": {"type": "circ', "1:"),                  # truncated JSON
    ("\x00\x01\x02binary\xff", "scenario error"),                    # not text at all
])
def test_controller_rejects_bad_missions(tmp_path: Path, text: str, key: str) -> None:
    """The robot's program names the bad key and exits 2 before it touches a bus."""
    f = tmp_path / "bad.json"
    f.write_bytes(text.encode("latin-1"))
    r = subprocess.run([str(CTL), "--serial", "/dev/null", "--scenario", str(f)],
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 2, r.stderr
    assert key in r.stderr and "scenario error" in r.stderr, r.stderr


def test_controller_takes_a_mission_file_and_checks_its_options(tmp_path: Path) -> None:
    """A mission file without any simulator key is enough for the robot's program (it gets as
    far as the serial line); a bad --method or a sync window that does not fit the period
    exits 2."""
    mission = ROOT / "scenarios" / "mission_polyline_reverse.json"
    r = subprocess.run([str(CTL), "--serial", str(tmp_path / "no-such-tty"), "--scenario",
                        str(mission)], capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and "no serial device" in r.stderr, r.stderr
    r = subprocess.run([str(CTL), "--serial", "/dev/null", "--scenario", str(mission),
                        "--method", "bogus"], capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and "unknown method 'bogus'" in r.stderr, r.stderr
    r = subprocess.run([str(CTL), "--serial", "/dev/null", "--scenario", str(mission),
                        "--sync-ms", "50", "--sync-lead-ms", "50"],
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and "shorter than the control period" in r.stderr, r.stderr
