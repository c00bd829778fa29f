"""After fly hands the vehicle to PX4 (OFFBOARD_LOST, HEARTBEAT_LOST, ATTITUDE_STALE on the px4-dds link),
the runner watches PX4's failsafe landing: the motion capture still goes to PX4's estimator, nothing is
commanded, and the outcome says what the measurements saw (runner.py, the watch).

On loopback DDS against the scripted PX4 of tests/test_px4_dds_link.py, on a fake clock: PX4's
failsafe is scripted (nav_state, arming_state) and the vehicle's descent is the fake motion capture's.
"""
import math

import numpy as np
import pytest
from test_px4_dds_link import STATUS, FakeClock, ScriptedPx4, engage
from test_runner import CONFIG, FakeAutopilot, FakeMocap, FakeServos, Recorder
from test_runner import runner as mavlink_runner

from tiltmrac.runtime import cli
from tiltmrac.runtime.core.exit_codes import ExitCode
from tiltmrac.runtime.flight import app
from tiltmrac.runtime.flight.config import load_fly_config
from tiltmrac.runtime.flight.flightlog import EVENTS, MODES, read_events
from tiltmrac.runtime.flight.px4_dds import Px4DdsAutopilot
from tiltmrac.runtime.flight.runner import (
    FAILSAFE,
    LAND_CONFIRM_S,
    MODE,
    PX4_FAIL_ACT_T_S,
    PX4_LAND_SPEED_M_S,
    PX4_OF_LOSS_T_S,
    WATCH_MARGIN_S,
    Runner,
    watch_bound_s,
)
from tiltmrac.runtime.flight.thrust_map import ThrustMap
from tiltmrac.runtime.link import dds
from tiltmrac.runtime.mission.scenario import load

pytestmark = pytest.mark.filterwarnings("ignore::tiltmrac.runtime.params.ParameterWarning")

HEIGHT_M = 1.0                      # the fake vehicle's height until its failsafe descends


@pytest.fixture
def px4_link(dds_domain):
    """(autopilot engaged, scripted PX4, clock) on this test's domain, PX4 1.17."""
    clock = FakeClock()
    px4 = ScriptedPx4(dds_domain, "1.17")
    ap = Px4DdsAutopilot(dds.Participant(dds_domain), "1.17", ThrustMap(10.0, 0.5), stream_period_s=1 / 150.0,
                         clock=clock)
    engage(ap, px4, clock)
    yield ap, px4, clock
    ap.close()
    px4.p.close()


class Px4Failsafe:
    """PX4's failsafe as the test scripts it, from the handover on: hold for hold_s, then (land=True) AUTO_LAND
    descending at MPC_LAND_SPEED to the ground, disarm 0.5 s after touchdown. The motion capture of the
    vehicle follows; its velocity NaN (not sent by the ground station: the watch differentiates)."""

    def __init__(self, mocap, land=True, hold_s=1.0):
        self.mocap, self.land, self.hold_s = mocap, land, hold_s
        self.t_handover = self.t_ground = None
        mocap.velocity = np.full(3, np.nan)

    def __call__(self, r, px4, now):
        if r.watch is None:
            return
        if self.t_handover is None:
            self.t_handover = now
            px4.nav_state = STATUS.NAVIGATION_STATE_AUTO_LOITER
        t = now - self.t_handover - self.hold_s
        if not self.land or t < 0:
            return
        px4.nav_state = STATUS.NAVIGATION_STATE_AUTO_LAND
        z = max(HEIGHT_M - PX4_LAND_SPEED_M_S * t, 0.0)
        self.mocap.position = np.array([0.0, 0.0, z])
        if z == 0.0 and self.t_ground is None:
            self.t_ground = now
        if self.t_ground is not None and now - self.t_ground >= 0.5:
            px4.arming_state = STATUS.ARMING_STATE_DISARMED


