"""Edits at every level of the editor (issue 16): incremental = full recompute, locality,
undo/redo across levels, sessions, refused edits, on meshes with boundaries and several
components."""

import numpy as np
import pytest

import mr
from mr.editor import Editor


def _noisy(mesh, seed=0, amount=0.01):
    rng = np.random.default_rng(seed)
    return mesh.with_vertices(mesh.vertices + amount * rng.standard_normal(mesh.vertices.shape))


def _two_components():
    a = mr.catmull_clark(mr.shapes.torus(8, 6), 2)
    b = mr.catmull_clark(mr.shapes.grid(4, 3), 2)  # open: a boundary
    v = np.vstack([a.vertices, b.vertices + [3.0, 0.0, 0.0]])
    return mr.Mesh(v, np.vstack([a.faces, b.faces + a.n_vertices]))


MESHES = {
    "torus": lambda: _noisy(mr.catmull_clark(mr.shapes.torus(10, 8), 2)),
    "grid-with-boundary": lambda: _noisy(mr.catmull_clark(mr.shapes.grid(6, 5), 2)),
    "two-components": lambda: _noisy(_two_components()),
    "real-open-bunny": lambda: mr.datasets.load_data("bunny_open_semiregular"),
}


def _rel(a, b, mesh):
    return float(np.abs(np.asarray(a) - np.asarray(b)).max() / mesh.bbox_diagonal)


def _snapshot(ed):
    return [np.array(ed.level_vertices(j)) for j in range(ed.levels + 1)]


@pytest.mark.parametrize("details", ["local", "global"])
@pytest.mark.parametrize("name", sorted(MESHES))
def test_mixed_level_edits_equal_a_full_recompute_and_stay_local(name, details):
    fine = MESHES[name]()
    ed = Editor(fine, levels=2, details=details)
    rng = np.random.default_rng(1)
    scale = 0.02 * fine.bbox_diagonal
    states = [_snapshot(ed)]
    for k in range(12):
        level = (0, 1, 2)[k % 3]
        before = np.array(ed.level_vertices(ed.levels))
        n = ed.level_vertices(level).shape[0]
        ids = np.unique(rng.integers(0, n, 2))
        below = [np.array(ed.level_vertices(j)) for j in range(level)]
        res = ed.move(ids, scale * rng.standard_normal((ids.size, 3)), level=level)
        after = ed.level_vertices(ed.levels)
        # exact: the incremental state is the full recompute
        assert _rel(ed.full_recompute().vertices, after, fine) <= 1e-14
        # local: every fine vertex outside the support is bit-identical
        outside = np.setdiff1d(np.arange(fine.n_vertices), res.changed)
        assert np.array_equal(after[outside], before[outside])
        # the levels below the edited one do not move at all
        for j, X in enumerate(below):
            assert np.array_equal(ed.level_vertices(j), X)
        # the edited level lands where it was asked to (details absorb the change)
        assert res.level == level and np.array_equal(res.changed_levels[level], ids)
        states.append(_snapshot(ed))
    # undo and redo across levels return bit-identical states
    for k in range(len(states) - 1, 0, -1):
        ed.undo()
        for X, Y in zip(_snapshot(ed), states[k - 1]):
            assert np.array_equal(X, Y)
    assert ed.undo() is None
    for k in range(1, len(states)):
        ed.redo()
        for X, Y in zip(_snapshot(ed), states[k]):
            assert np.array_equal(X, Y)
    assert ed.redo() is None


def test_an_edit_above_level_zero_sets_that_level_and_is_carried_by_coarser_edits():
    fine = MESHES["torus"]()
    ed = Editor(fine, levels=2)
    v = 17
    target = np.array(ed.level_vertices(1)[v]) + [0.0, 0.0, 0.05]
    ed.set([v], target, level=1)
    assert np.abs(ed.level_vertices(1)[v] - target).max() < 1e-14 * fine.bbox_diagonal
    # a rigid translation of the whole smooth mesh carries the level-1 edit along
    t = np.array([0.3, -0.2, 0.1])
    X1 = np.array(ed.level_vertices(1))
    ed.move(np.arange(ed.level_vertices(0).shape[0]), t)
    assert np.abs(ed.level_vertices(1) - (X1 + t)).max() < 1e-12 * fine.bbox_diagonal
    # and undoing the coarse edit gives the level-1 edit back bit for bit
    ed.undo()
    assert np.array_equal(ed.level_vertices(1), X1)


