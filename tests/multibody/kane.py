"""Independent multibody model of the tilt-rotor quadcopter (Kane's method), lambdified.

The symbolic model is ``derive/plant.py`` (how every frame, body and load is
formed is written there): built with ``sympy.physics.mechanics`` only, sharing no
code with the controller's derivation, it cross-checks the equations of motion
(2)-(6) numerically here, and the simulator's plant is generated from it. This
module lambdifies it with NumPy (``cse=True``) and the rope force set to zero.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Callable

import numpy as np
import sympy as sp

# The symbolic model lives in derive/plant.py (the simulator's plant is generated
# from it); it imports nothing else of derive/, so it stays independent of the
# controller's derivation that this model cross-checks.
from derive.plant import CORNERS, D_SIGN, build_symbolic  # noqa: F401  (re-exported)


@dataclass(frozen=True)
class Model:
    """Lambdified Kane's equations ``M_k(q, prop, params) u' = F_k(q, u, prop, T, params)``."""

    _mass: Callable
    _forcing: Callable
    build_seconds: float
    drag_on: str

    @staticmethod
    def _param_vector(params: dict) -> np.ndarray:
        r_f = np.asarray(params["r_f"], dtype=float).reshape(3)
        I_f = np.asarray(params["I_f"], dtype=float).reshape(3, 3)
        if not np.allclose(I_f, I_f.T, rtol=1e-12, atol=1e-14 * max(1.0, np.abs(I_f).max())):
            raise ValueError("I_f must be symmetric")
        J = np.asarray(params["J"], dtype=float).reshape(3)
        return np.array([
            params["m_f"], *r_f,
            I_f[0, 0], I_f[1, 1], I_f[2, 2], I_f[0, 1], I_f[1, 2], I_f[0, 2],
            params["m_p"], *J,
            params["Lx"], params["Ly"], params["Lz"], params["k_T"], params["g"],
        ], dtype=float)

    def evaluate(self, params: dict, q, v, omega, prop, T):
        """Return ``(M_k (6,6), F_k (6,))`` at the given state.

        q: (6,) [x, y, z, phi, theta, psi]; v: (3,) inertial velocity of A (N axes);
        omega: (3,) body rates (B axes); prop: (6, 4) rows
        [alpha, alpha_dot, alpha_ddot, Omega, Omega_dot, Omega_ddot], column i =
        propeller i; T: (4,) thrusts.
        """
        p = self._param_vector(params)
        q = np.asarray(q, dtype=float).reshape(6)
        u = np.concatenate([np.asarray(v, float).reshape(3), np.asarray(omega, float).reshape(3)])
        prop = np.asarray(prop, dtype=float).reshape(6, 4)
        T = np.asarray(T, dtype=float).reshape(4)
        pr = prop.T.reshape(24)  # per propeller: alpha, ad, add, Om, Omd, Omdd
        M = np.asarray(self._mass(q, u, p, pr, T), dtype=float).reshape(6, 6)
        F = np.asarray(self._forcing(q, u, p, pr, T), dtype=float).reshape(6)
        return M, F


@functools.lru_cache(maxsize=None)
def build_model(drag_on: str = "frame") -> Model:
    """Form Kane's equations once and lambdify them (cached)."""
    import time

    t0 = time.perf_counter()
    s = build_symbolic(drag_on)
    args = [list(s["q"]), list(s["u"]), list(s["params"]), list(s["prop"]), list(s["T"])]
    no_rope = {x: 0 for x in (*s["F_ext"], *s["r_ext"])}   # the paper's vehicle has no external force
    mass = sp.lambdify(args, s["M"].xreplace(no_rope), modules="numpy", cse=True)
    forcing = sp.lambdify(args, s["F"].xreplace(no_rope), modules="numpy", cse=True)
    return Model(mass, forcing, time.perf_counter() - t0, drag_on)
