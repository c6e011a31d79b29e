"""The set-up's decisions: which Debian packages to install, when to run pip."""
from __future__ import annotations

import subprocess

import pytest

from marvtools import setup_env

ISSUE_PACKAGES = ("build-essential cmake ninja-build pkg-config check can-utils iproute2 "
                  "user-mode-linux default-jre-headless gcc-arm-none-eabi "
                  "libnewlib-arm-none-eabi qemu-system-arm").split()


def test_package_list_has_everything_the_issues_need():
    # default-jre: lcm-spy's window needs AWT's X11 libraries (not in -headless), checked on a
    # fresh Debian 12 by ../shared/tools/fresh-machine.sh
    for p in ISSUE_PACKAGES + ["libglib2.0-dev", "python3-venv", "xvfb", "default-jre"]:
        assert p in setup_env.DEBIAN_PACKAGES
    assert len(set(setup_env.DEBIAN_PACKAGES)) == len(setup_env.DEBIAN_PACKAGES)


def test_jdk_only_when_javac_is_missing():
    assert setup_env.JDK_PACKAGE in setup_env.wanted_packages(have_javac=False)
    assert setup_env.JDK_PACKAGE not in setup_env.wanted_packages(have_javac=True)


DPKG_OUTPUT = """build-essential ii 
cmake ii 
check rc 
can-utils iU 
iproute2 iiR
libglib2.0-dev:amd64 ii 
libglib2.0-dev:i386 un 
xvfb it 
qemu-system-arm un 
"""


def test_dpkg_status_parsing():
    st = setup_env.parse_dpkg_status(DPKG_OUTPUT)
    assert st["build-essential"] and st["cmake"]
    assert not st["check"]              # only config files left
    assert not st["can-utils"]          # unpacked, not configured
    assert not st["iproute2"]           # reinstallation required
    assert st["libglib2.0-dev"]         # one architecture installed is enough
    assert st["xvfb"]                   # triggers pending: usable
    assert not st["qemu-system-arm"]


def test_missing_packages_from_mocked_dpkg():
    wanted = ["build-essential", "cmake", "check", "can-utils", "iproute2", "libglib2.0-dev",
              "xvfb", "qemu-system-arm", "user-mode-linux"]
    # user-mode-linux is absent from the output altogether (dpkg-query knows nothing of it)
    assert setup_env.missing_packages(wanted, DPKG_OUTPUT) == [
        "check", "can-utils", "iproute2", "qemu-system-arm", "user-mode-linux"]
    assert setup_env.missing_packages(["cmake"], DPKG_OUTPUT) == []
    assert setup_env.missing_packages(["cmake"], "") == ["cmake"]


def _fake_calls(monkeypatch):
    calls = []

    def call(cmd, *a, **k):
        calls.append(list(cmd))
        return 0

    monkeypatch.setattr(subprocess, "call", call)
    return calls


def test_nothing_missing_means_no_apt(monkeypatch, capsys):
    calls = _fake_calls(monkeypatch)
    monkeypatch.delenv("MARV_SKIP_APT", raising=False)
    monkeypatch.setattr(setup_env.shutil, "which", lambda name: "/usr/bin/" + name)
    monkeypatch.setattr(setup_env, "query_dpkg",
                        lambda pkgs: "".join(f"{p} ii \n" for p in pkgs))
    setup_env.step_debian()
    assert calls == []
    assert capsys.readouterr().out.strip() == "[setup] debian packages: ok"


def test_missing_packages_installed_with_one_update(monkeypatch, tmp_path):
    calls = _fake_calls(monkeypatch)
    monkeypatch.delenv("MARV_SKIP_APT", raising=False)
    monkeypatch.setattr(setup_env, "LOG_DIR", tmp_path)
    monkeypatch.setattr(setup_env.os, "geteuid", lambda: 0)
    monkeypatch.setattr(setup_env.shutil, "which",
                        lambda name: None if name == "javac" else "/usr/bin/" + name)
    installed = {"cmake"}

    def query(pkgs):
        return "".join(f"{p} ii \n" for p in pkgs if p in installed or calls)

    monkeypatch.setattr(setup_env, "query_dpkg", query)
    setup_env.step_debian()
    assert [c[:2] for c in calls] == [["apt-get", "update"], ["apt-get", "install"]]
    install = calls[1]
    assert "cmake" not in install
    assert "xvfb" in install and setup_env.JDK_PACKAGE in install


