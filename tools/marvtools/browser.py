"""A page checked the way a person sees it: headless Chromium opens it, says which images
loaded, and takes a screenshot. `tools/marv browse PAGE.html [--screenshot PNG]`.

Standard library only. Chromium (Debian `chromium`, installed by the set-up) is driven over
the Chrome DevTools Protocol on `--remote-debugging-pipe`: commands are JSON objects, each
ended by a NUL byte, written to the browser's fd 3; answers and events come back the same way
on its fd 4. No WebDriver, no network port.

What is checked, after the page's `load` event (every <img> scrolled into view first, so a
lazily loaded one is fetched too):
- every <img> element: `complete` and `naturalWidth > 0` (a missing or broken file has
  naturalWidth 0);
- the page's title and the number of <img>, <table> and <a> elements;
- a screenshot (PNG) of the page from its top, `width` x `height` CSS pixels.
"""
from __future__ import annotations

import argparse
import base64
import fcntl
import json
import os
import select
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

#: Where Debian's package puts the browser, then what PATH gives.
CANDIDATES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


class BrowserError(RuntimeError):
    """The browser is missing, did not start, or did not answer in time."""


def find_chromium() -> str | None:
    """The browser to run: $MARV_CHROMIUM, else the first of CANDIDATES on PATH."""
    env = os.environ.get("MARV_CHROMIUM")
    if env:
        return env if shutil.which(env) else None
    for name in CANDIDATES:
        path = shutil.which(name)
        if path:
            return path
    return None


@dataclass
class ImageState:
    src: str
    complete: bool
    natural_width: int
    natural_height: int

    @property
    def loaded(self) -> bool:
        return self.complete and self.natural_width > 0


@dataclass
class PageCheck:
    url: str
    title: str
    images: list[ImageState] = field(default_factory=list)
    tables: int = 0
    links: int = 0
    screenshot: Path | None = None

    @property
    def broken(self) -> list[str]:
        return [i.src for i in self.images if not i.loaded]

    @property
    def loaded(self) -> int:
        return sum(1 for i in self.images if i.loaded)

    def summary(self) -> str:
        text = (f"{self.loaded}/{len(self.images)} images loaded, {self.tables} tables, "
                f"{self.links} links; title {self.title!r}")
        if self.broken:
            text += "; NOT loaded: " + ", ".join(self.broken[:10])
            if len(self.broken) > 10:
                text += f" (+{len(self.broken) - 10} more)"
        return text


