"""tools/marv report: the summary table from result files, the figures, HTML and Markdown."""
from __future__ import annotations

import html.parser
import json

import numpy as np
import pytest

from logfactory import run_tool
from marvtools import lcmtypes
from marvtools.report import ReportError, method_summary, write_report

PAPER_A = {"name": "paper_a", "method": "paper", "jackknife": False, "jackknife_time_s": None,
           "max_abs_gamma_deg": [31.25, 47.5], "rms_cross_track_m": 0.0123,
           "final_cross_track_m": 0.004, "progress_m": 18.5, "sim_time_s": 90.0}
PAPER_A_FIXED = {**PAPER_A, "method": "fixed", "jackknife": True, "jackknife_time_s": 41.37,
                 "max_abs_gamma_deg": [88.0, 90.02], "rms_cross_track_m": 0.5,
                 "final_cross_track_m": 0.61, "progress_m": 7.25, "sim_time_s": 41.4}


class _Table(html.parser.HTMLParser):
    """The cells of every <tr> of a page."""

    def __init__(self):
        super().__init__()
        self.rows, self.imgs, self._row, self._cell = [], [], None, None

    def handle_starttag(self, tag, attrs):
        if tag == "tr":
            self._row = []
        elif tag in ("td", "th"):
            self._cell = ""
        elif tag == "img":
            self.imgs.append(dict(attrs)["src"])

    def handle_data(self, data):
        if self._cell is not None:
            self._cell += data

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._row is not None:
            self._row.append(self._cell)
            self._cell = None
        elif tag == "tr":
            self.rows.append(self._row)
            self._row = None


def _page(path):
    t = _Table()
    t.feed(path.read_text())
    return t


def test_table_rows_from_single_and_cases_files(tmp_path):
    (tmp_path / "a.json").write_text(json.dumps(PAPER_A))
    (tmp_path / "sweep.json").write_text(json.dumps({"cases": [PAPER_A_FIXED],
                                                     "summary": {"fixed": {"free": 0}}}))
    (tmp_path / "scenario.json").write_text(json.dumps({"name": "s", "path": {"type": "circle",
                                                                             "r_m": 1}}))
    (tmp_path / "broken.json").write_text("{not json")
    page = write_report(tmp_path, generate=False)
    assert page == tmp_path / "report.html"
    t = _page(page)
    assert ["paper_a", "paper", "no", "\u2013", "31.2, 47.5", "0.012", "0.004", "18.50",
            "90.0"] in t.rows
    assert ["paper_a", "fixed", "yes", "41.4", "88.0, 90.0", "0.500", "0.610", "7.25",
            "41.4"] in t.rows
    # two methods: the per-method summary comes first
    assert ["fixed", "1", "0 (0 %)", "90.0", "0.500"] in t.rows
    assert ["paper", "1", "1 (100 %)", "47.5", "0.012"] in t.rows
    text = page.read_text()
    assert "scenario.json: skipped, no run results" in text
    assert "broken.json: skipped, not readable JSON" in text
    assert "Summary of sweep.json" in text
    md = (tmp_path / "report.md").read_text()
    header = next(ln for ln in md.splitlines() if ln.startswith("| case |"))
    assert header.count(" | ") == 8 and "max \\|\u03b3\\| (deg)" in header   # escaped pipes
    assert "| paper_a | paper | no | \u2013 | 31.2, 47.5 | 0.012 | 0.004 | 18.50 | 90.0 |" in md
    assert "| paper_a | fixed | yes | 41.4 | 88.0, 90.0 | 0.500 | 0.610 | 7.25 | 41.4 |" in md


def test_names_are_escaped(tmp_path):
    (tmp_path / "x.json").write_text(json.dumps({**PAPER_A, "name": "<b>&"}))
    text = write_report(tmp_path, generate=False).read_text()
    assert "&lt;b&gt;&amp;" in text and "<b>&" not in text


def test_method_summary_counts():
    rows = [PAPER_A, PAPER_A_FIXED, {**PAPER_A_FIXED, "jackknife": False,
                                     "max_abs_gamma_deg": [10.0, 20.0]}]
    assert method_summary(rows) == [["fixed", "2", "1 (50 %)", "55.0", "0.500"],
                                    ["paper", "1", "1 (100 %)", "47.5", "0.012"]]


