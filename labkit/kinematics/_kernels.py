r"""Compiled kernels: forward kinematics and the geometric Jacobian of a modified-DH chain.

Each kernel is scalar code over one pose inside a ``prange`` loop over the batch, compiled by
numba, so one pose and 10^5 poses take the same code path and both cores share a batch. The
readable numpy reference is :meth:`labkit.kinematics.dh.DHTable.fk_reference`; tests hold these
kernels to it.

Threads, forks and Ctrl-C. Importing this module sets numba's threading layer to
:data:`THREADING_LAYER` (``'workqueue'``, numba's own scheduler) unless the environment variable
``NUMBA_THREADING_LAYER`` already chooses one. numba's default on Linux is GNU OpenMP, after
which ``os.fork()`` kills the child ("fork() called from a process already using GNU OpenMP")
and a fork-based :mod:`multiprocessing` pool hangs; the workqueue layer is fork-safe. It is not
safe for two threads launching parallel kernels at once, so :func:`run_batch` lets one thread at
a time use the parallel twin of a kernel and runs the others' batches on the serial twin (the
same code, same results). TBB would be safe for both but needs the ``tbb`` package (a 7 MB
wheel and its ``tcmlib``) for no measured gain on the kit's two-core machines. Batches smaller
than :data:`PARALLEL_MIN_BATCH` always run serially (no thread start-up for one pose), and long
batches run in chunks of :data:`CHUNK_SIZE` rows so that Ctrl-C is delivered between two chunks.

The chain product exploits the structure of eq. (2): multiplying a pose ``T`` by
``{}^{i-1}T_i`` only mixes T's columns,

.. math::

    [t_0\ t_1\ t_2\ t_3]\,{}^{i-1}T_i =
    [c\theta\, t_0 + s\theta c\alpha\, t_1 + s\theta s\alpha\, t_2,\;
     -s\theta\, t_0 + c\theta c\alpha\, t_1 + c\theta s\alpha\, t_2,\;
     -s\alpha\, t_1 + c\alpha\, t_2,\;
     a\, t_0 - s\alpha d\, t_1 + c\alpha d\, t_2 + t_3]
"""

from __future__ import annotations

import math
import os
import threading

import numba
import numpy as np
from numba import njit, prange

#: numba's threading layer for the kit's parallel kernels: fork-safe (see the module docstring).
THREADING_LAYER = "workqueue"
#: Batches smaller than this run on one thread (thread start-up costs more than it saves).
PARALLEL_MIN_BATCH = 512
#: Rows per kernel call: a longer batch runs in chunks, between which Python can deliver
#: KeyboardInterrupt (one chunk of FK or closed-form IK takes a few tens of milliseconds).
CHUNK_SIZE = 1 << 16


def _configure_numba() -> None:
    """Choose :data:`THREADING_LAYER` before any parallel kernel has started numba's threads.

    An explicit ``NUMBA_THREADING_LAYER`` in the environment wins; once numba's threads run, the
    layer can no longer change and is left as it is.
    """
    if os.environ.get("NUMBA_THREADING_LAYER"):
        return
    from numba.np.ufunc import parallel

    if not getattr(parallel, "_is_initialized", False):
        numba.config.THREADING_LAYER = THREADING_LAYER


_configure_numba()

#: Held by the one thread that runs a parallel kernel (workqueue is not thread-safe).
_PARALLEL_LOCK = threading.Lock()


def _reset_lock_in_child() -> None:
    global _PARALLEL_LOCK
    _PARALLEL_LOCK = threading.Lock()  # a fork while another thread held it must not block


os.register_at_fork(after_in_child=_reset_lock_in_child)


def call_kernel(parallel_kernel, serial_kernel, rows: int, *args):
    """``parallel_kernel(*args)`` for ``rows >= PARALLEL_MIN_BATCH`` if no other thread is running
    a parallel kernel, else ``serial_kernel(*args)`` (the same code on one thread, same results)."""
    if rows < PARALLEL_MIN_BATCH:
        return serial_kernel(*args)
    if _PARALLEL_LOCK.acquire(blocking=False):
        try:
            _configure_numba()  # again: numba re-reads its config when NUMBA_* variables change
            return parallel_kernel(*args)
        finally:
            _PARALLEL_LOCK.release()
    return serial_kernel(*args)


def run_batch(parallel_kernel, serial_kernel, n: int, args) -> None:
    """Run a kernel over rows ``0 .. n-1`` in chunks of :data:`CHUNK_SIZE` rows (between which
    KeyboardInterrupt is delivered); ``args(start, stop)`` gives its arguments for rows
    ``start:stop`` (``args(None, None)``: the whole arrays). Each chunk goes through
    :func:`call_kernel`."""
    if n <= CHUNK_SIZE:
        call_kernel(parallel_kernel, serial_kernel, n, *args(None, None))
        return
    for start in range(0, n, CHUNK_SIZE):
        stop = min(start + CHUNK_SIZE, n)
        call_kernel(parallel_kernel, serial_kernel, stop - start, *args(start, stop))


