"""Fixtures of the viz tests, and the check that no meshcat server outlives the session."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

#: Words in the command line of a meshcat server process (ours, or meshcat's own).
SERVER_MARKERS = ("labkit.viz._meshcat_server", "meshcat.servers.zmqserver", "meshcat-server")


def _read(path: Path) -> str:
    try:
        return path.read_bytes().replace(b"\0", b" ").decode("utf-8", "replace")
    except OSError:  # the process ended while we looked
        return ""


def server_children(parent: int | None = None) -> list[int]:
    """Pids of live (not zombie) meshcat server processes whose parent is ``parent``
    (default: us).
    """
    parent = os.getpid() if parent is None else parent
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        stat = _read(d / "stat")
        if not stat:
            continue
        fields = stat[stat.rfind(")") + 2 :].split()  # after "pid (comm) ": state, ppid, ...
        if fields[0] == "Z" or int(fields[1]) != parent:
            continue
        if any(m in _read(d / "cmdline") for m in SERVER_MARKERS):
            out.append(int(d.name))
    return out


def alive(pid: int) -> bool:
    """Whether ``pid`` is a running (not zombie) process."""
    stat = _read(Path(f"/proc/{pid}/stat"))
    return bool(stat) and stat[stat.rfind(")") + 2 :].split()[0] != "Z"


@pytest.fixture(scope="session", autouse=True)
def no_server_outlives_the_session():
    yield
    from labkit.viz.server import shutdown_viewer

    shutdown_viewer()
    left = server_children()
    assert not left, f"meshcat server processes outlived the tests: {left}"


@pytest.fixture
def q_reach():
    """A reach forward over the pick area (the CLI's default)."""
    import numpy as np

    return np.array([0.0, 0.6, 1.6, 0.0, 0.9, 0.0])
