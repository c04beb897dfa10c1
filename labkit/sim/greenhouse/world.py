"""The greenhouse of section 3: sweet peppers hanging on a plant, a stereo pair on a 3-axis gantry
and a pruner on an 80 mm forward stroke.

Section 3.1-3.2 of the paper: two parallel colour cameras on a positioning system that follows the
pepper horizontally, vertically and in depth (working range 230 mm x 180 mm x 180 mm); the picking
device on the same frame moves forward 80 mm and cuts the pepper's stem with a pruner. As on the
bench (:mod:`labkit.sim.bench.world`) two objects have different rights:

:class:`GreenhouseWorld`
    The simulated greenhouse (ground truth): the plant and its peppers on their stems, leaves, the
    gantry with the cameras and the cutter, the collection tray. Builds scenes, renders the cameras,
    cuts stems, and is used to *score* trials.
:class:`GreenhouseIO`
    The controller's only window: a stereo image pair, the gantry's axis and stroke readings, axis
    and stroke set points (one control tick each), the cutter, the tray's load cell and the clock.

Frames. World: the floor is ``z = 0``, x points from the gantry towards the plant (depth), y to the
left seen from the gantry, z up. The *gantry frame* G is the world translated to the carriage's
reference point at zero axes (:attr:`GreenhouseLayout.gantry_origin`); axis readings ``(x, y, z)``
are the carriage's offset in G, so a point fixed on the carriage at ``c`` (carriage frame, same axes
as G) is at ``axes + c`` in G. In pose names (``T_AB``: frame B in frame A) also ``H``, the camera
head on the carriage (G's axes), ``C`` a camera on it (OpenCV's axes, :data:`R_GC`), ``P`` the
pruner's link, ``F`` a pepper's body (the fruit) and ``S`` a branch's cylinder.

Physics of the cut. Each pepper hangs from its branch point by a point-to-point constraint (the
peduncle, drawn as a short stem on top of the pepper). Closing the pruner removes that constraint
*only* if the stem really passes between the jaws at that instant: the true blade point (the notch
of the jaws, from the cutter link's pose) within :data:`CUT_TOLERANCE` of the peduncle's cuttable
part. That is the physics of cutting, evaluated by the world; the controller never learns it except
through what it sees and weighs afterwards.

Colours. Leaves, stems and branches share one desaturated grey-green (saturation about 65/255),
deliberately *outside* ``PEPPER_HSV["green"]`` (saturation >= 80): a leaf in front of a pepper is
then an occlusion (part of the pepper's region is missing, its top or its side may be hidden), not
a false pepper. The controller's vision segments this plant colour too (:data:`PLANT_HSV`) to tell
a pepper whose top is hidden by a leaf from one that is not.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from labkit.errors import ConfigurationError
from labkit.sim.client import SimIO, Simulation, pos_quat_from_pose, pybullet
from labkit.sim.greenhouse.layout import (
    DEFAULT_GREENHOUSE,
    PLANT_RGBA,
    R_GC,
    GreenhouseLayout,
    GreenhouseScene,
    HangingPepper,
    Leaf,
)
from labkit.sim.task import Truth
from labkit.vision.camera import pybullet_from_camera

__all__ = ["GreenhouseWorld", "GreenhouseIO", "CUT_TOLERANCE"]

#: The pruner cuts the stem if its blade point is within this distance (m) of the cuttable peduncle.
CUT_TOLERANCE = 0.010
#: The peduncle is cuttable except this close (m) to the pepper's shoulder or to the branch.
CUT_END_MARGIN = 0.003

#: The pruner's bar starts this far (m) in front of the cameras' image plane. It used to start on
#: that plane: with the stroke retracted (its reading ~1e-9 m) the bar's back corners sat at depth
#: ~0 from both cameras, and PyBullet's tiny renderer, which divides by the depth before it clips,
#: looped on the near-infinite triangles; that was the rare hang in getCameraImage (which gantry
#: poses hung depended on the stroke's residual). Out of view either way (7 cm above the cameras).
BAR_START = 0.01
#: Leaf thickness (m).
LEAF_THICKNESS = 0.005
#: Motor force limits (N) and position gains of the gantry's axes and of the cutter's stroke.
AXIS_FORCE = 300.0
STROKE_FORCE = 40.0
AXIS_POSITION_GAIN = 0.4
#: Hanging peppers: damping of their swing, and the constraint's force limit (N).
PEPPER_DAMPING = 0.6
STEM_MAX_FORCE = 60.0
SOLVER_ITERATIONS = 30
#: The backdrop behind the plant: its distance (m) behind the main stem, half-extents (m) and
#: colour. With :attr:`GreenhouseWorld.paint_backdrop` the renderer paints it (see
#: :meth:`GreenhouseWorld.render_pair`).
BACKDROP_BEHIND = 0.25
BACKDROP_HALF = (0.01, 1.0, 0.9)
BACKDROP_RGBA = (0.86, 0.87, 0.84, 1.0)
#: The floor: half-extents, centre (m) and colour.
FLOOR_HALF = (1.5, 1.5, 0.01)
FLOOR_POS = (0.3, 0.0, -0.01)
FLOOR_RGBA = (0.55, 0.52, 0.48, 1.0)
#: The camera's near and far clipping distances (m) for the tiny renderer.
RENDER_NEAR, RENDER_FAR = 0.05, 2.0


@dataclass
class _Pepper:
    hanging: HangingPepper
    body: int
    stem: int | None  # the peduncle's constraint id; None once cut


def _cylinder_between(a, b) -> tuple[list[float], list[float], float]:
    """Position, quaternion and length of a cylinder (axis local z) from ``a`` to ``b``."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = b - a
    n = float(np.linalg.norm(d))
    z = d / n
    x = np.cross([0.0, 1.0, 0.0], z) if abs(z[1]) < 0.9 else np.cross([1.0, 0.0, 0.0], z)
    x /= np.linalg.norm(x)
    T_WS = np.eye(4)
    T_WS[:3, 0], T_WS[:3, 1], T_WS[:3, 2], T_WS[:3, 3] = x, np.cross(z, x), z, 0.5 * (a + b)
    pos, quat = pos_quat_from_pose(T_WS)
    return pos, quat, n


