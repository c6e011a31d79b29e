"""`tools/marv ablation`: the parts come from the C method table, the deltas match the runs
it wrote (recounted here), the table and the two bar charts show them, bad arguments are usage
errors."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from marvtools import ROOT, build_dir

EXE = build_dir() / "sim_host" / "marv_sim"
needs_sim = pytest.mark.skipif(not EXE.exists(), reason=f"{EXE} not built")
ENV = dict(os.environ, MARV_NO_SETUP="1", PYTHONPATH=str(ROOT / "tools"))
BLUE = np.array([0x1f, 0x77, 0xb4]) / 255.0  # the first cell's bars
RED = np.array([0xd6, 0x27, 0x28]) / 255.0   # the second's


def marv(*args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "marvtools", *args], capture_output=True,
                          text=True, env=ENV, cwd=ROOT, timeout=timeout)


def colour_pixels(img: np.ndarray, rgb: np.ndarray) -> int:
    return int(np.sum(np.all(np.abs(img[:, :, :3] - rgb) < 0.02, axis=2)))


@needs_sim
def test_method_table_lists_best_and_one_row_per_part():
    r = subprocess.run([str(EXE), "methods"], capture_output=True, text=True, timeout=30)
    assert r.returncode == 0, r.stderr
    names = [ln.split("\t")[0] for ln in r.stdout.splitlines()]
    assert names[:5] == ["fixed", "paper", "paper_rad", "paper_compound", "best"]
    parts = [n for n in names if n.startswith("best_no_")]
    assert len(parts) == 11 and len(set(parts)) == 11
    assert all("\t" in ln and ln.split("\t")[1] for ln in r.stdout.splitlines())


@needs_sim
def test_ablation_writes_what_its_runs_show(tmp_path):
    out = tmp_path / "abl"
    r = marv("ablation", "--n", "8", "--cells", "any:0.35:3,near:0.75:2",
             "--parts", "schedule,recovery,blend", "--duration", "20", "--out", str(out))
    assert r.returncode == 0, r.stderr
    doc = json.loads((out / "ablation.json").read_text())
    assert [p["part"] for p in doc["parts"]] == ["schedule", "recovery", "blend"]
    assert doc["parts"][0]["method"] == "best_no_schedule"
    assert [(c["set"], c["speed_mps"], c["trailers"]) for c in doc["cells"]] == [
        ("any", 0.35, 3), ("near", 0.75, 2)]
    md = (out / "ablation.md").read_text()
    assert doc["command"] in md
    for c in doc["cells"]:
        # recount from the runs file: completed per method, then the delta against best
        runs = json.loads((out / c["runs_file"]).read_text())["cases"]
        assert len(runs) == 8 * 4
        rate = {}
        for m in ["best"] + [p["method"] for p in doc["parts"]]:
            mine = [x for x in runs if x["method"] == m]
            assert len(mine) == 8
            rate[m] = sum(1 for x in mine if x["completed"]) / 8
            assert c["methods"][m]["completed"] == sum(1 for x in mine if x["completed"])
        for p in doc["parts"]:
            d = c["methods"][p["method"]]["delta_completed_points"]
            assert d == pytest.approx(100 * (rate[p["method"]] - rate["best"]), abs=0.01)
            assert f"{d:+.1f}" in md
        assert f"{100 * rate['best']:.1f} %" in md

    # the charts as a person sees them: decoded, the axes and labels drawn, a bar per cell
    # and part in the rms chart (ratios near 1), the legend's colours in both
    import matplotlib.image as mpimg

    for name in ("ablation_completed.png", "ablation_rms.png"):
        img = mpimg.imread(out / name)
        assert img.shape[0] == 500 and img.shape[1] == 1100
        ink = np.mean(np.any(img[:, :, :3] < 0.9, axis=2))
        assert 0.01 < ink < 0.9, (name, ink)
        assert colour_pixels(img, BLUE) > 50 and colour_pixels(img, RED) > 50, name
    rms = mpimg.imread(out / "ablation_rms.png")
    # three groups of two bars of height ~1 each: far more bar than legend
    assert colour_pixels(rms, BLUE) > 3 * 2000 and colour_pixels(rms, RED) > 3 * 2000


@needs_sim
@pytest.mark.parametrize("args, message", [
    (["--cells", "any:0.35"], "SET:SPEED:TRAILERS"),
    (["--cells", "far:0.35:2"], "unknown set"),
    (["--cells", "any:3:2"], "speed"),
    (["--parts", "nope"], "unknown part"),
    (["--n", "0"], "n"),
])
def test_bad_arguments_are_usage_errors(tmp_path, args, message):
    r = marv("ablation", *args, "--out", str(tmp_path / "x"))
    assert r.returncode == 2
    assert message in r.stderr
    assert "Traceback" not in r.stderr
