"""runtime/link/mavlink_link.py over a serial line: ``serial:PATH[:BAUD]`` and the SITL's ``pty:PATH``.

A serial line is a byte stream: a packet may arrive in pieces and between packets there may be
noise. Both ends here are the project's own links over a pseudo-terminal pair (the pty end makes it,
the serial end opens it with pyserial), so these are the bytes a Pixhawk's USB port would carry.
Every wait is bounded.
"""
import os
import time

import pytest
from pymavlink.dialects.v20 import common as mavlink

from tiltmrac.runtime.link.mavlink_link import SERIAL_BAUD, Endpoint, open_link, parse_url

AUTOPILOT, COMPANION = (1, 1), (245, 191)
WAIT_S = 2.0


def poll_until(link, n, wait_s=WAIT_S):
    """Messages the link accepts until n have come or wait_s passed."""
    got, t_end = [], time.monotonic() + wait_s
    while len(got) < n and time.monotonic() < t_end:
        link.wait_readable(0.05)
        got += link.poll()
    return got


@pytest.fixture
def pair(tmp_path):
    """(autopilot end: pty:PATH, companion end: serial:PATH:921600, the link path)."""
    path = str(tmp_path / "autopilot")
    ap = open_link(f"pty:{path}", source_system=AUTOPILOT[0], source_component=AUTOPILOT[1], allowed=[COMPANION])
    comp = open_link(f"serial:{path}:{SERIAL_BAUD}", source_system=COMPANION[0], source_component=COMPANION[1],
                     allowed=[AUTOPILOT])
    yield ap, comp, path
    comp.close()
    ap.close()


def attitude(link, t_ms=10):
    return link.mav.attitude_encode(t_ms, 0.1, -0.2, 0.3, 0.01, 0.02, 0.03)


def test_urls_parse_to_paths_and_baud_rates():
    assert parse_url("serial:/dev/ttyACM0:921600") == Endpoint("serial", path="/dev/ttyACM0", baud=921600)
    assert parse_url("serial:/dev/ttyACM0") == Endpoint("serial", path="/dev/ttyACM0", baud=SERIAL_BAUD)
    assert parse_url("serial:/dev/serial/by-id/usb-PX4:57600").baud == 57600
    assert parse_url("pty:/tmp/x") == Endpoint("pty", path="/tmp/x", baud=SERIAL_BAUD)
    assert parse_url("serial:/dev/ttyACM0:921600").stream and not parse_url("udpin:127.0.0.1:0").stream


@pytest.mark.parametrize("url, why", [("serial:", "no path"), ("serial::921600", "no path"),
                                      ("serial:/dev/ttyACM0:0", "out of range"), ("pty:/tmp/x:9600", "no baud"),
                                      ("tcp:127.0.0.1:5760", "expected udpin")])
def test_bad_serial_urls_name_the_problem(url, why):
    with pytest.raises(ValueError, match=why):
        parse_url(url)


def test_messages_cross_both_ways(pair):
    ap, comp, path = pair
    assert os.path.islink(path)
    ap.send(attitude(ap))
    ap.send(ap.mav.heartbeat_encode(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_GENERIC, 0, 0, 0))
    got = poll_until(comp, 2)
    assert [m.get_type() for m in got] == ["ATTITUDE", "HEARTBEAT"]
    assert got[0].pitch == pytest.approx(-0.2)
    comp.send(comp.mav.set_actuator_control_target_encode(1, 0, 1, 1, [0.5] * 4 + [0.0] * 4))
    back = poll_until(ap, 1)
    assert [m.get_type() for m in back] == ["SET_ACTUATOR_CONTROL_TARGET"]
    assert list(back[0].controls[:4]) == pytest.approx([0.5] * 4)


def test_a_packet_in_pieces_is_taken_when_its_last_byte_comes(pair):
    """A datagram link rejects a cut packet; a stream keeps it for the next read."""
    ap, comp, _ = pair
    buf = attitude(ap, t_ms=42).pack(ap.mav)
    os.write(ap.transport.fd, buf[:7])
    assert poll_until(comp, 1, wait_s=0.2) == []
    os.write(ap.transport.fd, buf[7:])
    got = poll_until(comp, 1)
    assert [(m.get_type(), m.time_boot_ms) for m in got] == [("ATTITUDE", 42)]
    assert comp.rejected["bad_data"] == 0


