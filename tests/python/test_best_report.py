"""marvtools.best_report (the tables of docs/best.md) on a results folder of known content:
the goal check, the RMS of the cases both methods complete, and the encoder comparison are
recounted here from the runs written."""
from __future__ import annotations

import json
from pathlib import Path

from marvtools import best_report


def write_cell(d: Path, name: str, set_name: str, speed: float, tr: int,
               runs: list[dict]) -> dict:
    (d / "runs").mkdir(parents=True, exist_ok=True)
    (d / "runs" / f"{name}.json").write_text(json.dumps({"cases": runs, "summary": {}}))
    per: dict[str, dict] = {}
    for m in sorted({r["method"] for r in runs}):
        rs = [r for r in runs if r["method"] == m]
        done = sum(r["completed"] for r in rs)
        per[m] = {"cases": len(rs), "completed": done, "completed_rate": done / len(rs),
                  "jackknife": sum(r["jackknife"] for r in rs), "stopped": 0,
                  "rms_cross_track_m_median_completed": 0.0}
    return {"set": set_name, "speed_mps": speed, "trailers": tr,
            "runs_file": str(d / "runs" / f"{name}.json"), "methods": per}


def run(i: int, m: str, done: bool, rms: float) -> dict:
    return {"index": i, "method": m, "completed": done, "jackknife": not done,
            "rms_cross_track_m": rms}


def make(d: Path, best_done: list[bool]) -> None:
    # case 0: both complete, best better; case 1: both complete, best worse; case 2: only best
    runs = [run(0, "paper", True, 0.004), run(0, "best", best_done[0], 0.001),
            run(1, "paper", True, 0.002), run(1, "best", best_done[1], 0.003),
            run(2, "paper", False, 0.0), run(2, "best", best_done[2], 0.0005)]
    cells = [write_cell(d, "near_v0.35_t2", "near", 0.35, 2, runs)]
    d.mkdir(parents=True, exist_ok=True)
    (d / "results.json").write_text(json.dumps({"config": {"methods": ["paper", "best"]},
                                                "cells": cells}))


def test_rms_on_cases_both_complete(tmp_path: Path) -> None:
    make(tmp_path, [True, True, True])
    doc = best_report.load(tmp_path)
    text, worse = best_report.rms(tmp_path, doc)
    row = [ln for ln in text.splitlines() if ln.startswith("| near")][0]
    # cases 0 and 1 only: paper median (4+2)/2 = 3.00, best (1+3)/2 = 2.00 mm; best <= paper once
    assert "| 2 |" in row and "3.00 / 3.00 mm" in row and "2.00 / 2.00 mm" in row, row
    assert row.endswith("| 1 |"), row
    assert worse == []


def test_goal_missed_is_reported(tmp_path: Path) -> None:
    make(tmp_path, [True, False, True])  # best 2 of 3: 66.7 % < 99 %
    doc = best_report.load(tmp_path)
    table, fails = best_report.table(doc)
    assert "66.7 %" in table and fails and "66.7 %" in fails[0]
    assert "| NO |" in best_report.goals(doc)


def test_encoders_difference(tmp_path: Path) -> None:
    make(tmp_path / "ideal", [True, True, True])
    make(tmp_path / "enc", [True, False, True])
    text, off = best_report.encoders(best_report.load(tmp_path / "ideal"),
                                     best_report.load(tmp_path / "enc"))
    assert "-33.3 points" in text and off and "-33.3" in off[0]


def test_missing_folder_exit_2(tmp_path: Path, capsys) -> None:
    assert best_report.main([str(tmp_path / "nothing")]) == 2
    assert "best_report:" in capsys.readouterr().err


def test_encoders_of_other_cases_refused(tmp_path: Path) -> None:
    import pytest

    make(tmp_path / "ideal", [True, True, True])
    make(tmp_path / "enc", [True, True, True])
    doc = json.loads((tmp_path / "enc" / "results.json").read_text())
    doc["config"]["seed"] = 2
    (tmp_path / "enc" / "results.json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="seed"):
        best_report.encoders(best_report.load(tmp_path / "ideal"),
                             best_report.load(tmp_path / "enc"))


def test_cell_without_best_is_a_missed_goal(tmp_path: Path) -> None:
    make(tmp_path, [True, True, True])
    doc = best_report.load(tmp_path)
    del doc["cells"][0]["methods"]["best"]
    table, fails = best_report.table(doc)
    assert "| - |" in table and fails  # shown as '-', and the goal counts as missed
