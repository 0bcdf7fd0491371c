"""Interactive pyvista viewer for the :class:`~mr.Editor`: pick a control vertex, drag it, live.

The window shows the fine mesh and the control cage of the *edited level* (level 0 is the smooth
coarse mesh of Figure 13, level L the fine mesh; docs/design.md §7). Left-click a cage vertex
(or hover it and press ``p``) to pick it: the vertex drawn nearest the mouse among those the mesh
does not hide (:meth:`Viewer.pick_at`). A sphere appears on it, and dragging the sphere moves the
vertex -- or, with a brush radius above 1, its neighbourhood (:meth:`mr.Editor.move_region`) --
while the fine mesh follows the mouse.

Keys
----
=====================  ==========================================================
left click / ``p``     pick the cage vertex under the mouse
drag the sphere        move the picked vertex (or the brush region) live
``]`` / PageUp         edit one level finer (the cage becomes that level's mesh)
``[`` / PageDown       edit one level coarser
``+`` / ``=``          brush radius + 1 ring;  ``-``: radius − 1 (1 = single vertex)
``u`` / ``r``          undo / redo the last drag (a whole drag is one step)
``c``                  show or hide the cage
``h``                  colour the moved fine vertices or not
``s``                  save the session (``mr_session.npz``) and mesh (``mr_edited.ply``) in the
                       current directory, replacing earlier saves (the status line says where)
``v``                  reset the camera to the upright view
``q``                  close
=====================  ==========================================================

The vertex stays under the mouse. VTK's sphere widget moves by the mouse's motion unprojected
at the depth of the camera's focal point (``vtkSphereWidget::OnMouseMove``), so a vertex in
front of it ran ahead of the cursor (11 % on the near side of the bunny) and one behind it
lagged; :meth:`Viewer._on_widget_move` replaces that position by the motion unprojected at the
depth of the vertex where it was grabbed, and puts the sphere there.

Live drag and coalescing. The sphere widget's ``InteractionEvent`` (every mouse move of a drag)
calls :meth:`Viewer._on_drag`. It stores the position as *pending*; a *frame* -- the update and
its render -- runs at once unless the previous frame took longer than :data:`FRAME_SECONDS` and
less than its cost (at most :data:`SETTLE_SECONDS`) has passed since it ended. Then the event is
only remembered, so events queued during a slow frame are drained for free and the viewer never
falls behind the mouse. The render counts: on a machine without a GPU a million-quad mesh takes
about a second to draw, against 20-100 ms for its update, and VTK's own render after every
mouse move (``vtkSphereWidget::OnMouseMove`` calls the interactor's ``Render``) put the window
seconds behind the mouse. So during a drag the interactor's renders are switched off
(``EnableRenderOff``) and the viewer renders each frame itself. The latest pending position is
always applied: by the next event, by a repeating VTK timer (every :data:`TIMER_MS` ms while the
window is open) and at the ``EndInteractionEvent`` (release).

A mesh too large to render quickly is drawn coarser while it moves. When the whole fine mesh
took longer than :data:`PREVIEW_SECONDS` to render (the last such render is timed), a drag or a
camera turn shows instead the finest level of the editor expected to render within that time,
never coarser than the edited level, and the release draws the fine mesh again. A mouse-wheel
zoom keeps the preview until the wheel has been still for :data:`WHEEL_SETTLE_SECONDS` after
its last frame, then draws the fine mesh once: every notch is an interaction of its own, and
the style drew each as a preview frame and then the whole mesh (five quick notches on the
1.2M-quad bunny here: five preview and five whole frames, 6.4 s with whole frames of 0.9-1.1 s;
now three preview frames and one whole frame, 2.9 s with whole frames of 1.3-1.4 s). The editor
keeps every level's positions, so the preview is exact, not a decimation. On this project's
2-core machine without a GPU (Mesa's llvmpipe) the 1.2M-quad bunny takes 1.1-2.3 s a frame and
its level 3 (76,800 quads, the level chosen) 0.3-0.4 s, so a level-0 drag follows the mouse at
about 1.5 frames a second instead of falling seconds behind. (The face count overestimates the
saving: level 2, a quarter of the faces, still takes 0.22-0.24 s.) With a GPU the fine mesh
renders within the limit and is drawn throughout.

A level of more than :data:`CAGE_LIMIT` vertices draws its cage only around the picked vertex
(the brush and :data:`CAGE_RINGS` rings more): the 1.2M-vertex fine level's points and edges took
18 s a frame here, its surface alone 1.1-1.3 s. A click on the surface picks there as anywhere.

Each update (:meth:`Viewer._apply`) writes only the rows the editor reports as changed
(:attr:`mr.editor.EditResult.changed_levels`): the fine points, their highlight scalar, the vertex
normals of the faces around them and the cage points, in place in the VTK arrays, which are
then marked Modified. No per-update work in Python is proportional to the mesh.
:attr:`Viewer.drag_update_seconds` records the cost of every update (editor call + array writes,
rendering excluded); :func:`drag_update_times` measures it off screen for a benchmark.

Every interaction is a method (:meth:`Viewer.pick`, :meth:`Viewer.drag_to`,
:meth:`Viewer.level_up`, ...), and the pyvista callbacks call exactly these methods, so tests
drive the viewer off screen through the same code path a user triggers.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from scipy.sparse import csgraph

from .errors import MeshError
from ._core.rows import put_rows, take_rows
from ._core.validation import as_ids
from .geometry import VertexNormals, unit_normals

__all__ = ["Viewer", "view", "drag_update_times", "upright_view", "check_display"]

FRAME_SECONDS = 1 / 60
"""A drag frame (update and render) slower than this is coalesced: events arriving during its
cost are only remembered."""
PREVIEW_SECONDS = 0.1
"""While a drag or a camera turn goes on, a fine mesh whose last whole render took longer than
this is drawn at the finest coarser level expected to render within it (render time taken as
proportional to the faces), and never coarser than the edited level; the whole mesh is drawn
again at the release."""
SETTLE_SECONDS = 0.1
"""After a slow frame, the next waits this long at most (enough for the queued mouse events to
be drained), not the whole frame's cost again."""
TIMER_MS = 30
"""Period of the repeating VTK timer that applies a pending drag position (window only)."""
WHEEL_SETTLE_SECONDS = 0.3
"""A mouse-wheel zoom of a slowly rendering mesh shows the preview until the wheel has been
still this long, then draws the whole mesh once."""

SURFACE, MOVED = "#d8c9a8", "#e4572e"
"""Colours of the fine surface and of its moved vertices (the highlight)."""

PICK_PIXELS = 12
"""A click picks among the vertices drawn within this many pixels of the mouse."""

CAGE_LIMIT = 20_000
"""A level with more vertices than this is drawn as a cage only around the picked vertex
(:data:`CAGE_RINGS` rings beyond the brush): a million-vertex cage of points and edges took 18 s a
frame here without a GPU, the surface under it 1.3 s. A click on the surface still picks the
nearest vertex (picking reads the editor's positions, not the drawn points)."""
CAGE_RINGS = 6

