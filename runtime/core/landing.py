"""When a vehicle counts as landed: the companion confirms a landing (runtime/flight/app.py) and the
SITL vehicle judges its touchdowns (runtime/sitl/app.py) by the same numbers (docs/flying.md).
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = ["LANDED_HEIGHT_M", "LANDED_TILT_RAD", "tilt_rad"]

#: A landing is confirmed when the measured position is within this height of failsafe.ground_z_m (m):
#: the motors stop there, and the drop that follows (<= sqrt(2 g h) = 2.4 m/s) is one a landing gear
#: takes (runtime/sitl/app.py judges touchdowns by the same numbers).
LANDED_HEIGHT_M = 0.3
#: ... and the body z axis within this angle of the vertical (rad; ``tilt_rad``).
LANDED_TILT_RAD = math.radians(30.0)


def tilt_rad(euler: Sequence[float] | np.ndarray) -> float:
    """The angle (rad, 0..pi) between the body z axis and the vertical for euler = [phi, theta, psi]
    (R = Rz Ry Rx: the body z axis has vertical component cos(phi) cos(theta)); any winding of the angles."""
    return math.acos(max(-1.0, min(1.0, math.cos(float(euler[0])) * math.cos(float(euler[1])))))
