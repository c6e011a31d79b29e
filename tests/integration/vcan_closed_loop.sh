#!/bin/sh
# The live closed loop on a real SocketCAN bus (vcan0), run INSIDE a Linux guest that has one
# (tests/python/test_vcan.py starts it with marvtools.guest). Two runs:
#   A: the scenario as it is, with candump recording the bus (compared with batch mode);
#   B: the same with foreign frames injected by cansend: a WHEEL_CMD with a bad CRC, one of the
#      wrong length, a replayed (repeated-counter) command, then a STOP frame at 5 s.
# usage: vcan_closed_loop.sh BUILD_DIR SCENARIO OUT_DIR [STALE_PERIODS]
# STALE_PERIODS (default 3): the controller's stale-input timeout in periods; an emulated guest
# (QEMU TCG) can stall a process for a few hundred ms, so the test passes a larger one there.
set -u
B=$1; SCEN=$2; OUT=$3; STALE=${4:-3}
BUS=vcan0
mkdir -p "$OUT"
ip link show "$BUS" >/dev/null 2>&1 || { echo "SKIP: no $BUS in this guest"; exit 77; }

run() { # name, injector function or "none"
    name=$1; inject=$2
    candump -L "$BUS" > "$OUT/$name.candump" 2>/dev/null &
    dump=$!
    "$B/sim_host/marv_sim" live "$SCEN" --bus "$BUS" --lcm memq:// --json "$OUT/$name.json" --stats \
        > "$OUT/$name.sim.out" 2> "$OUT/$name.sim.err" &
    sim=$!
    sleep 0.3
    "$B/firmware/port/linux/marv_controller" --can "$BUS" --scenario "$SCEN" --stale-periods "$STALE" \
        > "$OUT/$name.ctl.out" 2>&1 &
    ctl=$!
    if [ "$inject" != none ]; then $inject; fi
    wait $sim; echo "$name sim exit $?" >> "$OUT/exit.txt"
    kill -TERM $ctl 2>/dev/null; wait $ctl; echo "$name controller exit $?" >> "$OUT/exit.txt"
    sleep 0.2; kill $dump 2>/dev/null; wait $dump 2>/dev/null
}

inject_bad_frames() {
    sleep 3
    # WHEEL_CMD 0x100 with a wrong CRC byte, then with DLC 2, then the same frame twice
    cansend "$BUS" 100#E8030000018000AA
    cansend "$BUS" 100#0102
    # replay the controller's latest command at once (a 4-bit alive counter can tell a replay
    # only while it is less than 8 periods old; candump's file may lag behind by more)
    f=$(timeout 2 candump -L -n 1 "$BUS,100:7FF" | sed -n 's/.* 100#\([0-9A-F]\{16\}\)$/\1/p')
    if [ -n "$f" ]; then cansend "$BUS" "100#$f"; else echo "no WHEEL_CMD to replay" >&2; fi
    sleep 2
    cansend "$BUS" 010#01
    date +%s.%N > "$OUT/B.stop_time"
}

: > "$OUT/exit.txt"
# page the programs in first (a cold start over the guest's 9p share can take a while)
"$B/sim_host/marv_sim" --help > /dev/null; "$B/firmware/port/linux/marv_controller" --help > /dev/null
run A none
run B inject_bad_frames
echo done
