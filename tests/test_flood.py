"""A flood of datagrams at the companion's MAVLink ports must not ground the vehicle (docs/flying.md, Floods).

Unit tests: the header screen, the per-poll drain budget, liveness judged by any accepted packet,
and the rate-limited event tally; then one end-to-end flight (sitl + fly on loopback, ports of
their own) through 10,000 random datagrams sent from a third process, which must complete.
"""
import json
import random
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tiltmrac.runtime.flight import app
from tiltmrac.runtime.flight.autopilot import MavlinkAutopilot
from tiltmrac.runtime.flight.flightlog import EVENTS, EventTally, FlightRecorder, read_events
from tiltmrac.runtime.flight.thrust_map import ThrustMap
from tiltmrac.runtime.link.mavlink_link import MAX_DATAGRAMS_PER_POLL, mavlink, open_link, screen

ROOT = Path(__file__).resolve().parents[1]
FLOODER = str(ROOT / "tests" / "flooder.py")
COMPANION, AUTOPILOT = (245, 191), (1, 1)
ALLOWED = frozenset([AUTOPILOT])
pytestmark = pytest.mark.filterwarnings("ignore::tiltmrac.runtime.params.ParameterWarning")


def packet(src=AUTOPILOT, signed_key=None):
    """One HEARTBEAT packet (bytes) from src, signed with signed_key when given."""
    mav = mavlink.MAVLink(None, srcSystem=src[0], srcComponent=src[1])
    if signed_key is not None:
        mav.signing.secret_key, mav.signing.sign_outgoing, mav.signing.timestamp = signed_key, True, 1
    return mav.heartbeat_encode(mavlink.MAV_TYPE_QUADROTOR, 0, 0, 0, 0).pack(mav)


def junk(n, seed=1):
    rng = random.Random(seed)
    return [rng.randbytes(rng.randint(1, 280)) for _ in range(n)]


@pytest.fixture
def link():
    lk = open_link("udpin:127.0.0.1:0", source_system=COMPANION[0], source_component=COMPANION[1],
                   allowed=[AUTOPILOT])
    yield lk
    lk.close()


@pytest.fixture
def sender(link):
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    yield lambda data: s.sendto(data, link.address)
    s.close()


def drain_until(link, n_datagrams, timeout=5.0):
    """Poll until n_datagrams were read or rejected (the socket filter's drops included)."""
    out, deadline = [], time.monotonic() + timeout
    while sum(link.rejected.values()) + link.received < n_datagrams and time.monotonic() < deadline:
        out += link.poll()
    return out


def foreign(n):
    """n whole packets from a source the link does not accept: they pass the socket filter."""
    return [packet(src=(9, 9))] * n


# ------------------------------------------------------------------ the header screen
def test_screen_passes_whole_packets_from_an_allowed_source():
    one = packet()
    assert screen(one, ALLOWED) is None
    assert screen(one + packet(src=(9, 9)), ALLOWED) is None             # one of them is ours: parse them all
    assert screen(packet(signed_key=bytes(32)), ALLOWED) is None          # the 13 signature bytes counted


def test_screen_drops_what_is_not_whole_packets_or_not_ours():
    one = packet()
    assert screen(one[:-1], ALLOWED) == ("bad_data", 1)                   # cut short
    assert screen(one + b"\x00", ALLOWED) == ("bad_data", 1)             # a byte too many
    assert screen(b"", ALLOWED) == ("bad_data", 1)
    assert screen(b"\x00garbage", ALLOWED) == ("bad_data", 1)
    assert screen(packet(src=(9, 9)) * 3, ALLOWED) == ("foreign_source", 3)
    rejected = sum(screen(d, ALLOWED) is not None for d in junk(10_000))
    assert rejected >= 9_990                                               # random bytes almost never pass


