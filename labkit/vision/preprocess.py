"""Pre-processing: smoothing, colour and grey thresholds, morphological clean-up.

The paper's image chain begins "smoothing, binarisation, multi-object segmentation"
(Section 3, before eq. 27). These are the first two steps, as thin, checked wrappers over
OpenCV, with named parameters instead of magic numbers.

Colour images are OpenCV's BGR order unless ``rgb=True`` (PyBullet and matplotlib give RGB;
PyBullet's RGBA is accepted as is). Masks are uint8 with 0 for background and 255 for
foreground, as :func:`cv2.inRange` gives them; every function that takes a mask also accepts
bool or 0/1 masks.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

import cv2
import numpy as np

from labkit._validate import as_count, as_flag, as_float_array, opencv_errors
from labkit.errors import ConfigurationError, InvalidImageError, LabkitError
from labkit.vision._image import as_any, as_colour, as_grey

__all__ = [
    "HSVRange",
    "PEPPER_HSV",
    "DEFAULT_KERNEL_SIZE",
    "smooth",
    "hsv_threshold",
    "pepper_mask",
    "otsu_threshold",
    "clean_mask",
]

#: Default side (pixels) of the smoothing and morphology kernels.
DEFAULT_KERNEL_SIZE = 5
#: Largest kernel side (pixels) accepted for smoothing and morphology.
MAX_KERNEL_SIZE = 255


@dataclass(frozen=True)
class HSVRange:
    """An inclusive box in OpenCV's HSV space (H in 0..179, S and V in 0..255).

    >>> HSVRange((20, 100, 80), (35, 255, 255)).lower
    (20, 100, 80)
    """

    lower: tuple[int, int, int]
    upper: tuple[int, int, int]

    def __post_init__(self):
        try:
            lo = as_float_array(self.lower, "lower", (3,))
            hi = as_float_array(self.upper, "upper", (3,))
        except LabkitError:
            lo = hi = None
        if lo is None or lo.shape != (3,) or hi.shape != (3,):
            raise ConfigurationError(
                f"HSV bounds need 3 values each, got {self.lower} and {self.upper}"
            )
        if (lo > hi).any() or lo.min() < 0 or hi[0] > 179 or hi[1:].max() > 255:
            raise ConfigurationError(
                f"HSV range {self.lower}..{self.upper} is not 0 <= lower <= upper with H <= 179, "
                "S, V <= 255 (OpenCV's 8-bit HSV); red hue wraps round 0, so give it as two ranges"
            )


#: HSV ranges for the three pepper colours. Red straddles hue 0 and needs two boxes.
#: Saturation and value floors reject the grey table and dark shadows.
PEPPER_HSV: Mapping[str, tuple[HSVRange, ...]] = {
    "red": (HSVRange((0, 100, 60), (10, 255, 255)), HSVRange((170, 100, 60), (179, 255, 255))),
    "yellow": (HSVRange((20, 100, 80), (34, 255, 255)),),
    "green": (HSVRange((40, 80, 40), (85, 255, 255)),),
}


def smooth(
    image, method: str = "gaussian", ksize: int = DEFAULT_KERNEL_SIZE, rgb: bool = False
) -> np.ndarray:
    """Smooth a grey or colour image with a Gaussian or a median filter.

    A Gaussian filter averages away sensor noise; a median filter removes salt-and-pepper
    noise without blurring edges as much. ``ksize`` must be odd.

    Parameters
    ----------
    image : array_like, (H, W) or (H, W, 3|4) uint8
    method : {"gaussian", "median"}
    ksize : int
        Odd kernel side in pixels.
    rgb : bool
        The input is RGB(A); the output is then BGR.

    Examples
    --------
    >>> import numpy as np
    >>> img = np.zeros((9, 9), np.uint8); img[4, 4] = 255       # one hot pixel
    >>> int(smooth(img, "median", 3)[4, 4])                    # the median removes it
    0
    """
    img = as_any(image, "image", rgb=as_flag(rgb, "rgb"))
    if (
        isinstance(ksize, (bool, np.bool_))
        or not isinstance(ksize, (int, np.integer))
        or not 1 <= ksize <= MAX_KERNEL_SIZE
        or ksize % 2 == 0
    ):
        raise ConfigurationError(
            f"ksize must be an odd integer from 1 to {MAX_KERNEL_SIZE}, got {ksize!r}"
        )
    with opencv_errors("smooth the image", InvalidImageError):
        if method == "gaussian":
            return cv2.GaussianBlur(img, (int(ksize), int(ksize)), 0)
        if method == "median":
            return cv2.medianBlur(img, int(ksize))
    raise ConfigurationError(f"method must be 'gaussian' or 'median', got {method!r}")


def _as_ranges(ranges) -> tuple[HSVRange, ...]:
    if isinstance(ranges, HSVRange):
        return (ranges,)
    if isinstance(ranges, str):
        return PEPPER_HSV[_colour_name(ranges)]
    try:
        out = tuple(
            r if isinstance(r, HSVRange) else HSVRange(tuple(r[0]), tuple(r[1])) for r in ranges
        )
    except (TypeError, IndexError, KeyError):
        raise ConfigurationError(
            "ranges must be a pepper colour name, an HSVRange or a sequence of them (or of "
            f"(lower, upper) pairs), got {ranges!r}"
        ) from None
    if not out:
        raise ConfigurationError("give at least one HSV range")
    return out


def _colour_name(colour: str) -> str:
    if not isinstance(colour, str) or colour not in PEPPER_HSV:
        raise ConfigurationError(
            f"unknown pepper colour {colour!r}; choose one of {sorted(PEPPER_HSV)}"
        )
    return colour


def hsv_threshold(
    image, ranges: HSVRange | Sequence[HSVRange] | str, rgb: bool = False, hsv=None
) -> np.ndarray:
    """Binarise a colour image by one or several HSV boxes (their union).

    Parameters
    ----------
    image : array_like, (H, W, 3|4) uint8
        BGR (or RGB/RGBA with ``rgb=True``).
    ranges : HSVRange, sequence of HSVRange, or a pepper colour name
        ``"red"``, ``"yellow"`` or ``"green"`` picks :data:`PEPPER_HSV`.
    hsv : ndarray, optional
        The image already converted with ``cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV)``, to
        threshold several colours without converting each time.

    Returns
    -------
    ndarray, (H, W) uint8
        255 where the pixel is inside any of the boxes, else 0.

    Examples
    --------
    >>> import numpy as np
    >>> img = np.zeros((2, 2, 3), np.uint8); img[0, 0] = (0, 0, 200)     # a red pixel, BGR
    >>> hsv_threshold(img, "red")
    array([[255,   0],
           [  0,   0]], dtype=uint8)
    """
    boxes = _as_ranges(ranges)
    rgb = as_flag(rgb, "rgb")
    if hsv is None:
        bgr = as_colour(image, "image", rgb=rgb)
        hsv = cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV)
    else:
        hsv = as_colour(hsv, "hsv")
    mask = cv2.inRange(hsv, boxes[0].lower, boxes[0].upper)
    for box in boxes[1:]:
        cv2.bitwise_or(mask, cv2.inRange(hsv, box.lower, box.upper), dst=mask)
    return mask


def pepper_mask(
    image, colours: str | Sequence[str] = ("red", "yellow", "green"), rgb: bool = False
) -> np.ndarray:
    """Mask of the pixels of the given pepper colour(s), from :data:`PEPPER_HSV`.

    >>> import numpy as np
    >>> img = np.zeros((1, 3, 3), np.uint8)
    >>> img[0, 0], img[0, 1] = (0, 220, 220), (0, 180, 0)      # yellow, green (BGR)
    >>> pepper_mask(img, "yellow").tolist(), pepper_mask(img).tolist()
    ([[255, 0, 0]], [[255, 255, 0]])
    """
    try:
        names = (colours,) if isinstance(colours, str) else tuple(colours)
    except TypeError:
        names = (colours,)  # not a sequence: _colour_name says what to pass
    boxes = tuple(box for name in names for box in PEPPER_HSV[_colour_name(name)])
    return hsv_threshold(image, boxes, rgb=rgb)


def otsu_threshold(image, invert: bool = False, rgb: bool = False) -> tuple[np.ndarray, float]:
    """Binarise a grey image with Otsu's threshold (the one that best separates two classes).

    A colour image is converted to grey first. ``invert=True`` marks the dark pixels.

    Returns
    -------
    mask : ndarray, (H, W) uint8, 0 or 255
    threshold : float
        The grey level Otsu chose.

    Examples
    --------
    >>> import numpy as np
    >>> img = np.full((4, 4), 30, np.uint8); img[1:3, 1:3] = 200
    >>> mask, t = otsu_threshold(img)
    >>> int(mask.sum() // 255), 30 <= t < 200
    (4, True)
    """
    img = as_any(image, "image", rgb=as_flag(rgb, "rgb"))
    if img.ndim == 3:
        img = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    kind = cv2.THRESH_BINARY_INV if as_flag(invert, "invert") else cv2.THRESH_BINARY
    t, mask = cv2.threshold(img, 0, 255, kind | cv2.THRESH_OTSU)
    return mask, float(t)


_KERNELS: dict[int, np.ndarray] = {}


def _kernel(k: int) -> np.ndarray:
    if k not in _KERNELS:
        _KERNELS[k] = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))
    return _KERNELS[k]


def clean_mask(
    mask, open_size: int = DEFAULT_KERNEL_SIZE, close_size: int = DEFAULT_KERNEL_SIZE
) -> np.ndarray:
    """Morphological clean-up: an opening removes specks, a closing fills small holes.

    Both use an elliptical structuring element; a size of 0 (or 1) skips that step. Features
    thinner than ``open_size`` pixels vanish, so keep it below the smallest target's width.

    Parameters
    ----------
    mask : array_like, (H, W) uint8 or bool
    open_size, close_size : int
        Side of the elliptical kernel for the opening and the closing.

    Returns
    -------
    ndarray, (H, W) uint8, 0 or 255

    Examples
    --------
    >>> import numpy as np
    >>> m = np.zeros((20, 20), np.uint8); m[5:15, 5:15] = 255; m[1, 1] = 255; m[9, 9] = 0
    >>> out = clean_mask(m)
    >>> int(out[1, 1]), int(out[9, 9])       # speck removed, hole filled
    (0, 255)
    """
    m = as_grey(mask, "mask")
    for size, name in ((open_size, "open_size"), (close_size, "close_size")):
        as_count(size, name, MAX_KERNEL_SIZE)
        if not isinstance(size, (int, np.integer)):
            raise ConfigurationError(f"{name} must be a whole number of pixels, got {size!r}")
    if m.max(initial=0) == 1:
        m = m * np.uint8(255)
    if open_size > 1:
        m = cv2.morphologyEx(m, cv2.MORPH_OPEN, _kernel(int(open_size)))
    if close_size > 1:
        m = cv2.morphologyEx(m, cv2.MORPH_CLOSE, _kernel(int(close_size)))
    return m
