"""The vision functions refuse what they cannot compute, with the kit's typed errors."""

import numpy as np
import pytest

import labkit.vision as lv
from labkit import errors
from labkit.vision import synthetic

K = lv.intrinsics_matrix(500.0, 500.0, 320.0, 240.0)


@pytest.mark.parametrize("shape", [(1, 1), (1, 1, 3), (3, 2), (9, 9)])
def test_find_checkerboard_in_a_tiny_image_finds_nothing(shape):
    assert lv.find_checkerboard(np.zeros(shape, np.uint8)) is None


@pytest.mark.parametrize("pattern", [(1e155, 6), (0, 6), (9,), None, (9.5, 6)])
def test_find_checkerboard_refuses_a_pattern_that_is_no_pattern(pattern):
    with pytest.raises(errors.CalibrationError, match="pattern|inner corners"):
        lv.find_checkerboard(np.zeros((60, 60), np.uint8), pattern_size=pattern)


@pytest.mark.parametrize(
    "uv",
    [
        np.array([[0, 0], [1, 1], [2, 2], [3, 3], [4, 4]], float),  # one line
        np.array([[0, 0], [0, 0], [0, 0], [0, 0]], float),  # one point
        np.array([[0, 0], [1, 0], [2, 0], [0, 1]], float),  # three of four on a line
    ],
)
def test_homography_from_degenerate_points_is_a_typed_error_not_a_nan_rms(uv):
    with pytest.raises(errors.DegenerateInputError, match="line|distinct"):
        lv.homography_from_correspondences(uv, 0.001 * uv + 0.2)


def test_a_homography_from_good_points_is_still_exact():
    uv = np.array([[0, 0], [100, 0], [0, 100], [100, 100], [50, 20]], float)
    H, rms = lv.homography_from_correspondences(uv, 0.001 * uv + 0.2)
    assert rms < 1e-6 and np.allclose(lv.table_from_pixel(H, uv), 0.001 * uv + 0.2, atol=1e-6)


@pytest.mark.parametrize("f", [float("nan"), float("inf"), 0.0, -1.0, 1e-300, "500", None])
def test_intrinsics_matrix_refuses_nan_as_it_refuses_zero(f):
    with pytest.raises(errors.ConfigurationError, match="fx"):
        lv.intrinsics_matrix(f, 500.0, 320.0, 240.0)


@pytest.mark.parametrize("c", [float("nan"), float("inf"), 1e300])
def test_intrinsics_matrix_refuses_a_principal_point_that_is_not_a_pixel(c):
    with pytest.raises(errors.LabkitError):
        lv.intrinsics_matrix(500.0, 500.0, c, 240.0)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"width": -1},
        {"width": 10**9},
        {"n": 10**6},
        {"n": -2},
        {"size": float("nan")},
        {"size": 1e6},
        {"seed": -1},
        {"noise": float("inf")},
    ],
)
def test_synthetic_scenes_refuse_sizes_and_counts_they_cannot_allocate(kwargs):
    with pytest.raises(errors.ConfigurationError):
        synthetic.pepper_scene(**{"width": 160, "height": 120, "n": 2, **kwargs})


def test_a_checkerboard_view_too_large_to_render_is_refused_before_allocating():
    T = np.eye(4)
    T[2, 3] = 0.6
    with pytest.raises(errors.ConfigurationError, match="ray samples"):
        synthetic.checkerboard_view(K, T, image_size=(20000, 20000), supersample=8)


def test_opencv_errors_become_typed_errors_with_opencvs_reason():
    from labkit._validate import opencv_errors

    with pytest.raises(errors.InvalidImageError, match=r"OpenCV could not blur .*; try again"):
        with opencv_errors("blur", errors.InvalidImageError, "try again"):
            import cv2

            cv2.GaussianBlur(np.zeros((4, 4), np.uint8), (4, 4), 0)  # even kernel: cv2.error


@pytest.mark.parametrize("Z", [[0.0, 1.0], [float("inf"), 1.0], [1e-300, 1.0]])
def test_stereo_refuses_depths_it_cannot_map_to_a_finite_disparity(Z):
    with pytest.raises(errors.LabkitError):
        lv.disparity_from_depth(Z, 500.0, 0.1)


def test_an_infinite_disparity_is_no_match_not_a_zero_depth():
    with pytest.raises(errors.ProjectionError):
        lv.depth_from_disparity([np.inf, 10.0], 500.0, 0.1)
    assert lv.depth_from_disparity([np.inf, 10.0], 500.0, 0.1, invalid=-1.0).tolist() == [
        -1.0,
        5.0,
    ]
