"""The rig's set-up phase: eye-to-hand calibration and template training.

:func:`self_calibrate`
    The arm shows the blue marker on its gripper to the fixed camera until it has ``n_poses``
    views; each marker pixel (eq. 29 on the marker's region) and the forward kinematics of the
    arm's *joint readings* give one correspondence, and :func:`labkit.vision.calibrate_eye_to_hand`
    finds the camera pose ``T_BC``. The simulator's camera pose is never read.
:func:`calibration_poses`
    The seeded sequence of candidate marker poses the calibration draws from.
:func:`train_templates_in_rig`
    An operator lays example produce on the table one at a time; the camera's views train the
    recognition templates (the paper's "template images" and its Table 1 "training time").

Why views were missed, and what the poses do about it (measured over set-up seeds 0-39, 48 poses
each, with the ground truth scoring only): every miss was a pose outside the joint limits (8 % of
the poses, all near the base in front of it), and 14 % of the views that were seen had the marker
partly hidden by the wrist, which moves its centroid by 2-3 px instead of 0.3 px. The poses now
raise the marker's side of the gripper by :data:`CAL_PITCH` (no partly hidden views left); the
controller rejects poses outside the joint limits before it moves, and draws further seeded poses
until it has its views (at most :func:`max_pose_attempts`). Over the same seeds the camera pose
came out 3-6 times closer to the truth than before, for every budget of Table 1.
"""

from __future__ import annotations

import time
from collections import Counter
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from labkit.errors import CalibrationError, UnreachableError
from labkit.kinematics.rotations import matrix_from_rotvec
from labkit.sim.bench.controller import ArmController
from labkit.sim.bench.gripper import MARKER_HSV, MARKER_IN_TOOL
from labkit.vision import EyeToHandCalibration, calibrate_eye_to_hand, marker_pixel
from labkit.vision.calibration import MIN_EYE_TO_HAND_POINTS

__all__ = [
    "CalibrationRun",
    "PoseOutcome",
    "self_calibrate",
    "calibration_poses",
    "max_pose_attempts",
    "train_templates_in_rig",
    "CAL_HEIGHTS",
    "CAL_YAW_SPREAD",
    "CAL_PITCH",
    "CAL_ROLL",
    "POSE_ATTEMPTS_PER_VIEW",
    "VIEW_MARGIN_PX",
    "ADVICE_SHARE",
]

#: Heights of the tool centre point above the table for the marker poses (m).
CAL_HEIGHTS = (0.10, 0.32)
#: Largest yaw (rad) of the tool's x axis, the marker's side of the gripper, off the direction
#: away from the robot's base: the marker stays on the far side of the forearm.
CAL_YAW_SPREAD = 0.6
#: Range (rad) of the pitch about the tool's y axis that raises the marker's side of the gripper
#: towards the camera above the pick area. A level or lowered marker side lets the wrist come
#: between the marker and the camera: at pitch 0-0.35 rad 5-13 % of the views were partly hidden,
#: at 0.4-0.7 rad none of 400.
CAL_PITCH = (0.4, 0.7)
#: Largest roll (rad) about the tool's x axis (it varies the wrist without moving the marker's side
#: down).
CAL_ROLL = 0.2
#: Candidate poses the calibration may draw per view asked for: at most
#: ``POSE_ATTEMPTS_PER_VIEW * n_poses`` (:func:`max_pose_attempts`) before it gives up. On the
#: default bench about 1 pose in 6 is outside the joint limits.
POSE_ATTEMPTS_PER_VIEW = 4
#: Once the views so far give a first calibration, a pose whose marker that calibration puts
#: closer than this to the image's edge (px) is skipped without moving.
VIEW_MARGIN_PX = 16.0
#: A calibration that fails names what to check for each cause behind at least this share of
#: the missed views (and for the commonest cause).
ADVICE_SHARE = 0.25


class PoseOutcome(StrEnum):
    """What happened at one candidate pose (the items of :attr:`CalibrationRun.outcomes`)."""

    SEEN = "seen"
    #: No IK branch within the joint limits: rejected before moving.
    UNREACHABLE = "unreachable"
    #: The calibration from the views so far puts the marker outside the image: not moved to.
    OUT_OF_VIEW = "out_of_view"
    #: The move was stopped (joint tracking lost: the arm hit something).
    STOPPED = "stopped"
    #: The arm got there, but the image shows no marker.
    NOT_SEEN = "not_seen"


