"""`tools/marv run`: the live closed loop on a real bus, logged.

Three processes that only talk over the bus: `marv_sim live` (the plant as the robot's drive and
hitch encoders, publishing over LCM), `marv_controller` (the firmware's Linux port) and
`lcm-logger` (the whole run in one LCM log). The bus is SocketCAN (an existing interface, or
vcan0 created where the kernel can), a Linux guest with vcan (user-mode-linux or a KVM guest,
see marvtools.guest) where this kernel has no CAN, or SLCAN on a pseudo-terminal pair
(`--bus pty`, no CAN in the kernel needed).
"""
from __future__ import annotations

import argparse
import json
import os
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from marvtools import OUT, ROOT, VENV, build_dir, progress

DEFAULT_SCENARIO = ROOT / "scenarios" / "paper_a_perp.json"
DEFAULT_LCM = "udpm://239.255.76.67:7667?ttl=0"
GUEST_BUSES = ("uml", "kvm", "tcg", "guest")


class RunError(Exception):
    def __init__(self, message: str, code: int = 1) -> None:
        super().__init__(message)
        self.code = code


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", metavar="SCENARIO", nargs="?", default=str(DEFAULT_SCENARIO),
                   help=f"scenario file (default: {DEFAULT_SCENARIO.relative_to(ROOT)})")
    p.add_argument("--bus", default="auto", metavar="auto|IFACE|uml|kvm|tcg|pty",
                   help="auto (default): an existing CAN interface, else vcan0 created here, else "
                        "a Linux guest with vcan; IFACE: that SocketCAN interface; uml/kvm: the "
                        "guest; pty: SLCAN over a pseudo-terminal pair")
    p.add_argument("--duration", type=float, metavar="S", help="override the scenario's duration")
    p.add_argument("--method", metavar="M", help="override the gain-adjustment method")
    p.add_argument("--case", metavar="NAME", help="the case of a multi-case file")
    p.add_argument("--log", metavar="FILE", help="the LCM log (default: OUT/run.lcmlog)")
    p.add_argument("--out", metavar="DIR", help="output folder (default: out/run/NAME_METHOD)")
    p.add_argument("--lcm", metavar="URL", help=f"LCM URL (default $LCM_DEFAULT_URL or {DEFAULT_LCM})")
    p.add_argument("--controller", default="linux", choices=("linux", "qemu-m4", "qemu-m0"),
                   help="the controller: linux (default: marv_controller, the Linux program), "
                        "qemu-m4 / qemu-m0 (processor in the loop: the Cortex-M firmware marv_fw "
                        "built with this scenario's mission, run in qemu-system-arm with its UART "
                        "on a pty; the simulator talks SLCAN to it over that line)")
    p.add_argument("--fault", action="append", default=[], metavar="SPEC",
                   help="inject a fault in marv_sim live, repeatable (KIND[:KEY=VALUE,...], e.g. "
                        "loss:dir=sensor,p=0.1; docs/faults.md); a bad SPEC exits 2")
    p.add_argument("--fault-seed", type=int, metavar="N",
                   help="seed of the faults' random draws (marv_sim --fault-seed)")
    p.add_argument("--rt-priority", type=_rt_priority, metavar="N",
                   help="run marv_sim and marv_controller as real-time tasks (SCHED_FIFO "
                        "priority N, 1..99, memory locked; needs root or CAP_SYS_NICE)")


