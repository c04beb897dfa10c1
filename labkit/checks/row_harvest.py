r"""Checks of notebook 09c (harvesting a row): pure pursuit's curvature towards the carrot, and
the length of the protective field a moving base needs to stop in.

The hints name the classic slips: the curvature's sign, the carrot left in the map frame (or
moved but not turned into the base's); the reaction time forgotten, the braking distance
without its factor 2, the speed's sign when reversing.

>>> def curvature(pose, carrot):          # the carrot left in the map frame
...     x, y = carrot
...     return 2 * y / (x**2 + y**2)
>>> check_curvature(curvature, raise_on_fail=False).hint.split(":")[0]
'the carrot is in the map frame'
"""

from __future__ import annotations

import numpy as np

from labkit.checks._core import Case, Mistake, close, exercise, run_check
from labkit.mobile.follow import RegulatedPurePursuit
from labkit.mobile.safety import SafetyParams, protective_length
from labkit.mobile.se2 import inverse, points_to

__all__ = [
    "check_curvature",
    "check_stopping_distance",
    "curvature_reference",
    "stopping_distance_reference",
]

SEED = 93
N_CASES = 14
TOL = 1e-9


# -- pure pursuit's curvature ----------------------------------------------------------------------
def curvature_reference(pose, carrot):
    r"""Curvature :math:`\kappa = 2 y_c / L^2` of the arc from the base at ``pose`` (map frame)
    through ``carrot`` (map frame), with :math:`(x_c, y_c)` the carrot in the base frame and
    :math:`L^2 = x_c^2 + y_c^2` (:meth:`labkit.mobile.follow.RegulatedPurePursuit.curvature_to`)."""
    return RegulatedPurePursuit.curvature_to(points_to(inverse(pose), carrot))


def _in_base(pose, carrot, rotate=1.0):
    """The carrot moved to the base and turned by ``-rotate * theta``."""
    x, y, th = (float(v) for v in pose)
    dx, dy = float(carrot[0]) - x, float(carrot[1]) - y
    c, s = np.cos(th), rotate * np.sin(th)
    return c * dx + s * dy, -s * dx + c * dy


def _kappa(xb, yb, kind="right"):
    L2 = xb * xb + yb * yb
    return {
        "right": 2.0 * yb / L2,
        "x": 2.0 * xb / L2,
        "L": 2.0 * yb / np.sqrt(L2),
        "no2": yb / L2,
    }[kind]


def _curvature_cases(seed: int) -> list[Case]:
    rng = np.random.default_rng(seed)
    cases = []
    for i in range(N_CASES):
        pose = np.array(
            [rng.uniform(-1.0, 5.0), rng.uniform(-1.0, 3.0), rng.uniform(-np.pi, np.pi)]
        )
        L = rng.uniform(0.3, 0.9)
        bearing = rng.uniform(-1.2, 1.2) * (1.0 if i % 4 else 0.2)  # ahead, left or right
        carrot = pose[:2] + L * np.array([np.cos(pose[2] + bearing), np.sin(pose[2] + bearing)])
        cases.append(
            Case(
                (pose, carrot),
                f"pose = {np.round(pose, 4).tolist()}, carrot = {np.round(carrot, 4).tolist()} "
                f"(map frame; {np.degrees(bearing):+.1f} deg off the heading)",
            )
        )
    return cases


@exercise("09c.curvature", "curvature(pose, carrot): pure pursuit's arc through the carrot")
def check_curvature(curvature_student, raise_on_fail: bool | None = None):
    """Check ``curvature_student(pose, carrot) -> float`` on bases all over the greenhouse,
    carrots ahead, to the left and to the right."""
    mistakes = [
        Mistake(
            "the curvature has the wrong sign: a carrot on the left (y_c > 0 in the base frame) "
            "must turn the base counter-clockwise, kappa = +2 y_c / L^2 > 0",
            predict=lambda pose, c: -_kappa(*_in_base(pose, c)),
        ),
        Mistake(
            "the carrot is in the map frame: move it into the base frame first, (x_c, y_c) = "
            "R(theta)^T (carrot - (x, y)), then kappa = 2 y_c / L^2",
            predict=lambda pose, c: _kappa(float(c[0]), float(c[1])),
        ),
        Mistake(
            "the carrot is moved to the base but not turned into its frame: rotate "
            "carrot - (x, y) by -theta (R(theta)^T) so that x_c is ahead and y_c to the left",
            predict=lambda pose, c: _kappa(float(c[0]) - pose[0], float(c[1]) - pose[1]),
        ),
        Mistake(
            "the carrot is turned the wrong way: the base frame's coordinates are R(theta)^T "
            "(carrot - (x, y)), i.e. y_c = -sin(theta) dx + cos(theta) dy",
            predict=lambda pose, c: _kappa(*_in_base(pose, c, rotate=-1.0)),
        ),
        Mistake(
            "the curvature comes from the carrot's sideways offset y_c (to the left), not from "
            "x_c (ahead): kappa = 2 y_c / L^2",
            predict=lambda pose, c: _kappa(*_in_base(pose, c), kind="x"),
        ),
        Mistake(
            "divide by L^2, the squared distance to the carrot, not by L: kappa = 2 y_c / L^2 "
            "(a curvature is 1 / metres)",
            predict=lambda pose, c: _kappa(*_in_base(pose, c), kind="L"),
        ),
        Mistake(
            "the factor 2 is missing: the arc through the carrot has radius L^2 / (2 y_c), so "
            "kappa = 2 y_c / L^2",
            predict=lambda pose, c: _kappa(*_in_base(pose, c), kind="no2"),
        ),
    ]
    return run_check(
        "09c.curvature",
        curvature_student,
        _curvature_cases(SEED),
        curvature_reference,
        mistakes,
        compare=close(atol=TOL, rtol=TOL),
        raise_on_fail=raise_on_fail,
        forbidden=[("RegulatedPurePursuit.curvature_to", RegulatedPurePursuit.curvature_to)],
    )


