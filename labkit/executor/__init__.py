"""Where the kit's many-task commands run: this process, the kit's process pool, or Dask.

``labkit experiment``, ``labkit sweep`` and ``labkit grade`` hand their tasks (trials,
notebooks) to an :class:`Executor` made from a :class:`Where`:

==========================  =====================================================================
``Where(workers=N)``        the kit's own pool of N spawned processes (``N == 1``: this process)
``Where(cluster=N)``        a Dask ``LocalCluster`` of N single-threaded worker processes,
                            started for the run and stopped after it (``--cluster local:N``)
``Where(scheduler=ADDR)``   the workers of a running Dask scheduler (``--scheduler ADDR``): a
                            room of lab PCs, or a SLURM cluster through ``dask-jobqueue``
==========================  =====================================================================

What every task needs and is the same for all of them (a rig's calibration and templates) is
shipped once with :meth:`Executor.share`, not with each task: in the pool it is written to one
file that each worker reads once; on Dask it is a worker plugin, which the scheduler also hands
to workers that join (or are restarted) later. A task gets it back with :func:`shared`.

Results do not depend on where the tasks ran (each task is a pure function of its inputs), only
the order in which they come back does. A task that kills its Dask worker (a segfault, the out of
memory killer) is run again on another worker; one that kills a second worker comes back as a
:class:`WorkerDied` instead of its result, with the reason, and the other tasks go on.

A command adds the three options with :func:`labkit._cli.add_where_arguments` and reads them back
with :func:`where_from_args`.

Examples
--------
>>> with Executor(Where(workers=1)) as ex:
...     ref = ex.share({"offset": 10})
...     sorted(ex.as_completed(_add_offset, [1, 2, 3], ref))
[(0, 11), (1, 12), (2, 13)]
"""

from __future__ import annotations

import multiprocessing as mp
import os
import pickle
import shutil
import signal
import sys
import tempfile
import threading
import time
import uuid
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures import as_completed as _pool_completed
from dataclasses import dataclass
from multiprocessing import util as mp_util

from labkit._cli import scheduler_address_problem
from labkit.errors import ConfigurationError

__all__ = [
    "Where",
    "Executor",
    "SharedRef",
    "WorkerDied",
    "shared",
    "where_from_args",
    "WORKER_DEATHS",
]

#: Worker deaths a task may cause before it is given up as :class:`WorkerDied`: the first is
#: taken for bad luck (a machine switched off) and the task runs again elsewhere.
WORKER_DEATHS = 2


@dataclass(frozen=True)
class Where:
    """Where tasks run: at most one of ``workers``, ``cluster``, ``scheduler``.

    Attributes
    ----------
    workers : int, optional
        Processes of the kit's own pool (default: one per core; 1 runs in this process).
    cluster : int, optional
        Workers of a Dask ``LocalCluster`` started for the run.
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://10.0.0.5:8786``).

    >>> Where(cluster=2).kind, Where(scheduler="tcp://10.0.0.5:8786").uses_dask
    ('cluster', True)
    >>> Where(workers=2, cluster=2)
    Traceback (most recent call last):
    ...
    labkit.errors.ConfigurationError: give at most one of workers, cluster and scheduler, ...
    """

    workers: int | None = None
    cluster: int | None = None
    scheduler: str | None = None

    def __post_init__(self):
        given = [k for k in ("workers", "cluster", "scheduler") if getattr(self, k) is not None]
        if len(given) > 1:
            raise ConfigurationError(
                "give at most one of workers, cluster and scheduler, got "
                + " and ".join(f"{k}={getattr(self, k)!r}" for k in given)
            )
        for name in ("workers", "cluster"):
            n = getattr(self, name)
            if n is not None and (isinstance(n, bool) or not isinstance(n, int) or n < 1):
                raise ConfigurationError(f"{name} must be a whole number >= 1, got {n!r}")
        if self.scheduler is not None:
            why = scheduler_address_problem(self.scheduler)
            if why:
                raise ConfigurationError(f"scheduler: {why}")

    @property
    def kind(self) -> str:
        """``"pool"``, ``"cluster"`` or ``"scheduler"``."""
        if self.cluster is not None:
            return "cluster"
        return "scheduler" if self.scheduler is not None else "pool"

    @property
    def uses_dask(self) -> bool:
        return self.kind != "pool"


