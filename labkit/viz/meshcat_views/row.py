"""The replay of a recorded row harvest: the greenhouse, the base's path, its scans, its
particles and its picks, animated (``labkit row --record PATH``, ``labkit view --replay PATH``).

Drawn from the recording (:class:`labkit.sim.row.record.RowRecorder`) only, in the greenhouse's
frame W. meshcat animates transforms, not geometry, so the scans and the particles are drawn as
snapshots every :data:`SNAPSHOT_S` simulated seconds, each shown (moved into place) for its
interval only; a pick's marker appears at its time (green: the pepper reached the tray; red: a
failed pick), and a harvested pepper leaves its plant then. The run plays :data:`SPEEDUP` times
faster than it happened.
"""

from __future__ import annotations

import numpy as np

from labkit._validate import as_float_array
from labkit.errors import ConfigurationError, ShapeError
from labkit.viz._meshcat import g, meshcat
from labkit.viz.geometry import colour_from_rgba, material
from labkit.viz.meshcat_views.scene import ANIMATION_FPS, draw_line, fit_view, pose_clip

__all__ = ["show_row_replay", "ROW_KEYS", "SPEEDUP", "SNAPSHOT_S"]

#: What a row recording holds (:func:`labkit.sim.record.recording_keys`).
ROW_KEYS = ("t", "pose", "belief", "scan", "particles", "people", "items", "meta")
#: The replay plays this many times faster than the run; scans and particles every SNAPSHOT_S.
SPEEDUP = 10.0
SNAPSHOT_S = 2.0
#: Where a hidden node waits (m below the floor).
HIDDEN_Z = -50.0
#: Colours: the base, the true path, the believed path, scan points, particles, picks.
BASE_COLOUR, TRUE_PATH, BELIEF_PATH = 0xEB8C1F, 0x1F77B4, 0xD62728
SCAN_COLOUR, PARTICLE_COLOUR, PICK_OK, PICK_FAILED = 0xD62728, 0x9467BD, 0x2CA02C, 0xD62728
#: The lidar's plane (m) for the scan points; drawn sizes (m).
SCAN_Z = 0.25
POINT_SIZE = 0.03
MARKER_RADIUS = 0.04


def _checked(recording) -> tuple:
    if not isinstance(recording, dict):
        from labkit.sim.record import load_recording

        recording = load_recording(recording)
    missing = [k for k in ROW_KEYS if k not in recording]
    if missing:
        raise ConfigurationError(
            f"not a row recording (no {', '.join(map(repr, missing))}); make one with "
            "`labkit row --record PATH`"
        )
    t = as_float_array(recording["t"], "recording t", ())
    n = t.shape[0] if t.ndim == 1 else -1
    pose = as_float_array(recording["pose"], "recording pose", (3,))
    belief = as_float_array(recording["belief"], "recording belief", (3,))
    scan = np.asarray(recording["scan"], dtype=np.float64)
    particles = np.asarray(recording["particles"], dtype=np.float64)
    people = np.asarray(recording["people"], dtype=np.float64)
    items = np.asarray(recording["items"])
    meta = recording["meta"]
    if (
        n < 1
        or pose.shape != (n, 3)
        or belief.shape != (n, 3)
        or scan.ndim != 3
        or scan.shape[0] != n
        or particles.shape[:1] != (n,)
        or people.shape[:1] != (n,)
        or items.shape[:1] != (n,)
    ):
        raise ShapeError(
            f"recording arrays disagree: t {t.shape}, pose {pose.shape}, belief {belief.shape}, "
            f"scan {scan.shape}, particles {particles.shape}, people {people.shape}, items "
            f"{items.shape}; expected (N,), (N, 3), (N, 3), (N, B, 2), (N, P, 3), (N, K, 2), (N, M)"
        )
    if not isinstance(meta, dict) or len(meta.get("peppers", [])) != items.shape[1]:
        raise ShapeError("the recording's meta does not describe its peppers; record it again")
    return t, pose, belief, scan, particles, people, items, meta


