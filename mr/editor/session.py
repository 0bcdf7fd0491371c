"""The editing-session file format: :meth:`mr.Editor.save` / :meth:`mr.Editor.load`.

A session is one ``.npz`` archive of plain arrays (no pickle) holding everything that defines
an editor, so that loading gives a bit-identical editor (state, history, redo stack):

=================  =====================================================================
array              content
=================  =====================================================================
``format``         ``"mr-editor-session 4"``
``vertices``       (n, 3) float64, the input fine mesh ...
``face_indices``   ... its faces as flat corners (c,) int64 ...
``face_offsets``   ... and offsets (m + 1,) int64
``sharp_edges``    (k, 2) int64, its creased edges (vertex pairs) ...
``edge_sharpness`` ... (k,) float64, their OpenSubdiv sharpness (docs/design.md §8)
``vertex_sharpness`` (n,) float64, vertex sharpness (0: none)
``params``         JSON of :attr:`mr.Editor.params` (levels, omega, iterations, details, method, boundary, given creases)
``coloring``       (n_coarse,) int64, the colour classes of the local fairing (Eq. 17)
``smooth``         (n_coarse, 3) float64, the edited smooth coarse positions C'
``n_history``      number of undo steps, stored as ``h{k}_level``, ``h{k}_ids``, ``h{k}_old``, ``h{k}_new``
``n_future``       number of redo steps, stored as ``f{k}_level``, ``f{k}_ids``, ``f{k}_old``, ``f{k}_new``
``fine_sha256``    SHA-256 of the fine positions at save time (the reloaded state is checked)
``checksum``       SHA-256 over every other array (names, dtypes, shapes, bytes)
=================  =====================================================================

An undo step holds the rows that define the state: smooth positions for a level-0 edit, the
detail rows of level j for an edit at level j (local coordinates or global offsets). The state
of the levels is not stored: loading rebuilds the editor from the input mesh, puts every undo
step's new rows back in order, and recomputes the levels (an incremental state equals the full
update bit for bit); the result is compared with ``smooth`` and ``fine_sha256``.
The checksum catches accidental damage; a file crafted with a fresh checksum is still checked
field by field as untrusted input, and anything wrong is a :class:`mr.MeshFileError` naming
the file and the field. Files are written atomically (docs/design.md §3, *Files*).
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import zipfile
from pathlib import Path

import numpy as np

from .._core.files import atomic_path, path_kind
from .._core.validation import first_row_beyond
from ..errors import MeshError, MeshFileError
from ..mesh import Mesh

__all__ = ["FORMAT", "save_session", "load_session"]

FORMAT = "mr-editor-session 4"
# (sessions written before boundary and the coarsest creases were parameters have none: the defaults)
_PARAMS = ("levels", "omega", "iterations", "details", "method", "boundary", "edge_sharpness", "vertex_sharpness")
_REQUIRED = {"format", "vertices", "face_indices", "face_offsets", "sharp_edges", "edge_sharpness",
             "vertex_sharpness", "params", "coloring", "smooth", "n_history", "n_future", "fine_sha256",
             "checksum"}
_STACKS = (("h", "n_history", "history"), ("f", "n_future", "redo"))


def _checksum(arrays: dict) -> str:
    """SHA-256 over the arrays (sorted names, each name, dtype, shape and bytes)."""
    h = hashlib.sha256()
    for k in sorted(arrays):
        a = np.ascontiguousarray(arrays[k])
        h.update(k.encode())
        h.update(str(a.dtype).encode() + str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _fingerprint(X: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(X, dtype=np.float64).tobytes()).hexdigest()


def _write_npz(f, arrays: dict) -> None:
    np.savez_compressed(f, **arrays)


def save_session(editor, path) -> Path:
    """Write ``editor``'s session to ``path`` (``.npz`` appended if missing), atomically.

    Parameters
    ----------
    editor : Editor
    path : str or Path

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    MeshFileError
        If the file cannot be written (the previous file, if any, is left intact).

    Examples
    --------
    >>> import tempfile, pathlib, mr
    >>> ed = mr.Editor(mr.catmull_clark(mr.shapes.torus(6, 4)), levels=1, coloring="greedy")
    >>> p = save_session(ed, pathlib.Path(tempfile.mkdtemp()) / "s.npz")
    >>> load_session(p).fairing.n_classes == ed.fairing.n_classes
    True
    """
    if not isinstance(path, (str, os.PathLike)):
        raise MeshFileError(f"a session path must be a str or os.PathLike, got {type(path).__name__}")
    given = os.fspath(path)
    path = Path(path)
    if not path.name or path.name in (".", "..") or given.endswith(("/", os.sep)):
        raise MeshFileError(f"a session path must name a file, got {given!r} (a folder)")
    if path.suffix.lower() != ".npz":
        path = path.with_name(path.name + ".npz")
    mesh = editor.input
    arrays = dict(
        format=np.array(FORMAT), vertices=np.asarray(mesh.vertices), face_indices=mesh.face_indices,
        face_offsets=mesh.face_offsets, sharp_edges=mesh.edges[mesh.sharp_edges],
        edge_sharpness=mesh.edge_sharpness[mesh.sharp_edges], vertex_sharpness=mesh.vertex_sharpness,
        params=np.array(json.dumps(editor.params)),
        coloring=np.asarray(editor.fairing.coloring, np.int64), smooth=editor._smooth,
        fine_sha256=np.array(_fingerprint(editor.fine.vertices)),
    )
    for prefix, count, stack in zip("hf", ("n_history", "n_future"), (editor._history, editor._future)):
        for k, e in enumerate(stack):
            arrays[f"{prefix}{k}_level"] = np.array(e.level, np.int64)
            arrays[f"{prefix}{k}_ids"], arrays[f"{prefix}{k}_old"], arrays[f"{prefix}{k}_new"] = e.ids, e.old, e.new
        arrays[count] = np.array(len(stack))
    arrays["checksum"] = np.array(_checksum(arrays))
    with atomic_path(path, "editing session") as tmp:
        with open(tmp, "wb") as f:
            _write_npz(f, arrays)
    return path


def _read_arrays(path: Path) -> dict:
    raw = path.read_bytes()  # read once: numpy leaks the file handle when np.load fails
    if not raw:
        raise MeshFileError(f"{path} is empty, not an mr editing session")
    if not zipfile.is_zipfile(io.BytesIO(raw)):
        raise MeshFileError(f"{path} is not an mr editing session (not an .npz archive; truncated or garbage)")
    try:
        with np.load(io.BytesIO(raw), allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except Exception as exc:  # zipfile/numpy raise several types for corrupt members
        raise MeshFileError(f"{path} is not an mr editing session ({exc})") from None


def _stack(path, data, prefix, count_key, name, sizes) -> list:
    """One edit stack (history or redo) of undo steps, checked as untrusted input.

    ``sizes[j]`` is the number of vertices of level j."""
    from .editor import MAX_COORDINATE, _Entry

    nh = data[count_key]
    if nh.shape != () or nh.dtype.kind not in "iu" or int(nh) < 0:
        raise MeshFileError(f"{path}: {count_key} must be a non-negative integer, got {nh!r}")
    out = []
    for k in range(int(nh)):  # one entry per stored edit
        keys = (f"{prefix}{k}_level", f"{prefix}{k}_ids", f"{prefix}{k}_old", f"{prefix}{k}_new")
        if not all(key in data for key in keys):
            raise MeshFileError(f"{path}: {name} entry {k} of {int(nh)} is missing")
        level, ids, old, new = (data[key] for key in keys)
        if level.shape != () or level.dtype.kind not in "iu" or not 0 <= int(level) < len(sizes):
            raise MeshFileError(f"{path}: {name} entry {k} has an invalid level {level!r} (valid 0..{len(sizes) - 1})")
        n = sizes[int(level)]
        if ids.ndim != 1 or ids.dtype.kind not in "iu" or np.any((ids < 0) | (ids >= n)):
            raise MeshFileError(f"{path}: {name} entry {k} has invalid vertex ids of level {int(level)} "
                                f"(valid 0..{n - 1})")
        # the new rows are positions (level 0) or details, bounded as a live edit bounds them
        # (a detail is an offset between two positions within ±MAX_COORDINATE); the old rows are
        # the state before, which the replay checks (a mesh near the bound reverses to smooth
        # positions beyond it)
        bound = MAX_COORDINATE if int(level) == 0 else 4 * MAX_COORDINATE
        for what, arr in (("old", old), ("new", new)):
            if arr.shape != (ids.size, 3) or arr.dtype.kind != "f" or not np.all(np.isfinite(arr)):
                raise MeshFileError(
                    f"{path}: {name} entry {k}: {what} rows must be finite, shape ({ids.size}, 3); "
                    f"got {arr.shape} {arr.dtype}"
                )
            r = first_row_beyond(arr, bound) if what == "new" else None
            if r is not None:
                raise MeshFileError(f"{path}: {name} entry {k}: {what} row of vertex {int(ids[r])} of level "
                                    f"{int(level)} is {arr[r].tolist()}, beyond ±{bound:g} (what an edit may give)")
        out.append(_Entry(int(level), ids.astype(np.int64), old.astype(np.float64), new.astype(np.float64)))
    return out


def load_session(path, cls=None):
    """Read a session written by :func:`save_session` into a new editor.

    Parameters
    ----------
    path : str or Path
    cls : type, optional
        The editor class to build (default :class:`mr.Editor`).

    Returns
    -------
    Editor
        Bit-identical to the saved one: smooth, coarse and fine positions, history, redo stack.

    Raises
    ------
    FileNotFoundError
        If there is no such file.
    MeshFileError
        If the file is not an intact session of this format, or a field is invalid (each
        message names the file and the field).

    Examples
    --------
    >>> import tempfile, pathlib, mr
    >>> ed = mr.Editor(mr.catmull_clark(mr.shapes.torus(6, 4)), levels=1)
    >>> _ = ed.move([0], [0.0, 0.0, 0.1]); _ = ed.undo()
    >>> back = load_session(save_session(ed, pathlib.Path(tempfile.mkdtemp()) / "s.npz"))
    >>> back.can_undo, back.can_redo
    (False, True)
    """
    if cls is None:
        from .editor import Editor as cls
    if not isinstance(path, (str, os.PathLike)):
        raise MeshFileError(f"a session path must be a str or os.PathLike, got {type(path).__name__}")
    path = Path(path)
    kind = path_kind(path, "session file")
    if kind is None:
        raise FileNotFoundError(f"no such session file: {path}")
    if kind == "folder":
        raise MeshFileError(f"{path} is a directory, not an mr editing session")
    data = _read_arrays(path)
    if "format" not in data and {"smooth", "params", "n_history"} <= set(data):
        raise MeshFileError(f"{path} was written by an older mr that did not store the colouring and the "
                            f"redo stack; it cannot be reloaded exactly (re-create the edits and save again)")
    if not _REQUIRED <= set(data):
        raise MeshFileError(f"{path} is not an mr editing session: missing {sorted(_REQUIRED - set(data))}")
    stored = str(data.pop("checksum"))
    if _checksum(data) != stored:
        raise MeshFileError(f"{path}: checksum mismatch, the session file was modified or is corrupt")
    # a file crafted with a fresh checksum must still not crash or load wrong data
    if str(data["format"]) != FORMAT:
        raise MeshFileError(f"{path}: unknown session format {str(data['format'])[:40]!r}, expected {FORMAT!r}")
    try:
        params = json.loads(str(data["params"]))
    except (ValueError, RecursionError) as exc:  # (a crafted "[[[…]]]" nests deeper than the parser goes)
        raise MeshFileError(f"{path}: params are not valid JSON ({exc})") from None
    if not isinstance(params, dict) or not set(params) <= set(_PARAMS):
        extra = sorted(set(params) - set(_PARAMS)) if isinstance(params, dict) else type(params).__name__
        raise MeshFileError(f"{path}: params must be a mapping with keys {sorted(_PARAMS)}, got {extra}")
    coloring = data["coloring"]
    if coloring.ndim != 1 or coloring.dtype.kind not in "iu":
        raise MeshFileError(f"{path}: coloring must be a 1-D integer array, got {coloring.shape} {coloring.dtype}")
    V = data["vertices"]
    if V.ndim != 2 or V.shape[1] != 3 or V.dtype.kind != "f":
        raise MeshFileError(f"{path}: vertices must be an (n, 3) float array, got {V.shape} {V.dtype}")
    vs, n = data["vertex_sharpness"], V.shape[0]
    if vs.shape != (n,) or vs.dtype.kind not in "fiu":
        raise MeshFileError(f"{path}: vertex_sharpness must be one number per vertex, shape ({n},), got "
                            f"{vs.shape} {vs.dtype}")
    try:
        fine = Mesh.from_flat(data["vertices"], data["face_indices"], data["face_offsets"],
                              edge_sharpness=(data["sharp_edges"], data["edge_sharpness"]) if data["sharp_edges"].size else None,
                              vertex_sharpness=(np.flatnonzero(vs), vs[vs != 0]) if np.any(vs != 0) else None)
        ed = cls(fine, **params, coloring=coloring.astype(np.int64))
    except MeshError as exc:
        raise MeshFileError(f"{path}: the stored mesh, parameters or colouring are invalid: {exc}") from None
    smooth = data["smooth"]
    if smooth.shape != ed._smooth.shape or smooth.dtype.kind not in "fi":
        raise MeshFileError(
            f"{path}: smooth positions have shape {smooth.shape} dtype {smooth.dtype}, expected {ed._smooth.shape} float"
        )
    if not np.all(np.isfinite(smooth)):
        v = int(np.flatnonzero(~np.all(np.isfinite(smooth), axis=1))[0])
        raise MeshFileError(f"{path}: smooth position of coarse vertex {v} is not finite: {smooth[v].tolist()}")
    sizes = [ed.level_vertices(j).shape[0] for j in range(ed.levels + 1)]
    history, future = (_stack(path, data, p, key, name, sizes) for p, key, name in _STACKS)
    try:
        ed._replace_history(history, future)
    except MeshFileError as exc:
        raise MeshFileError(f"{path}: {exc}") from None
    if not np.array_equal(ed._smooth, smooth):
        raise MeshFileError(f"{path}: the smooth positions differ from what the stored edits give "
                            f"(the file was crafted or written by a different mr)")
    if _fingerprint(ed.fine.vertices) != str(data["fine_sha256"]):
        raise MeshFileError(f"{path}: the fine mesh recomputed from the session differs from the saved one "
                            f"(a different numpy/scipy build rounds differently, or the file was crafted)")
    return ed
