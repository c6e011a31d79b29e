"""`tools/marv lint`: static analysis of firmware/ (docs/static-analysis.md).

Three checkers, each with its configuration kept in the repository:

- cppcheck with its MISRA C:2012 addon on the code that runs on the robot's microcontroller:
  the core (firmware/src, firmware/include) and the Cortex-M port (firmware/port/cortex-m), as
  C99. Rules disapplied for the whole code base, each with its reason, are in
  firmware/misra-deviations.txt; any other deviation is an inline suppression at the line,
  `/* cppcheck-suppress misra-c2012-X.Y ; reason */`, on the line before the finding.
- cppcheck (warning, style, performance, portability; no MISRA) on the hosted parts of
  firmware/: the Linux port (firmware/port/linux, C11) and the mission loader
  (firmware/mission), which are POSIX programs and libraries, not MISRA's embedded scope.
- clang-tidy with firmware/.clang-tidy on every firmware/ file that the host tree compiles
  (the core, the Linux port, the mission loader), from build/<preset>/compile_commands.json.

Exit 0 when no checker reports a finding, 1 when one does (each finding printed as
file:line: checker: id: message), 2 when a checker is missing or cannot run.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

from marvtools import ROOT, build_dir

FIRMWARE = ROOT / "firmware"
MISRA_DEVIATIONS = FIRMWARE / "misra-deviations.txt"
#: Deviations of the fixed-point configuration only (a board whose defines have MARV_FIXED=1).
MISRA_DEVIATIONS_FIXED = FIRMWARE / "misra-deviations-fixed.txt"
CLANG_TIDY_CONFIG = FIRMWARE / ".clang-tidy"
TEMPLATE = "{file}:{line}:{severity}:{id}:{message}"


class LintError(Exception):
    """A checker is missing or could not run (exit 2)."""


@dataclass(frozen=True)
class Finding:
    checker: str
    file: str
    line: int
    rule: str
    message: str

    def __str__(self) -> str:
        return f"{self.file}:{self.line}: {self.checker}: {self.rule}: {self.message}"


def _rel(path: str | Path) -> str:
    try:
        return str(Path(path).resolve().relative_to(ROOT))
    except ValueError:
        return str(path)


def embedded_sources() -> list[Path]:
    """The C files that run on the microcontroller: the core and the Cortex-M port."""
    return sorted((FIRMWARE / "src").glob("*.c")) + \
        sorted((FIRMWARE / "port" / "cortex-m" / "src").glob("*.c"))


#: The boards the Cortex-M port is built for (firmware/port/cortex-m/CMakeLists.txt): each
#: configuration is checked with the macros that build defines, and each without the other
#: board's UART driver (one driver is linked per board). Without them cppcheck skips every
#: configuration that uses an undefined value (ConfigurationNotChecked): a file checked in
#: no configuration would pass unseen, so a skipped configuration is an error (exit 2).
BOARD_CONFIGS = {
    "mps2": (("MARV_BOARD_CPU_HZ=25000000u", "MARV_BOARD_MPS2=1", 'MARV_BOARD_NAME="mps2-an386"',
              'MARV_CPU_NAME="cortex-m4"', "MARV_FW_UART_BAUD=115200u", "__ARM_ARCH_7EM__=1"),
             "uart_nrf51.c"),
    "nrf51": (("MARV_BOARD_CPU_HZ=16000000u", "MARV_BOARD_NRF51=1", 'MARV_BOARD_NAME="microbit"',
               'MARV_CPU_NAME="cortex-m0plus"', "MARV_FW_UART_BAUD=115200u",
               "__ARM_ARCH_6M__=1", "MARV_FIXED=1"),   # the M0+ builds the fixed-point core
              "uart_cmsdk.c"),
}


def hosted_sources() -> list[Path]:
    """The hosted C files of firmware/: the Linux port and the mission loader."""
    return sorted((FIRMWARE / "port" / "linux").glob("*.c")) + \
        sorted((FIRMWARE / "mission" / "src").glob("*.c"))


def _tool(name: str) -> str:
    exe = shutil.which(name)
    if exe is None:
        raise LintError(f"{name} not found: the set-up installs it (Debian package {name}); "
                        "run `tools/marv setup`")
    return exe


def misra_addon() -> str:
    """cppcheck's MISRA addon: by name (cppcheck finds its own addons)."""
    return "misra"


