"""`tools/marv demo` stages (run in-process on the existing build tree)."""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest

from marvtools import demo, lcmtypes


def test_stage_list_is_well_formed():
    names = [s.name for s in demo.STAGES]
    assert len(names) == len(set(names))
    for s in demo.STAGES:
        assert (s.run is None) == (s.issue is not None)
    # the sweep comes before the report stage, which links to the sweep's report
    assert names.index("sweep of generated starts") < names.index("plots, summary table, report")
    # the browser opens the reports once they are all written
    assert names[-1] == "reports in a browser"


def _two_stages(calls):
    def first(ctx):
        calls.append("first")
        return "one done"

    def second(ctx):
        calls.append("second")
        raise demo.StageFailed("broken on purpose")

    return (demo.Stage("first", first), demo.Stage("second", second))


@pytest.mark.parametrize("forced", ["1", "0"])
def test_stages_show_progress_on_a_terminal_only(tmp_path, capsys, monkeypatch, forced):
    """MARV_PROGRESS=1 stands for a terminal: each stage gets a line with its elapsed time on
    stderr (marvtools.progress.stage); the record on stdout is the same either way."""
    calls = []
    monkeypatch.setattr(demo, "STAGES", _two_stages(calls))
    monkeypatch.setenv("MARV_PROGRESS", forced)
    rc = demo.main(argparse.Namespace(out=str(tmp_path), bus="pty", live_duration=3.0))
    out, err = capsys.readouterr()
    assert rc == 1 and calls == ["first", "second"]
    lines = [ln for ln in out.splitlines() if ln.startswith("[demo]")]
    assert len(lines) == 2
    assert lines[0].startswith("[demo] first: one done (")
    assert lines[1] == "[demo] second: FAILED: broken on purpose"
    if forced == "1":
        import re

        assert re.search(r"demo: first \(\d+\.\d s\)", err), err
        assert re.search(r"demo: second \(\d+\.\d s\)", err), err
    else:
        assert "demo: first" not in err and "demo: second" not in err


@pytest.mark.skipif(not lcmtypes.available(), reason="build tree missing: run tools/marv build")
def test_demo_runs_and_writes_its_log(tmp_path, capsys):
    rc = demo.main(argparse.Namespace(out=str(tmp_path), bus="pty", live_duration=3.0))
    out = capsys.readouterr().out
    assert rc == 0, out
    assert (tmp_path / "selfcheck.lcmlog").stat().st_size > 0
    # 6 scenarios x (paper, fixed, best); the perpendicular ones with paper and all six with
    # best complete
    assert "[demo] paper scenarios, batch: 18 runs, 9 completed" in out
    assert (tmp_path / "paper" / "paper.md").exists()
    assert "[demo] paper scenarios, live on the CAN bus: 6 live runs of 3 s on pty" in out
    assert (tmp_path / "paper" / "logs" / "paper_a_perp_paper_live.lcmlog").exists()
    assert (tmp_path / "paper" / "logs" / "paper_a_best_live.lcmlog").exists()
    res = (tmp_path / "paper" / "paper_a_best_live.json")
    assert res.exists() and '"jackknife": false' in res.read_text()
    assert "[demo] plots, summary table, report:" in out
    # the report shows every figure the demo drew (they sit in paper/figures/<run>/)
    import re

    page = (tmp_path / "paper" / "report.html").read_text()
    srcs = re.findall(r'<img src="([^"]+)"', page)
    pngs = sorted(p.relative_to(tmp_path / "paper").as_posix()
                  for p in (tmp_path / "paper" / "figures").rglob("*.png"))
    assert len(pngs) >= 5 * 24 and sorted(srcs) == pngs, (len(srcs), len(pngs))
    assert "No figures in this folder" not in page
    assert "[demo] lcm types: LCM types ok" in out
    # the sweep stage: 100 generated starts x fixed, paper, best, before the report stage
    m = re.search(r"^\[demo\] sweep of generated starts: 300 runs \(100 starts of the set any x "
                  r"fixed, paper, best\) in (\d+\.\d) s: completed fixed (\d+) %, paper (\d+) %, "
                  r"best (\d+) %; 3 figures; report (\S+)/sweep/report.html \((\d+\.\d) s\)$", out,
                  re.M)
    assert m, out
    assert out.index("[demo] sweep of generated starts:") < \
        out.index("[demo] plots, summary table, report:")
    sweep = json.loads((tmp_path / "sweep" / "sweep.json").read_text())
    assert len(sweep["cases"]) == 300
    for method, rate in zip(("fixed", "paper", "best"), m.group(2, 3, 4)):
        done = sum(1 for r in sweep["cases"] if r["method"] == method and r["completed"])
        assert int(rate) == round(100 * done / 100)
    # its report shows its three figures (real PNGs) and its summary table
    import matplotlib.image as mpimg

    sweep_page = (tmp_path / "sweep" / "report.html").read_text()
    sweep_srcs = re.findall(r'<img src="([^"]+)"', sweep_page)
    assert sweep_srcs == [f"figures/sweep/sweep_{k}.png"
                          for k in ("outcome_map", "completion_bins", "max_gamma")]
    for src in sweep_srcs:
        assert mpimg.imread(tmp_path / "sweep" / src).shape[1] > 400
    assert "Start poses from cases.json" in sweep_page
    for method in ("fixed", "paper", "best"):
        s = sweep["summary"][method]
        assert (f"<tr><td>{method}</td><td>100</td><td>{s['completed']} "
                f"({100 * s['completed_rate']:.0f} %)</td>") in sweep_page
    # the main report links to it
    assert '<a href="../sweep/report.html">' in page
    assert "linked to" in out.split("[demo] plots, summary table, report:")[1].splitlines()[0]
    # and a person sees them: both reports opened in headless Chromium, every image loaded
    # (naturalWidth > 0), a screenshot kept next to each (README: out/demo/paper/report.screenshot.png)
    from marvtools import browser

    if browser.find_chromium() is None:
        assert "[demo] reports in a browser: FAILED: no Chromium here" in out
        return
    line = [ln for ln in out.splitlines() if ln.startswith("[demo] reports in a browser: ")]
    assert line, out
    seen = {Path(folder).name: (int(a), int(b)) for folder, a, b in re.findall(
        r"(\S+)/report.html: (\d+)/(\d+) images loaded, screenshot \S+/report.screenshot.png", line[0])}
    assert seen == {"paper": (len(srcs), len(srcs)), "sweep": (3, 3)}, line[0]
    from PIL import Image

    shot = Image.open(tmp_path / "paper" / "report.screenshot.png").convert("RGB")
    assert shot.size == (1280, 1600)
    # not a blank page: the table and figures put many non-white pixels on it
    hist = shot.convert("L").histogram()
    assert sum(hist[:200]) > 0.02 * 1280 * 1600, sum(hist[:200])
    assert (tmp_path / "sweep" / "report.screenshot.png").stat().st_size > 10_000
    # a second report of the same folder takes neither the screenshot nor the figures in
    # figures/<run>/ twice
    from marvtools import report

    report.write_report(tmp_path / "paper", links=[("sweep", tmp_path / "sweep" / "report.html")])
    again = re.findall(r'<img src="([^"]+)"', (tmp_path / "paper" / "report.html").read_text())
    assert sorted(again) == sorted(srcs)
