"""Parallel stereo against the depth-error model; template recognition of produce vs distractors."""

import cv2
import numpy as np
import pytest

import labkit.vision as lv
from labkit.errors import ProjectionError
from labkit.vision.synthetic import SHAPE_KINDS, shape_mask

K = lv.intrinsics_matrix(700.0, 700.0, 320.0, 240.0)


def test_triangulate_exact_and_against_cv2():
    pair = lv.StereoPair(K, baseline=0.12)
    rng = np.random.default_rng(1)
    P = np.c_[rng.uniform(-0.3, 0.3, (30, 2)), rng.uniform(0.5, 3.0, 30)]
    uv_l, uv_r = pair.project(P)
    np.testing.assert_allclose(pair.triangulate(uv_l, uv_r), P, atol=1e-9)
    P_l = K @ np.eye(3, 4)
    P_r = K @ np.c_[np.eye(3), [-0.12, 0, 0]]
    X = cv2.triangulatePoints(P_l, P_r, uv_l.T, uv_r.T)
    np.testing.assert_allclose((X[:3] / X[3]).T, P, atol=1e-7)


def test_depth_error_model_on_noisy_points():
    pair = lv.StereoPair(K, baseline=0.1)
    rng = np.random.default_rng(2)
    sigma = 0.3  # pixels of noise on each image's u: disparity noise sqrt(2) sigma
    for Z in (0.5, 1.0, 2.0, 4.0):
        P = np.c_[rng.uniform(-0.2, 0.2, (4000, 2)), np.full(4000, Z)]
        uv_l, uv_r = pair.project(P)
        uv_l = uv_l + rng.normal(0, sigma, uv_l.shape)
        uv_r = uv_r + rng.normal(0, sigma, uv_r.shape)
        err = pair.triangulate(uv_l, uv_r)[:, 2] - Z
        model = pair.depth_error(Z, np.sqrt(2) * sigma)
        assert np.std(err) == pytest.approx(float(model), rel=0.08)
        assert np.mean(np.abs(err) <= 3 * model) > 0.99
    # the model is quadratic in Z: four times the error at twice the depth
    assert pair.depth_error(2.0) == pytest.approx(4 * pair.depth_error(1.0))


def test_depth_from_disparity_rejects_non_positive():
    with pytest.raises(ProjectionError, match="invalid"):
        lv.depth_from_disparity([10.0, 0.0], 500.0, 0.1)
    with pytest.raises(ProjectionError):
        lv.depth_from_disparity([np.nan], 500.0, 0.1)
    assert lv.depth_from_disparity([0.0], 500.0, 0.1, invalid=-1.0).tolist() == [-1.0]


def test_disparity_map_of_a_shifted_texture():
    rng = np.random.default_rng(4)
    right = cv2.GaussianBlur((rng.random((120, 240)) * 255).astype(np.uint8), (3, 3), 0)
    left = np.roll(right, 20, axis=1)
    pair = lv.StereoPair(K, 0.1)
    d = pair.disparity_map(left, right, max_disparity=48)
    core = d[20:100, 70:220]
    assert np.median(core) == pytest.approx(20.0, abs=0.25)
    Z = lv.depth_from_disparity(core, pair.f, pair.baseline, invalid=0.0)
    assert np.median(Z) == pytest.approx(700 * 0.1 / 20, rel=0.02)


def _examples(kind, n, rng, shape=(100, 100)):
    return [
        shape_mask(
            kind,
            shape,
            centre=rng.uniform(42, 58, 2),
            size=rng.uniform(18, 30),
            angle=rng.uniform(-np.pi, np.pi),
        )
        for _ in range(n)
    ]


@pytest.mark.parametrize("method", ["template", "hu"])
def test_templates_tell_pepper_from_distractors(method):
    rng = np.random.default_rng(9)
    kinds = (
        SHAPE_KINDS if method == "template" else ("pepper", "square", "triangle")
    )  # Hu: disc ~ square
    ts = lv.train_templates({k: _examples(k, 5, rng) for k in kinds})
    assert ts.training_time_s > 0 and ts.names == list(kinds)
    correct = total = 0
    for k in kinds:
        for m in _examples(k, 10, rng):
            correct += ts.recognise(m, method=method).name == k
            total += 1
    assert correct == total


def test_recognise_chosen_blob_in_a_scene_and_reject():
    rng = np.random.default_rng(3)
    ts = lv.train_templates({k: _examples(k, 4, rng) for k in ("pepper", "square")})
    scene = np.zeros((120, 260), np.uint8)
    scene |= shape_mask("square", scene.shape, centre=(60, 60), size=22, angle=0.3)
    scene |= shape_mask("pepper", scene.shape, centre=(180, 60), size=26, angle=-0.8)
    blobs = lv.find_blobs(scene)
    names = [ts.recognise(scene, b).name for b in sorted(blobs, key=lambda b: b.centroid[0])]
    assert names == ["square", "pepper"]
    r = ts.recognise(shape_mask("triangle"), min_score=0.95)
    assert r.name is None and set(r.scores) == {"pepper", "square"}


def test_a_second_object_inside_the_box_does_not_change_the_patch():
    # a long pepper turned 45 degrees leaves the corners of its box empty: put a square there
    alone = shape_mask("pepper", (120, 120), centre=(60, 60), size=40, angle=np.pi / 4)
    [b] = lv.find_blobs(alone)
    x, y, w, h = b.bbox
    crowded = alone.copy()
    crowded[y + 1 : y + 6, x + w - 6 : x + w - 1] = 255
    assert (
        len(lv.find_blobs(crowded)) == 2 and max(lv.find_blobs(crowded), key=lambda c: c.area) == b
    )
    ref = lv.normalised_patch(alone)
    np.testing.assert_array_equal(lv.normalised_patch(crowded), ref)
    np.testing.assert_array_equal(lv.normalised_patch(crowded, b), ref)
    ts = lv.train_templates({"pepper": [alone], "square": [shape_mask("square")]})
    ts2 = lv.train_templates({"pepper": [crowded], "square": [shape_mask("square")]})
    np.testing.assert_array_equal(ts2.templates[0].patch, ts.templates[0].patch)
    np.testing.assert_array_equal(ts2.templates[0].log_hu, ts.templates[0].log_hu)
    for method in ("template", "hu"):
        assert ts.scores(crowded, b, method) == ts.scores(alone, b, method)
        assert ts.scores(crowded, method=method) == ts.scores(alone, method=method)


def test_stereo_projection_keeps_the_skew_and_round_trips():
    Ks = lv.intrinsics_matrix(700.0, 690.0, 320.0, 240.0, skew=35.0)
    pair = lv.StereoPair(Ks, baseline=0.12)
    P = np.c_[np.random.default_rng(5).uniform(-0.3, 0.3, (20, 2)), np.linspace(0.5, 3.0, 20)]
    uv_l, uv_r = pair.project(P)
    cam = lv.PinholeCamera(Ks, 640, 480)
    np.testing.assert_allclose(uv_l, cam.project(P), atol=1e-9)
    np.testing.assert_allclose(uv_r, cam.project(P - [0.12, 0.0, 0.0]), atol=1e-9)
    np.testing.assert_allclose(pair.triangulate(uv_l, uv_r), P, atol=1e-9)
