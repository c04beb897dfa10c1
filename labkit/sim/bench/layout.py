"""What the checks, the views and the controller know of the bench of section 4.1 (no PyBullet).

:class:`BenchLayout` is what a technician measures once and tells the controller (the pick area,
the bin, the home pose, the camera's datasheet); the other constants describe the bench itself
(the table, the bin's walls, where the camera really is) for the world
(:mod:`labkit.sim.bench.world`) and the 3D views. This module must not import PyBullet:
:mod:`labkit.checks` and :mod:`labkit.viz` import it instead of the world.

All positions in the robot base frame (frame 0, shoulder height), which stands ``PEDESTAL_HEIGHT``
above the table top.

>>> DEFAULT_LAYOUT.table_z == -PEDESTAL_HEIGHT and PICK_AREA == DEFAULT_LAYOUT.pick_area
True
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from labkit.kinematics.urdf import PEDESTAL_HEIGHT
from labkit.vision.camera import PinholeCamera, intrinsics_matrix

__all__ = [
    "BenchLayout",
    "DEFAULT_LAYOUT",
    "PICK_AREA",
    "GRASP_Z",
    "PEPPER_AXIS_HEIGHT",
    "TRUE_CAMERA_EYE",
    "TRUE_CAMERA_TARGET",
    "TABLE_HALF",
    "TABLE_CENTRE",
    "TABLE_RGBA",
    "BIN_THICKNESS",
]


@dataclass(frozen=True)
class BenchLayout:
    """What the controller is told about the bench (the set-up, not the objects on it).

    All positions in the robot base frame (frame 0). A technician measures these once; the camera's
    pose is *not* among them: the rig calibrates it.
    """

    table_z: float = -PEDESTAL_HEIGHT
    #: (x0, x1, y0, y1) of the area where produce lies.
    pick_area: tuple[float, float, float, float] = (0.24, 0.52, -0.18, 0.18)
    #: Centre (x, y) of the bin's opening, its inner half size and wall height.
    bin_centre: tuple[float, float] = (0.06, 0.40)
    bin_half: float = 0.10
    bin_wall: float = 0.07
    #: Joint values of the home pose: arm raised over its base, clear of the camera's view of the
    #: area.
    home_q: tuple[float, ...] = (0.0, 1.75, 1.9, 0.0, 1.1, 0.0)
    #: Camera image size and vertical field of view (the "datasheet").
    image_size: tuple[int, int] = (640, 480)
    fov_deg: float = 50.0

    @property
    def home(self) -> np.ndarray:
        return np.asarray(self.home_q, dtype=np.float64)

    def datasheet_camera(self) -> PinholeCamera:
        """The camera's intrinsics as its datasheet gives them (ideal pinhole)."""
        w, h = self.image_size
        f = 0.5 * h / np.tan(np.radians(self.fov_deg) / 2)
        return PinholeCamera(intrinsics_matrix(f, f, (w - 1) / 2, (h - 1) / 2), w, h)


DEFAULT_LAYOUT = BenchLayout()

#: Where the camera really is, in the base frame: 0.95 m above the table over the pick area,
#: tilted a little towards the robot (ground truth; the controller must calibrate it).
TRUE_CAMERA_EYE = (0.42, 0.02, 0.95 - PEDESTAL_HEIGHT)
TRUE_CAMERA_TARGET = (0.36, 0.06, -PEDESTAL_HEIGHT)


#: The table: 1.0 x 1.1 m, its top at z = 0 in the world frame, and its colour.
TABLE_HALF = (0.5, 0.55, 0.02)
TABLE_CENTRE = (0.35, 0.05, -0.02)
TABLE_RGBA = (0.78, 0.76, 0.72, 1.0)
#: Thickness (m) of the bin's walls and floor.
BIN_THICKNESS = 0.006
#: Height of a lying pepper's axis above the table (m): the plane the centroid is mapped to.
PEPPER_AXIS_HEIGHT = 0.028
#: The default bench's pick area (x0, x1, y0, y1) and the height (base frame z) of a lying
#: pepper's axis there: where a grasp closes.
PICK_AREA = DEFAULT_LAYOUT.pick_area
GRASP_Z = DEFAULT_LAYOUT.table_z + PEPPER_AXIS_HEIGHT
