"""Thresholds, clean-up, the full detection chain on synthetic pepper scenes, bad input."""

import math

import numpy as np
import pytest

import labkit.vision as lv
from labkit.errors import ConfigurationError, InvalidImageError
from labkit.vision.synthetic import PEPPER_BGR, pepper_scene


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pipeline_finds_every_pepper_with_colour_and_pose(seed):
    img, truth = pepper_scene(640, 480, n=7, seed=seed)
    for colour in PEPPER_BGR:
        mask = lv.clean_mask(lv.pepper_mask(img, colour))
        blobs = lv.find_blobs(mask, min_area=100)
        want = [p for p in truth if p.colour == colour]
        assert len(blobs) == len(want)
        for p in want:
            b = min(blobs, key=lambda b: math.dist(b.centroid, p.centre))
            assert math.dist(b.centroid, p.centre) < 0.5
            if p.axes[0] / p.axes[1] >= 1.5:
                d = (b.orientation - p.angle + math.pi / 2) % math.pi - math.pi / 2
                assert abs(math.degrees(d)) < 1.5


def test_rgb_flag_and_rgba():
    img, truth = pepper_scene(320, 240, n=3, seed=4, noise=0)
    rgba = np.dstack([img[..., ::-1], np.full(img.shape[:2], 255, np.uint8)])
    np.testing.assert_array_equal(lv.pepper_mask(img, "red"), lv.pepper_mask(rgba, "red", rgb=True))
    # read RGB as if BGR: red and blue swap, the red pepper is lost
    assert not lv.pepper_mask(img[..., ::-1], "red").any()


def test_otsu_and_smoothing():
    rng = np.random.default_rng(3)
    img = np.full((60, 60), 40, np.uint8)
    img[20:40, 20:40] = 200
    noisy = np.clip(img + rng.normal(0, 15, img.shape), 0, 255).astype(np.uint8)
    mask, t = lv.otsu_threshold(lv.smooth(noisy, "gaussian", 5))
    assert 60 < t < 180
    assert abs(int(np.count_nonzero(mask)) - 400) < 30
    inv, _ = lv.otsu_threshold(noisy, invert=True)
    assert np.count_nonzero(inv) > 3000
    with pytest.raises(ConfigurationError, match="odd"):
        lv.smooth(img, "median", 4)


def test_hsv_range_validation():
    with pytest.raises(ConfigurationError, match="wraps"):
        lv.HSVRange((170, 0, 0), (10, 255, 255))
    with pytest.raises(ConfigurationError, match="unknown pepper colour"):
        lv.pepper_mask(np.zeros((2, 2, 3), np.uint8), "purple")


@pytest.mark.parametrize(
    "bad, match",
    [
        (None, "is None"),
        (np.zeros((0, 5), np.uint8), "empty"),
        (np.zeros((4, 4, 3), np.uint8), "single-channel"),
        (np.zeros((2, 2, 2, 2), np.uint8), "single-channel"),
        (np.zeros((4, 4), np.float32), "dtype uint8 or bool"),
        ("not an image", "dtype"),
    ],
)
def test_find_blobs_bad_input(bad, match):
    with pytest.raises(InvalidImageError, match=match):
        lv.find_blobs(bad)


def test_bad_colour_input_and_nan():
    with pytest.raises(InvalidImageError, match="colour image"):
        lv.pepper_mask(np.zeros((4, 4), np.uint8))
    f = np.zeros((4, 4))
    f[1, 2] = np.nan
    with pytest.raises(InvalidImageError, match="NaN"):
        lv.moments(f)
    with pytest.raises(InvalidImageError, match="NaN"):
        lv.pepper_mask(np.full((3, 3, 3), np.nan))
    with pytest.raises(InvalidImageError, match="reshape"):
        lv.pepper_mask(np.zeros(64, np.uint8))
    with pytest.raises(ValueError):  # every kit error is a ValueError
        lv.find_blobs(None)
