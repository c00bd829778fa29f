"""runtime/link/mavlink_link.py: what the link drops, how it reports it, and what it accepts.

Loopback UDP only, ephemeral ports, every wait bounded. Hostile packets come from a raw
pymavlink encoder on a plain socket, so each one is exactly what the test says.
"""
import os
import socket
import struct
import time

import pytest
from pymavlink.dialects.v20 import common as mavlink

from tiltmrac.runtime.link.mavlink_link import SigningKeyError, load_signing_key, open_link, signing_timestamp_now

KEY = bytes(range(32))
OTHER_KEY = bytes(range(100, 132))
AUTOPILOT = (1, 1)
WAIT_S = 2.0


class RawSender:
    """A pymavlink encoder writing to a plain UDP socket aimed at port (its packets are kept in .sent)."""

    def __init__(self, port, src=AUTOPILOT, key=None, timestamp=None, link_id=0):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setblocking(False)
        self.addr = ("127.0.0.1", port)
        self.sent = []
        self.mav = mavlink.MAVLink(self, srcSystem=src[0], srcComponent=src[1])
        if key is not None:
            self.mav.signing.secret_key = key
            self.mav.signing.sign_outgoing = True
            self.mav.signing.link_id = link_id
            self.mav.signing.timestamp = signing_timestamp_now() if timestamp is None else timestamp

    def write(self, buf):
        self.sent.append(bytes(buf))
        self.sock.sendto(buf, self.addr)

    def raw(self, buf):
        self.sock.sendto(buf, self.addr)

    def heartbeat(self):
        self.mav.heartbeat_send(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_GENERIC, 0, 0, 0)

    def received_anything(self):
        try:
            self.sock.recvfrom(65535)
            return True
        except BlockingIOError:
            return False

    def close(self):
        self.sock.close()


class Recorder:
    """on_reject callback that keeps (reason, msg_type, src), once per packet reported."""

    def __init__(self):
        self.calls = []

    def __call__(self, reason, msg_type, src, count=1):
        self.calls += [(reason, msg_type, tuple(src))] * count


def drain(link, until, timeout=WAIT_S):
    """Poll link until until(accepted, link) is true or timeout; returns every accepted message."""
    got, deadline = [], time.monotonic() + timeout
    while time.monotonic() < deadline:
        got += link.poll()
        if until(got, link):
            return got
        time.sleep(0.001)
    return got


def rejected_total(link):
    return sum(link.rejected.values())


@pytest.fixture
def secure():
    """A companion link on an ephemeral loopback port that requires signing with KEY and accepts (1, 1)."""
    rec = Recorder()
    link = open_link("udpin:127.0.0.1:0", source_system=245, source_component=191, allowed=[AUTOPILOT],
                     signing_key=KEY, require_signing=True, on_reject=rec)
    senders = []

    def sender(**kw):
        s = RawSender(link.address[1], **kw)
        senders.append(s)
        return s

    yield link, rec, sender
    link.close()
    for s in senders:
        s.close()


@pytest.fixture
def plain():
    """A companion link without signing that accepts (1, 1)."""
    rec = Recorder()
    link = open_link("udpin:127.0.0.1:0", source_system=245, source_component=191, allowed=[AUTOPILOT],
                     on_reject=rec)
    senders = []

    def sender(**kw):
        s = RawSender(link.address[1], **kw)
        senders.append(s)
        return s

    yield link, rec, sender
    link.close()
    for s in senders:
        s.close()


def expect_one_rejection(link, rec, reason, msg_type, src):
    got = drain(link, lambda g, lk: rejected_total(lk) >= 1)
    assert got == []
    assert link.rejected[reason] == 1 and rejected_total(link) == 1
    assert rec.calls == [(reason, msg_type, src)]


# ------------------------------------------------------------------ signing
def test_properly_signed_packet_is_accepted(secure):
    link, rec, sender = secure
    sender(key=KEY).heartbeat()
    got = drain(link, lambda g, lk: g)
    assert [m.get_type() for m in got] == ["HEARTBEAT"] and got[0].get_signed()
    assert rec.calls == [] and rejected_total(link) == 0


def test_unsigned_packet_is_dropped_and_reported(secure):
    link, rec, sender = secure
    sender().heartbeat()
    expect_one_rejection(link, rec, "unsigned", "HEARTBEAT", AUTOPILOT)


def test_packet_signed_with_another_key_is_dropped_and_reported(secure):
    link, rec, sender = secure
    sender(key=OTHER_KEY).heartbeat()
    expect_one_rejection(link, rec, "bad_signature", "HEARTBEAT", AUTOPILOT)


def test_replayed_signed_packet_is_dropped(secure):
    link, rec, sender = secure
    s = sender(key=KEY)
    s.heartbeat()
    assert len(drain(link, lambda g, lk: g)) == 1
    s.raw(s.sent[0])                                   # the same bytes again
    expect_one_rejection(link, rec, "stale_signature", "HEARTBEAT", AUTOPILOT)