@dataclass(frozen=True)
class CalibrationRun:
    """Result of :func:`self_calibrate`: the calibration, the views used, and its cost.

    ``outcomes`` holds one :class:`PoseOutcome` value per candidate pose tried, in order.
    """

    calibration: EyeToHandCalibration
    n_poses: int
    n_seen: int
    sim_time_s: float
    wall_time_s: float
    outcomes: tuple[PoseOutcome, ...] = ()

    @property
    def T_BC(self) -> np.ndarray:
        return self.calibration.T_BC

    @property
    def n_tried(self) -> int:
        """Candidate poses drawn (seen or not)."""
        return len(self.outcomes)


def max_pose_attempts(n_poses: int) -> int:
    """The most candidate poses :func:`self_calibrate` draws for ``n_poses`` views.

    >>> max_pose_attempts(6)
    24
    """
    return POSE_ATTEMPTS_PER_VIEW * int(n_poses)


def calibration_poses(layout, n: int, seed: int) -> np.ndarray:
    r"""The first ``n`` candidate tool poses ``T_07`` of seed ``seed``; shape (n, 4, 4).

    The tool centre point lies over the pick area, :data:`CAL_HEIGHTS` above the table. The
    tool's z axis points down, then the gripper is turned so that its x axis (the side that
    carries the marker) points away from the robot's base within :data:`CAL_YAW_SPREAD`, pitched
    about its y axis by :data:`CAL_PITCH` (which raises the marker's side towards the camera),
    and rolled about its x axis by up to :data:`CAL_ROLL`:

    .. math:: R_{07} = R_{\text{down}}(\psi)\, R_y(\beta)\, R_x(\gamma)

    Pose ``k`` is the same whatever ``n`` (each pose takes its own row of random numbers), so a
    larger budget extends a smaller one's sequence.

    Examples
    --------
    >>> from labkit.sim.bench.layout import DEFAULT_LAYOUT
    >>> T = calibration_poses(DEFAULT_LAYOUT, 8, seed=3)
    >>> T.shape, bool((calibration_poses(DEFAULT_LAYOUT, 3, seed=3) == T[:3]).all())
    ((8, 4, 4), True)
    >>> bool((T[:, 2, 0] > 0).all())  # the marker's side is raised
    True
    """
    n = int(n)
    u = np.random.default_rng(seed).random((n, 6))
    x0, x1, y0, y1 = layout.pick_area
    x = x0 + (x1 - x0) * u[:, 0]
    y = y0 + (y1 - y0) * u[:, 1]
    z = layout.table_z + CAL_HEIGHTS[0] + (CAL_HEIGHTS[1] - CAL_HEIGHTS[0]) * u[:, 2]
    yaw = np.arctan2(y, x) + CAL_YAW_SPREAD * (2 * u[:, 3] - 1)
    pitch = CAL_PITCH[0] + (CAL_PITCH[1] - CAL_PITCH[0]) * u[:, 4]
    roll = CAL_ROLL * (2 * u[:, 5] - 1)
    c, s, o = np.cos(yaw), np.sin(yaw), np.zeros_like(yaw)
    # straight down, x along yaw (labkit.sim.bench.controller.down_pose for many poses)
    R_down = np.stack(
        [np.stack([c, s, o], -1), np.stack([s, -c, o], -1), np.stack([o, o, o - 1], -1)], -1
    )
    e_x, e_y = np.eye(3)[0], np.eye(3)[1]
    R_07 = (
        R_down @ matrix_from_rotvec(pitch[:, None] * e_y) @ matrix_from_rotvec(roll[:, None] * e_x)
    )
    T_07 = np.tile(np.eye(4), (n, 1, 1))
    T_07[:, :3, :3] = R_07
    T_07[:, :3, 3] = np.stack([x, y, z], -1)
    return T_07


