"""The AX-12A bus: the unmodified dynamixel-sdk client (ServoBus) against VirtualServoBus on a pty.

No hardware. Every wait is a deadline loop, and every SDK call is bounded by its own reply
timeout (2 * latency_ms + 2 ms plus the bytes' time), so no test can hang.
"""
import math
import os
import select
import time

import numpy as np
import pytest

from tiltmrac.runtime.flight.servos import RAD_PER_TICK, ServoBus, ServoBusError, error_names
from tiltmrac.runtime.sitl import servos as vs
from tiltmrac.runtime.sitl.servos import VirtualServoBus, make_packet, split_packets

BAUD = 1_000_000
#: Upper bound on one SDK call that waits for a status packet (s): the 34 ms timeout of
#: latency_ms = 16 plus slack for a loaded machine.
CALL_BOUND_S = 0.25


def wait_until(predicate, timeout=2.0, step=0.002):
    """Poll ``predicate`` until true or ``timeout`` (s) passes; returns its last value."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value or time.monotonic() > deadline:
            return value
        time.sleep(step)


@pytest.fixture
def virtual():
    bus = VirtualServoBus().start()
    yield bus
    bus.stop()


def open_bus(virtual, **kw):
    return ServoBus(virtual.port, BAUD, **kw).open()


@pytest.fixture
def bus(virtual):
    b = open_bus(virtual)
    yield b
    b.close()


def poll_n(bus, n):
    """n calls of poll_positions, each bounded in time; the last result."""
    out = None
    for _ in range(n):
        t0 = time.monotonic()
        out = bus.poll_positions()
        assert time.monotonic() - t0 < CALL_BOUND_S
    return out


# -- open ------------------------------------------------------------------------------
def test_open_pings_enables_torque_and_max_speed(virtual, bus):
    assert bus.models == {1: 12, 2: 12, 3: 12, 4: 12}
    for ident in (1, 2, 3, 4):
        assert virtual.read_table(ident, 24) == b"\x01"          # torque enable
        assert virtual.read_table(ident, 32, 2) == b"\x00\x00"  # moving speed 0 = max
    assert bus.errors == {1: 0, 2: 0, 3: 0, 4: 0}


def test_close_turns_torque_off(virtual):
    b = open_bus(virtual)
    b.close()
    assert all(virtual.read_table(i, 24) == b"\x00" for i in (1, 2, 3, 4))
    b.close()  # idempotent


def test_missing_servo_at_open_names_its_id():
    with VirtualServoBus(ids=(1, 2, 4)) as virtual:
        t0 = time.monotonic()
        with pytest.raises(ServoBusError, match=r"servo id 3 does not answer"):
            ServoBus(virtual.port, BAUD).open()
        assert time.monotonic() - t0 < 3 * CALL_BOUND_S + 1.0


def test_missing_port_is_a_clear_error(tmp_path):
    with pytest.raises(ServoBusError, match="cannot open servo port"):
        ServoBus(str(tmp_path / "no-such-tty"), BAUD).open()


def test_loop_calls_need_open():
    b = ServoBus("/dev/null", BAUD)
    with pytest.raises(RuntimeError, match="open"):
        b.write_goals(np.zeros(4))
    with pytest.raises(RuntimeError, match="open"):
        b.poll_positions()


def test_symlinked_port(tmp_path):
    link = str(tmp_path / "servos")
    v = VirtualServoBus().start(link=link)
    try:
        assert v.port == link and os.path.realpath(link).startswith("/dev/pts/")
        ServoBus(link, BAUD).open().close()
    finally:
        v.stop()
    assert not os.path.lexists(link)


def test_symlink_never_replaces_a_file(tmp_path):
    path = tmp_path / "servos"
    path.write_text("keep")
    with pytest.raises(FileExistsError):
        VirtualServoBus().start(link=str(path))
    assert path.read_text() == "keep"


# -- goals -----------------------------------------------------------------------------
def expected_ticks(zero, direction, alpha, limit):
    a = np.clip(alpha, -limit, limit)
    return np.clip(np.rint(np.asarray(zero) + np.asarray(direction) * a / RAD_PER_TICK), 0, 1023)


def test_write_goals_arrive_as_ticks_both_directions(virtual):
    zero, direction = (512, 500, 530, 512), (1, -1, 1, -1)
    b = open_bus(virtual, zero_ticks=zero, direction=direction)
    try:
        alpha = np.array([0.1, 0.1, -0.3, 0.0])
        sent = b.write_goals(alpha)
        want = expected_ticks(zero, direction, alpha, b.limit_rad)
        np.testing.assert_array_equal(sent, want)
        np.testing.assert_array_equal(want, [512 + 20, 500 - 20, 530 - 59, 512])
        assert wait_until(lambda: np.array_equal(virtual.goal_ticks(), want))
    finally:
        b.close()


def test_write_goals_clips_to_limit_and_to_ticks(virtual):
    b = open_bus(virtual, zero_ticks=(512, 512, 1000, 20), limit_rad=math.radians(150))
    try:
        sent = b.write_goals([2.0, -2.0, 1.0, -1.0])
        # 2 rad (391 ticks) is inside 150 deg; 1000 + 196 and 20 - 196 leave 0..1023
        np.testing.assert_array_equal(sent, [512 + 391, 512 - 391, 1023, 0])
        assert wait_until(lambda: np.array_equal(virtual.goal_ticks(), sent))
        b.limit_rad = math.pi / 3
        sent = b.write_goals([2.0, -2.0, 0.0, 0.0])
        np.testing.assert_array_equal(sent[:2], [512 + 205, 512 - 205])
    finally:
        b.close()


def test_write_goals_is_one_sync_write_without_reply(virtual, bus):
    assert wait_until(lambda: virtual.packets_received > 0)
    time.sleep(0.02)
    packets, replies = virtual.packets_received, virtual.replies_sent
    t0 = time.monotonic()
    bus.write_goals([0.2, 0.1, -0.1, -0.2])
    assert time.monotonic() - t0 < 0.01  # no status packet to wait for
    assert wait_until(lambda: virtual.packets_received == packets + 1)
    time.sleep(0.02)
    assert virtual.packets_received == packets + 1 and virtual.replies_sent == replies


def test_non_finite_alpha_keeps_the_previous_goal(virtual, bus):
    first = bus.write_goals([0.1, 0.2, 0.3, 0.4])
    second = bus.write_goals([np.nan, 0.0, np.inf, 0.0])
    assert second[0] == first[0] and second[2] == bus.ticks_for([0, 0, np.pi / 3, 0])[2]
    assert wait_until(lambda: np.array_equal(virtual.goal_ticks(), second))


# -- positions -------------------------------------------------------------------------
def test_poll_positions_round_robin(virtual):
    b = open_bus(virtual, direction=(1, -1, 1, -1), zero_ticks=(512, 512, 500, 520))
    try:
        virtual.set_present_ticks([400, 450, 600, 700])
        first = poll_n(b, 1)
        assert not np.isnan(first[0]) and np.isnan(first[1:]).all()
        alpha = poll_n(b, 3)
        want = np.array([1, -1, 1, -1]) * (np.array([400, 450, 600, 700])
                                           - np.array([512, 512, 500, 520])) * RAD_PER_TICK
        np.testing.assert_allclose(alpha, want, rtol=0, atol=1e-12)
        assert sum(b.comm_failures.values()) == 0 and np.isfinite(b.read_times).all()
    finally:
        b.close()


def test_read_every_skips_calls(virtual):
    b = open_bus(virtual, read_every=2)
    try:
        assert np.isnan(poll_n(b, 6)).sum() == 1  # calls 1, 3, 5 read servos 1, 2, 3
        assert np.isfinite(poll_n(b, 1)).all()
    finally:
        b.close()


def test_overload_on_servo_3_shows_in_errors(virtual, bus):
    virtual.set_error(3, 0x20)
    poll_n(bus, 4)
    assert bus.errors == {1: 0, 2: 0, 3: 0x20, 4: 0}
    assert error_names(bus.errors[3]) == ["overload"]
    virtual.set_error(3, 0)
    poll_n(bus, 4)
    assert bus.errors[3] == 0


def test_error_names_decodes_every_bit():
    assert error_names(0) == []
    assert error_names(0x7F) == ["input voltage", "angle limit", "overheating", "range",
                                 "checksum", "overload", "instruction"]
    assert error_names(0x21) == ["input voltage", "overload"]


@pytest.mark.parametrize("n_bytes", [1, 3])
def test_corrupt_reply_is_counted_and_recovered(virtual, bus, n_bytes):
    virtual.set_present_ticks([500, 510, 520, 530])
    good = poll_n(bus, 4)
    virtual.set_present_ticks([600, 610, 620, 630])
    virtual.corrupt_next_reply(n_bytes)
    t0 = time.monotonic()
    alpha = bus.poll_positions()  # servo 1's reply is corrupt
    assert time.monotonic() - t0 < CALL_BOUND_S
    assert bus.comm_failures == {1: 1, 2: 0, 3: 0, 4: 0}
    assert alpha[0] == good[0] and "servo id 1" in bus.last_error
    alpha = poll_n(bus, 4)
    np.testing.assert_allclose(alpha, (np.array([600, 610, 620, 630]) - 512) * RAD_PER_TICK)
    assert bus.comm_failures[1] == 1


def test_garbage_on_the_line_is_survived(virtual, bus):
    """Bytes no servo sent (noise) arriving before a reply: skipped or counted, never raised."""
    poll_n(bus, 4)
    os.write(virtual._master, b"\x00\xff\x13\xff")  # noise into the client's input queue
    poll_n(bus, 8)
    assert sum(bus.comm_failures.values()) <= 1
    virtual.set_present_ticks([100, 200, 300, 400])
    np.testing.assert_allclose(poll_n(bus, 4), (np.array([100, 200, 300, 400]) - 512) * RAD_PER_TICK)


def test_dropped_replies_time_out_and_the_loop_goes_on(virtual, bus):
    poll_n(bus, 4)
    virtual.set_present_ticks([520, 520, 520, 520])
    virtual.drop_replies(0.1)
    t0, calls = time.monotonic(), 0
    while time.monotonic() - t0 < 0.1:
        alpha = poll_n(bus, 1)  # each call bounded: the SDK's timeout, no exception
        calls += 1
    assert calls >= 2 and sum(bus.comm_failures.values()) >= 2
    assert "no status packet" in bus.last_error
    assert np.isfinite(alpha).all()  # the last good values, not NaN
    # a request sent just before the window closed may be answered late, after the SDK's timeout
    # (a busy machine): the bus recovers within a few polls, then counts no further failure
    deadline = time.monotonic() + 2.0
    while not np.allclose(poll_n(bus, 4), 8 * RAD_PER_TICK) and time.monotonic() < deadline:
        pass
    failures = sum(bus.comm_failures.values())
    alpha = poll_n(bus, 4)
    assert sum(bus.comm_failures.values()) == failures
    np.testing.assert_allclose(alpha, 8 * RAD_PER_TICK)


def test_port_gone_never_raises(virtual):
    b = open_bus(virtual)
    virtual.stop()
    for _ in range(4):
        poll_n(b, 1)
        b.write_goals(np.zeros(4))
    assert sum(b.comm_failures.values()) == 4 and b.write_failures == 4
    b.close()


# -- the virtual bus alone (raw packets on the pty) ------------------------------------
def exchange(virtual, data, timeout=0.5):
    """Write raw bytes to the bus through its slave; the bytes that come back within timeout."""
    fd = os.open(virtual.port, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
    try:
        os.write(fd, data)
        out, deadline = b"", time.monotonic() + timeout
        while time.monotonic() < deadline:
            ready, _, _ = select.select([fd], [], [], 0.05)
            if ready:
                out += os.read(fd, 256)
            elif out:
                break
        return out
    finally:
        os.close(fd)


def test_virtual_bus_checksum_error_and_garbled_header(virtual):
    bad = bytearray(make_packet(2, vs.INST_PING))
    bad[-1] ^= 0x01
    assert exchange(virtual, bytes(bad)) == make_packet(2, vs.ERR_CHECKSUM)
    # garbage with no header: no reply; the packet after it is answered
    assert exchange(virtual, b"\x12\x34\xfe" + make_packet(4, vs.INST_PING)) == make_packet(4, 0)
    assert exchange(virtual, make_packet(9, vs.INST_PING), timeout=0.1) == b""  # not ours
    assert exchange(virtual, make_packet(1, 0x55), timeout=0.2) == make_packet(1, vs.ERR_INSTRUCTION)
    assert exchange(virtual, make_packet(1, vs.INST_READ, bytes([49, 2])), timeout=0.2) \
        == make_packet(1, vs.ERR_RANGE)


def test_virtual_bus_sync_write_and_read(virtual):
    params = bytes([30, 2, 1, 0x10, 0x02, 3, 0xFF, 0x03])
    assert exchange(virtual, make_packet(vs.BROADCAST_ID, vs.INST_SYNC_WRITE, params),
                    timeout=0.1) == b""
    assert wait_until(lambda: list(virtual.goal_ticks()) == [0x210, 512, 0x3FF, 512])
    assert exchange(virtual, make_packet(3, vs.INST_READ, bytes([0, 4]))) \
        == make_packet(3, 0, bytes([12, 0, 24, 3]))


def test_split_packets_keeps_partial_and_resyncs():
    ping = make_packet(1, vs.INST_PING)
    buf = bytearray(b"\x01\xff\xff\xff" + ping[2:] + ping[:3])
    assert split_packets(buf) == [(1, vs.INST_PING, b"", True)]
    assert bytes(buf) == ping[:3]
    buf += ping[3:]
    assert split_packets(buf) == [(1, vs.INST_PING, b"", True)] and not buf
