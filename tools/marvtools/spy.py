"""`tools/marv spy`: lcm-spy (from the lcm wheel) with marv's message types.

lcm-spy decodes a message when a class on its CLASSPATH has the message's fingerprint as its
static LCM_FINGERPRINT. marv's Java classes are generated at build time into
build/default/lcm_types/marv_lcm_types.jar (CMake target marv_lcm_types_jar, lcm_types/
CMakeLists.txt); this command builds that jar when it is missing or older than the .lcm
files, puts it on CLASSPATH and starts lcm-spy; with --log, lcm-logplayer-gui plays the log
onto the same LCM URL.

`--check` is a headless self-test: the jar holds every type of lcm_types/ with the fingerprint
the Python and C bindings use (read from the class files, and by reflection in a JVM, as
lcm-spy does), and lcm-spy started under Xvfb decodes one message of every type published on
a private udpm URL (ttl=0) and reports no undecodable messages. `--screenshot PNG` runs the
same session and saves the screen (docs/img/lcm-spy.png is made so).
"""
from __future__ import annotations

import argparse
import hashlib
import math
import os
import queue
import random
import re
import select
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import threading
import time
import zipfile
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Callable, Iterator

from marvtools import ROOT, VENV, build_dir, lcmtypes

JAR_TARGET = "marv_lcm_types_jar"
PROBE_SOURCE = Path(__file__).resolve().parent / "java" / "MarvSpyProbe.java"
#: lcm-spy's own jars (as the lcm-spy script of the wheel lists them), in share/java.
SPY_JARS = ("lcm.jar", "jchart2d-3.2.2.jar", "xmlgraphics-commons-1.3.1.jar", "jide-oss-2.9.7.jar")
MASK64 = (1 << 64) - 1


class SpyError(RuntimeError):
    """Something lcm-spy needs is missing (jar, JDK, display, Xvfb)."""


class SpyUsageError(SpyError):
    """The command line names something that is not there (exit 2)."""


# ---------------------------------------------------------------------------------------------
# Where things are
# ---------------------------------------------------------------------------------------------

def lcm_prefix() -> Path:
    """The lcm wheel's prefix (site-packages: bin/, share/java/, lib/)."""
    import lcm

    return Path(lcm.__file__).resolve().parent.parent


def lcm_java_dir() -> Path:
    return lcm_prefix() / "share" / "java"


def lcm_tool(name: str) -> Path:
    """lcm-spy, lcm-logplayer-gui, ...: the venv's entry point, else the wheel's script."""
    for candidate in (VENV / "bin" / name, lcm_prefix() / "bin" / name):
        if candidate.exists():
            return candidate
    raise SpyError(f"{name} not found (is the lcm wheel installed in .venv? run tools/marv setup)")


def spy_jars() -> list[Path]:
    d = lcm_java_dir()
    jars = [d / j for j in SPY_JARS]
    missing = [j.name for j in jars if not j.exists()]
    if missing:
        raise SpyError(f"{d}: missing {', '.join(missing)} (the lcm wheel ships them)")
    return jars


def classpath(*parts: Path | str) -> str:
    return os.pathsep.join(str(p) for p in parts)


# ---------------------------------------------------------------------------------------------
# The jar of marv's types
# ---------------------------------------------------------------------------------------------

def lcm_files() -> list[Path]:
    return sorted((ROOT / "lcm_types").glob("*.lcm"))


def jar_is_stale(jar: Path) -> bool:
    if not jar.exists():
        return True
    newest = max((f.stat().st_mtime for f in lcm_files()), default=0.0)
    return jar.stat().st_mtime < newest


def ensure_jar(say: Callable[[str], None] = print) -> Path:
    """The jar of marv's Java types, built with CMake when missing or older than *.lcm."""
    jar = lcmtypes.jar_path()
    if not jar_is_stale(jar):
        return jar
    build = build_dir()
    if not (build / "CMakeCache.txt").exists():
        raise SpyError(f"{build} is not configured (run tools/marv build)")
    if shutil.which("cmake") is None:
        raise SpyError("cmake not found (run tools/marv setup)")
    say(f"building {jar.name} (cmake --build {build} --target {JAR_TARGET})")
    p = subprocess.run(["cmake", "--build", str(build), "--target", JAR_TARGET],
                       capture_output=True, text=True)
    if p.returncode != 0:
        out = (p.stdout + p.stderr).strip()
        if "unknown target" in out or "No rule to make target" in out:
            raise SpyError(f"the build has no target {JAR_TARGET}: no JDK was found when "
                           f"{build} was configured (install default-jdk-headless, then "
                           "tools/marv build --reconfigure)")
        raise SpyError(f"building {JAR_TARGET} failed:\n{out[-2000:]}")
    if not jar.exists():
        raise SpyError(f"{JAR_TARGET} built but {jar} is not there")
    return jar


