r"""A URDF of any serial arm, generated from its DH table (paper eq. 3): the seed arm's
:class:`~labkit.kinematics.Arm` and every :class:`~labkit.kinematics.SerialArm`.

The seed arm (the paper's family, :class:`~labkit.kinematics.Arm`)
-------------------------------------------------------------------

The modified (Craig) link transform of eq. (2) is

.. math::

    {}^{i-1}T_i = R_x(\alpha_{i-1})\, D_x(a_{i-1})\, R_z(\theta_i)\, D_z(d_i),
    \qquad \theta_i = q_i + \text{offset}_i .

:math:`R_z` and :math:`D_z` commute (both act along the same z axis), so

.. math::

    {}^{i-1}T_i = \underbrace{R_x(\alpha_{i-1})\, D_x(a_{i-1})\, D_z(d_i)\, R_z(\text{offset}_i)}
        _{\text{fixed: the URDF joint origin}}
    \; R_z(q_i),

which is exactly a URDF revolute joint: a fixed ``<origin>`` from the parent link's frame, then a
rotation by :math:`q_i` about ``<axis xyz="0 0 1"/>``. Link ``link<i>``'s frame is therefore DH
frame :math:`i` itself, ``base_link`` is frame 0 and a fixed joint carries the tool row
(:math:`{}^6T_7`, eq. 3) to the link ``tool`` (frame 7). Frame 0 sits at shoulder height (in the
paper frames 0 and 1 coincide); a pedestal :data:`PEDESTAL_HEIGHT` tall hangs below it, so the rig
stands the arm on a table by placing frame 0 that high above the table top.

The links get simple cylinders (a hub along each joint axis, a tube along each DH segment
:math:`a_i` and :math:`d_{i+1}`), with masses and inertias of a small arm (about 14 kg in all).
The wrist is spherical: link5's hub sits on the wrist centre, link4 is the end of the forearm
tube (it turns about the forearm), link6 a flange disc just outside the hub, so that within the
joint limits only links joined by a joint touch and PyBullet's ``URDF_USE_SELF_COLLISION`` with
``URDF_USE_SELF_COLLISION_EXCLUDE_PARENT`` reports real self-collisions only.

Regenerate the committed file with ``labkit urdf`` (see ``assets/README.md``).

Any other serial arm (:class:`~labkit.kinematics.SerialArm`)
-------------------------------------------------------------
Links ``link0`` .. ``link<n>`` are DH frames 0 .. n, exactly the frames of ``arm.fk_all(q)``;
``base_link`` is the world frame W (the fixed ``base_joint`` carries ``arm.base``, :math:`T_{W0}`)
and ``tool`` the tool frame (``arm.fk_tool(q)``). A prismatic joint is a URDF ``prismatic``
joint along z. In the modified convention row ``i`` factors as above, fixed origin then motion
(:math:`R_z(q_i)` or :math:`D_z(q_i)`). In the standard convention the motion comes first,

.. math::

    {}^{i-1}T_i = R_z(q_i)\, \underbrace{R_z(\text{offset}_i) D_z(d_i) D_x(a_i) R_x(\alpha_i)}
        _{S_i}
    \quad\text{or}\quad D_z(q_i)\, \underbrace{R_z(\theta_i) D_z(d_i + \text{offset}_i) D_x(a_i)
        R_x(\alpha_i)}_{S_i},

so joint ``i`` moves a link ``link<i>_body`` (which carries link i's solids) about z of frame
``i - 1`` and a fixed joint with origin :math:`S_i` carries it to ``link<i>`` (DH frame i).

The solids come from the table alone: a hub along each joint axis and a tube along each
nonzero :math:`a` and :math:`d` (the first row's included), radii scaled to the arm's size,
masses from :data:`LINK_DENSITY`; a prismatic joint's moving link gets a rod as long as its
travel. No pedestal and no gripper: the seed arm's are the rig's.

Examples
--------
>>> from labkit.kinematics import SEED_ARM
>>> from labkit.kinematics.urdf import urdf_from_arm
>>> text = urdf_from_arm(SEED_ARM)
>>> text.count("<joint "), text.count('type="revolute"')
(7, 6)
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable

import numpy as np

from labkit._validate import MAX_LENGTH, as_float_array, check_finite_result
from labkit.errors import ConfigurationError
from labkit.kinematics.dh import inverse_transform, link_transform_modified, rot_x, rot_z, trans

__all__ = [
    "PEDESTAL_HEIGHT",
    "LINK_NAMES",
    "JOINT_NAMES",
    "SEED_ARM_URDF",
    "rpy_from_matrix",
    "matrix_from_rpy",
    "joint_origin",
    "urdf_from_arm",
    "write_seed_arm_urdf",
    "link_specs",
    "LinkSpec",
    "LINK_DENSITY",
]

#: Height (m) of the pedestal below frame 0 (shoulder height) down to its foot.
PEDESTAL_HEIGHT = 0.30
#: Radius (m) of the pedestal.
PEDESTAL_RADIUS = 0.08
#: The turret (link1) reaches this far (m) below frame 0, where the pedestal starts: deep enough
#: that the upper arm clears the pedestal at its limits (q2 = -40 and 200 deg).
TURRET_DEPTH = 0.12
#: Link names, frame 0 to frame 7.
LINK_NAMES = ("base_link", "link1", "link2", "link3", "link4", "link5", "link6", "tool")
#: Joint names: the six revolute joints, then the fixed tool joint.
JOINT_NAMES = ("joint1", "joint2", "joint3", "joint4", "joint5", "joint6", "tool_joint")
#: Cylinder radius (m) of link1 .. link6.
LINK_RADII = (0.055, 0.05, 0.045, 0.04, 0.035, 0.03)
#: Masses (kg) of base_link, link1 .. link6 and tool (the pedestal's is the base's).
LINK_MASSES = (4.0, 3.0, 3.0, 2.2, 1.0, 0.8, 0.3, 0.05)
#: Peak joint torques (N m) written as the URDF ``effort`` limits.
JOINT_EFFORT_NM = (60.0, 60.0, 30.0, 10.0, 10.0, 5.0)
#: A hub is this many radii long.
HUB_LENGTH_RADII = 2.2
#: A forearm tube ending at a spherical wrist stops this far (m) short of the wrist centre; the
#: last part turns with the next joint (link4), up to :data:`WRIST_GAP` from the centre.
WRIST_CLEARANCE = 0.10
WRIST_GAP = 0.065
#: Thickness (m) of link6's flange disc.
FLANGE_THICKNESS = 0.02
#: Numbers below this magnitude are written as 0 (they are rounding residue such as cos(pi/2)).
SNAP = 1e-12
#: Below this :math:`\cos(\text{pitch})` the roll-pitch-yaw angles are in gimbal lock.
GIMBAL_EPS = 1e-9
#: Where the seed arm's URDF lives, as parts of :func:`labkit._assets.asset_path`.
SEED_ARM_URDF = ("arm", "seed_arm.urdf")

_COLOURS = {"grey": "0.35 0.36 0.38 1", "orange": "0.93 0.45 0.12 1", "dark": "0.15 0.15 0.16 1"}
_LINK_COLOURS = ("grey", "orange", "orange", "orange", "dark", "orange", "dark")


# -- roll, pitch, yaw --------------------------------------------------------------------------
def matrix_from_rpy(rpy) -> np.ndarray:
    r"""The rotation of URDF's ``rpy`` (fixed-axis roll, pitch, yaw):
    :math:`R = R_z(y)\,R_y(p)\,R_x(r)`.

    Parameters
    ----------
    rpy : array_like, shape (..., 3)

    Returns
    -------
    ndarray, shape (..., 3, 3)

    References
    ----------
    ROS URDF specification, ``<origin>``: "rpy: fixed axis roll, pitch and yaw angles".

    Examples
    --------
    >>> import numpy as np
    >>> np.round(matrix_from_rpy([np.pi / 2, 0.0, 0.0]), 12) + 0.0
    array([[ 1.,  0.,  0.],
           [ 0.,  0., -1.],
           [ 0.,  1.,  0.]])
    """
    rpy = as_float_array(rpy, "rpy", (3,))
    r, p, y = np.moveaxis(rpy, -1, 0)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    R = np.empty(rpy.shape[:-1] + (3, 3))
    R[..., 0, 0], R[..., 0, 1], R[..., 0, 2] = (
        cy * cp,
        cy * sp * sr - sy * cr,
        cy * sp * cr + sy * sr,
    )
    R[..., 1, 0], R[..., 1, 1], R[..., 1, 2] = (
        sy * cp,
        sy * sp * sr + cy * cr,
        sy * sp * cr - cy * sr,
    )
    R[..., 2, 0], R[..., 2, 1], R[..., 2, 2] = -sp, cp * sr, cp * cr
    return R


def rpy_from_matrix(R) -> np.ndarray:
    r"""URDF ``rpy`` angles of a rotation: the inverse of :func:`matrix_from_rpy`.

    From :math:`R = R_z(y) R_y(p) R_x(r)`: :math:`R_{20} = -\sin p`,
    :math:`(R_{21}, R_{22}) = \cos p\,(\sin r, \cos r)`,
    :math:`(R_{10}, R_{00}) = \cos p\,(\sin y, \cos y)`, so

    .. math::

        p = \operatorname{atan2}\!\left(-R_{20}, \sqrt{R_{00}^2 + R_{10}^2}\right), \quad
        r = \operatorname{atan2}(R_{21}, R_{22}), \quad
        y = \operatorname{atan2}(R_{10}, R_{00}),

    with :math:`p \in [-\pi/2, \pi/2]`. In gimbal lock (:math:`\cos p = 0`) only :math:`r \mp y` is
    determined; then :math:`y = 0` and :math:`r = \operatorname{atan2}(-R_{12}, R_{11})`.

    Parameters
    ----------
    R : array_like, shape (3, 3)

    Returns
    -------
    ndarray, shape (3,)
        ``(roll, pitch, yaw)``, radians.

    Examples
    --------
    >>> import numpy as np
    >>> rpy = np.array([0.3, -0.2, 2.5])
    >>> bool(np.allclose(rpy_from_matrix(matrix_from_rpy(rpy)), rpy))
    True
    >>> np.round(rpy_from_matrix(matrix_from_rpy([0.4, np.pi / 2, 0.0])), 12)
    array([0.4   , 1.5708, 0.    ])
    """
    R = as_float_array(R, "R", (3, 3))
    if R.shape != (3, 3):
        raise ConfigurationError(f"rpy_from_matrix takes one rotation (3, 3), got {R.shape}")
    cp = math.hypot(R[0, 0], R[1, 0])
    pitch = math.atan2(-R[2, 0], cp)
    if cp > GIMBAL_EPS:
        return np.array([math.atan2(R[2, 1], R[2, 2]), pitch, math.atan2(R[1, 0], R[0, 0])])
    return np.array([math.atan2(-R[1, 2], R[1, 1]), pitch, 0.0])


def joint_origin(a, alpha, d, offset) -> np.ndarray:
    r"""The fixed URDF joint origin
    :math:`R_x(\alpha_{i-1}) D_x(a_{i-1}) D_z(d_i) R_z(\text{offset}_i)` of one DH row.

    Followed by :math:`R_z(q_i)` it is the modified link transform of eq. (2) (see the module
    docstring).

    >>> import numpy as np
    >>> from labkit.kinematics import link_transform_modified, rot_z
    >>> T = joint_origin(0.07, np.pi / 2, 0.30, np.pi)
    >>> bool(np.allclose(T @ rot_z(0.4),
    ...                  link_transform_modified(0.07, np.pi / 2, 0.30, np.pi + 0.4)))
    True
    """
    with np.errstate(over="ignore", invalid="ignore"):
        T = rot_x(alpha) @ trans(a) @ trans(z=d) @ rot_z(offset)
    return check_finite_result(T, "the joint origin", "use link lengths of a real arm")


# -- geometry and inertia ----------------------------------------------------------------------
@dataclass(frozen=True)
class _Cylinder:
    """A solid cylinder along the z axis of the pose ``xyz``, ``rpy`` in its link's frame."""

    radius: float
    length: float
    xyz: np.ndarray
    rpy: np.ndarray

    @property
    def volume(self) -> float:
        return math.pi * self.radius**2 * self.length


