r"""Checks of notebook 04b (your own arm): an arm built from its data sheet's DH table, and
forward kinematics of any standard-DH table (the product of eq. 3 in the other convention).

An arm is judged by what it does, not by its table's entries: it must put the flange where the
kit's model does at seeded joint configurations (the first all zeros, the data sheet's
drawing). When it does not, the hints name the usual slips -- the modified convention for a
standard table, degrees left unconverted, a twist's sign, ``a`` and ``d`` swapped
in a row, the joint offset forgotten -- each predicted by building the model's arm with that
slip.

Examples
--------
>>> from labkit.checks.own_arm import check_irb120_arm, irb120_rows
>>> from labkit.kinematics import SerialArm
>>> def irb120_arm():                   # a student who forgot q2's offset
...     rows = [dict(r, offset=0.0) for r in irb120_rows()]
...     return SerialArm.from_dh(rows, convention="standard")
>>> res = check_irb120_arm(irb120_arm, raise_on_fail=False)
>>> res.status, res.hint.split(":")[0]
('failed', 'the joint offset is missing')
"""

from __future__ import annotations

import numpy as np

from labkit.checks._core import Case, Mistake, close, exercise, run_check
from labkit.kinematics import SerialArm, models

__all__ = [
    "check_irb120_arm",
    "check_fk_standard",
    "irb120_rows",
    "irb120_arm_reference",
    "fk_standard_reference",
]

SEED = 14
#: Joint configurations at which the student's arm must agree with the model (the first is 0).
N_POSES = 16
#: Flange poses agree within this (m, and the rotation matrix entries).
POSE_TOL = 1e-9
N_CASES = 12
_COLUMNS = ("a", "alpha", "d", "offset")


def irb120_rows() -> list[dict]:
    """The ABB IRB 120's standard DH rows, ``a``, ``alpha``, ``d``, ``offset`` (m, rad), as
    :func:`labkit.kinematics.models.irb120` has them."""
    return [{k: float(getattr(r, k)) for k in _COLUMNS} for r in models.get("irb120").rows]


def _poses() -> np.ndarray:
    """The joint configurations (N_POSES, 6) of the check: zeros, then seeded random ones."""
    Q = models.get("irb120").random_joints(N_POSES, seed=SEED)
    Q[0] = 0.0
    return Q


def _flanges(rows, convention: str = "standard") -> np.ndarray:
    return SerialArm.from_dh(rows, convention=convention, name="irb120").fk(_poses())


def irb120_arm_reference() -> np.ndarray:
    """What the check compares: the IRB 120's flange poses ``(N_POSES, 4, 4)`` at its joints."""
    return _flanges(irb120_rows())


def _flanges_of(arm) -> np.ndarray:
    """The student's answer as flange poses: an arm (or a list of standard rows) at the check's
    joints."""
    if not isinstance(arm, SerialArm):
        arm = SerialArm.from_dh(list(arm), convention="standard")
    return arm.fk(_poses())


def _variant(change_row=None, rows_only=None, convention="standard"):
    """``predict`` of a mistake: the model's flanges with ``change_row(k, row)`` applied to the
    rows ``rows_only`` (default all), built in ``convention``."""

    def predict():
        rows = irb120_rows()
        for k, r in enumerate(rows):
            if change_row is not None and (rows_only is None or k in rows_only):
                change_row(r)
        return _flanges(rows, convention)

    return predict


def _scale(cols, factor):
    def change(r):
        for c in cols:
            r[c] *= factor

    return change


def _swap_a_d(r):
    r["a"], r["d"] = r["d"], r["a"]


def _flip_alpha(r):
    r["alpha"] = -r["alpha"]


def _no_offset(r):
    r["offset"] = 0.0


def _table_mistakes() -> list[Mistake]:
    rows = irb120_rows()
    out = [
        Mistake(
            "this is the modified (Craig) convention: the IRB 120's table is standard DH, "
            'SerialArm.from_dh(rows, convention="standard"): row i is '
            "T = Rz(theta_i) Dz(d_i) Dx(a_i) Rx(alpha_i)",
            predict=_variant(convention="modified"),
        ),
        Mistake(
            "the angles are in degrees: alpha and offset are radians (np.radians(-90) or "
            "-np.pi / 2)",
            predict=_variant(_scale(("alpha", "offset"), 180 / np.pi)),
        ),
        Mistake(
            "the joint offset is missing: at q = 0 the drawing has the upper arm vertical, so "
            "theta_2 = q_2 - 90 deg; put offset=-np.pi / 2 in row 2",
            predict=_variant(_no_offset),
        ),
        Mistake(
            "every alpha has the wrong sign: alpha_i turns z_(i-1) into z_i about x_i, "
            "right-handed",
            predict=_variant(_flip_alpha),
        ),
    ]
    for k, r in enumerate(rows):
        if abs(r["a"] - r["d"]) > POSE_TOL:
            out.append(
                Mistake(
                    f"row {k + 1}: a and d are swapped: a is the distance along x_i between the "
                    "z axes, d the distance along z_(i-1), the joint axis",
                    predict=_variant(_swap_a_d, {k}),
                )
            )
        if abs(r["alpha"]) > POSE_TOL:
            out.append(
                Mistake(
                    f"row {k + 1}: alpha has the wrong sign: alpha_i turns z_(i-1) into z_i "
                    "about x_i, right-handed; check it against the drawing's joint axes",
                    predict=_variant(_flip_alpha, {k}),
                )
            )
    return out


