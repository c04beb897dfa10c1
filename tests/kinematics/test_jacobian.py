"""The geometric Jacobian against central differences of the FK."""

import numpy as np
import pytest

from labkit.errors import ShapeError
from labkit.kinematics import SEED_ARM as arm
from labkit.kinematics.rotations import rotvec_from_matrix


@pytest.mark.parametrize("tool", [False, True])
def test_jacobian_matches_central_differences(tool):
    q = arm.random_joints(300, seed=4)
    fk = arm.fk_tool if tool else arm.fk
    J = arm.jacobian(q, tool=tool)
    h = 1e-6
    for j in range(6):
        dq = np.zeros(6)
        dq[j] = h
        Tp, Tm = fk(q + dq), fk(q - dq)
        v = (Tp[:, :3, 3] - Tm[:, :3, 3]) / (2 * h)
        w = rotvec_from_matrix(Tp[:, :3, :3] @ np.swapaxes(Tm[:, :3, :3], -1, -2)) / (2 * h)
        np.testing.assert_allclose(J[:, :3, j], v, atol=1e-8)
        np.testing.assert_allclose(J[:, 3:, j], w, atol=1e-8)


def test_jacobian_batch_equals_single_and_shapes():
    q = arm.random_joints(1000, seed=5).reshape(10, 100, 6)
    J = arm.jacobian(q)
    assert J.shape == (10, 100, 6, 6)
    np.testing.assert_array_equal(arm.jacobian(q[3, 7]), J[3, 7])


def test_jacobian_is_singular_at_the_straight_wrist():
    q = np.array([0.1, 0.5, 1.2, 0.3, 0.0, 0.2])
    assert abs(np.linalg.det(arm.jacobian(q))) < 1e-12
    q[4] = 0.5
    assert abs(np.linalg.det(arm.jacobian(q))) > 1e-4


def test_jacobian_bad_input():
    with pytest.raises(ShapeError):
        arm.jacobian(np.zeros(4))