def _along(p_from, p_to, radius) -> _Cylinder:
    """The cylinder of ``radius`` from point ``p_from`` to ``p_to``."""
    p_from, p_to = np.asarray(p_from, float), np.asarray(p_to, float)
    u = p_to - p_from
    L = float(np.linalg.norm(u))
    u = u / L
    # R_z(yaw) R_y(pitch) takes z to (cos y sin p, sin y sin p, cos p) = u
    rpy = np.array([0.0, math.atan2(math.hypot(u[0], u[1]), u[2]), math.atan2(u[1], u[0])])
    return _Cylinder(radius, L, (p_from + p_to) / 2, rpy)


def _hub(radius, z_from=None, z_to=None) -> _Cylinder:
    """A cylinder along the joint axis z, centred on the origin unless ends are given."""
    if z_from is None:
        half = HUB_LENGTH_RADII * radius / 2
        z_from, z_to = -half, half
    return _Cylinder(radius, z_to - z_from, np.array([0.0, 0.0, (z_from + z_to) / 2]), np.zeros(3))


def _inertial(shapes: list[_Cylinder], mass: float) -> tuple[np.ndarray, np.ndarray]:
    r"""Centre of mass and inertia tensor about it, in the link frame, of ``shapes`` of total
    ``mass`` with uniform density: each cylinder :math:`I_{xx} = I_{yy} = m(3r^2 + L^2)/12`,
    :math:`I_{zz} = m r^2 / 2`, rotated into the link frame and moved to the common centre of
    mass by the parallel-axis theorem :math:`I + m(|c|^2 E - c c^\top)`."""
    vol = np.array([s.volume for s in shapes])
    m = mass * vol / vol.sum()
    centres = np.array([s.xyz for s in shapes])
    com = (m[:, None] * centres).sum(axis=0) / mass
    I = np.zeros((3, 3))
    for mi, s in zip(m, shapes):
        R = matrix_from_rpy(s.rpy)
        Ic = np.diag([mi * (3 * s.radius**2 + s.length**2) / 12] * 2 + [mi * s.radius**2 / 2])
        c = s.xyz - com
        I += R @ Ic @ R.T + mi * (c @ c * np.eye(3) - np.outer(c, c))
    return com, I


