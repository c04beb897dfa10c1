"""Generated numeric code (lambdify of the derivation) against labkit.kinematics."""

import numpy as np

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