def where_from_args(args) -> Where:
    """The :class:`Where` of a command's ``--workers``/``--scheduler``/``--cluster`` options
    (:func:`labkit._cli.add_where_arguments`)."""
    return Where(
        workers=getattr(args, "workers", None),
        cluster=getattr(args, "cluster", None),
        scheduler=getattr(args, "scheduler", None),
    )


@dataclass(frozen=True)
class WorkerDied:
    """What :meth:`Executor.as_completed` gives for a task that killed :data:`WORKER_DEATHS`
    workers (or as many as the scheduler allows), instead of its result."""

    reason: str


@dataclass(frozen=True)
class SharedRef:
    """A handle on a value shipped once to every worker (:meth:`Executor.share`); tasks get it
    with :func:`shared`. ``path`` is the pool's copy (None where the value is already there)."""

    token: str
    path: str | None = None
    #: Run with the token in a pool worker that read the value, when it exits.
    release: Callable[[str], None] | None = None


# -- the worker side ------------------------------------------------------------------------------
#: token -> value, in each worker process (and in this one, for the in-process executor).
_SHARED: dict = {}


def shared(ref: SharedRef):
    """The value behind ``ref``, in a task: read once per worker process, then kept."""
    if ref.token not in _SHARED:
        if ref.path is None:
            raise ConfigurationError(
                f"shared value {ref.token} is not on this worker: it was released, or this "
                "worker did not get the plugin that carries it"
            )
        with open(ref.path, "rb") as fh:
            _SHARED[ref.token] = pickle.load(fh)
        if ref.release is not None:  # when the pool lets this worker go
            mp_util.Finalize(None, ref.release, args=(ref.token,), exitpriority=10)
    return _SHARED[ref.token]


#: How often (s) a pool worker checks that the process that started it is still there.
PARENT_POLL_S = 0.5


def _exit_when_orphaned(parent: int) -> None:
    """A pool worker's watch: end this process once its parent is gone (killed by SIGTERM or
    SIGKILL, so its pool never shut down); a worker would otherwise finish its task, and an
    hour-long trial would run on for nobody."""
    while os.getppid() == parent:
        time.sleep(PARENT_POLL_S)
    os._exit(1)


def _init_pool_worker() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    threading.Thread(
        target=_exit_when_orphaned, args=(os.getppid(),), name="labkit-orphan-watch", daemon=True
    ).start()


def _call(fn, ref, item):
    return fn(shared(ref), item) if ref is not None else fn(item)


def _add_offset(value: dict, x: int) -> int:  # the module doctest's task
    return value["offset"] + x


