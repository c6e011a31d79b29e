"""Sweeps on a Dask cluster started the way docs/dask.md says: `.venv/bin/dask scheduler` and
`.venv/bin/dask worker ADDRESS` as separate processes on loopback, without PYTHONPATH (they find
marvtools through its install into .venv), and `tools/marv sweep CASES --dask ADDRESS`.

Also the exit-2 errors: a scheduler address nobody listens on, a scheduler without workers, and
a cluster whose scheduler and workers cannot run marv's tasks (no marvtools there, no marv_sim).
Every process started here is killed at the end of its test (its whole process group).
"""
from __future__ import annotations

import json
import os
import re
import signal
import socket
import subprocess
import sys
import sysconfig
import time
from pathlib import Path

import pytest

from marvtools import ROOT, VENV, build_dir, simrun

try:
    import distributed  # noqa: F401
    HAVE_DASK = True
except ImportError:
    HAVE_DASK = False

EXE = build_dir() / "sim_host" / "marv_sim"
DASK = VENV / "bin" / "dask"
MARV = ROOT / "tools" / "marv"

needs_sim = pytest.mark.skipif(not EXE.exists(), reason=f"{EXE} not built")
needs_cluster = pytest.mark.skipif(
    not HAVE_DASK or not DASK.exists(),
    reason=f"dask.distributed is not importable here or {DASK} is missing (tools/marv setup)")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def clean_env(**extra: str) -> dict[str, str]:
    """The environment of the cluster's processes: no PYTHONPATH (nor MARV_ROOT), so marvtools
    can only come from its install into .venv."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "MARV_ROOT", "MARV_SETUP_BUILT", "MARV_SETUP_DONE")}
    env.update(extra)
    return env


def marv(*args: str, timeout: float = 120, **extra: str) -> subprocess.CompletedProcess[str]:
    """`tools/marv ARGS` through the bash bootstrap, run by .venv's Python without the set-up
    (no build from within a test: MARV_NO_SETUP=1, MARV_PYTHON=.venv/bin/python)."""
    env = clean_env(MARV_NO_SETUP="1", MARV_PYTHON=str(VENV / "bin" / "python"))
    env.pop("MARV_PROGRESS", None)
    env.update(extra)
    return subprocess.run([str(MARV), *args], capture_output=True, text=True, timeout=timeout,
                          env=env, cwd=ROOT)


class Processes:
    """Processes of one test, each in its own process group; stop() ends them all."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.procs: list[tuple[subprocess.Popen[bytes], Path]] = []

    def start(self, name: str, cmd: list[str], env: dict[str, str]) -> subprocess.Popen[bytes]:
        log = self.folder / f"{name}.log"
        with open(log, "wb") as fh:
            p = subprocess.Popen(cmd, stdout=fh, stderr=subprocess.STDOUT, env=env,
                                 cwd=self.folder, start_new_session=True,
                                 stdin=subprocess.DEVNULL)
        self.procs.append((p, log))
        return p

    def scheduler(self, python: list[str] | None = None) -> str:
        """A scheduler on a free loopback port; returns its address once it listens."""
        port = free_port()
        cmd = [*(python or [str(DASK)]), "scheduler", "--host", "127.0.0.1", "--port", str(port)]
        p = self.start(f"scheduler-{port}", cmd, clean_env())
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            assert p.poll() is None, self.logs()
            try:
                with socket.create_connection(("127.0.0.1", port), timeout=0.5):
                    return f"tcp://127.0.0.1:{port}"
            except OSError:
                time.sleep(0.1)
        raise AssertionError("the scheduler did not listen within 30 s\n" + self.logs())

    def worker(self, address: str, name: str, python: list[str] | None = None,
               **env: str) -> None:
        cmd = [*(python or [str(DASK)]), "worker", address, "--nthreads", "1", "--name", name]
        self.start(f"worker-{name}", cmd, clean_env(**env))

    def logs(self) -> str:
        return "\n".join(f"---- {log.name}\n{log.read_text(errors='replace')[-3000:]}"
                         for _, log in self.procs if log.exists())

    def stop(self) -> None:
        for p, _ in reversed(self.procs):          # workers first, then the scheduler
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
        deadline = time.monotonic() + 5
        for p, _ in self.procs:
            try:
                p.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
        for p, _ in self.procs:                    # nanny, its worker, its resource tracker
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            p.wait()