# ---------------------------------------------------------------------------------------------
# Fingerprints: Python, C, Java
# ---------------------------------------------------------------------------------------------

def rotate_hash(base: int) -> int:
    """LCM's fingerprint of a type without nested LCM types: the base hash rotated left by 1."""
    base &= MASK64
    return ((base << 1) & MASK64) + (base >> 63)


def python_fingerprints() -> dict[str, int]:
    marv = lcmtypes.import_types()
    return {name: struct.unpack(">Q", getattr(marv, name)._get_packed_fingerprint())[0]
            for name in lcmtypes.CHANNELS.values()}


def c_fingerprints(build: Path | None = None) -> dict[str, int]:
    """From the generated C sources (build/.../lcm_types/c/marv_<type>.c): the base hash of
    __marv_<type>_hash_recursive, rotated (our types have no nested LCM types, which the
    parser checks)."""
    folder = (build or build_dir()) / "lcm_types" / "c"
    out = {}
    for name in lcmtypes.CHANNELS.values():
        src = folder / f"marv_{name}.c"
        if not src.exists():
            continue
        text = src.read_text()
        body = re.search(rf"__marv_{name}_hash_recursive\(const __lcm_hash_ptr \*p\)\s*\{{(.*?)\n\}}",
                         text, re.S)
        if body is None:
            raise SpyError(f"{src}: no __marv_{name}_hash_recursive() found")
        m = re.search(r"hash = \(uint64_t\)0x([0-9a-fA-F]+)LL", body.group(1))
        if m is None:
            raise SpyError(f"{src}: no base hash found")
        if re.search(r"__marv_\w+_hash_recursive\(&cp\)", body.group(1)):
            raise SpyError(f"{src}: nested LCM types are not supported by this check")
        out[name] = rotate_hash(int(m.group(1), 16))
    return out


def c_program_fingerprint(build: Path | None = None) -> int | None:
    """state_t's fingerprint as the C program check_lcm_types prints it (None if not built)."""
    exe = (build or build_dir()) / "lcm_types" / "check_lcm_types"
    if not exe.exists():
        return None
    p = subprocess.run([str(exe)], capture_output=True, text=True, timeout=30)
    m = re.search(r"fingerprint 0x([0-9a-f]{16})", p.stdout)
    return int(m.group(1), 16) if m else None


def _classfile_constant(data: bytes, field_name: str) -> int | None:
    """The ConstantValue (a long) of a static final field, read from a .class file."""
    pos = 8
    (count,) = struct.unpack_from(">H", data, pos)
    pos += 2
    pool: list[Any] = [None] * count
    i = 1
    sizes = {3: 4, 4: 4, 7: 2, 8: 2, 9: 4, 10: 4, 11: 4, 12: 4, 15: 3, 16: 2, 17: 4, 18: 4,
             19: 2, 20: 2}
    while i < count:
        tag = data[pos]
        pos += 1
        if tag == 1:
            (n,) = struct.unpack_from(">H", data, pos)
            pool[i] = data[pos + 2: pos + 2 + n].decode("utf-8", "replace")
            pos += 2 + n
        elif tag in (5, 6):
            pool[i] = struct.unpack_from(">q" if tag == 5 else ">d", data, pos)[0]
            pos += 8
            i += 1                          # longs and doubles take two slots
        elif tag in sizes:
            pos += sizes[tag]
        else:
            raise ValueError(f"unknown constant pool tag {tag}")
        i += 1
    pos += 6                                # access_flags, this_class, super_class
    (n_if,) = struct.unpack_from(">H", data, pos)
    pos += 2 + 2 * n_if
    (n_fields,) = struct.unpack_from(">H", data, pos)
    pos += 2
    for _ in range(n_fields):
        _, name_idx, _, n_attr = struct.unpack_from(">HHHH", data, pos)
        pos += 8
        for _ in range(n_attr):
            a_name, a_len = struct.unpack_from(">HI", data, pos)
            pos += 6
            if pool[name_idx] == field_name and pool[a_name] == "ConstantValue":
                (idx,) = struct.unpack_from(">H", data, pos)
                value = pool[idx]
                return int(value) & MASK64
            pos += a_len
    return None


