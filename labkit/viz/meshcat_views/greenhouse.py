"""The replay of a recorded greenhouse pick: the plant, peppers, tray and gantry, animated.

Drawn from the recording (:class:`labkit.sim.greenhouse.rig.GreenhouseRecorder`) and the
greenhouse's layout only (:mod:`labkit.sim.greenhouse.layout`, no PyBullet). Positions are in the
greenhouse's world frame W (floor ``z = 0``, x from the gantry towards the plant, z up); the camera
head sits at ``gantry_origin + axes`` and the pruner ``stroke`` metres ahead of its rest point.
"""

from __future__ import annotations

import numpy as np

from labkit._validate import as_float_array, as_poses
from labkit.errors import ConfigurationError, ShapeError
from labkit.kinematics.dh import trans
from labkit.viz._meshcat import g, meshcat
from labkit.viz.geometry import colour_from_rgba, material, meshcat_from_urdf_cylinder
from labkit.viz.meshcat_views.bench import show_produce
from labkit.viz.meshcat_views.camera import show_camera
from labkit.viz.meshcat_views.scene import ANIMATION_FPS, draw_line, fit_view, move_grid, pose_clip

__all__ = ["show_greenhouse_replay", "GREENHOUSE_KEYS"]

#: What a greenhouse recording holds (:func:`labkit.sim.record.recording_keys`).
GREENHOUSE_KEYS = ("t", "axes", "stroke", "items", "meta")
#: The plant's main stem as the world builds it: radius, height (m).
MAIN_STEM = (0.009, 1.3)
#: Drawn sizes (m): the camera head's box, the pruner's bar and jaws, a leaf's thickness; the depth
#: of the drawn camera frusta.
HEAD_SIZE = (0.05, 0.15, 0.06)
BAR_WIDTH = 0.012
JAW_SIZE = (0.024, 0.02, 0.008)
LEAF_THICKNESS = 0.002
FRUSTUM_DEPTH = 0.15
#: Colours: head, pruner, tray, the blade's path.
HEAD_COLOUR, PRUNER_COLOUR, TRAY_COLOUR, BLADE_PATH_COLOUR = 0x26262B, 0x737378, 0x5973A0, 0xD62728


