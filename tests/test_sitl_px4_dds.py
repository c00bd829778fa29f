"""The SITL vehicle behind PX4's uXRCE-DDS topics (runtime/sitl/px4_commander.py, px4_dds.py).

First the commander's offboard state machine, pure, on a fake clock (t in s); then the virtual
PX4 over loopback DDS with a scripted companion made of the link's own types and QoS
(runtime/link/px4_msgs.py, runtime/link/dds.py), each test on its own DDS domain.
"""
import math

import numpy as np
import pytest

from tiltmrac.runtime.link.px4_msgs import MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, PX4_CUSTOM_MAIN_MODE_OFFBOARD
from tiltmrac.runtime.link.px4_msgs import VehicleCommand as VC
from tiltmrac.runtime.link.px4_msgs import VehicleCommandAck as ACK
from tiltmrac.runtime.link.px4_msgs import VehicleStatus as VS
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


# ---------------------------------------------------------------------- over loopback DDS
import time  # noqa: E402

from cyclonedds.sub import InvalidSample  # noqa: E402

from tiltmrac.runtime.link import dds  # noqa: E402
from tiltmrac.runtime.link.px4_msgs import MESSAGES  # noqa: E402
from tiltmrac.runtime.sitl.px4_dds import VirtualPx4, publish_interval_s  # noqa: E402

PERIOD_S = 1.0 / 150.0                 # the SitlVehicle's control period
EULER, OMEGA = [0.05, -0.02, 0.3], [0.1, 0.2, -0.3]


class Companion:
    """A scripted companion on the link's wire layer: its writers on /fmu/in, its readers on /fmu/out."""

    IN = ("offboard_control_mode", "actuator_motors", "vehicle_command", "vehicle_visual_odometry")
    OUT = ("vehicle_attitude", "vehicle_angular_velocity", "vehicle_odometry", "vehicle_status",
           "vehicle_command_ack", "timesync_status")

    def __init__(self, domain, version):
        self.version, self.T = version, MESSAGES[version]
        self.p = dds.Participant(domain)
        self.w = {n: self.p.writer(n, version, dds.companion_writer_qos()) for n in self.IN}
        self.r = {n: self.p.reader(n, version, dds.companion_reader_qos(16)) for n in self.OUT}
        self.got = {n: [] for n in self.OUT}         # (monotonic s received, sample)

    def poll(self):
        for n, rd in self.r.items():
            for s in rd.take(N=64):
                if not isinstance(s, InvalidSample):             # the vehicle's writers going away
                    self.got[n].append((time.monotonic(), s))

    def stream(self, direct_actuator=True):
        self.w["offboard_control_mode"].write(self.T["OffboardControlMode"](
            timestamp=int(time.time() * 1e6), direct_actuator=direct_actuator))

    def motors(self, n):
        self.w["actuator_motors"].write(self.T["ActuatorMotors"](
            timestamp=int(time.time() * 1e6), control=list(n) + [math.nan] * (12 - len(n))))

    def command(self, **kw):
        VCm = self.T["VehicleCommand"]
        self.w["vehicle_command"].write(VCm(timestamp=int(time.time() * 1e6), target_system=1, target_component=1,
                                            source_system=245, source_component=191, from_external=True,
                                            **{k: v for k, v in kw.items() if k not in ("target_system",)}))

    def acks(self):
        return [(s.command, s.result) for _, s in self.got["vehicle_command_ack"]]

    def status(self):
        s = self.got["vehicle_status"][-1][1] if self.got["vehicle_status"] else None
        return None if s is None else (s.arming_state, s.nav_state, s.failsafe)

    def close(self):
        self.p.close()


@pytest.fixture
def pair(dds_domain, request):
    """(VirtualPx4, Companion) on this test's domain, for the release in request.param (default 1.15)."""
    version = getattr(request, "param", "1.15")
    vp, co = VirtualPx4(version, dds_domain), Companion(dds_domain, version)
    yield vp, co
    co.close()
    vp.close()


