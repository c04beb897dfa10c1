r"""Closed-form IK for every arm of the paper's family, found from the arm's own DH table.

The paper's arm (eq. 3) has a shoulder offset :math:`d_1` between the waist axis and the
perpendicular shoulder axis, two parallel axes (shoulder, elbow) :math:`d_2` apart, an elbow
offset :math:`d_3` and forearm :math:`d_4` to a spherical wrist whose three axes meet at the
wrist centre, and no lateral offset. Real arms of that structure (ABB IRB 120, IRB 140, ...)
are tabled differently: another convention, other joint senses and zero angles, a base height,
a flange distance. :func:`detect` finds, from the table alone, the lengths
:math:`d_1 \dots d_4` of the paper's arm :math:`P` and the map

.. math::

    \mathrm{fk}_A\big(s \odot (q - q^*)\big) = B\, \mathrm{fk}_P(q)\, F

(signs :math:`s`, zero shifts :math:`q^*`, constant poses :math:`B, F`) by matching the joint
axes as lines: with the product-of-exponentials form of FK, two arms whose joint axes agree
(up to a rigid :math:`B` and each axis' direction) have flange poses related as above. The map
is then checked on random joints; an arm that does not satisfy it has no closed form here
(:class:`~labkit.errors.NoClosedFormError`).

IK of the arm is then the paper's eqs. (8)-(26) on :math:`B^{-1} T F^{-1}`, each of the 8
branches mapped back and **verified by FK**, all in one compiled pass per pose: a branch is
valid only if the arm's own FK (its table, base and convention) at the returned joints
reproduces the pose (:data:`VERIFY_TOL`), so no wrong branch is ever flagged valid. The check
costs no trigonometric call: the closed form knows each angle's cosine and sine (the unit pair
whose atan2 it returns) before the angle itself, and the map turns them by the constant shift.
A block of poses goes through four passes: the closed form's quantities, the FK checks of all
its branches in one vectorised loop, its atan2 calls in another, the mapped branches.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numba import prange

from labkit._validate import as_poses
from labkit.errors import UnreachableError
from labkit.kinematics import arm as _arm
from labkit.kinematics import closed_form
from labkit.kinematics._kernels import (
    PARALLEL_MIN_BATCH,
    _link,
    atan2,
    atan2_array,
    kernel,
    run_batch,
)
from labkit.kinematics.closed_form import LIMIT_TOL, N_BRANCHES, _wrap_once
from labkit.kinematics.dh import inverse_transform

__all__ = ["FamilySolver", "detect", "why_not", "paper_arm", "GEOMETRY_TOL", "VERIFY_TOL"]

#: Tolerance (m, or cosine) of the geometric tests on the joint axes and of the map's check.
GEOMETRY_TOL = 1e-9
#: A branch is valid if the arm's FK reproduces the pose to this (max abs entry of the 3 x 4
#: part, m and unitless), scaled by ``max(1, reach)``.
VERIFY_TOL = 1e-8
#: Random joint vectors on which the map is checked when an arm is detected.
CHECK_SAMPLES = 16


def paper_arm(d1, d2, d3, d4, name="paper"):
    """The paper's arm (eq. 3) with lengths ``d1..d4`` as a SerialArm (no tool, no limits)."""
    from labkit.kinematics.serial import SerialArm

    h = math.pi / 2
    rows = [
        dict(a=0.0, alpha=0.0, d=0.0),
        dict(a=d1, alpha=h, d=0.0),
        dict(a=d2, alpha=0.0, d=0.0),
        dict(a=d3, alpha=h, d=d4, offset=math.pi),
        dict(a=0.0, alpha=h, d=0.0, offset=math.pi),
        dict(a=0.0, alpha=h, d=0.0),
    ]
    return SerialArm.from_dh(rows, name=name)


def _axes(arm, q):
    """Joint axis lines (points (6, 3), unit directions (6, 3)) at joints q, in the world."""
    F = arm.fk_all(q)
    idx = np.arange(arm.n) + (0 if arm.convention == "standard" else 1)
    return F[idx, :3, 3], F[idx, :3, 2]


