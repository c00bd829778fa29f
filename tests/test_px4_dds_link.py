"""The px4-dds autopilot link (runtime/flight/px4_dds.py) against a scripted PX4 on loopback DDS.

``ScriptedPx4`` is PX4's side of the uXRCE-DDS bridge as far as the link sees it, built from the
same types, topic names and QoS (runtime/link/dds.py: PX4's readers on /fmu/in, its writers on
/fmu/out): it answers VehicleCommand with VehicleCommandAck as PX4's commander does (or as a test
scripts it: denied, silent), publishes VehicleStatus, VehicleAttitude and VehicleAngularVelocity,
and records what the companion writes. It runs in the test's own thread: the link's handshake
calls it every period (``pump``), a fake clock makes the waits instant.
"""
import itertools
import math

import numpy as np
import pytest
from test_runner import CONFIG, FakeMocap, FakeServos, Recorder

from tiltmrac.runtime import cli
from tiltmrac.runtime.core.exit_codes import ExitCode
from tiltmrac.runtime.flight import px4_dds
from tiltmrac.runtime.flight.config import FlyConfigError, load_fly_config
from tiltmrac.runtime.flight.mocap import MocapSample
from tiltmrac.runtime.flight.px4_dds import Px4DdsAutopilot, Px4LinkError, Px4Refused, Px4Servos
from tiltmrac.runtime.flight.runner import FAILSAFE, Runner
from tiltmrac.runtime.flight.thrust_map import ThrustMap
from tiltmrac.runtime.link import dds, px4_msgs
from tiltmrac.runtime.link.frames import attitude_from_px4, quaternion_from_euler
from tiltmrac.runtime.mission.scenario import load

pytestmark = pytest.mark.filterwarnings("ignore::tiltmrac.runtime.params.ParameterWarning")

CMD = px4_msgs.VehicleCommand
ACK = px4_msgs.VehicleCommandAck
STATUS = px4_msgs.VehicleStatus          # the constants are the same in every version
RATE_HZ = 150.0


class FakeClock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t

    def sleep(self, s):
        self.t += max(s, 1e-4)


