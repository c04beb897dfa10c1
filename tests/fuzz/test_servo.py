"""Hostile inputs for the public servo laws, features and robot mapping (see harness.py)."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from labkit import servo
from labkit.kinematics import SEED_ARM as arm
from labkit.servo import features, laws, robot
from tests.fuzz.harness import FUZZ_SETTINGS, fuzz

K = np.array([[600.0, 0, 320], [0, 600.0, 240], [0, 0, 1]])
MODEL = features.square_target(0.05)
P = MODEL + [0, 0, 0.3]
UV_STAR = features.pixel_from_normalised(P[:, :2] / P[:, 2:], K)
UV = features.pixel_from_normalised((P[:, :2] + [0.02, 0.01]) / P[:, 2:], K)
XY = P[:, :2] / P[:, 2:]
XY_STAR = (P[:, :2] + [0.01, 0]) / P[:, 2:]
Z = P[:, 2]
Q = np.radians([0, 30, 120, 0, 60, 0])
J = arm.jacobian(Q, tool=True)
T_BC = np.eye(4)
T_BC[0, 3] = -0.1
R = arm.fk_tool(Q)[:3, :3]


def law(name):
    return {
        "ibvs": laws.IBVS(K, Z_star=0.3, depth="estimated", gain=2.0),
        "ibvs_true": laws.IBVS(K, Z_star=0.3, depth="true", matrix="mean"),
        "pbvs": laws.PBVS(K, MODEL, gain=2.0),
        "direct": laws.DirectMapping.from_goal(K, UV_STAR, Z_star=0.3, gain=2.0),
        "switching": laws.Switching(
            laws.PBVS(K, MODEL), laws.IBVS(K, 0.3, depth="estimated"), switch_px=40.0
        ),
        "adaptive": laws.IBVS(K, 0.3, depth="constant", gain=laws.AdaptiveGain()),
    }[name]


SPECS = [
    ("interaction_matrix", features.interaction_matrix, (XY, Z), {}),
    ("pixel_interaction_matrix", features.pixel_interaction_matrix, (UV, Z, K), {}),
    ("square_target", features.square_target, (0.05,), {}),
    ("pixel_error", laws.pixel_error, (UV, UV_STAR), {}),
    ("depth_from_area", laws.depth_from_area, (XY, XY_STAR, 0.3), {}),
    ("pose_from_points", laws.pose_from_points, (UV, MODEL, K), {}),
    ("AdaptiveGain", laws.AdaptiveGain, (6.0, 3.0, 1.0), {}),
    ("AdaptiveGain.__call__", laws.AdaptiveGain(), (np.array([0.0, 10.0, 300.0]),), {}),
    ("IBVS", laws.IBVS, (K, 0.3, "estimated", "current", 2.0), {}),
    ("IBVS.twist estimated", law("ibvs").twist, (UV, UV_STAR), {}),
    ("IBVS.twist true depth", law("ibvs_true").twist, (UV, UV_STAR, Z), {}),
    ("IBVS.twist adaptive gain", law("adaptive").twist, (UV, UV_STAR), {}),
    ("PBVS", laws.PBVS, (K, MODEL, 2.0), {}),
    ("PBVS.twist", law("pbvs").twist, (UV, UV_STAR), {}),
    ("PBVS.error", law("pbvs").error, (UV, UV_STAR), {}),
    ("DirectMapping", laws.DirectMapping, (np.ones((6, 8)), 2.0), {}),
    ("DirectMapping.from_goal", laws.DirectMapping.from_goal, (K, UV_STAR, 0.3, 2.0), {}),
    ("DirectMapping.twist", law("direct").twist, (UV, UV_STAR), {}),
    ("Switching.twist", law("switching").twist, (UV, UV_STAR), {}),
    ("PointServo", laws.PointServo, (K, 4.0), {}),
    (
        "PointServo.velocity",
        laws.PointServo(K).velocity,
        ([380.0, 240.0], [320.0, 240.0], 0.6, 0.6),
        {},
    ),
    ("PointServo.error", laws.PointServo(K).error, ([380.0, 240.0], [320.0, 240.0], 0.6, 0.5), {}),
    ("damped_pinv", robot.damped_pinv, (J,), {"damping": 0.03, "threshold": 0.05}),
    (
        "joint_velocities_from_twist",
        robot.joint_velocities_from_twist,
        (arm, Q, np.array([0.01, 0, 0, 0, 0, 0.1])),
        {"dt": 0.04, "damping": 0.03, "threshold": 0.05, "limit_margin": 0.03},
    ),
    (
        "tool_twist_from_camera_twist",
        robot.tool_twist_from_camera_twist,
        (np.array([0, 0, 0.1, 0, 0, 1.0]), T_BC, np.array([0.0, 0, 0])),
        {"configuration": "eye_in_hand"},
    ),
    ("orientation_hold", robot.orientation_hold, (R, np.eye(3)), {"gain": 5.0}),
]


@pytest.mark.parametrize("spec", SPECS, ids=[s[0] for s in SPECS])
@FUZZ_SETTINGS
@given(data=st.data())
def test_servo_functions_fail_typed_on_hostile_input(spec, data):
    _, fn, args, kwargs = spec
    fuzz(data, fn, args, kwargs)


def test_the_public_servo_laws_are_all_fuzzed():
    fuzzed = {s[0].split(".")[0].split()[0] for s in SPECS}
    for name in ("IBVS", "PBVS", "DirectMapping", "Switching", "PointServo", "AdaptiveGain"):
        assert name in fuzzed and hasattr(servo, name)
