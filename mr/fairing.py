"""Local fairing with a local inverse on polygon meshes (Sadeghi & Samavati 2013, §5.1).

One *step* moves an independent set of vertices (a colour class, Figure 10) towards the
average of their 1-rings while every other vertex is held (Eq. 17)::

    V(P) = (1 − ω) P + ω M(P),        0 ≤ ω < 1,

and because the neighbours N(P) did not move, the step is undone exactly by Eq. 18::

    P = (V(P) − ω M(P)) / (1 − ω).

A full fairing pass runs the classes one after the other (the red/green steps of Figure 11 on a
bipartite mesh); the inverse runs the inverted steps in reverse order. Both are products of
sparse matrices that touch one ring per step, so an edit of one faired vertex changes only the
vertices within ``n_classes × iterations`` rings after inversion (the paper's point).

``ω`` here is the paper's *mesh* ω of Eq. 17, not the curve ω of Eq. 14: a mesh vertex with two
neighbours moved with mesh ω follows the curve rule with curve ω/2 (docs/design.md §6).

Implementation: for each class c the rows ``W_c = W[class c]`` of the row-normalized averaging
matrix are precomputed (CSR, columns = the neighbours, all in other classes), so a step is::

    V[c] = (1 − ω) V[c] + ω W_c @ V               (Eq. 17)
    V[c] = V[c] / (1 − ω) − ω/(1 − ω) W_c @ V     (Eq. 18)

exact because ``W_c`` reads no vertex of class c. Each step is one public CSR product with
``G_c = (1 − ω) E_c + ω W_c`` (``E_c`` selects the class's own rows; the inverse likewise).
By default (``layout="global"``) the product's rows are put back at the class's global rows.
``layout="permuted"`` renumbers the vertices so that each class is one contiguous block (one
gather and one scatter of V per application, a block copy per step). Without scipy's private
in-place kernel the gather and scatter make ``permuted`` the slower of the two for one iteration
(1.80× vs 1.59× a plain CSR matvec on the 2M-vertex bunny, 2.52× vs 2.05× on a 1M torus;
BENCHMARKS.md, ``bench/bench_fairing.py``). Both layouts sum every row of a step in the same
(global column) order, so their results are bit-identical. Python loops run over
classes × iterations only.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ._core.sparse import csr_from_triplets, repeated_product, symmetric_from_edges
from ._core.validation import as_points, check_choice, check_flag, check_int, check_mesh, check_real, finite_result
from .coloring import check_coloring, color_classes, greedy_coloring, vertex_coloring
from .conditioning import (ROUND_TRIP_TOLERANCE, amplification_estimate, check_inverse_fits, check_mesh_omega,
                           check_round_trip, inverse_result, round_trip_error_estimate)
from .errors import MeshError, ParameterError
from .geometry import rescaled
from .mesh import Mesh, bbox_diagonal

__all__ = [
    "LocalFairing",
    "AdaptiveFairing",
    "adaptive_fairing",
    "fair",
    "fairing_weights",
    "coarseness",
    "BOUNDARY_MODES",
    "WEIGHT_KINDS",
    "amplification_estimate",
    "round_trip_error_estimate",
    "ROUND_TRIP_TOLERANCE",
]

BOUNDARY_MODES = ("fixed", "curve", "free")
WEIGHT_KINDS = ("uniform", "cotangent", "inverse-distance")


# ---------------------------------------------------------------------------- checks
_check_omega = check_mesh_omega  # the mesh ω of Eq. 17 (mr.conditioning owns its model)


def _check_boundary(boundary) -> str:
    return check_choice(boundary, "boundary", BOUNDARY_MODES)


# ---------------------------------------------------------------------------- weights
def _edge_lengths(mesh: Mesh, P: np.ndarray) -> np.ndarray:
    e = mesh.edges
    return np.linalg.norm(P[e[:, 1]] - P[e[:, 0]], axis=1)


def _symmetric(mesh: Mesh, w_edge: np.ndarray) -> sp.csr_array:
    return symmetric_from_edges(mesh.edges, mesh.n_vertices, w_edge)


def _cotangent_edge_weights(mesh: Mesh, P: np.ndarray) -> np.ndarray:
    """(E,) Σ over the edge's triangles of cot(opposite angle)/2 (may be negative)."""
    if mesh.n_faces and not (mesh.is_uniform and mesh.face_sizes[0] == 3):
        f = int(np.flatnonzero(mesh.face_sizes != 3)[0])
        raise ParameterError(
            f"weights='cotangent' needs a triangle mesh, but face {f} has {mesh.face_sizes[f]} "
            f"vertices; use weights='inverse-distance' (any polygon) or mesh.triangulate()"
        )
    c = np.arange(mesh.n_corners)
    k = mesh.face_indices  # the corner whose angle is opposite the half-edge next->prev
    i = mesh.face_indices[mesh.next_corner]
    j = mesh.face_indices[mesh.prev_corner]
    u = P[i] - P[k]
    v = P[j] - P[k]
    cross = np.linalg.norm(np.cross(u, v), axis=1)
    dot = np.einsum("ij,ij->i", u, v)
    with np.errstate(divide="ignore", invalid="ignore"):
        cot = np.where(cross > 0, dot / cross, 0.0)  # degenerate triangle: no contribution
    # the half-edge opposite corner k is next_corner[k] -> prev_corner[k] = corner_edge[next]
    edge = mesh.corner_edge[mesh.next_corner[c]]
    return np.bincount(edge, weights=0.5 * cot, minlength=mesh.n_edges)


