"""``labkit view``: export a self-contained scene, or serve the live viewer and end it."""

from __future__ import annotations

from labkit.cli import main
from labkit.viz import viewer_running
from tests.viz.conftest import server_children
from tests.viz.test_static import commands_in


def test_export_writes_a_self_contained_file(tmp_path, capsys):
    out = tmp_path / "arm.html"
    assert (
        main(["view", "--q", "0", "30", "90", "0", "45", "0", "--deg", "--export", str(out)]) == 0
    )
    html = out.read_text()
    assert "MeshCat.Viewer" in html and "<script src" not in html
    assert "the arm at q = [0.000, 0.524, 1.571, 0.000, 0.785, 0.000]" in capsys.readouterr().out


def test_export_ik_solutions(tmp_path, capsys):
    out = tmp_path / "ik.html"
    assert main(["view", "--ik-solutions", "--export", str(out)]) == 0
    assert "8 IK branches (8 within limits)" in capsys.readouterr().out
    cmds = commands_in(out.read_text())
    ghosts = {c["path"].split("/")[3] for c in cmds if c["path"].startswith("/meshcat/ik/b")}
    assert len(ghosts) == 8, sorted(ghosts)
    labels = [
        c
        for c in cmds
        if c["type"] == "set_object"
        and c["path"].startswith("/meshcat/ik/b")
        and c["path"].endswith("/label")
    ]
    assert len(labels) == 8


def test_export_needs_an_html_path(tmp_path, capsys):
    assert main(["view", "--export", str(tmp_path / "arm.png")]) == 2
    assert "ending in .html" in capsys.readouterr().err


def test_live_view_serves_then_ends_its_server(capsys):
    assert main(["view", "--timeout", "0", "--no-browser"]) == 0
    assert "http://127.0.0.1:" in capsys.readouterr().out
    assert not viewer_running() and server_children() == []
