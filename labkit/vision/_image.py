"""Image checks at the public boundary of :mod:`labkit.vision`, written once.

Every public function of the vision package passes its images through one of these, so a
student who hands in ``None``, an empty array, a float image with NaN or a 4-D stack gets an
:class:`~labkit.errors.InvalidImageError` that says what to pass instead.
"""

from __future__ import annotations

import cv2
import numpy as np

from labkit._validate import MAX_ABS
from labkit.errors import InvalidImageError


def _describe(x) -> str:
    if isinstance(x, np.ndarray):
        return f"an array of shape {x.shape} and dtype {x.dtype}"
    return f"a {type(x).__name__}"


def _as_array(image, name: str) -> np.ndarray:
    if image is None:
        raise InvalidImageError(
            f"{name} is None: the image was not loaded or rendered (cv2.imread returns None "
            "for a wrong path; check the file name or the renderer's output)"
        )
    try:
        arr = np.asarray(image)
    except (TypeError, ValueError) as exc:
        raise InvalidImageError(
            f"{name} must be an array-like image, got {_describe(image)}: {exc}"
        ) from None
    if arr.dtype == object:
        raise InvalidImageError(f"{name} must be a numeric array, got {_describe(image)}")
    if arr.size == 0:
        raise InvalidImageError(
            f"{name} is empty (shape {arr.shape}); pass an image with at least one pixel"
        )
    return arr


def _check_finite(arr: np.ndarray, name: str) -> None:
    if arr.dtype.kind == "f" and not np.isfinite(arr).all():
        r, c = np.argwhere(~np.isfinite(arr))[0][:2]
        raise InvalidImageError(
            f"{name} contains NaN or infinity (first at row {r}, column {c}); "
            "replace them (np.nan_to_num) or mask them out before processing"
        )
    if arr.dtype.kind in "fiu" and arr.size and np.abs(arr).max() > MAX_ABS:
        r, c = np.argwhere(np.abs(arr) > MAX_ABS)[0][:2]
        raise InvalidImageError(
            f"{name} has a pixel value beyond +-{MAX_ABS:.0e} (first at row {r}, column {c}); "
            "scale the image to grey levels (0..255 or 0..1) first"
        )


def as_grey(image, name: str = "image", float_ok: bool = False) -> np.ndarray:
    """A single-channel image: uint8 (or float64 if ``float_ok``), shape (H, W).

    bool masks become uint8 0/1; a (H, W, 1) image is squeezed.

    >>> as_grey(np.zeros((2, 3), bool)).dtype
    dtype('uint8')
    >>> as_grey(np.zeros((2, 3, 3), np.uint8))
    Traceback (most recent call last):
    ...
    labkit.errors.InvalidImageError: expected image to be a single-channel (H, W) image, got an
    array of shape (2, 3, 3) and dtype uint8; convert colour images with
    cv2.cvtColor(..., cv2.COLOR_BGR2GRAY) or threshold them first
    """
    arr = _as_array(image, name)
    if arr.ndim == 3 and arr.shape[2] == 1:
        arr = arr[:, :, 0]
    if arr.ndim != 2:
        raise InvalidImageError(
            f"expected {name} to be a single-channel (H, W) image, got {_describe(arr)}; "
            "convert colour images with "
            "cv2.cvtColor(..., cv2.COLOR_BGR2GRAY) or threshold them first"
        )
    if arr.dtype == np.bool_:
        return arr.view(np.uint8)
    if arr.dtype == np.uint8:
        return arr
    if float_ok and arr.dtype.kind in "fiu":
        out = arr.astype(np.float64, copy=False)
        _check_finite(out, name)
        return out
    raise InvalidImageError(
        f"expected {name} of dtype uint8 or bool, got {arr.dtype}; "
        "scale float images to 0..255 and convert with .astype(np.uint8)"
    )


def as_mask(mask, name: str = "mask") -> np.ndarray:
    """A binary mask as uint8 0/1 (any non-zero pixel is foreground), shape (H, W).

    >>> as_mask(np.array([[0, 255], [3, 0]], np.uint8))
    array([[0, 1],
           [1, 0]], dtype=uint8)
    """
    arr = as_grey(mask, name)
    if arr.dtype == np.uint8 and arr.max(initial=0) > 1:
        return (arr != 0).view(np.uint8)
    return arr


def as_colour(image, name: str = "image", rgb: bool = False) -> np.ndarray:
    """A 3-channel uint8 image in OpenCV's BGR order, shape (H, W, 3).

    ``rgb=True`` says the input is in RGB order (PyBullet, matplotlib) and converts it once.
    A fourth (alpha) channel, as PyBullet's RGBA output has, is dropped.

    >>> rgba = np.zeros((2, 2, 4), np.uint8); rgba[..., 0] = 255   # pure red, RGBA
    >>> as_colour(rgba, rgb=True)[0, 0]
    array([  0,   0, 255], dtype=uint8)
    """
    arr = _as_array(image, name)
    if arr.ndim == 1 and arr.size % 4 == 0:
        raise InvalidImageError(
            f"{name} is flat ({arr.size} values): reshape it to (height, width, 4) first "
            "(PyBullet returns rgbPixels that may need np.reshape(rgb, (h, w, 4)))"
        )
    if arr.ndim != 3 or arr.shape[2] not in (3, 4):
        raise InvalidImageError(
            f"expected {name} to be a colour image "
            f"of shape (H, W, 3) or (H, W, 4), got {_describe(arr)}"
        )
    if arr.dtype != np.uint8:
        if arr.dtype.kind == "f":
            _check_finite(arr, name)
        raise InvalidImageError(
            f"expected {name} of dtype uint8, got {arr.dtype}; "
            "scale to 0..255 and use .astype(np.uint8)"
        )
    if arr.shape[2] == 4:
        code = cv2.COLOR_RGBA2BGR if rgb else cv2.COLOR_BGRA2BGR
        return cv2.cvtColor(np.ascontiguousarray(arr), code)
    if rgb:
        return cv2.cvtColor(np.ascontiguousarray(arr), cv2.COLOR_RGB2BGR)
    return arr


def as_any(image, name: str = "image", rgb: bool = False) -> np.ndarray:
    """A grey (H, W) or BGR (H, W, 3) uint8 image, whichever was given.

    >>> as_any(np.zeros((2, 2), np.uint8)).shape
    (2, 2)
    """
    arr = _as_array(image, name)
    if arr.ndim == 2 or (arr.ndim == 3 and arr.shape[2] == 1):
        return as_grey(arr, name)
    return as_colour(arr, name, rgb=rgb)
