r"""Solids of the scene, as meshcat objects: the arm from its DH table, the hand, triads, labels.

The arm's solids are those of its URDF (:mod:`labkit.kinematics.urdf`): a hub along each joint
axis :math:`z_i` and tubes along each DH segment :math:`a_i` (along :math:`x_i`) and
:math:`d_{i+1}` (along :math:`R_x(\alpha_i) z`), each fixed in its link's DH frame :math:`i`, so
that posing the arm is setting frame :math:`i` to :math:`{}^0T_i` (paper eq. 3). The simulated
rig, the URDF and these views therefore show the same arm. Any other
:class:`~labkit.kinematics.SerialArm` is drawn from its own table the same way (frames 0 .. n
of ``arm.fk_all``, then the tool frame n + 1), the first row's segment included, with no
pedestal and no gripper: those are the seed arm's (:func:`has_rig_parts`).

meshcat draws cylinders along their local y axis (three.js); a URDF cylinder runs along z. One
quarter turn about x, :func:`meshcat_from_urdf_cylinder`, converts, once.

Examples
--------
>>> from labkit.kinematics import SEED_ARM
>>> parts = arm_parts(SEED_ARM)
>>> sorted({p.frame for p in parts})
[0, 1, 2, 3, 4, 5, 6, 7]
>>> [p.name for p in parts if p.frame == 7]
['palm', 'marker_stalk', 'marker']
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from labkit.errors import ConfigurationError
from labkit.kinematics.dh import pose_from_rotation_translation, trans
from labkit.kinematics.urdf import matrix_from_rpy
from labkit.viz._meshcat import g

__all__ = [
    "Part",
    "arm_parts",
    "finger_offsets",
    "meshcat_from_urdf_cylinder",
    "material",
    "text_label",
    "colour_from_rgba",
    "ARM_COLOURS",
    "TRIAD_SCALE",
    "N_FRAMES",
    "finger_box_size",
    "n_frames",
    "has_rig_parts",
]

#: Frames 0 (base) .. 6 (flange) and 7 (tool) of paper eq. (3).
N_FRAMES = 8
#: Length (m) of the axes of a frame's triad.
TRIAD_SCALE = 0.06
#: Colours (0xRRGGBB) of base_link, link1 .. link6 and the hand, as in the URDF.
ARM_COLOURS = (0x5A5C61, 0xED731F, 0xED731F, 0xED731F, 0x262629, 0xED731F, 0x262629, 0x383A40)
MARKER_COLOUR = 0x1440F2
#: Labels are drawn after everything else (three.js renderOrder), so ghosts do not veil them.
LABEL_RENDER_ORDER = 10
#: A quarter turn about x, T_UM: takes meshcat's cylinder axis (y) to URDF's (z).
_T_UM = np.array([[1.0, 0, 0, 0], [0, 0, -1.0, 0], [0, 1.0, 0, 0], [0, 0, 0, 1.0]])


@dataclass(frozen=True)
class Part:
    """One solid of the arm, fixed in DH frame ``frame`` (its link frame L) at pose ``T_LP`` (the
    part's frame P in L).

    ``kind`` is ``"cylinder"`` (``size = (length, radius)``, axis along the part's z),
    ``"box"`` (``size`` = full lengths x, y, z) or ``"sphere"`` (``size = (radius,)``).
    """

    name: str
    frame: int
    kind: str
    size: tuple
    T_LP: np.ndarray
    colour: int

    def geometry(self):
        """The meshcat geometry (in the part's own frame; see :meth:`meshcat_pose`)."""
        if self.kind == "cylinder":
            return g.Cylinder(float(self.size[0]), float(self.size[1]))
        if self.kind == "box":
            return g.Box([float(s) for s in self.size])
        return g.Sphere(float(self.size[0]))

    def meshcat_pose(self) -> np.ndarray:
        """Pose of the meshcat object in its frame (cylinders turned from z to meshcat's y)."""
        return meshcat_from_urdf_cylinder(self.T_LP) if self.kind == "cylinder" else self.T_LP


def meshcat_from_urdf_cylinder(T_AU) -> np.ndarray:
    """The pose ``T_AM`` to give a meshcat cylinder M (axis y) in a frame A so it lies like a URDF
    cylinder U (axis z) at ``T_AU``: ``T_AM = T_AU @ T_UM``, a quarter turn about x.

    >>> import numpy as np
    >>> T = meshcat_from_urdf_cylinder(np.eye(4))
    >>> (T[:3, :3] @ [0.0, 1.0, 0.0]).round(12) + 0.0
    array([0., 0., 1.])
    """
    return np.asarray(T_AU, dtype=np.float64) @ _T_UM


def _pose(xyz, rpy) -> np.ndarray:
    """A URDF ``<origin xyz rpy>`` as a pose."""
    return pose_from_rotation_translation(matrix_from_rpy(rpy), xyz)


def has_rig_parts(arm) -> bool:
    """True for the seed arm's family (:class:`~labkit.kinematics.Arm`), which stands on the
    rig's pedestal and carries the kit's gripper; False for any other arm.

    >>> from labkit.kinematics import SEED_ARM
    >>> has_rig_parts(SEED_ARM)
    True
    """
    from labkit.kinematics.urdf import _is_seed_family

    return _is_seed_family(arm)


def n_frames(arm) -> int:
    """Number of frames a view poses: DH frames 0 .. n and the tool frame (:data:`N_FRAMES` for
    the seed arm).

    >>> from labkit.kinematics import SEED_ARM
    >>> n_frames(SEED_ARM)
    8
    """
    return N_FRAMES if has_rig_parts(arm) else arm.n + 2


#: Colours (0xRRGGBB) of the URDF's material names, for another arm's solids.
_MATERIAL_COLOURS = {"grey": 0x5A5C61, "orange": 0xED731F, "dark": 0x262629}


def arm_parts(arm, pedestal: bool | None = None, hand: bool | None = None) -> list[Part]:
    """The arm's solids, each in its DH frame: pedestal (frame 0), links 1-6, the hand (frame 7)
    for the seed arm; links 0 .. n for any other arm.

    Parameters
    ----------
    arm : labkit.kinematics.SerialArm
    pedestal : bool, optional
        The pedestal below frame 0 (:data:`labkit.kinematics.urdf.PEDESTAL_HEIGHT` tall);
        default: if the arm has one (:func:`has_rig_parts`).
    hand : bool, optional
        The gripper's palm and calibration marker on the tool frame (the fingers move on their own:
        :func:`finger_offsets`); default: if the arm has one.

    Returns
    -------
    list of Part

    Raises
    ------
    labkit.errors.ConfigurationError
        If ``pedestal`` or ``hand`` is asked of an arm that has none.

    Examples
    --------
    >>> from labkit.kinematics import SerialArm
    >>> arm = SerialArm.from_dh([dict(a=0.0, alpha=0.0, d=0.3), dict(a=0.4, alpha=0.0, d=0.0)])
    >>> sorted({p.frame for p in arm_parts(arm)}), [p.name for p in arm_parts(arm)][0]
    ([0, 1, 2], 'link0_0')
    """
    if not has_rig_parts(arm):
        return _generic_parts(arm, pedestal, hand)
    pedestal = True if pedestal is None else bool(pedestal)
    hand = True if hand is None else bool(hand)
    from labkit.kinematics.urdf import PEDESTAL_HEIGHT, _link_shapes

    out = []
    for i, shapes in enumerate(_link_shapes(arm, PEDESTAL_HEIGHT)):
        if i == 0 and not pedestal:
            continue
        for k, s in enumerate(shapes):
            out.append(
                Part(
                    f"link{i}_{k}" if i else f"pedestal_{k}",
                    i,
                    "cylinder",
                    (s.length, s.radius),
                    _pose(s.xyz, s.rpy),
                    ARM_COLOURS[i],
                )
            )
    if hand:
        from labkit.sim.bench.gripper import (
            MARKER_IN_TOOL,
            MARKER_RADIUS,
            PALM_BEHIND_TCP,
            PALM_HALF,
        )

        c = ARM_COLOURS[7]
        out.append(
            Part("palm", 7, "box", tuple(2 * np.array(PALM_HALF)), trans(z=-PALM_BEHIND_TCP), c)
        )
        stalk = MARKER_IN_TOOL[0] - PALM_HALF[0]
        T_7S = trans(PALM_HALF[0] + stalk / 2, 0.0, MARKER_IN_TOOL[2]) @ _pose(
            [0, 0, 0], [0, math.pi / 2, 0]
        )
        out.append(Part("marker_stalk", 7, "cylinder", (stalk, 0.004), T_7S, c))
        out.append(
            Part("marker", 7, "sphere", (MARKER_RADIUS,), trans(*MARKER_IN_TOOL), MARKER_COLOUR)
        )
    return out


def _generic_parts(arm, pedestal, hand) -> list[Part]:
    """The solids of :func:`labkit.kinematics.urdf.link_specs`, each moved into its DH frame."""
    from labkit.kinematics.urdf import link_specs

    for what, flag in (("pedestal", pedestal), ("hand", hand)):
        if flag:
            raise ConfigurationError(
                f"{arm.name} has no {what}: only the seed arm's family has the rig's pedestal "
                "and gripper; leave it out"
            )
    out = []
    for spec in link_specs(arm):
        for k, s in enumerate(spec.shapes):
            out.append(
                Part(
                    f"{spec.name}_{k}",
                    spec.frame,
                    "cylinder",
                    (s.length, s.radius),
                    spec.T_frame_link @ _pose(s.xyz, s.rpy),
                    _MATERIAL_COLOURS[spec.colour],
                )
            )
    return out


def finger_offsets(openings) -> np.ndarray:
    """Poses ``T_7F`` of the left (+y) and right finger boxes in the tool frame for finger openings
    ``s`` (m), shape (..., 2) -> (..., 2, 4, 4), as the rig's gripper URDF places them.

    >>> import numpy as np
    >>> T = finger_offsets([0.0, 0.0])
    >>> from labkit.sim.bench.gripper import FINGER_HALF
    >>> bool(np.isclose(T[0, 1, 3], FINGER_HALF[1])), bool(np.isclose(T[1, 1, 3], -FINGER_HALF[1]))
    (True, True)
    """
    from labkit.sim.bench.gripper import (
        FINGER_HALF,
        FINGERTIP_BEYOND_TCP,
        PALM_BEHIND_TCP,
        PALM_HALF,
    )

    s = np.asarray(openings, dtype=np.float64)
    if s.shape[-1:] != (2,):
        raise ConfigurationError(f"expected finger openings of shape (..., 2), got {s.shape}")
    z_from, z_to = -PALM_BEHIND_TCP + PALM_HALF[2], FINGERTIP_BEYOND_TCP
    T = np.broadcast_to(np.eye(4), s.shape + (4, 4)).copy()
    T[..., 0, 1, 3] = s[..., 0] + FINGER_HALF[1]
    T[..., 1, 1, 3] = -(s[..., 1] + FINGER_HALF[1])
    T[..., 2, 3] = (z_from + z_to) / 2
    return T


def finger_box_size() -> tuple[float, float, float]:
    """Full x, y, z lengths (m) of a finger box."""
    from labkit.sim.bench.gripper import (
        FINGER_HALF,
        FINGERTIP_BEYOND_TCP,
        PALM_BEHIND_TCP,
        PALM_HALF,
    )

    return (
        2 * FINGER_HALF[0],
        2 * FINGER_HALF[1],
        FINGERTIP_BEYOND_TCP + PALM_BEHIND_TCP - PALM_HALF[2],
    )


def colour_from_rgba(rgba) -> tuple[int, float]:
    """``(0xRRGGBB, opacity)`` from an RGBA tuple of floats in [0, 1].

    >>> colour_from_rgba((1.0, 0.5, 0.0, 1.0)) == (0xFF8000, 1.0)
    True
    """
    r, g, b, a = (float(np.clip(v, 0.0, 1.0)) for v in rgba)
    return (round(r * 255) << 16) | (round(g * 255) << 8) | round(b * 255), a


def material(colour: int, opacity: float = 1.0):
    """A shaded meshcat material; ``opacity < 1`` makes a ghost."""
    return g.MeshLambertMaterial(
        color=int(colour), opacity=float(opacity), transparent=opacity < 1.0
    )


class _SpriteMaterial(g.Material):
    """A three.js SpriteMaterial (always faces the viewer) showing a texture."""

    def __init__(self, texture, colour: int = 0xFFFFFF):
        super().__init__()
        self.texture, self.colour = texture, colour

    def lower(self, object_data):
        return {
            "uuid": self.uuid,
            "type": "SpriteMaterial",
            "color": self.colour,
            "transparent": True,
            "depthTest": False,
            "map": self.texture.lower_in_object(object_data),
        }


class _Sprite(g.Object):
    """A three.js Sprite: a unit square facing the viewer, scaled to ``height``."""

    _type = "Sprite"

    def __init__(self, material, height: float):
        super().__init__(g.Box([1.0, 1.0, 1.0]), material)
        self.height = float(height)

    def lower(self):
        data = super().lower()
        h = self.height
        data["object"]["matrix"] = [h, 0, 0, 0, 0, h, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]
        data["object"]["renderOrder"] = LABEL_RENDER_ORDER  # after the (transparent) ghosts: on top
        return data


def text_label(text: str, height: float = 0.08, font_size: int = 48):
    """A text label, a sprite that always faces the viewer, ``height`` metres tall, for
    ``set_object``.

    The text is drawn by meshcat's ``_text`` texture (black, centred on a 256 x 256 canvas).

    >>> label = text_label("front/elbow+/noflip")
    >>> obj = label.lower()["object"]
    >>> obj["type"], label.lower()["materials"][0]["type"]
    ('Sprite', 'SpriteMaterial')
    """
    tex = g.GenericTexture(
        {"type": "_text", "text": str(text), "font_size": int(font_size), "font_face": "sans-serif"}
    )
    return _Sprite(_SpriteMaterial(tex), height)
