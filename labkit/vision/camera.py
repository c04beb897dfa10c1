"""The pinhole camera: intrinsics K, lens distortion, projection and back-projection.

Frames. The kit's camera frame C is OpenCV's: x right, y down, z forward (the optical axis).
A pixel (u, v) has u along the columns and v along the rows, pixel centres at integers.
``T_BC`` is the camera's pose in the robot base B (the eye-to-hand calibration result,
see :mod:`labkit.vision.calibration`), so a base point maps to the camera as
``P_C = R_BC^T (P_B - t_BC)``.

.. math::

    \\begin{pmatrix} u \\\\ v \\\\ 1 \\end{pmatrix} \\simeq K
    \\begin{pmatrix} x_d \\\\ y_d \\\\ 1 \\end{pmatrix}, \\quad
    K = \\begin{pmatrix} f_x & s & c_x \\\\ 0 & f_y & c_y \\\\ 0 & 0 & 1 \\end{pmatrix}

with :math:`(x_d, y_d)` the normalised point :math:`(X/Z, Y/Z)` after OpenCV's radial and
tangential (Brown-Conrady) distortion, coefficients ``(k1, k2, p1, p2, k3)``.

PyBullet. :func:`camera_from_pybullet` turns PyBullet's view and projection matrices --
flat, column-major 16-tuples in OpenGL's convention, whose eye frame E looks down -z with y
up -- into K and the camera pose ``T_WC`` in OpenCV's convention: ``R_EC = diag(1, -1, -1)``
flips y and z. :func:`pybullet_from_camera` goes the other way, so a rig can choose K and a
pose and render exactly that camera.

References
----------
R. Hartley, A. Zisserman, *Multiple View Geometry*, 2nd ed., ch. 6. OpenCV's camera
calibration documentation (the distortion model).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from labkit._validate import (
    as_count,
    as_float_array,
    as_poses,
    as_scalar,
    check_finite_result,
    opencv_errors,
)
from labkit.errors import ConfigurationError, ProjectionError, ShapeError

__all__ = [
    "MIN_DEPTH",
    "UNDISTORT_CRITERIA",
    "R_EC",
    "PinholeCamera",
    "intrinsics_matrix",
    "normalised_from_pixel",
    "pixel_from_normalised",
    "look_at",
    "camera_from_pybullet",
    "pybullet_from_camera",
]

#: Points closer to the camera plane than this (metres) cannot be projected.
MIN_DEPTH = 1e-9
#: Iterations and tolerance of OpenCV's fixed-point undistortion (its default, 5 iterations,
#: leaves errors of ~0.1 px near the image corners for strong distortion).
UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12)
#: Rotation from OpenGL's eye frame E (x right, y up, looking down -z) to OpenCV's C.
R_EC = np.diag([1.0, -1.0, -1.0])
#: Smallest focal length (pixels) the kit accepts: below it pixel / f overflows.
MIN_FOCAL = 1e-6
#: Largest image side (pixels) a camera or a synthetic image may have (a 20000 x 20000 colour
#: image is 1.2 GB).
MAX_IMAGE_SIDE = 20_000


def intrinsics_matrix(fx: float, fy: float, cx: float, cy: float, skew: float = 0.0) -> np.ndarray:
    """The 3 x 3 intrinsics matrix K.

    >>> intrinsics_matrix(500, 500, 319.5, 239.5)
    array([[500. ,   0. , 319.5],
           [  0. , 500. , 239.5],
           [  0. ,   0. ,   1. ]])
    """
    fx, fy = (as_scalar(f, name, minimum=MIN_FOCAL) for f, name in ((fx, "fx"), (fy, "fy")))
    cx, cy, skew = (as_scalar(v, name) for v, name in ((cx, "cx"), (cy, "cy"), (skew, "skew")))
    return np.array([[fx, skew, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]], np.float64)


def pixel_from_normalised(xy, K) -> np.ndarray:
    r"""Pixels (..., 2) of normalised coordinates (x, y) = (X/Z, Y/Z) (..., 2), no distortion.

    .. math:: u = f_x x + s y + c_x, \qquad v = f_y y + c_y

    (the module's projection with its skew s = K[0, 1]; Hartley & Zisserman eq. 6.4).

    >>> K = np.array([[500.0, 0, 320], [0, 500.0, 240], [0, 0, 1]])
    >>> pixel_from_normalised([0.1, -0.05], K)
    array([370., 215.])
    """
    xy = as_float_array(xy, "xy", (2,))
    K = _as_K(K)
    return np.stack(
        [K[0, 0] * xy[..., 0] + K[0, 1] * xy[..., 1] + K[0, 2], K[1, 1] * xy[..., 1] + K[1, 2]],
        axis=-1,
    )


def normalised_from_pixel(uv, K) -> np.ndarray:
    """Normalised coordinates (..., 2) of undistorted pixels (..., 2): the inverse of
    :func:`pixel_from_normalised`, skew included.

    >>> K = np.array([[500.0, 0, 320], [0, 500.0, 240], [0, 0, 1]])
    >>> normalised_from_pixel([370.0, 215.0], K)
    array([ 0.1 , -0.05])
    >>> Ks = np.array([[500.0, 50.0, 320], [0, 500.0, 240], [0, 0, 1]])   # with skew
    >>> normalised_from_pixel(pixel_from_normalised([0.1, -0.05], Ks), Ks)
    array([ 0.1 , -0.05])
    """
    uv = as_float_array(uv, "uv", (2,))
    K = _as_K(K)
    y = (uv[..., 1] - K[1, 2]) / K[1, 1]
    x = (uv[..., 0] - K[0, 2] - K[0, 1] * y) / K[0, 0]
    return np.stack([x, y], axis=-1)


def _as_K(K) -> np.ndarray:
    K = as_float_array(K, "K", (3, 3))
    if (
        K.ndim != 2
        or K[0, 0] < MIN_FOCAL
        or K[1, 1] < MIN_FOCAL
        or np.any(K[2] != (0, 0, 1))
        or K[1, 0] != 0
    ):
        raise ShapeError(
            "K must be a single upper-triangular 3 x 3 matrix "
            "[[fx, s, cx], [0, fy, cy], [0, 0, 1]] "
            f"with fx, fy >= {MIN_FOCAL:g} px, got {np.array2string(np.asarray(K), precision=3)}"
        )
    return K


def _as_dist(dist) -> np.ndarray:
    if dist is None:
        return np.zeros(5)
    d = as_float_array(dist, "distortion", ()).ravel()
    if d.size not in (4, 5) or np.abs(d).max() > MAX_DISTORTION:
        raise ShapeError(
            f"distortion must be 4 or 5 values (k1, k2, p1, p2[, k3]) within +-{MAX_DISTORTION:g}, "
            f"got {d}"
        )
    return np.pad(d, (0, 5 - d.size))


#: Largest distortion coefficient accepted (real lenses have |k| below about 10).
MAX_DISTORTION = 1e3


def as_image_size(width, height) -> tuple[int, int]:
    """``(width, height)`` as positive ints of at most :data:`MAX_IMAGE_SIDE` pixels."""
    return (
        as_count(width, "width", MAX_IMAGE_SIDE, minimum=1),
        as_count(height, "height", MAX_IMAGE_SIDE, minimum=1),
    )


@dataclass(frozen=True)
class PinholeCamera:
    """A pinhole camera with OpenCV's distortion model.

    Parameters
    ----------
    K : array_like, (3, 3)
    width, height : int
        Image size in pixels.
    dist : array_like, (5,)
        ``(k1, k2, p1, p2, k3)``; zeros for an ideal (e.g. rendered) camera.

    Examples
    --------
    >>> import numpy as np
    >>> cam = PinholeCamera(intrinsics_matrix(500, 500, 320, 240), 640, 480)
    >>> cam.project([0.1, -0.05, 1.0])
    array([370., 215.])
    >>> cam.ray_from_pixel([370.0, 215.0]) * np.sqrt(1 + 0.1**2 + 0.05**2)
    array([ 0.1 , -0.05,  1.  ])
    """

    K: np.ndarray
    width: int
    height: int
    dist: np.ndarray = field(default_factory=lambda: np.zeros(5))

    def __post_init__(self):
        object.__setattr__(self, "K", _as_K(self.K))
        object.__setattr__(self, "dist", _as_dist(self.dist))
        w, h = as_image_size(self.width, self.height)
        object.__setattr__(self, "width", w)
        object.__setattr__(self, "height", h)

    @classmethod
    def from_pybullet(
        cls, view_matrix, projection_matrix, width: int, height: int
    ) -> tuple["PinholeCamera", np.ndarray]:
        """The camera and its world pose ``T_WC`` from PyBullet's matrices (see
        :func:`camera_from_pybullet`).
        """
        K, T_WC = camera_from_pybullet(view_matrix, projection_matrix, width, height)
        return cls(K, width, height), T_WC

    @property
    def fx(self) -> float:
        return float(self.K[0, 0])

    @property
    def fy(self) -> float:
        return float(self.K[1, 1])

    @property
    def has_distortion(self) -> bool:
        return bool(np.any(self.dist != 0))

    def project(self, P_C) -> np.ndarray:
        """Pixels (..., 2) of points (..., 3) in the camera frame, with distortion.

        Raises :class:`~labkit.errors.ProjectionError` for a point at or behind the camera
        (Z <= :data:`MIN_DEPTH`), whose pixel does not exist.
        """
        P = as_float_array(P_C, "P_C", (3,))
        Z = P[..., 2]
        if np.any(Z <= MIN_DEPTH):
            i = np.unravel_index(int(np.argmax(Z <= MIN_DEPTH)), Z.shape) if Z.ndim else ()
            raise ProjectionError(
                f"point P_C{list(i)} = {P[i]} is at or behind the camera (Z must be > 0 in the "
                "camera frame); transform base points with project_from_base(P_B, T_BC)"
            )
        with np.errstate(over="ignore", invalid="ignore"):
            x, y = P[..., 0] / Z, P[..., 1] / Z
            if self.has_distortion:
                k1, k2, p1, p2, k3 = self.dist
                r2 = x * x + y * y
                radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
                x, y = (
                    x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x),
                    y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y,
                )
            xy = np.stack([x, y], axis=-1)
            uv = np.stack(
                [
                    self.K[0, 0] * xy[..., 0] + self.K[0, 1] * xy[..., 1] + self.K[0, 2],
                    self.K[1, 1] * xy[..., 1] + self.K[1, 2],
                ],
                axis=-1,
            )
        return check_finite_result(
            uv, "the projected pixel", "the point is too far off the optical axis for its depth"
        )

    def project_from_base(self, P_B, T_BC) -> np.ndarray:
        """Pixels (..., 2) of points (..., 3) given in the base frame, camera pose ``T_BC``."""
        T = _one_pose(T_BC, "T_BC")
        P = as_float_array(P_B, "P_B", (3,))
        R, t = T[:3, :3], T[:3, 3]
        return self.project((P - t) @ R)

    def normalised_from_pixel(self, uv) -> np.ndarray:
        """Undistorted normalised coordinates (x, y) = (X/Z, Y/Z) of pixels (..., 2)."""
        uv = as_float_array(uv, "uv", (2,))
        if self.has_distortion:
            flat = uv.reshape(-1, 1, 2)
            with opencv_errors("undistort the pixels", ProjectionError):
                xy = cv2.undistortPoints(
                    flat, self.K, self.dist, None, None, None, UNDISTORT_CRITERIA
                ).reshape(uv.shape)
            return check_finite_result(
                xy, "the undistorted point", "the pixels are far outside the lens model's range"
            )
        return normalised_from_pixel(uv, self.K)

    def ray_from_pixel(self, uv) -> np.ndarray:
        """Unit direction (..., 3) in the camera frame of the ray through pixels (..., 2)."""
        xy = self.normalised_from_pixel(uv)
        d = np.concatenate([xy, np.ones(xy.shape[:-1] + (1,))], axis=-1)
        return d / np.linalg.norm(d, axis=-1, keepdims=True)

    def plane_point_from_pixel(
        self, uv, T_BC, z: float = 0.0, normal=(0.0, 0.0, 1.0)
    ) -> np.ndarray:
        """Base-frame point (..., 3) where the ray of pixel(s) (..., 2) meets a plane.

        The plane is ``normal . P_B = z`` in the base frame; the default is the table
        plane ``z_B = z``. This is what the paper's "calibration relation matrix" does for a
        centroid (eq. 29) found on the table (see :func:`labkit.vision.table_homography`).

        Examples
        --------
        A camera 1 m above the base origin, looking straight down:

        >>> import numpy as np
        >>> cam = PinholeCamera(intrinsics_matrix(500, 500, 320, 240), 640, 480)
        >>> T_BC = np.eye(4); T_BC[:3, :3] = np.diag([1.0, -1.0, -1.0]); T_BC[2, 3] = 1.0
        >>> cam.plane_point_from_pixel([370.0, 240.0], T_BC, z=0.0)
        array([0.1, 0. , 0. ])
        """
        T = _one_pose(T_BC, "T_BC")
        n = as_float_array(normal, "normal", (3,))
        if n.shape != (3,) or not np.linalg.norm(n) > 0:
            raise ShapeError(f"normal must be one non-zero vector (3,), got {n}")
        n = n / np.linalg.norm(n)
        z = as_scalar(z, "z")
        d_C = self.ray_from_pixel(uv)
        R, o = T[:3, :3], T[:3, 3]
        d_B = d_C @ R.T
        denom = d_B @ n
        if np.any(np.abs(denom) < 1e-12):
            raise ProjectionError("a pixel's ray is parallel to the plane; it never meets it")
        lam = (z - o @ n) / denom
        if np.any(lam <= 0):
            raise ProjectionError(
                "the plane is behind the camera for some pixels (check T_BC and the plane height z)"
            )
        return check_finite_result(
            o + lam[..., None] * d_B, "the plane point", "the ray meets the plane too far away"
        )


def _one_pose(T, name: str) -> np.ndarray:
    T = as_poses(T, name)
    if T.shape != (4, 4):
        raise ShapeError(f"expected one pose {name} of shape (4, 4), got {T.shape}")
    return T


def look_at(eye, target, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """Pose ``T_WC`` of an OpenCV camera at ``eye`` looking at ``target``.

    The camera's z axis points at the target and its image "up" (-y) is as close to ``up``
    as possible.

    >>> import numpy as np
    >>> T = look_at([0, 0, 1.0], [0, 0, 0], up=[0, 1, 0])
    >>> np.round(T[:3, 2], 6).tolist(), np.round(T[:3, 1], 6).tolist()
    ([0.0, 0.0, -1.0], [0.0, -1.0, 0.0])
    """
    eye = as_float_array(eye, "eye", (3,))
    target = as_float_array(target, "target", (3,))
    up = as_float_array(up, "up", (3,))
    if eye.shape != (3,) or target.shape != (3,) or up.shape != (3,):
        raise ShapeError(
            f"look_at takes one eye, target and up vector (3,) each, got shapes {eye.shape}, "
            f"{target.shape}, {up.shape}"
        )
    z = target - eye
    if np.linalg.norm(z) < 1e-12:
        raise ConfigurationError("eye and target coincide; the viewing direction is undefined")
    z = z / np.linalg.norm(z)
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-9:
        raise ConfigurationError(
            "the 'up' vector is parallel to the viewing direction; choose another"
        )
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, eye
    return T


def _gl_matrix(m, name: str) -> np.ndarray:
    arr = as_float_array(m, name, ())
    if arr.size != 16 or arr.shape not in ((16,), (4, 4)):
        raise ShapeError(
            f"{name} must have 16 values (PyBullet's flat column-major 4 x 4), got shape "
            f"{arr.shape}"
        )
    return arr.reshape(4, 4, order="F") if arr.ndim == 1 else arr.reshape(4, 4)


def camera_from_pybullet(
    view_matrix, projection_matrix, width: int, height: int
) -> tuple[np.ndarray, np.ndarray]:
    """Intrinsics K and world pose ``T_WC`` (OpenCV frame) from PyBullet's camera matrices.

    PyBullet's ``computeViewMatrix`` / ``computeProjectionMatrixFOV`` return flat 16-tuples
    in column-major order (OpenGL). The view matrix V maps world points into the eye frame E
    (x right, y up, z backwards): ``T_EW = V``; the kit's camera frame C has y and z flipped,
    ``T_CW = diag(1, -1, -1, 1) V``. For the projection matrix P, a camera point
    ``(X, Y, Z)`` (Z > 0 in front) lands at normalised device coordinates
    ``x_ndc = P00 X / Z - P02`` and ``y_ndc = -P11 Y / Z - P12``. PyBullet's
    ``ER_TINY_RENDERER`` puts pixel centres at integer window coordinates
    ``(x_ndc + 1) W / 2`` and ``(y_ndc + 1) H / 2`` and then flips the rows (row 0 at the
    top), so ``u = (x_ndc + 1) W / 2`` and ``v = H - 1 - (y_ndc + 1) H / 2`` -- not the
    half-pixel-centred OpenGL rule; the kit's test measures this on rendered spheres:

    .. math::

        f_x = P_{00} W / 2,\\quad f_y = P_{11} H / 2,\\quad
        c_x = (1 - P_{02}) W / 2,\\quad c_y = (1 + P_{12}) H / 2 - 1

    Parameters
    ----------
    view_matrix, projection_matrix : sequence of 16 floats, or (4, 4) arrays (row-major)
    width, height : int
        The image size passed to ``getCameraImage``.

    Returns
    -------
    K : ndarray, (3, 3)
    T_WC : ndarray, (4, 4)

    Examples
    --------
    >>> import numpy as np, pybullet as p
    >>> view = p.computeViewMatrix([0, 0, 1], [0, 0, 0], [0, 1, 0])
    >>> proj = p.computeProjectionMatrixFOV(60, 640 / 480, 0.01, 10)
    >>> K, T_WC = camera_from_pybullet(view, proj, 640, 480)
    >>> np.round(K, 3)
    array([[415.692,   0.   , 320.   ],
           [  0.   , 415.692, 239.   ],
           [  0.   ,   0.   ,   1.   ]])
    >>> np.round(T_WC[:3, 3], 6).tolist(), np.round(T_WC[:3, 2], 6).tolist()
    ([0.0, 0.0, 1.0], [0.0, 0.0, -1.0])
    """
    V = _gl_matrix(view_matrix, "view_matrix")
    P = _gl_matrix(projection_matrix, "projection_matrix")
    if abs(P[3, 2] + 1.0) > 1e-9 or abs(P[3, 3]) > 1e-9:
        raise ConfigurationError(
            "projection_matrix is not an OpenGL perspective matrix (its last row should be "
            "[0, 0, -1, 0]); "
            "pass the output of computeProjectionMatrixFOV or computeProjectionMatrix"
        )
    w, h = (float(v) for v in as_image_size(width, height))
    K = np.array(
        [
            [P[0, 0] * w / 2, -P[0, 1] * w / 2, (1 - P[0, 2]) * w / 2],
            [0.0, P[1, 1] * h / 2, (1 + P[1, 2]) * h / 2 - 1.0],
            [0.0, 0.0, 1.0],
        ]
    )
    K = _as_K(K)  # a projection matrix with a non-positive focal length is no camera
    T_CW = np.eye(4)
    T_CW[:3, :] = R_EC @ V[:3, :]
    T_CW = as_poses(T_CW, "view_matrix")
    R, t = T_CW[:3, :3], T_CW[:3, 3]
    T_WC = np.eye(4)
    T_WC[:3, :3], T_WC[:3, 3] = R.T, -R.T @ t
    return K, T_WC


def pybullet_from_camera(
    K, T_WC, width: int, height: int, near: float = 0.01, far: float = 10.0
) -> tuple[tuple, tuple]:
    """PyBullet view and projection matrices (flat 16-tuples) that render camera K at ``T_WC``.

    The inverse of :func:`camera_from_pybullet`; K may have any principal point (an
    off-centre frustum) but no skew.

    >>> import numpy as np
    >>> K = np.array([[500.0, 0, 300.5], [0, 510.0, 250.5], [0, 0, 1]])
    >>> T = look_at([0.5, 0, 1.0], [0.5, 0, 0], up=[1, 0, 0])
    >>> view, proj = pybullet_from_camera(K, T, 640, 480)
    >>> K2, T2 = camera_from_pybullet(view, proj, 640, 480)
    >>> np.allclose(K2, K) and np.allclose(T2, T)
    True
    """
    K = _as_K(K)
    T = _one_pose(T_WC, "T_WC")
    near, far = as_scalar(near, "near", above=0.0), as_scalar(far, "far", above=0.0)
    if not near < far:
        raise ConfigurationError(f"need 0 < near < far, got near={near}, far={far}")
    w, h = (float(v) for v in as_image_size(width, height))
    P = np.zeros((4, 4))
    P[0, 0] = 2 * K[0, 0] / w
    P[0, 1] = -2 * K[0, 1] / w
    P[0, 2] = 1 - 2 * K[0, 2] / w
    P[1, 1] = 2 * K[1, 1] / h
    P[1, 2] = 2 * (K[1, 2] + 1.0) / h - 1
    P[2, 2] = -(far + near) / (far - near)
    P[2, 3] = -2 * far * near / (far - near)
    P[3, 2] = -1.0
    R, t = T[:3, :3], T[:3, 3]
    V = np.eye(4)
    V[:3, :3] = R_EC @ R.T
    V[:3, 3] = R_EC @ (-R.T @ t)
    return tuple(V.ravel(order="F").tolist()), tuple(P.ravel(order="F").tolist())
