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
from its estimated pose, and :meth:`Mapper.map` makes the finished map from a grid of finer
cells (a cell occupied if any part of it is). This is scan-to-map SLAM without loop closure:
the error grows slowly with the distance driven, it does not jump.

References
----------
Censi, "An ICP variant using a point-to-line metric", ICRA 2008. Thrun, Burgard & Fox,
*Probabilistic Robotics*, chapter 9.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares
from scipy.sparse import lil_matrix
from scipy.spatial import cKDTree

from labkit.errors import ConfigurationError
from labkit.kinematics.rotations import wrap_angle
from labkit.mobile.grid import LogOddsGrid, OccupancyMap
from labkit.mobile.lidar import DEFAULT_LIDAR, LidarSpec
from labkit.mobile.se2 import compose, inverse, points_to, relative

__all__ = ["scan_normals", "averaged_map", "smooth_poses", "ScanMatcher", "Mapper"]

#: Beams either side used for a return's normal, and the farthest they may be apart (m).
NORMAL_SPAN = 2
NORMAL_MAX_GAP = 0.15
#: The grid marks the cell this far (m) behind a return as hit, one sigma of the lidar's noise
#: (see :meth:`Mapper.grid`).
HIT_BEHIND = DEFAULT_LIDAR.sigma
#: The finished map's cells are laid as this many sub-cells a side (:meth:`Mapper.map`): 1 cm
#: under the issue's 5 cm.
MAP_SUBCELLS = 5
#: The refinement's averaged map: one mean point per square of this size (m), its normal from
#: the principal axes of this many nearest mean points; passes over every scan.
REFINE_VOXEL = 0.02
#: 8, not 16: fitted through more means, a line rounds the rockwool blocks' and posts' corners
#: more, and the matches pull the poses towards the map's centre (from the true poses, one
#: pass shrank the trajectory by 0.05 % with 16, 0.02-0.03 % with 8; the map's IoU on seeds
#: 0-4 rose from 0.922 to 0.938 on average, seed 3 from 0.881 to 0.903).
REFINE_NEIGHBOURS = 8
REFINE_PASSES = 3
#: The refinement's matches: ICP iterations, and every this-many-th return of a scan.
REFINE_ITERATIONS = 10
REFINE_STRIDE = 3
#: The refinement's prior about each scan's online pose (m, m, rad): loose, it only keeps a
#: scan that sees little (a blind corner) from sliding away.
REFINE_PRIOR = (0.05, 0.05, 0.02)
#: The pose graph's spreads (:func:`smooth_poses`): a scan match (m, m, rad), and the
#: odometry between two scans (m, per m, rad, rad per m, rad per rad).
SMOOTH_MATCH_SIGMA = (0.003, 0.003, 0.001)
SMOOTH_ODOMETRY = (3e-4, 0.01, 1e-4, 0.005, 0.01)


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


