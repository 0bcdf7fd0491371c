"""The viewer off screen, driven through the callbacks a user triggers (click, sphere-widget
interaction events, keys): live drag, coalescing, level and brush keys, in-place updates of only
the changed VTK rows, undo/redo, the upright camera, errors shown instead of raised."""

import re
import time

import numpy as np
import pytest
from scipy.sparse import csgraph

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


def _press(v, x, y):
    """A left click at window pixel (x, y), as VTK delivers it (press, then release)."""
    iren = v.plotter.iren.interactor
    iren.SetEventPosition(int(round(x)), int(round(y)))
    iren.InvokeEvent("LeftButtonPressEvent")
    iren.InvokeEvent("LeftButtonReleaseEvent")


def _nearest_camera(v, k=1):
    """The k vertices of the edited level nearest the camera (in front, so visible)."""
    X = v.editor.level_vertices(v.level)
    return np.argsort(np.linalg.norm(X - np.asarray(v.plotter.camera.position), axis=1))[:k]


def _click(v, vid):
    x, y, _ = v.display_positions([vid])[0]
    _press(v, x, y)


def _click_front(v):
    """Click the vertex of the edited level nearest the camera; return it (now picked)."""
    vid = int(_nearest_camera(v)[0])
    _click(v, vid)
    assert v.picked == vid
    return vid


def _segment_hits(origin, points, mesh):
    """(k,) float: for every segment origin → point, the fraction of it before it first crosses
    ``mesh`` (1.0: it reaches the point; Möller–Trumbore on the triangulated faces)."""
    T = mesh.triangulate()
    V = T.vertices[T.faces]
    e1, e2 = V[:, 1] - V[:, 0], V[:, 2] - V[:, 0]
    out = np.ones(len(points))
    for i, p in enumerate(points):
        d = p - origin
        h = np.cross(d, e2)
        a = np.einsum("ij,ij->i", e1, h)
        ok = np.abs(a) > 1e-14
        f = np.where(ok, 1.0 / np.where(ok, a, 1.0), 0.0)
        s = origin - V[:, 0]
        u = f * np.einsum("ij,ij->i", s, h)
        q = np.cross(s, e1)
        w = f * (q @ d)
        t = f * np.einsum("ij,ij->i", e2, q)
        hit = ok & (u >= 0) & (w >= 0) & (u + w <= 1) & (t > 0) & (t < 1)
        if hit.any():
            out[i] = t[hit].min()
    return out


def _pts(v):
    return np.array(v.fine_pd.GetPoints().GetData())


def _key(v, sym):
    """Press a key the way VTK does (the interactor's key symbol, then pyvista's dispatch)."""
    iren = v.plotter.iren
    iren.interactor.SetKeySym(sym)
    iren.key_press_event(None, None)


def test_click_and_p_pick_the_visible_vertex_under_the_mouse(viewer):
    v = viewer
    a, b = (int(i) for i in _nearest_camera(v, 2))
    _click(v, a)
    assert v.picked == a
    assert np.allclose(v.widget.GetCenter(), v.editor.level_vertices(0)[a])
    # p over another vertex picks it, and VTK's own p (which would also box the whole cage in
    # red) does not run: the character event is ours
    ren = v.plotter.renderer
    actors = ren.GetActors().GetNumberOfItems()
    x, y, _ = v.display_positions([b])[0]
    iren = v.plotter.iren.interactor
    iren.SetEventPosition(int(round(x)), int(round(y)))
    _key(v, "p")
    iren.SetKeyCode("p")
    iren.InvokeEvent("CharEvent")
    assert v.picked == b
    assert ren.GetActors().GetNumberOfItems() == actors
    # a click where no vertex is drawn picks nothing and says so
    _press(v, 1, 1)
    assert v.picked == b and "no visible vertex" in v.status


