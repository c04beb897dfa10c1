"""The laws: exponential decay at the rate each law predicts, gains, depth, PnP, switching."""

import numpy as np
import pytest

from labkit.errors import ConfigurationError, ShapeError
from labkit.kinematics.dh import inverse_transform
from labkit.kinematics.rotations import angle_between
from labkit.servo.features import normalised_from_pixel, pixel_from_normalised, square_target
from labkit.servo.laws import (
    IBVS,
    PBVS,
    AdaptiveGain,
    DirectMapping,
    PointServo,
    Switching,
    depth_from_area,
    pose_from_points,
)
from labkit.servo.sim import LAWS, Scenario, make_law, random_starts, simulate

LAM, DT = 2.0, 0.01
PREDICTED = 1 - LAM * DT  # e(k+1) = (1 - lambda dt) e(k)


@pytest.fixture(scope="module", params=["eye_in_hand", "eye_to_hand"])
def scenario(request):
    return Scenario.eye_in_hand() if request.param == "eye_in_hand" else Scenario.eye_to_hand()


def _small_starts(sc):
    return random_starts(sc, 3, seed=5, max_m=(0.01, 0.01, 0.01), max_deg=3.0)


def _feature_error(sc, res):
    K = sc.camera.K
    d = normalised_from_pixel(res.uv, K) - normalised_from_pixel(sc.uv_star, K)
    return np.linalg.norm(d.reshape(d.shape[:2] + (-1,)), axis=-1)  # (T + 1, B)


def _camera_error(sc, res):
    """|t| and theta of the current camera in the desired camera frame, (T + 1, B) each."""

    def T_CO(q):
        if sc.configuration == "eye_in_hand":
            return inverse_transform(sc.camera_pose(q)) @ sc.T_BO
        return inverse_transform(sc.T_BC) @ sc.arm.fk_tool(q) @ sc.T_7O

    T = T_CO(sc.q_goal) @ inverse_transform(T_CO(res.q))
    return np.linalg.norm(T[..., :3, 3], axis=-1), angle_between(T[..., :3, :3], np.eye(3))


def _decays_as_predicted(e, predicted=PREDICTED, tol=5e-4, n=10):
    ratio = e[1 : n + 1] / e[:n]
    return bool(np.all(np.abs(ratio - predicted) < tol)), ratio


class _Flipped:
    """A broken law: the sign of the twist flipped."""

    def __init__(self, law):
        self.law, self.depth = law, getattr(law, "depth", "true")

    def reset(self):
        self.law.reset()

    def twist(self, uv, uv_star, Z=None):
        return -self.law.twist(uv, uv_star, Z)


def test_ibvs_feature_error_decays_at_one_minus_lambda_dt(scenario):
    sc = scenario
    res = simulate(sc, make_law("ibvs", sc, gain=LAM), _small_starts(sc), dt=DT, max_iter=12)
    ok, ratio = _decays_as_predicted(_feature_error(sc, res))
    assert ok, ratio


def test_the_decay_check_catches_a_wrong_law(scenario):
    sc = scenario
    bad = simulate(
        sc, _Flipped(make_law("ibvs", sc, gain=LAM)), _small_starts(sc), dt=DT, max_iter=12
    )
    assert not _decays_as_predicted(_feature_error(sc, bad))[0]
    fast = simulate(sc, make_law("ibvs", sc, gain=1.5 * LAM), _small_starts(sc), dt=DT, max_iter=12)
    assert not _decays_as_predicted(_feature_error(sc, fast))[0]


def test_pbvs_camera_pose_error_decays_at_one_minus_lambda_dt(scenario):
    sc = scenario
    res = simulate(sc, make_law("pbvs", sc, gain=LAM), _small_starts(sc), dt=DT, max_iter=12)
    t, th = _camera_error(sc, res)
    for e in (t, th):
        ok, ratio = _decays_as_predicted(e)
        assert ok, ratio
    bad = simulate(
        sc, _Flipped(make_law("pbvs", sc, gain=LAM)), _small_starts(sc), dt=DT, max_iter=12
    )
    assert not _decays_as_predicted(_camera_error(sc, bad)[0])[0]


def test_direct_mapping_decays_at_the_predicted_rate_near_the_goal(scenario):
    """G = L*^+ is exact at the goal, so close to it the decay is the predicted one (looser
    tolerance: G is not re-evaluated, the error is first order in the distance)."""
    sc = scenario
    res = simulate(sc, make_law("direct", sc, gain=LAM), _small_starts(sc), dt=DT, max_iter=12)
    ok, ratio = _decays_as_predicted(_feature_error(sc, res), tol=3e-3)
    assert ok, ratio
    bad = simulate(
        sc, _Flipped(make_law("direct", sc, gain=LAM)), _small_starts(sc), dt=DT, max_iter=12
    )
    assert not _decays_as_predicted(_feature_error(sc, bad), tol=3e-3)[0]


