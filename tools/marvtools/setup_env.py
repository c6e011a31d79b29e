"""The set-up: the one place that installs what marv needs. Standard library only.

It runs with the system Python (before .venv exists) each time a command that needs the
environment starts (demo, test, build, ...), and as `tools/marv setup`. Steps, in order:

1. Debian packages: one `dpkg-query` call checks DEBIAN_PACKAGES (plus a JDK when `javac` is
   missing); only missing ones are installed, with one `apt-get update` before
   `apt-get install` (as root, or through sudo). MARV_SKIP_APT=1 skips this step.
2. Python: `.venv/` is created with `python -m venv` if missing; `pip install -r
   tools/requirements.txt` runs only when the file's SHA-256 differs from the stamp in .venv;
   marvtools is installed into .venv (a `marvtools.pth` naming tools/, see install_marvtools),
   so that any process of .venv imports it, e.g. `.venv/bin/dask scheduler` and `dask worker`.
3. CMake configure of build/default with the `default` preset, only if it is not configured.
4. Build with the `default` preset (ninja: a no-op when nothing changed).

Everything present: well under a second (the slowest part is the no-op build). Each step
prints one line; a failure names the step, shows the end of its log (build/setup-logs/) and
says what to do.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

from marvtools import ROOT, VENV, build_dir, venv_python

#: Debian packages of the whole project (later issues' needs included, so there is one place):
#: build tools, Check, SocketCAN tools, user-mode Linux (vcan where the host kernel has no
#: CAN), a Java runtime for lcm-spy (default-jre, not only -headless: lcm-spy's window needs
#: the AWT X11 libraries, which the headless runtime leaves out), the Cortex-M toolchain and emulator, GLib for LCM's CMake
#: package, venv for .venv, Xvfb (+ xauth for xvfb-run) for headless lcm-spy, and qemu-system-x86
#: + busybox-static for the KVM guest of marvtools.guest (vcan where UML cannot run), and
#: Chromium (+ a font, as apt runs without recommends) for the headless-browser check of the
#: reports (marvtools.browser); clang with its libFuzzer/sanitizer runtimes, cppcheck (MISRA
#: addon), clang-tidy and valgrind for the reliability checks of the suite (tests/fuzz, ...).
DEBIAN_PACKAGES: tuple[str, ...] = (
    "build-essential", "cmake", "ninja-build", "pkg-config", "check",
    "can-utils", "iproute2", "user-mode-linux", "qemu-system-x86", "busybox-static",
    "default-jre-headless", "default-jre",
    "gcc-arm-none-eabi", "libnewlib-arm-none-eabi", "qemu-system-arm",
    "libglib2.0-dev", "python3-venv", "xvfb", "xauth",
    "chromium", "fonts-dejavu-core",
    "clang", "libclang-rt-14-dev", "cppcheck", "clang-tidy", "valgrind",
)
#: Installed only when there is no `javac` (the Java bindings of the LCM types need one).
JDK_PACKAGE = "default-jdk-headless"

REQUIREMENTS = ROOT / "tools" / "requirements.txt"
STAMP_NAME = ".marv-requirements.sha256"
LOG_DIR = ROOT / "build" / "setup-logs"

# dpkg status letters (second character of ${db:Status-Abbrev}) that mean "usable":
# i = installed, W = triggers awaited, t = triggers pending.
_DPKG_OK = frozenset("iWt")


class SetupError(Exception):
    """A set-up step failed; `step` names it and `hint` says what to do."""

    def __init__(self, step: str, message: str, hint: str = "", log: Path | None = None):
        super().__init__(message)
        self.step = step
        self.message = message
        self.hint = hint
        self.log = log


def say(step: str, text: str, end: str = "\n") -> None:
    print(f"[setup] {step}: {text}", end=end, flush=True)


def _rel(path: Path) -> str:
    try:
        return str(path.relative_to(ROOT))
    except ValueError:
        return str(path)


def _tail(path: Path, lines: int = 25) -> str:
    try:
        text = [ln for ln in path.read_text(errors="replace").splitlines()
                if not ln.startswith("Requirement already satisfied")]
    except OSError:
        return ""
    return "\n".join(text[-lines:])


def _run_logged(step: str, cmd: Sequence[str], log: Path, hint: str,
                env: dict[str, str] | None = None, cwd: Path = ROOT, mode: str = "w") -> None:
    """Run cmd with its output into log; raise SetupError with the log's end on failure."""
    log.parent.mkdir(parents=True, exist_ok=True)
    with open(log, mode) as fh:
        fh.write(f"$ {' '.join(cmd)}\n")
        fh.flush()
        try:
            rc = subprocess.call(list(cmd), stdout=fh, stderr=subprocess.STDOUT, cwd=cwd,
                                 env=env, stdin=subprocess.DEVNULL)
        except FileNotFoundError as exc:
            raise SetupError(step, f"cannot run {cmd[0]}: {exc.strerror}", hint, log) from None
    if rc != 0:
        raise SetupError(step, f"`{' '.join(cmd)}` failed (exit {rc})", hint, log)


