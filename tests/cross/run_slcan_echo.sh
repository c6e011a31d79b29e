#!/usr/bin/env bash
# ctest cross.cortex_m4_slcan_echo / cross.cortex_m0_slcan_echo: build the Cortex-M image
# marv_slcan_echo (the core's SLCAN device on the board's UART) in a cross build tree, run it
# under qemu-system-arm in real time with UART0 on a host pty, and let the host program
# (slcan_echo_host, the project's Linux SLCAN transport) check 200 frames' round trips.
#
#   run_slcan_echo.sh --cpu cortex-m4|cortex-m0plus --host EXE --source DIR --work DIR
#                     [--cmake CMAKE] [--generator NAME] [--build-type TYPE] [--board BOARD]
#                     [--rx-ring BYTES] [--busy-us US]  (the image's receive ring, default
#                     256, and its busy time after each frame, default 0)
#
# Steps (inside --work, a scratch directory under the host build tree):
#   1. cmake -S DIR -B build -DCMAKE_TOOLCHAIN_FILE=DIR/cmake/arm-none-eabi.cmake
#            -DMARV_ARM_CPU=CPU; cmake --build build --target marv_slcan_echo
#   2. EXE -- sh build/firmware/port/cortex-m/run_qemu_slcan_echo.sh
#      (qemu -M BOARD -nographic -monitor none -serial pty -semihosting-config ... -kernel ELF;
#      no -icount: the guest runs in real time, its clock follows the host's)
# qemu's UART models have no baud timing: the 115200 baud the image programs is not enforced
# (see slcan_echo_host.c), so the figures printed are those of the emulator and the pty.
# Exit status: the host program's (0 pass, 1 a check failed, 2 set-up error), 77 when
# arm-none-eabi-gcc or qemu-system-arm is missing (ctest: skipped), 125 when the build fails.
set -u

cpu="" host="" source="" work="" cmake_bin="cmake" generator="" build_type="RelWithDebInfo"
board="" rx_ring="256" busy_us="0"
while [ $# -gt 0 ]; do
  case "$1" in
    --cpu) cpu="$2"; shift 2 ;;
    --host) host="$2"; shift 2 ;;
    --source) source="$2"; shift 2 ;;
    --work) work="$2"; shift 2 ;;
    --cmake) cmake_bin="$2"; shift 2 ;;
    --generator) generator="$2"; shift 2 ;;
    --build-type) build_type="$2"; shift 2 ;;
    --board) board="$2"; shift 2 ;;
    --rx-ring) rx_ring="$2"; shift 2 ;;
    --busy-us) busy_us="$2"; shift 2 ;;
    *) echo "run_slcan_echo.sh: unknown argument '$1'" >&2; exit 125 ;;
  esac
done
if [ -z "$cpu" ] || [ -z "$host" ] || [ -z "$source" ] || [ -z "$work" ]; then
  echo "usage: run_slcan_echo.sh --cpu CPU --host EXE --source DIR --work DIR [...]" >&2
  exit 125
fi

missing=""
command -v arm-none-eabi-gcc >/dev/null 2>&1 || missing="$missing arm-none-eabi-gcc (Debian: gcc-arm-none-eabi libnewlib-arm-none-eabi)"
qemu="${MARV_QEMU:-qemu-system-arm}"
command -v "$qemu" >/dev/null 2>&1 || missing="$missing $qemu (Debian: qemu-system-arm)"
if [ -n "$missing" ]; then
  echo "SKIP: missing:$missing"
  exit 77
fi

mkdir -p "$work" || exit 125
build="$work/build"

echo "== 1. cross build ($cpu) in $build"
gen_args=()
if [ ! -f "$build/CMakeCache.txt" ] && [ -n "$generator" ]; then
  gen_args=(-G "$generator")
fi
board_args=()
[ -n "$board" ] && board_args=(-DMARV_BOARD="$board")
"$cmake_bin" -S "$source" -B "$build" "${gen_args[@]}" \
  -DCMAKE_TOOLCHAIN_FILE="$source/cmake/arm-none-eabi.cmake" \
  -DMARV_ARM_CPU="$cpu" -DCMAKE_BUILD_TYPE="$build_type" "${board_args[@]}" \
  -DMARV_SLCAN_ECHO_RX_RING="$rx_ring" -DMARV_SLCAN_ECHO_BUSY_US="$busy_us" \
  > "$work/configure.log" 2>&1 \
  || { cat "$work/configure.log"; echo "cross configure failed"; exit 125; }
"$cmake_bin" --build "$build" --target marv_slcan_echo > "$work/build.log" 2>&1 \
  || { cat "$work/build.log"; echo "cross build failed"; exit 125; }
grep -A3 "Memory region" "$work/build.log" || true

echo "== 2. qemu (real time, UART0 on a pty) and the host's SLCAN transport"
runner="$build/firmware/port/cortex-m/run_qemu_slcan_echo.sh"
to=()
command -v timeout >/dev/null 2>&1 && to=(timeout 120)
"${to[@]}" "$host" --label "$cpu" -- sh "$runner"
rc=$?
[ $rc -eq 124 ] && echo "slcan_echo_host timed out"
echo "== exit status $rc"
exit $rc
