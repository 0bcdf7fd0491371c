"""Fitting a subdivided quad base onto the scan it was made from, level by level.

:func:`fit_levels` is the projection step of :func:`mr.semi_regular` (docs/design.md,
semi-regular remeshing): every Catmull–Clark level of the base is projected onto the scan
(:func:`project_onto`: closest points, the rim on the scan's rim, feature vertices on the
scan's feature lines), moved along its normals where the closest points crowd, pulled onto
the parts of the scan it misses (thin tips, rim notches) and untangled where faces fold; the
fine level's remaining folds, copies of the scan's own, are smoothed out off the scan within a
distance budget, and those smoothing cannot open are solved away within the same budget
(:func:`mr.remesh.unfold.unfold`).
:func:`base_features` finds the base edges on the scan's feature lines (tagged as creases by
the caller) and :func:`level_features` their children on the finer levels.
"""

from __future__ import annotations

import numpy as np

from ..geometry import face_vector_areas, median_edge_length
from ..mesh import Mesh
from ..subdivision import catmull_clark
from ._project import closest_on_lines, closest_points, feature_edges, maybe_far
from .quality import folded_faces
from .unfold import UNFOLD_BUDGET, fold_vertices, grow_rings, umbrella, unfold

__all__ = ["base_features", "crease_lines", "fit_levels", "level_features", "project_onto"]


def _child_edges(mesh: Mesh, pairs):
    """The fine edges (vertex pairs of ``catmull_clark(mesh, 1)``) that halve ``pairs``."""
    if len(pairs) == 0:
        return np.zeros((0, 2), np.int64)
    e = mesh.edge_ids(pairs)  # (each pair is an edge)
    mid = mesh.n_vertices + e  # fine order: vertex points, then edge points in mesh.edges order
    P = np.asarray(pairs, np.int64)
    return np.vstack([np.stack([P[:, 0], mid], 1), np.stack([mid, P[:, 1]], 1)])


def crease_lines(scan: Mesh, angle: float):
    """Scan edges sharper than ``angle`` between smooth sides: every other edge of their two
    triangles that is not itself that sharp bends by less than a third of ``angle``.

    A CAD part's feature lines separate flat or gently curved faces; the sharp edges of a
    coarsely tessellated organic scan (a horn tip, a leg of a few triangles) have sharp
    edges next to them on all sides, and tagging them would crease the fine surface there.
    """
    from ..creases import dihedral_angles

    a = dihedral_angles(scan)
    fe = np.flatnonzero(a > angle)
    if fe.size == 0:
        return fe
    ec = scan.edge_corners[fe]
    faces = scan.corner_face[ec]  # the two triangles of each edge
    side = scan.corner_edge.reshape(-1, 3)[faces].reshape(len(fe), 6)
    sa = a[side]
    smooth = (side == fe[:, None]) | (sa > angle) | (sa < angle / 3.0)
    return fe[smooth.all(axis=1)]


def base_features(base: Mesh, scan: Mesh, angle: float):
    """Base edges lying on the scan's feature lines (:func:`crease_lines`), and those lines."""
    fe = crease_lines(scan, angle)
    if fe.size == 0 or base.n_edges == 0:
        return np.zeros((0, 2), np.int64), np.zeros((0, 2), np.int64)
    lines = scan.edges[fe]
    E = base.edges
    X = base.vertices
    h = np.linalg.norm(X[E[:, 0]] - X[E[:, 1]], axis=1)
    tol = 0.1 * np.median(h)
    pts = np.vstack([X, 0.5 * (X[E[:, 0]] + X[E[:, 1]])])
    d = np.linalg.norm(closest_on_lines(scan.vertices, lines, pts) - pts, axis=1)
    near_v, near_m = d[:base.n_vertices] <= tol, d[base.n_vertices:] <= tol
    on = near_v[E[:, 0]] & near_v[E[:, 1]] & near_m
    # and the base itself bends there (not an edge running along a flat side next to the line)
    bent = np.zeros(base.n_edges, bool)
    bent[feature_edges(base, 0.5 * angle)] = True
    return E[on & bent], lines


def project_onto(subdivided: Mesh, scan: Mesh, fine_features, lines):
    """Closest points on the scan; rim vertices on its rim, feature vertices on its lines."""
    S = subdivided.vertices
    _, P = closest_points(scan, S)
    rim = subdivided.is_boundary_vertex
    if rim.any() and scan.boundary_edges.size:
        P[rim] = closest_on_lines(scan.vertices, scan.edges[scan.boundary_edges], S[rim])
    if len(fine_features):
        fv = np.unique(fine_features)
        P[fv] = closest_on_lines(scan.vertices, lines, S[fv])
    return P


