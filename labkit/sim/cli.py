"""``labkit pick``: one pick trial on the simulated rig."""

from __future__ import annotations

import json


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
        "--seed", type=int, default=0, help="scene seed (the same seed gives the same trial)"
    )
    p.add_argument(
        "--calibration-poses",
        type=int,
        default=16,
        help="marker views for the eye-to-hand calibration",
    )
    p.add_argument("--json", action="store_true", help="print the trial as JSON")
    p.add_argument("--gui", action="store_true", help="open PyBullet's window (needs a display)")
    p.add_argument(
        "--record", metavar="PATH", help="save the trial (.npz) for `labkit view --replay`"
    )
    p.set_defaults(func=_cmd_pick)


def _cmd_pick(args) -> int:
    if args.scenario == "greenhouse":
        return _cmd_pick_greenhouse(args)
    from labkit.sim.bench.rig import BenchRig
    from labkit.sim.record import Recorder

    with BenchRig(calibration_poses=args.calibration_poses, gui=args.gui) as rig:
        rec = Recorder() if args.record else None
        res = rig.run_trial(args.seed, recorder=rec)
        if rec is not None:
            rec.save(args.record, res)
        s = rig.setup_result
    out = res.to_json()
    out.pop("states")
    if args.json:
        print(json.dumps(out))
        return 0
    print(
        f"set-up: camera calibrated from {s.markers_seen}/{s.calibration_poses} marker views, "
        f"reprojection {s.reprojection_rms_px:.2f} px rms"
    )
    verdict = "picked and delivered" if res.success else f"FAILED: {res.failure} ({res.detail})"
    print(f"trial seed {res.seed}: {verdict}")
    if res.move_to_target_s is not None:
        print(f"  move to target   {res.move_to_target_s:6.3f} s (simulated)")
    if res.target_to_station_s is not None:
        print(f"  target to station {res.target_to_station_s:5.3f} s (simulated)")
    print(
        f"  {res.n_detections} pepper(s) recognised; picked a {res.target_kind}; "
        f"{res.sim_time_s:.2f} s simulated in {res.wall_time_s:.2f} s"
    )
    if args.record:
        print(f"  recorded to {args.record}")
    return 0


def _cmd_pick_greenhouse(args) -> int:
    from labkit.sim.greenhouse.rig import GreenhouseRecorder, GreenhouseRig

    with GreenhouseRig(gui=args.gui) as rig:
        rec = GreenhouseRecorder() if args.record else None
        res = rig.run_trial(args.seed, recorder=rec)
        if rec is not None:
            rec.save(args.record, res)
    out = res.to_json()
    out.pop("states")
    if args.json:
        print(json.dumps(out))
        return 0
    verdict = "cut and collected" if res.success else f"FAILED: {res.failure} ({res.detail})"
    print(f"greenhouse trial seed {res.seed}: {verdict}")
    if res.move_to_target_s is not None:
        print(f"  move to target   {res.move_to_target_s:6.3f} s (simulated)")
    if res.target_to_station_s is not None:
        print(f"  target to station {res.target_to_station_s:5.3f} s (simulated)")
    print(
        f"  {res.n_detections} pepper(s) seen; {res.sim_time_s:.2f} s simulated in {res.wall_time_s:.2f} s"
    )
    return 0
