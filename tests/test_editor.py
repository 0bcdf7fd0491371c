"""The Figure-13 editor: locality, exactness against a full recompute, undo/redo, sessions, viewer."""

import numpy as np
import pytest

import mr
from mr.editor import Editor


@pytest.fixture(scope="module")
def bunny():
    return mr.datasets.load_data("bunny_semiregular")


@pytest.fixture(scope="module", params=["local", "global"])
def editor(request, bunny):
    return Editor(bunny, levels=2, omega=0.5, iterations=1, details=request.param)


def test_initial_state_is_the_input(editor, bunny):
    assert np.abs(editor.fine.vertices - bunny.vertices).max() < 1e-12 * bunny.bbox_diagonal
    np.testing.assert_array_equal(editor.fine.face_indices, bunny.face_indices)
    # the user edits a smooth coarse mesh: lower umbrella energy than the reversed coarse mesh
    cm = editor.coarse_mesh
    assert mr.umbrella_energy(cm, editor.smooth) < mr.umbrella_energy(cm, editor.coarse)


def test_single_vertex_edit_is_local_exact_and_reversible(editor, bunny):
    before = editor.fine.vertices.copy()
    c = int(np.argmax(editor.smooth[:, 1]))
    d = np.array([0.0, 0.03, 0.01]) * bunny.bbox_diagonal
    after = editor.move([c], d).vertices
    e = editor.last_edit
    outside = np.setdiff1d(np.arange(bunny.n_vertices), e.changed)
    assert np.array_equal(after[outside], before[outside])  # bit-identical outside the support
    moved = np.flatnonzero(np.any(after != before, axis=1))
    assert 0 < moved.size < 0.1 * bunny.n_vertices
    full = editor.full_recompute().vertices
    assert np.abs(full - after).max() < 1e-12 * bunny.bbox_diagonal
    # bounded support: S^-1 has radius n_classes * iterations rings on the coarse mesh
    from scipy.sparse import csgraph

    ring = csgraph.shortest_path(editor.coarse_mesh.adjacency, indices=[c], unweighted=True)[0]
    assert ring[e.coarse_changed].max() <= editor.fairing.n_classes * editor.params["iterations"]
    editor.move([c], -d)
    assert np.abs(editor.fine.vertices - before).max() < 1e-12 * bunny.bbox_diagonal
    editor.undo()
    np.testing.assert_array_equal(editor.fine.vertices, after)
    editor.undo()
    assert np.abs(editor.fine.vertices - before).max() < 1e-12 * bunny.bbox_diagonal
    editor.redo()
    np.testing.assert_array_equal(editor.fine.vertices, after)
    editor.undo()


@pytest.mark.parametrize("falloff,radius", [("rings", 3), ("geodesic", 0.05)])
def test_region_edit(editor, falloff, radius):
    before = editor.fine.vertices.copy()
    c = 10
    editor.move_region(c, [0.0, 0.0, 0.01], radius * (editor.input.bbox_diagonal if falloff == "geodesic" else 1),
                       falloff=falloff)
    ids = editor._history[-1][0]
    assert c in ids and ids.size > 1
    assert np.abs(editor.full_recompute().vertices - editor.fine.vertices).max() < 1e-12 * editor.input.bbox_diagonal
    editor.undo()
    assert np.abs(editor.fine.vertices - before).max() < 1e-12 * editor.input.bbox_diagonal


def test_session_round_trip_and_tamper(tmp_path, bunny):
    ed = Editor(bunny, levels=2)
    ed.move([5], [0.01, 0, 0])
    p = ed.save(tmp_path / "s.npz")
    back = Editor.load(p)
    np.testing.assert_allclose(back.fine.vertices, ed.fine.vertices, atol=1e-13)
    back.undo()
    assert np.abs(back.fine.vertices - bunny.vertices).max() < 1e-12 * bunny.bbox_diagonal
    # tamper: change one smooth coordinate
    z = dict(np.load(p))
    z["smooth"][0, 0] += 1.0
    np.savez(tmp_path / "t.npz", **z)
    with pytest.raises(mr.MeshFileError, match="checksum"):
        Editor.load(tmp_path / "t.npz")
    (tmp_path / "g.npz").write_bytes(b"garbage")
    with pytest.raises(mr.MeshFileError):
        Editor.load(tmp_path / "g.npz")
    with pytest.raises(FileNotFoundError):
        Editor.load(tmp_path / "missing.npz")


def test_bad_edits(editor):
    with pytest.raises(mr.MeshError, match="out of range"):
        editor.move([10**9], [0, 0, 0])
    with pytest.raises(mr.MeshError, match="finite"):
        editor.move([0], [np.nan, 0, 0])
    with pytest.raises(mr.MeshError, match="shape"):
        editor.set([0, 1], np.zeros((3, 3)))
    with pytest.raises(mr.MeshError):
        Editor(mr.datasets.quad_scan("bunny", 1000))  # no subdivision connectivity


def test_viewer_pick_and_drag_off_screen(bunny, tmp_path):
    from mr.viewer import Viewer

    ed = Editor(bunny, levels=2)
    v = Viewer(ed, off_screen=True, window_size=(300, 240))
    img0 = v.screenshot(tmp_path / "a.png")
    c = int(np.argmax(ed.smooth[:, 1]))
    v._on_pick(ed.smooth[c] + 1e-6)  # the callback pyvista calls on a click
    assert v.picked == c
    v._on_drag(ed.smooth[c] + np.array([0, 0.1, 0]) * bunny.bbox_diagonal)  # sphere widget callback
    assert not np.allclose(ed.fine.vertices, bunny.vertices)
    np.testing.assert_allclose(v.fine_pd.points, ed.fine.vertices)
    img1 = v.screenshot(tmp_path / "b.png")
    assert np.abs(img1.astype(float) - img0.astype(float)).sum() > 0
    v.undo()
    assert np.abs(ed.fine.vertices - bunny.vertices).max() < 1e-12 * bunny.bbox_diagonal
    v.toggle_cage()
    v.toggle_highlight()
    v.plotter.close()


def test_cli_demo_and_edit(tmp_path):
    from mr.cli import main

    assert main(["demo", "--out", str(tmp_path / "demo")]) == 0
    assert (tmp_path / "demo" / "figure13.png").stat().st_size > 10000
    src = mr.datasets.data_path("bunny_semiregular.ply")
    assert main(["edit", str(src), str(tmp_path / "e.ply"), "--move", "3", "0", "0.01", "0"]) == 0
    assert mr.read_mesh(tmp_path / "e.ply").n_faces == 19200
    assert main(["edit", "/nonexistent.ply", str(tmp_path / "x.ply")]) == 2
