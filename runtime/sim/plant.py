"""The perfect-model plant: the controller's own nominal model, integrated with RK4 at 1 kHz.

The vehicle is the one body about the reference point A of docs/conventions.md,
with the parameters the controller itself uses (tr_params of cpp/tr_controller.h:
m, r_C, I, the propeller inertia J, the geometry Lx, Ly, Lz, k, kT). Its equations
of motion (2), all through ``tiltmrac.kernels``:

    M(q) [v_dot; omega_dot] = f_dyn(q, qdot, r_C, I, m, g, prop, J) + G(q) Q A(alpha) T,
    q_dot = [v; Gamma(q) omega],

    M       mass_matrix(q, r_C, I, m)            (6, 6), (3)
    f_dyn   dynamics_forces(...)                 (6,) N and N m, (4)-(5)
    G       input_matrix(q)                      (6, 5), (6)
    Q       allocation_matrix(Lx, Ly, Lz, kT)    (5, 8), (29)
    A       tilt_matrix(alpha)                   (8, 4), (29): column i holds cos alpha_i
                                                 in row 2i and sin alpha_i in row 2i + 1
    Gamma   euler_rates_matrix(q)                (3, 3), (1)

State (SI units, radians):
    q      (6,)  position of A in the inertial frame I (m, Z up), roll, pitch, yaw (rad)
    v      (3,)  velocity of A, v_A^I, inertial components (m/s)
    omega  (3,)  body angular velocity, body frame J (rad/s)
    alpha  (4,)  tilt angles (rad), alpha_dot (4,) their rates (rad/s)
    Omega  (4,)  blade angles (rad, wrapped to [-pi, pi)), Omega_dot (4,) signed spin rates (rad/s)

Inputs, held constant over each call of ``step`` (zero-order hold, the controller
period): thrusts T (4,) in N, T_i >= 0, along the spin axes n_i; tilt commands
alpha_cmd (4,) in rad.

Actuators:
  * tilt servos are first-order lags alpha_dot = (alpha_cmd - alpha) / tau, solved
    exactly (alpha = alpha_cmd + (alpha_0 - alpha_cmd) exp(-s / tau) inside a hold);
    tau = 0 (the default) is ideal: the tilts jump to the command at the start of the
    hold and alpha_dot = alpha_ddot = 0.
  * the spin rates follow the thrusts instantly through (27), T = k Omega_dot^2, with
    the spin signs s = [-1, +1, -1, +1] (docs/conventions.md): Omega_dot_i =
    s_i sqrt(T_i / k), constant over a hold, so Omega_ddot = 0 inside a hold (the
    impulsive spin-up torque at a thrust change is not modelled); the blade angles
    integrate Omega_dot exactly.
  * the propeller state fed to dynamics_forces is the (6, 4) array with rows
    [alpha, alpha_dot, alpha_ddot, Omega, Omega_dot, Omega_ddot] at each RK4 stage time.

Integration: classic four-stage RK4 on [q, v, omega] with a fixed step of 1e-3 s;
a hold whose duration is not a multiple of the step ends with one shorter step
(so a hold of 1/150 s is six 1 ms steps and one of 0.667 ms). The blade and tilt
angles are exact functions of time inside a hold and need no integration.

Nothing here imports sympy or casadi.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from tiltmrac import kernels

from ..core.geometry import SPIN_SIGNS

#: Fixed RK4 step of the plant (s): 1 kHz.
STEP = 1e-3

_ROWS = 2 * np.arange(4)
_COLS = np.arange(4)


def tilt_matrix(alpha: ArrayLike) -> np.ndarray:
    """A(alpha) (8, 4) of (29): A[2i, i] = cos alpha_i, A[2i + 1, i] = sin alpha_i (0-based).

    alpha: (4,) tilt angles (rad). (Q A(alpha) T) is then u = [u5, u1, u2, u3, u4], the
    propellers' body-frame [F_x, F_z, M_x, M_y, M_z] about A (N, N m).
    """
    alpha = np.asarray(alpha, dtype=float)
    A = np.zeros((8, 4))
    A[_ROWS, _COLS] = np.cos(alpha)
    A[_ROWS + 1, _COLS] = np.sin(alpha)
    return A


def _vector(x, n, name):
    a = np.array(x, dtype=float).reshape(-1)
    if a.shape != (n,) or not np.all(np.isfinite(a)):
        raise ValueError(f"Plant: {name} must be {n} finite numbers, got {x!r}")
    return a


class Plant:
    """The controller's nominal model (2) integrated with RK4 at 1 kHz; see the module docstring.

    params: the dict of tr_params fields (runtime/params.py); the plant reads
        Lx, Ly, Lz (m), k (N s^2), kT (m), m (kg), g (m/s^2), r_C (3,) m, body frame,
        I (3, 3) kg m^2 about A (a row-major (9,) is accepted), J (3,) kg m^2.
    tilt_tau: tilt-servo time constant (s); None takes params.get("tilt_tau", 0.0);
        0 is an ideal servo.
    step_size: the RK4 step (s), default 1e-3.

    Usage: ``reset(q0, qdot0)``, then per controller period ``step(T, alpha, dt)`` and
    ``measure()``. ``t`` is the plant's time (s) since the reset.
    """

    def __init__(self, params: dict, tilt_tau: float | None = None, step_size: float = STEP):
        p = params
        self.m = float(p["m"])
        self.g = float(p["g"])
        self.k = float(p["k"])
        self.r_C = _vector(p["r_C"], 3, "r_C")
        self.I = np.array(p["I"], dtype=float).reshape(3, 3)
        self.J = _vector(p["J"], 3, "J")
        self.Lx, self.Ly, self.Lz, self.kT = (float(p[n]) for n in ("Lx", "Ly", "Lz", "kT"))
        self.Q = kernels.allocation_matrix(self.Lx, self.Ly, self.Lz, self.kT)   # (5, 8)
        tau = p.get("tilt_tau", 0.0) if tilt_tau is None else tilt_tau
        self.tilt_tau = float(tau)
        if not (self.tilt_tau >= 0.0 and np.isfinite(self.tilt_tau)):
            raise ValueError(f"Plant: tilt_tau must be >= 0, got {tau!r}")
        if not (self.k > 0.0 and self.m > 0.0):
            raise ValueError("Plant: k and m must be positive")
        self.step_size = float(step_size)
        self.reset(np.zeros(6))

    # ------------------------------------------------------------------ state
    def reset(self, q0: np.ndarray, qdot0: np.ndarray | None = None, alpha0: np.ndarray | None = None,
              T0: np.ndarray | None = None) -> None:
        """Start at pose q0 (6,) with rates qdot0 (6,) (m/s, Euler angle rates rad/s; default 0).

        alpha0 (4,): initial tilts (rad, default 0), at rest. T0 (4,): thrusts (N) that set
        the initial spin rates (default 0: propellers at rest). Blade angles start at 0.
        """
        q0 = _vector(q0, 6, "q0")
        qdot0 = np.zeros(6) if qdot0 is None else _vector(qdot0, 6, "qdot0")
        self.t = 0.0
        self.y = np.r_[q0, qdot0[:3], kernels.body_rates(q0, qdot0)]   # [q, v, omega] (12,)
        self.alpha = np.zeros(4) if alpha0 is None else _vector(alpha0, 4, "alpha0")
        self.alpha_dot = np.zeros(4)
        self.Omega = np.zeros(4)
        self.Omega_dot = self.spin_rates(np.zeros(4) if T0 is None else _vector(T0, 4, "T0"))

    @property
    def q(self) -> np.ndarray:
        """(6,) pose [x, y, z (m, inertial), phi, theta, psi (rad)]."""
        return self.y[:6].copy()

    @property
    def qdot(self) -> np.ndarray:
        """(6,) [v_A^I (m/s); Euler angle rates Gamma(q) omega (rad/s)]."""
        q = self.y[:6]
        return np.r_[self.y[6:9], kernels.euler_rates_matrix(q) @ self.y[9:12]]

    @property
    def omega(self) -> np.ndarray:
        """(3,) body angular velocity (rad/s, body frame J)."""
        return self.y[9:12].copy()

    def spin_rates(self, T: ArrayLike) -> np.ndarray:
        """Signed spin rates Omega_dot (4,) rad/s of thrusts T (4,) N by (27): T = k Omega_dot^2."""
        return SPIN_SIGNS * np.sqrt(np.maximum(T, 0.0) / self.k)

    def measure(self) -> dict:
        """The exact, noise-free measurement (the fields of tr_meas), copies.

        Returns dict(q (6,), qdot (6,), alpha (4,), alpha_dot (4,), Omega (4,), Omega_dot (4,)).
        """
        return dict(q=self.q, qdot=self.qdot, alpha=self.alpha.copy(), alpha_dot=self.alpha_dot.copy(),
                    Omega=self.Omega.copy(), Omega_dot=self.Omega_dot.copy())

    # --------------------------------------------------------------- dynamics
    def input_forces(self, T: np.ndarray, A: np.ndarray) -> np.ndarray:
        """Generalized input u = Q A T (5,) = body [F_x, F_z, M_x, M_y, M_z] (N, N m).

        T (4,) N, A (8, 4) the tilt matrix. (A subclass may override this, e.g. to spin
        the propellers without thrust in a momentum test.)
        """
        return self.Q @ (A @ T)

    def accelerations(self, y: np.ndarray, prop: np.ndarray, u: np.ndarray) -> np.ndarray:
        """d/dt [q, v, omega] (12,) at state y (12,), propeller state prop (6, 4), input u (5,)."""
        q, v, w = y[:6], y[6:9], y[9:12]
        qdot = np.empty(6)
        qdot[:3] = v
        qdot[3:] = kernels.euler_rates_matrix(q) @ w
        M = kernels.mass_matrix(q, self.r_C, self.I, self.m)
        f = kernels.dynamics_forces(q, qdot, self.r_C, self.I, self.m, self.g, prop, self.J)
        rhs = f + kernels.input_matrix(q) @ u
        out = np.empty(12)
        out[:6] = qdot
        out[6:] = np.linalg.solve(M, rhs)
        return out

    def _tilts(self, a0, cmd, s):
        """(alpha, alpha_dot, alpha_ddot) (4,) each, s seconds into a hold from a0 towards cmd."""
        if self.tilt_tau == 0.0:
            z = np.zeros(4)
            return cmd, z, z
        d = (a0 - cmd) * np.exp(-s / self.tilt_tau)
        return cmd + d, -d / self.tilt_tau, d / self.tilt_tau ** 2

    def step(self, T: np.ndarray, alpha: np.ndarray, duration: float) -> Plant:
        """Hold thrusts T (4,) N and tilt commands alpha (4,) rad for duration s; integrate.

        RK4 with the fixed step ``step_size`` (a shorter last step if duration is not a
        multiple of it). T_i must be >= 0 and finite. Returns self.
        """
        T = _vector(T, 4, "T")
        cmd = _vector(alpha, 4, "alpha")
        if np.any(T < 0.0):
            raise ValueError(f"Plant.step: thrusts must be >= 0, got {T}")
        duration = float(duration)
        if not duration >= 0.0:
            raise ValueError(f"Plant.step: duration must be >= 0, got {duration}")
        n_full = int(np.floor(duration / self.step_size + 1e-9))
        hs = [self.step_size] * n_full
        rest = duration - n_full * self.step_size
        if rest > 1e-12:
            hs.append(rest)

        spin = self.spin_rates(T)
        a0 = self.alpha.copy()
        prop = np.zeros((6, 4))
        prop[4] = spin                                  # Omega_ddot (row 5) stays 0 in the hold
        ideal = self.tilt_tau == 0.0
        if ideal:
            prop[0] = cmd                               # alpha_dot, alpha_ddot stay 0
            u_ideal = self.input_forces(T, tilt_matrix(cmd))
        Omega0 = self.Omega.copy()
        s = 0.0                                          # time into the hold

        def stage(y, s_):
            prop[3] = Omega0 + spin * s_
            if ideal:
                return self.accelerations(y, prop, u_ideal)
            prop[0], prop[1], prop[2] = self._tilts(a0, cmd, s_)
            return self.accelerations(y, prop, self.input_forces(T, tilt_matrix(prop[0])))

        y = self.y
        for h in hs:
            k1 = stage(y, s)
            k2 = stage(y + 0.5 * h * k1, s + 0.5 * h)
            k3 = stage(y + 0.5 * h * k2, s + 0.5 * h)
            k4 = stage(y + h * k3, s + h)
            y = y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            s += h
        self.y = y
        self.t += duration
        self.alpha, self.alpha_dot, _ = self._tilts(a0, cmd, duration)
        self.alpha = np.array(self.alpha, dtype=float)
        self.alpha_dot = np.array(self.alpha_dot, dtype=float)
        self.Omega = np.mod(Omega0 + spin * duration + np.pi, 2.0 * np.pi) - np.pi
        self.Omega_dot = spin
        return self
