"""A notebook's 3D views in JupyterLab, seen by a browser that reaches only the Jupyter server.

The set-up a class meets on a JupyterHub, a remote ``jupyter lab``, an SSH tunnel to one port or a
Binder: the student's browser reaches the Jupyter server and nothing else, in particular not the
kernel's machine's 127.0.0.1, where a live meshcat server would listen. Here:

- JupyterLab listens on a Unix socket only (``--sock``), with a token;
- Chromium runs in its own network namespace (``unshare -n``: a loopback interface and nothing
  else), where tests/viz/_netns_browser.py forwards 127.0.0.1:PORT, and only it, to that socket;
  the test checks that a page served on this machine's 127.0.0.1 is out of the browser's reach;
- the test drives Chromium over its DevTools pipe (``--remote-debugging-pipe``: no port to open),
  runs a notebook with two different views, and checks in screenshots that both rendered (WebGL
  drew them: not blank, the arm's orange where the arm is) and that they differ; then it saves
  the notebook, shuts every kernel down, closes it, opens it again from the server's file and
  checks again (JupyterLab starts a fresh kernel for it, which runs nothing: what shows is the
  saved output).

Chromium is Debian's package (``.ci/run`` installs it), ``unshare`` is util-linux's. Without them,
or where namespaces are not allowed, the test is skipped with the reason, except in CI (``CI``
set), where it fails.
"""

from __future__ import annotations

import base64
import io
import json
import os
import secrets
import select
import shutil
import signal
import socket
import subprocess
import sys
import time
from http.server import BaseHTTPRequestHandler, HTTPServer
from pathlib import Path
from threading import Thread

import nbformat
import numpy as np
import pytest

from labkit.viz.static import CHROMIUM_FLAGS, READY_ATTRIBUTE, chromium_path

pytestmark = pytest.mark.slow

#: The port the browser uses for the Jupyter server inside its namespace (every port is free
#: there: nothing else listens in it).
BROWSER_PORT = 8888
#: The browser's window (px): wide enough for JupyterLab's notebook and a 480 px view.
WINDOW = (1100, 900)
#: How long (s) a step may take: the server to start, the page to load, the cells to run.
STEP_TIMEOUT_S = 40.0
#: A view rendered: the spread of its pixels (0-255) above this (a blank canvas has none).
MIN_STD = 5.0
#: Two views differ: this share of their pixels differs by more than 40 (of 255) in some channel.
MIN_CHANGED = 0.05

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
NOTEBOOK = "two_views.ipynb"
#: JavaScript: the notebook's panel in JupyterLab's main area (or undefined).
PANEL = (
    "Array.from(window.jupyterapp.shell.widgets('main'))"
    f".find(w => w.context && w.context.path === '{NOTEBOOK}')"
)
CELLS = [
    "import numpy as np\nfrom labkit import viz\nfrom labkit.kinematics import SEED_ARM as arm",
    # view 1: the arm, seen close
    "vis = viz.scene()\n"
    "viz.show_arm(vis, [0.0, 0.6, 1.6, 0.0, 0.9, 0.0])\n"
    "viz.set_view(vis, (0.75, -0.7, 0.3), (0.2, 0.0, 0.05))\n"
    "viz.display(vis)",
    # view 2, drawn afterwards into another scene: the 8 IK branches of a pose, labelled
    "vis = viz.scene()\n"
    "viz.show_ik_branches(vis, arm.fk([0.3, 0.7, 1.2, 0.4, 0.8, 0.2]), frame=True)\n"
    "viz.display(vis)",
]


def _need(what: str, found) -> None:
    if found:
        return
    msg = f"the JupyterLab browser test needs {what}"
    if os.environ.get("CI"):
        pytest.fail(msg + "; CI must run it (.ci/run installs chromium)")
    pytest.skip(msg)


