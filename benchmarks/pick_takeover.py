"""Every takeover moment of the pick: ``labkit pick --processes --kill coordinator@T`` for T
across the trial, each compared with the unkilled run.

    python benchmarks/pick_takeover.py                   # seed 1, T = 0.5, 1.0, ... s
    python benchmarks/pick_takeover.py --seed 2 --step 0.25 --jobs 2

For each T: the outcome (success, failure, the pepper picked) against the run with no kill,
and the commands sent on the bus (from the trace, each call counted once by its number, so a
replay is not counted again): the gripper's targets and the arm's moves, in order. A takeover
is right when the outcome is the same and no command was sent that the unkilled run did not
send (the successor may only skip what its predecessor did already). No assertions: counts.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

MOVES = ("move_joints", "move_line", "move_to_pose")


def commands(trace) -> list:
    """The gripper's targets and the arm's moves, each call once, in the order sent."""
    from labkit.bus.trace import read_trace

    seen, out = set(), []
    for row in read_trace(trace):
        if row["type"] != "Call":
            continue
        b = row["body"]
        if b.get("op") == "grip" or b.get("op") in MOVES:
            who = (row["key"], b["seq"])
            if who in seen:
                continue
            seen.add(who)
            out.append("grip %.3f" % b["args"]["opening"] if b["op"] == "grip" else b["op"])
    return out


def one(seed: int, t: float | None, tmp: Path) -> dict:
    from labkit.bus.pick import run_pick

    trace = tmp / f"trace-{t}.jsonl"
    res, bus = run_pick(seed, kill=[] if t is None else [("coordinator", t)], trace=trace)
    return {
        "t": t,
        "success": res["success"],
        "failure": res["failure"],
        "target_kind": res["target_kind"],
        "restarts": bus["process_restarts"],
        "commands": commands(trace),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--step", type=float, default=0.5)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        ref = one(a.seed, None, Path(d))
        from labkit.sim.bench.rig import BenchRig  # the trial's length, from the one-process run

        with BenchRig() as rig:
            length = rig.run_trial(a.seed).sim_time_s
        ts = [round(a.step * i, 6) for i in range(1, int(length / a.step) + 1)]
        with ThreadPoolExecutor(a.jobs) as ex:
            rows = list(ex.map(lambda t: one(a.seed, t, Path(d)), ts))
    ok = 0
    for r in rows:
        same = (r["success"], r["failure"]) == (ref["success"], ref["failure"])
        extra = list(r["commands"])
        for c in ref["commands"]:
            if c in extra:
                extra.remove(c)
        r["same_outcome"], r["extra_commands"] = same, extra
        ok += same and not extra
        if not a.json:
            print(
                f"T={r['t']:5.2f}  {'success' if r['success'] else r['failure']:<14} "
                f"restarts={r['restarts']}  commands={len(r['commands'])} "
                f"(unkilled {len(ref['commands'])})  extra={extra or '-'}"
            )
    load = os.getloadavg()[0]
    summary = {"seed": a.seed, "trial_s": length, "moments": len(rows), "right": ok, "load": load}
    if a.json:
        print(json.dumps({"reference": ref, "rows": rows, **summary}))
    else:
        print(
            f"unkilled: {'success' if ref['success'] else ref['failure']}, "
            f"commands {ref['commands']}"
        )
        print(f"{ok} of {len(rows)} takeovers right (trial {length:.2f} s; load {load:.1f})")


if __name__ == "__main__":
    main()
