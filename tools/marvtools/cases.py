"""`tools/marv cases`: seeded sets of start configurations on the paper's lemniscate.

    tools/marv cases --set near|any --n N --seed S [--trailers N] [--speed V] [--duration S]
                     [--sensors ideal|encoders] [--hitch-noise COUNTS]

prints {"cases": [...]} (a scenario file, docs/simulator.md) on stdout.

- near: the chain's heading within 60 deg of the reversing direction, the control point
  <= 1 m off the path;
- any: the heading uniform over 360 deg, the control point <= 1 m off the path.

The chain is straight (every gamma 0), the path the paper's lemniscate a = 2 m, the method
`paper` (a sweep overrides it). The cases reverse: speed_mps = -V (the paper's convention: the
control point travels towards decreasing path parameter, the chain faces +T). The starts are
drawn as in simrun.random_cases (simrun.lemniscate_start): the same arguments give
byte-identical output, and the same --seed gives the same path points and offsets for every
set, speed and trailer count (paired comparisons). Case k (1-based) is named
`<set>_s<seed>_<kkkk>` and has the sim seed seed * 1,000,000 + k.
"""
from __future__ import annotations

import argparse
import json
import math
import random
import sys
from typing import Any

from marvtools.simrun import lemniscate_start

SETS = {
    # name: (largest heading deviation from the reversing direction (deg), largest offset (m))
    "near": (60.0, 1.0),
    "any": (180.0, 1.0),
}
LEMNISCATE_A_M = 2.0
DEFAULT_SPEED = 0.35
DEFAULT_DURATION = 60.0
DEFAULT_TRAILERS = 2
MAX_SPEED = 2.0            # the mission's limit on |speed_mps|
MAX_TRAILERS = 4
MAX_N = 999_999            # case k's seed is seed * 1e6 + k
MAX_SEED = 2 ** 32 - 1     # so that the case seeds stay below 2^53 (the scenario's limit)
MAX_DURATION = 1e6
SENSORS = ("ideal", "encoders")
MAX_HITCH_NOISE = 1000.0
# the default geometry (firmware/mission/src/mission.c, marv_mission_vehicle_default): every
# trailer 0.455 m hitch to axle, 0.28 m from a trailer's axle to the next hitch
DEFAULT_L_M = 0.455
DEFAULT_LH_M = 0.28


def vehicle(trailers: int) -> dict[str, Any]:
    """A valid vehicle of `trailers` trailers with the default lengths repeated."""
    v: dict[str, Any] = {"n_trailers": trailers, "L_m": [DEFAULT_L_M] * trailers}
    if trailers > 1:
        v["Lh_m"] = [DEFAULT_LH_M] * (trailers - 1)
    return v


def draw_starts(set_name: str, n: int, seed: int) -> list[dict[str, float]]:
    """The n seeded starts of a set (t, offset_m, dev_deg, x_m, y_m, heading_deg each)."""
    dev, off = SETS[set_name]
    rng = random.Random(seed)
    return [lemniscate_start(rng, LEMNISCATE_A_M, off, dev) for _ in range(n)]


def case_set(set_name: str, n: int, seed: int, *, trailers: int = DEFAULT_TRAILERS,
             speed: float = DEFAULT_SPEED, duration: float = DEFAULT_DURATION,
             sensors: str = "ideal", hitch_noise: float = 0.0) -> dict[str, Any]:
    """{"cases": [...]}: the set's n cases (see the module's docstring). sensors "encoders"
    (with hitch_noise counts std on the hitch encoders) feeds the controller from the
    simulated encoders instead of the true state."""
    if set_name not in SETS:
        raise ValueError(f"unknown set '{set_name}' (near, any)")
    if not 1 <= n <= MAX_N:
        raise ValueError(f"n must be in 1..{MAX_N}")
    if not 0 <= seed <= MAX_SEED:
        raise ValueError(f"seed must be in 0..{MAX_SEED}")
    if not 1 <= trailers <= MAX_TRAILERS:
        raise ValueError(f"trailers must be in 1..{MAX_TRAILERS}")
    if not (math.isfinite(speed) and 0.0 < speed <= MAX_SPEED):
        raise ValueError(f"speed must be in (0, {MAX_SPEED}]")
    if not (math.isfinite(duration) and 0.0 < duration <= MAX_DURATION):
        raise ValueError(f"duration must be in (0, {MAX_DURATION:g}]")
    if sensors not in SENSORS:
        raise ValueError(f"sensors must be one of {', '.join(SENSORS)}")
    if not (math.isfinite(hitch_noise) and 0.0 <= hitch_noise <= MAX_HITCH_NOISE):
        raise ValueError(f"hitch noise must be in [0, {MAX_HITCH_NOISE:g}] counts")
    if hitch_noise > 0.0 and sensors != "encoders":
        raise ValueError("hitch noise needs sensors encoders")
    cases = []
    for k, st in enumerate(draw_starts(set_name, n, seed), start=1):
        initial: dict[str, Any] = {"x_m": round(st["x_m"], 6), "y_m": round(st["y_m"], 6),
                                   "heading_deg": round(st["heading_deg"], 4)}
        for i in range(1, trailers + 1):
            initial[f"gamma{i}_deg"] = 0.0
        case: dict[str, Any] = {
            "name": f"{set_name}_s{seed}_{k:04d}",
            "path": {"type": "lemniscate", "a_m": LEMNISCATE_A_M},
            "speed_mps": -speed,
            "duration_s": duration,
            "initial": initial,
            "vehicle": vehicle(trailers),
            "method": "paper",
            "seed": seed * 1_000_000 + k,
        }
        if sensors != "ideal":
            case["sensors"] = sensors
        if hitch_noise > 0.0:
            case["noise"] = {"hitch_counts_std": hitch_noise}
        cases.append(case)
    return {"cases": cases}


