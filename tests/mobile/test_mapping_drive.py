"""The scan matcher and the mapper in an analytic room; the survey drives' follower."""

import numpy as np
import pytest

from labkit.errors import ConfigurationError, ShapeError
from labkit.mobile.drive import WaypointFollower
from labkit.mobile.grid import OCCUPIED
from labkit.mobile.lidar import LidarSpec
from labkit.mobile.mapping import Mapper, ScanMatcher, averaged_map, scan_normals, smooth_poses
from labkit.mobile.odometry import DiffDriveSpec, integrate, wheel_speeds_from_twist
from labkit.mobile.se2 import compose, points_to, relative

from .conftest import room_ranges


def test_normals_of_a_wall_face_the_lidar():
    spec = LidarSpec()
    pose = np.array([3.0, 2.0, 0.0])
    pts, nrm = scan_normals(room_ranges(pose, spec), spec.angles)
    right = (np.abs(pts[:, 0] - 3.0) < 1e-6) & (np.abs(pts[:, 1]) < 1.0)  # the wall x = 6
    assert right.sum() > 50
    np.testing.assert_allclose(nrm[right], [[-1.0, 0.0]] * right.sum(), atol=1e-9)
    assert np.all(np.isfinite(nrm))


def test_the_matcher_recovers_a_known_offset():
    spec = LidarSpec()
    truth = np.array([2.6, 1.9, 0.3])
    pts, nrm = scan_normals(room_ranges(np.array([2.0, 2.0, 0.0]), spec), spec.angles)
    m = ScanMatcher()
    m.set_map(points_to([2.0, 2.0, 0.0], pts), nrm)
    pts2, nrm2 = scan_normals(room_ranges(truth, spec), spec.angles)
    more = points_to(truth, pts2)
    m.set_map(np.vstack([m.map_points, more]), np.vstack([m.map_normals, nrm2 @ _rot(truth[2]).T]))
    guess = truth + [0.06, -0.05, 0.02]
    pose, n = m.match(guess, pts2, prior_sigma=(1.0, 1.0, 1.0))
    assert n > 300
    np.testing.assert_allclose(pose, truth, atol=2e-3)


def _rot(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s], [s, c]])


def test_the_matcher_needs_a_map():
    with pytest.raises(ConfigurationError, match="set_map"):
        ScanMatcher().match([0, 0, 0], np.zeros((5, 2)))


def test_the_mapper_beats_its_odometry_in_the_room():
    """A drive whose odometry over-reads by 3 %: the mapper's poses stay near the truth, and
    its grid marks a box's face occupied."""
    spec = LidarSpec()
    rng = np.random.default_rng(0)
    truth = np.array([1.0, 2.2, 0.0])
    mapper = Mapper(truth, spec)
    mapper.update(np.zeros(3), room_ranges(truth, spec, rng))
    err_map, err_odo = [], []
    odo = truth.copy()
    for k in range(40):
        delta = np.array([0.05, 0.0, 0.03 * np.sin(k / 6)])
        truth = compose(truth, delta)
        read = delta * [1.03, 1.0, 1.0]
        odo = compose(odo, read)
        est = mapper.update(read, room_ranges(truth, spec, rng))
        err_map.append(np.hypot(*(est[:2] - truth[:2])))
        err_odo.append(np.hypot(*(odo[:2] - truth[:2])))
    assert max(err_map) < 0.01 < 0.05 < err_odo[-1]
    m = mapper.grid(0.05, bounds=(-0.3, -0.3, 6.3, 4.3)).to_map()
    i, j = m.cells_of([[4.8 - 0.15 + 0.01, 1.2]])[0]  # just inside the small box's left face
    assert m.state[i, j] == OCCUPIED
    fine = mapper.map(0.05, bounds=(-0.3, -0.3, 6.3, 4.3))  # laid at 1 cm, pooled to 5 cm
    assert fine.shape == m.shape and fine.origin == m.origin and fine.resolution == 0.05
    assert fine.state[i, j] == OCCUPIED
    assert mapper.grid(0.05, bounds=(-0.3, -0.3, 6.3, 4.3), subcells=5).resolution == 0.01
    with pytest.raises(ConfigurationError, match="subcells"):
        mapper.grid(0.05, subcells=0)


