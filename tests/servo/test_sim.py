"""The kinematic loop: the issue's must-show numbers, honest failures, determinism."""

import numpy as np
import pytest

from labkit.errors import ConfigurationError
from labkit.kinematics.dh import pose_from_rotation_translation
from labkit.kinematics.rotations import matrix_from_rotvec
from labkit.servo.experiments import run_experiment
from labkit.servo.sim import (
    FIXED_POSES,
    LAWS,
    STALL_WINDOW,
    TOL_DEG,
    TOL_M,
    TOL_PX,
    Errors,
    Scenario,
    _joints_from_perturbation,
    make_law,
    random_starts,
    simulate,
    start_with_pixel_error,
)

CONFIGS = ["eye_in_hand", "eye_to_hand"]


@pytest.fixture(scope="module")
def scenarios():
    return {"eye_in_hand": Scenario.eye_in_hand(), "eye_to_hand": Scenario.eye_to_hand()}


def _true_errors(sc, q):
    """Largest pixel error, tool position error (m) and tool angle error (deg) at joints
    q (B, 6).
    """
    T_07, T_07_goal = sc.arm.fk_tool(q), sc.arm.fk_tool(sc.q_goal)
    P_O = np.c_[sc.model, np.ones(len(sc.model))]

    def pixels(T_07q):
        if sc.configuration == "eye_in_hand":
            T_BC, P_B = T_07q @ sc.T_7C, (sc.T_BO @ P_O.T).T[:, :3]
        else:
            T_BC, P_B = sc.T_BC, (T_07q @ sc.T_7O @ P_O.T).T[:, :3]
        return sc.camera.project_from_base(P_B, T_BC)

    goal = pixels(T_07_goal)
    px = np.array([np.linalg.norm(pixels(T) - goal, axis=-1).max() for T in T_07])
    m = np.linalg.norm(T_07[:, :3, 3] - T_07_goal[:3, 3], axis=-1)
    # |R - R*|_F = 2 sqrt(2) sin(theta / 2) for two rotations theta apart
    fro = np.linalg.norm(T_07[:, :3, :3] - T_07_goal[:3, :3], axis=(-1, -2))
    deg = np.degrees(2 * np.arcsin(np.clip(fro / (2 * np.sqrt(2)), 0, 1)))
    return px, m, deg


@pytest.mark.slow
@pytest.mark.parametrize("configuration", CONFIGS)
@pytest.mark.parametrize("law", LAWS)
def test_nominal_every_law_converges_from_99_percent_of_100_starts(law, configuration):
    stats, res = run_experiment(law, 100, seed=0, configuration=configuration, return_result=True)
    assert stats["converged_fraction"] >= 0.99, stats["reasons"]
    conv = res.converged
    # converged means all three criteria, on the true (noise-free) state, recomputed here from
    # the final joints with the arm's fk_tool and the camera's own projection
    sc = Scenario.eye_in_hand() if configuration == "eye_in_hand" else Scenario.eye_to_hand()
    px, m, deg = _true_errors(sc, res.final("q"))
    assert np.all(px[conv] < TOL_PX)
    assert np.all(m[conv] < TOL_M)
    assert np.all(deg[conv] < TOL_DEG)
    np.testing.assert_allclose(res.final("error_px"), px, atol=1e-9)
    np.testing.assert_allclose(res.final("error_m"), m, atol=1e-12)
    np.testing.assert_allclose(res.final("error_deg"), deg, atol=1e-6)
    assert np.median(res.error_px[0]) > 50  # the starts are not trivially close


@pytest.mark.slow
@pytest.mark.parametrize("focal", [-0.2, 0.2])
@pytest.mark.parametrize("depth", [0.5, 2.0])
def test_ibvs_is_robust_to_focal_and_depth_errors(focal, depth):
    stats = run_experiment("ibvs", 100, seed=0, errors=Errors(focal=focal, depth=depth))
    assert stats["converged_fraction"] >= 0.95, stats["reasons"]


def test_the_errors_change_the_path_not_the_end_point(scenarios):
    sc = scenarios["eye_in_hand"]
    q0 = random_starts(sc, 5, seed=3)
    e = Errors(focal=0.2, depth=2.0, principal_point=10.0, extrinsic_m=0.01, extrinsic_deg=2.0)
    nominal = simulate(sc, make_law("ibvs", sc), q0)
    wrong = simulate(sc, make_law("ibvs", sc, e), q0, e)
    assert wrong.converged.all() and nominal.converged.all()
    assert not np.allclose(wrong.uv[5], nominal.uv[5])  # the errors did reach the controller


