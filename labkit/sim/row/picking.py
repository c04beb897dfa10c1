r"""Picking at a stop: the greenhouse scenario's pipeline on the row's plants.

The row's base carries the greenhouse scenario's gantry, cameras and pruner (section 3.2) on its
left side. At a stop the picking physics is the greenhouse scenario's, not a shortcut: for the
plant in front of the gantry, a :class:`~labkit.sim.greenhouse.world.GreenhouseWorld` is built
from the *true* pose of that plant relative to the base (the world is the truth), its
:class:`~labkit.sim.greenhouse.control.GreenhouseCoordinator` picks with its stereo vision on its
cameras (it sees nothing else), and :func:`labkit.sim.task.score` scores each pick from that
world's truth. Between stops the gantry is home and the stroke retracted (stowed).

Two sides. The world's, :class:`RowPicker` (the truth, the per-plant world, its cameras and
physics, the scorer: :meth:`~RowPicker.look_frames` and the stop's loop
:meth:`~RowPicker.stop_picks`), and the robot's, :class:`GantryPicker` (the vision with the
set-up's calibration, the greenhouse coordinator and its gantry controller), which sees only
pictures and readings through a greenhouse I/O. In one process (``labkit row``) the two run
together on the world's own I/O (:meth:`RowPicker.look`, :meth:`RowPicker.pick_here`); in
``labkit row --processes`` the robot's side runs in the arm process over the bus
(:mod:`labkit.bus.row`), with the same results bit for bit.

Frames. The gantry frame G (:mod:`labkit.sim.greenhouse.layout`: x the depth, towards the plant;
y to the left seen from the gantry; z up) sits on the base's left side: G's x is the base's +y,
G's y the base's -x, at :data:`GANTRY_B` in the base frame B (the cameras' plane over the base's
left edge, as :mod:`labkit.sim.row.world` draws the robot). Each greenhouse world is the gantry
frame shifted sideways so that the plant's main stem stands at y = 0, as that world builds it
(its ``gantry_origin`` moved by the same amount): exact for the peppers, leaves and stem of that
plant, whatever the base's heading error. Neighbouring plants (0.5 m away) are out of the
cameras' view from the gantry's range and are left out of it.

The working window (:data:`labkit.mobile.plan.DEFAULT_WINDOW`) follows from these numbers: the
blade point at the end of its 80 mm stroke reaches stems at gantry-frame depth
:math:`0.16 \ldots 0.34` m, sideways :math:`\pm 0.115` m and height :math:`0.87 \ldots 1.05` m
(:class:`~labkit.sim.greenhouse.layout.GreenhouseLayout`), i.e. in B a 230 x 180 x 180 mm box
about :math:`(0, 0.30 + 0.25, 0.96)` m (:func:`window_from_greenhouse`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from labkit.mobile.plan import WorkingWindow
from labkit.mobile.se2 import inverse, points_to
from labkit.sim.greenhouse.layout import DEFAULT_GREENHOUSE, GreenhouseLayout, GreenhouseScene
from labkit.sim.greenhouse.layout import HangingPepper as _HP
from labkit.sim.row.layout import RIPE_COLOURS
from labkit.sim.task import Truth, score

__all__ = [
    "GANTRY_B",
    "window_from_greenhouse",
    "gantry_from_base",
    "base_from_gantry",
    "cut_point",
    "PickAttempt",
    "PickSummary",
    "INTERRUPTED",
    "picking_vision",
    "GantryPicker",
    "RowPicker",
    "calibration_key",
    "calibration_path",
]

#: The gantry frame's origin (floor level under the carriage's reference point) in the base
#: frame B: on the base's centre line along x, 0.30 m to the left (the cameras' plane just past
#: the 550 mm base's left edge).
GANTRY_B = (0.0, 0.30, 0.0)
#: Plants whose main stem is within this distance (m) of the gantry's centre line along the row
#: are in front of it (the cameras see about +-0.23 m at the peppers' depth).
IN_FRONT = 0.30
#: Picks tried at one plant per stop, and failures in a row after which the stop gives up.
MAX_PICKS = 6
MAX_FAILURES = 2
#: The pepper settles this long after the world is built (s), as in the greenhouse rig.
SETTLE_S = 0.3
#: Failures that mean "nothing (more) to pick here" rather than a failed pick.
NOTHING_HERE = ("not_detected",)


def window_from_greenhouse(
    layout: GreenhouseLayout = DEFAULT_GREENHOUSE, gantry_B=GANTRY_B
) -> WorkingWindow:
    """The working window in the base frame (stem points the blade can cut, stroke out): the
    greenhouse gantry's axis ranges moved by the blade's offset, in B."""
    r = layout.ranges + (np.asarray(layout.gantry_origin) + layout.blade_extended)[:, None]
    depth, side, up = r  # G's x, y, z ranges
    size = (side[1] - side[0], up[1] - up[0], depth[1] - depth[0])
    centre = (
        gantry_B[0] - 0.5 * (side[0] + side[1]),
        gantry_B[1] + 0.5 * (depth[0] + depth[1]),
        0.5 * (up[0] + up[1]),
    )
    return WorkingWindow(tuple(float(v) for v in size), tuple(float(v) for v in centre))


def gantry_from_base(points_B, gantry_B=GANTRY_B) -> np.ndarray:
    """Points ``(..., 3)`` in B, in the gantry's floor frame F (x depth = B's y, y = -B's x, z
    up from the floor; the gantry frame G of the greenhouse scenario is F raised to its
    ``gantry_origin``)."""
    p = np.asarray(points_B, dtype=np.float64)
    g = np.asarray(gantry_B, dtype=np.float64)
    return np.stack([p[..., 1] - g[1], -(p[..., 0] - g[0]), p[..., 2] - g[2]], axis=-1)


def base_from_gantry(points_G, gantry_B=GANTRY_B) -> np.ndarray:
    """Inverse of :func:`gantry_from_base`."""
    p = np.asarray(points_G, dtype=np.float64)
    g = np.asarray(gantry_B, dtype=np.float64)
    return np.stack([g[0] - p[..., 1], g[1] + p[..., 0], p[..., 2] + g[2]], axis=-1)


def cut_point(hp: _HP) -> np.ndarray:
    """The middle of a pepper's peduncle (where the pruner cuts), in the pepper's frame."""
    b = np.asarray(hp.branch, dtype=np.float64)
    return b - [0.0, 0.0, 0.5 * hp.peduncle]


def _in_base(pose_WB, points_W) -> np.ndarray:
    q = np.asarray(points_W, dtype=np.float64).reshape(-1, 3)
    return np.column_stack([points_to(inverse(pose_WB), q[:, :2]), q[:, 2]])


@dataclass(frozen=True)
class PickAttempt:
    """One run of the greenhouse coordinator at a stop, scored from the truth.

    ``pepper`` is the row's ``(plant, pepper)`` index of the pepper that reached the tray (None if
    none did); ``failure`` the scorer's failure (None on success); ``sim_time_s`` the pick's
    simulated time; ``stop`` the stop's index."""

    stop: int
    plant: int
    success: bool
    failure: str | None
    pepper: tuple[int, int] | None
    sim_time_s: float
    detail: str = ""
    #: Did the gantry go for a pepper (False: nothing seen, or nothing in reach, here)?
    attempted: bool = True
    #: The greenhouse controller's own failure (its report, not the scorer's; None when it
    #: says it succeeded): what the row's coordinator may act on.
    reported: str | None = None


