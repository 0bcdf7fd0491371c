"""Semi-sharp creases: sharpness values, OpenSubdiv's vertex rules, tagging from data.

OpenSubdiv's creasing (``opensubdiv/sdc/crease.h``, ``crease.cpp``; docs/design.md §8) with
the default *uniform* creasing method:

* sharpness ``s`` per edge and per vertex: ``s <= 0`` smooth, ``s >= 10`` (:data:`INFINITE`)
  infinitely sharp, in between semi-sharp. Boundary edges are always infinitely sharp
  (``Crease::SharpenBoundaryEdge``); under ``boundary="corner"`` a boundary vertex with one face
  is infinitely sharp too (``SharpenBoundaryVertex``, EdgeAndCorner).
* one level of subdivision decrements every value (``decrementSharpness``): smooth stays
  smooth, infinite stays infinite, ``s > 1`` becomes ``s − 1``, ``0 < s <= 1`` becomes 0.
  Both children of an edge get the decremented value; the new interior edges are smooth.
* the rule of a vertex (``DetermineVertexVertexRule``): corner if its sharpness is > 0 or
  more than two incident edges are sharp; crease with exactly two; smooth with none, dart
  with one (the dart uses the smooth mask).
* where the rule of the vertex (parent) and of its child differ, the two masks are blended:
  ``mask = w · parent + (1 − w) · child`` with ``w`` of
  ``ComputeFractionalWeightAtVertex``: the mean of the vertex sharpness (when it decays to 0)
  and of the sharpness of the incident edges with ``0 < s <= 1``, clamped to 1.

The masks themselves (midpoint, crease (1, 6, 1)/8, corner, smooth) are the weight functions
of :mod:`mr.subdivision`; this module classifies vertices and handles sharpness values.

Examples
--------
>>> import mr
>>> from_blender(0.5), to_blender(2.5)
(2.5, 0.5)
>>> decrement(np.array([0.0, 0.5, 1.0, 2.5, 10.0])).tolist()
[0.0, 0.0, 0.0, 1.5, 10.0]
"""

from __future__ import annotations

import numpy as np

from ._core.validation import check_choice, check_mesh, check_real, shown
from .errors import MeshError

__all__ = ["INFINITE", "from_blender", "to_blender", "decrement", "sharpness_array", "VertexRules",
           "vertex_rules", "tag_sharp_edges", "dihedral_angles", "RULE_SMOOTH", "RULE_DART",
           "RULE_CREASE", "RULE_CORNER"]

#: OpenSubdiv's ``Crease::SHARPNESS_INFINITE``: values at or above it are infinitely sharp.
INFINITE = 10.0

#: Vertex rules, as OpenSubdiv's ``Crease::Rule`` bits.
RULE_SMOOTH, RULE_DART, RULE_CREASE, RULE_CORNER = 1, 2, 4, 8


def from_blender(crease):
    """OpenSubdiv sharpness of a Blender crease value: ``s = 10 c²`` (c in [0, 1]).

    Parameters
    ----------
    crease : float or array_like of float in [0, 1]

    Returns
    -------
    float or ndarray

    Examples
    --------
    >>> from_blender(1.0), from_blender(0.1)
    (10.0, 0.1)
    """
    c = _numbers(crease, "Blender crease values (in [0, 1])")
    if np.any(~np.isfinite(c)) or np.any((c < 0) | (c > 1)):
        raise MeshError(f"Blender crease values must lie in [0, 1], got {c.ravel()[~((c >= 0) & (c <= 1)).ravel()][:1].tolist()}")
    s = np.round(INFINITE * c * c, 12)
    return float(s) if s.ndim == 0 else s


def to_blender(sharpness):
    """Blender crease value of a sharpness: ``c = sqrt(min(s, 10) / 10)``.

    Examples
    --------
    >>> to_blender(10.0), to_blender(40.0)
    (1.0, 1.0)
    """
    s = _sharpness_numbers(sharpness)
    if np.any(s < 0):
        raise MeshError(f"sharpness must be 0 (smooth) or more, got {shown(s.ravel()[np.flatnonzero(s.ravel() < 0)[0]])}")
    c = np.round(np.sqrt(np.minimum(s, INFINITE) / INFINITE), 12)
    return float(c) if c.ndim == 0 else c


def decrement(sharpness):
    """Sharpness of the children after one level, uniform creasing (``decrementSharpness``).

    ``s <= 1`` → 0, ``s >= 10`` → 10, otherwise ``s − 1``.

    Parameters
    ----------
    sharpness : (k,) float

    Returns
    -------
    (k,) float

    Examples
    --------
    >>> decrement(np.array([1.5, 0.3, 12.0])).tolist()
    [0.5, 0.0, 10.0]
    """
    s = _sharpness_numbers(sharpness)
    return np.where(s >= INFINITE, INFINITE, np.where(s > 1.0, s - 1.0, 0.0))


