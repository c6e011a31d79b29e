"""Progress on a terminal, quiet elsewhere: the one progress helper of marv's tools.

Long work (sweeps, the demo's stages, live runs, the soak) shows a tqdm bar on stderr when
stderr is a terminal, and nothing at all otherwise (a log file, a pipe, CI, pytest's capture):
the text a tool prints for the record is the same either way.

    with progress.bar(total=len(jobs), desc="sweep", unit="run") as bar:
        for ...:
            bar.update()

    with progress.stage("demo: live runs"):   # one line "demo: live runs ... 12.3 s" on a tty
        ...

MARV_PROGRESS=1 forces the bars on (tests of the terminal form use it), MARV_PROGRESS=0 off.
"""
from __future__ import annotations

import contextlib
import io
import os
import sys
import time
from typing import Any, Iterator, TextIO


def enabled(stream: TextIO | None = None) -> bool:
    """Whether progress is shown on `stream` (default stderr)."""
    force = os.environ.get("MARV_PROGRESS", "")
    if force in ("0", "1"):
        return force == "1"
    s = stream if stream is not None else sys.stderr
    try:
        return bool(s.isatty())
    except (AttributeError, ValueError):
        return False


class _Quiet:
    """The stand-in for a bar when progress is off: same calls, no output."""

    n = 0

    def __init__(self, total: int | None = None) -> None:
        self.total = total

    def update(self, k: int = 1) -> None:
        self.n += k

    def set_postfix_str(self, s: str = "", refresh: bool = True) -> None:
        pass

    def set_description_str(self, s: str = "", refresh: bool = True) -> None:
        pass

    def close(self) -> None:
        pass

    def __enter__(self) -> "_Quiet":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def bar(total: int | None = None, desc: str = "", unit: str = "it",
        stream: TextIO | None = None, **kw: Any) -> Any:
    """A tqdm bar on a terminal (stderr by default); a silent stand-in otherwise.

    Without tqdm installed (a bare checkout outside .venv) the stand-in is used too.
    """
    s = stream if stream is not None else sys.stderr
    if not enabled(s):
        return _Quiet(total)
    try:
        from tqdm import tqdm  # type: ignore[import-untyped]
    except ImportError:
        return _Quiet(total)
    # a terminal that reports no size (a fresh pty, a serial console) gets 80 columns, not 0
    try:
        cols = os.get_terminal_size(s.fileno()).columns
    except (AttributeError, OSError, ValueError, io.UnsupportedOperation):
        cols = 0
    size = {"dynamic_ncols": True} if cols > 0 else {"ncols": 80, "nrows": 24}
    return tqdm(total=total, desc=desc, unit=unit, file=s, leave=kw.pop("leave", True),
                **size, **kw)


def echo(text: str, stream: TextIO | None = None) -> None:
    """Print a line of output (stdout by default) without breaking a bar on the terminal."""
    out = stream if stream is not None else sys.stdout
    if enabled():
        try:
            from tqdm import tqdm  # type: ignore[import-untyped]
        except ImportError:
            pass
        else:
            tqdm.write(text, file=out)
            return
    print(text, file=out, flush=True)


@contextlib.contextmanager
def _ticking(b: Any, interval_s: float, update: Any = None) -> Iterator[None]:
    """Refresh bar `b` from a background thread every `interval_s` while the block runs
    (calling `update(b)` first, if given); the bar is closed at the end."""
    import threading

    stop = threading.Event()

    def tick() -> None:
        while not stop.wait(interval_s):
            if update is not None:
                update(b)
            b.refresh()

    th = threading.Thread(target=tick, name="marv-progress", daemon=True)
    th.start()
    try:
        yield
    finally:
        stop.set()
        th.join()
        b.close()


@contextlib.contextmanager
def stage(label: str, stream: TextIO | None = None, interval_s: float = 1.0) -> Iterator[None]:
    """A stage of long work: a line with its elapsed time, kept moving by a background thread,
    on a terminal; nothing otherwise."""
    s = stream if stream is not None else sys.stderr
    if not enabled(s):
        yield
        return
    b = bar(total=None, desc=label, unit="", stream=s, bar_format="{desc} ... {elapsed}")
    t0 = time.monotonic()
    with _ticking(b, interval_s):
        try:
            yield
        finally:
            b.set_description_str(f"{label} ({time.monotonic() - t0:.1f} s)")


@contextlib.contextmanager
def clock(total_s: float, desc: str, stream: TextIO | None = None,
          interval_s: float = 0.5) -> Iterator[None]:
    """A bar of seconds for work that runs in real time (a live run of `total_s` seconds):
    a background thread moves it with the wall clock until the block ends."""
    s = stream if stream is not None else sys.stderr
    if not enabled(s) or not total_s > 0:
        yield
        return
    b = bar(total=round(total_s, 1), desc=desc, unit="s", stream=s,
            bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.0f}/{total:.0f} s")
    t0 = time.monotonic()

    def follow(bb: Any) -> None:
        bb.n = min(total_s, time.monotonic() - t0)

    with _ticking(b, interval_s, follow):
        yield
