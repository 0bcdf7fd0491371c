"""The viewer in a real window on a virtual X screen (Xvfb), driven by real X events (xdotool):
a click picks, the fine mesh follows a drag of the sphere while the button is still down, keys
change the level and the brush, ``u`` undoes the drag, ``q`` closes the window.

tests/test_viewer.py drives the same callbacks off screen; this test checks that VTK really
delivers a user's mouse and keys to them. It needs the ``Xvfb`` and ``xdotool`` programs
(Debian packages xvfb and xdotool), which ``make test`` installs first (tests/window_tools.sh).
Where they cannot be installed it is skipped, unless ``MR_REQUIRE_WINDOW=1`` (set by .ci/run),
when their absence fails it.
"""

import json
import os
import queue
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

DRIVER = Path(__file__).with_name("window_driver.py")
TIMEOUT = 60.0  # seconds for any one expected event (the driver's first one imports VTK)

_missing = [p for p in ("Xvfb", "xdotool") if shutil.which(p) is None]
if _missing and os.environ.get("MR_REQUIRE_WINDOW") != "1":
    pytest.skip(f"needs {' and '.join(_missing)} (a virtual X screen and its input)", allow_module_level=True)


class Events:
    """The driver's JSON lines, read on a thread (a blocking read would hang a failing test)."""

    def __init__(self, stream):
        self._q = queue.Queue()
        self.seen = []
        threading.Thread(target=self._read, args=(stream,), daemon=True).start()

    def _read(self, stream):
        for line in stream:
            line = line.strip()
            if line.startswith("{"):
                self._q.put(json.loads(line))
        self._q.put(None)

    def next(self, kind, timeout=TIMEOUT):
        """The next event of ``kind`` (earlier events of other kinds are kept in ``seen``)."""
        end = time.monotonic() + timeout
        while True:
            try:
                ev = self._q.get(timeout=max(end - time.monotonic(), 0.01))
            except queue.Empty:
                raise AssertionError(f"no {kind!r} event within {timeout} s; saw {self.seen[-5:]}") from None
            if ev is None:
                raise AssertionError(f"the viewer exited before a {kind!r} event; saw {self.seen[-5:]}")
            self.seen.append(ev)
            if ev["event"] == kind:
                return ev

    def drain(self, wait=0.5):
        """Every event arriving within ``wait`` seconds."""
        out, end = [], time.monotonic() + wait
        while (left := end - time.monotonic()) > 0:
            try:
                ev = self._q.get(timeout=left)
            except queue.Empty:
                break
            if ev is None:
                break
            self.seen.append(ev)
            out.append(ev)
        return out


@pytest.fixture
def screen():
    """A virtual X screen: the environment to run X programs on it."""
    assert not _missing, f"MR_REQUIRE_WINDOW=1 but {', '.join(_missing)} not found"
    read, write = os.pipe()
    xvfb = subprocess.Popen(["Xvfb", "-displayfd", str(write), "-screen", "0", "800x600x24", "-nolisten", "tcp"],
                            pass_fds=(write,), stderr=subprocess.DEVNULL)
    os.close(write)
    with os.fdopen(read) as f:
        number = f.readline().strip()  # Xvfb writes its display number once it accepts clients
    assert number, "Xvfb did not start"
    # (off-screen tests in this process set these: PYVISTA_OFF_SCREEN, and mr.render's EGL
    # window for a machine without a display)
    off = {"PYVISTA_OFF_SCREEN", "VTK_DEFAULT_OPENGL_WINDOW"}
    env = {k: v for k, v in os.environ.items() if k not in off}
    env["DISPLAY"] = f":{number}"
    yield env
    xvfb.terminate()
    xvfb.wait(10)


