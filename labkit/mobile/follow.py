r"""Regulated pure pursuit: follow a planned path and stop at its end within the picking's
tolerance (written by the kit to teach it, after Nav2's ``RegulatedPurePursuitController``).

**Pure pursuit.** Each tick, take the *carrot*: the point where the path leaves the circle of
radius :math:`L` (the lookahead) about the base. In the base frame (x forward, y left) it lies at
:math:`(x_c, y_c)`, and the arc from the base through it, tangent to the heading, has the
curvature

.. math::

    \kappa = \frac{2\, y_c}{L^2}, \qquad \omega = \kappa\, v

(positive to the left: a carrot on the left turns the base counter-clockwise; the classic
mistake is the wrong sign, or :math:`L` measured along the path rather than as the straight
distance). On a circle of radius :math:`R`, :math:`y_c = L^2 / (2R)` and :math:`\kappa = 1/R`.

**Regulation** (Macenski et al. 2023). The speed is the cruise speed scaled down

- on tight curves: by :math:`r_\text{min} / r` when the radius :math:`r = 1/|\kappa|` is below
  ``regulated_min_radius``;
- near obstacles: by ``cost_gain`` :math:`\cdot d / d_\text{scale}` when the costmap's distance
  :math:`d` to the nearest obstacle is below :math:`d_\text{scale}` = ``cost_scaling_dist``;
- near the goal: by :math:`s / s_\text{approach}` over the last ``approach_dist`` of the path,
  never below ``min_approach_speed``, and never above :math:`\sqrt{2 a s}`, what braking at
  the datasheet's acceleration allows in the remaining :math:`s`;

then limited to the base's speed and acceleration (:class:`~labkit.mobile.odometry.DiffDriveSpec`).
Within the lookahead of the goal the carrot lies on the last segment extended beyond the goal
(Nav2's ``interpolate_curvature_after_goal``), so a short last drive does not swing the base.
At the start, and at the goal once within ``xy_tolerance``, the base rotates in place to the
path's heading and then to the stop's heading, until within ``yaw_tolerance``: a picking stop
needs about 2 cm and 2 degrees.

References
----------
Coulter, *Implementation of the pure pursuit path tracking algorithm*, CMU-RI-TR-92-01 (1992).
Macenski, Singh, Martin & Gines, *Regulated pure pursuit for robot path tracking*, Autonomous
Robots 47 (2023). Nav2, *Regulated Pure Pursuit* parameters:
https://docs.nav2.org/configuration/packages/configuring-regulated-pp.html

>>> import numpy as np
>>> f = RegulatedPurePursuit(np.array([[0.0, 0.0], [1.0, 0.0]]))
>>> float(f.curvature_to([0.6, 0.2]))  # 2 y / L^2 with L^2 = 0.4
1.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from labkit.errors import ConfigurationError, ShapeError
from labkit.kinematics.rotations import wrap_angle
from labkit.mobile.costmap import Costmap
from labkit.mobile.odometry import DEFAULT_BASE, DiffDriveSpec

__all__ = ["PursuitParams", "RegulatedPurePursuit", "carrot_point"]


def _in_base(pose, point) -> tuple[float, float]:
    """A map point ``(2,)`` in the frame of the base at ``pose``, as two floats (the follower's
    per-tick transform: :func:`~labkit.mobile.se2.points_to` of the inverse pose, in scalars)."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    dx, dy = float(point[0]) - pose[0], float(point[1]) - pose[1]
    return c * dx + s * dy, c * dy - s * dx


@dataclass(frozen=True)
class PursuitParams:
    """The follower's settings (Nav2's names where it has them; metres, seconds, radians)."""

    desired_linear_vel: float = 0.4
    #: Lookahead: ``lookahead_time * v`` clamped to [min_lookahead, max_lookahead].
    lookahead_time: float = 1.5
    min_lookahead: float = 0.3
    max_lookahead: float = 0.9
    regulated_min_radius: float = 0.9
    cost_scaling_dist: float = 0.6
    cost_scaling_gain: float = 1.0
    approach_dist: float = 0.6
    min_approach_speed: float = 0.02
    #: Rotate in place when the path's heading is this far off (rad), at this turn rate.
    rotate_to_heading_min_angle: float = np.radians(45.0)
    rotate_to_heading_w: float = 0.6
    #: The stop: within xy_tolerance, then turn to the goal's heading within yaw_tolerance.
    xy_tolerance: float = 0.01
    yaw_tolerance: float = np.radians(1.0)
    #: Turn rate per radian of heading error in the final rotation (1/s).
    yaw_gain: float = 2.0
    min_rotate_w: float = 0.05
    #: Within the lookahead of the goal, steer for a carrot on the path's last segment
    #: extended beyond the goal (Nav2's ``interpolate_curvature_after_goal``), not for the goal
    #: itself: a carrot a few centimetres ahead and one to the side would turn the 1 m base by
    #: tens of degrees (its front corners sweeping as far sideways) on a short last drive.
    interpolate_curvature_after_goal: bool = True


