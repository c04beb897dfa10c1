"""The lidar model: the numpy ray caster against hand-computed scenes, the noise and dropouts."""

import numpy as np
import pytest

from labkit.errors import ShapeError
from labkit.mobile.lidar import LidarSpec, Scan, cast_rays, measure, segments_of_boxes


def test_rays_in_a_square_room_reach_its_walls():
    """From the centre of a 4 x 4 m room the range at angle a is 2 / max(|cos a|, |sin a|)."""
    walls = segments_of_boxes([[0.0, 0.0]], [[2.0, 2.0]], [0.0])
    a = np.linspace(-np.pi, np.pi, 73, endpoint=False)
    d = np.stack([np.cos(a), np.sin(a)], axis=-1)
    r, cos = cast_rays(np.zeros((73, 2)), d, segments=walls)
    expect = 2.0 / np.maximum(np.abs(np.cos(a)), np.abs(np.sin(a)))
    np.testing.assert_allclose(r, expect, rtol=1e-12)
    np.testing.assert_allclose(cos, np.maximum(np.abs(np.cos(a)), np.abs(np.sin(a))), atol=1e-12)


def test_a_circle_is_hit_on_its_near_side_and_misses_are_inf():
    r, cos = cast_rays(
        [[0.0, 0.0], [0.0, 0.0]], [[1.0, 0.0], [0.0, 1.0]], circles=[[3.0, 0.0, 0.5]]
    )
    assert np.isclose(r[0], 2.5) and np.isclose(cos[0], 1.0)
    assert r[1] == np.inf and cos[1] == 0.0
    # a grazing ray: tangent to the circle at y = 0.5, cos -> 0
    r, cos = cast_rays([[0.0, 0.4999]], [[1.0, 0.0]], circles=[[3.0, 0.0, 0.5]])
    assert np.isclose(r[0], 3.0, atol=0.02) and cos[0] < 0.05


def test_the_nearest_of_several_shapes_wins_and_r_max_cuts():
    segs = [[5.0, -1.0, 5.0, 1.0], [2.0, -1.0, 2.0, 1.0]]
    r, _ = cast_rays([[0.0, 0.0]], [[1.0, 0.0]], segments=segs, circles=[[4.0, 0.0, 0.5]])
    assert np.isclose(r[0], 2.0)
    r, _ = cast_rays([[0.0, 0.0]], [[1.0, 0.0]], segments=segs, r_max=1.5)
    assert r[0] == np.inf


def test_segments_of_a_turned_box():
    s = segments_of_boxes([[1.0, 1.0]], [[1.0, 0.5]], [np.pi / 2])
    assert s.shape == (4, 4)
    xs, ys = s[:, [0, 2]].ravel(), s[:, [1, 3]].ravel()
    assert np.isclose(xs.min(), 0.5) and np.isclose(xs.max(), 1.5)
    assert np.isclose(ys.min(), 0.0) and np.isclose(ys.max(), 2.0)


def test_measure_noise_range_limits_and_dropouts():
    spec = LidarSpec()
    rng = np.random.default_rng(0)
    n = 20000
    z = measure(np.full(n, 3.0), np.ones(n), np.full(n, 0.5), rng, spec)
    ok = np.isfinite(z)
    assert abs(np.std(z[ok]) - spec.sigma) < 1e-3 and abs(np.mean(z[ok]) - 3.0) < 1e-3
    assert 1 - ok.mean() < 0.01  # only the rare random dropout
    dark = measure(np.full(n, 3.0), np.ones(n), np.full(n, 0.05), rng, spec)
    assert abs(np.mean(~np.isfinite(dark)) - spec.p_drop_dark) < 0.02
    grazing = measure(np.full(n, 3.0), np.full(n, 0.05), np.full(n, 0.5), rng, spec)
    assert abs(np.mean(~np.isfinite(grazing)) - spec.p_drop_grazing) < 0.02
    near_far = measure(np.array([0.05, 15.0, np.inf]), np.ones(3), np.ones(3), rng, spec)
    assert np.all(np.isinf(near_far))


def test_measure_refuses_mismatched_shapes():
    with pytest.raises(ShapeError, match="one shape"):
        measure(np.ones(3), np.ones(2), np.ones(3), np.random.default_rng(0))


def test_scan_points_leave_out_the_misses():
    spec = LidarSpec(n_beams=4)
    s = Scan(np.array([1.0, np.inf, 2.0, np.inf]), 0.0, spec)  # beams at -pi, -pi/2, 0, pi/2
    np.testing.assert_allclose(s.points(), [[-1.0, 0.0], [2.0, 0.0]], atol=1e-12)
