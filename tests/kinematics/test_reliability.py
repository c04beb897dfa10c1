"""Kinematics that can be forked, interrupted and called from threads, and that never report
an overflowing pose as reachable."""

import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from labkit import errors
from labkit.kinematics import SEED_ARM as arm
from labkit.kinematics import numeric

#: Generous bounds (s) for a child process: cold numba caches compile for tens of seconds.
CHILD_TIMEOUT = 180
#: How long after SIGINT a long ik_numeric may take to stop (s); chunks take ~0.1 s.
INTERRUPT_BOUND = 5.0

Q = np.array([0.3, 0.6, 1.9, 0.4, -0.7, 1.1])
#: Within the outermost-reach bound from the base (0.628 m) but 0.602 m from the shoulder,
#: beyond the arm's 0.578 m: numeric IK cannot skip it and tries every start.
UNREACHABLE_P = (0.0, 0.0, 0.6)


def _run(code: str, **kwargs) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_THREADING_LAYER"}
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True,
        text=True,
        timeout=CHILD_TIMEOUT,
        env=env,
        **kwargs,
    )


# -- overflow ---------------------------------------------------------------------------------
@pytest.mark.parametrize("x", [1e155, -1e200, 1.7e308])
def test_a_far_position_whose_square_overflows_has_no_branch(x):
    T = arm.fk(Q)
    T[0, 3] = x
    sol = arm.ik(T)
    assert int(sol.n_valid) == 0 and not sol.within_limits.any()
    assert np.isfinite(sol.q).all()
    with pytest.raises(errors.UnreachableError, match="out of reach"):
        arm.ik_nearest(T, Q)


def test_overflowing_positions_in_a_batch_leave_the_others_alone():
    q = arm.random_joints(600, seed=4)  # above PARALLEL_MIN_BATCH: the parallel kernel
    T = arm.fk(q)
    T[::7, 1, 3] = 1e160
    sol = arm.ik(T)
    far = np.zeros(600, bool)
    far[::7] = True
    assert not sol.valid[far].any()
    assert (sol.n_valid[~far] > 0).all()


def test_numeric_ik_reports_a_far_pose_as_failed_with_its_true_distance():
    T = arm.fk(Q)
    T[0, 3] = 1e155
    res = arm.ik_numeric(T, seed=0)
    assert not res.success and int(res.starts) == 0
    assert np.isfinite(res.pos_err) and res.pos_err == pytest.approx(1e155)
    assert arm.within_limits(res.q)


def test_numeric_ik_refuses_a_position_whose_norm_overflows():
    T = arm.fk(Q)
    T[:2, 3] = 1.7e308
    with pytest.raises(errors.UnreachableError, match="too large"):
        arm.ik_numeric(T)


def test_a_far_tool_pose_has_no_branch_and_a_bad_one_is_named_as_given():
    T = arm.fk_tool(Q)
    T[2, 3] = -1.79e308
    assert int(arm.ik_tool(T).n_valid) == 0
    T[:3, :3] = 1e308  # the product with (6T7)^-1 overflows: report T_07, the caller's input
    with pytest.raises(errors.NotARotationError, match="T_07"):
        arm.ik_tool(T)


def test_a_wrist_centre_on_the_shoulder_axis_gives_finite_exact_joints():
    # d2 = hypot(d3, d4): the wrist centre can sit on joint 2's axis, where theta2 is free
    from labkit.kinematics import Arm

    lim = np.full(6, np.pi)
    a = Arm(0.05, 0.5, 0.3, 0.4, 0.1, -lim, lim, np.ones(6), np.ones(6))
    q = np.array([0.2, 0.0, np.pi, 0.3, 0.8, -0.4])  # elbow folded back: wrist on the axis
    T = a.fk(q)
    sol = a.ik(T)
    assert np.isfinite(sol.q).all() and sol.valid.any()
    assert np.allclose(a.fk(sol.q[sol.valid]), T, atol=1e-9)


# -- bounded arguments ------------------------------------------------------------------------
@pytest.mark.parametrize(
    "kwargs",
    [
        {"max_starts": 10**9},
        {"max_starts": 0},
        {"iters_per_start": numeric.MAX_ITERS_PER_START + 1},
        {"seed": float("nan")},
        {"seed": -1},
        {"tol_pos": float("inf")},
        {"tol_rot": float("nan")},
    ],
)
def test_numeric_ik_refuses_counts_tolerances_and_seeds_out_of_range(kwargs):
    with pytest.raises(errors.ConfigurationError):
        arm.ik_numeric(arm.fk(Q), **kwargs)


@pytest.mark.slow
def test_numeric_ik_broadcasts_q0_against_the_poses_or_says_why_not():
    T = arm.fk(np.stack([Q, Q + 0.1]))
    res = arm.ik_numeric(T[0], q0=np.stack([Q, Q, Q]) + 0.01, seed=0)
    assert res.q.shape == (3, 6) and res.success.all()
    with pytest.raises(errors.ShapeError, match="do not broadcast"):
        arm.ik_numeric(T, q0=np.zeros((3, 6)))