def test_large_rotation_about_the_optical_axis_breaks_the_direct_mapping_and_switching_recovers(
    scenarios,
):
    sc = scenarios["eye_in_hand"]
    dT = pose_from_rotation_translation(
        matrix_from_rotvec([0.0, 0.0, np.radians(-120.0)]), [0.0, 0.0, 0.0]
    )
    q, ok = _joints_from_perturbation(sc, dT[None])
    assert ok[0]
    direct = simulate(sc, make_law("direct", sc), q)
    assert direct.reason[0] == "lost_feature"
    # reported where it happened: a feature outside the image at the last iteration
    uv = direct.final("uv")[0]
    w, h = sc.camera.width, sc.camera.height
    assert np.any((uv[:, 0] < 0) | (uv[:, 0] > w - 1) | (uv[:, 1] < 0) | (uv[:, 1] > h - 1))
    assert simulate(sc, make_law("switching", sc), q).reason[0] == "converged"


def test_ibvs_retreats_under_a_near_half_turn_and_the_loss_is_reported(scenarios):
    sc = scenarios["eye_to_hand"]
    dT = pose_from_rotation_translation(
        matrix_from_rotvec([0.0, 0.0, np.radians(-170.0)]), [0.0, 0.0, 0.0]
    )
    q, _ = _joints_from_perturbation(sc, dT[None])
    res = simulate(sc, make_law("ibvs", sc), q)
    # the classic IBVS retreat along the optical axis, until the arm runs out of joint range
    assert res.reason[0] == "joint_limit"
    assert res.final("error_m")[0] > 0.1 and res.final("error_px")[0] > 100
    assert simulate(sc, make_law("pbvs", sc), q).reason[0] == "converged"


class _Lazy:
    depth = "true"

    def reset(self):
        pass

    def twist(self, uv, uv_star, Z=None):
        return np.zeros(uv.shape[:-2] + (6,))


class _Spin(_Lazy):
    def twist(self, uv, uv_star, Z=None):
        out = np.zeros(uv.shape[:-2] + (6,))
        out[..., 5] = 1.0  # turn about the optical axis forever: joint 6 reaches its limit
        return out


def test_a_stall_is_reported_as_a_local_minimum_not_hidden(scenarios):
    sc = scenarios["eye_in_hand"]
    res = simulate(sc, _Lazy(), random_starts(sc, 2, seed=0))
    assert res.reason.tolist() == ["local_minimum", "local_minimum"]
    assert np.all(res.iterations == STALL_WINDOW)
    assert np.all(res.final("error_px") > 1.0)


def test_a_joint_at_its_limit_is_reported(scenarios):
    sc = scenarios["eye_in_hand"]
    res = simulate(sc, _Spin(), random_starts(sc, 1, seed=0))
    assert res.reason[0] == "joint_limit"
    q = res.final("q")[0]
    assert np.any(np.abs(q - sc.arm.q_max) < 0.05) or np.any(np.abs(q - sc.arm.q_min) < 0.05)


def test_same_seed_same_numbers_bit_for_bit(scenarios):
    sc = scenarios["eye_to_hand"]
    e = Errors(pixel_noise=0.5, drop_rate=0.2, extrinsic_m=0.01, extrinsic_deg=2.0, seed=7)
    runs = [
        simulate(sc, make_law("switching", sc, e), random_starts(sc, 4, seed=2), e, max_iter=60)
        for _ in range(2)
    ]
    np.testing.assert_array_equal(runs[0].uv, runs[1].uv)
    np.testing.assert_array_equal(runs[0].q, runs[1].q)
    other = simulate(
        sc,
        make_law("switching", sc, e),
        random_starts(sc, 4, seed=2),
        Errors(**{**e.__dict__, "seed": 8}),
        max_iter=60,
    )
    assert not np.array_equal(runs[0].q, other.q)


def test_injected_errors_reach_the_controller(scenarios):
    sc = scenarios["eye_in_hand"]
    q0 = random_starts(sc, 3, seed=1)
    base = simulate(sc, make_law("ibvs", sc), q0, max_iter=5)
    for e in (
        Errors(pixel_noise=1.0),
        Errors(drop_rate=0.5),
        Errors(focal=0.1),
        Errors(principal_point=5.0),
        Errors(depth=2.0),
        Errors(extrinsic_m=0.02),
    ):
        run = simulate(sc, make_law("ibvs", sc, e), q0, e, max_iter=5)
        assert not np.allclose(run.q[-1], base.q[-1]), e


