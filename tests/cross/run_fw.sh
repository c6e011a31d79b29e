#!/usr/bin/env bash
# ctest cross.cortex_m4_fw / cross.cortex_m0_fw: the controller firmware marv_fw for one core.
#
#   run_fw.sh --cpu cortex-m4|cortex-m0plus --source DIR --work DIR [--cmake CMAKE]
#             [--generator NAME] [--mission FILE]
#
#   1. cross build (cmake/arm-none-eabi.cmake, the mission compiled in) of marv_fw (SLCAN over
#      the UART, + .bin/.hex) and marv_fw_loopback (the same node on the CAN emulator with a
#      scripted drive and hitch encoder)
#   2. the image is a real controller node: marv_fw.elf defines marv_node_*, marv_proto_* and
#      marv_controller_step, links no allocator; the .bin is the flash image (its size is
#      .text + .rodata + .data of the ELF), the .hex has the same bytes
#   3. marv_fw_loopback under qemu (-icount shift=0,sleep=off: deterministic, fast) runs the
#      whole mission: exit status 0 = the node ended its mission without a controller fault
#      (the image checks itself), every sensor frame the partner made was queued and accepted
#      (none missed, none with a bad CRC, no overrun), no period skipped, no step waited for
#      its sensors
# Exit status 0 pass, 1 fail, 77 when arm-none-eabi-gcc or qemu-system-arm is missing.
set -u
cpu="" source="" work="" cmake_bin="cmake" generator="" mission=""
while [ $# -gt 0 ]; do
  case "$1" in
    --cpu) cpu="$2"; shift 2 ;;
    --source) source="$2"; shift 2 ;;
    --work) work="$2"; shift 2 ;;
    --cmake) cmake_bin="$2"; shift 2 ;;
    --generator) generator="$2"; shift 2 ;;
    --mission) mission="$2"; shift 2 ;;
    *) echo "run_fw.sh: unknown argument '$1'" >&2; exit 1 ;;
  esac
done
[ -n "$cpu" ] && [ -n "$source" ] && [ -n "$work" ] || { echo "usage: run_fw.sh --cpu CPU --source DIR --work DIR" >&2; exit 1; }
missing=""
command -v arm-none-eabi-gcc >/dev/null 2>&1 || missing="$missing arm-none-eabi-gcc (Debian: gcc-arm-none-eabi libnewlib-arm-none-eabi)"
qemu="${MARV_QEMU:-qemu-system-arm}"
command -v "$qemu" >/dev/null 2>&1 || missing="$missing $qemu (Debian: qemu-system-arm)"
if [ -n "$missing" ]; then echo "SKIP: missing:$missing"; exit 77; fi

mkdir -p "$work" || exit 1
build="$work/build"
gen_args=()
[ ! -f "$build/CMakeCache.txt" ] && [ -n "$generator" ] && gen_args=(-G "$generator")
mission_args=()
[ -n "$mission" ] && mission_args=(-DMARV_MISSION="$mission")
echo "== 1. cross build ($cpu) in $build"
"$cmake_bin" -S "$source" -B "$build" "${gen_args[@]}" \
  -DCMAKE_TOOLCHAIN_FILE="$source/cmake/arm-none-eabi.cmake" -DMARV_ARM_CPU="$cpu" \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo "${mission_args[@]}" > "$work/configure.log" 2>&1 \
  || { cat "$work/configure.log"; echo "FAIL: cross configure"; exit 1; }
"$cmake_bin" --build "$build" --target marv_fw marv_fw_loopback > "$work/build.log" 2>&1 \
  || { cat "$work/build.log"; echo "FAIL: cross build"; exit 1; }
grep -A3 "Memory region" "$work/build.log" | head -8
d="$build/firmware/port/cortex-m"
elf="$d/marv_fw.elf"

echo "== 2. the image"
fail=0
syms=$(arm-none-eabi-nm "$elf") || { echo "FAIL: nm $elf"; exit 1; }
for want in marv_node_init marv_node_on_frame marv_node_poll marv_proto_checker_check \
            marv_proto_pack_wheel_cmd marv_proto_unpack_wheel_odom marv_controller_step \
            marv_mission_controller_config marv_slcan_device_handle; do
  if printf '%s\n' "$syms" | grep -q " [Tt] $want\$"; then echo "ok: defines $want"
  else echo "FAIL: $elf does not define $want"; fail=1; fi
