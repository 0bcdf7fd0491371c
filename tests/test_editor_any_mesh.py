"""Any mesh into the editor (issue 15) and sharp features through it (issue 19)."""

import numpy as np
import pytest

import mr
from mr import creases
from mr.cli import main
from mr.editor import Editor


@pytest.fixture(scope="module")
def scan():
    return mr.datasets.load_scan("bone", target_faces=3000)


def test_a_triangle_scan_is_remeshed_and_edited_exactly(scan):
    ed = Editor(scan, levels=2, prepare="auto", target_faces=6000)
    assert ed.preparation.method_used == "remesh" and "remeshed" in ed.preparation.report
    assert ed.input is ed.preparation.fine
    res = ed.move([3], [0.0, 0.0, 0.01])
    assert np.abs(ed.full_recompute().vertices - ed.fine.vertices).max() <= 1e-14 * ed.fine.bbox_diagonal
    assert 0 < res.changed.size < ed.fine.n_vertices


def test_an_artist_base_is_the_coarsest_level_exactly():
    base = mr.shapes.mixed_patch()  # triangles, quads and a pentagon
    ed = Editor(base, levels=2, prepare="subdivide")
    assert ed.preparation.method_used == "subdivide"
    np.testing.assert_array_equal(ed.coarse.face_indices, base.face_indices)
    np.testing.assert_array_equal(ed.coarse.face_offsets, base.face_offsets)
    assert np.abs(ed.coarse.vertices - base.vertices).max() <= 1e-12 * base.bbox_diagonal


def test_auto_keeps_a_mesh_with_subdivision_connectivity_and_keep_refuses_a_scan(scan):
    fine = mr.catmull_clark(mr.shapes.torus(6, 4), 2)
    ed = Editor(fine, levels=2, prepare="auto")
    assert ed.preparation.method_used == "keep" and np.array_equal(ed.input.vertices, fine.vertices)
    with pytest.raises(mr.MeshError, match="subdivision connectivity"):
        Editor(scan, levels=1)
    with pytest.raises(mr.MeshError, match="prepare must be one of"):
        Editor(fine, levels=1, prepare="magic")


def test_progress_reports_what_was_done(scan):
    lines = []
    Editor(scan, levels=1, prepare="remesh", target_faces=3000, progress=lines.append)
    assert any("remeshed" in line for line in lines) and any("operators of level" in line for line in lines)


def test_cli_edit_takes_any_mesh(tmp_path, scan, capsys):
    mr.write_mesh(tmp_path / "scan.ply", scan)
    assert main(["edit", str(tmp_path / "scan.ply"), str(tmp_path / "out.ply"), "--levels", "1",
                 "--remesh", "3000", "--move", "0", "0", "0", "0.01"]) == 0
    assert "remeshed" in capsys.readouterr().err
    mr.write_mesh(tmp_path / "base.obj", mr.shapes.mixed_patch())
    assert main(["edit", str(tmp_path / "base.obj"), str(tmp_path / "out2.ply"), "--levels", "1",
                 "--subdivide"]) == 0
    assert "subdivided" in capsys.readouterr().err


def _sharp_cube(levels=2):
    cube = mr.shapes.cube()
    sharp = cube.with_sharpness(edge_sharpness=(cube.edges, np.full(cube.n_edges, creases.INFINITE)))
    return mr.catmull_clark(sharp, levels)


def test_sharp_features_stay_sharp_through_edits_at_every_level(tmp_path):
    fine = _sharp_cube(2)
    assert fine.has_creases
    ed = Editor(fine, levels=2)
    assert ed.coarse.has_creases and ed.coarse.n_vertices == 8
    corner = 0
    ed.move([corner], [0.3, 0.2, 0.1])
    X = ed.fine.vertices
    assert np.abs(ed.full_recompute().vertices - X).max() <= 1e-14 * fine.bbox_diagonal
    # every fine vertex on a sharp edge of the cube lies on the straight line between the two
    # (edited) coarse corners of that edge: the crease is kept, not rounded
    C = ed.coarse.vertices
    e = ed.coarse.edges
    for a, b in e:
        d = C[b] - C[a]
        on = np.abs(np.cross(X - C[a], d)).max(axis=1) < 1e-12
        t = (X[on] - C[a]) @ d / (d @ d)
        assert on.sum() >= 5 and np.all((t > -1e-12) & (t < 1 + 1e-12))
    # an edit one level finer, then a session round trip keeps the sharpness and the bits
    ed.move([20], [0.0, 0.0, 0.05], level=1)
    back = Editor.load(ed.save(tmp_path / "sharp.npz"))
    assert np.array_equal(back.input.edge_sharpness, ed.input.edge_sharpness)
    assert np.array_equal(back.fine.vertices, ed.fine.vertices)
    back.undo()
    ed.undo()
    assert np.array_equal(back.fine.vertices, ed.fine.vertices)


