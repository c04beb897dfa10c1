"""The row world for the harvest (ground truth): people who walk and keep clear, and the base's
footprint as a collision shape that the scorer asks PyBullet about.

:class:`HarvestWorld` is a :class:`~labkit.sim.row.world.RowWorld` (the same rows, base, wheels
and lidar) with three additions, all on the truth side:

- **People** walk to and fro as :class:`~labkit.sim.row.layout.Person` says, kinematically, one
  control tick at a time (:meth:`HarvestWorld.step_people`), and walk round the base at
  :data:`PERSON_CLEARANCE` as people do -- except in the way of the moving base (ahead of it,
  within its width), where they walk on: stopping the base before it reaches them is the
  protective field's job, and a base that drives into someone scores a collision.
- **The footprint**: a collision-only box of the base's size (section 3.2: 1000 x 550 x 1400 mm)
  in collision group 0, so the lidar's rays (``rayTestBatch``) pass it as they pass the visual
  base, and PyBullet's closest-point query (``getClosestPoints``, which ignores the filter) still
  measures it against every solid. :meth:`HarvestWorld.contacts` names what it touches now.
- **The clock** can be moved on while the base stands still (:meth:`HarvestWorld.wait`: a pick's
  simulated time, during which people keep walking).
"""

from __future__ import annotations

import math

import numpy as np

from labkit.mobile.se2 import inverse, points_to
from labkit.sim.client import pybullet
from labkit.sim.row.world import CONTROL_DT, RowWorld

__all__ = ["HarvestWorld", "PERSON_CLEARANCE", "CONTACT_MARGIN"]

#: A walking person keeps this far (m) from the base's footprint when they can.
PERSON_CLEARANCE = 0.30
#: Seconds a person waits for the base before walking round it.
PERSON_PATIENCE = 2.0
#: Two shapes closer than this (m) touch (PyBullet's closest points, distance <= margin).
CONTACT_MARGIN = 0.0


