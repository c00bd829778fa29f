"""The SITL vehicle behind PX4's uXRCE-DDS topics (runtime/sitl/px4_commander.py, px4_dds.py).

First the commander's offboard state machine, pure, on a fake clock (t in s); then the virtual
PX4 over loopback DDS with a scripted companion made of the link's own types and QoS
(runtime/link/px4_msgs.py, runtime/link/dds.py), each test on its own DDS domain.
"""
import math

import numpy as np
import pytest

from tiltmrac.runtime.link.px4_msgs import (MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, PX4_CUSTOM_MAIN_MODE_OFFBOARD,
                                            VehicleCommand as VC, VehicleCommandAck as ACK,
                                            VehicleStatus as VS)
from tiltmrac.runtime.sitl.px4_commander import COM_OF_LOSS_T_S, FORCE_MAGIC, Commander

ARM = dict(command=VC.VEHICLE_CMD_COMPONENT_ARM_DISARM, param1=1.0, target_system=1, target_component=1,
           source_system=245, source_component=191)
DISARM = {**ARM, "param1": 0.0}
OFFBOARD = dict(command=VC.VEHICLE_CMD_DO_SET_MODE, param1=float(MAV_MODE_FLAG_CUSTOM_MODE_ENABLED),
                param2=float(PX4_CUSTOM_MAIN_MODE_OFFBOARD), target_system=1, target_component=1,
                source_system=245, source_component=191)
DIRECT = dict(direct_actuator=True)
HOVER = [0.6, 0.6, 0.6, 0.6] + [math.nan] * 8


def stream(c, t0, t1, rate=50.0, **flags):
    """OffboardControlMode from t0 to t1 (s) at rate (Hz); returns the time after the last."""
    t = t0
    while t < t1:
        c.on_offboard_control_mode(t, **(flags or DIRECT))
        t += 1.0 / rate
    return t


def in_offboard_armed(t=0.0):
    """A Commander through the handshake: stream, offboard, arm; returns (commander, t)."""
    c = Commander()
    t = stream(c, t, t + 0.2)
    assert c.on_command(t, **OFFBOARD).result == ACK.VEHICLE_CMD_RESULT_ACCEPTED
    assert c.on_command(t, **ARM).result == ACK.VEHICLE_CMD_RESULT_ACCEPTED
    return c, t


# ---------------------------------------------------------------------- the state machine, pure
def test_no_offboard_before_the_stream():
    """Without OffboardControlMode the offboard signal is absent: arming in offboard is refused."""
    c = Commander()
    assert not c.offboard_available(5.0)
    ack = c.on_command(5.0, **OFFBOARD)                     # disarmed: PX4 always lets the mode change
    assert ack.result == ACK.VEHICLE_CMD_RESULT_ACCEPTED and c.nav_state == VS.NAVIGATION_STATE_OFFBOARD
    assert c.on_command(5.1, **ARM).result == ACK.VEHICLE_CMD_RESULT_TEMPORARILY_REJECTED
    assert not c.armed
    c.on_actuator_motors(5.2, HOVER)
    assert c.motor_output(5.2) is None and c.dropped["motors_not_armed"] == 1
    t = stream(c, 5.3, 5.6)                                 # now the stream is there
    assert c.offboard_available(t)
    assert c.on_command(t, **ARM).result == ACK.VEHICLE_CMD_RESULT_ACCEPTED and c.armed


def test_offboard_rejected_while_armed_without_the_stream():
    """Armed in Hold (a position estimate from the visual odometry), no stream: DO_SET_MODE offboard is
    TEMPORARILY_REJECTED and the vehicle stays in Hold."""
    c = Commander()
    c.on_visual_odometry(1.0)
    assert c.on_command(1.0, **ARM).result == ACK.VEHICLE_CMD_RESULT_ACCEPTED
    assert c.on_command(1.1, **OFFBOARD).result == ACK.VEHICLE_CMD_RESULT_TEMPORARILY_REJECTED
    assert c.nav_state == VS.NAVIGATION_STATE_AUTO_LOITER
    c.on_offboard_control_mode(1.2, **DIRECT)
    assert c.on_command(1.2, **OFFBOARD).result == ACK.VEHICLE_CMD_RESULT_ACCEPTED
    assert c.nav_state == VS.NAVIGATION_STATE_OFFBOARD


def test_ack_results():
    """Every command for this vehicle gets PX4's result, addressed back to its source; others get none."""
    c = Commander()
    ack = c.on_command(0.0, **ARM)                           # Hold without a position estimate
    assert (ack.command, ack.result, ack.target_system, ack.target_component) == \
        (VC.VEHICLE_CMD_COMPONENT_ARM_DISARM, ACK.VEHICLE_CMD_RESULT_TEMPORARILY_REJECTED, 245, 191)
    assert c.on_command(0.0, **{**ARM, "param1": 3.0}).result == ACK.VEHICLE_CMD_RESULT_UNSUPPORTED
    assert c.on_command(0.0, **{**OFFBOARD, "param2": 3.0}).result == ACK.VEHICLE_CMD_RESULT_UNSUPPORTED
    assert c.on_command(0.0, **{**ARM, "command": 21}).result == ACK.VEHICLE_CMD_RESULT_UNSUPPORTED   # NAV_LAND
    assert c.on_command(0.0, **{**ARM, "target_system": 2}) is None
    assert c.on_command(0.0, **{**ARM, "target_component": 7}) is None
    assert c.on_command(0.0, **DISARM).result == ACK.VEHICLE_CMD_RESULT_ACCEPTED          # already disarmed
    c, t = in_offboard_armed()
    assert c.on_command(t, **ARM).result == ACK.VEHICLE_CMD_RESULT_ACCEPTED                # already armed
    c.set_landed(False)
    assert c.on_command(t, **DISARM).result == ACK.VEHICLE_CMD_RESULT_TEMPORARILY_REJECTED and c.armed
    assert c.on_command(t, **{**DISARM, "param2": float(FORCE_MAGIC)}).result == ACK.VEHICLE_CMD_RESULT_ACCEPTED
    assert not c.armed


