"""Run a shell command inside a small Linux guest that has a real SocketCAN bus (vcan0).

The host kernel of marv's machines has no CAN at all (``socket(PF_CAN, ...)`` fails with
EAFNOSUPPORT), so the tests that need a real SocketCAN stack run their command in a guest
kernel that has one. Standard library only. See docs/bus-guest.md.

The guest sees the host's whole file system at the same paths (so build/ binaries and .venv
work unchanged), runs the command as root in the caller's cwd with the caller's environment,
has ``vcan0`` up and ``lo`` up with multicast and the route 224.0.0.0/4 (LCM udpm), and gives
back the command's exit code and output (stdout and stderr merged, streamed live if asked).

Backends, probed in this order by ``backend="auto"`` (each probe is one real boot that echoes
a marker, cached per host boot id and binary/kernel version in build/guest/probes.json):

* ``uml``: Debian's user-mode Linux (``linux.uml``, kernel 6.1) with a hostfs root. On hosts
  whose XSAVE area is larger than UML 6.1 expects (AVX-512, AMX, ...) it panics at the first
  user process ("userspace - ptrace set fp regs failed, errno = 14").
* ``kvm``: qemu-system-x86_64 -enable-kvm with Debian's own kernel (fetched with
  ``apt-get download``, never installed on the host; booted uncompressed through its PVH
  entry) and an initramfs built here (static busybox + the modules for virtio-9p and CAN);
  the host root is mounted over virtio-9p. Not on hosts whose /dev/kvm is PVM (kvm_pvm,
  nested virtualization without VMX): PVM runs only PVM-enabled guest kernels.
* ``tcg``: the same guest under QEMU's emulator (no KVM): boots in ~4 s, but code runs
  ~10-30x slower than natively (Python start-up ~2 s).

API::

    available(backend="auto") -> (name or None, reason)
    run(cmd, *, cwd=None, env=None, timeout=600, backend="auto", on_output=None)
        -> GuestResult(returncode, output, backend, boot_s, total_s, timed_out)
    prepare(backend="auto") -> name     # probe, and fetch/build the kernel (idempotent)

CLI: ``python3 -m marvtools.guest [--backend auto|uml|kvm|tcg] [--timeout S] [-v] -- CMD...``
prints the command's output live and exits with its exit code; 77 (with the reason on
stderr) when no backend is available; 124 on timeout; 125 on a guest set-up failure.
Environment: MARV_GUEST_CACHE (cache dir), MARV_GUEST_MEM (512M), MARV_GUEST_SMP (2),
MARV_GUEST_9P_CACHE (loose), MARV_GUEST_KERNEL_PKG, MARV_GUEST_KEEP=1 (keep the control dir),
MARV_GUEST_KVM_PROBE=1 (probe KVM even on a PVM host), MARV_GUEST_APPEND (kernel args).
"""
from __future__ import annotations

import argparse
import atexit
import codecs
import ctypes
import fcntl
import gzip
import io
import json
import os
import re
import shlex
import shutil
import signal
import stat
import struct
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable

try:  # the project's paths; this module also works outside the repository
    from marvtools import ROOT as _ROOT
except Exception:  # pragma: no cover
    _ROOT = Path(__file__).resolve().parents[2]

BACKENDS = ("uml", "kvm", "tcg")       # the order of backend="auto"
EXIT_SKIP = 77
EXIT_TIMEOUT = 124
EXIT_SETUP = 125

UML_BINARY = "linux.uml"
UML_MODULE_ROOT = Path("/usr/lib/uml/modules")
QEMU_BINARY = "qemu-system-x86_64"
KERNEL_META_PACKAGE = "linux-image-amd64"
#: Modules the KVM guest loads (with their dependencies), if the kernel has them as modules.
KVM_MODULES = ("virtio_pci", "9pnet_virtio", "9p", "can", "can_raw", "can_dev", "vcan")
#: Loaded too when present (SocketCAN extras python-can / can-utils may use).
KVM_OPTIONAL_MODULES = ("can_bcm", "can_gw", "can_isotp", "slcan")
UML_MODULES = ("can", "can-raw", "can-dev", "vcan")   # in load order
UML_OPTIONAL_MODULES = ("can-bcm", "can-gw", "slcan")  # loaded after, where the build has them
#: Bump when the initramfs (its /init or its content) changes: the cache is keyed by it.
INITRAMFS_VERSION = 3
NINEP_OPTS = "trans=virtio,version=9p2000.L,msize=512000"
#: Cache mode of the host root in the KVM guest (MARV_GUEST_9P_CACHE overrides): "loose"
#: caches file data and metadata in the guest (fast imports, the guest is short-lived and the
#: host does not change files under it); the control folder is always cache=none.
DEFAULT_9P_CACHE = "loose"
MARK = "@@MARV-GUEST:"


class GuestError(RuntimeError):
    """A guest could not be set up or booted (not: the command failed)."""


@dataclass
class GuestResult:
    returncode: int
    output: str
    backend: str
    boot_s: float          # host start -> the guest is about to run the command
    total_s: float = 0.0   # the whole run, boot and power-off included
    timed_out: bool = False


# ---------------------------------------------------------------------------------------------
# Paths and small helpers
# ---------------------------------------------------------------------------------------------

def cache_dir() -> Path:
    """Where prepared kernels and probe results live: $MARV_GUEST_CACHE or build/guest/."""
    env = os.environ.get("MARV_GUEST_CACHE")
    return Path(env) if env else _ROOT / "build" / "guest"


def _boot_id() -> str:
    try:
        return Path("/proc/sys/kernel/random/boot_id").read_text().strip()
    except OSError:
        return "unknown"


