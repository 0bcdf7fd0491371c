"""Benchmark: local fairing (Eq. 17) and its local inverse (Eq. 18) against their peers.

Measured side by side in one process (best of several repeats, ``time.perf_counter``):

* the speed limit: one plain CSR matvec ``W @ V`` with the row-normalized adjacency of the same
  mesh, V (n, 3) — every colour step has to read each moved vertex's ring once, so a full
  fairing iteration cannot be cheaper than about one such matvec;
* ``LocalFairing.apply`` / ``.inverse`` (1 iteration and 5 iterations; layouts "permuted"
  (classes contiguous, in-place CSR kernel) and "global" (index gather/scatter));
* pymeshlab's ``apply_coord_laplacian_smoothing`` (1 step, the mesh triangulated);
* undoing an explicit Laplacian smoothing ``(1 − λ) I + λ W`` (λ = 0.5) by a sparse LU solve
  with 10 anchor rows (``scipy.sparse.linalg.splu``, MMD(AᵀA) ordering; factorization and
  solve timed separately) — the anchor-point inverse the paper replaces.

Run ``.venv/bin/python bench/bench_fairing.py``; ``main(quick=True)`` is the smoke test.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from _util import best_of  # noqa: E402

import mr  # noqa: E402
from mr import datasets  # noqa: E402
from mr.fairing import LocalFairing, fairing_weights  # noqa: E402


def _fairing_rows(name: str, mesh: mr.Mesh, repeat: int) -> list[str]:
    V = np.array(mesh.vertices)
    W = fairing_weights(mesh, boundary="free")  # plain row-normalized adjacency: the speed limit
    t_mv = best_of(lambda: W @ V, repeat)[0]
    rows = []
    for layout in ("permuted", "global"):
        t0 = time.perf_counter()
        f1 = LocalFairing(mesh, 0.5, 1, layout=layout)
        t_build = time.perf_counter() - t0
        f5 = LocalFairing(mesh, 0.5, 5, coloring=f1.coloring, layout=layout)
        K = len(f1.classes)
        t_a1 = best_of(lambda: f1.apply(V), repeat)[0]
        t_i1 = best_of(lambda: f1.inverse(V), repeat)[0]
        t_a5 = best_of(lambda: f5.apply(V), repeat)[0]
        # a plain matvec restricted to one class's rows (allocating output), the per-step peer
        Wc = sp.csr_array(W[f1.classes[0]])
        t_cls = best_of(lambda: Wc @ V, repeat)[0]
        per_step = t_a5 / (5 * K)
        rows.append(
            f"| {name} | {mesh.n_vertices:,} | {K} | {layout} | {1e3 * t_mv:.3g} | "
            f"{1e3 * t_a1:.3g} ({t_a1 / t_mv:.2f}×) | {1e3 * t_i1:.3g} ({t_i1 / t_mv:.2f}×) | "
            f"{1e3 * per_step:.3g} ({per_step / t_mv:.2f}× full, {per_step / t_cls:.2f}× class rows) | "
            f"{t_build:.2f} s |"
        )
    return rows


def _pymeshlab_row(name: str, mesh: mr.Mesh, repeat: int) -> str:
    import pymeshlab

    V = np.array(mesh.vertices)
    W = fairing_weights(mesh, boundary="free")
    t_mv = best_of(lambda: W @ V, repeat)[0]
    f = LocalFairing(mesh, 0.5, 1)
    t_a1 = best_of(lambda: f.apply(V), repeat)[0]
    ms = pymeshlab.MeshSet()
    ms.add_mesh(mesh.triangulate().to_pymeshlab())
    t_pml = best_of(lambda: ms.apply_coord_laplacian_smoothing(stepsmoothnum=1, cotangentweight=False), max(2, repeat // 2))[0]
    return (f"| pymeshlab Laplacian, 1 step (triangulated) | {name} | {mesh.n_vertices:,} | {1e3 * t_pml:.3g} | "
            f"{t_pml / t_mv:.1f}× matvec; {t_pml / t_a1:.1f}× our apply |")


def _lu_rows(name: str, mesh: mr.Mesh, repeat: int) -> list[str]:
    n = mesh.n_vertices
    V = np.array(mesh.vertices)
    W = fairing_weights(mesh, boundary="free")
    t_mv = best_of(lambda: W @ V, repeat)[0]
    f = LocalFairing(mesh, 0.5, 1)
    t_inv = best_of(lambda: f.inverse(V), repeat)[0]
    lam = 0.5
    A = sp.csr_array((1 - lam) * sp.eye_array(n) + lam * W)  # singular on a bipartite mesh ...
    anchors = np.linspace(0, n - 1, 10).astype(np.int64)  # ... until anchors pin it down
    pin = np.zeros(n, bool)
    pin[anchors] = True
    A = sp.csc_array(sp.diags_array((~pin).astype(float)) @ A + sp.diags_array(pin.astype(float)))
    t0 = time.perf_counter()
    lu = spla.splu(A, permc_spec="MMD_AT_PLUS_A")
    t_fact = time.perf_counter() - t0
    Y = A @ V
    t_solve = best_of(lambda: lu.solve(Y), max(2, repeat // 2))[0]
    fill = (lu.L.nnz + lu.U.nnz) / A.nnz
    return [
        f"| anchored LU, factorization | {name} | {n:,} | {1e3 * t_fact:.0f} | {t_fact / t_inv:.0f}× our inverse (fill {fill:.0f}× nnz(A)) |",
        f"| anchored LU, solve (3 rhs) | {name} | {n:,} | {1e3 * t_solve:.3g} | {t_solve / t_inv:.1f}× our inverse |",
        f"| our inverse (Eq. 18, 1 it.) | {name} | {n:,} | {1e3 * t_inv:.3g} | {t_inv / t_mv:.2f}× matvec |",
    ]


def main(quick: bool = False) -> str:
    repeat = 3 if quick else 7
    if quick:
        grid = mr.shapes.torus(200, 200)
        real = mr.catmull_clark(datasets.quad_scan("bunny", 1000), 2)
        tri = datasets.load_scan("bone")
        lu_mesh = mr.shapes.torus(100, 100)
        real_name = "bunny quad scan + 2 CC"
    else:
        grid = mr.shapes.torus(1000, 1000)
        real = mr.catmull_clark(datasets.quad_scan("bunny", 16000), 4)
        tri = datasets.load_scan("bunny")
        lu_mesh = mr.shapes.torus(500, 500)
        real_name = "bunny quad scan (8k) + 4 CC"
    lines = [
        "## Local fairing and its local inverse (Eq. 17–18)",
        "",
        "Times in ms, best of %d. *Matvec* is one plain CSR product of the row-normalized "
        "adjacency with V (n, 3) on the same mesh, the speed limit of a fairing iteration. "
        "*Per colour step* = apply with 5 iterations / (5 × classes), compared with the full "
        "matvec and with a plain matvec on the rows of one class. ω = 0.5." % repeat,
        "",
        "| mesh | vertices | classes | layout | matvec | apply, 1 it. | inverse, 1 it. | per colour step | build |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    lines += _fairing_rows(f"torus grid {int(np.sqrt(grid.n_vertices))}²", grid, repeat)
    lines += _fairing_rows(real_name, real, repeat)
    lines += _fairing_rows("triangle scan (greedy)", tri, repeat)
    lines += [
        "",
        "Peers (same process): pymeshlab's Laplacian smoothing, and undoing an explicit Laplacian "
        "smoothing (1 − λ) I + λ W by an anchored sparse LU (10 anchors, λ = 0.5).",
        "",
        "| operation | mesh | vertices | ms | ratio |",
        "|---|---|---|---|---|",
        _pymeshlab_row(f"torus grid {int(np.sqrt(grid.n_vertices))}²", grid, repeat),
        _pymeshlab_row(real_name, real, repeat),
    ]
    lines += _lu_rows(f"torus grid {int(np.sqrt(lu_mesh.n_vertices))}²", lu_mesh, repeat)
    # support of S^-1: independent of n
    nnz = []
    for k in ((32, 100) if quick else (32, 1000)):
        m = mr.shapes.torus(k, k)
        Si = LocalFairing(m, 0.5, 1).inverse_matrix()
        nnz.append(f"{m.n_vertices:,} vertices: max nnz/row {np.diff(Si.indptr).max()}, "
                   f"max nnz/col {np.diff(sp.csc_array(Si).indptr).max()}")
    lines += ["", "Support of `inverse_matrix()` (1 iteration, 2 classes, torus grids): " + "; ".join(nnz) + "."]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    print(main(quick="--quick" in sys.argv))
