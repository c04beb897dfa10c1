"""The replay of a recorded pick: the bench, the camera, the produce and the arm, animated."""

from __future__ import annotations

import numpy as np

from labkit._validate import as_float_array, as_joints, as_poses
from labkit.errors import ConfigurationError, ShapeError
from labkit.viz._meshcat import meshcat
from labkit.viz.meshcat_views.arm import animate_arm, frame_poses, show_arm
from labkit.viz.meshcat_views.bench import show_bench, show_produce
from labkit.viz.meshcat_views.camera import depth_to_plane, show_camera
from labkit.viz.meshcat_views.scene import ANIMATION_FPS, arm_or_default, draw_line, pose_clip

__all__ = ["replay"]


def replay(vis, recording, arm=None, camera: bool = True, repetitions: int = 1):
    """The replay of a recorded pick (``labkit pick --record PATH``): bench, camera, produce and
    arm, animated.

    Parameters
    ----------
    vis : meshcat.Visualizer
    recording : str, Path or dict
        A ``.npz`` path or :func:`labkit.sim.record.load_recording`'s dict: ``t`` (N,), ``q``
        (N, 6), ``fingers`` (N, 2), ``items`` (N, M, 4, 4) and ``meta``.
    camera : bool
        Draw the true camera's frustum (datasheet intrinsics) down to the table.

    Returns
    -------
    meshcat.animation.Animation
    """
    arm = arm_or_default(arm)
    if not isinstance(recording, dict):
        from labkit.sim.record import load_recording

        recording = load_recording(recording)
    try:
        t, q, fingers, items, meta = (recording[k] for k in ("t", "q", "fingers", "items", "meta"))
    except KeyError as exc:
        raise ConfigurationError(
            f"not a recording (missing {exc}); make one with `labkit pick --record PATH`"
        ) from None
    t = as_float_array(t, "recording t", ())
    q = as_joints(q, name="recording q")
    fingers = as_float_array(fingers, "recording fingers", (2,))
    items = as_poses(items, "recording items") if np.size(items) else np.zeros((len(t), 0, 4, 4))
    n = t.shape[0]
    if (
        n < 1
        or t.ndim != 1
        or q.shape != (n, 6)
        or fingers.shape != (n, 2)
        or items.shape[:1] != (n,)
    ):
        raise ShapeError(
            f"recording arrays disagree: t {t.shape}, q {q.shape}, fingers {fingers.shape}, "
            f"items {items.shape}; expected (N,), (N, 6), (N, 2), (N, M, 4, 4)"
        )
    layout = meta.get("layout", {})
    show_bench(vis, layout)
    if camera and "T_BC_true" in meta:
        from labkit.sim.bench.layout import DEFAULT_LAYOUT

        cam = DEFAULT_LAYOUT.datasheet_camera()
        T_BC = np.asarray(meta["T_BC_true"], dtype=np.float64)
        show_camera(
            vis,
            cam.K,
            T_BC,
            cam.width,
            cam.height,
            depth=depth_to_plane(T_BC, float(layout.get("table_z", -0.3))),
        )
    produce = show_produce(vis, meta.get("items", []), items[0]) if items.shape[1] else []
    node = show_arm(vis, q[0], arm, fingers=fingers[0])
    frames = np.round((t - t[0]) * ANIMATION_FPS)
    keep = np.append(frames[1:] != frames[:-1], True)  # one sample per animation frame
    anim = meshcat.animation.Animation(default_framerate=ANIMATION_FPS)
    animate_arm(anim, node, q[keep], fingers[keep], frames[keep], arm)
    for k, pnode in enumerate(produce):
        anim.clips[pnode.path] = pose_clip(items[keep, k], frames[keep])
    draw_line(vis["arm_path"], frame_poses(q, arm)[:, 7, :3, 3])
    vis.set_animation(anim, play=True, repetitions=int(repetitions))
    return anim