def _closest(p1, u1, p2, u2):
    """Closest points of two lines and their distance (any point on parallel lines)."""
    w = p1 - p2
    b = float(u1 @ u2)
    den = 1.0 - b * b
    if den < GEOMETRY_TOL:
        t1 = 0.0
        t2 = float(u2 @ w)
    else:
        d, e = float(u1 @ w), float(u2 @ w)
        t1 = (b * e - d) / den
        t2 = (e - b * d) / den
    c1, c2 = p1 + t1 * u1, p2 + t2 * u2
    return c1, c2, float(np.linalg.norm(c1 - c2))


def _rot(u, th):
    K = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
    return np.eye(3) + math.sin(th) * K + (1 - math.cos(th)) * (K @ K)


def _angle_about(u, v0, vt):
    return math.atan2(float(u @ np.cross(v0, vt)), float(v0 @ vt))


def _same_line(p, u, pt, ut, tol):
    return abs(abs(float(u @ ut)) - 1.0) < tol and np.linalg.norm(np.cross(p - pt, ut)) < tol


class _NotFamily(Exception):
    pass


def _identify(arm):
    """(d, s, q_star, B, F) of the map in the module docstring, or _NotFamily(reason)."""
    if arm.n != 6 or any(t != "R" for t in arm.joint_types):
        raise _NotFamily("the paper's family has 6 revolute joints")
    tol = GEOMETRY_TOL * max(1.0, arm.max_reach)
    p, u = _axes(arm, np.zeros(6))
    if abs(u[0] @ u[1]) > GEOMETRY_TOL or abs(u[2] @ u[3]) > GEOMETRY_TOL:
        raise _NotFamily("axes 1-2 and 3-4 are not perpendicular")
    if np.linalg.norm(np.cross(u[1], u[2])) > GEOMETRY_TOL:
        raise _NotFamily("axes 2 and 3 are not parallel")
    c4, c5, gap45 = _closest(p[3], u[3], p[4], u[4])
    W = c4
    if gap45 > tol or np.linalg.norm(np.cross(W - p[5], u[5])) > tol:
        raise _NotFamily("the wrist is not spherical (axes 4, 5, 6 do not meet in one point)")
    d1 = _closest(p[0], u[0], p[1], u[1])[2]
    d2 = _closest(p[1], u[1], p[2], u[2])[2]
    f3, f4, d3 = _closest(p[2], u[2], p[3], u[3])
    d4 = float(np.linalg.norm(W - f4))
    if d2 <= tol or math.hypot(d3, d4) <= tol:
        raise _NotFamily("the arm has no elbow (d2 or the forearm is 0)")
    # the elbow offset may turn either way (a mirror of the paper's elbow: d3 < 0 in eq. 13)
    reason = "no match"
    for d3s in (d3, -d3) if d3 > tol else (d3,):
        try:
            return _match(arm, p, u, W, (d1, d2, d3s, d4), tol)
        except _NotFamily as exc:
            reason = str(exc)
    raise _NotFamily(reason)


