"""Geometry on a mesh's topology: vector areas, normals, detail frames, the umbrella operator.

One home for the geometric quantities that subdivision, reverse subdivision, fairing, the
editor and remeshing share. Every function takes the topology from a :class:`mr.Mesh` and the
positions from ``vertices`` (default: the mesh's own), so the same code evaluates a mesh and any
geometry on its connectivity (for example the subdivided coarse mesh ``P̃ C`` whose frames carry
the details, see ``docs/design.md`` §5).
"""

from __future__ import annotations

from contextlib import contextmanager
from typing import NamedTuple

import numpy as np
import scipy.sparse as sp

from ._core import parallel
from ._core.parallel import for_blocks, product, start
from ._core.rows import put_rows, take_rows
from ._core.scratch import Scratch
from ._core.sparse import (CsrRows, LastCall, RowSet, group_rows, row_product, row_range_product, row_slices,
                           segment_positions, slice_indices)
from ._core.validation import (as_ids, as_points, check_mesh, check_real, finite_result, first_nonfinite_row,
                               real_array)
from .errors import ParameterError
from .mesh import Mesh, bbox_diagonal

__all__ = ["cross_rows", "face_vector_areas", "vertex_normals", "unit_normals", "unit_vectors", "VertexNormals", "NormalsPlan",
           "RowSums", "tangent_frames", "frame_vectors", "frame_coordinates", "detail_frames", "local_coordinates",
           "global_vectors", "to_local", "to_global", "umbrella_operator", "umbrella_energy", "median_edge_length"]


