"""PX4's own flight controllers, as the SITL vehicle's virtual PX4 stands them in (docs/sitl-px4-dds.md).

When PX4 leaves offboard for a mode it flies itself (AUTO_LAND, DESCEND, AUTO_LOITER: the
commander's ``PX4_FLOWN_MODES``), a real PX4 flies the vehicle with its cascaded multicopter
controllers. The SITL stands them in with the project's own controller kernel
(``tiltmrac.kernels.Controller``, the C the companion flies) under the paper's PD baseline: law
"pd" (tr_params law "none", no adaptation) with allocation "locked" (alpha = 0), the scenario's
own gains, a plain quadrotor PD controller that knows nothing of the tilts. The tilt servos stay
where the companion last put them (the plant's tilts follow the servos as before).

**PX4's own controllers are modelled by the paper's PD baseline with the tilts locked at 0, on
the plant's truth: the SITL shows that a failsafe landing is possible and what the companion
sees; it does not predict how PX4's cascaded PID, tuned for this airframe, would fly it.**
With scenarios/paper_cart.toml's vehicle this baseline does not even hover (decisions D-22, D-24:
the locked mode loses its attitude within a second), so the SITL's failsafe flights end in a
crash flown by PX4 (docs/sitl-px4-dds.md gives the numbers).

What each mode flies (the reference, inertial Z up; PX4's failsafe start is the engagement):

- AUTO_LAND (navigator's land, FlightTaskAuto): hold the horizontal position and heading of the
  engagement, descend at ``MPC_LAND_SPEED_M_S`` until the land detector says landed (the
  velocity setpoint is not floored at the ground: PX4 keeps descending until it is landed);
- AUTO_LOITER (hold): hold the engagement's position and heading;
- DESCEND (no position estimate: PX4 levels the vehicle and descends on its altitude alone):
  the reference follows the vehicle's own horizontal position and velocity (no horizontal
  hold: level attitude), and descends as AUTO_LAND does.

A mode that holds a position runs only while PX4's estimator has one (``has_position``);
without it the stand-in descends as in DESCEND (the commander's fallback picks DESCEND then).

The land detector (``LandDetector``, src/modules/land_detector/MulticopterLandDetector.cpp)
judges the plant's truth: within LANDED_HEIGHT_M of the ground (runtime/core/landing.py, the
project's landing height) with a vertical speed below LNDMC_Z_VEL_MAX for LNDMC_TRIG_TIME; the
commander disarms COM_DISARM_LAND later (runtime/sitl/px4_commander.py).

Nothing here imports sympy or casadi.
"""
from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from tiltmrac import kernels

from .. import params as _params
from ..core.geometry import SPIN_SIGNS
from ..core.landing import LANDED_HEIGHT_M
from .px4_commander import DESCENT_MODES, POSITION_MODES

#: PX4's default MPC_LAND_SPEED (m/s): the descent rate of AUTO_LAND below MPC_LAND_ALT2 (5 m),
#: src/modules/mc_pos_control/multicopter_autonomous_params.c (v1.15 to v1.17), flown by
#: src/modules/flight_mode_manager/tasks/Auto/FlightTaskAuto.cpp; the SITL's flights start lower
MPC_LAND_SPEED_M_S = 0.7
#: PX4's default LNDMC_TRIG_TIME (s): the multicopter land detector's three stages (ground contact,
#: maybe landed, landed) together, src/modules/land_detector/land_detector_params_mc.c
LNDMC_TRIG_TIME_S = 1.0
#: PX4's default LNDMC_Z_VEL_MAX (m/s): the vertical speed below which the vehicle may be landed
#: (same file; it must be below MPC_LAND_SPEED)
LNDMC_Z_VEL_MAX_M_S = 0.25
#: the scenario law and the allocation that stand PX4's controllers in (module docstring)
STAND_IN_LAW, STAND_IN_ALLOC = "pd", "locked"


