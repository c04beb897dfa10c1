r"""meshcat 3D views: the arm, its 8 IK branches, trajectories, cameras, the bench and recorded picks.

Every view draws into a meshcat :class:`~meshcat.Visualizer` ``vis``: the kernel's live viewer
(:func:`labkit.viz.viewer`) or a self-contained static scene (:func:`labkit.viz.static_visualizer`),
chosen by :func:`scene`. :func:`display` shows either in a notebook and
:func:`labkit.viz.export_html` writes either as an HTML file that works offline.

All positions are in the robot's base frame 0 (paper eq. 3), metres; the arm is posed with
:math:`{}^0T_i` of each DH frame (:func:`frame_poses`), so what you see is ``SEED_ARM.fk``.
A scene holds one animation (meshcat's limit): :func:`animate_trajectory` and :func:`replay`
each set it.

Examples
--------
>>> import numpy as np
>>> from labkit.viz import static_visualizer, show_arm, scene_paths
>>> vis = static_visualizer()
>>> arm = show_arm(vis, [0.0, 0.6, 1.6, 0.0, 0.9, 0.0])
>>> "/meshcat/arm/frame3/link3_0" in scene_paths(vis)
True
"""

from __future__ import annotations

import os
import sys

import numpy as np

from labkit._validate import as_float_array, as_joints, as_poses
from labkit.errors import ConfigurationError, ShapeError
from labkit.viz._meshcat import g, meshcat
from labkit.viz.geometry import (
    ARM_COLOURS,
    N_FRAMES,
    TRIAD_SCALE,
    arm_parts,
    colour_from_rgba,
    finger_box_size,
    finger_offsets,
    material,
    quaternion_xyzw_from_matrix,
    text_label,
)
from labkit.viz.mpl import frustum_corners, trajectory_arrays

__all__ = [
    "frame_poses",
    "draw_arm",
    "pose_arm",
    "show_arm",
    "show_ik_branches",
    "animate_trajectory",
    "show_camera",
    "show_bench",
    "show_produce",
    "replay",
    "set_view",
    "fit_view",
    "scene",
    "display",
    "live_possible",
    "BRANCH_COLOURS",
    "ANIMATION_FPS",
    "DEFAULT_EYE",
]

#: One colour per IK branch b = 4*shoulder + 2*elbow + wrist (matplotlib's tab10).
BRANCH_COLOURS = (0x1F77B4, 0xFF7F0E, 0x2CA02C, 0xD62728, 0x9467BD, 0x8C564B, 0xE377C2, 0x17BECF)
#: Opacity of ghost arms.
GHOST_OPACITY = 0.35
#: Size (m) of a label's square sprite; meshcat's text fills its width, about a tenth of its height.
LABEL_HEIGHT = 0.3
#: Labels sit 1 to 4 times this far (m) above the elbow (front/back x noflip/flip).
LABEL_LIFT = 0.04
#: Frames per second of exported animations.
ANIMATION_FPS = 30.0
#: Where the view camera sits (base frame, m) unless told otherwise, and what it looks at.
DEFAULT_EYE = (1.0, -0.85, 0.45)
DEFAULT_TARGET = (0.18, 0.05, -0.1)
#: meshcat's view camera: vertical field of view (deg), three.js's PerspectiveCamera default there.
VIEW_FOV_DEG = 75.0
#: Colours of the bin, the camera and drawn paths (the table takes the rig's own colour).
BIN_COLOUR, CAMERA_COLOUR, PATH_COLOUR = 0x5973A0, 0x202020, 0xD62728


def _arm(arm):
    if arm is None:
        from labkit.kinematics import SEED_ARM

        return SEED_ARM
    return arm


