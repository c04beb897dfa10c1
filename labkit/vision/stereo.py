"""Parallel (rectified) stereo: disparity, depth, triangulation and the depth-error model.

The paper's sweet-pepper robot places "two cameras in parallel" and finds the pepper's
position by stereo vision. With two identical cameras whose optical axes are parallel and
whose centres are ``b`` metres apart along the x axis (a rectified pair), a point at depth Z
appears ``d = u_L - u_R`` pixels further right in the left image than in the right one:

.. math::

    Z = \\frac{f\\,b}{d}, \\qquad X = \\frac{(u_L - c_x) Z}{f}, \\qquad Y = \\frac{(v - c_y) Z}{f_y}

and an error ``dd`` in the disparity becomes a depth error that grows with the square of the
depth,

.. math::

    \\delta Z = \\left|\\frac{\\partial Z}{\\partial d}\\right| \\delta d
    = \\frac{Z^2}{f\\,b}\\,\\delta d

which is why a stereo rig is accurate only near the cameras, and why a wider baseline helps.
Points are returned in the left camera's frame (OpenCV: x right, y down, z forward).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from labkit._validate import (
    as_count,
    as_float_array,
    as_scalar,
    broadcast_lead,
    check_finite_result,
    opencv_errors,
)
from labkit.errors import ConfigurationError, InvalidImageError, ProjectionError
from labkit.vision._image import as_grey
from labkit.vision.camera import MIN_DEPTH, _as_K, pixel_from_normalised

__all__ = [
    "MIN_DISPARITY",
    "depth_from_disparity",
    "disparity_from_depth",
    "depth_error",
    "StereoPair",
]

#: Disparities at or below this (pixels) have no finite depth.
MIN_DISPARITY = 1e-9
#: Shortest baseline (m) accepted: below it f b / d loses all meaning.
MIN_BASELINE = 1e-9
#: Largest disparity search range and block side (pixels) for :meth:`StereoPair.disparity_map`.
MAX_DISPARITY_RANGE = 1024
MAX_BLOCK = 51


def depth_from_disparity(
    disparity, f: float, baseline: float, invalid: float | None = None
) -> np.ndarray:
    """Depth Z = f b / d of disparities d (pixels), vectorised.

    Parameters
    ----------
    disparity : array_like
        ``u_L - u_R`` in pixels; positive for points in front of a rectified pair.
    f : float
        Focal length in pixels.
    baseline : float
        Distance between the camera centres, metres.
    invalid : float, optional
        Value to give pixels whose disparity is <= 0 (no match). By default such a
        disparity raises :class:`~labkit.errors.ProjectionError`, so no infinity or NaN is
        returned silently; pass e.g. ``invalid=0.0`` for a disparity map with holes.

    Examples
    --------
    >>> depth_from_disparity([50.0, 25.0], f=500.0, baseline=0.1)
    array([1., 2.])
    >>> depth_from_disparity([0.0, 10.0], 500.0, 0.1, invalid=0.0)
    array([0., 5.])
    """
    d = as_float_array(disparity, "disparity", (), finite=False)
    f, baseline = _check_fb(f, baseline)
    bad = ~(d > MIN_DISPARITY) | ~np.isfinite(d)  # also catches NaN and infinity
    if bad.any():
        if invalid is None:
            raise ProjectionError(
                f"{int(bad.sum())} disparities are <= 0, NaN or infinite (no match); pass "
                "invalid=<value> to fill them"
            )
        out = np.full(d.shape, as_scalar(invalid, "invalid"))
        out[~bad] = f * baseline / d[~bad]
        return out
    return f * baseline / d


def disparity_from_depth(Z, f: float, baseline: float) -> np.ndarray:
    """Disparity d = f b / Z (pixels) of depths Z (metres), Z > 0.

    >>> disparity_from_depth([2.0, 4.0], 500.0, 0.1)
    array([25. , 12.5])
    """
    f, baseline = _check_fb(f, baseline)
    Z = as_float_array(Z, "Z", ())
    if np.any(Z <= MIN_DEPTH):
        raise ProjectionError(f"depths must be > {MIN_DEPTH:g} m (in front of the cameras)")
    return f * baseline / Z


def depth_error(Z, f: float, baseline: float, disparity_error=1.0) -> np.ndarray:
    """First-order depth error dZ = Z^2 / (f b) * dd of a disparity error dd (pixels).

    >>> float(depth_error(1.0, f=500.0, baseline=0.1, disparity_error=0.5))
    0.01
    """
    f, baseline = _check_fb(f, baseline)
    Z = as_float_array(Z, "Z", ())
    dd = as_float_array(disparity_error, "disparity_error", ())
    broadcast_lead(Z.shape, dd.shape, "Z", "disparity_error")
    return Z**2 / (f * baseline) * dd


def _check_fb(f, baseline) -> tuple[float, float]:
    from labkit.vision.camera import MIN_FOCAL

    try:
        return as_scalar(f, "f", minimum=MIN_FOCAL), as_scalar(
            baseline, "baseline", minimum=MIN_BASELINE
        )
    except ConfigurationError:
        raise ConfigurationError(
            f"focal length and baseline must be positive (f >= {MIN_FOCAL:g} px, baseline >= "
            f"{MIN_BASELINE:g} m), got f={f!r}, baseline={baseline!r}"
        ) from None


@dataclass(frozen=True)
class StereoPair:
    """A rectified parallel stereo pair: two cameras with the same K, ``baseline`` apart in x.

    The right camera's centre is at ``(baseline, 0, 0)`` in the left camera's frame.

    Examples
    --------
    >>> import numpy as np
    >>> pair = StereoPair(np.array([[500.0, 0, 320], [0, 500, 240], [0, 0, 1]]), baseline=0.12)
    >>> uv_l, uv_r = pair.project([0.1, 0.05, 1.5])
    >>> uv_l, uv_r
    (array([353.33333333, 256.66666667]), array([313.33333333, 256.66666667]))
    >>> pair.triangulate(uv_l, uv_r)
    array([0.1 , 0.05, 1.5 ])
    """

    K: np.ndarray
    baseline: float

    def __post_init__(self):
        object.__setattr__(self, "K", _as_K(self.K))
        object.__setattr__(self, "baseline", _check_fb(self.K[0, 0], self.baseline)[1])

    @property
    def f(self) -> float:
        return float(self.K[0, 0])

    @property
    def T_LR(self) -> np.ndarray:
        """Pose of the right camera in the left camera's frame."""
        T = np.eye(4)
        T[0, 3] = self.baseline
        return T

    def project(self, P_L) -> tuple[np.ndarray, np.ndarray]:
        """Pixels (..., 2) in the left and right images of points (..., 3) in the left frame."""
        P = as_float_array(P_L, "P_L", (3,))
        if np.any(P[..., 2] <= MIN_DEPTH):
            raise ProjectionError(f"points must be in front of the cameras (Z > {MIN_DEPTH:g} m)")
        Z = P[..., 2:]
        P_R = P - np.array([self.baseline, 0.0, 0.0])  # the right camera sits at (b, 0, 0)
        return pixel_from_normalised(P[..., :2] / Z, self.K), pixel_from_normalised(
            P_R[..., :2] / Z, self.K
        )

    def triangulate(self, uv_left, uv_right) -> np.ndarray:
        """Points (..., 3) in the left frame from matched pixels (..., 2) of a rectified pair.

        Z from the disparity ``u_L - u_R`` (Z = f b / d), then X and Y by back-projecting
        the left pixel; v is averaged over the two images (they differ only by noise).
        """
        L = as_float_array(uv_left, "uv_left", (2,))
        R = as_float_array(uv_right, "uv_right", (2,))
        broadcast_lead(L.shape[:-1], R.shape[:-1], "uv_left", "uv_right")
        Z = depth_from_disparity(L[..., 0] - R[..., 0], self.f, self.baseline)
        K = self.K
        v = 0.5 * (L[..., 1] + R[..., 1])
        Y = (v - K[1, 2]) * Z / K[1, 1]
        X = (L[..., 0] - K[0, 2] - K[0, 1] * Y / Z) * Z / K[0, 0]
        return check_finite_result(
            np.stack([X, Y, Z], -1), "the triangulated point", "its disparity is too small"
        )

    def depth_error(self, Z, disparity_error=1.0) -> np.ndarray:
        """dZ = Z^2 / (f b) * dd for this pair (see :func:`depth_error`)."""
        return depth_error(Z, self.f, self.baseline, disparity_error)

    def disparity_map(self, left, right, max_disparity: int = 64, block: int = 5) -> np.ndarray:
        """Dense disparity (pixels, float32) of a rectified grey pair by semi-global matching.

        Pixels without a match are 0 (use ``depth_from_disparity(d, invalid=0.0)``).
        ``max_disparity`` is rounded up to a multiple of 16, as :class:`cv2.StereoSGBM` needs.

        >>> import numpy as np
        >>> rng = np.random.default_rng(0)
        >>> right = (rng.random((60, 160)) * 255).astype(np.uint8)
        >>> left = np.roll(right, 12, axis=1)            # everything 12 px to the right
        >>> pair = StereoPair(np.array([[500.0, 0, 80], [0, 500, 30], [0, 0, 1]]), 0.1)
        >>> d = pair.disparity_map(left, right, max_disparity=32)
        >>> float(np.median(d[10:50, 50:150]))
        12.0
        """
        L = as_grey(left, "left")
        R = as_grey(right, "right")
        if L.shape != R.shape:
            raise ConfigurationError(
                f"left and right images differ in size: {L.shape} vs {R.shape}"
            )
        max_disparity = as_count(max_disparity, "max_disparity", MAX_DISPARITY_RANGE, minimum=1)
        block = as_count(block, "block", MAX_BLOCK, minimum=1)
        if block % 2 == 0:
            raise ConfigurationError(f"block must be odd (SGBM's window), got {block}")
        n = int(np.ceil(max_disparity / 16.0)) * 16
        with opencv_errors("match the stereo pair", InvalidImageError):
            sgbm = cv2.StereoSGBM.create(
                minDisparity=0,
                numDisparities=n,
                blockSize=block,
                P1=8 * block * block,
                P2=32 * block * block,
                uniquenessRatio=5,
            )
            d = sgbm.compute(L, R).astype(np.float32) / 16.0
        d[d < 0] = 0.0
        return d
