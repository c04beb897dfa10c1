"""The live meshcat viewer: one per kernel, reused, its server on 127.0.0.1, ended at exit.

meshcat-python 0.3.2 has three quirks, wrapped here once:

- ``Visualizer.close()`` is broken; :func:`shutdown_viewer` kills the server process and waits
  for it (also registered with :mod:`atexit`, and the server quits by itself if its parent dies).
- its web server listens on every interface; ours listens on 127.0.0.1 only
  (:mod:`labkit.viz._meshcat_server`).
- ``get_image()`` and ``wait()`` block until a browser connects, and every command blocks if the
  server has died; our window gives up after :data:`REPLY_TIMEOUT_MS` with an error instead.

The live window also keeps a copy of the scene tree in this process, so
:func:`labkit.viz.export_html` writes the same self-contained page from a live viewer as from a
static scene.

Examples
--------
Nothing here starts a server unless asked (tests call :func:`viewer` once and check the process
is gone after :func:`shutdown_viewer`):

>>> viewer_running()
False
"""

from __future__ import annotations

import atexit
import os
import select
import subprocess
import sys
import tempfile
import time

import zmq

from labkit.viz.static import StaticWindow

__all__ = [
    "viewer",
    "shutdown_viewer",
    "viewer_running",
    "start_server",
    "LiveWindow",
    "REPLY_TIMEOUT_MS",
    "SERVER_START_TIMEOUT_S",
]

#: How long (ms) to wait for the server to answer one command before reporting it dead.
REPLY_TIMEOUT_MS = 10_000
#: How long (s) to wait for a killed server to be reaped.
KILL_WAIT_S = 10.0
#: How long (s) a starting server may take to print its two URLs.
SERVER_START_TIMEOUT_S = 30.0
#: The server's command line after the Python executable (``--parent-pid`` follows).
SERVER_ARGS = ("-u", "-m", "labkit.viz._meshcat_server")

_VIEWER = None


def start_server(timeout_s: float | None = None) -> tuple[subprocess.Popen, str, str]:
    """Start a meshcat server bound to 127.0.0.1; returns ``(process, zmq_url, web_url)``.

    The caller owns the process: end it with ``proc.kill(); proc.wait()`` (or use :func:`viewer`,
    which does so at exit). A server that has not printed both URLs within ``timeout_s``
    (default :data:`SERVER_START_TIMEOUT_S`), or that exits or closes its output first, is
    killed and reported with a RuntimeError.
    """
    timeout_s = SERVER_START_TIMEOUT_S if timeout_s is None else float(timeout_s)
    err = tempfile.TemporaryFile()
    proc = subprocess.Popen(
        [sys.executable, *SERVER_ARGS, "--parent-pid", str(os.getpid())],
        stdout=subprocess.PIPE,
        stderr=err,
        stdin=subprocess.DEVNULL,
        start_new_session=True,  # a Ctrl-C / interrupted cell in the kernel does not kill it
    )
    proc._labkit_stderr = err

    def fail(why: str):
        if proc.poll() is None:
            proc.kill()
        proc.wait(timeout=KILL_WAIT_S)
        err.seek(0)
        msg = err.read().decode("utf-8", "replace").strip()
        _reap(proc)
        raise RuntimeError(
            f"the meshcat server {why}{': ' + msg[-800:] if msg else ''}; draw into "
            "labkit.viz.static_visualizer() (or set LABKIT_VIEWER=static) to work without it"
        )

    urls, buf = {}, b""
    fd = proc.stdout.fileno()
    deadline = time.monotonic() + timeout_s
    while len(urls) < 2:
        left = deadline - time.monotonic()
        if left <= 0:
            fail(f"did not report its URLs within {timeout_s:g} s")
        if not select.select([fd], [], [], left)[0]:
            continue
        chunk = os.read(fd, 4096)
        if not chunk:  # end of its output: it exited, or closed stdout and will never report
            try:
                proc.wait(timeout=min(1.0, max(deadline - time.monotonic(), 0.0)))
            except subprocess.TimeoutExpired:
                fail("closed its output before reporting its URLs")
            fail(f"exited at start (code {proc.returncode})")
        buf += chunk
        *lines, buf = buf.split(b"\n")
        for line in lines:
            key, sep, value = line.decode("utf-8", "replace").strip().partition("=")
            if sep and key in ("zmq_url", "web_url"):
                urls[key] = value
    return proc, urls["zmq_url"], urls["web_url"]


