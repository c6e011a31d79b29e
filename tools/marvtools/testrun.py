"""`tools/marv test`: every test of the project, one summary.

Steps: build the preset (default: `default`), run ctest with `--output-junit`, run pytest on
tests/python with `--junitxml`, then read both XML files and print the results per suite,
the failed tests, every skipped test with its reason, and one closing line exactly

    N passed, N failed            (", N skipped" appended when something was skipped)

Exit 0 only if nothing failed and at least one test ran. The XML files stay in
build/<preset>/test-results/ (ctest.xml, pytest.xml, ctest-fuzz.xml, ctest-asan.xml) for CI
tools.

The libFuzzer tests (fuzz.node, fuzz.slcan, fuzz.mission: 30 s each, docs/fuzzing.md) need
clang, and the preset's tree is built with the default compiler: after the preset's ctest they
run in a tree of their own, build/fuzz-clang (tests/fuzz configured as a project with clang,
configured once, built every time like the preset), as `ctest -L fuzz` there; their cases join
the summary (suite fuzz, with the regression replays fuzz.*_replay of the preset's tree).
Without clang or its libFuzzer runtime that part is one skipped case saying so;
MARV_NO_FUZZ=1 skips it too, MARV_FUZZ_SECONDS=N sets the seconds per target.

The whole C suite then runs once more under the `asan` preset (AddressSanitizer +
UndefinedBehaviorSanitizer, no recovery: build/asan, built like the preset), as
`ctest --preset asan`; its cases join the summary as suite asan (names `asan:<test>`). In the
Linux guest the two guest.* tests run UBSan-only twins of their programs (tests/port: the
guest has no room for ASan's shadow memory). MARV_NO_ASAN=1 skips that part (one skipped case);
with `--preset asan` it is the preset's own run.

Then the fixed-point tree (the `fixed` preset: the Q16.16 core, UBSan with overflow checks
aborting; build/fixed) is built and its ctest runs (suite fixed, names `fixed:<test>`); pytest
gets it as $MARV_FIXED_BUILD_DIR (tests/python/test_fixed.py compares it with the float core).

Conventions for tests (C and Python):

* A ctest test that cannot run here because something it needs is missing (no CAN in the
  kernel, no qemu, no display, ...) prints one line `SKIP: <reason>` and exits with code 77;
  its CMake declaration sets `SKIP_RETURN_CODE 77`:

      add_test(NAME bus.vcan_loop COMMAND ...)
      set_tests_properties(bus.vcan_loop PROPERTIES SKIP_RETURN_CODE 77)

  The reason printed in the summary is that `SKIP:` line (else the test's last output line).
  A skip is never a pass: it is counted and shown separately.
* ctest names are `<suite>.<name>` (unit.test_chain, sim.circle, lcm.types_c, ...): the part
  before the first dot is the suite in the summary.
* ctest runs tests in parallel (-j number of cores); a timing-sensitive test sets the ctest
  property RUN_SERIAL TRUE.
* A pytest test skips with `pytest.skip("reason")` / `@pytest.mark.skipif(..., reason=...)`.
* pytest gets MARV_BUILD_DIR (the build folder tested), so tests find the build through
  `marvtools.build_dir()` and the generated LCM types through `marvtools.lcmtypes`.
"""
from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable

from marvtools import ROOT, build_dir

PASSED, FAILED, SKIPPED = "passed", "failed", "skipped"


@dataclass
class Case:
    runner: str          # "ctest" or "pytest"
    suite: str
    name: str
    outcome: str         # PASSED, FAILED, SKIPPED
    reason: str = ""     # skip reason or failure message
    time_s: float = 0.0


@dataclass
class Summary:
    cases: list[Case] = field(default_factory=list)

    def count(self, outcome: str) -> int:
        return sum(1 for c in self.cases if c.outcome == outcome)

    @property
    def passed(self) -> int:
        return self.count(PASSED)

    @property
    def failed(self) -> int:
        return self.count(FAILED)

    @property
    def skipped(self) -> int:
        return self.count(SKIPPED)

    def closing_line(self) -> str:
        line = f"{self.passed} passed, {self.failed} failed"
        if self.skipped:
            line += f", {self.skipped} skipped"
        return line

    def ok(self) -> bool:
        return self.failed == 0 and (self.passed + self.failed) > 0


# ---------------------------------------------------------------------------------------------
# JUnit XML
# ---------------------------------------------------------------------------------------------

def _testcases(root: ET.Element) -> Iterable[ET.Element]:
    return root.iter("testcase")


