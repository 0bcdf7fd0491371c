"""The editable pyramid: positions of every level, kept up to date in time proportional to an edit.

Level 0 holds the coarse positions ``X_0 = C̃ = S⁻¹ C``; level j + 1 holds
``X_{j+1} = B_j + frame(B_j) · D_j`` with ``B_j = P̃_j X_j`` (docs/design.md §7). An edit changes
a few rows of one level; :meth:`Pyramid.propagate` recomputes, level by level, only the rows
that can change:

1. the rows of ``P̃_j`` with a non-zero in a changed column (a gather over the transposed
   pattern, deduplicated by counting);
2. ``B_j`` on those rows, as a CSR product of their slices of ``indptr``/``indices``/``data``
   (the same additions in the same order as the full product, so the result is bit-identical);
3. with local details, the vector areas of the faces around those rows and the frames of every
   vertex of those faces (their normals read the changed faces).

A level whose touched rows are a large part of it switches to the full product, which computes
the same numbers. Nothing here ever loops over vertices in Python or scans a whole level unless
the edit touches a sizable part of it.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .._core.sparse import segment_positions
from ..geometry import cross_rows

# a level switches to the full product when an edit touches more than this part of its rows
FULL_PRODUCT_FRACTION = 0.35
# deduplication by a byte mask (one scan of the range) beats a stamp scatter + sort above this
MASK_FRACTION = 1 / 16


class RowSet:
    """Scratch arrays that deduplicate row ids in a range ``0..n-1`` without hashing."""

    def __init__(self, n: int):
        self.n = n
        self._stamp = np.zeros(n, np.int32)
        self._mask = np.zeros(n, bool)

    def unique(self, cand: np.ndarray) -> np.ndarray:
        """Sorted unique values of ``cand`` (ints in range), in time ∝ ``cand.size``."""
        if cand.size == 0:
            return np.zeros(0, np.int64)
        if cand.size > MASK_FRACTION * self.n:
            self._mask[cand] = True
            u = np.flatnonzero(self._mask)
            self._mask[u] = False
            return u
        idx = np.arange(cand.size, dtype=np.int32)
        self._stamp[cand] = idx
        u = cand[self._stamp[cand] == idx].astype(np.int64)
        u.sort()
        return u


class SparseRows:
    """A CSR matrix with the column pattern of its transpose, for row-subset products."""

    def __init__(self, M):
        M = sp.csr_array(M)
        M.sort_indices()
        self.M = M
        T = M.tocsc()
        self.col_ptr = T.indptr.astype(np.int64)
        self.col_rows = T.indices.astype(np.int32)
        self.rows = RowSet(M.shape[0])

    @property
    def shape(self):
        return self.M.shape

    def rows_of_columns(self, cols: np.ndarray) -> np.ndarray:
        """Sorted rows with a non-zero in any of ``cols``."""
        return self.rows.unique(self.col_rows[segment_positions(self.col_ptr, cols)])

    def product(self, rows: np.ndarray, X: np.ndarray) -> np.ndarray:
        """``M[rows] @ X`` from the CSR slices of ``rows`` (bit-identical to the full product)."""
        return _row_product(self.M, rows, X)


def _row_product(M, rows, X):
    ptr = M.indptr
    pos = segment_positions(ptr, rows)
    sub_ptr = np.zeros(rows.size + 1, np.int64)
    np.cumsum(ptr[rows + 1] - ptr[rows], out=sub_ptr[1:])
    sub = sp.csr_array((M.data[pos], M.indices[pos], sub_ptr), shape=(rows.size, M.shape[1]))
    return sub @ X


class Level:
    """One Catmull–Clark level: ``X_{j+1} = P̃_j X_j + frame(P̃_j X_j) · D_j``.

    Parameters
    ----------
    P : (n_fine, n_coarse) sparse
        The subdivision matrix P̃_j.
    quads : (m, 4) int
        Faces of the level-(j+1) mesh (Catmull–Clark output is all quads).
    first_neighbour : (n_fine,) int
        :attr:`mr.Mesh.first_neighbour` of the level-(j+1) mesh (the frames' tangents).
    details : (n_fine, 3) float
        ``D_j``, local coordinates (``local=True``) or global offsets.
    local : bool
    scale : float
        Length scale of the frames' degeneracy test (fixed, so sub-mesh frames equal full ones).
    """

    def __init__(self, P, quads, first_neighbour, details, local: bool, scale: float, vertex_faces=None):
        self.P = SparseRows(P)
        self.n, self.n_coarse = self.P.shape
        self.details = np.array(details, dtype=np.float64)
        self.local = bool(local)
        self.scale = float(scale)
        q = np.asarray(quads).reshape(-1, 4)
        # one contiguous int32 array per corner: gathers from a strided column cost 3-7x more
        self.corners = tuple(np.ascontiguousarray(q[:, k], dtype=np.int32) for k in range(4))
        m = q.shape[0]
        if vertex_faces is None:  # (n, m) ones: row v lists v's faces in ascending order
            vertex_faces = sp.csr_array((np.ones(4 * m), q.ravel(), np.arange(0, 4 * m + 1, 4)),
                                        shape=(m, self.n)).T.tocsr()
        self.vertex_faces = sp.csr_array(vertex_faces)
        self.vertex_faces.sort_indices()
        self.first_neighbour = np.asarray(first_neighbour, dtype=np.int32)
        self.faces = RowSet(m)
        self.base = np.zeros((self.n, 3))
        self.positions = np.zeros((self.n, 3))
        self.face_areas = np.zeros((m, 3)) if self.local else None

    @property
    def quads(self) -> np.ndarray:
        """(m, 4) int32 faces of this level (a new array)."""
        return np.stack(self.corners, axis=1)

    # ------------------------------------------------------------------ frames
    def frames(self, rows, normals, B):
        """Tangent, bitangent, unit normal at ``rows`` (None: every vertex) from their summed
        face areas, exactly as :func:`mr.geometry.detail_frames` computes them."""
        nrm = normals
        ln = np.sqrt(np.einsum("ij,ij->i", nrm, nrm))
        bad = ln <= 1e-300 + 1e-14 * self.scale * self.scale
        nrm[bad] = (0.0, 0.0, 1.0)
        ln[bad] = 1.0
        nrm /= ln[:, None]
        d0 = B[self.first_neighbour] - B if rows is None else B[self.first_neighbour[rows]] - B[rows]
        t = d0 - np.einsum("ij,ij->i", d0, nrm)[:, None] * nrm
        lt = np.sqrt(np.einsum("ij,ij->i", t, t))
        badt = lt <= 1e-12 * np.maximum(np.sqrt(np.einsum("ij,ij->i", d0, d0)), 1e-300)
        badt |= lt == 0
        if np.any(badt):
            ax = np.eye(3)[np.argmin(np.abs(nrm[badt]), axis=1)]
            tt = ax - np.sum(ax * nrm[badt], axis=1)[:, None] * nrm[badt]
            t[badt] = tt
            lt[badt] = np.linalg.norm(tt, axis=1)
        t /= lt[:, None]
        return t, cross_rows(nrm, t), nrm

    def _normals(self, rows):
        return _row_product(self.vertex_faces, rows, self.face_areas)

    def _area(self, faces, B):
        """Twice the vector areas of ``faces`` (None: all), the diagonals' cross product
        (:func:`mr.geometry.face_vector_areas` for quads)."""
        q0, q1, q2, q3 = self.corners if faces is None else (c[faces] for c in self.corners)
        return cross_rows(B[q2] - B[q0], B[q3] - B[q1])

    def _offsets(self, rows, normals, B):
        """Global detail vectors at ``rows`` (None: every vertex): D · (t, b, n)."""
        t, b, nrm = self.frames(rows, normals, B)
        D = self.details if rows is None else self.details[rows]
        return D[:, 0:1] * t + D[:, 1:2] * b + D[:, 2:3] * nrm

    # ------------------------------------------------------------------ updates
    def evaluate(self, X):
        """``(B_j, face areas, X_{j+1})`` from ``X_j`` (n_coarse, 3), new arrays; the state is untouched."""
        B = self.P.M @ X
        if not self.local:
            return B, None, B + self.details
        areas = self._area(None, B)
        return B, areas, B + self._offsets(None, self.vertex_faces @ areas, B)

    def full(self, X) -> np.ndarray:
        """Recompute the whole level from ``X_j`` (n_coarse, 3), in place (views stay valid);
        return the rows whose positions changed."""
        B, areas, positions = self.evaluate(X)
        changed = np.flatnonzero(np.any(positions != self.positions, axis=1))
        self.base[...] = B
        if self.local:
            self.face_areas[...] = areas
        self.positions[...] = positions
        return changed

    def update(self, X, cols):
        """Recompute the rows that ``X_j``'s changed rows ``cols`` reach; return them (sorted)."""
        rows = self.P.rows_of_columns(cols)
        if rows.size > FULL_PRODUCT_FRACTION * self.n:
            return self.full(X)
        B = self.base
        B[rows] = self.P.product(rows, X)
        if not self.local:
            self.positions[rows] = B[rows] + self.details[rows]
            return rows
        faces = self.faces.unique(self.vertex_faces.indices[segment_positions(self.vertex_faces.indptr, rows)])
        self.face_areas[faces] = self._area(faces, B)
        # every vertex of a changed face reads it in its normal; rows in no face move alone
        touched = self.P.rows.unique(np.concatenate([c[faces] for c in self.corners] + [rows.astype(np.int32)]))
        self.positions[touched] = B[touched] + self._offsets(touched, self._normals(touched), B)
        return touched

    def set_positions(self, rows, positions):
        """Details at ``rows`` so that the level's positions there become ``positions``.

        Returns the old and new detail rows; the caller propagates ``rows`` to the levels above.
        The stored positions are recomputed from the new details (equal to ``positions`` up to
        rounding, and exactly what a full recompute gives).
        """
        B = self.base
        old = self.details[rows].copy()
        if self.local:
            t, b, nrm = self.frames(rows, self._normals(rows), B)
            d = positions - B[rows]
            new = np.stack([np.einsum("ij,ij->i", d, t), np.einsum("ij,ij->i", d, b),
                            np.einsum("ij,ij->i", d, nrm)], axis=1)
        else:
            new = positions - B[rows]
        self.set_details(rows, new)
        return old, new

    def set_details(self, rows, details):
        """Replace detail rows and the positions they give (no propagation)."""
        self.details[rows] = details
        B = self.base
        if self.local:
            self.positions[rows] = B[rows] + self._offsets(rows, self._normals(rows), B)
        else:
            self.positions[rows] = B[rows] + self.details[rows]
