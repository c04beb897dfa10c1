"""A recorded greenhouse pick replays in meshcat (``labkit view --replay``), exported without a
browser; a recording missing a greenhouse key is refused in one line naming it."""

from __future__ import annotations

import json

import numpy as np
import pytest

from labkit.cli import main
from labkit.sim.greenhouse.rig import GreenhouseRecorder, GreenhouseRig
from labkit.sim.record import load_recording, recording_keys
from labkit.viz import export_html, scene_paths, static_visualizer
from labkit.viz.meshcat_views.greenhouse import show_greenhouse_replay
from tests.viz.test_static import commands_in

pytestmark = pytest.mark.sim

#: The seed of the recorded trial (a pick that cuts and collects, 2 peppers).
SEED = 2


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    path = tmp_path_factory.mktemp("gh") / "gh.npz"
    with GreenhouseRig() as rig:
        rec = GreenhouseRecorder()
        result = rig.run_trial(SEED, recorder=rec)
        rec.save(path, result)
    return path


def test_recording_says_it_is_a_greenhouse_one(recording):
    rec = load_recording(recording)
    assert rec["scenario"] == "greenhouse"
    assert set(recording_keys("greenhouse")) <= set(rec)
    n, m = len(rec["t"]), len(rec["meta"]["items"])
    assert rec["axes"].shape == (n, 3) and rec["stroke"].shape == (n,)
    assert rec["items"].shape == (n, m, 4, 4) and m >= 1
    assert all("peduncle" in it and "half_height" in it for it in rec["meta"]["items"])


def test_replay_animates_the_gantry_the_pruner_and_the_peppers(recording, tmp_path):
    rec = load_recording(recording)
    vis, anim = show_greenhouse_replay(rec, static_visualizer())
    paths = scene_paths(vis)
    assert "/meshcat/greenhouse/plant/main_stem" in paths
    assert "/meshcat/greenhouse/gantry/head/camera_left/frustum" in paths
    assert "/meshcat/greenhouse/peppers/0_" + rec["meta"]["items"][0]["name"] + "/peduncle" in paths
    head = anim.clips[vis["greenhouse"]["gantry"]["head"].path].tracks["position"]
    g0 = np.asarray(rec["meta"]["gantry_origin"])
    assert np.allclose(head.values[-1], g0 + rec["axes"][-1])
    # the head goes out to the pepper and back home: its path spans the recorded axes' range
    assert np.allclose(np.max(head.values, axis=0), g0 + rec["axes"].max(axis=0), atol=1e-3)
    assert np.allclose(np.min(head.values, axis=0), g0 + rec["axes"].min(axis=0), atol=1e-3)
    assert np.ptp(rec["axes"], axis=0).max() > 0.02
    pruner = anim.clips[vis["greenhouse"]["gantry"]["head"]["pruner"].path].tracks["position"]
    # the stroke goes out to cut and comes back
    assert np.max(np.asarray(pruner.values)[:, 0]) > 0.5 * 0.08
    assert np.isclose(np.asarray(pruner.values)[:, 0].max(), rec["stroke"].max(), atol=1e-6)
    pep = anim.clips[vis["greenhouse"]["peppers"]["0_" + rec["meta"]["items"][0]["name"]].path]
    assert np.allclose(pep.tracks["position"].values[-1], rec["items"][-1, 0, :3, 3])
    html = export_html(vis, tmp_path / "gh.html").read_text()
    (cmd,) = [c for c in commands_in(html) if c["type"] == "set_animation"]
    clip_paths = {a["path"] for a in cmd["animations"]}
    assert "/meshcat/greenhouse/gantry/head" in clip_paths
    assert "/meshcat/greenhouse/gantry/head/pruner" in clip_paths


def test_view_replay_exports_a_greenhouse_recording(recording, tmp_path, capsys):
    out = tmp_path / "gh.html"
    assert main(["view", "--replay", str(recording), "--export", str(out)]) == 0
    assert "the recorded greenhouse pick" in capsys.readouterr().out
    cmds = commands_in(out.read_text())
    assert any(c["type"] == "set_animation" for c in cmds)


def test_view_refuses_a_greenhouse_recording_missing_a_key(recording, tmp_path, capsys):
    with np.load(recording) as z:
        arrays = {k: z[k] for k in z.files if k != "stroke"}
    path = tmp_path / "no_stroke.npz"
    np.savez_compressed(path, **arrays)
    assert main(["view", "--replay", str(path), "--export", str(tmp_path / "x.html")]) == 2
    err = capsys.readouterr().err
    assert err == (
        f"labkit view: error: not a labkit greenhouse recording: {path} has no 'stroke'; "
        "make one with `labkit pick --record PATH`\n"
    )
    assert not (tmp_path / "x.html").exists()


def test_replay_view_refuses_a_dict_missing_a_key(recording):
    from labkit.errors import ConfigurationError

    rec = load_recording(recording)
    del rec["axes"]
    with pytest.raises(ConfigurationError, match="'axes'"):
        show_greenhouse_replay(rec, static_visualizer())
    assert json.dumps(rec["meta"])  # the scene stays plain JSON
