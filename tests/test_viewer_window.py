"""The viewer in a real window on a virtual X screen (Xvfb), driven by real X events (xdotool):
a click picks, the fine mesh follows a drag of the sphere while the button is still down, keys
change the level and the brush, ``u`` undoes the drag, ``q`` closes the window.

tests/test_viewer.py drives the same callbacks off screen; this test checks that VTK really
delivers a user's mouse and keys to them. It needs the ``Xvfb`` and ``xdotool`` programs
(Debian packages xvfb and xdotool; .ci/run installs them). Without them it is skipped, unless
``MR_REQUIRE_WINDOW=1`` (set by .ci/run), when their absence fails it.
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
    env = {k: v for k, v in os.environ.items() if k != "PYVISTA_OFF_SCREEN"}
    env["DISPLAY"] = f":{number}"
    yield env
    xvfb.terminate()
    xvfb.wait(10)


def _xdotool(env, *args):
    subprocess.run(["xdotool", *map(str, args)], env=env, check=True, timeout=30)


def test_a_user_picks_drags_changes_level_and_brush_undoes_and_quits(screen):
    env = screen
    proc = subprocess.Popen([sys.executable, str(DRIVER)], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        events = Events(proc.stdout)
        ready = events.next("ready")
        x, y = round(ready["x"]), round(ready["y"])
        # the window's place on the screen (no window manager: usually the corner)
        out = subprocess.run(["xdotool", "search", "--sync", "--name", "PyVista", "getwindowgeometry", "--shell"],
                             env=env, capture_output=True, text=True, timeout=30, check=True).stdout
        geo = dict(line.split("=", 1) for line in out.split() if "=" in line)
        assert [int(geo["WIDTH"]), int(geo["HEIGHT"])] == ready["size"]
        x, y = x + int(geo["X"]), y + int(geo["Y"])

        _xdotool(env, "mousemove", x, y, "click", 1)  # a left click, as the help says
        assert events.next("picked")["vertex"] == ready["vertex"]

        # drag the sphere; the mesh must follow while the button is still down
        _xdotool(env, "mousemove", x, y, "mousedown", 1)
        for step in range(1, 11):
            _xdotool(env, "mousemove", x + 4 * step, y - 5 * step)
            time.sleep(0.03)
        during = [ev for ev in events.drain(1.0) if ev["event"] == "update"]
        _xdotool(env, "mouseup", 1)
        assert len(during) >= 2, f"the mesh followed {len(during)} time(s) during the drag"
        assert during[0]["moved"] > 0 and during[-1]["moved"] > during[0]["moved"]
        n_fine = ready["level_vertices"][-1]
        assert all(0 < ev["rows"] < n_fine / 2 for ev in during)  # only the changed rows written
        assert all(ev["drawn_error"] == 0.0 for ev in during)  # the window shows the editor's mesh
        events.drain(0.5)

        _xdotool(env, "key", "u")
        undone = events.next("undo")
        assert undone["moved"] == 0.0 and undone["drawn_error"] == 0.0  # the whole drag undone

        _xdotool(env, "key", "bracketright")
        level = events.next("level")
        assert level["level"] == 1 and level["cage_points"] == ready["level_vertices"][1]  # the cage is level 1
        _xdotool(env, "key", "plus")
        assert events.next("brush")["brush"] == 2
        _xdotool(env, "key", "minus")
        assert events.next("brush")["brush"] == 1

        _xdotool(env, "key", "q")
        events.next("closed")
        assert proc.wait(30) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)
        err = proc.stderr.read()
    assert "Traceback" not in err, err