def test_a_fine_level_edit_moves_only_that_vertex():
    fine = MESHES["grid-with-boundary"]()
    ed = Editor(fine, levels=2)
    before = np.array(ed.level_vertices(2))
    res = ed.move([5], [0.0, 0.0, 0.01], level=2)
    assert res.changed.tolist() == [5]
    moved = np.flatnonzero(np.any(ed.level_vertices(2) != before, axis=1))
    assert moved.tolist() == [5]


def test_region_edits_at_a_level():
    fine = MESHES["torus"]()
    ed = Editor(fine, levels=2)
    res = ed.move_region(10, [0.0, 0.0, 0.02], radius=3, level=1)
    assert res.level == 1 and res.ids.size > 5
    assert _rel(ed.full_recompute().vertices, ed.fine.vertices, fine) <= 1e-14
    res = ed.move_region(10, [0.0, 0.0, 0.02], radius=0.2, falloff="geodesic", level=2)
    assert res.level == 2 and res.ids.size >= 1


def test_sessions_with_level_edits_save_and_load_bit_identically(tmp_path):
    fine = MESHES["two-components"]()
    ed = Editor(fine, levels=2, coloring="greedy")
    ed.move([3], [0.0, 0.0, 0.05])
    ed.move([40], [0.01, 0.0, 0.0], level=1)
    ed.move([100, 101], [0.0, 0.01, 0.0], level=2)
    ed.move([5], [0.0, -0.02, 0.0])
    ed.undo()
    back = Editor.load(ed.save(tmp_path / "s.npz"))
    for X, Y in zip(_snapshot(back), _snapshot(ed)):
        assert np.array_equal(X, Y)
    for e in (ed, back):
        e.redo()
    assert np.array_equal(back.fine.vertices, ed.fine.vertices)
    for _ in range(4):
        ed.undo()
        back.undo()
        assert np.array_equal(back.fine.vertices, ed.fine.vertices)
    assert np.array_equal(back.fine.vertices, fine.vertices) or _rel(back.fine.vertices, fine.vertices, fine) < 1e-12


def test_edit_results_report_every_level():
    fine = MESHES["torus"]()
    ed = Editor(fine, levels=2)
    res = ed.move([0], [0.0, 0.0, 0.01])
    assert len(res.changed_levels) == 3 and res.changed_levels[0].tolist() == [0]
    assert res.coarse_changed.size >= 1 and res.seconds > 0
    assert np.all(np.diff(res.changed) > 0)  # sorted, unique
    res = ed.move([7], [0.0, 0.0, 0.01], level=1)
    assert res.changed_levels[0].size == 0 and res.coarse_changed.size == 0


@pytest.mark.parametrize("call, match", [
    (lambda ed: ed.move([0], [0, 0, 1.0], level=3), r"level must be an integer in 0\.\.2, got 3"),
    (lambda ed: ed.move([0], [0, 0, 1.0], level=-1), r"level must be an integer in 0\.\.2, got -1"),
    (lambda ed: ed.move([0], [0, 0, 1.0], level=1.5), r"level .* got 1\.5"),
    (lambda ed: ed.move([0], [0, 0, 1.0], level=True), r"level .* got True"),
    (lambda ed: ed.move([10**6], [0, 0, 1.0], level=1), r"vertex ids of level 1: id 1000000 is out of range 0\.\.319"),
    (lambda ed: ed.move([400], [0, 0, 1.0], level=0), r"coarse vertex ids: id 400 is out of range 0\.\.79"),
    (lambda ed: ed.move([3], [0, np.nan, 1.0], level=2), r"delta must be finite: .*vertex 3"),
    (lambda ed: ed.set([3], [np.inf, 0, 1.0], level=1), r"positions must be finite"),
    (lambda ed: ed.move_region(3, [0, 0, 1.0], radius=0, level=1), r"radius must be a finite number in \(0, inf\), got 0"),
    (lambda ed: ed.move_region(3, [0, 0, 1.0], radius=-2.0), r"radius .* got -2\.0"),
    (lambda ed: ed.move_region(10**5, [0, 0, 1.0], radius=2, level=2), r"center .* got 100000"),
])
def test_refused_edits_name_the_value_and_change_nothing(call, match):
    fine = MESHES["torus"]()
    ed = Editor(fine, levels=2)
    ed.move([1], [0.0, 0.0, 0.01])
    before = _snapshot(ed)
    with pytest.raises(mr.MeshError, match=match):
        call(ed)
    for X, Y in zip(_snapshot(ed), before):
        assert np.array_equal(X, Y)
    assert ed.can_undo and not ed.can_redo
    ed.undo()
    assert not ed.can_undo


