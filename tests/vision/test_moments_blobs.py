"""Moments (eqs. 27-29) against cv2.moments; blobs on discs and ellipses with known answers."""

import math

import cv2
import numpy as np
import pytest

import labkit.vision as lv
from labkit.vision.moments import MOMENT_KEYS
from labkit.vision.synthetic import ellipse_mask

RNG_SEED = 20200128


def _close(a: dict, b: dict, rtol=1e-9):
    # Relative to the size of the moments of the same order: a central moment that is 0 in
    # exact arithmetic (mu11 of an axis-aligned shape) is compared on that scale, not with itself.
    for k in MOMENT_KEYS:
        order = sum(int(c) for c in k[-2:])
        scale = max(
            abs(b[kk])
            for kk in MOMENT_KEYS
            if kk[:-2] == k[:-2] and sum(int(c) for c in kk[-2:]) == order
        )
        assert abs(a[k] - b[k]) <= rtol * max(scale, 1e-300), (k, a[k], b[k])


@pytest.mark.parametrize("seed", range(4))
def test_moments_equal_cv2_on_grey_and_binary(seed):
    rng = np.random.default_rng(RNG_SEED + seed)
    img = (rng.random((57, 83)) * 255).astype(np.uint8)
    img[rng.random(img.shape) < 0.5] = 0
    _close(lv.moments(img), cv2.moments(img))
    _close(lv.moments(img, binary=True), cv2.moments(img, binaryImage=True))
    f = rng.random((40, 31))
    _close(lv.moments(f), cv2.moments(f))


def _exact_central(mask, p, q):
    from fractions import Fraction

    ys, xs = np.nonzero(mask)
    n = len(xs)
    xb, yb = Fraction(int(xs.sum()), n), Fraction(int(ys.sum()), n)
    return float(sum((int(x) - xb) ** p * (int(y) - yb) ** q for x, y in zip(xs, ys)))


def test_moments_of_ellipse_far_from_origin_and_hu():
    m = ellipse_mask((480, 640), (512.3, 401.7), (40, 15), 0.6)
    ours, ref = lv.moments(m, binary=True), cv2.moments(m, binaryImage=True)
    # Raw moments: exact sums, equal to OpenCV's to 1e-9.
    for k in ("m00", "m10", "m01", "m20", "m11", "m02", "m30", "m21", "m12", "m03"):
        assert ours[k] == pytest.approx(ref[k], rel=1e-12)
    # Central moments: OpenCV derives them from the raw ones (m30 - 3 xbar m20 + ...), which
    # cancels ~1e11 down to ~1e4 far from the origin; the numpy code sums (x - xbar)^p directly.
    # Both agree with the exact (rational) value, ours more closely.
    for k in ("mu20", "mu11", "mu02", "mu30", "mu21", "mu12", "mu03"):
        exact = _exact_central(m, int(k[2]), int(k[3]))
        raw = abs(ref["m" + k[2:]])
        assert abs(ours[k] - exact) <= 1e-12 * raw
        assert abs(ref[k] - exact) <= 1e-14 * raw + 1e-9 * abs(exact)
        assert abs(ours[k] - exact) <= abs(ref[k] - exact) + 1e-9
    np.testing.assert_allclose(
        lv.hu_moments(ours), cv2.HuMoments(ref).ravel(), rtol=1e-7, atol=1e-15
    )


def test_moments_keys_and_empty():
    m = lv.moments(np.zeros((5, 5), np.uint8))
    assert list(m) == list(cv2.moments(np.zeros((5, 5), np.uint8)))
    assert all(v == 0.0 for v in m.values())
    assert lv.centroid_from_moments(m) is None and lv.orientation_from_moments(m) is None


def test_moment_by_hand():
    f = np.zeros((4, 4))
    f[1, 2] = 2.0  # x = 2, y = 1, mass 2
    f[3, 0] = 1.0  # x = 0, y = 3
    m = lv.moments(f)
    assert m["m00"] == 3 and m["m10"] == 4 and m["m01"] == 5 and m["m11"] == 4 and m["m21"] == 8
    assert lv.centroid_from_moments(m) == pytest.approx((4 / 3, 5 / 3))


def _cases(n=24):
    rng = np.random.default_rng(RNG_SEED)
    for _ in range(n):
        a = rng.uniform(15, 40)  # ellipses of >= ~350 pixels; a 8 x 5 px one is off by ~1 deg
        elong = rng.uniform(1.5, 3.0)
        yield (
            (rng.uniform(50, 150), rng.uniform(50, 110)),
            (a, a / elong),
            rng.uniform(-np.pi / 2, np.pi / 2),
        )


def _angle_diff(a, b):
    d = (a - b + np.pi / 2) % np.pi - np.pi / 2
    return abs(d)