def run(vp, co, seconds, script=lambda k, t: None):
    """Step the virtual PX4 at the SITL's 150 Hz for seconds of wall time; script(k, t) acts as the
    companion each period (t: s since the start). Returns the last latest_controls."""
    t0 = time.monotonic()
    k, out = 0, None
    while time.monotonic() - t0 < seconds:
        now = time.monotonic()
        out = vp.latest_controls(now)
        vp.send_state(now, EULER, OMEGA)
        script(k, now - t0)
        co.poll()
        k += 1
        time.sleep(max(0.0, t0 + k * PERIOD_S - time.monotonic()))
    return out


def handshake(k, t, co, at=(0.3, 0.5), motors=(0.6, 0.6, 0.6, 0.6)):
    """The companion's part: OffboardControlMode every period; offboard at at[0] s, arm at at[1] s,
    ActuatorMotors after."""
    co.stream()
    if t > at[0] and not getattr(co, "sent_mode", False):
        co.command(command=VC.VEHICLE_CMD_DO_SET_MODE, param1=1.0, param2=float(PX4_CUSTOM_MAIN_MODE_OFFBOARD))
        co.sent_mode = True
    if t > at[1] and not getattr(co, "sent_arm", False):
        co.command(command=VC.VEHICLE_CMD_COMPONENT_ARM_DISARM, param1=1.0)
        co.sent_arm = True
    if t > at[1]:
        co.motors(motors)


@pytest.mark.parametrize("pair", ["1.15", "1.16"], indirect=True)
def test_attitude_at_pxs_cap_with_its_qos_type_and_topic_names(pair):
    """At 150 Hz periods the vehicle publishes attitude, rates and odometry at PX4's 100 Hz cap, status at
    2 Hz, timesync at 1 Hz, on the release's topic names (vehicle_status_v1 from 1.16) and type names,
    with PX4's writer and reader QoS."""
    vp, co = pair
    co.sent_mode = True
    run(vp, co, 0.5)                                         # discovery
    for n in co.got:
        co.got[n].clear()
    run(vp, co, 2.0)
    hz = {n: len(v) / 2.0 for n, v in co.got.items()}
    for n in ("vehicle_attitude", "vehicle_angular_velocity", "vehicle_odometry"):
        assert 85.0 <= hz[n] <= 1.0 / publish_interval_s(n, vp.version) + 1.0, hz
    assert 3 <= len(co.got["vehicle_status"]) <= 6 and 1 <= len(co.got["timesync_status"]) <= 3, hz
    a = co.got["vehicle_attitude"][-1][1]
    assert type(a).__name__ == "VehicleAttitude" and np.linalg.norm(a.q) == pytest.approx(1.0, abs=1e-6)
    assert vp.writers["vehicle_status"].topic.name == dds.topic("vehicle_status", "out", vp.version)
    assert vp.writers["vehicle_status"].topic.typename == "px4_msgs::msg::dds_::VehicleStatus_"
    for n, w in vp.writers.items():                              # best-effort, transient-local, keep-last
        assert set(dds.px4_writer_qos()) <= set(w.get_qos()), n
    for n, r in vp.readers.items():                              # best-effort, volatile, keep-last 2 x queue
        assert set(dds.px4_reader_qos(n)) <= set(r.get_qos()), n