def _skip_reason_from_output(text: str) -> str:
    lines = [ln.strip() for ln in (text or "").splitlines() if ln.strip()]
    for ln in lines:
        if ln.upper().startswith("SKIP:"):
            return ln[5:].strip()
    return lines[-1] if lines else ""


def _ctest_suite(name: str) -> str:
    return name.split(".", 1)[0] if "." in name else "ctest"


def _pytest_suite(classname: str, name: str) -> str:
    """tests.python.test_cli.TestHelp -> test_cli (the module of the test)."""
    parts = [p for p in (classname or "").split(".") if p]
    for part in parts:
        if part.startswith("test_") or part.endswith("_test"):
            return part
    return parts[-1] if parts else name


def parse_ctest_junit(xml_text: str) -> list[Case]:
    """Cases of ctest's --output-junit file.

    ctest writes <skipped message="SKIP_RETURN_CODE=77"/> for a test that skipped itself, but
    also <skipped message="Unable to find executable"/> for a test that could not run, which
    ctest itself counts as failed: only the first is a skip here. Disabled tests are skips.
    """
    cases = []
    root = ET.fromstring(xml_text)
    for tc in _testcases(root):
        name = tc.get("name", "?")
        out = tc.findtext("system-out") or ""
        status = tc.get("status", "")
        failure = tc.find("failure")
        if failure is None:
            failure = tc.find("error")
        skipped = tc.find("skipped")
        time_s = float(tc.get("time") or 0.0)
        if failure is not None:
            msg = failure.get("message") or _skip_reason_from_output(out) or "failed"
            cases.append(Case("ctest", _ctest_suite(name), name, FAILED, msg, time_s))
        elif status == "disabled":
            cases.append(Case("ctest", _ctest_suite(name), name, SKIPPED,
                              "disabled (DISABLED property)", time_s))
        elif skipped is not None:
            msg = skipped.get("message") or ""
            if msg.startswith("SKIP_RETURN_CODE") or msg.startswith("SKIP_REGULAR_EXPRESSION"):
                reason = _skip_reason_from_output(out) or msg
                cases.append(Case("ctest", _ctest_suite(name), name, SKIPPED, reason, time_s))
            else:
                reason = (msg + ": " + out.strip()) if out.strip() and out.strip() != msg \
                    else (msg or "not run")
                cases.append(Case("ctest", _ctest_suite(name), name, FAILED,
                                  f"not run: {reason}", time_s))
        elif status in ("run", "") or status == "passed":
            cases.append(Case("ctest", _ctest_suite(name), name, PASSED, "", time_s))
        else:
            cases.append(Case("ctest", _ctest_suite(name), name, FAILED,
                              f"status {status}", time_s))
    return cases


def parse_pytest_junit(xml_text: str) -> list[Case]:
    """Cases of pytest's --junitxml file (errors count as failures, xfail as skips)."""
    cases = []
    root = ET.fromstring(xml_text)
    for tc in _testcases(root):
        classname = tc.get("classname", "")
        name = tc.get("name", "?")
        suite = _pytest_suite(classname, name)
        full = f"{suite}::{name}"
        time_s = float(tc.get("time") or 0.0)
        failure = tc.find("failure")
        if failure is None:
            failure = tc.find("error")
        skipped = tc.find("skipped")
        if failure is not None:
            msg = (failure.get("message") or "failed").splitlines()[0] if \
                (failure.get("message") or "") else "failed"
            cases.append(Case("pytest", suite, full, FAILED, msg, time_s))
        elif skipped is not None:
            msg = skipped.get("message") or (skipped.text or "").strip() or "skipped"
            if skipped.get("type") == "pytest.xfail":
                msg = f"expected failure: {msg}"
            cases.append(Case("pytest", suite, full, SKIPPED, msg, time_s))
        else:
            cases.append(Case("pytest", suite, full, PASSED, "", time_s))
    return cases


def read_report(path: Path, runner: str, exit_code: int | None = None) -> list[Case]:
    """Parse a JUnit file; a missing or unreadable one is a failure of that runner."""
    try:
        text = path.read_text()
    except OSError:
        return [Case(runner, runner, f"{runner} (no report)", FAILED,
                     f"{runner} wrote no JUnit report {path} (exit {exit_code})")]
    try:
        cases = parse_ctest_junit(text) if runner == "ctest" else parse_pytest_junit(text)
    except ET.ParseError as exc:
        return [Case(runner, runner, f"{runner} (bad report)", FAILED,
                     f"cannot parse {path}: {exc}")]
    if exit_code not in (None, 0) and not any(c.outcome == FAILED for c in cases):
        # The runner failed without any failing test in its report (e.g. ctest found no test,
        # pytest could not collect): that is a failure too.
        cases.append(Case(runner, runner, f"{runner} (exit {exit_code})", FAILED,
                          f"{runner} exited with {exit_code} but reported no failing test"))
    return cases


