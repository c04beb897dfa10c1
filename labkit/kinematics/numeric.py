r"""Numeric inverse kinematics: Levenberg-Marquardt over a batch of poses, with restarts.

The closed form of eqs. (8)-(26) is exact but only exists for this arm's geometry; numeric IK
works for any arm and is what the servoing loop and most robot software use. Each iteration
solves, for every pose still unsolved,

.. math::

    (J^T W J + (E + \bar w) I)\, \Delta q = J^T W e, \qquad E = \tfrac12 e^T W e,

where :math:`e = (p^* - p,\ \log(R^* R^T))` is the pose error in the base frame and
:math:`J` the geometric Jacobian. Damping grows with the error (Sugihara 2011), so the step is
Gauss-Newton near a solution and gradient-like far away; a step is kept only if it lowers
:math:`E`. The iteration runs on wrapped angles without limits (projecting onto the limits
traps it: from a random start only about a third of poses converge that way, against 95%
free); a converged solution is shifted by :math:`2\pi` into the joint range and kept only if it
lies within the limits. Otherwise, or if ``iters_per_start`` iterations do not converge, the
pose restarts from seeded random joints, which samples the other IK branches.

A pose is reported solved only if the final pose error is below ``tol_pos`` and ``tol_rot``,
so an unreachable pose is never a success.

References
----------
T. Sugihara, "Solvability-unconcerned inverse kinematics by the Levenberg-Marquardt method",
IEEE Trans. Robotics 27(5), 2011.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import prange

from labkit._validate import (
    MAX_ABS,
    as_count,
    as_flag,
    as_float_array,
    as_joints,
    as_poses,
    as_scalar,
    as_seed,
    broadcast_lead,
)
from labkit.errors import UnreachableError
from labkit.kinematics._kernels import (
    PARALLEL_MIN_BATCH,
    _chain,
    _jacobian_from,
    call_kernel,
    kernel,
)
from labkit.kinematics.closed_form import _TWO_PI, LIMIT_TOL, REACH_TOL, _rigid_error, _wrap
from labkit.kinematics.dh import inverse_transform
from labkit.kinematics.rotations import NEAR_PI, SMALL_ANGLE, angle_between

__all__ = ["NumericIKResult", "ik_numeric"]

#: Weight of the rotation error (m^2/rad^2) against the position error: 1 rad counts like 0.3 m.
ROT_WEIGHT = 0.09
#: Constant part of the damping, :math:`\bar w`.
BIAS_DAMPING = 1e-9
#: Default tolerances: 1e-9 m and 1e-9 rad.
TOL_POS = 1e-9
TOL_ROT = 1e-9
#: Bounds on ``max_starts`` and ``iters_per_start`` (10^4 starts of 25 iterations take about a
#: tenth of a second per unreachable pose).
MAX_STARTS = 10_000
MAX_ITERS_PER_START = 10_000
#: Starts per kernel call, summed over the poses of the call: the unit of work between two
#: chances for Ctrl-C (about 4096 x 25 iterations, a few tens of milliseconds).
STARTS_PER_CALL = 4096
#: Redundant arms (n > 6), the slide along the self-motion manifold once the pose is solved
#: (:func:`_lm_pose`): at most REFINE_ITERS steps towards ``q0`` (or the limits' centre), and
#: for a solution outside the limits first at most LIMITS_SLIDE_ITERS steps towards the
#: centre until it is within them.
REFINE_ITERS = 25
LIMITS_SLIDE_ITERS = 40
#: The largest null-space step (rad), the null-space step (rad) at which the slide stops, the
#: largest pose error E a slide step may leave (the next step corrects it), the weight of the
#: weighted pose error against the distance in the slide's merit (rad per unit), the damping
#: of the slide's 6 x 6 system and the fraction of the pull below which a slide whose steps
#: keep failing stops.
NULL_STEP_MAX = 0.3
NULL_STOP = 1e-9
NULL_E_MAX = 1e-4
NULL_MERIT = 3.0
NULL_DAMPING = 1e-12
NULL_BETA_MIN = 1.0 / 64.0
#: Bounds on the slide's step length along its pull: each step's length is the secant
#: (Barzilai-Borwein) estimate ``s / (1 - rho)`` from the last step ``s`` and the ratio ``rho``
#: of the pull after it to the pull before (the manifold's curvature seen along the pull), so
#: the slide converges superlinearly instead of at the linear rate of unit steps.
NULL_ALPHA_MIN = 0.25
NULL_ALPHA_MAX = 4.0
#: A start whose pose error E is below NEAR_E after ``iters_per_start`` iterations (nearly
#: there, converging slowly, as near a singular pose) goes on, up to NEAR_EXTEND times as many.
NEAR_E = 1e-6
NEAR_EXTEND = 4
#: The damping's factor lambda (damping lambda E + BIAS_DAMPING): its value at each start, its
#: factor after a kept step (a halving: faster than 0.1, whose near-Gauss-Newton steps far from
#: the solution were often refused; 14% fewer iterations on the Panda), its floor and its factor
#: after a refused step.
LAM_START = 1.0
LAM_DOWN = 0.5
LAM_MIN = 1e-3
LAM_UP = 10.0


@dataclass(frozen=True)
class NumericIKResult:
    """Result of :func:`ik_numeric`.

    Attributes
    ----------
    q : ndarray, shape (..., n)
        Best joints found (within limits).
    success : ndarray of bool, shape (...)
        Position error <= ``tol_pos`` and rotation error <= ``tol_rot``.
    pos_err, rot_err : ndarray, shape (...)
        Final position (m) and rotation (rad) error.
    iterations : ndarray of int, shape (...)
        Iterations used, over all starts.
    starts : ndarray of int, shape (...)
        Number of starts used (1 = solved from the first guess).
    """

    q: np.ndarray
    success: np.ndarray
    pos_err: np.ndarray
    rot_err: np.ndarray
    iterations: np.ndarray
    starts: np.ndarray

    @property
    def success_rate(self) -> float:
        return float(np.mean(self.success))


@kernel(inline="always")
def _splitmix64(x):
    x = (x + np.uint64(0x9E3779B97F4A7C15)) & np.uint64(0xFFFFFFFFFFFFFFFF)
    z = x
    z = ((z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)) & np.uint64(0xFFFFFFFFFFFFFFFF)
    z = ((z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)) & np.uint64(0xFFFFFFFFFFFFFFFF)
    return x, z ^ (z >> np.uint64(31))


@kernel()
def _pose_error(T, Rt, pt, e):
    """e <- (pt - p, log(Rt R^T)) for the current flange pose T; returns (|e_p|, |e_r|)."""
    for r in range(3):
        e[r] = pt[r] - T[r, 3]
    # R_err = Rt @ R^T
    m00 = Rt[0, 0] * T[0, 0] + Rt[0, 1] * T[0, 1] + Rt[0, 2] * T[0, 2]
    m01 = Rt[0, 0] * T[1, 0] + Rt[0, 1] * T[1, 1] + Rt[0, 2] * T[1, 2]
    m02 = Rt[0, 0] * T[2, 0] + Rt[0, 1] * T[2, 1] + Rt[0, 2] * T[2, 2]
    m10 = Rt[1, 0] * T[0, 0] + Rt[1, 1] * T[0, 1] + Rt[1, 2] * T[0, 2]
    m11 = Rt[1, 0] * T[1, 0] + Rt[1, 1] * T[1, 1] + Rt[1, 2] * T[1, 2]
    m12 = Rt[1, 0] * T[2, 0] + Rt[1, 1] * T[2, 1] + Rt[1, 2] * T[2, 2]
    m20 = Rt[2, 0] * T[0, 0] + Rt[2, 1] * T[0, 1] + Rt[2, 2] * T[0, 2]
    m21 = Rt[2, 0] * T[1, 0] + Rt[2, 1] * T[1, 1] + Rt[2, 2] * T[1, 2]
    m22 = Rt[2, 0] * T[2, 0] + Rt[2, 1] * T[2, 1] + Rt[2, 2] * T[2, 2]
    vx, vy, vz = m21 - m12, m02 - m20, m10 - m01
    sn = 0.5 * math.sqrt(vx * vx + vy * vy + vz * vz)
    cs = 0.5 * (m00 + m11 + m22 - 1.0)
    th = math.atan2(sn, cs)
    if th < SMALL_ANGLE:  # the compiled twin of rotations.rotvec_from_matrix
        f = 0.5 + th * th / 12.0
        e[3], e[4], e[5] = f * vx, f * vy, f * vz
    elif th < math.pi - NEAR_PI:
        f = th / (2.0 * sn)
        e[3], e[4], e[5] = f * vx, f * vy, f * vz
    else:  # near pi: axis from the symmetric part (R + I) / 2
        b0, b1, b2 = 0.5 * (m00 + 1.0), 0.5 * (m11 + 1.0), 0.5 * (m22 + 1.0)
        if b0 >= b1 and b0 >= b2:
            ax, ay, az = b0, 0.25 * (m01 + m10), 0.25 * (m02 + m20)
        elif b1 >= b2:
            ax, ay, az = 0.25 * (m01 + m10), b1, 0.25 * (m12 + m21)
        else:
            ax, ay, az = 0.25 * (m02 + m20), 0.25 * (m12 + m21), b2
        nrm = math.sqrt(ax * ax + ay * ay + az * az)
        if ax * vx + ay * vy + az * vz < 0.0:
            nrm = -nrm
        e[3], e[4], e[5] = th * ax / nrm, th * ay / nrm, th * az / nrm
    return math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]), math.sqrt(
        e[3] * e[3] + e[4] * e[4] + e[5] * e[5]
    )


@kernel()
def _far_targets(T, base, limit, far):
    """far[i] <- the origin of ``T[i]`` lies farther than ``limit`` from ``base``'s; returns how
    many do, or ``-1 - i`` if pose ``i``'s distance overflows (the compiled twin of
    :func:`_norm3`: ``math.hypot`` overflows only when the distance itself does)."""
    count = 0
    for i in range(T.shape[0]):
        d = math.hypot(
            math.hypot(T[i, 0, 3] - base[0, 3], T[i, 1, 3] - base[1, 3]), T[i, 2, 3] - base[2, 3]
        )
        if not math.isfinite(d):
            return -1 - i
        far[i] = d > limit
        count += far[i]
    return count


@kernel()
def _all_rigid(T):
    """True if every pose of ``T`` (N, 4, 4) is a finite rigid transform (the compiled twin of
    :func:`labkit._validate.as_poses`' check, which then words the error)."""
    for i in range(T.shape[0]):
        if _rigid_error(T[i]) != 0:
            return False
    return True


@kernel()
def _within(q, lo, hi, jt):
    """Every joint within its limits, a revolute one possibly after a 2 pi shift."""
    for j in range(q.shape[0]):
        x = q[j]
        if lo[j] - LIMIT_TOL <= x <= hi[j] + LIMIT_TOL:
            continue
        if jt[j] == 0 and (
            lo[j] - LIMIT_TOL <= x + _TWO_PI <= hi[j] + LIMIT_TOL
            or lo[j] - LIMIT_TOL <= x - _TWO_PI <= hi[j] + LIMIT_TOL
        ):
            continue
        return False
    return True


@kernel()
def _shift_into_limits(q, lo, hi, jt):
    """Shift each revolute angle of ``q`` (in place) by 2 pi into [lo, hi] where that puts it
    inside; True if all joints then lie within the limits (tolerance :data:`LIMIT_TOL`)."""
    ok = True
    for j in range(q.shape[0]):
        x = q[j]
        if jt[j] == 0:
            if x < lo[j] and x + _TWO_PI <= hi[j] + LIMIT_TOL:
                x += _TWO_PI
            elif x > hi[j] and x - _TWO_PI >= lo[j] - LIMIT_TOL:
                x -= _TWO_PI
            q[j] = x
        if x < lo[j] - LIMIT_TOL or x > hi[j] + LIMIT_TOL:
            ok = False
    return ok


@kernel(inline="always")
def _cholesky(A, L, dinv, m):
    """L <- the lower Cholesky factor of the symmetric m x m A (only its lower triangle is read),
    dinv <- 1 / diag(L); False if A is not positive definite. Hand-written for the small fixed
    sizes of IK (m <= 6 here), where a LAPACK call costs more than the arithmetic."""
    for i in range(m):
        for j in range(i + 1):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            if i == j:
                if not s > 0.0:
                    return False
                L[i, i] = math.sqrt(s)
                dinv[i] = 1.0 / L[i, i]
            else:
                L[i, j] = s * dinv[j]
    return True


@kernel(inline="always")
def _cholesky_solve(L, dinv, b, x, m):
    """x <- A^-1 b from :func:`_cholesky`'s factor (x may be b)."""
    for i in range(m):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * x[k]
        x[i] = s * dinv[i]
    for i in range(m - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, m):
            s -= L[k, i] * x[k]
        x[i] = s * dinv[i]


@kernel(inline="always")
def _step_wrap(q, dq, jt, out):
    for j in range(q.shape[0]):
        out[j] = _wrap(q[j] + dq[j]) if jt[j] == 0 else q[j] + dq[j]


@kernel(inline="always")
def _wrapped_diff(q_ref, q, jt, z):
    """z <- q_ref - q (revolute differences wrapped into (-pi, pi]); returns |z|."""
    dist = 0.0
    for j in range(q.shape[0]):
        z[j] = _wrap(q_ref[j] - q[j]) if jt[j] == 0 else q_ref[j] - q[j]
        dist += z[j] * z[j]
    return math.sqrt(dist)


@kernel()
def _lm_pose(
    i,
    n_new,
    Tt,
    q_init,
    has_init,
    q_ref_all,
    a,
    ca,
    sa,
    dc,
    thc,
    jt,
    std,
    base,
    lo,
    hi,
    w,
    seed,
    max_starts,
    iters_per_start,
    tol_pos,
    tol_rot,
    refine_iters,
    rng,
    best_E_all,
    q_out_all,
    q_cur_all,
    info_all,
    status,
):
    r"""Up to ``n_new`` more starts of pose ``i``; its state between calls is ``rng[i]`` (the
    random stream), ``best_E_all[i]``, ``q_out_all[i]`` (best within limits), ``q_cur_all[i]``
    (last iterate), ``info_all[i]`` = (pos err, rot err, iterations, starts) and ``status[i]``
    (0 running, 1 solved, 2 out of starts). The result depends only on the pose, ``seed`` and
    ``i``, never on how the starts are split between calls.

    Each iteration evaluates the chain once (:func:`_chain`: pose and joint axes together) at
    the trial joints; an accepted trial's axes give the next Jacobian without another pass.
    With :math:`J_w = W^{1/2} J`, :math:`e_w = W^{1/2} e` the step is

    .. math::

        \Delta q = z + J_w^T (J_w J_w^T + \lambda I)^{-1} (e_w - J_w z)

    (the push-through form of the module docstring's step, a 6 x 6 system for n >= 6; the
    n x n normal equations for n < 6). ``z = 0`` while the task converges. A redundant arm
    (n > 6) then keeps iterating with ``z`` the wrapped step towards the reference joints
    (``q0``, or the limits' centre), capped at :data:`NULL_STEP_MAX` rad: with
    :math:`\lambda \to 0` the step is :math:`J^+ e + (I - J^+ J) z`, the Gauss-Newton (SQP)
    step of "nearest ``q_ref`` subject to the pose", which both keeps the pose and slides along
    the self-motion manifold. Such a step is kept only if it brings the joints nearer the
    reference, keeps the pose error below :data:`NULL_E_MAX` and, for a solution within limits,
    stays within them (else its pull is halved); each step's length along the pull is a
    secant estimate (see :data:`NULL_ALPHA_MIN`). The slide ends when its null-space part
    is below :data:`NULL_STOP` rad, after ``refine_iters`` steps, or (for a solution outside the
    limits, sliding towards the centre) once the joints are within limits; a few plain steps
    then bring the pose error back within tolerance. Should they fail, the last iterate of the
    start that solved the pose within limits (where the slide began, or a later one) is the
    result, rather than a new start."""
    n = a.shape[0]
    m = 6 if n >= 6 else n  # size of the linear system
    dual = n >= 6
    Rt = Tt[i, :3, :3]
    pt = Tt[i, :3, 3]
    q_out = q_out_all[i]
    q = q_cur_all[i]
    info = info_all[i]
    q_ref = q_ref_all[min(i, q_ref_all.shape[0] - 1)]
    Tc = np.empty((4, 4))
    Tn = np.empty((4, 4))
    Zc = np.empty((n, 3))
    Oc = np.empty((n, 3))
    Zn = np.empty((n, 3))
    On = np.empty((n, 3))
    J = np.empty((6, n))
    A = np.empty((m, m))
    L = np.zeros((m, m))
    dinv = np.empty(m)
    rhs = np.empty(m)
    y = np.empty(m)
    e = np.empty(6)
    e_n = np.empty(6)
    z = np.empty(n)
    nz = np.empty(n)
    nz_prev = np.empty(n)
    q_sol = np.empty(n)
    scratch = np.empty(n)
    dq = np.empty(n)
    q_n = np.empty(n)
    q_s = np.empty(n)
    mid = np.empty(n)
    sw = np.empty(6)
    for k in range(6):
        sw[k] = math.sqrt(w[k])
    for j in range(n):
        mid[j] = 0.5 * (lo[j] + hi[j])
    best_E = best_E_all[i]
    best_pos, best_rot = info[0], info[1]
    total_iters = int(info[2])
    starts = int(info[3])
    if starts == 0:
        state = np.uint64(seed) * np.uint64(0x100000001B3) ^ np.uint64(i)
    else:
        state = rng[i]
    stop = min(starts + n_new, max_starts)
    while starts < stop:
        start = starts
        starts += 1
        for j in range(n):
            if start == 0 and has_init:
                q[j] = min(max(q_init[min(i, q_init.shape[0] - 1), j], lo[j]), hi[j])
            else:
                state, r = _splitmix64(state)
                q[j] = lo[j] + (hi[j] - lo[j]) * ((r >> np.uint64(11)) * (1.0 / 9007199254740992.0))
        _chain(q, a, ca, sa, dc, thc, jt, std, base, Tc, Zc, Oc, True)
        ep, er = _pose_error(Tc, Rt, pt, e)
        E = 0.0
        for k in range(6):
            E += 0.5 * w[k] * e[k] * e[k]
        lam = LAM_START
        mode = 0  # 0: solve the task; 1: slide towards ref; 2: back onto the pose after a slide
        task_it = 0
        slide_it = 0
        slide_max = 0
        beta = 1.0
        alpha = 1.0  # the slide's step length along its pull (secant / Barzilai-Borwein)
        have_prev = False  # nz_prev holds the pull before the last accepted slide step
        step_used = 1.0
        nearest = False  # sliding towards q_ref (else towards the centre, into the limits)
        keep_inside = False
        have_sol = False  # q_sol: a solution within limits met on the way (the slide's start)
        sol_pos, sol_rot = 0.0, 0.0
        ref = mid
        dist = 0.0
        while True:
            if mode == 0 and E < best_E and _within(q, lo, hi, jt):
                best_E, best_pos, best_rot = E, ep, er
                for j in range(n):
                    q_out[j] = q[j]
            if mode != 1 and ep <= tol_pos and er <= tol_rot:
                for j in range(n):
                    q_s[j] = q[j]
                inside = _shift_into_limits(q_s, lo, hi, jt)
                if mode == 0 and n > 6 and (refine_iters > 0 or not inside):
                    mode = 1  # redundant: slide along the self-motion manifold, first (if
                    # outside) towards the centre into the limits, then towards q_ref
                    nearest = inside
                    keep_inside = inside
                    slide_max = refine_iters if nearest else LIMITS_SLIDE_ITERS
                    ref = q_ref if nearest else mid
                    beta = 1.0
                    alpha = 1.0
                    have_prev = False
                    lam = 1e-3
                    task_it = 0  # the polish after the slide has a budget of its own
                    if inside:
                        have_sol = True
                        sol_pos, sol_rot = ep, er
                        for j in range(n):
                            q_sol[j] = q_s[j]
                elif inside:
                    for j in range(n):
                        q_out[j] = q_s[j]
                    info[0], info[1], info[2], info[3] = ep, er, total_iters, starts
                    status[i] = 1
                    return
                elif have_sol:
                    task_it = iters_per_start  # the polish left the limits: q_sol stands
                else:
                    break  # solved, but on a branch outside the limits: try another start
            if mode == 1 and slide_it >= slide_max:
                mode = 2
                continue
            if mode != 1 and task_it >= iters_per_start and not have_sol:
                if E > NEAR_E or task_it >= NEAR_EXTEND * iters_per_start:
                    break  # (a start that is nearly there, converging slowly, goes on)
            if have_sol and mode == 2 and task_it >= iters_per_start:
                # the polish after the slide failed: the solution met on the way stands
                _shift_into_limits(q_sol, lo, hi, jt)
                for j in range(n):
                    q_out[j] = q_sol[j]
                info[0], info[1], info[2], info[3] = sol_pos, sol_rot, total_iters, starts
                status[i] = 1
                return
            # the Jacobian at q from its chain pass, weighted: Jw = W^1/2 J
            _jacobian_from(Tc, Zc, Oc, jt, False, J)
            for k in range(6):
                for j in range(n):
                    J[k, j] *= sw[k]
            damp = lam * E + BIAS_DAMPING if mode != 1 else NULL_DAMPING
            if mode == 1:
                dist = _wrapped_diff(ref, q, jt, z)
            if dual:  # A = Jw Jw^T + damp I (6 x 6)
                for r_ in range(6):
                    for c_ in range(r_ + 1):
                        s = 0.0
                        for j in range(n):
                            s += J[r_, j] * J[c_, j]
                        A[r_, c_] = s
                    A[r_, r_] += damp
            else:  # A = Jw^T Jw + damp I (n x n)
                for r_ in range(n):
                    for c_ in range(r_ + 1):
                        s = 0.0
                        for k in range(6):
                            s += J[k, r_] * J[k, c_]
                        A[r_, c_] = s
                    A[r_, r_] += damp
            if not _cholesky(A, L, dinv, m):  # counts as an iteration: the loop stays bounded
                total_iters += 1
                if mode == 1:
                    mode = 2
                else:
                    task_it += 1
                    lam *= 10.0
                continue
            if dual:
                for k in range(6):
                    rhs[k] = sw[k] * e[k]
                _cholesky_solve(L, dinv, rhs, y, 6)
                for j in range(n):
                    s = 0.0
                    for k in range(6):
                        s += J[k, j] * y[k]
                    dq[j] = s
                if mode == 1:  # null-space part (I - Jw^T A^-1 Jw) z
                    for k in range(6):
                        s = 0.0
                        for j in range(n):
                            s += J[k, j] * z[j]
                        rhs[k] = s
                    _cholesky_solve(L, dinv, rhs, y, 6)
                    nn = 0.0
                    for j in range(n):
                        s = z[j]
                        for k in range(6):
                            s -= J[k, j] * y[k]
                        nz[j] = s
                        nn += s * s
                    nn = math.sqrt(nn)
                    if nn < NULL_STOP:
                        mode = 2  # at the nearest point: only the pose is left to polish
                    else:
                        if have_prev and beta == 1.0:  # secant step along the pull
                            rho = 0.0
                            pp = 0.0
                            for j in range(n):
                                rho += nz[j] * nz_prev[j]
                                pp += nz_prev[j] * nz_prev[j]
                            rho /= pp
                            if rho < 1.0 - step_used / NULL_ALPHA_MAX:
                                alpha = step_used / (1.0 - rho)
                            else:
                                alpha = NULL_ALPHA_MAX
                            alpha = max(alpha, NULL_ALPHA_MIN)
                        cap = beta * alpha
                        if cap * nn > NULL_STEP_MAX:
                            cap = NULL_STEP_MAX / nn
                        step_used = cap
                        for j in range(n):
                            dq[j] += cap * nz[j]
            else:
                for r_ in range(n):
                    s = 0.0
                    for k in range(6):
                        s += J[k, r_] * sw[k] * e[k]
                    rhs[r_] = s
                _cholesky_solve(L, dinv, rhs, dq, n)
            total_iters += 1
            if mode == 1:
                slide_it += 1
            else:
                task_it += 1
            _step_wrap(q, dq, jt, q_n)
            _chain(q_n, a, ca, sa, dc, thc, jt, std, base, Tn, Zn, On, True)
            ep_n, er_n = _pose_error(Tn, Rt, pt, e_n)
            E_n = 0.0
            for k in range(6):
                E_n += 0.5 * w[k] * e_n[k] * e_n[k]
            if mode == 1:  # the merit: distance to ref + NULL_MERIT x the weighted pose error
                take = E_n <= max(E, NULL_E_MAX)
                if take:
                    take = _wrapped_diff(ref, q_n, jt, scratch) + NULL_MERIT * math.sqrt(
                        2.0 * E_n
                    ) < dist + NULL_MERIT * math.sqrt(2.0 * E)
                if take and keep_inside:
                    take = _within(q_n, lo, hi, jt)
            else:
                take = E_n < E
            if take:
                for j in range(n):
                    q[j] = q_n[j]
                Tc, Tn = Tn, Tc
                Zc, Zn = Zn, Zc
                Oc, On = On, Oc
                e, e_n = e_n, e
                E, ep, er = E_n, ep_n, er_n
                lam = max(lam * LAM_DOWN, LAM_MIN)
                if mode == 1:
                    beta = min(1.0, 2.0 * beta)
                    for j in range(n):
                        nz_prev[j] = nz[j]
                    have_prev = True
                    if keep_inside and ep <= tol_pos and er <= tol_rot:
                        have_sol = True
                        sol_pos, sol_rot = ep, er  # nearer ref, on the pose, inside
                        for j in range(n):
                            q_sol[j] = q[j]
                if mode == 1 and not nearest and _within(q, lo, hi, jt):
                    if refine_iters > 0:  # slid into the limits: now towards q_ref, inside
                        nearest = True
                        keep_inside = True
                        ref = q_ref
                        slide_it = 0
                        slide_max = refine_iters
                        beta = 1.0
                        alpha = 1.0
                        have_prev = False
                    else:
                        mode = 2  # slid into the limits
            elif mode == 1:
                beta *= 0.5
                if beta < NULL_BETA_MIN:
                    mode = 2
            else:
                lam *= LAM_UP
                if lam > 1e8:
                    if have_sol:  # stuck in the polish: the solution met on the way stands
                        task_it = iters_per_start
                        continue
                    break  # stuck (a local minimum or a joint limit): restart
    rng[i] = state
    best_E_all[i] = best_E
    info[0], info[1], info[2], info[3] = best_pos, best_rot, total_iters, starts
    if starts < max_starts:
        return
    status[i] = 2
    if best_E == np.inf:  # no start stayed within limits: report the last iterate, clipped
        for j in range(n):
            q_out[j] = min(max(q[j], lo[j]), hi[j])
        _chain(q_out, a, ca, sa, dc, thc, jt, std, base, Tc, Zc, Oc, False)
        info[0], info[1] = _pose_error(Tc, Rt, pt, e)
    else:
        _shift_into_limits(q_out, lo, hi, jt)


@kernel(parallel=True)
def _lm_batch_parallel(
    idx,
    n_new,
    Tt,
    q_init,
    has_init,
    q_ref,
    a,
    ca,
    sa,
    dc,
    thc,
    jt,
    std,
    base,
    lo,
    hi,
    w,
    seed,
    max_starts,
    iters_per_start,
    tol_pos,
    tol_rot,
    refine_iters,
    rng,
    best_E,
    q_out,
    q_cur,
    info,
    status,
):
    for k in prange(idx.shape[0]):
        _lm_pose(
            idx[k],
            n_new,
            Tt,
            q_init,
            has_init,
            q_ref,
            a,
            ca,
            sa,
            dc,
            thc,
            jt,
            std,
            base,
            lo,
            hi,
            w,
            seed,
            max_starts,
            iters_per_start,
            tol_pos,
            tol_rot,
            refine_iters,
            rng,
            best_E,
            q_out,
            q_cur,
            info,
            status,
        )


@kernel()
def _lm_batch_serial(
    idx,
    n_new,
    Tt,
    q_init,
    has_init,
    q_ref,
    a,
    ca,
    sa,
    dc,
    thc,
    jt,
    std,
    base,
    lo,
    hi,
    w,
    seed,
    max_starts,
    iters_per_start,
    tol_pos,
    tol_rot,
    refine_iters,
    rng,
    best_E,
    q_out,
    q_cur,
    info,
    status,
):
    for k in range(idx.shape[0]):
        _lm_pose(
            idx[k],
            n_new,
            Tt,
            q_init,
            has_init,
            q_ref,
            a,
            ca,
            sa,
            dc,
            thc,
            jt,
            std,
            base,
            lo,
            hi,
            w,
            seed,
            max_starts,
            iters_per_start,
            tol_pos,
            tol_rot,
            refine_iters,
            rng,
            best_E,
            q_out,
            q_cur,
            info,
            status,
        )


#: Weights of the pose error (position, rotation) in E.
_WEIGHTS = np.array([1.0, 1.0, 1.0, ROT_WEIGHT, ROT_WEIGHT, ROT_WEIGHT])
_WEIGHTS.setflags(write=False)


def _count(x, name: str, maximum: int) -> int:
    """:func:`as_count` from 1 to ``maximum``, with a fast path for a plain int."""
    if type(x) is int and 1 <= x <= maximum:
        return x
    return as_count(x, name, maximum, minimum=1)


def _positive(x, name: str) -> float:
    """:func:`as_scalar` ``> 0``, with a fast path for a plain float in range."""
    if type(x) is float and 0.0 < x <= MAX_ABS:
        return x
    return as_scalar(x, name, above=0.0)


def _norm3(v) -> np.ndarray:
    """Euclidean norm over the last axis without overflow of the squares (inf only if the norm
    itself exceeds the largest float)."""
    with np.errstate(over="ignore"):
        return np.hypot(np.hypot(v[..., 0], v[..., 1]), v[..., 2])


def ik_numeric(
    arm,
    T,
    q0=None,
    *,
    tool: bool = False,
    seed: int = 0,
    max_starts: int = 100,
    iters_per_start: int = 25,
    tol_pos: float = TOL_POS,
    tol_rot: float = TOL_ROT,
    nearest: bool | None = None,
) -> NumericIKResult:
    r"""Solve :math:`\mathrm{fk}(q) = T` numerically for a batch of poses, for any arm.

    Parameters
    ----------
    arm : labkit.kinematics.SerialArm
        Any serial arm (:class:`labkit.kinematics.Arm` included).
    T : array_like, shape (..., 4, 4)
        Target flange poses (tool poses with ``tool=True``), in the arm's world frame.
    q0 : array_like, shape (..., n), optional
        First guess (broadcast against ``T``). If omitted: the limits' centre for a redundant arm
        with ``nearest`` (the reference it slides towards, so the search starts where it should
        end), else seeded random joints within limits.
    seed : int
        Seed of the random restarts (and of a random first guess when ``q0`` is omitted). Pose
        ``i``'s random starts depend only on ``(seed, i)``, so results are the same bit for bit
        whatever the number of threads.
    max_starts, iters_per_start : int
        At most ``max_starts`` starts (1 to :data:`MAX_STARTS`) of at most ``iters_per_start``
        iterations (1 to :data:`MAX_ITERS_PER_START`) each; a start nearly converged then
        (pose error below :data:`NEAR_E`) goes on for up to :data:`NEAR_EXTEND` times as many.
    tol_pos, tol_rot : float
        Success tolerances (m, rad), finite and > 0.
    nearest : bool, optional
        Move each solution along the self-motion manifold to the one nearest ``q0`` (the
        limits' centre without ``q0``), inside the LM loop as :func:`_lm_pose` describes.
        Default: on for redundant arms (more than 6 joints); no effect on an arm of at most 6
        joints (its solutions are isolated).

    Returns
    -------
    NumericIKResult
        A pose farther from frame 0 than the arm's :attr:`~SerialArm.max_reach` is not
        iterated: it fails with 0 starts, and ``q`` is ``q0`` (clipped to the limits) or the
        middle of the joint ranges.

    Raises
    ------
    labkit.errors.ConfigurationError
        For counts, tolerances or a seed out of range.
    labkit.errors.UnreachableError
        For a target whose position is too large to represent (its norm overflows).

    Notes
    -----
    The poses run in calls of about :data:`STARTS_PER_CALL` starts each, so a long search
    (many unreachable poses, many starts) stops on Ctrl-C within a fraction of a second.

    Examples
    --------
    >>> from labkit.kinematics import SEED_ARM as arm
    >>> import numpy as np
    >>> q = arm.random_joints(100, seed=3)
    >>> res = arm.ik_numeric(arm.fk(q), seed=1)
    >>> bool(res.success.all()), bool(np.allclose(arm.fk(res.q), arm.fk(q), atol=1e-8))
    (True, True)
    >>> far = arm.fk(q[0]); far[:3, 3] = [1.5, 0.0, 0.0]
    >>> bool(arm.ik_numeric(far, max_starts=2).success)
    False
    """
    max_starts = _count(max_starts, "max_starts", MAX_STARTS)
    iters_per_start = _count(iters_per_start, "iters_per_start", MAX_ITERS_PER_START)
    tol_pos = _positive(tol_pos, "tol_pos")
    tol_rot = _positive(tol_rot, "tol_rot")
    seed = seed if type(seed) is int and seed >= 0 else as_seed(seed)
    tool = tool if tool is False or tool is True else as_flag(tool, "tool")
    nj = arm.n
    if nearest is None:
        nearest = nj > 6
    elif nearest is not False and nearest is not True:
        nearest = as_flag(nearest, "nearest")
    name = "T_tool" if tool else "T"
    if not (type(T) is np.ndarray and T.dtype == np.float64 and T.shape[-2:] == (4, 4)):
        T = as_float_array(T, name, (4, 4), finite=False)  # far poses are reported below
    Tf = T.reshape(-1, 4, 4)
    if not Tf.flags.c_contiguous:
        Tf = np.ascontiguousarray(Tf)
    if not _all_rigid(Tf):
        as_poses(T, name, max_abs=None)  # raises with a precise message
    if tool:
        with np.errstate(over="ignore", invalid="ignore"):
            T = T @ inverse_transform(arm.tool)  # eq. (8)'s step for any tool
        Tf = np.ascontiguousarray(T.reshape(-1, 4, 4))
    lead = T.shape[:-2]
    n = Tf.shape[0]
    far = np.empty(n, np.bool_)
    n_far = _far_targets(Tf, arm.base, arm.max_reach * (1.0 + REACH_TOL), far)
    if n_far < 0:
        raise UnreachableError(
            f"{name}[{-1 - n_far}]'s position is too large to represent as a distance (its norm "
            f"overflows); the arm reaches {arm.max_reach:.3g} m from its base"
        )
    has_init = q0 is not None
    if has_init:
        q0 = as_joints(q0, nj, name="q0")
        if q0.shape[:-1] == lead:
            q_init = np.ascontiguousarray(q0.reshape(-1, nj))
        else:
            lead = broadcast_lead(lead, q0.shape[:-1], name, "q0")
            Tf = np.ascontiguousarray(np.broadcast_to(T, lead + (4, 4)).reshape(-1, 4, 4))
            far = np.broadcast_to(far.reshape(T.shape[:-2]), lead).ravel()
            n_far = int(far.sum())
            n = Tf.shape[0]
            q_init = np.ascontiguousarray(np.broadcast_to(q0, lead + (nj,)).reshape(-1, nj))
        q_ref = q_init
    else:
        q_ref = arm._ik_mid  # one row serves every pose
        q_init = q_ref  # a redundant arm starts at its reference, the limits' centre
    a, ca, sa, dc, thc, jt, std, base, _ = arm._kin
    rng = np.zeros(n, np.uint64)
    best_E = np.full(n, np.inf)
    q_out = np.empty((n, nj))
    q_cur = np.empty((n, nj))  # each start sets it before use
    info = np.zeros((n, 4))
    status = np.zeros(n, np.int8)
    if n_far:  # no joints reach it: not iterated, q0 (clipped) or mid-range reported
        q_far = np.clip(
            q_init[far] if has_init else (arm.q_min + arm.q_max) / 2, arm.q_min, arm.q_max
        )
        q_out[far] = q_far
        T_far = arm.fk(q_out[far])
        info[far, 0] = _norm3(Tf[far, :3, 3] - T_far[:, :3, 3])
        info[far, 1] = angle_between(Tf[far, :3, :3], T_far[:, :3, :3])
        status[far] = 2
        active = np.flatnonzero(status == 0)
    else:
        active = np.arange(n)
    args = (
        Tf,
        q_init,
        has_init or (nearest and nj > 6),
        q_ref,
        a,
        ca,
        sa,
        dc,
        thc,
        jt,
        std,
        base,
        arm.q_min,
        arm.q_max,
        _WEIGHTS,
        seed & 0xFFFFFFFF,
        max_starts,
        iters_per_start,
        tol_pos,
        tol_rot,
        REFINE_ITERS if nearest else 0,
        rng,
        best_E,
        q_out,
        q_cur,
        info,
        status,
    )
    while active.size:
        idx = active[:STARTS_PER_CALL]
        n_new = max(1, STARTS_PER_CALL // idx.size)
        if idx.size < PARALLEL_MIN_BATCH:  # the one-pose path, without call_kernel's
            _lm_batch_serial(idx, n_new, *args)
        else:
            call_kernel(_lm_batch_parallel, _lm_batch_serial, idx.size, idx, n_new, *args)
        if idx.size == active.size and n_new >= max_starts:
            break  # every pose of this call solved or ran out of starts
        active = np.flatnonzero(status == 0)
    pos_err, rot_err = info[:, 0], info[:, 1]
    success = (pos_err <= tol_pos) & (rot_err <= tol_rot)
    return NumericIKResult(
        q=q_out.reshape(lead + (nj,)),
        success=success.reshape(lead),
        pos_err=pos_err.reshape(lead),
        rot_err=rot_err.reshape(lead),
        iterations=info[:, 2].astype(np.int64).reshape(lead),
        starts=info[:, 3].astype(np.int64).reshape(lead),
    )