def test_cli_edit_refuses_bad_arguments_before_any_work(tmp_path, capsys):
    from mr.cli import main

    src = str(mr.datasets.data_path("airplane_semiregular.ply"))
    for argv, msg in [
        ([src, str(tmp_path / "o.ply"), "--move", "1", "a", "0", "0"], "--move needs an integer vertex id"),
        ([src, str(tmp_path / "o.ply"), "--move", "1", "nan", "0", "0"], "finite"),
        ([src, str(tmp_path / "o.stl")], "unsupported mesh format '.stl'"),
        ([src, str(tmp_path / "no" / "o.ply")], "does not exist"),
        ([src, str(tmp_path / "o.ply"), "--level", "3", "--move", "1", "0", "0", "0"], "level must be an integer in 0..2"),
    ]:
        capsys.readouterr()
        assert main(["edit"] + argv) == 2
        err = capsys.readouterr().err
        assert msg in err and "preparing" not in err  # refused before the editor was built
    for bad in ("-1", "0"):  # (argparse's own refusal: exit status 2, the option named)
        with pytest.raises(SystemExit) as exit_:
            main(["edit", src, str(tmp_path / "o.ply"), "--levels", bad])
        assert exit_.value.code == 2
        assert f"--levels: must be a positive integer or max, got '{bad}'" in capsys.readouterr().err
    # more levels than the mesh has: said at once, with what to do instead
    assert main(["edit", src, str(tmp_path / "o.ply"), "--levels", "3"]) == 2
    err = capsys.readouterr().err
    assert "has 2 level(s)" in err and "--levels 2" in err and "--subdivide" in err
    assert not (tmp_path / "o.ply").exists()


@pytest.mark.parametrize("levels", [1, 2])
def test_a_base_with_faded_creases_is_the_coarsest_level_exactly(levels, tmp_path):
    # semi-sharp creases of sharpness <= levels have faded to 0 at the fine level: the editor
    # reverses with the base's own sharpness, so the coarsest level is the base, creases and all
    t = mr.shapes.torus(8, 6)
    torus = t.with_sharpness(edge_sharpness=(t.edges[:10], 1.0), vertex_sharpness=([0, 5], [1.5, 2.0]))
    cube = mr.shapes.cube().with_sharpness(edge_sharpness=np.full(12, 1.0))
    for base in (torus, cube):
        ed = Editor(base, levels=levels, prepare="subdivide")
        np.testing.assert_array_equal(ed.coarse.face_indices, base.face_indices)
        assert np.abs(ed.coarse.vertices - base.vertices).max() <= 1e-12 * base.bbox_diagonal
        np.testing.assert_array_equal(ed.coarse.edge_sharpness, base.edge_sharpness)
        np.testing.assert_array_equal(ed.coarse.vertex_sharpness, base.vertex_sharpness)
    # with omega = 0 a level-0 edit is an edit of the base itself: Catmull–Clark of the edited base
    g = mr.shapes.grid(5, 4)
    g = g.with_sharpness(edge_sharpness=(g.edges[:6], 1.0))
    ed = Editor(g, levels=levels, prepare="subdivide", omega=0.0)
    ed.move([12], [0.0, 0.0, 0.5])
    V = g.vertices.copy()
    V[12] += [0.0, 0.0, 0.5]
    assert np.abs(ed.fine.vertices - mr.catmull_clark(g.with_vertices(V), levels).vertices).max() <= 1e-12
    # a saved session rebuilds with the same creases
    ed.save(tmp_path / "s.npz")
    again = Editor.load(tmp_path / "s.npz")
    assert again.params == ed.params and "edge_sharpness" in ed.params
    np.testing.assert_array_equal(again.fine.vertices, ed.fine.vertices)


