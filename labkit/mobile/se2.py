"""Planar poses (SE(2)) as ``(x, y, theta)`` vectors: compose, invert, move points.

The mobile platform lives in the floor's plane, so its poses are three numbers rather than the
4x4 matrices of the arm. ``pose_AB`` is the pose of frame B in frame A (the kit's ``T_AB``
convention, :mod:`labkit.kinematics`), so ``compose(pose_AB, pose_BC) == pose_AC``. Every
function works on leading axes: ``(..., 3)`` poses, ``(..., 2)`` points; angles are wrapped into
``[-pi, pi)`` with :func:`labkit.kinematics.rotations.wrap_angle`.

.. math::

    \\mathbf{p}_A = R(\\theta_{AB})\\,\\mathbf{p}_B + \\mathbf{t}_{AB}, \\qquad
    \\theta_{AC} = \\theta_{AB} + \\theta_{BC}

>>> import numpy as np
>>> pose_AB = np.array([1.0, 0.0, np.pi / 2])
>>> compose(pose_AB, [1.0, 0.0, 0.0]).round(12)
array([1.        , 1.        , 1.57079633])
>>> compose(pose_AB, inverse(pose_AB)).round(12) + 0.0
array([0., 0., 0.])
"""

from __future__ import annotations

import numpy as np

from labkit.kinematics.rotations import wrap_angle

__all__ = ["compose", "inverse", "relative", "points_to", "Pose2D"]

#: A planar pose ``(x, y, theta)`` in metres and radians, shape ``(..., 3)``.
Pose2D = np.ndarray


def compose(pose_AB, pose_BC) -> Pose2D:
    """``pose_AC`` from ``pose_AB`` and ``pose_BC`` (broadcast over leading axes)."""
    a = np.asarray(pose_AB, dtype=np.float64)
    b = np.asarray(pose_BC, dtype=np.float64)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    x = a[..., 0] + c * b[..., 0] - s * b[..., 1]
    y = a[..., 1] + s * b[..., 0] + c * b[..., 1]
    return np.stack([x, y, wrap_angle(a[..., 2] + b[..., 2])], axis=-1)


def inverse(pose_AB) -> Pose2D:
    """``pose_BA`` from ``pose_AB``."""
    a = np.asarray(pose_AB, dtype=np.float64)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    x = -c * a[..., 0] - s * a[..., 1]
    y = s * a[..., 0] - c * a[..., 1]
    return np.stack([x, y, wrap_angle(-a[..., 2])], axis=-1)


def relative(pose_AB, pose_AC) -> Pose2D:
    """``pose_BC``: frame C seen from frame B, both given in A (an odometry increment)."""
    return compose(inverse(pose_AB), pose_AC)


def points_to(pose_AB, points_B) -> np.ndarray:
    """Points given in frame B, expressed in frame A: ``(..., 2)``.

    ``pose_AB`` of shape ``(3,)`` moves a ``(N, 2)`` array; ``(P, 3)`` poses with ``(P, 1, 2)``
    or ``(N, 2)`` points broadcast to ``(P, N, 2)`` (every particle's view of one scan).
    """
    a = np.asarray(pose_AB, dtype=np.float64)
    p = np.asarray(points_B, dtype=np.float64)
    if a.ndim > 1 and p.ndim == 2:
        a = a[..., None, :]
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    x = a[..., 0] + c * p[..., 0] - s * p[..., 1]
    y = a[..., 1] + s * p[..., 0] + c * p[..., 1]
    return np.stack([x, y], axis=-1)