def _orange(img: np.ndarray) -> np.ndarray:
    """Pixels of the arm's orange links (0xED731F, shaded)."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return (r > 120) & (r - b > 90) & (g > 0.25 * r) & (g < 0.8 * r)


class DevTools:
    """Chromium's DevTools protocol over ``--remote-debugging-pipe``: JSON messages ended by NUL."""

    def __init__(self, w: int, r: int):
        self.w, self.r, self.buf, self.next_id = w, r, b"", 0

    def call(self, method: str, session: str | None = None, timeout: float = 30.0, **params):
        self.next_id += 1
        msg = {"id": self.next_id, "method": method, "params": params}
        if session:
            msg["sessionId"] = session
        os.write(self.w, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + timeout
        while True:
            while b"\0" not in self.buf:
                left = deadline - time.monotonic()
                if left <= 0 or not select.select([self.r], [], [], left)[0]:
                    raise TimeoutError(f"Chromium did not answer {method} within {timeout:g} s")
                chunk = os.read(self.r, 1 << 20)
                if not chunk:
                    raise RuntimeError(f"Chromium closed its DevTools pipe during {method}")
                self.buf += chunk
            raw, self.buf = self.buf.split(b"\0", 1)
            reply = json.loads(raw)
            if reply.get("id") == self.next_id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply["result"]


class Page:
    """One browser tab: evaluate JavaScript, wait for a condition, take screenshots."""

    def __init__(self, cdp: DevTools, session: str):
        self.cdp, self.session = cdp, session

    def js(self, expression: str, timeout: float = 30.0):
        res = self.cdp.call(
            "Runtime.evaluate",
            self.session,
            timeout=timeout + 5,
            expression=expression,
            awaitPromise=True,
            returnByValue=True,
        )
        if "exceptionDetails" in res:
            raise RuntimeError(f"the page raised: {res['exceptionDetails']}")
        return res["result"].get("value")

    def wait_for(self, condition: str, what: str, timeout: float = STEP_TIMEOUT_S):
        """Wait until the JavaScript expression ``condition`` is truthy."""
        value = self.js(
            "(async () => { const t0 = Date.now();"
            f" while (Date.now() - t0 < {int(timeout * 1000)}) {{"
            f"   const v = (() => {{ try {{ return !!({condition}); }}"
            "   catch (e) { return false; } })();"
            "   if (v) return v; await new Promise(r => setTimeout(r, 200)); }"
            " return null; })()",
            timeout=timeout,
        )
        if not value:
            title = self.js("document.title + ' | ' + document.body.innerText.slice(0, 300)")
            pytest.fail(f"timed out after {timeout:g} s waiting for {what}; the page: {title!r}")

    def navigate(self, url: str) -> str:
        """Open ``url``; returns the error text of a failed load ('' when it loaded)."""
        return self.cdp.call("Page.navigate", self.session, url=url).get("errorText", "")

    def screenshot(self, rect) -> np.ndarray:
        from PIL import Image

        clip = {k: float(rect[k]) for k in ("x", "y", "width", "height")} | {"scale": 1.0}
        png = self.cdp.call("Page.captureScreenshot", self.session, format="png", clip=clip)
        with Image.open(io.BytesIO(base64.b64decode(png["data"]))) as im:
            return np.asarray(im.convert("RGB")).astype(np.int16)

    def views(self, n: int) -> list[np.ndarray]:
        """Screenshots of the notebook's ``n`` 3D views, once each reports its scene ready."""
        frames = "document.querySelectorAll('.jp-OutputArea-output .labkit-scene iframe')"
        self.wait_for(f"{frames}.length === {n}", f"{n} views in the notebook")
        ready = (
            f"Array.from({frames}).every(f => f.contentDocument && f.contentDocument.body && "
            f"f.contentDocument.body.getAttribute('{READY_ATTRIBUTE}') === 'ready')"
        )
        self.wait_for(ready, "every view to report its scene ready")
        out = []
        for k in range(n):
            rect = self.js(
                f"(async () => {{ const f = {frames}[{k}]; f.scrollIntoView({{block: 'center'}});"
                " for (let i = 0; i < 10; i++) await new Promise(r => requestAnimationFrame(r));"
                " const b = f.getBoundingClientRect();"
                " return {x: b.x, y: b.y, width: b.width, height: b.height}; })()"
            )
            assert rect["width"] > 100 and rect["height"] > 100, f"view {k} is {rect}"
            out.append(self.screenshot(rect))
        return out


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _decoy():
    """A web page on this machine's 127.0.0.1 (where a live meshcat server would be)."""

    class Handler(BaseHTTPRequestHandler):
        def do_GET(self):
            self.send_response(200)
            self.end_headers()
            self.wfile.write(b"decoy")

        def log_message(self, *args):
            pass

    server = HTTPServer(("127.0.0.1", _free_port()), Handler)
    Thread(target=server.serve_forever, daemon=True).start()
    return server


def _end(proc: subprocess.Popen, sig=signal.SIGTERM, wait_s: float = 20.0) -> None:
    """End ``proc``'s process group: ``sig``, then SIGKILL if it lingers; reap it."""
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, sig)
            proc.wait(timeout=wait_s)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            pass
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
    proc.wait(timeout=wait_s)


