"""`tools/marv lint` (marvtools.lint): static analysis of firmware/ in the suite.

firmware/ has no finding left (each one fixed, or its deviation justified at its line or in
firmware/misra-deviations.txt / firmware/.clang-tidy), and the same checkers with the same
configuration do report the violations they are there for (so a checker that silently stopped
working cannot pass)."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from marvtools import ROOT, lint


def marv(*args: str) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, PYTHONPATH=str(ROOT / "tools"))
    return subprocess.run([sys.executable, "-m", "marvtools", *args], capture_output=True,
                          text=True, env=env, cwd=ROOT, timeout=900)

needs_cppcheck = pytest.mark.skipif(shutil.which("cppcheck") is None,
                                    reason="cppcheck not installed (the set-up installs it)")
needs_tidy = pytest.mark.skipif(shutil.which("clang-tidy") is None,
                                reason="clang-tidy not installed (the set-up installs it)")

BAD_C = """\
#include <string.h>
int marv_lint_probe(int x, char *buf);
int marv_lint_probe(int x, char *buf)
{
    memset(buf, 0, 4u);
    if (x) {
        return 1;
    }
    return 0;
}
"""


@needs_cppcheck
@needs_tidy
def test_firmware_has_no_finding() -> None:
    r = marv("lint")
    assert r.returncode == 0, r.stdout[-4000:] + r.stderr[-2000:]
    last = r.stdout.strip().splitlines()[-1]
    assert last == "lint: misra 0 finding(s), cppcheck 0 finding(s), tidy 0 finding(s); 0 in all"


@needs_cppcheck
def test_misra_checker_reports_a_required_rule_and_honours_a_suppression_at_the_line(
        tmp_path: Path) -> None:
    f = tmp_path / "probe.c"
    f.write_text(BAD_C)
    rules = {x.rule for x in lint.cppcheck_embedded(files=[f])}
    assert "misra-c2012-14.4" in rules      # `if (x)` on an int (required rule)
    assert "misra-c2012-17.7" in rules      # memset's result unused (required rule)
    # the project-wide deviations are not reported (15.5: the early return)
    assert "misra-c2012-15.5" not in rules
    f.write_text(BAD_C.replace("    if (x) {",
                               "    /* cppcheck-suppress misra-c2012-14.4 ; probe */\n    if (x) {"))
    rules = {x.rule for x in lint.cppcheck_embedded(files=[f])}
    assert "misra-c2012-14.4" not in rules and "misra-c2012-17.7" in rules


@needs_tidy
def test_clang_tidy_reports_with_the_projects_configuration(tmp_path: Path) -> None:
    f = tmp_path / "probe.c"
    f.write_text(BAD_C + "void marv_lint_copy(char *d, const char *s);\n"
                 "void marv_lint_copy(char *d, const char *s) { strcpy(d, s); }\n")
    rules = {x.rule for x in lint.clang_tidy(files=[f], compile_args=["-std=c99"])}
    assert any("strcpy" in r for r in rules), rules


def test_deviations_are_rule_ids_and_name_real_files(tmp_path: Path) -> None:
    rules = lint.deviations()
    assert "misra-c2012-15.5" in rules and all(r.startswith("misra-c2012-") for r in rules)
    bad = tmp_path / "dev.txt"
    bad.write_text("# a comment\nmisra-c2012-15.5\nnot-a-rule\n")
    with pytest.raises(lint.LintError, match="not a MISRA rule id"):
        lint.deviations(bad)
    bad.write_text("misra-c2012-11.4:firmware/no/such/file.c\n")
    with pytest.raises(lint.LintError, match="names no file"):
        lint.deviations(bad)


def test_an_unknown_checker_is_a_usage_error() -> None:
    r = marv("lint", "--only", "misra,nosuch")
    assert r.returncode == 2 and "unknown checker(s) nosuch" in r.stderr


def test_the_linted_sources_are_the_embedded_and_hosted_parts_of_firmware() -> None:
    emb = {p.relative_to(ROOT).as_posix() for p in lint.embedded_sources()}
    host = {p.relative_to(ROOT).as_posix() for p in lint.hosted_sources()}
    assert "firmware/src/marv_node.c" in emb and "firmware/port/cortex-m/src/port.c" in emb
    assert "firmware/port/linux/socketcan.c" in host and "firmware/mission/src/json.c" in host
    assert not emb & host


@needs_cppcheck
def test_a_file_cppcheck_cannot_preprocess_is_never_passed_silently(tmp_path: Path) -> None:
    """A file that needs a macro the lint does not define is a finding (or an error), not a
    file skipped in every configuration and counted as clean (four port files once were)."""
    f = tmp_path / "probe_hz.c"
    f.write_text('#ifndef PROBE_HZ\n#error "PROBE_HZ must be defined"\n#endif\n'
                 "unsigned probe(void);\nunsigned probe(void) { return PROBE_HZ / 1000u; }\n")
    try:
        rules = {x.rule for x in lint.cppcheck_embedded(files=[f])}
    except lint.LintError as e:
        assert "did not check" in str(e)
    else:
        assert "preprocessorErrorDirective" in rules


def test_both_board_configurations_are_checked() -> None:
    assert set(lint.BOARD_CONFIGS) == {"mps2", "nrf51"}
    for defines, other_uart in lint.BOARD_CONFIGS.values():
        assert any(d.startswith("MARV_BOARD_CPU_HZ=") for d in defines)
        assert (ROOT / "firmware" / "port" / "cortex-m" / "src" / other_uart).is_file()
