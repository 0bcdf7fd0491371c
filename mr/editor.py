"""The Figure-13 multiresolution editor with incremental local updates (paper §5.2).

Pipeline (docs/design.md §1)::

    fine F ──reverse CC──▶ coarse C̃ (+ details D_j) ──local fairing S──▶ smooth C = S C̃
    edit C → C'  ──S⁻¹──▶ C̃' = S⁻¹ C'  ──CC + details──▶ F' = P̃ C̃' + D

Because S⁻¹ (:class:`mr.fairing.LocalFairing`) and every Catmull–Clark matrix P̃_j are local,
an edit of a few smooth-coarse vertices changes a bounded set of fine vertices. The editor keeps
every intermediate level and, for an edit, recomputes only the rows that can change:

1. ``rows_0`` = rows of S⁻¹ with a non-zero in an edited column; ``C̃[rows_0] = S⁻¹[rows_0] C'``;
2. per level j: ``B_j[r] = P̃_j[r] X_j`` for the rows r of P̃_j touching the changed coarse
   rows; with local-frame details the frames of every vertex sharing a face with r are
   recomputed too; ``X_{j+1}[r'] = B_j[r'] + frame(B_j)[r'] · D_j[r']``.

Row-subset CSR products sum in the same order as the full product, so the result equals a full
recompute to rounding, and rows outside the support are never written (bit-identical).
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph

from ._core.validation import first_nonfinite_row, real_array
from .errors import MeshError, MeshFileError, ParameterError
from .fairing import LocalFairing
from .mesh import Mesh
from .multires import decompose
from .geometry import detail_frames, to_global

__all__ = ["Editor", "EditResult"]


@dataclass
class EditResult:
    """What an edit changed and what it cost.

    Attributes
    ----------
    changed : (k,) int64
        Fine vertices whose position was recomputed (the support of the edit).
    coarse_changed : (k0,) int64
        Coarse vertices (C̃) recomputed by the local inverse.
    seconds : float
        Wall time of the incremental update.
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
    first_nb: np.ndarray = field(default=None)