def frame_poses(q, arm=None) -> np.ndarray:
    r"""Poses :math:`{}^0T_i` of DH frames 0..6 and the tool frame 7 for joints ``q`` (..., 6).

    :math:`{}^0T_i = {}^0T_1 \cdots {}^{i-1}T_i` (paper eq. 3); returns shape (..., 8, 4, 4), whose
    entry 6 is ``arm.fk(q)`` and entry 7 ``arm.fk_tool(q)``.

    >>> import numpy as np
    >>> from labkit.kinematics import SEED_ARM
    >>> q = np.array([0.3, 0.6, 1.6, 0.2, 0.9, -0.4])
    >>> T = frame_poses(q)
    >>> T.shape, bool(np.allclose(T[6], SEED_ARM.fk(q))), bool(np.allclose(T[7], SEED_ARM.fk_tool(q)))
    ((8, 4, 4), True, True)
    """
    arm = _arm(arm)
    q = as_joints(q)
    A = arm.dh.link_transforms(q)  # (7, ..., 4, 4)
    out = [np.broadcast_to(np.eye(4), q.shape[:-1] + (4, 4))]
    for Ai in A:  # the chain of 7 links, each step vectorised over the batch
        out.append(out[-1] @ Ai)
    return np.stack(out, axis=-3)


def _one_q(q, what: str) -> np.ndarray:
    q = as_joints(q)
    if q.shape != (6,):
        raise ShapeError(f"{what} draws one configuration: expected q of shape (6,), got {q.shape}")
    return q


def draw_arm(
    vis,
    arm=None,
    colour: int | None = None,
    opacity: float = 1.0,
    frames: bool = True,
    hand: bool = True,
    pedestal: bool = True,
):
    """Put the arm's solids under ``vis`` (one node ``frame<i>`` per DH frame); pose it with :func:`pose_arm`.

    Parameters
    ----------
    vis : meshcat.Visualizer
        The arm's node, e.g. ``scene_vis["arm"]``.
    colour : int, optional
        One colour (0xRRGGBB) for every part (ghosts); default the URDF's colours.
    opacity : float
        Below 1 the arm is a ghost.
    frames : bool
        A triad (x red, y green, z blue) at each DH frame 0..7.
    """
    arm = _arm(arm)
    for p in arm_parts(arm, pedestal=pedestal, hand=hand):
        node = vis[f"frame{p.frame}"][p.name]
        node.set_object(p.geometry(), material(p.colour if colour is None else colour, opacity))
        node.set_transform(p.meshcat_pose())
    if hand:
        size = finger_box_size()
        for side in ("finger_left", "finger_right"):
            vis[side].set_object(
                g.Box(list(size)), material(ARM_COLOURS[7] if colour is None else colour, opacity)
            )
    if frames:
        for i in range(N_FRAMES):
            vis[f"frame{i}"]["triad"].set_object(g.triad(TRIAD_SCALE))
    return vis


def pose_arm(vis, q, arm=None, fingers=None) -> None:
    """Move an arm drawn by :func:`draw_arm` to joints ``q`` (6,) and finger openings ``fingers`` (2,) m."""
    from labkit.sim.bench.gripper import FINGER_MAX_OPENING

    arm = _arm(arm)
    T = frame_poses(_one_q(q, "pose_arm"), arm)
    for i in range(N_FRAMES):
        vis[f"frame{i}"].set_transform(T[i])
    s = (
        np.full(2, FINGER_MAX_OPENING)
        if fingers is None
        else as_float_array(fingers, "fingers", (2,))
    )
    for side, T_7F in zip(("finger_left", "finger_right"), finger_offsets(s)):
        vis[side].set_transform(T[7] @ T_7F)


def show_arm(
    vis,
    q,
    arm=None,
    path: str = "arm",
    fingers=None,
    frames: bool = True,
    colour=None,
    opacity: float = 1.0,
):
    """Draw the arm at joints ``q`` (6,) under ``vis[path]``; returns that node.

    Parameters
    ----------
    vis : meshcat.Visualizer
    q : array_like, shape (6,)
        Joint values (rad).
    fingers : array_like, shape (2,), optional
        Finger openings (m); default wide open.

    Examples
    --------
    >>> from labkit.viz import static_visualizer
    >>> node = show_arm(static_visualizer(), [0.0, 0.6, 1.6, 0.0, 0.9, 0.0], frames=False)
    >>> node.path.lower()
    '/meshcat/arm'
    >>> show_arm(static_visualizer(), [0.0, 0.6])
    Traceback (most recent call last):
    ...
    labkit.errors.ShapeError: expected q of shape (..., 6), got (2,)
    """
    q = _one_q(q, "show_arm")
    node = vis[path]
    node.delete()
    draw_arm(node, arm, colour=colour, opacity=opacity, frames=frames)
    pose_arm(node, q, arm, fingers)
    return node


