r"""Numeric code generated from the derivation: the symbolic and numeric halves of the kit
check each other.

:func:`pose_from_joints` is ``sympy.lambdify`` of the derived (corrected) eq. (6);
:func:`joints_from_pose` chains lambdified eq. (26) expressions with the kit's branch
convention (:data:`labkit.kinematics.BRANCH_LABELS`): shoulder 0 is
:math:`\theta_1 = \operatorname{atan2}(p_y, p_x)`, 1 is that minus :math:`\pi`; elbow 0 the
:math:`+\sqrt{1-k^2}` root of eq. (13), 1 the minus root; wrist 0 is :math:`\theta_4` of eq. (18),
1 the flip of eq. (25). :math:`\theta_6` is taken from row 2 of eq. (21), as the kit's solver does.
Angles are wrapped to :math:`(-\pi, \pi]`.

Examples
--------
>>> import numpy as np
>>> from labkit.kinematics import SEED_ARM as arm
>>> from labkit.symbolic import codegen
>>> q = np.array([0.3, 0.6, 1.9, 0.4, -0.7, 1.1])
>>> lengths = (arm.d1, arm.d2, arm.d3, arm.d4, arm.d5)
>>> np.allclose(codegen.pose_from_joints(q, lengths), arm.fk(q))
True
>>> Q, valid = codegen.joints_from_pose(arm.fk(q), lengths)
>>> Q.shape, int(valid.sum())  # the 4 back-reach branches are out of reach here
((8, 6), 4)
>>> np.allclose(codegen.pose_from_joints(Q[valid], lengths), arm.fk(q))
True
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import sympy as sp

from labkit._validate import MAX_LENGTH, as_float_array, as_joints, as_poses
from labkit.errors import NonFiniteError, OutOfRangeError, ShapeError
from labkit.kinematics.rotations import wrap_angle
from labkit.kinematics.seed_arm import SEED_ARM
from labkit.symbolic import dh
from labkit.symbolic.derivation import fk_expressions, ik_expressions

__all__ = ["pose_from_joints", "joints_from_pose", "fk_source"]

_C = [dh.c[i] for i in range(1, 7)]
_S = [dh.s[i] for i in range(1, 7)]
_R = [dh.r[i][j] for i in (1, 2, 3) for j in (1, 2, 3)]
_P = [dh.px, dh.py, dh.pz]
_ARGS_FK = _C + _S + [dh.c23, dh.s23] + list(dh.d[:4])


@lru_cache(maxsize=None)
def _fk():
    ex = fk_expressions(SEED_ARM)  # eq. (6) holds for the family: the lengths are arguments
    keys = ["r11", "r12", "r13", "px", "r21", "r22", "r23", "py", "r31", "r32", "r33", "pz"]
    return sp.lambdify(_ARGS_FK, [ex[k] for k in keys], "numpy", cse=True)


def fk_source() -> str:
    """The Python source that ``lambdify`` wrote for eq. (6), for a student to read."""
    import inspect

    return inspect.getsource(_fk())


def _as_lengths(lengths) -> np.ndarray:
    """``(d1, d2, d3, d4[, d5])`` as a float64 array of shape (4 or 5, ...) (one set per point
    allowed)."""
    what = "lengths (d1, d2, d3, d4, d5), e.g. (arm.d1, arm.d2, arm.d3, arm.d4, arm.d5)"
    if lengths is None:
        raise ShapeError(f"expected {what}, got None")
    try:
        arr = as_float_array(lengths, "lengths", (), finite=False)
    except ShapeError as exc:
        raise ShapeError(f"expected numeric {what}: {exc}") from None
    if arr.ndim == 0 or arr.shape[0] not in (4, 5):
        raise ShapeError(f"expected {what}, got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise NonFiniteError(
            f"lengths contain NaN or infinity: {lengths!r}; pass the arm's finite d1 .. d5"
        )
    if np.any(np.abs(arr) > MAX_LENGTH):
        raise OutOfRangeError(f"lengths must be within +-{MAX_LENGTH:g} m, got {lengths!r}")
    return arr


def pose_from_joints(q, lengths) -> np.ndarray:
    """Flange pose(s) ``(..., 4, 4)`` from joints ``(..., 6)`` by the lambdified derived eq. (6).

    ``lengths`` is ``(d1, d2, d3, d4, d5)`` (``d5`` is unused: it belongs to the tool, eq. 7).
    """
    q = as_joints(q)
    lengths = _as_lengths(lengths)
    c, s = np.cos(q), np.sin(q)
    c23, s23 = np.cos(q[..., 1] + q[..., 2]), np.sin(q[..., 1] + q[..., 2])
    vals = _fk()(*np.moveaxis(c, -1, 0), *np.moveaxis(s, -1, 0), c23, s23, *lengths[:4])
    T = np.zeros(q.shape[:-1] + (4, 4))
    for k, v in enumerate(vals):
        T[..., k // 4, k % 4] = v
    T[..., 3, 3] = 1.0
    return T


@lru_cache(maxsize=None)
def _ik():
    ik = ik_expressions(SEED_ARM)
    a, b, k, pm = (dh.SYMBOLS[n] for n in ("a", "b", "k", "pm"))
    d1, d2, d3, d4 = dh.d[:4]
    f = {}
    f["k"] = sp.lambdify([_C[0], _S[0], *_P, d1, d2, d3, d4], ik["k"], "numpy")
    f["theta3"] = sp.lambdify([k, pm, d3, d4], ik["theta3"], "numpy")
    f["theta23"] = sp.lambdify(
        [a, b, _C[2], _S[2], d2, d3, d4], sp.atan2(ik["s23"], ik["c23"]), "numpy"
    )
    wrist = [_C[0], _S[0], dh.c23, dh.s23, *_R]
    f["theta4"] = sp.lambdify(wrist, ik["theta4"], "numpy")
    f["theta5"] = sp.lambdify(wrist + [_C[3], _S[3]], ik["theta5"], "numpy")
    f["theta6"] = sp.lambdify(wrist + [_C[3], _S[3]], ik["theta6_row2"], "numpy")
    return f


def joints_from_pose(T, lengths) -> tuple[np.ndarray, np.ndarray]:
    """All 8 IK branches of flange pose(s) ``(..., 4, 4)`` by the lambdified eq. (26).

    Returns ``q`` ``(..., 8, 6)`` (branch ``b = 4*shoulder + 2*elbow + wrist``) and ``valid``
    ``(..., 8)``, False where :math:`|k| > 1` (out of reach); invalid rows are 0.
    """
    T = as_poses(T)
    lengths = _as_lengths(lengths)
    f = _ik()
    d1, d2, d3, d4 = lengths[:4]
    R = [T[..., i, j] for i in range(3) for j in range(3)]
    px, py, pz = T[..., 0, 3], T[..., 1, 3], T[..., 2, 3]
    lead = T.shape[:-2]
    q = np.zeros(lead + (8, 6))
    valid = np.zeros(lead + (8,), dtype=bool)
    phi = np.arctan2(py, px)  # eq. (11)
    with np.errstate(invalid="ignore"):
        for shoulder in (0, 1):
            th1 = wrap_angle(phi - shoulder * np.pi, include_upper=True)
            c1, s1 = np.cos(th1), np.sin(th1)
            k = f["k"](c1, s1, px, py, pz, d1, d2, d3, d4)
            ok = np.abs(k) <= 1.0 + 1e-12
            k = np.clip(k, -1.0, 1.0)
            for elbow in (0, 1):
                th3 = f["theta3"](k, 1.0 - 2.0 * elbow, d3, d4)
                a = c1 * px + s1 * py - d1
                th23 = f["theta23"](a, pz, np.cos(th3), np.sin(th3), d2, d3, d4)
                th2 = th23 - th3
                c23, s23 = np.cos(th23), np.sin(th23)
                th4 = f["theta4"](c1, s1, c23, s23, *R)
                c4, s4 = np.cos(th4), np.sin(th4)
                th5 = f["theta5"](c1, s1, c23, s23, *R, c4, s4)
                th6 = f["theta6"](c1, s1, c23, s23, *R, c4, s4)
                for wrist in (0, 1):
                    b = 4 * shoulder + 2 * elbow + wrist
                    if wrist:  # eq. (25)
                        w = (th4 + np.pi, -th5, th6 + np.pi)
                    else:
                        w = (th4, th5, th6)
                    row = np.stack([th1, th2, th3, *w], axis=-1)
                    q[..., b, :] = np.where(ok[..., None], wrap_angle(row, include_upper=True), 0.0)
                    valid[..., b] = ok
    return q, valid