class _Lock:
    """An exclusive flock on a file of the cache dir (concurrent test processes)."""

    def __init__(self, name: str):
        self.path = cache_dir() / name
        self.fd = -1

    def __enter__(self):
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        fcntl.flock(self.fd, fcntl.LOCK_EX)
        return self

    def __exit__(self, *exc):
        os.close(self.fd)


def _which(name: str) -> str | None:
    return shutil.which(name, path=os.environ.get("PATH", "") + ":/usr/sbin:/sbin:/usr/bin:/bin")


def _tail(text: str, lines: int = 25) -> str:
    return "\n".join(text.replace("\r", "").splitlines()[-lines:])


def _ver_key(v: str):
    return [int(p) if p.isdigit() else p for p in re.split(r"(\d+)", v)]


# ---------------------------------------------------------------------------------------------
# ELF bits (module dependencies, static busybox), cpio writer
# ---------------------------------------------------------------------------------------------

def _elf_section(data: bytes, name: bytes) -> bytes | None:
    if data[:4] != b"\x7fELF" or data[4] != 2:
        raise GuestError("not a 64-bit ELF file")
    shoff = struct.unpack_from("<Q", data, 0x28)[0]
    shentsize, shnum, shstrndx = struct.unpack_from("<HHH", data, 0x3A)

    def sh(i):
        return struct.unpack_from("<IIQQQQ", data, shoff + i * shentsize)

    stroff = sh(shstrndx)[4]
    for i in range(shnum):
        nameoff, _t, _f, _a, off, size = sh(i)
        start = stroff + nameoff
        if data[start:data.index(b"\0", start)] == name:
            return data[off:off + size]
    return None


def modinfo(data: bytes) -> dict[str, str]:
    """The .modinfo key=value pairs of a kernel module (last one wins)."""
    sec = _elf_section(data, b".modinfo") or b""
    info: dict[str, str] = {}
    for item in sec.split(b"\0"):
        if b"=" in item:
            k, v = item.split(b"=", 1)
            info[k.decode()] = v.decode(errors="replace")
    return info


def _is_static_elf(path: Path) -> bool:
    try:
        with open(path, "rb") as fh:
            head = fh.read(64)
            if head[:4] != b"\x7fELF" or head[4] != 2:
                return False
            phoff = struct.unpack_from("<Q", head, 0x20)[0]
            phentsize, phnum = struct.unpack_from("<HH", head, 0x36)
            fh.seek(phoff)
            ph = fh.read(phentsize * phnum)
    except OSError:
        return False
    return all(struct.unpack_from("<I", ph, i * phentsize)[0] != 3 for i in range(phnum))


def _read_module(path: Path) -> bytes:
    data = path.read_bytes()
    if path.name.endswith(".xz"):
        import lzma
        data = lzma.decompress(data)
    elif path.name.endswith(".gz"):
        data = gzip.decompress(data)
    elif path.name.endswith(".zst"):
        raise GuestError(f"{path.name}: zstd-compressed modules are not supported")
    return data


def _mod_name(filename: str) -> str:
    return re.sub(r"\.ko(\.(xz|gz|zst))?$", "", filename).replace("-", "_")


def resolve_modules(moddir: Path, wanted: Iterable[str], optional: Iterable[str] = ()
                    ) -> tuple[list[tuple[str, Path]], list[str]]:
    """Load order (dependencies first) of the wanted modules under moddir (lib/modules/KVER).

    Returns ([(name, path)], builtin names). A wanted module neither built in nor found is an
    error; an optional one is skipped.
    """
    builtin: set[str] = set()
    bfile = moddir / "modules.builtin"
    if bfile.exists():
        builtin = {_mod_name(Path(ln).name) for ln in bfile.read_text().split()}
    index = {}
    for p in (moddir / "kernel").rglob("*.ko*"):
        index.setdefault(_mod_name(p.name), p)
    order: list[tuple[str, Path]] = []
    seen: set[str] = set()
    found_builtin: list[str] = []

    def visit(name: str, chain: tuple[str, ...]) -> None:
        name = name.replace("-", "_")
        if name in seen:
            return
        seen.add(name)
        if name in builtin:
            found_builtin.append(name)
            return
        path = index.get(name)
        if path is None:
            raise GuestError(f"kernel module {name} not found under {moddir} "
                             f"(needed by {' <- '.join(chain) or 'marv.guest'})")
        deps = [d for d in modinfo(_read_module(path)).get("depends", "").split(",") if d]
        for d in deps:
            visit(d, chain + (name,))
        order.append((name, path))

    for m in wanted:
        visit(m, ())
    for m in optional:
        m = m.replace("-", "_")
        if m in index or m in builtin:
            visit(m, ())
    return order, found_builtin


def _cpio(entries: list[tuple[str, int, bytes, int]]) -> bytes:
    """newc cpio archive of (name, mode, data, rdev) entries."""
    out = io.BytesIO()
    ino = 1
    for name, mode, data, rdev in entries + [("TRAILER!!!", 0, b"", 0)]:
        nameb = name.encode() + b"\0"
        hdr = "070701" + "".join(f"{v:08x}" for v in (
            ino, mode, 0, 0, 2 if stat.S_ISDIR(mode) else 1, 0, len(data), 0, 0,
            os.major(rdev), os.minor(rdev), len(nameb), 0))
        out.write(hdr.encode() + nameb)
        out.write(b"\0" * (-(110 + len(nameb)) % 4))
        out.write(data)
        out.write(b"\0" * (-len(data) % 4))
        ino += 1
    return out.getvalue()


# ---------------------------------------------------------------------------------------------
# The guest side: /init of the KVM initramfs, and the per-run script (both backends)
# ---------------------------------------------------------------------------------------------