def self_calibrate(
    io, camera, layout, n_poses: int = 12, seed: int = 0, arm=None
) -> CalibrationRun:
    """Calibrate the fixed camera's pose ``T_BC`` by showing the gripper's marker to it.

    The arm works through the candidate poses of :func:`calibration_poses` until the marker has
    been seen in ``n_poses`` of them. A pose outside the joint limits is rejected before any move;
    once the views so far give a first calibration, a pose whose marker it puts outside the image
    (:data:`VIEW_MARGIN_PX`) is skipped too. Views are taken after the arm settles; each pairs
    the marker's pixel with the forward kinematics of the joint readings.

    Parameters
    ----------
    io : RigIO
    camera : PinholeCamera
        Intrinsics the controller uses (the datasheet's).
    layout : BenchLayout
    n_poses : int
        How many marker views (at least 6; more average out pixel noise and servo error).
    seed : int
        Seed of the pose sequence: the same seed gives the same poses and the same calibration.
    arm : Arm, optional
        The kinematic model the controller believes in.

    Raises
    ------
    labkit.errors.CalibrationError
        If :func:`max_pose_attempts` poses gave fewer than ``n_poses`` views; the message counts
        why the others failed and says what to check. The arm is back at home.
    """
    if int(n_poses) != n_poses or n_poses < MIN_EYE_TO_HAND_POINTS:
        raise CalibrationError(
            f"need at least {MIN_EYE_TO_HAND_POINTS} calibration views, got {n_poses}"
        )
    n_poses = int(n_poses)
    ctrl = ArmController(io) if arm is None else ArmController(io, arm)
    t_sim, t_wall = io.time, time.perf_counter()
    candidates = calibration_poses(layout, max_pose_attempts(n_poses), seed)
    T_07_views, pixels, outcomes = [], [], []
    belief = None  # T_BC from the views so far
    for T_07_try in candidates:
        if len(pixels) == n_poses:
            break
        outcome = _show_marker(ctrl, io, camera, T_07_try, belief, T_07_views, pixels)
        outcomes.append(outcome)
        if outcome == PoseOutcome.SEEN and len(pixels) >= MIN_EYE_TO_HAND_POINTS:
            belief = _first_calibration(T_07_views, pixels, camera, belief)
    ctrl.move_joints(layout.home)
    if len(pixels) < n_poses:
        raise CalibrationError(_shortfall_message(layout, candidates, outcomes, n_poses))
    cal = calibrate_eye_to_hand(np.array(T_07_views), np.array(pixels), MARKER_IN_TOOL, camera)
    return CalibrationRun(
        cal,
        n_poses,
        len(pixels),
        io.time - t_sim,
        time.perf_counter() - t_wall,
        tuple(outcomes),
    )


def _show_marker(ctrl, io, camera, T_07, belief, T_07_views: list, pixels: list) -> PoseOutcome:
    """Try one candidate pose; on a view, append the pose (FK of the readings) and the pixel."""
    try:
        q = ctrl.joints_for(T_07)
    except UnreachableError:
        return PoseOutcome.UNREACHABLE
    if belief is not None and not _in_view(camera, belief, ctrl.arm.fk_tool(q)):
        return PoseOutcome.OUT_OF_VIEW
    if not ctrl.move_joints(q).ok:
        return PoseOutcome.STOPPED
    io.wait(0.1)
    uv = marker_pixel(io.capture(), MARKER_HSV, rgb=True)
    if uv is None:
        return PoseOutcome.NOT_SEEN
    T_07_views.append(ctrl.tool_pose())  # FK of the joint readings, not the commanded pose
    pixels.append(uv)
    return PoseOutcome.SEEN


def _first_calibration(T_07_views, pixels, camera, previous):
    """``T_BC`` from the views so far (the controller's belief while it plans the next poses)."""
    try:
        return calibrate_eye_to_hand(
            np.array(T_07_views), np.array(pixels), MARKER_IN_TOOL, camera
        ).T_BC
    except CalibrationError:  # degenerate so far (the markers on a line): keep the old belief
        return previous


def _in_view(camera, T_BC, T_07) -> bool:
    """Would the marker at tool pose ``T_07`` be inside the image, by the belief ``T_BC``?"""
    P_B = T_07[:3, :3] @ MARKER_IN_TOOL + T_07[:3, 3]
    P_C = T_BC[:3, :3].T @ (P_B - T_BC[:3, 3])
    if P_C[2] <= 0:
        return False
    u, v = camera.project(P_C)
    m = VIEW_MARGIN_PX
    return bool(m <= u <= camera.width - 1 - m and m <= v <= camera.height - 1 - m)


