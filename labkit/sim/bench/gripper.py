"""A two-finger parallel gripper on the tool frame, and the calibration marker it carries.

Geometry in the tool frame (frame 7, :math:`T_{07}`): z points from the flange towards the object,
the fingers close along y, and x runs along the fingers' width (and, when grasping, along the
pepper's long axis). The tool centre point is mid-way between the fingertips' inner faces, a
little above their tips, so a pepper of radius r is held at its centre when the TCP is placed r
above the table.

Each finger is a prismatic joint whose value ``s`` (m) is the distance of its inner face from the
TCP plane; ``s = 0`` is closed. The controller commands the fingers and reads ``s`` back: an
opening that stays near the object's width after closing is how it knows it holds something.

The marker is a blue sphere on a stalk at :data:`MARKER_IN_TOOL`; the arm shows it to the fixed
camera to calibrate ``T_BC`` (eye-to-hand).
"""

from __future__ import annotations

import numpy as np

from labkit.vision.preprocess import HSVRange

__all__ = [
    "FINGER_MAX_OPENING",
    "FINGER_FORCE",
    "FINGER_JOINTS",
    "MARKER_IN_TOOL",
    "MARKER_RADIUS",
    "MARKER_HSV",
    "gripper_urdf_fragment",
]

#: Largest opening of each finger (m): the hand opens to twice this.
FINGER_MAX_OPENING = 0.06
#: Squeezing force of each finger (N).
FINGER_FORCE = 15.0
#: Finger speed (m/s).
FINGER_SPEED = 0.15
#: Finger half sizes (m): across the finger (x) and its thickness (y); its length runs from the
#: palm to FINGERTIP_BEYOND_TCP.
FINGER_HALF = (0.022, 0.008)
#: Fingertips end this far beyond the TCP (m).
FINGERTIP_BEYOND_TCP = 0.012
#: Palm: its centre sits this far behind the TCP (m) and its half sizes.
PALM_BEHIND_TCP = 0.104
PALM_HALF = (0.025, 0.072, 0.012)
#: Marker sphere centre in the tool frame (m) and radius.
MARKER_IN_TOOL = np.array([0.055, 0.0, -0.104])
MARKER_RADIUS = 0.012
#: The marker's colour in OpenCV HSV (blue: no produce is blue).
MARKER_HSV = HSVRange((100, 120, 50), (130, 255, 255))
#: Names of the two finger joints in the URDF.
FINGER_JOINTS = ("finger_left_joint", "finger_right_joint")


def _f(v) -> str:
    return " ".join(f"{float(x):.6g}" for x in np.atleast_1d(v))


def gripper_urdf_fragment(parent: str = "tool") -> str:
    """URDF links and joints of the gripper, hung on link ``parent`` (the tool frame).

    >>> frag = gripper_urdf_fragment()
    >>> frag.count('type="prismatic"'), "marker" in frag
    (2, True)
    """
    fx, fy = FINGER_HALF
    px, py, pz = PALM_HALF
    z_finger = (
        -PALM_BEHIND_TCP + (FINGERTIP_BEYOND_TCP + PALM_BEHIND_TCP) / 2
    )  # finger centre, tool z
    half_len = (FINGERTIP_BEYOND_TCP + PALM_BEHIND_TCP - pz) / 2
    z_c = (
        z_finger + pz / 2 + PALM_BEHIND_TCP
    )  # in the palm frame (palm at tool z = -PALM_BEHIND_TCP)
    mx, my, mz = MARKER_IN_TOOL
    stalk_len = mx - px
    palm = _f(2 * np.array(PALM_HALF))
    parts = [
        '<material name="gripper"><color rgba="0.22 0.23 0.25 1"/></material>',
        '<material name="marker"><color rgba="0.08 0.25 0.95 1"/></material>',
        '<link name="palm">',
        '  <inertial><mass value="0.25"/>'
        '<inertia ixx="2e-4" iyy="1e-4" izz="2e-4" ixy="0" ixz="0" iyz="0"/></inertial>',
        f'  <visual><geometry><box size="{palm}"/></geometry><material name="gripper"/></visual>',
        f'  <collision><geometry><box size="{palm}"/></geometry></collision>',
        f'  <visual><origin xyz="{_f([px + stalk_len / 2, 0, 0])}" rpy="0 1.5707963 0"/>'
        f'<geometry><cylinder radius="0.004" length="{stalk_len:.6g}"/></geometry>'
        '<material name="gripper"/></visual>',
        f'  <visual><origin xyz="{_f([mx, my, mz + PALM_BEHIND_TCP])}" rpy="0 0 0"/>'
        f'<geometry><sphere radius="{MARKER_RADIUS}"/></geometry>'
        '<material name="marker"/></visual>',
        "</link>",
        f'<joint name="palm_joint" type="fixed"><parent link="{parent}"/><child link="palm"/>'
        f'<origin xyz="0 0 {-PALM_BEHIND_TCP:.6g}" rpy="0 0 0"/></joint>',
    ]
    for side, sign in (("left", 1.0), ("right", -1.0)):
        box = _f(2 * np.array([fx, fy, half_len]))
        origin = _f([0.0, sign * fy, z_c])
        parts += [
            f'<link name="finger_{side}">',
            '  <inertial><mass value="0.05"/>'
            '<inertia ixx="3e-5" iyy="3e-5" izz="5e-6" ixy="0" ixz="0" iyz="0"/></inertial>',
            f'  <visual><origin xyz="{origin}" rpy="0 0 0"/>'
            f'<geometry><box size="{box}"/></geometry><material name="gripper"/></visual>',
            f'  <collision><origin xyz="{origin}" rpy="0 0 0"/>'
            f'<geometry><box size="{box}"/></geometry></collision>',
            "</link>",
            f'<joint name="finger_{side}_joint" type="prismatic"><parent link="palm"/>'
            f'<child link="finger_{side}"/>'
            f'<origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 {sign:.0f} 0"/>'
            f'<limit lower="0" upper="{FINGER_MAX_OPENING}" effort="{FINGER_FORCE}" '
            f'velocity="{FINGER_SPEED}"/></joint>',
        ]
    return "\n".join(parts)