def test_noise_between_packets_is_rejected_and_the_next_packet_still_comes(pair):
    ap, comp, _ = pair
    os.write(ap.transport.fd, bytes(range(1, 40)))            # no start byte (0xFD, 0xFE) among them
    ap.send(attitude(ap, t_ms=7))
    got = poll_until(comp, 1)
    assert [(m.get_type(), m.time_boot_ms) for m in got] == [("ATTITUDE", 7)]
    assert comp.rejected["bad_data"] >= 1


def test_a_corrupted_packet_is_a_crc_failure_and_the_stream_resynchronizes(pair):
    ap, comp, _ = pair
    bad = bytearray(attitude(ap, t_ms=1).pack(ap.mav))
    bad[15] ^= 0xFF
    os.write(ap.transport.fd, bytes(bad))
    ap.send(attitude(ap, t_ms=2))
    got = poll_until(comp, 1)
    assert [m.time_boot_ms for m in got] == [2]
    assert comp.rejected["bad_crc"] == 1


def test_foreign_sources_are_dropped_on_a_serial_link_too(pair):
    ap, comp, path = pair
    other = mavlink.MAVLink(None, srcSystem=77, srcComponent=1)
    os.write(ap.transport.fd, attitude(ap).pack(other))
    ap.send(attitude(ap, t_ms=3))
    got = poll_until(comp, 1)
    assert [m.time_boot_ms for m in got] == [3]
    assert comp.rejected["foreign_source"] == 1


def test_the_pty_link_goes_with_its_link(tmp_path):
    path = str(tmp_path / "ap")
    ap = open_link(f"pty:{path}", source_system=1, source_component=1, allowed=[COMPANION])
    assert os.path.islink(path)
    ap.close()
    assert not os.path.lexists(path)


def test_a_pty_never_replaces_a_file(tmp_path):
    path = tmp_path / "ap"
    path.write_text("keep me")
    with pytest.raises(FileExistsError, match="not a symlink"):
        open_link(f"pty:{path}", source_system=1, source_component=1, allowed=[COMPANION])
    assert path.read_text() == "keep me"


def test_a_missing_device_is_one_clear_error(tmp_path):
    with pytest.raises(OSError, match="cannot open"):
        open_link(f"serial:{tmp_path / 'ttyACM9'}", source_system=245, source_component=191, allowed=[AUTOPILOT])


def test_a_second_opener_of_the_port_is_refused(pair):
    """exclusive: two companions writing one autopilot port interleave their packets' bytes."""
    _, _, path = pair
    with pytest.raises(OSError, match="cannot open"):
        open_link(f"serial:{path}", source_system=245, source_component=191, allowed=[AUTOPILOT])


CONFIG = os.path.join(os.path.dirname(__file__), "..", "configs", "fly_sitl.toml")


def test_fly_takes_a_serial_autopilot(pair):
    from tiltmrac.runtime.flight.config import load_fly_config

    _, _, path = pair
    cfg = load_fly_config(CONFIG, [f'autopilot.url="serial:{path}:921600"'])
    assert cfg["autopilot"]["url"] == f"serial:{path}:921600"


@pytest.mark.parametrize("key, url, why", [
    ("autopilot.url", "serial:{tmp}/ttyACM9", "no such device"),
    ("autopilot.url", "pty:{tmp}/ap", "fly opens it as serial:"),
    ("mocap.url", "serial:{tmp}/ap", "motion capture comes over UDP"),
])
def test_fly_names_the_key_of_a_bad_serial_url(tmp_path, key, url, why):
    from tiltmrac.runtime.flight.config import FlyConfigError, load_fly_config

    with pytest.raises(FlyConfigError, match=why) as err:
        load_fly_config(CONFIG, [f'{key}="{url.format(tmp=tmp_path)}"'])
    assert err.value.key == key
