"""Read an LCM log of a marv run into numpy arrays, one dict per channel.

    from marvtools import logread
    run = logread.read_log("out/paper/paper_a_paper.lcmlog")
    run.state["t"], run.state["gamma"]      # (n,), (n, N) in rad
    run.ctrl["K1"], run.info.method         # None when the log has no such channel

Channels and types are those of lcm_types/ (lcmtypes.CHANNELS); every event on one of them
must decode with the generated Python type. A missing file, a log that is truncated or corrupt
(bytes that are no complete event), an event that does not decode, or a log without any of
marv's channels raise `LogReadError` with a message that names the file and the problem; the
commands turn it into that message and exit status 2.

Time: every series has "t", the run's own time t_s (seconds since the start of the run), as
published; "utime" is kept as well.
"""
from __future__ import annotations

import json
import os
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from marvtools import lcmtypes

if TYPE_CHECKING:
    import numpy as np

#: The channels that carry a run (MARV_CAN is raw bus traffic: counted, not decoded).
RUN_CHANNELS = ("MARV_STATE", "MARV_WHEEL_CMD", "MARV_CTRL_STATUS", "MARV_RUN_INFO")


class LogReadError(Exception):
    """The log cannot be used: missing, truncated, corrupt, or without marv's channels."""


@dataclass
class RunInfo:
    """MARV_RUN_INFO of the run (defaults when the log has none)."""
    scenario_name: str = "unknown scenario"
    method: str = "unknown method"
    scenario: dict[str, Any] = field(default_factory=dict)
    source: str = ""
    present: bool = False          # the log had a MARV_RUN_INFO event
    warning: str = ""              # e.g. scenario_json is not valid JSON

    @property
    def path_spec(self) -> dict[str, Any] | None:
        spec = self.scenario.get("path")
        return spec if isinstance(spec, dict) else None

    @property
    def jackknife_deg(self) -> float:
        value = self.scenario.get("jackknife_deg", 90.0)
        return float(value) if isinstance(value, (int, float)) else 90.0

    @property
    def speed_mps(self) -> float | None:
        value = self.scenario.get("speed_mps")
        return float(value) if isinstance(value, (int, float)) else None

    def title(self) -> str:
        """'<scenario> - method <method>' (plus the source when known)."""
        text = f"{self.scenario_name} \u2014 method {self.method}"
        return f"{text} ({self.source})" if self.source else text


@dataclass
class RunLog:
    """Everything plotted from one log. A channel the log lacks is None."""
    path: Path
    info: RunInfo
    state: dict[str, np.ndarray] | None = None
    wheel: dict[str, np.ndarray] | None = None
    ctrl: dict[str, np.ndarray] | None = None
    counts: dict[str, int] = field(default_factory=dict)   # events per channel, all channels
    n_trailers: int = 0
    partial: str = ""              # set when read with strict=False and the tail was damaged

    @property
    def duration_s(self) -> float:
        if self.state is None or len(self.state["t"]) == 0:
            return 0.0
        t = self.state["t"]
        return float(t[-1] - t[0])

    def require_state(self) -> dict[str, np.ndarray]:
        if self.state is None or len(self.state["t"]) == 0:
            raise LogReadError(f"{self.path}: no MARV_STATE events (the plant state), nothing "
                               f"to draw; channels in the log: {_describe(self.counts)}")
        return self.state


def _describe(counts: dict[str, int]) -> str:
    if not counts:
        return "none"
    return ", ".join(f"{ch} ({n})" for ch, n in sorted(counts.items()))


SYNC_WORD = 0xEDA1DA01
HEADER = struct.Struct(">IqqII")        # sync, event number, timestamp, channel len, data len
MAX_CHANNEL_LEN = 255


