"""The fly loop synchronized to the autopilot's ATTITUDE stream, and Python's collector kept out of
the loop (runtime/flight/runner.py, "Synchronized to the autopilot"; runtime/core/gc_policy.py).
Fake links on a fake clock: nothing here waits in real time."""
import gc

import numpy as np
import pytest
from test_fly_outcomes import Clock
from test_runner import FakeAutopilot, runner

from tiltmrac.runtime.core import gc_policy
from tiltmrac.runtime.flight.autopilot import AttitudeSample
from tiltmrac.runtime.flight.runner import SYNC_SLEW, SYNC_WINDOW

pytestmark = pytest.mark.filterwarnings("ignore::tiltmrac.runtime.params.ParameterWarning")


class StreamingAutopilot(FakeAutopilot):
    """An autopilot that streams ATTITUDE every ``period`` s from ``phase`` s on the fake clock
    (stamped on its own clock in ms, as MAVLink does), until ``stop`` s; ``wait_readable`` sleeps
    the clock to the next sample, or by the whole timeout when none comes within it."""

    def __init__(self, clock, period, phase, stop=np.inf):
        super().__init__()
        self.clock, self.period, self.phase, self.stop = clock, period, phase, stop
        self.attitude_period_s = period

    def _newest(self, now):
        n = np.floor((min(now, self.stop) - self.phase) / self.period + 1e-9)
        return None if n < 0 else int(n)

    def update(self, now):
        self.t_hb = now
        n = self._newest(now)
        if n is not None and (self.attitude is None or self.attitude.time_boot_ms != n):
            self.attitude = AttitudeSample(now, self.euler.copy(), np.zeros(3), n)

    def wait_readable(self, timeout_s):
        n = self._newest(self.clock.t)
        nxt = self.phase + (0 if n is None else n + 1) * self.period
        if nxt <= min(self.clock.t + timeout_s, self.stop):
            self.clock.t = nxt
            return True
        self.clock.t += timeout_s
        return False


def fly_synced(period, phase, seconds=2.0, stop=np.inf):
    """Cycle start times (s) of a loop flown for ``seconds`` against a StreamingAutopilot."""
    r, (ap, mc, sv), rec = runner(duration_s=5.0)
    clock = Clock()
    r.clock, r.sleep = clock, clock.sleep
    r.autopilot = StreamingAutopilot(clock, period, phase, stop)
    starts = []
    cycle = r.cycle

    def timed(now):
        starts.append(now)
        cycle(now)
    r.cycle = timed
    r.run(seconds, priority=False)
    return r, np.array(starts)


def test_cycles_start_on_each_new_attitude_of_a_stream_at_the_loop_rate():
    """A 150 Hz stream 3 ms after the loop's own grid (and the first sample before the loop even
    starts): from the second cycle on, every cycle starts on a new sample, the loop stays at the
    stream's rate, and none starts on the timer."""
    dt = 1.0 / 150.0
    r, starts = fly_synced(dt, 0.003)
    sample_times = 0.003 + dt * np.round((starts - 0.003) / dt)
    assert np.allclose(starts[1:], sample_times[1:], atol=1e-12)
    assert np.allclose(np.diff(starts[1:]), dt)
    assert r.timing["synced_cycles"] >= len(starts) - 1


def test_the_grid_slews_toward_the_stream_by_at_most_a_sixteenth_period_per_cycle():
    """The deadline grid follows the stream's phase at most SYNC_SLEW of a period per cycle: a
    stream half a period off is reached in about 8 cycles, never in one jump."""
    dt = 1.0 / 150.0
    r, (ap, mc, sv), rec = runner(duration_s=5.0)
    clock = Clock()
    r.clock, r.sleep = clock, clock.sleep
    r.autopilot = StreamingAutopilot(clock, dt, 0.45 * dt)
    dues = []
    await_cycle = r._await_cycle

    def recorded(due):
        dues.append(due)
        return await_cycle(due)
    r._await_cycle = recorded
    r.run(0.5, priority=False)
    steps = np.diff(dues) - dt
    assert np.all(np.abs(steps) <= SYNC_SLEW * dt + 1e-12)
    assert abs(((dues[-1] - 0.45 * dt) / dt) % 1.0) < 1e-6 or abs(((dues[-1] - 0.45 * dt) / dt) % 1.0 - 1) < 1e-6


def test_a_stream_at_another_rate_leaves_the_loop_on_its_timer():
    """A 250 Hz stream is not the loop's rate: the loop keeps its own 150 Hz grid."""
    dt = 1.0 / 150.0
    r, starts = fly_synced(1.0 / 250.0, 0.001)
    assert r.timing["synced_cycles"] == 0
    assert np.allclose(np.diff(starts), dt)


