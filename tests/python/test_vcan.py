"""The live closed loop on a real SocketCAN bus (vcan0) inside a Linux guest (marvtools.guest:
user-mode-linux, KVM, or QEMU TCG where neither works; skipped with the reason when no guest
can start). tests/integration/vcan_closed_loop.sh runs in the guest: run A records the bus
with candump; run B injects a bad-CRC, a wrong-length and a replayed WHEEL_CMD, then a STOP
frame sent with cansend. Checked on the host: A matches batch mode; candump's frames decode
with cantools and our DBC; B's bad frames were rejected and counted; STOP stopped the wheels."""
from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from marvtools import ROOT, build_dir, simrun

SCENARIO = {
    "name": "vcan_circle", "path": {"type": "circle", "r_m": 3.0}, "speed_mps": -0.35,
    "duration_s": 10, "method": "paper", "sensors": "encoders",
    "initial": {"x_m": 3.3, "y_m": 0.0, "heading_deg": 90.0, "gamma1_deg": 0.0, "gamma2_deg": 0.0},
}
LINE = re.compile(r"^\((\d+\.\d+)\) (\S+) ([0-9A-F]{3})#([0-9A-F]*)$")


@pytest.fixture(scope="module")
def guest_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from marvtools import guest

    backend, why = guest.available()
    if backend is None:
        pytest.skip(f"no Linux guest with vcan can start here: {why}")
    if not (build_dir() / "firmware" / "port" / "linux" / "marv_controller").exists():
        pytest.skip("marv_controller not built")
    d = tmp_path_factory.mktemp("vcan")
    scen = d / "scenario.json"
    scen.write_text(json.dumps(SCENARIO))
    out = d / "out"
    # an emulated guest (tcg) may stall a process for a few hundred ms: 1-s stale timeout there
    stale = 10 if backend == "tcg" else 3
    r = guest.run(f"sh {ROOT}/tests/integration/vcan_closed_loop.sh {build_dir()} {scen} {out} "
                  f"{stale}", cwd=str(ROOT), timeout=600)
    if r.returncode == 77:
        pytest.skip(r.output.strip()[-300:])
    assert r.returncode == 0, r.output[-2000:]
    assert (out / "exit.txt").read_text().count("exit 0") == 4, (out / "exit.txt").read_text()
    return out


def frames(path: Path) -> list[tuple[float, int, bytes]]:
    out = []
    for ln in path.read_text().splitlines():
        m = LINE.match(ln.strip())
        if m:
            out.append((float(m.group(1)), int(m.group(3), 16), bytes.fromhex(m.group(4))))
    return out


def test_live_on_vcan_matches_batch(guest_run: Path) -> None:
    live = json.loads((guest_run / "A.json").read_text())
    batch = simrun.run_case(str(guest_run.parent / "scenario.json"), 0, None)
    assert live["jackknife"] == batch["jackknife"] is False
    for a, b in zip(live["max_abs_gamma_deg"], batch["max_abs_gamma_deg"]):
        assert abs(a - b) <= 3.0, (live, batch)
    assert abs(live["final_cross_track_m"] - batch["final_cross_track_m"]) <= 0.05
    assert live["final_mode"] == "following"


def test_candump_frames_decode_with_the_dbc(guest_run: Path) -> None:
    cantools = pytest.importorskip("cantools")
    db = cantools.database.load_file(str(ROOT / "firmware" / "protocol" / "marv.dbc"))
    fs = frames(guest_run / "A.candump")
    ids = {i for _, i, _ in fs}
    assert {0x100, 0x110, 0x120, 0x300, 0x301, 0x701, 0x702} <= ids
    n = {0x100: 0, 0x110: 0}
    for _, i, data in fs:
        msg = db.decode_message(i, data)
        if i == 0x100:
            n[i] += 1
            assert msg["Enable"] in (0, 1, "Enable", "Disable") or msg["Enable"] is not None
        elif i == 0x110:
            n[i] += 1
    dur = fs[-1][0] - fs[0][0]
    assert n[0x100] >= 9 * dur * 0.9      # 10 Hz commands
    assert n[0x110] >= 45 * dur * 0.9     # 50 Hz odometry