def test_a_click_never_picks_a_vertex_the_surface_hides():
    # a closed surface seen from outside: the vertex farthest from the camera is behind it
    ed = mr.Editor(mr.catmull_clark(mr.shapes.cube(), 3), levels=2)
    v = Viewer(ed, off_screen=True, window_size=(240, 200))
    try:
        X = ed.level_vertices(0)
        dist = np.linalg.norm(X - np.asarray(v.plotter.camera.position), axis=1)
        back = int(np.argmax(dist))
        x, y, _ = v.display_positions([back])[0]
        assert 0 <= x < 240 and 0 <= y < 200  # it projects inside the window, onto the front
        _press(v, x, y)
        assert v.picked != back
        assert v.picked is None or dist[v.picked] < dist[back] - 0.5 * ed.level_mesh(0).bbox_diagonal
        # a click at any vertex never picks one the fine surface hides (the segment from the
        # camera to it crosses the surface, by ray-triangle intersection), and a vertex well in
        # view picks itself
        seen = _segment_hits(np.asarray(v.plotter.camera.position), X, ed.fine)
        D = v.display_positions()
        got = [v.pick_at(D[vid, 0], D[vid, 1]) for vid in range(X.shape[0])]
        assert all(g is None or seen[g] >= 0.97 for g in got)
        assert all(g == vid for vid, g in enumerate(got) if seen[vid] >= 1.0)
        assert (seen < 0.9).sum() >= 8 and (seen >= 1.0).sum() >= 8  # both kinds were tried
    finally:
        v.plotter.close()


def test_drag_updates_the_fine_mesh_during_the_drag(viewer):
    v, ed = viewer, viewer.editor
    a = _click_front(v)
    start = np.array(ed.level_vertices(0)[a])
    before = _pts(v)
    seen = []
    for k in range(1, 6):
        v._on_drag(start + [0, 0, 0.05 * k])        # InteractionEvent, no release yet
        seen.append(_pts(v))
        np.testing.assert_array_equal(seen[-1], ed.level_vertices(ed.levels))
    assert not np.array_equal(seen[0], before)
    assert all(not np.array_equal(a, b) for a, b in zip(seen, seen[1:]))
    np.testing.assert_array_equal(ed.level_vertices(0)[a], start + [0, 0, 0.25])
    np.testing.assert_array_equal(v.cage_pd.points, ed.level_vertices(0))
    v._on_drag_end()
    assert len(v.drag_update_seconds) == 5
    # the whole drag is one undo step
    _key(v, "u")
    np.testing.assert_array_equal(_pts(v), before)
    np.testing.assert_array_equal(ed.level_vertices(0)[a], start)
    _key(v, "r")
    np.testing.assert_array_equal(ed.level_vertices(0)[a], start + [0, 0, 0.25])
    np.testing.assert_array_equal(_pts(v), ed.level_vertices(ed.levels))


def test_slow_updates_are_coalesced_to_the_latest_position(viewer, monkeypatch):
    monkeypatch.setattr(mr.viewer, "SETTLE_SECONDS", 100.0)  # (a slow frame's wait outlasts the test)
    v, ed = viewer, viewer.editor
    v.coalesce = True
    a = _click_front(v)
    start = np.array(ed.level_vertices(0)[a])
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
    np.testing.assert_array_equal(ed.level_vertices(0)[a], start + [0, 0, 0.5])
    np.testing.assert_array_equal(_pts(v), ed.level_vertices(ed.levels))
    # the timer applies a pending position once the cost has elapsed
    v._last_cost = 0.0
    v._pending = start
    v._on_timer()
    np.testing.assert_array_equal(ed.level_vertices(0)[a], start)


