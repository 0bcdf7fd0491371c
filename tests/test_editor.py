"""The Figure-13 editor: locality, exactness against a full recompute, undo/redo, sessions,
atomic saves, the scripted pipeline, the viewer and the CLI. Every test builds its own editor."""

import ast
import pathlib

import numpy as np
import pytest
from scipy.sparse import csgraph

import mr
from mr.editor import Editor

ROOT = pathlib.Path(__file__).resolve().parent.parent


def _fine(nu=16, nv=12, levels=2, seed=0):
    """A CC torus with real (non-subdivision) detail: random offsets on every fine vertex."""
    fine = mr.catmull_clark(mr.shapes.torus(nu, nv), levels)
    rng = np.random.default_rng(seed)
    return fine.with_vertices(fine.vertices + 0.01 * rng.standard_normal(fine.vertices.shape))


@pytest.fixture
def fine():
    return _fine()


@pytest.fixture(params=["local", "global"])
def editor(request, fine):
    return Editor(fine, levels=2, omega=0.5, iterations=1, details=request.param)


def _rel(a, b, mesh):
    return float(np.abs(np.asarray(a) - np.asarray(b)).max() / mesh.bbox_diagonal)


def test_levels_are_meshes_and_the_initial_state_is_the_input(editor, fine):
    assert _rel(editor.fine.vertices, fine.vertices, fine) < 1e-13
    np.testing.assert_array_equal(editor.fine.face_indices, fine.face_indices)
    coarse, smooth = editor.coarse, editor.smooth
    assert isinstance(coarse, mr.Mesh) and isinstance(smooth, mr.Mesh)
    assert coarse.n_vertices == smooth.n_vertices == 192
    # smooth shares the coarse topology (no copy of the faces)
    assert smooth.face_indices is coarse.face_indices
    assert _rel(coarse.vertices, mr.decompose(fine, 2).coarse.vertices, fine) < 1e-13  # C̃ = S⁻¹ S C̃
    # the user edits a smooth coarse mesh: lower umbrella energy than the reversed coarse mesh
    assert mr.umbrella_energy(smooth) < mr.umbrella_energy(coarse)
    assert not smooth.vertices.flags.writeable


def test_the_build_is_the_state_an_update_gives_bit_for_bit(fine):
    # the build fits each level's details against the editor's own positions of the level
    # above, so recomputing every level from those details (a zero move of every coarse
    # vertex runs every level's full product) changes no bit
    for details in ("local", "global"):
        ed = Editor(fine, levels=2, details=details)
        before = [ed.level_vertices(j).copy() for j in range(ed.levels + 1)]
        res = ed.move(np.arange(before[0].shape[0]), [0.0, 0.0, 0.0])
        assert res.changed_levels[-1].size == 0
        for j in range(ed.levels + 1):
            np.testing.assert_array_equal(ed.level_vertices(j), before[j])
        assert _rel(ed.fine.vertices, fine.vertices, fine) < 1e-13


def test_levels_max_on_a_mesh_without_subdivision_connectivity_edits_it_directly():
    quads = mr.shapes.torus(6, 4)
    tri = mr.Mesh(quads.vertices, np.concatenate([quads.faces[:, [0, 1, 2]], quads.faces[:, [0, 2, 3]]]))
    ed = Editor(tri, levels="max")
    assert ed.levels == 0 and ed.params["levels"] == 0
    res = ed.move([0], [0.0, 0.0, 0.1])
    np.testing.assert_array_equal(res.changed_levels[0], [0])
    assert _rel(ed.fine.vertices, ed.full_recompute().vertices, tri) < 1e-14


def test_last_edit_is_none_before_the_first_edit(fine):
    ed = Editor(fine, levels=1)
    assert ed.last_edit is None
    ed.move([0], [0.0, 0.0, 0.01])
    assert isinstance(ed.last_edit, mr.editor.EditResult)


