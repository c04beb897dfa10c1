"""``labkit view``: the arm (or its IK branches, a trajectory, a recorded pick) in a meshcat scene.

Without ``--export`` it starts the live viewer on 127.0.0.1, prints its address and serves until
Ctrl-C (or ``--timeout``); with ``--export PATH.html`` it writes a self-contained page and exits.

``--arm`` shows another arm, drawn from its own DH table: a model of
:mod:`labkit.kinematics.models` (``labkit view --arm puma560``) or a YAML or JSON file with the
fields of :meth:`labkit.kinematics.SerialArm.from_dh` (``labkit view --arm my_arm.yaml``).
"""

from __future__ import annotations

import time

from labkit import _cli
from labkit.errors import ConfigurationError, LabkitError

#: What ``--replay`` takes, and how to make one.
RECORDING_HINT = "make one with `labkit pick --record PATH`"
#: The pose ``labkit view`` shows by default (rad): a reach forward over the pick area.
DEFAULT_Q = (0.0, 0.6, 1.6, 0.0, 0.9, 0.0)
#: The pose whose IK branches ``labkit view --ik-solutions`` shows without ``--q``: all 8 branches
#: exist and are within the joint limits.
DEFAULT_IK_Q = (-0.25, 1.66, -0.57, 0.24, 1.6, 0.38)


def register(sub) -> None:
    p = sub.add_parser(
        "view", help="show the arm in a meshcat 3D scene (live, or exported as HTML)"
    )
    p.add_argument(
        "--arm",
        metavar="NAME|FILE",
        default=None,
        help="another arm: a model name (puma560, ur5, panda, ...) or a YAML/JSON file with "
        "SerialArm.from_dh's fields (default: the seed arm)",
    )
    p.add_argument(
        "--q",
        nargs="+",
        type=_cli.finite_float,
        metavar="Q",
        default=None,
        help=f"one value per joint (seed arm: default {' '.join(map(str, DEFAULT_Q))} rad; "
        "another arm: default the middle of its limits)",
    )
    p.add_argument("--deg", action="store_true", help="joint values are in degrees")
    p.add_argument(
        "--ik-solutions",
        action="store_true",
        help="show every closed-form IK branch of the pose of Q as labelled ghost arms",
    )
    p.add_argument(
        "--to",
        nargs="+",
        type=_cli.finite_float,
        metavar="Q",
        default=None,
        help="animate a trapezoidal move of the seed arm from Q to these six joint values",
    )
    p.add_argument(
        "--replay",
        metavar="PATH",
        type=_cli.input_file("a labkit recording; " + RECORDING_HINT),
        help="replay a recorded pick (`labkit pick --record PATH`) or row harvest "
        "(`labkit row --record PATH`)",
    )
    p.add_argument("--bench", action="store_true", help="draw the table, bin and camera of the rig")
    p.add_argument(
        "--export",
        metavar="PATH.html",
        type=_cli.output_file(".html", ".htm"),
        help="write a self-contained HTML scene and exit",
    )
    p.add_argument(
        "--timeout",
        type=_cli.float_in(0.0, _cli.MAX_TIMEOUT_S, unit="seconds"),
        default=None,
        metavar="S",
        help="live viewer: serve for S seconds (0: start, then stop), then exit "
        "(default: until Ctrl-C)",
    )
    p.add_argument("--no-browser", action="store_true", help="live viewer: do not open a browser")
    p.set_defaults(func=_cmd_view)


def _cmd_view(args) -> int:
    if args.replay and (args.ik_solutions or args.to):
        raise ConfigurationError(
            "--replay shows a recorded pick; it cannot be combined with --ik-solutions or --to"
        )
    if args.arm is not None and (args.replay or args.bench or args.to):
        raise ConfigurationError(
            "--arm shows another arm alone: --replay, --bench and --to are the seed arm's rig"
        )
    recording = load_replay(args.replay) if args.replay else None  # before any viewer starts
    import numpy as np

    from labkit.kinematics import SEED_ARM
    from labkit.viz import meshcat_views as mv
    from labkit.viz.static import export_html

    arm = SEED_ARM if args.arm is None else arm_from_spec(args.arm)
    scale = np.radians if args.deg else np.asarray
    if args.q is not None:
        if len(args.q) != arm.n:
            raise ConfigurationError(
                f"argument --q: {arm.name} has {arm.n} joints, got {len(args.q)} values"
            )
        q = scale(np.asarray(args.q, dtype=float))
    elif arm is SEED_ARM:
        q = np.asarray(DEFAULT_IK_Q if args.ik_solutions else DEFAULT_Q)
    else:
        q = (np.asarray(arm.q_min) + np.asarray(arm.q_max)) / 2
    if args.to is not None and len(args.to) != arm.n:
        raise ConfigurationError(
            f"argument --to: {arm.name} has {arm.n} joints, got {len(args.to)} values"
        )

    vis = mv.scene(live=not args.export)
    try:
        what = _draw(vis, args, q, scale, arm, mv, recording)
        if args.export:
            path = export_html(vis, args.export, title=f"labkit view: {what}")
            print(f"wrote {what} to {path} (self-contained; open it in any browser)")
            return 0
        return _serve(vis, args, what)
    finally:
        if not args.export:
            from labkit.viz.server import shutdown_viewer

            shutdown_viewer()


def arm_from_spec(spec: str):
    """The arm ``labkit view --arm`` names: :func:`labkit.kinematics.models.from_spec` (its one
    home, shared with ``labkit urdf --arm``).

    >>> arm_from_spec("puma560").name
    'puma560'
    """
    from labkit.kinematics.models import from_spec

    return from_spec(spec, "--arm")


#: File endings ``--arm`` reads as an arm description (see :func:`arm_from_spec`).
ARM_FILE_SUFFIXES = (".yaml", ".yml", ".json")