def test_com_of_loss_t_leaves_offboard_for_the_failsafe_and_idles_the_motors():
    """The stream stops: offboard holds for COM_OF_LOSS_T, then PX4's default chain (no RC, no global
    position) goes to Land with a position estimate; the motors idle. The stream back: offboard again."""
    c, t = in_offboard_armed()
    c.on_actuator_motors(t, HOVER)
    assert np.allclose(c.motor_output(t), 0.6)
    last = t - 1.0 / 50.0                                    # the last OffboardControlMode
    c.on_visual_odometry(t + 0.9)
    assert c.nav_state == VS.NAVIGATION_STATE_OFFBOARD and np.allclose(c.motor_output(last + 0.99 * COM_OF_LOSS_T_S), 0.6)
    c.update(last + COM_OF_LOSS_T_S + 0.01)
    assert c.nav_state == VS.NAVIGATION_STATE_AUTO_LAND and c.failsafe
    assert np.all(c.motor_output(last + 1.02) == 0.0)
    c.on_actuator_motors(last + 1.03, HOVER)                # no longer acted on
    assert np.all(c.motor_output(last + 1.03) == 0.0) and c.dropped["motors_not_offboard"] == 1
    left = [e for e in c.events if e["event"] == "left offboard"]
    assert len(left) == 1 and left[0]["nav_state"] == "AUTO_LAND" and "COM_OF_LOSS_T" in left[0]["why"]
    assert left[0]["t"] == pytest.approx(last + COM_OF_LOSS_T_S + 0.01)
    c.update(last + 3.0)                                     # the position estimate aged too: Descend
    assert c.nav_state == VS.NAVIGATION_STATE_DESCEND
    c.on_offboard_control_mode(last + 3.1, **DIRECT)         # the stream is back: the fallback clears
    assert c.nav_state == VS.NAVIGATION_STATE_OFFBOARD and not c.failsafe
    c.on_actuator_motors(last + 3.1, HOVER)
    assert np.allclose(c.motor_output(last + 3.1), 0.6)


def test_com_of_loss_t_is_an_option():
    c = Commander(com_of_loss_t=0.3)
    t = stream(c, 0.0, 0.2)
    c.on_command(t, **OFFBOARD), c.on_command(t, **ARM)
    c.update(t + 0.25)
    assert c.nav_state == VS.NAVIGATION_STATE_OFFBOARD
    c.update(t + 0.31)
    assert c.nav_state == VS.NAVIGATION_STATE_DESCEND      # no visual odometry: no Land
    with pytest.raises(ValueError, match="COM_OF_LOSS_T"):
        Commander(com_of_loss_t=0.0)


def test_nan_is_a_disarmed_motor_and_values_are_clipped():
    c, t = in_offboard_armed()
    c.on_actuator_motors(t, [math.nan, 0.5, 1.7, -0.2] + [0.9] * 8)
    assert c.motor_output(t).tolist() == [0.0, 0.5, 1.0, 0.0]


@pytest.mark.parametrize("case", ["not armed", "not offboard", "not direct_actuator"])
def test_motors_ignored_unless_armed_in_offboard_with_direct_actuator(case):
    c = Commander()
    t = stream(c, 0.0, 0.2, **({"attitude": True} if case == "not direct_actuator" else DIRECT))
    if case != "not offboard":
        c.on_command(t, **OFFBOARD)
    else:
        c.on_visual_odometry(t)                              # armed in Hold instead
    if case != "not armed":
        assert c.on_command(t, **ARM).result == ACK.VEHICLE_CMD_RESULT_ACCEPTED
    c.on_actuator_motors(t, HOVER)
    assert c.motor_output(t) is None
    assert c.dropped == {f"motors_{case.replace(' ', '_')}": 1}


def test_disarm_stops_the_motors_and_events_name_the_transitions():
    c, t = in_offboard_armed(10.0)
    c.on_actuator_motors(t, HOVER)
    assert np.allclose(c.motor_output(t), 0.6)
    assert c.on_command(t + 0.1, **DISARM).result == ACK.VEHICLE_CMD_RESULT_ACCEPTED   # landed (the default)
    assert np.all(c.motor_output(t + 0.1) == 0.0)
    names = [e["event"] for e in c.events]
    assert names == ["entered offboard", "armed", "disarmed"]
    assert c.events[0]["why"] == "DO_SET_MODE offboard accepted"
