"""The scan matcher and the mapper in an analytic room; the survey drives' follower."""

import numpy as np
import pytest

from labkit.errors import ConfigurationError, ShapeError
from labkit.mobile.drive import WaypointFollower
from labkit.mobile.grid import OCCUPIED
from labkit.mobile.lidar import LidarSpec
from labkit.mobile.mapping import Mapper, ScanMatcher, scan_normals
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
