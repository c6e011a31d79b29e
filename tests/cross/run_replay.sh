#!/usr/bin/env bash
# ctest cross.cortex_m4_replay / cross.cortex_m0_replay: record the paper scenario on the host,
# build the Cortex-M replay image with that recording, run it under qemu and pass on its verdict.
#
#   run_replay.sh --cpu cortex-m4|cortex-m0plus --recorder EXE --source DIR --work DIR
#                 [--cmake CMAKE] [--generator NAME] [--build-type TYPE] [--board BOARD]
#
# Steps (all inside --work, a scratch directory under the host build tree):
#   1. EXE replay_data.c                  host closed loop, every 10 Hz step's inputs/outputs
#   2. cmake -S DIR -B build -DCMAKE_TOOLCHAIN_FILE=DIR/cmake/arm-none-eabi.cmake
#            -DMARV_ARM_CPU=CPU -DMARV_REPLAY_DATA=replay_data.c; cmake --build build
#   3. build/firmware/port/cortex-m/run_qemu.sh > qemu.log   (exit status = the image's verdict)
# Exit status: the image's (0 pass, 1 tolerance, 2 discrete mismatch, ...; see
# marv_replay_data.h), 77 when arm-none-eabi-gcc or qemu-system-arm is missing (ctest: skipped),
# 125 when a step before the run fails.
set -u

cpu="" recorder="" source="" work="" cmake_bin="cmake" generator="" build_type="RelWithDebInfo"
board="" fixed="OFF"
while [ $# -gt 0 ]; do
  case "$1" in
    --cpu) cpu="$2"; shift 2 ;;
    --recorder) recorder="$2"; shift 2 ;;
    --source) source="$2"; shift 2 ;;
    --work) work="$2"; shift 2 ;;
    --cmake) cmake_bin="$2"; shift 2 ;;
    --generator) generator="$2"; shift 2 ;;
    --build-type) build_type="$2"; shift 2 ;;
    --board) board="$2"; shift 2 ;;
    --fixed) fixed="$2"; shift 2 ;;   # ON: the fixed-point core (the recorder must be too)
    *) echo "run_replay.sh: unknown argument '$1'" >&2; exit 125 ;;
  esac
done
if [ -z "$cpu" ] || [ -z "$recorder" ] || [ -z "$source" ] || [ -z "$work" ]; then
  echo "usage: run_replay.sh --cpu CPU --recorder EXE --source DIR --work DIR [...]" >&2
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
data="$work/replay_data.c"
build="$work/build"

echo "== 1. host recording ($recorder)"
rm -f "$data"
"$recorder" "$data" && [ -s "$data" ] || { echo "recording failed"; exit 125; }

echo "== 2. cross build ($cpu) in $build"
gen_args=()
if [ ! -f "$build/CMakeCache.txt" ] && [ -n "$generator" ]; then
  gen_args=(-G "$generator")
fi
board_args=()
[ -n "$board" ] && board_args=(-DMARV_BOARD="$board")
"$cmake_bin" -S "$source" -B "$build" "${gen_args[@]}" \
  -DCMAKE_TOOLCHAIN_FILE="$source/cmake/arm-none-eabi.cmake" \
  -DMARV_ARM_CPU="$cpu" -DCMAKE_BUILD_TYPE="$build_type" \
  -DMARV_REPLAY_DATA="$data" -DMARV_FIXED="$fixed" "${board_args[@]}" > "$work/configure.log" 2>&1 \
  || { cat "$work/configure.log"; echo "cross configure failed"; exit 125; }
"$cmake_bin" --build "$build" --target marv_replay > "$work/build.log" 2>&1 \
  || { cat "$work/build.log"; echo "cross build failed"; exit 125; }
grep -A3 "Memory region" "$work/build.log" || true

echo "== 3. qemu"
runner="$build/firmware/port/cortex-m/run_qemu.sh"
if command -v timeout >/dev/null 2>&1; then
  timeout 60 sh "$runner" > "$work/qemu.log" 2>&1
else
  sh "$runner" > "$work/qemu.log" 2>&1
fi
rc=$?
cat "$work/qemu.log"
[ $rc -eq 124 ] && echo "qemu timed out"
echo "== exit status $rc"
exit $rc