def dumps(doc: dict[str, Any]) -> str:
    """The file's text: one case per line."""
    return '{"cases": [\n' + ",\n".join(json.dumps(c) for c in doc["cases"]) + "\n]}\n"


# --------------------------------------------------------------------------------------------
# argument types (shared with `tools/marv results`): a bad value is argparse's usage error, exit 2


def _number(text: str, what: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{what}: not a number: '{text}'") from None
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"{what}: must be finite, got '{text}'")
    return x


def _integer(text: str, what: str, lo: int, hi: int) -> int:
    try:
        k = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{what}: not an integer: '{text}'") from None
    if not lo <= k <= hi:
        raise argparse.ArgumentTypeError(f"{what}: must be in {lo}..{hi}, got {k}")
    return k


def speed_type(text: str) -> float:
    v = _number(text, "speed")
    if not 0.0 < v <= MAX_SPEED:
        raise argparse.ArgumentTypeError(
            f"speed: a magnitude in (0, {MAX_SPEED:g}] m/s (the cases reverse), got {text}")
    return v


def duration_type(text: str) -> float:
    d = _number(text, "duration")
    if not 0.0 < d <= MAX_DURATION:
        raise argparse.ArgumentTypeError(f"duration: must be in (0, {MAX_DURATION:g}] s, got {text}")
    return d


def n_type(text: str) -> int:
    return _integer(text, "n", 1, MAX_N)


def seed_type(text: str) -> int:
    return _integer(text, "seed", 0, MAX_SEED)


def trailers_type(text: str) -> int:
    return _integer(text, "trailers", 1, MAX_TRAILERS)


def sensors_type(text: str) -> str:
    if text not in SENSORS:
        raise argparse.ArgumentTypeError(f"sensors: '{text}' (choose from ideal, encoders)")
    return text


def hitch_noise_type(text: str) -> float:
    x = _number(text, "hitch-noise")
    if not 0.0 <= x <= MAX_HITCH_NOISE:
        raise argparse.ArgumentTypeError(
            f"hitch-noise: counts std in [0, {MAX_HITCH_NOISE:g}], got {text}")
    return x


def add_sensor_arguments(p: argparse.ArgumentParser) -> None:
    """--sensors and --hitch-noise (shared with `tools/marv results`)."""
    p.add_argument("--sensors", type=sensors_type, default="ideal", metavar="ideal|encoders",
                   help="what the controller reads: the true state (ideal, default) or the "
                        "simulated wheel and hitch encoders")
    p.add_argument("--hitch-noise", type=hitch_noise_type, default=0.0, metavar="COUNTS",
                   help="hitch encoder noise, counts std (with --sensors encoders; default 0)")


def sensor_arguments_error(args: argparse.Namespace) -> str | None:
    if args.hitch_noise > 0.0 and args.sensors != "encoders":
        return "--hitch-noise needs --sensors encoders"
    return None


def set_type(text: str) -> str:
    if text not in SETS:
        raise argparse.ArgumentTypeError(f"set: unknown set '{text}' (choose from near, any)")
    return text


def list_type(item: Any, what: str) -> Any:
    """A comma-separated list of `item` values, non-empty, without repeats."""

    def parse(text: str) -> list[Any]:
        parts = [p.strip() for p in text.split(",")]
        if not parts or any(not p for p in parts):
            raise argparse.ArgumentTypeError(f"{what}: expected a comma-separated list, got '{text}'")
        values = [item(p) for p in parts]
        if len(set(values)) != len(values):
            raise argparse.ArgumentTypeError(f"{what}: a value is repeated in '{text}'")
        return values

    return parse


# --------------------------------------------------------------------------------------------
# the command


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--set", required=True, type=set_type, metavar="near|any",
                   help="near: heading within 60 deg of the reversing direction; any: heading "
                        "uniform over 360 deg (both: control point <= 1 m off the path)")
    p.add_argument("--n", required=True, type=n_type, metavar="N",
                   help=f"number of cases (1..{MAX_N})")
    p.add_argument("--seed", required=True, type=seed_type, metavar="S",
                   help=f"random seed (0..{MAX_SEED}); the same arguments give the same file")
    p.add_argument("--trailers", type=trailers_type, default=DEFAULT_TRAILERS, metavar="N",
                   help=f"trailers of the vehicle, 1..{MAX_TRAILERS} (default {DEFAULT_TRAILERS}; "
                        f"default lengths: L {DEFAULT_L_M} m, Lh {DEFAULT_LH_M} m)")
    p.add_argument("--speed", type=speed_type, default=DEFAULT_SPEED, metavar="V",
                   help=f"reversing speed magnitude in (0, {MAX_SPEED:g}] m/s, written as "
                        f"speed_mps = -V (default {DEFAULT_SPEED})")
    p.add_argument("--duration", type=duration_type, default=DEFAULT_DURATION, metavar="S",
                   help=f"duration_s of every case (default {DEFAULT_DURATION:g})")
    add_sensor_arguments(p)


def main(args: argparse.Namespace) -> int:
    err = sensor_arguments_error(args)
    if err:
        print(f"tools/marv cases: {err}", file=sys.stderr)
        return 2
    doc = case_set(args.set, args.n, args.seed, trailers=args.trailers, speed=args.speed,
                   duration=args.duration, sensors=args.sensors, hitch_noise=args.hitch_noise)
    try:
        sys.stdout.write(dumps(doc))
        sys.stdout.flush()
    except BrokenPipeError:
        return 1
    return 0
