r"""Rotations, written once: rotation vectors, quaternions, interpolation and angle wrapping.

* :func:`matrix_from_rotvec`, :func:`rotvec_from_matrix`: the exponential and logarithm maps of
  SO(3) (rotation vectors, axis times angle), used for orientation errors (numeric IK, servoing);
* :func:`angle_between`: the angle between two orientations;
* :func:`slerp`: interpolation along the shortest arc (Cartesian lines);
* :func:`quat_xyzw_from_matrix`, :func:`matrix_from_quat_xyzw`: unit quaternions in the
  ``(x, y, z, w)`` order of PyBullet and three.js (meshcat);
* :func:`wrap_angle`: an angle into one turn, :math:`[-\pi, \pi)` or :math:`(-\pi, \pi]`.

Vectorised numpy over leading axes. The compiled kernels keep scalar twins where numba cannot
call numpy code (:func:`labkit.kinematics.closed_form._wrap`, the orientation error of
:mod:`labkit.kinematics.numeric`); the tests hold each twin to the function here.
"""

from __future__ import annotations

import numpy as np

from labkit._validate import ROTATION_TOL, as_float_array, as_rotations
from labkit.errors import ConfigurationError, NotARotationError, ShapeError

__all__ = [
    "matrix_from_rotvec",
    "rotvec_from_matrix",
    "angle_between",
    "slerp",
    "quat_xyzw_from_matrix",
    "matrix_from_quat_xyzw",
    "wrap_angle",
    "TWO_PI",
]

#: Below this angle (rad) the series expansions are used instead of the closed forms.
SMALL_ANGLE = 1e-6
#: Within this of pi the axis is read from the symmetric part of R.
NEAR_PI = 1e-4
#: One turn (rad).
TWO_PI = 2.0 * np.pi


def matrix_from_rotvec(w) -> np.ndarray:
    r"""Rodrigues' formula :math:`R = I + \frac{\sin\theta}{\theta}[w]_\times +
    \frac{1-\cos\theta}{\theta^2}[w]_\times^2`, :math:`\theta = |w|`; (..., 3) -> (..., 3, 3).

    >>> import numpy as np
    >>> np.round(matrix_from_rotvec([0.0, 0.0, np.pi / 2]), 12) + 0.0
    array([[ 0., -1.,  0.],
           [ 1.,  0.,  0.],
           [ 0.,  0.,  1.]])
    """
    w = as_float_array(w, "w", (3,))
    with np.errstate(over="ignore"):  # hypot: no overflow of the squares for |w| up to 1e308
        th = np.hypot(np.hypot(w[..., 0], w[..., 1]), w[..., 2])[..., None]
    small = th < SMALL_ANGLE
    n = w / np.where(small, 1.0, th)  # the unit axis (w itself for a small angle)
    th = th[..., None]
    K = np.zeros(w.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -n[..., 2], n[..., 1], -n[..., 0]
    K[..., 1, 0], K[..., 2, 0], K[..., 2, 1] = n[..., 2], -n[..., 1], n[..., 0]
    small = small[..., None]
    t2 = np.where(small, th, 0.0) ** 2
    a = np.where(small, 1.0 - t2 / 6.0, np.sin(th))  # Rodrigues with K = [w / theta]_x
    b = np.where(small, 0.5 - t2 / 24.0, 1.0 - np.cos(th))
    return np.eye(3) + a * K + b * (K @ K)


def rotvec_from_matrix(R) -> np.ndarray:
    r"""The rotation vector :math:`w = \theta\,\hat{n}` of rotation(s) ``R`` (..., 3, 3), with
    :math:`\theta \in [0, \pi]`; the inverse of :func:`matrix_from_rotvec`.

    >>> import numpy as np
    >>> w = np.array([0.3, -0.2, 0.9])
    >>> np.allclose(rotvec_from_matrix(matrix_from_rotvec(w)), w)
    True
    >>> np.allclose(np.abs(rotvec_from_matrix(matrix_from_rotvec([np.pi, 0, 0]))), [np.pi, 0, 0])
    True
    """
    R = as_rotations(R, "R")
    tr = R[..., 0, 0] + R[..., 1, 1] + R[..., 2, 2]
    v = np.stack(
        [R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]],
        axis=-1,
    )
    # atan2 of (sin, cos) keeps full precision near 0, where arccos(trace) loses half the digits
    th = np.arctan2(0.5 * np.linalg.norm(v, axis=-1), (tr - 1.0) / 2.0)
    s = np.sin(th)
    small = th < SMALL_ANGLE
    factor = np.where(small, 0.5 + th**2 / 12.0, th / (2.0 * np.where(small, 1.0, s)))
    w = factor[..., None] * v
    near_pi = th > np.pi - NEAR_PI
    if np.any(near_pi):
        Rp = R[near_pi]
        B = (Rp + np.eye(3)) / 2.0
        diag = np.clip(np.diagonal(B, axis1=-2, axis2=-1), 0.0, None)
        k = np.argmax(diag, axis=-1)
        col = np.take_along_axis(B, k[:, None, None], axis=-1)[..., 0]
        axis = col / np.sqrt(np.take_along_axis(diag, k[:, None], axis=-1))
        # the antisymmetric part fixes the sign where it is not lost in rounding
        sign = np.where(np.einsum("ij,ij->i", axis, v[near_pi]) < 0, -1.0, 1.0)
        axis = axis / np.linalg.norm(axis, axis=-1, keepdims=True) * sign[:, None]
        w[near_pi] = th[near_pi][:, None] * axis
    return w