@dataclass(frozen=True)
class PickSummary:
    """What the stop's loop (:meth:`RowPicker.stop_picks`) needs of a pick's report
    (:class:`~labkit.sim.greenhouse.control.GreenhouseReport`): the controller's own verdict,
    whether the gantry went for a pepper (``t_motion_start``, None if it did not) and its
    detail. The scorer reads ``success`` and ``failure`` only (:func:`labkit.sim.task.score`).
    ``failure`` :data:`INTERRUPTED`: the arm's process died in this pick and its successor
    stowed the gantry (the scorer then counts a pepper its predecessor put in the tray)."""

    success: bool
    failure: str | None
    t_motion_start: float | None
    detail: str = ""

    @classmethod
    def of(cls, rep) -> PickSummary:
        """The summary of a :class:`~labkit.sim.greenhouse.control.GreenhouseReport`."""
        failure = None if rep.failure is None else str(getattr(rep.failure, "value", rep.failure))
        return cls(bool(rep.success), failure, rep.t_motion_start, str(rep.detail))


#: The failure of a pick the arm's process did not live to finish (:class:`PickSummary`).
INTERRUPTED = "interrupted"


def picking_vision(layout: GreenhouseLayout, calibration):
    """The gantry's stereo vision: the greenhouse rig's, looking for ripe colours only
    (:data:`~labkit.sim.row.layout.RIPE_COLOURS`), with the set-up's offsets ``calibration``
    (``(offsets, stem_offsets)``, by colour: :meth:`RowPicker.calibration`)."""
    from labkit.sim.greenhouse.vision import StereoVision

    vision = StereoVision(layout.datasheet_camera(), layout.baseline, RIPE_COLOURS)
    for c in RIPE_COLOURS:
        vision.offsets[c] = np.asarray(calibration[0][c], dtype=np.float64).copy()
        vision.stem_offsets[c] = np.asarray(calibration[1][c], dtype=np.float64).copy()
    return vision


