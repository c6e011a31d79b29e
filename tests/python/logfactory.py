"""Synthetic marv logs with known content, for the tests of plot, animate, report and spy.

`circle_log()` writes a run whose control point moves counter-clockwise on a circle of known
radius centred at the origin while the chain keeps known, constant hitch angles, the
controller reports a known gain profile and the wheel commands a known pattern. The chain is
built from the control point forwards with the conventions of docs/controller.md, so every
length of the chain holds exactly; the expected values are returned for the tests to compare.
"""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

ROOT = Path(__file__).resolve().parents[2]
L0, L, LH, B = 0.30, (0.455, 0.455), (0.28,), 0.20


def k1_profile(t: float) -> float:
    """The known gain profile: nominal 0.8, reduced as by eq. 26 at 30 deg/s for 5 <= t < 10."""
    return 0.8 / (1 + 0.015 * 30.0) if 5.0 <= t < 10.0 else 0.8


def ku_profile(t: float) -> float:
    return 4.0 / (1 + 0.2 * 30.0) if 5.0 <= t < 10.0 else 4.0


def kw_profile(t: float) -> float:
    return 4.0 / (1 + 0.1 * 30.0) if 5.0 <= t < 10.0 else 4.0


@dataclass
class CircleRun:
    path: Path
    radius: float
    times: list[float]
    gamma_rad: tuple[float, ...]
    states: list[dict] = field(default_factory=list)   # x, y, psi, xc, yc per step
    scenario: dict = field(default_factory=dict)


def chain_from_control(xc: float, yc: float, psi_last: float, gammas: tuple[float, ...]):
    """Axle midpoints and headings from the control point (reversing: b behind last axle)."""
    n = len(gammas)
    psi = [0.0] * (n + 1)
    x = [0.0] * (n + 1)
    y = [0.0] * (n + 1)
    psi[n] = psi_last
    x[n] = xc + B * math.cos(psi_last)
    y[n] = yc + B * math.sin(psi_last)
    offsets = (L0, *LH)
    for i in range(n, 0, -1):           # element i -> element i-1
        hx = x[i] + L[i - 1] * math.cos(psi[i])
        hy = y[i] + L[i - 1] * math.sin(psi[i])
        psi[i - 1] = psi[i] + gammas[i - 1]
        x[i - 1] = hx + offsets[i - 1] * math.cos(psi[i - 1])
        y[i - 1] = hy + offsets[i - 1] * math.sin(psi[i - 1])
    return x, y, psi


def circle_log(path: Path, *, radius: float = 2.0, duration_s: float = 20.0,
               rate_hz: float = 10.0, gammas_deg: tuple[float, ...] = (12.0, -20.0),
               method: str = "paper", name: str = "circle_test", speed_mps: float = -0.35,
               jackknife_after_s: float | None = None,
               k1: Callable[[float], float] = k1_profile, with_ctrl: bool = True,
               with_wheel: bool = True, with_info: bool = True,
               foreign_channel: bool = False, extra_scenario: dict | None = None) -> CircleRun:
    import lcm

    from marvtools import lcmtypes

    marv = lcmtypes.import_types()
    scenario = {"name": name, "path": {"type": "circle", "r_m": radius}, "speed_mps": speed_mps,
                "duration_s": duration_s, "method": method,
                "initial": {"x_m": radius, "y_m": 0.0, "heading_deg": -90.0},
                **(extra_scenario or {})}
    gam = tuple(math.radians(g) for g in gammas_deg)
    run = CircleRun(path=path, radius=radius, times=[], gamma_rad=gam, scenario=scenario)
    log = lcm.EventLog(str(path), "w", overwrite=True)
    if with_info:
        info = marv.run_info_t()
        info.utime, info.scenario_name, info.method = 0, name, method
        info.scenario_json, info.source = json.dumps(scenario), "batch"
        log.write_event(0, "MARV_RUN_INFO", info.encode())
    n = int(round(duration_s * rate_hz)) + 1
    w = abs(speed_mps) / radius
    for k in range(n):
        t = k / rate_hz
        utime = int(round(t * 1e6))
        theta = w * t
        xc, yc = radius * math.cos(theta), radius * math.sin(theta)
        # the chain faces against the direction of travel (counter-clockwise): it reverses
        x, y, psi = chain_from_control(xc, yc, theta - math.pi / 2, gam)
        run.times.append(t)
        run.states.append({"x": x, "y": y, "psi": psi, "xc": xc, "yc": yc})
        s = marv.state_t()
        s.utime, s.t_s = utime, t
        s.n_trailers, s.n_elements = len(gam), len(gam) + 1
        s.x, s.y, s.psi, s.gamma = x, y, psi, list(gam)
        s.u0, s.w0 = speed_mps, w
        s.wheel_left_mps, s.wheel_right_mps = speed_mps + 0.05, speed_mps - 0.05
        s.xc, s.yc = xc, yc
        s.jackknife = jackknife_after_s is not None and t >= jackknife_after_s
        log.write_event(utime, "MARV_STATE", s.encode())
        if with_ctrl:
            c = marv.ctrl_status_t()
            c.utime, c.t_s, c.mode, c.fault = utime, t, 1, 0
            c.K1, c.K2, c.ku, c.kw = k1(t), 0.8, ku_profile(t), kw_profile(t)
            c.cross_track_m = 0.01 * math.sin(t)
            c.u0ref, c.w0ref = speed_mps * 1.02, w * 1.1
            c.path_param, c.xd, c.yd = theta, xc, yc
            log.write_event(utime, "MARV_CTRL_STATUS", c.encode())
        if with_wheel:
            wc = marv.wheel_cmd_t()
            wc.utime, wc.t_s = utime, t
            wc.left_mps, wc.right_mps = speed_mps + 0.1 * t / duration_s, speed_mps - 0.05
            wc.enable, wc.counter = k < n - 1, k % 32768
            log.write_event(utime, "MARV_WHEEL_CMD", wc.encode())
        if foreign_channel:
            log.write_event(utime, "OTHER", b"\x00" * 16)
    log.close()
    return run


def foreign_log(path: Path) -> Path:
    """A valid LCM log with none of marv's channels."""
    import lcm

    log = lcm.EventLog(str(path), "w", overwrite=True)
    for k in range(5):
        log.write_event(k * 1000, "POSE", b"\x01\x02\x03\x04" * 4)
        log.write_event(k * 1000, "IMU", b"\x00" * 24)
    log.close()
    return path


def run_tool(*args: str, timeout: float = 60, env: dict[str, str] | None = None,
             **kw) -> subprocess.CompletedProcess:
    """`tools/marv ARGS` through the real bootstrap, with this venv's Python and no set-up.

    (The set-up would rebuild the whole tree, which other work may have in flux; the tests
    check the command itself.)"""
    full = dict(os.environ)
    full.update({"MARV_NO_SETUP": "1", "MARV_PYTHON": sys.executable})
    full.update(env or {})
    return subprocess.run([str(ROOT / "tools" / "marv"), *args], capture_output=True,
                          text=True, timeout=timeout, env=full, cwd=ROOT, **kw)
