"""The PX4 uXRCE-DDS wire: golden XCDR1 bytes of every px4_msgs type, PX4's topic names, and QoS
matching against PX4's readers and writers on loopback (runtime/link/px4_msgs.py, runtime/link/dds.py).

The expected bytes are computed here from the field lists of PX4/px4_msgs ``msg/*.msg``
(release/1.15, 1.16, 1.17), written out again below, with the XCDR1 rules written out in
``xcdr1``: the 4-byte encapsulation header CDR_LE ``00 01 00 00``, then each field little
endian at an offset from the payload's start that is a multiple of its primitive's size (1, 2,
4 or 8), arrays as their elements, bool as one byte. Cyclone's serializer is only what is tested.
"""
import json
import math
import os
import struct
import subprocess
import sys
import textwrap
import time

import pytest
from cyclonedds.idl import types as t

from tiltmrac.runtime.link import dds, px4_msgs

HEADER = bytes([0x00, 0x01, 0x00, 0x00])     # CDR_LE (PLAIN_CDR, little endian), options 0

# (field, struct format, array length or None) in .msg order: Q uint64, q int64, I uint32,
# i int32, H uint16, B uint8, b int8, ? bool, f float32, d float64
FIELDS = {
    "OffboardControlMode": [("timestamp", "Q", None)] + [
        (n, "?", None) for n in ("position", "velocity", "acceleration", "attitude", "body_rate",
                                 "thrust_and_torque", "direct_actuator")],
    "ActuatorMotors": [("timestamp", "Q", None), ("timestamp_sample", "Q", None),
                       ("reversible_flags", "H", None), ("control", "f", 12)],
    "ActuatorServos": [("timestamp", "Q", None), ("timestamp_sample", "Q", None), ("control", "f", 8)],
    "VehicleCommand": [("timestamp", "Q", None), ("param1", "f", None), ("param2", "f", None),
                       ("param3", "f", None), ("param4", "f", None), ("param5", "d", None),
                       ("param6", "d", None), ("param7", "f", None), ("command", "I", None),
                       ("target_system", "B", None), ("target_component", "B", None),
                       ("source_system", "B", None), ("source_component", "H", None),
                       ("confirmation", "B", None), ("from_external", "?", None)],
    "VehicleCommandAck": [("timestamp", "Q", None), ("command", "I", None), ("result", "B", None),
                          ("result_param1", "B", None), ("result_param2", "i", None),
                          ("target_system", "B", None), ("target_component", "H", None),
                          ("from_external", "?", None)],
    "VehicleAttitude": [("timestamp", "Q", None), ("timestamp_sample", "Q", None), ("q", "f", 4),
                        ("delta_q_reset", "f", 4), ("quat_reset_counter", "B", None)],
    "VehicleAngularVelocity": [("timestamp", "Q", None), ("timestamp_sample", "Q", None),
                               ("xyz", "f", 3), ("xyz_derivative", "f", 3)],
    "VehicleOdometry": [("timestamp", "Q", None), ("timestamp_sample", "Q", None), ("pose_frame", "B", None),
                        ("position", "f", 3), ("q", "f", 4), ("velocity_frame", "B", None),
                        ("velocity", "f", 3), ("angular_velocity", "f", 3), ("position_variance", "f", 3),
                        ("orientation_variance", "f", 3), ("velocity_variance", "f", 3),
                        ("reset_counter", "B", None), ("quality", "b", None)],
    "TimesyncStatus": [("timestamp", "Q", None), ("source_protocol", "B", None),
                       ("remote_timestamp", "Q", None), ("observed_offset", "q", None),
                       ("estimated_offset", "q", None), ("round_trip_time", "I", None)],
}
_STATUS_HEAD = [("timestamp", "Q", None), ("armed_time", "Q", None), ("takeoff_time", "Q", None),
                ("arming_state", "B", None), ("latest_arming_reason", "B", None),
                ("latest_disarming_reason", "B", None), ("nav_state_timestamp", "Q", None),
                ("nav_state_user_intention", "B", None), ("nav_state", "B", None),
                ("executor_in_charge", "B", None), ("valid_nav_states_mask", "I", None),
                ("can_set_nav_states_mask", "I", None), ("failure_detector_status", "H", None),
                ("hil_state", "B", None), ("vehicle_type", "B", None), ("failsafe", "?", None),
                ("failsafe_and_user_took_over", "?", None), ("failsafe_defer_state", "B", None),
                ("gcs_connection_lost", "?", None), ("gcs_connection_lost_counter", "B", None)] + [
    (n, "?", None) for n in (
        "high_latency_data_link_lost", "is_vtol", "is_vtol_tailsitter", "in_transition_mode",
        "in_transition_to_fw")] + [
    ("system_type", "B", None), ("system_id", "B", None), ("component_id", "B", None)] + [
    (n, "?", None) for n in (
        "safety_button_available", "safety_off", "power_input_valid", "usb_connected",
        "open_drone_id_system_present", "open_drone_id_system_healthy", "parachute_system_present",
        "parachute_system_healthy")]
