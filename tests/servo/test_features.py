"""Interaction matrix: checked against finite differences of the projection (C&H 2006 eq. 11)."""

import numpy as np
import pytest

from labkit.errors import ProjectionError, ShapeError
from labkit.kinematics.dh import inverse_transform, pose_from_rotation_translation
from labkit.kinematics.rotations import matrix_from_rotvec
from labkit.servo.features import (
    interaction_matrix,
    normalised_from_pixel,
    pixel_from_normalised,
    pixel_interaction_matrix,
    square_target,
)

K = np.array([[600.0, 0.0, 320.0], [0.0, 580.0, 240.0], [0.0, 0.0, 1.0]])


def _moved(P, twist, h):
    """Points P (N, 3) seen from a camera displaced by the twist * h (pose T_C C')."""
    T = pose_from_rotation_translation(matrix_from_rotvec(twist[3:] * h), twist[:3] * h)
    Ti = inverse_transform(T)
    return P @ Ti[:3, :3].T + Ti[:3, 3]


@pytest.fixture
def points():
    rng = np.random.default_rng(3)
    return np.column_stack([rng.uniform(-0.2, 0.2, (7, 2)), rng.uniform(0.3, 1.5, 7)])


def test_interaction_matrix_matches_finite_differences(points):
    rng = np.random.default_rng(4)
    L = interaction_matrix(points[:, :2] / points[:, 2:], points[:, 2])
    for _ in range(5):
        v = rng.normal(size=6)
        h = 1e-6
        xp = _moved(points, v, h)
        xm = _moved(points, v, -h)
        dx = ((xp[:, :2] / xp[:, 2:]) - (xm[:, :2] / xm[:, 2:])).ravel() / (2 * h)
        np.testing.assert_allclose(L @ v, dx, rtol=1e-6, atol=1e-8)


def test_pixel_interaction_matrix_matches_finite_differences(points):
    uv = pixel_from_normalised(points[:, :2] / points[:, 2:], K)
    Lu = pixel_interaction_matrix(uv, points[:, 2], K)
    v = np.array([0.1, -0.2, 0.05, 0.3, 0.1, -0.4])
    h = 1e-6
    up = pixel_from_normalised(_moved(points, v, h)[:, :2] / _moved(points, v, h)[:, 2:], K)
    um = pixel_from_normalised(_moved(points, v, -h)[:, :2] / _moved(points, v, -h)[:, 2:], K)
    np.testing.assert_allclose(Lu @ v, (up - um).ravel() / (2 * h), rtol=1e-6, atol=1e-6)


def test_stacked_shapes_and_batch_equals_loop(points):
    xy = np.stack([points[:, :2] / points[:, 2:], points[:, :2] / points[:, 2:] * 0.5])
    Z = np.stack([points[:, 2], 2 * points[:, 2]])
    L = interaction_matrix(xy, Z)
    assert L.shape == (2, 14, 6)
    np.testing.assert_array_equal(L[1], interaction_matrix(xy[1], Z[1]))
    assert interaction_matrix(xy[0], 1.0).shape == (14, 6)  # a constant depth broadcasts


def test_bad_input_is_a_typed_error():
    with pytest.raises(ProjectionError, match="in front of the camera"):
        interaction_matrix([[0.0, 0.0]], -1.0)
    with pytest.raises(ShapeError):
        interaction_matrix([0.0, 0.0], 1.0)


def test_normalised_and_pixel_are_inverse():
    uv = np.array([[10.0, 20.0], [600.0, 400.0]])
    np.testing.assert_allclose(pixel_from_normalised(normalised_from_pixel(uv, K), K), uv)


def test_square_target_is_a_square():
    sq = square_target(0.05)
    d = np.linalg.norm(np.roll(sq, -1, axis=0) - sq, axis=1)
    np.testing.assert_allclose(d, 0.05)
    assert np.allclose(sq.mean(axis=0), 0)