def show_ik_branches(
    vis,
    T_06,
    arm=None,
    path: str = "ik",
    labels: bool = True,
    only_within_limits: bool = False,
    frame: bool = False,
):
    """Every closed-form IK branch of flange pose ``T_06`` (eqs. 8-26) as a labelled ghost arm.

    Branch ``b`` is drawn under ``vis[path]["b<b>_<label>"]`` in :data:`BRANCH_COLOURS` ``[b]``,
    labelled with :data:`labkit.kinematics.BRANCH_LABELS` at its elbow; a branch outside the
    joint limits gets "(limits)" after its label. The target pose gets a triad.

    Parameters
    ----------
    vis : meshcat.Visualizer
    T_06 : array_like, shape (4, 4)
        Flange pose in the base frame (``arm.fk(q)``).
    labels : bool
        Label each ghost with its branch name.
    only_within_limits : bool
        Draw only the branches whose joints are all within the limits.
    frame : bool
        Aim the view camera at the ghost arms and their labels (:func:`fit_view`): they spread
        much wider than one arm, past the default view.

    Returns
    -------
    labkit.kinematics.IKSolution
        What was drawn: ``q`` (8, 6), ``valid`` and ``within_limits`` (8,).

    Examples
    --------
    >>> import numpy as np
    >>> from labkit.kinematics import SEED_ARM
    >>> from labkit.viz import static_visualizer, scene_paths
    >>> vis = static_visualizer()
    >>> sol = show_ik_branches(vis, SEED_ARM.fk([0.2, 0.6, 1.6, 0.3, 0.9, 0.1]), labels=False)
    >>> ghosts = {p.split("/")[3] for p in scene_paths(vis) if p.startswith("/meshcat/ik/b")}
    >>> int(sol.valid.sum()), sorted(ghosts)[0]
    (4, 'b0_front_elbowp_noflip')
    """
    arm = _arm(arm)
    T_06 = as_poses(T_06, "T_06")
    if T_06.shape != (4, 4):
        raise ShapeError(
            f"show_ik_branches draws one pose: expected T_06 of shape (4, 4), got {T_06.shape}"
        )
    sol = arm.ik(T_06)
    root = vis[path]
    root.delete()
    root["target"].set_object(g.triad(2 * TRIAD_SCALE))
    root["target"].set_transform(T_06)
    drawn = np.flatnonzero(sol.valid & (sol.within_limits | (not only_within_limits)))
    P = frame_poses(sol.q[drawn], arm)[
        :, :, :3, 3
    ]  # (drawn, 8, 3): the frame origins of each drawn branch
    for k, b in enumerate(drawn):
        name = sol.labels[b] + ("" if sol.within_limits[b] else " (limits)")
        node = root[f"b{b}_" + sol.labels[b].replace("/", "_").replace("+", "p").replace("-", "m")]
        draw_arm(
            node,
            arm,
            colour=BRANCH_COLOURS[b % len(BRANCH_COLOURS)],
            opacity=GHOST_OPACITY,
            frames=False,
            pedestal=False,
        )
        pose_arm(node, sol.q[b], arm)
        if labels:
            elbow = P[k, 3]
            node["label"].set_object(text_label(name, height=LABEL_HEIGHT))
            # wrist pairs share an elbow, and front and back elbows can coincide: stack the labels
            lift = LABEL_LIFT * (1 + (b & 1) + 2 * (b >> 2))
            node["label"].set_transform(_translation(elbow + [0.0, 0.0, lift]))
    if frame and drawn.size:
        tops = P[:, 3] + [0.0, 0.0, 5 * LABEL_LIFT]  # above each elbow: the labels
        points = P.reshape(-1, 3)
        fit_view(vis, np.concatenate([points, tops]) if labels else points, margin=1.3)
    return sol


def _translation(p) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = p
    return T


