"""``labkit experiment`` and ``labkit sweep``."""

from __future__ import annotations

import dataclasses
import json
import sys

from labkit.experiment.report import _f


def _fault_args(p) -> None:
    g = p.add_argument_group("faults (all off by default: the nominal bench)")
    g.add_argument("--pixel-noise", type=float, default=0.0, help="std of image noise, grey levels")
    g.add_argument(
        "--calib-mm", type=float, default=0.0, help="camera pose error after calibration, mm"
    )
    g.add_argument(
        "--calib-deg", type=float, default=0.0, help="camera pose error after calibration, deg"
    )
    g.add_argument(
        "--focal-error", type=float, default=0.0, help="relative error of the believed focal length"
    )
    g.add_argument("--clutter", type=int, default=None, help="distractors per scene (default 1)")
    g.add_argument(
        "--colour-shift", type=float, default=0.0, help="hue shift of every produce colour, deg"
    )
    g.add_argument(
        "--dropped-frames", type=float, default=0.0, help="probability a camera frame is lost"
    )


def _faults(args) -> dict:
    f = dict(
        pixel_noise=args.pixel_noise,
        calib_mm=args.calib_mm,
        calib_deg=args.calib_deg,
        focal_error=args.focal_error,
        n_distractors=args.clutter,
        colour_shift_deg=args.colour_shift,
        dropped_frames=args.dropped_frames,
    )
    from labkit.sim.bench.faults import Faults

    defaults = dataclasses.asdict(Faults())
    return {k: v for k, v in f.items() if v != defaults[k]}


def register(sub) -> None:
    p = sub.add_parser(
        "experiment", help="the 200-trial picking experiment: Tables 1 and 2 in simulation"
    )
    p.add_argument("--scenario", choices=["bench"], default="bench")
    p.add_argument("--trials", type=int, default=200)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--workers", type=int, default=None, help="worker processes (default: one per core)"
    )
    p.add_argument("--out", default="runs/experiment", help="results directory (resumable)")
    p.add_argument(
        "--calibration-poses",
        type=int,
        default=24,
        help="marker views of the main rig's calibration",
    )
    p.add_argument(
        "--table1-trials", type=int, default=20, help="trials per Table 1 budget (0: no Table 1)"
    )
    p.add_argument(
        "--closed-loop", action="store_true", help="servo on the image before each grasp"
    )
    p.add_argument("--json", action="store_true", help="print summary.json instead of the tables")
    p.add_argument("--no-progress", action="store_true")
    _fault_args(p)
    p.set_defaults(func=_cmd_experiment)

    p = sub.add_parser(
        "sweep", help="success against the level of one fault (open and/or closed loop)"
    )
    from labkit.experiment.sweep import FAULTS

    p.add_argument("--fault", choices=sorted(FAULTS), required=True)
    p.add_argument("--levels", type=float, nargs="+", required=True)
    p.add_argument("--trials", type=int, default=40)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--loop", choices=["open", "closed", "both"], default="both")
    p.add_argument("--workers", type=int, default=None)
    p.add_argument("--out", default=None, help="default runs/sweep_<fault>")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=_cmd_sweep)


def _cmd_experiment(args) -> int:
    from labkit.experiment.runner import ExperimentConfig, run_experiment

    cfg = ExperimentConfig(
        scenario=args.scenario,
        trials=args.trials,
        seed=args.seed,
        calibration_poses=args.calibration_poses,
        table1_trials=min(args.table1_trials, args.trials),
        closed_loop=args.closed_loop,
        faults=_faults(args),
    )
    try:
        s = run_experiment(cfg, args.out, workers=args.workers, progress=not args.no_progress)
    except KeyboardInterrupt:
        print(
            f"\ninterrupted: finished trials are kept in {args.out}; run the same command again to resume",
            file=sys.stderr,
        )
        return 130
    if args.json:
        print(json.dumps(s, indent=2))
        return 0
    lo, hi = s["wilson_95"]
    print(
        f"Table 2: {s['completed']}/{s['trials']} picks completed = {100 * s['success_rate']:.1f}% "
        f"(Wilson 95%: {100 * lo:.1f}-{100 * hi:.1f}%); paper: 189/200 = 94.5%"
    )
    if s["failures"]:
        print("  failures: " + ", ".join(f"{k} x{v}" for k, v in s["failures"].items()))
    print(
        f"  mean move to target {_f(s['mean_move_to_target_s'])} s, target to station "
        f"{_f(s['mean_target_to_station_s'])} s (simulated; paper about 5.5 and 3.2 s)"
    )
    if s["table1"]:
        print("Table 1 (training = marker views of the calibration):")
        for row in s["table1"]:
            print(
                f"  {row['calibration_poses']:3d} views: T_BC off by {_f(row['T_BC_error_mm'], '{:.1f}')} mm / "
                f"{_f(row['T_BC_error_deg'], '{:.2f}')} deg, {row['completed']}/{row['trials']} picks, "
                f"{_f(row['mean_move_to_target_s'])} s + {_f(row['mean_target_to_station_s'])} s"
            )
    print(f"report: {args.out}/report.md ({s['wall_s']:.1f} s wall)")
    return 0


def _cmd_sweep(args) -> int:
    from labkit.experiment.sweep import run_sweep

    loops = ("open", "closed") if args.loop == "both" else (args.loop,)
    out = args.out or f"runs/sweep_{args.fault}"
    try:
        r = run_sweep(
            args.fault,
            args.levels,
            out,
            trials=args.trials,
            seed=args.seed,
            loops=loops,
            workers=args.workers,
            progress=not args.no_progress,
        )
    except KeyboardInterrupt:
        print(
            f"\ninterrupted: finished trials are kept in {out}; run the same command again to resume",
            file=sys.stderr,
        )
        return 130
    for row in r["rows"]:
        print(
            f"{row['loop']:>6} {args.fault}={row['level']:<8g} {row['completed']}/{row['trials']} "
            f"= {100 * row['success_rate']:.0f}%"
        )
    print(f"plot: {out}/sweep.png")
    return 0
