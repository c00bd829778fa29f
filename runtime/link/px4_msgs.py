"""The px4_msgs messages of the uXRCE-DDS autopilot link, as Cyclone DDS IDL structs (docs/px4-dds.md).

Each class is transcribed field by field, in order, from ``msg/<Name>.msg`` of the PX4/px4_msgs
repository at the release branches ``release/1.15``, ``release/1.16`` and ``release/1.17`` (the
messages of PX4 v1.15, v1.16 and v1.17). The type name is the one PX4's bridge registers
(``px4_msgs::msg::dds_::<Name>_``, generate_dds_topics.py of PX4-Autopilot), so a reader or writer
of these classes matches PX4's, or ROS 2's, on the same topic. Constants are the .msg's own; only
the ones the link, the SITL vehicle and their tests use are carried over.

Where the three releases differ in a message's *fields*, each form has its own class
(``VehicleStatus`` of 1.15 and ``VehicleStatusV1`` of 1.16/1.17). Where only comments or
constants differ, one class serves all three. ``MESSAGE_VERSION`` is the .msg's constant (0 when
the .msg has none, as in 1.15); PX4 1.16+ appends ``_v<N>`` to the topic name of a message whose
version N is not 0 (runtime/link/dds.py). ``MESSAGES[version][name]`` is the class of each
message at each release: the one table the link and the SITL vehicle pick their types from.

Serialized as XCDR1 (PLAIN_CDR, little endian): a 4-byte encapsulation header ``00 01 00 00``
and the fields with natural alignment (an n-byte primitive at a multiple of n from the payload's
start); tests/test_dds_wire.py holds the golden bytes of each.
"""
# no `from __future__ import annotations`: cyclonedds resolves the field types from the live annotations

import math
from dataclasses import dataclass, field
from typing import Any

from cyclonedds.idl import IdlStruct
from cyclonedds.idl import types as t

VERSIONS = ("1.15", "1.16", "1.17")     # the PX4 releases this link speaks


def _zeros(n: int):
    return field(default_factory=lambda: [0.0] * n)


def _nans(n: int):
    return field(default_factory=lambda: [math.nan] * n)


def _identity_quaternion():
    return field(default_factory=lambda: [1.0, 0.0, 0.0, 0.0])


def _type(name: str) -> str:
    """The DDS type name PX4's bridge registers for px4_msgs' message `name`."""
    return f"px4_msgs::msg::dds_::{name}_"


@dataclass
class OffboardControlMode(IdlStruct, typename=_type("OffboardControlMode")):
    """msg/OffboardControlMode.msg, px4_msgs release/1.15 = 1.16 = 1.17 (no MESSAGE_VERSION).

    The companion streams it to keep PX4 in offboard; direct_actuator=True with every other flag
    False hands ActuatorMotors / ActuatorServos to the outputs. timestamp: us.
    """
    MESSAGE_VERSION = 0
    timestamp: t.uint64 = 0
    position: bool = False
    velocity: bool = False
    acceleration: bool = False
    attitude: bool = False
    body_rate: bool = False
    thrust_and_torque: bool = False
    direct_actuator: bool = False


@dataclass
class ActuatorMotors(IdlStruct, typename=_type("ActuatorMotors")):
    """msg/ActuatorMotors.msg, px4_msgs release/1.15 = 1.16 = 1.17 (MESSAGE_VERSION 0 from 1.16).

    control: normalized thrust per motor in [-1, 1] (PX4's thrust curve THR_MDL_FAC applies),
    NaN = disarmed (motor stopped). timestamp, timestamp_sample: us.
    """
    MESSAGE_VERSION = 0
    ACTUATOR_FUNCTION_MOTOR1 = 101
    NUM_CONTROLS = 12
    timestamp: t.uint64 = 0
    timestamp_sample: t.uint64 = 0
    reversible_flags: t.uint16 = 0
    control: t.array[t.float32, 12] = _nans(12)


@dataclass
class ActuatorServos(IdlStruct, typename=_type("ActuatorServos")):
    """msg/ActuatorServos.msg, px4_msgs release/1.15 = 1.16 = 1.17 (MESSAGE_VERSION 0 from 1.16).

    control: normalized servo position in [-1, 1], NaN = disarmed. timestamp, timestamp_sample: us.
    """
    MESSAGE_VERSION = 0
    NUM_CONTROLS = 8
    timestamp: t.uint64 = 0
    timestamp_sample: t.uint64 = 0
    control: t.array[t.float32, 8] = _nans(8)


