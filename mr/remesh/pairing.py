"""Triangle pairing: the decimate-and-pair base (the fallback of field-aligned remeshing)."""

from __future__ import annotations

import time

import numpy as np

from .._core.matching import match_face_pairs
from .._core.validation import check_int, check_mesh
from ..errors import MeshError, TopologyError
from ..mesh import Mesh
from .clean import orient_coherently, rim_edges

__all__ = ["pair_triangles", "PAIRINGS", "decimate_and_pair"]


def pair_triangles(mesh: Mesh, *, max_rounds: int = 64) -> Mesh:
    """Join adjacent triangles into quads along existing edges (no edge flips).

    A vectorized greedy matching on the dual graph, used when pymeshlab's smart pairing (which
    also flips edges) returns a broken mesh. Every interior edge whose two triangles are
    consistently oriented and make a convex-ish quad (normals less than 60° apart) is scored by
    the quad's worst corner, ``min sin(angle)``; each round keeps the edges that score best
    among all candidate edges of both their triangles (ties: lower edge index), so the result
    is deterministic. Unpaired triangles stay triangles.

    Parameters
    ----------
    mesh : Mesh
        Manifold triangle mesh.
    max_rounds : int
        Matching rounds (each one pairs at least the best remaining edge; real meshes need ~10).

    Returns
    -------
    Mesh
        Same vertices; quads where triangles were paired, the remaining triangles after them.

    Examples
    --------
    >>> import mr
    >>> from mr.remesh import pair_triangles
    >>> square = mr.Mesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2], [0, 2, 3]])
    >>> pair_triangles(square).faces.tolist()  # the two triangles' union, orientation kept
    [[2, 3, 0, 1]]
    """
    check_mesh(mesh)
    max_rounds = check_int(max_rounds, "max_rounds", 1)
    if mesh.n_faces and not (mesh.is_uniform and mesh.face_sizes[0] == 3):
        raise MeshError("pair_triangles needs a triangle mesh; face sizes found: "
                        f"{np.unique(mesh.face_sizes).tolist()}")
    mesh.require_manifold("pair_triangles")
    V = mesh.vertices
    a = mesh.face_indices
    ec = mesh.edge_corners
    inner = np.flatnonzero(ec[:, 1] >= 0)
    h1, h2 = ec[inner, 0], ec[inner, 1]
    nxt, prv = mesh.next_corner, mesh.prev_corner
    # Opposite orientation across the edge is needed for the union to be an oriented quad.
    ok = a[h1] == a[nxt[h2]]
    qa, qb = a[h1], a[nxt[h1]]          # half-edge qa -> qb in face 1
    qc, qd = a[prv[h1]], a[prv[h2]]     # the two opposite corners
    quads = np.stack([qa, qd, qb, qc], axis=1)  # (a, d, b, c): keeps face 1's orientation
    P = V[quads]
    e_in = np.roll(P, 1, axis=1) - P
    e_out = np.roll(P, -1, axis=1) - P
    cross = np.linalg.norm(np.cross(e_out, e_in), axis=2)
    lens = np.linalg.norm(e_in, axis=2) * np.linalg.norm(e_out, axis=2)
    score = np.min(cross / np.maximum(lens, 1e-300), axis=1)
    n1 = np.cross(V[qb] - V[qa], V[qc] - V[qa])
    n2 = np.cross(V[qa] - V[qb], V[qd] - V[qb])
    cosn = np.einsum("ij,ij->i", n1, n2) / np.maximum(
        np.linalg.norm(n1, axis=1) * np.linalg.norm(n2, axis=1), 1e-300)
    ok &= (qc != qd) & (cosn > 0.5)
    f1, f2 = mesh.corner_face[h1], mesh.corner_face[h2]
    # rank edges by (score, -index) so every comparison below is strict
    order = np.lexsort((-np.arange(inner.size), np.where(ok, score, -np.inf)))
    rank = np.empty(inner.size, np.int64)
    rank[order] = np.arange(inner.size)
    chosen, matched = match_face_pairs(f1, f2, rank, mesh.n_faces, ok, max_rounds)
    q = quads[chosen]
    t = mesh.faces[~matched]
    indices = np.concatenate([q.reshape(-1), t.reshape(-1)])
    offsets = np.concatenate([np.arange(len(q) + 1) * 4, 4 * len(q) + np.arange(1, len(t) + 1) * 3])
    return Mesh.from_flat(V, indices, offsets)


PAIRINGS = ("auto", "pymeshlab", "greedy")


def topology_signature(mesh: Mesh) -> tuple[int, int, int]:
    """(components, Euler characteristic, boundary loops) of a manifold mesh: what a base must
    share with its scan.

    Examples
    --------
    >>> import mr
    >>> topology_signature(mr.shapes.torus(6, 4)), topology_signature(mr.shapes.grid(3, 2))
    ((1, 0, 0), (1, 1, 1))
    """
    return int(mesh.n_components), int(mesh.euler_characteristic), rim_edges(mesh)[3]


def _describe(signature) -> str:
    c, chi, b = signature
    return f"{c} component(s), Euler characteristic {chi}, {b} boundary loop(s)"


