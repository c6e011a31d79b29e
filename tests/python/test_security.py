"""docs/security.md, shown on a live closed loop (marv_sim live + marv_controller over SLCAN on a
pty pair): a third party on the line replays the controller's latest WHEEL_CMD (a stale or
repeated counter) and spoofs commands with a wrong CRC that ask for full speed forward. The
drive (the simulator's) ignores every one of them and counts each by reason; the wheels never
follow them. And LCM stays on the host: every packet of a run with the default URL has TTL 0.
"""
from __future__ import annotations

import json
import os
import select
import signal
import socket
import struct
import subprocess
import threading
import time
from pathlib import Path

import pytest

from marvtools import build_dir

SIM = build_dir() / "sim_host" / "marv_sim"
CTL = build_dir() / "firmware" / "port" / "linux" / "marv_controller"
pytestmark = pytest.mark.skipif(not (SIM.exists() and CTL.exists()),
                                reason="marv_sim / marv_controller not built")

CIRCLE = {
    "name": "sec_circle", "path": {"type": "circle", "r_m": 3.0}, "speed_mps": -0.35,
    "duration_s": 8, "method": "paper", "sensors": "encoders",
    "initial": {"x_m": 3.3, "y_m": 0.0, "heading_deg": 90.0, "gamma1_deg": 0.0, "gamma2_deg": 0.0},
}


def crc8_j1850(data: bytes) -> int:
    """CRC-8/SAE-J1850 (poly 0x1D, init 0xFF, xorout 0xFF), written from docs/protocol.md."""
    crc = 0xFF
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF


def wheel_cmd(left_mm_s: int, right_mm_s: int, counter: int, enable: bool = True) -> bytes:
    body = struct.pack("<hhB", left_mm_s, right_mm_s, 1 if enable else 0) + bytes(
        [0, (counter & 0x0F) << 4])
    return body + bytes([crc8_j1850(bytes([0x01, 0x00]) + body)])


def slcan_line(frame_id: int, data: bytes) -> bytes:
    return f"t{frame_id:03X}{len(data):X}{data.hex().upper()}\r".encode()


def private_lcm_url() -> str:
    return f"udpm://239.255.76.67:{7300 + os.getpid() % 200}?ttl=0"


class CanTap(threading.Thread):
    """The frames the simulator saw (MARV_CAN, rx = received by it), as they arrive."""

    def __init__(self, url: str) -> None:
        super().__init__(daemon=True)
        import lcm

        from marvtools import lcmtypes

        self.marv = lcmtypes.import_types()
        self.lc = lcm.LCM(url)
        self.lc.subscribe("MARV_CAN", self._on)
        self.lc.subscribe("MARV_WHEEL_CMD", self._on_accepted)
        self.cmds: list[bytes] = []
        self.accepted: list[tuple[float, float]] = []
        self.stop = threading.Event()

    def _on(self, _ch: str, data: bytes) -> None:
        m = self.marv.can_frame_t.decode(data)
        if m.rx and m.id == 0x100 and m.len == 8:
            self.cmds.append(bytes(b & 0xFF for b in m.data))

    def _on_accepted(self, _ch: str, data: bytes) -> None:
        m = self.marv.wheel_cmd_t.decode(data)
        self.accepted.append((m.left_mps, m.right_mps))

    def run(self) -> None:
        while not self.stop.is_set():
            self.lc.handle_timeout(50)