def carrot_point(path, pose, lookahead: float, start: int = 0) -> tuple[np.ndarray, int]:
    """The first point of ``path`` ``(N, 2)`` beyond its vertex nearest the base (from segment
    ``start`` on) at a straight distance of ``lookahead`` from the base at ``pose``
    (interpolated on the segment that leaves the circle; the path's end if all of it is
    nearer). Returns the point and its segment."""
    p = np.asarray(path, dtype=np.float64)
    o = np.asarray(pose, dtype=np.float64)[:2]
    d = np.linalg.norm(p - o, axis=1)
    start = start + int(np.argmin(d[start:-1]))  # from the path's point nearest the base on
    far = np.flatnonzero(d[start + 1 :] >= lookahead)
    if not len(far):
        return p[-1].copy(), len(p) - 2
    k = start + int(far[0])  # segment p[k] -> p[k+1] leaves the circle
    a, e = p[k] - o, p[k + 1] - p[k]
    qa, qb, qc = e @ e, 2.0 * (a @ e), a @ a - lookahead**2
    t = (-qb + np.sqrt(max(qb * qb - 4 * qa * qc, 0.0))) / (2.0 * qa)
    return p[k] + np.clip(t, 0.0, 1.0) * e, k


class RegulatedPurePursuit:
    """Follow ``path`` ``(N, 2)`` (map frame) and stop at its end, heading ``goal_heading``
    (default: the last segment's). :meth:`command` gives the twist ``(v, w)`` per tick from the
    pose the base *believes* it has (the localisation's).

    Parameters
    ----------
    path : array_like, (N, 2)
    goal_heading : float, optional
    spec : DiffDriveSpec
        Speed and acceleration limits.
    params : PursuitParams
    costmap : Costmap, optional
        For the slow-down near obstacles.
    """

    def __init__(
        self,
        path,
        goal_heading: float | None = None,
        spec: DiffDriveSpec = DEFAULT_BASE,
        params: PursuitParams = PursuitParams(),
        costmap: Costmap | None = None,
    ):
        p = np.asarray(path, dtype=np.float64)
        if p.ndim != 2 or p.shape[1] != 2 or len(p) < 2:
            raise ShapeError(f"expected a path of shape (N >= 2, 2), got {p.shape}")
        keep = np.concatenate([[True], np.linalg.norm(np.diff(p, axis=0), axis=1) > 1e-9])
        p = p[keep]
        if len(p) < 2:
            raise ShapeError("the path has no length; give a goal away from the start")
        if params.desired_linear_vel > spec.v_max or params.min_lookahead <= 0:
            raise ConfigurationError(
                f"desired_linear_vel must be at most the base's v_max {spec.v_max} m/s and "
                f"min_lookahead positive, got {params.desired_linear_vel} and "
                f"{params.min_lookahead}"
            )
        self.path = p
        seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
        self._s = np.concatenate([[0.0], np.cumsum(seg)])
        d = p[-1] - p[-2]
        self.goal_heading = float(np.arctan2(d[1], d[0]) if goal_heading is None else goal_heading)
        self.spec, self.params, self.costmap = spec, params, costmap
        self.twist = np.zeros(2)
        self.segment = 0
        self.phase = "start"

    @property
    def done(self) -> bool:
        return self.phase == "done"

    @staticmethod
    def curvature_to(carrot_B) -> float:
        """Pure pursuit's curvature :math:`2 y / L^2` towards a carrot in the base frame."""
        x, y = float(carrot_B[0]), float(carrot_B[1])
        return 2.0 * y / max(x * x + y * y, 1e-12)

    def remaining(self, pose) -> float:
        """Path length (m) left from the base's projection on its current segment."""
        a, b = self.path[self.segment], self.path[self.segment + 1]
        e = b - a
        t = np.clip((np.asarray(pose[:2]) - a) @ e / (e @ e), 0.0, 1.0)
        return float(self._s[-1] - self._s[self.segment] - t * np.sqrt(e @ e))

    def _advance(self, pose) -> None:
        """Move the current segment on while the base is past its end."""
        o = np.asarray(pose[:2], dtype=np.float64)
        while self.segment < len(self.path) - 2:
            a, b = self.path[self.segment], self.path[self.segment + 1]
            if (o - a) @ (b - a) < (b - a) @ (b - a):
                break
            self.segment += 1

    def _limit(self, v: float, w: float, dt: float) -> tuple[float, float]:
        S = self.spec
        v = min(max(float(v), -S.v_max), S.v_max)
        w = min(max(float(w), -S.w_max), S.w_max)
        v0, w0 = float(self.twist[0]), float(self.twist[1])
        v = min(max(v, v0 - S.a_max * dt), v0 + S.a_max * dt)
        w = min(max(w, w0 - S.alpha_max * dt), w0 + S.alpha_max * dt)
        self.twist = np.array([v, w])
        return v, w

    def _rotate(self, err: float, dt: float) -> tuple[float, float]:
        P = self.params
        w = np.sign(err) * max(min(P.rotate_to_heading_w, P.yaw_gain * abs(err)), P.min_rotate_w)
        # brake the turn in time: w <= sqrt(2 alpha |err|)
        w = np.sign(err) * min(abs(w), np.sqrt(2.0 * 0.8 * self.spec.alpha_max * abs(err)))
        return self._limit(0.0, float(w), dt)

    def _after_goal(self, pose, lookahead: float) -> np.ndarray:
        """The point at ``lookahead`` from the base on the path's last segment extended beyond
        the goal (the base within ``lookahead`` of the goal)."""
        u = self.path[-1] - self.path[-2]
        u = u / np.linalg.norm(u)
        a = self.path[-1] - np.asarray(pose[:2], dtype=np.float64)
        b = float(a @ u)
        t = -b + math.sqrt(max(b * b - (float(a @ a) - lookahead**2), 0.0))
        return self.path[-1] + t * u

    def command(self, pose, dt: float) -> tuple[float, float]:
        """The twist ``(v, w)`` for the next ``dt`` seconds from the believed ``pose``."""
        P, S = self.params, self.spec
        pose = np.asarray(pose, dtype=np.float64)
        if self.phase == "done":
            return self._limit(0.0, 0.0, dt)
        q = (float(pose[0]), float(pose[1]), float(pose[2]))
        goal_B = _in_base(q, self.path[-1])
        if self.phase == "rotate_goal" or (
            self.phase == "track" and (math.hypot(*goal_B) <= P.xy_tolerance or goal_B[0] <= 0.0)
        ):
            self.phase = "rotate_goal"
            err = float(wrap_angle(self.goal_heading - pose[2]))
            if abs(err) <= P.yaw_tolerance:
                if abs(self.twist[1]) <= S.alpha_max * dt:
                    self.phase = "done"
                return self._limit(0.0, 0.0, dt)
            if abs(self.twist[0]) > 1e-9:  # stop first
                return self._limit(0.0, 0.0, dt)
            return self._rotate(err, dt)
        self._advance(pose)
        v_ref = max(abs(float(self.twist[0])), P.desired_linear_vel)
        L = min(max(P.lookahead_time * v_ref, P.min_lookahead), P.max_lookahead)
        carrot, _ = carrot_point(self.path, pose, L, self.segment)
        if P.interpolate_curvature_after_goal and math.hypot(*goal_B) < L:
            carrot = self._after_goal(pose, L)
        c_B = _in_base(q, carrot)
        if self.phase == "start":
            err = math.atan2(c_B[1], c_B[0])
            if abs(err) > P.rotate_to_heading_min_angle or abs(self.twist[1]) > 1e-9:
                if abs(err) > 0.5 * P.yaw_tolerance + np.radians(5.0):
                    return self._rotate(err, dt)
            self.phase = "track"
        kappa = self.curvature_to(c_B)
        v = P.desired_linear_vel
        if abs(kappa) > 1.0 / P.regulated_min_radius:
            v *= 1.0 / (abs(kappa) * P.regulated_min_radius)
        if self.costmap is not None:
            d = float(self.costmap.distance_at(pose[:2]))
            if d < P.cost_scaling_dist:
                v *= P.cost_scaling_gain * d / P.cost_scaling_dist
        s = math.hypot(*goal_B)
        if s < P.approach_dist:
            v *= s / P.approach_dist
        v = min(v, math.sqrt(2.0 * 0.8 * S.a_max * s))
        v = max(v, P.min_approach_speed)
        w = kappa * v
        if abs(w) > S.w_max:  # keep the arc: slow down rather than turn less
            v *= S.w_max / abs(w)
            w = float(np.sign(w) * S.w_max)
        return self._limit_arc(v, w, dt)

    def _limit_arc(self, v: float, w: float, dt: float) -> tuple[float, float]:
        """Scale ``(v, w)`` together (keeping the arc) into the acceleration limits if a common
        scale in [0, 1] does it, else limit each alone."""
        S = self.spec
        lo, hi = 0.0, 1.0
        for x, x0, step in ((v, self.twist[0], S.a_max * dt), (w, self.twist[1], S.alpha_max * dt)):
            if abs(x) > 1e-12:
                a, b = sorted(((x0 - step) / x, (x0 + step) / x))
                lo, hi = max(lo, a), min(hi, b)
        if lo <= hi:
            v, w = hi * v, hi * w
        return self._limit(v, w, dt)