def _manifold_triangles(ms) -> Mesh | None:
    """The MeshSet's current triangles as a Mesh, or None if they are not a clean manifold."""
    m = ms.current_mesh()
    tri = Mesh(m.vertex_matrix(), m.face_matrix(), validate=False)
    F = np.sort(tri.faces, axis=1)
    degenerate = (F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2])
    duplicate = np.unique(F, axis=0).shape[0] != F.shape[0]
    if degenerate.any() or duplicate or not tri.is_manifold:
        return None
    return tri


def decimate_and_pair(scan: Mesh, triangles: int | None, pairing: str, preserve_boundary: bool):
    """Quadric edge collapse to ``triangles`` (None: keep the scan), then pair into quads.

    Returns the base mesh, the two timings and a note (empty unless pymeshlab's pairing was
    replaced by :func:`pair_triangles`).

    Why ``pairing="auto"`` uses pymeshlab only on closed meshes: pymeshlab's smart pairing
    flips edges to reach an all-quad pairing, and (pymeshlab 2025.7.post1) (1) on the decimated
    cow the flips leave two triangles on the same three vertices (a folded, non-manifold
    pair), and (2) on a decimated open bunny (clipped at half height, 999 triangles,
    ``preserveboundary=False, boundaryweight=3``) its polygon extraction
    (``polygonal_face_list`` and the OBJ writer alike) runs away and exhausts memory
    (``std::bad_alloc``; the OBJ writer got the process killed). (1) is detected below; (2) cannot be detected
    from Python (the faux-edge flags are not exposed), so open meshes are paired with
    :func:`pair_triangles` unless ``pairing="pymeshlab"`` is asked for explicitly.

    Examples
    --------
    >>> import mr
    >>> scan = mr.catmull_clark(mr.shapes.cube()).triangulate()  # 48 triangles
    >>> base, t_decimate, t_pair, note = decimate_and_pair(scan, None, "greedy", True)
    >>> base.n_faces, bool((base.face_sizes == 4).all()), note
    (24, True, '')
    """
    import pymeshlab

    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=np.asarray(scan.vertices), face_matrix=scan.faces.astype(np.int32)))
    t0 = time.perf_counter()
    if triangles is not None:
        ms.meshing_decimation_quadric_edge_collapse(
            targetfacenum=int(triangles), preservetopology=True, preserveboundary=bool(preserve_boundary)
        )
    tri = _manifold_triangles(ms)
    repaired = ""
    if tri is None:
        # Quadric collapse can pinch a scan into bowties or fins even with preservetopology:
        # repair the decimated mesh (split vertices, remove faces on fins), then re-check.
        for _ in range(3):
            ms.meshing_remove_duplicate_faces()
            ms.meshing_remove_null_faces()
            ms.meshing_repair_non_manifold_edges(method="Remove Faces")
            ms.meshing_repair_non_manifold_vertices(vertdispratio=0)
            ms.meshing_remove_unreferenced_vertices()
            tri = _manifold_triangles(ms)
            if tri is not None:
                repaired = "the decimated scan was non-manifold; repaired (vertices split, fin faces removed)"
                break
    if tri is None:
        raise TopologyError(
            "semi_regular: the scan cannot be decimated to "
            f"{triangles} triangles without pinching it into a non-manifold surface (thin parts "
            "thinner than the target edge length); ask for more target_faces")
    if repaired:
        # the repair removes faces and splits vertices: it may have cut the surface apart,
        # opened holes or reversed a patch; a base of another topology than the scan's is no base
        want, got = topology_signature(scan), topology_signature(tri)
        if want == got and not tri.is_consistently_oriented:
            try:
                tri = orient_coherently(tri, what="the decimated scan")[0]
            except TopologyError:  # (a repair can even turn a patch over into a Möbius band)
                got = (*got[:2], -1)
        if want != got:
            raise TopologyError(
                f"semi_regular: the scan cannot be decimated to {triangles} triangles without changing its "
                f"topology (the scan: {_describe(want)}; decimated and repaired: {_describe(got) if got[2] >= 0 else 'non-orientable'}): parts "
                "thinner than the target edge length, or more holes or handles than so few faces can "
                "keep; ask for more target_faces, or close the scan's small holes first")
    t1 = time.perf_counter()
    use_pymeshlab = pairing == "pymeshlab" or (pairing == "auto" and tri.is_closed)
    note = ""
    if use_pymeshlab:
        ms.meshing_tri_to_quad_by_smart_triangle_pairing()
        if _manifold_triangles(ms) is None:
            note = ("pymeshlab's smart pairing folded two triangles onto each other (non-manifold); "
                    "paired with pair_triangles instead")
        else:
            m = ms.current_mesh()
            try:
                base = Mesh(m.vertex_matrix(), m.polygonal_face_list())
                base.require_manifold("pymeshlab's smart triangle pairing")
            except MeshError as exc:
                note = f"pymeshlab's smart pairing gave a broken mesh ({exc}); paired with pair_triangles instead"
    if not use_pymeshlab or note:
        base = pair_triangles(tri)
    note = "; ".join(x for x in (repaired, note) if x)
    return base, t1 - t0, time.perf_counter() - t1, note


