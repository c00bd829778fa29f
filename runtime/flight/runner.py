"""The companion computer's control loop: links in, one control step, commands out, a log row.

States (``MODE``): idle -> armed -> flying -> landing -> done, and failsafe; handed_over (the
watch, below) between a handover to the autopilot and done. Each cycle (1/rate of wall time,
paced on the monotonic clock):

1. drain the autopilot (ATTITUDE, HEARTBEAT) and motion capture (ODOMETRY);
2. check the failsafes (below) and move the state machine;
3. in armed / flying / landing / failsafe-landing: build the measurement (mocap position,
   velocity from ODOMETRY or by first differences; attitude and rates from the autopilot;
   tilts from the servos, their rates by first differences of each servo's readings;
   spin rates from a first-order model of the motors driven by the thrust commands
   (autopilot.motor_time_constant_s; the common MAVLink dialect carries no ESC rpm): not
   the last command itself, whose first difference would feed the controller's own output
   back through J_z Omega_ddot within one step, decision D-24), run
   ``tiltmrac.Controller.step``, send the thrusts
   (SET_ACTUATOR_CONTROL_TARGET) and the tilts (one Dynamixel sync write);
4. read one servo's present position (round robin) for the next cycles. The read waits for
   the servo's reply (about 3 ms over the SITL's pseudo-terminal), so it comes after the
   commands are out, not before: a command computed from the autopilot's newest state then
   reaches the vehicle within a fraction of a millisecond of the cycle's start
   (``command_latency_s``) instead of after a bus round trip, which in a loop not synchronized
   with the autopilot's decides whether it catches the next actuator update or waits a
   whole period more;
5. append a log row (the simulator's columns plus the flight's: mode, failsafe bits,
   loop period, compute time, command latency, link ages, servo error bits).

Failsafes, each logged as an event and a bit of ``failsafe``:

| cause | trigger | action |
|---|---|---|
| MOCAP_STALE | newest position older than mocap.timeout_ms | blind: the position is held at the last sample (velocity 0), the reference holds it for BLIND_HOLD_S, then descends from it at land_rate (a blind landing); once MOCAP_FRESH_SAMPLES new samples in a row are fresh again, the held position is released and the vehicle lands on fresh data: the landing starts again from the measured position |
| HEARTBEAT_LOST | no accepted packet from the autopilot (any message, not only HEARTBEAT) for autopilot.heartbeat_timeout_s | nothing can reach the motors: stop commanding, tilts to 0, done (the px4-dds link hands the vehicle to PX4 instead of stopping its motors: no more OffboardControlMode nor ActuatorMotors, so PX4's offboard-loss failsafe takes over after its COM_OF_LOSS_T; then the watch) |
| ATTITUDE_STALE | no ATTITUDE for autopilot.attitude_timeout_s | as HEARTBEAT_LOST |
| OFFBOARD_LOST | the autopilot left offboard or disarmed after the link engaged it (``autopilot.offboard_lost``, the px4-dds link: VehicleStatus) | the autopilot flies now (PX4's own failsafe, on the motion capture the link forwards): stop commanding, sending nothing to its motors (not even a stop), tilts to 0, then the watch |
| SERVO_ERROR | an error bit of servos.error_mask, or a failed read in more than servos.max_comm_failures cycles in a row | land: the reference descends from the current position, tilts keep being commanded |
| CONTROLLER | an error status (TR_ERR_*) failsafe.controller_errors times in a row, or h <= 0 for failsafe.h_violation_s | land |

Landing is judged from measurements, never by a timer alone: a landing ends ``landed`` when the
measured position (fresh motion capture, not a held one) has been within LAND_Z_M of
failsafe.ground_z_m with a vertical speed below LAND_VZ_M_S for LAND_CONFIRM_S in a row
(``landed_confirmed``). A landing that cannot be confirmed (the reference reached the ground
LAND_TIMEOUT_S ago, e.g. a blind landing whose motion capture never came back) stops the
motors and ends ``landing unconfirmed``: ``landed_confirmed`` stays False.

The watch (mode ``handed_over``): after a STOP_CAUSES failsafe on an autopilot that flies its own
failsafe (``autopilot.flies_failsafe``: the px4-dds link once engaged; the MAVLink link has no
such thing and ends at once, motors stopped) the loop goes on without commanding anything: each
period it updates the links, forwards every new motion-capture sample to PX4's estimator (which
PX4's failsafe needs for a position-controlled Land or Hold; without it PX4 degrades to
Descend), logs a row (the measured columns; the commanded ones NaN: nothing was commanded) and
judges the landing PX4 flies by the numbers of fly's own landings: fresh motion capture within
LAND_Z_M of the ground with |vertical speed| <= LAND_VZ_M_S, fresh attitude tilted
LANDED_TILT_RAD at most, for LAND_CONFIRM_S in a row -> ``landed_by_autopilot`` (the outcome
FAILSAFE_LANDED), unless it sank faster within LANDED_HEIGHT_M of the ground than a drop from
that height (sqrt(2 g LANDED_HEIGHT_M), 2.4 m/s: the SITL's touchdown rule; e.g. PX4 disarmed
in the air) -> ``autopilot_touchdown_too_fast`` (CRASHED). It gives up (``watch_bound_s``)
when PX4 should long have landed from the height at the handover: PX4_OF_LOSS_T_S +
PX4_FAIL_ACT_T_S + height / PX4_LAND_SPEED_M_S + LAND_CONFIRM_S + WATCH_MARGIN_S ->
``autopilot_landing_unconfirmed`` (CRASHED); a motion capture older than mocap.timeout_ms ends
it too (``mocap_stale``, a MOCAP_STALE failsafe; CRASHED: nothing to confirm a landing with).
Events: ``handover`` (cause, t, height_m, bound_s), ``autopilot_state`` at each change of the
autopilot's mode and arming state the link reports (PX4's nav_state and arming_state), then
the end's (t, after_s: s since the handover).

Deadline policy (``run``): cycle k is due at start + k dt on the monotonic clock. A cycle that
ends after the next deadline is an overrun: the next cycle starts at once if that deadline
passed at most half a period ago, else at the first deadline on the grid not more than half
a period ago; the deadlines between are skipped, not run back to back (a burst of cycles on
stale inputs helps no one), so cycles start at least half a period apart. The
controller is given the measured time of each cycle; ``timing`` counts overruns, skipped
periods and the worst period.
Synchronized to the autopilot: when the autopilot's ATTITUDE stream comes at the loop's rate
(its period on the autopilot's own clock within SYNC_RATE_TOLERANCE of the loop's; configure
the stream so, e.g. ``mavlink stream -d /dev/ttyS2 -s ATTITUDE -r 150`` on PX4), a cycle starts
as soon as a new ATTITUDE arrives within SYNC_WINDOW of a period around its deadline (on the
timer at the window's end if none does, so the failsafes still run every period), and the
deadline grid slews toward the stream's phase by at most SYNC_SLEW of a period per cycle. A
loop not synchronized samples the attitude at a random phase of the stream, up to a period
old, and whether its command then catches the autopilot's next actuator update or waits a
period more is chance: measured on the SITL vehicle, that one period decided whether the
mission survived the rope's jerk. The
loop asks for real-time priority (``raise_priority``: SCHED_FIFO, else a lower nice value,
else unchanged, logged as the ``priority`` event) so that other work on the companion
computer cannot starve it, and keeps Python's garbage collector from pausing it
(runtime/core/gc_policy.py: no full collection in flight, the young generations only in a
cycle's slack).

A non-finite command never reaches a link: the controller's own guarantee is checked again
before sending, and a failed check sends the hover trim instead and raises CONTROLLER.
Nothing here imports sympy or casadi.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

import tiltmrac
from tiltmrac import kernels

from ..core.gc_policy import paused_collector
from ..core.geometry import SPIN_SIGNS
from ..core.landing import LANDED_HEIGHT_M, LANDED_TILT_RAD, tilt_rad
from ..core.realtime import raise_priority, restore_scheduling, scheduling
from .config import ERROR_BITS
from .flightlog import MODES

MODE = MODES                        # the state machine's codes in the log's ``mode`` column
FAILSAFE = {"MOCAP_STALE": 1, "HEARTBEAT_LOST": 2, "ATTITUDE_STALE": 4, "SERVO_ERROR": 8, "CONTROLLER": 16,
            "OFFBOARD_LOST": 32}
#: the failsafes after which nothing more can be (or may be) commanded: the loop ends
STOP_CAUSES = ("HEARTBEAT_LOST", "ATTITUDE_STALE", "OFFBOARD_LOST")

#: New, fresh motion-capture samples in a row that end a blind phase (0.1 s at 150 Hz): one
#: sample could be a straggler of a failing link; fifteen say it is back.
MOCAP_FRESH_SAMPLES = 15
#: A blind phase holds the last position this long before its blind landing descends (s):
#: short dropouts end before it, and descending on a frozen height only adds an error to undo.
BLIND_HOLD_S = 0.5
#: Landed: measured z within this of failsafe.ground_z_m (m) ...
LAND_Z_M = 0.1
#: ... with |vertical speed| below this (m/s; the landings descend at 0.3 m/s) ...
LAND_VZ_M_S = 0.5
#: ... for this long in a row (s).
LAND_CONFIRM_S = 0.1
#: A landing whose reference reached the ground this long ago without a measured touch-down
#: stops the motors and ends unconfirmed (s).
LAND_TIMEOUT_S = 3.0
#: The watch's bound (module docstring) from PX4's defaults (PX4-Autopilot 1.15-1.17): COM_OF_LOSS_T,
#: s without OffboardControlMode before PX4 acts on its loss (src/modules/commander/commander_params.c) ...
PX4_OF_LOSS_T_S = 1.0
#: ... COM_FAIL_ACT_T, s PX4 holds before its failsafe action (Land, Return) starts (same file) ...
PX4_FAIL_ACT_T_S = 5.0
#: ... MPC_LAND_SPEED, PX4's landing descent (m/s) below MPC_LAND_ALT2 (5 m; faster above it)
#: (src/modules/mc_pos_control/multicopter_takeoff_land_params.c) ...
PX4_LAND_SPEED_M_S = 0.7
#: ... and s more for PX4's land detector, its estimator and the link's latencies.
WATCH_MARGIN_S = 2.0
#: Synchronized cycles: a new ATTITUDE within this share of a period before or after a cycle's
#: deadline starts the cycle ...
SYNC_WINDOW = 0.5
#: ... and moves the deadline grid toward the stream's phase by half the difference, at most
#: this share of a period per cycle (so the loop's rate stays within 1/16 of its own) ...
SYNC_SLEW = 1.0 / 16.0
#: ... when the ATTITUDE stream's period is within this share of the loop's.
SYNC_RATE_TOLERANCE = 0.1


_AXES = ("x", "y", "z", "phi", "theta", "psi")
#: The log row's column names per quantity, in the order the runner fills them (runtime/core/logio.py
#: COLUMNS defines the columns; FlightRecorder refuses a name that is not one).
_ROW_NAMES = {"q": tuple(f"q_{a}" for a in _AXES), "qdot": tuple(f"qdot_{a}" for a in _AXES),
              "q_ref": tuple(f"q_ref_{a}" for a in _AXES), "e": tuple(f"e_{i + 1}" for i in range(12)),
              "u": ("u_Fx", "u_Fz", "u_Mx", "u_My", "u_Mz"),
              "T_cmd": tuple(f"T_cmd_{i + 1}" for i in range(4)), "alpha_cmd": tuple(f"alpha_cmd_{i + 1}" for i in range(4)),
              "T": tuple(f"T_{i + 1}" for i in range(4)), "alpha": tuple(f"alpha_{i + 1}" for i in range(4)),
              "F_cmd": ("F_cmd_x", "F_cmd_y", "F_cmd_z"), "F": ("F_x", "F_y", "F_z")}


@dataclass
class TiltFeedback:
    """Tilt angles from the servos' round-robin reads and their rates by first differences per servo."""
    alpha: np.ndarray = field(default_factory=lambda: np.full(4, np.nan))
    rate: np.ndarray = field(default_factory=lambda: np.zeros(4))
    t_read: np.ndarray = field(default_factory=lambda: np.full(4, np.nan))

    def update(self, now: float, alpha_new: np.ndarray | None) -> None:
        """Take the servo bus's latest angles (4,) rad (NaN where not yet read)."""
        if alpha_new is None:
            return
        alpha, rate, t_read = self.alpha, self.rate, self.t_read
        for i, a in enumerate(np.asarray(alpha_new, float).tolist()):     # floats: 4 scalars, not arrays
            old = float(alpha[i])
            if not math.isfinite(a) or a == old:
                continue
            if math.isfinite(old) and now > t_read[i]:
                rate[i] = (a - old) / (now - t_read[i])
            alpha[i], t_read[i] = a, now

    def measured(self, fallback: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """alpha (4,) with the commanded tilts where a servo has not answered yet, and rates (4,)."""
        return np.where(np.isfinite(self.alpha), self.alpha, fallback), self.rate.copy()


def watch_bound_s(height_m: float) -> float:
    """s the watch waits for PX4's failsafe landing from height_m (m above the ground) at the handover
    (module docstring: PX4's defaults COM_OF_LOSS_T, COM_FAIL_ACT_T, MPC_LAND_SPEED, then the confirm
    time and a margin)."""
    return (PX4_OF_LOSS_T_S + PX4_FAIL_ACT_T_S + max(height_m, 0.0) / PX4_LAND_SPEED_M_S + LAND_CONFIRM_S
            + WATCH_MARGIN_S)


class Runner:
    """The loop of one flight; see the module docstring. Links are objects with the APIs of docs/flying.md."""

    def __init__(self, cfg, scenario, autopilot, mocap, servos, recorder, *, clock=time.monotonic,
                 sleep=time.sleep, log_event=None):
        self.cfg, self.scenario = cfg, scenario
        self.autopilot, self.mocap, self.servos, self.recorder = autopilot, mocap, servos, recorder
        self.clock, self.sleep = clock, sleep
        self.event = log_event or (lambda kind, **info: None)
        params = scenario.controller_params(cfg[""]["law"])
        self.params = params
        self.ctrl = tiltmrac.Controller(params)
        self.dt = params["dt"]
        self.meas, self.ref = tiltmrac.Measurement(), tiltmrac.Reference()
        self.tilts = TiltFeedback()
        self.mode = "idle"
        self.failsafe = 0                   # the bits of every failsafe tripped so far
        self.end_reason = None              # why the loop reached "done"
        self.landed_confirmed = False       # a touch-down measured (see the module docstring)
        self.land_ok_since = None           # monotonic s since the measurements say "on the ground"
        self.blind_since = None             # monotonic s the blind phase began
        self.fresh_mocap = 0                # new fresh mocap samples in a row
        self.last_mocap_usec = None
        self.last_cycle = None              # monotonic s of the last cycle (the motor model's dt)
        self.priority = None
        self.timing = {"overruns": 0, "skipped_periods": 0, "worst_period_s": 0.0, "synced_cycles": 0}
        self.t0 = None                      # monotonic time the mission started
        self.ended_at = None                # monotonic time the loop ended (outcome judges the samples then)
        self.landing_from: tuple[float, np.ndarray] | None = None   # (t, position (3,)) where a landing began
        self.held_position = None           # position held by the blind landing
        self.watch: dict | None = None      # the watch after a handover: cause, t, height_m, bound_s, end
        self.autopilot_state = None         # the autopilot's state the watch saw last (its events)
        self.sample_velocity = np.zeros(3)  # the watch's vertical-speed source: the newest samples' velocity
        self.newest_sample: tuple[int, np.ndarray] | None = None
        self.T_cmd = np.full(4, params["m"] * params["g"] / 4.0)
        self.T_est = self.T_cmd.copy()       # the motors' thrust as the first-order model has it (N)
        self.alpha_cmd = np.zeros(4)
        self.errors_in_row = 0
        self.h_bad_since = None
        self.comm_fail_seen = 0             # servo read failures so far, and cycles in a row with a new one
        self.comm_streak = 0
        self.next_heartbeat = 0.0
        self.periods, self.computes = [], []
        self.prev_pos = None

    # ------------------------------------------------------------------ the loop
    def run(self, max_s: float, priority: bool = True, startup_s: float = float("inf")) -> dict:
        """Fly until done, max_s of wall time, or startup_s still idle (links not up); returns the
        loop statistics.

        The deadline policy of the module docstring; priority: ask for real-time scheduling
        first. Returns cycles, periods (s, between cycle starts), computes (s per cycle) and
        ``timing`` (overruns, skipped_periods, worst_period_s, synced_cycles (started by
        a new ATTITUDE), and the collector's
        gc_collections and gc_worst_s: runtime/core/gc_policy.py), also logged as the
        ``loop_timing`` event.
        """
        saved = scheduling()
        if priority:
            self.priority = raise_priority()
            link = getattr(self.autopilot, "raise_link_priority", None)    # a link's own threads (DDS)
            self.event("priority", got=self.priority, log_thread=getattr(self.recorder, "watch_priority", None),
                       link_threads=None if link is None else link())
        try:
            with paused_collector(self.clock) as collector:      # no full collection in flight
                return self._loop(max_s, startup_s, collector)
        finally:
            restore_scheduling(saved)         # the caller gets its thread back as it gave it

    def _loop(self, max_s, startup_s, collector):
        start = t_begin = self.clock()
        last = None
        k = cycles = 0
        while self.mode != "done" and self.clock() - t_begin < (min(max_s, startup_s) if self.mode == "idle" else max_s):
            due = start + k * self.dt
            arrival = self._await_cycle(due)
            now = self.clock()
            if last is not None:
                self.periods.append(now - last)
            last = now
            self.cycle(now)
            end = self.clock()
            self.computes.append(end - now)
            if arrival is not None:                   # the grid follows the stream's phase, slowly
                self.timing["synced_cycles"] += 1
                start += max(-SYNC_SLEW, min(SYNC_SLEW, 0.5 * (arrival - due) / self.dt)) * self.dt
            k = self._next_cycle(start, k + 1, end)
            collector.young(start + k * self.dt - self.clock())
            cycles += 1
        self.ended_at = self.clock()          # what comes after (a full collection, the log) is not the flight's
        tm = self.timing
        tm.update(collector.stats)
        tm["worst_period_s"] = float(max(self.periods, default=0.0))
        self.event("loop_timing", cycles=cycles, priority=self.priority, **tm)
        return {"cycles": cycles, "periods": np.array(self.periods), "computes": np.array(self.computes),
                "timing": dict(tm)}

    def _synced(self) -> bool:
        """Whether cycles start on the autopilot's ATTITUDE: it can be waited for, and it streams
        at the loop's rate (within SYNC_RATE_TOLERANCE)."""
        period = getattr(self.autopilot, "attitude_period_s", None)
        return (hasattr(self.autopilot, "wait_readable") and period is not None
                and abs(period - self.dt) <= SYNC_RATE_TOLERANCE * self.dt)

    def _await_cycle(self, due: float) -> float | None:
        """Wait for the cycle due at ``due`` (monotonic s); the time a new ATTITUDE started it, or
        None when it started on the timer (see "Synchronized to the autopilot" above)."""
        if not self._synced():
            wait = due - self.clock()
            if wait > 0:
                self.sleep(wait)
            return None
        window = SYNC_WINDOW * self.dt
        seen = self.autopilot.attitude.time_boot_ms if self.autopilot.attitude is not None else None
        wait = due - window - self.clock()
        if wait > 0:
            self.sleep(wait)
        while True:
            now = self.clock()
            self.autopilot.update(now)
            att = self.autopilot.attitude
            if att is not None and att.time_boot_ms != seen:
                return now
            if now >= due + window:
                return None
            self.autopilot.wait_readable(due + window - now)

    def _next_cycle(self, start, k, end):
        """The index of the next cycle (due at start + index dt) after a cycle that ended at
        ``end`` with cycle k due next: k when it is due at most half a period ago (it runs at
        once, late), else the first deadline not more than half a period ago, the ones between
        skipped (overruns and skipped periods counted). Cycles keep the grid and start at least
        half a period apart."""
        late = end - (start + k * self.dt)
        if late <= 0:
            return k
        self.timing["overruns"] += 1
        nxt = max(k, math.ceil(late / self.dt - 0.5) + k)
        self.timing["skipped_periods"] += nxt - k
        return nxt

    def cycle(self, now: float) -> None:
        """One control cycle at monotonic time now (s)."""
        self.autopilot.update(now)
        self.mocap.update(now)
        self._count_fresh_mocap(now)
        self._check_failsafes(now)
        self._advance_mode(now)
        row = self._base_row(now)
        if self.mode in ("armed", "flying", "landing") or (self.mode == "failsafe" and self.landing_from):
            self._control(now, row)
        elif self.watch is not None:
            self._row_measured(row)
        self.tilts.update(now, self.servos.poll_positions())      # after the commands: step 4 above
        self._housekeeping(now)
        self.recorder.append(row)
        self.last_cycle = now

    def _housekeeping(self, now: float) -> None:
        """What the autopilot link sends besides the commands, after them, so that it adds nothing to a
        command's latency: the px4-dds link's OffboardControlMode stream and its forwarding of the
        motion capture to PX4's estimator (0.3-0.5 ms of DDS writes a cycle; before the commands they
        had the DDS flights' thrusts leave 2.0-2.8 ms after the cycle's start against MAVLink's 1.3),
        and the companion's own 1 Hz HEARTBEAT."""
        if hasattr(self.autopilot, "keep_alive"):
            self.autopilot.keep_alive(now)
        if hasattr(self.autopilot, "send_mocap"):           # the px4-dds link feeds PX4's estimator
            self.autopilot.send_mocap(self.mocap.latest, now)
        if now >= self.next_heartbeat and hasattr(self.autopilot, "send_heartbeat"):
            self.autopilot.send_heartbeat()
            self.next_heartbeat = now + 1.0

    # ------------------------------------------------------------------ failsafes and modes
    def _ages(self, now):
        att = self.autopilot.attitude
        mc = self.mocap.latest
        return (np.inf if mc is None else now - mc.t_recv, np.inf if att is None else now - att.t,
                self.autopilot.link_age(now))            # liveness: any accepted packet (autopilot.py)

    def _check_failsafes(self, now):
        if self.mode in ("idle", "done", "handed_over"):      # the watch judges by its own rules
            return
        mocap_age, att_age, hb_age = self._ages(now)
        a = self.cfg["autopilot"]
        if hb_age > a["heartbeat_timeout_s"]:
            self._trip("HEARTBEAT_LOST", now, age_s=hb_age)
        elif att_age > a["attitude_timeout_s"]:
            self._trip("ATTITUDE_STALE", now, age_s=att_age)
        elif getattr(self.autopilot, "offboard_lost", None):
            self._trip("OFFBOARD_LOST", now, why=self.autopilot.offboard_lost)
        if self.mode in ("done", "handed_over"):
            return
        if mocap_age > self.cfg["mocap"]["timeout_ms"] * 1e-3:
            self._trip("MOCAP_STALE", now, age_s=mocap_age)
        elif self.held_position is not None and self.fresh_mocap >= MOCAP_FRESH_SAMPLES:
            self._recover_mocap(now)
        bits = self._servo_bits()
        total = sum(getattr(self.servos, "comm_failures", {}).values())
        self.comm_streak = self.comm_streak + 1 if total > self.comm_fail_seen else 0
        self.comm_fail_seen = total
        if bits or self.comm_streak > self.cfg["servos"]["max_comm_failures"]:
            self._trip("SERVO_ERROR", now, bits=bits, failed_reads_in_row=self.comm_streak)

    def _count_fresh_mocap(self, now):
        """Count new motion-capture samples in a row that are fresh (age within mocap.timeout_ms)."""
        mc = self.mocap.latest
        if mc is None or now - mc.t_recv > self.cfg["mocap"]["timeout_ms"] * 1e-3:
            self.fresh_mocap = 0
        elif mc.t_usec != self.last_mocap_usec:
            self.fresh_mocap += 1
        self.last_mocap_usec = None if mc is None else mc.t_usec

    def _recover_mocap(self, now):
        """End a blind phase on fresh data: release the held position and land from the measured
        one. The mission does not resume: a vehicle whose position fix failed once lands, as an
        autopilot's position-loss failsafe does, but it lands seeing where it is."""
        self.held_position = None
        self.landing_from = (now, self._position())
        self.land_ok_since = None
        self.event("mocap_recovered", t=self._t(now), fresh_samples=self.fresh_mocap, blind_s=now - self.blind_since,
                   lands_from=[round(float(x), 4) for x in self.landing_from[1]])

    def _servo_bits(self):
        mask = sum(1 << ERROR_BITS.index(n) for n in self.cfg["servos"]["error_mask"])
        return {i: b for i, b in getattr(self.servos, "errors", {}).items() if b & mask}

    def _trip(self, cause, now, **info):
        bit = FAILSAFE[cause]
        if self.failsafe & bit and not (cause == "MOCAP_STALE" and self.held_position is None):
            return                        # tripped already (a new dropout after a recovery trips again)
        self.failsafe |= bit
        self.event("failsafe", cause=cause, t=self._t(now), mode=self.mode, **info)
        if cause in STOP_CAUSES:
            self._finish(now, cause)
            return
        if cause == "MOCAP_STALE":
            self.held_position = self._position()
            self.land_ok_since, self.blind_since = None, now
            if self.landing_from is None:
                self.landing_from = (now + BLIND_HOLD_S, self.held_position.copy())
        self._begin_landing(now, failsafe=True)

    def _advance_mode(self, now):
        if self.mode == "idle" and self._links_ready(now):
            self._set_mode("armed", now)
        elif self.mode == "armed":
            self.t0 = now
            self._set_mode("flying", now)
        elif self.mode == "flying" and self._t(now) >= self.cfg[""]["duration_s"]:
            self._begin_landing(now, failsafe=False)
        elif self.mode in ("landing", "failsafe") and self.landing_from is not None:
            self._judge_landing(now)
        elif self.mode == "handed_over":
            self._watch_step(now)

    def _judge_landing(self, now):
        """End a landing on a measured touch-down, or unconfirmed LAND_TIMEOUT_S after its
        reference reached the ground (see the module docstring)."""
        f = self.cfg["failsafe"]
        mc = self.mocap.latest
        on_ground = (self.held_position is None and mc is not None
                     and abs(mc.position[2] - f["ground_z_m"]) <= LAND_Z_M and abs(self._velocity()[2]) <= LAND_VZ_M_S)
        if not on_ground:
            self.land_ok_since = None
        elif self.land_ok_since is None:
            self.land_ok_since = now
        if on_ground and now - self.land_ok_since >= LAND_CONFIRM_S - 1e-9:
            self.landed_confirmed = True
            self._finish(now, "landed")
            return
        assert self.landing_from is not None    # a landing has begun (mode landing or failsafe)
        t_land, p0 = self.landing_from
        t_ground = t_land + max(p0[2] - f["ground_z_m"], 0.0) / f["land_rate_m_s"]
        if now - t_ground >= LAND_TIMEOUT_S:
            self._finish(now, "landing unconfirmed")

    def _finish(self, now, reason):
        """Stop the motors and the tilts, and end the flight (mode done) for ``reason``; after a
        STOP_CAUSES failsafe an autopilot that can fly on its own is handed the vehicle instead,
        and the watch begins."""
        handover = reason in STOP_CAUSES
        self._stop_actuators(handover=handover)
        if handover and getattr(self.autopilot, "flies_failsafe", False):
            self._begin_watch(now, reason)
            return
        self._end(now, reason)

    def _end(self, now, reason, **info):
        self.end_reason = reason
        self._set_mode("done", now, reason=reason, **info)

    # ------------------------------------------------------------------ the watch (module docstring)
    def _begin_watch(self, now, cause):
        """Mode handed_over after the STOP_CAUSES failsafe ``cause``: the bound from the height now."""
        height = max(float(self._position()[2]) - self.cfg["failsafe"]["ground_z_m"], 0.0)
        bound = watch_bound_s(height)
        self.watch = {"cause": cause, "t": now, "height_m": height, "bound_s": bound, "end": None,
                      "sink_m_s": 0.0}
        self.land_ok_since = None
        self.event("handover", cause=cause, t=self._t(now), height_m=round(height, 3), bound_s=round(bound, 2))
        self._set_mode("handed_over", now, cause=cause)
        self._note_autopilot_state(now)

    def _watch_step(self, now):
        """One period of the watch: the autopilot's state, then the motion capture's verdict."""
        w = self.watch
        assert w is not None                          # mode handed_over: the watch has begun
        self._note_autopilot_state(now)
        mc = self.mocap.latest
        age = np.inf if mc is None else now - mc.t_recv
        if age > self.cfg["mocap"]["timeout_ms"] * 1e-3:
            self.failsafe |= FAILSAFE["MOCAP_STALE"]
            self.event("failsafe", cause="MOCAP_STALE", t=self._t(now), mode=self.mode, age_s=age)
            return self._end_watch(now, "mocap_stale", age_s=age)
        self._track_velocity(mc)
        height = float(mc.position[2]) - self.cfg["failsafe"]["ground_z_m"]
        if height <= LANDED_HEIGHT_M:                  # the touchdown's speed: the fastest sink near the ground
            w["sink_m_s"] = max(w["sink_m_s"], -float(self.sample_velocity[2]))
        if not self._at_rest_on_ground(now, mc):
            self.land_ok_since = None
        elif self.land_ok_since is None:
            self.land_ok_since = now
        if self.land_ok_since is not None and now - self.land_ok_since >= LAND_CONFIRM_S - 1e-9:
            speed_max = math.sqrt(2.0 * self.params["g"] * LANDED_HEIGHT_M)
            if w["sink_m_s"] > speed_max:              # on the ground, but it fell there (PX4 disarmed in the air)
                return self._end_watch(now, "autopilot_touchdown_too_fast", speed_m_s=round(w["sink_m_s"], 2),
                                       speed_max_m_s=round(speed_max, 2))
            self.landed_confirmed = True
            return self._end_watch(now, "landed_by_autopilot", height_m=round(height, 3),
                                   speed_m_s=round(w["sink_m_s"], 2))
        if now - w["t"] >= w["bound_s"]:
            self._end_watch(now, "autopilot_landing_unconfirmed", bound_s=round(w["bound_s"], 2))

    def _end_watch(self, now, end, **info):
        """End the watch with ``end`` (its event, then mode done)."""
        assert self.watch is not None
        self.watch["end"] = end
        self.event(end, t=self._t(now), after_s=round(now - self.watch["t"], 3), **info)
        self._end(now, end)

    def _at_rest_on_ground(self, now, mc):
        """The measurements say on the ground: mocap z within LAND_Z_M of failsafe.ground_z_m, its
        vertical speed within LAND_VZ_M_S, a fresh attitude tilted LANDED_TILT_RAD at most."""
        att = self.autopilot.attitude
        if att is None or now - att.t > self.cfg["autopilot"]["attitude_timeout_s"]:
            return False
        return (abs(float(mc.position[2]) - self.cfg["failsafe"]["ground_z_m"]) <= LAND_Z_M
                and abs(float(self.sample_velocity[2])) <= LAND_VZ_M_S and tilt_rad(att.euler) <= LANDED_TILT_RAD)

    def _track_velocity(self, mc):
        """The velocity (3,) m/s of the newest motion-capture sample: its own when measured, else the
        first difference from the sample before it (not from the last cycle's: a cycle without a new
        sample would read 0)."""
        if self.newest_sample is not None and mc.t_usec == self.newest_sample[0]:
            return
        pos = np.asarray(mc.position, float).copy()
        v = np.asarray(mc.velocity, float)
        if np.all(np.isfinite(v)):
            self.sample_velocity = v.copy()
        elif self.newest_sample is not None and mc.t_usec > self.newest_sample[0]:
            self.sample_velocity = (pos - self.newest_sample[1]) / ((mc.t_usec - self.newest_sample[0]) * 1e-6)
        self.newest_sample = (mc.t_usec, pos)

    def _note_autopilot_state(self, now):
        """An ``autopilot_state`` event when the state the link reports (``autopilot.vehicle_state``,
        e.g. PX4's nav_state and arming_state) changed."""
        state = getattr(self.autopilot, "vehicle_state", None)
        if state is not None and state != self.autopilot_state:
            self.event("autopilot_state", t=self._t(now), **state,
                       was=None if self.autopilot_state is None else dict(self.autopilot_state))
            self.autopilot_state = dict(state)

    def _row_measured(self, row):
        """A watch row: what was measured (mocap position and velocity, the autopilot's attitude);
        the commanded and controller columns stay NaN: nothing was commanded."""
        mc, att = self.mocap.latest, self.autopilot.attitude
        pos = np.full(3, np.nan) if mc is None else np.asarray(mc.position, float)
        euler = np.full(3, np.nan) if att is None else np.asarray(att.euler, float)
        for i, a in enumerate(("x", "y", "z")):
            row[f"q_{a}"], row[f"qdot_{a}"] = pos[i], self.sample_velocity[i]
        for i, a in enumerate(("phi", "theta", "psi")):
            row[f"q_{a}"] = euler[i]

    def _links_ready(self, now):
        mocap_age, att_age, hb_age = self._ages(now)
        a = self.cfg["autopilot"]
        return (hb_age <= a["heartbeat_timeout_s"] and att_age <= a["attitude_timeout_s"]
                and mocap_age <= self.cfg["mocap"]["timeout_ms"] * 1e-3)

    def _set_mode(self, mode, now, **info):
        if mode != self.mode:
            self.event("mode", t=self._t(now), old=self.mode, new=mode, **info)
            self.mode = mode

    def _begin_landing(self, now, failsafe):
        if self.landing_from is None:
            self.landing_from = (now, self._position())
        self._set_mode("failsafe" if failsafe else "landing", now)

    def _stop_actuators(self, handover=False):
        try:
            if hasattr(self.autopilot, "stop_motors"):       # px4-dds: NaN (stopped) or hand over to PX4
                self.autopilot.stop_motors(handover=handover)
            else:
                self.autopilot.send_thrusts(np.zeros(4))
            self.servos.write_goals(np.zeros(4))
        except Exception as err:                      # a dead link must not crash the loop
            self.event("link_error", what=str(err))

    # ------------------------------------------------------------------ the control step
    def _t(self, now):
        """s since the mission started (the log's t)."""
        return 0.0 if self.t0 is None else now - self.t0

    def _position(self):
        mc = self.mocap.latest
        if self.held_position is not None:
            return self.held_position.copy()
        return np.zeros(3) if mc is None else np.asarray(mc.position, float).copy()

    def _velocity(self):
        mc = self.mocap.latest
        if self.held_position is not None or mc is None:
            return np.zeros(3)
        v = np.asarray(mc.velocity, float)
        if np.all(np.isfinite(v)):
            return v
        if self.prev_pos is not None and mc.t_usec > self.prev_pos[0]:
            return (mc.position - self.prev_pos[1]) / ((mc.t_usec - self.prev_pos[0]) * 1e-6)
        return np.zeros(3)

    def _landing_ref(self, now):
        """Position (3,) m and velocity (3,) m/s of a landing: p0 held until t_land, then a
        descent at land_rate to the ground."""
        assert self.landing_from is not None    # a landing has begun (mode landing or failsafe)
        t_land, p0 = self.landing_from
        f = self.cfg["failsafe"]
        z = max(p0[2] - f["land_rate_m_s"] * max(now - t_land, 0.0), f["ground_z_m"])
        descending = now > t_land and z > f["ground_z_m"]
        return np.array([p0[0], p0[1], z]), np.array([0.0, 0.0, -f["land_rate_m_s"] if descending else 0.0])

    def _reference(self, now):
        if self.landing_from is not None:
            r, v = self._landing_ref(now)
            return dict(r=r, r_dot=v, r_ddot=np.zeros(3), theta=0.0, theta_dot=0.0, theta_ddot=0.0,
                        psi=float(self.scenario.waypoints["psi"][-1]), psi_dot=0.0, psi_ddot=0.0)
        return self.scenario.reference_at(min(self._t(now), self.cfg[""]["duration_s"]))

    def _fill(self, now):
        att = self.autopilot.attitude
        q = np.concatenate((self._position(), att.euler))
        # a non-finite sample goes to the controller as it is: it answers TR_ERR_INPUT and holds its
        # last good command (the kernels themselves refuse NaN, so they are not asked)
        finite = np.isfinite(q).all() and np.isfinite(att.omega).all()
        rates = kernels.euler_rates_matrix(q) @ att.omega if finite else np.full(3, np.nan)
        qdot = np.concatenate((self._velocity(), rates))
        alpha, alpha_dot = self.tilts.measured(self.alpha_cmd)
        m = self.meas
        m.q[:], m.qdot[:], m.alpha[:], m.alpha_dot[:] = q, qdot, alpha, alpha_dot
        m.Omega[:] = 0.0
        tau = self.cfg["autopilot"]["motor_time_constant_s"]
        dt = self.dt if self.last_cycle is None else min(max(now - self.last_cycle, 0.0), 1.0)   # the measured period
        self.T_est += (1.0 - np.exp(-dt / tau)) * (self.T_cmd - self.T_est)
        m.Omega_dot[:] = SPIN_SIGNS * np.sqrt(np.maximum(self.T_est, 0.0) / self.params["k"])
        r, ref = self._reference(now), self.ref
        ref.r[:], ref.r_dot[:], ref.r_ddot[:] = r["r"], r["r_dot"], r["r_ddot"]
        ref.theta, ref.theta_dot, ref.theta_ddot = float(r["theta"]), float(r["theta_dot"]), float(r["theta_ddot"])
        ref.psi, ref.psi_dot, ref.psi_ddot = float(r["psi"]), float(r["psi_dot"]), float(r["psi_ddot"])
        return q, qdot, alpha

    def _control(self, now, row):
        if self.autopilot.attitude is None or self.mocap.latest is None:
            return
        q, qdot, alpha = self._fill(now)
        cmd = self.ctrl.step(max(self._t(now), 1e-9 * (self.ctrl.steps + 1)), self.meas, self.ref)
        T, a = np.array(cmd.T), np.array(cmd.alpha)
        if not (np.all(np.isfinite(T)) and np.all(np.isfinite(a))):
            T, a = np.full(4, self.params["m"] * self.params["g"] / 4.0), np.zeros(4)
            self._trip("CONTROLLER", now, why="non-finite command")
        self._watch_controller(now, cmd)
        self.T_cmd, self.alpha_cmd = T, a
        try:
            self.autopilot.send_thrusts(T)
            row["command_latency_s"] = self.clock() - now
            self.servos.write_goals(a)
        except Exception as err:                      # logged; the failsafes decide what follows
            self.event("link_error", what=str(err))
        self._row_from_command(row, q, qdot, alpha, cmd)
        mc = self.mocap.latest
        self.prev_pos = (mc.t_usec, np.asarray(mc.position, float).copy())

    def _watch_controller(self, now, cmd):
        self.errors_in_row = self.errors_in_row + 1 if cmd.status & kernels.STATUS_ERROR_MASK else 0
        if self.errors_in_row >= self.cfg["failsafe"]["controller_errors"]:
            self._trip("CONTROLLER", now, why="error status", status=int(cmd.status))
        if cmd.h <= 0.0:
            self.h_bad_since = now if self.h_bad_since is None else self.h_bad_since
            if now - self.h_bad_since >= self.cfg["failsafe"]["h_violation_s"]:
                self._trip("CONTROLLER", now, why="h <= 0", h=float(cmd.h))
        else:
            self.h_bad_since = None

    # ------------------------------------------------------------------ the log row
    def _base_row(self, now):
        mocap_age, att_age, hb_age = self._ages(now)
        bits = 0
        for b in getattr(self.servos, "errors", {}).values():
            bits |= int(b)
        return {"t": self._t(now), "mode": MODE[self.mode], "failsafe": self.failsafe,
                "loop_period_s": self.periods[-1] if self.periods else np.nan,
                "compute_s": self.computes[-1] if self.computes else np.nan, "command_latency_s": np.nan,
                "mocap_age_s": mocap_age, "attitude_age_s": att_age, "heartbeat_age_s": hb_age,
                "servo_error": bits, "status": 0}

    def _row_from_command(self, row, q, qdot, alpha, cmd):
        """The commanded cycle's columns of the log row (names from _ROW_NAMES, built once)."""
        n = _ROW_NAMES
        ref = self.ref
        row.update(zip(n["q"], q.tolist()))
        row.update(zip(n["qdot"], qdot.tolist()))
        row.update(zip(n["q_ref"], (*ref.r, cmd.phi_ref, ref.theta, ref.psi)))
        row.update(zip(n["e"], cmd.e))
        row.update(zip(n["u"], cmd.u))
        row.update(h=cmd.h, V=cmd.V, dtheta_norm=cmd.dtheta_norm, status=int(cmd.status))
        T_real = self.T_est                   # the motor model's thrusts: nothing on the link measures them
        row.update(zip(n["T_cmd"], self.T_cmd.tolist()))
        row.update(zip(n["alpha_cmd"], self.alpha_cmd.tolist()))
        row.update(zip(n["T"], T_real.tolist()))
        row.update(zip(n["alpha"], alpha.tolist()))
        R = kernels.rotation(q) if np.isfinite(q).all() else np.full((3, 3), np.nan)
        for key, T, tilt in (("F_cmd", self.T_cmd, self.alpha_cmd), ("F", T_real, alpha)):
            F = R @ np.array([T @ np.sin(tilt), 0.0, T @ np.cos(tilt)])
            row.update(zip(n[key], F.tolist()))
