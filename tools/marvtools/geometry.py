"""The chain drawn to scale, and the reference path sampled from a scenario's path spec.

Conventions (docs/controller.md): element 0 is the tractor, 1..N the trailers; (x_i, y_i) is
the axle midpoint of element i and psi_i its heading, from the axle towards its hitch (the
front). The hitch between element i-1 and i lies Lh_{i-1} behind the axle of element i-1
(Lh_0 = L0 for the tractor) and L_i ahead of the axle of trailer i. The control point is b
behind the last axle when reversing (alpha = pi), b ahead of it when driving forward.

Everything here is pure numpy: shapes are arrays of world coordinates in metres, drawn by
plot.py and animate.py.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

# Body sizes for the drawing (the controller needs none of them). The Pioneer 3-DX is
# 455 mm x 381 mm with its wheels near the middle; the trailers are drawn 0.30 m wide,
# from 0.15 m ahead of the axle to b behind it (the control point is the middle of the rear
# of the last trailer, docs/controller.md).
TRACTOR_LENGTH_M = 0.455
TRACTOR_WIDTH_M = 0.381
TRAILER_WIDTH_M = 0.30
TRAILER_FRONT_M = 0.15
WHEEL_DIAMETER_M = 0.195          # 2 x wheel radius 0.0975 m
WHEEL_WIDTH_M = 0.05


@dataclass(frozen=True)
class Vehicle:
    """Lengths of the chain, m (defaults: the paper's vehicle, N = 2)."""
    L0: float = 0.30                                  # tractor axle -> hitch 1
    L: tuple[float, ...] = (0.455, 0.455)             # hitch i -> axle of trailer i
    Lh: tuple[float, ...] = (0.28,)                   # axle of trailer i -> hitch i+1
    b: float = 0.20
    track: float = 0.33

    @property
    def n_trailers(self) -> int:
        return len(self.L)

    @property
    def offsets(self) -> tuple[float, ...]:
        """Axle of element i -> the hitch behind it, i = 0..N-1 (L0, then Lh)."""
        return (self.L0, *self.Lh)

    @classmethod
    def from_scenario(cls, scenario: dict[str, Any], n_trailers: int | None = None) -> Vehicle:
        """The scenario's "vehicle" object with the simulator's defaults for what it omits."""
        v = scenario.get("vehicle") if isinstance(scenario.get("vehicle"), dict) else {}
        n = int(v.get("n_trailers", n_trailers or 2))
        if n_trailers is not None and n != n_trailers:
            n = n_trailers                       # the log's state is the truth
        L = v.get("L_m") if isinstance(v.get("L_m"), list) and len(v["L_m"]) == n \
            else [0.455] * n
        Lh = v.get("Lh_m") if isinstance(v.get("Lh_m"), list) and len(v["Lh_m"]) == n - 1 \
            else [0.28] * (n - 1)
        return cls(L0=float(v.get("L0_m", 0.30)), L=tuple(float(x) for x in L),
                   Lh=tuple(float(x) for x in Lh), b=float(v.get("b_m", 0.20)),
                   track=float(v.get("track_m", 0.33)))


def _rect(cx: float, cy: float, heading: float, front: float, rear: float,
          half_width: float) -> np.ndarray:
    """Corners (4, 2) of a rectangle around (cx, cy): `front` ahead, `rear` behind."""
    c, s = math.cos(heading), math.sin(heading)
    local = np.array([[front, half_width], [-rear, half_width], [-rear, -half_width],
                      [front, -half_width]])
    rot = np.array([[c, -s], [s, c]])
    return local @ rot.T + np.array([cx, cy])


@dataclass
class ChainShapes:
    """One pose of the chain as world-coordinate geometry (metres)."""
    bodies: list[np.ndarray] = field(default_factory=list)    # (4, 2) polygons, 0 = tractor
    wheels: list[np.ndarray] = field(default_factory=list)    # (4, 2) polygons
    axles: list[np.ndarray] = field(default_factory=list)     # (2, 2) segments across wheels
    bars: list[np.ndarray] = field(default_factory=list)      # (2, 2): axle -> hitch links
    axle_points: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # (N+1, 2)
    hitches: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))      # (N, 2)
    control: np.ndarray = field(default_factory=lambda: np.zeros(2))           # (2,)


def hitch_points(x: Sequence[float], y: Sequence[float], psi: Sequence[float],
                 vehicle: Vehicle) -> np.ndarray:
    """Hitch i (i = 1..N) from the element in front of it: axle_{i-1} - Lh_{i-1} u_{i-1}."""
    off = vehicle.offsets
    return np.array([[x[i] - off[i] * math.cos(psi[i]), y[i] - off[i] * math.sin(psi[i])]
                     for i in range(len(psi) - 1)])


def control_point(xn: float, yn: float, psin: float, b: float, reversing: bool = True) -> np.ndarray:
    """x_c = x_N + b cos(alpha + psi_N), alpha = pi reversing, 0 forward."""
    alpha = math.pi if reversing else 0.0
    return np.array([xn + b * math.cos(alpha + psin), yn + b * math.sin(alpha + psin)])


