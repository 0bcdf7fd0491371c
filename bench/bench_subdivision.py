"""Catmull–Clark: mr against pymeshlab on the same meshes, in the same run.

Measured: one level from a 500×500 quad torus (250k → 1M quads), including building the
operator from the coarse topology, and the apply alone (the matvec path used when the topology
is fixed, as in the editor). pymeshlab's CC is run on the same mesh, one iteration.

Creased: the same level with 10 % of the edges sharp (a fixed random choice, a third each
infinitely sharp, 1.5 and 3), against the uncreased level in the same run, interleaved (issue
19: at most 1.3×). The creased mesh is built inside the timed call (mesh with its sharpness +
operator + subdivide, the fine mesh carrying its decremented sharpness).
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


import mr  # noqa: E402
import mr.creases  # noqa: E402
from mr import shapes  # noqa: E402
from mr.subdivision import CatmullClark  # noqa: E402

from _util import best_of, interleaved, peak_memory, table  # noqa: E402

import numpy as np  # noqa: E402


def _pymeshlab_cc(mesh):
    import pymeshlab

    ms = pymeshlab.MeshSet()
    ms.add_mesh(mesh.to_pymeshlab())
    ms.meshing_surface_subdivision_catmull_clark(iterations=1)
    return ms.current_mesh().face_number()


def creased_sharpness(mesh, fraction=0.1, seed=19):
    """(n_edges,) sharpness: ``fraction`` of the edges, chosen at random with ``seed``, a third
    each infinitely sharp, 1.5 and 3; the rest smooth."""
    rng = np.random.default_rng(seed)
    k = int(round(fraction * mesh.n_edges))
    es = np.zeros(mesh.n_edges)
    es[rng.choice(mesh.n_edges, k, replace=False)] = rng.choice([mr.creases.INFINITE, 1.5, 3.0], k)
    return es


def creased_vs_plain(torus, repeat=3):
    """Best-of-``repeat`` wall and user times of one creased and one uncreased CC level,
    interleaved; returns ``(best, user, fine_creased, n_sharp)``."""
    es = creased_sharpness(torus)
    args = (torus.vertices, torus.face_indices, torus.face_offsets)
    fns = {
        "plain": lambda: mr.catmull_clark(mr.Mesh.from_flat(*args, validate=False), 1),
        "creased": lambda: mr.catmull_clark(mr.Mesh.from_flat(*args, validate=False, edge_sharpness=es), 1),
    }
    best, outs, user = interleaved(fns, repeat, user_time=True)
    assert outs["creased"].has_creases and outs["creased"].n_faces == outs["plain"].n_faces
    return best, user, outs["creased"], int(np.count_nonzero(es))


def main(quick: bool = False) -> str:
    size = 60 if quick else 500
    torus = shapes.torus(size, size)
    rows = []
    # fresh mesh each call so no topology cache is reused between repeats
    fresh = lambda: mr.Mesh.from_flat(torus.vertices, torus.face_indices, torus.face_offsets, validate=False)  # noqa: E731
    t_full, fine = best_of(lambda: mr.catmull_clark(fresh(), 1), 3)
    cc = CatmullClark(torus)
    t_apply, _ = best_of(lambda: cc.apply(torus.vertices), 5)
    t_pml, nf = best_of(lambda: _pymeshlab_cc(torus), 1 if not quick else 1)
    assert fine.n_faces == 4 * torus.n_faces
    mem = peak_memory(lambda: mr.catmull_clark(fresh(), 1))
    rows.append(["mr: build operator + subdivide", f"{t_full * 1e3:.0f} ms", f"{t_pml / t_full:.1f}× faster"])
    rows.append(["mr: apply only (fixed topology)", f"{t_apply * 1e3:.1f} ms", f"{t_pml / t_apply:.0f}× faster"])
    rows.append(["pymeshlab meshing_surface_subdivision_catmull_clark", f"{t_pml * 1e3:.0f} ms", "1×"])
    best, user, fine_c, n_sharp = creased_vs_plain(torus)
    ratio, ratio_user = best["creased"] / best["plain"], user["creased"] / user["plain"]
    crows = [
        ["mr: uncreased level (build + subdivide)", f"{best['plain'] * 1e3:.0f} ms",
         f"{user['plain'] * 1e3:.0f} ms", "1×"],
        [f"mr: creased level, {n_sharp:,} sharp edges (10 %)", f"{best['creased'] * 1e3:.0f} ms",
         f"{user['creased'] * 1e3:.0f} ms", f"{ratio:.2f}× (user {ratio_user:.2f}×)"],
    ]
    text = [
        "## Catmull–Clark subdivision",
        "",
        f"One level of a {size}×{size} quad torus ({torus.n_faces:,} → {fine.n_faces:,} quads, "
        f"{fine.n_vertices:,} fine vertices), best of 3. Peak traced memory of mr's full level: "
        f"{mem / 2**20:.0f} MiB ({mem / fine.n_vertices:.0f} bytes per fine vertex). "
        "pymeshlab's output differs in its vertex rule (see tests/test_subdivision.py).",
        "",
        table(["what", "time", "vs pymeshlab"], rows),
        "",
        f"Creased vs uncreased, the same level, interleaved, best of 3 (issue 19's bound: 1.3×): "
        f"{n_sharp:,} of {torus.n_edges:,} edges sharp (a third each infinite, 1.5, 3; fixed "
        f"seed), the creased call building its mesh with the sharpness; its fine mesh carries "
        f"{int(np.count_nonzero(fine_c.edge_sharpness)):,} sharp edges. User CPU time is given "
        "too: it leaves out the kernel's page faults, which swing the wall time on this VM.",
        "",
        table(["what", "wall", "user", "creased / uncreased"], crows),
        "",
        "OpenSubdiv cannot be run side by side here: the package index has no `opensubdiv` wheel, "
        "and usd-core's `pxr.PxOsd` exposes topology types, not the refiner. Against the ~0.2 s "
        f"quoted for this size our full level is {t_full / 0.2:.1f}× (a quoted figure from another "
        "machine, not a measurement).",
    ]
    if not quick:
        # the real quad-paired bunny: pymeshlab fails, mr does not
        import time

        base = mr.datasets.quad_scan("bunny", 1000)
        t = time.perf_counter()
        try:
            _pymeshlab_cc(base)
            status = "ok"
        except Exception as exc:  # pymeshlab's own exception type
            status = f"fails: {str(exc).splitlines()[-1].strip()}"
        t = time.perf_counter() - t
        tm, f2 = best_of(lambda: mr.catmull_clark(base, 1), 3)
        text += [
            "",
            f"Real quad-paired bunny ({base.n_faces} quads): pymeshlab {status} after {t:.1f} s; "
            f"mr subdivides it in {tm * 1e3:.1f} ms ({f2.n_faces} quads).",
        ]
    return "\n".join(text)


if __name__ == "__main__":
    print(main("--quick" in sys.argv))