def angle_between(R_a, R_b) -> np.ndarray:
    r"""Angle (rad) of the rotation :math:`R_a^T R_b` between two orientations; shape (...).

    >>> import numpy as np
    >>> from labkit.kinematics.dh import rot_z
    >>> float(np.round(angle_between(rot_z(0.1)[:3, :3], rot_z(0.4)[:3, :3]), 12))
    0.3
    """
    R_a, R_b = as_float_array(R_a, "R_a", (3, 3)), as_float_array(R_b, "R_b", (3, 3))
    try:
        np.broadcast_shapes(R_a.shape[:-2], R_b.shape[:-2])
    except ValueError:
        raise ShapeError(
            f"R_a of shape {R_a.shape} and R_b of shape {R_b.shape} do not broadcast: "
            "pass one rotation "
            "against a batch, or two batches of the same length"
        ) from None
    R_a, R_b = as_rotations(R_a, "R_a"), as_rotations(R_b, "R_b")
    R = np.swapaxes(R_a, -1, -2) @ R_b
    tr = R[..., 0, 0] + R[..., 1, 1] + R[..., 2, 2]
    v = np.stack(
        [R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]],
        axis=-1,
    )
    return np.arctan2(0.5 * np.linalg.norm(v, axis=-1), (tr - 1.0) / 2.0)


def slerp(R0, R1, s) -> np.ndarray:
    r"""Rotation(s) a fraction ``s`` of the way from ``R0`` to ``R1`` along the shortest arc.

    .. math:: R(s) = R_0 \exp\!\left(s \log(R_0^\top R_1)\right)

    the matrix form of quaternion slerp: constant angular velocity about a fixed axis
    (:math:`\omega = R_0\, r\, \dot s` in the base frame, :math:`r = \log(R_0^\top R_1)`).

    Parameters
    ----------
    R0, R1 : array_like, shape (3, 3)
        Rotation matrices.
    s : array_like, shape (...)
        Fractions, usually in [0, 1].

    Returns
    -------
    ndarray, shape (..., 3, 3)

    References
    ----------
    K. Shoemake, "Animating rotation with quaternion curves", SIGGRAPH 1985.

    Examples
    --------
    >>> import numpy as np
    >>> from labkit.kinematics import rot_z
    >>> R = slerp(np.eye(3), rot_z(np.pi / 2)[:3, :3], [0.0, 0.5, 1.0])
    >>> bool(np.allclose(R[1], rot_z(np.pi / 4)[:3, :3]))
    True
    >>> bool(np.allclose(R[2], rot_z(np.pi / 2)[:3, :3]))
    True
    """
    R0 = as_float_array(R0, "R0", (3, 3))
    R1 = as_float_array(R1, "R1", (3, 3))
    if R0.shape != (3, 3) or R1.shape != (3, 3):
        raise ShapeError(
            f"slerp interpolates between two single rotations (3, 3), got {R0.shape} and "
            f"{R1.shape}; pass the fractions s as the batch"
        )
    r = rotvec_from_matrix(R0.T @ R1)
    s = np.asarray(s, dtype=np.float64)
    return R0 @ matrix_from_rotvec(s[..., None] * r)


