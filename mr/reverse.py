"""Reverse Catmull–Clark: detect subdivision connectivity, invert the rules, keep the details.

This is the first step of the paper's Figure 13 pipeline (§5.2, Figure 13 a→b): a fine quad mesh
with subdivision connectivity is split into a coarse mesh ``C`` and details ``D`` such that
``F = P̃ C + D`` exactly (``P̃`` the Catmull–Clark matrix of the coarse mesh).

Three steps, all vectorized:

1. :func:`unsubdivide` finds the coarse topology. The fine vertices of a Catmull–Clark mesh are
   vertex points V, edge points E and face points F; every fine quad is (V, E, F, E). E versus
   V∪F is a 2-colouring of the fine vertex graph, and V versus F alternate along the quad
   diagonals (docs/design.md §6). We take the connected components of the *diagonal graph* (both
   diagonals of every quad): in a Catmull–Clark mesh each mesh component splits into exactly two
   of them (E, and V∪F), which gives the E/V∪F colouring without touching the fine edges. One
   breadth-first search per diagonal component (a super-root search when there are more than
   four) 2-colours it by depth parity (levels are runs of the BFS order; pointer jumping for
   trees deeper than 4096). Per mesh component this leaves up to 2 × 2 candidate labelings;
   each is checked on the fine quads alone — quads are (V,E,F,E), edge points lie on one or two
   coarse faces that traverse the coarse edge in opposite directions, face points close one fan,
   coarse faces repeat no vertex, no two edge points join the same two coarse vertices, and
   every vertex point has one fan of quads (so the coarse mesh is manifold and its
   Catmull–Clark faces are the fine faces). These checks run once per edge point (its one or
   two e1- and e2-quads, matched by face, give every quad its successor around the face
   point) and by walking all face points, and all vertex fans, in lockstep — a handful of
   whole-array passes, with the corners as contiguous int32 rows. Where several labelings
   fit — always for a closed component (Catmull–Clark connectivity is self-dual: the dual
   base gives the same fine connectivity), and also the "shifted" labelings of a torus grid —
   the one whose exact reverse leaves the smallest details wins. The coarse edge topology, ``CatmullClark(coarse)``
   and the Catmull–Clark-order maps of :class:`Unsubdivision` are built only when asked for.
2. :func:`exact_reverse_matrix` is the local inverse of the Catmull–Clark rules (docs/design.md §6),
   one sparse matrix ``A`` with ``A P̃ = I`` wherever ``P̃`` has full column rank.
3. :func:`reverse_catmull_clark` evaluates the same rules quad-locally (CSR products over the
   fine quads grouped by coarse vertex, one counting sort; ``A`` itself only for closed all-valence-3 components, or a global
   least-squares / smooth fit) and keeps the residual ``D = F − P̃ C`` as :class:`Details`, in
   global coordinates or in local frames of the subdivided coarse surface.

Valence 3
---------
The interior vertex rule has weight ``(k − 3)/k`` on the old vertex after eliminating the edge
points, so an interior valence-3 vertex cannot be recovered from its own vertex point. It is
recovered from the edge relation ``v + a = 4 e'_{va} − f'_1 − f'_2`` with an already recovered
neighbour ``a`` (averaged over all such neighbours), in breadth-first layers away from the
vertices the direct rule recovers. A *closed component whose vertices all have valence 3* (the
cube, prisms, the dodecahedron) has no such anchor; there the edge relations are solved in least
squares per component (batched dense pseudo-inverses, components are small). Catmull–Clark is
**not injective** on such a component when its graph is bipartite (the cube!): adding ``t·s``
(``s = ±1`` alternating over the 2-colouring, any ``t ∈ R³``) to the coarse vertices changes no
fine point (face sums and edge sums of ``s`` vanish and the valence-3 vertex rule
``v/3 + Σv_j/9`` cancels it). No reverse can recover that component of the coarse positions;
we return the minimum-norm solution (``Σ s_i v_i = 0``), which is the original whenever the
base satisfies it — every parallelepiped, in particular the cube, does — and in every case
``P̃ C = F`` holds exactly, so details and reconstruction stay exact.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph
from scipy.sparse import linalg as spla

from .errors import MeshError, ParameterError, TopologyError
from .geometry import detail_frames, to_global, to_local, umbrella_operator
from .mesh import Mesh, bbox_diagonal
from .subdivision import BOUNDARY_RULES, CatmullClark, as_real_rows

__all__ = [
    "Unsubdivision",
    "Details",
    "unsubdivide",
    "exact_reverse_matrix",
    "reverse_catmull_clark",
    "PREFER",
    "REVERSE_METHODS",
    "DETAIL_FRAMES",
]

#: Choices of :func:`unsubdivide`'s ``prefer``.
PREFER = ("auto", "primal", "dual")
#: Choices of :func:`reverse_catmull_clark`'s ``method``.
REVERSE_METHODS = ("exact", "least-squares", "smooth")
#: Choices of detail storage.
DETAIL_FRAMES = ("global", "local")

#: Largest closed all-valence-3 component solved with a dense pseudo-inverse.
_MAX_DENSE_VALENCE3 = 4096



# ----------------------------------------------------------------------------- data classes
class Unsubdivision:
    """Subdivision connectivity of a fine all-quad mesh (the result of :func:`unsubdivide`).

    Everything a reverse needs is kept quad-locally (the fine quads rotated to (V, E, F, E)
    and their coarse corners), so :func:`reverse_catmull_clark` and :meth:`subdivide` run
    without the coarse mesh's edge topology; the attributes in Catmull–Clark order
    (``subdivision``, ``parent``, ``edge_point``, ``cc_to_fine``, ``fine_to_cc``) are built on
    first use.

    Attributes
    ----------
    fine : Mesh
        The input fine mesh (unchanged).
    coarse : Mesh
        Coarse topology; its positions are the fine positions of the vertex points.
        Coarse vertex ``i`` is the ``i``-th vertex point in fine order, coarse face ``f`` the
        ``f``-th face point in fine order.
    subdivision : CatmullClark
        ``CatmullClark(coarse, boundary)``, the forward operator the reverse inverts; its fine
        vertex order is related to the fine mesh's by ``cc_to_fine`` / ``fine_to_cc``.
    roles : (n_fine,) int8
        0 vertex point, 1 edge point, 2 face point.
    parent : (n_fine,) int64
        The coarse element a fine vertex stands for: a coarse vertex (role 0), a coarse edge
        index into ``coarse.edges`` (role 1; its two coarse parents are ``coarse.edges[parent]``)
        or a coarse face (role 2; its parents are ``coarse.face(parent)``).
    vertex_of : (n_coarse,) int64
        Fine vertex point of each coarse vertex.
    edge_point : (n_edges,) int64
        Fine edge point of each coarse edge (``coarse.edges`` order).
    face_point : (n_faces,) int64
        Fine face point of each coarse face.
    cc_to_fine : (n_fine,) int64
        Fine index of every vertex in the order of ``CatmullClark(coarse)``: ``F_cc =
        F[cc_to_fine]`` and ``cc_to_fine[subdivision.fine_faces]`` equals ``fine.faces`` up to
        the face order and a cyclic rotation of each quad.
    fine_to_cc : (n_fine,) int64
        Inverse permutation: ``F = F_cc[fine_to_cc]``.
    component : (n_fine,) int64
        Connected component of every fine vertex (isolated vertices are their own component).
    labeling : (n_components,) str
        Which candidate was chosen per component: ``"primal"`` (the component's lowest-numbered
        fine vertex is a vertex point), ``"dual"`` (it is a face point) or ``"edge-swap"`` (it
        is an edge point, e.g. a shifted torus grid).
    boundary : str
        The boundary rule of ``subdivision``.
    quads : (m, 4) int64
        The fine quads rotated to (vertex point, edge point, face point, edge point).
    corner : (m,) int64
        The coarse corner (index into ``coarse.face_indices``) of every fine quad.
    """

    # Built by unsubdivide (keyword-only: the quad data are internal and may change).
    def __init__(self, *, fine, coarse, roles, vertex_of, face_point, component, labeling, boundary,
                 corners, corner, tables):
        self.fine = fine
        self.coarse = coarse
        self.roles = roles
        self.vertex_of = vertex_of
        self.face_point = face_point
        self.component = component
        self.labeling = labeling
        self.boundary = boundary
        self._corners = corners  # (4, m): quads[:, j] as contiguous rows
        self.corner = corner
        # per-quad tables _build computed anyway (coarse vertex, face, next/previous coarse
        # neighbour, boundary edge points, quads per coarse vertex): the rules reuse them
        self._tables = tables
        self._cache = {}

    def __repr__(self):
        return (f"Unsubdivision(fine={self.n_fine} vertices, coarse={self.n_coarse} vertices / "
                f"{self.coarse.n_faces} faces, boundary={self.boundary!r})")

    @cached_property
    def quads(self) -> np.ndarray:
        return self._corners.T.astype(np.int64)

    @property
    def n_fine(self) -> int:
        return self.fine.n_vertices

    @property
    def n_coarse(self) -> int:
        return self.coarse.n_vertices

    # ------------------------------------------------------------ Catmull–Clark order (lazy)
    @cached_property
    def subdivision(self) -> CatmullClark:
        return CatmullClark(self.coarse, self.boundary)

    @cached_property
    def fine_to_cc(self) -> np.ndarray:
        c = self.coarse
        nV, E = c.n_vertices, c.n_edges
        ce = c.corner_edge
        Qr = self.quads
        out = np.empty(self.n_fine, np.int64)
        out[self.vertex_of] = np.arange(nV)
        out[self.face_point] = nV + E + np.arange(c.n_faces)
        out[Qr[:, 1]] = nV + ce[self.corner]
        # unsubdivide checked edge-point/coarse-edge uniqueness quad-locally; this is the same
        # statement in Catmull–Clark numbering (a bijection)
        if nV + E + c.n_faces != self.n_fine or np.any(out[Qr[:, 3]] != nV + ce[c.prev_corner[self.corner]]):
            raise TopologyError("internal: the relabelled Catmull–Clark faces differ from the fine faces")
        return out

    @cached_property
    def cc_to_fine(self) -> np.ndarray:
        out = np.empty(self.n_fine, np.int64)
        out[self.fine_to_cc] = np.arange(self.n_fine)
        return out

    @cached_property
    def parent(self) -> np.ndarray:
        nV, E = self.n_coarse, self.coarse.n_edges
        r = self.roles
        return self.fine_to_cc - np.where(r == 0, 0, np.where(r == 1, nV, nV + E))

    @cached_property
    def edge_point(self) -> np.ndarray:
        nV = self.n_coarse
        return self.cc_to_fine[nV:nV + self.coarse.n_edges]

    @property
    def edge_parents(self) -> np.ndarray:
        """(n_fine, 2) int64: the two coarse vertices of each edge point, −1 for other roles."""
        out = np.full((self.n_fine, 2), -1, np.int64)
        e = self.roles == 1
        out[e] = self.coarse.edges[self.parent[e]]
        return out

    def subdivision_matrix(self) -> sp.csr_array:
        """(n_fine, n_coarse) csr_array P̃ in *fine* vertex order: ``F ≈ P̃ C``."""
        if "P" not in self._cache:
            self._cache["P"] = self.subdivision.matrix()[self.fine_to_cc]
        return self._cache["P"]

    @property
    def amplification(self) -> float:
        """‖A‖∞ of the exact reverse (max over coarse vertices of Σ |weights|), an upper bound
        of how much it amplifies a perturbation of the fine positions: ``(k + 5)/|k − 3|`` at
        interior valence ``k`` (9 at ``k = 4``, → 1 for large ``k``), 3 on a crease, 1 at a
        fixed vertex, growing by about 6 per breadth-first layer of interior valence-3
        vertices (docs/numerical_limits.md)."""
        if "amplification" not in self._cache:
            amp = self._rules.amplification  # from the topology alone
            if amp is None:  # closed all-valence-3 components: their rows are in the matrix
                amp = float(abs(exact_reverse_matrix(self)).sum(axis=1).max(initial=1.0))
            self._cache["amplification"] = amp
        return self._cache["amplification"]

    # ------------------------------------------------------------ quad-local rules
    @cached_property
    def _rules(self) -> "_QuadRules":
        return _QuadRules(self)

    def subdivide(self, coarse_vertices) -> np.ndarray:
        """(n_fine, 3) ``P̃ C`` in fine vertex order.

        Evaluated quad-locally (CSR products over the fine quads, the rules of
        :mod:`mr.subdivision`), so no coarse edge topology or operator is built; equal to
        ``subdivision_matrix() @ C`` to rounding.
        """
        C = as_real_rows(coarse_vertices, self.n_coarse, "coarse vertices")
        return self._rules.subdivide(C.reshape(self.n_coarse, -1)).reshape((self.n_fine,) + C.shape[1:])


def _scatter_rows(idx, W, size):
    """(size, d) sums of the rows of ``W`` (m, d) at ``idx`` (one bincount over the flattened
    rows, which is as fast as d column bincounts without strided copies)."""
    d = W.shape[1]
    flat = (idx.astype(np.int64)[:, None] * d + np.arange(d)).reshape(-1)
    return np.bincount(flat, weights=W.reshape(-1), minlength=size * d).reshape(size, d)


class _QuadRules:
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
    """

    def __init__(self, us: Unsubdivision):
        n_fine = us.n_fine
        nV, nF = us.n_coarse, us.coarse.n_faces
        t = us._tables
        self.us = us
        self.n_fine, self.nV, self.nF = n_fine, nV, nF
        self.e1, self.f, self.e2 = us._corners[1:]
        self.qv, self.qf, self.nb_next = t["qv"], t["qf"], t["nb_next"]
        # the previous coarse vertex of each bq2 quad (the other end of its boundary e2)
        self.bq2_prev = t["boundary_e2_prev"]
        self.succ, self.rot = t["succ"], t["rot"]
        self.ept, self.x1, self.x2 = t["edge_points"], t["edge_quad_1"], t["edge_quad_2"]
        self.edge_ends = t["edge_ends"]
        # quads whose e1 (resp. e2) is a boundary edge point: one per boundary edge
        self.bq1, self.bq2 = t["boundary_e1_quads"], t["boundary_e2_quads"]
        self.vertex_of, self.face_point = us.vertex_of, us.face_point
        nq = t["quads_per_vertex"]
        vb = np.zeros(nV, bool)
        vb[self.qv[self.bq1]] = vb[self.qv[self.bq2]] = True
        self.size = np.diff(us.coarse.face_offsets).astype(np.float64)
        fixed = nq == 0
        if us.boundary == "corner":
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
        return (_scatter_rows(self.qv[self.bq1], W1, self.nV)
                + _scatter_rows(self.qv[self.bq2], W2, self.nV))

    @cached_property
    def _by_vertex(self):
        """(perm, indptr): the quads grouped by coarse vertex, in quad order within a group."""
        m = self.qv.size
        g = sp.coo_array((np.ones(m), (self.qv, np.arange(m))), shape=(self.nV, m)).tocsr()
        return g.indices, g.indptr, g.data

    def _vertex_sum(self, cols, n_cols):
        """(nV, n_cols) CSR: row v sums the entries ``cols[q]`` over the quads q of v."""
        perm, indptr, ones = self._by_vertex
        return sp.csr_array((ones, cols[perm], indptr), shape=(self.nV, n_cols))

    @cached_property
    def _exact_sums(self):
        return self._vertex_sum(self.e1, self.n_fine), self._vertex_sum(self.f, self.n_fine)

    @cached_property
    def _subdivide_ops(self):
        c = self.us.coarse
        # face points: mean of the face's corners
        face_mean = sp.csr_array((np.repeat(1.0 / self.size, np.diff(c.face_offsets)), c.face_indices,
                                  c.face_offsets), shape=(self.nF, self.nV))
        # edge points (one row each, in ept order): interior (a + b + f₁ + f₂)/4, boundary
        # the midpoint (a + b)/2; a, b from the edge point's first e1-quad, f₁, f₂ its two
        x1, x2 = self.x1, self.x2
        nE = x1.size
        inner = x1 != x2
        two = np.arange(0, 2 * nE + 1, 2)
        w = np.repeat(np.where(inner, 0.25, 0.5), 2)
        edge_v = sp.csr_array((w, np.stack(self.edge_ends, 1).reshape(-1), two),
                              shape=(nE, self.nV))
        edge_f = sp.csr_array((np.repeat(np.where(inner, 0.25, 0.0), 2),
                               np.stack([self.qf[x1], self.qf[x2]], 1).reshape(-1), two), shape=(nE, self.nF))
        # vertex points: Σ neighbours + Σ face points over the vertex's quads
        ring_v = self._vertex_sum(self.nb_next, self.nV)
        ring_f = self._vertex_sum(self.qf, self.nF)
        return face_mean, edge_v, edge_f, ring_v, ring_f

    def subdivide(self, C: np.ndarray) -> np.ndarray:
        """(n_fine, d) ``P̃ C`` (face, edge and vertex rules of :mod:`mr.subdivision`)."""
        face_mean, edge_v, edge_f, ring_v, ring_f = self._subdivide_ops
        FP = face_mean @ C
        out = np.empty((self.n_fine, C.shape[1]))
        out[self.face_point] = FP
        out[self.ept] = edge_v @ C + edge_f @ FP
        k = self.k[:, None]
        ring = ring_v @ C + ring_f @ FP  # Σ v_j + Σ f_j (interior vertices)
        crease = self._boundary_sum(C[self.nb_next[self.bq1]], C[self.bq2_prev])  # the two boundary neighbours
        V = np.where(self.interior[:, None], (k - 2) / k * C + ring / (k * k),
                     np.where(self.crease[:, None], 0.75 * C + 0.125 * crease, C))
        out[self.vertex_of] = V
        return out

    def exact(self, X: np.ndarray):
        """(nV, d) exact reverse of fine positions ``X`` (docs/design.md §6), or None where a closed
        all-valence-3 component needs the global minimum-norm solve."""
        sum_e1, sum_f = self._exact_sums
        Xv = X[self.vertex_of]
        a, be, bf = (w[:, None] for w in _interior_weights(self.k, self.gen))
        se = sum_e1 @ X
        sf = sum_f @ X
        sb = self._boundary_sum(X[self.e1[self.bq1]], X[self.e2[self.bq2]])
        C = np.where(self.gen[:, None], a * Xv + be * se + bf * sf,
                     np.where(self.crease[:, None], 2 * Xv - 0.5 * sb, Xv))
        if self.uq.size == 0:
            return C
        # interior valence 3: v = mean over recovered neighbours a of 4 e'_va − f'_1 − f'_2 − a,
        # in breadth-first layers (as exact_reverse_matrix; one round per layer, as many as
        # the valence-3 clusters are deep)
        uq = self.uq
        e1u = self.e1[uq]
        other = self.rot[self.succ[uq]]  # the edge point's e1-quad on its other face
        R = 4 * X[e1u] - X[self.f[uq]] - X[self.f[other]]
        qv, nb = self.qv[uq], self.nb_next[uq]
        C[self.U] = 0.0
        for sel in self._layers:
            num = _scatter_rows(qv[sel], R[sel] - C[nb[sel]], self.nV)
            cnt = np.bincount(qv[sel], minlength=self.nV)
            new = cnt > 0
            C[new] = num[new] / cnt[new, None]
        return C if self._layers_complete else None

    @cached_property
    def _layer_data(self):
        """Breadth-first layers of the interior valence-3 vertices (topology only): for each
        layer, the mask over ``uq`` of the quads that recover it from the previous layers, the
        bound on the rows' 1-norms, and whether every valence-3 vertex was reached."""
        kf = self.k
        with np.errstate(divide="ignore", invalid="ignore"):
            # ‖row‖₁ of the reverse: (k + 5)/|k − 3| interior, 3 crease, 1 fixed
            rn = np.where(self.gen, (kf + 5) / np.abs(kf - 3), np.where(self.crease, 3.0, 1.0))
        layers = []
        known = ~self.U
        qv, nb = self.qv[self.uq], self.nb_next[self.uq]
        while self.uq.size:
            sel = ~known[qv] & known[nb]
            if not sel.any():
                break
            cnt = np.bincount(qv[sel], minlength=self.nV)
            new = cnt > 0
            rsum = np.bincount(qv[sel], weights=6.0 + rn[nb[sel]], minlength=self.nV)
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


