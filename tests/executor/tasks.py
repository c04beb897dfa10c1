"""Tasks for the executor's tests (a module the workers import), with a test-only hook: a task
can kill the worker process that runs it, always or only the first time."""

from __future__ import annotations

import os
import signal
from pathlib import Path

#: Loads of the shared value in this process (the pool's workers read it once each).
LOADS = []


def kill_this_worker() -> None:
    """End this process as a segfault would: no Python code runs after it."""
    os.kill(os.getpid(), signal.SIGKILL)


def maybe_kill(item: dict) -> None:
    """The hook: ``item["kill"]`` is ``"always"``, ``"once"`` (a marker file in
    ``item["marks"]`` says it happened), or absent."""
    how = item.get("kill")
    if how == "always":
        kill_this_worker()
    if how == "once":
        mark = Path(item["marks"]) / f"killed-{item['x']}"
        if not mark.exists():
            mark.touch()
            kill_this_worker()


def add_offset(value: dict, item: dict) -> tuple[int, int]:
    """``value["offset"] + x`` and the process that computed it."""
    maybe_kill(item)
    return value["offset"] + item["x"], os.getpid()


def square(x: int) -> int:
    return x * x


def note_release(token: str) -> None:
    """A shared value's ``release``: leaves a file named after the token."""
    Path(os.environ["LABKIT_TEST_RELEASED"], token).touch()


def write_pid_and_sleep(item: dict) -> int:
    """Note this worker's pid in ``item["pids"]``, then take far longer than any test."""
    import time

    (Path(item["pids"]) / f"{os.getpid()}").touch()
    time.sleep(item.get("sleep", 120.0))
    return os.getpid()