def _match(arm, p, u, W, d, tol):
    """The map onto the paper's arm with lengths ``d`` (module docstring), or _NotFamily."""
    d1, d2, d3, d4 = d
    P = paper_arm(d1, d2, d3, d4)
    pP, uP = _axes(P, np.zeros(6))
    # B from axes 1 and 2 (joint 1's sense fixes s1 = +1)
    s = np.ones(6)
    found = None
    for s2 in (1.0, -1.0):
        a1, b1, _ = _closest(p[0], u[0], p[1], s2 * u[1])
        a1P, b1P, _ = _closest(pP[0], uP[0], pP[1], uP[1])
        if d1 > tol:
            xA, xP = (b1 - a1) / d1, (b1P - a1P) / d1
        else:
            xA, xP = np.cross(u[0], s2 * u[1]), np.cross(uP[0], uP[1])
            xA, xP = xA / np.linalg.norm(xA), xP / np.linalg.norm(xP)
        KA, KP = np.eye(4), np.eye(4)
        KA[:3, :3] = np.column_stack([xA, np.cross(u[0], xA), u[0]])
        KA[:3, 3] = a1
        KP[:3, :3] = np.column_stack([xP, np.cross(uP[0], xP), uP[0]])
        KP[:3, 3] = a1P
        B = KA @ inverse_transform(KP)
        if np.abs(B[:3, :3] @ uP[1] - s2 * u[1]).max() < GEOMETRY_TOL * 10:
            found = (s2, B)
            break
    if found is None:
        raise _NotFamily("axes 1 and 2 do not match the paper's shoulder")
    s[1], B = found
    Bi = inverse_transform(B)
    # targets in P's coordinates
    pt = (Bi[:3, :3] @ p.T).T + Bi[:3, 3]
    ut = (Bi[:3, :3] @ u.T).T
    Wt = Bi[:3, :3] @ W + Bi[:3, 3]
    q_star = np.zeros(6)
    for j in range(1, 5):  # turn joint j+1 (0-based j) so that P's axis j+1 meets A's
        pq, uq = _axes(P, q_star)
        WP = P.fk_all(q_star)[4, :3, 3]
        ax_p, ax_u = pq[j], uq[j]
        p0, u0 = pq[j + 1], uq[j + 1]
        c_ax, c_ln, dist = _closest(ax_p, ax_u, p0, u0)
        cands = []
        if dist > tol:
            ct_ax, ct_ln, _ = _closest(ax_p, ax_u, pt[j + 1], ut[j + 1])
            v0, vt = c_ln - c_ax, ct_ln - ct_ax
            v0, vt = v0 - (v0 @ ax_u) * ax_u, vt - (vt @ ax_u) * ax_u
            cands.append(_angle_about(ax_u, v0, vt))
        else:
            v0 = u0 - (u0 @ ax_u) * ax_u
            for sg in (1.0, -1.0):
                vt = sg * ut[j + 1] - (sg * ut[j + 1] @ ax_u) * ax_u
                cands.append(_angle_about(ax_u, v0, vt))
        ok = False
        for th in cands:
            R = _rot(ax_u, th)
            p1 = R @ (p0 - ax_p) + ax_p
            u1 = R @ u0
            W1 = R @ (WP - ax_p) + ax_p
            if not _same_line(p1, u1, pt[j + 1], ut[j + 1], tol * 10):
                continue
            if j == 2 and np.linalg.norm(W1 - Wt) > tol * 10:
                continue
            q_star[j] = th
            s[j + 1] = 1.0 if u1 @ ut[j + 1] > 0 else -1.0
            ok = True
            break
        if not ok:
            raise _NotFamily(f"axis {j + 2} does not match the paper's arm")
    F = inverse_transform(P.fk(q_star)) @ Bi @ arm.fk(np.zeros(6))
    rng = np.random.default_rng(0)
    qP = rng.uniform(-math.pi, math.pi, size=(CHECK_SAMPLES, 6))
    lhs = arm.fk(s * (qP - q_star))
    rhs = B @ P.fk(qP) @ F
    if np.abs(lhs - rhs).max() > VERIFY_TOL * max(1.0, arm.max_reach):
        raise _NotFamily("its FK does not match the paper's arm (a lateral offset?)")
    return (d1, d2, d3, d4), s, q_star, B, F


# Packed constants of one arm (FamilySolver._packed), read by the kernels below:
#   M (4, 4, 4): tool^-1, B^-1, F^-1 and the arm's base pose;
#   J (7, 10): rows 0-5 per joint, the table's a, cos alpha, sin alpha, d, then cos k, sin k of
#     the constant shift k = offset - s q* (the arm's DH angle is s q_paper + k), s, q*, q_min,
#     q_max; row 6 the paper's d1..d4 and the verification tolerance (row _PAR).
_A, _CA, _SA, _D, _CK, _SK, _S, _QS, _LO, _HI = range(10)
_PAR = 6
#: Poses per block of the batch kernels: each block allocates its scratch once, and its atan2
#: arguments (2 x 21 doubles a pose) and FK-check lanes (2 x 96 a pose) stay in the L1 and L2
#: caches between the passes (64 poses were slower, 16 no faster).
BLOCK = 32
_NA = closed_form.N_ATAN2


