"""Checks of notebook 00: the frame convention, and the arm's zero pose by hand."""

from __future__ import annotations

import numpy as np

from labkit.checks._core import Case, Mistake, close, exercise, run_check
from labkit.kinematics import SEED_ARM
from labkit.kinematics.dh import rot_x, rot_z, trans

__all__ = ["check_compose", "check_tool_point_at_zero"]

SEED = 0


@exercise("00.compose", "compose(T_AB, T_BC): the pose of C in A")
def check_compose(compose_student, raise_on_fail: bool | None = None):
    """Check ``compose_student(T_AB, T_BC) -> T_AC`` on seeded rigid transforms."""
    rng = np.random.default_rng(SEED)
    cases = []
    for k in range(10):
        T_AB = rot_z(rng.uniform(-3, 3)) @ rot_x(rng.uniform(-3, 3)) @ trans(*rng.uniform(-1, 1, 3))
        T_BC = rot_x(rng.uniform(-3, 3)) @ rot_z(rng.uniform(-3, 3)) @ trans(*rng.uniform(-1, 1, 3))
        cases.append(Case((T_AB, T_BC), f"case {k}: two random rigid transforms"))
    mistakes = [
        Mistake(
            "T_AC = T_AB @ T_BC: the frame names chain (A-B, B-C); "
            "you multiplied in the other order",
            predict=lambda T_AB, T_BC: T_BC @ T_AB,
        ),
        Mistake(
            "matrices compose by the matrix product (@), not element by element (*)",
            predict=lambda T_AB, T_BC: T_AB * T_BC,
        ),
        Mistake(
            "T_AC = T_AB @ T_BC: you inverted one of them",
            test=lambda got, exp, T_AB, T_BC: any(
                np.allclose(np.asarray(got, float), M, atol=1e-9)
                for M in (
                    np.linalg.inv(T_AB) @ T_BC,
                    T_AB @ np.linalg.inv(T_BC),
                    np.linalg.inv(T_BC) @ T_AB,
                )
            ),
        ),
    ]
    return run_check(
        "00.compose",
        compose_student,
        cases,
        lambda T_AB, T_BC: T_AB @ T_BC,
        mistakes,
        compare=close(atol=1e-9),
        raise_on_fail=raise_on_fail,
        returns="array",
    )


@exercise("00.tool_point", "tool_point_at_zero(d1, d2, d3, d4, d5): where the tool is at q = 0")
def check_tool_point_at_zero(student, raise_on_fail: bool | None = None):
    """Check ``student(d1, d2, d3, d4, d5) -> (x, y, z)``, the tool point of eq. (7) at q = 0."""
    rng = np.random.default_rng(SEED + 1)
    d = SEED_ARM
    cases = [Case((d.d1, d.d2, d.d3, d.d4, d.d5), "the seed arm's lengths")]
    for _ in range(8):
        v = rng.uniform(0.02, 0.4, 5)
        cases.append(
            Case(tuple(float(x) for x in v), "lengths " + ", ".join(f"{x:.3f}" for x in v))
        )

    def ref(d1, d2, d3, d4, d5):
        return np.array([d1 + d2 + d3, 0.0, -d4 - d5])

    mistakes = [
        Mistake(
            "at q = 0 the flange points down (z6 = -z0), so the tool length d5 goes down: "
            "z = -(d4 + d5)",
            predict=lambda d1, d2, d3, d4, d5: np.array([d1 + d2 + d3, 0.0, -d4 + d5]),
        ),
        Mistake(
            "you stopped at the flange (eq. 6): the tool frame of eq. (7) is d5 further on",
            predict=lambda d1, d2, d3, d4, d5: np.array([d1 + d2 + d3, 0.0, -d4]),
        ),
        Mistake(
            "the elbow offset d3 runs along x at q = 0 like d1 and d2: x = d1 + d2 + d3",
            predict=lambda d1, d2, d3, d4, d5: np.array([d1 + d2, 0.0, -d4 - d5]),
        ),
        Mistake(
            "at q = 0 the forearm hangs down: d4 is along -z, not along x",
            predict=lambda d1, d2, d3, d4, d5: np.array([d1 + d2 + d3 + d4, 0.0, -d5]),
        ),
    ]
    return run_check(
        "00.tool_point",
        student,
        cases,
        ref,
        mistakes,
        compare=close(atol=1e-12),
        raise_on_fail=raise_on_fail,
    )
