"""Benchmark: the whole Figure-13 pipeline on a mesh of several million faces.

The shipped semi-regular bunny (``data/bunny_semiregular.ply``, 19,200 quads, from a real scan)
is subdivided four more times with Catmull–Clark (4.9M quads, 4.9M vertices); then, as a user
of the editor would: ``Editor(fine, levels=2)`` (two levels of reverse Catmull–Clark with
local-frame details, local fairing of the coarse mesh and its inverse, all operators), one
``move_region`` edit and a second one, the full recompute that checks them, and writing the
result as binary PLY.

Each step is run once (they are minutes of work together, not microbenchmarks). Memory is
reported two ways: the peak of traced allocations during each step (``tracemalloc``; numpy and
scipy report to it) and the peak resident set (``VmHWM``) of the fresh process the bench runs in, both per
fine vertex.
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import mr  # noqa: E402
from mr import datasets  # noqa: E402


def _step(name, fn, log):
    tracemalloc.start()
    tracemalloc.reset_peak()
    t = time.perf_counter()
    out = fn()
    dt = time.perf_counter() - t
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    log.append((name, dt, peak))
    return out


def main(quick: bool = False) -> str:
    """The bench in a fresh process, so that its peak resident set is its own (``run_all``
    runs the other benches in this one, and memory they freed stays resident)."""
    args = [sys.executable, __file__, "--here"] + (["--quick"] if quick else [])
    return subprocess.run(args, capture_output=True, text=True, check=True).stdout.rstrip() + "\n"


def _peak_rss() -> int:
    """This process's peak resident set in bytes: ``VmHWM`` (``ru_maxrss`` would keep the
    parent's peak across the vfork + exec that started it), else ``ru_maxrss``."""
    try:
        return next(int(line.split()[1]) * 1024 for line in open("/proc/self/status") if line.startswith("VmHWM:"))
    except (OSError, StopIteration):
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # kB on Linux


def _run(quick: bool) -> str:
    extra = 1 if quick else 4
    log: list = []
    base = _step("read data/bunny_semiregular.ply", lambda: mr.read_mesh(datasets.data_path("bunny_semiregular.ply")), log)
    fine = _step(f"Catmull–Clark ×{extra} (the large input)", lambda: mr.catmull_clark(base, extra), log)
    n = fine.n_vertices
    ed = _step("Editor(fine, levels=2): decompose + fairing + operators",
               lambda: mr.Editor(fine, levels=2, omega=0.5, iterations=1, details="local"), log)
    c = int(np.argmax(ed.smooth.vertices[:, 2]))
    lift = 0.05 * fine.bbox_diagonal * np.array([0.0, 0.0, 1.0])
    _step("first edit: move_region (also builds the editor's lazy lookups)",
          lambda: ed.move_region(c, lift, radius=2.0), log)
    _step("second edit: move_region (incremental)", lambda: ed.move_region(c, lift, radius=2.0), log)
    changed = ed.last_edit.changed.size
    res = _step("the edited fine mesh (a copy of the positions)", lambda: ed.fine, log)
    full = _step("full recompute (check)", ed.full_recompute, log)
    err = float(np.abs(full.vertices - res.vertices).max() / fine.bbox_diagonal)
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "edited.ply")
        _step("write binary PLY", lambda: mr.write_mesh(path, res), log)
        size = os.path.getsize(path)
    rss = _peak_rss()
    lines = [
        "## Full pipeline on a large mesh",
        "",
        f"Shipped semi-regular bunny subdivided {extra} more times: {fine.n_faces:,} quads, {n:,} "
        "vertices; editor with two levels (local details), two region edits, the full recompute that "
        "checks them, binary PLY out. Each step once; traced peak = the largest traced allocation "
        "during that step (what the step itself needs on top of what is already held).",
        "",
        "| step | time (s) | traced peak (GB) | bytes per fine vertex |",
        "|---|---:|---:|---:|",
    ]
    for name, dt, peak in log:
        lines.append(f"| {name} | {dt:.2f} | {peak / 1e9:.2f} | {peak / n:,.0f} |")
    lines += [
        "",
        f"- process peak resident set: {rss / 1e9:.2f} GB = {rss / n:,.0f} bytes per fine vertex "
        f"(machine: 24 GiB); PLY written: {size / 1e6:.0f} MB",
        f"- incremental edit vs full recompute: max difference {err:.1e} of the diagonal"
        + f"; fine vertices recomputed by the second edit: {changed:,} (its incremental update: "
        f"{ed.last_edit.seconds * 1e3:.1f} ms of the step; the rest is finding the region)",
    ]
    return "\n".join(lines)


if __name__ == "__main__":
    print(_run("--quick" in sys.argv) if "--here" in sys.argv else main("--quick" in sys.argv))
