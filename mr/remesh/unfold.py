"""Folds of a fitted fine mesh smoothed out, or solved away, off the scan within a distance budget.

Where the scan itself folds (a knife-thin ear, a low-poly leg, a wing's knife-edged trailing
edge), its closest points fold the fine surface the same way, and a repair that projects onto
the scan again brings the fold back. :func:`unfold`, the last step of the fit
(:func:`mr.remesh.fitting.fit_levels`), therefore moves the folded faces' vertices *off* the
scan, as far as a :class:`DistanceBudget` allows:

1. smoothing: umbrella averages on the folded faces' vertices and one ring, a few rounds;
   where that opens more than the budget, the moved vertices near the violation are pinned
   and the smoothing starts again;
2. a solve (:func:`solve_folds`) for what smoothing cannot open — a wing tip one or two fine
   faces across, or a 16° knife edge, which a row of narrower faces next to it must round in
   three turns under 120° where an average evens the rows out: per cluster of the remaining
   folded faces' vertices, a least-squares solve of hinges on the faces' and corners' normals
   (:func:`mr.remesh.fold_solve.open_folds`), kept where it leaves fewer folds, no more
   concave quads, and nothing beyond the budget.

The fold measure is issue 15's (:class:`mr.remesh.quality.FoldedFaces`: neighbouring faces
whose normals differ by more than 120°).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .._core.sparse import segment_positions
from ..errors import TopologyError
from ..geometry import median_edge_length
from ..mesh import Mesh
from ._project import closest_on_lines, closest_points
from .fold_solve import open_folds
from .quality import FoldedFaces, quad_shape

__all__ = ["UNFOLD_BUDGET", "SOLVE_RINGS", "SOLVE_MAX_VERTICES", "SOLVE_MAX_TOTAL", "DistanceBudget", "unfold",
           "solve_folds", "umbrella", "grow_rings", "fold_vertices"]

#: How far (a fraction of the scan's bounding-box diagonal) :func:`unfold` may take the fine
#: surface from the scan, both ways, to smooth out a fold the scan itself has: under issue 15's
#: 0.5 % max distance with room for the float32 of a file.
UNFOLD_BUDGET = 0.0045

#: Rings of neighbours around the folded faces' vertices that :func:`solve_folds` solves for.
SOLVE_RINGS = 2

#: Largest cluster (vertices) :func:`solve_folds` solves for; a larger one stays as it is.
SOLVE_MAX_VERTICES = 600

#: Most vertices :func:`solve_folds` solves for in all (smallest clusters first): a solve costs
#: about 2 ms a vertex here, so a badly folded mesh costs seconds, not minutes.
SOLVE_MAX_TOTAL = 2000


def umbrella(mesh: Mesh):
    """Adjacency and the row-normalised umbrella matrix of ``mesh``.

    Returns
    -------
    A : (n, n) sparse
        ``mesh.adjacency``.
    W : (n, n) sparse
        ``D⁻¹ A`` (D the valences): ``W @ P`` is every vertex's average of its neighbours.

    Examples
    --------
    >>> import mr
    >>> A, W = umbrella(mr.shapes.cube())
    >>> bool(np.allclose(W.sum(axis=1), 1.0))
    True
    """
    A = mesh.adjacency
    deg = np.asarray(A.sum(axis=1)).ravel()
    return A, sp.diags(1.0 / np.maximum(deg, 1)) @ A


def grow_rings(A, mask, rings: int) -> np.ndarray:
    """(n,) bool: ``mask`` and ``rings`` rings of neighbours around it (``A``: the adjacency).

    Examples
    --------
    >>> import mr
    >>> g = mr.shapes.grid(4, 4)
    >>> int(grow_rings(g.adjacency, np.arange(g.n_vertices) == 12, 1).sum())  # a vertex and its 4 neighbours
    5
    """
    mask = np.asarray(mask, bool)
    for _ in range(rings):
        mask = (A @ mask.astype(np.float64) > 0) | mask
    return mask


def fold_vertices(mesh: Mesh, folded, A, rings: int):
    """(n,) bool: the corners of the ``folded`` faces ((m,) bool) and ``rings`` rings of
    neighbours around them (``A``: the adjacency).

    Examples
    --------
    >>> import mr
    >>> g = mr.shapes.grid(3, 3)
    >>> folded = np.zeros(g.n_faces, bool); folded[4] = True      # the middle quad
    >>> int(fold_vertices(g, folded, g.adjacency, 0).sum()), int(fold_vertices(g, folded, g.adjacency, 1).sum())
    (4, 12)
    """
    mask = np.zeros(mesh.n_vertices, bool)
    mask[mesh.face_indices[np.repeat(folded, mesh.face_sizes)]] = True
    return grow_rings(A, mask, rings)


def _check_quads(mesh: Mesh, what: str) -> None:
    """TopologyError naming the first face that is not a quad (the repairs work on the fitted
    fine level, all quads)."""
    bad = np.flatnonzero(mesh.face_sizes != 4)
    if mesh.n_faces == 0 or bad.size:
        which = (f"face {int(bad[0])} has {int(mesh.face_sizes[bad[0]])} corners" if bad.size else "it has no faces")
        raise TopologyError(f"{what} needs an all-quad mesh (the fitted fine level): {which}")


class DistanceBudget:
    """What a repair's moves may cost: ``budget`` of distance between the fine surface and the
    scan (both ways), and of a feature vertex from the scan's feature lines.

    A move from the positions the budget was made at (``P``) to ``Q`` is over budget where

    * a scan vertex is farther than ``budget`` from the surface at ``Q``, and farther than it
      was at ``P`` (a scan vertex already farther, at a thin tip the surface never reached,
      may not get farther still);
    * a moved vertex or the centroid of a face with a moved corner is farther than ``budget``
      from the scan;
    * a moved vertex of ``on_lines`` is farther than ``budget`` from ``lines``.

    Every scan vertex's closest face at ``P`` and its distance are found once. A scan vertex
    whose closest face did not move is no farther at ``Q`` (that face is still there), so only
    those whose closest face moved are measured again, against the moved faces and two rings of
    faces around them: where a closer face lies beyond those, the move is refused though it
    need not be, never the other way round.

    Parameters
    ----------
    mesh : Mesh
        Connectivity (all quads).
    scan : Mesh
        Triangle surface.
    P : (n, 3) float
        The positions the moves start from.
    budget : float
        Scan units.
    lines : (k, 2) int, optional
        The scan's feature lines (edges of ``scan``), with
    on_lines : (n,) bool, optional
        the vertices that lie on them (default: none).

    Examples
    --------
    >>> import mr
    >>> g = mr.shapes.grid(4, 4)
    >>> b = DistanceBudget(g, g.triangulate(), g.vertices, 0.1)
    >>> Q = g.vertices.copy(); Q[12, 2] += 0.5                   # an inner vertex lifted by 0.5
    >>> far_scan, off, faces = b.over(Q, np.arange(g.n_vertices) == 12)
    >>> bool(off[0]), faces.tolist()
    (True, [5, 6, 9, 10])
    """

    def __init__(self, mesh: Mesh, scan: Mesh, P, budget: float, lines=None, on_lines=None):
        _check_quads(mesh, "DistanceBudget")
        self.mesh, self.scan, self.budget = mesh, scan, float(budget)
        self.lines = lines if lines is not None and len(lines) else None
        self.on_lines = np.zeros(mesh.n_vertices, bool) if on_lines is None else np.asarray(on_lines, bool)
        self.P = np.asarray(P, np.float64)
        self.quads = mesh.face_indices.reshape(-1, 4)
        self.A = mesh.adjacency
        surface = Mesh(self.P, mesh.triangulate().faces, validate=False)
        cells, closest = closest_points(surface, scan.vertices)
        self.closest_face = np.asarray(cells, np.int64) // 2  # (the triangulation fans two a quad, in order)
        self.before = np.linalg.norm(closest - scan.vertices, axis=1)

    def over(self, Q, moved, new=None):
        """The violations of the move to ``Q``.

        Parameters
        ----------
        Q : (n, 3) float
            New positions.
        moved : (n,) bool
            Every vertex where ``Q`` differs from the budget's ``P``.
        new : (n,) bool, optional
            The vertices whose own distances to measure (default ``moved``): those moved since
            the last accepted check, whose faces and feature vertices have not been measured.

        Returns
        -------
        far_scan : (k, 3) float
            Scan vertices over budget.
        off : (len(ids) + len(faces),) bool
            The ``new`` vertices (``ids = flatnonzero(new)``), then the centroids of ``faces``,
            over budget.
        faces : (f,) int
            The faces with a ``new`` corner.
        """
        mesh, scan, budget = self.mesh, self.scan, self.budget
        moved = np.asarray(moved, bool)
        new = moved if new is None else np.asarray(new, bool)
        ids = np.flatnonzero(new)
        faces = np.unique(mesh.corner_face[new[mesh.face_indices]])
        changed = np.zeros(mesh.n_faces, bool)
        changed[mesh.corner_face[moved[mesh.face_indices]]] = True
        again = np.flatnonzero(changed[self.closest_face])
        far_scan = np.zeros((0, 3))
        if again.size:
            ring = fold_vertices(mesh, changed, self.A, 2)
            q = self.quads[np.unique(mesh.corner_face[ring[mesh.face_indices]])]
            patch = Mesh(Q, np.vstack([q[:, [0, 1, 2]], q[:, [0, 2, 3]]]), validate=False)
            p = scan.vertices[again]
            after = np.linalg.norm(closest_points(patch, p)[1] - p, axis=1)
            # (two locators round differently: a distance that did not change may differ in its last bits)
            far_scan = p[(after > budget) & (after > self.before[again] + 1e-9 * budget)]
        # and the new vertices and the centroids of their faces within the budget of the scan
        probes = np.vstack([Q[ids], Q[self.quads[faces]].mean(axis=1)])
        off = np.zeros(probes.shape[0], bool)
        if probes.shape[0]:
            off = np.linalg.norm(closest_points(scan, probes)[1] - probes, axis=1) > budget
        if self.lines is not None and self.on_lines[ids].any():
            on = np.flatnonzero(self.on_lines[ids])
            X = Q[ids[on]]
            off[on] |= np.linalg.norm(closest_on_lines(scan.vertices, self.lines, X) - X, axis=1) > budget
        return far_scan, off, faces


def _relaxed(mesh: Mesh, P, folds: FoldedFaces, A, W, pinned, rounds: int, rings: int):
    """``P`` after up to ``rounds`` rounds of the umbrella average on the folded faces' vertices
    and ``rings`` rings around them (not ``pinned``), off the scan, until nothing folds
    (``folds``, the folds at ``P``, follows the moves)."""
    P = P.copy()
    for _ in range(rounds):
        bad = folds.faces
        if not bad.any():
            break
        mask = fold_vertices(mesh, bad, A, rings) & ~pinned
        if not mask.any():
            break
        ids = np.flatnonzero(mask)
        P[ids] = (W @ P)[ids]
        folds.moved(P, ids)
    return P


def unfold(mesh: Mesh, scan: Mesh, P, pinned, budget: float, *, lines=None, on_lines=None, rounds: int = 10,
           rings: int = 1, tries: int = 8, solve: bool = True):
    """Smooth out the folds the projection copied from the scan, as far as ``budget`` allows,
    then solve away what smoothing cannot open (``solve``, :func:`solve_folds`).

    The folded faces' vertices (and ``rings`` rings) take the umbrella average without the
    projection, up to ``rounds`` rounds, until nothing folds. Wherever that is over the budget
    (:class:`DistanceBudget`), the moved vertices within two edge lengths of a scan vertex over
    it (and the one nearest to it) and those over it themselves are pinned, and the smoothing
    starts again from ``P``, up to ``tries`` times: the folds that remain are those whose
    smoothing costs more than the budget. Moves that unfold no face are not kept. Only the
    faces around moved vertices are measured again (:class:`mr.remesh.quality.FoldedFaces`).

    Parameters
    ----------
    mesh : Mesh
        Connectivity (all quads).
    scan : Mesh
        Triangle surface.
    P : (n, 3) float
        Fitted positions.
    pinned : (n,) bool
        Vertices that stay (the rim).
    budget : float
        Scan units (:class:`DistanceBudget`).
    lines : (k, 2) int, optional
        The scan's feature lines (edges of ``scan``), with
    on_lines : (n,) bool, optional
        the vertices that lie on them (the fine feature vertices): they may move, but stay
        within ``budget`` of the lines (a knife edge is rounded, not moved).
    rounds : int, default 10
        Most umbrella rounds of one try.
    rings : int, default 1
        Rings of neighbours around the folded faces' vertices that move with them.
    tries : int, default 8
        Most starts of the smoothing (each after pinning the vertices near a violation).
    solve : bool, default True
        Solve for the folds smoothing leaves.

    Returns
    -------
    P : (n, 3) float
        New positions (``P`` itself when nothing folds or nothing may move).
    moved : int
        Vertices moved by the smoothing, plus those of the clusters the solve kept.

    Examples
    --------
    >>> import mr
    >>> g = mr.shapes.grid(4, 4)
    >>> unfold(g, g.triangulate(), g.vertices, g.is_boundary_vertex, 0.1)[1]  # nothing folds
    0
    """
    from scipy.spatial import cKDTree

    _check_quads(mesh, "unfold")
    at_P = FoldedFaces(mesh, P)
    folds = int(at_P.faces.sum())
    if folds == 0:
        return P, 0
    check = DistanceBudget(mesh, scan, P, budget, lines, on_lines)
    A, W = umbrella(mesh)
    h = median_edge_length(mesh, P)
    pin = np.asarray(pinned, bool).copy()
    smoothed, n_smoothed, folds_there = P, 0, at_P
    for _ in range(tries):
        after_moves = at_P.copy()
        Q = _relaxed(mesh, P, after_moves, A, W, pin, rounds, rings)
        moved = np.any(Q != P, axis=1)
        if not moved.any():
            break
        ids = np.flatnonzero(moved)
        far_scan, off, faces = check.over(Q, moved)
        if far_scan.shape[0] == 0 and not off.any():
            # (moves that unfold nothing, next to pinned rims, are not kept)
            if after_moves.faces.sum() < folds:
                smoothed, n_smoothed, folds_there = Q, int(ids.size), after_moves
            break
        # pin what moved near the violations, and start again
        hold = [ids[off[:ids.size]], mesh.face_indices[segment_positions(mesh.face_offsets, faces[off[ids.size:]])]]
        if far_scan.shape[0]:
            near, _ = cKDTree(far_scan).query(Q[ids], distance_upper_bound=2.0 * h)
            hold.append(ids[np.isfinite(near)])
            # (and the moved vertex nearest to each: a long face's violation may have none within 2h)
            hold.append(ids[cKDTree(Q[ids]).query(far_scan)[1]])
        hold = np.concatenate(hold)
        new = hold[moved[hold] & ~pin[hold]]
        if new.size == 0:  # nothing more to pin near the violations: every fold stays
            break
        pin[new] = True
    if not solve:
        return smoothed, n_smoothed
    solved, n_solved = solve_folds(mesh, smoothed, pinned, check, A=A, folds=folds_there)
    return solved, n_smoothed + n_solved


def solve_folds(mesh: Mesh, P, pinned, check: DistanceBudget, *, A=None, folds: FoldedFaces | None = None):
    """The folds at ``P`` opened by a least-squares solve per cluster
    (:func:`mr.remesh.fold_solve.open_folds`), kept where it leaves fewer folded faces, makes
    no quad concave (:func:`mr.remesh.quality.quad_shape` ≤ 0) and nothing over ``check``.

    A cluster is a connected set of the folded faces' vertices and ``SOLVE_RINGS`` rings around
    them (not ``pinned``); the hinges are the interior edges of the faces around it. Clusters
    are solved smallest first, up to ``SOLVE_MAX_VERTICES`` each and ``SOLVE_MAX_TOTAL`` in all;
    a solution that makes a quad concave is not kept.

    Parameters
    ----------
    mesh : Mesh
        Connectivity (all quads).
    P : (n, 3) float
        Positions.
    pinned : (n,) bool
        Vertices that stay.
    check : DistanceBudget
        The budget the moves are judged by (made at ``P`` or before it).
    A : sparse matrix, optional
        ``mesh.adjacency``.
    folds : FoldedFaces, optional
        The folds at ``P``, if they are known (it is then changed).

    Returns
    -------
    P : (n, 3) float
    moved : int
        Vertices of the clusters kept.
    """
    _check_quads(mesh, "solve_folds")
    folds = FoldedFaces(mesh, P) if folds is None else folds
    if not folds.faces.any():
        return P, 0
    A = mesh.adjacency if A is None else A
    mask = fold_vertices(mesh, folds.faces, A, SOLVE_RINGS) & ~np.asarray(pinned, bool)
    ids_all = np.flatnonzero(mask)
    if ids_all.size == 0:
        return P, 0
    _, label = sp.csgraph.connected_components(A[ids_all][:, ids_all], directed=False)
    h = median_edge_length(mesh, P)
    quads = mesh.face_indices.reshape(-1, 4)
    edge_faces = mesh.edge_faces
    order = np.argsort(label, kind="stable")
    clusters = np.split(ids_all[order], np.flatnonzero(np.diff(label[order])) + 1)
    P = np.array(P, np.float64)
    since = np.any(P != check.P, axis=1)  # the vertices the budget has seen move
    kept = solved = 0
    for ids in sorted(clusters, key=len):
        solved += ids.size
        if ids.size > SOLVE_MAX_VERTICES or solved > SOLVE_MAX_TOTAL:
            break
        moving = np.zeros(mesh.n_vertices, bool)
        moving[ids] = True
        faces = np.unique(mesh.corner_face[moving[mesh.face_indices]])
        edges = np.unique(mesh.corner_edge[segment_positions(mesh.face_offsets, faces)])
        edges = edges[edge_faces[edges, 1] >= 0]
        around, hinges = np.unique(edge_faces[edges], return_inverse=True)
        # the solve sees only the vertices of its faces, numbered locally
        local, corners = np.unique(quads[around], return_inverse=True)
        Q = P.copy()
        Q[ids] = open_folds(P[local], corners.reshape(-1, 4), hinges.reshape(-1, 2),
                            np.searchsorted(local, ids), h=h)
        after = folds.copy()
        after.moved(Q, ids)
        if after.faces.sum() >= folds.faces.sum():
            continue
        # (a fold opened by making a quad concave is no repair)
        if np.any((quad_shape(Q[quads[faces]]) <= 0) & (quad_shape(P[quads[faces]]) > 0)):
            continue
        # judged from the budget's own start (the moves kept so far are in it); only this
        # cluster's vertices and faces are new to it
        far_scan, off, _ = check.over(Q, moving | since, new=moving)
        if far_scan.shape[0] or off.any():
            continue
        P, folds = Q, after
        since |= moving
        kept += int(ids.size)
    return P, kept
