"""The offboard logic of PX4's commander, as the SITL vehicle's virtual PX4 runs it (docs/sitl-px4-dds.md).

Pure logic: no DDS, no clock. Every call takes ``t``, the vehicle's clock in s (PX4's boot
clock, hrt); the DDS side (runtime/sitl/px4_dds.py) feeds it the companion's messages as plain
values and publishes what it reports. What it models, each from PX4-Autopilot's sources
(v1.15 to v1.17; paths under src/modules/commander/):

- **The offboard signal** (HealthAndArmingChecks/checks/offboardCheck.cpp): offboard is
  available while the newest OffboardControlMode is younger than ``COM_OF_LOSS_T`` (default
  1.0 s, commander_params.c) and sets at least one of its control flags; ``position`` /
  ``velocity`` need a local position estimate. That is the whole check in the source: the docs'
  "proof of life at 2 Hz, for more than a second" is what a client has to stream, and the 1 s
  follows from COM_OF_LOSS_T, not from a separate timer.
- **Mode changes** (UserModeIntention.cpp, Commander.cpp handle_command): VehicleCommand
  DO_SET_MODE with MAV_MODE_FLAG_CUSTOM_MODE_ENABLED and main mode OFFBOARD is always ACCEPTED
  while disarmed (PX4 "always allows a mode change while disarmed"); while armed it is ACCEPTED
  only when offboard can run, else TEMPORARILY_REJECTED. Other modes are not modelled: the SITL
  answers UNSUPPORTED and counts them.
- **Arming** (Commander::arm, canArm): COMPONENT_ARM_DISARM with param1 = 1 is ACCEPTED when the
  current mode can run (offboard: the signal is there; Hold, PX4's mode at boot: a position
  estimate), else TEMPORARILY_REJECTED. A disarm is ACCEPTED when landed or forced (param2 =
  21196), else TEMPORARILY_REJECTED ("Disarming denied: not landed"). A param1 that is neither
  0 nor 1: UNSUPPORTED (PX4 logs "Unsupported ARM_DISARM param" and leaves the default result).
- **Commands for others** (handle_command's first check): a VehicleCommand whose
  target_system / target_component is neither this vehicle's nor 0 gets no ack at all.
- **Offboard loss** (failsafe/failsafe.cpp checkModeFallback, framework.cpp getSelectedAction):
  with the defaults COM_OBL_RC_ACT = 0 (Position mode) and no RC (manual control lost), PX4
  takes NAV_RCL_ACT's action (default 2, Return); Return needs a global position, which a mocap
  lab does not have, so it falls through to Land (needs the local position that the companion's
  vehicle_visual_odometry gives the estimator) or, without one, to Descend. The fallback is not
  delayed (allowUserTakeover Always) and clears when the signal comes back: PX4 then returns
  to offboard, its user-intended mode.
- **Actuators** (control_allocator with direct_actuator): ActuatorMotors reach the motors only
  while armed, in offboard, with the newest OffboardControlMode's direct_actuator set; PX4 holds
  the last values (ActuatorMotors has no timeout of its own: COM_OF_LOSS_T on the stream is the
  timeout). NaN is a disarmed motor (stopped: zero thrust); values are clipped to [0, 1]
  (non-reversible motors). Outside that the motors idle (zero thrust) here, except while PX4 flies
  the vehicle itself (``flies_itself``: armed in AUTO_LAND, DESCEND or AUTO_LOITER), where the
  virtual PX4 (runtime/sitl/px4_dds.py) runs its stand-in for PX4's multicopter controllers
  (runtime/sitl/px4_flight.py). **PX4's own controllers are modelled by the paper's PD baseline
  with the tilts locked at 0, on the plant's truth: the SITL shows that a failsafe landing is
  possible and what the companion sees; it does not predict how PX4's cascaded PID, tuned for
  this airframe, would fly it.** ActuatorServos (tilt servos on PX4's outputs) pass under the
  same conditions; a NaN servo, or one PX4 no longer passes on, keeps its last goal (the SITL's
  choice: PX4 would output its disarmed value or run its own allocation).
- **Auto-disarm after a landing** (Commander.cpp, COM_DISARM_LAND, default 2 s): the land
  detector's verdict (``on_land_detector``) held that long disarms; nav_state stays the mode
  PX4 landed in (VehicleStatus: ARMING_STATE_DISARMED, AUTO_LAND), the motors idle.

Not modelled: RC, the auto-disarm before takeoff (COM_DISARM_PRFLT), PX4's estimator (the
stand-in flies on the plant's truth), preflight checks other than the mode's.
"""
from __future__ import annotations

