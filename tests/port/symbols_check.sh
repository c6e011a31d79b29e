#!/bin/sh
# ctest port.controller_no_simulator: symbols_check.sh NM PROGRAM LIBRARY...
# Fails (1) when any file has a marv_sim_ symbol, or when the program lacks one of the symbols
# a controller node must have (marv_node_on_frame, marv_node_poll, marv_mission_controller_config,
# marv_controller_step, marv_proto_checker_check).
nm_bin="$1"; shift
prog="$1"
status=0
for f in "$@"; do
  syms=$("$nm_bin" "$f") || { echo "FAIL: $nm_bin $f failed"; exit 1; }
  bad=$(printf '%s\n' "$syms" | grep -c ' marv_sim_')
  if [ "$bad" -ne 0 ]; then
    echo "FAIL: $f has $bad marv_sim_ symbols:"
    printf '%s\n' "$syms" | grep ' marv_sim_' | head -20
    status=1
  else
    echo "ok: $f has no marv_sim_ symbol ($(printf '%s\n' "$syms" | wc -l) symbols)"
  fi
done
syms=$("$nm_bin" "$prog")
for want in marv_node_on_frame marv_node_poll marv_mission_controller_config \
            marv_controller_step marv_proto_checker_check; do
  if printf '%s\n' "$syms" | grep -q " T $want\$"; then
    echo "ok: $prog defines $want"
  else
    echo "FAIL: $prog does not define $want"
    status=1
  fi
done
exit $status