class ScriptedPx4:
    """PX4 behind the bridge (module docstring). results: {command id: VehicleCommandAck result};
    silent: command ids never answered; attitude_period_s: its VehicleAttitude stream's period."""

    def __init__(self, domain, version, results=None, silent=(), attitude_period_s=0.010, euler=(0.1, -0.2, 0.3),
                 attitude_gaps_s=None):
        self.p, self.version = dds.Participant(domain), version
        self.readers = {n: self.p.reader(n, version, dds.px4_reader_qos(n))
                        for n, t in dds.TOPICS.items() if t.direction == "in"}
        self.writers = {n: self.p.writer(n, version, dds.px4_writer_qos())
                        for n, t in dds.TOPICS.items() if t.direction == "out"}
        self.results, self.silent = dict(results or {}), set(silent)
        self.attitude_period_s, self.euler = attitude_period_s, euler
        # the gaps between attitudes, cycled (PX4's rate cap on a faster source spaces them unevenly)
        self.attitude_gaps_s = itertools.cycle(attitude_gaps_s or [attitude_period_s])
        self.nav_state, self.arming_state = STATUS.NAVIGATION_STATE_POSCTL, STATUS.ARMING_STATE_DISARMED
        self.got = {n: [] for n in self.readers}         # (now, sample) of everything the companion wrote
        self.next_attitude, self.stamp_us = None, 1_000_000
        self.mute = False                                # True: PX4's /fmu/out goes silent (a stall)

    def step(self, now):
        for name, r in self.readers.items():
            for s in dds.take(r):
                self.got[name].append((now, s))
                if name == "vehicle_command":
                    self._answer(now, s)
        self._publish(now)

    def _answer(self, now, cmd):
        if cmd.command in self.silent:
            return
        result = self.results.get(cmd.command, ACK.VEHICLE_CMD_RESULT_ACCEPTED)
        ocm = [t for t, _ in self.got["offboard_control_mode"]]
        if cmd.command == CMD.VEHICLE_CMD_DO_SET_MODE and (not ocm or now - ocm[-1] > 0.5):
            result = ACK.VEHICLE_CMD_RESULT_TEMPORARILY_REJECTED        # no offboard signal
        if result == ACK.VEHICLE_CMD_RESULT_ACCEPTED:
            if cmd.command == CMD.VEHICLE_CMD_DO_SET_MODE and cmd.param2 == px4_msgs.PX4_CUSTOM_MAIN_MODE_OFFBOARD:
                self.nav_state = STATUS.NAVIGATION_STATE_OFFBOARD
            if cmd.command == CMD.VEHICLE_CMD_COMPONENT_ARM_DISARM:
                self.arming_state = STATUS.ARMING_STATE_ARMED if cmd.param1 == 1 else STATUS.ARMING_STATE_DISARMED
        self.writers["vehicle_command_ack"].write(ACK(
            command=cmd.command, result=result, target_system=cmd.source_system,
            target_component=cmd.source_component, from_external=True))

    def _publish(self, now):
        if self.mute:
            return
        cls = dds.message_type("vehicle_status", self.version)
        self.writers["vehicle_status"].write(cls(nav_state=self.nav_state, arming_state=self.arming_state))
        if self.next_attitude is None or now >= self.next_attitude:
            gap = next(self.attitude_gaps_s)
            self.next_attitude = now + gap
            self.stamp_us += int(round(gap * 1e6))
            self.writers["vehicle_angular_velocity"].write(px4_msgs.VehicleAngularVelocity(
                timestamp_sample=self.stamp_us, xyz=[0.1, 0.2, 0.3]))
            q = quaternion_from_euler(*self.euler)
            self.writers["vehicle_attitude"].write(px4_msgs.VehicleAttitude(
                timestamp=self.stamp_us, timestamp_sample=self.stamp_us, q=[float(x) for x in q]))

    def commands(self):
        return [s for _, s in self.got["vehicle_command"]]


@pytest.fixture(params=["1.15", "1.17"])
def version(request):
    return request.param


@pytest.fixture
def link(dds_domain, version):
    """(autopilot, px4, clock) on this test's domain; both participants closed at the end."""
    clock = FakeClock()
    px4 = ScriptedPx4(dds_domain, version)
    ap = Px4DdsAutopilot(dds.Participant(dds_domain), version, ThrustMap(10.0, 0.5), stream_period_s=1 / RATE_HZ,
                         clock=clock)
    yield ap, px4, clock
    ap.close()
    px4.p.close()


def engage(ap, px4, clock, timeout_s=5.0):
    ap.engage(timeout_s, pump=px4.step, sleep=clock.sleep)


def test_handshake_streams_offboard_control_mode_first_then_offboard_then_arm(link):
    ap, px4, clock = link
    engage(ap, px4, clock)
    assert ap.engaged and ap.in_control and ap.offboard and ap.armed
    ocm = px4.got["offboard_control_mode"]
    assert all(s.direct_actuator and not (s.position or s.velocity or s.acceleration or s.attitude
                                          or s.body_rate or s.thrust_and_torque) for _, s in ocm)
    t_mode = next(t for t, s in px4.got["vehicle_command"] if s.command == CMD.VEHICLE_CMD_DO_SET_MODE)
    before = [t for t, _ in ocm if t < t_mode]
    assert t_mode - before[0] >= px4_dds.OFFBOARD_PRESTREAM_S
    assert len(before) / (t_mode - before[0]) == pytest.approx(RATE_HZ, rel=0.1)      # at the loop's rate
    mode, arm = px4.commands()
    assert (mode.command, mode.param1, mode.param2) == (CMD.VEHICLE_CMD_DO_SET_MODE, 1.0, 6.0)
    assert (arm.command, arm.param1) == (CMD.VEHICLE_CMD_COMPONENT_ARM_DISARM, 1.0)
    for c in (mode, arm):
        assert (c.target_system, c.target_component, c.source_system, c.source_component) == (1, 1, 245, 191)
        assert c.from_external and c.timestamp > 0