def test_not_root_without_sudo_says_what_to_do(monkeypatch):
    _fake_calls(monkeypatch)
    monkeypatch.delenv("MARV_SKIP_APT", raising=False)
    monkeypatch.setattr(setup_env.os, "geteuid", lambda: 1000)
    monkeypatch.setattr(setup_env.shutil, "which",
                        lambda name: None if name in ("sudo", "javac") else "/usr/bin/" + name)
    monkeypatch.setattr(setup_env, "query_dpkg", lambda pkgs: "")
    with pytest.raises(setup_env.SetupError) as exc:
        setup_env.step_debian()
    assert exc.value.step == "debian packages"
    assert "apt-get install -y" in exc.value.hint and "root" in exc.value.hint


def test_skip_apt(monkeypatch, capsys):
    calls = _fake_calls(monkeypatch)
    monkeypatch.setenv("MARV_SKIP_APT", "1")
    setup_env.step_debian()
    assert calls == [] and "skipped" in capsys.readouterr().out


def test_pip_needed_follows_the_requirements_hash(tmp_path):
    req = tmp_path / "requirements.txt"
    stamp = tmp_path / "stamp"
    req.write_text("lcm==1.5.3\n")
    assert setup_env.pip_needed(req, stamp)                # no stamp yet
    stamp.write_text(setup_env.requirements_hash(req) + "\n")
    assert not setup_env.pip_needed(req, stamp)            # unchanged
    req.write_text("lcm==1.5.3\nnumpy==2.4.6\n")
    assert setup_env.pip_needed(req, stamp)                # changed


def test_requirements_are_all_pinned():
    lines = [ln.split("#", 1)[0].strip()
             for ln in setup_env.REQUIREMENTS.read_text().splitlines()]
    reqs = [ln for ln in lines if ln]
    assert reqs and all("==" in r for r in reqs), reqs
    names = {r.split("==")[0].split("[")[0].lower() for r in reqs}
    for needed in ("lcm", "pytest", "numpy", "matplotlib", "pillow", "cantools",
                   "python-can", "dask", "distributed"):
        assert needed in names
    assert "lcm==1.5.3" in reqs
    assert setup_env.count_requirements() == len(reqs)


def test_failure_report_names_step_and_what_to_do(tmp_path, capsys):
    log = tmp_path / "x.log"
    log.write_text("line 1\nfatal: something broke\n")
    setup_env.report(setup_env.SetupError("python venv", "pip failed", "check PyPI", log))
    err = capsys.readouterr().err
    assert "FAILED at step 'python venv': pip failed" in err
    assert "fatal: something broke" in err
    assert "what to do: check PyPI" in err


# --------------------------------------------------------------------------------------------
# marvtools installed into the venv (site-packages/marvtools.pth)


def _bare_venv(folder):
    import sys

    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(folder)], check=True)
    return folder / "bin" / "python"


def _import_from(py, cwd):
    import os

    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "MARV_ROOT")}
    return subprocess.run([str(py), "-c", "import marvtools; print(marvtools.__file__); "
                           "print(marvtools.ROOT); print(marvtools.build_dir())"],
                          capture_output=True, text=True, env=env, cwd=cwd)


def test_marvtools_install_makes_it_importable_without_pythonpath(tmp_path):
    venv = tmp_path / "venv"
    py = _bare_venv(venv)
    assert _import_from(py, tmp_path).returncode != 0            # a venv knows no marvtools
    assert setup_env.install_marvtools(venv, py) is True
    pth = setup_env.marvtools_pth(venv)
    assert pth.parent.name == "site-packages" and pth.name == "marvtools.pth"
    r = _import_from(py, tmp_path)
    assert r.returncode == 0, r.stderr
    init, root, build = r.stdout.split()
    assert init == str(setup_env.ROOT / "tools" / "marvtools" / "__init__.py")
    assert root == str(setup_env.ROOT)                            # the checkout's build tree
    assert build == str(setup_env.ROOT / "build" / "default")
    # a second time: nothing to do, the file is not rewritten
    before = pth.stat().st_mtime_ns
    assert setup_env.install_marvtools(venv, py) is False
    assert pth.stat().st_mtime_ns == before