class GantryPicker:
    """The sensing and control side of the picking at a stop: the gantry's stereo vision
    (:func:`picking_vision`) and the greenhouse controller
    (:class:`~labkit.sim.greenhouse.control.GreenhouseCoordinator`, with its gantry
    controller), over any greenhouse I/O (the world's
    :class:`~labkit.sim.greenhouse.world.GreenhouseIO` in one process; the bus's in the arm
    process of ``labkit row --processes``, :mod:`labkit.bus.row`). It knows the gantry's
    datasheet and its calibration, never the world.

    Parameters
    ----------
    layout : GreenhouseLayout
        The gantry's datasheet.
    calibration : tuple of dict
        The set-up's ``(offsets, stem_offsets)`` by colour.
    """

    def __init__(self, layout: GreenhouseLayout, calibration):
        self.layout = layout
        self.vision = picking_vision(layout, calibration)

    def stems(self, io, frames) -> np.ndarray:
        """The stem points ``(N, 3)`` of the ripe peppers seen, in the base frame B, from one
        look per plant in front: ``frames`` a sequence of ``(left, right, axes)`` (the two
        pictures and the axis readings they were taken at, the gantry home)."""
        from labkit.sim.greenhouse.control import GreenhouseCoordinator

        co = GreenhouseCoordinator(io, self.vision, self.layout)
        g0 = np.asarray(self.layout.gantry_origin, dtype=np.float64)  # G is 0.8 m up
        out = []
        for left, right, axes in frames:
            for d in self.vision.detect(left, right):
                stem_G = co.gantry_from_camera(co.stem_estimate(d), axes)
                out.append(base_from_gantry(stem_G + g0))
        return np.asarray(out, dtype=np.float64).reshape(-1, 3)

    def pick(self, io) -> PickSummary:
        """One greenhouse pick with the cameras and gantry of ``io``; its summary."""
        from labkit.sim.greenhouse.control import GreenhouseCoordinator

        return PickSummary.of(GreenhouseCoordinator(io, self.vision, self.layout).run())

    def stow(self, io) -> None:
        """Stow the gantry from wherever it is (a restarted arm, from its readings): the
        pruner open, the stroke retracted, the carriage home
        (:meth:`~labkit.sim.greenhouse.control.GreenhouseCoordinator._recover`)."""
        from labkit.sim.greenhouse.control import GreenhouseCoordinator

        GreenhouseCoordinator(io, self.vision, self.layout)._recover()


