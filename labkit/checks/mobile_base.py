r"""Checks of notebook 09b (the mobile base): the odometry motion model of the particle filter,
the log-odds update of an occupancy grid, and low-variance resampling.

The hints name the classic slips of each: the motion noise added in the world frame instead of
the robot's, the odometry increment not rotated into the world; probabilities added instead of
log odds, the prior forgotten; the old weights kept after resampling (the evidence then counts
twice), the cumulative sum of weights that do not sum to one, the random offset left out.

>>> import numpy as np
>>> def move_particles(particles, delta, eps):     # noise added in the world frame
...     p = np.array(particles, dtype=float)
...     c, s = np.cos(p[:, 2]), np.sin(p[:, 2])
...     p[:, 0] += c * delta[0] - s * delta[1]
...     p[:, 1] += s * delta[0] + c * delta[1]
...     p[:, 2] += delta[2]
...     return p + eps
>>> check_motion_model(move_particles, raise_on_fail=False).hint.split(":")[0]
'the noise is added in the world frame'
"""

from __future__ import annotations

import numpy as np

from labkit.checks._core import Case, Mistake, close, exercise, run_check
from labkit.kinematics.rotations import wrap_angle
from labkit.mobile.localise import MotionNoise, low_variance_resample
from labkit.mobile.se2 import compose

__all__ = [
    "check_motion_model",
    "check_log_odds_update",
    "check_resample",
    "motion_model_reference",
    "log_odds_update_reference",
    "resample_reference",
]

SEED = 92
N_CASES = 12
#: Particles per case.
N_PARTICLES = 8
#: Answers agree within this (m, rad; log odds; weights).
TOL = 1e-9


# -- the odometry motion model ---------------------------------------------------------------------
def motion_model_reference(particles, delta, eps):
    r"""Every particle moved by the odometry increment ``delta`` (robot frame) plus its own noise
    sample ``eps[k]`` (robot frame): :math:`x^{[k]} \oplus (\Delta + \varepsilon^{[k]})`, heading
    wrapped (what :meth:`labkit.mobile.localise.ParticleFilter.predict` does with its draws)."""
    return compose(particles, np.asarray(delta, float) + np.asarray(eps, float))


def _angles_close(atol: float = TOL):
    """Poses ``(..., 3)`` agree: x, y within ``atol``, the heading within ``atol`` modulo 2 pi."""

    def compare(got, expected) -> bool:
        try:
            g, e = np.asarray(got, dtype=np.float64), np.asarray(expected, dtype=np.float64)
        except (TypeError, ValueError):
            return False
        if g.shape != e.shape or not np.all(np.isfinite(g)):
            return False
        d = g - e
        d[..., 2] = wrap_angle(d[..., 2])
        return bool(np.all(np.abs(d) <= atol + TOL * np.abs(e)))

    return compare


def _move(
    particles, delta, eps, heading_of="before", rotate=1.0, world_noise=False, no_turn_noise=False
):
    p = np.array(particles, dtype=np.float64)
    d = np.asarray(delta, dtype=np.float64)
    e = np.array(eps, dtype=np.float64)
    if no_turn_noise:
        e[:, 2] = 0.0
    inc = d if world_noise else d + e
    th = p[:, 2] + (inc[..., 2] if heading_of == "after" else 0.0)
    c, s = np.cos(th), rotate * np.sin(th)
    out = np.column_stack(
        [
            p[:, 0] + c * inc[..., 0] - s * inc[..., 1],
            p[:, 1] + s * inc[..., 0] + c * inc[..., 1],
            p[:, 2] + inc[..., 2],
        ]
    )
    if world_noise:
        out = out + e
    out[:, 2] = wrap_angle(out[:, 2])
    return out