def test_ik_nearest_broadcasts_q_ref_or_says_why_not():
    T = arm.fk(Q)
    assert np.allclose(arm.ik_nearest(T, np.stack([Q, Q]) + 0.01), Q)
    with pytest.raises(errors.ShapeError, match="do not broadcast"):
        arm.ik_nearest(arm.fk(np.stack([Q, Q])), np.zeros((3, 6)))


@pytest.mark.parametrize("n", [-1, 10**12, 2.5, float("nan"), None, "3", True])
def test_random_joints_refuses_counts_it_cannot_allocate_or_make_sense_of(n):
    with pytest.raises(errors.ConfigurationError, match="whole number"):
        arm.random_joints(n)


@pytest.mark.parametrize("margin", [float("nan"), -0.1, float("inf")])
def test_random_joints_refuses_a_margin_that_is_not_a_finite_angle(margin):
    with pytest.raises(errors.ConfigurationError, match="margin"):
        arm.random_joints(3, margin=margin)


def test_numeric_ik_results_do_not_depend_on_how_the_starts_are_split(monkeypatch):
    q = arm.random_joints(40, seed=8)
    T = arm.fk(q)
    T[::5, :3, 3] = UNREACHABLE_P  # these use every start
    a = arm.ik_numeric(T, seed=2, max_starts=12)
    monkeypatch.setattr(numeric, "STARTS_PER_CALL", 7)
    b = arm.ik_numeric(T, seed=2, max_starts=12)
    for name in ("q", "success", "pos_err", "rot_err", "iterations", "starts"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert (a.starts[::5] == 12).all()


# -- threads, forks, Ctrl-C -------------------------------------------------------------------
@pytest.mark.slow
def test_batched_calls_from_several_threads_at_once_agree_with_one_thread():
    # in a child: without the kit's lock, numba's workqueue layer aborts the whole process
    proc = _run(
        """
        import threading
        import numpy as np
        from labkit.kinematics import SEED_ARM as arm
        q = arm.random_joints(2048, seed=5)
        want = (arm.fk(q), arm.jacobian(q), arm.ik(arm.fk(q)).q)
        out = [None] * 4

        def work(k):
            for _ in range(5):
                out[k] = (arm.fk(q), arm.jacobian(q), arm.ik(want[0]).q)

        threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
        [t.start() for t in threads]
        [t.join() for t in threads]
        print("agree", all(np.array_equal(a, b) for o in out for a, b in zip(o, want)))
        """
    )
    assert proc.returncode == 0, proc.stderr
    assert "agree True" in proc.stdout, proc.stdout + proc.stderr


@pytest.mark.slow
def test_a_child_forked_after_a_batched_call_can_use_the_kinematics():
    proc = _run(
        """
        import os
        import numpy as np
        from labkit.kinematics import SEED_ARM as arm
        q = arm.random_joints(4096, seed=1)
        T = arm.fk(q); arm.ik(T); arm.ik_numeric(T[:600], seed=0)   # parallel kernels ran
        pid = os.fork()
        if pid == 0:
            ok = np.allclose(arm.fk(q), T) and arm.ik(T).valid.any()
            os._exit(0 if ok else 3)
        _, status = os.waitpid(pid, 0)
        print("child status", os.waitstatus_to_exitcode(status))
        """
    )
    assert proc.returncode == 0, proc.stderr
    assert "child status 0" in proc.stdout, proc.stdout + proc.stderr


@pytest.mark.slow
def test_a_fork_pool_after_a_batched_call_finishes():
    proc = _run(
        """
        import multiprocessing as mp
        import numpy as np
        from labkit.kinematics import SEED_ARM as arm

        def work(seed):
            q = arm.random_joints(2048, seed=seed)
            return float(np.abs(arm.fk(q)[:, :3, 3]).sum())

        if __name__ == "__main__":
            arm.fk(arm.random_joints(4096, seed=0))   # the parallel kernel ran in the parent
            with mp.get_context("fork").Pool(2) as pool:
                got = pool.map(work, [1, 2])
            print("pool", got == [work(1), work(2)])
        """
    )
    assert proc.returncode == 0, proc.stderr
    assert "pool True" in proc.stdout, proc.stdout + proc.stderr


@pytest.mark.slow
def test_a_long_numeric_ik_stops_on_ctrl_c():
    code = f"""
        import sys, time
        import numpy as np
        from labkit.kinematics import SEED_ARM as arm
        from labkit.kinematics.numeric import MAX_STARTS
        T = np.tile(np.eye(4), (2000, 1, 1)); T[:, :3, 3] = {UNREACHABLE_P}   # unreachable
        arm.ik_numeric(T[:1], max_starts=2)                       # compile before the clock starts
        print("go", flush=True)
        try:
            arm.ik_numeric(T, max_starts=MAX_STARTS)
        except KeyboardInterrupt:
            print("interrupted", flush=True)
            sys.exit(7)
        print("finished", flush=True)
    """
    proc = subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(code)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert proc.stdout.readline().strip() == "go"
        time.sleep(1.0)
        t0 = time.monotonic()
        proc.send_signal(signal.SIGINT)
        rc = proc.wait(timeout=INTERRUPT_BOUND)
        waited = time.monotonic() - t0
    finally:
        proc.kill()
        proc.wait()
    assert rc == 7, proc.stderr.read()
    assert waited < INTERRUPT_BOUND
