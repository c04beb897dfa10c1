r"""Localisation in a saved map: a particle filter with an odometry motion model and a likelihood
field (written by the kit to teach it; Monte Carlo localisation, as ROS's AMCL does it).

Each particle is a guess of the base's pose in the map, ``(x, y, theta)``. Every scan,

1. **predict** (:meth:`ParticleFilter.predict`): move every particle by the odometry's increment
   *in the robot frame*, :math:`x_t^{[k]} = x_{t-1}^{[k]} \oplus (\Delta + \varepsilon^{[k]})`,
   with noise that grows with the motion (:class:`MotionNoise`, the odometry motion model of
   Thrun et al. table 5.6 in its increment form). Noise added in the *world* frame instead is
   the classic mistake: it spreads particles the same way whichever way the base faces;
2. **correct** (:meth:`ParticleFilter.correct`): weigh each particle by how well the scan fits
   the map from its pose: the likelihood field (:class:`LikelihoodField`, table 6.3) scores a
   return by the distance :math:`d` from its end point to the nearest occupied cell,

   .. math::

       p(z_i \mid x, m) = z_\text{hit}\,\exp\!\left(-\frac{d_i^2}{2\sigma_\text{hit}^2}\right)
       + z_\text{rand}, \qquad w^{[k]} \propto \prod_i p(z_i \mid x^{[k]}, m)

   with the distances precomputed once per map by an exact Euclidean distance transform
   (:func:`distance_transform`);
3. **resample** (:func:`low_variance_resample`, table 4.4) when the weights have grown uneven
   (effective sample size :math:`1 / \sum w_k^2` below half the particles): one random number,
   ``n`` evenly spaced pointers, each particle copied as often as its weight says -- and the
   weights reset to uniform (keeping them is the classic mistake: the evidence counts twice).

Recovery from a wrong guess (augmented MCL, table 8.3): short- and long-term averages of the
scans' likelihood, :math:`w_\text{fast}` and :math:`w_\text{slow}`; when the fit suddenly gets
worse than it usually is, a share :math:`\max(0, 1 - w_\text{fast}/w_\text{slow})` of the
particles is thrown anew. Thrown uniformly over the map (the textbook's way) they land too
sparsely to find a base in a greenhouse (500 particles over 70 m^2 and every heading: about one
per square metre and radian), so they are drawn where the *current scan* fits
(:meth:`ParticleFilter.global_candidates`: the scan scored from every pose of a coarse lattice
over the free cells, the best kept; sensor resetting, Lenser & Veloso 2000). The same search
starts a filter with no guess at all (:meth:`ParticleFilter.init_global`).

References
----------
Thrun, Burgard & Fox, *Probabilistic Robotics*, chapters 4, 5, 6 and 8. Felzenszwalb &
Huttenlocher, "Distance transforms of sampled functions", Theory of Computing 8 (2012) for the
separable form of the distance transform.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from labkit._validate import as_seed
from labkit.errors import ConfigurationError, ShapeError
from labkit.kinematics._kernels import kernel
from labkit.kinematics.rotations import wrap_angle
from labkit.mobile.grid import OccupancyMap
from labkit.mobile.lidar import DEFAULT_LIDAR, LidarSpec
from labkit.mobile.se2 import compose, inverse, points_to

__all__ = [
    "distance_transform",
    "LikelihoodField",
    "MotionNoise",
    "low_variance_resample",
    "ParticleFilter",
    "UPDATE_MIN_D",
    "UPDATE_MIN_A",
]

#: Rows of the distance transform's second pass done at once (bounds its memory: rows x W x W).
EDT_CHUNK_ROWS = 32
#: Effective sample size, as a share of the particles, below which the filter resamples.
RESAMPLE_SHARE = 0.5
#: Recovery: the share of new particles below which none are thrown (a small dip of the fit is
#: noise, not a loss).
RESET_SHARE = 0.3
#: The global search's lattice (m, rad), beams, poses scored at once, and particles per
#: candidate kept.
GLOBAL_STEP_M = 0.10
GLOBAL_TURN_RAD = float(np.radians(5.0))
GLOBAL_BEAMS = 45
GLOBAL_CHUNK = 20000
GLOBAL_KEEP_PER = 5
#: A gate for :class:`ParticleFilter` (``update_min_d``, ``update_min_a``) on a base that creeps
#: into its stops (m, rad): half the scans of a row harvest fall under it (the median scan
#: moves the base 4 mm), and the odometry's drift over 2 cm is a fraction of a millimetre.
UPDATE_MIN_D = 0.02
UPDATE_MIN_A = 0.02


def distance_transform(occupied, resolution: float = 1.0) -> np.ndarray:
    r"""Exact Euclidean distance from every cell's centre to the nearest occupied cell's centre.

    The squared distance separates (Felzenszwalb & Huttenlocher 2012):

    .. math::

        D^2(i, j) = \min_k \left[(j - k)^2 + g(i, k)^2\right], \qquad
        g(i, k) = \min_{i'\,:\,\text{occupied}(i', k)} |i - i'|

    First :math:`g`, the distance along each column (the last occupied cell above and the next
    below, found with running maxima and minima), then the minimum along each row, taken over
    every column at once (rows in chunks of :data:`EDT_CHUNK_ROWS`).

    Parameters
    ----------
    occupied : array_like of bool, (H, W)
    resolution : float
        Cell size; the distances are multiplied by it.

    Returns
    -------
    ndarray, (H, W)
        ``inf`` everywhere if nothing is occupied.

    >>> m = np.zeros((3, 4), bool); m[0, 0] = True
    >>> distance_transform(m).round(3)
    array([[0.   , 1.   , 2.   , 3.   ],
           [1.   , 1.414, 2.236, 3.162],
           [2.   , 2.236, 2.828, 3.606]])
    """
    occ = np.asarray(occupied, dtype=bool)
    if occ.ndim != 2:
        raise ShapeError(f"expected an (H, W) grid of occupied cells, got shape {occ.shape}")
    h, w = occ.shape
    if not occ.any():
        return np.full((h, w), np.inf)
    i = np.arange(h, dtype=np.float64)[:, None]
    big = float(h + w) * 4.0
    above = np.maximum.accumulate(np.where(occ, i, -big), axis=0)
    below = np.minimum.accumulate(np.where(occ, i, 2 * big)[::-1], axis=0)[::-1]
    g2 = np.minimum(i - above, below - i) ** 2  # (H, W), squared column distances
    dj2 = (np.arange(w)[:, None] - np.arange(w)[None, :]) ** 2.0  # (W, W): (j - k)^2
    out = np.empty((h, w))
    for r0 in range(0, h, EDT_CHUNK_ROWS):
        blk = g2[r0 : r0 + EDT_CHUNK_ROWS]  # (R, W) over k
        out[r0 : r0 + EDT_CHUNK_ROWS] = np.min(blk[:, None, :] + dj2[None], axis=2)
    return np.sqrt(out) * resolution


class LikelihoodField:
    """The likelihood field of a map: per cell, the distance to the nearest obstacle (m).

    Parameters
    ----------
    m : OccupancyMap
    sigma_hit : float
        Spread of a return about the obstacle (m): the lidar's noise and the map's cells.
    z_hit, z_rand : float
        Weights of a hit and of a random return (anything unmapped: a person, a dropout).
    max_distance : float
        Distances are capped here (and points off the map are this far from everything).
    """

    def __init__(
        self,
        m: OccupancyMap,
        sigma_hit: float = 0.03,
        z_hit: float = 0.9,
        z_rand: float = 0.1,
        max_distance: float = 1.0,
    ):
        if not m.occupied.any():
            raise ConfigurationError("the map has no occupied cell to localise against")
        self.map = m
        self.sigma_hit, self.z_hit, self.z_rand = float(sigma_hit), float(z_hit), float(z_rand)
        self.max_distance = float(max_distance)
        self.distance = np.minimum(distance_transform(m.occupied, m.resolution), max_distance)
        free = np.argwhere(m.free)
        #: Centres of the free cells (m), where a lost filter throws new particles.
        self.free_points = np.asarray(m.origin) + (free[:, ::-1] + 0.5) * m.resolution

    def distance_at(self, points) -> np.ndarray:
        """Distance to the nearest obstacle at world points ``(..., 2)``, bilinear between
        cell centres (``max_distance`` off the map)."""
        m = self.map
        p = np.asarray(points, dtype=np.float64)
        u = (p[..., 0] - m.origin[0]) / m.resolution - 0.5  # column coordinate of the point
        v = (p[..., 1] - m.origin[1]) / m.resolution - 0.5
        h, w = self.distance.shape
        inside = (u >= 0) & (u < w - 1) & (v >= 0) & (v < h - 1)
        u0 = np.clip(np.floor(u).astype(np.int64), 0, w - 2)
        v0 = np.clip(np.floor(v).astype(np.int64), 0, h - 2)
        fu, fv = np.clip(u - u0, 0.0, 1.0), np.clip(v - v0, 0.0, 1.0)
        D = self.distance
        d = (D[v0, u0] * (1 - fu) + D[v0, u0 + 1] * fu) * (1 - fv) + (
            D[v0 + 1, u0] * (1 - fu) + D[v0 + 1, u0 + 1] * fu
        ) * fv
        return np.where(inside, d, self.max_distance)

    def log_likelihood(self, points) -> np.ndarray:
        """:math:`\\sum_i \\log p(z_i)` over the last axis but one of ``(..., N, 2)`` end points."""
        d = self.distance_at(points)
        p = self.z_hit * np.exp(-0.5 * (d / self.sigma_hit) ** 2) + self.z_rand
        return np.log(p).sum(axis=-1)

    def log_likelihood_of_poses(self, poses, points_B) -> np.ndarray:
        """:meth:`log_likelihood` of the end points ``points_B`` ``(N, 2)`` (base frame) seen from
        each pose ``(P, 3)``: one compiled loop (:func:`_pose_log_likelihoods`), no ``(P, N)``
        temporaries; the particle filter's weight step. Equal to
        ``log_likelihood(points_to(poses, points_B))`` to rounding."""
        P = np.ascontiguousarray(poses, dtype=np.float64).reshape(-1, 3)
        Q = np.ascontiguousarray(points_B, dtype=np.float64).reshape(-1, 2)
        m = self.map
        return _pose_log_likelihoods(
            P, Q, self.distance, m.origin[0], m.origin[1], m.resolution,
            self.sigma_hit, self.z_hit, self.z_rand, self.max_distance,
        )  # fmt: skip


@kernel()
def _pose_log_likelihoods(poses, pts, D, ox, oy, res, sigma, z_hit, z_rand, d_max):
    """Per pose, the sum over the points of :math:`\\log(z_\\text{hit} e^{-d^2 / 2\\sigma^2}
    + z_\\text{rand})`, ``d`` bilinear in ``D`` between cell centres (``d_max`` off the map),
    as :meth:`LikelihoodField.distance_at`."""
    h, w = D.shape
    out = np.empty(poses.shape[0])
    inv2s2 = 0.5 / (sigma * sigma)
    for k in range(poses.shape[0]):
        x, y, t = poses[k, 0], poses[k, 1], poses[k, 2]
        c, s = math.cos(t), math.sin(t)
        total = 0.0
        for i in range(pts.shape[0]):
            px, py = pts[i, 0], pts[i, 1]
            u = (x + c * px - s * py - ox) / res - 0.5
            v = (y + s * px + c * py - oy) / res - 0.5
            if u >= 0.0 and u < w - 1 and v >= 0.0 and v < h - 1:
                u0, v0 = int(math.floor(u)), int(math.floor(v))
                fu, fv = u - u0, v - v0
                d = (D[v0, u0] * (1 - fu) + D[v0, u0 + 1] * fu) * (1 - fv) + (
                    D[v0 + 1, u0] * (1 - fu) + D[v0 + 1, u0 + 1] * fu
                ) * fv
            else:
                d = d_max
            total += math.log(z_hit * math.exp(-inv2s2 * d * d) + z_rand)
        out[k] = total
    return out


@dataclass(frozen=True)
class MotionNoise:
    """Noise of the odometry motion model, in the robot frame (1 sigma per unit of motion).

    Wider than the wheels' real error (slip of about half a percent): a filter that trusts
    its odometry too much cannot follow the drift between two corrections, and its particles,
    all in one place after resampling, lag behind the base (on the 1 m test greenhouse, a third
    of these values gave a 7 cm RMSE on one seed of three, these 3 to 4 mm on all three).

    For an increment ``(dx, dy, dtheta)`` seen from the robot: ``sigma_x = a_xx |dx| + a_xt
    |dtheta|``, ``sigma_y = a_yx |dx| + a_yy |dy|`` (sideways slip), ``sigma_theta = a_tt
    |dtheta| + a_tx |dx|`` (+ small floors, so a standing base keeps a little spread).
    """

    a_xx: float = 0.09
    a_xt: float = 0.005
    a_yx: float = 0.03
    a_yy: float = 0.03
    a_tt: float = 0.09
    a_tx: float = 0.03
    floor_xy: float = 2e-4
    floor_theta: float = 2e-4

    def sigmas(self, delta) -> np.ndarray:
        dx, dy, dt = (abs(float(v)) for v in delta)
        return np.array(
            [
                self.a_xx * dx + self.a_xt * dt + self.floor_xy,
                self.a_yx * dx + self.a_yy * dy + self.floor_xy,
                self.a_tt * dt + self.a_tx * dx + self.floor_theta,
            ]
        )


def low_variance_resample(weights, rng: np.random.Generator) -> np.ndarray:
    """Indices of the particles kept (Thrun et al. table 4.4): one uniform draw
    :math:`r \\in [0, 1/n)`, pointers :math:`r + k/n`, each taking the particle whose slice of
    the cumulative weights it falls in. A particle of weight :math:`w` is kept
    :math:`\\lfloor n w \\rfloor` or :math:`\\lceil n w \\rceil` times.

    >>> low_variance_resample([0.5, 0.25, 0.25, 0.0], np.random.default_rng(0)).tolist()
    [0, 0, 1, 2]
    """
    w = np.asarray(weights, dtype=np.float64)
    if w.ndim != 1 or not len(w) or np.any(w < 0) or not np.isfinite(w).all() or w.sum() <= 0:
        raise ConfigurationError("weights must be a non-empty (N,) array >= 0 with a positive sum")
    n = len(w)
    c = np.cumsum(w / w.sum())
    c[-1] = 1.0
    pointers = rng.uniform(0.0, 1.0 / n) + np.arange(n) / n
    return np.searchsorted(c, pointers, side="right").clip(0, n - 1)


class ParticleFilter:
    """Monte Carlo localisation in an :class:`~labkit.mobile.grid.OccupancyMap`.

    Parameters
    ----------
    field : LikelihoodField
    n : int
        Particles.
    seed : int
        Every random draw (motion noise, resampling, injection) comes from this.
    noise : MotionNoise
    lidar : LidarSpec
        Beam angles and the scanner's mount on the base.
    beams : int
        Returns used per update (evenly spaced over the sweep).
    max_range : float
        Returns beyond this are not used (m).
    alpha_slow, alpha_fast : float
        Averaging rates of the likelihood for recovery (0 for ``alpha_fast``: no injection).
    update_min_d, update_min_a : float
        AMCL's gate (Nav2's names): a scan corrects the filter only once the base has moved
        this far (m) or turned this much (rad) since the last correction; until then the
        particles are carried by the odometry alone (:meth:`update`). 0 (the default): every
        scan corrects. A standing or crawling base sees the same scan again and again, and
        counting each as new evidence makes the filter overconfident; Nav2's defaults are
        0.25 m and 0.2 rad, :data:`UPDATE_MIN_D` and :data:`UPDATE_MIN_A` a finer gate for a
        base that creeps into its stops.
    """

    def __init__(
        self,
        field: LikelihoodField,
        n: int = 500,
        seed: int = 0,
        noise: MotionNoise = MotionNoise(),
        lidar: LidarSpec = DEFAULT_LIDAR,
        beams: int = 90,
        max_range: float = 8.0,
        alpha_slow: float = 0.01,
        alpha_fast: float = 0.2,
        update_min_d: float = 0.0,
        update_min_a: float = 0.0,
    ):
        if n < 1 or beams < 1:
            raise ConfigurationError(f"need at least one particle and one beam, got {n}, {beams}")
        if not (update_min_d >= 0.0 and update_min_a >= 0.0):
            raise ConfigurationError(
                f"update_min_d and update_min_a must be >= 0 (0: every scan corrects), got "
                f"{update_min_d} and {update_min_a}"
            )
        self.update_min_d, self.update_min_a = float(update_min_d), float(update_min_a)
        #: The odometry's motion carried since the last correction (None: none), and the scans
        #: that did not correct (under the gate).
        self._carried: np.ndarray | None = None
        self.gated = 0
        self.field, self.n, self.noise, self.lidar = field, int(n), noise, lidar
        self.beams, self.max_range = int(beams), float(max_range)
        self.alpha_slow, self.alpha_fast = float(alpha_slow), float(alpha_fast)
        self.rng = np.random.default_rng([as_seed(seed), 157])
        self.particles = np.zeros((self.n, 3))
        self.weights = np.full(self.n, 1.0 / self.n)
        self.w_slow = self.w_fast = 0.0
        #: Particles thrown anew at the last correction (augmented MCL).
        self.injected = 0

    # -- initialisation ---------------------------------------------------------------------
    def init_gaussian(self, pose, sigma=(0.1, 0.1, 0.05)) -> None:
        """Particles about a guess ``pose`` with standard deviations ``sigma`` (x, y, theta)."""
        s = np.asarray(sigma, dtype=np.float64)
        p = np.asarray(pose, dtype=np.float64) + s * self.rng.standard_normal((self.n, 3))
        p[:, 2] = wrap_angle(p[:, 2])
        self.particles, self.weights = p, np.full(self.n, 1.0 / self.n)

    def _random_poses(self, k: int) -> np.ndarray:
        pts = self.field.free_points
        if not len(pts):
            raise ConfigurationError("the map has no free cell to throw particles into")
        i = self.rng.integers(len(pts), size=k)
        res = self.field.map.resolution
        xy = pts[i] + self.rng.uniform(-0.5 * res, 0.5 * res, size=(k, 2))
        return np.column_stack([xy, self.rng.uniform(-np.pi, np.pi, size=k)])

    def global_candidates(
        self, ranges, k: int, step: float = GLOBAL_STEP_M, turn: float = GLOBAL_TURN_RAD
    ) -> np.ndarray:
        """The ``k`` poses ``(k, 3)`` of a lattice over the free cells (``step`` metres,
        ``turn`` radians) from which the scan ``ranges`` fits the map best."""
        pts_B = self._beam_points(ranges)[:: max(1, self.beams // GLOBAL_BEAMS)]
        m = self.field.map
        cells = np.argwhere(m.free)
        s = max(1, int(round(step / m.resolution)))
        cells = cells[(cells[:, 0] % s == 0) & (cells[:, 1] % s == 0)]
        if not len(cells) or not len(pts_B):
            raise ConfigurationError("no free cell or no return to search the map with")
        xy = np.asarray(m.origin) + (cells[:, ::-1] + 0.5) * m.resolution
        th = np.arange(-np.pi, np.pi, turn)
        poses = np.column_stack([np.repeat(xy, len(th), axis=0), np.tile(th, len(xy))])
        ll = np.concatenate(
            [
                self.field.log_likelihood(points_to(poses[i : i + GLOBAL_CHUNK], pts_B))
                for i in range(0, len(poses), GLOBAL_CHUNK)
            ]
        )
        best = np.argsort(-ll, kind="stable")[:k]
        return poses[best]

    def _around(self, candidates, k: int) -> np.ndarray:
        """``k`` particles spread about ``candidates`` (half a lattice step and turn)."""
        c = candidates[self.rng.integers(len(candidates), size=k)]
        spread = np.array([0.5 * GLOBAL_STEP_M, 0.5 * GLOBAL_STEP_M, 0.5 * GLOBAL_TURN_RAD])
        p = c + spread * self.rng.standard_normal((k, 3))
        p[:, 2] = wrap_angle(p[:, 2])
        return p

    def init_global(self, ranges=None) -> None:
        """No guess: particles where the scan ``ranges`` fits (:meth:`global_candidates`), or
        uniform over the free cells and every heading if no scan is given."""
        if ranges is None:
            self.particles = self._random_poses(self.n)
        else:
            cand = self.global_candidates(ranges, max(1, self.n // GLOBAL_KEEP_PER))
            self.particles = self._around(cand, self.n)
        self.weights = np.full(self.n, 1.0 / self.n)

    # -- the filter -------------------------------------------------------------------------
    def predict(self, delta) -> None:
        """Move every particle by the odometry increment ``delta`` (robot frame) plus noise."""
        d = np.asarray(delta, dtype=np.float64)
        if d.shape != (3,):
            raise ShapeError(f"expected an odometry increment (dx, dy, dtheta), got {d.shape}")
        noisy = d + self.noise.sigmas(d) * self.rng.standard_normal((self.n, 3))
        self.particles = compose(self.particles, noisy)

    def _beam_points(self, ranges) -> np.ndarray:
        r = np.asarray(ranges, dtype=np.float64)
        a = self.lidar.angles
        if r.shape != a.shape:
            raise ShapeError(f"expected {a.shape[0]} ranges (the lidar's beams), got {r.shape}")
        idx = np.flatnonzero(np.isfinite(r) & (r <= self.max_range))
        if len(idx) > self.beams:
            idx = idx[np.linspace(0, len(idx) - 1, self.beams).round().astype(np.int64)]
        mount = np.array([*self.lidar.mount, 0.0])
        ends_L = np.stack([r[idx] * np.cos(a[idx]), r[idx] * np.sin(a[idx])], axis=-1)
        return points_to(mount, ends_L)  # in the base frame

    def correct(self, ranges) -> None:
        """Weigh the particles by a scan's fit; inject and resample as needed."""
        pts_B = self._beam_points(ranges)
        self.injected = 0
        if not len(pts_B):
            return
        ll = self.field.log_likelihood_of_poses(self.particles, pts_B)
        logw = np.log(self.weights) + ll
        logw -= logw.max()
        w = np.exp(logw)
        self.weights = w / w.sum()
        self._last_ranges = ranges
        w_avg = float(np.mean(np.exp(ll / len(pts_B))))  # geometric mean per beam
        if self.w_slow == 0.0:
            self.w_slow = self.w_fast = w_avg
        self.w_slow += self.alpha_slow * (w_avg - self.w_slow)
        self.w_fast += self.alpha_fast * (w_avg - self.w_fast)
        if 1.0 / np.sum(self.weights**2) < RESAMPLE_SHARE * self.n:
            self.resample()

    def resample(self) -> None:
        """Low-variance resampling, plus the recovery share of random particles."""
        keep = low_variance_resample(self.weights, self.rng)
        self.particles = self.particles[keep]
        share = max(0.0, 1.0 - self.w_fast / self.w_slow) if self.alpha_fast > 0 else 0.0
        k = int(self.rng.binomial(self.n, share)) if share > RESET_SHARE else 0
        if k:
            cand = self.global_candidates(self._last_ranges, max(1, k // GLOBAL_KEEP_PER))
            self.particles[self.rng.choice(self.n, k, replace=False)] = self._around(cand, k)
            self.w_fast = self.w_slow  # one reset per loss, not one per scan
        self.injected = k
        self.weights = np.full(self.n, 1.0 / self.n)

    def update(self, delta, ranges) -> bool:
        """One step: :meth:`predict` by ``delta``, then :meth:`correct` with the scan.

        With a gate (``update_min_d`` or ``update_min_a``), a scan taken before the base has
        moved or turned that much since the last correction does not correct: the particles
        move by ``delta`` without noise (so :meth:`estimate` follows the odometry). The scan
        that passes the gate predicts with the noise of the whole motion since the last
        correction, :math:`x^{[k]} = x_c^{[k]} \\oplus (\\Delta_c + \\varepsilon^{[k]})`, then
        corrects. Returns whether the scan corrected."""
        d = np.asarray(delta, dtype=np.float64)
        if not (self.update_min_d > 0.0 or self.update_min_a > 0.0):
            self.predict(d)
            self.correct(ranges)
            return True
        if d.shape != (3,):
            raise ShapeError(f"expected an odometry increment (dx, dy, dtheta), got {d.shape}")
        moved = d if self._carried is None else compose(self._carried, d)
        if math.hypot(moved[0], moved[1]) < self.update_min_d and abs(moved[2]) < self.update_min_a:
            self.particles = compose(self.particles, d)
            self._carried = moved
            self.gated += 1
            return False
        if self._carried is None:
            self.predict(d)
        else:  # the particles stand at x_c + carried: move them on to x_c + noisy(moved)
            noisy = moved + self.noise.sigmas(moved) * self.rng.standard_normal((self.n, 3))
            self.particles = compose(self.particles, compose(inverse(self._carried), noisy))
            self._carried = None
        self.correct(ranges)
        return True

    def estimate(self) -> tuple[np.ndarray, np.ndarray]:
        """The weighted mean pose (circular mean of the headings) and the particles' covariance
        ``(3, 3)``."""
        w = self.weights
        xy = w @ self.particles[:, :2]
        th = float(np.arctan2(w @ np.sin(self.particles[:, 2]), w @ np.cos(self.particles[:, 2])))
        mean = np.array([xy[0], xy[1], th])
        dev = self.particles - mean
        dev[:, 2] = wrap_angle(dev[:, 2])
        return mean, (dev * w[:, None]).T @ dev
