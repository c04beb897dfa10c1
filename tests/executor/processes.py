"""A Dask scheduler and workers as separate processes on 127.0.0.1, for the tests.

``dask scheduler`` listens on a free port (``--port 0``) with no dashboard and writes its
address to a scheduler file; each ``dask worker`` (single-threaded, under its nanny, which
restarts it if it dies) is its own process group, so tear-down kills each whole group: nanny,
worker and anything the worker started.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from labkit.executor._dask import QUIET_CONFIG, SCHEDULER_CONFIG, config_env

#: Seconds to wait for the scheduler's file and for the workers to join.
START_TIMEOUT_S = 60.0
#: Seconds a process group gets to stop after SIGTERM before it is killed.
STOP_GRACE_S = 5.0
_ROOT = Path(__file__).resolve().parents[2]


def _env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(_ROOT), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    env.update(config_env({**SCHEDULER_CONFIG, **QUIET_CONFIG}))  # the README's settings
    return env


def _start(args: list[str], log: Path) -> subprocess.Popen:
    fh = open(log, "wb")
    try:
        return subprocess.Popen(
            [sys.executable, "-m", "dask", *args],
            stdout=fh,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            env=_env(),
            cwd=_ROOT,
            start_new_session=True,  # its own process group: killpg reaches its children
        )
    finally:
        fh.close()


def _stop(proc: subprocess.Popen) -> None:
    for sig in (signal.SIGTERM, signal.SIGKILL):
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, sig)
        try:
            proc.wait(STOP_GRACE_S)
            break
        except subprocess.TimeoutExpired:
            continue
    with contextlib.suppress(ProcessLookupError):  # a worker its nanny restarted, left behind
        os.killpg(proc.pid, signal.SIGKILL)


@contextlib.contextmanager
def dask_processes(tmp: Path, workers: int = 2):
    """Yield the address of a scheduler with ``workers`` workers joined; stop them all after."""
    tmp = Path(tmp)
    sched_file = tmp / "scheduler.json"
    procs = []
    try:
        procs.append(
            _start(
                [
                    "scheduler",
                    "--host",
                    "127.0.0.1",
                    "--port",
                    "0",
                    "--no-dashboard",
                    "--scheduler-file",
                    str(sched_file),
                ],
                tmp / "scheduler.log",
            )
        )
        deadline = time.monotonic() + START_TIMEOUT_S
        while not sched_file.exists():
            if procs[0].poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(
                    f"dask scheduler did not start: {(tmp / 'scheduler.log').read_text()}"
                )
            time.sleep(0.1)
        address = json.loads(sched_file.read_text())["address"]
        for k in range(workers):
            procs.append(
                _start(
                    [
                        "worker",
                        address,
                        "--nthreads",
                        "1",
                        "--no-dashboard",
                        "--host",
                        "127.0.0.1",
                        "--name",
                        f"w{k}",
                    ],
                    tmp / f"worker{k}.log",
                )
            )
        from distributed import Client

        with Client(address, timeout=START_TIMEOUT_S) as client:
            client.wait_for_workers(workers, timeout=START_TIMEOUT_S)
        yield address
    finally:
        for p in reversed(procs):
            _stop(p)