class Editor:
    """Edit a fine quad mesh through a smooth coarse mesh with local fairing and local inverse.

    Parameters
    ----------
    fine_mesh : Mesh
        All-quad mesh with subdivision connectivity (e.g. from :func:`mr.semi_regular`).
    levels : int
        Catmull–Clark levels to peel off (:func:`mr.decompose`).
    omega : float
        Mesh ω of the local fairing (Eq. 17), 0 ≤ ω < 1.
    iterations : int
        Fairing iterations (each moves every colour class once).
    details : {"local", "global"}
        Keep details in local frames of the subdivided surface (they turn with an edit) or as
        global vectors.
    method : {"exact", "least-squares", "smooth"}
        Reverse Catmull–Clark method.
    coloring : array_like, optional
        Vertex colouring of the coarse mesh for the fairing (default: bipartite if possible).

    Attributes
    ----------
    smooth : (n_coarse, 3) float64
        The smooth coarse vertices C = S C̃ a user edits (read-only view; use :meth:`move`).
    fine : Mesh
        The current fine mesh.
    multires : Multires
    fairing : LocalFairing
    """

    def __init__(self, fine_mesh: Mesh, levels: int = 1, omega: float = 0.5, iterations: int = 1,
                 details: str = "local", method: str = "exact", coloring=None):
        if not isinstance(fine_mesh, Mesh):
            raise MeshError(f"Editor needs an mr.Mesh, got {type(fine_mesh).__name__}")
        if details not in ("local", "global"):
            raise ParameterError(f"details must be 'local' or 'global', got {details!r}")
        # validate before anything is built; decompose/LocalFairing check the ranges
        if isinstance(omega, (bool, np.bool_)) or not isinstance(omega, (int, float, np.integer, np.floating)):
            raise ParameterError(f"omega must be a number in [0, 1), got {omega!r}")
        if isinstance(iterations, (bool, np.bool_)) or not isinstance(iterations, (int, np.integer)):
            raise ParameterError(f"iterations must be a non-negative integer, got {iterations!r}")
        self.input = fine_mesh
        self.multires = decompose(fine_mesh, levels, method=method, details=details)
        # levels="max" is stored as the number of levels found, so a saved session reloads the same
        self.params = dict(levels=int(self.multires.levels), omega=float(omega), iterations=int(iterations),
                           details=details, method=method)
        self.coarse_mesh = self.multires.coarse
        self.fairing = LocalFairing(self.coarse_mesh, omega=omega, iterations=iterations, coloring=coloring)
        self._S_inv = self.fairing.inverse_matrix().tocsr()
        self._S_inv_csc = self._S_inv.tocsc()
        self._smooth = self.fairing.apply(self.coarse_mesh.vertices)
        self._levels = []
        for us, det in zip(self.multires.unsubdivisions, self.multires.details):
            P = us.subdivision_matrix().tocsr()
            lvl = _Level(P=P, P_csc=P.tocsc(), mesh=us.fine, details=np.asarray(det.vectors),
                         local=det.frame == "local")
            if lvl.local:
                inc = us.fine.vertex_face_incidence
                lvl.face_ring = (inc @ inc.T).tocsr()
                lvl.scale = us.fine.bbox_diagonal
            self._levels.append(lvl)
        self._history: list = []
        self._future: list = []
        self._full_update()

    # ------------------------------------------------------------------ state
    @property
    def smooth(self) -> np.ndarray:
        """(n_coarse, 3) smooth coarse positions (read-only copy semantics: edit with move/set)."""
        v = self._smooth.view()
        v.setflags(write=False)
        return v

    @property
    def smooth_mesh(self) -> Mesh:
        """The smooth coarse control mesh (what the user edits)."""
        return self.coarse_mesh.with_vertices(self._smooth)

    @property
    def coarse(self) -> np.ndarray:
        """(n_coarse, 3) the coarse positions C̃ = S⁻¹ C after the last edit."""
        return self._coarse

    @property
    def fine(self) -> Mesh:
        """The current fine mesh (input faces and vertex order)."""
        X = self._levels[-1].out if self._levels else self._coarse
        return self.input.with_vertices(X)

    def _full_update(self):
        """Recompute every level from the smooth positions (the reference the increments match)."""
        self._coarse = self._S_inv @ self._smooth
        X = self._coarse
        for lvl in self._levels:
            lvl.base = lvl.P @ X
            lvl.out = lvl.base + self._details_global(lvl, lvl.base, None)
            X = lvl.out

    def full_recompute(self) -> Mesh:
        """The fine mesh recomputed from scratch from :attr:`smooth` (for checking increments)."""
        C = self.fairing.inverse(self._smooth)
        return self.input.with_vertices(self.multires.reconstruct(C).vertices)

    def _details_global(self, lvl: _Level, base: np.ndarray, rows):
        if not lvl.local:
            return lvl.details if rows is None else lvl.details[rows]
        if rows is None:
            return to_global(lvl.details, detail_frames(lvl.mesh, base, scale=lvl.scale))
        return to_global(lvl.details[rows], _frames_subset(lvl.mesh, base, rows, lvl.scale))

    # ------------------------------------------------------------------ edits
    def _check_ids(self, ids):
        try:
            ids = np.atleast_1d(np.asarray(ids))
        except (TypeError, ValueError) as exc:
            raise ParameterError(f"vertex ids could not be read as an integer array: {exc}") from None
        if ids.ndim != 1:
            raise ParameterError(f"vertex ids must be a 1-D list of coarse vertex ids, got shape {ids.shape}")
        if ids.size == 0:
            return np.zeros(0, np.int64)
        if not np.issubdtype(ids.dtype, np.integer):
            raise ParameterError(f"vertex ids must be integers, got dtype {ids.dtype}")
        n = self._smooth.shape[0]
        bad = (ids < 0) | (ids >= n)
        if np.any(bad):
            raise ParameterError(f"coarse vertex id {int(ids[bad][0])} is out of range 0..{n - 1}")
        return ids.astype(np.int64)

    def set(self, ids, positions) -> Mesh:
        """Move smooth-coarse vertices ``ids`` to ``positions`` ((k, 3) or (3,)); return the fine mesh."""
        ids = self._check_ids(ids)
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
        """Translate smooth-coarse vertices ``ids`` by ``delta`` ((3,) or (k, 3)); return the fine mesh."""
        ids = self._check_ids(ids)
        d = _as_rows(delta, ids.size, "delta", ids)
        return self.set(ids, self._smooth[ids] + d)

    def move_region(self, center: int, delta, radius: float, falloff: str = "rings") -> Mesh:
        """Move a neighbourhood of ``center`` with a smooth falloff.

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
        """
        if isinstance(center, (bool, np.bool_)) or not isinstance(center, (int, np.integer)):
            raise ParameterError(f"center must be one coarse vertex id (an integer), got {center!r}")
        c = int(self._check_ids([center])[0])
        if isinstance(radius, (bool, np.bool_)) or not isinstance(radius, (int, float, np.integer, np.floating)) \
                or not (np.isfinite(radius) and radius > 0):
            raise ParameterError(f"radius must be a finite positive number, got {radius!r}")
        delta = _as_rows(delta, 1, "delta", [c])[0]
        A = self.coarse_mesh.adjacency.astype(np.float64)
        if falloff == "rings":
            W = A
        elif falloff == "geodesic":
            e = self.coarse_mesh.edges
            ln = np.linalg.norm(self._smooth[e[:, 0]] - self._smooth[e[:, 1]], axis=1)
            n = self._smooth.shape[0]
            W = sp.csr_array((np.r_[ln, ln], (np.r_[e[:, 0], e[:, 1]], np.r_[e[:, 1], e[:, 0]])), shape=(n, n))
        else:
            raise ParameterError(f"falloff must be 'rings' or 'geodesic', got {falloff!r}")
        d = csgraph.dijkstra(W, indices=c, limit=float(radius))  # explores only within radius
        ids = np.flatnonzero(d < radius)
        w = (1 - (d[ids] / radius) ** 2) ** 2
        return self.set(ids, self._smooth[ids] + w[:, None] * np.asarray(delta, float)[None, :])

    def _apply(self, ids, pos) -> EditResult:
        t = time.perf_counter()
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
        """Undo the last edit (no-op if there is none)."""
        if self._history:
            ids, old, new = self._history.pop()
            self._future.append((ids, old, new))
            self.last_edit = self._apply(ids, old)
        return self.fine

    def redo(self) -> Mesh:
        """Redo the last undone edit (no-op if there is none)."""
        if self._future:
            ids, old, new = self._future.pop()
            self._history.append((ids, old, new))
            self.last_edit = self._apply(ids, new)
        return self.fine

    @property
    def can_undo(self) -> bool:
        return bool(self._history)

    @property
    def can_redo(self) -> bool:
        return bool(self._future)

    # ------------------------------------------------------------------ sessions
    def save(self, path) -> Path:
        """Save the editing session (input mesh, parameters, smooth positions, history) as npz.

        The file holds plain arrays (no pickle) and a SHA-256 checksum over them, so a file that
        was modified by hand is refused by :meth:`load`.
        """
        path = Path(path)
        arrays = dict(
            vertices=np.asarray(self.input.vertices), face_indices=self.input.face_indices,
            face_offsets=self.input.face_offsets, smooth=self._smooth,
            params=np.array(json.dumps(self.params)),
        )
        for k, (ids, old, new) in enumerate(self._history):
            arrays[f"h{k}_ids"], arrays[f"h{k}_old"], arrays[f"h{k}_new"] = ids, old, new
        arrays["n_history"] = np.array(len(self._history))
        arrays["checksum"] = np.array(_checksum(arrays))
        np.savez_compressed(path, **arrays)
        return path if path.suffix == ".npz" else path.with_suffix(path.suffix + ".npz")

    @classmethod
    def load(cls, path) -> "Editor":
        """Load a session written by :meth:`save` (checks structure, shapes and checksum)."""
        import io
        import os
        import zipfile

        if not isinstance(path, (str, os.PathLike)):
            raise MeshFileError(f"a session path must be a str or os.PathLike, got {type(path).__name__}")
        path = Path(path)
        if not path.exists():
            raise FileNotFoundError(f"no such session file: {path}")
        if path.is_dir():
            raise MeshFileError(f"{path} is a directory, not an mr editing session")
        raw = path.read_bytes()  # read once: numpy leaks the file handle when np.load fails
        if not raw:
            raise MeshFileError(f"{path} is empty, not an mr editing session")
        if not zipfile.is_zipfile(io.BytesIO(raw)):
            raise MeshFileError(f"{path} is not an mr editing session (not an .npz archive; truncated or garbage)")
        try:
            with np.load(io.BytesIO(raw), allow_pickle=False) as z:
                data = {k: z[k] for k in z.files}
        except Exception as exc:  # zipfile/numpy raise several types for corrupt members
            raise MeshFileError(f"{path} is not an mr editing session ({exc})") from None
        need = {"vertices", "face_indices", "face_offsets", "smooth", "params", "n_history", "checksum"}
        if not need <= set(data):
            raise MeshFileError(f"{path} is not an mr editing session: missing {sorted(need - set(data))}")
        stored = str(data.pop("checksum"))
        if _checksum(data) != stored:
            raise MeshFileError(f"{path}: checksum mismatch, the session file was modified or is corrupt")
        # The checksum catches accidental damage; a file crafted with a fresh checksum must still
        # not crash or load wrong data, so every field is checked as untrusted input.
        try:
            params = json.loads(str(data["params"]))
        except ValueError as exc:
            raise MeshFileError(f"{path}: params are not valid JSON ({exc})") from None
        allowed = {"levels", "omega", "iterations", "details", "method"}
        if not isinstance(params, dict) or not set(params) <= allowed:
            extra = sorted(set(params) - allowed) if isinstance(params, dict) else type(params).__name__
            raise MeshFileError(f"{path}: params must be a mapping with keys {sorted(allowed)}, got {extra}")
        try:
            fine = Mesh.from_flat(data["vertices"], data["face_indices"], data["face_offsets"])
            ed = cls(fine, **params)
        except MeshError as exc:
            raise MeshFileError(f"{path}: the stored mesh or parameters are invalid: {exc}") from None
        smooth = data["smooth"]
        if smooth.shape != ed._smooth.shape or smooth.dtype.kind not in "fi":
            raise MeshFileError(
                f"{path}: smooth positions have shape {smooth.shape} dtype {smooth.dtype}, expected {ed._smooth.shape} float"
            )
        if not np.all(np.isfinite(smooth)):
            v = int(np.flatnonzero(~np.all(np.isfinite(smooth), axis=1))[0])
            raise MeshFileError(f"{path}: smooth position of coarse vertex {v} is not finite: {smooth[v].tolist()}")
        nh = data["n_history"]
        if nh.shape != () or nh.dtype.kind not in "iu" or int(nh) < 0:
            raise MeshFileError(f"{path}: n_history must be a non-negative integer, got {nh!r}")
        n = ed._smooth.shape[0]
        history = []
        for k in range(int(nh)):  # one entry per stored edit
            keys = (f"h{k}_ids", f"h{k}_old", f"h{k}_new")
            if not all(key in data for key in keys):
                raise MeshFileError(f"{path}: history entry {k} of {int(nh)} is missing")
            ids, old, new = (data[key] for key in keys)
            if ids.ndim != 1 or ids.dtype.kind not in "iu" or np.any((ids < 0) | (ids >= n)):
                raise MeshFileError(f"{path}: history entry {k} has invalid coarse vertex ids (valid 0..{n - 1})")
            for name, arr in (("old", old), ("new", new)):
                if arr.shape != (ids.size, 3) or arr.dtype.kind != "f" or not np.all(np.isfinite(arr)):
                    raise MeshFileError(
                        f"{path}: history entry {k}: {name} positions must be finite, shape ({ids.size}, 3); "
                        f"got {arr.shape} {arr.dtype}"
                    )
            history.append((ids.astype(np.int64), old.astype(np.float64), new.astype(np.float64)))
        ed._smooth = np.array(smooth, dtype=np.float64)
        ed._history = history
        ed._full_update()
        return ed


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