def classfile_fingerprints(jar: Path) -> dict[str, int]:
    """Fingerprints from the jar's class files (LCM_FINGERPRINT_BASE, rotated), no JVM."""
    out = {}
    with zipfile.ZipFile(jar) as z:
        for name in lcmtypes.CHANNELS.values():
            try:
                data = z.read(f"marv/{name}.class")
            except KeyError:
                continue
            base = _classfile_constant(data, "LCM_FINGERPRINT_BASE")
            if base is not None:
                out[name] = rotate_hash(base)
    return out


def jar_classes(jar: Path) -> set[str]:
    with zipfile.ZipFile(jar) as z:
        return {n[: -len(".class")].replace("/", ".") for n in z.namelist()
                if n.endswith(".class")}


def compile_probe() -> Path:
    """Compile MarvSpyProbe.java (once per source version) into the build tree; the folder."""
    javac = shutil.which("javac")
    if javac is None:
        raise SpyError("javac not found (install default-jdk-headless)")
    digest = hashlib.sha256(PROBE_SOURCE.read_bytes()).hexdigest()[:12]
    out = build_dir() / "marv_spy_probe" / digest
    if (out / "MarvSpyProbe.class").exists():
        return out
    tmp = Path(tempfile.mkdtemp(prefix="probe-", dir=out.parent if out.parent.exists() else None))
    try:
        p = subprocess.run([javac, "-nowarn", "-d", str(tmp), "-cp",
                            classpath(*spy_jars()), str(PROBE_SOURCE)],
                           capture_output=True, text=True, timeout=120)
        if p.returncode != 0:
            raise SpyError(f"javac {PROBE_SOURCE.name} failed:\n{p.stderr.strip()}")
        out.parent.mkdir(parents=True, exist_ok=True)
        try:
            tmp.rename(out)
        except OSError:                     # compiled concurrently by another process
            shutil.rmtree(tmp, ignore_errors=True)
    finally:
        if tmp.exists() and tmp != out:
            shutil.rmtree(tmp, ignore_errors=True)
    return out


def java_fingerprints(jar: Path) -> dict[str, int]:
    """LCM_FINGERPRINT of every class, read by reflection in a JVM (as lcm-spy reads it)."""
    java = shutil.which("java")
    if java is None:
        raise SpyError("java not found (install default-jdk-headless)")
    probe = compile_probe()
    names = [f"marv.{n}" for n in lcmtypes.CHANNELS.values()]
    p = subprocess.run([java, "-cp", classpath(probe, jar, lcm_java_dir() / "lcm.jar"),
                        "MarvSpyProbe", "fingerprints", *names],
                       capture_output=True, text=True, timeout=60)
    if p.returncode != 0:
        raise SpyError(f"reading the fingerprints in Java failed:\n{p.stderr.strip()}")
    return {m.group(1).split(".", 1)[1]: int(m.group(2), 16)
            for m in re.finditer(r"^FP (\S+) ([0-9a-f]{16})$", p.stdout, re.M)}


# ---------------------------------------------------------------------------------------------
# Headless lcm-spy: Xvfb + the probe
# ---------------------------------------------------------------------------------------------

def private_url() -> str:
    """A udpm URL of its own (random port, ttl=0): a check does not see, nor disturb, others."""
    return f"udpm://239.255.76.67:{random.randint(20000, 60000)}?ttl=0"


