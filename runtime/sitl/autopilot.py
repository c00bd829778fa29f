"""The SITL vehicle's virtual autopilot: the autopilot's side of the MAVLink link.

It sends what a Pixhawk sends the companion computer (ATTITUDE at the caller's rate,
HEARTBEAT at 1 Hz) and takes SET_ACTUATOR_CONTROL_TARGET as PX4 v1.13 with a
pass-through mixer would: actuator group 0, ``controls[0:4]`` the four motors'
normalized commands. Commands are accepted only from the companion's (system,
component) and only when addressed to this autopilot.
"""
from __future__ import annotations

import collections
import math

import numpy as np
from numpy.typing import ArrayLike

from ..link.frames import attitude_to_mavlink
from ..link.mavlink_link import MavlinkLink, mavlink

HEARTBEAT_PERIOD_S = 1.0
N_MOTORS = 4


class VirtualAutopilot:
    """The autopilot end of a MavlinkLink (this link's source ids are the autopilot's).

    companion: the (system, component) whose commands are accepted, the companion
    computer's (docs/flying.md: 245, 191).
    """

    def __init__(self, link: MavlinkLink, companion: tuple = (245, 191)):
        self.link = link
        self.companion = (int(companion[0]), int(companion[1]))
        self.own = (link.mav.srcSystem, link.mav.srcComponent)
        self.armed = False                     # reported in HEARTBEAT's base_mode
        self._t_boot: float | None = None       # the first send's time (s): time_boot_ms counts from it
        self._next_heartbeat = -math.inf        # s; _boot sets it to that first time
        self._controls: np.ndarray | None = None
        self._controls_t = -math.inf
        self.last_companion_heartbeat: float | None = None
        self.dropped: collections.Counter = collections.Counter()   # reason -> count

    # ------------------------------------------------------------------ autopilot -> companion
    def send_state(self, now: float, euler: ArrayLike, omega: ArrayLike) -> None:
        """Send ATTITUDE of tiltmrac's euler (3,) rad and omega (3,) rad/s; a HEARTBEAT when one is due."""
        self._boot(now)
        roll, pitch, yaw, p, q, r = attitude_to_mavlink(euler, omega)
        msg = self.link.mav.attitude_encode(self._time_boot_ms(now), roll, pitch, yaw, p, q, r)
        self.link.send(msg)
        self.heartbeat(now)

    def heartbeat(self, now: float) -> bool:
        """Send HEARTBEAT if 1 s has passed since the last (now in s); True when sent."""
        self._boot(now)
        if now < self._next_heartbeat:
            return False
        base_mode = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (mavlink.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0)
        status = mavlink.MAV_STATE_ACTIVE if self.armed else mavlink.MAV_STATE_STANDBY
        self.link.send(self.link.mav.heartbeat_encode(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_GENERIC,
                                                      base_mode, 0, status))
        self._next_heartbeat = now + HEARTBEAT_PERIOD_S
        return True

    def _boot(self, now: float) -> None:
        if self._t_boot is None:
            self._t_boot, self._next_heartbeat = now, now

    def _time_boot_ms(self, now: float) -> int:
        t_boot = now if self._t_boot is None else self._t_boot
        return int((now - t_boot) * 1000.0) & 0xFFFFFFFF

    # ------------------------------------------------------------------ companion -> autopilot
    def latest_controls(self, now: float) -> tuple[np.ndarray | None, float]:
        """Drain the link; (normalized (4,) in [0, 1] of the last accepted command, its age in s) or (None, inf)."""
        for msg in self.link.poll():
            self._on_message(now, msg)
        if self._controls is None:
            return None, math.inf
        return self._controls.copy(), now - self._controls_t

    def companion_heartbeat_age(self, now: float) -> float:
        """Seconds since the companion's last HEARTBEAT (inf before the first)."""
        return math.inf if self.last_companion_heartbeat is None else now - self.last_companion_heartbeat

    def _on_message(self, now: float, msg) -> None:
        if (msg.get_srcSystem(), msg.get_srcComponent()) != self.companion:
            self.dropped["not_companion"] += 1
            return
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            self.last_companion_heartbeat = now
        elif kind == "SET_ACTUATOR_CONTROL_TARGET":
            self._on_controls(now, msg)

    def _on_controls(self, now: float, msg) -> None:
        if msg.target_system != self.own[0] or msg.target_component not in (self.own[1], 0):
            self.dropped["not_for_us"] += 1
            return
        if msg.group_mlx != 0:
            self.dropped["group"] += 1
            return
        n = np.array(msg.controls[:N_MOTORS], float)
        if not np.all(np.isfinite(n)):
            self.dropped["non_finite"] += 1
            return
        self._controls, self._controls_t = np.clip(n, 0.0, 1.0), now