def test_full_handshake_over_dds(pair):
    """Stream, DO_SET_MODE offboard, arm: both ACCEPTED, VehicleStatus armed in offboard, the motors
    run the companion's ActuatorMotors; an arm before the stream is TEMPORARILY_REJECTED."""
    vp, co = pair
    co.sent_mode = True
    run(vp, co, 0.6, lambda k, t: t > 0.3 and not getattr(co, "early", False) and (
        co.command(command=VC.VEHICLE_CMD_COMPONENT_ARM_DISARM, param1=1.0), setattr(co, "early", True)))
    assert co.acks() == [(VC.VEHICLE_CMD_COMPONENT_ARM_DISARM, ACK.VEHICLE_CMD_RESULT_TEMPORARILY_REJECTED)]
    co.sent_mode = False
    out = run(vp, co, 1.2, lambda k, t: handshake(k, t, co))
    assert co.acks()[1:] == [(VC.VEHICLE_CMD_DO_SET_MODE, ACK.VEHICLE_CMD_RESULT_ACCEPTED),
                             (VC.VEHICLE_CMD_COMPONENT_ARM_DISARM, ACK.VEHICLE_CMD_RESULT_ACCEPTED)]
    assert co.status() == (VS.ARMING_STATE_ARMED, VS.NAVIGATION_STATE_OFFBOARD, False)
    assert np.allclose(out[0], 0.6) and out[1] == 0.0
    assert [e["event"] for e in vp.events] == ["arming denied", "entered offboard", "armed"]


def test_offboard_loss_over_dds(pair):
    """The vehicle stops hearing OffboardControlMode: COM_OF_LOSS_T later VehicleStatus says DESCEND (no
    visual odometry) in failsafe, the motors idle although ActuatorMotors keep coming."""
    vp, co = pair
    run(vp, co, 1.2, lambda k, t: handshake(k, t, co))
    assert np.allclose(vp.latest_controls(time.monotonic())[0], 0.6)
    t_loss = time.monotonic()
    vp.stop_hearing("offboard_control_mode")
    left = []

    def script(k, t):
        handshake(k, 2.0, co)
        if not left and co.status() and co.status()[1] != VS.NAVIGATION_STATE_OFFBOARD:
            left.append(time.monotonic() - t_loss)
    out = run(vp, co, 1.6, script)
    assert co.status() == (VS.ARMING_STATE_ARMED, VS.NAVIGATION_STATE_DESCEND, True)
    assert left and COM_OF_LOSS_T_S - 0.05 <= left[0] <= COM_OF_LOSS_T_S + 0.3, left
    assert np.all(out[0] == 0.0)
    assert vp.dropped["offboard_control_mode_not_heard"] > 100 and vp.dropped["motors_not_offboard"] > 50
    assert vp.events[-1]["event"] == "left offboard" and "COM_OF_LOSS_T" in vp.events[-1]["why"]


def test_dds_stall_over_dds(pair):
    """A 1.5 s stall: nothing published, what the companion writes is lost, offboard is lost after
    COM_OF_LOSS_T; after the stall the companion's stream brings offboard back."""
    vp, co = pair
    run(vp, co, 1.2, lambda k, t: handshake(k, t, co))
    vp.stall(time.monotonic(), 1.5)
    n_att = len(co.got["vehicle_attitude"])
    run(vp, co, 1.4, lambda k, t: handshake(k, 2.0, co))
    assert len(co.got["vehicle_attitude"]) - n_att <= 2          # at most what was in flight
    assert vp.commander.nav_state == VS.NAVIGATION_STATE_DESCEND and np.all(vp.latest_controls(time.monotonic())[0] == 0)
    assert vp.dropped["dds_stalled"] > 100
    run(vp, co, 0.6, lambda k, t: handshake(k, 2.0, co))
    assert co.status() == (VS.ARMING_STATE_ARMED, VS.NAVIGATION_STATE_OFFBOARD, False)
    assert np.allclose(vp.latest_controls(time.monotonic())[0], 0.6)
    names = [e["event"] for e in vp.events]
    assert names[-2:] == ["left offboard", "entered offboard"] and "regained" in vp.events[-1]["why"]


# ---------------------------------------------------------------------- the command line
from tiltmrac.runtime.cli import main  # noqa: E402
from tiltmrac.runtime.core.exit_codes import ExitCode  # noqa: E402