class _Cdp:
    """One Chromium process and its DevTools pipe."""

    def __init__(self, exe: str, timeout: float) -> None:
        self.timeout = timeout
        self.profile = tempfile.TemporaryDirectory(prefix="marv-chromium-")
        to_browser_r, self._w = os.pipe()        # we write commands, the browser reads fd 3
        self._r, from_browser_w = os.pipe()      # the browser writes fd 4, we read

        def child_fds() -> None:
            # via fds >= 10 first: a pipe end may itself be fd 3 or 4, and dup2 onto itself
            # would leave it close-on-exec
            a = fcntl.fcntl(to_browser_r, fcntl.F_DUPFD, 10)
            b = fcntl.fcntl(from_browser_w, fcntl.F_DUPFD, 10)
            os.dup2(a, 3)
            os.dup2(b, 4)
            os.close(a)
            os.close(b)

        cmd = [exe, "--headless=new", "--remote-debugging-pipe", "--no-sandbox",
               "--disable-gpu", "--disable-dev-shm-usage", "--no-first-run",
               "--no-default-browser-check", "--disable-extensions", "--mute-audio",
               "--hide-scrollbars", "--allow-file-access-from-files",
               f"--user-data-dir={self.profile.name}", "about:blank"]
        # the browser's messages go to a file (never read, a pipe would fill and block it)
        self.errlog = Path(self.profile.name) / "chromium-stderr.txt"
        try:
            with open(self.errlog, "wb") as err:
                self.proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL,
                                             stdout=subprocess.DEVNULL, stderr=err,
                                             preexec_fn=child_fds, close_fds=False,
                                             start_new_session=True)
        except OSError as exc:
            os.close(to_browser_r)
            os.close(from_browser_w)
            self._close_pipes()
            self.profile.cleanup()
            raise BrowserError(f"cannot start {exe}: {exc.strerror}") from None
        os.close(to_browser_r)
        os.close(from_browser_w)
        self._buf = bytearray()
        self._next_id = 0
        self.events: list[dict[str, Any]] = []
        self.step = "starting"

    def _close_pipes(self) -> None:
        for fd in (self._w, self._r):
            try:
                os.close(fd)
            except OSError:
                pass

    def close(self) -> None:
        try:
            if self.proc.poll() is None:
                try:
                    self.send("Browser.close", wait=False)
                except BrowserError:
                    pass
                try:
                    self.proc.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    self.proc.kill()
                    self.proc.wait()
        finally:
            self._close_pipes()
            try:                               # its helper processes too
                os.killpg(self.proc.pid, signal.SIGKILL)
            except OSError:
                pass
            self.profile.cleanup()

    def _stderr_tail(self) -> str:
        try:
            text = self.errlog.read_text(errors="replace").strip().splitlines()
        except OSError:
            return ""
        return "; ".join(text[-3:])

    def _read_message(self, deadline: float) -> dict[str, Any]:
        start = 0
        while (end := self._buf.find(b"\0", start)) < 0:
            start = len(self._buf)              # search only what arrives next
            left = deadline - time.monotonic()
            if left <= 0:
                raise BrowserError(f"no answer within {self.timeout:g} s while {self.step}")
            ready, _, _ = select.select([self._r], [], [], left)
            if not ready:
                continue
            chunk = os.read(self._r, 1 << 20)
            if not chunk:
                tail = self._stderr_tail()
                raise BrowserError("Chromium closed its DevTools pipe"
                                   + (f" ({tail})" if tail else ""))
            self._buf += chunk
        raw = bytes(self._buf[:end])
        del self._buf[:end + 1]
        return json.loads(raw)

    def send(self, method: str, params: dict[str, Any] | None = None,
             session: str | None = None, wait: bool = True) -> dict[str, Any]:
        self.step = f"waiting for {method}"
        self._next_id += 1
        msg: dict[str, Any] = {"id": self._next_id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        data = json.dumps(msg).encode() + b"\0"
        try:
            while data:
                n = os.write(self._w, data)
                data = data[n:]
        except BrokenPipeError:
            raise BrowserError("Chromium exited" + (f" ({t})" if (t := self._stderr_tail())
                                                    else "")) from None
        if not wait:
            return {}
        deadline = time.monotonic() + self.timeout
        while True:
            reply = self._read_message(deadline)
            if reply.get("id") == self._next_id:
                if "error" in reply:
                    raise BrowserError(f"{method}: {reply['error'].get('message', reply['error'])}")
                return reply.get("result", {})
            if "method" in reply:
                self.events.append(reply)

    def wait_event(self, method: str, session: str | None = None) -> dict[str, Any]:
        self.step = f"waiting for {method} (the page loading)"
        def match(ev: dict[str, Any]) -> bool:
            return ev.get("method") == method and (session is None
                                                   or ev.get("sessionId") == session)

        for k, ev in enumerate(self.events):
            if match(ev):
                del self.events[k]
                return ev
        deadline = time.monotonic() + self.timeout
        while True:
            ev = self._read_message(deadline)
            if match(ev):
                return ev
            if "method" in ev:
                self.events.append(ev)


_IMAGES_JS = """
(async () => {
  const imgs = Array.from(document.images);
  for (const img of imgs) { img.loading = 'eager'; img.scrollIntoView(); }
  await Promise.all(imgs.map(img => img.complete ? null :
      new Promise(r => { img.addEventListener('load', r); img.addEventListener('error', r); })));
  window.scrollTo(0, 0);
  return JSON.stringify({
    title: document.title,
    tables: document.querySelectorAll('table').length,
    links: document.querySelectorAll('a[href]').length,
    images: imgs.map(i => [i.getAttribute('src') || '', i.complete, i.naturalWidth,
                           i.naturalHeight]),
  });
})()
"""


def check_page(page: str | Path, screenshot: str | Path | None = None, *, width: int = 1280,
               height: int = 1600, timeout: float = 60.0,
               exe: str | None = None) -> PageCheck:
    """Open `page` (a file path or a URL) in headless Chromium; see the module's doc."""
    if not timeout > 0:
        raise BrowserError(f"the timeout must be > 0 s, not {timeout:g}")
    if screenshot is not None:
        out = Path(screenshot)
        if out.is_dir():
            raise BrowserError(f"--screenshot {out}: is a folder, give a file name (.png)")
        try:
            out.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise BrowserError(f"--screenshot {out}: cannot make its folder: "
                               f"{exc.strerror}") from None
    exe = exe or find_chromium()
    if exe is None:
        raise BrowserError("no Chromium here (Debian package `chromium`; `tools/marv setup` "
                           "installs it)")
    if isinstance(page, Path) or "://" not in str(page):
        path = Path(page).resolve()
        if not path.is_file():
            raise BrowserError(f"{page}: no such file")
        url = path.as_uri()
    else:
        url = str(page)
    cdp = _Cdp(exe, timeout)
    try:
        targets = cdp.send("Target.getTargets")["targetInfos"]
        pages = [t for t in targets if t.get("type") == "page"]
        target = pages[0]["targetId"] if pages else \
            cdp.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        session = cdp.send("Target.attachToTarget",
                           {"targetId": target, "flatten": True})["sessionId"]
        cdp.send("Page.enable", session=session)
        cdp.send("Emulation.setDeviceMetricsOverride",
                 {"width": width, "height": height, "deviceScaleFactor": 1, "mobile": False},
                 session=session)
        nav = cdp.send("Page.navigate", {"url": url}, session=session)
        if nav.get("errorText"):
            raise BrowserError(f"{url}: {nav['errorText']}")
        cdp.wait_event("Page.loadEventFired", session)
        res = cdp.send("Runtime.evaluate", {"expression": _IMAGES_JS, "awaitPromise": True,
                                            "returnByValue": True}, session=session)
        if "exceptionDetails" in res:
            raise BrowserError(f"the page check failed: {res['exceptionDetails'].get('text')}")
        info = json.loads(res["result"]["value"])
        check = PageCheck(url=url, title=info["title"], tables=info["tables"],
                          links=info["links"],
                          images=[ImageState(s, bool(c), int(w), int(h))
                                  for s, c, w, h in info["images"]])
        if screenshot is not None:
            shot = cdp.send("Page.captureScreenshot",
                            {"format": "png", "clip": {"x": 0, "y": 0, "width": width,
                                                       "height": height, "scale": 1}},
                            session=session)
            out = Path(screenshot)
            try:
                out.write_bytes(base64.b64decode(shot["data"]))
            except OSError as exc:
                raise BrowserError(f"--screenshot {out}: cannot write: {exc.strerror}") from None
            check.screenshot = out
        return check
    finally:
        cdp.close()


def main(args: argparse.Namespace) -> int:
    """`tools/marv browse PAGE.html [--screenshot PNG]`."""
    def on_term(signum: int, _frame: Any) -> None:
        raise SystemExit(128 + signum)      # through check_page's finally: browser closed,
                                            # its profile folder removed
    signal.signal(signal.SIGTERM, on_term)
    try:
        check = check_page(args.page, args.screenshot, width=args.width, height=args.height,
                           timeout=args.timeout)
    except BrowserError as exc:
        print(f"tools/marv browse: error: {exc}", file=sys.stderr)
        return 2
    print(f"{args.page}: {check.summary()}")
    if check.screenshot:
        print(f"screenshot: {check.screenshot}")
    return 1 if check.broken else 0


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("page", metavar="PAGE.html", help="an HTML file (or a URL) to open")
    p.add_argument("--screenshot", metavar="PNG", help="save a screenshot of the page's top")
    p.add_argument("--width", type=int, default=1280, help="viewport width, CSS px (1280)")
    p.add_argument("--height", type=int, default=1600, help="viewport height, CSS px (1600)")
    p.add_argument("--timeout", type=float, default=60.0, metavar="S",
                   help="seconds to wait for each answer of the browser (60)")
