"""The viewer off screen, driven through the callbacks a user triggers (click, sphere-widget
interaction events, keys): live drag, coalescing, level and brush keys, in-place updates of only
the changed VTK rows, undo/redo, the upright camera, errors shown instead of raised."""

import numpy as np
import pytest

import mr
from mr.viewer import Viewer, drag_update_times, upright_view

pv = pytest.importorskip("pyvista")
pv.OFF_SCREEN = True


@pytest.fixture
def viewer():
    ed = mr.Editor(mr.catmull_clark(mr.shapes.torus(8, 6), 2), levels=2)
    v = Viewer(ed, off_screen=True, window_size=(240, 200))
    v.coalesce = False
    yield v
    v.plotter.close()


class _Picker:
    """What pyvista hands the pick callback: a picker with the picked dataset and point id."""

    def __init__(self, dataset, pid):
        self.dataset, self.pid = dataset, pid

    def GetDataSet(self):
        return self.dataset

    def GetPointId(self):
        return self.pid


def _click(v, vid):
    p = np.array(v.editor.level_vertices(v.level)[vid])
    v._on_pick(p, _Picker(v.cage_pd, vid))


def _pts(v):
    return np.array(v.fine_pd.GetPoints().GetData())


def _key(v, sym):
    """Press a key the way VTK does (the interactor's key symbol, then pyvista's dispatch)."""
    iren = v.plotter.iren
    iren.interactor.SetKeySym(sym)
    iren.key_press_event(None, None)


def test_click_picks_the_cage_vertex_and_p_stays(viewer):
    _click(viewer, 5)
    assert viewer.picked == 5
    assert np.allclose(viewer.widget.GetCenter(), viewer.editor.level_vertices(0)[5])
    # a picked point without a point id (e.g. the p key's world point): the nearest cage vertex
    viewer._on_pick(viewer.editor.level_vertices(0)[7] + 1e-9)
    assert viewer.picked == 7
    assert viewer.plotter.iren.picker is not None  # VTK's p key launches the same pick


def test_drag_updates_the_fine_mesh_during_the_drag(viewer):
    v, ed = viewer, viewer.editor
    _click(v, 3)
    start = np.array(ed.level_vertices(0)[3])
    before = _pts(v)
    seen = []
    for k in range(1, 6):
        v._on_drag(start + [0, 0, 0.05 * k])        # InteractionEvent, no release yet
        seen.append(_pts(v))
        np.testing.assert_array_equal(seen[-1], ed.level_vertices(ed.levels))
    assert not np.array_equal(seen[0], before)
    assert all(not np.array_equal(a, b) for a, b in zip(seen, seen[1:]))
    np.testing.assert_array_equal(ed.level_vertices(0)[3], start + [0, 0, 0.25])
    np.testing.assert_array_equal(v.cage_pd.points, ed.level_vertices(0))
    v._on_drag_end()
    assert len(v.drag_update_seconds) == 5
    # the whole drag is one undo step
    _key(v, "u")
    np.testing.assert_array_equal(_pts(v), before)
    np.testing.assert_array_equal(ed.level_vertices(0)[3], start)
    _key(v, "r")
    np.testing.assert_array_equal(ed.level_vertices(0)[3], start + [0, 0, 0.25])
    np.testing.assert_array_equal(_pts(v), ed.level_vertices(ed.levels))


def test_slow_updates_are_coalesced_to_the_latest_position(viewer):
    v, ed = viewer, viewer.editor
    v.coalesce = True
    _click(v, 3)
    start = np.array(ed.level_vertices(0)[3])
    v._on_drag(start + [0, 0, 0.1])
    assert len(v.drag_update_seconds) == 1
    v._last_cost = 10.0                              # pretend the update took 10 s
    for k in range(2, 6):
        v._on_drag(start + [0, 0, 0.1 * k])          # arrive while its cost has not elapsed
    assert len(v.drag_update_seconds) == 1           # remembered, not applied
    v._on_timer()                                    # the timer waits too
    assert len(v.drag_update_seconds) == 1
    v._on_drag_end()                                 # the release applies the latest one
    assert len(v.drag_update_seconds) == 2
    np.testing.assert_array_equal(ed.level_vertices(0)[3], start + [0, 0, 0.5])
    np.testing.assert_array_equal(_pts(v), ed.level_vertices(ed.levels))
    # the timer applies a pending position once the cost has elapsed
    v._last_cost = 0.0
    v._pending = start
    v._on_timer()
    np.testing.assert_array_equal(ed.level_vertices(0)[3], start)


