"""The greenhouse rows in PyBullet (ground truth), the mobile base on its wheels, and its lidar.

Section 1.2's mobile platform: a differential-drive base of the paper's size (section 3.2: about
1000 mm along the row, 550 mm across, 1400 mm high) carrying the greenhouse scenario's gantry,
its two cameras and the pruner (drawn as boxes here), and a 2D lidar. Two objects with different
rights, as in the other scenarios:

:class:`RowWorld`
    The simulated greenhouse (ground truth): the rows of :func:`~.layout.sample_row_scene`, the
    people walking, the base's true pose and its wheels' true radius, track and slip
    (:class:`WheelModel`), and the lidar's rays (PyBullet's batched ray test,
    ``rayTestBatch``, against every collision shape: the boxes' surfaces as triangle meshes,
    the cylinders and the people as themselves; the base itself has none, so the beams leave
    it freely, as they do through a real scanner's window).
:class:`RowIO`
    The controller's only window: a twist command (forward speed, turn rate) per control tick,
    the wheel encoders' counts, the lidar's scans (10 Hz) and the clock. No pose, no map.

The base is kinematic: each tick the commanded twist is clipped to the datasheet's speed limits
and rate-limited to its accelerations, turned into wheel speeds, and the true pose moves by what
the wheels really did on the floor -- their true radius (a little off the datasheet's), their true
track, less their slip (a slowly wandering fraction, more when accelerating) -- along an exact arc.
The encoders count the wheels' turning (ticks of :attr:`DiffDriveSpec.ticks_per_rev`), which is
what the odometry (:mod:`labkit.mobile.odometry`) adds up; so the odometry drifts as a real one
does. There are no physics wheels and nothing is stepped: the base does not push things (it must
not touch them at all; the safety field of the next step sees to that).

The scan is taken at one instant (no motion distortion; a real scanner's 0.1 s sweep at
0.5 m/s smears 5 cm and is de-skewed with odometry -- not modelled yet).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from itertools import chain
from operator import itemgetter

import numpy as np

from labkit._validate import as_seed
from labkit.errors import ConfigurationError
from labkit.kinematics.rotations import wrap_angle
from labkit.mobile.lidar import DEFAULT_LIDAR, LidarSpec, Scan, measure
from labkit.mobile.odometry import DEFAULT_BASE, DiffDriveSpec
from labkit.mobile.se2 import compose
from labkit.sim.client import Simulation, pybullet
from labkit.sim.greenhouse.layout import PLANT_RGBA
from labkit.sim.row.layout import RowScene

__all__ = ["WheelModel", "RowWorld", "RowIO", "CONTROL_DT"]

#: Control tick (s): 50 Hz; the lidar sweeps every fifth tick.
CONTROL_DT = 0.02
#: Leaves are thin discs (m).
LEAF_THICKNESS = 0.005
#: Shapes PyBullet puts in one compound body (``createCollisionShapeArray`` silently drops the
#: rest: its MAX_COMPOUND_COLLISION_SHAPES); the world splits larger groups.
MAX_COMPOUND_SHAPES = 16
#: Boxes in one of the lidar's triangle meshes (well inside PyBullet's limit on a mesh's
#: vertices; a larger greenhouse gets several meshes per kind).
MAX_MESH_BOXES = 256
#: Bullet's threads for the lidar's batched rays: one per core this process may use.
RAY_THREADS = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
#: The fields of one ``rayTestBatch`` hit (object id, link, hit fraction, position, normal) the
#: scan reads, as C-level getters (the unpacking runs without a Python frame per beam).
_UID, _FRACTION, _NORMAL = itemgetter(0), itemgetter(2), itemgetter(4)
#: Floor colour (concrete paths).
FLOOR_RGBA = (0.58, 0.57, 0.54, 1.0)


@dataclass(frozen=True)
class WheelModel:
    """The truth of the wheels on the floor (per seed): how far they are from the datasheet.

    Attributes
    ----------
    radius_sd, track_sd : float
        Relative spread of each wheel's true radius and of the true track about the datasheet's.
    slip_mean, slip_sd : float
        Longitudinal slip: the share of a wheel's turning that does not move it over the floor,
        a slowly wandering random walk (correlation ``slip_rho`` per tick) about ``slip_mean``.
    slip_per_accel : float
        Extra slip per m/s^2 of the wheel's acceleration.
    """

    radius_sd: float = 0.002
    track_sd: float = 0.005
    slip_mean: float = 0.004
    slip_sd: float = 0.003
    slip_rho: float = 0.98
    slip_per_accel: float = 0.01


#: The 12 triangles of a box's 6 faces, as indices into its 8 corners (corner ``k``: bit 0 the
#: sign along x, bit 1 along y, bit 2 along z), wound counter-clockwise seen from outside.
BOX_TRIANGLES = np.array(
    [[0, 2, 3], [0, 3, 1], [4, 5, 7], [4, 7, 6],  # bottom (-z), top (+z)
     [0, 1, 5], [0, 5, 4], [2, 6, 7], [2, 7, 3],  # -y, +y
     [0, 4, 6], [0, 6, 2], [1, 3, 7], [1, 7, 5]],  # -x, +x
    dtype=np.int64,
)  # fmt: skip


def box_triangles(centres, half_extents, z_ranges, yaws) -> tuple[np.ndarray, np.ndarray]:
    """The surfaces of boxes as one triangle mesh.

    Parameters
    ----------
    centres, half_extents : array_like, (B, 2)
        Each box's centre and half extents (x, y) in W before its yaw.
    z_ranges : array_like, (B, 2)
        Bottom and top of each box.
    yaws : array_like, (B,)
        Each box's turn about z.

    Returns
    -------
    vertices : ndarray, (8 B, 3)
    triangles : ndarray, (12 B, 3)
        Indices into ``vertices``, outward normals by the right-hand rule.

    >>> v, t = box_triangles([[0.0, 0.0]], [[1.0, 0.5]], [[0.0, 2.0]], [0.0])
    >>> v.shape, t.shape, v.min(axis=0).tolist(), v.max(axis=0).tolist()
    ((8, 3), (12, 3), [-1.0, -0.5, 0.0], [1.0, 0.5, 2.0])
    """
    c = np.asarray(centres, dtype=np.float64).reshape(-1, 2)
    h = np.asarray(half_extents, dtype=np.float64).reshape(-1, 2)
    z = np.asarray(z_ranges, dtype=np.float64).reshape(-1, 2)
    yaw = np.asarray(yaws, dtype=np.float64).reshape(-1)
    k = np.arange(8)
    sx, sy, top = 2.0 * (k & 1) - 1.0, 2.0 * ((k >> 1) & 1) - 1.0, (k >> 2) & 1
    lx, ly = sx[None] * h[:, :1], sy[None] * h[:, 1:]  # (B, 8)
    cs, sn = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
    vertices = np.stack(
        [c[:, :1] + cs * lx - sn * ly, c[:, 1:] + sn * lx + cs * ly, z[:, top]], axis=-1
    ).reshape(-1, 3)
    triangles = (BOX_TRIANGLES[None] + 8 * np.arange(len(c))[:, None, None]).reshape(-1, 3)
    return vertices, triangles


@dataclass
class RowWorld:
    """The simulated greenhouse rows and the base in them (ground truth).

    Parameters
    ----------
    scene : RowScene
    base : DiffDriveSpec
        The base's datasheet (the truth differs from it by :attr:`wheels`).
    lidar : LidarSpec
    wheels : WheelModel
    noise_seed : int or None
        Seeds the wheels' truth, the slip and the lidar's noise (default: the scene's seed).
    start : (x, y, theta) or None
        The base's true pose at the start (default: the dock).
    gui : bool
    """

    scene: RowScene
    base: DiffDriveSpec = DEFAULT_BASE
    lidar: LidarSpec = DEFAULT_LIDAR
    wheels: WheelModel = WheelModel()
    noise_seed: int | None = None
    start: tuple | None = None
    gui: bool = False
    sim: Simulation = field(init=False)

    def __post_init__(self):
        seed = self.scene.seed if self.noise_seed is None else as_seed(self.noise_seed)
        self.rng = np.random.default_rng([seed, 401])
        self.lidar_rng = np.random.default_rng([seed, 402])
        W = self.wheels
        self.true_radius = self.base.wheel_radius * (
            1.0 + W.radius_sd * self.rng.standard_normal(2)
        )
        self.true_track = self.base.track * (1.0 + W.track_sd * float(self.rng.standard_normal()))
        self.slip = np.full(2, W.slip_mean)
        self.pose = np.asarray(self.scene.dock if self.start is None else self.start, float).copy()
        self.twist = np.zeros(2)  # (v, w) after the limits
        self.wheel_angle = np.zeros(2)  # true turning of each wheel (rad)
        self.time = 0.0
        self.distance = 0.0
        self.sim = Simulation(gui=self.gui)
        self._build()

    # -- building ---------------------------------------------------------------------------
    def _build(self) -> None:
        p = self.sim.p
        p.setGravity(0, 0, 0)
        x0, y0, x1, y1 = self.scene.layout.interior
        half = [0.5 * (x1 - x0) + 0.5, 0.5 * (y1 - y0) + 0.5, 0.005]
        p.createMultiBody(
            0, -1, p.createVisualShape(pybullet.GEOM_BOX, halfExtents=half, rgbaColor=FLOOR_RGBA),
            [0.5 * (x0 + x1), 0.5 * (y0 + y1), -0.005],
        )  # fmt: skip
        self.reflectivity: dict[int, float] = {}
        #: The boxes' compound bodies (the contacts' shapes, hidden from the rays) and the
        #: triangle meshes the rays see instead.
        self.box_compounds: list[int] = []
        self.scan_meshes: list[int] = []
        kinds = dict.fromkeys(s.kind for s in self.scene.solids)
        # Per kind: compound bodies (one broadphase entry each, not 300 bodies); the boxes'
        # compounds serve the contacts only (hidden from the rays by their collision filter),
        # the rays see the boxes' triangle meshes instead; cylinders serve both.
        for kind in kinds:
            group = [s for s in self.scene.solids if s.kind == kind]
            boxes = [s for s in group if s.shape == "box"]
            for shapes, seen in ((boxes, False), ([s for s in group if s.shape != "box"], True)):
                for k in range(0, len(shapes), MAX_COMPOUND_SHAPES):
                    part = shapes[k : k + MAX_COMPOUND_SHAPES]
                    body = self._compound(part)
                    if seen:
                        self.reflectivity[body] = part[0].reflectivity
                    else:
                        self.sim.p.setCollisionFilterGroupMask(body, -1, 0, 0)
                        self.box_compounds.append(body)
            for k in range(0, len(boxes), MAX_MESH_BOXES):
                part = boxes[k : k + MAX_MESH_BOXES]
                self.scan_meshes.append(self._scan_mesh(part))
                self.reflectivity[self.scan_meshes[-1]] = part[0].reflectivity
            for s in group:
                self._visual(s)
        for plant in self.scene.plants:
            self._plant(plant)
        self.people_bodies = []
        for person in self.scene.people:
            col = p.createCollisionShape(
                pybullet.GEOM_CYLINDER, radius=person.radius, height=person.height
            )
            vis = p.createVisualShape(
                pybullet.GEOM_CYLINDER, radius=person.radius, length=person.height,
                rgbaColor=[person.reflectivity, 0.3, 0.3, 1.0],
            )  # fmt: skip
            c = person.position(0.0)
            body = p.createMultiBody(0, col, vis, [c[0], c[1], 0.5 * person.height])
            self.people_bodies.append(body)
            self.reflectivity[body] = person.reflectivity
        self.robot = self._robot()
        n = max(self.reflectivity) + 2 if self.reflectivity else 1
        self._refl = np.full(n + 1, 0.5)
        for body, r in self.reflectivity.items():
            self._refl[body] = r
        self._ray_test = self.sim.bind(pybullet.rayTestBatch)
        a = self.lidar.angles  # the beams' unit directions in the lidar frame, once
        self._beams_L = np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], axis=-1)
        self._place_robot()

    @staticmethod
    def _placement(s) -> tuple[list[float], list[float]]:
        pos = [s.centre[0], s.centre[1], 0.5 * (s.z0 + s.z1)]
        if s.lying:  # a pipe along x
            return pos, list(pybullet.getQuaternionFromEuler([0, np.pi / 2, 0]))
        return pos, list(pybullet.getQuaternionFromEuler([0, 0, s.yaw]))

    @staticmethod
    def _extent(s) -> tuple[list[float], float, float]:
        """Half extents (boxes), radius and length (cylinders) of a solid."""
        if s.shape == "box":
            return [s.size[0], s.size[1], 0.5 * (s.z1 - s.z0)], 0.0, 0.0
        if s.lying:
            return [0.0, 0.0, 0.0], s.size[1], 2 * s.size[0]
        return [0.0, 0.0, 0.0], s.size[0], s.z1 - s.z0

    def _compound(self, group) -> int:
        """One static body whose collision shape holds every solid of ``group`` (at most
        :data:`MAX_COMPOUND_SHAPES`)."""
        if len(group) > MAX_COMPOUND_SHAPES:
            raise ConfigurationError(
                f"a compound holds at most {MAX_COMPOUND_SHAPES} shapes, got {len(group)}: split it"
            )
        p = self.sim.p
        ext = [self._extent(s) for s in group]
        place = [self._placement(s) for s in group]
        col = p.createCollisionShapeArray(
            shapeTypes=[pybullet.GEOM_BOX if s.shape == "box" else pybullet.GEOM_CYLINDER
                        for s in group],
            halfExtents=[e[0] for e in ext], radii=[e[1] for e in ext],
            lengths=[e[2] for e in ext],
            collisionFramePositions=[q[0] for q in place],
            collisionFrameOrientations=[q[1] for q in place],
        )  # fmt: skip
        return p.createMultiBody(0, col, -1, [0, 0, 0])

    def _scan_mesh(self, boxes) -> int:
        """One static body whose collision shape is the surface of every box of ``boxes`` as
        one triangle mesh (:func:`box_triangles`), for the lidar's rays only: Bullet casts a
        ray at a triangle mesh through its bounding-volume tree and an exact ray-triangle test,
        half the time of its iterative cast at a box primitive (0.61 against 1.22 ms for 720
        rays at the four walls; the whole scan 1.4 against 3.1 ms), and the ranges agree with
        the numpy caster to rounding where the box primitives missed by up to millimetres on
        4 % of the beams. The contacts keep the boxes (:meth:`_compound`, hidden from the rays
        by their collision filter)."""
        p = self.sim.p
        vertices, triangles = box_triangles(
            [s.centre for s in boxes],
            [(s.size[0], s.size[1]) for s in boxes],
            [(s.z0, s.z1) for s in boxes],
            [s.yaw for s in boxes],
        )
        col = p.createCollisionShape(
            pybullet.GEOM_MESH, vertices=vertices.tolist(), indices=triangles.ravel().tolist(),
            flags=pybullet.GEOM_FORCE_CONCAVE_TRIMESH,
        )  # fmt: skip
        return p.createMultiBody(0, col, -1, [0, 0, 0])

    def _visual(self, s) -> int:
        p = self.sim.p
        half, radius, length = self._extent(s)
        if s.shape == "box":
            vis = p.createVisualShape(pybullet.GEOM_BOX, halfExtents=half, rgbaColor=s.rgba)
        else:
            vis = p.createVisualShape(
                pybullet.GEOM_CYLINDER, radius=radius, length=length, rgbaColor=s.rgba
            )
        pos, quat = self._placement(s)
        return p.createMultiBody(0, -1, vis, pos, quat)

    def _plant(self, plant) -> None:
        """The greenhouse scenario's plant: a main stem, branches to the peduncles, peppers
        (capsules with their peduncle) and leaves. Static here: the harvest will hang the peppers
        of the plants in reach as the greenhouse scenario does."""
        p = self.sim.p
        L = self.scene.layout
        h = L.stem_top - L.block_top
        col = p.createCollisionShape(pybullet.GEOM_CYLINDER, radius=0.009, height=h)
        vis = p.createVisualShape(
            pybullet.GEOM_CYLINDER, radius=0.009, length=h, rgbaColor=PLANT_RGBA
        )
        p.createMultiBody(0, col, vis, [plant.x, plant.y, L.block_top + 0.5 * h])
        for hp in plant.peppers:
            top = hp.half_height
            col = p.createCollisionShape(pybullet.GEOM_CAPSULE, radius=hp.radius, height=hp.length)
            vis = p.createVisualShapeArray(
                shapeTypes=[pybullet.GEOM_CAPSULE, pybullet.GEOM_CYLINDER],
                radii=[hp.radius, 0.004],
                lengths=[hp.length, hp.peduncle + 0.006],
                rgbaColors=[list(hp.spec.rgba), list(PLANT_RGBA)],
                visualFramePositions=[[0, 0, 0], [0, 0, top + 0.5 * hp.peduncle - 0.003]],
            )
            p.createMultiBody(0, col, vis, hp.centre.tolist())
            a = np.array([plant.x, plant.y, hp.branch[2] + 0.03])
            b = np.asarray(hp.branch)
            d = b - a
            n = float(np.linalg.norm(d))
            pitch = float(np.arccos(np.clip(d[2] / n, -1, 1)))
            yaw = float(np.arctan2(d[1], d[0]))
            q = p.getQuaternionFromEuler([0.0, pitch, yaw])
            vis = p.createVisualShape(
                pybullet.GEOM_CYLINDER, radius=0.005, length=n, rgbaColor=PLANT_RGBA
            )
            p.createMultiBody(0, -1, vis, (0.5 * (a + b)).tolist(), q)
        for leaf in plant.leaves:
            q = p.getQuaternionFromEuler([0.0, np.pi / 2 + leaf.pitch, leaf.yaw])
            vis = p.createVisualShape(
                pybullet.GEOM_CYLINDER, radius=leaf.radius, length=LEAF_THICKNESS,
                rgbaColor=PLANT_RGBA,
            )  # fmt: skip
            p.createMultiBody(0, -1, vis, list(leaf.centre), q)

    def _robot(self) -> int:
        """The base and what it carries, visual only (the lidar's beams pass through it): a
        chassis, four wheels, a mast at the back carrying the gantry's frame on the side facing
        the plants (+y), its camera head and the pruner, and the lidar's puck."""
        p = self.sim.p
        B = self.base
        hl, hw = 0.5 * B.length, 0.5 * B.width
        boxes = [
            ((hl, hw, 0.08), (0.0, 0.0, 0.38), (0.92, 0.55, 0.12, 1)),  # chassis (orange)
            ((0.04, hw - 0.05, 0.5), (-hl + 0.06, 0.0, 0.9), (0.3, 0.3, 0.32, 1)),  # mast
            ((0.2, 0.06, 0.14), (0.0, hw - 0.06, 0.95), (0.35, 0.35, 0.38, 1)),  # gantry frame
            ((0.075, 0.025, 0.03), (0.0, hw + 0.02, 0.95), (0.15, 0.15, 0.17, 1)),  # cameras
            ((0.012, 0.08, 0.006), (0.0, hw + 0.02, 0.88), (0.45, 0.45, 0.47, 1)),  # pruner
            ((0.3, hw, 0.02), (0.0, 0.0, B.height - 0.02), (0.92, 0.55, 0.12, 1)),  # top
            ((0.35, 0.2, 0.12), (0.0, 0.0, 0.32 + 0.12), (0.2, 0.2, 0.22, 1)),  # electronics
        ]
        shapes = [pybullet.GEOM_BOX] * len(boxes)
        halfs = [list(b[0]) for b in boxes]
        poss = [list(b[1]) for b in boxes]
        cols = [list(b[2]) for b in boxes]
        radii, lengths, orns = [0.0] * len(boxes), [0.0] * len(boxes), [[0, 0, 0, 1]] * len(boxes)
        wheel_q = p.getQuaternionFromEuler([np.pi / 2, 0, 0])
        for wx, wy in ((0.0, 0.5 * B.track), (0.0, -0.5 * B.track), (hl - 0.1, 0), (-hl + 0.1, 0)):
            shapes.append(pybullet.GEOM_CYLINDER)
            halfs.append([0, 0, 0])
            r = B.wheel_radius if wx == 0.0 else 0.05
            poss.append([wx, wy, r])
            cols.append([0.1, 0.1, 0.1, 1])
            radii.append(r)
            lengths.append(0.05)
            orns.append(wheel_q)
        shapes.append(pybullet.GEOM_CYLINDER)  # the lidar
        halfs.append([0, 0, 0])
        poss.append([self.lidar.mount[0], self.lidar.mount[1], self.lidar.height])
        cols.append([0.05, 0.05, 0.05, 1])
        radii.append(0.04)
        lengths.append(0.06)
        orns.append([0, 0, 0, 1])
        vis = p.createVisualShapeArray(
            shapeTypes=shapes, halfExtents=halfs, radii=radii, lengths=lengths, rgbaColors=cols,
            visualFramePositions=poss, visualFrameOrientations=orns,
        )  # fmt: skip
        return p.createMultiBody(0, -1, vis, [0, 0, 0])

    def _place_robot(self) -> None:
        x, y, th = self.pose
        q = self.sim.p.getQuaternionFromEuler([0, 0, float(th)])
        self.sim.p.resetBasePositionAndOrientation(self.robot, [float(x), float(y), 0.0], q)

    def _place_people(self) -> None:
        for person, body in zip(self.scene.people, self.people_bodies):
            c = person.position(self.time)
            self.sim.p.resetBasePositionAndOrientation(
                body, [float(c[0]), float(c[1]), 0.5 * person.height], [0, 0, 0, 1]
            )

    # -- the base ---------------------------------------------------------------------------
    def step_base(self, v_cmd: float, w_cmd: float, dt: float = CONTROL_DT) -> None:
        """Move the base one tick under a commanded twist (limits, wheels, slip, true arc).

        In scalars (the twist, the arc: :func:`labkit.mobile.odometry.integrate`'s exact arc
        written out), since numpy's call overhead on 2- and 3-vectors was most of the tick."""
        B, W = self.base, self.wheels
        v0, w0 = float(self.twist[0]), float(self.twist[1])
        v = min(max(float(v_cmd), -B.v_max), B.v_max)  # the datasheet's limits, then its
        w = min(max(float(w_cmd), -B.w_max), B.w_max)  # accelerations
        v = min(max(v, v0 - B.a_max * dt), v0 + B.a_max * dt)
        w = min(max(w, w0 - B.alpha_max * dt), w0 + B.alpha_max * dt)
        self.twist = np.array([v, w])
        # wheel ground speeds the controller asked for (datasheet geometry) -> wheel turning rate
        omega = np.array([v - 0.5 * B.track * w, v + 0.5 * B.track * w]) / B.wheel_radius
        a_wheel = abs(v - v0) / dt + 0.5 * B.track * abs(w - w0) / dt
        self.slip = W.slip_mean + W.slip_rho * (self.slip - W.slip_mean)
        self.slip += W.slip_sd * np.sqrt(1 - W.slip_rho**2) * self.rng.standard_normal(2)
        slip = np.clip(self.slip + W.slip_per_accel * a_wheel, 0.0, 0.5)
        turn = omega * dt
        self.wheel_angle += turn
        g_l, g_r = (turn * self.true_radius * (1.0 - slip)).tolist()
        ds, dth = 0.5 * (g_l + g_r), (g_r - g_l) / self.true_track
        half = 0.5 * dth
        k = ds if half == 0.0 else ds * math.sin(half) / half  # the chord of the arc
        x, y, th = self.pose.tolist()
        heading = th + half
        x1, y1 = x + k * math.cos(heading), y + k * math.sin(heading)
        self.pose = np.array([x1, y1, float(wrap_angle(th + dth))])
        self.distance += math.hypot(x1 - x, y1 - y)
        self.time += dt

    def encoder_counts(self) -> np.ndarray:
        """Each wheel's encoder count (int64, left and right): whole ticks turned so far."""
        n = self.base.ticks_per_rev
        return np.floor(self.wheel_angle / (2 * np.pi) * n).astype(np.int64)

    # -- the lidar --------------------------------------------------------------------------
    def lidar_pose(self) -> np.ndarray:
        """True pose of the lidar in W, ``(x, y, theta)``."""
        return compose(self.pose, [*self.lidar.mount, 0.0])

    def cast(self, pose_WL=None, num_threads: int | None = None):
        """True ranges (``inf``: nothing within ``r_max``), ``|cos|`` of the incidence and the
        surface's reflectivity of every beam, from ``pose_WL`` (default: the lidar's pose now),
        with one ``rayTestBatch``.

        ``num_threads``: Bullet's threads (default :data:`RAY_THREADS`, one per core this process
        may use; each ray's result is the same on any number). Bullet's own 0 (let Bullet choose)
        was no faster (``benchmarks/mobile.py``). The rays' starts are one list repeated (one
        origin) and the results are unpacked by C-level getters, so Python's share is about
        0.25 ms.
        """
        S = self.lidar
        pose = self.lidar_pose() if pose_WL is None else np.asarray(pose_WL, float)
        self._place_people()
        c, s = np.cos(pose[2]), np.sin(pose[2])
        d = self._beams_L @ np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
        o = np.array([pose[0], pose[1], S.height])
        n = len(d)
        hits = self._ray_test(
            [o.tolist()] * n, (o + S.r_max * d).tolist(),
            numThreads=RAY_THREADS if num_threads is None else int(num_threads),
        )  # fmt: skip
        uid = np.fromiter(map(_UID, hits), dtype=np.int64, count=n)
        frac = np.fromiter(map(_FRACTION, hits), dtype=np.float64, count=n)
        nz = np.fromiter(chain.from_iterable(map(_NORMAL, hits)), dtype=np.float64, count=3 * n)
        hit = uid >= 0
        r = np.where(hit, frac * S.r_max, np.inf)
        cos = np.abs(np.einsum("nk,nk->n", d[:, :2], nz.reshape(-1, 3)[:, :2]))
        refl = np.where(hit, self._refl[np.clip(uid, 0, len(self._refl) - 1)], 0.0)
        return r, cos, refl

    def scan(self) -> Scan:
        """What the lidar reports now (:func:`labkit.mobile.lidar.measure` of the true rays)."""
        r, cos, refl = self.cast()
        return Scan(measure(r, cos, refl, self.lidar_rng, self.lidar), self.time, self.lidar)

    def close(self) -> None:
        self.sim.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class RowIO:
    """The controller's I/O on the mobile base: a twist command per tick, the encoders, the
    lidar and the clock. No pose, no map, no scene.

    Parameters
    ----------
    world : RowWorld
    dt : float
        Control tick (s); the lidar sweeps every ``round(lidar.period / dt)`` ticks.
    """

    def __init__(self, world: RowWorld, dt: float = CONTROL_DT):
        if not (0 < dt <= world.lidar.period):
            raise ConfigurationError(f"the control tick must be in (0, lidar period], got {dt}")
        self._w = world
        self.dt = float(dt)
        self.ticks_per_scan = max(1, int(round(world.lidar.period / dt)))
        self.ticks = 0
        #: Functions called after every tick (recorders, and the scorer's truth log).
        self.tick_hooks: list = []

    @property
    def time(self) -> float:
        return self._w.time

    @property
    def base(self) -> DiffDriveSpec:
        return self._w.base

    @property
    def lidar(self) -> LidarSpec:
        return self._w.lidar

    def encoders(self) -> np.ndarray:
        """Left and right encoder counts (ticks since the start)."""
        return self._w.encoder_counts()

    def drive(self, v: float, w: float) -> Scan | None:
        """Command forward speed ``v`` (m/s) and turn rate ``w`` (rad/s) for one tick; returns the
        scan that completed in it (every ``ticks_per_scan`` ticks), else None."""
        self._w.step_base(float(v), float(w), self.dt)
        self.ticks += 1
        if self._w.gui:  # the base's body is visual only (no ray or contact sees it)
            self._w._place_robot()
        for hook in self.tick_hooks:
            hook()
        if self.ticks % self.ticks_per_scan == 0:
            return self._w.scan()
        return None
