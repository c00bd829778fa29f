"""Motion capture in: ODOMETRY from the ground station, converted to tiltmrac's frames.

The ground station sends ODOMETRY with ``frame_id = MAV_FRAME_LOCAL_NED`` (position of
the reference point in the local NED frame, m). Its velocity is in ``child_frame_id``:
``MAV_FRAME_LOCAL_NED`` (inertial, taken as is) or ``MAV_FRAME_BODY_FRD`` (rotated to
NED with the message's quaternion, when that is finite). A velocity that carries NaN,
or that cannot be rotated, becomes NaN (the runner then differences positions).
"""
from __future__ import annotations

import collections
import math
from dataclasses import dataclass

import numpy as np

from ..link.frames import ned_to_ours, rotation_from_quaternion
from ..link.mavlink_link import MavlinkLink, mavlink


@dataclass(frozen=True)
class MocapSample:
    """One motion-capture sample in tiltmrac's inertial frame (Z up).

    t_recv: receive time (s, the clock passed to update); t_usec: the ground station's
    stamp (us); position (3,) m; velocity (3,) m/s, or all NaN when not measured.
    """
    t_recv: float
    t_usec: int
    position: np.ndarray
    velocity: np.ndarray


class MocapReceiver:
    """The newest ODOMETRY sample of a MavlinkLink (ids filtered by the link's ``allowed``)."""

    def __init__(self, link: MavlinkLink):
        self.link = link
        self._latest: MocapSample | None = None
        self.samples = 0
        self.dropped: collections.Counter = collections.Counter()   # reason -> count

    @property
    def latest(self) -> MocapSample | None:
        """The newest sample (by the ground station's stamp), or None before the first."""
        return self._latest

    def update(self, now: float) -> int:
        """Drain the link (receive time now, s); returns the number of new samples kept."""
        kept = 0
        for msg in self.link.poll():
            if msg.get_type() != "ODOMETRY":
                continue
            sample = self._sample(now, msg)
            if sample is not None:
                self._latest = sample
                kept += 1
        self.samples += kept
        return kept

    def _sample(self, now: float, msg) -> MocapSample | None:
        if msg.frame_id != mavlink.MAV_FRAME_LOCAL_NED:
            self.dropped["frame"] += 1
            return None
        p = np.array([msg.x, msg.y, msg.z], float)
        if not np.all(np.isfinite(p)):
            self.dropped["non_finite_position"] += 1
            return None
        if self._latest is not None and msg.time_usec <= self._latest.t_usec:
            self.dropped["not_newer"] += 1             # reordered or duplicated datagram
            return None
        return MocapSample(now, int(msg.time_usec), ned_to_ours(p), ned_to_ours(_velocity_ned(msg)))


def _velocity_ned(msg) -> np.ndarray:
    """The ODOMETRY velocity in NED (m/s), or NaN (3,) when absent or not convertible."""
    v = np.array([msg.vx, msg.vy, msg.vz], float)
    if not np.all(np.isfinite(v)):
        return np.full(3, np.nan)
    if msg.child_frame_id == mavlink.MAV_FRAME_LOCAL_NED:
        return v
    q = np.array(msg.q, float)
    if msg.child_frame_id == mavlink.MAV_FRAME_BODY_FRD and np.all(np.isfinite(q)) \
            and math.isclose(np.linalg.norm(q), 1.0, abs_tol=1e-3):
        return rotation_from_quaternion(q) @ v
    return np.full(3, np.nan)