def stand_in_params(scenario: Any) -> dict:
    """The tr_params of the stand-in: the scenario's controller under law "pd" with alloc "locked",
    validated again by runtime/params.py (its gains are the scenario's, untouched)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", _params.ParameterWarning)     # the paper's M: said once by the loader
        params = dict(scenario.controller_params(STAND_IN_LAW))
        params["alloc"] = STAND_IN_ALLOC
        return _params.validate(params, source=None)


class LandDetector:
    """PX4's multicopter land detector on the plant's truth (module docstring); times in s."""

    def __init__(self, ground_z: float, trig_time: float = LNDMC_TRIG_TIME_S,
                 z_vel_max: float = LNDMC_Z_VEL_MAX_M_S):
        self.ground_z, self.trig_time, self.z_vel_max = float(ground_z), float(trig_time), float(z_vel_max)
        self.since: float | None = None          # s: the conditions hold without a break since then

    def update(self, t: float, z: float, vz: float) -> bool:
        """Whether landed at t, for the height z (m, inertial Z up) and vertical speed vz (m/s)."""
        if z - self.ground_z <= LANDED_HEIGHT_M and abs(vz) <= self.z_vel_max:
            self.since = t if self.since is None else self.since
        else:
            self.since = None
        return self.since is not None and t - self.since >= self.trig_time


class Px4Flight:
    """The stand-in for PX4's multicopter controllers (module docstring).

    scenario: the Scenario the SITL flies (its controller gains, T_max of the motors, k).
    T_max: N at a normalized command of 1, the motors' (PX4's thrust curve, THR_MDL_FAC, set to
    the motor's quadratic curve T = T_max n^2, as the SitlVehicle realizes it).
    """

    def __init__(self, scenario: Any, T_max: float):
        self.params = stand_in_params(scenario)
        self.T_max = float(T_max)
        self.ctrl: Any = None                    # a kernels.Controller per engagement, None while not flying
        self.meas, self.ref = kernels.Measurement(), kernels.Reference()
        self.t0 = 0.0                            # s (PX4's clock): the engagement's start
        self.p0 = np.zeros(3)                    # m: the position at the engagement
        self.z_ref = 0.0                         # m: the reference height of the last step (a descent continues from it)
        self.psi0 = 0.0                          # rad: the heading held
        self.t_last = 0.0                        # s: the last step
        self.engagements: list[dict] = []        # {"t", "nav_state", "p0"}: each time PX4 took over
        self.steps = 0
        self.non_finite = 0                      # steps whose command was not finite (the motors idled)

    def release(self) -> None:
        """PX4 no longer flies the vehicle (offboard again, or disarmed): the next step engages anew."""
        self.ctrl = None

    def step(self, t: float, nav_state: int, has_position: bool, state: dict) -> np.ndarray:
        """The motors' normalized commands (4,) in [0, 1] at t (s, PX4's clock) for nav_state, from the
        plant's truth state (q (6,), u (6,) [v inertial; omega body], alpha, alpha_dot, T (4,))."""
        q, u = np.asarray(state["q"], float), np.asarray(state["u"], float)
        if self.ctrl is None:
            self._engage(t, nav_state, q)
        self._measure(q, u, state)
        self._reference(t, nav_state, has_position, q, u)
        self.t_last = t
        cmd = self.ctrl.step(max(t - self.t0, 1e-9 * (self.ctrl.steps + 1)), self.meas, self.ref)
        self.steps += 1
        T = np.array(cmd.T)
        if not np.all(np.isfinite(T)):
            self.non_finite += 1
            return np.zeros(4)                   # no NaN reaches a motor: the motors idle
        return np.sqrt(np.clip(T, 0.0, self.T_max) / self.T_max)

    def _engage(self, t, nav_state, q):
        self.ctrl = kernels.Controller(self.params)
        self.t0, self.p0, self.z_ref, self.psi0 = float(t), q[:3].copy(), float(q[2]), float(q[5])
        self.t_last = float(t)
        self.engagements.append({"t": float(t), "nav_state": int(nav_state), "p0": [float(x) for x in q[:3]]})

    def _measure(self, q, u, state):
        m = self.meas
        m.q[:] = q
        m.qdot[:] = np.r_[u[:3], kernels.euler_rates_matrix(q) @ u[3:6]]
        m.alpha[:], m.alpha_dot[:] = state["alpha"], state["alpha_dot"]
        m.Omega[:] = 0.0
        m.Omega_dot[:] = SPIN_SIGNS * np.sqrt(np.maximum(np.asarray(state["T"], float), 0.0) / self.params["k"])

    def _reference(self, t, nav_state, has_position, q, u):
        """The mode's reference (module docstring) into self.ref."""
        holds = has_position and nav_state in POSITION_MODES
        descends = nav_state in DESCENT_MODES or not has_position
        r, r_dot = (self.p0.copy(), np.zeros(3)) if holds else (q[:3].copy(), np.r_[u[:2], 0.0])
        if descends:
            self.z_ref -= MPC_LAND_SPEED_M_S * max(t - self.t_last, 0.0)
            r[2], r_dot[2] = self.z_ref, -MPC_LAND_SPEED_M_S
        else:
            r[2], self.z_ref = self.p0[2], float(self.p0[2])
        ref = self.ref
        ref.r[:], ref.r_dot[:], ref.r_ddot[:] = r, r_dot, 0.0
        ref.theta = ref.theta_dot = ref.theta_ddot = 0.0
        ref.psi, ref.psi_dot, ref.psi_ddot = self.psi0, 0.0, 0.0

    def summary(self) -> dict:
        """What the stand-in flew: its engagements (t: s on PX4's clock), steps, non-finite commands."""
        return {"law": STAND_IN_LAW, "alloc": STAND_IN_ALLOC, "engagements": self.engagements,
                "steps": self.steps, "non_finite": self.non_finite}

