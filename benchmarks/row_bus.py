"""The row harvest as four processes on the bus (``labkit row --processes``) against the same
harvest in one process (the peer, measured in the same run).

    python benchmarks/row_bus.py                 # seed 1, one row of 2 m
    python benchmarks/row_bus.py --length 1      # a shorter row

The map is built once by the mapping drive, saved, and read back by both (so neither's
figure holds the mapping). The harvest's wall seconds are the same span in both, from the
world's set-up to the end of the drive, with one difference: the bus's holds the power-up
handshake (the simulator's answer to its power command, the mobile platform's and the arm's,
the start call: tens of milliseconds), which the one process has no need of; neither holds
process start-up. Prints, for each: the harvest's wall seconds
(``RowResult.wall_time_s``: the world's set-up to the end of the drive, in the simulator
process for the bus), the whole call's wall seconds, and the CPU seconds (the bus's: the sum of
its four processes and the launcher); the lockstep's overhead in % of the one-process harvest's
wall time and per simulated second; and whether the two results agree bit for bit (every field
but the wall clock's).

No assertions: figures only. The machine is shared: compare the ratios of the same run, and the
CPU seconds.
"""

from __future__ import annotations

import argparse
import json
import resource
import tempfile
import time
from pathlib import Path

WALL = ("wall_time_s", "cpu_time_s", "real_time_factor", "real_time_factor_cpu",
        "mapping_wall_time_s")  # fmt: skip


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--length", type=float, default=2.0)
    args = ap.parse_args()

    from labkit.bus.row import run_row_processes
    from labkit.mobile.grid import load_map, save_map
    from labkit.sim.row.harvest import run_row
    from labkit.sim.row.layout import RowLayout
    from labkit.sim.row.runs import run_mapping

    layout = RowLayout(n_rows=1, row_length=args.length)
    occ = run_mapping(args.seed, layout).map
    with tempfile.TemporaryDirectory() as d:
        save_map(occ, Path(d))
        occ = load_map(d)  # as the simulator process reads it (the files round the origin)
        t, c = time.perf_counter(), time.process_time()
        one = run_row(args.seed, length=args.length, map=occ).to_json()
        one_wall, one_cpu = time.perf_counter() - t, time.process_time() - c
        t, c, cc = time.perf_counter(), time.process_time(), _children_cpu()
        bus, extra = run_row_processes(args.seed, length=args.length, map_dir=d)
        bus_wall = time.perf_counter() - t
        bus_cpu = time.process_time() - c + _children_cpu() - cc
    same = {k: v for k, v in one.items() if k not in WALL} == {
        k: v for k, v in bus.items() if k not in WALL
    }
    over = bus["wall_time_s"] / one["wall_time_s"] - 1.0
    print(json.dumps({
        "seed": args.seed, "length_m": args.length, "sim_time_s": one["sim_time_s"],
        "harvest_wall_s": {"one_process": round(one["wall_time_s"], 2),
                           "processes": round(bus["wall_time_s"], 2)},
        "call_wall_s": {"one_process": round(one_wall, 2), "processes": round(bus_wall, 2)},
        "cpu_s": {"one_process": round(one_cpu, 2), "processes": round(bus_cpu, 2)},
        "lockstep_overhead_pct": round(100 * over, 1),
        "overhead_s_per_simulated_s": round(
            (bus["wall_time_s"] - one["wall_time_s"]) / one["sim_time_s"], 3),
        "bit_for_bit": same,
    }, indent=1))  # fmt: skip


if __name__ == "__main__":
    main()