HELP = ("click (or p) a blue vertex, drag the sphere;   ]/PageUp finer level,  [/PageDown coarser\n"
        "+/- brush radius;   u undo,  r redo,  c cage,  h highlight,  v view,  s save,  q quit")

# (keysyms, method name) -- VTK key symbols as X11 names them
KEYS = (
    (("bracketright", "Prior"), "level_up"),
    (("bracketleft", "Next"), "level_down"),
    (("plus", "equal", "KP_Add"), "brush_up"),
    (("minus", "underscore", "KP_Subtract"), "brush_down"),
    (("u",), "undo"),
    (("r",), "redo"),
    (("c",), "toggle_cage"),
    (("h",), "toggle_highlight"),
    (("s",), "save"),
)


SCREENSHOT_FORMATS = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")
"""The image formats a screenshot can be written in (pyvista's, by the file's suffix)."""


class _Surface:
    """A drawn surface: one level's mesh as a pyvista actor, whose point, highlight and normal
    rows an edit rewrites in place (:meth:`write`)."""

    def __init__(self, plotter, mesh, tol: float, start=None, visible: bool = True):
        # the positions the viewer started from, for the highlight
        self.X0 = np.array(mesh.vertices) if start is None else start
        self.tol = tol
        self.normals = VertexNormals(mesh)
        pd = mesh.to_pyvista()
        pd.point_data["changed"] = self._moved(mesh.vertices, self.X0)
        pd.point_data["Normals"] = unit_normals(self.normals.full(mesh.vertices))
        pd.point_data.active_normals_name = "Normals"
        self.actor = plotter.add_mesh(pd, scalars="changed", cmap=[SURFACE, MOVED], clim=[0, 1],
                                      show_scalar_bar=False, pickable=False, reset_camera=False,
                                      color=SURFACE,  # (the colour with the highlight off)
                                      render=False)   # (a window would draw everything at once)
        self.actor.prop.interpolation = "gouraud"
        self.actor.SetVisibility(visible)
        self.pd = self.actor.mapper.dataset  # the dataset drawn (add_mesh may copy)
        self.pts = self.pd.points            # views of the VTK arrays, kept
        self.hl = self.pd.point_data["changed"]
        self.nrm = self.pd.point_data["Normals"]

    def _moved(self, X, X0):
        """(n,) float: 1 where ``X`` differs from ``X0`` by more than the tolerance, else 0."""
        D = X - X0
        return (np.einsum("ij,ij->i", D, D) > self.tol ** 2).astype(float)

    def write(self, X, rows) -> None:
        """Rows ``rows`` of the positions ``X`` (the whole level), their highlight and the
        normals around them, into the VTK arrays."""
        if not rows.size:
            return
        Xr = take_rows(X, rows)
        put_rows(self.pts, rows, Xr)
        Xr -= take_rows(self.X0, rows)  # (in place: Xr is a gathered copy)
        self.hl[rows] = self._moved(Xr, 0.0)
        around, sums = self.normals.update(X, rows)
        put_rows(self.nrm, around, unit_normals(sums))
        self.pd.GetPoints().Modified()
        self.pd.GetPointData().GetArray("changed").Modified()
        self.pd.GetPointData().GetArray("Normals").Modified()


def _ring_patch(mesh, X, vertex: int, rings: int):
    """The faces of ``mesh`` whose corners all lie within ``rings`` rings of ``vertex``, as a
    small polydata: ``(ids, polydata)``, ``ids`` the (k,) sorted vertex ids of its points.

    Work proportional to the patch, but for the ring search's distance array (scipy's
    ``dijkstra`` with ``limit`` explores only the patch but returns a distance per vertex).
    """
    from ._core.sparse import segment_positions
    from .mesh import Mesh

    d = csgraph.dijkstra(mesh.adjacency, indices=vertex, limit=rings + 0.5, unweighted=True)
    near = np.flatnonzero(np.isfinite(d))
    VF = mesh.vertex_face_incidence
    faces = np.unique(VF.indices[segment_positions(VF.indptr, near)])
    offsets = mesh.face_offsets
    corners = mesh.face_indices[segment_positions(offsets, faces)]
    sizes = offsets[faces + 1] - offsets[faces]
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.intp)
    inside = near[np.minimum(np.searchsorted(near, corners), near.size - 1)] == corners
    whole = np.logical_and.reduceat(inside, starts) if faces.size else np.zeros(0, bool)
    kept = corners[np.repeat(whole, sizes)]
    ids = np.union1d(kept, [vertex])
    patch = Mesh.from_flat(np.asarray(X)[ids], np.searchsorted(ids, kept),
                           np.concatenate([[0], np.cumsum(sizes[whole])]), validate=False)
    return ids, patch.to_pyvista()


def check_screenshot_path(path) -> Path:
    """``path`` as a Path if a screenshot can be written there (its suffix and its folder),
    checked before anything is built or rendered.

    Raises
    ------
    MeshFileError
        Naming the path and what is wrong with it.

    Examples
    --------
    >>> check_screenshot_path("shot.png").name
    'shot.png'
    >>> check_screenshot_path("shot.txt")
    Traceback (most recent call last):
    ...
    mr.errors.MeshFileError: cannot write a screenshot to shot.txt: the suffix must be one of .png .jpg .jpeg .bmp .tif .tiff
    """
    from .errors import MeshFileError

    if not str(path):
        raise MeshFileError("cannot write a screenshot to '': the path is empty")
    out = Path(path)
    if out.suffix.lower() not in SCREENSHOT_FORMATS:
        raise MeshFileError(f"cannot write a screenshot to {out}: the suffix must be one of {' '.join(SCREENSHOT_FORMATS)}")
    from ._core.files import check_destination

    check_destination(out, "screenshot")  # (a folder of that name, or no folder to write it in)
    return out


def check_start(level, brush, levels: int) -> tuple[int, int]:
    """The viewer's first edited ``level`` (0 … ``levels``) and ``brush`` radius (rings, ≥ 1),
    checked (before an editor is built from a mesh, and by ``mr view`` before it reads one).

    Examples
    --------
    >>> check_start(1, 2, levels=2)
    (1, 2)
    """
    from ._core.validation import check_int

    return (check_int(level, "level", 0, levels),
            check_int(brush, "brush radius (rings, 1 = the picked vertex alone)", 1))


def check_window_size(size) -> tuple[int, int]:
    """``size`` as a (width, height) pair of positive pixel counts, else ParameterError.

    Examples
    --------
    >>> check_window_size((640, 480))
    (640, 480)
    """
    from ._core.validation import check_int
    from .errors import ParameterError

    if isinstance(size, (str, bytes)) or not hasattr(size, "__len__") or len(size) != 2:
        raise ParameterError(f"window_size must be (width, height) in pixels, got {size!r}")
    return (check_int(size[0], "window_size width (pixels)", 1), check_int(size[1], "window_size height (pixels)", 1))


def check_display() -> None:
    """Raise :class:`~mr.MeshError` if there is no display to open a window on (Linux without
    ``DISPLAY`` or ``WAYLAND_DISPLAY``), instead of VTK's warnings and a window that never opens.

    Examples
    --------
    >>> import os
    >>> if os.environ.get("DISPLAY"): check_display()
    """
    import os
    import sys

    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise MeshError("no display to open the viewer window on (DISPLAY is not set): render off screen "
                        "instead (mr view ... --screenshot out.png, or mr.view(editor, off_screen=True))")


