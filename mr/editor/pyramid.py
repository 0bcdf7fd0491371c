"""The editable pyramid: positions of every level, kept up to date in time proportional to an edit.

Level 0 holds the coarse positions ``X_0 = C̃ = S⁻¹ C``; level j + 1 holds
``X_{j+1} = B_j + frame(B_j) · D_j`` with ``B_j = P̃_j X_j`` (docs/design.md §7). An edit changes
a few rows of one level; :meth:`Pyramid.propagate` recomputes, level by level, only the rows
that can change:

1. the rows of ``P̃_j`` with a non-zero in a changed column (found from the coarse faces
   around the changed vertices, deduplicated by sorting or a byte mask); with local details,
   every vertex of the fine faces around them, whose normals read those rows (one set for
   all three steps: it holds the first);
2. ``B_j`` on those rows, as a CSR product of their slices of ``indptr``/``indices``/``data``
   (the same additions in the same order as the full product, so the result is bit-identical);
3. with local details, the vector areas of those faces and the frames of those vertices.

A level whose touched rows are a large part of it switches to the full product, which computes
the same numbers. Nothing here ever loops over vertices in Python or scans a whole level unless
the edit touches a sizable part of it.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.sparse as sp

from .._core.parallel import product
from .._core.rows import put_rows, take_rows
from .._core.scratch import Scratch
from .._core.sparse import CsrRows, LastCall, RowSet, SparseRows, segment_positions, slice_indices
from ..geometry import NormalsPlan, VertexNormals, frame_coordinates, frame_vectors

# a level switches to the full product when an edit touches more than this part of its rows
FULL_PRODUCT_FRACTION = 0.35


class LevelPlan(NamedTuple):
    """The topology of one :class:`Level` update (:meth:`Level.plan`)."""

    rows: np.ndarray  # sorted rows recomputed: those of P̃ the changed coarse rows reach, or with local
    # details on a Catmull–Clark level every vertex of the fine faces around them (which hold those)
    P_rows: CsrRows | None  # those rows of P̃ (None: the level takes the full product)
    normals: NormalsPlan | None  # the normal sums' update (local details)
    touched: np.ndarray | None  # sorted rows whose positions are recomputed (None: found by the full product)


class CatmullClarkReach:
    """The fine rows of a Catmull–Clark level's ``P̃`` that changed coarse vertices reach, from
    the level's structure instead of the matrix's transposed pattern.

    A fine vertex reads a coarse vertex ``c`` only if it is a vertex, edge or face point of a
    coarse face around ``c`` (its face point; the edge points of its edges, which average the
    face points; the vertex points of its corners, which average the faces around them). These
    points, found from the coarse faces around the changed vertices (and the vertex points of
    the changed vertices themselves, for isolated ones), are the rows with a
    non-zero in their columns where the smooth rules hold, and a few more along boundaries and
    creases (whose rules read fewer points): recomputing a row that did not change gives its
    same bits, and the table takes a fifth of the memory of the transposed pattern and no
    transpose to build.

    Parameters
    ----------
    unsubdivision : Unsubdivision
        The level's topology (:func:`mr.unsubdivide`): coarse faces, and for every coarse
        corner the fine quad at it.

    Examples
    --------
    >>> import mr
    >>> us = mr.unsubdivide(mr.catmull_clark(mr.shapes.cube()))
    >>> CatmullClarkReach(us).rows_of_columns(np.array([0])).size   # 7 vertex, 9 edge, 3 face points
    19
    """

    def __init__(self, unsubdivision):
        us = unsubdivision
        coarse = us.coarse
        VF = coarse.vertex_face_incidence
        self.vertex_faces = sp.csr_array((np.ones(VF.nnz, bool), VF.indices, VF.indptr), shape=VF.shape)
        self.face_offsets = coarse.face_offsets
        # per coarse corner: the fine vertex point of its vertex and the edge point of the edge
        # to the next corner (every edge of a face is the next edge of one of its corners)
        V, E = us._corners[0], us._corners[1]
        points = np.empty((coarse.n_corners, 2), np.int32)
        points[us.corner, 0] = V
        points[us.corner, 1] = E
        self.corner_points = points
        self.face_point = np.asarray(us.face_point, dtype=np.int32)
        self.vertex_point = np.asarray(us.vertex_of, dtype=np.int32)  # (an isolated vertex has no faces)
        self.face_indices = coarse.face_indices
        self.faces = RowSet(coarse.n_faces)
        self.corners = RowSet(coarse.n_vertices)
        self.rows = RowSet(us.n_fine)

    def rows_of_columns(self, cols: np.ndarray) -> np.ndarray:
        """Sorted fine rows that the coarse vertices ``cols`` may change: the points of the
        coarse faces ``F`` around them (vertex and edge points of their corners, their face
        points) and the vertex points of ``cols`` themselves (an isolated vertex has no faces).

        Examples
        --------
        >>> import mr
        >>> us = mr.unsubdivide(mr.catmull_clark(mr.shapes.cube()))
        >>> CatmullClarkReach(us).rows_of_columns(np.array([0])).size   # 7 vertex, 9 edge, 3 face points
        19
        """
        faces, corners = self._faces_and_corners(cols)
        return self.rows.unique(np.concatenate([self.corner_points.take(corners, axis=0).reshape(-1),
                                                self.face_point.take(faces), self.vertex_point.take(cols)]))

    def centres(self, cols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The vertex points whose fine faces hold every fine face with a corner among the
        points of the coarse faces ``F`` around ``cols``, and the vertex points of ``cols``.

        A fine face is the quad at one coarse corner ``w`` of a coarse face ``g``; it has a
        corner among the points of ``F`` exactly when ``g`` is in ``F`` or ``w`` is a corner
        of ``F``, that is when ``w`` is a corner of ``F``: those quads are the fine faces
        around the vertex points of ``F``'s corners, each once. Their vertices hold
        :meth:`rows_of_columns` (every point of ``F`` is a corner of one of its fine quads),
        with the vertex points of ``cols`` (an isolated vertex has no faces), so the normals'
        update, which finds those vertices anyway, finds the rows too.

        Returns
        -------
        centres : (c,) int32
            Fine vertex points of the corners of the coarse faces around ``cols``.
        own : (k,) int32
            Fine vertex points of ``cols``.

        Examples
        --------
        >>> import mr
        >>> us = mr.unsubdivide(mr.catmull_clark(mr.shapes.cube()))
        >>> centres, own = CatmullClarkReach(us).centres(np.array([0]))
        >>> centres.size, own.tolist() == us.vertex_of[[0]].tolist()   # 7 of the cube's 8 corners
        (7, True)
        """
        corners = self._faces_and_corners(cols)[1]
        return self.vertex_point.take(self.corners.unique(self.face_indices.take(corners))), self.vertex_point.take(cols)

    def _faces_and_corners(self, cols):
        """The coarse faces around ``cols`` (sorted, once each) and their corners' positions."""
        faces = self.faces.unique(slice_indices(self.vertex_faces, cols))
        return faces, segment_positions(self.face_offsets, faces)


