"""What the controller, the checks and the views know of the greenhouse of section 3 (no PyBullet).

The picking robot's drawings and datasheets (:class:`GreenhouseLayout`: the gantry's axis ranges,
the stereo pair on the carriage, the pruner's blade and stroke), the cameras' orientation on the
carriage (:data:`R_GC`), the plant's colour and what the vision takes for it (:data:`PLANT_HSV`),
and the description of a scene (:class:`GreenhouseScene`, drawn by :func:`sample_scene`): what
the world (:mod:`labkit.sim.greenhouse.world`) builds and what the 3D views draw. This module must
not import PyBullet.

Frames. World: the floor is ``z = 0``, x points from the gantry towards the plant (depth), y to the
left seen from the gantry, z up. The *gantry frame* G is the world translated to the carriage's
reference point at zero axes (:attr:`GreenhouseLayout.gantry_origin`).

>>> DEFAULT_GREENHOUSE.in_range(DEFAULT_GREENHOUSE.home)
True
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from labkit._validate import as_seed
from labkit.errors import ConfigurationError
from labkit.sim.produce import CATALOGUE, TARGETS, ProduceSpec
from labkit.vision.camera import PinholeCamera, intrinsics_matrix
from labkit.vision.preprocess import HSVRange

__all__ = [
    "GreenhouseLayout",
    "DEFAULT_GREENHOUSE",
    "HangingPepper",
    "Leaf",
    "GreenhouseScene",
    "sample_scene",
    "R_GC",
    "PLANT_RGBA",
    "PLANT_HSV",
]

#: Rotation of a camera on the carriage (OpenCV frame: x right, y down, z forward) in the gantry
#: frame: the cameras look along +x (towards the plant) with +z up.
R_GC = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])

#: The plant's colour (leaves, main stem, branches, peduncles): grey-green, saturation ~65/255.
PLANT_RGBA = (0.36, 0.46, 0.34, 1.0)
#: What the controller's vision takes for plant (leaf) pixels.
PLANT_HSV = (HSVRange((35, 25, 30), (95, 79, 230)),)


@dataclass(frozen=True)
class GreenhouseLayout:
    """What the controller is told about the picking robot (its drawings and datasheets).

    Lengths in metres, in the gantry frame G (see the module docstring). The plant, its peppers and
    its leaves are *not* part of the layout: the cameras find them.
    """

    #: World position of the carriage's reference point at zero axes.
    gantry_origin: tuple[float, float, float] = (0.0, 0.0, 0.80)
    #: Axis ranges: depth 180 mm, horizontal 230 mm, vertical 180 mm (section 3.2).
    x_range: tuple[float, float] = (0.0, 0.18)
    y_range: tuple[float, float] = (-0.115, 0.115)
    z_range: tuple[float, float] = (0.0, 0.18)
    home_axes: tuple[float, float, float] = (0.0, 0.0, 0.09)
    #: Camera centres on the carriage (left, right): a parallel pair 80 mm apart along y.
    left_camera: tuple[float, float, float] = (0.0, 0.04, 0.0)
    baseline: float = 0.08
    #: The pruner's blade point (the notch of its jaws) on the carriage with the stroke retracted.
    blade_rest: tuple[float, float, float] = (0.08, 0.0, 0.07)
    #: The picking device's forward stroke (section 3.2: 80 mm).
    stroke: float = 0.08
    #: Camera image size and vertical field of view (the datasheet).
    image_size: tuple[int, int] = (320, 240)
    fov_deg: float = 70.0
    #: Axis speed and acceleration limits (m/s, m/s^2), and the stroke's.
    axis_v_max: float = 0.15
    axis_a_max: float = 0.6
    stroke_v_max: float = 0.12
    stroke_a_max: float = 0.8

    @property
    def home(self) -> np.ndarray:
        return np.asarray(self.home_axes, dtype=np.float64)

    @property
    def ranges(self) -> np.ndarray:
        """(3, 2) array of (low, high) per axis x, y, z."""
        return np.array([self.x_range, self.y_range, self.z_range], dtype=np.float64)

    @property
    def right_camera(self) -> np.ndarray:
        return np.asarray(self.left_camera) + R_GC @ np.array([self.baseline, 0.0, 0.0])

    @property
    def blade_extended(self) -> np.ndarray:
        """The blade point on the carriage at the end of the forward stroke."""
        return np.asarray(self.blade_rest, dtype=np.float64) + np.array([self.stroke, 0.0, 0.0])

    def datasheet_camera(self) -> PinholeCamera:
        """Both cameras' intrinsics (identical, ideal pinhole)."""
        w, h = self.image_size
        f = 0.5 * h / np.tan(np.radians(self.fov_deg) / 2)
        return PinholeCamera(intrinsics_matrix(f, f, (w - 1) / 2, (h - 1) / 2), w, h)

    def in_range(self, axes, margin: float = 0.0) -> bool:
        a = np.asarray(axes, dtype=np.float64)
        r = self.ranges
        return bool(np.all(a >= r[:, 0] - margin) and np.all(a <= r[:, 1] + margin))


DEFAULT_GREENHOUSE = GreenhouseLayout()