def test_the_follower_reaches_every_waypoint():
    base = DiffDriveSpec()
    wp = [[2.0, 0.0], [2.0, 1.5], [0.0, 1.5]]
    f = WaypointFollower(wp)
    pose, dt = np.zeros(3), 0.02
    for _ in range(3000):
        if f.done:
            break
        v, w = f.command(pose)
        vl, vr = wheel_speeds_from_twist(v, w, base.track)
        pose = integrate(pose, vl * dt, vr * dt, base)
    assert f.done and np.hypot(*(pose[:2] - wp[-1])) <= f.tolerance
    with pytest.raises(ShapeError):
        WaypointFollower([1.0, 2.0])


def test_relative_is_what_the_odometry_reports():
    a, b = np.array([1.0, 1.0, 0.5]), np.array([1.5, 1.2, 0.7])
    np.testing.assert_allclose(compose(a, relative(a, b)), b, atol=1e-12)


def test_the_averaged_map_lies_on_the_wall_not_across_its_band():
    """Returns off a wall with the lidar's noise: the averaged map's points sit on the wall
    (each square's mean alone would spread over the noise's band) with normals across it."""
    rng = np.random.default_rng(1)
    x = rng.uniform(0.0, 3.0, 20000)
    wall = np.column_stack([x, 0.5 + 0.015 * rng.standard_normal(len(x))])

    def spread(neighbours):
        pts, nrm = averaged_map(wall, neighbours=neighbours)
        mid = (pts[:, 0] > 0.3) & (pts[:, 0] < 2.7)
        return np.sqrt(np.mean((pts[mid, 1] - 0.5) ** 2)), np.abs(nrm[mid, 1]).min()

    means_alone, _ = spread(1)  # one neighbour: each square's mean, not moved
    on_wall, normal_y = spread(16)
    assert on_wall < 0.3 * means_alone and on_wall < 0.3 * 0.015
    assert normal_y > 0.9


def test_smoothing_takes_the_jitter_out_of_the_matches():
    """Matches with 3 mm and 0.06 degree of independent noise along a gentle arc, odometry
    exact: the pose graph is several times nearer the truth than the matches; the fixed first
    pose stays."""
    rng = np.random.default_rng(2)
    truth = [np.zeros(3)]
    for _ in range(300):
        truth.append(compose(truth[-1], [0.04, 0.0, 0.002]))
    truth = np.asarray(truth)
    deltas = np.vstack([np.zeros(3), relative(truth[:-1], truth[1:])])
    z = truth + rng.normal(0.0, [0.003, 0.003, 0.001], truth.shape)
    z[0] = truth[0]
    x = smooth_poses(z, deltas, fixed=1)
    err = lambda p: np.sqrt(np.mean(np.sum((p[:, :2] - truth[:, :2]) ** 2, axis=1)))  # noqa: E731
    assert err(x) < 0.4 * err(z)
    np.testing.assert_array_equal(x[0], truth[0])


def test_refining_the_room_survey_keeps_the_dock_and_gets_nearer_the_truth():
    """Five scans standing at the start, then a drive whose odometry over-reads by 3 %: the
    standing scans are taken at the start pose, and the refined poses are nearer the truth
    than the online ones."""
    spec = LidarSpec()
    rng = np.random.default_rng(3)
    start = np.array([1.0, 2.2, 0.0])
    mapper = Mapper(start, spec)
    for _ in range(5):
        mapper.update(np.zeros(3), room_ranges(start, spec, rng))
    truth, poses = start.copy(), [start] * 5
    for k in range(60):
        delta = np.array([0.05, 0.0, 0.03 * np.sin(k / 6)])
        truth = compose(truth, delta)
        poses.append(truth)
        mapper.update(delta * [1.03, 1.0, 1.0], room_ranges(truth, spec, rng))
    assert mapper.docked == 5
    online = np.asarray(mapper.poses)
    refined = mapper.refine(passes=2)
    np.testing.assert_array_equal(refined[:5], [start] * 5)
    err = lambda p: np.sqrt(np.mean(np.sum((p[:, :2] - np.asarray(poses)[:, :2]) ** 2, 1)))  # noqa: E731
    assert err(refined) < err(online)
