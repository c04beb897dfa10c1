"""The arm in meshcat: its solids posed by the DH chain, the 8 IK branches as ghosts, trajectories.

All positions are in the robot's base frame 0 (paper eq. 3), metres; the arm is posed with
:math:`{}^0T_i` of each DH frame (:func:`frame_poses`), so what you see is ``SEED_ARM.fk``.
Every function takes ``arm`` (default the seed arm): any
:class:`~labkit.kinematics.SerialArm` is drawn from its own table (``arm.fk_all``), with the
rig's pedestal and gripper only on the seed arm's family
(:func:`labkit.viz.geometry.has_rig_parts`).
"""

from __future__ import annotations

import numpy as np

from labkit._validate import as_float_array, as_joints, as_poses
from labkit.errors import ConfigurationError, ShapeError
from labkit.kinematics.dh import trans
from labkit.viz._meshcat import g, meshcat
from labkit.viz.geometry import (
    ARM_COLOURS,
    N_FRAMES,
    TRIAD_SCALE,
    arm_parts,
    finger_box_size,
    finger_offsets,
    has_rig_parts,
    material,
    n_frames,
    text_label,
)
from labkit.viz.meshcat_views.labels import (
    LABEL_LIFT,
    LABEL_SIZE,
    label_extents,
    label_positions,
    labels_apart,
)
from labkit.viz.meshcat_views.scene import (
    ANIMATION_FPS,
    arm_or_default,
    draw_line,
    fit_view,
    pose_clip,
    resample,
)
from labkit.viz.mpl import trajectory_arrays

__all__ = [
    "frame_poses",
    "draw_arm",
    "pose_arm",
    "show_arm",
    "show_ik_branches",
    "animate_trajectory",
    "BRANCH_COLOURS",
    "LABEL_HEIGHT",
    "LABEL_LIFT",
    "label_positions",
]

#: One colour per IK branch b = 4*shoulder + 2*elbow + wrist (matplotlib's tab10).
BRANCH_COLOURS = (0x1F77B4, 0xFF7F0E, 0x2CA02C, 0xD62728, 0x9467BD, 0x8C564B, 0xE377C2, 0x17BECF)
#: Opacity of ghost arms.
GHOST_OPACITY = 0.35
#: Size (m) of a label's square sprite (:data:`labkit.viz.meshcat_views.labels.LABEL_SIZE`).
LABEL_HEIGHT = LABEL_SIZE
#: How far back :func:`show_ik_branches` steps from what it frames (1: just fits).
FIT_MARGIN = 1.3
#: Most rounds of placing the labels and fitting the view to them.
LAYOUT_PASSES = 6


def frame_poses(q, arm=None) -> np.ndarray:
    r"""Poses :math:`{}^0T_i` of DH frames 0..6 and the tool frame 7 for joints ``q`` (..., 6).

    :math:`{}^0T_i = {}^0T_1 \cdots {}^{i-1}T_i` (paper eq. 3); returns shape (..., 8, 4, 4), whose
    entry 6 is ``arm.fk(q)`` and entry 7 ``arm.fk_tool(q)``. For any other arm of ``n`` joints:
    ``arm.fk_all(q)`` then ``arm.fk_tool(q)``, shape (..., n + 2, 4, 4).

    >>> import numpy as np
    >>> from labkit.kinematics import SEED_ARM
    >>> q = np.array([0.3, 0.6, 1.6, 0.2, 0.9, -0.4])
    >>> T = frame_poses(q)
    >>> T.shape, bool(np.allclose(T[6], SEED_ARM.fk(q)))
    ((8, 4, 4), True)
    >>> bool(np.allclose(T[7], SEED_ARM.fk_tool(q)))
    True
    """
    arm = arm_or_default(arm)
    if not has_rig_parts(arm):
        q = _joints_of(arm, q)
        return np.concatenate([arm.fk_all(q), arm.fk_tool(q)[..., None, :, :]], axis=-3)
    q = as_joints(q)
    A = arm.dh.link_transforms(q)  # (7, ..., 4, 4)
    out = [np.broadcast_to(np.eye(4), q.shape[:-1] + (4, 4))]
    for Ai in A:  # the chain of 7 links, each step vectorised over the batch
        out.append(out[-1] @ Ai)
    return np.stack(out, axis=-3)


