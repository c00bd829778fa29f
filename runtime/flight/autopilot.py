"""The autopilot as the companion computer sees it: attitude and rates in, thrusts out.

``MavlinkAutopilot`` talks MAVLink 2 over a ``MavlinkLink``: it keeps the newest
ATTITUDE (converted to tiltmrac's frames by ``frames.attitude_from_mavlink``), the
last HEARTBEAT and the receive time of the last packet of any kind from the autopilot,
and sends the four thrusts as SET_ACTUATOR_CONTROL_TARGET, actuator
group 0, ``controls[0:4]`` = the normalized commands of ``ThrustMap`` and zeros after.

Which autopilot firmware acts on SET_ACTUATOR_CONTROL_TARGET (checked against the
firmware's sources, pull requests and maintainers' statements):

- PX4 up to v1.13 acts on it in offboard mode (mavlink_receiver publishes
  ``actuator_controls_<group>``; since 2021 it also marks the offboard mode as
  actuator control, without which v1.12-era builds ignored it). Group 0 is the
  attitude group (roll, pitch, yaw, thrust) that the multicopter mixer consumes, so
  driving four motors directly needs a mixer that passes controls 0..3 through to the
  motor outputs.
- PX4 v1.14 and later ignore it: the actuator_controls interface, and with it the
  handling of SET_ACTUATOR_CONTROL_TARGET, was removed with the move to dynamic
  control allocation. Direct motor and servo commands from a companion go through
  uXRCE-DDS (ROS 2): OffboardControlMode with direct_actuator, then ActuatorMotors /
  ActuatorServos.
- ArduPilot does not handle it (neither the common nor the Copter message handler has a
  case for it). A companion there uses SET_ATTITUDE_TARGET (Guided / Guided_NoGPS),
  RC_CHANNELS_OVERRIDE, MAV_CMD_DO_SET_SERVO, or a Lua script.

Liveness (docs/flying.md, Liveness): the autopilot is alive while any packet from its
(system, component) that the link accepted (CRC, signature when required) is recent:
``link_age(now)``. HEARTBEAT comes at 1 Hz, ATTITUDE at the loop's rate, so judging by
every accepted packet needs one of ~150 per second to get through instead of the one
heartbeat, which a flood that costs the link a share of its packets would otherwise
take (a 1.5 s timeout is missed by losing one heartbeat). A packet from another source,
or one the link rejected, never counts.

The SITL vehicle (``runtime/sitl/autopilot.py``) accepts it as PX4 v1.13 with a
pass-through mixer would. For PX4 1.15 to 1.17, ``[autopilot] link = "px4-dds"`` flies through
uXRCE-DDS instead (runtime/flight/px4_dds.py, docs/px4-dds.md).
"""
from __future__ import annotations

import collections
import math
import time
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from ..link.frames import attitude_from_mavlink
from ..link.mavlink_link import MavlinkLink, mavlink
from .thrust_map import ThrustMap

N_MOTORS = 4
REBOOT_BACKSTEP_MS = 1000      # time_boot_ms this far behind the newest: the autopilot restarted
#: s of the autopilot's own clock over which its attitude stream's period is averaged (``StreamPeriod``)
PERIOD_WINDOW_S = 0.5


@dataclass(frozen=True)
class AttitudeSample:
    """One ATTITUDE in tiltmrac's frames.

    t: receive time (s, the clock passed to update); euler: [phi, theta, psi] (rad,
    R = Rz(psi) Ry(theta) Rx(phi), inertial Z up); omega: body angular velocity in J
    (rad/s, x forward, z up); time_boot_ms: the autopilot's own stamp (ms since boot).
    """
    t: float
    euler: np.ndarray
    omega: np.ndarray
    time_boot_ms: int


class StreamPeriod:
    """The period (s) of a sample stream: the mean gap between its stamps over the last
    ``window_s`` of its own clock, i.e. the samples it delivers per second, however their gaps
    are spaced.

    Why a mean over a window and not each gap: a PX4 topic capped at 100 Hz on a 150 Hz source
    comes with gaps of 6.7 and 13.3 ms alternately; judged gap by gap (the long ones taken for
    lost samples) it looks like a 150 Hz stream, and a loop synchronized to it would start every
    other cycle late. A sample really lost lengthens the mean by one gap in the window (1 in 75 at
    150 Hz). A stamp that goes back (the autopilot restarted) starts the window again.
    """

    def __init__(self, window_s: float = PERIOD_WINDOW_S):
        self.window_s = float(window_s)
        self._stamps: collections.deque[float] = collections.deque()

    def note(self, stamp_s: float) -> None:
        """Take the stamp (s, the stream's own clock) of a new sample."""
        if self._stamps and stamp_s <= self._stamps[-1]:
            self._stamps.clear()
        self._stamps.append(float(stamp_s))
        while self._stamps[-1] - self._stamps[0] > self.window_s:
            self._stamps.popleft()

    @property
    def period_s(self) -> float | None:
        """The mean gap (s) over the window, or None before two samples."""
        n = len(self._stamps)
        return None if n < 2 else (self._stamps[-1] - self._stamps[0]) / (n - 1)


@runtime_checkable
class Autopilot(Protocol):
    """What the runner needs from an autopilot link."""

    def update(self, now: float) -> None:
        """Drain the link; now is the receive time (s) to stamp new samples with."""

    @property
    def attitude(self) -> AttitudeSample | None:
        """The newest attitude, or None before the first."""

    def heartbeat_age(self, now: float) -> float:
        """Seconds since the last HEARTBEAT (inf before the first)."""

    def link_age(self, now: float) -> float:
        """Seconds since the last accepted packet of any kind from the autopilot (inf before the first)."""

    def send_thrusts(self, T: ArrayLike) -> np.ndarray:
        """Command the four thrusts T (N); returns the normalized commands sent."""