@pytest.mark.parametrize("refused,what", [(CMD.VEHICLE_CMD_DO_SET_MODE, "offboard mode"),
                                          (CMD.VEHICLE_CMD_COMPONENT_ARM_DISARM, "arming")])
def test_a_denied_command_is_a_clear_error_and_nothing_more_is_asked(dds_domain, refused, what):
    clock = FakeClock()
    px4 = ScriptedPx4(dds_domain, "1.16", results={refused: ACK.VEHICLE_CMD_RESULT_DENIED})
    ap = Px4DdsAutopilot(dds.Participant(dds_domain), "1.16", ThrustMap(10.0, 0.5), clock=clock)
    try:
        with pytest.raises(Px4Refused, match=f"PX4 refused {what}.*VehicleCommandAck result DENIED"):
            engage(ap, px4, clock)
        assert not ap.engaged and px4.commands()[-1].command == refused
        assert px4.arming_state == STATUS.ARMING_STATE_DISARMED
    finally:
        ap.close()
        px4.p.close()


def test_an_unanswered_command_is_sent_three_times_then_fails(dds_domain):
    clock = FakeClock()
    px4 = ScriptedPx4(dds_domain, "1.17", silent={CMD.VEHICLE_CMD_DO_SET_MODE})
    ap = Px4DdsAutopilot(dds.Participant(dds_domain), "1.17", ThrustMap(10.0, 0.5), clock=clock)
    try:
        with pytest.raises(Px4LinkError, match="no VehicleCommandAck for offboard mode .* after 3 tries"):
            engage(ap, px4, clock)
        assert [c.confirmation for c in px4.commands()] == [0, 1, 2]
    finally:
        ap.close()
        px4.p.close()


def test_no_px4_at_all_is_a_link_error(dds_domain):
    clock = FakeClock()
    ap = Px4DdsAutopilot(dds.Participant(dds_domain), "1.17", ThrustMap(10.0, 0.5), clock=clock)
    try:
        with pytest.raises(Px4LinkError, match="no VehicleStatus from PX4"):
            ap.engage(2.0, sleep=clock.sleep)
    finally:
        ap.close()


def test_a_px4_of_another_version_is_not_heard(dds_domain):
    """1.15 publishes vehicle_status, a 1.16 companion listens on vehicle_status_v1: no status, a clear error."""
    clock = FakeClock()
    px4 = ScriptedPx4(dds_domain, "1.15")
    ap = Px4DdsAutopilot(dds.Participant(dds_domain), "1.16", ThrustMap(10.0, 0.5), clock=clock)
    try:
        with pytest.raises(Px4LinkError, match="px4_version"):
            ap.engage(1.0, pump=px4.step, sleep=clock.sleep)
    finally:
        ap.close()
        px4.p.close()


def test_thrusts_go_out_as_normalized_controls_with_nan_for_the_unused_eight(link):
    ap, px4, clock = link
    assert ap.send_thrusts([2.5, 2.5, 2.5, 2.5]) is not None
    px4.step(clock())
    assert px4.got["actuator_motors"] == []                  # not engaged: nothing reaches the motors
    engage(ap, px4, clock)
    n = ap.send_thrusts([2.5, 5.0, 7.5, 0.0])
    px4.step(clock())
    control = px4.got["actuator_motors"][-1][1].control
    assert np.allclose(control[:4], ThrustMap(10.0, 0.5).normalized([2.5, 5.0, 7.5, 0.0]), atol=1e-7)
    assert np.allclose(control[:4], n, atol=1e-7) and all(math.isnan(c) for c in control[4:])
    with pytest.raises(ValueError):
        ap.send_thrusts([1.0, math.nan, 1.0, 1.0])


