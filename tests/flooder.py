"""A flood of random UDP datagrams from a process of its own, for the flood tests and measurements.

``python tests/flooder.py PORT[,PORT...] N SECONDS [SEED]`` sends N datagrams of random bytes
(1..280 bytes each: the sizes MAVLink 2 packets have) spread evenly over SECONDS of wall time,
round robin over the loopback ports, then prints how many it sent.
"""
import random
import socket
import sys
import time

MAX_LEN = 280


def flood(ports, n, seconds, seed=0):
    """Send n random datagrams to 127.0.0.1:ports (round robin) over seconds s; returns the number sent."""
    rng = random.Random(seed)
    sent = 0
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        start = time.monotonic()
        for k in range(n):
            lag = start + k * seconds / n - time.monotonic()
            if lag > 0.001:
                time.sleep(lag)
            data = rng.randbytes(rng.randint(1, MAX_LEN))
            try:
                s.sendto(data, ("127.0.0.1", ports[k % len(ports)]))
                sent += 1
            except OSError:                           # ICMP port unreachable from an earlier datagram
                pass
    return sent


if __name__ == "__main__":
    ports = [int(p) for p in sys.argv[1].split(",")]
    print(flood(ports, int(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4]) if len(sys.argv) > 4 else 0))