class RowPicker:
    """The greenhouse scenario's picking pipeline, on the row's plants (see the module).

    The world's side: one :class:`~labkit.sim.greenhouse.world.GreenhouseWorld` (one PyBullet
    client) rebuilt for each plant at each stop, its backdrop painted rather than rasterised
    (the same pictures, :attr:`~labkit.sim.greenhouse.world.GreenhouseWorld.paint_backdrop`),
    and the scorer (:meth:`look_frames`, :meth:`stop_picks`). The control side is a
    :class:`GantryPicker` (:attr:`control`): the greenhouse rig's vision, calibrated by its
    set-up (:meth:`~labkit.sim.greenhouse.rig.GreenhouseRig.setup`) once per rig and kept on
    disk (:func:`calibration_path`), looking for ripe colours only
    (:data:`~labkit.sim.row.layout.RIPE_COLOURS`: green peppers stay on the plant).
    :meth:`look` and :meth:`pick_here` run the two together in one process; ``labkit row
    --processes`` runs the control side in the arm process (:mod:`labkit.bus.row`).

    Parameters
    ----------
    scene : RowScene
        The row's truth (the plants, their peppers).
    layout : GreenhouseLayout
        The gantry's datasheet (the controller's; the world's copy has its origin moved).
    """

    def __init__(self, scene, layout: GreenhouseLayout = DEFAULT_GREENHOUSE):
        from labkit.sim.greenhouse.rig import GreenhouseRig
        from labkit.sim.greenhouse.world import GreenhouseIO

        self.scene, self.layout = scene, layout
        self.rig = GreenhouseRig(layout, calibrate=False)
        self.rig.world.paint_backdrop = True  # the same pictures, faster (from its next reset)
        #: The set-up's ``(offsets, stem_offsets)`` for the ripe colours: the rig's calibration.
        full = _calibrated_offsets(self.rig)
        self.calibration = tuple({c: d[c].copy() for c in RIPE_COLOURS} for d in full)
        self.control = GantryPicker(layout, self.calibration)
        self.vision = self.control.vision
        self.world = self.rig.world
        self.io = GreenhouseIO(self.world)
        #: Row peppers ``(plant, pepper)`` no longer on their plant (cut; harvested or dropped).
        self.taken: set[tuple[int, int]] = set()
        #: Row peppers that reached the tray.
        self.harvested: set[tuple[int, int]] = set()
        self.attempts: list[PickAttempt] = []

    # -- the truth side: which plant is in front, and its greenhouse world ---------------------
    def plants_in_front(self, pose_WB) -> list[int]:
        """Plants whose stem is within :data:`IN_FRONT` of the gantry's centre line, on the
        gantry's side (truth: which world to build)."""
        xy = np.array([[p.x, p.y] for p in self.scene.plants]).reshape(-1, 2)
        g = gantry_from_base(_in_base(pose_WB, np.column_stack([xy, np.zeros(len(xy))])))
        ok = (np.abs(g[:, 1]) <= IN_FRONT) & (g[:, 0] > 0.0) & (g[:, 0] < 1.0)
        return [int(i) for i in np.flatnonzero(ok)]

    def _build(self, plant: int, pose_WB) -> list[int]:
        """Build plant ``plant``'s greenhouse world seen from the base at ``pose_WB`` (truth);
        returns the row indices of the peppers hung in it, in the world's order."""
        P = self.scene.plants[plant]
        stem_G = gantry_from_base(_in_base(pose_WB, [P.x, P.y, 0.0]))[0]
        shift = np.array([0.0, -stem_G[1], 0.0])  # the greenhouse world: the stem at y = 0
        keep = [k for k in range(len(P.peppers)) if (plant, k) not in self.taken]
        heading_G = float(pose_WB[2]) + 0.5 * np.pi  # G's x axis in W

        def to_world(points_W):
            return gantry_from_base(_in_base(pose_WB, points_W)) + shift

        peppers = tuple(
            replace(P.peppers[k], branch=tuple(float(v) for v in to_world(P.peppers[k].branch)[0]))
            for k in keep
        )
        leaves = tuple(
            replace(
                lf,
                centre=tuple(float(v) for v in to_world(lf.centre)[0]),
                yaw=float(lf.yaw - heading_G),
            )
            for lf in P.leaves
        )
        scene = GreenhouseScene(float(stem_G[0]), peppers, leaves)
        g0 = np.asarray(self.layout.gantry_origin, dtype=np.float64) + shift
        self.world.layout = replace(self.layout, gantry_origin=tuple(float(v) for v in g0))
        self.world.reset(scene)
        self.io.wait(SETTLE_S)
        return keep

    # -- what the controller gets: pictures, and picks ----------------------------------------
    def look_frames(self, pose_WB) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """One look with the cameras from the gantry's home pose, the base at ``pose_WB``
        (truth, to build the world): for each plant in front, ``(left, right, axes)``, its
        two pictures and the axis readings (the cameras' side of :meth:`look`)."""
        out = []
        for plant in self.plants_in_front(pose_WB):
            self._build(plant, pose_WB)
            left, right = self.io.capture_pair()
            out.append((left, right, self.io.axes()))
        return out

    def look(self, pose_WB) -> np.ndarray:
        """One look with the cameras from the gantry's home pose, the base at ``pose_WB``
        (truth, to build the world): the stem points ``(N, 3)`` of the ripe peppers seen, in the
        base frame B (what the controller gets)."""
        return self.control.stems(self.io, self.look_frames(pose_WB))

    def pick_here(self, pose_WB, stop: int) -> list[PickAttempt]:
        """Pick every ripe pepper the pipeline can take at this stop (the base standing at
        ``pose_WB``, truth), each pick scored from its world's truth; returns the attempts
        (:meth:`stop_picks`, each pick run by :attr:`control` on the world's I/O)."""
        picks = self.stop_picks(pose_WB, stop)
        try:
            next(picks)
            while True:
                picks.send(self.control.pick(self.io))
        except StopIteration as done:
            return done.value

    def stop_picks(self, pose_WB, stop: int):
        """The stop's picks, world side (a generator): for each plant in front, up to
        :data:`MAX_PICKS` picks (:data:`MAX_FAILURES` in a row end it), each in the plant's
        world built afresh from the truth. It yields (``None``) when the world is ready for a
        pick and takes the pick's :class:`PickSummary` back (``send``); it scores each from
        its world's truth, and returns the attempts (:class:`PickAttempt`)."""
        out = []
        for plant in self.plants_in_front(pose_WB):
            failures = 0
            for _ in range(MAX_PICKS):
                keep = self._build(plant, pose_WB)
                if not any(self.scene.plants[plant].ripe[k] for k in keep):
                    break  # (truth: no ripe pepper left to simulate)
                t0 = self.io.time
                rep = yield
                self.io.wait(SETTLE_S)
                truth = self._truth(plant, keep)
                outcome = score(truth, rep)
                if rep.failure == INTERRUPTED and truth.delivered:  # in the tray all the same
                    outcome = score(truth, replace(rep, success=True, failure=None))
                for i in truth.taken:
                    self.taken.add((plant, keep[i]))
                pepper = None
                if outcome.success:
                    pepper = (plant, keep[next(iter(truth.delivered))])
                    self.harvested.add(pepper)
                # nothing seen, or nothing in reach: nothing (more) for this stop
                attempted = outcome.success or rep.t_motion_start is not None
                out.append(
                    PickAttempt(
                        stop, plant, outcome.success, outcome.failure, pepper,
                        self.io.time - t0 + SETTLE_S, rep.detail, attempted,
                        None if rep.success else rep.failure,
                    )
                )  # fmt: skip
                if not attempted:
                    break
                failures = 0 if outcome.success else failures + 1
                if failures >= MAX_FAILURES:
                    break
        self.attempts += out
        return out

    def _truth(self, plant: int, keep: list[int]) -> Truth:
        """The scorer's view of one pick: peppers in the tray, the ripe ones (targets), the
        ones cut from the plant (the greenhouse world's indices)."""
        w = self.world
        ripe = self.scene.plants[plant].ripe
        n = len(w.peppers)
        return Truth(
            delivered=[i for i in range(n) if w.in_tray(i)],
            targets=[i for i in range(n) if ripe[keep[i]]],
            taken=[i for i, p in enumerate(w.peppers) if p.stem is None],
        )

    def close(self) -> None:
        self.rig.close()


