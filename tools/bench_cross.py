#!/usr/bin/env python3
"""Budgets of the marv controller core on Cortex-M (docs/microcontroller.md).

For each core (Cortex-M4F hard float, Cortex-M0+ soft float) this

  1. records the paper scenario on the host and builds + runs the replay image under qemu
     (tests/cross/run_replay.sh, the same pipeline as ctest cross.*_replay), unless
     --no-build reuses an earlier work directory;
  2. reads the link map: flash (.text + .rodata + .data image) and static RAM (.data + .bss)
     of the objects from libmarv_core.a, and separately of the C/math/compiler runtime
     (libm, libc_nano, libgcc) that the image links, most of it for the core;
  3. computes the worst-case stack of marv_controller_step() / marv_controller_init() from the
     compiler's -fcallgraph-info=su (.ci: frame sizes and call edges of our objects), completed
     with the call edges and prologues of the linked image (arm-none-eabi-objdump -d) for the
     library functions and the compiler's run-time calls that the .ci files do not describe;
  4. checks that no allocator is linked (heap 0) and lists what the core needs from libraries;
  5. takes the instructions per control step measured under qemu -icount (the port's clock, a
     free-running counter), and with --profile counts, instruction by instruction (qemu -d exec,
     one instruction per block), where the instructions of a step go.

Standalone: `python3 tools/bench_cross.py [--json]`; from Python: `measure()` returns a dict.
Exit status 0 when the measurements were taken (whether or not the goals are met), 1 when a
replay failed or a tool is missing.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

GOALS = {
    "core_flash_bytes": 24 * 1024,
    "core_static_ram_bytes": 2 * 1024,
    "stack_bytes": 1024,
    "insn_per_step_m4f": 10000,
}

CPUS = {
    "cortex-m4": {"label": "Cortex-M4F (hard float, FPv4-SP)", "machine": "mps2-an386"},
    "cortex-m0plus": {"label": "Cortex-M0+ (soft float)", "machine": "microbit"},
}

# newlib's fdlibm sinf/cosf reduce arguments beyond 2^7 * pi/2 (~201 rad) with
# __kernel_rem_pio2f (a 416-byte frame); the core only passes wrapped angles and path
# parameters, so the bound is also given without that path.
SMALL_ARGUMENT_EXCLUDES = ("__kernel_rem_pio2f",)

ALLOCATOR_SYMBOLS = ("malloc", "free", "calloc", "realloc", "_malloc_r", "_free_r",
                     "_calloc_r", "_realloc_r", "_sbrk", "_sbrk_r", "sbrk")


class BenchError(RuntimeError):
    pass


# --------------------------------------------------------------------------------------------
# tools


def _tool(name: str) -> str:
    path = shutil.which(name)
    if path is None:
        raise BenchError(f"{name} not found (Debian: gcc-arm-none-eabi, qemu-system-arm)")
    return path


def _run(cmd, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, check=False, text=True, capture_output=True, **kw)


# --------------------------------------------------------------------------------------------
# recorder and pipeline


def find_recorder(explicit: str | None, work: Path) -> Path:
    """The host recorder: given, found in a build tree, or compiled here with cc."""
    if explicit:
        p = Path(explicit)
        if not p.is_file():
            raise BenchError(f"recorder {p} does not exist")
        return p
    candidates = sorted(REPO.glob("build/*/tests/cross/marv_replay_record"),
                        key=lambda p: p.stat().st_mtime, reverse=True)
    newest_src = max(f.stat().st_mtime for f in
                     list((REPO / "firmware" / "src").glob("*.c")) +
                     list((REPO / "firmware" / "include" / "marv").glob("*.h")) +
                     [REPO / "tests" / "cross" / "record_main.c"])
    for c in candidates:
        if c.stat().st_mtime >= newest_src:
            return c
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        raise BenchError("no host C compiler to build the recorder")
    out = work / "marv_replay_record"
    srcs = [str(REPO / "tests" / "cross" / "record_main.c")] + \
        sorted(str(p) for p in (REPO / "firmware" / "src").glob("*.c"))
    cmd = [cc, "-std=c99", "-O2", "-D_DEFAULT_SOURCE",
           f"-I{REPO / 'firmware' / 'include'}",
           f"-I{REPO / 'firmware' / 'port' / 'cortex-m' / 'include'}",
           *srcs, "-lm", "-o", str(out)]
    r = _run(cmd)
    if r.returncode != 0:
        raise BenchError("building the recorder failed:\n" + r.stderr)
    return out


def run_pipeline(cpu: str, work: Path, recorder: Path,
                 build_type: str = "RelWithDebInfo") -> tuple[int, str]:
    """tests/cross/run_replay.sh for one core; returns (exit status, its output)."""
    cmd = ["bash", str(REPO / "tests" / "cross" / "run_replay.sh"), "--cpu", cpu,
           "--recorder", str(recorder), "--source", str(REPO), "--work", str(work),
           "--cmake", shutil.which("cmake") or "cmake", "--build-type", build_type]
    if shutil.which("ninja"):
        cmd += ["--generator", "Ninja"]
    r = _run(cmd)
    return r.returncode, r.stdout + r.stderr


def parse_bench_lines(text: str) -> dict:
    out: dict = {}
    for line in text.splitlines():
        if line.startswith("BENCH "):
            for item in line.split()[1:]:
                k, _, v = item.partition("=")
                try:
                    out[k] = int(v)
                except ValueError:
                    try:
                        out[k] = float(v)
                    except ValueError:
                        out[k] = v
    m = re.search(r"^(PASS|FAIL): .*$", text, re.M)
    if m:
        out["verdict_line"] = m.group(0)
    return out


# --------------------------------------------------------------------------------------------
# link map

_MAP_ONE = re.compile(r"^ (\S+)\s+0x([0-9a-fA-F]+)\s+0x([0-9a-fA-F]+)\s+(\S.*)$")
_MAP_NAME = re.compile(r"^ (\S+)$")
_MAP_REST = re.compile(r"^\s+0x([0-9a-fA-F]+)\s+0x([0-9a-fA-F]+)\s+(\S.*)$")


def parse_map(path: Path) -> list[dict]:
    """Input sections of the link: name, address, size, object (discarded ones excluded)."""
    entries = []
    started = False
    pending = None
    with open(path, encoding="utf-8", errors="replace") as f:
        for raw in f:
            line = raw.rstrip("\n")
            if not started:
                started = line.startswith("Linker script and memory map")
                continue
            if line.startswith("Cross Reference Table"):
                break
            if pending is not None:
                m = _MAP_REST.match(line)
                pending_name, pending = pending, None
                if m:
                    entries.append({"section": pending_name, "addr": int(m.group(1), 16),
                                    "size": int(m.group(2), 16), "object": m.group(3).strip()})
                    continue
            m = _MAP_ONE.match(line)
            if m and not m.group(1).startswith("*"):
                entries.append({"section": m.group(1), "addr": int(m.group(2), 16),
                                "size": int(m.group(3), 16), "object": m.group(4).strip()})
                continue
            m = _MAP_NAME.match(line)
            if m and m.group(1).startswith(".") or (m and m.group(1) == "COMMON"):
                pending = m.group(1)
    return [e for e in entries if e["size"] > 0]


def _kind(section: str) -> str | None:
    if section.startswith((".text", ".glue", ".vfp11", ".v4_bx", ".isr_vector")):
        return "text"
    if section.startswith((".rodata", ".ARM.exidx", ".ARM.extab")):
        return "rodata"
    if section.startswith(".data"):
        return "data"
    if section.startswith(".bss") or section == "COMMON":
        return "bss"
    return None


def _group(obj: str) -> str:
    if "libmarv_core.a(" in obj:
        return "core"
    base = os.path.basename(obj.split("(")[0])
    if base.startswith("libm"):
        return "libm"
    if base.startswith(("libc", "libg_nano", "libg.a", "libnosys")):
        return "libc"  # newlib (nano); -g builds link libg_nano, the same C library
    if base.startswith("libgcc"):
        return "libgcc"
    if "marv_replay.dir" in obj and ("replay_data" in obj or "replay_empty" in obj
                                     or not obj.endswith(
                                         ("startup.c.obj", "port.c.obj", "semihost.c.obj",
                                          "can_emu.c.obj", "replay_main.c.obj"))):
        return "replay_data"
    return "port"


def size_budget(entries: list[dict]) -> dict:
    groups: dict = {}
    per_object: dict = {}
    for e in entries:
        k = _kind(e["section"])
        if k is None:
            continue
        g = _group(e["object"])
        d = groups.setdefault(g, {"text": 0, "rodata": 0, "data": 0, "bss": 0})
        d[k] += e["size"]
        if g in ("core", "libm", "libgcc", "libc"):
            name = e["object"].split("(")[-1].rstrip(")") if "(" in e["object"] else e["object"]
            o = per_object.setdefault(f"{g}:{name}", {"text": 0, "rodata": 0, "data": 0, "bss": 0})
            o[k] += e["size"]
    for d in groups.values():
        d["flash"] = d["text"] + d["rodata"] + d["data"]
        d["ram"] = d["data"] + d["bss"]
    return {"groups": groups, "objects": per_object}


# --------------------------------------------------------------------------------------------
# disassembly: frames and call edges of every function in the image

_FUNC = re.compile(r"^([0-9a-f]+) <([^>]+)>:$")
_INSN = re.compile(r"^\s+([0-9a-f]+):\s+(\S+)\s*(.*)$")
_TARGET = re.compile(r"^([0-9a-f]+) <([^>+]+)(\+0x[0-9a-f]+)?>")


def _reglist_bytes(text: str) -> int:
    m = re.search(r"\{([^}]*)\}", text)
    if not m:
        return 0
    n = 0
    width = 4
    for part in m.group(1).split(","):
        part = part.strip()
        if not part:
            continue
        if part[0] == "d":
            width = 8
        if "-" in part:
            a, b = part.split("-")
            n += int(re.sub(r"\D", "", b)) - int(re.sub(r"\D", "", a)) + 1
        else:
            n += 1
    return n * width


def disassemble(elf: Path) -> dict:
    """{addr: {name, frame (prologue estimate), calls: set(addr), tail: set(addr), indirect}}."""
    objdump = _tool("arm-none-eabi-objdump")
    r = _run([objdump, "-d", "--no-show-raw-insn", str(elf)])
    if r.returncode != 0:
        raise BenchError("objdump failed: " + r.stderr)
    funcs: dict = {}
    cur = None
    for line in r.stdout.splitlines():
        m = _FUNC.match(line)
        if m:
            cur = {"name": m.group(2), "addr": int(m.group(1), 16), "frame": 0,
                   "frame_unknown": False, "calls": set(), "tail": set(), "indirect": False}
            funcs[cur["addr"]] = cur
            continue
        if cur is None:
            continue
        m = _INSN.match(line)
        if not m:
            continue
        op, args = m.group(2), m.group(3)
        opl = op.split(".")[0]
        if opl in ("push", "vpush") or (opl == "stmdb" and args.startswith("sp!")):
            cur["frame"] += _reglist_bytes(args)
        elif opl in ("sub", "subw") and re.match(r"sp,\s*(sp,\s*)?#", args):
            cur["frame"] += int(re.search(r"#(\d+)", args).group(1))
        elif opl == "add" and re.match(r"sp,\s*(sp,\s*)?r\d", args):
            cur["frame_unknown"] = True  # large frame through a register (armv6-m)
        elif opl in ("bl", "blx"):
            t = _TARGET.match(args)
            if t:
                cur["calls"].add(int(t.group(1), 16))
            else:
                cur["indirect"] = True
        elif opl == "b" or op in ("b.w", "b.n"):
            t = _TARGET.match(args)
            if t and t.group(3) is None and int(t.group(1), 16) != cur["addr"]:
                cur["tail"].add(int(t.group(1), 16))
        elif opl == "bx" and not args.startswith("lr"):
            cur["indirect"] = True
    return funcs


# --------------------------------------------------------------------------------------------
# -fcallgraph-info=su

_CI_NODE = re.compile(r'^node: \{ title: "([^"]+)" label: "([^"]*)"')
_CI_EDGE = re.compile(r'^edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"')


def parse_ci(path: Path) -> dict:
    """{name: {"bytes": int|None, "qual": str, "callees": set(name)}} of one .ci file."""
    nodes: dict = {}
    titles: dict = {}
    with open(path, encoding="utf-8", errors="replace") as f:
        for line in f:
            m = _CI_NODE.match(line)
            if m:
                title, label = m.group(1), m.group(2).split("\\n")
                name = title.rsplit(":", 1)[-1]
                titles[title] = name
                size = None
                qual = ""
                for part in label:
                    s = re.match(r"(\d+) bytes \(([^)]*)\)", part)
                    if s:
                        size, qual = int(s.group(1)), s.group(2)
                if size is not None:
                    nodes[name] = {"bytes": size, "qual": qual, "callees": set()}
                continue
            m = _CI_EDGE.match(line)
            if m:
                src = titles.get(m.group(1), m.group(1).rsplit(":", 1)[-1])
                dst = titles.get(m.group(2), m.group(2).rsplit(":", 1)[-1])
                if src in nodes:
                    nodes[src]["callees"].add(dst)
    return nodes


def stack_budget(elf: Path, entries: list[dict], build_dir: Path,
                 roots=("marv_controller_step", "marv_controller_init", "Reset_Handler",
                        "SysTick_Handler")) -> dict:
    funcs = disassemble(elf)
    # object of every function, from the map's input-section ranges
    ranges = sorted((e["addr"], e["addr"] + e["size"], e["object"]) for e in entries
                    if _kind(e["section"]) == "text")
    def obj_of(addr):
        for lo, hi, obj in ranges:
            if lo <= addr < hi:
                return obj
        return ""
    # .ci of our objects: the object file path with .obj -> .ci
    ci_cache: dict = {}
    def ci_for(obj: str):
        if "libmarv_core.a(" in obj:
            member = obj.split("(")[-1].rstrip(")")
            cands = list(build_dir.glob(f"firmware/CMakeFiles/marv_core.dir/**/{member[:-4]}.ci"))
        elif obj.endswith(".obj"):
            p = (build_dir / obj) if not os.path.isabs(obj) else Path(obj)
            cands = [p.with_suffix(".ci")]
        else:
            return None
        for c in cands:
            if c.is_file():
                if c not in ci_cache:
                    ci_cache[c] = parse_ci(c)
                return ci_cache[c]
        return None

    by_name: dict = {}
    for a, f in funcs.items():
        by_name.setdefault(f["name"], []).append(a)
        obj = obj_of(a)
        f["object"] = obj
        f["source"] = "objdump"
        ci = ci_for(obj)
        if ci is not None and f["name"] in ci:
            node = ci[f["name"]]
            f["frame"] = node["bytes"]
            f["frame_unknown"] = "dynamic" in node["qual"] and "bounded" not in node["qual"]
            f["source"] = "ci"
            # edges the compiler knows of (normally the same as the bl/b.w of the image)
            for callee in node["callees"]:
                for ca in by_name.get(callee, []):
                    if obj_of(ca) == obj or len(by_name.get(callee, [])) == 1:
                        f["calls"].add(ca)

    # second pass for ci edges to functions defined after the caller in the listing
    for a, f in funcs.items():
        ci = ci_for(f["object"])
        if ci is not None and f["name"] in ci:
            for callee in ci[f["name"]]["callees"]:
                cands = by_name.get(callee, [])
                local = [c for c in cands if obj_of(c) == f["object"]]
                for ca in (local or (cands if len(cands) == 1 else [])):
                    f["calls"].add(ca)

    notes: set = set()

    def make_depth(exclude: frozenset):
        memo: dict = {}
        state: dict = {}

        def depth(a):
            if a in memo:
                return memo[a]
            if state.get(a) == "busy":
                notes.add(f"recursion through {funcs[a]['name']}")
                return (0, [])
            state[a] = "busy"
            f = funcs.get(a)
            if f is None:
                memo[a] = (0, [f"?{a:#x}"])
                return memo[a]
            if f["indirect"]:
                notes.add(f"indirect call in {f['name']}")
            if f["frame_unknown"]:
                notes.add(f"frame of {f['name']} not static")
            best = (0, [])
            for c in f["calls"]:
                if c in funcs and funcs[c]["name"] in exclude:
                    continue
                d = depth(c)
                if d[0] > best[0]:
                    best = d
            own = f["frame"] + best[0]
            path = [f"{f['name']}({f['frame']})"] + best[1]
            for c in f["tail"]:
                if c in funcs and funcs[c]["name"] in exclude:
                    continue
                d = depth(c)
                if d[0] > own:  # tail call: the callee runs in place of this frame
                    own, path = d[0], [f"{f['name']}->"] + d[1]
            state[a] = "done"
            memo[a] = (own, path)
            return memo[a]
        return depth

    full = make_depth(frozenset())
    reduced = make_depth(frozenset(SMALL_ARGUMENT_EXCLUDES))
    out: dict = {}
    for r in roots:
        addrs = by_name.get(r, [])
        if not addrs:
            continue
        d, path = full(addrs[0])
        d2, path2 = reduced(addrs[0])
        out[r] = {"bytes": d, "path": path, "bytes_small_arguments": d2,
                  "path_small_arguments": path2}
    out["notes"] = sorted(notes)
    out["frames_from_ci"] = sum(1 for f in funcs.values() if f["source"] == "ci")
    out["frames_from_objdump"] = sum(1 for f in funcs.values() if f["source"] == "objdump")
    return out


def library_size(build_dir: Path) -> dict | None:
    """text/data/bss of every member of libmarv_core.a, linked or not (before --gc-sections)."""
    libs = list(build_dir.glob("firmware/libmarv_core.a"))
    if not libs:
        return None
    r = _run([_tool("arm-none-eabi-size"), "-t", str(libs[0])])
    for ln in r.stdout.splitlines():
        parts = ln.split()
        if len(parts) >= 4 and "TOTALS" in ln:
            return {"text": int(parts[0]), "data": int(parts[1]), "bss": int(parts[2])}
    return None


# --------------------------------------------------------------------------------------------
# heap


def heap_check(elf: Path, build_dir: Path) -> dict:
    nm = _tool("arm-none-eabi-nm")
    r = _run([nm, str(elf)])
    linked = sorted({ln.split()[-1] for ln in r.stdout.splitlines() if ln.split()
                     and ln.split()[-1] in ALLOCATOR_SYMBOLS})
    libs = list(build_dir.glob("firmware/libmarv_core.a"))
    undefined: set = set()
    defined: set = set()
    if libs:
        r = _run([nm, str(libs[0])])
        for ln in r.stdout.splitlines():
            parts = ln.split()
            if len(parts) == 2 and parts[0] == "U":
                undefined.add(parts[1])
            elif len(parts) == 3:
                defined.add(parts[2])
    needs = sorted(undefined - defined)
    return {"heap_bytes": 0 if not linked else None, "allocator_symbols_linked": linked,
            "core_needs_from_libraries": needs,
            "core_needs_allocator": sorted(set(needs) & set(ALLOCATOR_SYMBOLS))}


# --------------------------------------------------------------------------------------------
# instruction profile (optional)


def profile_steps(elf: Path, machine: str, steps: int = 20) -> dict:
    """Instructions of steps 2..steps+1 by function, from qemu's per-instruction exec log."""
    qemu = _tool("qemu-system-arm")
    nm = _tool("arm-none-eabi-nm")
    r = _run([nm, str(elf)])
    entry = None
    for ln in r.stdout.splitlines():
        parts = ln.split()
        if len(parts) == 3 and parts[2] == "marv_controller_step":
            entry = int(parts[0], 16) & ~1
    if entry is None:
        raise BenchError("marv_controller_step not in the image")
    base = [qemu, "-M", machine, "-nographic", "-monitor", "none", "-serial", "null",
            "-semihosting-config", "enable=on,target=native", "-icount", "shift=0,sleep=off",
            "-d", "exec,nochain", "-D", "/dev/stdout", "-kernel", str(elf)]
    variants = [base[:1] + ["-accel", "tcg,one-insn-per-tb=on"] + base[1:],
                base[:1] + ["-singlestep"] + base[1:]]
    hist: dict = {}
    for cmd in variants:
        p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                             errors="replace")
        seen = 0
        in_step = False
        total = 0
        hist = {}
        assert p.stdout is not None
        for line in p.stdout:
            if not line.startswith("Trace "):
                continue
            lb = line.find("[")
            try:
                pc = int(line[lb + 1:].split("/")[1], 16)
            except (ValueError, IndexError):
                continue
            sym = line.rsplit("]", 1)[-1].strip() or "?"
            if pc == entry:
                if not in_step:
                    seen += 1
                    if seen > steps + 1:
                        break
                in_step = True
            elif in_step and sym == "main":
                in_step = False
            if in_step and seen >= 2:
                hist[sym] = hist.get(sym, 0) + 1
                total += 1
        p.kill()
        p.wait()
        if total > 0:
            break
    if not hist:
        raise BenchError("qemu produced no instruction trace")
    n = max(1, min(steps, seen - 1))
    top = sorted(hist.items(), key=lambda kv: -kv[1])
    return {"steps": n, "insn_per_step": sum(hist.values()) / n,
            "by_function": [{"function": k, "insn_per_step": v / n,
                             "share": v / sum(hist.values())} for k, v in top]}