def chain_shapes(x: Sequence[float], y: Sequence[float], psi: Sequence[float], vehicle: Vehicle,
                 control: Sequence[float] | None = None, reversing: bool = True) -> ChainShapes:
    """Bodies, wheels, axles, hitch links, hitches and control point of one pose.

    `control`: the control point as logged (xc, yc); computed from the last axle otherwise.
    """
    n = len(psi)
    out = ChainShapes()
    out.axle_points = np.column_stack([np.asarray(x, float), np.asarray(y, float)])
    out.hitches = hitch_points(x, y, psi, vehicle)
    for i in range(n):
        h = float(psi[i])
        c, s = math.cos(h), math.sin(h)
        left = np.array([-s, c])
        axle = out.axle_points[i]
        if i == 0:
            out.bodies.append(_rect(axle[0], axle[1], h, TRACTOR_LENGTH_M / 2,
                                    TRACTOR_LENGTH_M / 2, TRACTOR_WIDTH_M / 2))
            half_track = vehicle.track / 2
        else:
            rear = vehicle.b if (i == n - 1 and vehicle.b > 0 and reversing) else 0.2
            out.bodies.append(_rect(axle[0], axle[1], h, TRAILER_FRONT_M, rear,
                                    TRAILER_WIDTH_M / 2))
            half_track = TRAILER_WIDTH_M / 2
            # drawbar of trailer i: its axle -> hitch i (L_i ahead)
            front = axle + vehicle.L[i - 1] * np.array([c, s])
            out.bars.append(np.array([axle, front]))
        for side in (1.0, -1.0):
            centre = axle + side * half_track * left
            out.wheels.append(_rect(centre[0], centre[1], h, WHEEL_DIAMETER_M / 2,
                                    WHEEL_DIAMETER_M / 2, WHEEL_WIDTH_M / 2))
        out.axles.append(np.array([axle + half_track * left, axle - half_track * left]))
        if i < n - 1:
            # the element's own link back to the next hitch (L0 / Lh behind the axle)
            out.bars.append(np.array([axle, out.hitches[i]]))
    if control is not None:
        out.control = np.asarray(control, dtype=float)
    else:
        out.control = control_point(x[-1], y[-1], psi[-1], vehicle.b, reversing)
    return out


def shapes_extent(shapes: ChainShapes) -> tuple[float, float, float, float]:
    pts = np.vstack([*shapes.bodies, *shapes.wheels, shapes.control[None, :]])
    return float(pts[:, 0].min()), float(pts[:, 0].max()), float(pts[:, 1].min()), \
        float(pts[:, 1].max())


# ---------------------------------------------------------------------------------------------
# Paths (the same definitions as firmware/include/marv/marv_path.h)
# ---------------------------------------------------------------------------------------------

class PathSpecError(ValueError):
    """The run's path spec is missing or not one of the four types."""


def lemniscate(a: float, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bernoulli lemniscate: x = a cos t / (1 + sin^2 t), y = a sin t cos t / (1 + sin^2 t)."""
    den = 1.0 + np.sin(t) ** 2
    return a * np.cos(t) / den, a * np.sin(t) * np.cos(t) / den


def sample_path(spec: dict[str, Any] | None, n: int = 721,
                around: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Points (x, y) along the path, in the direction of increasing path parameter.

    Closed curves are sampled over one period (first point repeated at the end). An infinite
    line is drawn over the stretch that covers `around` (points (k, 2), e.g. the trajectory)
    plus 1 m each side; 10 m each side of its point without `around`.
    """
    if not isinstance(spec, dict) or "type" not in spec:
        raise PathSpecError(f"no path spec (got {spec!r})")
    kind = spec["type"]
    try:
        if kind == "lemniscate":
            t = np.linspace(-math.pi, math.pi, n)
            return lemniscate(float(spec["a_m"]), t)
        if kind == "circle":
            r = float(spec["r_m"])
            t = np.linspace(-math.pi, math.pi, n)
            return r * np.cos(t), r * np.sin(t)
        if kind == "line":
            x0, y0 = float(spec["x0_m"]), float(spec["y0_m"])
            h = math.radians(float(spec["heading_deg"]))
            d = np.array([math.cos(h), math.sin(h)])
            if around is not None and len(around):
                s = (np.asarray(around, float) - np.array([x0, y0])) @ d
                s0, s1 = float(s.min()) - 1.0, float(s.max()) + 1.0
            else:
                s0, s1 = -10.0, 10.0
            s = np.linspace(s0, s1, 2)
            return x0 + s * d[0], y0 + s * d[1]
        if kind == "polyline":
            pts = np.asarray(spec["points"], dtype=float)
            if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 2:
                raise PathSpecError(f"polyline points must be [[x, y], ...] (got {spec['points']!r})")
            return pts[:, 0].copy(), pts[:, 1].copy()
    except (KeyError, TypeError, ValueError) as exc:
        if isinstance(exc, PathSpecError):
            raise
        raise PathSpecError(f"bad {kind} path spec {spec!r}: {exc!r}") from None
    raise PathSpecError(f"unknown path type {kind!r} (lemniscate, circle, line, polyline)")


def describe_path(spec: dict[str, Any] | None) -> str:
    """Short text for titles: 'lemniscate a = 2 m'."""
    if not isinstance(spec, dict):
        return "no path"
    kind = spec.get("type")
    if kind == "lemniscate":
        return f"lemniscate a = {spec.get('a_m')} m"
    if kind == "circle":
        return f"circle r = {spec.get('r_m')} m"
    if kind == "line":
        return f"line through ({spec.get('x0_m')}, {spec.get('y0_m')}) m at {spec.get('heading_deg')} deg"
    if kind == "polyline":
        return f"polyline of {len(spec.get('points') or [])} points"
    return str(kind)
