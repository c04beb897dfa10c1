"""Camera model: projection against OpenCV, back-projection round trips, PyBullet conversion."""

import cv2
import numpy as np
import pybullet
import pytest
from pybullet_utils.bullet_client import BulletClient

import labkit.vision as lv
from labkit.errors import ProjectionError, ShapeError
from labkit.kinematics import inverse_transform

K = lv.intrinsics_matrix(610.0, 605.0, 318.2, 243.9)
DIST = np.array([-0.21, 0.06, 0.0012, -0.0008, -0.01])


def test_project_matches_cv2_with_distortion():
    rng = np.random.default_rng(7)
    P = np.c_[rng.uniform(-0.3, 0.3, (50, 2)), rng.uniform(0.8, 1.5, 50)]
    cam = lv.PinholeCamera(K, 640, 480, DIST)
    ref = cv2.projectPoints(P, np.zeros(3), np.zeros(3), K, DIST)[0].reshape(-1, 2)
    np.testing.assert_allclose(cam.project(P), ref, atol=1e-9)
    assert cam.project(P.reshape(5, 10, 3)).shape == (5, 10, 2)


def test_ray_and_plane_round_trip():
    rng = np.random.default_rng(8)
    cam = lv.PinholeCamera(K, 640, 480, DIST)
    T_BC = lv.look_at([0.35, 0.05, 1.1], [0.4, 0.0, 0.0], up=[1, 0, 0])
    P_B = np.c_[rng.uniform(0.2, 0.6, (40, 2)) - [0, 0.3], np.full(40, 0.02)]
    uv = cam.project_from_base(P_B, T_BC)
    back = cam.plane_point_from_pixel(uv, T_BC, z=0.02)
    np.testing.assert_allclose(back, P_B, atol=1e-9)
    # rays are unit vectors pointing at the points
    P_C = (P_B - T_BC[:3, 3]) @ T_BC[:3, :3]
    rays = cam.ray_from_pixel(uv)
    np.testing.assert_allclose(rays, P_C / np.linalg.norm(P_C, axis=1, keepdims=True), atol=1e-9)
    # the table homography (the paper's relation matrix) agrees
    H = lv.table_homography(cam, T_BC, z=0.02)
    np.testing.assert_allclose(lv.table_from_pixel(H, uv, camera=cam), P_B[:, :2], atol=1e-9)


def test_projection_errors():
    cam = lv.PinholeCamera(K, 640, 480)
    with pytest.raises(ProjectionError, match="behind the camera"):
        cam.project([0.0, 0.0, -1.0])
    with pytest.raises(ShapeError):
        cam.project([1.0, 2.0])
    with pytest.raises(ShapeError, match="upper-triangular"):
        lv.PinholeCamera(np.eye(3) * [1, 1, 0], 640, 480)
    down = lv.look_at([0, 0, 1.0], [0, 0, 0], up=[1, 0, 0])
    with pytest.raises(ProjectionError, match="behind"):
        cam.plane_point_from_pixel([320.0, 240.0], down, z=2.0)


def test_pybullet_matrices_round_trip_and_known_values():
    view = pybullet.computeViewMatrix([0.5, 0.2, 1.0], [0.4, 0.0, 0.0], [0, 0, 1])
    proj = pybullet.computeProjectionMatrixFOV(50.0, 4 / 3, 0.05, 5.0)
    K2, T_WC = lv.camera_from_pybullet(view, proj, 640, 480)
    f = 240 / np.tan(np.radians(25.0))
    np.testing.assert_allclose(K2[[0, 1], [0, 1]], [f, f])
    np.testing.assert_allclose(T_WC[:3, 3], [0.5, 0.2, 1.0], atol=1e-6)
    z = np.array([0.4, 0.0, 0.0]) - [0.5, 0.2, 1.0]
    np.testing.assert_allclose(T_WC[:3, 2], z / np.linalg.norm(z), atol=1e-6)
    v2, p2 = lv.pybullet_from_camera(K2, T_WC, 640, 480, 0.05, 5.0)
    np.testing.assert_allclose(v2, view, atol=1e-6)
    np.testing.assert_allclose(p2, proj, atol=1e-6)


@pytest.fixture(scope="module")
def bullet():
    client = BulletClient(connection_mode=pybullet.DIRECT)
    yield client
    client.disconnect()


@pytest.mark.parametrize("cx, cy", [(319.5, 239.5), (301.3, 255.8)])
def test_rendered_marker_found_within_half_pixel(bullet, cx, cy):
    W, H = 640, 480
    K_r = lv.intrinsics_matrix(540.0, 540.0, cx, cy)
    T_WC = lv.look_at([0.45, 0.1, 0.9], [0.4, 0.0, 0.0], up=[1, 0, 0])
    view, proj = lv.pybullet_from_camera(K_r, T_WC, W, H)
    K_back, T_back = lv.camera_from_pybullet(view, proj, W, H)
    cam = lv.PinholeCamera(K_back, W, H)
    vis = bullet.createVisualShape(pybullet.GEOM_SPHERE, radius=0.015, rgbaColor=[1, 0, 0, 1])
    for pos in [(0.4, 0.0, 0.02), (0.3, 0.12, 0.05), (0.55, -0.12, 0.0)]:
        body = bullet.createMultiBody(baseMass=0, baseVisualShapeIndex=vis, basePosition=pos)
        rgba = bullet.getCameraImage(W, H, view, proj, renderer=pybullet.ER_TINY_RENDERER)[2]
        bullet.removeBody(body)
        img = np.reshape(np.asarray(rgba, np.uint8), (H, W, 4))
        found = lv.marker_pixel(img, "red", rgb=True)
        want = cam.project_from_base(pos, T_back)
        assert found is not None
        assert np.hypot(*(np.asarray(found) - want)) <= 0.5, (pos, found, want)
    assert np.allclose(inverse_transform(T_back) @ T_WC, np.eye(4), atol=1e-9)
