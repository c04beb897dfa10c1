"""The greenhouse robot's vision: peppers and their stems from a parallel stereo pair.

Section 3.1-3.2: two colour cameras side by side find the pepper's position by stereo vision. Per
image the chain of section 3.2 (smooth, binarise one HSV range per pepper colour, clean up, split
into regions, moments for the centroid, eq. 29); then the regions of one colour are matched between
the left and the right image (a rectified pair: a point appears on the same row in both, shifted by
the disparity ``d = u_L - u_R``), and the centroids triangulated, ``Z = f b / d``
(:class:`labkit.vision.StereoPair`).

The stem is not segmented (it has the plant's colour, like the leaves): it is taken
:data:`STEM_ABOVE_TOP` above the top of the pepper's region, on the column of the region's top. A
pepper whose top may be hidden -- plant-coloured pixels (a leaf) against the upper part of its
outline, a region too short for a whole pepper, a top off the body's axis, or a region cut by the
image border -- is flagged: its stem cannot be trusted. The two cameras look from 80 mm apart: a top
hidden in the left image but whole in the right one is taken from the right one (shifted by the
disparity). A pepper whose lower part one camera cannot see (its two regions share their top row and
width, not their area; or their bottom row) is matched on that end, and its depth taken from that
end's disparity.

It knows the cameras' intrinsics and baseline (the datasheet and the drawing): nothing of the
simulated world.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from labkit.sim.greenhouse.layout import PLANT_HSV
from labkit.vision import (
    PEPPER_HSV,
    PinholeCamera,
    StereoPair,
    blobs_from_labels,
    clean_mask,
    hsv_threshold,
    label_components,
    smooth,
)

__all__ = ["StereoPepper", "StereoVision", "STEM_ABOVE_TOP", "match_rows"]

#: Where the pruner should close (m above the top of the pepper's region): the peduncle's middle.
STEM_ABOVE_TOP = 0.014
#: Smallest region (pixels) taken for a pepper, and the row mismatch (pixels) of a stereo match.
MIN_AREA = 120
ROW_TOLERANCE = 6.0
#: A whole pepper's length and width (m); shorter regions are partly hidden.
PEPPER_LENGTH = (0.100, 0.150)
PEPPER_WIDTH = (0.042, 0.075)
#: Fraction of the top rows of a region that make its "top band" (for the stem's column).
TOP_BAND = 0.12
#: Plant-coloured structures wider than this (m) are leaves (stems are thinner).
LEAF_MIN_WIDTH = 0.028
#: Leaf pixels on more than this fraction of the ring around the upper part flag a leaf.
MAX_PLANT_RING = 0.45
#: Outer and inner offsets (pixels) of that ring, and the half-width (as a fraction of the region's
#: width) of the column above the top where the peduncle itself is expected (not a leaf).
RING_PX = 6
RING_GAP = 2
PEDUNCLE_STRIP = 0.28


@dataclass(frozen=True)
class _Region:
    colour: str
    area: float
    centroid: tuple[float, float]
    bbox: tuple[int, int, int, int]
    top: tuple[float, float]  # (u, v) of the region's top (column of its top band, first row)
    bottom: tuple[float, float]  # (u, v) of its bottom (column of its bottom band, last row)
    axis_u: float  # column of the body's axis (middle rows)
    width_px: float
    height_px: float
    own: np.ndarray  # the region's mask in its padded box
    origin: tuple[int, int]  # that box's top-left pixel
    on_border: bool


#: Rows (pixels) by which the tops of one pepper's two regions may differ.
TOP_ROW_TOLERANCE = 2.0


def _one_side_hidden(a: _Region, b: _Region) -> str:
    """``"top"`` if two regions share their top row and width (one pepper, its lower part hidden in
    one image), ``"bottom"`` if they share their bottom row and width (its upper part hidden),
    else ``""``."""
    if (
        a.on_border
        or b.on_border
        or not (0.8 < a.width_px / b.width_px < 1.25 and 0.3 < a.area / b.area < 3.3)
    ):
        return ""
    if abs(a.top[1] - b.top[1]) <= TOP_ROW_TOLERANCE:
        return "top"
    if abs(a.bottom[1] - b.bottom[1]) <= TOP_ROW_TOLERANCE:
        return "bottom"
    return ""


@dataclass(frozen=True)
class StereoPepper:
    """A pepper seen by both cameras.

    Attributes
    ----------
    colour : str
    pixel_left, pixel_right : (float, float)
        Region centroids (eq. 29).
    top_left : (float, float)
        The top of the pepper in the left image (seen there, or in the right one and shifted by
        the disparity).
    disparity : float
    position : ndarray, (3,)
        Triangulated centroid in the left camera's frame (m).
    stem : ndarray, (3,)
        The estimated cut point on the stem, left camera frame (m).
    length, width : float
        The region's size at the triangulated depth (m).
    occlusion : str
        ``""`` if the whole pepper, top included, is in view; else why not.
    """

    colour: str
    pixel_left: tuple[float, float]
    pixel_right: tuple[float, float]
    top_left: tuple[float, float]
    disparity: float
    position: np.ndarray
    stem: np.ndarray
    length: float
    width: float
    occlusion: str

    @property
    def clean(self) -> bool:
        return not self.occlusion


def match_rows(left: list, right: list, cost, skip: float = 50.0) -> list[tuple[int, int]]:
    """Order-preserving matching of regions sorted left to right (dynamic programming).

    ``cost(i, j)`` is the cost of matching ``left[i]`` with ``right[j]`` (``inf`` if impossible);
    leaving a region unmatched costs ``skip``. Peppers at similar depths keep their left-to-right
    order in both images, which resolves two same-coloured peppers on one row.

    >>> match_rows([0, 10], [-5, 5], lambda i, j: abs(([0, 10][i] - [-5, 5][j]) - 5.0))
    [(0, 0), (1, 1)]
    """
    n, m = len(left), len(right)
    D = np.full((n + 1, m + 1), np.inf)
    D[0, :] = skip * np.arange(m + 1)
    D[:, 0] = skip * np.arange(n + 1)
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            D[i, j] = min(
                D[i - 1, j] + skip, D[i, j - 1] + skip, D[i - 1, j - 1] + cost(i - 1, j - 1)
            )
    out = []
    i, j = n, m
    while i > 0 and j > 0:
        if D[i, j] == D[i - 1, j - 1] + cost(i - 1, j - 1):
            out.append((i - 1, j - 1))
            i, j = i - 1, j - 1
        elif D[i, j] == D[i - 1, j] + skip:
            i -= 1
        else:
            j -= 1
    return out[::-1]


class StereoVision:
    """Find peppers and their stems in a rectified stereo pair.

    Parameters
    ----------
    camera : PinholeCamera
        Both cameras' intrinsics.
    baseline : float
        Distance between the camera centres (m); the right camera is at +x of the left one.
    colours : tuple of str
    depth_range : (float, float)
        Depths (m) a pepper can be at; bounds the disparity search.
    """

    def __init__(
        self,
        camera: PinholeCamera,
        baseline: float,
        colours=("red", "yellow", "green"),
        depth_range=(0.08, 0.8),
    ):
        self.camera = camera
        self.pair = StereoPair(camera.K, baseline)
        self.colours = tuple(colours)
        f, b = self.pair.f, float(baseline)
        self.d_min, self.d_max = f * b / depth_range[1], f * b / depth_range[0]
        #: Per colour, a correction (left camera frame, m) added to the triangulated points: a
        #: coloured region's centroid is not the pepper's axis (the shaded flank drops out of the
        #: threshold, so the region's centre lies on the lit front surface). The rig's set-up
        #: measures it on a reference pepper
        #: (:meth:`labkit.sim.greenhouse.rig.GreenhouseRig.setup`).
        self.offsets = {c: np.zeros(3) for c in self.colours}
        #: Likewise for the stem point (the region's top is not exactly the pepper's shoulder).
        self.stem_offsets = {c: np.zeros(3) for c in self.colours}

    # -- one image ---------------------------------------------------------------------------
    def regions(self, image_rgb) -> dict:
        """Pepper-coloured regions per colour, sorted left to right, and the plant mask
        (``"plant"``)."""
        bgr = smooth(image_rgb, "gaussian", 5, rgb=True)  # smooth() hands back BGR
        hsv = cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV)
        plant = hsv_threshold(bgr, PLANT_HSV, hsv=hsv) > 0
        H, W = plant.shape
        out = {}
        for colour in self.colours:
            mask = clean_mask(hsv_threshold(bgr, PEPPER_HSV[colour], hsv=hsv))
            _, labels = label_components(mask)
            regs = []
            for b in blobs_from_labels(labels, min_area=MIN_AREA):
                x, y, w, h = b.bbox
                x0, y0 = max(0, x - RING_PX), max(0, y - RING_PX)
                x1, y1 = min(W, x + w + RING_PX), min(H, y + h + RING_PX)
                own = (labels[y0:y1, x0:x1] == b.label).astype(np.uint8)
                rows = np.nonzero(own.any(axis=1))[0]
                r0 = int(rows[0])
                band = max(2, int(round(TOP_BAND * h)))
                ys, xs = np.nonzero(own[r0 : r0 + band])
                u_top = float(xs.mean()) + x0
                r1 = int(rows[-1]) + 1
                ys, xs = np.nonzero(own[r1 - band : r1])
                bottom = (float(xs.mean()) + x0, float(y + h - 1))
                mid = own[r0 + h // 3 : r0 + (2 * h) // 3]
                my, mx = np.nonzero(mid)
                axis_u = float(mx.mean()) + x0 if mx.size else u_top
                border = x <= 0 or y <= 0 or x + w >= W or y + h >= H
                regs.append(
                    _Region(
                        colour,
                        float(b.area),
                        b.centroid,
                        b.bbox,
                        (u_top, float(y)),
                        bottom,
                        axis_u,
                        float(w),
                        float(h),
                        own,
                        (x0, y0),
                        bool(border),
                    )
                )
            out[colour] = sorted(regs, key=lambda r: r.centroid[0])
        out["plant"] = plant
        return out

    def leaf_fraction(self, reg: _Region, plant: np.ndarray, Z: float) -> float:
        """Fraction of a ring around the upper part of a region that is leaf.

        Leaf = plant-coloured *and* wider than :data:`LEAF_MIN_WIDTH` at the pepper's depth (an
        opening removes the stems, branches and peduncles, all thinner, and the blurred outline
        of a green pepper). The ring starts :data:`RING_GAP` pixels out and spans the upper 60 %
        of the region, minus the column above the top where the peduncle enters.
        """
        x0, y0 = reg.origin
        own = reg.own
        h_, w_ = own.shape
        k = max(3, int(round(self.pair.f * LEAF_MIN_WIDTH / Z)) | 1)
        # open a crop of the *whole* plant mask k pixels larger than the box on each side (beyond
        # the image: nothing). Padding the box by replicating its edge would widen a stem that
        # runs along the edge (the main stem behind a pepper) into a band k wide: a false leaf.
        H, W = plant.shape
        pad = k
        big = np.zeros((h_ + 2 * pad, w_ + 2 * pad), np.uint8)
        ya, yb, xa, xb = (
            max(0, y0 - pad),
            min(H, y0 + h_ + pad),
            max(0, x0 - pad),
            min(W, x0 + w_ + pad),
        )
        big[ya - (y0 - pad) : yb - (y0 - pad), xa - (x0 - pad) : xb - (x0 - pad)] = plant[
            ya:yb, xa:xb
        ]
        leaf = (
            cv2.morphologyEx(
                big, cv2.MORPH_OPEN, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))
            )[pad:-pad, pad:-pad]
            > 0
        )
        outer = np.ones((2 * RING_PX + 1, 2 * RING_PX + 1), np.uint8)
        inner = np.ones((2 * RING_GAP + 1, 2 * RING_GAP + 1), np.uint8)
        ring = (cv2.dilate(own, outer) > 0) & ~(cv2.dilate(own, inner) > 0)
        x, y, w, h = reg.bbox
        vv, uu = np.mgrid[y0 : y0 + h_, x0 : x0 + w_]
        ring &= vv < y + 0.6 * h
        ring &= ~((np.abs(uu - reg.top[0]) < PEDUNCLE_STRIP * w + RING_PX) & (vv < y + 0.25 * h))
        return float((ring & leaf).sum()) / max(int(ring.sum()), 1)

    def _top_hidden(self, reg: _Region, plant: np.ndarray, Z: float) -> list[str]:
        """Why the top of one image's region may be hidden (empty if it is seen whole)."""
        why = []
        leaf = self.leaf_fraction(reg, plant, Z)
        if leaf > MAX_PLANT_RING:
            why.append(f"a leaf against its upper outline ({100 * leaf:.0f} %)")
        length = reg.height_px * Z / self.pair.f
        if length < PEPPER_LENGTH[0]:
            why.append(f"only {1000 * length:.0f} mm of it in view")
        if abs(reg.top[0] - reg.axis_u) > max(2.0, 0.12 * reg.width_px):
            why.append("its top is off its axis")
        return why

    # -- the pair ----------------------------------------------------------------------------
    def point_at_depth(self, uv, Z: float) -> np.ndarray:
        """The point (3,) of the left camera's frame seen at pixel ``uv`` at depth ``Z`` (m):
        ``Z (x, y, 1)`` with ``(x, y)`` the pixel's normalised coordinates."""
        xy = self.camera.normalised_from_pixel(np.asarray(uv, dtype=np.float64))
        return np.r_[xy * Z, Z]

    def detect(self, left_rgb, right_rgb) -> list[StereoPepper]:
        """Every pepper seen by both cameras, in the left camera's frame."""
        L, R = self.regions(left_rgb), self.regions(right_rgb)
        f = self.pair.f
        out = []
        for colour in self.colours:
            ls, rs = L[colour], R[colour]

            def cost(i, j, ls=ls, rs=rs):
                a, b = ls[i], rs[j]
                dv = abs(a.centroid[1] - b.centroid[1])
                d = a.centroid[0] - b.centroid[0]
                ratio = a.area / b.area
                if not (self.d_min <= d <= self.d_max):
                    return np.inf
                if dv <= ROW_TOLERANCE and 0.6 < ratio < 1.6:
                    return dv + 10.0 * abs(np.log(ratio))
                if _one_side_hidden(a, b):  # same top and width, its lower part hidden in one image
                    return 2.0 * ROW_TOLERANCE + 10.0 * abs(np.log(ratio))
                return np.inf

            for i, j in match_rows(ls, rs, cost):
                a, b = ls[i], rs[j]
                side = _one_side_hidden(a, b)
                if side and (
                    abs(a.centroid[1] - b.centroid[1]) > TOP_ROW_TOLERANCE
                    or not 0.85 < a.area / b.area < 1.18
                ):
                    # the regions differ below their tops (or above their bottoms): the depth from
                    # the disparity of the tops (bottoms), the centroid on the left camera's ray
                    # through the left region's centroid
                    d = a.top[0] - b.top[0] if side == "top" else a.bottom[0] - b.bottom[0]
                    Z = f * self.pair.baseline / max(d, 1e-6)
                    P = self.point_at_depth(a.centroid, Z) + self.offsets[colour]
                else:
                    P = (
                        self.pair.triangulate(np.array(a.centroid), np.array(b.centroid))
                        + self.offsets[colour]
                    )
                    d = a.centroid[0] - b.centroid[0]
                Z = float(P[2])
                # the top: seen whole in the left image, else in the right one (the same point,
                # shifted by the disparity), else hidden in both
                why_l = self._top_hidden(a, L["plant"], Z)
                why_r = self._top_hidden(b, R["plant"], Z)
                if why_l and not why_r:
                    u, v = b.top[0] + d, b.top[1]
                    length = b.height_px * Z / f
                    why = []
                else:
                    u, v = a.top
                    length = a.height_px * Z / f
                    why = why_l
                width = a.width_px * Z / f
                if a.on_border or b.on_border:
                    why = ["cut by the image border"] + why
                # at the centroid's depth (the pepper's axis)
                top = self.point_at_depth((u, v), Z)
                stem = top + np.array([0.0, -STEM_ABOVE_TOP, 0.0])  # camera y points down
                stem = stem + self.stem_offsets[colour]
                out.append(
                    StereoPepper(
                        colour,
                        a.centroid,
                        b.centroid,
                        (float(u), float(v)),
                        float(d),
                        P,
                        stem,
                        float(length),
                        float(width),
                        "; ".join(why),
                    )
                )
        return out