@kernel(inline="always")
def _rigid_mul(A, B, C):
    # C <- A @ B for rigid 4 x 4 A and B (last rows [0 0 0 1]); C distinct from A and B
    for r in range(3):
        a0, a1, a2, a3 = A[r, 0], A[r, 1], A[r, 2], A[r, 3]
        for c in range(4):
            C[r, c] = a0 * B[0, c] + a1 * B[1, c] + a2 * B[2, c]
        C[r, 3] += a3
    C[3, 0], C[3, 1], C[3, 2], C[3, 3] = 0.0, 0.0, 0.0, 1.0


@kernel(inline="always")
def _joint_consts(J, j):
    # link j's constants: sense, cos and sin of the shift, a, cos and sin alpha, d
    return J[j, _S], J[j, _CK], J[j, _SK], J[j, _A], J[j, _CA], J[j, _SA], J[j, _D]


@kernel(inline="always")
def _const_link(X, cp, sp, k, std):
    # X times the arm's link with constants k (_joint_consts) at the DH angle
    # s q_paper + shift, whose cosine and sine follow from the paper angle's (cp, sp) by the
    # angle-sum identity
    sgn, ck, sk, a, ca, sa, d = k
    sp = sgn * sp
    return _link(X, cp * ck - sp * sk, sp * ck + cp * sk, a, ca, sa, d, std)


@kernel(inline="always")
def _fk_lanes(X0, K0, K1, K2, K3, K4, K5, cs, ff, tol, ok, n, std):
    # ok[l] <- the FK of lane l (cosines and sines cs[2j n + l], cs[(2j + 1) n + l]) from X0
    # matches the 12 entries ff[k n + l], for l < n: one loop without a jump
    for l in range(n):
        Y = _const_link(X0, cs[l], cs[n + l], K0, std)
        Y = _const_link(Y, cs[2 * n + l], cs[3 * n + l], K1, std)
        Y = _const_link(Y, cs[4 * n + l], cs[5 * n + l], K2, std)
        Y = _const_link(Y, cs[6 * n + l], cs[7 * n + l], K3, std)
        Y = _const_link(Y, cs[8 * n + l], cs[9 * n + l], K4, std)
        Y = _const_link(Y, cs[10 * n + l], cs[11 * n + l], K5, std)
        y0, y1, y2, y3, y4, y5, y6, y7, y8, y9, y10, y11 = Y
        ok[l] = (
            (abs(y0 - ff[l]) <= tol)
            & (abs(y1 - ff[n + l]) <= tol)
            & (abs(y2 - ff[2 * n + l]) <= tol)
            & (abs(y3 - ff[3 * n + l]) <= tol)
            & (abs(y4 - ff[4 * n + l]) <= tol)
            & (abs(y5 - ff[5 * n + l]) <= tol)
            & (abs(y6 - ff[6 * n + l]) <= tol)
            & (abs(y7 - ff[7 * n + l]) <= tol)
            & (abs(y8 - ff[8 * n + l]) <= tol)
            & (abs(y9 - ff[9 * n + l]) <= tol)
            & (abs(y10 - ff[10 * n + l]) <= tol)
            & (abs(y11 - ff[11 * n + l]) <= tol)
        )  # NaN fails every comparison


@kernel(inline="always")
def _fk_checks(M, J, std, cs, ff, ok, n):
    """``ok[l]`` (n,) <- the arm's FK at the joints of lane ``l`` (branch ``l % 8`` of a
    block's pose ``l // 8``) reproduces that pose's flange pose: every entry of the 3 x 4 part
    within the tolerance ``J[_PAR, 4]``, NaN failing. ``cs`` (12 n) holds each lane's joint
    cosines and sines (``cs[2j n + l]``, ``cs[(2j + 1) n + l]``), ``ff`` (12 n) its pose.

    The FK is the arm's own table (convention, lengths, twists, offsets, base ``M[3]``) at the
    returned joints, without a trigonometric call: each joint's cosine and sine come from the
    unit pair whose atan2 is the paper angle, turned by the constant shift. The lanes are
    independent iterations of one loop without a jump (the convention fixed outside it, the
    table's constants read before it, the comparisons combined with ``&``), which the compiler
    vectorises (4 lanes per AVX2 operation): a third of the cost of the scalar products."""
    W = M[3]
    X0 = (W[0, 0], W[0, 1], W[0, 2], W[0, 3], W[1, 0], W[1, 1], W[1, 2], W[1, 3])
    X0 = X0 + (W[2, 0], W[2, 1], W[2, 2], W[2, 3])
    K0, K1, K2 = _joint_consts(J, 0), _joint_consts(J, 1), _joint_consts(J, 2)
    K3, K4, K5 = _joint_consts(J, 3), _joint_consts(J, 4), _joint_consts(J, 5)
    tol = J[_PAR, 4]
    if std:
        _fk_lanes(X0, K0, K1, K2, K3, K4, K5, cs, ff, tol, ok, n, True)
    else:
        _fk_lanes(X0, K0, K1, K2, K3, K4, K5, cs, ff, tol, ok, n, False)