_KVM_INIT = r"""#!/bin/busybox sh
# marv KVM guest init (marvtools/guest.py): modules, host root over virtio-9p, chroot, run.
/bin/busybox --install -s /bin
export PATH=/bin
mount -t proc proc /proc
mount -t sysfs sys /sys
mount -t devtmpfs dev /dev 2>/dev/null
fail() { echo "@@MARV-GUEST:FAIL $*"; sync; poweroff -f; echo o > /proc/sysrq-trigger; sleep 5; }
for m in $(cat /modules.load); do
    insmod /lib/modules/$m.ko || fail "insmod $m"
done
ctl=; cache=loose
for a in $(cat /proc/cmdline); do
    case "$a" in marv.ctl=*) ctl=${a#marv.ctl=};; marv.cache=*) cache=${a#marv.cache=};; esac
done
[ -n "$ctl" ] || fail "no marv.ctl= on the kernel command line"
mount -t 9p -o @NINEP@,cache=$cache hostroot /newroot || fail "mount 9p hostroot"
mount -t 9p -o @NINEP@,cache=none marvctl /newroot$ctl || fail "mount 9p marvctl at $ctl"
mount -t proc proc /newroot/proc || fail "mount proc"
mount -t sysfs sys /newroot/sys
mount -t devtmpfs dev /newroot/dev || fail "mount devtmpfs"
mkdir -p /newroot/dev/pts /newroot/dev/shm
mount -t devpts -o gid=5,mode=620,ptmxmode=666 devpts /newroot/dev/pts
mount -t tmpfs -o mode=1777 shm /newroot/dev/shm
mount -t tmpfs -o mode=755 run /newroot/run 2>/dev/null
chroot /newroot /bin/sh $ctl/guest.sh
sync
echo "@@MARV-GUEST:OFF"
poweroff -f
echo o > /proc/sysrq-trigger
"""

_GUEST_SH = r"""#!/bin/sh
# marv guest run script (generated by marvtools/guest.py), run as root inside the guest
CTL=@CTL@
export PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin
fail() { echo "$*" > $CTL/setup-error; echo "@@MARV-GUEST:FAIL $*"; sync; @EPILOGUE@; exit 1; }
@PRELUDE@
command -v ip >/dev/null 2>&1 || fail "no ip command in the guest (install iproute2)"
ip link add dev vcan0 type vcan 2>$CTL/ip.err || fail "ip link add vcan0: $(cat $CTL/ip.err)"
ip link set up vcan0 || fail "ip link set up vcan0"
ip link set lo up || fail "ip link set lo up"
ip link set lo multicast on || fail "ip link set lo multicast on"
ip route add 224.0.0.0/4 dev lo 2>/dev/null || ip route replace 224.0.0.0/4 dev lo \
    || fail "ip route add 224.0.0.0/4 dev lo"
echo "@@MARV-GUEST:READY"
env -i /bin/sh $CTL/cmd.sh > $CTL/out 2>&1 < /dev/null
echo $? > $CTL/rc.tmp
mv $CTL/rc.tmp $CTL/rc
sync
echo "@@MARV-GUEST:DONE"
@EPILOGUE@
"""

_UML_PRELUDE = r"""mount -t proc proc /proc
mount -t sysfs sys /sys
mount -t devtmpfs dev /dev 2>/dev/null
mount -t tmpfs -o mode=1777 shm /dev/shm 2>/dev/null
mkdir -p /dev/pts 2>/dev/null; mount -t devpts devpts /dev/pts 2>/dev/null
load_module() {  # insmod (kmod), else finit_module(2) from Python (static busybox crashes in UML)
    if command -v insmod >/dev/null 2>&1; then insmod "$1"; else
    python3 -c 'import ctypes, os, sys
fd = os.open(sys.argv[1], os.O_RDONLY)
libc = ctypes.CDLL(None, use_errno=True)
r = libc.syscall(313, fd, b"", 0)  # finit_module
sys.exit(0 if r == 0 else "finit_module: errno %d" % ctypes.get_errno())' "$1"
    fi
}
for m in @UML_MODULES@; do
    [ -e "$m" ] || fail "missing UML module $m"
    load_module $m || fail "cannot load $m"
done"""

_UML_EPILOGUE = "poweroff -f 2>/dev/null || halt -f 2>/dev/null || echo o > /proc/sysrq-trigger"


def _cmd_script(cmd: str, cwd: str, env: dict[str, str]) -> str:
    lines = ["# the command (run with env -i: exactly these variables)"]
    for k, v in env.items():
        if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", k) and "\0" not in v:
            lines.append(f"export {k}={shlex.quote(v)}")
    mask = os.umask(0o022)
    os.umask(mask)
    lines.append(f"umask {mask:03o}")
    lines.append(f"cd {shlex.quote(cwd)} || exit {EXIT_SETUP}")
    lines.append(f"exec /bin/sh -c {shlex.quote(cmd)}")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------------------------
# UML backend
# ---------------------------------------------------------------------------------------------

def _uml_modules() -> list[str]:
    """Paths of can, can-raw, can-dev, vcan of the installed user-mode-linux."""
    if not UML_MODULE_ROOT.is_dir():
        return []
    vers = sorted((d for d in UML_MODULE_ROOT.iterdir() if d.is_dir()),
                  key=lambda d: _ver_key(d.name))
    if not vers:
        return []
    kdir = vers[-1] / "kernel"
    paths = []
    for m in UML_MODULES:
        hits = sorted(kdir.rglob(f"{m}.ko"))
        if not hits:
            return []
        paths.append(str(hits[0]))
    for m in UML_OPTIONAL_MODULES:
        hits = sorted(kdir.rglob(f"{m}.ko"))
        if hits:
            paths.append(str(hits[0]))
    return paths