def scan_events(data: bytes) -> tuple[list[tuple[str, bytes]], int, str]:
    """Check the framing of an LCM log: (events, end of the last good one, problem or "").

    liblcm's reader trusts the lengths in each event header (a corrupt data length can crash
    it), so the framing is checked here first, in Python, before liblcm reads the file."""
    events: list[tuple[str, bytes]] = []
    pos, size = 0, len(data)
    while pos < size:
        if size - pos < HEADER.size:
            return events, pos, f"{size - pos} bytes after event {len(events)} are an " \
                                f"incomplete event header (the log is truncated)"
        sync, _num, _ts, clen, dlen = HEADER.unpack_from(data, pos)
        if sync != SYNC_WORD:
            return events, pos, f"no event starts at byte {pos} (sync word {sync:#010x}, " \
                                f"expected {SYNC_WORD:#010x}): the log is corrupt"
        if not 0 < clen <= MAX_CHANNEL_LEN:
            return events, pos, f"event {len(events) + 1} at byte {pos} has an invalid " \
                                f"channel length {clen}: the log is corrupt"
        end = pos + HEADER.size + clen + dlen
        if end > size:
            return events, pos, f"event {len(events) + 1} at byte {pos} needs {end - pos} " \
                                f"bytes, only {size - pos} are left"
        c0 = pos + HEADER.size
        try:
            channel = data[c0: c0 + clen].decode("utf-8")
        except UnicodeDecodeError:
            return events, pos, f"event {len(events) + 1} at byte {pos} has a channel name " \
                                "that is not text: the log is corrupt"
        events.append((channel, data[c0 + clen: end]))
        pos = end
    return events, pos, ""


def _raw_events(path: Path, strict: bool) -> tuple[list[tuple[str, bytes]], str]:
    """All complete events (channel, data); raises LogReadError for damage (strict)."""
    import lcm

    data = path.read_bytes()
    scanned, end, problem = scan_events(data)
    if not scanned:
        raise LogReadError(f"{path}: not an LCM log: no complete event in its {len(data)} "
                           f"bytes ({problem})")
    if problem:
        what = f"{path}: truncated or corrupt log: {problem}; {len(scanned)} good events " \
               f"(bytes 0..{end} of {len(data)})"
        if strict:
            raise LogReadError(what + "; use --partial to read the events before the damage")
        return scanned, what
    # The framing is sound: read it as every LCM tool does.
    events: list[tuple[str, bytes]] = []
    try:
        log = lcm.EventLog(str(path), "r")
        try:
            for ev in log:
                events.append((ev.channel, bytes(ev.data)))
        finally:
            log.close()
    except (OSError, ValueError) as exc:
        raise LogReadError(f"{path}: liblcm cannot read the log ({exc})") from None
    if events != scanned:
        raise LogReadError(f"{path}: liblcm reads {len(events)} events, the framing check "
                           f"{len(scanned)}: the log is corrupt")
    return events, ""


def _decode_all(path: Path, channel: str, cls: type, blobs: list[bytes],
                skipped: list[str] | None = None) -> list[Any]:
    """Decode every message; skipped=None: an undecodable one is an error, else it is noted."""
    msgs = []
    for k, data in enumerate(blobs):
        try:
            msgs.append(cls.decode(data))
        except (ValueError, struct.error, IndexError, UnicodeDecodeError, OverflowError) as exc:
            if skipped is not None:
                skipped.append(f"event {k + 1} on {channel}")
                continue
            raise LogReadError(
                f"{path}: event {k + 1} on {channel} does not decode as marv.{cls.__name__} "
                f"({exc}); the log is corrupt or was written with other message types") from None
    return msgs


def _state_arrays(path: Path, msgs: list[Any]) -> tuple[dict[str, np.ndarray], int]:
    import numpy as np

    n_el = {int(m.n_elements) for m in msgs}
    n_tr = {int(m.n_trailers) for m in msgs}
    if len(n_el) != 1 or len(n_tr) != 1:
        raise LogReadError(f"{path}: MARV_STATE changes its number of elements within the log "
                           f"(n_elements {sorted(n_el)}, n_trailers {sorted(n_tr)})")
    ne, nt = n_el.pop(), n_tr.pop()
    if ne != nt + 1 or nt < 1:
        raise LogReadError(f"{path}: MARV_STATE has n_elements={ne}, n_trailers={nt} "
                           "(expected n_elements = n_trailers + 1 >= 2)")
    f = np.array
    state = {
        "utime": f([m.utime for m in msgs], dtype=np.int64),
        "t": f([m.t_s for m in msgs], dtype=float),
        "x": f([list(m.x) for m in msgs], dtype=float).reshape(-1, ne),
        "y": f([list(m.y) for m in msgs], dtype=float).reshape(-1, ne),
        "psi": f([list(m.psi) for m in msgs], dtype=float).reshape(-1, ne),
        "gamma": f([list(m.gamma) for m in msgs], dtype=float).reshape(-1, nt),
        "u0": f([m.u0 for m in msgs], dtype=float),
        "w0": f([m.w0 for m in msgs], dtype=float),
        "wheel_left": f([m.wheel_left_mps for m in msgs], dtype=float),
        "wheel_right": f([m.wheel_right_mps for m in msgs], dtype=float),
        "xc": f([m.xc for m in msgs], dtype=float),
        "yc": f([m.yc for m in msgs], dtype=float),
        "jackknife": f([bool(m.jackknife) for m in msgs], dtype=bool),
    }
    return state, nt


