"""A waypoint follower for the survey drives (written by the kit; the path follower of the
planning step, regulated pure pursuit on a planned path, will replace it).

Go to each waypoint in turn from the pose the robot *believes* it has: turn on the spot while
the waypoint lies more than :attr:`WaypointFollower.turn_in_place` off the heading, else drive
at the cruise speed, slowing near the last waypoint, steering with a turn rate proportional to
the heading error.

>>> f = WaypointFollower([[1.0, 0.0]])
>>> v, w = f.command([0.0, 0.0, 0.0])
>>> round(v, 2), round(w, 2)
(0.4, 0.0)
>>> f.command([1.0, 0.0, 0.0]), f.done
((0.0, 0.0), True)
"""

from __future__ import annotations

import numpy as np

from labkit.errors import ShapeError
from labkit.kinematics.rotations import wrap_angle

__all__ = ["WaypointFollower"]


class WaypointFollower:
    """Follow ``waypoints`` ``(K, 2)`` in order; :meth:`command` gives ``(v, w)`` per tick.

    Parameters
    ----------
    waypoints : array_like, (K, 2)
    cruise : float
        Forward speed (m/s).
    tolerance : float
        A waypoint is reached within this distance (m).
    gain : float
        Turn rate per radian of heading error (1/s).
    turn_in_place : float
        Heading error (rad) above which the base turns on the spot.
    w_max : float
        Largest turn rate asked for (rad/s).
    """

    def __init__(
        self, waypoints, cruise=0.4, tolerance=0.05, gain=2.0, turn_in_place=0.35, w_max=0.8
    ):
        wp = np.asarray(waypoints, dtype=np.float64)
        if wp.ndim != 2 or wp.shape[1] != 2 or not len(wp):
            raise ShapeError(f"expected waypoints of shape (K, 2), got {wp.shape}")
        self.waypoints = wp
        self.cruise, self.tolerance, self.gain = float(cruise), float(tolerance), float(gain)
        self.turn_in_place, self.w_max = float(turn_in_place), float(w_max)
        self.index = 0

    @property
    def done(self) -> bool:
        return self.index >= len(self.waypoints)

    def command(self, pose) -> tuple[float, float]:
        """The twist ``(v, w)`` towards the current waypoint from the believed ``pose``."""
        x, y, th = (float(v) for v in pose)
        while not self.done:
            d = self.waypoints[self.index] - (x, y)
            dist = float(np.hypot(*d))
            if dist > self.tolerance:
                break
            self.index += 1
        if self.done:
            return 0.0, 0.0
        err = float(wrap_angle(np.arctan2(d[1], d[0]) - th))
        w = float(np.clip(self.gain * err, -self.w_max, self.w_max))
        if abs(err) > self.turn_in_place:
            return 0.0, w
        v = self.cruise
        if self.index == len(self.waypoints) - 1:
            v = min(v, 0.2 + 1.0 * dist)
        return v * float(np.cos(err)), w
