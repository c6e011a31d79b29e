"""The fault matrix (issue 15, docs/faults.md): every fault injected in the simulator or on the
bus, and what must happen. A fault is either ridden through within a stated error, or the
vehicle stops within a stated time with a latched fault that the telemetry (CTRL_STATUS1)
shows.

Bus faults run live (marv_sim live and marv_controller over SLCAN on a pty, 5-10 s each); the
runs of this module are started together, four at a time, when the first test needs them
(they take a few per cent of a CPU each), and each test checks its own. Plant-side faults run
in batch mode (`marv_sim batch` with the same --fault specs). The references are the same
scenario without the fault: live for the live runs, batch for the batch runs.

The bounds were set from measured figures (docs/faults.md) with a margin that still catches a
regression (e.g. a duplicated frame accepted, a lost stale guard, a restarted controller that
drives on)."""
from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Any

import pytest

from marvtools import ROOT, build_dir

SIM = build_dir() / "sim_host" / "marv_sim"
CTL = build_dir() / "firmware" / "port" / "linux" / "marv_controller"
pytestmark = pytest.mark.skipif(not (SIM.exists() and CTL.exists()),
                                reason="marv_sim / marv_controller not built")

# test_live's turn-in manoeuvre: the chain backs onto the circle r = 3 m from 0.3 m outside
CIRCLE = {
    "name": "fault_circle", "path": {"type": "circle", "r_m": 3.0}, "speed_mps": -0.35,
    "duration_s": 10, "method": "paper", "sensors": "encoders",
    "initial": {"x_m": 3.3, "y_m": 0.0, "heading_deg": 90.0, "gamma1_deg": 0.0,
                "gamma2_deg": 0.0},
}
PAPER_PERP = ROOT / "scenarios" / "paper_a_perp.json"

# How far two fault-free live runs of CIRCLE differ in max|gamma| on this (2-CPU, shared)
# machine: 23.8..25.2 deg over five runs, the runs with faults that change nothing (duplicates,
# wrapped counters) up to 29.0: the live bound of a fault that should change nothing.
LIVE_SPREAD_DEG = 6.0

# CTRL_STATUS1 Fault bits (marv_supervisor.h) and modes
STALE_WHEEL, STALE_HITCH = 0x0004, 0x0008
DRIVE_TIMEOUT, INTERRUPTED, HITCH_IMPLAUSIBLE = 0x0100, 0x0200, 0x0400
MODE_FOLLOWING, MODE_STOPPING, MODE_DONE, MODE_FAULT = 1, 2, 3, 4

# The live runs: name -> (duration s, marv_sim arguments). "restart" is the kill-and-restart
# harness; the others are a live pair with these faults.
LIVE: dict[str, tuple[float, list[str]]] = {
    "clean": (10, []),
    "sensor_loss": (10, ["--fault", "loss:dir=sensor,p=0.1"]),
    "sensor_burst": (10, ["--fault", "burst:dir=sensor,every=1000,len=100"]),
    "sensor_burst_long": (6, ["--fault", "burst:dir=sensor,every=10000,len=500,phase=3000"]),
    "cmd_loss": (10, ["--fault", "loss:dir=cmd,p=0.1"]),
    "cmd_burst": (10, ["--fault", "burst:dir=cmd,every=2000,len=250"]),
    "cmd_burst_long": (6, ["--fault", "burst:dir=cmd,every=10000,len=1000,phase=3000"]),
    "delay": (10, ["--fault", "delay:dir=both,ms=20,jitter=10"]),
    "dup": (10, ["--fault", "dup:dir=both,p=0.2"]),
    "corrupt": (10, ["--fault", "corrupt:dir=both,p=0.1,bits=2"]),
    "reorder": (10, ["--fault", "reorder:dir=both,p=0.1"]),
    "hitch_invalid": (6, ["--fault", "hitch:mode=invalid,hitch=2,from=3"]),
    "hitch_invalid_some": (10, ["--fault", "hitch:mode=invalid,p=0.3"]),
    "hitch_stuck": (6, ["--fault", "hitch:mode=stuck,hitch=2,from=3"]),
    "ticks_wrap": (10, ["--fault", "ticks:left=150000,right=16777000"]),
    "drive_silent": (6, ["--fault", "silent:frames=odom,from=3"]),
    "stop": (6, ["--fault", "stop:at=3"]),
    "restart": (10, []),
}


def _stats(err: str) -> dict[str, Any]:
    lines = [ln for ln in err.splitlines() if ln.startswith("{")]
    assert lines, err
    return json.loads(lines[-1])