def test_single_vertex_edit_is_local_exact_and_reversible(editor, fine):
    before = editor.fine.vertices
    c = int(np.argmax(editor.smooth.vertices[:, 1]))
    d = np.array([0.0, 0.03, 0.01]) * fine.bbox_diagonal
    editor.move([c], d)
    after = editor.fine.vertices
    e = editor.last_edit
    outside = np.setdiff1d(np.arange(fine.n_vertices), e.changed)
    assert np.array_equal(after[outside], before[outside])  # bit-identical outside the support
    moved = np.flatnonzero(np.any(after != before, axis=1))
    assert 0 < moved.size < 0.25 * fine.n_vertices
    scale = np.abs(after).max()
    assert np.abs(editor.full_recompute().vertices - after).max() <= 1e-14 * scale
    # bounded support: S^-1 has radius n_classes * iterations rings on the coarse mesh
    ring = csgraph.shortest_path(editor.coarse.adjacency, indices=[c], unweighted=True)[0]
    assert ring[e.coarse_changed].max() <= editor.fairing.n_classes * editor.params["iterations"]
    editor.move([c], -d)
    assert _rel(editor.fine.vertices, before, fine) < 1e-13
    editor.undo()
    np.testing.assert_array_equal(editor.fine.vertices, after)
    editor.undo()
    np.testing.assert_array_equal(editor.fine.vertices, before)  # undo is bit-identical
    assert not editor.can_undo and editor.can_redo
    editor.redo()
    np.testing.assert_array_equal(editor.fine.vertices, after)


@pytest.mark.parametrize("falloff,radius", [("rings", 3), ("geodesic", 0.2)])
def test_region_edit(editor, falloff, radius):
    before, smooth0 = editor.fine.vertices, editor.smooth.vertices
    c = 10
    r = radius * (editor.input.bbox_diagonal if falloff == "geodesic" else 1)
    editor.move_region(c, [0.0, 0.0, 0.01], r, falloff=falloff)
    edited = np.flatnonzero(np.any(editor.smooth.vertices != smooth0, axis=1))
    assert c in edited and edited.size > 1
    dist = csgraph.shortest_path(editor.coarse.adjacency, indices=[c], unweighted=True)[0]
    if falloff == "rings":
        assert dist[edited].max() < radius
    scale = np.abs(editor.fine.vertices).max()
    assert np.abs(editor.full_recompute().vertices - editor.fine.vertices).max() <= 1e-14 * scale
    editor.undo()
    np.testing.assert_array_equal(editor.fine.vertices, before)


def _same_editor(a, b):
    for lvl in ("smooth", "coarse", "fine"):
        np.testing.assert_array_equal(getattr(a, lvl).vertices, getattr(b, lvl).vertices, err_msg=lvl)
    np.testing.assert_array_equal(a.fairing.coloring, b.fairing.coloring)
    assert a.params == b.params
    assert (a.can_undo, a.can_redo) == (b.can_undo, b.can_redo)


def test_session_keeps_coloring_history_and_redo_bit_identical(tmp_path):
    """Regression: the colouring was not saved (a greedy-coloured session reloaded 0.08 away
    on this torus and its undo did not return to the input), nor the redo stack."""
    fine = mr.catmull_clark(mr.shapes.torus(6, 4))  # R = 1
    ed = Editor(fine, levels=1, coloring="greedy")
    assert ed.fairing.n_classes > 2  # not the default red/green
    ed.move([0], [0.1, 0.0, 0.2])
    ed.move_region(7, [0.0, 0.05, 0.0], 2)
    ed.move([3, 4], [[0.0, 0.0, 0.1], [0.1, 0.0, 0.0]])
    ed.undo()  # one step on the redo stack
    back = Editor.load(ed.save(tmp_path / "s.npz"))
    _same_editor(back, ed)
    # the same redo, then the same undos, land on the same bits
    for step in ("redo", "undo", "undo", "undo"):
        getattr(ed, step)(), getattr(back, step)()
        _same_editor(back, ed)
    np.testing.assert_array_equal(back.fine.vertices, Editor(fine, levels=1, coloring="greedy").fine.vertices)
    assert _rel(back.fine.vertices, fine.vertices, fine) < 1e-13
    # a user colouring array round-trips as well
    labels = mr.vertex_coloring(ed.coarse, "greedy", seed=3)
    ed2 = Editor(fine, levels=1, coloring=labels)
    ed2.move([5], [0.0, 0.0, 0.1])
    back2 = Editor.load(ed2.save(tmp_path / "t"))
    _same_editor(back2, ed2)
    np.testing.assert_array_equal(back2.fairing.coloring, labels)