@dataclass(frozen=True, eq=False)
class Details:
    """Residual of a reverse subdivision, ``D = F − P̃ C``, per fine vertex (fine order).

    Attributes
    ----------
    vectors : (n_fine, 3) float64
        Global ``(x, y, z)`` offsets if ``frame == "global"``; else coordinates
        ``(tangent, bitangent, normal)`` in the frames of :func:`detail_frames` computed on the
        subdivided coarse mesh ``P̃ C``.
    frame : {"global", "local"}
    """

    vectors: np.ndarray
    frame: str = "global"

    def __post_init__(self):
        if self.frame not in DETAIL_FRAMES:
            raise ParameterError(f"frame must be one of {DETAIL_FRAMES}, got {self.frame!r}")
        vec = np.array(self.vectors, dtype=np.float64)
        if vec.ndim != 2 or vec.shape[1] != 3:
            raise ParameterError(f"details must have shape (n_fine, 3), got {vec.shape}")
        vec.setflags(write=False)
        object.__setattr__(self, "vectors", vec)

    def to_global(self, fine: Mesh, base) -> np.ndarray:
        """(n_fine, 3) global offsets, frames (if local) recomputed on ``base`` = ``P̃ C``.

        Parameters
        ----------
        fine : Mesh
            Fine topology (the fine mesh; only its faces are used).
        base : (n_fine, 3) float
            The subdivided coarse positions in fine order.
        """
        if self.frame == "global":
            return np.array(self.vectors)
        return to_global(self.vectors, detail_frames(fine, base))

    def norm(self) -> float:
        """Frobenius norm ``‖D‖`` (frame independent: the frames are orthonormal)."""
        return float(np.linalg.norm(self.vectors))


