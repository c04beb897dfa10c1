"""Kinematics speed and success, each beside PyBullet on the same arm, measured in one run.

    python benchmarks/kinematics.py            # full run (about a minute)
    python benchmarks/kinematics.py --quick    # smaller samples

Prints FK poses/s (batched and single call), closed-form IK poses/s (all 8 branches, batches of
10^4) and single-call latency, numeric IK success rate and solves/s; PyBullet's
``getLinkState(computeForwardKinematics=True)`` and ``calculateInverseKinematics`` on the URDF
generated from the same DH table give the comparison figures. No assertions: figures only.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

from labkit.kinematics import SEED_ARM as arm
from labkit.kinematics.rotations import quat_xyzw_from_matrix


def best_of(fn, repeat: int) -> float:
    """Smallest wall time of ``repeat`` calls (seconds)."""
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def per_call(fn, args, repeat: int = 3) -> float:
    """Mean seconds per call of ``fn(a)`` over ``args``, best of ``repeat`` passes."""
    return best_of(lambda: [fn(a) for a in args], repeat) / len(args)


def pose_errors(T_a, T_b):
    from labkit.kinematics.rotations import angle_between

    return np.linalg.norm(T_a[..., :3, 3] - T_b[..., :3, 3], axis=-1), angle_between(
        T_a[..., :3, :3], T_b[..., :3, :3]
    )


class PyBulletArm:
    """The seed arm's URDF in a DIRECT PyBullet client, for comparison figures."""

    def __init__(self):
        import pybullet
        from pybullet_utils import bullet_client

        from labkit._assets import asset_path

        self.p = bullet_client.BulletClient(connection_mode=pybullet.DIRECT)
        self.body = self.p.loadURDF(str(asset_path("arm", "seed_arm.urdf")), useFixedBase=True)
        names = {
            self.p.getJointInfo(self.body, j)[12].decode(): j
            for j in range(self.p.getNumJoints(self.body))
        }
        self.joints = [
            j
            for j in range(self.p.getNumJoints(self.body))
            if self.p.getJointInfo(self.body, j)[2] == pybullet.JOINT_REVOLUTE
        ]
        self.flange = names["link6"]

    def set(self, q):
        for j, v in zip(self.joints, q):
            self.p.resetJointState(self.body, j, float(v))

    def fk(self, q):
        self.set(q)
        return self.p.getLinkState(self.body, self.flange, computeForwardKinematics=True)[4:6]

    def ik(self, T, q_start):
        self.set(q_start)
        quat = quat_xyzw_from_matrix(T[:3, :3]).tolist()
        lo, hi = arm.q_min.tolist(), arm.q_max.tolist()
        return self.p.calculateInverseKinematics(
            self.body,
            self.flange,
            T[:3, 3].tolist(),
            quat,
            lowerLimits=lo,
            upperLimits=hi,
            jointRanges=(arm.q_max - arm.q_min).tolist(),
            restPoses=list(q_start),
            maxNumIterations=200,
            residualThreshold=1e-10,
        )

    def close(self):
        self.p.disconnect()


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller samples (for a smoke run)")
    args = ap.parse_args(argv)
    n_batch = 10_000
    n_single = 2_000 if args.quick else 20_000
    n_numeric = 2_000 if args.quick else 10_000
    n_pb = 500 if args.quick else 2_000
    repeat = 3 if args.quick else 9

    q = arm.random_joints(10 * n_batch, seed=0)
    T = arm.fk(q)
    # warm up (compile, or load the compiled cache)
    arm.fk(q[:10]), arm.fk(q), arm.ik(T[:10]), arm.ik(T[:n_batch]), arm.ik_numeric(T[:10])

    rows = []
    fk_batch = 10 * n_batch / best_of(lambda: arm.fk(q), repeat)
    fk_single = 1.0 / per_call(arm.fk, q[:n_single])
    ik_batch = n_batch / best_of(lambda: arm.ik(T[:n_batch]), repeat)
    ik_single = per_call(arm.ik, T[:n_single])

    t = time.perf_counter()
    res = arm.ik_numeric(T[:n_numeric], seed=0)
    t_num = time.perf_counter() - t
    num_rate = n_numeric / t_num
    num_pos, num_rot = pose_errors(arm.fk(res.q), T[:n_numeric])

    pb = PyBulletArm()
    try:
        pb_fk = 1.0 / per_call(pb.fk, q[:n_pb], repeat=1)
        p_err = max(
            np.abs(np.array(pb.fk(qi)[0]) - Ti[:3, 3]).max() for qi, Ti in zip(q[:200], T[:200])
        )
        starts = arm.random_joints(n_pb, seed=1)
        t = time.perf_counter()
        q_pb = np.array([pb.ik(Ti, si) for Ti, si in zip(T[:n_pb], starts)])
        t_pb = time.perf_counter() - t
    finally:
        pb.close()
    pb_rate = n_pb / t_pb
    pb_pos, pb_rot = pose_errors(arm.fk(q_pb), T[:n_pb])

    def rate(pos, rot, tp, tr):
        return 100.0 * np.mean((pos <= tp) & (rot <= tr))

    print(
        f"# labkit kinematics benchmark ({platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cores, "
        f"numba threads {__import__('numba').get_num_threads()})"
    )
    print()
    print("| figure | labkit | PyBullet | goal |")
    print("|---|---:|---:|---:|")
    rows = [
        ("FK, batched (poses/s)", f"{fk_batch:,.0f}", "n/a (no batch API)", ">= 5,000,000"),
        ("FK, one call (poses/s)", f"{fk_single:,.0f}", f"{pb_fk:,.0f}", ""),
        (
            "closed-form IK, 8 branches, batches of 10^4 (poses/s)",
            f"{ik_batch:,.0f}",
            "n/a (numeric only)",
            ">= 2,000,000",
        ),
        ("closed-form IK, one pose (us)", f"{ik_single * 1e6:.1f}", "n/a", "<= 20"),
        (
            "numeric IK, batched (solves/s)",
            f"{num_rate:,.0f}",
            f"{pb_rate:,.0f} (one call each)",
            ">= 20,000",
        ),
        (
            "numeric IK success, 1e-9 m and 1e-9 rad (%)",
            f"{rate(num_pos, num_rot, 1e-9, 1e-9):.2f}",
            f"{rate(pb_pos, pb_rot, 1e-9, 1e-9):.2f}",
            ">= 99.9",
        ),
        (
            "numeric IK success, 1 mm and 0.01 rad (%)",
            f"{rate(num_pos, num_rot, 1e-3, 1e-2):.2f}",
            f"{rate(pb_pos, pb_rot, 1e-3, 1e-2):.2f}",
            "",
        ),
    ]
    for r in rows:
        print("| " + " | ".join(r) + " |")
    print()
    print(
        f"samples: FK batch {10 * n_batch}, single calls {n_single}, "
        f"numeric IK {n_numeric} random poses within "
        f"limits (seeded), PyBullet {n_pb}; PyBullet FK agrees with labkit to {p_err:.1e} m; "
        f"labkit numeric IK used {res.starts.mean():.2f} starts and "
        f"{res.iterations.mean():.1f} iterations per pose on average"
    )


if __name__ == "__main__":
    main()
