"""Bad input, program by program and sub-command by sub-command: a clear message and exit 2,
never a traceback, never a crash (issue 15, "Bad input"):
- bad arguments;
- malformed, binary or truncated scenario/mission files;
- a missing or down interface;
- an unreadable or truncated log;
- a report folder that does not exist.
Each row runs the real program (or `python -m marvtools SUB`, as tools/marv does once set up)
and checks the exit code, that the message names what is wrong, and that no Python traceback
or sanitizer/abort text appears.
"""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from marvtools import ROOT, build_dir

B = build_dir()
SIM = B / "sim_host" / "marv_sim"
CTL = B / "firmware" / "port" / "linux" / "marv_controller"
CODEC = B / "firmware" / "port" / "linux" / "marv_codec"
CHECK = B / "sim_host" / "marv_scenario_check"
SCEN = str(ROOT / "scenarios" / "paper_a_perp.json")


@pytest.fixture(scope="module")
def bad(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    d = tmp_path_factory.mktemp("bad")
    files = {
        "truncated.json": b'{"name": "x", "speed_mps": -0.35',
        "binary.json": bytes(range(256)) * 2,
        "wrongtype.json": b'{"name": 3}',
        "empty.json": b"",
        "garbage.lcmlog": b"this is not an LCM log, it is text" * 4,
        "truncated.lcmlog": b"",      # filled below: a real log cut in its last event
        "unreadable.lcmlog": b"",     # chmod 000 below (root can still read: skipped then)
    }
    for name, data in files.items():
        (d / name).write_bytes(data)
    # a real LCM log (two events), cut in the middle of the second
    import lcm

    log = lcm.EventLog(str(d / "whole.lcmlog"), "w", overwrite=True)
    log.write_event(0, "MARV_X", b"\x00" * 40)
    log.write_event(1000, "MARV_X", b"\x01" * 40)
    log.close()
    whole = (d / "whole.lcmlog").read_bytes()
    (d / "truncated.lcmlog").write_bytes(whole[:-20])
    (d / "unreadable.lcmlog").write_bytes(whole)
    os.chmod(d / "unreadable.lcmlog", 0)
    out = {k: str(d / k) for k in files}
    out["dir"] = str(d)
    out["nodir"] = str(d / "no" / "such" / "folder")
    return out


def _marv(*args: str, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, MARV_NO_SETUP="1", PYTHONPATH=str(ROOT / "tools"))
    return subprocess.run([sys.executable, "-m", "marvtools", *args], capture_output=True,
                          text=True, env=env, cwd=ROOT, timeout=timeout, stdin=subprocess.DEVNULL)


def _prog(exe: Path, *args: str, timeout: float = 30) -> subprocess.CompletedProcess[str]:
    if not exe.exists():
        pytest.skip(f"{exe.name} not built")
    return subprocess.run([str(exe), *args], capture_output=True, text=True, timeout=timeout,
                          stdin=subprocess.DEVNULL)


def _clear_exit_2(r: subprocess.CompletedProcess[str], *words: str) -> None:
    text = r.stdout + r.stderr
    assert r.returncode == 2, (r.returncode, text[-1500:])
    for bad_sign in ("Traceback", "AddressSanitizer", "Segmentation", "core dumped", "Aborted"):
        assert bad_sign not in text, text[-1500:]
    for w in words:
        assert w in text, (w, text[-1500:])


def _fill(arg: str, bad: dict[str, str]) -> str:
    for k, v in bad.items():
        arg = arg.replace("{" + k + "}", v)
    return arg


# --- the tools/marv sub-commands -------------------------------------------------------------

SCENARIO_COMMANDS = [
    ("sim", "{f}"),
    ("sweep", "{f}"),
    ("run", "{f} --bus pty"),
]


@pytest.mark.parametrize("sub,template", SCENARIO_COMMANDS)
@pytest.mark.parametrize("kind", ["truncated.json", "binary.json", "wrongtype.json",
                                  "empty.json"])
def test_subcommands_reject_broken_scenarios(bad, sub, template, kind):
    r = _marv(sub, *template.format(f=bad[kind]).split())
    _clear_exit_2(r, "scenario error", kind)


@pytest.mark.parametrize("args,words", [
    (["sim"], ["usage"]),
    (["sim", SCEN, "--method", "bogus"], ["unknown method 'bogus'"]),
    (["sweep", SCEN, "--workers", "0"], ["--workers"]),
    (["sweep", SCEN, "--methods", "bogus"], ["unknown method 'bogus'"]),
    (["sweep", "--merge", "{binary.json}", "--json", "{dir}/o.json"], ["not a sweep output"]),
    (["cases", "--set", "bogus"], ["unknown set 'bogus'"]),
    (["cases", "--set", "near", "--n", "-3"], ["--n"]),
    (["results", "--sets", "bogus"], ["unknown set 'bogus'"]),
    (["run", SCEN, "--bus", "pty", "--method", "bogus"], ["unknown method 'bogus'"]),
    (["run", SCEN, "--controller", "qemu-m4", "--method", "bogus"],
     ["unknown method 'bogus'"]),
    (["run", SCEN, "--bus", "nosuchcan0"], ["nosuchcan0"]),
    (["run", "{nodir}/x.json", "--bus", "pty"], ["No such file"]),
    (["plot", "{garbage.lcmlog}", "--out", "{dir}/p"], ["not an LCM log"]),
    (["plot", "{truncated.lcmlog}", "--out", "{dir}/p"], ["truncated"]),
    (["plot", "{nodir}/x.lcmlog", "--out", "{dir}/p"], ["no such file"]),
    (["animate", "{truncated.lcmlog}", "--out", "{dir}/a.gif"], ["truncated"]),
    (["animate", "{garbage.lcmlog}", "--out", "{dir}/a.gif"], ["not an LCM log"]),
    (["spy", "--log", "{truncated.lcmlog}", "--check"], ["truncated"]),
    (["spy", "--log", "{garbage.lcmlog}"], ["not an LCM log"]),
    (["spy", "--log", "{nodir}/x.lcmlog"], ["no such file"]),
    (["report", "{nodir}"], ["no such folder"]),
    (["browse", "{nodir}/r.html"], ["no such file"]),
    (["paper", "--bogus"], ["unrecognized arguments"]),
    (["bench", "--bogus"], ["unrecognized arguments"]),
    (["ablation", "--bogus"], ["unrecognized arguments"]),
    (["demo", "--live-duration", "abc"], ["--live-duration"]),
    (["test", "--preset", "nope"], ["--preset"]),
])
def test_subcommands_give_a_clear_error(bad, args, words):
    r = _marv(*[_fill(a, bad) for a in args])
    _clear_exit_2(r, *words)


def test_an_unreadable_log(bad):
    if os.geteuid() == 0:
        pytest.skip("root reads a file of mode 000")
    for sub in (["plot", bad["unreadable.lcmlog"], "--out", bad["dir"] + "/u"],
                ["spy", "--log", bad["unreadable.lcmlog"]]):
        _clear_exit_2(_marv(*sub), "unreadable.lcmlog")


# --- the C programs ----------------------------------------------------------------------------

@pytest.mark.parametrize("kind", ["truncated.json", "binary.json", "wrongtype.json",
                                  "empty.json"])
def test_programs_reject_broken_scenarios_and_missions(bad, kind):
    f = bad[kind]
    _clear_exit_2(_prog(SIM, "batch", f), "scenario error")
    _clear_exit_2(_prog(SIM, "live", f, "--bus", "pty"), "scenario error")
    _clear_exit_2(_prog(CHECK, f), "scenario error")
    _clear_exit_2(_prog(CTL, "--serial", "/dev/null", "--scenario", f), "scenario error")


@pytest.mark.parametrize("exe,args,words", [
    (SIM, [], ["usage"]),
    (SIM, ["bogus"], ["usage"]),
    (SIM, ["batch", SCEN, "--duration", "abc"], ["--duration"]),
    (SIM, ["batch", SCEN, "--method", "bogus"], ["unknown method"]),
    (CTL, [], ["--can IFACE or --serial DEV"]),
    (CTL, ["--bogus"], ["usage"]),
    (CODEC, ["encode", "NOPE"], ["unknown frame"]),
    (CODEC, ["decode", "zz"], ["usage"]),
])
def test_programs_reject_bad_arguments(exe, args, words):
    _clear_exit_2(_prog(exe, *args), *words)


@pytest.mark.parametrize("exe,args", [
    (SIM, ["live", SCEN, "--bus", "nosuchcan0"]),
    (SIM, ["live", SCEN, "--bus", "slcan:/dev/no-such-tty"]),
    (CTL, ["--can", "nosuchcan0", "--scenario", SCEN]),
    (CTL, ["--serial", "/dev/no-such-tty", "--scenario", SCEN]),
])
def test_programs_report_a_missing_interface(exe, args):
    r = _prog(exe, *args)
    _clear_exit_2(r, args[args.index("--bus") + 1].split(":")[-1] if "--bus" in args
                  else args[1])


def test_the_controller_takes_a_scenario_with_faults(bad):
    """"faults" is the simulator's key (docs/faults.md): the robot's program accepts the file
    and ignores it (it gets as far as its serial line)."""
    import json

    d = json.loads((ROOT / "scenarios" / "paper_a_perp.json").read_text())
    d["faults"] = {"seed": 1, "inject": ["loss:dir=sensor,p=0.1"]}
    f = Path(bad["dir"]) / "withfaults.json"
    f.write_text(json.dumps(d))
    r = _prog(CTL, "--serial", "/dev/no-such-tty", "--scenario", str(f))
    _clear_exit_2(r, "no serial device")
    assert "unknown key" not in r.stderr
