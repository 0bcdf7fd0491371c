"""Field-aligned quad remeshing with Instant Meshes (``pynanoinstantmeshes``), made robust.

Instant Meshes (Jakob, Tarini, Panozzo, Sorkine-Hornung, SIGGRAPH Asia 2015) optimizes a
4-RoSy orientation field and a 4-PoSy position field on the scan and extracts a pure-quad mesh
aligned with them: few irregular vertices (2–6 % of the interior vertices on pymeshlab's and
pyvista's sample meshes, against 41–59 % for paired decimated triangles). Its raw output is
not always a clean copy of the scan's topology: on pyvista's ant (15 closed components) it has
edges on 3 faces and spurious holes, on the cow it leaves small detached fragments, on open
scans it leaves holes of its own next to the real rims.

:func:`instant_base` therefore runs it **per connected component of the scan** and checks
every result against that component (:func:`check_against`): manifold, coherently oriented
(same side as the scan), one connected piece, the same genus and the same boundary loops. On
the way it repairs what it can — faces on non-manifold edges removed, degenerate faces
dropped, detached fragments (< 10 % of the faces) dropped, holes that follow no rim of the
scan filled with one polygon each (:func:`match_rims`: a rim of Instant Meshes that lies a
quad row inside the scan's, as on a flat open scan, follows it), and, on an open scan, the
faces over the scan's holes (which Instant Meshes closes when they are not much wider than
its quads) cut away (:func:`cut_holes`) and the new rims snapped onto the scan's
(:func:`snap_rims`). Holes of the scan narrower than one face may stay closed. Quads whose
rims lay a row inside the scan's are tried again with the field aligned to the rims (a
staircase across a straight rim, snapped, leaves degenerate faces and cuts corners off), and
kept, snapped, only if no size matches the rims as they are. A component that still does
not match is handed back to the caller for the fallback (decimate and pair triangles), with
the reason; with ``patch=True`` one that matches but lost thin parts is patched instead
(:func:`mr.remesh.hybrid.patch_lost_parts`). A scan with many more vertices than the quads
need goes in as a vertex-clustered copy (:func:`_field_inputs`).
"""

from __future__ import annotations

import time

import numpy as np

from ._project import closest_on_lines, closest_points, maybe_far
from ._quiet import quiet_fds
from .clean import clean_scan, dissolve_two_valent, orient_coherently, rim_edges
from ..errors import MeshError
from .._core.sparse import group_rows, segment_positions
from ..geometry import face_vector_areas, median_edge_length
from ..mesh import Mesh

__all__ = ["available", "instant_quads", "instant_base", "boundary_loops", "match_rims", "check_against",
           "cut_holes", "snap_rims", "repair_quads", "patched_part"]


def available() -> bool:
    """True if the Instant Meshes binding ``pynanoinstantmeshes`` can be imported.

    Examples
    --------
    >>> from mr.remesh import instant
    >>> isinstance(instant.available(), bool)
    True
    """
    try:
        import pynanoinstantmeshes  # noqa: F401
    except ImportError:
        return False
    return True


def instant_quads(mesh: Mesh, faces: int, *, crease_angle: float = 0.0, smooth_iterations: int = 2,
                  align_to_boundaries: bool = False) -> Mesh:
    """Raw Instant Meshes output: a pure-quad mesh of about ``faces`` quads (not checked).

    Parameters
    ----------
    mesh : Mesh
        Triangle mesh.
    faces : int
        Wanted quads. Instant Meshes extracts a quad-dominant mesh of about ``faces / 4``
        faces and splits it once into pure quads, so the count is approximate (±5 %).
    crease_angle : float, default 0
        Dihedral angle (degrees) above which edges constrain the orientation field (0: none).
    smooth_iterations : int, default 2
        Instant Meshes' ``smooth_iter`` (tangential smoothing of the extracted mesh).
    align_to_boundaries : bool, default False
        Instant Meshes' ``align_to_boundaries``: the orientation field follows the rims of an
        open mesh (quad rows along the rim instead of a staircase across it).

    Returns
    -------
    Mesh
        Instant Meshes' vertices and quads as returned (float32 → float64); may be
        non-manifold, have extra holes or pieces (see :func:`instant_base`).

    Examples
    --------
    >>> import mr
    >>> from mr.remesh import instant
    >>> q = instant.instant_quads(mr.datasets.load_scan("bunny", 4000), 400)
    >>> int(q.face_sizes.max()), 300 < q.n_faces < 500
    (4, True)
    """
    import pynanoinstantmeshes as pnim

    n = max(4, int(round(faces / 4)))
    with quiet_fds():
        V, F = pnim.remesh(np.ascontiguousarray(mesh.vertices, np.float32),
                           np.ascontiguousarray(mesh.faces, np.uint32), n,
                           creaseAngle=float(crease_angle), smooth_iter=int(smooth_iterations),
                           align_to_boundaries=bool(align_to_boundaries), deterministic=True)
    V = np.asarray(V, np.float64).reshape(-1, 3)
    F = np.asarray(F, np.int64).reshape(-1, 4)
    return Mesh(V, F, validate=False)


def boundary_loops(mesh: Mesh):
    """Boundary loops of a manifold mesh as lists of vertices, each in the direction of its
    faces (so the reversed list is a face that closes the hole coherently); None if some
    boundary vertex starts two boundary edges (non-manifold boundary).

    Examples
    --------
    >>> import mr
    >>> from mr.remesh.instant import boundary_loops
    >>> [len(l) for l in boundary_loops(mr.shapes.grid(3, 2))]
    [10]
    """
    u, v, loop, k = rim_edges(mesh)
    if k == 0:
        return []
    ends, iu = np.unique(u, return_inverse=True)
    at = np.searchsorted(ends, v).clip(max=ends.size - 1)
    if ends.size != u.size or np.any(ends[at] != v) or np.unique(at).size != at.size:
        return None  # (a vertex that starts or ends two rim edges: a pinched rim)
    # The rim as a permutation of its vertices (in ``ends`` order), each loop one cycle, listed
    # from the start of its first rim edge as a walk along the rim edges in order would: the
    # steps from that start to every vertex come from pointer doubling on the cycles cut there.
    m = ends.size
    nxt = np.empty(m, np.int64)
    nxt[iu] = at
    label = np.empty(m, np.int64)
    label[iu] = loop
    first = np.full(k, u.size, np.int64)
    np.minimum.at(first, loop, np.arange(u.size))  # each loop's first rim edge
    is_start = np.zeros(m, bool)
    is_start[iu[first]] = True
    up = np.empty(m, np.int64)
    up[nxt] = np.arange(m)  # the previous vertex
    up[is_start] = np.flatnonzero(is_start)
    dist = (~is_start).astype(np.int64)  # steps from a vertex back to ``up``
    while not np.array_equal(up[up], up):  # (starts are fixed points: after log2 of a loop's length)
        dist, up = dist + dist[up], up[up]
    loop_order = np.empty(k, np.int64)
    loop_order[np.argsort(first)] = np.arange(k)
    order = np.lexsort((dist, loop_order[label]))
    sizes = np.bincount(loop_order[label], minlength=k)
    return [part.tolist() for part in np.split(ends[order], np.cumsum(sizes)[:-1])]