def test_junk_never_reaches_the_full_parse(link, sender):
    """The socket filter drops random datagrams in the kernel (counted as "dropped"), the screen the
    few that pass it, before pymavlink parses them (the parse costs ~10x the screen)."""
    calls = []
    parse = link.mav.parse_char
    link.mav.parse_char = lambda data: calls.append(len(data)) or parse(data)
    for d in junk(300):
        sender(d)
    drain_until(link, 300)
    assert link.transport.filtered
    assert link.rejected["dropped"] >= 280 and link.datagrams <= 20                # never reached user space
    assert sum(link.rejected.values()) == 300 and len(calls) <= 2                   # at most a rare lucky header


def test_socket_filter_keeps_whole_packets_only(link, sender):
    one = packet()
    for d in (one[:-1], b"\xfd", b"\x00" * 40, one, one + packet(src=(9, 9)), packet(signed_key=bytes(32))):
        sender(d)
    got = drain_until(link, 6)
    assert [m.get_type() for m in got] == ["HEARTBEAT"] * 3 and link.rejected["dropped"] == 3


# ------------------------------------------------------------------ the drain budget
def test_one_poll_reads_at_most_its_count_budget(link, sender):
    for d in foreign(200):
        sender(d)
    time.sleep(0.05)
    link.poll(budget_s=1.0, max_datagrams=50)
    assert link.datagrams == 50 and link.budget_hits == 1
    link.poll(budget_s=1.0, max_datagrams=1000)
    assert link.datagrams == 200


def test_one_poll_stops_at_its_time_budget(link, sender):
    """A backlog bigger than one poll can read: the poll returns after its budget plus one datagram."""
    for d in foreign(MAX_DATAGRAMS_PER_POLL * 2):
        sender(d)
    time.sleep(0.05)
    t = time.monotonic()
    link.poll(budget_s=0.0)
    assert link.datagrams == 1 and time.monotonic() - t < 0.05
    link.poll(budget_s=1e-3)
    assert 1 < link.datagrams < MAX_DATAGRAMS_PER_POLL * 2 and link.budget_hits == 2


def test_genuine_packet_behind_a_backlog_gets_through(link, sender):
    """400 datagrams queued before the genuine one (the kernel's default buffer holds 256)."""
    for d in foreign(400):
        sender(d)
    sender(packet())
    got = []
    deadline = time.monotonic() + 5.0
    while not got and time.monotonic() < deadline:
        got = link.poll()
    assert [m.get_type() for m in got] == ["HEARTBEAT"]
    assert link.transport.rcvbuf >= 2 * 212992                              # asked for more than the default


