"""Quad tubes: rings of quads along a distance field, closed by grids of quads.

Two uses, one construction. :func:`tube_fill` meshes a *tube with a tip*: a disk whose rim is
a hole in a quad mesh and whose distance from the rim grows towards one tip.
:func:`mr.remesh.hybrid.patch_lost_parts` cuts Instant Meshes' quads away near the thin parts
they lost (a cow's tail, horns, hoof tips, ears) and fills each hole with the scan's own
triangles beyond it; pairing those triangles into quads leaves about half of their vertices
irregular. :func:`closed_tube` meshes a whole closed part from tip to tip, for the parts
Instant Meshes cannot remesh (too small, or thin and bent: the legs of pyvista's ant).

The level sets of the distance (from the rim, or from a tip) are single closed loops; each
is resampled at the same even number of points, consecutive rings are joined by bands of
quads, and an open end is closed by a grid of quads (:func:`grid_cap`). Every ring vertex has
valence 4; a cap adds 4 irregular vertices (its corners), the fewest a quad disk whose rim
vertices all get one inward edge can have (``Σ (4 − valence) = 4`` inside a quad disk), so a
closed tube has 8, the fewest a quad mesh of a sphere can have without valence 2. A part
whose level sets split into several long loops (a branching part) or whose quads would be
degenerate or face into the tube is refused. :func:`split_tubes` then cuts such a patch
along one level loop of its distance from the rim (a pants decomposition at one level: a
cow's head at its horns and ears, its tail's wide root from the tail) and makes a tube of
every piece beyond the loop that is a tube with a tip; the caller pairs the rest.
"""

from __future__ import annotations

import numbers

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph
from scipy.spatial import cKDTree

from .._core.sparse import group_rows
from .._core.validation import as_points, check_mesh, check_real, real_array
from ..errors import MeshError, ParameterError
from ..geometry import face_vector_areas, unit_vectors
from ..mesh import Mesh
from .quality import folded_faces, quad_shape

#: Quad counts a closed part's tube is tried at, as multiples of the share asked for (the
#: first that builds is kept).
SIZE_RETRIES = (1.0, 1.3, 0.8, 1.6)

#: Most points a closed tube's rings may have: a part whose largest level loop is more quad
#: sizes round than this is round, not thin, and a tube of it would put as many points on
#: the tiny rings next to its tips (slivers, about twice the quads asked for).
MAX_CLOSED_RING = 16

#: Most points a ring of :func:`tube_fill` may have (the rim's): :func:`grid_cap` compares
#: every corner choice, O(k⁴) work.
MAX_RING = 64

#: Most rings a tube may have (the work grows with them; a tube of more rings is a part far
#: longer than wide at a tiny quad size, better left to the fallback).
MAX_RINGS = 512

#: Smallest scaled Jacobian (sine of the worst corner angle, against the quad's own normal) a
#: closed tube's quads may have. Quads of rings round a thin bent plate are not planar and
#: reach -0.1 at the bends of pyvista's ant's legs, which fit well; a corner folded back by
#: more than about 15° (-0.25) is a twist or a quad folded over itself.
MIN_CLOSED_SHAPE = -0.25

__all__ = ["distance_from_rim", "iso_loops", "resample_loop", "grid_cap", "tube_fill", "split_tubes",
           "closed_tube", "zip_loops", "face_components"]


def _triangles(X, T, rim, caller: str):
    """``X`` (n, 3) float64, ``T`` (t, 3) and ``rim`` (k,) int64 indexing ``X``, or a
    MeshError naming ``caller`` and the first offending entry (X's values are not checked:
    the callers report non-finite positions as a reason, not an error)."""
    X = real_array(X, f"{caller}: X")
    if X.ndim != 2 or X.shape[1] != 3:
        raise MeshError(f"{caller}: X must have shape (n, 3), got {X.shape}")
    out = [X]
    for name, a, shape in (("T", T, (-1, 3)), ("rim", rim, (-1,))):
        try:
            a = np.asarray(a)
        except (TypeError, ValueError) as exc:  # (ragged lists)
            raise MeshError(f"{caller}: {name} could not be read as an integer array: {exc}") from None
        if a.size == 0:
            a = np.zeros((0,) + shape[1:], np.int64)  # (an empty list: nothing to fill)
        if a.dtype.kind not in "iu":
            raise MeshError(f"{caller}: {name} must be integer vertex indices, got dtype {a.dtype}")
        if a.ndim != len(shape) or a.shape[1:] != shape[1:]:
            raise MeshError(f"{caller}: {name} must have shape {'(t, 3)' if name == 'T' else '(k,)'}, got {a.shape}")
        out_of_range = (a < 0) | (a >= len(X))
        bad = np.flatnonzero(out_of_range.any(axis=1) if a.ndim == 2 else out_of_range)
        if bad.size:
            what = "triangle" if name == "T" else "rim entry"
            raise MeshError(f"{caller}: {what} {int(bad[0])} ({a[bad[0]].tolist()}) indexes a vertex outside "
                            f"0..{len(X) - 1}")
        out.append(a.astype(np.int64, copy=False))
    return tuple(out)