def _resample(t, X, fps: float) -> tuple[np.ndarray, np.ndarray]:
    """Samples ``X`` (M, ...) at times ``t`` (M,) linearly interpolated at ``k / fps`` from t[0] to t[-1]."""
    t = np.asarray(t, dtype=np.float64) - float(t[0])
    X = np.asarray(X, dtype=np.float64)
    n = int(np.floor(t[-1] * fps + 1e-9)) + 1
    tk = np.arange(n) / fps
    if tk[-1] < t[-1] - 1e-9:
        tk = np.append(tk, t[-1])
    i = np.clip(np.searchsorted(t, tk, side="right") - 1, 0, max(len(t) - 2, 0))
    if len(t) == 1:
        return tk[:1], X[:1]
    w = ((tk - t[i]) / np.maximum(t[i + 1] - t[i], 1e-12)).reshape((-1,) + (1,) * (X.ndim - 1))
    return tk, (1 - w) * X[i] + w * X[i + 1]


def _clip(T_seq, frames) -> meshcat.animation.AnimationClip:
    """An animation clip moving one node through poses ``T_seq`` (F, 4, 4) at frame numbers ``frames``."""
    A = meshcat.animation
    frames = [int(f) for f in frames]
    pos = T_seq[:, :3, 3].tolist()
    quat = quaternion_xyzw_from_matrix(T_seq[:, :3, :3]).tolist()
    return A.AnimationClip(
        tracks={
            "position": A.AnimationTrack("position", "vector3", frames, pos),
            "quaternion": A.AnimationTrack("quaternion", "quaternion", frames, quat),
        },
        fps=ANIMATION_FPS,
    )


def _animate_arm(anim, node, q_seq, fingers_seq, frames, arm) -> None:
    T = frame_poses(q_seq, arm)  # (F, 8, 4, 4)
    for i in range(N_FRAMES):
        anim.clips[node[f"frame{i}"].path] = _clip(T[:, i], frames)
    T_7F = finger_offsets(fingers_seq)  # (F, 2, 4, 4)
    for k, side in enumerate(("finger_left", "finger_right")):
        anim.clips[node[side].path] = _clip(T[:, 7] @ T_7F[:, k], frames)


def _trace(vis, points, colour=PATH_COLOUR) -> None:
    pts = np.ascontiguousarray(np.asarray(points, dtype=np.float32).T)
    vis.set_object(g.Line(g.PointsGeometry(pts), g.LineBasicMaterial(color=colour)))


def animate_trajectory(
    vis, traj, arm=None, path: str = "arm", trace: bool = True, repetitions: int = 1
):
    """Play a joint trajectory (anything with ``t`` (M,) and ``q`` (M, 6), e.g. ``trapezoidal(q0, q1)``).

    The arm is drawn at the start; the animation (resampled at :data:`ANIMATION_FPS`) plays in the
    live viewer and in an exported page (meshcat's Animations controls replay it). With ``trace``
    the tool centre point's path is drawn as a red line.

    Returns
    -------
    meshcat.animation.Animation

    Examples
    --------
    >>> import numpy as np
    >>> from labkit.kinematics import trapezoidal
    >>> from labkit.viz import static_visualizer
    >>> traj = trapezoidal(np.zeros(6), np.array([1.0, 0.5, 1.0, 0.0, 0.8, 0.0]))
    >>> anim = animate_trajectory(static_visualizer(), traj)
    >>> len(anim.clips), max(len(c.tracks["position"].frames) for c in anim.clips.values())
    (10, 26)
    """
    from labkit.sim.bench.gripper import FINGER_MAX_OPENING

    arm = _arm(arm)
    t, q = trajectory_arrays(traj, "animate_trajectory")
    node = show_arm(vis, q[0], arm, path=path)
    tk, qk = _resample(t, q, ANIMATION_FPS)
    frames = np.round(tk * ANIMATION_FPS)
    anim = meshcat.animation.Animation(default_framerate=ANIMATION_FPS)
    _animate_arm(anim, node, qk, np.full((len(qk), 2), FINGER_MAX_OPENING), frames, arm)
    if trace:
        _trace(vis[path + "_path"], frame_poses(q, arm)[:, 7, :3, 3])
    vis.set_animation(anim, play=True, repetitions=int(repetitions))
    return anim


