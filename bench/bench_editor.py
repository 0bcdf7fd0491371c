"""Editor cost on a ~1.2M-quad real scan: edits at levels 2, 3 and 5, build, full recompute, memory.

The mesh is the shipped semi-regular bunny (a real scan remeshed onto a 1,200-quad base, two
Catmull–Clark levels, projected onto the scan) subdivided three more times: 1,228,800 quads
whose coarsest level is the 1,200-quad base, so levels 2, 3 and 5 can all be peeled off.

Unit: one CSR product of the finest Catmull–Clark matrix (1.23M × 307k) with the (n, 3)
positions below it, best of 30 in the same run — the speed limit of one level of a full
update. Every figure is the wall time of the public call (first call included where said) as
a multiple of that unit. Peak memory comes from a fresh process that reads, subdivides, builds
the levels=5 editor and edits once (its ``VmHWM``: ``ru_maxrss`` would report the benchmark's own
peak, which a child started by vfork + exec inherits).
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

import mr  # noqa: E402

from _util import best_of, table  # noqa: E402

EDITS = 25
IDLE = 3.0  # seconds of rest before the rested calls
TOUCH_MB = 512


def _fine(extra: int):
    base = mr.datasets.load_data("bunny_semiregular")
    return mr.catmull_clark(base, extra) if extra else base


def _unit(fine0, extra):
    """One product of the finest CC matrix with the positions below it (best of 30)."""
    below = mr.catmull_clark(fine0, extra - 1) if extra > 1 else fine0
    S = mr.catmull_clark_matrix(below)
    X = np.ascontiguousarray(below.vertices)
    t, _ = best_of(lambda: S @ X, 30)
    return t, S.shape, S.nnz


def _edits(ed, level, rng, scale):
    """Wall times of ``EDITS`` public ``move`` calls at random vertices of ``level`` (out and back)."""
    n = ed.level_vertices(level).shape[0]
    times, changed = [], []
    for _ in range(EDITS):
        v = int(rng.integers(n))
        d = scale * rng.standard_normal(3)
        t = time.perf_counter()
        res = ed.move([v], d, level=level)
        times.append(time.perf_counter() - t)
        changed.append(res.changed.size)
    return float(np.median(times)), int(np.median(changed))


def _drag(ed, scale):
    """Median wall time of ``EDITS`` moves of one smooth coarse vertex (what a drag in the viewer does)."""
    v = int(np.argmax(ed.level_vertices(0)[:, 1]))
    times = []
    for k in range(EDITS + 1):
        t = time.perf_counter()
        ed.move([v], [0.0, scale * (1 if k % 2 else -1), 0.0])
        times.append(time.perf_counter() - t)
    return float(np.median(times[1:]))  # the first move finds the rows; the others reuse them


def _memory_probe(extra, levels):
    """Peak RSS (bytes) of read + subdivide + Editor(levels) + one edit, in a fresh process, and
    the wall times of that process's first build, edit, the same edit again after five others,
    full recompute and reconstruct (all after the first edit come after the peak is read: they
    are not part of it)."""
    code = f"""
import json, resource, sys, time
sys.path.insert(0, {str(Path(__file__).resolve().parent.parent)!r})
import mr
fine = mr.catmull_clark(mr.datasets.load_data("bunny_semiregular"), {extra})
t = time.perf_counter()
ed = mr.Editor(fine, levels={levels})
build = time.perf_counter() - t
t = time.perf_counter()
changed = ed.move([0], [0.0, 0.001, 0.0]).changed.size
edit = time.perf_counter() - t
try:  # the peak of this process's own memory: ru_maxrss keeps the parent's peak across a vfork + exec
    rss = next(int(line.split()[1]) * 1024 for line in open("/proc/self/status") if line.startswith("VmHWM:"))
except OSError:
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
for v in (5, 100, 400, 777, 1000):  # other edits, then vertex 0 again: its plans made anew
    ed.move([v], [0.0, 0.001, 0.0])
