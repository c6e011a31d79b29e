"""The Cortex-M controller firmware `marv_fw` for processor-in-the-loop runs under qemu.

`tools/marv run SCENARIO --controller qemu-m4|qemu-m0` builds the firmware image with the
scenario's mission compiled in (a cross build tree per controller under build/, reconfigured
when the mission, case or method changes; the mission is generated into a `const` config at
build time, see docs/microcontroller.md), starts it in qemu-system-arm with its UART on a
pseudo-terminal, and `marv_sim live --bus slcan:PTY` plays the robot on the other end of that
serial line (SLCAN, the same dialect as the Linux port's).
"""
from __future__ import annotations

import os
import re
import select
import shutil
import subprocess
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from marvtools import ROOT


@dataclass(frozen=True)
class Target:
    name: str       # --controller value
    cpu: str        # MARV_ARM_CPU
    board: str      # qemu machine
    label: str


TARGETS = {
    "qemu-m4": Target("qemu-m4", "cortex-m4", "mps2-an386", "Cortex-M4F (mps2-an386)"),
    "qemu-m0": Target("qemu-m0", "cortex-m0plus", "microbit", "Cortex-M0 (micro:bit, nRF51)"),
}
CONTROLLERS = ("linux", *TARGETS)

PTY_RE = re.compile(r"char device redirected to (/dev/pts/\d+)")


class FirmwareError(Exception):
    def __init__(self, message: str, code: int = 1) -> None:
        super().__init__(message)
        self.code = code


def _tool(name: str, debian: str) -> str:
    path = shutil.which(name)
    if path is None:
        raise FirmwareError(f"{name} not found (Debian package {debian}; `tools/marv setup` "
                            "installs it)", 1)
    return path


def build_dir(target: Target) -> Path:
    return ROOT / "build" / f"pil-{target.name}"


def build_image(target: Target, mission: str, case: str | None = None,
                method: str | None = None, log: Path | None = None) -> Path:
    """Configures (when needed) and builds marv_fw for `mission`; returns the ELF image."""
    cmake = _tool("cmake", "cmake")
    _tool("arm-none-eabi-gcc", "gcc-arm-none-eabi")
    bdir = build_dir(target)
    args = [cmake, "-S", str(ROOT), "-B", str(bdir),
            f"-DCMAKE_TOOLCHAIN_FILE={ROOT / 'cmake' / 'arm-none-eabi.cmake'}",
            f"-DMARV_ARM_CPU={target.cpu}", "-DCMAKE_BUILD_TYPE=RelWithDebInfo",
            f"-DMARV_MISSION={Path(mission).resolve()}", f"-DMARV_MISSION_CASE={case or ''}",
            f"-DMARV_MISSION_METHOD={method or ''}"]
    if not (bdir / "CMakeCache.txt").exists() and shutil.which("ninja"):
        args += ["-G", "Ninja"]
    out: list[str] = []
    for cmd in (args, [cmake, "--build", str(bdir), "--target", "marv_fw"]):
        r = subprocess.run(cmd, capture_output=True, text=True)
        out.append(r.stdout + r.stderr)
        if r.returncode != 0:
            if log is not None:
                log.write_text("\n".join(out))
            tail = (r.stdout + r.stderr).strip().splitlines()[-15:]
            code = 2 if any("error:" in ln and "mission" in ln.lower() for ln in tail) else 1
            raise FirmwareError(f"building marv_fw for {target.name} failed:\n  " +
                                "\n  ".join(tail), code)
    if log is not None:
        log.write_text("\n".join(out))
    image = bdir / "firmware" / "port" / "cortex-m" / "marv_fw.elf"
    if not image.exists():
        raise FirmwareError(f"{image} was not produced by the build")
    return image


def qemu_command(target: Target, image: Path) -> list[str]:
    """qemu with the board's UART on a new pty, in real time: guest time is the host's clock, so
    the firmware's clock and the simulator's 50 Hz sensors share one time scale. (Not
    -icount: there guest time advances one nanosecond per executed instruction while the
    processor runs, but the host takes longer than that to emulate it, so the guest clock falls
    behind the host's by the emulation overhead -- measured: 5 % with this firmware, enough to
    change the closed loop; the instruction counts come from the loopback image instead, which
    runs alone under -icount, see docs/microcontroller.md.)"""
    qemu = _tool("qemu-system-arm", "qemu-system-arm")
    return [qemu, "-M", target.board, "-nographic", "-monitor", "none", "-serial", "pty",
            "-semihosting-config", "enable=on,target=native", "-kernel", str(image)]


