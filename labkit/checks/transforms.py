"""Checks of notebook 01: rotations and homogeneous transforms (paper eq. 1)."""

from __future__ import annotations

import numpy as np

from labkit.checks._core import Case, Mistake, exercise, run_check
from labkit.kinematics import inverse_transform, matrix_from_rotvec, rot_x, rot_y, rot_z

__all__ = ["check_rot_z", "check_inverse_pose", "check_rotation_angle"]

N_CASES = 24
SEED = 1

#: What inverse_pose must do without: a general matrix inverse (and the kit's own answer).
_INVERSES = [
    ("np.linalg.inv", np.linalg.inv),
    ("np.linalg.pinv", np.linalg.pinv),
    ("kin.inverse_transform", inverse_transform),
]


def _angles(seed: int = SEED, n: int = N_CASES) -> list[float]:
    rng = np.random.default_rng(seed)
    fixed = [0.3, -1.2, np.pi / 2, 2.5]
    return fixed + list(rng.uniform(-np.pi, np.pi, n - len(fixed)))


@exercise("01.rot_z", "rot_z(theta): the homogeneous rotation T(z, theta) of eq. (1)")
def check_rot_z(rot_z_student, raise_on_fail: bool | None = None):
    """Check ``rot_z_student(theta) -> (4, 4)`` against :func:`labkit.kinematics.rot_z`."""
    cases = [Case((float(t),), f"theta = {t:.4f} rad") for t in _angles()]
    mistakes = [
        Mistake(
            "rotation sense is clockwise: use [[c, -s], [s, c]] in the top-left block (eq. 1: "
            "row 1 of T(z, theta) is (c, -s, 0, 0))",
            predict=lambda t: rot_z(-t),
        ),
        Mistake(
            "you returned the 3x3 rotation: eq. (1) is the 4x4 homogeneous matrix, with a last "
            "row (0, 0, 0, 1) and a zero translation column",
            predict=lambda t: rot_z(t)[:3, :3],
        ),
        Mistake(
            "you returned the clockwise 3x3 rotation: eq. (1) is 4x4 and row 1 is (c, -s, 0, 0)",
            predict=lambda t: rot_z(-t)[:3, :3],
        ),
        Mistake(
            "theta is in radians already: do not convert it with np.radians / np.deg2rad",
            predict=lambda t: rot_z(np.radians(t)),
        ),
        Mistake(
            "this is a rotation about x: T(z, theta) leaves z fixed (row 3 is (0, 0, 1, 0))",
            predict=lambda t: rot_x(t),
        ),
        Mistake(
            "this is a rotation about y: T(z, theta) leaves z fixed (row 3 is (0, 0, 1, 0))",
            predict=lambda t: rot_y(t),
        ),
        Mistake(
            "cos and sin are swapped: the diagonal holds cos(theta), the off-diagonal +-sin(theta)",
            test=lambda g, e, t: (
                np.allclose(
                    np.asarray(g, float)[:2, :2], [[np.sin(t), -np.cos(t)], [np.cos(t), np.sin(t)]]
                )
                or np.allclose(
                    np.asarray(g, float)[:2, :2], [[np.sin(t), np.cos(t)], [-np.cos(t), np.sin(t)]]
                )
            ),
        ),
        Mistake(
            "the top-left 2x2 block is right but the rest is not: T(z, theta) has 1 at (3, 3) and "
            "(4, 4) and zeros elsewhere",
            test=lambda g, e, t: (
                np.shape(g) == (4, 4) and np.allclose(np.asarray(g, float)[:2, :2], e[:2, :2])
            ),
        ),
    ]
    return run_check(
        "01.rot_z",
        rot_z_student,
        cases,
        rot_z,
        mistakes,
        raise_on_fail=raise_on_fail,
        returns="array",
        forbidden=[("kin.rot_z", rot_z)],
    )


def _poses(seed: int = SEED, n: int = N_CASES) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        T = np.eye(4)
        T[:3, :3] = matrix_from_rotvec(rng.normal(size=3))
        T[:3, 3] = rng.uniform(-0.5, 0.5, 3)
        out.append(T)
    return out


def _inverse_with(R_of, p_of):
    def predict(T):
        R, p = T[:3, :3], T[:3, 3]
        Ti = np.eye(4)
        Ti[:3, :3] = R_of(R)
        Ti[:3, 3] = p_of(R, p)
        return Ti

    return predict


