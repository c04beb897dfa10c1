"""The views: IK ghosts, trajectories, cameras, bench, produce and replays (into static scenes)."""

from __future__ import annotations

import numpy as np
import pytest

from labkit.errors import ConfigurationError, NotARotationError, ShapeError
from labkit.kinematics import SEED_ARM, trapezoidal
from labkit.kinematics.rotations import quat_xyzw_from_matrix
from labkit.viz import (
    animate_trajectory,
    frame_poses,
    live_possible,
    replay,
    scene,
    scene_paths,
    show_arm,
    show_bench,
    show_camera,
    show_ik_branches,
    static_visualizer,
)
from labkit.viz.cli import DEFAULT_IK_Q
from tests.viz.test_static import commands_in, transform_of


def test_frame_poses_chain_the_dh_table_for_a_batch():
    rng = np.random.default_rng(3)
    q = rng.uniform(SEED_ARM.q_min, SEED_ARM.q_max, (5, 6))
    T = frame_poses(q)
    assert T.shape == (5, 8, 4, 4)
    assert np.allclose(T[:, 6], SEED_ARM.fk(q)) and np.allclose(T[:, 7], SEED_ARM.fk_tool(q))
    assert np.allclose(T[:, 0], np.eye(4))


def test_every_ik_ghost_reaches_the_target():
    T_06 = SEED_ARM.fk(np.array(DEFAULT_IK_Q))
    vis = static_visualizer()
    sol = show_ik_branches(vis, T_06)
    assert sol.valid.all() and sol.within_limits.all()  # the CLI's example shows all 8
    cmds = commands_in(vis.static_html())
    ghosts = sorted(
        {c["path"].split("/")[3] for c in cmds if c["path"].startswith("/meshcat/ik/b")}
    )
    assert len(ghosts) == 8 and ghosts[0] == "b0_front_elbowp_noflip"
    for name in ghosts:
        assert np.allclose(transform_of(cmds, f"/meshcat/ik/{name}/frame6"), T_06, atol=1e-6)
    labels = [c for c in cmds if c["type"] == "set_object" and c["path"].endswith("/label")]
    assert len(labels) == 8
    assert {t["text"] for c in labels for t in c["object"]["textures"]} == set(sol.labels)
    # distinct branches differ (the ghosts are not eight copies of one arm)
    elbows = [transform_of(cmds, f"/meshcat/ik/{n}/frame3")[:3, 3] for n in ghosts]
    assert (
        len({tuple(np.round(e, 4)) for e in elbows}) == 4
    )  # shoulder x elbow; the wrist pair shares one


def _view_camera(cmds) -> tuple[np.ndarray, np.ndarray]:
    """The view camera's eye and target (base frame) from a scene's commands: meshcat's camera
    sits under /Cameras/default (at the target) in a y-up frame, where base (x, y, z) is
    (x, z, -y)."""
    target = transform_of(cmds, "/Cameras/default")[:3, 3]
    *_, p = [  # the page applies them in order: the last one counts
        c["value"]
        for c in cmds
        if c["type"] == "set_property"
        and c["path"] == "/Cameras/default/rotated/<object>"
        and c["property"] == "position"
    ]
    return target + np.array([p[0], -p[2], p[1]]), target


def _ik_views(n_random: int = 12, seed: int = 5):
    """The CLI's example pose and random reachable ones, each with every branch within reach."""
    rng_q = SEED_ARM.random_joints(200, seed=seed)
    sol = SEED_ARM.ik(SEED_ARM.fk(rng_q))
    full = rng_q[sol.valid.sum(axis=-1) == 8][:n_random]
    return [np.array(DEFAULT_IK_Q), *full]


#: The notebook's picture of a view: JupyterLab's output width and display()'s height (px).
PICTURE = (900, 480)
#: Least distance (px) between two labels' text in that picture.
MIN_LABEL_GAP_PX = 4.0