# -- scenes ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class HangingPepper:
    """A pepper as the scenario hangs it (ground truth).

    ``branch`` is the world point where its peduncle meets the plant; the peduncle runs straight
    down ``peduncle`` metres to the pepper's shoulder, and the pepper (a capsule of ``radius`` and
    cylinder ``length``, long axis vertical) hangs below it.
    """

    spec: ProduceSpec
    branch: tuple[float, float, float]
    peduncle: float
    radius: float
    length: float

    @property
    def colour(self) -> str:
        return self.spec.name.split("_")[0]

    @property
    def centre(self) -> np.ndarray:
        bx, by, bz = self.branch
        return np.array([bx, by, bz - self.peduncle - self.radius - 0.5 * self.length])

    @property
    def half_height(self) -> float:
        """Centre to the top of the pepper (m)."""
        return self.radius + 0.5 * self.length


@dataclass(frozen=True)
class Leaf:
    """A leaf (a thin disc, visual only: leaves are soft, the cutter pushes through them)."""

    centre: tuple[float, float, float]
    radius: float
    #: Tilt of the disc's normal away from the x axis (rad): about z, then about y.
    yaw: float
    pitch: float


@dataclass(frozen=True)
class GreenhouseScene:
    """One seeded scene: the plant's position (its main stem at ``(plant_x, 0)``), peppers and
    leaves."""

    plant_x: float
    peppers: tuple[HangingPepper, ...]
    leaves: tuple[Leaf, ...]


#: Scene sampling: peppers per plant, leaves per plant.
N_PEPPERS = (2, 4)
N_LEAVES = (0, 2)
#: The peppers hang this far (m) in front of the main stem.
PEPPER_STANDOFF = (0.045, 0.06)
PEDUNCLE_LENGTH = (0.025, 0.040)
#: Two peppers are apart in y by at least this (m) unless one hangs well above the other.
MIN_SIDE_GAP = 0.08
MIN_VERTICAL_GAP = 0.19


def sample_scene(
    seed: int, layout: GreenhouseLayout = DEFAULT_GREENHOUSE, max_tries: int = 200
) -> GreenhouseScene:
    """A seeded plant: 2-4 peppers whose stems lie mostly, not always, inside the gantry's reach.

    The cuttable middle of each peduncle is drawn from a box a little larger than the reach of the
    blade at the end of its stroke (axis ranges plus the blade's offset), so now and then a pepper
    hangs out of reach; each leaf hangs 1.5-4 cm in front of a random pepper, 2.5-7 cm to one side
    of its axis (over its flank or beside it), at a random height.

    >>> s = sample_scene(3)
    >>> 2 <= len(s.peppers) <= 4 and s == sample_scene(3)
    True
    """
    rng = np.random.default_rng([as_seed(seed), 61])
    L = layout
    g = np.asarray(L.gantry_origin) + L.blade_extended  # blade point in the world at zero axes
    reach = L.ranges + g[:, None]
    n = int(rng.integers(N_PEPPERS[0], N_PEPPERS[1] + 1))
    standoff = float(rng.uniform(*PEPPER_STANDOFF))
    # the plant's distance: the peppers' depth lies in the reach +- 1 cm, now and then beyond
    stem_x = float(rng.uniform(reach[0, 0] - 0.01, reach[0, 1] + 0.012))
    plant_x = stem_x + standoff
    peppers: list[HangingPepper] = []
    for _ in range(max_tries):
        if len(peppers) == n:
            break
        spec = CATALOGUE[TARGETS[int(rng.integers(len(TARGETS)))]]
        j = 1.0 + spec.size_jitter * rng.uniform(-1.0, 1.0, size=2)
        r, ln = spec.radius * j[0], spec.length * j[1]
        ped = float(rng.uniform(*PEDUNCLE_LENGTH))
        cut_y = float(rng.uniform(reach[1, 0] - 0.02, reach[1, 1] + 0.02))
        cut_z = float(rng.uniform(reach[2, 0] - 0.012, reach[2, 1] + 0.012))
        x = stem_x + float(rng.uniform(-0.008, 0.008))
        branch = (x, cut_y, cut_z + 0.5 * ped)
        cand = HangingPepper(spec, branch, ped, float(r), float(ln))
        if all(
            abs(cand.branch[1] - p.branch[1]) >= MIN_SIDE_GAP
            or abs(cand.branch[2] - p.branch[2]) >= MIN_VERTICAL_GAP
            for p in peppers
        ):
            peppers.append(cand)
    if not peppers:
        raise ConfigurationError("could not hang a single pepper; check the layout's ranges")
    leaves = []
    for _ in range(int(rng.integers(N_LEAVES[0], N_LEAVES[1] + 1))):
        p = peppers[int(rng.integers(len(peppers)))]
        c = p.centre
        gap = float(rng.uniform(0.015, 0.04))
        oy = float(
            rng.choice([-1.0, 1.0]) * rng.uniform(0.025, 0.07)
        )  # mostly beside it, over its flank
        oz = float(rng.uniform(-0.8, 0.8)) * p.half_height
        leaves.append(
            Leaf(
                (c[0] - p.radius - gap, c[1] + oy, c[2] + oz),
                float(rng.uniform(0.025, 0.04)),
                float(rng.uniform(-0.5, 0.5)),
                float(rng.uniform(-0.5, 0.5)),
            )
        )
    return GreenhouseScene(plant_x, tuple(peppers), tuple(leaves))