def _static_busybox() -> str | None:
    for p in ("/bin/busybox", "/usr/bin/busybox", "/usr/lib/initramfs-tools/bin/busybox"):
        if _is_static_elf(Path(p)):
            return p
    return None


def _uml_argv(init: str) -> list[str]:
    return [UML_BINARY, "mem=384M", "root=/dev/root", "rootfstype=hostfs", "rootflags=/", "rw",
            f"init={init}", "con=null", "con0=fd:0,fd:1", "quiet"]


# ---------------------------------------------------------------------------------------------
# Probes (a real boot, cached per host boot id and backend binary/kernel)
# ---------------------------------------------------------------------------------------------

def _probe_cached(key: str, probe: Callable[[], tuple[bool, str]]) -> tuple[bool, str]:
    pfile = cache_dir() / "probes.json"

    def load() -> dict:
        try:
            return json.loads(pfile.read_text())
        except (OSError, ValueError):
            return {}

    cached = load()
    if key in cached:
        return tuple(cached[key])
    with _Lock("probes.lock"):
        cached = load()
        if key in cached:
            return tuple(cached[key])
        ok, reason = probe()
        boot = _boot_id()
        cached = {k: v for k, v in cached.items() if k.startswith(boot + "|")}
        cached[key] = [ok, reason]
        pfile.parent.mkdir(parents=True, exist_ok=True)
        tmp = pfile.with_name(f"probes.{os.getpid()}.tmp")
        tmp.write_text(json.dumps(cached, indent=1) + "\n")
        tmp.replace(pfile)
    return ok, reason


def _file_id(path: str) -> str:
    st = os.stat(path)
    return f"{path}:{st.st_mtime_ns}:{st.st_size}"


def _probe_boot(name: str) -> tuple[bool, str]:
    """Boot the backend once with a command that echoes a marker."""
    marker = "MARV-GUEST-PROBE-OK"
    abort = r"KVM internal error|emulation failure|Kernel panic|ptrace set fp regs failed"
    try:
        res, console, error = _session(name, f"echo {marker}", cwd="/", env={}, timeout=40,
                                       abort_re=abort)
    except GuestError as exc:
        return False, f"{name}: {exc}"
    if res is not None and marker in res.output and res.returncode == 0:
        return True, f"{name}: boots in {res.boot_s:.1f} s"
    m = re.search(r"ptrace set fp regs failed, errno = (\d+)", console)
    if m:
        return False, (f"{name}: panics on this host (ptrace set fp regs failed, errno "
                       f"{m.group(1)}: the host's XSAVE area is larger than UML 6.1 expects)")
    if name == "kvm" and re.search(r"KVM internal error|emulation failure", console):
        why = "KVM internal error (emulation failure) while booting Debian's kernel"
        if Path("/sys/module/kvm_pvm").exists():
            why += ("; /dev/kvm is kvm_pvm (PVM nested virtualization), which runs only "
                    "PVM-enabled guest kernels")
        return False, f"{name}: {why}"
    if res is not None and res.timed_out:
        return False, f"{name}: probe boot did not finish in 40 s: {_tail(console, 1)}"
    return False, f"{name}: probe boot failed: {error or _tail(console, 2)}"


UML_XSTATE_SRC = Path(__file__).with_name("uml_xstate.c")
_uml_preload: str | None = None      # LD_PRELOAD for linux.uml, once a probe found it needed


def _uml_xstate_shim() -> tuple[str | None, str]:
    """Build (once, cached by source hash) the XSAVE-size shim for linux.uml: (path, why)."""
    import hashlib
    try:
        src = UML_XSTATE_SRC.read_bytes()
    except OSError as exc:
        return None, f"cannot read {UML_XSTATE_SRC}: {exc.strerror}"
    out = cache_dir() / f"uml_xstate-{hashlib.sha256(src).hexdigest()[:12]}.so"
    if out.exists():
        return str(out), "cached"
    cc = _which("cc") or _which("gcc")
    if not cc:
        return None, "no C compiler (cc) to build the XSAVE shim (Debian package gcc)"
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f"{out.stem}.{os.getpid()}.tmp.so")
    try:
        r = subprocess.run([cc, "-std=gnu99", "-O2", "-shared", "-fPIC", "-Wall", "-Wextra",
                            "-Werror", "-o", str(tmp), str(UML_XSTATE_SRC), "-ldl"],
                           capture_output=True, text=True, stdin=subprocess.DEVNULL,
                           timeout=120)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return None, f"building the XSAVE shim failed: {exc}"
    if r.returncode != 0:
        return None, f"building the XSAVE shim failed: {_tail(r.stderr, 3)}"
    tmp.replace(out)
    return str(out), "built"


def _uml_available() -> tuple[bool, str]:
    """Probe linux.uml; where it panics on the host's XSAVE size, probe it with the shim."""
    global _uml_preload
    mode = "uml"
    path = _which(UML_BINARY)
    if not path:
        return False, f"{mode}: {UML_BINARY} not found (Debian package user-mode-linux)"
    if not _uml_modules():
        return False, f"{mode}: no CAN modules under {UML_MODULE_ROOT}"
    if not _which("ip"):
        return False, f"{mode}: no ip command (Debian package iproute2)"
    if os.environ.get("MARV_GUEST_UML_SHIM", "auto") != "always":
        _uml_preload = None
        key = f"{_boot_id()}|{mode}|{_file_id(path)}|{INITRAMFS_VERSION}"
        ok, why = _probe_cached(key, lambda: _probe_boot(mode))
        if ok or "ptrace set fp regs failed" not in why or \
                os.environ.get("MARV_GUEST_UML_SHIM") == "never":
            return ok, why
        plain = why
    else:
        plain = f"{mode}: plain boot not tried (MARV_GUEST_UML_SHIM=always)"
    shim, built = _uml_xstate_shim()
    if shim is None:
        return False, f"{plain}; {mode}+xstate-shim: {built}"
    key = f"{_boot_id()}|{mode}+xstate|{_file_id(path)}|{_file_id(shim)}|{INITRAMFS_VERSION}"
    _uml_preload = shim
    ok, why = _probe_cached(key, lambda: _probe_boot(mode))
    if not ok:
        _uml_preload = None
        return False, f"{plain}; with the XSAVE shim: {why}"
    return True, f"{why} with the XSAVE shim {Path(shim).name} ({plain.split(': ', 1)[-1]})"