def test_session_refuses_damaged_files(tmp_path, fine):
    ed = Editor(fine, levels=2)
    ed.move([5], [0.01, 0, 0])
    p = ed.save(tmp_path / "s.npz")
    z = dict(np.load(p))
    z["smooth"][0, 0] += 1.0  # tamper: change one smooth coordinate
    np.savez(tmp_path / "t.npz", **z)
    with pytest.raises(mr.MeshFileError, match="checksum"):
        Editor.load(tmp_path / "t.npz")
    z = dict(np.load(p))
    z.pop("coloring")
    np.savez(tmp_path / "c.npz", **z)
    with pytest.raises(mr.MeshFileError, match=r"missing \['coloring'\]"):
        Editor.load(tmp_path / "c.npz")
    (tmp_path / "g.npz").write_bytes(b"garbage")
    with pytest.raises(mr.MeshFileError):
        Editor.load(tmp_path / "g.npz")
    with pytest.raises(FileNotFoundError):
        Editor.load(tmp_path / "missing.npz")


def test_failed_save_leaves_the_old_session_intact(tmp_path, monkeypatch):
    """Regression: Editor.save wrote straight into the target."""
    from mr.editor import session

    ed = Editor(_fine(6, 4, 1), levels=1)
    p = ed.save(tmp_path / "s.npz")
    old = p.read_bytes()
    ed.move([0], [0.0, 0.0, 0.1])

    def broken(f, arrays):
        f.write(b"PK\x03\x04 half a zip")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(session, "_write_npz", broken)
    with pytest.raises(mr.MeshFileError, match=r"s\.npz.*No space left on device"):
        ed.save(p)
    assert p.read_bytes() == old
    assert sorted(x.name for x in tmp_path.iterdir()) == ["s.npz"]  # no temporary file left
    monkeypatch.undo()
    assert Editor.load(ed.save(p)).can_undo


def test_bad_edits(fine):
    ed = Editor(fine, levels=1)
    with pytest.raises(mr.MeshError, match="out of range"):
        ed.move([10**9], [0, 0, 0])
    with pytest.raises(mr.MeshError, match="finite"):
        ed.move([0], [np.nan, 0, 0])
    with pytest.raises(mr.MeshError, match="shape"):
        ed.set([0, 1], np.zeros((3, 3)))
    with pytest.raises(mr.ParameterError, match="center"):
        ed.move_region(1.5, [0, 0, 1], 2)
    with pytest.raises(mr.ParameterError, match="falloff"):
        ed.move_region(0, [0, 0, 1], 2, falloff="ring")
    with pytest.raises(mr.ParameterError, match="details"):
        Editor(fine, details="frames")
    with pytest.raises(mr.ParameterError, match="omega"):
        Editor(fine, omega=1.0)
    assert not ed.can_undo and ed.last_edit is None
    with pytest.raises(mr.MeshError):
        Editor(mr.datasets.quad_scan("bunny", 1000))  # no subdivision connectivity


def test_figure13_pipeline_is_local_and_matches_full_recompute():
    """Figure 13 on the smaller shipped airplane: the edit's support is a small part of the
    mesh, everything outside it is bit-identical, and the increment equals a full recompute."""
    d = mr.editor.figure13("airplane_semiregular")
    fine, ed = d["fine"], d["editor"]
    assert d["untouched_identical"]
    assert np.array_equal(d["after"][d["untouched"]], d["before"][d["untouched"]])
    # before the edit the pyramid reconstructs the input (to rounding: it is recomputed)
    assert np.abs(d["before"] - fine.vertices).max() < 1e-12 * fine.bbox_diagonal
    assert np.isin(d["moved"], d["edit"].changed).all()
    assert 0 < d["moved"].size < 0.25 * fine.n_vertices
    assert d["full_error"] < 1e-14 * np.abs(d["after"]).max() / fine.bbox_diagonal
    assert np.isclose(d["displacement"].max(), np.linalg.norm(d["delta"]), rtol=0.5)
    # the editor's coarse level is the reverse CC of the input, the smooth level its fairing
    mres = mr.decompose(fine, 2, details="local")
    assert np.allclose(d["coarse0"].vertices, mres.coarse.vertices, atol=1e-12)
    assert np.allclose(d["smooth0"].vertices, ed.fairing.apply(d["coarse0"].vertices), atol=1e-12)