def _cylinder(node, a, b, radius: float, mat) -> None:
    """A cylinder from point ``a`` to ``b`` (world) under ``node``."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = b - a
    n = float(np.linalg.norm(d))
    z = d / max(n, 1e-12)
    x = np.cross([0.0, 1.0, 0.0], z) if abs(z[1]) < 0.9 else np.cross([1.0, 0.0, 0.0], z)
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, np.cross(z, x), z, 0.5 * (a + b)
    node.set_object(g.Cylinder(n, radius), mat)
    node.set_transform(meshcat_from_urdf_cylinder(T))


def _checked(recording) -> tuple:
    if not isinstance(recording, dict):
        from labkit.sim.record import load_recording

        recording = load_recording(recording)
    missing = [k for k in GREENHOUSE_KEYS if k not in recording]
    if missing:
        raise ConfigurationError(
            f"not a greenhouse recording (no {', '.join(map(repr, missing))}); make one with "
            "`labkit pick --scenario greenhouse --record PATH`"
        )
    t = as_float_array(recording["t"], "recording t", ())
    axes = as_float_array(recording["axes"], "recording axes", (3,))
    stroke = as_float_array(recording["stroke"], "recording stroke", ())
    items = recording["items"]
    n = t.shape[0] if t.ndim == 1 else -1
    items = as_poses(items, "recording items") if np.size(items) else np.zeros((max(n, 0), 0, 4, 4))
    meta = recording["meta"]
    if (
        n < 1
        or axes.shape != (n, 3)
        or stroke.shape != (n,)
        or items.ndim != 4
        or items.shape[0] != n
    ):
        raise ShapeError(
            f"recording arrays disagree: t {t.shape}, axes {axes.shape}, stroke {stroke.shape}, "
            f"items {items.shape}; expected (N,), (N, 3), (N,), (N, M, 4, 4)"
        )
    described = len(meta.get("items", [])) if isinstance(meta, dict) else 0
    if not isinstance(meta, dict) or described != items.shape[1]:
        raise ShapeError(
            f"the recording's meta describes {described} peppers but items holds "
            f"{items.shape[1]}; record the trial again"
        )
    return t, axes, stroke, items, meta


def show_greenhouse_replay(recording, vis=None, camera: bool = True, repetitions: int = 1):
    """The replay of a recorded greenhouse pick (``labkit pick --scenario greenhouse --record``).

    The plant (main stem, branches, leaves), the peppers with their peduncles at their recorded
    true poses, the tray, and the gantry's camera head (both cameras' frusta) and pruner moving
    with the recorded axis and stroke readings, as one meshcat animation; the blade point's path
    is drawn as a line.

    Parameters
    ----------
    recording : str, Path or dict
        A ``.npz`` path or :func:`labkit.sim.record.load_recording`'s dict: ``t`` (N,), ``axes``
        (N, 3), ``stroke`` (N,), ``items`` (N, M, 4, 4) (world frame) and ``meta``.
    vis : meshcat.Visualizer, optional
        Default :func:`labkit.viz.meshcat_views.scene.scene`.
    camera : bool
        Draw the two cameras' frusta on the head.

    Returns
    -------
    vis : meshcat.Visualizer
    anim : meshcat.animation.Animation
    """
    from labkit.sim.greenhouse.layout import DEFAULT_GREENHOUSE, PLANT_RGBA, R_GC

    t, axes, stroke, items, meta = _checked(recording)
    if vis is None:
        from labkit.viz.meshcat_views.scene import scene

        vis = scene()
    L = DEFAULT_GREENHOUSE
    g0 = np.asarray(meta.get("gantry_origin", L.gantry_origin), dtype=np.float64)
    blade = np.asarray(meta.get("blade_rest", L.blade_rest), dtype=np.float64)
    cams = [
        np.asarray(meta.get("left_camera", L.left_camera), dtype=np.float64),
        np.asarray(meta.get("right_camera", L.right_camera), dtype=np.float64),
    ]
    plant = material(colour_from_rgba(PLANT_RGBA)[0])
    root = vis["greenhouse"]
    root.delete()
    move_grid(vis, 0.0)
    # -- the plant and the tray (static) ---------------------------------------------------------
    plant_x = meta.get("plant_x")
    plant_x = 0.42 if plant_x is None else float(plant_x)
    r_stem, h_stem = MAIN_STEM
    _cylinder(root["plant/main_stem"], [plant_x, 0, 0], [plant_x, 0, h_stem], r_stem, plant)
    for k, it in enumerate(meta["items"]):
        if "branch" in it:
            bx, by, bz = (float(v) for v in it["branch"])
            _cylinder(root[f"plant/branch{k}"], [plant_x, 0, bz + 0.03], [bx, by, bz], 0.005, plant)
    for k, lf in enumerate(meta.get("leaves", [])):
        c, yaw, pitch = np.asarray(lf["centre"], float), lf.get("yaw", 0.0), lf.get("pitch", 0.0)
        # the disc's normal: x tilted by yaw about z, then by pitch about y
        nrm = np.array([np.cos(yaw) * np.cos(pitch), np.sin(yaw) * np.cos(pitch), -np.sin(pitch)])
        h = 0.5 * LEAF_THICKNESS * nrm
        _cylinder(root[f"plant/leaf{k}"], c - h, c + h, float(lf["radius"]), plant)
    if "tray_bounds" in meta:
        x0, x1, y0, y1 = (float(v) for v in meta["tray_bounds"])
        z = float(meta.get("tray_floor_z", 0.4))
        root["tray"].set_object(g.Box([x1 - x0, y1 - y0, 0.01]), material(TRAY_COLOUR))
        root["tray"].set_transform(trans(0.5 * (x0 + x1), 0.5 * (y0 + y1), z - 0.005))
    # -- the peppers and their peduncles (moving) ------------------------------------------------
    produce = (
        show_produce(vis, meta["items"], items[0], path="greenhouse/peppers")
        if len(meta["items"])
        else []
    )
    for node, it in zip(produce, meta["items"]):
        if "peduncle" in it and "half_height" in it:
            top = float(it["half_height"])
            _cylinder(
                node["peduncle"], [0, 0, top], [0, 0, top + float(it["peduncle"])], 0.004, plant
            )
    # -- the gantry: the camera head and the pruner (moving) -------------------------------------
    head = root["gantry/head"]
    head["body"].set_object(g.Box(list(HEAD_SIZE)), material(HEAD_COLOUR))
    head["body"].set_transform(trans(-0.5 * HEAD_SIZE[0] - 0.005, 0, 0))
    if camera:
        cam = L.datasheet_camera()
        for name, c in zip(("camera_left", "camera_right"), cams):
            T_HC = np.eye(4)
            T_HC[:3, :3], T_HC[:3, 3] = R_GC, c
            show_camera(
                vis,
                cam.K,
                T_HC,
                cam.width,
                cam.height,
                path=f"greenhouse/gantry/head/{name}",
                depth=FRUSTUM_DEPTH,
            )
    pruner = head["pruner"]
    bar = blade[0] - JAW_SIZE[0]
    pruner["bar"].set_object(g.Box([bar, BAR_WIDTH, 0.008]), material(PRUNER_COLOUR))
    pruner["bar"].set_transform(trans(0.5 * bar, 0, 0))
    pruner["jaws"].set_object(g.Box(list(JAW_SIZE)), material(PRUNER_COLOUR))
    pruner["jaws"].set_transform(trans(blade[0] - 0.5 * JAW_SIZE[0], 0, 0))
    n = len(t)
    T_head = np.tile(np.eye(4), (n, 1, 1))
    T_head[:, :3, 3] = g0 + axes
    T_pruner = np.tile(np.eye(4), (n, 1, 1))
    T_pruner[:, 0, 3] = stroke
    T_pruner[:, 2, 3] = blade[2]
    head.set_transform(T_head[0])
    pruner.set_transform(T_pruner[0])
    blade_W = g0 + axes + blade + np.column_stack([stroke, np.zeros((n, 2))])
    draw_line(root["blade_path"], blade_W, colour=BLADE_PATH_COLOUR)
    # -- the animation ---------------------------------------------------------------------------
    frames = np.round((t - t[0]) * ANIMATION_FPS)
    keep = np.append(frames[1:] != frames[:-1], True)  # one sample per animation frame
    anim = meshcat.animation.Animation(default_framerate=ANIMATION_FPS)
    anim.clips[head.path] = pose_clip(T_head[keep], frames[keep])
    anim.clips[pruner.path] = pose_clip(T_pruner[keep], frames[keep])
    for k, pnode in enumerate(produce):
        anim.clips[pnode.path] = pose_clip(items[keep, k], frames[keep])
    pts = np.vstack([blade_W, items[0, :, :3, 3].reshape(-1, 3), [[plant_x, 0.0, g0[2]]]])
    fit_view(vis, pts, direction=(-1.0, -0.8, 0.5))
    vis.set_animation(anim, play=True, repetitions=int(repetitions))
    return vis, anim