def test_forged_future_timestamp_does_not_lock_out_the_genuine_stream(secure):
    """A bad signature must not advance the stream's timestamp (pymavlink's own check records it first)."""
    link, rec, sender = secure
    future = signing_timestamp_now() + 10 ** 12
    sender(key=OTHER_KEY, timestamp=future).heartbeat()
    drain(link, lambda g, lk: rejected_total(lk) >= 1)
    assert link.rejected["bad_signature"] == 1
    sender(key=KEY).heartbeat()
    got = drain(link, lambda g, lk: g)
    assert [m.get_type() for m in got] == ["HEARTBEAT"]


def test_unsigned_is_accepted_when_signing_is_not_required():
    link = open_link("udpin:127.0.0.1:0", source_system=245, source_component=191, allowed=[AUTOPILOT],
                     signing_key=KEY)
    try:
        good, bad, bare = (RawSender(link.address[1], key=KEY), RawSender(link.address[1], key=OTHER_KEY),
                           RawSender(link.address[1]))
        for s in (good, bad, bare):
            s.heartbeat()
        got = drain(link, lambda g, lk: len(g) + rejected_total(lk) >= 3)
        assert sorted(m.get_signed() for m in got) == [False, True]
        assert link.rejected["bad_signature"] == 1       # a wrong signature is never accepted
    finally:
        link.close()


def test_two_links_with_the_same_key_talk_signed_both_ways():
    comp = open_link("udpin:127.0.0.1:0", source_system=245, source_component=191, allowed=[AUTOPILOT],
                     signing_key=KEY, require_signing=True)
    ap = open_link(f"udpout:127.0.0.1:{comp.address[1]}", source_system=1, source_component=1,
                   allowed=[(245, 191)], signing_key=KEY, require_signing=True)
    try:
        ap.send(ap.mav.heartbeat_encode(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_GENERIC, 0, 0, 0))
        assert drain(comp, lambda g, lk: g)[0].get_signed()
        comp.send(comp.mav.heartbeat_encode(mavlink.MAV_TYPE_ONBOARD_CONTROLLER, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0))
        assert drain(ap, lambda g, lk: g)[0].get_signed()
        assert rejected_total(comp) == rejected_total(ap) == 0
    finally:
        comp.close()
        ap.close()


# ------------------------------------------------------------------ sources
@pytest.mark.parametrize("src", [(2, 1), (1, 2)], ids=["foreign-system", "foreign-component"])
def test_foreign_source_is_dropped_and_reported(secure, src):
    link, rec, sender = secure
    sender(src=src, key=KEY).heartbeat()
    expect_one_rejection(link, rec, "foreign_source", "HEARTBEAT", src)


@pytest.mark.parametrize("src", [(2, 1), (1, 2)], ids=["foreign-system", "foreign-component"])
def test_foreign_source_is_dropped_without_signing(plain, src):
    link, rec, sender = plain
    sender(src=src).heartbeat()
    expect_one_rejection(link, rec, "foreign_source", "HEARTBEAT", src)


def test_udpin_replies_only_to_an_accepted_peer(plain):
    """A sender whose packets were dropped never becomes the peer the link writes to."""
    link, rec, sender = plain
    intruder, autopilot = sender(src=(9, 9)), sender()
    intruder.heartbeat()
    drain(link, lambda g, lk: rejected_total(lk) >= 1)
    link.send(link.mav.heartbeat_encode(mavlink.MAV_TYPE_ONBOARD_CONTROLLER, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0))
    assert link.transport.unsent == 1                 # no accepted peer yet: nothing went out
    autopilot.heartbeat()
    assert len(drain(link, lambda g, lk: g)) == 1
    link.send(link.mav.heartbeat_encode(mavlink.MAV_TYPE_ONBOARD_CONTROLLER, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0))
    deadline = time.monotonic() + WAIT_S
    while not autopilot.received_anything() and time.monotonic() < deadline:
        time.sleep(0.001)
    assert time.monotonic() < deadline
    assert not intruder.received_anything()


# ------------------------------------------------------------------ malformed packets
def test_bad_crc_is_dropped_and_reported(plain):
    link, rec, sender = plain
    s = sender()
    buf = bytearray(s.mav.heartbeat_encode(mavlink.MAV_TYPE_QUADROTOR, 0, 0, 0, 0).pack(s.mav))
    buf[-1] ^= 0xFF                                    # the CRC's high byte
    s.raw(bytes(buf))
    expect_one_rejection(link, rec, "bad_crc", "HEARTBEAT", AUTOPILOT)


def test_unknown_message_id_is_dropped(plain):
    """An id outside the dialect: pymavlink would return it without checking CRC or signature."""
    link, rec, sender = plain
    msg_id, payload = 60123, b"\x01\x02\x03"
    header = struct.pack("<BBBBBBBHB", 253, len(payload), 0, 0, 0, 1, 1, msg_id & 0xFFFF, msg_id >> 16)
    sender().raw(header + payload + b"\x00\x00")
    expect_one_rejection(link, rec, "unknown_message", f"UNKNOWN_{msg_id}", AUTOPILOT)


