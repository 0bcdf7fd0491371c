"""The Figure-13 multiresolution editor with incremental local updates (paper §5.2).

Pipeline (docs/design.md §1)::

    fine F ──reverse CC──▶ coarse C̃ (+ details D_j) ──local fairing S──▶ smooth C = S C̃
    edit C → C'  ──S⁻¹──▶ C̃' = S⁻¹ C'  ──CC + details──▶ F' = P̃ C̃' + D

Because S⁻¹ (:class:`mr.fairing.LocalFairing`, Eq. 18) and every Catmull–Clark matrix P̃_j are
local, an edit of a few smooth-coarse vertices changes a bounded set of fine vertices. The
editor keeps every intermediate level and, for an edit, recomputes only the rows that can
change (the cost model of docs/design.md §7):

1. ``rows_0`` = rows of S⁻¹ with a non-zero in an edited column; ``C̃[rows_0] = S⁻¹[rows_0] C'``;
2. per level j: ``B_j[r] = P̃_j[r] X_j`` for the rows r of P̃_j touching the changed coarse
   rows; with local-frame details the frames of every vertex sharing a face with r are
   recomputed too (docs/design.md §5); ``X_{j+1}[r'] = B_j[r'] + frame(B_j)[r'] · D_j[r']``.

Row-subset CSR products sum in the same order as the full product, so the result equals a full
recompute to rounding, and rows outside the support are never written (bit-identical).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph

from .._core.sparse import segment_positions, symmetric_from_edges
from .._core.validation import (as_ids, check_choice, check_int, check_mesh, check_real,
                                first_nonfinite_row, real_array)
from ..errors import ParameterError
from ..fairing import LocalFairing
from ..geometry import detail_frames, to_global
from ..mesh import Mesh
from ..multires import decompose

__all__ = ["Editor", "EditResult"]

DETAILS = ("local", "global")
FALLOFFS = ("rings", "geodesic")


@dataclass
class EditResult:
    """What an edit changed and what it cost (:attr:`Editor.last_edit`).

    Attributes
    ----------
    changed : (k,) int64
        Fine vertices whose position was recomputed (the support of the edit), sorted.
    coarse_changed : (k0,) int64
        Coarse vertices (C̃ = S⁻¹ C', Eq. 18) recomputed by the local inverse, sorted.
    seconds : float
        Wall time of the incremental update.

    Examples
    --------
    >>> import mr
    >>> ed = mr.Editor(mr.catmull_clark(mr.shapes.torus(6, 4)), levels=1)
    >>> _ = ed.move([0], [0.0, 0.0, 0.1])
    >>> ed.last_edit.changed.size < ed.fine.n_vertices
    True
    """

    changed: np.ndarray
    coarse_changed: np.ndarray
    seconds: float


@dataclass
class _Level:
    """One Catmull–Clark level of the pyramid with the arrays the editor keeps."""

    P: sp.csr_array  # (n_fine_j, n_coarse_j) in level-j fine order
    P_csc: sp.csc_array
    mesh: Mesh  # level-j fine topology
    details: np.ndarray  # (n_fine_j, 3) global offsets or local coordinates
    local: bool
    face_ring: sp.csr_array | None = None  # vertices sharing a face (for frame support)
    base: np.ndarray | None = None  # B_j = P̃_j X_j
    out: np.ndarray | None = None  # X_{j+1}
    scale: float = 1.0


class Editor:
    """Edit a fine quad mesh through a smooth coarse mesh with local fairing and local inverse.

    The paper's Figure 13 (§5.2): ``levels`` × reverse Catmull–Clark gives the coarse mesh C̃
    and details D; the local fairing S (Eq. 17) gives the smooth mesh C = S C̃ the user edits;
    an edit C' goes back through the local inverse C̃' = S⁻¹ C' (Eq. 18) and Catmull–Clark plus
    details F' = P̃ C̃' + D, updated incrementally (docs/design.md §1, §7).

    Parameters
    ----------
    fine_mesh : Mesh
        All-quad mesh with subdivision connectivity (e.g. from :func:`mr.semi_regular`).
    levels : int or "max"
        Catmull–Clark levels to peel off (:func:`mr.decompose`).
    omega : float
        Mesh ω of the local fairing (Eq. 17), 0 ≤ ω < 1.
    iterations : int
        Fairing iterations (each moves every colour class once).
    details : {"local", "global"}
        Keep details in local frames of the subdivided surface (they turn with an edit,
        docs/design.md §5) or as global vectors.
    method : {"exact", "least-squares", "smooth"}
        Reverse Catmull–Clark method.
    coloring : (n_coarse,) int array_like or str, optional
        Vertex colouring of the coarse mesh for the fairing, or a method of
        :func:`mr.vertex_coloring` (default: bipartite if possible). Saved with the session.

    Attributes
    ----------
    input : Mesh
        The fine mesh the editor was built from.
    multires : Multires
        The decomposition (coarse level 0 first).
    fairing : LocalFairing
        S and S⁻¹ on the coarse topology.
    params : dict
        ``levels``, ``omega``, ``iterations``, ``details``, ``method`` (``levels`` as a number).
    last_edit : EditResult or None
        What the last edit, undo or redo changed; None before the first one.

    Examples
    --------
    >>> import mr
    >>> fine = mr.catmull_clark(mr.shapes.torus(6, 4), 2)
    >>> ed = mr.Editor(fine, levels=2, omega=0.5)
    >>> ed.smooth.n_vertices, ed.fine.n_vertices
    (24, 384)
    >>> _ = ed.move([3], [0.0, 0.0, 0.2])        # move one smooth-coarse vertex
    >>> bool(np.abs(ed.fine.vertices - ed.full_recompute().vertices).max() < 1e-12)
    True
    >>> _ = ed.undo()
    >>> ed.can_undo, ed.can_redo
    (False, True)
    """

    def __init__(self, fine_mesh: Mesh, levels=1, omega: float = 0.5, iterations: int = 1,
                 details: str = "local", method: str = "exact", coloring=None):
        check_mesh(fine_mesh, "fine_mesh")
        details = check_choice(details, "details", DETAILS)
        # validate before anything is built; decompose checks levels and method
        omega = check_real(omega, "omega", low=0.0, high=1.0, high_open=True, why="the mesh ω of Eq. 17")
        iterations = check_int(iterations, "iterations")
        self.input = fine_mesh
        self.multires = decompose(fine_mesh, levels, method=method, details=details)
        # levels="max" is stored as the number of levels found, so a saved session reloads the same
        self.params = dict(levels=int(self.multires.levels), omega=omega, iterations=iterations,
                           details=details, method=method)
        self._topology = self.multires.coarse  # coarse faces; its positions are C̃ before any edit
        self.fairing = LocalFairing(self._topology, omega=omega, iterations=iterations, coloring=coloring)
        self._S_inv = self.fairing.inverse_matrix().tocsr()
        self._S_inv_csc = self._S_inv.tocsc()
        self._smooth = self.fairing.apply(self._topology.vertices)
        self._levels = []
        for us, det in zip(self.multires.unsubdivisions, self.multires.details):
            P = us.subdivision_matrix().tocsr()
            lvl = _Level(P=P, P_csc=P.tocsc(), mesh=us.fine, details=np.asarray(det.vectors),
                         local=det.frame == "local")
            if lvl.local:
                lvl.face_ring = (us.fine.vertex_face_incidence @ us.fine.face_vertex_incidence).tocsr()
                lvl.scale = us.fine.bbox_diagonal
            self._levels.append(lvl)
        self._history: list = []
        self._future: list = []
        self.last_edit: EditResult | None = None
        self._full_update()

    # ------------------------------------------------------------------ state
    @property
    def smooth(self) -> Mesh:
        """The smooth coarse mesh C = S C̃ a user edits (Figure 13 (c)/(d)); positions via
        ``.vertices`` (n_coarse, 3), read-only: edit with :meth:`move` / :meth:`set`.

        Shares the topology of :attr:`coarse` (a copy of the positions only)."""
        if self._cache.get("smooth") is None:
            self._cache["smooth"] = self._topology.with_vertices(self._smooth)
        return self._cache["smooth"]

    @property
    def coarse(self) -> Mesh:
        """The coarse mesh C̃ = S⁻¹ C after the last edit (Figure 13 (b)/(e)); positions via
        ``.vertices`` (n_coarse, 3)."""
        if self._cache.get("coarse") is None:
            self._cache["coarse"] = self._topology.with_vertices(self._coarse)
        return self._cache["coarse"]

    @property
    def fine(self) -> Mesh:
        """The current fine mesh F' = P̃ C̃' + D (Figure 13 (f); input faces and vertex order)."""
        if self._cache.get("fine") is None:
            X = self._levels[-1].out if self._levels else self._coarse
            self._cache["fine"] = self.input.with_vertices(X)
        return self._cache["fine"]

    @property
    def can_undo(self) -> bool:
        """True if there is an edit to undo."""
        return bool(self._history)

    @property
    def can_redo(self) -> bool:
        """True if there is an undone edit to redo (a new edit clears the redo stack)."""
        return bool(self._future)

    def _full_update(self):
        """Recompute every level from the smooth positions (the reference the increments match)."""
        self._cache = {}
        self._coarse = self._S_inv @ self._smooth
        X = self._coarse
        for lvl in self._levels:
            lvl.base = lvl.P @ X
            lvl.out = lvl.base + self._details_global(lvl, lvl.base, None)
            X = lvl.out

    def full_recompute(self) -> Mesh:
        """The fine mesh recomputed from scratch from :attr:`smooth` (for checking increments).

        Runs S⁻¹ (Eq. 18) on every coarse vertex and :meth:`mr.Multires.reconstruct` on every
        level; the incremental state equals it to rounding.

        Returns
        -------
        Mesh
            Same faces and vertex order as :attr:`fine`.

        Examples
        --------
        >>> import mr
        >>> ed = mr.Editor(mr.catmull_clark(mr.shapes.torus(6, 4)), levels=1)
        >>> ed.full_recompute().n_vertices == ed.fine.n_vertices
        True
        """
        C = self.fairing.inverse(self._smooth)
        return self.input.with_vertices(self.multires.reconstruct(C).vertices)

    def _details_global(self, lvl: _Level, base: np.ndarray, rows):
        if not lvl.local:
            return lvl.details if rows is None else lvl.details[rows]
        if rows is None:
            return to_global(lvl.details, detail_frames(lvl.mesh, base, scale=lvl.scale))
        return to_global(lvl.details[rows], _frames_subset(lvl.mesh, base, rows, lvl.scale))

    # ------------------------------------------------------------------ edits
    def _ids(self, ids) -> np.ndarray:
        return as_ids(ids, self._smooth.shape[0], "coarse vertex ids")

    def set(self, ids, positions) -> Mesh:
        """Move smooth-coarse vertices ``ids`` to ``positions`` and update the fine mesh.

        Parameters
        ----------
        ids : (k,) int array_like
            Smooth-coarse vertex ids (a repeated id: the last position wins).
        positions : (k, 3) or (3,) float
            New positions of C' (a (3,) vector moves every id to the same point).

        Returns
        -------
        Mesh
            The fine mesh after the edit (:attr:`fine`).

        Examples
        --------
        >>> import mr
        >>> ed = mr.Editor(mr.catmull_clark(mr.shapes.torus(6, 4)), levels=1)
        >>> ed.set([0], [1.5, 0.0, 0.0]).n_vertices
        96
        """
        ids = self._ids(ids)
        pos = _as_rows(positions, ids.size, "positions", ids)
        # duplicates: the last one wins, as with numpy assignment
        _, last = np.unique(ids[::-1], return_index=True)
        keep = ids.size - 1 - last
        ids, pos = ids[keep], pos[keep]
        self._history.append((ids, self._smooth[ids].copy(), pos.copy()))
        self._future.clear()
        self.last_edit = self._apply(ids, pos)
        return self.fine

    def move(self, ids, delta) -> Mesh:
        """Translate smooth-coarse vertices ``ids`` by ``delta`` and update the fine mesh.

        Parameters
        ----------
        ids : (k,) int array_like
        delta : (3,) or (k, 3) float

        Returns
        -------
        Mesh
            The fine mesh after the edit.

        Examples
        --------
        >>> import mr
        >>> ed = mr.Editor(mr.catmull_clark(mr.shapes.torus(6, 4)), levels=1)
        >>> _ = ed.move([0, 1], [0.0, 0.0, 0.1])
        >>> ed.can_undo
        True
        """
        ids = self._ids(ids)
        d = _as_rows(delta, ids.size, "delta", ids)
        return self.set(ids, self._smooth[ids] + d)

    def move_region(self, center: int, delta, radius: float, falloff: str = "rings") -> Mesh:
        """Move a neighbourhood of ``center`` with a smooth falloff (Figure 13 (d)).

        Parameters
        ----------
        center : int
            Smooth-coarse vertex that moves by the full ``delta``.
        delta : (3,) float
        radius : float
            In rings (``falloff="rings"``) or in length units along edges (``"geodesic"``,
            Dijkstra over edge lengths of the smooth mesh).
        falloff : {"rings", "geodesic"}
            Weight ``(1 − (d/r)²)²`` of the distance d, zero at and beyond the radius.

        Returns
        -------
        Mesh
            The fine mesh after the edit (one undo step).

        Examples
        --------
        >>> import mr
        >>> ed = mr.Editor(mr.catmull_clark(mr.shapes.torus(8, 6)), levels=1)
        >>> before = ed.smooth.vertices
        >>> _ = ed.move_region(0, [0.0, 0.0, 0.1], radius=2)   # the vertex and its 1-ring
        >>> int(np.count_nonzero(np.any(ed.smooth.vertices != before, axis=1)))
        5
        """
        n = self._smooth.shape[0]
        c = check_int(center, "center (a coarse vertex id)", 0, n - 1)
        radius = check_real(radius, "radius", low=0.0, low_open=True)
        falloff = check_choice(falloff, "falloff", FALLOFFS)
        delta = _as_rows(delta, 1, "delta", [c])[0]
        if falloff == "rings":
            W = self._topology.adjacency.astype(np.float64)
        else:
            e = self._topology.edges
            ln = np.linalg.norm(self._smooth[e[:, 0]] - self._smooth[e[:, 1]], axis=1)
            W = symmetric_from_edges(e, n, ln)
        d = csgraph.dijkstra(W, indices=c, limit=radius)  # explores only within radius
        ids = np.flatnonzero(d < radius)
        w = (1 - (d[ids] / radius) ** 2) ** 2
        return self.set(ids, self._smooth[ids] + w[:, None] * delta[None, :])

    def _apply(self, ids, pos) -> EditResult:
        t = time.perf_counter()
        self._cache = {}
        self._smooth[ids] = pos
        # 1. local inverse: rows of S⁻¹ touching the edited columns
        rows = _touched_rows(self._S_inv_csc, ids)
        self._coarse[rows] = self._S_inv[rows] @ self._smooth
        coarse_changed = rows
        X = self._coarse
        # 2. level by level
        for lvl in self._levels:
            r = _touched_rows(lvl.P_csc, rows)
            lvl.base[r] = lvl.P[r] @ X
            if lvl.local:
                # frames read every vertex of incident faces; the union keeps isolated vertices
                # (in no face, so absent from face_ring), which move with their coarse vertex
                r = np.union1d(r, _touched_rows(lvl.face_ring, r))
            lvl.out[r] = lvl.base[r] + self._details_global(lvl, lvl.base, r)
            X, rows = lvl.out, r
        return EditResult(changed=rows, coarse_changed=coarse_changed, seconds=time.perf_counter() - t)

    def undo(self) -> Mesh:
        """Undo the last edit (no-op if there is none); return the fine mesh.

        Examples
        --------
        >>> import mr
        >>> ed = mr.Editor(mr.catmull_clark(mr.shapes.torus(6, 4)), levels=1)
        >>> before = ed.fine.vertices
        >>> _ = ed.move([0], [0.0, 0.0, 0.1])
        >>> bool(np.array_equal(ed.undo().vertices, before))
        True
        """
        return self._replay(self._history, self._future, 1)

    def redo(self) -> Mesh:
        """Redo the last undone edit (no-op if there is none); return the fine mesh.

        Examples
        --------
        >>> import mr
        >>> ed = mr.Editor(mr.catmull_clark(mr.shapes.torus(6, 4)), levels=1)
        >>> after = ed.move([0], [0.0, 0.0, 0.1]).vertices
        >>> _ = ed.undo()
        >>> bool(np.array_equal(ed.redo().vertices, after))
        True
        """
        return self._replay(self._future, self._history, 2)

    def _replay(self, source: list, target: list, which: int) -> Mesh:
        """Move the top edit ``(ids, old, new)`` of ``source`` onto ``target`` and apply its
        positions ``which`` (1: old, for undo; 2: new, for redo)."""
        if source:
            entry = source.pop()
            target.append(entry)
            self.last_edit = self._apply(entry[0], entry[which])
        return self.fine

    # ------------------------------------------------------------------ sessions
    def save(self, path):
        """Save the editing session atomically (format: :mod:`mr.editor.session`).

        Parameters
        ----------
        path : str or Path
            ``.npz`` is appended if the name does not end with it.

        Returns
        -------
        Path
            The file written.

        Examples
        --------
        >>> import tempfile, pathlib, mr
        >>> ed = mr.Editor(mr.catmull_clark(mr.shapes.torus(6, 4)), levels=1)
        >>> p = ed.save(pathlib.Path(tempfile.mkdtemp()) / "session")
        >>> p.name
        'session.npz'
        """
        from .session import save_session

        return save_session(self, path)

    @classmethod
    def load(cls, path) -> "Editor":
        """Load a session written by :meth:`save`: the same state, history and redo stack.

        Parameters
        ----------
        path : str or Path

        Returns
        -------
        Editor

        Raises
        ------
        FileNotFoundError
            If there is no such file.
        MeshFileError
            If the file is not an intact session (checksum, structure, values).

        Examples
        --------
        >>> import tempfile, pathlib, mr
        >>> ed = mr.Editor(mr.catmull_clark(mr.shapes.torus(6, 4)), levels=1)
        >>> _ = ed.move([0], [0.0, 0.0, 0.1])
        >>> back = mr.Editor.load(ed.save(pathlib.Path(tempfile.mkdtemp()) / "s.npz"))
        >>> bool(np.array_equal(back.fine.vertices, ed.fine.vertices)), back.can_undo
        (True, True)
        """
        from .session import load_session

        return load_session(path, cls)


def _as_rows(values, k: int, name: str, ids=None) -> np.ndarray:
    """``values`` as a fresh finite (k, 3) float array; (3,) and (1, 3) broadcast to k rows."""
    arr = np.array(real_array(values, f"{name} (shape (3,) or ({k}, 3))", kinds="iuf"))
    if arr.shape in ((3,), (1, 3)):
        arr = np.repeat(arr.reshape(1, 3), k, axis=0)
    if arr.shape != (k, 3):
        raise ParameterError(f"{name} must have shape (3,) or ({k}, 3), got {arr.shape}")
    r = first_nonfinite_row(arr)
    if r is not None:
        who = f"coarse vertex {int(ids[r])}" if ids is not None else f"row {r}"
        raise ParameterError(f"{name} must be finite: {who} would move to/by {arr[r].tolist()}")
    return arr


def _touched_rows(M, cols) -> np.ndarray:
    """Sorted unique indices stored in the compressed slices ``cols`` of ``M`` (work ∝ their
    non-zeros): the rows of a CSC matrix with a non-zero in ``cols``, or the columns of the
    CSR rows ``cols`` (for a symmetric or incidence matrix, the same thing)."""
    cols = np.asarray(cols, dtype=np.int64)
    if cols.size == 0:
        return cols
    return np.unique(M.indices[segment_positions(M.indptr, cols)]).astype(np.int64)


def _frames_subset(mesh: Mesh, X: np.ndarray, rows: np.ndarray, scale: float) -> np.ndarray:
    """Frames of :func:`mr.geometry.detail_frames` at ``rows`` only, from the faces around them.

    Builds the sub-mesh of the faces incident to ``rows`` (keeping the face order, so each
    vertex's lowest-numbered corner — which defines its tangent — is the same corner) and
    evaluates the frames there. Cost ∝ the number of those faces.
    """
    inc_faces = _touched_rows(mesh.vertex_face_incidence, rows)  # row v: the faces of v
    off = mesh.face_offsets
    corners = mesh.face_indices[segment_positions(off, inc_faces)]
    # rows in no face (isolated vertices) are kept as isolated vertices of the sub-mesh
    verts = np.unique(np.concatenate([corners, rows]))
    local_idx = np.searchsorted(verts, corners)
    sub_off = np.zeros(inc_faces.size + 1, np.int64)
    np.cumsum(off[inc_faces + 1] - off[inc_faces], out=sub_off[1:])
    sub = Mesh.from_flat(X[verts], local_idx.astype(np.int64), sub_off, validate=False)
    frames = detail_frames(sub, X[verts], scale=scale)
    return frames[np.searchsorted(verts, rows)]