@pytest.fixture
def procs(tmp_path: Path):
    ps = Processes(tmp_path)
    try:
        yield ps
    finally:
        ps.stop()


def wait_for_workers(address: str, names: set[str], timeout: float = 40) -> None:
    """Until the scheduler lists workers of all these names."""
    from distributed import Client

    with Client(address, timeout=10) as c:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            have = {str(w.get("name")) for w in c.scheduler_info()["workers"].values()}
            if names <= have:
                return
            time.sleep(0.2)
    raise AssertionError(f"workers {sorted(names)} did not all join {address} in {timeout} s")


def executed_per_worker(address: str) -> dict[str, int]:
    """Tasks each worker has executed, as the workers themselves count them."""
    from distributed import Client

    with Client(address, timeout=10) as c:
        counts = c.run(lambda dask_worker: (str(dask_worker.name),
                                            dask_worker.state.executed_count))
    return dict(counts.values())


def venv_without_marvtools(folder: Path) -> list[str]:
    """A Python environment with Dask but without marvtools (a host where marv's set-up has
    not run, e.g. a .venv from before marvtools was installed into it): a fresh venv whose one
    .pth names .venv's site-packages. Python adds that folder to sys.path but reads no .pth
    file of it, so .venv's marvtools.pth does not apply. Returns `python -m dask`."""
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(folder)], check=True)
    site = Path(subprocess.run([str(folder / "bin" / "python"), "-c",
                                "import sysconfig; print(sysconfig.get_path('purelib'))"],
                               capture_output=True, text=True, check=True).stdout.strip())
    (site / "deps.pth").write_text(sysconfig.get_path("purelib") + "\n")
    py = str(folder / "bin" / "python")
    probe = subprocess.run([py, "-c", "import distributed\ntry:\n import marvtools\nexcept "
                            "ImportError: print('no marvtools')"], capture_output=True,
                           text=True, env=clean_env(), cwd=folder)
    assert probe.stdout.strip() == "no marvtools", probe.stderr
    return [py, "-m", "dask"]


def one_message(r: subprocess.CompletedProcess[str]) -> str:
    """stderr of a sweep refused with exit 2: marv's message, no traceback, no table."""
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    assert "Traceback" not in r.stderr, r.stderr
    assert "jackknife-free" not in r.stdout
    assert r.stderr.count("tools/marv sweep:") == 1, r.stderr
    return r.stderr


# --------------------------------------------------------------------------------------------