def _T(x, y, z, yaw=0.0) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:3, 3] = x, y, z
    return T


def _solid(node, s: dict) -> None:
    colour, opacity = colour_from_rgba(s["rgba"])
    h = s["z1"] - s["z0"]
    cx, cy = s["centre"]
    zc = 0.5 * (s["z0"] + s["z1"])
    if s["shape"] == "box":
        node.set_object(g.Box([2 * s["size"][0], 2 * s["size"][1], h]), material(colour, opacity))
        node.set_transform(_T(cx, cy, zc, s["yaw"]))
    elif s.get("lying"):  # a pipe along x: meshcat's cylinders run along y
        node.set_object(g.Cylinder(2 * s["size"][0], s["size"][1]), material(colour, opacity))
        node.set_transform(_T(cx, cy, zc, 0.5 * np.pi))
    else:  # upright: turn meshcat's y axis to z
        node.set_object(g.Cylinder(h, s["size"][0]), material(colour, opacity))
        T = _T(cx, cy, zc)
        T[:3, :3] = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]
        node.set_transform(T)


def _shown_between(t0, t1, frames_of, T_place) -> tuple[np.ndarray, list]:
    """Keyframes that hold a node hidden, in place from ``t0`` to ``t1``, hidden again."""
    hidden = T_place.copy()
    hidden[2, 3] += HIDDEN_Z
    f0, f1 = frames_of(t0), frames_of(t1)
    frames = [0, max(f0 - 1, 0), f0, max(f1 - 1, f0), f1] if f0 > 0 else [0, max(f1 - 1, 0), f1]
    poses = [hidden, hidden, T_place, T_place, hidden] if f0 > 0 else [T_place, T_place, hidden]
    keep = np.append(np.diff(frames) > 0, True)
    return np.asarray(poses)[keep], list(np.asarray(frames)[keep])