import collections
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..link.px4_msgs import (
    MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
    PX4_CUSTOM_MAIN_MODE_OFFBOARD,
    VehicleCommand,
    VehicleCommandAck,
    VehicleStatus,
)

#: PX4's default COM_OF_LOSS_T (s): the offboard signal is lost when OffboardControlMode is older
COM_OF_LOSS_T_S = 1.0
#: COMPONENT_ARM_DISARM's param2 that forces arming / disarming (Commander.cpp: checks skipped)
FORCE_MAGIC = 21196
#: s a vehicle_visual_odometry sample keeps PX4's local position valid in the SITL: EKF2's
#: default EKF2_NOAID_TOUT (5 s, the dead-reckoning limit without aiding) is the estimator's
#: own bound; the SITL uses COM_POS_FS_DELAY's default (1 s), after which commander flags the
#: local position invalid
POSITION_TIMEOUT_S = 1.0
#: the motors a quadrotor's ActuatorMotors drives (control[0:4])
N_MOTORS = 4

#: VehicleStatus as the companion's link sees it (runtime/link/dds.py's message_type: Any): its .msg
#: constants are set from one table on both releases' classes (px4_msgs.py), which mypy cannot follow
_VS: Any = VehicleStatus
_VC, _ACK = VehicleCommand, VehicleCommandAck
#: PX4's nav_state at boot: the user-intended mode starts as Hold (UserModeIntention.hpp)
BOOT_NAV_STATE = _VS.NAVIGATION_STATE_AUTO_LOITER
#: the modes PX4 flies itself, with its own multicopter controllers (the SITL's stand-in for them:
#: runtime/sitl/px4_flight.py); RTL is not among them here, it needs a global position
PX4_FLOWN_MODES = (_VS.NAVIGATION_STATE_AUTO_LAND, _VS.NAVIGATION_STATE_DESCEND, _VS.NAVIGATION_STATE_AUTO_LOITER)
#: of those, the ones that hold a position and need PX4's local position estimate (DESCEND: attitude only)
POSITION_MODES = (_VS.NAVIGATION_STATE_AUTO_LOITER, _VS.NAVIGATION_STATE_AUTO_LAND)
#: of those, the ones that descend until the land detector says landed
DESCENT_MODES = (_VS.NAVIGATION_STATE_AUTO_LAND, _VS.NAVIGATION_STATE_DESCEND)
#: PX4's default COM_DISARM_LAND (s): commander disarms this long after the land detector says landed
#: (commander_params.c; Commander.cpp's auto-disarm)
COM_DISARM_LAND_S = 2.0


@dataclass
class Ack:
    """A VehicleCommandAck's fields as commander's answer_command fills them."""
    command: int
    result: int
    target_system: int
    target_component: int
    t: float                            # s, the vehicle's clock when answered


