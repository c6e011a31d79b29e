"""Shared fixtures of the Python tests (tests/python). Run them with `tools/marv test`."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
TOOLS = ROOT / "tools"
if str(TOOLS) not in sys.path:
    sys.path.insert(0, str(TOOLS))

MARV = TOOLS / "marv"


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT


@pytest.fixture
def run_marv():
    """Run `tools/marv ARGS...` (the real bash bootstrap); returns the CompletedProcess."""

    def run(*args: str, timeout: float = 60, env: dict[str, str] | None = None):
        full_env = dict(os.environ)
        # The commands under test must not start a set-up or build from within a test.
        full_env.pop("MARV_SETUP_BUILT", None)
        full_env.update(env or {})
        return subprocess.run([str(MARV), *args], capture_output=True, text=True,
                              timeout=timeout, env=full_env, cwd=ROOT)

    return run