done
if printf '%s\n' "$syms" | grep -qE " [Tt] (_?malloc|_malloc_r|_sbrk|free|_free_r)\$"; then
  echo "FAIL: an allocator is linked"; fail=1
else echo "ok: no allocator linked"; fi
for f in "$d/marv_fw.bin" "$d/marv_fw.hex"; do
  [ -s "$f" ] && echo "ok: $(basename "$f") $(wc -c < "$f") bytes" || { echo "FAIL: $f missing"; fail=1; }
done
# flash contents: .isr_vector .text .rodata .ARM.exidx and the load image of .data
flash=$(arm-none-eabi-size -A "$elf" | awk '$1==".isr_vector"||$1==".text"||$1==".rodata"||$1==".ARM.exidx"||$1==".ARM.extab"||$1==".data"{s+=$2} END{print s}')
bin=$(wc -c < "$d/marv_fw.bin")
echo "flash sections $flash bytes, .bin $bin bytes"
# the .bin spans address 0 to the end of the .data image; it holds at least the sections
[ "$bin" -ge "$flash" ] || { echo "FAIL: .bin smaller than the flash sections"; fail=1; }
# the .hex holds the same bytes as the .bin
python3 - "$d/marv_fw.hex" "$d/marv_fw.bin" <<'PY' || fail=1
import sys
mem = {}
base = 0
for line in open(sys.argv[1]):
    line = line.strip()
    if not line.startswith(":"):
        continue
    b = bytes.fromhex(line[1:])
    n, addr, typ, data = b[0], (b[1] << 8) | b[2], b[3], b[4:4 + b[0]]
    if (sum(b) & 0xFF) != 0:
        print("FAIL: hex checksum"); sys.exit(1)
    if typ == 0:
        for i, v in enumerate(data):
            mem[base + addr + i] = v
    elif typ == 2:   # extended segment address (objcopy's choice below 1 MiB): segment * 16
        base = ((data[0] << 8) | data[1]) << 4
    elif typ == 4:   # extended linear address: the upper 16 bits
        base = ((data[0] << 8) | data[1]) << 16
binary = open(sys.argv[2], "rb").read()
lo = min(mem)
bad = [a for a, v in mem.items() if a - lo >= len(binary) or binary[a - lo] != v]
print(f"hex: {len(mem)} bytes from 0x{lo:08X}; differ from the .bin: {len(bad)}")
sys.exit(1 if bad or lo != 0 else 0)
PY

echo "== 3. marv_fw_loopback under qemu"
if command -v timeout >/dev/null 2>&1; then
  timeout 120 sh "$d/run_qemu_fw_loopback.sh" > "$work/loopback.log" 2>&1; rc=$?
else
  sh "$d/run_qemu_fw_loopback.sh" > "$work/loopback.log" 2>&1; rc=$?
fi
grep "marv_fw: end:" "$work/loopback.log"
[ $rc -eq 0 ] || { tail -20 "$work/loopback.log"; echo "FAIL: loopback exit status $rc"; fail=1; }
endline=$(grep "marv_fw: end:" "$work/loopback.log" | tr '\n' ' ')
for kv in "faults=0" "skipped_periods=0" "sync_timeouts=0" "odom_bad_crc=0" "hitch_bad_crc=0" \
          "odom_missed=0" "hitch_missed=0" "partner_refused=0" "rx_overruns=0" "state=3"; do
  case "$endline" in *" $kv "*|*" $kv") echo "ok: $kv" ;; *) echo "FAIL: expected $kv"; fail=1 ;; esac
done
steps=$(printf '%s' "$endline" | sed -n 's/.* steps=\([0-9]*\).*/\1/p')
echo "steps: $steps"
[ -n "$steps" ] && [ "$steps" -ge 900 ] || { echo "FAIL: fewer than 900 steps"; fail=1; }
exit $fail
