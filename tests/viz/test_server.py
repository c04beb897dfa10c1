"""The shared live viewer: reused, bound to 127.0.0.1, and gone after shutdown (no browser
needed).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from labkit.viz import export_html, scene_paths, show_arm, shutdown_viewer, viewer, viewer_running
from labkit.viz._meshcat import g
from tests.viz.conftest import alive, server_children
from tests.viz.test_static import commands_in


def _listening(port: int) -> list[str]:
    """Local addresses (hex ip) listening on TCP ``port``, from /proc/net/tcp and tcp6."""
    out = []
    for name in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = open(name).read().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            local, state = line.split()[1], line.split()[3]
            ip, p = local.split(":")
            if int(p, 16) == port and state == "0A":  # LISTEN
                out.append(ip)
    return out


def test_shared_viewer_is_reused_local_and_ends_at_shutdown(tmp_path):
    vis = viewer()
    try:
        assert viewer() is vis and viewer_running()
        proc = vis.window.server_proc
        assert alive(proc.pid) and proc.pid in server_children()
        assert vis.url().startswith("http://127.0.0.1:") and vis.window.zmq_url.startswith(
            "tcp://127.0.0.1:"
        )
        for url in (vis.url(), vis.window.zmq_url):
            port = int(url.rstrip("/").split(":")[-1].split("/")[0])
            assert _listening(port) == ["0100007F"], f"{url} must listen on 127.0.0.1 only"
        show_arm(vis, np.zeros(6))  # commands go through the live server and its local mirror
        assert "/meshcat/arm/frame3/link3_0" in scene_paths(vis)
        cmds = commands_in(export_html(vis, tmp_path / "live.html").read_text())
        assert "/meshcat/arm/frame7/palm" in {c["path"] for c in cmds}
    finally:
        shutdown_viewer()
    assert proc.returncode is not None and not alive(proc.pid)
    assert not viewer_running() and server_children() == []
    shutdown_viewer()  # idempotent


def test_a_dead_server_is_reported_not_waited_for():
    vis = viewer()
    proc = vis.window.server_proc
    proc.kill()
    proc.wait()
    try:
        with pytest.raises(RuntimeError, match="has ended"):
            vis["box"].set_object(g.Box([0.1, 0.1, 0.1]))
        with pytest.raises(NotImplementedError, match="browser"):
            vis.get_image()
    finally:
        shutdown_viewer()
    assert server_children() == []


@pytest.mark.slow
def test_server_ends_when_its_kernel_dies_without_atexit():
    code = textwrap.dedent("""
        import os
        from labkit.viz import viewer
        print(viewer().window.server_proc.pid, flush=True)
        os._exit(0)  # no atexit: as if the kernel were killed
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    pid = int(out.stdout.split()[-1])
    deadline = time.monotonic() + 20
    while alive(pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    survived = alive(pid)
    if survived:  # do not leave it behind either way
        os.kill(pid, signal.SIGKILL)
    assert not survived, "the meshcat server outlived the process that started it"


def _children_running(marker: str) -> list[int]:
    """Pids of our live child processes whose command line contains ``marker``."""
    from pathlib import Path

    out = []
    for d in Path("/proc").iterdir():
        try:
            stat = (d / "stat").read_text()
            cmd = (d / "cmdline").read_bytes().replace(b"\0", b" ").decode("utf-8", "replace")
        except (OSError, ValueError):
            continue
        fields = stat[stat.rfind(")") + 2 :].split()
        if fields[0] != "Z" and int(fields[1]) == os.getpid() and marker in cmd:
            out.append(int(d.name))
    return out


@pytest.mark.parametrize(
    "script, match",
    [
        ("import time; time.sleep(120)  # silent-server", r"did not report its URLs within 1 s"),
        (
            "import os, time; os.close(1); time.sleep(120)  # mute-server",
            "closed its output before reporting",
        ),
        (
            "import sys; print('zmq_url=tcp://127.0.0.1:1', flush=True); "
            "sys.exit('no port free')  # dying-server",
            r"exited at start \(code 1\): no port free",
        ),
    ],
    ids=["silent", "closes stdout", "exits"],
)
def test_a_server_that_does_not_start_is_reported_and_ended(monkeypatch, script, match):
    from labkit.viz import server

    monkeypatch.setattr(server, "SERVER_ARGS", ("-c", script))
    t0 = time.monotonic()
    with pytest.raises(RuntimeError, match=match) as info:
        server.start_server(timeout_s=1.0)
    assert time.monotonic() - t0 < 10.0
    assert "static_visualizer" in str(info.value)
    assert _children_running(script.rsplit("# ", 1)[1]) == []
