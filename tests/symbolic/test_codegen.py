"""Generated numeric code (lambdify of the derivation) against labkit.kinematics."""

import numpy as np
import pytest

from labkit.errors import NonFiniteError, NotARotationError, ShapeError
from labkit.kinematics import SEED_ARM as arm
from labkit.symbolic import codegen

LENGTHS = (arm.d1, arm.d2, arm.d3, arm.d4, arm.d5)


def test_lambdified_fk_equals_numeric_fk():
    q = arm.random_joints(400, seed=3)
    assert np.allclose(codegen.pose_from_joints(q, LENGTHS), arm.fk(q), atol=1e-12)
    assert "def " in codegen.fk_source()


def test_lambdified_ik_equals_numeric_ik():
    q = arm.random_joints(400, seed=4)
    T = arm.fk(q)
    # skip poses within 1e-6 of the singular wrist (sin(theta5) = 0), where theta4 is a choice
    keep = np.abs(np.sin(q[:, 4])) > 1e-6
    Q, valid = codegen.joints_from_pose(T[keep], LENGTHS)
    sol = arm.ik(T[keep])
    assert np.array_equal(valid, sol.valid)
    diff = np.angle(np.exp(1j * (Q - sol.q)))  # modulo 2 pi
    assert np.max(np.abs(diff[valid])) < 1e-9
    # and every branch reaches the pose
    back = codegen.pose_from_joints(Q, LENGTHS)
    assert np.allclose(back[valid], np.broadcast_to(T[keep][:, None], back.shape)[valid], atol=1e-9)


@pytest.mark.parametrize(
    "call, err, msg",
    [
        (
            lambda: codegen.pose_from_joints(np.zeros(5), LENGTHS),
            ShapeError,
            r"expected q of shape \(\.\.\., 6\), got \(5,\)",
        ),
        (
            lambda: codegen.pose_from_joints(np.zeros(6), LENGTHS[:3]),
            ShapeError,
            r"expected lengths \(d1, d2, d3, d4, d5\).*got shape \(3,\)",
        ),
        (
            lambda: codegen.pose_from_joints(np.zeros(6), None),
            ShapeError,
            "expected lengths .* got None",
        ),
        (
            lambda: codegen.pose_from_joints(np.zeros(6), (np.nan,) * 5),
            NonFiniteError,
            "pass the arm's finite d1",
        ),
        (
            lambda: codegen.joints_from_pose(np.eye(3), LENGTHS),
            ShapeError,
            r"expected T of shape \(\.\.\., 4, 4\), got \(3, 3\)",
        ),
        (
            lambda: codegen.joints_from_pose(np.diag([1.0, 1.0, -1.0, 1.0]), LENGTHS),
            NotARotationError,
            "reflection",
        ),
        (
            lambda: codegen.joints_from_pose(np.eye(4), "abc"),
            ShapeError,
            "expected numeric lengths",
        ),
    ],
)
def test_codegen_bad_input(call, err, msg):
    with pytest.raises(err, match=msg):
        call()