def format_summary(summary: Summary) -> str:
    lines = ["", "== results"]
    suites: dict[tuple[str, str], list[Case]] = {}
    for c in summary.cases:
        suites.setdefault((c.runner, c.suite), []).append(c)
    width = max([len(s) for _, s in suites] + [5])
    for (runner, suite), cases in suites.items():
        counts = []
        for outcome in (PASSED, FAILED, SKIPPED):
            n = sum(1 for c in cases if c.outcome == outcome)
            if n or outcome == PASSED:
                counts.append(f"{n} {outcome}")
        total_s = sum(c.time_s for c in cases)
        lines.append(f"  {runner:<6} {suite:<{width}}  {', '.join(counts)}  ({total_s:.1f} s)")
    failed = [c for c in summary.cases if c.outcome == FAILED]
    if failed:
        lines.append("failed:")
        lines += [f"  FAIL {c.runner} {c.name}: {c.reason}" for c in failed]
    skipped = [c for c in summary.cases if c.outcome == SKIPPED]
    if skipped:
        lines.append("skipped:")
        lines += [f"  SKIP {c.runner} {c.name}: {c.reason}" for c in skipped]
    if not summary.cases or summary.passed + summary.failed == 0:
        lines.append("no test ran")
    lines.append(summary.closing_line())
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------
# Running
# ---------------------------------------------------------------------------------------------

def run_ctest(preset: str, xml: Path, regex: str | None, jobs: int) -> int:
    cmd = ["ctest", "--preset", preset, "--output-junit", str(xml), "-j", str(jobs)]
    if regex:
        cmd += ["-R", regex]
    print(f"== ctest --preset {preset}", flush=True)
    return subprocess.call(cmd, cwd=ROOT)


#: The clang tree of the libFuzzer tests (tests/fuzz as a project of its own) and its tests.
FUZZ_TREE = ROOT / "build" / "fuzz-clang"
FUZZ_TESTS = ("fuzz.node", "fuzz.slcan", "fuzz.mission")
FUZZ_SUITE_CASE = "fuzz (libFuzzer targets, build/fuzz-clang)"


def _cmake_cache_value(cache: Path, name: str) -> str | None:
    """A variable of a CMakeCache.txt (NAME:TYPE=value), None when absent."""
    try:
        text = cache.read_text()
    except OSError:
        return None
    m = re.search(rf"^{re.escape(name)}:[A-Z]+=(.*)$", text, re.MULTILINE)
    return m.group(1) if m else None


def _rel_root(path: Path) -> str:
    try:
        return str(path.relative_to(ROOT))
    except ValueError:
        return str(path)


def _fuzz_step(step: str, cmd: list[str], log: Path) -> str | None:
    """Runs a configure/build step of the fuzz tree into its log; None, or the error's tail."""
    log.parent.mkdir(parents=True, exist_ok=True)
    with open(log, "w") as f:
        rc = subprocess.call(cmd, cwd=ROOT, stdout=f, stderr=subprocess.STDOUT)
    if rc == 0:
        return None
    tail = log.read_text(errors="replace").strip().splitlines()[-15:]
    print(f"== fuzz: {step} failed (exit {rc}), log {log}:", flush=True)
    print("\n".join("   " + ln for ln in tail), flush=True)
    return f"{step} of {_rel_root(FUZZ_TREE)} failed (exit {rc}), see {log}"