def averaged_map(points, voxel: float = REFINE_VOXEL, neighbours: int = REFINE_NEIGHBOURS):
    r"""Points ``(M, 2)`` and unit normals ``(M, 2)`` of a map averaged from many scans' returns
    ``points`` ``(N, 2)`` (map frame).

    First one mean point per ``voxel`` square; squares with a single return are left out (a
    person walking by, a stray return). The lidar's noise spreads a wall's returns over a band
    some :math:`\pm 2\sigma` wide, several squares across, and the means of those squares
    stay spread across it: matched against them, a scan may slide a centimetre or two through
    the band at no cost (the ICP stalls wherever it starts). So each mean is then moved onto
    the line through its ``neighbours`` nearest means, each weighed by its returns so the
    band's sparse edges count little (their centroid :math:`\mathbf c`, their scatter's major
    axis :math:`\mathbf t`): :math:`\mathbf q \leftarrow \mathbf c +
    ((\mathbf q - \mathbf c)^\top \mathbf t)\,\mathbf t`, and its normal is the minor axis.

    >>> rng = np.random.default_rng(0)
    >>> x = rng.uniform(0.0, 2.0, 8000)  # returns off a wall along y = 0, 1.5 cm of noise
    >>> wall = np.column_stack([x, 0.015 * rng.standard_normal(8000)])
    >>> p, n = averaged_map(wall, neighbours=16)
    >>> round(float(np.abs(wall[:, 1]).max()), 3), round(float(np.abs(p[:, 1]).max()), 3)
    (0.06, 0.006)
    >>> bool(np.all(np.abs(n[:, 1]) > 0.98))  # normals along y
    True

    The default :data:`REFINE_NEIGHBOURS` (8) is less steady on a long straight wall (a
    quarter of the normals tilt by over 18 degrees here), but rounds corners less, and the
    greenhouse's maps are better for it (see the constant):

    >>> p, n = averaged_map(wall)
    >>> round(float(np.std(p[:, 1])), 3), round(float(np.mean(np.abs(n[:, 1]) > 0.95)), 2)
    (0.007, 0.74)
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    k = np.floor(p / voxel).astype(np.int64)
    key = (k[:, 0] - k[:, 0].min()) * (int(np.ptp(k[:, 1])) + 1) + (k[:, 1] - k[:, 1].min())
    _, inv, count = np.unique(key, return_inverse=True, return_counts=True)
    mean = np.stack([np.bincount(inv, p[:, 0]) / count, np.bincount(inv, p[:, 1]) / count], -1)
    keep = count > 1
    mean, count = mean[keep], count[keep].astype(np.float64)
    j = min(int(neighbours), len(mean))
    _, idx = cKDTree(mean).query(mean, k=j)
    idx = idx.reshape(len(mean), j)
    nb, w = mean[idx], count[idx]  # (M, j, 2), (M, j): the squares weighed by their returns
    w = w / w.sum(axis=1, keepdims=True)
    c = np.einsum("mj,mjk->mk", w, nb)
    d = nb - c[:, None, :]
    sxx = np.einsum("mj,mj->m", w, d[..., 0] ** 2)
    syy = np.einsum("mj,mj->m", w, d[..., 1] ** 2)
    sxy = np.einsum("mj,mj->m", w, d[..., 0] * d[..., 1])
    phi = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)  # the major axis' direction
    t = np.stack([np.cos(phi), np.sin(phi)], axis=-1)
    on_line = c + np.einsum("mk,mk->m", mean - c, t)[:, None] * t
    return on_line, np.stack([-t[:, 1], t[:, 0]], axis=-1)


def smooth_poses(
    measured, deltas, fixed: int = 1, match_sigma=SMOOTH_MATCH_SIGMA, odometry=SMOOTH_ODOMETRY
) -> np.ndarray:
    r"""The poses ``(S, 3)`` that best agree with scan matches ``measured`` ``(S, 3)`` and the
    odometry's increments ``deltas`` ``(S, 3)`` (``deltas[i]``: from scan ``i - 1`` to ``i``,
    robot frame) together: a pose graph, solved by :func:`scipy.optimize.least_squares`,

    .. math::

        \min_{x} \sum_i \left\| \frac{x_i \ominus z_i}{\sigma_z} \right\|^2
        + \sum_i \left\| \frac{(x_{i-1}^{-1} \oplus x_i) - \Delta_i}{\sigma_{\Delta_i}}
        \right\|^2

    The first ``fixed`` poses are held where they are. A scan match is good to a few
    millimetres and a twentieth of a degree, independently from one scan to the next; the wheels
    are better than that over the 4 cm between two scans and worse over metres: together they
    take the jitter out of the matches and keep their absolute place. ``odometry`` =
    ``(floor_m, per_m, floor_rad, rad_per_m, rad_per_rad)`` sizes :math:`\sigma_\Delta`.
    """
    z = np.asarray(measured, dtype=np.float64)
    d = np.asarray(deltas, dtype=np.float64)
    n, k = len(z), int(fixed)
    if n - k < 1:
        return z.copy()
    f_m, per_m, f_r, r_per_m, r_per_r = odometry
    dist = np.linalg.norm(d[:, :2], axis=1)
    s_odo = np.column_stack(
        [f_m + per_m * dist, f_m + per_m * dist, f_r + r_per_m * dist + r_per_r * np.abs(d[:, 2])]
    )
    s_z = np.asarray(match_sigma, dtype=np.float64)
    head = z[:k]

    def residuals(flat):
        x = np.vstack([head, flat.reshape(-1, 3)])
        rz = x[k:] - z[k:]
        rz[:, 2] = wrap_angle(rz[:, 2])
        rel = relative(x[:-1], x[1:]) - d[1:]
        rel[:, 2] = wrap_angle(rel[:, 2])
        return np.concatenate([(rz / s_z).ravel(), (rel / s_odo[1:]).ravel()])

    m = n - k
    rows_z = np.arange(3 * m)
    sp = lil_matrix((3 * m + 3 * (n - 1), 3 * m), dtype=bool)
    sp[rows_z, rows_z] = True
    for c in range(3):  # edge e (scans e, e + 1) touches poses e and e + 1 (less the fixed)
        for side in (0, 1):
            e = np.arange(n - 1)
            v = e + side - k
            ok = v >= 0
            for r in range(3):
                sp[3 * m + 3 * e[ok] + r, 3 * v[ok] + c] = True
    sol = least_squares(residuals, z[k:].ravel(), jac_sparsity=sp.tocsr(), method="trf",
                        x_scale="jac", xtol=1e-10, ftol=1e-10)  # fmt: skip
    return np.vstack([head, sol.x.reshape(-1, 3)])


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

    def match(
        self, pose_pred, points_L, mount=(0.0, 0.0, 0.0), prior_sigma=(0.05, 0.05, 0.02),
        prior_pose=None,
    ):  # fmt: skip
        """The base pose that best lays ``points_L`` (lidar frame) onto the map, from
        ``pose_pred``.

        The prior pulls towards ``prior_pose`` (default: ``pose_pred``) with ``prior_sigma``.
        Returns the pose ``(3,)`` and the number of pairs of the last iteration.
        """
        if self.tree is None:
            raise ConfigurationError("the matcher has no map yet; call set_map first")
        pose = np.asarray(pose_pred, dtype=np.float64).copy()
        prior = pose.copy() if prior_pose is None else np.asarray(prior_pose, dtype=np.float64)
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
            dprior = pose - prior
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
        #: Scans taken at the start pose before the wheels first turned (at least the first).
        self.docked = 0
        #: The odometry's increment before each scan (robot frame).
        self.deltas: list[np.ndarray] = []

    def _usable(self, ranges) -> np.ndarray:
        r = np.asarray(ranges, dtype=np.float64)
        return np.where(r <= self.max_range, r, np.inf)

    def update(self, delta, ranges) -> np.ndarray:
        """One scan with the odometry increment since the last one (robot frame); returns the
        pose estimate at this scan.

        Scans before the wheels first turn (``delta`` all zero) are taken at the start pose,
        which the robot is told: they are not matched, and together they anchor the map frame
        (:attr:`docked`, :meth:`refine`).
        """
        r = self._usable(ranges)
        still = self.docked == len(self.poses) and not np.any(np.asarray(delta, float))
        pred = compose(self.pose, delta)
        pts_L, nrm_L = scan_normals(r, self.lidar.angles)
        if self._last_key is None or still:
            self.pose = pred
            self.pairs.append(0)
            self.docked += int(still or self._last_key is None)
        else:
            travelled = float(np.linalg.norm(np.asarray(delta[:2])))
            sigma = (0.01 + 0.1 * travelled, 0.01 + 0.1 * travelled, 0.005 + 0.1 * abs(delta[2]))
            self.pose, n = self.matcher.match(pred, pts_L[::2], self.mount, sigma)
            self.pairs.append(n)
        self.poses.append(self.pose.copy())
        self.scans.append(r)
        self.deltas.append(np.asarray(delta, dtype=np.float64).copy())
        moved = (
            self._last_key is None
            or np.linalg.norm(self.pose[:2] - self._last_key[:2]) > self.key_distance
            or abs(wrap_angle(self.pose[2] - self._last_key[2])) > self.key_angle
        )
        if moved and len(pts_L):
            self._add(pts_L, nrm_L)
        return self.pose.copy()

    def _ends(self, i: int) -> np.ndarray:
        """Scan ``i``'s returns in the lidar frame, ``(N, 2)``."""
        r = self.scans[i]
        ok = np.isfinite(r)
        a = self.lidar.angles[ok]
        return np.stack([r[ok] * np.cos(a), r[ok] * np.sin(a)], axis=-1)

    def refine(
        self, passes: int = REFINE_PASSES, prior_sigma=REFINE_PRIOR, smooth: bool = True
    ) -> np.ndarray:
        """Re-match every scan against the map averaged from all of them, ``passes`` times,
        once the drive is over; returns the refined poses ``(S, 3)``, also in :attr:`poses`.

        Online, a scan is matched to the map of the scans before it: each point of that map is
        one noisy return of one scan, and a wall's returns lie in a band a few centimetres
        wide in which a scan slides at no cost. Afterwards every place has been seen from many
        poses. Each pass

        1. builds the map averaged from every scan at its current pose (:func:`averaged_map`);
        2. anchors it: the scans taken standing at the start (:attr:`docked`, whose pose the
           robot is told) are matched to it together, and the map moved so that they sit at
           the start pose again -- a map that turned by a tenth of a degree as it grew turns
           back (the map frame is the base's pose at the start, nothing else defines it);
        3. re-matches every other scan to it (point-to-line ICP, the scan's pose before the
           pass a loose prior ``prior_sigma``).

        Scan-to-map full SLAM by alternation; no pose graph: the survey sees the same walls
        from every path, so every scan shares the whole map with every other.
        """
        if not self.poses:
            raise ConfigurationError("no scan yet: drive first, then refine")
        poses = np.asarray(self.poses, dtype=np.float64).copy()
        ends = [self._ends(i) for i in range(len(poses))]
        anchor = max(1, self.docked)
        start = poses[0].copy()
        dock_cloud = np.vstack(ends[:anchor])[:: max(1, anchor // 4)]
        matcher = ScanMatcher(max_iterations=REFINE_ITERATIONS, max_pair_distance=0.1)
        for _ in range(int(passes)):
            world = [points_to(compose(q, self.mount), e) for q, e in zip(poses, ends)]
            matcher.set_map(*averaged_map(np.vstack(world)))
            seen, _ = matcher.match(start, dock_cloud, self.mount, (1.0, 1.0, 1.0))
            fix = compose(start, inverse(seen))  # the map as the dock's scans say it lies
            poses[anchor:] = compose(fix, poses[anchor:])
            pts, nrm = matcher.map_points, matcher.map_normals
            c, s = np.cos(fix[2]), np.sin(fix[2])
            matcher.set_map(points_to(fix, pts), nrm @ np.array([[c, s], [-s, c]]))
            for i in range(anchor, len(poses)):
                if len(ends[i]) >= 10:
                    poses[i], _ = matcher.match(
                        poses[i], ends[i][::REFINE_STRIDE], self.mount, prior_sigma
                    )
        if smooth and len(self.deltas) == len(poses):
            poses[anchor:] = smooth_poses(poses, np.asarray(self.deltas), anchor)[anchor:]
        self.poses = list(poses)
        return poses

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
        self, resolution: float = 0.05, margin: float = 0.3, bounds=None,
        behind: float = HIT_BEHIND, subcells: int = 1,
    ) -> LogOddsGrid:  # fmt: skip
        """The log-odds grid of every scan from its estimated pose.

        ``bounds`` ``(x0, y0, x1, y1)`` fixes the grid's extent, in whole cells of
        ``resolution``; by default it covers the map's points plus ``margin``. The grid's own
        cells are ``subcells`` times finer (``resolution / subcells``, the same extent), so
        ``grid(...).to_map(pool=subcells)`` is a map at ``resolution``. A return marks the cell
        ``behind`` metres beyond it hit: the surface lies at the return give or take the
        lidar's noise, and solid behind it; taken at the return itself, every return that fell
        short of a surface lying on a cell's edge would mark the free cell in front of it.
        """
        if not self.poses:
            raise ConfigurationError("no scan yet: drive first, then build the grid")
        if bounds is None:
            lo = self._pts.min(axis=0) - margin
            hi = self._pts.max(axis=0) + margin
        else:
            lo, hi = np.asarray(bounds[:2], float), np.asarray(bounds[2:], float)
        lo = np.floor(lo / resolution) * resolution
        k = int(subcells)
        if k < 1:
            raise ConfigurationError(f"subcells must be a positive integer, got {subcells}")
        shape = tuple(k * np.ceil((hi - lo) / resolution).astype(int)[::-1])
        g = LogOddsGrid(origin=lo, shape=shape, resolution=resolution / k)
        for pose, r in zip(self.poses, self.scans):
            g.insert_scan(compose(pose, self.mount), r, self.lidar.angles, self.max_range, behind)
        return g

    def map(
        self, resolution: float = 0.05, margin: float = 0.3, bounds=None,
        behind: float = HIT_BEHIND, subcells: int = MAP_SUBCELLS,
    ) -> OccupancyMap:  # fmt: skip
        """The finished map at ``resolution``: every scan laid into a grid ``subcells`` times
        finer (:meth:`grid`), each map cell as likely occupied as its most likely occupied
        sub-cell (:meth:`~labkit.mobile.grid.LogOddsGrid.to_map` with ``pool``).

        Laid at the map's own cells, a beam that passes through the free part of a cell
        clears the whole cell, and a rockwool block's or a post's face that takes up a few
        millimetres of a cell is wiped out by the beams that graze past it; in cells a fifth
        as big each beam clears only what it crosses, and the map keeps the truth's rule (a
        cell is occupied if any part of it is).
        """
        grid = self.grid(resolution, margin, bounds, behind, subcells)
        return grid.to_map(pool=subcells)