# --------------------------------------------------------------------------------------------


def measure(work: str | os.PathLike | None = None, recorder: str | None = None,
            cpus=("cortex-m4", "cortex-m0plus"), build: bool = True,
            profile: bool = False, profile_steps_n: int = 20,
            build_type: str = "RelWithDebInfo") -> dict:
    """Measure the budgets; returns a dict (see the module docstring), keys per core."""
    work_root = Path(work) if work else REPO / "build" / "bench-cross"
    work_root.mkdir(parents=True, exist_ok=True)
    result: dict = {"goals": dict(GOALS), "build_type": build_type, "cpus": {}}
    rec = None
    for cpu in cpus:
        if cpu not in CPUS:
            raise BenchError(f"unknown cpu {cpu}")
        wdir = work_root / f"{cpu}-{build_type}"
        entry: dict = {"label": CPUS[cpu]["label"], "machine": CPUS[cpu]["machine"]}
        if build:
            if rec is None:
                rec = find_recorder(recorder, work_root)
            rc, text = run_pipeline(cpu, wdir, rec, build_type)
            entry["replay_exit_status"] = rc
            if rc == 77:
                raise BenchError("toolchain or qemu missing: " + text.strip().splitlines()[-1])
        else:
            log = wdir / "qemu.log"
            if not log.is_file():
                raise BenchError(f"no earlier run in {wdir} (run without --no-build)")
            text = log.read_text(errors="replace")
            entry["replay_exit_status"] = None
        entry["replay"] = parse_bench_lines(text)
        build_dir = wdir / "build"
        elf = build_dir / "firmware" / "port" / "cortex-m" / "marv_replay.elf"
        mapf = Path(str(elf) + ".map")
        if not elf.is_file() or not mapf.is_file():
            entry["error"] = "image not built; output:\n" + text[-3000:]
            result["cpus"][cpu] = entry
            continue
        entries = parse_map(mapf)
        sizes = size_budget(entries)
        entry["sizes"] = sizes
        core = sizes["groups"].get("core", {"flash": 0, "ram": 0})
        runtime = {k: sizes["groups"].get(k, {"flash": 0, "ram": 0}) for k in ("libm", "libgcc", "libc")}
        entry["core_flash_bytes"] = core["flash"]
        entry["core_static_ram_bytes"] = core["ram"]
        entry["runtime_flash_bytes"] = sum(v["flash"] for v in runtime.values())
        entry["runtime_static_ram_bytes"] = sum(v["ram"] for v in runtime.values())
        entry["controller_state_bytes"] = entry["replay"].get("sizeof_controller")
        entry["core_library_bytes"] = library_size(build_dir)
        entry["stack"] = stack_budget(elf, entries, build_dir)
        entry["heap"] = heap_check(elf, build_dir)
        rp = entry["replay"]
        # qemu -icount shift=0: exactly 1e9 / f_clock instructions per tick of the clock's
        # counter; the image's own calibration (insn_per_tick_x100, +-1 tick) confirms it
        ipt = 1e9 / rp["cpu_hz"] if rp.get("cpu_hz") else rp.get("insn_per_tick_x100", 0) / 100.0
        if ipt:
            for k in ("min", "median", "max", "first", "max_after_first"):
                if f"ticks_{k}" in rp:
                    entry[f"insn_per_step_{k}"] = int(round(rp[f"ticks_{k}"] * ipt))
            entry["insn_resolution"] = ipt
        if profile:
            entry["profile"] = profile_steps(elf, CPUS[cpu]["machine"], profile_steps_n)
        result["cpus"][cpu] = entry
    return result