def run_fuzz(xml: Path, regex: str | None, jobs: int) -> list[Case]:
    """The libFuzzer tests in their clang tree (configured once, built each time), as cases.

    Skipped (one case, with the reason) without clang or its libFuzzer runtime, or with
    MARV_NO_FUZZ set; nothing at all when a -R regex matches none of FUZZ_TESTS.
    """
    def skip(reason: str) -> list[Case]:
        print(f"== fuzz: SKIP: {reason}", flush=True)
        return [Case("ctest", "fuzz", FUZZ_SUITE_CASE, SKIPPED, reason)]

    def fail(reason: str) -> list[Case]:
        return [Case("ctest", "fuzz", FUZZ_SUITE_CASE, FAILED, reason)]

    if regex and not any(re.search(regex, name) for name in FUZZ_TESTS):
        return []
    if os.environ.get("MARV_NO_FUZZ"):
        return skip("MARV_NO_FUZZ is set")
    clang = shutil.which("clang")
    if clang is None:
        return skip("clang not found: the libFuzzer tests (tests/fuzz) need clang and its "
                    "runtime (Debian: clang libclang-rt-14-dev; `tools/marv setup` installs "
                    "them)")
    logs = ROOT / "build" / "setup-logs"
    cache = FUZZ_TREE / "CMakeCache.txt"
    if not cache.exists():
        cmd = ["cmake", "-S", str(ROOT / "tests" / "fuzz"), "-B", str(FUZZ_TREE),
               f"-DCMAKE_C_COMPILER={clang}"]
        if shutil.which("ninja"):
            cmd += ["-G", "Ninja"]
        print(f"== fuzz: configure {_rel_root(FUZZ_TREE)} (clang)", flush=True)
        err = _fuzz_step("configure", cmd, logs / "configure-fuzz-clang.log")
        if err:
            shutil.rmtree(FUZZ_TREE / "CMakeFiles", ignore_errors=True)
            cache.unlink(missing_ok=True)
            return fail(err)
    if _cmake_cache_value(cache, "MARV_FUZZ_ACTIVE") != "ON":
        reason = _cmake_cache_value(cache, "MARV_FUZZ_SKIP_REASON") or "MARV_FUZZ is OFF"
        return skip(f"libFuzzer targets not built in {_rel_root(FUZZ_TREE)}: {reason}")
    err = _fuzz_step("build", ["cmake", "--build", str(FUZZ_TREE)],
                     logs / "build-fuzz-clang.log")
    if err:
        return fail(err)
    cmd = ["ctest", "--test-dir", str(FUZZ_TREE), "-L", "^fuzz$", "--output-junit", str(xml),
           "--output-on-failure", "-j", str(jobs)]
    if regex:
        cmd += ["-R", regex]
    seconds = os.environ.get("MARV_FUZZ_SECONDS") or \
        _cmake_cache_value(cache, "MARV_FUZZ_SECONDS") or "30"
    print(f"== ctest -L fuzz in {_rel_root(FUZZ_TREE)} ({seconds} s a target)",
          flush=True)
    rc = subprocess.call(cmd, cwd=ROOT)
    for line in _fuzz_summaries(xml):
        print(f"   {line}", flush=True)
    return read_report(xml, "ctest", rc)


ASAN_PRESET = "asan"
ASAN_SUITE_CASE = "asan (the C suite under ASan + UBSan, build/asan)"


def run_asan(xml: Path, regex: str | None, jobs: int) -> list[Case]:
    """The C suite under the asan preset (build/asan), its cases as suite asan."""
    if os.environ.get("MARV_NO_ASAN", "") not in ("", "0"):
        reason = "MARV_NO_ASAN is set"
        print(f"== asan: SKIP: {reason}", flush=True)
        return [Case("ctest", "asan", ASAN_SUITE_CASE, SKIPPED, reason)]
    return _preset_ctest(ASAN_PRESET, ASAN_SUITE_CASE, "ASan + UBSan", xml, regex, jobs)


def _preset_ctest(preset: str, suite_case: str, label: str, xml: Path, regex: str | None,
                  jobs: int, none_selected_ok: bool = False) -> list[Case]:
    """Builds a preset's tree and runs its ctest; its cases as suite <preset> (names
    "<preset>:<test>"), or one failed case when the tree does not build. none_selected_ok:
    a -R that selects none of its tests gives no case instead of ctest's error."""
    from marvtools import setup_env

    try:
        setup_env.build(preset)
    except setup_env.SetupError as err:
        setup_env.report(err)
        return [Case("ctest", preset, suite_case, FAILED,
                     f"the {preset} tree did not build: {err.message}")]
    cmd = ["ctest", "--preset", preset, "--output-junit", str(xml), "-j", str(jobs)]
    if regex:
        cmd += ["-R", regex]
        if none_selected_ok:
            listed = subprocess.run(["ctest", "--test-dir", str(build_dir(preset)), "-N",
                                     "-R", regex], cwd=ROOT, capture_output=True, text=True)
            if "Total Tests: 0" in listed.stdout:
                return []
    print(f"== ctest --preset {preset} ({label})", flush=True)
    rc = subprocess.call(cmd, cwd=ROOT)
    return [Case(c.runner, preset, f"{preset}:{c.name}", c.outcome, c.reason, c.time_s)
            for c in read_report(xml, "ctest", rc)]


