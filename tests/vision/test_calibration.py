"""Calibration recovers a known synthetic camera: intrinsics and the eye-to-hand pose T_BC."""

import math

import cv2
import numpy as np
import pytest

import labkit.vision as lv
from labkit.errors import CalibrationError
from labkit.kinematics import SEED_ARM, rot_x, rot_y, rot_z
from labkit.vision.synthetic import checkerboard_view

K_TRUE = lv.intrinsics_matrix(620.0, 618.0, 322.5, 236.0)


def _board_views(dist=None, n=9, seed=0):
    rng = np.random.default_rng(seed)
    views = []
    for _ in range(n):
        T = (
            rot_z(rng.uniform(-0.3, 0.3))
            @ rot_x(rng.uniform(-0.45, 0.45))
            @ rot_y(rng.uniform(-0.45, 0.45))
        )
        T[:3, 3] = (
            -0.1 + rng.uniform(-0.04, 0.04),
            -0.0625 + rng.uniform(-0.03, 0.03),
            rng.uniform(0.55, 0.75),
        )
        views.append(
            checkerboard_view(K_TRUE, T, dist=dist, noise=2.0, seed=int(rng.integers(1 << 30)))
        )
    return views


@pytest.mark.slow
def test_intrinsics_recover_focal_length():
    cal = lv.calibrate_intrinsics(_board_views(), flags=cv2.CALIB_FIX_K3)
    assert abs(cal.K[0, 0] / K_TRUE[0, 0] - 1) < 0.005
    assert abs(cal.K[1, 1] / K_TRUE[1, 1] - 1) < 0.005
    assert np.hypot(cal.K[0, 2] - K_TRUE[0, 2], cal.K[1, 2] - K_TRUE[1, 2]) < 2.0
    assert cal.rms < 0.3 and len(cal.used) == 9


@pytest.mark.slow
def test_intrinsics_with_distortion():
    dist = np.array([-0.15, 0.05, 0.0, 0.0, 0.0])
    cal = lv.calibrate_intrinsics(
        _board_views(dist, seed=1), flags=cv2.CALIB_FIX_K3 | cv2.CALIB_ZERO_TANGENT_DIST
    )
    assert abs(cal.K[0, 0] / K_TRUE[0, 0] - 1) < 0.005
    assert cal.dist[0] == pytest.approx(-0.15, abs=0.03)


def test_intrinsics_errors():
    with pytest.raises(CalibrationError, match="found in 0 of 2"):
        lv.calibrate_intrinsics([np.zeros((48, 64), np.uint8)] * 2)
    with pytest.raises(CalibrationError, match="no images"):
        lv.calibrate_intrinsics([])


def _rotation_angle(R):
    return math.degrees(math.acos(np.clip((np.trace(R) - 1) / 2, -1, 1)))


def _arm_views(n=20, seed=0):
    """Flange poses T_06 from the seed arm's FK, with a marker (on the flange) in front of the
    camera."""
    rng = np.random.default_rng(seed)
    q = np.zeros((n, 6))
    q[:, 0] = rng.uniform(-0.6, 0.6, n)
    q[:, 1] = rng.uniform(0.2, 0.9, n)
    q[:, 2] = rng.uniform(0.8, 1.6, n)
    q[:, 3] = rng.uniform(-0.5, 0.5, n)
    q[:, 4] = rng.uniform(0.3, 1.2, n)
    q[:, 5] = rng.uniform(-1, 1, n)
    return SEED_ARM.fk(q)