@dataclass
class VehicleCommand(IdlStruct, typename=_type("VehicleCommand")):
    """msg/VehicleCommand.msg, px4_msgs release/1.15 = 1.16 = 1.17 in fields (MESSAGE_VERSION 0 from 1.16).

    The MAVLink COMMAND_LONG of uORB; params as defined by the command. timestamp: us.
    """
    MESSAGE_VERSION = 0
    VEHICLE_CMD_DO_SET_MODE = 176             # param1: MAV_MODE flags, param2: PX4 custom main mode
    VEHICLE_CMD_COMPONENT_ARM_DISARM = 400    # param1: 1 arm, 0 disarm
    ARMING_ACTION_DISARM = 0
    ARMING_ACTION_ARM = 1
    ORB_QUEUE_LENGTH = 8
    timestamp: t.uint64 = 0
    param1: t.float32 = 0.0
    param2: t.float32 = 0.0
    param3: t.float32 = 0.0
    param4: t.float32 = 0.0
    param5: t.float64 = 0.0
    param6: t.float64 = 0.0
    param7: t.float32 = 0.0
    command: t.uint32 = 0
    target_system: t.uint8 = 0
    target_component: t.uint8 = 0
    source_system: t.uint8 = 0
    source_component: t.uint16 = 0
    confirmation: t.uint8 = 0
    from_external: bool = False


@dataclass
class VehicleCommandAck(IdlStruct, typename=_type("VehicleCommandAck")):
    """msg/VehicleCommandAck.msg, px4_msgs release/1.15 = 1.16 = 1.17 in fields (MESSAGE_VERSION 0 from 1.16).

    result: one of VEHICLE_CMD_RESULT_* (the MAVLink MAV_RESULT values). timestamp: us.
    """
    MESSAGE_VERSION = 0
    VEHICLE_CMD_RESULT_ACCEPTED = 0
    VEHICLE_CMD_RESULT_TEMPORARILY_REJECTED = 1
    VEHICLE_CMD_RESULT_DENIED = 2
    VEHICLE_CMD_RESULT_UNSUPPORTED = 3
    VEHICLE_CMD_RESULT_FAILED = 4
    VEHICLE_CMD_RESULT_IN_PROGRESS = 5
    VEHICLE_CMD_RESULT_CANCELLED = 6
    ORB_QUEUE_LENGTH = 4
    timestamp: t.uint64 = 0
    command: t.uint32 = 0
    result: t.uint8 = 0
    result_param1: t.uint8 = 0
    result_param2: t.int32 = 0
    target_system: t.uint8 = 0
    target_component: t.uint16 = 0
    from_external: bool = False


#: the constants of msg/VehicleStatus.msg the link uses, the same in 1.15, 1.16 and 1.17 (set on
#: both classes below: an IDL struct's base class would be read as IDL inheritance)
_VEHICLE_STATUS_CONSTANTS = dict(
    ARMING_STATE_DISARMED=1, ARMING_STATE_ARMED=2,
    NAVIGATION_STATE_MANUAL=0, NAVIGATION_STATE_ALTCTL=1, NAVIGATION_STATE_POSCTL=2,
    NAVIGATION_STATE_AUTO_LOITER=4, NAVIGATION_STATE_AUTO_RTL=5, NAVIGATION_STATE_DESCEND=12,
    NAVIGATION_STATE_TERMINATION=13, NAVIGATION_STATE_OFFBOARD=14, NAVIGATION_STATE_STAB=15,
    NAVIGATION_STATE_AUTO_LAND=18)


