"""Self-contained HTML scenes: a meshcat :class:`~meshcat.Visualizer` that needs no server.

meshcat-python draws by sending commands (``set_object``, ``set_transform``, ``set_property``,
``set_animation``, ``delete``) to its ZMQ server, which keeps the scene tree and, asked for
``static_html()``, writes a page with three.js inline. :class:`StaticWindow` keeps that tree in
this process instead, so the same drawing code makes an HTML file under tests, in a report, or in
a notebook whose browser cannot reach the kernel, with no process to start or to leak.

The page applies the commands in order, synchronously (meshcat's own export wraps each in a
``fetch`` of a data URL, which can complete out of order), and fetches nothing: it works offline.
It carries the commands and meshcat's viewer (three.js included) gzipped, and unpacks them with
the browser's ``DecompressionStream``: about 290 kB for the viewer, whatever the scene.

Examples
--------
>>> from labkit.viz._meshcat import g
>>> vis = static_visualizer()
>>> vis["box"].set_object(g.Box([0.1, 0.1, 0.1]))
>>> html = vis.static_html()
>>> html.startswith("<!DOCTYPE html>"), "MeshCat.Viewer" in html, "<script src" in html
(True, True, False)
>>> scene_paths(vis)
['/meshcat/box']
"""

from __future__ import annotations

import base64
import gzip
import html as html_lib
import re
import struct
from pathlib import Path

import umsgpack

__all__ = [
    "StaticWindow",
    "static_visualizer",
    "html_from_tree",
    "commands_from_page",
    "export_html",
    "scene_paths",
    "html_cell",
    "UNTRUSTED_NOTE",
    "chromium_path",
    "screenshot_html",
    "CHROMIUM_FLAGS",
]


def _viewer_js() -> str:
    """The meshcat viewer bundle (three.js included), read once from the meshcat package."""
    global _VIEWER_JS
    if _VIEWER_JS is None:
        from labkit.viz._meshcat import meshcat

        VIEWER_ROOT = meshcat.servers.zmqserver.VIEWER_ROOT

        _VIEWER_JS = (Path(VIEWER_ROOT) / "main.min.js").read_text(encoding="utf-8")
    return _VIEWER_JS


def _viewer_js_gz64() -> str:
    """The viewer bundle gzipped and base64-encoded, once (about 290 kB instead of 850 kB): what
    every page carries and unpacks with the browser's own ``DecompressionStream``."""
    global _VIEWER_JS_GZ64
    if _VIEWER_JS_GZ64 is None:
        raw = _viewer_js().encode("utf-8")
        # mtime=0: the same bundle gives the same bytes, so a saved notebook does not change
        _VIEWER_JS_GZ64 = base64.b64encode(gzip.compress(raw, GZIP_LEVEL, mtime=0)).decode()
    return _VIEWER_JS_GZ64


_VIEWER_JS: str | None = None
_VIEWER_JS_GZ64: str | None = None
#: gzip level of the embedded viewer bundle (9: smallest; it is compressed once per process).
GZIP_LEVEL = 9
#: The attribute the page sets on ``<body>`` once every command is applied ("ready"), or to the
#: error's text when the page could not run: what a test (or a curious student) can look at.
READY_ATTRIBUTE = "data-labkit-scene"