@pytest.mark.parametrize("level", [0, 2])
def test_update_writes_only_the_changed_rows(level):
    ed = mr.Editor(mr.catmull_clark(mr.shapes.torus(24, 16), 2), levels=2)
    v = Viewer(ed, off_screen=True, window_size=(120, 100), level=level)
    v.coalesce = False
    try:
        _click(v, 3)
        # poison every VTK row: the rows an update does not write keep the poison bit for bit
        v._fine_pts[:] = 7.0
        v._fine_hl[:] = 0.5
        v._on_drag(np.array(ed.level_vertices(level)[3]) + [0, 0.1, 0])
        changed = ed.last_edit.changed
        n = ed.level_vertices(ed.levels).shape[0]
        assert 0 < changed.size < n / 4
        assert v.last_rows_written == changed.size
        out = np.setdiff1d(np.arange(n), changed)
        assert np.all(_pts(v)[out] == 7.0) and np.all(np.asarray(v._fine_hl)[out] == 0.5)
        np.testing.assert_array_equal(_pts(v)[changed], ed.level_vertices(ed.levels)[changed])
        hl = np.asarray(v._fine_hl)[changed]
        assert set(np.unique(hl)) <= {0.0, 1.0} and hl.max() == 1.0
        # the normals are recomputed around the changed rows only, and equal a full recompute
        np.testing.assert_allclose(v._fine_nrm, mr.geometry.vertex_normals(ed.fine), atol=1e-12)
    finally:
        v.plotter.close()


def test_level_keys_show_that_level_and_edit_it(viewer):
    v, ed = viewer, viewer.editor
    assert v.cage_pd.n_points == ed.level_vertices(0).shape[0]
    _key(v, "bracketright")
    assert v.level == 1 and v.picked is None
    m1 = ed.level_mesh(1)
    assert v.cage_pd.n_points == m1.n_vertices and v.cage_pd.n_cells == m1.n_faces
    assert "level 1 of 2" in v.status and f"{m1.n_vertices} vertices" in v.status
    _key(v, "Prior")
    assert v.level == 2 and v.cage_pd.n_points == ed.level_vertices(2).shape[0]
    _key(v, "Prior")                                  # stays at the finest
    assert v.level == 2
    _key(v, "Next")
    assert v.level == 1
    l0 = np.array(ed.level_vertices(0))
    _click(v, 10)
    p = np.array(ed.level_vertices(1)[10]) + [0, 0, 0.05]
    v._on_drag(p)
    v._on_drag_end()
    assert ed.last_edit.level == 1
    np.testing.assert_allclose(ed.level_vertices(1)[10], p, atol=1e-12)  # through the details
    np.testing.assert_array_equal(ed.level_vertices(0), l0)   # the level below is kept
    np.testing.assert_array_equal(v.cage_pd.points, ed.level_vertices(1))
    np.testing.assert_array_equal(_pts(v), ed.level_vertices(2))
    _key(v, "bracketleft")
    assert v.level == 0 and v.cage_pd.n_points == l0.shape[0]


def test_brush_keys_change_the_radius_and_move_a_region(viewer):
    v, ed = viewer, viewer.editor
    assert v.brush == 1 and "single vertex" in v.status
    for sym in ("plus", "equal", "KP_Add"):
        _key(v, sym)
    assert v.brush == 4 and "brush radius 4" in v.status
    _key(v, "minus")
    assert v.brush == 3
    _click(v, 3)
    before = np.array(ed.level_vertices(0))
    v._on_drag(before[3] + [0, 0, 0.1])
    v._on_drag_end()
    moved = np.flatnonzero(np.any(ed.level_vertices(0) != before, axis=1))
    assert moved.size > 5 and 3 in moved
    np.testing.assert_allclose(ed.level_vertices(0)[3], before[3] + [0, 0, 0.1], atol=1e-15)
    for _ in range(5):
        _key(v, "minus")
    assert v.brush == 1


