"""Blobs: each segmented target's area, centre (eq. 29), long-axis orientation and box.

:func:`find_blobs` is the kit's detector. OpenCV does every pixel loop:
:func:`cv2.connectedComponentsWithStats` labels the mask and gives each component's area
and bounding box, then :func:`cv2.moments` runs on each component's bounding-box ROI only
(so the cost is the sum of the boxes, not components x image). The centroid and the
orientation follow from those moments exactly as :mod:`labkit.vision.moments` writes them
(eqs. 27-29), with the ROI's offset added back to the centroid; central moments do not
change under the shift.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from labkit._validate import as_flag, as_scalar
from labkit.errors import ConfigurationError, InvalidImageError
from labkit.vision._image import as_grey
from labkit.vision.moments import axes_from_moments, centroid_from_moments, orientation_from_moments
from labkit.vision.segment import DEFAULT_SEED_RATIO, _connectivity, split_touching

__all__ = ["Blob", "find_blobs", "blobs_from_labels", "marker_pixel"]


@dataclass(frozen=True)
class Blob:
    """One segmented target.

    Attributes
    ----------
    label : int
        Its value in the label image (1..n).
    area : float
        Zeroth moment m00 = number of pixels (eq. 28).
    centroid : (float, float)
        (x, y) in pixels, x the column and y the row (eq. 29).
    orientation : float
        Major-axis angle in radians in (-pi/2, pi/2], from +x towards +y (clockwise on the
        screen). 0.0 for a region without a long axis (disc, square).
    bbox : (int, int, int, int)
        (x, y, width, height) of the bounding box, in pixels.
    major_axis, minor_axis : float
        Full axis lengths of the ellipse with the same second moments, in pixels.
    mu20, mu11, mu02 : float
        Second-order central moments.
    """

    label: int
    area: float
    centroid: tuple[float, float]
    orientation: float
    bbox: tuple[int, int, int, int]
    major_axis: float
    minor_axis: float
    mu20: float
    mu11: float
    mu02: float

    @property
    def elongation(self) -> float:
        """major_axis / minor_axis (inf for a one-pixel-wide line)."""
        return self.major_axis / self.minor_axis if self.minor_axis > 0 else math.inf


def _blob(label: int, m: dict, x0: int, y0: int, bbox) -> Blob | None:
    """A Blob from the moments ``m`` of its bounding-box ROI at (x0, y0): eqs. (27-29)."""
    c = centroid_from_moments(m)
    if c is None:
        return None  # degenerate region: no centroid
    major, minor = axes_from_moments(m)
    return Blob(
        label=int(label),
        area=float(m["m00"]),
        centroid=(c[0] + x0, c[1] + y0),
        orientation=orientation_from_moments(m),
        bbox=tuple(int(v) for v in bbox),
        major_axis=major,
        minor_axis=minor,
        mu20=m["mu20"],
        mu11=m["mu11"],
        mu02=m["mu02"],
    )


def _check_area(min_area, max_area) -> tuple[float, float]:
    """``(min_area, max_area)`` as floats (max_area None: no upper bound, inf)."""
    lo = as_scalar(min_area, "min_area", minimum=0.0)
    hi = math.inf if max_area is None else as_scalar(max_area, "max_area", minimum=0.0)
    if hi < lo:
        raise ConfigurationError(
            f"need 0 <= min_area <= max_area, got {min_area!r} and {max_area!r}"
        )
    return lo, hi


def find_blobs(
    mask,
    min_area: float = 1,
    max_area: float | None = None,
    connectivity: int = 8,
    split: bool = False,
    seed_ratio: float = DEFAULT_SEED_RATIO,
) -> list[Blob]:
    """Find the targets in a binary mask: area, centroid (eq. 29), orientation, box.

    .. math::

        (\\bar x, \\bar y) = (M_{10}/M_{00},\\; M_{01}/M_{00}), \\qquad
        \\theta = \\tfrac12\\operatorname{atan2}(2\\mu_{11},\\; \\mu_{20}-\\mu_{02})

    Parameters
    ----------
    mask : array_like, (H, W) uint8 or bool
        Any non-zero pixel is foreground (e.g. :func:`labkit.vision.pepper_mask`).
    min_area, max_area : float
        Keep components whose pixel count is in [min_area, max_area].
    connectivity : {4, 8}
    split : bool
        Split touching objects with :func:`labkit.vision.split_touching` first.
    seed_ratio : float
        Passed to :func:`~labkit.vision.split_touching` when ``split`` is true.

    Returns
    -------
    list of Blob
        Sorted by label (top-to-bottom, left-to-right scan order); ``[]`` for an empty mask.

    Examples
    --------
    An axis-aligned 21 x 11 rectangle whose centre is pixel (30, 20):

    >>> import numpy as np
    >>> m = np.zeros((40, 60), np.uint8); m[15:26, 20:41] = 255
    >>> [b] = find_blobs(m)
    >>> b.area, b.centroid, b.orientation, b.bbox
    (231.0, (30.0, 20.0), 0.0, (20, 15, 21, 11))
    >>> find_blobs(np.zeros((4, 4), np.uint8))
    []
    """
    m = as_grey(mask, "mask")  # uint8 or bool view: any non-zero pixel is foreground, no copy
    min_area, hi = _check_area(min_area, max_area)
    conn = _connectivity(connectivity)
    if as_flag(split, "split"):
        _, labels = split_touching(m, seed_ratio=seed_ratio, connectivity=conn)
        return blobs_from_labels(labels, min_area=min_area, max_area=max_area)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(m, connectivity=conn, ltype=cv2.CV_32S)
    out = []
    for i, (x, y, w, h, area) in enumerate(stats.tolist()):
        if i == 0:
            continue  # the background
        if area < min_area or area > hi:
            continue
        roi = cv2.compare(labels[y : y + h, x : x + w], i, cv2.CMP_EQ)
        b = _blob(i, cv2.moments(roi, True), x, y, (x, y, w, h))
        if b is not None:
            out.append(b)
    return out


def blobs_from_labels(labels, min_area: float = 1, max_area: float | None = None) -> list[Blob]:
    """Blobs of a label image (0 = background), e.g. from :func:`~labkit.vision.split_touching`.

    Parameters
    ----------
    labels : array_like, (H, W) integer
        Non-negative labels; each positive value is one object (it need not be connected).

    Returns
    -------
    list of Blob, sorted by label.

    Examples
    --------
    >>> import numpy as np
    >>> lab = np.zeros((5, 8), np.int32); lab[1:3, 1:3] = 1; lab[2:5, 5:8] = 7
    >>> [(b.label, b.area, b.centroid) for b in blobs_from_labels(lab)]
    [(1, 4.0, (1.5, 1.5)), (7, 9.0, (6.0, 3.0))]
    """
    if labels is None:
        raise InvalidImageError(
            "labels is None; pass a label image such as split_touching(mask)[1]"
        )
    try:
        lab = np.asarray(labels)
    except (TypeError, ValueError):
        lab = np.asarray(None)
    if lab.dtype.kind not in "iub":
        raise InvalidImageError(f"expected an integer label image, got dtype {lab.dtype}")
    if lab.size and lab.max() > np.iinfo(np.int32).max:
        raise InvalidImageError(
            f"labels go up to {lab.max()}, beyond int32; number the objects 1..n (e.g. "
            "label_components)"
        )
    lab = as_grey(
        lab.astype(np.int32) if lab.dtype != np.int32 else lab, "labels", float_ok=True
    ).astype(np.int32)
    if lab.min(initial=0) < 0:
        raise InvalidImageError(
            "label image has negative values; 0 is background, objects are 1..n"
        )
    min_area, hi = _check_area(min_area, max_area)
    ys, xs = np.nonzero(lab)
    if ys.size == 0:
        return []
    ids = lab[ys, xs]
    order = np.argsort(ids, kind="stable")
    ids, ys, xs = ids[order], ys[order], xs[order]
    starts = np.flatnonzero(np.r_[True, ids[1:] != ids[:-1]])
    x0 = np.minimum.reduceat(xs, starts)
    x1 = np.maximum.reduceat(xs, starts)
    y0 = np.minimum.reduceat(ys, starts)
    y1 = np.maximum.reduceat(ys, starts)
    out = []
    for k, i in enumerate(ids[starts]):
        x, y, w, h = int(x0[k]), int(y0[k]), int(x1[k] - x0[k] + 1), int(y1[k] - y0[k] + 1)
        roi = (lab[y : y + h, x : x + w] == i).view(np.uint8)
        mom = cv2.moments(roi, True)
        if not min_area <= mom["m00"] <= hi:
            continue
        b = _blob(int(i), mom, x, y, (x, y, w, h))
        if b is not None:
            out.append(b)
    return out


def marker_pixel(
    image, colour="red", rgb: bool = False, min_area: float = 4
) -> tuple[float, float] | None:
    """Sub-pixel centre (x, y) of a coloured marker disc or sphere, or ``None`` if unseen.

    The marker is the largest blob of pixels inside the HSV range(s) ``colour`` (a pepper
    colour name or :class:`~labkit.vision.HSVRange` values); its centre is the centroid of
    eq. (29). For a sphere of radius r at depth Z, seen at angle alpha off the optical axis,
    the silhouette centroid is off the projected centre by about ``f (r/Z)^2 tan(alpha)``
    pixels -- negligible for the small markers used in calibration.

    Parameters
    ----------
    image : array_like, (H, W, 3|4) uint8
        BGR, or RGB/RGBA (PyBullet) with ``rgb=True``.

    Examples
    --------
    >>> import numpy as np
    >>> from labkit.vision.synthetic import ellipse_mask
    >>> img = np.full((60, 80, 3), 150, np.uint8)
    >>> img[ellipse_mask((60, 80), (30.25, 20.5), (6, 6)) > 0] = (0, 0, 220)   # red, BGR
    >>> x, y = marker_pixel(img, "red")
    >>> bool(abs(x - 30.25) < 0.2 and abs(y - 20.5) < 0.2)     # a binary disc: ~0.1 px
    True
    """
    from labkit.vision.preprocess import hsv_threshold

    blobs = find_blobs(hsv_threshold(image, colour, rgb=rgb), min_area=min_area)
    if not blobs:
        return None
    return max(blobs, key=lambda b: b.area).centroid