def _motion_cases(seed: int) -> list[Case]:
    rng = np.random.default_rng(seed)
    noise = MotionNoise()
    cases = []
    for i in range(N_CASES):
        p = np.column_stack(
            [
                rng.uniform(-2.0, 5.0, N_PARTICLES),
                rng.uniform(-1.5, 3.0, N_PARTICLES),
                rng.uniform(-np.pi, np.pi, N_PARTICLES),
            ]
        )
        if i % 3 == 0:  # headings near +-pi: the sum must be wrapped
            p[:, 2] = wrap_angle(np.pi - 0.05 + 0.1 * rng.random(N_PARTICLES))
        delta = np.array([rng.uniform(0.02, 0.3), rng.uniform(-0.01, 0.01), rng.uniform(-0.3, 0.3)])
        eps = noise.sigmas(delta) * rng.standard_normal((N_PARTICLES, 3))
        cases.append(
            Case(
                (p, delta, eps),
                f"{N_PARTICLES} particles, delta = {np.round(delta, 4).tolist()} (robot frame), "
                f"eps[0] = {np.round(eps[0], 5).tolist()}",
            )
        )
    return cases


@exercise(
    "09b.motion_model",
    "move_particles(particles, delta, eps): the odometry motion model in the robot frame",
)
def check_motion_model(move_particles_student, raise_on_fail: bool | None = None):
    """Check ``move_particles_student(particles, delta, eps) -> (N, 3)`` on particles all over a
    greenhouse, some facing near +-pi."""
    mistakes = [
        Mistake(
            "the noise is added in the world frame: eps is drawn in the robot frame (along and "
            "across the heading), so it is part of the increment: compose each particle with "
            "delta + eps[k], then the spread follows the way each particle faces",
            predict=lambda p, d, e: _move(p, d, e, world_noise=True),
        ),
        Mistake(
            "the increment is in the robot frame: (dx, dy) is forward and to the left of each "
            "particle, so rotate it by the particle's heading theta before adding it to (x, y)",
            predict=lambda p, d, e: np.column_stack(
                [
                    (np.asarray(p) + np.asarray(d) + np.asarray(e))[:, :2],
                    wrap_angle((np.asarray(p) + np.asarray(d) + np.asarray(e))[:, 2]),
                ]
            ),
        ),
        Mistake(
            "rotate the increment by the heading *before* the move, theta, not theta + dtheta: "
            "(dx, dy, dtheta) is the new pose seen from the old one",
            predict=lambda p, d, e: _move(p, d, e, heading_of="after"),
        ),
        Mistake(
            "the increment is rotated the wrong way (R(-theta)): the world's (x, y) grow by "
            "(cos theta dx - sin theta dy, sin theta dx + cos theta dy)",
            predict=lambda p, d, e: _move(p, d, e, rotate=-1.0),
        ),
        Mistake(
            "the heading's noise eps[:, 2] is missing: each particle turns by dtheta + eps[k, 2]",
            predict=lambda p, d, e: _move(p, d, e, no_turn_noise=True),
        ),
    ]
    return run_check(
        "09b.motion_model",
        move_particles_student,
        _motion_cases(SEED),
        motion_model_reference,
        mistakes,
        compare=_angles_close(),
        raise_on_fail=raise_on_fail,
        returns="array",
    )


# -- the log-odds update ---------------------------------------------------------------------------
def _logit(p):
    p = np.asarray(p, dtype=np.float64)
    return np.log(p / (1.0 - p))


def log_odds_update_reference(l, p_z, p0):
    r"""One scan's update of the grid's log odds ``l`` (Thrun et al. table 9.1):
    :math:`l + \log\frac{p_z}{1 - p_z} - \log\frac{p_0}{1 - p_0}` with ``p_z`` the inverse
    sensor model's :math:`p(m \mid z)` per cell and ``p0`` the prior."""
    return np.asarray(l, float) + _logit(p_z) - _logit(p0)


def _log_odds_cases(seed: int) -> list[Case]:
    rng = np.random.default_rng(seed)
    cases = []
    for i in range(N_CASES):
        shape = (3, 4) if i % 2 else (5, 6)
        p0 = (0.5, 0.3, 0.2, 0.4)[i % 4]
        l = rng.normal(0.0, 1.5, shape)
        # the inverse sensor model: hit (0.7), passed (0.4), or nothing said (the prior)
        p_z = rng.choice([0.7, 0.4, p0], size=shape, p=[0.25, 0.45, 0.3])
        p_z[0, 0], p_z[0, 1] = 0.7, 0.4
        cases.append(
            Case(
                (l, p_z, p0),
                f"a {shape[0]}x{shape[1]} grid, prior p0 = {p0}, p_z in {{0.7, 0.4, p0}}",
            )
        )
    return cases


