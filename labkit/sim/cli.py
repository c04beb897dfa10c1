"""``labkit pick``: one pick trial on the simulated bench or greenhouse.

Options are checked before the simulator starts (:mod:`labkit._cli`): a bad seed, a count of
calibration views out of range or a recording path that cannot be written is one line on stderr
and exit status 2. ``--json`` prints the trial (:class:`labkit.sim.task.TrialResult`, without its
state history) as exactly one JSON document on stdout. A trial that hit a bug (failure
``"error"``) exits with 1 and shows its traceback on stderr.
"""

from __future__ import annotations

import json
import sys

from labkit._cli import count, fault_at, float_in, output_file, seed, tcp_port

#: Fewest and most marker views of the bench's eye-to-hand calibration (it needs 6 seen).
MIN_CALIBRATION_POSES = 6
MAX_CALIBRATION_POSES = 200
#: Processes ``--kill`` may kill (:data:`labkit.bus.pick.RESTARTABLE`), and the latest simulated
#: time it may name (the task's budget, :data:`labkit.sim.bench.coordinator.TASK_TIMEOUT`).
KILLABLE = ("arm", "mobile", "coordinator")
MAX_KILL_S = 30.0
#: The default and the longest --hang-timeout (s): :data:`labkit.bus.watchdog.HANG_TIMEOUT_S`, and
#: half the processes' step timeout (:data:`labkit.bus.pick.STEP_TIMEOUT_S`), so a hung process
#: is back before the others give up waiting for it.
HANG_TIMEOUT_S = 20.0
MAX_HANG_TIMEOUT_S = 30.0
#: Ports a run on the bus takes from --bus-port on (the sim, mobile, arm, coordinator, launcher).
BUS_PORTS = 5


def register(sub) -> None:
    p = sub.add_parser("pick", help="run one pick trial on the simulated rig (section 4.1's bench)")
    p.add_argument(
        "--scenario",
        choices=["bench", "greenhouse"],
        default="bench",
        help="the set-up to simulate: section 4.1's bench, or section 3's greenhouse "
        "(about 92%% of picks succeed, goal >= 85%%; see benchmarks/greenhouse.py)",
    )
    p.add_argument(
        "--seed", type=seed, default=0, help="scene seed (the same seed gives the same trial)"
    )
    p.add_argument(
        "--calibration-poses",
        type=count(
            MIN_CALIBRATION_POSES,
            MAX_CALIBRATION_POSES,
            what="marker views",
            bound_name="labkit.sim.cli.MAX_CALIBRATION_POSES",
        ),
        default=16,
        help="marker views for the bench's eye-to-hand calibration",
    )
    p.add_argument("--json", action="store_true", help="print the trial as one JSON document")
    p.add_argument("--gui", action="store_true", help="open PyBullet's window (needs a display)")
    p.add_argument(
        "--record",
        metavar="PATH",
        type=output_file(".npz"),
        help="save the trial (.npz) for `labkit view --replay PATH`",
    )
    p.add_argument(
        "--processes",
        action="store_true",
        help="run the simulator, the arm, the mobile platform and the coordinator as separate "
        "processes on a zenoh message bus, on a lockstep clock (the bench only; the same trial "
        "bit for bit as in one process; see labkit.bus)",
    )
    p.add_argument(
        "--kill",
        metavar="PROCESS@SIM_SECONDS",
        type=fault_at(KILLABLE, MAX_KILL_S),
        action="append",
        default=[],
        help="with --processes: kill PROCESS (arm, mobile or coordinator) at that simulated "
        "time; it is restarted and the pick goes on (repeatable, once per process)",
    )
    p.add_argument(
        "--hang",
        metavar="PROCESS@SIM_SECONDS",
        type=fault_at(KILLABLE, MAX_KILL_S),
        action="append",
        default=[],
        help="with --processes: PROCESS (arm, mobile or coordinator) stops answering at that "
        "simulated time, keeping its liveliness token; the watchdog sees it, it is killed and "
        "restarted and the pick goes on (repeatable, once per process, not one --kill names)",
    )
    p.add_argument(
        "--hang-timeout",
        metavar="S",
        type=float_in(0.0, MAX_HANG_TIMEOUT_S, lo_open=True, unit="(wall-clock s)"),
        default=None,
        help="with --processes: wall-clock seconds a process may show no progress (no "
        "heartbeat, answer or CPU time) while the clock waits for it before it is called hung "
        f"(default {HANG_TIMEOUT_S:g})",
    )
    p.add_argument(
        "--trace",
        metavar="PATH",
        type=output_file(".jsonl"),
        help="with --processes: record every message with its tick (JSON lines; "
        "`labkit bus timeline PATH` draws it)",
    )
    p.add_argument(
        "--bus-port",
        metavar="PORT",
        type=tcp_port(BUS_PORTS),
        help="with --processes: the first of 5 consecutive TCP ports on 127.0.0.1 the processes "
        "use (default: free ones), for `labkit bus echo KEY --port PORT`",
    )
    p.set_defaults(func=_cmd_pick)