def _reversed(q: Mesh) -> Mesh:
    """``q`` with every face's corners in reverse order (same vertices)."""
    a, off = q.face_indices, q.face_offsets
    f = q.corner_face
    return Mesh.from_flat(q.vertices, a[off[f] + off[f + 1] - 1 - np.arange(a.size)], off, validate=False)


def _drop_degenerate(q: Mesh):
    """Quads with a repeated vertex become triangles (or go); duplicate faces go."""
    a, f = q.face_indices, q.corner_face
    keep_c = a != a[q.prev_corner]  # a corner repeating the previous one collapses
    sizes = np.bincount(f[keep_c], minlength=q.n_faces)
    flat = a[keep_c]
    off = np.concatenate([[0], np.cumsum(sizes)])
    g = np.repeat(np.arange(q.n_faces), sizes)
    # faces that still visit a vertex twice, or have fewer than 3
    order = np.lexsort((flat, g))
    rep = np.zeros(q.n_faces, bool)
    twice = (g[order][1:] == g[order][:-1]) & (flat[order][1:] == flat[order][:-1])
    rep[g[order][1:][twice]] = True
    ok = ~rep & (sizes >= 3)
    # duplicates: the same sorted vertex set (padded rows; Instant Meshes' faces are small)
    width = int(sizes.max()) if sizes.size else 0
    pad = np.full((q.n_faces, max(width, 1)), -1, np.int64)
    pad[g[order], np.arange(flat.size) - off[g[order]]] = flat[order]
    idx = np.flatnonzero(ok)
    _, first = np.unique(pad[idx], axis=0, return_index=True)
    ok[:] = False
    ok[idx[first]] = True
    dropped = int(q.n_faces - ok.sum())
    keep_flat = np.repeat(ok, sizes)
    sub = Mesh.from_flat(q.vertices, flat[keep_flat], np.concatenate([[0], np.cumsum(sizes[ok])]), validate=False)
    return _keep_faces(sub, np.ones(sub.n_faces, bool)), dropped


def _drop_nonmanifold_edges(q: Mesh):
    bad = q.nonmanifold_edges
    if bad.size == 0:
        return q, 0
    hit = np.zeros(q.n_faces, bool)
    hit[np.unique(q.corner_face[np.isin(q.corner_edge, bad)])] = True
    return _keep_faces(q, ~hit), int(hit.sum())


def _largest_piece(q: Mesh):
    k, lab = q.n_components, q.components
    if k <= 1:
        return q, 0, 0.0
    fl = lab[q.face_indices[q.face_offsets[:-1]]]
    sizes = np.bincount(fl, minlength=k)
    keep = int(np.argmax(sizes))
    rest = float(sizes.sum() - sizes[keep]) / sizes.sum()
    return _keep_faces(q, fl == keep), int(k - 1), rest


#: A boundary loop of Instant Meshes' quads is a rim of the scan when the median distance from
#: its vertices to the scan's rim is at most this many median quad edges ...
NEAR_RIM_EDGES = 0.75

#: ... or when it runs along one rim loop of the scan at most this many median quad edges
#: away (the median distance from each to the other): Instant Meshes' own rim of a flat or
#: nearly flat open scan lies about one quad row inside the scan's (on a disk: 1.07 edges,
#: at most 1.9 edges).
RIM_MATCH_EDGES = 2.0


