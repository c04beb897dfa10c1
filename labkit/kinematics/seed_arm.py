"""The seed arm: the paper's eq. (3) geometry with the numbers the kit chose, written once.

The paper gives no values for :math:`d_1 \\dots d_5`. These are those of a small tabletop
industrial arm (close to an ABB IRB 120 with a 50 mm shoulder offset and a picking tool),
which reaches the paper's work area (230 x 180 x 180 mm, section 3.2) from a pedestal beside the
table with room to spare.

==========  ========  =================================================
length      value     meaning
==========  ========  =================================================
``d1``      0.050 m   shoulder offset (:math:`a_1`)
``d2``      0.270 m   upper arm (:math:`a_2`)
``d3``      0.070 m   elbow offset (:math:`a_3`)
``d4``      0.300 m   forearm, elbow to wrist centre (:math:`d_4`)
``d5``      0.120 m   flange to tool centre point, gripper included
==========  ========  =================================================

Joint limits (deg): q1 +-170, q2 [-40, 200], q3 [-45, 225], q4 +-170, q5 +-120, q6 +-180.
q2 = 0 holds the upper arm horizontal, q3 = 90 deg stretches the forearm straight, q5 = 0 is
the singular straight wrist. Speed limits (deg/s) 180, 180, 200, 300, 300, 400; acceleration
limits (rad/s^2) 6, 6, 8, 15, 15, 20.

>>> from labkit.kinematics import SEED_ARM
>>> SEED_ARM.d1, SEED_ARM.d2, SEED_ARM.d3, SEED_ARM.d4, SEED_ARM.d5
(0.05, 0.27, 0.07, 0.3, 0.12)
>>> [round(r, 3) for r in SEED_ARM.reach]
[0.038, 0.578]
"""

import numpy as np

from labkit.kinematics.arm import Arm

SEED_ARM = Arm(
    d1=0.050,
    d2=0.270,
    d3=0.070,
    d4=0.300,
    d5=0.120,
    q_min=np.radians([-170.0, -40.0, -45.0, -170.0, -120.0, -180.0]),
    q_max=np.radians([170.0, 200.0, 225.0, 170.0, 120.0, 180.0]),
    v_max=np.radians([180.0, 180.0, 200.0, 300.0, 300.0, 400.0]),
    a_max=np.array([6.0, 6.0, 8.0, 15.0, 15.0, 20.0]),
    name="seed_arm",
)