@kernel(inline="always")
def _family_pairs(T, use_tool, M, J, valid, cs, ff, n, S, ys, xs, i):
    """First pass for pose ``i`` of a block: the flange pose ``Tf = T [@ tool^-1]``, the paper
    arm's pose ``B^-1 Tf F^-1`` and its 8 branches (eqs. 8-26, ``closed_form._ik_pairs``):
    their atan2 arguments into ``ys``, ``xs`` at ``21 i``, ``valid`` (8,) (the branch exists),
    and for :func:`_fk_checks` the lanes ``8 i + b`` of ``cs`` (each branch's paper-angle
    cosines and sines) and ``ff`` (``Tf``), of ``n`` lanes a row. Returns the rigid-transform
    check of ``T`` (0 good); ``S`` (3, 4, 4) is scratch."""
    err = closed_form._rigid_error(T)
    l0 = 8 * i
    if err != 0:
        for j in range(closed_form.N_ATAN2):
            ys[_NA * i + j], xs[_NA * i + j] = 0.0, 1.0
        for b in range(N_BRANCHES):
            valid[b] = False
            for k in range(12):
                cs[k * n + l0 + b] = 0.0
                ff[k * n + l0 + b] = 0.0
        return err
    Tf, BT, TP = S[0], S[1], S[2]
    if use_tool:
        _rigid_mul(T, M[0], Tf)
    else:
        for r in range(4):
            for c in range(4):
                Tf[r, c] = T[r, c]
    _rigid_mul(M[1], Tf, BT)
    _rigid_mul(BT, M[2], TP)
    closed_form._ik_pairs(
        TP, J[_PAR, 0], J[_PAR, 1], J[_PAR, 2], J[_PAR, 3], ys, xs, _NA * i, valid, cs, n, l0
    )
    for r in range(3):
        for c in range(4):
            v = Tf[r, c]
            for b in range(N_BRANCHES):
                ff[(4 * r + c) * n + l0 + b] = v
    return 0


@kernel(inline="always")
def _family_finish(ang, o, phi3, J, q, valid, within):
    """Last pass for one pose: each valid branch's paper angles from the atan2 values
    ``ang[o:o + 21]`` (``closed_form._branch_angles``), mapped to the arm's joints
    ``s (q_paper - q*)`` and moved by 2 pi into the limits where it fits, into ``q`` (8, 6) and
    ``within`` (8,); zeros where the branch is not valid."""
    for b in range(N_BRANCHES):
        ok = valid[b]
        inside = ok
        th = closed_form._branch_angles(ang, o, b, phi3)
        for j in range(6):
            # |q_paper|, |q*| <= pi: one wrap suffices, no fmod
            x = _wrap_once(J[j, _S] * (th[j] - J[j, _QS])) if ok else 0.0
            lo, hi = J[j, _LO], J[j, _HI]
            if x < lo and x + 2.0 * math.pi <= hi + LIMIT_TOL:
                x += 2.0 * math.pi
            elif x > hi and x - 2.0 * math.pi >= lo - LIMIT_TOL:
                x -= 2.0 * math.pi
            q[b, j] = x if ok else 0.0
            if x < lo - LIMIT_TOL or x > hi + LIMIT_TOL:
                inside = False
        within[b] = inside


