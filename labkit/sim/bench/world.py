"""The bench of section 4.1: a table, the arm on a pedestal, produce, a fixed camera, a bin.

Two objects with different rights:

:class:`BenchWorld`
    The simulated world. It knows everything (where each pepper really is, where the camera really
    is) and is used to build scenes and to *score* trials.
:class:`RigIO`
    The controller's only window onto it, like a real robot's I/O: a camera image, the arm's joint
    readings, the finger readings, joint and finger commands, and the clock. No body poses, no
    camera pose. Everything in :mod:`labkit.sim.bench.coordinator` goes through it.

Frames (a pose ``T_AB`` is frame B in frame A):

- ``W``, the world: the table top is ``z = 0``;
- ``B``, the robot's base: the paper's frame 0, at shoulder height, ``PEDESTAL_HEIGHT`` above the
  table at its near edge (one frame, two names: ``0`` in the arm's chain, ``T_06``, ``T_07``, as
  in the paper; ``B`` beside other frames, ``T_BC``, ``T_WB``);
- ``7``, the tool (the TCP between the fingers, :mod:`labkit.sim.bench.gripper`);
- ``C``, the fixed camera (OpenCV's axes: x right, y down, z along the optical axis);
- ``I``, an item's body frame (its centre).
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from labkit.kinematics import SEED_ARM
from labkit.kinematics.urdf import JOINT_NAMES, PEDESTAL_HEIGHT, urdf_from_arm
from labkit.sim.bench.faults import WorldFaults
from labkit.sim.bench.gripper import (
    FINGER_FORCE,
    FINGER_JOINTS,
    FINGER_MAX_OPENING,
    gripper_urdf_fragment,
)
from labkit.sim.bench.layout import (
    BIN_THICKNESS,
    DEFAULT_LAYOUT,
    TABLE_CENTRE,
    TABLE_HALF,
    TABLE_RGBA,
    TRUE_CAMERA_EYE,
    TRUE_CAMERA_TARGET,
    BenchLayout,
)
from labkit.sim.client import TIME_STEP, SimIO, Simulation, pybullet
from labkit.sim.produce import Placed
from labkit.sim.task import Truth
from labkit.vision.camera import (
    PinholeCamera,
    camera_from_pybullet,
    look_at,
    pybullet_from_camera,
)

__all__ = ["BenchWorld", "RigIO"]

#: Joint motor gains and torque limits of the simulated arm's position servos.
ARM_POSITION_GAIN = 0.3
ARM_VELOCITY_GAIN = 1.0
ARM_MAX_TORQUE = (80.0, 80.0, 40.0, 12.0, 12.0, 6.0)
#: Position gain of the finger servos (stiff enough that a hanging pepper cannot push a finger in).
FINGER_POSITION_GAIN = 0.5
#: Produce moving slower than this (m/s, rad/s) counts as at rest.
REST_SPEED = 0.002
REST_SPIN = 0.02
#: Produce within this distance (m) of the tool is woken when the fingers move, and never put to
#: sleep.
WAKE_RADIUS = 0.15
#: How often (simulated s) resting produce away from the hand is put to sleep.
SLEEP_CHECK_S = 0.25
#: Largest force (N) of the finger coupling.
GEAR_MAX_FORCE = 10.0
#: Constraint-solver iterations per step (PyBullet default 50). Fewer (30) leave the finger
#: coupling under-converged: it jams when the hand opens on a pepper.
SOLVER_ITERATIONS = 60
#: ... but stops early once one sweep changes its constraints' velocities by less than this, summed
#: in squares ((m/s)^2; PyBullet's default 1e-7): 1e-5 is about 3 mm/s in all. It leaves the
#: 200-trial experiment's outcomes as they were and makes a trial's physics about a fifth cheaper.
SOLVER_RESIDUAL = 1e-5
#: Friction of fingers and produce (rubber pads on waxy skin).
FINGER_FRICTION = 1.2
PRODUCE_FRICTION = 0.8
#: Ground truth for the scorer: an item whose centre is this far (m) above where it rests on the
#: table has been lifted clear of it (one lying on another rises by at most that one's diameter,
#: 68 mm for a tomato; the pick lifts by 140 mm), looked at this often (simulated s).
LIFTED_CLEARANCE = 0.08
LIFTED_CHECK_S = 0.1


_ZERO6 = [0.0] * 6


def _make_table(p) -> int:
    return p.createMultiBody(
        0,
        p.createCollisionShape(pybullet.GEOM_BOX, halfExtents=TABLE_HALF),
        p.createVisualShape(pybullet.GEOM_BOX, halfExtents=TABLE_HALF, rgbaColor=TABLE_RGBA),
        TABLE_CENTRE,
    )


@dataclass
class _Item:
    placed: Placed
    body: int


@dataclass
class BenchWorld:
    """The simulated bench (ground truth). Build once per rig; :meth:`reset` per trial.

    Parameters
    ----------
    layout : BenchLayout
    camera_offset : (4, 4) array, optional
        An extra transform applied to the true camera pose (for studies of a bumped camera).
    gui : bool
        PyBullet window (needs a display).
    """

    layout: BenchLayout = DEFAULT_LAYOUT
    camera_offset: np.ndarray | None = None
    gui: bool = False
    sim: Simulation = field(init=False)
    items: list = field(init=False, default_factory=list)
    after_capture: list = field(init=False, default_factory=list)
    #: The conditions of the scene now (:meth:`reset` sets them, nothing else).
    faults: WorldFaults = field(init=False, default=WorldFaults())
    #: Ground truth: indices of the items lifted clear of the table since the last reset.
    lifted: set = field(init=False, default_factory=set)

    def __post_init__(self):
        self.sim = Simulation(gui=self.gui)
        self._urdf_dir = tempfile.TemporaryDirectory(prefix="labkit-rig-")
        self.urdf_path = Path(self._urdf_dir.name) / "seed_arm_gripper.urdf"
        self.urdf_path.write_text(
            urdf_from_arm(SEED_ARM, name="seed_arm_gripper", extra=gripper_urdf_fragment())
        )
        T_BC = look_at(TRUE_CAMERA_EYE, TRUE_CAMERA_TARGET, up=(-1.0, 0.0, 0.0))
        if self.camera_offset is not None:
            T_BC = T_BC @ np.asarray(self.camera_offset, dtype=np.float64)
        self.T_WB = np.eye(4)
        self.T_WB[2, 3] = PEDESTAL_HEIGHT
        self.T_WC_true = self.T_WB @ T_BC
        cam = self.layout.datasheet_camera()
        self._view, self._proj = pybullet_from_camera(
            cam.K, self.T_WC_true, cam.width, cam.height, near=0.05, far=3.0
        )
        self._bg = None  # the table's image and depth (see render), made on first use
        self.reset()

    # -- building ------------------------------------------------------------------------------
    def reset(
        self,
        items: list[Placed] | None = None,
        q: np.ndarray | None = None,
        faults: WorldFaults = WorldFaults(),
    ) -> None:
        """Rebuild the scene from nothing (so every trial starts from the same state, whatever ran
        before: the same seed gives the same trial bit for bit) and place ``items``.

        Parameters
        ----------
        items : list of Placed, optional
            The produce to lay on the table.
        q : (6,) array, optional
            The arm's joints (default: the layout's home).
        faults : WorldFaults
            The scene's conditions (produce colours, image noise, lost frames) with the seeds of
            their draws; the nominal bench by default (:meth:`labkit.sim.bench.Faults.for_world`).
        """
        p = self.sim.p
        self.sim.reset()
        self.after_capture = []
        self.faults = faults
        self._noise_rng = np.random.default_rng(list(faults.noise_seed))
        self._drop_rng = np.random.default_rng(list(faults.drop_seed))
        p.setPhysicsEngineParameter(
            numSolverIterations=SOLVER_ITERATIONS,
            solverResidualThreshold=SOLVER_RESIDUAL,
            deterministicOverlappingPairs=1,
        )
        L = self.layout
        self.table = _make_table(p)
        self.bin = self._make_bin()
        self.robot = p.loadURDF(
            str(self.urdf_path),
            basePosition=self.T_WB[:3, 3].tolist(),
            useFixedBase=True,
            flags=pybullet.URDF_USE_INERTIA_FROM_FILE,
        )
        # (Filtering the resting contacts of the bolted pedestal and the bin with the table would
        # halve the cost of a resting step, but it changes how the solver resolves the other
        # contacts: two of the 200 experiment descents then trip the collision limit. Left on until
        # that is understood.)
        names = {
            p.getJointInfo(self.robot, j)[1].decode(): j for j in range(p.getNumJoints(self.robot))
        }
        links = {
            p.getJointInfo(self.robot, j)[12].decode(): j for j in range(p.getNumJoints(self.robot))
        }
        self.arm_joints = [names[n] for n in JOINT_NAMES[:6]]
        self.finger_joints = [names[n] for n in FINGER_JOINTS]
        self.finger_links = [links["finger_left"], links["finger_right"]]
        self.gripper_links = set(self.finger_links) | {links["palm"]}
        self.tool_link = links["tool"]
        for j in self.finger_links:
            p.changeDynamics(self.robot, j, lateralFriction=FINGER_FRICTION, spinningFriction=0.002)
        # a robot held still would fall asleep, and a sleeping body ignores its motors (the hand
        # would not open over the bin): the robot never sleeps
        for link in range(-1, p.getNumJoints(self.robot)):
            p.changeDynamics(
                self.robot, link, activationState=pybullet.ACTIVATION_STATE_DISABLE_SLEEPING
            )
        # the fingers are coupled like a rack and pinion: they close symmetrically and centre the
        # object (gear constraint as in PyBullet's own Panda example; a stiffer one jams on release)
        gear = p.createConstraint(
            self.robot,
            self.finger_joints[0],
            self.robot,
            self.finger_joints[1],
            jointType=pybullet.JOINT_GEAR,
            jointAxis=[0, 1, 0],
            parentFramePosition=[0, 0, 0],
            childFramePosition=[0, 0, 0],
        )
        p.changeConstraint(gear, gearRatio=-1, erp=0.1, maxForce=GEAR_MAX_FORCE)
        q0 = L.home if q is None else np.asarray(q, dtype=np.float64)
        for j, v in zip(self.arm_joints, q0):
            p.resetJointState(self.robot, j, float(v))
        for j in self.finger_joints:
            p.resetJointState(self.robot, j, FINGER_MAX_OPENING)
        # the per-tick calls, bound once (constant arguments fixed)
        bind = self.sim.bind
        self._arm_servo = bind(
            pybullet.setJointMotorControlArray,
            self.robot,
            self.arm_joints,
            pybullet.POSITION_CONTROL,
            forces=list(ARM_MAX_TORQUE),
            positionGains=[ARM_POSITION_GAIN] * 6,
            velocityGains=[ARM_VELOCITY_GAIN] * 6,
        )
        self._finger_servo = bind(
            pybullet.setJointMotorControlArray,
            self.robot,
            self.finger_joints,
            pybullet.POSITION_CONTROL,
            forces=[FINGER_FORCE] * 2,
            positionGains=[FINGER_POSITION_GAIN] * 2,
            velocityGains=[1.0] * 2,
        )
        self._arm_states = bind(pybullet.getJointStates, self.robot, self.arm_joints)
        self._finger_states = bind(pybullet.getJointStates, self.robot, self.finger_joints)
        self.q_cmd = q0.copy()
        self.s_cmd = FINGER_MAX_OPENING
        self._s_sent = None
        self.items = []
        for it in items or []:
            self.items.append(_Item(it, self._make_produce(it)))
        self.lifted = set()
        self._next_lifted_check = 0
        self._apply_commands()

    def _make_bin(self) -> int:
        p = self.sim.p
        L = self.layout
        cx, cy = L.bin_centre
        h, w, t = L.bin_half, L.bin_wall, BIN_THICKNESS
        boxes = [
            ((h + t, t, w / 2), (0, h + t, w / 2)),
            ((h + t, t, w / 2), (0, -h - t, w / 2)),
            ((t, h, w / 2), (h + t, 0, w / 2)),
            ((t, h, w / 2), (-h - t, 0, w / 2)),
            ((h, h, t / 2), (0, 0, t / 2)),
        ]
        cols = [p.createCollisionShape(pybullet.GEOM_BOX, halfExtents=e) for e, _ in boxes]
        vis = [
            p.createVisualShape(pybullet.GEOM_BOX, halfExtents=e, rgbaColor=[0.35, 0.45, 0.6, 1])
            for e, _ in boxes
        ]
        base = (self.T_WB @ np.array([cx, cy, L.table_z, 1.0]))[:3]
        return p.createMultiBody(
            0,
            -1,
            -1,
            base.tolist(),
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

    def _make_produce(self, it: Placed) -> int:
        p = self.sim.p
        s = it.spec
        rgba = list(s.rgba)
        shift = self.faults.colour_shift_deg
        if shift:
            import colorsys

            h, l_, sat = colorsys.rgb_to_hls(*rgba[:3])
            rgba[:3] = colorsys.hls_to_rgb((h + shift / 360.0) % 1.0, l_, sat)
        if s.shape == "sphere":
            col = p.createCollisionShape(pybullet.GEOM_SPHERE, radius=it.radius)
            vis = p.createVisualShape(pybullet.GEOM_SPHERE, radius=it.radius, rgbaColor=rgba)
            quat = [0, 0, 0, 1]
        else:
            col = p.createCollisionShape(pybullet.GEOM_CAPSULE, radius=it.radius, height=it.length)
            vis = p.createVisualShape(
                pybullet.GEOM_CAPSULE, radius=it.radius, length=it.length, rgbaColor=rgba
            )
            # lying on its side, long axis along yaw
            quat = p.getQuaternionFromEuler([0.0, np.pi / 2, 0.0])
            quat = p.multiplyTransforms(
                [0, 0, 0], p.getQuaternionFromEuler([0, 0, it.yaw]), [0, 0, 0], quat
            )[1]
        pos = (self.T_WB @ np.array([it.x, it.y, self.layout.table_z + it.radius, 1.0]))[:3]
        body = p.createMultiBody(s.mass, col, vis, pos.tolist(), quat)
        # produce at rest may sleep (it wakes when touched): half the cost of a step otherwise
        p.changeDynamics(
            body,
            -1,
            lateralFriction=PRODUCE_FRICTION,
            rollingFriction=0.001,
            spinningFriction=0.001,
            activationState=pybullet.ACTIVATION_STATE_ENABLE_SLEEPING,
        )
        return body

    # -- commands and readings (used through RigIO) ----------------------------------------------
    def _apply_commands(self, qd_cmd=None) -> None:
        """Send the arm's targets (and feed-forward velocities; ``None``: zero) to its servos, and
        the fingers' target if it changed."""
        self._arm_servo(
            targetPositions=self.q_cmd.tolist(),
            targetVelocities=_ZERO6
            if qd_cmd is None
            else np.asarray(qd_cmd, dtype=np.float64).tolist(),
        )
        if self.s_cmd != self._s_sent:  # motor targets persist in PyBullet: send only a change
            self._finger_servo(targetPositions=[self.s_cmd] * 2)
            self._s_sent = self.s_cmd

    def wake_items(self, radius: float = WAKE_RADIUS) -> None:
        """Wake the produce near the hand. Resting produce may sleep (an awake item costs as much as
        the rest of a step); a sleeping body is not woken when a finger moves *away* from it, and
        would hang in the air when the hand opens. The world calls this whenever the finger command
        changes; only items within ``radius`` (m) of the palm can be touched by it."""
        hand = self.sim.link_pose(self.robot, self.tool_link)[:3, 3]
        for it in self.items:
            pos = self.sim.p.getBasePositionAndOrientation(it.body)[0]
            if np.linalg.norm(np.asarray(pos) - hand) < radius:
                self.sim.p.changeDynamics(
                    it.body, -1, activationState=pybullet.ACTIVATION_STATE_WAKE_UP
                )

    def sleep_resting_items(
        self, v_max: float = REST_SPEED, w_max: float = REST_SPIN, away_from_hand: bool = False
    ) -> int:
        """Put produce that has come to rest to sleep now (Bullet waits 2 s of rest before it lets
        a body sleep; a new scene's produce would be awake, and costly, through the whole
        approach). Returns how many items were put to sleep; moving ones (and, with
        ``away_from_hand``, those the hand could be touching) are left alone. :class:`RigIO` calls
        it every :data:`SLEEP_CHECK_S`."""
        n = 0
        hand = self.sim.link_pose(self.robot, self.tool_link)[:3, 3] if away_from_hand else None
        for it in self.items:
            if hand is not None:
                pos = self.sim.p.getBasePositionAndOrientation(it.body)[0]
                if np.linalg.norm(np.asarray(pos) - hand) < WAKE_RADIUS:
                    continue  # the hand may be touching it
            v, w = self.sim.p.getBaseVelocity(it.body)
            if np.linalg.norm(v) < v_max and np.linalg.norm(w) < w_max:
                self.sim.p.changeDynamics(
                    it.body, -1, activationState=pybullet.ACTIVATION_STATE_SLEEP
                )
                n += 1
        return n

    def watch(self) -> None:
        """The world's own bookkeeping after a control tick (:class:`RigIO` calls it): every
        :data:`LIFTED_CHECK_S`, note the items lifted clear of the table (:attr:`lifted`, for the
        scorer only; it only reads poses, so the physics is untouched)."""
        if self.sim.steps < self._next_lifted_check:
            return
        self._next_lifted_check = self.sim.steps + int(round(LIFTED_CHECK_S / self.sim.time_step))
        rest_z = self.T_WB[2, 3] + self.layout.table_z + LIFTED_CLEARANCE
        for i, it in enumerate(self.items):
            if self.sim.p.getBasePositionAndOrientation(it.body)[0][2] > rest_z + it.placed.radius:
                self.lifted.add(i)

    def joint_readings(self) -> np.ndarray:
        return np.array([s[0] for s in self._arm_states()])

    def finger_readings(self) -> np.ndarray:
        return np.array([s[0] for s in self._finger_states()])

    def render(self) -> np.ndarray:
        """The fixed camera's RGB image (H, W, 3) uint8, rendered on the CPU (ER_TINY_RENDERER).

        The table fills the whole view and costs two thirds of a full render, yet it never moves
        and, without shadows, nothing that moves changes one of its pixels. So it is rendered once
        (:meth:`_background`) and every frame renders only the rest, then takes each pixel from
        whichever is nearer the camera (a depth test, as the renderer's own z-buffer does). The
        result is the full render's image (tests/sim/bench/test_rig.py holds them equal).
        """
        p = self.sim.p
        if self.gui:  # hiding the table would make it blink in PyBullet's window
            return self.render_full()
        if self._bg is None:
            self._bg = self._background()
        bg_rgb, bg_depth = self._bg
        p.changeVisualShape(
            self.table, -1, rgbaColor=TABLE_RGBA[:3] + (0.0,)
        )  # the renderer skips it
        try:
            rgb, depth = self._render_raw(p)
        finally:
            p.changeVisualShape(self.table, -1, rgbaColor=TABLE_RGBA)
        # later draws win depth ties in the renderer, and the table is drawn first: <= keeps that
        rgb = np.where((depth <= bg_depth)[..., None], rgb, bg_rgb)
        return self._sensor(rgb)

    def render_full(self) -> np.ndarray:
        """The same image rendered in one pass, table included (slower; for tests and studies)."""
        rgb, _ = self._render_raw(self.sim.p)
        return self._sensor(rgb)

    def _sensor(self, rgb: np.ndarray) -> np.ndarray:
        """What the camera's sensor makes of a rendered image: the scene's pixel noise, if any."""
        sigma = self.faults.pixel_noise
        if sigma > 0:
            noise = self._noise_rng.normal(0.0, sigma, rgb.shape)
            return np.clip(rgb + noise, 0, 255).astype(np.uint8)
        return rgb

    def frame_lost(self) -> bool:
        """Whether the next camera frame does not arrive (the scene's lost frames, seeded)."""
        p = self.faults.dropped_frames
        return p > 0 and self._drop_rng.random() < p

    def _render_raw(self, p) -> tuple[np.ndarray, np.ndarray]:
        w, h = self.layout.image_size
        img = p.getCameraImage(
            w,
            h,
            self._view,
            self._proj,
            renderer=pybullet.ER_TINY_RENDERER,
            flags=pybullet.ER_NO_SEGMENTATION_MASK,
            shadow=0,
        )
        rgb = np.ascontiguousarray(
            np.reshape(np.asarray(img[2], dtype=np.uint8), (h, w, 4))[..., :3]
        )
        return rgb, np.reshape(np.asarray(img[3], dtype=np.float32), (h, w))

    def _background(self) -> tuple[np.ndarray, np.ndarray]:
        """The table alone through the camera (image and depth), rendered in a scratch client."""
        with Simulation() as scratch:
            _make_table(scratch.p)
            return self._render_raw(scratch.p)

    # -- ground truth (scoring and tests only) ---------------------------------------------------
    def item_position_B(self, i: int) -> np.ndarray:
        """Where item ``i`` really is, in the base frame."""
        T_WI = self.sim.body_pose(self.items[i].body)
        return (np.linalg.inv(self.T_WB) @ T_WI)[:3, 3]

    def true_T_BC(self) -> np.ndarray:
        return np.linalg.inv(self.T_WB) @ self.T_WC_true

    def true_camera(self) -> tuple[PinholeCamera, np.ndarray]:
        """The rendering camera's model recovered from PyBullet's matrices, and its pose T_BC."""
        w, h = self.layout.image_size
        K, T_WC = camera_from_pybullet(self._view, self._proj, w, h)
        return PinholeCamera(K, w, h), np.linalg.inv(self.T_WB) @ T_WC

    def in_bin(self, i: int) -> bool:
        L = self.layout
        x, y, z = self.item_position_B(i)
        cx, cy = L.bin_centre
        return abs(x - cx) < L.bin_half and abs(y - cy) < L.bin_half and z < L.table_z + L.bin_wall

    def truth(self) -> Truth:
        """The scorer's view of the trial now (:func:`labkit.sim.task.score`): the items in the
        bin, the target peppers, and the items lifted clear of the table since the reset."""
        return Truth(
            delivered=[i for i in range(len(self.items)) if self.in_bin(i)],
            targets=[i for i, it in enumerate(self.items) if it.placed.spec.target],
            taken=self.lifted,
        )

    def contacts(self, body_a: int, body_b: int, link_a: int | None = None) -> int:
        pts = self.sim.p.getContactPoints(bodyA=body_a, bodyB=body_b)
        return sum(1 for c in pts if link_a is None or c[3] == link_a)

    def close(self) -> None:
        self.sim.close()
        self._urdf_dir.cleanup()