def test_ellipse_centroid_and_orientation_within_tolerance():
    worst_c = worst_o = 0.0
    for centre, axes, angle in _cases():
        [b] = lv.find_blobs(ellipse_mask((160, 200), centre, axes, angle))
        worst_c = max(worst_c, math.dist(b.centroid, centre))
        worst_o = max(worst_o, _angle_diff(b.orientation, angle))
        assert -np.pi / 2 < b.orientation <= np.pi / 2
        assert b.major_axis / 2 == pytest.approx(axes[0], rel=0.05)
        assert b.minor_axis / 2 == pytest.approx(axes[1], rel=0.08)
    assert worst_c <= 0.2
    assert math.degrees(worst_o) <= 0.5


@pytest.mark.parametrize("r", [5.0, 6.5, 20.0])  # r = 3 px (28 pixels): 0.24 px off
def test_disc_centroid_subpixel(r):
    rng = np.random.default_rng(int(r * 10))
    for _ in range(10):
        c = rng.uniform(30, 50, 2)
        [b] = lv.find_blobs(ellipse_mask((80, 80), c, (r, r)))
        assert math.dist(b.centroid, c) <= 0.2


def test_orientation_convention_and_range():
    # major axis along +x towards +y at 30 degrees: y grows with x (down-right on screen)
    [b] = lv.find_blobs(ellipse_mask((100, 100), (50, 50), (30, 10), math.radians(30)))
    assert math.degrees(b.orientation) == pytest.approx(30, abs=0.5)
    # a vertical bar gives +pi/2, never -pi/2 (atan2(+-0, negative) = +-pi)
    bar = np.zeros((100, 100), np.uint8)
    bar[20:80, 45:56] = 1
    [b] = lv.find_blobs(bar)
    assert b.orientation == math.pi / 2
    assert (
        lv.orientation_from_moments(
            {"m00": 1.0, "m10": 0, "m01": 0, "mu20": 1.0, "mu02": 2.0, "mu11": -0.0}
        )
        == math.pi / 2
    )
    # agreement with the numpy moments
    m = ellipse_mask((100, 100), (40.3, 55.2), (25, 12), -1.1)
    [b] = lv.find_blobs(m)
    mm = lv.moments(m, binary=True)
    assert b.orientation == pytest.approx(lv.orientation_from_moments(mm), abs=1e-12)
    assert b.centroid == pytest.approx(lv.centroid_from_moments(mm), abs=1e-9)


def test_find_blobs_several_targets_area_filter_and_empty():
    m = np.zeros((100, 200), np.uint8)
    m |= ellipse_mask(m.shape, (40, 50), (20, 10), 0.3)
    m |= ellipse_mask(m.shape, (140, 40), (25, 15), -0.7)
    m[90, 190] = 255  # a speck
    blobs = lv.find_blobs(m)
    assert len(blobs) == 3
    big = lv.find_blobs(m, min_area=10)
    assert [tuple(np.round(b.centroid)) for b in big] == [(140, 40), (40, 50)]
    assert lv.find_blobs(m, min_area=10, max_area=700)[0].centroid == pytest.approx(
        (40, 50), abs=0.2
    )
    assert lv.find_blobs(np.zeros((10, 10), bool)) == []
    x, y, w, h = big[1].bbox
    assert m[y : y + h, x : x + w].any() and not m[:y, 20:60].any()


def test_split_touching_discs():
    m = ellipse_mask((80, 140), (45, 40), (22, 22)) | ellipse_mask((80, 140), (83, 40), (22, 22))
    assert len(lv.find_blobs(m)) == 1
    blobs = lv.find_blobs(m, split=True)
    assert len(blobs) == 2
    xs = sorted(b.centroid[0] for b in blobs)
    assert xs == pytest.approx([45 - 1.5, 83 + 1.5], abs=2.0)  # the lens-shaped overlap is shared
    assert sum(b.area for b in blobs) == pytest.approx(int(np.count_nonzero(m)))
    # a single ellipse is not cut in two
    assert len(lv.find_blobs(ellipse_mask((80, 140), (70, 40), (40, 15), 0.2), split=True)) == 1


def test_blobs_from_labels_matches_find_blobs():
    m = ellipse_mask((90, 120), (30, 30), (15, 9), 0.4) | ellipse_mask(
        (90, 120), (85, 60), (20, 12), -0.9
    )
    a = lv.find_blobs(m)
    _, lab = lv.label_components(m)
    b = lv.blobs_from_labels(lab)
    np.testing.assert_allclose([x.centroid for x in a], [x.centroid for x in b], atol=1e-12)
    np.testing.assert_allclose([x.orientation for x in a], [x.orientation for x in b], atol=1e-12)
    assert [x.bbox for x in a] == [x.bbox for x in b]