# ----------------------------------------------------------------------------- unsubdivide
class _Fail(Exception):
    """Internal: a candidate labeling failed on some components (with a face and a reason)."""

    def __init__(self, quad_bad: np.ndarray, reasons: list[tuple[np.ndarray, str]]):
        self.quad_bad = quad_bad
        self.reasons = reasons


def unsubdivide(mesh: Mesh, *, prefer: str = "auto", vertex_points=None, boundary: str = "edge") -> Unsubdivision:
    """Detect Catmull–Clark subdivision connectivity of an all-quad mesh.

    Parameters
    ----------
    mesh : Mesh
        Fine all-quad mesh (any number of components, boundaries; isolated vertices are kept
        as isolated coarse vertices).
    prefer : {"auto", "primal", "dual"}
        Where several labelings fit a component (always for a closed one: the dual base has
        the same Catmull–Clark connectivity; for torus grids also the shifted ones):
        ``"auto"`` picks the one whose exact reverse leaves the smallest details (ties: the
        order below). The candidates are ranked by that residual evaluated quad-locally on the
        edge and face points of a breadth-first ball (about 16k vertices in all) around each
        component's root, so only the winner is built (the estimate leaves out the vertex
        points' residuals, so candidates within a few per cent of each other may be ranked
        either way). The full exact reverses are compared instead where that estimate covers
        less than half of the points (interior valence 3 everywhere, e.g. the cube) and on
        meshes small enough that the ball is all of them. ``"primal"`` picks the one in which the component's lowest-numbered fine
        vertex is a vertex point (mr's and OpenSubdiv's fine order put vertex points first, so
        that is the original base of a mesh they subdivided); ``"dual"`` the one in which it
        is a face point. If the preferred one does not fit, the next fitting one in the order
        primal, dual, edge-swap is used.
    vertex_points : array_like of int, optional
        Fine vertices that must be vertex points (one per component is enough); overrides
        ``prefer`` for their components. Raises :class:`TopologyError` if no labeling fits.
    boundary : {"edge", "corner"}
        Boundary rule used for the ``"auto"`` comparison and stored ``subdivision``.

    Returns
    -------
    Unsubdivision

    Raises
    ------
    TopologyError
        Naming a face where subdivision connectivity fails (not all quads, odd cycle, an edge
        point not on one or two coarse faces, a face point on the boundary, a non-manifold
        coarse mesh, ...).
    """
    if prefer not in PREFER:
        raise ParameterError(f"prefer must be one of {PREFER}, got {prefer!r}")
    if boundary not in BOUNDARY_RULES:
        raise ParameterError(f"boundary must be one of {BOUNDARY_RULES}, got {boundary!r}")
    if not isinstance(mesh, Mesh):
        raise MeshError(f"unsubdivide needs an mr.Mesh, got {type(mesh).__name__}")
    if mesh.n_faces == 0:
        raise TopologyError("unsubdivide needs at least one face; the mesh has none")
    sizes = mesh.face_sizes
    if np.any(sizes != 4):
        f = int(np.flatnonzero(sizes != 4)[0])
        raise TopologyError(
            f"face {f} has {int(sizes[f])} vertices; a Catmull–Clark mesh is all quads, so this "
            f"mesh has no subdivision connectivity (subdivide it once, or remesh it)"
        )
    try:
        return _unsubdivide(mesh, prefer, vertex_points, boundary)
    except TopologyError:
        # Name the basic defect if there is one (checked only on failure: the fine mesh's edge
        # topology is not needed on the success path, where the quad-local checks imply both).
        mesh.require_manifold("unsubdivide")
        mesh.require_consistent_orientation("unsubdivide")
        raise