# ---------------------------------------------------------------------------------------------
# 1. Debian packages
# ---------------------------------------------------------------------------------------------

def wanted_packages(have_javac: bool) -> list[str]:
    pkgs = list(DEBIAN_PACKAGES)
    if not have_javac:
        pkgs.append(JDK_PACKAGE)
    return pkgs


def parse_dpkg_status(output: str) -> dict[str, bool]:
    """Parse `dpkg-query -W -f='${Package} ${db:Status-Abbrev}\\n'` output: name -> usable.

    A package listed more than once (several architectures) is usable if any line says so.
    """
    status: dict[str, bool] = {}
    for line in output.splitlines():
        parts = line.split(None, 1)
        if not parts:
            continue
        name = parts[0].split(":", 1)[0]          # strip an architecture qualifier
        abbrev = parts[1] if len(parts) > 1 else ""
        ok = len(abbrev) >= 2 and abbrev[1] in _DPKG_OK and abbrev[2:3] != "R"
        status[name] = status.get(name, False) or ok
    return status


def missing_packages(wanted: Iterable[str], dpkg_output: str) -> list[str]:
    """The packages of `wanted` that the dpkg-query output does not show as installed."""
    status = parse_dpkg_status(dpkg_output)
    return [p for p in wanted if not status.get(p, False)]


