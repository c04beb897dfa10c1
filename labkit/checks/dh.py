"""Checks of notebook 02: the modified DH link transform (eq. 2) and forward kinematics
(eqs. 3-7)."""

from __future__ import annotations

import numpy as np

from labkit.checks._core import Case, Mistake, exercise, run_check
from labkit.kinematics import SEED_ARM, link_transform_modified, link_transform_standard

__all__ = ["check_link_transform", "check_fk_seed_arm"]

N_CASES = 24
SEED = 2


@exercise(
    "02.link_transform", "link_transform(a, alpha, d, theta): the modified DH matrix of eq. (2)"
)
def check_link_transform(link_transform_student, raise_on_fail: bool | None = None):
    """Check ``link_transform_student(a, alpha, d, theta) -> (4, 4)`` against eq. (2)."""
    rng = np.random.default_rng(SEED)
    rows = [(0.05, np.pi / 2, 0.0, 0.4), (0.07, np.pi / 2, 0.30, -1.1), (0.27, 0.0, 0.0, 0.8)]
    rows += [
        (
            rng.uniform(0.02, 0.4),
            rng.choice([np.pi / 2, -np.pi / 2, rng.uniform(-np.pi, np.pi)]),
            rng.uniform(0.02, 0.4),
            rng.uniform(-np.pi, np.pi),
        )
        for _ in range(N_CASES - len(rows))
    ]
    cases = [
        Case(
            tuple(float(v) for v in r),
            "a = {:.3f}, alpha = {:.3f}, d = {:.3f}, theta = {:.3f}".format(*r),
        )
        for r in rows
    ]
    mistakes = [
        Mistake(
            "this is standard DH: the modified convention rotates about x first, "
            "T = Rx(alpha_{i-1}) Dx(a_{i-1}) Rz(theta_i) Dz(d_i) (eq. 2); standard DH is the same "
            "as multiplying the factors right to left, Dz(d) Rz(theta) Dx(a) Rx(alpha)",
            predict=link_transform_standard,
        ),
        Mistake(
            "the sign of sin(alpha) is flipped: "
            "row 2 of eq. (2) is (s(theta) c(alpha), c(theta) c(alpha), -s(alpha), -s(alpha) d)",
            predict=lambda a, al, d, th: link_transform_modified(a, -al, d, th),
        ),
        Mistake(
            "a and d are swapped: a_{i-1} is the x translation (row 1, column 4), "
            "d_i the translation along the new z",
            predict=lambda a, al, d, th: link_transform_modified(d, al, a, th),
        ),
        Mistake(
            "alpha and theta are swapped: alpha_{i-1} twists about x, theta_i turns about z",
            predict=lambda a, al, d, th: link_transform_modified(a, th, d, al),
        ),
        Mistake(
            "the angles are in radians already: do not convert alpha and theta with np.radians",
            predict=lambda a, al, d, th: link_transform_modified(
                a, np.radians(al), d, np.radians(th)
            ),
        ),
    ]
    return run_check(
        "02.link_transform",
        link_transform_student,
        cases,
        link_transform_modified,
        mistakes,
        raise_on_fail=raise_on_fail,
        returns="array",
        forbidden=[("kin.link_transform_modified", link_transform_modified)],
    )


def _fk_with(rows, order=1, tool=False):
    """FK of the seed arm from (a, alpha, d, offset) rows; ``order=-1`` multiplies right to left."""

    def predict(q):
        Ts = [link_transform_modified(a, al, d, qi + off) for (a, al, d, off), qi in zip(rows, q)]
        if tool:
            Ts.append(SEED_ARM.T_67)
        T = np.eye(4)
        for A in Ts[::order]:
            T = T @ A
        return T

    return predict


@exercise("02.fk_seed_arm", "fk(q): the flange pose T_06 of the seed arm, eqs. (3)-(6)")
def check_fk_seed_arm(fk_student, raise_on_fail: bool | None = None):
    """Check ``fk_student(q) -> (4, 4)``, the flange pose ``T_06`` of :data:`SEED_ARM` (eq. 5)."""
    q_all = SEED_ARM.random_joints(N_CASES - 2, seed=SEED)
    q_list = [np.zeros(6), np.radians([20, 50, 110, 0, 60, 0])] + list(q_all)
    cases = [Case((np.asarray(q, float),), f"q = {np.round(q, 3).tolist()} rad") for q in q_list]
    t = SEED_ARM.dh
    rows = list(zip(t.a, t.alpha, t.d, t.offset))
    no_offsets = [(a, al, d, 0.0) for a, al, d, _ in rows]
    std = lambda q: _std_fk(rows, q)  # noqa: E731
    mistakes = [
        Mistake(
            "you forgot the theta offsets of pi on joints 4 and 5 (eq. 3: -c4, s4 in the first row "
            "of 3T4 and -c5, s5 in that of 4T5, i.e. theta4 = q4 + pi, theta5 = q5 + pi)",
            predict=_fk_with(no_offsets),
        ),
        Mistake(
            "only joint 4's offset of pi is there: "
            "joint 5 also has theta5 = q5 + pi (eq. 3: 4T5 starts with -c5, s5)",
            predict=_fk_with([rows[0], rows[1], rows[2], rows[3], no_offsets[4], rows[5]]),
        ),
        Mistake(
            "only joint 5's offset of pi is there: "
            "joint 4 also has theta4 = q4 + pi (eq. 3: 3T4 starts with -c4, s4)",
            predict=_fk_with([rows[0], rows[1], rows[2], no_offsets[3], rows[4], rows[5]]),
        ),
        Mistake(
            "the offsets of pi belong to joints 4 and 5, i.e. q[3] and q[4] (Python counts from "
            "0): yours are one joint early",
            predict=_fk_with(
                [
                    rows[0],
                    rows[1],
                    (*rows[2][:3], np.pi),
                    (*rows[3][:3], np.pi),
                    no_offsets[4],
                    rows[5],
                ]
            ),
        ),
        Mistake(
            "q is in radians already: do not convert it with np.radians",
            predict=lambda q: SEED_ARM.fk(np.radians(q)),
        ),
        Mistake(
            "this is T_07, the tool pose of eq. (7): T_06 (eq. 5) stops at the flange, without 6T7",
            predict=_fk_with(rows, tool=True),
        ),
        Mistake(
            "you multiplied right to left: T_06 = 0T1 1T2 2T3 3T4 4T5 5T6, the base first (eq. 5)",
            predict=_fk_with(rows, order=-1),
        ),
        Mistake(
            "this is standard DH: the modified convention rotates about x first, "
            "T = Rx(alpha_{i-1}) Dx(a_{i-1}) Rz(theta_i) Dz(d_i) (eq. 2)",
            predict=std,
        ),
        Mistake(
            "the rotation block is right in every case you got wrong, the position column is not: "
            "check the lengths of each link (a and d of the DH table)",
            test=lambda g, e, q: (
                np.shape(g) == (4, 4)
                and np.allclose(np.asarray(g, float)[:3, :3], e[:3, :3], atol=1e-9)
            ),
        ),
    ]
    return run_check(
        "02.fk_seed_arm",
        fk_student,
        cases,
        SEED_ARM.fk,
        mistakes,
        raise_on_fail=raise_on_fail,
        returns="array",
        forbidden=[("arm.fk", type(SEED_ARM).fk), ("arm.fk_tool", type(SEED_ARM).fk_tool)],
    )


def _std_fk(rows, q):
    T = np.eye(4)
    for (a, al, d, off), qi in zip(rows, q):
        T = T @ link_transform_standard(a, al, d, qi + off)
    return T
