"""The autopilot over PX4's uXRCE-DDS bridge (PX4 1.15 to 1.17): direct actuator offboard (docs/px4-dds.md).

``Px4DdsAutopilot`` is the ``Autopilot`` of runtime/flight/autopilot.py for ``[autopilot] link =
"px4-dds"``. It speaks Cyclone DDS (runtime/link/dds.py) to the MicroXRCEAgent that bridges the
Pixhawk's uXRCE-DDS client, with the px4_msgs types of runtime/link/px4_msgs.py:

- in: VehicleAttitude (q, FRD -> NED) and the body rates, converted by frames.attitude_from_px4;
  the rates from VehicleAngularVelocity when PX4 publishes it (its default dds_topics.yaml has it
  commented out), else from VehicleOdometry's angular_velocity (on by default); no attitude
  counts before the first rates;
  VehicleStatus (the mode and arming state; ``heartbeat_age`` is its age), VehicleCommandAck;
  ``link_age`` is the age of the newest sample of any of them.
- out: OffboardControlMode (direct_actuator only) streamed at the loop's rate from the start,
  ActuatorMotors (control[0:4] = the ThrustMap's normalized commands, NaN for the other 8:
  disarmed), VehicleCommand (offboard mode, arm), and the motion capture as VehicleOdometry on
  /fmu/in/vehicle_visual_odometry (``send_mocap``) so that PX4's estimator has a position when
  PX4's own failsafe takes over.

The handshake (``engage``), as PX4's commander requires it: OffboardControlMode has streamed for
OFFBOARD_PRESTREAM_S (PX4 accepts offboard only after it has seen the stream for a while; its
loss timeout COM_OF_LOSS_T is 1 s by default), then VehicleCommand DO_SET_MODE (param1 = 1, custom
mode; param2 = 6, PX4_CUSTOM_MAIN_MODE_OFFBOARD), then COMPONENT_ARM_DISARM (param1 = 1); each
must be acknowledged ACCEPTED (VehicleCommandAck addressed to this companion) and then show in
VehicleStatus. A denial raises Px4Refused naming the command and the result; silence raises
Px4LinkError. Commands carry target_system / target_component = PX4's MAV_SYS_ID / component,
source_system / source_component = the companion's ids, from_external = True (PX4 answers
external commands with an ack).

Once engaged, VehicleStatus leaving offboard or disarming makes ``offboard_lost`` say why (the
runner's OFFBOARD_LOST failsafe): from then on PX4 flies, and nothing more is written to its
actuators, not even NaN. ``stop_motors`` (the runner's stop) sends ActuatorMotors all NaN while
the link is in control (a landing's end), or, with ``handover`` (the runner's HEARTBEAT_LOST,
ATTITUDE_STALE: PX4 silent, the link perhaps broken one way only; and OFFBOARD_LOST), hands the
vehicle to PX4: no more OffboardControlMode nor actuator messages, so that PX4's own
offboard-loss failsafe (COM_OF_LOSS_T, then COM_OBL_RC_ACT) flies it rather than a stop cutting
the motors in the air. ``flies_failsafe`` then says so, and the runner watches PX4's landing
(runner.py, the watch), the motion capture still forwarded; ``vehicle_state`` names PX4's
nav_state and arming_state for its events. ``close`` sends NaN and disarms while still in control.

Timestamps sent to PX4 are microseconds of the companion's wall clock (the agent's clock, which
the bridge's time synchronization maps to PX4's); received ones only enter as differences.
"""
from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING, Callable

import numpy as np
from numpy.typing import ArrayLike

from ..link import dds
from ..link.frames import attitude_from_px4, ours_to_ned
from ..link.px4_msgs import MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, PX4_CUSTOM_MAIN_MODE_OFFBOARD
from .autopilot import N_MOTORS, AttitudeSample, StreamPeriod

if TYPE_CHECKING:
    from .mocap import MocapSample