@pytest.mark.parametrize("args, says", [
    (["--autopilot", "px4-dds", "--px4-version", "2.0"], "--px4-version '2.0'"),
    (["--autopilot", "px4-dds", "--dds-domain", "233"], "--dds-domain 233"),
    (["--autopilot", "px4-dds", "--com-of-loss-t", "0"], "--com-of-loss-t 0.0"),
    (["--autopilot", "px4-dds", "--com-of-loss-t", "nan"], "--com-of-loss-t nan"),
    (["--autopilot", "px4-dds", "--fault", "dds-stall@1"], "dds-stall needs its duration"),
    (["--autopilot", "px4-dds", "--fault", "dds-stall@1:-2"], "dds-stall needs its duration"),
    (["--autopilot", "px4-dds", "--fault", "offboard-loss@1:3"], "offboard-loss takes no argument"),
    (["--autopilot", "px4-dds", "--fault", "autopilot-close@1"], "a MAVLink fault"),
    (["--fault", "offboard-loss@1"], "needs --autopilot px4-dds"),
    (["--fault", "dds-stall@1:2"], "needs --autopilot px4-dds"),
    (["--dds-domain", "3"], "--dds-domain: only with --autopilot px4-dds"),
    (["--tilts", "px4"], "needs --autopilot px4-dds"),
    (["--autopilot", "px4-dds", "--tilts", "pwm"], "--tilts 'pwm'"),
])
def test_bad_px4_dds_arguments_are_one_line_and_bad_input(args, says, capsys, tmp_path):
    code = main(["sitl", "scenarios/paper_cart.toml", "--servo-link", str(tmp_path / "s"), *args])
    err = capsys.readouterr().err
    assert code == ExitCode.BAD_INPUT and says in err and err.count("\n") == 1, err
    assert not (tmp_path / "s").exists()                      # refused before anything opened


def test_attitude_and_rates_arrive_as_the_links_frames_read_them(pair):
    """What the vehicle publishes, read back with the link's conversion (frames.attitude_from_px4),
    is the euler and omega the vehicle was given: VehicleAttitude, VehicleAngularVelocity and
    VehicleOdometry's q and rates alike."""
    from tiltmrac.runtime.link.frames import attitude_from_px4
    vp, co = pair
    run(vp, co, 0.5)
    a, w, o = (co.got[n][-1][1] for n in ("vehicle_attitude", "vehicle_angular_velocity", "vehicle_odometry"))
    for q, rates in ((a.q, w.xyz), (o.q, o.angular_velocity)):
        euler, omega = attitude_from_px4(np.asarray(q, float), np.asarray(rates, float))
        assert np.allclose(euler, EULER, atol=1e-6) and np.allclose(omega, OMEGA, atol=1e-6)
    assert all(math.isnan(x) for x in o.position)                  # no visual odometry: no position estimate


@pytest.mark.parametrize("pair", ["1.15", "1.17"], indirect=True)
def test_status_changes_go_out_at_once_within_the_releases_rate_limit(pair):
    """The handshake's two changes (offboard, then armed 13 ms later): 1.15 publishes each at once;
    1.17's rate_limit (5 Hz) holds the second back until 200 ms after the first."""
    vp, co = pair
    co.sent_mode = True
    run(vp, co, 0.6)
    co.got["vehicle_status"].clear()
    co.sent_mode = False
    run(vp, co, 0.8, lambda k, t: handshake(k, t, co, at=(0.1, 0.12)))
    rx = [t for t, s in co.got["vehicle_status"]]
    states = [(s.arming_state, s.nav_state) for _, s in co.got["vehicle_status"]]
    i = states.index((VS.ARMING_STATE_DISARMED, VS.NAVIGATION_STATE_OFFBOARD))
    j = states.index((VS.ARMING_STATE_ARMED, VS.NAVIGATION_STATE_OFFBOARD))
    gap = rx[j] - rx[i]
    if vp.version == "1.17":
        assert 0.18 <= gap <= 0.25, gap
    else:
        assert gap <= 0.05, gap


