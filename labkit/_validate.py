"""Input checks at the public boundary, written once.

Each function takes what a student might pass (a list, an int array, a single pose or a batch)
and returns a float64 array, or raises a :mod:`labkit.errors` error whose message says what to do.
"""

from __future__ import annotations

import numpy as np

from labkit.errors import NonFiniteError, NotARotationError, ShapeError

#: Tolerance on ``|R^T R - I|`` and ``|det R - 1|`` for a matrix to count as a rotation.
ROTATION_TOL = 1e-6


def as_float_array(x, name: str, trailing: tuple[int, ...]) -> np.ndarray:
    """``x`` as a float64 array whose last axes are ``trailing``; NaN and inf are rejected.

    >>> as_float_array([0, 1, 2], "v", (3,)).dtype
    dtype('float64')
    >>> as_float_array([0, 1], "v", (3,))
    Traceback (most recent call last):
    ...
    labkit.errors.ShapeError: expected v of shape (..., 3), got (2,)
    """
    if x is None:
        raise ShapeError(f"expected {name} of shape {_shape_str(trailing)}, got None")
    try:
        arr = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ShapeError(
            f"{name} must be numeric with shape {_shape_str(trailing)}: {exc}"
        ) from None
    k = len(trailing)
    if arr.ndim < k or arr.shape[arr.ndim - k :] != trailing:
        raise ShapeError(f"expected {name} of shape {_shape_str(trailing)}, got {arr.shape}")
    if not np.isfinite(arr).all():
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise NonFiniteError(
            f"{name} contains NaN or infinity (first at index {tuple(int(i) for i in bad)}); "
            "check the values you computed it from"
        )
    return arr


def as_joints(q, n: int = 6, name: str = "q") -> np.ndarray:
    """Joint vector(s) of shape (..., n) as float64."""
    return as_float_array(q, name, (n,))


def as_poses(T, name: str = "T") -> np.ndarray:
    """Homogeneous pose(s) of shape (..., 4, 4), checked to be rigid transforms.

    >>> import numpy as np
    >>> as_poses(np.eye(4)).shape
    (4, 4)
    >>> as_poses(np.diag([1.0, 1.0, -1.0, 1.0]))
    Traceback (most recent call last):
    ...
    labkit.errors.NotARotationError: T[...] is not a rigid transform: det(R) = -1 (a reflection); ...
    """
    arr = as_float_array(T, name, (4, 4))
    flat = arr.reshape(-1, 4, 4)
    R = flat[:, :3, :3]
    bottom_err = np.abs(flat[:, 3, :] - np.array([0.0, 0.0, 0.0, 1.0])).max(axis=-1)
    ortho_err = np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)).max(axis=(-1, -2))
    det = np.linalg.det(R)
    bad = (
        (bottom_err > ROTATION_TOL)
        | (ortho_err > ROTATION_TOL)
        | (np.abs(det - 1.0) > ROTATION_TOL)
    )
    if bad.any():
        i = int(np.argmax(bad))
        idx = np.unravel_index(i, arr.shape[:-2]) if arr.ndim > 2 else ()
        where = f"{name}[{', '.join(str(int(j)) for j in idx)}]" if idx else f"{name}[...]"
        if bottom_err[i] > ROTATION_TOL:
            why = f"its bottom row is not [0, 0, 0, 1] (off by {bottom_err[i]:.3g})"
        elif det[i] < 0:
            why = f"det(R) = {det[i]:.3g} (a reflection)"
        else:
            why = f"R^T R differs from I by {ortho_err[i]:.3g} and det(R) = {det[i]:.6g}"
        raise NotARotationError(
            f"{where} is not a rigid transform: {why}; build poses from rotation matrices "
            "(e.g. labkit.kinematics.pose_from_rotation_translation) or re-orthonormalise R"
        )
    return arr


def _shape_str(trailing: tuple[int, ...]) -> str:
    return "(..., " + ", ".join(map(str, trailing)) + ")"


def as_seed(seed, name: str = "seed") -> int:
    """A random seed as a non-negative int (numpy's generators take no negative seeds).

    >>> as_seed(7)
    7
    >>> as_seed(-1)
    Traceback (most recent call last):
    ...
    labkit.errors.ConfigurationError: seed must be a non-negative integer, got -1; any of 0, 1, 2, ... will do
    """
    from labkit.errors import ConfigurationError

    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ConfigurationError(
            f"{name} must be a non-negative integer, got {seed!r}; any of 0, 1, 2, ... will do"
        )
    return int(seed)
