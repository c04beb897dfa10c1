"""The bench rig: frames, camera model, honest grasps, determinism, no ground truth in the loop."""

import inspect

import numpy as np
import pytest

from labkit.kinematics import SEED_ARM
from labkit.sim.bench import controller, coordinator, perception
from labkit.sim.bench.coordinator import Coordinator, Failure
from labkit.sim.bench.faults import Faults
from labkit.sim.bench.perception import Detection
from labkit.sim.bench.rig import BenchRig
from labkit.sim.bench.world import BenchWorld, RigIO
from labkit.sim.record import Recorder
from labkit.vision import find_blobs, hsv_threshold


@pytest.fixture(scope="module")
def rig():
    r = BenchRig(calibration_poses=12, template_views=3)
    yield r
    r.close()


def test_rig_urdf_frames_equal_fk():
    w = BenchWorld()
    try:
        p = w.sim.p
        T_BW = np.linalg.inv(w.T_WB)
        for q in SEED_ARM.random_joints(20, seed=3):
            for j, v in zip(w.arm_joints, q):
                p.resetJointState(w.robot, j, float(v))
            T_07 = T_BW @ w.sim.link_pose(w.robot, w.tool_link)
            T_06 = T_BW @ w.sim.link_pose(w.robot, w.arm_joints[5])
            np.testing.assert_allclose(T_07, SEED_ARM.fk_tool(q), atol=2e-6)
            np.testing.assert_allclose(T_06, SEED_ARM.fk(q), atol=2e-6)
    finally:
        w.close()


def test_camera_model_projects_a_rendered_marker_within_half_a_pixel():
    import pybullet

    w = BenchWorld()
    try:
        p = w.sim.p
        cam, T_BC = w.true_camera()
        for P_B in ([0.38, 0.05, -0.25], [0.30, -0.12, -0.28], [0.47, 0.14, -0.20]):
            w.reset()
            vis = p.createVisualShape(
                pybullet.GEOM_SPHERE, radius=0.006, rgbaColor=[0.1, 0.2, 0.95, 1]
            )
            p.createMultiBody(0, -1, vis, (w.T_WB @ np.r_[P_B, 1.0])[:3].tolist())
            img = w.render()
            from labkit.sim.bench.gripper import MARKER_HSV

            blobs = find_blobs(hsv_threshold(img, MARKER_HSV, rgb=True), min_area=3)
            assert blobs, "the marker was not rendered"
            uv = np.array(max(blobs, key=lambda b: b.area).centroid)
            np.testing.assert_allclose(uv, cam.project_from_base(np.array(P_B), T_BC), atol=0.5)
    finally:
        w.close()


def test_render_with_the_cached_table_equals_a_full_render(rig):
    """The table is rendered once and composited by depth (BenchWorld.render); the image must be
    the one-pass render's: produce, bin and the arm in view, over the table and over its edge."""
    w, io = rig.world, rig.io
    changed = []
    try:
        for k, q in enumerate(
            [None, (0.2, 0.9, 0.6, 0.0, 1.2, 0.3), (-0.5, 1.1, 0.9, 0.4, 0.8, -0.6)]
        ):
            w.reset(rig.scene(1000 + k))
            io.wait(0.2)
            if q is not None:
                for _ in range(240):
                    io.command(np.asarray(q))
            cached, full = w.render(), w.render_full()
            assert cached.shape == full.shape == (480, 640, 3) and cached.dtype == np.uint8
            d = np.abs(cached.astype(int) - full).max(axis=-1)
            # PyBullet's renderer itself flickers by one grey level at the odd pixel between two
            # renders of the same scene (the arm's overlapping solids); anything more is a bug
            assert d.max() <= 1 and np.count_nonzero(d) <= 3, (k, np.count_nonzero(d), d.max())
            changed.append(
                float(np.abs(cached.astype(int) - w._bg[0]).max(axis=-1).astype(bool).mean())
            )
    finally:
        w.reset()
    # and the scenes really had things in front of the table (the test compares something)
    assert min(changed) > 0.01, changed


