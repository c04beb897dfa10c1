"""The bench's eye-to-hand calibration sets up for every seed and budget the experiment uses
(issue 18), stays deterministic, and says what is wrong with the scene when it cannot."""

import re

import numpy as np
import pytest

from labkit.errors import CalibrationError
from labkit.experiment.runner import ExperimentConfig
from labkit.kinematics import SEED_ARM
from labkit.kinematics.rotations import angle_between, matrix_from_rotvec
from labkit.sim.bench.calibrate import (
    PoseOutcome,
    calibration_poses,
    max_pose_attempts,
    self_calibrate,
)
from labkit.sim.bench.gripper import MARKER_IN_TOOL
from labkit.sim.bench.layout import DEFAULT_LAYOUT, BenchLayout
from labkit.sim.bench.world import BenchWorld, RigIO

pytestmark = pytest.mark.sim

CONFIG = ExperimentConfig()
#: The experiment calibrates every rig (Table 1's rows and the main rig) with the set-up seed
#: ``config.seed``, i.e. ``labkit experiment --seed S`` calibrates with seed S.
SMALLEST_BUDGET = min(CONFIG.table1_budgets)
BUDGETS = sorted({*CONFIG.table1_budgets, CONFIG.calibration_poses})
#: Issue 18's seed, and the default.
ISSUE_SEED = 31337
#: Every calibrated camera pose below is this close to the truth, and over the 100 seeds the
#: median is closer than MEDIAN_ERROR_*. Measured with 6 views over seeds 0-99: worst 6.3 mm and
#: 0.55 deg, median 1.0 mm and 0.08 deg; before issue 18, with the wrist hiding part of the marker
#: in some views, the median of the seeds that set up at all was 3.6 mm and 0.28 deg.
MAX_ERROR_MM, MAX_ERROR_DEG = 8.0, 0.7
MEDIAN_ERROR_MM, MEDIAN_ERROR_DEG = 1.5, 0.15


@pytest.fixture(scope="module")
def bench():
    """One bench re-used across seeds (building a world costs more than a 6-view calibration)."""
    world = BenchWorld()
    yield world, RigIO(world)
    world.close()


def calibrate(bench, n_poses, seed, layout=DEFAULT_LAYOUT):
    """The calibration step of :meth:`labkit.sim.bench.rig.BenchRig.setup`, on a re-used bench."""
    world, io = bench
    world.reset()
    io.wait(0.1)
    return self_calibrate(io, layout.datasheet_camera(), layout, n_poses, seed=seed)


def pose_error(T_BC, T_BC_true):
    mm = 1000 * np.linalg.norm(T_BC[:3, 3] - T_BC_true[:3, 3])
    return mm, np.degrees(angle_between(T_BC[:3, :3], T_BC_true[:3, :3]))


def check_setups(bench, n_poses, seeds):
    """Calibrate for every seed: what went wrong (empty if every one set up) and the errors."""
    T_BC_true = bench[0].true_T_BC()
    problems, errors = [], []
    for seed in seeds:
        try:
            run = calibrate(bench, n_poses, seed)
        except CalibrationError as exc:
            problems.append((seed, str(exc)))
            continue
        seen = run.outcomes.count(PoseOutcome.SEEN)
        mm, deg = pose_error(run.T_BC, T_BC_true)
        errors.append((mm, deg))
        if not (run.n_seen == seen == n_poses and run.n_tried <= max_pose_attempts(n_poses)):
            problems.append((seed, f"{run.n_seen} views ({seen} seen) in {run.n_tried} poses"))
        elif not (mm < MAX_ERROR_MM and deg < MAX_ERROR_DEG):
            problems.append((seed, f"T_BC off by {mm:.2f} mm, {deg:.3f} deg"))
    return problems, np.array(errors).reshape(-1, 2)


@pytest.mark.slow
def test_every_seed_sets_up_the_smallest_budget(bench):
    # experiments --seed 0 .. 99 (the default is 0), with Table 1's 6-view row
    problems, errors = check_setups(bench, SMALLEST_BUDGET, range(CONFIG.seed, CONFIG.seed + 100))
    assert not problems, f"{len(problems)} of 100 seeds: {problems}"
    mm, deg = np.median(errors, axis=0)
    assert mm < MEDIAN_ERROR_MM and deg < MEDIAN_ERROR_DEG, (mm, deg)


@pytest.mark.slow
@pytest.mark.parametrize("n_poses", BUDGETS)
def test_every_budget_sets_up(bench, n_poses):
    problems, _ = check_setups(bench, n_poses, (CONFIG.seed, 8, ISSUE_SEED))
    assert not problems, problems


def test_the_same_seed_gives_the_same_calibration_bit_for_bit(bench):
    a, b = calibrate(bench, 6, seed=8), calibrate(bench, 6, seed=8)
    assert np.array_equal(a.T_BC, b.T_BC) and a.outcomes == b.outcomes
    other = calibrate(bench, 6, seed=9)
    assert not np.array_equal(a.T_BC, other.T_BC)


