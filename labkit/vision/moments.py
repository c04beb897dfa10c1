"""Geometric moments of an image region, written from the paper's eqs. (27)-(29).

The paper finds each workpiece's centre from its raw moments (eq. 27), the zeroth moment
being the region's mass (eq. 28) and the centroid the ratio of first to zeroth moments
(eq. 29); its orientation is the direction of the long axis, which follows from the
second-order central moments. This module writes those sums out in numpy, for reading;
:func:`labkit.vision.find_blobs` lets OpenCV do the same sums quickly, and the tests check
the two agree with :func:`cv2.moments` to 1e-9.

Coordinates are OpenCV's: ``x`` is the column, ``y`` the row, pixel centres sit at integer
coordinates and ``y`` grows downwards, so an angle measured from +x towards +y turns
clockwise on the screen.

.. math::

    M_{pq} = \\sum_x \\sum_y x^p y^q f(x, y) \\quad (27), \\qquad
    M_{00} = \\sum_x \\sum_y f(x, y) \\quad (28), \\qquad
    (\\bar x, \\bar y) = (M_{10}/M_{00},\\; M_{01}/M_{00}) \\quad (29)

References
----------
Du & Xu (2020), eqs. (27)-(29). M.-K. Hu, "Visual pattern recognition by moment
invariants", IRE Trans. Information Theory 8 (1962) 179-187.
"""

from __future__ import annotations

import math

import numpy as np

from labkit._validate import as_flag
from labkit.errors import InvalidImageError
from labkit.vision._image import as_grey

__all__ = [
    "RAW_KEYS",
    "CENTRAL_KEYS",
    "NORMALISED_KEYS",
    "MOMENT_KEYS",
    "M00_EPS",
    "moments",
    "hu_moments",
    "centroid_from_moments",
    "orientation_from_moments",
    "axes_from_moments",
]

#: Raw moment names in cv2.moments' order: (p, q) for ``m{p}{q}``, orders 0 to 3 (eq. 27).
RAW_KEYS = ("m00", "m10", "m01", "m20", "m11", "m02", "m30", "m21", "m12", "m03")
#: Central moment names (orders 2 and 3; mu00 = m00, mu10 = mu01 = 0 are not stored).
CENTRAL_KEYS = ("mu20", "mu11", "mu02", "mu30", "mu21", "mu12", "mu03")
#: Scale-normalised central moment names.
NORMALISED_KEYS = ("nu20", "nu11", "nu02", "nu30", "nu21", "nu12", "nu03")
#: Every key, in the order cv2.moments returns them.
MOMENT_KEYS = RAW_KEYS + CENTRAL_KEYS + NORMALISED_KEYS
#: A region whose mass m00 is below this is empty: no centroid, no orientation.
M00_EPS = 1e-12


def _pq(key: str) -> tuple[int, int]:
    return int(key[-2]), int(key[-1])