@pytest.mark.parametrize("n_markers", [1, 4])
def test_eye_to_hand_recovers_T_BC(n_markers):
    rng = np.random.default_rng(11 + n_markers)
    cam = lv.PinholeCamera(K_TRUE, 640, 480, np.array([-0.1, 0.02, 0, 0, 0]))
    T_06 = _arm_views()
    centre = T_06[:, :3, 3].mean(axis=0)
    T_BC = lv.look_at(centre + [0.05, 0.6, 0.9], centre, up=[0, 0, 1])
    p_6 = np.array([[0.0, 0.0, 0.04], [0.03, 0.0, 0.04], [0.0, 0.03, 0.04], [0.03, 0.03, 0.06]])[
        :n_markers
    ]
    P_B = np.einsum("vij,mj->vmi", T_06[:, :3, :3], p_6) + T_06[:, None, :3, 3]
    uv = cam.project_from_base(P_B, T_BC)
    assert (uv > 0).all() and (uv[..., 0] < 640).all() and (uv[..., 1] < 480).all()
    uv_noisy = uv + rng.normal(0, 0.2, uv.shape)
    uv_noisy[3, 0] = np.nan  # one missed detection
    cal = lv.calibrate_eye_to_hand(T_06, uv_noisy, p_6, cam)
    assert cal.n_points == uv.shape[0] * n_markers - 1
    assert np.linalg.norm(cal.T_BC[:3, 3] - T_BC[:3, 3]) < 0.002
    assert _rotation_angle(cal.T_BC[:3, :3].T @ T_BC[:3, :3]) < 0.2
    assert 0.1 < cal.reprojection_rms < 0.4  # the 0.2 px noise, seen again
    assert cal.position_rms < 0.001


def test_eye_to_hand_errors():
    cam = lv.PinholeCamera(K_TRUE, 640, 480)
    T_06 = np.tile(np.eye(4), (3, 1, 1))
    with pytest.raises(CalibrationError, match="need at least 6"):
        lv.calibrate_eye_to_hand(T_06, np.zeros((3, 2)), [0, 0, 0.05], cam)
    T_06 = np.tile(np.eye(4), (8, 1, 1))
    T_06[:, 0, 3] = np.linspace(0.1, 0.5, 8)  # all on one line
    with pytest.raises(CalibrationError, match="one line"):
        lv.calibrate_eye_to_hand(T_06, np.full((8, 2), 300.0), [0, 0, 0.05], cam)


def test_eye_to_hand_from_marker_poses_with_noise():
    rng = np.random.default_rng(5)
    T_06 = _arm_views(12, seed=3)
    T_BC = lv.look_at([0.6, 0.5, 0.9], [0.3, 0.0, 0.2], up=[0, 0, 1])
    T_6M = np.eye(4)
    T_6M[:3, :3] = rot_z(0.4)[:3, :3]
    T_6M[:3, 3] = (0.01, -0.02, 0.07)
    T_CM = np.linalg.inv(T_BC) @ T_06 @ T_6M
    T_CM[:, :3, 3] += rng.normal(0, 2e-4, (12, 3))
    T_BC2, T_6M2 = lv.calibrate_eye_to_hand_from_poses(T_06, T_CM)
    assert np.linalg.norm(T_BC2[:3, 3] - T_BC[:3, 3]) < 0.002
    assert _rotation_angle(T_BC2[:3, :3].T @ T_BC[:3, :3]) < 0.2
    assert np.linalg.norm(T_6M2[:3, 3] - T_6M[:3, 3]) < 0.002


def test_direct_homography_matches_geometric_one():
    cam = lv.PinholeCamera(K_TRUE, 640, 480)
    T_BC = lv.look_at([0.3, 0.0, 1.0], [0.35, 0.05, 0.0], up=[1, 0, 0])
    xy = np.random.default_rng(2).uniform([0.1, -0.2], [0.6, 0.3], (12, 2))
    uv = cam.project_from_base(np.c_[xy, np.zeros(12)], T_BC)
    H, rms = lv.homography_from_correspondences(uv, xy)
    H2 = lv.table_homography(cam, T_BC)
    np.testing.assert_allclose(H / H[2, 2], H2 / H2[2, 2], rtol=1e-5, atol=1e-8)
    assert rms < 1e-6
