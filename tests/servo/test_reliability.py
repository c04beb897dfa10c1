"""The servo laws refuse degenerate geometry and bad depths with the kit's typed errors."""

import numpy as np
import pytest

from labkit import errors
from labkit.servo import IBVS, PBVS, PointServo, depth_from_area, pose_from_points
from labkit.servo.features import pixel_from_normalised, square_target

K = np.array([[600.0, 0, 320], [0, 600.0, 240], [0, 0, 1]])
MODEL = square_target(0.05)
P = MODEL + [0, 0, 0.3]
UV_STAR = pixel_from_normalised(P[:, :2] / P[:, 2:], K)
SQ = P[:, :2] / P[:, 2:]


@pytest.mark.parametrize(
    "uv",
    [
        np.full((4, 2), 320.0),  # all four points on one pixel
        np.array([[300.0, 240], [310, 240], [320, 240], [330, 240]]),  # on one line
    ],
)
def test_pbvs_with_coincident_or_collinear_points_is_a_degenerate_input(uv):
    with pytest.raises(errors.DegenerateInputError, match="coincident or on one line"):
        PBVS(K, MODEL).twist(uv, UV_STAR)
    with pytest.raises(errors.DegenerateInputError):
        pose_from_points(uv, MODEL, K)


def test_a_model_on_one_line_is_a_degenerate_input():
    line = np.array([[0.0, 0, 0], [0.01, 0, 0], [0.02, 0, 0], [0.03, 0, 0]])
    with pytest.raises(errors.DegenerateInputError, match="model"):
        pose_from_points(UV_STAR, line, K)


@pytest.mark.parametrize("Z_star", [0.0, -0.3, np.nan, np.inf, [0.3, 0.3, 0.0, 0.3]])
def test_depth_from_area_refuses_a_desired_depth_that_is_not_in_front(Z_star):
    with pytest.raises(errors.ProjectionError, match="Z_star must be finite and > 0"):
        depth_from_area(SQ / 2, SQ, Z_star)
    with pytest.raises(errors.ProjectionError, match="Z_star"):
        IBVS(K, Z_star=Z_star, depth="estimated")


def test_depth_from_area_of_a_collinear_goal_is_degenerate_not_zero():
    line = np.array([[0.0, 0.0], [0.1, 0.0], [0.2, 0.0], [0.3, 0.0]])
    with pytest.raises(errors.DegenerateInputError, match="xy_star"):
        depth_from_area(SQ, line, 0.3)
    assert np.allclose(depth_from_area(SQ / 2, SQ, 0.3), 0.6)  # the good case still holds


@pytest.mark.parametrize("gain", [np.nan, np.inf, 0.0, -1.0, "fast", None])
def test_a_law_refuses_a_gain_that_is_no_positive_rate(gain):
    with pytest.raises(errors.ConfigurationError, match="gain"):
        PBVS(K, MODEL, gain=gain)
    with pytest.raises(errors.ConfigurationError, match="gain"):
        PointServo(K, gain=gain)


def test_a_gain_function_returning_nan_is_refused_at_the_call():
    law = IBVS(K, Z_star=0.3, depth="constant", gain=lambda e: np.full(np.shape(e), np.nan))
    with pytest.raises(errors.ConfigurationError, match="gain function"):
        law.twist(UV_STAR + 5.0, UV_STAR)
