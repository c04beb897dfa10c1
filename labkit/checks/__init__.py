"""The feedback functions that the exercises call.

Each ``check_<name>(student_function)`` runs the student's function on many seeded cases
against the kit's reference. When it is wrong it says what is wrong in a student's terms --
"theta3 is on the other sign branch", "this is standard DH: the modified convention rotates
about x first" -- by testing the answer against a list of typical mistakes, and otherwise
shows the first failing case. A check returns a :class:`CheckResult`. In Jupyter (or IPython)
it shows the result as a short box -- verdict, case, expected, what came back, hint; HTML, with a
plain-text form for terminals -- and does not raise, so "Run All" goes on past an exercise that
is not done yet; in a plain script a failed check raises :class:`ExerciseFailed` (an
``AssertionError``). Pass ``raise_on_fail=False`` to only get the result (the grader does).

Each result is also written as one JSON line to the file named by ``$LABKIT_CHECK_RESULTS``
when it is set (feedback for tools; ``labkit grade`` does not trust it and scores the
student's functions in its own process).

=====================  =========================================================
notebook               checks
=====================  =========================================================
00 tour                check_compose, check_tool_point_at_zero
01 transforms          check_rot_z, check_inverse_pose, check_rotation_angle
02 DH and FK           check_link_transform, check_fk_seed_arm
03 closed-form IK      check_theta1, check_theta3, check_wrist_flip
04 numeric IK          check_central_difference, check_dls_step
04b your own arm       check_irb120_arm, check_fk_standard
05 moments             check_centroid, check_orientation
06 camera              check_project, check_table_point
07 stereo              check_depth_from_pixels, check_depth_error
08 visual servoing     check_interaction_matrix, check_ibvs_velocity, check_adaptive_gain
09 the picking rig     check_grasp_pose, check_quickest_branch
09b the mobile base    check_motion_model, check_log_odds_update, check_resample
09c harvesting a row   check_curvature, check_stopping_distance
09d robot's software  check_heartbeat_timeout, check_power_up_order, check_process_that_stopped
10 the experiment      check_wilson, check_table2
=====================  =========================================================

Examples
--------
>>> import numpy as np
>>> from labkit import checks
>>> def rot_z(theta):                       # a student's answer, rotating the wrong way
...     c, s = np.cos(theta), np.sin(theta)
...     return np.array([[c, s, 0, 0], [-s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
>>> res = checks.check_rot_z(rot_z, raise_on_fail=False)
>>> res.status, res.hint.split(":")[0]
('failed', 'rotation sense is clockwise')
>>> def rot_z(theta):
...     raise NotImplementedError
>>> checks.check_rot_z(rot_z, raise_on_fail=False).status
'not attempted'
"""

from labkit.checks._core import (
    EXERCISES,
    RESULTS_ENV,
    Case,
    CheckResult,
    Exercise,
    ExerciseFailed,
    Mistake,
    check_exercise,
    exercise_for_check,
    run_check,
)
from labkit.checks.camera import check_project, check_table_point
from labkit.checks.dh import check_fk_seed_arm, check_link_transform
from labkit.checks.experiment import check_table2, check_wilson
from labkit.checks.ik import check_theta1, check_theta3, check_wrist_flip
from labkit.checks.mobile_base import check_log_odds_update, check_motion_model, check_resample
from labkit.checks.moments import check_centroid, check_orientation
from labkit.checks.numeric import check_central_difference, check_dls_step
from labkit.checks.own_arm import check_fk_standard, check_irb120_arm
from labkit.checks.rig import check_grasp_pose, check_quickest_branch
from labkit.checks.robots_software import (
    check_heartbeat_timeout,
    check_power_up_order,
    check_process_that_stopped,
)
from labkit.checks.row_harvest import check_curvature, check_stopping_distance
from labkit.checks.servo import check_adaptive_gain, check_ibvs_velocity, check_interaction_matrix
from labkit.checks.stereo import check_depth_error, check_depth_from_pixels
from labkit.checks.tour import check_compose, check_tool_point_at_zero
from labkit.checks.transforms import check_inverse_pose, check_rot_z, check_rotation_angle

__all__ = [
    "EXERCISES",
    "RESULTS_ENV",
    "Case",
    "CheckResult",
    "Exercise",
    "ExerciseFailed",
    "Mistake",
    "exercise_for_check",
    "check_exercise",
    "run_check",
    "check_rot_z",
    "check_inverse_pose",
    "check_rotation_angle",
    "check_link_transform",
    "check_fk_seed_arm",
    "check_theta1",
    "check_theta3",
    "check_wrist_flip",
    "check_central_difference",
    "check_dls_step",
    "check_irb120_arm",
    "check_fk_standard",
    "check_centroid",
    "check_orientation",
    "check_project",
    "check_table_point",
    "check_depth_from_pixels",
    "check_depth_error",
    "check_interaction_matrix",
    "check_ibvs_velocity",
    "check_adaptive_gain",
    "check_grasp_pose",
    "check_quickest_branch",
    "check_motion_model",
    "check_log_odds_update",
    "check_resample",
    "check_curvature",
    "check_stopping_distance",
    "check_heartbeat_timeout",
    "check_power_up_order",
    "check_process_that_stopped",
    "check_wilson",
    "check_table2",
    "check_compose",
    "check_tool_point_at_zero",
]
