r"""Closed-form inverse kinematics of the paper's arm, eqs. (8)-(26), written out by the kit.

The kit writes this solver itself, to teach it: each line below carries the paper's equation
number. It is compiled (numba) scalar code looping over a batch, so a single pose and 10^5 poses
take the same path. Tests hold it to :meth:`Arm.fk` (round trips), to a numpy transcription of
the same equations, and (via :mod:`labkit.symbolic`) to the sympy derivation.

Branches
--------
Every pose has up to 8 solutions, indexed ``b = 4*shoulder + 2*elbow + wrist``:

``shoulder``
    0: :math:`\theta_1 = \operatorname{atan2}(p_y, p_x)` (the arm faces the wrist, "front");
    1: :math:`\theta_1 = \operatorname{atan2}(p_y, p_x) - \pi` (it reaches over its back), eq. (11).
``elbow``
    0: the :math:`+\sqrt{1-k^2}` root of eq. (13); 1: the :math:`-\sqrt{1-k^2}` root.
``wrist``
    0: :math:`\theta_4` from eq. (18), so :math:`\sin\theta_5 \ge 0`; 1: the flip of eq. (25),
    :math:`(\theta_4 + \pi, -\theta_5, \theta_6 + \pi)`.

The shoulder offset :math:`d_1` makes the back-reach branches shorter than the front ones
(the wrist is :math:`\rho + d_1` from the shoulder instead of :math:`\rho - d_1`), so far
poses have only the 4 front solutions.

Two deliberate departures from the printed text, both documented in the errata:

* :math:`\theta_6` is taken from row 2 of eq. (21), :math:`(-s_6, -c_6)`, rather than from eq.
  (20), which silently divides by :math:`\sin\theta_5`. The two agree whenever
  :math:`\sin\theta_5 > 0`; eq. (21) stays right at the singular wrist.
* At the singular wrist (:math:`\sin\theta_5 = 0`, the text after eq. 18) only
  :math:`\theta_4 + \theta_6` is determined; the kit chooses :math:`\theta_4 = 0` (``pi`` on the
  flipped branch) and solves :math:`\theta_6` for it, so the joints are finite and exact.

Angles are returned in :math:`(-\pi, \pi]`, shifted by :math:`2\pi` into the joint range where
an equivalent angle lies inside it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from labkit.kinematics._kernels import (
    PARALLEL_MIN_BATCH,
    atan2,
    atan2_array,
    kernel,
    run_batch,
)

#: Below this value of :math:`\sqrt{(c_4 s_5)^2 + (s_4 s_5)^2} = |\sin\theta_5|` the wrist is
#: treated as singular and :math:`\theta_4` is chosen (the text after eq. 18).
SINGULAR_WRIST_EPS = 1e-10

#: How far beyond :math:`|k| = 1` (eq. 13) rounding may push a pose on the boundary of the
#: workspace before it counts as out of reach.
K_TOL = 1e-12

#: Joint-limit tolerance (rad) when deciding ``within_limits``.
LIMIT_TOL = 1e-9

#: Tolerance of the in-kernel rigid-transform check (same as labkit._validate.ROTATION_TOL).
_RIGID_TOL = 1e-6

#: Relative margin on the arm's outermost reach :math:`d_1 + d_2 + \sqrt{d_3^2 + d_4^2}`
#: (from the base origin to the wrist centre): a flange position farther than that has no branch.
#: The check comes first, so a far position (1e155 m, whose square overflows) cannot feed
#: infinities into eqs. (11)-(15).
REACH_TOL = 1e-9

N_BRANCHES = 8
#: Branch labels, in index order ``4*shoulder + 2*elbow + wrist``.
BRANCH_LABELS = tuple(
    f"{s}/{e}/{w}"
    for s in ("front", "back")
    for e in ("elbow+", "elbow-")
    for w in ("noflip", "flip")
)
#: ``BRANCH_INDEX[b] = (shoulder, elbow, wrist)``.
BRANCH_INDEX = np.array([(b >> 2, (b >> 1) & 1, b & 1) for b in range(N_BRANCHES)], dtype=np.int8)

_TWO_PI = 2.0 * math.pi


@kernel(inline="always")
def _wrap(x):
    # the compiled twin of rotations.wrap_angle(x, include_upper=True): (-pi, pi]
    y = x % _TWO_PI
    if y > math.pi:
        y -= _TWO_PI
    return y


@kernel()
def _rigid_error(T):
    """0 if T is a finite rigid transform, 1 if non-finite, 2 if not rigid."""
    for r in range(4):
        for c in range(4):
            if not math.isfinite(T[r, c]):
                return 1
    if (
        abs(T[3, 0]) > _RIGID_TOL
        or abs(T[3, 1]) > _RIGID_TOL
        or abs(T[3, 2]) > _RIGID_TOL
        or abs(T[3, 3] - 1.0) > _RIGID_TOL
    ):
        return 2
    for i in range(3):
        for j in range(3):
            s = T[0, i] * T[0, j] + T[1, i] * T[1, j] + T[2, i] * T[2, j]
            if abs(s - (1.0 if i == j else 0.0)) > _RIGID_TOL:
                return 2
    det = (
        T[0, 0] * (T[1, 1] * T[2, 2] - T[1, 2] * T[2, 1])
        - T[0, 1] * (T[1, 0] * T[2, 2] - T[1, 2] * T[2, 0])
        + T[0, 2] * (T[1, 0] * T[2, 1] - T[1, 1] * T[2, 0])
    )
    if det < 0.0:
        return 2
    return 0


@kernel(inline="always")
def _wrap_once(x):
    # x in (-3 pi, 3 pi] -> (-pi, pi]; enough for sums and differences of atan2 results
    if x > math.pi:
        return x - _TWO_PI
    if x <= -math.pi:
        return x + _TWO_PI
    return x


@kernel()
def _shift_into_limits(q, lo, hi):
    """Shift each of the 6 angles of ``q`` (in place) by 2 pi into [lo, hi] where that puts it
    inside; True if all then lie within the limits (tolerance :data:`LIMIT_TOL`).

    Shared by the closed-form kernel and :mod:`labkit.kinematics.numeric`."""
    ok = True
    for j in range(6):
        x = q[j]
        if x < lo[j] and x + _TWO_PI <= hi[j] + LIMIT_TOL:
            x += _TWO_PI
        elif x > hi[j] and x - _TWO_PI >= lo[j] - LIMIT_TOL:
            x -= _TWO_PI
        q[j] = x
        if x < lo[j] - LIMIT_TOL or x > hi[j] + LIMIT_TOL:
            ok = False
    return ok


@kernel(inline="always")
def _unit(c, s):
    # (c, s) scaled to unit length (the cosine and sine of atan2(s, c)); NaN for (0, 0), which
    # no rigid pose produces, so that an FK check built on it fails rather than passes. The
    # pairs are of order 1 (products of unit quantities): a plain sqrt cannot overflow.
    n2 = c * c + s * s
    if n2 > 0.0:
        r = 1.0 / math.sqrt(n2)
        return c * r, s * r
    return math.nan, math.nan


#: atan2 calls per pose (their arguments are gathered first, then evaluated in one vectorised
#: pass per block of poses, :func:`labkit.kinematics._kernels.atan2_array`): phi of eq. (11),
#: then for each shoulder/elbow pair ``p = 2*shoulder + elbow`` (branches ``2p, 2p + 1``)
#: :math:`\phi + \theta_3` (eq. 13), :math:`\theta_2 + \theta_3` (eq. 15), :math:`\theta_4`
#: (eq. 18), :math:`\theta_5` (eq. 24) and :math:`\theta_6` (eq. 21), at ``1 + 5p + 0 .. 4``.
N_ATAN2 = 1 + 5 * (N_BRANCHES // 2)
#: Poses per block of the batch kernels: a block's atan2 arguments (2 x 21 doubles a pose)
#: stay in the L1 cache between the passes.
IK_BLOCK = 64


@kernel(inline="always")
def _ik_pairs(T, d1, d2, d3, d4, ys, xs, o, valid, cs, n, l0):
    """First pass of the closed form of flange pose ``T`` (eqs. 8-26): the arguments of its
    :data:`N_ATAN2` atan2 calls into ``ys[o:o + 21]``, ``xs[o:o + 21]`` (``(0, 1)``, i.e. the
    angle 0, where a branch does not exist) and ``valid`` (8,): the branch exists.

    No angle is needed to go on: every cosine and sine is taken from the quantities at hand
    (c1 = px / rho, eq. 15's fractions for c23 and s23, ...) rather than from cos(atan2(...)).
    With ``n > 0``, ``cs`` (12 n, lane-major) also receives each branch's ``cos q_j, sin q_j``
    at ``cs[2j n + l0 + b]``, ``cs[(2j + 1) n + l0 + b]``: the unit pair whose atan2 is the
    returned angle (so the caller's FK check of the branch needs no trigonometric function;
    zeros where the branch does not exist). ``n`` is a constant at the seed kernel's call site
    (the function is inlined), which passes 0 and pays nothing for it; there ``cs`` is never
    touched (any 1-D float array will do)."""
    r11, r12, r13 = T[0, 0], T[0, 1], T[0, 2]
    r21, r22, r23 = T[1, 0], T[1, 1], T[1, 2]
    r31, r32, r33 = T[2, 0], T[2, 1], T[2, 2]
    px, py, pz = T[0, 3], T[1, 3], T[2, 3]
    L = math.sqrt(d3 * d3 + d4 * d4)
    rho = math.hypot(px, py)  # eq. (11); hypot neither overflows nor underflows
    if math.hypot(rho, pz) > (d1 + d2 + L) * (1.0 + REACH_TOL):
        for j in range(N_ATAN2):  # beyond the outermost reach: no branch exists
            ys[o + j], xs[o + j] = 0.0, 1.0
        for b in range(N_BRANCHES):
            valid[b] = False
            if n > 0:
                for j in range(12):
                    cs[j * n + l0 + b] = 0.0
        return
    cphi3, sphi3 = d4 / L, d3 / L
    if rho > 0.0:
        ys[o], xs[o] = py, px  # eq. (11): phi = atan2(py, px)
        cphi1, sphi1 = px / rho, py / rho
    else:  # the wrist on the z0 axis: theta1 is free, choose 0 (atan2(0, -0.0) would be pi)
        ys[o], xs[o] = 0.0, 1.0
        cphi1, sphi1 = 1.0, 0.0
    for s in range(2):
        if s == 0:  # eq. (11): theta1 = phi
            c1, s1 = cphi1, sphi1
        else:  # eq. (11): theta1 = phi - pi
            c1, s1 = -cphi1, -sphi1
        A = c1 * px + s1 * py - d1  # eq. (15): a = c1 px + s1 py - d1
        B = pz  # eq. (15): b = pz
        AB2 = A * A + B * B
        k = (AB2 - d2 * d2 - d3 * d3 - d4 * d4) / (2.0 * d2 * L)  # eq. (13)
        reachable = abs(k) <= 1.0 + K_TOL
        if k > 1.0:
            k = 1.0
        elif k < -1.0:
            k = -1.0
        root = math.sqrt(1.0 - k * k)
        for e in range(2):
            b0 = 4 * s + 2 * e
            a0 = o + 1 + 5 * (2 * s + e)
            valid[b0] = reachable
            valid[b0 + 1] = reachable
            if not reachable:
                for j in range(5):
                    ys[a0 + j], xs[a0 + j] = 0.0, 1.0
                if n > 0:  # defined values for the caller's FK check of every lane
                    for j in range(12):
                        cs[j * n + l0 + b0] = 0.0
                        cs[j * n + l0 + b0 + 1] = 0.0
                continue
            ck = root if e == 0 else -root  # cos of (phi + theta3), the +-sqrt of eq. (13)
            ys[a0], xs[a0] = k, ck  # eq. (13): theta3 = atan2(k, +-sqrt(1 - k^2)) - phi
            c3 = ck * cphi3 + k * sphi3
            s3 = k * cphi3 - ck * sphi3
            u = d3 + d2 * c3
            v = d4 + d2 * s3
            if AB2 > 0.0:
                c23 = (A * u - B * v) / AB2  # eq. (15)
                s23 = (B * u + A * v) / AB2  # eq. (15)
            else:  # the wrist centre on joint 2's axis (d2 = L): theta2 is free, choose 0
                c23, s23 = c3, s3
            ys[a0 + 1], xs[a0 + 1] = s23, c23  # eq. (15): theta2 + theta3
            X = c1 * c23 * r13 + s1 * c23 * r23 + s23 * r33  # eq. (17): c4 s5
            Y = s1 * r13 - c1 * r23  # eq. (17): s4 s5
            n45 = math.sqrt(X * X + Y * Y)  # |s5|
            if n45 > SINGULAR_WRIST_EPS:
                ys[a0 + 2], xs[a0 + 2] = Y, X  # eq. (18)
                c4, s4 = X / n45, Y / n45
            else:  # singular wrist: theta4 = 0 chosen (text after eq. 18)
                ys[a0 + 2], xs[a0 + 2] = 0.0, 1.0
                c4, s4 = 1.0, 0.0
            s5 = (
                (c1 * c23 * c4 + s1 * s4) * r13 + (c4 * s1 * c23 - s4 * c1) * r23 + s23 * c4 * r33
            )  # eq. (23)
            c5 = c1 * s23 * r13 + s1 * s23 * r23 - c23 * r33  # eq. (23)
            ys[a0 + 3], xs[a0 + 3] = s5, c5  # eq. (24)
            m1 = c1 * c23 * s4 - s1 * c4  # row 2 of (0T4)^-1, eq. (22)
            m2 = s1 * c23 * s4 + c1 * c4
            m3 = s23 * s4
            ns6 = m1 * r11 + m2 * r21 + m3 * r31  # eq. (21) element (2,1) = -s6
            nc6 = m1 * r12 + m2 * r22 + m3 * r32  # eq. (21) element (2,2) = -c6
            ys[a0 + 4], xs[a0 + 4] = -ns6, -nc6  # theta6 from row 2 of eq. (21)
            if n > 0:  # the unit pairs of the angles to come (before any 2 pi shift)
                cu, su = _unit(c23, s23)  # th23 = atan2(s23, c23)
                c5, s5u = _unit(c5, s5)  # th5 = atan2(s5, c5)
                c6, s6 = _unit(-nc6, -ns6)  # th6 = atan2(-ns6, -nc6)
                for w in range(2):
                    b = l0 + b0 + w
                    f = 1.0 if w == 0 else -1.0  # eq. (25): cos/sin of th4 + pi, -th5, th6 + pi
                    cs[b], cs[n + b] = c1, s1
                    cs[2 * n + b], cs[3 * n + b] = cu * c3 + su * s3, su * c3 - cu * s3  # th2
                    cs[4 * n + b], cs[5 * n + b] = c3, s3
                    cs[6 * n + b], cs[7 * n + b] = f * c4, f * s4
                    cs[8 * n + b], cs[9 * n + b] = c5, f * s5u
                    cs[10 * n + b], cs[11 * n + b] = f * c6, f * s6


@kernel(inline="always")
def _branch_angles(ang, o, b, phi3):
    """The 6 joint angles of branch ``b`` from the atan2 values ``ang[o:o + 21]`` of
    :func:`_ik_pairs` (each in (-pi, pi]): theta1 of eq. (11), theta3 of eq. (13), theta2 of
    eq. (15), theta4-6 of eqs. (18), (24) and (21), the wrist flip of eq. (25) for odd ``b``."""
    a0 = o + 1 + 5 * (b >> 1)
    th1 = ang[o] if b < 4 else _wrap_once(ang[o] - math.pi)  # eq. (11)
    th3 = ang[a0] - phi3  # eq. (13)
    th2 = _wrap_once(ang[a0 + 1] - th3)  # eq. (15)
    th3 = _wrap_once(th3)
    th4, th5, th6 = ang[a0 + 2], ang[a0 + 3], ang[a0 + 4]
    if b & 1:  # eq. (25): the wrist flip
        th4 = _wrap_once(th4 + math.pi)
        th5 = _wrap_once(-th5)
        th6 = _wrap_once(th6 + math.pi)
    return th1, th2, th3, th4, th5, th6


@kernel(inline="always")
def _ik_finish(ang, o, phi3, lo, hi, q, valid, within):
    """Last pass: ``q`` (8, 6) from the atan2 values (:func:`_branch_angles`), each angle
    moved by 2 pi into ``[lo, hi]`` where it fits, and ``within`` (8,); zeros where the branch
    does not exist."""
    for b in range(N_BRANCHES):
        if valid[b]:
            th = _branch_angles(ang, o, b, phi3)
            for j in range(6):
                q[b, j] = th[j]
            within[b] = _shift_into_limits(q[b], lo, hi)
        else:
            within[b] = False
            for j in range(6):
                q[b, j] = 0.0


@kernel(inline="always")
def _ik_rows(T, start, stop, d1, d2, d3, d4, lo, hi, q, valid, within, err, ys, xs):
    """Poses ``start .. stop-1`` of ``T`` (at most :data:`IK_BLOCK`): the three passes (the
    atan2 arguments, the vectorised atan2, the branches); ``ys``, ``xs`` are scratch."""
    phi3 = atan2(d3, d4)  # eq. (13): phi = atan2(d2 d3, d2 d4) = atan2(d3, d4)
    m = stop - start
    for i in range(m):
        err[start + i] = _rigid_error(T[start + i])
        _ik_pairs(T[start + i], d1, d2, d3, d4, ys, xs, i * N_ATAN2, valid[start + i], ys, 0, 0)
    atan2_array(ys, xs, ys, m * N_ATAN2)
    for i in range(m):
        r = start + i
        _ik_finish(ys, i * N_ATAN2, phi3, lo, hi, q[r], valid[r], within[r])


@kernel()
def _ik_single(T, d1, d2, d3, d4, lo, hi, q, flags):
    """The 8 branches of one flange pose ``T`` (4, 4), eqs. (8)-(26), into ``q`` (8, 6) and
    ``flags`` (2, 8) (valid, within the limits); returns the rigid-transform check of ``T``
    (0 good). The per-pose code of the batch kernels, on one pose."""
    ys = np.empty(N_ATAN2)
    xs = np.empty(N_ATAN2)
    _ik_pairs(T, d1, d2, d3, d4, ys, xs, 0, flags[0], ys, 0, 0)
    atan2_array(ys, xs, ys, N_ATAN2)
    _ik_finish(ys, 0, atan2(d3, d4), lo, hi, q, flags[0], flags[1])
    return _rigid_error(T)


@kernel(parallel=True)
def _ik_batch_parallel(T, d1, d2, d3, d4, lo, hi, q, valid, within, err):
    rows = T.shape[0]
    for blk in prange((rows + IK_BLOCK - 1) // IK_BLOCK):
        ys = np.empty(IK_BLOCK * N_ATAN2)
        xs = np.empty(IK_BLOCK * N_ATAN2)
        start = blk * IK_BLOCK
        stop = min(rows, start + IK_BLOCK)
        _ik_rows(T, start, stop, d1, d2, d3, d4, lo, hi, q, valid, within, err, ys, xs)


@kernel()
def _ik_batch_serial(T, d1, d2, d3, d4, lo, hi, q, valid, within, err):
    rows = T.shape[0]
    ys = np.empty(IK_BLOCK * N_ATAN2)
    xs = np.empty(IK_BLOCK * N_ATAN2)
    for start in range(0, rows, IK_BLOCK):
        stop = min(rows, start + IK_BLOCK)
        _ik_rows(T, start, stop, d1, d2, d3, d4, lo, hi, q, valid, within, err, ys, xs)


def ik_batch(T, d1, d2, d3, d4, lo, hi):
    """Raw kernel call of the closed-form IK, eqs. (8)-(26): ``T`` (N, 4, 4) flange poses (eq. 9)
    -> ``q`` (N, 8, 6), ``valid``, ``within`` (N, 8) and ``err`` (N,), 0 for a good pose,
    1 non-finite, 2 not rigid.

    Per branch (module docstring): theta1 from eq. (11), theta3 from eq. (13), theta2 from
    eq. (15), theta4 from eq. (18), theta5 from eqs. (23)-(24), theta6 from row 2 of eq. (21)
    (instead of eq. 20), the wrist flip of eq. (25); eq. (26) collects them."""
    n = T.shape[0]
    q = np.empty((n, N_BRANCHES, 6))
    valid = np.empty((n, N_BRANCHES), dtype=np.bool_)
    within = np.empty((n, N_BRANCHES), dtype=np.bool_)
    err = np.empty(n, dtype=np.int8)
    if n < PARALLEL_MIN_BATCH:  # the one-pose path, without run_batch's overhead
        _ik_batch_serial(T, d1, d2, d3, d4, lo, hi, q, valid, within, err)
        return q, valid, within, err
    run_batch(
        _ik_batch_parallel,
        _ik_batch_serial,
        n,
        lambda i, j: (T[i:j], d1, d2, d3, d4, lo, hi, q[i:j], valid[i:j], within[i:j], err[i:j]),
    )
    return q, valid, within, err