def _wheel_arrays(msgs: list[Any]) -> dict[str, np.ndarray]:
    import numpy as np

    return {
        "utime": np.array([m.utime for m in msgs], dtype=np.int64),
        "t": np.array([m.t_s for m in msgs], dtype=float),
        "left": np.array([m.left_mps for m in msgs], dtype=float),
        "right": np.array([m.right_mps for m in msgs], dtype=float),
        "enable": np.array([bool(m.enable) for m in msgs], dtype=bool),
        "counter": np.array([m.counter for m in msgs], dtype=np.int64),
    }


CTRL_FIELDS = ("t_s", "K1", "K2", "ku", "kw", "cross_track_m", "u0ref", "w0ref", "path_param",
               "xd", "yd")


def _ctrl_arrays(msgs: list[Any]) -> dict[str, np.ndarray]:
    import numpy as np

    out = {name if name != "t_s" else "t": np.array([getattr(m, name) for m in msgs], dtype=float)
           for name in CTRL_FIELDS}
    out["utime"] = np.array([m.utime for m in msgs], dtype=np.int64)
    out["mode"] = np.array([m.mode for m in msgs], dtype=np.int64)
    out["fault"] = np.array([m.fault for m in msgs], dtype=np.int64)
    return out


def _run_info(path: Path, msgs: list[Any]) -> RunInfo:
    m = msgs[0]
    info = RunInfo(scenario_name=m.scenario_name or "unnamed scenario",
                   method=m.method or "unknown method", source=m.source or "", present=True)
    text = m.scenario_json or ""
    if text.strip():
        try:
            scenario = json.loads(text)
        except json.JSONDecodeError as exc:
            info.warning = f"{path}: MARV_RUN_INFO scenario_json is not valid JSON ({exc})"
        else:
            if isinstance(scenario, dict):
                info.scenario = scenario
            else:
                info.warning = f"{path}: MARV_RUN_INFO scenario_json is not a JSON object"
    return info


def read_log(path: str | os.PathLike[str], strict: bool = True) -> RunLog:
    """Read and decode a marv log. strict=False keeps the events before a damaged tail."""
    p = Path(path)
    if not p.exists():
        raise LogReadError(f"{p}: no such file")
    if p.is_dir():
        raise LogReadError(f"{p}: is a folder, not an LCM log file")
    if p.stat().st_size == 0:
        raise LogReadError(f"{p}: empty file, not an LCM log")
    marv = lcmtypes.import_types()     # TypesNotBuilt when the build tree has none
    events, damage = _raw_events(p, strict)

    blobs: dict[str, list[bytes]] = {}
    for channel, data in events:
        blobs.setdefault(channel, []).append(data)
    counts = {ch: len(v) for ch, v in blobs.items()}
    if not any(ch in blobs for ch in lcmtypes.CHANNELS):
        raise LogReadError(f"{p}: no marv channels in this log (expected "
                           f"{', '.join(lcmtypes.CHANNELS)}; it has {_describe(counts)})")

    skipped: list[str] | None = [] if damage else None    # --partial: drop the damaged ones

    def decoded(channel: str) -> list[Any]:
        cls = getattr(marv, lcmtypes.CHANNELS[channel])
        return _decode_all(p, channel, cls, blobs.get(channel, []), skipped)

    run = RunLog(path=p, info=RunInfo(), counts=counts, partial=damage)
    msgs = {ch: decoded(ch) for ch in lcmtypes.CHANNELS if ch in blobs}
    if msgs.get("MARV_RUN_INFO"):
        run.info = _run_info(p, msgs["MARV_RUN_INFO"])
    if msgs.get("MARV_STATE"):
        run.state, run.n_trailers = _state_arrays(p, msgs["MARV_STATE"])
    if msgs.get("MARV_WHEEL_CMD"):
        run.wheel = _wheel_arrays(msgs["MARV_WHEEL_CMD"])
    if msgs.get("MARV_CTRL_STATUS"):
        run.ctrl = _ctrl_arrays(msgs["MARV_CTRL_STATUS"])
    # MARV_CAN is decoded (checked) but not kept: the CAN tools read the raw frames
    if skipped:
        run.partial += f"; left out, not decodable: {', '.join(skipped)}"
    return run
