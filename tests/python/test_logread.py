"""marvtools.logread: LCM logs -> arrays, and the clear errors for logs that cannot be used."""
from __future__ import annotations

import math

import numpy as np
import pytest

from marvtools import lcmtypes

pytestmark = pytest.mark.skipif(
    not lcmtypes.available(),
    reason=f"no generated LCM types in {lcmtypes.python_dir()} (build tree missing: "
           "run tools/marv build)")

from logfactory import circle_log, foreign_log, run_tool  # noqa: E402
from marvtools.logread import LogReadError, read_log  # noqa: E402


@pytest.fixture
def circle(tmp_path):
    return circle_log(tmp_path / "circle.lcmlog", duration_s=5.0, rate_hz=10.0)


def test_reads_every_channel_into_arrays(circle):
    run = read_log(circle.path)
    st = run.state
    n = len(circle.times)                                   # 51 states, 0..5 s
    assert n == 51 and run.n_trailers == 2
    assert st["x"].shape == (n, 3) and st["gamma"].shape == (n, 2)
    assert np.allclose(st["t"], circle.times)
    assert np.allclose(st["gamma"], np.tile(circle.gamma_rad, (n, 1)))
    assert np.allclose(st["x"][7], circle.states[7]["x"])
    assert np.allclose(st["psi"][50], circle.states[50]["psi"])
    assert np.allclose(np.hypot(st["xc"], st["yc"]), 2.0)
    assert st["jackknife"].dtype == bool and not st["jackknife"].any()
    assert len(run.ctrl["K1"]) == n and len(run.wheel["left"]) == n
    assert run.counts == {"MARV_RUN_INFO": 1, "MARV_STATE": n, "MARV_CTRL_STATUS": n,
                          "MARV_WHEEL_CMD": n}
    assert run.info.scenario_name == "circle_test" and run.info.method == "paper"
    assert run.info.path_spec == {"type": "circle", "r_m": 2.0}
    assert run.info.jackknife_deg == 90.0 and run.info.source == "batch"
    assert run.duration_s == pytest.approx(5.0)
    assert not run.partial


def test_log_without_run_info_still_reads(tmp_path):
    c = circle_log(tmp_path / "noinfo.lcmlog", duration_s=1.0, with_info=False)
    run = read_log(c.path)
    assert not run.info.present and run.info.path_spec is None
    assert "unknown" in run.info.title()


def _expect_error(path, *words):
    with pytest.raises(LogReadError) as exc:
        read_log(path)
    text = str(exc.value)
    assert str(path) in text
    for w in words:
        assert w in text, text
    return text


def test_missing_file(tmp_path):
    _expect_error(tmp_path / "nope.lcmlog", "no such file")


def test_empty_file(tmp_path):
    p = tmp_path / "empty.lcmlog"
    p.write_bytes(b"")
    _expect_error(p, "empty file")


def test_not_a_log(tmp_path):
    p = tmp_path / "noise.lcmlog"
    p.write_bytes(bytes(range(256)) * 4)
    _expect_error(p, "not an LCM log")


def test_truncated_log_is_refused_and_partial_reads_the_rest(circle):
    data = circle.path.read_bytes()
    cut = circle.path.with_name("cut.lcmlog")
    cut.write_bytes(data[:-40])                            # the last event loses its end
    _expect_error(cut, "truncated or corrupt", "--partial")
    run = read_log(cut, strict=False)
    assert "truncated" in run.partial
    assert sum(run.counts.values()) == sum(circle_counts(circle)) - 1


def circle_counts(circle):
    n = len(circle.times)
    return [1, n, n, n]


SYNC = (0xEDA1DA01).to_bytes(4, "big")