def _unsubdivide(mesh, prefer, vertex_points, boundary):
    n, m = mesh.n_vertices, mesh.n_faces
    Q = mesh.face_indices.reshape(m, 4)
    lab = _Labels(Q, n)
    cands = lab.candidate_table(prefer, vertex_points)  # (ncomp, 4, 2) preference order
    valid = lab.candidate_valid(cands)  # (ncomp, 4)
    # why candidates failed, as arrays (comp, x_is_lo, v_parity, face) per message; turned into
    # text only if a component ends up with no labeling
    reasons = [lab.bipartite_reasons(cands, valid)]

    def build_first(slot_choice):
        """Build with slot_choice per comp, demoting failing comps to their next valid slot."""
        choice = slot_choice.copy()
        for _ in range(4 * 2 + 1):
            none = ~valid[np.arange(lab.ncomp), choice]
            if np.any(none):
                return None, choice
            try:
                return _build(mesh, lab.QT, lab.roles(cands, choice), lab.vcomp, boundary), choice
            except _Fail as fail:
                bad_comp = np.zeros(lab.ncomp, bool)
                bad_comp[lab.vcomp[Q[fail.quad_bad, 0]]] = True
                for mask, msg in fail.reasons:
                    qs = np.flatnonzero(mask)
                    uc, first = np.unique(lab.vcomp[Q[qs, 0]], return_index=True)
                    cc_ = cands[uc, choice[uc]]
                    reasons.append((uc, cc_[:, 0], cc_[:, 1], qs[first], msg))
                bc = np.flatnonzero(bad_comp)
                valid[bc, choice[bc]] = False
                choice[bc] = _next_valid(valid[bc], choice[bc])
        return None, choice

    X = mesh.vertices
    full_eval = np.zeros(lab.ncomp, bool)
    if prefer == "auto":
        # Rank the fitting candidates of every component by a cheap, quad-local version of
        # the exact-reverse residual (no coarse mesh needed); reorder the preference table by
        # it, so the first candidate that builds is the best one. Components where that
        # estimate covers too little (interior valence-3 vertices everywhere, e.g. the cube)
        # get the full comparison below.
        est = np.full((lab.ncomp, 4), np.inf)
        low_cover = np.zeros((lab.ncomp, 4), bool)

        def score(comps, Qs, whole, at, Xs, cs):
            slots = [slot for slot in range(4) if (valid[:, slot] & comps).any()]  # ≤ 4 candidates
            if not slots:
                return
            rls = [lab.roles(cands, np.where(valid[:, slot], slot, np.argmax(valid, axis=1)), at=at)
                   for slot in slots]
            if at is not None:
                # the sample is small: score all candidates in one call on stacked copies of
                # it (component ids offset per candidate), not one call each
                S, ns, nc = len(slots), Xs.shape[0], lab.ncomp
                res = _estimate_scores(
                    np.concatenate([Qs + j * ns for j in range(S)]), np.tile(whole, S),
                    np.concatenate(rls), np.tile(Xs, (S, 1)),
                    np.concatenate([cs + j * nc for j in range(S)]), S * nc, boundary)
                res = [tuple(r[j * nc:(j + 1) * nc] for r in res) for j in range(S)]
            else:
                res = [_estimate_scores(Qs, whole, r, Xs, cs, lab.ncomp, boundary) for r in rls]
            for slot, (sc, cover, ok) in zip(slots, res):
                sel = valid[:, slot] & comps
                est[sel, slot] = np.where(ok[sel], sc[sel], np.inf)
                low_cover[sel, slot] = cover[sel] < 0.5
                # (a failing estimate only ranks the candidate last: the build names the face)

        def ranking():
            floor = est.min(axis=1)
            key = np.where(est <= floor[:, None] * (1 + 1e-6) + tol[:, None], -1.0, est)
            return np.where(valid, key, np.inf)

        # tie slack relative to the whole mesh (a flat sample may nearly tie); its extent from
        # every k-th vertex is close enough for a slack and costs 0.3 ms instead of 5 at 1M
        tol = 1e-24 * bbox_diagonal(X[::max(1, n // 65536)])**2 * lab.comp_size
        Qs, sv, whole = lab.sample_quads()
        score(np.ones(lab.ncomp, bool), Qs, whole, sv, X[sv], lab.vcomp[sv])
        rank_key = ranking()
        # Several candidates tied on a sample that is not the whole component (a flat, regular
        # region fits every labeling): score those components on all their quads.
        tied = (rank_key == -1).sum(axis=1) >= 2
        partial = np.bincount(lab.vcomp[sv], minlength=lab.ncomp) < lab.comp_size
        if np.any(tied & partial):
            score(tied & partial, Q, np.ones(n, bool), None, X, lab.vcomp)
            rank_key = ranking()
        # The full comparison (the exact reverse of every fitting candidate) decides where the
        # estimate covers too little, and on small meshes, where the sample was the whole mesh
        # and building is cheap: the estimate leaves out the vertex points' residuals and can
        # misrank candidates within a few per cent (found by fuzzing small noisy meshes).
        small = Qs.shape[0] == m
        full_eval = ((low_cover & valid).any(axis=1) | small) & (valid.sum(axis=1) > 1)
        perm = np.argsort(rank_key, axis=1, kind="stable")
        rows = np.arange(lab.ncomp)[:, None]
        cands = cands[rows, perm]
        valid = valid[rows, perm]
    first_valid = _next_valid(valid, np.full(lab.ncomp, -1))
    if np.any(first_valid < 0):
        _raise_no_labeling(lab, np.flatnonzero(first_valid < 0)[0], reasons)
    res, choice = build_first(first_valid)
    if res is None:
        c = int(np.flatnonzero(~valid[np.arange(lab.ncomp), np.clip(choice, 0, 3)] | (choice < 0))[0])
        _raise_no_labeling(lab, c, reasons)
    if not full_eval.any():
        return _finish(res, lab, cands, choice)

    # Full comparison (only components flagged above): score every other fitting candidate by
    # the details of its exact reverse.
    scores = np.full((lab.ncomp, 4), np.inf)
    built = {tuple(choice.tolist()): res}
    scores[np.arange(lab.ncomp), choice] = _component_scores(res, X, lab)
    tried = np.zeros((lab.ncomp, 4), bool)
    tried[np.arange(lab.ncomp), choice] = True
    for _ in range(3):
        pending = valid & ~tried & full_eval[:, None]
        has = pending.any(axis=1)
        if not has.any():
            break
        alt = choice.copy()
        alt[has] = np.argmax(pending[has], axis=1)
        tried[np.flatnonzero(has), alt[has]] = True
        res_alt, alt2 = build_first(alt)
        if res_alt is None:
            continue
        ok = valid[np.arange(lab.ncomp), alt2]
        sc = _component_scores(res_alt, X, lab)
        sel = ok & has & (alt2 == alt)
        scores[np.flatnonzero(sel), alt2[sel]] = sc[sel]
        built[tuple(alt2.tolist())] = res_alt
    # smallest details; a later slot must win by a clear margin (ties -> preference order)
    floor = scores.min(axis=1)
    tol = 1e-24 * mesh.bbox_diagonal**2 * lab.comp_size
    slack = scores <= floor[:, None] * (1 + 1e-6) + tol[:, None]
    best = np.where(full_eval, np.argmax(slack, axis=1), choice)
    key = tuple(best.tolist())
    if key in built:
        return _finish(built[key], lab, cands, best)
    res_best, best2 = build_first(best)
    if res_best is None or np.any(best2 != best):  # cannot happen: every slot was built once
        return _finish(res, lab, cands, choice)
    return _finish(res_best, lab, cands, best)


def _interior_weights(k, gen):
    """Weights of the interior vertex rule's inverse, ``v = a v' + b Σ e'_j + c Σ f'_j``:
    ``a = k/(k−3)``, ``b = −4/(k(k−3))``, ``c = 1/(k(k−3))`` where ``gen`` (interior, k ≠ 3),
    else 0 (docs/design.md §6: eliminate ``Σ v_j = 4 Σ e'_j − k v − 2 Σ f'_j`` from the vertex rule).
    """
    kf = np.where(gen, np.asarray(k, dtype=np.float64), 4.0)  # (4: any value away from 0 and 3)
    d = kf * (kf - 3.0)
    return np.where(gen, kf / (kf - 3.0), 0.0), np.where(gen, -4.0 / d, 0.0), np.where(gen, 1.0 / d, 0.0)


def _rotate_quads(Q, roles):
    """Rotate every quad so that its vertex-point corner comes first: (v, e1, f, e2)."""
    R = roles[Q]
    off = np.flatnonzero(R[:, 0] != 0)  # quads not starting at their vertex point
    if off.size == 0:  # e.g. every mesh mr's CatmullClark wrote
        return Q
    Ro = R[off]
    s = np.where(Ro[:, 1] == 0, 1, np.where(Ro[:, 2] == 0, 2, 3))
    out = Q.copy()
    for sh in (1, 2, 3):  # one column permutation per shift
        rows = off[s == sh]
        out[rows] = Q[rows][:, [sh, (sh + 1) % 4, (sh + 2) % 4, (sh + 3) % 4]]
    return out


def _estimate_scores(Q, whole, roles, X, comp, ncomp, boundary):
    """Quad-local exact-reverse residual of one labeling, per component, on a sample of quads.

    The direct reverse rules (interior k ≠ 3, boundary, corner) need only sums over the quads
    at a vertex point, and the residual at an edge point, ``4e' − Σ (v_q + f'_q)``, or a face
    point, ``f' − mean v_q``, only the quads around it; both are scatter-adds over the quads.
    ``Q`` is a breadth-first ball of quads per component (:meth:`_Labels.sample_quads`);
    only points whose quads all lie in it (``whole``) are used, and points next to an
    interior valence-3 vertex are left out (``cover`` is the fraction of E/F points tested).

    Returns
    -------
    score : (ncomp,) Σ |residual|² ; cover : (ncomp,) fraction of E/F points tested ;
    ok : (ncomp,) False where the edge-point counts already rule the labeling out.
    """
    n = roles.size
    Qr = _rotate_quads(Q, roles)
    v, e1, f, e2 = np.ascontiguousarray(Qr.T)
    cnt1 = np.bincount(e1, minlength=n)
    cnt2 = np.bincount(e2, minlength=n)
    bad_e = (roles == 1) & whole & ((cnt1 != cnt2) | (cnt1 < 1) | (cnt1 > 2))
    bad_q = bad_e[e1] | bad_e[e2] | (roles[Qr] != np.array([0, 1, 2, 1], np.int8)).any(axis=1)
    ok = np.bincount(comp[v], weights=bad_q, minlength=ncomp) == 0
    bE = cnt1 == 1
    nq = np.bincount(v, minlength=n).astype(np.float64)
    b1, b2 = bE[e1], bE[e2]
    vb = np.bincount(v, weights=b1 | b2, minlength=n) > 0
    k = np.where(vb, nq + 1, nq)
    fixed = (roles == 0) & vb & (nq == 1) if boundary == "corner" else np.zeros(n, bool)
    crease = (roles == 0) & vb & ~fixed
    gen = (roles == 0) & ~vb & (nq > 0) & (k != 3)
    # an edge point cut by the sample looks like a boundary edge: its vertex points are unknown
    cut_q = ~whole[e1] | ~whole[e2]
    known = (fixed | crease | gen | ((roles == 0) & (nq == 0))) & whole
    known &= np.bincount(v, weights=cut_q, minlength=n) == 0
    # coordinates as rows (3, n): the per-coordinate bincounts then read contiguous arrays
    XT = np.ascontiguousarray(X.T)
    C = np.empty_like(XT)
    a, be, bf = _interior_weights(k, gen)
    Xe1, Xf, Xe2 = XT[:, e1], XT[:, f], XT[:, e2]
    for d in range(3):
        se = np.bincount(v, weights=Xe1[d], minlength=n)
        sf = np.bincount(v, weights=Xf[d], minlength=n)
        sb = np.bincount(v, weights=np.where(b1, Xe1[d], 0.0) + np.where(b2, Xe2[d], 0.0), minlength=n)
        C[d] = np.where(gen, a * XT[d] + be * se + bf * sf, np.where(crease, 2 * XT[d] - 0.5 * sb, XT[d]))
    unk = (roles == 0) & ~known
    unk_q = unk[v].astype(np.float64)
    Cv = C[:, v]
    res2 = np.zeros(n)
    # face points
    cntF = np.bincount(f, minlength=n).astype(np.float64)
    tf = (roles == 2) & whole & (np.bincount(f, weights=unk_q, minlength=n) == 0) & (cntF > 0)
    # edge points (interior: 4e' − Σ(v + f'); boundary: 2e' − Σ v over both quads)
    te = (roles == 1) & whole & (np.bincount(e1, weights=unk_q, minlength=n) + np.bincount(e2, weights=unk_q, minlength=n) == 0)
    inv_cnt = 1.0 / np.maximum(cntF, 1)
    for d in range(3):
        rf = XT[d] - np.bincount(f, weights=Cv[d], minlength=n) * inv_cnt
        s1 = np.bincount(e1, weights=Cv[d] + Xf[d], minlength=n)
        s2 = np.bincount(e1, weights=Cv[d], minlength=n) + np.bincount(e2, weights=Cv[d], minlength=n)
        re = np.where(bE, 2 * XT[d] - s2, 4 * XT[d] - s1) / 4.0
        res2 += np.where(tf, rf * rf, 0.0) + np.where(te, re * re, 0.0)
    # (float even for an empty sample, where bincount would return integers)
    score = np.bincount(comp, weights=res2, minlength=ncomp).astype(np.float64)
    tested = np.bincount(comp, weights=(tf | te), minlength=ncomp).astype(np.float64)
    total = np.bincount(comp, weights=(roles != 0) & whole, minlength=ncomp).astype(np.float64)
    cover = np.divide(tested, total, out=np.ones_like(tested), where=total > 0)
    return score, cover, ok


def _next_valid(valid_rows, after):
    """First valid slot strictly after ``after`` per row, else the first valid one, else −1."""
    k = valid_rows.shape[1]
    idx = np.arange(k)
    later = valid_rows & (idx[None, :] > after[:, None])
    out = np.where(later.any(1), np.argmax(later, 1), np.where(valid_rows.any(1), np.argmax(valid_rows, 1), -1))
    return out.astype(np.int64)


def _raise_no_labeling(lab, comp, reasons):
    comp = int(comp)
    items = []
    for cs, xs, vs, fs, msg in reasons:  # a handful of failure kinds
        for i in np.flatnonzero(cs == comp)[:4].tolist():
            nm = lab.cand_name(comp, (xs[i], vs[i]))
            items.append(({"primal": 0, "dual": 1}.get(nm, 2), int(fs[i]), msg, nm))
    items.sort()
    if items:
        s, f, msg, nm = items[0]
        seen, parts = {nm}, []
        for _, f2, m2, n2 in items[1:]:  # the first reason of every other labeling
            if n2 not in seen:
                seen.add(n2)
                parts.append(f"as {n2}: face {f2}: {m2}")
        others = "; ".join(parts)
        raise TopologyError(
            f"no Catmull–Clark subdivision connectivity (labeling as {nm}): face {f}: {msg}"
            + (f" (other labelings fail too: {others})" if others else "")
        )
    raise TopologyError(f"no Catmull–Clark labeling fits the component of fine vertex {int(lab.lowest[comp])}")


def _finish(res, lab, cands, choice):
    # name the chosen labeling by the role it gives the component's lowest fine vertex
    role_low = res.roles[lab.lowest]
    res.labeling = np.array(["primal", "edge-swap", "dual"])[role_low]
    res.component = lab.vcomp.copy()
    return res


class _Labels:
    """Colourings of the fine vertex graph shared by all candidate labelings."""

    def __init__(self, Q, n):
        m = Q.shape[0]
        self.Q, self.n = Q, n
        # Diagonal graph: both diagonals of every quad.
        # (int32 indices and float64 data are what csgraph works in: no conversion copies)
        # (corners as contiguous rows: strided columns of Q gather several times slower)
        # (int32 when the ids fit: half the memory traffic of every gather and scatter, and
        # the index type csgraph and scipy.sparse work in)
        idx = np.int32 if max(n, 4 * m) < 2**31 - 1 else np.int64
        self.QT = QT = Q.T.astype(idx, order="C")
        r = QT.reshape(-1)
        c = QT[[2, 3, 0, 1]].reshape(-1)
        G = sp.coo_array((np.ones(r.size, np.int8), (r, c)), shape=(n, n))
        # A breadth-first search reads only the rows' column lists, in any order and with
        # repeats, so skip the canonicalisation (sorting every row, summing duplicates)
        # that tocsr() would otherwise do: the flag is set on this temporary COO only.
        G.has_canonical_format = True
        G = G.tocsr()
        # csgraph works on float64 weights and takes explicit zeros as edges: untouched
        # calloc'd zeros cost nothing (a float copy of the int8 data would)
        G = sp.csr_array((np.zeros(G.nnz), G.indices, G.indptr), shape=(n, n))
        k, self.dlab, par, droot, self.balls = _diagonal_bfs(G, n)
        # The quad's two corner classes must be different diagonal components, and every
        # diagonal component must face exactly one other (E faces V∪F): the 2-colouring.
        la, lb = self.dlab[QT[0]], self.dlab[QT[1]]
        same = la == lb
        if np.any(same):
            f = int(np.flatnonzero(same)[0])
            raise TopologyError(
                f"no Catmull–Clark subdivision connectivity: face {f}: adjacent corners "
                f"{int(Q[f, 0])} and {int(Q[f, 1])} are joined by a path of quad diagonals, so the "
                f"vertex graph has an odd cycle and cannot be split into edge points and "
                f"vertex/face points"
            )
        if k == 2:  # (one mesh component: its corners alternate, checked just above)
            partner = np.array([1, 0])
            bad = np.zeros(0, bool)
        else:
            partner = np.full(k, -1, np.int64)
            partner[la] = lb
            partner[lb] = la
            bad = (partner[la] != lb) | (partner[lb] != la)
        if np.any(bad):
            f = int(np.flatnonzero(bad)[0])
            raise TopologyError(
                f"no Catmull–Clark subdivision connectivity: face {f}: the vertex graph has an odd "
                f"cycle through this face (its 2-colouring into edge points and vertex/face points "
                f"fails)"
            )
        lo = np.where(partner >= 0, np.minimum(np.arange(k), partner), np.arange(k))
        ulo, comp_of_d = np.unique(lo, return_inverse=True)
        self.ncomp = ulo.size
        self.comp_of_d = comp_of_d
        self.is_lo_d = np.arange(k) == lo  # the lower-numbered of the two classes
        self.vcomp = comp_of_d[self.dlab]
        self.vis_lo = self.is_lo_d[self.dlab]
        self.degree = np.diff(G.indptr)  # quads per vertex (one diagonal per quad corner)
        isolated = self.degree == 0  # in no quad: no diagonals
        self.isolated = isolated
        self.comp_isolated = np.zeros(self.ncomp, bool)
        self.comp_isolated[self.vcomp[isolated]] = True
        self.par = par
        # A diagonal component is bipartite if no diagonal joins equal parities.
        bad02 = par[QT[0]] == par[QT[2]]
        bad13 = par[QT[1]] == par[QT[3]]
        self.d_bad_face = np.full(k, m, np.int64)
        np.minimum.at(self.d_bad_face, self.dlab[QT[0][bad02]], np.flatnonzero(bad02))
        np.minimum.at(self.d_bad_face, self.dlab[QT[1][bad13]], np.flatnonzero(bad13))
        self.m = m
        self.comp_size = np.bincount(comp_of_d, weights=np.bincount(self.dlab, minlength=k), minlength=self.ncomp)
        # every root is the lowest vertex of its diagonal component (_diagonal_bfs)
        self.lowest = np.full(self.ncomp, n, np.int64)
        np.minimum.at(self.lowest, comp_of_d, droot)
        # the two diagonal components of each mesh component
        self.d_of = np.full((self.ncomp, 2), -1, np.int64)  # [lo class, hi class]
        self.d_of[comp_of_d, (~self.is_lo_d).astype(np.int64)] = np.arange(k)

    def candidate_table(self, prefer, vertex_points):
        """(ncomp, 4, 2) candidates (x_is_lo, v_parity) in preference order."""
        u = self.lowest
        xu = self.vis_lo[u].astype(np.int64)
        pu = self.par[u].astype(np.int64)
        primal = np.stack([xu, pu], 1)
        dual = np.stack([xu, 1 - pu], 1)
        sw0 = np.stack([1 - xu, np.zeros_like(xu)], 1)
        sw1 = np.stack([1 - xu, np.ones_like(xu)], 1)
        order = [primal, dual, sw0, sw1] if prefer != "dual" else [dual, primal, sw0, sw1]
        cands = np.stack(order, 1)
        self.forced = np.zeros(self.ncomp, bool)
        self.prefer = prefer
        if vertex_points is not None and np.size(vertex_points) == 0:
            vertex_points = None  # nothing forced
        if vertex_points is not None:
            raw = np.asarray(vertex_points)
            if raw.dtype.kind not in "iu" and not (raw.dtype == object and all(
                    isinstance(x, (int, np.integer)) and not isinstance(x, bool) for x in raw.reshape(-1))):
                raise ParameterError(f"vertex_points must be integer fine vertex ids, got an array of dtype {raw.dtype}")
            vp = np.unique(raw.astype(np.int64).reshape(-1))
            if vp.size and (vp.min() < 0 or vp.max() >= self.n):
                raise ParameterError(f"vertex_points must be fine vertex indices in 0..{self.n - 1}")
            cw = self.vcomp[vp]
            want = np.stack([self.vis_lo[vp].astype(np.int64), self.par[vp].astype(np.int64)], 1)
            # two vertex points in the same component must agree
            uc, first = np.unique(cw, return_index=True)
            agree = np.all(want == want[first][np.searchsorted(uc, cw)], axis=1)
            if not np.all(agree):
                v = int(vp[np.flatnonzero(~agree)[0]])
                raise TopologyError(
                    f"vertex_points: fine vertex {v} cannot be a vertex point together with "
                    f"{int(vp[first][np.searchsorted(uc, self.vcomp[v])])} (same component, "
                    f"different classes)"
                )
            cands[uc] = want[first][:, None, :]
            cands[uc, 1:] = -1  # only the forced candidate
            self.forced[uc] = True
        return cands

    def sample_quads(self, size=16384):
        """Quads of a breadth-first ball around every component's root (for estimates).

        A prefix of each BFS order (one per diagonal component; with the super-root search, a
        prefix of its single order, which visits every root first and grows all balls
        together) is a ball around the root. Returns the quads with all corners in the ball
        (relabelled to the ball's vertices), the ball's vertices ``sv`` (ns,) and the (ns,)
        mask of those whose quads all made it.
        """
        Q, n = self.Q, self.n
        K = int(min(n, max(size, 256 * self.ncomp)))
        QT = self.QT
        if K >= n:  # small mesh: all of it
            Qs = Q
        else:
            inball = np.zeros(n, bool)
            for order in self.balls:  # one BFS order per run (at most a handful)
                inball[order[: max(K // len(self.balls), 1)]] = True
            # quads with a diagonal in the ball (the balls of the two classes of a component
            # grow from different roots and need not overlap): such a quad has corner 0 or 1
            # in the ball, so test the diagonals only on those
            cand = np.flatnonzero(inball[QT[0]] | inball[QT[1]])
            c = QT[:, cand]
            Qs = Q[cand[(inball[c[0]] & inball[c[2]]) | (inball[c[1]] & inball[c[3]])]]
        # relabel the ball's vertices 0..ns-1 so the estimates cost O(ball), not O(n)
        sv, local = np.unique(Qs, return_inverse=True)
        degs = np.bincount(local.reshape(-1), minlength=sv.size)
        whole = self.degree[sv] == degs  # every quad of the vertex is in the sample
        return local.reshape(Qs.shape), sv, whole

    def cand_name(self, comp, cand):
        u = self.lowest[comp]
        if int(self.vis_lo[u]) != int(cand[0]):
            return "edge-swap"
        return "primal" if int(self.par[u]) == int(cand[1]) else "dual"

    def candidate_valid(self, cands):
        xo = cands[:, :, 0]
        okslot = xo >= 0
        # the V∪F class of the candidate must be 2-colourable along diagonals
        cls = np.where(xo == 1, 0, 1)  # column of d_of: lo class is column 0
        d = self.d_of[np.arange(self.ncomp)[:, None], np.clip(cls, 0, 1)]
        ok = okslot & (d >= 0)
        dd = np.where(d >= 0, d, 0)
        ok &= self.d_bad_face[dd] >= self.m
        # isolated vertices: the (single) primal slot only
        iso = self.comp_isolated
        ok[iso] = False
        ok[iso, 0] = True
        return ok

    def bipartite_reasons(self, cands, valid):
        """Candidates whose V∪F class is not 2-colourable, as (comps, x, vpar, faces, msg)."""
        xo = cands[:, :, 0]
        cls = np.where(xo == 1, 0, 1)
        d = self.d_of[np.arange(self.ncomp)[:, None], np.clip(cls, 0, 1)]
        cs, ss = np.nonzero(~valid & (xo >= 0) & (d >= 0))
        f = self.d_bad_face[d[cs, ss]]
        keep = f < self.m
        cs, ss = cs[keep], ss[keep]
        return (cs, cands[cs, ss, 0], cands[cs, ss, 1], f[keep],
                "the vertex/face-point class is not 2-colourable along quad diagonals")

    def roles(self, cands, choice, at=None):
        """(n,) int8 roles of the chosen candidates (or only at the vertices ``at``)."""
        c = cands[np.arange(self.ncomp), choice]  # (ncomp, 2)
        sel = slice(None) if at is None else at
        vc = self.vcomp[sel]
        x = c[vc, 0].astype(bool)
        vp = c[vc, 1]
        nonE = self.vis_lo[sel] == x
        roles = np.where(nonE, np.where(self.par[sel] == vp, 0, 2), 1).astype(np.int8)
        roles[self.isolated[sel]] = 0
        return roles


def _bfs_parity(order, pred, par, offset=0, max_levels=4096):
    """Depth parity of a breadth-first order, written into ``par[order]`` (root: ``offset``).

    In BFS order the position of a vertex's parent never decreases, so the levels are
    consecutive runs found by one ``searchsorted`` each (a loop over levels, not vertices).
    Very deep trees (more than ``max_levels``) use pointer jumping over the parents instead.

    Returns False if the tree was too deep (``par`` untouched).
    """
    m = order.size
    pos = np.empty(pred.size, np.int64)
    pos[order] = np.arange(m)
    pp = pos[pred[order[1:]]]  # parent position of order[1:], non-decreasing
    starts = [0, 1]
    while starts[-1] < m:
        if len(starts) > max_levels:
            return False
        starts.append(1 + int(np.searchsorted(pp, starts[-1], side="left")))
    starts = np.asarray(starts)
    lev = np.repeat((np.arange(starts.size - 1) + offset) & 1, np.diff(starts)).astype(np.int8)
    par[order] = lev
    return True


def _jump_parity(p, roots, n):
    """Depth parity below ``roots`` by pointer jumping over the parents ``p`` (log depth rounds)."""
    par = np.ones(n, np.int8)
    par[roots] = 0
    while True:
        pp = p[p]
        if np.array_equal(pp, p):
            return par
        par = par ^ par[p]
        p = pp


def _diagonal_bfs(G, n, max_runs=4):
    """Components, depth parities and roots of the diagonal graph.

    Fast path: a single-source breadth-first search per component, from its lowest vertex
    (a mesh component has two diagonal components, so a connected mesh takes two runs). With
    more than ``max_runs`` components, the components come from ``connected_components`` and
    one BFS from a super-root joined to every component's root grows all trees at once.

    Returns
    -------
    k : int, dlab : (n,) component labels, par : (n,) int8 depth parity in the BFS tree of its
    component (roots 0), roots : (k,) the root (lowest vertex) of each component, balls : list
    of BFS orders (for samples).
    """
    dlab = np.full(n, -1, np.int32 if n < 2**31 else np.int64)
    par = np.zeros(n, np.int8)
    p = None
    roots, balls = [], []
    nxt = 0
    for run in range(max_runs):
        order, pred = csgraph.breadth_first_order(G, nxt, directed=True, return_predecessors=True)
        dlab[order] = run
        if not _bfs_parity(order, pred, par):
            if p is None:
                p = np.arange(n, dtype=np.int64)
            p[order[1:]] = pred[order[1:]]
            par[order] = _jump_parity(p, np.array([nxt]), n)[order]
        roots.append(nxt)
        balls.append(order)
        rest = np.flatnonzero(dlab < 0)
        if rest.size == 0:
            return run + 1, dlab, par, np.array(roots, np.int64), balls
        nxt = int(rest[0])
    k, dl = csgraph.connected_components(G, directed=True, connection="weak")
    dlab = dl.astype(np.int64)
    droot = np.full(k, n, np.int64)
    np.minimum.at(droot, dlab, np.arange(n, dtype=np.int64))
    Gc = G.tocoo()
    rr = np.concatenate([Gc.row, np.full(k, n), droot])
    cc = np.concatenate([Gc.col, droot, np.full(k, n)])
    Ga = sp.csr_array((np.ones(rr.size), (rr, cc)), shape=(n + 1, n + 1))
    order, pred = csgraph.breadth_first_order(Ga, n, directed=True, return_predecessors=True)
    par_all = np.zeros(n + 1, np.int8)
    if _bfs_parity(order, pred, par_all, offset=1):  # the super-root is level 0: roots get 0
        par = par_all[:n]
    else:
        p = pred[:n].astype(np.int64)
        p[droot] = droot
        par = _jump_parity(p, droot, n)
    return k, dlab, par, droot, [order[1:]]


def _build(mesh, QT, roles, vcomp, boundary):
    """Coarse mesh for one labeling (``QT`` (4, m): the fine quads' corners as rows); raises
    _Fail with the failing quads.

    Everything is checked on the fine quads (no fine or coarse edge topology): every edge
    point is the ``e1`` of one quad and the ``e2`` of one quad on each of its one or two
    coarse faces, the quads around a face point close one consistently oriented fan, a
    coarse face repeats no vertex, the two faces of a coarse edge traverse it in opposite
    directions, no two edge points join the same two coarse vertices, and the quads around a
    vertex point form one fan (no bowtie). Together these make the coarse mesh manifold,
    consistently oriented and its edges the edge points one to one.
    """
    n = mesh.n_vertices
    m = QT.shape[1]
    qi = QT.dtype  # quad ids in the corners' int type (int32 when they fit: half the traffic)
    ar = np.arange(m, dtype=qi)
    off = np.flatnonzero(roles[QT[0]] != 0)  # quads not starting at their vertex point
    if off.size:  # (none in a mesh mr's CatmullClark wrote)
        QT = QT.copy()
        QT[:, off] = _rotate_quads(QT[:, off].T, roles).T
    v, e1, f, e2 = QT
    # (the colourings already make every quad (V, E, F, E): E alternates with V∪F, and V/F
    # parities differ along every V∪F diagonal, which candidate_valid checked)
    cnt1 = np.bincount(e1, minlength=n)
    cnt2 = np.bincount(e2, minlength=n)
    cntF = np.bincount(f, minlength=n)
    is_e = roles == 1
    bad_e = is_e & ((cnt1 != cnt2) | (cnt1 < 1) | (cnt1 > 2))
    bad_fp = (roles == 2) & (cntF < 3)
    if bad_e.any() or bad_fp.any():  # (per-quad masks only on failure)
        q_bad_e, q_bad_f = bad_e[e1] | bad_e[e2], bad_fp[f]
        raise _Fail(q_bad_e | q_bad_f, [
            (q_bad_e, "an edge point here does not lie on one or two coarse faces (it needs 2 or 4 quads, half of them on each side)"),
            (q_bad_f, "its face point has fewer than 3 quads (a coarse face needs 3 or more vertices)"),
        ])
    # Per edge point p: its e1-quads x1 ≤ x2 and e2-quads y1 ≤ y2 (one each on the boundary,
    # where x1 = x2). Around a face point, the quad after x is the e2-quad of x's e1 on the
    # same face, so matching p's e1- and e2-quads by face gives every quad its successor.
    qa1 = np.full(n, m, qi)
    np.minimum.at(qa1, e1, ar)
    qb1 = np.full(n, -1, qi)
    np.maximum.at(qb1, e1, ar)
    qa2 = np.full(n, m, qi)
    np.minimum.at(qa2, e2, ar)
    qb2 = np.full(n, -1, qi)
    np.maximum.at(qb2, e2, ar)
    ept = np.flatnonzero(is_e)
    x1, x2, y1, y2 = qa1[ept], qb1[ept], qa2[ept], qb2[ept]
    inner = x1 != x2  # two faces: an interior coarse edge
    fx1, fx2, fy1, fy2 = f[x1], f[x2], f[y1], f[y2]
    straight = (fy1 == fx1) & (fy2 == fx2)
    crossed = (fy1 == fx2) & (fy2 == fx1)
    # (both at once only if both e1-quads are on one face: that face would use p twice)
    ok = np.where(inner, straight ^ crossed, fy1 == fx1)
    if not ok.all():
        bad = np.zeros(m, bool)
        bad[x1[~ok]] = bad[x2[~ok]] = True
        raise _Fail(bad, [(bad, "the quads around its face point do not close a consistently oriented fan (a face point on the boundary, or flipped quads)")])
    s1 = np.where(straight | ~inner, y1, y2)  # successor of x1 (same face)
    s2 = np.where(straight, y2, y1)  # successor of x2 (interior edges)
    succ = np.empty(m, qi)
    succ[x1] = s1
    xi, si = x2[inner], s2[inner]
    succ[xi] = si
    # (succ is a bijection: every quad is the e1-quad and the e2-quad of exactly one point)
    is_v = roles == 0
    is_f = roles == 2
    vpts = np.flatnonzero(is_v)
    fpts = np.flatnonzero(is_f)
    nV, nF = vpts.size, fpts.size
    # coarse index of each vertex / face point (read only there), int32 like the corners
    vid = np.empty(n, qi)
    vid[vpts] = np.arange(nV)
    fid = np.empty(n, qi)
    fid[fpts] = np.arange(nF)
    sizes = cntF[fpts]
    offsets = np.zeros(nF + 1, np.int64)
    np.cumsum(sizes, out=offsets[1:])
    qv, qf = vid[v], fid[f]
    # Walk around all face points at once from their lowest quads, writing the coarse faces'
    # corners in order: one round per corner (as many as the largest face), the faces that
    # are done dropping out. A face point whose walk closes before all its quads are seen
    # has two fans.
    first = np.full(nF, m, qi)
    np.minimum.at(first, qf, ar)
    pos = np.empty(m, np.int64)  # coarse corner of every quad
    face_indices = np.empty(m, np.int64)
    act, cur, at, left = np.arange(nF), first, offsets[:-1].copy(), sizes.copy()
    short = []
    for _ in range(int(sizes.max(initial=0))):  # (succ stays on the face: ≤ k rounds)
        if not act.size:
            break
        pos[cur] = at
        face_indices[at] = qv[cur]
        cur, at, left = succ[cur], at + 1, left - 1
        back = cur == first[act]
        short.append(act[back & (left > 0)])
        keep = ~back
        act, cur, at, left = act[keep], cur[keep], at[keep], left[keep]
    short.append(act)  # (empty: succ stays on its face and is injective, so every walk closes)
    short = np.concatenate(short)
    if short.size:
        bad_face = np.zeros(nF, bool)
        bad_face[short] = True
        q_bad = bad_face[qf]
        raise _Fail(q_bad, [(q_bad, "the quads around its face point form more than one fan (non-manifold)")])
    nb = qv[succ]  # the coarse vertex at the other end of e1
    dupq = _repeated_corners(qv, nb, succ, qf, sizes)
    if np.any(dupq):
        bad_face = np.zeros(nF, bool)
        bad_face[qf[dupq]] = True
        dup = bad_face[qf]
        raise _Fail(dup, [(dup, "its coarse face would use the same vertex twice")])
    # The coarse mesh must be manifold and its edges must be the edge points one to one; all
    # checked on the fine quads (no coarse edge topology: that is built only when asked for).
    a, b = qv[x1], nb[x1]  # the coarse edge of each edge point, as its first e1-quad runs it
    # the two faces of an interior edge traverse it in opposite directions
    flip = inner & ~((qv[x2] == b) & (nb[x2] == a))
    if np.any(flip):
        bad = np.zeros(m, bool)
        bad[x1[flip]] = bad[x2[flip]] = True
        raise _Fail(bad, [(bad, "its edge point's two coarse faces do not traverse the coarse edge in opposite directions (inconsistent orientation or a doubled face)")])
    key = np.minimum(a, b).astype(np.int64) * max(nV, 1) + np.maximum(a, b)
    order = np.argsort(key)
    ks = key[order]
    dd = np.flatnonzero(ks[1:] == ks[:-1])
    if dd.size:
        bad = np.zeros(m, bool)
        for j in (order[dd], order[dd + 1]):
            bad[x1[j]] = True
        raise _Fail(bad, [(bad, "two edge points join the same two coarse vertices (the coarse mesh would have a doubled edge with more than two faces)")])
    # one fan per vertex point: rotate around v from quad q across its e2 to the other
    # e1-quad of that edge point (the first is on q's own face): y = s1 goes to
    # x2, y = s2 to x1. The rotation is injective and splits each vertex's quads into its
    # fans (cycles, or chains from a quad with a boundary e1 to one with a boundary e2); the
    # coarse mesh is manifold at v iff the fan through one quad of v has all nq[v] of them.
    rot = np.full(m, -1, qi)
    rot[s1[inner]] = xi
    rot[si] = x1[inner]
    nq = np.bincount(qv, minlength=nV)
    bad_v = _fan_lengths(rot, qv, nq, x1[~inner]) != nq
    if np.any(bad_v):
        bad = bad_v[qv]
        raise _Fail(bad, [(bad, "the coarse mesh would have a non-manifold ('bowtie') vertex")])
    coarse = Mesh.from_flat(mesh.vertices[vpts], face_indices, offsets, validate=False)
    if nV + ept.size + nF != n:  # cannot happen after the checks above (every vertex has a role)
        bad = np.ones(m, bool)
        raise _Fail(bad, [(bad, "the fine vertices do not split into vertex, edge and face points")])
    return Unsubdivision(
        fine=mesh, coarse=coarse, roles=roles, vertex_of=vpts, face_point=fpts, component=vcomp,
        labeling=np.array([]), boundary=boundary, corners=QT, corner=pos,
        tables=dict(qv=qv, qf=qf, nb_next=nb, succ=succ, rot=rot, quads_per_vertex=nq,
                    edge_points=ept, edge_quad_1=x1, edge_quad_2=x2, edge_ends=(a, b),
                    boundary_e1_quads=x1[~inner], boundary_e2_quads=y1[~inner],
                    boundary_e2_prev=a[~inner]),
    )


def _repeated_corners(qv, nb, succ, qf, face_sizes, max_shift=4):
    """(m,) bool, True at one or more corners of every face that uses a vertex twice.

    ``qv`` (m,) the corner's vertex, ``nb`` = ``qv[succ]``, ``succ`` (m,) the next corner of
    its face, ``qf`` its face, ``face_sizes`` (nF,). Compares every corner with the ones
    1 .. k // 2 ahead, which covers every pair of a k-gon (a few gathers for the usual small
    faces); faces larger than ``2 · max_shift`` sort their (face, vertex) pairs instead.
    """
    kmax = int(face_sizes.max(initial=0))
    uniform = kmax <= 2 * max_shift and int(face_sizes.min(initial=0)) == kmax  # no masks needed
    size = None if uniform else face_sizes[qf]
    dup = nb == qv
    nxt = succ
    for sh in range(2, min(kmax, 2 * max_shift) // 2 + 1):
        nxt = succ[nxt]
        same = qv[nxt] == qv
        dup |= same if uniform else same & (2 * sh <= size)
    if uniform:
        return dup
    big = np.flatnonzero(size > 2 * max_shift)
    if big.size:
        dup[big] = False  # (their shifts stopped short) sort their (face, vertex) pairs
        key = qf[big].astype(np.int64) * (int(qv.max()) + 1) + qv[big]
        ks = np.sort(key)
        dup[big[np.isin(key, ks[1:][ks[1:] == ks[:-1]])]] = True
    return dup


def _fan_lengths(rot, qv, nq, chain_starts, max_steps=256):
    """(nV,) number of quads in the fan through one quad of every coarse vertex.

    ``rot`` (m,) is the rotation to the next quad around the same vertex (−1 at the end of
    a boundary chain), ``chain_starts`` the quads whose e1 is a boundary edge point (where a
    chain starts). Walks all vertices at once, one step per round, dropping a vertex when
    its walk closes its cycle or ends its chain, so the work is one gather per quad and the
    rounds are as many as the largest fan; beyond ``max_steps`` rounds the remaining
    vertices are counted by connected components of the rotation links instead.
    """
    nV, m = nq.size, rot.size
    start = np.full(nV, -1, np.int64)
    start[qv] = np.arange(m)  # any quad of the vertex (for a cycle)
    starts_per_v = np.bincount(qv[chain_starts], minlength=nV)
    start[qv[chain_starts]] = chain_starts  # a boundary vertex: walk its chain from the start
    out = np.zeros(nV, np.int64)
    out[starts_per_v > 1] = -1  # two chains: two fans
    act = np.flatnonzero((nq > 0) & (starts_per_v <= 1))
    s0 = start[act]
    cur = rot[s0]
    for step in range(1, max_steps + 1):
        done = (cur == s0) | (cur < 0)
        out[act[done]] = step
        keep = ~done
        if not keep.any():
            return out
        act, s0, cur = act[keep], s0[keep], rot[cur[keep]]
    # very long fans: count them exactly by the weak components of the links
    has = rot >= 0
    links = sp.csr_array((np.ones(int(has.sum())), rot[has], np.concatenate([[0], np.cumsum(has)])), shape=(m, m))
    _, fan = csgraph.connected_components(links, directed=True, connection="weak")
    lo = np.full(nV, m, np.int64)
    np.minimum.at(lo, qv, fan)
    hi = np.full(nV, -1, np.int64)
    np.maximum.at(hi, qv, fan)
    out[act] = np.where(lo[act] == hi[act], nq[act], -1)
    return out


def _component_scores(res: Unsubdivision, X, lab) -> np.ndarray:
    """Σ |D|² of the exact reverse per component (the 'smallest details' criterion)."""
    A = exact_reverse_matrix(res)
    C = A @ X
    D = X - res.subdivide(C)
    res._cache["exact_C"] = C
    return np.bincount(lab.vcomp, weights=np.einsum("ij,ij->i", D, D), minlength=lab.ncomp)


# ----------------------------------------------------------------------------- exact reverse
def exact_reverse_matrix(unsub: Unsubdivision) -> sp.csr_array:
    """The local inverse of the Catmull–Clark rules as a sparse matrix (docs/design.md §6).

    Rows per coarse vertex ``v`` (``v'``, ``e'_j``, ``f'_j`` its fine vertex, edge and face
    points; ``k`` its valence):

    * interior, ``k ≠ 3``: ``v = k/(k−3) v' − 4/(k(k−3)) Σ e'_j + 1/(k(k−3)) Σ f'_j``
      (eliminate ``Σ v_j = 4 Σ e'_j − k v − 2 Σ f'_j`` from the vertex rule);
    * boundary: ``v = 2 v' − (e'_1 + e'_2)/2``; fixed corner (``boundary="corner"``) and
      isolated: ``v = v'``;
    * interior ``k = 3``: the mean over already recovered neighbours ``a`` of
      ``4 e'_{va} − f'_1 − f'_2 − a``, in breadth-first layers (rows composed sparsely);
    * closed components with only interior valence-3 vertices: the minimum-norm least-squares
      solution of the edge relations ``v_i + v_j = 4 e'_ij − f'_1 − f'_2`` (module docstring:
      Catmull–Clark is singular there when the component is bipartite).

    Parameters
    ----------
    unsub : Unsubdivision

    Returns
    -------
    (n_coarse, n_fine) csr_array
        ``C = A @ F`` with ``F`` in the fine mesh's own vertex order; ``A P̃ = I`` except on the
        null space described above.
    """
    if "A_exact" in unsub._cache:
        return unsub._cache["A_exact"]
    m = unsub.coarse
    n, E = m.n_vertices, m.n_edges
    nf = unsub.n_fine
    off_e, off_f = n, n + E
    k = m.valence.astype(np.int64)
    bnd = m.is_boundary_vertex
    nfv = m.vertex_face_count
    iso = nfv == 0
    fixed = iso.copy()
    if unsub.boundary == "corner":
        fixed |= bnd & (nfv == 1)
    crease = bnd & ~fixed
    interior = ~bnd & ~iso
    gen = interior & (k != 3)
    U = interior & (k == 3)
    edges = m.edges
    ea, eb = edges[:, 0], edges[:, 1]
    eid = np.arange(E, dtype=np.int64)
    wv, we, wf = _interior_weights(k, gen)
    be = m.boundary_edges
    a_c = m.face_indices
    rows = [np.flatnonzero(fixed), np.flatnonzero(crease), np.flatnonzero(gen), ea, eb, a_c, edges[be, 0], edges[be, 1]]
    cols = [rows[0], rows[1], rows[2], off_e + eid, off_e + eid, off_f + m.corner_face, off_e + be, off_e + be]
    vals = [np.ones(rows[0].size), np.full(rows[1].size, 2.0), wv[rows[2]], we[ea], we[eb], wf[a_c],
            np.where(crease[edges[be, 0]], -0.5, 0.0), np.where(crease[edges[be, 1]], -0.5, 0.0)]
    A = _coo(rows, cols, vals, (n, nf))
    if np.any(U):
        A = _valence3_rows(m, A, U, off_e, off_f, nf)
    # columns from CC order to the fine mesh's vertex order
    A = sp.csr_array((A.data, unsub.cc_to_fine[A.indices], A.indptr), shape=(n, nf))
    A.sort_indices()
    unsub._cache["A_exact"] = A
    return A


def _coo(rows, cols, vals, shape):
    r = np.concatenate(rows)
    c = np.concatenate(cols)
    v = np.concatenate(vals)
    keep = v != 0
    A = sp.coo_array((v[keep], (r[keep], c[keep])), shape=shape).tocsr()
    A.sum_duplicates()
    return A


def _edge_relation(m, e, off_e, off_f):
    """Columns/weights of ``4 e' − f'_1 − f'_2`` (= v_a + v_b) for interior edges e."""
    ef = m.edge_faces[e]
    cols = np.stack([off_e + e, off_f + ef[:, 0], off_f + ef[:, 1]], 1)
    w = np.broadcast_to(np.array([4.0, -1.0, -1.0]), cols.shape)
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
        T = _coo([np.repeat(dst, 3)], [cols.reshape(-1)], [(cw * w[:, None]).reshape(-1)], (n, nf))
        N = sp.csr_array((w, (dst, src)), shape=(n, n))
        A = (A + T - N @ A).tocsr()
        frontier = new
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
    if cnt.max() > _MAX_DENSE_VALENCE3:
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
    return _coo(parts_r, parts_c, parts_v, (n, nf))


def _null_vectors(m):
    """Null vectors of P̃: one per closed, bipartite, all-valence-3 component.

    Returns a list (one entry per batch of equal-size components) of ``(verts (k, b),
    vecs (k, b))``: the component's vertices and its unit null vector ``s/‖s‖``.
    """
    U = (~m.is_boundary_vertex) & (m.valence == 3) & (m.vertex_face_count > 0)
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


# ----------------------------------------------------------------------------- reverse
def reverse_catmull_clark(mesh, method: str = "exact", *, details: str = "global", lam: float = 0.3,
                          boundary: str = "edge", prefer: str = "auto", vertex_points=None,
                          unsubdivision: Unsubdivision | None = None):
    """Reverse one level of Catmull–Clark: coarse mesh plus the details that make it lossless.

    Parameters
    ----------
    mesh : Mesh
        Fine all-quad mesh with subdivision connectivity (ignored if ``unsubdivision`` given).
    method : {"exact", "least-squares", "smooth"}
        ``"exact"``: the local inverse of the rules, :func:`exact_reverse_matrix` (zero details
        on exact Catmull–Clark data). ``"least-squares"``: ``min ‖P̃ C − F‖`` (normal equations,
        sparse LU): the smallest details of all. ``"smooth"``: Sadeghi & Samavati's smooth
        reverse, ``min ‖P̃ C − F‖² + lam ‖L C‖²`` with ``L`` the uniform (umbrella) Laplacian of
        the coarse mesh — a coarse mesh with lower energy (better for editing, paper Fig. 1)
        for slightly larger details. Solved globally here (their filters are local
        approximations of the same objective).
    details : {"global", "local"}
        Store ``D = F − P̃ C`` as global vectors or in the local frames (:func:`detail_frames`)
        of the subdivided coarse surface ``P̃ C``, so that details follow an edit.
    lam : float
        Smoothness weight of ``"smooth"``; the range [0.25, 0.5] of Sadeghi & Samavati, default
        0.3.
    boundary, prefer, vertex_points :
        Passed to :func:`unsubdivide`.
    unsubdivision : Unsubdivision, optional
        Reuse a topology computed before.

    Returns
    -------
    coarse : Mesh
        ``unsubdivision.coarse`` topology with the reversed positions ``C`` (n_coarse, 3).
    details : Details
        In the fine mesh's own vertex order; ``F = P̃ C + D`` to rounding.
    """
    if method not in REVERSE_METHODS:
        raise ParameterError(f"method must be one of {REVERSE_METHODS}, got {method!r}")
    if details not in DETAIL_FRAMES:
        raise ParameterError(f"details must be one of {DETAIL_FRAMES}, got {details!r}")
    if isinstance(lam, bool) or not isinstance(lam, (int, float, np.integer, np.floating)) or not (np.isfinite(lam) and lam >= 0):
        raise ParameterError(f"lam must be a finite non-negative number, got {lam!r}")
    us = unsubdivision if unsubdivision is not None else unsubdivide(
        mesh, prefer=prefer, vertex_points=vertex_points, boundary=boundary)
    F = us.fine.vertices
    C = reverse_positions(us, method, lam=lam)
    base = us.subdivide(C)
    D = F - base
    if details == "local":
        D = to_local(D, detail_frames(us.fine, base))
    return us.coarse.with_vertices(C), Details(D, details)


def reverse_positions(unsub: Unsubdivision, method: str = "exact", *, lam: float = 0.3, vertices=None) -> np.ndarray:
    """(n_coarse, 3) coarse positions of ``vertices`` (default: the fine mesh's) by ``method``."""
    if method not in REVERSE_METHODS:
        raise ParameterError(f"method must be one of {REVERSE_METHODS}, got {method!r}")
    if vertices is None:
        F = unsub.fine.vertices
    else:
        F = as_real_rows(vertices, unsub.n_fine, "vertices", "fine")
        if F.ndim == 1:
            return reverse_positions(unsub, method, lam=lam, vertices=F[:, None])[:, 0]
    if method == "exact":
        if vertices is None and "exact_C" in unsub._cache:
            return unsub._cache["exact_C"].copy()
        if "A_exact" not in unsub._cache:
            # quad-local evaluation of the same rules; None only for closed all-valence-3
            # components, which need the matrix's minimum-norm rows
            C = unsub._rules.exact(F)
            if C is not None:
                return C
        return exact_reverse_matrix(unsub) @ F
    key = ("solve", method, float(lam))
    if key not in unsub._cache:
        P = unsub.subdivision.matrix()  # CC order
        N = (P.T @ P).tocsc()
        if method == "smooth":
            L = umbrella_operator(unsub.coarse)
            N = (N + lam * (L.T @ L)).tocsc()
        else:
            # P̃ is singular on closed bipartite all-valence-3 components: add s sᵀ there,
            # which selects the minimum-norm solution (s ⟂ C), as the exact reverse does.
            for verts, vec in _null_vectors(unsub.coarse):  # batches of equal-size components
                outer = vec[:, :, None] * vec[:, None, :]
                rr = np.broadcast_to(verts[:, :, None], outer.shape).reshape(-1)
                cc_ = np.broadcast_to(verts[:, None, :], outer.shape).reshape(-1)
                N = N + sp.coo_array((outer.reshape(-1), (rr, cc_)), shape=N.shape)
            N = sp.csc_array(N)
        unsub._cache[key] = (P, spla.splu(N))
    P, lu = unsub._cache[key]
    return lu.solve(P.T @ F[unsub.cc_to_fine])