@dataclass
class GreenhouseWorld:
    """The simulated greenhouse (ground truth). Build once per rig; :meth:`reset` per trial.

    Parameters
    ----------
    layout : GreenhouseLayout
    gui : bool
        PyBullet window (needs a display).
    """

    layout: GreenhouseLayout = DEFAULT_GREENHOUSE
    gui: bool = False
    #: Paint the backdrop rather than rasterise it (:meth:`render_pair`): the same images bit
    #: for bit in about half the time. Off by default; it takes effect at the next
    #: :meth:`reset` (the row scenario's picker turns it on; headless only).
    paint_backdrop: bool = False
    sim: Simulation = field(init=False)
    peppers: list = field(init=False, default_factory=list)
    #: Functions called after every stereo capture (tests use this to move things behind the
    #: controller's back).
    after_capture: list = field(init=False, default_factory=list)
    #: Ground truth of the last cut (scoring only): blade point, distance to the nearest stem (m).
    last_cut: dict | None = field(init=False, default=None)

    def __post_init__(self):
        self.sim = Simulation(gui=self.gui)
        self.camera = self.layout.datasheet_camera()
        self.scene: GreenhouseScene | None = None
        self.reset()

    # -- building ------------------------------------------------------------------------------
    def reset(self, scene: GreenhouseScene | None = None, axes=None) -> None:
        """Rebuild everything from nothing (the same seed gives the same trial bit for bit)."""
        p = self.sim.p
        self.sim.reset()
        p.setPhysicsEngineParameter(
            numSolverIterations=SOLVER_ITERATIONS, deterministicOverlappingPairs=1
        )
        self.after_capture = []
        self.last_cut = None
        self.scene = scene
        plant_x = 0.42 if scene is None else scene.plant_x
        self._painting = bool(self.paint_backdrop) and not self.gui
        #: The backdrop's front face (the plane x = this, m) and its colour as the renderer
        #: shades it (RGB uint8; set when it is painted).
        self.backdrop_x = plant_x + BACKDROP_BEHIND - BACKDROP_HALF[0]
        self.backdrop_rgb = None
        self._floor()
        self.backdrop = self._static_box(
            list(BACKDROP_HALF), [plant_x + BACKDROP_BEHIND, 0.0, BACKDROP_HALF[2]],
            list(BACKDROP_RGBA), collide=False,
        )  # fmt: skip
        if self._painting:
            self.backdrop_rgb = self._shade_backdrop()
            p.changeVisualShape(self.backdrop, -1, rgbaColor=[0.0, 0.0, 0.0, 0.0])  # not drawn
        self.tray_bounds = (-0.06, plant_x - 0.018, -0.28, 0.28)
        self.tray_floor_z = 0.40
        self.tray = self._make_tray()
        # the plant: a main stem (it collides) and visual branches
        stem_pos = [plant_x, 0.0, 0.65]
        self._static_cylinder(0.009, 1.3, stem_pos, [0, 0, 0, 1], collide=True)
        self.gantry = self._make_gantry()
        L = self.layout
        a0 = L.home if axes is None else np.asarray(axes, dtype=np.float64)
        for j, v in zip(self.axis_joints, a0):
            p.resetJointState(self.gantry, j, float(v))
        p.resetJointState(self.gantry, self.stroke_joint, 0.0)
        self.axes_cmd = a0.copy()
        self.stroke_cmd = 0.0
        self.cutter_closed = False
        self.peppers = []
        if scene is not None:
            for hp in scene.peppers:
                self.peppers.append(self._hang(hp, plant_x))
            for leaf in scene.leaves:
                self._make_leaf(leaf)
        self._apply_commands()
        self.far_floor = self._far_floor() if self._painting else None

    def _floor(self) -> int:
        """The floor (it collides). When the backdrop is painted the floor's visual stops at the
        backdrop's front face; the part behind it is drawn by :meth:`_far_floor`, built last
        (every other body keeps its id) and hidden while the backdrop is painted."""
        if not self._painting:
            return self._static_box(FLOOR_HALF, FLOOR_POS, FLOOR_RGBA)
        p = self.sim.p
        col = p.createCollisionShape(pybullet.GEOM_BOX, halfExtents=FLOOR_HALF)
        x0 = FLOOR_POS[0] - FLOOR_HALF[0]
        return p.createMultiBody(0, col, self._floor_visual(x0, self.backdrop_x), FLOOR_POS)

    def _floor_visual(self, x0: float, x1: float) -> int:
        """The floor's top between ``x0`` and ``x1`` (world x, m), as a visual shape placed
        relative to the floor body."""
        return self.sim.p.createVisualShape(
            pybullet.GEOM_BOX, halfExtents=[0.5 * (x1 - x0), FLOOR_HALF[1], FLOOR_HALF[2]],
            rgbaColor=list(FLOOR_RGBA), visualFramePosition=[0.5 * (x0 + x1) - FLOOR_POS[0], 0, 0],
        )  # fmt: skip

    def _far_floor(self) -> int | None:
        """The floor behind the backdrop (visual only, hidden; see :meth:`_floor`)."""
        x1 = FLOOR_POS[0] + FLOOR_HALF[0]
        if x1 <= self.backdrop_x:
            return None
        body = self.sim.p.createMultiBody(0, -1, self._floor_visual(self.backdrop_x, x1), FLOOR_POS)
        self.sim.p.changeVisualShape(body, -1, rgbaColor=[0.0, 0.0, 0.0, 0.0])
        return body

    def _shade_backdrop(self) -> np.ndarray:
        """The backdrop's colour as the tiny renderer shades it, seen by a camera of the
        gantry's orientation (:data:`R_GC`): one small picture of its middle, taken before
        anything else is built. A flat face under PyBullet's directional light is one colour
        (its normal, the light and the view's orientation set it; tested against full
        renders)."""
        size, f = 4, 40.0  # a narrow view: every pixel on the backdrop
        K = np.array([[f, 0.0, 0.5 * (size - 1)], [0.0, f, 0.5 * (size - 1)], [0.0, 0.0, 1.0]])
        T_WC = np.eye(4)
        T_WC[:3, :3] = R_GC
        T_WC[:3, 3] = [self.backdrop_x - 0.3, 0.0, BACKDROP_HALF[2]]
        view, proj = pybullet_from_camera(K, T_WC, size, size, near=RENDER_NEAR, far=RENDER_FAR)
        img = self.sim.p.getCameraImage(
            size, size, view, proj, renderer=pybullet.ER_TINY_RENDERER,
            flags=pybullet.ER_NO_SEGMENTATION_MASK, shadow=0,
        )  # fmt: skip
        rgb = np.reshape(np.asarray(img[2], dtype=np.uint8), (size * size, 4))[:, :3]
        if not (rgb == rgb[0]).all():
            raise ConfigurationError(
                "the backdrop is not one colour in the tiny renderer; set paint_backdrop=False"
            )
        return rgb[0].copy()

    def _static_box(self, half, pos, rgba, collide=True) -> int:
        p = self.sim.p
        col = p.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half) if collide else -1
        return p.createMultiBody(
            0, col, p.createVisualShape(pybullet.GEOM_BOX, halfExtents=half, rgbaColor=rgba), pos
        )

    def _static_cylinder(self, radius, length, pos, quat, collide=False, rgba=PLANT_RGBA) -> int:
        p = self.sim.p
        col = (
            p.createCollisionShape(pybullet.GEOM_CYLINDER, radius=radius, height=length)
            if collide
            else -1
        )
        vis = p.createVisualShape(
            pybullet.GEOM_CYLINDER, radius=radius, length=length, rgbaColor=list(rgba)
        )
        return p.createMultiBody(0, col, vis, list(pos), list(quat))

    def _make_tray(self) -> int:
        """The collection tray under the plant: a floor and four low walls (blue-grey)."""
        p = self.sim.p
        x0, x1, y0, y1 = self.tray_bounds
        hx, hy, w, t = 0.5 * (x1 - x0), 0.5 * (y1 - y0), 0.05, 0.006
        boxes = [
            ((hx + t, t, w / 2), (0, hy + t, w / 2)),
            ((hx + t, t, w / 2), (0, -hy - t, w / 2)),
            ((t, hy, w / 2), (hx + t, 0, w / 2)),
            ((t, hy, w / 2), (-hx - t, 0, w / 2)),
            ((hx, hy, t / 2), (0, 0, -t / 2)),
        ]
        cols = [p.createCollisionShape(pybullet.GEOM_BOX, halfExtents=e) for e, _ in boxes]
        vis = [
            p.createVisualShape(pybullet.GEOM_BOX, halfExtents=e, rgbaColor=[0.32, 0.40, 0.58, 1])
            for e, _ in boxes
        ]
        base = [0.5 * (x0 + x1), 0.5 * (y0 + y1), self.tray_floor_z]
        return p.createMultiBody(
            0,
            -1,
            -1,
            base,
            linkMasses=[0] * 5,
            linkCollisionShapeIndices=cols,
            linkVisualShapeIndices=vis,
            linkPositions=[o for _, o in boxes],
            linkOrientations=[[0, 0, 0, 1]] * 5,
            linkInertialFramePositions=[[0, 0, 0]] * 5,
            linkInertialFrameOrientations=[[0, 0, 0, 1]] * 5,
            linkParentIndices=[0] * 5,
            linkJointTypes=[pybullet.JOINT_FIXED] * 5,
            linkJointAxis=[[0, 0, 1]] * 5,
        )

    def _make_gantry(self) -> int:
        """Fixed base; prismatic x (depth), y (horizontal), z (vertical) carrying the camera head; a
        prismatic stroke along x carrying the pruner."""
        p = self.sim.p
        L = self.layout
        tiny = p.createCollisionShape(pybullet.GEOM_SPHERE, radius=0.005)
        head_half = [0.025, 0.075, 0.03]
        head_col = p.createCollisionShape(
            pybullet.GEOM_BOX, halfExtents=head_half, collisionFramePosition=[-0.03, 0, 0]
        )
        head_vis = p.createVisualShapeArray(
            shapeTypes=[pybullet.GEOM_BOX, pybullet.GEOM_CYLINDER, pybullet.GEOM_CYLINDER],
            halfExtents=[head_half, [0, 0, 0], [0, 0, 0]],
            radii=[0, 0.012, 0.012],
            lengths=[0, 0.01, 0.01],
            rgbaColors=[[0.15, 0.15, 0.17, 1], [0.05, 0.05, 0.05, 1], [0.05, 0.05, 0.05, 1]],
            visualFramePositions=[
                [-0.03, 0, 0],
                [-0.004, L.left_camera[1], 0],
                [-0.004, -L.left_camera[1], 0],
            ],
            visualFrameOrientations=[[0, 0, 0, 1]]
            + [p.getQuaternionFromEuler([0, np.pi / 2, 0])] * 2,
        )
        # the pruner: a bar towards the jaws; the link frame sits at the blade point's height. The
        # bar starts BAR_START in front of the cameras' plane, never on it (see BAR_START)
        b = np.asarray(L.blade_rest)
        jaw_half = [0.012, 0.010, 0.004]
        jaw_col = p.createCollisionShape(
            pybullet.GEOM_BOX, halfExtents=jaw_half, collisionFramePosition=[b[0] - 0.022, 0, 0]
        )
        cut_vis = p.createVisualShapeArray(
            shapeTypes=[pybullet.GEOM_BOX, pybullet.GEOM_BOX, pybullet.GEOM_BOX, pybullet.GEOM_BOX],
            halfExtents=[
                [0.5 * (b[0] - 0.034 - BAR_START), 0.006, 0.004],
                jaw_half,
                [0.011, 0.003, 0.003],
                [0.011, 0.003, 0.003],
            ],
            rgbaColors=[
                [0.45, 0.45, 0.47, 1],
                [0.30, 0.30, 0.32, 1],
                [0.75, 0.75, 0.78, 1],
                [0.75, 0.75, 0.78, 1],
            ],
            visualFramePositions=[
                [BAR_START + 0.5 * (b[0] - 0.034 - BAR_START), 0, 0],
                [b[0] - 0.022, 0, 0],
                [b[0] - 0.001, 0.011, 0],
                [b[0] - 0.001, -0.011, 0],
            ],
        )
        gantry = p.createMultiBody(
            0,
            -1,
            -1,
            list(L.gantry_origin),
            linkMasses=[1.0, 1.0, 0.8, 0.2],
            linkCollisionShapeIndices=[tiny, tiny, head_col, jaw_col],
            linkVisualShapeIndices=[-1, -1, head_vis, cut_vis],
            linkPositions=[[0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, b[2]]],
            linkOrientations=[[0, 0, 0, 1]] * 4,
            linkInertialFramePositions=[[0, 0, 0]] * 4,
            linkInertialFrameOrientations=[[0, 0, 0, 1]] * 4,
            linkParentIndices=[0, 1, 2, 3],
            linkJointTypes=[pybullet.JOINT_PRISMATIC] * 4,
            linkJointAxis=[[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 0, 0]],
        )
        self.axis_joints = [0, 1, 2]
        self.stroke_joint = 3
        self.head_link, self.cutter_link = 2, 3
        for j in (0, 1):  # the slides are inside the frame: they touch nothing
            p.setCollisionFilterGroupMask(gantry, j, 0, 0)
        for j in range(4):
            p.changeDynamics(gantry, j, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0)
            p.setJointMotorControl2(gantry, j, pybullet.VELOCITY_CONTROL, force=0.0)
        return gantry

    def _hang(self, hp: HangingPepper, plant_x: float) -> _Pepper:
        p = self.sim.p
        s = hp.spec
        top = hp.half_height
        col = p.createCollisionShape(pybullet.GEOM_CAPSULE, radius=hp.radius, height=hp.length)
        vis = p.createVisualShapeArray(
            shapeTypes=[pybullet.GEOM_CAPSULE, pybullet.GEOM_CYLINDER],
            radii=[hp.radius, 0.004],
            lengths=[hp.length, hp.peduncle + 0.006],
            rgbaColors=[list(s.rgba), list(PLANT_RGBA)],
            visualFramePositions=[[0, 0, 0], [0, 0, top + 0.5 * hp.peduncle - 0.003]],
        )
        centre = hp.centre
        body = p.createMultiBody(s.mass, col, vis, centre.tolist(), [0, 0, 0, 1])
        p.changeDynamics(
            body,
            -1,
            linearDamping=PEPPER_DAMPING,
            angularDamping=PEPPER_DAMPING,
            lateralFriction=0.8,
            rollingFriction=0.001,
            spinningFriction=0.001,
        )
        bx, by, bz = hp.branch
        stem = p.createConstraint(
            body,
            -1,
            -1,
            -1,
            pybullet.JOINT_POINT2POINT,
            [0, 0, 0],
            [0, 0, top + hp.peduncle],
            list(hp.branch),
        )
        p.changeConstraint(stem, maxForce=STEM_MAX_FORCE)
        # the branch from the main stem to the peduncle (visual)
        pos, quat, n = _cylinder_between([plant_x, 0.0, bz + 0.03], [bx, by, bz])
        self._static_cylinder(0.005, n, pos, quat)
        return _Pepper(hp, body, stem)

    def _make_leaf(self, leaf: Leaf) -> int:
        p = self.sim.p
        q = p.getQuaternionFromEuler([0.0, np.pi / 2 + leaf.pitch, leaf.yaw])
        vis = p.createVisualShape(
            pybullet.GEOM_CYLINDER,
            radius=leaf.radius,
            length=LEAF_THICKNESS,
            rgbaColor=list(PLANT_RGBA),
        )
        return p.createMultiBody(0, -1, vis, list(leaf.centre), q)

    # -- commands, readings and cameras (used through GreenhouseIO) -------------------------------
    def _apply_commands(self) -> None:
        p = self.sim.p
        p.setJointMotorControlArray(
            self.gantry,
            self.axis_joints + [self.stroke_joint],
            pybullet.POSITION_CONTROL,
            targetPositions=[*map(float, self.axes_cmd), float(self.stroke_cmd)],
            forces=[AXIS_FORCE] * 3 + [STROKE_FORCE],
            positionGains=[AXIS_POSITION_GAIN] * 4,
            velocityGains=[1.0] * 4,
        )

    def axis_readings(self) -> np.ndarray:
        return np.array([s[0] for s in self.sim.p.getJointStates(self.gantry, self.axis_joints)])

    def stroke_reading(self) -> float:
        return float(self.sim.p.getJointState(self.gantry, self.stroke_joint)[0])

    def camera_poses(self) -> tuple[np.ndarray, np.ndarray]:
        """True world poses ``T_WC`` of the left and right cameras (from the head link)."""
        T_WH = self.sim.link_pose(self.gantry, self.head_link)
        out = []
        for c in (np.asarray(self.layout.left_camera), self.layout.right_camera):
            T_HC = np.eye(4)
            T_HC[:3, :3] = R_GC
            T_HC[:3, 3] = c
            out.append(T_WH @ T_HC)
        return out[0], out[1]

    def render_pair(self) -> tuple[np.ndarray, np.ndarray]:
        """Left and right RGB images (H, W, 3) uint8 (ER_TINY_RENDERER).

        With :attr:`paint_backdrop` the backdrop is not rasterised: the renderer draws the rest,
        and every pixel whose depth lies behind the backdrop's front face (nothing drawn, or
        something hidden behind it) takes the backdrop's colour (:meth:`_shade_backdrop`). A
        flat face under a directional light is one colour, so the pictures are the full
        render's bit for bit, at about half the cost (the backdrop fills most of each
        picture, and the tiny renderer shades it pixel by pixel). A view that the backdrop
        does not fill is rendered in full.
        """
        return tuple(self._render(T_WC) for T_WC in self.camera_poses())

    def _render(self, T_WC) -> np.ndarray:
        cam = self.camera
        paint = self._painting and self._backdrop_fills(T_WC)
        if self._painting and not paint:  # rasterise the backdrop and the floor behind it
            self._show_backdrop(True)
        view, proj = pybullet_from_camera(
            cam.K, T_WC, cam.width, cam.height, near=RENDER_NEAR, far=RENDER_FAR
        )
        img = self.sim.p.getCameraImage(
            cam.width,
            cam.height,
            view,
            proj,
            renderer=pybullet.ER_TINY_RENDERER,
            flags=pybullet.ER_NO_SEGMENTATION_MASK,
            shadow=0,
        )
        rgba = np.reshape(np.array(img[2], dtype=np.uint8), (cam.height, cam.width, 4))
        if paint:  # one 32-bit word per pixel: the backdrop's RGB and an opaque alpha
            depth = np.reshape(np.asarray(img[3], dtype=np.float64), (cam.height, cam.width))
            word = np.array([*self.backdrop_rgb, 255], dtype=np.uint8).view(np.uint32)[0]
            np.copyto(rgba.view(np.uint32)[..., 0], word, where=self._behind_backdrop(T_WC, depth))
        elif self._painting:
            self._show_backdrop(False)
        return np.ascontiguousarray(rgba[..., :3])

    def _show_backdrop(self, show: bool) -> None:
        """Draw (or hide) the backdrop and the floor behind it."""
        p = self.sim.p
        p.changeVisualShape(
            self.backdrop, -1, rgbaColor=list(BACKDROP_RGBA) if show else [0.0, 0.0, 0.0, 0.0]
        )
        if self.far_floor is not None:
            rgba = list(FLOOR_RGBA) if show else [0.0, 0.0, 0.0, 0.0]
            p.changeVisualShape(self.far_floor, -1, rgbaColor=rgba)

    def _pixel_rays(self, T_WC) -> np.ndarray:
        """The world x component of each pixel's ray ``R_WC K^-1 (u, v, 1)``, ``(H, W)`` (the
        ray's depth along the optical axis is 1)."""
        cam = self.camera
        a, b, c = T_WC[0, :3] @ np.linalg.inv(cam.K)  # x = a u + b v + c
        u = np.arange(cam.width, dtype=np.float64)
        v = np.arange(cam.height, dtype=np.float64)
        return a * u[None, :] + b * v[:, None] + c

    def _backdrop_fills(self, T_WC) -> bool:
        """Does the backdrop's front face fill this camera's view (between near and far)?"""
        cam = self.camera
        Kinv = np.linalg.inv(cam.K)
        w, h = cam.width - 0.5, cam.height - 0.5
        corners = Kinv @ np.array([[-0.5, w, -0.5, w], [-0.5, -0.5, h, h], [1.0, 1.0, 1.0, 1.0]])
        rays = T_WC[:3, :3] @ corners
        if not np.all(rays[0] > 0.0):
            return False
        t = (self.backdrop_x - T_WC[0, 3]) / rays[0]  # depth along the optical axis
        hit = T_WC[:3, 3][:, None] + t * rays
        margin = 1e-3
        return bool(
            np.all(t > RENDER_NEAR + margin)
            and np.all(t < RENDER_FAR - margin)
            and np.all(np.abs(hit[1]) < BACKDROP_HALF[1] - margin)
            and np.all(hit[2] > margin)
            and np.all(hit[2] < 2 * BACKDROP_HALF[2] - margin)
        )

    def _behind_backdrop(self, T_WC, depth) -> np.ndarray:
        """Pixels ``(H, W)`` bool whose depth (the renderer's buffer, 1 = nothing drawn) lies
        behind the backdrop's front face: where the full render shows the backdrop."""
        n, f = RENDER_NEAR, RENDER_FAR
        z = f * n / (f - (f - n) * depth)  # the depth buffer in metres along the optical axis
        return z * self._pixel_rays(T_WC) > self.backdrop_x - T_WC[0, 3]

    def tray_load(self) -> float:
        """The tray's load cell: the sum of the contact normal forces on it, in kg (over g)."""
        pts = self.sim.p.getContactPoints(bodyA=self.tray)
        return float(sum(c[9] for c in pts)) / 9.81

    def close_cutter(self) -> None:
        """Close the pruner: the stems between its jaws are cut (the physics of cutting)."""
        self.cutter_closed = True
        blade = self.blade_point()
        best = np.inf
        for pep in self.peppers:
            d = self.stem_distance(pep, blade)
            best = min(best, d)
            if pep.stem is not None and d <= CUT_TOLERANCE:
                self.sim.p.removeConstraint(pep.stem)
                pep.stem = None
        self.last_cut = {"blade": blade, "distance": float(best)}

    def open_cutter(self) -> None:
        self.cutter_closed = False

    # -- ground truth (the cut's physics, scoring and tests) --------------------------------------
    def blade_point(self) -> np.ndarray:
        """The true world position of the pruner's blade point (the jaws' notch)."""
        T_WP = self.sim.link_pose(self.gantry, self.cutter_link)
        return (T_WP @ np.r_[self.layout.blade_rest[0], 0.0, 0.0, 1.0])[:3]

    def stem_segment(self, pep: _Pepper) -> tuple[np.ndarray, np.ndarray]:
        """The cuttable part of a pepper's peduncle now (world): from above the shoulder to below
        the branch."""
        hp = pep.hanging
        T_WF = self.sim.body_pose(pep.body)
        a = (T_WF @ np.r_[0, 0, hp.half_height + CUT_END_MARGIN, 1.0])[:3]
        b = (T_WF @ np.r_[0, 0, hp.half_height + hp.peduncle - CUT_END_MARGIN, 1.0])[:3]
        return a, b

    def stem_distance(self, pep: _Pepper, point) -> float:
        a, b = self.stem_segment(pep)
        d = b - a
        t = float(np.clip((np.asarray(point) - a) @ d / (d @ d), 0.0, 1.0))
        return float(np.linalg.norm(np.asarray(point) - (a + t * d)))

    def pepper_position(self, i: int) -> np.ndarray:
        return self.sim.body_pose(self.peppers[i].body)[:3, 3]

    def in_tray(self, i: int, max_speed: float = 0.05) -> bool:
        """Pepper ``i`` is at rest in the tray (lying, or standing on its end: centre < 9 cm up)."""
        x, y, z = self.pepper_position(i)
        x0, x1, y0, y1 = self.tray_bounds
        v = np.linalg.norm(self.sim.p.getBaseVelocity(self.peppers[i].body)[0])
        return x0 < x < x1 and y0 < y < y1 and z < self.tray_floor_z + 0.09 and v < max_speed

    def truth(self) -> Truth:
        """The scorer's view of the trial now (:func:`labkit.sim.task.score`): the peppers at
        rest in the tray, the targets (every pepper), and the peppers cut from the plant."""
        n = len(self.peppers)
        return Truth(
            delivered=[i for i in range(n) if self.in_tray(i)],
            targets=range(n),
            taken=[i for i, p in enumerate(self.peppers) if p.stem is None],
        )

    def close(self) -> None:
        self.sim.close()


