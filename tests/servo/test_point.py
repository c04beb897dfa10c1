"""The eye-to-hand position-only point servo: calibration error cancels in the closed loop."""

import numpy as np
import pytest

from labkit.servo.point import PointScenario, look_then_move_error, simulate_point_servo
from labkit.servo.sim import Errors

CALIB = Errors(extrinsic_m=0.010, extrinsic_deg=2.0, seed=0)


@pytest.fixture(scope="module")
def sc():
    return PointScenario.default()


@pytest.mark.parametrize("depth", ["plane", "stereo"])
def test_closed_loop_reaches_the_target_despite_the_extrinsic_error(sc, depth):
    res = simulate_point_servo(sc, sc.random_starts(20, seed=0), CALIB, depth=depth)
    assert (res.reason == "converged").all(), res.reason
    assert res.final("error_m").max() < 2e-3
    assert np.median(res.error_m[0]) > 0.05  # starts are 5-13 cm away


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_open_loop_is_off_by_about_the_calibration_error(sc, seed):
    e = Errors(extrinsic_m=0.010, extrinsic_deg=2.0, seed=seed)
    err = look_then_move_error(sc, e)
    # 10 mm of translation plus 2 deg seen over ~0.6 m (about 20 mm), directions random
    assert 0.005 < err < 0.04, err
    assert look_then_move_error(sc, Errors()) < 1e-9


def test_closed_loop_beats_open_loop_by_an_order_of_magnitude(sc):
    res = simulate_point_servo(sc, sc.random_starts(10, seed=1), CALIB)
    assert 10 * res.final("error_m").max() < look_then_move_error(sc, CALIB)


def test_a_wrong_rotation_in_the_loop_still_converges_but_bends_the_path(sc):
    q0 = sc.random_starts(3, seed=2)
    nominal = simulate_point_servo(sc, q0)
    wrong = simulate_point_servo(sc, q0, Errors(extrinsic_deg=10.0, seed=3))
    assert (wrong.reason == "converged").all()
    assert not np.allclose(nominal.uv[5], wrong.uv[5])


@pytest.mark.parametrize(
    "depth, errors",
    [
        (
            "true",
            Errors(extrinsic_deg=5.0, seed=1),
        ),  # a rotation error reaches the velocity mapping
        ("plane", Errors(extrinsic_m=0.02, seed=1)),
    ],  # a translation error reaches the plane depths
)
def test_the_extrinsic_error_reaches_the_controller(sc, depth, errors):
    q0 = sc.random_starts(2, seed=3)
    nominal = simulate_point_servo(sc, q0, depth=depth)
    wrong = simulate_point_servo(sc, q0, errors, depth=depth)
    assert np.abs(nominal.uv[3] - wrong.uv[3]).max() > 0.05
    assert wrong.final("error_m").max() < 2e-3


def test_a_skewed_camera_is_projected_and_back_projected_with_its_skew(sc):
    from labkit.servo.point import _depth
    from labkit.vision.camera import PinholeCamera, intrinsics_matrix

    cam = PinholeCamera(intrinsics_matrix(600.0, 620.0, 320.0, 240.0, skew=40.0), 640, 480)
    skewed = type(sc)(sc.arm, cam, sc.T_BC, sc.p_target, sc.R_tool)
    q0 = skewed.random_starts(4, seed=1)
    res = simulate_point_servo(skewed, q0, Errors(), depth="plane")
    p_07 = sc.arm.fk_tool(q0)[:, :3, 3]
    # the true marker pixels are the camera's own projection (which applies the skew)
    np.testing.assert_allclose(res.uv[0], cam.project_from_base(p_07, sc.T_BC), atol=1e-9)
    np.testing.assert_allclose(
        res.uv_target,
        np.broadcast_to(cam.project_from_base(sc.p_target, sc.T_BC), (4, 2)),
        atol=1e-9,
    )
    # the depth of a pixel's ray on the plane of its point is the point's camera depth
    Z_true = (p_07 - sc.T_BC[:3, 3]) @ sc.T_BC[:3, 2]
    np.testing.assert_allclose(
        _depth(sc.T_BC, cam.project_from_base(p_07, sc.T_BC), cam.K, p_07[:, 2]), Z_true, rtol=1e-12
    )
    assert (res.reason == "converged").all() and res.final("error_m").max() < 2e-3