def moments(image, binary: bool = False) -> dict[str, float]:
    """Raw, central and normalised moments of an image up to order 3 (paper eq. 27).

    .. math::

        m_{pq} = \\sum_{y}\\sum_{x} x^p y^q f(x, y), \\qquad
        \\mu_{pq} = \\sum_{y}\\sum_{x} (x-\\bar x)^p (y-\\bar y)^q f(x, y), \\qquad
        \\nu_{pq} = \\frac{\\mu_{pq}}{m_{00}^{1 + (p+q)/2}}

    The double sum is two matrix products, ``m[q, p] = Y[q] @ f @ X[p]``, with the rows of
    ``X`` and ``Y`` the powers 0..3 of the column and row coordinates: no loop over pixels.

    Parameters
    ----------
    image : array_like, shape (H, W)
        Grey levels f(x, y) (uint8, bool, int or float; float must be finite). The pixel
        value is the pixel's "mass" (the paper's wording after eq. 27).
    binary : bool
        Count every non-zero pixel as 1, as ``cv2.moments(image, binaryImage=True)``.

    Returns
    -------
    dict
        The same 24 keys as :func:`cv2.moments` (``m00 .. m03``, ``mu20 .. mu03``,
        ``nu20 .. nu03``). An empty image (m00 = 0) gives zero central and normalised
        moments, as OpenCV does.

    Examples
    --------
    A 2 x 3 block of ones whose top-left pixel is at x = 1, y = 2:

    >>> import numpy as np
    >>> f = np.zeros((5, 5), np.uint8); f[2:4, 1:4] = 1
    >>> m = moments(f)
    >>> m["m00"], m["m10"], m["m01"]                 # eq. (28); m10 = 2 * (1 + 2 + 3)
    (6.0, 12.0, 15.0)
    >>> centroid_from_moments(m)                      # eq. (29)
    (2.0, 2.5)
    >>> import cv2
    >>> all(np.isclose(m[k], v) for k, v in cv2.moments(f).items())
    True
    """
    f = as_grey(image, "image", float_ok=True)
    if as_flag(binary, "binary"):
        f = (f != 0).astype(np.float64)
    else:
        f = f.astype(np.float64, copy=False)
    h, w = f.shape
    x = np.arange(w, dtype=np.float64)
    y = np.arange(h, dtype=np.float64)
    powers = np.arange(4)[:, None]
    X = x[None, :] ** powers  # (4, W): x^0 .. x^3
    Y = y[None, :] ** powers  # (4, H)
    raw = Y @ f @ X.T  # raw[q, p] = sum_y sum_x y^q x^p f  (eq. 27)
    out = {k: float(raw[q, p]) for k in RAW_KEYS for p, q in [_pq(k)]}
    m00 = out["m00"]
    if abs(m00) <= M00_EPS:
        out.update({k: 0.0 for k in CENTRAL_KEYS + NORMALISED_KEYS})
        return out
    xbar, ybar = out["m10"] / m00, out["m01"] / m00  # eq. (29)
    Xc = (x - xbar)[None, :] ** powers
    Yc = (y - ybar)[None, :] ** powers
    central = Yc @ f @ Xc.T  # central[q, p] = sum (y-ybar)^q (x-xbar)^p f
    for k in CENTRAL_KEYS:
        p, q = _pq(k)
        mu = float(central[q, p])
        out[k] = mu
        out["nu" + k[2:]] = mu / abs(m00) ** (1.0 + (p + q) / 2.0)  # |m00|: real for any sign
    return out


def _check_mapping(m) -> None:
    try:
        missing = [k for k in ("m00", "m10", "m01") if k not in m]
    except TypeError:
        raise InvalidImageError(
            "expected a moments mapping (from labkit.vision.moments or cv2.moments), "
            f"got {type(m).__name__}"
        ) from None
    if missing:
        raise InvalidImageError(
            f"moments mapping lacks {missing}; compute it with labkit.vision.moments or cv2.moments"
        )


def _value(m, key: str) -> float:
    """``m[key]`` as a finite float, or InvalidImageError."""
    try:
        v = m[key]
    except KeyError:
        raise InvalidImageError(
            f"moments mapping lacks {key!r}; compute it with labkit.vision.moments or cv2.moments"
        ) from None
    if isinstance(v, (bool, np.bool_, str, bytes)) or np.ndim(v) != 0:
        v = None
    try:
        v = float(v)
    except (TypeError, ValueError):
        v = math.nan
    if not math.isfinite(v):
        raise InvalidImageError(
            f"moment {key} = {m[key]!r} is not a finite number; compute the moments with "
            "labkit.vision.moments or cv2.moments"
        )
    return v


def _finite(x, what: str):
    if not np.isfinite(x).all():
        raise InvalidImageError(
            f"{what} overflows for these moments (values too large or m00 too small); compute "
            "them from an image with labkit.vision.moments"
        )
    return x


def centroid_from_moments(m) -> tuple[float, float] | None:
    """Centroid (x̄, ȳ) in pixels from the raw moments (paper eq. 29).

    .. math:: (\\bar x, \\bar y) = (M_{10}/M_{00},\\; M_{01}/M_{00})

    Returns ``None`` for an empty region (|m00| <= :data:`M00_EPS`), whose centroid is undefined.

    >>> centroid_from_moments({"m00": 4.0, "m10": 6.0, "m01": 10.0})
    (1.5, 2.5)
    >>> centroid_from_moments({"m00": 0.0, "m10": 0.0, "m01": 0.0}) is None
    True
    """
    _check_mapping(m)
    m00 = _value(m, "m00")
    if abs(m00) <= M00_EPS:
        return None
    with np.errstate(over="ignore"):
        c = np.float64(_value(m, "m10")) / m00, np.float64(_value(m, "m01")) / m00
    _finite(c, "the centroid")
    return float(c[0]), float(c[1])