def test_a_slow_render_is_coalesced_and_vtk_does_not_render_every_mouse_move(viewer, monkeypatch):
    # without a GPU a million-quad frame takes a second to draw, its update 20-100 ms: the render
    # must count, and VTK's own render after every mouse move of the widget must not happen (off
    # screen the interactor never renders; tests/test_viewer_window.py counts a window's renders)
    monkeypatch.setattr(mr.viewer, "SETTLE_SECONDS", 100.0)
    v, ed = viewer, viewer.editor
    v.coalesce = True
    a = _click_front(v)
    start = np.array(ed.level_vertices(0)[a])
    renders = []
    slow = v.plotter.render

    def slow_render():
        time.sleep(0.05)                             # 3 frames of 60 Hz: a slow render
        renders.append(1)
        slow()

    monkeypatch.setattr(v.plotter, "render", slow_render)
    iren = v.plotter.iren.interactor
    v.widget.InvokeEvent("StartInteractionEvent")    # the grab
    assert not iren.GetEnableRender()                # the drag's frames render themselves
    v._on_drag(start + [0, 0, 0.1])
    assert len(v.drag_update_seconds) == 1 and len(renders) == 1
    assert v.drag_render_seconds[-1] >= 0.05 and v._last_cost > mr.viewer.FRAME_SECONDS
    for k in range(2, 6):                            # they arrive while the slow frame settles
        v._on_drag(start + [0, 0, 0.1 * k])
        iren.Render()                                # what vtkSphereWidget does after each move
    assert len(v.drag_update_seconds) == 1 and len(renders) == 1  # remembered, nothing drawn
    v._on_drag_end()                                 # the release applies the latest one
    assert len(v.drag_update_seconds) == 2 and len(renders) == 2
    assert iren.GetEnableRender()
    np.testing.assert_array_equal(ed.level_vertices(0)[a], start + [0, 0, 0.5])
    assert "render" in v.status


def test_a_slowly_rendering_mesh_is_drawn_at_a_coarser_level_while_it_moves(viewer):
    v, ed = viewer, viewer.editor
    a = _click_front(v)
    start = np.array(ed.level_vertices(0)[a])
    v.full_render_seconds = 0.05                     # fast enough: the fine mesh is drawn
    v.widget.InvokeEvent("StartInteractionEvent")
    assert v.preview_level is None
    v._on_drag_end()
    v.full_render_seconds = 10.0                     # 10 s a frame: level 1 is 4x and level 0 16x cheaper
    v.widget.InvokeEvent("StartInteractionEvent")    # the grab
    assert v.preview_level == 0
    shown = v._previews[0]
    assert shown.actor.GetVisibility() and not v.fine_actor.GetVisibility()
    for k in (1, 2, 3):
        v._on_drag(start + [0, 0, 0.1 * k])
        # the preview is exactly its level, highlight included; the hidden fine mesh is kept too
        np.testing.assert_array_equal(shown.pts, ed.level_vertices(0))
        np.testing.assert_array_equal(_pts(v), ed.level_vertices(ed.levels))
    moved = np.flatnonzero(np.any(ed.level_vertices(0) != v._level_start[0], axis=1))
    np.testing.assert_array_equal(np.flatnonzero(np.asarray(shown.hl)), moved)
    np.testing.assert_allclose(shown.nrm, mr.geometry.vertex_normals(ed.level_mesh(0)), atol=1e-12)
    v._on_drag_end()                                 # the release draws the fine mesh again
    assert v.preview_level is None and v.fine_actor.GetVisibility() and not shown.actor.GetVisibility()
    # a camera turn draws the preview too, and its end the fine mesh
    style = v.plotter.iren.interactor.GetInteractorStyle()
    style.InvokeEvent("StartInteractionEvent")
    assert v.preview_level == 0 and not v.fine_actor.GetVisibility()
    style.InvokeEvent("EndInteractionEvent")
    assert v.preview_level is None and v.fine_actor.GetVisibility()
    # an undo keeps the hidden preview current
    _key(v, "u")
    np.testing.assert_array_equal(shown.pts, ed.level_vertices(0))
    # never coarser than the edited level, and none at the fine level
    v.set_level(1)
    v.full_render_seconds = 10.0
    v._begin_preview()
    assert v.preview_level == 1
    v._end_preview()
    v.set_level(2)
    v._begin_preview()
    assert v.preview_level is None


