"""The rig's vision system: from a camera image to produce positions on the table.

The chain of section 3.2 and 4.1: smooth, binarise (one HSV threshold per pepper colour),
clean up, split into regions, take each region's moments for its centre (eq. 29) and long axis,
recognise it by comparing it with templates, and map the centre through the calibration onto the
table plane in the robot base frame.

It knows the camera intrinsics, the calibrated camera pose ``T_BC`` and the bench layout: nothing
of the simulated world.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import cv2
import numpy as np

from labkit.errors import ConfigurationError
from labkit.sim.bench.layout import PEPPER_AXIS_HEIGHT
from labkit.vision import (
    PEPPER_HSV,
    PinholeCamera,
    TemplateSet,
    clean_mask,
    find_blobs,
    hsv_threshold,
    smooth,
    train_templates,
)

__all__ = ["Detection", "VisionSystem", "PRODUCE_CLASSES", "train_produce_templates"]

#: What the templates tell apart, and the class the robot picks.
PRODUCE_CLASSES = ("pepper", "tomato", "cucumber")
TARGET_CLASS = "pepper"
#: Expected size of a pepper on the table (m): the size gate after recognition.
PEPPER_LENGTH_RANGE = (0.095, 0.165)
PEPPER_WIDTH_RANGE = (0.040, 0.075)
#: Smallest region (pixels) considered an object.
MIN_BLOB_AREA = 150
#: Saturation (OpenCV 0..255) above which a pixel belongs to an object, not the grey table.
OBJECT_MIN_SATURATION = 70
#: Template score (normalised correlation) below which a region is not recognised.
MIN_TEMPLATE_SCORE = 0.6


@dataclass(frozen=True)
class Detection:
    """One recognised region.

    Attributes
    ----------
    kind : str or None
        Recognised class (``"pepper"`` ...), ``None`` if no template matched.
    score : float
        Its template score (1 is a perfect match).
    colour : str
        The threshold that found it (``"red"``, ``"yellow"``, ``"green"``).
    pixel : (float, float)
        Centroid (eq. 29), pixels.
    position : ndarray, (3,)
        Estimated axis centre in the base frame (m).
    yaw : float
        Long axis on the table, radians from the base x axis.
    length, width : float
        Estimated size on the table (m).
    area_px : float
    """

    kind: str | None
    score: float
    colour: str
    pixel: tuple[float, float]
    position: np.ndarray
    yaw: float
    length: float
    width: float
    area_px: float

    @property
    def is_target(self) -> bool:
        return (
            self.kind == TARGET_CLASS
            and PEPPER_LENGTH_RANGE[0] <= self.length <= PEPPER_LENGTH_RANGE[1]
            and PEPPER_WIDTH_RANGE[0] <= self.width <= PEPPER_WIDTH_RANGE[1]
        )


@dataclass
class VisionSystem:
    """Detect and locate produce in the fixed camera's images.

    Parameters
    ----------
    camera : PinholeCamera
        Intrinsics (from the datasheet or a calibration).
    T_BC : (4, 4) array
        The camera's pose in the base frame, from :func:`labkit.sim.bench.calibrate.self_calibrate`.
    table_z : float
        Table height in the base frame (m).
    pick_area : (x0, x1, y0, y1)
        Only regions whose centre maps inside this area (plus ``margin``) count.
    templates : TemplateSet, optional
        Without templates every region is taken for a pepper if its size fits (no recognition).
    """

    camera: PinholeCamera
    T_BC: np.ndarray
    table_z: float
    pick_area: tuple[float, float, float, float]
    templates: TemplateSet | None = None
    margin: float = 0.03
    colours: tuple[str, ...] = ("red", "yellow", "green")
    last_time_s: float = field(default=0.0, init=False)

    def __post_init__(self):
        self.T_BC = np.asarray(self.T_BC, dtype=np.float64)
        if self.T_BC.shape != (4, 4):
            raise ConfigurationError(f"T_BC must be a 4x4 pose, got shape {self.T_BC.shape}")

    def _plane_point(self, uv, z):
        return self.camera.plane_point_from_pixel(np.asarray(uv, dtype=np.float64), self.T_BC, z=z)

    def detect(self, image_rgb) -> list[Detection]:
        """Every pepper-coloured region in the pick area, recognised and located."""
        t0 = time.perf_counter()
        bgr = smooth(image_rgb, "gaussian", 5, rgb=True)  # smooth() hands back BGR
        hsv = cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV)
        z = self.table_z + PEPPER_AXIS_HEIGHT
        x0, x1, y0, y1 = self.pick_area
        m = self.margin
        out = []
        for colour in self.colours:
            mask = clean_mask(hsv_threshold(bgr, PEPPER_HSV[colour], hsv=hsv))
            for b in find_blobs(mask, min_area=MIN_BLOB_AREA):
                cx, cy = b.centroid
                d = np.array([np.cos(b.orientation), np.sin(b.orientation)])
                n = np.array([-d[1], d[0]])
                c = np.array([cx, cy])
                P = self._plane_point(
                    np.stack(
                        [
                            c,
                            c + 0.5 * b.major_axis * d,
                            c - 0.5 * b.major_axis * d,
                            c + 0.5 * b.minor_axis * n,
                            c - 0.5 * b.minor_axis * n,
                        ]
                    ),
                    z,
                )
                pos = P[0]
                if not (x0 - m <= pos[0] <= x1 + m and y0 - m <= pos[1] <= y1 + m):
                    continue
                axis = P[1] - P[2]
                length = float(np.linalg.norm(axis))
                width = float(np.linalg.norm(P[3] - P[4]))
                yaw = float(np.arctan2(axis[1], axis[0]))
                if self.templates is not None:
                    roi = _crop(mask, b.bbox)
                    rec = self.templates.recognise(roi, min_score=MIN_TEMPLATE_SCORE)
                    kind, score = rec.name, float(rec.score)
                else:
                    kind, score = TARGET_CLASS, 1.0
                out.append(
                    Detection(
                        kind,
                        score,
                        colour,
                        (float(cx), float(cy)),
                        pos,
                        yaw,
                        length,
                        width,
                        float(b.area),
                    )
                )
        self.last_time_s = time.perf_counter() - t0
        return out

    def finger_clearance(self, image_rgb, det: Detection, yaw: float, opening: float) -> float:
        """Fraction of the open fingers' footprint, at the grasp, that falls on other objects.

        The footprints (two rectangles on the table, one per finger, ``opening`` from the pepper's
        axis) are projected into the image and compared with a mask of everything that is not
        table (saturated colour). 0 means the fingers can come down without touching anything.
        """
        from labkit.sim.bench.gripper import FINGER_HALF

        fx, fy = FINGER_HALF
        c, s_ = np.cos(yaw), np.sin(yaw)
        ax, ac = np.array([c, s_]), np.array([s_, -c])  # tool x (along the pepper), tool y (across)
        z = self.table_z + 0.01
        # the two footprints as image polygons, and the window of the image that holds them
        hulls = []
        for side in (1.0, -1.0):
            centre = det.position[:2] + side * (opening + fy) * ac
            corners = [centre + sx * fx * ax + sy * fy * ac for sx in (-1, 1) for sy in (-1, 1)]
            P = np.array([[x, y, z] for x, y in corners])
            uv = self.camera.project_from_base(P, self.T_BC)
            hulls.append(cv2.convexHull(np.round(uv).astype(np.int32)))
        img = np.asarray(image_rgb)
        H, W = img.shape[:2]
        pts = np.concatenate(hulls).reshape(-1, 2)
        u0, v0 = np.clip(pts.min(axis=0), 0, [W, H])
        u1, v1 = np.clip(pts.max(axis=0) + 1, 0, [W, H])
        if u1 <= u0 or v1 <= v0:
            return 0.0  # both footprints are outside the image
        # only that window is thresholded (a mask of everything that is not table: saturated colour)
        win = np.ascontiguousarray(img[v0:v1, u0:u1, :3])
        objects = cv2.inRange(
            cv2.cvtColor(win, cv2.COLOR_RGB2HSV), (0, OBJECT_MIN_SATURATION, 30), (179, 255, 255)
        )
        foot = np.zeros_like(objects)
        for hull in hulls:
            cv2.fillConvexPoly(foot, hull - np.array([u0, v0], dtype=np.int32), 255)
        total = int(np.count_nonzero(foot))
        if total == 0:
            return 0.0
        hit = int(np.count_nonzero(cv2.bitwise_and(foot, objects)))
        return hit / total

    def targets(self, image_rgb) -> list[Detection]:
        """Recognised peppers, best first: highest template score, then nearest the robot."""
        dets = [d for d in self.detect(image_rgb) if d.is_target]
        return sorted(dets, key=lambda d: (-round(d.score, 3), float(np.hypot(*d.position[:2]))))


def _crop(mask, bbox, pad: int = 2):
    x, y, w, h = bbox
    H, W = mask.shape
    return mask[max(0, y - pad) : min(H, y + h + pad), max(0, x - pad) : min(W, x + w + pad)]


def train_produce_templates(masks_by_class) -> tuple[TemplateSet, float]:
    """Train the recognition templates from example masks; returns the set and the time (s)."""
    t0 = time.perf_counter()
    ts = train_templates(masks_by_class)
    return ts, time.perf_counter() - t0
