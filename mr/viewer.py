"""Interactive pyvista viewer for the :class:`~mr.Editor` (pick a control vertex, drag it).

The window shows the fine mesh and the smooth coarse control cage. Click a cage vertex to pick
it (point picking); a sphere widget appears on it, and dragging the sphere moves the vertex:
the editor's incremental update runs and the fine mesh's points are replaced in place.

Keys: ``u`` undo, ``r`` redo, ``c`` toggle the cage, ``h`` toggle the changed-region highlight,
``s`` save the session (``mr_session.npz``) and the fine mesh (``mr_edited.ply``).

Every interaction is a method (:meth:`Viewer.pick`, :meth:`Viewer.drag_to`, ...), and the
pyvista callbacks call exactly these methods, so tests drive the viewer off screen through the
same code path a user triggers.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["Viewer", "view"]


class Viewer:
    """A pyvista plotter bound to an editor (the interactive Figure 13: drag C, see F').

    Parameters
    ----------
    editor : mr.Editor
    off_screen : bool
        Render without a window (tests, screenshots).
    window_size : (int, int)
        Pixels.

    Attributes
    ----------
    editor : mr.Editor
    plotter : pyvista.Plotter
    picked : int or None
        The picked smooth-coarse vertex.

    Examples
    --------
    >>> import mr
    >>> v = Viewer(mr.Editor(mr.catmull_clark(mr.shapes.torus(6, 4)), levels=1), off_screen=True)
    >>> v.pick(3); v.drag_to([1.5, 0.0, 0.3])
    >>> v.editor.can_undo
    True
    >>> v.plotter.close()
    """

    def __init__(self, editor, off_screen: bool = False, window_size=(1000, 800)):
        import pyvista as pv

        from .editor import Editor
        from .errors import MeshError

        if not isinstance(editor, Editor):
            raise MeshError(f"Viewer needs an mr.Editor, got {type(editor).__name__}")
        self.editor = editor
        self.plotter = pv.Plotter(off_screen=off_screen, window_size=window_size)
        self.fine_pd = editor.fine.to_pyvista()
        self.fine_pd.point_data["changed"] = np.zeros(editor.fine.n_vertices)
        self.cage_pd = editor.smooth.to_pyvista()
        self.fine_actor = self.plotter.add_mesh(self.fine_pd, scalars="changed", cmap=["#d8c9a8", "#e4572e"],
                                                clim=[0, 1], show_scalar_bar=False, smooth_shading=True)
        self.cage_actor = self.plotter.add_mesh(self.cage_pd, style="wireframe", color="#1f4e9c", line_width=1.5)
        self.points_actor = self.plotter.add_points(self.cage_pd.points, color="#1f4e9c", point_size=7,
                                                    render_points_as_spheres=True, pickable=True)
        self.picked: int | None = None
        self.widget = None
        self.highlight = True
        self.plotter.add_text("click a blue vertex, drag the sphere; u/r undo/redo, c cage, h highlight, s save",
                              font_size=8, position="lower_left")
        self.plotter.enable_point_picking(callback=self._on_pick, use_picker=True, show_message=False,
                                          show_point=False, pickable_window=False)
        for key, fn in (("u", self.undo), ("r", self.redo), ("c", self.toggle_cage),
                        ("h", self.toggle_highlight), ("s", self.save)):
            self.plotter.add_key_event(key, fn)
        self.plotter.view_isometric()

    # ------------------------------------------------------------------ callbacks (user path)
    def _on_pick(self, point, picker=None):
        if point is None:
            return
        cage = np.asarray(self.cage_pd.points)
        self.pick(int(np.argmin(np.linalg.norm(cage - np.asarray(point), axis=1))))

    def _on_drag(self, center, *args):
        if self.picked is not None:
            self.drag_to(center)

    # ------------------------------------------------------------------ actions
    def pick(self, vertex: int):
        """Select smooth-coarse vertex ``vertex`` and put a drag sphere on it.

        Parameters
        ----------
        vertex : int
            Smooth-coarse vertex id, ``0 .. editor.smooth.n_vertices - 1``.

        Examples
        --------
        >>> v = _example_viewer(); v.pick(3); v.picked
        3
        >>> v.plotter.close()
        """
        from ._core.validation import check_int

        n = self.editor.smooth.n_vertices
        self.picked = check_int(vertex, "vertex (a smooth-coarse vertex id)", 0, n - 1)
        center = self.editor.smooth.vertices[self.picked]
        if self.widget is not None:
            self.plotter.clear_sphere_widgets()
        radius = 0.015 * self.editor.fine.bbox_diagonal
        self.widget = self.plotter.add_sphere_widget(self._on_drag, center=center, radius=radius,
                                                     color="#e4572e", interaction_event="end")

    def drag_to(self, position):
        """Move the picked vertex to ``position`` and update the fine mesh live.

        Parameters
        ----------
        position : (3,) float

        Examples
        --------
        >>> v = _example_viewer(); v.pick(3); v.drag_to([1.5, 0.0, 0.3])
        >>> v.editor.smooth.vertices[3].tolist()
        [1.5, 0.0, 0.3]
        >>> v.plotter.close()
        """
        if self.picked is None:
            from .errors import ParameterError

            raise ParameterError("no vertex is picked: call pick(vertex) before drag_to")
        self.editor.set([self.picked], np.asarray(position, float))
        self._refresh()

    def undo(self):
        """Undo the last edit (key ``u``) and redraw.

        Examples
        --------
        >>> v = _example_viewer(); v.undo(); v.editor.can_undo
        False
        >>> v.plotter.close()
        """
        self.editor.undo()
        self._refresh()

    def redo(self):
        """Redo the last undone edit (key ``r``) and redraw.

        Examples
        --------
        >>> v = _example_viewer(); v.redo(); v.editor.can_redo
        False
        >>> v.plotter.close()
        """
        self.editor.redo()
        self._refresh()

    def toggle_cage(self):
        """Show or hide the smooth coarse cage (key ``c``).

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
        self._refresh()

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
        from .io import write_mesh

        self.editor.save(session)
        write_mesh(mesh, self.editor.fine)
        return Path(session), Path(mesh)

    def _refresh(self):
        ed = self.editor
        self.fine_pd.points = ed.fine.vertices
        changed = np.zeros(ed.fine.n_vertices)
        if self.highlight:
            moved = np.linalg.norm(ed.fine.vertices - ed.input.vertices, axis=1) > 1e-12 * ed.input.bbox_diagonal
            changed[moved] = 1.0
        self.fine_pd.point_data["changed"] = changed
        self.cage_pd.points = ed.smooth.vertices
        self.points_actor.mapper.dataset.points = ed.smooth.vertices
        self.plotter.render()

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
        self.plotter.render()
        return self.plotter.screenshot(str(path), return_img=True)

    def show(self):
        """Open the window and block until it is closed (not off screen)."""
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
    editor : mr.Editor
    off_screen : bool
    **kwargs
        Passed to :class:`Viewer` (``window_size``).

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