def test_a_wheel_zoom_of_a_slow_mesh_stays_at_the_preview_until_the_wheel_is_still(viewer, monkeypatch):
    """Each wheel notch is an interaction of the interactor style: a slow fine mesh drew a
    preview frame and then the whole mesh again, for every notch. Now the notches draw the
    preview (VTK's own renders off), and the whole mesh is drawn once the wheel is still."""
    v = viewer
    iren = v.plotter.iren.interactor
    drawn = []  # the level every render of the viewer drew (None: the fine mesh)
    render = v.plotter.render

    def recorded():
        drawn.append(v.preview_level)
        render()

    monkeypatch.setattr(v.plotter, "render", recorded)
    v.full_render_seconds = 0.05                      # a fast mesh: VTK zooms and draws as always
    distance = v.plotter.camera.distance
    iren.InvokeEvent("MouseWheelForwardEvent")
    assert v.plotter.camera.distance < distance       # (the style zoomed)
    assert v._wheel_idle_at is None and v.preview_level is None and iren.GetEnableRender() and not drawn
    v.full_render_seconds = 10.0                      # a slow one: five notches
    drawn.clear()
    distance = v.plotter.camera.distance
    for _ in range(5):
        iren.InvokeEvent("MouseWheelForwardEvent")
    assert v.plotter.camera.distance < distance
    assert v.preview_level == 0 and not v.fine_actor.GetVisibility() and not iren.GetEnableRender()
    assert 1 <= len(drawn) <= 5 and all(level == 0 for level in drawn)  # previews only
    v._on_timer()                                     # the wheel is not still yet: nothing changes
    assert v.preview_level == 0
    v._wheel_idle_at = time.perf_counter() - 1.0      # (WHEEL_SETTLE_SECONDS have passed)
    v._on_timer()
    assert v.preview_level is None and v.fine_actor.GetVisibility() and iren.GetEnableRender()
    assert drawn[-1] is None and drawn.count(None) == 1  # the whole mesh once, at the end
    # a backward notch, and a drag started before the wheel is still keeps its own preview
    iren.InvokeEvent("MouseWheelBackwardEvent")
    assert v.preview_level == 0
    a = _click_front(v)
    v.widget.InvokeEvent("StartInteractionEvent")     # the grab
    v._wheel_idle_at = time.perf_counter() - 1.0
    v._on_timer()
    assert v.preview_level == 0 and not iren.GetEnableRender()  # still the drag's
    v._on_drag(np.array(v.editor.level_vertices(0)[a]) + [0, 0, 0.1])
    v._on_drag_end()
    assert v.preview_level is None and iren.GetEnableRender() and v.fine_actor.GetVisibility()


def test_a_large_level_draws_its_cage_around_the_pick_only(viewer, monkeypatch):
    monkeypatch.setattr(mr.viewer, "CAGE_LIMIT", 100)  # (the torus's level 1 has 192 vertices)
    monkeypatch.setattr(mr.viewer, "CAGE_RINGS", 2)
    v, ed = viewer, viewer.editor
    v.set_level(0)
    assert v.cage_pd.n_points == ed.level_vertices(0).shape[0]  # 48: the whole level
    v.set_level(1)
    assert v.cage_pd.n_points == 0                    # nothing drawn before a pick
    a = _click_front(v)                               # a click on the surface still picks
    mesh = ed.level_mesh(1)
    d = csgraph.dijkstra(mesh.adjacency, indices=a, unweighted=True)
    faces = mesh.faces                                # (all quads)
    inside = np.all(d[faces] <= 2, axis=1)
    ids = np.unique(faces[inside])
    np.testing.assert_array_equal(v._cage_ids, ids)
    assert v.cage_pd.n_cells == inside.sum()
    np.testing.assert_array_equal(v.cage_pd.points, ed.level_vertices(1)[ids])
    # a drag moves the drawn patch with the level, rows outside it are skipped
    v.coalesce = False
    v._on_drag(np.array(ed.level_vertices(1)[a]) + [0, 0, 0.2])
    v.set_brush(3)                                    # a wider brush draws more rings
    v._on_drag(np.array(ed.level_vertices(1)[a]) + [0, 0, 0.1])
    wider = np.unique(faces[np.all(d[faces] <= 4, axis=1)])
    np.testing.assert_array_equal(v._cage_ids, wider)
    np.testing.assert_array_equal(v.cage_pd.points, ed.level_vertices(1)[wider])
    _key(v, "u")
    np.testing.assert_array_equal(v.cage_pd.points, ed.level_vertices(1)[wider])


