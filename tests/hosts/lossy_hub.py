#!/usr/bin/env python3
"""A learning Ethernet switch between veth ports that impairs every frame on each link it crosses,
as `tc qdisc ... netem loss L delay D J reorder R` on both ends of every link would: a frame from
port i to port j is impaired on link i (host -> switch) and again on link j (switch -> host); per
crossing it is lost with probability L, else sent after D +- J ms (uniform), or at once with
probability R (netem's reorder). For kernels without sch_netem (tests/hosts/hosts_test.sh).
A port that is down (ip link set ... down: a link cut) passes nothing.
Usage: lossy_hub.py --loss 5 --delay 50 --jitter 10 --reorder 1 --stats FILE PORT...   (run it in
the namespace that holds the ports; SIGTERM ends it and writes the counts to FILE)"""
import argparse
import heapq
import json
import random
import select
import signal
import socket
import time

ETH_P_ALL = 0x0003
PACKET_OUTGOING = 4

ap = argparse.ArgumentParser()
ap.add_argument("--loss", type=float, default=0.0, help="percent per link crossing")
ap.add_argument("--delay", type=float, default=0.0, help="ms per link crossing")
ap.add_argument("--jitter", type=float, default=0.0, help="+- ms, uniform")
ap.add_argument("--reorder", type=float, default=0.0, help="percent sent without delay")
ap.add_argument("--seed", type=int, default=1)
ap.add_argument("--stats", default="")
ap.add_argument("ports", nargs="+")
args = ap.parse_args()
rng = random.Random(args.seed)
socks = {}
for name in args.ports:
    s = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.htons(ETH_P_ALL))
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 8 << 20)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 8 << 20)
    s.bind((name, 0))
    s.setblocking(False)
    socks[name] = s
by_fd = {s.fileno(): n for n, s in socks.items()}
macs = {}  # source MAC -> port
queue = []  # (due, seq, port, frame)
seq = 0
counts = {"frames_in": 0, "lost": 0, "sent": 0, "reordered": 0, "send_errors": 0}
running = True


def stop(*_):
    global running
    running = False


signal.signal(signal.SIGTERM, stop)
signal.signal(signal.SIGINT, stop)


def no_udp_checksum(frame):
    """veth hands AF_PACKET outgoing UDP with its checksum left to the 'hardware' (CHECKSUM_PARTIAL):
    forwarded as is, the receiver drops it. IPv4 allows 0, no checksum: set that."""
    if len(frame) < 42 or frame[12:14] != b"\x08\x00" or frame[23] != 17:
        return frame
    if ((frame[20] & 0x1F) << 8 | frame[21]) != 0:  # not the first fragment: no UDP header
        return frame
    at = 14 + (frame[14] & 0x0F) * 4 + 6
    return frame[:at] + b"\x00\x00" + frame[at + 2:]


def crossing():
    """Delay in s of one link crossing, or None if the frame is lost."""
    if rng.random() * 100 < args.loss:
        counts["lost"] += 1
        return None
    if rng.random() * 100 < args.reorder:
        counts["reordered"] += 1
        return 0.0
    return max(0.0, args.delay + rng.uniform(-args.jitter, args.jitter)) / 1000.0


poller = select.poll()
for s in socks.values():
    poller.register(s.fileno(), select.POLLIN)
while running:
    now = time.monotonic()
    while queue and queue[0][0] <= now:
        _, _, port, frame = heapq.heappop(queue)
        try:
            socks[port].send(frame)
            counts["sent"] += 1
        except OSError:
            counts["send_errors"] += 1  # the port is down: a cut link passes nothing
    timeout = max(0, int((queue[0][0] - time.monotonic()) * 1000)) if queue else 100
    for fd, _ in poller.poll(min(timeout, 100)):
        port = by_fd[fd]
        s = socks[port]
        for _ in range(64):
            try:
                frame, addr = s.recvfrom(65600)
            except BlockingIOError:
                break
            except OSError:
                break
            if addr[2] == PACKET_OUTGOING:
                continue
            counts["frames_in"] += 1
            frame = no_udp_checksum(frame)
            first = crossing()
            if first is None:
                continue
            macs[frame[6:12]] = port
            dst = frame[0:6]
            targets = [macs[dst]] if dst in macs and macs[dst] != port else [p for p in socks if p != port]
            arrive = time.monotonic() + first
            for t in targets:
                second = crossing()
                if second is None:
                    continue
                seq += 1
                heapq.heappush(queue, (arrive + second, seq, t, frame))
if args.stats:
    with open(args.stats, "w") as f:
        json.dump(counts, f)