@njit(cache=True, inline="always")
def _apply_link(T, a, ca, sa, d, ct, st):
    # T (4x4, last row implicit [0 0 0 1]) <- T @ modified-DH(a, alpha, d, theta), in place.
    for r in range(3):
        t0, t1, t2, t3 = T[r, 0], T[r, 1], T[r, 2], T[r, 3]
        T[r, 0] = ct * t0 + st * ca * t1 + st * sa * t2
        T[r, 1] = -st * t0 + ct * ca * t1 + ct * sa * t2
        T[r, 2] = -sa * t1 + ca * t2
        T[r, 3] = a * t0 - sa * d * t1 + ca * d * t2 + t3


@njit(cache=True)
def _fk_one(q, a, ca, sa, d, offset, tool, use_tool, T):
    for r in range(4):
        for c in range(4):
            T[r, c] = 1.0 if r == c else 0.0
    n = a.shape[0]
    for j in range(n):
        th = q[j] + offset[j]
        _apply_link(T, a[j], ca[j], sa[j], d[j], math.cos(th), math.sin(th))
    if use_tool:
        _apply_link(
            T,
            tool[0],
            math.cos(tool[1]),
            math.sin(tool[1]),
            tool[2],
            math.cos(tool[3]),
            math.sin(tool[3]),
        )


@njit(cache=True, parallel=True)
def _fk_batch_parallel(q, a, ca, sa, d, offset, tool, use_tool, out):
    for i in prange(q.shape[0]):
        _fk_one(q[i], a, ca, sa, d, offset, tool, use_tool, out[i])


@njit(cache=True)
def _fk_batch_serial(q, a, ca, sa, d, offset, tool, use_tool, out):
    for i in range(q.shape[0]):
        _fk_one(q[i], a, ca, sa, d, offset, tool, use_tool, out[i])


def fk_batch(q, a, ca, sa, d, offset, tool, use_tool, out):
    """FK of ``q`` (N, n) into ``out`` (N, 4, 4): the chain product of eq. (5), whose elements
    are eq. (6), times the tool matrix 6T7 when ``use_tool`` (eq. 7); each link is eq. (2)."""
    if q.shape[0] < PARALLEL_MIN_BATCH:  # the one-pose path, without run_batch's overhead
        _fk_batch_serial(q, a, ca, sa, d, offset, tool, use_tool, out)
        return
    run_batch(
        _fk_batch_parallel,
        _fk_batch_serial,
        q.shape[0],
        lambda i, j: (q[i:j], a, ca, sa, d, offset, tool, use_tool, out[i:j]),
    )


@njit(cache=True)
def _jacobian_one(q, a, ca, sa, d, offset, tool, use_tool, J, T, Z, O):
    # Frames of every joint: joint j turns about z of DH frame j (modified convention), whose
    # origin is O[j]; the end point is the flange (or tool) origin.
    for r in range(4):
        for c in range(4):
            T[r, c] = 1.0 if r == c else 0.0
    n = a.shape[0]
    for j in range(n):
        th = q[j] + offset[j]
        _apply_link(T, a[j], ca[j], sa[j], d[j], math.cos(th), math.sin(th))
        for r in range(3):
            Z[j, r] = T[r, 2]
            O[j, r] = T[r, 3]
    if use_tool:
        _apply_link(
            T,
            tool[0],
            math.cos(tool[1]),
            math.sin(tool[1]),
            tool[2],
            math.cos(tool[3]),
            math.sin(tool[3]),
        )
    px, py, pz = T[0, 3], T[1, 3], T[2, 3]
    for j in range(n):
        rx, ry, rz = px - O[j, 0], py - O[j, 1], pz - O[j, 2]
        zx, zy, zz = Z[j, 0], Z[j, 1], Z[j, 2]
        J[0, j] = zy * rz - zz * ry
        J[1, j] = zz * rx - zx * rz
        J[2, j] = zx * ry - zy * rx
        J[3, j] = zx
        J[4, j] = zy
        J[5, j] = zz


@njit(cache=True, parallel=True)
def _jacobian_batch_parallel(q, a, ca, sa, d, offset, tool, use_tool, out):
    n = a.shape[0]
    for i in prange(q.shape[0]):
        T = np.empty((4, 4))
        Z = np.empty((n, 3))
        O = np.empty((n, 3))
        _jacobian_one(q[i], a, ca, sa, d, offset, tool, use_tool, out[i], T, Z, O)


@njit(cache=True)
def _jacobian_batch_serial(q, a, ca, sa, d, offset, tool, use_tool, out):
    n = a.shape[0]
    T = np.empty((4, 4))
    Z = np.empty((n, 3))
    O = np.empty((n, 3))
    for i in range(q.shape[0]):
        _jacobian_one(q[i], a, ca, sa, d, offset, tool, use_tool, out[i], T, Z, O)


def jacobian_batch(q, a, ca, sa, d, offset, tool, use_tool, out):
    """Geometric Jacobian of ``q`` (N, n) into ``out`` (N, 6, n), from the frames of the chain
    product of eqs. (5)-(7) (the flange of eq. 6, or the tool of eq. 7 when ``use_tool``):
    column j is ``(z_j x (o_n - o_j), z_j)`` for the revolute joint j."""
    if q.shape[0] < PARALLEL_MIN_BATCH:  # the one-pose path, without run_batch's overhead
        _jacobian_batch_serial(q, a, ca, sa, d, offset, tool, use_tool, out)
        return
    run_batch(
        _jacobian_batch_parallel,
        _jacobian_batch_serial,
        q.shape[0],
        lambda i, j: (q[i:j], a, ca, sa, d, offset, tool, use_tool, out[i:j]),
    )