_PAGE = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{title}</title>
<style>body {{ margin: 0; }} #meshcat-pane {{ width: 100vw; height: 100vh; \
overflow: hidden; }}</style>
</head>
<body>
<div id="meshcat-pane"></div>
<script>
(function () {{
  var sceneGz = "{scene_gz}";
  var viewerGz = "{viewer_gz}";
  function unzip(b64) {{
    var s = atob(b64), b = new Uint8Array(s.length);
    for (var i = 0; i < s.length; i++) b[i] = s.charCodeAt(i);
    return new Response(new Blob([b]).stream().pipeThrough(new DecompressionStream("gzip")));
  }}
  function fail(why) {{
    document.body.setAttribute("{ready}", "error: " + why);
    document.getElementById("meshcat-pane").textContent =
      "labkit: this 3D view cannot be shown here (" + why + ")";
  }}
  function show(scene) {{
    var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
    window.viewer = viewer;
    var at = new DataView(scene.buffer);
    for (var k = 0; k < scene.length; ) {{  // each command: its length (4 bytes), its msgpack
      var n = at.getUint32(k);
      viewer.handle_command_bytearray(scene.slice(k + 4, k + 4 + n));
      k += 4 + n;
    }}
    document.body.setAttribute("{ready}", "ready");
  }}
  if (typeof DecompressionStream === "undefined") {{
    fail("the browser has no DecompressionStream; use a current Chromium, Firefox or Safari");
    return;
  }}
  Promise.all([unzip(viewerGz).text(), unzip(sceneGz).arrayBuffer()]).then(function (got) {{
    var script = document.createElement("script");
    script.textContent = got[0];  // the meshcat viewer and three.js, defining MeshCat
    document.head.appendChild(script);
    show(new Uint8Array(got[1]));
  }}).catch(function (e) {{ fail(String(e)); }});
}})();
</script>
</body>
</html>
"""


def _walk(tree):
    yield tree
    for child in tree.values():
        yield from _walk(child)


def _blobs(tree):
    """The packed commands that rebuild ``tree``, in meshcat's order (object, properties, transform,
    animation per node, parents before children)."""
    for node in _walk(tree):
        if node.object is not None:
            yield node.object
        yield from node.properties
        if node.transform is not None:
            yield node.transform
        if node.animation is not None:
            yield node.animation


def html_from_tree(tree, title: str = "labkit scene") -> str:
    """A self-contained HTML page (three.js inline, no network) that rebuilds a meshcat scene
    tree.
    """
    title = html_lib.escape(title)
    return _PAGE.format(
        title=title, viewer_gz=_viewer_js_gz64(), scene_gz=scene_gz64(tree), ready=READY_ATTRIBUTE
    )


def scene_gz64(tree) -> str:
    """The commands that rebuild ``tree`` (:func:`_blobs`), each as its length (4 bytes, big
    endian) and its msgpack bytes, gzipped and base64-encoded: the scene a page carries."""
    raw = b"".join(struct.pack(">I", len(b)) + b for b in _blobs(tree))
    return base64.b64encode(gzip.compress(raw, GZIP_LEVEL, mtime=0)).decode("ascii")


def commands_from_page(page: str) -> list[bytes]:
    """The packed commands a page from :func:`html_from_tree` applies, in order (for tests and
    for reading a saved view back)."""
    m = re.search(r'var sceneGz = "([A-Za-z0-9+/=]*)";', page)
    if m is None:
        raise ValueError("not a labkit scene page: it has no sceneGz")
    raw, out, k = gzip.decompress(base64.b64decode(m.group(1))), [], 0
    while k < len(raw):
        (n,) = struct.unpack_from(">I", raw, k)
        out.append(raw[k + 4 : k + 4 + n])
        k += 4 + n
    return out


class StaticWindow:
    """Stands in for meshcat's ``ViewerWindow``: keeps the scene tree here, with no server.

    It updates the tree exactly as meshcat's server does (``meshcat.servers.zmqserver``), so
    :meth:`get_scene` gives what the server's ``static_html()`` would.
    """

    server_proc = None
    web_url = None

    def __init__(self):
        from labkit.viz._meshcat import meshcat

        SceneTree = meshcat.servers.tree.SceneTree
        self._new_tree = SceneTree
        self.tree = SceneTree()

    def send(self, command) -> None:
        from labkit.viz._meshcat import meshcat

        find_node = meshcat.servers.tree.find_node
        data = command.lower()
        cmd = data["type"]
        path = [p for p in data["path"].split("/") if p]
        blob = umsgpack.packb(data)
        if cmd == "set_object":
            node = find_node(self.tree, path)
            node.object, node.properties = blob, []
        elif cmd == "set_transform":
            find_node(self.tree, path).transform = blob
        elif cmd == "set_property":
            find_node(self.tree, path).properties.append(blob)
        elif cmd == "set_animation":
            find_node(self.tree, path).animation = blob
        elif cmd == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                self.tree = self._new_tree()
        else:  # pragma: no cover - meshcat-python has no other commands
            raise NotImplementedError(f"a static scene cannot {cmd!r}")

    def get_scene(self) -> str:
        return html_from_tree(self.tree)

    def wait(self):
        raise RuntimeError(
            "a static scene has no browser to wait for; export it with labkit.viz.export_html"
        )

    get_image = wait

    def open(self):
        raise RuntimeError(
            "a static scene has no server to open; export it with labkit.viz.export_html"
        )


def static_visualizer():
    """A meshcat :class:`~meshcat.Visualizer` drawing into a :class:`StaticWindow` (no server)."""
    from labkit.viz._meshcat import meshcat

    return meshcat.Visualizer(window=StaticWindow())


def scene_paths(vis) -> list[str]:
    """Paths of the objects in ``vis``'s scene (live or static), sorted: what a test can check.

    Only scenes whose tree is kept in this process know their paths (all labkit viewers do).
    """
    tree = getattr(vis.window, "tree", None)
    if tree is None:
        raise TypeError(
            "this Visualizer keeps no scene tree here; make it with labkit.viz.viewer() "
            "or labkit.viz.static_visualizer()"
        )
    out = []

    def rec(node, prefix):
        for name, child in node.items():
            p = f"{prefix}/{name}"
            if child.object is not None:
                out.append(p)
            rec(child, p)

    rec(tree, "")
    return sorted(out)


def export_html(vis, path, title: str = "labkit scene") -> Path:
    """Write ``vis``'s scene as a self-contained HTML file (opens offline in any browser).

    Parameters
    ----------
    vis : meshcat.Visualizer
        A labkit viewer (:func:`labkit.viz.viewer`) or static scene (:func:`static_visualizer`);
        any other meshcat Visualizer is exported through its server's ``static_html()``.
    path : str or Path
        Where to write; parent folders are created.

    Returns
    -------
    Path
    """
    path = Path(path)
    tree = getattr(vis.window, "tree", None)
    text = html_from_tree(tree, title) if tree is not None else vis.static_html()
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path


#: What a view's output says where its scene cannot be shown: JupyterLab strips the iframe from
#: the outputs of a notebook it does not trust (one executed elsewhere, or downloaded).
UNTRUSTED_NOTE = (
    "labkit 3D view: this notebook is not trusted, so JupyterLab hides its views. Run the cell "
    "again, or trust the notebook (command palette: Trust Notebook; or jupyter trust FILE)."
)


def html_cell(vis, height: int = 480):
    """The scene as an IPython ``HTML`` object: an iframe whose page is the self-contained scene.

    The page (:func:`html_from_tree`) sits in the iframe's ``srcdoc``: the output holds the whole
    scene as it is now, so each view keeps its own scene, and a saved notebook shows it with no
    kernel and no network. Behind the iframe lies :data:`UNTRUSTED_NOTE`, which is all that is
    left of the output where JupyterLab does not trust the notebook.

    >>> from labkit.viz._meshcat import g
    >>> vis = static_visualizer()
    >>> vis["box"].set_object(g.Box([0.1, 0.1, 0.1]))
    >>> cell = html_cell(vis, height=300).data
    >>> cell.count("<iframe srcdoc="), "height: 300px" in cell, "not trusted" in cell
    (1, True, True)
    """
    from IPython.display import HTML

    tree = getattr(vis.window, "tree", None)
    page = html_from_tree(tree) if tree is not None else vis.static_html()
    srcdoc = page.replace("&", "&amp;").replace('"', "&quot;")
    return HTML(
        f'<div class="labkit-scene" style="position: relative; height: {int(height)}px; '
        'width: 100%; overflow: hidden; resize: both">'
        f'<p style="margin: 1em">{html_lib.escape(UNTRUSTED_NOTE)}</p>'
        f'<iframe srcdoc="{srcdoc}" title="labkit 3D view" style="position: absolute; top: 0; '
        'left: 0; width: 100%; height: 100%; border: none; background: #fff"></iframe></div>'
    )


#: Flags that make Debian's Chromium render meshcat's WebGL headless, offline, without a GPU.
CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--use-angle=swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--hide-scrollbars",
    "--mute-audio",
)
#: Simulated milliseconds Chromium lets the page run before its screenshot.
VIRTUAL_TIME_BUDGET_MS = 8000


def chromium_path() -> str | None:
    """The Chromium executable (``chromium`` or ``chromium-browser`` on the PATH), or None."""
    import shutil

    return shutil.which("chromium") or shutil.which("chromium-browser")


def screenshot_html(
    html_path,
    png_path,
    size=(800, 600),
    budget_ms: int = VIRTUAL_TIME_BUDGET_MS,
    timeout_s: float = 120.0,
) -> Path:
    """Render an HTML scene with headless Chromium and save a PNG screenshot; returns its path.

    Needs Chromium (Debian: ``apt-get install chromium``); raises ``FileNotFoundError`` without it.
    """
    import subprocess
    import tempfile

    exe = chromium_path()
    if exe is None:
        raise FileNotFoundError(
            "no chromium on the PATH: install it (Debian: apt-get install chromium)"
        )
    html_path, png_path = Path(html_path).resolve(), Path(png_path).resolve()
    png_path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="labkit-chromium-") as profile:
        cmd = [
            exe,
            *CHROMIUM_FLAGS,
            f"--user-data-dir={profile}",
            f"--virtual-time-budget={int(budget_ms)}",
            f"--screenshot={png_path}",
            f"--window-size={int(size[0])},{int(size[1])}",
            html_path.as_uri(),
        ]
        res = subprocess.run(
            cmd,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            stdin=subprocess.DEVNULL,
            timeout=timeout_s,
        )
    if res.returncode != 0 or not png_path.exists():
        raise RuntimeError(
            f"chromium failed (code {res.returncode}): {res.stderr.decode(errors='replace')[-800:]}"
        )
    return png_path