def _checksum(arrays: dict) -> str:
    h = hashlib.sha256()
    for k in sorted(arrays):
        a = np.ascontiguousarray(arrays[k])
        h.update(k.encode())
        h.update(str(a.dtype).encode() + str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _touched_rows(M_csc, cols) -> np.ndarray:
    """Sorted unique rows with a non-zero in any of ``cols`` (work ∝ their non-zeros).

    ``M_csc`` may be a CSC matrix (columns sliced) or a symmetric CSR matrix.
    """
    cols = np.asarray(cols, dtype=np.int64)
    if cols.size == 0:
        return cols
    ptr, ind = M_csc.indptr, M_csc.indices
    starts, ends = ptr[cols], ptr[cols + 1]
    lens = ends - starts
    total = int(lens.sum())
    pos = np.repeat(starts - np.cumsum(lens) + lens, lens) + np.arange(total)
    return np.unique(ind[pos]).astype(np.int64)


def _frames_subset(mesh: Mesh, X: np.ndarray, rows: np.ndarray, scale: float) -> np.ndarray:
    """Frames of :func:`mr.reverse.detail_frames` at ``rows`` only, from the faces around them.

    Builds the sub-mesh of the faces incident to ``rows`` (keeping the face order, so each
    vertex's lowest-numbered corner — which defines its tangent — is the same corner) and
    evaluates the frames there. Cost ∝ the number of those faces.
    """
    inc_faces = _touched_rows(_vertex_faces(mesh), rows)
    off = mesh.face_offsets
    sizes = off[inc_faces + 1] - off[inc_faces]
    starts = np.repeat(off[inc_faces] - np.cumsum(sizes) + sizes, sizes) + np.arange(int(sizes.sum()))
    corners = mesh.face_indices[starts]
    # rows in no face (isolated vertices) are kept as isolated vertices of the sub-mesh
    verts = np.unique(np.concatenate([corners, rows]))
    local_idx = np.searchsorted(verts, corners)
    sub_off = np.zeros(inc_faces.size + 1, np.int64)
    np.cumsum(sizes, out=sub_off[1:])
    sub = Mesh.from_flat(X[verts], local_idx.astype(np.int64), sub_off, validate=False)
    frames = detail_frames(sub, X[verts], scale=scale)
    return frames[np.searchsorted(verts, rows)]


def _vertex_faces(mesh: Mesh) -> sp.csc_array:
    """(n_faces, n_vertices) incidence in CSC: column v lists the faces of vertex v (the
    transpose of the topology's cached vertex-face incidence, no copy)."""
    return mesh.vertex_face_incidence.T
