"""`tools/marv demo` stages (run in-process on the existing build tree)."""
from __future__ import annotations

import argparse

import pytest

from marvtools import demo, lcmtypes


def test_stage_list_is_well_formed():
    names = [s.name for s in demo.STAGES]
    assert len(names) == len(set(names))
    for s in demo.STAGES:
        assert (s.run is None) == (s.issue is not None)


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