# ------------------------------------------------------------------ liveness
def test_liveness_is_any_accepted_packet_from_the_autopilot(link):
    """ATTITUDE alone keeps the autopilot alive (link_age); foreign or rejected packets never do."""
    far = open_link(f"udpout:127.0.0.1:{link.address[1]}", source_system=1, source_component=1, allowed=[COMPANION])
    foreign = open_link(f"udpout:127.0.0.1:{link.address[1]}", source_system=1, source_component=2,
                        allowed=[COMPANION])
    ap = MavlinkAutopilot(link, ThrustMap(10.0), *AUTOPILOT)
    try:
        assert ap.link_age(0.0) == float("inf")
        foreign.send(foreign.mav.attitude_encode(1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
        raw = bytearray(far.mav.heartbeat_encode(2, 0, 0, 0, 0).pack(far.mav))
        raw[-1] ^= 0xFF                                                     # a bad CRC
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.sendto(bytes(raw), link.address)
        deadline = time.monotonic() + 2.0
        while link.rejected["foreign_source"] + link.rejected["bad_crc"] < 2 and time.monotonic() < deadline:
            ap.update(1.0)
        assert ap.link_age(1.5) == float("inf")
        far.send(far.mav.attitude_encode(1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
        while ap.attitude is None and time.monotonic() < deadline:
            ap.update(2.0)
        assert ap.link_age(2.5) == pytest.approx(0.5) and ap.heartbeat_age(2.5) == float("inf")
    finally:
        far.close()
        foreign.close()


# ------------------------------------------------------------------ the rate-limited tally
class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def test_tally_writes_the_first_at_once_then_one_line_per_period_with_counts():
    clock, lines = Clock(), []
    tally = EventTally(lambda kind, **f: lines.append((kind, f)), "rejected", period_s=1.0, clock=clock)
    for k in range(10_000):                                 # 10,000 in 0.5 s on two keys
        clock.t = k * 0.5e-4
        tally.note({"link": "mocap" if k % 2 else "autopilot", "reason": "bad_data"}, src=[k, k])
    assert [f["count"] for _, f in lines] == [1, 1]         # each key's first, at once
    tally.flush_due()
    assert len(lines) == 2                                  # not a period yet
    clock.t = 1.2
    tally.flush_due()
    assert sorted(f["count"] for _, f in lines[2:]) == [4999, 4999] and all(f["total"] == 5000 for _, f in lines[2:])
    assert lines[-1][1]["src"] == [9999, 9999] or lines[-2][1]["src"] == [9999, 9999]   # the newest sample
    clock.t = 2.3
    tally.note({"link": "mocap", "reason": "bad_data"})     # a period after the last line: at once
    tally.note({"link": "mocap", "reason": "bad_data"})
    tally.flush()
    assert [f["count"] for _, f in lines[4:]] == [1, 1] and lines[-1][1]["total"] == 5002
    assert sum(tally.totals.values()) == 10_002 and len(lines) == 6


def test_recorder_flushes_tallies_in_the_background_and_at_close(tmp_path):
    rec = FlightRecorder(tmp_path / "run", law="crmrac", scenario_name="t", T_max=10.0)
    tally = rec.tally("rejected", period_s=0.1)
    for _ in range(1000):
        tally.note({"link": "autopilot", "reason": "bad_data"})
    time.sleep(0.3)                                          # the watch thread writes the waiting count
    events = read_events(tmp_path / "run" / EVENTS)
    assert [e["count"] for e in events] == [1, 999]
    tally.note({"link": "autopilot", "reason": "bad_data"})
    tally.note({"link": "autopilot", "reason": "bad_data"})
    rec.close(completed=True, summary={})
    events = read_events(tmp_path / "run" / EVENTS)
    assert sum(e["count"] for e in events) == 1002 and events[-1]["total"] == 1002


# ------------------------------------------------------------------ end to end
def test_a_flight_through_a_flood_completes(tmp_path):
    """sitl + fly on loopback; 10,000 random datagrams at both MAVLink ports within 0.5 s from a
    third process at t ~ 3 s of a 6 s mission: the mission completes and lands, no failsafe, every
    rejection counted, events.jsonl stays small."""
    from test_flying_e2e import CONFIG, Sitl

    sitl = Sitl(tmp_path, 20.0)
    try:
        flooder = subprocess.Popen([sys.executable, "-c", _FLOOD_LATER.format(
            flooder=FLOODER, ports=f"{sitl.ap_port},{sitl.mc_port}")], stdout=subprocess.PIPE, text=True)
        out = tmp_path / "flight"
        summary = app.fly(CONFIG, sitl.fly_overrides(duration_s=6.0), out=str(out), print_fn=lambda *a: None)
        sent = int(flooder.communicate(timeout=30)[0].split()[-1])
        sitl_summary, _ = sitl.finish()
    finally:
        sitl.kill()
    assert sent == 10_000
    assert summary["final_mode"] == "done" and summary["failsafe_bits"] == 0, summary
    assert summary["outcome"] == "OK" and sitl_summary["outcome"] == "landed"
    assert summary["rejected_packets"] >= 1000                  # read and counted, not lost unseen
    events = read_events(out / EVENTS)
    assert (out / EVENTS).stat().st_size < 20_000 and sum(e["kind"] == "rejected" for e in events) <= 40
    run = json.loads((out / "run.json").read_text())
    assert sum(sum(v.values()) for v in run["summary"]["rejected"].values()) == summary["rejected_packets"]


# The flooder starts when the mission flies (the first ATTITUDE-driven command is ~1 s after fly starts).
_FLOOD_LATER = """
import runpy, sys, time
time.sleep(4.0)
sys.argv = ["flooder", "{ports}", "10000", "0.5"]
runpy.run_path("{flooder}", run_name="__main__")
"""