def _verdict(value, goal) -> str:
    if value is None:
        return "n/a"
    return "ok" if value <= goal else "MISSED"


def format_report(res: dict) -> str:
    g = res["goals"]
    lines = [f"build type {res.get('build_type', '?')}"]
    for cpu, e in res["cpus"].items():
        lines.append(f"== {e['label']} on qemu {e['machine']}")
        if "error" in e:
            lines.append("  " + e["error"])
            continue
        rp = e["replay"]
        lines.append(f"  replay: {rp.get('verdict_line', '?')}")
        lines.append(f"  core flash {e['core_flash_bytes']} B (goal {g['core_flash_bytes']}: "
                     f"{_verdict(e['core_flash_bytes'], g['core_flash_bytes'])}); "
                     f"core static RAM {e['core_static_ram_bytes']} B + controller state "
                     f"{e['controller_state_bytes']} B = "
                     f"{e['core_static_ram_bytes'] + (e['controller_state_bytes'] or 0)} B "
                     f"(goal {g['core_static_ram_bytes']}: "
                     f"{_verdict(e['core_static_ram_bytes'] + (e['controller_state_bytes'] or 0), g['core_static_ram_bytes'])})")
        lb = e.get("core_library_bytes")
        if lb:
            lines.append(f"  (whole libmarv_core.a before --gc-sections: text {lb['text']} B, "
                         f"data {lb['data']} B, bss {lb['bss']} B)")
        sz = e["sizes"]["groups"]
        lib = ", ".join(f"{k} {sz[k]['flash']} B" for k in ("libm", "libgcc", "libc") if k in sz)
        lines.append(f"  runtime linked with it: {lib} (flash), static RAM "
                     f"{e['runtime_static_ram_bytes']} B")
        st = e["stack"]
        for root in ("marv_controller_step", "marv_controller_init"):
            if root in st:
                v = st[root]["bytes"]
                lines.append(f"  stack {root}: {v} B (goal {g['stack_bytes']}: "
                             f"{_verdict(v, g['stack_bytes'])}); painted in the run: "
                             f"{rp.get('stack_step', '?')} B" if root == "marv_controller_step"
                             else f"  stack {root}: {v} B")
                lines.append("    worst path: " + " > ".join(st[root]["path"]))
                if st[root]["bytes_small_arguments"] != v:
                    lines.append(f"    without fdlibm's large-argument reduction (|x| > 201 rad): "
                                 f"{st[root]['bytes_small_arguments']} B: "
                                 + " > ".join(st[root]["path_small_arguments"]))
        if st.get("notes"):
            lines.append("    notes: " + "; ".join(st["notes"]))
        hp = e["heap"]
        lines.append(f"  heap: {hp['heap_bytes'] if hp['heap_bytes'] is not None else 'ALLOCATOR LINKED'}"
                     f" (allocator symbols linked: {hp['allocator_symbols_linked'] or 'none'}); "
                     f"core needs: {', '.join(hp['core_needs_from_libraries'])}")
        if "insn_per_step_median" in e:
            goal = f" (goal {g['insn_per_step_m4f']}: " \
                   f"{_verdict(e['insn_per_step_max_after_first'], g['insn_per_step_m4f'])})" \
                if cpu == "cortex-m4" else ""
            lines.append(f"  instructions per step (qemu -icount, +-{e['insn_resolution']:.1f}): "
                         f"median {e['insn_per_step_median']}, max {e['insn_per_step_max_after_first']}"
                         f" (first step, path tracker's global search: {e['insn_per_step_first']})"
                         + goal)
        if "profile" in e:
            p = e["profile"]
            lines.append(f"  profile of {p['steps']} steps ({p['insn_per_step']:.0f} instructions/step):")
            for row in p["by_function"][:12]:
                lines.append(f"    {row['function']:<34} {row['insn_per_step']:9.0f}  {100 * row['share']:5.1f} %")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--work", help="work directory (default build/bench-cross)")
    ap.add_argument("--recorder", help="host marv_replay_record (default: found or built)")
    ap.add_argument("--cpu", action="append", choices=sorted(CPUS),
                    help="core(s) to measure (default: all)")
    ap.add_argument("--no-build", action="store_true", help="reuse the work directory's run")
    ap.add_argument("--profile", action="store_true",
                    help="also count instructions per function (qemu exec trace)")
    ap.add_argument("--profile-steps", type=int, default=20)
    ap.add_argument("--build-type", default="RelWithDebInfo",
                    help="CMAKE_BUILD_TYPE of the cross build (default RelWithDebInfo: -O2 -g, "
                         "as the presets; MinSizeRel: -Os)")
    ap.add_argument("--json", action="store_true", help="print the dict as JSON")
    args = ap.parse_args(argv)
    try:
        res = measure(args.work, args.recorder, tuple(args.cpu or CPUS), not args.no_build,
                      args.profile, args.profile_steps, args.build_type)
    except BenchError as exc:
        print(f"bench_cross: {exc}", file=sys.stderr)
        return 1
    if args.json:
        print(json.dumps(res, indent=2, default=sorted))
    else:
        print(format_report(res))
    bad = [c for c, e in res["cpus"].items()
           if "error" in e or e.get("replay_exit_status") not in (0, None)]
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
