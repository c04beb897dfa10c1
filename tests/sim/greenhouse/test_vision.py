"""The greenhouse vision's geometry goes through the camera model (no PyBullet)."""

import numpy as np
import pytest

from labkit.sim.greenhouse.control import GreenhouseCoordinator
from labkit.sim.greenhouse.layout import DEFAULT_GREENHOUSE
from labkit.sim.greenhouse.vision import StereoVision
from labkit.vision import PinholeCamera
from labkit.vision.camera import intrinsics_matrix


class _Clock:
    dt = 1.0 / 240.0


@pytest.mark.parametrize("skew", [0.0, 4.0])
def test_a_pixel_at_a_depth_projects_back_to_that_pixel(skew):
    # with a skewed K too: a back-projection written by hand as (u - cx) Z / fx would miss it
    cam = PinholeCamera(intrinsics_matrix(300.0, 310.0, 161.0, 118.0, skew), 320, 240)
    vis = StereoVision(cam, 0.08)
    rng = np.random.default_rng(4)
    for uv, Z in zip(rng.uniform([0, 0], [320, 240], (20, 2)), rng.uniform(0.1, 0.6, 20)):
        P = vis.point_at_depth(uv, Z)
        assert P[2] == Z
        np.testing.assert_allclose(cam.project(P), uv, atol=1e-9)


def test_the_feedbacks_goal_is_the_blade_point_seen_by_the_left_camera():
    L = DEFAULT_GREENHOUSE
    vis = StereoVision(L.datasheet_camera(), L.baseline)
    co = GreenhouseCoordinator(_Clock(), vis, L)
    # the goal pixel and depth, back in the gantry frame at zero axes: the extended blade point
    blade_C = vis.point_at_depth(co.uv_star, co.Z_star)
    np.testing.assert_allclose(
        co.gantry_from_camera(blade_C, np.zeros(3)), L.blade_extended, atol=1e-12
    )
    np.testing.assert_allclose(co.feature(blade_C), np.r_[co.uv_star, co.Z_star])