#: The greenhouse rig's set-up, once per process and layout (it is deterministic: 5 s of wall
#: time each run otherwise), and kept on disk between processes (:func:`calibration_path`).
_OFFSETS: dict = {}
#: The kit's sources whose code decides the set-up's result (the world, its renderer's
#: settings, the vision, the rig's reference positions, the produce's sizes and colours).
CALIBRATION_SOURCES = ("sim/greenhouse", "sim/client.py", "sim/produce.py", "vision")


def calibration_key(layout: GreenhouseLayout) -> str:
    """What the set-up's offsets depend on, hashed (SHA-256, 16 hex digits): the gantry's
    datasheet (``layout``), the sources of :data:`CALIBRATION_SOURCES` and the versions of
    PyBullet, OpenCV and numpy. Like a robot's stored calibration file, valid for this rig
    only: any change to any of them calibrates afresh."""
    import hashlib
    from importlib.metadata import version
    from pathlib import Path

    import cv2

    root = Path(__file__).resolve().parents[2]
    h = hashlib.sha256(repr(layout).encode())
    for rel in CALIBRATION_SOURCES:
        p = root / rel
        for f in sorted(p.rglob("*.py")) if p.is_dir() else [p]:
            h.update(f.relative_to(root).as_posix().encode() + b"\0" + f.read_bytes())
    h.update(f"{version('pybullet')} {cv2.__version__} {np.__version__}".encode())
    return h.hexdigest()[:16]


