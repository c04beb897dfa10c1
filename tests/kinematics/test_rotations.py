"""Rotations: quaternions against hand-worked ones and PyBullet's, slerp, wraps, compiled twins."""

from __future__ import annotations

import math

import numpy as np
import pybullet
import pytest

from labkit.errors import ConfigurationError, NonFiniteError, NotARotationError, ShapeError
from labkit.kinematics import rot_x, rot_z
from labkit.kinematics.rotations import (
    angle_between,
    matrix_from_quat_xyzw,
    matrix_from_rotvec,
    quat_xyzw_from_matrix,
    rotvec_from_matrix,
    slerp,
    wrap_angle,
)
from labkit.kinematics.urdf import matrix_from_rpy

H = math.sqrt(0.5)
#: (rotation, its quaternion (x, y, z, w) with w >= 0), worked by hand from
#: q = (sin(theta/2) n, cos(theta/2)).
HAND_WORKED = [
    (np.eye(3), [0.0, 0.0, 0.0, 1.0]),
    # a quarter turn about z: x -> y, y -> -x
    ([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]], [0.0, 0.0, H, H]),
    # a half turn about x: y -> -y, z -> -z (w = 0: the case the trace formula divides by zero)
    ([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]], [1.0, 0.0, 0.0, 0.0]),
    # a half turn about (1, -1, 0)/sqrt(2): x -> -y, y -> -x, z -> -z
    ([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]], [H, -H, 0.0, 0.0]),
    # a third of a turn about (1, 1, 1)/sqrt(3): x -> y -> z -> x; sin(60 deg)/sqrt(3) = 1/2
    ([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], [0.5, 0.5, 0.5, 0.5]),
    # a quarter turn about -y: x -> z, z -> -x
    ([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]], [0.0, -H, 0.0, H]),
]