def test_user_errors_show_in_the_status_and_leave_the_editor(viewer):
    v, ed = viewer, viewer.editor
    _click(v, 3)
    before = np.array(ed.level_vertices(ed.levels))
    v._on_drag([np.nan, 0.0, 0.0])                     # a NaN from the widget
    assert "error:" in v.status
    np.testing.assert_array_equal(ed.level_vertices(ed.levels), before)
    assert not ed.can_undo
    v._on_drag(np.array(ed.level_vertices(0)[3]) + [0, 0, 0.1])  # the next event works again
    assert "error:" not in v.status and ed.can_undo
    v._on_pick(np.zeros(3), _Picker(v.cage_pd, 10 ** 6))  # an out-of-range id falls back to nearest
    assert v.picked is not None
    with pytest.raises(mr.ParameterError, match="vertex"):
        v.pick(ed.level_vertices(0).shape[0])


def test_undo_redo_keys_with_nothing_to_do(viewer):
    v, ed = viewer, viewer.editor
    before = _pts(v)
    _key(v, "u")
    _key(v, "r")
    np.testing.assert_array_equal(_pts(v), before)
    assert "error" not in v.status


def test_toggles_and_save(viewer, tmp_path):
    v = viewer
    _key(v, "c")
    assert not v.cage_actor.GetVisibility() and not v.points_actor.GetVisibility()
    _key(v, "h")
    assert not v.highlight and not v.fine_actor.mapper.GetScalarVisibility()
    s, m = v.save(tmp_path / "v.npz", tmp_path / "v.ply")
    assert mr.read_mesh(m).n_vertices == v.editor.level_vertices(v.editor.levels).shape[0]
    assert s.exists()


def test_camera_is_upright_for_the_bunny():
    bunny = mr.datasets.load_data("bunny_semiregular")
    up, direction = upright_view(bunny.vertices)
    assert up.tolist() == [0.0, 1.0, 0.0] and abs(direction @ up) < 0.5
    ed = mr.Editor(bunny, levels=1)
    v = Viewer(ed, off_screen=True, window_size=(200, 160))
    try:
        cam = v.plotter.camera
        np.testing.assert_allclose(cam.up, [0, 1, 0], atol=1e-9)
        # the whole mesh is in front of the camera and inside the view angle
        c = np.asarray(cam.focal_point)
        r = 0.5 * bunny.bbox_diagonal
        dist = np.linalg.norm(np.asarray(cam.position) - c)
        assert dist * np.tan(np.radians(cam.view_angle / 2)) >= 0.9 * r
    finally:
        v.plotter.close()
    # a model standing along z is shown z-up
    up, _ = upright_view(np.array([[0, 0, 0], [1, 1, 5.0]]))
    assert up.tolist() == [0.0, 0.0, 1.0]


def test_mesh_input_builds_the_editor_with_progress(capsys):
    fine = mr.catmull_clark(mr.shapes.torus(6, 4), 1)
    v = Viewer(fine, off_screen=True, window_size=(120, 100), levels=1)
    try:
        assert v.editor.levels == 1
    finally:
        v.plotter.close()
    err = capsys.readouterr().err
    assert err.count("\n") >= 2 and " s] " in err
    with pytest.raises(mr.MeshError, match=r"needs an mr\.Editor"):
        Viewer("editor", off_screen=True)


def test_drag_update_times_on_the_bunny():
    ed = mr.Editor(mr.datasets.load_data("bunny_semiregular"), levels=2)
    t = drag_update_times(ed, events=4)
    assert t.shape == (4,) and np.all(t > 0)
    assert ed.can_undo


def test_cli_view_screenshot_prints_progress(tmp_path, capsys):
    from mr.cli import main

    src = tmp_path / "t.ply"
    mr.write_mesh(src, mr.catmull_clark(mr.shapes.torus(6, 4), 2))
    assert main(["view", str(src), "--levels", "2", "--level", "1", "--brush", "2",
                 "--screenshot", str(tmp_path / "v.png")]) == 0
    assert (tmp_path / "v.png").stat().st_size > 1000
    err = capsys.readouterr().err
    assert "reading" in err and "opening the viewer" in err and err.count("\n") >= 4


def test_bad_level_or_brush_is_refused_with_the_value():
    ed = mr.Editor(mr.catmull_clark(mr.shapes.torus(6, 4), 2), levels=2)
    with pytest.raises(mr.MeshError, match="level must be an integer in 0..2, got 5"):
        Viewer(ed, off_screen=True, level=5)
    with pytest.raises(mr.MeshError, match="brush radius .* got 0"):
        Viewer(ed, off_screen=True, brush=0)
    v = Viewer(ed, off_screen=True, brush=2)
    with pytest.raises(mr.MeshError, match="brush radius .* got -1"):
        v.set_brush(-1)
    assert v.brush == 2
    v.plotter.close()