def fairing_weights(mesh: Mesh, weights=None, boundary: str = "fixed", vertices=None) -> sp.csr_array:
    """The row-normalized averaging matrix W of the fairing: M(P) = (W @ V)[P].

    Parameters
    ----------
    mesh : Mesh
    weights : {"uniform", "cotangent", "inverse-distance"} or (n, n) sparse matrix, optional
        ``None``/``"uniform"``: M(P) is the plain average of the 1-ring (Eq. 17).
        ``"cotangent"`` (triangle meshes only): w_ij = (cot α_ij + cot β_ij)/2, clamped at 0
        (obtuse triangles give negative cotangents, which would make M(P) leave the convex hull
        of the ring); a row whose weights all clamp to 0 falls back to uniform.
        ``"inverse-distance"``: w_ij = 1/|P_i − P_j| (any polygon mesh; zero-length edges are
        clamped to 1e-12 × the bounding-box diagonal).
        A sparse matrix: explicit weights; entries must be finite, non-negative, off the
        diagonal, only on mesh edges, and every row must sum to 1 (or be empty: that vertex
        stays put).
        Geometric weights are computed once from ``vertices`` (default ``mesh.vertices``) and
        then frozen, so the operator stays linear and Eq. 18 inverts it exactly.
    boundary : {"fixed", "curve", "free"}
        ``"fixed"``: boundary vertices get empty rows (they never move, the border of an open
        surface does not shrink). ``"curve"``: a boundary vertex averages only its neighbours
        along the boundary (uniform 1/2, 1/2; inverse-distance and explicit weights restricted
        to the boundary edges and renormalized; cotangent falls back to uniform), i.e. it is
        faired along the boundary curve. ``"free"``: boundary vertices average their whole
        1-ring like interior ones (the surface shrinks from its border).
    vertices : (n, 3) float, optional
        Geometry for the geometric weights.

    Notes
    -----
    Creases (docs/design.md §8): on a mesh with :attr:`~mr.Mesh.edge_sharpness`, a vertex
    with two incident sharp (``s > 0``) interior edges is faired along its crease curve, M(P)
    the average of its two crease neighbours (the curve rule, as on boundaries); corners
    (three or more sharp edges, a sharp edge ending on the boundary, vertex sharpness > 0)
    are held; darts keep their full ring. The inverse stays exact and local.

    Returns
    -------
    W : (n, n) csr_array of float64
        Non-negative, zero diagonal, support on mesh edges, each row sums to 1 or is empty
        (fixed and isolated vertices).

    Examples
    --------
    >>> import mr
    >>> W = fairing_weights(mr.shapes.torus(4, 4))
    >>> W.shape, float(W.sum(axis=1).min())
    ((16, 16), 1.0)
    """
    mesh = check_mesh(mesh)
    boundary = _check_boundary(boundary)
    n = mesh.n_vertices
    P = mesh.vertices if vertices is None else as_points(vertices, n, "vertices")[0]
    diagonal = bbox_diagonal(P)
    P, factor = rescaled(P, diagonal)  # (the weights do not depend on the scale; their squares of lengths would)
    diagonal *= factor
    kind = "uniform" if weights is None else weights
    explicit = not isinstance(kind, str)
    if explicit:
        K = check_averaging_weights(mesh, kind)
    elif kind == "uniform":
        K = _symmetric(mesh, np.ones(mesh.n_edges))
    elif kind == "inverse-distance":
        length = np.maximum(_edge_lengths(mesh, P), 1e-12 * diagonal)
        K = _symmetric(mesh, 1.0 / length)
    elif kind == "cotangent":
        w = np.maximum(_cotangent_edge_weights(mesh, P), 0.0)
        K = _symmetric(mesh, w)
        dead = (K.sum(axis=1) <= 0) & (mesh.valence > 0)
        if np.any(dead):
            U = _symmetric(mesh, np.ones(mesh.n_edges))
            K = _replace_rows(K, U, dead)
    else:
        raise ParameterError(
            f"weights must be one of {WEIGHT_KINDS}, an (n, n) sparse matrix or None, got {weights!r}"
        )
    bnd = mesh.is_boundary_vertex
    if boundary == "fixed" and np.any(bnd):
        K = _replace_rows(K, sp.csr_array((n, n)), bnd)
    elif boundary == "curve" and np.any(bnd):
        be = mesh.edges[mesh.boundary_edges]
        if explicit or kind == "inverse-distance":
            if explicit:
                wb = np.asarray(K[be[:, 0], be[:, 1]]).ravel()
                wb2 = np.asarray(K[be[:, 1], be[:, 0]]).ravel()
            else:
                wb = wb2 = 1.0 / np.maximum(np.linalg.norm(P[be[:, 1]] - P[be[:, 0]], axis=1), 1e-12 * diagonal)
        else:
            wb = wb2 = np.ones(be.shape[0])
        B = csr_from_triplets([be[:, 0], be[:, 1]], [be[:, 1], be[:, 0]], [wb, wb2], (n, n), keep_zeros=True)
        dead = (B.sum(axis=1) <= 0) & bnd
        if np.any(dead):  # explicit weights that vanish along the boundary: use 1/2, 1/2
            B = _replace_rows(B, symmetric_from_edges(be, n), dead)
        K = _replace_rows(K, B, bnd)
    if mesh.has_creases:
        K = _crease_rows(mesh, K, P, explicit or kind == "inverse-distance")
    # Row-normalize (explicit rows are already normalized except the replaced boundary rows).
    s = np.asarray(K.sum(axis=1)).ravel()
    inv = np.divide(1.0, s, out=np.zeros_like(s), where=s > 0)
    W = sp.csr_array(sp.diags_array(inv) @ K)
    W.sum_duplicates()
    W.sort_indices()
    W.eliminate_zeros()
    return W


