"""The viewer in a real window, reporting what it does as JSON lines on stdout.

Run by tests/test_viewer_window.py under Xvfb, which drives it with real X events (xdotool):
mouse clicks, a drag of the sphere widget, key presses. Each line is one event of the viewer:
``ready`` (once the window shows the mesh: where to click, in X screen pixels of the window),
``picked``, ``update`` (an update of the drawn fine mesh, with how far the drawn points are from
the editor's fine mesh), ``level``, ``brush`` and ``undo``.
"""

import json
import sys

import numpy as np

import mr
from mr.viewer import Viewer


def say(**event):
    print(json.dumps(event), flush=True)


class ReportingViewer(Viewer):
    """A Viewer that reports its actions; it changes none of them."""

    def _apply(self, res):
        super()._apply(res)
        if res is not None:
            drawn = np.asarray(self._fine_pts)
            fine = self.editor.level_vertices(self.editor.levels)
            say(event="update", rows=int(self.last_rows_written),
                moved=float(np.abs(fine - self._fine0).max()),
                drawn_error=float(np.abs(drawn - fine).max()))

    def pick(self, vertex):
        super().pick(vertex)
        say(event="picked", vertex=int(self.picked), level=int(self.level))

    def set_level(self, level):
        super().set_level(level)
        say(event="level", level=int(self.level), cage_points=int(self.cage_pd.n_points))

    def set_brush(self, radius):
        super().set_brush(radius)
        say(event="brush", brush=int(self.brush))

    def undo(self):
        super().undo()
        fine = self.editor.level_vertices(self.editor.levels)
        say(event="undo", moved=float(np.abs(fine - self._fine0).max()),
            drawn_error=float(np.abs(np.asarray(self._fine_pts) - fine).max()))


def main():
    editor = mr.Editor(mr.catmull_clark(mr.shapes.torus(16, 12), 2), levels=2)
    width, height = 500, 400
    v = ReportingViewer(editor, window_size=(width, height))
    iren = v.plotter.iren

    def ready(*_):
        if getattr(ready, "done", False):
            return
        ready.done = True
        # the level-0 vertex nearest the camera: in front, so drawn and pickable
        X = editor.level_vertices(0)
        vid = int(np.argmin(np.linalg.norm(X - np.asarray(v.plotter.camera.position), axis=1)))
        x, y, _ = v.display_positions([vid])[0]
        # VTK's event y counts from the bottom row, X's from the top (vtkXRenderWindowInteractor)
        w, h = v.plotter.ren_win.GetSize()
        say(event="ready", vertex=vid, x=float(x), y=float(h - 1 - y), size=[int(w), int(h)],
            level_vertices=[int(editor.level_vertices(j).shape[0]) for j in range(editor.levels + 1)])

    iren.add_observer("TimerEvent", ready)
    v.show()
    say(event="closed")


if __name__ == "__main__":
    sys.exit(main())
