"""marvtools.guest: a Linux guest with a real vcan0 (SocketCAN) for the bus tests.

The tests that boot a guest skip, with the reason available() gives, where no backend works.
Each boot costs ~1-2 s (uml, kvm) or ~5 s (tcg, QEMU without KVM); the file stays < 60 s.
"""
from __future__ import annotations

import lzma
import os
import platform
import re
import shlex
import shutil
import subprocess
import sys
import textwrap
import time

import pytest

from marvtools import guest

SRC = guest._ROOT / "tests" / "guest"


@pytest.fixture(scope="module")
def backend() -> str:
    name, why = guest.available()
    if name is None:
        pytest.skip(f"no guest backend: {why}")
    return name


# --- without a guest -------------------------------------------------------------------------

def test_available_reports_every_backend_it_tried():
    name, why = guest.available()
    assert name in (None,) + guest.BACKENDS
    tried = guest.BACKENDS if name is None else guest.BACKENDS[:guest.BACKENDS.index(name) + 1]
    for b in tried:
        assert f"{b}:" in why, why
    assert guest.available() == (name, why)          # cached: same answer, fast
    with pytest.raises(guest.GuestError, match="unknown backend"):
        guest.available("vmware")


def test_available_is_fast_the_second_time():
    guest.available()
    t0 = time.monotonic()
    guest.available()
    assert time.monotonic() - t0 < 1.0


def test_command_script_quotes_env_and_skips_bad_names():
    script = guest._cmd_script("echo \"$A\"", "/tmp/a b", {"A": "x 'y' $z", "B-C": "no", "E": ""})
    assert "export A='x '\"'\"'y'\"'\"' $z'" in script
    assert "B-C" not in script and "export E=''" in script
    assert "cd '/tmp/a b' || exit 125" in script
    assert script.rstrip().endswith("exec /bin/sh -c 'echo \"$A\"'")


def test_vmlinux_is_found_inside_a_bzimage():
    elf = b"\x7fELF" + bytes(range(256)) * 40
    blob = b"MZ boot code \xfd7zXZ\x00 not a stream" + lzma.compress(elf) + b"\0" * 64
    assert guest.vmlinux_from_bzimage(blob) == elf
    with pytest.raises(guest.GuestError):
        guest.vmlinux_from_bzimage(b"no kernel here")


def test_cli_exits_77_without_a_backend(monkeypatch, capsys):
    monkeypatch.setattr(guest, "available", lambda backend="auto": (None, "uml: nope; kvm: nope"))
    assert guest.main(["--", "true"]) == 77
    assert "SKIP: " in capsys.readouterr().err