@needs_sim
@needs_cluster
def test_sweep_on_a_two_worker_cluster_equals_the_local_sweep(tmp_path: Path, procs) -> None:
    cases = tmp_path / "cases.json"
    r = marv("cases", "--set", "any", "--n", "20", "--seed", "3")
    assert r.returncode == 0, r.stderr
    cases.write_text(r.stdout)

    address = procs.scheduler()
    procs.worker(address, "w1")
    procs.worker(address, "w2")
    wait_for_workers(address, {"w1", "w2"})
    before = executed_per_worker(address)

    local_out, dask_out = tmp_path / "local.json", tmp_path / "dask.json"
    t0 = time.monotonic()
    r_local = marv("sweep", str(cases), "--workers", "2", "--json", str(local_out))
    t_local = time.monotonic() - t0
    assert r_local.returncode == 0, r_local.stderr
    t0 = time.monotonic()
    r_dask = marv("sweep", str(cases), "--dask", address, "--json", str(dask_out))
    t_dask = time.monotonic() - t0
    assert r_dask.returncode == 0, r_dask.stderr + procs.logs()
    assert "Traceback" not in r_dask.stderr
    print(f"local sweep {t_local:.1f} s, dask sweep {t_dask:.1f} s")

    local, remote = json.loads(local_out.read_text()), json.loads(dask_out.read_text())
    assert [(c["index"], c["method"]) for c in remote["cases"]] == \
        [(i, m) for i in range(20) for m in ("fixed", "paper", "best")]
    for a, b in zip(local["cases"], remote["cases"]):
        assert a == b, (a["index"], a["method"])          # every field, metrics and outcome
    assert remote["summary"] == local["summary"]
    # the same outcomes as the same cases run by marv_sim directly
    direct = simrun.run_case(str(cases), 7, "paper")
    assert remote["cases"][7 * 3 + 1] == direct

    # both workers ran some of the 60 runs: the workers' own counts of executed tasks ...
    after = executed_per_worker(address)
    done = {w: after[w] - before.get(w, 0) for w in after}
    assert set(done) == {"w1", "w2"}
    assert sum(done.values()) == 60 and min(done.values()) > 0, done
    # ... are what the sweep reports
    m = re.search(r"runs per worker: (.*)", r_dask.stdout)
    assert m, r_dask.stdout
    reported = {w: int(n) for w, n in (part.rsplit(" ", 1) for part in m.group(1).split(", "))}
    assert reported == done


@needs_sim
@needs_cluster
def test_no_scheduler_at_the_address_is_one_message_exit_2(tmp_path: Path) -> None:
    cases = tmp_path / "c.json"
    cases.write_text(json.dumps(simrun.random_cases(2, seed=1, duration=2.0)))
    port = free_port()                                 # nobody listens there
    t0 = time.monotonic()
    r = marv("sweep", str(cases), "--dask", f"tcp://127.0.0.1:{port}", "--dask-timeout", "2",
             MARV_PROGRESS="1")                       # progress on: still the message alone
    took = time.monotonic() - t0
    err = one_message(r)
    assert err.startswith("tools/marv sweep: ") and "sweep: " not in err.replace(
        "tools/marv sweep: ", "")                     # no progress bar before the message
    assert f"tcp://127.0.0.1:{port}: no Dask scheduler answers there within 2 s" in err
    assert "dask scheduler" in err and "docs/dask.md" in err
    assert took < 15, took                             # the short timeout, not dask's 30 s
    r = marv("sweep", str(cases), "--dask", "udp://127.0.0.1:1")
    assert "not a Dask scheduler address" in one_message(r)


def test_a_port_that_accepts_but_is_no_scheduler_is_one_message_exit_2(tmp_path: Path) -> None:
    """A server that takes the connection and never answers (as the dashboard's port would
    not answer Dask's handshake): the overall deadline, not a hang."""
    import socket
    import threading

    cases = tmp_path / "c.json"
    cases.write_text(json.dumps(simrun.random_cases(2, seed=1, duration=2.0)))
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(8)
    conns = []
    stop = threading.Event()

    def accept() -> None:
        srv.settimeout(0.2)
        while not stop.is_set():
            try:
                conns.append(srv.accept()[0])      # held open, never written to
            except OSError:
                pass

    th = threading.Thread(target=accept, daemon=True)
    th.start()
    try:
        t0 = time.monotonic()
        r = marv("sweep", str(cases), "--dask", f"tcp://127.0.0.1:{srv.getsockname()[1]}",
                 "--dask-timeout", "2")
        took = time.monotonic() - t0
    finally:
        stop.set()
        th.join()
        for c in conns:
            c.close()
        srv.close()
    err = one_message(r)
    assert "did not answer as a Dask scheduler within 2 s" in err, err
    assert took < 20, took