_STATUS_TAIL = [(n, "?", None) for n in ("rc_calibration_in_progress", "calibration_enabled",
                                         "pre_flight_checks_pass")]
# 1.15 has the avoidance flags; release/1.16 removed them (and made the message version 1)
FIELDS["VehicleStatus"] = _STATUS_HEAD + [("avoidance_system_required", "?", None),
                                          ("avoidance_system_valid", "?", None)] + _STATUS_TAIL
FIELDS["VehicleStatusV1"] = _STATUS_HEAD + _STATUS_TAIL

#: the XCDR1 payload sizes worked out by hand from the lists above (offsets in the comments)
PAYLOAD_BYTES = {
    "ActuatorMotors": 68,          # 8 + 8 + 2 + 2 pad + 12 x 4
    "ActuatorServos": 48,          # 8 + 8 + 8 x 4
    "OffboardControlMode": 15,     # 8 + 7 x 1
    "VehicleCommand": 56,          # ... source_system at 50, pad, source_component at 52, 54, 55
    "VehicleCommandAck": 25,       # result_param2 at 16, target_component at 22, from_external at 24
    "VehicleAttitude": 49,
    "VehicleAngularVelocity": 40,
    "VehicleOdometry": 114,        # pose_frame at 16, position at 20, ..., quality at 113
    "TimesyncStatus": 44,          # source_protocol at 8, remote_timestamp at 16
    "VehicleStatus": 82,           # nav_state_timestamp at 32, masks at 44, 48, bools from 56
    "VehicleStatusV1": 80,
}


def xcdr1(fields, values) -> bytes:
    """The XCDR1 bytes of `values` (by field name) laid out as `fields` says (the rules above)."""
    out = bytearray()
    for name, fmt, n in fields:
        size = struct.calcsize("<" + fmt)
        out += b"\0" * (-len(out) % size)            # align to the primitive's size
        for v in (values[name] if n else [values[name]]):
            out += struct.pack("<" + fmt, v)
    return HEADER + bytes(out)


def sample_values(fields) -> dict:
    """A distinct, exactly representable value for every field (a swapped or mistyped field shows)."""
    ints = {"Q": 0x0102030405060708, "q": -0x0102030405, "I": 0xA1B2C3D4, "i": -123456,
            "H": 0xBEEF, "B": 0xC5, "b": -7}
    values = {}
    for k, (name, fmt, n) in enumerate(fields):
        if fmt == "?":
            one = [k % 2 == 1] * (n or 1)
        elif fmt in "fd":
            one = [k + 0.5 + 0.25 * j for j in range(n or 1)]
        else:
            one = [ints[fmt] - k - j for j in range(n or 1)]
        values[name] = one if n else one[0]
    return values


@pytest.mark.parametrize("cls", px4_msgs.ALL_TYPES, ids=lambda c: c.__name__)
def test_fields_are_px4_msgs_in_order(cls):
    assert list(cls.__dataclass_fields__) == [name for name, _, _ in FIELDS[cls.__name__]]


#: the IDL type of each struct format above
IDL = {"Q": t.uint64, "q": t.int64, "I": t.uint32, "i": t.int32, "H": t.uint16, "B": t.uint8,
       "b": t.int8, "?": bool, "f": t.float32, "d": t.float64}


@pytest.mark.parametrize("cls", px4_msgs.ALL_TYPES, ids=lambda c: c.__name__)
def test_field_types_are_px4_msgs(cls):
    """A type whose layout happens to match (uint16 + 2 bytes of padding vs uint32) still shows here."""
    for name, fmt, n in FIELDS[cls.__name__]:
        assert cls.__annotations__[name] == (t.array[IDL[fmt], n] if n else IDL[fmt]), name


@pytest.mark.parametrize("cls", px4_msgs.ALL_TYPES, ids=lambda c: c.__name__)
def test_golden_xcdr1_bytes(cls):
    fields = FIELDS[cls.__name__]
    values = sample_values(fields)
    expected = xcdr1(fields, values)
    assert len(expected) == 4 + PAYLOAD_BYTES[cls.__name__]
    msg = cls(**values)
    assert msg.serialize() == expected
    assert cls.deserialize(expected) == msg


