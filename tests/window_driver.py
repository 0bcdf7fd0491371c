"""The viewer in a real window, reporting what it does as JSON lines on stdout.

Run by tests/test_viewer_window.py under Xvfb, which drives it with real X events (xdotool):
mouse clicks, a drag of the sphere widget, key presses. Each line is one event of the viewer:
``ready`` (once the window shows the mesh: where to click, in X screen pixels of the window),
``picked``, ``update`` (an update of the drawn fine mesh, with how far the drawn points are from
the editor's fine mesh, how many times the window has rendered and the level drawn instead of the
fine mesh, if any), ``level``, ``brush`` and
``undo``. With the argument ``slow`` every render of the window takes 0.25 s longer, as a large
mesh's does on a machine without a GPU.
"""

import json
import sys
import time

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
                drawn_error=float(np.abs(drawn - fine).max()), renders=len(RENDERS), preview=self.preview_level,
                screen=self.screen_position(self.picked))

    def screen_position(self, vertex):
        """Window pixel of a vertex of the edited level, in X's convention: y counts from the
        top row (VTK's event y from the bottom one; vtkXRenderWindowInteractor)."""
        x, y, _ = self.display_positions([vertex])[0]
        return [float(x), float(self.plotter.ren_win.GetSize()[1] - 1 - y)]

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


RENDERS = []  # one entry per render of the window


def main(slow=False):
    editor = mr.Editor(mr.catmull_clark(mr.shapes.torus(16, 12), 2), levels=2)
    width, height = 500, 400
    v = ReportingViewer(editor, window_size=(width, height))
    iren = v.plotter.iren

    def rendering(*_):
        RENDERS.append(1)
        if slow:
            time.sleep(0.25)

    # every render, VTK's and the viewer's; after (lower priority than) the viewer's own
    # observer that times renders, so that the delay counts
    v.plotter.ren_win.AddObserver("StartEvent", rendering, -1.0)

    def ready(*_):
        if getattr(ready, "done", False):
            return
        ready.done = True
        # the level-0 vertex nearest the camera: in front, so drawn and pickable
        X = editor.level_vertices(0)
        vid = int(np.argmin(np.linalg.norm(X - np.asarray(v.plotter.camera.position), axis=1)))
        x, y = v.screen_position(vid)
        say(event="ready", vertex=vid, x=x, y=y, size=list(v.plotter.ren_win.GetSize()),
            level_vertices=[int(editor.level_vertices(j).shape[0]) for j in range(editor.levels + 1)])

    iren.add_observer("TimerEvent", ready)
    v.show()
    say(event="closed")


if __name__ == "__main__":
    sys.exit(main(slow="slow" in sys.argv[1:]))
