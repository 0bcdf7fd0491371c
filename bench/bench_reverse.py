"""Benchmark: unsubdivide + exact reverse Catmull–Clark against the forward step.

Measured side by side in one process, best of several repeats (time.perf_counter):

* forward: ``mr.subdivision.CatmullClark(coarse).apply(V)`` including building the operator
  (on a freshly constructed coarse Mesh, so its topology is computed too) — the reference;
* reverse: ``unsubdivide(fine)`` + ``reverse_catmull_clark(fine, "exact")`` (coarse mesh and
  details) on a fresh fine Mesh, with ``prefer="primal"`` (no labeling comparison) and
  ``prefer="auto"`` (candidates ranked by the estimated exact-reverse residual);
* the pieces: the labeling (graph colourings), the coarse faces with the quad-local
  connectivity checks, the quad-local exact reverse and the ``P̃ C`` of the details (no coarse
  edge topology or Catmull–Clark operator is built on this path), ``P̃`` itself as a sparse
  matrix (``subdivision_matrix()``, what the editor keeps per level, written from the same
  quad tables), and for reference the exact reverse as a sparse matrix (which needs the
  coarse topology);
* pymeshlab: it has no reverse subdivision; its forward Catmull–Clark
  (``meshing_surface_subdivision_catmull_clark``) of the same coarse mesh is timed for scale
  on the smaller torus (it takes ~16 s and gigabytes on the 1M one, and fails with
  ``std::bad_alloc`` on the bunny).

Inputs: quad tori subdivided twice (100 × 100 with pymeshlab's forward for scale; 250 × 250,
1M fine faces) and a real semi-regular bunny (pymeshlab's scan, decimated, paired into quads, subdivided five times and
every fine vertex moved to its closest point on the scan; ~1M fine faces).
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from _util import best_of, interleaved  # noqa: E402

import mr  # noqa: E402
from mr import shapes  # noqa: E402
from mr import reverse as R  # noqa: E402
from mr.mesh import Mesh  # noqa: E402
from mr.reverse import labelling, rules  # noqa: E402
from mr.subdivision import CatmullClark  # noqa: E402


def _fresh(m):
    return Mesh.from_flat(m.vertices, m.face_indices, m.face_offsets, validate=False)


def _pymeshlab_forward(coarse, repeats):
    try:
        import pymeshlab
    except ImportError:  # pragma: no cover
        return None
    def run():
        ms = pymeshlab.MeshSet()
        ms.add_mesh(coarse.to_pymeshlab())
        ms.meshing_surface_subdivision_catmull_clark()
        return ms.current_mesh().face_number()
    try:
        t, _ = best_of(run, repeats)
        return t
    except Exception as exc:  # pymeshlab rejects some polygon meshes (docs/design.md §9)
        return " ".join(str(exc).split())[-60:]


def _case(name, coarse, fine, repeats, pml=False):
    rows = []

    def rev(prefer):
        f = _fresh(fine)
        us = R.unsubdivide(f, prefer=prefer)
        # global details: the forward step has no frames to compute either
        return R.reverse_catmull_clark(f, "exact", details="global", unsubdivision=us)
    (t_fwd, t_p, t_a), (_, (C, D), _), (u_fwd, u_p, u_a) = interleaved(
        [lambda: CatmullClark(_fresh(coarse)).apply(coarse.vertices), lambda: rev("primal"), lambda: rev("auto")],
        repeats + 2, user_time=True)
    rows.append((name, "forward CC: CatmullClark(coarse) + apply", t_fwd))
    t_mesh, _ = best_of(lambda: mr.catmull_clark(_fresh(coarse)), repeats)
    rows.append((name, "forward CC as a Mesh: catmull_clark(coarse) (fine faces too)", t_mesh))
    t_ff, _ = best_of(lambda: CatmullClark(_fresh(fine)).apply(fine.vertices), repeats)
    rows.append((name, "forward CC of the fine mesh itself (4× more output)", t_ff))

    rows.append((name, "reverse exact, prefer='primal' (unsubdivide + reverse + details)", t_p))
    rows.append((name, "reverse exact, prefer='auto'", t_a))
    f = _fresh(fine)
    Q = f.face_indices.reshape(-1, 4)
    t_lab, lab = best_of(lambda: labelling.Labels(Q, f.n_vertices), repeats)
    cands = lab.candidate_table("primal", None)
    roles = lab.roles(cands, np.zeros(lab.ncomp, np.int64))
    # (the coarse faces and checks for the primal labelling: what unsubdivide builds)
    t_build, us = best_of(lambda: R.unsubdivide(_fresh(fine), prefer="primal"), repeats)
    t_build -= t_lab
    # (fresh rules each time: their CSR sums are built on first use; deleting the cached
    # property drops them)
    def fresh_rules():
        vars(us).pop("rules", None)
        return us.rules
    t_ex, C0 = best_of(lambda: fresh_rules().exact(fine.vertices), repeats)
    t_sub, _ = best_of(lambda: fresh_rules().subdivide(C0), repeats)
    t_P, _ = best_of(lambda: fresh_rules().matrix(), repeats)
    t_A, A = best_of(lambda: rules.exact_matrix(us.coarse, us.boundary, us.cc_to_fine), repeats)
    rows.append((name, "  piece: labeling (diagonal components, BFS parities)", t_lab))
    rows.append((name, "  piece: coarse faces + quad-local connectivity checks (unsubdivide primal − labeling)", t_build))
    rows.append((name, "  piece: exact reverse C (rule tables, CSR sums over each vertex's quads)", t_ex))
    rows.append((name, "  piece: P̃ C for the details (its CSR operators and products)", t_sub))
    rows.append((name, "  piece: P̃ as a sparse matrix, subdivision_matrix() (written from the quad tables)", t_P))
    rows.append((name, "  (not on the path) exact reverse as a sparse matrix A, with coarse topology", t_A))
    t_pml = _pymeshlab_forward(coarse, 1) if pml else None
    if isinstance(t_pml, float):
        rows.append((name, "pymeshlab forward CC of the coarse mesh (no reverse exists)", t_pml))
    elif t_pml is not None:
        rows.append((name, f"pymeshlab forward CC of the coarse mesh: failed ({t_pml})", np.nan))
    err = float(np.abs(C.vertices - coarse.vertices).max() / coarse.bbox_diagonal)
    return rows, t_fwd, t_p, t_a, err, D.norm(), (u_p / u_fwd, u_a / u_fwd)


def _real_bunny(target_faces, levels):
    from mr import datasets

    q = datasets.quad_scan("bunny", target_faces)
    coarse = mr.catmull_clark(q, levels - 1)
    fine = mr.catmull_clark(coarse, 1)
    pd = datasets.load_scan("bunny").to_pyvista()
    _, pts = pd.find_closest_cell(fine.vertices, return_closest_point=True)
    return coarse, fine.with_vertices(pts)


def main(quick: bool = False) -> str:
    repeats = 2 if quick else 5
    def torus_case(n, pml):
        tor1 = mr.catmull_clark(shapes.torus(n, n), 1)
        tor2 = mr.catmull_clark(tor1, 1)
        return (f"torus {n}×{n}, CC² ({tor2.n_faces:,} fine faces)", tor1, tor2, pml)

    def bunny_case():
        coarse, fine = _real_bunny(2000, 5)
        # pymeshlab's Catmull–Clark fails on this mesh (std::bad_alloc, docs/design.md §9): skipped
        return (f"real bunny CC⁵ projected ({fine.n_faces:,} fine faces)", coarse, fine, False)

    # built lazily, one at a time, to keep the peak memory of the shared machine low
    cases = [lambda: torus_case(40, True)] if quick else [
        lambda: torus_case(100, True), lambda: torus_case(250, False), bunny_case]
    lines = [
        "## Reverse Catmull–Clark vs forward",
        "",
        "Unsubdivide + exact reverse (coarse mesh and details, vectorized, fresh meshes) "
        "against one forward Catmull–Clark step of the same coarse mesh (building the operator "
        "included), same process, forward and reverse run alternately, best of "
        f"{repeats + 2} (the pieces: best of {repeats}); the summary also gives the ratios of "
        "the best user CPU times, which leave out the kernel's page-fault time that swings the "
        "wall times on this VM. pymeshlab has no reverse subdivision; its forward Catmull–Clark is listed "
        "for scale. Goal: reverse ≤ 1.5 × forward. \"× forward\" is against the forward step "
        "that made the fine mesh (coarse → fine, the conservative reading); a forward step of the "
        "fine mesh itself is listed too.",
        "",
        "| mesh | step | time (s) | × forward |",
        "|---|---|---:|---:|",
    ]
    summary = []
    for make in cases:
        name, coarse, fine, pml = make()
        rows, t_fwd, t_p, t_a, err, dn, (r_up, r_ua) = _case(name, coarse, fine, repeats, pml)
        del coarse, fine
        for mesh, step, t in rows:
            if np.isnan(t):
                lines.append(f"| {mesh} | {step} | – | – |")
            else:
                lines.append(f"| {mesh} | {step} | {t:.3f} | {t / t_fwd:.2f} |")
        summary.append(f"- {name}: reverse/forward = {t_p / t_fwd:.2f} (primal), {t_a / t_fwd:.2f} (auto); "
                       f"in user CPU time {r_up:.2f} (primal), {r_ua:.2f} (auto); "
                       f"‖C − coarse‖/diag = {err:.1e} (exact data only for the torus), ‖D‖ = {dn:.3g}")
    lines += [""] + summary
    return "\n".join(lines)


if __name__ == "__main__":
    print(main())
