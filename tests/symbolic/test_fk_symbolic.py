"""fk_symbolic: eq. (3)'s sympy product for any arm, evaluated against the numeric FK; every public
symbolic function takes its arm first and refuses anything else."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from labkit import symbolic
from labkit.errors import ConfigurationError
from labkit.kinematics import SEED_ARM, DHTable, SerialArm, models, rot_x, rot_z, trans
from labkit.symbolic import dh
from labkit.symbolic.serial import fk_symbolic, joint_symbols, parameter_symbols

MODEL_NAMES = ("seed", "puma560", "ur5", "panda", "irb120", "irb140")
N_RANDOM = 8
H = np.pi / 2


def _evaluate(T, arm, Q, symbols=()):
    """``T`` (sympy, in q1..qn and the ``symbols`` columns) at joints ``Q`` (m, n), shape
    (m, 4, 4)."""
    params = parameter_symbols(arm, symbols) if symbols else {}
    f = sp.lambdify(joint_symbols(arm) + tuple(params), T, "numpy")
    return np.array([np.array(f(*q, *params.values()), dtype=float) for q in Q])


def _prismatic(convention):
    return SerialArm.from_dh(
        [
            dict(a=0.0, alpha=0.0, d=0.25, offset=0.3),
            dict(a=0.05, alpha=-H, d=0.1, offset=0.05, joint="P", theta=0.4),
            dict(a=0.02, alpha=H, d=0.0, offset=-0.02, joint="P"),
            dict(a=0.1, alpha=0.3, d=0.07, offset=-0.5),
        ],
        convention=convention,
        base=trans(0.2, -0.1, 0.05) @ rot_z(0.7) @ rot_x(0.2),
        tool=trans(0.0, 0.02, 0.11) @ rot_x(np.pi / 2),
        q_min=[-2.0, 0.0, -0.1, -3.0],
        q_max=[2.0, 0.3, 0.2, 3.0],
        name=f"prismatic_{convention}",
    )


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_fk_symbolic_equals_fk_for_every_model(name):
    arm = models.get(name)
    Q = arm.random_joints(N_RANDOM, seed=11)
    assert np.allclose(_evaluate(fk_symbolic(arm), arm, Q), arm.fk(Q), atol=1e-12)
    assert np.allclose(_evaluate(fk_symbolic(arm, tool=True), arm, Q), arm.fk_tool(Q), atol=1e-12)


@pytest.mark.parametrize("convention", ["modified", "standard"])
def test_prismatic_base_tool_and_symbolic_parameters(convention):
    arm = _prismatic(convention)
    Q = arm.random_joints(N_RANDOM, seed=5)
    assert np.allclose(_evaluate(fk_symbolic(arm, tool=True), arm, Q), arm.fk_tool(Q), atol=1e-12)
    cols = ("a", "alpha", "d", "offset")
    T = fk_symbolic(arm, symbols=cols)
    # modified row 2 holds a_1, alpha_1; standard row 2 holds a_2, alpha_2
    k = 1 if convention == "modified" else 2
    assert {str(s) for s in T.free_symbols} >= {f"a{k}", f"alpha{k}", "d1", "q4"}
    assert np.allclose(_evaluate(T, arm, Q, cols), arm.fk(Q), atol=1e-12)


def test_symbol_names_follow_the_convention():
    # modified row i holds a_{i-1}, alpha_{i-1}, d_i; standard row i holds a_i, alpha_i, d_i
    assert sorted(map(str, parameter_symbols(SEED_ARM, ("a", "d")))) == ["a1", "a2", "a3", "d4"]
    ur5 = models.get("ur5")
    names = set(map(str, parameter_symbols(ur5, ("a", "d"))))
    assert "d1" in names and "a2" in names and "a0" not in names


def test_exact_angles_give_clean_expressions():
    # alpha_0 = 0 and alpha = pi/2 exactly: no 6e-17 residue, so the seed arm's p_z has no q1
    T = fk_symbolic(SEED_ARM)
    q = joint_symbols(SEED_ARM)
    assert q[0] not in T[2, 3].free_symbols and T[2, 2].has(sp.cos(q[4]))
    # the symbolic lengths reproduce the derivation's eq. (6) p_x, at random joints and lengths
    names = ("a1", "a2", "a3", "d4")
    lengths = [sp.Symbol(n, real=True) for n in names]
    px = fk_symbolic(SEED_ARM, symbols=("a", "d"))[0, 3]
    derived = dh.expand_shorthand(symbolic.fk_expressions(SEED_ARM)["px"])
    cs = {dh.c[i + 1]: sp.cos(q[i]) for i in range(6)}
    cs |= {dh.s[i + 1]: sp.sin(q[i]) for i in range(6)}
    derived = derived.xreplace(cs).xreplace(dict(zip(dh.d[:4], lengths)))
    f = sp.lambdify(q + tuple(lengths), px - derived, "numpy")
    x = np.random.default_rng(2).uniform(-2, 2, (10, 10))
    assert np.abs(f(*x)).max() < 1e-12


def test_dh_table_and_simplify():
    planar = DHTable(a=[0.0, 0.5], alpha=[0.0, 0.0], d=[0.0, 0.0], offset=[0.0, 0.0])
    T = fk_symbolic(planar, simplify=True)
    q1, q2 = joint_symbols(planar)
    assert sp.simplify(T[0, 0] - sp.cos(q1 + q2)) == 0 and T[0, 3] == sp.Float(0.5) * sp.cos(q1)


@pytest.mark.parametrize(
    "call",
    [
        lambda: fk_symbolic(True),
        lambda: fk_symbolic("puma560"),
        lambda: fk_symbolic(np.eye(4)),
        lambda: symbolic.fk_expressions(True),  # the old as_latex-first call
        lambda: symbolic.fk_expressions(None),
        lambda: symbolic.ik_expressions(True),
        lambda: symbolic.derivation(None),
        lambda: dh.link_matrices({"d1": 0.05}),
        lambda: symbolic.joint_symbols([1, 2]),
        lambda: fk_symbolic(SEED_ARM, symbols=("theta",)),
    ],
)
def test_wrong_types_are_refused_not_replaced_by_the_seed_arm(call):
    with pytest.raises(ConfigurationError):
        call()


def test_the_paper_derivation_refuses_another_arm_but_fk_expressions_takes_it():
    puma = models.get("puma560")
    for fn in (symbolic.derivation, symbolic.ik_expressions, dh.link_matrices):
        with pytest.raises(ConfigurationError, match="fk_symbolic|ik_numeric|link_matrices"):
            fn(puma)
    ex = symbolic.fk_expressions(puma)
    assert ex["px"] == fk_symbolic(puma)[0, 3]
    assert ex != symbolic.fk_expressions(SEED_ARM)
    assert isinstance(symbolic.fk_expressions(puma, as_latex=True)["pz"], str)