def test_actuator_motors_is_4_plus_68_bytes_with_nan_controls_by_default():
    b = px4_msgs.ActuatorMotors(timestamp=1, timestamp_sample=2, reversible_flags=3).serialize()
    assert len(b) == 4 + 68 and b[:4] == HEADER
    assert b[4 + 16:4 + 20] == bytes([3, 0, 0, 0])               # uint16 then 2 bytes of padding
    controls = struct.unpack("<12f", b[4 + 20:])
    assert all(math.isnan(c) for c in controls)                  # NaN: disarmed


def test_type_names_are_the_ones_px4_registers():
    for cls in px4_msgs.ALL_TYPES:
        base = cls.__name__.removesuffix("V1")
        assert cls.__idl_typename__ == f"px4_msgs::msg::dds_::{base}_"


@pytest.mark.parametrize("version,status", [("1.15", "rt/fmu/out/vehicle_status"),
                                            ("1.16", "rt/fmu/out/vehicle_status_v1"),
                                            ("1.17", "rt/fmu/out/vehicle_status_v1")])
def test_topic_names_carry_the_message_version_from_1_16(version, status):
    assert dds.topic("vehicle_status", "out", version) == status
    assert dds.message_type("vehicle_status", version).MESSAGE_VERSION == (0 if version == "1.15" else 1)
    assert dds.topic("actuator_motors", "in", version) == "rt/fmu/in/actuator_motors"
    assert dds.topic("offboard_control_mode", "in", version) == "rt/fmu/in/offboard_control_mode"
    assert dds.topic("vehicle_visual_odometry", "in", version) == "rt/fmu/in/vehicle_visual_odometry"
    assert dds.topic("vehicle_attitude", "out", version) == "rt/fmu/out/vehicle_attitude"


def test_bad_topic_direction_or_version_is_refused():
    with pytest.raises(ValueError, match="not one of 1.15, 1.16, 1.17"):
        dds.topic("actuator_motors", "in", "1.14")
    with pytest.raises(ValueError, match="/fmu/in topic"):
        dds.topic("actuator_motors", "out", "1.15")
    with pytest.raises(ValueError, match="not a topic"):
        dds.topic("actuator_outputs", "out", "1.15")
    for bad in (-1, 233, 1.5, True):
        with pytest.raises(ValueError, match="domain id"):
            dds.check_domain(bad)


# --- QoS matching across two processes on loopback -------------------------------------------

PEER = textwrap.dedent("""
    import sys, time
    from tiltmrac.runtime.link import dds, px4_msgs
    domain, role, version = int(sys.argv[1]), sys.argv[2], sys.argv[3]
    p = dds.Participant(domain)
    if role == "px4-reader":          # PX4's reader of /fmu/in/actuator_motors
        r = p.reader("actuator_motors", version, dds.px4_reader_qos("actuator_motors"))
        t0 = time.monotonic()
        while time.monotonic() - t0 < 20:
            got = r.take()
            if got:
                print("got", got[0].timestamp, flush=True)
                break
            time.sleep(0.01)
    else:                             # PX4's writer of /fmu/out/vehicle_status(_v1)
        w = p.writer("vehicle_status", version, dds.px4_writer_qos())
        cls = dds.message_type("vehicle_status", version)
        t0 = time.monotonic()
        while time.monotonic() - t0 < 20 and sys.stdin.readline() != "stop\\n":
            w.write(cls(timestamp=42, nav_state=cls.NAVIGATION_STATE_OFFBOARD))
            print("wrote", flush=True)
    p.close()
""")


def _peer(domain, role, version):
    return subprocess.Popen([sys.executable, "-c", PEER, str(domain), role, version], text=True,
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE)


def _until(pred, timeout_s=15.0):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout_s:
        if pred():
            return True
        time.sleep(0.01)
    return False


@pytest.mark.parametrize("version", ["1.15", "1.17"])
def test_px4_reader_matches_the_links_writer_and_gets_its_data(dds_domain, version):
    peer = _peer(dds_domain, "px4-reader", version)
    p = dds.Participant(dds_domain)
    try:
        w = p.writer("actuator_motors", version, dds.companion_writer_qos())
        assert _until(lambda: w.get_publication_matched_status().current_count == 1)

        def send():
            w.write(px4_msgs.ActuatorMotors(timestamp=7))
            return peer.poll() is not None
        _until(send)
        assert peer.communicate(timeout=10)[0].split() == ["got", "7"]
    finally:
        peer.kill()
        p.close()


