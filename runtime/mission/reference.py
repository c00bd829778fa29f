"""Smooth reference trajectories for the control step (tr_ref of cpp/tr_controller.h).

The paper's flight-test mission (Section VI-A), as a reference the controller can
differentiate: hover for t in [0, 7] s, travel 2 m toward -X during [7, 15] s,
hover during [15, 22] s, travel 1 m toward +X during [22, 26] s, hover during
[26, 30] s; altitude 1 m, pitch 0 and yaw constant throughout. The paper gives
only the waypoints; tiltmrac joins them with quintic minimum-jerk segments

    s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5,  tau = (t - t0) / (t1 - t0) in [0, 1],

whose velocity and acceleration vanish at both ends, so r_ref, r_ref_dot and
r_ref_ddot are continuous (the jerk jumps at the segment ends). Peak speed
1.875 d / (t1 - t0) and peak acceleration 5.774 d / (t1 - t0)^2: 0.47 m/s and
0.18 m/s^2 on the 2 m leg, 0.47 m/s and 0.36 m/s^2 on the 1 m leg.

Frames and units: inertial frame I (Z up, docs/conventions.md), position of the
reference point A in m, velocities m/s, accelerations m/s^2, angles rad.
"""
from __future__ import annotations

import bisect

import numpy as np
from numpy.typing import ArrayLike

#: Start position of A (m, inertial): hover at 1 m above the origin.
PAPER_X0 = (0.0, 0.0, 1.0)

#: (time (s), displacement from the start (m, inertial)) waypoints of Section VI-A.
PAPER_WAYPOINTS = (
    (0.0, (0.0, 0.0, 0.0)),
    (7.0, (0.0, 0.0, 0.0)),
    (15.0, (-2.0, 0.0, 0.0)),
    (22.0, (-2.0, 0.0, 0.0)),
    (26.0, (-1.0, 0.0, 0.0)),
    (30.0, (-1.0, 0.0, 0.0)),
)

#: Mission length (s).
PAPER_DURATION = 30.0

#: The hover phases (start, end) in s; the reference is at rest in each.
PAPER_HOVERS = ((0.0, 7.0), (15.0, 22.0), (26.0, 30.0))


