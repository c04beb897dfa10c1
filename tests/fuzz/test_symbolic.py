"""Hostile inputs for the public functions of labkit.symbolic (see harness.py)."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from labkit import symbolic
from labkit.kinematics import SEED_ARM as arm
from labkit.symbolic import codegen, printed
from tests.fuzz.harness import FUZZ_SETTINGS, fuzz

Q = np.array([0.3, 0.6, 1.9, 0.4, -0.7, 1.1])
LENGTHS = (arm.d1, arm.d2, arm.d3, arm.d4, arm.d5)

SPECS = [
    ("fk_expressions", symbolic.fk_expressions, (arm,), {"as_latex": False}),
    ("ik_expressions", symbolic.ik_expressions, (arm,), {"as_latex": True}),
    ("pose_from_joints", codegen.pose_from_joints, (Q, LENGTHS), {}),
    ("joints_from_pose", codegen.joints_from_pose, (arm.fk(Q), LENGTHS), {}),
    ("by_key", printed.by_key, (printed.PRINTED,), {}),
    ("altered", printed.altered, ("6:r13", "+ s1*s4*s5", "- s1*s4*s5"), {}),
]


@pytest.mark.parametrize("spec", SPECS, ids=[s[0] for s in SPECS])
@FUZZ_SETTINGS
@given(data=st.data())
def test_symbolic_functions_fail_typed_on_hostile_input(spec, data):
    _, fn, args, kwargs = spec
    fuzz(data, fn, args, kwargs)