def upright_view(points, up=None):
    """Camera view-up and viewing direction that show a mesh upright (pure data, no window).

    Scanned and modelled meshes (PLY, OBJ: the shipped bunny, pymeshlab's cow) are y-up by
    convention, so the up vector is +y unless the model is clearly standing along z: its z
    extent more than twice its x and y extents (a z-up tower; a y-up animal is long along z
    too, but not twice as long as it is tall). ``up`` overrides the guess. The camera looks
    from the front (+z for y-up, −y for z-up, +x for x-up), raised and turned a little.

    Parameters
    ----------
    points : (n, 3) float
    up : {"x", "y", "z"}, optional
        The model's up axis, if known.

    Returns
    -------
    view_up, direction : (3,) float
        The up vector and the unit vector from the focal point towards the camera.

    Examples
    --------
    >>> import mr
    >>> up, _ = upright_view(mr.datasets.load_data("bunny_semiregular").vertices)
    >>> up.tolist()
    [0.0, 1.0, 0.0]
    >>> upright_view(np.zeros((1, 3)), up="z")[0].tolist()
    [0.0, 0.0, 1.0]
    """
    from ._core.validation import check_choice

    if up is None:
        ext = np.ptp(np.asarray(points, float).reshape(-1, 3), axis=0)
        up = "z" if ext[2] > 2.0 * max(ext[0], ext[1]) else "y"
    axis = "xyz".index(check_choice(up, "up", ("x", "y", "z")))
    # (up, front, side) as axis indices and signs: a right-handed view for each up axis
    front, side = {0: ((2, 1.0), (1, 1.0)), 1: ((2, 1.0), (0, 1.0)), 2: ((1, -1.0), (0, 1.0))}[axis]
    u, f, sd = np.zeros(3), np.zeros(3), np.zeros(3)
    u[axis], f[front[0]], sd[side[0]] = 1.0, front[1], side[1]
    d = f + 0.35 * u + 0.45 * sd
    return u, d / np.linalg.norm(d)