class Qemu:
    """A running firmware image: its pty, its semihosting output (to a file)."""

    def __init__(self, target: Target, image: Path, out_file: Path) -> None:
        self.out_file = out_file
        self._out: IO[str] = out_file.open("w")
        # qemu names its pty on stdout; the firmware's semihosting output goes to stderr
        self.proc = subprocess.Popen(qemu_command(target, image), stdout=subprocess.PIPE,
                                     stderr=self._out, stdin=subprocess.DEVNULL,
                                     start_new_session=True)
        self.stopped_by_us = False
        try:
            self.pty = self._wait_pty(10.0)
        except BaseException:
            self.close()  # also on Ctrl-C: no qemu left behind
            raise
        assert self.proc.stdout is not None
        self._drain = threading.Thread(target=self._copy_stdout, args=(self.proc.stdout,),
                                       daemon=True)
        self._drain.start()

    def _wait_pty(self, timeout: float) -> str:
        """qemu's first stdout line names the pty; read it with a deadline (select)."""
        assert self.proc.stdout is not None
        fd = self.proc.stdout.fileno()
        deadline = time.monotonic() + timeout
        buf = b""
        while b"\n" not in buf:
            left = deadline - time.monotonic()
            if left <= 0 or self.proc.poll() is not None:
                break
            ready, _, _ = select.select([fd], [], [], left)
            if not ready:
                continue
            chunk = os.read(fd, 4096)
            if not chunk:
                break
            buf += chunk
        m = PTY_RE.search(buf.decode(errors="replace"))
        if m:
            return m.group(1)
        self.stop()
        raise FirmwareError("qemu did not open its serial pty within "
                            f"{timeout:.0f} s: {buf.decode(errors='replace')[-300:]}"
                            f"{self.out_file.read_text()[-300:]}")

    def _copy_stdout(self, stream: IO[bytes]) -> None:
        for raw in stream:
            try:
                self._out.write("[qemu] " + raw.decode(errors="replace"))
                self._out.flush()
            except ValueError:
                return

    def stop(self, timeout: float = 5.0) -> int | None:
        """SIGTERM (qemu exits at once), SIGKILL after `timeout`; the exit status."""
        if self.proc.poll() is None:
            self.stopped_by_us = True
            self.proc.terminate()
            try:
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        try:
            self._out.flush()
        except ValueError:
            pass
        return self.proc.returncode

    def close(self) -> None:
        self.stop()
        if self.proc.stdout is not None:
            self.proc.stdout.close()
        self._out.close()


STEP_RE = re.compile(r"^marv_fw: (?P<kind>stats|end): (?P<body>.*)$")


def parse_stats(text: str) -> dict[str, Any]:
    """The firmware's last report (`marv_fw: stats: ...` every 10 s, `marv_fw: end: ...` at the
    end; several lines, the first one with `board=`) as one dict of its key=value pairs."""
    last: dict[str, Any] = {}
    cur: dict[str, Any] = {}
    for line in text.splitlines():
        m = STEP_RE.match(line.strip())
        if not m:
            continue
        body = m.group("body")
        if "board=" in body:
            if cur:
                last = cur
            cur = {"kind": m.group("kind")}
        for item in body.split():
            if "=" in item:
                k, v = item.split("=", 1)
                try:
                    cur[k] = int(v)
                except ValueError:
                    cur[k] = v
    return cur or last


# --------------------------------------------------------------------------------------------
# budgets (tools/marv bench)

FW_GOALS = {"flash_bytes": 48 * 1024, "ram_bytes": 8 * 1024, "node_step_insn": 12000}
# the method best (issue 12): its node step on the Cortex-M4F
FW_GOALS_BEST = {"node_step_insn": 20000}
# the fixed-point core on the Cortex-M0+ (issue 13)
FW_GOALS_M0_FIXED = {"node_step_insn": 40000}
FLASH_SECTIONS = (".isr_vector", ".text", ".rodata", ".ARM.exidx", ".ARM.extab", ".data")
RAM_SECTIONS = (".data", ".bss", ".stack")


def section_sizes(elf: Path) -> dict[str, int]:
    size = _tool("arm-none-eabi-size", "gcc-arm-none-eabi")
    r = subprocess.run([size, "-A", str(elf)], capture_output=True, text=True, check=True)
    out: dict[str, int] = {}
    for line in r.stdout.splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[0].startswith(".") and parts[1].isdigit():
            out[parts[0]] = int(parts[1])
    return out


