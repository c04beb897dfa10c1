"""Checks of notebook 05: the centroid (eqs. 27-29) and the orientation from image moments."""

from __future__ import annotations

import math

import numpy as np

from labkit.checks._core import Case, Mistake, close, close_angles, exercise, run_check
from labkit.vision import centroid_from_moments, moments, orientation_from_moments
from labkit.vision.synthetic import ellipse_mask

__all__ = ["check_centroid", "check_orientation"]

N_CASES = 16
SEED = 5


def _moment_functions() -> list:
    """What centroid must do without: OpenCV's and the kit's moments (NumPy sums are asked)."""
    out = [("labkit.vision.moments", moments), ("centroid_from_moments", centroid_from_moments)]
    try:
        import cv2
    except ImportError:  # without OpenCV there is no cv2.moments to use
        return out
    return out + [("cv2.moments", cv2.moments)]


_MOMENT_FUNCTIONS = _moment_functions()


def _images(seed: int, grey: bool):
    """Ellipses of random size, place and angle, on non-square images (so x and y cannot be
    confused)."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(N_CASES):
        h, w = 60 + int(rng.integers(0, 20)), 90 + int(rng.integers(0, 30))
        a = rng.uniform(8, 16)
        b = a * rng.uniform(0.35, 0.7)
        c = (rng.uniform(a + 2, w - a - 2), rng.uniform(a + 2, h - a - 2))
        ang = rng.uniform(-math.pi / 2, math.pi / 2)
        m = ellipse_mask((h, w), c, (a, b), ang)
        label = (
            f"an ellipse in a {h} x {w} image, centre ~({c[0]:.1f}, {c[1]:.1f}), "
            f"long axis at {ang:.3f} rad"
        )
        if grey and i % 2:
            f = (m > 0) * rng.uniform(
                0.2, 1.0, m.shape
            )  # a grey image: each pixel's value is its mass
            out.append(Case((f,), label.replace("an ellipse", "a grey-level ellipse")))
        else:
            out.append(Case((m,), label + " (mask 0/255)"))
    return out


def centroid_reference(f):
    """Eq. (29): ``(M10 / M00, M01 / M00)`` in pixels, x the column and y the row."""
    return np.array(centroid_from_moments(moments(f)))


def _centroid_with(f, shift=0.0, binary=False, swap=False, divisor=None):
    f = np.asarray(f, float)
    if binary:
        f = (f != 0).astype(float)
    y, x = np.mgrid[: f.shape[0], : f.shape[1]] + shift
    m00 = f.sum() if divisor is None else divisor(f)
    c = np.array([(x * f).sum() / m00, (y * f).sum() / m00])
    return c[::-1] if swap else c


@exercise(
    "05.centroid", "centroid(f): the region's centre (x_bar, y_bar) from moments, eqs. (27)-(29)"
)
def check_centroid(centroid_student, raise_on_fail: bool | None = None):
    """Check ``centroid_student(f) -> (x_bar, y_bar)`` on masks and grey-level images."""
    mistakes = [
        Mistake(
            "x and y swapped: M10 is the sum of x = column index (f[row, col] = f(y, x) in numpy), "
            "so return (M10 / M00, M01 / M00) = (x_bar, y_bar)",
            predict=lambda f: _centroid_with(f, swap=True),
        ),
        Mistake(
            "pixel coordinates start at 0 (pixel centres sit at integers): use np.arange(width), "
            "not 1..width",
            predict=lambda f: _centroid_with(f, shift=1.0),
        ),
        Mistake(
            "pixel centres sit at integers: do not add 0.5 to the coordinates",
            predict=lambda f: _centroid_with(f, shift=0.5),
        ),
        Mistake(
            "f(x, y) is each pixel's mass (eq. 27): weight the coordinates by the pixel values, "
            "do not just count the pixels that are non-zero",
            predict=lambda f: _centroid_with(f, binary=True),
        ),
        Mistake(
            "divide by M00 = the sum of f (eq. 28), not by the number of pixels in the image",
            predict=lambda f: _centroid_with(f, divisor=lambda g: g.size),
        ),
        Mistake(
            "divide by M00 = the sum of f (eq. 28), not by the number of non-zero pixels",
            predict=lambda f: _centroid_with(f, divisor=lambda g: np.count_nonzero(g)),
        ),
    ]
    return run_check(
        "05.centroid",
        centroid_student,
        _images(SEED, grey=True),
        centroid_reference,
        mistakes,
        compare=close(atol=1e-6, rtol=1e-9),
        raise_on_fail=raise_on_fail,
        forbidden=_MOMENT_FUNCTIONS,
    )


def orientation_reference(f):
    """Long-axis angle ``0.5 atan2(2 mu11, mu20 - mu02)``, radians from +x towards +y."""
    return float(orientation_from_moments(moments(f)))


def _raw_orientation(f):
    m = moments(f)
    return 0.5 * math.atan2(2 * m["m11"], m["m20"] - m["m02"])


def _mu(f):
    m = moments(f)
    return m["mu20"], m["mu11"], m["mu02"]


@exercise("05.orientation", "orientation(f): the long-axis angle from the central moments")
def check_orientation(orientation_student, raise_on_fail: bool | None = None):
    """Check ``orientation_student(f) -> theta`` (radians, compared modulo pi) on elongated
    ellipses."""

    def atan_version(f):
        a, b, c = _mu(f)
        return 0.5 * math.atan(2 * b / (a - c))

    mistakes = [
        Mistake(
            "you used raw instead of central moments for the orientation: mu_pq sums (x - x_bar)^p "
            "(y - y_bar)^q f, m_pq sums x^p y^q f and mixes in the position",
            predict=_raw_orientation,
        ),
        Mistake(
            "np.arctan(2 mu11 / (mu20 - mu02)) loses the quadrant: "
            "the angle is off by pi/2 when mu20 < mu02; use 0.5 * np.arctan2(2 mu11, mu20 - mu02)",
            predict=atan_version,
        ),
        Mistake(
            "you forgot the factor 1/2: theta = 0.5 atan2(2 mu11, mu20 - mu02)",
            predict=lambda f: 2 * orientation_reference(f),
        ),
        Mistake(
            "x and y swapped: mu20 sums (x - x_bar)^2 over columns x; "
            "your angle is measured from the y axis",
            predict=lambda f: math.pi / 2 - orientation_reference(f),
        ),
        Mistake(
            "this is the short axis: the long axis is at right angles to it (the eigenvector "
            "of the larger eigenvalue, or 0.5 atan2(2 mu11, mu20 - mu02))",
            predict=lambda f: orientation_reference(f) + math.pi / 2,
        ),
        Mistake(
            "the sign of mu11 is flipped (image y points down: the angle runs from +x towards +y)",
            predict=lambda f: -orientation_reference(f),
        ),
        Mistake(
            "the angle is in radians: do not convert with np.degrees",
            predict=lambda f: math.degrees(orientation_reference(f)),
        ),
    ]
    return run_check(
        "05.orientation",
        orientation_student,
        _images(SEED + 1, grey=False),
        orientation_reference,
        mistakes,
        compare=close_angles(1e-6, period=math.pi),
        raise_on_fail=raise_on_fail,
    )