def calibration_path(layout: GreenhouseLayout):
    """Where the set-up of ``layout`` is stored: the kit's per-user cache directory
    (``$LABKIT_CACHE_DIR``, else the platform's, as for the compiled kernels), then
    ``greenhouse-setup/<calibration_key>.json``."""
    import os
    from pathlib import Path

    from labkit.kinematics._kernels import _user_cache_dir

    root = Path(os.path.dirname(_user_cache_dir()))
    return root / "greenhouse-setup" / f"{calibration_key(layout)}.json"


def _load_offsets(path) -> tuple[dict, dict] | None:
    import json

    try:
        doc = json.loads(path.read_text())
        return tuple(
            {c: np.asarray(v, dtype=np.float64).reshape(3) for c, v in doc[k].items()}
            for k in ("offsets", "stem_offsets")
        )
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return None  # none yet, or unreadable: calibrate


def _store_offsets(path, offsets: tuple[dict, dict]) -> None:
    """Write the offsets (float64 exactly, as JSON's shortest repr) atomically: several
    processes may calibrate at once."""
    import json
    import os
    import tempfile

    doc = {
        k: {c: [float(x) for x in v] for c, v in d.items()}
        for k, d in zip(("offsets", "stem_offsets"), offsets)
    }
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
        with os.fdopen(fd, "w") as f:
            json.dump(doc, f)
        os.replace(tmp, path)
    except OSError:  # a read-only cache: calibrate every process, as before
        pass


def _calibrated_offsets(rig) -> tuple[dict, dict]:
    key = rig.layout
    if key not in _OFFSETS:
        path = calibration_path(key)
        stored = _load_offsets(path)
        if stored is None or not all(c in d for d in stored for c in RIPE_COLOURS):
            rig.setup()
            stored = (
                {c: v.copy() for c, v in rig.vision.offsets.items()},
                {c: v.copy() for c, v in rig.vision.stem_offsets.items()},
            )
            _store_offsets(path, stored)
        _OFFSETS[key] = stored
    return _OFFSETS[key]
