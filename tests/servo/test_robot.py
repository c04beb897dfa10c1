"""Camera twist -> tool twist -> joint velocities."""

import numpy as np
import pytest

from labkit.errors import ConfigurationError
from labkit.kinematics import SEED_ARM as arm
from labkit.kinematics.dh import inverse_transform, pose_from_rotation_translation
from labkit.kinematics.rotations import matrix_from_rotvec, rotvec_from_matrix
from labkit.servo.robot import (
    LIMIT_MARGIN,
    damped_pinv,
    joint_velocities_from_twist,
    orientation_hold,
    tool_twist_from_camera_twist,
)


def _step(T, twist_body, h):
    return T @ pose_from_rotation_translation(
        matrix_from_rotvec(twist_body[3:] * h), twist_body[:3] * h
    )


def test_damped_pinv_is_the_inverse_away_from_singularities_and_bounded_near_them():
    rng = np.random.default_rng(0)
    J = 0.3 * rng.normal(size=(5, 6, 6)) + 3 * np.eye(6)
    np.testing.assert_allclose(damped_pinv(J) @ J, np.broadcast_to(np.eye(6), (5, 6, 6)), atol=1e-9)
    Js = np.diag([1.0, 1.0, 1.0, 1.0, 1.0, 1e-6])
    assert np.abs(damped_pinv(Js)).max() < 100  # the plain inverse has 1e6


def test_joint_velocities_realise_the_twist():
    q = arm.random_joints(50, seed=1, margin=0.3)
    J = arm.jacobian(q, tool=True)
    ok = np.linalg.svd(J, compute_uv=False)[:, -1] > 0.1
    V = np.random.default_rng(2).normal(size=(50, 6)) * 0.01
    qd = joint_velocities_from_twist(arm, q, V)
    np.testing.assert_allclose(np.einsum("nij,nj->ni", J, qd)[ok], V[ok], atol=1e-9)


def test_speed_limits_scale_the_whole_vector_and_keep_its_direction():
    q = np.radians([0, 30, 120, 0, 60, 0])
    V = np.array([5.0, 0, 0, 0, 0, 2.0])
    qd = joint_velocities_from_twist(arm, q, V)
    assert np.all(np.abs(qd) <= arm.v_max + 1e-12)
    free = joint_velocities_from_twist(arm, q, V * 1e-3)
    np.testing.assert_allclose(qd / np.linalg.norm(qd), free / np.linalg.norm(free), atol=1e-9)


def test_a_joint_at_its_limit_stops_and_does_not_cross_it():
    q = np.radians([0, 30, 120, 0, 60, 0])
    q[5] = arm.q_max[5] - LIMIT_MARGIN
    J = arm.jacobian(q, tool=True)
    V = J @ np.array([0, 0, 0, 0, 0, 1.0])  # the twist joint 6 would make alone
    qd = joint_velocities_from_twist(arm, q, V, dt=0.04)
    assert qd[5] <= 1e-12
    with pytest.raises(ConfigurationError):
        joint_velocities_from_twist(arm, q, V, dt=0.0)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_eye_in_hand_tool_twist_moves_the_camera_as_asked(seed):
    rng = np.random.default_rng(seed)
    T_07 = pose_from_rotation_translation(
        matrix_from_rotvec(rng.normal(size=3)), rng.normal(size=3)
    )
    T_7C = pose_from_rotation_translation(
        matrix_from_rotvec(rng.normal(size=3) * 0.3), [0.0, 0.06, -0.02]
    )
    v_c = rng.normal(size=6)
    T_BC = T_07 @ T_7C
    V = tool_twist_from_camera_twist(v_c, T_BC, T_07[:3, 3], "eye_in_hand")
    h = 1e-6
    # the camera after a step of v_c (body frame), and the tool carried with it
    T_07_new = _step(T_BC, v_c, h) @ inverse_transform(T_7C)
    np.testing.assert_allclose((T_07_new[:3, 3] - T_07[:3, 3]) / h, V[:3], rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(
        rotvec_from_matrix(T_07_new[:3, :3] @ T_07[:3, :3].T) / h, V[3:], rtol=1e-4, atol=1e-5
    )


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_eye_to_hand_tool_twist_gives_the_same_relative_motion(seed):
    """Moving the target (with the tool) by the returned twist changes what the fixed camera
    sees exactly as moving the camera by v_c in front of a still target would."""
    rng = np.random.default_rng(seed)
    T_BC = pose_from_rotation_translation(
        matrix_from_rotvec(rng.normal(size=3)), rng.normal(size=3)
    )
    T_07 = pose_from_rotation_translation(
        matrix_from_rotvec(rng.normal(size=3)), rng.normal(size=3)
    )
    P_7 = rng.normal(size=(4, 3)) * 0.05
    v_c = rng.normal(size=6)
    V = tool_twist_from_camera_twist(v_c, T_BC, T_07[:3, 3], "eye_to_hand")
    h = 1e-6
    T_07_new = pose_from_rotation_translation(
        matrix_from_rotvec(V[3:] * h) @ T_07[:3, :3], T_07[:3, 3] + V[:3] * h
    )

    def seen(T):
        return (inverse_transform(T_BC) @ T @ np.c_[P_7, np.ones(4)].T).T[:, :3]

    P_C = seen(T_07)
    T_CCp = _step(np.eye(4), v_c, h)  # the camera moved instead
    expected = (inverse_transform(T_CCp) @ np.c_[P_C, np.ones(4)].T).T[:, :3]
    np.testing.assert_allclose(
        (seen(T_07_new) - P_C) / h, (expected - P_C) / h, rtol=1e-4, atol=1e-5
    )


def test_bad_configuration_is_a_clear_error():
    with pytest.raises(ConfigurationError, match="eye_in_hand"):
        tool_twist_from_camera_twist(np.zeros(6), np.eye(4), np.zeros(3), "eye_on_head")


def test_orientation_hold_turns_back():
    R = matrix_from_rotvec([0.0, 0.2, 0.0])
    w = orientation_hold(R, np.eye(3), gain=1.0)
    np.testing.assert_allclose(w, [0, -0.2, 0], atol=1e-12)
