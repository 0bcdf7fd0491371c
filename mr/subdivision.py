"""Catmull–Clark subdivision as a sparse operator (OpenSubdiv masks, docs/design.md §6).

Fine vertex order (documented contract used by the reverse, multires and editor modules):
``[vertex points (n, same order as the coarse vertices), edge points (E, in mesh.edges order),
face points (F, in face order)]``. Fine face ``c`` is the quad at coarse corner ``c``:
``(v, edge point of (v, next), face point, edge point of (prev, v))``, which keeps the
orientation of the coarse face.

Rules (k = valence, n_f = face size):

* face point: centroid of the face;
* interior edge point: (v + v_j + f_1 + f_2) / 4; boundary edge point: (v + v_j) / 2;
* interior vertex: (k − 2)/k v + 1/k² Σ v_j + 1/k² Σ f_j;
* boundary vertex: 3/4 v + 1/8 (v_prev + v_next) (the B-spline crease rule);
* ``boundary="corner"``: a boundary vertex with a single face (valence 2) stays fixed;
* isolated vertices stay where they are.

The operator is kept factored, ``fine = D @ V + G @ (Fp @ V)`` with ``Fp`` the face-point
matrix, because that has a third of the non-zeros of the composed matrix and is what makes the
level cheap; :meth:`CatmullClark.matrix` composes it when a single matrix is wanted.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np
import scipy.sparse as sp

from ._core.validation import first_nonfinite_row, real_array
from .errors import MeshError, ParameterError
from .mesh import Mesh

__all__ = ["CatmullClark", "catmull_clark", "catmull_clark_matrix", "BOUNDARY_RULES"]

BOUNDARY_RULES = ("edge", "corner")


def as_real_rows(values, n: int, what: str, kind: str = "coarse") -> np.ndarray:
    """``values`` as an (n,) or (n, d) float64 array of finite reals, else a MeshError.

    Used by every operator that takes per-vertex data: strings, complex numbers, objects,
    wrong row counts and NaN/inf are refused (naming the row) rather than cast or propagated.
    """
    V = real_array(values, what)
    if V.ndim not in (1, 2) or V.shape[0] != n:
        raise ParameterError(f"{what}: expected {n} {kind} rows (shape ({n},) or ({n}, d)), got array of shape {V.shape}")
    v = first_nonfinite_row(V)
    if v is not None:
        raise MeshError(f"{what}: vertex {v} has a non-finite coordinate {V[v].tolist()}")
    return V


def _check_boundary(boundary):
    if boundary not in BOUNDARY_RULES:
        raise ParameterError(f"boundary must be one of {BOUNDARY_RULES}, got {boundary!r}")


class CatmullClark:
    """One level of Catmull–Clark subdivision of a mesh's topology, as sparse operators.

    Parameters
    ----------
    mesh : Mesh
        Any manifold polygon mesh (any face sizes, boundaries, several components).
    boundary : {"edge", "corner"}
        OpenSubdiv's EdgeOnly or EdgeAndCorner boundary interpolation.

    Attributes
    ----------
    n_coarse, n_edges, n_faces : int
        Sizes of the three blocks of fine vertices (vertex, edge, face points).
    fine_topology : Mesh
        The fine quad mesh with all vertices at the origin (topology only); use
        :meth:`subdivide` for positions.
    """

    def __init__(self, mesh: Mesh, boundary: str = "edge"):
        _check_boundary(boundary)
        if not isinstance(mesh, Mesh):
            raise MeshError(f"Catmull–Clark subdivision needs an mr.Mesh, got {type(mesh).__name__}")
        mesh.require_manifold("Catmull–Clark subdivision")
        self.mesh = mesh
        self.boundary = boundary
        self.n_coarse = mesh.n_vertices
        self.n_edges = mesh.n_edges
        self.n_faces = mesh.n_faces
        self.n_fine = self.n_coarse + self.n_edges + self.n_faces
        self._build()

    def _build(self):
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
            (1.0 / sizes[cf], a, m.face_offsets.copy()), shape=(F, n)
        )

        # Rows of the fine vertices: vertex points 0..n-1, edge points n..n+E-1, face points
        # n+E..; every block goes into one COO per operator (one conversion, no vstack).
        interior_e = nface_e == 2
        w_end = np.where(interior_e, 0.25, 0.5)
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

        diag = np.ones(n)
        kk = np.where(interior_v, k, 1.0)
        diag[interior_v] = (kk[interior_v] - 2.0) / kk[interior_v]
        diag[crease] = 0.75
        # interior: 1/k^2 on every 1-ring neighbour and every incident face point
        e0, e1 = edges[:, 0], edges[:, 1]
        inv_k2 = np.where(interior_v, 1.0 / kk**2, 0.0)
        # boundary crease: 1/8 on the two boundary-edge neighbours
        be = m.boundary_edges
        b0, b1 = edges[be, 0], edges[be, 1]
        rows = np.concatenate([np.arange(n), e0, e1, b0, b1, n + np.repeat(np.arange(E), 2)])
        cols = np.concatenate([np.arange(n), e1, e0, b1, b0, edges.reshape(-1)])
        w = np.concatenate([diag, inv_k2[e0], inv_k2[e1], np.where(crease[b0], 0.125, 0.0),
                            np.where(crease[b1], 0.125, 0.0), np.repeat(w_end, 2)])
        self.direct = _csr(rows, cols, w, (self.n_fine, n))
        # via the face points: 1/k^2 at interior vertices, 1/4 at interior edges, 1 at faces
        wf = inv_k2[a]
        rows = np.concatenate([a, n + np.repeat(ie, 2), n + E + np.arange(F)])
        cols = np.concatenate([cf, ef[ie].reshape(-1), np.arange(F)])
        w = np.concatenate([wf, np.full(2 * ie.size, 0.25), np.ones(F)])
        self.via_faces = _csr(rows, cols, w, (self.n_fine, F))

    # ------------------------------------------------------------------ topology
    @cached_property
    def fine_faces(self) -> np.ndarray:
        """(c, 4) int64: the fine quads, one per coarse corner (see module docstring)."""
        m = self.mesh
        n, E = self.n_coarse, self.n_edges
        ce = m.corner_edge
        return np.stack(
            [m.face_indices, n + ce, n + E + m.corner_face, n + ce[m.prev_corner]], axis=1
        )

    @cached_property
    def fine_topology(self) -> Mesh:
        return Mesh.from_flat(
            np.zeros((self.n_fine, 3)),
            self.fine_faces.reshape(-1),
            np.arange(self.fine_faces.shape[0] + 1, dtype=np.int64) * 4,
            validate=False,
        )

    @cached_property
    def roles(self) -> np.ndarray:
        """(n_fine,) int8: 0 for vertex points, 1 for edge points, 2 for face points."""
        return np.repeat(np.array([0, 1, 2], np.int8), [self.n_coarse, self.n_edges, self.n_faces])

    # ------------------------------------------------------------------ operators
    def apply(self, vertices) -> np.ndarray:
        """Fine positions ``S @ vertices``.

        Parameters
        ----------
        vertices : (n, d) array_like of float
            Coarse positions (or any per-vertex data).

        Returns
        -------
        (n_fine, d) float64
        """
        V = as_real_rows(vertices, self.n_coarse, "coarse vertices")
        return self.direct @ V + self.via_faces @ (self.face_points @ V)

    def subdivide(self, vertices=None) -> Mesh:
        """The fine mesh for coarse positions ``vertices`` (default: the mesh's own)."""
        V = self.mesh.vertices if vertices is None else vertices
        return self.fine_topology.with_vertices(self.apply(V))

    def matrix(self) -> sp.csr_array:
        """(n_fine, n) csr_array S with ``fine = S @ coarse``; every row sums to 1."""
        S = (self.direct + self.via_faces @ self.face_points).tocsr()
        S.sum_duplicates()
        S.sort_indices()
        return S


def _csr(rows, cols, vals, shape) -> sp.csr_array:
    """CSR from COO triplets without zeros; duplicates summed, indices sorted."""
    keep = vals != 0
    return sp.coo_array((vals[keep], (rows[keep], cols[keep])), shape=shape).tocsr()


def catmull_clark_matrix(mesh: Mesh, boundary: str = "edge"):
    """Sparse Catmull–Clark subdivision matrix and the fine mesh.

    Parameters
    ----------
    mesh : Mesh
    boundary : {"edge", "corner"}

    Returns
    -------
    S : (n_fine, n) scipy.sparse.csr_array
        ``fine.vertices == S @ mesh.vertices``; rows sum to 1.
    fine : Mesh
        The subdivided mesh (all quads), vertex order as in the module docstring.
    """
    cc = CatmullClark(mesh, boundary)
    S = cc.matrix()
    return S, cc.fine_topology.with_vertices(S @ mesh.vertices)


def catmull_clark(mesh: Mesh, levels: int = 1, boundary: str = "edge") -> Mesh:
    """Subdivide ``levels`` times with Catmull–Clark.

    Parameters
    ----------
    mesh : Mesh
    levels : int >= 0
    boundary : {"edge", "corner"}

    Returns
    -------
    Mesh
        All-quad mesh with ``Σ face sizes`` faces after one level (×4 per further level).
    """
    if isinstance(levels, bool) or not isinstance(levels, (int, np.integer)) or levels < 0:
        raise ParameterError(f"levels must be a non-negative integer, got {levels!r}")
    _check_boundary(boundary)
    for _ in range(int(levels)):
        mesh = CatmullClark(mesh, boundary).subdivide()
    return mesh
