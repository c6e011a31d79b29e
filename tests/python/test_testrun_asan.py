"""The asan part of `tools/marv test` (testrun.run_asan): the C suite under ASan + UBSan in
build/asan, its cases as suite asan; the guest's twins carry UBSan but not ASan."""
from __future__ import annotations

import os
import shutil
import subprocess

import pytest

from marvtools import ROOT, testrun


def test_marv_no_asan_skips_with_its_reason(monkeypatch, tmp_path, capsys):
    monkeypatch.setenv("MARV_NO_ASAN", "1")
    cases = testrun.run_asan(tmp_path / "x.xml", None, 2)
    assert [(c.suite, c.outcome, c.reason) for c in cases] == \
        [("asan", testrun.SKIPPED, "MARV_NO_ASAN is set")]
    assert "== asan: SKIP: MARV_NO_ASAN is set" in capsys.readouterr().out


def _libs(path) -> str:
    return subprocess.run(["ldd", str(path)], capture_output=True, text=True).stdout


@pytest.mark.skipif(shutil.which("ldd") is None, reason="no ldd")
@pytest.mark.skipif(os.environ.get("MARV_NO_ASAN", "") not in ("", "0"),
                    reason="MARV_NO_ASAN is set: the asan tree is not built")
def test_one_c_test_runs_under_asan_and_joins_the_summary(monkeypatch, tmp_path):
    """A real run of one test of the asan tree (built by run_asan like the preset): the case
    is asan:unit.test_math, passed; that tree's programs link the sanitizer runtimes, and the
    guest's twins (tests/port) link UBSan and not ASan."""
    monkeypatch.delenv("MARV_NO_ASAN", raising=False)
    cases = testrun.run_asan(tmp_path / "asan.xml", r"^unit\.test_math$", 2)
    assert [(c.suite, c.name, c.outcome) for c in cases] == \
        [("asan", "asan:unit.test_math", testrun.PASSED)]
    tree = ROOT / "build" / "asan"
    sim = _libs(tree / "sim_host" / "marv_sim")
    assert "libasan" in sim and "libubsan" in sim
    for name in ("guest_test_socketcan", "guest_test_slcand"):
        twin = _libs(tree / "tests" / "port" / name)
        assert "libubsan" in twin and "libasan" not in twin, name
    # and the host's own builds of those suites keep ASan
    assert "libasan" in _libs(tree / "tests" / "port" / "port_test_socketcan")
