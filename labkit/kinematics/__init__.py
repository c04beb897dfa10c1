"""Kinematics of the paper's arm: DH table, FK, closed-form and numeric IK, Jacobian, trajectories.

Frame convention (used everywhere in the kit): ``T_AB`` is the pose of frame B expressed in
frame A, a 4 x 4 homogeneous matrix, so that ``T_AC = T_AB @ T_BC``. ``T_06`` is the flange in
the base frame (paper eq. 5), ``T_07`` the tool (eq. 7), ``T_BC`` a camera in the robot base.
The arm's frames are numbered as in the paper (0 the base, 6 the flange, 7 the tool: ``T_06``,
``T_07``, the tool point ``p_07``, a camera on the tool ``T_7C``); the frames that are not the
arm's are lettered, with B for the base beside them (``T_BC`` the camera, ``T_BO`` an object).
Each name is one fixed pair of frames. Batches lead: joints are ``(..., 6)`` (``(..., n)`` for
an n-joint :class:`SerialArm`), poses ``(..., 4, 4)``.

Any other arm is a :class:`SerialArm` built from its DH table (:meth:`SerialArm.from_dh`, either
convention, revolute or prismatic joints, base and tool poses); :mod:`labkit.kinematics.models`
holds real ones (Puma 560, UR5, Panda, ABB IRB 120/140). ``SEED_ARM`` is one of them, with the
paper's closed form.

The compiled kernels use numba's fork-safe ``workqueue`` threading layer (set on import unless
``NUMBA_THREADING_LAYER`` says otherwise), so a process may fork (``multiprocessing`` with the
fork start method) after batched calls; long calls stop on Ctrl-C within a chunk (see
:mod:`labkit.kinematics._kernels`).

>>> from labkit.kinematics import SEED_ARM
>>> import numpy as np
>>> T_06 = SEED_ARM.fk([0.0, 0.5, 1.5, 0.0, 0.5, 0.0])
>>> T_06.shape
(4, 4)
"""

from labkit.kinematics.arm import Arm, IKSolution
from labkit.kinematics.closed_form import BRANCH_INDEX, BRANCH_LABELS, SINGULAR_WRIST_EPS
from labkit.kinematics.dh import (
    DHTable,
    inverse_transform,
    link_transform_modified,
    link_transform_standard,
    pose_from_rotation_translation,
    rot_x,
    rot_y,
    rot_z,
    trans,
)
from labkit.kinematics.rotations import (
    angle_between,
    matrix_from_quat_xyzw,
    matrix_from_rotvec,
    quat_xyzw_from_matrix,
    rotvec_from_matrix,
    slerp,
    wrap_angle,
)
from labkit.kinematics.seed_arm import SEED_ARM
from labkit.kinematics.serial import DHRow, SerialArm
from labkit.kinematics.trajectory import (
    CONTROL_RATE_HZ,
    JointTrajectory,
    cartesian_line,
    concatenate,
    minimum_duration,
    quintic,
    trapezoidal,
)

__all__ = [
    "SerialArm",
    "DHRow",
    "Arm",
    "IKSolution",
    "SEED_ARM",
    "DHTable",
    "BRANCH_LABELS",
    "BRANCH_INDEX",
    "SINGULAR_WRIST_EPS",
    "rot_x",
    "rot_y",
    "rot_z",
    "trans",
    "link_transform_modified",
    "link_transform_standard",
    "inverse_transform",
    "pose_from_rotation_translation",
    "matrix_from_rotvec",
    "rotvec_from_matrix",
    "angle_between",
    "quat_xyzw_from_matrix",
    "matrix_from_quat_xyzw",
    "wrap_angle",
    "CONTROL_RATE_HZ",
    "JointTrajectory",
    "trapezoidal",
    "quintic",
    "minimum_duration",
    "cartesian_line",
    "concatenate",
    "slerp",
]
