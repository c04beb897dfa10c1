"""The Dask side of :class:`labkit.executor.Executor` (imported only when a run uses Dask).

A ``LocalCluster`` is started with single-threaded worker processes (a rig is one PyBullet world:
one task at a time per process) and the scheduler's ``allowed-failures`` at
``WORKER_DEATHS - 1``, so a task that kills a worker runs once more elsewhere and is given up
when it kills a second one. A running scheduler keeps its own setting (start it with
``DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES=1``, as the README does); the client reads it
and says so when it differs.
"""

from __future__ import annotations

import importlib.util
import logging
import pickle
import uuid

from distributed import Client, LocalCluster, WorkerPlugin
from distributed import as_completed as _dask_completed

from labkit.errors import ConfigurationError
from labkit.executor import _SHARED, WORKER_DEATHS, WorkerDied

#: The scheduler settings of a labkit cluster: a task is given up when it has killed
#: ``WORKER_DEATHS`` workers, and a worker holds only the task it runs (with more queued on a
#: worker, a task that kills it would make its queue-mates suspects too).
SCHEDULER_CONFIG = {
    "distributed.scheduler.allowed-failures": WORKER_DEATHS - 1,
    "distributed.scheduler.worker-saturation": 1.0,
}
#: Quieter housekeeping for a cluster that runs trials of half a second: the event loop's
#: tick monitor every 500 ms (Dask's default 20 ms), no statistical profiler in the workers
#: (10 ms samples), the system and memory monitors every 2 s and 1 s. Measured on 2 idle
#: workers and their scheduler: 0.165 CPU-s per second of wall time with Dask's defaults,
#: 0.024 with these, CPU the trials then have.
QUIET_CONFIG = {
    "distributed.admin.tick.interval": "500ms",
    "distributed.worker.profile.enabled": False,
    "distributed.admin.system-monitor.interval": "2s",
    "distributed.worker.memory.monitor-interval": "1s",
}


def config_env(config: dict) -> dict:
    """``config`` as the environment variables Dask reads (``DASK_A__B_C``)."""
    return {
        f"DASK_{k.upper().replace('.', '__').replace('-', '_')}": str(v) for k, v in config.items()
    }


#: The same as environment variables for ``dask scheduler`` (the README's command).
SCHEDULER_ENV = " ".join(f"{k}={v}" for k, v in config_env(SCHEDULER_CONFIG).items())
#: Seconds to wait for a running scheduler to answer before giving up.
CONNECT_TIMEOUT_S = 10.0


class SharedPlugin(WorkerPlugin):
    """Carries one shared value to every worker, those that join later included; its
    teardown (the value let go of, or the worker closing) runs the value's ``release``."""

    def __init__(self, token: str, payload: bytes, release=None):
        self.token = token
        self.payload = payload
        self.release = release
        self.name = f"labkit-shared-{token}"

    def setup(self, worker) -> None:
        _SHARED[self.token] = pickle.loads(self.payload)

    def teardown(self, worker) -> None:
        _SHARED.pop(self.token, None)
        if self.release is not None:
            self.release(self.token)


def _address(worker) -> str:
    return str(getattr(worker, "address", worker))


def _death_reason(exc) -> str:
    """Why a task was given up (a :class:`distributed.scheduler.KilledWorker`), in words."""
    return (
        f"it killed the {exc.allowed_failures + 1} Dask workers that ran it (the last at "
        f"{_address(exc.last_worker)}): a crash outside Python, such as a segfault in C code or "
        "the out-of-memory killer; see that worker's log"
    )


def _scheduler_facts(dask_scheduler) -> tuple[int, float, bool]:
    """The scheduler's ``allowed-failures`` and ``worker-saturation``, and whether it can draw
    its dashboard (bokeh)."""
    return (
        int(dask_scheduler.allowed_failures),
        float(dask_scheduler.WORKER_SATURATION),
        importlib.util.find_spec("bokeh") is not None,
    )