@kernel(inline="always")
def _family_rows(T, start, stop, use_tool, M, J, std, q, valid, within, err, sc, S):
    """Poses ``start .. stop-1`` of ``T`` (at most :data:`BLOCK`): the four passes (the atan2
    arguments, the vectorised FK checks, the vectorised atan2, the mapped branches); returns
    how many poses failed the rigid-transform check. ``sc`` (:func:`_scratch`) and ``S`` are
    scratch."""
    ys, xs, cs, ff, ok = sc
    phi3 = atan2(J[_PAR, 2], J[_PAR, 3])  # eq. (13)
    m = stop - start
    n = N_BRANCHES * m
    bad = 0
    for i in range(m):
        r = start + i
        err[r] = _family_pairs(T[r], use_tool, M, J, valid[r], cs, ff, n, S, ys, xs, i)
        bad += err[r] != 0
    _fk_checks(M, J, std, cs, ff, ok, n)
    atan2_array(ys, xs, ys, m * _NA)
    for i in range(m):
        r = start + i
        for b in range(N_BRANCHES):
            valid[r, b] = valid[r, b] and ok[N_BRANCHES * i + b]
        _family_finish(ys, i * _NA, phi3, J, q[r], valid[r], within[r])
    return bad


@kernel(inline="always")
def _scratch(rows):
    # the per-block scratch of _family_rows for up to `rows` poses
    lanes = N_BRANCHES * rows
    return (
        np.empty(_NA * rows),
        np.empty(_NA * rows),
        np.empty(12 * lanes),
        np.empty(12 * lanes),
        np.empty(lanes, np.bool_),
    )


@kernel()
def _family_single(T, use_tool, M, J, std, q, flags):
    """The 8 branches of one pose ``T`` (4, 4) into ``q`` (8, 6) and ``flags`` (2, 8) (valid,
    within the limits); returns its rigid-transform check (0 good). The per-pose code of the
    batch kernels, on one pose."""
    ys, xs, cs, ff, ok = _scratch(1)
    S = np.empty((3, 4, 4))
    err = _family_pairs(T, use_tool, M, J, flags[0], cs, ff, N_BRANCHES, S, ys, xs, 0)
    _fk_checks(M, J, std, cs, ff, ok, N_BRANCHES)
    atan2_array(ys, xs, ys, _NA)
    for b in range(N_BRANCHES):
        flags[0, b] = flags[0, b] and ok[b]
    _family_finish(ys, 0, atan2(J[_PAR, 2], J[_PAR, 3]), J, q, flags[0], flags[1])
    return err


