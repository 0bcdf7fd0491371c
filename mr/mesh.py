"""Polygon meshes with cached, vectorized topology.

Internal form
-------------
Faces of any size are stored *flat with offsets* (the CSR layout): ``face_indices`` holds the
vertex index of every face corner, face ``f`` owns corners ``face_offsets[f]:face_offsets[f+1]``.
We chose this over a padded ``(m, k_max)`` array because every topological quantity is a
per-corner (= per-half-edge) array: the next corner, the half-edge's edge, the corner's face are
all flat arrays of length ``n_corners`` and every algorithm in mr is a gather/scatter over them,
with no masking of padding and no wasted memory on meshes that mix triangles with large n-gons.
A uniform mesh is still handed back as an ``(m, k)`` array by :attr:`Mesh.faces`.

Conventions
-----------
* A *corner* ``c`` is the pair (face ``corner_face[c]``, vertex ``face_indices[c]``); it is also
  the half-edge from ``face_indices[c]`` to ``face_indices[next_corner[c]]``.
* Edges are unique unordered vertex pairs ``edges[e] = (i, j)`` with ``i < j``, numbered in
  lexicographic order; ``corner_edge[c]`` is the edge of half-edge ``c``.
* ``edge_faces[e]`` holds the (up to two) faces of edge ``e``, ``-1`` where there is none.
"""

from __future__ import annotations

from functools import cached_property

import math

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph

from ._core.parallel import for_parts
from ._core.sparse import group_rows
from ._core.validation import first_nonfinite_row
from .errors import MeshError, ParameterError, TopologyError

__all__ = ["Mesh"]


_INDEX_LIMIT = 2**62  # far beyond any real mesh; keeps int64 arithmetic (keys, sums) exact


def _face_of_corner(offsets: np.ndarray, c: int) -> int:
    """Face owning flat corner ``c`` (error messages only)."""
    return int(np.searchsorted(offsets, c, side="right") - 1)


def _index_array(flat: np.ndarray, offsets: np.ndarray, what: str = "faces") -> np.ndarray:
    """Validate flat corner values as vertex indices and return them as int64.

    Integer arrays pass through; float arrays are accepted when every value is a finite whole
    number (OBJ/PLY readers and numpy users produce those); object arrays are accepted when they
    hold Python/numpy integers. Everything else (bool, complex, strings, fractional or
    non-finite values, values beyond int64) raises :class:`~mr.MeshError` naming the face.
    """
    if flat.dtype == object:
        # e.g. an object array of Python ints (pandas, ragged lists): convert once, vectorized
        try:
            conv = np.array(flat.tolist())
        except (TypeError, ValueError):
            conv = flat
        if conv.dtype == object or conv.dtype.kind not in "iuf":
            # error path only: find the first element that is not an integer
            for c, x in enumerate(flat.tolist()):
                if isinstance(x, (bool, np.bool_)) or not isinstance(x, (int, np.integer)):
                    raise MeshError(
                        f"face {_face_of_corner(offsets, c)} has a vertex index {x!r} of type "
                        f"{type(x).__name__}; {what} must hold integer vertex indices"
                    )
        flat = conv
    kind = flat.dtype.kind
    if kind == "b":
        raise MeshError(f"{what} must hold integer vertex indices, got booleans (dtype bool)")
    if kind == "c":
        raise MeshError(f"{what} must hold integer vertex indices, got complex dtype {flat.dtype}")
    if kind in "USV" or kind not in "iuf":
        raise MeshError(f"{what} must hold integer vertex indices, got dtype {flat.dtype}")
    if kind == "f":
        flat = flat.astype(np.float64, copy=False)  # (float16 and float32 cannot hold the limit below)
        with np.errstate(invalid="ignore"):
            bad = ~np.isfinite(flat) | (flat != np.round(flat))
            big = np.abs(flat) >= _INDEX_LIMIT
        if np.any(bad):
            c = int(np.flatnonzero(bad)[0])
            raise MeshError(
                f"face {_face_of_corner(offsets, c)} has a non-integer vertex index {float(flat[c])!r}"
            )
        if np.any(big):
            c = int(np.flatnonzero(big)[0])
            raise MeshError(
                f"face {_face_of_corner(offsets, c)} refers to vertex {float(flat[c])!r}, which is out of range"
            )
    elif kind == "u" and flat.size and flat.dtype.itemsize >= 8:
        big = flat >= _INDEX_LIMIT  # would wrap around when cast to int64
        if np.any(big):
            c = int(np.flatnonzero(big)[0])
            raise MeshError(
                f"face {_face_of_corner(offsets, c)} refers to vertex {int(flat[c])}, which is out of range"
            )
    return flat.astype(np.int64)


def _as_faces(faces):
    """Normalise faces given as an (m, k) array or a sequence of index sequences.

    Returns
    -------
    indices : (c,) int64
        Vertex index of every corner.
    offsets : (m + 1,) int64
        Corner offsets per face.
    """
    if isinstance(faces, (str, bytes)):
        raise MeshError(f"faces must be an (m, k) array or a list of lists of integer vertex indices, got a string {faces!r:.40}")
    if isinstance(faces, np.ndarray) and faces.dtype != object or (
        isinstance(faces, np.ndarray) and faces.ndim == 2
    ):
        arr = faces
        if arr.ndim != 2:
            if arr.size == 0:  # np.zeros(0) and friends: no faces
                return np.zeros(0, np.int64), np.zeros(1, np.int64)
            raise MeshError(
                f"faces must be an (m, k) integer array or a list of index lists; got an array "
                f"of shape {arr.shape}"
            )
        m, k = arr.shape
        # an (m, 0) array is m faces without vertices: validation reports "face 0 has 0 vertices"
        offsets = np.arange(m + 1, dtype=np.int64) * k
        return _index_array(arr.reshape(-1), offsets), offsets
    # A list of index sequences, possibly mixed sizes: one conversion first, which a list of
    # integer faces of one size passes (1M quads: 0.3 s instead of 1.6 s a face at a time)
    if isinstance(faces, (list, tuple)) and faces:
        try:
            arr = np.asarray(faces)
        except (TypeError, ValueError):  # (ragged: face by face below)
            arr = None
        if arr is not None and arr.ndim == 2 and arr.dtype.kind in "iu":
            return _as_faces(arr)
    try:
        faces = list(faces)
    except TypeError:
        raise MeshError(f"faces must be an (m, k) array or a list of index lists, got {type(faces).__name__}") from None
    if len(faces) == 0:
        return np.zeros(0, np.int64), np.zeros(1, np.int64)
    sizes = np.empty(len(faces), np.int64)
    parts = []
    for f, face in enumerate(faces):  # one conversion per face: unavoidable for a Python list input
        if isinstance(face, (str, bytes)):
            raise MeshError(f"face {f} is a string {face!r:.40}, not a sequence of vertex indices")
        try:
            a = np.asarray(face)
        except (TypeError, ValueError) as exc:
            raise MeshError(f"face {f} could not be read as a list of vertex indices: {exc}") from None
        if a.ndim != 1:
            raise MeshError(
                f"face {f} must be a flat sequence of vertex indices, got "
                f"{'a scalar ' + repr(face) if a.ndim == 0 else f'an array of shape {a.shape}'}"
            )
        sizes[f] = a.shape[0]
        parts.append(a)
    offsets = np.zeros(len(faces) + 1, np.int64)
    np.cumsum(sizes, out=offsets[1:])
    # concatenating mixed dtypes (ints and floats) promotes; objects stay objects
    flat = np.concatenate(parts) if any(p.size for p in parts) else np.zeros(0, np.int64)
    return _index_array(flat, offsets), offsets


def _as_vertices(vertices, what: str = "vertices") -> np.ndarray:
    """A fresh (n, 3) float64 copy of real vertex positions (never the caller's buffer)."""
    if isinstance(vertices, (str, bytes)):
        raise MeshError(f"{what} must be an (n, 3) array of numbers, got a string")
    try:
        arr = np.asarray(vertices)
    except (TypeError, ValueError) as exc:
        raise MeshError(f"{what} could not be read as an (n, 3) float array: {exc}") from None
    if arr.dtype.kind in "USV":
        raise MeshError(f"{what} must be numbers, got dtype {arr.dtype}")
    if arr.dtype.kind == "c":
        raise MeshError(f"{what} must be real, got complex dtype {arr.dtype}")
    if arr.dtype.kind == "b":
        raise MeshError(f"{what} must be numbers, got booleans")
    if arr.dtype.kind in "mM":
        raise MeshError(f"{what} must be numbers, got dates or durations (dtype {arr.dtype})")
    try:
        verts = np.array(arr, dtype=np.float64)  # always a copy
    except (TypeError, ValueError, OverflowError) as exc:  # (OverflowError: a Python int beyond float)
        raise MeshError(f"{what} could not be read as an (n, 3) float array: {exc}") from None
    if verts.ndim != 2 or verts.shape[1] != 3:
        if verts.size == 0:
            verts = verts.reshape(0, 3)
        else:
            raise MeshError(f"{what} must have shape (n, 3), got {verts.shape}")
    return verts