def test_truncated_and_garbage_datagrams_are_dropped(plain):
    link, rec, sender = plain
    s = sender()
    full = s.mav.heartbeat_encode(mavlink.MAV_TYPE_QUADROTOR, 0, 0, 0, 0).pack(s.mav)
    s.raw(full[:-3])                                   # a packet cut short
    s.raw(b"\x00garbage")                              # no MAVLink start byte at all
    drain(link, lambda g, lk: rejected_total(lk) >= 2)
    assert link.rejected["bad_data"] + link.rejected["dropped"] == 2       # "dropped": by the socket filter
    s.raw(full)                                        # the parser is clean again
    assert len(drain(link, lambda g, lk: g)) == 1


# ------------------------------------------------------------------ binding and options
@pytest.mark.parametrize("url", ["udpin:0.0.0.0:0", "udpout:10.0.0.1:14550"])
def test_non_loopback_address_is_refused_without_allow_remote(url):
    with pytest.raises(PermissionError, match="allow_remote"):
        open_link(url, source_system=245, source_component=191, allowed=[AUTOPILOT])


@pytest.mark.parametrize("url", ["serial:", "udp:127.0.0.1:14550", "udpin:127.0.0.1", "udpin::14550"])
def test_malformed_urls_are_refused(url):
    with pytest.raises(ValueError):
        open_link(url, source_system=245, source_component=191, allowed=[AUTOPILOT])


def test_require_signing_needs_a_key_and_allowed_must_not_be_empty():
    with pytest.raises(ValueError, match="signing_key"):
        open_link("udpin:127.0.0.1:0", source_system=245, source_component=191, allowed=[AUTOPILOT],
                  require_signing=True)
    with pytest.raises(ValueError, match="allowed"):
        open_link("udpin:127.0.0.1:0", source_system=245, source_component=191, allowed=[])


def test_bound_port_is_exclusive():
    """No SO_REUSEADDR: a second bind of the same port fails instead of sharing its packets."""
    first = open_link("udpin:127.0.0.1:0", source_system=245, source_component=191, allowed=[AUTOPILOT])
    try:
        with pytest.raises(OSError):
            open_link(f"udpin:127.0.0.1:{first.address[1]}", source_system=245, source_component=191,
                      allowed=[AUTOPILOT])
    finally:
        first.close()


# ------------------------------------------------------------------ key files
def write_key(tmp_path, data, mode=0o600):
    p = tmp_path / "key"
    p.write_bytes(data)
    os.chmod(p, mode)
    return p


def test_load_signing_key_raw_and_hex(tmp_path):
    assert load_signing_key(write_key(tmp_path, KEY)) == KEY
    assert load_signing_key(write_key(tmp_path, KEY.hex().encode() + b"\n")) == KEY


@pytest.mark.parametrize("data, match", [(b"short", "5 bytes"), (b"zz" * 32, "not hexadecimal"),
                                         (bytes(33), "33 bytes")])
def test_load_signing_key_wrong_content(tmp_path, data, match):
    with pytest.raises(SigningKeyError, match=match):
        load_signing_key(write_key(tmp_path, data))


def test_load_signing_key_refuses_a_key_others_can_read(tmp_path):
    p = write_key(tmp_path, KEY, 0o644)
    with pytest.raises(SigningKeyError, match="chmod 600"):
        load_signing_key(p)
    assert load_signing_key(p, check_permissions=False) == KEY


def test_load_signing_key_missing_file(tmp_path):
    with pytest.raises(SigningKeyError, match="cannot read"):
        load_signing_key(tmp_path / "absent")


def test_open_link_takes_a_key_path(tmp_path):
    link = open_link("udpin:127.0.0.1:0", source_system=245, source_component=191, allowed=[AUTOPILOT],
                     signing_key=write_key(tmp_path, KEY), require_signing=True)
    try:
        assert link.signing and link.mav.signing.secret_key == KEY
    finally:
        link.close()


def test_a_bad_signing_key_is_a_rejected_input(tmp_path):
    """SigningKeyError is the schema's InputError (one error base for a configuration and the
    files it names): source and reason apart, the message as before, picklable by its parts."""
    import pickle

    from tiltmrac.runtime.core.schema import InputError
    with pytest.raises(InputError) as info:
        load_signing_key(write_key(tmp_path, b"short"))
    err = info.value
    assert isinstance(err, SigningKeyError)
    assert (err.key, err.source) == (None, f"signing key {tmp_path / 'key'}")
    assert str(err) == f"signing key {tmp_path / 'key'}: 5 bytes; expected 32 raw bytes or 64 hexadecimal characters"
    assert str(pickle.loads(pickle.dumps(err))) == str(err)