def show_camera(
    vis,
    K,
    T_BC,
    width: int,
    height: int,
    path: str = "camera",
    depth: float = 0.3,
    image=None,
    colour: int = CAMERA_COLOUR,
):
    r"""A pinhole camera as a frustum ``depth`` metres deep, with its image plane there.

    The corners of the image, pixels :math:`(-\tfrac12, -\tfrac12)` to
    :math:`(w - \tfrac12, h - \tfrac12)`, are back-projected to depth ``depth``:
    :math:`p = z\,K^{-1}(u, v, 1)^\top` in the OpenCV camera frame (x right, y down, z forward).

    Parameters
    ----------
    vis : meshcat.Visualizer
    K : array_like, shape (3, 3)
        Intrinsics.
    T_BC : array_like, shape (4, 4)
        Camera pose in the base frame (eye-to-hand calibration's result, or the truth).
    width, height : int
        Image size in pixels.
    depth : float
        Distance (m) along the optical axis of the drawn image plane (e.g. down to the table).
    image : ndarray, shape (height, width, 3), uint8, optional
        What the camera saw, shown on the image plane.

    Examples
    --------
    >>> import numpy as np
    >>> from labkit.viz import static_visualizer, scene_paths
    >>> K = np.array([[500.0, 0, 319.5], [0, 500.0, 239.5], [0, 0, 1]])
    >>> vis = static_visualizer()
    >>> corners = show_camera(vis, K, np.eye(4), 640, 480, depth=1.0)
    >>> corners[0].round(3) + 0.0   # the top-left corner of the image, 1 m ahead
    array([-0.64, -0.48,  1.  ])
    >>> scene_paths(vis)
    ['/meshcat/camera/frustum', '/meshcat/camera/image_plane', '/meshcat/camera/triad']
    """
    T_BC, corners = frustum_corners(K, T_BC, width, height, depth, "show_camera")
    w, h = int(width), int(height)
    node = vis[path]
    node.delete()
    node.set_transform(T_BC)
    node["triad"].set_object(g.triad(TRIAD_SCALE))
    segs = np.concatenate(
        [
            np.stack([np.zeros((4, 3)), corners], 1).reshape(-1, 3),
            np.stack([corners, np.roll(corners, -1, 0)], 1).reshape(-1, 3),
        ]
    )
    node["frustum"].set_object(
        g.LineSegments(
            g.PointsGeometry(np.ascontiguousarray(segs.T.astype(np.float32))),
            g.LineBasicMaterial(color=int(colour)),
        )
    )
    plane = node["image_plane"]
    if image is None:
        faces = np.array([[0, 1, 2], [0, 2, 3]])
        plane.set_object(g.TriangularMeshGeometry(corners, faces), material(0x9EC9F0, 0.3))
    else:
        plane.set_object(
            _ImagePlane(corners[1, 0] - corners[0, 0], corners[2, 1] - corners[1, 1]),
            g.MeshBasicMaterial(map=g.ImageTexture(g.PngImage(_png(image, w, h))), side=2),
        )
        T = _translation(corners.mean(axis=0))
        T[:3, :3] = np.diag(
            [1.0, -1.0, -1.0]
        )  # three.js plane: +y up the image, facing +z; camera: y down
        plane.set_transform(T)
    return corners


class _ImagePlane(g.Geometry):
    """three.js PlaneGeometry (in its xy plane, texture's top edge at +y)."""

    def __init__(self, width: float, height: float):
        super().__init__()
        self.width, self.height = float(width), float(height)

    def lower(self, object_data):
        return {
            "uuid": self.uuid,
            "type": "PlaneGeometry",
            "width": self.width,
            "height": self.height,
        }


def _png(image, w: int, h: int) -> bytes:
    import io

    from PIL import Image

    arr = np.asarray(image)
    if arr.shape[:2] != (h, w) or arr.dtype != np.uint8 or arr.ndim not in (2, 3):
        raise ShapeError(
            f"expected an image of shape ({h}, {w}[, 3]) and dtype uint8, got {arr.shape} {arr.dtype}"
        )
    buf = io.BytesIO()
    Image.fromarray(arr).save(buf, format="PNG")
    return buf.getvalue()


def _layout_value(layout, name):
    return layout[name] if isinstance(layout, dict) else getattr(layout, name)


