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


def test_replay_of_a_saved_recording_exports(tmp_path, capsys):
    import json

    import numpy as np

    from tests.viz.test_meshcat_views import _recording

    rec = _recording(n=5, m=1)
    rec["meta"]["items"] = rec["meta"]["items"][:1]
    path = tmp_path / "trial.npz"
    arrays = {k: rec[k] for k in ("t", "q", "fingers", "items")}
    np.savez_compressed(path, **arrays, meta=json.dumps(rec["meta"]))
    out = tmp_path / "replay.html"
    assert main(["view", "--replay", str(path), "--export", str(out)]) == 0
    assert "the recorded pick" in capsys.readouterr().out and out.exists()


def test_replay_of_what_is_not_a_recording_is_one_line(tmp_path, capsys):
    import numpy as np

    path = tmp_path / "other.npz"
    np.savez(path, a=np.zeros(3))
    assert main(["view", "--replay", str(path), "--export", str(tmp_path / "x.html")]) == 2
    err = capsys.readouterr().err
    assert err == (
        f"labkit view: error: not a labkit recording: {path} has no 't', 'q', 'fingers', "
        "'items', 'meta'; make one with `labkit pick --record PATH`\n"
    )
    assert not (tmp_path / "x.html").exists()


def test_replay_dispatches_on_the_recordings_scenario(tmp_path, capsys):
    import json

    import numpy as np

    from labkit.sim.record import load_recording
    from tests.viz.test_meshcat_views import _recording

    rec = _recording(n=5, m=1)
    rec["meta"]["items"] = rec["meta"]["items"][:1]
    arrays = {k: rec[k] for k in ("t", "q", "fingers", "items")}
    bench = tmp_path / "bench.npz"
    np.savez_compressed(bench, **arrays, scenario=np.array("bench"), meta=json.dumps(rec["meta"]))
    assert load_recording(bench)["scenario"] == "bench"
    assert main(["view", "--replay", str(bench), "--export", str(tmp_path / "b.html")]) == 0
    assert "the recorded pick" in capsys.readouterr().out
    # a bench recording that says it is a greenhouse one lacks the greenhouse's channels
    odd = tmp_path / "odd.npz"
    np.savez_compressed(odd, **arrays, scenario=np.array("greenhouse"), meta=json.dumps({}))
    assert main(["view", "--replay", str(odd), "--export", str(tmp_path / "o.html")]) == 2
    assert capsys.readouterr().err == (
        f"labkit view: error: not a labkit greenhouse recording: {odd} has no 'axes', 'stroke'; "
        "make one with `labkit pick --record PATH`\n"
    )
    other = tmp_path / "other.npz"
    np.savez_compressed(other, **arrays, scenario=np.array("orchard"), meta=json.dumps({}))
    assert main(["view", "--replay", str(other), "--export", str(tmp_path / "x.html")]) == 2
    assert "scenario 'orchard'" in capsys.readouterr().err
