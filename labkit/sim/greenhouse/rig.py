"""One pick trial in the greenhouse: hang a seeded plant, pick, score; and its recording.

:class:`GreenhouseRig` owns one :class:`~labkit.sim.greenhouse.world.GreenhouseWorld` (one PyBullet
client). :meth:`GreenhouseRig.run_trial` rebuilds the scene of a seed from nothing, lets the
coordinator pick, then scores the trial from the ground truth (which stems were cut, which peppers
lie at rest in the tray). The controller never sees the ground truth; the scorer sees nothing else::

    with GreenhouseRig() as rig:
        result = rig.run_trial(seed=1)
        result.success, result.move_to_target_s, result.target_to_station_s
"""

from __future__ import annotations

import json
import queue
import subprocess
import sys
import threading
import time

import numpy as np

from labkit.errors import CalibrationError, ConfigurationError
from labkit.sim.greenhouse.control import GreenhouseCoordinator
from labkit.sim.greenhouse.layout import DEFAULT_GREENHOUSE, R_GC, GreenhouseLayout, sample_scene
from labkit.sim.greenhouse.vision import StereoVision
from labkit.sim.greenhouse.world import GreenhouseIO, GreenhouseWorld
from labkit.sim.record import SCENARIO_CHANNELS, Recorder, load_recording
from labkit.sim.task import TrialResult, error_result, score, scored_result

__all__ = ["GreenhouseRig", "GreenhouseRecorder", "guarded_trials", "load_greenhouse_recording"]

#: The plant settles this long after being hung, and the tray this long after the pick (s).
SETTLE_BEFORE_S = 0.3
SETTLE_AFTER_S = 0.5
#: Surveyed reference positions of the set-up (stem point in the gantry frame, m) and the axes to
#: look from: the home pose and the cutting distance.
REFERENCE_STEMS = (
    ((0.25, 0.0, 0.16), (0.0, 0.0, 0.09)),
    ((0.30, 0.03, 0.12), (0.0, 0.0, 0.09)),
    ((0.25, 0.0, 0.16), (0.09, 0.0, 0.09)),
    ((0.25, -0.02, 0.18), (0.09, 0.0, 0.11)),
)