def test_direct_mapping_from_probe_motions_equals_the_goal_interaction_matrix():
    sc = Scenario.eye_in_hand()
    P_C = sc.points_in_camera(sc.q_goal)

    def observe(d):  # the camera displaced by the small motion d, in its own frame
        from labkit.kinematics.dh import pose_from_rotation_translation
        from labkit.kinematics.rotations import matrix_from_rotvec

        T = pose_from_rotation_translation(matrix_from_rotvec(d[3:]), d[:3])
        Ti = inverse_transform(T)
        return sc.pixels(P_C @ Ti[:3, :3].T + Ti[:3, 3])

    G_probe = DirectMapping.from_probes(observe, sc.uv_star, step=1e-5).G
    G_model = DirectMapping.from_goal(sc.camera.K, sc.uv_star, sc.Z_star).G
    np.testing.assert_allclose(G_probe, G_model, rtol=1e-4, atol=1e-7)


def test_adaptive_gain_is_high_near_the_goal_and_low_far_away():
    g = AdaptiveGain(6.0, 3.0, 1.0)
    e = np.array([0.0, 1.0, 10.0, 100.0, 1e4])
    lam = g(e)
    assert lam[0] == 6.0 and abs(lam[-1] - 3.0) < 1e-12
    assert np.all(np.diff(lam) < 0)
    # slope at zero is -l0'
    assert abs((g(1e-6) - g(0.0)) / 1e-6 + 1.0) < 1e-4
    with pytest.raises(ConfigurationError):
        AdaptiveGain(1.0, 2.0, 0.1)


def test_a_non_positive_gain_is_refused():
    K = np.eye(3)
    with pytest.raises(ConfigurationError, match="gain"):
        IBVS(K, 1.0, gain=-1.0).twist(np.zeros((4, 2)), np.ones((4, 2)), Z=np.ones(4))


def test_ibvs_asks_for_depth_when_it_needs_it():
    with pytest.raises(ConfigurationError, match="depth"):
        IBVS(np.eye(3), 1.0, depth="stereo").twist(np.zeros((4, 2)), np.ones((4, 2)))
    with pytest.raises(ConfigurationError):
        IBVS(np.eye(3), 1.0, depth="guess")
    with pytest.raises(ShapeError):
        IBVS(np.eye(3), 1.0).twist(np.zeros((4, 2)), np.ones((3, 2)), Z=np.ones(4))


def test_depth_from_area_is_exact_for_a_fronto_parallel_target():
    sq = square_target(0.05)
    for Z in (0.2, 0.3, 0.9):
        xy = (sq[:, :2] + [0.01, -0.02]) / Z
        np.testing.assert_allclose(depth_from_area(xy, sq[:, :2] / 0.3, 0.3), Z)


def test_pose_from_points_recovers_a_known_pose():
    from labkit.kinematics.dh import pose_from_rotation_translation
    from labkit.kinematics.rotations import matrix_from_rotvec

    K = np.array([[600.0, 0, 320], [0, 600.0, 240], [0, 0, 1]])
    T = pose_from_rotation_translation(matrix_from_rotvec([0.2, -0.1, 0.7]), [0.02, -0.01, 0.4])
    P = square_target(0.05) @ T[:3, :3].T + T[:3, 3]
    uv = pixel_from_normalised(P[:, :2] / P[:, 2:], K)
    np.testing.assert_allclose(pose_from_points(uv, square_target(0.05), K), T, atol=1e-8)
    np.testing.assert_allclose(
        pose_from_points(np.stack([uv, uv]), square_target(0.05), K)[1], T, atol=1e-8
    )


def test_switching_follows_its_rule_with_hysteresis():
    sc = Scenario.eye_in_hand()
    K = sc.camera.K
    law = Switching(
        PBVS(K, sc.model), IBVS(K, sc.Z_star, depth="constant"), switch_px=40.0, hysteresis_px=20.0
    )
    modes = []
    for shift in (100.0, 50.0, 30.0, 55.0, 70.0, 50.0, 39.0):
        law.twist(sc.uv_star + [shift, 0.0], sc.uv_star)
        modes.append(bool(law.mode))
    #           far   band  near  band  far   band  near
    assert modes == [False, False, True, True, False, False, True]
    law.reset()
    law.twist(sc.uv_star + [50.0, 0.0], sc.uv_star)
    assert bool(law.mode)  # a fresh start inside the band begins near


