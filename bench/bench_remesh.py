"""Semi-regular remeshing of real scans (issue 15): quality and time per scan, Instant Meshes
(the default remesher) against decimate-and-pair (the fallback), and the time of pymeshlab's
quadric decimation of the same scan to the base size as the peer (docs/design.md §4).

The default is ``remesher="auto"``; where it falls back to pairing for some component and
keeps that, ``remesher="hybrid"`` (lost thin parts patched with tubes and paired triangles)
gets a row too; the remesher column reads "asked → used" where they differ. Columns: time (s) of ``mr.semi_regular``; base faces; irregular = interior base vertices with
valence ≠ 4; floor = the fewest an all-quad base with the same components can have
(``mr.remesh.irregular_floor``); mean / max = two-sided scan ↔ fine distance over the bounding-box diagonal;
folded = fine faces next to a face whose normal differs by more than 120°; scan folded = the
same measure on the (cleaned) scan itself: a scan with edges sharper than 120° (thin wings,
coarse low-poly legs) has folded faces a faithful fine mesh keeps; folded off scan = the
folded fine faces that are not over a fold of the scan (``mr.remesh.folds_off_scan_folds``;
the folded column counts all of them and stays the issue's measure); ratio = time over
pymeshlab's decimation of the scan to 2·base triangles.
"""

from __future__ import annotations

import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import mr  # noqa: E402
from mr.remesh import instant  # noqa: E402


def _scans(quick):
    import pymeshlab
    from pyvista import examples

    pm = os.path.join(os.path.dirname(pymeshlab.__file__), "tests", "sample_meshes")
    pv = os.path.dirname(examples.__file__)
    full = {
        "bunny": os.path.join(pm, "bunny.obj"), "cow": os.path.join(pm, "cow.obj"),
        "bone": os.path.join(pm, "bone.ply"), "airplane": os.path.join(pm, "airplane.obj"),
        "bunny10k (open)": os.path.join(pm, "bunny10k_textured.obj"),
        "pv ant (15 parts)": os.path.join(pv, "ant.ply"), "pv nut (CAD)": os.path.join(pv, "nut.ply"),
        "pv sphere": os.path.join(pv, "sphere.ply"), "pv airplane (open)": os.path.join(pv, "airplane.ply"),
    }
    if quick:
        return {k: full[k] for k in ("bone", "pv sphere")}
    full["bunny 100k (re-tessellated)"] = _bunny_100k(full["bunny"])
    return full


def _bunny_100k(path):
    """pymeshlab's bunny scan (56,172 triangles) re-tessellated to the 100,000 triangles of the
    scan issue 15's speed goal names: one midpoint subdivision (the same surface, 224,688
    triangles), then quadric decimation to 100,000."""
    import pymeshlab

    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(path)
    ms.meshing_surface_subdivision_midpoint(iterations=1, threshold=pymeshlab.PercentageValue(0.0))
    ms.meshing_decimation_quadric_edge_collapse(targetfacenum=100_000, preservetopology=True)
    m = ms.current_mesh()
    return mr.Mesh(m.vertex_matrix(), m.face_matrix())


def _decimation_time(scan, triangles):
    import pymeshlab

    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(scan.vertices, scan.faces))
    t = time.perf_counter()
    ms.meshing_decimation_quadric_edge_collapse(targetfacenum=int(triangles), preservetopology=True)
    return time.perf_counter() - t


def main(quick: bool = False) -> str:
    """Run the benchmark and return a Markdown section (a table per remesher).

    Parameters
    ----------
    quick : bool
        Two small scans at 4000 fine quads (a smoke test, a few seconds).

    Returns
    -------
    str
        Starts with ``"## "``.

    Examples
    --------
    >>> text = main(quick=True)  # doctest: +SKIP
    >>> text.startswith("## ")  # doctest: +SKIP
    True
    """
    target, levels = (4000, 1) if quick else (20_000, 2)
    remeshers = ["auto", "pairing"] if instant.available() else ["pairing"]
    rows = []
    for name, path in _scans(quick).items():
        todo = list(remeshers)
        while todo:
            rem = todo.pop(0)
            t = time.perf_counter()
            try:
                r = mr.semi_regular(path, target, levels, remesher=rem)
            except mr.MeshError as exc:
                rows.append(f"| {name} | {rem} | failed: {exc} | | | | | | | | | |")
                continue
            dt = time.perf_counter() - t
            if rem == "auto" and r.remesher != "instant" and "hybrid" not in r.remesher:
                todo.insert(0, "hybrid")  # where Instant Meshes fell back and the default kept that
            q = r.quality()
            peer = _decimation_time(r.scan, 2 * target / 4 ** levels)
            rows.append(
                f"| {name} | {r.remesher if r.remesher == rem else f'{rem} → {r.remesher}'} | {dt:.2f} | {q['base_faces']} | {q['irregular']:.1%} | "
                f"{mr.remesh.irregular_floor(r.base):.1%} | "
                f"{q['distance_mean']:.3%} | {q['distance_max']:.3%} | {q['folded']:.3%} | "
                f"{mr.remesh.fold_fraction(r.scan):.3%} | {q['folded_off_scan']:.3%} | {dt / peer:.1f} |")
    head = (
        f"## Remeshing scans (issue 15): semi_regular(scan, {target}, levels={levels})\n\n"
        "Thresholds (`mr.remesh.quality.GOALS`): irregular ≤ {irregular:.0%}, mean ≤ {distance_mean:.1%}, "
        "max ≤ {distance_max:.1%}, folded ≤ {folded:.2%}. ".format(**mr.remesh.quality.GOALS).replace("%", " %") +
        "auto = the default (Instant Meshes; where it lost thin parts of a component, the hybrid base is made too and "
        "the one meeting more of the goals kept). "
        "scan folded = the fold measure on the scan itself (sharp edges a faithful fine mesh keeps); "
        "folded off scan = folded fine faces not over a fold of the scan (closest scan triangle "
        "within one ring of a folded one; same denominator; folded stays the issue's measure). "
        "floor = the fewest irregular vertices any all-quad base with this base's components has "
        "(`mr.remesh.irregular_floor`: 4 in every closed part of genus 0, 8 without valence 2), as a fraction of its interior vertices. "
        "ratio = time / pymeshlab quadric decimation of the scan to 2·base triangles.\n\n"
        "| scan | remesher | time (s) | base faces | irregular | floor | mean | max | folded | scan folded | folded off scan | ratio |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|"
    )
    return head + "\n" + "\n".join(rows) + "\n"


if __name__ == "__main__":
    print(main(quick="--quick" in sys.argv))
