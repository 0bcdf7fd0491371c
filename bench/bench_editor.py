"""Editor cost on a ~1.2M-quad real scan: edits at levels 2, 3 and 5, build, full recompute, memory.

The mesh is the shipped semi-regular bunny (a real scan remeshed onto a 1,200-quad base, two
Catmull–Clark levels, projected onto the scan) subdivided three more times: 1,228,800 quads
whose coarsest level is the 1,200-quad base, so levels 2, 3 and 5 can all be peeled off.

Unit: one CSR product of the finest Catmull–Clark matrix (1.23M × 307k) with the (n, 3)
positions below it — the speed limit of one level of a full update. Every figure is the wall
time of the public call (first call included where said) as a multiple of the unit measured
around it (:class:`Yardstick`): this machine's speed drifts by up to 2× within one run (53 ms
at the start of a run, 30 ms at its end), so a unit measured once would turn that drift into
the ratios. Peak memory comes from a fresh process that reads, subdivides, builds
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

from _util import table  # noqa: E402

EDITS = 25
BUILDS = 3  # builds and full recomputes of each editor (median and range of their ratios)
IDLE = 3.0  # seconds of rest before the rested calls
TOUCH_MB = 512


def _fine(extra: int):
    base = mr.datasets.load_data("bunny_semiregular")
    return mr.catmull_clark(base, extra) if extra else base


class Yardstick:
    """The unit, measured around every measurement of the benchmark.

    Each measurement gets its own unit: the best of the products run just before it and just
    after it (:meth:`unit`; none run between the calls of a measurement, whose caches they
    would flush). The best (fastest) product is the strictest yardstick. A call and the
    products that judge it see the same machine, whose speed drifts by up to 2× within
    minutes here.
    """

    AROUND = 8  # products before and after a measurement

    def __init__(self, base, extra):
        below = mr.catmull_clark(base, extra - 1) if extra > 1 else base
        self.S = mr.catmull_clark_matrix(below)
        self.X = np.ascontiguousarray(below.vertices)
        self.samples: list[float] = []
        self.units: list[float] = []  # every measurement's unit, for the range in the text

    def sample(self, k: int = 1) -> None:
        for _ in range(k):
            t = time.perf_counter()
            self.S @ self.X
            self.samples.append(time.perf_counter() - t)

    def start(self) -> int:
        """Begin a measurement: products before it; returns where its samples start."""
        at = len(self.samples)
        self.sample(self.AROUND)
        return at

    def unit(self, at: int) -> float:
        """End the measurement begun at ``at``: products after it; its unit."""
        self.sample(self.AROUND)
        u = min(self.samples[at:])
        self.units.append(u)
        return u

    def timed(self, fn):
        """(seconds, unit, result) of one call of ``fn`` between products."""
        at = self.start()
        t = time.perf_counter()
        out = fn()
        t = time.perf_counter() - t
        return t, self.unit(at), out

    def repeated(self, fn, repeat: int):
        """(seconds, unit) of ``repeat`` calls of ``fn`` in the order they ran, each between
        products, and the last result."""
        runs, out = [], None
        for _ in range(repeat):
            out = None  # (the last result is released before the next call makes its own)
            t, u, out = self.timed(fn)
            runs.append((t, u))
        return runs, out


def _edits(ed, level, rng, scale, ys):
    """Median wall time of ``EDITS`` public ``move`` calls at random vertices of ``level``, its
    unit, and the median rows changed."""
    n = ed.level_vertices(level).shape[0]
    times, changed = [], []
    at = ys.start()
    for _ in range(EDITS):
        v = int(rng.integers(n))
        d = scale * rng.standard_normal(3)
        t = time.perf_counter()
        res = ed.move([v], d, level=level)
        times.append(time.perf_counter() - t)
        changed.append(res.changed.size)
    return float(np.median(times)), ys.unit(at), int(np.median(changed))


def _drag(ed, scale, ys):
    """Median wall time of ``EDITS`` moves of one smooth coarse vertex (what a drag in the
    viewer does) and its unit (the products between the moves would not be there in a drag:
    they run before and after)."""
    v = int(np.argmax(ed.level_vertices(0)[:, 1]))
    times = []
    at = ys.start()
    for k in range(EDITS + 1):
        t = time.perf_counter()
        ed.move([v], [0.0, scale * (1 if k % 2 else -1), 0.0])
        times.append(time.perf_counter() - t)
    return float(np.median(times[1:])), ys.unit(at)  # the first move finds the rows; the others reuse them


def _spread(runs, scale=1.0, fmt="{:.2f} s", unit_fmt="{:.0f}", first: bool = True):
    """``runs`` (seconds, unit), in the order they ran, as 'median time = median ratio (range of
    the ratios; the first call's ratio, if ``first``)'."""
    ratios = sorted(t / u for t, u in runs)
    text = f"{fmt.format(float(np.median([t for t, _ in runs])) * scale)} = {unit_fmt.format(float(np.median(ratios)))}"
    if len(runs) > 1:
        then = f"; first {unit_fmt.format(runs[0][0] / runs[0][1])}" if first else ""
        text += f" ({unit_fmt.format(ratios[0])}–{unit_fmt.format(ratios[-1])}{then})"
    return text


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
    fine = _fine(extra)
    ys = Yardstick(mr.datasets.load_data("bunny_base" if quick else "bunny_semiregular"), 1 if quick else extra)
    ys.sample(30)
    unit_start = min(ys.samples)
    rng = np.random.default_rng(16)
    scale = 0.01 * fine.bbox_diagonal
    rows = []
    level_sets = (2,) if quick else (2, 3, 5)
    viewer_line = ""
    for levels in level_sets:
        builds, ed = ys.repeated(lambda: mr.Editor(fine, levels=levels, omega=0.5, iterations=1, details="local"),
                                 BUILDS)
        t_edit, u_edit, changed = _edits(ed, 0, rng, scale, ys)
        t_drag, u_drag = _drag(ed, scale, ys)
        t_fine, u_fine, changed_fine = _edits(ed, levels, rng, scale * 0.1, ys)
        fulls, full = ys.repeated(ed.full_recompute, BUILDS)
        err = float(np.abs(full.vertices - ed.level_vertices(levels)).max() / fine.bbox_diagonal)
        del full
        rows.append([f"levels={levels} ({ed.level_vertices(0).shape[0]:,} coarse vertices)",
                     f"{t_edit * 1e3:.1f} ms = {t_edit / u_edit:.3f}", f"{changed:,}",
                     f"{t_drag * 1e3:.1f} ms = {t_drag / u_drag:.3f}",
                     f"{t_fine * 1e3:.2f} ms = {t_fine / u_fine:.3f}", f"{changed_fine:,}",
                     _spread(builds), _spread(fulls, 1e3, "{:.0f} ms", "{:.1f}"),
                     f"{err:.1e}"])
        if levels == level_sets[-1]:
            viewer_line = _viewer_drag(ed, ys)
        del ed
    recon_line = _reconstruct(fine, level_sets[-1], ys, 0 if quick else 3)
    mem = "" if quick else _memory_text(extra, ys) + "\n" + _touch_text()
    ys.sample(30)
    unit_end = min(ys.samples[-30:])
    S = ys.S
    return "\n".join([
        "## Editor: edit cost on a million-face scan",
        "",
        f"Fine mesh: the shipped semi-regular bunny{f' subdivided {extra} more times' if extra else ''} "
        f"({fine.n_faces:,} quads, {fine.n_vertices:,} vertices). Unit = one CSR product of the finest "
        f"Catmull–Clark matrix ({S.shape[0]:,} × {S.shape[1]:,}, {S.nnz:,} non-zeros) with the (n, 3) positions "
        f"below it, measured around every figure: each figure is divided by the best of the {Yardstick.AROUND} "
        f"products run just before it and the {Yardstick.AROUND} just after it (for edits, before and after the "
        f"{EDITS}). Best of 30 products **{unit_start * 1e3:.2f} ms** at the start of this run, "
        f"{unit_end * 1e3:.2f} ms at its end; the figures' units ranged over "
        f"{min(ys.units) * 1e3:.2f}–{max(ys.units) * 1e3:.2f} ms. Edits: wall time of the public "
        f"`Editor.move` call, median of {EDITS} at random vertices (level 0: one smooth coarse vertex by 1% "
        "of the diagonal; fine level: one fine vertex by 0.1%); 'changed' = fine vertices recomputed "
        "(median); drag = the same smooth coarse vertex moved again (what the viewer does at every mouse "
        "event; each level reuses the row sets of the previous move). Build = `Editor(...)` wall time, median "
        f"of {BUILDS} in this process and median ratio (in brackets their range and the first call's ratio; the "
        "first build of levels=2 also makes the input mesh's own tables, which the others reuse; the last "
        "paragraph gives a fresh process's first calls); full recompute = `Editor.full_recompute()`, "
        f"median of {BUILDS} (S⁻¹ on every coarse vertex, every level's full product and frames, the "
        "state untouched); error = its max difference from the incremental state after all edits, relative to "
        "the diagonal. Goals (issue 16): level-0 edit ≤ 0.05 "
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


def _reconstruct(fine, levels, ys, rests: int = 3):
    """``Multires.reconstruct()`` of ``decompose(fine, levels)``: first call, best of 3, and
    ``rests`` calls each after IDLE seconds of rest (what the machine does to freed memory then)."""
    mres = mr.decompose(fine, levels)
    times, units, rested = [], [], []
    for _ in range(3):
        t, u, out = ys.timed(mres.reconstruct)
        times.append(t)
        units.append(u)
    err = float(np.abs(out.vertices - fine.vertices).max() / fine.bbox_diagonal)
    del out
    for _ in range(rests):
        time.sleep(IDLE)
        t = time.perf_counter()
        mres.reconstruct()
        t = time.perf_counter() - t
        at = ys.start()  # (after: products before it would end the rest)
        rested.append(t / ys.unit(at))
    after = (f"; after {IDLE:g} s of rest {min(rested):.1f}–{max(rested):.1f} units ({rests} calls)"
             if rested else "")
    best = int(np.argmin(np.divide(times, units)))
    return (f"`Multires.reconstruct()` of `decompose(fine, {levels})` (local details): first call "
            f"{times[0] * 1e3:.0f} ms = {times[0] / units[0]:.1f} units, best ratio of 3 {times[best] * 1e3:.0f} ms = "
            f"{times[best] / units[best]:.1f} units{after}; the input to {err:.0e} of the diagonal.")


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


def _viewer_drag(ed, ys):
    """The viewer's per-event drag update with rendering excluded (editor call + VTK array writes)."""
    from mr.viewer import drag_update_times

    at = ys.start()
    t = float(np.median(drag_update_times(ed, events=EDITS)))
    unit = ys.unit(at)
    return (f"Viewer drag update (`mr.viewer.drag_update_times`: editor call + in-place VTK point, normal "
            f"and highlight writes, rendering excluded), levels={ed.levels}, one smooth coarse vertex, "
            f"median of {EDITS} drag events: **{t * 1e3:.1f} ms = {t / unit:.3f} unit**.")