@pytest.mark.skipif(not lcmtypes.available(), reason="build tree missing: run tools/marv build")
def test_figures_are_made_from_logs_and_embedded(tmp_path):
    from logfactory import circle_log

    circle_log(tmp_path / "runA.lcmlog", duration_s=3.0)
    (tmp_path / "runA.json").write_text(json.dumps({**PAPER_A, "name": "runA"}))
    (tmp_path / "broken.lcmlog").write_bytes(b"\x00" * 100)
    page = write_report(tmp_path)
    t = _page(page)
    from marvtools.plot import FIGURES

    assert t.imgs == [f"runA_{k}.png" for k in FIGURES]
    assert all((tmp_path / src).exists() for src in t.imgs)
    assert "broken.lcmlog: no figures" in page.read_text()
    md = (tmp_path / "report.md").read_text()
    assert "![runA_trajectory](runA_trajectory.png)" in md
    # a second report reuses the figures
    mtime = (tmp_path / "runA_gains.png").stat().st_mtime_ns
    write_report(tmp_path)
    assert (tmp_path / "runA_gains.png").stat().st_mtime_ns == mtime


def test_empty_folder_still_gives_a_page(tmp_path):
    text = write_report(tmp_path).read_text()
    assert "No run results" in text and "No figures" in text


def test_missing_folder(tmp_path):
    with pytest.raises(ReportError, match="no such folder"):
        write_report(tmp_path / "nope")


def test_report_command(tmp_path):
    (tmp_path / "a.json").write_text(json.dumps(PAPER_A))
    r = run_tool("report", str(tmp_path), "--no-plots")
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == [str(tmp_path / "report.html"), str(tmp_path / "report.md")]
    r = run_tool("report", str(tmp_path / "nope"))
    assert r.returncode == 2 and "no such folder" in r.stderr
    assert run_tool("report").returncode == 2


class _Rows(html.parser.HTMLParser):
    """Per <tr>: its class, data-run, text and the <img> sources in it, in page order."""

    def __init__(self):
        super().__init__()
        self.rows, self.loose_imgs, self._row = [], [], None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "tr":
            self._row = {"class": a.get("class"), "run": a.get("data-run"), "text": "",
                         "imgs": []}
        elif tag == "img":
            (self._row["imgs"] if self._row is not None else self.loose_imgs).append(a["src"])

    def handle_data(self, data):
        if self._row is not None:
            self._row["text"] += data + "|"

    def handle_endtag(self, tag):
        if tag == "tr" and self._row is not None:
            self.rows.append(self._row)
            self._row = None


def _png(path, w=40, h=30):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path.parent.mkdir(parents=True, exist_ok=True)
    fig = plt.figure(figsize=(w / 10, h / 10), dpi=10)
    fig.savefig(path)
    plt.close(fig)


def test_figures_in_sub_folders_under_their_runs_row(tmp_path):
    """The tools write figures to DIR/figures/<run>/<run>_<figure>.png: every one is on the page,
    each run's right under its row of the table, the rest (no row) after it; every <img>
    points at a real PNG (decoded here, width > 0)."""
    import matplotlib.image as mpimg

    live = {**PAPER_A, "name": "paper_a_best_live", "method": "best"}
    (tmp_path / "paper.json").write_text(json.dumps({"cases": [PAPER_A, PAPER_A_FIXED]}))
    (tmp_path / "paper_a_best_live.json").write_text(json.dumps(live))
    runs = {"paper_a_paper": ("trajectory", "hitch_angles"), "paper_a_fixed": ("hitch_angles",),
            "paper_a_best_live": ("trajectory", "wheels"), "orphan_run": ("gains",)}
    for run, keys in runs.items():
        for k in keys:
            _png(tmp_path / "figures" / run / f"{run}_{k}.png")
    _png(tmp_path / ".hidden" / "x_trajectory.png")  # hidden folders are not searched
    page = write_report(tmp_path, generate=False)
    p = _Rows()
    p.feed(page.read_text())
    # the figure row follows the row of its run
    for i, row in enumerate(p.rows):
        if row["class"] == "figs":
            prev = p.rows[i - 1]["text"]
            run = row["run"]
            if run == "paper_a_best_live":
                assert prev.startswith("paper_a_best_live|best|"), prev
            else:
                name, method = run.rsplit("_", 1)
                assert prev.startswith(f"{name}|{method}|"), (run, prev)
            assert sorted(row["imgs"]) == sorted(
                f"figures/{run}/{run}_{k}.png" for k in runs[run]), row
    fig_rows = {row["run"] for row in p.rows if row["class"] == "figs"}
    assert fig_rows == {"paper_a_paper", "paper_a_fixed", "paper_a_best_live"}
    assert p.loose_imgs == ["figures/orphan_run/orphan_run_gains.png"]  # after the table
    every = [s for row in p.rows for s in row["imgs"]] + p.loose_imgs
    assert len(every) == 6 and not any(".hidden" in s for s in every)
    for src in every:
        img = mpimg.imread(tmp_path / src)
        assert img.shape[1] > 0 and img.shape[0] > 0
    md = (tmp_path / "report.md").read_text()
    assert md.index("### paper_a_paper") < md.index("### paper_a_fixed") < \
        md.index("### orphan_run")
    assert "No figures in this folder" not in page.read_text()


