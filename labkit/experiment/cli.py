"""``labkit experiment`` and ``labkit sweep``.

Light at import (the command line loads it to parse): the options come from the shared types of
:mod:`labkit._cli` and the rig's fault registry (:data:`labkit.sim.bench.faults.FAULTS`, no
PyBullet); the experiment itself is imported inside the command functions.
"""

from __future__ import annotations

import json
import sys

from labkit._cli import (
    MAX_TRIALS,
    add_where_arguments,
    count,
    finite_float,
    integer,
    output_dir,
    require_output_dir,
    seed,
    trial_cost,
)
from labkit.sim.bench.faults import FAULTS

#: Exit status of a run in which some trial raised (its other trials finished and are recorded).
EXIT_TRIALS_RAISED = 1
#: Most marker views a calibration may be asked for on the command line (each is a move of the
#: arm and a picture; 1000 take about 25 simulated minutes).
MAX_CALIBRATION_POSES = 1000

_trials = count(1, MAX_TRIALS, what="trials", cost=trial_cost, bound_name="labkit._cli.MAX_TRIALS")


def _flag(spec) -> str:
    return spec.flag.removeprefix("--")


def _fault_args(p) -> None:
    """One option per fault of the rig's registry (all off by default: the nominal bench)."""
    g = p.add_argument_group("faults (all off by default: the nominal bench)")
    for spec in FAULTS:
        g.add_argument(
            "--" + _flag(spec),
            dest=spec.name,
            type=integer if spec.kind is int else finite_float,
            default=None,
            metavar="N" if spec.kind is int else "X",
            help=spec.help,
        )


def _faults(args) -> dict:
    """The fault levels given on the command line (ExperimentConfig drops those at default)."""
    return {s.name: getattr(args, s.name) for s in FAULTS if getattr(args, s.name) is not None}


def register(sub) -> None:
    p = sub.add_parser(
        "experiment", help="the 200-trial picking experiment: Tables 1 and 2 in simulation"
    )
    p.add_argument("--scenario", choices=["bench"], default="bench")
    p.add_argument("--trials", type=_trials, default=200, help="trials of Table 2's run")
    p.add_argument("--seed", type=seed, default=0, help="experiment seed (scenes, faults)")
    add_where_arguments(p, workers_help="worker processes of this machine (default: one per core)")
    p.add_argument(
        "--out", type=output_dir, default="runs/experiment", help="results directory (resumable)"
    )
    p.add_argument(
        "--calibration-poses",
        type=count(
            1,
            MAX_CALIBRATION_POSES,
            what="marker views",
            bound_name="labkit.experiment.cli.MAX_CALIBRATION_POSES",
        ),
        default=24,
        help="marker views of the main rig's calibration (at least 6)",
    )
    p.add_argument(
        "--table1-trials",
        type=count(0, MAX_TRIALS, what="trials", bound_name="labkit._cli.MAX_TRIALS"),
        default=20,
        help="trials per Table 1 budget (0: no Table 1)",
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
    p.add_argument(
        "--fault", choices=[_flag(s) for s in FAULTS], required=True, help="the fault to sweep"
    )
    p.add_argument(
        "--levels",
        type=finite_float,
        nargs="+",
        default=None,
        help="its levels (default: the fault's own, from the rig's registry)",
    )
    p.add_argument("--trials", type=_trials, default=40, help="trials per point")
    p.add_argument("--seed", type=seed, default=0)
    p.add_argument("--loop", choices=["open", "closed", "both"], default="both")
    add_where_arguments(p, workers_help="worker processes of this machine (default: one per core)")
    p.add_argument("--out", type=output_dir, default=None, help="default runs/sweep_<fault>")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=_cmd_sweep)


def _cmd_experiment(args) -> int:
    from labkit.executor import where_from_args
    from labkit.experiment.config import ExperimentConfig
    from labkit.experiment.report import _f, errors_line
    from labkit.experiment.runner import run_experiment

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
        s = run_experiment(
            cfg, args.out, progress=not args.no_progress, where=where_from_args(args)
        )
    except KeyboardInterrupt:
        print(
            f"\ninterrupted: finished trials are kept in {args.out}; run the same command again "
            "to resume",
            file=sys.stderr,
        )
        return 130
    status = EXIT_TRIALS_RAISED if s.get("errors") else 0
    if args.json:
        print(json.dumps(s, indent=2))
        return status
    if s["success_rate"] is None:
        print("Table 2: no trial ran to a result (paper: 189/200 = 94.5%)")
    else:
        lo, hi = s["wilson_95"]
        print(
            f"Table 2: {s['completed']}/{s['trials']} picks completed = "
            f"{100 * s['success_rate']:.1f}% (Wilson 95%: {100 * lo:.1f}-{100 * hi:.1f}%); "
            "paper: 189/200 = 94.5%"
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
                f"  {row['calibration_poses']:3d} views: T_BC off by "
                f"{_f(row['T_BC_error_mm'], '{:.1f}')} mm / {_f(row['T_BC_error_deg'], '{:.2f}')} "
                f"deg, {row['completed']}/{row['trials']} picks, "
                f"{_f(row['mean_move_to_target_s'])} s + {_f(row['mean_target_to_station_s'])} s"
            )
    err = errors_line(s, f"{args.out}/trials.jsonl")
    if err:
        print(err)
    print(f"report: {args.out}/report.md ({s['wall_s']:.1f} s wall)")
    return status


def _cmd_sweep(args) -> int:
    from labkit.executor import where_from_args
    from labkit.experiment.sweep import run_sweep

    loops = ("open", "closed") if args.loop == "both" else (args.loop,)
    out = args.out or f"runs/sweep_{args.fault}"
    require_output_dir(out, "--out")
    try:
        r = run_sweep(
            args.fault,
            args.levels,
            out,
            trials=args.trials,
            seed=args.seed,
            loops=loops,
            progress=not args.no_progress,
            where=where_from_args(args),
        )
    except KeyboardInterrupt:
        print(
            f"\ninterrupted: finished trials are kept in {out}; run the same command again to "
            "resume",
            file=sys.stderr,
        )
        return 130
    raised = 0
    for row in r["rows"]:
        rate = "n/a" if row["success_rate"] is None else f"{100 * row['success_rate']:.0f}%"
        extra = f" ({row['errors']} raised: kit bugs, not counted)" if row["errors"] else ""
        print(
            f"{row['loop']:>6} {args.fault}={row['level']:<8g} {row['completed']}/{row['trials']} "
            f"= {rate}{extra}"
        )
        raised += row["errors"]
    if raised:
        print(
            f"{raised} trials raised errors (kit bugs, not counted as picks): "
            f"see {out}/*/trials.jsonl"
        )
    print(f"plot: {out}/sweep.png")
    return EXIT_TRIALS_RAISED if raised else 0
