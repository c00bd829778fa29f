"""Thrust (N) <-> the normalized actuator command in [0, 1] that goes to the autopilot.

A propeller's thrust follows ``T = T_max n^2`` in its normalized command n (the motor's
quadratic curve; ``.thrust(n)``, what a virtual motor realizes). The paper's Pixhawk
(Section VI) maps thrust to PWM *linearly*, assuming hover takes ``hover_fraction`` of
``T_max``; that map is the tangent of the quadratic curve at hover:

    n = s_h + (T - T_h) / (2 T_max s_h),   s_h = sqrt(hover_fraction),  T_h = hover_fraction T_max

(model ``"linear-at-hover"``, exact at hover, first order around it). Model
``"quadratic"`` inverts the curve exactly, ``n = sqrt(T / T_max)``. Both clip to [0, 1].
A non-finite thrust raises ValueError, so it never reaches the wire.
"""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

MODELS = ("linear-at-hover", "quadratic")


class ThrustMap:
    """Thrust <-> normalized command for propellers of T_max (N) at full command.

    T_max: thrust at n = 1 (N, > 0); hover_fraction: share of T_max that hover takes
    (0 < hover_fraction <= 1); model: "linear-at-hover" (the autopilot's convention)
    or "quadratic".
    """

    def __init__(self, T_max: float, hover_fraction: float = 0.5, model: str = "linear-at-hover"):
        if not (math.isfinite(T_max) and T_max > 0.0):
            raise ValueError(f"T_max must be a positive finite thrust in N, got {T_max!r}")
        if not (math.isfinite(hover_fraction) and 0.0 < hover_fraction <= 1.0):
            raise ValueError(f"hover_fraction must be in (0, 1], got {hover_fraction!r}")
        if model not in MODELS:
            raise ValueError(f"model must be one of {MODELS}, got {model!r}")
        self.T_max = float(T_max)
        self.hover_fraction = float(hover_fraction)
        self.model = model
        self.s_hover = math.sqrt(self.hover_fraction)         # n at hover
        self.T_hover = self.hover_fraction * self.T_max       # N

    def normalized(self, T: ArrayLike) -> np.ndarray:
        """Thrust(s) T (N, any shape) -> normalized command(s) in [0, 1], same shape."""
        T = _finite(T, "thrust")
        if self.model == "quadratic":
            n = np.sqrt(np.maximum(T, 0.0) / self.T_max)
        else:
            n = self.s_hover + (T - self.T_hover) / (2.0 * self.T_max * self.s_hover)
        return np.clip(n, 0.0, 1.0)

    def thrust(self, n: float | np.ndarray) -> np.ndarray:
        """Normalized command(s) n (clipped to [0, 1]) -> the thrust the motor realizes, T_max n^2 (N)."""
        c = np.clip(_finite(n, "normalized command"), 0.0, 1.0)
        return self.T_max * c * c

    def __repr__(self) -> str:
        return f"ThrustMap(T_max={self.T_max}, hover_fraction={self.hover_fraction}, model={self.model!r})"


def _finite(x, what: str) -> np.ndarray:
    """x as a float array, or ValueError if any element is NaN or infinite."""
    a = np.asarray(x, dtype=float)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"non-finite {what}: {a!r}")
    return a