# --- sweeps: the summary table and the sweep's own figures -------------------------------------

SWEEP_METHODS = ("fixed", "paper", "best")
OUTCOME_CYCLE = ("completed", "jackknife", "stopped", "short")


def _synthetic_result(case, index, method):
    """A result of the sweep contract with an outcome that depends on (index, method) only."""
    o = OUTCOME_CYCLE[(index + SWEEP_METHODS.index(method)) % 4]
    worst = 40.0 + (7 * index + 13 * SWEEP_METHODS.index(method)) % 45
    return {"name": case["name"], "method": method, "index": index,
            "jackknife": o == "jackknife", "jackknife_time_s": 12.5 if o == "jackknife" else None,
            "max_abs_gamma_deg": [worst / 2, 90.05 if o == "jackknife" else worst],
            "rms_cross_track_m": 0.01, "final_cross_track_m": 0.02,
            "progress_m": -20.0 if o == "completed" else -3.0, "sim_time_s": 60.0,
            "final_mode": "fault" if o == "stopped" else "following", "faults": 0,
            "fault_time_s": 20.0 if o == "stopped" else None, "completed": o == "completed"}


@pytest.fixture
def sweep_dir(tmp_path):
    """DIR/cases.json (tools/marv cases --set any --n 30 --seed 3), DIR/sweep.json (a result
    per case and method, outcomes cycling through all four) and the drawn starts."""
    from marvtools import cases, simrun

    doc = cases.case_set("any", 30, 3)
    (tmp_path / "cases.json").write_text(cases.dumps(doc))
    results = [_synthetic_result(c, i, m) for i, c in enumerate(doc["cases"])
               for m in SWEEP_METHODS]
    (tmp_path / "sweep.json").write_text(json.dumps({"cases": results,
                                                     "summary": simrun.summarise(results)}))
    return tmp_path, doc["cases"], results, cases.draw_starts("any", 30, 3)