def test_marvtools_install_refuses_a_folder_without_marvtools(tmp_path):
    venv = tmp_path / "venv"
    py = _bare_venv(venv)
    (tmp_path / "not-tools").mkdir()
    with pytest.raises(setup_env.SetupError) as exc:
        setup_env.install_marvtools(venv, py, tools=tmp_path / "not-tools")
    assert exc.value.step == "python venv"
    assert "not importable" in exc.value.message
    assert "No module named 'marvtools'" in exc.value.message
    assert not setup_env.marvtools_pth(venv).exists()           # tried again at the next start


def test_unchanged_venv_step_runs_nothing(monkeypatch, tmp_path, capsys):
    """Requirements unchanged and marvtools.pth in place: the step starts no process (it runs
    at each command's start), and prints one "ok" line; a missing .pth is written without pip."""
    venv = tmp_path / "venv"
    py = _bare_venv(venv)
    req = tmp_path / "requirements.txt"
    req.write_text("lcm==1.5.3\n")
    (venv / setup_env.STAMP_NAME).write_text(setup_env.requirements_hash(req) + "\n")
    monkeypatch.setattr(setup_env, "VENV", venv)
    monkeypatch.setattr(setup_env, "venv_python", lambda: py)
    monkeypatch.setattr(setup_env, "REQUIREMENTS", req)

    pip_calls = _fake_calls(monkeypatch)                          # subprocess.call: pip
    setup_env.step_venv()
    out = capsys.readouterr().out.strip()
    assert out.startswith("[setup] python venv: ok; marvtools installed (") and \
        "marvtools.pth -> " in out, out
    assert pip_calls == []
    assert _import_from(py, tmp_path).returncode == 0

    def no_process(*a, **k):
        raise AssertionError(f"started a process: {a}")

    monkeypatch.setattr(subprocess, "run", no_process)
    monkeypatch.setattr(subprocess, "Popen", no_process)
    setup_env.step_venv()
    assert capsys.readouterr().out.strip() == "[setup] python venv: ok"
    assert pip_calls == []


def test_pip_run_is_followed_by_the_marvtools_install(monkeypatch, tmp_path, capsys):
    venv = tmp_path / "venv"
    py = _bare_venv(venv)
    req = tmp_path / "requirements.txt"
    req.write_text("lcm==1.5.3\n")
    monkeypatch.setattr(setup_env, "VENV", venv)
    monkeypatch.setattr(setup_env, "venv_python", lambda: py)
    monkeypatch.setattr(setup_env, "REQUIREMENTS", req)
    monkeypatch.setattr(setup_env, "LOG_DIR", tmp_path / "logs")
    calls = _fake_calls(monkeypatch)                              # the venv check and pip
    setup_env.step_venv()                                         # no stamp yet: pip runs
    assert [c[1:4] for c in calls][-1] == ["-m", "pip", "install"]
    assert (venv / setup_env.STAMP_NAME).read_text().strip() == setup_env.requirements_hash(req)
    out = capsys.readouterr().out
    assert "[setup] python venv: marvtools installed (" in out
    assert _import_from(py, tmp_path).returncode == 0


def test_a_tree_configured_with_another_build_type_is_configured_again(tmp_path, monkeypatch):
    """A tree configured before the preset changed (the default preset was Debug until
    2026-12-18, -O2 -g since) keeps its old cache unless the set-up sees the difference."""
    from marvtools import setup_env

    assert setup_env.preset_cache_variables("default")["CMAKE_BUILD_TYPE"] == "RelWithDebInfo"
    assert setup_env.preset_cache_variables("asan")["CMAKE_BUILD_TYPE"] == "Debug"
    assert setup_env.preset_cache_variables("default")["MARV_WERROR"] == "ON"  # inherited
    tree = tmp_path / "tree"
    tree.mkdir()
    monkeypatch.setattr(setup_env, "build_dir", lambda preset=None: tree)
    (tree / "CMakeCache.txt").write_text("// comment\nCMAKE_BUILD_TYPE:STRING=Debug\n"
                                         "MARV_WERROR:BOOL=ON\nOTHER:STRING=x\n")
    assert setup_env.stale_cache_variables("default") == ["CMAKE_BUILD_TYPE"]
    (tree / "CMakeCache.txt").write_text("CMAKE_BUILD_TYPE:STRING=RelWithDebInfo\n"
                                         "MARV_WERROR:BOOL=ON\n")
    assert setup_env.stale_cache_variables("default") == []