FIXED_PRESET = "fixed"
FIXED_SUITE_CASE = "fixed (the fixed-point tree's C tests under UBSan, build/fixed)"


def run_fixed(xml: Path, regex: str | None, jobs: int) -> list[Case]:
    """The fixed-point tree (the fixed preset: the Q16.16 core, UBSan with overflow checks
    aborting; build/fixed): built, then its ctest (the Q16.16 shim's and the fixed core's unit
    tests, the Cortex-M0+ replay of its recording); cases as suite fixed. pytest's
    tests/python/test_fixed.py then compares its marv_sim with the float one."""
    return _preset_ctest(FIXED_PRESET, FIXED_SUITE_CASE, "the fixed-point core, UBSan", xml,
                         regex, jobs, none_selected_ok=True)


def _fuzz_summaries(xml: Path) -> list[str]:
    """The one-line results of the fuzz tests (runs, exec/s, coverage, corpus) in a report."""
    try:
        root = ET.parse(xml).getroot()
    except (OSError, ET.ParseError):
        return []
    out = []
    for tc in _testcases(root):
        for line in (tc.findtext("system-out") or "").splitlines():
            if re.match(r"^fuzz\.\w+: (no finding|FINDING)", line.strip()):
                out.append(line.strip())
    return out


def run_pytest(preset: str, xml: Path, k: str | None) -> int:
    cmd = [sys.executable, "-m", "pytest", "tests/python", f"--junitxml={xml}", "-q", "-rs",
           "--tb=short"]
    if k:
        cmd += ["-k", k]
    # the Python tests run the float core's programs; with --preset fixed too (the fixed
    # tree is then their $MARV_FIXED_BUILD_DIR, test_fixed.py's other side)
    float_tree = build_dir("default") if preset == FIXED_PRESET else build_dir(preset)
    env = dict(os.environ, MARV_BUILD_DIR=str(float_tree))
    if (build_dir(FIXED_PRESET) / "sim_host" / "marv_sim").exists():
        env.setdefault("MARV_FIXED_BUILD_DIR", str(build_dir(FIXED_PRESET)))
    tools = str(ROOT / "tools")
    env["PYTHONPATH"] = os.pathsep.join([tools] + [p for p in env.get("PYTHONPATH", "")
                                                   .split(os.pathsep) if p and p != tools])
    print("== pytest tests/python", flush=True)
    return subprocess.call(cmd, cwd=ROOT, env=env)


def main(args: argparse.Namespace) -> int:
    from marvtools import setup_env

    preset = args.preset
    try:
        setup_env.build_if_needed(preset)
        if preset == FIXED_PRESET and not args.no_pytest:
            setup_env.build_if_needed("default")   # the float side of the Python tests
    except setup_env.SetupError as err:
        setup_env.report(err)
        print("0 passed, 1 failed")
        return 1
    results = build_dir(preset) / "test-results"
    results.mkdir(parents=True, exist_ok=True)
    ctest_xml, pytest_xml = results / "ctest.xml", results / "pytest.xml"
    fuzz_xml = results / "ctest-fuzz.xml"
    asan_xml = results / "ctest-asan.xml"
    fixed_xml = results / "ctest-fixed.xml"
    for f in (ctest_xml, pytest_xml, fuzz_xml, asan_xml, fixed_xml):
        f.unlink(missing_ok=True)

    summary = Summary()
    if not args.no_ctest:
        jobs = args.jobs or os.cpu_count() or 1
        rc = run_ctest(preset, ctest_xml, args.ctest_regex, jobs)
        summary.cases += read_report(ctest_xml, "ctest", rc)
        summary.cases += run_fuzz(fuzz_xml, args.ctest_regex, jobs)
        if preset != ASAN_PRESET:
            summary.cases += run_asan(asan_xml, args.ctest_regex, jobs)
        if preset != FIXED_PRESET:
            summary.cases += run_fixed(fixed_xml, args.ctest_regex, jobs)
    if not args.no_pytest:
        rc = run_pytest(preset, pytest_xml, args.pytest_k)
        # pytest exit 5 = no test collected: with -k that is the user's choice, not a failure.
        if rc == 5:
            rc = 0
        summary.cases += read_report(pytest_xml, "pytest", rc)

    print(format_summary(summary), flush=True)
    return 0 if summary.ok() else 1
