"""The message bus (labkit.bus): loopback latency, and the lockstep clock's cost on a pick.

    python benchmarks/bus.py            # 5000 pings, seeds 1 and 2
    python benchmarks/bus.py --quick    # 1000 pings, seed 1
    python benchmarks/bus.py --repeat 3 # each pair 3 times, and the fastest of each

Prints

- the round trip of a tick on zenoh between two processes on 127.0.0.1 (a Tick out, its
  TickAck back, as the lockstep clock does at each tick that wakes a process; the ticks all
  answers stand for it steps with no message): p50 and p99 over N pings, and half of it
  as the one-way latency (goal: p99 <= 1 ms), with the encode/decode cost of a tick and of a
  camera frame;
- the same pick run in one process (``BenchRig.run_trial``, the peer) and as four processes on
  the bus (``labkit.bus.pick.run_pick``), in the same run: the trial's wall time, the lockstep's
  overhead in % of the one-process trial (goal <= 30 %), per tick, and the whole run's wall and
  CPU seconds (the children's CPU for the bus). Both trial times are the same span,
  ``run_trial``'s (the scene laid, settled, picked, settled, scored: in the bus run inside the
  simulator process); neither holds process start-up, the set-up phase or the power-up.

No assertions: figures only. The machine is shared: compare the ratios measured in the same
run, and the CPU seconds (what the code does, whatever the load).
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import time

import numpy as np

from labkit.bus import messages as m
from labkit.bus.node import Node, free_ports

RESPONDER = """
import sys
from labkit.bus import messages as m
from labkit.bus.node import Node
me, peer = int(sys.argv[1]), int(sys.argv[2])
node = Node("arm", me, [peer])
def on_tick(key, msg):
    node.put(m.key_ack("arm"), m.TickAck("arm", msg.k, m.IDLE))