class Viewer:
    """A pyvista plotter bound to an editor (the interactive Figure 13: drag C, see F').

    Parameters
    ----------
    editor : mr.Editor or Mesh
        The editor, or a fine mesh to build one from (``levels``; the build stages are printed
        to stderr with their elapsed time, as ``mr view`` does).
    off_screen : bool
        Render without a window (tests, screenshots).
    window_size : (int, int)
        Pixels.
    level : int
        The level edited first (0: the smooth coarse mesh).
    brush : int
        Brush radius in rings of the edited level (1: the picked vertex alone).
    levels : int
        Editor levels when ``editor`` is a Mesh.
    up : {"x", "y", "z"}, optional
        The model's up axis (default: guessed by :func:`upright_view`).

    Attributes
    ----------
    editor : mr.Editor
    plotter : pyvista.Plotter
    level : int
        The edited level; the cage shown is its mesh.
    brush : int
        Brush radius in rings (≥ 1).
    picked : int or None
        The picked vertex of the edited level.
    coalesce : bool
        Skip drag events that arrive while a slow update's cost has not elapsed (default True).
    drag_update_seconds : list of float
        Wall time of every update made by a drag: the editor call plus the VTK array writes,
        rendering excluded.
    drag_render_seconds : list of float
        Wall time of the render of every drag frame (in a window; off screen too).
    last_rows_written : int
        Fine-mesh point rows written by the last update.
    status : str
        The status line shown on screen (level, vertex count, brush, last update or error).

    Examples
    --------
    >>> import mr
    >>> v = Viewer(mr.Editor(mr.catmull_clark(mr.shapes.torus(6, 4)), levels=1), off_screen=True)
    >>> v.pick(3); v.drag_to([1.5, 0.0, 0.3])
    >>> v.editor.can_undo
    True
    >>> v.plotter.close()
    """

    def __init__(self, editor, off_screen: bool = False, window_size=(1000, 800), *, level: int = 0,
                 brush: int = 1, levels: int = 2, up=None):
        if off_screen:
            from .render import egl_without_display

            egl_without_display()
        else:
            check_display()
        import pyvista as pv

        from .mesh import Mesh

        given_mesh = isinstance(editor, Mesh)
        if not given_mesh and not all(hasattr(editor, a) for a in ("level_vertices", "level_mesh", "move_region")):
            raise MeshError(f"Viewer needs an mr.Editor (or a Mesh to build one from), got {type(editor).__name__}")
        level, brush = check_start(level, brush, levels if given_mesh else editor.levels)  # (before a build)
        window_size = check_window_size(window_size)
        if given_mesh:
            from .cli import progress_printer
            from .editor import Editor

            editor = Editor(editor, levels=levels, progress=progress_printer())
        self.editor = editor
        self.picked: int | None = None
        self.highlight = True
        self.coalesce = True
        self.drag_update_seconds: list[float] = []
        self.drag_render_seconds: list[float] = []
        self.last_rows_written = 0
        self.status = ""
        self._error = ""
        self._note = ""               # what the last action did (a save, a pick that found nothing)
        self._off_screen = bool(off_screen)
        self._update_shown = False    # the status shows the last update's cost (not after a level change)
        self._pending = None          # latest drag position not applied yet
        self._grab = None             # (vertex position, mouse x, y, display depth) where a drag started
        self._last_end = -np.inf      # perf_counter at the end of the last drag frame
        self._last_cost = 0.0         # its cost: update and render
        self._stroke = 0              # editor edits made by the current drag
        self._strokes: list[int] = []       # edits per drag, for undo
        self._redo_strokes: list[int] = []  # edits per undone drag, for redo
        self._timer = None
        self._wheel_idle_at = None    # a wheel zoom of a slow mesh: when the whole mesh is drawn again
        self._wheel_drawn = True      # the preview shows the last wheel notch

        ed = editor
        self.plotter = pv.Plotter(off_screen=off_screen, window_size=window_size)
        fine = ed.level_mesh(ed.levels)
        self._tol = 1e-12 * fine.bbox_diagonal
        self._fine = _Surface(self.plotter, fine, self._tol)
        self._fine0 = self._fine.X0
        self.fine_actor, self.fine_pd = self._fine.actor, self._fine.pd
        self._fine_pts, self._fine_hl, self._fine_nrm = self._fine.pts, self._fine.hl, self._fine.nrm
        self._level_faces = [ed.level_mesh(j).n_faces for j in range(ed.levels)] + [fine.n_faces]
        # every level's positions at the start, for a preview's highlight (a third of the fine's)
        self._level_start = [np.array(ed.level_vertices(j)) for j in range(ed.levels)] + [self._fine0]
        self._previews: dict[int, _Surface] = {}  # coarser levels drawn while a slow mesh moves
        self.preview_level: int | None = None     # the level drawn instead of the fine mesh now
        self.full_render_seconds = 0.0            # the last render of the whole fine mesh
        self._render_start = 0.0
        self.plotter.ren_win.AddObserver("StartEvent", self._on_render_start)
        self.plotter.ren_win.AddObserver("EndEvent", self._on_render_end)
        self.cage_pd = ed.level_mesh(int(level)).to_pyvista()
        self.cage_actor = self.plotter.add_mesh(self.cage_pd, style="wireframe", color="#1f4e9c", line_width=1.5,
                                                pickable=False, reset_camera=False)
        self.points_actor = self.plotter.add_mesh(self.cage_pd, style="points", color="#1f4e9c", point_size=8,
                                                  render_points_as_spheres=True, pickable=True, reset_camera=False)
        self.widget = None
        self.level = level
        self.brush = brush
        self._set_cage()
        self.plotter.add_text(HELP, font_size=10, position="lower_left", name="help",
                              font="courier")  # (arial draws ] like ) at this size: the keys must read right)
        self._status_actor = self.plotter.add_text("", font_size=10, position="upper_left", name="status")
        self._up = upright_view(self._fine0, up)
        self._bind_keys()
        self.reset_view()
        self._show_status()

    # ------------------------------------------------------------------ drawing a slow mesh
    def _on_render_start(self, *args):
        self._render_start = time.perf_counter()

    def _on_render_end(self, *args):
        if self.preview_level is None:
            self.full_render_seconds = time.perf_counter() - self._render_start

    def _preview_choice(self) -> int | None:
        """The level to draw during an interaction (None: the fine mesh; see PREVIEW_SECONDS)."""
        L = self.editor.levels
        if self.full_render_seconds <= PREVIEW_SECONDS or self.level >= L:
            return None
        per_face = self.full_render_seconds / self._level_faces[L]
        fits = [j for j in range(self.level, L) if per_face * self._level_faces[j] <= PREVIEW_SECONDS]
        return fits[-1] if fits else self.level

    def _begin_preview(self, *args):
        """An interaction starts: draw a coarser level instead of a fine mesh that renders slowly."""
        j = self._preview_choice()
        if j is None or j == self.preview_level:
            return
        if j not in self._previews:
            surface = _Surface(self.plotter, self.editor.level_mesh(j), self._tol, self._level_start[j], visible=False)
            surface.actor.mapper.SetScalarVisibility(self.highlight)
            self._previews[j] = surface
        self._hide_preview()
        self._previews[j].actor.SetVisibility(True)
        self.fine_actor.SetVisibility(False)
        self.preview_level = j

    def _end_preview(self, *args):
        """The interaction ended: the fine mesh is drawn again (by the render that follows);
        not within a wheel zoom, whose notches are each an interaction (:meth:`_wheel_done`)."""
        if self._wheel_idle_at is None:
            self._hide_preview()

    def _hide_preview(self):
        if self.preview_level is not None:
            self._previews[self.preview_level].actor.SetVisibility(False)
            self.fine_actor.SetVisibility(True)
            self.preview_level = None

    def _on_wheel(self, *args):
        """A wheel notch, before the interactor style zooms: a mesh that renders slowly is
        zoomed at its preview, the style's two renders of each notch (the zoom, then the
        interaction's end) switched off; :meth:`_on_wheel_zoomed` draws the notch."""
        if self._wheel_idle_at is None:
            if self._preview_choice() is None or self._grab is not None:
                return  # (a fast mesh: VTK draws the notch, as always)
            self._begin_preview()
            if self.plotter.iren is not None:
                self.plotter.iren.interactor.EnableRenderOff()
        self._wheel_idle_at = time.perf_counter() + WHEEL_SETTLE_SECONDS
        self._wheel_drawn = False

    def _on_wheel_zoomed(self, *args):
        """After the style zoomed: draw the preview now, unless the last preview frame is too
        recent (the repeating timer draws the latest zoom then: notches queued during a frame
        cost no frame each)."""
        if self._wheel_idle_at is not None and self._frame_due():
            self._wheel_frame()

    def _wheel_frame(self):
        """A frame of the wheel zoom: its render, coalesced like a drag's frames."""
        self._frame(update=False)
        self._wheel_drawn = True
        # still means still after this frame: the notches that came during it are queued yet
        self._wheel_idle_at = max(self._wheel_idle_at, self._last_end + WHEEL_SETTLE_SECONDS)

    def _wheel_done(self):
        """The wheel has been still for :data:`WHEEL_SETTLE_SECONDS`: the whole mesh, once
        (unless a drag began meanwhile: its release draws it)."""
        self._wheel_idle_at = None
        if self._grab is not None:
            return
        self._hide_preview()
        if self.plotter.iren is not None:
            self.plotter.iren.interactor.EnableRenderOn()
        self.plotter.render()

    # ------------------------------------------------------------------ setup helpers
    def _bind_keys(self):
        iren = self.plotter.iren
        if iren is None:
            return
        # pyvista binds + and - to point size and line width: the brush owns them here
        iren.clear_key_event_callbacks()
        iren.add_key_event("q", self.plotter._prep_for_close)
        # a left click picks (the sphere widget, of higher priority, takes the clicks on itself
        # and aborts the event); the camera still turns on a drag from the same press
        iren.add_observer("LeftButtonPressEvent", self._on_click)
        # a camera turn, pan or zoom of a slowly rendering mesh draws a coarser level meanwhile
        style = iren.interactor.GetInteractorStyle()
        if style is not None:
            style.AddObserver("StartInteractionEvent", self._begin_preview)
            style.AddObserver("EndInteractionEvent", self._end_preview)
        # a wheel zoom of such a mesh stays at the preview until the wheel is still: before
        # the style zooms (priority 1) the renders go off, after it (priority -1) one is drawn
        for event in ("MouseWheelForwardEvent", "MouseWheelBackwardEvent"):
            iren.interactor.AddObserver(event, self._on_wheel, 1.0)
            iren.interactor.AddObserver(event, self._on_wheel_zoomed, -1.0)
        owned = {"p", "v"}
        iren.add_key_event("p", self._key_pick)
        iren.add_key_event("v", self._key_view)
        for syms, name in KEYS:
            for sym in syms:
                iren.add_key_event(sym, getattr(self, "_key_" + name))
                owned.add(sym)
        # VTK's own character keys (r: reset camera, s/w: surface/wireframe, e: exit without
        # pyvista's clean-up, u: user event, p: a pick that also boxes the whole prop in red, f,
        # j, t, 3) would run after ours or do what the help does not say (w turned everything to
        # wireframe, with no key back); an observer of higher priority aborts CharEvent for all
        # of them but q, whose exit pyvista's clean-up above prepares
        vtk_iren = iren.interactor

        def _swallow(obj, _event):
            if obj.GetKeySym() != "q":
                vtk_iren.GetCommand(self._char_tag).SetAbortFlag(1)

        self._char_tag = vtk_iren.AddObserver("CharEvent", _swallow, 10.0)

    def _set_cage(self):
        """Show the mesh of :attr:`level` as the cage (on a level change)."""
        mesh = self._cage_mesh = self.editor.level_mesh(self.level)
        n = mesh.n_vertices
        self._cage_ids = None if n <= CAGE_LIMIT else np.zeros(0, np.int64)  # (None: the whole level)
        self._draw_cage()
        scale = self.editor.level_mesh(0).bbox_diagonal if self.level else mesh.bbox_diagonal
        self.points_actor.prop.point_size = 8 if n < 2000 else 5
        # each level halves the edges: a sphere of the coarse size would hide a fine
        # level's vertices (and its cage patch) around the pick
        self._widget_radius = 0.012 * scale * max(0.5 ** self.level, 0.25)

    def _draw_cage(self):
        """Put the cage in the VTK arrays: the whole level, or (a large level) the faces within
        ``brush - 1 + CAGE_RINGS`` rings of the picked vertex (none before a pick)."""
        mesh = self._cage_mesh
        if self._cage_ids is None:
            self.cage_pd.copy_from(mesh.to_pyvista())
        else:
            import pyvista as pv

            self._cage_ids = np.zeros(0, np.int64)
            patch = pv.PolyData()
            if self.picked is not None:
                self._cage_ids, patch = _ring_patch(mesh, self.editor.level_vertices(self.level), self.picked,
                                                    self.brush - 1 + CAGE_RINGS)
            self.cage_pd.copy_from(patch)
        self._cage_pts = self.cage_pd.points

    def _show_status(self):
        ed = self.editor
        n = ed.level_vertices(self.level).shape[0]
        brush = "single vertex" if self.brush <= 1 else f"vertex + {self.brush - 1} ring{'s' if self.brush > 2 else ''}"
        s = f"level {self.level} of {ed.levels} ({'smooth coarse' if self.level == 0 else 'fine' if self.level == ed.levels else 'detail'}): {n} vertices   brush radius {self.brush} ({brush})"
        if self.picked is not None:
            s += f"   picked {self.picked}"
        if self._cage_ids is not None:
            s += (f"   cage: {self.brush - 1 + CAGE_RINGS} rings around the pick" if self.picked is not None
                  else "   click the surface to pick (the cage is drawn around the pick)")
        if self._update_shown and self.drag_update_seconds:
            s += f"   update {self.drag_update_seconds[-1] * 1e3:.1f} ms"
            if self.drag_render_seconds:
                s += f" + render {self.drag_render_seconds[-1] * 1e3:.0f} ms"
        if self._note:
            s += f"\n{self._note}"
        if self._error:
            s += f"\nerror: {self._error}"
        self.status = s
        self._status_actor.SetText(2, s)

    def _guard(self, fn, *args):
        """Run a user action; a MeshError becomes the status text instead of a traceback."""
        try:
            self._error = self._note = ""
            return fn(*args)
        except MeshError as exc:
            self._error = str(exc)
            self._pending = None
        finally:
            self._show_status()

    # ------------------------------------------------------------------ callbacks (user path)
    def _on_click(self, *args):
        """Left click: pick the visible cage vertex under the mouse. In a window VTK renders at
        the release (``vtkInteractorStyle::StopState``), which shows the pick."""
        x, y = self.plotter.iren.interactor.GetEventPosition()
        self._guard(self.pick_at, x, y)
        if self._off_screen:
            self.plotter.render()

    def _on_grab(self, *args):
        """Sphere-widget ``StartInteractionEvent``: where the drag starts, in the display and
        in the world (the picked vertex, its display depth)."""
        if self.picked is None or self.plotter.iren is None:
            self._grab = None
            return
        P = np.array(self.editor.level_vertices(self.level)[self.picked], float)
        x, y = self.plotter.iren.interactor.GetEventPosition()
        self._grab = (P, float(x), float(y), float(self._to_display(P[None])[0, 2]))
        self.plotter.iren.interactor.EnableRenderOff()  # the drag's frames render themselves
        self._begin_preview()

    def _on_widget_move(self, center, *args):
        """Sphere-widget ``InteractionEvent``: the position under the mouse at the grabbed
        vertex's depth (not the widget's, which moves at the focal point's), then
        :meth:`_on_drag`."""
        if self._grab is not None and self.plotter.iren is not None:
            P, x0, y0, z = self._grab
            x, y = self.plotter.iren.interactor.GetEventPosition()
            center = P + self._to_world(float(x), float(y), z) - self._to_world(x0, y0, z)
            if self.widget is not None and np.isfinite(center).all():
                self.widget.SetCenter(*map(float, center))
        self._on_drag(center)

    def _on_drag(self, center, *args):
        """Sphere-widget ``InteractionEvent`` (every mouse move of a drag): a coalesced frame."""
        if self.picked is None:
            return
        self._pending = np.array(center, float)
        if self.coalesce and not self._frame_due():
            return  # the last frame was slow and has not settled: remember only
        self._frame()

    def _frame_due(self) -> bool:
        """Whether a frame (of a drag or a wheel zoom) may start now (see the module docstring)."""
        if self._last_cost <= FRAME_SECONDS:
            return True
        return time.perf_counter() - self._last_end >= min(self._last_cost, SETTLE_SECONDS)

    def _frame(self, update: bool = True):
        """One timed frame: the pending drag position applied (``update``) and the render."""
        start = time.perf_counter()
        if update:
            self._guard(self._flush)
        rendered = time.perf_counter()
        self.plotter.render()
        self._last_end = time.perf_counter()
        if update:
            self.drag_render_seconds.append(self._last_end - rendered)
        self._last_cost = self._last_end - start

    def _on_drag_end(self, *args):
        """Sphere-widget ``EndInteractionEvent`` (release): apply the latest position, end the drag.

        In a window the widget renders right after this event (``vtkSphereWidget::OnButtonUp``),
        once the interactor's renders are back on; a render here too would draw the frame twice."""
        self._end_drag()
        if self._off_screen:
            self._frame()
        else:
            self._guard(self._flush)
        self._end_stroke()

    def _end_drag(self):
        """What a grab started ends: the interactor renders again and the fine mesh is drawn.
        Also where the widget will not end the drag: switched off mid-drag (a level key while
        the button is down), vtkSphereWidget sends no ``EndInteractionEvent``."""
        if self._grab is None:
            return
        self._grab = None
        self._end_preview()
        if self.plotter.iren is not None:
            self.plotter.iren.interactor.EnableRenderOn()

    def _on_timer(self, *args):
        """Repeating timer: apply a pending position whose turn has come; draw a wheel zoom's
        latest notch, or the whole mesh once the wheel is still."""
        if self._pending is not None and self._frame_due():
            self._frame()
        if self._wheel_idle_at is not None:
            if time.perf_counter() >= self._wheel_idle_at:
                self._wheel_done()
            elif not self._wheel_drawn and self._frame_due():
                self._wheel_frame()

    def _end_stroke(self):
        if self._stroke:
            self._strokes.append(self._stroke)
            self._redo_strokes.clear()
        self._stroke = 0

    def _flush(self):
        """Apply the pending drag position (if any) to the picked vertex or the brush region."""
        if self._pending is None or self.picked is None:
            return
        pos, self._pending = self._pending, None
        t = time.perf_counter()
        ed, lv = self.editor, self.level
        if self.brush <= 1:
            res = ed.set([self.picked], pos[None, :], level=lv)
        else:
            delta = pos - ed.level_vertices(lv)[self.picked]
            res = ed.move_region(self.picked, delta, self.brush, level=lv)
        self._stroke += 1
        self._update_shown = True
        self._apply(res)
        self.drag_update_seconds.append(time.perf_counter() - t)

    def _key_level_up(self):
        self._guard(self.level_up)
        self.plotter.render()

    def _key_level_down(self):
        self._guard(self.level_down)
        self.plotter.render()

    def _key_brush_up(self):
        self._guard(self.set_brush, self.brush + 1)
        self.plotter.render()

    def _key_brush_down(self):
        self._guard(self.brush_down)
        self.plotter.render()

    def _key_undo(self):
        self._guard(self.undo)

    def _key_redo(self):
        self._guard(self.redo)

    def _key_toggle_cage(self):
        self._guard(self.toggle_cage)

    def _key_toggle_highlight(self):
        self._guard(self.toggle_highlight)

    def _key_save(self):
        self._guard(self.save)
        self.plotter.render()

    def _key_pick(self):
        self._on_click()
        self.plotter.render()

    def _key_view(self):
        self.reset_view()
        self.plotter.render()

    # ------------------------------------------------------------------ the in-place update
    def _apply(self, res):
        """Write the rows an :class:`mr.EditResult` reports into the VTK arrays (nothing else)."""
        if res is None:
            return
        ed = self.editor
        rows = np.asarray(res.changed_levels[-1], np.int64)
        self.last_rows_written = int(rows.size)
        self._fine.write(ed.level_vertices(ed.levels), rows)
        for j, surface in self._previews.items():  # (kept current, so any can be shown at once)
            surface.write(ed.level_vertices(j), np.asarray(res.changed_levels[j], np.int64))
        crow = np.asarray(res.changed_levels[self.level], np.int64)
        at = crow
        if self._cage_ids is not None:  # (a patch: the changed rows it draws, at their places)
            at = np.minimum(np.searchsorted(self._cage_ids, crow), max(self._cage_ids.size - 1, 0))
            drawn = self._cage_ids.take(at, mode="clip") == crow if self._cage_ids.size else np.zeros(crow.size, bool)
            at, crow = at[drawn], crow[drawn]
        if crow.size:
            put_rows(self._cage_pts, at, take_rows(ed.level_vertices(self.level), crow))
            self.cage_pd.GetPoints().Modified()

    # ------------------------------------------------------------------ actions
    def pick(self, vertex: int):
        """Select vertex ``vertex`` of the edited level and put a drag sphere on it.

        Parameters
        ----------
        vertex : int
            Vertex id of level :attr:`level`, ``0 .. n_level - 1``.

        Examples
        --------
        >>> v = _example_viewer(); v.pick(3); v.picked
        3
        >>> v.plotter.close()
        """
        from ._core.validation import check_int

        n = self.editor.level_vertices(self.level).shape[0]
        self.picked = check_int(vertex, f"vertex (a vertex id of level {self.level})", 0, n - 1)
        if self._cage_ids is not None:
            self._draw_cage()
        self._place_widget()

    def pick_at(self, x, y):
        """Pick the vertex of the edited level drawn nearest the window position ``(x, y)``,
        among those the mesh does not hide: what a click at ``(x, y)`` does.

        The candidates are the vertices projected within :data:`PICK_PIXELS` pixels of
        ``(x, y)``; a candidate is visible if nothing in the last rendered frame is in front of
        its marker at its pixel (the z-buffer there is not nearer than the vertex moved towards
        the camera by the marker's radius and two pixels). A vertex on the far side of a thin
        wing lies under the near side's surface and is skipped, where a ray-distance picker
        would take whichever vertex is closest to the ray.

        Parameters
        ----------
        x, y : float
            Window pixels, origin at the lower left (VTK's event positions).

        Returns
        -------
        int or None
            The picked vertex, or None when no visible vertex is near (the pick is unchanged
            and the status line says so).

        Examples
        --------
        >>> v = _example_viewer(); x, y, _ = v.display_positions([3])[0]
        >>> v.pick_at(x, y) == 3 or v.picked is None
        True
        >>> v.plotter.close()
        """
        X = self.editor.level_vertices(self.level)
        D = self._to_display(X)
        near = np.flatnonzero(((D[:, 0] - x) ** 2 + (D[:, 1] - y) ** 2 <= PICK_PIXELS ** 2) & (D[:, 2] <= 1.0))
        if near.size:
            near = near[self._unhidden(take_rows(X, near), D[near])]
        if not near.size:
            self._note = f"no visible vertex of level {self.level} within {PICK_PIXELS} pixels of the mouse"
            return None
        dist2 = (D[near, 0] - x) ** 2 + (D[near, 1] - y) ** 2
        vid = int(near[np.lexsort((D[near, 2], dist2))[0]])  # nearest on screen, then nearest the camera
        self.pick(vid)
        return vid

    def display_positions(self, vertices=None) -> np.ndarray:
        """Window positions of vertices of the edited level in the current view.

        Parameters
        ----------
        vertices : (k,) int, optional
            Vertex ids of level :attr:`level` (default: all).

        Returns
        -------
        (k, 3) float
            Pixel x, y (origin lower left, as VTK's event positions) and the depth in the
            z-buffer's range (0 at the near clipping plane, 1 at the far one; inf behind the
            camera).

        Examples
        --------
        >>> v = _example_viewer(); v.display_positions([0, 1]).shape
        (2, 3)
        >>> v.plotter.close()
        """
        X = self.editor.level_vertices(self.level)
        if vertices is None:
            return self._to_display(X)
        return self._to_display(X[as_ids(vertices, X.shape[0], f"vertex ids of level {self.level}")])

    def _projection(self) -> np.ndarray:
        """(4, 4) world → normalized device coordinates of the current camera."""
        ren = self.plotter.renderer
        m = ren.GetActiveCamera().GetCompositeProjectionTransformMatrix(ren.GetTiledAspectRatio(), 0, 1)
        return np.array([[m.GetElement(i, j) for j in range(4)] for i in range(4)])

    def _to_world(self, x: float, y: float, depth: float) -> np.ndarray:
        """(3,) world point at display position ``(x, y)`` and normalized depth ``depth`` (the
        third coordinate of :meth:`_to_display`): its inverse."""
        ren = self.plotter.renderer
        (ox, oy), (w, h) = ren.GetOrigin(), ren.GetSize()
        H = np.linalg.solve(self._projection(), [2.0 * (x - ox) / w - 1.0, 2.0 * (y - oy) / h - 1.0, depth, 1.0])
        return H[:3] / H[3]

    def _to_display(self, X):
        ren = self.plotter.renderer
        M = self._projection()
        H = X @ M[:, :3].T + M[:, 3]
        (ox, oy), (w, h) = ren.GetOrigin(), ren.GetSize()
        out = np.empty((X.shape[0], 3))
        with np.errstate(divide="ignore", invalid="ignore"):
            ndc = H[:, :3] / H[:, 3:]
        out[:, 0] = ox + 0.5 * (ndc[:, 0] + 1.0) * w
        out[:, 1] = oy + 0.5 * (ndc[:, 1] + 1.0) * h
        out[:, 2] = np.where(H[:, 3] > 0, ndc[:, 2], np.inf)
        return out

    def _unhidden(self, X, D):
        """(k,) bool: vertices ``X`` at display positions ``D`` whose markers are in front."""
        ren, win = self.plotter.renderer, self.plotter.ren_win
        if self._off_screen:  # (a window shows the frame the user clicked; off screen, draw it)
            win.Render()
        (ox, oy), (w, h) = ren.GetOrigin(), ren.GetSize()
        ix = np.clip(np.floor(D[:, 0]).astype(np.int64), ox, ox + w - 1)
        iy = np.clip(np.floor(D[:, 1]).astype(np.int64), oy, oy + h - 1)
        x0, x1, y0, y1 = int(ix.min()), int(ix.max()), int(iy.min()), int(iy.max())
        from vtkmodules.util.numpy_support import vtk_to_numpy
        from vtkmodules.vtkCommonCore import vtkFloatArray

        buf = vtkFloatArray()
        win.GetZbufferData(x0, y0, x1, y1, buf)
        zbuf = vtk_to_numpy(buf).reshape(y1 - y0 + 1, x1 - x0 + 1)[iy - y0, ix - x0]
        cam = ren.GetActiveCamera()
        towards = -np.asarray(cam.GetDirectionOfProjection(), float)
        if cam.GetParallelProjection():
            per_pixel = np.full(X.shape[0], 2.0 * cam.GetParallelScale() / h)
            to_cam = np.broadcast_to(towards, X.shape)
        else:
            rel = np.asarray(cam.GetPosition(), float) - X
            dist = np.linalg.norm(rel, axis=1)
            per_pixel = 2.0 * (rel @ towards) * np.tan(np.radians(cam.GetViewAngle() / 2)) / h
            to_cam = rel / np.maximum(dist, 1e-300)[:, None]
        slack = (0.5 * self.points_actor.prop.point_size + 2.0) * per_pixel
        front = self._to_display(X + slack[:, None] * to_cam)[:, 2]
        return zbuf >= front

    def _place_widget(self):
        if self.picked is None:
            if self.widget is not None:
                self._end_drag()
                self.widget.Off()
            return
        center = self.editor.level_vertices(self.level)[self.picked]
        # vtkSphereWidget renders the whole window through the interactor when it is switched
        # on (a second of a large mesh without a GPU): the frame that shows the pick is the
        # caller's (a click's release, a key's render), so that render is held back
        iren = self.plotter.iren.interactor if self.plotter.iren is not None else None
        held = iren is not None and iren.GetEnableRender()
        if held:
            iren.EnableRenderOff()
        try:
            if self.widget is None:
                self.widget = self.plotter.add_sphere_widget(self._on_widget_move, center=center,
                                                             radius=self._widget_radius, color="#e4572e",
                                                             interaction_event="always", test_callback=False)
                # (a right drag would scale the sphere and, through the same events, move the vertex)
                self.widget.ScaleOff()
                self.widget.AddObserver("StartInteractionEvent", self._on_grab)
                self.widget.AddObserver("EndInteractionEvent", self._on_drag_end)
            self.widget.SetRadius(self._widget_radius)
            self.widget.SetCenter(*map(float, center))
            self.widget.On()
        finally:
            if held:
                iren.EnableRenderOn()

    def drag_to(self, position, render: bool = False):
        """Move the picked vertex (or the brush region around it) to ``position``: one drag.

        The same update as a drag of the sphere to ``position`` and a release.

        Parameters
        ----------
        position : (3,) float
        render : bool
            Render afterwards (a drag event leaves that to VTK).

        Examples
        --------
        >>> v = _example_viewer(); v.pick(3); v.drag_to([1.5, 0.0, 0.3])
        >>> v.editor.level_vertices(0)[3].tolist()
        [1.5, 0.0, 0.3]
        >>> v.plotter.close()
        """
        if self.picked is None:
            from .errors import ParameterError

            raise ParameterError("no vertex is picked: call pick(vertex) before drag_to")
        from ._core.validation import as_vector

        self._pending = as_vector(position, "drag_to position")
        try:
            self._flush()
        finally:
            self._pending = None
            self._end_stroke()
            self._show_status()
        if render:
            self.plotter.render()

    def set_level(self, level: int):
        """Edit level ``level``: the cage becomes its mesh and the pick is cleared.

        Parameters
        ----------
        level : int
            ``0 .. editor.levels``.

        Examples
        --------
        >>> v = _example_viewer(); v.set_level(1); v.cage_pd.n_points == v.editor.fine.n_vertices
        True
        >>> v.plotter.close()
        """
        from ._core.validation import check_int

        self._end_stroke()
        self.level = check_int(level, "level", 0, self.editor.levels)
        self.picked = None
        self._pending = None
        self._update_shown = False
        self._set_cage()
        self._place_widget()
        self._show_status()

    def level_up(self):
        """Edit one level finer (keys ``]`` and PageUp); stays at the finest.

        Examples
        --------
        >>> v = _example_viewer(); v.level_up(); v.level
        1
        >>> v.plotter.close()
        """
        self.set_level(min(self.level + 1, self.editor.levels))

    def level_down(self):
        """Edit one level coarser (keys ``[`` and PageDown); stays at 0.

        Examples
        --------
        >>> v = _example_viewer(); v.level_down(); v.level
        0
        >>> v.plotter.close()
        """
        self.set_level(max(self.level - 1, 0))

    def set_brush(self, radius: int):
        """Set the brush radius in rings of the edited level (keys ``+`` / ``-``; at least 1).

        Parameters
        ----------
        radius : int
            1 moves the picked vertex alone; r > 1 moves the vertices within r − 1 rings with
            the falloff of :meth:`mr.Editor.move_region`.

        Examples
        --------
        >>> v = _example_viewer(); v.set_brush(3); v.brush
        3
        >>> v.set_brush(0)
        Traceback (most recent call last):
        ...
        mr.errors.ParameterError: brush radius (rings, 1 = the picked vertex alone) must be an integer >= 1, got 0
        >>> v.plotter.close()
        """
        from ._core.validation import check_int

        self.brush = check_int(radius, "brush radius (rings, 1 = the picked vertex alone)", 1)
        if self._cage_ids is not None:
            self._draw_cage()
        self._show_status()

    def brush_up(self):
        """Brush radius + 1 ring (keys ``+``, ``=``).

        Examples
        --------
        >>> v = _example_viewer(); v.brush_up(); v.brush
        2
        >>> v.plotter.close()
        """
        self.set_brush(self.brush + 1)

    def brush_down(self):
        """Brush radius − 1 ring (key ``-``).

        Examples
        --------
        >>> v = _example_viewer(); v.set_brush(3); v.brush_down(); v.brush
        2
        >>> v.brush_down(); v.brush_down(); v.brush  # at least 1
        1
        >>> v.plotter.close()
        """
        self.set_brush(max(self.brush - 1, 1))

    def _replay(self, step, stack, other):
        self._end_stroke()
        n = stack.pop() if stack else 1
        done = 0
        for _ in range(n):
            res = step()
            if res is None:
                break
            self._apply(res)
            done += 1
        if done:
            other.append(done)
        self._place_widget()
        self._show_status()
        self.plotter.render()

    def undo(self):
        """Undo the last drag (key ``u``; a whole drag is one step) and redraw.

        Examples
        --------
        >>> v = _example_viewer(); v.undo(); v.editor.can_undo
        False
        >>> v.plotter.close()
        """
        self._replay(self.editor.undo, self._strokes, self._redo_strokes)

    def redo(self):
        """Redo the last undone drag (key ``r``) and redraw.

        Examples
        --------
        >>> v = _example_viewer(); v.redo(); v.editor.can_redo
        False
        >>> v.plotter.close()
        """
        self._replay(self.editor.redo, self._redo_strokes, self._strokes)

    def toggle_cage(self):
        """Show or hide the cage (key ``c``).

        Examples
        --------
        >>> v = _example_viewer(); v.toggle_cage(); bool(v.cage_actor.GetVisibility())
        False
        >>> v.plotter.close()
        """
        vis = not self.cage_actor.GetVisibility()
        self.cage_actor.SetVisibility(vis)
        self.points_actor.SetVisibility(vis)
        self.plotter.render()

    def toggle_highlight(self):
        """Colour the moved fine vertices or not (key ``h``).

        Examples
        --------
        >>> v = _example_viewer(); v.toggle_highlight(); v.highlight
        False
        >>> v.plotter.close()
        """
        self.highlight = not self.highlight
        for surface in (self._fine, *self._previews.values()):
            surface.actor.mapper.SetScalarVisibility(self.highlight)
        self.plotter.render()

    def save(self, session="mr_session.npz", mesh="mr_edited.ply"):
        """Save the session (:meth:`mr.Editor.save`) and the fine mesh (key ``s``), atomically.

        Parameters
        ----------
        session, mesh : str or Path

        Returns
        -------
        (Path, Path)

        Examples
        --------
        >>> v = _example_viewer(); import tempfile, pathlib
        >>> out = pathlib.Path(tempfile.mkdtemp())
        >>> [p.name for p in v.save(out / "s.npz", out / "m.ply")]
        ['s.npz', 'm.ply']
        >>> v.plotter.close()
        """
        from ._core.files import check_destination
        from .io import mesh_format, write_mesh

        # both refused before either is written: no session without its mesh
        mesh_format(mesh)
        check_destination(mesh, "mesh file")
        check_destination(session, "editing session")
        self.editor.save(session)
        write_mesh(mesh, self.editor.fine)
        session, mesh = Path(session), Path(mesh)
        self._note = f"saved {session.resolve()} and {mesh.resolve()}"
        return session, mesh

    def reset_view(self):
        """Look at the whole mesh upright (key ``v``; :func:`upright_view`).

        Examples
        --------
        >>> v = _example_viewer(); v.reset_view(); v.plotter.camera.up
        (0.0, 1.0, 0.0)
        >>> v.plotter.close()
        """
        up, direction = self._up
        self.plotter.view_vector(direction, viewup=up)
        self.plotter.reset_camera()

    def screenshot(self, path):
        """Write the current view to a PNG.

        Parameters
        ----------
        path : str or Path

        Returns
        -------
        (h, w, 3) uint8
            The image.

        Examples
        --------
        >>> v = _example_viewer(); import tempfile, pathlib
        >>> v.screenshot(pathlib.Path(tempfile.mkdtemp()) / "v.png").ndim
        3
        >>> v.plotter.close()
        """
        from ._core.files import atomic_path

        path = check_screenshot_path(path)
        self.plotter.render()
        with atomic_path(path, "screenshot") as tmp:  # (also gives pyvista a lower-case suffix: .PNG works)
            return self.plotter.screenshot(str(tmp), return_img=True)

    def show(self):
        """Open the window and block until it is closed (not off screen).

        Starts the repeating timer that applies a pending drag position (:data:`TIMER_MS`).

        Examples
        --------
        >>> v = _example_viewer()
        >>> v.show()  # off screen: renders once and returns at once
        >>> v.plotter.close()
        """
        iren = self.plotter.iren
        if iren is not None and self._timer is None:
            iren.initialize()
            iren.add_observer("TimerEvent", self._on_timer)
            self._timer = iren.create_timer(TIMER_MS, repeating=True)
        self.plotter.show()


