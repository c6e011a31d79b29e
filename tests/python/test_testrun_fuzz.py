"""The fuzz part of `tools/marv test` (testrun.run_fuzz): when it skips, and why (no build)."""
from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from marvtools import testrun


@pytest.fixture
def no_env(monkeypatch):
    monkeypatch.delenv("MARV_NO_FUZZ", raising=False)
    monkeypatch.delenv("MARV_FUZZ_SECONDS", raising=False)


def test_without_clang_one_skipped_case_says_why(monkeypatch, tmp_path, no_env, capsys):
    which = shutil.which
    monkeypatch.setattr(testrun.shutil, "which", lambda n: None if n == "clang" else which(n))
    cases = testrun.run_fuzz(tmp_path / "x.xml", None, 2)
    assert len(cases) == 1 and cases[0].outcome == testrun.SKIPPED
    assert cases[0].suite == "fuzz" and "clang not found" in cases[0].reason
    assert "== fuzz: SKIP: clang not found" in capsys.readouterr().out


def test_marv_no_fuzz_skips(monkeypatch, tmp_path, no_env):
    monkeypatch.setenv("MARV_NO_FUZZ", "1")
    cases = testrun.run_fuzz(tmp_path / "x.xml", None, 2)
    assert [c.outcome for c in cases] == [testrun.SKIPPED]
    assert cases[0].reason == "MARV_NO_FUZZ is set"


def test_a_regex_that_names_no_fuzz_test_leaves_it_out(tmp_path, no_env):
    assert testrun.run_fuzz(tmp_path / "x.xml", r"^unit\.", 2) == []


def test_a_tree_without_libfuzzer_skips_with_its_reason(monkeypatch, tmp_path, no_env):
    tree = tmp_path / "fuzz-clang"
    tree.mkdir()
    (tree / "CMakeCache.txt").write_text(
        "MARV_FUZZ:BOOL=OFF\nMARV_FUZZ_ACTIVE:INTERNAL=OFF\n"
        "MARV_FUZZ_SKIP_REASON:INTERNAL=/usr/bin/clang cannot link -fsanitize=fuzzer\n")
    monkeypatch.setattr(testrun, "FUZZ_TREE", tree)
    monkeypatch.setattr(testrun.shutil, "which", lambda n: "/usr/bin/" + n)
    cases = testrun.run_fuzz(tmp_path / "x.xml", None, 2)
    assert [c.outcome for c in cases] == [testrun.SKIPPED]
    assert "cannot link -fsanitize=fuzzer" in cases[0].reason


def test_cmake_cache_value(tmp_path: Path):
    cache = tmp_path / "CMakeCache.txt"
    cache.write_text("A:BOOL=ON\nMARV_FUZZ_SECONDS:STRING=30\n")
    assert testrun._cmake_cache_value(cache, "MARV_FUZZ_SECONDS") == "30"
    assert testrun._cmake_cache_value(cache, "B") is None
    assert testrun._cmake_cache_value(tmp_path / "missing", "A") is None


def test_fuzz_summaries_from_the_junit_report(tmp_path: Path):
    xml = tmp_path / "ctest-fuzz.xml"
    xml.write_text("""<?xml version="1.0" encoding="UTF-8"?>
<testsuite name="x" tests="2" failures="1">
  <testcase name="fuzz.node" classname="fuzz.node" time="30" status="run">
    <system-out>fuzz.node: /b/fuzz_node -max_len=8192 ...
fuzz.node: no finding: 2540 runs in 30 s (84 exec/s), coverage 1010 edges</system-out>
  </testcase>
  <testcase name="fuzz.slcan" classname="fuzz.slcan" time="3" status="fail">
    <failure message=""/>
    <system-out>CMake Error at run_fuzz.cmake:124 (message):
  fuzz.slcan: FINDING: SUMMARY: AddressSanitizer: heap-buffer-overflow (input /w/crash-1)
</system-out>
  </testcase>
</testsuite>
""")
    assert testrun._fuzz_summaries(xml) == [
        "fuzz.node: no finding: 2540 runs in 30 s (84 exec/s), coverage 1010 edges",
        "fuzz.slcan: FINDING: SUMMARY: AddressSanitizer: heap-buffer-overflow (input /w/crash-1)",
    ]
    assert testrun._fuzz_summaries(tmp_path / "missing.xml") == []
