"""The generated LCM types (build tree) in Python, against the C side and the .lcm files."""
from __future__ import annotations

import re
import subprocess
import zipfile

import pytest

from marvtools import ROOT, build_dir, lcmtypes

pytestmark = pytest.mark.skipif(
    not lcmtypes.available(),
    reason=f"no generated LCM types in {lcmtypes.python_dir()} (build tree missing: "
           "run tools/marv build)")

LCM_FILES = sorted((ROOT / "lcm_types").glob("*.lcm"))


@pytest.fixture(scope="module")
def marv():
    return lcmtypes.import_types()


def _state(marv):
    s = marv.state_t()
    s.utime, s.t_s = 1234567, 1.25
    s.n_trailers, s.n_elements = 2, 3
    s.x, s.y, s.psi = [1.0, 0.5, -0.25], [-2.0, -2.5, -3.0], [0.1, 0.2, 0.4]
    s.gamma = [-0.1, -0.2]
    s.u0, s.w0 = -0.35, 0.05
    s.wheel_left_mps, s.wheel_right_mps = -0.3, -0.4
    s.xc, s.yc = -0.6, -3.1
    s.jackknife = True
    s.u_drive_mps, s.w_drive_rps = -0.35, 0.05
    return s


def test_state_roundtrip(marv):
    s = _state(marv)
    data = s.encode()
    # 8 fingerprint + 8 utime + 8 t_s + 1 + 1 + 3 arrays * 3 * 8 + 2 * 8 + 6 * 8 + 1 boolean
    # + 2 * 8 (the drive's applied command)
    assert len(data) == 179
    d = marv.state_t.decode(data)
    for f in ("utime", "t_s", "n_trailers", "n_elements", "u0", "w0", "wheel_left_mps",
              "wheel_right_mps", "xc", "yc", "jackknife", "u_drive_mps", "w_drive_rps"):
        assert getattr(d, f) == getattr(s, f), f
    assert list(d.x) == s.x and list(d.y) == s.y and list(d.psi) == s.psi
    assert list(d.gamma) == s.gamma


def test_decode_rejects_another_type(marv):
    with pytest.raises(ValueError):
        marv.wheel_cmd_t.decode(_state(marv).encode())


def test_every_lcm_file_has_a_python_type_and_a_channel(marv):
    names = []
    for f in LCM_FILES:
        text = f.read_text()
        assert re.search(r"^package marv;", text, re.M), f
        names += re.findall(r"^struct (\w+)", text, re.M)
    assert sorted(names) == sorted(lcmtypes.CHANNELS.values())
    for n in names:
        assert hasattr(marv, n)


def test_channel_table_matches_the_c_header():
    header = (ROOT / "lcm_types" / "marv_channels.h").read_text()
    pairs = dict(re.findall(r'#define MARV_CHANNEL_\w+\s+"(\w+)"\s+/\* marv_(\w+) \*/', header))
    assert pairs == lcmtypes.CHANNELS


def test_python_and_c_agree_on_the_fingerprint(marv):
    exe = build_dir() / "lcm_types" / "check_lcm_types"
    if not exe.exists():
        pytest.skip(f"{exe} not built")
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout
    c_hash = int(re.search(r"fingerprint 0x([0-9a-f]{16})", out).group(1), 16)
    assert marv.state_t._get_packed_fingerprint() == c_hash.to_bytes(8, "big")


def test_memq_publish_subscribe(marv):
    import lcm

    lc = lcm.LCM("memq://")
    got = []
    lc.subscribe("MARV_STATE", lambda ch, data: got.append(marv.state_t.decode(data)))
    lc.publish("MARV_STATE", _state(marv).encode())
    assert lc.handle_timeout(1000) > 0
    assert len(got) == 1 and list(got[0].gamma) == [-0.1, -0.2]


def test_jar_holds_every_type():
    jar = lcmtypes.jar_path()
    if not jar.exists():
        pytest.skip("no Java jar (no JDK at configure time)")
    with zipfile.ZipFile(jar) as z:
        classes = set(z.namelist())
    for t in lcmtypes.CHANNELS.values():
        assert f"marv/{t}.class" in classes