def show_bench(vis, layout=None, path: str = "bench"):
    """The bench of section 4.1: the table, the pick area's outline and the bin (the delivery station).

    Parameters
    ----------
    layout : labkit.sim.BenchLayout or dict, optional
        ``table_z``, ``bin_centre``, ``bin_half``, ``bin_wall`` (a recording's ``meta["layout"]`` works);
        default the rig's layout. ``pick_area`` is outlined when given.

    Examples
    --------
    >>> from labkit.viz import static_visualizer, scene_paths
    >>> vis = static_visualizer()
    >>> show_bench(vis, dict(table_z=-0.3, bin_centre=(0.06, 0.4), bin_half=0.1, bin_wall=0.07))
    >>> [p for p in scene_paths(vis) if "bin" in p][:2]
    ['/meshcat/bench/bin/floor', '/meshcat/bench/bin/wall0']
    """
    # the table and bin as the rig builds them (bench.TABLE_CENTRE is in the world frame, whose x
    # and y are the base frame's)
    from labkit.sim.bench.layout import (
        BIN_THICKNESS,
        DEFAULT_LAYOUT,
        TABLE_CENTRE,
        TABLE_HALF,
        TABLE_RGBA,
    )

    layout = DEFAULT_LAYOUT if layout is None else layout
    try:
        z = float(_layout_value(layout, "table_z"))
        cx, cy = (float(v) for v in _layout_value(layout, "bin_centre"))
        hb, wall = (
            float(_layout_value(layout, "bin_half")),
            float(_layout_value(layout, "bin_wall")),
        )
    except (KeyError, AttributeError, TypeError, ValueError) as exc:
        raise ConfigurationError(
            f"a bench layout needs table_z, bin_centre (x, y), bin_half and bin_wall: {exc}"
        ) from None
    node = vis[path]
    node.delete()
    tx, ty, tz = TABLE_HALF
    _grid_at(vis, z - 2 * tz - 1e-3)  # under the table top, not through it
    node["table"].set_object(
        g.Box([2 * tx, 2 * ty, 2 * tz]), material(colour_from_rgba(TABLE_RGBA)[0])
    )
    node["table"].set_transform(_translation([TABLE_CENTRE[0], TABLE_CENTRE[1], z - tz]))
    t = BIN_THICKNESS
    walls = [
        ((2 * (hb + t), 2 * t, wall), (0, hb + t)),
        ((2 * (hb + t), 2 * t, wall), (0, -hb - t)),
        ((2 * t, 2 * hb, wall), (hb + t, 0)),
        ((2 * t, 2 * hb, wall), (-hb - t, 0)),
    ]
    b = node["bin"]
    for k, (size, (ox, oy)) in enumerate(walls):
        b[f"wall{k}"].set_object(g.Box(list(size)), material(BIN_COLOUR))
        b[f"wall{k}"].set_transform(_translation([cx + ox, cy + oy, z + wall / 2]))
    b["floor"].set_object(g.Box([2 * hb, 2 * hb, t]), material(BIN_COLOUR))
    b["floor"].set_transform(_translation([cx, cy, z + t / 2]))
    area = (
        layout.get("pick_area") if isinstance(layout, dict) else getattr(layout, "pick_area", None)
    )
    if area is not None:
        x0, x1, y0, y1 = (float(v) for v in area)
        pts = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]])
        _trace(node["pick_area"], np.column_stack([pts, np.full(5, z + 0.001)]), colour=0x2CA02C)


def _item_object(item: dict):
    """A produce item of a recording's ``meta["items"]``: a sphere, or a capsule along its local z."""
    try:
        shape, r = item["shape"], float(item["radius"])
        colour, opacity = colour_from_rgba(item.get("rgba", (0.2, 0.6, 0.2, 1.0)))
    except (KeyError, TypeError, ValueError) as exc:
        raise ConfigurationError(
            f"a produce item needs shape, radius and rgba, got {item!r}: {exc}"
        ) from None
    mat = material(colour, opacity)
    if shape == "sphere":
        return [("body", g.Sphere(r), mat, np.eye(4))]
    L = float(item.get("length", 0.0))
    from labkit.viz.geometry import meshcat_from_urdf_cylinder

    return [
        ("body", g.Cylinder(L, r), mat, meshcat_from_urdf_cylinder(np.eye(4))),
        ("cap0", g.Sphere(r), mat, _translation([0, 0, L / 2])),
        ("cap1", g.Sphere(r), mat, _translation([0, 0, -L / 2])),
    ]