def _link_shapes(arm, pedestal_height: float) -> list[list[_Cylinder]]:
    """Cylinders of base_link, link1 .. link6 in their own (DH) frames."""
    dh = arm.dh
    r = LINK_RADII
    shapes = [
        [
            _Cylinder(
                PEDESTAL_RADIUS,
                pedestal_height - TURRET_DEPTH,
                np.array([0.0, 0.0, -(pedestal_height + TURRET_DEPTH) / 2]),
                np.zeros(3),
            )
        ]
    ]
    rows = dh.rows()  # (7, 4): a_{i-1}, alpha_{i-1}, d_i, offset_i; the last is the tool

    def no_segment(i):  # link i's frame and frame i + 1 share their origin (a spherical wrist)
        return i < 6 and abs(rows[i, 0]) <= SNAP and abs(rows[i, 2]) <= SNAP

    for i in range(1, 7):
        radius = r[i - 1]
        link = [
            _hub(radius, -TURRET_DEPTH, HUB_LENGTH_RADII * radius / 2) if i == 1 else _hub(radius)
        ]
        if i < 6:
            a, alpha, d = rows[i, 0], rows[i, 1], rows[i, 2]  # the segment to frame i + 1
            corner = np.array([a, 0.0, 0.0])
            nxt = np.array([a, -math.sin(alpha) * d, math.cos(alpha) * d])
            seg_r = min(radius, r[i]) * 0.9
            if abs(a) > SNAP:
                link.append(_along([0.0, 0.0, 0.0], corner, seg_r))
            if abs(d) > WRIST_CLEARANCE and no_segment(i + 1):
                # the tube ends short of the wrist; its last part turns with the next joint
                link.append(
                    _along(corner, corner + (nxt - corner) * (1 - WRIST_CLEARANCE / d), seg_r)
                )
            elif abs(d) > SNAP:
                link.append(_along(corner, nxt, seg_r))
        if i > 1 and no_segment(i) and abs(rows[i - 1, 2]) > WRIST_CLEARANCE:
            # the end of the previous link's tube, along -z up to the wrist centre's housing
            link = [_hub(min(radius, r[i - 2]) * 0.9, -WRIST_CLEARANCE, -WRIST_GAP)]
        if i == 6:
            # the flange: a disc on the last axis just outside the wrist (the gripper is the rig's)
            link = [_hub(radius, r[4] + 0.001, r[4] + 0.001 + FLANGE_THICKNESS)]
        shapes.append(link)
    return shapes