def _expected_bins(results, starts, key, step, n_bins):
    """(runs, completed) per bin and method, counted here case by case."""
    out = {m: ([0] * n_bins, [0] * n_bins) for m in SWEEP_METHODS}
    for r in results:
        st = starts[r["index"]]
        v = abs(st["dev_deg"] if key == "heading" else st["offset_m"])
        b = min(int(v // step), n_bins - 1)
        out[r["method"]][0][b] += 1
        out[r["method"]][1][b] += r["completed"]
    return out


def test_sweep_section_summary_table_and_figures(sweep_dir):
    import matplotlib.image as mpimg

    d, _, results, _ = sweep_dir
    page = write_report(d)
    text = page.read_text()
    t = _page(page)
    # the summary table of the sweep, per method: cases, completed, jackknife, stopped, short
    for m in SWEEP_METHODS:
        rs = [r for r in results if r["method"] == m]
        n = {o: sum(1 for r in rs if OUTCOME_CYCLE[(r["index"] + SWEEP_METHODS.index(m)) % 4] == o)
             for o in OUTCOME_CYCLE}
        row = next(r for r in t.rows if r and r[0] == m and len(r) == 9)
        assert row[1:6] == ["30", f"{n['completed']} ({100 * n['completed'] / 30:.0f} %)",
                            f"{n['jackknife']} ({100 * n['jackknife'] / 30:.0f} %)",
                            f"{n['stopped']} ({100 * n['stopped'] / 30:.0f} %)",
                            f"{n['short']} ({100 * n['short'] / 30:.0f} %)"], row
    # the three figures, in the page and in the Markdown, real PNGs
    want = [f"figures/sweep/sweep_{k}.png" for k in ("outcome_map", "completion_bins", "max_gamma")]
    assert [s for s in t.imgs if "sweep_" in s] == want
    for src in want:
        img = mpimg.imread(d / src)
        assert img.shape[0] > 200 and img.shape[1] > 400
    md = (d / "report.md").read_text()
    assert all(f"![sweep_{src.split('sweep_')[1][:-4]}]({src})" in md for src in want)
    assert "## Sweep sweep.json" in md
    assert "Start poses from cases.json" in text
    assert "cases.json: no run results; the start poses of sweep.json" in text
    # the runs' table is still there (folded: 90 rows)
    assert "<details><summary>every run (90 rows)</summary>" in text
    assert sum(1 for r in t.rows if r and r[0].startswith("any_s3_")) == 90


def test_outcome_map_one_panel_per_method_one_arrow_per_case(sweep_dir):
    from marvtools import sweepplot

    d, cases_, results, _ = sweep_dir
    doc = sweepplot.load_sweep(d / "sweep.json")
    _, matched = sweepplot.find_cases(d / "sweep.json", doc, [d / "cases.json"])
    data = sweepplot.outcome_map_data(results, sweepplot.starts_of(results, matched))
    fig = sweepplot.draw_outcome_map(data, "t")
    panels = [ax for ax in fig.axes if ax.get_visible()]
    assert [ax.get_title().split(":")[0] for ax in panels] == list(SWEEP_METHODS)
    for ax, m in zip(panels, SWEEP_METHODS):
        quivers = [c for c in ax.collections if c.get_gid() and c.get_gid().startswith("outcome:")]
        assert sum(q.N for q in quivers) == 30                 # one arrow per case
        got = {q.get_gid().split(":")[1]: q.N for q in quivers}
        want = {}
        for r in results:
            if r["method"] == m:
                o = OUTCOME_CYCLE[(r["index"] + SWEEP_METHODS.index(m)) % 4]
                want[o] = want.get(o, 0) + 1
        assert got == want
        # arrows start at the cases' control points, along their headings
        starts = sorted((round(x, 6), round(y, 6)) for q in quivers for x, y in q.get_offsets())
        assert starts == sorted((c["initial"]["x_m"], c["initial"]["y_m"]) for c in cases_)
        for q in quivers:
            ang = np.degrees(np.arctan2(q.V, q.U))
            heads = {(round(x, 6), round(y, 6)): c["initial"]["heading_deg"] for c in cases_
                     for x, y in [(c["initial"]["x_m"], c["initial"]["y_m"])]}
            for (x, y), a in zip(q.get_offsets(), ang):
                assert abs((a - heads[(round(x, 6), round(y, 6))] + 180) % 360 - 180) < 1e-6
        assert len(ax.lines) == 1                              # the lemniscate
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels == ["completed", "jackknife", "stopped by the supervisor",
                      "not completed (short progress)"]


def test_completion_rate_per_bin_equals_an_independent_count(sweep_dir):
    from marvtools import sweepplot

    d, _, results, drawn = sweep_dir
    doc = sweepplot.load_sweep(d / "sweep.json")
    _, matched = sweepplot.find_cases(d / "sweep.json", doc, [d / "cases.json"])
    starts = sweepplot.starts_of(results, matched)
    assert all(s.exact for s in starts)
    data = sweepplot.completion_bins_data(results, starts)
    fig = sweepplot.draw_completion_bins(data, "t")
    ax_h, ax_o = fig.axes[:2]
    for ax, key, step, n_bins in ((ax_h, "heading", 30.0, 6), (ax_o, "offset", 0.2, 5)):
        want = _expected_bins(results, drawn, key, step, n_bins)
        bars = {c.get_label(): c for c in ax.containers}
        assert list(bars) == list(SWEEP_METHODS)
        for m in SWEEP_METHODS:
            runs, done = want[m]
            heights = [p.get_height() for p in bars[m].patches]
            exp = [100.0 * k / n if n else float("nan") for k, n in zip(done, runs)]
            assert np.allclose(heights, exp, equal_nan=True), (key, m, heights, exp)
            assert sum(runs) == 30
        # the labels on the bars say completed/runs
        texts = [t.get_text() for t in ax.texts]
        for m in SWEEP_METHODS:
            for k, n in zip(*reversed(want[m])):
                if n:
                    assert f"{k}/{n}" in texts


def test_start_heading_and_offset_without_the_generator():
    """A case not from tools/marv cases: offset and heading deviation from the nearest path
    point; the lemniscate's tip (2, 0) has tangent +y, its left normal -x."""
    from marvtools import sweepplot

    lem = {"type": "lemniscate", "a_m": 2.0}
    cases_ = [{"name": "custom_a", "path": lem, "speed_mps": -0.35,
               "initial": {"x_m": 1.7, "y_m": 0.0, "heading_deg": 115.0}},
              {"name": "custom_b", "path": {"type": "line", "x0_m": 0.0, "y0_m": 1.0,
                                            "heading_deg": 0.0}, "speed_mps": -0.35,
               "initial": {"x_m": 3.0, "y_m": 0.6, "heading_deg": -170.0}}]
    results = [{"name": c["name"], "method": "best", "index": i, "jackknife": False,
                "max_abs_gamma_deg": [10.0], "completed": True} for i, c in enumerate(cases_)]
    starts = sweepplot.starts_of(results, sweepplot.match_cases(results, cases_))
    a, b = starts
    assert not a.exact and a.offset_m == pytest.approx(0.3, abs=1e-3)
    assert a.dev_deg == pytest.approx(25.0, abs=0.2)
    assert b.offset_m == pytest.approx(-0.4, abs=1e-9) and b.dev_deg == pytest.approx(-170.0)
    # a renamed case of tools/marv cases is not taken for a draw: its pose decides
    from marvtools import cases

    c = cases.case_set("near", 3, 5)["cases"][2]
    c_wrong = {**c, "initial": {**c["initial"], "heading_deg": c["initial"]["heading_deg"] + 1}}
    r = [{**results[0], "name": c["name"], "index": 0}]
    assert sweepplot.starts_of(r, {0: c})[0].exact
    assert not sweepplot.starts_of(r, {0: c_wrong})[0].exact


def test_max_gamma_histogram_per_method(sweep_dir):
    from marvtools import sweepplot

    d, _, results, _ = sweep_dir
    data = sweepplot.max_gamma_data(results)
    fig = sweepplot.draw_max_gamma(data, "t")
    assert len(fig.axes) == 3
    for ax, m in zip(fig.axes, SWEEP_METHODS):
        worst = [max(r["max_abs_gamma_deg"]) for r in results if r["method"] == m]
        bars = [p for p in ax.patches]
        assert sum(p.get_height() for p in bars) == len(worst) == 30
        for p in bars:
            lo, hi = p.get_x(), p.get_x() + p.get_width()
            assert p.get_height() == sum(1 for w in worst if lo <= w < hi)
        line = [ln for ln in ax.lines if ln.get_gid() == "jackknife_line"]
        assert len(line) == 1 and list(line[0].get_xdata()) == [90.0, 90.0]
        assert ax.get_title(loc="left").startswith(f"{m}: 30 runs, "
                                         f"{sum(1 for w in worst if w >= 90)} reached 90 deg")


def test_sweep_without_its_cases_file(sweep_dir):
    d, _, _, _ = sweep_dir
    write_report(d)                                   # all three figures
    (d / "cases.json").unlink()
    text = write_report(d).read_text()
    t = _page(d / "report.html")
    # only the histogram needs no starts; the outcome map of before is gone, not shown
    assert t.imgs == ["figures/sweep/sweep_max_gamma.png"]
    assert sorted(f.name for f in (d / "figures" / "sweep").iterdir()) == ["sweep_max_gamma.png"]
    assert "no cases file with its start poses found" in text
    # --no-plots: the figures already there are shown, nothing is drawn
    mtime = (d / "figures" / "sweep" / "sweep_max_gamma.png").stat().st_mtime_ns
    write_report(d, generate=False)
    assert (d / "figures" / "sweep" / "sweep_max_gamma.png").stat().st_mtime_ns == mtime
    assert "figures/sweep/sweep_max_gamma.png" in (d / "report.html").read_text()


@pytest.mark.parametrize("content, message", [
    ('{"cases": [{"name": "a", "method": "paper", "jackknife": false', "not valid JSON"),
    ({"cases": [{"name": "a", "method": "paper", "jackknife": False}], "summary": {}},
     "cases[0] (a): max_abs_gamma_deg"),
    ({"cases": [{"name": "a", "method": "paper", "jackknife": "no",
                 "max_abs_gamma_deg": [1.0]}], "summary": {}}, "cases[0] (a): jackknife"),
    ({"cases": [PAPER_A], "summary": [1, 2]}, "summary: must be an object"),
    ({"cases": [], "summary": {}}, "cases: empty"),
    ({"cases": [{**PAPER_A, "index": -1}], "summary": {}}, "cases[0] (paper_a): index"),
])
def test_malformed_sweep_is_an_error(tmp_path, content, message):
    (tmp_path / "sweep.json").write_text(content if isinstance(content, str)
                                         else json.dumps(content))
    with pytest.raises(ReportError, match=message.replace("[", r"\[").replace("(", r"\(")
                       .replace(")", r"\)")):
        write_report(tmp_path)
    r = run_tool("report", str(tmp_path))
    assert r.returncode == 2 and message in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert not (tmp_path / "report.html").exists()


def test_links_to_other_reports(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    (tmp_path / "b" / "report.html").write_text("<html></html>")
    page = write_report(tmp_path / "a", links=[("the sweep", tmp_path / "b" / "report.html")])
    assert '<a href="../b/report.html">the sweep</a>' in page.read_text()
    assert "[the sweep](../b/report.html)" in (tmp_path / "a" / "report.md").read_text()


def test_report_of_a_real_sweep(tmp_path):
    """tools/marv cases | sweep | report, the commands as a user runs them: the figure's
    completion numbers equal the ones counted from the sweep's own JSON."""
    from marvtools import cases, simrun, sweepplot

    try:
        simrun.sim_binary()
    except simrun.SimError as exc:
        pytest.skip(str(exc))
    r = run_tool("cases", "--set", "any", "--n", "12", "--seed", "7", "--duration", "20")
    assert r.returncode == 0, r.stderr
    (tmp_path / "cases.json").write_text(r.stdout)
    r = run_tool("sweep", str(tmp_path / "cases.json"), "--json", str(tmp_path / "sweep.json"),
                 timeout=300)
    assert r.returncode == 0, r.stderr
    r = run_tool("report", str(tmp_path), timeout=300)
    assert r.returncode == 0, r.stderr
    doc = json.loads((tmp_path / "sweep.json").read_text())
    results = doc["cases"]
    assert len(results) == 36
    drawn = cases.draw_starts("any", 12, 7)
    _, matched = sweepplot.find_cases(tmp_path / "sweep.json", doc, [tmp_path / "cases.json"])
    data = sweepplot.completion_bins_data(results, sweepplot.starts_of(results, matched))
    for m in SWEEP_METHODS:
        want_runs, want_done = [0] * 6, [0] * 6
        for res in results:
            if res["method"] == m:
                b = min(int(abs(drawn[res["index"]]["dev_deg"]) // 30), 5)
                want_runs[b] += 1
                want_done[b] += res["completed"] is True
        assert list(data["heading"][m]["runs"]) == want_runs
        assert list(data["heading"][m]["completed"]) == want_done
    t = _page(tmp_path / "report.html")
    assert [s for s in t.imgs if "sweep_" in s] == [
        f"figures/sweep/sweep_{k}.png" for k in ("outcome_map", "completion_bins", "max_gamma")]


@pytest.mark.skipif(not lcmtypes.available(), reason="build tree missing: run tools/marv build")
def test_figures_in_a_sub_folder_are_not_drawn_again_and_screenshots_are_no_figures(tmp_path):
    from logfactory import circle_log
    from marvtools.plot import FIGURES, plot_log
    from marvtools.report import SCREENSHOT_SUFFIX

    circle_log(tmp_path / "runA.lcmlog", duration_s=3.0)
    (tmp_path / "runA.json").write_text(json.dumps({**PAPER_A, "name": "runA"}))
    plot_log(tmp_path / "runA.lcmlog", tmp_path / "figures" / "runA")
    (tmp_path / f"report{SCREENSHOT_SUFFIX}").write_bytes(
        (tmp_path / "figures" / "runA" / "runA_trajectory.png").read_bytes())
    t = _page(write_report(tmp_path))
    assert len(t.imgs) == len(FIGURES), t.imgs          # once each, from figures/runA/
    assert all(src.startswith("figures/runA/") for src in t.imgs), t.imgs
    assert not list(tmp_path.glob("runA_*.png"))        # nothing drawn again at the top
