"""Input checks at the public boundary, written once.

Each function takes what a student might pass (a list, an int array, a single pose or a batch)
and returns a float64 array, or raises a :mod:`labkit.errors` error whose message says what to do.
"""

from __future__ import annotations

import numpy as np

from labkit.errors import NonFiniteError, NotARotationError, OutOfRangeError, ShapeError

#: Tolerance on ``|R^T R - I|`` and ``|det R - 1|`` for a matrix to count as a rotation.
ROTATION_TOL = 1e-6
#: Largest magnitude of a number the kit accepts (metres, pixels, radians, pixels per metre...):
#: far beyond any lab quantity, and small enough that products of a few such numbers stay
#: finite in float64 (1e15 m is 100 times the distance to the Sun; float64 spaces numbers there
#: 0.125 apart).
MAX_ABS = 1e15
#: Longest link length (m) of an arm the kit builds (and largest DH entry): a teaching arm.
MAX_LENGTH = 100.0


def as_float_array(
    x, name: str, trailing: tuple[int, ...], finite: bool = True, max_abs: float | None = MAX_ABS
) -> np.ndarray:
    """``x`` as a float64 array whose last axes are ``trailing``; NaN and inf are rejected
    (unless ``finite=False``: for callers that check finiteness later, in a compiled kernel),
    and so are values beyond ``max_abs`` in magnitude (:class:`~labkit.errors.OutOfRangeError`).

    >>> as_float_array([0, 1, 2], "v", (3,)).dtype
    dtype('float64')
    >>> as_float_array([0, 1], "v", (3,))
    Traceback (most recent call last):
    ...
    labkit.errors.ShapeError: expected v of shape (..., 3), got (2,)
    """
    if x is None:
        raise ShapeError(f"expected {name} of shape {_shape_str(trailing)}, got None")
    kind = x.dtype.kind if isinstance(x, np.ndarray) else _kind(x)
    if kind in "USVcmM":
        raise ShapeError(
            f"{name} must be numeric (real numbers) of shape {_shape_str(trailing)}, got "
            f"{_dtype_words(kind)}; convert it first (e.g. float(s), or z.real for complex)"
        )
    try:
        arr = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ShapeError(
            f"{name} must be numeric with shape {_shape_str(trailing)}: {exc}"
        ) from None
    k = len(trailing)
    if arr.ndim < k or arr.shape[arr.ndim - k :] != trailing:
        raise ShapeError(f"expected {name} of shape {_shape_str(trailing)}, got {arr.shape}")
    if not finite or not arr.size:
        return arr
    if np.abs(arr).max() <= (np.inf if max_abs is None else max_abs):  # one pass; NaN fails
        return arr
    if not np.isfinite(arr).all():
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise NonFiniteError(
            f"{name} contains NaN or infinity (first at index {tuple(int(i) for i in bad)}); "
            "check the values you computed it from"
        )
    if max_abs is not None:
        bad = np.argwhere(np.abs(arr) > max_abs)[0]
        raise OutOfRangeError(
            f"{name} contains {arr[tuple(bad)]:.3g} (first at index {tuple(int(i) for i in bad)}), "
            f"beyond +-{max_abs:.0e}: the kit works in metres, pixels and radians; check the units"
        )
    return arr


def _kind(x) -> str:
    """numpy's dtype kind of ``x`` ('O' for what numpy cannot make an array of)."""
    try:
        return np.asarray(x).dtype.kind
    except (TypeError, ValueError):  # ragged lists
        return "O"


def _dtype_words(kind: str) -> str:
    return {
        "U": "text",
        "S": "bytes",
        "V": "raw records",
        "c": "complex numbers",
        "m": "time deltas",
        "M": "dates",
    }[kind]


def as_flag(x, name: str) -> bool:
    """A yes/no option as a bool: ``True``, ``False`` (numpy bools, 0 and 1 accepted).

    >>> as_flag(1, "tool")
    True
    >>> as_flag("yes", "tool")
    Traceback (most recent call last):
    ...
    labkit.errors.ConfigurationError: tool must be True or False, got 'yes'
    """
    from labkit.errors import ConfigurationError

    if isinstance(x, (bool, np.bool_)) or (isinstance(x, (int, np.integer)) and x in (0, 1)):
        return bool(x)
    raise ConfigurationError(f"{name} must be True or False, got {x!r}")