@pytest.mark.parametrize("key", ["bracketright", "bracketleft"])
def test_a_level_key_during_a_drag_ends_it(viewer, key):
    # the widget switched off mid-drag sends no EndInteractionEvent: renders and the fine mesh
    # must come back anyway (they stayed off: the window froze, the preview stayed drawn)
    v, ed = viewer, viewer.editor
    v.set_level(1)
    a = _click_front(v)
    v.full_render_seconds = 10.0                     # a slow fine mesh: the drag draws a preview
    v.widget.InvokeEvent("StartInteractionEvent")
    iren = v.plotter.iren.interactor
    assert not iren.GetEnableRender() and v.preview_level is not None
    v._on_drag(np.array(ed.level_vertices(1)[a]) + [0, 0, 0.1])
    _key(v, key)                                     # still holding the button
    assert iren.GetEnableRender() and v.preview_level is None and v.fine_actor.GetVisibility()
    assert v._grab is None and v.picked is None
    np.testing.assert_array_equal(_pts(v), ed.level_vertices(ed.levels))


def test_the_render_time_of_the_whole_fine_mesh_is_measured(viewer):
    v = viewer
    v.plotter.ren_win.Render()
    assert v.full_render_seconds > 0
    v.full_render_seconds = 10.0
    v._begin_preview()
    v.plotter.ren_win.Render()                       # a preview's render is not the fine mesh's
    assert v.full_render_seconds == 10.0
    v._end_preview()
    v.plotter.ren_win.Render()
    assert v.full_render_seconds < 10.0


@pytest.mark.parametrize("level", [0, 2])
def test_update_writes_only_the_changed_rows(level):
    ed = mr.Editor(mr.catmull_clark(mr.shapes.torus(24, 16), 2), levels=2)
    v = Viewer(ed, off_screen=True, window_size=(120, 100), level=level)
    v.coalesce = False
    try:
        a = _click_front(v)
        # poison every VTK row: the rows an update does not write keep the poison bit for bit
        v._fine_pts[:] = 7.0
        v._fine_hl[:] = 0.5
        v._on_drag(np.array(ed.level_vertices(level)[a]) + [0, 0.1, 0])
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
    a = _click_front(v)
    p = np.array(ed.level_vertices(1)[a]) + [0, 0, 0.05]
    v._on_drag(p)
    v._on_drag_end()
    assert ed.last_edit.level == 1
    np.testing.assert_allclose(ed.level_vertices(1)[a], p, atol=1e-12)  # through the details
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
    a = _click_front(v)
    before = np.array(ed.level_vertices(0))
    v._on_drag(before[a] + [0, 0, 0.1])
    v._on_drag_end()
    moved = np.flatnonzero(np.any(ed.level_vertices(0) != before, axis=1))
    assert moved.size > 5 and a in moved
    np.testing.assert_allclose(ed.level_vertices(0)[a], before[a] + [0, 0, 0.1], atol=1e-15)
    for _ in range(5):
        _key(v, "minus")
    assert v.brush == 1