# -- writing -------------------------------------------------------------------------------------
def _num(x: float, digits: int = 12) -> str:
    x = float(x)
    if abs(x) < SNAP:
        return "0"
    return f"{x:.{digits}g}"


def _vec(v, digits: int = 12) -> str:
    return " ".join(_num(x, digits) for x in v)


def _origin(T: np.ndarray) -> str:
    return f'<origin xyz="{_vec(T[:3, 3])}" rpy="{_vec(rpy_from_matrix(T[:3, :3]))}"/>'


def _link_xml(name: str, shapes: list[_Cylinder], mass: float, colour: str | None) -> list[str]:
    out = [f'  <link name="{name}">']
    if shapes:
        com, I = _inertial(shapes, mass)
    else:  # a frame with a token mass (PyBullet wants every moving link to have some)
        r = 0.01
        com, I = np.zeros(3), np.eye(3) * (2 / 5 * mass * r**2)
    out += [
        "    <inertial>",
        f'      <origin xyz="{_vec(com, 6)}" rpy="0 0 0"/>',
        f'      <mass value="{_num(mass, 6)}"/>',
        f'      <inertia ixx="{_num(I[0, 0], 6)}" ixy="{_num(I[0, 1], 6)}" '
        f'ixz="{_num(I[0, 2], 6)}" '
        f'iyy="{_num(I[1, 1], 6)}" iyz="{_num(I[1, 2], 6)}" izz="{_num(I[2, 2], 6)}"/>',
        "    </inertial>",
    ]
    for s in shapes:
        geom = f'<cylinder radius="{_num(s.radius, 6)}" length="{_num(s.length, 6)}"/>'
        origin = f'<origin xyz="{_vec(s.xyz)}" rpy="{_vec(s.rpy)}"/>'
        out += [
            "    <visual>",
            f"      {origin}",
            f"      <geometry>{geom}</geometry>",
            f'      <material name="{colour}"/>',
            "    </visual>",
            "    <collision>",
            f"      {origin}",
            f"      <geometry>{geom}</geometry>",
            "    </collision>",
        ]
    out.append("  </link>")
    return out