def test_a_stream_that_stops_leaves_cycles_on_the_timer_a_period_apart():
    """The stream stops at 0.5 s: the cycles go on, one per period on the timer (at the window's
    end, SYNC_WINDOW of a period after each deadline), so the failsafes keep running: the
    attitude timeout (0.1 s) ends the flight ATTITUDE_STALE."""
    dt = 1.0 / 150.0
    r, starts = fly_synced(dt, 0.002, seconds=1.0, stop=0.5)
    late = starts[starts > 0.5 + 2 * dt]
    assert len(late) >= 10
    assert np.allclose(np.diff(late), dt)
    assert r.end_reason == "ATTITUDE_STALE"
    assert np.all(((late - 0.002 - SYNC_WINDOW * dt) / dt + 1e-6) % 1.0 < 1e-5)


def test_no_automatic_collection_in_the_loop_and_the_collector_restored_after():
    """Cycles that make cyclic garbage (10,000 reference cycles each) never set off the automatic
    collector in the loop (no full collection, which walks every object of the process: 61 ms
    measured in an 8 s flight); the young generations are collected in the loop's slack, and
    after the loop the collector is enabled again."""
    r, (ap, mc, sv), rec = runner(duration_s=5.0)
    clock = Clock()
    r.clock, r.sleep = clock, clock.sleep
    seen = []

    def note(phase, info):
        if phase == "start":
            seen.append((in_loop[0], info["generation"], gc.isenabled()))
    in_loop = [False]
    cycle = r.cycle

    def garbage_cycle(now):
        in_loop[0] = True
        for _ in range(10_000):
            a = []
            a.append(a)
        cycle(now)
        in_loop[0] = False
    r.cycle = garbage_cycle
    assert gc.isenabled()
    gc.callbacks.append(note)
    try:
        r.run(1.0, priority=False)
    finally:
        gc.callbacks.remove(note)
    assert gc.isenabled() and gc.get_freeze_count() == 0
    in_cycle = [g for loop, g, _ in seen if loop]
    assert in_cycle == []                                    # nothing collects inside a cycle
    between = [g for loop, g, enabled in seen if not loop and not enabled]
    assert between and max(between) <= 1                     # the loop's own young collections only
    assert r.timing["gc_collections"] >= 1


def test_young_collections_need_slack_and_wait_their_period():
    clock = Clock()
    collector = gc_policy.Collector(clock)
    clock.t += gc_policy.YOUNG_PERIOD_S
    collector.young(gc_policy.YOUNG_SLACK_S / 2)             # no slack: nothing
    assert collector.stats["gc_collections"] == 0
    collector.young(gc_policy.YOUNG_SLACK_S)
    assert collector.stats["gc_collections"] == 1
    clock.t += gc_policy.YOUNG_PERIOD_S / 2
    collector.young(1.0)                                    # too soon after the last
    assert collector.stats["gc_collections"] == 1


def test_commands_leave_before_the_servo_read_and_their_latency_is_logged():
    """The thrusts go out before the cycle's servo read (which waits for a reply on a real bus),
    and the log's command_latency_s is the time from the cycle's start to them."""
    r, (ap, mc, sv), rec = runner(duration_s=5.0)
    clock = Clock()
    r.clock, r.sleep = clock, clock.sleep
    order = []
    send, poll = ap.send_thrusts, sv.poll_positions

    def sent(T):
        order.append("thrusts")
        clock.t += 0.0004
        return send(T)

    def polled():
        order.append("servo read")
        clock.t += 0.003                                     # a bus round trip
        return poll()
    ap.send_thrusts, sv.poll_positions = sent, polled
    r.run(0.2, priority=False)
    flying = [i for i, o in enumerate(order) if o == "thrusts"]
    assert flying and all(order[i + 1] == "servo read" for i in flying)
    lat = np.array([row["command_latency_s"] for row in rec.rows if row["mode"] >= 1])
    assert np.all(np.isfinite(lat)) and np.all(lat < 0.001) and np.all(lat > 0.0004 - 1e-9)


def test_the_links_housekeeping_follows_the_commands():
    """The px4-dds link's OffboardControlMode write and its forwarding of the motion capture to PX4 (DDS
    writes of 0.3-0.5 ms a cycle) and the 1 Hz HEARTBEAT go out after the cycle's thrusts and servo read,
    so they add nothing to the command's latency; OffboardControlMode still goes out every cycle."""
    r, (ap, mc, sv), rec = runner(duration_s=5.0)
    clock = Clock()
    r.clock, r.sleep = clock, clock.sleep
    order = []
    send, poll = ap.send_thrusts, sv.poll_positions

    def sent(T):
        order.append("thrusts")
        return send(T)

    def polled():
        order.append("servo read")
        return poll()
    ap.send_thrusts, sv.poll_positions = sent, polled
    ap.keep_alive = lambda now: order.append("offboard stream")
    ap.send_mocap = lambda sample, now: order.append("mocap to px4")
    r.run(0.2, priority=False)
    flying = [i for i, o in enumerate(order) if o == "thrusts"]
    assert flying and all(order[i + 1:i + 4] == ["servo read", "offboard stream", "mocap to px4"] for i in flying)
    assert order.count("offboard stream") == len(rec.rows)