@exercise("09b.log_odds_update", "log_odds_update(l, p_z, p0): one scan into an occupancy grid")
def check_log_odds_update(log_odds_update_student, raise_on_fail: bool | None = None):
    """Check ``log_odds_update_student(l, p_z, p0) -> (H, W)`` on grids with priors 0.5 and
    below."""
    mistakes = [
        Mistake(
            "you added probabilities: evidence adds in log odds, l + log(p_z / (1 - p_z)) - "
            "l0; a probability added to log odds (or to another probability) soon leaves [0, 1] "
            "and counts a 'free' reading (p < 0.5) as evidence of occupied",
            test=lambda got, exp, l, p_z, p0: any(
                np.allclose(got, cand, atol=TOL)
                for cand in (
                    np.asarray(l) + p_z,
                    np.asarray(l) + p_z - p0,
                    np.asarray(l) + p_z - 0.5,
                )
            ),
        ),
        Mistake(
            "the prior is forgotten: subtract its log odds l0 = log(p0 / (1 - p0)), or every "
            "cell drifts towards occupied (p0 < 0.5) even where nothing was seen; with p0 = 0.5 "
            "it is 0, which is why some cases passed",
            predict=lambda l, p_z, p0: np.asarray(l) + _logit(p_z),
        ),
        Mistake(
            "the prior has the wrong sign: it is subtracted, l + l_z - l0 (the prior is in "
            "every reading's p(m | z) already)",
            predict=lambda l, p_z, p0: np.asarray(l) + _logit(p_z) + _logit(p0),
        ),
        Mistake(
            "log(p) is not the log odds: l = log(p / (1 - p)) (a free reading, p < 0.5, must "
            "lower it and a hit raise it)",
            predict=lambda l, p_z, p0: np.asarray(l) + np.log(p_z) - np.log(p0),
        ),
        Mistake(
            "the odds are upside down: the log odds of occupied are log(p / (1 - p)), not "
            "log((1 - p) / p)",
            predict=lambda l, p_z, p0: np.asarray(l) - _logit(p_z) + _logit(p0),
        ),
        Mistake(
            "log odds add, they do not multiply: l + l_z - l0",
            test=lambda got, exp, l, p_z, p0: (
                np.allclose(got, np.asarray(l) * _logit(p_z), atol=TOL)
                or np.allclose(got, np.asarray(l) * _logit(p_z) / _logit(p0), atol=TOL)
            ),
        ),
    ]
    return run_check(
        "09b.log_odds_update",
        log_odds_update_student,
        _log_odds_cases(SEED + 1),
        log_odds_update_reference,
        mistakes,
        compare=close(atol=TOL, rtol=TOL),
        raise_on_fail=raise_on_fail,
        returns="array",
    )


# -- low-variance resampling -----------------------------------------------------------------------
class _Offset:
    """A stand-in for a generator whose one uniform draw is ``r`` (the check's fixed offset)."""

    def __init__(self, r: float):
        self.r = float(r)

    def uniform(self, low=0.0, high=1.0, size=None):
        return self.r


def resample_reference(particles, weights, r):
    r"""Low-variance resampling with the offset ``r`` in :math:`[0, 1/n)`: the particles picked
    by the pointers :math:`r + k/n` in the cumulative normalised weights, each with weight
    :math:`1/n` (:func:`labkit.mobile.localise.low_variance_resample`, Thrun et al. table 4.4).
    Returns ``(particles (n, 3), weights (n,))``."""
    keep = low_variance_resample(weights, _Offset(r))
    n = len(keep)
    return np.asarray(particles, float)[keep], np.full(n, 1.0 / n)


def _pack(out):
    """The student's ``(particles, weights)`` as one ``(n, 4)`` array to compare."""
    p, w = out
    p, w = np.asarray(p, dtype=np.float64), np.asarray(w, dtype=np.float64)
    if p.ndim != 2 or w.shape != (p.shape[0],):
        raise ValueError("not (particles (n, 3), weights (n,))")
    return np.column_stack([p, w])


