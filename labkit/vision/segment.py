"""Multi-object segmentation: connected components, and splitting objects that touch.

After smoothing and binarisation the paper "divides the image into blocks, one per
workpiece" (multi-object segmentation, before eq. 27). Separate objects are the connected
components of the mask. Two peppers that touch form one component; :func:`split_touching`
separates them with the classic rule a student can check by hand:

1. the distance transform gives each foreground pixel its distance to the background, so
   each object's centre is a ridge top whose height is the object's inscribed radius r;
2. the "sure" seeds are the pixels whose distance is at least ``seed_ratio`` times the
   largest distance in their component; two objects joined by a neck narrower than
   ``2 * seed_ratio * r`` give two seeds;
3. the seeds grow back over the rest of their component, each pixel joining the seed
   nearest to it (a Voronoi split of the component; for objects of similar size it cuts
   along the neck, as a watershed of the distance map would). OpenCV's
   :func:`cv2.watershed` floods by colour differences, not by height, and on a distance
   map it leaks round the objects, so the kit does not use it here.

Touching objects of similar size joined by a neck narrower than their radius are split with
the default ``seed_ratio = 0.6``; a component with one seed is left whole.
"""

from __future__ import annotations

import cv2
import numpy as np

from labkit._validate import as_scalar
from labkit.errors import ConfigurationError
from labkit.vision._image import as_mask

__all__ = ["DEFAULT_SEED_RATIO", "label_components", "split_touching"]

#: Fraction of a component's largest inscribed radius above which a pixel is a seed.
DEFAULT_SEED_RATIO = 0.6


def _connectivity(connectivity: int) -> int:
    if (
        isinstance(connectivity, (bool, np.bool_))
        or not isinstance(connectivity, (int, np.integer))
        or connectivity not in (4, 8)
    ):
        raise ConfigurationError(f"connectivity must be 4 or 8, got {connectivity!r}")
    return int(connectivity)


def label_components(mask, connectivity: int = 8) -> tuple[int, np.ndarray]:
    """Label the connected components of a binary mask.

    Parameters
    ----------
    mask : array_like, (H, W) uint8 or bool; any non-zero pixel is foreground
    connectivity : {4, 8}
        Whether diagonal neighbours belong to the same component.

    Returns
    -------
    n : int
        Number of components, not counting the background.
    labels : ndarray, (H, W) int32
        0 for background, 1..n for the components.

    Examples
    --------
    >>> import numpy as np
    >>> m = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 0]], np.uint8)
    >>> label_components(m, 8)[0], label_components(m, 4)[0]
    (1, 2)
    """
    m = as_mask(mask)
    n, labels = cv2.connectedComponents(
        m, connectivity=_connectivity(connectivity), ltype=cv2.CV_32S
    )
    return int(n - 1), labels


def split_touching(
    mask, seed_ratio: float = DEFAULT_SEED_RATIO, connectivity: int = 8
) -> tuple[int, np.ndarray]:
    """Label a mask's objects, splitting touching ones at the necks of the distance transform.

    Parameters
    ----------
    mask : array_like, (H, W) uint8 or bool
    seed_ratio : float in (0, 1)
        Seeds are the pixels at least ``seed_ratio`` times their component's inscribed
        radius from the background. Smaller values split less, larger values split more
        (and may cut one elongated object into pieces).
    connectivity : {4, 8}

    Returns
    -------
    n : int
        Number of objects.
    labels : ndarray, (H, W) int32
        0 for background, 1..n for the objects. Every foreground pixel gets a label.

    Examples
    --------
    Two discs of radius 20 whose centres are 34 px apart touch; the components say one
    object, the split says two:

    >>> import numpy as np, cv2
    >>> m = np.zeros((60, 100), np.uint8)
    >>> _ = cv2.circle(m, (33, 30), 20, 255, -1); _ = cv2.circle(m, (67, 30), 20, 255, -1)
    >>> label_components(m)[0], split_touching(m)[0]
    (1, 2)
    """
    m = as_mask(mask)
    seed_ratio = as_scalar(seed_ratio, "seed_ratio", above=0.0)
    if not seed_ratio < 1.0:
        raise ConfigurationError(f"seed_ratio must be in (0, 1), got {seed_ratio!r}")
    conn = _connectivity(connectivity)
    m255 = m * np.uint8(255)  # as_mask gives 0/1
    n, comp, stats, _ = cv2.connectedComponentsWithStats(m255, connectivity=conn, ltype=cv2.CV_32S)
    if n <= 1:
        return 0, np.zeros(m.shape, np.int32)
    dist = cv2.distanceTransform(m255, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    # Largest inscribed radius of each component (OpenCV loops over each bounding box).
    radius = np.zeros(n, np.float32)
    for i in range(1, n):
        x, y, w, h = stats[i, :4]
        roi = comp[y : y + h, x : x + w] == i
        radius[i] = dist[y : y + h, x : x + w][roi].max()
    seeds = ((dist >= float(seed_ratio) * radius[comp]) & (comp > 0)).view(np.uint8)
    _, markers = cv2.connectedComponents(seeds, connectivity=8, ltype=cv2.CV_32S)
    # Grow the seeds back over their own component: each pixel joins the nearest seed
    # (cv2.distanceTransformWithLabels gives every pixel the label of its nearest zero pixel).
    out = np.zeros(m.shape, np.int32)
    for i in range(1, n):
        x, y, w, h = stats[i, :4]
        inside = comp[y : y + h, x : x + w] == i
        mk = markers[y : y + h, x : x + w] * inside
        ids = np.unique(mk[mk > 0])
        if ids.size <= 1:
            out[y : y + h, x : x + w][inside] = ids[0] if ids.size else 0
            continue
        src = np.where(mk > 0, 0, 255).astype(np.uint8)
        _, nearest = cv2.distanceTransformWithLabels(
            src, cv2.DIST_L2, cv2.DIST_MASK_PRECISE, labelType=cv2.DIST_LABEL_PIXEL
        )
        # nearest[] numbers the zero (seed) pixels in scan order; map back to seed labels
        seed_rc = np.flatnonzero(src.ravel() == 0)
        lut = np.zeros(int(nearest.max()) + 1, np.int32)
        lut[nearest.ravel()[seed_rc]] = mk.ravel()[seed_rc]
        out[y : y + h, x : x + w][inside] = lut[nearest[inside]]
    markers = out
    # Renumber 1..n in case a seed was lost.
    present = np.unique(markers)
    present = present[present > 0]
    lut = np.zeros(int(markers.max()) + 1, np.int32)
    lut[present] = np.arange(1, present.size + 1, dtype=np.int32)
    return int(present.size), lut[markers]