t = time.perf_counter()
ed.move([0], [0.0, -0.001, 0.0])
again = time.perf_counter() - t
t = time.perf_counter()
ed.full_recompute()
full = time.perf_counter() - t
del ed
mres = mr.decompose(fine, {levels})
t = time.perf_counter()
mres.reconstruct()
recon = time.perf_counter() - t
print(json.dumps(dict(rss=rss, n=fine.n_vertices, build=build, edit=edit, again=again, changed=int(changed), full=full, recon=recon)))
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(quick: bool = False) -> str:
    extra = 0 if quick else 3
    fine0 = mr.datasets.load_data("bunny_semiregular")
    fine = _fine(extra)

    def measure_unit():
        return _unit(fine0, max(extra, 1)) if not quick else _unit(mr.datasets.load_data("bunny_base"), 1)

    unit, shape, nnz = measure_unit()
    rng = np.random.default_rng(16)
    scale = 0.01 * fine.bbox_diagonal
    rows = []
    level_sets = (2,) if quick else (2, 3, 5)
    viewer_line = ""
    for levels in level_sets:
        t0 = time.perf_counter()
        ed = mr.Editor(fine, levels=levels, omega=0.5, iterations=1, details="local")
        t_build = time.perf_counter() - t0
        t_edit, changed = _edits(ed, 0, rng, scale)
        t_drag = _drag(ed, scale)
        t_fine, changed_fine = _edits(ed, levels, rng, scale * 0.1)
        t_full, full = best_of(ed.full_recompute, 1 if not quick else 2)
        err = float(np.abs(full.vertices - ed.level_vertices(levels)).max() / fine.bbox_diagonal)
        rows.append([f"levels={levels} ({ed.level_vertices(0).shape[0]:,} coarse vertices)",
                     f"{t_edit * 1e3:.1f} ms = {t_edit / unit:.3f}", f"{changed:,}",
                     f"{t_drag * 1e3:.1f} ms = {t_drag / unit:.3f}",
                     f"{t_fine * 1e3:.2f} ms = {t_fine / unit:.3f}", f"{changed_fine:,}",
                     f"{t_build:.2f} s = {t_build / unit:.0f}", f"{t_full * 1e3:.0f} ms = {t_full / unit:.1f}",
                     f"{err:.1e}"])
        if levels == level_sets[-1]:
            viewer_line = _viewer_drag(ed, unit)
        del ed
    recon_line = _reconstruct(fine, level_sets[-1], unit, 0 if quick else 3)
    mem = "" if quick else _memory_text(extra, unit) + "\n" + _touch_text()
    # the unit again at the end: it drifts with the machine within minutes, while the editor's
    # own calls (sorting, searching, Python) move far less; every ratio above uses the first
    unit_end = measure_unit()[0]
    return "\n".join([
        "## Editor: edit cost on a million-face scan",
        "",
        f"Fine mesh: the shipped semi-regular bunny{f' subdivided {extra} more times' if extra else ''} "
        f"({fine.n_faces:,} quads, {fine.n_vertices:,} vertices). Unit = one CSR product of the finest "
        f"Catmull–Clark matrix ({shape[0]:,} × {shape[1]:,}, {nnz:,} non-zeros) with the (n, 3) positions "
        f"below it, best of 30 in this run: **{unit * 1e3:.1f} ms** (measured again at the end of the run: "
        f"{unit_end * 1e3:.1f} ms). Edits: wall time of the public "
        f"`Editor.move` call, median of {EDITS} at random vertices (level 0: one smooth coarse vertex by 1% "
        "of the diagonal; fine level: one fine vertex by 0.1%); 'changed' = fine vertices recomputed "
        "(median); drag = the same smooth coarse vertex moved again (what the viewer does at every mouse "
        "event; each level reuses the row sets of the previous move). Build = `Editor(...)` wall time, the first of its levels in this process (the last paragraph gives a fresh process's first calls); full recompute = `Editor.full_recompute()` "
        "(S⁻¹ on every coarse vertex, every level's full product and frames, the state untouched); "
        "error = its max difference from the incremental state after all edits, relative to the diagonal. Goals (issue 16): level-0 edit ≤ 0.05 "
        "unit at levels=2, ≤ 0.15 at 3, ≤ 1 at 5; build ≤ 30 units; full recompute ≤ 8 units; ≤ 1 kB per "
        "fine vertex.",
        "",
        table(["editor", "level-0 edit (unit)", "changed", "drag: same vertex again (unit)",
               "fine-level edit (unit)", "changed",
               "build (unit)", "full recompute (unit)", "error"], rows),
        "",
        recon_line,
        "",
        viewer_line,
        mem,
    ]).rstrip() + "\n"


def _reconstruct(fine, levels, unit, rests: int = 3):
    """``Multires.reconstruct()`` of ``decompose(fine, levels)``: first call, best of 3, and
    ``rests`` calls each after IDLE seconds of rest (what the machine does to freed memory then)."""
    mres = mr.decompose(fine, levels)
    times, rested = [], []
    for _ in range(3):
        t = time.perf_counter()
        out = mres.reconstruct()
        times.append(time.perf_counter() - t)
    err = float(np.abs(out.vertices - fine.vertices).max() / fine.bbox_diagonal)
    del out
    for _ in range(rests):
        time.sleep(IDLE)
        t = time.perf_counter()
        mres.reconstruct()
        rested.append(time.perf_counter() - t)
    after = (f"; after {IDLE:g} s of rest {min(rested) / unit:.1f}–{max(rested) / unit:.1f} units ({rests} calls)"
             if rested else "")
    return (f"`Multires.reconstruct()` of `decompose(fine, {levels})` (local details): first call "
            f"{times[0] * 1e3:.0f} ms = {times[0] / unit:.1f} units, best of 3 {min(times) * 1e3:.0f} ms = "
            f"{min(times) / unit:.1f} units{after}; the input to {err:.0e} of the diagonal.")