# ---------------------------------------------------------------------------------------------
# QEMU backends (kvm, tcg): kernel + initramfs preparation
# ---------------------------------------------------------------------------------------------

@dataclass
class QemuKernel:
    version: str
    vmlinux: Path        # the uncompressed kernel: booted through its PVH entry point
    initramfs: Path
    modules: list[str]


def _kvm_dir() -> Path:
    return cache_dir() / "kernel"


def _prepared_kernel(version: str | None = None) -> QemuKernel | None:
    """A ready kernel (the newest, or the given version) whose stamp is current."""
    root = _kvm_dir()
    if not root.is_dir():
        return None
    dirs = [d for d in root.iterdir() if d.is_dir() and (version is None or d.name == version)]
    for d in sorted(dirs, key=lambda d: _ver_key(d.name), reverse=True):
        try:
            stamp = json.loads((d / "stamp.json").read_text())
        except (OSError, ValueError):
            continue
        if stamp.get("initramfs_version") != INITRAMFS_VERSION:
            continue
        vm, ird = d / "vmlinux", d / "initramfs.img"
        if vm.exists() and ird.exists():
            return QemuKernel(d.name, vm, ird, stamp.get("modules", []))
    return None


def _apt(args: list[str], cwd: Path | None = None) -> subprocess.CompletedProcess:
    try:
        return subprocess.run(args, cwd=cwd, capture_output=True, text=True,
                              stdin=subprocess.DEVNULL, timeout=600)
    except FileNotFoundError:
        raise GuestError(f"{args[0]} not found: the qemu backends fetch Debian's kernel with "
                         "apt-get (a Debian host)") from None


def _kernel_package() -> str:
    """linux-image-6.1.0-N-amd64, the package linux-image-amd64 depends on."""
    name = os.environ.get("MARV_GUEST_KERNEL_PKG")
    if name:
        return name
    p = None
    for attempt in (0, 1):
        p = _apt(["apt-cache", "depends", KERNEL_META_PACKAGE])
        m = re.search(r"Depends:\s*(linux-image-\S+)", p.stdout)
        if m:
            return m.group(1)
        if attempt == 0 and os.geteuid() == 0:
            _apt(["apt-get", "update"])
    raise GuestError(f"cannot resolve {KERNEL_META_PACKAGE} with apt-cache (run apt-get update "
                     f"as root): {p.stderr.strip()[-300:] if p else ''}")


def _download_deb(package: str, into: Path) -> Path:
    into.mkdir(parents=True, exist_ok=True)
    have = sorted(into.glob(f"{package}_*.deb"))
    if have:
        return have[-1]
    p = _apt(["apt-get", "download", "-o", "APT::Sandbox::User=root", package], cwd=into)
    have = sorted(into.glob(f"{package}_*.deb"))
    if p.returncode != 0 or not have:
        raise GuestError(f"apt-get download {package} failed: {p.stderr.strip()[-400:]}")
    return have[-1]


def _extract(deb: Path, into: Path) -> None:
    p = subprocess.run(["dpkg-deb", "-x", str(deb), str(into)], capture_output=True, text=True)
    if p.returncode != 0:
        raise GuestError(f"dpkg-deb -x {deb.name} failed: {p.stderr.strip()}")


def _busybox_for_initramfs(work: Path) -> tuple[Path, str]:
    bb = _static_busybox()
    if bb:
        return Path(bb), bb
    deb = _download_deb("busybox-static", cache_dir() / "debs")
    _extract(deb, work / "bb")
    for cand in (work / "bb/bin/busybox", work / "bb/usr/bin/busybox"):
        if _is_static_elf(cand):
            return cand, str(deb)
    raise GuestError("no static busybox (install busybox-static)")


def vmlinux_from_bzimage(data: bytes) -> bytes:
    """The ELF kernel inside a bzImage (xz or gzip payload; like scripts/extract-vmlinux)."""
    import lzma
    import zlib
    for magic, kind in ((b"\xfd7zXZ\x00", "xz"), (b"\x1f\x8b\x08", "gz")):
        start = data.find(magic)
        while start >= 0:
            try:
                if kind == "xz":
                    out = lzma.LZMADecompressor(format=lzma.FORMAT_XZ).decompress(data[start:])
                else:
                    out = zlib.decompressobj(16 + zlib.MAX_WBITS).decompress(data[start:])
                if out[:4] == b"\x7fELF":
                    return out
            except (lzma.LZMAError, zlib.error):
                pass
            start = data.find(magic, start + 1)
    raise GuestError("no xz/gzip-compressed ELF kernel found in the bzImage")