@dataclass
class VehicleStatus(IdlStruct, typename=_type("VehicleStatus")):
    """msg/VehicleStatus.msg, px4_msgs release/1.15 (no MESSAGE_VERSION; topic vehicle_status).

    Differs from 1.16/1.17 (VehicleStatusV1) by avoidance_system_required / _valid, which 1.16
    removed. Times: us.
    """
    MESSAGE_VERSION = 0
    timestamp: t.uint64 = 0
    armed_time: t.uint64 = 0
    takeoff_time: t.uint64 = 0
    arming_state: t.uint8 = 0
    latest_arming_reason: t.uint8 = 0
    latest_disarming_reason: t.uint8 = 0
    nav_state_timestamp: t.uint64 = 0
    nav_state_user_intention: t.uint8 = 0
    nav_state: t.uint8 = 0
    executor_in_charge: t.uint8 = 0
    valid_nav_states_mask: t.uint32 = 0
    can_set_nav_states_mask: t.uint32 = 0
    failure_detector_status: t.uint16 = 0
    hil_state: t.uint8 = 0
    vehicle_type: t.uint8 = 0
    failsafe: bool = False
    failsafe_and_user_took_over: bool = False
    failsafe_defer_state: t.uint8 = 0
    gcs_connection_lost: bool = False
    gcs_connection_lost_counter: t.uint8 = 0
    high_latency_data_link_lost: bool = False
    is_vtol: bool = False
    is_vtol_tailsitter: bool = False
    in_transition_mode: bool = False
    in_transition_to_fw: bool = False
    system_type: t.uint8 = 0
    system_id: t.uint8 = 0
    component_id: t.uint8 = 0
    safety_button_available: bool = False
    safety_off: bool = False
    power_input_valid: bool = False
    usb_connected: bool = False
    open_drone_id_system_present: bool = False
    open_drone_id_system_healthy: bool = False
    parachute_system_present: bool = False
    parachute_system_healthy: bool = False
    avoidance_system_required: bool = False
    avoidance_system_valid: bool = False
    rc_calibration_in_progress: bool = False
    calibration_enabled: bool = False
    pre_flight_checks_pass: bool = False


@dataclass
class VehicleStatusV1(IdlStruct, typename=_type("VehicleStatus")):
    """msg/VehicleStatus.msg, px4_msgs release/1.16 = release/1.17 (MESSAGE_VERSION 1; topic vehicle_status_v1).

    The 1.15 fields without avoidance_system_required / _valid. Times: us.
    """
    MESSAGE_VERSION = 1
    timestamp: t.uint64 = 0
    armed_time: t.uint64 = 0
    takeoff_time: t.uint64 = 0
    arming_state: t.uint8 = 0
    latest_arming_reason: t.uint8 = 0
    latest_disarming_reason: t.uint8 = 0
    nav_state_timestamp: t.uint64 = 0
    nav_state_user_intention: t.uint8 = 0
    nav_state: t.uint8 = 0
    executor_in_charge: t.uint8 = 0
    valid_nav_states_mask: t.uint32 = 0
    can_set_nav_states_mask: t.uint32 = 0
    failure_detector_status: t.uint16 = 0
    hil_state: t.uint8 = 0
    vehicle_type: t.uint8 = 0
    failsafe: bool = False
    failsafe_and_user_took_over: bool = False
    failsafe_defer_state: t.uint8 = 0
    gcs_connection_lost: bool = False
    gcs_connection_lost_counter: t.uint8 = 0
    high_latency_data_link_lost: bool = False
    is_vtol: bool = False
    is_vtol_tailsitter: bool = False
    in_transition_mode: bool = False
    in_transition_to_fw: bool = False
    system_type: t.uint8 = 0
    system_id: t.uint8 = 0
    component_id: t.uint8 = 0
    safety_button_available: bool = False
    safety_off: bool = False
    power_input_valid: bool = False
    usb_connected: bool = False
    open_drone_id_system_present: bool = False
    open_drone_id_system_healthy: bool = False
    parachute_system_present: bool = False
    parachute_system_healthy: bool = False
    rc_calibration_in_progress: bool = False
    calibration_enabled: bool = False
    pre_flight_checks_pass: bool = False


for _cls in (VehicleStatus, VehicleStatusV1):
    for _name, _value in _VEHICLE_STATUS_CONSTANTS.items():
        setattr(_cls, _name, _value)


@dataclass
class VehicleAttitude(IdlStruct, typename=_type("VehicleAttitude")):
    """msg/VehicleAttitude.msg, px4_msgs release/1.15 = 1.16 = 1.17 (MESSAGE_VERSION 0 from 1.16).

    q: Hamilton quaternion [w, x, y, z], rotation from the FRD body frame to the NED earth frame.
    timestamp, timestamp_sample: us.
    """
    MESSAGE_VERSION = 0
    timestamp: t.uint64 = 0
    timestamp_sample: t.uint64 = 0
    q: t.array[t.float32, 4] = _identity_quaternion()
    delta_q_reset: t.array[t.float32, 4] = _identity_quaternion()
    quat_reset_counter: t.uint8 = 0