def budgets(target: Target, mission: Path | None = None,
            method: str | None = None, fixed: bool | None = None) -> dict[str, Any]:
    """Flash and RAM of marv_fw.elf (the SLCAN firmware) and the node step's instructions from
    its loopback image under qemu -icount shift=0,sleep=off (one instruction per nanosecond of
    guest time; deterministic). `method` overrides the mission's (-DMARV_MISSION_METHOD);
    `fixed` picks the core (None: the target's default, fixed point on the M0+)."""
    mission = mission or ROOT / "scenarios" / "paper_a_perp.json"
    cmake = _tool("cmake", "cmake")
    qemu = _tool("qemu-system-arm", "qemu-system-arm")
    if fixed is None:
        fixed = target.cpu.startswith("cortex-m0")
    core = "fixed" if fixed else "float"
    bdir = ROOT / "build" / (f"fw-bench-{target.name}" + (f"-{method}" if method else "") +
                             f"-{core}")
    cfg = [cmake, "-S", str(ROOT), "-B", str(bdir),
           f"-DCMAKE_TOOLCHAIN_FILE={ROOT / 'cmake' / 'arm-none-eabi.cmake'}",
           f"-DMARV_ARM_CPU={target.cpu}", "-DCMAKE_BUILD_TYPE=RelWithDebInfo",
           f"-DMARV_MISSION={mission}", f"-DMARV_MISSION_METHOD={method or ''}",
           f"-DMARV_FIXED={'ON' if fixed else 'OFF'}"]
    if not (bdir / "CMakeCache.txt").exists() and shutil.which("ninja"):
        cfg += ["-G", "Ninja"]
    for cmd in (cfg, [cmake, "--build", str(bdir), "--target", "marv_fw", "marv_fw_loopback"]):
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            raise FirmwareError(f"firmware build for {target.name} failed: "
                                f"{(r.stdout + r.stderr).strip()[-600:]}")
    d = bdir / "firmware" / "port" / "cortex-m"
    sec = section_sizes(d / "marv_fw.elf")
    flash = sum(sec.get(s, 0) for s in FLASH_SECTIONS)
    ram = sum(sec.get(s, 0) for s in RAM_SECTIONS)
    t0 = time.monotonic()
    r = subprocess.run([qemu, "-M", target.board, "-nographic", "-monitor", "none", "-serial",
                        "null", "-semihosting-config", "enable=on,target=native", "-icount",
                        "shift=0,sleep=off", "-kernel", str(d / "marv_fw_loopback.elf")],
                       capture_output=True, text=True, timeout=300)
    wall = time.monotonic() - t0
    st = parse_stats(r.stdout + r.stderr)
    if r.returncode != 0 or st.get("kind") != "end":
        raise FirmwareError(f"the loopback image of {target.name} did not end its mission "
                            f"cleanly (exit status {r.returncode}, last report "
                            f"{st.get('kind')}): {(r.stdout + r.stderr)[-500:]}")
    res: dict[str, Any] = {
        "target": target.name, "label": target.label, "mission": str(mission),
        "method": method or "the mission's", "core": core,
        "flash_bytes": flash, "ram_bytes": ram, "stack_reserved_bytes": sec.get(".stack", 0),
        "static_ram_bytes": sec.get(".data", 0) + sec.get(".bss", 0),
        "sections": sec, "loopback_exit": r.returncode, "loopback_wall_s": round(wall, 2),
        "steps": st.get("steps"), "faults": st.get("faults"),
        "node_step_insn_mean": st.get("step_ns_mean"), "node_step_insn_p50": st.get("step_ns_p50"),
        "node_step_insn_p99": st.get("step_ns_p99"), "node_step_insn_max": st.get("step_ns_max"),
        "step_in_insn_mean": st.get("step_in_ns_mean"),
        "step_node_insn_mean": st.get("step_node_ns_mean"),
        "step_out_insn_mean": st.get("step_out_ns_mean"),
        "period_insn_mean": st.get("period_ns_mean"), "stack_used_bytes": st.get("stack_bytes"),
    }
    if target.name == "qemu-m4":
        res["goals"] = FW_GOALS_BEST if method == "best" else FW_GOALS
    elif fixed and method is None:
        res["goals"] = FW_GOALS_M0_FIXED
    return res