def test_user_errors_show_in_the_status_and_leave_the_editor(viewer):
    v, ed = viewer, viewer.editor
    a = _click_front(v)
    before = np.array(ed.level_vertices(ed.levels))
    v._on_drag([np.nan, 0.0, 0.0])                     # a NaN from the widget
    assert "error:" in v.status
    np.testing.assert_array_equal(ed.level_vertices(ed.levels), before)
    assert not ed.can_undo
    v._on_drag(np.array(ed.level_vertices(0)[a]) + [0, 0, 0.1])  # the next event works again
    assert "error:" not in v.status and ed.can_undo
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
    # a pair is written whole or not at all: both destinations are checked before either is written
    (tmp_path / "d.ply").mkdir()
    for session, mesh, msg in ((tmp_path / "w.npz", tmp_path / "w.xyz", "unsupported mesh format"),
                               (tmp_path / "w.npz", tmp_path / "no" / "w.ply", "does not exist"),
                               (tmp_path / "no" / "w.npz", tmp_path / "w.ply", "does not exist"),
                               (tmp_path / "w.npz", tmp_path / "d.ply", "it is a folder")):
        with pytest.raises(mr.MeshFileError, match=msg):
            v.save(session, mesh)
        assert not (tmp_path / "w.npz").exists() and not (tmp_path / "w.ply").exists()


def test_display_positions_refuse_ids_that_are_not_vertices_of_the_level(viewer):
    n = viewer.editor.level_vertices(viewer.level).shape[0]
    for bad, msg in (([n], f"id {n} is out of range 0..{n - 1}"), ([-1], "id -1 is out of range"),
                     ("a", "integers"), ([[0]], "1-D"), ([1.5], "integers")):
        with pytest.raises(mr.ParameterError, match=msg):
            viewer.display_positions(bad)
    assert viewer.display_positions([0, n - 1]).shape == (2, 3)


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


def test_the_camera_guess_is_y_up_unless_the_model_stands_along_z_and_up_overrides():
    # pymeshlab's cow: y-up, longer along z than it is tall (but not twice)
    assert upright_view(np.array([[0, 0, 0], [0.33, 0.61, 1.0]]))[0].tolist() == [0.0, 1.0, 0.0]
    assert upright_view(np.array([[0, 0, 0], [1, 1, 2.5]]))[0].tolist() == [0.0, 0.0, 1.0]
    for axis in "xyz":
        up, d = upright_view(np.zeros((1, 3)), up=axis)
        assert up["xyz".index(axis)] == 1.0 and abs(d @ up) < 0.5
    with pytest.raises(mr.ParameterError, match="up"):
        upright_view(np.zeros((1, 3)), up="w")
    ed = mr.Editor(mr.catmull_clark(mr.shapes.torus(8, 6), 1), levels=1)
    v = Viewer(ed, off_screen=True, window_size=(120, 100), up="z")
    try:
        np.testing.assert_allclose(v.plotter.camera.up, [0, 0, 1], atol=1e-9)
        v.plotter.camera.azimuth = 70.0                  # the user turns the camera; v resets it
        _key(v, "v")
        np.testing.assert_allclose(v.plotter.camera.up, [0, 0, 1], atol=1e-9)
    finally:
        v.plotter.close()


def test_save_says_where_highlight_off_keeps_the_colour_and_a_level_change_clears_the_timing(viewer, tmp_path,
                                                                                               monkeypatch):
    v = viewer
    monkeypatch.chdir(tmp_path)
    _key(v, "s")
    assert (tmp_path / "mr_session.npz").is_file() and (tmp_path / "mr_edited.ply").is_file()
    assert f"saved {tmp_path / 'mr_session.npz'}" in v.status
    _key(v, "h")
    assert not v.fine_actor.mapper.GetScalarVisibility()
    np.testing.assert_allclose(pv.Color(v.fine_actor.prop.color).float_rgb, pv.Color("#d8c9a8").float_rgb, atol=1e-6)
    a = _click_front(v)
    v._on_drag(np.array(v.editor.level_vertices(0)[a]) + [0, 0, 0.05])
    assert "update" in v.status
    _key(v, "bracketright")
    assert "update" not in v.status