def fly(ap, px4, clock, fault_at_s, fault, script=None, mocap=None, seconds=30.0):
    """The runner on the engaged link: fault(px4) at fault_at_s, script(r, px4, now) every cycle; until done."""
    cfg = load_fly_config(CONFIG, ["duration_s=60.0"])
    mocap = mocap or FakeMocap()
    mocap.position = np.array([0.0, 0.0, HEIGHT_M])
    servos, rec = FakeServos(), Recorder()
    r = Runner(cfg, load(cfg[""]["mission"]), ap, mocap, servos, rec, log_event=rec.event)
    marks = {}
    for k in range(int(seconds / r.dt)):
        now = clock()
        if k == int(fault_at_s / r.dt):
            fault(px4)
        if script:
            script(r, px4, now)
        px4.step(now)
        if r.watch is not None and "handover" not in marks:     # what the cycle that handed over wrote, read
            marks["handover"] = {n: len(v) for n, v in px4.got.items()}
        r.cycle(now)
        if r.mode == "done":
            break
        clock.sleep(r.dt)
    px4.step(clock())                                      # what the last cycle wrote
    r.ended_at = clock()
    return r, rec, marks.get("handover")


def kinds(rec):
    return [kind for kind, _ in rec.events]


def event(rec, kind):
    return next(info for k, info in rec.events if k == kind)


def leave_offboard(px4):
    px4.nav_state = STATUS.NAVIGATION_STATE_AUTO_LOITER


def test_offboard_lost_then_px4_lands_is_failsafe_landed_with_the_mocap_fed_to_px4(px4_link):
    ap, px4, clock = px4_link
    mocap = FakeMocap()
    r, rec, at_handover = fly(ap, px4, clock, 1.0, leave_offboard, Px4Failsafe(mocap), mocap)
    assert r.failsafe == FAILSAFE["OFFBOARD_LOST"] and r.end_reason == "landed_by_autopilot" and r.landed_confirmed
    h = event(rec, "handover")
    assert h["cause"] == "OFFBOARD_LOST" and h["height_m"] == pytest.approx(HEIGHT_M)
    assert h["bound_s"] == pytest.approx(watch_bound_s(HEIGHT_M), abs=0.01) == r.watch["bound_s"]
    watch_s = event(rec, "landed_by_autopilot")["after_s"]
    assert 1.0 + HEIGHT_M / PX4_LAND_SPEED_M_S < watch_s < 1.0 + HEIGHT_M / PX4_LAND_SPEED_M_S + 0.5
    # the motion capture went on to PX4's estimator through the watch: one VehicleOdometry per new sample
    fed = len(px4.got["vehicle_visual_odometry"]) - at_handover["vehicle_visual_odometry"]
    watch_rows = [row for row in rec.rows if row["mode"] == MODE["handed_over"]]
    assert fed >= len(watch_rows) - 1 and len(watch_rows) >= watch_s * 150 - 2
    # nothing commanded after the handover: no ActuatorMotors, no OffboardControlMode; the log says NaN
    assert len(px4.got["actuator_motors"]) == at_handover["actuator_motors"]
    assert len(px4.got["offboard_control_mode"]) == at_handover["offboard_control_mode"]
    assert all(math.isnan(row.get("T_cmd_1", math.nan)) and math.isnan(row["command_latency_s"]) for row in watch_rows)
    assert watch_rows[-1]["q_z"] == pytest.approx(0.0) and watch_rows[0]["q_z"] == pytest.approx(HEIGHT_M)
    # PX4's states as the link saw them, then the landing; the outcome tells it
    states = [(i["nav_state"], i["arming_state"]) for k, i in rec.events if k == "autopilot_state"]
    assert states[:2] == [("AUTO_LOITER", "ARMED"), ("AUTO_LAND", "ARMED")]
    assert kinds(rec).index("handover") < kinds(rec).index("landed_by_autopilot")
    code, text = app.outcome(r)
    assert code is ExitCode.FAILSAFE_LANDED, text
    assert text.startswith("failsafe:OFFBOARD_LOST handed the vehicle to PX4; PX4's failsafe landed it (measured 0.00 m")