def _crease_rows(mesh: Mesh, K: sp.csr_array, P: np.ndarray, weighted: bool) -> sp.csr_array:
    """Rows of the crease vertices: the curve rule along the crease; corners held.

    OpenSubdiv's classification (docs/design.md §8) by the incident edges of sharpness > 0
    that are not boundary edges (the boundary keeps its own ``boundary`` mode): an interior
    vertex with two is a crease vertex and averages its two crease neighbours (1/2, 1/2, or
    the weights of ``K`` on those edges), one with three or more, a boundary vertex with one
    or more, and any vertex with vertex sharpness > 0 is a corner and is held (empty row).
    A dart (one sharp edge) keeps its row. Rows only lose neighbours, so a vertex still reads
    no vertex of its own colour class and the local inverse (Eq. 18) stays exact.
    """
    n = mesh.n_vertices
    E = mesh.edges
    sharp = mesh.edge_sharpness > 0
    sharp[mesh.boundary_edges] = False
    cnt = np.bincount(E[sharp].reshape(-1), minlength=n)
    bnd = mesh.is_boundary_vertex
    corner = (mesh.vertex_sharpness > 0) | (cnt > 2) | (bnd & (cnt > 0))
    crease = (cnt == 2) & ~corner
    out = K
    if np.any(corner):
        out = _replace_rows(out, sp.csr_array((n, n)), corner)
    if np.any(crease):
        se = E[sharp]
        if weighted:
            w1 = np.asarray(K[se[:, 0], se[:, 1]]).ravel()
            w2 = np.asarray(K[se[:, 1], se[:, 0]]).ravel()
        else:
            w1 = w2 = np.ones(se.shape[0])
        B = csr_from_triplets([se[:, 0], se[:, 1]], [se[:, 1], se[:, 0]], [w1, w2], (n, n), keep_zeros=True)
        dead = (B.sum(axis=1) <= 0) & crease
        if np.any(dead):
            B = _replace_rows(B, symmetric_from_edges(se, n), dead)
        out = _replace_rows(out, B, crease)
    return out


def _replace_rows(A: sp.csr_array, B: sp.csr_array, mask: np.ndarray) -> sp.csr_array:
    """Rows of B where mask, rows of A elsewhere."""
    keep = sp.diags_array((~mask).astype(np.float64))
    take = sp.diags_array(mask.astype(np.float64))
    out = sp.csr_array(keep @ A + take @ B)
    out.eliminate_zeros()
    return out


def check_averaging_weights(mesh: Mesh, W) -> sp.csr_array:
    """``W`` checked as an averaging matrix M of ``mesh`` (Eq. 17's M(P) = W P): an (n, n)
    sparse matrix of finite weights >= 0 on the mesh's edges only, each row summing to 1 (or
    all zero: a vertex that does not move), as CSR. Else a ParameterError naming the entry.

    Examples
    --------
    >>> import mr
    >>> check_averaging_weights(mr.shapes.cube(), "x")
    Traceback (most recent call last):
    ...
    mr.errors.ParameterError: weights must be one of ('uniform', 'cotangent', 'inverse-distance'), an (n, n) sparse matrix or None, got str
    """
    n = mesh.n_vertices
    if not sp.issparse(W):
        raise ParameterError(
            f"weights must be one of {WEIGHT_KINDS}, an (n, n) sparse matrix or None, got {type(W).__name__}"
        )
    if W.shape != (n, n):
        raise ParameterError(f"explicit weights must have shape ({n}, {n}), got {W.shape}")
    K = sp.coo_array(W, dtype=np.float64)
    K.sum_duplicates()
    r, c, d = K.row.astype(np.int64), K.col.astype(np.int64), K.data
    nz = d != 0
    r, c, d = r[nz], c[nz], d[nz]
    if not np.all(np.isfinite(d)):
        k = int(np.flatnonzero(~np.isfinite(d))[0])
        raise ParameterError(f"explicit weights: entry ({r[k]}, {c[k]}) is {d[k]}")
    if np.any(d < 0):
        k = int(np.flatnonzero(d < 0)[0])
        raise ParameterError(
            f"explicit weights: entry ({r[k]}, {c[k]}) = {d[k]} is negative; weights must be >= 0 "
            f"so that M(P) stays in the convex hull of the ring"
        )
    if np.any(r == c):
        k = int(np.flatnonzero(r == c)[0])
        raise ParameterError(
            f"explicit weights: diagonal entry ({r[k]}, {r[k]}) = {d[k]} is not zero; M(P) must "
            f"average the neighbours only (the (1 - omega) self weight comes from Eq. 17)"
        )
    adj = mesh.adjacency
    on_edge = np.asarray(adj[r, c]).ravel() != 0 if r.size else np.zeros(0, bool)
    if not np.all(on_edge):
        k = int(np.flatnonzero(~on_edge)[0])
        raise ParameterError(
            f"explicit weights: entry ({r[k]}, {c[k]}) is not on a mesh edge; the local inverse "
            f"needs M(P) to read only the 1-ring"
        )
    s = np.bincount(r, weights=d, minlength=n)
    bad = (np.abs(s - 1.0) > 1e-10) & (s != 0)
    if np.any(bad):
        v = int(np.flatnonzero(bad)[0])
        raise ParameterError(
            f"explicit weights: row {v} sums to {float(s[v])!r}; every row must sum to 1 (normalize it) "
            f"or be empty (vertex held)"
        )
    return csr_from_triplets(r, c, d, (n, n))