def _numbers(values, what: str) -> np.ndarray:
    """``values`` as float64, refusing what is not numbers (strings, which numpy would parse)."""
    try:
        raw = np.asarray(values)
        if raw.dtype.kind not in "biuf":
            raise TypeError
        return raw.astype(np.float64)
    except (TypeError, ValueError):
        raise MeshError(f"{what} must be numbers, got {values!r:.60}") from None


def _sharpness_numbers(sharpness) -> np.ndarray:
    s = _numbers(sharpness, "sharpness")
    if np.isnan(s).any():
        raise MeshError(f"sharpness must not be NaN, got {sharpness!r:.60}")
    return s


def _values(values, k: int, what: str) -> np.ndarray:
    v = _numbers(values, f"{what} values")
    if v.ndim == 0:
        v = np.full(k, float(v))
    if v.shape != (k,):
        raise MeshError(f"{what} values must be a scalar or have shape ({k},), got {v.shape}")
    bad = np.flatnonzero(~(v >= 0))  # negative or NaN
    if bad.size:
        raise MeshError(f"{what} value {shown(v[bad[0]])} (entry {int(bad[0])}) is negative or NaN; "
                        f"sharpness is 0 (smooth) to 10 (infinitely sharp)")
    return np.minimum(v, INFINITE)


def sharpness_ids(ids, what: str) -> np.ndarray:
    """Vertex ids of a sharpness specification (``what``: "edge" or "vertex") as int64, checked:
    equal-length rows, whole numbers, ids that int64 holds; else a MeshError naming them."""
    try:
        a = np.asarray(ids)
    except ValueError:  # (rows of different lengths)
        raise MeshError(f"{what} sharpness ids must be "
                        f"{'(k, 2) vertex pairs' if what == 'edge' else 'a (k,) array of vertex ids'} of equal "
                        f"length, got {ids!r:.60}") from None
    if a.size == 0:
        return np.zeros((0,) if what == "vertex" else (0, 2), np.int64)
    if a.dtype.kind == "f":  # whole numbers only, not truncated, and no cast warning on NaN or 1e30
        ok = np.isfinite(a) & (np.round(a) == a) & (np.abs(a) < 2.0**62)
        if not ok.all():
            k = np.unravel_index(int(np.flatnonzero(~ok.reshape(-1))[0]), a.shape)
            where = f"{'edge' if a.ndim == 2 else 'entry'} {int(k[0])}" + (f", end {int(k[1]) + 1}" if a.ndim == 2 else "")
            raise MeshError(f"{what} sharpness id {float(a[k])!r} ({where}) is not a whole number (a vertex id)")
        a = a.astype(np.int64)
    if a.dtype.kind not in "iu":
        raise MeshError(f"{what} sharpness ids must be integers, got dtype {a.dtype}")
    if a.dtype.kind == "u" and a.max() > np.iinfo(np.int64).max:  # (int64 would wrap it to a negative id)
        raise MeshError(f"{what} sharpness id {int(a.max())} is not a vertex of the mesh")
    return a.astype(np.int64)


