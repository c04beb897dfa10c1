"""Forward kinematics (eqs. 1-7): hand-written poses, the literal eq. (3) product, batching."""

import numpy as np
import pytest

from labkit.errors import JointLimitError, NonFiniteError, ShapeError
from labkit.kinematics import SEED_ARM as arm
from labkit.kinematics import (
    angle_between,
    inverse_transform,
    link_transform_modified,
    rot_x,
    rot_z,
    rotvec_from_matrix,
    trans,
)

d1, d2, d3, d4, d5 = arm.d1, arm.d2, arm.d3, arm.d4, arm.d5


def eq3_matrices(q):
    """The seven matrices of eq. (3), typed in from the paper (they hold as printed)."""
    c = np.cos(q)
    s = np.sin(q)
    c1, c2, c3, c4, c5, c6 = c
    s1, s2, s3, s4, s5, s6 = s
    return [
        np.array([[c1, -s1, 0, 0], [s1, c1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]),
        np.array([[c2, -s2, 0, d1], [0, 0, -1, 0], [s2, c2, 0, 0], [0, 0, 0, 1]]),
        np.array([[c3, -s3, 0, d2], [s3, c3, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]),
        np.array([[-c4, s4, 0, d3], [0, 0, -1, -d4], [-s4, -c4, 0, 0], [0, 0, 0, 1]]),
        np.array([[-c5, s5, 0, 0], [0, 0, -1, 0], [-s5, -c5, 0, 0], [0, 0, 0, 1]]),
        np.array([[c6, -s6, 0, 0], [0, 0, -1, 0], [s6, c6, 0, 0], [0, 0, 0, 1]]),
        np.array([[0, -1, 0, 0], [1, 0, 0, 0], [0, 0, 1, d5], [0, 0, 0, 1]]),
    ]


def test_fk_zero_pose_by_hand():
    # q = 0: upper arm along x0, forearm hanging down, flange z pointing down (eq. 6 at 0)
    expected = np.array([[1, 0, 0, d1 + d2 + d3], [0, -1, 0, 0], [0, 0, -1, -d4], [0, 0, 0, 1.0]])
    np.testing.assert_allclose(arm.fk(np.zeros(6)), expected, atol=1e-15)
    tool = expected @ np.array([[0, -1, 0, 0], [1, 0, 0, 0], [0, 0, 1, d5], [0, 0, 0, 1.0]])
    np.testing.assert_allclose(arm.fk_tool(np.zeros(6)), tool, atol=1e-15)
    assert arm.fk_tool(np.zeros(6))[2, 3] == pytest.approx(-d4 - d5)


def test_fk_arm_stretched_along_y_by_hand():
    # q1 = 90 deg, q3 = 90 deg: the whole arm points along +y, forearm straight and level
    q = np.array([np.pi / 2, 0, np.pi / 2, 0, 0, 0])
    expected = np.array([[0, 1, 0, 0], [0, 0, 1, d1 + d2 + d4], [1, 0, 0, d3], [0, 0, 0, 1.0]])
    np.testing.assert_allclose(arm.fk(q), expected, atol=1e-15)


def test_fk_equals_literal_product_of_eq3():
    rng = np.random.default_rng(0)
    for q in rng.uniform(-np.pi, np.pi, size=(200, 6)):
        Ms = eq3_matrices(q)
        T_06 = Ms[0] @ Ms[1] @ Ms[2] @ Ms[3] @ Ms[4] @ Ms[5]
        np.testing.assert_allclose(arm.fk(q), T_06, atol=1e-14)
        np.testing.assert_allclose(arm.fk_tool(q), T_06 @ Ms[6], atol=1e-14)


def test_fk_equals_numpy_reference_in_batches():
    q = arm.random_joints(3000, seed=1)  # above the parallel threshold
    np.testing.assert_allclose(arm.fk(q), arm.dh.fk_reference(q), atol=1e-14)
    np.testing.assert_allclose(arm.fk_tool(q), arm.dh.fk_reference(q, tool=True), atol=1e-14)
    # leading axes are kept, and one pose equals its row of the batch bit for bit
    assert arm.fk(q.reshape(30, 100, 6)).shape == (30, 100, 4, 4)
    np.testing.assert_array_equal(arm.fk(q[17]), arm.fk(q)[17])


def test_modified_dh_is_rx_tx_rz_tz():
    a, alpha, d, th = 0.3, 0.7, -0.2, 1.1
    np.testing.assert_allclose(
        link_transform_modified(a, alpha, d, th),
        rot_x(alpha) @ trans(a) @ rot_z(th) @ trans(z=d),
        atol=1e-15,
    )


@pytest.mark.parametrize(
    "q, err, msg",
    [
        (np.zeros(5), ShapeError, r"expected q of shape \(\.\.\., 6\), got \(5,\)"),
        (np.zeros((3, 7)), ShapeError, "got \\(3, 7\\)"),
        ([0, 0, np.nan, 0, 0, 0], NonFiniteError, "NaN"),
        (None, ShapeError, "got None"),
        ("abc", ShapeError, "numeric"),
    ],
)
def test_fk_bad_input(q, err, msg):
    with pytest.raises(err, match=msg):
        arm.fk(q)


@pytest.mark.parametrize(
    "call, err, msg",
    [
        (
            lambda: rotvec_from_matrix(np.eye(4)),
            ShapeError,
            r"expected R of shape \(\.\.\., 3, 3\), got \(4, 4\)",
        ),
        (lambda: rotvec_from_matrix(np.full((3, 3), np.nan)), NonFiniteError, "R contains NaN"),
        (
            lambda: angle_between(np.eye(3), np.zeros(3)),
            ShapeError,
            r"expected R_b of shape \(\.\.\., 3, 3\)",
        ),
        (
            lambda: angle_between(np.zeros((2, 3, 3)), np.zeros((5, 3, 3))),
            ShapeError,
            "do not broadcast: pass one rotation",
        ),
        (
            lambda: inverse_transform(np.eye(3)),
            ShapeError,
            r"expected T of shape \(\.\.\., 4, 4\), got \(3, 3\)",
        ),
        (lambda: inverse_transform(None), ShapeError, "got None"),
    ],
)
def test_rotation_and_transform_helpers_bad_input(call, err, msg):
    with pytest.raises(err, match=msg):
        call()


def test_random_joints_rejects_a_margin_wider_than_a_joint():
    half = (arm.q_max - arm.q_min) / 2
    j = int(np.argmin(half))
    assert arm.random_joints(10, margin=half[j]).shape == (10, 6)  # the largest margin allowed
    with pytest.raises(JointLimitError, match=rf"more than half of joint {j + 1}'s range.*at most"):
        arm.random_joints(10, margin=half[j] + 1e-6)