def query_dpkg(packages: Sequence[str]) -> str:
    """One dpkg-query call for all packages (unknown ones are simply absent from the output)."""
    proc = subprocess.run(["dpkg-query", "-W", "-f=${Package} ${db:Status-Abbrev}\n", *packages],
                          stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    return proc.stdout


def apt_prefix() -> list[str] | None:
    """[] as root, sudo otherwise (non-interactive without a terminal); None: neither."""
    if os.geteuid() == 0:
        return []
    if shutil.which("sudo"):
        return ["sudo"] if sys.stdin.isatty() else ["sudo", "-n"]
    return None


def step_debian(skip: bool = False) -> None:
    step = "debian packages"
    if skip or os.environ.get("MARV_SKIP_APT") == "1":
        say(step, "skipped (MARV_SKIP_APT=1 or --skip-apt)")
        return
    wanted = wanted_packages(shutil.which("javac") is not None)
    if shutil.which("dpkg-query") is None:
        say(step, "skipped: no dpkg-query here (not Debian/Ubuntu); install the equivalents of: "
                  + " ".join(wanted))
        return
    missing = missing_packages(wanted, query_dpkg(wanted))
    if not missing:
        say(step, "ok")
        return
    install_cmd = "apt-get update && apt-get install -y " + " ".join(missing)
    prefix = apt_prefix()
    if prefix is None:
        raise SetupError(step, "missing: " + " ".join(missing),
                         f"run as root: {install_cmd}  (then run the command again)")
    log = LOG_DIR / "apt.log"
    t0 = time.monotonic()
    say(step, f"installing {len(missing)} missing ({' '.join(missing)})...", end="")
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    hint = f"check the network and apt sources, or run as root: {install_cmd}"
    try:
        _run_logged(step, [*prefix, "apt-get", "update"], log, hint, env=env)
        _run_logged(step, [*prefix, "apt-get", "install", "-y", "--no-install-recommends",
                           *missing], log, hint, env=env, mode="a")
    except SetupError:
        print(" failed", flush=True)
        raise
    still = missing_packages(missing, query_dpkg(missing))
    if still:
        print(" failed", flush=True)
        raise SetupError(step, "still missing after apt-get install: " + " ".join(still),
                         hint, log)
    print(f" ok ({time.monotonic() - t0:.0f} s)", flush=True)


# ---------------------------------------------------------------------------------------------
# 2. Python virtual environment
# ---------------------------------------------------------------------------------------------

def requirements_hash(path: Path = REQUIREMENTS) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def pip_needed(requirements: Path, stamp: Path) -> bool:
    """True when the stamp is missing or holds another hash than the requirements file's."""
    try:
        return stamp.read_text().strip() != requirements_hash(requirements)
    except OSError:
        return True


def count_requirements(path: Path = REQUIREMENTS) -> int:
    n = 0
    for line in path.read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line and not line.startswith("-"):
            n += 1
    return n


def _venv_works(py: Path) -> bool:
    if not py.exists():
        return False
    try:
        return subprocess.call([str(py), "-c", "pass"], stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL) == 0
    except OSError:
        return False


def step_venv(reinstall: bool = False) -> None:
    step = "python venv"
    py = venv_python()
    created = False
    # A venv whose interpreter vanished (e.g. the system Python was upgraded) is recreated.
    if not py.exists() or not os.access(py, os.X_OK):
        log = LOG_DIR / "venv.log"
        say(step, f"creating {_rel(VENV)} with {sys.executable}...", end="")
        if VENV.exists():
            shutil.rmtree(VENV)
        try:
            _run_logged(step, [sys.executable, "-m", "venv", str(VENV)], log,
                        "install Debian's python3-venv (apt-get install python3-venv), "
                        "then run again")
        except SetupError:
            print(" failed", flush=True)
            raise
        print(" ok", flush=True)
        created = True
    stamp = VENV / STAMP_NAME
    if not (reinstall or created or pip_needed(REQUIREMENTS, stamp)):
        if install_marvtools(VENV, py):
            say(step, f"ok; marvtools installed ({_rel(marvtools_pth(VENV))} -> {_rel(TOOLS)})")
        else:
            say(step, "ok")
        return
    if not _venv_works(py):
        raise SetupError(step, f"{_rel(py)} does not run",
                         f"remove {_rel(VENV)} (rm -rf .venv) and run again")
    log = LOG_DIR / "pip.log"
    n = count_requirements(REQUIREMENTS)
    t0 = time.monotonic()
    say(step, f"installing {n} packages from {_rel(REQUIREMENTS)}...", end="")
    try:
        _run_logged(step, [str(py), "-m", "pip", "install", "--disable-pip-version-check",
                           "--no-input", "-r", str(REQUIREMENTS)], log,
                    "read pip's error above: a pin in tools/requirements.txt that cannot be "
                    "installed for this Python, or PyPI not reachable; fix it, run again")
    except SetupError:
        print(" failed", flush=True)
        raise
    stamp.write_text(requirements_hash(REQUIREMENTS) + "\n")
    print(f" ok ({time.monotonic() - t0:.0f} s)", flush=True)
    if install_marvtools(VENV, py):
        say(step, f"marvtools installed ({_rel(marvtools_pth(VENV))} -> {_rel(TOOLS)})")


# marvtools is "installed" into .venv as a path configuration file, site-packages/marvtools.pth,
# whose one path line is the checkout's tools/ folder: Python's `site` module adds it to
# sys.path at every start of .venv's interpreter, so `.venv/bin/dask scheduler`, `dask worker`
# and `.venv/bin/python` import marvtools without PYTHONPATH, from this checkout (its ROOT, its
# build tree: marvtools.build_dir()). That is what an editable install (`pip install -e .`)
# amounts to for a package at tools/marvtools, without its costs: pip's editable install needs a
# build backend in .venv (setuptools and, for setuptools < 70.1, wheel: on Debian 12's venv
# `pip install --no-build-isolation --no-deps -e .` fails with "invalid command 'bdist_wheel'",
# and Python 3.12's venv has no setuptools at all) or an index to fetch one from, 2-3 s of pip
# and egg-info files in the checkout. The .pth needs nothing, works offline, and checking it
# is one small file read, so it runs at each start (it also follows a moved checkout).
MARVTOOLS_PTH = "marvtools.pth"
TOOLS = ROOT / "tools"


def site_packages(venv: Path = VENV, py: Path | None = None) -> Path:
    """The site-packages folder of a venv: lib/python3.X/site-packages (asks the interpreter
    only when there is not exactly one such folder)."""
    found = sorted(venv.glob("lib/python3*/site-packages"))
    if len(found) == 1:
        return found[0]
    py = py or venv / "bin" / "python"
    try:
        out = subprocess.run([str(py), "-c",
                              "import sysconfig; print(sysconfig.get_path('purelib'))"],
                             capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError) as exc:
        raise SetupError("python venv", f"cannot find the site-packages of {_rel(venv)}: {exc}",
                         f"remove {_rel(venv)} (rm -rf .venv) and run again") from None
    return Path(out)


def marvtools_pth(venv: Path = VENV) -> Path:
    return site_packages(venv) / MARVTOOLS_PTH


def pth_text(tools: Path = TOOLS) -> str:
    return ("# marv's set-up (tools/marvtools/setup_env.py): the checkout's tools/ on sys.path\n"
            f"{tools.resolve()}\n")


def install_marvtools(venv: Path = VENV, py: Path | None = None, tools: Path = TOOLS) -> bool:
    """Make marvtools importable in the venv (site-packages/marvtools.pth, see above).

    Idempotent: False, and nothing written, when the file already names this tools/ folder.
    After writing, the venv's interpreter (without PYTHONPATH) must import marvtools from
    there, else SetupError.
    """
    pth = site_packages(venv, py) / MARVTOOLS_PTH
    want = pth_text(tools)
    try:
        if pth.read_text() == want:
            return False
    except OSError:
        pass
    pth.write_text(want)
    py = py or venv / "bin" / "python"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "MARV_ROOT")}
    r = subprocess.run([str(py), "-c", "import marvtools; print(marvtools.__file__)"],
                       capture_output=True, text=True, env=env, cwd="/")
    expected = tools.resolve() / "marvtools" / "__init__.py"
    if r.returncode != 0 or Path(r.stdout.strip()).resolve() != expected:
        pth.unlink(missing_ok=True)   # so that the next start tries again
        why = (r.stderr.strip().splitlines() or [r.stdout.strip()])[-1]
        raise SetupError("python venv",
                         f"marvtools is not importable from {_rel(tools)} in {_rel(venv)} after "
                         f"writing {_rel(pth)}: {why}",
                         f"remove {_rel(venv)} (rm -rf .venv) and run again")
    return True