def _untangle(subdivided: Mesh, scan: Mesh, P, pinned, iterations: int = 4):
    """Fold repair after the projection: vertices of folded faces go to the average of their
    neighbours, projected back onto the scan (a few rounds, only where faces fold)."""
    A, W = umbrella(subdivided)
    fine = subdivided.with_vertices(P)
    moved = 0
    for _ in range(iterations):
        bad = folded_faces(fine, 120.0) | (np.einsum("ij,ij->i", face_vector_areas(subdivided),
                                                      face_vector_areas(fine)) < 0)
        if not bad.any():
            break
        # one ring more, so the neighbourhood relaxes together
        mask = fold_vertices(subdivided, bad, A, 1) & ~pinned
        if not mask.any():
            break
        Q = P.copy()
        Q[mask] = (W @ P)[mask]
        _, Q[mask] = closest_points(scan, Q[mask])
        P = Q
        moved += int(mask.sum())
        fine = subdivided.with_vertices(P)
    return P, moved


def _relax_around(A, W, scan: Mesh, P, moved, fixed, rings: int, relax: int):
    """The ``rings`` rings of neighbours of ``moved`` (except ``fixed``) follow them: ``relax``
    rounds of the umbrella average, each projected onto the scan (``P`` is changed in
    place). Returns the ring mask (``moved`` included)."""
    ring = grow_rings(A, moved, rings)
    free = np.flatnonzero(ring & ~fixed)
    for _ in range(relax):
        if free.size == 0:
            break
        _, P[free] = closest_points(scan, (W @ P)[free])
    return ring


def _fit(mesh: Mesh, scan: Mesh, P, pinned, *, rounds: int = 3, threshold: float = 0.25,
         rings: int = 2, relax: int = 3, notches: bool = True):
    """Pull the surface ``mesh.with_vertices(P)`` onto parts of the scan it misses.

    Closest-point projection of a subdivision surface leaves thin or strongly curved parts
    of the scan (ear tips, fins, the rim of a plate) uncovered: the smooth surface is shrunk
    there, and every vertex lands on the sides. Each round, every scan vertex farther than
    ``threshold`` edge lengths from the surface pulls the nearest corner of its closest face
    onto itself (the farthest scan vertex wins a corner), and the ``rings`` rings of
    neighbours around the moved corners follow them: ``relax`` rounds of the umbrella average,
    each projected back onto the scan, so the gap is spanned by several faces instead of one
    stretched one. A corner of the scan's rim pulls the nearest rim vertex instead (along
    the rim), and so does, with ``notches``, a scan rim vertex farther than 2 ``threshold``
    edge lengths from the rim: the tip of a notch of the scan's hole that the rim cuts across
    (the tip lies under a face spanning the notch, so it is near the surface, but the face is
    over the hole). Later rounds only look at scan vertices near the vertices that moved.

    Parameters
    ----------
    mesh : Mesh
        Connectivity (all quads).
    scan : Mesh
        Triangle surface.
    P : (n, 3) float
        Current positions (on the scan).
    pinned : (n,) bool
        Rim and feature-line vertices: they stay where they are, except that rim vertices
        may move onto corners of the scan's rim.
    rounds, threshold, rings, relax, notches
        See above.

    Returns
    -------
    P : (n, 3) float
    pulled : (n,) bool
        Vertices pulled onto scan vertices (the caller's fold repair keeps them there: they
        hold the tips the surface would otherwise lose).
    """
    from scipy.spatial import cKDTree

    A, W = umbrella(mesh)
    h = median_edge_length(mesh, P)
    tris = mesh.triangulate().faces
    region = np.arange(scan.n_vertices)
    fixed = np.asarray(pinned, bool).copy()
    rim = mesh.is_boundary_vertex & fixed
    scan_rim = scan.is_boundary_vertex
    rim_moved = np.zeros(mesh.n_vertices, bool)
    P = np.array(P, np.float64)
    for _ in range(rounds):
        surface = Mesh(P, tris, validate=False)
        if region.size > mesh.n_vertices // 4:  # few points: the exact query is cheaper
            region = region[maybe_far(surface, scan.vertices[region], threshold * h)]
        targets = scan.vertices[region]
        cells, c = closest_points(surface, targets)
        d = np.linalg.norm(c - targets, axis=1)
        far = np.flatnonzero(d > threshold * h)
        if far.size == 0:
            break
        corners = tris[cells[far]]
        # the nearest corner that may still move (one already pulled keeps its scan vertex)
        dist = np.linalg.norm(P[corners] - targets[far, None, :], axis=2)
        dist[fixed[corners]] = np.inf
        pick = np.argmin(dist, axis=1)
        v = corners[np.arange(far.size), pick]
        ok = np.isfinite(dist[np.arange(far.size), pick])
        if rim.any():
            # a corner of the scan's rim pulls the nearest rim vertex (which stays on the rim)
            on_rim = scan_rim[region[far]]
            if on_rim.any():
                _, k = cKDTree(P[rim]).query(targets[far[on_rim]])
                v[on_rim] = np.flatnonzero(rim)[k]
                ok[on_rim] = ~rim_moved[v[on_rim]]
                rim_moved[v[on_rim]] = True
        far, v = far[ok], v[ok]
        if far.size == 0:
            break
        order = np.argsort(d[far])  # the farthest last, so it wins the assignment
        P[v[order]] = targets[far[order]]
        moved = np.zeros(mesh.n_vertices, bool)
        moved[v] = True
        fixed |= moved
        ring = _relax_around(A, W, scan, P, moved, fixed, rings, relax)
        # only the neighbourhood of what moved can still be far
        dist, _ = cKDTree(P[ring]).query(scan.vertices, distance_upper_bound=3.0 * h)
        region = np.flatnonzero(np.isfinite(dist))
        if region.size == 0:
            break
    if notches and rim.any() and scan_rim.any():
        fixed |= _pull_rim_notches(mesh, scan, P, A, W, fixed, rim, rim_moved, 2 * threshold * h, 2 * h, rings, relax)
    return P, fixed & ~np.asarray(pinned, bool)