def deviations(path: Path = MISRA_DEVIATIONS) -> list[str]:
    """The rule ids of the deviations file (its lines without comments and blank lines)."""
    try:
        text = path.read_text()
    except OSError as e:
        raise LintError(f"{path}: {e.strerror}") from None
    rules = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            m = re.fullmatch(r"misra-c2012-\d+\.\d+(?::([\w./-]+))?", line)
            if not m:
                raise LintError(f"{_rel(path)}: not a MISRA rule id (misra-c2012-X.Y, or "
                                f"misra-c2012-X.Y:path for one file): {line!r}")
            if m.group(1) and not (ROOT / m.group(1)).is_file():
                raise LintError(f"{_rel(path)}: {line!r} names no file of the repository")
            rules.append(line)
    return rules


def _parse_cppcheck(text: str, checker: str) -> list[Finding]:
    out = []
    for line in text.splitlines():
        m = re.match(r"^(.*?):(\d+):(\w+):([\w.-]+):(.*)$", line.strip())
        if not m:
            continue
        f, ln, sev, rule, msg = m.groups()
        if rule in ("ConfigurationNotChecked", "noValidConfiguration"):
            raise LintError(f"cppcheck did not check {_rel(f)}:{ln} in some configuration "
                            f"({msg.strip()}); the lint must define that macro")
        if rule in ("missingIncludeSystem", "checkersReport", "unmatchedSuppression") or \
                sev == "information":
            continue
        out.append(Finding(checker, _rel(f), int(ln), rule, msg.strip()))
    return out


def _cppcheck(files: Sequence[Path], includes: Sequence[Path], std: str, misra: bool,
              cache: Path | None, defines: Sequence[str] = (),
              extra_deviations: Sequence[str] = ()) -> list[Finding]:
    exe = _tool("cppcheck")
    cmd = [exe, f"--std={std}", "--enable=warning,style,performance,portability,information",
           "--inline-suppr", "--suppress=missingIncludeSystem", "--quiet",
           f"--template={TEMPLATE}", "--max-configs=1", "--error-exitcode=0"]
    cmd += [f"-I{p}" for p in includes]
    cmd += [f"-D{d}" for d in defines]
    # No --cppcheck-build-dir: cppcheck 2.10's cache does not redo a file when only the
    # comments or line numbers of a header it includes change, and its stale line numbers then
    # read as second declarations (21 false 8.5 findings once). `cache` is kept for a scratch
    # directory only.
    if cache is not None:
        cache.mkdir(parents=True, exist_ok=True)
    if misra:
        cmd += [f"--addon={misra_addon()}"]
        cmd += [f"--suppress={rule}" for rule in [*deviations(), *extra_deviations]]
    cmd += [_rel(f) for f in files]   # relative: a deviation names its file as rule:path
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    if r.returncode != 0:
        raise LintError(f"cppcheck failed (exit {r.returncode}): {(r.stderr or r.stdout)[-800:]}")
    if misra and "Bailing out from analysis" in r.stderr:
        raise LintError(f"cppcheck's MISRA addon did not run: {r.stderr[-800:]}")
    return _parse_cppcheck(r.stderr, "cppcheck-misra" if misra else "cppcheck")


def cppcheck_embedded(files: Sequence[Path] | None = None,
                      cache: Path | None = None) -> list[Finding]:
    """cppcheck + MISRA C:2012 on the core and the Cortex-M port (or on `files`), once per
    board configuration (BOARD_CONFIGS); a finding of both configurations is reported once."""
    includes = [FIRMWARE / "include", FIRMWARE / "port" / "cortex-m" / "include",
                FIRMWARE / "port" / "cortex-m" / "src"]
    seen: set[tuple[str, int, str]] = set()
    out: list[Finding] = []
    for board, (defines, other_uart) in BOARD_CONFIGS.items():
        todo = [f for f in (files if files is not None else embedded_sources())
                if Path(f).name != other_uart or files is not None]
        extra = deviations(MISRA_DEVIATIONS_FIXED) if "MARV_FIXED=1" in defines else []
        for f in _cppcheck(todo, includes, "c99", True,
                           None if cache is None else cache / board, defines, extra):
            if (f.file, f.line, f.rule) not in seen:
                seen.add((f.file, f.line, f.rule))
                out.append(f)
    return out


def cppcheck_hosted(files: Sequence[Path] | None = None,
                    cache: Path | None = None) -> list[Finding]:
    """cppcheck (no MISRA) on the Linux port and the mission loader (or on `files`)."""
    includes = [FIRMWARE / "include", FIRMWARE / "port" / "linux" / "include",
                FIRMWARE / "port" / "linux", FIRMWARE / "mission" / "include"]
    return _cppcheck(files if files is not None else hosted_sources(), includes, "c11",
                     False, cache, defines=("__linux__",))


def _parse_tidy(text: str) -> list[Finding]:
    out = []
    seen = set()
    for line in text.splitlines():
        m = re.match(r"^(/.*?):(\d+):\d+: (warning|error): (.*) \[([\w.,-]+)\]$", line)
        if not m:
            continue
        f, ln, _sev, msg, rule = m.groups()
        key = (f, ln, rule)
        if key in seen:
            continue
        seen.add(key)
        out.append(Finding("clang-tidy", _rel(f), int(ln), rule, msg.strip()))
    return out


