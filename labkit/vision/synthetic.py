"""Synthetic images with known answers, for tests, benchmarks and notebooks.

Nothing here is stored on disk: each image is generated from its parameters and a seed, so
``assets/vision`` holds no generated files and every figure can be regenerated exactly.

- :func:`ellipse_mask` -- a binary ellipse sampled at pixel centres, exact sub-pixel centre.
- :func:`pepper_scene` -- a grey table with red, yellow and green "peppers" (ellipses).
- :func:`checkerboard_view` -- a checkerboard seen by a pinhole camera from a known pose.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from labkit._validate import as_count, as_float_array, as_poses, as_scalar, as_seed
from labkit.errors import ConfigurationError, ShapeError

__all__ = [
    "SHAPE_KINDS",
    "shape_mask",
    "PEPPER_BGR",
    "TABLE_BGR",
    "ScenePepper",
    "ellipse_mask",
    "pepper_scene",
    "checkerboard_view",
]

#: Colours (BGR) of synthetic peppers; they fall inside :data:`labkit.vision.PEPPER_HSV`.
PEPPER_BGR = {"red": (40, 40, 200), "yellow": (40, 210, 230), "green": (50, 170, 50)}
#: Colour (BGR) of the synthetic table.
TABLE_BGR = (150, 150, 150)
#: Largest image side (pixels) of a synthetic image (:data:`labkit.vision.camera.MAX_IMAGE_SIDE`).
MAX_SIDE = 20_000
#: Most peppers :func:`pepper_scene` places.
MAX_PEPPERS = 100
#: Most ray samples :func:`checkerboard_view` traces (width x height x supersample^2).
MAX_SAMPLES = 50_000_000
#: Largest supersampling factor of :func:`checkerboard_view`.
MAX_SUPERSAMPLE = 8
#: Shapes and centres may lie this many image sides off the image (then they are not drawn).
MAX_OFF_IMAGE = 10


def _image_shape(shape, name: str = "shape") -> tuple[int, int]:
    """``(height, width)`` of a synthetic image, each 1 to MAX_SIDE pixels."""
    try:
        h, w = shape
    except (TypeError, ValueError):
        raise ShapeError(f"{name} must be (height, width) in pixels, got {shape!r}") from None
    return as_count(h, "height", MAX_SIDE, minimum=1), as_count(w, "width", MAX_SIDE, minimum=1)


def _point(p, name: str, bound: float) -> np.ndarray:
    p = as_float_array(p, name, (2,))
    if p.shape != (2,) or np.abs(p).max() > bound:
        raise ConfigurationError(
            f"{name} must be two numbers (x, y) within +-{bound:g} px, got {p.tolist()}"
        )
    return p


def ellipse_mask(shape, centre, axes, angle: float = 0.0) -> np.ndarray:
    """Binary ellipse sampled at the pixel centres, as uint8 0/255.

    A pixel (x, y) -- column x, row y -- is inside when

    .. math:: \\left(\\frac{u}{a}\\right)^2 + \\left(\\frac{v}{b}\\right)^2 \\le 1, \\quad
              u = \\Delta x\\cos\\theta + \\Delta y\\sin\\theta,\\;
              v = -\\Delta x\\sin\\theta + \\Delta y\\cos\\theta

    Parameters
    ----------
    shape : (int, int)
        (height, width).
    centre : (float, float)
        (x, y) in pixels; may be fractional.
    axes : (float, float)
        Semi-axes (a, b), a along the direction ``angle``.
    angle : float
        Radians, from +x towards +y (image coordinates).

    Examples
    --------
    >>> m = ellipse_mask((5, 7), (3, 2), (3.0, 1.0))
    >>> (m // 255).tolist()[2]
    [1, 1, 1, 1, 1, 1, 1]
    """
    h, w = _image_shape(shape)
    bound = MAX_OFF_IMAGE * max(h, w)
    cx, cy = _point(centre, "centre", bound)
    a, b = _point(axes, "axes", bound)
    if a <= 0 or b <= 0:
        raise ConfigurationError(f"ellipse semi-axes must be positive, got {axes}")
    angle = as_scalar(angle, "angle")
    x = np.arange(w, dtype=np.float64)[None, :] - cx
    y = np.arange(h, dtype=np.float64)[:, None] - cy
    c, s = np.cos(angle), np.sin(angle)
    with np.errstate(over="ignore"):  # a tiny axis: (u / a)^2 is inf, the pixel is outside
        inside = ((x * c + y * s) / a) ** 2 + ((-x * s + y * c) / b) ** 2 <= 1.0
    return inside.astype(np.uint8) * np.uint8(255)


@dataclass(frozen=True)
class ScenePepper:
    """Ground truth of one synthetic pepper: colour name, centre (x, y), semi-axes, angle."""

    colour: str
    centre: tuple[float, float]
    axes: tuple[float, float]
    angle: float


def pepper_scene(
    width: int = 640,
    height: int = 480,
    n: int = 6,
    seed: int = 0,
    size: float | None = None,
    noise: float = 4.0,
) -> tuple[np.ndarray, list[ScenePepper]]:
    """A BGR table image with ``n`` non-overlapping coloured ellipses ("peppers").

    Parameters
    ----------
    width, height : int
        Image size in pixels.
    n : int
        Number of peppers; colours cycle red, yellow, green.
    seed : int
        Seed of the random placement and noise (same seed, same image).
    size : float, optional
        Semi-major axis in pixels; default ``height / 12``. Semi-minor is 0.55-0.8 of it.
    noise : float
        Standard deviation of the Gaussian grey-level noise added to the whole image.

    Returns
    -------
    image : ndarray, (height, width, 3) uint8, BGR
    truth : list of ScenePepper

    Examples
    --------
    >>> img, truth = pepper_scene(320, 240, n=3, seed=1)
    >>> img.shape, [p.colour for p in truth]
    ((240, 320, 3), ['red', 'yellow', 'green'])
    """
    height, width = _image_shape((height, width), "(height, width)")
    n = as_count(n, "n", MAX_PEPPERS)
    rng = np.random.default_rng(as_seed(seed))
    a_nom = height / 12.0 if size is None else as_scalar(size, "size", above=0.0)
    noise = as_scalar(noise, "noise", minimum=0.0, maximum=255.0)
    if n and 1.2 * a_nom + 2 > min(width, height) / 2:
        raise ConfigurationError(
            f"cannot place peppers of size {a_nom:.3g} px in {width} x {height}: the size must "
            f"be below {(min(width, height) / 2 - 2) / 1.2:.3g} px"
        )
    img = np.empty((height, width, 3), np.uint8)
    img[:] = TABLE_BGR
    names = list(PEPPER_BGR)
    truth: list[ScenePepper] = []
    for k in range(n):
        for _ in range(200):  # rejection sampling for non-overlapping discs of radius a
            a = a_nom * rng.uniform(0.8, 1.2)
            b = a * rng.uniform(0.55, 0.8)
            cx = rng.uniform(a + 2, width - a - 2)
            cy = rng.uniform(a + 2, height - a - 2)
            if all(np.hypot(cx - p.centre[0], cy - p.centre[1]) > a + p.axes[0] + 4 for p in truth):
                break
        else:
            raise ConfigurationError(
                f"cannot place {n} peppers of size {a_nom:.0f} px in {width} x {height}"
            )
        angle = rng.uniform(-np.pi / 2, np.pi / 2)
        colour = names[k % len(names)]
        shift = 4  # cv2.ellipse's fixed-point bits: 1/16 px
        cv2.ellipse(
            img,
            (int(round(cx * 16)), int(round(cy * 16))),
            (int(round(a * 16)), int(round(b * 16))),
            float(np.degrees(angle)),
            0,
            360,
            PEPPER_BGR[colour],
            -1,
            cv2.LINE_8,
            shift,
        )
        truth.append(ScenePepper(colour, (cx, cy), (a, b), angle))
    if noise > 0:
        img = np.clip(img + rng.normal(0.0, noise, img.shape), 0, 255).astype(np.uint8)
    return img, truth


def checkerboard_view(
    K,
    T_CB,
    image_size: tuple[int, int] = (640, 480),
    pattern_size: tuple[int, int] = (9, 6),
    square: float = 0.025,
    dist=None,
    supersample: int = 3,
    seed: int | None = None,
    noise: float = 0.0,
) -> np.ndarray:
    """Render a checkerboard seen by a pinhole camera, anti-aliased, as grey uint8.

    The board frame B has its origin at the first inner corner, x along the rows of
    corners and z out of the board, so the inner corners are
    ``(i * square, j * square, 0)`` -- the object points :func:`cv2.calibrateCamera` expects.
    The board has ``pattern_size + 1`` squares and a one-square white margin; the rest of
    the view is mid grey.

    Parameters
    ----------
    K : array_like, (3, 3)
        Camera intrinsics.
    T_CB : array_like, (4, 4)
        Board pose in the camera frame (OpenCV camera: x right, y down, z forward).
    image_size : (int, int)
        (width, height).
    pattern_size : (int, int)
        Inner corners (columns, rows), as for :func:`cv2.findChessboardCorners`.
    square : float
        Side of a square in metres.
    dist : array_like, optional
        Distortion coefficients (k1, k2, p1, p2[, k3]); each pixel is undistorted before
        its ray is traced.
    supersample : int
        Samples per pixel side (anti-aliasing).
    seed, noise : optional
        Add Gaussian noise of standard deviation ``noise`` grey levels, seeded.

    Examples
    --------
    >>> import numpy as np
    >>> K = np.array([[500.0, 0, 319.5], [0, 500.0, 239.5], [0, 0, 1]])
    >>> T_CB = np.eye(4); T_CB[:3, 3] = (-0.1, -0.0625, 0.6)
    >>> img = checkerboard_view(K, T_CB)
    >>> import cv2
    >>> cv2.findChessboardCorners(img, (9, 6))[0]
    True
    """
    from labkit.vision.camera import _as_dist, _as_K

    K = _as_K(K)
    T = as_poses(T_CB, "T_CB")
    if T.shape != (4, 4):
        raise ShapeError(f"expected one board pose T_CB (4, 4), got {T.shape}")
    try:
        w, h = image_size
    except (TypeError, ValueError):
        raise ShapeError(f"image_size must be (width, height), got {image_size!r}") from None
    h, w = _image_shape((h, w), "image_size")
    s = as_count(supersample, "supersample", MAX_SUPERSAMPLE, minimum=1)
    if w * h * s * s > MAX_SAMPLES:
        raise ConfigurationError(
            f"{w} x {h} pixels at supersample {s} is {w * h * s * s:.3g} ray samples, more than "
            f"{MAX_SAMPLES:.0e}; render a smaller image or lower supersample"
        )
    try:
        cols, rows = (as_count(v, "pattern_size", 100, minimum=2) for v in pattern_size)
    except (TypeError, ValueError):
        raise ShapeError(f"pattern_size must be (columns, rows), got {pattern_size!r}") from None
    square = as_scalar(square, "square", above=0.0, maximum=100.0)
    dist = None if dist is None else _as_dist(dist)
    noise = as_scalar(noise, "noise", minimum=0.0, maximum=255.0)
    seed = None if seed is None else as_seed(seed)
    offs = (np.arange(s) + 0.5) / s - 0.5
    u = (np.arange(w)[:, None] + offs[None, :]).ravel()
    v = (np.arange(h)[:, None] + offs[None, :]).ravel()
    uu, vv = np.meshgrid(u, v)
    pix = np.stack([uu.ravel(), vv.ravel()], -1)
    if dist is not None and np.any(dist != 0):
        xy = cv2.undistortPoints(pix.reshape(-1, 1, 2), K, dist).reshape(-1, 2)
    else:
        xy = np.stack([(pix[:, 0] - K[0, 2]) / K[0, 0], (pix[:, 1] - K[1, 2]) / K[1, 1]], -1)
        xy[:, 0] -= K[0, 1] * xy[:, 1] / K[0, 0]
    rays = np.concatenate([xy, np.ones((xy.shape[0], 1))], -1)  # camera frame
    R, t = T[:3, :3], T[:3, 3]
    n_c = R[:, 2]  # board normal in C
    denom = rays @ n_c
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        lam = (n_c @ t) / denom
        hit = np.isfinite(lam) & (lam > 0)
        P_B = ((rays * np.where(hit, lam, 0.0)[:, None]) - t) @ R  # R^T (P_C - t)
        ix = np.floor(P_B[:, 0] / square)
        iy = np.floor(P_B[:, 1] / square)
    on_board = hit & (ix >= -2) & (ix <= cols) & (iy >= -2) & (iy <= rows)
    on_squares = on_board & (ix >= -1) & (ix <= cols - 1) & (iy >= -1) & (iy <= rows - 1)
    val = np.full(P_B.shape[0], 128.0)
    val[on_board] = 255.0
    black = on_squares & ((ix + iy) % 2 == 0)
    val[black] = 0.0
    img = val.reshape(h, s, w, s).mean(axis=(1, 3))
    if noise > 0:
        img = img + np.random.default_rng(seed).normal(0.0, noise, img.shape)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


#: Shapes :func:`shape_mask` draws: the target and three distractors.
SHAPE_KINDS = ("pepper", "disc", "square", "triangle")


def shape_mask(
    kind: str, shape=(96, 96), centre=None, size: float = 30.0, angle: float = 0.0
) -> np.ndarray:
    """A binary (0/255) mask of one shape, for training and testing template recognition.

    ``"pepper"`` is an ellipse (semi-axes ``size`` and ``0.6 size``) with a stem at one end;
    ``"disc"`` (radius ``0.8 size``), ``"square"`` (side ``1.4 size``) and ``"triangle"``
    (circumradius ``size``) are distractors. ``angle`` (radians, +x towards +y) turns it.

    >>> [int(shape_mask(k).max()) for k in SHAPE_KINDS]
    [255, 255, 255, 255]
    """
    if not isinstance(kind, str) or kind not in SHAPE_KINDS:
        raise ConfigurationError(f"unknown shape kind {kind!r}; choose one of {SHAPE_KINDS}")
    h, w = _image_shape(shape)
    bound = MAX_OFF_IMAGE * max(h, w)
    cx, cy = (w / 2.0, h / 2.0) if centre is None else _point(centre, "centre", bound)
    size = as_scalar(size, "size", above=0.0, maximum=bound)
    angle = as_scalar(angle, "angle")
    c, s = np.cos(angle), np.sin(angle)

    def pts(local):
        local = np.asarray(local, np.float64)
        xy = np.stack(
            [cx + local[:, 0] * c - local[:, 1] * s, cy + local[:, 0] * s + local[:, 1] * c], -1
        )
        return np.round(xy * 16).astype(np.int32)

    if kind == "pepper":
        m = ellipse_mask((h, w), (cx, cy), (size, 0.6 * size), angle)
        stem = pts(
            [
                [size * 0.9, -0.12 * size],
                [size * 1.35, -0.12 * size],
                [size * 1.35, 0.12 * size],
                [size * 0.9, 0.12 * size],
            ]
        )
        cv2.fillPoly(m, [stem], 255, cv2.LINE_8, 4)
        return m
    m = np.zeros((h, w), np.uint8)
    if kind == "disc":
        return ellipse_mask((h, w), (cx, cy), (0.8 * size, 0.8 * size))
    if kind == "square":
        q = 0.7 * size
        cv2.fillPoly(m, [pts([[-q, -q], [q, -q], [q, q], [-q, q]])], 255, cv2.LINE_8, 4)
        return m
    if kind == "triangle":
        a = np.array([0.0, 2 * np.pi / 3, 4 * np.pi / 3])
        cv2.fillPoly(
            m, [pts(np.stack([size * np.cos(a), size * np.sin(a)], -1))], 255, cv2.LINE_8, 4
        )
        return m
    raise ConfigurationError(f"unknown shape kind {kind!r}; choose one of {SHAPE_KINDS}")