def test_stop_and_close_send_nan_then_disarm(link):
    ap, px4, clock = link
    engage(ap, px4, clock)
    ap.stop_motors()
    px4.step(clock())
    assert all(math.isnan(c) for c in px4.got["actuator_motors"][-1][1].control)
    ap.close()
    px4.step(clock())
    assert all(math.isnan(c) for c in px4.got["actuator_motors"][-1][1].control)
    last = px4.commands()[-1]
    assert (last.command, last.param1) == (CMD.VEHICLE_CMD_COMPONENT_ARM_DISARM, 0.0)
    assert px4.arming_state == STATUS.ARMING_STATE_DISARMED


def test_leaving_offboard_hands_px4_the_vehicle(link):
    ap, px4, clock = link
    engage(ap, px4, clock)
    px4.nav_state = STATUS.NAVIGATION_STATE_AUTO_LOITER     # e.g. the pilot's switch, or PX4's own failsafe
    px4.step(clock())
    ap.update(clock())
    assert ap.offboard_lost.startswith("left offboard") and not ap.in_control
    before = len(px4.got["actuator_motors"])
    ap.send_thrusts([2.5] * 4)
    ap.stop_motors()
    ap.close()
    px4.step(clock())
    assert len(px4.got["actuator_motors"]) == before         # not even NaN: PX4 flies now
    assert px4.commands()[-1].command == CMD.VEHICLE_CMD_COMPONENT_ARM_DISARM and px4.commands()[-1].param1 == 1.0


def test_attitude_and_rates_arrive_in_our_frames_and_the_stream_period_is_measured(link):
    ap, px4, clock = link
    assert ap.wait_readable(0.0) is False
    px4.step(clock())
    ap.update(clock())                                   # the first attitude already has its rates
    assert np.allclose(ap.attitude.omega, attitude_from_px4([1, 0, 0, 0], [0.1, 0.2, 0.3])[1], atol=1e-6)
    clock.sleep(px4.attitude_period_s)
    for _ in range(30):
        px4.step(clock())
        assert ap.wait_readable(0.05) is True
        ap.update(clock())
        clock.sleep(px4.attitude_period_s)
    euler, omega = attitude_from_px4(quaternion_from_euler(*px4.euler), [0.1, 0.2, 0.3])
    assert np.allclose(ap.attitude.euler, euler, atol=1e-6) and np.allclose(ap.attitude.omega, omega, atol=1e-6)
    assert ap.attitude_period_s == pytest.approx(0.010, rel=1e-6)
    assert ap.heartbeat_age(clock()) < 0.1 and ap.link_age(clock()) < 0.1


def test_mocap_is_forwarded_once_per_sample_in_ned(link):
    ap, px4, clock = link
    sample = MocapSample(clock(), 123, np.array([1.0, 2.0, 3.0]), np.array([0.5, np.nan, 0.0]))
    ap.send_mocap(sample, clock())
    ap.send_mocap(sample, clock())
    px4.step(clock())
    (_, odo), = px4.got["vehicle_visual_odometry"]
    assert odo.pose_frame == odo.POSE_FRAME_NED and odo.velocity_frame == odo.VELOCITY_FRAME_NED
    assert np.allclose(odo.position, [1.0, -2.0, -3.0]) and math.isnan(odo.q[0])
    assert odo.velocity[0] == 0.5 and math.isnan(odo.velocity[1]) and odo.timestamp_sample > 0


def test_px4_servos_normalize_the_tilts_and_write_only_in_control(link):
    ap, px4, clock = link
    servos = Px4Servos(ap, math.pi / 3, direction=(1, -1, 1, 1))
    limit = math.pi / 3
    assert np.allclose(servos.write_goals([limit / 2, limit / 2, 2 * limit, 0.0]), [0.5, -0.5, 1.0, 0.0])
    px4.step(clock())
    assert px4.got["actuator_servos"] == []
    engage(ap, px4, clock)
    servos.write_goals([0.1, 0.0, 0.0, -0.1])
    px4.step(clock())
    control = px4.got["actuator_servos"][-1][1].control
    assert np.allclose(control[:4], [0.1 / limit, 0.0, 0.0, -0.1 / limit], atol=1e-7)
    assert all(math.isnan(c) for c in control[4:]) and servos.poll_positions() is None