#: OffboardControlMode streams this long before the offboard request (s; PX4 wants > 2 Hz for ~1 s)
OFFBOARD_PRESTREAM_S = 1.0
#: a VehicleCommand unanswered this long is sent again (s) ...
ACK_TIMEOUT_S = 0.5
#: ... this many times in all (best-effort: one can be lost)
COMMAND_TRIES = 3
#: after an ACCEPTED ack, VehicleStatus must show the change within this (s; it comes at >= 2 Hz)
STATUS_CONFIRM_S = 1.5
#: a VehicleAttitude stamped this far behind the newest: PX4 restarted (us)
REBOOT_BACKSTEP_US = 1_000_000
#: ActuatorMotors carries 12 controls; the 8 beyond the four motors are NaN (disarmed)
N_CONTROLS = 12
#: the order update() takes the topics in: the rates before the attitude that pairs with them
TAKE_ORDER = ("vehicle_status", "vehicle_command_ack", "vehicle_angular_velocity", "vehicle_odometry",
              "vehicle_attitude", "timesync_status")


class Px4Error(RuntimeError):
    """The PX4 link could not engage: nothing flew (the exit code LINK_FAILED)."""


class Px4LinkError(Px4Error):
    """PX4 did not answer in time (no VehicleStatus, no VehicleCommandAck, a change not shown)."""


class Px4Refused(Px4Error):
    """PX4 answered a VehicleCommand with a result other than ACCEPTED (.command, .result names)."""

    def __init__(self, command: str, result: str):
        super().__init__(f"PX4 refused {command}: VehicleCommandAck result {result}")
        self.command, self.result = command, result


def _state_name(status, prefix: str, value: int) -> str:
    """The name of VehicleStatus constant prefix + NAME whose value is value, or str(value)."""
    for name in dir(status):
        if name.startswith(prefix) and getattr(status, name) == value:
            return name.removeprefix(prefix)
    return str(int(value))


def wall_us() -> int:
    """The companion's wall clock (us): the clock the agent's time synchronization relates to PX4's."""
    return time.time_ns() // 1000