_EXTENT_ROWS = 256  # rows folded into one wide row by _block_extent


def _block_extent(B: np.ndarray) -> list:
    """Column minima and maxima of the rows ``B`` (k, d), as [minima, maxima].

    ``B.max(0)`` on an (n, 3) array runs numpy's inner loop three elements at a time (about
    12× slower at a million rows than these ways). A C-contiguous block is seen as rows of
    ``_EXTENT_ROWS · d`` values, reduced elementwise down the block (contiguous, vectorised
    passes: 4.5 ms for 1.2M rows against 12.6 column by column), then across the folded rows;
    any other block column by column. Minima and maxima are exact in any order.
    """
    k, d = B.shape
    m = (k // _EXTENT_ROWS) * _EXTENT_ROWS if B.flags.c_contiguous else 0
    lo, hi = [], []
    if m:
        W = B[:m].reshape(-1, _EXTENT_ROWS * d)
        lo.append(np.minimum.reduce(W, axis=0).reshape(_EXTENT_ROWS, d).min(axis=0))
        hi.append(np.maximum.reduce(W, axis=0).reshape(_EXTENT_ROWS, d).max(axis=0))
    if m < k:
        rest = B[m:]
        lo.append(np.array([c.min() for c in rest.T]))
        hi.append(np.array([c.max() for c in rest.T]))
    return [np.min(lo, axis=0), np.max(hi, axis=0)]


def bbox_diagonal(X: np.ndarray) -> float:
    """Length of the bounding-box diagonal of the rows of ``X`` (n, d); 1.0 if empty or flat.

    Large arrays are reduced in one piece per thread (:func:`_block_extent`).
    """
    if X.shape[0] == 0:
        return 1.0
    extents = []  # (2, d) per piece: column minima and maxima

    def piece(sl):
        extents.append(_block_extent(X[sl]))

    for_parts(X.shape[0], piece, _EXTENT_ROWS)
    ext = np.array(extents)
    # (math.hypot scales: no overflow or underflow of the squares, at 1e200 or at 1e-200)
    d = math.hypot(*(float(h) - float(l) for l, h in zip(ext[:, 0].min(0), ext[:, 1].max(0))))
    return d if d > 0 else 1.0


def faces_repeating_a_vertex(idx: np.ndarray, offsets: np.ndarray, sizes: np.ndarray,
                              max_size: int = 8) -> np.ndarray:
    """Sorted ids of the faces that use a vertex twice.

    The faces of each size k ≤ ``max_size`` form an (n_k, k) table whose columns are compared
    pairwise (1.2M quads: 20 ms, where sorting every (face, vertex) pair took 0.9 s); larger
    faces sort their (face, vertex) pairs.

    Examples
    --------
    >>> faces_repeating_a_vertex(np.array([0, 1, 2, 0, 2, 0]), np.array([0, 3, 6]), np.array([3, 3])).tolist()
    [1]
    """
    m = sizes.size
    if m == 0:
        return np.zeros(0, np.int64)
    lo, hi = int(sizes.min()), int(sizes.max())
    bad = np.zeros(m, bool)
    for k in range(lo, min(hi, max_size) + 1):
        faces = None if lo == hi else np.flatnonzero(sizes == k)
        if faces is not None and faces.size == 0:
            continue
        Q = idx.reshape(m, k) if faces is None else idx[offsets[faces][:, None] + np.arange(k)]
        hit = np.zeros(len(Q), bool)
        for sh in range(1, k // 2 + 1):  # every pair of columns once
            for j in range(k if 2 * sh < k else sh):
                hit |= Q[:, j] == Q[:, (j + sh) % k]
        if faces is None:
            bad = hit
        else:
            bad[faces[hit]] = True
    if hi > max_size:
        big = np.flatnonzero(sizes > max_size)
        nb = sizes[big]
        face = np.repeat(big, nb)
        corner = np.repeat(offsets[big], nb) + np.arange(face.size) - np.repeat(np.cumsum(nb) - nb, nb)
        vertex = idx[corner]
        order = np.lexsort((vertex, face))
        fs, vs = face[order], vertex[order]
        bad[fs[1:][(fs[1:] == fs[:-1]) & (vs[1:] == vs[:-1])]] = True
    return np.flatnonzero(bad)


def _freeze(value):
    """Make the arrays of a cached value read-only (an array, a sparse array's three arrays, or
    a tuple of them): the caches are shared by every mesh with the same faces, and a write
    through one would change all of them."""
    if isinstance(value, np.ndarray):
        value.flags.writeable = False
    elif isinstance(value, tuple):
        for item in value:
            _freeze(item)
    elif hasattr(value, "indptr") and hasattr(value, "data"):  # (a scipy CSR/CSC array)
        for part in (value.data, value.indices, value.indptr):
            part.flags.writeable = False


class _frozen_cached_property(cached_property):
    """``functools.cached_property`` whose value's arrays are made read-only when computed."""

    def __get__(self, instance, owner=None):
        if instance is None:
            return self
        value = super().__get__(instance, owner)
        _freeze(value)
        return value


def _topology_property(name: str, doc: str) -> property:
    """A read-only Mesh property reading ``name`` from the shared topology cache."""
    return property(lambda self: getattr(self._topology, name), doc=doc)


class Mesh:
    """A polygon mesh: vertex positions plus faces of any size, with cached topology.

    Parameters
    ----------
    vertices : (n, 3) array_like of float
        Vertex positions; converted to float64 (copied, never modified).
    faces : (m, k) array_like of int, or sequence of sequences of int
        Faces as vertex-index loops (counter-clockwise seen from outside). Mixed sizes are
        given as a list of index lists.
    validate : bool, default True
        Check indices, face sizes, repeated vertices and finiteness and raise
        :class:`~mr.MeshError` naming the offending face or vertex.
    edge_sharpness : ((k, 2) int, (k,) or scalar float), optional
        Semi-sharp creases, OpenSubdiv's edge sharpness (docs/design.md §8): pairs of vertex
        ids of edges of this mesh and their sharpness (0 smooth, ``>= 10`` infinitely sharp,
        stored as 10; Blender's crease ``c`` is ``mr.creases.from_blender(c) = 10 c²``). An
        ``(n_edges,)`` array aligned with :attr:`edges` is accepted too.
    vertex_sharpness : ((k,) int, (k,) or scalar float), optional
        Vertex (corner) sharpness: vertex ids and values; an ``(n,)`` array is accepted too.

    Notes
    -----
    Topology (edges, rings, boundary, components, manifoldness) is computed on first use with
    vectorized numpy/scipy and cached; every cached quantity is a public read-only property
    (``mesh.edges``, ``mesh.edge_corners``, ``mesh.adjacency``, ...). A Mesh is immutable (use
    :meth:`with_vertices` to get a mesh with the same topology and new positions, which shares
    the cache).

    Examples
    --------
    >>> import mr
    >>> m = mr.Mesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2, 3]])
    >>> m
    Mesh(4 vertices, 1 faces of size 4)
    >>> m.n_edges, m.is_closed, m.euler_characteristic
    (4, False, 1)
    >>> c = mr.Mesh(mr.shapes.cube().vertices, mr.shapes.cube().faces, edge_sharpness=([[0, 1]], [2.0]))
    >>> c.has_creases, float(c.edge_sharpness.max())
    (True, 2.0)
    """

    _edge_sharpness_array = None  # (n_edges,) float64 or None (no creases: nothing stored, no work)
    _edge_sharpness_pairs = None  # or ((k, 2) int64 pairs, (k,) float64 > 0), aligned on first use
    _vertex_sharpness = None  # (n,) float64 or None

    def __init__(self, vertices, faces, *, validate: bool = True, edge_sharpness=None, vertex_sharpness=None):
        verts = _as_vertices(vertices)
        indices, offsets = _as_faces(faces)
        self._vertices = verts
        self._vertices.setflags(write=False)
        self._indices = indices
        self._indices.setflags(write=False)
        self._offsets = offsets
        self._offsets.setflags(write=False)
        self._topology = _Topology(self)
        if validate:
            self._validate()
        if edge_sharpness is not None or vertex_sharpness is not None:
            self._set_sharpness(edge_sharpness, vertex_sharpness)

    # ------------------------------------------------------------------ construction helpers
    @classmethod
    def from_flat(cls, vertices, face_indices, face_offsets, *, validate=True, edge_sharpness=None,
                  vertex_sharpness=None) -> "Mesh":
        """Build a mesh from the flat corner form (see the module docstring).

        Parameters
        ----------
        vertices : (n, 3) array_like of float
        face_indices : (c,) array_like of int
            Vertex index of every face corner, face by face.
        face_offsets : (m + 1,) array_like of int
            Face ``f`` owns corners ``face_offsets[f]:face_offsets[f + 1]``; starts at 0 and
            ends at ``len(face_indices)``.
        validate : bool, default True
            As in :class:`Mesh`.
        edge_sharpness, vertex_sharpness : optional
            Creases, as in :class:`Mesh`.

        Returns
        -------
        Mesh

        Examples
        --------
        >>> import mr
        >>> m = mr.Mesh.from_flat([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]],
        ...                       [0, 1, 2, 0, 2, 3], [0, 3, 6])
        >>> m.faces.tolist()
        [[0, 1, 2], [0, 2, 3]]
        """
        mesh = cls.__new__(cls)
        mesh._vertices = _as_vertices(vertices)
        mesh._vertices.setflags(write=False)
        off = np.asarray(face_offsets)
        if off.ndim != 1 or off.size == 0 or off.dtype.kind not in "iu":
            if (off.ndim == 1 and off.size and off.dtype.kind == "f" and np.all(np.isfinite(off))
                    and np.all(off == np.round(off)) and np.all(np.abs(off) < _INDEX_LIMIT)):
                off = off.astype(np.int64)
            else:
                raise MeshError(
                    f"face_offsets must be a 1-D integer array of length n_faces + 1, got "
                    f"shape {off.shape} dtype {off.dtype}"
                )
        off = np.ascontiguousarray(off, dtype=np.int64)
        idx_in = np.asarray(face_indices)
        if idx_in.ndim != 1:
            if idx_in.size == 0:
                idx_in = idx_in.reshape(0)
            else:
                raise MeshError(f"face_indices must be a 1-D array of corner vertex indices, got shape {idx_in.shape}")
        if off[0] != 0 or off[-1] != idx_in.shape[0]:
            raise MeshError(
                f"face_offsets must start at 0 and end at len(face_indices) = {idx_in.shape[0]}, "
                f"got {int(off[0])} .. {int(off[-1])}"
            )
        if np.any(np.diff(off) < 0):
            f = int(np.flatnonzero(np.diff(off) < 0)[0])
            raise MeshError(f"face_offsets decrease at face {f} ({int(off[f])} -> {int(off[f + 1])})")
        mesh._indices = np.ascontiguousarray(_index_array(idx_in, off, "face_indices"))
        mesh._indices.setflags(write=False)
        mesh._offsets = off
        mesh._offsets.setflags(write=False)
        mesh._topology = _Topology(mesh)
        if validate:
            mesh._validate()
        if edge_sharpness is not None or vertex_sharpness is not None:
            mesh._set_sharpness(edge_sharpness, vertex_sharpness)
        return mesh

    def with_vertices(self, vertices, *, copy: bool = True) -> "Mesh":
        """A mesh with the same faces (and shared topology cache) and new positions.

        Parameters
        ----------
        vertices : (n, 3) array_like of float
            Finite positions, one row per vertex of this mesh (copied).
        copy : bool, keyword-only
            False: a C-contiguous float64 (n, 3) ndarray is taken as it is, without a copy,
            and made read-only (for a fresh array its maker hands over, e.g. a reconstruction's
            result); anything else is still copied.

        Returns
        -------
        Mesh
            Shares this mesh's faces and cached topology: nothing is recomputed.

        Examples
        --------
        >>> import mr
        >>> c = mr.shapes.cube()
        >>> big = c.with_vertices(2 * c.vertices)
        >>> big.edges is c.edges, big.bbox_diagonal / c.bbox_diagonal
        (True, 2.0)
        """
        own = (not copy and isinstance(vertices, np.ndarray) and vertices.dtype == np.float64
               and vertices.ndim == 2 and vertices.shape[1:] == (3,) and vertices.flags.c_contiguous)
        verts = vertices if own else _as_vertices(vertices, "new vertices")
        if verts.shape != self._vertices.shape:
            raise MeshError(
                f"new vertices must have shape {self._vertices.shape} (same topology), got {verts.shape}"
            )
        _check_finite(verts)
        mesh = Mesh.__new__(Mesh)
        mesh._vertices = verts
        mesh._vertices.setflags(write=False)
        mesh._indices = self._indices
        mesh._offsets = self._offsets
        mesh._topology = self._topology  # topology depends on faces only
        mesh._edge_sharpness_array = self._edge_sharpness_array  # read-only arrays: shared
        mesh._edge_sharpness_pairs = self._edge_sharpness_pairs
        mesh._vertex_sharpness = self._vertex_sharpness
        return mesh

    # ------------------------------------------------------------------ creases
    def with_sharpness(self, *, edge_sharpness=None, vertex_sharpness=None) -> "Mesh":
        """The same mesh (positions, faces, shared topology) with new crease sharpness.

        Parameters
        ----------
        edge_sharpness, vertex_sharpness : optional
            As in :class:`Mesh`; None means none (smooth). Values replace this mesh's.

        Returns
        -------
        Mesh

        Raises
        ------
        MeshError
            Naming a pair that is not an edge, a negative or NaN value, or a wrong shape.

        Examples
        --------
        >>> import mr
        >>> c = mr.shapes.cube().with_sharpness(edge_sharpness=([[0, 1], [1, 3]], 10))
        >>> int((c.edge_sharpness == 10).sum()), mr.shapes.cube().has_creases
        (2, False)
        """
        mesh = Mesh.__new__(Mesh)
        mesh._vertices = self._vertices
        mesh._indices = self._indices
        mesh._offsets = self._offsets
        mesh._topology = self._topology
        mesh._set_sharpness(edge_sharpness, vertex_sharpness)
        return mesh

    def _set_sharpness(self, edge_sharpness, vertex_sharpness):
        from .creases import sharpness_array  # (creases builds on this module)

        es = sharpness_array(self, edge_sharpness, "edge") if edge_sharpness is not None else None
        vs = sharpness_array(self, vertex_sharpness, "vertex") if vertex_sharpness is not None else None
        self._edge_sharpness_array = es if es is not None and es.any() else None
        self._edge_sharpness_pairs = None
        self._vertex_sharpness = vs if vs is not None and vs.any() else None

    def _with_sharp_pairs(self, pairs, values, vertex_sharpness=None) -> "Mesh":
        """This mesh with edge sharpness given as trusted vertex pairs of its edges (all values
        > 0), aligned with :attr:`edges` only when read: Catmull–Clark hands its fine mesh the
        children of the sharp coarse edges this way, so a fine mesh whose edges nobody asks for
        never builds its edge table."""
        mesh = Mesh.__new__(Mesh)  # the same read-only arrays and topology (no copy)
        mesh._vertices, mesh._indices, mesh._offsets = self._vertices, self._indices, self._offsets
        mesh._topology = self._topology
        mesh._edge_sharpness_array = None
        mesh._edge_sharpness_pairs = (np.asarray(pairs, np.int64).reshape(-1, 2), np.asarray(values, np.float64))
        if not len(mesh._edge_sharpness_pairs[1]):
            mesh._edge_sharpness_pairs = None
        vs = None if vertex_sharpness is None else np.asarray(vertex_sharpness, np.float64)
        mesh._vertex_sharpness = vs if vs is not None and vs.any() else None
        if mesh._vertex_sharpness is not None:
            mesh._vertex_sharpness.setflags(write=False)
        return mesh

    @property
    def _edge_sharpness(self):
        """(n_edges,) aligned sharpness or None (pairs given by Catmull–Clark aligned here)."""
        if self._edge_sharpness_pairs is not None:
            from .creases import sharpness_array

            self._edge_sharpness_array = sharpness_array(self, self._edge_sharpness_pairs, "edge")
            self._edge_sharpness_pairs = None
        return self._edge_sharpness_array

    @property
    def edge_sharpness(self) -> np.ndarray:
        """(n_edges,) float64: OpenSubdiv sharpness of every edge, aligned with :attr:`edges`.

        0 is smooth, 10 (:data:`mr.creases.INFINITE`) infinitely sharp; zeros when the mesh
        has no creases (docs/design.md §8). Read-only.

        Examples
        --------
        >>> import mr
        >>> mr.shapes.cube().edge_sharpness.shape
        (12,)
        """
        if self._edge_sharpness is None:
            z = np.zeros(self.n_edges)
            z.setflags(write=False)
            return z
        return self._edge_sharpness

    @property
    def vertex_sharpness(self) -> np.ndarray:
        """(n,) float64: OpenSubdiv vertex sharpness (0 where none; > 0 makes a corner). Read-only.

        Examples
        --------
        >>> import mr
        >>> mr.shapes.cube().with_sharpness(vertex_sharpness=([0], [10])).vertex_sharpness[:2].tolist()
        [10.0, 0.0]
        """
        if self._vertex_sharpness is None:
            z = np.zeros(self.n_vertices)
            z.setflags(write=False)
            return z
        return self._vertex_sharpness

    @property
    def has_creases(self) -> bool:
        """True if any edge or vertex sharpness is positive.

        Examples
        --------
        >>> import mr
        >>> mr.shapes.cube().has_creases
        False
        """
        return (self._edge_sharpness_array is not None or self._edge_sharpness_pairs is not None
                or self._vertex_sharpness is not None)

    @property
    def sharp_edges(self) -> np.ndarray:
        """(k,) int64: indices (into :attr:`edges`) of the edges with sharpness > 0.

        Examples
        --------
        >>> import mr
        >>> mr.shapes.cube().with_sharpness(edge_sharpness=([[1, 0]], [1.5])).sharp_edges.tolist()
        [0]
        """
        if self._edge_sharpness is None:
            return np.zeros(0, np.int64)
        return np.flatnonzero(self._edge_sharpness > 0)

    def _validate(self):
        n = len(self._vertices)
        _check_finite(self._vertices)
        sizes = np.diff(self._offsets)
        if np.any(sizes < 3):
            f = int(np.flatnonzero(sizes < 3)[0])
            raise MeshError(f"face {f} has {sizes[f]} vertices; every face needs at least 3")
        idx = self._indices
        if idx.size:
            bad = (idx < 0) | (idx >= n)
            if np.any(bad):
                c = int(np.flatnonzero(bad)[0])
                f = int(self.corner_face[c])
                raise MeshError(
                    f"face {f} refers to vertex {int(idx[c])}, but the mesh has {n} vertices "
                    f"(valid indices 0..{n - 1})"
                )
            repeats = faces_repeating_a_vertex(idx, self._offsets, sizes)
            if repeats.size:
                f = int(repeats[0])
                corners = self.face(f)
                u, k = np.unique(corners, return_counts=True)
                raise MeshError(
                    f"face {f} uses vertex {int(u[k > 1][0])} more than once: {corners.tolist()}"
                )

    # ------------------------------------------------------------------ basic arrays
    @property
    def vertices(self) -> np.ndarray:
        """(n, 3) float64 vertex positions, read-only.

        Examples
        --------
        >>> import mr
        >>> mr.shapes.cube().vertices.shape
        (8, 3)
        """
        return self._vertices

    @property
    def face_indices(self) -> np.ndarray:
        """(c,) int64: vertex index of every face corner, face by face (read-only).

        With :attr:`face_offsets` this is the flat form every algorithm uses, for any mix of
        face sizes.

        Examples
        --------
        >>> import mr
        >>> m = mr.shapes.mixed_patch()
        >>> m.face_indices[m.face_offsets[2]:m.face_offsets[3]].tolist()
        [3, 4, 6]
        """
        return self._indices

    @property
    def face_offsets(self) -> np.ndarray:
        """(m + 1,) int64: face ``f`` owns corners ``face_offsets[f]:face_offsets[f + 1]``.

        Examples
        --------
        >>> import mr
        >>> mr.shapes.mixed_patch().face_offsets.tolist()
        [0, 4, 8, 11, 16, 20]
        """
        return self._offsets

    @_frozen_cached_property
    def face_sizes(self) -> np.ndarray:
        """(m,) int64: number of vertices of each face.

        Examples
        --------
        >>> import mr
        >>> mr.shapes.mixed_patch().face_sizes.tolist()
        [4, 4, 3, 5, 4]
        """
        return np.diff(self._offsets)

    @property
    def n_vertices(self) -> int:
        """Number of vertices (isolated ones included).

        The counts ``n_vertices``, ``n_faces``, ``n_corners`` (face corners = half-edges) and
        ``n_edges`` (unique undirected edges).

        Examples
        --------
        >>> import mr
        >>> c = mr.shapes.cube()
        >>> c.n_vertices, c.n_faces, c.n_corners, c.n_edges
        (8, 6, 24, 12)
        """
        return int(self._vertices.shape[0])

    @property
    def n_faces(self) -> int:
        """Number of faces (see :attr:`n_vertices` for all counts)."""
        return int(self._offsets.shape[0] - 1)

    @property
    def n_corners(self) -> int:
        """Number of face corners, i.e. half-edges (see :attr:`n_vertices`)."""
        return int(self._indices.shape[0])

    @property
    def n_edges(self) -> int:
        """Number of unique undirected edges (see :attr:`n_vertices`)."""
        return int(self.edges.shape[0])

    @_frozen_cached_property
    def is_uniform(self) -> bool:
        """True if all faces have the same size (then :attr:`faces` is an (m, k) array).

        Examples
        --------
        >>> import mr
        >>> mr.shapes.cube().is_uniform, mr.shapes.mixed_patch().is_uniform
        (True, False)
        """
        s = self.face_sizes
        return s.size == 0 or bool(np.all(s == s[0]))

    @property
    def faces(self) -> np.ndarray:
        """(m, k) int64 faces of a mesh whose faces all have k corners (read-only view).

        Always an array: a mesh with mixed face sizes has no (m, k) form and raises
        :class:`~mr.TopologyError` naming the sizes; use :attr:`face_indices` with
        :attr:`face_offsets` (the flat form every algorithm uses), :meth:`padded_faces` or
        :meth:`face_list` there.

        Examples
        --------
        >>> import mr
        >>> mr.shapes.cube().faces.shape
        (6, 4)
        """
        if self.is_uniform:
            k = int(self.face_sizes[0]) if self.n_faces else 3
            return self._indices.reshape(-1, k)
        sizes = np.unique(self.face_sizes).tolist()
        first = int(np.flatnonzero(self.face_sizes != self.face_sizes[0])[0])
        raise TopologyError(
            f"Mesh.faces needs faces of one size, this mesh has sizes {sizes} (face {first} has "
            f"{int(self.face_sizes[first])} corners, face 0 has {int(self.face_sizes[0])}); use "
            f"face_indices/face_offsets, padded_faces() or face_list()")

    def face(self, f: int) -> np.ndarray:
        """Vertex indices of face ``f`` (negative ``f`` counts from the end, as in Python).

        Parameters
        ----------
        f : int

        Returns
        -------
        (k,) int64
            A read-only view of the face's corners.

        Examples
        --------
        >>> import mr
        >>> mr.shapes.mixed_patch().face(-1).tolist()
        [2, 8, 9, 5]
        """
        m = self.n_faces
        if isinstance(f, (bool, np.bool_)) or not isinstance(f, (int, np.integer)):
            raise MeshError(f"face index must be an integer, got {f!r}")
        if not -m <= f < m:
            raise MeshError(f"face {int(f)} does not exist: the mesh has {m} faces (valid indices 0..{m - 1})")
        f = int(f) % m
        return self._indices[self._offsets[f] : self._offsets[f + 1]]

    def face_list(self) -> list[list[int]]:
        """Faces as a list of Python lists (for libraries that want that).

        Examples
        --------
        >>> import mr
        >>> mr.shapes.mixed_patch().face_list()[2]
        [3, 4, 6]
        """
        return [a.tolist() for a in np.split(self._indices, self._offsets[1:-1])] if self.n_faces else []

    def padded_faces(self, fill: int = -1) -> np.ndarray:
        """Faces as one (m, k_max) int64 array, ``fill`` after the last vertex of shorter faces.

        Parameters
        ----------
        fill : int, default -1

        Examples
        --------
        >>> import mr
        >>> mr.shapes.mixed_patch().padded_faces()[2].tolist()
        [3, 4, 6, -1, -1]
        """
        if isinstance(fill, (bool, np.bool_)) or not isinstance(fill, (int, np.integer)):
            raise ParameterError(f"fill must be an integer (a vertex id or a marker such as -1), got {fill!r:.40}")
        m = self.n_faces
        kmax = int(self.face_sizes.max()) if m else 0
        out = np.full((m, kmax), fill, np.int64)
        out[self.corner_face, self.corner_local] = self._indices
        return out

    def __repr__(self):
        sizes = np.unique(self.face_sizes)
        return (
            f"Mesh({self.n_vertices} vertices, {self.n_faces} faces of size "
            f"{'/'.join(map(str, sizes.tolist())) or '-'})"
        )

    def derived(self, key: str, make):
        """``make(self)``, computed once per face set and kept with the topology cache (so
        every :meth:`with_vertices` copy shares it): for operators that depend on the faces
        only, such as :class:`mr.geometry.VertexNormals`.

        Examples
        --------
        >>> import mr
        >>> c = mr.shapes.cube()
        >>> c.derived("faces", lambda m: m.n_faces), c.with_vertices(2 * c.vertices).derived("faces", None)
        (6, 6)
        """
        cache = self._topology.__dict__.setdefault("_derived", {})
        if key not in cache:
            cache[key] = make(self)
        return cache[key]

    def edge_ids(self, pairs) -> np.ndarray:
        """(k,) int64: the index in :attr:`edges` of every vertex pair ``(i, j)`` (either
        order), -1 where the pair is not an edge of the mesh.

        Parameters
        ----------
        pairs : (k, 2) array_like of int

        Examples
        --------
        >>> import mr
        >>> mr.shapes.cube().edge_ids([[1, 0], [0, 7]]).tolist()
        [0, -1]
        """
        P = np.asarray(pairs)
        if P.size and (P.dtype.kind not in "iu" or P.shape[-1] != 2):
            raise ParameterError(f"pairs must be a (k, 2) array of vertex ids, got {P.dtype} of shape {P.shape}")
        P = P.astype(np.int64, copy=False).reshape(-1, 2)
        n = max(self.n_vertices, 1)
        lo, hi = P.min(axis=1), P.max(axis=1)
        key = lo * n + hi
        E = self.edges
        out = np.full(len(P), -1, np.int64)
        if E.size == 0 or P.size == 0:
            return out
        ekey = E[:, 0] * n + E[:, 1]  # ascending: the edges are sorted
        pos = np.minimum(np.searchsorted(ekey, key), ekey.size - 1)
        hit = (ekey[pos] == key) & (lo >= 0) & (hi < self.n_vertices)
        out[hit] = pos[hit]
        return out

    def derived_from_positions(self, key: str, make):
        """``make(self)``, computed once per mesh object and kept with it: for structures of
        its geometry (positions and faces, both fixed for the object's life), such as the VTK
        surface and cell locator of :func:`mr.remesh.closest_points`. A :meth:`with_vertices`
        copy starts without them.

        Examples
        --------
        >>> import mr
        >>> c = mr.shapes.cube()
        >>> c.derived_from_positions("top", lambda m: float(m.vertices[:, 2].max()))
        1.0
        >>> c.with_vertices(2 * c.vertices).derived_from_positions("top", lambda m: float(m.vertices[:, 2].max()))
        2.0
        """
        cache = self.__dict__.setdefault("_derived_from_positions", {})
        if key not in cache:
            cache[key] = make(self)
        return cache[key]

    def copy(self) -> "Mesh":
        """A mesh with copies of the arrays and a fresh (empty) topology cache.

        Examples
        --------
        >>> import mr
        >>> c = mr.shapes.cube()
        >>> d = c.copy()
        >>> d.vertices is c.vertices, bool((d.vertices == c.vertices).all())
        (False, True)
        """
        m = Mesh.from_flat(self._vertices.copy(), self._indices.copy(), self._offsets.copy(), validate=False)
        m._edge_sharpness_array = None if self._edge_sharpness is None else self._edge_sharpness.copy()
        m._vertex_sharpness = None if self._vertex_sharpness is None else self._vertex_sharpness.copy()
        return m

    # ------------------------------------------------------------------ per-corner arrays
    @_frozen_cached_property
    def corner_face(self) -> np.ndarray:
        """(c,) int64: face of every corner.

        The per-corner arrays ``corner_face``, ``corner_local`` (position inside the face),
        ``next_corner`` and ``prev_corner`` (same face, wrapping) index the flat
        :attr:`face_indices`; corner ``c`` is also the half-edge
        ``face_indices[c] -> face_indices[next_corner[c]]``.

        Examples
        --------
        >>> import mr
        >>> m = mr.Mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], [[0, 1, 2], [1, 3, 2]])
        >>> m.corner_face.tolist(), m.corner_local.tolist()
        ([0, 0, 0, 1, 1, 1], [0, 1, 2, 0, 1, 2])
        >>> m.next_corner.tolist(), m.prev_corner.tolist()
        ([1, 2, 0, 4, 5, 3], [2, 0, 1, 5, 3, 4])
        """
        return np.repeat(np.arange(self.n_faces, dtype=np.int64), self.face_sizes)

    @_frozen_cached_property
    def corner_local(self) -> np.ndarray:
        """(c,) int64: position of every corner inside its face (0 .. size-1); see :attr:`corner_face`."""
        return np.arange(self.n_corners, dtype=np.int64) - self._offsets[:-1][self.corner_face]

    @_frozen_cached_property
    def next_corner(self) -> np.ndarray:
        """(c,) int64: the next corner of the same face (wrapping); see :attr:`corner_face`."""
        nxt = np.arange(1, self.n_corners + 1, dtype=np.int64)
        if self.n_faces:
            nxt[self._offsets[1:] - 1] = self._offsets[:-1]
        return nxt

    @_frozen_cached_property
    def prev_corner(self) -> np.ndarray:
        """(c,) int64: the previous corner of the same face (wrapping); see :attr:`corner_face`."""
        prv = np.arange(-1, self.n_corners - 1, dtype=np.int64)
        if self.n_faces:
            prv[self._offsets[:-1]] = self._offsets[1:] - 1
        return prv

    # ------------------------------------------------------------------ topology (cached, shared)
    # Each is computed on first use and shared by every mesh made with with_vertices.
    edges = _topology_property("edges", """(E, 2) int64: unique undirected edges ``(i, j)``, ``i < j``, sorted.

        Examples
        --------
        >>> import mr
        >>> mr.shapes.cube().edges[:3].tolist()
        [[0, 1], [0, 2], [0, 4]]
        """)
    corner_edge = _topology_property("corner_edge", """(c,) int64: the edge of each half-edge (corner).

        Examples
        --------
        >>> import mr
        >>> c = mr.shapes.cube()
        >>> c.edges[c.corner_edge[0]].tolist(), c.face(0)[:2].tolist()
        ([0, 1], [0, 1])
        """)
    edge_face_count = _topology_property("edge_face_count", """(E,) int64: number of faces of each edge (1 on the boundary, 3+ non-manifold).

        Examples
        --------
        >>> import mr
        >>> sorted(set(mr.shapes.grid(2, 2).edge_face_count.tolist()))
        [1, 2]
        """)
    edge_faces = _topology_property("edge_faces", """(E, 2) int64: the (first two) faces of each edge, -1 where there is none.

        Examples
        --------
        >>> import mr
        >>> mr.shapes.grid(2, 1).edge_faces.tolist()[:2]
        [[0, -1], [0, -1]]
        """)
    edge_corners = _topology_property("edge_corners", """(E, 2) int64: the (first two) half-edges (corners) of each edge, -1 where there is none.

        ``face_indices[edge_corners[e, k]]`` is where half-edge k of edge e starts; on a
        consistently oriented interior edge the two half-edges point opposite ways.

        Examples
        --------
        >>> import mr
        >>> c = mr.shapes.cube()
        >>> h1, h2 = c.edge_corners[0]
        >>> a = c.face_indices
        >>> (a[h1], a[c.next_corner[h1]]) == (a[c.next_corner[h2]], a[h2])
        True
        """)
    adjacency = _topology_property("adjacency", """(n, n) int8 csr_array: the 1-ring adjacency (1 where an edge joins i and j).

        Examples
        --------
        >>> import mr
        >>> mr.shapes.cube().adjacency[[0]].indices.tolist()
        [1, 2, 4]
        """)
    valence = _topology_property("valence", """(n,) int64: number of edges at each vertex.

        Examples
        --------
        >>> import mr
        >>> mr.shapes.torus(4, 3).valence[:4].tolist()
        [4, 4, 4, 4]
        """)
    boundary_edges = _topology_property("boundary_edges", """(B,) int64: indices of the edges with one face.

        Examples
        --------
        >>> import mr
        >>> mr.shapes.grid(2, 2).boundary_edges.size, mr.shapes.cube().boundary_edges.size
        (8, 0)
        """)
    is_boundary_vertex = _topology_property("is_boundary_vertex", """(n,) bool: the vertex lies on a boundary edge.

        Examples
        --------
        >>> import mr
        >>> int(mr.shapes.grid(2, 2).is_boundary_vertex.sum())
        8
        """)
    vertex_face_count = _topology_property("vertex_face_count", """(n,) int64: number of faces at each vertex (0 for an isolated vertex).

        Examples
        --------
        >>> import mr
        >>> mr.shapes.grid(2, 2).vertex_face_count.tolist()
        [1, 2, 1, 2, 4, 2, 1, 2, 1]
        """)
    components = _topology_property("components", """(n,) int64: connected-component label of each vertex (see :attr:`n_components`).

        Examples
        --------
        >>> import mr
        >>> import numpy as np
        >>> c = mr.shapes.cube()
        >>> two = mr.Mesh(np.vstack([c.vertices, c.vertices + 3]), np.vstack([c.faces, c.faces + 8]))
        >>> two.n_components, two.components[[0, 8]].tolist()
        (2, [0, 1])
        """)
    n_components = _topology_property("n_components", """Number of connected components (an isolated vertex is one); see :attr:`components`.""")
    nonmanifold_edges = _topology_property("nonmanifold_edges", """(k,) int64: edges with three or more faces.

        Examples
        --------
        >>> import mr
        >>> import numpy as np
        >>> fin = mr.Mesh(np.eye(5, 3), [[0, 1, 2], [0, 1, 3], [0, 1, 4]])
        >>> fin.nonmanifold_edges.tolist(), fin.is_manifold
        ([0], False)
        """)
    nonmanifold_vertices = _topology_property("nonmanifold_vertices", """(k,) int64: vertices whose faces form two or more fans (a "bowtie").

        Empty while the mesh has non-manifold edges (fans are only defined without them).

        Examples
        --------
        >>> import mr
        >>> import numpy as np
        >>> bow = mr.Mesh(np.eye(5, 3) + np.arange(5)[:, None], [[0, 1, 2], [0, 3, 4]])
        >>> bow.nonmanifold_vertices.tolist()
        [0]
        """)
    fans_per_vertex = _topology_property("fans_per_vertex", """(n,) int64: number of edge-connected fans of faces around each vertex (1 on a manifold, 0 if isolated).

        Examples
        --------
        >>> import mr
        >>> mr.shapes.cube().fans_per_vertex.tolist()
        [1, 1, 1, 1, 1, 1, 1, 1]
        """)
    vertex_face_incidence = _topology_property("vertex_face_incidence", """(n, m) csr_array of ones: vertex i is a corner of face f.

        Sums over a vertex's faces are one product; :attr:`face_vertex_incidence` is its
        transpose (row f lists face f's vertices).

        Examples
        --------
        >>> import mr
        >>> import numpy as np
        >>> c = mr.shapes.cube()
        >>> (c.vertex_face_incidence @ np.ones(c.n_faces)).tolist() == c.vertex_face_count.tolist()
        True
        """)
    face_vertex_incidence = _topology_property("face_vertex_incidence", """(m, n) csr_array of ones, the transpose of :attr:`vertex_face_incidence`.

        Examples
        --------
        >>> import mr
        >>> import numpy as np
        >>> c = mr.shapes.cube()
        >>> np.allclose(c.face_vertex_incidence @ c.vertices / 4, c.face_centroids())
        True
        """)
    first_neighbour = _topology_property("first_neighbour", """(n,) int64: the next corner's vertex of each vertex's lowest-numbered corner (itself if isolated).

        A deterministic neighbour of every vertex; it fixes the tangent direction of the
        detail frames (docs/design.md §5).

        Examples
        --------
        >>> import mr
        >>> mr.shapes.cube().first_neighbour[:3].tolist()
        [1, 3, 0]
        """)

    @property
    def is_isolated(self) -> np.ndarray:
        """(n,) bool: vertices in no face.

        Examples
        --------
        >>> import mr
        >>> import numpy as np
        >>> m = mr.Mesh(np.eye(4, 3), [[0, 1, 2]])
        >>> m.is_isolated.tolist()
        [False, False, False, True]
        """
        return self.vertex_face_count == 0

    @property
    def is_manifold(self) -> bool:
        """True if every edge has at most 2 faces and every vertex's faces form one fan.

        The global predicates ``is_manifold``, ``is_closed`` (no boundary edge),
        ``is_consistently_oriented`` and ``euler_characteristic``.

        Examples
        --------
        >>> import mr
        >>> c, g = mr.shapes.cube(), mr.shapes.grid(3, 2)
        >>> c.is_manifold, c.is_closed, c.is_consistently_oriented, c.euler_characteristic
        (True, True, True, 2)
        >>> g.is_closed, g.euler_characteristic
        (False, 1)
        """
        return self.nonmanifold_edges.size == 0 and self.nonmanifold_vertices.size == 0

    @property
    def is_closed(self) -> bool:
        """True if no edge is a boundary edge (see :attr:`is_manifold`)."""
        return self.boundary_edges.size == 0

    @property
    def euler_characteristic(self) -> int:
        """V − E + F over the vertices used by faces (isolated vertices not counted); see :attr:`is_manifold`."""
        used = int(np.count_nonzero(self.vertex_face_count))
        return used - self.n_edges + self.n_faces

    @_frozen_cached_property
    def is_consistently_oriented(self) -> bool:
        """True if every interior edge is used once in each direction (see :attr:`is_manifold`)."""
        return self.orientation_conflicts.size == 0

    orientation_conflicts = _topology_property("orientation_conflicts", """(k,) int64: interior edges whose two half-edges point the same way (their faces disagree).

        Examples
        --------
        >>> import mr
        >>> import numpy as np
        >>> c = mr.shapes.cube()
        >>> flip = mr.Mesh(c.vertices, np.vstack([c.faces[:5], c.faces[5:, ::-1]]))
        >>> flip.orientation_conflicts.size, flip.is_consistently_oriented
        (4, False)
        """)

    def require_consistent_orientation(self, operation: str = "this operation") -> None:
        """Raise :class:`~mr.TopologyError` naming the first edge whose two faces disagree.

        Parameters
        ----------
        operation : str
            What needs the orientation, for the message.

        Examples
        --------
        >>> import mr
        >>> mr.shapes.cube().require_consistent_orientation("fairing")  # passes silently
        """
        bad = self.orientation_conflicts
        if bad.size:
            e = int(bad[0])
            f1, f2 = (int(x) for x in self.edge_faces[e])
            raise TopologyError(
                f"{operation} needs consistently oriented faces: edge {e} (vertices "
                f"{self.edges[e].tolist()}) is traversed in the same direction by faces {f1} and {f2} "
                f"({bad.size} such edges); reverse the vertex order of the flipped faces"
            )

    def require_manifold(self, operation: str = "this operation") -> None:
        """Raise :class:`~mr.TopologyError` naming the first non-manifold edge or vertex.

        Parameters
        ----------
        operation : str
            What needs a manifold, for the message.

        Examples
        --------
        >>> import mr
        >>> import numpy as np
        >>> fin = mr.Mesh(np.eye(5, 3), [[0, 1, 2], [0, 1, 3], [0, 1, 4]])
        >>> fin.require_manifold("unsubdivide")
        Traceback (most recent call last):
        ...
        mr.errors.TopologyError: unsubdivide needs a manifold mesh: edge 0 (vertices [0, 1]) is shared by 3 faces [0, 1, 2]; split or remove the extra faces
        """
        bad_e = self.nonmanifold_edges
        if bad_e.size:
            e = int(bad_e[0])
            faces = np.unique(self.corner_face[self.corner_edge == e])
            raise TopologyError(
                f"{operation} needs a manifold mesh: edge {e} (vertices {self.edges[e].tolist()}) "
                f"is shared by {faces.size} faces {faces.tolist()[:6]}; split or remove the extra faces"
            )
        bad_v = self.nonmanifold_vertices
        if bad_v.size:
            v = int(bad_v[0])
            raise TopologyError(
                f"{operation} needs a manifold mesh: vertex {v} joins {self.fans_per_vertex[v]} "
                f"separate fans of faces (a 'bowtie'); duplicate the vertex per fan"
            )

    # ------------------------------------------------------------------ geometry helpers
    @_frozen_cached_property
    def bbox_diagonal(self) -> float:
        """Length of the bounding-box diagonal (1.0 for an empty or degenerate mesh).

        Examples
        --------
        >>> import mr
        >>> round(mr.shapes.cube(1.0).bbox_diagonal ** 2, 12)
        3.0
        """
        return bbox_diagonal(self._vertices)

    def surface_diagonal(self, vertices=None) -> float:
        """Bounding-box diagonal of the vertices that faces use (1.0 if none): the length
        scale of the surface, which a vertex no face uses (a stray point in a file) does not
        stretch. The degeneracy tests of normals and frames compare with it.

        Parameters
        ----------
        vertices : (n, 3) float ndarray, optional
            Positions on this mesh's faces (default: its own).

        Examples
        --------
        >>> import mr
        >>> cube = mr.shapes.cube(1.0)
        >>> stray = mr.Mesh(np.vstack([cube.vertices, [[1e6, 0, 0]]]), cube.faces)
        >>> stray.bbox_diagonal > 1e6, round(stray.surface_diagonal() ** 2, 12)
        (True, 3.0)
        """
        X = self._vertices if vertices is None else vertices
        used = self._topology.vertices_in_faces  # (None: all of them; a frames pass asks every call)
        return bbox_diagonal(X if used is None else X[used])

    def face_centroids(self) -> np.ndarray:
        """(m, 3) float: the average of each face's vertices.

        Examples
        --------
        >>> import mr
        >>> mr.shapes.cube().face_centroids()[0].tolist()
        [-1.0, 0.0, 0.0]
        """
        sums = np.add.reduceat(self._vertices[self._indices], self._offsets[:-1], axis=0) if self.n_faces else np.zeros((0, 3))
        return sums / self.face_sizes[:, None]

    def triangulate(self) -> "Mesh":
        """A triangle mesh by fanning every face from its first corner (same vertices).

        Examples
        --------
        >>> import mr
        >>> mr.shapes.mixed_patch().triangulate().n_faces  # 2 + 2 + 1 + 3 + 2
        10
        """
        sizes = self.face_sizes
        ntri = sizes - 2
        start = np.repeat(self._offsets[:-1], ntri)
        local = np.arange(int(ntri.sum())) - np.repeat(np.cumsum(ntri) - ntri, ntri)
        tris = np.stack(
            [self._indices[start], self._indices[start + local + 1], self._indices[start + local + 2]], axis=1
        )
        return Mesh(self._vertices, tris, validate=False)

    # ------------------------------------------------------------------ conversions
    def to_pyvista(self):
        """This mesh as a ``pyvista.PolyData`` (polygons kept).

        The bridges ``to_pyvista`` / :meth:`from_pyvista` keep every polygon and its corner
        order.

        Examples
        --------
        >>> import mr
        >>> m = mr.shapes.mixed_patch()
        >>> pd = m.to_pyvista()
        >>> pd.n_cells, bool((mr.Mesh.from_pyvista(pd).face_indices == m.face_indices).all())
        (5, True)
        """
        import pyvista as pv

        cells = np.insert(self._indices, self._offsets[:-1], self.face_sizes) if self.n_faces else np.zeros(0, np.int64)
        return pv.PolyData(np.asarray(self._vertices), faces=cells)

    @classmethod
    def from_pyvista(cls, polydata, *, validate=True) -> "Mesh":
        """Build a Mesh from a ``pyvista.PolyData``: its polygons as they are, then its triangle
        strips as triangles (lines and verts ignored).

        A strip ``p0 p1 p2 p3 ...`` is the triangles ``(p0 p1 p2), (p2 p1 p3), (p2 p3 p4), ...``:
        every second one is flipped, as VTK defines strips, so they all face the same way.
        Zero-area triangles of a strip that repeats a point (how strips turn or restart) are
        left out.

        Parameters
        ----------
        polydata : pyvista.PolyData, pyvista.DataSet or vtkDataSet
            Other datasets are reduced to their surface first; a VTK object is wrapped.
        validate : bool, default True

        Raises
        ------
        MeshError
            If ``polydata`` is not a pyvista or VTK dataset (naming its type), or (with
            ``validate``) the cells are not a valid mesh.

        Examples
        --------
        >>> import mr, pyvista
        >>> mr.Mesh.from_pyvista(pyvista.Cube()).face_sizes.tolist()
        [4, 4, 4, 4, 4, 4]
        >>> strips = pyvista.Plane(i_resolution=2, j_resolution=1).triangulate().strip()
        >>> strips.n_strips, mr.Mesh.from_pyvista(strips).face_sizes.tolist()
        (2, [3, 3, 3, 3])
        """
        import pyvista as pv
        from vtkmodules.vtkCommonDataModel import vtkDataSet

        if not isinstance(polydata, pv.DataSet):
            if not isinstance(polydata, vtkDataSet):
                raise MeshError(f"Mesh.from_pyvista needs a pyvista.PolyData (or another pyvista or VTK dataset), "
                                f"got {type(polydata).__name__}")
            polydata = pv.wrap(polydata)
        if not isinstance(polydata, pv.PolyData):
            polydata = polydata.extract_surface()
        # pyvista >= 0.44 exposes VTK's offsets/connectivity arrays directly: no cell walk
        idx = np.asarray(polydata.face_connectivity, dtype=np.int64)
        off = np.asarray(polydata.face_offsets, dtype=np.int64)
        if polydata.n_strips:
            # triangle i of a strip is its points i, i+1, i+2, the first two swapped for odd i
            # (VTK's vtkTriangleStrip::DecomposeStrip), all strips at once
            sc = np.asarray(polydata.strip_connectivity, dtype=np.int64)
            so = np.asarray(polydata.strip_offsets, dtype=np.int64)
            n_tri = np.maximum(np.diff(so) - 2, 0)
            local = np.arange(int(n_tri.sum())) - np.repeat(np.cumsum(n_tri) - n_tri, n_tri)
            first = np.repeat(so[:-1], n_tri) + local
            odd = local % 2 == 1
            a, b, c = sc[first], sc[first + 1], sc[first + 2]
            tri = np.stack([np.where(odd, b, a), np.where(odd, a, b), c], axis=1)
            tri = tri[(tri[:, 0] != tri[:, 1]) & (tri[:, 1] != tri[:, 2]) & (tri[:, 0] != tri[:, 2])]
            idx = np.concatenate([idx, tri.reshape(-1)])
            off = np.concatenate([off, off[-1] + 3 * np.arange(1, tri.shape[0] + 1)])
        return cls.from_flat(np.asarray(polydata.points, dtype=np.float64), idx, off, validate=validate)

    def to_pymeshlab(self):
        """This mesh as a ``pymeshlab.Mesh`` (pymeshlab keeps polygons as triangles with faux edges).

        Examples
        --------
        >>> import mr
        >>> pm = mr.shapes.cube().to_pymeshlab()
        >>> pm.vertex_number(), pm.face_number()  # 6 quads as 12 triangles
        (8, 12)
        """
        import pymeshlab

        if self.is_uniform and self.n_faces and self.face_sizes[0] == 3:
            return pymeshlab.Mesh(vertex_matrix=np.asarray(self._vertices), face_matrix=self.faces.astype(np.int32))
        return pymeshlab.Mesh(np.asarray(self._vertices), np.split(self._indices.astype(np.uint32), self._offsets[1:-1]))

    @classmethod
    def from_pymeshlab(cls, mesh, *, polygons: bool = True) -> "Mesh":
        """Build a Mesh from a ``pymeshlab.Mesh``.

        Parameters
        ----------
        mesh : pymeshlab.Mesh
        polygons : bool
            If True, rebuild the polygons pymeshlab stores as triangles joined by faux edges
            (``polygonal_face_list``); otherwise return its triangles.

        Raises
        ------
        MeshError
            If ``mesh`` is not a ``pymeshlab.Mesh`` (naming its type).

        Examples
        --------
        >>> import mr
        >>> pm = mr.shapes.cube().to_pymeshlab()
        >>> mr.Mesh.from_pymeshlab(pm).n_faces, mr.Mesh.from_pymeshlab(pm, polygons=False).n_faces
        (6, 12)
        """
        import pymeshlab

        if not isinstance(mesh, pymeshlab.Mesh):
            hint = " (pass ms.current_mesh())" if isinstance(mesh, pymeshlab.MeshSet) else ""
            raise MeshError(f"Mesh.from_pymeshlab needs a pymeshlab.Mesh{hint}, got {type(mesh).__name__}")
        verts = mesh.vertex_matrix()
        if polygons:
            faces = mesh.polygonal_face_list()
            return cls(verts, faces)
        return cls(verts, mesh.face_matrix())


def _check_finite(verts):
    v = first_nonfinite_row(verts)
    if v is not None:
        raise MeshError(f"vertex {v} has a non-finite coordinate {verts[v].tolist()}; remove or repair it")


class _Topology:
    """Topology of a face set, computed lazily with vectorized numpy/scipy and shared by all
    meshes that have the same faces (see :meth:`Mesh.with_vertices`)."""

    def __init__(self, mesh: Mesh):
        self._mesh = mesh  # only faces are read
        self._n = mesh.n_vertices

    @_frozen_cached_property
    def vertex_face_incidence(self):
        """(n, F) csr_array of ones: vertex i is a corner of face f (sums over a vertex's faces
        as one sparse product)."""
        return self._vertex_pass()[0]

    @_frozen_cached_property
    def face_vertex_incidence(self):
        """(F, n) csr_array of ones: row f holds the corners of face f (the flat face arrays as CSR)."""
        m = self._mesh
        import scipy.sparse as sp

        return sp.csr_array((np.ones(m.n_corners), m.face_indices, m.face_offsets), shape=(m.n_faces, self._n))

    @_frozen_cached_property
    def first_neighbour(self) -> np.ndarray:
        """(n,) int64: the next corner's vertex of each vertex's lowest-numbered corner (itself
        for isolated vertices) — a deterministic neighbour, used for tangent frames."""
        return self._vertex_pass()[1]

    @_frozen_cached_property
    def vertices_in_faces(self):
        """(n,) bool: the vertices some face uses, or None if every vertex is (the surface's
        extent, :meth:`Mesh.surface_diagonal`)."""
        nb = self.first_neighbour  # (itself for a vertex of no face)
        used = nb != np.arange(nb.size)
        return None if used.all() else used

    def _vertex_pass(self):
        """:attr:`vertex_face_incidence` and :attr:`first_neighbour` from one transpose, both cached.

        The flat face arrays are the (n, F) CSC of the incidence as they are; carrying the
        corner ids as its data, its conversion to CSR (a linear, stable counting sort) lists
        each vertex's faces in increasing order with the corner each holds, so the first entry
        of a row is the vertex's lowest-numbered corner. The corner ids travel as int32 (half
        the traffic of float64 data: 1.2M quads, 120 instead of 200 ms); the incidence gets its
        ones afterwards.
        """
        if "vertex_face_incidence" in self.__dict__ and "first_neighbour" in self.__dict__:
            return self.__dict__["vertex_face_incidence"], self.__dict__["first_neighbour"]
        m = self._mesh
        import scipy.sparse as sp

        a, off, c = m.face_indices, m.face_offsets, m.n_corners
        index = np.int32 if max(c, self._n, m.n_faces) < 2**31 - 1 else np.int64
        VF = sp.csc_array((np.arange(c, dtype=index), a.astype(index), off.astype(index)),
                          shape=(self._n, m.n_faces)).tocsr()
        ptr = VF.indptr
        v = np.flatnonzero(ptr[1:] > ptr[:-1])
        first = VF.data.take(ptr.take(v)).astype(np.int64)  # (np.take: twice the speed of [] here)
        nxt = first + 1
        if m.n_faces and bool(np.all(m.face_sizes == 4)):  # the corners of quad f are 4f .. 4f + 3
            nxt[(first & 3) == 3] -= 4
        else:
            face = VF.indices.take(ptr.take(v))
            wrap = nxt == off.take(face + 1)
            nxt[wrap] = off.take(face[wrap])
        nb = np.arange(self._n, dtype=np.int64)
        nb[v] = a.take(nxt)
        VF = sp.csr_array((np.ones(c), VF.indices, VF.indptr), shape=VF.shape, copy=False)
        _freeze((VF, nb))  # (cached here for both properties, whichever was asked)
        self.__dict__.setdefault("vertex_face_incidence", VF)
        self.__dict__.setdefault("first_neighbour", nb)
        return self.__dict__["vertex_face_incidence"], self.__dict__["first_neighbour"]

    @_frozen_cached_property
    def _edge_data(self):
        m = self._mesh
        a = m.face_indices
        b = a[m.next_corner]
        lo = np.minimum(a, b)
        hi = np.maximum(a, b)
        # Sorting the half-edges by (lo, hi) once gives unique edges, their multiplicity and each
        # half-edge's edge. Two stable counting sorts, by hi and then by lo, are that sort (the
        # stable argsort of lo * n + hi) in 0.45 s against 0.62 s for 4.9M half-edges.
        n = max(self._n, 1)
        by_hi = group_rows(hi, n).indices
        order = by_hi[group_rows(lo.take(by_hi), n).indices].astype(np.int64)
        los, his = lo.take(order), hi.take(order)
        first = np.ones(order.size, bool)
        first[1:] = (los[1:] != los[:-1]) | (his[1:] != his[:-1])
        edge_of_sorted = np.cumsum(first) - 1
        corner_edge = np.empty(order.size, np.int64)
        corner_edge[order] = edge_of_sorted
        starts = np.flatnonzero(first)
        edges = np.stack([los[starts], his[starts]], axis=1) if order.size else np.zeros((0, 2), np.int64)
        count = np.diff(np.append(starts, order.size))
        return edges, corner_edge, count, order, starts

    @property
    def edges(self):
        return self._edge_data[0]

    @property
    def corner_edge(self):
        return self._edge_data[1]

    @property
    def edge_face_count(self):
        return self._edge_data[2]

    @_frozen_cached_property
    def edge_faces(self):
        """(E, 2) the first two faces of each edge (-1 where missing)."""
        edges, corner_edge, count, order, starts = self._edge_data
        cf = self._mesh.corner_face
        out = np.full((edges.shape[0], 2), -1, np.int64)
        out[:, 0] = cf[order[starts]]
        two = count >= 2
        out[two, 1] = cf[order[starts[two] + 1]]
        return out

    @_frozen_cached_property
    def edge_corners(self):
        """(E, 2) the first two half-edges (corners) of each edge (-1 where missing)."""
        edges, corner_edge, count, order, starts = self._edge_data
        out = np.full((edges.shape[0], 2), -1, np.int64)
        out[:, 0] = order[starts]
        two = count >= 2
        out[two, 1] = order[starts[two] + 1]
        return out

    @_frozen_cached_property
    def adjacency(self):
        e = self.edges
        n = self._n
        data = np.ones(2 * e.shape[0], np.int8)
        rows = np.concatenate([e[:, 0], e[:, 1]])
        cols = np.concatenate([e[:, 1], e[:, 0]])
        return sp.csr_array((data, (rows, cols)), shape=(n, n))

    @_frozen_cached_property
    def valence(self):
        e = self.edges
        return np.bincount(e.reshape(-1), minlength=self._n).astype(np.int64)

    @_frozen_cached_property
    def boundary_edges(self):
        return np.flatnonzero(self.edge_face_count == 1)

    @_frozen_cached_property
    def is_boundary_vertex(self):
        out = np.zeros(self._n, bool)
        out[self.edges[self.boundary_edges].reshape(-1)] = True
        return out

    @_frozen_cached_property
    def vertex_face_count(self):
        return np.bincount(self._mesh.face_indices, minlength=self._n).astype(np.int64)

    @_frozen_cached_property
    def _components(self):
        if self._n == 0:
            return 0, np.zeros(0, np.int64)
        k, labels = csgraph.connected_components(self.adjacency, directed=False)
        return int(k), labels.astype(np.int64)

    @property
    def components(self):
        return self._components[1]

    @property
    def n_components(self):
        return self._components[0]

    @_frozen_cached_property
    def nonmanifold_edges(self):
        return np.flatnonzero(self.edge_face_count > 2)

    @_frozen_cached_property
    def orientation_conflicts(self):
        """Interior edges whose two half-edges point the same way."""
        ec = self.edge_corners
        two = np.flatnonzero(ec[:, 1] >= 0)
        a = self._mesh.face_indices
        return two[a[ec[two, 0]] == a[ec[two, 1]]]

    @_frozen_cached_property
    def fans_per_vertex(self):
        """(n,) number of edge-connected fans of faces around each vertex."""
        m = self._mesh
        c = m.n_corners
        if c == 0:
            return np.zeros(self._n, np.int64)
        ec = self.edge_corners
        two = ec[:, 1] >= 0
        h1, h2 = ec[two, 0], ec[two, 1]
        nxt = m.next_corner
        a = m.face_indices
        # Corners around the same vertex that share an interior edge are joined. For the
        # half-edge h (a[h] -> a[nxt[h]]) the corners at its two ends are h and nxt[h]; pair each
        # end with the corner of the other face at the same vertex, whatever the orientation.
        same_dir = a[h1] == a[h2]
        u1 = np.where(same_dir, h2, nxt[h2])  # corner of face 2 at vertex a[h1]
        u2 = np.where(same_dir, nxt[h2], h2)  # corner of face 2 at vertex a[nxt[h1]]
        rows = np.concatenate([h1, nxt[h1]])
        cols = np.concatenate([u1, u2])
        g = sp.coo_array((np.ones(rows.size, np.int8), (rows, cols)), shape=(c, c))
        k, lab = csgraph.connected_components(g, directed=False)
        # every fan lies at one vertex, so counting fans per vertex is one scatter
        fan_vertex = np.empty(k, np.int64)
        fan_vertex[lab] = a
        return np.bincount(fan_vertex, minlength=self._n).astype(np.int64)

    @_frozen_cached_property
    def nonmanifold_vertices(self):
        if self.nonmanifold_edges.size:
            # fan counting is only meaningful once every edge has <= 2 faces
            return np.zeros(0, np.int64)
        return np.flatnonzero(self.fans_per_vertex > 1)