def _touch_probe():
    """Seconds to write TOUCH_MB of memory in a fresh process: first, again at once after
    freeing it, and again after IDLE seconds of rest (twice each, in one child)."""
    code = f"""
import json, time
import numpy as np
def write():
    t = time.perf_counter(); a = np.ones({TOUCH_MB} << 17); t = time.perf_counter() - t; del a; return t
out = dict(first=write(), again=[], rested=[])
for _ in range(2):
    out["again"].append(write())
    time.sleep({IDLE})
    out["rested"].append(write())
print(json.dumps(out))
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def _touch_text():
    """Why first calls and calls after a rest cost more here: the kernel's free page reporting."""
    try:
        cmdline = Path("/proc/cmdline").read_text()
    except OSError:
        cmdline = ""
    reporting = next((w for w in cmdline.split() if w.startswith("page_reporting")), None)
    p = _touch_probe()
    ms = lambda s: f"{s / TOUCH_MB * 1e3:.2f}"  # noqa: E731  (ms per MB)
    return (f"\nFresh memory on this machine: writing {TOUCH_MB} MB took {ms(p['first'])} ms per MB as a "
            f"process's first, {'–'.join(ms(s) for s in sorted(p['again']))} again at once after freeing it, and "
            f"{'–'.join(ms(s) for s in sorted(p['rested']))} again after {IDLE:g} s of rest. "
            + (f"Its kernel reports free pages to the hypervisor (`{reporting}` in `/proc/cmdline`), which takes "
               "them back: memory a process freed and left for a second or two faults in from the host again, "
               "so a first call, or a call after a pause, pays for the fresh memory it writes."
               if reporting else "Its kernel does not report free pages to a hypervisor."))


def _viewer_drag(ed, unit):
    """The viewer's per-event drag update with rendering excluded (editor call + VTK array writes)."""
    from mr.viewer import drag_update_times

    t = float(np.median(drag_update_times(ed, events=EDITS)))
    return (f"Viewer drag update (`mr.viewer.drag_update_times`: editor call + in-place VTK point, normal "
            f"and highlight writes, rendering excluded), levels={ed.levels}, one smooth coarse vertex, "
            f"median of {EDITS} drag events: **{t * 1e3:.1f} ms = {t / unit:.3f} unit**.")


FRESH_RUNS = 3  # fresh processes: one first call is noisy here (the same edit varies by ±50 % between calls)


def _memory_text(extra, unit):
    probes = [_memory_probe(extra, 5) for _ in range(FRESH_RUNS)]
    n = probes[0]["n"]
    rss = max(p["rss"] for p in probes)

    def spread(key, scale=1.0, fmt="{:.0f}", unit_fmt="{:.0f}"):
        v = sorted(p[key] for p in probes)
        mid = v[len(v) // 2]
        return (f"{fmt.format(mid * scale)} = {unit_fmt.format(mid / unit)} "
                f"({unit_fmt.format(v[0] / unit)}–{unit_fmt.format(v[-1] / unit)})")

    return (f"\nPeak resident memory of read + subdivide + `Editor(levels=5)` + one edit, fresh process (the "
            f"largest of {FRESH_RUNS}): **{rss / 1e9:.2f} GB = {rss / n:,.0f} bytes per fine vertex** ({n:,} fine "
            f"vertices). The first calls of those {FRESH_RUNS} processes, median in seconds or ms = units "
            f"(range in units): build {spread('build', 1, '{:.2f} s')}, "
            f"edit (the smooth vertex 0, {probes[0]['changed']:,} fine vertices change) "
            f"{spread('edit', 1e3, '{:.1f} ms', '{:.2f}')} (the same edit after five others at other vertices: "
            f"{spread('again', 1e3, '{:.1f} ms', '{:.2f}')}), "
            f"full recompute {spread('full', 1e3, '{:.0f} ms', '{:.1f}')}, "
            f"`decompose(fine, 5).reconstruct()` {spread('recon', 1e3, '{:.0f} ms', '{:.1f}')}.")

if __name__ == "__main__":
    print(main("--quick" in sys.argv))
