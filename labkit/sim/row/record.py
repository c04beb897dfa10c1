"""Recording a row harvest for replay (``labkit row --record PATH``; ``labkit view --replay``).

Like the bench's and the greenhouse's recordings (:mod:`labkit.sim.record`): visual data, not
controller input, in one ``.npz`` with a ``scenario`` key (``"row"``) and the channels of
:data:`labkit.sim.record.SCENARIO_CHANNELS` ``["row"]``, one frame every
:data:`RECORD_EVERY_SCANS` lidar scans, everything in the greenhouse's frame W:

=============  ================  ==========================================================
``t``          (N,)              simulated time (s)
``pose``       (N, 3)            the base's true pose (x, y, theta)
``belief``     (N, 3)            where the particle filter put it
``scan``       (N, B, 2)         every :data:`RECORD_BEAM_STRIDE`-th return's end point, from
                                 the true lidar pose (NaN: no return)
``particles``  (N, P, 3)         :data:`RECORD_PARTICLES` of the filter's particles
``people``     (N, K, 2)         where the people stood
``items``      (N, M)            1 while each pepper hangs on its plant, 0 once cut
=============  ================  ==========================================================

``meta`` (JSON) holds the solids, the peppers (``items``' order), the picks (time, pepper,
outcome) and the stops, and the run's result.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from labkit.mobile.se2 import compose

__all__ = [
    "RowRecorder",
    "kept_particles",
    "RECORD_EVERY_SCANS",
    "RECORD_BEAM_STRIDE",
    "RECORD_PARTICLES",
]

#: A frame every this many scans (the lidar's 10 Hz: 5 frames per simulated second).
RECORD_EVERY_SCANS = 2
#: Every this many beams of a scan, and this many particles, are kept.
RECORD_BEAM_STRIDE = 4
RECORD_PARTICLES = 100


def kept_particles(particles_M) -> np.ndarray:
    """The :data:`RECORD_PARTICLES` particles a frame keeps, evenly through the filter's."""
    particles_M = np.asarray(particles_M)
    k = np.linspace(0, len(particles_M) - 1, RECORD_PARTICLES).round().astype(np.int64)
    return particles_M[k]


class RowRecorder:
    """Collects frames of a row harvest (:meth:`scan` after every scan) and saves them."""

    SCENARIO = "row"

    def __init__(self):
        self.t, self.pose, self.belief, self.scan_points = [], [], [], []
        self.particles, self.people, self.items = [], [], []
        self._n = 0

    def scan(self, world, scan, belief_M, particles_M, picker) -> None:
        """One scan: keep every :data:`RECORD_EVERY_SCANS`-th."""
        self._n += 1
        if (self._n - 1) % RECORD_EVERY_SCANS:
            return
        self.add(self.world_frame(world, scan, picker), belief_M, kept_particles(particles_M))

    @staticmethod
    def world_frame(world, scan, picker) -> dict:
        """What a frame shows of the world at a scan (the simulator's part: the base's true
        pose, the scan's end points, the people, the peppers hanging), in W."""
        a = scan.spec.angles[::RECORD_BEAM_STRIDE]
        r = np.asarray(scan.ranges[::RECORD_BEAM_STRIDE], dtype=np.float64)
        lidar = world.lidar_pose()
        ends = np.full((len(a), 2), np.nan)
        ok = np.isfinite(r)
        c, s = np.cos(lidar[2] + a[ok]), np.sin(lidar[2] + a[ok])
        ends[ok] = lidar[:2] + r[ok, None] * np.column_stack([c, s])
        items = [
            0 if (i, j) in picker.taken else 1
            for i, p in enumerate(world.scene.plants)
            for j in range(len(p.peppers))
        ]
        return dict(
            t=float(world.time),
            pose=np.asarray(world.pose, dtype=np.float64).copy(),
            dock=world.scene.dock,
            scan=ends,
            people=world.people_positions(),
            items=items,
        )

    def add(self, frame: dict, belief_M, particles_M) -> None:
        """A frame: the world's part (:meth:`world_frame`) and the robot's (its belief and the
        particles kept, :func:`kept_particles`, in the map frame M)."""
        dock = frame["dock"]
        self.t.append(frame["t"])
        self.pose.append(frame["pose"])
        self.belief.append(compose(dock, belief_M))
        self.scan_points.append(frame["scan"])
        self.particles.append(compose(dock, np.asarray(particles_M)))
        self.people.append(frame["people"])
        self.items.append(frame["items"])

    def save(self, path, world, bridge, result) -> Path:
        """Write the recording (:func:`labkit.sim.record.load_recording` reads it); ``bridge``
        holds the picks (``events``: time, attempt) and the true stops."""
        scene, B = world.scene, world.base
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        peppers = [
            dict(
                plant=i, pepper=j, centre=p.centre.tolist(), radius=p.radius, length=p.length,
                rgba=list(p.spec.rgba), ripe=bool(plant.ripe[j]),
            )
            for i, plant in enumerate(scene.plants)
            for j, p in enumerate(plant.peppers)
        ]  # fmt: skip
        index = {(d["plant"], d["pepper"]): k for k, d in enumerate(peppers)}
        picks = [
            dict(
                t=t, plant=a.plant, success=a.success, failure=a.failure,
                item=None if a.pepper is None else index[a.pepper],
            )
            for t, a in bridge.events
            if a.attempted
        ]  # fmt: skip
        L = scene.layout
        meta = dict(
            scenario=self.SCENARIO,
            layout=dict(
                n_rows=L.n_rows, row_length=L.row_length, interior=list(L.interior),
                stem_top=L.stem_top, block_top=L.block_top,
            ),
            solids=[
                dict(
                    kind=s.kind, shape=s.shape, centre=list(s.centre), size=list(s.size),
                    z0=s.z0, z1=s.z1, yaw=s.yaw, rgba=list(s.rgba), lying=s.lying,
                )
                for s in scene.solids
            ],
            plants=[[p.x, p.y] for p in scene.plants],
            people_radius=[p.radius for p in scene.people],
            people_height=[p.height for p in scene.people],
            peppers=peppers,
            picks=picks,
            stops=[np.asarray(s).tolist() for s in bridge.true_stops],
            base=dict(length=B.length, width=B.width, height=B.height),
            result=result.to_json(),
        )  # fmt: skip
        n_people = len(scene.people)
        arrays = dict(
            t=np.asarray(self.t, dtype=np.float64),
            pose=np.asarray(self.pose, dtype=np.float64).reshape(-1, 3),
            belief=np.asarray(self.belief, dtype=np.float64).reshape(-1, 3),
            scan=np.asarray(self.scan_points, dtype=np.float32).reshape(len(self.t), -1, 2),
            particles=np.asarray(self.particles, dtype=np.float32).reshape(
                len(self.t), RECORD_PARTICLES, 3
            ),
            people=np.asarray(self.people, dtype=np.float64).reshape(len(self.t), n_people, 2),
            items=np.asarray(self.items, dtype=np.uint8).reshape(len(self.t), len(peppers)),
        )
        np.savez_compressed(path, **arrays, scenario=np.array(self.SCENARIO), meta=json.dumps(meta))
        return path