# ---------------------------------------------------------------------------- energies
def coarseness(mesh: Mesh, V=None, W=None) -> np.ndarray:
    """Per-vertex coarseness |P − M(P)| / (mean length of the vertex's edges) (Figure 12).

    Parameters
    ----------
    mesh : Mesh
    V : (n, 3) float, optional
        Positions (default ``mesh.vertices``).
    W : (n, n) sparse, optional
        Averaging matrix (default uniform, full 1-ring).

    Returns
    -------
    (n,) float64
        Dimensionless; 0 where the vertex is at its ring average (flat regular regions) and for
        isolated vertices.

    Examples
    --------
    >>> import mr
    >>> coarseness(mr.shapes.torus(8, 8)).shape
    (64,)
    """
    mesh = check_mesh(mesh)
    n = mesh.n_vertices
    V = mesh.vertices if V is None else as_points(V, n, "V", error=MeshError)[0]
    V = rescaled(V)[0]  # (a ratio of lengths: the same at any scale, without overflowing norms)
    W = fairing_weights(mesh, boundary="free") if W is None else check_averaging_weights(mesh, W)
    lap = np.linalg.norm(V - W @ V, axis=1)
    e = mesh.edges
    length = np.linalg.norm(V[e[:, 1]] - V[e[:, 0]], axis=1)
    total = np.bincount(e.reshape(-1), weights=np.repeat(length, 2), minlength=n)
    val = mesh.valence
    mean = np.divide(total, val, out=np.zeros(n), where=val > 0)
    return np.divide(lap, mean, out=np.zeros(n), where=mean > 0)


# ---------------------------------------------------------------------------- steps
def _row_view(X: np.ndarray) -> np.ndarray:
    """(n,) view of a C-contiguous (n, d) float64 array with one opaque d×8-byte item per row:
    fancy-indexing rows of it is a plain memory gather, about 3× faster than on the 2-D array."""
    return X.view(np.dtype((np.void, 8 * X.shape[1]))).reshape(-1)