# -- the protective field's length -----------------------------------------------------------------
def stopping_distance_reference(v, reaction_time, brake_decel, margin):
    r""":math:`D = |v|\, t_r + v^2 / (2 a_b) + m` (m): what the base covers while the scanner and
    the controller react, then braking, plus the margin
    (:func:`labkit.mobile.safety.protective_length`)."""
    return protective_length(v, SafetyParams(reaction_time, brake_decel, margin))


def _stop_cases(seed: int) -> list[Case]:
    rng = np.random.default_rng(seed)
    cases = []
    for i in range(N_CASES):
        v = float(rng.uniform(0.1, 0.6)) * (-1.0 if i % 4 == 3 else 1.0)  # some reversing
        t_r, a, m = (
            float(rng.uniform(0.1, 0.4)),
            float(rng.uniform(0.3, 1.5)),
            float(rng.uniform(0.05, 0.2)),
        )
        cases.append(
            Case(
                (v, t_r, a, m),
                f"v = {v:.4f} m/s, reaction_time = {t_r:.4f} s, brake_decel = {a:.4f} m/s^2, "
                f"margin = {m:.4f} m",
            )
        )
    return cases


@exercise(
    "09c.stopping_distance",
    "field_length(v, reaction_time, brake_decel, margin): the protective field's length",
)
def check_stopping_distance(field_length_student, raise_on_fail: bool | None = None):
    """Check ``field_length_student(v, reaction_time, brake_decel, margin) -> float`` at speeds
    forward and reversing."""
    mistakes = [
        Mistake(
            "the reaction time is forgotten: before the brakes act the base still covers "
            "|v| t_r (the scanner's response plus the controller's tick), D = |v| t_r + "
            "v^2 / (2 a) + m",
            predict=lambda v, t, a, m: v * v / (2 * a) + m,
        ),
        Mistake(
            "the braking distance is v^2 / (2 a), not v^2 / a: from v to 0 at deceleration a "
            "takes v / a seconds at the mean speed v / 2",
            predict=lambda v, t, a, m: abs(v) * t + v * v / a + m,
        ),
        Mistake(
            "the braking distance grows with the square of the speed, v^2 / (2 a), not v / (2 a)",
            predict=lambda v, t, a, m: abs(v) * t + abs(v) / (2 * a) + m,
        ),
        Mistake(
            "operator precedence: v**2 / 2 * a is (v^2 / 2) a; the braking distance is "
            "v**2 / (2 * a)",
            predict=lambda v, t, a, m: abs(v) * t + v * v / 2 * a + m,
        ),
        Mistake(
            "the margin m is missing (range noise, the footprint's corners): D = |v| t_r + "
            "v^2 / (2 a) + m",
            predict=lambda v, t, a, m: abs(v) * t + v * v / (2 * a),
        ),
        Mistake(
            "reversing (v < 0) needs the field behind the base just as long: use the speed |v| "
            "in the reaction term, D = |v| t_r + v^2 / (2 a) + m",
            predict=lambda v, t, a, m: v * t + v * v / (2 * a) + m,
        ),
    ]
    return run_check(
        "09c.stopping_distance",
        field_length_student,
        _stop_cases(SEED + 1),
        stopping_distance_reference,
        mistakes,
        compare=close(atol=TOL, rtol=TOL),
        raise_on_fail=raise_on_fail,
        forbidden=[("protective_length", protective_length)],
    )