# -- the client side ------------------------------------------------------------------------------
class Executor:
    """Runs tasks where a :class:`Where` says; a context manager (its workers are stopped, or
    let go of, when the block ends).

    Parameters
    ----------
    where : Where
    tasks : int, optional
        How many tasks are coming at most (the pool starts no more processes than that).
    say : callable, optional
        Where notes go (the dashboard's address, a scheduler without workers): a function of
        one line; default stderr.
    """

    def __init__(self, where: Where, *, tasks: int | None = None, say: Callable | None = None):
        if not isinstance(where, Where):
            raise ConfigurationError(f"where must be a Where, got {type(where).__name__}")
        self.where = where
        self.say = say or (lambda line: print(line, file=sys.stderr, flush=True))
        self._pool = None
        self._dask = None
        self._tmp = None
        self._refs: list[SharedRef] = []
        if where.uses_dask:
            from labkit.executor._dask import DaskSide

            self._dask = DaskSide(where, self.say)
        else:
            n = where.workers if where.workers is not None else os.cpu_count() or 1
            n = min(n, tasks) if tasks is not None else n
            self.workers = max(1, n)
            if self.workers > 1:  # a fresh interpreter per worker: no PyBullet state is shared
                self._pool = ProcessPoolExecutor(
                    self.workers,
                    mp_context=mp.get_context("spawn"),
                    initializer=_init_pool_worker,
                )

    @property
    def dashboard(self) -> str | None:
        """The Dask dashboard's address, when one is up."""
        return self._dask.dashboard if self._dask is not None else None

    def share(self, value, release: Callable[[str], None] | None = None) -> SharedRef:
        """Ship ``value`` (picklable) once to every worker; tasks get it back with
        :func:`shared`. ``release(token)`` runs in each worker when it is let go of
        (:meth:`unshare`, the end of the block) or the worker exits."""
        token = uuid.uuid4().hex
        if self._dask is not None:
            ref = SharedRef(token)
            self._dask.share(token, pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL), release)
        elif self._pool is not None:
            if self._tmp is None:
                self._tmp = tempfile.mkdtemp(prefix="labkit-shared-")
            path = os.path.join(self._tmp, f"{token}.pkl")
            with open(path, "wb") as fh:
                pickle.dump(value, fh, protocol=pickle.HIGHEST_PROTOCOL)
            ref = SharedRef(token, path, release)
        else:
            ref = SharedRef(token)
            _SHARED[token] = value
        self._refs.append((ref, release))
        return ref

    def unshare(self, ref: SharedRef) -> None:
        """Let go of a shared value on every worker (its ``release`` runs there)."""
        for k, (r, release) in enumerate(self._refs):
            if r == ref:
                del self._refs[k]
                break
        else:
            return
        if self._dask is not None:
            self._dask.unshare(ref.token)
            return
        if ref.path is not None:  # the pool's workers keep their copy until they exit
            os.unlink(ref.path)
            return
        _SHARED.pop(ref.token, None)
        if release is not None:
            release(ref.token)

    def map(
        self, fn: Callable, items: Iterable, ref: SharedRef | None = None, name: str = "task"
    ) -> list:
        """``[fn(item) ...]`` (``fn(shared(ref), item)`` with ``ref``), in the order of
        ``items``; a task whose workers died is a :class:`WorkerDied` there."""
        items = list(items)
        out = [None] * len(items)
        for i, r in self.as_completed(fn, items, ref, name):
            out[i] = r
        return out

    def as_completed(
        self, fn: Callable, items: Iterable, ref: SharedRef | None = None, name: str = "task"
    ) -> Iterator[tuple[int, object]]:
        """Run ``fn(item)`` (``fn(shared(ref), item)``) for every item and yield ``(index,
        result)`` as each finishes. ``fn`` must be picklable (a module-level function).
        ``name`` prefixes the tasks' names on the Dask dashboard."""
        items = list(items)
        if self._dask is not None:
            yield from self._dask.as_completed(_call, fn, items, ref, name)
        elif self._pool is not None:
            futures = {self._pool.submit(_call, fn, ref, x): i for i, x in enumerate(items)}
            try:
                for f in _pool_completed(futures):
                    yield futures[f], f.result()
            finally:
                for f in futures:
                    f.cancel()
        else:
            for i, x in enumerate(items):
                yield i, _call(fn, ref, x)

    def close(self) -> None:
        """Let go of the shared values and stop the workers this executor started (the pool
        lets running tasks end, so that each worker closes what it holds)."""
        try:
            for ref, _ in list(self._refs):
                try:
                    self.unshare(ref)
                except Exception:  # noqa: BLE001 - closing: a worker may be gone already
                    pass
        finally:
            if self._pool is not None:
                self._pool.shutdown(wait=True, cancel_futures=True)
                self._pool = None
            if self._dask is not None:
                self._dask.close()
                self._dask = None
            if self._tmp is not None:
                shutil.rmtree(self._tmp, ignore_errors=True)
                self._tmp = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