def _pixels(points, eye, target, picture=PICTURE) -> np.ndarray:
    """Pixel coordinates (N, 2; x right, y down) of base-frame ``points`` in meshcat's view camera
    (three.js PerspectiveCamera, vertical field of view VIEW_FOV_DEG, up = base z), by a look-at
    matrix and a perspective divide."""
    from labkit.viz.meshcat_views.scene import VIEW_FOV_DEG

    z = np.subtract(eye, target) / np.linalg.norm(np.subtract(eye, target))  # camera looks down -z
    x = np.cross([0.0, 0.0, 1.0], z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.stack([x, y, z])  # rows: the camera's axes in the base frame
    pc = (np.asarray(points) - eye) @ R.T
    assert (pc[:, 2] < 0).all(), "a point is behind the camera"
    f = picture[1] / 2 / np.tan(np.radians(VIEW_FOV_DEG) / 2)  # px per unit of x / depth
    return np.stack(
        [picture[0] / 2 + f * pc[:, 0] / -pc[:, 2], picture[1] / 2 - f * pc[:, 1] / -pc[:, 2]], 1
    )


@pytest.mark.parametrize("k", range(13))
def test_ghost_labels_do_not_overlap_in_the_view_and_sit_above_their_elbows(k):
    from labkit.viz.meshcat_views.labels import LABEL_SIZE, TEXT_ABOVE, TEXT_BELOW
    from labkit.viz.meshcat_views.scene import VIEW_FOV_DEG

    q = _ik_views()[k]
    vis = static_visualizer()
    show_ik_branches(vis, SEED_ARM.fk(q), frame=True)
    cmds = commands_in(vis.static_html())
    ghosts = sorted(
        {c["path"].split("/")[3] for c in cmds if c["path"].startswith("/meshcat/ik/b")}
    )
    assert len(ghosts) == 8
    at = np.array([transform_of(cmds, f"/meshcat/ik/{n}/label")[:3, 3] for n in ghosts])
    elbows = np.array([transform_of(cmds, f"/meshcat/ik/{n}/frame3")[:3, 3] for n in ghosts])
    # straight above its own elbow, the text clear of it
    np.testing.assert_allclose(at[:, :2], elbows[:, :2], atol=1e-12)
    assert (at[:, 2] - TEXT_BELOW * LABEL_SIZE > elbows[:, 2]).all()
    # each label's text (the sprite's width, its band of text in height) as pixels of the view
    eye, target = _view_camera(cmds)
    centre = _pixels(at, eye, target)
    depth = (at - eye) @ ((target - eye) / np.linalg.norm(target - eye))
    px_per_m = PICTURE[1] / 2 / np.tan(np.radians(VIEW_FOV_DEG) / 2) / depth
    left, right = centre[:, 0] - LABEL_SIZE / 2 * px_per_m, centre[:, 0] + LABEL_SIZE / 2 * px_per_m
    top, bottom = (
        centre[:, 1] - TEXT_ABOVE * LABEL_SIZE * px_per_m,
        centre[:, 1] + (TEXT_BELOW * LABEL_SIZE * px_per_m),
    )
    # apart: every two boxes at least MIN_LABEL_GAP_PX apart, across or up
    across = np.maximum(left[:, None] - right[None, :], left[None, :] - right[:, None])
    up = np.maximum(top[:, None] - bottom[None, :], top[None, :] - bottom[:, None])
    gap = np.maximum(across, up) + 1e9 * np.eye(8)
    i, j = np.unravel_index(np.argmin(gap), gap.shape)
    assert gap.min() >= MIN_LABEL_GAP_PX, f"{ghosts[i]} and {ghosts[j]}: {gap.min():.1f} px"
    # in view: inside the picture
    assert left.min() > 0 and right.max() < PICTURE[0] and top.min() > 0
    assert bottom.max() < PICTURE[1]


def test_only_within_limits_drops_branches_outside_the_limits():
    q = np.array([0.3, 0.6, 1.9, 0.4, -0.7, 1.1])
    sol = SEED_ARM.ik(SEED_ARM.fk(q))
    vis = static_visualizer()
    show_ik_branches(vis, SEED_ARM.fk(q), labels=False, only_within_limits=True)
    ghosts = {p.split("/")[3] for p in scene_paths(vis) if p.startswith("/meshcat/ik/b")}
    assert len(ghosts) == int(sol.within_limits.sum())


def test_trajectory_animation_starts_and_ends_where_the_move_does():
    q0, q1 = np.zeros(6), np.array([1.0, 0.5, 1.0, 0.0, 0.8, 0.0])
    traj = trapezoidal(q0, q1)
    vis = static_visualizer()
    anim = animate_trajectory(vis, traj)
    clip = anim.clips[vis["arm"]["frame7"].path]
    pos, quat = clip.tracks["position"], clip.tracks["quaternion"]
    assert pos.frames[0] == 0 and pos.frames[-1] == round(traj.duration * 30)
    assert np.allclose(pos.values[0], SEED_ARM.fk_tool(q0)[:3, 3]) and np.allclose(
        pos.values[-1], SEED_ARM.fk_tool(q1)[:3, 3]
    )
    assert np.allclose(quat.values[-1], quat_xyzw_from_matrix(SEED_ARM.fk_tool(q1)[:3, :3]))
    cmds = commands_in(vis.static_html())
    (set_anim,) = [c for c in cmds if c["type"] == "set_animation"]
    assert {a["path"] for a in set_anim["animations"]} >= {
        f"/meshcat/arm/frame{i}" for i in range(8)
    }
    assert "/meshcat/arm_path" in scene_paths(vis)


def test_trajectory_input_is_checked():
    with pytest.raises(ConfigurationError, match="trapezoidal"):
        animate_trajectory(static_visualizer(), np.zeros((5, 6)))


def test_an_animation_too_long_is_refused_before_it_is_resampled():
    """Two samples a million seconds apart would resample to 3e7 frames."""
    from types import SimpleNamespace

    from labkit.viz.meshcat_views.scene import MAX_ANIMATION_FRAMES

    long = SimpleNamespace(t=np.array([0.0, 1e6]), q=np.zeros((2, 6)))
    with pytest.raises(
        ConfigurationError,
        match=f"3e\\+07 frames, more than MAX_ANIMATION_FRAMES = {MAX_ANIMATION_FRAMES}",
    ):
        animate_trajectory(static_visualizer(), long)
    short = SimpleNamespace(t=np.array([0.0, 2.0]), q=np.zeros((2, 6)))
    anim = animate_trajectory(static_visualizer(), short)
    assert max(len(c.tracks["position"].frames) for c in anim.clips.values()) == 61


def test_camera_frustum_corners_back_project_the_image_corners():
    K = np.array([[400.0, 0.0, 300.0], [0.0, 400.0, 200.0], [0.0, 0.0, 1.0]])
    T_BC = np.eye(4)
    T_BC[:3, 3] = (0.4, 0.0, 0.6)
    vis = static_visualizer()
    corners = show_camera(vis, K, T_BC, 640, 480, depth=0.8)
    # pixel (-0.5, -0.5) at 0.8 m: x = 0.8 * (-0.5 - 300) / 400
    assert np.allclose(corners[0], [0.8 * -300.5 / 400, 0.8 * -200.5 / 400, 0.8])
    assert np.allclose(corners[2], [0.8 * 339.5 / 400, 0.8 * 279.5 / 400, 0.8])
    assert np.allclose(transform_of(commands_in(vis.static_html()), "/meshcat/camera"), T_BC)


def test_camera_can_show_its_image():
    K = np.array([[50.0, 0.0, 15.5], [0.0, 50.0, 11.5], [0.0, 0.0, 1.0]])
    img = np.zeros((24, 32, 3), np.uint8)
    img[:4] = 255
    vis = static_visualizer()
    show_camera(vis, K, np.eye(4), 32, 24, image=img)
    assert "data:image/png;base64," in str(commands_in(vis.static_html()))
    with pytest.raises(ShapeError, match=r"\(24, 32"):
        show_camera(vis, K, np.eye(4), 32, 24, image=img[:10])


def test_camera_input_is_checked():
    K = np.eye(3)
    with pytest.raises(NotARotationError):
        show_camera(static_visualizer(), K, np.diag([1.0, 1.0, -1.0, 1.0]), 10, 10)
    with pytest.raises(ConfigurationError, match="depth"):
        show_camera(static_visualizer(), K, np.eye(4), 10, 10, depth=0.0)


def test_bench_from_a_layout_and_from_a_recordings_dict():
    from labkit.sim.bench.layout import DEFAULT_LAYOUT

    vis = static_visualizer()
    show_bench(vis, DEFAULT_LAYOUT)
    cmds = commands_in(vis.static_html())
    top = transform_of(cmds, "/meshcat/bench/table")[2, 3] + 0.02
    assert np.isclose(top, DEFAULT_LAYOUT.table_z)
    floor = transform_of(cmds, "/meshcat/bench/bin/floor")[:2, 3]
    assert np.allclose(floor, DEFAULT_LAYOUT.bin_centre)
    assert "/meshcat/bench/pick_area" in scene_paths(vis)
    with pytest.raises(ConfigurationError, match="bin_half"):
        show_bench(vis, dict(table_z=-0.3))


def _recording(n=40, m=2):
    t = np.arange(n) / 30.0 + 1.25  # recordings start when the recorder is attached, not at 0
    q = np.linspace([0.0, 1.75, 1.9, 0.0, 1.1, 0.0], [0.3, 0.7, 1.5, 0.1, 0.9, 0.2], n)
    fingers = np.linspace([0.045, 0.045], [0.02, 0.02], n)
    items = np.broadcast_to(np.eye(4), (n, m, 4, 4)).copy()
    items[:, :, 0, 3] = np.linspace(0.3, 0.1, n)[:, None]
    items[:, -1, 1, 3] = 0.1
    meta = {
        "items": [
            dict(
                name="red_pepper",
                radius=0.03,
                length=0.06,
                shape="capsule",
                rgba=[0.8, 0.1, 0.1, 1.0],
            ),
            dict(
                name="orange", radius=0.035, length=0.0, shape="sphere", rgba=[1.0, 0.5, 0.0, 1.0]
            ),
        ],
        # looking straight down (camera z along -z of frame 0) from 0.65 m above frame 0
        "T_BC_true": [
            [1.0, 0.0, 0.0, 0.3],
            [0.0, -1.0, 0.0, 0.1],
            [0.0, 0.0, -1.0, 0.65],
            [0.0, 0.0, 0.0, 1.0],
        ],
        "layout": dict(table_z=-0.3, bin_centre=[0.06, 0.4], bin_half=0.1, bin_wall=0.07),
    }
    return dict(t=t, q=q, fingers=fingers, items=items, meta=meta)


def test_replay_animates_arm_fingers_and_produce():
    rec = _recording()
    vis = static_visualizer()
    anim = replay(vis, rec)
    paths = scene_paths(vis)
    assert (
        "/meshcat/produce/0_red_pepper/cap1" in paths and "/meshcat/produce/1_orange/body" in paths
    )
    assert "/meshcat/camera/frustum" in paths and "/meshcat/bench/table" in paths
    item = anim.clips[vis["produce"]["0_red_pepper"].path].tracks["position"]
    assert item.frames[0] == 0 and item.frames[-1] == 39
    assert np.allclose(item.values[-1], rec["items"][-1, 0, :3, 3])
    tool = anim.clips[vis["arm"]["frame7"].path].tracks["position"]
    assert np.allclose(tool.values[-1], SEED_ARM.fk_tool(rec["q"][-1])[:3, 3])
    left = anim.clips[vis["arm"]["finger_left"].path].tracks["position"]
    right = anim.clips[vis["arm"]["finger_right"].path].tracks["position"]
    gap = np.linalg.norm(np.subtract(left.values, right.values), axis=1)
    from labkit.sim.bench.gripper import FINGER_HALF

    # the finger boxes' centres: the inner faces s_left + s_right apart, plus two half thicknesses
    assert np.allclose(gap, rec["fingers"].sum(axis=1) + 2 * FINGER_HALF[1])
    # the camera's image plane reaches down to the table: 0.65 m above frame 0, table at -0.3
    cmds = commands_in(vis.static_html())
    T_BC = transform_of(cmds, "/meshcat/camera")
    assert np.allclose(T_BC, rec["meta"]["T_BC_true"])
    (frustum,) = [
        c["object"]
        for c in cmds
        if c["type"] == "set_object" and c["path"] == "/meshcat/camera/frustum"
    ]
    segments = np.frombuffer(
        frustum["geometries"][0]["data"]["attributes"]["position"]["array"].data, np.float32
    )
    corners_C = segments.reshape(-1, 3)[
        1:8:2
    ]  # the rays from the camera centre end at the image corners
    corners_B = corners_C @ T_BC[:3, :3].T + T_BC[:3, 3]
    assert np.allclose(corners_B[:, 2], rec["meta"]["layout"]["table_z"], atol=1e-6)


def test_replay_rejects_what_is_not_a_recording(tmp_path):
    with pytest.raises(ConfigurationError, match="labkit pick --record"):
        replay(static_visualizer(), {"t": np.zeros(3)})
    rec = _recording()
    rec["q"] = rec["q"][:-1]
    with pytest.raises(ShapeError, match="disagree"):
        replay(static_visualizer(), rec)


def test_replay_reads_a_saved_npz(tmp_path):
    import json

    rec = _recording(n=5, m=1)
    rec["meta"]["items"] = rec["meta"]["items"][:1]
    path = tmp_path / "trial.npz"
    np.savez_compressed(
        path,
        t=rec["t"],
        q=rec["q"],
        fingers=rec["fingers"],
        items=rec["items"],
        meta=json.dumps(rec["meta"]),
    )
    vis = static_visualizer()
    replay(vis, path)
    assert "/meshcat/produce/0_red_pepper/body" in scene_paths(vis)


def test_show_arm_checks_its_input():
    with pytest.raises(ShapeError, match="one configuration"):
        show_arm(static_visualizer(), np.zeros((2, 6)))


def test_scene_choice_follows_labkit_viewer(monkeypatch):
    monkeypatch.setenv("LABKIT_VIEWER", "static")
    assert live_possible() is False and type(scene().window).__name__ == "StaticWindow"
    monkeypatch.setenv("LABKIT_VIEWER", "live")
    assert live_possible() is True
    monkeypatch.setenv("LABKIT_VIEWER", "sometimes")
    with pytest.raises(ConfigurationError, match="LABKIT_VIEWER"):
        live_possible()
    monkeypatch.delenv("LABKIT_VIEWER")
    assert live_possible() is False


def test_a_notebook_kernel_draws_static_scenes_unless_asked(monkeypatch):
    """In a Jupyter kernel on a laptop (no CI, no hub, not under pytest) the default is still the
    static scene: a browser that reaches only the Jupyter server must see every view."""
    import sys
    import types

    for var in ("LABKIT_VIEWER", "CI", "PYTEST_CURRENT_TEST", "JUPYTERHUB_API_URL"):
        monkeypatch.delenv(var, raising=False)
    kernel_shell = types.SimpleNamespace(kernel=object())
    monkeypatch.setitem(
        sys.modules, "IPython", types.SimpleNamespace(get_ipython=lambda: kernel_shell)
    )
    assert live_possible() is False and type(scene().window).__name__ == "StaticWindow"
    monkeypatch.setenv("LABKIT_VIEWER", "live")
    assert live_possible() is True


def test_display_inlines_a_static_scene_as_an_iframe():
    from labkit.viz import display

    vis = static_visualizer()
    show_arm(vis, np.zeros(6), frames=False)
    html = display(vis, height=300).data
    assert html.count("<iframe srcdoc=") == 1 and "height: 300px" in html
    srcdoc = html.split('srcdoc="', 1)[1].split('" title=', 1)[0]
    assert '"' not in srcdoc and "MeshCat.Viewer" in srcdoc
    # the attribute's text unescaped is the whole page, with the scene's commands
    import html as html_lib

    page = html_lib.unescape(srcdoc)
    assert page == vis.static_html()
    assert "/meshcat/arm/frame3/link3_0" in {c["path"] for c in commands_in(page)}


def test_two_views_of_one_scene_keep_what_each_showed():
    """A view is a copy of the scene when it was shown: drawing on afterwards changes only the
    next view (the old live viewer showed the last scene in both)."""
    from labkit.viz import display

    vis = static_visualizer()
    show_arm(vis, np.zeros(6), frames=False)
    first = display(vis).data
    show_ik_branches(vis, SEED_ARM.fk(np.array(DEFAULT_IK_Q)), labels=False)
    second = display(vis).data
    paths = [
        {c["path"] for c in commands_in(__import__("html").unescape(h))} for h in (first, second)
    ]
    assert not any(p.startswith("/meshcat/ik/") for p in paths[0])
    assert any(p.startswith("/meshcat/ik/b7") for p in paths[1])


def test_fit_view_rejects_points_it_cannot_frame():
    from labkit.errors import NonFiniteError
    from labkit.viz.meshcat_views import fit_view

    with pytest.raises(NonFiniteError, match="points contains NaN"):
        fit_view(static_visualizer(), [[0.0, 0.0, 0.0], [0.1, np.nan, 0.0]])
    with pytest.raises(ShapeError, match="at least one point"):
        fit_view(static_visualizer(), np.zeros((0, 3)))
    with pytest.raises(ConfigurationError, match="margin"):
        fit_view(static_visualizer(), [[0.0, 0.0, 0.0]], margin=0.0)
