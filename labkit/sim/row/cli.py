"""``labkit map``, ``labkit localise`` and ``labkit row``: the mobile platform's mapping and
localisation drives, and the row harvest.

Options are checked before the simulator starts (:mod:`labkit._cli`). ``labkit map`` writes
``map.pgm`` and ``map.yaml`` (ROS map_server's format) and ``greenhouse.json`` (the seed and
the size of the greenhouse it was made in) into ``--out``; ``labkit localise --map DIR`` drives
in that same greenhouse and localises in that map. ``labkit row`` maps the greenhouse (or takes
``--map DIR`` of the same seed and size), then harvests its rows
(:func:`labkit.sim.row.harvest.run_row`). ``--json`` prints exactly one JSON document on
stdout.
"""

from __future__ import annotations

import json
from pathlib import Path

from labkit._cli import (
    count,
    fault_at,
    float_in,
    input_dir,
    output_dir,
    output_file,
    seed,
    tcp_port,
)

#: Most rows and the longest rows the command line builds (the drive grows with both).
MAX_ROWS = 8
MAX_ROW_LENGTH_M = 30.0
#: Most particles the command line runs.
MAX_PARTICLES = 20000
#: Most people walking that the command line puts in the greenhouse.
MAX_PEOPLE = 8
#: The file beside the map that names its greenhouse.
GREENHOUSE_FILE = "greenhouse.json"
#: ``--kill``'s processes and latest simulated time (s) (a long harvest's budget), and the
#: ports a run on the bus takes from ``--bus-port`` on (as ``labkit pick``'s).
KILLABLE = ("arm", "mobile", "coordinator")
MAX_KILL_S = 3600.0
BUS_PORTS = 5


def _greenhouse_options(p, rows: int = 3, rows_help: str = "rows of pepper plants") -> None:
    """``--rows`` (default ``rows``) and ``--length``: the greenhouse's size, for every command."""
    p.add_argument(
        "--rows",
        type=count(1, MAX_ROWS, what="rows", bound_name="labkit.sim.row.cli.MAX_ROWS"),
        default=rows,
        help=f"{rows_help} (default {rows})",
    )
    p.add_argument(
        "--length",
        type=float_in(1.0, MAX_ROW_LENGTH_M, unit="m"),
        default=6.0,
        help="length of each row in metres (default 6)",
    )


def register(sub) -> None:
    p = sub.add_parser("map", help="drive the greenhouse rows and write a ROS map (map.pgm/yaml)")
    p.add_argument("--seed", type=seed, default=0, help="greenhouse seed (same seed, same map)")
    p.add_argument("--out", type=output_dir, required=True, help="directory for the map files")
    _greenhouse_options(p)
    p.add_argument("--json", action="store_true", help="print the result as one JSON document")
    p.set_defaults(func=_cmd_map)

    p = sub.add_parser("localise", help="localise with a particle filter in a saved map")
    p.add_argument(
        "--map",
        type=input_dir("a map written by `labkit map`"),
        required=True,
        help="directory holding map.yaml, map.pgm and greenhouse.json",
    )
    p.add_argument("--seed", type=seed, default=0, help="seed of the drive's noise and particles")
    p.add_argument(
        "--particles",
        type=count(
            10, MAX_PARTICLES, what="particles", bound_name="labkit.sim.row.cli.MAX_PARTICLES"
        ),
        default=500,
        help="particles (default 500)",
    )
    p.add_argument("--path", type=count(0, MAX_ROWS, what="path index"), default=1,
                   help="the path to drive down and back (0: beside the first row)")  # fmt: skip
    p.add_argument(
        "--global", dest="global_start", action="store_true",
        help="start with no guess of the pose (particles over the whole map)",
    )  # fmt: skip
    p.add_argument("--json", action="store_true", help="print the result as one JSON document")
    p.set_defaults(func=_cmd_localise)

    p = sub.add_parser("row", help="harvest the greenhouse rows: drive, stop, pick, move on")
    p.add_argument("--seed", type=seed, default=0, help="greenhouse seed (and the run's noise)")
    _greenhouse_options(p, rows=1, rows_help="rows of pepper plants, all harvested")
    p.add_argument(
        "--people",
        type=count(0, MAX_PEOPLE, what="people", bound_name="labkit.sim.row.cli.MAX_PEOPLE"),
        default=0,
        help="people walking across the far headland (default 0)",
    )
    p.add_argument(
        "--map",
        type=input_dir("a map written by `labkit map`"),
        default=None,
        help="use this map (from `labkit map` of the same seed, rows and length) instead of "
        "mapping first",
    )
    p.add_argument(
        "--record", type=output_file(".npz"), default=None,
        help="write a recording (.npz) that `labkit view --replay` plays",
    )  # fmt: skip
    p.add_argument("--json", action="store_true", help="print the result as one JSON document")
    p.add_argument(
        "--processes",
        action="store_true",
        help="run the simulator, the mobile platform, the arm and the coordinator as separate "
        "processes on a zenoh message bus, on a lockstep clock (the same result bit for bit as "
        "in one process; see labkit.bus.row)",
    )
    p.add_argument(
        "--trace", metavar="PATH", type=output_file(".jsonl"), default=None,
        help="with --processes: record every message with its tick (JSON lines; "
        "`labkit bus timeline PATH` draws it)",
    )  # fmt: skip
    p.add_argument(
        "--bus-port", metavar="PORT", type=tcp_port(BUS_PORTS), default=None,
        help="with --processes: the first of 5 consecutive TCP ports on 127.0.0.1 the processes "
        "use (default: free ones), for `labkit bus echo KEY --port PORT`",
    )  # fmt: skip
    p.add_argument(
        "--kill", metavar="PROCESS@SIM_SECONDS", type=fault_at(KILLABLE, MAX_KILL_S),
        action="append", default=[],
        help="with --processes: kill the mobile platform (mobile) or the coordinator at that "
        "simulated time, or the arm (arm) at its first gantry tick at or after it in a pick; it "
        "is restarted and takes its work up from the readings and the others (the mobile "
        "platform relocalises from its last published belief and drives its leg again; the arm "
        "stows the gantry and the stop's picks go on; the coordinator rebuilds its state from "
        "the others) and the harvest goes on",
    )  # fmt: skip
    p.set_defaults(func=_cmd_row)


