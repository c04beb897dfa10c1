r"""Point features and their interaction matrix (Chaumette & Hutchinson 2006, eq. 11).

A 3-D point :math:`P = (X, Y, Z)` in the camera frame C (OpenCV: x right, y down, z forward)
projects to the normalised image point :math:`x = X/Z,\ y = Y/Z` and to the pixel
:math:`u = f_x x + s\,y + c_x,\ v = f_y y + c_y`. When the camera moves with the twist
:math:`v_c = (v, \omega)` (linear and angular velocity of the camera, expressed in C) in front
of a still point, the image point moves as :math:`\dot x = L_x v_c` with

.. math::

    L_x = \begin{pmatrix}
        -1/Z & 0 & x/Z & x y & -(1 + x^2) & y \\
        0 & -1/Z & y/Z & 1 + y^2 & -x y & -x
    \end{pmatrix}

and the pixel as :math:`\dot u = K_{2\times2} L_x v_c` with
:math:`K_{2\times2} = \begin{pmatrix} f_x & s \\ 0 & f_y \end{pmatrix}`. For N points the
matrices stack into a :math:`2N \times 6` matrix; with N >= 4 coplanar points in general
position (e.g. the corners of a square) the six degrees of freedom are determined.

Shapes. ``xy`` is ``(..., N, 2)``, ``Z`` ``(..., N)``, the stacked matrix ``(..., 2N, 6)``
with rows ``(x_0, y_0, x_1, y_1, ...)``, the same order as ``xy.reshape(..., 2N)``.

References
----------
F. Chaumette, S. Hutchinson, "Visual servo control, Part I: Basic approaches", *IEEE Robotics &
Automation Magazine* 13(4), 2006, eqs. (10)-(11).
"""

from __future__ import annotations

import numpy as np

from labkit._validate import MAX_LENGTH, as_float_array, as_scalar
from labkit.errors import ConfigurationError, ProjectionError, ShapeError
from labkit.vision.camera import (
    normalised_from_pixel,
    pixel_from_normalised,
)  # one K map for the kit, skew included

__all__ = [
    "interaction_matrix",
    "pixel_interaction_matrix",
    "square_target",
    "normalised_from_pixel",
    "pixel_from_normalised",
]

#: Depths at or below this (metres) make the interaction matrix meaningless (point behind C).
MIN_FEATURE_DEPTH = 1e-6


def check_depths(Z, name: str = "Z") -> np.ndarray:
    """Depths (any shape) as float64: finite and > :data:`MIN_FEATURE_DEPTH` (metres), else a
    :class:`~labkit.errors.ProjectionError` (a point at or behind the camera has no feature)."""
    Z = as_float_array(Z, name, (), finite=False)
    if not np.isfinite(Z).all() or np.any(Z <= MIN_FEATURE_DEPTH):
        worst = np.min(Z) if Z.size and not np.isnan(Z).any() else float("nan")
        raise ProjectionError(
            f"{name} must be finite and > 0 (points in front of the camera), got min "
            f"{worst:.3g}; a point behind the camera has no image feature"
        )
    return as_float_array(Z, name, ())  # the magnitude check


def _check_depth(Z, shape) -> np.ndarray:
    Z = check_depths(Z)
    try:
        Z = np.broadcast_to(Z, shape)
    except ValueError:
        raise ShapeError(
            f"expected Z broadcastable to the {shape} points, got shape {Z.shape}"
        ) from None
    return Z


def interaction_matrix(xy, Z) -> np.ndarray:
    r"""Stacked interaction matrix :math:`L_x` of normalised image points, C&H 2006 eq. (11).

    Parameters
    ----------
    xy : array_like, shape (..., N, 2)
        Normalised coordinates :math:`(X/Z, Y/Z)`.
    Z : array_like, shape (..., N) or broadcastable (a scalar for a constant depth)
        Depth of each point in the camera frame, metres, > 0.

    Returns
    -------
    L : ndarray, shape (..., 2N, 6)
        :math:`\dot s = L v_c` for the camera twist :math:`v_c = (v, \omega)` in the camera frame.

    Examples
    --------
    A point on the optical axis 2 m away moves at -1/Z = -0.5 per m/s of sideways motion,
    and not at all for motion along the axis:

    >>> import numpy as np
    >>> L = interaction_matrix([[0.0, 0.0]], 2.0)
    >>> L
    array([[-0.5,  0. ,  0. ,  0. , -1. ,  0. ],
           [ 0. , -0.5,  0. ,  1. ,  0. ,  0. ]])
    """
    xy = as_float_array(xy, "xy", (2,))
    if xy.ndim < 2:
        raise ShapeError(f"expected xy of shape (..., N, 2), got {xy.shape}")
    Z = _check_depth(Z, xy.shape[:-1])
    x, y = xy[..., 0], xy[..., 1]
    iz = 1.0 / Z
    zero = np.zeros_like(x)
    row_x = np.stack([-iz, zero, x * iz, x * y, -(1.0 + x * x), y], axis=-1)
    row_y = np.stack([zero, -iz, y * iz, 1.0 + y * y, -x * y, -x], axis=-1)
    L = np.stack([row_x, row_y], axis=-2)  # (..., N, 2, 6)
    return L.reshape(xy.shape[:-2] + (2 * xy.shape[-2], 6))


def pixel_interaction_matrix(uv, Z, K) -> np.ndarray:
    r"""Stacked interaction matrix of pixel points, :math:`L_u = K_{2\times2} L_x`, shape
    (..., 2N, 6).

    ``uv`` (..., N, 2) are pixels without lens distortion, ``K`` the 3 x 3 intrinsics the
    controller believes (an error in K is an error in :math:`L_u`).

    Examples
    --------
    >>> import numpy as np
    >>> K = np.array([[500.0, 0, 320], [0, 500.0, 240], [0, 0, 1]])
    >>> Lu = pixel_interaction_matrix([[320.0, 240.0]], 2.0, K)
    >>> Lu[:, :3]
    array([[-250.,    0.,    0.],
           [   0., -250.,    0.]])
    """
    K = as_float_array(K, "K", (3, 3))
    xy = normalised_from_pixel(uv, K)
    L = interaction_matrix(xy, Z)
    shape = L.shape
    Lr = L.reshape(shape[:-2] + (shape[-2] // 2, 2, 6))
    A = K[:2, :2]
    return np.einsum("ij,...jk->...ik", A, Lr).reshape(shape)


def square_target(side: float = 0.05) -> np.ndarray:
    """Corners (4, 3) of a square of ``side`` metres in its own frame O (z = 0 plane, centred).

    The order is the one OpenCV's ``SOLVEPNP_IPPE_SQUARE`` expects: (-s, s), (s, s), (s, -s),
    (-s, -s) with s = side / 2.

    >>> square_target(0.1)
    array([[-0.05,  0.05,  0.  ],
           [ 0.05,  0.05,  0.  ],
           [ 0.05, -0.05,  0.  ],
           [-0.05, -0.05,  0.  ]])
    """
    try:
        side = as_scalar(side, "side", above=0.0, maximum=MAX_LENGTH)
    except ConfigurationError:
        raise ConfigurationError(f"the square's side must be > 0 m, got {side!r}") from None
    s = side / 2.0
    return np.array([[-s, s, 0.0], [s, s, 0.0], [s, -s, 0.0], [-s, -s, 0.0]])