def _imports(path):
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            yield ("." * node.level) + (node.module or "")


def test_demo_path_does_not_use_matplotlib():
    """matplotlib is an optional extra: the editor, the pipeline, the renderer and the CLI do
    not import it (pyvista draws the mesh panels; figures.py is the only matplotlib user)."""
    files = sorted((ROOT / "mr" / "editor").glob("*.py")) + [ROOT / "mr" / "render.py", ROOT / "mr" / "cli.py"]
    for f in files:
        bad = [m for m in _imports(f) if m.split(".")[0] == "matplotlib" or m.endswith("figures")]
        assert not bad, f"{f.name} imports {bad}"


def test_viewer_pick_and_drag_off_screen(tmp_path):
    from mr.viewer import Viewer

    fine = _fine(8, 6, 2)
    ed = Editor(fine, levels=2)
    v = Viewer(ed, off_screen=True, window_size=(300, 240))
    img0 = v.screenshot(tmp_path / "a.png")
    c = int(np.argmin(np.linalg.norm(ed.smooth.vertices - np.asarray(v.plotter.camera.position), axis=1)))
    x, y, _ = v.display_positions([c])[0]
    assert v.pick_at(x, y) == c  # what a click at the vertex does
    assert v.picked == c
    v._on_drag(ed.smooth.vertices[c] + np.array([0, 0.1, 0]) * fine.bbox_diagonal)  # sphere widget callback
    assert not np.allclose(ed.fine.vertices, fine.vertices)
    np.testing.assert_allclose(v.fine_pd.points, ed.fine.vertices)
    np.testing.assert_allclose(v.cage_pd.points, ed.smooth.vertices)
    img1 = v.screenshot(tmp_path / "b.png")
    assert np.abs(img1.astype(float) - img0.astype(float)).sum() > 0
    with pytest.raises(mr.ParameterError, match="vertex"):
        v.pick(ed.smooth.n_vertices)
    v.undo()
    assert _rel(ed.fine.vertices, fine.vertices, fine) < 1e-13
    v.toggle_cage()
    v.toggle_highlight()
    s, m = v.save(tmp_path / "v.npz", tmp_path / "v.ply")
    assert Editor.load(s).can_redo and mr.read_mesh(m).n_vertices == fine.n_vertices
    v.plotter.close()


def test_cli_demo_and_edit(tmp_path):
    from mr.cli import main

    assert main(["demo", "--out", str(tmp_path / "demo")]) == 0
    assert (tmp_path / "demo" / "figure13.png").stat().st_size > 10000
    assert Editor.load(tmp_path / "demo" / "session.npz").can_undo
    src = mr.datasets.data_path("bunny_semiregular.ply")
    assert main(["edit", str(src), str(tmp_path / "e.ply"), "--move", "3", "0", "0.01", "0"]) == 0
    assert mr.read_mesh(tmp_path / "e.ply").n_faces == 19200
    assert main(["edit", "/nonexistent.ply", str(tmp_path / "x.ply")]) == 2


def test_cli_edit_moves_vertices_of_any_level(tmp_path, capsys):
    from mr.cli import main

    src = mr.datasets.data_path("bunny_semiregular.ply")
    fine = mr.read_mesh(src)
    # a fine-level move changes that fine vertex alone; a level-1 move only its neighbourhood
    assert main(["edit", str(src), str(tmp_path / "f.ply"), "--level", "2", "--move", "7", "0", "0.01", "0"]) == 0
    assert "moved vertex of level 2 7 by [0.0, 0.01, 0.0]: 1 fine vertices changed" in capsys.readouterr().out
    out = mr.read_mesh(tmp_path / "f.ply")
    ed = Editor(fine, levels=2)  # (its fine mesh is the input to rounding)
    moved = np.flatnonzero(np.any(out.vertices != ed.fine.vertices, axis=1))
    assert moved.tolist() == [7] and np.allclose(out.vertices[7] - ed.fine.vertices[7], [0, 0.01, 0])
    ed.move([5], [0.0, 0.0, 0.01], level=1)
    assert main(["edit", str(src), str(tmp_path / "l1.ply"), "--level", "1", "--move", "5", "0", "0", "0.01"]) == 0
    assert np.array_equal(mr.read_mesh(tmp_path / "l1.ply").vertices, ed.fine.vertices)


