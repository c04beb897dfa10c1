"""The mobile platform's drives, scored: the mapping drive and the localisation drive.

:func:`run_mapping`
    From the dock (the one pose the robot is told), the survey route (:func:`~.layout.
    survey_route`) through every path, steered on the mapper's own estimate; the mapper
    (:class:`labkit.mobile.mapping.Mapper`) gets only the encoders' increments and the scans.
    The finished :class:`~labkit.mobile.grid.OccupancyMap` is scored against the true occupancy
    at the lidar's height (:func:`~.layout.true_occupancy`; :func:`map_iou` says how), and its
    trajectory against the true poses (``trajectory_rmse_m``).
:func:`run_localisation`
    In a saved map, from a wrong guess (or none), down a path and back, steered on the particle
    filter's estimate (:class:`labkit.mobile.localise.ParticleFilter`); its errors against the
    true poses once it has converged (``rmse_m``, ``max_error_m``).

The truth (poses, occupancy) is read only after each scan has been used, for the score.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from labkit._validate import as_seed
from labkit.errors import ConfigurationError
from labkit.kinematics.rotations import wrap_angle
from labkit.mobile.drive import WaypointFollower
from labkit.mobile.grid import UNKNOWN, OccupancyMap
from labkit.mobile.localise import LikelihoodField, ParticleFilter
from labkit.mobile.mapping import Mapper
from labkit.mobile.odometry import integrate, wheel_travel_from_ticks
from labkit.mobile.se2 import compose, inverse, points_to, relative
from labkit.sim.row.layout import (
    DEFAULT_ROWS,
    RowLayout,
    in_dock_frame,
    sample_row_scene,
    survey_route,
    true_occupancy,
)
from labkit.sim.row.world import RowIO, RowWorld

__all__ = ["MappingResult", "LocalisationResult", "run_mapping", "run_localisation", "map_iou"]

#: The map's cells (m): the issue's 5 cm.
MAP_RESOLUTION = 0.05
#: Scans the mapping drive takes standing at the dock before it moves (they anchor the map).
DOCK_SCANS = 20
#: A drive gives up after this much simulated time (s) per waypoint.
WAYPOINT_TIMEOUT_S = 60.0


class _Odometry:
    """Dead reckoning from the encoders: the pose the wheels say, in the odometry frame."""

    def __init__(self, io: RowIO):
        self.io = io
        self.last = io.encoders()
        self.pose = np.zeros(3)

    def update(self) -> np.ndarray:
        now = self.io.encoders()
        dl, dr = wheel_travel_from_ticks(now - self.last, self.io.base)
        self.last = now
        self.pose = integrate(self.pose, dl, dr, self.io.base)
        return self.pose


def _standing_scan(io: RowIO):
    """The next scan with the base commanded to stand still."""
    scan = None
    while scan is None:
        scan = io.drive(0.0, 0.0)
    return scan


def map_iou(m: OccupancyMap, truth: np.ndarray, interior, observed_only: bool = False) -> float:
    """IoU of the map's occupied cells with the true occupancy, where a lidar can tell.

    Compared over the cells inside the greenhouse's wall (``interior``: the corners ``(4, 2)``
    of its inner faces in the map's frame, counter-clockwise; grown by one cell so the wall's
    inner face counts), leaving out the *inside* of solids (a true occupied cell whose four
    neighbours are all occupied: no beam ever reaches it, so no map can know it).
    ``|map & truth| / |map | truth|``: the occupied class's IoU, a cell the map left unknown
    counting as not occupied (the issue's figure).

    ``observed_only`` also leaves out the cells the map left unknown (the far side of the
    crate against the wall, a post's side no path faces): the map's accuracy where it has
    seen, a second figure beside the first, never instead of it.
    """
    occ = m.occupied
    if occ.shape != truth.shape:
        raise ConfigurationError(f"map {occ.shape} and truth {truth.shape} differ in shape")
    c = m.centres()
    poly = np.asarray(interior, dtype=np.float64)
    inside = np.ones(occ.shape, dtype=bool)
    for a, b in zip(poly, np.roll(poly, -1, axis=0)):  # left of every edge, less one cell
        e = (b - a) / np.linalg.norm(b - a)
        inside &= e[0] * (c[..., 1] - a[1]) - e[1] * (c[..., 0] - a[0]) > -m.resolution
    t = np.pad(truth, 1, constant_values=False)
    hidden = truth & t[:-2, 1:-1] & t[2:, 1:-1] & t[1:-1, :-2] & t[1:-1, 2:]
    keep = inside & ~hidden
    if observed_only:
        keep &= m.state != UNKNOWN
    a, b = occ & keep, truth & keep
    union = int(np.sum(a | b))
    return float(np.sum(a & b) / union) if union else 1.0


@dataclass
class MappingResult:
    """The mapping drive's outcome (``map`` is not in :meth:`summary`).

    ``iou`` is :func:`map_iou`'s figure, ``iou_observed`` the same over the cells the map
    knows. ``trajectory_rmse_m`` and ``trajectory_max_m`` score the poses the map was laid
    from (after :meth:`~labkit.mobile.mapping.Mapper.refine`), ``online_rmse_m`` those the
    drive steered on, ``odometry_rmse_m`` dead reckoning alone.
    """

    seed: int
    iou: float
    iou_observed: float
    trajectory_rmse_m: float
    trajectory_max_m: float
    odometry_rmse_m: float
    online_rmse_m: float
    scans: int
    distance_m: float
    sim_time_s: float
    wall_time_s: float
    completed: bool
    map: OccupancyMap = field(repr=False)
    truth: np.ndarray = field(repr=False)
    poses: np.ndarray = field(repr=False)
    true_poses: np.ndarray = field(repr=False)
    mapper: Mapper | None = field(default=None, repr=False)

    def summary(self) -> dict:
        return {
            k: getattr(self, k)
            for k in self.__dataclass_fields__
            if k not in ("map", "truth", "poses", "true_poses", "mapper")
        }


def run_mapping(
    seed: int = 0,
    layout: RowLayout = DEFAULT_ROWS,
    resolution: float = MAP_RESOLUTION,
    cruise: float = 0.4,
) -> MappingResult:
    """Map the greenhouse of ``seed`` by driving its survey route from the dock."""
    t0 = time.perf_counter()
    scene = sample_row_scene(seed, layout)
    with RowWorld(scene) as world:
        io = RowIO(world)
        odo = _Odometry(io)
        mapper = Mapper(np.zeros(3), io.lidar)  # the map frame M: the base at the dock
        follow = WaypointFollower(in_dock_frame(survey_route(layout), layout), cruise=cruise)
        belief = np.zeros(3)
        odo_at_scan = odo.pose.copy()
        truth_poses, odo_poses = [], []
        for _ in range(DOCK_SCANS):  # scans standing at the dock, where the robot knows its pose
            mapper.update(np.zeros(3), _standing_scan(io).ranges)
            truth_poses.append(relative(scene.dock, world.pose))  # the truth in M, scoring only
            odo_poses.append(odo.update().copy())  # dead reckoning from the dock: also in M
        limit = WAYPOINT_TIMEOUT_S * len(follow.waypoints)
        while not follow.done and io.time < limit:
            scan = io.drive(*follow.command(belief))
            odo_now = odo.update()
            if scan is not None:
                pose = mapper.update(relative(odo_at_scan, odo_now), scan.ranges)
                odo_at_scan = odo_now.copy()
                belief = pose
                truth_poses.append(relative(scene.dock, world.pose))  # scoring only
                odo_poses.append(odo_now.copy())
            else:
                belief = compose(mapper.pose, relative(odo_at_scan, odo_now))
        online = np.asarray(mapper.poses)
        mapper.refine()
        m = mapper.map(resolution, bounds=_bounds(layout))
        truth = true_occupancy(scene, m.origin, m.shape, m.resolution, io.lidar.height)
        interior = _interior_in_map(scene)
        est = np.asarray(mapper.poses)
        tru = np.asarray(truth_poses)
        err = np.linalg.norm(est[:, :2] - tru[:, :2], axis=1)
        odo_err = np.linalg.norm(np.asarray(odo_poses)[:, :2] - tru[:, :2], axis=1)
        online_err = np.linalg.norm(online[:, :2] - tru[:, :2], axis=1)
        return MappingResult(
            seed=scene.seed,
            iou=map_iou(m, truth, interior),
            iou_observed=map_iou(m, truth, interior, observed_only=True),
            trajectory_rmse_m=float(np.sqrt(np.mean(err**2))),
            trajectory_max_m=float(err.max()),
            odometry_rmse_m=float(np.sqrt(np.mean(odo_err**2))),
            online_rmse_m=float(np.sqrt(np.mean(online_err**2))),
            scans=len(est),
            distance_m=world.distance,
            sim_time_s=io.time,
            wall_time_s=time.perf_counter() - t0,
            completed=follow.done,
            map=m,
            truth=truth,
            poses=est,
            true_poses=tru,
            mapper=mapper,
        )


def _bounds(layout: RowLayout, margin: float = 0.3) -> tuple[float, float, float, float]:
    """The map's extent in M: the greenhouse's drawing (its wall) seen from the drawing's dock,
    plus a margin -- the robot is told how big the house is, not what is in it."""
    x0, y0, x1, y1 = layout.interior
    t = layout.wall_thickness + margin
    corners = in_dock_frame([[x0 - t, y0 - t], [x1 + t, y1 + t]], layout)
    return (*corners.min(axis=0), *corners.max(axis=0))


def _interior_in_map(scene) -> np.ndarray:
    """The wall's inner faces ``(4, 2)`` corners in M (the real dock's frame), for scoring."""
    x0, y0, x1, y1 = scene.layout.interior
    return points_to(inverse(scene.dock), [[x0, y0], [x1, y0], [x1, y1], [x0, y1]])


@dataclass
class LocalisationResult:
    """The localisation drive's outcome: position errors along the row (``rmse_m``,
    ``max_error_m``: every scan with the base between the row's ends, once the particles'
    spread is below :data:`CONVERGED_SPREAD_M`); ``errors_m`` has every scan's."""

    seed: int
    scene_seed: int
    particles: int
    rmse_m: float
    max_error_m: float
    heading_rmse_deg: float
    converged_after_s: float
    scans: int
    update_ms: float
    distance_m: float
    sim_time_s: float
    wall_time_s: float
    completed: bool
    errors_m: np.ndarray = field(repr=False)

    def summary(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__ if k != "errors_m"}