def match_rims(q: Mesh, loops, scan: Mesh, *, return_far: bool = False):
    """The rim loop of ``scan`` each boundary loop of ``q`` follows, or -1 (a loop of its own).

    A loop ``i`` of ``q`` follows the rim loop ``j`` of ``scan`` (a connected part of its
    rim, :func:`mr.remesh.clean.rim_edges`)

    * when the median distance from the vertices of ``i`` to the scan's rim is at most
      :data:`NEAR_RIM_EDGES` median edges of ``q`` (``j``: the rim loop with the smallest
      such median), or else
    * when ``i`` runs along ``j`` at most :data:`RIM_MATCH_EDGES` edges away: the median
      distance from the vertices of ``i`` to ``j`` and the median distance from the vertices
      of ``j`` to ``i`` are both that small. Such pairs are matched one to one, closest first:
      Instant Meshes' rim that lies a quad row inside the scan's rim follows it, while a hole
      of its own next to a rim is near only a stretch of it (the median from the rim's side
      is large) and a second loop next to a rim already followed is no rim.

    Parameters
    ----------
    q : Mesh
        Manifold mesh over ``scan`` (Instant Meshes' quads).
    loops : list of list of int
        Boundary loops of ``q`` (:func:`boundary_loops`), ``l`` of them.
    scan : Mesh
        The scan (one connected component), with ``k`` rim loops.
    return_far : bool, default False
        Also return which loops follow a rim only by the second rule (a quad row inside it).

    Returns
    -------
    (l,) int64
        The rim loop of ``scan`` (a label ``0 … k − 1`` of :func:`~mr.remesh.clean.rim_edges`)
        each loop of ``q`` follows, -1 for a loop of ``q``'s own.
    (l,) bool
        With ``return_far``: the loops matched by the second rule.

    Examples
    --------
    >>> import mr
    >>> from mr.remesh.instant import boundary_loops, match_rims
    >>> scan = mr.shapes.grid(12, 12).triangulate()  # the unit square
    >>> g = mr.shapes.grid(8, 8)  # quads of edge 0.1 over [0.1, 0.9]^2: a rim one row inside
    >>> q = mr.Mesh(g.vertices * [0.8, 0.8, 1] + [0.1, 0.1, 0], g.faces[np.arange(64) != 18])
    >>> match_rims(q, boundary_loops(q), scan).tolist()  # its outer rim; a hole of its own
    [0, -1]
    """
    out = np.full(len(loops), -1, np.int64)
    u, v, lab, k = rim_edges(scan)
    if k == 0 or not loops:
        return (out, np.zeros(len(loops), bool)) if return_far else out
    X, S = q.vertices, scan.vertices
    h = median_edge_length(q)
    n_q = len(loops)
    loop_ids = [np.asarray(l, np.int64) for l in loops]
    sizes = np.array([l.size for l in loop_ids])
    own = np.repeat(np.arange(n_q), sizes)
    P = X[np.concatenate(loop_ids)]
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    by_rim = group_rows(lab, k)  # rim edges of each rim loop (a scan's many holes: few each)
    rim_edge = [by_rim.indices[by_rim.indptr[j]:by_rim.indptr[j + 1]] for j in range(k)]

    def medians(d, group, n):
        # per group (a loop) by one sort: the middle of each group's run
        d = d[np.lexsort((d, group))]
        size = np.bincount(group, minlength=n)
        start = np.concatenate([[0], np.cumsum(size)[:-1]])
        return 0.5 * (d[start + (size - 1) // 2] + d[start + size // 2])

    def points_of(loops_):
        """The points of the loops ``loops_`` (of q), and each one's place in ``loops_``."""
        return P[segment_positions(np.append(starts, P.shape[0]), loops_)], np.repeat(np.arange(loops_.size), sizes[loops_])

    # A distance from a point to a rim loop is at least the point's distance to the loop's
    # bounding box, so only pairs that can come within the distance that matters are measured:
    # a scan with 400 holes measured every loop against every rim (124 s of semi_regular).
    # Every distance measured is measured as before (the same segments, the same points), so
    # the matches are the same.
    def box_distance(lo_a, hi_a, lo_b, hi_b):
        """Distances between boxes (a point is a box of its own), broadcast over rows."""
        return np.linalg.norm(np.maximum(0.0, np.maximum(lo_a - hi_b, lo_b - hi_a)), axis=-1)

    q_lo, q_hi = np.minimum.reduceat(P, starts), np.maximum.reduceat(P, starts)
    R = S[u]  # (a rim vertex that starts two rim edges, at a pinch, counts twice)
    Su, Sv = R[by_rim.indices], S[v[by_rim.indices]]  # (rim edges loop by loop)
    r_lo = np.minimum.reduceat(np.minimum(Su, Sv), by_rim.indptr[:-1])
    r_hi = np.maximum.reduceat(np.maximum(Su, Sv), by_rim.indptr[:-1])
    gap = box_distance(q_lo[:, None], q_hi[:, None], r_lo[None], r_hi[None])  # (n_q, k)
    T = RIM_MATCH_EDGES * h
    to_rim = np.full((n_q, k), np.inf)  # median distance from loop i of q to rim loop j

    def measure_to_rim(j, cand):
        pts, local = points_of(cand)
        e = rim_edge[j]
        d = np.linalg.norm(closest_on_lines(S, np.stack([u[e], v[e]], axis=1), pts) - pts, axis=1)
        to_rim[cand, j] = medians(d, local, cand.size)

    for j in range(k):
        cand = np.flatnonzero(gap[:, j] <= T)
        if cand.size:
            # the median of the points' distances to the rim's box bounds the median distance
            # from below (a rim loop near one stretch of a long loop is skipped)
            pts, local = points_of(cand)
            cand = cand[medians(box_distance(pts, pts, r_lo[j], r_hi[j]), local, cand.size) <= T]
        if cand.size:
            measure_to_rim(j, cand)
    d = np.linalg.norm(closest_on_lines(S, np.stack([u, v], axis=1), P) - P, axis=1)
    near = medians(d, own, n_q) <= NEAR_RIM_EDGES * h
    # a loop near the rim follows its nearest rim loop: measured against every rim loop whose
    # box is no farther than the nearest measured (only a loop between rims needs more)
    for i in np.flatnonzero(near):
        pts = P[starts[i]:starts[i] + sizes[i], None]
        bound = np.median(box_distance(pts, pts, r_lo, r_hi), axis=0)  # (k,)
        for j in np.argsort(bound, kind="stable"):  # (nearest first: the minimum tightens)
            if bound[j] > to_rim[i].min():
                break
            if not np.isfinite(to_rim[i, j]):
                measure_to_rim(j, np.array([i]))
        out[i] = np.argmin(to_rim[i])
    from_rim = np.full((n_q, k), np.inf)  # median distance from rim loop j to loop i of q
    for i in np.flatnonzero(~near & np.any(to_rim <= T, axis=1)):
        rims = np.flatnonzero(to_rim[i] <= T)  # (from_rim counts only where to_rim does)
        e = np.concatenate([rim_edge[j] for j in rims])
        l = loop_ids[i]
        dd = np.linalg.norm(closest_on_lines(X, np.stack([l, np.roll(l, -1)], axis=1), R[e]) - R[e], axis=1)
        from_rim[i, rims] = medians(dd, np.searchsorted(rims, lab[e]), rims.size)
    cost = np.maximum(to_rim, from_rim)
    ok = (cost <= T) & ~near[:, None]
    ok[:, np.unique(out[near])] = False  # (a rim already followed)
    free_q, free_s = np.ones(n_q, bool), np.ones(k, bool)
    for c in np.argsort(np.where(ok, cost, np.inf), axis=None)[: int(ok.sum())]:
        i, j = divmod(int(c), k)
        if free_q[i] and free_s[j]:
            out[i], free_q[i], free_s[j] = j, False, False
    return (out, (out >= 0) & ~near) if return_far else out


def _fill_spurious_holes(q: Mesh, scan: Mesh):
    """Fill the loops of ``q`` that follow no rim of ``scan`` (:func:`match_rims`; one polygon
    each). A loop that follows a rim is kept, however far inside the scan's rim it lies
    (:func:`snap_rims` moves it there later)."""
    loops = boundary_loops(q)
    if loops is None:
        return None, 0
    if not loops:
        return q, 0
    fill = [loop[::-1] for loop, j in zip(loops, match_rims(q, loops, scan)) if j < 0]
    if not fill:
        return q, 0
    idx = np.concatenate([q.face_indices] + [np.asarray(l, np.int64) for l in fill])
    off = np.concatenate([q.face_offsets, q.face_offsets[-1] + np.cumsum([len(l) for l in fill])])
    return Mesh.from_flat(q.vertices, idx, off, validate=False), len(fill)


def _keep_faces(q: Mesh, keep) -> Mesh:
    """The faces of ``q`` where ``keep`` is True, unreferenced vertices dropped."""
    keep = np.asarray(keep, bool)
    sizes = q.face_sizes[keep]
    flat = q.face_indices[np.repeat(keep, q.face_sizes)]
    used, inv = np.unique(flat, return_inverse=True)
    return Mesh.from_flat(q.vertices[used], inv.astype(np.int64), np.concatenate([[0], np.cumsum(sizes)]),
                          validate=False)


def _rim_loop_ids(scan: Mesh):
    """Boundary edges of ``scan`` (vertex pairs) and the loop each belongs to, or None."""
    loops = boundary_loops(scan)
    if not loops:
        return None
    # the loops are few (the holes of a scan): a Python loop over them, not over faces
    label = np.full(scan.n_vertices, -1, np.int64)
    for i, loop in enumerate(loops):
        label[np.asarray(loop)] = i
    rim = scan.edges[scan.boundary_edges]
    return rim, label[rim[:, 0]], len(loops)


def cut_holes(q: Mesh, scan: Mesh):
    """Remove the faces of ``q`` that span holes of ``scan``.

    Instant Meshes closes holes of an open scan that are not much larger than its quads (its
    position field does not stop at a rim). A face spans a hole when the closest point of the
    scan to its centroid is on the scan's rim and off the centroid (the centroid is over the
    hole, not over the surface). Every hole of the scan keeps at least one removed face: if
    none qualifies, the face whose centroid is nearest to the hole's rim goes.

    Parameters
    ----------
    q : Mesh
        Quads over ``scan`` (Instant Meshes' output).
    scan : Mesh
        One connected component of the scan.

    Returns
    -------
    Mesh
        ``q`` without those faces (unreferenced vertices dropped); may be non-manifold at
        vertices, :func:`repair_quads` goes on from there.
    int
        Faces removed.

    Examples
    --------
    >>> import mr
    >>> from mr.remesh.instant import cut_holes
    >>> g = mr.shapes.grid(6, 6)  # a 6×6 quad patch; the scan is the same patch with a hole
    >>> keep = np.ones(g.n_faces, bool); keep[14] = False
    >>> holed = mr.Mesh(g.vertices, g.faces[keep]).triangulate()
    >>> cut, n = cut_holes(g, holed)
    >>> n, cut.n_faces
    (1, 35)
    """
    rims = _rim_loop_ids(scan)
    if rims is None or q.n_faces == 0:
        return q, 0
    rim, loop_of, n_loops = rims
    # samples: the centroids of the faces' fan triangles (a large polygon that fills a hole
    # is judged by all of its parts), weighted by area
    tri = q.triangulate()
    owner = np.repeat(np.arange(q.n_faces), q.face_sizes - 2)
    C = tri.face_centroids()
    area = np.linalg.norm(face_vector_areas(tri), axis=1)
    _, P = closest_points(scan, C)
    R, seg = closest_on_lines(scan.vertices, rim, C, return_segments=True)
    d_surface = np.linalg.norm(P - C, axis=1)
    d_rim = np.linalg.norm(R - C, axis=1)
    h = median_edge_length(q)
    over_tri = (d_rim <= d_surface + 1e-9 * h) & (d_surface > 0.05 * h)
    total = np.maximum(np.bincount(owner, area, q.n_faces), 1e-300)
    over = np.bincount(owner, area * over_tri, q.n_faces) / total > 0.5
    # per face: the sample nearest to the rim names the hole and scores the face
    order = np.lexsort((d_rim - d_surface, owner))
    first = order[np.r_[True, owner[order][1:] != owner[order][:-1]]]
    loop = loop_of[seg[first]]
    d_rim, d_surface = d_rim[first], d_surface[first]
    # a hole that is neither open in q nor under a removed face: the face nearest to its rim
    B = q.vertices[q.is_boundary_vertex]
    Rb, sb = closest_on_lines(scan.vertices, rim, B, return_segments=True)
    open_loops = loop_of[sb[np.linalg.norm(Rb - B, axis=1) <= 0.75 * h]]
    missing = np.setdiff1d(np.arange(n_loops), np.concatenate([loop[over], open_loops]))
    if missing.size:
        near = np.where(np.isin(loop, missing), d_rim, np.inf)
        order = np.lexsort((near, loop))
        first = order[np.r_[True, loop[order][1:] != loop[order][:-1]]]
        first = first[np.isin(loop[first], missing) & np.isfinite(near[first])]
        over[first] = True
    if not over.any():
        return q, 0
    # removed faces that touch the rest of a hole only at a corner leave a non-manifold
    # vertex: either the kept face there nearest to being over the hole goes too (joining
    # them along edges) or the removed face least over the hole comes back; whichever
    # gives the scan's number of holes
    score = d_rim - d_surface
    want = n_loops
    best = None
    for bridge in (True, False):
        mask = over.copy()
        for _ in range(3):
            out = _keep_faces(q, ~mask)
            if out.nonmanifold_vertices.size == 0:
                break
            used = np.unique(q.face_indices[np.repeat(~mask, q.face_sizes)])
            bad = np.zeros(q.n_vertices, bool)
            bad[used[out.nonmanifold_vertices]] = True
            pick = bad[q.face_indices] & (~mask if bridge else mask)[q.corner_face]
            corner = np.flatnonzero(pick)
            f, v = q.corner_face[corner], q.face_indices[corner]
            order = np.lexsort((score[f] if bridge else -score[f], v))
            first = order[np.r_[True, v[order][1:] != v[order][:-1]]]
            mask[f[first]] = bridge
        out = _keep_faces(q, ~mask)
        loops = boundary_loops(out) if out.is_manifold else None
        if best is None or (loops is not None and len(loops) == want):
            best = (out, int(mask.sum()))
        if loops is not None and len(loops) == want:
            break
    return best



def snap_rims(q: Mesh, scan: Mesh) -> Mesh:
    """``q`` with its boundary vertices moved to their closest points on ``scan``'s rim.

    Examples
    --------
    >>> import mr
    >>> from mr.remesh.instant import snap_rims
    >>> g = mr.shapes.grid(2, 2)
    >>> above = g.with_vertices(g.vertices + [0.0, 0.0, 0.1])  # the scan, a little higher
    >>> snapped = snap_rims(g, above).vertices
    >>> bool(abs(snapped[g.is_boundary_vertex] - above.vertices[g.is_boundary_vertex]).max() < 1e-12)
    True
    """
    b = q.is_boundary_vertex
    if not b.any() or scan.boundary_edges.size == 0:
        return q
    X = q.vertices.copy()
    X[b] = closest_on_lines(scan.vertices, scan.edges[scan.boundary_edges], X[b])
    return q.with_vertices(X)


def check_against(q: Mesh, scan: Mesh) -> str:
    """Why ``q`` is not a faithful quad copy of the connected ``scan`` ('' if it is): it must
    be a manifold, coherently oriented, connected mesh of the scan's genus with the scan's
    boundary loops, except that holes of the scan too small for one face of ``q`` (rim
    shorter than 4 median edges of ``q``) may be closed.

    Examples
    --------
    >>> import mr
    >>> from mr.remesh.instant import check_against
    >>> check_against(mr.shapes.cube(), mr.shapes.cube().triangulate())
    ''
    """
    if q.n_faces == 0:
        return "no faces"
    if not q.is_manifold:
        return f"{q.nonmanifold_edges.size} non-manifold edges, {q.nonmanifold_vertices.size} non-manifold vertices"
    if not q.is_consistently_oriented:
        return "incoherent orientation"
    if q.n_components != 1:
        return f"{q.n_components} pieces"
    lq, ls = boundary_loops(q), boundary_loops(scan)
    if lq is None or ls is None:
        return "a non-manifold boundary"
    # chi + loops = 2 - 2 genus, whatever holes are open
    if q.euler_characteristic + len(lq) != scan.euler_characteristic + len(ls):
        # (as χ + loops: an odd one, of a mesh that is not a surface, has no integer genus)
        return (f"Euler characteristic + boundary loops {q.euler_characteristic + len(lq)} instead of "
                f"{scan.euler_characteristic + len(ls)} (2 − 2·genus)")
    h = median_edge_length(q)
    V = scan.vertices
    perimeters = np.array([np.linalg.norm(V[l] - V[np.roll(l, 1)], axis=1).sum() for l in map(np.asarray, ls)])
    big = int(np.sum(perimeters >= 4 * h))
    if not big <= len(lq) <= len(ls):
        return (f"{len(lq)} boundary loops instead of {len(ls)}"
                + (f" ({len(ls) - big} of them too small for a face may close)" if big < len(ls) else ""))
    return ""


def _same_side(q: Mesh, scan: Mesh) -> Mesh:
    """Reverse all faces of ``q`` if most of its normals point against the scan's."""
    C = q.face_centroids()
    cells, _ = closest_points(scan, C)
    dots = np.einsum("ij,ij->i", face_vector_areas(q), face_vector_areas(scan)[cells])
    if np.sum(dots < 0) <= dots.size / 2:
        return q
    return _reversed(q)


def _manifold(q: Mesh, scan: Mesh, notes: list, fill: bool):
    """Faces on non-manifold edges and at non-manifold vertices removed, detached fragments
    dropped and (``fill``) holes the scan does not have filled, until ``q`` is manifold.
    Returns ``(q, reason)``, reason '' on success; appends what it did to ``notes``."""
    for _ in range(3):
        q, n = _drop_nonmanifold_edges(q)
        if n:
            notes.append(f"{n} faces on non-manifold edges removed")
        if q.n_faces == 0:
            return q, "no faces"
        q, k, rest = _largest_piece(q)
        if k:
            if rest > 0.1:
                return q, f"{k + 1} pieces (the smaller ones hold {rest:.0%} of the faces)"
            notes.append(f"{k} detached fragments ({rest:.1%} of the faces) dropped")
        if q.nonmanifold_vertices.size:
            hit = np.zeros(q.n_faces, bool)
            hit[q.corner_face[np.isin(q.face_indices, q.nonmanifold_vertices)]] = True
            notes.append(f"{int(hit.sum())} faces at non-manifold vertices removed")
            q = _keep_faces(q, ~hit)
            continue
        if fill:
            filled, n = _fill_spurious_holes(q, scan)
            if filled is None:
                continue
            q = filled
            if n:
                notes.append(f"{n} holes the scan does not have filled")
        if q.is_manifold:
            break
    return q, ""


def repair_quads(q: Mesh, scan: Mesh):
    """Repair raw Instant Meshes output of one connected ``scan`` component.

    Returns ``(mesh, notes, reason)``; ``reason`` is '' when the repaired mesh passes
    :func:`check_against`, else what is still wrong (the caller falls back).

    Examples
    --------
    >>> import mr
    >>> from mr.remesh.instant import repair_quads
    >>> m, notes, why = repair_quads(mr.shapes.cube(), mr.shapes.cube().triangulate())
    >>> why, notes
    ('', [])
    """
    notes = []
    q, n = _drop_degenerate(q)
    if n:
        notes.append(f"{n} degenerate faces dropped")
    open_scan = bool(scan.boundary_edges.size)
    q, why = _manifold(q, scan, notes, fill=True)
    if why:
        return q, notes, why
    if open_scan:
        # the holes of an open scan that Instant Meshes closed open again, before holes of
        # its own are filled (one of those can be a real hole it shifted)
        q, n = cut_holes(q, scan)
        if n:
            notes.append(f"{n} faces over holes of the scan removed")
        q, why = _manifold(q, scan, notes, fill=True)
        if why:
            return q, notes, why
    if q.is_manifold and not q.is_consistently_oriented:
        try:
            q, _ = orient_coherently(q)
        except MeshError:
            return q, notes, "non-orientable result"
    why = check_against(q, scan)
    if not why and open_scan:
        fill = q.face_sizes > 4
        touch = np.zeros(q.n_faces, bool)
        touch[q.corner_face[q.is_boundary_vertex[q.face_indices]]] = True
        if (fill & touch).any():
            # a hole of Instant Meshes' own next to a rim of the scan: the scan's hole,
            # shifted; filled, it spans the hole
            why = f"{int((fill & touch).sum())} holes of its own next to the scan's rims"
    if not why and open_scan:
        _, far = match_rims(q, boundary_loops(q), scan, return_far=True)
        if far.any():  # (instant_base tries a field aligned to the rims then)
            notes.append(f"{int(far.sum())} of its rims {RECEDED}")
    if not why:
        q = snap_rims(_same_side(q, scan), scan)
    return q, notes, why


#: Marks the note of :func:`repair_quads` on rims of Instant Meshes that lay a quad row inside
#: the scan's (a flat or nearly flat open scan: its quads cross the rim as a staircase, whose
#: steps snapped onto the rim are degenerate faces).
RECEDED = "a quad row inside the scan's, snapped onto them"

#: Instant Meshes' quads with a field aligned to the rims replace unaligned ones with this many
#: times their degenerate faces or more (a staircase rim: 7–23 against 0–1; the holed bone's
#: sporadic ones: 8 against 3).
ALIGNED_SLIVERS = 4

#: Faces with an interior angle above this many degrees are degenerate (see :func:`_slivers`).
SLIVER_DEGREES = 160.0


def _slivers(q: Mesh) -> int:
    """Number of faces of ``q`` with an interior angle above :data:`SLIVER_DEGREES` (a step of
    a staircase rim snapped onto a straight rim: a triangle with a vertex on one side) or a
    zero-length edge."""
    a, X = q.face_indices, q.vertices
    p, n = X[a[q.prev_corner]] - X[a], X[a[q.next_corner]] - X[a]
    lengths = np.linalg.norm(p, axis=1) * np.linalg.norm(n, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        cos = np.einsum("ij,ij->i", p, n) / lengths
    bad = ~(cos > np.cos(np.radians(SLIVER_DEGREES)))  # (NaN: a zero-length edge)
    return int(np.unique(q.corner_face[bad]).size)


def instant_base(scan: Mesh, faces: int, *, crease_angle: float = 0.0, min_faces: int = 24,
                 patch: bool = False):
    """Quad base of a clean manifold triangle ``scan`` by Instant Meshes, component by component.

    Parameters
    ----------
    scan : Mesh
        Clean, manifold, coherently oriented triangle mesh.
    faces : int
        Wanted base quads in all; each component gets a share proportional to its area.
    crease_angle : float
        Passed to :func:`instant_quads`.
    min_faces : int
        Components whose share is smaller are not remeshed (returned as failed).
    patch : bool, default False
        A component whose quads have its topology but lose parts of it (thin parts: tails,
        horns) at every size tried gets those parts patched in with paired scan triangles
        (:func:`mr.remesh.hybrid.patch_lost_parts`; its note then contains
        :data:`PATCHED`) instead of failing. Off by default (:func:`mr.semi_regular`'s
        ``remesher="auto"`` tries it where a component failed so, and compares): the patched base
        has more faces and can lie farther from the scan (on pymeshlab's cow at 20 000 fine
        quads: 14.4 % irregular vertices instead of 57 %, 0.042 % folded fine faces instead of
        0.220 %, max distance 0.433 % instead of 0.251 %, and 46 % more faces than asked for).

    Returns
    -------
    parts : list of Mesh
        Checked quad meshes, one per component that succeeded, without darts (interior
        vertices of two faces: :func:`mr.remesh.clean.dissolve_two_valent`).
    failed : list of (component_mesh, share, reason, partial)
        Components left to the fallback; ``partial``: the tries that had the component's
        topology and lost only parts of it, as ``(quads, notes)`` (empty with ``patch=True``),
        for :func:`patched_part`.
    notes : list of str
        Repairs done.

    Examples
    --------
    >>> import mr
    >>> from mr.remesh.instant import instant_base
    >>> parts, failed, notes = instant_base(mr.datasets.load_scan("bone"), 400)
    >>> len(parts), failed
    (1, [])
    """
    pieces = _split_components(scan)
    areas = np.array([np.linalg.norm(face_vector_areas(p), axis=1).sum() for p in pieces])
    share = faces * areas / max(areas.sum(), 1e-300)
    parts, failed, notes = [], [], []
    for i, (piece, s) in enumerate(zip(pieces, share)):
        label = f"component {i}" if len(pieces) > 1 else "the scan"
        if s < min_faces:
            failed.append((piece, s, f"too small for field-aligned quads ({s:.0f} < {min_faces} faces)", []))
            continue
        thin = _too_thin(piece, s)
        if thin:
            failed.append((piece, s, thin, []))
            continue
        why, tried, partial, receded_rims = "", [], [], []
        copies = _field_inputs(piece, s)
        budget = RETRY_SECONDS[0] + RETRY_SECONDS[1] * copies[0].n_vertices
        # at every size the cleaned copy first, the copy as it is if that fails (_field_inputs)
        for scale, field_mesh in ((scale, c) for scale in RETRY_SCALES for c in copies):
            which = " (cleaned copy)" if len(copies) > 1 and field_mesh is copies[0] else ""
            t0 = time.perf_counter()
            try:
                raw = instant_quads(field_mesh, int(round(s * scale)), crease_angle=crease_angle)
            except Exception as exc:  # the binding raises RuntimeError and others
                why = f"Instant Meshes failed ({type(exc).__name__}: {exc})"
                seconds = time.perf_counter() - t0
                if seconds > budget:
                    tried.append(f"x{scale:g}{which}: {why}, after {seconds:.0f} s (Instant Meshes' usual time here "
                                 f"is below {budget:.0f} s: not tried at other sizes)")
                    break
                continue
            seconds = time.perf_counter() - t0
            q, n, why = repair_quads(raw, piece)
            receded = not why and any(RECEDED in x for x in n)
            if not why:
                why = _coverage(q, piece)
                if why:  # the right topology, parts of the scan lost: a patch may save it
                    partial.append((q, n))
            if receded:  # (a flat open scan: its corners may be lost too)
                q, n, why = _aligned(q, n, why, field_mesh, piece, int(round(s * scale)), crease_angle)
                if not why and any(RECEDED in x for x in n):
                    # the unaligned quads, their rims snapped a quad row outwards: the last
                    # resort, after every size (the 1.3x try of a bone with two holes at 4000
                    # fine quads matches its rims as they are: 4.3 % irregular, max 0.49 %, no
                    # fold, against 7.5 %, 0.66 % and 0.1 % folded with the snapped rims)
                    receded_rims.append((q, n, scale))
                    why = f"rims {RECEDED.split(',')[0]}"
            if not why:
                break
            tried.append(f"x{scale:g}{which}: {why}")
            if seconds > budget:  # (a thin sheet with creases: 31 s a try, where 0.2-1 s is usual)
                tried.append(f"not tried at other sizes: that took {seconds:.0f} s, Instant Meshes' "
                             f"usual time here is below {budget:.0f} s")
                break
        if why and receded_rims:
            q, n, kept = receded_rims[0]
            n = n + [f"kept the x{kept:g} try: no size matched the scan's rims as they are ({'; '.join(tried)})"]
            why, scale = "", 1  # (the note names the size)
        if why and partial and patch:
            q, note = patched_part(piece, s, partial, label)
            if q is not None:
                notes.append(note)
                parts.append(q)
                continue
        if why:
            failed.append((piece, s, "Instant Meshes' quads have " + "; ".join(tried) if tried else why,
                           [] if patch else partial))
            continue
        if scale != 1:
            n = n + [f"remeshed with {scale:g}x the faces (earlier tries: {'; '.join(tried)})"]
        n = list(n)  # (its own list: the dissolve may add to it)
        q = _without_darts(q, n)
        if n:
            notes.append(f"{label}: " + "; ".join(n))
        parts.append(q)
    return parts, failed, notes


def _without_darts(q: Mesh, notes: list) -> Mesh:
    """Finished quads ``q`` without their darts: interior vertices of two faces, which lie
    folded onto each other, so that the fine faces round them fold
    (:func:`mr.remesh.clean.dissolve_two_valent`); said in ``notes``. Only Instant Meshes'
    quads and their patches lose them: a paired base's darts, dissolved, folded more fine
    faces, not fewer (pymeshlab's cow paired at 20 000 fine quads: 0.220 → 0.235 %, max
    distance 0.251 → 0.332 %)."""
    if not (q.is_manifold and q.is_consistently_oriented):  # (the caller's checks name it)
        return q
    q, k = dissolve_two_valent(q)
    if k:
        notes.append(f"{k} base {'vertex' if k == 1 else 'vertices'} with two faces dissolved (their faces merged)")
    return q


def _aligned(q: Mesh, notes, why: str, field_mesh: Mesh, piece: Mesh, faces: int, crease_angle: float):
    """``(q, notes, why)`` of quads whose rims lay a quad row inside the scan's (:data:`RECEDED`;
    ``why`` is '' or what :func:`_coverage` found), or ``(quads, notes, '')`` of Instant
    Meshes' quads with the field aligned to the rims at the same size, if those pass every
    check and ``q`` did not, or has degenerate faces (:func:`_slivers`), at least
    :data:`ALIGNED_SLIVERS` times theirs. (Unaligned quads of a flat square lose its corners:
    the staircase's rim, snapped, cuts them off by 1.3–1.8 edge lengths.)

    Aligned fields are not the default: on curved open scans they cost irregular vertices
    and fit no better (pymeshlab's open bunny at 20 000 fine quads: 7.0 % irregular instead of
    5.5 %, 0.09 % folded fine faces instead of 0.05 %); on a flat or nearly flat open scan,
    whose unaligned quads cross the rim as a staircase, they remove the degenerate steps (on a 40 × 40 square at 250
    quads: 15 degenerate faces, none aligned; folded fine faces 0.23 % → 0). They need
    more quads for the same size (10–60 % on a disk and a square).
    """
    try:
        raw = instant_quads(field_mesh, faces, crease_angle=crease_angle, align_to_boundaries=True)
    except Exception:  # the binding raises RuntimeError and others: keep the unaligned quads
        return q, notes, why
    q2, n2, why2 = repair_quads(raw, piece)
    if why2 or _coverage(q2, piece):
        return q, notes, why
    if not why:  # (both pass: the aligned ones only if they remove most of the degenerate faces)
        slivers = _slivers(q)
        if slivers == 0 or ALIGNED_SLIVERS * _slivers(q2) > slivers:
            return q, notes, why
    without = why or f"{_slivers(q)} degenerate faces"
    return q2, [x for x in n2 if RECEDED not in x] + [
        f"field aligned to the scan's rims (without: rims {RECEDED.split(',')[0]}, {without})"], ""


#: Face-count factors Instant Meshes is tried with, in order, until its result passes the checks
#: (thin parts of a scan survive at finer resolutions; whether a given size keeps a hole or a
#: thin part is erratic, so a size between two failed ones is tried before a much finer one).
RETRY_SCALES = (1.0, 1.3, 1.15, 1.7)


#: A failed try slower than ``a + b · (input vertices)`` seconds is not retried at other sizes:
#: such a scan (a thin sheet with creases: 31 s a try) would spend minutes before its fallback.
RETRY_SECONDS = (5.0, 2e-4)


#: An open component whose mean width (twice its area over the length of its rims) is below
#: this fraction of its quads' edge (√(area / its share of the quads)) is not given to Instant
#: Meshes: no quad of that size fits across it, and the fields take a minute to find that out
#: (a 10 × 1e-4 strip of 20 triangles: 59 s, then the fallback anyway; a 10 × 1e-3 strip, at
#: 0.35, 3 s). pymeshlab's and pyvista's open sample scans are at 1.38 and above.
THIN_WIDTH = 0.25


def _too_thin(piece: Mesh, share: float) -> str:
    """Why an open component is too thin for its share of quads (:data:`THIN_WIDTH`), or ""."""
    rim = piece.edges[piece.boundary_edges]
    if not rim.size or share <= 0:
        return ""
    length = float(np.linalg.norm(piece.vertices[rim[:, 1]] - piece.vertices[rim[:, 0]], axis=1).sum())
    area = 0.5 * float(np.linalg.norm(face_vector_areas(piece), axis=1).sum())
    width, edge = 2.0 * area / max(length, 1e-300), float(np.sqrt(area / share))
    if width >= THIN_WIDTH * edge:
        return ""
    return (f"too thin for field-aligned quads of its share ({share:.0f}): about {width:.3g} wide (twice its area "
            f"over its rim length), where such a quad is {edge:.3g} across")


#: Input vertices per output quad Instant Meshes is given at most (see :func:`_field_inputs`).
INPUT_PER_QUAD = 12


def _field_inputs(scan: Mesh, faces: float) -> list:
    """What Instant Meshes is given for ``faces`` quads of ``scan``, in the order to try them:
    ``[scan]``, or, if it has many more than ``INPUT_PER_QUAD`` vertices per wanted quad, a
    vertex-clustered copy of it, cleaned, then the same copy as it is.

    Instant Meshes' time grows with its input (0.8 s for pymeshlab's 28k-vertex bunny) while
    its fields need only a few samples per output vertex; the quads it returns are checked
    against, and fitted to, the full scan. The clustering (vertices in one cell of a grid
    merged at their mean, collapsed and repeated triangles dropped) is deterministic, but it
    pinches the copy where the surface is thin or its triangles are slivers, and turns a few
    faces there against their neighbours. Instant Meshes takes such a soup, but then returns
    other quads at every call: on pymeshlab's bunny re-tessellated to 100k triangles (a copy
    with 239 non-manifold edges, 6 faces turned), four calls gave four quad meshes, also pinned
    to one CPU and in fresh processes, while on the scan itself, on a quadric decimation of it
    and on the copy cleaned like a scan (:func:`mr.remesh.clean.clean_scan`: 0.15 s there) four
    calls give one. So the cleaned copy is tried first. The cleaning cuts off what hangs off a
    pinch, though, and on pymeshlab's bunny that is the tips of its ears, which the quads then
    miss at every size; the copy as it is, which keeps them, is tried at the same size next. A
    copy the cleaning cannot make manifold and coherently oriented (a pinch can make it
    non-orientable) is only tried as it is.

    Examples
    --------
    >>> import mr
    >>> scan = mr.datasets.load_scan("bunny")        # 28k vertices: more than 12 per quad
    >>> [(c.n_vertices < scan.n_vertices, c.is_manifold) for c in _field_inputs(scan, 1250)]
    [(True, True), (True, False)]
    """
    copy = _clustered(scan, faces)
    if copy is scan:
        return [scan]
    try:
        cleaned = clean_scan(copy)[0]  # (oriented, too)
    except MeshError:
        return [copy]
    return [cleaned, copy] if cleaned.n_faces >= 4 * faces else [copy]


def _clustered(scan: Mesh, faces: float) -> Mesh:
    """``scan``, or a vertex-clustered copy of it with about ``INPUT_PER_QUAD`` vertices per
    wanted quad if it has many more (see :func:`_field_inputs`)."""
    want = INPUT_PER_QUAD * faces
    if scan.n_vertices <= 1.5 * want:
        return scan
    area = float(np.linalg.norm(face_vector_areas(scan), axis=1).sum())
    X = scan.vertices
    # a cell of a surface of this area holds about one vertex in ~1.5 cells of a grid
    cell = np.sqrt(area / want) / 1.2
    g = np.floor((X - X.min(axis=0)) / cell).astype(np.int64)
    dims = g.max(axis=0) + 1
    _, label = np.unique((g[:, 0] * dims[1] + g[:, 1]) * dims[2] + g[:, 2], return_inverse=True)
    label = label.reshape(-1)
    n = int(label.max()) + 1
    V = np.zeros((n, 3))
    np.add.at(V, label, X)
    V /= np.bincount(label, minlength=n)[:, None]
    F = label[scan.faces]
    F = F[(F[:, 0] != F[:, 1]) & (F[:, 1] != F[:, 2]) & (F[:, 2] != F[:, 0])]
    S = np.sort(F, axis=1)
    _, first = np.unique((S[:, 0] * n + S[:, 1]) * n + S[:, 2], return_index=True)
    F = F[np.sort(first)]
    if len(F) < 4 * faces:
        return scan
    used, inv = np.unique(F, return_inverse=True)
    return Mesh(V[used], inv.reshape(-1, 3), validate=False)


#: Marks the note of a component whose lost parts were patched (see ``instant_base(patch=True)``).
PATCHED = "patched with paired scan triangles"

#: ``(far, reach)`` of :func:`mr.remesh.hybrid.patch_lost_parts`: scan vertices a whole edge
#: length away are lost, and quads within two edge lengths of them go (a narrower cut leaves
#: quads wrapped around the thin parts' roots, which fold when fitted: on the cow, reach 1.5
#: gives max 0.67 % and 0.50 % folded fine faces, reach 2 gives 0.30 % and 0.30 %).
PATCH_SETTINGS = ((1.0, 2.0),)


def patched_part(piece: Mesh, faces: float, partial, label: str):
    """The hybrid quads of a component whose Instant Meshes tries ``partial`` (``(quads,
    notes)``, :func:`instant_base`'s failed entries) lost parts of it: ``(mesh, note)`` with
    the note naming ``label``, or ``(None, why)``.

    Examples
    --------
    >>> patched_part(None, 100.0, [], "the scan")
    (None, 'no quads to patch')
    """
    if not partial:
        return None, "no quads to patch"
    q, n, what = _patched(partial, piece, faces)
    if q is None:
        return None, what
    n = n + [what]
    q = _without_darts(q, n)
    return q, f"{label}: " + "; ".join(n)


def _patched(partial, scan: Mesh, faces: float):
    """The best hybrid base over Instant Meshes results that lost parts of ``scan``
    (fewest irregular vertices, plus half the relative miss of ``faces`` quads; a triangle
    counts as 3/4 of a quad, the share of the fine quads it makes): ``(mesh, notes, what)``,
    or ``(None, [], why)``."""
    from .hybrid import patch_lost_parts
    from .quality import irregular_fraction

    best, why = None, ""
    for q, notes in partial:  # a few candidate sizes
        for far, reach in PATCH_SETTINGS:
            b, what = patch_lost_parts(q, scan, far=far, reach=reach)
            if b is None:
                why = what
                continue
            score = irregular_fraction(b) + 0.5 * abs(b.n_corners / 4 / faces - 1)
            if best is None or score < best[0]:
                best = (score, b, notes, what)
    if best is None:
        return None, [], why
    return best[1], best[2], f"{best[3]} ({PATCHED})"


def _coverage(q: Mesh, scan: Mesh) -> str:
    """'' if ``q`` and ``scan`` are within one median edge length of ``q`` of each other: every
    scan vertex near the quads (no part lost) and every face of the quads near the scan (no
    face spanning a hole; faces are sampled at the centroids of their fan triangles)."""
    h = median_edge_length(q)
    tri = q.triangulate()
    check = maybe_far(tri, scan.vertices, h)
    _, p = closest_points(tri, scan.vertices[check])
    d = np.linalg.norm(p - scan.vertices[check], axis=1)
    worst = float(d.max()) if d.size else 0.0
    if worst > h:
        return f"a part of the scan {worst / h:.1f} edge lengths away from the quads"
    C = tri.face_centroids()
    _, p = closest_points(scan, C)
    d = np.linalg.norm(p - C, axis=1)
    worst = float(d.max()) if d.size else 0.0
    return "" if worst <= h else f"a face {worst / h:.1f} edge lengths away from the scan"


def _split_components(mesh: Mesh):
    """The edge-connected components of ``mesh`` as separate meshes (in order of first face)."""
    k, lab = mesh.n_components, mesh.components
    if k <= 1:
        return [mesh]
    fl = lab[mesh.face_indices[mesh.face_offsets[:-1]]]
    _, first = np.unique(fl, return_index=True)
    order = fl[np.sort(first)]  # the components with faces, in order of first face
    rank = np.full(k, -1, np.int64)
    rank[order] = np.arange(order.size)
    # faces and vertices grouped by component (group_rows: a stable counting sort): each
    # component's faces (in their order) and vertices (by id, as np.unique would give them) are
    # contiguous runs, so the loop below only slices (30,000 components: one O(faces) pass
    # each took 30 s)
    by_face, by_vertex = group_rows(rank[fl], order.size), group_rows(lab, k)
    faces, fstart = by_face.indices.astype(np.int64), by_face.indptr
    verts, vstart = by_vertex.indices.astype(np.int64), by_vertex.indptr
    local = np.empty(mesh.n_vertices, np.int64)
    local[verts] = np.arange(verts.size) - np.repeat(vstart[:-1], np.diff(vstart))
    sizes = mesh.face_sizes[faces]
    corners = mesh.face_indices[segment_positions(mesh.face_offsets, faces)]
    offsets = np.zeros(faces.size + 1, np.int64)
    np.cumsum(sizes, out=offsets[1:])
    out = []
    for c, l in enumerate(order):
        lo, hi = offsets[fstart[c]], offsets[fstart[c + 1]]
        out.append(Mesh.from_flat(mesh.vertices[verts[vstart[l]:vstart[l + 1]]], local[corners[lo:hi]],
                                  offsets[fstart[c]:fstart[c + 1] + 1] - lo, validate=False))
    return out