def test_readme_python_block_runs(monkeypatch):
    """The README's code block, as written (the viewer it opens is made off screen)."""
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parent.parent / "README.md").read_text(encoding="utf-8")
    block = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    opened, real_view = [], mr.view

    def view(editor, **kw):
        opened.append(real_view(editor, off_screen=True, **kw))
        return opened[-1]

    monkeypatch.setattr(mr, "view", view)
    namespace = {}
    try:
        exec(compile(block, "README.md", "exec"), namespace)
    finally:
        for v in opened:
            v.plotter.close()
    assert opened and namespace["ed"].last_edit.level == 1


def test_edit_results_are_read_only_views():
    fine = mr.catmull_clark(mr.shapes.torus(8, 6), 2)
    ed = Editor(fine, levels=2)
    res = ed.move([3, 4], [0.0, 0.0, 0.1], level=1)
    # (they are the editor's own: an undo step's ids, the rows a drag reuses; shuffling them
    # in place used to corrupt the next drag and the undo)
    for arr in [res.ids, res.coarse_changed, *res.changed_levels]:
        with pytest.raises(ValueError, match="read-only"):
            arr[...] = 0
    ed.move([3, 4], [0.0, 0.0, 0.1], level=1)
    assert np.array_equal(ed.fine.vertices, ed.full_recompute().vertices)
    ed.undo()
    ed.undo()
    assert np.array_equal(ed.fine.vertices, Editor(fine, levels=2).fine.vertices)


def test_a_stray_vertex_far_away_changes_no_edit():
    fine = mr.datasets.load_data("bunny_semiregular")

    def edit(mesh):
        ed = Editor(mesh, levels=2)
        ed.move([701], [0.0, 0.01, 0.0])
        ed.move([4000], [0.0, 0.0, 0.002], level=1)
        return ed.fine.vertices[:fine.n_vertices]

    ref = edit(fine)
    for far in (1e5, 1e12):
        # a vertex no face uses: the frames' degeneracy scale is the surface's, not the box's
        # (before: 15 % and 25 % of the edit at 1e5 and 1e6, every frame counted degenerate)
        stray = mr.Mesh(np.vstack([fine.vertices, [[far, 0.0, 0.0]]]), fine.faces)
        assert stray.surface_diagonal() == fine.bbox_diagonal
        np.testing.assert_array_equal(edit(stray), ref)
        np.testing.assert_array_equal(mr.geometry.vertex_normals(stray)[:-1], mr.geometry.vertex_normals(fine))
        np.testing.assert_array_equal(mr.decompose(stray, 2).details[-1].vectors[:-1],
                                      mr.decompose(fine, 2).details[-1].vectors)


def test_cli_output_paths_that_are_files_or_too_long(tmp_path, capsys):
    from mr.cli import main

    (tmp_path / "afile").write_text("x")
    long = "a" * 300
    src = mr.datasets.data_path("bunny_semiregular.ply")
    for argv, message in ((["demo", "--out", str(tmp_path / "afile")], "it is a file"),
                          (["figures", str(tmp_path / "afile")], "it is a file"),
                          (["demo", "--out", str(tmp_path / "afile" / "sub")], "Not a directory"),
                          (["edit", str(tmp_path / f"{long}.obj"), str(tmp_path / "o.ply")], "File name too long"),
                          (["edit", str(src), str(tmp_path / f"{long}.ply")], "File name too long")):
        assert main(argv) == 2
        assert message in capsys.readouterr().err
    ed = Editor(mr.catmull_clark(mr.shapes.torus(8, 6), 2), levels=1)
    with pytest.raises(mr.MeshFileError, match="a session path must name a file, got .* \\(a folder\\)"):
        ed.save(str(tmp_path) + "/")
    assert not (tmp_path.parent / f"{tmp_path.name}.npz").exists()
    with pytest.raises(mr.MeshFileError, match="File name too long"):
        Editor.load(tmp_path / f"{long}.npz")
    with pytest.raises(mr.ParameterError, match=r"id 100000000000000000000 is out of range 0\.\.191"):
        ed.move([10 ** 20], [0.0, 0.0, 1.0])