def load_replay(path) -> dict:
    """The recording at ``path`` (:func:`labkit.sim.record.load_recording`), checked before any
    viewer starts; anything else is a :class:`~labkit.errors.ConfigurationError` saying
    "not a labkit recording"."""
    import zipfile

    import numpy as np

    from labkit.sim.record import SCENARIO_CHANNELS, load_recording, recording_keys

    if not zipfile.is_zipfile(path):
        raise ConfigurationError(
            f"not a labkit recording: {path} is not an .npz archive; {RECORDING_HINT}"
        )
    try:
        with zipfile.ZipFile(path) as z:
            names = {n.removesuffix(".npy") for n in z.namelist()}
    except (OSError, zipfile.BadZipFile) as exc:
        raise ConfigurationError(
            f"not a labkit recording: {path}: {exc}; {RECORDING_HINT}"
        ) from None
    scenario = "bench"  # a recording that does not say what it is is the bench's
    if "scenario" in names:
        try:
            scenario = str(np.load(path, allow_pickle=False)["scenario"])
        except (ValueError, OSError, EOFError, KeyError, zipfile.BadZipFile) as exc:
            why = " ".join(str(exc).split())
            raise ConfigurationError(
                f"not a labkit recording: {path}: scenario: {why}; {RECORDING_HINT}"
            ) from None
        if scenario not in SCENARIO_CHANNELS:
            raise ConfigurationError(
                f"not a labkit recording: {path} says scenario {scenario!r}, not one of "
                f"{', '.join(map(repr, SCENARIO_CHANNELS))}; {RECORDING_HINT}"
            )
    missing = [k for k in recording_keys(scenario) if k not in names]
    if missing:
        what = "" if scenario == "bench" else f"{scenario} "
        raise ConfigurationError(
            f"not a labkit {what}recording: {path} has no {', '.join(map(repr, missing))}; "
            f"{RECORDING_HINT}"
        )
    try:
        rec = load_recording(path)
    except (ValueError, OSError, EOFError, KeyError, zipfile.BadZipFile) as exc:
        why = " ".join(str(exc).split())
        raise ConfigurationError(
            f"not a labkit recording: {path}: {why}; {RECORDING_HINT}"
        ) from None
    if not isinstance(rec["meta"], dict):
        raise ConfigurationError(
            f"not a labkit recording: {path} has no scene in 'meta'; {RECORDING_HINT}"
        )
    return rec


def _draw(vis, args, q, scale, arm, mv, recording=None) -> str:
    import numpy as np

    if args.replay:
        scenario = recording.get("scenario", "bench")
        try:
            if scenario == "greenhouse":
                _, anim = mv.show_greenhouse_replay(recording, vis)
            elif scenario == "row":
                _, anim = mv.show_row_replay(recording, vis)
            else:
                anim = mv.replay(vis, recording)
        except LabkitError as exc:  # the arrays' shapes and values, checked by the replay
            raise ConfigurationError(f"not a labkit recording: {args.replay}: {exc}") from None
        if scenario == "row":  # snapshot clips hold a few keyframes: count the last frame
            n = max(max(c.tracks["position"].frames) + 1 for c in anim.clips.values())
            return f"the recorded row harvest {args.replay} ({n} frames)"
        n = max(len(c.tracks["position"].frames) for c in anim.clips.values())
        where = "greenhouse " if scenario == "greenhouse" else ""
        return f"the recorded {where}pick {args.replay} ({n} frames)"
    if args.bench:
        from labkit.sim.bench.layout import DEFAULT_LAYOUT, TRUE_CAMERA_EYE, TRUE_CAMERA_TARGET
        from labkit.vision.camera import look_at

        mv.show_bench(vis, DEFAULT_LAYOUT)
        cam = DEFAULT_LAYOUT.datasheet_camera()
        T_BC = look_at(TRUE_CAMERA_EYE, TRUE_CAMERA_TARGET, up=(-1.0, 0.0, 0.0))
        mv.show_camera(
            vis,
            cam.K,
            T_BC,
            cam.width,
            cam.height,
            depth=mv.depth_to_plane(T_BC, DEFAULT_LAYOUT.table_z),
        )
    if args.ik_solutions:
        sol = mv.show_ik_branches(vis, arm.fk(q), arm, frame=True)
        return f"{int(sol.valid.sum())} IK branches ({int(sol.within_limits.sum())} within limits)"
    if args.to is not None:
        from labkit.kinematics import trapezoidal

        traj = trapezoidal(q, scale(np.asarray(args.to, dtype=float)))
        mv.animate_trajectory(vis, traj)
        return f"a {traj.duration:.2f} s trapezoidal move"
    mv.show_arm(vis, q, arm)
    if args.arm is None:
        return "the arm at q = [" + ", ".join(f"{v:.3f}" for v in q) + "] rad"
    mv.fit_view(vis, mv.frame_poses(q, arm)[:, :3, 3], margin=1.6)
    return f"{arm.name} ({arm.n} joints) at q = [" + ", ".join(f"{v:.3f}" for v in q) + "]"


def _serve(vis, args, what: str) -> int:
    print(f"showing {what}")
    print(f"open {vis.url()} in a browser on this machine (Ctrl-C to stop)", flush=True)
    if not args.no_browser:
        import webbrowser

        try:
            webbrowser.open(vis.url(), new=2)
        except Exception:  # noqa: BLE001 - no browser here is not an error: the address is printed
            pass
    deadline = None if args.timeout is None else time.monotonic() + max(args.timeout, 0.0)
    try:
        while deadline is None or time.monotonic() < deadline:
            time.sleep(0.2)
    except KeyboardInterrupt:
        pass
    return 0
