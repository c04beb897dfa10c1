r"""A 2D lidar as a real one is specified: beam angles, range noise, dropouts (written by the kit
to teach it).

Section 1.2 of the paper gives the mobile platform "a two-dimensional laser sensor" for map
creation, localisation and safety. :class:`LidarSpec` is its datasheet (a typical 360 degree
indoor scanner: 720 beams at 0.5 degree steps, 10 Hz, 0.15 to 12 m, about 1.5 cm of range
noise); :func:`measure` turns true ranges into what the scanner reports, and :class:`Scan` is one
sweep as the software sees it, in the lidar frame L (x forward, y left, beam ``i`` at angle
``angle_min + i * increment``).

What a real scanner does to a range (:func:`measure`):

- adds noise, :math:`z = r + \varepsilon`, :math:`\varepsilon \sim \mathcal N(0, \sigma^2)`;
- returns nothing (``inf``) beyond ``r_max`` or closer than ``r_min``;
- drops a return when too little light comes back: on a dark surface (reflectivity below
  :attr:`LidarSpec.dark_reflectivity`) with probability :attr:`LidarSpec.p_drop_dark`, and at a
  grazing incidence (the beam's angle to the surface's normal over
  :attr:`LidarSpec.grazing_deg`) with probability :attr:`LidarSpec.p_drop_grazing`; and a very
  few at random (:attr:`LidarSpec.p_drop`).

A "no return" is ``inf`` as in ROS's ``sensor_msgs/LaserScan`` (never NaN, never ``r_max``):
a consumer must not mistake it for free space up to ``r_max`` nor for an obstacle there.

:func:`cast_rays` is a plain numpy ray caster against line segments and circles, the peer of
the simulator's batched rays (``rayTestBatch`` in :mod:`labkit.sim.row.world`) and the
analytic reference the tests hold it to.

>>> spec = LidarSpec()
>>> spec.angles.shape, round(float(np.degrees(spec.increment)), 3)
((720,), 0.5)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from labkit.errors import ShapeError

__all__ = ["LidarSpec", "DEFAULT_LIDAR", "Scan", "measure", "cast_rays", "segments_of_boxes"]


@dataclass(frozen=True)
class LidarSpec:
    """The scanner's datasheet (metres, radians, seconds)."""

    n_beams: int = 720
    angle_min: float = -np.pi
    #: Sweeps per second.
    rate_hz: float = 10.0
    r_min: float = 0.15
    r_max: float = 12.0
    #: Range noise (1 sigma, m).
    sigma: float = 0.015
    #: Height of the scan plane above the floor, and the scanner's place on the base (x, y).
    height: float = 0.25
    mount: tuple[float, float] = (0.0, 0.0)
    #: Dropouts: surfaces darker than this reflectivity lose a return with ``p_drop_dark``;
    #: incidence over ``grazing_deg`` with ``p_drop_grazing``; any beam with ``p_drop``.
    dark_reflectivity: float = 0.1
    p_drop_dark: float = 0.5
    grazing_deg: float = 80.0
    p_drop_grazing: float = 0.7
    p_drop: float = 0.002

    @property
    def increment(self) -> float:
        return 2.0 * np.pi / self.n_beams

    @property
    def angles(self) -> np.ndarray:
        """Beam angles in the lidar frame, ``(n_beams,)``."""
        return self.angle_min + self.increment * np.arange(self.n_beams)

    @property
    def period(self) -> float:
        return 1.0 / self.rate_hz


DEFAULT_LIDAR = LidarSpec()


@dataclass(frozen=True)
class Scan:
    """One sweep: ``ranges[i]`` along ``spec.angles[i]`` (``inf``: no return), taken at ``time``."""

    ranges: np.ndarray
    time: float = 0.0
    spec: LidarSpec = field(default=DEFAULT_LIDAR, repr=False)

    @property
    def valid(self) -> np.ndarray:
        return np.isfinite(self.ranges)

    def points(self, stride: int = 1) -> np.ndarray:
        """The returns as points in the lidar frame, ``(M, 2)`` (every ``stride``-th beam)."""
        r = self.ranges[::stride]
        a = self.spec.angles[::stride]
        ok = np.isfinite(r)
        return np.stack([r[ok] * np.cos(a[ok]), r[ok] * np.sin(a[ok])], axis=-1)


def measure(
    true_ranges,
    cos_incidence,
    reflectivity,
    rng: np.random.Generator,
    spec: LidarSpec = DEFAULT_LIDAR,
) -> np.ndarray:
    """What the scanner reports for beams whose true ranges are ``true_ranges`` (``inf``: nothing
    hit within ``r_max``).

    Parameters
    ----------
    true_ranges, cos_incidence, reflectivity : array_like, same shape
        The beam's true range (m), the cosine of its angle to the surface's normal, and the
        surface's reflectivity in [0, 1] (ignored where nothing was hit).
    rng : numpy.random.Generator
        The scanner's noise (seeded by the caller).

    Returns
    -------
    ndarray
        Measured ranges, ``inf`` where there is no return.

    >>> rng = np.random.default_rng(0)
    >>> z = measure(np.full(10000, 2.0), np.ones(10000), np.ones(10000), rng)
    >>> bool(abs(np.std(z[np.isfinite(z)]) - DEFAULT_LIDAR.sigma) < 1e-3)
    True
    """
    r = np.asarray(true_ranges, dtype=np.float64)
    c = np.abs(np.asarray(cos_incidence, dtype=np.float64))
    refl = np.asarray(reflectivity, dtype=np.float64)
    if not (r.shape == c.shape == refl.shape):
        raise ShapeError(
            f"true_ranges, cos_incidence and reflectivity must have one shape, got {r.shape}, "
            f"{c.shape} and {refl.shape}"
        )
    u = rng.random((3,) + r.shape)
    z = r + spec.sigma * rng.standard_normal(r.shape)
    hit = np.isfinite(r)
    drop = u[0] < spec.p_drop
    drop |= hit & (refl < spec.dark_reflectivity) & (u[1] < spec.p_drop_dark)
    drop |= hit & (c < np.cos(np.radians(spec.grazing_deg))) & (u[2] < spec.p_drop_grazing)
    drop |= ~hit | (z < spec.r_min) | (z > spec.r_max)
    return np.where(drop, np.inf, z)


