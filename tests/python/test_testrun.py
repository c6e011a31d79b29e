"""The JUnit aggregation of `tools/marv test` (synthetic reports and a real ctest run)."""
from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from marvtools import testrun

CTEST_XML = """<?xml version="1.0" encoding="UTF-8"?>
<testsuite name="(empty)" tests="6" failures="2" disabled="1" skipped="2" hostname="" time="1">
  <testcase name="unit.test_chain" classname="unit.test_chain" time="0.5" status="run">
    <system-out>100%: Checks: 12, Failures: 0, Errors: 0</system-out>
  </testcase>
  <testcase name="unit.test_paths" classname="unit.test_paths" time="0.25" status="fail">
    <failure message=""/>
    <system-out>test_paths.c:40: lemniscate jumped lobes</system-out>
  </testcase>
  <testcase name="bus.vcan" classname="bus.vcan" time="0.01" status="notrun">
    <skipped message="SKIP_RETURN_CODE=77"/>
    <system-out>probing vcan0
SKIP: no CAN in this kernel
</system-out>
  </testcase>
  <testcase name="bus.missing" classname="bus.missing" time="0" status="notrun">
    <skipped message="Unable to find executable"/>
    <system-out>Unable to find executable: /x/prog</system-out>
  </testcase>
  <testcase name="sim.off" classname="sim.off" time="0" status="disabled">
    <system-out>Disabled</system-out>
  </testcase>
  <testcase name="lcm.types_c" classname="lcm.types_c" time="0.01" status="run">
    <system-out></system-out>
  </testcase>
</testsuite>
"""

PYTEST_XML = """<?xml version="1.0" encoding="utf-8"?>
<testsuites><testsuite name="pytest" errors="1" failures="1" skipped="2" tests="6">
<testcase classname="tests.python.test_cli" name="test_help" time="0.1"/>
<testcase classname="tests.python.test_cli.TestPlanned" name="test_sim[4]" time="0.1"/>
<testcase classname="tests.python.test_cli" name="test_bad" time="0.1">
  <failure message="assert 1 == 2&#10;second line">trace</failure></testcase>
<testcase classname="tests.python.test_lcm_types" name="test_roundtrip" time="0.0">
  <skipped type="pytest.skip" message="no build tree">tests/python/x.py:3: no build tree</skipped>
</testcase>
<testcase classname="tests.python.test_lcm_types" name="test_jar" time="0.0">
  <skipped type="pytest.xfail" message="jar later"/></testcase>
<testcase classname="tests.python.test_setup_env" name="test_fixture" time="0.0">
  <error message="failed on setup with &quot;boom&quot;">trace</error></testcase>
</testsuite></testsuites>
"""

CLOSING = re.compile(r"^\d+ passed, \d+ failed(, \d+ skipped)?$")


def by_name(cases):
    return {c.name: c for c in cases}


def test_ctest_report_counts_and_reasons():
    cases = by_name(testrun.parse_ctest_junit(CTEST_XML))
    assert cases["unit.test_chain"].outcome == "passed"
    assert cases["lcm.types_c"].outcome == "passed"
    assert cases["unit.test_paths"].outcome == "failed"
    assert "lemniscate jumped lobes" in cases["unit.test_paths"].reason
    assert cases["bus.vcan"].outcome == "skipped"
    assert cases["bus.vcan"].reason == "no CAN in this kernel"
    # ctest writes <skipped> for a missing executable, but it is a failure
    assert cases["bus.missing"].outcome == "failed"
    assert cases["sim.off"].outcome == "skipped"
    assert {c.suite for c in cases.values()} == {"unit", "bus", "sim", "lcm"}


def test_pytest_report_counts_and_reasons():
    cases = by_name(testrun.parse_pytest_junit(PYTEST_XML))
    assert [c.outcome for c in cases.values()].count("passed") == 2
    assert cases["test_cli::test_bad"].outcome == "failed"
    assert cases["test_cli::test_bad"].reason == "assert 1 == 2"
    assert cases["test_setup_env::test_fixture"].outcome == "failed"   # errors fail
    assert cases["test_lcm_types::test_roundtrip"].reason == "no build tree"
    assert cases["test_lcm_types::test_jar"].outcome == "skipped"
    assert "expected failure" in cases["test_lcm_types::test_jar"].reason
    assert cases["test_cli::test_sim[4]"].suite == "test_cli"