def show_produce(vis, items, T_B_items, path: str = "produce") -> list:
    """Produce (peppers as capsules, round items as spheres) at poses ``T_B_items`` (M, 4, 4) in the base frame.

    ``items`` is a list of dicts with ``name``, ``shape`` ('capsule' along local z, or 'sphere'),
    ``radius``, ``length`` and ``rgba``, as in a recording's ``meta["items"]``. Returns the item nodes.
    """
    T = as_poses(T_B_items, "T_B_items")
    if T.ndim != 3 or T.shape[0] != len(items):
        raise ShapeError(f"expected one pose per item, shape ({len(items)}, 4, 4), got {T.shape}")
    root = vis[path]
    root.delete()
    nodes = []
    for k, (item, Tk) in enumerate(zip(items, T)):
        node = root[f"{k}_{item.get('name', 'item')}"]
        for name, geom, mat, T_local in _item_object(item):
            node[name].set_object(geom, mat)
            node[name].set_transform(T_local)
        node.set_transform(Tk)
        nodes.append(node)
    return nodes


def _camera_depth(T_BC, table_z: float, default: float = 0.3) -> float:
    """Distance along the optical axis from the camera down to the table plane (or ``default``)."""
    dz = T_BC[2, 2]
    depth = (table_z - T_BC[2, 3]) / dz if abs(dz) > 1e-6 else -1.0
    return float(depth) if depth > 0 else default


def replay(vis, recording, arm=None, camera: bool = True, repetitions: int = 1):
    """The replay of a recorded pick (``labkit pick --record PATH``): bench, camera, produce and arm, animated.

    Parameters
    ----------
    vis : meshcat.Visualizer
    recording : str, Path or dict
        A ``.npz`` path or :func:`labkit.sim.record.load_recording`'s dict: ``t`` (N,), ``q`` (N, 6),
        ``fingers`` (N, 2), ``items`` (N, M, 4, 4) and ``meta``.
    camera : bool
        Draw the true camera's frustum (datasheet intrinsics) down to the table.

    Returns
    -------
    meshcat.animation.Animation
    """
    arm = _arm(arm)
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
            depth=_camera_depth(T_BC, float(layout.get("table_z", -0.3))),
        )
    produce = show_produce(vis, meta.get("items", []), items[0]) if items.shape[1] else []
    node = show_arm(vis, q[0], arm, fingers=fingers[0])
    frames = np.round((t - t[0]) * ANIMATION_FPS)
    keep = np.append(frames[1:] != frames[:-1], True)  # one sample per animation frame
    anim = meshcat.animation.Animation(default_framerate=ANIMATION_FPS)
    _animate_arm(anim, node, q[keep], fingers[keep], frames[keep], arm)
    for k, pnode in enumerate(produce):
        anim.clips[pnode.path] = _clip(items[keep, k], frames[keep])
    _trace(vis["arm_path"], frame_poses(q, arm)[:, 7, :3, 3])
    vis.set_animation(anim, play=True, repetitions=int(repetitions))
    return anim


def _grid_at(vis, z: float) -> None:
    """Move meshcat's ground grid to height ``z`` (it is at z = 0, the shoulder, by default)."""
    vis["/Grid"].set_transform(_translation([0.0, 0.0, float(z)]))


def set_view(vis, eye=DEFAULT_EYE, target=DEFAULT_TARGET) -> None:
    """Place meshcat's view camera at ``eye`` looking at ``target`` (base frame, m).

    meshcat's camera lives under ``/Cameras/default`` (moved to the target) in a y-up frame
    (``rotated``): a base-frame offset (x, y, z) is (x, z, -y) there.
    """
    eye = as_float_array(eye, "eye", (3,))
    target = as_float_array(target, "target", (3,))
    d = eye - target
    vis["/Cameras/default"].set_transform(_translation(target))
    vis["/Cameras/default/rotated/<object>"].set_property(
        "position", [float(d[0]), float(d[2]), float(-d[1])]
    )