def urdf_from_arm(
    arm,
    *,
    name: str | None = None,
    extra: str | Iterable[str] = (),
    pedestal_height: float | None = None,
) -> str:
    """The URDF text of ``arm``: for the seed arm's family links ``base_link``, ``link1`` ..
    ``link6``, ``tool`` = DH frames 0 .. 7; for any other arm ``base_link`` (the world),
    ``link0`` .. ``link<n>`` = DH frames 0 .. n (``arm.fk_all``) and ``tool`` (see the module
    docstring).

    Parameters
    ----------
    arm : SerialArm
        Its DH table gives the joint origins, ``q_min`` and ``q_max`` the joint limits (and an
        :class:`~labkit.kinematics.Arm`'s ``v_max`` the speed limits).
    name : str, optional
        The robot's name; default ``arm.name``.
    extra : str or iterable of str
        URDF elements (``<link>``, ``<joint>``, ``<material>`` ...) inserted before ``</robot>``:
        the hook through which the rig adds a gripper, e.g. a fixed joint with
        ``<parent link="tool"/>``. Every joint of the result must join existing links and every
        link but ``base_link`` must have exactly one parent.
    pedestal_height : float, optional
        Height (m) of the seed family's pedestal from its foot up to frame 0; default
        :data:`PEDESTAL_HEIGHT`. Other arms have no pedestal.

    Returns
    -------
    str
        The URDF document; deterministic (same arm, same text).

    Raises
    ------
    labkit.errors.ConfigurationError
        If ``extra`` is not well-formed XML or breaks the tree (an unknown parent, a link with two
        parents, a repeated name).

    Examples
    --------
    A gripper fragment hung on the tool frame:

    >>> from labkit.kinematics import SEED_ARM
    >>> finger = '''<link name="finger"/>
    ... <joint name="finger_joint" type="fixed">
    ...   <parent link="tool"/><child link="finger"/><origin xyz="0 0 0" rpy="0 0 0"/>
    ... </joint>'''
    >>> '<link name="finger"/>' in urdf_from_arm(SEED_ARM, extra=finger)
    True
    >>> urdf_from_arm(SEED_ARM, extra=finger.replace('"tool"', '"hand"'))
    Traceback (most recent call last):
    ...
    labkit.errors.ConfigurationError: joint 'finger_joint' has parent link 'hand', which is not in
    the URDF; links are base_link, link1, link2, link3, link4, link5, link6, tool, finger
    """
    from labkit.kinematics import SerialArm

    if not isinstance(arm, SerialArm) and not _is_seed_family(arm):
        raise ConfigurationError(
            "arm must be a labkit.kinematics.SerialArm (e.g. SEED_ARM or "
            f"models.get('puma560')), got {type(arm).__name__}"
        )
    name = arm.name if name is None else str(name)
    if not _is_seed_family(arm):
        if pedestal_height is not None:
            raise ConfigurationError(
                f"{name} has no pedestal (only the seed arm's family stands on one); "
                "leave pedestal_height out"
            )
        return _generic_urdf(arm, name, extra)
    if pedestal_height is None:
        pedestal_height = PEDESTAL_HEIGHT
    if not (
        isinstance(pedestal_height, (int, float))
        and not isinstance(pedestal_height, bool)
        and TURRET_DEPTH < pedestal_height <= MAX_LENGTH
    ):
        raise ConfigurationError(
            f"pedestal_height must be a number above {TURRET_DEPTH} m (the turret reaches that far "
            f"below frame 0), got {pedestal_height!r}"
        )
    dh = arm.dh
    rows = dh.rows()
    shapes = _link_shapes(arm, float(pedestal_height))
    lines = [
        '<?xml version="1.0"?>',
        (
            f"<!-- {name}: generated by labkit.kinematics.urdf from the modified DH table "
            "of paper eq. (3)."
        ),
        "     Do not edit by hand: run `labkit urdf` to regenerate (see assets/README.md).",
        "     Link frames are the DH frames: base_link = frame 0 (shoulder height), link1..link6 =",
        (
            "     frames 1..6, tool = frame 7 (T_07). "
            f"The pedestal's foot is {_num(pedestal_height)} m below frame 0. -->"
        ),
        f'<robot name="{name}">',
    ]
    lines += [f'  <material name="{k}"><color rgba="{v}"/></material>' for k, v in _COLOURS.items()]
    for i in range(7):
        lines += _link_xml(LINK_NAMES[i], shapes[i], LINK_MASSES[i], _LINK_COLOURS[i])
    lines += _link_xml(LINK_NAMES[7], [], LINK_MASSES[7], None)
    for i in range(6):
        a, alpha, d, offset = rows[i]
        lines += [
            f'  <joint name="{JOINT_NAMES[i]}" type="revolute">',
            f'    <parent link="{LINK_NAMES[i]}"/>',
            f'    <child link="{LINK_NAMES[i + 1]}"/>',
            f"    {_origin(joint_origin(a, alpha, d, offset))}",
            '    <axis xyz="0 0 1"/>',
            f'    <limit lower="{_num(arm.q_min[i])}" upper="{_num(arm.q_max[i])}" '
            f'effort="{_num(JOINT_EFFORT_NM[i], 6)}" velocity="{_num(arm.v_max[i])}"/>',
            "  </joint>",
        ]
    lines += [
        f'  <joint name="{JOINT_NAMES[6]}" type="fixed">',
        f'    <parent link="{LINK_NAMES[6]}"/>',
        f'    <child link="{LINK_NAMES[7]}"/>',
        f"    {_origin(link_transform_modified(*dh.tool))}",
        "  </joint>",
    ]
    fragments = [extra] if isinstance(extra, str) else list(extra)
    for frag in fragments:
        lines += ["  " + ln if ln.strip() else ln for ln in str(frag).strip("\n").splitlines()]
    lines.append("</robot>")
    text = "\n".join(lines) + "\n"
    _check_tree(text)
    return text


