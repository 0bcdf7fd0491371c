"""Catmull–Clark subdivision as a sparse operator (OpenSubdiv masks, docs/design.md §6).

Fine vertex order (documented contract used by the reverse, multires and editor modules):
``[vertex points (n, same order as the coarse vertices), edge points (E, in mesh.edges order),
face points (F, in face order)]``. Fine face ``c`` is the quad at coarse corner ``c``:
``(v, edge point of (v, next), face point, edge point of (prev, v))``, which keeps the
orientation of the coarse face.

The rules (k = valence, n_f = face size) are written once, here, as the weight functions
:func:`face_point_weight`, :func:`edge_point_weights`, :func:`vertex_point_weights` and
:func:`crease_point_weights`; the forward operator below and the exact reverse
(:mod:`mr.reverse.rules`, which derives its inverse weights from them) both use them:

* face point: centroid of the face;
* interior edge point: (v + v_j + f_1 + f_2) / 4; boundary edge point: (v + v_j) / 2;
* interior vertex: (k − 2)/k v + 1/k² Σ v_j + 1/k² Σ f_j;
* boundary vertex: 3/4 v + 1/8 (v_prev + v_next) (the B-spline crease rule);
* ``boundary="corner"``: a boundary vertex with a single face (valence 2) stays fixed;
* isolated vertices stay where they are.

Creases (OpenSubdiv's uniform creasing, docs/design.md §8, :mod:`mr.creases`): a mesh with
:attr:`~mr.Mesh.edge_sharpness` / :attr:`~mr.Mesh.vertex_sharpness` is subdivided with

* edge point of an edge of sharpness ``s``: ``σ · (v + v_j)/2 + (1 − σ) · smooth``,
  ``σ = clip(s, 0, 1)`` (:func:`sharp_edge_point_weights`, ``ComputeEdgeVertexMask``);
* vertex point: the blend of :class:`mr.creases.VertexRules` of the smooth rule, the crease
  rule ``3/4 v + 1/8 (a + b)`` on the two sharp edges (parent's or child's) and the corner
  ``v`` (``ComputeVertexVertexMask``);
* the fine mesh carries the decremented sharpness (``s − 1``; infinite stays infinite) on the
  two children of every edge and on the vertex points (:attr:`CatmullClark.fine`).

A mesh without creases takes the plain path above (no sharpness work at all).

The operator is kept factored, ``fine = D @ V + G @ (Fp @ V)`` with ``Fp`` the face-point
matrix, because that has a third of the non-zeros of the composed matrix and is what makes the
level cheap; :meth:`CatmullClark.matrix` composes it when a single matrix is wanted.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np
import scipy.sparse as sp

from ._core.parallel import product
from ._core.sparse import csr_from_triplets
from ._core.validation import as_points, check_choice, check_int, check_mesh, check_output_size
from .errors import ParameterError
from .mesh import Mesh

__all__ = [
    "CatmullClark", "catmull_clark", "catmull_clark_matrix", "BOUNDARY_RULES",
    "face_point_weight", "edge_point_weights", "vertex_point_weights", "crease_point_weights",
    "sharp_edge_point_weights", "corner_point_weight", "creased_vertex_weights",
]

#: Boundary interpolation rules: OpenSubdiv's EdgeOnly ("edge") and EdgeAndCorner ("corner").
BOUNDARY_RULES = ("edge", "corner")


# ----------------------------------------------------------------------------- the rules
def face_point_weight(size):
    """Weight of each corner in a face point (the centroid): ``1 / n_f``.

    Parameters
    ----------
    size : int or (m,) int
        Face sizes ``n_f``.

    Returns
    -------
    float or (m,) float

    Examples
    --------
    >>> face_point_weight(np.array([3, 4])).tolist()
    [0.3333333333333333, 0.25]
    """
    return 1.0 / np.asarray(size, dtype=np.float64)


def edge_point_weights(interior):
    """Edge-point rule (docs/design.md §6): ``(w_end, w_face)``.

    Interior edge point ``w_end (v + v_j) + w_face (f_1 + f_2)`` with ``(1/4, 1/4)``; boundary
    edge point ``w_end (v + v_j)`` with ``(1/2, 0)`` (the midpoint).

    Parameters
    ----------
    interior : bool or (E,) bool
        Whether the edge has two faces.

    Returns
    -------
    w_end, w_face : float or (E,) float

    Examples
    --------
    >>> edge_point_weights(np.array([True, False]))
    (array([0.25, 0.5 ]), array([0.25, 0.  ]))
    """
    interior = np.asarray(interior, dtype=bool)
    return np.where(interior, 0.25, 0.5), np.where(interior, 0.25, 0.0)


def vertex_point_weights(k):
    """Interior vertex rule for valence ``k`` (docs/design.md §6): ``(w_self, w_ring, w_face)``.

    ``v' = (k − 2)/k v + 1/k² Σ v_j + 1/k² Σ f_j`` (``v_j`` the k neighbours, ``f_j`` the k
    face points).

    Parameters
    ----------
    k : int or (n,) int, k ≥ 1

    Returns
    -------
    w_self, w_ring, w_face : float or (n,) float

    Examples
    --------
    >>> [float(w) for w in vertex_point_weights(4)]
    [0.5, 0.0625, 0.0625]
    """
    k = np.asarray(k, dtype=np.float64)
    inv_k2 = 1.0 / (k * k)
    return (k - 2.0) / k, inv_k2, inv_k2


def crease_point_weights():
    """Boundary (crease) vertex rule (docs/design.md §6): ``(w_self, w_neighbour)``.

    ``v' = 3/4 v + 1/8 (v_prev + v_next)`` with the two boundary neighbours (the cubic B-spline
    rule along the boundary).

    Returns
    -------
    w_self, w_neighbour : float

    Examples
    --------
    >>> crease_point_weights()
    (0.75, 0.125)
    """
    return 0.75, 0.125


def sharp_edge_point_weights(sharpness, interior):
    """Edge-point rule of a (semi-)sharp edge (docs/design.md §8): ``(w_end, w_face)``.

    OpenSubdiv's ``ComputeEdgeVertexMask`` (uniform creasing): ``s <= 0`` the smooth rule,
    ``s >= 1`` the midpoint (``assignCreaseMaskForEdge``), in between the blend
    ``s · midpoint + (1 − s) · smooth``, i.e. ``w_end = (1 + σ)/4``, ``w_face = (1 − σ)/4``
    with ``σ = clip(s, 0, 1)``; boundary edges are always the midpoint.

    Parameters
    ----------
    sharpness : (E,) float
    interior : (E,) bool

    Returns
    -------
    w_end, w_face : (E,) float

    Examples
    --------
    >>> [w.tolist() for w in sharp_edge_point_weights(np.array([0.0, 0.5, 3.0]), np.ones(3, bool))]
    [[0.25, 0.375, 0.5], [0.25, 0.125, 0.0]]
    """
    interior = np.asarray(interior, dtype=bool)
    sigma = np.where(interior, np.clip(np.asarray(sharpness, dtype=np.float64), 0.0, 1.0), 1.0)
    s_end, s_face = edge_point_weights(True)
    m_end, _ = edge_point_weights(False)  # the midpoint
    return sigma * m_end + (1.0 - sigma) * s_end, (1.0 - sigma) * s_face


def corner_point_weight():
    """Corner vertex rule (``assignCornerMaskForVertex``): ``v' = 1 · v``.

    Examples
    --------
    >>> corner_point_weight()
    1.0
    """
    return 1.0


def creased_vertex_weights(k, rules):
    """Weights of the blended vertex mask of a creased mesh (docs/design.md §8).

    Parameters
    ----------
    k : (n,) int
        Valences.
    rules : mr.creases.VertexRules

    Returns
    -------
    w_self : (n,) float
        Weight on the vertex.
    w_ring : (n,) float
        Smooth-rule weight ``α_s/k²`` on every neighbour.
    w_face : (n,) float
        Weight ``α_s/k²`` on every incident face point.
    w_crease_parent, w_crease_child : (n,) float
        ``1/8`` times the weight of the crease mask on the parent's (child's) sharp edges.

    Examples
    --------
    >>> import mr
    >>> c = mr.shapes.cube().with_sharpness(edge_sharpness=np.full(12, 10.0))
    >>> creased_vertex_weights(c.valence, mr.creases.vertex_rules(c))[0].tolist() == [1.0] * 8
    True
    """
    kf = np.maximum(np.asarray(k, dtype=np.float64), 1.0)
    s_self, s_ring, s_face = vertex_point_weights(kf)
    c_self, c_nb = crease_point_weights()
    a = rules.smooth
    w_self = a * s_self + (rules.crease_parent + rules.crease_child) * c_self + rules.corner * corner_point_weight()
    return w_self, a * s_ring, a * s_face, rules.crease_parent * c_nb, rules.crease_child * c_nb


def _csr_dropping_zeros(data, indices, indptr, shape):
    """A CSR array from canonical rows (sorted, no duplicates), explicit zeros dropped."""
    A = sp.csr_array((data, indices, indptr), shape=shape)
    A.has_sorted_indices = True
    A.eliminate_zeros()
    A.has_canonical_format = True
    return A


def _check_boundary(boundary):
    check_choice(boundary, "boundary", BOUNDARY_RULES)


class CatmullClark:
    """One level of Catmull–Clark subdivision of a mesh's topology, as sparse operators.

    The precompute class of :func:`catmull_clark` (docs/design.md §3): built from the topology
    alone, then :meth:`apply` maps coarse positions to fine positions with two sparse products.

    Parameters
    ----------
    mesh : Mesh
        Any manifold polygon mesh (any face sizes, boundaries, several components).
    boundary : {"edge", "corner"}
        OpenSubdiv's EdgeOnly or EdgeAndCorner boundary interpolation.

    Attributes
    ----------
    mesh : Mesh
        The coarse mesh.
    n_coarse, n_edges, n_faces : int
        Sizes of the three blocks of fine vertices (vertex, edge, face points).
    n_fine : int
        ``n_coarse + n_edges + n_faces``.
    fine : Mesh
        The fine quad mesh with all vertices at the origin (topology only); use
        :meth:`subdivide` for positions.

    Examples
    --------
    >>> from mr import shapes
    >>> cc = CatmullClark(shapes.cube())
    >>> cc.apply(shapes.cube().vertices).shape
    (26, 3)
    >>> cc.subdivide().n_faces
    24
    """

    def __init__(self, mesh: Mesh, boundary: str = "edge"):
        _check_boundary(boundary)
        check_mesh(mesh)
        mesh.require_manifold("Catmull–Clark subdivision")
        self.mesh = mesh
        self.boundary = boundary
        self.n_coarse = mesh.n_vertices
        self.n_edges = mesh.n_edges
        self.n_faces = mesh.n_faces
        self.n_fine = self.n_coarse + self.n_edges + self.n_faces
        self._build()

    def _build(self):
        if self.mesh.has_creases:
            return self._build_creased()
        m = self.mesh
        n, E, F = self.n_coarse, self.n_edges, self.n_faces
        a = m.face_indices
        cf = m.corner_face
        sizes = m.face_sizes
        edges = m.edges
        ef = m.edge_faces
        nface_e = m.edge_face_count

        # Face points: centroid, Fp (F x n).
        self.face_points = sp.csr_array(
            (face_point_weight(sizes)[cf], a, m.face_offsets.copy()), shape=(F, n)
        )

        # Rows of the fine vertices: vertex points 0..n-1, edge points n..n+E-1, face points
        # n+E..; every block goes into one COO per operator (one conversion, no vstack).
        interior_e = nface_e == 2
        w_end, w_face = edge_point_weights(interior_e)
        ie = np.flatnonzero(interior_e)

        # Vertex points.
        k = m.valence.astype(np.float64)
        nfaces_v = m.vertex_face_count
        bnd = m.is_boundary_vertex
        interior_v = (~bnd) & (nfaces_v > 0)
        fixed = nfaces_v == 0  # isolated vertices stay put
        if self.boundary == "corner":
            fixed = fixed | (bnd & (nfaces_v == 1))
        crease = bnd & ~fixed

        w_self, w_ring, w_fp = vertex_point_weights(np.where(interior_v, k, 1.0))
        c_self, c_nb = crease_point_weights()
        diag = np.where(interior_v, w_self, np.where(crease, c_self, 1.0))
        # interior: w_ring on every 1-ring neighbour, w_fp on every incident face point
        e0, e1 = edges[:, 0], edges[:, 1]
        w_ring = np.where(interior_v, w_ring, 0.0)
        w_fp = np.where(interior_v, w_fp, 0.0)
        # boundary crease: c_nb on the two boundary-edge neighbours
        be = m.boundary_edges
        b0, b1 = edges[be, 0], edges[be, 1]
        rows = [np.arange(n), e0, e1, b0, b1, n + np.repeat(np.arange(E), 2)]
        cols = [np.arange(n), e1, e0, b1, b0, edges.reshape(-1)]
        w = [diag, w_ring[e0], w_ring[e1], np.where(crease[b0], c_nb, 0.0),
             np.where(crease[b1], c_nb, 0.0), np.repeat(w_end, 2)]
        self.direct = csr_from_triplets(rows, cols, w, (self.n_fine, n))
        # via the face points: w_fp at interior vertices, w_face at interior edges, 1 at faces
        rows = [a, n + np.repeat(ie, 2), n + E + np.arange(F)]
        cols = [cf, ef[ie].reshape(-1), np.arange(F)]
        w = [w_fp[a], np.repeat(w_face[ie], 2), np.ones(F)]
        self.via_faces = csr_from_triplets(rows, cols, w, (self.n_fine, F))

    def _build_creased(self):
        """The operators of a creased mesh (OpenSubdiv's masks, docs/design.md §8).

        Assembled straight into CSR: the rows' entries are known in column order from the
        grouping of edge ends by vertex
        (:attr:`_vertex_halves`) and the vertex–face incidence, so no triplet sort is needed
        (the same matrices as :func:`~mr._core.sparse.csr_from_triplets` gives, zeros dropped).
        """
        from .creases import vertex_rules

        m = self.mesh
        n, E, F = self.n_coarse, self.n_edges, self.n_faces
        a = m.face_indices
        cf = m.corner_face
        edges = m.edges
        ef = m.edge_faces
        interior_e = m.edge_face_count == 2
        self.face_points = sp.csr_array(
            (face_point_weight(m.face_sizes)[cf], a, m.face_offsets.copy()), shape=(F, n))
        w_end, w_face = sharp_edge_point_weights(m.edge_sharpness, interior_e)
        rules = vertex_rules(m, self.boundary)
        self.vertex_rules = rules
        ws, wr, wf, wcp, wcc = creased_vertex_weights(m.valence, rules)
        e0, e1 = edges[:, 0], edges[:, 1]
        # weight of the neighbour across edge e at its end v: smooth ring + crease on sharp edges
        sp_p, sp_c = rules.sharp_parent, rules.sharp_child
        ring = np.empty((E, 2))
        ring[:, 0] = wr[e0] + wcp[e0] * sp_p + wcc[e0] * sp_c  # at e0, on e1
        ring[:, 1] = wr[e1] + wcp[e1] * sp_p + wcc[e1] * sp_c  # at e1, on e0
        # direct (n_fine x n): row v = its lower neighbours, itself, its higher neighbours (the
        # halves of v in edge order are exactly that order); edge rows (e0, e1)
        vptr, pairs = self._vertex_halves
        deg = np.diff(vptr)
        nnz_v = 2 * E + n
        indptr = np.empty(self.n_fine + 1, np.int64)
        indptr[:n + 1] = vptr + np.arange(n + 1)
        indptr[n + 1:n + E + 1] = nnz_v + 2 * np.arange(1, E + 1)
        indptr[n + E + 1:] = nnz_v + 2 * E
        lower = np.bincount(e1, minlength=n)
        diag_at = vptr[:-1] + np.arange(n) + lower
        rank = np.arange(2 * E) - np.repeat(vptr[:-1], deg)  # place of a half among its vertex's
        vrow = np.repeat(np.arange(n), deg)
        at = vptr[:-1][vrow] + vrow + rank + (rank >= lower[vrow])  # skip the diagonal
        indices = np.empty(nnz_v + 2 * E, np.int64)
        data = np.empty(nnz_v + 2 * E)
        indices[diag_at] = np.arange(n)
        data[diag_at] = ws
        e_of, end = pairs >> 1, pairs & 1
        indices[at] = edges[e_of, 1 - end]
        data[at] = ring[e_of, end]
        indices[nnz_v:] = edges.reshape(-1)
        data[nnz_v:] = np.repeat(w_end, 2)
        self.direct = _csr_dropping_zeros(data, indices, indptr, (self.n_fine, n))
        # via the face points (n_fine x F): row v its faces (sorted, the vertex-face incidence),
        # edge rows their two faces (in order), face rows the face itself
        vf = m.vertex_face_incidence
        fi = np.flatnonzero(interior_e)
        cnt = np.zeros(self.n_fine, np.int64)
        cnt[:n] = np.diff(vf.indptr)
        cnt[n + fi] = 2
        cnt[n + E:] = 1
        indptr = np.zeros(self.n_fine + 1, np.int64)
        np.cumsum(cnt, out=indptr[1:])
        nv = int(indptr[n])
        indices = np.empty(int(indptr[-1]), np.int64)
        data = np.empty(indices.size)
        indices[:nv] = vf.indices
        data[:nv] = np.repeat(wf, cnt[:n])
        pos = indptr[n + fi]
        indices[pos], indices[pos + 1] = ef[fi, 0], ef[fi, 1]
        data[pos] = data[pos + 1] = w_face[fi]
        indices[indptr[n + E]:] = np.arange(F)
        data[indptr[n + E]:] = 1.0
        self.via_faces = _csr_dropping_zeros(data, indices, indptr, (self.n_fine, F))

    @cached_property
    def _vertex_halves(self):
        """``(indptr, pairs)``: the edge ends grouped by vertex, in edge order within a vertex
        (half ``p = 2e + j`` is end ``j`` of edge ``e``), by one linear CSR transpose."""
        m = self.mesh
        E = self.n_edges
        inc = sp.csr_array((np.arange(2 * E, dtype=np.int64), m.edges.reshape(-1),
                            np.arange(0, 2 * E + 1, 2, dtype=np.int64)), shape=(E, self.n_coarse)).T.tocsr()
        return inc.indptr.astype(np.int64, copy=False), inc.data.astype(np.int64, copy=False)

    @cached_property
    def fine_sharpness(self):
        """``(edge_sharpness, vertex_sharpness)`` of the fine mesh, or None without creases.

        Uniform creasing: both children of a coarse edge get ``decrement(s)`` (``s − 1``,
        infinite stays infinite, ``s <= 1`` smooth), the edges inside faces are smooth, vertex
        points get ``decrement`` of their vertex sharpness (docs/design.md §8).

        Returns
        -------
        None or ((n_fine_edges,) float, (n_fine,) float)
            Aligned with ``fine.edges`` and the fine vertices.

        Examples
        --------
        >>> from mr import shapes
        >>> cube = shapes.cube()
        >>> es, vs = CatmullClark(cube.with_sharpness(edge_sharpness=(cube.edges[:1], [2.5]))).fine_sharpness
        >>> sorted(es[es > 0].tolist())
        [1.5, 1.5]
        """
        if not self.mesh.has_creases:
            return None
        return self.fine.edge_sharpness, self.fine.vertex_sharpness

    def _child_sharpness(self):
        """The fine sharp edges as (vertex point, edge point) pairs with their decremented
        sharpness, and the fine vertex sharpness — no fine edge table needed."""
        from .creases import decrement

        m = self.mesh
        n = self.n_coarse
        s = decrement(m.edge_sharpness)
        e = np.flatnonzero(s > 0)
        ends = m.edges[e]
        pairs = np.concatenate([np.stack([ends[:, 0], n + e], 1), np.stack([ends[:, 1], n + e], 1)])
        vs = np.zeros(self.n_fine)
        vs[:n] = decrement(m.vertex_sharpness)
        return pairs, np.concatenate([s[e], s[e]]), vs

    # ------------------------------------------------------------------ topology
    @cached_property
    def fine_faces(self) -> np.ndarray:
        """(c, 4) int64: the fine quads, one per coarse corner (see the module docstring)."""
        m = self.mesh
        n, E = self.n_coarse, self.n_edges
        ce = m.corner_edge
        return np.stack(
            [m.face_indices, n + ce, n + E + m.corner_face, n + ce[m.prev_corner]], axis=1
        )

    @cached_property
    def _fine_topology(self) -> Mesh:
        fine = Mesh.from_flat(
            np.zeros((self.n_fine, 3)),
            self.fine_faces.reshape(-1),
            np.arange(self.fine_faces.shape[0] + 1, dtype=np.int64) * 4,
            validate=False,
        )
        return fine

    @cached_property
    def fine(self) -> Mesh:
        """The fine quad mesh, topology only (all vertices at the origin), carrying the
        decremented sharpness of a creased coarse mesh (:attr:`fine_sharpness`)."""
        if not self.mesh.has_creases:
            return self._fine_topology
        pairs, values, vs = self._child_sharpness()
        return self._fine_topology._with_sharp_pairs(pairs, values, vs)

    @cached_property
    def roles(self) -> np.ndarray:
        """(n_fine,) int8: 0 for vertex points, 1 for edge points, 2 for face points."""
        return np.repeat(np.array([0, 1, 2], np.int8), [self.n_coarse, self.n_edges, self.n_faces])

    # ------------------------------------------------------------------ operators
    def apply(self, vertices) -> np.ndarray:
        """Fine positions ``S @ vertices`` (the rules of docs/design.md §6).

        Parameters
        ----------
        vertices : (n_coarse,) or (n_coarse, d) array_like of float
            Coarse positions (or any per-vertex data).

        Returns
        -------
        (n_fine,) or (n_fine, d) float64
            Same number of dimensions as ``vertices``.

        Examples
        --------
        >>> from mr import shapes
        >>> CatmullClark(shapes.cube()).apply(np.ones(8)).round(12).tolist() == [1.0] * 26
        True
        """
        V, squeeze = as_points(vertices, self.n_coarse, "coarse vertices", row="coarse vertex",
                               error=ParameterError)
        out = product(self.direct, V)
        # added into out by the kernel: no (n_fine, d) temporary (30 MB of fresh memory on a
        # million fine vertices, which the first call of a level faults in)
        product(self.via_faces, product(self.face_points, V), out=out, add=True)
        return out[:, 0] if squeeze else out

    def subdivide(self, vertices=None) -> Mesh:
        """The fine mesh for coarse positions ``vertices`` (default: the mesh's own).

        Parameters
        ----------
        vertices : (n_coarse, 3) array_like of float, optional

        Returns
        -------
        Mesh
            :attr:`fine` with positions ``S @ vertices``.

        Examples
        --------
        >>> from mr import shapes
        >>> CatmullClark(shapes.cube()).subdivide().n_vertices
        26
        """
        V = self.mesh.vertices if vertices is None else vertices
        return self.fine.with_vertices(self.apply(V))

    def matrix(self) -> sp.csr_array:
        """The composed subdivision matrix.

        Returns
        -------
        (n_fine, n_coarse) csr_array
            ``S`` with ``fine = S @ coarse``; every row sums to 1.

        Examples
        --------
        >>> from mr import shapes
        >>> CatmullClark(shapes.cube()).matrix().shape
        (26, 8)
        """
        S = (self.direct + self.via_faces @ self.face_points).tocsr()
        S.sum_duplicates()
        S.sort_indices()
        return S


def catmull_clark_matrix(mesh: Mesh, boundary: str = "edge") -> sp.csr_array:
    """The sparse Catmull–Clark subdivision matrix of a mesh (docs/design.md §3, §6).

    The fine topology is ``catmull_clark(mesh)`` or ``CatmullClark(mesh).fine``.

    Parameters
    ----------
    mesh : Mesh
    boundary : {"edge", "corner"}

    Returns
    -------
    S : (n_fine, n) csr_array
        ``catmull_clark(mesh).vertices == S @ mesh.vertices``; rows sum to 1.

    Examples
    --------
    >>> from mr import shapes
    >>> S = catmull_clark_matrix(shapes.cube())
    >>> S.shape, bool(np.allclose(S.sum(axis=1), 1))
    ((26, 8), True)
    """
    return CatmullClark(mesh, boundary).matrix()


def catmull_clark(mesh: Mesh, levels: int = 1, boundary: str = "edge") -> Mesh:
    """Subdivide ``levels`` times with Catmull–Clark (docs/design.md §6).

    Parameters
    ----------
    mesh : Mesh
    levels : int >= 0
    boundary : {"edge", "corner"}

    Returns
    -------
    Mesh
        All-quad mesh with ``Σ face sizes`` faces after one level (×4 per further level).

    Examples
    --------
    >>> from mr import shapes
    >>> catmull_clark(shapes.cube(), 2).n_faces
    96
    """
    levels = check_int(levels, "levels")
    _check_boundary(boundary)
    check_mesh(mesh)  # (also at levels=0, which returns it)
    if levels:  # each level makes a quad per corner (first) and four per quad (then); ~200 B a quad
        quads = float(mesh.n_corners) * 4.0 ** (levels - 1)
        check_output_size(quads, f"catmull_clark(levels={levels}) of {mesh.n_faces} faces ({quads:.3g} quads)", 200)
    for _ in range(levels):
        mesh = CatmullClark(mesh, boundary).subdivide()
    return mesh
