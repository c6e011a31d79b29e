"""tools/marv bench's live-timing figures, computed from a run folder of known content: the
simulator's bus time stamps of the commands (the LCM log) and the controller's timing file."""
from __future__ import annotations

import json
import random
from pathlib import Path

import numpy as np
import pytest

from marvtools import bench, lcmtypes


def make_run(folder: Path, seed: int = 7) -> dict:
    """200 control steps with known deadlines, waits, sensor stamps and bus delays."""
    import lcm

    marv = lcmtypes.import_types()
    rng = random.Random(seed)
    folder.mkdir(parents=True, exist_ok=True)
    t0_mono, t0_wall = 5_000_000, 1_700_000_000_000_000
    rows, rx, exp = [], [], {"period": [], "sched": [], "lat": [], "lat_bus": []}
    for k in range(200):
        deadline = t0_mono + k * 100_000
        start = deadline + rng.randint(0, 20_000)               # waits for sensors, up to 20 ms
        t_cmd = t0_wall + (start - t0_mono) + rng.randint(5, 60)  # the step's own cost
        sensor = t_cmd - rng.randint(20, 900)                     # newest sensor frame stamp
        bus = rng.randint(30, 400)                                # send -> simulator's stamp
        rows.append((deadline, start, t_cmd, sensor))
        rx.append(t_cmd + bus)
        exp["sched"].append((start - deadline) / 1000.0)
        exp["lat"].append((t_cmd - sensor) / 1000.0)
        exp["lat_bus"].append((t_cmd + bus - sensor) / 1000.0)
    exp["period"] = [abs((b - a) / 1000.0 - 100.0) for a, b in zip(rx, rx[1:])]
    log = lcm.EventLog(str(folder / "run.lcmlog"), "w", overwrite=True)
    for i, u in enumerate(rx):
        m = marv.wheel_cmd_t()
        m.utime, m.t_s, m.left_mps, m.right_mps, m.enable, m.counter = u, i * 0.1, 0.1, 0.1, 1, i % 16
        log.write_event(u, "MARV_WHEEL_CMD", m.encode())
    log.close()
    (folder / "timing.txt").write_text("".join(f"{a} {b} {c} {d}\n" for a, b, c, d in rows))
    (folder / "result.json").write_text(json.dumps({
        "bus": "vcan0", "jackknife": False, "max_abs_gamma_deg": [0.0, 10.0, 12.0],
        "final_mode": "following",
        "bus_stats": {"wheel_cmd": {"accepted": 200, "bad_crc": 0, "bad_len": 0,
                                    "repeated": 0, "stale": 0, "jump": 0}}}))
    return exp


def test_live_timing_from_known_stamps(tmp_path: Path) -> None:
    exp = make_run(tmp_path / "run")
    f = bench.live_timing(tmp_path / "run")
    assert f["bus"] == "vcan0" and f["commands"] == 200 and f["commands_accepted"] == 200
    for key, xs in (("period_jitter_ms", exp["period"]), ("schedule_lateness_ms", exp["sched"]),
                    ("sensor_to_command_ms", exp["lat"]),
                    ("sensor_to_command_bus_ms", exp["lat_bus"])):
        for q in (50, 99):
            assert f[key][f"p{q}"] == pytest.approx(np.percentile(xs, q), abs=1e-3), key
    assert f["period_jitter_ms"]["max"] == pytest.approx(max(exp["period"]), abs=1e-3)
    assert f["sensor_to_command_bus_ms"]["n"] == 200
    assert f["frames_lost"] == {"bad_crc": 0, "bad_len": 0, "repeated": 0, "stale": 0, "jump": 0}


def test_a_command_the_simulator_never_saw_is_not_matched(tmp_path: Path) -> None:
    """Bus latency pairs each send with the first command received within 50 ms after it: a
    command lost on the bus drops out instead of borrowing the next one's stamp."""
    import lcm

    make_run(tmp_path / "run")
    log_path = tmp_path / "run" / "run.lcmlog"
    events = [(e.timestamp, e.channel, e.data) for e in lcm.EventLog(str(log_path), "r")]
    del events[100]                                  # the simulator never got command 100
    log = lcm.EventLog(str(log_path), "w", overwrite=True)
    for ts, ch, data in events:
        log.write_event(ts, ch, data)
    log.close()
    f = bench.live_timing(tmp_path / "run")
    assert f["commands"] == 199
    assert f["sensor_to_command_bus_ms"]["n"] == 199
    assert f["period_jitter_ms"]["max"] > 99.0       # the gap of the lost command shows