def test_no_display_is_a_clear_error(monkeypatch):
    from mr.viewer import check_display

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    with pytest.raises(mr.MeshError, match="screenshot"):
        check_display()
    from mr.cli import main

    assert main(["view", str(mr.datasets.data_path("bunny_base.ply"))]) == 2


@pytest.mark.parametrize("args, match", [
    (["--screenshot", "shot.txt"], "suffix must be one of .png"),
    (["--screenshot", "noext"], "suffix must be one of .png"),
    (["--screenshot", "/no/such/folder/x.png"], "folder /no/such/folder does not exist"),
    (["--level", "5", "--screenshot", "a.png"], r"level must be an integer in 0\.\.2, got 5"),
    (["--brush", "0", "--screenshot", "a.png"], "brush radius"),
])
def test_cli_view_refuses_bad_options_before_reading_the_mesh(tmp_path, capsys, args, match):
    from mr.cli import main

    missing = tmp_path / "not_there.ply"  # never read: the options are refused first
    assert main(["view", str(missing), "--levels", "2"] + args) == 2  # (a second --levels wins)
    err = capsys.readouterr().err
    assert re.search(match, err) and "not_there" not in err


def test_cli_view_refuses_a_non_positive_levels_when_it_parses_it(tmp_path, capsys):
    from mr.cli import main

    with pytest.raises(SystemExit) as exit_:
        main(["view", str(tmp_path / "not_there.ply"), "--levels", "-1", "--screenshot", "a.png"])
    assert exit_.value.code == 2 and "--levels: must be a positive integer or max, got '-1'" in capsys.readouterr().err


def test_screenshot_refuses_a_format_it_cannot_write(viewer, tmp_path):
    with pytest.raises(mr.MeshFileError, match="suffix"):
        viewer.screenshot(tmp_path / "v.txt")


def test_screenshot_suffix_in_upper_case(viewer, tmp_path):
    # (pyvista knows only lower-case suffixes; the check accepted .PNG, then pyvista raised)
    img = viewer.screenshot(tmp_path / "v.PNG")
    assert img.ndim == 3 and (tmp_path / "v.PNG").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["v.PNG"]  # no temporary left


def test_cli_levels_max(tmp_path, capsys):
    from mr.cli import main

    src = tmp_path / "t.ply"
    mr.write_mesh(src, mr.catmull_clark(mr.shapes.torus(6, 4), 2))
    assert main(["edit", str(src), str(tmp_path / "o.ply"), "--levels", "max", "--move", "3", "0", "0", "0.01"]) == 0
    assert main(["view", str(src), "--levels", "max", "--level", "2", "--screenshot", str(tmp_path / "v.png")]) == 0
    assert main(["view", str(src), "--levels", "max", "--level", "3", "--screenshot", str(tmp_path / "w.png")]) == 2
    assert "level must be an integer in 0..2, got 3" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["edit", str(src), str(tmp_path / "o.ply"), "--levels", "abc"])


def test_the_help_is_set_in_a_font_whose_brackets_read_as_brackets(viewer):
    # (VTK's default Arial draws "]" like ")" at the help's size: a user would press the wrong key)
    help_actor = viewer.plotter.actors["help"]
    assert help_actor.GetTextProperty().GetFontFamilyAsString() == "Courier"
    text = help_actor.GetText(0)  # (a corner annotation: lower left)
    assert "]/PageUp" in text and "[/PageDown" in text