def show_row_replay(recording, vis=None, repetitions: int = 1):
    """The replay of a recorded row harvest (``labkit row --record PATH``).

    Parameters
    ----------
    recording : str, Path or dict
        A ``.npz`` path or :func:`labkit.sim.record.load_recording`'s dict (see
        :mod:`labkit.sim.row.record` for the arrays).
    vis : meshcat.Visualizer, optional
        Default :func:`labkit.viz.meshcat_views.scene.scene`.

    Returns
    -------
    vis : meshcat.Visualizer
    anim : meshcat.animation.Animation
    """
    t, pose, belief, scan, particles, people, items, meta = _checked(recording)
    if vis is None:
        from labkit.viz.meshcat_views.scene import scene

        vis = scene()
    root = vis["row"]
    root.delete()
    for k, s in enumerate(meta.get("solids", [])):
        _solid(root["solids"][str(k)], s)
    L = meta.get("layout", {})
    stem = material(0x5C7557)
    for k, (x, y) in enumerate(meta.get("plants", [])):
        z0, z1 = L.get("block_top", 0.32), L.get("stem_top", 1.6)
        node = root["plants"][str(k)]
        node.set_object(g.Cylinder(z1 - z0, 0.009), stem)
        T = _T(x, y, 0.5 * (z0 + z1))
        T[:3, :3] = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]
        node.set_transform(T)

    def frames_of(time):
        return int(round((float(time) - t[0]) * ANIMATION_FPS / SPEEDUP))

    frames = np.array([frames_of(x) for x in t])
    keep = np.append(frames[1:] != frames[:-1], True)
    anim = meshcat.animation.Animation(default_framerate=ANIMATION_FPS)
    # the peppers: each leaves its plant when it is cut
    for k, p in enumerate(meta["peppers"]):
        node = root["peppers"][str(k)]
        node.set_object(g.Sphere(p["radius"]), material(*colour_from_rgba(p["rgba"])))
        T = _T(*p["centre"])
        cut = np.flatnonzero(items[:, k] == 0)
        node.set_transform(T)
        if len(cut):
            P, F = _shown_between(t[0], t[cut[0]], frames_of, T)
            anim.clips[node.path] = pose_clip(P, F)
    # the base, its true and believed paths
    B = meta.get("base", {"length": 1.0, "width": 0.55, "height": 1.4})
    base = root["base"]
    base.set_object(g.Box([B["length"], B["width"], B["height"]]), material(BASE_COLOUR, 0.6))
    T_base = np.array([_T(x, y, 0.5 * B["height"], th) for x, y, th in pose])
    base.set_transform(T_base[0])
    anim.clips[base.path] = pose_clip(T_base[keep], frames[keep])
    draw_line(root["true_path"], np.column_stack([pose[:, :2], np.full(len(t), 0.02)]), TRUE_PATH)
    draw_line(
        root["belief_path"], np.column_stack([belief[:, :2], np.full(len(t), 0.03)]), BELIEF_PATH
    )
    # people
    for k in range(people.shape[1]):
        node = root["people"][str(k)]
        r = meta.get("people_radius", [0.22] * people.shape[1])[k]
        h = meta.get("people_height", [1.75] * people.shape[1])[k]
        node.set_object(g.Cylinder(h, r), material(0x8C564B))
        T_p = np.array([_T(x, y, 0.5 * h) for x, y in people[:, k]])
        T_p[:, :3, :3] = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]
        node.set_transform(T_p[0])
        anim.clips[node.path] = pose_clip(T_p[keep], frames[keep])
    # snapshots of the scan and the particles
    edges = np.arange(t[0], t[-1] + SNAPSHOT_S, SNAPSHOT_S)
    for j, (a, b) in enumerate(zip(edges[:-1], edges[1:])):
        i = int(np.searchsorted(t, a))
        if i >= len(t):
            break
        pts = scan[i][np.all(np.isfinite(scan[i]), axis=1)]
        for name, xyz, colour in (
            ("scans", np.column_stack([pts, np.full(len(pts), SCAN_Z)]), SCAN_COLOUR),
            (
                "particles",
                np.column_stack([particles[i, :, :2], np.full(len(particles[i]), 0.05)]),
                PARTICLE_COLOUR,
            ),
        ):
            if not len(xyz):
                continue
            node = root[name][str(j)]
            node.set_object(
                g.PointsGeometry(np.ascontiguousarray(xyz.T, dtype=np.float32)),
                g.PointsMaterial(size=POINT_SIZE, color=colour),
            )
            P, F = _shown_between(a, b, frames_of, np.eye(4))
            node.set_transform(P[0])
            anim.clips[node.path] = pose_clip(P, F)
    # the picks
    for j, pk in enumerate(meta.get("picks", [])):
        at = pk["item"] if pk["item"] is not None else None
        i = int(np.clip(np.searchsorted(t, pk["t"]), 0, len(t) - 1))
        where = meta["peppers"][at]["centre"] if at is not None else [*pose[i, :2], 1.0]
        node = root["picks"][str(j)]
        node.set_object(
            g.Sphere(MARKER_RADIUS), material(PICK_OK if pk["success"] else PICK_FAILED, 0.7)
        )
        T = _T(*where)
        T[2, 3] += 0.15
        P, F = _shown_between(pk["t"], t[-1] + 1.0, frames_of, T)
        node.set_transform(P[0])
        anim.clips[node.path] = pose_clip(P, F)
    x0, y0, x1, y1 = L.get("interior", [-2.0, -1.5, 7.0, 1.5])
    fit_view(vis, np.array([[x0, y0, 0.0], [x1, y1, 0.0], [x0, y1, 1.5], [x1, y0, 1.5]]))
    vis.set_animation(anim, play=True, repetitions=int(repetitions))
    return vis, anim
