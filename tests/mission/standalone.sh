#!/usr/bin/env bash
# Configures and builds firmware/mission as a stand-alone CMake project (host compiler), runs
# its marv_mission_gen on scenarios/paper_a_perp.json and compares the output with the file
# the main build generated (--expect). Exit 0 = same file.
set -euo pipefail
cmake_exe=cmake generator="" source="" work="" expect=""
while [[ $# -gt 0 ]]; do
  case "$1" in
    --cmake) cmake_exe="$2"; shift 2 ;;
    --generator) generator="$2"; shift 2 ;;
    --source) source="$2"; shift 2 ;;
    --work) work="$2"; shift 2 ;;
    --expect) expect="$2"; shift 2 ;;
    *) echo "standalone.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
[[ -n "$source" && -n "$work" && -n "$expect" ]] || { echo "standalone.sh: missing arguments" >&2; exit 2; }
gen_args=()
[[ -n "$generator" ]] && gen_args=(-G "$generator")
"$cmake_exe" -S "$source/firmware/mission" -B "$work" "${gen_args[@]}" -DCMAKE_BUILD_TYPE=Release >"$work.configure.log" 2>&1 \
  || { cat "$work.configure.log" >&2; exit 1; }
"$cmake_exe" --build "$work" --target marv_mission_gen >"$work.build.log" 2>&1 \
  || { cat "$work.build.log" >&2; exit 1; }
"$work/marv_mission_gen" "$source/scenarios/paper_a_perp.json" --out "$work/mission_paper_a_perp.c" \
  --name mission_paper_a_perp
cmp "$work/mission_paper_a_perp.c" "$expect"
echo "stand-alone firmware/mission: built, and its generator wrote the same $(basename "$expect")"
