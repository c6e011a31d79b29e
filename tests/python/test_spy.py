"""tools/marv spy: the jar of marv's Java types and lcm-spy with it, headless under Xvfb."""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
import zipfile

import pytest

from logfactory import ROOT, run_tool
from marvtools import lcmtypes, spy

HAVE_JAR = lcmtypes.jar_path().exists()
HAVE_JAVA = shutil.which("java") is not None and shutil.which("javac") is not None
HAVE_XVFB = shutil.which("Xvfb") is not None

pytestmark = [
    pytest.mark.skipif(not lcmtypes.available(),
                       reason=f"no generated LCM types in {lcmtypes.python_dir()} "
                              "(build tree missing: run tools/marv build)"),
    pytest.mark.skipif(not HAVE_JAR, reason=f"no {lcmtypes.jar_path()} (no JDK at configure "
                                            "time: install default-jdk-headless)"),
]
needs_java = pytest.mark.skipif(not HAVE_JAVA, reason="java/javac not installed")
needs_xvfb = pytest.mark.skipif(not (HAVE_JAVA and HAVE_XVFB),
                                reason="Xvfb or a JDK not installed (apt-get install xvfb "
                                       "default-jdk-headless)")
TYPES = sorted(lcmtypes.CHANNELS.values())


def test_rotate_hash_is_lcms():
    assert spy.rotate_hash(0x8000000000000001) == 0x3
    assert spy.rotate_hash(0x1) == 0x2


def test_jar_holds_every_type():
    classes = spy.jar_classes(lcmtypes.jar_path())
    assert {f"marv.{t}" for t in TYPES} <= classes


def test_jar_fingerprints_match_python_and_c():
    py = spy.python_fingerprints()
    assert sorted(py) == TYPES
    assert spy.classfile_fingerprints(lcmtypes.jar_path()) == py
    assert spy.c_fingerprints() == py
    c_prog = spy.c_program_fingerprint()
    if c_prog is not None:                 # what the C program itself publishes
        assert c_prog == py["state_t"]


@needs_java
def test_java_reflection_sees_the_same_fingerprints():
    assert spy.java_fingerprints(lcmtypes.jar_path()) == spy.python_fingerprints()


@needs_xvfb
def test_lcm_spy_under_xvfb_decodes_every_type():
    said: list[str] = []
    assert spy.check_spy(lcmtypes.jar_path(), said.append) == []
    assert len(said) == len(TYPES)
    assert all("0 undecodable" in s for s in said)


@needs_xvfb
def test_lcm_spy_without_our_jar_entry_cannot_decode(tmp_path):
    """The check is not vacuous: a jar that lacks state_t leaves MARV_STATE undecodable."""
    jar = tmp_path / "partial.jar"
    with zipfile.ZipFile(lcmtypes.jar_path()) as src, zipfile.ZipFile(jar, "w") as dst:
        for item in src.infolist():
            if item.filename != "marv/state_t.class":
                dst.writestr(item, src.read(item))
    problems = spy.check_spy(jar, lambda s: None)
    assert len(problems) == 2, problems                       # 4 types found, state_t unknown
    assert "found 4 LCM types" in problems[0]
    fp = f"{spy.python_fingerprints()['state_t']:016x}"
    assert f"MARV_STATE as type '?? {fp}'" in problems[1]


@needs_xvfb
def test_spy_command_starts_lcm_spy_with_the_jar():
    """`tools/marv spy` on an X display: lcm-spy starts, finds marv's types, stops on SIGTERM."""
    with spy.xvfb() as display:
        env = dict(os.environ, MARV_NO_SETUP="1", MARV_PYTHON=sys.executable, DISPLAY=display)
        proc = subprocess.Popen([str(ROOT / "tools" / "marv"), "spy", "--no-build", "--lcm-url",
                                 spy.private_url()], stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True, env=env, cwd=ROOT)
        lines = []
        try:
            deadline = time.monotonic() + 30
            assert proc.stdout is not None
            while time.monotonic() < deadline:
                line = proc.stdout.readline()
                if not line:
                    break
                lines.append(line)
                if line.startswith("Found 0 plugins"):     # printed after the types and GUI
                    break
            found = [ln for ln in lines if ln.startswith("Found ") and "LCM types" in ln]
            assert found and int(found[0].split()[1]) >= len(TYPES), "".join(lines)
            assert "CLASSPATH=" + str(lcmtypes.jar_path()) in lines[0]
            assert proc.poll() is None                     # still running
        finally:
            proc.send_signal(signal.SIGTERM)
            rc = proc.wait(timeout=15)
        assert rc == 128 + signal.SIGTERM


def test_spy_without_a_display_says_what_to_do():
    env = {"DISPLAY": "", "WAYLAND_DISPLAY": ""}
    r = run_tool("spy", "--no-build", env=env)
    assert r.returncode == 1 and "no display" in r.stderr and "--check" in r.stderr


def test_spy_missing_log():
    r = run_tool("spy", "--no-build", "--log", "/nonexistent.lcmlog", env={"DISPLAY": ":99"})
    assert r.returncode == 2 and "no such file" in r.stderr


@needs_xvfb
def test_spy_check_command():
    r = run_tool("spy", "--check", "--no-build", timeout=90)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "ok: lcm-spy decodes every marv type" in r.stdout
    for t in TYPES:
        assert t in r.stdout


@needs_xvfb
def test_lcm_spy_decodes_a_live_runs_log_played_by_lcm_logplayer(tmp_path):
    """The whole chain of the real clients: a live closed loop (SLCAN on a pty) recorded by
    lcm-logger, played back by lcm-logplayer, shown by lcm-spy: every channel of the log
    decoded, none undecodable."""
    import json

    import lcm

    scen = tmp_path / "line.json"
    scen.write_text(json.dumps({
        "name": "spy_live", "path": {"type": "circle", "r_m": 3.0}, "speed_mps": -0.35,
        "duration_s": 3, "method": "paper",
        "initial": {"x_m": 3.0, "y_m": 0.0, "heading_deg": 90.0, "gamma1_deg": 0.0,
                    "gamma2_deg": 0.0}}))
    url_run = f"udpm://239.255.76.67:{7900 + os.getpid() % 50}?ttl=0"
    env = dict(os.environ, MARV_NO_SETUP="1", PYTHONPATH=str(ROOT / "tools"))
    r = subprocess.run([sys.executable, "-m", "marvtools", "run", str(scen), "--bus", "pty",
                        "--out", str(tmp_path / "run"), "--lcm", url_run], capture_output=True,
                       text=True, env=env, cwd=ROOT, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    log = tmp_path / "run" / "run.lcmlog"
    channels = {ev.channel for ev in lcm.EventLog(str(log), "r")}
    assert set(lcmtypes.CHANNELS) <= channels, channels      # the log holds every channel
    url = spy.private_url()
    with spy.spy_session(lcmtypes.jar_path(), url) as s:
        player = subprocess.run([str(spy.lcm_tool("lcm-logplayer")), "-s", "4", "-l", url,
                                 str(log)], capture_output=True, text=True, timeout=60)
        assert player.returncode == 0, player.stderr
        rows = spy.wait_for_rows(s, set(lcmtypes.CHANNELS))
    by_channel = {row["channel"]: row for row in rows}
    for ch, t in lcmtypes.CHANNELS.items():
        assert ch in by_channel, (ch, rows)
        assert by_channel[ch]["type"] == t, by_channel[ch]
        assert by_channel[ch]["undecodable"] in ("0", ""), by_channel[ch]
        assert int(by_channel[ch]["messages"]) >= 1