def _processes_mentioning(text: str) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit() and int(d.name) != os.getpid():
            try:
                cmd = (d / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
                state = (d / "stat").read_text().rsplit(")", 1)[1].split()[0]
            except OSError:
                continue
            if text in cmd and state != "Z":
                out.append(int(d.name))
    return out


def _start_jupyter(tmp: Path, sock: Path, token: str) -> subprocess.Popen:
    env = {k: v for k, v in os.environ.items() if k not in ("LABKIT_VIEWER", "JUPYTER_TOKEN")}
    env.update(
        JUPYTER_CONFIG_DIR=str(tmp / "config"),
        JUPYTER_DATA_DIR=str(tmp / "data"),
        JUPYTER_RUNTIME_DIR=str(tmp / "runtime"),
        IPYTHONDIR=str(tmp / "ipython"),
        PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")])),
    )
    cmd = [
        sys.executable,
        "-m",
        "jupyterlab",
        "--allow-root",
        "--no-browser",
        f"--sock={sock}",
        f"--IdentityProvider.token={token}",
        f"--ServerApp.root_dir={tmp / 'work'}",
        "--LabApp.expose_app_in_browser=True",
        "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate",
    ]
    return subprocess.Popen(
        cmd,
        env=env,
        cwd=tmp / "work",
        stdin=subprocess.DEVNULL,
        stdout=(tmp / "jupyter.log").open("wb"),
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )


def _wait_for_socket(sock: Path, server: subprocess.Popen, log: Path) -> None:
    deadline = time.monotonic() + STEP_TIMEOUT_S
    while time.monotonic() < deadline:
        if server.poll() is not None:
            pytest.fail(f"jupyter lab exited ({server.returncode}): {log.read_text()[-2000:]}")
        if sock.exists():
            with socket.socket(socket.AF_UNIX) as s:
                try:
                    s.connect(str(sock))
                    s.sendall(b"GET /api HTTP/1.0\r\n\r\n")
                    if s.recv(12).startswith(b"HTTP/1."):
                        return
                except OSError:
                    pass
        time.sleep(0.2)
    pytest.fail(f"jupyter lab did not serve within {STEP_TIMEOUT_S:g} s: {log.read_text()[-2000:]}")


def _start_browser(tmp: Path, sock: Path, exe: str):
    to_chrome_r, to_chrome_w = os.pipe()
    from_chrome_r, from_chrome_w = os.pipe()
    cmd = [
        shutil.which("unshare"),
        "-n",
        sys.executable,
        str(HERE / "_netns_browser.py"),
        "--unix",
        str(sock),
        "--port",
        str(BROWSER_PORT),
        "--fds",
        str(to_chrome_r),
        str(from_chrome_w),
        "--",
        exe,
        *CHROMIUM_FLAGS,
        "--remote-debugging-pipe",
        f"--user-data-dir={tmp / 'chromium'}",
        f"--window-size={WINDOW[0]},{WINDOW[1]}",
        "about:blank",
    ]
    proc = subprocess.Popen(
        cmd,
        pass_fds=(to_chrome_r, from_chrome_w),
        stdin=subprocess.DEVNULL,
        stdout=(tmp / "chromium.log").open("wb"),
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    os.close(to_chrome_r)
    os.close(from_chrome_w)
    return proc, DevTools(to_chrome_w, from_chrome_r), (to_chrome_w, from_chrome_r)


def _unshare_works() -> bool:
    exe = shutil.which("unshare")
    if exe is None:
        return False
    res = subprocess.run([exe, "-n", "true"], capture_output=True, timeout=30)
    return res.returncode == 0


def test_two_views_render_and_differ_for_a_browser_that_reaches_only_jupyter(tmp_path):
    exe = chromium_path()
    _need("Debian's chromium (apt-get install chromium)", exe)
    _need("unshare -n (util-linux, and permission for a network namespace)", _unshare_works())
    (tmp_path / "work").mkdir()
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(c) for c in CELLS])
    nb.metadata["kernelspec"] = {
        "name": "python3",
        "display_name": "Python 3",
        "language": "python",
    }
    nbformat.write(nb, tmp_path / "work" / NOTEBOOK)
    sock, token = tmp_path / "jupyter.sock", secrets.token_hex(16)
    decoy = _decoy()
    server = _start_jupyter(tmp_path, sock, token)
    browser, fds = None, ()
    try:
        _wait_for_socket(sock, server, tmp_path / "jupyter.log")
        browser, cdp, fds = _start_browser(tmp_path, sock, exe)
        targets = cdp.call("Target.getTargets")["targetInfos"]
        (target,) = [t for t in targets if t["type"] == "page"][:1]
        session = cdp.call("Target.attachToTarget", targetId=target["targetId"], flatten=True)
        page = Page(cdp, session["sessionId"])
        page.cdp.call("Page.enable", page.session)

        # confined: this machine's 127.0.0.1 is out of reach, the Jupyter server is not
        err = page.navigate(f"http://127.0.0.1:{decoy.server_port}/")
        assert err, "the browser reached a page on the host's 127.0.0.1: it is not confined"
        base = f"http://127.0.0.1:{BROWSER_PORT}"
        assert not page.navigate(f"{base}/lab/tree/{NOTEBOOK}?token={token}")

        # the notebook runs; both views render and differ
        _open_notebook(page)
        page.wait_for(
            f"{PANEL}.sessionContext.session.kernel.connectionStatus === 'connected'",
            "the notebook's kernel",
        )
        page.js("window.jupyterapp.commands.execute('notebook:run-all-cells').then(() => true)")
        live = page.views(2)
        _check_views(live, "with its kernel")

        # saved, every kernel shut down, opened afresh: the views are still there
        page.js("window.jupyterapp.commands.execute('docmanager:save').then(() => true)")
        page.wait_for(f"!{PANEL}.context.model.dirty", "the notebook saved")
        page.js("window.jupyterapp.serviceManager.sessions.shutdownAll().then(() => true)")
        page.wait_for(
            "window.jupyterapp.serviceManager.kernels.running().next().done === true",
            "every kernel to shut down",
        )
        saved = nbformat.read(tmp_path / "work" / NOTEBOOK, as_version=4)
        sizes = [
            len(o["data"]["text/html"])
            for c in saved.cells
            for o in c.get("outputs", [])
            if "text/html" in o.get("data", {})
        ]
        assert len(sizes) == 2, f"the saved notebook holds {len(sizes)} views"
        page.js(f"{PANEL}.dispose()")  # closed: its outputs are gone from the page
        page.wait_for(f"!{PANEL} && !document.querySelector('.labkit-scene')", "it closed")
        reopen = f"window.jupyterapp.commands.execute('docmanager:open', {{path: '{NOTEBOOK}'}})"
        page.js(reopen + ".then(() => true)")
        _open_notebook(page)  # from the file on the server
        reopened = page.views(2)
        _check_views(reopened, "reopened after its kernel was shut down")
        print(f"view sizes in the saved notebook: {[f'{s / 1e3:.0f} kB' for s in sizes]}")
    finally:
        for fd in fds:
            os.close(fd)  # Chromium quits when its DevTools pipe closes
        if browser is not None:
            _end(browser, wait_s=10.0)
        _end(server)  # SIGTERM: the server shuts its kernels down first
        decoy.shutdown()
        decoy.server_close()
        left = _processes_mentioning(str(tmp_path))  # its kernels name its runtime dir
        for pid in left:
            os.kill(pid, signal.SIGKILL)
    assert not left, f"processes of the test outlived it: {left}"