@kernel(parallel=True)
def _family_parallel(T, use_tool, M, J, std, q, valid, within, err):
    rows = T.shape[0]
    for blk in prange((rows + BLOCK - 1) // BLOCK):
        sc = _scratch(BLOCK)
        S = np.empty((3, 4, 4))
        start = blk * BLOCK
        stop = min(rows, start + BLOCK)
        _family_rows(T, start, stop, use_tool, M, J, std, q, valid, within, err, sc, S)


@kernel()
def _family_serial(T, use_tool, M, J, std, q, valid, within, err):
    rows = T.shape[0]
    sc = _scratch(BLOCK)
    S = np.empty((3, 4, 4))
    bad = 0
    for start in range(0, rows, BLOCK):
        stop = min(rows, start + BLOCK)
        bad += _family_rows(T, start, stop, use_tool, M, J, std, q, valid, within, err, sc, S)
    return bad


@dataclass(frozen=True)
class FamilySolver:
    """The paper's closed form for one arm of its family (see the module docstring).

    Attributes
    ----------
    d : tuple of float
        The paper's :math:`d_1 \\dots d_4` of this arm (m).
    s, q_star : ndarray, shape (6,)
        Joint senses and zero shifts: ``q_arm = s * (q_paper - q_star)``.
    B, F : ndarray, shape (4, 4)
        ``fk_arm(q_arm) = B @ fk_paper(q_paper) @ F``.
    """

    arm: object
    d: tuple
    s: np.ndarray
    q_star: np.ndarray
    B: np.ndarray
    F: np.ndarray

    @cached_property
    def _packed(self):
        """The kernels' constant arguments ``(M, J, std)``, packed once (see the layout above
        :data:`BLOCK`): few arguments, since each costs time at every call from Python."""
        arm = self.arm
        a, ca, sa, dc, thc, _, std, base, _ = arm._kin
        M = np.stack(
            [
                inverse_transform(arm.tool),
                inverse_transform(self.B),
                inverse_transform(self.F),
                np.asarray(base, dtype=float),
            ]
        )
        k = thc - self.s * self.q_star  # the arm's DH angle is s q_paper + k
        J = np.zeros((_PAR + 1, 10))
        J[:_PAR] = np.column_stack(
            [a, ca, sa, dc, np.cos(k), np.sin(k), self.s, self.q_star, arm.q_min, arm.q_max]
        )
        J[_PAR, :5] = [*self.d, VERIFY_TOL * max(1.0, arm.max_reach)]
        M, J = np.ascontiguousarray(M), np.ascontiguousarray(J)
        M.setflags(write=False)
        J.setflags(write=False)
        return M, J, bool(std)

    def ik(self, T, *, tool: bool = False):
        """All 8 branches (``IKSolution``) of flange (or tool) pose(s) ``T`` (..., 4, 4)."""
        name = "T_tool" if tool else "T"
        T = _arm._as_pose_fast(T, name)
        arm = self.arm
        M, J, std = self._packed
        use_tool = bool(tool)
        if T.ndim == 2:  # one pose: its own kernel, no reshapes, no thread start-up
            q = np.empty((N_BRANCHES, 6))
            flags = np.empty((2, N_BRANCHES), np.bool_)
            bad = _family_single(T, use_tool, M, J, std, q, flags)
        else:
            lead = T.shape[:-2]
            flat = T.reshape(-1, 4, 4)
            if not flat.flags.c_contiguous:
                flat = np.ascontiguousarray(flat)
            m = flat.shape[0]
            q = np.empty((m, N_BRANCHES, 6))
            flags = np.empty((2, m, N_BRANCHES), np.bool_)
            valid, within = flags[0], flags[1]
            err = np.empty(m, np.int8)
            args = (use_tool, M, J, std)
            if m < PARALLEL_MIN_BATCH:  # no thread start-up, no numpy reduction
                bad = _family_serial(flat, *args, q, valid, within, err)
            else:
                run_batch(
                    _family_parallel,
                    _family_serial,
                    m,
                    lambda i, j: (flat[i:j], *args, q[i:j], valid[i:j], within[i:j], err[i:j]),
                )
                bad = err.any()
            q = q.reshape(lead + (N_BRANCHES, 6))
            flags = flags.reshape((2,) + lead + (N_BRANCHES,))
        if bad:
            as_poses(T, name, max_abs=None)  # raises with a precise message
        return _arm._solution(q, flags[0], flags[1], arm.q_min, arm.q_max)

    def ik_nearest(self, T, q_ref, *, tool: bool = False):
        """The valid, within-limits branch nearest ``q_ref``; UnreachableError if none."""
        sol = self.ik(T, tool=tool)
        q, found = sol.nearest(q_ref)
        if not np.all(found):
            flat = np.ravel(found)
            i = int(np.argmin(flat))
            any_valid = np.broadcast_to(sol.valid, found.shape + (8,)).reshape(-1, 8)[i].any()
            why = (
                "is within reach but no branch respects the joint limits"
                if any_valid
                else "is out of reach (no branch of the closed form reaches it)"
            )
            more = f" ({flat.size - int(flat.sum())} of {flat.size} poses)" if flat.size > 1 else ""
            raise UnreachableError(f"pose {i} {why}{more}; arm {self.arm.name!r}")
        return q


def detect(arm):
    """The :class:`FamilySolver` of ``arm`` if its table has the paper's structure, else None."""
    try:
        return FamilySolver(arm, *_identify(arm))
    except _NotFamily:
        return None


def why_not(arm) -> str:
    """Why ``arm`` has no closed form in the kit, in a few words ('' if it has one)."""
    try:
        _identify(arm)
    except _NotFamily as exc:
        return str(exc)
    return ""