class RigIO(SimIO):
    """The controller's I/O: camera, joint and finger readings, commands and the clock.

    This is all a controller gets. It cannot see body poses or the camera's pose.

    Parameters
    ----------
    world : BenchWorld
    control_substeps : int
        Physics steps per control tick (1: the controller runs at the physics rate, 240 Hz).
    """

    def __init__(self, world: BenchWorld, control_substeps: int = 1):
        super().__init__(world, control_substeps)
        self._next_sleep_check = 0

    def _after_tick(self) -> None:
        w = self._w
        if w.sim.steps >= self._next_sleep_check:
            self._next_sleep_check = w.sim.steps + int(round(SLEEP_CHECK_S / TIME_STEP))
            w.sleep_resting_items(away_from_hand=True)
        w.watch()
        super()._after_tick()

    def capture(self) -> np.ndarray | None:
        """Take a picture with the fixed camera (RGB uint8); ``None`` if the frame was dropped."""
        w = self._w
        if w.frame_lost():
            return None
        img = w.render()
        self._captured()
        return img

    def joints(self) -> np.ndarray:
        """The arm's six joint readings (rad)."""
        return self._w.joint_readings()

    def fingers(self) -> np.ndarray:
        """The two finger readings (m from the TCP plane; 0 = closed)."""
        return self._w.finger_readings()

    def command(self, q, qd=None) -> None:
        """Set the arm's joint targets (and feed-forward velocities) and run one control tick."""
        self._w.q_cmd = np.asarray(q, dtype=np.float64).copy()
        self._tick(qd)

    def grip(self, opening: float) -> None:
        """Set the fingers' target opening (m each; 0 closes them with the full squeeze force)."""
        s = float(np.clip(opening, 0.0, FINGER_MAX_OPENING))
        if s != self._w.s_cmd:
            self._w.wake_items()
        self._w.s_cmd = s