@pytest.mark.parametrize("level", [0, 1, 2])
def test_a_drag_reuses_its_row_sets_and_stays_exact(level):
    # the viewer moves the same vertices at every mouse event: the rows each level touches are
    # kept from the last call; results must still equal a full recompute, also after other edits
    fine = MESHES["two-components"]()
    ed = Editor(fine, levels=2)
    for k in range(4):
        ed.move([5, 6], [0.0, 0.0, 0.003 * (k + 1)], level=level)
        if k == 2:
            ed.move([1], [0.01, 0.0, 0.0])  # another edit in between
        assert _rel(ed.full_recompute().vertices, ed.fine.vertices, fine) <= 1e-14
    for _ in range(5):
        ed.undo()
    assert _rel(ed.fine.vertices, Editor(fine, levels=2).fine.vertices, fine) == 0.0


def _pentagon_prism():
    """A closed mesh with two pentagons (Catmull–Clark of it: a level with n-gon coarse faces)."""
    a = np.linspace(0, 2 * np.pi, 6)[:-1]
    ring = np.c_[np.cos(a), np.sin(a), np.zeros(5)]
    V = np.r_[ring, ring + [0, 0, 1]]
    faces = [[4, 3, 2, 1, 0], [5, 6, 7, 8, 9]] + [[i, (i + 1) % 5, (i + 1) % 5 + 5, i + 5] for i in range(5)]
    return mr.Mesh(V, faces)


@pytest.mark.parametrize("name", ["torus", "grid", "pentagons", "creased cube", "isolated vertex"])
def test_the_catmull_clark_reach_holds_every_row_a_column_reaches(name):
    from mr._core.sparse import SparseRows
    from mr.editor.pyramid import CatmullClarkReach

    cube = mr.shapes.cube()
    coarse = {"torus": mr.shapes.torus(8, 6), "grid": mr.shapes.grid(6, 5), "pentagons": _pentagon_prism(),
              "creased cube": cube.with_sharpness(edge_sharpness=(cube.edges[:2], [2.0, 0.5])),
              "isolated vertex": mr.Mesh(np.r_[cube.vertices, [[5.0, 5, 5]]], cube.faces)}[name]
    fine = mr.catmull_clark(coarse, 2)
    us, _ = next(mr.multires.reverse_levels(fine, 1))
    reach, pattern = CatmullClarkReach(us), SparseRows(us.subdivision_matrix())
    rng = np.random.default_rng(3)
    for k in (1, 2, 5, us.n_coarse):
        cols = np.sort(rng.choice(us.n_coarse, k, replace=False))
        got, need = reach.rows_of_columns(cols), pattern.rows_of_columns(cols)
        assert np.all(np.diff(got) > 0)
        assert np.isin(need, got).all()
        if name in ("torus", "pentagons"):  # smooth rules everywhere: exactly the pattern's rows
            assert np.array_equal(got, need)
        # the fine faces around the returned vertex points: each once, and every face with a
        # corner among the rows
        faces = mr._core.sparse.slice_indices(us.fine.vertex_face_incidence, reach.centres(cols)[0])
        assert np.unique(faces).size == faces.size
        around = np.unique(mr._core.sparse.slice_indices(us.fine.vertex_face_incidence, got))
        assert np.array_equal(np.sort(faces), around)


