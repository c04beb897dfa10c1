r"""Visual servoing: IBVS, PBVS, the paper's direct image-error mapping, and switching.

The paper (Du & Xu 2020) closes the loop on the image: its controller "maps the image
position error directly to the end-effector velocity" without an interaction matrix, inside
a "variable structure" joining image- and position-based servoing, and claims robustness to
calibration error and image noise. This package lets a student run, compare and break each
law in a fast kinematic simulation, and gives the PyBullet rig the same controllers.

=============================  ==========================================================
module                         what it holds
=============================  ==========================================================
:mod:`~labkit.servo.features`  point features, the interaction matrix (C&H 2006 eq. 11)
:mod:`~labkit.servo.laws`      IBVS, PBVS, DirectMapping, Switching, PointServo, gains
:mod:`~labkit.servo.robot`     camera twist -> tool twist -> joint velocities (damped, limits)
:mod:`~labkit.servo.sim`       the kinematic loop with error injection, random starts
:mod:`~labkit.servo.point`     the eye-to-hand position-only point servo (the rig's loop)
:mod:`~labkit.servo.experiments`  N random starts, statistics (``labkit servo``)
:mod:`~labkit.servo.plots`     feature paths, error and velocity curves
=============================  ==========================================================

The rig's hook: build a law, feed it measured pixels, map its twist to joints::

    law = PointServo(K)                                    # or IBVS(K, Z_star), PBVS(K, model) ...
    V_C = law.velocity(uv_marker, uv_target, Z_marker, Z_target)
    twist = np.r_[R_BC @ V_C, orientation_hold(R_07, R_ref)]
    qdot = joint_velocities_from_twist(arm, q, twist, dt=dt)

>>> from labkit.servo import Scenario, make_law, random_starts, simulate
>>> sc = Scenario.eye_in_hand()
>>> simulate(sc, make_law("switching", sc), random_starts(sc, 3, seed=1)).reason.tolist()
['converged', 'converged', 'converged']

References
----------
F. Chaumette, S. Hutchinson, "Visual servo control, Part I: Basic approaches", *IEEE Robotics &
Automation Magazine* 13(4), 2006; "Part II: Advanced approaches", 14(1), 2007.
"""

from labkit.servo.features import interaction_matrix, pixel_interaction_matrix, square_target
from labkit.servo.laws import (
    DEPTH_MODES,
    IBVS,
    PBVS,
    AdaptiveGain,
    DirectMapping,
    PointServo,
    Switching,
    depth_from_area,
    pixel_error,
    pose_from_points,
)
from labkit.servo.point import PointScenario, look_then_move_error, simulate_point_servo
from labkit.servo.robot import (
    damped_pinv,
    joint_velocities_from_twist,
    orientation_hold,
    tool_twist_from_camera_twist,
)
from labkit.servo.sim import (
    LAWS,
    Errors,
    Scenario,
    ServoResult,
    make_law,
    random_starts,
    simulate,
    start_with_pixel_error,
)

__all__ = [
    "interaction_matrix",
    "pixel_interaction_matrix",
    "square_target",
    "DEPTH_MODES",
    "IBVS",
    "PBVS",
    "AdaptiveGain",
    "DirectMapping",
    "PointServo",
    "Switching",
    "depth_from_area",
    "pixel_error",
    "pose_from_points",
    "PointScenario",
    "look_then_move_error",
    "simulate_point_servo",
    "damped_pinv",
    "joint_velocities_from_twist",
    "orientation_hold",
    "tool_twist_from_camera_twist",
    "LAWS",
    "Errors",
    "Scenario",
    "ServoResult",
    "make_law",
    "random_starts",
    "simulate",
    "start_with_pixel_error",
]