def _check_tree(text: str) -> None:
    """Well-formed XML, unique names, every joint between known links, one parent per link."""
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ConfigurationError(
            f"the URDF is not well-formed XML (check the extra fragment): {exc}"
        ) from None
    links = [e.get("name") for e in root.findall("link")]
    joints = root.findall("joint")
    for kind, names in (("link", links), ("joint", [j.get("name") for j in joints])):
        seen = set()
        for n in names:
            if n in seen:
                raise ConfigurationError(
                    f"the URDF has two {kind}s named {n!r}; rename one in the extra fragment"
                )
            seen.add(n)
    parent_of: dict[str, str] = {}
    for j in joints:
        for role in ("parent", "child"):
            e = j.find(role)
            ln = None if e is None else e.get("link")
            if ln not in links:
                raise ConfigurationError(
                    f"joint {j.get('name')!r} has {role} link {ln!r}, which is not in the URDF; "
                    f"links are {', '.join(links)}"
                )
        child = j.find("child").get("link")
        if child in parent_of:
            raise ConfigurationError(f"link {child!r} has two parent joints; a URDF must be a tree")
        parent_of[child] = j.find("parent").get("link")
    roots = [ln for ln in links if ln not in parent_of]
    if roots != [LINK_NAMES[0]]:
        raise ConfigurationError(
            "every link but base_link needs a parent joint; links without one: "
            f"{', '.join(r for r in roots if r != LINK_NAMES[0])}"
        )


def write_seed_arm_urdf(out=None) -> Path:
    """Write the seed arm's URDF (default ``assets/arm/seed_arm.urdf``) and return its path.

    This is what ``labkit urdf`` runs; a test checks the committed file equals this text.
    """
    from labkit._assets import asset_path
    from labkit.kinematics.seed_arm import SEED_ARM

    path = asset_path(*SEED_ARM_URDF) if out is None else Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(urdf_from_arm(SEED_ARM), encoding="utf-8")
    return path


# -- any SerialArm -------------------------------------------------------------------------------
#: Radius (m) of the first link of a generic arm, per metre of the arm's size (the sum of its
#: table's lengths), clipped to [:data:`MIN_RADIUS`, :data:`MAX_RADIUS`]; links taper towards the
#: flange to :data:`TAPER` of it.
RADIUS_PER_METRE = 0.045
MIN_RADIUS = 0.01
MAX_RADIUS = 0.07
TAPER = 0.55
#: Density (kg/m^3) of the solid cylinders, a hollow aluminium arm's mean density.
LINK_DENSITY = 1000.0
#: Mass (kg) of a link without solids (a frame: the base, a standard-DH frame, the tool).
TOKEN_MASS = 0.01
#: URDF ``effort`` (N m or N) and ``velocity`` (rad/s or m/s) limits of a generic arm's joints.
GENERIC_EFFORT = 100.0
GENERIC_VELOCITY = {"R": math.pi, "P": 1.0}
#: Colours of a generic arm's links (the frame links carry none).
_GENERIC_COLOURS = ("grey", "orange", "dark")


@dataclass(frozen=True)
class LinkSpec:
    """One URDF link of a generic arm and the joint that carries it.

    ``frame`` is the DH frame the link is fixed in (n + 1 for the tool) and ``T_frame_link`` the
    link's pose in it
    (identity, except a standard-DH ``link<i>_body``: :math:`S_i^{-1}`), which is how
    :mod:`labkit.viz` poses the solids from ``arm.fk_all``.
    """

    name: str
    parent: str | None
    joint_name: str | None
    joint_type: str  # "revolute", "prismatic", "fixed" ("" for base_link)
    T_parent_link: np.ndarray  # the joint origin
    shapes: tuple
    frame: int
    T_frame_link: np.ndarray
    colour: str | None
    limits: tuple = ()