# ---------------------------------------------------------------------------------------------
# 3./4. CMake configure and build
# ---------------------------------------------------------------------------------------------

def is_configured(preset: str) -> bool:
    b = build_dir(preset)
    return (b / "CMakeCache.txt").exists() and (b / "build.ninja").exists()


def preset_cache_variables(preset: str) -> dict[str, str]:
    """The cache variables CMakePresets.json gives the configure preset (with what it
    inherits); values that are not plain strings are left out."""
    try:
        doc = json.loads((ROOT / "CMakePresets.json").read_text())
    except (OSError, json.JSONDecodeError):
        return {}
    presets = {p.get("name"): p for p in doc.get("configurePresets", [])}
    out: dict[str, str] = {}

    def visit(name: str, depth: int = 0) -> None:
        p = presets.get(name)
        if p is None or depth > 8:
            return
        inh = p.get("inherits", [])
        for parent in ([inh] if isinstance(inh, str) else inh):
            visit(parent, depth + 1)
        for k, v in (p.get("cacheVariables") or {}).items():
            if isinstance(v, str):
                out[k] = v
    visit(preset)
    return out


def stale_cache_variables(preset: str) -> list[str]:
    """The preset's cache variables whose value in the tree's CMakeCache.txt differs (a tree
    configured before the preset changed, e.g. the default preset's build type)."""
    try:
        cache = (build_dir(preset) / "CMakeCache.txt").read_text(errors="replace")
    except OSError:
        return []
    have: dict[str, str] = {}
    for line in cache.splitlines():
        if ":" in line and "=" in line and not line.startswith(("#", "//")):
            key, _, rest = line.partition(":")
            have[key] = rest.partition("=")[2]
    return [k for k, v in preset_cache_variables(preset).items() if k in have and have[k] != v]