FRESH_RUNS = 5  # fresh processes: one first call is noisy here (the same build varies 22–35 units between processes)


def _memory_text(extra, ys):
    # each fresh process is judged by the products this process runs just before and after it
    # (it waits for the child meanwhile: the child has the machine to itself)
    probes = []
    for _ in range(FRESH_RUNS):
        at = ys.start()
        probe = _memory_probe(extra, 5)
        probe["unit"] = ys.unit(at)
        probes.append(probe)
    n = probes[0]["n"]
    rss = max(p["rss"] for p in probes)

    def spread(key, scale=1.0, fmt="{:.0f}", unit_fmt="{:.0f}"):  # (every process's call is a first call)
        return _spread([(p[key], p["unit"]) for p in probes], scale, fmt, unit_fmt, first=False)

    return (f"\nPeak resident memory of read + subdivide + `Editor(levels=5)` + one edit, fresh process (the "
            f"largest of {FRESH_RUNS}): **{rss / 1e9:.2f} GB = {rss / n:,.0f} bytes per fine vertex** ({n:,} fine "
            f"vertices). The first calls of those {FRESH_RUNS} processes, median in seconds or ms and median in "
            f"units (range in units), each process judged by the products this process ran just before and just "
            f"after it (the child runs alone meanwhile, for 10–20 s: reading, subdividing, the calls below): build {spread('build', 1, '{:.2f} s')}, "
            f"edit (the smooth vertex 0, {probes[0]['changed']:,} fine vertices change) "
            f"{spread('edit', 1e3, '{:.1f} ms', '{:.2f}')} (the same edit after five others at other vertices: "
            f"{spread('again', 1e3, '{:.1f} ms', '{:.2f}')}), "
            f"full recompute {spread('full', 1e3, '{:.0f} ms', '{:.1f}')}, "
            f"`decompose(fine, 5).reconstruct()` {spread('recon', 1e3, '{:.0f} ms', '{:.1f}')}.")

if __name__ == "__main__":
    print(main("--quick" in sys.argv))
