"""The fly loop's deadline policy and motion-capture dropout policy, and the SITL plant's own
clock, on fake links and fake clocks (no sockets, no waiting); docs/flying.md, "Dropout policy"
and "Real time under load"."""
import numpy as np
import pytest
from test_runner import failsafes, fly_for, follow_reference, runner

from tiltmrac.runtime.flight.runner import BLIND_HOLD_S, LAND_TIMEOUT_S, MOCAP_FRESH_SAMPLES, MODE
from tiltmrac.runtime.mission.scenario import load
from tiltmrac.runtime.sitl import vehicle as sitl_vehicle

pytestmark = pytest.mark.filterwarnings("ignore::tiltmrac.runtime.params.ParameterWarning")


class FakeClock:
    """A monotonic clock that sleeps instantly; ``stall(s)`` makes the next reading late by s."""

    def __init__(self):
        self.t, self.late = 0.0, []

    def __call__(self):
        return self.t

    def sleep(self, s):
        self.t += max(s, 0.0)

    def stall(self, s):
        self.t += s


def test_a_late_cycle_skips_the_missed_deadlines_instead_of_bunching():
    """A 105 ms stall inside one cycle (15.75 periods): the 15 deadlines it missed are skipped (not
    run back to back), the next cycle starts on the grid a quarter period later, the schedule goes
    on a period apart from there, and the overrun is counted."""
    r, (ap, mc, sv), rec = runner(duration_s=2.0)
    clock = FakeClock()
    r.clock, r.sleep = clock, clock.sleep
    cycle = r.cycle
    starts = []

    def timed_cycle(now):
        starts.append(now)
        cycle(now)
        if len(starts) == 100:
            clock.stall(0.105)
    r.cycle = timed_cycle
    r.run(1.0, priority=False)
    gaps = np.diff(starts)
    assert r.timing["overruns"] == 1 and r.timing["skipped_periods"] == 15
    assert np.sum(gaps < 0.5 * r.dt) == 0                 # no cycles bunched after the stall
    assert gaps[99] == pytest.approx(16 * r.dt) and np.allclose(gaps[100:], r.dt)
    assert r.timing["worst_period_s"] == pytest.approx(16 * r.dt)
    events = [info for kind, info in rec.events if kind == "loop_timing"]
    assert events and events[0]["overruns"] == 1


def test_a_short_dropout_recovers_and_lands_on_fresh_data():
    """0.3 s without motion capture in flight: MOCAP_STALE, a blind phase on the held position (the
    reference holds it); after MOCAP_FRESH_SAMPLES fresh samples the held position is released and
    the landing starts from the measured position, and ends on a measured touch-down."""
    r, (ap, mc, sv), rec = runner(duration_s=10.0)
    t = fly_for(r, 2.0)
    mc.on = False
    t = fly_for(r, 0.3, t0=t)
    assert r.mode == "failsafe" and r.held_position is not None and r.ref.r_dot[2] == 0.0
    mc.on, mc.position = True, np.array([0.2, -0.1, 0.9])          # the vehicle moved while blind
    t = fly_for(r, (MOCAP_FRESH_SAMPLES - 1) * r.dt, t0=t)
    assert r.held_position is not None                             # not yet: one sample short
    t = fly_for(r, 2 * r.dt, t0=t)
    assert r.held_position is None and r.mode == "failsafe"
    assert np.allclose(r.landing_from[1], [0.2, -0.1, 0.9])        # lands from where it is
    assert [kind for kind, _ in rec.events].count("mocap_recovered") == 1
    fly_for(r, 5.0, t0=t, each=follow_reference(r, mc))
    assert r.mode == "done" and r.end_reason == "landed" and r.landed_confirmed
    assert failsafes(rec) == ["MOCAP_STALE"]


def test_a_second_dropout_after_a_recovery_goes_blind_again():
    r, (ap, mc, sv), rec = runner(duration_s=10.0)
    t = fly_for(r, 1.0)
    for _ in range(2):
        mc.on = False
        t = fly_for(r, 0.3, t0=t)
        assert r.held_position is not None
        mc.on = True
        t = fly_for(r, 0.3, t0=t)
        assert r.held_position is None
    assert failsafes(rec) == ["MOCAP_STALE", "MOCAP_STALE"]


def test_a_dropout_during_the_landing_lands_on_fresh_data():
    r, (ap, mc, sv), rec = runner(duration_s=1.0)
    follow = follow_reference(r, mc)
    t = fly_for(r, 1.5, each=follow)
    assert r.mode == "landing"
    mc.on = False
    t = fly_for(r, 0.3, t0=t)
    mc.on = True
    fly_for(r, 6.0, t0=t, each=follow)
    assert "MOCAP_STALE" in failsafes(rec)
    assert r.mode == "done" and r.end_reason == "landed" and r.landed_confirmed