@exercise("04b.irb120_arm", "irb120_arm(): the ABB IRB 120 from its data sheet's DH table")
def check_irb120_arm(irb120_arm_student, raise_on_fail: bool = True):
    """Check ``irb120_arm_student() -> SerialArm``: its flange poses at q = 0 (the data sheet's
    drawing) and at seeded random joints must be the IRB 120's."""
    cases = [Case((), f"the IRB 120 at q = 0 and {N_POSES - 1} random joint configurations")]
    return run_check(
        "04b.irb120_arm",
        irb120_arm_student,
        cases,
        irb120_arm_reference,
        _table_mistakes(),
        compare=close(atol=POSE_TOL, rtol=0.0),
        raise_on_fail=raise_on_fail,
        postprocess=_flanges_of,
    )


# -- forward kinematics of a standard table --------------------------------------------------------
def _standard(a, alpha, d, theta) -> np.ndarray:
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def _modified(a, alpha, d, theta) -> np.ndarray:
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array(
        [
            [ct, -st, 0.0, a],
            [st * ca, ct * ca, -sa, -sa * d],
            [st * sa, ct * sa, ca, ca * d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def _product(rows, q, link=_standard, offsets=True, reverse=False) -> np.ndarray:
    As = [
        link(r["a"], r["alpha"], r["d"], qi + (r.get("offset", 0.0) if offsets else 0.0))
        for r, qi in zip(rows, q)
    ]
    T = np.eye(4)
    for A in reversed(As) if reverse else As:
        T = T @ A
    return T


def fk_standard_reference(rows, q) -> np.ndarray:
    r"""Flange pose ``(4, 4)`` of an all-revolute standard-DH table at joints ``q`` (n,):
    :math:`\prod_i R_z(q_i + \text{offset}_i) D_z(d_i) D_x(a_i) R_x(\alpha_i)`."""
    arm = SerialArm.from_dh([dict(r, joint="R") for r in rows], convention="standard")
    return arm.fk(np.asarray(q, dtype=float))


def _tables() -> list[tuple[str, list[dict]]]:
    out = []
    for name in ("irb120", "ur5", "irb140"):
        out.append(
            (name, [{k: float(getattr(r, k)) for k in _COLUMNS} for r in models.get(name).rows])
        )
    rng = np.random.default_rng(SEED)
    for k, n in enumerate((2, 3, 5)):
        rows = [
            dict(
                a=float(rng.uniform(-0.4, 0.4)),
                alpha=float(rng.choice([0.0, np.pi / 2, -np.pi / 2, rng.uniform(-3, 3)])),
                d=float(rng.uniform(-0.3, 0.3)),
                offset=float(rng.uniform(-1, 1)),
            )
            for _ in range(n)
        ]
        out.append((f"a random {n}R table", rows))
    return out


@exercise("04b.fk_standard", "fk_standard(rows, q): forward kinematics of a standard DH table")
def check_fk_standard(fk_standard_student, raise_on_fail: bool = True):
    """Check ``fk_standard_student(rows, q) -> (4, 4)`` on the IRB 120, UR5, IRB 140 and random
    tables with offsets."""
    rng = np.random.default_rng(SEED + 1)
    cases = []
    tables = _tables()
    for i in range(N_CASES):
        name, rows = tables[i % len(tables)]
        q = rng.uniform(-np.pi, np.pi, len(rows))
        cases.append(Case((rows, q), f"{name}, q = {np.round(q, 3).tolist()}"))
    mistakes = [
        Mistake(
            "this is the modified (Craig) link transform Rx(alpha) Dx(a) Rz(theta) Dz(d): a "
            "standard row is T = Rz(theta) Dz(d) Dx(a) Rx(alpha)",
            predict=lambda rows, q: _product(rows, q, link=_modified),
        ),
        Mistake(
            "the offsets are missing: theta_i = q_i + offset_i",
            predict=lambda rows, q: _product(rows, q, offsets=False),
        ),
        Mistake(
            "the product is in the wrong order: T_0n = T_01 T_12 ... T_(n-1)n, the base's "
            "link first",
            predict=lambda rows, q: _product(rows, q, reverse=True),
        ),
    ]
    return run_check(
        "04b.fk_standard",
        fk_standard_student,
        cases,
        fk_standard_reference,
        mistakes,
        raise_on_fail=raise_on_fail,
    )