def as_rotations(R, name: str = "R") -> np.ndarray:
    """Rotation matrix (matrices) of shape (..., 3, 3), checked: :math:`R^T R = I`, det R = 1.

    >>> as_rotations(np.eye(3)).shape
    (3, 3)
    >>> as_rotations(2 * np.eye(3))
    Traceback (most recent call last):
    ...
    labkit.errors.NotARotationError: R[...] is not a rotation: R^T R differs from I by 3 ...
    """
    arr = as_float_array(R, name, (3, 3))
    flat = arr.reshape(-1, 3, 3)
    with np.errstate(over="ignore", invalid="ignore"):
        ortho_err = np.abs(np.swapaxes(flat, -1, -2) @ flat - np.eye(3)).max(axis=(-1, -2))
        det = np.linalg.det(flat)
    bad = ~(ortho_err <= ROTATION_TOL) | ~(np.abs(det - 1.0) <= ROTATION_TOL)
    if bad.any():
        i = int(np.argmax(bad))
        idx = np.unravel_index(i, arr.shape[:-2]) if arr.ndim > 2 else ()
        where = f"{name}[{', '.join(str(int(j)) for j in idx)}]" if idx else f"{name}[...]"
        raise NotARotationError(
            f"{where} is not a rotation: R^T R differs from I by {ortho_err[i]:.3g} and "
            f"det(R) = {det[i]:.6g}; build it from an axis and angle "
            "(labkit.kinematics.matrix_from_rotvec) or re-orthonormalise it"
        )
    return arr


def check_finite_result(arr, what: str, hint: str) -> np.ndarray:
    """``arr`` if every value is finite, else a :class:`~labkit.errors.NonFiniteError` saying
    that ``what`` overflowed and ``hint`` (what to pass instead): the kit never returns NaN or
    infinity from finite input.

    >>> check_finite_result(np.array([1.0, np.inf]), "the inverse", "pass smaller translations")
    Traceback (most recent call last):
    ...
    labkit.errors.NonFiniteError: the inverse is not finite (the inputs are too large to ...
    """
    if not np.isfinite(arr).all():
        raise NonFiniteError(
            f"{what} is not finite (the inputs are too large to compute it in float64); {hint}"
        )
    return arr


def as_joints(q, n: int = 6, name: str = "q") -> np.ndarray:
    """Joint vector(s) of shape (..., n) as float64."""
    return as_float_array(q, name, (n,))


