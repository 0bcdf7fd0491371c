"""The notebooks run top to bottom and print no warning or log line.

Each chapter is executed with nbclient (``make test`` runs this file) and every output
is inspected: a stderr stream (warnings, VTK's or pymeshlab's log lines, tracebacks), an error,
or a warning's text in stdout fails the test. A cell that raises a warning on purpose and
explains it in the notebook carries the cell tag ``expected-warning``; its stderr may hold
warnings (``...Warning: ...`` lines) and nothing else.

The execution test is marked slow (``make check`` leaves it out, ``make test`` runs it). The nine
chapters take about 80–90 s together on 2 cores (notebooks/README.md).
"""

import os
import re
from pathlib import Path

import pytest

NOTEBOOKS = sorted((Path(__file__).resolve().parent.parent / "notebooks").glob("[0-9]*.ipynb"))
EXPECTED_TAG = "expected-warning"
#: What is not allowed in stdout either: a warning printed there, or a library's log line.
NOISE = re.compile(r"Warning:|WARN\||\bERROR\b|Traceback|\x1b\[|Mesh has \d+ vert")
#: The only stderr a tagged cell may write: warnings.warn's two lines per warning.
WARNING_LINE = re.compile(r"^\S.*:\d+: \w*Warning: |^\s+\S")


def _execute(path):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    nb = nbformat.read(path, as_version=4)
    env = {"MPLBACKEND": "Agg", "PYVISTA_OFF_SCREEN": "true"}
    old = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    try:
        nbclient.NotebookClient(nb, timeout=600, kernel_name="python3",
                                resources={"metadata": {"path": str(path.parent)}}).execute()
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    return nb


def noise(nb):
    """(cell index, text) of every output that is a warning or log line not allowed there."""
    found = []
    for i, cell in enumerate(nb.cells):
        if cell.cell_type != "code":
            continue
        expected = EXPECTED_TAG in cell.get("metadata", {}).get("tags", [])
        for out in cell.get("outputs", []):
            kind = out.get("output_type")
            if kind == "error":
                found.append((i, f"{out.get('ename')}: {out.get('evalue')}"))
            elif kind == "stream" and out.get("name") == "stderr":
                text = out.get("text", "")
                bad = [ln for ln in text.splitlines() if ln.strip()
                       and not (expected and WARNING_LINE.match(ln))]
                if bad:
                    found.append((i, "\n".join(bad)))
            elif kind == "stream":
                text = out.get("text", "")
                if NOISE.search(text):
                    found.append((i, text))
    return found


def test_noise_detector_flags_log_lines_and_untagged_warnings():
    nbformat = pytest.importorskip("nbformat")
    v4 = nbformat.v4
    warn = "/tmp/x.py:3: ConditioningWarning: estimate\n  y = f(x)\n"
    cells = [v4.new_code_cell("a"), v4.new_code_cell("b"), v4.new_code_cell("c"),
             v4.new_code_cell("d")]
    cells[0].outputs = [v4.new_output("stream", name="stderr", text=warn)]
    cells[1].metadata["tags"] = [EXPECTED_TAG]
    cells[1].outputs = [v4.new_output("stream", name="stderr", text=warn)]
    cells[2].outputs = [v4.new_output("stream", name="stdout", text="Mesh has 64 vert and 0 faces\n")]
    cells[3].metadata["tags"] = [EXPECTED_TAG]
    cells[3].outputs = [v4.new_output(
        "stream", name="stderr",
        text="\x1b[0m2026 vtkXOpenGLRenderWindow.:1452  WARN| bad X server connection\n")]
    nb = v4.new_notebook(cells=cells)
    assert [i for i, _ in noise(nb)] == [0, 2, 3]


@pytest.mark.slow
@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs_without_noise(path):
    nb = _execute(path)
    found = noise(nb)
    assert not found, "\n\n".join(f"{path.name}, cell {i}:\n{text}" for i, text in found)