class DaskSide:
    """A client of a ``LocalCluster`` it started, or of a running scheduler."""

    def __init__(self, where, say):
        import dask

        self.say = say
        self.cluster = None
        self._plugins: dict[str, str] = {}
        if where.kind == "cluster":
            with dask.config.set({**SCHEDULER_CONFIG, **QUIET_CONFIG}):
                self.cluster = LocalCluster(
                    n_workers=where.cluster,
                    threads_per_worker=1,
                    processes=True,
                    host="127.0.0.1",
                    dashboard_address=":0",  # a free port: never a neighbour's 8787
                    # worker deaths are told as WorkerDied, not as the scheduler's log lines
                    silence_logs=logging.CRITICAL,
                )
            self.client = Client(self.cluster)
        else:
            try:
                self.client = Client(where.scheduler, timeout=CONNECT_TIMEOUT_S)
            except (OSError, TimeoutError) as exc:
                raise ConfigurationError(
                    f"no Dask scheduler answers at {where.scheduler} within "
                    f"{CONNECT_TIMEOUT_S:g} s ({type(exc).__name__}); start one with `dask "
                    "scheduler` on that machine (see the README, 'On a lab's machines'), or "
                    "use --cluster local:N"
                ) from None
        self.allowed_failures, saturation, drawn = self.client.run_on_scheduler(_scheduler_facts)
        if (self.allowed_failures, saturation) != tuple(SCHEDULER_CONFIG.values()):
            self.say(
                f"note: this scheduler gives a task up after {self.allowed_failures + 1} worker "
                f"deaths and sends a worker up to {saturation:g} tasks per thread (labkit's own "
                f"clusters: {WORKER_DEATHS} and 1, so that only the task that killed a worker is "
                f"blamed); start it with {SCHEDULER_ENV} to match"
            )
        info = self.client.scheduler_info()
        up = drawn and "dashboard" in info["services"]
        self.dashboard = self.client.dashboard_link if up else None
        n = len(info["workers"])
        where_s = where.scheduler or self.cluster.scheduler_address
        self.say(
            f"dask: {n} workers at {where_s}"
            + (f"; dashboard {self.dashboard}" if self.dashboard else "")
        )
        if n == 0:
            self.say(
                f"note: no worker has joined {where_s} yet; tasks wait for one (start them "
                f"with `dask worker {where_s} --nthreads 1`)"
            )

    def share(self, token: str, payload: bytes, release) -> None:
        plugin = SharedPlugin(token, payload, release)
        self.client.register_plugin(plugin, name=plugin.name)
        self._plugins[token] = plugin.name

    def unshare(self, token: str) -> None:
        name = self._plugins.pop(token, None)
        if name is not None:
            self.client.unregister_worker_plugin(name)

    def as_completed(self, call, fn, items, ref, name):
        from distributed.scheduler import KilledWorker

        prefix = f"labkit-{name}-{uuid.uuid4().hex[:8]}"
        n = len(items)
        keys = [f"{prefix}-{i}" for i in range(n)]
        futures = self.client.map(call, [fn] * n, [ref] * n, items, key=keys, pure=False, retries=0)
        index = {f.key: i for i, f in enumerate(futures)}
        pending = set(futures)
        try:
            # results come with their completion (gathered in batches, not one round trip each)
            done = _dask_completed(futures, with_results=True, raise_errors=False)
            for f, result in done:
                pending.discard(f)
                if f.status == "error":
                    exc = f.exception()
                    if not isinstance(exc, KilledWorker):
                        raise exc
                    result = WorkerDied(_death_reason(exc))
                yield index[f.key], result
                f.release()
        finally:
            if pending:
                self.client.cancel(list(pending))

    def close(self) -> None:
        try:
            self.client.close()
        finally:
            if self.cluster is not None:
                self.cluster.close()