def _cmd_map(args) -> int:
    from labkit.mobile.grid import save_map
    from labkit.sim.row.layout import RowLayout
    from labkit.sim.row.runs import run_mapping

    layout = RowLayout(n_rows=args.rows, row_length=args.length)
    res = run_mapping(args.seed, layout)
    out = Path(args.out)
    pgm, yaml = save_map(res.map, out)
    (out / GREENHOUSE_FILE).write_text(
        json.dumps({"seed": args.seed, "rows": args.rows, "length": args.length}) + "\n"
    )
    summary = dict(res.summary(), map_yaml=str(yaml), map_pgm=str(pgm))
    if args.json:
        print(json.dumps(summary))
    else:
        print(
            f"map of greenhouse seed {res.seed} ({args.rows} rows of {args.length:g} m): "
            f"IoU {res.iou:.3f} against the true occupancy (5 cm cells)\n"
            f"  trajectory RMSE {100 * res.trajectory_rmse_m:.1f} cm (max "
            f"{100 * res.trajectory_max_m:.1f} cm; odometry alone "
            f"{100 * res.odometry_rmse_m:.1f} cm) over {res.distance_m:.1f} m, {res.scans} scans\n"
            f"  {res.sim_time_s:.1f} s simulated in {res.wall_time_s:.1f} s\n"
            f"  wrote {yaml} and {pgm}"
        )
    return 0


def _cmd_localise(args) -> int:
    from labkit.errors import ConfigurationError
    from labkit.mobile.grid import load_map
    from labkit.sim.row.layout import RowLayout
    from labkit.sim.row.runs import run_localisation

    where = Path(args.map) / GREENHOUSE_FILE
    try:
        meta = json.loads(where.read_text())
        scene_seed, rows, length = int(meta["seed"]), int(meta["rows"]), float(meta["length"])
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ConfigurationError(
            f"cannot read {where} ({type(exc).__name__}); write the map with `labkit map --out "
            f"{args.map}`"
        ) from None
    layout = RowLayout(n_rows=rows, row_length=length)
    if args.path > rows:
        raise ConfigurationError(f"--path must be in [0, {rows}] for a map of {rows} rows")
    m = load_map(args.map)
    res = run_localisation(
        m, scene_seed, args.seed, layout, path=args.path, particles=args.particles,
        global_start=args.global_start,
    )  # fmt: skip
    if args.json:
        print(json.dumps(res.summary()))
    else:
        print(
            f"localised along path {args.path} of greenhouse seed {scene_seed} with "
            f"{res.particles} particles: RMSE {100 * res.rmse_m:.1f} cm, max "
            f"{100 * res.max_error_m:.1f} cm, heading RMSE {res.heading_rmse_deg:.2f} deg\n"
            f"  sure of itself after {res.converged_after_s:.1f} s; one update "
            f"{res.update_ms:.1f} ms (median); {res.distance_m:.1f} m in {res.sim_time_s:.1f} s "
            f"simulated, {res.wall_time_s:.1f} s wall"
        )
    return 0


