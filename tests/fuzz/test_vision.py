"""Hostile inputs for every public function of labkit.vision (see harness.py)."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import labkit.vision as lv
from labkit.vision import synthetic, template
from tests.fuzz.harness import FUZZ_SETTINGS, fuzz

K = lv.intrinsics_matrix(500.0, 500.0, 320.0, 240.0)
CAM = lv.PinholeCamera(K, 640, 480)
CAM_D = lv.PinholeCamera(K, 640, 480, dist=[0.1, -0.05, 0.001, 0.001, 0.0])
T_BC = lv.look_at([0.3, 0.0, 1.0], [0.3, 0.0, 0.0], up=[1, 0, 0])
SCENE, _ = synthetic.pepper_scene(160, 120, n=2, seed=0)
MASK = lv.clean_mask(lv.pepper_mask(SCENE))
GREY = np.full((40, 60), 30, np.uint8)
GREY[10:30, 20:40] = 200
BOX = np.zeros((40, 60), np.uint8)
BOX[10:25, 15:40] = 255
LABELS = lv.label_components(BOX)[1]
BLOB = lv.find_blobs(BOX)[0]
MOM = lv.moments(BOX, binary=True)
UV = np.array([[300.0, 200.0], [350.0, 210.0], [320.0, 260.0]])
P_C = np.array([[0.1, -0.05, 1.0], [0.0, 0.1, 2.0]])
PAIR = lv.StereoPair(K, baseline=0.12)
UV_L, UV_R = PAIR.project(P_C)
TABLE_UV = np.array([[0, 0], [100, 0], [0, 100], [100, 100], [50, 20]], float)
TABLE_XY = 0.001 * TABLE_UV + 0.2
H = lv.table_homography(CAM, T_BC)
RNG = np.random.default_rng(0)
RIGHT = (RNG.random((30, 80)) * 255).astype(np.uint8)
LEFT = np.roll(RIGHT, 6, axis=1)
T_CB = np.eye(4)
T_CB[:3, 3] = (-0.1, -0.0625, 0.6)
BOARD = synthetic.checkerboard_view(
    lv.intrinsics_matrix(250.0, 250.0, 159.5, 119.5), T_CB, image_size=(320, 240)
)
assert lv.find_checkerboard(BOARD) is not None
T_07 = np.tile(np.eye(4), (8, 1, 1))
T_07[:, :3, 3] = RNG.uniform([0.1, -0.2, 0.05], [0.5, 0.2, 0.4], (8, 3))
P_7 = np.array([0.0, 0.0, 0.05])
MARKER_UV = CAM.project_from_base(T_07[:, :3, 3] + P_7, T_BC)
TS = template.train_templates(
    {k: [synthetic.shape_mask(k, angle=a) for a in (0.0, 0.7)] for k in ("pepper", "disc")}
)
VIEW, PROJ = lv.pybullet_from_camera(K, T_BC, 640, 480)
RED = np.zeros((30, 40, 3), np.uint8)
RED[:] = 150
RED[10:20, 15:25] = (0, 0, 220)
HAND_EYE_BG = np.stack(
    [
        lv.look_at([0.3 + 0.05 * i, 0.02 * i, 0.3], [0.2, 0.1 * i, 0.0], up=[0, 0, 1])
        for i in range(4)
    ]
)
HAND_EYE_CM = np.linalg.inv(T_BC) @ HAND_EYE_BG


def grey_check(out):
    assert out.ndim == 2


SPECS = [
    # pre-processing and segmentation
    ("smooth", lv.smooth, (SCENE,), {"method": "gaussian", "ksize": 5, "rgb": False}),
    ("smooth median", lv.smooth, (GREY,), {"method": "median", "ksize": 3}),
    ("hsv_threshold", lv.hsv_threshold, (SCENE, "red"), {"rgb": False}),
    ("pepper_mask", lv.pepper_mask, (SCENE,), {"colours": ("red", "green"), "rgb": True}),
    ("otsu_threshold", lv.otsu_threshold, (GREY,), {"invert": False}),
    ("clean_mask", lv.clean_mask, (MASK,), {"open_size": 5, "close_size": 3}),
    ("label_components", lv.label_components, (BOX,), {"connectivity": 8}),
    ("split_touching", lv.split_touching, (MASK,), {"seed_ratio": 0.6, "connectivity": 8}),
    ("HSVRange", lv.HSVRange, ((20, 100, 80), (35, 255, 255)), {}),
    # blobs and moments
    (
        "find_blobs",
        lv.find_blobs,
        (MASK,),
        {"min_area": 10, "max_area": 5000, "connectivity": 8, "split": False, "seed_ratio": 0.6},
    ),
    ("find_blobs split", lv.find_blobs, (MASK,), {"split": True}),
    ("blobs_from_labels", lv.blobs_from_labels, (LABELS,), {"min_area": 1, "max_area": 500}),
    ("marker_pixel", lv.marker_pixel, (RED,), {"colour": "red", "rgb": False, "min_area": 4}),
    ("moments", lv.moments, (GREY,), {"binary": False}),
    ("hu_moments", lv.hu_moments, (MOM,), {}),
    ("centroid_from_moments", lv.centroid_from_moments, (MOM,), {}),
    ("orientation_from_moments", lv.orientation_from_moments, (MOM,), {}),
    ("axes_from_moments", lv.axes_from_moments, (MOM,), {}),
    # camera
    ("intrinsics_matrix", lv.intrinsics_matrix, (500.0, 510.0, 320.0, 240.0), {"skew": 0.0}),
    ("PinholeCamera", lv.PinholeCamera, (K, 640, 480), {"dist": np.zeros(5)}),
    ("PinholeCamera.project", CAM_D.project, (P_C,), {}),
    ("PinholeCamera.project_from_base", CAM.project_from_base, (P_C, np.eye(4)), {}),
    ("PinholeCamera.normalised_from_pixel", CAM_D.normalised_from_pixel, (UV,), {}),
    ("PinholeCamera.ray_from_pixel", CAM.ray_from_pixel, (UV,), {}),
    (
        "PinholeCamera.plane_point_from_pixel",
        CAM.plane_point_from_pixel,
        (UV, T_BC),
        {"z": 0.0, "normal": (0.0, 0.0, 1.0)},
    ),
    ("PinholeCamera.from_pybullet", lv.PinholeCamera.from_pybullet, (VIEW, PROJ, 640, 480), {}),
    ("normalised_from_pixel", lv.normalised_from_pixel, (UV, K), {}),
    ("pixel_from_normalised", lv.pixel_from_normalised, ([0.1, -0.05], K), {}),
    ("look_at", lv.look_at, ([0, 0, 1.0], [0, 0, 0]), {"up": [0, 1, 0]}),
    ("camera_from_pybullet", lv.camera_from_pybullet, (VIEW, PROJ, 640, 480), {}),
    ("pybullet_from_camera", lv.pybullet_from_camera, (K, T_BC, 640, 480), {"near": 0.01}),
    # calibration
    ("checkerboard_points", lv.checkerboard_points, ((3, 2), 0.5), {}),
    ("find_checkerboard", lv.find_checkerboard, (BOARD,), {"pattern_size": (9, 6), "rgb": False}),
    ("table_homography", lv.table_homography, (CAM, T_BC), {"z": 0.0}),
    ("table_from_pixel", lv.table_from_pixel, (H, UV), {"camera": CAM_D}),
    (
        "homography_from_correspondences",
        lv.homography_from_correspondences,
        (TABLE_UV, TABLE_XY),
        {},
    ),
    ("calibrate_eye_to_hand", lv.calibrate_eye_to_hand, (T_07, MARKER_UV, P_7, CAM), {}),
    (
        "calibrate_eye_to_hand_from_poses",
        lv.calibrate_eye_to_hand_from_poses,
        (HAND_EYE_BG, HAND_EYE_CM),
        {},
    ),
    # stereo
    ("depth_from_disparity", lv.depth_from_disparity, ([50.0, 25.0], 500.0, 0.1), {}),
    ("disparity_from_depth", lv.disparity_from_depth, ([2.0, 4.0], 500.0, 0.1), {}),
    ("depth_error", lv.depth_error, (1.0, 500.0, 0.1), {"disparity_error": 0.5}),
    ("StereoPair", lv.StereoPair, (K, 0.12), {}),
    ("StereoPair.project", PAIR.project, (P_C,), {}),
    ("StereoPair.triangulate", PAIR.triangulate, (UV_L, UV_R), {}),
    ("StereoPair.depth_error", PAIR.depth_error, ([1.0, 2.0],), {"disparity_error": 1.0}),
    (
        "StereoPair.disparity_map",
        PAIR.disparity_map,
        (LEFT, RIGHT),
        {"max_disparity": 16, "block": 5},
    ),
    # templates
    ("normalised_patch", lv.normalised_patch, (BOX,), {"blob": BLOB, "size": 48}),
    ("log_hu", template.log_hu, (BOX,), {}),
    ("TemplateSet.scores", TS.scores, (BOX,), {"blob": BLOB, "method": "template"}),
    ("TemplateSet.recognise", TS.recognise, (BOX,), {"method": "hu", "min_score": -5.0}),
    (
        "train_templates",
        lv.train_templates,
        ({"disc": [synthetic.shape_mask("disc")]},),
        {"size": 24},
    ),
    # synthetic images
    ("ellipse_mask", synthetic.ellipse_mask, ((20, 30), (10.0, 8.0), (5.0, 3.0)), {"angle": 0.3}),
    (
        "pepper_scene",
        synthetic.pepper_scene,
        (),
        {"width": 160, "height": 120, "n": 2, "seed": 1, "size": 10.0, "noise": 2.0},
    ),
    (
        "checkerboard_view",
        synthetic.checkerboard_view,
        (K, T_CB),
        {"image_size": (160, 120), "pattern_size": (4, 3), "square": 0.05, "supersample": 1},
    ),
    ("shape_mask", synthetic.shape_mask, ("triangle",), {"shape": (40, 40), "size": 12.0}),
]


@pytest.mark.parametrize("spec", SPECS, ids=[s[0] for s in SPECS])
@FUZZ_SETTINGS
@given(data=st.data())
def test_vision_functions_fail_typed_on_hostile_input(spec, data):
    _, fn, args, kwargs = spec
    fuzz(data, fn, args, kwargs)


@FUZZ_SETTINGS
@given(data=st.data())
def test_calibrate_intrinsics_fails_typed_on_hostile_input(data):
    views = [BOARD, BOARD, BOARD]
    fuzz(
        data,
        lv.calibrate_intrinsics,
        (views,),
        {"pattern_size": (9, 6), "square": 0.025, "flags": 0, "min_views": 1},
    )
