"""The model arms against independent references: the Robotics Toolbox for Python's models
(Puma 560, UR5, Panda, IRB 140) and ABB's published IRB 120 dimensions."""

import numpy as np
import pytest

from labkit.errors import ConfigurationError
from labkit.kinematics import SEED_ARM, SerialArm, models, rot_x, trans
from labkit.kinematics.family import detect


def test_registry():
    assert models.names() == ("seed", "puma560", "ur5", "panda", "irb120", "irb140")
    assert models.get("seed") is SEED_ARM
    assert models.get("Puma560") is models.get("puma560")
    for name in models.names():
        arm = models.get(name)
        assert isinstance(arm, SerialArm)
        assert SerialArm.from_dict(arm.to_dict()).n == arm.n
    with pytest.raises(ConfigurationError, match="seed, puma560, ur5, panda, irb120, irb140"):
        models.get("kuka")
    with pytest.raises(ConfigurationError):
        models.get(3)


def test_irb120_published_dimensions():
    arm = models.get("irb120")
    T = arm.fk(np.zeros(6))  # ABB's drawing: flange at x 374 mm, z 630 mm, facing +x
    np.testing.assert_allclose(T[:3, 3], [0.374, 0.0, 0.630], atol=1e-12)
    np.testing.assert_allclose(T[:3, 2], [1.0, 0.0, 0.0], atol=1e-12)
    d1, d2, d3, d4 = detect(arm).d  # reach of the wrist centre from the shoulder: 580 mm
    assert d2 + np.hypot(d3, d4) == pytest.approx(0.580, abs=5e-4)


rtb = pytest.importorskip("roboticstoolbox")


def rtb_fk(robot, q):
    """The toolbox's flange pose (its fkine applies robot.tool whatever tool= says)."""
    tool_inv = np.linalg.inv(robot.tool.A)
    return np.array([robot.fkine(x).A @ tool_inv for x in q])


@pytest.fixture(scope="module")
def joints():
    return np.random.default_rng(0).uniform(-np.pi, np.pi, size=(25, 7))


def test_puma560_is_the_toolbox_puma_with_q1_reversed(joints):
    arm, ref = models.get("puma560"), rtb.models.DH.Puma560()
    q = joints[:, :6]
    s = np.array([-1.0, 1, 1, 1, 1, 1])
    np.testing.assert_allclose(arm.fk(q), rtb_fk(ref, q * s), atol=1e-12)
    np.testing.assert_allclose(arm.base, trans(z=0.67183) @ rot_x(np.pi), atol=1e-15)
    np.testing.assert_allclose(
        np.sort(arm.q_max - arm.q_min), np.sort(np.diff(ref.qlim, axis=0)[0])
    )


def test_ur5_is_the_toolbox_ur5_with_universal_robots_d1(joints):
    arm, ref = models.get("ur5"), rtb.models.DH.UR5()
    q = joints[:, :6]
    # the toolbox's d1 is 0.089459 m, Universal Robots' 0.089159 m: 0.3 mm along z0
    np.testing.assert_allclose(trans(z=0.0003) @ arm.fk(q), rtb_fk(ref, q), atol=1e-12)


def test_panda_is_the_toolbox_panda(joints):
    arm, ref = models.get("panda"), rtb.models.DH.Panda()
    np.testing.assert_allclose(arm.fk(joints), rtb_fk(ref, joints), atol=1e-12)
    np.testing.assert_allclose(arm.q_min, ref.qlim[0], atol=1e-4)
    np.testing.assert_allclose(arm.q_max, ref.qlim[1], atol=1e-4)
    # the hand: same rotation; Franka's 103.4 mm against the toolbox's 103 mm
    np.testing.assert_allclose(arm.tool[:3, :3], ref.tool.A[:3, :3], atol=1e-12)
    np.testing.assert_allclose(arm.tool[:3, 3], ref.tool.A[:3, 3], atol=5e-4)


def test_irb140_is_the_toolbox_irb140(joints):
    arm, ref = models.get("irb140"), rtb.models.DH.IRB140()
    q = joints[:, :6]
    np.testing.assert_allclose(arm.fk(q), rtb_fk(ref, q), atol=1e-12)
    np.testing.assert_allclose(arm.q_min, ref.qlim[0])
    np.testing.assert_allclose(arm.q_max, ref.qlim[1])


@pytest.mark.parametrize("name", ["puma560", "ur5", "panda", "irb140"])
def test_jacobian_is_the_toolbox_jacobian(name, joints):
    arm = models.get(name)
    ref = {
        "puma560": rtb.models.DH.Puma560,
        "ur5": rtb.models.DH.UR5,
        "panda": rtb.models.DH.Panda,
        "irb140": rtb.models.DH.IRB140,
    }[name]()
    q = joints[:5, : arm.n]
    s = np.array([-1.0, 1, 1, 1, 1, 1]) if name == "puma560" else np.ones(arm.n)
    for x in q:
        # in the end frame the base pose and the toolbox's Rx(pi) base do not matter
        Je = ref.jacobe(x * s, tool=np.eye(4)) if name != "panda" else None
        if Je is None:  # the toolbox applies the Panda's hand in jacobe: compare in the base
            J0 = ref.jacob0(x)
            Jm = arm.jacobian(x, tool=False)
            np.testing.assert_allclose(Jm[3:], J0[3:], atol=1e-12)
            continue
        Jm = arm.jacobian(x, frame="end") * s
        np.testing.assert_allclose(Jm, Je, atol=1e-12)
