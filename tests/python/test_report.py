"""tools/marv report: the summary table from result files, the figures, HTML and Markdown."""
from __future__ import annotations

import html.parser
import json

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
