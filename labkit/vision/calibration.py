"""Camera calibration: intrinsics from checkerboards, the eye-to-hand pose T_BC, the table map.

The paper maps the image centre of each workpiece (eq. 29) "through the camera's calibration
relation matrix" to the robot frame. With a fixed camera above the table (eye-to-hand) that
relation has two parts, each calibrated here:

1. **Intrinsics** K and distortion, from views of a checkerboard
   (:func:`calibrate_intrinsics`, Zhang's method via :func:`cv2.calibrateCamera`);
2. **Extrinsics** ``T_BC``, the camera's pose in the robot base, from views of a marker held
   by the arm (:func:`calibrate_eye_to_hand`). The arm's forward kinematics gives the tool
   pose ``T_07`` of each view, so the marker's points ``p_7`` are known in the base frame,
   ``P_B = T_07 p_7``; one PnP over all views then gives ``T_CB``.
   When the marker's offset on the tool is unknown but a board's pose ``T_CM`` is
   measured in each view, :func:`calibrate_eye_to_hand_from_poses` solves ``A X = Z B``
   with :func:`cv2.calibrateRobotWorldHandEye`.

For points on the table plane ``z_B = z`` the two combine into a 3 x 3 homography,
:func:`table_homography` -- the paper's "calibration relation matrix" -- and
:func:`table_from_pixel` applies it.

References
----------
Z. Zhang, "A flexible new technique for camera calibration", IEEE TPAMI 22 (2000).
A. Li, L. Wang, D. Wu, "Simultaneous robot-world and hand-eye calibration using dual
quaternions and Kronecker product", Int. J. Phys. Sci. 5 (2010).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Sequence

import cv2
import numpy as np

from labkit._validate import (
    MAX_LENGTH,
    as_count,
    as_flag,
    as_float_array,
    as_poses,
    as_scalar,
    check_finite_result,
    collinear,
    opencv_errors,
    point_spread,
)
from labkit.errors import (
    CalibrationError,
    ConfigurationError,
    DegenerateInputError,
    LabkitError,
    NonFiniteError,
    ProjectionError,
    ShapeError,
)
from labkit.kinematics.dh import inverse_transform, pose_from_rotation_translation
from labkit.vision._image import as_any
from labkit.vision.camera import PinholeCamera

__all__ = [
    "DEFAULT_PATTERN",
    "MIN_EYE_TO_HAND_POINTS",
    "IntrinsicCalibration",
    "EyeToHandCalibration",
    "checkerboard_points",
    "find_checkerboard",
    "calibrate_intrinsics",
    "calibrate_eye_to_hand",
    "calibrate_eye_to_hand_from_poses",
    "table_homography",
    "table_from_pixel",
    "homography_from_correspondences",
]

#: Inner corners (columns, rows) of the kit's checkerboard.
DEFAULT_PATTERN = (9, 6)
#: Fewest marker observations :func:`calibrate_eye_to_hand` accepts (PnP needs >= 4; more
#: views average the detection noise).
MIN_EYE_TO_HAND_POINTS = 6
#: Sub-pixel corner refinement: window half-size and stopping rule.
SUBPIX_WINDOW = (5, 5)
SUBPIX_CRITERIA = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 100, 1e-4)
#: Most inner corners per side of a checkerboard pattern.
MAX_PATTERN_SIDE = 100


def _pattern(pattern_size) -> tuple[int, int]:
    """``(columns, rows)`` of inner corners, each a whole number from 2 to MAX_PATTERN_SIDE."""
    try:
        cols, rows = pattern_size
    except (TypeError, ValueError):
        raise CalibrationError(
            f"pattern_size must be (columns, rows) of inner corners, e.g. (9, 6), got "
            f"{pattern_size!r}"
        ) from None
    try:
        return tuple(
            as_count(v, name, MAX_PATTERN_SIDE, minimum=2)
            for v, name in ((cols, "pattern columns"), (rows, "pattern rows"))
        )
    except ConfigurationError as exc:
        raise CalibrationError(f"{exc} (inner corners of the checkerboard)") from None


def _camera(camera):
    if not isinstance(camera, PinholeCamera):
        raise ConfigurationError(
            f"camera must be a labkit.vision.PinholeCamera, got {type(camera).__name__}"
        )
    return camera


def checkerboard_points(pattern_size=DEFAULT_PATTERN, square: float = 0.025) -> np.ndarray:
    """Inner-corner coordinates in the board frame, shape (cols * rows, 3), row by row.

    >>> checkerboard_points((3, 2), 0.5)[:, :2].tolist()
    [[0.0, 0.0], [0.5, 0.0], [1.0, 0.0], [0.0, 0.5], [0.5, 0.5], [1.0, 0.5]]
    """
    cols, rows = _pattern(pattern_size)
    square = as_scalar(square, "square", above=0.0, maximum=MAX_LENGTH)
    g = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2) * square
    return np.concatenate([g, np.zeros((g.shape[0], 1))], axis=1)


def find_checkerboard(image, pattern_size=DEFAULT_PATTERN, rgb: bool = False) -> np.ndarray | None:
    """Sub-pixel inner corners (N, 2) of a checkerboard, or ``None`` if it is not found.

    :func:`cv2.findChessboardCorners` finds the corners to about a pixel,
    :func:`cv2.cornerSubPix` refines them to a few hundredths.

    >>> import numpy as np
    >>> from labkit.vision.synthetic import checkerboard_view
    >>> K = np.array([[500.0, 0, 319.5], [0, 500.0, 239.5], [0, 0, 1]])
    >>> T_CB = np.eye(4); T_CB[:3, 3] = (-0.1, -0.0625, 0.6)
    >>> corners = find_checkerboard(checkerboard_view(K, T_CB))
    >>> corners.shape, find_checkerboard(np.zeros((50, 50), np.uint8)) is None
    ((54, 2), True)
    """
    img = as_any(image, "image", rgb=as_flag(rgb, "rgb"))
    size = _pattern(pattern_size)
    grey = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY) if img.ndim == 3 else img
    if min(grey.shape) < 2 * max(SUBPIX_WINDOW) + 1 or min(grey.shape) < 2 * (min(size) + 1):
        return None  # too small to hold the board's squares and the refinement window
    with opencv_errors("search the image for the checkerboard", CalibrationError):
        ok, corners = cv2.findChessboardCorners(
            grey, size, flags=cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
        )
        if not ok:
            return None
        corners = cv2.cornerSubPix(
            grey, corners.astype(np.float32), SUBPIX_WINDOW, (-1, -1), SUBPIX_CRITERIA
        )
    return corners.reshape(-1, 2).astype(np.float64)


@dataclass(frozen=True)
class IntrinsicCalibration:
    """Result of :func:`calibrate_intrinsics`.

    Attributes
    ----------
    camera : PinholeCamera
        K, distortion and image size.
    rms : float
        Root-mean-square reprojection error over all corners, pixels.
    per_view_rms : ndarray, (n_views,)
    T_CB : ndarray, (n_views, 4, 4)
        Board pose in the camera for each used view.
    used : tuple of int
        Indices of the input images in which the board was found.
    """

    camera: PinholeCamera
    rms: float
    per_view_rms: np.ndarray
    T_CB: np.ndarray
    used: tuple[int, ...]

    @property
    def K(self) -> np.ndarray:
        return self.camera.K

    @property
    def dist(self) -> np.ndarray:
        return self.camera.dist


def calibrate_intrinsics(
    images: Sequence,
    pattern_size=DEFAULT_PATTERN,
    square: float = 0.025,
    flags: int = 0,
    rgb: bool = False,
    min_views: int = 3,
) -> IntrinsicCalibration:
    """Intrinsics K and distortion from checkerboard views (Zhang's method).

    Each view gives a homography between the board plane and the image; three or more
    views at different tilts fix K, and the reprojection error is then minimised over K,
    the distortion and every board pose (:func:`cv2.calibrateCamera`).

    Parameters
    ----------
    images : sequence of images, all the same size
        Grey or colour (BGR, or RGB with ``rgb=True``).
    pattern_size : (int, int)
        Inner corners (columns, rows).
    square : float
        Square side in metres (sets the units of ``T_CB``; K does not depend on it).
    flags : int
        :func:`cv2.calibrateCamera` flags, e.g. ``cv2.CALIB_FIX_K3 | cv2.CALIB_ZERO_TANGENT_DIST``.
    min_views : int
        Raise :class:`~labkit.errors.CalibrationError` if fewer views show the board.

    Returns
    -------
    IntrinsicCalibration

    Examples
    --------
    >>> import numpy as np
    >>> from labkit.vision.synthetic import checkerboard_view
    >>> from labkit.kinematics import rot_x, rot_y
    >>> K = np.array([[600.0, 0, 320], [0, 600.0, 240], [0, 0, 1]])
    >>> views = []
    >>> for ax, ay in [(0.3, 0), (-0.3, 0.1), (0, 0.35), (0.2, -0.3)]:
    ...     T = rot_x(ax) @ rot_y(ay); T[:3, 3] = (-0.1, -0.06, 0.6)
    ...     views.append(checkerboard_view(K, T))
    >>> cal = calibrate_intrinsics(views, flags=cv2.CALIB_FIX_K3)
    >>> bool(abs(cal.K[0, 0] / 600 - 1) < 0.01), bool(cal.rms < 0.2)
    (True, True)
    """
    if isinstance(images, np.ndarray) and images.ndim in (2, 3) and images.dtype != object:
        raise CalibrationError("pass a list of checkerboard views, not a single image")
    try:
        n_images = len(images)
    except TypeError:
        n_images = 0
    if not n_images or isinstance(images, (str, bytes, dict)):
        raise CalibrationError("no images given; pass a list of checkerboard views")
    rgb = as_flag(rgb, "rgb")
    min_views = as_count(min_views, "min_views", minimum=1)
    if isinstance(flags, (bool, np.bool_)) or not isinstance(flags, (int, np.integer)):
        raise ConfigurationError(
            f"flags must be an int of cv2.CALIB_* bits (0 for none), got {flags!r}"
        )
    pattern_size = _pattern(pattern_size)
    obj = checkerboard_points(pattern_size, square).astype(np.float32)
    obj_pts, img_pts, used, size = [], [], [], None
    for i, image in enumerate(images):
        img = as_any(image, f"images[{i}]", rgb=rgb)
        wh = (img.shape[1], img.shape[0])
        if size is None:
            size = wh
        elif wh != size:
            raise CalibrationError(
                f"images[{i}] is {wh[0]} x {wh[1]}, but images[0] is {size[0]} x {size[1]}"
            )
        corners = find_checkerboard(img, pattern_size)
        if corners is not None:
            obj_pts.append(obj)
            img_pts.append(corners.astype(np.float32).reshape(-1, 1, 2))
            used.append(i)
    if len(used) < min_views:
        raise CalibrationError(
            f"the {pattern_size[0]} x {pattern_size[1]} board "
            f"was found in {len(used)} of {len(images)} "
            f"images; need at least {min_views}: check pattern_size (inner corners) "
            "and that the whole board is in view"
        )
    with opencv_errors(
        "calibrate the camera", CalibrationError, "check flags and use views at several tilts"
    ):
        rms, K, dist, rvecs, tvecs = cv2.calibrateCamera(
            obj_pts, img_pts, size, None, None, flags=int(flags)
        )
    if not (np.isfinite(rms) and np.isfinite(K).all() and np.isfinite(dist).all()):
        raise CalibrationError(
            "the calibration did not converge (non-finite result); use more views at several tilts"
        )
    T_CB = np.stack(
        [
            pose_from_rotation_translation(cv2.Rodrigues(r)[0], np.ravel(t))
            for r, t in zip(rvecs, tvecs)
        ]
    )
    per_view = []
    for o, p, r, t in zip(obj_pts, img_pts, rvecs, tvecs):
        proj = cv2.projectPoints(o, r, t, K, dist)[0]
        per_view.append(float(np.sqrt(np.mean(np.sum((proj - p).reshape(-1, 2) ** 2, axis=1)))))
    dist = np.asarray(dist, np.float64).ravel()[:5]
    return IntrinsicCalibration(
        camera=PinholeCamera(K, size[0], size[1], dist),
        rms=float(rms),
        per_view_rms=np.asarray(per_view),
        T_CB=T_CB,
        used=tuple(used),
    )


@dataclass(frozen=True)
class EyeToHandCalibration:
    """Result of :func:`calibrate_eye_to_hand`.

    Attributes
    ----------
    T_BC : ndarray, (4, 4)
        The camera's pose in the robot base.
    reprojection_rms, reprojection_max : float
        Pixels, between the detections and the marker points projected through ``T_BC``.
    position_rms, position_max : float
        Metres, distance of each known marker point from the ray through its detection:
        how far off the camera "sees" the marker in 3-D.
    residuals_px : ndarray, (n, 2)
        Detected minus predicted pixel for every observation used.
    n_points : int
    """

    T_BC: np.ndarray
    reprojection_rms: float
    reprojection_max: float
    position_rms: float
    position_max: float
    residuals_px: np.ndarray
    n_points: int
    time_s: float


def calibrate_eye_to_hand(
    T_07, marker_pixels, marker_points_7, camera: PinholeCamera
) -> EyeToHandCalibration:
    """The fixed camera's pose ``T_BC`` from views of a marker held by the arm.

    For view i the arm's forward kinematics gives the tool pose ``T_07[i]``; the marker's points
    ``p_7`` are known in the tool frame, so in the base frame they are ``P_B = T_07[i] p_7``
    (a marker on the flange works the same way: pass ``T_06`` and its points in frame 6).
    Every (base point, detected pixel)
    pair of every view then constrains one rigid motion ``T_CB``; it is found by PnP over all
    of them at once (:data:`cv2.SOLVEPNP_SQPNP`, a global solver) and polished by
    Levenberg-Marquardt on the reprojection error (:func:`cv2.solvePnPRefineLM`):

    .. math::

        \\min_{T_{CB}} \\sum_{i,j} \\left\\| u_{ij} - \\pi\\!\\left(K, T_{CB}\\, T_{07,i}\\,
        p_{7,j}\\right) \\right\\|^2

    Parameters
    ----------
    T_07 : array_like, (n_views, 4, 4)
        Tool poses in the base frame, ``SEED_ARM.fk_tool(q)`` (or flange poses ``fk(q)``).
    marker_pixels : array_like, (n_views, n_markers, 2) or (n_views, 2)
        Detected pixels of each marker point (e.g. :func:`labkit.vision.marker_pixel`). A
        row of NaN marks a point not seen in that view; it is skipped.
    marker_points_7 : array_like, (n_markers, 3) or (3,)
        The marker points in the tool frame (or the flange's, with flange poses), metres.
    camera : PinholeCamera
        Calibrated intrinsics (and distortion).

    Returns
    -------
    EyeToHandCalibration

    Examples
    --------
    A camera 1.2 m above the table looks down at a single marker on the tool, seen in
    eight arm poses:

    >>> import numpy as np
    >>> from labkit.vision.camera import PinholeCamera, intrinsics_matrix, look_at
    >>> cam = PinholeCamera(intrinsics_matrix(600, 600, 320, 240), 640, 480)
    >>> T_BC = look_at([0.3, 0.0, 1.2], [0.3, 0.0, 0.0], up=[1, 0, 0])
    >>> rng = np.random.default_rng(0)
    >>> T_07 = np.tile(np.eye(4), (8, 1, 1))
    >>> T_07[:, :3, 3] = rng.uniform([0.1, -0.2, 0.05], [0.5, 0.2, 0.4], (8, 3))
    >>> p_7 = np.array([0.0, 0.0, 0.05])
    >>> uv = cam.project_from_base(T_07[:, :3, :3] @ p_7 + T_07[:, :3, 3], T_BC)
    >>> cal = calibrate_eye_to_hand(T_07, uv, p_7, cam)
    >>> bool(np.abs(cal.T_BC - T_BC).max() < 1e-6), cal.n_points
    (True, 8)
    """
    t0 = time.perf_counter()
    camera = _camera(camera)
    T = as_poses(T_07, "T_07")
    if T.ndim != 3:
        raise ShapeError(f"expected T_07 of shape (n_views, 4, 4), got {T.shape}")
    p_7 = as_float_array(marker_points_7, "marker_points_7", (3,)).reshape(-1, 3)
    uv = as_float_array(marker_pixels, "marker_pixels", (2,), finite=False)
    if np.isinf(uv).any():
        raise NonFiniteError(
            "marker_pixels contains infinity; mark an unseen point with a row of NaN"
        )
    as_float_array(uv[np.isfinite(uv)], "marker_pixels", ())  # magnitude check of the seen ones
    if uv.shape == (T.shape[0], 2) and p_7.shape[0] == 1:
        uv = uv[:, None, :]
    if uv.shape != (T.shape[0], p_7.shape[0], 2):
        raise ShapeError(
            "expected marker_pixels of shape (n_views, n_markers, 2) = "
            f"({T.shape[0]}, {p_7.shape[0]}, 2), got {uv.shape}"
        )
    P_B = np.einsum("vij,mj->vmi", T[:, :3, :3], p_7) + T[:, None, :3, 3]
    seen = np.isfinite(uv).all(axis=-1)
    P_B, uv = P_B[seen], uv[seen]
    if P_B.shape[0] < MIN_EYE_TO_HAND_POINTS:
        raise CalibrationError(
            f"only {P_B.shape[0]} marker observations; need at least {MIN_EYE_TO_HAND_POINTS} "
            "(show the marker in more arm poses)"
        )
    spread = point_spread(P_B)
    if spread[1] < 1e-3 * max(spread[0], 1e-12):
        raise CalibrationError(
            "the marker positions are (nearly) on one line; move the arm so that they span a "
            "plane or a volume"
        )
    obj = P_B.reshape(-1, 1, 3)
    img = uv.reshape(-1, 1, 2)
    K, dist = camera.K, camera.dist
    fail = "check the pixels and T_07 match view by view"
    with opencv_errors("solve PnP on the marker observations", CalibrationError, fail):
        ok, rvec, tvec = cv2.solvePnP(obj, img, K, dist, flags=cv2.SOLVEPNP_SQPNP)
        if not ok or not (np.isfinite(rvec).all() and np.isfinite(tvec).all()):
            raise CalibrationError(f"PnP failed on the marker observations; {fail}")
        rvec, tvec = cv2.solvePnPRefineLM(
            obj,
            img,
            K,
            dist,
            rvec,
            tvec,
            (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 100, 1e-12),
        )
    if not (np.isfinite(rvec).all() and np.isfinite(tvec).all()):
        raise CalibrationError(f"PnP failed on the marker observations; {fail}")
    T_CB = pose_from_rotation_translation(cv2.Rodrigues(rvec)[0], np.ravel(tvec))
    T_BC = inverse_transform(T_CB)
    try:
        res = uv - camera.project_from_base(P_B, T_BC)
    except ProjectionError:
        raise CalibrationError(
            f"the fitted camera pose puts marker points behind the camera; {fail}"
        ) from None
    err = np.linalg.norm(res, axis=-1)
    rays_B = camera.ray_from_pixel(uv) @ T_BC[:3, :3].T
    rel = P_B - T_BC[:3, 3]
    off = rel - np.sum(rel * rays_B, axis=-1, keepdims=True) * rays_B
    pos = np.linalg.norm(off, axis=-1)
    return EyeToHandCalibration(
        T_BC=T_BC,
        reprojection_rms=float(np.sqrt(np.mean(err**2))),
        reprojection_max=float(err.max()),
        position_rms=float(np.sqrt(np.mean(pos**2))),
        position_max=float(pos.max()),
        residuals_px=res,
        n_points=int(P_B.shape[0]),
        time_s=time.perf_counter() - t0,
    )


def calibrate_eye_to_hand_from_poses(
    T_07, T_CM, method: int = cv2.CALIB_ROBOT_WORLD_HAND_EYE_SHAH
) -> tuple[np.ndarray, np.ndarray]:
    """``T_BC`` and the marker's unknown mount ``T_7M`` from measured marker poses ``T_CM``.

    With a board held by the arm whose pose ``T_CM`` is measured in each view (e.g. from
    :func:`find_checkerboard` and :func:`cv2.solvePnP`) but whose offset on the tool is
    not known, each view gives ``T_CM = T_CB T_07 T_7M``, i.e. ``A X = Z B`` with
    ``A = T_CM``, ``X = T_M7``, ``Z = T_CB``, ``B = T_07`` -- the robot-world/hand-eye
    problem of :func:`cv2.calibrateRobotWorldHandEye`, with the roles of "world" (here the
    marker) and "base" (here the tool) exchanged for the eye-to-hand set-up.

    Parameters
    ----------
    T_07 : array_like, (n, 4, 4)
        Tool poses in the base (forward kinematics).
    T_CM : array_like, (n, 4, 4)
        Marker poses in the camera. Need n >= 3 with rotations about non-parallel axes.

    Returns
    -------
    T_BC, T_7M : ndarray, (4, 4)

    Examples
    --------
    >>> import numpy as np
    >>> from labkit.kinematics import rot_x, rot_y, rot_z, trans
    >>> T_BC = trans(0.3, 0, 1.0) @ rot_x(np.pi); T_7M = trans(0, 0.02, 0.08) @ rot_z(0.3)
    >>> T_07 = np.stack([trans(0.3 + 0.05 * i, 0.02 * i, 0.3) @ rot_x(0.2 * i)
    ...                  @ rot_y(0.3 - 0.15 * i) for i in range(5)])
    >>> T_CM = np.linalg.inv(T_BC) @ T_07 @ T_7M
    >>> T_BC2, T_7M2 = calibrate_eye_to_hand_from_poses(T_07, T_CM)
    >>> bool(np.allclose(T_BC2, T_BC, atol=1e-6) and np.allclose(T_7M2, T_7M, atol=1e-6))
    True
    """
    A = as_poses(T_CM, "T_CM")
    B = as_poses(T_07, "T_07")
    if A.ndim != 3 or A.shape != B.shape:
        raise ShapeError(
            f"T_07 and T_CM must both be (n, 4, 4) with the same n, got {B.shape} and {A.shape}"
        )
    if A.shape[0] < 3:
        raise CalibrationError(f"need at least 3 views for hand-eye calibration, got {A.shape[0]}")
    methods = (cv2.CALIB_ROBOT_WORLD_HAND_EYE_SHAH, cv2.CALIB_ROBOT_WORLD_HAND_EYE_LI)
    if isinstance(method, (bool, np.bool_)) or method not in methods:
        raise ConfigurationError(
            f"method must be cv2.CALIB_ROBOT_WORLD_HAND_EYE_SHAH or _LI, got {method!r}"
        )
    with opencv_errors(
        "solve the hand-eye problem", CalibrationError, "use views with varied rotations"
    ):
        R_m7, t_m7, R_cb, t_cb = cv2.calibrateRobotWorldHandEye(
            list(A[:, :3, :3]),
            list(A[:, :3, 3:]),
            list(B[:, :3, :3]),
            list(B[:, :3, 3:]),
            method=int(method),
        )
    if not all(np.isfinite(m).all() for m in (R_m7, t_m7, R_cb, t_cb)):
        raise DegenerateInputError(
            "the hand-eye problem has no unique solution for these views (non-finite result); "
            "use at least 3 views whose rotations turn about non-parallel axes"
        )
    try:
        R_cb, R_m7 = (_nearest_rotation(M) for M in (R_cb, R_m7))
    except DegenerateInputError:
        raise DegenerateInputError(
            "the hand-eye views do not determine the rotations; use at least 3 views whose "
            "rotations turn about non-parallel axes"
        ) from None
    T_BC = inverse_transform(pose_from_rotation_translation(R_cb, np.ravel(t_cb)))
    T_7M = inverse_transform(pose_from_rotation_translation(R_m7, np.ravel(t_m7)))
    return T_BC, T_7M


def _nearest_rotation(M) -> np.ndarray:
    """The rotation nearest ``M`` (SVD), or DegenerateInputError if M is far from one."""
    U, S, Vt = np.linalg.svd(np.asarray(M, np.float64))
    R = U @ Vt
    if np.linalg.det(R) < 0 or np.abs(S - 1.0).max() > 1e-3:
        raise DegenerateInputError("not a rotation")
    return R


def table_homography(camera: PinholeCamera, T_BC, z: float = 0.0) -> np.ndarray:
    """The paper's "calibration relation matrix": pixel -> robot (x, y) on the plane ``z_B = z``.

    A table point ``P_B = (x, y, z)`` is seen at
    ``s (u, v, 1)^T = K [r_1\\; r_2\\; z r_3 + t] (x, y, 1)^T`` with ``R_CB = [r_1 r_2 r_3]``
    and ``t = t_CB``; that 3 x 3 matrix is invertible whenever the camera is not in the
    plane, and its inverse ``H`` takes an (undistorted) pixel to ``(x, y)``.

    Parameters
    ----------
    camera : PinholeCamera
    T_BC : array_like, (4, 4)
    z : float
        Height of the plane in the base frame (the table top, or the height of a pepper's
        top surface), metres.

    Returns
    -------
    H : ndarray, (3, 3)
        Use :func:`table_from_pixel` to apply it.

    Examples
    --------
    >>> import numpy as np
    >>> from labkit.vision.camera import intrinsics_matrix, look_at
    >>> cam = PinholeCamera(intrinsics_matrix(500, 500, 320, 240), 640, 480)
    >>> T_BC = look_at([0.3, 0.0, 1.0], [0.3, 0.0, 0.0], up=[1, 0, 0])
    >>> H = table_homography(cam, T_BC, z=0.0)
    >>> np.round(table_from_pixel(H, [320.0, 240.0]), 9).tolist()
    [0.3, 0.0]
    """
    camera = _camera(camera)
    T = as_poses(T_BC, "T_BC")
    if T.shape != (4, 4):
        raise ShapeError(f"expected one camera pose T_BC (4, 4), got {T.shape}")
    z = as_scalar(z, "z")
    T_CB = inverse_transform(T)
    R, t = T_CB[:3, :3], T_CB[:3, 3]
    G = camera.K @ np.column_stack([R[:, 0], R[:, 1], z * R[:, 2] + t])
    if abs(np.linalg.det(G)) < 1e-12 * np.abs(G).max() ** 3:
        raise CalibrationError("the camera lies in the table plane; no pixel-to-table map exists")
    H = np.linalg.inv(G)
    return H / H[2, 2] if abs(H[2, 2]) > 1e-15 else H


def table_from_pixel(H, uv, camera: PinholeCamera | None = None) -> np.ndarray:
    """Robot (x, y) on the table of pixel(s) (..., 2) through a table homography.

    If ``camera`` has distortion, the pixels are undistorted first (the homography is for
    the ideal pinhole).

    >>> import numpy as np
    >>> table_from_pixel(np.diag([0.01, 0.01, 1.0]), [[100.0, 50.0], [0.0, 10.0]])
    array([[1. , 0.5],
           [0. , 0.1]])
    """
    H = as_float_array(H, "H", (3, 3))
    if H.shape != (3, 3) or not abs(np.linalg.det(H)) > 0:
        raise DegenerateInputError(
            f"H must be one invertible 3 x 3 homography (from table_homography), got shape "
            f"{H.shape}" + (" with det 0" if H.shape == (3, 3) else "")
        )
    uv = as_float_array(uv, "uv", (2,))
    if camera is not None:
        camera = _camera(camera)
        if camera.has_distortion:
            xy = camera.normalised_from_pixel(uv)
            uv = xy @ camera.K[:2, :2].T + camera.K[:2, 2]
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        hom = np.concatenate([uv, np.ones(uv.shape[:-1] + (1,))], axis=-1) @ H.T
        out = hom[..., :2] / hom[..., 2:3]
    if not np.isfinite(out).all():
        raise ProjectionError(
            "a pixel maps to no table point (its ray is parallel to the table, or the numbers "
            "overflow): pick pixels below the horizon of the table"
        )
    return out


def homography_from_correspondences(pixels, table_xy) -> tuple[np.ndarray, float]:
    """Fit the pixel -> table homography directly from >= 4 (pixel, robot (x, y)) pairs.

    The route the paper's "relation matrix" can take without knowing K or ``T_BC``: touch
    four or more table points with the tool, note their (x, y) from forward kinematics and
    their pixels, and fit ``H`` by least squares (:func:`cv2.findHomography`, method 0).

    Returns
    -------
    H : ndarray, (3, 3)
    rms : float
        Root-mean-square residual on the table, in the units of ``table_xy``.

    >>> import numpy as np
    >>> uv = np.array([[0, 0], [100, 0], [0, 100], [100, 100], [50, 20]], float)
    >>> H, rms = homography_from_correspondences(uv, 0.001 * uv + 0.2)
    >>> np.round(table_from_pixel(H, [10.0, 10.0]), 6).tolist(), rms < 1e-6
    ([0.21, 0.21], True)
    """
    uv = as_float_array(pixels, "pixels", (2,)).reshape(-1, 2)
    xy = as_float_array(table_xy, "table_xy", (2,)).reshape(-1, 2)
    if uv.shape != xy.shape or uv.shape[0] < 4:
        raise CalibrationError(
            f"need at least 4 matching (pixel, table) pairs, got {uv.shape[0]} and {xy.shape[0]}"
        )
    spread = "spread at least 4 of them over the table, no three on a line"
    for pts, what in ((uv, "pixels"), (xy, "table points")):
        if np.unique(pts, axis=0).shape[0] < 4 or collinear(pts):
            raise DegenerateInputError(
                f"the {what} are degenerate (fewer than 4 distinct, or all on a line); {spread}"
            )
        if pts.shape[0] == 4 and any(collinear(np.delete(pts, i, axis=0)) for i in range(4)):
            raise DegenerateInputError(f"three of the four {what} are on a line; {spread}")
    with opencv_errors("fit the homography", DegenerateInputError, spread):
        H, _ = cv2.findHomography(uv, xy, 0)
    if H is None or not np.isfinite(H).all():
        raise DegenerateInputError(f"the points are degenerate (no homography fits); {spread}")
    try:
        res = table_from_pixel(H, uv) - xy
    except LabkitError:
        raise DegenerateInputError(f"the fitted homography is singular; {spread}") from None
    rms = float(np.sqrt(np.mean(np.sum(res**2, axis=1))))
    return check_finite_result(np.asarray(H), "the homography", spread), rms
