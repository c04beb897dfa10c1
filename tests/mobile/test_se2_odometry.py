"""Planar poses and wheel odometry: round trips, hand-written poses, exact arcs."""

import numpy as np
import pytest

from labkit.mobile.odometry import (
    DiffDriveSpec,
    dead_reckoning,
    integrate,
    twist_from_wheel_speeds,
    wheel_speeds_from_twist,
    wheel_travel_from_ticks,
)
from labkit.mobile.se2 import compose, inverse, points_to, relative


def _matrix(p):
    c, s = np.cos(p[2]), np.sin(p[2])
    return np.array([[c, -s, p[0]], [s, c, p[1]], [0, 0, 1.0]])


def test_compose_agrees_with_3x3_matrices():
    rng = np.random.default_rng(1)
    a, b = rng.uniform(-3, 3, (50, 3)), rng.uniform(-3, 3, (50, 3))
    c = compose(a, b)
    for i in range(50):
        M = _matrix(a[i]) @ _matrix(b[i])
        np.testing.assert_allclose(c[i, :2], M[:2, 2], atol=1e-12)
        assert np.isclose(np.cos(c[i, 2]), M[0, 0]) and np.isclose(np.sin(c[i, 2]), M[1, 0])
        assert -np.pi <= c[i, 2] < np.pi


def test_inverse_and_relative_round_trip():
    rng = np.random.default_rng(2)
    a, b = rng.uniform(-3, 3, (20, 3)), rng.uniform(-3, 3, (20, 3))
    np.testing.assert_allclose(compose(a, inverse(a)), 0.0, atol=1e-12)
    np.testing.assert_allclose(compose(a, relative(a, b)), b, atol=1e-12)


def test_points_to_by_hand_and_per_particle():
    pose = np.array([1.0, 2.0, np.pi / 2])
    np.testing.assert_allclose(
        points_to(pose, [[1.0, 0.0], [0.0, 1.0]]), [[1, 3], [0, 2]], atol=1e-12
    )
    many = points_to(np.array([pose, [0, 0, 0.0]]), np.array([[1.0, 0.0]]))
    assert many.shape == (2, 1, 2)
    np.testing.assert_allclose(many[:, 0], [[1, 3], [1, 0]], atol=1e-12)


def test_one_wheel_turn_is_one_circumference():
    spec = DiffDriveSpec(wheel_radius=0.1, ticks_per_rev=1000)
    dl, dr = wheel_travel_from_ticks([1000, 500], spec)
    assert np.isclose(dl, 2 * np.pi * 0.1) and np.isclose(dr, np.pi * 0.1)


def test_an_arc_lands_on_its_circle():
    """Right wheel faster: a left turn on a circle of radius R = b/2 (v_r + v_l)/(v_r - v_l)."""
    spec = DiffDriveSpec(track=0.5)
    dl, dr = 0.9, 1.1  # one step: the exact arc, not a chord
    R = 0.5 / 2 * (dr + dl) / (dr - dl)
    p = integrate([0.0, 0.0, 0.0], dl, dr, spec)
    th = (dr - dl) / 0.5
    np.testing.assert_allclose(p, [R * np.sin(th), R * (1 - np.cos(th)), th], atol=1e-12)
    # the same arc in 100 small steps gives the same pose
    q = np.zeros(3)
    for _ in range(100):
        q = integrate(q, dl / 100, dr / 100, spec)
    np.testing.assert_allclose(q, p, atol=1e-12)


def test_dead_reckoning_over_many_drives_at_once():
    spec = DiffDriveSpec()
    rng = np.random.default_rng(3)
    ticks = rng.integers(0, 40, (3, 25, 2))
    out = dead_reckoning([0.0, 0.0, 0.0], ticks, spec)
    assert out.shape == (3, 26, 3)
    one = dead_reckoning([0.0, 0.0, 0.0], ticks[1], spec)
    np.testing.assert_allclose(out[1], one)


@pytest.mark.parametrize("v,w", [(0.5, 0.0), (0.0, 1.0), (0.3, -0.4)])
def test_twist_and_wheel_speeds_round_trip(v, w):
    vl, vr = wheel_speeds_from_twist(v, w, 0.46)
    assert np.allclose(twist_from_wheel_speeds(vl, vr, 0.46), (v, w))