def prepare_kernel(verbose: bool = False) -> QemuKernel:
    """Fetch Debian's kernel and build the initramfs, once per kernel version (idempotent).

    The fast path (already prepared) only reads a stamp file.
    """
    ready = _prepared_kernel()
    if ready:
        return ready
    with _Lock("kernel.lock"):
        ready = _prepared_kernel()
        if ready:
            return ready
        t0 = time.monotonic()
        pkg = _kernel_package()
        kver = pkg[len("linux-image-"):]
        if verbose:
            print(f"[guest] preparing kernel {kver} (apt-get download {pkg}) ...", file=sys.stderr)
        deb = _download_deb(pkg, cache_dir() / "debs")
        dest = _kvm_dir() / kver
        cache_dir().mkdir(parents=True, exist_ok=True)
        work = Path(tempfile.mkdtemp(prefix="extract-", dir=cache_dir()))
        try:
            _extract(deb, work / "k")
            vmlinuz = work / "k" / "boot" / f"vmlinuz-{kver}"
            moddir = next((d for d in (work / "k/lib/modules" / kver,
                                       work / "k/usr/lib/modules" / kver) if d.is_dir()), None)
            if not vmlinuz.exists() or moddir is None:
                raise GuestError(f"{deb.name}: no boot/vmlinuz-{kver} or lib/modules/{kver}")
            order, builtin = resolve_modules(moddir, KVM_MODULES, KVM_OPTIONAL_MODULES)
            bb_path, bb_src = _busybox_for_initramfs(work)
            init = _KVM_INIT.replace("@NINEP@", NINEP_OPTS)
            entries: list[tuple[str, int, bytes, int]] = []
            for d in ("bin", "dev", "proc", "sys", "newroot", "lib", "lib/modules", "tmp"):
                entries.append((d, stat.S_IFDIR | 0o755, b"", 0))
            entries.append(("dev/console", stat.S_IFCHR | 0o600, b"", os.makedev(5, 1)))
            entries.append(("dev/null", stat.S_IFCHR | 0o666, b"", os.makedev(1, 3)))
            entries.append(("bin/busybox", stat.S_IFREG | 0o755, bb_path.read_bytes(), 0))
            entries.append(("bin/sh", stat.S_IFLNK | 0o777, b"busybox", 0))
            entries.append(("init", stat.S_IFREG | 0o755, init.encode(), 0))
            for name, path in order:
                entries.append((f"lib/modules/{name}.ko", stat.S_IFREG | 0o644,
                                _read_module(path), 0))
            entries.append(("modules.load", stat.S_IFREG | 0o644,
                            ("\n".join(n for n, _ in order) + "\n").encode(), 0))
            dest.mkdir(parents=True, exist_ok=True)
            (dest / "initramfs.img.tmp").write_bytes(gzip.compress(_cpio(entries), 6))
            (dest / "initramfs.img.tmp").replace(dest / "initramfs.img")
            (dest / "vmlinux.tmp").write_bytes(vmlinux_from_bzimage(vmlinuz.read_bytes()))
            (dest / "vmlinux.tmp").replace(dest / "vmlinux")
            cfg = work / "k" / "boot" / f"config-{kver}"
            if cfg.exists():
                shutil.copyfile(cfg, dest / "config")
            stamp = {"kernel_package": pkg, "deb": deb.name,
                     "initramfs_version": INITRAMFS_VERSION, "busybox": bb_src,
                     "modules": [n for n, _ in order], "builtin": builtin,
                     "prepared_s": round(time.monotonic() - t0, 2)}
            (dest / "stamp.json").write_text(json.dumps(stamp, indent=1) + "\n")
        finally:
            shutil.rmtree(work, ignore_errors=True)
        if verbose:
            print(f"[guest] prepared kernel {kver} in {time.monotonic() - t0:.1f} s",
                  file=sys.stderr)
        ready = _prepared_kernel(kver)
        if ready is None:
            raise GuestError(f"kernel {kver} prepared but not usable (see {dest})")
        return ready


def _pvm_host() -> bool:
    """/dev/kvm is provided by kvm_pvm (PVM: KVM without VMX, used for nested guests)."""
    return Path("/sys/module/kvm_pvm").exists() and not Path("/sys/module/kvm_intel").exists() \
        and not Path("/sys/module/kvm_amd").exists()


def _qemu_available(name: str) -> tuple[bool, str]:
    qemu = _which(QEMU_BINARY)
    if name == "kvm":
        if not os.path.exists("/dev/kvm"):
            return False, "kvm: /dev/kvm missing"
        try:
            fd = os.open("/dev/kvm", os.O_RDWR | os.O_CLOEXEC)
        except OSError as exc:
            return False, f"kvm: cannot open /dev/kvm ({exc.strerror})"
        try:
            api = fcntl.ioctl(fd, 0xAE00)      # KVM_GET_API_VERSION
        except OSError as exc:
            return False, f"kvm: /dev/kvm does not answer ({exc.strerror})"
        finally:
            os.close(fd)
        if api != 12:
            return False, f"kvm: unexpected KVM API version {api}"
    if not qemu:
        return False, f"{name}: {QEMU_BINARY} not found (Debian package qemu-system-x86)"
    if name == "kvm" and _pvm_host() and not os.environ.get("MARV_GUEST_KVM_PROBE"):
        # PVM runs only PVM-enabled guest kernels; Debian's stops with "KVM internal error"
        # (measured: a ~25 s probe). MARV_GUEST_KVM_PROBE=1 boots it anyway.
        return False, ("kvm: /dev/kvm is kvm_pvm (PVM nested virtualization), which runs only "
                       "PVM-enabled guest kernels; Debian's kernel stops with 'KVM internal "
                       "error' (emulation failure)")
    if not _prepared_kernel() and not (_which("apt-get") and _which("dpkg-deb")):
        return False, f"{name}: no prepared kernel and no apt-get/dpkg-deb to fetch one"
    try:
        kernel = prepare_kernel()
    except GuestError as exc:
        return False, f"{name}: {exc}"
    key = (f"{_boot_id()}|{name}|{_file_id(qemu)}|{kernel.version}|{INITRAMFS_VERSION}")
    return _probe_cached(key, lambda: _probe_boot(name))


# ---------------------------------------------------------------------------------------------
# Public API
# ---------------------------------------------------------------------------------------------

