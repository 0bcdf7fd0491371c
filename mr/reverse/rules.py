"""The inverse Catmull–Clark rules, written once (docs/design.md §6, "Exact reverse").

The forward rules live in :mod:`mr.subdivision` (:func:`~mr.subdivision.vertex_point_weights`,
:func:`~mr.subdivision.edge_point_weights`, :func:`~mr.subdivision.crease_point_weights`,
:func:`~mr.subdivision.face_point_weight`); the inverse weights here are derived from them, and
every evaluation of the reverse — the quad-local fast path (:class:`QuadRules`), the sparse
matrix (:func:`exact_matrix`) and the ``prefer="auto"`` estimate
(:func:`mr.reverse.labelling.estimate_scores`) — uses these functions:

* interior, ``k ≠ 3``: ``v = k/(k−3) v' − 4/(k(k−3)) Σ e'_j + 1/(k(k−3)) Σ f'_j``
  (:func:`inverse_interior_weights`: eliminate ``Σ v_j`` with the edge rule);
* boundary: ``v = 2 v' − (e'_1 + e'_2)/2`` (:func:`inverse_crease_weights`); fixed corner
  (``boundary="corner"``) and isolated vertices: ``v = v'``;
* interior ``k = 3``: from an already recovered neighbour ``a``,
  ``v = 4 e'_{va} − f'_1 − f'_2 − a`` (:func:`edge_relation_weights`), in breadth-first layers;
  closed components whose vertices all have valence 3 are solved in least squares (minimum
  norm: Catmull–Clark is singular there when the component is bipartite, see
  :mod:`mr.reverse`).

Creases (docs/design.md §8, :func:`creased_inverse_weights`): the blended OpenSubdiv vertex
mask ``v' = a v + Σ_j r_j v_j + t Σ f'_j`` and the (semi-)sharp edge points
``e'_j = w_j (v + v_j) + u_j (f'_1 + f'_2)`` give, eliminating every ``v_j``,

    v = (v' − Σ_j (r_j/w_j) e'_j + Σ_j (r_j u_j/w_j)(f'_1 + f'_2)_j − t Σ f'_j) / (a − Σ_j r_j)

— local, like the smooth rule: the crease vertex ``v = 2 v' − (e'_a + e'_b)/2`` (the boundary
rule), the corner ``v = v'``, and every fractional blend in between. Where ``a − Σ r_j = 0``
(a smooth or dart vertex of valence 3) the vertex is recovered from a neighbour with the edge
relation ``v + a = (e' − u (f'_1 + f'_2))/w`` of the edge's own (semi-sharp) weights.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np
import scipy.sparse as sp

from .._core import parallel
from .._core.parallel import product, start
from .._core.rows import put_rows, take_rows
from .._core.sparse import csr_from_triplets, group_rows, scatter_add_rows, sort_row_range
from ..errors import TopologyError
from ..subdivision import (crease_point_weights, creased_vertex_weights, edge_point_weights,
                           face_point_weight, sharp_edge_point_weights, vertex_point_weights)

__all__ = ["inverse_interior_weights", "inverse_crease_weights", "edge_relation_weights",
           "creased_inverse_weights", "QuadRules", "exact_matrix", "null_vectors", "MAX_DENSE_VALENCE3"]

#: Largest closed all-valence-3 component solved with a dense pseudo-inverse.
MAX_DENSE_VALENCE3 = 4096


# ----------------------------------------------------------------------------- the weights
def inverse_interior_weights(k, gen):
    """Weights of the inverse interior vertex rule, ``v = a v' + b Σ e'_j + c Σ f'_j``.

    Derived from the forward rules: ``v' = s v + r Σ v_j + t Σ f'_j`` (vertex rule) and
    ``Σ e'_j = w_e (k v + Σ v_j) + 2 w_f Σ f'_j`` (edge rule, each face point on two of the
    vertex's edges) give ``a = 1/(s − k r)``, ``b = −(r/w_e) a``, ``c = −(t − 2 r w_f/w_e) a``,
    i.e. ``k/(k−3)``, ``−4/(k(k−3))``, ``1/(k(k−3))`` (docs/design.md §6).

    Parameters
    ----------
    k : (n,) int or float
        Valences.
    gen : (n,) bool
        Where the rule applies (interior, ``k ≠ 3``); the weights are 0 elsewhere.

    Returns
    -------
    a, b, c : (n,) float

    Examples
    --------
    >>> [float(w[0]) for w in inverse_interior_weights(np.array([4]), np.array([True]))]
    [4.0, -1.0, 0.25]
    """
    kf = np.where(gen, np.asarray(k, dtype=np.float64), 4.0)  # (4: any value away from 0 and 3)
    s, r, t = vertex_point_weights(kf)
    w_e, w_f = edge_point_weights(True)
    a = 1.0 / (s - kf * r)
    return (np.where(gen, a, 0.0), np.where(gen, -(r / w_e) * a, 0.0),
            np.where(gen, -(t - 2.0 * r * w_f / w_e) * a, 0.0))


def inverse_crease_weights():
    """Weights of the inverse boundary (crease) rule, ``v = c_self v' + c_edge (e'_1 + e'_2)``.

    From ``v' = s v + t (v_1 + v_2)`` and the boundary edge points ``e'_j = w (v + v_j)``:
    ``c_self = 1/(s − 2t)``, ``c_edge = −(t/w) c_self``, i.e. ``(2, −1/2)`` (docs/design.md §6).

    Returns
    -------
    c_self, c_edge : float

    Examples
    --------
    >>> inverse_crease_weights()
    (2.0, -0.5)
    """
    s, t = crease_point_weights()
    w, _ = edge_point_weights(False)
    c_self = 1.0 / (s - 2.0 * t)
    return float(c_self), float(-(t / w) * c_self)


def edge_relation_weights():
    """Weights of the interior edge relation ``v_a + v_b = r_e e' + r_f (f'_1 + f'_2)``.

    The interior edge rule ``e' = w_e (v_a + v_b) + w_f (f'_1 + f'_2)`` solved for the two ends:
    ``r_e = 1/w_e``, ``r_f = −w_f/w_e``, i.e. ``(4, −1)``; it recovers an interior valence-3
    vertex from a recovered neighbour (docs/design.md §6).

    Returns
    -------
    r_e, r_f : float

    Examples
    --------
    >>> edge_relation_weights()
    (4.0, -1.0)
    """
    w_e, w_f = edge_point_weights(True)
    return float(1.0 / w_e), float(-w_f / w_e)


def _canonical(P):
    """``P`` with its columns sorted within each row (one compiled pass, unless its flag says
    they are) and repeated columns, if any, summed: canonical CSR with truthful flags."""
    if not P.has_sorted_indices:  # (set only where every row was sorted: scipy's merge relies on it)
        P.sort_indices()
    P.sum_duplicates()  # (merges rows that repeat a column)
    return P


# ----------------------------------------------------------------------------- quad-local
class QuadRules:
    """Catmull–Clark rules and their local inverse evaluated on the rotated fine quads.

    Quad ``q = (v, e1, f, e2)`` stands for coarse corner ``corner[q]``: coarse vertex ``qv``
    of coarse face ``qf``; ``e1`` is the edge point towards the next vertex of the face
    (``nb_next``), ``e2`` towards the previous one. Every interior coarse edge
    is the ``e1`` of exactly one quad at each end (consistent orientation, checked by
    :func:`unsubdivide`), so sums over a vertex's quads are sums over its edges and faces.

    The sums are sparse products: the quads are grouped by their coarse vertex once (one
    counting sort), and each sum over a vertex's quads is a CSR matrix on that grouping (a
    matvec reads its column indices in order and writes each row once, several times faster
    than a scatter-add over the quads). The face points use the coarse faces themselves
    (``face_indices``/``face_offsets`` are a CSR structure) and the edge points the one or
    two quads whose ``e1`` they are.

    Built by :class:`~mr.reverse.Unsubdivision` (its ``rules``) from the tables
    :func:`~mr.reverse.unsubdivide` computed anyway; no coarse edge topology is needed.

    Parameters
    ----------
    coarse : Mesh
        The coarse topology.
    boundary : {"edge", "corner"}
    corners : (4, m) int
        The fine quads rotated to (v, e1, f, e2), as rows.
    vertex_of, face_point : (n_coarse,), (n_faces,) int
        Fine vertex of every coarse vertex and face.
    tables : dict
        Per-quad tables of the connectivity check (coarse vertex ``qv`` and face ``qf`` of
        every quad, next coarse vertex ``nb_next``, successor around the face point ``succ``,
        rotation around the vertex ``rot``, the edge points with their e1-quads and ends, the
        boundary quads, the quads per coarse vertex).
    n_fine : int

    Examples
    --------
    >>> import mr
    >>> us = mr.unsubdivide(mr.catmull_clark(mr.shapes.grid(2, 2)))
    >>> C = us.rules.exact(us.fine.vertices)
    >>> bool(np.allclose(us.rules.subdivide(C), us.fine.vertices))
    True
    """

    def __init__(self, coarse, boundary, corners, vertex_of, face_point, tables, n_fine):
        nV, nF = coarse.n_vertices, coarse.n_faces
        t = tables
        self.coarse = coarse
        self.n_fine, self.nV, self.nF = n_fine, nV, nF
        self.e1, self.f, self.e2 = corners[1:]
        self.qv, self.qf, self.nb_next = t["qv"], t["qf"], t["nb_next"]
        # the previous coarse vertex of each bq2 quad (the other end of its boundary e2)
        self.bq2_prev = t["boundary_e2_prev"]
        self.succ, self.rot = t["succ"], t["rot"]
        self.ept, self.x1, self.x2 = t["edge_points"], t["edge_quad_1"], t["edge_quad_2"]
        self.edge_ends = t["edge_ends"]
        # quads whose e1 (resp. e2) is a boundary edge point: one per boundary edge
        self.bq1, self.bq2 = t["boundary_e1_quads"], t["boundary_e2_quads"]
        self.vertex_of, self.face_point = vertex_of, face_point
        self.corner = t["corner"]  # coarse corner of every quad
        self.nq = nq = t["quads_per_vertex"]
        vb = np.zeros(nV, bool)
        vb[self.qv[self.bq1]] = vb[self.qv[self.bq2]] = True
        self.size = np.diff(coarse.face_offsets).astype(np.float64)
        fixed = nq == 0
        if boundary == "corner":
            fixed |= vb & (nq == 1)
        self.crease = vb & ~fixed
        self.interior = ~vb & ~fixed
        self.k = np.where(self.interior, nq, 1).astype(np.float64)  # interior valence
        self.U = self.interior & (nq == 3)
        self.gen = self.interior & (nq != 3)
        self.uq = np.flatnonzero(self.U[self.qv])  # quads at interior valence-3 vertices

    def _boundary_sum(self, W1, W2):
        """(nV, d): at each boundary vertex, the sum of ``W1`` over its quads in ``bq1`` and of
        ``W2`` over its quads in ``bq2`` (rows of W1, W2 follow bq1, bq2)."""
        return (scatter_add_rows(self.qv[self.bq1], W1, self.nV)
                + scatter_add_rows(self.qv[self.bq2], W2, self.nV))

    @cached_property
    def _by_vertex(self):
        """(perm, indptr): the quads grouped by coarse vertex, in quad order within a group."""
        g = group_rows(self.qv, self.nV, np.ones(self.qv.size))
        return g.indices, g.indptr, g.data

    def _vertex_sum(self, cols, n_cols, weights=None):
        """(nV, n_cols) CSR: row v sums the entries ``cols[q]`` over the quads q of v (times
        ``weights[v]``, (nV,), if given)."""
        perm, indptr, ones = self._by_vertex
        data = ones if weights is None else np.repeat(weights, np.diff(indptr))
        return sp.csr_array((data, cols.take(perm), indptr), shape=(self.nV, n_cols))

    @cached_property
    def _exact_sums(self):
        """The exact reverse's weights of ``X_v`` (nV, 1), and its Σ e' and Σ f' over each
        vertex's quads with their weights in the rows (interior vertices; zero elsewhere)."""
        a, be, bf = inverse_interior_weights(self.k, self.gen)
        return a[:, None], self._vertex_sum(self.e1, self.n_fine, be), self._vertex_sum(self.f, self.n_fine, bf)

    @cached_property
    def _subdivide_ops(self):
        c = self.coarse
        # face points: mean of the face's corners
        face_mean = sp.csr_array((np.repeat(face_point_weight(self.size), np.diff(c.face_offsets)), c.face_indices,
                                  c.face_offsets), shape=(self.nF, self.nV))
        # edge points (one row each, in ept order): interior (a + b + f₁ + f₂)/4, boundary
        # the midpoint (a + b)/2; a, b from the edge point's first e1-quad, f₁, f₂ its two
        x1, x2 = self.x1, self.x2
        nE = x1.size
        inner = x1 != x2
        two = np.arange(0, 2 * nE + 1, 2)
        w_end, w_face = edge_point_weights(inner)
        edge_v = sp.csr_array((np.repeat(w_end, 2), np.stack(self.edge_ends, 1).reshape(-1), two),
                              shape=(nE, self.nV))
        edge_f = sp.csr_array((np.repeat(w_face, 2),
                               np.stack([self.qf[x1], self.qf[x2]], 1).reshape(-1), two), shape=(nE, self.nF))
        # vertex points: the ring and face-point weights times Σ neighbours and Σ face points
        # over the vertex's quads
        weights = tuple(w[:, None] for w in self._vertex_weights)
        _, wr, wf, _ = self._vertex_weights
        ring_v = self._vertex_sum(self.nb_next, self.nV, wr)
        ring_f = self._vertex_sum(self.qf, self.nF, wf)
        return face_mean, edge_v, edge_f, ring_v, ring_f, weights

    @cached_property
    def _vertex_weights(self):
        """(ws, wr, wf, wc), each (nV,): the vertex rule's self, ring, face-point and crease
        neighbour weights (interior: the smooth rule, crease: self and its two boundary
        neighbours, fixed: 1), zero where a rule does not apply, so one expression covers all
        vertices."""
        w_self, w_ring, w_fp = vertex_point_weights(self.k)
        c_self, c_nb = crease_point_weights()
        ws = np.where(self.interior, w_self, np.where(self.crease, c_self, 1.0))
        wr = np.where(self.interior, w_ring, 0.0)
        wf = np.where(self.interior, w_fp, 0.0)
        wc = np.where(self.crease, c_nb, 0.0)
        return ws, wr, wf, wc

    def matrix(self) -> sp.csr_array:
        """(n_fine, nV) ``P̃`` in fine vertex order, written from the quad tables (the rules
        of :meth:`subdivide` as one matrix; equal to the permuted Catmull–Clark matrix to
        rounding), without the coarse edge topology or a manifold check: unsubdivide proved both.

        Every fine row's distinct columns are known from the quads, so the CSR arrays are
        written directly, with the repeated terms summed analytically (no triplets, no
        duplicate summing): a face point reads its face's ``n`` corners; an interior edge
        point its two ends (end weight plus one face-point share from each face) and the
        other ``n₁ − 2 + n₂ − 2`` corners of its two faces, a boundary one its two ends; an
        interior vertex point itself (self weight plus a share of each face point), each ring
        neighbour (ring weight plus the shares of the two faces on that edge) and the
        ``n − 3`` corners of each face not next to it (``2k + 1`` columns at valence ``k``
        among quads); a crease vertex itself and its two boundary neighbours; a fixed one
        itself. Where every coarse face is a quad (every level above the base) the rows are
        fixed-width tables per quad, edge and face, written a few thousand rows at a time and
        compacted; other meshes place every entry by its offset in its row. One compiled per-row sort orders the columns,
        and merges the ones a small closed mesh can repeat (a far corner of one face that is
        a ring neighbour or a far corner of another face, e.g. two quads glued along their
        boundary).

        Returns
        -------
        (n_fine, nV) csr_array
            Canonical: sorted indices (``has_sorted_indices`` is True), no duplicates, no
            explicit zeros; int32 indices and indptr where they fit.

        Examples
        --------
        >>> import mr
        >>> us = mr.unsubdivide(mr.catmull_clark(mr.shapes.grid(2, 2)))
        >>> C = np.random.default_rng(0).normal(size=(9, 3))
        >>> bool(np.allclose(us.rules.matrix() @ C, us.rules.subdivide(C), atol=1e-14))
        True
        >>> np.diff(us.rules.matrix().indptr)[us.vertex_of].tolist()  # boundary 3, interior 2k + 1
        [3, 3, 3, 3, 9, 3, 3, 3, 3]
        """
        sizes = np.diff(self.coarse.face_offsets)
        if sizes.size and (sizes == 4).all() and self.nq.min(initial=1) > 0:
            return self._matrix_quads()
        return self._matrix_general()

    def _matrix_general(self):
        """:meth:`matrix` for any coarse faces (and isolated vertices): every entry placed at
        its offset in its fine row."""
        nV, n = self.nV, self.n_fine
        qv, qf, nb, succ = self.qv, self.qf, self.nb_next, self.succ
        fo = self.coarse.face_offsets
        sizes = np.diff(fo)
        kmin, kmax = (int(sizes.min()), int(sizes.max())) if sizes.size else (4, 4)
        uniform = kmin == kmax  # (all quads, or all of one size: no per-quad size masks)
        fw = face_point_weight(self.size)
        ws, wr, wf, wc = self._vertex_weights
        x1, x2 = self.x1, self.x2
        inner = x1 != x2
        w_end, w_face = edge_point_weights(inner)
        nq = self.nq
        qsize = None if uniform else sizes[qf]  # size of every quad's coarse face
        # row lengths, in fine order
        cnt = np.empty(n, np.int64)
        cnt[self.face_point] = sizes
        n1 = sizes[qf[x1]]
        cnt[self.ept] = np.where(inner, n1 + sizes[qf[x2]] - 2, 2)
        far = (kmin - 2) * nq if uniform else np.bincount(qv, weights=qsize - 2, minlength=nV).astype(np.int64)
        cnt[self.vertex_of] = np.where(self.interior, 1 + far, np.where(self.crease, 3, 1))
        nnz = int(cnt.sum())
        idx = np.int32 if max(nnz, nV) < 2**31 else np.int64
        indptr = np.empty(n + 1, idx)
        indptr[0] = 0
        np.cumsum(cnt, out=indptr[1:])
        del cnt
        indices = np.empty(nnz, idx)
        data = np.empty(nnz)

        def walk(first, start, val, lo, hi):
            """Write, for every item, the corners ``lo .. n − hi`` steps after quad ``first``
            around its face (``n`` its size) at ``start + 0, 1, ...`` with value ``val``."""
            cur = first
            for _ in range(lo):
                cur = succ[cur]
            for j in range(lo, kmax - hi + 1):  # (one round per corner: as many as the largest face)
                if not uniform:
                    keep = qsize[first] - hi >= j
                    if not keep.all():
                        first, cur, start, val = first[keep], cur[keep], start[keep], val[keep]
                indices[start + (j - lo)] = qv[cur]
                data[start + (j - lo)] = val
                if j < kmax - hi:
                    cur = succ[cur]

        # face points: the face's corners (each quad is one, at its place in the face)
        at = indptr[self.f] + (self.corner - fo[qf])
        indices[at] = qv
        data[at] = fw[qf]
        # edge points: the two ends, then the far corners of the first and of the second face
        at = indptr[self.ept]
        w_ab = w_end + w_face * (fw[qf[x1]] + fw[qf[x2]])
        for j, end in enumerate(self.edge_ends):
            indices[at + j] = end
            data[at + j] = w_ab
        ii = np.flatnonzero(inner)
        first = np.concatenate([x1[ii], x2[ii]])
        walk(first, np.concatenate([at[ii] + 2, at[ii] + n1[ii]]), np.tile(w_face[ii], 2) * fw[qf[first]], 2, 1)
        # vertex points: itself (self weight and its share of every face point)
        at = indptr[self.vertex_of]
        share = nq * fw[0] if uniform else np.bincount(qv, weights=fw[qf], minlength=nV)
        indices[at] = np.arange(nV)
        data[at] = ws + wf * share
        # crease vertices: their two boundary neighbours
        for j, (bq, other) in enumerate(((self.bq1, nb[self.bq1]), (self.bq2, self.bq2_prev)), 1):
            c = qv[bq]
            sel = self.crease[c]
            c, other = c[sel], other[sel]
            indices[at[c] + j] = other
            data[at[c] + j] = wc[c]
        # interior vertices, per quad q (grouped by vertex): the ring neighbour at the end of
        # q's e1 (the ring weight and a share of the face points on both sides of that edge),
        # then the n − 3 corners of q's face not next to the vertex
        perm, vptr, _ = self._by_vertex
        step = (kmin - 2) if uniform else qsize[perm] - 2
        if uniform:
            slot = step * (np.arange(perm.size) - np.repeat(vptr[:-1], nq))
        else:
            before = np.cumsum(step) - step  # slots of the vertex's earlier quads, and before
            slot = before - before[vptr[qv[perm]]]
        keep = self.interior[qv[perm]]
        q = perm[keep]
        v = qv[q]
        start = at[v] + 1 + slot[keep]
        del slot, keep
        indices[start] = nb[q]
        data[start] = wr[v] + wf[v] * (fw[qf[q]] + fw[qf[self.rot[succ[q]]]])
        walk(q, start + 1, wf[v] * fw[qf[q]], 2, 2)
        del q, v, start
        P = sp.csr_array((data, indices, indptr), shape=(n, nV))
        return _canonical(P)

    def _matrix_quads(self, chunk=1 << 15):
        """:meth:`matrix` where every coarse face is a quad and every coarse vertex has one.

        The V, E and F rows are written block by block as fixed-width tables (three slots
        per quad of a vertex, six per edge, four per face), a few thousand rows at a time
        straight into the CSR arrays (compacted by boolean masks where a row is shorter than
        its table): the only large arrays touched are the result's, which matters as much as
        the arithmetic where fresh pages are expensive to fault in. The V rows and the E and
        F rows are written, and their columns sorted, on two threads where the matrix is
        large (disjoint parts of the arrays; the same arrays as one thread writes).
        """
        nV, nE, n, m = self.nV, self.ept.size, self.n_fine, self.qv.size
        ws, wr, wf, wc = self._vertex_weights
        fw = face_point_weight(4)
        interior, crease, nq = self.interior, self.crease, self.nq
        qv, nb = self.qv, self.nb_next
        x1, x2 = self.x1, self.x2
        inner = x1 != x2
        # row lengths: vertex rows 2k + 1 (interior), 3 (crease), 1 (fixed); edge rows 6 or 2
        vcnt = np.where(interior, 1 + 2 * nq, np.where(crease, 3, 1))
        n_in = int(np.count_nonzero(inner))
        nnz = int(vcnt.sum(dtype=np.int64)) + 6 * n_in + 2 * (nE - n_in) + 4 * self.nF
        idx = np.int32 if max(nnz, n) < 2**31 else np.int64
        fi = self.coarse.face_indices.astype(idx, copy=False)
        corner = self.corner
        if corner[-1:].tolist() == [m - 1] and np.array_equal(corner, np.arange(m)):
            corner = None  # (quads in coarse corner order, as mr's CatmullClark writes them)

        def far(q, steps=(2, 3)):
            """The corners ``steps`` after quad q's on its face: the opposite one (diagonal) and
            the previous one, the two away from q's e1."""
            c = q if corner is None else corner.take(q)
            base = c - (c & 3)
            return [fi.take(base + ((c + j) & 3)) for j in steps]

        # the rows in block order (V, E, F)
        indptr = np.empty(n + 1, idx)
        indptr[0] = 0
        cnt = indptr[1:]
        cnt[:nV] = vcnt
        cnt[nV:nV + nE] = np.where(inner, 6, 2)
        cnt[nV + nE:] = 4
        np.cumsum(cnt, out=cnt)
        indices = np.empty(nnz, idx)
        data = np.empty(nnz)

        def writer(at):
            def put(cols, vals, full):
                """Append the table's rows at ``at[0]`` (``-1`` marks an empty slot unless ``full``)."""
                cols, vals = cols.reshape(-1), vals.reshape(-1)
                if not full:
                    keep = cols >= 0
                    cols, vals = cols[keep], vals[keep]
                indices[at[0]:at[0] + cols.size] = cols
                data[at[0]:at[0] + cols.size] = vals
                at[0] += cols.size
            return put

        def vertex_rows():
            # three slots per quad of the vertex (quads grouped by vertex): on its first quad
            # [self, ring, diagonal] (interior) or [self, crease neighbours] (crease) or
            # [self] (fixed), on the others [ring, diagonal] (interior) or nothing (-1)
            put = writer([0])
            perm, vptr, _ = self._by_vertex
            first = np.zeros(m, bool)
            first[vptr[:-1]] = True
            w_self = ws + wf * (nq * fw)  # self weight and its share of every face point
            w_ring = np.where(interior, wr + wf * (2 * fw), wc)  # a share of both faces on the edge
            w_diag = np.where(interior, wf * fw, wc)
            c1 = np.zeros(nV, idx)
            c1[qv[self.bq1]] = nb[self.bq1]
            c2 = np.zeros(nV, idx)
            c2[qv[self.bq2]] = self.bq2_prev
            closed = bool(interior.all())
            for i in range(0, m, chunk):
                q = perm[i:i + chunk]
                v = qv.take(q)
                fst = first[i:i + chunk]
                cols = np.empty((q.size, 3), idx)
                vals = np.empty((q.size, 3))
                cols[:, 0] = np.where(fst, v, -1)
                cols[:, 1] = nb.take(q)
                cols[:, 2] = far(q, (2,))[0]
                vals[:, 0] = w_self.take(v)
                vals[:, 1] = w_ring.take(v)
                vals[:, 2] = w_diag.take(v)
                if not closed:
                    cols[~interior.take(v), 1:] = -1
                    cr = np.flatnonzero(fst & crease.take(v))
                    cols[cr, 1] = c1.take(v[cr])
                    cols[cr, 2] = c2.take(v[cr])
                put(cols, vals, False)
            sort_row_range(indptr, indices, data, 0, nV)

        def edge_and_face_rows():
            # edge rows: [a, b, the far corners of the first face, of the second] (interior),
            # [a, b] (boundary)
            put = writer([int(indptr[nV])])
            a, b = self.edge_ends
            w_end, w_face = edge_point_weights(inner)
            w_ab = w_end + w_face * (2 * fw)
            w_far = w_face * fw
            for i in range(0, nE, chunk):
                s = slice(i, i + chunk)
                cols = np.empty((x1[s].size, 6), idx)
                vals = np.empty((x1[s].size, 6))
                cols[:, 0], cols[:, 1] = a[s], b[s]
                cols[:, 2], cols[:, 3] = far(x1[s])
                cols[:, 4], cols[:, 5] = far(x2[s])
                vals[:, :2] = w_ab[s, None]
                vals[:, 2:] = w_far[s, None]
                full = bool(inner[s].all())
                if not full:
                    cols[~inner[s], 2:] = -1
                put(cols, vals, full)
            # face rows: the faces themselves
            start_f = int(indptr[nV + nE])
            indices[start_f:] = fi
            data[start_f:] = fw
            sort_row_range(indptr, indices, data, nV, n)

        # (the E and F rows on another thread where there are many: a few ms of handoff)
        job = start(edge_and_face_rows) if nnz >= parallel.PARALLEL_NNZ else None
        try:
            vertex_rows()
        except BaseException:
            if job is not None:
                job.abandon()  # (nothing writes into the arrays after the error)
            raise
        if job is None:
            edge_and_face_rows()
        else:
            job.result()
        P = sp.csr_array((data, indices, indptr), shape=(n, nV))
        P.has_sorted_indices = True
        return self._to_fine_order(P)

    def _to_fine_order(self, P):
        """P with its rows (V, E, F blocks) moved to the fine vertex order, canonical."""
        if self._fine_blocks is None:
            order = np.empty(self.n_fine, np.int64)
            order[np.concatenate([self.vertex_of, self.ept, self.face_point])] = np.arange(self.n_fine)
            sorted_rows = P.has_sorted_indices
            P = P[order]
            P.has_sorted_indices = sorted_rows  # (moving rows keeps each row's order)
        return _canonical(P)

    def subdivide(self, C: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """(n_fine, d) ``P̃ C`` (face, edge and vertex rules of :mod:`mr.subdivision`), into
        ``out`` (a C-contiguous (n_fine, d) float64 array) if given.

        Examples
        --------
        >>> import mr
        >>> us = mr.unsubdivide(mr.catmull_clark(mr.shapes.grid(2, 2)))
        >>> F = us.rules.subdivide(us.rules.exact(us.fine.vertices))
        >>> F.shape, bool(np.allclose(F, us.fine.vertices))
        ((25, 3), True)
        >>> bool(np.allclose(us.rules.subdivide(np.ones((9, 1))), 1.0))  # affine rules
        True
        """
        face_mean, edge_v, edge_f, ring_v, ring_f, (ws, wr, wf, wc) = self._subdivide_ops
        d = C.shape[1]
        if out is None:
            out = np.empty((self.n_fine, d))
        elif out.shape != (self.n_fine, d) or out.dtype != np.float64 or not out.flags.c_contiguous:
            raise ValueError(f"out must be a C-contiguous ({self.n_fine}, {d}) float64 array")
        # each block of points is computed in its rows of out where they are consecutive (a
        # mesh mr's CatmullClark wrote: V, E, F in order), else scattered there
        blocks = self._fine_blocks
        FP = product(face_mean, C, out=out[blocks[2]] if blocks else None)
        if not blocks:
            put_rows(out, self.face_point, FP)
        # the products add into their rows of out (no temporaries: on a million fine
        # vertices they were 29 MB of fresh memory a level, which a first call faults in)
        E = product(edge_v, C, out=out[blocks[1]] if blocks else None)
        product(edge_f, FP, out=E, add=True)
        if not blocks:
            put_rows(out, self.ept, E)
        del E
        # Σ v_j and Σ f_j over the vertex's quads (interior vertices; zero weight elsewhere;
        # the weights are in the rows of ring_v and ring_f), added in place in the order of
        # ws C + wr R + wf F + wc crease
        V = np.multiply(ws, C, out=out[blocks[0]] if blocks else None)
        product(ring_v, C, out=V, add=True)
        product(ring_f, FP, out=V, add=True)
        if self.bq1.size or self.bq2.size:  # the two boundary neighbours (none on a closed mesh)
            crease = self._boundary_sum(take_rows(C, self.nb_next[self.bq1]), take_rows(C, self.bq2_prev))
            crease *= wc
            V += crease
        if not blocks:
            put_rows(out, self.vertex_of, V)
        return out

    @cached_property
    def _fine_blocks(self):
        """The slices of the fine vertices that are the vertex, edge and face points when they
        come in that order (a mesh mr's CatmullClark wrote), else None. The three sets
        partition the fine vertices, each ascending, so their last ids decide it."""
        nV, nE = self.nV, self.ept.size
        if (self.vertex_of[-1:] == nV - 1).all() and (self.ept[-1:] == nV + nE - 1).all():
            return slice(0, nV), slice(nV, nV + nE), slice(nV + nE, self.n_fine)
        return None

    def exact(self, X: np.ndarray):
        """(nV, d) exact reverse of fine positions ``X`` (docs/design.md §6), or None where a closed
        all-valence-3 component needs the global minimum-norm solve.

        Examples
        --------
        >>> import mr
        >>> us = mr.unsubdivide(mr.catmull_clark(mr.shapes.grid(2, 2)))
        >>> us.rules.exact(us.fine.vertices).shape
        (9, 3)
        >>> cube = mr.unsubdivide(mr.catmull_clark(mr.shapes.cube()))
        >>> cube.rules.exact(cube.fine.vertices) is None  # all valence 3: needs the global solve
        True
        """
        a, sum_e1, sum_f = self._exact_sums
        Xv = take_rows(X, self.vertex_of)
        # (a Xv + be Σe') + bf Σf', the products added in place (no temporaries); then the
        # rows with other rules
        C = Xv * a
        product(sum_e1, X, out=C, add=True)
        product(sum_f, X, out=C, add=True)
        other = np.flatnonzero(~self.gen)
        if other.size:
            c_self, c_edge = inverse_crease_weights()
            sb = take_rows(self._boundary_sum(take_rows(X, self.e1[self.bq1]), take_rows(X, self.e2[self.bq2])), other)
            xo = take_rows(Xv, other)
            put_rows(C, other, np.where(self.crease[other, None], c_self * xo + c_edge * sb, xo))
        if self.uq.size == 0:
            return C
        # interior valence 3: v = mean over recovered neighbours a of 4 e'_va − f'_1 − f'_2 − a,
        # in breadth-first layers (as exact_reverse_matrix; one round per layer, as many as
        # the valence-3 clusters are deep)
        uq = self.uq
        e1u = self.e1[uq]
        other = self.rot[self.succ[uq]]  # the edge point's e1-quad on its other face
        r_e, r_f = edge_relation_weights()
        R = r_e * X[e1u] + r_f * (X[self.f[uq]] + X[self.f[other]])
        qv, nb = self.qv[uq], self.nb_next[uq]
        C[self.U] = 0.0
        for sel in self._layers:
            num = scatter_add_rows(qv[sel], R[sel] - C[nb[sel]], self.nV)
            cnt = np.bincount(qv[sel], minlength=self.nV)
            new = cnt > 0
            C[new] = num[new] / cnt[new, None]
        return C if self._layers_complete else None

    @cached_property
    def _layer_data(self):
        """Breadth-first layers of the interior valence-3 vertices (topology only): for each
        layer, the mask over ``uq`` of the quads that recover it from the previous layers, the
        bound on the rows' 1-norms, and whether every valence-3 vertex was reached."""
        # ‖row‖₁ of the reverse: |a| + k (|b| + |c|) = (k + 5)/|k − 3| interior, 3 crease, 1 fixed
        a, b, c = inverse_interior_weights(self.k, self.gen)
        c_self, c_edge = inverse_crease_weights()
        r_e, r_f = edge_relation_weights()
        rn = np.where(self.gen, np.abs(a) + self.k * (np.abs(b) + np.abs(c)),
                      np.where(self.crease, abs(c_self) + 2 * abs(c_edge), 1.0))
        layers = []
        known = ~self.U
        qv, nb = self.qv[self.uq], self.nb_next[self.uq]
        while self.uq.size:
            sel = ~known[qv] & known[nb]
            if not sel.any():
                break
            cnt = np.bincount(qv[sel], minlength=self.nV)
            new = cnt > 0
            rsum = np.bincount(qv[sel], weights=abs(r_e) + 2 * abs(r_f) + rn[nb[sel]], minlength=self.nV)
            rn[new] = rsum[new] / cnt[new]  # mean of ‖4e' − f'₁ − f'₂ − a‖₁ ≤ 6 + ‖row a‖₁
            known |= new
            layers.append(sel)
        return layers, rn, bool(known.all())

    @property
    def _layers(self):
        return self._layer_data[0]

    @property
    def _layers_complete(self) -> bool:
        return self._layer_data[2]

    @property
    def amplification(self):
        """‖A‖∞ bound of the exact reverse from the quads, or None where a closed all-valence-3
        component needs the matrix rows."""
        layers, rn, complete = self._layer_data
        return float(rn.max(initial=1.0)) if complete else None


def creased_inverse_weights(m, boundary: str = "edge"):
    """The local inverse of the creased vertex rule, per coarse vertex and per edge end.

    ``v = d_self v' + Σ_j d_edge,j e'_j + Σ_j d_ef,j (f'_1 + f'_2)_j + d_face Σ f'_j`` (module
    docstring), from the forward weights of :func:`mr.subdivision.creased_vertex_weights` and
    :func:`mr.subdivision.sharp_edge_point_weights`.

    Parameters
    ----------
    m : Mesh
        The coarse mesh with its sharpness.
    boundary : {"edge", "corner"}

    Returns
    -------
    denom : (n,) float
        ``a − Σ_j r_j``; 0 (to rounding) where the vertex needs a neighbour (valence-3 smooth).
    d_self, d_face : (n,) float
    d_edge, d_ef : (E, 2) float
        At end 0 and end 1 of every edge.

    Examples
    --------
    >>> import mr
    >>> d = creased_inverse_weights(mr.shapes.cube().with_sharpness(edge_sharpness=np.full(12, 10.)))
    >>> d[1].tolist() == [1.0] * 8, float(abs(d[3]).max())
    (True, 0.0)
    """
    from ..creases import vertex_rules

    rules = vertex_rules(m, boundary)
    ws, wr, wf, wcp, wcc = creased_vertex_weights(m.valence, rules)
    edges = m.edges
    interior = m.edge_face_count == 2
    w_end, w_face = sharp_edge_point_weights(m.edge_sharpness, interior)
    r = np.stack([wr[edges[:, c]] + wcp[edges[:, c]] * rules.sharp_parent + wcc[edges[:, c]] * rules.sharp_child
                  for c in (0, 1)], 1)  # (E, 2): weight of the far end in the vertex rule
    rsum = np.bincount(edges.reshape(-1), weights=r.reshape(-1), minlength=m.n_vertices)
    denom = ws - rsum
    ok = np.abs(denom) > 1e-9
    inv = np.divide(1.0, denom, out=np.zeros_like(denom), where=ok)
    de = -(r / w_end[:, None]) * inv[edges]
    def_ = (r * (w_face / w_end)[:, None]) * inv[edges]
    return denom, inv, -wf * inv, de, def_


# ----------------------------------------------------------------------------- as a matrix
def _exact_matrix_creased(m, boundary, cc_to_fine):
    n, E = m.n_vertices, m.n_edges
    nf = cc_to_fine.size
    off_e, off_f = n, n + E
    denom, d_self, d_face, d_edge, d_ef = creased_inverse_weights(m, boundary)
    U = np.abs(denom) <= 1e-9
    edges = m.edges
    ef = m.edge_faces
    eid = np.arange(E, dtype=np.int64)
    inner = ef[:, 1] >= 0
    ie = eid[inner]
    rows = [np.arange(n), edges[:, 0], edges[:, 1], m.face_indices]
    cols = [np.arange(n), off_e + eid, off_e + eid, off_f + m.corner_face]
    vals = [d_self, d_edge[:, 0], d_edge[:, 1], d_face[m.face_indices]]
    for c in (0, 1):
        for side in (0, 1):
            rows.append(edges[ie, c])
            cols.append(off_f + ef[ie, side])
            vals.append(d_ef[ie, c])
    return _assemble_exact(m, rows, cols, vals, U, cc_to_fine)


def exact_matrix(coarse, boundary: str, cc_to_fine) -> sp.csr_array:
    """The inverse rules as one sparse matrix ``A`` (docs/design.md §6), ``C = A @ F``.

    Rows per coarse vertex (module docstring); interior valence-3 vertices recovered in
    breadth-first layers from their recovered neighbours (rows composed sparsely), closed
    all-valence-3 components by the minimum-norm least-squares solution of their edge
    relations ``v_i + v_j = 4 e'_ij − f'_1 − f'_2``.

    Parameters
    ----------
    coarse : Mesh
        The coarse topology.
    boundary : {"edge", "corner"}
    cc_to_fine : (n_fine,) int
        Fine index of every vertex in the order of ``CatmullClark(coarse)``.

    Returns
    -------
    (n_coarse, n_fine) csr_array
        Columns in the fine mesh's vertex order; ``A P̃ = I`` except on the null space of
        :func:`null_vectors`.

    Raises
    ------
    TopologyError
        If a closed all-valence-3 component has more than ``MAX_DENSE_VALENCE3`` vertices.

    Examples
    --------
    >>> import mr
    >>> us = mr.unsubdivide(mr.catmull_clark(mr.shapes.grid(2, 2)))
    >>> A = exact_matrix(us.coarse, "edge", us.cc_to_fine)
    >>> bool(np.allclose(A @ us.fine.vertices, mr.shapes.grid(2, 2).vertices))
    True
    """
    m = coarse
    if m.has_creases:
        return _exact_matrix_creased(m, boundary, cc_to_fine)
    n, E = m.n_vertices, m.n_edges
    nf = cc_to_fine.size
    off_e, off_f = n, n + E
    k = m.valence.astype(np.int64)
    bnd = m.is_boundary_vertex
    nfv = m.vertex_face_count
    iso = nfv == 0
    fixed = iso.copy()
    if boundary == "corner":
        fixed |= bnd & (nfv == 1)
    crease = bnd & ~fixed
    interior = ~bnd & ~iso
    gen = interior & (k != 3)
    U = interior & (k == 3)
    edges = m.edges
    ea, eb = edges[:, 0], edges[:, 1]
    eid = np.arange(E, dtype=np.int64)
    wv, we, wf = inverse_interior_weights(k, gen)
    c_self, c_edge = inverse_crease_weights()
    be = m.boundary_edges
    a_c = m.face_indices
    rows = [np.flatnonzero(fixed), np.flatnonzero(crease), np.flatnonzero(gen), ea, eb, a_c, edges[be, 0], edges[be, 1]]
    cols = [rows[0], rows[1], rows[2], off_e + eid, off_e + eid, off_f + m.corner_face, off_e + be, off_e + be]
    vals = [np.ones(rows[0].size), np.full(rows[1].size, c_self), wv[rows[2]], we[ea], we[eb], wf[a_c],
            np.where(crease[edges[be, 0]], c_edge, 0.0), np.where(crease[edges[be, 1]], c_edge, 0.0)]
    return _assemble_exact(m, rows, cols, vals, U, cc_to_fine)


def _assemble_exact(m, rows, cols, vals, U, cc_to_fine):
    """The common tail of the exact-reverse builders: triplets (columns in CC order) to CSR,
    the interior valence-3 rows added, the columns moved to the fine mesh's vertex order."""
    n, E, nf = m.n_vertices, m.n_edges, cc_to_fine.size
    A = csr_from_triplets(rows, cols, vals, (n, nf))
    if np.any(U):
        A = _valence3_rows(m, A, U, n, n + E, nf)
    A = sp.csr_array((A.data, cc_to_fine[A.indices], A.indptr), shape=(n, nf))
    A.sort_indices()
    return A


def _edge_relation(m, e, off_e, off_f):
    """Columns/weights of ``4 e' − f'_1 − f'_2`` (= v_a + v_b) for interior edges e (with a
    creased mesh: ``(e' − u (f'_1 + f'_2))/w`` with the edge's own weights)."""
    ef = m.edge_faces[e]
    cols = np.stack([off_e + e, off_f + ef[:, 0], off_f + ef[:, 1]], 1)
    if m.has_creases:
        w_end, w_face = sharp_edge_point_weights(m.edge_sharpness[e], np.ones(e.size, bool))
        r_e, r_f = 1.0 / w_end, -w_face / w_end
        return cols, np.stack([r_e, r_f, r_f], 1)
    r_e, r_f = edge_relation_weights()
    w = np.broadcast_to(np.array([r_e, r_f, r_f]), cols.shape)
    return cols, w


def _valence3_rows(m, A, U, off_e, off_f, nf):
    """Add the rows of interior valence-3 vertices (layers from anchors, then closed sets)."""
    n = m.n_vertices
    edges = m.edges
    ea, eb = edges[:, 0], edges[:, 1]
    adj = m.adjacency.astype(np.int64)
    layer = np.where(U, -1, 0)
    frontier = ~U
    lvl = 0
    # A layer's rows are its edge relations minus the average of its neighbours' rows in the
    # layer before (A_L = A_L + T_L - N_L A_{L-1}): each round works on those two row blocks
    # only, not on the whole matrix (which made a honeycomb's 69 layers take 2.7 s of 3.4)
    prev_ids, prev = None, None  # the previous layer's vertices (sorted) and rows
    placed_ids, placed = [], []
    while True:  # one round per breadth-first layer inside valence-3 clusters (their depth)
        lvl += 1
        reach = (adj @ frontier.astype(np.int64)) > 0
        new = U & (layer < 0) & reach
        if not np.any(new):
            break
        layer[new] = lvl
        # edges from a new vertex to the previous layer
        fwd = (layer[ea] == lvl) & (layer[eb] == lvl - 1)
        bwd = (layer[eb] == lvl) & (layer[ea] == lvl - 1)
        e = np.concatenate([np.flatnonzero(fwd), np.flatnonzero(bwd)])
        dst = np.concatenate([ea[fwd], eb[bwd]])
        src = np.concatenate([eb[fwd], ea[bwd]])
        w = 1.0 / np.bincount(dst, minlength=n)[dst]
        cols, cw = _edge_relation(m, e, off_e, off_f)
        ids = np.flatnonzero(new)
        if prev is None:  # (the layer before the first: rows of A itself)
            prev_ids = np.unique(src)
            prev = A[prev_ids]
        d, s_ = np.searchsorted(ids, dst), np.searchsorted(prev_ids, src)
        T = csr_from_triplets(np.repeat(d, 3), cols.reshape(-1), (cw * w[:, None]).reshape(-1), (ids.size, nf))
        N = sp.csr_array((w, (d, s_)), shape=(ids.size, prev_ids.size))
        rows = (A[ids] + T - N @ prev).tocsr()
        placed_ids.append(ids)
        placed.append(rows)
        prev_ids, prev = ids, rows
        frontier = new
    if placed:  # the layers' rows (each holds its row of A too) in place of A's
        ids = np.concatenate(placed_ids)
        new_rows = sp.vstack(placed, format="coo")
        old = A.tocoo()
        keep = ~np.isin(old.row, ids)
        A = sp.csr_array((np.concatenate([old.data[keep], new_rows.data]),
                          (np.concatenate([old.row[keep], ids[new_rows.row]]), np.concatenate([old.col[keep], new_rows.col]))),
                         shape=(n, nf))
    rest = np.flatnonzero(U & (layer < 0))
    if rest.size:
        A = (A + _closed_valence3_rows(m, rest, off_e, off_f, nf)).tocsr()
    return A


def _closed_valence3_components(m, rest):
    """Group the vertices of closed all-valence-3 components by component (batched by size).

    Returns a list of (verts (nc, b), edges (nc, Ec)) index arrays, one per distinct size b.
    """
    comp = m.components
    cr = comp[rest]
    order = np.argsort(cr, kind="stable")
    rv = rest[order]
    uc, start, cnt = np.unique(cr[order], return_index=True, return_counts=True)
    if cnt.max() > MAX_DENSE_VALENCE3:
        c = int(np.argmax(cnt))
        raise TopologyError(
            f"the coarse component of vertex {int(rv[start[c]])} has {int(cnt[c])} vertices, all of "
            f"interior valence 3: the exact reverse is not local there (and Catmull–Clark may be "
            f"singular); use method='least-squares'"
        )
    edges = m.edges
    in_rest = np.zeros(m.n_vertices, bool)
    in_rest[rest] = True
    er = np.flatnonzero(in_rest[edges[:, 0]])
    ecomp = comp[edges[er, 0]]
    eorder = np.argsort(ecomp, kind="stable")
    er = er[eorder]
    euc, estart, ecnt = np.unique(ecomp[eorder], return_index=True, return_counts=True)
    groups = []
    for b in np.unique(cnt).tolist():  # one batch per distinct component size
        sel = np.flatnonzero(cnt == b)
        verts = rv[start[sel][:, None] + np.arange(b)[None, :]]
        ne = ecnt[sel]
        eb = int(ne[0])
        if np.any(ne != eb):  # cannot happen for cubic graphs (E = 3b/2); keep batches uniform
            raise TopologyError("internal: valence-3 components of equal size with different edge counts")
        eds = er[estart[sel][:, None] + np.arange(eb)[None, :]]
        groups.append((verts, eds))
    return groups


def _local_incidence(m, verts, eds):
    """Dense unsigned incidence (nc, Ec, b) of each component's edges in local indices."""
    nc, b = verts.shape
    eb = eds.shape[1]
    loc = np.empty(m.n_vertices, np.int64)
    loc[verts.reshape(-1)] = np.tile(np.arange(b), nc)
    M = np.zeros((nc, eb, b))
    ci = np.repeat(np.arange(nc), eb)
    ei = np.tile(np.arange(eb), nc)
    ends = m.edges[eds.reshape(-1)]
    M[ci, ei, loc[ends[:, 0]]] = 1.0
    M[ci, ei, loc[ends[:, 1]]] = 1.0
    return M


def _closed_valence3_rows(m, rest, off_e, off_f, nf):
    n = m.n_vertices
    parts_r, parts_c, parts_v = [], [], []
    for verts, eds in _closed_valence3_components(m, rest):
        M = _local_incidence(m, verts, eds)
        P = np.linalg.pinv(M, rcond=1e-10)  # (nc, b, Ec): minimum-norm solution of M v = r
        nc, b = verts.shape
        eb = eds.shape[1]
        cols, cw = _edge_relation(m, eds.reshape(-1), off_e, off_f)  # (nc*Ec, 3)
        cols = cols.reshape(nc, 1, eb, 3)
        cw = cw.reshape(nc, 1, eb, 3)
        val = P[:, :, :, None] * cw
        parts_r.append(np.broadcast_to(verts[:, :, None, None], val.shape).reshape(-1))
        parts_c.append(np.broadcast_to(cols, val.shape).reshape(-1))
        parts_v.append(val.reshape(-1))
    return csr_from_triplets(parts_r, parts_c, parts_v, (n, nf))


def null_vectors(m):
    """Null vectors of P̃: one per closed, bipartite, all-valence-3 component.

    Catmull–Clark is not injective there: adding ``t·s`` (``s = ±1`` alternating over the
    2-colouring) to the coarse vertices changes no fine point (:mod:`mr.reverse`).

    Parameters
    ----------
    m : Mesh
        The coarse mesh.

    Returns
    -------
    list of (verts (k, b) int, vecs (k, b) float)
        One entry per batch of equal-size components: the components' vertices and their unit
        null vectors ``s/‖s‖``.

    Examples
    --------
    >>> import mr
    >>> [(v.shape, np.round(np.abs(s) * np.sqrt(8), 12).tolist()) for v, s in null_vectors(mr.shapes.cube())]
    [((1, 8), [[1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]])]
    """
    U = (~m.is_boundary_vertex) & (m.valence == 3) & (m.vertex_face_count > 0)
    if m.has_creases:  # crease and corner vertices (and blends) pin the alternating vector
        U &= np.abs(creased_inverse_weights(m)[0]) <= 1e-9
    comp = m.components
    # components where every vertex is interior valence 3
    allU = np.bincount(comp, weights=(~U).astype(float), minlength=m.n_components) == 0
    rest = np.flatnonzero(allU[comp])
    out = []
    if rest.size == 0:
        return out
    for verts, eds in _closed_valence3_components(m, rest):  # one batch per component size
        M = _local_incidence(m, verts, eds)
        _, sv, vt = np.linalg.svd(M)
        null = sv[:, -1] < 1e-9 * sv[:, 0]
        if np.any(null):
            vec = vt[null, -1]
            out.append((verts[null], vec / np.linalg.norm(vec, axis=1, keepdims=True)))
    return out
