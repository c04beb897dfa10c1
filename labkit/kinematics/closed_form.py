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

from labkit.kinematics._kernels import PARALLEL_MIN_BATCH, atan2, kernel, run_batch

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


@kernel(inline="always")
def _ik_core(T, d1, d2, d3, d4, lo, hi, q, valid, within, cs, with_cs, shift):
    """The 8 branches of flange pose ``T`` (eqs. 8-26) into ``q`` (8, 6), ``valid`` (8,) and,
    with ``shift``, ``within`` (8,) (each angle moved by 2 pi into ``[lo, hi]`` where it fits).

    With ``with_cs``, ``cs`` (8, 12) also receives each branch's ``cos q_j, sin q_j`` at
    ``cs[b, 2j], cs[b, 2j + 1]``: the unit pair whose atan2 is the returned angle (so the
    caller's FK of the branch needs no trigonometric function). Both flags are constants at
    each call site (the function is inlined), so a caller without them pays nothing for them;
    without ``with_cs``, ``cs`` is never touched (any 2-D float array will do)."""
    # Cosines and sines are taken from the quantities at hand (c1 = px / rho, eq. 15's fractions
    # for c23 and s23, ...) rather than from cos(atan2(...)): same values, a third of the cost.
    r11, r12, r13 = T[0, 0], T[0, 1], T[0, 2]
    r21, r22, r23 = T[1, 0], T[1, 1], T[1, 2]
    r31, r32, r33 = T[2, 0], T[2, 1], T[2, 2]
    px, py, pz = T[0, 3], T[1, 3], T[2, 3]
    L = math.sqrt(d3 * d3 + d4 * d4)
    rho = math.hypot(px, py)  # eq. (11); hypot neither overflows nor underflows
    if math.hypot(rho, pz) > (d1 + d2 + L) * (1.0 + REACH_TOL):
        for b in range(N_BRANCHES):  # beyond the outermost reach: no branch exists
            valid[b] = False
            within[b] = False
            for j in range(6):
                q[b, j] = 0.0
        return
    phi3 = atan2(d3, d4)  # eq. (13): phi = atan2(d2 d3, d2 d4) = atan2(d3, d4)
    cphi3, sphi3 = d4 / L, d3 / L
    if rho > 0.0:
        phi1 = atan2(py, px)  # eq. (11)
        cphi1, sphi1 = px / rho, py / rho
    else:  # the wrist on the z0 axis: theta1 is free, choose 0 (atan2(0, -0.0) would be pi)
        phi1, cphi1, sphi1 = 0.0, 1.0, 0.0
    for s in range(2):
        if s == 0:  # eq. (11): theta1 = phi
            th1, c1, s1 = phi1, cphi1, sphi1
        else:  # eq. (11): theta1 = phi - pi
            th1, c1, s1 = _wrap_once(phi1 - math.pi), -cphi1, -sphi1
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
            if not reachable:
                for w in range(2):
                    valid[b0 + w] = False
                    within[b0 + w] = False
                    for j in range(6):
                        q[b0 + w, j] = 0.0
                continue
            ck = root if e == 0 else -root  # cos of (phi + theta3), the +-sqrt of eq. (13)
            th3 = atan2(k, ck) - phi3  # eq. (13)
            c3 = ck * cphi3 + k * sphi3
            s3 = k * cphi3 - ck * sphi3
            u = d3 + d2 * c3
            v = d4 + d2 * s3
            if AB2 > 0.0:
                c23 = (A * u - B * v) / AB2  # eq. (15)
                s23 = (B * u + A * v) / AB2  # eq. (15)
            else:  # the wrist centre on joint 2's axis (d2 = L): theta2 is free, choose 0
                c23, s23 = c3, s3
            th23 = atan2(s23, c23)
            th2 = th23 - th3  # eq. (15)
            X = c1 * c23 * r13 + s1 * c23 * r23 + s23 * r33  # eq. (17): c4 s5
            Y = s1 * r13 - c1 * r23  # eq. (17): s4 s5
            n45 = math.sqrt(X * X + Y * Y)  # |s5|
            if n45 > SINGULAR_WRIST_EPS:
                th4 = atan2(Y, X)  # eq. (18)
                c4, s4 = X / n45, Y / n45
            else:
                th4, c4, s4 = 0.0, 1.0, 0.0  # singular wrist: theta4 chosen (text after eq. 18)
            s5 = (
                (c1 * c23 * c4 + s1 * s4) * r13 + (c4 * s1 * c23 - s4 * c1) * r23 + s23 * c4 * r33
            )  # eq. (23)
            c5 = c1 * s23 * r13 + s1 * s23 * r23 - c23 * r33  # eq. (23)
            th5 = atan2(s5, c5)  # eq. (24)
            m1 = c1 * c23 * s4 - s1 * c4  # row 2 of (0T4)^-1, eq. (22)
            m2 = s1 * c23 * s4 + c1 * c4
            m3 = s23 * s4
            ns6 = m1 * r11 + m2 * r21 + m3 * r31  # eq. (21) element (2,1) = -s6
            nc6 = m1 * r12 + m2 * r22 + m3 * r32  # eq. (21) element (2,2) = -c6
            th6 = atan2(-ns6, -nc6)
            th2 = _wrap_once(th2)
            th3 = _wrap_once(th3)
            for w in range(2):
                b = b0 + w
                q[b, 0] = th1
                q[b, 1] = th2
                q[b, 2] = th3
                if w == 0:
                    q[b, 3] = th4
                    q[b, 4] = th5
                    q[b, 5] = th6
                else:  # eq. (25): the wrist flip
                    q[b, 3] = _wrap_once(th4 + math.pi)
                    q[b, 4] = _wrap_once(-th5)
                    q[b, 5] = _wrap_once(th6 + math.pi)
                valid[b] = True
                if shift:
                    within[b] = _shift_into_limits(q[b], lo, hi)
            if with_cs:  # the unit pairs of the angles just written (before any 2 pi shift)
                cu, su = _unit(c23, s23)  # th23 = atan2(s23, c23)
                c5, s5u = _unit(c5, s5)  # th5 = atan2(s5, c5)
                c6, s6 = _unit(-nc6, -ns6)  # th6 = atan2(-ns6, -nc6)
                for w in range(2):
                    b = b0 + w
                    f = 1.0 if w == 0 else -1.0  # eq. (25): cos/sin of th4 + pi, -th5, th6 + pi
                    cs[b, 0], cs[b, 1] = c1, s1
                    cs[b, 2], cs[b, 3] = cu * c3 + su * s3, su * c3 - cu * s3  # th23 - th3
                    cs[b, 4], cs[b, 5] = c3, s3
                    cs[b, 6], cs[b, 7] = f * c4, f * s4
                    cs[b, 8], cs[b, 9] = c5, f * s5u
                    cs[b, 10], cs[b, 11] = f * c6, f * s6