node.subscribe(m.key_ticks_for("arm"), on_tick)  # the ticks that wake it
node.announce()
sys.stdin.read()  # until the benchmark closes the pipe
node.close()
"""


def latency(n: int) -> dict:
    p0, p1 = free_ports(2)
    child = subprocess.Popen(
        [sys.executable, "-c", RESPONDER, str(p1), str(p0)], stdin=subprocess.PIPE
    )
    node = Node("sim", p0, [p1])
    try:
        node.watch_alive()
        node.subscribe(m.key_ack("arm"))
        node.wait_alive(["arm"], timeout=60)
        key = m.key_tick(("arm",))  # a tick that wakes the arm
        node.wait_subscribers(key, timeout=60)
        q, f = np.zeros(6), np.zeros(2)
        rtt = np.empty(n)
        for k in range(-100, n):  # 100 warm-up pings
            t = time.perf_counter()
            node.put(key, m.Tick(k, k / 240, q, f, ("arm",)))
            node.receive(lambda key, msg, k=k: msg.k == k, timeout=10)
            if k >= 0:
                rtt[k] = time.perf_counter() - t
    finally:
        node.close()
        child.stdin.close()
        child.wait(30)
    return {"p50": np.percentile(rtt, 50), "p99": np.percentile(rtt, 99), "n": n}


def codec() -> dict:
    tick = m.Tick(7, 1.0, np.zeros(6), np.zeros(2), ("arm",))
    ack = m.TickAck("mobile", 7, m.COMMAND, -1, np.array([0.25, 0.0]))
    call = m.Call("joints_for", 3, 7, {"T_07": np.eye(4), "q_ref": np.zeros(6)}, tick)
    image = m.Reply(3, 7, np.zeros((480, 640, 3), np.uint8))
    out = {}
    for name, msg, reps in (
        ("tick (binary frame)", tick, 20000),
        ("tick ack (binary frame)", ack, 20000),
        ("call (JSON frame)", call, 5000),
        ("image", image, 200),
    ):
        frame = m.encode(msg)
        t = time.perf_counter()
        for _ in range(reps):
            m.decode(m.encode(msg))
        out[name] = ((time.perf_counter() - t) / reps, len(frame))
    return out


def children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def lockstep(seeds, poses: int) -> list[dict]:
    from labkit.bus.pick import run_pick, world_digest
    from labkit.sim.bench.rig import BenchRig
    from labkit.sim.client import TIME_STEP

    rows = []
    for seed in seeds:
        w, c = time.perf_counter(), time.process_time()
        with BenchRig(calibration_poses=poses) as rig:
            one = rig.run_trial(seed)
            digest = world_digest(rig.world)
        one_wall, one_cpu = time.perf_counter() - w, time.process_time() - c
        w, c = time.perf_counter(), children_cpu()
        bus, extra = run_pick(seed, calibration_poses=poses)
        bus_wall, bus_cpu = time.perf_counter() - w, children_cpu() - c
        ticks = int(round(bus["sim_time_s"] / TIME_STEP))
        rows.append(
            dict(
                seed=seed,
                same=bus["success"] == one.success
                and bus["sim_time_s"] == one.sim_time_s
                and extra["world_digest"] == digest,  # the final state, bit for bit
                one_trial=one.wall_time_s,
                bus_trial=bus["wall_time_s"],
                ticks=ticks,
                one_wall=one_wall,
                one_cpu=one_cpu,
                bus_wall=bus_wall,
                bus_cpu=bus_cpu,
            )
        )
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--poses", type=int, default=6, help="calibration views (the set-up)")
    ap.add_argument(
        "--repeat", type=int, default=1, help="run each seed's pair this many times (then the "
        "overhead of the fastest of each, as timeit takes the best: a loaded machine's waits "
        "only ever add)",
    )  # fmt: skip
    args = ap.parse_args()
    n, seeds = (1000, [1]) if args.quick else (5000, [1, 2])
    load = os.getloadavg()[0]
    print(f"{os.cpu_count()} cores, load {load:.1f}; eclipse-zenoh peer mode on tcp/127.0.0.1")
    lat = latency(n)
    print(
        f"tick round trip over {lat['n']} pings: p50 {1e3 * lat['p50']:.3f} ms, "
        f"p99 {1e3 * lat['p99']:.3f} ms; one way (half): p50 {5e2 * lat['p50']:.3f} ms, "
        f"p99 {5e2 * lat['p99']:.3f} ms (goal p99 <= 1 ms)"
    )
    for name, (s, size) in codec().items():
        print(f"encode+decode of a {name} ({size} bytes): {1e6 * s:.1f} us")
    rows = [r for _ in range(max(args.repeat, 1)) for r in lockstep(seeds, args.poses)]
    for r in rows:
        over = r["bus_trial"] / r["one_trial"] - 1.0
        per_tick = (r["bus_trial"] - r["one_trial"]) / max(r["ticks"], 1)
        print(
            f"seed {r['seed']} ({r['ticks']} ticks, same result: {r['same']}): trial "
            f"{r['one_trial']:.2f} s in one process, {r['bus_trial']:.2f} s on the bus: "
            f"lockstep overhead {100 * over:.0f} % (goal <= 30 %), {1e3 * per_tick:.2f} ms a tick; "
            f"whole run {r['one_wall']:.1f} s wall / {r['one_cpu']:.1f} CPU-s in one process, "
            f"{r['bus_wall']:.1f} s wall / {r['bus_cpu']:.1f} CPU-s as 4 processes "
            f"(ratio {r['bus_cpu'] / r['one_cpu']:.2f} in CPU)"
        )
    if args.repeat > 1:
        for seed in seeds:
            mine = [r for r in rows if r["seed"] == seed]
            one, bus = min(r["one_trial"] for r in mine), min(r["bus_trial"] for r in mine)
            print(
                f"seed {seed}, the fastest of {len(mine)}: {one:.3f} s in one process, {bus:.3f} "
                f"s on the bus: lockstep overhead {100 * (bus / one - 1):.0f} %, "
                f"{1e3 * (bus - one) / max(mine[0]['ticks'], 1):.3f} ms a tick"
            )


if __name__ == "__main__":
    main()
