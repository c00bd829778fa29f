"""The software-in-the-loop vehicle: the simulator's plant in real time behind the real protocols.

    tiltmrac sitl SCENARIO [--autopilot URL] [--mocap URL] [--servo-link PATH] [--duration S]

One process plays the vehicle of docs/flying.md: every control period (1/150 s of wall
time) it

1. reads the newest SET_ACTUATOR_CONTROL_TARGET from the companion (virtual autopilot)
   and realizes each normalized command n_i as the motor's steady thrust T_max n_i^2
   (the quadratic PWM curve of docs/simulation.md; the companion's map is linear at hover),
2. reads the four goal positions the companion wrote to the virtual AX-12A bus and turns
   them into servo goals (ticks -> rad, plus the scenario's fixed servo offsets),
3. advances the plant (``tiltmrac.kernels.Flight.hold``: Kane's plant, motor lag, servo
   loop, rope and cart) by the period in the scenario's RK4 substeps,
4. sends the autopilot's ATTITUDE (attitude and body rates with the scenario's noise), feeds the servos' present
   positions back to the bus, and queues a motion-capture sample that the virtual
   ground station sends as ODOMETRY once the scenario's delay has passed (velocity by
   first differences, as the ground station of Section VI does).

It also writes the plant's truth (pose, rope tension, cart) to ``--truth FILE`` (NPZ)
at the end, for the end-to-end comparison with ``tiltmrac simulate``.

Nothing here imports sympy or casadi.
"""
from __future__ import annotations

import collections
import time
import warnings
from collections.abc import Callable

import numpy as np

from tiltmrac import kernels

from .. import params as _params
from ..core.gc_policy import paused_collector
from ..core.realtime import raise_priority
from ..link.ax12 import RAD_PER_TICK, TICKS_MAX
from ..sim.flight import reference_rows, servo_offsets, sim_config

#: The AX-12A's centre tick (its tick size and range are those of the real bus, runtime/link/ax12.py).
ZERO_TICKS = 512
#: After this long without a command the virtual autopilot idles the motors (s).
COMMAND_TIMEOUT_S = 0.5
#: The most control periods the plant integrates in one wake-up to catch up with the wall
#: clock (10 periods = 67 ms at 150 Hz). A stall longer than that is not caught up: the
#: plant's time then falls behind the wall by the excess, and the periods are counted as lost.
MAX_CATCH_UP = 10


