r"""Mapping: poses from scan-to-map matching plus odometry, then a log-odds grid (written by the
kit to teach it).

The robot drives through the greenhouse knowing only where it started (its dock) and what its
wheels and its lidar tell it. Each scan:

1. *predict* its pose from the last one and the odometry's increment (:mod:`.odometry`);
2. *match* the scan to the map built so far (:class:`ScanMatcher`): point-to-line ICP, each
   return paired with its nearest map point (:class:`scipy.spatial.cKDTree`) and its error
   measured along that point's normal, so a return may slide along a wall but not through it.
   The Gauss-Newton step solves

   .. math::

       \min_{\delta} \sum_i \rho\!\left(\mathbf n_i^\top (R\,\mathbf s_i + \mathbf t - \mathbf q_i)
       \right) + \left\| \Sigma_\text{odo}^{-1/2} (\mathbf x - \hat{\mathbf x}_\text{odo})
       \right\|^2

   with a Huber :math:`\rho` (a person walking by is an outlier, not a wall) and the odometry's
   prediction as a weak prior: in a long straight path between two rows, where a scan says
   little about the position along the row, the wheels fill in;
3. *add* it to the map (every :attr:`Mapper.key_distance` of travel or
   :attr:`Mapper.key_angle` of turn): its returns, moved into the map frame, with normals from
   their neighbouring beams, thinned to one point per :attr:`Mapper.voxel`.

At the end, :meth:`Mapper.grid` lays every scan into a :class:`~labkit.mobile.grid.LogOddsGrid`
from its estimated pose. This is scan-to-map SLAM without loop closure: the error grows slowly
with the distance driven, it does not jump.

References
----------
Censi, "An ICP variant using a point-to-line metric", ICRA 2008. Thrun, Burgard & Fox,
*Probabilistic Robotics*, chapter 9.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from labkit.errors import ConfigurationError
from labkit.kinematics.rotations import wrap_angle
from labkit.mobile.grid import LogOddsGrid
from labkit.mobile.lidar import DEFAULT_LIDAR, LidarSpec
from labkit.mobile.se2 import compose, points_to

__all__ = ["scan_normals", "ScanMatcher", "Mapper"]

#: Beams either side used for a return's normal, and the farthest they may be apart (m).
NORMAL_SPAN = 2
NORMAL_MAX_GAP = 0.15
#: The grid marks the cell this far (m) behind a return as hit, one sigma of the lidar's noise
#: (see :meth:`Mapper.grid`).
HIT_BEHIND = DEFAULT_LIDAR.sigma


def scan_normals(ranges, angles) -> tuple[np.ndarray, np.ndarray]:
    """Points ``(N, 2)`` of a scan (lidar frame) and unit normals ``(N, 2)`` facing the lidar,
    from the beams :data:`NORMAL_SPAN` either side; NaN-free: beams without a normal are left
    out of both."""
    r = np.asarray(ranges, dtype=np.float64)
    a = np.asarray(angles, dtype=np.float64)
    r0 = np.where(np.isfinite(r), r, 0.0)
    p = np.stack([r0 * np.cos(a), r0 * np.sin(a)], axis=-1)
    k = NORMAL_SPAN
    prev, nxt = np.roll(p, k, axis=0), np.roll(p, -k, axis=0)
    ok = np.isfinite(r) & np.isfinite(np.roll(r, k)) & np.isfinite(np.roll(r, -k))
    with np.errstate(invalid="ignore"):
        tangent = nxt - prev
        gap = np.linalg.norm(tangent, axis=1)
        ok &= gap < 2 * NORMAL_MAX_GAP
        ok &= (np.linalg.norm(nxt - p, axis=1) < NORMAL_MAX_GAP) & (
            np.linalg.norm(p - prev, axis=1) < NORMAL_MAX_GAP
        )
    t = tangent[ok] / gap[ok, None]
    n = np.stack([-t[:, 1], t[:, 0]], axis=-1)
    n *= -np.sign(np.einsum("nk,nk->n", n, p[ok]))[:, None]  # face the lidar
    return p[ok], n


class ScanMatcher:
    """Point-to-line ICP of a scan against map points with normals, from a predicted pose.

    Parameters
    ----------
    max_iterations : int
    max_pair_distance : float
        Pairs farther apart than this (m) are dropped.
    huber : float
        Residual (m) beyond which a pair's weight falls off.

    sigma : float
        Spread of a pair's residual (m): the lidar's noise and the map's (weighs the pairs
        against the odometry's prior).
    """

    def __init__(
        self, max_iterations: int = 20, max_pair_distance: float = 0.25, huber=0.03, sigma=0.02
    ):
        self.max_iterations, self.max_pair = int(max_iterations), float(max_pair_distance)
        self.huber, self.sigma = float(huber), float(sigma)
        self.tree: cKDTree | None = None
        self.map_points = np.zeros((0, 2))
        self.map_normals = np.zeros((0, 2))

    def set_map(self, points, normals) -> None:
        self.map_points = np.asarray(points, dtype=np.float64)
        self.map_normals = np.asarray(normals, dtype=np.float64)
        self.tree = cKDTree(self.map_points)

    def match(self, pose_pred, points_L, mount=(0.0, 0.0, 0.0), prior_sigma=(0.05, 0.05, 0.02)):
        """The base pose that best lays ``points_L`` (lidar frame) onto the map.

        Returns the pose ``(3,)`` and the number of pairs of the last iteration.
        """
        if self.tree is None:
            raise ConfigurationError("the matcher has no map yet; call set_map first")
        pose = np.asarray(pose_pred, dtype=np.float64).copy()
        pts_B = points_to(np.asarray(mount, dtype=np.float64), points_L)
        w_prior = 1.0 / np.asarray(prior_sigma, dtype=np.float64) ** 2
        n_pairs = 0
        for _ in range(self.max_iterations):
            p = points_to(pose, pts_B)
            dist, j = self.tree.query(p, distance_upper_bound=self.max_pair)
            ok = np.isfinite(dist)
            n_pairs = int(ok.sum())
            if n_pairs < 10:
                break
            q, nrm, pk = self.map_points[j[ok]], self.map_normals[j[ok]], p[ok]
            res = np.einsum("nk,nk->n", nrm, pk - q)
            arm = pk - pose[:2]
            J = np.column_stack(
                [nrm[:, 0], nrm[:, 1], nrm[:, 1] * arm[:, 0] - nrm[:, 0] * arm[:, 1]]
            )
            a = np.abs(res)
            w = np.where(a <= self.huber, 1.0, self.huber / np.maximum(a, 1e-12))
            w /= self.sigma**2
            dprior = pose - np.asarray(pose_pred)
            dprior[2] = wrap_angle(dprior[2])
            H = (J * w[:, None]).T @ J + np.diag(w_prior)
            g = (J * w[:, None]).T @ res + w_prior * dprior
            step = -np.linalg.solve(H, g)
            pose += step
            pose[2] = wrap_angle(pose[2])
            if np.abs(step[:2]).max() < 1e-5 and abs(step[2]) < 1e-6:
                break
        return pose, n_pairs


class Mapper:
    """Online scan-to-map SLAM from a known start (the dock); :meth:`grid` builds the map.

    Parameters
    ----------
    start : (x, y, theta)
        The base's pose at the first scan, in the map frame.
    lidar : LidarSpec
    key_distance, key_angle : float
        Travel (m) and turn (rad) after which a scan is added to the map.
    voxel : float
        One map point per square of this size (m).
    max_range : float
        Returns beyond this are not used (m).
    """

    def __init__(
        self,
        start,
        lidar: LidarSpec = DEFAULT_LIDAR,
        key_distance: float = 0.15,
        key_angle: float = 0.1,
        voxel: float = 0.02,
        max_range: float = 8.0,
        matcher: ScanMatcher | None = None,
    ):
        self.lidar = lidar
        self.mount = np.array([*lidar.mount, 0.0])
        self.key_distance, self.key_angle, self.voxel = key_distance, key_angle, voxel
        self.max_range = float(max_range)
        self.matcher = matcher or ScanMatcher()
        self.pose = np.asarray(start, dtype=np.float64).copy()
        self.poses: list[np.ndarray] = []
        self.scans: list[np.ndarray] = []
        self._last_key: np.ndarray | None = None
        self._pts = np.zeros((0, 2))
        self._nrm = np.zeros((0, 2))
        self._keys: set = set()
        #: Pairs the matcher found per scan (0 for the first).
        self.pairs: list[int] = []

    def _usable(self, ranges) -> np.ndarray:
        r = np.asarray(ranges, dtype=np.float64)
        return np.where(r <= self.max_range, r, np.inf)

    def update(self, delta, ranges) -> np.ndarray:
        """One scan with the odometry increment since the last one (robot frame); returns the
        pose estimate at this scan."""
        r = self._usable(ranges)
        pred = compose(self.pose, delta)
        pts_L, nrm_L = scan_normals(r, self.lidar.angles)
        if self._last_key is None:
            self.pose = pred
            self.pairs.append(0)
        else:
            travelled = float(np.linalg.norm(np.asarray(delta[:2])))
            sigma = (0.01 + 0.1 * travelled, 0.01 + 0.1 * travelled, 0.005 + 0.1 * abs(delta[2]))
            self.pose, n = self.matcher.match(pred, pts_L[::2], self.mount, sigma)
            self.pairs.append(n)
        self.poses.append(self.pose.copy())
        self.scans.append(r)
        moved = (
            self._last_key is None
            or np.linalg.norm(self.pose[:2] - self._last_key[:2]) > self.key_distance
            or abs(wrap_angle(self.pose[2] - self._last_key[2])) > self.key_angle
        )
        if moved and len(pts_L):
            self._add(pts_L, nrm_L)
        return self.pose.copy()

    def _add(self, pts_L, nrm_L) -> None:
        pose_WL = compose(self.pose, self.mount)
        p = points_to(pose_WL, pts_L)
        c, s = np.cos(pose_WL[2]), np.sin(pose_WL[2])
        n = nrm_L @ np.array([[c, s], [-s, c]])
        keys = np.floor(p / self.voxel).astype(np.int64)
        fresh = np.array([tuple(k) not in self._keys for k in keys], dtype=bool)
        _, first = np.unique(keys[fresh], axis=0, return_index=True)
        idx = np.flatnonzero(fresh)[first]
        self._keys.update(map(tuple, keys[idx]))
        self._pts = np.vstack([self._pts, p[idx]])
        self._nrm = np.vstack([self._nrm, n[idx]])
        self.matcher.set_map(self._pts, self._nrm)
        self._last_key = self.pose.copy()

    @property
    def points(self) -> np.ndarray:
        """The map's points so far (map frame, ``(M, 2)``)."""
        return self._pts

    def grid(
        self, resolution: float = 0.05, margin: float = 0.3, bounds=None, behind: float = HIT_BEHIND
    ) -> LogOddsGrid:
        """The log-odds grid of every scan from its estimated pose.

        ``bounds`` ``(x0, y0, x1, y1)`` fixes the grid's extent; by default it covers the map's
        points plus ``margin``. A return marks the cell ``behind`` metres beyond it hit: the
        surface lies at the return give or take the lidar's noise, and solid behind it; taken
        at the return itself, every return that fell short of a surface lying on a cell's edge
        would mark the free cell in front of it.
        """
        if not self.poses:
            raise ConfigurationError("no scan yet: drive first, then build the grid")
        if bounds is None:
            lo = self._pts.min(axis=0) - margin
            hi = self._pts.max(axis=0) + margin
        else:
            lo, hi = np.asarray(bounds[:2], float), np.asarray(bounds[2:], float)
        lo = np.floor(lo / resolution) * resolution
        shape = tuple(np.ceil((hi - lo) / resolution).astype(int)[::-1])
        g = LogOddsGrid(origin=lo, shape=shape, resolution=resolution)
        for pose, r in zip(self.poses, self.scans):
            g.insert_scan(compose(pose, self.mount), r, self.lidar.angles, self.max_range, behind)
        return g