@pytest.mark.parametrize("version", ["1.15", "1.16"])
def test_the_links_reader_matches_px4s_transient_local_writer(dds_domain, version):
    peer = _peer(dds_domain, "px4-writer", version)
    p = dds.Participant(dds_domain)
    try:
        r = p.reader("vehicle_status", version, dds.companion_reader_qos())
        assert _until(lambda: r.get_subscription_matched_status().current_count == 1)
        got = []

        def receive():
            peer.stdin.write("more\n")
            peer.stdin.flush()
            peer.stdout.readline()
            got.extend(r.take())
            return bool(got)
        assert _until(receive)
        assert type(got[0]) is dds.message_type("vehicle_status", version)
        assert got[0].timestamp == 42 and got[0].nav_state == px4_msgs.VehicleStatus.NAVIGATION_STATE_OFFBOARD
    finally:
        peer.stdin.write("stop\n")
        peer.stdin.flush()
        peer.wait(timeout=10)
        p.close()


def test_a_reliable_reader_would_not_match_px4s_best_effort_writer(dds_domain):
    """The QoS is not decoration: a reader asking for reliability gets nothing from PX4's writers."""
    from cyclonedds.core import Policy, Qos
    p = dds.Participant(dds_domain)
    try:
        w = p.writer("vehicle_status", "1.17", dds.px4_writer_qos())
        ok = p.reader("vehicle_status", "1.17", dds.companion_reader_qos())
        reliable = p.reader("vehicle_status", "1.17", Qos(Policy.Reliability.Reliable(dds.seconds(1)),
                                                          Policy.Durability.Volatile))
        assert _until(lambda: ok.get_subscription_matched_status().current_count == 1)
        time.sleep(0.2)
        assert reliable.get_subscription_matched_status().current_count == 0
        assert w.get_publication_matched_status().current_count == 1
    finally:
        p.close()


def test_one_domain_per_process_must_keep_one_configuration(dds_domain):
    a = dds.Participant(dds_domain)
    try:
        b = dds.Participant(dds_domain)          # the same configuration: shares the domain
        b.close()
        with pytest.raises(ValueError, match="another configuration"):
            dds.Participant(dds_domain, "<CycloneDDS/>")
    finally:
        a.close()


def test_the_suite_and_its_child_processes_discover_on_loopback_only():
    import os
    assert os.environ["CYCLONEDDS_URI"] == dds.LOOPBACK_CONFIG
    child = subprocess.run([sys.executable, "-c", "import os; print(os.environ['CYCLONEDDS_URI'])"],
                           capture_output=True, text=True, check=True)
    assert child.stdout.strip() == dds.LOOPBACK_CONFIG
    here = os.path.dirname(os.path.abspath(__file__))
    before = subprocess.run([sys.executable, "-c", f"import sys; sys.path.insert(0, {here!r}); import conftest; "
                             "print('cyclonedds' in sys.modules)"], capture_output=True, text=True, check=True)
    assert before.stdout.strip() == "False"                # set before anything imports cyclonedds
    assert 'multicast="false"' in dds.LOOPBACK_CONFIG and "<AllowMulticast>false</AllowMulticast>" in dds.LOOPBACK_CONFIG


def test_cyclones_data_path_threads_are_found_and_raised(dds_domain):
    """The thread names of dds.DATA_PATH_THREADS exist in this libddsc (a rename would leave the
    DDS flights' data path at ordinary priority, silently), and raise_data_path_priority gives
    each what the system permits: SCHED_FIFO where the loop gets it. In a process of its own, so
    that this one's threads keep their scheduling."""
    code = textwrap.dedent(f"""
        import json, os
        from tiltmrac.runtime.core.realtime import raise_priority
        from tiltmrac.runtime.link import dds
        p = dds.Participant({dds_domain})
        p.reader("vehicle_attitude", "1.17", dds.companion_reader_qos())
        got = dds.raise_data_path_priority()
        loop = raise_priority()
        policies = {{k: os.sched_getscheduler(int(k.split()[1])) for k in got}}
        print(json.dumps(dict(got=got, loop=loop, policies=policies)))
        p.close()
    """)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr[-2000:]
    out = json.loads(r.stdout.strip().splitlines()[-1])
    names = {k.split()[0] for k in out["got"]}
    assert {"recv", "dq.user"} <= names, out
    if out["loop"].startswith("SCHED_FIFO"):           # permitted here: every data-path thread has it too
        assert set(out["got"].values()) == {out["loop"]}, out
        assert set(out["policies"].values()) == {os.SCHED_FIFO}, out
