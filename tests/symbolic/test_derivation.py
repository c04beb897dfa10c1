"""The derivation (eqs. 1-26) against the numeric kinematics of labkit.kinematics."""

import numpy as np
import pytest
import sympy as sp

from labkit.kinematics import SEED_ARM, link_transform_modified, rot_x, rot_y, rot_z
from labkit.symbolic import dh
from labkit.symbolic.derivation import (
    derivation,
    fk_expressions,
    ik_expressions,
    simplify_shorthand,
)

LENGTHS = (SEED_ARM.d1, SEED_ARM.d2, SEED_ARM.d3, SEED_ARM.d4, SEED_ARM.d5)


def _numeric(expr, q):
    """Evaluate a shorthand expression at joints q (6,) with the seed arm's lengths."""
    vals = {dh.d[i]: LENGTHS[i] for i in range(5)}
    for i in range(6):
        vals[dh.c[i + 1]] = np.cos(q[i])
        vals[dh.s[i + 1]] = np.sin(q[i])
        vals[dh.theta[i]] = q[i]
    vals[dh.c23] = np.cos(q[1] + q[2])
    vals[dh.s23] = np.sin(q[1] + q[2])
    return np.array(sp.sympify(expr).xreplace(vals).evalf(), dtype=float)


def test_eq1_rotations_match_numeric():
    t = sp.Symbol("t")
    for sym, num in ((dh.rot_x, rot_x), (dh.rot_y, rot_y), (dh.rot_z, rot_z)):
        M = np.array(sym(t).subs(t, 0.7).evalf(), dtype=float)
        assert np.allclose(M, num(0.7))


def test_eq2_link_transform_matches_numeric():
    a, al, d, th = sp.symbols("a al d th")
    M = dh.link_transform_modified(a, al, d, th).subs({a: 0.3, al: 1.1, d: -0.2, th: 0.4})
    assert np.allclose(
        np.array(M.evalf(), dtype=float), link_transform_modified(0.3, 1.1, -0.2, 0.4)
    )


def test_eq3_link_matrices_match_the_dh_table():
    q = np.array([0.3, -0.8, 1.2, 2.0, -0.5, 0.9])
    numeric = SEED_ARM.dh.link_transforms(q)
    L = dh.link_matrices(SEED_ARM)
    for i in range(6):
        assert np.allclose(_numeric(L[f"T{i}{i + 1}"], q), numeric[i]), i
    assert np.allclose(_numeric(L["T67"], q), SEED_ARM.T_67)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_derived_fk_equals_numeric_fk(seed):
    q = SEED_ARM.random_joints(1, seed=seed)[0]
    ex = fk_expressions(SEED_ARM)
    T = SEED_ARM.fk(q)
    names = [["r11", "r12", "r13", "px"], ["r21", "r22", "r23", "py"], ["r31", "r32", "r33", "pz"]]
    for i in range(3):
        for j in range(4):
            assert float(_numeric(ex[names[i][j]], q)) == pytest.approx(T[i, j], abs=1e-12)


def test_inverse_matrices_are_inverses():
    st = derivation(SEED_ARM)
    L = dh.link_matrices(SEED_ARM)
    q = np.array([0.3, -0.8, 1.2, 2.0, -0.5, 0.9])
    T03 = _numeric(L["T01"] * L["T12"] * L["T23"], q)
    assert np.allclose(_numeric(st["14:(0T3)^-1"].expr, q) @ T03, np.eye(4))
    assert np.allclose(_numeric(st["16:(3T4)^-1"].expr, q) @ _numeric(L["T34"], q), np.eye(4))
    assert np.allclose(_numeric(st["22:(0T4)^-1"].expr, q) @ T03 @ _numeric(L["T34"], q), np.eye(4))
    assert np.allclose(_numeric(st["10:(0T1)^-1"].expr, q) @ _numeric(L["T01"], q), np.eye(4))


def test_wrist_flip_leaves_3T6_unchanged():
    st = derivation(SEED_ARM)
    assert sp.simplify(st["25:3T6 flipped"].expr - st["16:3T6"].expr) == sp.zeros(4, 4)


def test_simplify_shorthand_uses_the_sum_angle():
    c, s = dh.c, dh.s
    assert simplify_shorthand(c[2] * c[3] - s[2] * s[3]) == dh.c23
    assert simplify_shorthand(dh.d[0] * (c[1] ** 2 + s[1] ** 2)) == dh.d[0]


def test_derived_theta1_pair_is_the_front_and_back_shoulder_of_arm_ik():
    # eq. (11) evaluated numerically against the kit's solver on random poses
    front, back = (
        sp.lambdify([dh.px, dh.py], e, "numpy") for e in ik_expressions(SEED_ARM)["theta1"]
    )
    q = SEED_ARM.random_joints(500, seed=3)
    T = SEED_ARM.fk(q)
    sol = SEED_ARM.ik(T)
    px, py = T[:, 0, 3], T[:, 1, 3]
    for f, branches in ((front, range(4)), (back, range(4, 8))):
        for b in branches:
            v = sol.valid[:, b]
            assert v.sum() > 50
            gap = np.abs(np.angle(np.exp(1j * (f(px[v], py[v]) - sol.q[v, b, 0]))))
            assert gap.max() < 1e-12, b


def test_ik_expressions_and_latex():
    lx = ik_expressions(SEED_ARM, as_latex=True)
    assert "operatorname{atan_{2}}" in lx["theta4"] or "atan" in lx["theta4"]
    assert fk_expressions(SEED_ARM, as_latex=True)["r13"].startswith("c_{1}")
    st = derivation(SEED_ARM)["6:r12"]
    assert st.eq == "6" and "c_{1}" in st.latex() and st._repr_latex_().startswith("$")


@pytest.mark.slow
def test_the_four_theta2_values():
    q = np.array([0.4, 0.5, 1.3, 0.2, 0.7, -0.3])
    T = SEED_ARM.fk(q)
    four = derivation(SEED_ARM)["15:theta2 (four values)"].expr
    vals = {dh.px: T[0, 3], dh.py: T[1, 3], dh.pz: T[2, 3]}
    vals.update({dh.d[i]: LENGTHS[i] for i in range(5)})
    got = [complex(sp.sympify(e).xreplace(vals).evalf()) for e in four]
    real = [g.real for g in got if abs(g.imag) < 1e-12]
    assert len(four) == 4 and len(real) >= 2  # the back-reach pair may be out of reach
    assert min(abs(np.angle(np.exp(1j * (r - q[1])))) for r in real) < 1e-9
    sol = SEED_ARM.ik(T)
    assert np.allclose(
        sorted(np.mod(real, 2 * np.pi)), sorted(np.mod(sol.q[sol.valid][::2, 1], 2 * np.pi))
    )