class MavlinkAutopilot:
    """The autopilot over MAVLink 2 (see the module docstring).

    link: a MavlinkLink that accepts the autopilot's ids; thrust_map: the ThrustMap of the
    autopilot's convention; target_system / target_component: the autopilot's ids
    (messages from other accepted sources are ignored; commands are addressed to it).
    """

    def __init__(self, link: MavlinkLink, thrust_map: ThrustMap, target_system: int = 1,
                 target_component: int = 1):
        self.link = link
        self.thrust_map = thrust_map
        self.target = (int(target_system), int(target_component))
        self._attitude: AttitudeSample | None = None
        self.last_heartbeat: float | None = None     # s, receive time
        self.last_heard: float | None = None         # s, receive time of the last packet from the autopilot
        self.base_mode = 0                           # MAV_MODE_FLAG bits of the last HEARTBEAT
        self.custom_mode = 0
        self.system_status = 0                       # MAV_STATE
        self.ignored = 0                             # accepted by the link but not used here
        self._period = StreamPeriod()               # the ATTITUDE stream's, on the autopilot's clock
        self._t0 = time.monotonic()

    @property
    def attitude(self) -> AttitudeSample | None:
        """The newest ATTITUDE in tiltmrac's frames, or None before the first."""
        return self._attitude

    @property
    def attitude_period_s(self) -> float | None:
        """The ATTITUDE stream's period on the autopilot's clock (s, StreamPeriod), None before two."""
        return self._period.period_s

    @property
    def armed(self) -> bool:
        """The MAV_MODE_FLAG_SAFETY_ARMED bit of the last HEARTBEAT."""
        return bool(self.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)

    def heartbeat_age(self, now: float) -> float:
        """Seconds from the last HEARTBEAT to now (inf before the first)."""
        return math.inf if self.last_heartbeat is None else now - self.last_heartbeat

    def link_age(self, now: float) -> float:
        """Seconds from the last accepted packet of any kind from the autopilot to now (inf before the first)."""
        return math.inf if self.last_heard is None else now - self.last_heard

    def update(self, now: float) -> None:
        """Drain the link, keeping the newest ATTITUDE, the last HEARTBEAT and the last packet's time (now, s)."""
        for msg in self.link.poll():
            if (msg.get_srcSystem(), msg.get_srcComponent()) != self.target:
                self.ignored += 1
                continue
            self.last_heard = now
            kind = msg.get_type()
            if kind == "ATTITUDE":
                self._on_attitude(now, msg)
            elif kind == "HEARTBEAT":
                self._on_heartbeat(now, msg)
            else:
                self.ignored += 1

    def _on_attitude(self, now: float, msg) -> None:
        values = (msg.roll, msg.pitch, msg.yaw, msg.rollspeed, msg.pitchspeed, msg.yawspeed)
        if not all(math.isfinite(v) for v in values):
            self.ignored += 1
            return
        last = self._attitude
        newer = last is None or msg.time_boot_ms > last.time_boot_ms \
            or msg.time_boot_ms < last.time_boot_ms - REBOOT_BACKSTEP_MS
        if not newer:                                # reordered or duplicated datagram
            self.ignored += 1
            return
        euler, omega = attitude_from_mavlink(*values)
        self._period.note(1e-3 * msg.time_boot_ms)  # ms stamps: a 150 Hz stream's gaps are 6 or 7 ms
        self._attitude = AttitudeSample(now, euler, omega, int(msg.time_boot_ms))

    def wait_readable(self, timeout_s: float) -> bool:
        """Wait up to timeout_s (s) for a datagram from the link (the loop's sync, runner.py)."""
        return self.link.wait_readable(timeout_s)

    def _on_heartbeat(self, now: float, msg) -> None:
        self.last_heartbeat = now
        self.base_mode = int(msg.base_mode)
        self.custom_mode = int(msg.custom_mode)
        self.system_status = int(msg.system_status)

    def send_thrusts(self, T: ArrayLike) -> np.ndarray:
        """Send thrusts T (4,) N as SET_ACTUATOR_CONTROL_TARGET group 0; returns the normalized (4,) sent.

        A non-finite thrust raises ValueError before anything is sent.
        """
        T = np.asarray(T, float)
        if T.shape != (N_MOTORS,):
            raise ValueError(f"send_thrusts needs {N_MOTORS} thrusts, got shape {T.shape}")
        n = self.thrust_map.normalized(T)
        controls = [float(x) for x in n] + [0.0] * (8 - N_MOTORS)
        msg = self.link.mav.set_actuator_control_target_encode(
            self._time_usec(), 0, self.target[0], self.target[1], controls)
        self.link.send(msg)
        return n

    def send_heartbeat(self) -> None:
        """Send the companion's HEARTBEAT (MAV_TYPE_ONBOARD_CONTROLLER, not an autopilot)."""
        msg = self.link.mav.heartbeat_encode(mavlink.MAV_TYPE_ONBOARD_CONTROLLER, mavlink.MAV_AUTOPILOT_INVALID,
                                             0, 0, mavlink.MAV_STATE_ACTIVE)
        self.link.send(msg)

    def _time_usec(self) -> int:
        """Microseconds since this object was made (MAVLink's 'time since boot' form)."""
        return int((time.monotonic() - self._t0) * 1e6)