def quat_xyzw_from_matrix(R) -> np.ndarray:
    r"""Unit quaternions ``(x, y, z, w)`` (PyBullet's and three.js's order) of rotations ``R``
    (..., 3, 3); shape (..., 4).

    Shepperd's method: of :math:`4w^2 = 1 + \operatorname{tr} R` and
    :math:`4x^2 = 1 + r_{00} - r_{11} - r_{22}` (and y, z alike) take the largest, which is at
    least 1/4, and get the other three from the off-diagonal sums and differences, so half turns
    come out right. The sign is chosen with :math:`w \ge 0` (``q`` and ``-q`` are the same
    rotation).

    Raises
    ------
    labkit.errors.ShapeError
        If ``R`` is not (..., 3, 3).
    labkit.errors.NonFiniteError
        If ``R`` contains NaN or infinity.

    References
    ----------
    S. W. Shepperd, "Quaternion from rotation matrix", J. Guidance and Control 1(3), 1978.

    Examples
    --------
    >>> import numpy as np
    >>> from labkit.kinematics import rot_z, rot_x
    >>> quat_xyzw_from_matrix(rot_z(np.pi / 2)[:3, :3]).round(6) + 0.0
    array([0.      , 0.      , 0.707107, 0.707107])
    >>> R = (rot_z(-np.pi / 4) @ rot_x(np.pi) @ rot_z(np.pi / 4))[:3, :3]  # half turn, (1, -1, 0)
    >>> quat_xyzw_from_matrix(R).round(6) + 0.0
    array([ 0.707107, -0.707107,  0.      ,  0.      ])
    """
    R = as_float_array(R, "R", (3, 3))
    r = [[R[..., i, j] for j in range(3)] for i in range(3)]
    d = np.stack([r[0][0] + r[1][1] + r[2][2], r[0][0], r[1][1], r[2][2]], axis=-1)
    k = np.argmax(d, axis=-1)
    big = np.stack(
        [
            1 + d[..., 0],
            1 + 2 * d[..., 1] - d[..., 0],
            1 + 2 * d[..., 2] - d[..., 0],
            1 + 2 * d[..., 3] - d[..., 0],
        ],
        axis=-1,
    )
    # s = 4 * the largest component (at least 1/2, so the division below is safe)
    s = 2.0 * np.sqrt(np.maximum(np.take_along_axis(big, k[..., None], axis=-1)[..., 0], 0.25))
    a, b, c = r[2][1] - r[1][2], r[0][2] - r[2][0], r[1][0] - r[0][1]  # 4w(x, y, z)
    e, f, h = r[0][1] + r[1][0], r[0][2] + r[2][0], r[1][2] + r[2][1]  # 4xy, 4xz, 4yz
    # rows: (x, y, z, w) * 4 * (w, x, y, z)[k], one row per choice of the largest
    cand = np.stack(
        [
            np.stack([a, b, c, s * s / 4], axis=-1),
            np.stack([s * s / 4, e, f, a], axis=-1),
            np.stack([e, s * s / 4, h, b], axis=-1),
            np.stack([f, h, s * s / 4, c], axis=-1),
        ],
        axis=-2,
    )
    quat = np.take_along_axis(cand, k[..., None, None], axis=-2)[..., 0, :] / s[..., None]
    quat = quat / np.linalg.norm(quat, axis=-1, keepdims=True)
    return np.where(quat[..., 3:] < 0, -quat, quat)