def available(backend: str = "auto") -> tuple[str | None, str]:
    """(the backend run() would use, or None; a human reason naming every backend tried).

    The first call per host boot may take a while: it boots each backend once (cached in
    build/guest/probes.json) and, for the qemu backends, fetches and prepares the kernel.
    """
    names = BACKENDS if backend == "auto" else (backend,)
    reasons = []
    for name in names:
        if name == "uml":
            ok, why = _uml_available()
        elif name in ("kvm", "tcg"):
            ok, why = _qemu_available(name)
        else:
            raise GuestError(f"unknown backend {name!r} (auto, "
                             f"{', '.join(BACKENDS)})")
        reasons.append(why)
        if ok:
            return name, "; ".join(reasons)
    return None, "; ".join(reasons)


def prepare(backend: str = "auto") -> str:
    """Make a backend ready (probe it; qemu: kernel + initramfs); returns its name."""
    name, why = available(backend)
    if name is None:
        raise GuestError(f"no guest backend: {why}")
    return name


_live: set[int] = set()
_live_lock = threading.Lock()


def _kill_group(pid: int) -> None:
    try:
        os.killpg(pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass


def _kill_all_live() -> None:  # atexit: never leave a guest behind
    with _live_lock:
        for pid in list(_live):
            _kill_group(pid)


atexit.register(_kill_all_live)


def _child_setup() -> None:
    """In the child before exec: die with the parent (PR_SET_PDEATHSIG)."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL, 0, 0, 0)
    except Exception:
        pass


def run(cmd: str, *, cwd: str | None = None, env: dict | None = None, timeout: float = 600,
        backend: str = "auto", on_output: Callable[[str], None] | None = None,
        verbose: bool = False) -> GuestResult:
    """Run `cmd` with /bin/sh -c inside a guest with vcan0; see the module doc.

    cwd: the caller's cwd by default (the same path in the guest). env: like subprocess.run's
    (default: the caller's os.environ; a dict replaces it). timeout: boot + command, seconds;
    on expiry the guest is killed and returncode is 124 (timed_out=True). on_output: called
    with each piece of the command's output as it comes. verbose: the guest console (kernel
    messages) on stderr. Raises GuestError when no backend is available or the guest cannot
    be set up.
    """
    name, why = available(backend)
    if name is None:
        raise GuestError(f"no guest backend available: {why}")
    cwd = os.path.abspath(cwd or os.getcwd())
    if not os.path.isdir(cwd):
        raise GuestError(f"cwd {cwd} is not a directory")
    res, _console, error = _session(name, cmd, cwd, dict(os.environ if env is None else env),
                                    timeout, on_output, verbose)
    if error:
        raise GuestError(error)
    return res


def _session(name: str, cmd: str, cwd: str, env: dict, timeout: float,
             on_output: Callable[[str], None] | None = None, verbose: bool = False,
             abort_re: str | None = None) -> tuple[GuestResult | None, str, str | None]:
    """One boot of backend `name` running cmd: (result or None, console text, error or None)."""
    t0 = time.monotonic()
    kernel = prepare_kernel(verbose) if name in ("kvm", "tcg") else None
    ctl = Path(tempfile.mkdtemp(prefix="marv-guest-"))
    proc = None
    try:
        (ctl / "cmd.sh").write_text(_cmd_script(cmd, cwd, env))
        (ctl / "out").write_bytes(b"")
        if kernel is not None:
            prelude, epilogue = ":", ":"
        else:
            prelude = _UML_PRELUDE.replace("@UML_MODULES@", " ".join(_uml_modules()))
            epilogue = _UML_EPILOGUE
        script = (_GUEST_SH.replace("@CTL@", shlex.quote(str(ctl)))
                  .replace("@PRELUDE@", prelude).replace("@EPILOGUE@", epilogue))
        (ctl / "guest.sh").write_text(script)
        (ctl / "guest.sh").chmod(0o755)

        if kernel is not None:
            cache = os.environ.get("MARV_GUEST_9P_CACHE", DEFAULT_9P_CACHE)
            smp = os.environ.get("MARV_GUEST_SMP", "2")
            mem = os.environ.get("MARV_GUEST_MEM", "512M")
            accel = (["-enable-kvm", "-cpu", "host"] if name == "kvm"
                     else ["-accel", "tcg,thread=multi", "-cpu", "max"])
            argv = [QEMU_BINARY, *accel, "-smp", smp, "-m", mem,
                    "-nographic", "-nodefaults", "-no-user-config", "-no-reboot",
                    "-serial", "stdio", "-monitor", "none", "-net", "none",
                    "-kernel", str(kernel.vmlinux), "-initrd", str(kernel.initramfs),
                    "-append", f"console=ttyS0 quiet loglevel=0 panic=-1 mitigations=off "
                               f"rdinit=/init marv.ctl={ctl} marv.cache={cache} "
                               + os.environ.get("MARV_GUEST_APPEND", ""),
                    "-virtfs", "local,path=/,mount_tag=hostroot,security_model=passthrough,"
                               "multidevs=remap,id=hostroot",
                    "-virtfs", f"local,path={ctl},mount_tag=marvctl,security_model=passthrough,"
                               "id=marvctl"]
        else:
            argv = _uml_argv(str(ctl / "guest.sh"))
        console: list[str] = []
        ready_at: list[float] = []
        aborted: list[str] = []
        done = threading.Event()
        abort_pat = re.compile(abort_re.encode()) if abort_re else None

        try:
            penv = None
            if kernel is None and _uml_preload:
                penv = dict(os.environ)
                penv["LD_PRELOAD"] = " ".join(x for x in (_uml_preload,
                                                          penv.get("LD_PRELOAD")) if x)
            proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                    stderr=subprocess.STDOUT, cwd=str(ctl),
                                    start_new_session=True, env=penv,
                                    preexec_fn=_child_setup)
        except OSError as exc:
            return None, "", f"{name}: cannot start {argv[0]}: {exc.strerror}"
        with _live_lock:
            _live.add(proc.pid)

        def read_console() -> None:
            tail = b""
            fd = proc.stdout.fileno()
            while True:
                try:
                    chunk = os.read(fd, 65536)
                except OSError:
                    break
                if not chunk:
                    break
                console.append(chunk.decode(errors="replace"))
                if verbose:
                    sys.stderr.write(console[-1])
                    sys.stderr.flush()
                tail = (tail + chunk)[-8192:]
                if not ready_at and (MARK + "READY").encode() in tail:
                    ready_at.append(time.monotonic())
                if abort_pat and not aborted and abort_pat.search(tail):
                    aborted.append("abort")
                    done.set()
            done.set()

        reader = threading.Thread(target=read_console, daemon=True)
        reader.start()

        out_parts: list[str] = []
        dec = codecs.getincrementaldecoder("utf-8")(errors="replace")
        out_fd = os.open(ctl / "out", os.O_RDONLY)
        rc_path = ctl / "rc"
        deadline = t0 + timeout
        rc_seen = None
        timed_out = False

        def emit(text: str) -> None:
            if text:
                out_parts.append(text)
                if on_output:
                    on_output(text)

        def pump(final: bool = False) -> None:
            while True:
                data = os.read(out_fd, 1 << 16)
                if not data:
                    break
                emit(dec.decode(data))
            if final:
                emit(dec.decode(b"", final=True))

        try:
            while proc.poll() is None and not aborted:
                pump()
                now = time.monotonic()
                if rc_seen is None and rc_path.exists():
                    rc_seen = now
                if rc_seen is not None and now - rc_seen > 30:
                    break          # the command is done but the guest does not power off
                if now > deadline:
                    timed_out = True
                    break
                done.wait(0.02)
        finally:
            if proc.poll() is None:
                _kill_group(proc.pid)
            proc.wait()
            _kill_group(proc.pid)   # UML's helper processes share the process group
            with _live_lock:
                _live.discard(proc.pid)
            reader.join(5)
            proc.stdout.close()
            pump(final=True)
            os.close(out_fd)
        total = time.monotonic() - t0
        boot_s = (ready_at[0] - t0) if ready_at else total
        output = "".join(out_parts)
        cons = "".join(console)
        if timed_out:
            return GuestResult(EXIT_TIMEOUT, output, name, boot_s, total, True), cons, None
        if (ctl / "setup-error").exists():
            return None, cons, (f"{name}: guest set-up failed: "
                                f"{(ctl / 'setup-error').read_text().strip()}")
        try:
            rc = int(rc_path.read_text().strip())
        except (OSError, ValueError):
            m = re.search(re.escape(MARK) + r"FAIL (.*)", cons)
            what = m.group(1).strip() if m else "the guest gave no exit code"
            return None, cons, (f"{name}: {what} ({argv[0]} exit {proc.returncode}); "
                                f"console:\n{_tail(cons)}")
        return GuestResult(rc, output, name, boot_s, total), cons, None
    finally:
        if proc is not None and proc.poll() is None:
            _kill_group(proc.pid)
        if not os.environ.get("MARV_GUEST_KEEP"):
            shutil.rmtree(ctl, ignore_errors=True)


# ---------------------------------------------------------------------------------------------
# CLI
# ---------------------------------------------------------------------------------------------

def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python3 -m marvtools.guest",
        description="Run a shell command in a Linux guest with a real vcan0 (SocketCAN), the "
                    "host's file system at the same paths, and lo multicast for LCM.")
    ap.add_argument("--backend", default="auto",
                    choices=("auto",) + BACKENDS)
    ap.add_argument("--timeout", type=float, default=600, help="seconds, boot included")
    ap.add_argument("--cwd", default=None, help="directory to run in (default: the current)")
    ap.add_argument("--verbose", "-v", action="store_true",
                    help="show the guest console on stderr, and the boot time")
    ap.add_argument("--status", action="store_true", help="print the backend and why; exit "
                    "0 if one is available, else 77 (prepares and probes like a first run)")
    ap.add_argument("cmd", nargs="*", help="the command (one argument: a shell string; "
                    "several: quoted and joined)")
    args = ap.parse_args(argv)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(128 + signal.SIGTERM))
    try:
        if args.status:
            name, why = available(args.backend)
            print(f"{name or 'none'}: {why}")
            return 0 if name else EXIT_SKIP
        if not args.cmd:
            ap.error("no command (put it after --)")
        cmd = args.cmd[0] if len(args.cmd) == 1 else shlex.join(args.cmd)
        name, why = available(args.backend)
        if name is None:
            print(f"SKIP: no guest with SocketCAN here: {why}", file=sys.stderr)
            return EXIT_SKIP

        def emit(text: str) -> None:
            sys.stdout.write(text)
            sys.stdout.flush()

        res = run(cmd, cwd=args.cwd, timeout=args.timeout, backend=name, on_output=emit,
                  verbose=args.verbose)
        if args.verbose:
            print(f"[guest] {res.backend}: boot {res.boot_s:.2f} s, total {res.total_s:.2f} s, "
                  f"exit {res.returncode}", file=sys.stderr)
        if res.timed_out:
            print(f"marv.guest: timed out after {args.timeout:g} s (guest killed)",
                  file=sys.stderr)
        return res.returncode
    except GuestError as exc:
        print(f"marv.guest: error: {exc}", file=sys.stderr)
        return EXIT_SETUP
    except KeyboardInterrupt:
        print("marv.guest: interrupted (guest killed)", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