@dataclass
class VehicleAngularVelocity(IdlStruct, typename=_type("VehicleAngularVelocity")):
    """msg/VehicleAngularVelocity.msg, px4_msgs release/1.15 = 1.16 = 1.17 (MESSAGE_VERSION 0 from 1.16).

    xyz: bias-corrected angular velocity about the FRD body axes (rad/s); xyz_derivative: rad/s^2.
    timestamp, timestamp_sample: us.
    """
    MESSAGE_VERSION = 0
    timestamp: t.uint64 = 0
    timestamp_sample: t.uint64 = 0
    xyz: t.array[t.float32, 3] = _zeros(3)
    xyz_derivative: t.array[t.float32, 3] = _zeros(3)


@dataclass
class VehicleOdometry(IdlStruct, typename=_type("VehicleOdometry")):
    """msg/VehicleOdometry.msg, px4_msgs release/1.15 = 1.16 = 1.17 in fields (MESSAGE_VERSION 0 from 1.16).

    position (m) in pose_frame, q [w, x, y, z] body FRD -> pose_frame, velocity (m/s) in
    velocity_frame, angular_velocity (rad/s) in body FRD, variances (m^2, rad^2, m^2/s^2); NaN
    marks an unknown value (the first of q for an unknown attitude). timestamp, timestamp_sample: us.
    """
    MESSAGE_VERSION = 0
    POSE_FRAME_UNKNOWN = 0
    POSE_FRAME_NED = 1
    POSE_FRAME_FRD = 2
    VELOCITY_FRAME_UNKNOWN = 0
    VELOCITY_FRAME_NED = 1
    VELOCITY_FRAME_FRD = 2
    VELOCITY_FRAME_BODY_FRD = 3
    timestamp: t.uint64 = 0
    timestamp_sample: t.uint64 = 0
    pose_frame: t.uint8 = 0
    position: t.array[t.float32, 3] = _nans(3)
    q: t.array[t.float32, 4] = _nans(4)
    velocity_frame: t.uint8 = 0
    velocity: t.array[t.float32, 3] = _nans(3)
    angular_velocity: t.array[t.float32, 3] = _nans(3)
    position_variance: t.array[t.float32, 3] = _nans(3)
    orientation_variance: t.array[t.float32, 3] = _nans(3)
    velocity_variance: t.array[t.float32, 3] = _nans(3)
    reset_counter: t.uint8 = 0
    quality: t.int8 = 0


@dataclass
class TimesyncStatus(IdlStruct, typename=_type("TimesyncStatus")):
    """msg/TimesyncStatus.msg, px4_msgs release/1.15 = 1.16 = 1.17 (no MESSAGE_VERSION).

    PX4's view of the time offset to the agent's host (us): PX4 time = companion time + estimated_offset.
    """
    MESSAGE_VERSION = 0
    SOURCE_PROTOCOL_UNKNOWN = 0
    SOURCE_PROTOCOL_MAVLINK = 1
    SOURCE_PROTOCOL_DDS = 2
    timestamp: t.uint64 = 0
    source_protocol: t.uint8 = 0
    remote_timestamp: t.uint64 = 0
    observed_offset: t.int64 = 0
    estimated_offset: t.int64 = 0
    round_trip_time: t.uint32 = 0


_COMMON = {cls.__name__: cls for cls in (
    OffboardControlMode, ActuatorMotors, ActuatorServos, VehicleCommand, VehicleCommandAck,
    VehicleAttitude, VehicleAngularVelocity, VehicleOdometry, TimesyncStatus)}

#: MESSAGES[px4_version][message name] -> the class of that message at that release
MESSAGES: dict[str, dict[str, Any]] = {   # classes, with their .msg constants
    "1.15": {**_COMMON, "VehicleStatus": VehicleStatus},
    "1.16": {**_COMMON, "VehicleStatus": VehicleStatusV1},
    "1.17": {**_COMMON, "VehicleStatus": VehicleStatusV1},
}

#: every class above, each once
ALL_TYPES = (*_COMMON.values(), VehicleStatus, VehicleStatusV1)

#: PX4_CUSTOM_MAIN_MODE_OFFBOARD of PX4-Autopilot src/modules/commander/px4_custom_mode.h (not a
#: px4_msgs constant): VehicleCommand DO_SET_MODE's param2 for offboard, with param1 =
#: MAV_MODE_FLAG_CUSTOM_MODE_ENABLED (1, MAVLink common.xml) saying that param2 is a custom mode
PX4_CUSTOM_MAIN_MODE_OFFBOARD = 6
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