def matrix_from_quat_xyzw(q) -> np.ndarray:
    r"""Rotations (..., 3, 3) of unit quaternions ``q = (x, y, z, w)`` (..., 4), PyBullet's order.

    .. math::

        R = \begin{pmatrix}
        1 - 2(y^2 + z^2) & 2(xy - zw) & 2(xz + yw) \\
        2(xy + zw) & 1 - 2(x^2 + z^2) & 2(yz - xw) \\
        2(xz - yw) & 2(yz + xw) & 1 - 2(x^2 + y^2)
        \end{pmatrix}

    ``q`` must be a unit quaternion (to :data:`labkit._validate.ROTATION_TOL` on
    :math:`|q|^2`): it is not normalised here, so a pose read from PyBullet comes out as
    PyBullet's own ``getMatrixFromQuaternion`` formula gives it, in double precision.

    Raises
    ------
    labkit.errors.ShapeError
        If ``q`` is not (..., 4).
    labkit.errors.NonFiniteError
        If ``q`` contains NaN or infinity.
    labkit.errors.NotARotationError
        If ``q`` is not of unit length.

    References
    ----------
    J. Diebel, "Representing attitude: Euler angles, unit quaternions, and rotation vectors",
    Stanford 2006, eq. (125).

    Examples
    --------
    >>> import numpy as np
    >>> h = np.sqrt(0.5)
    >>> matrix_from_quat_xyzw([0.0, 0.0, h, h]).round(12) + 0.0   # a quarter turn about z
    array([[ 0., -1.,  0.],
           [ 1.,  0.,  0.],
           [ 0.,  0.,  1.]])
    >>> matrix_from_quat_xyzw([0.0, 0.0, 1.0, 1.0])
    Traceback (most recent call last):
    ...
    labkit.errors.NotARotationError: q[...] is not a unit quaternion: |q| = 1.41421; divide ...
    """
    q = as_float_array(q, "q", (4,))
    n2 = np.einsum("...i,...i->...", q, q)
    bad = np.abs(n2 - 1.0) > ROTATION_TOL
    if np.any(bad):
        idx = np.unravel_index(int(np.argmax(bad)), bad.shape) if bad.ndim else ()
        where = f"q[{', '.join(str(int(j)) for j in idx)}]" if idx else "q[...]"
        raise NotARotationError(
            f"{where} is not a unit quaternion: |q| = {float(np.sqrt(n2[idx])):.6g}; divide it "
            "by np.linalg.norm(q, axis=-1, keepdims=True)"
        )
    x, y, z, w = np.moveaxis(q, -1, 0)
    R = np.empty(q.shape[:-1] + (3, 3))
    R[..., 0, 0], R[..., 0, 1], R[..., 0, 2] = (
        1 - 2 * (y * y + z * z),
        2 * (x * y - z * w),
        2 * (x * z + y * w),
    )
    R[..., 1, 0], R[..., 1, 1], R[..., 1, 2] = (
        2 * (x * y + z * w),
        1 - 2 * (x * x + z * z),
        2 * (y * z - x * w),
    )
    R[..., 2, 0], R[..., 2, 1], R[..., 2, 2] = (
        2 * (x * z - y * w),
        2 * (y * z + x * w),
        1 - 2 * (x * x + y * y),
    )
    return R


def wrap_angle(theta, period: float = TWO_PI, *, include_upper: bool = False) -> np.ndarray:
    r"""Angles wrapped into one period: :math:`[-\pi, \pi)` by default; same shape as ``theta``.

    .. math::

        \operatorname{wrap}(\theta) = \left((\theta + P/2) \bmod P\right) - P/2
        \in [-P/2, P/2)

    with :math:`P` = ``period`` (:math:`2\pi` for joint angles, :math:`\pi` for the direction of
    an axis). With ``include_upper`` the range is :math:`(-P/2, P/2]` instead, computed as
    :math:`y = \theta \bmod P`, less :math:`P` where :math:`y > P/2`: the range ``atan2`` and
    the closed-form IK return (:math:`\pi` stays :math:`\pi`; its compiled twin is
    :func:`labkit.kinematics.closed_form._wrap`).

    Like numpy's own functions it is elementwise: NaN stays NaN (mask it where it means "no
    solution", as the IK does).

    Parameters
    ----------
    theta : array_like
        Angles (rad), any shape.
    period : float
        Length of the period (rad), > 0.
    include_upper : bool
        Return angles in :math:`(-P/2, P/2]` rather than :math:`[-P/2, P/2)`.

    Returns
    -------
    ndarray (a numpy float for a scalar ``theta``)

    Examples
    --------
    >>> import numpy as np
    >>> wrap_angle([np.pi, -np.pi, 3 * np.pi / 2]) / np.pi
    array([-1. , -1. , -0.5])
    >>> wrap_angle([np.pi, -np.pi, 3 * np.pi / 2], include_upper=True) / np.pi
    array([ 1. ,  1. , -0.5])
    >>> float(wrap_angle(0.75 * np.pi, period=np.pi) / np.pi)   # an axis direction: modulo pi
    -0.25
    """
    if not (np.isfinite(period) and period > 0):
        raise ConfigurationError(f"period must be a finite angle > 0 rad, got {period!r}")
    th = np.asarray(theta, dtype=np.float64)
    if include_upper:
        y = np.mod(th, period)
        return np.where(y > period / 2, y - period, y)[()]
    return (th + period / 2) % period - period / 2