def test_replayed_and_spoofed_commands_are_ignored_and_counted(tmp_path: Path) -> None:
    scen = tmp_path / "circle.json"
    scen.write_text(json.dumps(CIRCLE))
    url = private_lcm_url()
    tap = CanTap(url)
    tap.start()
    env = dict(os.environ, LCM_DEFAULT_URL=url)
    sim = subprocess.Popen([str(SIM), "live", str(scen), "--bus", "pty", "--lcm", url,
                            "--stats", "--json", str(tmp_path / "res.json")],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    ctl = attacker = None
    replays = spoofs = 0
    try:
        assert sim.stdout is not None
        pty = sim.stdout.readline().split()[1]
        ctl = subprocess.Popen([str(CTL), "--serial", pty, "--scenario", str(scen)],
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                               env=env)
        # the third party: another writer on the controller's side of the line
        attacker = os.open(pty, os.O_WRONLY | os.O_NOCTTY)
        t0 = time.monotonic()
        while time.monotonic() - t0 < 2.0 or len(tap.cmds) < 10:    # the loop is running
            assert time.monotonic() - t0 < 10, "no WHEEL_CMD reached the simulator"
            time.sleep(0.05)
        for k in range(5):
            # replay the newest command at once: its counter is the last accepted one
            # (repeated) or one behind it (stale); a 4-bit counter tells a replay up to 7
            # periods old (docs/security.md)
            os.write(attacker, slcan_line(0x100, tap.cmds[-1]))
            replays += 1
            # full speed forward, the next counter, a CRC off by one bit
            last_counter = tap.cmds[-1][6] >> 4
            forged = bytearray(wheel_cmd(1000, 1000, last_counter + 1))
            forged[7] ^= 0x01
            os.write(attacker, slcan_line(0x100, bytes(forged)))
            spoofs += 1
            time.sleep(0.33)
        for line in sim.stdout:
            if line.startswith("marv_sim: run over"):
                ctl.send_signal(signal.SIGTERM)
        _, err = sim.communicate(timeout=60)
        ctl.communicate(timeout=10)
    finally:
        tap.stop.set()
        if attacker is not None:
            os.close(attacker)
        for p in (ctl, sim):
            if p is not None and p.poll() is None:
                p.kill()
                p.wait()
    assert sim.returncode == 0, err
    stats = [json.loads(ln) for ln in err.splitlines() if ln.startswith("{")][-1]["wheel_cmd"]
    # each spoof counted as a bad CRC, each replay as repeated or stale; nothing else rejected
    assert stats["bad_crc"] == spoofs == 5, stats
    assert stats["repeated"] + stats["stale"] == replays == 5, stats
    assert stats["bad_len"] == stats["jump"] == 0, stats
    # every command the drive accepted is one the controller sent (the replays were not
    # taken a second time): the tap saw controller frames + replays + spoofs
    assert stats["accepted"] == len(tap.cmds) - replays - spoofs, (stats, len(tap.cmds))
    res = json.loads((tmp_path / "res.json").read_text())
    assert not res["jackknife"]
    # the set-points the drive took (MARV_WHEEL_CMD, one per accepted frame): never the forged
    # pair of +1 m/s
    assert len(tap.accepted) == stats["accepted"], (len(tap.accepted), stats)
    assert not [a for a in tap.accepted if a == (1.0, 1.0)]


def _recv_ttls(group: str, port: int, seconds: float) -> list[int]:
    """TTLs of the multicast packets to group:port received on this host for `seconds`."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    if hasattr(socket, "SO_REUSEPORT"):
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEPORT, 1)
    s.bind(("", port))
    mreq = struct.pack("4s4s", socket.inet_aton(group), socket.inet_aton("0.0.0.0"))
    s.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, mreq)
    s.setsockopt(socket.IPPROTO_IP, getattr(socket, "IP_RECVTTL", 12), 1)   # <linux/in.h>
    ttls: list[int] = []
    end = time.monotonic() + seconds
    try:
        while time.monotonic() < end:
            r, _, _ = select.select([s], [], [], max(0.0, end - time.monotonic()))
            if not r:
                continue
            _, anc, _, _ = s.recvmsg(65536, socket.CMSG_SPACE(4))
            for level, typ, data in anc:
                if level == socket.IPPROTO_IP and typ == socket.IP_TTL:
                    ttls.append(struct.unpack("i", data[:4])[0])
    finally:
        s.close()
    return ttls


def test_lcm_stays_on_the_host(tmp_path: Path) -> None:
    """A live run with no LCM URL given publishes with the default URL: TTL 0, so the packets
    never leave this machine (a router or switch drops them)."""
    scen = tmp_path / "circle.json"
    scen.write_text(json.dumps({**CIRCLE, "duration_s": 2}))
    env = {k: v for k, v in os.environ.items() if k != "LCM_DEFAULT_URL"}
    got: list[int] = []
    listener = threading.Thread(target=lambda: got.extend(_recv_ttls("239.255.76.67", 7667, 6.0)))
    listener.start()
    time.sleep(0.3)
    sim = subprocess.Popen([str(SIM), "live", str(scen), "--bus", "pty"], stdout=subprocess.PIPE,
                           stderr=subprocess.DEVNULL, text=True, env=env)
    ctl = None
    try:
        assert sim.stdout is not None
        pty = sim.stdout.readline().split()[1]
        ctl = subprocess.Popen([str(CTL), "--serial", pty, "--scenario", str(scen)],
                               stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT, env=env)
        sim.communicate(timeout=30)
    finally:
        for p in (ctl, sim):
            if p is not None and p.poll() is None:
                p.kill()
                p.wait()
        listener.join()
    assert len(got) > 50, "no LCM traffic seen on the default group"   # 50 Hz state
    assert set(got) == {0}, sorted(set(got))