def _rt_priority(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if not 1 <= v <= 99:
        raise argparse.ArgumentTypeError(f"a real-time priority is 1..99, not {v}")
    return v


def _can_interfaces() -> list[str]:
    """SocketCAN interfaces that are up (ARPHRD_CAN = 280)."""
    found = []
    for d in sorted(Path("/sys/class/net").glob("*")):
        try:
            if (d / "type").read_text().strip() == "280" and \
                    (d / "operstate").read_text().strip() in ("up", "unknown"):
                found.append(d.name)
        except OSError:
            continue
    return found


def _try_create_vcan(name: str = "vcan0") -> bool:
    if Path(f"/sys/class/net/{name}").exists():
        subprocess.run(["ip", "link", "set", "up", name], capture_output=True)
        return name in _can_interfaces()
    if os.geteuid() != 0:
        return False
    try:
        subprocess.run(["modprobe", "vcan"], capture_output=True)
    except OSError:
        pass  # no kmod: the module may be built in, or there is no CAN at all
    try:
        r = subprocess.run(["ip", "link", "add", "dev", name, "type", "vcan"], capture_output=True)
    except OSError:
        return False
    if r.returncode != 0:
        return False
    subprocess.run(["ip", "link", "set", "up", name], capture_output=True)
    return name in _can_interfaces()


def host_can_bus() -> str | None:
    """A CAN interface of this machine's kernel: one that is up, else vcan0 created here."""
    ifaces = _can_interfaces()
    if ifaces:
        return ifaces[0]
    return "vcan0" if _try_create_vcan() else None


def choose_bus(bus: str) -> tuple[str, str]:
    """Returns (kind, spec): kind "socketcan" (spec = interface), "pty", or "guest" (spec = the
    backend). Raises RunError naming what to install when nothing works."""
    if bus == "pty":
        return "pty", "pty"
    if bus in GUEST_BUSES:
        return "guest", "auto" if bus == "guest" else bus
    if bus != "auto":
        if not Path(f"/sys/class/net/{bus}").exists():
            raise RunError(f"--bus {bus}: no such network interface (ip link show)", 2)
        return "socketcan", bus
    host = host_can_bus()
    if host is not None:
        return "socketcan", host
    from marvtools import guest

    backend, why = guest.available()
    if backend is not None:
        return "guest", backend
    raise RunError("no CAN bus is possible here: this kernel has no SocketCAN (no vcan), and no "
                   f"Linux guest with vcan can be started ({why}). Install user-mode-linux, or "
                   "qemu-system-x86 with /dev/kvm (tools/marv setup does), load vcan "
                   "(sudo modprobe vcan), or use --bus pty (SLCAN over a pseudo-terminal).", 1)


def _programs() -> tuple[Path, Path, Path]:
    b = build_dir()
    sim, ctl = b / "sim_host" / "marv_sim", b / "firmware" / "port" / "linux" / "marv_controller"
    logger = _lcm_logger()
    for p in (sim, ctl):
        if not p.exists():
            raise RunError(f"{p} is not built: run `tools/marv build`", 2)
    if not logger.exists():
        raise RunError(f"{logger} is missing: run `tools/marv setup`", 2)
    return sim, ctl, logger


def _lcm_logger() -> Path:
    """The lcm wheel's lcm-logger program itself. Not .venv/bin/lcm-logger: that is a Python
    wrapper which runs the program with subprocess.call, and a SIGINT to the wrapper makes
    call() SIGKILL the program, which then dies with half an event in its write buffer (every
    live run ended with a repaired log that way)."""
    try:
        from marvtools.spy import lcm_prefix

        real = lcm_prefix() / "bin" / "lcm-logger"
        if real.is_file() and os.access(real, os.X_OK):
            return real
    except ImportError:
        pass
    return VENV / "bin" / "lcm-logger"


def _stop(proc: subprocess.Popen[Any] | None, sig: int = signal.SIGTERM, timeout: float = 5.0) -> bool:
    """Signal proc and wait; SIGKILL after timeout. True when it had to be killed."""
    if proc is None or proc.poll() is not None:
        return False
    try:
        proc.send_signal(sig)
        proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        return True
    return False


def repair_log_tail(log: Path) -> str:
    """Cut an incomplete last event off a log this run wrote (a logger stopped in the middle
    of a write); returns a note, or "" when the log is whole. Damage anywhere but at the very
    end is left alone (and reported by the tools that read the log)."""
    from marvtools import logread

    try:
        data = log.read_bytes()
    except OSError:
        return ""
    events, end, problem = logread.scan_events(data)
    truncated = problem and ("incomplete event header" in problem or "only" in problem)
    if not truncated or not events:
        return ""
    with log.open("r+b") as fh:
        fh.truncate(end)
    return (f"the LCM log ended in an incomplete event ({len(data) - end} bytes: the logger "
            f"was stopped in the middle of a write); cut it off, {len(events)} events kept")


def _follow_sim_qemu(sim_p: subprocess.Popen[Any], qemu: Any, out: Path) -> int:
    """Relays the simulator's lines until it ends (at the run's duration, or when it gives up
    waiting for commands), then stops the firmware: its image runs the mission's whole
    duration, and its figures are in the reports it prints every 5 s. A firmware that ends
    early (a fault exit, a crash) is reported at once."""
    assert sim_p.stdout is not None
    for line in sim_p.stdout:
        line = line.rstrip("\n")
        if line.strip() and not line.startswith("marv_sim: run over"):
            progress.echo(line)
        rc = qemu.proc.poll()
        if rc is not None:
            raise RunError(f"the firmware (qemu) ended during the run, exit status {rc}: "
                           f"{(out / 'controller.txt').read_text()[-600:].strip()}")
    sim_rc = sim_p.wait()
    if qemu.proc.poll() is not None and not qemu.stopped_by_us:
        raise RunError(f"the firmware (qemu) ended during the run, exit status "
                       f"{qemu.proc.returncode}: "
                       f"{(out / 'controller.txt').read_text()[-600:].strip()}")
    qemu.stop()
    return sim_rc


def _finish(out: Path, log: Path, log_p: subprocess.Popen[Any] | None, result_file: Path,
            sim_rc: int, rt_priority: int | None, bus: str, controller_exit: int | None,
            controller: str, qemu: Any) -> dict[str, Any]:
    """After the simulator ended: stop the logger, check the log, write the result JSON."""
    time.sleep(0.3)                        # let the logger take the last messages
    if _stop(log_p, signal.SIGINT, 10.0):
        print("[run] warning: lcm-logger did not stop within 10 s of SIGINT and was killed",
              file=sys.stderr)
    repaired = repair_log_tail(log)
    if repaired:
        print(f"[run] note: {repaired}", file=sys.stderr)
    if sim_rc != 0 or not result_file.exists():
        err = (out / "sim.txt").read_text()[-800:]
        raise RunError(f"marv_sim live failed (exit {sim_rc}): {err.strip()}",
                       2 if sim_rc == 2 else 1)
    res = json.loads(result_file.read_text())
    stats = [ln for ln in (out / "sim.txt").read_text().splitlines() if ln.startswith("{")]
    if stats:
        res["bus_stats"] = json.loads(stats[-1])
    res["bus"] = bus
    res["rt_priority"] = rt_priority or 0
    res["log"] = str(log)
    res["controller"] = controller
    res["controller_exit"] = controller_exit
    if qemu is not None:
        from marvtools import firmware

        # the firmware does not exit by itself before its mission's end: the driver stopped it
        # (qemu's status then says nothing of the firmware); its own figures say how it ran
        res["controller_exit"] = None
        res["controller_stopped"] = "by the driver at the end of the run" \
            if qemu.stopped_by_us else f"ended by itself, status {qemu.proc.returncode}"
        res["firmware"] = firmware.parse_stats((out / "controller.txt").read_text())
    if repaired:
        res["log_note"] = repaired
    result_file.write_text(json.dumps(res, indent=1) + "\n")
    return res


def _check_faults(faults: list[str] | None) -> None:
    """The fault specs checked by marv_sim's own parser before anything starts (exit 2)."""
    if not faults:
        return
    sim = build_dir() / "sim_host" / "marv_sim"
    if not sim.exists():
        raise RunError(f"{sim} is not built: run `tools/marv build`", 2)
    r = subprocess.run([str(sim), "faults", *faults], capture_output=True, text=True)
    if r.returncode != 0:
        raise RunError(r.stderr.strip() or f"marv_sim faults: exit {r.returncode}",
                       2 if r.returncode == 2 else 1)


def controller_scenario(scenario: str, out: Path) -> str:
    """The scenario for the robot's programs: a scenario's "faults" object is the simulator's
    alone (docs/faults.md) and the mission loader does not take it, so a scenario with one is
    handed to the controller as OUT/mission.json without it; any other file as it is."""
    try:
        doc = json.loads(Path(scenario).read_text())
    except (OSError, ValueError):
        return scenario                    # the simulator's parser says what is wrong
    cases = doc.get("cases") if isinstance(doc, dict) else None
    items = cases if isinstance(cases, list) else [doc]
    if not any(isinstance(c, dict) and "faults" in c for c in items):
        return scenario
    for c in items:
        if isinstance(c, dict):
            c.pop("faults", None)
    out.mkdir(parents=True, exist_ok=True)
    mission = out / "mission.json"
    mission.write_text(json.dumps(doc, indent=1) + "\n")
    return str(mission)


def _fault_args(faults: list[str] | None, fault_seed: int | None) -> list[str]:
    """marv_sim's --fault/--fault-seed options (it checks the specs)."""
    out: list[str] = []
    for f in faults or []:
        out += ["--fault", f]
    if fault_seed is not None:
        out += ["--fault-seed", str(fault_seed)]
    return out


def run_local(scenario: str, kind: str, spec: str, out: Path, log: Path, *, lcm_url: str,
              duration: float | None, method: str | None, case: str | None,
              rt_priority: int | None = None, controller: str = "linux",
              faults: list[str] | None = None, fault_seed: int | None = None) -> dict[str, Any]:
    """The closed loop on a bus this machine has (SocketCAN interface or a pty pair), with the
    Linux controller, or with the firmware in qemu on the pty of its UART."""
    sim, ctl, logger = _programs()
    qemu = None
    target = None
    out.mkdir(parents=True, exist_ok=True)
    if controller != "linux":
        from marvtools import firmware

        target = firmware.TARGETS[controller]
        print(f"[run] building marv_fw for {target.label} with the mission of "
              f"{Path(scenario).name}")
        try:
            image = firmware.build_image(target, controller_scenario(scenario, out), case=case,
                                         method=method, log=out / "firmware-build.txt")
        except firmware.FirmwareError as e:
            raise RunError(str(e), e.code) from e
    out.mkdir(parents=True, exist_ok=True)
    log.parent.mkdir(parents=True, exist_ok=True)
    result_file = out / "result.json"
    result_file.unlink(missing_ok=True)
    common: list[str] = []
    if method:
        common += ["--method", method]
    if case:
        common += ["--case", case]
    if rt_priority:
        common += ["--rt-priority", str(rt_priority)]
    env = dict(os.environ, LCM_DEFAULT_URL=lcm_url)
    procs: list[subprocess.Popen[Any]] = []
    sim_p = ctl_p = log_p = None
    try:
        log_p = subprocess.Popen([str(logger), "-f", "-l", lcm_url, str(log)],
                                 stdout=(out / "lcm-logger.txt").open("w"),
                                 stderr=subprocess.STDOUT, env=env, start_new_session=True)
        procs.append(log_p)
        time.sleep(0.3)
        if log_p.poll() is not None:
            raise RunError(f"lcm-logger did not start (URL {lcm_url}): "
                           f"{(out / 'lcm-logger.txt').read_text()[-400:].strip()}")
        if target is not None:
            from marvtools import firmware

            try:
                qemu = firmware.Qemu(target, image, out / "controller.txt")
            except firmware.FirmwareError as e:
                raise RunError(str(e)) from e
            bus_spec = f"slcan:{qemu.pty}"
        else:
            bus_spec = spec if kind == "socketcan" else "pty"
        sim_cmd = [str(sim), "live", scenario, "--bus", bus_spec,
                   "--lcm", lcm_url, "--json", str(result_file), "--stats", *common,
                   *_fault_args(faults, fault_seed)]
        if duration:
            sim_cmd += ["--duration", repr(duration)]
        sim_p = subprocess.Popen(sim_cmd, stdout=subprocess.PIPE, stderr=(out / "sim.txt").open("w"),
                                 text=True, env=env, start_new_session=True)
        procs.append(sim_p)
        assert sim_p.stdout is not None
        run_s = duration or _scenario_duration(scenario)
        if qemu is not None:
            with progress.clock(run_s, f"[run] {Path(scenario).stem} on {target.name}"
                                if target else "[run]"):
                sim_rc = _follow_sim_qemu(sim_p, qemu, out)
            return _finish(out, log, log_p, result_file, sim_rc, rt_priority,
                           f"{target.name} (SLCAN on {qemu.pty})" if target else "",
                           None, controller, qemu)
        if kind == "pty":
            first = sim_p.stdout.readline().split()
            if len(first) != 2 or first[0] != "PTY":
                raise RunError(f"marv_sim did not open a pty: {(out / 'sim.txt').read_text()[-500:]}")
            bus_args = ["--serial", first[1]]
        else:
            bus_args = ["--can", spec]
        ctl_dur = (duration or 0.0)
        ctl_cmd = [str(ctl), *bus_args, "--scenario", controller_scenario(scenario, out),
                   "--timing", str(out / "timing.txt"), *common]
        if ctl_dur:
            ctl_cmd += ["--duration", repr(ctl_dur + 2.0)]
        ctl_p = subprocess.Popen(ctl_cmd, stdout=(out / "controller.txt").open("w"),
                                 stderr=subprocess.STDOUT, env=env, start_new_session=True)
        procs.append(ctl_p)
        with progress.clock(run_s, f"[run] {Path(scenario).stem}"):
            sim_rc = _follow_sim_controller(sim_p, ctl_p, out)
        _stop(ctl_p)
        return _finish(out, log, log_p, result_file, sim_rc, rt_priority,
                       spec if kind == "socketcan" else "pty (SLCAN)", ctl_p.returncode,
                       controller, None)
    finally:
        # the controller first (SIGTERM: it commands a stop), then the plant, then the logger
        _stop(ctl_p, signal.SIGTERM, 3.0)
        if qemu is not None:
            qemu.close()
        _stop(sim_p, signal.SIGTERM, 5.0)
        _stop(log_p, signal.SIGINT, 3.0)


def _check_method(method: str) -> None:
    """An unknown --method is a usage error before any program starts (`marv_sim methods`
    lists the methods this build has)."""
    sim = build_dir() / "sim_host" / "marv_sim"
    try:
        r = subprocess.run([str(sim), "methods"], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return                            # _programs() reports a missing build
    known = [ln.split("\t", 1)[0] for ln in r.stdout.splitlines() if ln.strip()]
    if r.returncode == 0 and known and method not in known:
        raise RunError(f"--method: unknown method '{method}' (one of: {' '.join(known)})", 2)


def _scenario_duration(scenario: str) -> float:
    """The run's length for the progress bar (0: unknown; the simulator checks the file)."""
    try:
        doc = json.loads(Path(scenario).read_text())
        d = doc.get("duration_s", 0.0) if isinstance(doc, dict) else 0.0
        return float(d) if isinstance(d, (int, float)) else 0.0
    except (OSError, ValueError):
        return 0.0


def _follow_sim_controller(sim_p: subprocess.Popen[Any], ctl_p: subprocess.Popen[Any],
                           out: Path) -> int:
    """Relays the simulator's lines until it ends; stops the controller at the run's end."""
    assert sim_p.stdout is not None
    for line in sim_p.stdout:
        line = line.rstrip("\n")
        if line.startswith("marv_sim: run over"):
            _stop(ctl_p)                   # the controller commands a stop and exits
        elif line.strip():
            progress.echo(line)
        if ctl_p.poll() not in (None, 0):
            raise RunError(f"marv_controller failed (exit {ctl_p.returncode}): "
                           f"{(out / 'controller.txt').read_text()[-600:].strip()}",
                           2 if ctl_p.returncode == 2 else 1)
    return sim_p.wait()


def main(args: argparse.Namespace) -> int:
    scenario = str(Path(args.scenario).resolve())
    name = Path(scenario).stem
    out = Path(args.out).resolve() if args.out else OUT / "run" / f"{name}_{args.method or 'scenario'}"
    log = Path(args.log).resolve() if args.log else out / "run.lcmlog"
    lcm_url = args.lcm or os.environ.get("LCM_DEFAULT_URL") or DEFAULT_LCM
    try:
        if not Path(scenario).exists():
            raise RunError(f"scenario error: {scenario}: cannot open: No such file or directory", 2)
        from marvtools import simrun

        try:
            simrun.check_file(scenario)   # the C parser's message, before anything starts
        except simrun.SimError as e:
            raise RunError(str(e), e.code) from e
        if args.method:
            _check_method(args.method)
        _check_faults(getattr(args, "fault", None))
        controller = getattr(args, "controller", "linux") or "linux"
        if controller != "linux":
            if args.bus not in ("auto", "pty"):
                raise RunError(f"--controller {controller} talks SLCAN over the firmware's UART "
                               f"(a pty): --bus must be auto or pty, not {args.bus}", 2)
            if args.rt_priority:
                raise RunError("--rt-priority applies to the Linux programs; with --controller "
                               f"{controller} give it to neither", 2)
            print(f"[run] bus: SLCAN on the UART of the firmware in qemu; files in {out}")
            out.mkdir(parents=True, exist_ok=True)
            run_local(scenario, "qemu", "pty", out, log, lcm_url=lcm_url,
                      duration=args.duration, method=args.method, case=args.case,
                      controller=controller, faults=getattr(args, "fault", None),
                      fault_seed=getattr(args, "fault_seed", None))
            print(f"[run] result {out / 'result.json'}; log {log}")
            return 0
        kind, spec = choose_bus(args.bus)
        print(f"[run] bus: {'a Linux guest (' + spec + ') with vcan0' if kind == 'guest' else spec}; "
              f"files in {out}")
        if kind == "guest":
            from marvtools import guest

            inner = [sys.executable, "-m", "marvtools", "run", scenario, "--bus", "vcan0",
                     "--out", str(out), "--log", str(log), "--lcm", lcm_url]
            for opt, val in (("--duration", args.duration), ("--method", args.method),
                             ("--case", args.case), ("--rt-priority", args.rt_priority)):
                if val is not None:
                    inner += [opt, str(val)]
            inner += _fault_args(getattr(args, "fault", None), getattr(args, "fault_seed", None))
            env = {"PYTHONPATH": str(ROOT / "tools"), "MARV_NO_SETUP": "1",
                   "MARV_BUILD_DIR": str(build_dir())}
            # the guest boots (a few seconds) before the run starts: the bar is of wall time
            with progress.clock((args.duration or _scenario_duration(scenario)) + 5.0,
                                f"[run] {name} in the guest"):
                r = guest.run(shlex.join(inner), cwd=str(ROOT), env=env, backend=spec,
                              timeout=1800)
            sys.stdout.write(r.output)
            return r.returncode
        run_local(scenario, kind, spec, out, log, lcm_url=lcm_url, duration=args.duration,
                  method=args.method, case=args.case, rt_priority=args.rt_priority,
                  faults=getattr(args, "fault", None), fault_seed=getattr(args, "fault_seed", None))
        print(f"[run] result {out / 'result.json'}; log {log}")
        return 0
    except RunError as e:
        print(f"tools/marv run: {e}", file=sys.stderr)
        return e.code
