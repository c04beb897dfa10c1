"""``labkit servo``: run a servo law from random starts and print the statistics."""

from __future__ import annotations

import json

from labkit import _cli

# The choices, written out so that `labkit servo --help` and its usage errors need not import
# the servo package (numpy, numba); tests/servo/test_cli.py holds them equal to
# labkit.servo.sim.LAWS, labkit.servo.robot.CONFIGURATIONS and labkit.servo.laws.DEPTH_MODES.
#: The laws ``--law`` takes.
LAWS = ("ibvs", "pbvs", "direct", "switching")
#: The camera mountings ``--configuration`` takes.
CONFIGURATIONS = ("eye_in_hand", "eye_to_hand")
#: The IBVS depth modes ``--depth`` takes.
DEPTH_MODES = ("true", "stereo", "estimated", "constant")


def register(sub) -> None:
    p = sub.add_parser(
        "servo", help="run a visual servo law from N random starts and print the statistics"
    )
    p.add_argument("--law", choices=LAWS, default="ibvs")
    p.add_argument(
        "--starts",
        type=_cli.count(
            1,
            _cli.MAX_STARTS,
            what="starts",
            cost=_cli.servo_start_cost,
            bound_name="labkit._cli.MAX_STARTS",
        ),
        default=100,
        help=f"number of random starts, 1 .. {_cli.MAX_STARTS} (default 100)",
    )
    p.add_argument("--seed", type=_cli.seed, default=0, help="random seed, >= 0 (default 0)")
    p.add_argument("--configuration", choices=CONFIGURATIONS, default="eye_in_hand")
    p.add_argument(
        "--depth",
        choices=DEPTH_MODES,
        default="true",
        help="IBVS depth mode (also the near law of 'switching')",
    )
    p.add_argument(
        "--gain",
        type=_cli.positive_float,
        default=None,
        help="constant gain lambda (1/s), > 0; default: adaptive",
    )
    p.add_argument(
        "--focal-error",
        type=_cli.float_in(-1.0, lo_open=True),
        default=0.0,
        help="relative focal error, > -1, e.g. 0.2 for +20%%",
    )
    p.add_argument("--principal-point-error", type=_cli.finite_float, default=0.0, help="pixels")
    p.add_argument(
        "--depth-error",
        type=_cli.positive_float,
        default=1.0,
        help="depth scale factor, > 0, e.g. 0.5 or 2",
    )
    p.add_argument(
        "--pixel-noise",
        type=_cli.nonnegative_float,
        default=0.0,
        help="pixel noise standard deviation, >= 0",
    )
    p.add_argument(
        "--extrinsic-error",
        type=_cli.nonnegative_float,
        nargs=2,
        default=(0.0, 0.0),
        metavar=("M", "DEG"),
        help="extrinsic calibration error: translation (m) and rotation (deg), both >= 0",
    )
    p.add_argument(
        "--drop-rate",
        type=_cli.probability,
        default=0.0,
        help="fraction of frames lost, in [0, 1)",
    )
    p.add_argument("--json", action="store_true", help="print a JSON object")
    p.add_argument(
        "--plot",
        default=None,
        metavar="PATH",
        type=_cli.output_file(*_cli.FIGURE_SUFFIXES),
        help="write the first run's figure to PATH (.png, .pdf, .svg ...)",
    )
    p.set_defaults(func=_cmd_servo)


def _cmd_servo(args) -> int:
    from labkit.servo.experiments import run_experiment
    from labkit.servo.sim import Errors

    errors = Errors(
        focal=args.focal_error,
        principal_point=args.principal_point_error,
        depth=args.depth_error,
        pixel_noise=args.pixel_noise,
        extrinsic_m=args.extrinsic_error[0],
        extrinsic_deg=args.extrinsic_error[1],
        drop_rate=args.drop_rate,
        seed=args.seed,
    )
    stats, res = run_experiment(
        args.law,
        args.starts,
        args.seed,
        errors,
        args.configuration,
        args.depth,
        args.gain,
        return_result=True,
    )
    if args.plot:
        from pathlib import Path

        from labkit.servo.plots import plot_result

        Path(args.plot).parent.mkdir(parents=True, exist_ok=True)
        bad = [i for i, r in enumerate(res.reason) if r != "converged"]
        run = bad[0] if bad else 0
        plot_result(res, args.plot, run=run, title=f"{args.law}, start {run}")
        stats["plot"] = {"path": args.plot, "run": run}
    if args.json:
        print(json.dumps(stats, indent=2))
        return 0
    print(f"{stats['law']} ({stats['configuration']}), {stats['starts']} starts, seed {args.seed}")
    print(f"  converged            {stats['converged_fraction']:.1%}")
    print(f"  median iterations    {stats['median_iterations']}")
    print(
        f"  final error (px)     max {stats['final_error_px_max']:.3f} (converged runs), "
        f"{stats['final_error_px_max_all']:.3f} (all)"
    )
    if stats["final_error_mm_max"] is not None:
        print(
            f"  final pose error     max {stats['final_error_mm_max']:.3f} mm, "
            f"{stats['final_error_deg_max']:.3f} deg"
        )
    print("  stop reasons         " + ", ".join(f"{k}: {v}" for k, v in stats["reasons"].items()))
    if args.plot:
        print(f"  figure               {args.plot} (run {stats['plot']['run']})")
    return 0