def _cmd_pick(args) -> int:
    if args.processes:
        return _pick_processes(args)
    for name in ("kill", "hang", "hang_timeout", "trace", "bus_port"):
        if getattr(args, name) not in (None, []):
            from labkit.errors import ConfigurationError

            raise ConfigurationError(
                f"--{name.replace('_', '-')} needs --processes (it is about the processes' bus)"
            )
    if args.scenario == "greenhouse":
        from labkit.sim.greenhouse.rig import GreenhouseRecorder, GreenhouseRig

        with GreenhouseRig(gui=args.gui) as rig:
            res = _trial(rig, args, GreenhouseRecorder)
        return _report(res, args, _greenhouse_lines(res))
    from labkit.sim.bench.rig import BenchRig
    from labkit.sim.record import Recorder

    with BenchRig(calibration_poses=args.calibration_poses, gui=args.gui) as rig:
        res = _trial(rig, args, Recorder)
        s = rig.setup_result
    head = (
        f"set-up: camera calibrated from {s.markers_seen}/{s.calibration_poses} marker views, "
        f"reprojection {s.reprojection_rms_px:.2f} px rms"
    )
    return _report(res, args, [head, *_bench_lines(res)])


def _pick_processes(args) -> int:
    """``--processes``: the pick as separate processes (:func:`labkit.bus.pick.run_pick`)."""
    from labkit.errors import ConfigurationError

    if args.scenario != "bench":
        raise ConfigurationError(
            "--processes runs the bench only for now; drop --scenario greenhouse or --processes"
        )
    if args.gui:
        raise ConfigurationError("--processes cannot open PyBullet's window yet; drop --gui")
    faulted = [p for p, _ in args.kill + args.hang]
    if len(set(faulted)) < len(faulted):
        raise ConfigurationError(
            "--kill/--hang name a process twice; give each process one fault at most"
        )
    from labkit.bus.pick import run_pick
    from labkit.sim.task import ERROR, TrialResult

    result, s = run_pick(
        args.seed,
        calibration_poses=args.calibration_poses,
        kill=args.kill,
        trace=args.trace,
        port=args.bus_port,
        hang=args.hang,
        hang_timeout=HANG_TIMEOUT_S if args.hang_timeout is None else args.hang_timeout,
        record=args.record,
    )
    res = TrialResult(**result)
    if args.json:
        out = res.to_json()
        out.pop("states")
        out["process_restarts"] = s["process_restarts"]
        out["bus_events"] = s["events"]
        out["watchdog"] = s["watchdog"]
        print(json.dumps(out))
    else:
        head = (
            f"set-up: camera calibrated from {s['markers_seen']}/{s['calibration_poses']} marker "
            f"views, reprojection {s['reprojection_rms_px']:.2f} px rms; the pick ran as 4 "
            "processes (sim, mobile, arm, coordinator) on the bus"
        )
        lines = [head, *_bench_lines(res), f"  {s['process_restarts']} process restart(s)"]
        lines += [f"  {e}" for e in s["events"]]
        if args.trace:
            lines.append(f"  every message recorded to {args.trace}")
        if args.record:
            lines.append(f"  recorded to {args.record} (by the simulator process)")
        print("\n".join(lines))
    if res.failure == ERROR:
        print(f"labkit pick: the trial hit a bug:\n{res.traceback}", file=sys.stderr, end="")
        return 1
    return 0


def _trial(rig, args, recorder_class):
    rec = recorder_class() if args.record else None
    res = rig.run_trial(args.seed, recorder=rec)
    if rec is not None:
        rec.save(args.record, res)
    return res


def _report(res, args, lines) -> int:
    """Print the trial (JSON or lines); exit status 1 if it hit a bug."""
    from labkit.sim.task import ERROR

    if args.json:
        out = res.to_json()
        out.pop("states")
        print(json.dumps(out))
    else:
        print("\n".join(lines))
        if args.record:
            print(f"  recorded to {args.record}")
    if res.failure == ERROR:
        print(f"labkit pick: the trial hit a bug:\n{res.traceback}", file=sys.stderr, end="")
        return 1
    return 0


def _times(res) -> list[str]:
    out = []
    if res.move_to_target_s is not None:
        out.append(f"  move to target   {res.move_to_target_s:6.3f} s (simulated)")
    if res.target_to_station_s is not None:
        out.append(f"  target to station {res.target_to_station_s:5.3f} s (simulated)")
    return out


def _bench_lines(res) -> list[str]:
    verdict = "picked and delivered" if res.success else f"FAILED: {res.failure} ({res.detail})"
    return [
        f"trial seed {res.seed}: {verdict}",
        *_times(res),
        f"  {res.n_detections} pepper(s) recognised; picked a {res.target_kind}; "
        f"{res.sim_time_s:.2f} s simulated in {res.wall_time_s:.2f} s",
    ]


def _greenhouse_lines(res) -> list[str]:
    verdict = "cut and collected" if res.success else f"FAILED: {res.failure} ({res.detail})"
    return [
        f"greenhouse trial seed {res.seed}: {verdict}",
        *_times(res),
        f"  {res.n_detections} pepper(s) seen; "
        f"{res.sim_time_s:.2f} s simulated in {res.wall_time_s:.2f} s",
    ]