def distance_from_rim(X, T, rim) -> np.ndarray:
    """Shortest-path distance along the edges of the triangles ``T`` from the vertices ``rim``.

    Parameters
    ----------
    X : (n, 3) float
        Vertex positions.
    T : (t, 3) int
        Triangles.
    rim : (k,) int
        Source vertices (distance 0).

    Returns
    -------
    (n,) float
        ``inf`` for vertices not connected to ``rim``.

    Examples
    --------
    >>> import numpy as np
    >>> X = np.array([[0., 0, 0], [1, 0, 0], [2, 0, 0], [1, 1, 0]])
    >>> distance_from_rim(X, np.array([[0, 1, 3], [1, 2, 3]]), [0]).tolist()
    [0.0, 1.0, 2.0, 1.4142135623730951]
    """
    import scipy.sparse as sp
    from scipy.sparse import csgraph

    X, T, rim = _triangles(X, T, rim, "distance_from_rim")
    # the undirected edges, as unique int64 keys (a row-wise unique sorts 10-50x slower)
    pairs = np.sort(T[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    keys = np.unique(pairs[:, 0] * len(X) + pairs[:, 1])
    E = np.stack([keys // len(X), keys % len(X)], 1)
    w = np.linalg.norm(X[E[:, 0]] - X[E[:, 1]], axis=1)
    # a zero-length edge would be dropped as "no edge" by the sparse graph: give it a floor
    w = np.maximum(w, 1e-12 * max(float(w.max(initial=0.0)), 1e-300))
    g = sp.csr_array((w, (E[:, 0], E[:, 1])), shape=(len(X), len(X)))
    return csgraph.dijkstra(g, directed=False, indices=rim, min_only=True)


def iso_loops(X, T, f, t: float):
    """The level set ``f = t`` of a piecewise-linear field on oriented triangles, as loops.

    A vertex with ``f >= t`` counts as above the level, so no crossing falls on a vertex
    twice. Every loop runs with the side where ``f`` is larger on its left (seen from the
    triangles' normals): the direction in which a disk's boundary runs when ``f`` grows
    inwards, so rings of a disk's distance field run the way its rim does.

    Parameters
    ----------
    X : (n, 3) float
    T : (t, 3) int
        Consistently oriented triangles of a manifold surface.
    f : (n,) float
    t : float

    Returns
    -------
    list of (m_i, 3) float
        Closed polylines (the last point joins the first); open level sets (ones reaching the
        surface's boundary) are not returned.

    Examples
    --------
    >>> import numpy as np
    >>> X = np.array([[0., 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]])
    >>> T = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1]])
    >>> f = np.array([1.0, 0, 0, 0, 0])          # a peak in the middle
    >>> [len(l) for l in iso_loops(X, T, f, 0.5)]
    [4]
    """
    X = np.asarray(X, np.float64)
    T = np.asarray(T, np.int64)
    f = np.asarray(f, np.float64)
    above = f >= t
    u = T  # corner c's edge runs from T[:, c] to T[:, c + 1]
    w = np.roll(T, -1, axis=1)
    down = above[u] & ~above[w]
    up = ~above[u] & above[w]
    cross = (down.sum(1) == 1) & (up.sum(1) == 1)
    if not cross.any():
        return []
    # crossing points are identified by their (undirected) edge
    key_of = lambda a, b: np.minimum(a, b) * len(X) + np.maximum(a, b)  # noqa: E731
    rows = np.flatnonzero(cross)
    cd, cu = np.argmax(down[rows], 1), np.argmax(up[rows], 1)
    k_start = key_of(u[rows, cd], w[rows, cd])  # the loop leaves the triangle's "above" part here
    k_end = key_of(u[rows, cu], w[rows, cu])
    keys, inv = np.unique(np.concatenate([k_start, k_end]), return_inverse=True)
    start, end = inv[:rows.size], inv[rows.size:]
    a, b = keys // len(X), keys % len(X)
    s = (t - f[a]) / np.where(f[b] != f[a], f[b] - f[a], 1.0)
    P = X[a] + np.clip(s, 0.0, 1.0)[:, None] * (X[b] - X[a])
    nxt = np.full(keys.size, -1, np.int64)
    nxt[start] = end
    has_prev = np.zeros(keys.size, bool)
    has_prev[end] = True
    loops, seen = [], np.zeros(keys.size, bool)
    for p0 in np.flatnonzero(has_prev & (nxt >= 0)):  # a walk per loop: loops are short
        if seen[p0]:
            continue
        walk, p = [], p0
        while p >= 0 and not seen[p]:
            seen[p] = True
            walk.append(p)
            p = nxt[p]
        if p == p0:
            loops.append(P[walk])
    return loops


def _cumulative(P) -> np.ndarray:
    """(m + 1,) arc length along the closed polyline ``P`` from its first point, back to it."""
    seg = np.linalg.norm(np.roll(P, -1, axis=0) - P, axis=1)
    return np.concatenate([[0.0], np.cumsum(seg)])


def _closest_fractions(P, Q) -> np.ndarray:
    """(q,) arc-length fraction along the closed polyline ``P`` (m, 3) of the closest point
    of every point of ``Q`` (q, 3) (all segments against all points: rings are short)."""
    A = P
    B = np.roll(P, -1, axis=0)
    D = B - A
    dd = np.maximum(np.einsum("ij,ij->i", D, D), 1e-300)
    s = np.clip(np.einsum("qmj,mj->qm", Q[:, None] - A[None], D) / dd, 0.0, 1.0)  # (q, m)
    C = A[None] + s[..., None] * D[None]
    best = np.argmin(np.sum((C - Q[:, None]) ** 2, axis=2), axis=1)
    cum = _cumulative(P)
    seg = cum[1:] - cum[:-1]
    return (cum[best] + s[np.arange(len(Q)), best] * seg[best]) / max(cum[-1], 1e-300)


def resample_loop(P, previous, evenness: float = 0.0, *, min_step: float = 0.25) -> np.ndarray:
    """``len(previous)`` points of the closed polyline ``P`` following the ring ``previous``.

    Every point of ``previous`` goes to its closest point on ``P``; the steps between them
    along ``P`` are made positive (at least ``min_step`` of an even step, so consecutive
    rings do not twist or collapse quads between them) and blended with even steps by
    ``evenness`` (0: the closest points, 1: even spacing from the first of them). If the
    closest points do not go round ``P`` once in ``previous``'s direction (the rings are too
    different: a notch of ``previous``, or a small ring far from a larger loop, whose closest
    points all land on one spot), the points are spaced evenly, turned to follow
    ``previous`` about the rings' centres (:func:`_aligned_ring`).

    Parameters
    ----------
    P : (m, 3) float
        Closed polyline (its last point joins the first), m >= 2, running the same way round
        as ``previous``.
    previous : (k, 3) float
        The ring before.
    evenness : float, default 0
    min_step : float, default 0.25

    Returns
    -------
    (k, 3) float

    Examples
    --------
    >>> import numpy as np
    >>> P = np.array([[0., 0, 0], [2, 0, 0], [2, 2, 0], [0, 2, 0]])
    >>> resample_loop(P, P + [0, 0, 1]).tolist()
    [[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [2.0, 2.0, 0.0], [0.0, 2.0, 0.0]]
    """
    P = np.asarray(P, np.float64)
    Q = np.asarray(previous, np.float64)
    k = len(Q)
    u = _closest_fractions(P, Q)
    step = (np.roll(u, -1) - u + 0.5) % 1.0 - 0.5  # signed steps, each within half a loop
    if abs(step.sum() - 1.0) > 1e-6:  # (they do not wind once: even spacing, turned to follow)
        return _aligned_ring(P, Q, k)
    step = np.maximum(step, min_step / k)
    step = (1.0 - evenness) * step / step.sum() + evenness / k
    fractions = u[0] + np.concatenate([[0.0], np.cumsum(step)[:-1]])
    return _points_at(P, fractions % 1.0)


def _points_at(P, fractions) -> np.ndarray:
    """(q, 3) points of the closed polyline ``P`` at arc-length ``fractions`` (q,) in [0, 1)."""
    s = _cumulative(P)
    closed = np.vstack([P, P[:1]])
    x = np.asarray(fractions) * s[-1]
    i = np.clip(np.searchsorted(s, x, side="right") - 1, 0, len(P) - 1)
    seg = np.maximum(s[i + 1] - s[i], 1e-300)
    return closed[i] + ((x - s[i]) / seg)[:, None] * (closed[i + 1] - closed[i])


def _even_ring(P, k: int) -> np.ndarray:
    """``k`` points evenly spaced by arc length along the closed polyline ``P`` from its first."""
    return _points_at(P, np.arange(k) / k)


def _level_loop(X, T, f, t: float, h: float, small_loop: float, span=None):
    """The one long level loop ``f = t`` of a tube, ``(loop, length, "")``, or
    ``(None, 0, why)`` when the level set has none or several (a branching part).

    Loops shorter than ``small_loop * h`` round small bumps of the distance field (a graph
    distance has some): the bands pass over them. ``span``: the (low, high) of ``f`` over each
    triangle, to pass :func:`iso_loops` only the triangles the level crosses."""
    if span is not None:
        T = T[(span[0] < t) & (span[1] >= t)]
    loops = iso_loops(X, T, f, t)
    lengths = np.array([_cumulative(l)[-1] for l in loops])
    long = int(np.sum(lengths >= small_loop * h))
    if lengths.size == 0 or long > 1:
        return None, 0.0, (f"the distance {t / h:.2f} edge lengths from the start has {long} long level loops "
                           f"(a branching part, not a tube)")
    i = int(np.argmax(lengths))
    return loops[i], float(lengths[i]), ""


def _bands(k: int, n: int) -> np.ndarray:
    """(k n, 4) quads joining ring r to ring r + 1 (r < n) of k points each, numbered r k + j:
    oriented like the surface when the rings run with it on their left, each ring farther on."""
    r = np.repeat(np.arange(n), k)
    j = np.tile(np.arange(k), n)
    jn = (j + 1) % k
    return np.stack([r * k + j, r * k + jn, (r + 1) * k + jn, (r + 1) * k + j], 1)


def _degenerate(Q, h: float) -> str:
    """Why the quads ``Q`` (q, 4, 3) are degenerate at edge length ``h`` (an edge shorter than
    ``1e-3 h`` or an area below ``1e-4 h²``), or ``""``."""
    edge = np.linalg.norm(np.roll(Q, -1, axis=1) - Q, axis=2).min()
    area = 0.5 * np.linalg.norm(np.cross(Q[:, 2] - Q[:, 0], Q[:, 3] - Q[:, 1]), axis=1).min()
    if edge < 1e-3 * h or area < 1e-4 * h * h:
        return f"a quad of the tube is degenerate (edge {edge / h:.2g} h, area {area / h / h:.2g} h²)"
    return ""


def _onto_tip(X, T, beyond, points) -> np.ndarray:
    """A cap's inner nodes ``points`` onto the triangles ``T[beyond]`` past its ring (as they are
    if there are none)."""
    if len(points) and beyond.any():
        return _closest_on_triangles(X, T[beyond], points)
    return points


def _grid_index(k: int, start: int, a: int) -> np.ndarray:
    """(a + 1, b + 1) ring index of every boundary node of the grid (b = k/2 − a) spanned by a
    ring of ``k`` points with corners at ring indices ``start``, ``start + a``, ``start + a +
    b``, ``start + 2a + b`` (−1 inside). The grid's (i, j) order runs round its boundary the
    way the ring does, so quads ``(i, j), (i+1, j), (i+1, j+1), (i, j+1)`` are oriented like
    the surface the ring bounds."""
    b = k // 2 - a
    idx = np.full((a + 1, b + 1), -1, np.int64)
    i, j = np.arange(a + 1), np.arange(b + 1)
    idx[i, 0] = start + i
    idx[a, j] = start + a + j
    idx[i, b] = start + a + b + (a - i)
    idx[0, j] = (start + 2 * a + b + (b - j))
    idx[idx >= 0] %= k
    return idx


def _coons_many(Rs, idx, a: int, b: int) -> np.ndarray:
    """(s, a + 1, b + 1, 3) Coons-patch nodes of the grid with boundary ring indices ``idx``
    (:func:`_grid_index`) over each ring of ``Rs`` (s, k, 3)."""
    i, j = np.arange(a + 1), np.arange(b + 1)
    bottom, top = Rs[:, idx[:, 0]], Rs[:, idx[:, b]]          # (s, a+1, 3)
    left, right = Rs[:, idx[0, :]], Rs[:, idx[a, :]]          # (s, b+1, 3)
    U = (i / a)[None, :, None, None]
    W = (j / b)[None, None, :, None]
    c00, c10 = Rs[:, idx[0, 0]][:, None, None], Rs[:, idx[a, 0]][:, None, None]
    c11, c01 = Rs[:, idx[a, b]][:, None, None], Rs[:, idx[0, b]][:, None, None]
    return ((1 - W) * bottom[:, :, None] + W * top[:, :, None] + (1 - U) * left[:, None] + U * right[:, None]
            - ((1 - U) * (1 - W) * c00 + U * (1 - W) * c10 + U * W * c11 + (1 - U) * W * c01))


def _grid_quads(a: int, b: int) -> np.ndarray:
    """(a*b, 4) node numbers ``i * (b + 1) + j`` of the quads of an (a + 1) x (b + 1) grid."""
    i, j = np.meshgrid(np.arange(a), np.arange(b), indexing="ij")
    n = (i * (b + 1) + j).ravel()
    return np.stack([n, n + (b + 1), n + (b + 1) + 1, n + 1], 1)


def grid_cap(ring, tip=None):
    """Quads closing the ring ``ring`` (k even): an ``a x b`` grid with ``a + b = k/2``.

    Every ring point but the grid's 4 corners gets one inward edge (valence 4 next to a band
    of quads), and the grid's inner nodes have valence 4: 4 irregular vertices, the fewest a
    quad cap can have when every ring point of a tube has one edge below it. Of all corner
    choices (``k`` starts × ``k/2 − 1`` side lengths) the one whose worst quad is the least
    skewed wins: the largest smallest scaled Jacobian against the ring's mean normal (to 0.01),
    then the largest mean.

    Parameters
    ----------
    ring : (k,) array of (3,) float
        Closed loop, k even, k >= 4, running round the surface it closes anticlockwise.
    tip : (3,) float, optional
        The tip the cap covers: the inner nodes (Coons-patch interpolation of the ring) are
        lifted towards it, most in the middle, so the caller's projection finds the tip.

    Returns
    -------
    points : (p, 3) float
        The grid's inner nodes ((a − 1)(b − 1) of them).
    quads : (a*b, 4) int
        Indices ``0 .. k-1`` are ring points, ``k ..`` the inner nodes.
    score : float
        The worst quad's scaled Jacobian (<= 0: a degenerate cap).

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0, 2 * np.pi, 8, endpoint=False)
    >>> ring = np.stack([np.cos(t), np.sin(t), 0 * t], 1)
    >>> points, quads, score = grid_cap(ring)
    >>> points.shape, quads.shape, round(score, 3)   # a 1 x 3 strip: corners of 135 degrees
    ((0, 3), (3, 4), 0.707)
    """
    R, _ = as_points(ring, what="grid_cap: ring", row="ring point")
    k = len(R)
    if R.shape[1] != 3 or k < 4 or k % 2:
        raise MeshError(f"a grid cap needs an even ring of at least 4 points in 3-D, got shape {R.shape}")
    # the ring's mean normal (Newell): the direction the cap faces
    n = np.cross(R, np.roll(R, -1, axis=0)).sum(axis=0)
    n = n / max(np.linalg.norm(n), 1e-300)
    best = None
    for a in range(1, k // 2):  # a Python loop over the few side lengths; starts vectorized below
        b = k // 2 - a
        if a > b:
            break  # (a, b) and (b, a) are the same grids turned by a corner
        quads = _grid_quads(a, b)
        # every start at once: the grid from start s is the one from start 0 of the ring
        # turned by s (a batch of rings, not a Python loop over the starts)
        starts = np.arange(k if a < b else k // 2)
        idx0 = _grid_index(k, 0, a)
        Rs = R[(np.arange(k)[None, :] + starts[:, None]) % k]          # (starts, k, 3)
        C = _coons_many(Rs, idx0, a, b).reshape(len(starts), -1, 3)    # (starts, nodes, 3)
        shapes = quad_shape(C[:, quads].reshape(-1, 4, 3), n).reshape(len(starts), -1)
        # the worst quad first; among grids within 0.01 of the best worst quad, the better
        # average (on a round ring every grid's worst quad is a corner one of about the same
        # angle, and the worst alone would pick a 1 x (k/2 - 1) strip of long chords)
        rank = np.round(shapes.min(axis=1), 2) + 1e-3 * shapes.mean(axis=1)
        s = int(np.argmax(rank))
        if best is None or rank[s] > best[0] + 1e-12:
            best = (float(rank[s]), float(shapes[s].min()), a, b, int(starts[s]))
    _, score, a, b, start = best
    idx = _grid_index(k, start, a)
    coons = _coons_many(R[None], idx, a, b)[0]
    inner = idx.ravel() < 0
    P = coons.reshape(-1, 3)
    if tip is not None and inner.any():
        # a bump that is 1 in the middle of the grid and 0 on its boundary
        U, W = np.meshgrid(np.arange(a + 1) / a, np.arange(b + 1) / b, indexing="ij")
        bump = (np.sin(np.pi * U) * np.sin(np.pi * W)).ravel()
        lift = np.asarray(tip, np.float64) - R.mean(axis=0)
        P = P + bump[:, None] * lift
    number = np.where(inner, k + np.cumsum(inner) - 1, idx.ravel())
    return P[inner], number[_grid_quads(a, b)], score


def tube_fill(X, T, rim, h: float, *, min_shape: float | None = None, small_loop: float = 1.0,
              over_folds=None):
    """Quads filling a disk of triangles as a tube from its rim to its tip, or why not.

    Parameters
    ----------
    X : (n, 3) float
        Vertex positions of the disk.
    T : (t, 3) int
        Its triangles: a consistently oriented topological disk whose boundary is ``rim``.
    rim : (k,) int
        The disk's boundary loop in the direction its triangles run along it (the disk on
        the loop's left), k even.
    h : float
        Wanted edge length across the rings (the neighbouring quads' edge length).
    min_shape : float, optional
        Refuse the tube if a quad's smallest scaled Jacobian (against its own vector-area
        normal) is below this. None (default): no such test, only degenerate quads (an edge
        shorter than ``1e-3 h``, an area below ``1e-4 h²``) and quads folded against a
        neighbour (normals more than 120° apart) are refused. The first band joins the hole's
        rim, a jagged loop of the kept quads that is often far from planar, to a level loop
        of the scan, and its quads are then non-planar (negative corners against their mean
        normal) without folding; on pymeshlab's cow a test at 0.1 refused every tube but one,
        and the fit of the fine levels to the scan irons those quads out.
    small_loop : float, default 1.0
        Level loops shorter than this many ``h`` (bumps of the distance field) are ignored;
        two or more longer ones make the part branching (not a tube).
    over_folds : callable, optional
        ``over_folds(points) -> bool array``: whether quads centred at ``points`` (q, 3) lie
        over folds of the scan (a thin plate's rim, such as an ear's), where a tube folds as
        the scan does and may. None (default): no quad may fold. If quads fold elsewhere and
        the tube has two rings or more, it is tried once more with its cap on the ring before
        the last (a pointed tip folds its last band against the cap).

    Returns
    -------
    points : (p, 3) float or None
        New vertices (ring points on the disk, then the cap's inner nodes, lifted towards the
        tip and projected onto the disk), None if the disk is not tube-like.
    quads : (f, 4) int or None
        Indices ``0 .. k-1`` are ``rim``'s vertices in order, ``k ..`` are ``points``;
        oriented like ``T``.
    why : str
        What was built, or why no tube fits.

    Examples
    --------
    A closed cylinder's side and cap, cut open at the bottom: 8 rim points, 3 rings.

    >>> import numpy as np
    >>> from mr.remesh.tubes import tube_fill
    >>> t = np.linspace(0, 2 * np.pi, 8, endpoint=False)
    >>> rings = [np.stack([np.cos(t), np.sin(t), np.full(8, z)], 1) for z in (0.0, 1.0, 2.0)]
    >>> X = np.vstack(rings + [[[0.0, 0.0, 2.5]]])
    >>> j = np.arange(8); jn = (j + 1) % 8
    >>> side = [np.stack([r * 8 + j, r * 8 + jn, (r + 1) * 8 + jn], 1) for r in (0, 1)]
    >>> side += [np.stack([r * 8 + j, (r + 1) * 8 + jn, (r + 1) * 8 + j], 1) for r in (0, 1)]
    >>> top = np.stack([16 + j, 16 + jn, np.full(8, 24)], 1)
    >>> points, quads, why = tube_fill(X, np.vstack(side + [top]), j, 1.0)
    >>> quads.shape[1], why.startswith("tube")
    (4, True)
    """
    X, T, rim = _triangles(X, T, rim, "tube_fill")
    k = rim.size
    h = check_real(h, "tube_fill: the edge length h", low=0.0, low_open=True)
    small_loop = check_real(small_loop, "tube_fill: small_loop", low=0.0)
    if min_shape is not None:
        min_shape = check_real(min_shape, "tube_fill: min_shape", low=-1.0, high=1.0, why="a scaled Jacobian")
    if not np.isfinite(X).all():
        return None, None, "non-finite vertex coordinates"
    if k < 4 or k % 2:
        return None, None, f"a rim of {k} vertices (a tube needs an even number, at least 4)"
    if k > MAX_RING:
        return None, None, f"a rim of {k} vertices (more than {MAX_RING}: a hole too large for one tube)"
    # the disk on the rim's left: each rim edge runs the way one of the triangles runs it
    n = len(X)
    directed = np.unique(T[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2) @ np.array([n, 1]))
    rim_edges = rim * n + np.roll(rim, -1)
    if not np.isin(rim_edges, directed).all():
        return None, None, "the rim does not run the way the triangles run along it"
    f = distance_from_rim(X, T, rim)
    if not np.all(np.isfinite(f)):
        return None, None, "the patch is not connected to its rim"
    length = float(f.max())
    R0 = X[rim]
    n_rings = int(min(round(length / h), MAX_RINGS + 1)) if length > 0.25 * h else 0
    if n_rings > MAX_RINGS:
        return None, None, f"more than {MAX_RINGS} rings (length {length / h:.3g} edge lengths)"
    # ring i at i·L/(n + 1/2): even bands of about h, the last half band left for the cap
    levels = np.arange(1, n_rings + 1) * length / (n_rings + 0.5)
    rings = [R0]
    fT = f[T]
    span = fT.min(axis=1), fT.max(axis=1)
    for i, t in enumerate(levels, 1):  # a Python loop over the few rings
        loop, _, why = _level_loop(X, T, f, t, h, small_loop, span)
        if loop is None:
            return None, None, why
        # each ring follows the one before (closest points), spaced more evenly towards the
        # tip, where the rim's unevenness (a jagged cut) means nothing
        rings.append(resample_loop(loop, rings[-1], evenness=i / (n_rings + 1)))
    tip = X[int(np.argmax(f))] if n_rings else None
    why = ""
    # a pointed tip can fold its last band against the cap: the cap then goes on the ring
    # before (a loop over at most two tries)
    for n in ([n_rings, n_rings - 1] if n_rings > 1 else [n_rings]):
        points, quads, why, folds = _close_tube(X, T, rings[:n + 1], levels[:n], tip, span, h, min_shape, over_folds)
        if not folds:
            break
    return points, quads, why


def _close_tube(X, T, rings, levels, tip, span, h: float, min_shape, over_folds):
    """:func:`tube_fill`'s quads from its ``rings`` (the rim first) and a cap on the last:
    ``(points, quads, what, False)``, or ``(None, None, why, folds)`` with ``folds`` True if
    it failed only because quads fold."""
    n_rings, R0, k = len(rings) - 1, rings[0], len(rings[0])
    cap_pts, cap_quads, _ = grid_cap(rings[-1], tip)
    if tip is not None:  # the lifted inner nodes go onto the part of the disk beyond the last ring
        cap_pts = _onto_tip(X, T, span[1] > levels[-1], cap_pts)
    # numbering: rim 0..k-1, ring r >= 1 at k*r .. k*r + k-1, then the cap's inner nodes
    last = n_rings * k
    cap = np.where(cap_quads < k, last + cap_quads, (n_rings + 1) * k + cap_quads - k)
    quads = np.vstack([_bands(k, n_rings), cap])
    points = np.vstack(rings[1:] + [cap_pts]) if (n_rings or len(cap_pts)) else np.zeros((0, 3))
    Xall = np.vstack([R0, points])
    Q = Xall[quads]
    why = _degenerate(Q, h)
    if why:
        return None, None, why, False
    if min_shape is not None:
        shape = quad_shape(Q)
        if shape.min() < min_shape:
            return None, None, f"a quad of the tube is twisted (scaled Jacobian {shape.min():.2f})", False
    folded = folded_faces(Mesh(Xall, quads, validate=False))
    if over_folds is not None and folded.any():
        folded[folded] = ~over_folds(Q[folded].mean(axis=1))
    fold = int(folded.sum())
    if fold:
        return None, None, f"{fold} quads of the tube fold against a neighbour", True
    return points, quads, f"tube: {n_rings} ring(s) of {k} vertices and a {len(cap)}-quad cap", False


def _closest_on_triangles(X, T, points) -> np.ndarray:
    """Closest points of ``points`` on the triangles ``X[T]`` (VTK's locator, as the rest of
    the package)."""
    from ._project import closest_points

    used, inv = np.unique(T, return_inverse=True)
    _, P = closest_points(Mesh(X[used], inv.reshape(-1, 3), validate=False), points)
    return P


def _aligned_ring(P, previous, k: int, oversample: int = 8) -> np.ndarray:
    """``k`` points evenly spaced along the closed polyline ``P``, turned to follow the ring
    ``previous``: of ``oversample * k`` starts, the one whose points point from their ring's
    centre most nearly as ``previous``'s points do from its (so rings that shrink towards a
    tip, or lie far from the one before, join without a twist, which closest points do not
    guarantee)."""
    m = oversample * k
    E = _even_ring(P, m)
    idx = (np.arange(m)[:, None] + oversample * np.arange(k)[None, :]) % m  # (starts, k)
    D = unit_vectors(E - E.mean(axis=0))[idx]  # (starts, k, 3)
    Dp = unit_vectors(previous - previous.mean(axis=0))
    best = int(np.argmax(np.einsum("skc,kc->s", D, Dp)))
    return E[idx[best]]


def _signed_volume(X, T) -> float:
    """Six times the signed volume enclosed by the triangles ``T`` (positive: facing out)."""
    return float(np.einsum("ij,ij->i", X[T[:, 0]], np.cross(X[T[:, 1]], X[T[:, 2]])).sum())


def closed_tube(mesh, faces: float, *, small_loop: float = 1.0):
    """Quad base of a closed, elongated genus-0 triangle part: a tube of rings from tip to tip,
    closed by a grid cap at each end.

    The tips come from a double sweep of shortest paths along the edges (the vertex farthest
    from the part's first vertex, then the vertex farthest from that one: about the ends of a
    longest shortest path); the rings are level loops of the distance from the first tip, at
    least two, each with the same even number ``k`` of points (about the part's largest level
    loop over the quad size), joined by bands of quads; :func:`grid_cap` closes both ends.
    Every vertex but the caps' 8 corners has valence 4: ``Σ (4 − valence) = 4χ = 8`` makes 8
    the fewest irregular vertices a quad mesh of a sphere can have when none has valence 2.
    :func:`mr.semi_regular` gives it to a closed part Instant Meshes cannot remesh: too small
    for field-aligned quads, or thin and bent (the legs and antennae of pyvista's ant, which
    it breaks into pieces).

    Parameters
    ----------
    mesh : Mesh
        One closed, manifold, consistently oriented triangle component of genus 0.
    faces : float
        Wanted quads: the quad size is ``sqrt(area / faces)``.
    small_loop : float, default 1.0
        Level loops shorter than this many quad sizes are ignored (see :func:`tube_fill`).

    Returns
    -------
    base : Mesh or None
        All quads, closed, oriented like ``mesh``; None when the part branches (a level set
        with two long loops), a ring would need more than :data:`MAX_CLOSED_RING` points or
        the tube more than :data:`MAX_RINGS` rings, or a quad is degenerate, twisted (scaled
        Jacobian below :data:`MIN_CLOSED_SHAPE`) or faces into the tube, at every size of
        :data:`SIZE_RETRIES`.
    note : str
        What was made, or why not.

    Examples
    --------
    >>> import numpy as np, mr
    >>> from mr.remesh.tubes import closed_tube
    >>> rod = mr.catmull_clark(mr.shapes.cube(), 3).triangulate()
    >>> rod = rod.with_vertices(rod.vertices * [4.0, 1.0, 1.0])   # a 4 x 1 x 1 box, rounded
    >>> base, note = closed_tube(rod, 24)
    >>> bool(base.is_closed), int((base.valence != 4).sum()), note.startswith("a tube")
    (True, 8, True)
    """
    check_mesh(mesh)
    if isinstance(faces, (bool, np.bool_)) or not isinstance(faces, numbers.Real):
        # (a number ≤ 0 or not finite is a reason, as for any part without a tube)
        raise ParameterError(f"closed_tube: faces must be a real number, got {faces!r:.40}")
    small_loop = check_real(small_loop, "closed_tube: small_loop", low=0.0)
    if not (mesh.n_faces and mesh.is_uniform and int(mesh.face_sizes[0]) == 3 and mesh.is_manifold
            and mesh.is_closed and mesh.n_components == 1 and mesh.euler_characteristic == 2):
        return None, "not a closed genus-0 triangle component"
    if not mesh.is_consistently_oriented:
        return None, "not consistently oriented"
    X, T = mesh.vertices, mesh.faces
    if not np.isfinite(X).all():
        return None, "non-finite vertex coordinates"
    with np.errstate(over="ignore", invalid="ignore"):
        area = 0.5 * float(np.linalg.norm(face_vector_areas(mesh), axis=1).sum())
    if not (np.isfinite(area) and area > 0 and np.isfinite(faces) and faces > 0):
        return None, f"no tube of {faces:g} quads over a part of area {area:g}"
    used = np.unique(T)
    first = distance_from_rim(X, T, used[:1])
    tip_a = int(used[np.argmax(first[used])])
    f = distance_from_rim(X, T, [tip_a])
    tip_b = int(used[np.argmax(f[used])])
    outward = np.sign(_signed_volume(X, T))  # (+1: the part's triangles face out)
    whys = []
    # a coarse part can put a ring across a sharp turn at one size and not at another: a few
    # sizes, as Instant Meshes is retried (a loop over at most 4 sizes)
    for scale in SIZE_RETRIES:
        base, why = _tube(mesh, f, tip_a, tip_b, outward, np.sqrt(area / max(float(faces) * scale, 1.0)), small_loop)
        if base is not None:
            return base, why
        whys.append(f"x{scale:g}: {why}")
    return None, "; ".join(whys)


def _tube(mesh, f, tip_a: int, tip_b: int, outward: float, h: float, small_loop: float):
    """:func:`closed_tube` at quad size ``h``, ``f`` the distance from ``tip_a``, ``outward``
    the sign of the part's signed volume."""
    X, T = mesh.vertices, mesh.faces
    length = float(f[tip_b])
    # at least two rings: one ring of 4 points would give two caps on the same 4 vertices
    # (valence 2 everywhere), two give the 6 faces of a box
    n_rings = max(2, int(min(round(length / h), MAX_RINGS + 1)))
    if n_rings > MAX_RINGS:
        return None, f"more than {MAX_RINGS} rings (length {length / h:.3g} quad sizes)"
    # rings at the middles of n equal spans: the half spans at the ends are the caps'
    levels = (np.arange(n_rings) + 0.5) * length / n_rings
    loops = []
    fT = f[T]
    span = fT.min(axis=1), fT.max(axis=1)
    for t in levels:  # a Python loop over the few rings
        loop, length_t, why = _level_loop(X, T, f, t, h, small_loop, span)
        if loop is None:
            return None, why
        if length_t > (MAX_CLOSED_RING + 1) * h:  # (known at once: no more loops are made)
            return None, (f"a level loop {length_t / h:.1f} quad sizes round: a ring of more than "
                          f"{MAX_CLOSED_RING} points (a round part, or quads far smaller than the part is thick)")
        loops.append((loop, length_t))
    k = _even_ring_size(max(l for _, l in loops), h)
    rings = [_even_ring(loops[0][0], k)]
    for loop, _ in loops[1:]:
        rings.append(resample_loop(loop, rings[-1], evenness=0.5))
    # the loops run with the side farther from tip a on their left, like the bands below;
    # the cap at tip a closes the first ring from its other side: the ring reversed
    cap_b_pts, cap_b, _ = grid_cap(rings[-1], X[tip_b])
    cap_a_pts, cap_a, _ = grid_cap(rings[0][::-1], X[tip_a])
    cap_a_pts = _onto_tip(X, T, span[0] < levels[0], cap_a_pts)
    cap_b_pts = _onto_tip(X, T, span[1] > levels[-1], cap_b_pts)
    n_ring_pts = n_rings * k
    last = (n_rings - 1) * k
    qb = np.where(cap_b < k, last + cap_b, n_ring_pts + cap_b - k)
    qa = np.where(cap_a < k, k - 1 - cap_a, n_ring_pts + len(cap_b_pts) + cap_a - k)  # (reversed ring)
    quads = np.vstack([_bands(k, n_rings - 1), qb, qa])
    P = np.vstack(rings + [cap_b_pts, cap_a_pts])
    Q = P[quads]
    why = _degenerate(Q, h)
    if why:
        return None, why
    shape = float(quad_shape(Q).min())
    if shape < MIN_CLOSED_SHAPE:  # (a twist between rings, a sliver at a tip, a cap folded over)
        return None, f"a quad of the tube is twisted or a sliver (scaled Jacobian {shape:.2f})"
    base = Mesh(P, quads, validate=False)
    if not (base.is_manifold and base.is_closed and base.is_consistently_oriented):
        return None, "the tube's quads do not close a consistently oriented surface"
    # oriented like the part: their signed volumes agree
    if _signed_volume(P, np.vstack([quads[:, :3], quads[:, [0, 2, 3]]])) * outward <= 0:
        return None, "the tube's quads face the other way from the part's triangles"
    # every quad faces out of the tube: a band's quad away from the middle of its two rings'
    # centres, a cap's away from its ring's centre and towards its tip
    N = np.cross(Q[:, 2] - Q[:, 0], Q[:, 3] - Q[:, 1])
    centres = np.array([r.mean(axis=0) for r in rings])
    axis = np.vstack([0.5 * (centres[:-1] + centres[1:]).repeat(k, axis=0),
                      np.repeat(centres[-1:], len(qb), axis=0), np.repeat(centres[:1], len(qa), axis=0)])
    away = Q.mean(axis=1) - axis
    # (a cap's middle quads sit on their ring's centre, its side quads face sideways: for the
    # caps, the direction to the quad and the direction to the tip, each of unit length)
    n_bands = k * (n_rings - 1)
    for sl, tip, c in ((slice(n_bands, n_bands + len(qb)), tip_b, centres[-1]),
                       (slice(n_bands + len(qb), None), tip_a, centres[0])):
        away[sl] = unit_vectors(away[sl]) + unit_vectors(X[tip] - c)
    into = np.einsum("ij,ij->i", N, away) * outward <= 0
    if into.any():
        # and against the part under it: only a quad both tests call flipped is (each alone is
        # ambiguous: this one across a thin plate, the first on a cap's flat sides)
        from ._project import closest_points

        cells, _ = closest_points(mesh, Q[into].mean(axis=1))
        M = np.cross(X[T[cells, 1]] - X[T[cells, 0]], X[T[cells, 2]] - X[T[cells, 0]])
        into[into] = np.einsum("ij,ij->i", N[into], M) <= 0
    flipped = int(into.sum())
    if flipped:
        return None, f"{flipped} quads of the tube face into it"
    return Mesh(P, quads), (f"a tube of {n_rings} ring(s) of {k} points between two grid caps "
                            f"({len(quads)} quads)")


#: Fewest points of the first ring of a tube cut off by :func:`split_tubes`. Rings of 4 points
#: are squares whose neighbouring quads already meet at 90°: any twist between rings folds
#: them past 120° (on pymeshlab's cow every tail tube of 4-point rings folded but one, cut off
#: 7 edge lengths down the tail).
MIN_SPLIT_RING = 6


#: Most levels :func:`split_tubes` tries (a patch longer than that many quad edges gets them
#: spread over its length: each level costs a pass over the patch).
MAX_SPLIT_LEVELS = 64


#: Most points of the first ring of a tube cut off by :func:`split_tubes`: pieces rounder
#: than that are not thin parts, and their caps' corner search (O(k⁴), :func:`grid_cap`) took
#: most of the hybrid remesher's time on pymeshlab's cow; 16, as for closed tubes (:data:`MAX_CLOSED_RING`).
MAX_SPLIT_RING = 16


def _even_ring_size(length: float, h: float, least: int = 4) -> int:
    """The even number of points, at least ``least``, of a ring ``length`` long at spacing ``h``."""
    return max(least, 2 * int(round(length / h / 2)))


def zip_loops(A, B) -> np.ndarray:
    """Triangles of the strip between two closed polylines running the same way round.

    Both loops are parameterised by arc length from their closest pair of points; the
    strip advances on whichever loop's next edge midpoint comes first, so the triangles
    follow both loops without crossing. The strip traverses ``A`` in its own direction and
    ``B`` backwards, which is how a strip between a rim ``A`` (seen from the hole) and the
    rim ``B`` of a patch inside it must run to be oriented like both.

    Parameters
    ----------
    A : (p, 3) float
        First loop, p >= 2.
    B : (q, 3) float
        Second loop, q >= 2.

    Returns
    -------
    (p + q, 3) int
        Triangles; indices ``0 .. p-1`` are ``A``'s points, ``p .. p+q-1`` are ``B``'s.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0, 2 * np.pi, 8, endpoint=False)
    >>> A = np.stack([np.cos(t), np.sin(t), 0 * t], 1)
    >>> T = zip_loops(A, 0.5 * A[::2])
    >>> T.shape, sorted(set(T.ravel().tolist())) == list(range(12))
    ((12, 3), True)
    """
    A = np.asarray(A, np.float64)
    B = np.asarray(B, np.float64)
    p, q = len(A), len(B)
    j0 = int(np.argmin(np.linalg.norm(B - A[0], axis=1)))
    rb = np.roll(np.arange(q), -j0)
    Bs = B[rb]

    def params(P):
        seg = np.linalg.norm(np.roll(P, -1, axis=0) - P, axis=1)
        t = np.concatenate([[0.0], np.cumsum(seg)])
        return t / max(t[-1], 1e-300)

    tA, tB = params(A), params(Bs)
    keys = np.concatenate([0.5 * (tA[:-1] + tA[1:]), 0.5 * (tB[:-1] + tB[1:])])
    order = np.argsort(keys, kind="stable")
    on_a = order < p
    i = np.cumsum(on_a) - on_a
    j = np.cumsum(~on_a) - ~on_a
    a0, a1 = i % p, (i + 1) % p
    b0, b1 = p + rb[j % q], p + rb[(j + 1) % q]
    return np.where(on_a[:, None], np.stack([a0, a1, b0], 1), np.stack([a0, b1, b0], 1))


def face_components(m: Mesh) -> np.ndarray:
    """Label of every face: its edge-connected component (through manifold edges, unlike
    :attr:`mr.Mesh.components`, whose faces also join at a vertex).

    Examples
    --------
    >>> import mr
    >>> bowtie = mr.Mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]], [[0, 1, 2], [0, 3, 4]])
    >>> face_components(bowtie).tolist()
    [0, 1]
    """

    ec = m.edge_corners
    two = ec[:, 1] >= 0
    f1, f2 = m.corner_face[ec[two, 0]], m.corner_face[ec[two, 1]]
    g = sp.csr_array((np.ones(f1.size), (f1, f2)), shape=(m.n_faces, m.n_faces))
    return csgraph.connected_components(g, directed=False)[1]


def _split_at(X, T, rim, f, t: float, h: float, small_loop: float, beat: float = 0.0, over_folds=None,
              face_areas=None):
    """:func:`split_tubes` at the one level ``t``: ``(V, rest, tubes, area)`` (``area``: of the
    pieces the tubes replace) or None, also when the disks beyond the level have no more
    area than ``beat``. ``face_areas``: the triangles' areas, if the caller has them."""
    from .instant import boundary_loops

    n = len(X)
    fa = (f >= t)[T]
    A = fa.all(axis=1)
    S = fa.any(axis=1) & ~A  # the triangles the level crosses
    if not A.any():
        return None
    # the long loops a ring of at most MAX_SPLIT_RING points can follow (a piece beyond a
    # rounder one is no thin part; its cap alone would cost O(k⁴))
    loops, sizes = [], []
    for l in iso_loops(X, T[S], f, t):
        length = _cumulative(l)[-1]
        k = _even_ring_size(length, h, MIN_SPLIT_RING)
        if small_loop * h <= length and k <= MAX_SPLIT_RING:
            loops.append(l)
            sizes.append(k)
    if not loops:
        return None
    above = np.flatnonzero(A)
    lab = face_components(Mesh(X, T[above], validate=False))
    if face_areas is None:
        face_areas = 0.5 * np.linalg.norm(face_vector_areas(Mesh(X, T, validate=False)), axis=1)
    areas = np.bincount(lab, face_areas[above])
    if areas.sum() <= beat:
        return None
    by_piece = group_rows(lab, areas.size)  # (the faces of every piece at once, in order)
    trees = [cKDTree(l) for l in loops]
    found = []  # (component faces, ring, tube points, tube quads, area)
    taken = np.zeros(len(loops), bool)
    for c in np.argsort(-areas):  # a Python loop over the few pieces beyond the level, largest first
        faces = above[by_piece.indices[by_piece.indptr[c]:by_piece.indptr[c + 1]]]
        ids, inv = np.unique(T[faces], return_inverse=True)
        piece = Mesh(X[ids], inv.reshape(-1, 3), validate=False)
        rims = boundary_loops(piece)
        if rims is None or len(rims) != 1 or piece.n_vertices - piece.n_edges + piece.n_faces != 1:
            continue  # (not a disk beyond one loop: a branch still to come, left to pairing)
        edge = np.asarray(rims[0], np.int64)
        # the level loop it lies beyond: the one nearest to its rim (mean closest distance)
        d = np.array([tree.query(piece.vertices[edge])[0].mean() for tree in trees])
        j = int(np.argmin(d))
        if taken[j] or d[j] > h:
            continue
        loop, k = loops[j], sizes[j]
        # a ring a little finer can pass a bend the first folds at (a third try with bands of
        # 1.3 edge lengths cost more than it saved on pymeshlab's cow: 16.0 % irregular
        # vertices instead of 15.7 %, 0.24 % folded fine faces instead of 0.20 %)
        for k in ((k, k + 2) if k + 2 <= MAX_SPLIT_RING else (k,)):
            ring = _even_ring(loop, k)
            Z = zip_loops(ring, piece.vertices[edge])
            ids_z = np.concatenate([np.arange(k), k + edge])
            Xd = np.vstack([ring, piece.vertices])
            Td = np.vstack([ids_z[Z], k + piece.faces])
            points, quads, _ = tube_fill(Xd, Td, np.arange(k), h, small_loop=small_loop, over_folds=over_folds)
            if points is not None:
                break
        if points is None:
            continue
        taken[j] = True
        found.append((faces, ids, ring, points, quads, float(areas[c])))
    if not found:
        return None
    # the rest: every triangle but the tubes' pieces and the crossed triangles next to them
    drop = np.zeros(len(T), bool)
    touched = np.zeros((len(found), len(T)), bool)
    for i, (faces, ids, *_) in enumerate(found):  # (the few tubes)
        drop[faces] = True
        touched[i] = S & np.isin(T, ids).any(axis=1)
    if (touched.sum(axis=0) > 1).any():
        return None  # (two tubes' loops cross the same triangle: too close to part)
    drop |= touched.any(axis=0)
    rest = Mesh(X, T[~drop], validate=False)
    rims = boundary_loops(rest) if rest.n_faces else None
    if rims is None or len(rims) != 1 + len(found) or not rest.is_manifold:
        return None
    rims = [np.asarray(r, np.int64) for r in rims]
    # the loop that is not a tube's: the original rim (distance 0), whole (no triangle on it
    # went with a tube)
    first = int(np.argmin([f[r].max() for r in rims]))
    if rims[first].size != rim.size or not np.isin(rim, rims[first]).all():
        return None
    others = [r for i, r in enumerate(rims) if i != first]
    V = [X]
    strips = [T[~drop]]
    off = n
    tubes = []
    for faces, ids, ring, points, quads, area in found:  # (the few tubes)
        k = len(ring)
        d = [np.linalg.norm(X[r][:, None] - ring[None], axis=2).min(axis=1).mean() for r in others]
        r = others.pop(int(np.argmin(d)))
        Z = zip_loops(ring[::-1], X[r])
        ring_ids = off + np.arange(k)
        strips.append(np.concatenate([ring_ids[::-1], r])[Z])
        V.append(ring)
        tubes.append((ring_ids, points, quads, area))
        off += k
    V = np.vstack(V)
    rest = Mesh(V, np.vstack(strips), validate=False)
    if not (rest.is_manifold and rest.is_consistently_oriented):
        return None
    return V, rest.faces, tubes, sum(t[3] for t in tubes)


def split_tubes(X, T, rim, h: float, *, small_loop: float = 1.0, step: float = 1.0):
    """Tubes with tips cut off a disk that is not one (it branches, or its tube folds), and the
    rest of it left to pair.

    A level loop of the distance from the rim cuts the disk into the part before it and the
    pieces beyond it; every piece beyond one long loop that is a tube with a tip gets rings of
    quads and a cap (:func:`tube_fill`), starting from a ring of evenly spaced points on that
    loop. The levels tried are ``step``, ``2 step``, ... edge lengths from the rim; the one
    whose tubes cover the most area wins. A cow's head is a disk whose level loops split into
    horns and ears two edge lengths from the cut: the horns and ears become tubes, the head
    between them is paired; its tail's patch is a wide band round the root, then a long
    single tube.

    Parameters
    ----------
    X, T, rim
        The disk, as for :func:`tube_fill` (``rim`` of any length).
    h : float
        Wanted edge length (the quad size).
    small_loop : float, default 1.0
        Level loops shorter than this many ``h`` are ignored (see :func:`tube_fill`).
    step : float, default 1.0
        Spacing of the levels tried, in ``h``.

    Returns
    -------
    V : (n + r, 3) float or None
        ``X`` followed by the points of the tubes' first rings; None if no level gives a tube.
    rest : (m, 3) int or None
        Triangles over ``V`` of the part to pair (the disk before the level, the pieces that
        are not tubes, and strips from it to the rings): its rims are ``rim`` and the rings.
    tubes : list of (ring, points, quads)
        Per tube: ``ring`` (k,) its first ring's indices in ``V``, ``points`` its other
        vertices, ``quads`` (f, 4) with indices ``0 .. k-1`` for ``ring``'s points in order
        and ``k ..`` for ``points`` (as :func:`tube_fill`).
    why : str
        What was split, or why nothing was.

    Examples
    --------
    A flat unit square with a finger rising from its middle (no tube from the square's rim:
    its first rings would be 80 points round): the finger is cut off where it is thin.

    >>> import numpy as np, mr
    >>> from mr.remesh.tubes import split_tubes
    >>> m = mr.shapes.grid(40, 40).triangulate()
    >>> X = m.vertices.copy()
    >>> r = np.linalg.norm(X[:, :2] - 0.5, axis=1)
    >>> X[:, 2] = 0.6 * np.clip(1 - (r / 0.15) ** 2, 0, 1) ** 0.5
    >>> rim = np.array(mr.remesh.instant.boundary_loops(m)[0])
    >>> V, rest, tubes, why = split_tubes(X, m.faces, rim, 0.05)
    >>> [len(ring) for ring, points, quads in tubes], why.startswith("1 tube(s) cut off")
    ([14], True)
    """
    X, T, rim = _triangles(X, T, rim, "split_tubes")
    h = check_real(h, "split_tubes: the edge length h", low=0.0, low_open=True)
    small_loop = check_real(small_loop, "split_tubes: small_loop", low=0.0)
    step = check_real(step, "split_tubes: step", low=0.0, low_open=True, why="the spacing of the levels tried, in h")
    if not np.isfinite(X).all() or len(T) == 0:
        return None, None, [], "no finite triangles"
    f = distance_from_rim(X, T, rim)
    if not np.all(np.isfinite(f[np.unique(T)])):
        return None, None, [], "the patch is not connected to its rim"
    length = float(f.max())
    over_folds = None
    disk = Mesh(X, T, validate=False)
    folded = folded_faces(disk)
    if folded.any():
        # a tube round a thin plate (an ear) folds where the plate's rim does: quads within
        # an edge length of a folded triangle may fold
        tree = cKDTree(X[T[folded]].mean(axis=1))
        over_folds = lambda P: tree.query(P)[0] <= h  # noqa: E731
    best = None
    # levels from one edge length (a band to pair next to the rim) to one before the tip
    total = 0.5 * np.linalg.norm(face_vector_areas(disk), axis=1)
    fmin = f[T].min(axis=1)
    # (a patch far longer than its quads is tried at MAX_SPLIT_LEVELS levels spread over it)
    step = max(step, (length / h - 2.0) / MAX_SPLIT_LEVELS)
    for t in np.arange(max(step, 1.0), length / h - 1.0 + 1e-9, step) * h:
        beat = 0.0 if best is None else best[1][3] * (1 + 1e-9)
        if total[fmin >= t].sum() <= beat:
            break  # (the area beyond the levels only shrinks: no later level can win)
        got = _split_at(X, T, rim, f, float(t), h, small_loop, beat, over_folds, total)
        if got is not None and got[3] > beat:
            best = (t, got)
    if best is None:
        return None, None, [], "no level loop cuts off a tube with a tip"
    t, (V, rest, tubes, area) = best
    return V, rest, [tb[:3] for tb in tubes], (f"{len(tubes)} tube(s) cut off {t / h:.1f} edge lengths from the rim "
                                              f"({sum(len(tb[2]) for tb in tubes)} quads)")