def _packed(fn):
    return lambda *args: _pack(fn(*args))


def _indices(weights, pointers):
    c = np.cumsum(np.asarray(weights, float))
    # the first slice whose end reaches the pointer (Thrun's loop: "while U > c: i += 1")
    return np.searchsorted(c, pointers, side="left").clip(0, len(c) - 1)


def _pick(particles, weights, pointers, normalise=True):
    w = np.asarray(weights, float)
    n = len(w)
    k = _indices(w / w.sum() if normalise else w, pointers)
    return np.column_stack([np.asarray(particles, float)[k], np.full(n, 1.0 / n)])


def _resample_cases(seed: int) -> list[Case]:
    rng = np.random.default_rng(seed)
    cases = []
    for i in range(N_CASES):
        n = (6, 8, 10, 12)[i % 4]
        particles = np.column_stack(
            [rng.uniform(0, 3, n), rng.uniform(0, 2, n), rng.uniform(-np.pi, np.pi, n)]
        )
        # likelihoods, not normalised (they sum to more than one), a few particles hopeless
        w = rng.uniform(0.05, 1.0, n) ** 3 * 4.0
        w[rng.choice(n, 2, replace=False)] = 0.0
        if w.sum() <= 1.0:
            w *= 2.0 / w.sum()
        r = float(rng.uniform(0.0, 1.0 / n))
        cases.append(
            Case(
                (particles, w, r),
                f"n = {n}, weights = {np.round(w, 3).tolist()} (not normalised), r = {r:.4f}",
            )
        )
    return cases


def _right_particles(got, particles, weights, r) -> bool:
    return np.allclose(np.asarray(got)[:, :3], resample_reference(particles, weights, r)[0])


@exercise(
    "09b.resample",
    "resample(particles, weights, r): low-variance resampling (Thrun et al. table 4.4)",
)
def check_resample(resample_student, raise_on_fail: bool | None = None):
    """Check ``resample_student(particles, weights, r) -> (particles, weights)`` on unnormalised
    weights with some zeros."""
    mistakes = [
        Mistake(
            "the weights are kept after resampling: the copies *are* the evidence (a likely "
            "particle is now there several times), so every weight becomes 1/n; keeping the old "
            "ones counts the same scan twice",
            test=lambda got, exp, p, w, r: (
                _right_particles(got, p, w, r) and np.ptp(np.asarray(got)[:, 3]) > TOL
            ),
        ),
        Mistake(
            "after resampling every weight is 1/n (they sum to one), not 1",
            test=lambda got, exp, p, w, r: (
                _right_particles(got, p, w, r)
                and np.allclose(np.asarray(got)[:, 3], np.asarray(got)[0, 3])
                and not np.isclose(np.asarray(got)[0, 3], 1.0 / len(w))
            ),
        ),
        Mistake(
            "normalise the weights before the cumulative sum: the pointers r + k/n run over "
            "[0, 1), so the cumulative sum must end at 1; with the raw likelihoods it ends "
            "elsewhere and the first particles are picked too often",
            predict=lambda p, w, r: _pick(p, w, r + np.arange(len(w)) / len(w), normalise=False),
        ),
        Mistake(
            "the pointers start at the random offset r: r + k/n, k = 0 .. n-1 (without it, "
            "the pointers k/n pick the same particles after every scan)",
            predict=lambda p, w, r: _pick(p, w, np.arange(len(w)) / len(w)),
        ),
        Mistake(
            "the particles are not resampled: pick, for each pointer r + k/n, the particle "
            "whose slice of the cumulative weights holds it",
            predict=lambda p, w, r: np.column_stack(
                [np.asarray(p, float), np.full(len(w), 1.0 / len(w))]
            ),
        ),
    ]
    return run_check(
        "09b.resample",
        resample_student,
        _resample_cases(SEED + 2),
        _packed(resample_reference),
        mistakes,
        compare=close(atol=TOL, rtol=TOL),
        raise_on_fail=raise_on_fail,
        postprocess=_pack,
        forbidden=[("low_variance_resample", low_variance_resample)],
    )
