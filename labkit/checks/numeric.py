"""Checks of notebook 04: a numeric Jacobian by central differences, one damped least-squares
step."""

from __future__ import annotations

import numpy as np

from labkit.checks._core import Case, Mistake, close, exercise, run_check
from labkit.kinematics import SEED_ARM

__all__ = [
    "check_central_difference",
    "check_dls_step",
    "central_difference_reference",
    "dls_step_reference",
]

N_CASES = 12
SEED = 4


def _diff(f, x, h, kind="central"):
    x = np.asarray(x, float)
    f0 = np.asarray(f(x), float)
    J = np.empty((f0.size, x.size))
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = h
        if kind == "central":
            J[:, i] = (np.asarray(f(x + e), float) - np.asarray(f(x - e), float)).ravel() / (2 * h)
        elif kind == "forward":
            J[:, i] = (np.asarray(f(x + e), float) - f0).ravel() / h
        elif kind == "backward":
            J[:, i] = (f0 - np.asarray(f(x - e), float)).ravel() / h
        elif kind == "no2":
            J[:, i] = (np.asarray(f(x + e), float) - np.asarray(f(x - e), float)).ravel() / h
    return J


def central_difference_reference(f, x, h):
    """Jacobian ``J[i, j] = (f_i(x + h e_j) - f_i(x - h e_j)) / (2 h)``, shape ``(m, n)``."""
    return _diff(f, x, h)


def _flange_position(q):
    return SEED_ARM.fk(q)[:3, 3]


def _poly(x):
    return np.array([x[0] ** 2 * x[1], np.sin(x[0]) + x[1] ** 3, x[0] * x[1], np.exp(0.3 * x[0])])


@exercise("04.central_difference", "central_difference(f, x, h): a Jacobian by central differences")
def check_central_difference(central_difference_student, raise_on_fail: bool | None = None):
    """Check ``central_difference_student(f, x, h) -> (m, n)`` on polynomials and the arm's FK."""
    rng = np.random.default_rng(SEED)
    cases = []
    for i in range(N_CASES):
        h = float(10.0 ** rng.uniform(-5, -3))
        if i % 2:
            q = SEED_ARM.random_joints(1, seed=rng)[0]
            cases.append(
                Case(
                    (_flange_position, q, h),
                    "f = flange position of the seed arm (3 outputs, 6 joints), "
                    f"q = {np.round(q, 3).tolist()}, h = {h:.2g}",
                )
            )
        else:
            x = rng.uniform(-1.5, 1.5, 2)
            cases.append(
                Case(
                    (_poly, x, h),
                    "f(x) = (x0^2 x1, sin x0 + x1^3, x0 x1, exp(0.3 x0)) (4 outputs, 2 inputs), "
                    f"x = {np.round(x, 3).tolist()}, h = {h:.2g}",
                )
            )
    mistakes = [
        Mistake(
            "you returned the transpose: J has one row per output of f and one column per input, "
            "shape (m, n)",
            predict=lambda f, x, h: central_difference_reference(f, x, h).T,
        ),
        Mistake(
            "this is a forward difference (f(x + h) - f(x)) / h: use the central difference "
            "(f(x + h) - f(x - h)) / (2 h), whose error is O(h^2) instead of O(h)",
            predict=lambda f, x, h: _diff(f, x, h, "forward"),
        ),
        Mistake(
            "this is a backward difference (f(x) - f(x - h)) / h: "
            "use (f(x + h) - f(x - h)) / (2 h)",
            predict=lambda f, x, h: _diff(f, x, h, "backward"),
        ),
        Mistake(
            "you moved every input at once (x + h): column j perturbs input j only, "
            "x + h e_j with e_j the j-th unit vector",
            predict=lambda f, x, h: np.column_stack(
                [_diff(lambda t: f(x + t[0]), np.zeros(1), h)[:, 0]] * np.size(x)
            ),
        ),
        Mistake(
            "operator precedence: `/ 2 * h` divides by 2 and then multiplies by h; write / (2 * h)",
            predict=lambda f, x, h: central_difference_reference(f, x, h) * h * h,
        ),
        Mistake(
            "the central difference divides by 2 h: the two points are 2 h apart",
            predict=lambda f, x, h: _diff(f, x, h, "no2"),
        ),
    ]
    return run_check(
        "04.central_difference",
        central_difference_student,
        cases,
        central_difference_reference,
        mistakes,
        compare=close(atol=1e-7, rtol=1e-7),
        raise_on_fail=raise_on_fail,
        returns="array",
    )


def dls_step_reference(J, e, lam):
    """Damped least squares: ``dq = J^T (J J^T + lam^2 I)^-1 e``."""
    J = np.asarray(J, float)
    return J.T @ np.linalg.solve(J @ J.T + lam**2 * np.eye(J.shape[0]), np.asarray(e, float))


@exercise("04.dls_step", "dls_step(J, e, lam): one damped least-squares step")
def check_dls_step(dls_step_student, raise_on_fail: bool | None = None):
    """Check ``dls_step_student(J, e, lam) -> (n,)``; near-singular Jacobians of the seed arm
    included."""
    rng = np.random.default_rng(SEED)
    cases = []
    qs = SEED_ARM.random_joints(N_CASES, seed=SEED)
    qs[:3, 4] = [1e-3, -2e-3, 0.0]  # nearly straight wrist: J nearly singular, damping matters most
    for i, q in enumerate(qs):
        J = SEED_ARM.jacobian(q)
        if i % 3 == 2:
            J = J[:3]  # position only: a 3 x 6 Jacobian
        e = rng.normal(scale=0.05, size=J.shape[0])
        lam = float(rng.choice([0.01, 0.05, 0.2]))
        cases.append(
            Case((J, e, lam), f"J of shape {J.shape} at q = {np.round(q, 3).tolist()}, lam = {lam}")
        )
    mistakes = [
        Mistake(
            "no damping: this is the pseudo-inverse step pinv(J) e; "
            "add lam^2 I to J J^T before inverting",
            predict=lambda J, e, lam: np.linalg.pinv(J) @ e,
        ),
        Mistake(
            "the damping enters squared: J^T (J J^T + lam^2 I)^-1 e, you added lam I",
            predict=lambda J, e, lam: dls_step_reference(J, e, np.sqrt(lam)),
        ),
        Mistake(
            "this is the gradient (Jacobian-transpose) step J^T e: "
            "DLS also inverts J J^T + lam^2 I",
            predict=lambda J, e, lam: J.T @ e,
        ),
        Mistake(
            "you left out the J^T in front: dq = J^T (J J^T + lam^2 I)^-1 e",
            predict=lambda J, e, lam: np.linalg.solve(J @ J.T + lam**2 * np.eye(J.shape[0]), e),
        ),
        Mistake(
            "the damping goes on the diagonal: add lam^2 * np.eye(...), not lam^2 to every element",
            predict=lambda J, e, lam: J.T @ np.linalg.solve(J @ J.T + lam**2, e),
        ),
    ]
    return run_check(
        "04.dls_step",
        dls_step_student,
        cases,
        dls_step_reference,
        mistakes,
        compare=close(atol=1e-8, rtol=1e-7),
        raise_on_fail=raise_on_fail,
        returns="array",
        forbidden=[("np.linalg.inv", np.linalg.inv), ("np.linalg.pinv", np.linalg.pinv)],
    )
