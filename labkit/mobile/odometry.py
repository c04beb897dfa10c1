r"""Wheel odometry of a differential-drive base: encoder ticks to a pose (written by the kit to
teach it).

The paper's mobile platform (section 1.2: "it controls the chassis ... with a two-dimensional
laser sensor"; section 3.2: about 1000 mm long, 550 mm wide, 1400 mm high) is a differential
drive here: two driven wheels on one axle, ``track`` apart, castors elsewhere. Each control tick
the encoders report how far each wheel turned (ticks); the odometry turns them into an increment
of the base's pose and adds it up (dead reckoning).

.. math::

    \Delta s_{L,R} = 2\pi r \, \frac{\Delta n_{L,R}}{N}, \qquad
    \Delta s = \frac{\Delta s_R + \Delta s_L}{2}, \qquad
    \Delta\theta = \frac{\Delta s_R - \Delta s_L}{b}

and, along the arc (exact for a constant curvature within the tick),

.. math::

    x' = x + \Delta s \,\operatorname{sinc}\!\left(\tfrac{\Delta\theta}{2}\right)
    \cos\!\left(\theta + \tfrac{\Delta\theta}{2}\right), \quad
    y' = y + \Delta s \,\operatorname{sinc}\!\left(\tfrac{\Delta\theta}{2}\right)
    \sin\!\left(\theta + \tfrac{\Delta\theta}{2}\right), \quad
    \theta' = \theta + \Delta\theta

with :math:`r` the wheel radius, :math:`N` ticks per turn, :math:`b` the track and
:math:`\operatorname{sinc} u = \sin u / u`. It drifts: the wheels slip on the concrete, the real
radius and track differ from the datasheet's, and the error grows without bound -- which is
why the base also carries a lidar (:mod:`labkit.mobile.localise`).

References
----------
Siegwart, Nourbakhsh & Scaramuzza, *Introduction to Autonomous Mobile Robots*, 2nd ed.,
section 5.2.4 (odometric position estimation). Thrun, Burgard & Fox, *Probabilistic Robotics*,
section 5.4 (the odometry motion model).

>>> spec = DiffDriveSpec()
>>> n = spec.ticks_per_rev
>>> pose = integrate([0.0, 0.0, 0.0], *wheel_travel_from_ticks([n, n], spec))  # one turn each
>>> round(float(pose[0]), 6) == round(2 * np.pi * spec.wheel_radius, 6)
True
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from labkit.kinematics.rotations import wrap_angle

__all__ = [
    "DiffDriveSpec",
    "DEFAULT_BASE",
    "wheel_travel_from_ticks",
    "increment_from_wheels",
    "integrate",
    "wheel_speeds_from_twist",
    "twist_from_wheel_speeds",
    "dead_reckoning",
]


@dataclass(frozen=True)
class DiffDriveSpec:
    """The base's datasheet: what the odometry and the controller are told (not the truth).

    Lengths in metres, in the base frame B: x forward (along the row when driving it), y to the
    left, z up, origin on the floor under the middle of the axle.
    """

    #: Footprint (m): length along x, width along y; height (section 3.2: 1000 x 550 x 1400 mm;
    #: the 1000 mm side lies along the row, so the 550 mm side fits the path between the rows).
    length: float = 1.0
    width: float = 0.55
    height: float = 1.4
    #: Wheel radius and track (distance between the two wheels' contact points).
    wheel_radius: float = 0.10
    track: float = 0.46
    #: Encoder ticks per wheel turn (a 1024-line encoder read in quadrature).
    ticks_per_rev: int = 4096
    #: Speed and acceleration limits of the base (m/s, rad/s, m/s^2, rad/s^2).
    v_max: float = 0.6
    w_max: float = 1.0
    a_max: float = 0.5
    alpha_max: float = 1.5

    @property
    def wheel_v_max(self) -> float:
        """Fastest ground speed of one wheel (m/s)."""
        return self.v_max + 0.5 * self.track * self.w_max


DEFAULT_BASE = DiffDriveSpec()


def wheel_travel_from_ticks(ticks, spec: DiffDriveSpec = DEFAULT_BASE) -> tuple:
    """Left and right wheel travel (m) from encoder increments ``(..., 2)`` (ticks)."""
    t = np.asarray(ticks, dtype=np.float64)
    s = 2.0 * np.pi * spec.wheel_radius * t / spec.ticks_per_rev
    return s[..., 0], s[..., 1]


def increment_from_wheels(ds_left, ds_right, track: float) -> tuple[np.ndarray, np.ndarray]:
    """The base's travel along its arc and its turn, ``(ds, dtheta)``, from the wheels'."""
    dl, dr = np.asarray(ds_left, dtype=np.float64), np.asarray(ds_right, dtype=np.float64)
    return 0.5 * (dl + dr), (dr - dl) / track


def integrate(pose, ds_left, ds_right, spec: DiffDriveSpec = DEFAULT_BASE) -> np.ndarray:
    """The pose after the wheels travelled ``ds_left``, ``ds_right`` (exact arc; leading axes).

    >>> p = integrate([0.0, 0.0, 0.0], -0.1, 0.1, DiffDriveSpec(track=0.5))  # turn on the spot
    >>> p.round(12) + 0.0
    array([0. , 0. , 0.4])
    """
    p = np.asarray(pose, dtype=np.float64)
    ds, dth = increment_from_wheels(ds_left, ds_right, spec.track)
    half = 0.5 * dth
    k = ds * np.sinc(half / np.pi)  # numpy's sinc is sin(pi u) / (pi u)
    heading = p[..., 2] + half
    return np.stack(
        [
            p[..., 0] + k * np.cos(heading),
            p[..., 1] + k * np.sin(heading),
            wrap_angle(p[..., 2] + dth),
        ],
        axis=-1,
    )


def wheel_speeds_from_twist(v, w, track: float) -> tuple[np.ndarray, np.ndarray]:
    """Left and right wheel ground speeds (m/s) for a forward speed ``v`` and turn rate ``w``."""
    v, w = np.asarray(v, dtype=np.float64), np.asarray(w, dtype=np.float64)
    return v - 0.5 * track * w, v + 0.5 * track * w


def twist_from_wheel_speeds(v_left, v_right, track: float) -> tuple[np.ndarray, np.ndarray]:
    """Forward speed and turn rate from the wheels' ground speeds (the inverse of the above)."""
    return increment_from_wheels(v_left, v_right, track)


def dead_reckoning(start, ticks, spec: DiffDriveSpec = DEFAULT_BASE) -> np.ndarray:
    """Every pose of a drive from its encoder increments ``(T, 2)``: ``(T + 1, 3)`` from ``start``.

    A loop over time is the nature of dead reckoning (each pose depends on the last); it is
    vectorised within a step, so many drives ``(..., T, 2)`` integrate at once.
    """
    t = np.asarray(ticks, dtype=np.float64)
    dl, dr = wheel_travel_from_ticks(t, spec)
    p = np.broadcast_to(np.asarray(start, dtype=np.float64), t.shape[:-2] + (3,)).copy()
    out = [p]
    for k in range(t.shape[-2]):
        p = integrate(p, dl[..., k], dr[..., k], spec)
        out.append(p)
    return np.stack(out, axis=-2)