def configure(preset: str = "default", force: bool = False, quiet: bool = True) -> None:
    step = "cmake configure"
    stale = stale_cache_variables(preset) if is_configured(preset) else []
    if stale and not force:
        say(step, f"{_rel(build_dir(preset))}: {', '.join(stale)} changed in CMakePresets.json: "
                  "configuring again")
    if not force and is_configured(preset) and not stale:
        if quiet:
            say(step, f"ok ({_rel(build_dir(preset))})")
        return
    if shutil.which("cmake") is None:
        raise SetupError(step, "cmake not found", "apt-get install cmake ninja-build")
    cmd = ["cmake", "--preset", preset]
    if force:  # a fresh configure (portable form of `cmake --fresh`)
        (build_dir(preset) / "CMakeCache.txt").unlink(missing_ok=True)
        shutil.rmtree(build_dir(preset) / "CMakeFiles", ignore_errors=True)
    hint = ("fix the error shown; `tools/marv setup` installs what is missing, "
            f"`rm -rf {_rel(build_dir(preset))}` starts the build folder anew")
    if quiet:
        log = LOG_DIR / f"configure-{preset}.log"
        say(step, f"{_rel(build_dir(preset))}...", end="")
        try:
            _run_logged(step, cmd, log, hint)
        except SetupError:
            print(" failed", flush=True)
            raise
        print(" ok", flush=True)
    else:
        if subprocess.call(cmd, cwd=ROOT) != 0:
            raise SetupError(step, f"`{' '.join(cmd)}` failed", hint)


def build(preset: str = "default", quiet: bool = True,
          targets: Sequence[str] | None = None) -> None:
    """Configure if needed, then build. quiet: output to a log, one line (for the set-up)."""
    step = f"build ({preset})"
    configure(preset, quiet=quiet)
    cmd = ["cmake", "--build", "--preset", preset]
    for t in targets or ():
        cmd += ["--target", t]
    hint = (f"fix the compile error, then run again (`tools/marv build --preset {preset}` "
            "shows the whole output)")
    t0 = time.monotonic()
    if quiet:
        log = LOG_DIR / f"build-{preset}.log"
        try:
            _run_logged(step, cmd, log, hint)
        except SetupError:
            say(step, "failed")
            raise
        say(step, f"ok ({time.monotonic() - t0:.1f} s)")
    else:
        if subprocess.call(cmd, cwd=ROOT) != 0:
            raise SetupError(step, f"`{' '.join(cmd)}` failed", hint)


# ---------------------------------------------------------------------------------------------
# Entry points
# ---------------------------------------------------------------------------------------------

@dataclass
class Options:
    skip_apt: bool = False
    reinstall_python: bool = False
    reconfigure: bool = False
    no_build: bool = False


def ensure(opts: Options | None = None) -> None:
    """All steps; raises SetupError. Marks the default build as done for the child process."""
    opts = opts or Options()
    step_debian(skip=opts.skip_apt)
    step_venv(reinstall=opts.reinstall_python)
    if opts.reconfigure:
        configure("default", force=True)
    if opts.no_build:
        configure("default")
        return
    build("default")
    os.environ["MARV_SETUP_BUILT"] = str(build_dir("default"))


def report(err: SetupError) -> None:
    print(f"[setup] FAILED at step '{err.step}': {err.message}", file=sys.stderr)
    if err.log is not None:
        tail = _tail(err.log)
        if tail:
            print(f"---- last lines of {_rel(err.log)} (the full log) ----\n{tail}\n----",
                  file=sys.stderr)
    if err.hint:
        print(f"[setup] what to do: {err.hint}", file=sys.stderr)


def ensure_or_report(opts: Options | None = None) -> int:
    try:
        ensure(opts)
    except SetupError as err:
        report(err)
        return 1
    except KeyboardInterrupt:
        print("\n[setup] interrupted", file=sys.stderr)
        return 130
    return 0


def build_if_needed(preset: str) -> None:
    """For commands that run in the venv: build the preset unless the set-up just did."""
    if preset == "default" and os.environ.get("MARV_SETUP_BUILT") == str(build_dir("default")):
        return
    build(preset)


def main(args: argparse.Namespace) -> int:
    """`tools/marv setup`."""
    t0 = time.monotonic()
    rc = ensure_or_report(Options(skip_apt=args.skip_apt, reinstall_python=args.reinstall_python,
                                  reconfigure=args.reconfigure, no_build=args.no_build))
    if rc == 0:
        print(f"[setup] ready ({time.monotonic() - t0:.1f} s)")
    return rc


def build_main(args: argparse.Namespace) -> int:
    """`tools/marv build`: configure if needed (or --reconfigure) and build, output shown."""
    try:
        if args.reconfigure:
            configure(args.preset, force=True, quiet=False)
        if args.preset == "default" and not args.target and not args.reconfigure and \
                os.environ.get("MARV_SETUP_BUILT") == str(build_dir("default")):
            print("build/default is up to date")
            return 0
        build(args.preset, quiet=False, targets=args.target)
    except SetupError as err:
        report(err)
        return 1
    return 0
