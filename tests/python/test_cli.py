"""The command-line front end: help, usage errors, planned sub-commands."""
from __future__ import annotations

import re
import subprocess
import sys
import time

import pytest

from marvtools import cli

# The names the issues give (issue 2: demo, test; later issues: the rest), with the issue
# that brings each. A command is "planned" while it has no handler in the command table.
ISSUE_OF = {"demo": 2, "test": 2, "setup": 2, "build": 2, "sim": 4, "sweep": 4, "paper": 4,
            "bench": 4, "run": 5, "plot": 6, "animate": 6, "report": 6, "spy": 6,
            "cases": 12, "results": 12, "ablation": 12, "browse": 14,
            "soak": 15, "lint": 15, "corecmp": 13}
PLANNED = {c.name: ISSUE_OF[c.name] for c in cli.COMMANDS if c.handler is None}
IMPLEMENTED = [n for n in ISSUE_OF if n not in PLANNED]


def _listed_subcommands(help_text: str) -> list[str]:
    section = help_text.split("sub-commands:", 1)[1]
    return re.findall(r"^    ([a-z]+) {2,}\S", section, flags=re.M)


def test_help_lists_every_subcommand_with_one_line(run_marv):
    p = run_marv("--help")
    assert p.returncode == 0, p.stderr
    listed = _listed_subcommands(p.stdout)
    assert sorted(listed) == sorted(IMPLEMENTED + list(PLANNED))
    # one line each: the line after a sub-command is the next sub-command or the end
    section = p.stdout.split("sub-commands:", 1)[1].split("\n\n", 1)[0]
    body = [ln for ln in section.splitlines()[2:] if ln.strip()]
    assert len(body) == len(listed), body


def test_help_is_fast_and_needs_no_setup(run_marv):
    t0 = time.monotonic()
    p = run_marv("--help")
    assert p.returncode == 0
    assert time.monotonic() - t0 < 3.0
    assert "[setup]" not in p.stdout + p.stderr


@pytest.mark.parametrize("name", IMPLEMENTED + list(PLANNED))
def test_subcommand_help(run_marv, name):
    p = run_marv(name, "--help")
    assert p.returncode == 0, p.stderr
    assert p.stdout.startswith(f"usage: tools/marv {name}")
    assert "[setup]" not in p.stdout + p.stderr


def test_unknown_subcommand_is_usage_error(run_marv):
    p = run_marv("frobnicate")
    assert p.returncode == 2
    assert "invalid choice" in p.stderr
    assert "usage: tools/marv" in p.stderr


def test_no_subcommand_is_usage_error(run_marv):
    p = run_marv()
    assert p.returncode == 2
    assert "usage: tools/marv" in p.stderr


@pytest.mark.parametrize("args", [["test", "--preset", "nope"], ["demo", "--bogus"],
                                  ["build", "--jobs"], ["test", "-j", "many"]])
def test_bad_arguments_are_usage_errors_before_any_setup(run_marv, args):
    p = run_marv(*args)
    assert p.returncode == 2, (p.stdout, p.stderr)
    assert "[setup]" not in p.stdout + p.stderr
    assert "usage: tools/marv" in p.stderr


if PLANNED:
    @pytest.mark.parametrize("name,issue", sorted(PLANNED.items()))
    def test_planned_subcommands_say_so_and_exit_2(run_marv, name, issue):
        p = run_marv(name, "some-arg", "--some-option")
        assert p.returncode == 2
        assert f"not implemented yet (issue {issue})" in p.stderr
        assert "[setup]" not in p.stdout + p.stderr


def test_every_subcommand_has_a_handler_or_says_it_is_planned():
    for c in cli.COMMANDS:
        assert (c.handler is None) == (c.issue is not None), c.name


def test_command_table_matches_the_issues():
    names = [c.name for c in cli.COMMANDS]
    assert len(names) == len(set(names))
    assert sorted(names) == sorted(ISSUE_OF)
    for c in cli.COMMANDS:
        assert c.help and "\n" not in c.help
        if c.name in PLANNED:
            assert c.handler is None and c.issue == PLANNED[c.name]
        else:
            assert c.handler is not None and c.issue is None


def test_handlers_resolve():
    import importlib

    for c in cli.COMMANDS:
        if c.handler:
            mod, func = c.handler.split(":")
            assert callable(getattr(importlib.import_module(mod), func))


def test_cli_imports_no_heavy_modules():
    code = ("import sys, marvtools.cli as c; c.build_parser(); "
            "heavy = {'numpy', 'lcm', 'matplotlib', 'can', 'cantools', 'dask'} & set(sys.modules); "
            "print(sorted(heavy))")
    import os

    from marvtools import ROOT

    env = dict(os.environ, PYTHONPATH=str(ROOT / "tools"))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, env=env).stdout.strip()
    assert out == "[]"


def test_bootstrap_is_valid_bash(root):
    subprocess.run(["bash", "-n", str(root / "tools" / "marv")], check=True)


def test_ci_script_runs_exactly_the_readme_test_command(root):
    ci = (root / ".ci" / "run").read_text()
    commands = [ln.strip() for ln in ci.splitlines()
                if ln.strip() and not ln.strip().startswith("#")]
    assert "tools/marv test" in commands
    readme = (root / "README.md").read_text()
    assert "tools/marv test" in readme and "tools/marv demo" in readme
    for cmd in commands:
        assert cmd.startswith(("set ", "cd ", "tools/marv test")), cmd