def test_the_corner_boundary_rule_reaches_the_editor(tmp_path):
    g = mr.shapes.grid(5, 4)
    r = mr.semi_regular(g, levels=2, method="subdivide", boundary="corner")
    for ed in (Editor(r.fine, levels=2, boundary="corner"),
               Editor(g, levels=2, prepare="subdivide", boundary="corner")):
        assert ed.params["boundary"] == "corner"
        assert np.abs(ed.coarse.vertices - g.vertices).max() <= 1e-12
        ed.move([7], [0.0, 0.0, 0.3])
        assert np.abs(ed.full_recompute().vertices - ed.fine.vertices).max() <= 1e-14 * ed.fine.bbox_diagonal
    ed.save(tmp_path / "c.npz")
    np.testing.assert_array_equal(Editor.load(tmp_path / "c.npz").fine.vertices, ed.fine.vertices)
    with pytest.raises(mr.ParameterError, match="boundary"):
        Editor(r.fine, levels=2, boundary="sharp")


def test_subdivide_tags_feature_edges_as_creases():
    cube = mr.shapes.cube()
    r = mr.semi_regular(cube, levels=1, method="subdivide", feature_angle=45)
    assert len(r.base_features) == 12 and r.base.has_creases and "tagged" in r.report
    np.testing.assert_array_equal(
        r.fine.vertices, mr.catmull_clark(cube.with_sharpness(edge_sharpness=np.full(12, creases.INFINITE)), 1).vertices)
    # the input's own sharpness is kept beside the tags
    own = cube.with_sharpness(edge_sharpness=([[0, 1]], 2.0), vertex_sharpness=([0], [3.0]))
    r = mr.semi_regular(own, levels=1, method="subdivide", feature_angle=100)  # (no 90° edge is above 100°)
    assert len(r.base_features) == 0
    np.testing.assert_array_equal(r.base.edge_sharpness, own.edge_sharpness)
    np.testing.assert_array_equal(r.base.vertex_sharpness, own.vertex_sharpness)


def test_an_editor_with_empty_crease_arrays_saves_and_reloads(tmp_path):
    fine = mr.catmull_clark(mr.shapes.torus(6, 4), 1)
    ed = Editor(fine, levels=1, edge_sharpness=(np.zeros((0, 2), np.int64), np.zeros(0)))
    ed.save(tmp_path / "s.npz")
    np.testing.assert_array_equal(Editor.load(tmp_path / "s.npz").fine.vertices, ed.fine.vertices)


def test_levels_max_builds_the_default_levels_over_a_mesh_it_subdivides_and_all_of_a_kept_one():
    base = mr.shapes.cube()
    assert mr.Editor(base, levels="max", prepare="auto").levels == mr.remesh.LEVELS  # subdivided
    assert mr.Editor(mr.catmull_clark(base, 3), levels="max", prepare="auto").levels == 3  # kept: all three


def test_target_faces_is_checked_and_refused_where_nothing_is_remeshed():
    fine = mr.catmull_clark(mr.shapes.torus(6, 4), 2)
    with pytest.raises(mr.ParameterError, match="target_faces must be an integer >= 1, got -5"):
        Editor(fine, levels=2, prepare="keep", target_faces=-5)
    for prepare in ("keep", "subdivide"):
        with pytest.raises(mr.ParameterError, match=f"with prepare='{prepare}' nothing is remeshed"):
            Editor(fine, levels=2, prepare=prepare, target_faces=100)


@pytest.mark.parametrize("levels", [1, 2])
def test_a_kept_mesh_is_not_unsubdivided_twice_and_builds_the_same_editor(levels):
    # semi_regular's "keep" found the finest level; the editor reverses it instead of finding it
    # again (0.4 s of a 1.2M-quad build), with the same bits as a build that finds it
    fine = mr.catmull_clark(mr.shapes.torus(8, 6).with_sharpness(
        edge_sharpness=np.where(np.arange(96) % 5 == 0, 2.0, 0.0)), 2)
    kept = mr.semi_regular(fine, levels=levels)
    assert kept.method_used == "keep" and kept.unsubdivision.fine is kept.fine
    a = mr.Editor(fine, levels=levels, prepare="auto")
    b = mr.Editor(fine, levels=levels, prepare="keep")
    assert a.preparation.unsubdivision is None  # (dropped: its level is released after use)
    for j in range(levels + 1):
        np.testing.assert_array_equal(a.level_vertices(j), b.level_vertices(j))
    np.testing.assert_array_equal(a.move([3], [0, 0.1, 0]).changed, b.move([3], [0, 0.1, 0]).changed)
    np.testing.assert_array_equal(a.fine.vertices, b.fine.vertices)
    with pytest.raises(mr.ParameterError, match="finest level found over this mesh"):
        list(mr.multires.reverse_levels(fine.copy(), levels, unsubdivision=kept.unsubdivision))