def _is_seed_family(arm) -> bool:
    from labkit.kinematics.arm import Arm

    return isinstance(arm, Arm)


def _check_serial(arm, who: str) -> None:
    from labkit.kinematics import SerialArm

    if not isinstance(arm, SerialArm):
        raise ConfigurationError(
            f"{who} takes a labkit.kinematics.SerialArm (e.g. models.get('puma560') or "
            f"SerialArm.from_dh(rows)), got {type(arm).__name__}"
        )


def _radii(arm) -> np.ndarray:
    """Radius (m) of link 0 .. n of a generic arm."""
    size = sum(abs(r.a) + abs(r.d) for r in arm.rows)
    size += sum(hi - lo for t, lo, hi in zip(arm.joint_types, arm.q_min, arm.q_max) if t == "P")
    r0 = min(max(RADIUS_PER_METRE * size, MIN_RADIUS), MAX_RADIUS)
    return r0 * (1.0 - (1.0 - TAPER) * np.arange(arm.n + 1) / max(arm.n, 1))


def _motion_and_rest(row, convention: str) -> tuple[np.ndarray, np.ndarray]:
    """``(P, S)`` with the row's link transform ``P @ M(q) @ S`` (``M`` = the joint's motion)."""
    if row.joint == "P":
        theta, d = row.theta, row.d + row.offset
    else:
        theta, d = row.offset, row.d
    if convention == "modified":
        return rot_x(row.alpha) @ trans(row.a) @ rot_z(theta) @ trans(z=d), np.eye(4)
    return np.eye(4), rot_z(theta) @ trans(z=d) @ trans(row.a) @ rot_x(row.alpha)


def _segment(p_from, p_to, radius) -> list[_Cylinder]:
    return (
        [_along(p_from, p_to, radius)] if np.linalg.norm(np.subtract(p_to, p_from)) > SNAP else []
    )


def _slide(row, lo: float, hi: float, radius: float) -> list[_Cylinder]:
    """The rod of a prismatic joint's moving link along its -z, ending at the link's origin and
    long enough that it stays in its sleeve over the travel ``[lo, hi]``."""
    reach = max(abs(row.d + row.offset + lo), abs(row.d + row.offset + hi), 2 * radius)
    return [_hub(radius, -reach, 0.0)]