def test_the_dragged_vertex_stays_under_the_mouse(viewer):
    # VTK's sphere widget moves at the focal point's depth: a vertex nearer the camera ran ahead
    # of the cursor (11 % on the bunny). The viewer unprojects the mouse at the vertex's depth.
    v = viewer
    a = int(_nearest_camera(v)[0])
    v.pick(a)
    X0 = np.array(v.editor.level_vertices(0)[a])
    d0 = v._to_display(X0[None])[0]
    np.testing.assert_allclose(v._to_world(d0[0], d0[1], d0[2]), X0, atol=1e-9 * v.editor.fine.bbox_diagonal)
    iren = v.plotter.iren.interactor
    x0, y0 = int(round(d0[0])), int(round(d0[1]))
    iren.SetEventPosition(x0, y0)
    v.widget.InvokeEvent("StartInteractionEvent")        # the grab
    for dx, dy in ((5, 0), (12, -7), (20, -15)):
        iren.SetEventPosition(x0 + dx, y0 + dy)
        v._on_widget_move(np.zeros(3))                    # (whatever the widget computed)
        d = v._to_display(np.array(v.editor.level_vertices(0)[a])[None])[0]
        assert abs(d[0] - (d0[0] + dx)) < 1e-6 and abs(d[1] - (d0[1] + dy)) < 1e-6  # under the mouse
        assert abs(d[2] - d0[2]) < 1e-9                   # at the grabbed depth
        np.testing.assert_allclose(v.widget.GetCenter(), v.editor.level_vertices(0)[a])
    v._on_drag_end()
    assert v._grab is None and v.editor.can_undo


def test_a_right_drag_does_not_scale_the_sphere(viewer):
    # (vtkSphereWidget scales on a right drag, through the events that move the vertex)
    viewer.pick(int(_nearest_camera(viewer)[0]))
    assert not viewer.widget.GetScale()


def test_brush_minus_at_one_stays_at_one_and_vtk_keys_do_nothing(viewer):
    v = viewer
    v.set_brush(1)
    iren = v.plotter.iren.interactor
    iren.SetKeySym("minus")
    iren.InvokeEvent("KeyPressEvent")
    assert v.brush == 1 and "error" not in v.status
    def representations():
        return [a.GetProperty().GetRepresentation() for a in v.plotter.renderer.actors.values()
                if hasattr(a.GetProperty(), "GetRepresentation")]  # (3-D actors: text has none)

    reps = representations()
    assert reps
    for key in ("w", "e", "3", "j", "f"):                 # VTK's own keys: wireframe, exit, stereo, ...
        iren.SetKeySym(key)
        iren.SetKeyCode(key)
        iren.InvokeEvent("CharEvent")
    assert representations() == reps
    assert v.plotter.iren is not None and v.plotter.render_window is not None  # (e would have closed it)


def test_drag_positions_and_window_sizes_are_checked(viewer):
    v = viewer
    v.pick(3)
    before = v.editor.level_vertices(0).copy()
    for position in (None, "abc", [1j, 0, 0], [None, 0, 0]):
        with pytest.raises(mr.ParameterError, match=r"drag_to position \(a \(3,\) vector\) must be real numbers"):
            v.drag_to(position)
    with pytest.raises(mr.ParameterError, match=r"drag_to position must be a real \(3,\) vector, got shape \(2,\)"):
        v.drag_to([1.0, 2.0])
    assert np.array_equal(v.editor.level_vertices(0), before)
    for size, message in (("ab", "window_size must be"), ((0, 0), "width .* got 0"), ((-5, 10), "got -5"),
                          ((640, 2.5), "height .* got 2.5")):
        with pytest.raises(mr.ParameterError, match=message):
            Viewer(v.editor, off_screen=True, window_size=size)


def test_cli_view_refuses_an_empty_screenshot_path(capsys):
    from mr.cli import main

    assert main(["view", str(mr.datasets.data_path("bunny_semiregular.ply")), "--screenshot", ""]) == 2
    assert "cannot write a screenshot to '': the path is empty" in capsys.readouterr().err
