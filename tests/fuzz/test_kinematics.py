"""Hostile inputs for every public function of labkit.kinematics (see harness.py)."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from labkit import kinematics as k
from labkit.kinematics import SEED_ARM as arm
from labkit.kinematics import urdf
from tests.fuzz.harness import FUZZ_SETTINGS, fuzz

Q = np.array([0.3, 0.6, 1.9, 0.4, -0.7, 1.1])
QS = arm.random_joints(3, seed=1)
T = arm.fk(Q)
TS = arm.fk(QS)
T7 = arm.fk_tool(Q)
R = T[:3, :3]
SOL = arm.ik(T)
LIM = np.full(6, np.pi)


def shape(expected):
    def check(out):
        assert np.shape(out) == expected, (np.shape(out), expected)

    return check


def joints_like(ref_shape):
    def check(out):
        assert np.shape(out)[-1:] == (6,), np.shape(out)

    return check


def ik_solution(out):
    assert out.q.shape[-2:] == (8, 6) and out.valid.shape == out.q.shape[:-1]
    assert out.within_limits.shape == out.valid.shape


def numeric_result(out):
    assert out.q.shape[-1:] == (6,) and out.success.shape == out.q.shape[:-1]


def pose_batch(out):
    assert np.shape(out)[-2:] == (4, 4), np.shape(out)


SPECS = [
    # the arm
    ("fk", arm.fk, (QS,), {}, pose_batch),
    ("fk_tool", arm.fk_tool, (Q,), {}, pose_batch),
    ("jacobian", arm.jacobian, (QS,), {"tool": True}, None),
    ("ik", arm.ik, (TS,), {}, ik_solution),
    ("ik_tool", arm.ik_tool, (T7,), {}, ik_solution),
    ("ik_nearest", arm.ik_nearest, (TS, Q), {"tool": False}, joints_like(None)),
    (
        "ik_numeric",
        arm.ik_numeric,
        (T, Q + 0.05),
        {"seed": 1, "max_starts": 3, "iters_per_start": 10, "tol_pos": 1e-6, "tol_rot": 1e-6},
        numeric_result,
    ),
    ("within_limits", arm.within_limits, (QS,), {"tol": 1e-9}, None),
    ("random_joints", arm.random_joints, (4,), {"seed": 2, "margin": 0.1}, shape((4, 6))),
    ("why_unreachable", arm.why_unreachable, (T,), {}, None),
    ("IKSolution.nearest", SOL.nearest, (Q,), {}, None),
    ("IKSolution.closest_representatives", SOL.closest_representatives, (Q,), {}, None),
    ("Arm", k.Arm, (0.05, 0.27, 0.07, 0.3, 0.12, -LIM, LIM, np.ones(6), np.ones(6)), {}, None),
    # DH and transforms
    ("DHTable", k.DHTable, ([0.0, 1.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]), {}, None),
    ("DHTable.fk_reference", arm.dh.fk_reference, (QS,), {"tool": True}, pose_batch),
    ("DHTable.link_transforms", arm.dh.link_transforms, (Q,), {}, None),
    ("rot_x", k.rot_x, (0.3,), {}, None),
    ("rot_y", k.rot_y, ([0.1, 0.2],), {}, None),
    ("rot_z", k.rot_z, (np.array([[0.1], [0.2]]),), {}, None),
    ("trans", k.trans, (1.0, 2.0, 3.0), {}, pose_batch),
    ("link_transform_modified", k.link_transform_modified, (0.1, 0.5, 0.2, 0.3), {}, None),
    ("link_transform_standard", k.link_transform_standard, (0.1, 0.5, 0.2, 0.3), {}, None),
    ("inverse_transform", k.inverse_transform, (TS,), {}, pose_batch),
    (
        "pose_from_rotation_translation",
        k.pose_from_rotation_translation,
        (R, [1.0, 2, 3]),
        {},
        None,
    ),
    ("matrix_from_rotvec", k.matrix_from_rotvec, ([0.1, 0.2, 0.3],), {}, None),
    ("rotvec_from_matrix", k.rotvec_from_matrix, (TS[:, :3, :3],), {}, None),
    ("angle_between", k.angle_between, (R, TS[:, :3, :3]), {}, None),
    # URDF
    ("matrix_from_rpy", urdf.matrix_from_rpy, ([0.1, 0.2, 0.3],), {}, None),
    ("rpy_from_matrix", urdf.rpy_from_matrix, (R,), {}, None),
    ("joint_origin", urdf.joint_origin, (0.07, np.pi / 2, 0.3, np.pi), {}, None),
    ("urdf_from_arm", urdf.urdf_from_arm, (arm,), {}, None),
]


@pytest.mark.parametrize("spec", SPECS, ids=[s[0] for s in SPECS])
@FUZZ_SETTINGS
@given(data=st.data())
def test_kinematics_functions_fail_typed_on_hostile_input(spec, data):
    _, fn, args, kwargs, check = spec
    fuzz(data, fn, args, kwargs, check=check)