class SitlVehicle:
    """The plant of a scenario stepped in real time; the links are passed in (see ``runtime/sitl``).

    scenario: a Scenario (runtime/mission/scenario.py). autopilot: a VirtualAutopilot;
    ground: a VirtualGroundStation; servos: a VirtualServoBus. rng_seed defaults to the
    scenario's seed. The plant starts as ``tiltmrac simulate`` starts it (hovering at
    ``initial.q``, motors at the weight's share).
    """

    def __init__(self, scenario, autopilot, ground, servos, rng_seed=None):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", _params.ParameterWarning)
            params = scenario.controller_params()
        self.scenario, self.autopilot, self.ground, self.servos = scenario, autopilot, ground, servos
        self.dt = params["dt"]
        self.substeps = scenario.substeps
        self.cfg = sim_config(scenario, params["g"])
        self.flight = kernels.Flight(self.cfg, params, reference_rows(scenario, 1, self.dt))
        self.offsets = servo_offsets(scenario.servos, scenario.seed)
        self.T_max = scenario.motors["T_max"]
        self.rng = np.random.default_rng([scenario.seed if rng_seed is None else rng_seed, 0x517])
        self.mocap_queue: collections.deque = collections.deque()
        self.last_mocap = None
        self.next_mocap = 0.0
        self.t = 0.0
        self.truth = collections.defaultdict(list)
        self.T_ss = np.array(self.flight.state["T"])
        self.goal = np.zeros(4)
        self.started = False                 # the plant moves from the companion's first command on
        self.resting = None                  # the state reported after a landing (rest_on_ground)
        self.t_start = None                  # s, sensor-clock time of that command
        self.timing: dict[str, float] = {"late_wakeups": 0, "caught_up_periods": 0, "lost_periods": 0, "max_behind_periods": 0}

    # ------------------------------------------------------------------ one period
    def step(self, now: float, report: bool = True, t_wall: float | None = None) -> None:
        """Advance the plant by one control period and exchange everything with the companion.

        now: s, the wall clock (monotonic) at this wake-up. t_wall: s on the same clock, when
        this period fell due (default now); a motion-capture sample taken in this
        period leaves the ground station the scenario's delay after it. report: send the
        autopilot's ATTITUDE and the servos' present positions (a period caught up after a
        late wake-up leaves that to the last period of the burst: only the newest state
        matters to the companion, and a burst of stale ATTITUDE would only flood its link).

        Until the companion's first thrust command the plant waits where the scenario starts
        it (a vehicle held at its start pose, as on a stand), while the sensors already report,
        so the companion can see fresh links before it takes over.
        """
        self._read_commands(now)
        if self.started and self.resting is None:
            self.flight.hold(self.T_ss, self.goal, self.substeps)
        self.t += self.dt
        state = self.flight.state if self.resting is None else self.resting
        if report:
            self._send_autopilot(now, state)
            self._feed_servos(state)
        self._mocap(now, state, now if t_wall is None else t_wall)
        if self.started:
            self._record(state)

    def rest_on_ground(self, ground_z: float) -> None:
        """From now on the vehicle sits where it touched down (z = ground_z, at rest): the plant,
        which models no ground contact, is no longer stepped, while the sensors keep reporting
        the resting vehicle, as a real vehicle's do, so the companion can confirm its landing."""
        state = {k: np.array(v, dtype=float) for k, v in self.flight.state.items()}
        state["q"][2] = ground_z
        state["u"][:] = 0.0
        self.resting = state

    def _read_commands(self, now):
        controls, age = self.autopilot.latest_controls(now)
        if controls is not None and not self.started:
            self.started, self.t_start = True, self.t
        if controls is not None and age <= COMMAND_TIMEOUT_S:
            n = np.clip(np.nan_to_num(np.asarray(controls, float)[:4], nan=0.0), 0.0, 1.0)
            self.T_ss = self.T_max * n * n
        elif controls is not None:
            self.T_ss = np.zeros(4)                          # the autopilot's own failsafe: motors idle
        alpha = (np.asarray(self.servos.goal_ticks(), float) - ZERO_TICKS) * RAD_PER_TICK
        limit = np.radians(self.scenario.servos["limit_deg"])
        self.goal = np.clip(alpha + self.offsets, -limit, limit)

    def _send_autopilot(self, now, state):
        se = self.scenario.sensors
        euler = state["q"][3:6] + np.radians(se["attitude_noise_deg"]) * self.rng.standard_normal(3)
        omega = state["u"][3:6] + np.radians(se["rate_noise_deg_s"]) * self.rng.standard_normal(3)
        self.autopilot.send_state(now, euler, omega)

    def _feed_servos(self, state):
        ticks = np.clip(np.rint(state["alpha"] / RAD_PER_TICK) + ZERO_TICKS, 0, TICKS_MAX).astype(int)
        self.servos.set_present_ticks(ticks)

    def _mocap(self, now, state, t_wall):
        se = self.scenario.sensors
        period = 1.0 / se["mocap_rate_hz"]
        while self.next_mocap <= self.t + 1e-9:
            p = state["q"][:3] + se["position_noise_m"] * self.rng.standard_normal(3)
            self.mocap_queue.append((self.next_mocap, t_wall + se["delay_s"], p))
            self.next_mocap += period
        while self.mocap_queue and self.mocap_queue[0][1] <= now:
            t_s, _, p = self.mocap_queue.popleft()
            v = np.full(3, np.nan) if self.last_mocap is None else (p - self.last_mocap[1]) / (t_s - self.last_mocap[0])
            self.ground.send(now, int(round(t_s * 1e6)), p, v)
            self.last_mocap = (t_s, p)

    def _record(self, state):
        tr = self.truth
        assert self.t_start is not None                 # recorded from the first command on
        tr["t"].append(self.t - self.t_start)       # s since the companion's first command
        tr["q"].append(state["q"])
        tr["alpha"].append(state["alpha"])
        tr["T"].append(state["T"])
        tr["cart"].append(state["cart"])
        tr["rope_tension"].append(self.flight.rope_tension())

    # ------------------------------------------------------------------ the loop
    def run(self, duration: float, clock: Callable[[], float] = time.monotonic, sleep: Callable[[float], None] = time.sleep, before_step: Callable[[], None] | None = None,
            priority: bool = True, until: Callable[[], bool] | None = None) -> int:
        """Step in real time for ``duration`` s (wall); returns the periods run. Stops on a crash,
        or when until() (called after every period) returns true.

        The plant keeps its own clock: period k is due at start + k dt of wall time, and a
        wake-up that comes late (a busy machine) integrates every period that fell due since
        the last one, in the same fixed steps, so a late wake-up does not slow the physics
        down. At most MAX_CATCH_UP periods are integrated per wake-up; beyond that the plant
        skips the excess wall time (``timing["lost_periods"]``). ``self.timing`` counts the
        late wake-ups (due > 1 period), the periods caught up, the periods lost and the worst
        backlog. before_step(): called before every period (the fault plan). priority: ask
        for real-time scheduling for this thread (``raise_priority``: a vehicle's physics
        never waits for a busy computer), recorded in ``timing["priority"]``. Python's
        collector never pauses the loop for a full collection (runtime/core/gc_policy.py;
        ``timing["gc_collections"]``, ``timing["gc_worst_s"]``).
        """
        if priority:
            self.timing["priority"] = self._raise_priority()
        with paused_collector(clock) as collector:       # no full collection while the physics runs
            k = self._run(duration, clock, sleep, before_step, until, collector)
        self.timing.update(collector.stats)
        return k

    def _run(self, duration, clock, sleep, before_step, until, collector):
        start = clock()
        n_total = int(round(duration / self.dt))
        k = 0
        while k < n_total and self.flight.failure is None:
            wait = start + k * self.dt - clock()
            if wait > 0:
                sleep(wait)
            now = clock()
            due = min(int((now - start) / self.dt) + 1, n_total)     # periods whose start has passed
            behind = max(due - k, 1)
            if behind > MAX_CATCH_UP:
                start += (behind - MAX_CATCH_UP) * self.dt               # the excess is not caught up
                self.timing["lost_periods"] += behind - MAX_CATCH_UP
                behind = MAX_CATCH_UP
            self._count_late(behind)
            for j in range(behind):
                if self.flight.failure is not None:
                    break
                if before_step is not None:
                    before_step()
                self.step(now, report=j == behind - 1, t_wall=start + k * self.dt)
                k += 1
                if until is not None and until():
                    return k
            collector.young(start + k * self.dt - clock())
        return k

    def _raise_priority(self):
        """The plant's thread at RT_PRIORITY (the servo bus's thread raises its own, above it)."""
        got = raise_priority()
        link = getattr(self.autopilot, "raise_link_priority", None)      # the virtual PX4's DDS threads
        if link is not None:
            got += "; DDS data path " + ", ".join(sorted(set(link().values())) or ["(no thread found)"])
        bus = getattr(self.servos, "priority", None)
        return got if bus is None else f"{got}; servo bus {bus}"

    def _count_late(self, behind):
        tm = self.timing
        tm["max_behind_periods"] = max(tm["max_behind_periods"], behind)
        if behind > 1:
            tm["late_wakeups"] += 1
            tm["caught_up_periods"] += behind - 1

    def truth_arrays(self) -> dict:
        """The plant's truth per period since the first command: t (N,) s, q (N, 6), alpha (N, 4), T (N, 4), cart (N, 2), rope_tension (N,)."""
        return {k: np.asarray(v) for k, v in self.truth.items()}
