"""The Figure-13 multiresolution editor (paper §5.2; docs/design.md §1, §7).

=====================  ===============================================================
module                 what it holds
=====================  ===============================================================
:mod:`.editor`         :class:`Editor` (incremental local updates, undo/redo) and
                       :class:`EditResult`
:mod:`.session`        the session file format: atomic save, checked load, checksum
:mod:`.pipeline`       the scripted Figure-13 pipeline of ``mr demo`` and its panels a–f
=====================  ===============================================================

Examples
--------
>>> import mr
>>> ed = mr.editor.Editor(mr.catmull_clark(mr.shapes.torus(6, 4)), levels=1)
>>> ed.last_edit is None
True
"""

from .editor import EditResult, Editor
from .pipeline import figure13, render_figure13
from .session import load_session, save_session

__all__ = ["Editor", "EditResult", "figure13", "render_figure13", "save_session", "load_session"]