def _open_notebook(page: Page) -> None:
    """Wait for JupyterLab to show the notebook, and make it the current widget (a headless
    window has no focus: emulate it, so that commands act on the notebook)."""
    page.cdp.call("Emulation.setFocusEmulationEnabled", page.session, enabled=True)
    page.wait_for(f"window.jupyterapp && {PANEL} && {PANEL}.context.isReady", "the notebook")
    page.js(f"window.jupyterapp.shell.activateById({PANEL}.id)")
    page.wait_for(f"window.jupyterapp.shell.currentWidget === {PANEL}", "the notebook in front")


def _check_views(views: list[np.ndarray], when: str) -> None:
    arm, ik = views
    for k, img in enumerate(views):
        assert img.std() > MIN_STD, f"view {k + 1} is blank {when}: WebGL did not render"
    orange = _orange(arm).mean()
    assert orange > 0.01, f"the arm's orange links cover only {orange:.4f} of view 1 {when}"
    h = min(arm.shape[0], ik.shape[0])
    w = min(arm.shape[1], ik.shape[1])
    changed = (np.abs(arm[:h, :w] - ik[:h, :w]).max(axis=-1) > 40).mean()
    assert changed > MIN_CHANGED, f"the two views differ in only {changed:.3f} of pixels {when}"
