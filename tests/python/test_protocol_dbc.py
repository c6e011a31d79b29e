"""Cross-check of the C protocol packer (marv_codec) against the DBC (cantools), both directions.

The DBC firmware/protocol/marv.dbc is the single source of truth of every frame. Here:
  * the C frame table (identifiers, lengths, periods, receiver timeouts, counter steps, field
    names) must equal the DBC's messages and attributes;
  * bytes packed by the C code, from random and edge integer values (including values beyond
    every field, which must saturate -- or wrap, for the modular counters), are decoded with
    cantools and compared with an independent model of the expected raw values;
  * bytes encoded by cantools from random raw values (CRC computed here, by an independent
    CRC-8/SAE-J1850) are unpacked by the C code and compared;
  * the C API's integer units are the DBC's physical values x 1000 for scaled signals.

marv_codec is looked up in $MARV_BUILD_DIR (default build/default) under
firmware/port/linux/; the tests skip with a reason when it is not built or cantools is missing.
"""
from __future__ import annotations

import json
import os
import random
import subprocess
from pathlib import Path

import pytest

cantools = pytest.importorskip("cantools", reason="cantools not installed (run tools/marv setup)")

ROOT = Path(__file__).resolve().parents[2]
DBC_PATH = ROOT / "firmware" / "protocol" / "marv.dbc"
SEED = 20240605
N_RANDOM = 400  # random cases per frame and direction

# C types of the codec's fields (the C API structs in marv_protocol.h).
I32 = (-(2**31), 2**31 - 1)
U32 = (0, 2**32 - 1)
U8 = (0, 255)
C_TYPE = {
    "LeftSpeed": I32, "RightSpeed": I32, "CrossTrack": I32, "U0Ref": I32, "W0Ref": I32,
    "K1": I32, "Ku": I32, "Kw": I32,
    "LeftTicks": U32, "RightTicks": U32, "Count1": U32, "Count2": U32, "Count3": U32,
    "Count4": U32, "Fault": U32, "Uptime": U32,
}
BOOLS = {"Enable", "DriveEnabled", "CmdTimeout", "EStop", "DriveFault", "StopRequest",
         "Valid1", "Valid2", "Valid3", "Valid4"}
WRAPPING = {"LeftTicks", "RightTicks", "Counter", "Uptime"}  # modular counters: no saturation
GAINS = {"K1", "Ku", "Kw"}


# ------------------------------------------------------------------------------ independent CRC
def crc8_j1850(data: bytes) -> int:
    """CRC-8/SAE-J1850: poly 0x1D, init 0xFF, no reflection, xorout 0xFF."""
    crc = 0xFF
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF


def frame_crc(frame_id: int, data: bytes) -> int:
    return crc8_j1850(bytes([(frame_id >> 8) & 0x07, frame_id & 0xFF]) + data[:7])


# ------------------------------------------------------------------------------ fixtures
@pytest.fixture(scope="module")
def db():
    return cantools.database.load_file(str(DBC_PATH), strict=True)


@pytest.fixture(scope="module")
def codec_exe() -> Path:
    build = Path(os.environ.get("MARV_BUILD_DIR") or ROOT / "build" / "default")
    exe = build / "firmware" / "port" / "linux" / "marv_codec"
    if not exe.is_file():
        pytest.skip(f"marv_codec not built at {exe} (build the project, or set MARV_BUILD_DIR)")
    return exe


@pytest.fixture(scope="module")
def codec(codec_exe):
    exe = codec_exe

    def run(lines: list[str]) -> list[dict]:
        proc = subprocess.run([str(exe), "-"], input="\n".join(lines) + "\n",
                              capture_output=True, text=True, timeout=120)
        out = [json.loads(x) for x in proc.stdout.splitlines() if x.strip()]
        assert len(out) == len(lines), proc.stderr
        return out

    return run


def is_crc_frame(msg) -> bool:
    return any(s.name == "CRC" for s in msg.signals)


def raw_bounds(sig) -> tuple[int, int]:
    """Raw range of a signal: its bit width, narrowed by the DBC's [min|max]."""
    if sig.is_signed:
        lo, hi = -(2 ** (sig.length - 1)), 2 ** (sig.length - 1) - 1
    else:
        lo, hi = 0, 2**sig.length - 1
    if sig.minimum is not None:
        lo = max(lo, round(sig.minimum / sig.scale))
    if sig.maximum is not None:
        hi = min(hi, round(sig.maximum / sig.scale))
    return lo, hi


def bit_bounds(sig) -> tuple[int, int]:
    if sig.is_signed:
        return -(2 ** (sig.length - 1)), 2 ** (sig.length - 1) - 1
    return 0, 2**sig.length - 1


def node_of(msg) -> int | None:
    return msg.frame_id - 0x700 if msg.name.startswith("HEARTBEAT_") else None


