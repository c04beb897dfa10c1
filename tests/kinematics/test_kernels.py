"""The compiled primitives the FK and closed-form kernels use instead of libm's calls."""

import math

import numpy as np

from labkit.kinematics import _kernels
from labkit.kinematics._kernels import kernel


@kernel()
def _sincos(x, c, s):
    _kernels.sincos_array(x, c, s)


@kernel()
def _atan2(y, x, out):
    for i in range(x.shape[0]):
        out[i] = _kernels.atan2(y[i], x[i])


def _ulps(got, want):
    return np.max(np.abs(got - want) / np.spacing(np.maximum(np.abs(want), 1e-300)))


def test_sincos_array_within_one_ulp_of_numpy_and_libm_beyond_its_range():
    rng = np.random.default_rng(0)
    x = np.concatenate(
        [
            rng.uniform(-7.0, 7.0, 20_000),
            rng.uniform(-1e5, 1e5, 5_000),
            np.arange(-40, 41) * (np.pi / 4),  # the quadrant boundaries
            [0.0, -0.0, 1e-300, 3e5, -1e9, 1e15],  # the last three go to libm
        ]
    )
    c, s = np.empty_like(x), np.empty_like(x)
    _sincos(x, c, s)
    np.testing.assert_allclose(c, np.cos(x), rtol=0, atol=2.3e-16)
    np.testing.assert_allclose(s, np.sin(x), rtol=0, atol=2.3e-16)
    big = np.abs(x) > _kernels.SINCOS_MAX
    assert np.array_equal(c[big], np.cos(x[big])) and np.array_equal(s[big], np.sin(x[big]))
    assert c[-6] == c[-5] == 1.0 and s[-6] == s[-5] == 0.0
    nan = np.array([np.nan, 1.0])
    c, s = np.empty(2), np.empty(2)
    _sincos(nan, c, s)
    assert np.isnan(c[0]) and np.isnan(s[0]) and c[1] == math.cos(1.0)


def test_atan2_within_two_ulp_of_libm_with_its_signed_zeros_and_pi():
    rng = np.random.default_rng(1)
    n = 20_000
    y = np.concatenate([rng.normal(size=n), rng.normal(size=n) * 1e-12, rng.normal(size=n)])
    x = np.concatenate([rng.normal(size=n), rng.normal(size=n), rng.normal(size=n) * 1e-12])
    t = np.tan(np.pi / 8)  # the reduction's breakpoint, and |y| = |x|
    y = np.concatenate([y, [t, -t, 1.0, 1.0, -1.0, 3.0, 1e-310]])
    x = np.concatenate([x, [1.0, -1.0, 1.0, -1.0, -1.0, -3.0, -1.0]])
    out = np.empty_like(x)
    _atan2(y, x, out)
    assert _ulps(out, np.arctan2(y, x)) <= 2.0
    ys, xs = np.meshgrid(np.array([0.0, -0.0, 2.0, -2.0]), np.array([0.0, -0.0, 5.0, -5.0]))
    ys, xs = ys.ravel(), xs.ravel()
    out = np.empty_like(xs)
    _atan2(ys, xs, out)
    want = np.arctan2(ys, xs)
    assert np.array_equal(out, want) and np.array_equal(np.signbit(out), np.signbit(want))
    out = np.empty(2)
    _atan2(np.array([np.nan, 1.0]), np.array([1.0, np.nan]), out)
    assert np.isnan(out).all()


@kernel()
def _atan2_array(y, x, out):
    _kernels.atan2_array(y, x, out, x.shape[0])


def test_atan2_array_is_atan2_bit_for_bit_also_in_place():
    # the closed form's vectorised pass must return exactly what the scalar atan2 returns
    rng = np.random.default_rng(2)
    n = 20_000
    special = np.array([0.0, -0.0, 1.0, -1.0, np.tan(np.pi / 8), 1e-310, np.nan, 3.0, -3.0])
    ys, xs = np.meshgrid(special, special)
    y = np.concatenate([rng.normal(size=n) * 10.0 ** rng.integers(-8, 8, n), ys.ravel()])
    x = np.concatenate([rng.normal(size=n), xs.ravel()])
    want, got = np.empty_like(x), np.empty_like(x)
    _atan2(y, x, want)
    _atan2_array(y, x, got)
    assert np.array_equal(got.view(np.int64), want.view(np.int64))
    inplace = y.copy()
    _atan2_array(inplace, x, inplace)
    assert np.array_equal(inplace.view(np.int64), want.view(np.int64))
