"""labkit: a teaching lab kit that rebuilds, explains and beats a vision-guided picking robot.

The paper: Du Wenlong and Xu Xuefeng, "Design and implementation of a visual robot-based picking
experiment platform", Intelligent Computer and Applications 10(1), 2020, pp. 28-34.

Sub-packages follow the paper: :mod:`labkit.kinematics` (sections 2.1-2.2, eqs. 1-26),
:mod:`labkit.symbolic` (the sympy derivation and errata), :mod:`labkit.vision` (section 3,
eqs. 27-29), :mod:`labkit.servo`, :mod:`labkit.sim` (section 4's rig), :mod:`labkit.experiment`
(Tables 1 and 2), :mod:`labkit.viz` and :mod:`labkit.checks`.
"""

__version__ = "0.1.0"