def _pull_rim_notches(mesh: Mesh, scan: Mesh, P, A, W, fixed, rim, taken, gap: float, reach: float,
                      rings: int, relax: int):
    """Pull rim vertices into the notches of the scan's rim that the rim cuts across (a
    notch's tip lies under a face spanning it: near the surface, but the face is over the
    hole), their rings following; a pull whose neighbourhood folds (a jagged rim) is undone.
    ``P`` is changed in place; returns the pulled vertices (n,) bool."""
    from scipy.spatial import cKDTree

    tips, v = _rim_notches(mesh, scan, P, rim, taken, gap, reach)
    pulled = np.zeros(mesh.n_vertices, bool)
    if v.size == 0:
        return pulled
    before = P.copy()
    folded_before = folded_faces(mesh.with_vertices(P))
    for _ in range(3):  # pull, then again without the pulls next to new folds
        P[...] = before
        P[v] = tips
        pulled[:] = False
        pulled[v] = True
        _relax_around(A, W, scan, P, pulled, fixed | pulled, rings, relax)
        new = folded_faces(mesh.with_vertices(P)) & ~folded_before
        if not new.any():
            return pulled
        corners = mesh.face_indices[new[mesh.corner_face]]
        near, _ = cKDTree(P[corners]).query(P[v], distance_upper_bound=(rings + 1) * reach)
        keep = ~np.isfinite(near)
        tips, v = tips[keep], v[keep]
        if v.size == 0:
            break
    P[...] = before
    pulled[:] = False
    return pulled


def _rim_notches(mesh: Mesh, scan: Mesh, P, rim, taken, gap: float, reach: float):
    """Scan rim vertices farther than ``gap`` from the rim of ``mesh`` at ``P`` and, for each,
    the nearest rim vertex (within ``reach``, not ``taken``, one tip per vertex: the farthest)."""
    from scipy.spatial import cKDTree

    q = scan.vertices[scan.is_boundary_vertex]
    dn = np.linalg.norm(closest_on_lines(P, mesh.edges[mesh.boundary_edges], q) - q, axis=1)
    sel = np.flatnonzero(dn > gap)
    if sel.size == 0:
        return np.zeros((0, 3)), np.zeros(0, np.int64)
    ids = np.flatnonzero(rim)
    dd, k = cKDTree(P[ids]).query(q[sel])
    v = ids[k]
    ok = (dd < reach) & ~taken[v]
    sel, v = sel[ok], v[ok]
    order = np.argsort(dn[sel])[::-1]  # the farthest tip first: it keeps the vertex
    v, first = np.unique(v[order], return_index=True)
    return q[sel[order[first]]], v


