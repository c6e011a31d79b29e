"""marvtools.browser / `tools/marv browse`: pages opened in a real headless Chromium.

The demo's report is checked in tests/python/test_demo.py with the same function; here the
checker itself is shown to tell a loaded image from a missing or corrupt one, and a real report
(tools/marv report on a run's log) to load every figure.
"""
from __future__ import annotations

import json

import pytest

from logfactory import run_tool
from marvtools import browser, lcmtypes

needs_chromium = pytest.mark.skipif(browser.find_chromium() is None,
                                    reason="no Chromium (Debian chromium; tools/marv setup)")


def _png(path, w=300, h=200, color=(200, 30, 30)):
    from PIL import Image

    Image.new("RGB", (w, h), color).save(path)


@needs_chromium
def test_loaded_missing_and_corrupt_images_are_told_apart(tmp_path):
    _png(tmp_path / "red.png", 300, 200)
    (tmp_path / "corrupt.png").write_bytes(b"\x89PNG\r\n\x1a\n" + b"\x00" * 64)
    (tmp_path / "page.html").write_text(
        "<html><head><title>three images</title></head><body>"
        "<table><tr><td>x</td></tr></table>"
        '<img src="red.png"><img src="missing.png"><img src="corrupt.png">'
        # far below the fold and lazy: the checker must still get it loaded
        '<div style="height:6000px"></div><img src="red.png" loading="lazy">'
        "</body></html>")
    shot = tmp_path / "shots" / "page.png"
    check = browser.check_page(tmp_path / "page.html", shot, width=800, height=600)
    assert check.title == "three images"
    assert [i.src for i in check.images] == ["red.png", "missing.png", "corrupt.png", "red.png"]
    assert [i.loaded for i in check.images] == [True, False, False, True]
    assert (check.images[0].natural_width, check.images[0].natural_height) == (300, 200)
    assert check.broken == ["missing.png", "corrupt.png"]
    assert check.tables == 1
    # the screenshot is what the page shows: 800x600, the red image at its top left
    from PIL import Image

    img = Image.open(shot).convert("RGB")
    assert img.size == (800, 600)
    assert img.getpixel((100, 100)) == (200, 30, 30)      # inside the first image
    assert img.getpixel((700, 500)) == (255, 255, 255)    # the page's background


@needs_chromium
def test_command_exit_codes(tmp_path):
    _png(tmp_path / "ok.png")
    (tmp_path / "good.html").write_text('<title>g</title><img src="ok.png">')
    (tmp_path / "bad.html").write_text('<title>b</title><img src="nope.png">')
    r = run_tool("browse", str(tmp_path / "good.html"), "--screenshot",
                 str(tmp_path / "g.png"))
    assert r.returncode == 0, r.stderr
    assert "1/1 images loaded" in r.stdout and (tmp_path / "g.png").stat().st_size > 1000
    r = run_tool("browse", str(tmp_path / "bad.html"))
    assert r.returncode == 1
    assert "0/1 images loaded" in r.stdout and "NOT loaded: nope.png" in r.stdout
    r = run_tool("browse", str(tmp_path / "absent.html"))
    assert r.returncode == 2
    assert "absent.html: no such file" in r.stderr and "Traceback" not in r.stderr
    for args, words in ((["--screenshot", str(tmp_path)], "is a folder"),
                        (["--screenshot", "/proc/no/such/x.png"], "cannot make its folder"),
                        (["--timeout", "0"], "must be > 0")):
        r = run_tool("browse", str(tmp_path / "good.html"), *args)
        assert r.returncode == 2 and words in r.stderr and "Traceback" not in r.stderr, r.stderr



def test_no_browser_is_a_clear_error(tmp_path, monkeypatch):
    monkeypatch.setenv("MARV_CHROMIUM", str(tmp_path / "no-such-browser"))
    (tmp_path / "p.html").write_text("<title>p</title>")
    with pytest.raises(browser.BrowserError, match="no Chromium here"):
        browser.check_page(tmp_path / "p.html")


@needs_chromium
@pytest.mark.skipif(not lcmtypes.available(), reason="build tree missing: run tools/marv build")
def test_a_real_report_loads_every_figure(tmp_path):
    from logfactory import circle_log
    from marvtools.plot import FIGURES
    from marvtools.report import write_report

    circle_log(tmp_path / "runA.lcmlog", duration_s=3.0)
    (tmp_path / "runA.json").write_text(json.dumps({
        "name": "runA", "method": "paper", "jackknife": False, "jackknife_time_s": None,
        "max_abs_gamma_deg": [31.25, 47.5], "rms_cross_track_m": 0.0123,
        "final_cross_track_m": 0.004, "progress_m": 18.5, "sim_time_s": 90.0}))
    page = write_report(tmp_path)
    check = browser.check_page(page, tmp_path / "report.png")
    assert len(check.images) == len(FIGURES)
    assert check.broken == [] and check.loaded == len(FIGURES)
    # every figure is drawn at a real size (matplotlib's PNGs are hundreds of px wide)
    assert all(i.natural_width >= 300 and i.natural_height >= 200 for i in check.images)
    assert check.tables >= 1