def test_no_descent_is_crashed_at_the_bound(px4_link):
    """PX4 holds (COM_OBL_RC_ACT = Hold, or a Land that never comes): the watch gives up after its bound."""
    ap, px4, clock = px4_link
    mocap = FakeMocap()
    r, rec, at_handover = fly(ap, px4, clock, 1.0, leave_offboard, Px4Failsafe(mocap, land=False), mocap)
    bound = PX4_OF_LOSS_T_S + PX4_FAIL_ACT_T_S + HEIGHT_M / PX4_LAND_SPEED_M_S + LAND_CONFIRM_S + WATCH_MARGIN_S
    end = event(rec, "autopilot_landing_unconfirmed")
    assert r.end_reason == "autopilot_landing_unconfirmed" and not r.landed_confirmed
    assert end["after_s"] == pytest.approx(bound, abs=2 * r.dt) and end["bound_s"] == pytest.approx(bound, abs=0.01)
    assert len(px4.got["vehicle_visual_odometry"]) - at_handover["vehicle_visual_odometry"] >= bound * 150 - 2
    code, text = app.outcome(r)
    assert code is ExitCode.CRASHED
    assert f"PX4's failsafe: landing not confirmed from the motion capture within {bound:.1f} s" in text
    assert "measured 1.00 m above the ground" in text


def test_mocap_stale_in_the_watch_is_crashed(px4_link):
    ap, px4, clock = px4_link
    mocap = FakeMocap()

    def mocap_dies(r, px4, now):
        if r.watch is not None and now - r.watch["t"] >= 1.0:
            mocap.on = False
    r, rec, _ = fly(ap, px4, clock, 1.0, leave_offboard, mocap_dies, mocap)
    assert r.end_reason == "mocap_stale" and r.failsafe == FAILSAFE["OFFBOARD_LOST"] | FAILSAFE["MOCAP_STALE"]
    assert 1.0 + 0.1 <= event(rec, "mocap_stale")["after_s"] <= 1.0 + 0.1 + 2 * r.dt     # mocap.timeout_ms
    code, text = app.outcome(r)
    assert code is ExitCode.CRASHED and "the motion capture went stale" in text


def test_px4_disarming_in_the_air_is_a_fall_not_a_landing(px4_link):
    """OFFBOARD_LOST "disarmed" at 1 m: the vehicle falls (free fall in the fake motion capture) and lies
    on the ground, at rest and level: the watch saw it sink faster than a drop from LANDED_HEIGHT_M."""
    ap, px4, clock = px4_link
    mocap = FakeMocap()
    mocap.velocity = np.full(3, np.nan)

    def fall(r, px4, now):
        if r.watch is not None:
            t = now - r.watch["t"]
            mocap.position = np.array([0.0, 0.0, max(HEIGHT_M - 0.5 * 9.81 * t * t, 0.0)])
    r, rec, _ = fly(ap, px4, clock, 1.0, lambda p: setattr(p, "arming_state", STATUS.ARMING_STATE_DISARMED),
                    fall, mocap)
    assert event(rec, "handover")["cause"] == "OFFBOARD_LOST" and r.end_reason == "autopilot_touchdown_too_fast"
    assert event(rec, "autopilot_touchdown_too_fast")["speed_m_s"] > 3.5       # sqrt(2 g 0.7 m) = 3.7 at 0.3 m
    code, text = app.outcome(r)
    assert code is ExitCode.CRASHED and "a fall, not a landing" in text


def test_a_dds_stall_hands_over_and_px4_landing_after_it_is_failsafe_landed(px4_link):
    """PX4 silent for 0.5 s (ATTITUDE_STALE: the link hands over), then heard again while its failsafe lands."""
    ap, px4, clock = px4_link
    mocap = FakeMocap()
    land = Px4Failsafe(mocap)

    def stall_then_land(r, px4, now):
        if r.watch is not None and now - r.watch["t"] >= 0.5:
            px4.mute = False
        land(r, px4, now)
    r, rec, at_handover = fly(ap, px4, clock, 1.0, lambda p: setattr(p, "mute", True), stall_then_land, mocap)
    assert event(rec, "handover")["cause"] == "ATTITUDE_STALE" and r.end_reason == "landed_by_autopilot"
    assert len(px4.got["offboard_control_mode"]) == at_handover["offboard_control_mode"]
    code, text = app.outcome(r)
    assert code is ExitCode.FAILSAFE_LANDED and text.startswith("failsafe:ATTITUDE_STALE handed the vehicle to PX4")