def test_the_scenes_faults_come_with_the_reset_and_leave_with_the_next(rig):
    """One frozen WorldFaults per reset: the same conditions give the same noisy frame and lost
    frames, and a nominal reset after them leaves nothing behind (no state set around resets)."""
    w, io = rig.world, rig.io
    items = rig.scene(5)
    try:
        w.reset(items)
        clean = w.render()
        noisy = Faults(pixel_noise=8.0, dropped_frames=0.5).for_world(5)
        frames = []
        for _ in range(2):
            w.reset(items, faults=noisy)
            frames.append(([io.capture() is None for _ in range(8)], w.render()))
        (lost_a, img_a), (lost_b, img_b) = frames
        assert lost_a == lost_b and any(lost_a) and not all(lost_a)
        np.testing.assert_array_equal(img_a, img_b)
        assert np.abs(img_a.astype(int) - clean).mean() > 3.0
        w.reset(items)
        np.testing.assert_array_equal(w.render(), clean)
        assert all(io.capture() is not None for _ in range(8))
    finally:
        w.reset()


def test_calibration_recovers_the_camera_pose(rig):
    s = rig.setup_result
    assert s.markers_seen >= 10
    assert s.T_BC_error_mm < 5.0 and s.T_BC_error_deg < 0.5
    assert s.reprojection_rms_px < 1.5


class _FixedVision:
    """A vision system that reports one pepper where we say (to test the grasp itself)."""

    def __init__(self, position, yaw):
        self.det = Detection(
            "pepper",
            1.0,
            "red",
            (0.0, 0.0),
            np.asarray(position, float),
            float(yaw),
            0.12,
            0.056,
            1e3,
        )

    def targets(self, image):
        return [self.det]

    def finger_clearance(self, image, det, yaw, opening):
        return 0.0


def _single_pepper_world(x, y, yaw):
    from labkit.sim.produce import CATALOGUE, Placed

    w = BenchWorld()
    spec = CATALOGUE["red_pepper"]
    w.reset([Placed(spec, x, y, yaw, spec.radius, spec.length)])
    return w


# the open fingers' faces are FINGER_MAX_OPENING = 60 mm either side of the TCP and a pepper is
# 28 mm in radius: it is captured (and centred by the coupled fingers) up to about 32 mm off
# the axis
@pytest.mark.parametrize(
    "offset_mm, ok", [(0.0, True), (20.0, True), (100.0, False), (-100.0, False)]
)
def test_a_grasp_offset_beyond_the_capture_range_really_fails(offset_mm, ok):
    x, y, yaw = 0.38, 0.02, 0.4
    w = _single_pepper_world(x, y, yaw)
    try:
        io = RigIO(w)
        io.wait(0.3)
        n = np.array(
            [-np.sin(yaw), np.cos(yaw)]
        )  # across the pepper: the fingers' closing direction
        pos = np.array([x, y, w.layout.table_z + 0.028])
        pos[:2] += n * offset_mm / 1000.0
        rep = Coordinator(io, _FixedVision(pos, yaw), w.layout).run()
        io.wait(0.5)
        assert w.in_bin(0) == ok
        assert rep.success == ok
        if not ok:
            assert rep.failure in (Failure.GRASP_MISSED, Failure.COLLISION)
    finally:
        w.close()


def test_same_seed_same_trial_bit_for_bit(rig):
    ra, rb = Recorder(), Recorder()
    a = rig.run_trial(11, recorder=ra)
    rig.run_trial(12)  # something else in between
    b = rig.run_trial(11, recorder=rb)
    assert a == b
    np.testing.assert_array_equal(np.array(ra.q), np.array(rb.q))
    np.testing.assert_array_equal(np.array(ra.items), np.array(rb.items))


def test_the_pick_follows_the_image_not_the_simulator(rig):
    """Move the target pepper away right after the picture: the arm must go where it was seen."""
    w = rig.world
    items = rig.scene(21)
    moved = {}

    def move_away():
        # the controller took its picture; now slide every pepper 10 cm along y
        for it in w.items:
            if it.placed.spec.target:
                T = w.sim.body_pose(it.body)
                pos = T[:3, 3] + [0.0, 0.10 if T[1, 3] < 0.05 else -0.10, 0.0]
                w.sim.p.resetBasePositionAndOrientation(
                    it.body, pos.tolist(), w.sim.p.getBasePositionAndOrientation(it.body)[1]
                )
                moved[it.body] = pos
        w.after_capture.clear()

    w.reset(items)
    w.after_capture.append(move_away)
    io = rig.io
    io.wait(0.3)
    before = [np.array([it.x, it.y]) for it in items]
    rep = Coordinator(io, rig.vision, rig.layout).run()
    assert moved, "the hook did not run"
    assert rep.target is not None
    # the grasp went to a pepper's position in the image ...
    d_image = min(np.linalg.norm(rep.target.position[:2] - b) for b in before)
    assert d_image < 0.01
    # ... so it closed on nothing (the peppers had moved), and no pepper is in the bin
    assert not rep.success and rep.failure in (Failure.GRASP_MISSED, Failure.COLLISION)
    assert not any(w.in_bin(i) for i in range(len(items)))