def fly_until_done(ap, px4, clock, at_150):
    """The runner on the engaged link, 150 cycles, then at_150(px4), until the loop ends or hands the
    vehicle to PX4 (2 s at most; the watch that follows: tests/test_runner_handover.py)."""
    cfg = load_fly_config(CONFIG)
    mocap, servos, rec = FakeMocap(), FakeServos(), Recorder()
    r = Runner(cfg, load(cfg[""]["mission"]), ap, mocap, servos, rec, log_event=rec.event)
    for k in range(300):
        if k == 150:
            at_150(px4)
        px4.step(clock())
        r.cycle(clock())
        if r.mode in ("done", "handed_over"):
            break
        clock.sleep(r.dt)
    return r, servos, rec


def test_the_runner_falls_to_offboard_lost_and_stops_commanding(link):
    ap, px4, clock = link
    engage(ap, px4, clock)
    r, servos, rec = fly_until_done(ap, px4, clock, lambda p: setattr(p, "nav_state", STATUS.NAVIGATION_STATE_AUTO_LOITER))
    assert r.mode == "handed_over" and r.failsafe == FAILSAFE["OFFBOARD_LOST"] and r.watch["cause"] == "OFFBOARD_LOST"
    assert not ap.streaming                                         # no more OffboardControlMode either
    kinds = [info.get("cause") for kind, info in rec.events if kind == "failsafe"]
    assert kinds == ["OFFBOARD_LOST"]
    assert len(px4.got["vehicle_visual_odometry"]) >= 100          # the mocap went to PX4 every cycle
    flown = [s for _, s in px4.got["actuator_motors"]]
    assert flown and all(np.all(np.isfinite(s.control[:4])) for s in flown)   # no NaN, no stop after the loss
    assert np.allclose(servos.goals[-1], 0.0)                      # tilts to 0


# --- configuration and the command line -------------------------------------------------------

def test_an_unknown_px4_version_is_one_line_naming_the_file_and_key(tmp_path):
    with pytest.raises(FlyConfigError) as err:
        load_fly_config(CONFIG, ['autopilot.link="px4-dds"', 'autopilot.px4_version="1.14"'])
    assert err.value.key == "autopilot.px4_version" and "1.15, 1.16, 1.17" in err.value.reason
    with pytest.raises(FlyConfigError, match="needs autopilot.link"):
        load_fly_config(CONFIG, ['servos.link="px4"'])
    with pytest.raises(FlyConfigError, match="file:// URI"):
        load_fly_config(CONFIG, ['autopilot.dds_config="cyclonedds.xml"'])
    cfg = load_fly_config(CONFIG, ['autopilot.link="px4-dds"', 'autopilot.url="garbage"'])
    assert cfg["autopilot"]["link"] == "px4-dds"                   # the MAVLink url is not the DDS link's


def test_a_refusal_exits_link_failed_in_one_line(monkeypatch, capsys):
    from tiltmrac.runtime.flight import app

    def refused(*a, **k):
        raise Px4Refused("arming (COMPONENT_ARM_DISARM)", "DENIED")
    monkeypatch.setattr(app, "fly", refused)
    assert cli.main(["fly", CONFIG]) == ExitCode.LINK_FAILED
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["tiltmrac: error: autopilot: PX4 refused arming (COMPONENT_ARM_DISARM): VehicleCommandAck result DENIED"]


def test_px4_going_away_is_silence_not_an_error(link):
    """When PX4's writers go (the agent restarts), DDS delivers sample-less notices: the link skips
    them, and the ages grow until the runner's failsafes act."""
    ap, px4, clock = link
    px4.step(clock())
    ap.update(clock())
    heard = ap.last_heard
    px4.p.close()
    clock.sleep(0.5)
    ap.update(clock())
    assert ap.last_heard == heard and ap.link_age(clock()) >= 0.5


def test_no_attitude_counts_before_the_first_rates(link):
    """PX4 without vehicle_angular_velocity and vehicle_odometry on the bridge: no attitude, so the loop
    never starts (LINK_FAILED) instead of flying on NaN rates."""
    ap, px4, clock = link
    px4.writers["vehicle_attitude"].write(px4_msgs.VehicleAttitude(timestamp_sample=5, q=[1.0, 0.0, 0.0, 0.0]))
    ap.update(clock())
    assert ap.attitude is None and ap.ignored == 1