def minimum_jerk(tau: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Quintic minimum-jerk blend and its first two derivatives with respect to tau.

    tau: array-like, clipped to [0, 1]. Returns (s, ds/dtau, d2s/dtau2), each of
    tau's shape: s goes 0 -> 1 with zero first and second derivatives at both ends.
    """
    return _blend(np.clip(np.asarray(tau, dtype=float), 0.0, 1.0))


def _blend(x):
    """The quintic blend at x in [0, 1] (a float or an array, by arithmetic alone so that both
    take the same operations): (s, ds/dx, d2s/dx2)."""
    s = x ** 3 * (10.0 + x * (-15.0 + 6.0 * x))
    ds = 30.0 * x ** 2 * (1.0 - x) ** 2
    dds = 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x)
    return s, ds, dds


def waypoint_trajectory(t: ArrayLike, times: ArrayLike, points: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position, velocity, acceleration through waypoints joined by minimum-jerk segments.

    t: scalar or array (N,) of times (s). times: (K,) strictly increasing (s).
    points: (K, 3) positions (m). Before times[0] the trajectory rests at points[0],
    after times[-1] at points[-1]. Returns (r, r_dot, r_ddot): each (3,) for a scalar
    t, (N, 3) for an array t (m, m/s, m/s^2).
    """
    times = np.asarray(times, dtype=float)
    points = np.asarray(points, dtype=float)
    if times.ndim != 1 or points.shape != (times.size, 3) or np.any(np.diff(times) <= 0):
        raise ValueError("waypoint_trajectory(): times must be (K,) increasing and points (K, 3)")
    scalar = np.ndim(t) == 0
    tt = np.atleast_1d(np.asarray(t, dtype=float))
    # segment j joins waypoint j to j + 1
    j = np.clip(np.searchsorted(times, tt, side="right") - 1, 0, times.size - 2)
    t0, t1 = times[j], times[j + 1]
    dur = t1 - t0
    s, ds, dds = minimum_jerk((tt - t0) / dur)
    d = points[j + 1] - points[j]                          # (N, 3)
    r = points[j] + s[:, None] * d
    r_dot = (ds / dur)[:, None] * d
    r_ddot = (dds / dur ** 2)[:, None] * d
    if scalar:
        return r[0], r_dot[0], r_ddot[0]
    return r, r_dot, r_ddot


def paper_mission(t: ArrayLike, x0: ArrayLike = PAPER_X0, psi: float = 0.0) -> dict:
    """The reference of the paper's flight tests (Section VI-A) at time t.

    t: scalar time (s), or an array (N,) of times. x0: start position of A (3,), m,
    inertial (default [0, 0, 1]: altitude 1 m). psi: the constant yaw reference (rad).

    Returns a dict with the fields of tr_ref (cpp/tr_controller.h):
      r, r_dot, r_ddot: (3,) for a scalar t, (N, 3) for an array t (m, m/s, m/s^2,
        inertial frame, Z up);
      theta, theta_dot, theta_ddot: pitch reference 0 and its rates (float, or (N,));
      psi, psi_dot, psi_ddot: yaw reference `psi` and zero rates (float, or (N,)).
    Only x moves: -2 m over [7, 15] s, +1 m over [22, 26] s; y and z stay at x0.
    """
    times = [w[0] for w in PAPER_WAYPOINTS]
    points = np.asarray([w[1] for w in PAPER_WAYPOINTS]) + np.asarray(x0, dtype=float)
    r, r_dot, r_ddot = waypoint_trajectory(t, times, points)
    shape = np.shape(t)

    def const(value):
        return float(value) if shape == () else np.full(shape, float(value))

    return dict(r=r, r_dot=r_dot, r_ddot=r_ddot,
                theta=const(0.0), theta_dot=const(0.0), theta_ddot=const(0.0),
                psi=const(psi), psi_dot=const(0.0), psi_ddot=const(0.0))


def waypoint_profile(t: ArrayLike, times: ArrayLike, values: ArrayLike) -> tuple:
    """A scalar (an angle, say) through waypoints joined by minimum-jerk segments.

    t: scalar or array (N,) of times (s). times: (K,) strictly increasing (s).
    values: (K,) waypoint values (any unit u). The same quintic segments as
    ``waypoint_trajectory`` (which this calls with the values as its x component,
    the blend being component-wise), at rest before times[0] and after times[-1].
    Returns (v, v_dot, v_ddot) in u, u/s, u/s^2: floats for a scalar t, (N,) arrays
    for an array t.
    """
    values = np.asarray(values, dtype=float)
    if values.ndim != 1:
        raise ValueError("waypoint_profile(): values must be (K,)")
    points = np.zeros((values.size, 3))
    points[:, 0] = values
    out = waypoint_trajectory(t, times, points)
    if np.ndim(t) == 0:
        return tuple(float(x[0]) for x in out)
    return tuple(np.ascontiguousarray(x[:, 0]) for x in out)


class WaypointReference:
    """The reference through waypoints at one scalar time, for the flight loop.

    The same minimum-jerk segments as ``waypoint_trajectory`` and ``waypoint_profile``, by the
    same formulas (``_blend``) in the same order, but on Python floats, with the segment found by
    bisection: 13 us a call (``Scenario.reference_at``) where the array functions took 0.44 ms on a
    scalar t (NumPy's per-call overhead: a third of the flight loop's compute at 150 Hz, before). The
    values agree to the last bit or two (NumPy's vectorized ``x ** 3`` and libm's ``pow`` round
    differently in about 5 % of cases); tests/test_reference_scalar.py checks it.

    times: (K,) strictly increasing (s). values: (K, n) waypoint values, one column per
    component (e.g. r_x, r_y, r_z, theta, psi). ``at(t)`` returns three lists of n floats: the
    values, their first and second time derivatives (u, u/s, u/s^2).
    """

    def __init__(self, times: ArrayLike, values: ArrayLike):
        times = np.asarray(times, dtype=float)
        values = np.asarray(values, dtype=float)
        if times.ndim != 1 or times.size < 2 or values.ndim != 2 or values.shape[0] != times.size \
                or np.any(np.diff(times) <= 0):
            raise ValueError("WaypointReference(): times must be (K,) increasing, K >= 2, and values (K, n)")
        self.times = times.tolist()
        self.values = values.tolist()
        self.deltas = (values[1:] - values[:-1]).tolist()      # the same subtraction as waypoint_trajectory

    def at(self, t: float) -> tuple[list[float], list[float], list[float]]:
        """(v, v_dot, v_ddot) at time t (s): lists of n floats."""
        times = self.times
        j = min(max(bisect.bisect_right(times, t) - 1, 0), len(times) - 2)
        t0, dur = times[j], times[j + 1] - times[j]
        s, ds, dds = _blend(min(max((t - t0) / dur, 0.0), 1.0))
        v_dot, v_ddot = ds / dur, dds / dur ** 2
        p, d = self.values[j], self.deltas[j]
        return ([p[i] + s * d[i] for i in range(len(d))], [v_dot * x for x in d], [v_ddot * x for x in d])