class Window:
    """The driver's viewer in a window on ``screen``: its events, and X input at its pixels."""

    def __init__(self, env, *args):
        self.env = env
        self.proc = subprocess.Popen([sys.executable, str(DRIVER), *args], env=env, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True)
        self.events = Events(self.proc.stdout)
        self.ready = self.events.next("ready")
        # the window's place on the screen (no window manager: usually the corner)
        out = subprocess.run(["xdotool", "search", "--sync", "--name", "PyVista", "getwindowgeometry", "--shell"],
                             env=env, capture_output=True, text=True, timeout=30, check=True).stdout
        geo = dict(line.split("=", 1) for line in out.split() if "=" in line)
        assert [int(geo["WIDTH"]), int(geo["HEIGHT"])] == self.ready["size"]
        self.origin = int(geo["X"]), int(geo["Y"])

    def xdotool(self, *args):
        subprocess.run(["xdotool", *map(str, args)], env=self.env, check=True, timeout=30)

    def screen(self, x, y):
        """Screen pixel of window pixel (x, y)."""
        return round(x) + self.origin[0], round(y) + self.origin[1]

    def close(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(10)
        err = self.proc.stderr.read()
        assert "Traceback" not in err, err


@pytest.fixture
def window(screen):
    made = []

    def make(*args):
        made.append(Window(screen, *args))
        return made[-1]

    yield make
    for w in made:
        w.close()


def test_a_user_picks_drags_changes_level_and_brush_undoes_and_quits(window):
    w = window()
    events, ready = w.events, w.ready
    x, y = w.screen(ready["x"], ready["y"])
    w.xdotool("mousemove", x, y, "click", 1)  # a left click, as the help says
    assert events.next("picked")["vertex"] == ready["vertex"]

    # drag the sphere; the mesh must follow while the button is still down
    w.xdotool("mousemove", x, y, "mousedown", 1)
    for step in range(1, 11):
        w.xdotool("mousemove", x + 4 * step, y - 5 * step)
        time.sleep(0.03)
    during = [ev for ev in events.drain(1.0) if ev["event"] == "update"]
    w.xdotool("mouseup", 1)
    assert len(during) >= 2, f"the mesh followed {len(during)} time(s) during the drag"
    assert during[0]["moved"] > 0 and during[-1]["moved"] > during[0]["moved"]
    n_fine = ready["level_vertices"][-1]
    assert all(0 < ev["rows"] < n_fine / 2 for ev in during)  # only the changed rows written
    assert all(ev["drawn_error"] == 0.0 for ev in during)  # the window shows the editor's mesh
    # the vertex ends under the mouse
    assert np.hypot(*np.subtract(w.screen(*during[-1]["screen"]), (x + 40, y - 50))) <= 1.5
    events.drain(0.5)

    w.xdotool("key", "u")
    undone = events.next("undo")
    assert undone["moved"] == 0.0 and undone["drawn_error"] == 0.0  # the whole drag undone

    w.xdotool("key", "bracketright")
    level = events.next("level")
    assert level["level"] == 1 and level["cage_points"] == ready["level_vertices"][1]  # the cage is level 1
    w.xdotool("key", "plus")
    assert events.next("brush")["brush"] == 2
    w.xdotool("key", "minus")
    assert events.next("brush")["brush"] == 1

    w.xdotool("key", "q")
    events.next("closed")
    assert w.proc.wait(30) == 0


def test_a_slow_render_does_not_put_the_window_behind_the_mouse(window):
    # each render takes 0.25 s longer (a million quads without a GPU): the mouse's 12 moves
    # arrive during the first frame, and the window must catch up with the latest, not draw all
    w = window("slow")
    events, ready = w.events, w.ready
    x, y = w.screen(ready["x"], ready["y"])
    w.xdotool("mousemove", x, y, "click", 1)
    events.next("picked")
    events.drain(1.0)  # (the pick's own render)
    w.xdotool("mousemove", x, y, "mousedown", 1)
    renders0 = None
    for step in range(1, 13):
        w.xdotool("mousemove", x + 3 * step, y - 4 * step)
        time.sleep(0.02)
    during = [ev for ev in events.drain(2.0) if ev["event"] == "update"]
    w.xdotool("mouseup", 1)
    after = [ev for ev in events.drain(1.5) if ev["event"] == "update"]
    assert during, "the mesh did not follow during the drag"
    assert len(during) <= 6, f"{len(during)} frames for 12 mouse moves: not coalesced"
    renders0 = during[0]["renders"]
    frames = len(during) + len(after)
    # one render per frame at most (VTK's own render after each of the 12 moves is switched off)
    assert (after or during)[-1]["renders"] - renders0 <= frames
    # the slow fine mesh is drawn at a coarser level while it moves
    assert all(ev["preview"] is not None and ev["preview"] < 2 for ev in during)
    # the last frame shows the vertex under the mouse's last position, during the drag already
    assert np.hypot(*np.subtract(w.screen(*during[-1]["screen"]), (x + 36, y - 48))) <= 1.5
    w.xdotool("key", "q")
    events.next("closed")