class Px4DdsAutopilot:
    """PX4 over uXRCE-DDS (module docstring).

    participant: a dds.Participant on PX4's domain; px4_version: "1.15" | "1.16" | "1.17";
    thrust_map: the ThrustMap of PX4's thrust curve (docs/px4-dds.md); target_*: PX4's MAVLink
    ids; source_*: the companion's; stream_period_s: the OffboardControlMode period (the loop's).
    """

    def __init__(self, participant: dds.Participant, px4_version: str, thrust_map, *, target_system=1,
                 target_component=1, source_system=245, source_component=191, stream_period_s=1.0 / 150.0,
                 clock=time.monotonic):
        self.p, self.version = participant, dds.check_version(px4_version)
        self.thrust_map = thrust_map
        self.target = (int(target_system), int(target_component))
        self.source = (int(source_system), int(source_component))
        self.stream_period_s = float(stream_period_s)
        self.clock = clock
        self.types = {name: dds.message_type(name, self.version) for name in dds.TOPICS}
        w, r = dds.companion_writer_qos(), dds.companion_reader_qos()
        self.writers = {n: participant.writer(n, self.version, w) for n, t in dds.TOPICS.items() if t.direction == "in"}
        self.readers = {n: participant.reader(n, self.version, dds.companion_reader_qos(8) if n == "vehicle_command_ack" else r)
                        for n in TAKE_ORDER}
        self._waitset = dds.readable_waitset(participant, self.readers["vehicle_attitude"])
        self._attitude: AttitudeSample | None = None
        self._attitude_us: int | None = None      # timestamp_sample of the newest attitude (us)
        self._period = StreamPeriod()               # the VehicleAttitude stream's, on PX4's clock
        self._rates_frd: np.ndarray | None = None   # the newest body rates (FRD, rad/s) ...
        self._rates_from = None                      # ... and their topic
        self.status = None                           # the newest VehicleStatus
        self.last_status: float | None = None       # receive times (s, the clock passed to update)
        self.last_heard: float | None = None
        self.acks: list = []                         # VehicleCommandAck addressed to this companion, unread
        self.streaming = False                       # OffboardControlMode on (engage turns it on)
        self.engaged = False                         # offboard and armed, by this link's handshake
        self.offboard_lost: str | None = None        # why PX4 took control back, once engaged
        self.handed_over = False                     # the link gave the vehicle to PX4 (stop_motors)
        self._last_stream: float | None = None
        self._last_mocap_usec: int | None = None
        self.time_offset_us: int | None = None      # PX4's TimesyncStatus.estimated_offset (us)
        self.ignored = 0                             # samples not used (non-finite, stale, not for us, no rates yet)
        self.written = {name: 0 for name in self.writers}

    # ------------------------------------------------------------------ the Autopilot protocol
    @property
    def attitude(self) -> AttitudeSample | None:
        """The newest attitude in tiltmrac's frames, or None before the first."""
        return self._attitude

    @property
    def in_control(self) -> bool:
        """Engaged and PX4 still in offboard and armed: the link's actuator messages act."""
        return self.engaged and self.offboard_lost is None and not self.handed_over

    @property
    def armed(self) -> bool:
        s = self.status
        return s is not None and s.arming_state == s.ARMING_STATE_ARMED

    @property
    def offboard(self) -> bool:
        s = self.status
        return s is not None and s.nav_state == s.NAVIGATION_STATE_OFFBOARD

    def heartbeat_age(self, now: float) -> float:
        """Seconds since the last VehicleStatus (PX4's 'heartbeat'; inf before the first)."""
        return math.inf if self.last_status is None else now - self.last_status

    def link_age(self, now: float) -> float:
        """Seconds since the last sample of any topic from PX4 (inf before the first)."""
        return math.inf if self.last_heard is None else now - self.last_heard

    def update(self, now: float) -> None:
        """Take every new sample (receive time now, s)."""
        for name, reader in self.readers.items():
            samples = dds.take(reader)
            if samples:
                self.last_heard = now
            for s in samples:
                getattr(self, f"_on_{name}")(now, s)

    def keep_alive(self, now: float) -> None:
        """Keep OffboardControlMode streaming (one per loop period, from ``engage`` on, until a
        handover; now in s): PX4's offboard signal. The loop calls it after its commands, so the
        write never delays a cycle's thrusts (runner.py, ``_housekeeping``)."""
        if self.streaming and (self._last_stream is None or now - self._last_stream >= 0.9 * self.stream_period_s):
            self._write("offboard_control_mode", timestamp=wall_us(), direct_actuator=True)
            self._last_stream = now

    @property
    def attitude_period_s(self) -> float | None:
        """The VehicleAttitude stream's period on PX4's clock (s, StreamPeriod), None before two samples."""
        return self._period.period_s

    def wait_readable(self, timeout_s: float) -> bool:
        """Wait up to timeout_s (s) for a VehicleAttitude not yet taken (the loop's sync, runner.py)."""
        return self._waitset.wait(dds.seconds(max(timeout_s, 0.0))) > 0

    def send_thrusts(self, T: ArrayLike) -> np.ndarray:
        """Thrusts T (4,) N -> ActuatorMotors control[0:4] (ThrustMap), NaN after; written only in control.

        Returns the normalized (4,) commands; a non-finite thrust raises ValueError before anything is sent.
        """
        T = np.asarray(T, float)
        if T.shape != (N_MOTORS,):
            raise ValueError(f"send_thrusts needs {N_MOTORS} thrusts, got shape {T.shape}")
        n = self.thrust_map.normalized(T)
        if self.in_control:
            self._motors([float(x) for x in n])
        return n

    def stop_motors(self, handover: bool = False) -> None:
        """The runner's stop: while the link is in control, ActuatorMotors all NaN (disarmed: stopped); or
        with handover the vehicle to PX4 (also after PX4 took it back): OffboardControlMode stops and
        nothing more is written to the actuators (the motion capture still goes to PX4: send_mocap)."""
        if handover:
            self.handed_over = self.handed_over or self.engaged
            self.streaming = False
        elif self.in_control:
            self._motors([])

    @property
    def flies_failsafe(self) -> bool:
        """PX4 flies the vehicle on its own failsafe: it was engaged, then handed over or taken back
        (the runner's watch follows, runner.py)."""
        return self.engaged and (self.handed_over or self.offboard_lost is not None)

    @property
    def vehicle_state(self) -> dict[str, str] | None:
        """PX4's nav_state and arming_state of the newest VehicleStatus, by name (e.g. AUTO_LAND, ARMED;
        the number for a state px4_msgs.py does not name), or None before the first."""
        s = self.status
        if s is None:
            return None
        return {"nav_state": _state_name(s, "NAVIGATION_STATE_", s.nav_state),
                "arming_state": _state_name(s, "ARMING_STATE_", s.arming_state)}

    def raise_link_priority(self) -> dict[str, str]:
        """Cyclone's data-path threads at the loop's real-time priority (dds.raise_data_path_priority);
        what each got. The runner calls it as it raises its own."""
        return dds.raise_data_path_priority()

    def send_heartbeat(self) -> None:
        """Nothing to send: OffboardControlMode, streamed by update, is the companion's liveness to PX4."""

    # ------------------------------------------------------------------ mocap to PX4
    def send_mocap(self, sample: MocapSample | None, now: float) -> None:
        """Forward a MocapSample (ours, Z up; receive time on the clock of now) as VehicleOdometry (NED),
        once per sample: position, velocity (NaN when not measured), no attitude (q[0] NaN), variances NaN
        (PX4's EKF2_EVP_NOISE / EKF2_EVV_NOISE then apply)."""
        if sample is None or sample.t_usec == self._last_mocap_usec:
            return
        self._last_mocap_usec = sample.t_usec
        stamp = wall_us() - int(round((now - sample.t_recv) * 1e6))
        cls = self.types["vehicle_visual_odometry"]
        velocity = ours_to_ned(sample.velocity)
        self._write("vehicle_visual_odometry", timestamp=wall_us(), timestamp_sample=stamp,
                    pose_frame=cls.POSE_FRAME_NED, position=[float(x) for x in ours_to_ned(sample.position)],
                    velocity_frame=cls.VELOCITY_FRAME_NED, velocity=[float(x) for x in velocity])

    # ------------------------------------------------------------------ the handshake
    def engage(self, timeout_s: float, *, ready: Callable[[float], bool] = lambda now: True,
               pump: Callable[[float], None] = lambda now: None,
               sleep: Callable[[float], None] = time.sleep) -> None:
        """Stream OffboardControlMode, then request offboard and arm (module docstring).

        ready(now): the companion's own links are up (the request waits for it); pump(now): called
        every period meanwhile (the motion capture's forwarding). Raises Px4LinkError when PX4 stays
        silent past timeout_s (s) or does not show an accepted change, Px4Refused on a denial.
        """
        self.streaming = True
        deadline = self.clock() + timeout_s
        self._pump_until(lambda now: self.status is not None and ready(now), deadline, pump, sleep,
                         "no VehicleStatus from PX4 (is the MicroXRCEAgent running, the domain and px4_version right?)")
        t_go = self.clock() + OFFBOARD_PRESTREAM_S
        self._pump_until(lambda now: now >= t_go, math.inf, pump, sleep, "")
        cmd = self.types["vehicle_command"]
        self._command("offboard mode (DO_SET_MODE)", cmd.VEHICLE_CMD_DO_SET_MODE,
                      dict(param1=float(MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), param2=float(PX4_CUSTOM_MAIN_MODE_OFFBOARD)),
                      lambda: self.offboard, pump, sleep)
        self._command("arming (COMPONENT_ARM_DISARM)", cmd.VEHICLE_CMD_COMPONENT_ARM_DISARM,
                      dict(param1=float(cmd.ARMING_ACTION_ARM)), lambda: self.armed and self.offboard, pump, sleep)
        self.engaged = True

    def _pump_until(self, done, deadline, pump, sleep, what):
        while True:
            now = self.clock()
            self.update(now)
            self.keep_alive(now)
            pump(now)
            if done(now):
                return
            if now > deadline:
                raise Px4LinkError(what)
            sleep(self.stream_period_s)

    def _command(self, what, command, params, shown, pump, sleep):
        """Send a VehicleCommand until acknowledged (COMMAND_TRIES, ACK_TIMEOUT_S each); ACCEPTED must then
        show in VehicleStatus (shown()) within STATUS_CONFIRM_S. Raises Px4Refused or Px4LinkError."""
        ack_cls = self.types["vehicle_command_ack"]
        for attempt in range(COMMAND_TRIES):
            self._take_acks(command)                   # a late answer to an earlier try is no answer to this one
            self._write("vehicle_command", timestamp=wall_us(), command=command, target_system=self.target[0],
                        target_component=self.target[1], source_system=self.source[0],
                        source_component=self.source[1], confirmation=attempt, from_external=True, **params)
            ack = self._await_ack(command, pump, sleep)
            if ack is None:
                continue
            if ack.result != ack_cls.VEHICLE_CMD_RESULT_ACCEPTED:
                names = {v: k.removeprefix("VEHICLE_CMD_RESULT_") for k, v in vars(ack_cls).items()
                         if k.startswith("VEHICLE_CMD_RESULT_")}
                raise Px4Refused(what, names.get(ack.result, str(ack.result)))
            self._pump_until(lambda now: shown(), self.clock() + STATUS_CONFIRM_S, pump, sleep,
                             f"PX4 accepted {what} but VehicleStatus does not show it")
            return
        raise Px4LinkError(f"no VehicleCommandAck for {what} after {COMMAND_TRIES} tries")

    def _await_ack(self, command, pump, sleep):
        """The final ack (not IN_PROGRESS) of command, or None after ACK_TIMEOUT_S without one; an
        IN_PROGRESS ack restarts the wait."""
        in_progress = self.types["vehicle_command_ack"].VEHICLE_CMD_RESULT_IN_PROGRESS
        t_end = self.clock() + ACK_TIMEOUT_S
        while True:
            now = self.clock()
            self.update(now)
            self.keep_alive(now)
            pump(now)
            for ack in self._take_acks(command):
                if ack.result != in_progress:
                    return ack
                t_end = now + ACK_TIMEOUT_S
            if now >= t_end:
                return None
            sleep(self.stream_period_s)

    def _take_acks(self, command) -> list:
        """The unread acks of command, removed from self.acks."""
        mine = [a for a in self.acks if a.command == command]
        self.acks = [a for a in self.acks if a.command != command]
        return mine

    # ------------------------------------------------------------------ closing
    def close(self) -> None:
        """Stop the motors (NaN) and disarm while in control, then end the participant."""
        if self.p.participant is None:
            return
        if self.in_control:
            self._motors([])
            cmd = self.types["vehicle_command"]
            self._write("vehicle_command", timestamp=wall_us(), command=cmd.VEHICLE_CMD_COMPONENT_ARM_DISARM,
                        param1=float(cmd.ARMING_ACTION_DISARM), target_system=self.target[0],
                        target_component=self.target[1], source_system=self.source[0],
                        source_component=self.source[1], from_external=True)
        self.streaming = self.engaged = False
        self.p.close()

    # ------------------------------------------------------------------ samples in
    def _on_vehicle_attitude(self, now, s) -> None:
        q, last = np.asarray(s.q, float), self._attitude_us
        if not np.all(np.isfinite(q)) or np.linalg.norm(q) < 0.5:
            self.ignored += 1
            return
        stamp = int(s.timestamp_sample)
        if last is not None and not (stamp > last or stamp < last - REBOOT_BACKSTEP_US):
            self.ignored += 1                       # reordered or repeated
            return
        if self._rates_frd is None:                 # an attitude without rates is no measurement
            self.ignored += 1
            return
        euler, omega = attitude_from_px4(q, self._rates_frd)
        self._period.note(1e-6 * stamp)
        self._attitude_us = stamp
        self._attitude = AttitudeSample(now, euler, omega, stamp // 1000)

    def _on_vehicle_angular_velocity(self, now, s) -> None:
        self._take_rates(s.xyz, "vehicle_angular_velocity")

    def _on_vehicle_odometry(self, now, s) -> None:
        if self._rates_from != "vehicle_angular_velocity":      # the fallback only
            self._take_rates(s.angular_velocity, "vehicle_odometry")

    def _take_rates(self, xyz, source) -> None:
        w = np.asarray(xyz, float)
        if np.all(np.isfinite(w)):
            self._rates_frd, self._rates_from = w, source
        else:
            self.ignored += 1

    def _on_vehicle_status(self, now, s) -> None:
        self.status, self.last_status = s, now
        if self.engaged and self.offboard_lost is None and not (self.offboard and self.armed):
            self.offboard_lost = "disarmed" if not self.armed else f"left offboard (nav_state {s.nav_state})"

    def _on_vehicle_command_ack(self, now, s) -> None:
        if (s.target_system, s.target_component) == self.source:
            self.acks.append(s)
        else:
            self.ignored += 1

    def _on_timesync_status(self, now, s) -> None:
        self.time_offset_us = int(s.estimated_offset)

    # ------------------------------------------------------------------ samples out
    def _motors(self, n) -> None:
        self._write("actuator_motors", timestamp=wall_us(),
                    control=list(n) + [math.nan] * (N_CONTROLS - len(n)))

    def _write(self, name, **fields) -> None:
        self.writers[name].write(self.types[name](**fields))
        self.written[name] += 1


class Px4Servos:
    """The tilts as ActuatorServos through the PX4 link (``[servos] link = "px4"``), for airframes whose
    tilt servos hang on the autopilot's outputs; the servo sink of the runner (as ServoBus).

    control[i] = direction_i * alpha_i / limit_rad, clipped to [-1, 1], for servos 0..3 (NaN for 4..7):
    PX4 maps -1..1 of an output to its PWM_MAIN_MINn..MAXn (or the output's own range), which the
    airframe sets to -limit_rad..+limit_rad of tilt (docs/px4-dds.md). Written only while the
    autopilot link is in control. There is no position feedback: poll_positions returns None and
    the runner uses the commanded tilts (TiltFeedback.measured).
    """

    N_SERVOS = 4

    def __init__(self, autopilot: Px4DdsAutopilot, limit_rad: float, direction=(1, 1, 1, 1)):
        if not (math.isfinite(limit_rad) and limit_rad > 0.0):
            raise ValueError(f"limit_rad must be a positive angle in rad, got {limit_rad!r}")
        self.autopilot, self.limit_rad = autopilot, float(limit_rad)
        self.direction = np.asarray(direction, float)
        self.writer = autopilot.p.writer("actuator_servos", autopilot.version, dds.companion_writer_qos())
        self.cls = dds.message_type("actuator_servos", autopilot.version)
        self.errors: dict = {}               # no status packets: no error bits, no failed reads
        self.comm_failures: dict = {}
        self.written = 0

    def normalized(self, alpha: ArrayLike) -> np.ndarray:
        """Tilts alpha (4,) rad -> ActuatorServos controls (4,) in [-1, 1]; non-finite raises ValueError."""
        a = np.asarray(alpha, float)
        if a.shape != (self.N_SERVOS,) or not np.all(np.isfinite(a)):
            raise ValueError(f"write_goals needs {self.N_SERVOS} finite tilts, got {a!r}")
        return np.clip(self.direction * a / self.limit_rad, -1.0, 1.0)

    def write_goals(self, alpha: ArrayLike) -> np.ndarray:
        """Command the tilts alpha (4,) rad; returns the normalized controls (4,)."""
        n = self.normalized(alpha)
        if self.autopilot.in_control:
            control = [float(x) for x in n] + [math.nan] * (self.cls.NUM_CONTROLS - self.N_SERVOS)
            self.writer.write(self.cls(timestamp=wall_us(), control=control))
            self.written += 1
        return n

    def poll_positions(self) -> None:
        """No feedback over this link (the runner then uses the commanded tilts)."""
        return None

    def close(self) -> None:
        """Nothing of its own to close (the autopilot's participant carries the writer)."""