def fit_view(vis, points, direction=None, margin: float = 1.1) -> tuple[np.ndarray, np.ndarray]:
    """Aim the view camera so that all ``points`` (N, 3; base frame, m) are in view and fill it.

    The camera looks at the centre of their bounding box from ``direction`` (default: from
    :data:`DEFAULT_EYE` towards :data:`DEFAULT_TARGET`'s side), just far enough back that the
    sphere around them fits the vertical field of view, times ``margin``. Returns (eye, target).

    >>> vis = scene(live=False)
    >>> eye, target = fit_view(vis, [[0, 0, 0], [0.2, 0, 0]], direction=[1, 0, 0])
    >>> target.tolist(), round(float(eye[0] - target[0]), 3)
    ([0.1, 0.0, 0.0], 0.181)
    """
    P = as_float_array(points, "points", (3,)).reshape(-1, 3)
    if P.shape[0] == 0:
        raise ShapeError("fit_view needs at least one point")
    if not margin > 0:
        raise ConfigurationError(f"margin must be > 0 (1 fits the points exactly), got {margin}")
    d = (
        np.subtract(DEFAULT_EYE, DEFAULT_TARGET)
        if direction is None
        else as_float_array(direction, "direction", (3,))
    )
    n = float(np.linalg.norm(d))
    if not n > 0:
        raise ConfigurationError("direction must be a non-zero vector")
    target = 0.5 * (P.min(axis=0) + P.max(axis=0))
    radius = max(float(np.linalg.norm(P - target, axis=1).max()), 0.05)
    eye = target + d / n * margin * radius / np.sin(np.radians(VIEW_FOV_DEG) / 2)
    set_view(vis, eye, target)
    return eye, target


def live_possible() -> bool:
    """Whether a live viewer makes sense here: in an IPython kernel whose browser can reach it.

    ``LABKIT_VIEWER=live`` or ``=static`` decides; otherwise a live viewer is used in a Jupyter kernel
    unless under tests or CI, on a JupyterHub or Colab (where the browser cannot reach 127.0.0.1).
    """
    choice = os.environ.get("LABKIT_VIEWER", "").strip().lower()
    if choice in ("live", "static"):
        return choice == "live"
    if choice:
        raise ConfigurationError(f"LABKIT_VIEWER must be 'live' or 'static', got {choice!r}")
    env = os.environ
    if (
        "PYTEST_CURRENT_TEST" in env
        or env.get("CI")
        or "JUPYTERHUB_API_URL" in env
        or "COLAB_RELEASE_TAG" in env
    ):
        return False
    ipy = sys.modules.get("IPython")
    shell = ipy.get_ipython() if ipy is not None else None
    return shell is not None and hasattr(shell, "kernel")


def scene(live: bool | None = None, view: bool = True):
    """A Visualizer to draw into, emptied: the kernel's live viewer or a fresh static scene.

    Parameters
    ----------
    live : bool, optional
        Default :func:`live_possible`.
    view : bool
        Point the view camera at the arm's workspace (:func:`set_view`).

    Examples
    --------
    >>> vis = scene(live=False)
    >>> type(vis.window).__name__
    'StaticWindow'
    """
    from labkit.viz.server import viewer
    from labkit.viz.static import static_visualizer

    live = live_possible() if live is None else bool(live)
    vis = viewer() if live else static_visualizer()
    if live:
        for name in list(vis.window.tree.get("meshcat", {})):  # meshcat cannot delete the root
            vis[name].delete()
    if view:
        from labkit.kinematics.urdf import PEDESTAL_HEIGHT

        set_view(vis)
        _grid_at(vis, -PEDESTAL_HEIGHT)  # the floor the pedestal stands on
    return vis


def display(vis, height: int = 480):
    """Show ``vis`` in a notebook cell: the live viewer in an iframe, or the static page inline.

    Make it the last expression of the cell.
    """
    from labkit.viz.static import html_cell

    if getattr(vis.window, "server_proc", None) is not None:
        return vis.jupyter_cell(height=height)
    return html_cell(vis, height=height)