@contextmanager
def xvfb(width: int = 1280, height: int = 800) -> Iterator[str]:
    """Start Xvfb on a free display; yields ':N'."""
    exe = shutil.which("Xvfb")
    if exe is None:
        raise SpyError("Xvfb not found (apt-get install xvfb)")
    rfd, wfd = os.pipe()
    proc = subprocess.Popen([exe, "-displayfd", str(wfd), "-screen", "0",
                             f"{width}x{height}x24", "-nolisten", "tcp", "-noreset"],
                            pass_fds=(wfd,), stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    os.close(wfd)
    try:
        ready, _, _ = select.select([rfd], [], [], 15)
        number = os.read(rfd, 64).decode().strip() if ready else ""
        if not number:
            proc.kill()
            err = proc.communicate(timeout=5)[1].decode(errors="replace").strip()
            raise SpyError(f"Xvfb did not start: {err[-500:] or 'no display number'}")
        yield f":{number}"
    finally:
        os.close(rfd)
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


class SpySession:
    """lcm-spy (lcm.spy.Spy) running inside the probe's JVM on an X display."""

    def __init__(self, jar: Path, url: str, display: str):
        java = shutil.which("java")
        if java is None:
            raise SpyError("java not found (install default-jdk-headless)")
        probe = compile_probe()
        env = dict(os.environ, DISPLAY=display)
        env.pop("CLASSPATH", None)
        self.proc = subprocess.Popen(
            [java, "-Djava.net.preferIPv4Stack=true", "-Xmx256m", "-cp",
             classpath(probe, *spy_jars(), jar), "MarvSpyProbe", "spy", url],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
            text=True, env=env)
        self.lines: queue.Queue[str | None] = queue.Queue()
        self.output: list[str] = []
        self.errors: list[str] = []
        threading.Thread(target=self._pump, args=(self.proc.stdout, True), daemon=True).start()
        threading.Thread(target=self._pump, args=(self.proc.stderr, False), daemon=True).start()

    def _pump(self, stream: Any, is_stdout: bool) -> None:
        for line in stream:
            line = line.rstrip("\n")
            if is_stdout:
                self.output.append(line)
                self.lines.put(line)
            else:
                self.errors.append(line)
        if is_stdout:
            self.lines.put(None)

    def expect(self, predicate: Callable[[str], bool], timeout: float) -> str:
        end = time.monotonic() + timeout
        while True:
            left = end - time.monotonic()
            if left <= 0:
                raise SpyError(f"lcm-spy: no answer within {timeout:g} s; its output: "
                               f"{self.transcript()}")
            try:
                line = self.lines.get(timeout=left)
            except queue.Empty:
                continue
            if line is None:
                raise SpyError(f"lcm-spy exited (status {self.proc.wait()}); its output: "
                               f"{self.transcript()}")
            if predicate(line):
                return line

    def transcript(self) -> str:
        errs = [e for e in self.errors if not e.startswith(("ClassDiscoverer", " "))]
        return " | ".join((self.output + errs)[-12:]) or "(none)"

    def send(self, command: str) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()

    def types_found(self) -> int | None:
        for line in self.output:
            m = re.match(r"Found (\d+) LCM types", line)
            if m:
                return int(m.group(1))
        return None

    def rows(self) -> list[dict[str, str]]:
        self.send("DUMP")
        rows = []
        while True:
            line = self.expect(lambda s: s.startswith(("ROW ", "END")), 10)
            if line == "END":
                return rows
            channel, type_name, count, bad = (line[4:].split("\t") + ["", "", "", ""])[:4]
            rows.append({"channel": channel, "type": type_name, "messages": count,
                         "undecodable": bad})

    def open_row(self, row: int) -> None:
        self.send(f"OPEN {row}")
        self.expect(lambda s: s.startswith("OPEN "), 10)

    def screenshot(self, png: Path) -> None:
        self.send(f"SHOT {png}")
        self.expect(lambda s: s == "SHOT done", 20)

    def close(self) -> None:
        if self.proc.poll() is None:
            try:
                self.send("QUIT")
                self.proc.wait(timeout=5)
            except (OSError, subprocess.TimeoutExpired):
                self.proc.kill()
                self.proc.wait()


@contextmanager
def spy_session(jar: Path, url: str, display: str | None = None) -> Iterator[SpySession]:
    """lcm-spy on its own Xvfb display (or on `display`), ready to receive."""
    if display is None:
        with xvfb() as d, spy_session(jar, url, d) as s:
            yield s
        return
    s = SpySession(jar, url, display)
    try:
        s.expect(lambda line: line == "READY", 30)
        yield s
    finally:
        s.close()


def sample_messages() -> list[tuple[str, bytes]]:
    """One plausible message of every marv type on its channel (for the check and the docs)."""
    import json
    import math

    marv = lcmtypes.import_types()
    info = marv.run_info_t()
    info.utime, info.scenario_name, info.method, info.source = 0, "spy_check", "paper", "batch"
    info.scenario_json = json.dumps({"name": "spy_check", "path": {"type": "lemniscate",
                                                                   "a_m": 2.0}})
    s = marv.state_t()
    s.utime, s.t_s, s.n_trailers, s.n_elements = 1_000_000, 1.0, 2, 3
    s.x, s.y, s.psi = [1.5, 0.8, 0.1], [-1.0, -1.1, -1.3], [0.1, 0.15, 0.3]
    s.gamma = [-0.05, -0.15]
    s.u0, s.w0, s.wheel_left_mps, s.wheel_right_mps = -0.35, 0.1, -0.33, -0.37
    s.xc, s.yc, s.jackknife = -0.1, -1.36, False
    c = marv.ctrl_status_t()
    c.utime, c.t_s, c.mode, c.fault = 1_000_000, 1.0, 1, 0
    c.K1, c.K2, c.ku, c.kw = 0.8, 0.8, 4.0, 4.0
    c.cross_track_m, c.u0ref, c.w0ref = 0.02, -0.36, math.radians(6)
    c.path_param, c.xd, c.yd = 1.2, -0.1, -1.34
    w = marv.wheel_cmd_t()
    w.utime, w.t_s, w.left_mps, w.right_mps, w.enable, w.counter = 1_000_000, 1.0, -0.33, -0.38, True, 10
    f = marv.can_frame_t()
    f.utime, f.id, f.len, f.data, f.rx = 1_000_000, 0x101, 4, b"\x01\x02\x03\x04\0\0\0\0", False
    return [("MARV_RUN_INFO", info.encode()), ("MARV_STATE", s.encode()),
            ("MARV_CTRL_STATUS", c.encode()), ("MARV_WHEEL_CMD", w.encode()),
            ("MARV_CAN", f.encode())]


def publish(url: str, messages: list[tuple[str, bytes]], repeat: int = 5,
            period_s: float = 0.05) -> None:
    import lcm

    lc = lcm.LCM(url)
    for _ in range(repeat):
        for channel, data in messages:
            lc.publish(channel, data)
        time.sleep(period_s)


def wait_for_rows(session: SpySession, channels: set[str], timeout: float = 8.0
                  ) -> list[dict[str, str]]:
    end = time.monotonic() + timeout
    rows = session.rows()
    while {r["channel"] for r in rows} < channels and time.monotonic() < end:
        time.sleep(0.2)
        rows = session.rows()
    return rows


# ---------------------------------------------------------------------------------------------
# The command
# ---------------------------------------------------------------------------------------------

def check_fingerprints(jar: Path, say: Callable[[str], None]) -> list[str]:
    """Compare the jar's fingerprints with Python's and C's; returns the problems."""
    problems = []
    types = list(lcmtypes.CHANNELS.values())
    classes = jar_classes(jar)
    missing = [t for t in types if f"marv.{t}" not in classes]
    if missing:
        problems.append(f"{jar.name} lacks {', '.join(missing)}")
    py = python_fingerprints()
    c = c_fingerprints()
    cf = classfile_fingerprints(jar)
    jv = java_fingerprints(jar) if shutil.which("java") and shutil.which("javac") else {}
    prog = c_program_fingerprint()
    for t in types:
        seen = {"python": py.get(t), "C": c.get(t), "class file": cf.get(t), "java": jv.get(t)}
        if t == "state_t" and prog is not None:
            seen["check_lcm_types"] = prog
        have = {k: v for k, v in seen.items() if v is not None}
        if len(set(have.values())) != 1 or t not in py:
            problems.append(f"{t}: fingerprints differ: "
                            + ", ".join(f"{k} {v:016x}" for k, v in have.items()))
        else:
            say(f"  {t:14s} {py[t]:016x}  ({', '.join(have)})")
    return problems


def check_spy(jar: Path, say: Callable[[str], None]) -> list[str]:
    url = private_url()
    messages = sample_messages()
    expected = {ch: lcmtypes.CHANNELS[ch] for ch, _ in messages}
    with spy_session(jar, url) as s:
        n = s.types_found()
        publish(url, messages)
        rows = wait_for_rows(s, set(expected))
    problems = []
    if n is None or n < len(lcmtypes.CHANNELS):
        problems.append(f"lcm-spy found {n} LCM types on its classpath, "
                        f"expected at least {len(lcmtypes.CHANNELS)}")
    by_channel = {r["channel"]: r for r in rows}
    for ch, t in expected.items():
        r = by_channel.get(ch)
        if r is None:
            problems.append(f"lcm-spy did not see channel {ch}")
        elif r["type"] != t or r["undecodable"] not in ("0", ""):
            problems.append(f"lcm-spy shows {ch} as type '{r['type']}' with "
                            f"{r['undecodable']} undecodable messages (expected {t}, 0)")
        else:
            say(f"  {ch:17s} {r['type']:14s} {r['messages']:>3s} messages, 0 undecodable")
    return problems


def run_check(no_build: bool = False) -> int:
    say = print
    try:
        jar = lcmtypes.jar_path() if no_build else ensure_jar(say)
        if not jar.exists():
            raise SpyError(f"{jar} does not exist (run without --no-build)")
        say(f"[spy check] jar {jar}")
        say("[spy check] fingerprints (Python = C = Java):")
        problems = check_fingerprints(jar, say)
        say("[spy check] lcm-spy under Xvfb, a message of every type on a private URL:")
        problems += check_spy(jar, say)
    except (SpyError, lcmtypes.TypesNotBuilt) as exc:
        print(f"tools/marv spy --check: FAILED: {exc}", file=sys.stderr)
        return 1
    for p in problems:
        print(f"tools/marv spy --check: FAILED: {p}", file=sys.stderr)
    if problems:
        return 1
    say("[spy check] ok: lcm-spy decodes every marv type")
    return 0


class _Publisher(threading.Thread):
    """Publishes until stopped: a log in a loop with its own timing, or the sample messages
    with a running clock (so lcm-spy shows rates and moving values)."""

    def __init__(self, url: str, log: Path | None):
        super().__init__(daemon=True)
        self.url, self.log = url, log
        self.stop = threading.Event()
        self.sent = 0

    def run(self) -> None:
        import lcm

        lc = lcm.LCM(self.url)
        if self.log is not None:
            while not self.stop.is_set():
                t_wall0, t_log0 = time.monotonic(), None
                for ev in lcm.EventLog(str(self.log), "r"):
                    if self.stop.is_set():
                        return
                    t_log0 = ev.timestamp if t_log0 is None else t_log0
                    due = (ev.timestamp - t_log0) / 1e6 - (time.monotonic() - t_wall0)
                    if due > 0:
                        time.sleep(min(due, 1.0))
                    lc.publish(ev.channel, ev.data)
                    self.sent += 1
            return
        marv = lcmtypes.import_types()
        k = 0
        while not self.stop.is_set():
            for channel, data in sample_messages():
                if channel == "MARV_STATE":
                    s = marv.state_t.decode(data)
                    s.t_s = k * 0.1
                    s.utime = int(s.t_s * 1e6)
                    s.gamma = [0.3 * math.sin(0.3 * s.t_s), -0.5 * math.sin(0.3 * s.t_s + 0.4)]
                    data = s.encode()
                lc.publish(channel, data)
                self.sent += 1
            k += 1
            time.sleep(0.1)


def take_screenshot(png: Path, log: Path | None, no_build: bool = False,
                    open_channel: str | None = "MARV_STATE", crop: bool = True) -> Path:
    """lcm-spy under Xvfb receiving the log (or sample messages), a viewer open; a PNG."""
    if log is not None and not log.is_file():
        raise SpyUsageError(f"{log}: no such file")
    jar = lcmtypes.jar_path() if no_build else ensure_jar()
    url = private_url()
    png = png.resolve()
    png.parent.mkdir(parents=True, exist_ok=True)
    with xvfb(1520, 640) as display, spy_session(jar, url, display) as s:
        pub = _Publisher(url, log)
        pub.start()
        try:
            time.sleep(2.5)
            rows = wait_for_rows(s, set())
            if not rows:
                raise SpyError("lcm-spy received nothing")
            if open_channel is not None:
                for k, r in enumerate(rows):
                    if r["channel"] == open_channel:
                        s.open_row(k)
                        break
            time.sleep(2.5)
            s.screenshot(png)
        finally:
            pub.stop.set()
            pub.join(timeout=5)
    if crop:
        _crop_to_content(png)
    return png


def _crop_to_content(png: Path) -> None:
    from PIL import Image

    img = Image.open(png).convert("RGB")
    # Xvfb's root window is black; keep the windows' bounding box
    mask = img.convert("L").point(lambda v: 255 if v > 8 else 0)
    box = mask.getbbox()
    if box:
        img.crop(box).save(png)


def launch(log: Path | None, url: str | None, no_build: bool) -> int:
    if log is not None and not log.is_file():
        raise SpyUsageError(f"{log}: no such file")
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise SpyError("no display (DISPLAY is not set): lcm-spy is a GUI. Run it on a "
                       "desktop, under `xvfb-run -a tools/marv spy`, or use `tools/marv spy "
                       "--check` for the headless self-test")
    jar = lcmtypes.jar_path() if no_build else ensure_jar()
    env = dict(os.environ)
    env["CLASSPATH"] = classpath(jar, *[p for p in env.get("CLASSPATH", "").split(os.pathsep) if p])
    if url:
        env["LCM_DEFAULT_URL"] = url
    spy_cmd = [str(lcm_tool("lcm-spy"))] + (["--lcm-url", url] if url else [])
    print(f"lcm-spy with CLASSPATH={env['CLASSPATH']}"
          + (f" on {url}" if url else f" on {env.get('LCM_DEFAULT_URL', 'the default URL')}"),
          flush=True)
    children = [subprocess.Popen(spy_cmd, env=env)]
    if log is not None:
        player = [str(lcm_tool("lcm-logplayer-gui"))] + (["--lcm-url", url] if url else [])
        children.append(subprocess.Popen(player + [str(log)], env=env))
        print(f"lcm-logplayer-gui {log} (press Play in its window)", flush=True)

    def stop(signum: int, _frame: Any) -> None:
        for c in children:
            if c.poll() is None:
                c.terminate()
        raise SystemExit(128 + signum)

    old = signal.signal(signal.SIGTERM, stop)
    try:
        rc = children[0].wait()
    except KeyboardInterrupt:
        rc = 0
    finally:
        signal.signal(signal.SIGTERM, old)
        for c in children:
            if c.poll() is None:
                c.terminate()
                try:
                    c.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    c.kill()
    return rc


def _check_log(log: Path) -> None:
    """A log to play must be a whole LCM log: a missing, unreadable or truncated one is a
    usage error (exit 2) before any window opens."""
    from marvtools import logread

    if not log.is_file():
        raise SpyUsageError(f"{log}: no such file")
    try:
        data = log.read_bytes()
    except OSError as exc:
        raise SpyUsageError(f"{log}: cannot read: {exc.strerror}") from None
    scanned, end, problem = logread.scan_events(data)
    if not scanned:
        raise SpyUsageError(f"{log}: not an LCM log: no complete event in its {len(data)} "
                            f"bytes ({problem})")
    if problem:
        raise SpyUsageError(f"{log}: truncated or corrupt log: {problem}; {len(scanned)} good "
                            f"events (bytes 0..{end} of {len(data)}); lcm-logplayer-gui would "
                            "stop at the damage")


def main(args: argparse.Namespace) -> int:
    """`tools/marv spy`."""
    try:
        if args.log:
            _check_log(Path(args.log))
        if args.check:
            return run_check(no_build=args.no_build)
        if args.screenshot:
            png = take_screenshot(Path(args.screenshot), Path(args.log) if args.log else None,
                                  no_build=args.no_build)
            print(png)
            return 0
        return launch(Path(args.log) if args.log else None, args.lcm_url, args.no_build)
    except SpyUsageError as exc:
        print(f"tools/marv spy: error: {exc}", file=sys.stderr)
        return 2
    except (SpyError, lcmtypes.TypesNotBuilt) as exc:
        print(f"tools/marv spy: error: {exc}", file=sys.stderr)
        return 1