# ------------------------------------------------------------------------------ model of the packer
def expected_raw(sig, value: int) -> int:
    """Raw DBC value the C packer must produce for the C-API integer `value`."""
    name = sig.name
    lo, hi = bit_bounds(sig)
    if name in BOOLS:
        return 1 if value != 0 else 0
    if name in WRAPPING:
        return value % (2**sig.length)
    if name == "Fault":
        return (value & 0x7FFF) | (0x8000 if value >> 15 else 0)
    if name in GAINS:
        if value <= 0:
            return 0
        return min(value // 2 + value % 2, hi)  # steps of 2 milli, rounded half up
    return min(max(value, lo), hi)


def c_value_of_raw(sig, raw: int) -> int:
    """C-API integer for a raw DBC value: physical x 1000 for scaled signals, else raw."""
    if sig.scale != 1:
        return round(raw * sig.scale * 1000)
    return raw


def c_input_values(sig, rng: random.Random, n: int) -> list[int]:
    """Edge values (field edges, one beyond, the C type's edges) and random ones."""
    ctype = C_TYPE.get(sig.name, U8)
    lo, hi = bit_bounds(sig)
    if sig.name in GAINS:
        lo, hi = 0, 2 * hi
    edges = {ctype[0], ctype[1], lo, hi, lo - 1, hi + 1, 0, 1, -1, 2, 3}
    vals = [v for v in sorted(edges) if ctype[0] <= v <= ctype[1]]
    for _ in range(n):
        r = rng.random()
        if r < 0.6:
            v = rng.randint(lo, hi)
        elif r < 0.8:
            v = rng.randint(ctype[0], ctype[1])
        else:
            v = rng.choice([hi + rng.randint(1, 1000), lo - rng.randint(1, 1000)])
        vals.append(min(max(v, ctype[0]), ctype[1]))
    return vals


# ------------------------------------------------------------------------------ tests
def test_crc_reference_and_codec_agree(codec):
    assert crc8_j1850(b"123456789") == 0x4B  # published check value of CRC-8/SAE-J1850
    rng = random.Random(SEED)
    blobs = [bytes(rng.randrange(256) for _ in range(rng.randrange(1, 40))) for _ in range(300)]
    blobs.append(b"123456789")
    out = codec([f"crc {b.hex()}" for b in blobs])
    for b, o in zip(blobs, out):
        assert o["crc"] == crc8_j1850(b), b.hex()


def test_dbc_layout_rules(db):
    names = {m.name for m in db.messages}
    assert {"STOP", "WHEEL_CMD", "WHEEL_ODOM", "HITCH", "CTRL_STATUS1", "CTRL_STATUS2"} <= names
    assert any(n.startswith("HEARTBEAT_") for n in names)
    ids = sorted(m.frame_id for m in db.messages)
    assert ids[0] == db.get_message_by_name("STOP").frame_id  # STOP has the highest priority
    for m in db.messages:
        assert not m.is_extended_frame and m.frame_id <= 0x7FF
        if m.name == "STOP":
            assert m.length == 1 and not is_crc_frame(m)
            continue
        assert m.length == 8
        sig = {s.name: s for s in m.signals}
        assert (sig["Counter"].start, sig["Counter"].length) == (52, 4), m.name
        assert (sig["CRC"].start, sig["CRC"].length) == (56, 8), m.name
        for s in m.signals:
            assert s.byte_order == "little_endian", (m.name, s.name)
            assert s.start + s.length <= 64


def test_c_frame_table_equals_dbc(db, codec_exe):
    exe = codec_exe
    rows = [json.loads(x) for x in
            subprocess.run([str(exe), "list"], capture_output=True, text=True,
                           check=True).stdout.splitlines()]
    table = {r["name"]: r for r in rows}
    assert set(table) == {m.name for m in db.messages}
    for m in db.messages:
        r = table[m.name]
        attrs = m.dbc.attributes
        assert r["id"] == m.frame_id, m.name
        assert r["len"] == m.length, m.name
        assert r["has_crc"] == is_crc_frame(m), m.name
        assert r["period_ms"] == (m.cycle_time or 0), m.name
        assert r["timeout_ms"] == attrs["MarvRxTimeoutMs"].value, m.name
        assert r["max_delta"] == attrs["MarvMaxDelta"].value, m.name
        assert set(r["fields"]) == {s.name for s in m.signals}, m.name


@pytest.mark.parametrize("name", ["STOP", "WHEEL_CMD", "WHEEL_ODOM", "HITCH", "CTRL_STATUS1",
                                  "CTRL_STATUS2", "HEARTBEAT_CONTROLLER", "HEARTBEAT_DRIVE",
                                  "HEARTBEAT_HITCH"])
def test_c_pack_then_cantools_decode(db, codec, name):
    msg = db.get_message_by_name(name)
    rng = random.Random(f"{SEED}-{name}-pack")
    fields = [s for s in msg.signals if s.name != "CRC"]
    cases: list[dict[str, int]] = []
    columns = {s.name: c_input_values(s, rng, N_RANDOM) for s in fields}
    width = max(len(v) for v in columns.values())
    for i in range(width):
        case = {s.name: columns[s.name][i % len(columns[s.name])] for s in fields}
        if node_of(msg) is not None:
            case["NodeId"] = node_of(msg)
        cases.append(case)
    out = codec([f"encode {name} " + " ".join(f"{k}={v}" for k, v in c.items()) for c in cases])
    for case, o in zip(cases, out):
        assert o["status"] == "ok", (case, o)
        assert o["id"] == msg.frame_id and o["len"] == msg.length
        data = bytes.fromhex(o["hex"])
        dec = msg.decode(data, decode_choices=False, scaling=False)
        for s in fields:
            assert dec[s.name] == expected_raw(s, case[s.name]), (name, s.name, case[s.name],
                                                                  o["hex"])
        if is_crc_frame(msg):
            assert dec["CRC"] == frame_crc(msg.frame_id, data), o["hex"]
            # every bit the DBC does not define is 0: re-encoding the decoded raws is identical
            assert msg.encode(dec, scaling=False, strict=False) == data, o["hex"]


@pytest.mark.parametrize("name", ["STOP", "WHEEL_CMD", "WHEEL_ODOM", "HITCH", "CTRL_STATUS1",
                                  "CTRL_STATUS2", "HEARTBEAT_CONTROLLER", "HEARTBEAT_DRIVE",
                                  "HEARTBEAT_HITCH"])
def test_cantools_encode_then_c_unpack(db, codec, name):
    msg = db.get_message_by_name(name)
    rng = random.Random(f"{SEED}-{name}-unpack")
    frames, raws = [], []
    for i in range(N_RANDOM + 8):
        raw = {}
        for s in msg.signals:
            lo, hi = raw_bounds(s)
            raw[s.name] = lo if i == 0 else hi if i == 1 else rng.randint(lo, hi)
        if node_of(msg) is not None:
            raw["NodeId"] = node_of(msg)
        if is_crc_frame(msg):
            raw["CRC"] = 0
            data = bytearray(msg.encode(raw, scaling=False, strict=True))
            data[7] = raw["CRC"] = frame_crc(msg.frame_id, bytes(data))
        else:
            data = bytearray(msg.encode(raw, scaling=False, strict=True))
        frames.append(bytes(data))
        raws.append(raw)
    out = codec([f"decode {msg.frame_id:03X}#{d.hex().upper()}" for d in frames])
    for raw, data, o in zip(raws, frames, out):
        assert o["status"] == "ok", (raw, data.hex(), o)
        for s in msg.signals:
            assert o["fields"][s.name] == c_value_of_raw(s, raw[s.name]), (name, s.name, raw)
        # the physical values cantools shows (candump | cantools decode) match the C units
        phys = msg.decode(data, decode_choices=False, scaling=True)
        for s in msg.signals:
            if s.scale != 1:
                assert o["fields"][s.name] == pytest.approx(phys[s.name] * 1000, abs=1e-6)


def test_c_rejects_corrupt_frames(db, codec):
    """Bad CRC (every single-bit flip), wrong length, wrong identifier: rejected by the C side."""
    msg = db.get_message_by_name("WHEEL_CMD")
    raw = {"LeftSpeed": 500, "RightSpeed": -500, "Enable": 1, "Counter": 3, "CRC": 0}
    data = bytearray(msg.encode(raw, scaling=False))
    data[7] = frame_crc(msg.frame_id, bytes(data))
    lines, want = [], []
    for byte in range(8):
        for bit in range(8):
            bad = bytearray(data)
            bad[byte] ^= 1 << bit
            lines.append(f"decode 100#{bad.hex()}")
            want.append("bad_crc")
    lines += [f"decode 100#{data[:7].hex()}", "decode 100#", f"decode 110#{data.hex()}",
              f"decode 100#{data.hex()}"]
    want += ["bad_len", "bad_len", "bad_crc", "ok"]
    assert [o["status"] for o in codec(lines)] == want


def test_hand_typed_stop(db, codec):
    """`cansend vcan0 010#01` is a valid STOP for both cantools and the C side."""
    stop = db.get_message_by_name("STOP")
    assert stop.frame_id == 0x010
    assert stop.decode(b"\x01", decode_choices=False)["StopRequest"] == 1
    assert db.decode_message(0x010, b"\x01")["StopRequest"] == "STOP"
    out = codec(["decode 010#01", "decode 010#0100", "decode 010#"])
    assert out[0]["status"] == "ok" and out[0]["fields"]["StopRequest"] == 1
    assert out[1]["status"] == "ok"
    assert out[2]["status"] == "bad_len"