@pytest.mark.parametrize("field,offset,value", [
    ("sync word", 0, 0x12345678),
    ("channel length", 20, 0x7FFFFFFF),
    ("data length", 24, 0x7FFFFFFF),      # liblcm alone crashes on this one (segfault)
    ("data length too small", 24, 3),
])
def test_corrupt_event_header_is_refused(circle, field, offset, value):
    data = bytearray(circle.path.read_bytes())
    pos = data.find(SYNC, len(data) // 2)               # an event in the middle
    data[pos + offset: pos + offset + 4] = value.to_bytes(4, "big")
    bad = circle.path.with_name("bad.lcmlog")
    bad.write_bytes(bytes(data))
    text = _expect_error(bad, "corrupt")
    run = read_log(bad, strict=False)                   # --partial: the events before it
    assert 0 < sum(run.counts.values()) < sum(circle_counts(circle))
    assert run.partial and "byte" in text


def test_log_without_marv_channels(tmp_path):
    p = foreign_log(tmp_path / "other.lcmlog")
    text = _expect_error(p, "no marv channels", "MARV_STATE", "POSE (5)", "IMU (5)")
    assert "Traceback" not in text


def test_event_that_does_not_decode(tmp_path):
    import lcm

    marv = lcmtypes.import_types()
    p = tmp_path / "wrongtype.lcmlog"
    log = lcm.EventLog(str(p), "w", overwrite=True)
    w = marv.wheel_cmd_t()
    log.write_event(0, "MARV_STATE", w.encode())            # a wheel command on the state channel
    log.close()
    _expect_error(p, "MARV_STATE", "does not decode as marv.state_t")


def test_state_without_trailers_is_refused(tmp_path):
    import lcm

    marv = lcmtypes.import_types()
    p = tmp_path / "n0.lcmlog"
    log = lcm.EventLog(str(p), "w", overwrite=True)
    s = marv.state_t()
    s.n_trailers, s.n_elements, s.x, s.y, s.psi, s.gamma = 0, 1, [0.0], [0.0], [0.0], []
    log.write_event(0, "MARV_STATE", s.encode())
    log.close()
    _expect_error(p, "n_elements=1")


def test_bad_scenario_json_is_a_warning_not_an_error(tmp_path):
    import lcm

    marv = lcmtypes.import_types()
    p = tmp_path / "badjson.lcmlog"
    c = circle_log(tmp_path / "src.lcmlog", duration_s=0.5, with_info=False)
    info = marv.run_info_t()
    info.scenario_name, info.method, info.scenario_json, info.source = "x", "fixed", "{oops", ""
    log = lcm.EventLog(str(p), "w", overwrite=True)
    log.write_event(0, "MARV_RUN_INFO", info.encode())
    for ev in lcm.EventLog(str(c.path), "r"):
        log.write_event(ev.timestamp, ev.channel, ev.data)
    log.close()
    run = read_log(p)
    assert run.info.scenario == {} and "not valid JSON" in run.info.warning
    assert run.info.method == "fixed" and math.isclose(run.duration_s, 0.5)


@pytest.mark.parametrize("case", ["missing", "truncated", "corrupt", "foreign"])
def test_plot_command_exits_2_with_a_clear_message(tmp_path, case):
    good = circle_log(tmp_path / "good.lcmlog", duration_s=2.0)
    data = good.path.read_bytes()
    p = tmp_path / f"{case}.lcmlog"
    if case == "truncated":
        p.write_bytes(data[:-25])
    elif case == "corrupt":
        p.write_bytes(data[:300] + b"\x00" * 80 + data[380:])
    elif case == "foreign":
        foreign_log(p)
    r = run_tool("plot", str(p), "--out", str(tmp_path / "figs"))
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert r.stderr.startswith(f"tools/marv plot: error: {p}"), r.stderr
    assert "Traceback" not in r.stderr
    expected = {"missing": "no such file", "truncated": "truncated or corrupt",
                "corrupt": "corrupt", "foreign": "no marv channels"}[case]
    assert expected in r.stderr
    assert not (tmp_path / "figs").exists() or not any((tmp_path / "figs").iterdir())