def _joints_of(arm, q) -> np.ndarray:
    """``q`` (..., n) for ``arm``'s n joints, or a ShapeError naming the arm."""
    q = as_float_array(q, "q", ())
    if q.ndim == 0 or q.shape[-1] != arm.n:
        raise ShapeError(
            f"{arm.name} has {arm.n} joints: expected q of shape (..., {arm.n}), got {q.shape}"
        )
    return q


def _one_q(q, what: str, arm=None) -> np.ndarray:
    arm = arm_or_default(arm)
    if not has_rig_parts(arm):
        q = _joints_of(arm, q)
        if q.ndim != 1:
            raise ShapeError(
                f"{what} draws one configuration: expected q of shape ({arm.n},), got {q.shape}"
            )
        return q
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
    hand: bool | None = None,
    pedestal: bool | None = None,
):
    """Put the arm's solids under ``vis`` (one node ``frame<i>`` per DH frame); pose it with
    :func:`pose_arm`.

    Parameters
    ----------
    vis : meshcat.Visualizer
        The arm's node, e.g. ``scene_vis["arm"]``.
    colour : int, optional
        One colour (0xRRGGBB) for every part (ghosts); default the URDF's colours.
    opacity : float
        Below 1 the arm is a ghost.
    frames : bool
        A triad (x red, y green, z blue) at each DH frame 0..7 (0 .. n + 1 for another arm).
    hand, pedestal : bool, optional
        The rig's gripper and pedestal; default: if the arm has them
        (:func:`~labkit.viz.geometry.has_rig_parts`).
    """
    arm = arm_or_default(arm)
    for p in arm_parts(arm, pedestal=pedestal, hand=hand):
        node = vis[f"frame{p.frame}"][p.name]
        node.set_object(p.geometry(), material(p.colour if colour is None else colour, opacity))
        node.set_transform(p.meshcat_pose())
    if hand is None:
        hand = has_rig_parts(arm)
    if hand:
        size = finger_box_size()
        for side in ("finger_left", "finger_right"):
            vis[side].set_object(
                g.Box(list(size)), material(ARM_COLOURS[7] if colour is None else colour, opacity)
            )
    if frames:
        for i in range(n_frames(arm)):
            vis[f"frame{i}"]["triad"].set_object(g.triad(TRIAD_SCALE))
    return vis


def pose_arm(vis, q, arm=None, fingers=None) -> None:
    """Move an arm drawn by :func:`draw_arm` to joints ``q`` (n,) and, on the seed arm, finger
    openings ``fingers`` (2,) m."""
    from labkit.sim.bench.gripper import FINGER_MAX_OPENING

    arm = arm_or_default(arm)
    T = frame_poses(_one_q(q, "pose_arm", arm), arm)
    for i in range(n_frames(arm)):
        vis[f"frame{i}"].set_transform(T[i])
    if not has_rig_parts(arm):
        if fingers is not None:
            raise ConfigurationError(f"{arm.name} has no gripper: leave fingers out")
        return
    s = (
        np.full(2, FINGER_MAX_OPENING)
        if fingers is None
        else as_float_array(fingers, "fingers", (2,))
    )
    T7 = T[N_FRAMES - 1]
    for side, T_7F in zip(("finger_left", "finger_right"), finger_offsets(s)):
        vis[side].set_transform(T7 @ T_7F)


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
        Joint values (rad; m for a prismatic joint), one per joint of ``arm``.
    arm : labkit.kinematics.SerialArm, optional
        Default the seed arm; any other arm is drawn from its own table.
    fingers : array_like, shape (2,), optional
        Finger openings (m) of the seed arm's gripper; default wide open.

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
    q = _one_q(q, "show_arm", arm)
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
    labelled with :data:`labkit.kinematics.BRANCH_LABELS` above its elbow, placed so that the
    view sees no two labels overlap (:func:`~labkit.viz.meshcat_views.labels.label_positions`, for
    the fitted view with ``frame``, else the default view); a branch outside the joint limits gets
    "(limits)" after its label.
    The target pose gets a triad.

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
    arm = arm_or_default(arm)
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
    at = _place_labels(vis, P, labels, frame)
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
            node["label"].set_object(text_label(name, height=LABEL_HEIGHT))
            node["label"].set_transform(trans(*at[k]))
    return sol


