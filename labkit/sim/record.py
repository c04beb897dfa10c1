"""Recording a trial for replay (``labkit pick --record PATH``, the meshcat replay of labkit.viz).

A recording is visual data, not controller input: it stores the arm's joint readings, the finger
readings and the true poses of the produce at :data:`RECORD_RATE_HZ`, plus the scene and the true
camera pose, in one ``.npz`` file.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

__all__ = ["Recorder", "load_recording", "RECORD_RATE_HZ"]

#: Frames per simulated second in a recording.
RECORD_RATE_HZ = 30.0


class Recorder:
    """Collects frames while attached to a rig's world and I/O."""

    def __init__(self, rate_hz: float = RECORD_RATE_HZ):
        self.rate_hz = float(rate_hz)
        self.t, self.q, self.fingers, self.items = [], [], [], []
        self._world = self._io = None
        self._next = 0.0

    def attach(self, world, io) -> None:
        self._world, self._io = world, io
        self.meta = {
            "items": [dict(name=it.placed.spec.name, radius=it.placed.radius, length=it.placed.length,
                           shape=it.placed.spec.shape, rgba=list(it.placed.spec.rgba)) for it in world.items],
            "T_BC_true": world.true_T_BC().tolist(),
            "layout": dict(table_z=world.layout.table_z, bin_centre=list(world.layout.bin_centre),
                           bin_half=world.layout.bin_half, bin_wall=world.layout.bin_wall),
        }
        io.tick_hooks.append(self._tick)
        self._next = io.time
        self._tick()

    def _tick(self) -> None:
        io, w = self._io, self._world
        if io.time + 1e-9 < self._next:
            return
        self._next += 1.0 / self.rate_hz
        self.t.append(io.time)
        self.q.append(io.joints())
        self.fingers.append(io.fingers())
        T_BW = np.linalg.inv(w.T_WB)
        self.items.append([T_BW @ w.sim.body_pose(it.body) for it in w.items])

    def detach(self) -> None:
        if self._io is not None and self._tick in self._io.tick_hooks:
            self._io.tick_hooks.remove(self._tick)

    def save(self, path, result=None) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        meta = dict(self.meta, result=None if result is None else result.to_json())
        np.savez_compressed(path, t=np.array(self.t), q=np.array(self.q), fingers=np.array(self.fingers),
                            items=np.array(self.items), meta=json.dumps(meta))
        return path


def load_recording(path) -> dict:
    """A recording as a dict: ``t`` (N,), ``q`` (N, 6), ``fingers`` (N, 2), ``items`` (N, M, 4, 4), ``meta``."""
    with np.load(path, allow_pickle=False) as z:
        out = {k: z[k] for k in ("t", "q", "fingers", "items")}
        out["meta"] = json.loads(str(z["meta"]))
    return out