class Commander:
    """PX4 commander's offboard state machine (module docstring); all times in s on the vehicle's clock.

    com_of_loss_t: COM_OF_LOSS_T (s). system_id / component_id: MAV_SYS_ID / MAV_COMP_ID (1, 1).
    """

    def __init__(self, com_of_loss_t: float = COM_OF_LOSS_T_S, system_id: int = 1, component_id: int = 1):
        if not (math.isfinite(com_of_loss_t) and com_of_loss_t > 0):
            raise ValueError(f"COM_OF_LOSS_T {com_of_loss_t!r}: must be a positive number of seconds")
        self.com_of_loss_t = float(com_of_loss_t)
        self.system_id, self.component_id = int(system_id), int(component_id)
        self.armed = False
        self.user_mode = BOOT_NAV_STATE          # the user-intended nav_state
        self.nav_state = BOOT_NAV_STATE          # what PX4 runs (the failsafe may override the intention)
        self.failsafe = False
        self.mode_t = 0.0                        # s, when nav_state last changed
        self._ocm: tuple[float, dict[str, bool]] | None = None   # (t received, flags dict) of the newest OffboardControlMode
        self._motors: np.ndarray | None = None   # (4,) the newest ActuatorMotors' control[0:4]
        self._output: np.ndarray | None = None   # (4,) what the motors run, None before the first acted-on command
        self._servos: np.ndarray | None = None   # (4,) the tilt servos' goals in [-1, 1], None before the first
        self._position_t = -math.inf             # s, the newest vehicle_visual_odometry sample
        self.visual_odometry = 0                 # samples received
        self._landed = True                      # the land detector's verdict, for a disarm (set_landed)
        self._landed_since: float | None = None  # s: PX4's land detector has said landed since (on_land_detector)
        self.events: list[dict] = []             # {"t", "event", ...}: arming and offboard transitions
        self.dropped: collections.Counter = collections.Counter()   # reason -> count

    # ------------------------------------------------------------------ inputs
    def on_offboard_control_mode(self, t: float, **flags: bool) -> None:
        """An OffboardControlMode received at t: its boolean flags (position, ..., direct_actuator)."""
        self._ocm = (float(t), {k: bool(v) for k, v in flags.items()})
        self.update(t)

    def on_actuator_motors(self, t: float, control: ArrayLike) -> None:
        """An ActuatorMotors received at t: control (>= 4,) normalized thrusts, NaN = disarmed."""
        self.update(t)
        reason = self._actuator_block(t)
        if reason:
            self.dropped[reason] += 1
            return
        self._motors = np.asarray(control, float)[:N_MOTORS].copy()

    def on_actuator_servos(self, t: float, control: ArrayLike) -> None:
        """An ActuatorServos received at t: control (>= 4,) normalized tilts in [-1, 1], NaN = disarmed.

        Acted on as ActuatorMotors are (armed, offboard, direct_actuator); a NaN servo keeps its last goal.
        """
        self.update(t)
        reason = self._actuator_block(t)
        if reason:
            self.dropped[reason.replace("motors", "servos")] += 1
            return
        n = np.asarray(control, float)[:N_MOTORS]
        last = np.zeros(N_MOTORS) if self._servos is None else self._servos
        self._servos = np.where(np.isfinite(n), np.clip(n, -1.0, 1.0), last)

    def servo_output(self) -> np.ndarray | None:
        """The tilt servos' normalized goals (4,) in [-1, 1] PX4 last passed on, or None before any."""
        return None if self._servos is None else self._servos.copy()

    def on_visual_odometry(self, t: float) -> None:
        """A VehicleOdometry on /fmu/in/vehicle_visual_odometry at t: PX4's estimator fuses it."""
        self.visual_odometry += 1
        self._position_t = float(t)
        self.update(t)

    def on_command(self, t: float, command: int, param1: float = 0.0, param2: float = 0.0,
                   target_system: int = 0, target_component: int = 0, source_system: int = 0,
                   source_component: int = 0) -> Ack | None:
        """A VehicleCommand at t; returns the Ack PX4 publishes, or None for a command addressed elsewhere."""
        if (target_system not in (self.system_id, 0)) or (target_component not in (self.component_id, 0)):
            self.dropped["command_not_for_us"] += 1
            return None
        self.update(t)
        if command == _VC.VEHICLE_CMD_COMPONENT_ARM_DISARM:
            result = self._arm_disarm(t, param1, param2)
        elif command == _VC.VEHICLE_CMD_DO_SET_MODE:
            result = self._set_mode(t, param1, param2)
        else:
            self.dropped["command_not_modelled"] += 1
            result = _ACK.VEHICLE_CMD_RESULT_UNSUPPORTED
        return Ack(int(command), int(result), int(source_system), int(source_component), float(t))

    # ------------------------------------------------------------------ the state
    def offboard_available(self, t: float) -> bool:
        """offboardCheck.cpp: the newest OffboardControlMode is recent and asks for something PX4 can give."""
        if self._ocm is None:
            return False
        t_rx, f = self._ocm
        recent = t < t_rx + self.com_of_loss_t
        wants = any(f.get(k, False) for k in ("position", "velocity", "acceleration", "attitude", "body_rate",
                                              "thrust_and_torque", "direct_actuator"))
        if (f.get("position") or f.get("velocity")) and not self.has_position(t):
            return False
        return recent and wants

    def has_position(self, t: float) -> bool:
        """Whether PX4's estimator has a local position (the companion's visual odometry is fresh)."""
        return t - self._position_t <= POSITION_TIMEOUT_S

    def can_run(self, t: float, nav_state: int) -> bool:
        """The mode requirements the SITL models (module docstring)."""
        if nav_state == _VS.NAVIGATION_STATE_OFFBOARD:
            return self.offboard_available(t)
        if nav_state in POSITION_MODES:
            return self.has_position(t)
        return nav_state == _VS.NAVIGATION_STATE_DESCEND      # attitude only; Return needs a global position

    def update(self, t: float) -> None:
        """Run commander's checks at t: the offboard-loss fallback and its clearing (module docstring)."""
        off = _VS.NAVIGATION_STATE_OFFBOARD
        if not self.armed or self.user_mode != off:
            self._set_nav(t, self.user_mode, False, "the user-intended mode (no failsafe while disarmed)")
        elif self.offboard_available(t):
            self._set_nav(t, off, False, "offboard signal regained, the fallback cleared")
        else:
            mode = self._loss_fallback(t)
            self._set_nav(t, mode, True, f"offboard signal lost: no OffboardControlMode for "
                                         f"{self.com_of_loss_t:g} s (COM_OF_LOSS_T); failsafe {_MODE_NAMES[mode]}")

    def flies_itself(self) -> bool:
        """Whether PX4 flies the vehicle with its own controllers now: armed in one of PX4_FLOWN_MODES."""
        return self.armed and self.nav_state in PX4_FLOWN_MODES

    def on_land_detector(self, t: float, landed: bool) -> None:
        """PX4's land detector's verdict at t (runtime/sitl/px4_flight.py); landed for COM_DISARM_LAND_S
        disarms (Commander.cpp's auto-disarm). The mode PX4 landed in stays: it becomes the user
        intention, so VehicleStatus reports DISARMED in AUTO_LAND, not a return to offboard."""
        self._landed_since = (t if self._landed_since is None else self._landed_since) if landed else None
        if not (self.armed and self._landed_since is not None and t - self._landed_since >= COM_DISARM_LAND_S):
            return
        self.armed = False
        self.user_mode = self.nav_state
        self._event(t, "disarmed", forced=False, why=f"auto-disarm: landed for {COM_DISARM_LAND_S:g} s "
                                                     f"(COM_DISARM_LAND) in {_MODE_NAMES[self.nav_state]}")
        self.update(t)

    def motor_output(self, t: float) -> np.ndarray | None:
        """The motors' normalized commands (4,) in [0, 1] at t, or None before PX4 first acted on ActuatorMotors."""
        self.update(t)
        if self._actuator_block(t) is None and self._motors is not None:
            n = np.nan_to_num(self._motors, nan=0.0)            # NaN: the disarmed value, motor stopped
            self._output = np.clip(n, 0.0, 1.0)
        elif self._output is not None:
            self._output = np.zeros(N_MOTORS)                    # disarmed, or PX4 flies (flies_itself): idle here
        return None if self._output is None else self._output.copy()

    # ------------------------------------------------------------------ internals
    def _actuator_block(self, t: float) -> str | None:
        """Why ActuatorMotors would not reach the motors at t (a dropped-counter key), or None."""
        if not self.armed:
            return "motors_not_armed"
        if self.nav_state != _VS.NAVIGATION_STATE_OFFBOARD:
            return "motors_not_offboard"
        if self._ocm is None or not self._ocm[1].get("direct_actuator", False):
            return "motors_not_direct_actuator"
        return None

    def _loss_fallback(self, t: float) -> int:
        """The nav_state PX4's defaults give on offboard loss without RC: Return -> Land -> Descend."""
        for mode in (_VS.NAVIGATION_STATE_AUTO_RTL, _VS.NAVIGATION_STATE_AUTO_LAND, _VS.NAVIGATION_STATE_DESCEND):
            if self.can_run(t, mode):
                return mode
        return _VS.NAVIGATION_STATE_TERMINATION

    def _arm_disarm(self, t, param1, param2) -> int:
        action = round(float(param1)) if math.isfinite(param1) else None
        forced = math.isfinite(param2) and round(float(param2)) == FORCE_MAGIC
        if action == _VC.ARMING_ACTION_ARM:
            if self.armed:
                return _ACK.VEHICLE_CMD_RESULT_ACCEPTED                   # TRANSITION_NOT_CHANGED
            if not self.can_run(t, self.nav_state):
                self._event(t, "arming denied", why=f"{_MODE_NAMES.get(self.nav_state, self.nav_state)} cannot run")
                return _ACK.VEHICLE_CMD_RESULT_TEMPORARILY_REJECTED
            self.armed = True
            self._event(t, "armed")
        elif action == _VC.ARMING_ACTION_DISARM:
            if not self.armed:
                return _ACK.VEHICLE_CMD_RESULT_ACCEPTED
            if not (forced or self._landed):
                self._event(t, "disarming denied", why="not landed")
                return _ACK.VEHICLE_CMD_RESULT_TEMPORARILY_REJECTED
            self.armed = False
            self._event(t, "disarmed", forced=forced)
        else:
            return _ACK.VEHICLE_CMD_RESULT_UNSUPPORTED
        self.update(t)
        return _ACK.VEHICLE_CMD_RESULT_ACCEPTED

    def _set_mode(self, t, param1, param2) -> int:
        base = int(param1) if math.isfinite(param1) else 0
        main = int(param2) if math.isfinite(param2) else -1
        if not (base & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED and main == PX4_CUSTOM_MAIN_MODE_OFFBOARD):
            self.dropped["mode_not_modelled"] += 1
            return _ACK.VEHICLE_CMD_RESULT_UNSUPPORTED
        if self.armed and not self.can_run(t, _VS.NAVIGATION_STATE_OFFBOARD):
            self._event(t, "offboard rejected", why="no offboard signal (OffboardControlMode) while armed")
            return _ACK.VEHICLE_CMD_RESULT_TEMPORARILY_REJECTED
        self.user_mode = _VS.NAVIGATION_STATE_OFFBOARD
        self._set_nav(t, self.user_mode, False, "DO_SET_MODE offboard accepted")
        self.update(t)
        return _ACK.VEHICLE_CMD_RESULT_ACCEPTED

    def set_landed(self, landed: bool) -> None:
        """The land detector's verdict (the SITL: held on the stand or resting after touchdown)."""
        self._landed = bool(landed)

    def _set_nav(self, t, mode, failsafe, why) -> None:
        """Switch nav_state; an offboard entry or exit is an event (with why, and whether armed)."""
        if mode == self.nav_state and failsafe == self.failsafe:
            return
        was, off = self.nav_state, _VS.NAVIGATION_STATE_OFFBOARD
        self.nav_state, self.failsafe, self.mode_t = mode, failsafe, float(t)
        if mode == off and was != off:
            self._event(t, "entered offboard", why=why, armed=self.armed)
        elif was == off and mode != off:
            self._event(t, "left offboard", why=why, nav_state=_MODE_NAMES.get(mode, mode), armed=self.armed)
        elif failsafe:
            self._event(t, "failsafe", why=why, nav_state=_MODE_NAMES.get(mode, mode))

    def _event(self, t, event, **facts) -> None:
        self.events.append({"t": float(t), "event": event, **facts})


#: the nav_state names of the modes above, for events and summaries
_MODE_NAMES = {getattr(_VS, k): k.removeprefix("NAVIGATION_STATE_") for k in dir(_VS)
               if k.startswith("NAVIGATION_STATE_")}


def mode_name(nav_state: int) -> str:
    """The name of a nav_state ("AUTO_LAND"), or its number as text for one VehicleStatus.msg does not name."""
    return _MODE_NAMES.get(nav_state, str(nav_state))
