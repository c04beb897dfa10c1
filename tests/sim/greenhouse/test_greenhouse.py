"""The greenhouse robot: stereo depth, honest cuts, determinism, no ground truth in the loop,
fixed scenes."""

import inspect
import json
import subprocess
import sys

import numpy as np
import pytest

from labkit.errors import ConfigurationError
from labkit.sim.greenhouse import control, vision
from labkit.sim.greenhouse.layout import DEFAULT_GREENHOUSE, R_GC, GreenhouseScene, HangingPepper
from labkit.sim.greenhouse.rig import GreenhouseRecorder, GreenhouseRig, guarded_trials
from labkit.sim.greenhouse.world import GreenhouseIO, GreenhouseWorld
from labkit.sim.produce import CATALOGUE

L = DEFAULT_GREENHOUSE


@pytest.fixture(scope="module")
def rig():
    r = GreenhouseRig()
    yield r
    r.close()


def _one_pepper(world, stem_G, axes):
    spec = CATALOGUE["red_pepper"]
    stem_W = np.asarray(L.gantry_origin) + stem_G
    hp = HangingPepper(spec, tuple(stem_W + [0, 0, 0.015]), 0.03, spec.radius, spec.length)
    world.reset(GreenhouseScene(float(stem_W[0]) + 0.05, (hp,), ()), axes=axes)
    return hp


@pytest.mark.parametrize("depth", [0.17, 0.24, 0.32])
def test_stereo_depth_of_a_pepper_within_the_error_model(rig, depth):
    w, io, vis = rig.world, rig.io, rig.vision
    _one_pepper(w, np.array([depth, 0.01, 0.15]), (0.0, 0.0, 0.09))
    io.wait(0.2)
    [d] = vis.detect(*io.capture_pair())
    c_left = np.asarray(L.left_camera)
    truth_C = R_GC.T @ (w.pepper_position(0) - np.asarray(L.gantry_origin) - io.axes() - c_left)
    # one pixel of disparity error, plus 3 mm of the set-up's residual
    tol = float(vis.pair.depth_error(truth_C[2], 1.0)) + 0.003
    assert abs(d.position[2] - truth_C[2]) < tol


@pytest.mark.parametrize(
    "offset_mm, freed", [(0.0, True), (5.0, True), (16.0, False), (-20.0, False)]
)
def test_a_cut_beside_the_stem_does_not_free_the_pepper(offset_mm, freed):
    w = GreenhouseWorld()
    try:
        io = GreenhouseIO(w)
        hp = _one_pepper(w, np.array([0.25, 0.0, 0.15]), (0.0, 0.0, 0.09))
        io.wait(0.3)
        cut = np.asarray(hp.branch) - [0, 0, 0.015] - np.asarray(L.gantry_origin)
        axes = cut - L.blade_extended + [0, offset_mm / 1000.0, 0]
        from labkit.sim.greenhouse.control import GantryController

        g = GantryController(io, L)
        assert g.move_to(axes).ok and g.stroke_to(L.stroke).ok
        io.cutter(True)
        io.wait(1.5)
        assert (w.peppers[0].stem is None) == freed
        assert w.in_tray(0) == freed
    finally:
        w.close()


def test_same_seed_same_trial_bit_for_bit(rig):
    ra, rb = GreenhouseRecorder(), GreenhouseRecorder()
    a = rig.run_trial(5, recorder=ra)
    rig.run_trial(6)
    b = rig.run_trial(5, recorder=rb)
    assert a == b
    np.testing.assert_array_equal(np.array(ra.axes), np.array(rb.axes))
    np.testing.assert_array_equal(np.array(ra.items), np.array(rb.items))


def test_controller_code_never_touches_the_world():
    for mod in (control, vision):
        src = inspect.getsource(mod)
        for forbidden in (
            "._w",
            "GreenhouseWorld",
            "getBasePositionAndOrientation",
            "pepper_position",
            "body_pose",
            "stem_segment",
            "blade_point",
            "last_cut",
            "camera_poses",
            "pybullet",
            "sim.p.",
        ):
            assert forbidden not in src, f"{mod.__name__} uses {forbidden}"
    # the set-up builds its reference scene, but measures it as a technician would: surveyed
    # positions and the axis readings, not the simulator's pepper pose
    src = inspect.getsource(GreenhouseRig.setup)
    for forbidden in ("pepper_position", "body_pose", "getBasePositionAndOrientation", "sim.p."):
        assert forbidden not in src, f"GreenhouseRig.setup uses {forbidden}"


def test_guarded_trials_a_crash_or_a_hang_costs_one_seed(monkeypatch):
    from labkit.sim.greenhouse import rig as greenhouse_rig

    fake = """
import json, sys, time
print(json.dumps({"ready": True}), flush=True)
for s in map(int, sys.argv[1:]):
    if s == 1:
        sys.exit(3)
    if s == 2:
        time.sleep(60)
    print(json.dumps({"seed": s, "success": True, "failure": None, "detail": ""}), flush=True)
"""
    monkeypatch.setattr(greenhouse_rig, "_TRIALS_SCRIPT", fake)
    monkeypatch.setattr(greenhouse_rig, "SETUP_TIME_LIMIT", 10.0)
    res = guarded_trials([0, 1, 2, 3, 4], limit=1.0)
    assert [r["seed"] for r in res] == [0, 1, 2, 3, 4]
    assert [r["failure"] for r in res] == [None, "crashed", "timeout", None, None]
    assert "code 3" in res[1]["detail"] and "no result in" in res[2]["detail"]
    with pytest.raises(ConfigurationError, match="limit"):
        guarded_trials([0], limit=0)