def as_poses(T, name: str = "T", max_abs: float | None = MAX_ABS) -> np.ndarray:
    """Homogeneous pose(s) of shape (..., 4, 4), checked to be rigid transforms.

    >>> import numpy as np
    >>> as_poses(np.eye(4)).shape
    (4, 4)
    >>> as_poses(np.diag([1.0, 1.0, -1.0, 1.0]))
    Traceback (most recent call last):
    ...
    labkit.errors.NotARotationError: T[...] is not a rigid transform: det(R) = -1 ...
    """
    arr = as_float_array(T, name, (4, 4), max_abs=max_abs)
    flat = arr.reshape(-1, 4, 4)
    R = flat[:, :3, :3]
    bottom_err = np.abs(flat[:, 3, :] - np.array([0.0, 0.0, 0.0, 1.0])).max(axis=-1)
    with np.errstate(over="ignore", invalid="ignore"):  # huge entries: inf or NaN, refused below
        ortho_err = np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)).max(axis=(-1, -2))
        det = np.linalg.det(R)
    bad = (
        ~(bottom_err <= ROTATION_TOL)
        | ~(ortho_err <= ROTATION_TOL)
        | ~(np.abs(det - 1.0) <= ROTATION_TOL)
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
    labkit.errors.ConfigurationError: seed must be a non-negative integer, got -1; ...
    """
    from labkit.errors import ConfigurationError

    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ConfigurationError(
            f"{name} must be a non-negative integer, got {seed!r}; any of 0, 1, 2, ... will do"
        )
    return int(seed)


#: Largest count of samples, poses or points a function allocates for from an argument
#: (10^7 joint vectors are 480 MB): beyond it the argument is refused, not a MemoryError.
MAX_BATCH = 10_000_000


def as_count(n, name: str = "n", maximum: int = MAX_BATCH, minimum: int = 0) -> int:
    """A count (a whole number from ``minimum`` to ``maximum``) as an int.

    >>> as_count(3.0)
    3
    >>> as_count(-1)
    Traceback (most recent call last):
    ...
    labkit.errors.ConfigurationError: n must be a whole number from 0 to 10000000, got -1
    """
    from labkit.errors import ConfigurationError

    ok = not isinstance(n, (bool, np.bool_)) and isinstance(
        n, (int, np.integer, float, np.floating)
    )
    if ok and isinstance(n, (float, np.floating)):
        ok = bool(np.isfinite(n)) and float(n).is_integer()
    if not ok or not minimum <= n <= maximum:
        raise ConfigurationError(
            f"{name} must be a whole number from {minimum} to {maximum}, got {n!r}"
        )
    return int(n)


def as_scalar(
    x,
    name: str,
    *,
    minimum: float | None = None,
    above: float | None = None,
    maximum: float | None = None,
) -> float:
    """A finite real number as a float, optionally ``>= minimum``, ``> above``, ``<= maximum``.

    >>> as_scalar(2, "f", above=0.0)
    2.0
    >>> as_scalar(float("nan"), "f", above=0.0)
    Traceback (most recent call last):
    ...
    labkit.errors.ConfigurationError: f must be a finite number > 0, got nan
    """
    from labkit.errors import ConfigurationError

    want = "a finite number" + "".join(
        f" {op} {bound:g}"
        for op, bound in ((">=", minimum), (">", above), ("<=", maximum))
        if bound is not None
    )
    try:
        if isinstance(x, (bool, np.bool_, str, bytes)) or np.ndim(x) != 0:
            raise TypeError
        v = float(x)
    except (TypeError, ValueError):
        raise ConfigurationError(f"{name} must be {want}, got {x!r}") from None
    if np.isfinite(v) and abs(v) > MAX_ABS:
        raise OutOfRangeError(
            f"{name} = {v:.3g} is beyond +-{MAX_ABS:.0e}: the kit works in metres, pixels and "
            "radians; check the units"
        )
    if (
        not np.isfinite(v)
        or (minimum is not None and v < minimum)
        or (above is not None and not v > above)
        or (maximum is not None and v > maximum)
    ):
        raise ConfigurationError(f"{name} must be {want}, got {v!r}")
    return v


def broadcast_lead(a: tuple, b: tuple, a_name: str, b_name: str) -> tuple:
    """The broadcast of two leading shapes, or a :class:`~labkit.errors.ShapeError` naming both.

    >>> broadcast_lead((5,), (), "the poses", "q_ref")
    (5,)
    >>> broadcast_lead((5,), (3,), "the poses", "q_ref")
    Traceback (most recent call last):
    ...
    labkit.errors.ShapeError: the poses (leading shape (5,)) and q_ref (leading shape (3,)) ...
    """
    try:
        return tuple(np.broadcast_shapes(tuple(a), tuple(b)))
    except ValueError:
        raise ShapeError(
            f"{a_name} (leading shape {tuple(a)}) and {b_name} (leading shape {tuple(b)}) do not "
            "broadcast; pass one of them for all, or as many of each"
        ) from None


class opencv_errors:
    """Context manager that turns an OpenCV ``cv2.error`` into a typed kit error.

    The kit checks its inputs before calling OpenCV; this is the one place where whatever
    OpenCV still refuses becomes ``error`` (a :class:`~labkit.errors.LabkitError`) with the
    action that failed, OpenCV's own reason and ``hint``.

    >>> import cv2, numpy as np
    >>> from labkit.errors import InvalidImageError
    >>> with opencv_errors("convert the image", InvalidImageError, "pass a BGR image"):
    ...     cv2.cvtColor(np.zeros((2, 2, 2), np.uint8), cv2.COLOR_BGR2GRAY)
    Traceback (most recent call last):
    ...
    labkit.errors.InvalidImageError: OpenCV could not convert the image (...); pass a BGR image
    """

    def __init__(self, what: str, error=None, hint: str = "check the inputs' shapes and values"):
        from labkit.errors import LabkitError

        self.what, self.error, self.hint = what, error or LabkitError, hint

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        import cv2

        if exc_type is not None and issubclass(exc_type, cv2.error):
            reason = (getattr(exc, "err", "") or str(exc)).strip().splitlines()[0]
            raise self.error(f"OpenCV could not {self.what} ({reason}); {self.hint}") from None
        return False


#: Relative size of the second singular value of a point set below which it is on a line.
COLLINEAR_TOL = 1e-9


def point_spread(points) -> np.ndarray:
    """Singular values of the centred point set (n, d), largest first: how far it spans."""
    points = np.asarray(points, np.float64)
    return np.linalg.svd(points - points.mean(axis=0), compute_uv=False)


def collinear(points, tol: float = COLLINEAR_TOL) -> bool:
    """True if the points (n, d) are coincident or on one line (to ``tol`` relative).

    >>> collinear([[0, 0], [1, 1], [2, 2]]), collinear([[0, 0], [1, 0], [0, 1]])
    (True, False)
    """
    sv = point_spread(points)
    return bool(sv.size < 2 or sv[0] <= 0 or sv[1] <= tol * sv[0])
