r"""Trajectories sampled at a control rate: joint-space moves and straight Cartesian lines.

* :mod:`labkit.kinematics.trajectory.profiles` -- the synchronised rest-to-rest time laws
  (:func:`trapezoidal`, :func:`quintic`, :func:`minimum_duration`), the sampled
  :class:`JointTrajectory` and :func:`concatenate`;
* :mod:`labkit.kinematics.trajectory.cartesian` -- :func:`cartesian_line`, the tool along a
  straight segment through the closed-form IK of eqs. (8)-(26).

The orientation of a line is interpolated by :func:`labkit.kinematics.rotations.slerp`
(importable from here too).

>>> import numpy as np
>>> from labkit.kinematics.trajectory import concatenate, trapezoidal
>>> a = trapezoidal([0.0], [1.0], v_max=1.0, a_max=1.0)
>>> round(concatenate([a, trapezoidal([1.0], [0.0], v_max=1.0, a_max=1.0)]).duration, 6)
4.0
"""

from labkit.kinematics.rotations import slerp
from labkit.kinematics.trajectory.cartesian import (
    DEFAULT_A_LIN,
    DEFAULT_DW_MAX,
    DEFAULT_V_LIN,
    DEFAULT_W_MAX,
    MAX_JOINT_STEP_RAD,
    cartesian_line,
)
from labkit.kinematics.trajectory.profiles import (
    CONTROL_RATE_HZ,
    MAX_SAMPLES,
    JointTrajectory,
    concatenate,
    minimum_duration,
    quintic,
    trapezoidal,
)

__all__ = [
    "CONTROL_RATE_HZ",
    "MAX_SAMPLES",
    "MAX_JOINT_STEP_RAD",
    "DEFAULT_V_LIN",
    "DEFAULT_A_LIN",
    "DEFAULT_W_MAX",
    "DEFAULT_DW_MAX",
    "JointTrajectory",
    "minimum_duration",
    "trapezoidal",
    "quintic",
    "cartesian_line",
    "concatenate",
    "slerp",
]