def sharpness_array(mesh, spec, kind: str, shown_ids=None) -> np.ndarray:
    """Validate a sharpness specification and return it aligned with the mesh.

    Parameters
    ----------
    mesh : Mesh
    spec : tuple (ids, values) or array_like
        ``kind="edge"``: ``((k, 2) int vertex pairs, (k,) or scalar values)``, or an
        ``(n_edges,)`` array aligned with ``mesh.edges``. ``kind="vertex"``: ``((k,) int ids,
        values)`` or an ``(n,)`` array.
    kind : {"edge", "vertex"}
    shown_ids : array_like, optional
        The ids to name in messages, aligned with ``spec``'s ids (a caller that mapped the
        user's ids onto ``mesh`` names the user's).

    Returns
    -------
    (n_edges,) or (n,) float64, read-only
        Values clamped to :data:`INFINITE`.

    Raises
    ------
    MeshError
        Naming a pair that is not an edge of the mesh, a repeated edge, a vertex id out of
        range, a negative or NaN value, or a wrong shape.

    Examples
    --------
    >>> import mr
    >>> sharpness_array(mr.shapes.cube(), ([[1, 0]], [3.0]), "edge")[:2].tolist()
    [3.0, 0.0]
    """
    size = mesh.n_edges if kind == "edge" else mesh.n_vertices
    what = f"{kind}_sharpness"
    if isinstance(spec, (tuple, list)) and len(spec) == 2 and not np.isscalar(spec[0]):
        ids = sharpness_ids(spec[0], kind)
        named = ids if shown_ids is None else np.asarray(shown_ids).reshape(ids.shape)
        if kind == "edge":
            if ids.ndim != 2 or ids.shape[1] != 2:
                raise MeshError(f"{what} edges must be a (k, 2) array of vertex pairs, got shape {ids.shape}")
            vals = _values(spec[1], ids.shape[0], what)
            n = mesh.n_vertices
            out_of = np.flatnonzero((ids < 0).any(1) | (ids >= n).any(1))
            if out_of.size:
                raise MeshError(f"{what}: edge {ids[out_of[0]].tolist()} refers to a vertex outside 0..{n - 1}")
            pos = mesh.edge_ids(ids)
            miss = np.flatnonzero(pos < 0)
            if miss.size:
                raise MeshError(f"{what}: {named[miss[0]].tolist()} (entry {int(miss[0])}) is not an edge of the mesh")
        else:
            if ids.ndim != 1:
                raise MeshError(f"{what} ids must be a 1-D array of vertex ids, got shape {ids.shape}")
            vals = _values(spec[1], ids.shape[0], what)
            bad = np.flatnonzero((ids < 0) | (ids >= size))
            if bad.size:
                raise MeshError(f"{what}: vertex {int(ids[bad[0]])} is outside 0..{size - 1}")
            pos = ids
        if np.unique(pos).size != pos.size:
            srt = np.sort(pos)
            dup = srt[np.flatnonzero(srt[1:] == srt[:-1])[0]]
            j = int(np.flatnonzero(pos == dup)[0])
            raise MeshError(f"{what}: {named[j].tolist()} is given more than once")
        out = np.zeros(size)
        out[pos] = vals
    else:
        try:
            a = np.asarray(spec)
            if a.dtype.kind not in "biuf":  # (complex, strings, objects: not cast with a warning)
                raise TypeError
            a = a.astype(np.float64)
        except (TypeError, ValueError):
            raise MeshError(f"{what} must be (ids, values) or an ({size},) array of numbers, got "
                            f"{type(spec).__name__}" + (f" of dtype {a.dtype}" if isinstance(spec, np.ndarray) else "")) from None
        if a.shape != (size,):
            raise MeshError(f"{what} must be (ids, values) or an array of shape ({size},) aligned with "
                            f"the mesh's {'edges' if kind == 'edge' else 'vertices'}, got shape {a.shape}")
        out = _values(a, size, what).copy()
    out.setflags(write=False)
    return out


class VertexRules:
    """OpenSubdiv's rule of every vertex for one level, as the weights of the blended mask.

    The vertex point is ``smooth · S + crease_parent · K_p + crease_child · K_c + corner · v``
    with ``S`` the smooth mask, ``K_p`` the crease mask on the parent's two sharp edges and
    ``K_c`` on the child's (edges with ``s > 1``); the four weights sum to 1
    (``Scheme::ComputeVertexVertexMask``, ``CombineVertexVertexMasks``).

    Attributes
    ----------
    parent, child : (n,) int
        Rules (``RULE_*``) of the vertex and of its child.
    weight : (n,) float
        The fractional weight ``w`` where the rules differ (0 elsewhere).
    smooth, crease_parent, crease_child, corner : (n,) float
        Weights of the four masks.
    sharp_parent, sharp_child : (E,) bool
        Edges sharp at this level (``s > 0``, boundary edges always) and in the children.

    Examples
    --------
    >>> import mr
    >>> r = vertex_rules(mr.shapes.grid(3, 3))  # boundary edges are sharp
    >>> int(r.smooth.sum()), int(r.crease_parent.sum())  # 4 interior, 12 boundary vertices
    (4, 12)
    >>> bool(np.allclose(r.smooth + r.crease_parent + r.crease_child + r.corner, 1.0))
    True
    """

    def __init__(self, parent, child, weight, sharp_parent, sharp_child):
        self.parent, self.child, self.weight = parent, child, weight
        self.sharp_parent, self.sharp_child = sharp_parent, sharp_child
        same = parent == child
        w = np.where(same, 1.0, weight)

        def part(rule):
            return np.where(parent == rule, w, 0.0) + np.where(~same & (child == rule), 1.0 - w, 0.0)

        sm = (parent <= RULE_DART).astype(float) * w
        sm = sm + np.where(~same & (child <= RULE_DART), 1.0 - w, 0.0)
        self.smooth = sm
        self.crease_parent = np.where(parent == RULE_CREASE, w, 0.0)
        self.crease_child = np.where(~same & (child == RULE_CREASE), 1.0 - w, 0.0)
        self.corner = part(RULE_CORNER)


def _rule(vertex_s, n_sharp):
    return np.where((vertex_s > 0) | (n_sharp > 2), RULE_CORNER,
                    np.where(n_sharp == 2, RULE_CREASE, np.where(n_sharp == 1, RULE_DART, RULE_SMOOTH)))


