"""``labkit servo``: run a servo law from random starts and print the statistics."""

from __future__ import annotations

import json


def register(sub) -> None:
    from labkit.servo.laws import DEPTH_MODES
    from labkit.servo.robot import CONFIGURATIONS
    from labkit.servo.sim import LAWS

    p = sub.add_parser(
        "servo", help="run a visual servo law from N random starts and print the statistics"
    )
    p.add_argument("--law", choices=LAWS, default="ibvs")
    p.add_argument("--starts", type=int, default=100, help="number of random starts (default 100)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--configuration", choices=CONFIGURATIONS, default="eye_in_hand")
    p.add_argument(
        "--depth",
        choices=DEPTH_MODES,
        default="true",
        help="IBVS depth mode (also the near law of 'switching')",
    )
    p.add_argument(
        "--gain", type=float, default=None, help="constant gain lambda (1/s); default: adaptive"
    )
    p.add_argument(
        "--focal-error", type=float, default=0.0, help="relative focal error, e.g. 0.2 for +20%%"
    )
    p.add_argument("--principal-point-error", type=float, default=0.0, help="pixels")
    p.add_argument(
        "--depth-error", type=float, default=1.0, help="depth scale factor, e.g. 0.5 or 2"
    )
    p.add_argument("--pixel-noise", type=float, default=0.0, help="pixel noise standard deviation")
    p.add_argument(
        "--extrinsic-error",
        type=float,
        nargs=2,
        default=(0.0, 0.0),
        metavar=("M", "DEG"),
        help="extrinsic calibration error: translation (m) and rotation (deg)",
    )
    p.add_argument("--drop-rate", type=float, default=0.0, help="fraction of frames lost")
    p.add_argument("--json", action="store_true", help="print a JSON object")
    p.add_argument(
        "--plot", default=None, metavar="PATH", help="write the first run's figure to PATH"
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
        from labkit.servo.plots import plot_result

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
            f"  final pose error     max {stats['final_error_mm_max']:.3f} mm, {stats['final_error_deg_max']:.3f} deg"
        )
    print("  stop reasons         " + ", ".join(f"{k}: {v}" for k, v in stats["reasons"].items()))
    if args.plot:
        print(f"  figure               {args.plot} (run {stats['plot']['run']})")
    return 0