def _along_normals(mesh: Mesh, scan: Mesh, P, pinned, cache: list, *, moved: float = 0.2,
                   reach: float = 2.0):
    """Move vertices that the closest-point projection moved far (more than ``moved`` edge
    lengths) to where the line along their normal meets the scan instead (within ``reach``
    edge lengths, on the scan's side the normal points out of).

    Next to a sharp edge or a strongly curved part, the closest points of a smooth surface
    crowd onto the edge and leave long faces cutting across it; along the normals they spread
    over both sides, as the surface itself does. ``cache`` holds the scan's locator for the
    next level. Returns the new positions.
    """
    from ._locate import TriangleLocator

    S = mesh.vertices
    h = median_edge_length(mesh)
    sel = np.flatnonzero((np.linalg.norm(P - S, axis=1) > moved * h) & ~pinned)
    if sel.size == 0:
        return P
    if not cache:
        cache.append(TriangleLocator(scan.vertices, scan.faces))
    from ..geometry import vertex_normals

    cells, X, _ = cache[0].cast(S[sel], vertex_normals(mesh)[sel], reach * h, facing=0.0)
    hit = cells >= 0
    P = P.copy()
    P[sel[hit]] = X[hit]
    return P


def fit_levels(base: Mesh, scan: Mesh, levels: int, boundary: str, base_feats, lines):
    """Fine positions fitted level by level: every level is the Catmull–Clark step of the
    previous fitted level, projected onto the scan (:func:`project_onto`; the neighbours of rim
    and feature vertices relaxed after them, vertices moved far sent along their normals
    instead, :func:`_along_normals`), fitted to the parts it misses (:func:`_fit`) and
    untangled (:func:`_untangle`, the pulled vertices kept). A coarse level reaches into a
    thin part with few, large faces; the next step then starts there instead of inside.

    Returns
    -------
    fine : Mesh
        Faces of ``catmull_clark(base, levels, boundary)``, fitted positions.
    fine_feats : (k, 2) int
        Feature edges of ``fine``.
    moves : (int, int, int)
        Vertices pulled onto the scan, vertex moves of the fold repair (all levels), fine
        vertex moves off the scan that smooth out or solve away its folds (:func:`mr.remesh.unfold.unfold`).
    """
    cur, feats = base, np.asarray(base_feats, np.int64).reshape(-1, 2)
    pulled = untangled = unfolded = 0
    locator = []
    for lev in range(levels):
        feats = _child_edges(cur, feats)
        cur = catmull_clark(cur, 1, boundary)
        P = project_onto(cur, scan, feats, lines)
        pinned = cur.is_boundary_vertex.copy()
        if len(feats):
            pinned[np.unique(feats)] = True
        if pinned.any():  # the neighbours of rim and feature vertices follow them
            A, W = umbrella(cur)
            _relax_around(A, W, scan, P, pinned, pinned, 2, 3)
        P = _along_normals(cur, scan, P, pinned, locator)
        # rim notches are pulled on every level but the finest, which then refines them
        # smoothly (pulled on the finest too, the rim vertices fold their faces: bunny10k's
        # folded faces 0.047 -> 0.065 %; on no level, one face spans a notch: max 0.78 %)
        P, on_scan = _fit(cur, scan, P, pinned, notches=lev < levels - 1)
        pulled += int(on_scan.sum())
        P, n = _untangle(cur, scan, P, pinned | on_scan)
        untangled += n
        if lev == levels - 1:
            # feature vertices may move here, within the budget of their lines: where the scan's
            # own edge is a knife (pyvista's airplane's wings and tail turn by up to 164°), its
            # fine copy folds, and rounding it is the only repair (the airplane's folded faces:
            # 0.95 % with the feature vertices pinned, 0.12 % so)
            P, n = unfold(cur, scan, P, cur.is_boundary_vertex, UNFOLD_BUDGET * scan.bbox_diagonal,
                           lines=lines, on_lines=pinned & ~cur.is_boundary_vertex)
            unfolded += n
        cur = cur.with_vertices(P)
    return cur, feats, (pulled, untangled, unfolded)


def level_features(base, levels, boundary, pairs):
    """Feature edges of every level: base pairs and their children down to the fine mesh."""
    cur, fine_pairs = base, np.asarray(pairs, np.int64).reshape(-1, 2)
    for _ in range(levels):
        fine_pairs = _child_edges(cur, fine_pairs)
        cur = catmull_clark(cur, 1, boundary)
    return fine_pairs