#: Scans the filter takes standing still at the start of the localisation drive.
SETTLE_SCANS = 20
#: Localisation counts as converged once the particles' spread is below this (m, 1 sigma).
CONVERGED_SPREAD_M = 0.05


def run_localisation(
    m: OccupancyMap,
    scene_seed: int,
    seed: int = 0,
    layout: RowLayout = DEFAULT_ROWS,
    path: int = 1,
    particles: int = 500,
    guess_error=(0.3, -0.2, 0.15),
    global_start: bool = False,
    cruise: float = 0.4,
) -> LocalisationResult:
    """Drive down path ``path`` and back in the greenhouse of ``scene_seed`` (the one ``m`` was
    made in), localising in ``m``; ``seed`` seeds the drive's wheels, lidar and particles.

    The base starts at the near end of the path; the filter starts about a guess ``guess_error``
    (dx, dy, dtheta) away from the truth (or, with ``global_start``, with no guess at all).
    The errors are scored along the row (see :class:`LocalisationResult`); the truth (the
    base's pose in the map frame M) is read after each update, for the score only.
    """
    if not 0 <= path <= layout.n_rows:
        raise ConfigurationError(f"path must be in [0, {layout.n_rows}], got {path}")
    t0 = time.perf_counter()
    scene = sample_row_scene(scene_seed, layout)
    y = float(layout.path_y[path])
    start_W = (-0.5 * layout.headland, y, 0.0)
    far = layout.row_length + 0.3 * layout.far_headland
    route = in_dock_frame([(0.0, y), (far, y), (0.0, y), (start_W[0], y)], layout)
    noise_seed = int(np.random.SeedSequence([as_seed(seed), 3]).generate_state(1)[0])
    with RowWorld(scene, start=start_W, noise_seed=noise_seed) as world:
        io = RowIO(world)
        odo = _Odometry(io)
        field_ = LikelihoodField(m)
        pf = ParticleFilter(field_, n=particles, seed=noise_seed)
        start_M = relative(scene.dock, world.pose)  # the truth in M: scoring and the guess only
        if global_start:  # where the first scan fits (a lattice search over the free cells)
            pf.init_global(world.scan().ranges)
        else:
            pf.init_gaussian(start_M + np.asarray(guess_error), (0.2, 0.2, 0.1))
        follow = WaypointFollower(route, cruise=cruise)
        odo_at_scan = odo.pose.copy()
        for _ in range(SETTLE_SCANS):  # a few scans standing still at the start
            pf.update(np.zeros(3), world.scan().ranges)
        belief, _ = pf.estimate()
        errors, times, spread, heading, in_row = [], [], [], [], []
        pf_time = []
        limit = WAYPOINT_TIMEOUT_S * len(route)
        while not follow.done and io.time < limit:
            scan = io.drive(*follow.command(belief))
            odo_now = odo.update()
            if scan is None:
                continue
            t = time.perf_counter()
            pf.update(relative(odo_at_scan, odo_now), scan.ranges)
            pf_time.append(time.perf_counter() - t)
            odo_at_scan = odo_now.copy()
            belief, cov = pf.estimate()
            truth = relative(scene.dock, world.pose)  # scoring only
            in_row.append(0.0 <= world.pose[0] <= layout.row_length)  # scoring only
            errors.append(float(np.hypot(*(belief[:2] - truth[:2]))))
            heading.append(float(np.degrees(abs(wrap_angle(belief[2] - truth[2])))))
            spread.append(float(np.sqrt(max(cov[0, 0], cov[1, 1]))))
            times.append(io.time)
        e = np.asarray(errors)
        # scored along the row (the base between the row's ends), once the filter is sure of
        # itself; the convergence time is reported
        sure = np.flatnonzero(np.asarray(spread) < CONVERGED_SPREAD_M)
        k = int(sure[0]) if len(sure) else len(e)
        scored = np.asarray(in_row, dtype=bool) & (np.arange(len(e)) >= k)
        after = e[scored]
        head = np.asarray(heading)[scored]
        return LocalisationResult(
            seed=as_seed(seed),
            scene_seed=scene.seed,
            particles=particles,
            rmse_m=float(np.sqrt(np.mean(after**2))) if len(after) else float("inf"),
            max_error_m=float(after.max()) if len(after) else float("inf"),
            heading_rmse_deg=float(np.sqrt(np.mean(head**2))) if len(after) else float("inf"),
            converged_after_s=float(times[k]) if len(after) else float("inf"),
            scans=len(e),
            update_ms=1e3 * float(np.median(pf_time)) if pf_time else 0.0,
            distance_m=world.distance,
            sim_time_s=io.time,
            wall_time_s=time.perf_counter() - t0,
            completed=follow.done,
            errors_m=e,
        )