def test_summary_closing_line_and_skip_reasons():
    s = testrun.Summary(testrun.parse_ctest_junit(CTEST_XML) +
                        testrun.parse_pytest_junit(PYTEST_XML))
    assert (s.passed, s.failed, s.skipped) == (4, 4, 4)
    text = testrun.format_summary(s)
    last = text.splitlines()[-1]
    assert last == "4 passed, 4 failed, 4 skipped"
    assert CLOSING.match(last)
    assert "SKIP ctest bus.vcan: no CAN in this kernel" in text
    assert "SKIP pytest test_lcm_types::test_roundtrip: no build tree" in text
    assert "FAIL ctest unit.test_paths" in text
    assert not s.ok()


def test_closing_line_without_skips_has_no_skip_part():
    s = testrun.Summary([testrun.Case("pytest", "t", "a", "passed"),
                         testrun.Case("pytest", "t", "b", "passed")])
    assert s.closing_line() == "2 passed, 0 failed"
    assert testrun.format_summary(s).splitlines()[-1] == "2 passed, 0 failed"
    assert s.ok()


def test_no_test_ran_is_not_ok():
    assert not testrun.Summary().ok()
    only_skips = testrun.Summary([testrun.Case("ctest", "x", "x.a", "skipped", "why")])
    assert not only_skips.ok()
    assert only_skips.closing_line() == "0 passed, 0 failed, 1 skipped"


def test_missing_or_broken_report_is_a_failure(tmp_path):
    cases = testrun.read_report(tmp_path / "nope.xml", "ctest", 8)
    assert [c.outcome for c in cases] == ["failed"]
    bad = tmp_path / "bad.xml"
    bad.write_text("<testsuite><testcase")
    assert [c.outcome for c in testrun.read_report(bad, "pytest", 1)] == ["failed"]


def test_runner_failure_without_failing_case_is_a_failure(tmp_path):
    f = tmp_path / "empty.xml"
    f.write_text('<testsuite name="x" tests="0"></testsuite>')
    assert [c.outcome for c in testrun.read_report(f, "ctest", 8)] == ["failed"]
    assert testrun.read_report(f, "ctest", 0) == []


@pytest.mark.skipif(shutil.which("cmake") is None or shutil.which("ctest") is None,
                    reason="cmake/ctest not installed")
def test_real_ctest_junit_with_skip_return_code(tmp_path: Path):
    """Our reading of ctest's real JUnit output: pass, fail, skip via 77, missing program."""
    (tmp_path / "CMakeLists.txt").write_text("""
cmake_minimum_required(VERSION 3.20)
project(t NONE)
enable_testing()
add_test(NAME a.pass COMMAND true)
add_test(NAME a.fail COMMAND sh -c "echo broken; exit 1")
add_test(NAME b.skip COMMAND sh -c "echo 'SKIP: needs a CAN interface'; exit 77")
set_tests_properties(b.skip PROPERTIES SKIP_RETURN_CODE 77)
add_test(NAME b.gone COMMAND /nonexistent/program)
""")
    b = tmp_path / "b"
    subprocess.run(["cmake", "-S", str(tmp_path), "-B", str(b)], check=True,
                   capture_output=True)
    xml = tmp_path / "out.xml"
    subprocess.run(["ctest", "--output-junit", str(xml)], cwd=b, capture_output=True)
    cases = by_name(testrun.read_report(xml, "ctest", 8))
    assert cases["a.pass"].outcome == "passed"
    assert cases["a.fail"].outcome == "failed"
    assert cases["b.skip"].outcome == "skipped"
    assert cases["b.skip"].reason == "needs a CAN interface"
    assert cases["b.gone"].outcome == "failed"
