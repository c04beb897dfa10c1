"""The mobile platform's figures: one lidar scan, one particle-filter update, the map and the
localisation over a few seeds, each with a peer where one exists.

    python benchmarks/mobile.py                      # 3 seeds of the 3-row greenhouse
    python benchmarks/mobile.py --seeds 5 --rows 2 --length 4
    python benchmarks/mobile.py --only timing        # the two timings alone (seconds)

Goals (issue 15): one scan <= 2 ms, one update of 500 particles <= 5 ms, map IoU >= 0.9 at
5 cm cells, localisation along a row RMSE <= 2 cm and never over 5 cm. Timings are the median
of many repeats on whatever else the machine is doing (the minimum is printed too); the peers
are a plain numpy ray caster (every beam against every side of every solid the scan plane
cuts) and the same particle-filter update written as a Python loop over the particles.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

#: Mean CPU time per call (ms) of the last :func:`_timed`.
LAST_CPU_MS = 0.0


def _timed(fn, repeats: int, setup=None) -> tuple[float, float]:
    """Median and minimum wall time of ``fn()`` in milliseconds (``setup()`` before each, not
    timed); :data:`LAST_CPU_MS` holds the mean CPU time of the process per call (all threads:
    the machine may be loaded by others, the CPU time less so)."""
    global LAST_CPU_MS
    out, cpu = [], []
    for _ in range(repeats):
        if setup is not None:
            setup()
        c = time.process_time()
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    LAST_CPU_MS = 1e3 * float(np.mean(cpu))
    return 1e3 * float(np.median(out)), 1e3 * float(np.min(out))


def _load() -> str:
    import os

    return "load average " + ", ".join(f"{v:.1f}" for v in os.getloadavg())


def scan_timing(repeats: int = 500) -> None:
    from labkit.mobile.lidar import cast_rays, segments_of_boxes
    from labkit.sim.row.layout import sample_row_scene
    from labkit.sim.row.world import RAY_THREADS, RowWorld

    with RowWorld(sample_row_scene(0)) as w:
        spec = w.lidar
        pose = np.array([2.0, 0.8, 0.3])
        print(f"({_load()}; {RAY_THREADS} ray threads)")
        for label, th in ((f"{RAY_THREADS} threads", None), ("1 thread", 1), ("Bullet's 0", 0)):
            med, low = _timed(lambda: w.cast(pose, num_threads=th), repeats)
            print(f"lidar scan ({spec.n_beams} beams, rayTestBatch, {label}): {med:.2f} ms median, "
                  f"{low:.2f} ms min, CPU {LAST_CPU_MS:.2f} ms = {1e3 / LAST_CPU_MS:.0f} scans "
                  f"per CPU second (goal <= 2 ms)")  # fmt: skip
        med, low = _timed(lambda: w.scan(), repeats)
        print(
            f"  with the sensor model (noise, dropouts): {med:.2f} ms median, {low:.2f} ms min, "
            f"CPU {LAST_CPU_MS:.2f} ms"
        )
        c, s = np.cos(pose[2]), np.sin(pose[2])
        d3 = w._beams_L @ np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
        o3 = np.array([pose[0], pose[1], spec.height])
        starts, ends = [o3.tolist()] * len(d3), (o3 + spec.r_max * d3).tolist()
        cast_cpu = {}
        for label, th in ((f"{RAY_THREADS} threads", None), ("1 thread", 1)):
            n_th = RAY_THREADS if th is None else th
            med, low = _timed(lambda: w._ray_test(starts, ends, numThreads=n_th), repeats)
            cast_cpu[label] = LAST_CPU_MS
            print(f"  peer: rayTestBatch alone, {label}: {med:.2f} ms median, {low:.2f} ms min, "
                  f"CPU {LAST_CPU_MS:.2f} ms")  # fmt: skip
        # peer: the same scan with the boxes as Bullet's box primitives (the world before its
        # triangle meshes): the compounds shown to the rays, the meshes hidden
        p = w.sim.p
        for b in w.box_compounds:
            p.setCollisionFilterGroupMask(b, -1, 1, -1)
        for b in w.scan_meshes:
            p.setCollisionFilterGroupMask(b, -1, 0, 0)
        med, low = _timed(lambda: w.cast(pose), repeats)
        print(f"  peer: the boxes as Bullet's box primitives (before the meshes), "
              f"{RAY_THREADS} threads: {med:.2f} ms median, {low:.2f} ms min, CPU "
              f"{LAST_CPU_MS:.2f} ms")  # fmt: skip
        for b in w.box_compounds:
            p.setCollisionFilterGroupMask(b, -1, 0, 0)
        for b in w.scan_meshes:
            p.setCollisionFilterGroupMask(b, -1, 1, -1)
        cut = [s for s in w.scene.solids if s.cuts(spec.height)]
        boxes = [s for s in cut if s.shape == "box"]
        segs = segments_of_boxes(
            [b.centre for b in boxes], [b.size for b in boxes], [b.yaw for b in boxes]
        )
        circles = [(*s.centre, s.size[0]) for s in cut if s.shape == "cylinder" and not s.lying]
        a = spec.angles + pose[2]
        d = np.stack([np.cos(a), np.sin(a)], axis=-1)
        o = np.broadcast_to(pose[:2], d.shape)
        med, low = _timed(lambda: cast_rays(o, d, segs, circles, spec.r_max), max(5, repeats // 10))
        print(f"  peer: numpy caster, {len(segs)} sides + {len(circles)} circles: {med:.2f} ms "
              f"median, {low:.2f} ms min")  # fmt: skip
        print(f"({_load()})")


def pf_timing(repeats: int = 200, n: int = 500) -> None:
    from pathlib import Path

    from labkit.mobile.grid import load_map
    from labkit.mobile.localise import LikelihoodField, ParticleFilter
    from labkit.sim.row.layout import RowLayout, sample_row_scene
    from labkit.sim.row.world import RowWorld

    m = load_map(Path(__file__).parents[1] / "tests" / "mobile" / "data" / "map_1x1")
    scene = sample_row_scene(0, RowLayout(n_rows=1, row_length=1.0))
    with RowWorld(scene) as w:
        ranges = w.scan().ranges
    field = LikelihoodField(m)
    pf = ParticleFilter(field, n=n, seed=0)
    delta = np.array([0.04, 0.0, 0.005])

    def fresh():  # each update from particles about the truth: the same scan again and again
        pf.init_gaussian([0.0, 0.0, 0.0], (0.05, 0.05, 0.02))  # would lose the filter, whose
        pf.w_slow = pf.w_fast = 0.0  # recovery (a global search) is not the update timed here

    fresh()
    pf.update(delta, ranges)  # the compiled weight step loads from numba's cache once
    med, low = _timed(lambda: pf.update(delta, ranges), repeats, setup=fresh)
    print(f"particle-filter update ({n} particles, {pf.beams} beams): {med:.2f} ms median, "
          f"{low:.2f} ms min, CPU {LAST_CPU_MS:.2f} ms (goal <= 5 ms)")  # fmt: skip

    pts_B = pf._beam_points(ranges)

    def loop():  # the peer: one particle at a time, one beam at a time
        logw = np.empty(n)
        for k in range(n):
            x, y, t = pf.particles[k]
            c, s = np.cos(t), np.sin(t)
            total = 0.0
            for px, py in pts_B:
                q = np.array([[x + c * px - s * py, y + s * px + c * py]])
                d = field.distance_at(q)[0]
                total += np.log(field.z_hit * np.exp(-0.5 * (d / field.sigma_hit) ** 2)
                                + field.z_rand)  # fmt: skip
            logw[k] = total
        return logw

    pf_cpu = LAST_CPU_MS
    from labkit.mobile.se2 import points_to

    def weights_numpy():  # the peer in the same run: the weight step in plain numpy
        return field.log_likelihood(points_to(pf.particles, pts_B))

    def weights_compiled():
        return field.log_likelihood_of_poses(pf.particles, pts_B)

    np.testing.assert_allclose(weights_numpy(), weights_compiled(), rtol=1e-9, atol=1e-9)
    med, low = _timed(weights_compiled, repeats)
    print(f"  its weight step, compiled: {med:.2f} ms median, {low:.2f} ms min, CPU "
          f"{LAST_CPU_MS:.2f} ms")  # fmt: skip
    med, low = _timed(weights_numpy, repeats)
    print(f"  peer: the weight step in plain numpy: {med:.2f} ms median, {low:.2f} ms min, CPU "
          f"{LAST_CPU_MS:.2f} ms; updates per CPU second {1e3 / pf_cpu:.0f}")  # fmt: skip
    med, low = _timed(loop, 2)
    print(f"  peer: the weights in a Python loop over particles and beams: {med:.0f} ms")


def drives(seeds: int, rows: int, length: float, particles: int) -> None:
    from labkit.sim.row.layout import RowLayout
    from labkit.sim.row.runs import run_localisation, run_mapping

    layout = RowLayout(n_rows=rows, row_length=length)
    print(
        f"\n{rows} rows of {length:g} m ({_load()}); seed: IoU, trajectory RMSE / max (online,"
        " odometry alone);"
        f" localisation along path 1 ({particles} particles): RMSE / max, heading RMSE"
    )
    iou, traj, loc, worst = [], [], [], []
    for seed in range(seeds):
        r = run_mapping(seed, layout)
        res = run_localisation(r.map, seed, seed=seed, layout=layout, particles=particles)
        iou.append(r.iou)
        traj.append(r.trajectory_rmse_m)
        loc.append(res.rmse_m)
        worst.append(res.max_error_m)
        print(
            f"  seed {seed}: IoU {r.iou:.3f}, trajectory {100 * r.trajectory_rmse_m:.1f} / "
            f"{100 * r.trajectory_max_m:.1f} cm (online {100 * r.online_rmse_m:.1f} cm, odometry "
            f"{100 * r.odometry_rmse_m:.1f} cm), "
            f"{r.distance_m:.0f} m in {r.wall_time_s:.0f} s; localisation "
            f"{100 * res.rmse_m:.1f} / {100 * res.max_error_m:.1f} cm, "
            f"{res.heading_rmse_deg:.2f} deg, update {res.update_ms:.1f} ms"
        )
    print(
        f"  mean IoU {np.mean(iou):.3f} (goal >= 0.9), trajectory RMSE {100 * np.mean(traj):.1f}"
        f" cm; localisation RMSE {100 * np.mean(loc):.1f} cm (goal <= 2), worst "
        f"{100 * np.max(worst):.1f} cm (goal <= 5)"
    )


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--rows", type=int, default=3)
    ap.add_argument("--length", type=float, default=6.0)
    ap.add_argument("--particles", type=int, default=500)
    ap.add_argument("--only", choices=["timing", "drives"])
    args = ap.parse_args(argv)
    if args.only != "drives":
        scan_timing()
        pf_timing(n=args.particles)
    if args.only != "timing":
        drives(args.seeds, args.rows, args.length, args.particles)


if __name__ == "__main__":
    main()