def _shortfall_message(layout, candidates, outcomes, n_poses: int) -> str:
    """Why the calibration got too few views, in terms of the scene, and what to check."""
    n = Counter(outcomes)
    seen, tried = n[PoseOutcome.SEEN], len(outcomes)
    P_B = candidates[:, :3, :3] @ MARKER_IN_TOOL + candidates[:, :3, 3]
    lo, hi = P_B.min(axis=0), P_B.max(axis=0)
    where = (
        f"x {lo[0]:.2f} to {hi[0]:.2f} m, y {lo[1]:.2f} to {hi[1]:.2f} m, "
        f"{lo[2] - layout.table_z:.2f} to {hi[2] - layout.table_z:.2f} m above the table"
    )
    causes = {
        PoseOutcome.UNREACHABLE: (
            "outside the arm's joint limits (not moved to)",
            "that the layout's pick area and table height are within the arm's reach",
        ),
        PoseOutcome.OUT_OF_VIEW: (
            "outside the image by the first calibration (not moved to)",
            "that the camera sees the whole pick area, not only part of it",
        ),
        PoseOutcome.STOPPED: (
            "stopped on the way (joint tracking lost: the arm hit something)",
            "that nothing stands in the arm's way over the pick area",
        ),
        PoseOutcome.NOT_SEEN: (
            "reached, but no marker in the image",
            "that the camera looks at the pick area with nothing between them, and that the "
            "marker's blue lies inside MARKER_HSV under this lighting",
        ),
    }
    ranked = sorted((k for k in causes if n[k]), key=lambda k: -n[k])
    counts = "; ".join(f"{n[k]} {causes[k][0]}" for k in ranked)
    # advice for the causes that matter: the first, and any with a good share of the misses
    major = [k for i, k in enumerate(ranked) if i == 0 or n[k] >= ADVICE_SHARE * (tried - seen)]
    advice = "; and ".join(causes[k][1] for k in major)
    return (
        f"the marker was seen in only {seen} of {tried} poses tried; the calibration needs "
        f"{n_poses} views. Of the others: {counts}. The poses put the marker over the pick area "
        f"({where}). Check {advice}."
    )


def train_templates_in_rig(world, io, views_per_class: int = 4, seed: int = 0):
    """Train recognition templates from example views rendered in the rig.

    For each class (pepper of every colour, tomato, cucumber) ``views_per_class`` examples are laid
    one at a time at random places and yaws in the pick area and photographed. Returns
    ``(TemplateSet, sim_seconds, wall_seconds)``.
    """
    from labkit.sim.bench.perception import PRODUCE_CLASSES, _crop, train_produce_templates
    from labkit.sim.produce import CATALOGUE, sample_layout
    from labkit.vision import PEPPER_HSV, clean_mask, find_blobs, hsv_threshold, smooth

    groups = {
        "pepper": ("red_pepper", "yellow_pepper", "green_pepper"),
        "tomato": ("tomato",),
        "cucumber": ("cucumber",),
    }
    rng = np.random.default_rng(seed)
    t_wall = time.perf_counter()
    t_sim = 0.0
    masks: dict[str, list] = {c: [] for c in PRODUCE_CLASSES}
    for cls, names in groups.items():
        for k in range(views_per_class):
            name = names[k % len(names)]
            spec = CATALOGUE[name]
            item = sample_layout(rng, world.layout.pick_area, 1, 0)[0]
            item = type(item)(spec, item.x, item.y, item.yaw, spec.radius, spec.length)
            world.reset([item])
            io.wait(0.2)
            t_sim += io.time
            img = smooth(io.capture(), "gaussian", 5, rgb=True)  # BGR
            colour = {
                "red_pepper": "red",
                "yellow_pepper": "yellow",
                "green_pepper": "green",
                "tomato": "red",
                "cucumber": "green",
            }[name]
            mask = clean_mask(hsv_threshold(img, PEPPER_HSV[colour]))
            blobs = find_blobs(mask, min_area=100)
            if not blobs:
                continue
            masks[cls].append(_crop(mask, max(blobs, key=lambda b: b.area).bbox))
    templates, _ = train_produce_templates({c: m for c, m in masks.items() if m})
    return templates, t_sim, time.perf_counter() - t_wall
