"""Static HTML scenes: what the exported page contains, decoded back from its commands."""

from __future__ import annotations

import base64
import gzip
import re

import numpy as np
import pytest
import umsgpack

from labkit.kinematics import SEED_ARM
from labkit.viz import export_html, scene_paths, show_arm, static_visualizer
from labkit.viz._meshcat import g
from labkit.viz.static import StaticWindow, _viewer_js, commands_from_page


def commands_in(html: str) -> list[dict]:
    """The meshcat commands an exported page applies, in order."""
    return [umsgpack.unpackb(b) for b in commands_from_page(html)]


def transform_of(cmds, path: str) -> np.ndarray:
    (m,) = [c["matrix"] for c in cmds if c["type"] == "set_transform" and c["path"] == path]
    return np.array(m).reshape(4, 4).T  # meshcat sends column-major


def test_export_holds_every_arm_part_posed_by_fk(tmp_path, q_reach):
    vis = static_visualizer()
    show_arm(vis, q_reach)
    html = export_html(vis, tmp_path / "sub" / "arm.html").read_text()
    cmds = commands_in(html)
    objects = {c["path"] for c in cmds if c["type"] == "set_object"}
    for i in range(1, 7):
        assert f"/meshcat/arm/frame{i}/link{i}_0" in objects
    assert {
        "/meshcat/arm/frame7/palm",
        "/meshcat/arm/finger_left",
        "/meshcat/arm/finger_right",
    } <= objects
    assert sum(p.endswith("/triad") for p in objects) == 8
    # the flange and tool frames are where FK puts them (known answers from the kinematics)
    assert np.allclose(transform_of(cmds, "/meshcat/arm/frame6"), SEED_ARM.fk(q_reach), atol=1e-6)
    assert np.allclose(
        transform_of(cmds, "/meshcat/arm/frame7"), SEED_ARM.fk_tool(q_reach), atol=1e-6
    )
    assert np.allclose(transform_of(cmds, "/meshcat/arm/frame0"), np.eye(4))


def test_export_is_self_contained():
    vis = static_visualizer()
    show_arm(vis, np.zeros(6))
    html = vis.static_html()
    head = html.split("<script>", 1)[0]
    assert "<script src" not in html and "<link" not in head and "http" not in head
    # the viewer (three.js included) travels inside the page, gzipped: the bundle meshcat ships
    (packed,) = re.findall(r'var viewerGz = "([A-Za-z0-9+/=]+)";', html)
    assert gzip.decompress(base64.b64decode(packed)).decode() == _viewer_js()
    assert "new MeshCat.Viewer(" in html and len(_viewer_js()) > 500_000


def test_static_tree_follows_meshcats_server_rules():
    w = StaticWindow()
    import meshcat

    vis = meshcat.Visualizer(window=w)
    vis["a/b"].set_object(g.Box([1, 1, 1]))
    vis["a/b"].set_property("visible", False)
    vis["a/b"].set_object(g.Sphere(1.0))  # a new object drops the old one's properties
    vis["a/c"].set_object(g.Sphere(1.0))
    assert w.tree["meshcat"]["a"]["b"].properties == []
    vis["a/c"].delete()
    assert scene_paths(vis) == ["/meshcat/a/b"]
    vis.delete()
    assert scene_paths(vis) == []


def test_static_scene_refuses_to_wait_for_a_browser():
    vis = static_visualizer()
    with pytest.raises(RuntimeError, match="no browser"):
        vis.wait()