@needs_sim
@needs_cluster
def test_a_cluster_that_cannot_run_marv_is_one_message_exit_2(tmp_path: Path, procs,
                                                              monkeypatch) -> None:
    """The scheduler and one worker from an environment without marvtools (the issue's first
    attempt), one worker without a marv_sim (its MARV_BUILD_DIR names an empty folder): the
    sweep names all three problems at once; before the workers join, it says there are none."""
    cases = tmp_path / "c.json"
    cases.write_text(json.dumps(simrun.random_cases(2, seed=1, duration=2.0)))
    bare = venv_without_marvtools(tmp_path / "bare-venv")
    address = procs.scheduler(python=bare)

    r = marv("sweep", str(cases), "--dask", address, "--dask-timeout", "1")
    err = one_message(r)
    assert "the scheduler has no workers (none joined within 1 s)" in err
    assert f".venv/bin/dask worker {address}" in err

    nobuild = tmp_path / "no-build"
    nobuild.mkdir()
    procs.worker(address, "nomarv", python=bare)
    procs.worker(address, "nobuild", MARV_BUILD_DIR=str(nobuild))
    wait_for_workers(address, {"nomarv", "nobuild"})
    r = marv("sweep", str(cases), "--dask", address)
    err = one_message(r)
    assert f"the Dask cluster at {address} cannot run marv's tasks" in err
    assert "the scheduler cannot import marvtools (No module named 'marvtools')" in err
    assert re.search(r"worker nomarv \(tcp://127\.0\.0\.1:\d+\) cannot import marvtools", err)
    assert re.search(r"worker nobuild \(tcp://127\.0\.0\.1:\d+\): no built marv_sim on host "
                     + re.escape(f"{socket.gethostname()}: {nobuild}/sim_host/marv_sim does "
                                 "not exist"), err), err
    assert "docs/dask.md" in err
    # the preflight ran nothing: no worker executed a task
    assert all(n == 0 for n in executed_per_worker(address).values())

    # had the check passed (a host changed after it), the runs' own failure is a SimError too
    monkeypatch.setattr(simrun, "_dask_preflight", lambda *a: None)
    with pytest.raises(simrun.SimError) as exc:
        simrun.run_sweep(str(cases), ["paper"], dask_address=address, progress=False)
    assert exc.value.code == 2
    assert "could not load marv's task" in str(exc.value) and "deserializ" in str(exc.value)


# --------------------------------------------------------------------------------------------
# the preflight and the task, in this process


@needs_sim
def test_worker_check_finds_the_build_and_its_methods(monkeypatch, tmp_path: Path) -> None:
    ok = simrun.dask_check_worker(["fixed", "paper", "best"])
    assert ok["problem"] is None and ok["marv_sim"] == str(EXE)
    odd = simrun.dask_check_worker(["paper", "no_such_method"])
    assert "lacks method(s) no_such_method" in odd["problem"]
    monkeypatch.setenv("MARV_BUILD_DIR", str(tmp_path))
    gone = simrun.dask_check_worker(["paper"])
    assert f"{tmp_path}/sim_host/marv_sim does not exist" in gone["problem"]


@needs_sim
def test_a_task_carries_its_case_text_not_a_path(tmp_path: Path) -> None:
    """dask_run needs no file of the client: the case's text is enough, the result is the one
    of the whole file's case at that index (outside a worker it names no worker)."""
    doc = simrun.random_cases(3, seed=4, duration=4.0)
    f = tmp_path / "cases.json"
    f.write_text(json.dumps(doc))
    texts = simrun.case_texts(f)
    assert [json.loads(t) for t in texts] == [{"cases": [c]} for c in doc["cases"]]
    res, who = simrun.dask_run(texts[2], 2, "best", None)
    assert res == simrun.run_case(str(f), 2, "best") and who == "?"
    one = tmp_path / "one.json"
    one.write_text(json.dumps(doc["cases"][0], indent=2))
    assert simrun.case_texts(one) == [one.read_text()]


def test_sim_errors_keep_their_exit_code_through_pickle() -> None:
    import pickle

    e = pickle.loads(pickle.dumps(simrun.SimError("marv_sim: boom", 3)))
    assert isinstance(e, simrun.SimError) and e.code == 3 and str(e) == "marv_sim: boom"