def test_a_blind_landing_is_never_declared_landed_by_its_timer():
    """Motion capture never returns: the held z stays 1.000; the reference holds BLIND_HOLD_S and
    reaches the ground 1/0.3 s later, but the flight is not 'landed': after LAND_TIMEOUT_S more it
    stops, unconfirmed."""
    r, (ap, mc, sv), rec = runner(duration_s=10.0)
    t = fly_for(r, 1.0)
    mc.on = False
    t = fly_for(r, 0.1 + BLIND_HOLD_S + 1.0 / 0.3 + 0.2, t0=t)
    assert r.mode == "failsafe" and r.ref.r[2] == 0.0      # the old timer would have ended it 'landed' here
    fly_for(r, LAND_TIMEOUT_S, t0=t)
    assert r.mode == "done" and r.end_reason == "landing unconfirmed" and not r.landed_confirmed
    assert np.all(ap.sent[-1] == 0.0)
    modes = [kind_info for kind_info in rec.events if kind_info[0] == "mode" and kind_info[1]["new"] == "done"]
    assert modes[-1][1]["reason"] == "landing unconfirmed"


def test_landing_needs_the_measured_height_not_the_reference():
    """A vehicle that stays at z = 1 m while the landing reference descends is not landed."""
    r, (ap, mc, sv), rec = runner(duration_s=1.0)
    fly_for(r, 1.0 + 1.0 / 0.3 + 1.0)
    assert r.mode == "landing" and not r.landed_confirmed
    assert [row["mode"] for row in rec.rows][-1] == MODE["landing"]


# ---------------------------------------------------------------------- the SITL plant's clock
class FakeAutopilot:
    def __init__(self, controls):
        self.controls, self.sent = controls, 0

    def latest_controls(self, now):
        return self.controls, 0.0

    def send_state(self, now, euler, omega):
        self.sent += 1


class FakeGround:
    def __init__(self):
        self.sent = []

    def send(self, now, t_usec, position, velocity):
        self.sent.append((now, t_usec))


class FakeServos:
    def goal_ticks(self):
        return np.full(4, 512)

    def set_present_ticks(self, ticks):
        pass


def make_vehicle():
    scenario = load("scenarios/paper_cart.toml")
    hover = np.sqrt(scenario.controller_params()["m"] * 9.81 / 4 / scenario.motors["T_max"])
    return sitl_vehicle.SitlVehicle(scenario, FakeAutopilot(np.full(4, hover)), FakeGround(), FakeServos())


def test_the_plant_catches_up_a_late_wake_up():
    """A wake-up 50 ms late (7.5 periods): the plant integrates the periods that fell due, so after
    1 s of wall time it has run 1 s of physics, not 1 s minus the stall; the late wake-up is counted."""
    v = make_vehicle()
    clock = FakeClock()
    calls = []

    def before():
        calls.append(clock.t)
        if len(calls) == 30:
            clock.stall(0.05)
    n = v.run(1.0, clock=clock, sleep=clock.sleep, before_step=before, priority=False)
    assert n == 150 and v.t == pytest.approx(1.0)
    assert clock.t == pytest.approx(1.0 - v.dt, abs=1e-9)    # no wall time added by the stall
    assert v.timing["late_wakeups"] == 1 and v.timing["caught_up_periods"] == 6   # periods 30..36 at once
    assert v.timing["lost_periods"] == 0
    assert v.autopilot.sent < 150                              # a caught-up burst reports once


def test_a_stall_beyond_the_catch_up_bound_is_counted_as_lost():
    v = make_vehicle()
    clock = FakeClock()
    calls = []

    def before():
        calls.append(clock.t)
        if len(calls) == 30:
            clock.stall(0.5)                                   # 75 periods
    v.run(1.0, clock=clock, sleep=clock.sleep, before_step=before, priority=False)
    tm = v.timing
    assert tm["max_behind_periods"] == sitl_vehicle.MAX_CATCH_UP
    assert tm["lost_periods"] == 75 - sitl_vehicle.MAX_CATCH_UP              # periods 30..104 fell due


# ---------------------------------------------------------------------- the servo bus's wait
def test_a_read_waiting_for_a_servo_reply_does_not_spin_the_cpu():
    """With no reply coming (dropped on the return path), a read times out after its ~8 ms reply
    timeout; meanwhile it must wait for the reply's bytes, not poll the port in a busy loop: a
    real-time loop spinning there starves the kernel's tty worker that would deliver the reply.
    Counted as port polls per failed read: the SDK's own loop polls thousands of times."""
    from tiltmrac.runtime.flight.servos import READ_WAIT_S, ServoBus
    from tiltmrac.runtime.sitl.servos import VirtualServoBus

    with VirtualServoBus() as virtual:
        bus = ServoBus(virtual.port, 1_000_000, latency_ms=3.0).open()
        port, polls = bus._port, [0]
        read = port.readPort

        def counted(length):
            polls[0] += 1
            return read(length)
        port.readPort = counted
        try:
            virtual.drop_replies(10.0)
            for _ in range(20):
                bus.poll_positions()
        finally:
            bus.close(torque_off=False)
    assert sum(bus.comm_failures.values()) == 20
    timeout_s = 2 * 3.0e-3 + 2e-3 + 1e-3               # the reply timeout: 2 latency_ms + 2 ms + the bytes
    assert polls[0] / 20 < 3 * timeout_s / READ_WAIT_S, f"{polls[0] / 20:.0f} polls per failed read"
