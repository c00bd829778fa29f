"""The SITL vehicle's virtual ground station: motion capture out as MAVLink ODOMETRY.

Position goes in the local NED frame (``frame_id = MAV_FRAME_LOCAL_NED``), velocity in
the same frame (``child_frame_id = MAV_FRAME_LOCAL_NED``); a velocity the ground station
does not know goes as NaN. Covariances are unknown (NaN first elements), the estimator
type is MAV_ESTIMATOR_TYPE_MOCAP.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..link.frames import attitude_to_mavlink, ours_to_ned, quaternion_from_euler
from ..link.mavlink_link import MavlinkLink, mavlink

_NAN = float("nan")


class VirtualGroundStation:
    """The ground-station end of the motion-capture MavlinkLink."""

    def __init__(self, link: MavlinkLink):
        self.link = link
        self.sent = 0
        self.last_sent: float | None = None     # s, the clock passed to send

    def send(self, now: float, t_usec: int, position: ArrayLike, velocity: ArrayLike, euler: ArrayLike | None = None) -> None:
        """Send one sample: position (3,) m and velocity (3,) m/s (NaN if unknown) in tiltmrac's frame.

        t_usec: the capture time (us); euler (3,) rad in tiltmrac's convention, when the
        attitude is to be sent too (else the quaternion is NaN, i.e. unknown).
        """
        p = ours_to_ned(position)
        v = ours_to_ned(velocity)
        if not np.all(np.isfinite(p)):
            raise ValueError(f"non-finite position {position!r}")
        q = [_NAN, _NAN, _NAN, _NAN]
        if euler is not None:
            roll, pitch, yaw, *_ = attitude_to_mavlink(euler, np.zeros(3))
            q = [float(x) for x in quaternion_from_euler(roll, pitch, yaw)]
        cov = [_NAN] + [0.0] * 20
        msg = self.link.mav.odometry_encode(
            int(t_usec), mavlink.MAV_FRAME_LOCAL_NED, mavlink.MAV_FRAME_LOCAL_NED,
            float(p[0]), float(p[1]), float(p[2]), q, float(v[0]), float(v[1]), float(v[2]),
            _NAN, _NAN, _NAN, cov, list(cov), 0, mavlink.MAV_ESTIMATOR_TYPE_MOCAP, 0)
        self.link.send(msg)
        self.sent += 1
        self.last_sent = now