class GreenhouseRig:
    """The greenhouse picking robot: one world, its I/O, the stereo vision and the coordinator.

    Parameters
    ----------
    layout : GreenhouseLayout
    gui : bool
    """

    def __init__(
        self,
        layout: GreenhouseLayout = DEFAULT_GREENHOUSE,
        gui: bool = False,
        calibrate: bool = True,
    ):
        self.layout = layout
        self.world = GreenhouseWorld(layout=layout, gui=gui)
        self.io = GreenhouseIO(self.world)
        self.vision = StereoVision(layout.datasheet_camera(), layout.baseline)
        self.setup_result = self.setup() if calibrate else None

    def setup(self) -> dict:
        """The set-up phase: measure the stereo offsets of each pepper colour on a reference pepper.

        A technician hangs a reference pepper of each colour from a fixture at surveyed positions
        (:data:`REFERENCE_STEMS`, in front of the home pose) and the rig looks at it from the home
        pose and from the cutting distance. The mean difference between the surveyed and the
        triangulated centroid, then the stem point, becomes the vision's per-colour correction
        (:attr:`StereoVision.offsets`, :attr:`StereoVision.stem_offsets`). Returns the residuals.
        """
        from labkit.sim.greenhouse.control import GreenhouseCoordinator
        from labkit.sim.greenhouse.layout import GreenhouseScene, HangingPepper
        from labkit.sim.greenhouse.vision import STEM_ABOVE_TOP
        from labkit.sim.produce import CATALOGUE

        L, w, io, vis = self.layout, self.world, self.io, self.vision
        co = GreenhouseCoordinator(io, vis, L)
        g0 = np.asarray(L.gantry_origin)
        out, sim_s = {}, 0.0
        for colour in vis.colours:
            spec = CATALOGUE[f"{colour}_pepper"]
            for stage in ("offsets", "stem_offsets"):
                errs = []
                for stem_G, axes in REFERENCE_STEMS:
                    stem_W = g0 + np.asarray(stem_G)
                    hp = HangingPepper(
                        spec, tuple(stem_W + [0, 0, 0.015]), 0.03, spec.radius, spec.length
                    )
                    w.reset(GreenhouseScene(float(stem_W[0]) + 0.05, (hp,), ()), axes=axes)
                    io.wait(0.2)
                    sim_s += io.time  # (every reset restarts the clock)
                    dets = vis.detect(*io.capture_pair())
                    if len(dets) != 1:
                        continue
                    d = dets[0]
                    # the surveyed pepper (where the fixture hangs it) seen from the axes' readings
                    a = io.axes()
                    centre_C = R_GC.T @ (np.asarray(hp.centre) - g0 - a - co.c_left)
                    top_W = np.asarray(hp.centre) + [0, 0, hp.half_height + STEM_ABOVE_TOP]
                    stem_C = R_GC.T @ (top_W - g0 - a - co.c_left)
                    errs.append(centre_C - d.position if stage == "offsets" else stem_C - d.stem)
                if len(errs) < 2:
                    raise CalibrationError(
                        f"the reference {colour} pepper was seen in {len(errs)} of "
                        f"{len(REFERENCE_STEMS)} views; check the set-up"
                    )
                getattr(vis, stage)[colour] = getattr(vis, stage)[colour] + np.mean(errs, axis=0)
                out[(colour, stage)] = float(
                    1000 * np.max(np.linalg.norm(np.asarray(errs) - np.mean(errs, axis=0), axis=1))
                )
        w.reset()
        return {"max_residual_mm": max(out.values()), "sim_s": sim_s}

    def scene(self, seed: int):
        return sample_scene(seed, self.layout)

    def run_trial(
        self, seed: int, trial: int | None = None, recorder=None, coordinator=None
    ) -> TrialResult:
        """Hang scene ``seed``, pick once, score. The same seed gives the same result bit for bit.

        Parameters
        ----------
        seed : int
        trial : int, optional
            The trial's number (default: the seed).
        recorder : GreenhouseRecorder, optional
        coordinator : callable, optional
            ``coordinator(io, vision, layout)`` makes the state machine that picks (default
            :class:`GreenhouseCoordinator`).

        Returns
        -------
        TrialResult
            Scored by :func:`labkit.sim.task.score` from the world's truth. A trial that raised
            anything but a physical impossibility has failure ``"error"`` and the traceback.
        """
        t_wall = time.perf_counter()
        scene = self.scene(seed)
        if coordinator is None:
            coordinator = GreenhouseCoordinator
        self.world.reset(scene)
        if recorder is not None:
            recorder.attach(self.world, self.io)
        try:
            self.io.wait(SETTLE_BEFORE_S)
            t0 = self.io.time
            rep = coordinator(self.io, self.vision, self.layout).run()
            self.io.wait(SETTLE_AFTER_S)
            t_sim = self.io.time - t0
            # -- scoring from the ground truth ---------------------------------------------------
            outcome = score(self.world.truth(), rep)
            kind = None if rep.target is None else rep.target.colour + "_pepper"
            last_cut = self.world.last_cut
            result = scored_result(
                seed,
                trial,
                rep,
                outcome,
                target_kind=kind,
                position_error_mm=None if last_cut is None else 1000.0 * last_cut["distance"],
                sim_time_s=t_sim,
                wall_time_s=time.perf_counter() - t_wall,
            )
        except Exception as exc:  # noqa: BLE001 - a bug outside the coordinator: recorded, not hidden
            result = error_result(seed, trial, exc, time.perf_counter() - t_wall)
        finally:
            if recorder is not None:
                recorder.detach()
        return result

    def close(self) -> None:
        self.world.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class GreenhouseRecorder(Recorder):
    """Frames of a greenhouse trial: the gantry's axis and stroke readings, true pepper poses.

    The bench's :class:`labkit.sim.record.Recorder` with the greenhouse's channels; a recording is
    visual data, not controller input.
    """

    SCENARIO = "greenhouse"
    CHANNELS = SCENARIO_CHANNELS["greenhouse"]

    def scene_meta(self, world) -> dict:
        """What :func:`labkit.viz.meshcat_views.greenhouse.show_greenhouse_replay` draws: the
        peppers (and their peduncles), the plant, its leaves, the tray and the gantry's layout."""
        sc, L = world.scene, world.layout
        return {
            "scenario": "greenhouse",
            "items": [
                dict(
                    name=p.hanging.spec.name,
                    radius=p.hanging.radius,
                    length=p.hanging.length,
                    shape="capsule",
                    rgba=list(p.hanging.spec.rgba),
                    branch=list(p.hanging.branch),
                    peduncle=p.hanging.peduncle,
                    half_height=p.hanging.half_height,
                )
                for p in world.peppers
            ],
            "plant_x": None if sc is None else sc.plant_x,
            "leaves": []
            if sc is None
            else [
                dict(centre=list(lf.centre), radius=lf.radius, yaw=lf.yaw, pitch=lf.pitch)
                for lf in sc.leaves
            ],
            "gantry_origin": list(L.gantry_origin),
            "left_camera": list(L.left_camera),
            "right_camera": L.right_camera.tolist(),
            "blade_rest": list(L.blade_rest),
            "tray_bounds": list(world.tray_bounds),
            "tray_floor_z": world.tray_floor_z,
        }

    def frame(self, world, io) -> tuple[dict, list]:
        return {"axes": io.axes(), "stroke": io.stroke()}, [
            world.sim.body_pose(p.body) for p in world.peppers
        ]