def cross_rows(u: np.ndarray, v: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Row-wise ``u × v`` of two (k, 3) arrays (into ``out`` (k, 3) if given).

    Component formulas: ``np.cross`` pays for its generality with copies that dominate the
    frames of a million-vertex mesh.

    Examples
    --------
    >>> cross_rows(np.array([[1.0, 0, 0]]), np.array([[0, 1.0, 0]])).tolist()
    [[0.0, 0.0, 1.0]]
    """
    if out is None:
        out = np.empty((u.shape[0], 3))
    np.multiply(u[:, 1], v[:, 2], out=out[:, 0])
    out[:, 0] -= u[:, 2] * v[:, 1]
    np.multiply(u[:, 2], v[:, 0], out=out[:, 1])
    out[:, 1] -= u[:, 0] * v[:, 2]
    np.multiply(u[:, 0], v[:, 1], out=out[:, 2])
    out[:, 2] -= u[:, 1] * v[:, 0]
    return out


def _quad_areas(X, q0, q1, q2, q3, out=None):
    """Diagonal cross products ``(x2 − x0) × (x3 − x1)`` of quads with corners ``q0..q3``,
    block by block (the differences of a block stay in the caches), into ``out`` if given."""
    if out is None:
        out = np.empty((len(q0), 3))

    def block(sl):
        u = take_rows(X, q2[sl])
        u -= take_rows(X, q0[sl])
        v = take_rows(X, q3[sl])
        v -= take_rows(X, q1[sl])
        cross_rows(u, v, out[sl])

    for_blocks(len(q0), block)
    return out


def _positions(mesh: Mesh, vertices) -> np.ndarray:
    """``vertices`` (default: the mesh's) checked as finite (n, 3) positions on ``mesh``."""
    if vertices is None:
        return mesh.vertices
    X, _ = as_points(vertices, mesh.n_vertices, "vertices", error=ParameterError)
    if X.shape[1] != 3:
        raise ParameterError(f"vertices must have shape {(mesh.n_vertices, 3)}, got {np.shape(vertices)}")
    return X


def _vectors(values, n: int, what: str) -> np.ndarray:
    """``values`` checked as finite (n, 3) per-vertex vectors."""
    V, _ = as_points(values, n, what, error=ParameterError)
    if V.shape[1] != 3:
        raise ParameterError(f"{what} must have shape ({n}, 3), got {np.shape(values)}")
    return V


def face_vector_areas(mesh: Mesh, vertices=None, faces=None) -> np.ndarray:
    """Twice the vector area of every face, Σ p_i × p_{i+1} (Newell; exact for non-planar polygons).

    For a quad this is the cross product of its diagonals (one cross per face instead of
    four). The choice is per face, so a sub-mesh evaluates every face exactly as the whole mesh
    does (the editor relies on that for bit-identical local updates).

    Parameters
    ----------
    mesh : Mesh
    vertices : (n, 3) float, optional
        Positions on the mesh's connectivity (default ``mesh.vertices``).
    faces : (k,) int, optional
        Only these faces, in this order (on an all-quad mesh in time ∝ k: an update after a
        few vertices moved).

    Returns
    -------
    (m, 3) or (k, 3) float64
        Not normalised; its length is twice the face area for planar faces.

    Examples
    --------
    >>> import mr
    >>> sq = mr.Mesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2, 3]])
    >>> (face_vector_areas(sq) + 0.0).tolist()
    [[0.0, 0.0, 2.0]]
    >>> face_vector_areas(mr.shapes.cube(), faces=[2, 0]).shape
    (2, 3)
    """
    X = _positions(mesh, vertices)
    a = mesh.face_indices
    quad = mesh.face_sizes == 4
    if faces is not None:
        faces = as_ids(faces, mesh.n_faces, "face ids")
        if not (mesh.n_faces and quad.all()):
            return face_vector_areas(mesh, X)[faces]
    if mesh.n_faces and quad.all():
        A = a.reshape(-1, 4)
        # contiguous corner columns: gathers through strided index arrays cost several times more
        q0, q1, q2, q3 = (np.ascontiguousarray(A[:, k] if faces is None else A[faces, k]) for k in range(4))
        return _quad_areas(X, q0, q1, q2, q3)
    fa = np.zeros((mesh.n_faces, 3))
    if quad.any():
        c0 = mesh.face_offsets[:-1][quad]
        fa[quad] = cross_rows(X[a[c0 + 2]] - X[a[c0]], X[a[c0 + 3]] - X[a[c0 + 1]])
    sel = ~quad[mesh.corner_face]
    if sel.any():
        cr = cross_rows(X[a[sel]], X[a[mesh.next_corner[sel]]])
        cf = mesh.corner_face[sel]
        for d in range(3):
            fa[:, d] += np.bincount(cf, weights=cr[:, d], minlength=mesh.n_faces)
    return fa


#: Bounding-box diagonals within which normals and frames are computed on the positions as
#: they are. Outside it the positions are first scaled by a power of two (exact: the same
#: bits of mantissa) to a diagonal near 1: normal sums are squares of lengths and their
#: norms fourth powers, which overflow beyond about 1e77 and lose their digits to subnormal
#: numbers below about 1e-77, while the unit normals and frames do not depend on the scale.
FRAME_EXTENTS = (1e-30, 1e30)


def rescaled(X: np.ndarray, diagonal: float | None = None) -> tuple[np.ndarray, float]:
    """``X`` and 1, or ``X · f`` and ``f`` for the power of two ``f`` that brings the
    bounding-box diagonal of ``X`` (``diagonal``, computed if None) near 1 when it is outside
    :data:`FRAME_EXTENTS` (to a diagonal in [0.5, 1)).

    Quantities that do not depend on the scale (unit normals, frames, cotangent and
    normalised inverse-distance weights, coarseness) are computed on the result: the scaling
    is exact, so they are those of ``X``, without the overflow of squares and fourth powers
    of lengths or their loss to subnormal numbers. Lengths compared with them scale by ``f``.

    Examples
    --------
    >>> X, f = rescaled(np.array([[0.0, 0, 0], [3e200, 4e200, 0]]))
    >>> f == 2.0 ** -667, round(bbox_diagonal(X), 4)  # (in [0.5, 1))
    (True, 0.8165)
    >>> rescaled(np.eye(3))[1]
    1.0
    """
    if diagonal is None:
        diagonal = bbox_diagonal(X)
    lo, hi = FRAME_EXTENTS
    if lo <= diagonal <= hi or diagonal == 0.0 or not np.isfinite(diagonal):
        return X, 1.0
    factor = float(np.ldexp(1.0, -int(np.frexp(diagonal)[1])))
    return X * factor, factor


def vertex_normals(mesh: Mesh, vertices=None) -> np.ndarray:
    """Area-weighted unit vertex normals (sum of the incident faces' vector areas).

    Parameters
    ----------
    mesh : Mesh
    vertices : (n, 3) float, optional

    Returns
    -------
    (n, 3) float64
        Unit normals; (0, 0, 1) where the sum vanishes (isolated or degenerate vertices).

    Examples
    --------
    >>> import mr
    >>> vertex_normals(mr.shapes.grid(2, 2))[0].tolist()
    [0.0, 0.0, 1.0]
    """
    X = _positions(mesh, vertices)
    diagonal = mesh.surface_diagonal(X)
    X, factor = rescaled(X, diagonal)
    return unit_normals(_normal_sums(mesh, X), diagonal * factor)


def _is_quads(mesh: Mesh) -> bool:
    return bool(mesh.n_faces) and mesh.is_uniform and int(mesh.face_sizes[0]) == 4


def _normal_sums(mesh: Mesh, X):
    """(n, 3) area-weighted normal sums (zero for isolated vertices): for an all-quad mesh
    through its cached :class:`VertexNormals` (faces in first-corner order, corners as
    contiguous arrays: what the editor's levels compute, the same bits)."""
    if _is_quads(mesh):
        return mesh.derived("vertex normals", VertexNormals).evaluate(X)
    return product(mesh.vertex_face_incidence, face_vector_areas(mesh, X))


@contextmanager
def _row_sums(mesh: Mesh, X):
    """:func:`_normal_sums` for one frames pass in the ``with`` block: an all-quad mesh's as
    :meth:`VertexNormals.row_sums` (its areas in a kept buffer, the same bits)."""
    if _is_quads(mesh):
        with mesh.derived("vertex normals", VertexNormals).row_sums(X) as sums:
            yield sums
    else:
        yield _normal_sums(mesh, X)


class NormalsPlan(NamedTuple):
    """The topology of one :class:`VertexNormals` update (:meth:`VertexNormals.plan`)."""

    faces: np.ndarray  # faces whose areas are recomputed
    corners: tuple | None  # their four corner arrays (all-quad meshes)
    rows: np.ndarray  # sorted vertices whose sums are recomputed
    rows_faces: CsrRows  # those rows of the vertex-face incidence


class RowSums:
    """Normal sums made a row range at a time, ``incidence[a:b] @ areas``, for the blocks of a
    frames pass: each block's sums are read right after they are made, in the caches, and no
    (n, 3) array of them is written and read back (6 % of a 1.2M-vertex frames pass). Each row is
    the same kernel's sum as in the whole product: the same bits.

    Examples
    --------
    >>> import mr
    >>> m = mr.shapes.grid(2, 2)
    >>> with VertexNormals(m).row_sums(m.vertices) as S:
    ...     len(S), S[0:2].tolist()
    (9, [[0.0, 0.0, 0.5], [0.0, 0.0, 1.0]])
    """

    __slots__ = ("incidence", "areas", "valid")

    def __init__(self, incidence, areas):
        self.incidence, self.areas = incidence, areas
        self.valid = True  # (False once the buffer it reads is lent again: VertexNormals.row_sums)

    def __len__(self) -> int:
        return self.incidence.shape[0]

    def __getitem__(self, rows: slice) -> np.ndarray:
        if not self.valid:
            raise ValueError("these RowSums were read after their with block (VertexNormals.row_sums): "
                             "their areas have been reused; use VertexNormals.evaluate for sums to keep")
        a, b, step = rows.indices(len(self))
        if step != 1:
            raise ValueError("RowSums are read by consecutive row ranges")
        return row_range_product(self.incidence, a, b, self.areas)


class VertexNormals:
    """Area-weighted vertex normal sums on a fixed connectivity, kept up to date in time
    proportional to a change of positions.

    ``sums = vertex_face_incidence @ face_vector_areas`` (unnormalised), the quantity behind
    :func:`vertex_normals` and :func:`detail_frames`. :meth:`update` recomputes the vector areas
    of the faces around changed vertices and the sums of every vertex of those faces, with the
    same additions in the same order as :meth:`full`, so the results are bit-identical to it.
    The editor keeps the frames of its levels with it; the viewer the shading normals.

    Parameters
    ----------
    mesh : Mesh
        The connectivity (positions are passed to :meth:`full` / :meth:`update`).

    Examples
    --------
    >>> import mr
    >>> m = mr.shapes.grid(4, 4)
    >>> N = VertexNormals(m)
    >>> S = N.full(m.vertices)
    >>> X = m.vertices.copy(); X[5, 2] += 0.1
    >>> rows, sums = N.update(X, np.array([5]))
    >>> bool(np.array_equal(sums, VertexNormals(m).full(X)[rows]))
    True
    """

    def __init__(self, mesh: Mesh):
        # the arrays it needs, not the mesh: a level of the editor keeps no topology caches
        self.n = mesh.n_vertices
        self.face_indices, self.face_offsets = mesh.face_indices, mesh.face_offsets
        self.face_sizes = mesh.face_sizes
        self.quads = bool(mesh.n_faces) and bool(np.all(self.face_sizes == 4))
        self.vertex_faces = mesh.vertex_face_incidence
        if self.quads:
            # one contiguous int32 array per corner (strided gathers cost 3-7x more), the faces
            # renumbered in the order of their first corners: the sums then read the areas
            # nearly in order (1.2M Catmull–Clark quads, three calls each: sums 57–64 instead of
            # 87–103 ms, the areas 70–78 for 69–90)
            q = self.face_indices.reshape(-1, 4)
            order = group_rows(q[:, 0], self.n).indices
            self.corners = tuple(q[:, k].astype(np.int32).take(order) for k in range(4))
            renumber = np.empty(order.size, np.int32)
            renumber[order] = np.arange(order.size, dtype=np.int32)
            VF = self.vertex_faces
            self.vertex_faces = sp.csr_array((VF.data, renumber.take(VF.indices), VF.indptr), shape=VF.shape, copy=False)
        self._faces = RowSet(mesh.n_faces)
        self._rows = RowSet(self.n)
        self._plan = LastCall()
        self.areas = np.zeros((mesh.n_faces, 3))
        self._scratch = Scratch()  # the face areas of row_sums' passes

    def _areas(self, X, faces, out=None):
        """:func:`face_vector_areas` of ``faces`` (None: all) for positions ``X`` (into ``out``,
        (k, 3) float64, if given)."""
        if self.quads:
            return _quad_areas(X, *(self.corners if faces is None else (c.take(faces) for c in self.corners)), out=out)
        if faces is None:
            idx, off = self.face_indices, self.face_offsets
        else:
            idx = self.face_indices[segment_positions(self.face_offsets, faces)]
            off = np.zeros(faces.size + 1, np.int64)
            np.cumsum(self.face_sizes[faces], out=off[1:])
        sub = Mesh.from_flat(np.zeros((self.n, 3)), idx.astype(np.int64), off, validate=False)
        areas = face_vector_areas(sub, X)
        if out is None:
            return areas
        out[...] = areas
        return out

    def evaluate(self, X):
        """(n, 3) normal sums for positions ``X``, leaving the stored state alone (for a frames
        pass: :meth:`row_sums`).

        Examples
        --------
        >>> import mr
        >>> m = mr.shapes.grid(2, 2)  # flat in z = 0, unit square
        >>> VertexNormals(m).evaluate(m.vertices)[:2].tolist()  # corner: one quad, edge: two
        [[0.0, 0.0, 0.5], [0.0, 0.0, 1.0]]
        """
        return product(self.vertex_faces, self._areas(X, None))

    @contextmanager
    def row_sums(self, X):
        """The normal sums of every vertex for positions ``X`` as :class:`RowSums`, for one
        frames pass in the ``with`` block: the face areas are written into a buffer this
        object keeps between calls (:class:`mr._core.scratch.Scratch`, one (n_faces, 3) float64
        array for as long as the mesh's topology cache lives), not into fresh memory. The
        stored state is left alone, as by :meth:`evaluate`; the sums cannot be read after the
        block (they raise ``ValueError``): :meth:`evaluate` gives sums to keep.

        Parameters
        ----------
        X : (n, 3) float
            Positions.

        Yields
        ------
        RowSums
            The sums, read by consecutive row ranges.

        Examples
        --------
        >>> import mr
        >>> m = mr.shapes.grid(2, 2)
        >>> N = VertexNormals(m)
        >>> with N.row_sums(m.vertices) as sums:
        ...     sums[4:5].tolist()
        [[0.0, 0.0, 2.0]]
        """
        with self._scratch.lend(self.areas.shape) as areas:
            sums = RowSums(self.vertex_faces, self._areas(X, None, out=areas))
            try:
                yield sums
            finally:
                sums.valid = False

    def full(self, X, *, by_rows: bool = False):
        """(n, 3) normal sums of every vertex for positions ``X`` (n, 3); stores the face areas.
        With ``by_rows``, the sums as :class:`RowSums` for a frames pass.

        Examples
        --------
        >>> import mr
        >>> m = mr.shapes.grid(2, 2)
        >>> S = VertexNormals(m).full(m.vertices)
        >>> S.shape, S[4].tolist()  # the middle vertex: all four quads
        ((9, 3), [0.0, 0.0, 2.0])
        """
        self.areas = self._areas(X, None)
        return RowSums(self.vertex_faces, self.areas) if by_rows else product(self.vertex_faces, self.areas)

    def update(self, X, changed, faces=None) -> tuple[np.ndarray, np.ndarray]:
        """Normal sums after the vertices ``changed`` moved to their rows of ``X``:
        :meth:`apply` of :meth:`plan`.

        Returns
        -------
        rows : (k,) int64
            Sorted vertices whose sums may have changed (the vertices of the faces around
            ``changed``, and ``changed`` itself).
        sums : (k, 3) float64
            Their new normal sums.

        Examples
        --------
        >>> import mr
        >>> m = mr.shapes.grid(2, 2)
        >>> N = VertexNormals(m); _ = N.full(m.vertices)
        >>> X = m.vertices.copy(); X[4, 2] += 0.5
        >>> rows, sums = N.update(X, np.array([4]))
        >>> rows.tolist(), bool(np.array_equal(sums, VertexNormals(m).full(X)[rows]))
        ([0, 1, 2, 3, 4, 5, 6, 7, 8], True)
        """
        return self.apply(X, self.plan(changed, faces))

    def plan(self, changed: np.ndarray, faces=None) -> NormalsPlan:
        """What an update of the vertices ``changed`` touches: topology only, kept for the next
        call with the same vertices (a drag).

        ``faces``, if the caller knows them (in this object's numbering: the ids in
        :attr:`vertex_faces`), are the faces around ``changed`` without repeats, or more
        faces (recomputing an unchanged face gives its same bits); by default they are found.

        Examples
        --------
        >>> import mr
        >>> N = VertexNormals(mr.shapes.grid(2, 2))
        >>> N.plan(np.array([0])).rows.tolist()   # the corner's quad
        [0, 1, 3, 4]
        """
        changed = self._as_ids(changed)
        # the ids' range is checked when a plan is made (a drag's repeated ids pay nothing)
        return self._plan.get(changed, lambda: self._plan_for(self._in_range(changed), faces))

    def _as_ids(self, changed) -> np.ndarray:
        """``changed`` as a 1-D integer array (an integer array as it is: its range is checked
        by :meth:`_in_range`)."""
        if isinstance(changed, np.ndarray) and changed.ndim == 1 and changed.dtype.kind in "iu":
            return changed
        return as_ids(changed, self.n, "changed vertex ids")

    def _in_range(self, changed: np.ndarray) -> np.ndarray:
        if changed.size and (changed.min() < 0 or changed.max() >= self.n):
            as_ids(changed, self.n, "changed vertex ids")  # (raises, naming the first bad id)
        return changed

    def _plan_for(self, changed, faces=None):
        return self._plan_of_rows(*self._plan_rows(changed, faces))

    def _plan_rows(self, changed, faces):
        """The faces around ``changed`` (or ``faces``), their corners and the sorted rows."""
        if faces is None:
            faces = self._faces.unique(slice_indices(self.vertex_faces, changed))
        if self.quads:
            corners = tuple(c.take(faces) for c in self.corners)
            around = list(corners)
        else:
            corners = None
            around = [self.face_indices[segment_positions(self.face_offsets, faces)]]
        rows = self._rows.unique(np.concatenate(around + [changed.astype(np.int32)]))
        return faces, corners, rows

    def _plan_of_rows(self, faces, corners, rows):
        return NormalsPlan(faces, corners, rows, row_slices(self.vertex_faces, rows))

    def plan_alongside(self, changed: np.ndarray, faces, alongside):
        """:meth:`plan` (without keeping it: the caller does) and ``alongside(rows)`` of its
        rows, which runs on another thread while this one gathers the incidence rows where the
        rows are many (more than :data:`mr._core.parallel.PARALLEL_ROWS`): the editor's level
        gathers its rows of ``P̃`` there.

        Parameters
        ----------
        changed : (k,) int array
            As for :meth:`plan`.
        faces : (f,) int array or None
            As for :meth:`plan`.
        alongside : callable
            Called with the plan's sorted rows (k', ) int64; it must only read shared state.

        Returns
        -------
        plan : NormalsPlan
        other : object
            What ``alongside(plan.rows)`` returned.

        Examples
        --------
        >>> import mr
        >>> N = VertexNormals(mr.shapes.grid(2, 2))
        >>> plan, size = N.plan_alongside(np.array([0]), None, lambda rows: rows.size)
        >>> plan.rows.tolist(), size
        ([0, 1, 3, 4], 4)
        """
        faces, corners, rows = self._plan_rows(self._in_range(self._as_ids(changed)), faces)
        if rows.size < parallel.PARALLEL_ROWS:
            return self._plan_of_rows(faces, corners, rows), alongside(rows)
        job = start(lambda: alongside(rows))
        try:
            plan = self._plan_of_rows(faces, corners, rows)
        except BaseException:
            job.abandon()  # (nothing runs after the error)
            raise
        return plan, job.result()

    def apply(self, X, plan: NormalsPlan) -> tuple[np.ndarray, np.ndarray]:
        """Recompute the areas of ``plan``'s faces for positions ``X``; its rows and their sums.

        Examples
        --------
        >>> import mr
        >>> m = mr.shapes.grid(2, 2)
        >>> N = VertexNormals(m); _ = N.full(m.vertices)
        >>> rows, sums = N.apply(m.vertices, N.plan(np.array([0])))
        >>> sums[0].tolist()   # twice the corner quad's vector area
        [0.0, 0.0, 0.5]
        """
        if plan.corners is not None:
            put_rows(self.areas, plan.faces, _quad_areas(X, *plan.corners))
        else:
            put_rows(self.areas, plan.faces, self._areas(X, plan.faces))
        return plan.rows, product(plan.rows_faces, self.areas)

    def sums(self, rows) -> np.ndarray:
        """(k, 3) normal sums of vertices ``rows`` from the stored face areas.

        Examples
        --------
        >>> import mr
        >>> m = mr.shapes.grid(2, 2)
        >>> N = VertexNormals(m); _ = N.full(m.vertices)
        >>> N.sums(np.array([0, 4])).tolist()
        [[0.0, 0.0, 0.5], [0.0, 0.0, 2.0]]
        """
        return row_product(self.vertex_faces, rows, self.areas)


def unit_vectors(v) -> np.ndarray:
    """``v`` (..., 3) scaled to unit length along its last axis; zero vectors stay zero.

    Examples
    --------
    >>> unit_vectors(np.array([[3.0, 0, 4], [0, 0, 0]])).tolist()
    [[0.6, 0.0, 0.8], [0.0, 0.0, 0.0]]
    """
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-300)


def unit_normals(sums, scale: float = 0.0) -> np.ndarray:
    """Unit normals from normal sums, in place; (0, 0, 1) where a sum's length is at most
    ``1e-14 · scale²`` (a degenerate or isolated vertex).

    Parameters
    ----------
    sums : (k, 3) float
        Area-weighted normal sums (overwritten).
    scale : float
        Length scale of the degeneracy test (the bounding-box diagonal; 0: only zero sums).

    Returns
    -------
    (k, 3) float64
        ``sums``, normalised.

    Examples
    --------
    >>> unit_normals(np.array([[0.0, 0.0, 2.0], [0.0, 0.0, 0.0]])).tolist()
    [[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]]
    """
    for_blocks(len(sums), lambda sl: _put_components(sums[sl], _normalise(np.ascontiguousarray(sums[sl].T), scale)))
    return sums


# The frames are computed block by block in components: a (3, k) array per vector, so that
# every numpy pass runs over contiguous rows of a block that stays in the caches ((k, 3) rows
# would make each broadcast and reduction an inner loop of length 3). Each value is a
# function of its own row only, computed by the same operations in the same order whatever
# the block or the rows asked for, so frames of a few rows equal those rows of a whole
# level's frames bit for bit (the editor's incremental updates rely on it).

def _dot(a, b, scratch):
    """Component-wise dot products of two (3, k) arrays: ``(a0 b0 + a1 b1) + a2 b2``, (k,)."""
    np.multiply(a, b, out=scratch)
    out = scratch[0] + scratch[1]
    out += scratch[2]
    return out


def _normalise(s, scale):
    """(3, k) normal sums → unit normals in place; (0, 0, 1) where degenerate at ``scale``."""
    ln = _dot(s, s, np.empty_like(s))
    np.sqrt(ln, out=ln)
    bad = ln <= 1e-300 + 1e-14 * scale * scale
    if bad.any():
        s[:, bad] = ((0.0,), (0.0,), (1.0,))
        ln[bad] = 1.0
    s /= ln
    return s


def _block_frames(X, sums, neighbours, scale, rows, sl):
    """The frames of one block: positions ``x`` (k, 3) of the block's rows and ``F`` (3, 3, k)
    with ``F[0], F[1], F[2]`` the (3, k) tangents, bitangents and unit normals."""
    if rows is None:
        x, nb = X[sl], neighbours[sl]
    else:
        r = rows[sl]
        x, nb = take_rows(X, r), neighbours.take(r)
    k = len(nb)
    d = np.empty((3, k))
    np.subtract(take_rows(X, nb).T, x.T, out=d)
    F = np.empty((3, 3, k))
    t, b, n = F
    n[...] = sums[sl].T
    _normalise(n, scale)
    # t = d − (d·n) n, the edge to the first neighbour in the tangent plane
    along = _dot(d, n, b)
    np.multiply(along, n, out=t)
    np.subtract(d, t, out=t)
    lt = _dot(t, t, b)
    # degenerate when the tangent keeps less than 1e-12 of the edge: |t|² ≤ 1e-24 |d|², with
    # |d|² = |t|² + (d·n)² (one pass less than a second norm; only the threshold uses it)
    along *= along
    along += lt
    along *= 1e-24
    bad = lt <= along
    bad |= lt == 0
    np.sqrt(lt, out=lt)
    if bad.any():
        # the coordinate axis least aligned with the normal, projected
        n_bad = n[:, bad].T
        ax = np.eye(3)[np.argmin(np.abs(n_bad), axis=1)]
        tt = ax - np.sum(ax * n_bad, axis=1)[:, None] * n_bad
        t[:, bad] = tt.T
        lt[bad] = np.linalg.norm(tt, axis=1)
    t /= lt
    # b = n × t
    np.multiply(n[1], t[2], out=b[0])
    b[0] -= n[2] * t[1]
    np.multiply(n[2], t[0], out=b[1])
    b[1] -= n[0] * t[2]
    np.multiply(n[0], t[1], out=b[2])
    b[2] -= n[1] * t[0]
    return x, F


def _frames_times(F, local):
    """``(l0 t + l1 b) + l2 n`` (3, k) for local coordinates ``local`` (k, 3); consumes ``F``."""
    F *= np.ascontiguousarray(local.T)[:, None, :]
    t, b, n = F
    t += b
    t += n
    return t


def _put_components(out, V, add=None):
    """``out[:] = V.T`` (``+ add``) for ``out`` (k, 3) and ``V`` (3, k): column by column,
    three times faster than numpy's transposed copy into rows of three."""
    for c in range(3):
        if add is None:
            out[:, c] = V[c]
        else:
            np.add(V[c], add[:, c], out=out[:, c])


def tangent_frames(X, sums, neighbours, scale: float, rows=None):
    """Tangent, bitangent and unit normal at ``rows`` (None: every vertex) of positions ``X``.

    The frame of :func:`detail_frames`: the normal is the normalised sum ``sums`` (rows
    aligned with ``rows``; (0, 0, 1) when degenerate at ``scale``), the tangent the direction
    to the vertex's neighbour ``neighbours[row]`` projected onto the tangent plane (the axis
    least aligned with the normal when degenerate), the bitangent normal × tangent.

    Parameters
    ----------
    X : (n, 3) float
    sums : (k, 3) float, or RowSums
        Normal sums of the rows (not modified); :class:`RowSums` for every vertex (``rows`` None).
    neighbours : (n,) int
        :attr:`mr.Mesh.first_neighbour`.
    scale : float
        Length scale of the degeneracy tests.
    rows : (k,) int, optional

    Returns
    -------
    t, b, n : (k, 3) float64 each

    Examples
    --------
    >>> X = np.array([[0.0, 0, 0], [1.0, 0, 0]])
    >>> t, b, n = tangent_frames(X, np.array([[0.0, 0, 2.0], [0, 0, 2.0]]), np.array([1, 0]), 1.0)
    >>> t[0].tolist(), b[0].tolist(), n[0].tolist()
    ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0])
    """
    k = len(sums)
    out = np.empty((3, k, 3))

    def block(sl):
        _, F = _block_frames(X, sums, neighbours, scale, rows, sl)
        for a in range(3):
            _put_components(out[a, sl], F[a])

    for_blocks(k, block)
    return out[0], out[1], out[2]


def frame_vectors(X, sums, neighbours, scale: float, local, rows=None, *, add_positions: bool = False):
    """Global vectors of local coordinates in the :func:`tangent_frames` at ``rows``:
    ``l0 t + l1 b + l2 n``, without storing the frames.

    Parameters
    ----------
    X, sums, neighbours, scale, rows
        As for :func:`tangent_frames`.
    local : (k, 3) float
        Local coordinates (tangent, bitangent, normal), rows aligned with ``rows``.
    add_positions : bool
        Return ``X[rows] +`` the vectors (positions displaced by local details).

    Returns
    -------
    (k, 3) float64

    Examples
    --------
    >>> X = np.array([[0.0, 0, 0], [1.0, 0, 0]])
    >>> sums = np.array([[0.0, 0, 2.0], [0, 0, 2.0]])
    >>> frame_vectors(X, sums[:1], np.array([1, 0]), 1.0, [[0.0, 0.5, 2.0]], np.array([0])).tolist()
    [[0.0, 0.5, 2.0]]
    """
    local = np.asarray(local, dtype=np.float64)
    out = np.empty((len(sums), 3))

    def block(sl):
        x, F = _block_frames(X, sums, neighbours, scale, rows, sl)
        _put_components(out[sl], _frames_times(F, local[sl]), x if add_positions else None)

    for_blocks(len(sums), block)
    return out


def frame_coordinates(X, sums, neighbours, scale: float, vectors, rows=None, *, of_points: bool = False,
                      out=None, positions=None):
    """Local coordinates of global ``vectors`` in the :func:`tangent_frames` at ``rows`` (the
    inverse of :func:`frame_vectors`), without storing the frames.

    Parameters
    ----------
    X, sums, neighbours, scale, rows
        As for :func:`tangent_frames`.
    vectors : (k, 3) float
        Global vectors, rows aligned with ``rows``.
    of_points : bool
        ``vectors`` are points: the coordinates are those of their offsets from ``X[rows]``
        (computed block by block, without an array of offsets).
    out : (k, 3) float64 array, optional
        Where to write the coordinates (may be ``vectors``: a block is read before it is written).
    positions : (k, 3) float64 array, optional
        Also write there the positions the coordinates give, exactly as
        ``frame_vectors(..., add_positions=True)`` computes them (one frames pass for both).

    Returns
    -------
    (k, 3) float64
        The coordinates (``out`` if given).

    Examples
    --------
    >>> X = np.array([[0.0, 0, 0], [1.0, 0, 0]])
    >>> sums = np.array([[0.0, 0, 2.0], [0, 0, 2.0]])
    >>> frame_coordinates(X, sums, np.array([1, 0]), 1.0, [[3.0, 0.0, 1.0], [0, 0, 1.0]]).tolist()
    [[3.0, 0.0, 1.0], [0.0, 0.0, 1.0]]
    >>> frame_coordinates(X, sums, np.array([1, 0]), 1.0, [[3.0, 0.0, 1.0], [0, 0, 1.0]], of_points=True).tolist()  # (1, 0, 1) from vertex 1, whose tangent points to vertex 0
    [[3.0, 0.0, 1.0], [1.0, 0.0, 1.0]]
    """
    vectors = np.asarray(vectors, dtype=np.float64)
    k = len(sums)
    local = np.empty((k, 3)) if out is None else out

    def block(sl):
        x, F = _block_frames(X, sums, neighbours, scale, rows, sl)
        V = np.empty((3, x.shape[0]))
        if of_points:
            np.subtract(vectors[sl].T, x.T, out=V)
        else:
            V[...] = vectors[sl].T
        scratch = np.empty_like(V)
        for c in range(3):
            local[sl, c] = _dot(V, F[c], scratch)
        if positions is not None:
            _put_components(positions[sl], _frames_times(F, local[sl]), x)

    for_blocks(k, block)
    return local


def detail_frames(mesh: Mesh, vertices=None, *, scale: float | None = None) -> np.ndarray:
    """Orthonormal frame per vertex: rows (tangent, bitangent, normal).

    The normal is the area-weighted vertex normal (:func:`vertex_normals`); the tangent is the
    direction to the vertex's first neighbour (:attr:`mr.Mesh.first_neighbour`) projected onto
    the tangent plane; bitangent = normal × tangent. Degenerate cases (zero normal, edge along
    the normal, isolated vertex) fall back to fixed axes, so the frame is always orthonormal and
    a deterministic function of the positions. Local details of a multiresolution hierarchy
    live in these frames, evaluated on the subdivided coarse mesh ``P̃ C``.

    Parameters
    ----------
    mesh : Mesh
        Topology (faces); its positions are used if ``vertices`` is None.
    vertices : (n, 3) float, optional
        Positions to compute frames on (for details: ``P̃ C`` in fine order).
    scale : float, optional
        Length scale of the degeneracy test (default: the bounding-box diagonal of the
        positions the faces use, :meth:`~mr.Mesh.surface_diagonal`: a stray vertex far away
        would make every frame degenerate). The editor passes a fixed scale so that frames of
        a sub-mesh equal the frames of the whole mesh.

    Returns
    -------
    (n, 3, 3) float64
        ``frames[i] @ d`` gives local coordinates, ``local @ frames[i]`` global ones.

    Examples
    --------
    >>> import mr
    >>> F = detail_frames(mr.shapes.grid(2, 2))
    >>> np.allclose(F[0] @ F[0].T, np.eye(3))
    True
    """
    with _frame_inputs(mesh, vertices, scale) as (X, sums, scale, _):
        return np.stack(tangent_frames(X, sums, mesh.first_neighbour, scale), axis=1)


@contextmanager
def _frame_inputs(mesh, vertices, scale):
    """Positions, normal sums (:func:`_row_sums`) and scale of :func:`detail_frames` for the
    ``with`` block (scale: :meth:`~mr.Mesh.surface_diagonal` by default); positions and
    scale times a power of two where the diagonal is outside :data:`FRAME_EXTENTS`
    (:func:`rescaled`: the same frames), and the positions as given."""
    X = _positions(mesh, vertices)
    if scale is not None:
        scale = check_real(scale, "scale", low=0.0, low_open=True, why="a length")
    diagonal = mesh.surface_diagonal(X)
    Xs, factor = rescaled(X, diagonal)
    scale = (diagonal if scale is None else scale) * factor
    with _row_sums(mesh, Xs) as sums:
        yield Xs, sums, scale, X


def local_coordinates(mesh: Mesh, vectors, vertices, *, scale: float | None = None, out=None) -> np.ndarray:
    """(n, 3) ``vectors`` in the :func:`detail_frames` of ``vertices`` on ``mesh``, without the
    (n, 3, 3) frames: ``to_local(vectors, detail_frames(mesh, vertices))`` to rounding.

    ``out`` (an (n, 3) float64 array, which may be ``vectors`` itself) receives the coordinates.

    Examples
    --------
    >>> import mr
    >>> m = mr.shapes.grid(2, 2)
    >>> v = np.random.default_rng(0).normal(size=(9, 3))
    >>> bool(np.allclose(local_coordinates(m, v, m.vertices), to_local(v, detail_frames(m))))
    True
    """
    vectors = _vectors(vectors, mesh.n_vertices, "vectors")
    if out is not None and not (isinstance(out, np.ndarray) and out.shape == vectors.shape
                                and out.dtype == np.float64 and out.flags.c_contiguous and out.flags.writeable):
        raise ParameterError(f"out must be a writeable C-contiguous {vectors.shape} float64 array, got "
                             f"{type(out).__name__}" + (f" of shape {out.shape} and dtype {out.dtype}"
                                                        if isinstance(out, np.ndarray) else ""))
    with _frame_inputs(mesh, vertices, scale) as (X, sums, scale, _):
        return frame_coordinates(X, sums, mesh.first_neighbour, scale, vectors, out=out)


def global_vectors(mesh: Mesh, local, vertices, *, scale: float | None = None,
                   add_positions: bool = False) -> np.ndarray:
    """(n, 3) global vectors of ``local`` coordinates in the :func:`detail_frames` of
    ``vertices`` on ``mesh``, without the (n, 3, 3) frames (the inverse of
    :func:`local_coordinates`): ``to_global(local, detail_frames(mesh, vertices))`` to rounding.

    ``add_positions=True`` returns ``vertices +`` the vectors (the same bits, one pass less).

    Examples
    --------
    >>> import mr
    >>> m = mr.shapes.grid(2, 2)
    >>> v = np.random.default_rng(0).normal(size=(9, 3))
    >>> bool(np.allclose(global_vectors(m, local_coordinates(m, v, m.vertices), m.vertices), v))
    True
    """
    local = _vectors(local, mesh.n_vertices, "local")
    with _frame_inputs(mesh, vertices, scale) as (X, sums, scale, given):
        if X is given:
            return frame_vectors(X, sums, mesh.first_neighbour, scale, local, add_positions=add_positions)
        vectors = frame_vectors(X, sums, mesh.first_neighbour, scale, local)  # (X is rescaled: add the given positions)
        return vectors + given if add_positions else vectors


def to_local(vectors, frames) -> np.ndarray:
    """(n, 3) global vectors → local (tangent, bitangent, normal) coordinates in ``frames`` (n, 3, 3).

    Examples
    --------
    >>> to_local([[1.0, 2.0, 3.0]], np.eye(3)[None]).tolist()
    [[1.0, 2.0, 3.0]]
    """
    frames, vectors = _frames_and(frames, vectors, "vectors")
    return np.einsum("nij,nj->ni", frames, vectors)


def to_global(local, frames) -> np.ndarray:
    """(n, 3) local coordinates → global vectors (the inverse of :func:`to_local`).

    Examples
    --------
    >>> to_global([[1.0, 2.0, 3.0]], np.eye(3)[None]).tolist()
    [[1.0, 2.0, 3.0]]
    """
    frames, local = _frames_and(frames, local, "local")
    return np.einsum("nji,nj->ni", frames, local)


def _frames_and(frames, values, what: str):
    """(n, 3, 3) ``frames`` and (n, 3) ``values`` checked for :func:`to_local` / :func:`to_global`."""
    F = real_array(frames, "frames")
    if F.ndim != 3 or F.shape[1:] != (3, 3):
        raise ParameterError(f"frames must have shape (n, 3, 3), got {F.shape}")
    bad = first_nonfinite_row(F)
    if bad is not None:
        raise ParameterError(f"frames: frame {bad} has a non-finite entry {F[bad].tolist()}")
    return F, _vectors(values, F.shape[0], what)


def median_edge_length(mesh: Mesh, vertices=None) -> float:
    """The median length of the mesh's edges: the typical scale of a remesh's moves.

    Parameters
    ----------
    mesh : Mesh
    vertices : (n, 3) float, optional
        Positions on the mesh's connectivity (default ``mesh.vertices``).

    Returns
    -------
    float

    Examples
    --------
    >>> import mr
    >>> median_edge_length(mr.shapes.grid(4, 4))
    0.25
    """
    X = _positions(mesh, vertices)
    E = mesh.edges
    return float(np.median(np.linalg.norm(X[E[:, 0]] - X[E[:, 1]], axis=1)))


def umbrella_operator(mesh: Mesh) -> sp.csr_array:
    """(n, n) uniform umbrella Laplacian ``L = I − D⁻¹ Adj`` (paper §2; rows of isolated vertices are zero).

    ``L P`` is ``P − M(P)`` with M the uniform average of the full 1-ring (boundary vertices
    included). Not symmetric on irregular meshes (the rows are scaled by 1/valence).

    Examples
    --------
    >>> import mr
    >>> L = umbrella_operator(mr.shapes.grid(3, 3))
    >>> bool(np.allclose(L.sum(axis=1), 0))
    True
    """
    mesh = check_mesh(mesh)
    k = mesh.valence.astype(np.float64)
    inv = np.divide(1.0, k, out=np.zeros_like(k), where=k > 0)
    L = sp.diags_array((k > 0).astype(np.float64)) - sp.diags_array(inv) @ mesh.adjacency.astype(np.float64)
    return sp.csr_array(L)


def umbrella_energy(mesh: Mesh, vertices=None, *, weights=None) -> float:
    """The umbrella energy Σ_P |P − M(P)|² (paper §2), M the uniform 1-ring average or ``weights``.

    Parameters
    ----------
    mesh : Mesh
    vertices : (n,) or (n, d) float, optional
        Positions (default ``mesh.vertices``).
    weights : (n, n) sparse, optional
        Row-stochastic averaging matrix M (for example :func:`mr.fairing.fairing_weights`);
        rows that are all zero (vertices that do not move) are left out of the sum.

    Returns
    -------
    float

    Examples
    --------
    >>> import mr
    >>> umbrella_energy(mr.shapes.grid(3, 3)) > 0
    True
    """
    mesh = check_mesh(mesh)
    V = mesh.vertices if vertices is None else as_points(vertices, mesh.n_vertices, "vertices")[0]
    if weights is None:
        L = umbrella_operator(mesh) @ V
    else:
        from .fairing import check_averaging_weights  # (fairing builds on geometry)

        weights = check_averaging_weights(mesh, weights)
        L = (V - weights @ V)[np.asarray(weights.sum(axis=1)).ravel() > 0]
    # an energy beyond float64 (positions near 1e154 and up) is refused, not returned as inf
    return float(finite_result("umbrella_energy", lambda: np.sum(L * L), V,
                               why="the sum of squares passes the largest float64 (1.8e+308)"))
