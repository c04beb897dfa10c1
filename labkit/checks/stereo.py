"""Checks of notebook 07: depth from disparity and its first-order error (parallel stereo)."""

from __future__ import annotations

import numpy as np

from labkit.checks._core import Case, Mistake, close, exercise, run_check
from labkit.vision import depth_error

__all__ = ["check_depth_from_pixels", "check_depth_error"]

N_CASES = 16
SEED = 7


def depth_from_pixels_reference(u_left, u_right, f, baseline):
    """``Z = f b / d`` with the disparity ``d = u_L - u_R`` (pixels)."""
    return f * baseline / (u_left - u_right)


@exercise("07.depth_from_pixels", "depth_from_pixels(u_left, u_right, f, baseline): Z = f b / d")
def check_depth_from_pixels(depth_student, raise_on_fail: bool | None = None):
    """Check ``depth_student(u_left, u_right, f, baseline) -> Z`` (metres) on a rectified pair."""
    rng = np.random.default_rng(SEED)
    cases = []
    for _ in range(N_CASES):
        f, b, Z = rng.uniform(400, 900), rng.uniform(0.05, 0.3), rng.uniform(0.3, 2.0)
        uR = rng.uniform(50, 400)
        uL = uR + f * b / Z
        cases.append(
            Case(
                (float(uL), float(uR), float(f), float(b)),
                f"u_left = {uL:.3f}, u_right = {uR:.3f} px, f = {f:.1f} px, baseline = {b:.3f} m",
            )
        )
    mistakes = [
        Mistake(
            "the disparity is d = u_left - u_right (a point appears further right in the left "
            "image): yours is u_right - u_left, so the depth comes out negative",
            predict=lambda uL, uR, f, b: depth_from_pixels_reference(uR, uL, f, b),
        ),
        Mistake(
            "operator precedence: `f * baseline / u_left - u_right` divides by u_left only; "
            "write f * baseline / (u_left - u_right)",
            predict=lambda uL, uR, f, b: f * b / uL - uR,
        ),
        Mistake(
            "Z = f b / d: you computed d / (f b)", predict=lambda uL, uR, f, b: (uL - uR) / (f * b)
        ),
        Mistake(
            "Z = f b / d: you divided by the baseline, f / (b d)",
            predict=lambda uL, uR, f, b: f / (b * (uL - uR)),
        ),
        Mistake(
            "Z = f b / d: you divided by f, b / (f d)",
            predict=lambda uL, uR, f, b: b / (f * (uL - uR)),
        ),
        Mistake(
            "the disparity is the difference u_left - u_right, not a single pixel coordinate",
            test=lambda g, e, uL, uR, f, b: (
                np.isclose(float(np.asarray(g, float)), f * b / uL)
                or np.isclose(float(np.asarray(g, float)), f * b / uR)
            ),
        ),
    ]
    return run_check(
        "07.depth_from_pixels",
        depth_student,
        cases,
        depth_from_pixels_reference,
        mistakes,
        compare=close(atol=1e-12, rtol=1e-9),
        raise_on_fail=raise_on_fail,
    )


def depth_error_reference(Z, f, baseline, disparity_error):
    """``dZ = Z^2 dd / (f b)``, see :func:`labkit.vision.depth_error`."""
    return float(depth_error(Z, f, baseline, disparity_error))


@exercise("07.depth_error", "depth_error(Z, f, baseline, dd): the depth error of a disparity error")
def check_depth_error(depth_error_student, raise_on_fail: bool | None = None):
    """Check ``depth_error_student(Z, f, baseline, dd) -> dZ`` (metres)."""
    rng = np.random.default_rng(SEED + 1)
    cases = []
    for _ in range(N_CASES):
        Z, f, b, dd = (
            rng.uniform(0.3, 3.0),
            rng.uniform(400, 900),
            rng.uniform(0.05, 0.3),
            rng.uniform(0.2, 2.0),
        )
        cases.append(
            Case(
                (float(Z), float(f), float(b), float(dd)),
                f"Z = {Z:.3f} m, f = {f:.1f} px, baseline = {b:.3f} m, dd = {dd:.3f} px",
            )
        )
    mistakes = [
        Mistake(
            "you forgot the square: "
            "dZ = Z^2 dd / (f b) (differentiate Z = f b / d: |dZ/dd| = f b / d^2 = Z^2 / (f b))",
            predict=lambda Z, f, b, dd: Z * dd / (f * b),
        ),
        Mistake(
            "you forgot the disparity error: dZ = Z^2 dd / (f b) is proportional to dd",
            predict=lambda Z, f, b, dd: Z**2 / (f * b),
        ),
        Mistake(
            "upside down: dZ = Z^2 dd / (f b), not f b dd / Z^2 (the error grows with depth)",
            predict=lambda Z, f, b, dd: f * b * dd / Z**2,
        ),
        Mistake(
            "dZ = Z^2 dd / (f b): you multiplied by the baseline instead of dividing",
            predict=lambda Z, f, b, dd: Z**2 * dd * b / f,
        ),
    ]
    return run_check(
        "07.depth_error",
        depth_error_student,
        cases,
        depth_error_reference,
        mistakes,
        compare=close(atol=1e-12, rtol=1e-9),
        raise_on_fail=raise_on_fail,
        forbidden=[("lv.depth_error", depth_error)],
    )
