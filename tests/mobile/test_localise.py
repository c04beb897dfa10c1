"""The particle filter: the distance transform against scipy and OpenCV, the resampler's
statistics, the motion model's frame, and localisation in an analytic room."""

import cv2
import numpy as np
import pytest
from scipy import ndimage

from labkit.errors import ConfigurationError, ShapeError
from labkit.mobile.lidar import LidarSpec
from labkit.mobile.localise import (
    LikelihoodField,
    MotionNoise,
    ParticleFilter,
    distance_transform,
    low_variance_resample,
)
from labkit.mobile.se2 import compose

from .conftest import room_ranges


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_distance_transform_is_scipys_exact_edt(seed):
    rng = np.random.default_rng(seed)
    occ = rng.random((47, 83)) < 0.02
    ours = distance_transform(occ, 0.05)
    ref = ndimage.distance_transform_edt(~occ) * 0.05
    np.testing.assert_allclose(ours, ref, atol=1e-12)


def test_distance_transform_agrees_with_opencv():
    rng = np.random.default_rng(5)
    occ = rng.random((60, 40)) < 0.03
    ref = cv2.distanceTransform((~occ).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    np.testing.assert_allclose(distance_transform(occ), ref, atol=1e-3)


def test_distance_transform_edges():
    assert np.all(np.isinf(distance_transform(np.zeros((3, 3), bool))))
    with pytest.raises(ShapeError):
        distance_transform(np.zeros(5, bool))


def test_low_variance_resampling_keeps_each_particle_floor_or_ceil_of_n_w():
    rng = np.random.default_rng(0)
    for _ in range(200):
        w = rng.random(50) ** 3
        w /= w.sum()
        counts = np.bincount(low_variance_resample(w, rng), minlength=50)
        assert counts.sum() == 50
        assert np.all(counts >= np.floor(50 * w) - 1e-9) and np.all(counts <= np.ceil(50 * w))


def test_low_variance_resampling_is_unbiased():
    rng = np.random.default_rng(1)
    w = np.array([0.013, 0.2, 0.087, 0.7])
    mean = np.mean(
        [np.bincount(low_variance_resample(w, rng), minlength=4) for _ in range(4000)], 0
    )
    np.testing.assert_allclose(mean / 4, w, atol=0.01)


def test_resampling_refuses_bad_weights():
    for bad in ([], [0.0, 0.0], [1.0, -1.0], [np.nan, 1.0]):
        with pytest.raises(ConfigurationError):
            low_variance_resample(bad, np.random.default_rng(0))


def test_motion_noise_is_in_the_robot_frame(room):
    """Driving 1 m along the robot's x: the spread is largest along the heading, whichever way
    the robot faces (noise added in the world frame would not turn with it)."""
    field = LikelihoodField(room)
    for heading in (0.0, np.pi / 2):
        pf = ParticleFilter(field, n=4000, seed=3, noise=MotionNoise(a_yx=0.0, a_tx=0.0))
        pf.init_gaussian([2.0, 2.0, heading], (0.0, 0.0, 0.0))
        pf.predict([1.0, 0.0, 0.0])
        spread = pf.particles[:, :2].std(axis=0)
        along, across = (spread[0], spread[1]) if heading == 0.0 else (spread[1], spread[0])
        assert along > 10 * across
        assert along == pytest.approx(pf.noise.a_xx, rel=0.1)


def test_the_likelihood_is_best_at_the_true_pose(room):
    spec = LidarSpec()
    field = LikelihoodField(room)
    pf = ParticleFilter(field, n=5, seed=0, lidar=spec, beams=120)
    truth = np.array([2.6, 1.9, 0.3])
    pts = pf._beam_points(room_ranges(truth, spec))
    offsets = np.array([[0, 0, 0], [0.05, 0, 0], [0, -0.05, 0], [0, 0, 0.03], [0.1, 0.1, 0]])
    from labkit.mobile.se2 import points_to

    ll = field.log_likelihood(points_to(truth + offsets, pts))
    assert np.argmax(ll) == 0


def test_compiled_weights_equal_numpys_on_and_off_the_map(room):
    """The filter's compiled weight step against the numpy likelihood of the moved points."""
    from labkit.mobile.se2 import points_to

    field = LikelihoodField(room)
    rng = np.random.default_rng(4)
    poses = np.column_stack([rng.uniform(-1, 7, (300, 2)), rng.uniform(-np.pi, np.pi, 300)])
    pts = rng.uniform(-3, 3, (60, 2))  # many land off the map: max_distance there
    ref = field.log_likelihood(points_to(poses, pts))
    assert np.allclose(field.log_likelihood_of_poses(poses, pts), ref, rtol=0, atol=1e-9)


def _drive(pf, room_spec, truth, steps, rng):
    errors = []
    for k in range(steps):
        delta = np.array([0.04, 0.0, 0.02 * np.sin(k / 10)])
        truth = compose(truth, delta)
        pf.update(delta + [0.002, 0.0, 0.0], room_ranges(truth, room_spec, rng))
        errors.append(np.hypot(*(pf.estimate()[0][:2] - truth[:2])))
    return np.asarray(errors), truth


def test_tracks_a_drive_in_the_room(room):
    spec = LidarSpec()
    pf = ParticleFilter(LikelihoodField(room), n=200, seed=1, lidar=spec)
    truth = np.array([1.0, 2.2, 0.0])
    pf.init_gaussian(truth + [0.1, -0.1, 0.05], (0.1, 0.1, 0.05))
    err, _ = _drive(pf, spec, truth, 60, np.random.default_rng(2))
    assert err[-30:].max() < 0.03


def test_the_gate_carries_the_particles_and_then_predicts_the_whole_motion(room):
    """AMCL's gate: scans under update_min_d and update_min_a do not correct and move the
    particles by the odometry alone; the scan that passes it predicts the whole motion since the
    last correction, the same (noise off) as one increment of it."""
    spec = LidarSpec()
    quiet = MotionNoise(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    field = LikelihoodField(room)
    gated = ParticleFilter(field, 50, 2, quiet, spec, update_min_d=0.05, update_min_a=0.1)
    plain = ParticleFilter(field, 50, 2, quiet, spec)
    for pf in (gated, plain):
        pf.init_gaussian([2.0, 2.0, 0.4], (0.05, 0.05, 0.02))
    start, w0 = gated.particles.copy(), gated.weights.copy()
    truth, steps = np.array([2.0, 2.0, 0.4]), [np.array([0.015, 0.002, 0.01])] * 4
    total = np.zeros(3)
    corrected = []
    for d in steps:  # 1.5 cm each: the fourth passes the 5 cm gate
        truth, total = compose(truth, d), compose(total, d)
        corrected.append(gated.update(d, room_ranges(truth, spec)))
        if not corrected[-1]:
            np.testing.assert_allclose(gated.particles, compose(start, total), atol=1e-12)
            assert np.array_equal(gated.weights, w0)
    assert corrected == [False, False, False, True] and gated.gated == 3
    assert plain.update(total, room_ranges(truth, spec))
    np.testing.assert_allclose(gated.particles, plain.particles, atol=1e-12)
    np.testing.assert_allclose(gated.weights, plain.weights, atol=1e-12)
    # a turn alone passes it too
    assert gated.update([0.0, 0.0, 0.12], room_ranges(compose(truth, [0, 0, 0.12]), spec))
    with pytest.raises(ConfigurationError):
        ParticleFilter(field, update_min_d=-0.1)


@pytest.mark.slow
def test_recovers_from_a_wrong_guess_by_injection(room):
    """All particles 1.8 m off: the fit collapses, w_fast falls below w_slow, new particles are
    drawn where the scan fits and the filter finds the base again."""
    spec = LidarSpec()
    rng = np.random.default_rng(4)
    truth = np.array([1.0, 2.2, 0.0])
    pf = ParticleFilter(LikelihoodField(room), n=500, seed=5, lidar=spec)
    pf.init_gaussian(truth, (0.02, 0.02, 0.01))
    for _ in range(10):  # a good start sets the long-term average of the fit
        pf.update(np.zeros(3), room_ranges(truth, spec, rng))
    pf.init_gaussian(truth + [1.5, -1.0, 0.5], (0.05, 0.05, 0.02))  # kidnapped
    err, _ = _drive(pf, spec, truth, 120, rng)
    assert err[:3].min() > 0.5 and err[-10:].max() < 0.05
    no_recovery = ParticleFilter(LikelihoodField(room), n=500, seed=5, lidar=spec, alpha_fast=0)
    no_recovery.init_gaussian(truth + [1.5, -1.0, 0.5], (0.05, 0.05, 0.02))
    err, _ = _drive(no_recovery, spec, truth, 120, np.random.default_rng(4))
    assert err[-10:].min() > 0.3  # without injection it stays lost


def test_same_seed_same_particles_bit_for_bit(room):
    spec = LidarSpec()
    runs = []
    for _ in range(2):
        pf = ParticleFilter(LikelihoodField(room), n=100, seed=9, lidar=spec)
        pf.init_global()
        _drive(pf, spec, np.array([1.0, 2.2, 0.0]), 5, np.random.default_rng(0))
        runs.append(pf.particles.copy())
    assert np.array_equal(runs[0], runs[1])


def test_global_start_from_one_scan(room):
    spec = LidarSpec()
    truth = np.array([4.2, 1.9, -2.0])
    pf = ParticleFilter(LikelihoodField(room), n=300, seed=2, lidar=spec)
    cand = pf.global_candidates(room_ranges(truth, spec), 5, step=0.2, turn=np.radians(10))
    d = np.hypot(*(cand[0, :2] - truth[:2]))
    assert d < 0.2 and abs((cand[0, 2] - truth[2] + np.pi) % (2 * np.pi) - np.pi) < 0.1


def test_bad_inputs_are_refused(room):
    pf = ParticleFilter(LikelihoodField(room), n=10)
    with pytest.raises(ShapeError):
        pf.predict([1.0, 0.0])
    with pytest.raises(ShapeError, match="720"):
        pf.correct(np.ones(10))
    with pytest.raises(ConfigurationError):
        ParticleFilter(LikelihoodField(room), n=0)
