"""Catmull–Clark: mr against pymeshlab on the same meshes, in the same run.

Measured: one level from a 500×500 quad torus (250k → 1M quads), including building the
operator from the coarse topology, and the apply alone (the matvec path used when the topology
is fixed, as in the editor). pymeshlab's CC is run on the same mesh, one iteration.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


import mr  # noqa: E402
from mr import shapes  # noqa: E402
from mr.subdivision import CatmullClark  # noqa: E402

from _util import best_of, peak_memory, table  # noqa: E402


def _pymeshlab_cc(mesh):
    import pymeshlab

    ms = pymeshlab.MeshSet()
    ms.add_mesh(mesh.to_pymeshlab())
    ms.meshing_surface_subdivision_catmull_clark(iterations=1)
    return ms.current_mesh().face_number()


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