#: Eight scenes of ``python benchmarks/greenhouse.py --seed 0`` and their outcomes there: seven
#: picks, and a scene that hangs its peppers out of the gantry's reach (on purpose, now and then).
#: The success rate over fresh seeds is a figure, not a test: the benchmark prints it beside its
#: goal (issue 6: >= 85 %).
FIXED_SCENES = {
    1826701615: None,
    1367864807: None,
    1097657232: None,
    579362556: "unreachable",
    661058652: None,
    87989972: None,
    161576974: None,
    35492827: None,
}


@pytest.mark.slow
def test_a_fixed_set_of_scenes_ends_as_it_did(rig):
    results = {s: rig.run_trial(s) for s in FIXED_SCENES}
    assert {s: r.failure for s, r in results.items()} == FIXED_SCENES
    for r in results.values():
        assert r.success == (r.failure is None)
        if r.success:  # Table 1's two columns, in simulated seconds, within the trial's time
            assert 0.5 < r.move_to_target_s and 0.5 < r.target_to_station_s
            assert r.move_to_target_s + r.target_to_station_s < r.sim_time_s
            assert r.position_error_mm < 10.0  # the blade passed this close to the stem


@pytest.mark.slow
def test_cli_pick_greenhouse_json(tmp_path):
    rec = tmp_path / "gh.npz"
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "labkit",
            "pick",
            "--scenario",
            "greenhouse",
            "--seed",
            "1",
            "--json",
            "--record",
            str(rec),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)  # one JSON document, whatever PyBullet prints
    assert data["seed"] == 1 and isinstance(data["success"], bool)
    assert data["success"] == (data["failure"] is None)
    if data["success"]:  # Table 1's two columns, in simulated seconds, within the trial's time
        assert 0 < data["move_to_target_s"] and 0 < data["target_to_station_s"]
        assert data["move_to_target_s"] + data["target_to_station_s"] <= data["sim_time_s"]
    from labkit.sim.greenhouse.rig import load_greenhouse_recording

    d = load_greenhouse_recording(rec)
    assert d["axes"].shape[1] == 3 and d["items"].shape[0] == d["axes"].shape[0]


class _NaNStereo:
    """A stereo vision with a bug: every pepper it reports is at NaN."""

    def __init__(self, vision):
        self.camera = vision.camera

    def detect(self, left, right):
        nan = np.full(3, np.nan)
        return [vision.StereoPepper("red", (0, 0), (0, 0), (0, 0), 8.0, nan, nan, 0.1, 0.05, "")]


class _ClaimsCut(control.GreenhouseCoordinator):
    """Says it cut and collected a pepper, and never moves."""

    def _run(self, rep):
        self._enter(control.GreenhouseState.POWER_ON)


def test_a_nan_from_the_vision_is_an_error_not_unreachable(rig):
    r = rig.run_trial(
        5, coordinator=lambda io, vis, lay: control.GreenhouseCoordinator(io, _NaNStereo(vis), lay)
    )
    assert not r.success and r.failure == "error"
    assert r.detail.startswith("NonFiniteError: the vision reported a red pepper at [nan")
    assert "Traceback" in r.traceback and "_check_detections" in r.traceback


def test_a_claimed_cut_the_tray_does_not_show_is_not_delivered(rig):
    r = rig.run_trial(5, coordinator=_ClaimsCut)
    assert r.states[-1][0] == "done"
    assert not r.success and r.failure == "not_delivered"


@pytest.mark.parametrize("seed", [0, 7])
def test_a_painted_backdrop_gives_the_full_render_bit_for_bit(seed):
    from labkit.sim.greenhouse.layout import sample_scene

    full, painted = GreenhouseWorld(), GreenhouseWorld(paint_backdrop=True)
    try:
        scene = sample_scene(seed, L)
        for axes in ((0.0, 0.0, 0.09), (0.18, -0.1, 0.18)):
            for w in (full, painted):
                w.reset(scene, axes=np.array(axes))
                GreenhouseIO(w).wait(0.1)
            for a, b in zip(full.render_pair(), painted.render_pair(), strict=True):
                np.testing.assert_array_equal(a, b)
        # a view past the backdrop's edge is rendered in full, and the backdrop hidden again
        T_WC = full.camera_poses()[0]
        T_WC[1, 3] = 0.95
        assert not painted._backdrop_fills(T_WC)
        np.testing.assert_array_equal(full._render(T_WC), painted._render(T_WC))
        for a, b in zip(full.render_pair(), painted.render_pair(), strict=True):
            np.testing.assert_array_equal(a, b)
        assert painted.sim.p.getVisualShapeData(painted.backdrop)[0][7][3] == 0.0
    finally:
        full.close()
        painted.close()