def test_controller_code_never_touches_the_world():
    """The controller side gets a RigIO; it must not reach through it to the simulator."""
    for mod in (coordinator, controller, perception):
        src = inspect.getsource(mod)
        for forbidden in (
            "._w",
            "BenchWorld",
            "getBasePositionAndOrientation",
            "item_position",
            "true_T_BC",
            "true_camera",
            "pybullet",
            "sim.p.",
        ):
            assert forbidden not in src, f"{mod.__name__} uses {forbidden}"
    src = inspect.getsource(
        __import__("labkit.sim.bench.calibrate", fromlist=["self_calibrate"]).self_calibrate
    )
    assert "world" not in src and "._w" not in src


#: Eight scenes of the 200-trial experiment (labkit.experiment.runner.trial_seed(0, i), i < 8):
#: every one is picked. The success rate over fresh seeds is a figure, not a test:
#: ``python benchmarks/rig.py --fresh`` prints it beside its goal.
FIXED_SCENES = (
    2968811710,
    3964924996,
    3141116543,
    2613022947,
    1874364848,
    161328693,
    2617721224,
    1369798745,
)


@pytest.mark.slow
def test_a_fixed_set_of_scenes_is_picked(rig):
    results = [rig.run_trial(s) for s in FIXED_SCENES]
    fails = [(r.seed, r.failure, r.detail) for r in results if not r.success]
    assert not fails
    for r in results:
        # Table 1's two columns, in simulated seconds, and within the trial's time
        assert 1.0 < r.move_to_target_s < 5.0 and 1.0 < r.target_to_station_s < 5.0
        assert r.move_to_target_s + r.target_to_station_s < r.sim_time_s
        assert r.position_error_mm < 5.0


def test_a_fault_option_changes_what_the_controller_believes():
    with BenchRig(calibration_poses=8, template_views=2, faults=Faults(calib_mm=30.0)) as bad:
        err = np.linalg.norm(bad.vision.T_BC[:3, 3] - bad.setup_result.T_BC[:3, 3])
        assert abs(err - 0.030) < 1e-9


@pytest.mark.slow
def test_cli_pick_json(tmp_path):
    import json
    import subprocess
    import sys

    rec = tmp_path / "trial.npz"
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "labkit",
            "pick",
            "--seed",
            "3",
            "--json",
            "--record",
            str(rec),
            "--calibration-poses",
            "8",
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)  # one JSON document, whatever PyBullet prints
    assert data["seed"] == 3 and isinstance(data["success"], bool)
    assert data["success"] == (data["failure"] is None)
    if data["success"]:  # Table 1's two columns, in simulated seconds, within the trial's time
        assert 0 < data["move_to_target_s"] and 0 < data["target_to_station_s"]
        assert data["move_to_target_s"] + data["target_to_station_s"] <= data["sim_time_s"]
    from labkit.sim.record import load_recording

    d = load_recording(rec)
    assert d["q"].shape[1] == 6 and d["items"].shape[0] == d["q"].shape[0]


def test_a_set_up_that_fails_closes_its_world(monkeypatch):
    """BenchRig's constructor runs the set-up; when it raises, the world (its PyBullet client and
    temporary directory) is closed, not left for the garbage collector."""
    from labkit.errors import CalibrationError
    from labkit.sim.bench import rig as rig_module

    closed = []
    real_close = rig_module.BenchWorld.close
    monkeypatch.setattr(
        rig_module.BenchWorld, "close", lambda self: (closed.append(self), real_close(self))
    )

    def fail(self):
        raise CalibrationError("the marker was never seen")

    monkeypatch.setattr(rig_module.BenchRig, "setup", fail)
    with pytest.raises(CalibrationError):
        rig_module.BenchRig(calibration_poses=6)
    assert len(closed) == 1
