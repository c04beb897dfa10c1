"""Recording a trial for replay (``labkit pick --record PATH``, the meshcat replay of labkit.viz).

A recording is visual data, not controller input: it stores readings of the rig and the true poses
of the produce at :data:`RECORD_RATE_HZ`, plus the scene, in one ``.npz`` file. :class:`Recorder`
records the bench (arm joints, fingers); a rig with other readings subclasses it and names its own
:attr:`Recorder.CHANNELS` (the greenhouse's gantry axes and stroke, for example).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

__all__ = [
    "Recorder",
    "load_recording",
    "recording_keys",
    "RECORD_RATE_HZ",
    "SCENARIO_CHANNELS",
]

#: Frames per simulated second in a recording.
RECORD_RATE_HZ = 30.0
#: The channels of each scenario's recording (its ``scenario`` key; a recording without one is a
#: bench recording). Named here, without PyBullet, so that ``labkit view`` can check a file.
SCENARIO_CHANNELS: dict[str, tuple[str, ...]] = {
    "bench": ("q", "fingers"),
    "greenhouse": ("axes", "stroke"),
    "row": ("pose", "belief", "scan", "particles", "people"),  # labkit.sim.row.record
}


def recording_keys(scenario: str = "bench") -> tuple[str, ...]:
    """The arrays a recording of ``scenario`` holds: ``t``, its channels, ``items``, ``meta``.

    >>> recording_keys("greenhouse")
    ('t', 'axes', 'stroke', 'items', 'meta')
    """
    return ("t", *SCENARIO_CHANNELS[scenario], "items", "meta")


class Recorder:
    """Collects frames while attached to a rig's world and I/O (the bench's by default).

    Each name in :attr:`CHANNELS` is a list attribute (``rec.q``, ``rec.fingers`` ...) filled by
    :meth:`frame`, and an array of the saved file; ``items`` holds the produce poses.
    """

    #: What the recording says it is (its ``scenario`` key, a key of :data:`SCENARIO_CHANNELS`).
    SCENARIO: str = "bench"
    #: Readings recorded per frame, besides the time ``t`` and the produce poses ``items``.
    CHANNELS: tuple[str, ...] = SCENARIO_CHANNELS["bench"]

    def __init__(self, rate_hz: float = RECORD_RATE_HZ):
        self.rate_hz = float(rate_hz)
        self.t, self.items = [], []
        for name in self.CHANNELS:
            setattr(self, name, [])
        self._world = self._io = None
        self._next = 0.0
        self.meta: dict = {}

    # -- what a rig records: override these two -------------------------------------------------
    def scene_meta(self, world) -> dict:
        """What the replay needs to draw the scene (the bench's produce, true camera and layout)."""
        return {
            "items": [
                dict(
                    name=it.placed.spec.name,
                    radius=it.placed.radius,
                    length=it.placed.length,
                    shape=it.placed.spec.shape,
                    rgba=list(it.placed.spec.rgba),
                )
                for it in world.items
            ],
            "T_BC_true": world.true_T_BC().tolist(),
            "layout": dict(
                table_z=world.layout.table_z,
                bin_centre=list(world.layout.bin_centre),
                bin_half=world.layout.bin_half,
                bin_wall=world.layout.bin_wall,
            ),
        }

    def frame(self, world, io) -> tuple[dict, list]:
        """One frame: ``({channel: reading}, [produce poses])`` (bench: poses in the base frame)."""
        T_BW = np.linalg.inv(world.T_WB)
        return {"q": io.joints(), "fingers": io.fingers()}, [
            T_BW @ world.sim.body_pose(it.body) for it in world.items
        ]

    # -- the mechanism --------------------------------------------------------------------------
    def attach(self, world, io) -> None:
        self._world, self._io = world, io
        self.meta = self.scene_meta(world)
        io.tick_hooks.append(self._tick)
        self._next = io.time
        self._tick()

    def _tick(self) -> None:
        io = self._io
        if io.time + 1e-9 < self._next:
            return
        self._next += 1.0 / self.rate_hz
        readings, poses = self.frame(self._world, io)
        self.t.append(io.time)
        for name in self.CHANNELS:
            getattr(self, name).append(readings[name])
        self.items.append(poses)

    def detach(self) -> None:
        if self._io is not None and self._tick in self._io.tick_hooks:
            self._io.tick_hooks.remove(self._tick)

    def save(self, path, result=None) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        meta = dict(self.meta, result=None if result is None else result.to_json())
        arrays = {name: np.array(getattr(self, name)) for name in ("t", *self.CHANNELS, "items")}
        np.savez_compressed(path, **arrays, scenario=np.array(self.SCENARIO), meta=json.dumps(meta))
        return path


def load_recording(path) -> dict:
    """A recording as a dict of arrays: ``t`` (N,), its channels (bench: ``q`` (N, 6), ``fingers``
    (N, 2); greenhouse: ``axes`` (N, 3), ``stroke`` (N,)), ``items`` (N, M, 4, 4), ``meta``, and
    ``scenario`` (a str; ``"bench"`` for a recording that does not say)."""
    with np.load(path, allow_pickle=False) as z:
        out = {k: z[k] for k in z.files if k not in ("meta", "scenario")}
        out["meta"] = json.loads(str(z["meta"]))
        out["scenario"] = str(z["scenario"]) if "scenario" in z.files else "bench"
    return out