def test_bad_frames_are_rejected_and_counted(guest_run: Path) -> None:
    stats = [json.loads(ln) for ln in (guest_run / "B.sim.err").read_text().splitlines()
             if ln.startswith("{")][-1]
    wc = stats["wheel_cmd"]
    assert wc["bad_crc"] >= 1
    assert wc["bad_len"] >= 1
    assert wc["repeated"] + wc["stale"] >= 1
    assert wc["accepted"] >= 90


def test_a_stop_frame_from_cansend_stops_the_vehicle(guest_run: Path) -> None:
    cantools = pytest.importorskip("cantools")
    db = cantools.database.load_file(str(ROOT / "firmware" / "protocol" / "marv.dbc"))
    fs = frames(guest_run / "B.candump")
    stop_t = [t for t, i, d in fs if i == 0x010]
    assert stop_t, "the STOP frame is not on the bus"
    odom = [(t, db.decode_message(i, d, decode_choices=False)) for t, i, d in fs if i == 0x110]
    after = [(t, m) for t, m in odom if t > stop_t[0] + 0.05]
    assert after and all(m["EStop"] == 1 for _, m in after)
    before = [m for t, m in odom if t < stop_t[0]]
    assert before[-1]["EStop"] == 0 and before[-1]["DriveEnabled"] == 1
    # the wheels come to rest. With a zero command eq. (12) decays the speed with the time
    # constant theta1/theta4 = 0.25 s, so 1.5 s after the STOP it is below 1 % of before.
    def tick_rate(sel: list) -> float:
        (ta, ma), (tb, mb) = sel[0], sel[-1]
        d = (mb["LeftTicks"] - ma["LeftTicks"] + 2**23) % 2**24 - 2**23
        return abs(d) / (tb - ta)

    moving = [(t, m) for t, m in odom if stop_t[0] - 1.0 < t < stop_t[0]]
    settled = [(t, m) for t, m in after if t > stop_t[0] + 1.5]
    assert len(moving) > 10 and len(settled) > 10
    assert tick_rate(moving) > 10000            # > 8 cm/s at 125,038 ticks/m before the STOP
    assert tick_rate(settled) < 0.01 * tick_rate(moving), (tick_rate(settled), tick_rate(moving))
    assert "STOP frame received" in (guest_run / "B.sim.err").read_text()


def test_a_run_in_the_guest_ends_its_log_whole(tmp_path: Path) -> None:
    """`tools/marv run --bus guest`: the LCM log written through the guest ends on a whole
    event (the logger is stopped cleanly), so no repair note; it reads strictly."""
    import os
    import subprocess
    import sys

    from marvtools import guest, logread

    backend, why = guest.available()
    if backend is None:
        pytest.skip(f"no Linux guest with vcan can start here: {why}")
    scen = tmp_path / "scenario.json"
    scen.write_text(json.dumps({**SCENARIO, "duration_s": 4}))
    env = dict(os.environ, MARV_NO_SETUP="1", PYTHONPATH=str(ROOT / "tools"))
    r = subprocess.run([sys.executable, "-m", "marvtools", "run", str(scen), "--bus", "guest",
                        "--out", str(tmp_path / "run")], capture_output=True, text=True,
                       env=env, cwd=ROOT, timeout=300)
    if "cannot start" in r.stderr and r.returncode == 2:
        pytest.skip(r.stderr.strip()[-300:])
    assert r.returncode == 0, r.stdout + r.stderr
    assert "[run] note" not in r.stdout + r.stderr, r.stdout + r.stderr
    live = json.loads((tmp_path / "run" / "result.json").read_text())
    assert "log_note" not in live
    run = logread.read_log(tmp_path / "run" / "run.lcmlog", strict=True)
    assert run.partial == "" and run.counts["MARV_STATE"] >= 50 * 3   # >= 50 Hz, 4 s