def _compile(src: str, out, *extra: str):
    if platform.machine() != "x86_64":
        pytest.skip("the XSAVE checks are x86-64 code")
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    r = subprocess.run([cc, "-std=gnu99", "-O2", "-Wall", "-Wextra", "-Werror", *extra,
                        "-o", str(out), str(SRC / src)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return out


def test_uml_xstate_shim_makes_a_short_setregset_work(tmp_path):
    """UML 6.1's ptrace path for vector registers, on the host: the host rejects a short
    SETREGSET where its XSAVE area is larger than UML's buffer; with the shim it round-trips."""
    prog = _compile("xstate_regset.c", tmp_path / "xstate_regset")
    plain = subprocess.run([str(prog)], capture_output=True, text=True, timeout=30)
    if plain.returncode == 77:
        pytest.skip(plain.stdout.strip())
    m = re.search(r"host XSAVE regset: (\d+) bytes; UML's buffer: (\d+) bytes", plain.stdout)
    assert m, plain.stdout
    host, uml = int(m.group(1)), int(m.group(2))
    if host > uml:      # e.g. AMX: this is what makes linux.uml panic with errno 14
        assert plain.returncode == 3 and "errno 14" in plain.stdout, plain.stdout
    else:
        assert plain.returncode == 0, plain.stdout
    shim, why = guest._uml_xstate_shim()
    assert shim is not None, why
    env = dict(os.environ, LD_PRELOAD=shim)
    r = subprocess.run([str(prog)], capture_output=True, text=True, timeout=30, env=env)
    assert r.returncode == 0 and "OK: short GETREGSET/SETREGSET round trip" in r.stdout, \
        r.stdout + r.stderr


# --- in a guest ------------------------------------------------------------------------------

def test_guest_threads_keep_their_own_vector_registers(backend, tmp_path):
    """Two threads of one guest process, each with its own value in ymm0 (and zmm16 where
    there is AVX-512), taking turns thousands of times: no check sees the other's value."""
    prog = _compile("xstate_threads.c", tmp_path / "xstate_threads", "-pthread")
    r = guest.run(shlex.quote(str(prog)), timeout=180)
    if r.returncode == 77:
        pytest.skip(r.output.strip())
    assert r.returncode == 0, r.output
    for reg in ("ymm0",) + (("zmm16",) if "zmm16:" in r.output else ()):
        m = re.search(reg + r": switches (\d+) checks (\d+) bad 0 0", r.output)
        # the threads really took turns (thousands of times), and every check was made
        assert m and int(m.group(1)) > 1000 and int(m.group(2)) == 8000000, r.output

def test_vcan0_is_up(backend):
    r = guest.run("cat /proc/net/can/version || ls /proc/net/can; ip -details link show vcan0",
                  timeout=120)
    assert r.returncode == 0, r.output
    assert r.backend == backend and 0 < r.boot_s < 60
    assert "vcan0:" in r.output and ",UP," in r.output and "vcan" in r.output.split("vcan0:")[1]


def test_socketcan_round_trip_with_python(backend, tmp_path):
    script = tmp_path / "can_rt.py"
    script.write_text(textwrap.dedent("""\
        import socket, struct
        fmt = "=IB3x8s"
        tx = socket.socket(socket.PF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
        tx.bind(("vcan0",))
        rx = socket.socket(socket.PF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
        rx.bind(("vcan0",))
        rx.settimeout(5)
        tx.send(struct.pack(fmt, 0x123, 4, bytes.fromhex("deadbeef")))
        can_id, dlc, data = struct.unpack(fmt, rx.recv(16))
        print(f"RX {can_id:03x} [{dlc}] {data[:dlc].hex()}")
    """))
    r = guest.run(f"{shlex.quote(sys.executable)} {shlex.quote(str(script))}", timeout=120)
    assert r.returncode == 0, r.output
    assert "RX 123 [4] deadbeef" in r.output


def test_exit_code_is_propagated(backend):
    assert guest.run("exit 3", timeout=120).returncode == 3


def test_env_cwd_output_stream_and_files_written_in_the_guest(backend, tmp_path):
    pieces: list[str] = []
    env = {"PATH": os.environ.get("PATH", "/usr/bin:/bin"), "MARV_X": "a b 'c' $d"}
    r = guest.run('echo "X=$MARV_X"; echo "PWD=$(pwd)"; echo "HOME=${HOME-unset}"; '
                  'echo written > made-in-guest.txt; echo err >&2',
                  cwd=str(tmp_path), env=env, timeout=120, on_output=pieces.append)
    assert r.returncode == 0, r.output
    assert "X=a b 'c' $d" in r.output
    assert f"PWD={tmp_path}" in r.output
    assert "HOME=unset" in r.output                  # env replaces the environment
    assert "err" in r.output                         # stderr is merged into the output
    assert "".join(pieces) == r.output
    assert (tmp_path / "made-in-guest.txt").read_text() == "written\n"


def test_timeout_kills_the_guest(backend):
    before = set(_guest_processes())     # guests of other runs on this machine are not ours
    t0 = time.monotonic()
    r = guest.run("sleep 300", timeout=12)
    assert r.timed_out and r.returncode == guest.EXIT_TIMEOUT
    assert time.monotonic() - t0 < 20
    left = [p for p in _guest_processes() if p not in before]
    assert not left, f"a guest process was left behind: {left}"


def _guest_processes() -> list[str]:
    found = []
    for pid in os.listdir("/proc"):
        if pid.isdigit() and int(pid) != os.getpid():
            try:
                with open(f"/proc/{pid}/cmdline", "rb") as fh:
                    cmd = fh.read().replace(b"\0", b" ").decode(errors="replace")
            except OSError:
                continue
            if "marv.ctl=" in cmd or ("linux.uml" in cmd and "marv-guest-" in cmd):
                found.append(f"{pid}: {cmd[:120]}")
    return found