def test_rates_fall_back_to_vehicle_odometry(link):
    ap, px4, clock = link
    px4.writers["vehicle_odometry"].write(px4_msgs.VehicleOdometry(angular_velocity=[0.4, 0.5, 0.6]))
    px4.writers["vehicle_attitude"].write(px4_msgs.VehicleAttitude(timestamp_sample=5, q=[1.0, 0.0, 0.0, 0.0]))
    ap.update(clock())
    assert np.allclose(ap.attitude.omega, [0.4, -0.5, -0.6], atol=1e-6)


def test_a_silent_px4_is_handed_the_vehicle_not_a_motor_stop(link):
    """A DDS stall (PX4 heard no more): ATTITUDE_STALE hands the vehicle over, and the link stops streaming
    OffboardControlMode and writes nothing to the motors, so PX4's offboard-loss failsafe flies."""
    ap, px4, clock = link
    engage(ap, px4, clock)
    r, servos, rec = fly_until_done(ap, px4, clock, lambda p: setattr(p, "mute", True))
    assert r.mode == "handed_over" and r.watch["cause"] == "ATTITUDE_STALE" and ap.handed_over and not ap.streaming
    px4.step(clock())                                                # what the last cycle wrote
    n_ocm, flown = len(px4.got["offboard_control_mode"]), [s for _, s in px4.got["actuator_motors"]]
    ap.update(clock())
    ap.close()
    px4.step(clock())
    assert len(px4.got["offboard_control_mode"]) == n_ocm
    assert [s for _, s in px4.got["actuator_motors"]] == flown and all(np.all(np.isfinite(s.control[:4])) for s in flown)
    assert px4.commands()[-1].param1 == 1.0                          # no disarm either


def test_a_landing_ends_with_nan_to_the_motors(link):
    ap, px4, clock = link
    engage(ap, px4, clock)
    cfg = load_fly_config(CONFIG)
    r = Runner(cfg, load(cfg[""]["mission"]), ap, FakeMocap(), FakeServos(), Recorder())
    r.cycle(clock())
    r._finish(clock(), "landed")
    px4.step(clock())
    assert all(math.isnan(c) for c in px4.got["actuator_motors"][-1][1].control)


@pytest.mark.parametrize("gaps_s,period_s,synced", [
    ([0.010], 0.010, False),
    ([1 / 150], 1 / 150, True),
    ([1 / 150, 2 / 150], 0.010, False),        # 100 Hz capped on a 150 Hz source: gaps of 6.7 and 13.3 ms
], ids=["100Hz", "150Hz", "100Hz-capped-150Hz-source"])
def test_the_loop_syncs_to_px4s_attitude_only_at_its_own_rate(dds_domain, gaps_s, period_s, synced):
    """PX4's default 100 Hz cap: the 150 Hz loop runs on its timer with the newest sample, also when the
    cap spaces the samples unevenly (each short gap alone looks like 150 Hz); a stream configured to the
    loop's rate starts the cycles (runner._synced, SYNC_RATE_TOLERANCE)."""
    clock = FakeClock()
    px4 = ScriptedPx4(dds_domain, "1.15", attitude_gaps_s=gaps_s)
    ap = Px4DdsAutopilot(dds.Participant(dds_domain), "1.15", ThrustMap(10.0, 0.5), clock=clock)
    try:
        for _ in range(120):                    # 0.8 s: the estimate's window (0.5 s) filled
            px4.step(clock())
            ap.update(clock())
            clock.sleep(min(gaps_s))
        cfg = load_fly_config(CONFIG)
        r = Runner(cfg, load(cfg[""]["mission"]), ap, FakeMocap(), FakeServos(), Recorder())
        assert ap.attitude_period_s == pytest.approx(period_s, rel=0.02) and r._synced() is synced
    finally:
        ap.close()
        px4.p.close()