def test_switching_uses_the_far_law_far_away_and_the_near_law_close_in():
    sc = Scenario.eye_in_hand()
    K = sc.camera.K
    far, near = PBVS(K, sc.model, gain=1.0), IBVS(K, sc.Z_star, depth="constant", gain=1.0)
    law = Switching(far, near, switch_px=40.0)
    uv = np.stack([sc.uv_star + [100.0, 5.0], sc.uv_star + [10.0, -5.0]])
    out = law.twist(uv, sc.uv_star)
    np.testing.assert_allclose(out[0], far.twist(uv[0], sc.uv_star))
    np.testing.assert_allclose(out[1], near.twist(uv[1], sc.uv_star))


def test_point_servo_error_decays_exponentially():
    K = np.array([[600.0, 0, 320], [0, 600.0, 240], [0, 0, 1]])
    law = PointServo(K, gain=LAM)
    P = np.array([0.05, -0.03, 0.6])
    P_star = np.array([0.0, 0.02, 0.55])

    def pix(p):
        return pixel_from_normalised(p[:2] / p[2], K)

    e0 = np.linalg.norm(law.error(pix(P), pix(P_star), P[2], P_star[2]))
    for _ in range(10):
        P = P + DT * law.velocity(pix(P), pix(P_star), P[2], P_star[2])
    e10 = np.linalg.norm(law.error(pix(P), pix(P_star), P[2], P_star[2]))
    assert abs((e10 / e0) ** 0.1 - PREDICTED) < 1e-3


@pytest.mark.parametrize("name", LAWS)
def test_every_law_returns_zero_at_the_goal(name):
    sc = Scenario.eye_in_hand()
    law = make_law(name, sc)
    np.testing.assert_allclose(law.twist(sc.uv_star, sc.uv_star, Z=sc.Z_star), 0.0, atol=1e-9)


def test_direct_mapping_checks_its_matrix():
    with pytest.raises(ShapeError, match="6 x 2N"):
        DirectMapping(np.zeros((6, 7)))
    law = DirectMapping(np.zeros((6, 8)).tolist())
    with pytest.raises(ShapeError, match="maps 4 points"):
        law.twist(np.zeros((3, 2)), np.zeros((3, 2)))


def test_point_servo_rejects_a_bad_target_depth():
    from labkit.errors import ProjectionError
    from labkit.servo.laws import PointServo

    law = PointServo(np.array([[600.0, 0, 320], [0, 600.0, 240], [0, 0, 1]]))
    for bad in (np.nan, -0.6, 0.0, np.inf):
        with pytest.raises(ProjectionError, match="Z_star must be finite and > 0"):
            law.velocity([380.0, 240.0], [320.0, 240.0], Z=0.6, Z_star=bad)
    with pytest.raises(ProjectionError, match="Z_star"):
        law.velocity([[380.0, 240.0]] * 2, [320.0, 240.0], Z=[0.6, 0.6], Z_star=[0.6, -0.1])


def test_pixel_error_checks_its_inputs():
    from labkit.errors import NonFiniteError
    from labkit.servo.laws import pixel_error

    assert (
        float(pixel_error([[[0.0, 0.0], [3.0, 4.0]]] * 3, [[0.0, 1.0], [0.0, 0.0]])[2]) == 5.0
    )  # goal broadcast
    with pytest.raises(ShapeError, match="same N"):
        pixel_error(np.zeros((4, 2)), np.zeros((3, 2)))
    with pytest.raises(ShapeError, match=r"\(\.\.\., 2\)"):
        pixel_error(np.zeros((4, 3)), np.zeros((4, 3)))
    with pytest.raises(ShapeError, match="do not broadcast"):
        pixel_error(np.zeros((3, 4, 2)), np.zeros((2, 4, 2)))
    with pytest.raises(NonFiniteError):
        pixel_error([[np.nan, 0.0]], [[0.0, 0.0]])


def test_depth_from_area_rejects_mismatched_shapes():
    sq = square_target(0.05)[:, :2] / 0.3
    with pytest.raises(ShapeError, match="same N"):
        depth_from_area(sq, sq[:3], 0.3)
    with pytest.raises(ShapeError, match="do not broadcast"):
        depth_from_area(np.stack([sq] * 3), np.stack([sq] * 2), 0.3)
    with pytest.raises(ShapeError, match=r"\(\.\.\., 2\)"):
        depth_from_area(np.zeros((4, 3)), np.zeros((4, 3)), 0.3)
    np.testing.assert_allclose(
        depth_from_area(np.stack([sq / 2] * 3), sq, 0.3), 0.6
    )  # one goal for a batch