#: Greenhouse recordings load like the bench's: ``t``, ``axes`` (N, 3), ``stroke`` (N,), ``items``,
#: ``meta``.
load_greenhouse_recording = load_recording


#: Seconds a child of :func:`guarded_trials` may take to set its rig up, before its first trial.
SETUP_TIME_LIMIT = 30.0
#: What one child process of :func:`guarded_trials` runs: one rig, set up once, a line per trial.
_TRIALS_SCRIPT = """
import json, sys
from labkit.sim.greenhouse.rig import GreenhouseRig
with GreenhouseRig() as rig:
    print(json.dumps({"ready": True}), flush=True)
    for s in map(int, sys.argv[1:]):
        r = rig.run_trial(s)
        out = {"seed": s, "success": r.success, "failure": r.failure, "detail": r.detail}
        print(json.dumps(out), flush=True)
"""


def guarded_trials(seeds, limit: float = 60.0) -> list[dict]:
    """Run the greenhouse trials of ``seeds`` in a child process, each within ``limit`` seconds.

    A trial that overruns is reported as ``{"failure": "timeout", "detail": "no result in ..."}``,
    one whose process dies as ``"crashed"``, and the rest go on in a fresh child, so a hang
    (PyBullet's tiny renderer has been seen to hang on rare gantry poses) costs one seed, never a
    whole run. Returns one dict per seed, in order:
    ``seed``, ``success``, ``failure``, ``detail``.
    """
    if not limit > 0:
        raise ConfigurationError(f"limit is seconds per trial and must be > 0, got {limit}")
    todo, out = [int(s) for s in seeds], []
    while todo:
        proc = subprocess.Popen(
            [sys.executable, "-c", _TRIALS_SCRIPT, *map(str, todo)],
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
        )
        lines: queue.Queue = queue.Queue()
        threading.Thread(
            target=lambda: [lines.put(x) for x in proc.stdout] + [lines.put(None)], daemon=True
        ).start()
        ready = False
        try:
            while todo:
                line = lines.get(timeout=limit if ready else limit + SETUP_TIME_LIMIT)
                if line is None:  # the child died in this trial: it costs this seed, the rest go on
                    out.append(
                        {
                            "seed": todo[0],
                            "success": False,
                            "failure": "crashed",
                            "detail": f"the trial's process exited with code {proc.wait()}",
                        }
                    )
                    todo = todo[1:]
                    break
                rec = json.loads(line)
                if "ready" in rec:
                    ready = True
                    continue
                out.append(rec)
                todo.remove(rec["seed"])
        except queue.Empty:
            out.append(
                {
                    "seed": todo[0],
                    "success": False,
                    "failure": "timeout",
                    "detail": f"no result in {limit:.0f} s",
                }
            )
            todo = todo[1:]
        finally:
            proc.kill()
            proc.wait()
            proc.stdout.close()
    return out