def test_actuator_servos_pass_as_the_motors_do_and_a_nan_servo_holds():
    c = Commander()
    c.on_actuator_servos(0.0, [0.5] * 8)
    assert c.servo_output() is None and c.dropped["servos_not_armed"] == 1
    c, t = in_offboard_armed()
    c.on_actuator_servos(t, [0.5, -0.25, 2.0, math.nan] + [math.nan] * 4)
    assert c.servo_output().tolist() == [0.5, -0.25, 1.0, 0.0]
    c.on_actuator_servos(t, [math.nan, 0.1, 0.1, 0.1])
    assert c.servo_output().tolist() == [0.5, 0.1, 0.1, 0.1]


def test_tilts_through_px4_reach_the_plant_as_the_companions_px4servos_writes_them(pair):
    """The companion's Px4Servos mapping (control = alpha / DEFAULT_LIMIT_RAD) read back by the SITL's
    tilt source (control x the paper mission's alpha_max) gives the tilts the companion commanded."""
    from tiltmrac.runtime.flight.servos import DEFAULT_LIMIT_RAD
    from tiltmrac.runtime.link.ax12 import RAD_PER_TICK
    from tiltmrac.runtime.sitl.app import _Px4Tilts
    from tiltmrac.runtime.sitl.vehicle import ZERO_TICKS
    vp, co = pair
    import warnings

    from tiltmrac.runtime.mission.scenario import load
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        alpha_max = load("scenarios/paper_cart.toml").controller_params()["alpha_max"]
    tilts = _Px4Tilts(vp, bus=None, limit_rad=alpha_max)
    assert np.all(tilts.goal_ticks() == ZERO_TICKS)
    alpha = np.array([0.2, -0.1, 0.05, -0.3])
    w = co.p.writer("actuator_servos", vp.version, dds.companion_writer_qos())

    def script(k, t):
        handshake(k, t, co)
        if t > 0.5:
            w.write(co.T["ActuatorServos"](control=list(alpha / DEFAULT_LIMIT_RAD) + [math.nan] * 4))
    run(vp, co, 1.0, script)
    assert np.allclose((tilts.goal_ticks() - ZERO_TICKS) * RAD_PER_TICK, alpha, atol=1e-6)


def test_timestamps_as_pxs_client_converts_them(pair):
    """Out: the agent host's Unix time (us). In: an OffboardControlMode stamped 1.2 s ago is 1.2 s old to
    PX4 (no offboard signal, the arm refused); stamped 0 it is "now" (the arm accepted). (A stamp from
    before PX4's boot wraps round in PX4's uint64 arithmetic and clamps to "now": hence the wait.)"""
    vp, co = pair
    run(vp, co, 1.5)
    old = lambda: co.w["offboard_control_mode"].write(co.T["OffboardControlMode"](        # noqa: E731
        timestamp=int((time.time() - 1.2) * 1e6), direct_actuator=True))
    zero = lambda: co.w["offboard_control_mode"].write(co.T["OffboardControlMode"](timestamp=0, direct_actuator=True))  # noqa: E731
    arm = dict(command=VC.VEHICLE_CMD_COMPONENT_ARM_DISARM, param1=1.0)
    mode = dict(command=VC.VEHICLE_CMD_DO_SET_MODE, param1=1.0, param2=float(PX4_CUSTOM_MAIN_MODE_OFFBOARD))
    run(vp, co, 0.4, lambda k, t: (old(), k == 30 and (co.command(**mode), co.command(**arm))))
    assert co.acks() == [(VC.VEHICLE_CMD_DO_SET_MODE, ACK.VEHICLE_CMD_RESULT_ACCEPTED),
                         (VC.VEHICLE_CMD_COMPONENT_ARM_DISARM, ACK.VEHICLE_CMD_RESULT_TEMPORARILY_REJECTED)]
    run(vp, co, 0.3, lambda k, t: (zero(), k == 20 and co.command(**arm)))
    assert co.acks()[-1] == (VC.VEHICLE_CMD_COMPONENT_ARM_DISARM, ACK.VEHICLE_CMD_RESULT_ACCEPTED)
    rx, a = co.got["vehicle_attitude"][-1]
    assert abs(a.timestamp / 1e6 - (time.time() - (time.monotonic() - rx))) < 0.05
