"""How soon a process killed from *outside* is seen: ticks the simulator stepped, and wall ms.

    python benchmarks/bus_kill.py                  # 3 kills of each process, pick and row
    python benchmarks/bus_kill.py --kills 2 --only pick

``labkit pick --processes`` and ``labkit row --processes --length 1`` are run, and while the
clock runs another process (this one) SIGKILLs the arm, the mobile platform or the coordinator
at a wall moment drawn at random (seeded) from the clock's run (not the kit's ``--kill``, which
dies at a tick it chose). The simulator keeps a :class:`labkit.bus.watchdog.StepLog` (the wall
moment of every tick stepped, and of every standing answer it dropped because its giver
died), so the kill's moment is told as the tick the clock was at then. Printed for each kill:
the ticks stepped between the kill and the simulator dropping the dead process's answer (the
clock stands from there), the wall ms, whether the clock was running free (every answer
standing) at the kill, the wall seconds the clock stood for the restart, and whether the run
then completed with every tick stepped once (the trace's ticks, each published once) and each
pick asked once. Then the distribution (max, p95, median) of ticks and of ms, and the load.

No assertions: figures only (the machine is shared: read the load printed with them).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

ROLES = ("arm", "mobile", "coordinator")
#: Wall seconds after the clock's first step in which a kill is drawn (the pick's trial takes
#: about 0.4 s on an idle machine; the row's 1 m harvest some tens of seconds).
WINDOW_S = {"pick": (0.02, 0.35), "row": (0.5, 12.0)}


def _child_pid(module: str, role: str) -> int | None:
    me = os.getpid()
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
            argv = (d / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])
        if ppid == me and module.encode() in argv and role.encode() in argv:
            return int(d.name)
    return None


def one_kill(scenario: str, role: str, delay: float, seed: int, map_dir, tmp: Path) -> dict:
    """Run ``scenario`` once, SIGKILL ``role`` ``delay`` wall seconds after the clock's first
    step, and measure."""
    from labkit.bus.trace import read_trace
    from labkit.bus.watchdog import STEP_LOG_ENV

    log = tmp / f"{scenario}-{role}-{delay:.3f}.npz"
    trace = tmp / f"{scenario}-{role}-{delay:.3f}.jsonl"
    os.environ[STEP_LOG_ENV] = str(log)
    box: dict = {}

    def run() -> None:
        try:
            if scenario == "pick":
                from labkit.bus.pick import run_pick

                box["out"] = run_pick(seed, trace=trace)
            else:
                from labkit.bus.row import run_row_processes

                box["out"] = run_row_processes(seed, length=1.0, map_dir=map_dir, trace=trace)
        except Exception as exc:  # noqa: BLE001 - reported
            box["error"] = f"{type(exc).__name__}: {exc}"[:300]

    th = threading.Thread(target=run)
    th.start()
    started = log.with_suffix(".started")
    while not started.exists() and th.is_alive():
        time.sleep(0.001)
    time.sleep(delay)
    module = f"labkit.bus.{scenario}"
    pid = _child_pid(module, role)
    t_kill = time.monotonic_ns()
    if pid is not None and th.is_alive():
        os.kill(pid, signal.SIGKILL)
    else:
        t_kill = None
    th.join()
    os.environ.pop(STEP_LOG_ENV, None)
    out = {"scenario": scenario, "role": role, "delay_s": round(delay, 3)}
    if not log.exists():
        return {**out, "error": box.get("error", "no step log")}
    z = np.load(log)
    steps, drops, who = z["steps"], z["drops"], z["who"]
    if t_kill is None or len(steps) == 0 or t_kill > steps[-1, 0]:
        return {**out, "killed": False, "note": "the clock had ended before the kill"}
    before = steps[steps[:, 0] <= t_kill]
    k_kill = int(before[-1, 1]) if len(before) else int(steps[0, 1]) - 1
    mine = [i for i in range(len(drops)) if who[i] == role and drops[i, 0] >= t_kill]
    if mine:
        ns_seen, k_seen = int(drops[mine[0], 0]), int(drops[mine[0], 1])
    elif "out" in box:
        # the clock was waiting (in a receive, no step) until the successor came up: the death
        # is seen by the successor, at the tick the clock stood at (its "died" event)
        died = [e for e in box["out"][1]["events"] if (e["process"], e["event"]) == (role, "died")]
        if not died:
            return {**out, "killed": True, "error": "no drop of its answer and no death event"}
        ns_seen, k_seen = None, int(died[0]["k"])
    else:
        return {**out, "killed": True, "error": box.get("error", "no drop of its answer")}
    went = [int(t) for t, g in zip(z["tokens"], z["gone"]) if g == role and t >= t_kill]
    after = steps[steps[:, 0] > t_kill]
    free = bool(len(after) and after[0, 1] == k_kill + 1 and after[0, 0] - t_kill < 2e6)
    t_seen = t_kill if ns_seen is None else ns_seen
    resumed = steps[steps[:, 0] > t_seen]
    out.update(
        killed=True,
        k_at_kill=k_kill,
        ticks_to_seen=k_seen - k_kill,
        ms_to_seen=None if ns_seen is None else round((ns_seen - t_kill) / 1e6, 3),
        ms_to_token_gone=round((went[0] - t_kill) / 1e6, 3) if went else None,
        free_running=free,
        clock_stood_s=round((resumed[0, 0] - t_seen) / 1e9, 3) if len(resumed) else None,
    )
    if "error" in box:
        return {**out, "completed": False, "error": box["error"]}
    res, bus = box["out"]
    rows = read_trace(trace)
    ticks = [r["body"]["k"] for r in rows if r["type"] in ("Tick", "RowTick")]
    calls = [(r["key"], r["body"]["seq"], r["body"]["op"]) for r in rows if r["type"] == "Call"]
    replays = {(e["process"], e["seq"]) for e in bus["events"] if e["event"] == "replayed"}
    if scenario == "row":  # a call sent again to a restarted coordinator is the same call
        calls = sorted(set(calls))
    # each stop picked once in the world (the row's picks are the simulator's picking world's)
    picks = [
        (r["body"]["args"].get("stop"), r["body"]["seq"])
        for r in rows
        if r["type"] == "Call"
        and r["body"]["op"] == "pick"
        and r["key"].endswith("/sim/call" if scenario == "row" else "/arm/call")
    ]
    if scenario == "row":
        picks = [stop for stop, _ in picks]
    out.update(
        completed=bool(res.get("success", res.get("completed"))),
        failure=res.get("failure"),
        process_restarts=bus["process_restarts"],
        events=[(e["process"], e["event"], e.get("k")) for e in bus["events"]],
        ticks_once=len(ticks) == len(set(ticks)),
        calls_once=len(calls) - len(replays) == len(set(calls)) and len(picks) == len(set(picks)),
    )
    return out


def _dist(x) -> dict | None:
    x = np.asarray([v for v in x if v is not None], dtype=np.float64)
    if not len(x):
        return None
    return {"max": round(float(x.max()), 3), "p95": round(float(np.percentile(x, 95)), 3),
            "median": round(float(np.median(x)), 3)}  # fmt: skip


def _figures(rs) -> dict:
    """The distribution of ticks and of wall ms to the death seen, and the counts."""
    seen = [r for r in rs if "ticks_to_seen" in r]
    return {
        "kills_seen": len(seen),
        "not_measured": len(rs) - len(seen),
        "ticks": _dist([r["ticks_to_seen"] for r in seen]),
        "ms_token_gone": _dist([r["ms_to_token_gone"] for r in seen]),
        "ms_answer_dropped": _dist([r["ms_to_seen"] for r in seen if r["free_running"]]),
        "free_running_at_kill": sum(r["free_running"] for r in seen),
        "within_3_ticks": sum(r["ticks_to_seen"] <= 3 for r in seen),
        "completed": sum(bool(r.get("completed")) for r in seen),
        "nothing_twice": sum(bool(r.get("ticks_once") and r.get("calls_once")) for r in seen),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kills", type=int, default=3, help="kills of each process per scenario")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--only", choices=("pick", "row"), default=None)
    ap.add_argument("--roles", default=",".join(ROLES))
    args = ap.parse_args()
    rng = np.random.default_rng(20261218)
    scenarios = [args.only] if args.only else ["pick", "row"]
    results = []
    load0 = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="bus-kill-") as d:
        tmp = Path(d)
        map_dir = None
        if "row" in scenarios:
            from labkit.mobile.grid import save_map
            from labkit.sim.row.layout import RowLayout
            from labkit.sim.row.runs import run_mapping

            map_dir = tmp / "map"
            save_map(run_mapping(args.seed, RowLayout(n_rows=1, row_length=1.0)).map, map_dir)
        for scenario in scenarios:
            lo, hi = WINDOW_S[scenario]
            for role in args.roles.split(","):
                for _ in range(args.kills):
                    delay = float(rng.uniform(lo, hi))
                    r = one_kill(scenario, role, delay, args.seed, map_dir, tmp)
                    print(json.dumps(r), flush=True)
                    results.append(r)
    summary = {"load_1min": [round(load0, 2), round(os.getloadavg()[0], 2)]}
    groups = {"all": results}
    for r in results:
        groups.setdefault(f"{r['scenario']} {r['role']}", []).append(r)
    for name, rs in groups.items():
        summary[name] = _figures(rs)
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
