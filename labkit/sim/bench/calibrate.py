"""The rig's set-up phase: eye-to-hand calibration and template training.

:func:`self_calibrate`
    The arm shows the blue marker on its gripper to the fixed camera in ``n_poses`` poses; each
    marker pixel (eq. 29 on the marker's region) and the forward kinematics of the arm's *joint
    readings* give one correspondence, and :func:`labkit.vision.calibrate_eye_to_hand` finds the
    camera pose ``T_BC``. The simulator's camera pose is never read.
:func:`train_templates_in_rig`
    An operator lays example produce on the table one at a time; the camera's views train the
    recognition templates (the paper's "template images" and its Table 1 "training time").
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from labkit.errors import CalibrationError, UnreachableError
from labkit.kinematics.rotations import matrix_from_rotvec
from labkit.sim.bench.controller import ArmController, down_pose
from labkit.sim.bench.gripper import MARKER_HSV, MARKER_IN_TOOL
from labkit.vision import EyeToHandCalibration, calibrate_eye_to_hand, marker_pixel

__all__ = ["CalibrationRun", "self_calibrate", "calibration_poses", "train_templates_in_rig"]

#: Heights of the marker poses above the table (m).
CAL_HEIGHTS = (0.10, 0.32)
#: Largest tilt of the tool from pointing straight down (rad).
CAL_TILT = 0.35


@dataclass(frozen=True)
class CalibrationRun:
    """Result of :func:`self_calibrate`: the calibration, the views used, and its cost."""

    calibration: EyeToHandCalibration
    n_poses: int
    n_seen: int
    sim_time_s: float
    wall_time_s: float

    @property
    def T_BC(self) -> np.ndarray:
        return self.calibration.T_BC


def calibration_poses(layout, n: int, seed: int) -> np.ndarray:
    """``n`` seeded tool poses over the pick area, tilted up to :data:`CAL_TILT`, the marker side
    turned away from the robot so the forearm does not hide it; shape (n, 4, 4)."""
    rng = np.random.default_rng(seed)
    x0, x1, y0, y1 = layout.pick_area
    out = []
    for _ in range(int(n)):
        x, y = rng.uniform(x0, x1), rng.uniform(y0, y1)
        z = layout.table_z + rng.uniform(*CAL_HEIGHTS)
        yaw = np.arctan2(y, x) + rng.uniform(-0.6, 0.6)  # tool x (the marker side) points outwards
        T = down_pose(x, y, z, yaw)
        tilt_axis = rng.normal(size=3)
        tilt_axis[2] = 0.0
        tilt_axis /= np.linalg.norm(tilt_axis)
        ang = rng.uniform(0.0, CAL_TILT)
        T[:3, :3] = matrix_from_rotvec(tilt_axis * ang) @ T[:3, :3]
        out.append(T)
    return np.array(out)


def self_calibrate(
    io, camera, layout, n_poses: int = 12, seed: int = 0, arm=None
) -> CalibrationRun:
    """Calibrate the fixed camera's pose ``T_BC`` by showing the gripper's marker to it.

    Parameters
    ----------
    io : RigIO
    camera : PinholeCamera
        Intrinsics the controller uses.
    layout : BenchLayout
    n_poses : int
        How many marker views (at least 6; more average out pixel noise and servo error).
    seed : int
        Seed of the pose sequence.

    Raises
    ------
    labkit.errors.CalibrationError
        If too few views saw the marker.
    """
    if n_poses < 6:
        raise CalibrationError(f"need at least 6 calibration poses, got {n_poses}")
    ctrl = ArmController(io) if arm is None else ArmController(io, arm)
    t_sim, t_wall = io.time, time.perf_counter()
    T_BG, pixels = [], []
    for T in calibration_poses(layout, n_poses, seed):
        try:
            res = ctrl.move_to_pose(T)
        except UnreachableError:
            continue
        if not res.ok:
            continue
        io.wait(0.1)
        uv = marker_pixel(io.capture(), MARKER_HSV, rgb=True)
        if uv is None:
            continue
        T_BG.append(ctrl.tool_pose())  # FK of the joint readings, not the commanded pose
        pixels.append(uv)
    ctrl.move_joints(layout.home)
    if len(pixels) < 6:
        raise CalibrationError(
            f"the marker was seen in only {len(pixels)} of {n_poses} poses; need 6. Is the camera looking "
            "at the pick area, and is the marker's colour inside MARKER_HSV?"
        )
    cal = calibrate_eye_to_hand(np.array(T_BG), np.array(pixels), MARKER_IN_TOOL, camera)
    return CalibrationRun(
        cal, int(n_poses), len(pixels), io.time - t_sim, time.perf_counter() - t_wall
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