@kernel()
def _ik_one(T, d1, d2, d3, d4, lo, hi, q, valid, within):
    """The 8 branches of one flange pose, eqs. (8)-(26) (see :func:`_ik_core`)."""
    _ik_core(T, d1, d2, d3, d4, lo, hi, q, valid, within, q, False, True)


@kernel()
def _ik_single(T, d1, d2, d3, d4, lo, hi, q, flags):
    """:func:`_ik_one` of one pose ``T`` (4, 4) into ``q`` (8, 6) and ``flags`` (2, 8) (valid,
    within the limits); returns the rigid-transform check of ``T`` (0 good)."""
    err = _rigid_error(T)
    _ik_one(T, d1, d2, d3, d4, lo, hi, q, flags[0], flags[1])
    return err


@kernel(parallel=True)
def _ik_batch_parallel(T, d1, d2, d3, d4, lo, hi, q, valid, within, err):
    for i in prange(T.shape[0]):
        err[i] = _rigid_error(T[i])
        _ik_one(T[i], d1, d2, d3, d4, lo, hi, q[i], valid[i], within[i])


@kernel()
def _ik_batch_serial(T, d1, d2, d3, d4, lo, hi, q, valid, within, err):
    for i in range(T.shape[0]):
        err[i] = _rigid_error(T[i])
        _ik_one(T[i], d1, d2, d3, d4, lo, hi, q[i], valid[i], within[i])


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
