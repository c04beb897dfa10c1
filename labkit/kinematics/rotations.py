r"""Rotation vectors (axis times angle): the exponential and logarithm maps of SO(3).

Vectorised numpy over leading axes. Used for orientation errors (numeric IK, servoing) and for
interpolating orientations.
"""

from __future__ import annotations

import numpy as np

from labkit._validate import as_float_array, as_rotations
from labkit.errors import ShapeError

__all__ = ["matrix_from_rotvec", "rotvec_from_matrix", "angle_between"]

#: Below this angle (rad) the series expansions are used instead of the closed forms.
SMALL_ANGLE = 1e-6
#: Within this of pi the axis is read from the symmetric part of R.
NEAR_PI = 1e-4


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
            f"R_a of shape {R_a.shape} and R_b of shape {R_b.shape} do not broadcast: pass one rotation "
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
