"""Find and import marv's generated LCM types (built from lcm_types/*.lcm by CMake).

The Python bindings are generated at build time into the build tree, never committed:
    build/<preset>/lcm_types/python/marv/{state_t,wheel_cmd_t,...}.py
and the Java ones into build/<preset>/lcm_types/marv_lcm_types.jar (for lcm-spy).

    from marvtools import lcmtypes
    marv = lcmtypes.import_types()          # the generated package `marv`
    msg = marv.state_t()
    lcmtypes.CHANNELS["MARV_STATE"]         # -> "state_t"
"""
from __future__ import annotations

import importlib
import sys
from pathlib import Path
from types import ModuleType

from marvtools import build_dir

#: LCM channel -> type name in package `marv` (the same table as lcm_types/marv_channels.h).
CHANNELS: dict[str, str] = {
    "MARV_STATE": "state_t",
    "MARV_WHEEL_CMD": "wheel_cmd_t",
    "MARV_CTRL_STATUS": "ctrl_status_t",
    "MARV_RUN_INFO": "run_info_t",
    "MARV_CAN": "can_frame_t",
}


class TypesNotBuilt(RuntimeError):
    """The build tree has no generated Python types (run `tools/marv build`)."""


def python_dir(preset: str | None = None) -> Path:
    """Folder that holds the generated package `marv` (put it on sys.path)."""
    return build_dir(preset) / "lcm_types" / "python"


def jar_path(preset: str | None = None) -> Path:
    """The jar of the Java bindings (exists only when a JDK was found at configure time)."""
    return build_dir(preset) / "lcm_types" / "marv_lcm_types.jar"


def available(preset: str | None = None) -> bool:
    return (python_dir(preset) / "marv" / "state_t.py").exists()


def import_types(preset: str | None = None) -> ModuleType:
    """Import the generated package `marv` from the build tree of `preset`."""
    folder = python_dir(preset)
    if not available(preset):
        raise TypesNotBuilt(f"no generated LCM types in {folder} (run `tools/marv build`)")
    path = str(folder)
    if path not in sys.path:
        sys.path.insert(0, path)
    existing = sys.modules.get("marv")
    if existing is not None and Path(getattr(existing, "__file__", "") or "").parent.parent != folder:
        for name in [n for n in sys.modules if n == "marv" or n.startswith("marv.")]:
            del sys.modules[name]
    return importlib.import_module("marv")


def type_for_channel(channel: str, preset: str | None = None) -> type:
    """The generated class for one of marv's channels (KeyError for an unknown channel)."""
    return getattr(import_types(preset), CHANNELS[channel])