def tidy_sources(compile_db: Path) -> list[Path]:
    """The firmware/ files of the host tree's compilation database."""
    try:
        entries = json.loads(compile_db.read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise LintError(f"{compile_db}: cannot read the compilation database ({e}); build the "
                        "tree first (`tools/marv build`)") from None
    files = set()
    fw = str(FIRMWARE) + os.sep
    for e in entries:
        f = os.path.normpath(os.path.join(e.get("directory", ""), e["file"]))
        if f.startswith(fw) and f.endswith(".c"):
            files.add(Path(f))
    return sorted(files)


def clang_tidy(files: Sequence[Path] | None = None, preset: str | None = None,
               jobs: int | None = None,
               compile_args: Sequence[str] | None = None) -> list[Finding]:
    """clang-tidy (firmware/.clang-tidy) on the firmware/ files of the host tree, or on `files`
    (compiled with `compile_args` when given, instead of the tree's compilation database)."""
    exe = _tool("clang-tidy")
    db = build_dir(preset) / "compile_commands.json"
    todo = list(files) if files is not None else tidy_sources(db)
    if not todo:
        raise LintError(f"{db}: no firmware/ source in the compilation database")
    n = max(1, jobs or os.cpu_count() or 1)
    chunks = [todo[k::n] for k in range(n)]
    base = [exe, "--quiet", f"--config-file={CLANG_TIDY_CONFIG}"]
    if compile_args is None:
        base += ["-p", str(db.parent)]
    tail = [] if compile_args is None else ["--", *compile_args]
    procs = [subprocess.Popen(base + [str(f) for f in c] + tail,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
             for c in chunks if c]
    findings: list[Finding] = []
    for p in procs:
        out, err = p.communicate()
        # clang-tidy exits 1 for compiler errors in a file (which it prints as findings too)
        if p.returncode not in (0, 1) or (p.returncode == 1 and " error: " not in out):
            raise LintError(f"clang-tidy failed (exit {p.returncode}): {(err or out)[-800:]}")
        findings += _parse_tidy(out)
    return findings


def run_all(preset: str | None = None, checkers: Iterable[str] = ("misra", "cppcheck", "tidy"),
            jobs: int | None = None) -> list[Finding]:
    cache = build_dir(preset) / "lint"
    out: list[Finding] = []
    for c in checkers:
        if c == "misra":
            out += cppcheck_embedded(cache=cache / "cppcheck-embedded")
        elif c == "cppcheck":
            out += cppcheck_hosted(cache=cache / "cppcheck-hosted")
        elif c == "tidy":
            out += clang_tidy(preset=preset, jobs=jobs)
        else:
            raise LintError(f"unknown checker {c!r}")
    return sorted(out, key=lambda f: (f.file, f.line, f.checker, f.rule))


CHECKERS = ("misra", "cppcheck", "tidy")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--only", metavar="C1,C2", default=",".join(CHECKERS),
                   help="checkers to run: misra (cppcheck + MISRA C:2012 on the core and the "
                        "Cortex-M port), cppcheck (the Linux port and the mission loader), tidy "
                        "(clang-tidy on firmware/); default all")
    p.add_argument("--preset", default=None, help="host tree whose compile_commands.json "
                                                  "clang-tidy reads (default: default)")


def main(args: argparse.Namespace) -> int:
    checkers = [c.strip() for c in args.only.split(",") if c.strip()]
    bad = [c for c in checkers if c not in CHECKERS]
    if bad or not checkers:
        print(f"tools/marv lint: --only: unknown checker(s) {', '.join(bad) or '(none)'}; "
              f"choose from {', '.join(CHECKERS)}", file=sys.stderr)
        return 2
    if "tidy" in checkers:
        from marvtools import setup_env
        try:
            setup_env.build_if_needed(args.preset or "default")
        except setup_env.SetupError as err:
            setup_env.report(err)
            return 2
    try:
        findings = run_all(args.preset, checkers)
    except LintError as e:
        print(f"tools/marv lint: {e}", file=sys.stderr)
        return 2
    for f in findings:
        print(f)
    counts = {c: sum(1 for f in findings if f.checker.startswith(
        {"misra": "cppcheck-misra", "cppcheck": "cppcheck", "tidy": "clang-tidy"}[c]) and
        (c != "cppcheck" or f.checker == "cppcheck")) for c in checkers}
    print("lint: " + ", ".join(f"{c} {n} finding(s)" for c, n in counts.items()) +
          f"; {len(findings)} in all")
    return 1 if findings else 0
