"""marv's Python tools: the `tools/marv` command line, set-up, test runner and helpers.

Importing this package is cheap (standard library only); heavy modules (numpy, lcm,
matplotlib, ...) are imported inside the functions that need them, so `tools/marv --help`
works with the system Python before the project's virtual environment exists.
"""
from __future__ import annotations

import os
from pathlib import Path

__version__ = "0.1.0"

#: Repository root (the folder holding CMakeLists.txt and tools/). MARV_ROOT overrides it.
ROOT = Path(os.environ.get("MARV_ROOT") or Path(__file__).resolve().parents[2]).resolve()

#: The project-local virtual environment created by the set-up.
VENV = ROOT / ".venv"

#: Default output folder of the commands that write files (demo writes out/demo/).
OUT = ROOT / "out"

#: CMake presets of CMakePresets.json that build for the host.
HOST_PRESETS = ("default", "release", "asan", "fixed")


def build_dir(preset: str | None = None) -> Path:
    """Binary folder of a CMake preset (binaryDir in CMakePresets.json: build/<preset>).

    Without a preset: $MARV_BUILD_DIR if set (tools/marv test sets it for pytest to the build
    it tested), else build/default.
    """
    if preset is None:
        env = os.environ.get("MARV_BUILD_DIR")
        if env:
            return Path(env).resolve()
        preset = "default"
    return ROOT / "build" / preset


def venv_python() -> Path:
    """The interpreter of the project's virtual environment (may not exist yet)."""
    return VENV / "bin" / "python"