def _place_labels(vis, P, labels: bool, frame: bool):
    """Label positions above the elbows ``P[:, 3]`` that the view sees apart
    (:func:`~labkit.viz.meshcat_views.labels.label_positions`); with ``frame`` the view is aimed
    (:func:`fit_view`) at the ghosts ``P`` (drawn, 8, 3) and those labels.

    Fitting the view to the labels moves the camera, which moves the labels' boxes: the two are
    redone until the labels are apart in the fitted view (a few passes).
    """
    points, elbows = P.reshape(-1, 3), P[:, 3]
    if not frame or not points.size:
        return label_positions(elbows)
    if not labels:
        fit_view(vis, points, margin=FIT_MARGIN)
        return elbows
    at, margin = elbows + [0.0, 0.0, LABEL_LIFT], FIT_MARGIN
    # the labels' corners depend on the view's direction only, which fit_view keeps
    eye, target = fit_view(vis, np.concatenate([points, label_extents(at)]), margin=margin)
    for _ in range(LAYOUT_PASSES):
        try:
            at = label_positions(elbows, eye, target)
        except ConfigurationError:  # too close to stack them: step back and try again
            margin *= 1.5
        extents = label_extents(at, eye, target)
        eye, target = fit_view(vis, np.concatenate([points, extents]), margin=margin)
        if labels_apart(at, eye, target).all():
            return at
    return label_positions(elbows, eye, target)  # apart in the view shown, if not quite framed


def animate_arm(anim, node, q_seq, fingers_seq, frames, arm) -> None:
    """Clips in ``anim`` moving the arm drawn under ``node`` through joints ``q_seq`` (F, 6) and
    finger openings ``fingers_seq`` (F, 2) at animation frame numbers ``frames`` (F,)."""
    T = frame_poses(q_seq, arm)  # (F, 8, 4, 4)
    for i in range(n_frames(arm)):
        anim.clips[node[f"frame{i}"].path] = pose_clip(T[:, i], frames)
    if not has_rig_parts(arm):
        return
    T_7F = finger_offsets(fingers_seq)  # (F, 2, 4, 4)
    for k, side in enumerate(("finger_left", "finger_right")):
        anim.clips[node[side].path] = pose_clip(T[:, 7] @ T_7F[:, k], frames)


def animate_trajectory(
    vis, traj, arm=None, path: str = "arm", trace: bool = True, repetitions: int = 1
):
    """Play a joint trajectory (anything with ``t`` (M,) and ``q`` (M, 6), e.g.
    ``trapezoidal(q0, q1)``).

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

    arm = arm_or_default(arm)
    t, q = trajectory_arrays(traj, "animate_trajectory")
    node = show_arm(vis, q[0], arm, path=path)
    tk, qk = resample(t, q, ANIMATION_FPS)
    frames = np.round(tk * ANIMATION_FPS)
    anim = meshcat.animation.Animation(default_framerate=ANIMATION_FPS)
    animate_arm(anim, node, qk, np.full((len(qk), 2), FINGER_MAX_OPENING), frames, arm)
    if trace:
        draw_line(vis[path + "_path"], frame_poses(q, arm)[:, 7, :3, 3])
    vis.set_animation(anim, play=True, repetitions=int(repetitions))
    return anim