def link_specs(arm) -> list[LinkSpec]:
    """The links of the URDF of a :class:`~labkit.kinematics.SerialArm`, root first (see the
    module docstring).

    >>> import numpy as np
    >>> from labkit.kinematics import SerialArm
    >>> arm = SerialArm.from_dh([dict(a=0.0, alpha=0.0, d=0.3), dict(a=0.4, alpha=0.0, d=0.0)])
    >>> [(s.name, s.joint_type, s.frame) for s in link_specs(arm)]
    [('base_link', '', 0), ('link0', 'fixed', 0), ('link1', 'revolute', 1),
     ('link2', 'revolute', 2), ('tool', 'fixed', 3)]
    """
    _check_serial(arm, "link_specs")
    n, conv, rows = arm.n, arm.convention, arm.rows
    radii = _radii(arm)
    I4 = np.eye(4)
    PS = [_motion_and_rest(r, conv) for r in rows]
    shapes: list[list[_Cylinder]] = [[] for _ in range(n + 1)]  # in DH frame k (modified)
    body: list[list[_Cylinder]] = [[] for _ in range(n + 1)]  # in link<k>_body (standard)
    for i, row in enumerate(rows):  # row i + 1 of the table: joint i + 1
        k = i + 1
        r_hub, r_seg = radii[k], 0.9 * min(radii[i], radii[k])
        lo, hi = float(arm.q_min[i]), float(arm.q_max[i])
        if conv == "modified":
            # link i's tube to frame k: a_{k-1} along x_i, then d_k along z_k (R_x(alpha) z)
            corner = np.array([row.a, 0.0, 0.0])
            z_k = rot_x(row.alpha)[:3, 2]
            d_fixed = 0.0 if row.joint == "P" else row.d
            shapes[i] += _segment(np.zeros(3), corner, r_seg)
            shapes[i] += _segment(corner, corner + d_fixed * z_k, r_seg)
            if row.joint == "P":
                shapes[i].append(_along(corner, corner + 2.2 * r_hub * z_k, 1.2 * r_hub))  # sleeve
                shapes[k] += _slide(row, lo, hi, r_seg)
            else:
                shapes[k].append(_hub(r_hub))
        else:
            # link k's body (frame k-1 moved by q_k): d_k along z, then a_k along the new x
            P, S = PS[i]
            top = S[:3, 3] - row.a * S[:3, 0]  # the corner: S's origin less a along its x
            if row.joint == "P":
                shapes[i].append(_hub(1.2 * r_hub))  # the sleeve on frame k - 1's z
                # the rod from frame k - 1's origin (at the largest q) up to the corner
                z_from, z_to = sorted((-max(hi, 0.0), float(top[2])))
                if z_to - z_from > SNAP:
                    body[k].append(_hub(r_seg, z_from, z_to))
                body[k] += _segment(top, S[:3, 3], r_seg)
            else:
                shapes[i].append(_hub(r_hub))  # joint k turns about z of frame k - 1
                body[k] += _segment(np.zeros(3), top, r_seg)
                body[k] += _segment(top, S[:3, 3], r_seg)
    t = arm.tool[:3, 3]
    shapes[n] += _segment(np.zeros(3), t, 0.5 * radii[n])  # a stick to the tool point, if any
    if not shapes[n]:
        shapes[n].append(_hub(radii[n], 0.0, FLANGE_THICKNESS))  # the flange disc

    specs = [LinkSpec("base_link", None, None, "", I4, (), 0, I4, None)]
    specs.append(
        LinkSpec(
            "link0",
            "base_link",
            "base_joint",
            "fixed",
            arm.base,
            tuple(shapes[0]),
            0,
            I4,
            _GENERIC_COLOURS[0],
        )
    )
    for i, row in enumerate(rows):
        k = i + 1
        jtype = "prismatic" if row.joint == "P" else "revolute"
        limits = (float(arm.q_min[i]), float(arm.q_max[i]), GENERIC_VELOCITY[row.joint])
        colour = _GENERIC_COLOURS[1 + (k == n)]
        P, S = PS[i]
        if conv == "modified":
            specs.append(
                LinkSpec(
                    f"link{k}",
                    f"link{i}",
                    f"joint{k}",
                    jtype,
                    P,
                    tuple(shapes[k]),
                    k,
                    I4,
                    colour,
                    limits,
                )
            )
        else:
            specs.append(
                LinkSpec(
                    f"link{k}_body",
                    f"link{i}",
                    f"joint{k}",
                    jtype,
                    I4,
                    tuple(body[k]),
                    k,
                    inverse_transform(S),
                    colour,
                    limits,
                )
            )
            specs.append(
                LinkSpec(
                    f"link{k}",
                    f"link{k}_body",
                    f"link{k}_fixed",
                    "fixed",
                    S,
                    tuple(shapes[k]),
                    k,
                    I4,
                    colour,
                )
            )
    specs.append(LinkSpec("tool", f"link{n}", "tool_joint", "fixed", arm.tool, (), n + 1, I4, None))
    return specs


def _generic_urdf(arm, name: str, extra) -> str:
    specs = link_specs(arm)
    lines = [
        '<?xml version="1.0"?>',
        f"<!-- {name}: generated by labkit.kinematics.urdf from its {arm.convention} DH table "
        "(paper eq. 3's product).",
        "     Link frames are the DH frames: link0 .. link"
        f"{arm.n} = frames 0 .. {arm.n} (arm.fk_all), base_link = the world",
        "     (base_joint carries arm.base), tool = the tool frame (arm.fk_tool). -->",
        f'<robot name="{name}">',
    ]
    lines += [f'  <material name="{k}"><color rgba="{v}"/></material>' for k, v in _COLOURS.items()]
    for s in specs:
        if s.shapes:
            mass = LINK_DENSITY * sum(c.volume for c in s.shapes)
        else:
            mass = TOKEN_MASS
        lines += _link_xml(s.name, list(s.shapes), mass, s.colour)
    for s in specs[1:]:
        lines += [
            f'  <joint name="{s.joint_name}" type="{s.joint_type}">',
            f'    <parent link="{s.parent}"/>',
            f'    <child link="{s.name}"/>',
            f"    {_origin(s.T_parent_link)}",
        ]
        if s.joint_type != "fixed":
            lo, hi, vel = s.limits
            lines += [
                '    <axis xyz="0 0 1"/>',
                f'    <limit lower="{_num(lo)}" upper="{_num(hi)}" '
                f'effort="{_num(GENERIC_EFFORT, 6)}" velocity="{_num(vel)}"/>',
            ]
        lines.append("  </joint>")
    fragments = [extra] if isinstance(extra, str) else list(extra)
    for frag in fragments:
        lines += ["  " + ln if ln.strip() else ln for ln in str(frag).strip("\n").splitlines()]
    lines.append("</robot>")
    text = "\n".join(lines) + "\n"
    _check_tree(text)
    return text