class GreenhouseIO(SimIO):
    """The controller's I/O on the greenhouse robot.

    A stereo pair, the gantry's axis readings and stroke reading, set points, the pruner, the
    tray's load cell and the clock. No body poses, no camera poses, no stem positions.

    Parameters
    ----------
    world : GreenhouseWorld
    control_substeps : int
        Physics steps per control tick (1: the controller runs at the physics rate, 240 Hz).
    """

    def capture_pair(self) -> tuple[np.ndarray, np.ndarray]:
        """One picture from each camera (RGB uint8), taken at the same instant."""
        pair = self._w.render_pair()
        self._captured()
        return pair

    def axes(self) -> np.ndarray:
        """The gantry's axis readings (x depth, y horizontal, z vertical; m)."""
        return self._w.axis_readings()

    def stroke(self) -> float:
        """The cutter's stroke reading (m; 0 retracted)."""
        return self._w.stroke_reading()

    def tray_weight(self) -> float:
        """The collection tray's load cell (kg, unfiltered)."""
        return self._w.tray_load()

    def command_axes(self, axes, stroke: float | None = None) -> None:
        """Set the axis targets (and optionally the stroke's) and run one control tick."""
        self._w.axes_cmd = np.asarray(axes, dtype=np.float64).copy()
        if stroke is not None:
            self._w.stroke_cmd = float(stroke)
        self._tick()

    def cutter(self, close: bool) -> None:
        """Close (cut) or open the pruner."""
        if close:
            self._w.close_cutter()
        else:
            self._w.open_cutter()