def _cmd_row(args) -> int:
    from labkit.errors import ConfigurationError
    from labkit.mobile.grid import load_map
    from labkit.sim.row.harvest import run_row

    m = None
    if args.map is not None:
        where = Path(args.map) / GREENHOUSE_FILE
        try:
            meta = json.loads(where.read_text())
            made = (int(meta["seed"]), int(meta["rows"]), float(meta["length"]))
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise ConfigurationError(
                f"cannot read {where} ({type(exc).__name__}); write the map with `labkit map "
                f"--out {args.map}`"
            ) from None
        if made != (args.seed, args.rows, args.length):
            raise ConfigurationError(
                f"the map in {args.map} was made in greenhouse seed {made[0]} ({made[1]} rows of "
                f"{made[2]:g} m), not seed {args.seed} ({args.rows} rows of {args.length:g} m); "
                "pass the same --seed, --rows and --length, or leave out --map"
            )
        # read here, before any process starts (a damaged file is one line, status 2); the
        # bus's simulator reads the same files again
        m = load_map(args.map)
    bus = None
    if args.processes:
        res, bus = _row_processes(args)
    else:
        for name in ("kill", "trace", "bus_port"):
            if getattr(args, name) not in (None, []):
                raise ConfigurationError(
                    f"--{name.replace('_', '-')} needs --processes (it is about the processes' bus)"
                )
        res = run_row(
            args.seed, rows=args.rows, people=args.people, record=args.record,
            length=args.length, map=m,
        )  # fmt: skip
    if args.json:
        out = res.to_json()
        if bus is not None:
            out["process_restarts"] = bus["process_restarts"]
            out["bus_events"] = bus["events"]
        print(json.dumps(out))
    else:
        fails = ", ".join(f"{k} {v}" for k, v in res.failures.items()) or "none"
        print(
            f"harvested greenhouse seed {res.seed} ({res.rows} row(s) of {args.length:g} m, "
            f"{res.people} people walking): {res.harvested} of {res.reachable} reachable ripe "
            f"peppers ({100 * res.harvest_rate:.0f} %; {res.ripe} ripe in all)\n"
            f"  {res.stops} stops, {res.pick_attempts} picks tried, failed picks: {fails}\n"
            f"  collisions {res.collisions}, safety stops {res.safety_stops}, recoveries "
            f"{res.recoveries}; localisation RMSE "
            f"{100 * res.localisation_rmse_m:.1f} cm (max "
            f"{100 * res.max_localisation_error_m:.1f} cm)\n"
            f"  {res.distance_m:.1f} m in {res.sim_time_s:.0f} s simulated, "
            f"{res.wall_time_s:.0f} s wall ({res.real_time_factor:.1f}x real time; "
            f"{res.real_time_factor_cpu:.1f}x per CPU-second)"
            + ("" if res.completed else f"\n  stopped short: {res.failure}: {res.detail}")
        )
        if args.record:
            print(f"  recorded to {args.record}")
        if bus is not None:
            print(
                "  ran as 4 processes (sim, mobile, arm, coordinator) on the bus; "
                f"{bus['process_restarts']} process restart(s)"
                + (f"; every message recorded to {args.trace}" if args.trace else "")
            )
    return 0


def _row_processes(args):
    """``--processes``: the harvest as separate processes (:mod:`labkit.bus.row`)."""
    from labkit.bus.row import refuse_faults, run_row_processes
    from labkit.sim.row.harvest import RowResult

    refuse_faults(args.kill, ())  # before anything starts
    out, bus = run_row_processes(
        args.seed, rows=args.rows, length=args.length, people=args.people, map_dir=args.map,
        trace=args.trace, port=args.bus_port, kill=args.kill, record=args.record,
    )  # fmt: skip
    return RowResult(**out), bus