def _example_viewer():
    """An off-screen viewer of a small editor (for the examples)."""
    from .editor import Editor
    from .shapes import torus
    from .subdivision import catmull_clark

    return Viewer(Editor(catmull_clark(torus(6, 4)), levels=1), off_screen=True)


def view(editor, off_screen: bool = False, **kwargs) -> Viewer:
    """Open the interactive editor window (blocks until closed unless ``off_screen``).

    Parameters
    ----------
    editor : mr.Editor or Mesh
        A Mesh is turned into an editor first (its build stages printed to stderr).
    off_screen : bool
    **kwargs
        Passed to :class:`Viewer` (``window_size``, ``level``, ``brush``, ``levels``).

    Returns
    -------
    Viewer

    Examples
    --------
    >>> import mr
    >>> v = view(mr.Editor(mr.catmull_clark(mr.shapes.torus(6, 4)), levels=1), off_screen=True)
    >>> v.picked is None
    True
    >>> v.plotter.close()
    """
    v = Viewer(editor, off_screen=off_screen, **kwargs)
    if not off_screen:
        v.show()
    return v


def drag_update_times(editor, events: int = 20, vertex=None, *, level: int = 0, brush: int = 1,
                      distance: float = 0.05):
    """Cost of the viewer's per-event drag update, rendering excluded (for benchmarks).

    Builds an off-screen :class:`Viewer`, picks ``vertex`` and feeds ``events`` drag events
    along a straight path through the same callback as the sphere widget (coalescing off, so
    every event is an update), then releases.

    Parameters
    ----------
    editor : mr.Editor
    events : int
        Drag events.
    vertex : int, optional
        Vertex of ``level`` to drag (default: the one of largest y).
    level : int
    brush : int
        Brush radius in rings.
    distance : float
        Path length as a fraction of the level's bounding-box diagonal.

    Returns
    -------
    (events,) float
        Seconds of every update (editor call + VTK array writes).

    Examples
    --------
    >>> import mr
    >>> t = drag_update_times(mr.Editor(mr.catmull_clark(mr.shapes.torus(6, 4)), levels=1), events=3)
    >>> t.shape
    (3,)
    """
    v = Viewer(editor, off_screen=True, window_size=(64, 64), level=level, brush=brush)
    try:
        X = editor.level_vertices(level)
        vid = int(np.argmax(X[:, 1])) if vertex is None else int(vertex)
        v.pick(vid)
        v.coalesce = False
        start = np.array(X[vid])
        step = distance * editor.level_mesh(level).bbox_diagonal / max(events, 1)
        for k in range(1, events + 1):
            v._on_drag(start + np.array([0.0, k * step, 0.0]))
        v._on_drag_end()
        return np.array(v.drag_update_seconds[-events:])
    finally:
        v.plotter.close()
