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
from numba import njit, prange

from labkit._validate import as_joints, as_poses
from labkit.errors import ConfigurationError
from labkit.kinematics._kernels import _fk_one, _jacobian_one
from labkit.kinematics.closed_form import _TWO_PI, LIMIT_TOL, _shift_into_limits, _wrap
from labkit.kinematics.rotations import NEAR_PI, SMALL_ANGLE

__all__ = ["NumericIKResult", "ik_numeric"]

#: Weight of the rotation error (m^2/rad^2) against the position error: 1 rad counts like 0.3 m.
ROT_WEIGHT = 0.09
#: Constant part of the damping, :math:`\bar w`.
BIAS_DAMPING = 1e-9
#: Default tolerances: 1e-9 m and 1e-9 rad.
TOL_POS = 1e-9
TOL_ROT = 1e-9


@dataclass(frozen=True)
class NumericIKResult:
    """Result of :func:`ik_numeric`.

    Attributes
    ----------
    q : ndarray, shape (..., 6)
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


@njit(cache=True, inline="always")
def _splitmix64(x):
    x = (x + np.uint64(0x9E3779B97F4A7C15)) & np.uint64(0xFFFFFFFFFFFFFFFF)
    z = x
    z = ((z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)) & np.uint64(0xFFFFFFFFFFFFFFFF)
    z = ((z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)) & np.uint64(0xFFFFFFFFFFFFFFFF)
    return x, z ^ (z >> np.uint64(31))


@njit(cache=True)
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


@njit(cache=True)
def _within(q, lo, hi):
    for j in range(6):
        x = q[j]
        if not (
            lo[j] - LIMIT_TOL <= x <= hi[j] + LIMIT_TOL
            or lo[j] - LIMIT_TOL <= x + _TWO_PI <= hi[j] + LIMIT_TOL
            or lo[j] - LIMIT_TOL <= x - _TWO_PI <= hi[j] + LIMIT_TOL
        ):
            return False
    return True


@njit(cache=True)
def _solve_spd6(H, g, x, L):
    """x <- H^-1 g for a symmetric positive-definite 6x6 H (Cholesky); False if not SPD."""
    for i in range(6):
        for j in range(i + 1):
            s = H[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            if i == j:
                if s <= 0.0:
                    return False
                L[i, i] = math.sqrt(s)
            else:
                L[i, j] = s / L[j, j]
    for i in range(6):
        s = g[i]
        for k in range(i):
            s -= L[i, k] * x[k]
        x[i] = s / L[i, i]
    for i in range(5, -1, -1):
        s = x[i]
        for k in range(i + 1, 6):
            s -= L[k, i] * x[k]
        x[i] = s / L[i, i]
    return True


@njit(cache=True)
def _lm_one(
    Tt,
    q_init,
    has_init,
    a,
    ca,
    sa,
    d,
    offset,
    tool,
    lo,
    hi,
    w,
    seed,
    index,
    max_starts,
    iters_per_start,
    tol_pos,
    tol_rot,
    q_out,
    info,
):
    Rt = Tt[:3, :3]
    pt = Tt[:3, 3]
    T = np.empty((4, 4))
    Z = np.empty((6, 3))
    O = np.empty((6, 3))
    J = np.empty((6, 6))
    H = np.empty((6, 6))
    L = np.zeros((6, 6))
    g = np.empty(6)
    dq = np.empty(6)
    e = np.empty(6)
    e_new = np.empty(6)
    q = np.empty(6)
    q_new = np.empty(6)
    best_E = np.inf
    state = np.uint64(seed) * np.uint64(0x100000001B3) ^ np.uint64(index)
    total_iters = 0
    starts = 0
    best_pos, best_rot = np.inf, np.inf
    for start in range(max_starts):
        starts += 1
        for j in range(6):
            if start == 0 and has_init:
                q[j] = min(max(q_init[j], lo[j]), hi[j])
            else:
                state, r = _splitmix64(state)
                q[j] = lo[j] + (hi[j] - lo[j]) * ((r >> np.uint64(11)) * (1.0 / 9007199254740992.0))
        _fk_one(q, a, ca, sa, d, offset, tool, False, T)
        ep, er = _pose_error(T, Rt, pt, e)
        E = 0.0
        for i in range(6):
            E += 0.5 * w[i] * e[i] * e[i]
        lam = 1.0
        for it in range(iters_per_start + 1):
            if E < best_E and _within(q, lo, hi):
                best_E, best_pos, best_rot = E, ep, er
                for j in range(6):
                    q_out[j] = q[j]
            if ep <= tol_pos and er <= tol_rot:
                if _shift_into_limits(q, lo, hi):
                    for j in range(6):
                        q_out[j] = q[j]
                    info[0], info[1], info[2], info[3] = ep, er, total_iters, starts
                    return
                break  # solved, but on a branch outside the limits: try another start
            if it == iters_per_start:
                break
            total_iters += 1
            _jacobian_one(q, a, ca, sa, d, offset, tool, False, J, T, Z, O)
            damp = lam * E + BIAS_DAMPING
            for i in range(6):
                s = 0.0
                for k in range(6):
                    s += J[k, i] * w[k] * e[k]
                g[i] = s
                for j in range(i + 1):
                    s = 0.0
                    for k in range(6):
                        s += J[k, i] * w[k] * J[k, j]
                    H[i, j] = s
                    H[j, i] = s
                H[i, i] += damp
            if not _solve_spd6(H, g, dq, L):
                lam *= 10.0
                continue
            for j in range(6):
                q_new[j] = _wrap(q[j] + dq[j])
            _fk_one(q_new, a, ca, sa, d, offset, tool, False, T)
            ep_n, er_n = _pose_error(T, Rt, pt, e_new)
            E_n = 0.0
            for i in range(6):
                E_n += 0.5 * w[i] * e_new[i] * e_new[i]
            if E_n < E:
                for j in range(6):
                    q[j] = q_new[j]
                    e[j] = e_new[j]
                E, ep, er = E_n, ep_n, er_n
                lam = max(lam * 0.1, 1e-3)
            else:
                lam *= 10.0
                if lam > 1e8:
                    break  # stuck (a local minimum or a joint limit): restart
    if best_E == np.inf:  # no start stayed within limits: report the start point of the last
        for j in range(6):
            q_out[j] = min(max(q[j], lo[j]), hi[j])
        _fk_one(q_out, a, ca, sa, d, offset, tool, False, T)
        best_pos, best_rot = _pose_error(T, Rt, pt, e)
    else:
        _shift_into_limits(q_out, lo, hi)
    info[0], info[1], info[2], info[3] = best_pos, best_rot, total_iters, starts


@njit(cache=True, parallel=True)
def _lm_batch(
    Tt,
    q_init,
    has_init,
    a,
    ca,
    sa,
    d,
    offset,
    tool,
    lo,
    hi,
    w,
    seed,
    max_starts,
    iters_per_start,
    tol_pos,
    tol_rot,
    q_out,
    info,
):
    for i in prange(Tt.shape[0]):
        _lm_one(
            Tt[i],
            q_init[i],
            has_init,
            a,
            ca,
            sa,
            d,
            offset,
            tool,
            lo,
            hi,
            w,
            seed,
            i,
            max_starts,
            iters_per_start,
            tol_pos,
            tol_rot,
            q_out[i],
            info[i],
        )


def ik_numeric(
    arm,
    T,
    q0=None,
    *,
    tool: bool = False,
    seed: int = 0,
    max_starts: int = 40,
    iters_per_start: int = 25,
    tol_pos: float = TOL_POS,
    tol_rot: float = TOL_ROT,
) -> NumericIKResult:
    r"""Solve :math:`\mathrm{fk}(q) = T` numerically for a batch of poses.

    Parameters
    ----------
    arm : labkit.kinematics.Arm
    T : array_like, shape (..., 4, 4)
        Target flange poses :math:`T_{06}` (tool poses :math:`T_{07}` with ``tool=True``).
    q0 : array_like, shape (..., 6), optional
        First guess (broadcast against ``T``); seeded random joints within limits if omitted.
    seed : int
        Seed of the random restarts (and of the first guess when ``q0`` is omitted). Pose ``i``'s
        random starts depend only on ``(seed, i)``, so results are the same bit for bit whatever
        the number of threads.
    max_starts, iters_per_start : int
        At most ``max_starts`` starts of at most ``iters_per_start`` iterations each.
    tol_pos, tol_rot : float
        Success tolerances (m, rad).

    Returns
    -------
    NumericIKResult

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
    if max_starts < 1 or iters_per_start < 1:
        raise ConfigurationError("max_starts and iters_per_start must be >= 1")
    if not (tol_pos > 0 and tol_rot > 0):
        raise ConfigurationError("tol_pos and tol_rot must be > 0")
    T = as_poses(T, "T_07" if tool else "T_06")
    if tool:
        T = T @ arm.T_76
    lead = T.shape[:-2]
    Tf = np.ascontiguousarray(T.reshape(-1, 4, 4))
    n = Tf.shape[0]
    has_init = q0 is not None
    if has_init:
        q_init = np.ascontiguousarray(
            np.broadcast_to(as_joints(q0, name="q0"), lead + (6,)).reshape(-1, 6)
        )
    else:
        q_init = np.zeros((n, 6))
    w = np.array([1.0, 1.0, 1.0, ROT_WEIGHT, ROT_WEIGHT, ROT_WEIGHT])
    q_out = np.empty((n, 6))
    info = np.empty((n, 4))
    _lm_batch(
        Tf,
        q_init,
        has_init,
        *arm._kernel_args,
        arm.q_min,
        arm.q_max,
        w,
        int(seed) & 0xFFFFFFFF,
        int(max_starts),
        int(iters_per_start),
        float(tol_pos),
        float(tol_rot),
        q_out,
        info,
    )
    pos_err, rot_err = info[:, 0], info[:, 1]
    success = (pos_err <= tol_pos) & (rot_err <= tol_rot)
    return NumericIKResult(
        q=q_out.reshape(lead + (6,)),
        success=success.reshape(lead),
        pos_err=pos_err.reshape(lead),
        rot_err=rot_err.reshape(lead),
        iterations=info[:, 2].astype(np.int64).reshape(lead),
        starts=info[:, 3].astype(np.int64).reshape(lead),
    )