def test_levels_of_several_blocks_update_bit_for_bit():
    # a level larger than two blocks of the frame pass: the incremental rows, gathered
    # anywhere in the level, equal a full evaluation's bit for bit; edits at every level and
    # one of 40 coarse vertices (a seventh of the coarsest level)
    from mr._core.rows import BLOCK_ROWS

    fine = _noisy(mr.catmull_clark(mr.shapes.torus(24, 12), 3), seed=5)
    assert fine.n_vertices > 2 * BLOCK_ROWS
    ed = Editor(fine, levels=3)
    rng = np.random.default_rng(7)
    scale = 0.02 * fine.bbox_diagonal
    for level, k in ((0, 1), (2, 3), (0, 40), (3, 5), (1, 2)):
        n = ed.level_vertices(level).shape[0]
        ed.move(np.unique(rng.integers(0, n, k)), scale * rng.standard_normal(3), level=level)
        assert _rel(ed.full_recompute().vertices, ed.level_vertices(ed.levels), fine) <= 1e-14
        # every level evaluated in full from the one below equals the incremental state bit
        # for bit (from the unfaired coarse positions S⁻¹ C the editor keeps; a full recompute
        # applies the fairing's own inverse to C, equal to them to rounding)
        X = ed._coarse
        for j, lvl in enumerate(ed._levels, start=1):
            X = lvl.evaluate(X)
            assert np.array_equal(X, ed.level_vertices(j))


def test_an_edit_at_the_coordinate_bound_overflows_nothing():
    # the bound (mr.editor.editor.MAX_COORDINATE) is the whole overflow check: at it, every
    # level's update stays finite and warns of nothing, at every level
    import warnings

    from mr.editor.editor import MAX_COORDINATE

    ed = mr.Editor(mr.catmull_clark(mr.shapes.torus(6, 4), 2), levels=2)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for level in (0, 1, 2):
            ed.set([1], [0.0, 0.0, MAX_COORDINATE], level=level)
            assert np.isfinite(ed.fine.vertices).all()
            full = ed.full_recompute().vertices
            assert np.abs(full - ed.fine.vertices).max() <= 1e-14 * np.abs(full).max()
        with pytest.raises(mr.ParameterError, match="beyond"):
            ed.set([1], [0.0, 0.0, 1.01 * MAX_COORDINATE])


def test_a_fine_mesh_beyond_the_coordinate_bound_is_refused_and_one_at_it_builds():
    import warnings

    from mr.editor.editor import MAX_COORDINATE

    fine = mr.catmull_clark(mr.shapes.torus(6, 4), 2)
    V = fine.vertices / np.abs(fine.vertices).max() * MAX_COORDINATE  # (a coordinate exactly at the bound)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ed = mr.Editor(fine.with_vertices(V), levels=2)
    assert np.abs(ed.full_recompute().vertices - V).max() <= 1e-12 * MAX_COORDINATE
    V[7] *= 1.5
    with pytest.raises(mr.MeshError, match="vertex 7 is at .* beyond"):
        mr.Editor(fine.with_vertices(V), levels=2)


def test_a_session_whose_history_was_changed_is_refused(tmp_path):
    # the checksum catches a changed file; a crafted file with a fresh checksum must still
    # not let undo or redo put foreign rows in
    from mr.editor.session import _checksum

    ed = mr.Editor(mr.catmull_clark(mr.shapes.torus(6, 4), 2), levels=2)
    ed.move([1], [0.0, 0.0, 0.1])
    ed.move([1], [0.0, 0.1, 0.0], level=1)
    ed.move([2], [0.1, 0.0, 0.0])
    ed.undo()
    path = ed.save(tmp_path / "s.npz")
    assert np.array_equal(mr.Editor.load(path).fine.vertices, ed.fine.vertices)  # the real one loads
    for key, what in (("h1_old", "undo step 1"), ("f0_old", "redo step 0")):
        with np.load(path) as z:
            arrays = {k: z[k] for k in z.files}
        arrays[key] = arrays[key] + 1.0
        arrays.pop("checksum")
        arrays["checksum"] = np.array(_checksum(arrays))
        np.savez(tmp_path / "t.npz", **arrays)
        with pytest.raises(mr.MeshFileError, match=what):
            mr.Editor.load(tmp_path / "t.npz")