def test_adaptive_gain_reaches_half_a_pixel_from_250_px_within_60_iterations(scenarios):
    sc = scenarios["eye_in_hand"]
    q = np.array([start_with_pixel_error(sc, 250.0, seed=s) for s in range(3)])
    res = simulate(sc, make_law("ibvs", sc), q)
    np.testing.assert_allclose(res.error_px[0], 250.0, rtol=1e-6)
    first = res.first_below(0.5)
    assert np.all((first > 0) & (first <= 60)), first


def test_bad_starts_are_refused(scenarios):
    sc = scenarios["eye_in_hand"]
    with pytest.raises(ConfigurationError, match="outside"):
        simulate(sc, make_law("ibvs", sc), sc.arm.q_max + 0.1)
    with pytest.raises(ConfigurationError):
        make_law("visual-magic", sc)
    with pytest.raises(ConfigurationError):
        Errors(drop_rate=1.0)


def test_the_belief_carries_exactly_the_injected_errors(scenarios):
    from labkit.kinematics.dh import inverse_transform
    from labkit.kinematics.rotations import angle_between

    sc = scenarios["eye_to_hand"]
    b = Errors(
        focal=0.2, principal_point=7.0, depth=1.5, extrinsic_m=0.01, extrinsic_deg=2.0, seed=4
    ).belief(sc)
    K = sc.camera.K
    np.testing.assert_allclose(np.diag(b.K)[:2], 1.2 * np.diag(K)[:2])
    np.testing.assert_allclose(b.K[:2, 2], K[:2, 2] + 7.0)
    assert b.T_7C is None  # eye-to-hand: the camera's mount is T_BC
    dT = inverse_transform(sc.T_BC) @ b.T_BC
    assert abs(np.linalg.norm(dT[:3, 3]) - 0.01) < 1e-12
    assert abs(np.degrees(angle_between(dT[:3, :3], np.eye(3))) - 2.0) < 1e-9
    assert b.depth == 1.5


def test_each_configuration_fixes_its_own_two_poses(scenarios):
    """A pose name means one pair of frames: eye-in-hand fixes T_7C and T_BO, eye-to-hand T_BC
    and T_7O; a scenario with the other pair (or a mix) is refused."""
    import dataclasses

    for name, sc in scenarios.items():
        fixed = {n for n in ("T_7C", "T_BO", "T_BC", "T_7O") if getattr(sc, n) is not None}
        assert fixed == set(FIXED_POSES[name])
    sc = scenarios["eye_in_hand"]
    with pytest.raises(ConfigurationError, match="fixes exactly T_7C and T_BO, got T_BO, T_BC"):
        dataclasses.replace(sc, T_7C=None, T_BC=np.eye(4))
    # the belief moves the mount the configuration has, and the camera pose follows it
    b = Errors(extrinsic_m=0.01, seed=1).belief(sc)
    assert b.T_BC is None and b.T_7C is not None
    q = sc.q_goal
    np.testing.assert_allclose(sc.camera_pose(q, b), sc.arm.fk_tool(q) @ b.T_7C)
    assert np.linalg.norm(sc.camera_pose(q, b)[:3, 3] - sc.camera_pose(q)[:3, 3]) > 0.009


def test_pbvs_moves_the_camera_on_a_straight_line_even_for_a_large_rotation(scenarios):
    """C&H's second PBVS choice: v = -lambda R^T t gives a straight camera path to the goal."""
    from labkit.kinematics.dh import inverse_transform

    sc = scenarios["eye_in_hand"]
    dT = pose_from_rotation_translation(
        matrix_from_rotvec(np.radians([-10.0, 10.0, 45.0])), [0.02, 0.0, 0.05]
    )
    q, ok = _joints_from_perturbation(sc, dT[None])
    assert ok[0]
    res = simulate(sc, make_law("pbvs", sc, gain=2.0), q, dt=0.01, max_iter=30)
    T_SC = inverse_transform(sc.camera_pose(sc.q_goal)) @ sc.camera_pose(
        res.q[:, 0]
    )  # camera in the goal camera frame
    t = T_SC[:, :3, 3]
    off_line = np.linalg.norm(np.cross(t, t[0]), axis=-1) / np.linalg.norm(t[0])
    assert off_line.max() < 2e-4, off_line.max()  # Euler steps: second order in dt
    ratio = np.linalg.norm(t[1:], axis=-1) / np.linalg.norm(t[:-1], axis=-1)
    assert np.all(np.abs(ratio - 0.98) < 5e-4)