def orientation_from_moments(m) -> float | None:
    """Angle of the region's long (major) axis, in radians in (-pi/2, pi/2].

    .. math:: \\theta = \\tfrac12 \\operatorname{atan2}(2\\mu_{11},\\; \\mu_{20} - \\mu_{02})

    measured from the +x axis towards the +y axis of the image (clockwise on the screen,
    since y points down). This is the paper's "direction of the workpiece's long axis";
    it is undefined (returned as 0.0) for a region with no preferred direction
    (a disc, a square: mu20 = mu02 and mu11 = 0), and ``None`` for an empty region.

    >>> round(orientation_from_moments({"m00": 1.0, "m10": 0, "m01": 0,
    ...                                 "mu20": 1.0, "mu02": 1.0, "mu11": 0.5}), 4)
    0.7854
    """
    _check_mapping(m)
    if abs(_value(m, "m00")) <= M00_EPS:
        return None
    mu11, mu20, mu02 = (_value(m, k) for k in ("mu11", "mu20", "mu02"))
    theta = 0.5 * math.atan2(2.0 * (mu11 / 2.0), 0.5 * mu20 - 0.5 * mu02)  # halves: no overflow
    if theta <= -math.pi / 2:
        theta += math.pi
    return theta


def axes_from_moments(m) -> tuple[float, float] | None:
    """Full lengths (major, minor) of the ellipse with the region's second moments, in pixels.

    With :math:`\\lambda_{1,2}` the eigenvalues of the covariance
    :math:`\\begin{pmatrix}\\mu_{20} & \\mu_{11}\\\\ \\mu_{11} & \\mu_{02}\\end{pmatrix}/m_{00}`,
    an ellipse of semi-axes a, b has :math:`\\lambda = a^2/4, b^2/4`, so the full axes are
    :math:`4\\sqrt{\\lambda}`. Their ratio is the elongation.

    >>> axes_from_moments({"m00": 1.0, "m10": 0, "m01": 0,
    ...                    "mu20": 100.0, "mu02": 25.0, "mu11": 0.0})
    (40.0, 20.0)
    """
    _check_mapping(m)
    m00 = _value(m, "m00")
    if abs(m00) <= M00_EPS:
        return None
    with np.errstate(over="ignore", invalid="ignore"):
        a, b, c = (np.float64(_value(m, k)) / m00 for k in ("mu20", "mu11", "mu02"))
        mean, half = 0.5 * a + 0.5 * c, np.hypot(0.5 * a - 0.5 * c, b)
        axes = 4.0 * np.sqrt(max(mean + half, 0.0)), 4.0 * np.sqrt(max(mean - half, 0.0))
    _finite(axes, "the ellipse axes")
    return float(axes[0]), float(axes[1])


def hu_moments(m) -> np.ndarray:
    """Hu's seven invariants from the normalised central moments, shape (7,).

    Invariant to translation, scale and rotation (the seventh changes sign under a
    mirror image), which is why the paper calls the moments "invariant moments"
    (不变矩). The formulas are Hu's (1962), as in :func:`cv2.HuMoments`.

    Parameters
    ----------
    m : mapping
        A result of :func:`moments` (or :func:`cv2.moments`).

    Examples
    --------
    >>> import numpy as np, cv2
    >>> f = np.zeros((40, 40), np.uint8); f[5:15, 3:30] = 1
    >>> np.allclose(hu_moments(moments(f)), cv2.HuMoments(cv2.moments(f)).ravel())
    True
    """
    _check_mapping(m)
    n20, n11, n02 = (np.float64(_value(m, k)) for k in ("nu20", "nu11", "nu02"))
    n30, n21, n12, n03 = (np.float64(_value(m, k)) for k in ("nu30", "nu21", "nu12", "nu03"))
    with np.errstate(over="ignore", invalid="ignore"):
        return _finite(_hu(n20, n11, n02, n30, n21, n12, n03), "Hu's invariants")


def _hu(n20, n11, n02, n30, n21, n12, n03) -> np.ndarray:
    a, b = n30 + n12, n21 + n03
    c, d = n30 - 3 * n12, 3 * n21 - n03
    h = np.empty(7)
    h[0] = n20 + n02
    h[1] = (n20 - n02) ** 2 + 4 * n11**2
    h[2] = c**2 + d**2
    h[3] = a**2 + b**2
    h[4] = c * a * (a**2 - 3 * b**2) + d * b * (3 * a**2 - b**2)
    h[5] = (n20 - n02) * (a**2 - b**2) + 4 * n11 * a * b
    h[6] = d * a * (a**2 - 3 * b**2) - c * b * (3 * a**2 - b**2)
    return h