class Level:
    """One Catmull–Clark level: ``X_{j+1} = P̃_j X_j + frame(P̃_j X_j) · D_j``.

    Parameters
    ----------
    P : (n_fine, n_coarse) sparse
        The subdivision matrix P̃_j.
    mesh : Mesh
        The level-(j+1) connectivity (its faces, :attr:`mr.Mesh.first_neighbour` for the
        frames' tangents, its vertex-face incidence for their normals).
    local : bool
        Details in local coordinates (else global offsets); they start at zero, :meth:`fit`
        sets them.
    scale : float
        Length scale of the frames' degeneracy test (fixed, so sub-mesh frames equal full ones).
    reach : CatmullClarkReach, optional
        Finds the rows that changed coarse vertices reach, and the vertices whose faces hold
        the faces around them (default: ``P``'s transposed pattern, which knows no faces).
    normals : VertexNormals, optional
        The normal sums' tables of ``mesh`` if already made (local details).

    Examples
    --------
    >>> lvl, X = _example_level()
    >>> lvl.n, lvl.n_coarse
    (26, 8)
    """

    def __init__(self, P, mesh, local: bool, scale: float, reach=None, normals=None):
        self.P = SparseRows(P)
        self.reach = self.P if reach is None else reach
        self.n, self.n_coarse = self.P.shape
        self.details = np.zeros((self.n, 3))
        self.local = bool(local)
        self.scale = float(scale)
        self.first_neighbour = np.asarray(mesh.first_neighbour, dtype=np.int32)
        self.face_indices, self.face_offsets = mesh.face_indices, mesh.face_offsets
        # the frames' normals: area-weighted sums over the faces of B_j, kept incrementally
        self.normals = (normals or VertexNormals(mesh)) if self.local else None
        self.base = np.zeros((self.n, 3))
        self.positions = np.zeros((self.n, 3))
        self._plan = LastCall()  # a drag repeats the same rows: their sets and slices are kept
        self._scratch = Scratch()  # evaluate's B_j (memory the level keeps, mr._core.scratch)

    # ------------------------------------------------------------------ frames
    def _positions_at(self, B, rows, sums):
        """``X_{j+1}`` at ``rows`` (None: every vertex) from ``B_j`` and the details:
        ``B + D · (t, b, n)`` with the frames from the normal ``sums`` of those rows, or
        ``B + D`` for global details. One formula for every path, so all give the same bits."""
        D = self.details if rows is None else take_rows(self.details, rows)
        if not self.local:
            return (B if rows is None else take_rows(B, rows)) + D
        return frame_vectors(B, sums, self.first_neighbour, self.scale, D, rows, add_positions=True)

    # ------------------------------------------------------------------ updates
    def evaluate(self, X):
        """``X_{j+1}`` from ``X_j`` (n_coarse, 3) as a new array; the state is untouched.

        Examples
        --------
        >>> lvl, X = _example_level()
        >>> bool(np.array_equal(lvl.evaluate(X), lvl.positions))
        True
        """
        with self._scratch.lend((self.n, 3)) as B:
            product(self.P.M, X, out=B)
            if not self.local:
                return self._positions_at(B, None, None)
            with self.normals.row_sums(B) as sums:  # (the face areas, too, in memory kept)
                return self._positions_at(B, None, sums)

    def fit(self, X, target) -> None:
        """Set every detail so that the level reproduces ``target`` over ``X_j``: the build.

        ``D_j = frame(B_j)ᵀ (target − B_j)`` with ``B_j = P̃_j X_j``, and the positions from them
        by the formula of every other path, so the state equals what :meth:`full` gives for
        these details bit for bit; the frames are computed once for both.

        Parameters
        ----------
        X : (n_coarse, 3) float
            The coarser level's positions.
        target : (n, 3) float
            The positions to reproduce (the reversed or input positions of this level).

        Examples
        --------
        >>> lvl, X = _example_level()
        >>> target = lvl.positions + 0.01
        >>> lvl.fit(X, target)
        >>> bool(np.allclose(lvl.positions, target)), bool(np.array_equal(lvl.positions, lvl.evaluate(X)))
        (True, True)
        """
        B = self.base = product(self.P.M, X)  # (the product's own array: no copy into fresh pages)
        if not self.local:
            np.subtract(target, B, out=self.details)
            self.positions[...] = self._positions_at(B, None, None)
            return
        frame_coordinates(B, self.normals.full(B, by_rows=True), self.first_neighbour, self.scale, target, of_points=True,
                          out=self.details, positions=self.positions)

    def full(self, X) -> np.ndarray:
        """Recompute the whole level from ``X_j`` (n_coarse, 3), in place (views stay valid);
        return the rows whose positions changed.

        Examples
        --------
        >>> lvl, X = _example_level()
        >>> lvl.full(X).size          # nothing moved since the last full update
        0
        """
        B = self.base
        product(self.P.M, X, out=B)
        positions = self._positions_at(B, None, self.normals.full(B, by_rows=True) if self.local else None)
        ne = positions != self.positions
        changed = np.flatnonzero(ne[:, 0] | ne[:, 1] | ne[:, 2])
        del ne
        self.positions[...] = positions
        return changed

    def update(self, X, cols):
        """Recompute the rows that ``X_j``'s changed rows ``cols`` reach; return them (sorted):
        :meth:`apply` of :meth:`plan`.

        Examples
        --------
        >>> lvl, X = _example_level()
        >>> X[0] += 0.1
        >>> rows = lvl.update(X, np.array([0]))
        >>> bool(np.array_equal(lvl.positions, lvl.evaluate(X))), rows.size < lvl.n
        (True, True)
        """
        return self.apply(X, self.plan(cols))

    def plan(self, cols: np.ndarray) -> LevelPlan:
        """What an update from the coarser level's changed rows ``cols`` touches: topology
        only, so the editor plans the next levels while this one computes, and kept for the
        next call with the same rows (a drag repeats them).

        Examples
        --------
        >>> lvl, X = _example_level()
        >>> plan = lvl.plan(np.array([0]))
        >>> plan.rows.size, plan.P_rows is None   # a cube corner reaches 19 of 26 rows: the full product
        (19, True)
        """
        return self._plan.get(cols, lambda: self._plan_for(cols))

    def _plan_for(self, cols):
        if self.local and hasattr(self.reach, "centres"):
            # the normals' rows hold the rows P̃ reaches (CatmullClarkReach.centres): one set
            # for the product, the normals and the frames
            centres, own = self.reach.centres(cols)
            faces = slice_indices(self.normals.vertex_faces, centres)
            normals, P_rows = self.normals.plan_alongside(own, faces, self._P_rows)
            rows = normals.rows
            if P_rows is None:
                return LevelPlan(rows, None, None, None)
            return LevelPlan(rows, P_rows, normals, rows)
        rows = self.reach.rows_of_columns(cols)
        P_rows = self._P_rows(rows)
        if P_rows is None:
            return LevelPlan(rows, None, None, None)
        if not self.local:
            return LevelPlan(rows, P_rows, None, rows)
        # every vertex of a face around a changed row reads it in its normal (P's pattern
        # knows no faces: the normals find them from the rows)
        normals = self.normals.plan(rows, None)
        return LevelPlan(rows, P_rows, normals, normals.rows)

    def _P_rows(self, rows):
        """``P̃``'s ``rows`` for a plan, or None where the level takes the full product."""
        return None if rows.size > FULL_PRODUCT_FRACTION * self.n else self.P.rows_matrix(rows)

    def apply(self, X, plan: LevelPlan) -> np.ndarray:
        """Recompute ``plan``'s rows from ``X_j`` (n_coarse, 3); return the rows whose
        positions were recomputed (``plan.touched``, or those that changed if the plan is the
        full product).

        Examples
        --------
        >>> lvl, X = _example_level()
        >>> X[0] += 0.1
        >>> rows = lvl.apply(X, lvl.plan(np.array([0])))
        >>> bool(np.array_equal(lvl.positions, lvl.evaluate(X)))
        True
        """
        if plan.P_rows is None:
            return self.full(X)
        rows, B = plan.rows, self.base
        put_rows(B, rows, product(plan.P_rows, X))
        if not self.local:
            put_rows(self.positions, rows, self._positions_at(B, rows, None))
            return rows
        touched, sums = self.normals.apply(B, plan.normals)
        put_rows(self.positions, touched, self._positions_at(B, touched, sums))
        return touched

    def details_for(self, rows, positions):
        """The detail rows that put the level's vertices ``rows`` at ``positions`` (the base
        ``B_j`` and the frames stay as they are: the details absorb an edit at this level).

        The positions they give (:meth:`set_details`) equal ``positions`` up to rounding, and
        are exactly what a full recompute gives.

        Examples
        --------
        >>> lvl, X = _example_level()
        >>> target = lvl.positions[[3]] + [0.0, 0.0, 0.1]
        >>> lvl.set_details(np.array([3]), lvl.details_for(np.array([3]), target))
        >>> bool(np.allclose(lvl.positions[3], target[0])), bool(np.array_equal(lvl.positions, lvl.evaluate(X)))
        (True, True)
        """
        offset = positions - take_rows(self.base, rows)
        if not self.local:
            return offset
        return frame_coordinates(self.base, self.normals.sums(rows), self.first_neighbour, self.scale, offset, rows)

    def set_details(self, rows, details):
        """Replace detail rows and the positions they give (no propagation).

        Examples
        --------
        >>> lvl, X = _example_level()
        >>> lvl.set_details(np.array([2]), np.zeros((1, 3)))
        >>> bool(np.array_equal(lvl.positions[2], lvl.base[2]))
        True
        """
        put_rows(self.details, rows, np.asarray(details, dtype=np.float64))
        put_rows(self.positions, rows, self._positions_at(self.base, rows, self.normals.sums(rows) if self.local else None))


def _example_level():
    """A level of the CC cube with random local details, fully evaluated (for the Examples)."""
    import mr

    cube = mr.shapes.cube()
    fine = mr.catmull_clark(cube)
    details = np.random.default_rng(0).normal(scale=0.01, size=(fine.n_vertices, 3))
    lvl = Level(mr.catmull_clark_matrix(cube), fine, True, fine.bbox_diagonal)
    X = np.array(cube.vertices)
    lvl.details[...] = details
    lvl.full(X)
    return lvl, X