def _take_rows(X: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """``X[idx]`` for a C-contiguous (n, d) float64 array, via ``np.take`` on the row view
    (measured 3–7× faster than ``X[idx]`` on 10⁶ × 3)."""
    d = X.shape[1]
    return np.take(_row_view(X), idx).view(np.float64).reshape(-1, d)


def _index_dtype(n: int):
    return np.int32 if n < np.iinfo(np.int32).max else np.int64


class _Steps:
    """A sequence of independent-set steps (Eq. 17) and their inverses (Eq. 18).

    Step k moves the vertices ``rows[k]`` (an independent set: no W entry joins two of them)::

        forward:  V[rows] = (1 − ω) V[rows] + ω W_k @ V
        inverse:  V[rows] = V[rows] / (1 − ω) − ω/(1 − ω) W_k @ V

    with ``W_k = W[rows]`` (columns in other steps' rows or held vertices only).

    Parameters
    ----------
    n : int
    rows : list of (m_k,) int64
    W : (n, n) csr_array, row-normalized averaging weights
    omega : float
    layout : {"permuted", "global"}
        ``"permuted"`` (needs disjoint rows, i.e. a colouring): vertices are renumbered so that
        each step's rows are one contiguous block ``s:e``; a step is then one public CSR product
        ``Y[s:e] = G_k @ Y`` with ``G_k = a E_k + b W_k`` (``E_k`` picks the block's own rows:
        the self weight of Eq. 17/18 folded into the matrix) — exact, because W_k reads no row
        of its own block, so the product reads only values of the previous state. The pass
        costs one gather and one scatter of V. ``"global"``: global indices, the same product
        and one row scatter per step. Each ``G_k`` keeps its entries in global column order in
        both layouts (renumbered, not re-sorted, for ``"permuted"``), so every row sums the same
        products in the same order and the two layouts agree bit for bit.
    """

    def __init__(self, n: int, rows: list, W: sp.csr_array, omega: float, layout: str = "global"):
        check_choice(layout, "layout", ("permuted", "global"))
        self.n = n
        self.omega = omega
        self.rows = [np.asarray(r, np.int64) for r in rows if len(r)]
        self.layout = layout
        self.coef = {False: (1.0 - omega, omega), True: (1.0 / (1.0 - omega), -omega / (1.0 - omega))}
        idt = _index_dtype(max(n, 1))
        if layout == "permuted":
            moved = np.concatenate(self.rows) if self.rows else np.zeros(0, np.int64)
            flag = np.zeros(n, bool)
            flag[moved] = True
            if np.count_nonzero(flag) != moved.size:
                raise ParameterError("layout='permuted' needs each vertex in at most one step")
            self.perm = np.concatenate([moved, np.flatnonzero(~flag)])
            self.pos = np.empty(n, np.int64)
            self.pos[self.perm] = np.arange(n)
            self.bounds = np.concatenate([[0], np.cumsum([r.size for r in self.rows])]).astype(np.int64)
        self.W = []  # W_k, columns in the layout's numbering, sorted
        self.G = {False: [], True: []}  # G_k = a E_k + b W_k, int32 indices when they fit
        for r in self.rows:
            Wr = sp.csr_array(W[r])
            Wg = sp.csr_array((Wr.data.astype(np.float64), Wr.indices.astype(np.int64),
                               Wr.indptr.astype(np.int64)), shape=(r.size, n))
            Wg.sort_indices()  # ascending columns: better locality in the gather of V
            Wk = Wg
            if layout == "permuted":  # (copies: sort_indices permutes data in place)
                Wk = sp.csr_array((Wg.data.copy(), self.pos[Wg.indices], Wg.indptr.copy()), shape=(r.size, n))
                Wk.sort_indices()
            self.W.append(Wk)
            C = Wg.tocoo()
            for inverse, (a, b) in self.coef.items():
                G = sp.csr_array((np.concatenate([b * C.data, np.full(r.size, a)]),
                                  (np.concatenate([C.row, np.arange(r.size)]), np.concatenate([C.col, r]))),
                                 shape=(r.size, n))
                G.sort_indices()  # global column order = the order each row of G @ V sums in
                if layout == "permuted":
                    # Renumber the columns but keep that order (no re-sort): every row then
                    # sums the same products in the same order as layout="global", so the two
                    # layouts give bit-identical results, not just equal ones to rounding.
                    G = sp.csr_array((G.data, self.pos[G.indices], G.indptr), shape=G.shape)
                G.indices, G.indptr = G.indices.astype(idt), G.indptr.astype(idt)
                self.G[inverse].append(G)

    # -- application --------------------------------------------------------------------
    def run(self, X: np.ndarray, repeats: int, inverse: bool, only=None) -> np.ndarray:
        """Apply all steps ``repeats`` times (inverse: inverted steps, reverse order), or only
        step ``only``. ``X`` is (n, d) float64 and is not modified."""
        ops = self.G[inverse]
        if only is not None:
            order, repeats = [only], 1
        else:
            order = list(range(len(ops) - 1, -1, -1) if inverse else range(len(ops)))
        X = np.ascontiguousarray(X, dtype=np.float64)
        if self.layout == "permuted":
            Y = _take_rows(X, self.perm)  # gather: also the copy that protects X
            bounds = self.bounds
            for _ in range(repeats):
                for k in order:
                    Y[bounds[k] : bounds[k + 1]] = ops[k] @ Y
            return _take_rows(Y, self.pos)  # scatter back = gather by the inverse permutation
        Y = X.copy()
        rv = _row_view(Y)
        for _ in range(repeats):
            for k in order:
                np.put(rv, self.rows[k], _row_view(ops[k] @ Y))
        return Y

    # -- matrices -----------------------------------------------------------------------
    def step_matrix(self, k: int, inverse: bool = False) -> sp.csr_array:
        """(n, n) matrix of step k (identity outside its rows), global numbering."""
        a, b = self.coef[inverse]
        blk = self.W[k].tocoo()
        r = self.rows[k]
        cols = blk.col.astype(np.int64)
        if self.layout == "permuted":
            cols = self.perm[cols]
        diag = np.ones(self.n)
        diag[r] = a
        rows = np.concatenate([r[blk.row], np.arange(self.n)])
        cols = np.concatenate([cols, np.arange(self.n)])
        data = np.concatenate([b * blk.data, diag])
        return sp.csr_array((data, (rows, cols)), shape=(self.n, self.n))

    def matrix(self, repeats: int, inverse: bool) -> sp.csr_array:
        one = sp.eye_array(self.n, format="csr")
        for k in range(len(self.rows)):
            Sk = self.step_matrix(k, inverse)
            # forward: S = S_K ... S_1 ; inverse: S^-1 = S_1^-1 ... S_K^-1
            one = (Sk @ one) if not inverse else (one @ Sk)
        return repeated_product(one, repeats, sp.eye_array(self.n, format="csr"), keep_zeros=True)


# ---------------------------------------------------------------------------- operators
class _FairingBase:
    """Shared .apply/.inverse/.matrix/.inverse_matrix over a step stack."""

    _steps: _Steps
    _repeats: int

    def _positions(self, V):
        """(n, d) float64 positions and whether V was 1-D (``mesh.vertices`` for None)."""
        if V is None:
            return self.mesh.vertices, False
        return as_points(V, self.mesh.n_vertices, "V", error=MeshError)

    def _run(self, V, inverse: bool) -> np.ndarray:
        X, squeeze = self._positions(V)
        if inverse:
            self._check_inverse_fits(X)
            Y = inverse_result(type(self).__name__, lambda: self._steps.run(X, self._repeats, inverse=True), X)
        else:
            Y = finite_result(type(self).__name__, lambda: self._steps.run(X, self._repeats, inverse=False), X)
        return Y[:, 0] if squeeze else Y

    def _check_inverse_fits(self, X) -> None:
        """Refuse an inverse of ``X`` whose amplified rounding would overflow (before its passes)."""

    def apply(self, V=None) -> np.ndarray:
        """Fair positions: every step of Eq. 17 in order.

        Parameters
        ----------
        V : (n, d) or (n,) float, optional
            Positions (or any per-vertex data); default the mesh's vertices. Not modified.

        Returns
        -------
        (n, d) float64 (same shape as V)
        """
        return self._run(V, inverse=False)

    def inverse(self, V) -> np.ndarray:
        """Undo :meth:`apply` exactly with Eq. 18, steps in reverse order.

        ``V`` : (n, d) or (n,) float, the faired (possibly edited) positions, not modified;
        returns (n, d) float64 of the same shape.
        """
        return self._run(V, inverse=True)

    def matrix(self) -> sp.csr_array:
        """(n, n) csr_array S with ``S @ V == apply(V)`` (product of the per-step matrices)."""
        return self._steps.matrix(self._repeats, inverse=False)

    def inverse_matrix(self) -> sp.csr_array:
        """(n, n) csr_array S⁻¹ with ``S⁻¹ @ V == inverse(V)``; its row and column support is
        bounded by the ring distance ``n_steps × repeats``, independent of the mesh size."""
        return self._steps.matrix(self._repeats, inverse=True)

    @property
    def n_steps(self) -> int:
        """Number of sequential independent-set steps per application (all repeats)."""
        return len(self._steps.rows) * self._repeats

    @property
    def radius(self) -> int:
        """Upper bound on the ring distance an input vertex influences (steps × repeats)."""
        return self.n_steps


class LocalFairing(_FairingBase):
    """Local fairing with local inverse on a polygon mesh (§5.1, Eq. 17–18, Figures 10–11).

    One iteration moves one colour class at a time, ``V(P) = (1 − ω) P + ω M(P)`` (Eq. 17) with
    M(P) the (weighted) average of the *current* 1-ring; every other class is held while a class
    moves, so the step is undone exactly by ``P = (V(P) − ω M(P)) / (1 − ω)`` (Eq. 18). The
    inverse runs the inverted class steps in reverse order.

    Parameters
    ----------
    mesh : Mesh
        Any polygon mesh (faces of any size, boundaries, several components, isolated
        vertices); only its edge graph (and, for geometric weights, its vertices) is used.
    omega : float, default 0.5
        The paper's *mesh* ω of Eq. 17, 0 ≤ ω < 1 (NaN and ω ≥ 1 raise ParameterError). This is
        not the curve ω of Eq. 14: a mesh vertex with two neighbours moved with mesh ω follows
        the curve rule with curve ω/2.
    iterations : int, default 1
        Number of passes over all classes.
    coloring : (n,) int array_like, optional
        The classes, run in increasing label order. Default: the red/green split
        (:func:`mr.vertex_coloring` ``"bipartite"``) when the mesh is 2-colourable (every
        Catmull–Clark mesh is), else the greedy colouring (5 classes on the triangle scans
        bone, bunny, airplane). A
        user colouring is checked (no edge inside a class; errors name the edge).
    boundary : {"fixed", "curve", "free"}, default "fixed"
        ``"fixed"``: boundary vertices stay put, as a user of an editor expects (the border of
        an open surface does not shrink). ``"curve"``: boundary vertices are faired along the
        boundary curve only, M(P) = average of their two boundary neighbours; still exactly
        invertible, because a boundary vertex moves in its colour class while all its
        neighbours (in other classes) are held. ``"free"``: boundary vertices average their
        whole 1-ring (the surface shrinks from its border). Isolated vertices always stay put.
    weights : {"uniform", "cotangent", "inverse-distance"} or sparse matrix, optional
        Averaging weights of M (see :func:`fairing_weights`); geometric weights are computed
        once from ``mesh.vertices`` at construction and frozen, so ``apply`` is linear and the
        inverse stays exact for any input. Cotangents are clamped at 0 (triangle meshes only).
    layout : {"global", "permuted"}, default "global"
        Internal vertex order of the steps (performance only). The results are bit-identical:
        both layouts sum each vertex's products in the same order (``tests/test_fairing.py``).

    Attributes
    ----------
    coloring : (n,) int64
        Class of every vertex.
    classes : list of int64 arrays
        Vertices moved by each class step (fixed boundary and isolated vertices excluded).
    weights : (n, n) csr_array
        The frozen row-normalized averaging matrix W (M(P) = W @ V); empty rows are held.

    Notes
    -----
    *Red/green.* On a bipartite mesh (Figure 11) the first step moves the green class with the
    red class held, the second moves the red class with the green one held.

    *Locality.* Each step reads one ring, so ``S`` and ``S⁻¹`` have ring radius at most
    ``n_classes × iterations``, independent of the mesh size (``tests/test_fairing.py`` checks
    the same nnz per row of ``inverse_matrix()`` on 32² and 320² torus grids).

    *Conditioning (measured, not a bug).* Fairing damps rough components and the inverse must
    amplify them back: each inverse step amplifies by up to (1 + ω)/(1 − ω) in the ∞-norm;
    det S = (1 − ω)^(moved vertices) per iteration, and on a bipartite mesh each pair of
    red/green modes has eigenvalue product (1 − ω)² (the smooth mode keeps 1, so the rough
    one is damped by (1 − ω)²). The round trip
    ``inverse(apply(V))`` therefore loses roughly ``eps × (1 − ω)^(−2·iterations)``: machine
    precision for moderate settings, but no double-precision method can recover V to 1e-12
    for ω = 0.9 and 10 iterations (the information is below round-off after fairing). Measured
    max |inverse(apply(V)) − V| / bbox diagonal (``tests/test_fairing.py::test_error_growth_table``)::

        mesh (classes)          it.   ω = 0.1   ω = 0.25   ω = 0.5   ω = 0.75   ω = 0.9
        CC bunny, 2002 v. (2)    1    3.4e-16   3.4e-16    4.5e-16   1.2e-15    9.7e-15
                                 3    6.8e-16   9.0e-16    4.0e-15   1.6e-13    5.1e-11
                                10    2.3e-15   2.3e-14    3.3e-11   2.7e-05    2.3e+03
        bone scan, 1513 v. (5)   1    5.2e-16   5.2e-16    5.2e-16   1.2e-15    2.6e-14
                                 3    1.0e-15   1.5e-15    3.3e-15   1.0e-13    5.5e-11
                                10    2.9e-15   1.9e-14    3.0e-12   2.1e-07    5.7e+01

    So 1e-12 holds for one iteration up to ω = 0.9, three iterations up to ω = 0.75 and ten
    iterations up to ω = 0.25; beyond that the error follows the bound eps·(1 − ω)^(−2·it)
    (ω = 0.9, 10 iterations: 10^20 amplification, nothing is left of V). The paper's
    "exact local inverse" is exact in exact arithmetic; in floating point, keep
    ``(1 − ω)^(−2·iterations)`` well below 10^4 if edits must round-trip to 1e-12.

    Examples
    --------
    >>> import numpy as np, mr
    >>> m = mr.shapes.torus(8, 8)
    >>> op = mr.LocalFairing(m, omega=0.5, iterations=2)
    >>> V = op.apply()                       # (64, 3), Eq. 17 class by class
    >>> bool(np.abs(op.inverse(V) - m.vertices).max() < 1e-12)   # Eq. 18
    True
    """

    def __init__(self, mesh: Mesh, omega: float = 0.5, iterations: int = 1, coloring=None,
                 boundary: str = "fixed", weights=None, *, layout: str = "global"):
        self.mesh = check_mesh(mesh)
        self.omega = _check_omega(omega)
        self.iterations = check_int(iterations, "iterations")
        self.boundary = _check_boundary(boundary)
        if coloring is None:
            labels = vertex_coloring(mesh, "auto")
        elif isinstance(coloring, str):
            labels = vertex_coloring(mesh, coloring)
        else:
            labels = check_coloring(mesh, coloring)
        self.coloring = labels
        self.weights = fairing_weights(mesh, weights, boundary)
        active = np.diff(self.weights.indptr) > 0
        self.classes = [c[active[c]] for c in color_classes(labels)]
        self._steps = _Steps(mesh.n_vertices, self.classes, self.weights, self.omega, layout)
        self._repeats = self.iterations
        sizes = np.array([c.size for c in self.classes], np.int64)
        self._class_step = np.where(sizes > 0, np.cumsum(sizes > 0) - 1, -1)
        #: Estimated relative round-trip error eps × amplification (see
        #: :func:`round_trip_error_estimate`); a ConditioningWarning was emitted if > 1e-9.
        self.round_trip_error_estimate = check_round_trip(
            "LocalFairing", self.omega, self.iterations, [len(self._steps.rows)])

    def _check_inverse_fits(self, X) -> None:
        if self._steps.rows:
            check_inverse_fits(type(self).__name__, self.omega, self.iterations, len(self._steps.rows), X,
                               np.finfo(np.float64).max)

    @property
    def n_classes(self) -> int:
        """Number of colour classes (including classes with no moving vertex)."""
        return int(self.coloring.max()) + 1 if self.coloring.size else 0

    def step(self, V, k: int, inverse: bool = False) -> np.ndarray:
        """Apply only the step of class ``k`` (Figure 11 (d)/(e)); all other vertices held.

        Parameters
        ----------
        V : (n, d) float
        k : int
            Class label, 0..n_classes-1.
        inverse : bool
            Apply Eq. 18 for that class instead of Eq. 17.

        Returns
        -------
        (n, d) float64

        Examples
        --------
        >>> import mr
        >>> m = mr.shapes.torus(4, 4)
        >>> op = LocalFairing(m, 0.5)
        >>> V = op.step(m.vertices, 0)  # only class 0 moves
        >>> np.flatnonzero(np.abs(V - m.vertices).max(axis=1) > 0).tolist() == op.classes[0].tolist()
        True
        >>> bool(np.allclose(op.step(V, 0, inverse=True), m.vertices))
        True
        """
        X, squeeze = self._positions(V)
        if not self.classes:
            raise ParameterError("step: the mesh has no colour classes (no vertices), so there is no class k to step")
        k = check_int(k, "class index k", 0, len(self.classes) - 1)
        inverse = check_flag(inverse, "inverse")
        Y = np.array(X, dtype=np.float64, copy=True)
        j = self._class_step[k]
        if j >= 0:
            Y = self._steps.run(X, 1, inverse, only=j)
        return Y[:, 0] if squeeze else Y

    def __repr__(self):
        return (f"LocalFairing(n={self.mesh.n_vertices}, omega={self.omega}, iterations={self.iterations}, "
                f"classes={[c.size for c in self.classes]}, boundary={self.boundary!r})")


def fair(mesh: Mesh, omega: float = 0.5, iterations: int = 1, **kwargs) -> Mesh:
    """One-off :class:`LocalFairing`: the faired mesh (same topology, new positions).

    Parameters
    ----------
    mesh : Mesh
    omega, iterations, **kwargs
        As for :class:`LocalFairing`.

    Returns
    -------
    Mesh
        Same topology, positions ``LocalFairing(mesh, omega, iterations, **kwargs).apply()``.

    Examples
    --------
    >>> import mr
    >>> mr.fair(mr.shapes.torus(8, 8), 0.5, 3).n_vertices
    64
    """
    op = LocalFairing(mesh, omega, iterations, **kwargs)
    return mesh.with_vertices(op.apply(mesh.vertices))


class AdaptiveFairing(_FairingBase):
    """Adaptive local fairing of selected vertices, recorded as a stack (§5.1, Figure 12).

    The paper's extreme case of one colour per vertex: vertices that need smoothing (by a
    coarseness criterion or a user mask) are faired with Eq. 17 and pushed on a stack, so that
    the inverse (Eq. 18) can pop them in reverse order. Instead of one vertex per stack entry
    (a Python loop per vertex), each entry is an *independent set* of selected vertices, which
    is equivalent (vertices of an independent set commute) and vectorized: the sets come from a
    Jones–Plassmann colouring of the selected vertices with the coarseness as priority, and are
    pushed by decreasing mean coarseness. With ``iterations > 1`` the coarseness is re-measured
    on the faired geometry and the selection repeated. The stack and the weights are frozen at
    construction, so :meth:`apply` is a fixed linear operator and :meth:`inverse` is exact.

    Parameters
    ----------
    mesh : Mesh
        The mesh whose geometry drives the selection.
    omega : float, default 0.5
        Mesh ω of Eq. 17, 0 ≤ ω < 1.
    threshold : float, default 0.15
        Select vertices with coarseness |P − M(P)| / (mean length of its edges) above this.
    mask : (n,) bool, optional
        Select these vertices instead (every pass).
    iterations : int, default 1
        Selection/fairing iterations (each re-measures the coarseness, selects and fairs the
        selection once; stops early when nothing is selected).
    boundary, weights
        As for :class:`LocalFairing` (``"fixed"`` boundary vertices are never selected).

    Attributes
    ----------
    stack : list of int64 arrays
        The independent sets in the order they were faired.
    selected : list of int64 arrays
        The selected vertices of each iteration.
    faired : (n, 3) float
        ``apply(mesh.vertices)``.
    coarseness_before, coarseness_after : (n,) float

    Examples
    --------
    >>> import numpy as np, mr
    >>> m = mr.shapes.torus(8, 8)
    >>> op = mr.AdaptiveFairing(m, 0.5, threshold=0.0, iterations=2)
    >>> bool(np.abs(op.inverse(op.faired) - m.vertices).max() < 1e-12)
    True
    """

    def __init__(self, mesh: Mesh, omega: float = 0.5, *, threshold: float = 0.15, mask=None,
                 iterations: int = 1, boundary: str = "fixed", weights=None):
        self.mesh = check_mesh(mesh)
        self.omega = _check_omega(omega)
        self.iterations = check_int(iterations, "iterations")
        self.boundary = _check_boundary(boundary)
        n = mesh.n_vertices
        self.threshold = check_real(threshold, "threshold", low=0.0, why="a coarseness, Figure 12")
        if mask is not None:
            mask = np.asarray(mask)
            if mask.shape != (n,) or mask.dtype != bool:
                raise ParameterError(f"mask must be a boolean array of shape ({n},), got {mask.dtype} {mask.shape}")
        self.weights = W = fairing_weights(mesh, weights, boundary)
        active = np.diff(W.indptr) > 0
        Wfull = fairing_weights(mesh, None, "free")  # the criterion looks at the whole ring
        P = np.array(mesh.vertices, dtype=np.float64)
        self.coarseness_before = coarseness(mesh, P, Wfull)
        edges = mesh.edges
        self.stack, self.selected = [], []
        self._sets_per_pass = []
        for _ in range(self.iterations):
            crit = coarseness(mesh, P, Wfull)
            sel = (mask if mask is not None else crit > self.threshold) & active
            idx = np.flatnonzero(sel)
            if idx.size == 0:
                break
            self.selected.append(idx)
            # Colour the subgraph induced by the selected vertices, coarsest first.
            local = np.full(n, -1, np.int64)
            local[idx] = np.arange(idx.size)
            inner = edges[sel[edges[:, 0]] & sel[edges[:, 1]]]
            sub = symmetric_from_edges(local[inner], idx.size, dtype=np.int8)
            lab = greedy_coloring(sub, priority=crit[idx], max_rounds=0)
            sets = [idx[c] for c in color_classes(lab)]
            sets.sort(key=lambda s: -float(crit[s].mean()))  # a handful of sets
            self.stack.extend(sets)
            self._sets_per_pass.append(len(sets))
            # Eq. 17 on each set in turn, the rest held; the next pass measures the new shape.
            P = _Steps(n, sets, W, self.omega, layout="global").run(P, 1, inverse=False)
        self._steps = _Steps(n, self.stack, W, self.omega, layout="global")
        self._repeats = 1
        self.round_trip_error_estimate = (
            check_round_trip("AdaptiveFairing", self.omega, len(self._sets_per_pass), self._sets_per_pass)
            if self._sets_per_pass else 0.0)
        self.faired = P
        self.coarseness_after = coarseness(mesh, P, Wfull)

    def __repr__(self):
        return (f"AdaptiveFairing(n={self.mesh.n_vertices}, omega={self.omega}, "
                f"stack={[s.size for s in self.stack]})")


def adaptive_fairing(mesh: Mesh, omega: float = 0.5, **kwargs) -> Mesh:
    """One-off :class:`AdaptiveFairing` (§5.1, Figure 12): the adaptively faired mesh.

    Parameters
    ----------
    mesh : Mesh
    omega : float, default 0.5
        *Mesh* ω of Eq. 17, 0 ≤ ω < 1.
    **kwargs
        As for :class:`AdaptiveFairing` (``threshold``, ``mask``, ``iterations``, ``boundary``,
        ``weights``).

    Returns
    -------
    Mesh
        Same topology, the faired positions (``AdaptiveFairing(mesh, ...).faired``). Keep the
        :class:`AdaptiveFairing` object instead when the fairing is to be undone (``inverse``).

    Examples
    --------
    >>> import mr
    >>> m = mr.shapes.torus(8, 8)
    >>> mr.adaptive_fairing(m, 0.5, threshold=0.0).n_vertices
    64
    """
    return mesh.with_vertices(AdaptiveFairing(mesh, omega, **kwargs).faired)