def _reap(proc: subprocess.Popen) -> None:
    """Kill ``proc`` (if alive), wait for it, close its pipes."""
    if proc.poll() is None:
        proc.kill()
    try:
        proc.wait(timeout=KILL_WAIT_S)
    finally:
        if proc.stdout is not None:
            proc.stdout.close()
        err = getattr(proc, "_labkit_stderr", None)
        if err is not None:
            err.close()


class LiveWindow:
    """meshcat's ``ViewerWindow`` for a server we started, mirroring the scene tree locally."""

    def __init__(self, proc: subprocess.Popen, zmq_url: str, web_url: str):
        self.server_proc, self.zmq_url, self.web_url = proc, zmq_url, web_url
        self._mirror = StaticWindow()
        self._ctx = zmq.Context.instance()
        self.zmq_socket = None
        self.connect_zmq()

    @property
    def tree(self):
        return self._mirror.tree

    def connect_zmq(self) -> None:
        if self.zmq_socket is not None:
            self.zmq_socket.close(linger=0)
        s = self._ctx.socket(zmq.REQ)
        s.setsockopt(zmq.LINGER, 0)
        s.setsockopt(zmq.RCVTIMEO, REPLY_TIMEOUT_MS)
        s.setsockopt(zmq.SNDTIMEO, REPLY_TIMEOUT_MS)
        s.connect(self.zmq_url)
        self.zmq_socket = s

    def _request(self, frames: list[bytes]) -> bytes:
        if self.server_proc.poll() is not None:
            raise RuntimeError(
                "the meshcat server has ended; call labkit.viz.viewer() for a new one"
            )
        try:
            self.zmq_socket.send_multipart(frames)
            return self.zmq_socket.recv()
        except zmq.Again:
            self.connect_zmq()  # a REQ socket without its reply is stuck: start afresh
            raise RuntimeError(
                f"the meshcat server did not answer within {REPLY_TIMEOUT_MS / 1000:g} s"
            ) from None

    def send(self, command) -> None:
        import umsgpack

        data = command.lower()
        self._request([data["type"].encode(), data["path"].encode(), umsgpack.packb(data)])
        self._mirror.send(command)

    def get_scene(self) -> str:
        return self._mirror.get_scene()

    def open(self):
        import webbrowser

        webbrowser.open(self.web_url, new=2)
        return self

    def wait(self):
        """Block until a browser shows the scene (never in tests: nothing would connect)."""
        self.zmq_socket.setsockopt(zmq.RCVTIMEO, -1)
        try:
            return self._request([b"wait"]).decode()
        finally:
            self.zmq_socket.setsockopt(zmq.RCVTIMEO, REPLY_TIMEOUT_MS)

    def get_image(self):
        raise NotImplementedError(
            "capturing an image needs a connected browser; export the scene with "
            "labkit.viz.export_html and screenshot it instead"
        )

    def close(self) -> None:
        if self.zmq_socket is not None:
            self.zmq_socket.close(linger=0)
            self.zmq_socket = None
        _reap(self.server_proc)


def viewer():
    """The kernel's one live meshcat :class:`~meshcat.Visualizer` (started on first use, then
    reused).

    Its server listens on 127.0.0.1 only, so a browser on this machine can open ``viewer().url()``;
    where the browser cannot reach the kernel (a remote JupyterHub, CI), draw into
    :func:`labkit.viz.static_visualizer` and show or export the page instead. The server ends at
    exit, or with :func:`shutdown_viewer`.
    """
    global _VIEWER
    if _VIEWER is not None and _VIEWER.window.server_proc.poll() is None:
        return _VIEWER
    if _VIEWER is not None:
        shutdown_viewer()
    from labkit.viz._meshcat import meshcat

    proc, zmq_url, web_url = start_server()
    try:
        _VIEWER = meshcat.Visualizer(window=LiveWindow(proc, zmq_url, web_url))
    except BaseException:
        _reap(proc)
        raise
    return _VIEWER


def viewer_running() -> bool:
    """Whether this kernel's live viewer has a running server."""
    return _VIEWER is not None and _VIEWER.window.server_proc.poll() is None


def shutdown_viewer() -> None:
    """End the live viewer's server (meshcat's ``close()`` is broken) and wait for it;
    idempotent.
    """
    global _VIEWER
    vis, _VIEWER = _VIEWER, None
    if vis is not None:
        vis.window.close()


atexit.register(shutdown_viewer)