class HarvestWorld(RowWorld):
    """:class:`~labkit.sim.row.world.RowWorld` with walking people and a footprint for contacts.

    Attributes
    ----------
    kind_of : dict
        Body id -> what it is (``wall``, ``block``, ``post``, ``crate``, ``trolley``, ``plant``,
        ``person`` ...), for naming contacts.
    offsets : ndarray, (P, 2)
        How far each person is off their lane (m, in W), walking round the base.
    """

    def __post_init__(self):
        self.kind_of: dict[int, str] = {}
        super().__post_init__()
        self.offsets = np.zeros((len(self.scene.people), 2))
        self.positions = np.array(
            [p.position(self.time) for p in self.scene.people], dtype=np.float64
        ).reshape(-1, 2)
        self.waited = np.zeros(len(self.scene.people))
        self.rounding = np.zeros(len(self.scene.people), dtype=bool)
        #: Each person's own walking time along their lane (it stops while they wait).
        self.clocks = np.full(len(self.scene.people), float(self.time))
        for body in self.people_bodies:
            self.kind_of[body] = "person"
        B = self.base
        col = self.sim.p.createCollisionShape(
            pybullet.GEOM_BOX, halfExtents=[0.5 * B.length, 0.5 * B.width, 0.5 * B.height]
        )
        self.footprint = self.sim.p.createMultiBody(0, col, -1, [0, 0, 0.5 * B.height])
        self.sim.p.setCollisionFilterGroupMask(self.footprint, -1, 0, 0)
        bind = self.sim.bind  # the calls of every tick, bound once
        self._reset_pose = bind(pybullet.resetBasePositionAndOrientation)
        self._aabb, self._overlapping = bind(pybullet.getAABB), bind(pybullet.getOverlappingObjects)
        self._closest = bind(pybullet.getClosestPoints)
        self._place_people()

    # -- building: remember what each body is -----------------------------------------------
    def _compound(self, group) -> int:
        body = super()._compound(group)
        self.kind_of[body] = group[0].kind
        return body

    def _plant(self, plant) -> None:
        n0 = self.sim.p.getNumBodies()
        super()._plant(plant)
        for body in range(n0, self.sim.p.getNumBodies()):
            self.kind_of[body] = "plant"

    # -- people ------------------------------------------------------------------------------
    def people_positions(self) -> np.ndarray:
        """Where each person stands now, ``(P, 2)`` in W."""
        return self.positions.copy()

    def _place_people(self) -> None:
        reset = getattr(self, "_reset_pose", None) or self.sim.p.resetBasePositionAndOrientation
        for person, body, c in zip(self.scene.people, self.people_bodies, self.positions):
            reset(body, [float(c[0]), float(c[1]), 0.5 * person.height], [0, 0, 0, 1])

    def footprint_distance(self, points_W) -> np.ndarray:
        """Distance (m) from points ``(..., 2)`` in W to the base's footprint now (0 inside)."""
        p = points_to(inverse(self.pose), np.asarray(points_W, dtype=np.float64))
        half = np.array([0.5 * self.base.length, 0.5 * self.base.width])
        return np.linalg.norm(np.maximum(np.abs(p) - half, 0.0), axis=-1)

    def _footprint_distance_of(self, c) -> float:
        """:meth:`footprint_distance` of one point ``(2,)``, in scalars (every person, every
        tick)."""
        x, y, th = self.pose.tolist()
        cs, sn = math.cos(th), math.sin(th)
        dx, dy = float(c[0]) - x, float(c[1]) - y
        u = max(abs(cs * dx + sn * dy) - 0.5 * self.base.length, 0.0)
        v = max(abs(cs * dy - sn * dx) - 0.5 * self.base.width, 0.0)
        return math.hypot(u, v)

    def step_people(self, dt: float = CONTROL_DT) -> None:
        """Walk everyone on by ``dt`` along their lanes (:meth:`Person.position` of their own
        walking time, which stands still while they wait).

        People watch the base but do not jump out of its way: a step that would bring someone
        closer than they are and within :data:`PERSON_CLEARANCE` of the footprint is not taken
        (they wait); after :data:`PERSON_PATIENCE` seconds of waiting they walk round the base
        at that distance. A base that drives up to someone is not avoided: stopping it before
        it reaches them is the protective field's job. After a detour they drift back to their
        lane at their walking speed.
        """
        half = np.array([0.5 * self.base.length, 0.5 * self.base.width])
        for k, person in enumerate(self.scene.people):
            lane = person.position(self.clocks[k] + dt)
            if self.rounding[k]:  # walking round the base until the lane is clear of it
                c = self._round(person, lane, half)
                self.rounding[k] = not np.array_equal(c, lane)
                self.clocks[k] += dt
                if self.rounding[k]:
                    self.offsets[k] = c - lane
                    self.positions[k] = c
                    continue  # else: back to the lane from the detour, drifting (below)
                lane = person.position(self.clocks[k])
                self.clocks[k] -= dt
            off = self.offsets[k]
            n = float(np.linalg.norm(off))
            if n > 0.0:
                off = off * max(0.0, n - person.speed * dt) / n
            c = lane + off
            d_new = self._footprint_distance_of(c) - person.radius
            d_old = self._footprint_distance_of(self.positions[k]) - person.radius
            if d_new >= PERSON_CLEARANCE or d_new >= d_old - 1e-9:
                self.waited[k] = 0.0
            elif self.waited[k] < PERSON_PATIENCE:  # wait where they are
                self.waited[k] += dt
                continue
            else:  # walk round the base at the clearance, past its side
                self.waited[k] = 0.0
                self.rounding[k] = True
                c = self._round(person, lane, half)
            self.clocks[k] += dt
            self.offsets[k] = c - lane
            self.positions[k] = c

    def _round(self, person, lane, half) -> np.ndarray:
        """Where ``person``, walking round the base, stands for lane point ``lane``: out to the
        clearance across their walking direction (past the base's side), along it as they go."""
        need = PERSON_CLEARANCE + person.radius
        p = points_to(inverse(self.pose), lane)
        if float(np.linalg.norm(p - np.clip(p, -half, half))) >= need:
            return lane
        d = points_to(inverse([0.0, 0.0, self.pose[2]]), np.subtract(person.b, person.a))
        j = int(np.argmin(np.abs(d)))  # the base's axis most across the walk
        out = p.copy()
        out[j] = np.copysign(half[j] + need, p[j] if abs(p[j]) > 1e-9 else 1.0)
        return compose_point(self.pose, out)

    def step_base(self, v_cmd: float, w_cmd: float, dt: float = CONTROL_DT) -> None:
        """The base's tick (:meth:`RowWorld.step_base`), and everyone walks on."""
        super().step_base(v_cmd, w_cmd, dt)
        self.step_people(dt)

    def wait(self, seconds: float, dt: float = CONTROL_DT) -> None:
        """Let ``seconds`` pass with the base standing still (people walk on)."""
        t_end = self.time + max(0.0, float(seconds))
        while self.time < t_end - 1e-12:
            self.time = min(self.time + dt, t_end)
            self.step_people(dt)

    # -- the scorer's contacts -----------------------------------------------------------------
    def contacts(self) -> dict[int, str]:
        """What the base's footprint touches now (body id -> kind): PyBullet's
        closest points within :data:`CONTACT_MARGIN` of every body whose box overlaps it."""
        x, y, th = self.pose.tolist()
        q = [0.0, 0.0, math.sin(0.5 * th), math.cos(0.5 * th)]  # about z
        self._reset_pose(self.footprint, [x, y, 0.5 * self.base.height], q)
        self._place_people()
        lo, hi = self._aabb(self.footprint)
        out = {}
        for body, _ in self._overlapping(lo, hi) or ():
            if body in (self.footprint, self.robot) or body not in self.kind_of:
                continue
            if self._closest(self.footprint, body, CONTACT_MARGIN):
                out[body] = self.kind_of[body]
        return out


def compose_point(pose, p) -> np.ndarray:
    """A point ``p`` (2,) of the frame at ``pose``, in W."""
    c, sn = np.cos(pose[2]), np.sin(pose[2])
    return np.array([pose[0] + c * p[0] - sn * p[1], pose[1] + sn * p[0] + c * p[1]])