def random_rotations(n: int, seed: int) -> np.ndarray:
    """``n`` rotations (n, 3, 3): random axes, angles uniform in [0, pi], half turns included."""
    rng = np.random.default_rng(seed)
    axis = rng.normal(size=(n, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    angle = rng.uniform(0.0, np.pi, size=(n, 1))
    angle[: n // 10] = np.pi  # exact half turns, where w = 0
    return matrix_from_rotvec(axis * angle)


@pytest.mark.parametrize("R, q", HAND_WORKED)
def test_quaternions_worked_by_hand(R, q):
    np.testing.assert_allclose(quat_xyzw_from_matrix(R), q, atol=1e-15)
    np.testing.assert_allclose(matrix_from_quat_xyzw(q), R, atol=1e-15)


def test_quaternions_agree_with_pybullet():
    """PyBullet is the oracle for the (x, y, z, w) order and the formula's signs: its quaternion of
    roll, pitch, yaw (URDF's convention, matrix_from_rpy) and its matrix of a quaternion."""
    rng = np.random.default_rng(11)
    rpy = rng.uniform(-np.pi, np.pi, size=(300, 3)) * [1.0, 0.5, 1.0]
    q_bullet = np.array([pybullet.getQuaternionFromEuler(r.tolist()) for r in rpy])
    q = quat_xyzw_from_matrix(matrix_from_rpy(rpy))
    same_sign = np.where(np.sum(q * q_bullet, axis=1, keepdims=True) < 0, -q_bullet, q_bullet)
    np.testing.assert_allclose(q, same_sign, atol=1e-9)
    R_bullet = np.array(
        [np.reshape(pybullet.getMatrixFromQuaternion(x.tolist()), (3, 3)) for x in q]
    )
    np.testing.assert_allclose(matrix_from_quat_xyzw(q), R_bullet, atol=1e-9)


def test_quaternions_match_meshcats_and_survive_half_turns():
    """meshcat's transformations (Gohlke's, (w, x, y, z) order) as a second, independent oracle."""
    from labkit.viz._meshcat import meshcat

    tf = meshcat.transformations
    R = random_rotations(250, seed=7)
    q = quat_xyzw_from_matrix(R)
    ref = np.array(
        [tf.quaternion_from_matrix(np.pad(r, (0, 1)) + np.diag([0, 0, 0, 1.0])) for r in R]
    )
    ref = ref[:, [1, 2, 3, 0]]
    same = np.minimum(np.abs(q - ref).max(axis=1), np.abs(q + ref).max(axis=1))
    assert same.max() < 1e-9


def test_quaternion_round_trip_in_batches():
    R = random_rotations(240, seed=3).reshape(4, 5, 12, 3, 3)
    q = quat_xyzw_from_matrix(R)
    assert q.shape == (4, 5, 12, 4)
    np.testing.assert_allclose(np.linalg.norm(q, axis=-1), 1.0, atol=1e-15)
    assert (q[..., 3] >= 0).all()
    np.testing.assert_allclose(matrix_from_quat_xyzw(q), R, atol=1e-14)
    # q and -q are one rotation
    np.testing.assert_array_equal(matrix_from_quat_xyzw(-q), matrix_from_quat_xyzw(q))


@pytest.mark.parametrize(
    "call, err, msg",
    [
        (lambda: quat_xyzw_from_matrix(np.eye(4)), ShapeError, r"R of shape \(\.\.\., 3, 3\)"),
        (lambda: quat_xyzw_from_matrix(np.full((3, 3), np.nan)), NonFiniteError, "R contains NaN"),
        (lambda: matrix_from_quat_xyzw([0.0, 0.0, 1.0]), ShapeError, r"q of shape \(\.\.\., 4\)"),
        (lambda: matrix_from_quat_xyzw([0.0, np.inf, 0.0, 1.0]), NonFiniteError, "q contains"),
        (
            lambda: matrix_from_quat_xyzw([[0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 0.0]]),
            NotARotationError,
            r"q\[1\] is not a unit quaternion: \|q\| = 0; divide it",
        ),
        (lambda: slerp(np.eye(3)[None], np.eye(3), 0.5), ShapeError, "two single rotations"),
        (lambda: wrap_angle(1.0, period=0.0), ConfigurationError, "period"),
    ],
)
def test_bad_input_raises_typed_errors(call, err, msg):
    with pytest.raises(err, match=msg):
        call()


def test_slerp():
    R0 = rot_x(0.4)[:3, :3]
    R1 = R0 @ rot_z(2.0)[:3, :3]
    R = slerp(R0, R1, np.linspace(0, 1, 5))
    assert np.allclose(R[0], R0, atol=1e-14) and np.allclose(R[-1], R1, atol=1e-14)
    assert np.allclose(R[2], R0 @ rot_z(1.0)[:3, :3], atol=1e-14)
    # almost a half turn: still the shortest way, still reaches the end
    R2 = R0 @ rot_z(np.pi - 1e-9)[:3, :3]
    assert np.allclose(slerp(R0, R2, 1.0), R2, atol=1e-8)
    # within 1e-6 rad of a half turn the axis comes from R + I, its sign from R - R^T
    for angle in (np.pi - 1e-7, -(np.pi - 1e-7)):
        R4 = R0 @ rot_z(angle)[:3, :3]
        assert np.allclose(slerp(R0, R4, 0.5), R0 @ rot_z(angle / 2)[:3, :3], atol=1e-6)
    # exactly a half turn: either way round is shortest; it must still end at R3
    R3 = R0 @ rot_x(np.pi)[:3, :3]
    assert np.allclose(slerp(R0, R3, 1.0), R3, atol=1e-12)
    half = slerp(R0, R3, 0.5)
    assert any(
        np.allclose(half, R0 @ rot_x(a)[:3, :3], atol=1e-12) for a in (np.pi / 2, -np.pi / 2)
    )
    # constant angular speed about one fixed axis: equal steps between samples
    steps = [angle_between(R[k], R[k + 1]) for k in range(4)]
    np.testing.assert_allclose(steps, 0.5, atol=1e-14)


# -- angle wrapping -----------------------------------------------------------------------------
def test_wrap_angle_lands_in_one_period_and_keeps_the_angle():
    rng = np.random.default_rng(5)
    theta = np.concatenate([rng.uniform(-30.0, 30.0, 5000), np.pi * np.arange(-7, 8)])
    for include_upper, inside in (
        (False, lambda w: (w >= -np.pi) & (w < np.pi)),
        (True, lambda w: (w > -np.pi) & (w <= np.pi)),
    ):
        w = wrap_angle(theta, include_upper=include_upper)
        assert w.shape == theta.shape and inside(w).all()
        turns = (theta - w) / (2 * np.pi)
        np.testing.assert_allclose(turns, np.round(turns), atol=1e-13)
    w = wrap_angle(theta, period=np.pi)  # axis directions: modulo pi
    assert ((w >= -np.pi / 2) & (w < np.pi / 2)).all()
    np.testing.assert_allclose(np.sin(2 * w), np.sin(2 * theta), atol=1e-12)


def test_wrap_angle_ends_of_the_range():
    assert wrap_angle(np.pi) == -np.pi and wrap_angle(-np.pi) == -np.pi
    assert wrap_angle(np.pi, include_upper=True) == np.pi
    assert wrap_angle(-np.pi, include_upper=True) == np.pi
    assert np.isnan(wrap_angle(np.nan))  # elementwise, like numpy: NaN stays NaN


def test_the_compiled_wrap_is_wrap_angle_bit_for_bit():
    """closed_form._wrap (numba, scalar) is the IK kernel's wrap_angle(include_upper=True)."""
    from labkit.kinematics.closed_form import _wrap

    rng = np.random.default_rng(9)
    theta = np.concatenate([rng.uniform(-40.0, 40.0, 3000), np.pi * np.arange(-9, 10)])
    compiled = np.array([_wrap(float(t)) for t in theta])
    np.testing.assert_array_equal(compiled, wrap_angle(theta, include_upper=True))


@pytest.mark.slow
def test_the_compiled_orientation_error_is_rotvec_from_matrix():
    """numeric._pose_error (numba) takes the orientation error as log(R_t R^T), as
    rotvec_from_matrix does, near 0 and near half turns included."""
    from labkit.kinematics.numeric import _pose_error

    R = random_rotations(300, seed=4)
    R[:20] = matrix_from_rotvec(np.random.default_rng(2).normal(size=(20, 3)) * 1e-8)
    T = np.tile(np.eye(4), (len(R), 1, 1))
    T[:, :3, :3] = R
    e = np.zeros(6)
    got = []
    for Tk in T:
        _pose_error(Tk, np.eye(3), np.zeros(3), e)
        got.append(e[3:].copy())
    expected = rotvec_from_matrix(np.swapaxes(R, -1, -2))  # log(I R^T)
    np.testing.assert_allclose(np.array(got), expected, atol=1e-12)