def test_poses_outside_the_joint_limits_are_replaced_without_moving(bench):
    # the first seed whose first six poses include one no IK branch reaches within the limits
    # (before issue 18 such a seed could not set up its 6-view rig)
    reach = [
        SEED_ARM.ik_tool(calibration_poses(DEFAULT_LAYOUT, 6, seed)).within_limits.any(-1)
        for seed in range(20)
    ]
    seed = next(s for s, r in enumerate(reach) if not r.all())
    run = calibrate(bench, 6, seed)
    assert run.outcomes[: len(reach[seed])].count(PoseOutcome.UNREACHABLE) == (~reach[seed]).sum()
    assert run.n_seen == 6 and run.n_tried > 6


def turned_camera(angle):
    """The true camera turned about its own x axis by ``angle`` (rad); the layout, and so the
    controller, still believe it watches the pick area."""
    T = np.eye(4)
    T[:3, :3] = matrix_from_rotvec([angle, 0.0, 0.0])
    return T


def markers_in_true_image(world, layout, n):
    """Share of the first ``n`` candidate markers that the true camera has in its image."""
    cam, T_BC = world.true_camera()
    T = calibration_poses(layout, n, seed=0)
    P_C = (T[:, :3, :3] @ MARKER_IN_TOOL + T[:, :3, 3] - T_BC[:3, 3]) @ T_BC[:3, :3]
    uv = P_C[:, :2] / P_C[:, 2:] @ cam.K[:2, :2].T + cam.K[:2, 2]
    inside = (P_C[:, 2] > 0) & (uv >= 0).all(-1) & (uv < [cam.width, cam.height]).all(-1)
    return inside.mean()


def counts_in(message):
    """The counts a calibration failure's message gives, by cause."""
    tried = int(re.search(r"seen in only (\d+) of (\d+) poses tried", message).group(2))
    by_cause = {
        cause: int(m.group(1))
        for cause, text in (
            (PoseOutcome.UNREACHABLE, "outside the arm's joint limits"),
            (PoseOutcome.NOT_SEEN, "reached, but no marker in the image"),
        )
        if (m := re.search(rf"(\d+) {re.escape(text)}", message))
    }
    return tried, by_cause


def test_a_camera_looking_away_is_named_as_the_cause():
    world = BenchWorld(camera_offset=turned_camera(1.0))
    try:
        io = RigIO(world)
        assert markers_in_true_image(world, DEFAULT_LAYOUT, 24) == 0.0  # the premise
        with pytest.raises(CalibrationError) as info:
            self_calibrate(io, DEFAULT_LAYOUT.datasheet_camera(), DEFAULT_LAYOUT, 6, seed=0)
        msg = str(info.value)
        tried, by_cause = counts_in(msg)
        assert tried == max_pose_attempts(6) == sum(by_cause.values())
        assert by_cause[PoseOutcome.NOT_SEEN] > by_cause.get(PoseOutcome.UNREACHABLE, 0)
        assert "camera looks at the pick area" in msg and "within the arm's reach" not in msg
        # the arm is back at home: a retry starts from where a set-up always starts
        np.testing.assert_allclose(io.joints(), DEFAULT_LAYOUT.home, atol=5e-3)
    finally:
        world.close()


def test_a_pick_area_out_of_reach_is_named_as_the_cause(bench):
    far = BenchLayout(pick_area=(1.2, 1.5, -0.15, 0.15))
    with pytest.raises(CalibrationError) as info:
        calibrate(bench, 6, seed=0, layout=far)
    msg = str(info.value)
    tried, by_cause = counts_in(msg)
    assert by_cause == {PoseOutcome.UNREACHABLE: tried} and tried == max_pose_attempts(6)
    assert "within the arm's reach" in msg and "camera" not in msg


def test_poses_the_first_calibration_puts_outside_the_image_are_skipped():
    # the true camera sees about half the pick area; once six views give a first calibration,
    # the controller moves only to poses whose marker it expects in the image
    world = BenchWorld(camera_offset=turned_camera(0.4))
    try:
        io = RigIO(world)
        assert 0.3 < markers_in_true_image(world, DEFAULT_LAYOUT, 48) < 0.8  # the premise
        run = self_calibrate(io, DEFAULT_LAYOUT.datasheet_camera(), DEFAULT_LAYOUT, 12, seed=0)
        sixth = [i for i, o in enumerate(run.outcomes) if o == PoseOutcome.SEEN][5]
        later = run.outcomes[sixth + 1 :]
        assert run.n_seen == 12 and PoseOutcome.OUT_OF_VIEW in later
        assert PoseOutcome.NOT_SEEN not in later
    finally:
        world.close()


def test_too_few_views_asked_for_is_refused(bench):
    with pytest.raises(CalibrationError, match="at least 6"):
        calibrate(bench, 5, seed=0)