def test_the_mavlink_link_still_stops_at_once_with_thrust_zero():
    """No autopilot failsafe to watch over MAVLink: HEARTBEAT_LOST ends the loop in the cycle it trips."""
    r, (ap, mc, sv), rec = mavlink_runner(duration_s=10.0)
    assert not hasattr(FakeAutopilot(), "flies_failsafe")
    for k in range(150):
        r.cycle(k * r.dt)
    ap.update = lambda now: None
    t = 150 * r.dt
    while r.mode != "done":
        r.cycle(t)
        t += r.dt
    tripped = next(i["t"] for k, i in rec.events if k == "failsafe")
    done = next(i for k, i in rec.events if k == "mode" and i["new"] == "done")
    assert done["t"] == tripped and r.end_reason in ("HEARTBEAT_LOST", "ATTITUDE_STALE")
    assert r.watch is None and "handover" not in kinds(rec) and np.all(ap.sent[-1] == 0.0)
    assert app.outcome(r)[0] is ExitCode.CRASHED


# --- through `tiltmrac fly`: the exit code, the log, the report, Ctrl-C --------------------------------------

def fly_cli(monkeypatch, tmp_path, px4_link, script, interrupt_in_watch_s=None):
    """cli fly on the engaged scripted link, the runner on the test's fake clock (PX4 stepped as it sleeps)."""
    ap, px4, clock = px4_link
    mocap = FakeMocap()
    mocap.position = np.array([0.0, 0.0, HEIGHT_M])
    runners = []

    class ClockedRunner(Runner):
        def __init__(self, *a, **k):
            super().__init__(*a, clock=clock, sleep=self._sleep, **k)
            runners.append(self)

        def _sleep(self, s):
            clock.sleep(s)
            if self.mode == "flying" and self._t(clock()) >= 1.0 and px4.nav_state == STATUS.NAVIGATION_STATE_OFFBOARD:
                leave_offboard(px4)
            script(self, px4, clock())
            px4.step(clock())
            if (interrupt_in_watch_s is not None and self.watch is not None
                    and clock() - self.watch["t"] >= interrupt_in_watch_s):
                raise KeyboardInterrupt

    monkeypatch.setattr(app, "Runner", ClockedRunner)
    monkeypatch.setattr(app, "open_links", lambda *a, **k: (ap, mocap, FakeServos()))
    out = tmp_path / "run"
    code = cli.main(["fly", CONFIG, "--out", str(out)])
    return code, out, runners[0], mocap


def test_fly_exits_failsafe_landed_and_the_report_reads_the_watch(monkeypatch, tmp_path, px4_link):
    mocap_box = {}

    def land(r, px4, now):
        if "f" not in mocap_box:
            mocap_box["f"] = Px4Failsafe(r.mocap)
        mocap_box["f"](r, px4, now)
    code, out, r, _ = fly_cli(monkeypatch, tmp_path, px4_link, land)
    assert code == ExitCode.FAILSAFE_LANDED
    events = read_events(out / EVENTS)
    assert [e["kind"] for e in events if e["kind"] in ("handover", "landed_by_autopilot")] == ["handover",
                                                                                              "landed_by_autopilot"]
    import pyarrow.parquet as pq
    log = pq.read_table(out / "log.parquet").to_pydict()
    assert MODES["handed_over"] in log["mode"]
    assert cli.main(["report", str(out), "--out", str(tmp_path / "report")]) == ExitCode.OK


def test_ctrl_c_in_the_watch_is_interrupted_and_the_log_closed(monkeypatch, tmp_path, px4_link):
    code, out, r, _ = fly_cli(monkeypatch, tmp_path, px4_link, lambda *a: None, interrupt_in_watch_s=0.5)
    assert code == ExitCode.INTERRUPTED and r.mode == "handed_over"
    import json
    run = json.loads((out / "run.json").read_text())
    assert run["completed"] is False and run["failure"] == "interrupted"
    assert "handover" in [e["kind"] for e in read_events(out / EVENTS)] and (out / "log.parquet").exists()