def vertex_rules(mesh, boundary: str = "edge") -> VertexRules:
    """Classify every vertex of a creased mesh for one level of subdivision (uniform creasing).

    Parameters
    ----------
    mesh : Mesh
        With :attr:`~mr.Mesh.edge_sharpness` / :attr:`~mr.Mesh.vertex_sharpness`.
    boundary : {"edge", "corner"}
        ``"corner"``: boundary vertices with one face are infinitely sharp.

    Returns
    -------
    VertexRules

    Examples
    --------
    >>> import mr
    >>> c = mr.shapes.cube().with_sharpness(edge_sharpness=np.full(12, 10.0))
    >>> vertex_rules(c).parent.tolist() == [RULE_CORNER] * 8
    True
    """
    check_choice(boundary, "boundary", ("edge", "corner"))
    n = mesh.n_vertices
    edges = mesh.edges
    es = np.array(mesh.edge_sharpness)
    es[mesh.boundary_edges] = INFINITE  # Crease::SharpenBoundaryEdge
    vs = np.array(mesh.vertex_sharpness)
    nf = mesh.vertex_face_count
    vs[nf == 0] = INFINITE  # isolated vertices stay where they are
    if boundary == "corner":
        vs[mesh.is_boundary_vertex & (nf == 1)] = INFINITE
    es_c, vs_c = decrement(es), decrement(vs)
    sp_p, sp_c = es > 0, es_c > 0

    def count(mask):
        return np.bincount(edges[mask].reshape(-1), minlength=n)

    parent = _rule(vs, count(sp_p))
    child = _rule(vs_c, count(sp_c))
    # ComputeFractionalWeightAtVertex (uniform): vertex sharpness decaying to 0, and every
    # incident edge with 0 < s <= 1
    tr = sp_p & (es <= 1.0)
    tsum = np.bincount(edges[tr].reshape(-1), weights=np.repeat(es[tr], 2), minlength=n)
    tcnt = count(tr).astype(float)
    vdec = (vs > 0) & (vs_c <= 0)
    tsum = tsum + np.where(vdec, vs, 0.0)
    tcnt = tcnt + vdec
    w = np.minimum(np.divide(tsum, tcnt, out=np.zeros(n), where=tcnt > 0), 1.0)
    return VertexRules(parent, child, w, sp_p, sp_c)


def dihedral_angles(mesh, vertices=None) -> np.ndarray:
    """(n_edges,) float: angle in degrees between the normals of each edge's two faces.

    0 on a flat edge, 90 on a cube edge; 0 on boundary edges.

    Examples
    --------
    >>> import mr
    >>> np.round(dihedral_angles(mr.shapes.cube()), 9).tolist() == [90.0] * 12
    True
    """
    from .geometry import face_vector_areas, unit_vectors

    N = unit_vectors(face_vector_areas(check_mesh(mesh), vertices))  # (which checks the positions)
    ef = mesh.edge_faces
    inner = (ef[:, 0] >= 0) & (ef[:, 1] >= 0)
    out = np.zeros(mesh.n_edges)
    d = np.einsum("ij,ij->i", N[ef[inner, 0]], N[ef[inner, 1]])
    out[inner] = np.degrees(np.arccos(np.clip(d, -1.0, 1.0)))
    return out


def tag_sharp_edges(mesh, angle: float = 30.0, sharpness: float = INFINITE):
    """Mark the edges whose dihedral angle exceeds ``angle`` degrees as creases.

    Creases from data (CAD-like scans, the semi-regular remesher): an edge is tagged when the
    normals of its two faces differ by more than ``angle``; its sharpness becomes the larger of
    its current one and ``sharpness``.

    Parameters
    ----------
    mesh : Mesh
    angle : float in [0, 180)
        Threshold in degrees (default 30).
    sharpness : float > 0
        Sharpness given to the tagged edges (default infinitely sharp).

    Returns
    -------
    Mesh
        ``mesh`` with the tagged edges' sharpness (same positions and faces).

    Examples
    --------
    >>> import mr
    >>> tag_sharp_edges(mr.shapes.cube()).sharp_edges.size
    12
    >>> tag_sharp_edges(mr.shapes.cube(), angle=95).has_creases
    False
    """
    mesh = check_mesh(mesh)
    angle = check_real(angle, "angle", low=0.0, high=180.0)
    sharpness = check_real(sharpness, "sharpness", low=0.0)
    tagged = dihedral_angles(mesh) > angle
    es = np.maximum(mesh.edge_sharpness, np.where(tagged, min(sharpness, INFINITE), 0.0))
    vs = mesh._vertex_sharpness
    return mesh.with_sharpness(edge_sharpness=es, vertex_sharpness=vs)