def _live_pair(scen: Path, out: Path, sim_args: list[str]) -> dict[str, Any]:
    """marv_sim live (with sim_args) and marv_controller on a pty pair; the controller is
    stopped when the simulator says the run is over."""
    res = out / "result.json"
    sim = subprocess.Popen([str(SIM), "live", str(scen), "--bus", "pty", "--lcm", "memq://",
                            "--json", str(res), "--stats", *sim_args],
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
    assert sim.returncode == 0, err
    return {"result": json.loads(res.read_text()), "stats": _stats(err), "sim_err": err,
            "controller": ctl_out, "controller_exit": ctl.returncode}


def _restart(scen: Path, out: Path) -> dict[str, Any]:
    """The harness of a crashed controller: SIGKILL 3.5 s after it started (mid-run, no chance
    to command a stop), a new one on the same line 1 s later, which runs to the end."""
    res = out / "result.json"
    sim = subprocess.Popen([str(SIM), "live", str(scen), "--bus", "pty", "--lcm", "memq://",
                            "--json", str(res), "--stats"],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    first = second = None
    try:
        assert sim.stdout is not None
        pty = sim.stdout.readline().split()[1]
        first = subprocess.Popen([str(CTL), "--serial", pty, "--scenario", str(scen)],
                                 stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        time.sleep(3.5)
        first.kill()
        first.wait()
        time.sleep(1.0)
        second = subprocess.Popen([str(CTL), "--serial", pty, "--scenario", str(scen)],
                                  stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        for line in sim.stdout:
            if line.startswith("marv_sim: run over"):
                second.send_signal(signal.SIGTERM)
        _, err = sim.communicate(timeout=60)
        ctl_out, _ = second.communicate(timeout=10)
    finally:
        for p in (first, second, sim):
            if p is not None and p.poll() is None:
                p.kill()
                p.wait()
    assert sim.returncode == 0, err
    return {"result": json.loads(res.read_text()), "stats": _stats(err), "sim_err": err,
            "controller": ctl_out, "controller_exit": second.returncode}


class LiveRuns:
    """The module's live runs, started together on first use (only those of the selected
    tests), four at a time."""

    def __init__(self, names: list[str], tmp: Path) -> None:
        self.tmp = tmp
        self.pool = ThreadPoolExecutor(max_workers=4)
        self.futures: dict[str, Future[dict[str, Any]]] = {}
        self.lock = threading.Lock()
        # the long ones first
        for name in sorted(set(names), key=lambda n: -LIVE[n][0]):
            self._submit(name)

    def _submit(self, name: str) -> Future[dict[str, Any]]:
        with self.lock:
            if name not in self.futures:
                self.futures[name] = self.pool.submit(self._run, name)
            return self.futures[name]

    def _run(self, name: str) -> dict[str, Any]:
        duration, args = LIVE[name]
        out = self.tmp / name
        out.mkdir(parents=True, exist_ok=True)
        scen = out / "scenario.json"
        scen.write_text(json.dumps({**CIRCLE, "duration_s": duration}))
        run = _restart(scen, out) if name == "restart" else _live_pair(scen, out, args)
        run["name"] = name
        return run

    def get(self, name: str) -> dict[str, Any]:
        return self._submit(name).result(timeout=240)


# which live run each test needs (the fixture starts only those of the selected tests)
NEEDS: dict[str, list[str]] = {}


def needs(*names: str):
    def mark(fn):
        NEEDS[fn.__name__] = list(names)
        return fn
    return mark


@pytest.fixture(scope="module")
def live(request, tmp_path_factory) -> LiveRuns:
    selected = [it.name.split("[")[0] for it in request.session.items
                if it.module is request.module]
    names = [n for t in selected for n in NEEDS.get(t, [])]
    runs = LiveRuns(names, tmp_path_factory.mktemp("faults"))
    yield runs
    runs.pool.shutdown(wait=True)


def batch(scenario: Path | dict[str, Any], *faults: str, method: str | None = None,
          tmp: Path | None = None) -> dict[str, Any]:
    """marv_sim batch with --fault specs: the result JSON."""
    if isinstance(scenario, dict):
        assert tmp is not None
        path = tmp / f"{scenario['name']}.json"
        path.write_text(json.dumps(scenario))
        scenario = path
    args = [str(SIM), "batch", str(scenario), "--jsonl"]
    for f in faults:
        args += ["--fault", f]
    if method:
        args += ["--method", method]
    r = subprocess.run(args, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.splitlines()[-1])


def gmax(res: dict[str, Any]) -> float:
    return max(res["max_abs_gamma_deg"])


def rides_through(run: dict[str, Any], ref: dict[str, Any], d_gamma: float, d_rms: float) -> None:
    """Completed, never stopped, max|gamma| within d_gamma deg of the reference's and rms
    cross-track at most d_rms m above it."""
    r, name = run["result"], run["name"]
    assert r["completed"] and not r["jackknife"] and r["final_mode"] == "following", (name, r)
    assert run["stats"]["events"]["first_fault_s"] < 0, (name, run["stats"]["events"])
    assert "faults 0x" not in run["controller"], (name, run["controller"])
    assert abs(gmax(r) - gmax(ref["result"])) <= d_gamma, \
        (name, r["max_abs_gamma_deg"], ref["result"]["max_abs_gamma_deg"])
    assert r["rms_cross_track_m"] <= ref["result"]["rms_cross_track_m"] + d_rms, \
        (name, r["rms_cross_track_m"], ref["result"]["rms_cross_track_m"])


def stops_with(run: dict[str, Any], bits: int, after_s: float, within_s: float) -> None:
    """The first CTRL_STATUS1 in FAULT carries `bits` and comes within within_s of after_s;
    from then on every command the drive accepts is disabled, and the run ends in FAULT."""
    ev = run["stats"]["events"]
    assert ev["first_fault_s"] > 0, ev
    assert ev["first_fault_bits"] & bits == bits, ev
    assert after_s < ev["first_fault_s"] <= after_s + within_s, ev
    assert ev["enabled_after_fault"] == 0, ev
    assert ev["last_mode"] == MODE_FAULT and ev["last_faults"] & bits == bits, ev
    assert run["result"]["final_mode"] == "fault" and not run["result"]["jackknife"]
    # the step that latched the fault sent its disabled command just before its status
    assert run["stats"]["events"]["first_disabled_cmd_s"] >= ev["first_fault_s"] - 0.01, ev


# ------------------------------------------------------------------ fault specs

@pytest.mark.parametrize("spec, words", [
    ("lose:p=0.1", "unknown kind 'lose'"),
    ("loss:p=0.1", "dir: missing"),
    ("loss:dir=sensor,p=1.5", "p: must be a probability in [0, 1]"),
    ("burst:dir=cmd,every=100,len=200", "len: must be in (0, every) ms"),
    ("hitch:mode=noise", "std: missing"),
    ("delay:dir=sensor,ms=20,wobble=1", "unknown key 'wobble' for delay"),
])
def test_bad_fault_specs_exit_2_with_a_clear_message(spec: str, words: str) -> None:
    for args in (["batch", str(PAPER_PERP), "--fault", spec],
                 ["live", str(PAPER_PERP), "--bus", "pty", "--fault", spec],
                 ["faults", spec]):
        r = subprocess.run([str(SIM), *args], capture_output=True, text=True, timeout=30)
        assert r.returncode == 2, r.stderr
        assert words in r.stderr and f"fault '{spec}'" in r.stderr, r.stderr
        assert "PTY" not in r.stdout                       # refused before the bus is opened


def test_bus_faults_are_refused_in_batch_and_hitch_faults_need_encoders() -> None:
    r = subprocess.run([str(SIM), "batch", str(PAPER_PERP), "--fault", "loss:dir=sensor,p=0.1"],
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and "a bus fault, live mode only" in r.stderr, r.stderr
    r = subprocess.run([str(SIM), "batch", str(PAPER_PERP), "--fault", "hitch:mode=stuck"],
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and 'needs "sensors": "encoders"' in r.stderr, r.stderr
    r = subprocess.run([str(SIM), "batch", str(PAPER_PERP), "--fault", "hitch:mode=stuck,hitch=3"],
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and "the vehicle has 2 trailers" in r.stderr, r.stderr


def test_the_scenario_faults_object_and_the_command_line_add_up(tmp_path: Path) -> None:
    """A scenario's "faults" (docs/faults.md) gives the same run as the command line; --fault
    adds to it; a bad entry names its key path; the canonical JSON keeps them."""
    enc = {**json.loads(PAPER_PERP.read_text()), "sensors": "encoders", "duration_s": 30}
    cli = batch({**enc, "name": "cli"}, "hitch:mode=stuck,from=10", tmp=tmp_path)
    key = batch({**enc, "name": "key", "faults": {"inject": [
        {"kind": "hitch", "mode": "stuck", "from": 10}]}}, tmp=tmp_path)
    assert {k: v for k, v in cli.items() if k != "name"} == \
        {k: v for k, v in key.items() if k != "name"}
    assert key["final_mode"] == "fault" and key["faults"] & HITCH_IMPLAUSIBLE
    both = batch({**enc, "name": "both", "faults": {"inject": ["theta:scale=1.3"]}},
                 "hitch:mode=stuck,from=10", tmp=tmp_path)
    theta = batch({**enc, "name": "theta"}, "theta:scale=1.3", "hitch:mode=stuck,from=10",
                  tmp=tmp_path)
    assert both["max_abs_gamma_deg"] == theta["max_abs_gamma_deg"]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({**enc, "faults": {"inject": ["loss:dir=sensor,p=7"]}}))
    r = subprocess.run([str(SIM), "batch", str(bad)], capture_output=True, text=True, timeout=30)
    assert r.returncode == 2, r.stderr
    assert "faults.inject[0]: fault 'loss:dir=sensor,p=7': p: must be a probability" in r.stderr


def test_fault_injection_is_deterministic_given_the_seed(tmp_path: Path) -> None:
    enc = {**json.loads(PAPER_PERP.read_text()), "name": "seeded", "sensors": "encoders",
           "duration_s": 30}
    runs = [batch(enc, "hitch:mode=spike,counts=40,p=0.2", "hitch:mode=noise,std=6",
                  tmp=tmp_path) for _ in range(2)]
    assert runs[0] == runs[1]
    other = subprocess.run([str(SIM), "batch", str(tmp_path / "seeded.json"), "--jsonl",
                            "--fault", "hitch:mode=spike,counts=40,p=0.2", "--fault",
                            "hitch:mode=noise,std=6", "--fault-seed", "2"],
                           capture_output=True, text=True, timeout=30)
    assert json.loads(other.stdout)["rms_cross_track_m"] != runs[0]["rms_cross_track_m"]


# ------------------------------------------------------------------ frames lost, late, bad

@needs("clean", "sensor_loss")
def test_sensor_frames_lost_at_random_are_ridden_through(live) -> None:
    """10 % of WHEEL_ODOM and HITCH lost at random: completes, max|gamma| within 6 deg and rms
    cross-track at most 1.5 cm above the fault-free live run (live runs differ by up to ~3 deg
    among themselves on this machine, LIVE_SPREAD_DEG); the controller counts the missing
    frames (the alive counter's gaps) as they were dropped."""
    run, ref = live.get("sensor_loss"), live.get("clean")
    rides_through(run, ref, LIVE_SPREAD_DEG, 0.015)
    dropped = run["stats"]["faults"]["sensor"]["dropped"]
    assert 0.07 * 1000 < dropped < 0.13 * 1000            # ~1000 sensor frames in 10 s
    missed = [int(x) for x in
              re.findall(r"(\d+) missed", run["controller"])[:2]]
    assert abs(sum(missed) - dropped) <= 4, (missed, dropped)   # the last few: after the end


@needs("clean", "sensor_burst")
def test_sensor_frames_lost_in_bursts_of_100_ms_are_ridden_through(live) -> None:
    """Every second all sensor frames of 100 ms lost (5 of each stream): below the 300-ms
    stale limit, ridden through: max|gamma| within 6 deg, rms at most 1.5 cm above the clean
    run."""
    run, ref = live.get("sensor_burst"), live.get("clean")
    rides_through(run, ref, LIVE_SPREAD_DEG, 0.015)
    assert run["stats"]["faults"]["sensor"]["burst_dropped"] >= 90


@needs("sensor_burst_long")
def test_a_sensor_burst_beyond_the_stale_limit_latches_a_stale_fault(live) -> None:
    """500 ms without any sensor frame from 3 s: the stale guard (3 periods = 300 ms) latches
    STALE_WHEEL|STALE_HITCH; the first FAULT status comes within 300 + 100 (a period) + 25
    (the sync window) + 25 ms of the last frame, and the wheels get disabled commands."""
    run = live.get("sensor_burst_long")
    stops_with(run, STALE_WHEEL | STALE_HITCH, 3.0, 0.45)


@needs("clean", "cmd_loss")
def test_commands_lost_at_random_are_ridden_through(live) -> None:
    """10 % of WHEEL_CMD lost: the drive holds the last command (a gap of 3 commands trips its
    300-ms watchdog for a few ms and it resumes with the next one); completes without a
    fault, max|gamma| within 10 deg and rms at most 8 cm above the clean run (a held command
    in the turn-in moves the transient: measured +1.4..+3.9 deg and +3.5..+6 cm,
    docs/faults.md)."""
    run, ref = live.get("cmd_loss"), live.get("clean")
    rides_through(run, ref, 10.0, 0.08)
    cmd = run["stats"]["faults"]["cmd"]
    assert 5 <= cmd["dropped"] <= 20
    # the drive's checker saw the gaps (missed) and no bad frame
    wc = run["stats"]["wheel_cmd"]
    assert wc["bad_crc"] == wc["repeated"] == wc["stale"] == 0
    assert wc["missed"] + (wc["resyncs"] - 1) * 2 >= cmd["dropped"] - 2


@needs("clean", "cmd_burst")
def test_command_bursts_below_the_drive_timeout_are_ridden_through(live) -> None:
    """Every 2 s all commands of 250 ms lost (2 or 3 commands): the drive stops for at most
    ~100 ms each time, exactly 300 ms after the last command it got, then follows again; the
    controller rides through (DRIVE_TIMEOUT needs 150 ms of drive timeout): completes,
    max|gamma| within 15 deg (measured +10), rms at most 1.5 cm above the clean run."""
    run, ref = live.get("cmd_burst"), live.get("clean")
    rides_through(run, ref, 15.0, 0.015)
    for last_cmd, stopped in run["stats"]["events"]["drive_stops"]:
        assert 0.295 <= stopped - last_cmd <= 0.310


@needs("cmd_burst_long")
def test_a_command_outage_stops_the_drive_and_latches_drive_timeout(live) -> None:
    """1 s without commands from 3 s: the drive stops within 300 ms (+ a 5-ms plant tick) of
    the last command, reports CmdTimeout, and after 150 ms of it the controller latches
    DRIVE_TIMEOUT (within 300 + 150 + 100 + 25 + 25 ms of the outage): when the commands come
    back, they are disabled: the vehicle does not start again by itself."""
    run = live.get("cmd_burst_long")
    stops = run["stats"]["events"]["drive_stops"]
    assert stops and 2.9 <= stops[0][0] <= 3.0, stops
    assert stops[0][1] - stops[0][0] <= 0.305, stops
    stops_with(run, DRIVE_TIMEOUT, 3.0, 0.6)
    assert run["stats"]["events"]["first_disabled_cmd_s"] >= 4.0   # after the outage
    assert "fault DRIVE_TIMEOUT" in run["controller"]


@needs("clean", "delay")
def test_late_and_jittered_frames_are_ridden_through(live) -> None:
    """Every frame both ways 20 +- 10 ms late (order kept): max|gamma| within 6 deg and rms
    at most 1.5 cm above the clean run."""
    run, ref = live.get("delay"), live.get("clean")
    rides_through(run, ref, LIVE_SPREAD_DEG, 0.015)
    f = run["stats"]["faults"]
    assert f["sensor"]["delayed"] > 900 and f["cmd"]["delayed"] > 90


@needs("clean", "dup")
def test_duplicated_frames_are_never_taken_twice(live) -> None:
    """20 % of the frames both ways sent twice: every duplicate is rejected as repeated by the
    drive's and the controller's checkers (counted exactly), nothing else changes: the run is
    the clean run within the live spread (6 deg, 1.5 cm)."""
    run, ref = live.get("dup"), live.get("clean")
    rides_through(run, ref, LIVE_SPREAD_DEG, 0.015)
    f = run["stats"]["faults"]
    assert run["stats"]["wheel_cmd"]["repeated"] == f["cmd"]["duplicated"] > 5
    repeated = [int(x) for x in re.findall(r"(\d+) repeated", run["controller"])]
    # the controller's checkers: WHEEL_ODOM and HITCH; a duplicate sent after the run's end
    # (the controller already stopping) may not be read
    assert abs(sum(repeated[:2]) - f["sensor"]["duplicated"]) <= 2, (repeated, f)


@needs("clean", "corrupt")
def test_corrupted_frames_are_caught_by_the_crc(live) -> None:
    """10 % of the frames both ways with 2 bits flipped: the CRC-8 rejects every one (the
    counts of bad_crc equal the corrupted ones), the rest rides through: max|gamma| within
    10 deg, rms at most 8 cm above the clean run (a rejected command is a lost command)."""
    run, ref = live.get("corrupt"), live.get("clean")
    rides_through(run, ref, 10.0, 0.08)
    f = run["stats"]["faults"]
    assert run["stats"]["wheel_cmd"]["bad_crc"] == f["cmd"]["corrupted"] > 3
    crc = [int(x) for x in re.findall(r"(\d+) CRC", run["controller"])]
    assert abs(sum(crc[:2]) - f["sensor"]["corrupted"]) <= 2, (crc, f)


@needs("clean", "reorder")
def test_reordered_frames_are_dropped_as_stale(live) -> None:
    """10 % of the frames held back behind their successor: the receivers drop each as stale
    (behind the counter), the run rides through like one with those frames lost: max|gamma|
    within 10 deg, rms at most 8 cm above the clean run."""
    run, ref = live.get("reorder"), live.get("clean")
    rides_through(run, ref, 10.0, 0.08)
    f = run["stats"]["faults"]
    wc = run["stats"]["wheel_cmd"]
    assert wc["stale"] <= f["cmd"]["reordered"] and wc["stale"] >= f["cmd"]["reordered"] - 3
    stale = [int(x) for x in re.findall(r"(\d+) stale", run["controller"])]
    assert abs(sum(stale[:2]) - f["sensor"]["reordered"]) <= 3, (stale, f)


# ------------------------------------------------------------------ sensors

@needs("hitch_invalid")
def test_an_encoder_reporting_invalid_latches_a_stale_hitch_fault(live) -> None:
    """Hitch 2 reports invalid from 3 s on: an invalid reading is no reading (counted), it goes
    stale and the supervisor latches STALE_HITCH within 450 ms."""
    run = live.get("hitch_invalid")
    stops_with(run, STALE_HITCH, 3.0, 0.45)
    invalid = int(re.search(r"; (\d+) invalid\)", run["controller"]).group(1))
    assert invalid >= 5, run["controller"]


@needs("clean", "hitch_invalid_some")
def test_an_encoder_invalid_now_and_then_is_ridden_through(live) -> None:
    """30 % of the readings invalid at random: the valid ones keep the hitch fresh (300 ms
    without one is 15 in a row, p = 1e-8), the run is the clean run within 6 deg and 2.5 cm."""
    run, ref = live.get("hitch_invalid_some"), live.get("clean")
    rides_through(run, ref, LIVE_SPREAD_DEG, 0.025)
    assert run["stats"]["faults"]["hitch_invalid_readings"] > 200


@needs("hitch_stuck")
def test_a_stuck_hitch_encoder_latches_hitch_implausible_before_a_jackknife(live) -> None:
    """The hitch-2 encoder sticks at 3 s in the turn-in: the residual against the wheel
    odometry passes 0.15 rad and the controller stops with HITCH_IMPLAUSIBLE within 1 s
    (measured 0.4 s), max|gamma| below 70 deg, no jackknife (without the check: a jackknife
    at 4.1 s)."""
    run = live.get("hitch_stuck")
    stops_with(run, HITCH_IMPLAUSIBLE, 3.0, 1.0)
    assert gmax(run["result"]) < 70.0


@needs("clean", "ticks_wrap")
def test_wheel_tick_counters_wrapping_mid_run(live) -> None:
    """The 24-bit counters start at 150,000 (left: it wraps below 0 after 1.2 m of reversing)
    and at 16,777,000 (right, 216 ticks below the wrap): the run is the clean run within the
    live spread (6 deg, 1.5 cm; batch below: exactly the same)."""
    run, ref = live.get("ticks_wrap"), live.get("clean")
    rides_through(run, ref, LIVE_SPREAD_DEG, 0.015)


def test_wheel_tick_counters_wrapping_in_batch(tmp_path: Path) -> None:
    """Batch (32-bit counters): started just below 2^32 and just above 0, the runs equal the
    run from 0 exactly."""
    enc = {**json.loads(PAPER_PERP.read_text()), "name": "wrap", "sensors": "encoders",
           "duration_s": 30}
    ref = batch(enc, tmp=tmp_path)
    for f in ("ticks:left=4294967000,right=4294967000", "ticks:left=150000,right=100"):
        assert batch(enc, f, tmp=tmp_path) == ref


@needs("drive_silent")
def test_a_drive_that_stops_answering_latches_stale_wheel(live) -> None:
    """No WHEEL_ODOM from 3 s (HITCH goes on): the stale guard latches STALE_WHEEL within
    300 + 100 + 25 + 25 ms of the last odometry frame, and the drive (still listening) gets
    disabled zero commands from then on."""
    run = live.get("drive_silent")
    last = run["stats"]["events"]["last_odom_s"]
    assert 2.97 <= last <= 3.0, run["stats"]["events"]
    stops_with(run, STALE_WHEEL, last, 0.45)
    assert run["stats"]["events"]["first_fault_bits"] & STALE_HITCH == 0


@needs("stop")
def test_a_stop_frame_stops_the_drive_at_once_and_ends_the_mission(live) -> None:
    """A STOP frame at 3 s: the drive latches it (EStop) and stops at once; the controller
    latches the stop (STOPPING, zero commands, then DONE) within 150 ms and never enables the
    drive again."""
    run = live.get("stop")
    ev = run["stats"]["events"]
    assert run["stats"]["estop"] == 1 and run["stats"]["faults"]["stop_sent_s"] >= 3.0
    assert 3.0 <= ev["first_stopping_s"] <= run["stats"]["faults"]["stop_sent_s"] + 0.15, ev
    assert ev["last_mode"] == MODE_DONE and ev["first_fault_s"] < 0, ev
    assert "stop latched (STOP frame)" in run["controller"]


# ------------------------------------------------------------------ a crashed controller

@needs("restart")
def test_a_killed_controller_stops_the_drive_and_its_restart_stays_stopped(live) -> None:
    """marv_controller SIGKILLed mid-run, a new one started on the same line a second later:
    the drive stops 300 ms (+ one 5-ms tick) after the last command it got; the restarted
    controller locks on the sensors (its commands and status come: it runs), but the drive
    reports the timeout of another controller's run, so it latches INTERRUPTED at its first
    step, sends only disabled zero commands, and the vehicle does not move again (the drive
    applies 0 m/s for the rest of the run). Restarting needs an operator (--ack-interrupted)."""
    run = live.get("restart")
    ev = run["stats"]["events"]
    assert ev["line_closed"] == 1 and ev["reopened"] == 1, ev
    (last_cmd, stopped), = ev["drive_stops"]
    assert stopped - last_cmd <= 0.305, ev
    assert stopped < ev["reopen_s"]
    assert ev["cmds_after_reopen"] >= 40 and ev["enabled_after_reopen"] == 0, ev
    assert ev["mode_after_reopen"] == MODE_FAULT and ev["faults_after_reopen"] == INTERRUPTED
    assert ev["max_u_after_reopen"] == 0.0, ev
    assert "staying stopped (fault INTERRUPTED)" in run["controller"]
    assert run["controller_exit"] == 0


# ------------------------------------------------------------------ the plant is not the model

MISMATCH = ["theta:scale=1.3", "theta:scale=0.7", "lengths:scale=1.1", "lengths:scale=0.9",
            "hitch-offset:deg=2", "hitch-offset:deg=-2"]


@pytest.mark.parametrize("method", ["best", "paper"])
def test_plant_mismatch_on_paper_a_perp(method: str) -> None:
    """paper_a_perp (90 s, the paper's sensors) with a plant off the controller's model.
    best rides through all six: max|gamma| within 6 deg of nominal, rms cross-track below
    12 cm (lengths and offsets: the model's control point is off by ~9 cm; theta alone
    changes the speed, not the path: rms within 5 mm). paper rides through the lengths and
    offsets alike, but not theta +-30 %: it jackknifes (the supervisor's 0.1-s prediction
    trips first, too late to stop the chain), a limit of the method, docs/faults.md."""
    ref = batch(PAPER_PERP, method=method)
    for spec in MISMATCH:
        r = batch(PAPER_PERP, spec, method=method)
        if method == "paper" and spec.startswith("theta"):
            assert r["jackknife"], (spec, r)
            assert r["faults"] & 0x2 and r["fault_time_s"] < r["jackknife_time_s"], (spec, r)
            continue
        assert r["completed"] and not r["jackknife"] and r["final_mode"] == "following", (spec, r)
        assert abs(gmax(r) - gmax(ref)) <= 6.0, (spec, r, ref)
        bound = 0.005 if spec.startswith("theta") else 0.12
        assert r["rms_cross_track_m"] <= ref["rms_cross_track_m"] + bound, (spec, r, ref)


def test_smaller_theta_errors_are_ridden_through_by_paper() -> None:
    """paper with theta +-10 %: completes, max|gamma| within 12 deg, rms below 3 cm."""
    ref = batch(PAPER_PERP, method="paper")
    for spec in ("theta:scale=1.1", "theta:scale=0.9"):
        r = batch(PAPER_PERP, spec, method="paper")
        assert r["completed"] and not r["jackknife"], (spec, r)
        assert abs(gmax(r) - gmax(ref)) <= 12.0 and r["rms_cross_track_m"] < 0.03, (spec, r)


# ------------------------------------------------------------------ hitch encoders, batch

ENC_PERP = {"name": "perp_enc", "sensors": "encoders"}


@pytest.mark.parametrize("method", ["best", "paper"])
def test_stuck_hitch_encoders_stop_the_vehicle(method: str, tmp_path: Path) -> None:
    """Either encoder stuck at 10, 30, 50 or 70 s of paper_a_perp (with encoders): the
    controller latches HITCH_IMPLAUSIBLE within 3.5 s, without a jackknife, in at least 7 of
    the 8 runs (measured: paper 8 of 8 after 0.4..3.1 s; best 7 of 8 after 0.3..2.3 s, the
    eighth, hitch 2 stuck at 50 s, jackknifes before the residual reaches its limit). Without
    the check, the paper method jackknifes in every one of them."""
    enc = {**json.loads(PAPER_PERP.read_text()), **ENC_PERP}
    caught = []
    for h in (1, 2):
        for t in (10, 30, 50, 70):
            r = batch(enc, f"hitch:mode=stuck,hitch={h},from={t}", method=method, tmp=tmp_path)
            if r["final_mode"] == "fault" and r["faults"] & HITCH_IMPLAUSIBLE:
                assert 0.0 < r["fault_time_s"] - t <= 3.5 and not r["jackknife"], r
                caught.append((h, t))
    assert len(caught) >= 7, caught


@pytest.mark.parametrize("spec, rms_max", [
    ("hitch:mode=noise,std=5", 0.01), ("hitch:mode=noise,std=20", 0.06),
    ("hitch:mode=spike,counts=50,p=0.05", 0.03), ("hitch:mode=jump,counts=50,from=3", 0.30),
])
def test_noisy_and_jumping_hitch_encoders_below_the_residual_are_ridden_through(
        spec: str, rms_max: float, tmp_path: Path) -> None:
    """Noise of 5 or 20 counts (0.4, 1.8 deg), 5 % spikes of 50 counts (4.4 deg), a step of 50
    counts (a slipped magnet: a 4.4-deg calibration error from then on): no fault, completes,
    rms cross-track below the stated bound for both methods (the step's bias is a ~20-cm
    offset of the model's control point)."""
    enc = {**json.loads(PAPER_PERP.read_text()), **ENC_PERP}
    for method in ("paper", "best"):
        r = batch(enc, spec, method=method, tmp=tmp_path)
        assert r["completed"] and r["final_mode"] == "following", (spec, method, r)
        assert r["rms_cross_track_m"] <= rms_max, (spec, method, r)


@pytest.mark.parametrize("spec", ["hitch:mode=jump,counts=150,from=20",
                                  "hitch:mode=spike,counts=200,p=0.02"])
def test_big_hitch_jumps_stop_the_vehicle(spec: str, tmp_path: Path) -> None:
    """A jump of 150 counts (13 deg) at 20 s, or spikes of 200 counts: implausible at once
    (HITCH_IMPLAUSIBLE or the jackknife prediction), no jackknife."""
    enc = {**json.loads(PAPER_PERP.read_text()), **ENC_PERP}
    for method in ("paper", "best"):
        r = batch(enc, spec, method=method, tmp=tmp_path)
        assert r["final_mode"] == "fault" and not r["jackknife"], (spec, method, r)
        assert r["faults"] & (HITCH_IMPLAUSIBLE | 0x2), r
        if "jump" in spec:
            assert 20.0 <= r["fault_time_s"] <= 20.3, r


def test_the_residual_check_never_trips_on_healthy_runs(tmp_path: Path) -> None:
    """300 random starts (the `any` set, with encoders) under paper and best: the residual
    check adds no stop to any run (the only faults are the jackknife guard's)."""
    r = subprocess.run([sys.executable, "-m", "marvtools", "cases", "--set", "any", "--n", "150",
                        "--seed", "11", "--duration", "40"], capture_output=True, text=True,
                       env=dict(os.environ, PYTHONPATH=str(ROOT / "tools"), MARV_NO_SETUP="1"),
                       cwd=ROOT, timeout=60)
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    for c in doc["cases"]:
        c["sensors"] = "encoders"
    f = tmp_path / "any.json"
    f.write_text(json.dumps(doc))
    for method in ("paper", "best"):
        out = subprocess.run([str(SIM), "batch", str(f), "--jsonl", "--method", method],
                             capture_output=True, text=True, timeout=120)
        assert out.returncode in (0, 1), out.stderr
        res = [json.loads(ln) for ln in out.stdout.splitlines()]
        assert len(res) == 150
        assert not [x["name"] for x in res if x["faults"] & HITCH_IMPLAUSIBLE]


# ------------------------------------------------------------------ tools/marv run

def test_tools_marv_run_passes_the_faults_through(tmp_path: Path) -> None:
    """tools/marv run --fault SPEC (repeatable) with a scenario that has its own "faults": the
    simulator gets both, the controller the mission without the simulator's key, and a bad
    SPEC exits 2 before anything starts."""
    scen = tmp_path / "f.json"
    scen.write_text(json.dumps({**CIRCLE, "duration_s": 5,
                                "faults": {"inject": ["dup:dir=sensor,p=0.1"]}}))
    env = dict(os.environ, MARV_NO_SETUP="1", PYTHONPATH=str(ROOT / "tools"))
    run = [sys.executable, "-m", "marvtools", "run", str(scen), "--bus", "pty", "--lcm",
           "memq://", "--out", str(tmp_path / "run")]
    r = subprocess.run([*run, "--fault", "corrupt:dir=cmd,p=0.1", "--fault-seed", "3"],
                       capture_output=True, text=True, env=env, cwd=ROOT, timeout=120)
    assert r.returncode == 0, r.stderr + r.stdout
    res = json.loads((tmp_path / "run" / "result.json").read_text())
    f = res["bus_stats"]["faults"]
    assert f["specs"] == ["dup:dir=sensor,p=0.1", "corrupt:dir=cmd,p=0.1,bits=1"] and f["seed"] == 3
    assert f["sensor"]["duplicated"] > 0 and f["cmd"]["corrupted"] > 0
    assert res["bus_stats"]["wheel_cmd"]["bad_crc"] == f["cmd"]["corrupted"]
    assert "faults" not in json.loads((tmp_path / "run" / "mission.json").read_text())
    r = subprocess.run([*run, "--fault", "delay:dir=sensor"], capture_output=True, text=True,
                       env=env, cwd=ROOT, timeout=60)
    assert r.returncode == 2 and "ms: missing" in r.stderr and "Traceback" not in r.stderr