@exercise(
    "01.inverse_pose", "inverse_pose(T): the inverse of a rigid transform without np.linalg.inv"
)
def check_inverse_pose(inverse_pose_student, raise_on_fail: bool | None = None):
    """Check ``inverse_pose_student(T) -> (4, 4)`` against
    :func:`labkit.kinematics.inverse_transform`."""
    cases = [
        Case((T,), f"T = rot_vec/translation pose #{i}:\n{np.round(T, 3)}")
        for i, T in enumerate(_poses())
    ]
    mistakes = [
        Mistake(
            "you transposed the whole 4x4: the translation must be -R^T p (and the last row stays "
            "(0, 0, 0, 1)); transpose only the rotation block",
            predict=lambda T: T.T,
        ),
        Mistake(
            "the translation must be -R^T p: you wrote -p (it forgets that p is in the old frame)",
            predict=_inverse_with(lambda R: R.T, lambda R, p: -p),
        ),
        Mistake(
            "the translation must be -R^T p: you wrote -R p (R, not its transpose)",
            predict=_inverse_with(lambda R: R.T, lambda R, p: -R @ p),
        ),
        Mistake(
            "the translation must be -R^T p: you forgot the minus sign",
            predict=_inverse_with(lambda R: R.T, lambda R, p: R.T @ p),
        ),
        Mistake(
            "the rotation block must be R^T (the inverse of a rotation is its transpose); "
            "you kept R",
            predict=_inverse_with(lambda R: R, lambda R, p: -R.T @ p),
        ),
        Mistake(
            "the rotation block must be R^T and the translation -R^T p; you only negated p",
            predict=_inverse_with(lambda R: R, lambda R, p: -p),
        ),
    ]
    return run_check(
        "01.inverse_pose",
        inverse_pose_student,
        cases,
        inverse_transform,
        mistakes,
        raise_on_fail=raise_on_fail,
        returns="array",
        forbidden=_INVERSES,
    )


def _rounding_past_minus_one() -> np.ndarray:
    """A rotation by pi - 1e-9 whose computed (trace - 1) / 2 is below -1 (found in a few tries)."""
    rng = np.random.default_rng(0)
    while True:
        w = rng.normal(size=3)
        R = matrix_from_rotvec(w / np.linalg.norm(w) * (np.pi - 1e-9))
        if (np.trace(R) - 1.0) / 2.0 < -1.0:
            return R


def _angle_reference(R) -> float:
    return float(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)))


@exercise("01.rotation_angle", "rotation_angle(R): the angle of a rotation matrix, in [0, pi]")
def check_rotation_angle(rotation_angle_student, raise_on_fail: bool | None = None):
    """Check ``rotation_angle_student(R) -> float`` (radians in [0, pi]) from the trace of R."""
    rng = np.random.default_rng(SEED + 1)
    Rs = [np.eye(3), rot_z(np.pi)[:3, :3], rot_x(1e-9)[:3, :3]]
    # near-identity and near-pi rotations whose computed trace rounds past +-3: unclipped arccos
    # gives NaN
    Rs.append(_rounding_past_minus_one())
    Rs += [
        matrix_from_rotvec(rng.normal(size=3) * rng.uniform(0.1, 1.0))
        for _ in range(N_CASES - len(Rs))
    ]
    cases = [Case((R,), f"R =\n{np.round(R, 4)}") for R in Rs]
    mistakes = [
        Mistake(
            "the angle is in radians: do not convert with np.degrees",
            predict=lambda R: np.degrees(_angle_reference(R)),
        ),
        Mistake(
            "theta = arccos((trace(R) - 1) / 2): you forgot the - 1",
            predict=lambda R: np.arccos(np.clip(np.trace(R) / 2.0, -1, 1)),
        ),
        Mistake(
            "operator precedence: `np.trace(R) - 1 / 2` is trace(R) - 0.5 (division first); "
            "write (np.trace(R) - 1) / 2",
            predict=lambda R: np.arccos(np.clip(np.trace(R) - 0.5, -1, 1)),
        ),
        Mistake(
            "operator precedence: `np.trace(R) - 1 / 2` is trace(R) - 0.5 (division first); "
            "write (np.trace(R) - 1) / 2",
            predict=lambda R: np.arccos(np.trace(R) - 0.5),
        ),
        Mistake(
            "theta = arccos((trace(R) - 1) / 2): you forgot to divide by 2",
            predict=lambda R: np.arccos(np.clip(np.trace(R) - 1.0, -1, 1)),
        ),
        Mistake(
            "rounding can push (trace(R) - 1) / 2 just outside [-1, 1] for angles near 0 or pi, "
            "and arccos then returns NaN: clip it with np.clip(x, -1.0, 1.0) first",
            test=lambda g, e, R: not np.all(np.isfinite(np.asarray(g, float))),
        ),
    ]
    return run_check(
        "01.rotation_angle",
        rotation_angle_student,
        cases,
        _angle_reference,
        mistakes,
        raise_on_fail=raise_on_fail,
    )