def segments_of_boxes(centres, half_extents, yaws) -> np.ndarray:
    """The four sides of each rectangle as segments ``(4 B, 4)``: ``(x0, y0, x1, y1)``."""
    c = np.asarray(centres, dtype=np.float64).reshape(-1, 2)
    h = np.asarray(half_extents, dtype=np.float64).reshape(-1, 2)
    yaw = np.asarray(yaws, dtype=np.float64).reshape(-1)
    corners = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], dtype=np.float64)
    local = corners[None] * h[:, None, :]  # (B, 4, 2)
    cs, sn = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
    world = np.stack(
        [c[:, None, 0] + cs * local[..., 0] - sn * local[..., 1],
         c[:, None, 1] + sn * local[..., 0] + cs * local[..., 1]], axis=-1,
    )  # fmt: skip
    nxt = np.roll(world, -1, axis=1)
    return np.concatenate([world, nxt], axis=-1).reshape(-1, 4)


def cast_rays(
    origins, directions, segments=None, circles=None, r_max: float = np.inf
) -> tuple[np.ndarray, np.ndarray]:
    """First hit of each ray on line segments and circles (plain numpy, every ray x every shape).

    Parameters
    ----------
    origins, directions : array_like, (N, 2)
        Ray starts and unit directions.
    segments : array_like, (S, 4), optional
        ``(x0, y0, x1, y1)`` each.
    circles : array_like, (C, 3), optional
        ``(x, y, radius)`` each (a ray starting inside a circle sees its far side).
    r_max : float
        Rays hitting nothing nearer report ``inf``.

    Returns
    -------
    ranges : ndarray, (N,)
    cos_incidence : ndarray, (N,)
        ``|cos|`` of the angle between the ray and the surface's normal (0 where nothing hit).

    >>> r, c = cast_rays([[0.0, 0.0]], [[1.0, 0.0]], segments=[[2.0, -1.0, 2.0, 1.0]])
    >>> float(r[0]), float(c[0])
    (2.0, 1.0)
    """
    o = np.asarray(origins, dtype=np.float64).reshape(-1, 2)
    d = np.asarray(directions, dtype=np.float64).reshape(-1, 2)
    best = np.full(len(o), np.inf)
    cos = np.zeros(len(o))
    if segments is not None and len(segments):
        s = np.asarray(segments, dtype=np.float64).reshape(-1, 4)
        a, e = s[None, :, :2], (s[:, 2:] - s[:, :2])[None]  # (1, S, 2)
        w = a - o[:, None, :]  # (N, S, 2)
        dd = d[:, None, :]
        den = dd[..., 0] * e[..., 1] - dd[..., 1] * e[..., 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (w[..., 0] * e[..., 1] - w[..., 1] * e[..., 0]) / den
            u = (w[..., 0] * dd[..., 1] - w[..., 1] * dd[..., 0]) / den
        ok = (np.abs(den) > 1e-12) & (t > 0) & (u >= 0) & (u <= 1)
        t = np.where(ok, t, np.inf)
        j = np.argmin(t, axis=1)
        tj = t[np.arange(len(o)), j]
        el = e[0, j]
        n_cos = np.abs(d[:, 0] * el[:, 1] - d[:, 1] * el[:, 0]) / np.maximum(
            np.linalg.norm(el, axis=1), 1e-300
        )
        better = tj < best
        best = np.where(better, tj, best)
        cos = np.where(better, n_cos, cos)
    if circles is not None and len(circles):
        ci = np.asarray(circles, dtype=np.float64).reshape(-1, 3)
        m = o[:, None, :] - ci[None, :, :2]  # (N, C, 2)
        b = np.einsum("nk,nck->nc", d, m)
        q = np.einsum("nck,nck->nc", m, m) - ci[None, :, 2] ** 2
        disc = b * b - q
        root = np.sqrt(np.maximum(disc, 0.0))
        t1, t2 = -b - root, -b + root
        t = np.where(t1 > 0, t1, t2)
        t = np.where((disc >= 0) & (t > 0), t, np.inf)
        j = np.argmin(t, axis=1)
        tj = t[np.arange(len(o)), j]
        p = o + d * np.where(np.isfinite(tj), tj, 0.0)[:, None]
        nrm = p - ci[j, :2]
        n_cos = np.abs(np.einsum("nk,nk->n", d, nrm)) / np.maximum(ci[j, 2], 1e-300)
        better = tj < best
        best = np.where(better, tj, best)
        cos = np.where(better, n_cos, cos)
    far = best > r_max
    return np.where(far, np.inf, best), np.where(far, 0.0, cos)
