"""Vertex colourings of a mesh's edge graph (Sadeghi & Samavati 2013, §5.1, Figures 10–11).

The local fairing of Eq. 17 moves the vertices of one colour class while all others are held,
so that Eq. 18 can undo it exactly. Any proper vertex colouring (no edge inside a class) works;
fewer classes means fewer sequential steps.

* ``"bipartite"``: the red/green split of the paper. Every mesh after one Catmull–Clark step is
  all-quad with no odd cycle, hence 2-colourable; the colouring is the parity of the BFS depth
  in each connected component. An odd cycle is reported as a :class:`~mr.TopologyError` naming
  an edge whose two ends got the same parity (that edge closes an odd cycle of the BFS tree).
* ``"greedy"``: a Jones–Plassmann colouring for any mesh (triangle meshes, quad meshes with odd
  cycles). Each round every uncoloured vertex that beats all its uncoloured neighbours in a
  (degree-first, then random) priority takes the smallest colour none of its coloured
  neighbours has. The vertices of one round form an independent set, so one round is a handful
  of vectorized array operations over the remaining edges; the loop is over rounds only. It uses
  at most ``max valence + 1`` colours; the real triangle scans (bone, bunny, airplane, cow) get 5
  (see ``tests/test_coloring.py``).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph

from ._core.sparse import group_rows, segment_positions, symmetric_from_edges
from ._core.validation import as_points, check_int
from .errors import ParameterError, TopologyError
from .mesh import Mesh

__all__ = ["vertex_coloring", "check_coloring", "color_classes", "greedy_coloring"]


def _edges_of(graph) -> tuple[np.ndarray, int]:
    """(E, 2) unique undirected edges i < j and n, from a Mesh or an (n, n) sparse adjacency."""
    if isinstance(graph, Mesh):
        return graph.edges, graph.n_vertices
    if sp.issparse(graph):
        a = sp.coo_array(graph)
        if a.shape[0] != a.shape[1]:
            raise ParameterError(f"adjacency must be square, got shape {a.shape}")
        keep = a.row != a.col
        lo = np.minimum(a.row[keep], a.col[keep]).astype(np.int64)
        hi = np.maximum(a.row[keep], a.col[keep]).astype(np.int64)
        n = a.shape[0]
        key = np.unique(lo * max(n, 1) + hi)
        return np.stack([key // max(n, 1), key % max(n, 1)], axis=1), n
    raise ParameterError(f"expected a mr.Mesh or a sparse adjacency matrix, got {type(graph).__name__}")


def _bfs_depth(edges: np.ndarray, n: int):
    """BFS depth of every vertex from one root per connected component, and the BFS tree.

    One ``breadth_first_order`` from a virtual super-source joined to one root per component
    gives the BFS tree of every component at once; the depths then follow from the
    predecessor array by pointer doubling (log2(depth) vectorized rounds, no walk per vertex).

    Returns
    -------
    depth : (n,) int64
        Depth below the component's root (roots and isolated vertices: 0).
    pred : (n,) int64
        BFS predecessor (-1 for roots).
    """
    if n == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    adj = symmetric_from_edges(edges, n, dtype=np.int8)
    _, comp = csgraph.connected_components(adj, directed=False)
    roots = np.unique(comp, return_index=True)[1]
    s = n  # the super-source
    rows = np.concatenate([edges[:, 0], edges[:, 1], np.full(roots.size, s)])
    cols = np.concatenate([edges[:, 1], edges[:, 0], roots])
    g = sp.csr_array((np.ones(rows.size, np.int8), (rows, cols)), shape=(n + 1, n + 1))
    _, pred = csgraph.breadth_first_order(g, s, directed=True, return_predecessors=True)
    pred = pred[:n].astype(np.int64)
    pred[pred == s] = -1
    # Pointer doubling: after round r, anc[v] is the 2^r-th ancestor of v (or its root) and
    # depth[v] the number of tree edges from v to anc[v]; a vertex is done once anc[v] is a root.
    anc = np.where(pred < 0, np.arange(n), pred)
    depth = (pred >= 0).astype(np.int64)
    while True:
        done = anc[anc] == anc  # anc[v] is a root
        if np.all(done):
            break
        depth = depth + np.where(done, 0, depth[anc])
        anc = anc[anc]
    return depth, pred


def _tree_path_to_root(v: int, pred: np.ndarray, limit: int) -> list[int]:
    """Vertices from ``v`` up the BFS tree (for error messages only; at most ``limit`` steps)."""
    path = [int(v)]
    while pred[path[-1]] >= 0 and len(path) < limit:
        path.append(int(pred[path[-1]]))
    return path


def _odd_cycle(i: int, j: int, pred: np.ndarray, limit: int = 100000) -> list[int]:
    """An odd cycle through edge (i, j): tree paths from i and j to their lowest common ancestor."""
    pi = _tree_path_to_root(i, pred, limit)
    pj = _tree_path_to_root(j, pred, limit)
    on_pi = {v: k for k, v in enumerate(pi)}
    for k, v in enumerate(pj):
        if v in on_pi:
            return pi[: on_pi[v] + 1] + pj[:k][::-1]
    return pi + pj[::-1]


def bipartite_coloring(graph) -> np.ndarray:
    """The 2-colouring (red = 0, green = 1) of a bipartite mesh graph, per component.

    Parameters
    ----------
    graph : Mesh or (n, n) sparse adjacency

    Returns
    -------
    labels : (n,) int64
        0 or 1; the root (lowest-numbered vertex) of each component is 0. Isolated vertices: 0.

    Raises
    ------
    TopologyError
        If the graph has an odd cycle; the message names an edge on one and the cycle's length.
    """
    edges, n = _edges_of(graph)
    depth, pred = _bfs_depth(edges, n)
    labels = depth & 1
    if edges.size:
        bad = np.flatnonzero(labels[edges[:, 0]] == labels[edges[:, 1]])
        if bad.size:
            i, j = (int(x) for x in edges[bad[0]])
            cyc = _odd_cycle(i, j, pred)
            shown = cyc if len(cyc) <= 12 else cyc[:6] + ["..."] + cyc[-5:]
            raise TopologyError(
                f"the mesh graph is not bipartite (no red/green split): edge ({i}, {j}) closes an "
                f"odd cycle of length {len(cyc)} through vertices {shown}; {bad.size} edges join "
                f"vertices of equal BFS parity. Use method='greedy' (more colour classes), or "
                f"apply one Catmull-Clark step first (its result is always 2-colourable)"
            )
    return labels.astype(np.int64)


def _smallest_missing(owner: np.ndarray, colour: np.ndarray, n_owners: int) -> np.ndarray:
    """For each owner 0..n_owners-1, the smallest non-negative integer not among its colours."""
    out = np.zeros(n_owners, np.int64)
    if owner.size == 0:
        return out
    key = np.unique(owner.astype(np.int64) * (colour.max() + 2) + colour)
    o = key // (colour.max() + 2)
    c = key % (colour.max() + 2)
    starts = np.flatnonzero(np.r_[True, o[1:] != o[:-1]])
    group_len = np.diff(np.r_[starts, o.size])
    rank = np.arange(o.size) - np.repeat(starts, group_len)
    # Sorted distinct colours of one owner equal 0, 1, 2, ... up to the first gap.
    gap = c != rank
    first_gap = np.full(o.size, np.iinfo(np.int64).max)
    first_gap[gap] = rank[gap]
    mex = np.minimum.reduceat(first_gap, starts)
    mex = np.where(mex == np.iinfo(np.int64).max, group_len, mex)
    out[o[starts]] = mex
    return out


def _regreedy(edges: np.ndarray, n: int, labels: np.ndarray, order) -> np.ndarray:
    """One pass of Culberson's iterated greedy: recolour class by class in ``order``.

    Every vertex of the next class takes the smallest colour not used by its already recoloured
    neighbours. A class is an independent set, so it is recoloured in one vectorized step; and
    since each old class is visited as a block, the pass never needs more colours than before
    (Culberson 1992), often fewer.
    """
    a = np.concatenate([edges[:, 0], edges[:, 1]])
    b = np.concatenate([edges[:, 1], edges[:, 0]])
    new = np.full(n, -1, np.int64)
    local = np.full(n, -1, np.int64)
    classes = color_classes(labels)
    for k in order:
        idx = classes[k]
        local[idx] = np.arange(idx.size)
        sel = (local[a] >= 0) & (new[b] >= 0)
        new[idx] = _smallest_missing(local[a[sel]], new[b[sel]], idx.size)
        local[idx] = -1
    return new


def greedy_coloring(graph, *, priority=None, seed: int = 0, max_rounds: int = 12) -> np.ndarray:
    """Jones–Plassmann parallel greedy colouring of a graph (vectorized, loop over rounds),
    improved by a few rounds of iterated greedy (§5.1, Figure 10).

    Parameters
    ----------
    graph : Mesh or (n, n) sparse adjacency
    priority : (n,) float, optional
        Vertices with larger priority are coloured first (ties broken by a random number).
        Default: the valence (largest-degree-first, which needs fewer colours than random
        order on meshes), ties broken randomly.
    seed : int
        Seed of the random tie-break (the result is deterministic for a given seed).
    max_rounds : int
        Rounds of iterated greedy after Jones–Plassmann (class orders cycle through reversed,
        largest class first and random). Each round costs O(K E) and never adds a colour; on
        real triangle scans they take Jones–Plassmann's 6–7 classes down to 5.

    Returns
    -------
    labels : (n,) int64
        Colours 0..K-1 with K <= max valence + 1; no edge joins two vertices of one colour.
        Classes are numbered by decreasing size after the refinement rounds.

    Examples
    --------
    >>> import mr
    >>> labels = greedy_coloring(mr.shapes.tetrahedron())
    >>> sorted(labels.tolist())  # K_4 needs four colours
    [0, 1, 2, 3]
    """
    edges, n = _edges_of(graph)
    seed = _check_seed(seed)
    max_rounds = check_int(max_rounds, "max_rounds", 0)
    rng = np.random.default_rng(seed)
    deg = np.bincount(edges.reshape(-1), minlength=n) if edges.size else np.zeros(n, np.int64)
    if priority is None:
        priority = deg.astype(np.float64)
    else:
        p, flat = as_points(priority, n, "priority", error=ParameterError)
        if not flat:
            raise ParameterError(f"priority must have shape ({n},), got {np.shape(priority)}")
        priority = p[:, 0]
    # A strict total order: rank by (priority, random tie-break).
    order = np.lexsort((rng.random(n), priority))
    rank = np.empty(n, np.int64)
    rank[order] = np.arange(n)
    labels = _jones_plassmann(edges, n, rank)
    for p in range(max_rounds):
        k = int(labels.max()) + 1 if n else 0
        sizes = np.bincount(labels, minlength=k)
        order = (np.arange(k)[::-1], np.argsort(-sizes, kind="stable"), rng.permutation(k))[p % 3]
        labels = _regreedy(edges, n, labels, order)
    if n:
        # Largest class first: the first fairing step then moves the most vertices.
        sizes = np.bincount(labels)
        relabel = np.empty(sizes.size, np.int64)
        relabel[np.argsort(-sizes, kind="stable")] = np.arange(sizes.size)
        labels = relabel[labels]
    return labels


def _jones_plassmann(edges: np.ndarray, n: int, rank: np.ndarray) -> np.ndarray:
    """(n,) colours of Jones–Plassmann with the strict order ``rank``: each round, every
    uncoloured vertex whose uncoloured neighbours all rank below it takes the smallest colour
    its coloured neighbours (exactly those ranked above it) do not have.

    A round's winners are the vertices whose higher-ranked neighbours are all coloured, so a
    count of those left per vertex gives the next round's winners from this round's: every
    round works on its winners' edges only. (Testing every remaining edge each round cost
    O(rounds x E), and a smooth priority, such as a coarseness, takes a round per step of its
    gradient: 118 s for AdaptiveFairing of a smooth 1M-vertex field.)
    """
    labels = np.full(n, -1, np.int64)
    if n == 0:
        return labels
    a, b = edges[:, 0], edges[:, 1]
    down = rank[a] > rank[b]
    hi, lo = np.where(down, a, b), np.where(down, b, a)  # each edge from its higher-ranked end
    above = group_rows(lo, n)   # row v: the edges to v's higher-ranked neighbours
    below = group_rows(hi, n)   # row v: the edges to its lower-ranked ones
    n_above = np.diff(above.indptr)
    waiting = n_above.copy()
    win = np.flatnonzero(waiting == 0)
    slot = np.empty(n, np.int64)  # (to drop repeats without sorting: the last of each survives)
    while win.size:
        pos = segment_positions(above.indptr, win)
        owners = np.repeat(np.arange(win.size), n_above[win])
        labels[win] = _smallest_missing(owners, labels[hi[above.indices[pos]]], win.size)
        nb = lo[below.indices[segment_positions(below.indptr, win)]]
        np.subtract.at(waiting, nb, 1)
        win = nb[waiting[nb] == 0]
        slot[win] = np.arange(win.size)
        win = win[slot[win] == np.arange(win.size)]
    return labels


def _check_seed(seed) -> int:
    return check_int(seed, "seed", 0)


def vertex_coloring(mesh, method: str = "bipartite", *, seed: int = 0) -> np.ndarray:
    """A proper vertex colouring of the mesh's edge graph (§5.1, Figure 10).

    Parameters
    ----------
    mesh : Mesh (or an (n, n) sparse adjacency)
    method : {"bipartite", "greedy", "auto"}
        ``"bipartite"``: the paper's red/green 2-colouring (BFS parity per component); raises
        :class:`~mr.TopologyError` naming an edge on an odd cycle if there is none.
        ``"greedy"``: Jones–Plassmann colouring of any graph with few classes
        (≤ max valence + 1). ``"auto"``: bipartite if possible, else greedy.
    seed : int
        Random tie-break of the greedy colouring.

    Returns
    -------
    labels : (n,) int64
        Colour of each vertex, 0..K-1; no edge joins two vertices with the same colour.
        Isolated vertices get colour 0.

    Examples
    --------
    >>> import mr
    >>> vertex_coloring(mr.shapes.cube()).tolist()  # red/green: no edge joins equal colours
    [0, 1, 1, 0, 1, 0, 0, 1]
    >>> sorted(vertex_coloring(mr.shapes.tetrahedron(), "greedy").tolist())
    [0, 1, 2, 3]
    """
    seed = _check_seed(seed)
    if method == "bipartite":
        return bipartite_coloring(mesh)
    if method == "greedy":
        return greedy_coloring(mesh, seed=seed)
    if method == "auto":
        try:
            return bipartite_coloring(mesh)
        except TopologyError:
            return greedy_coloring(mesh, seed=seed)
    raise ParameterError(f"method must be 'bipartite', 'greedy' or 'auto', got {method!r}")


def check_coloring(mesh, labels) -> np.ndarray:
    """Validate a user-given vertex colouring and return it as compact int64 labels 0..K-1.

    Parameters
    ----------
    mesh : Mesh (or an (n, n) sparse adjacency)
    labels : (n,) array_like of int
        Any integer labels (e.g. 0/1 for red/green), of any size: integer arrays, Python ints
        (also beyond 64 bits) or whole-number floats (also beyond the int64 range, compared as
        the floats they are); equal labels form one class. Classes are renumbered 0..K-1 in
        increasing order of the given labels, so the fairing order of classes is the order of
        the label values.

    Returns
    -------
    labels : (n,) int64, values 0..K-1

    Raises
    ------
    ParameterError
        Wrong shape, non-integer values, or an edge whose two ends share a label (named).

    Examples
    --------
    >>> import mr
    >>> check_coloring(mr.shapes.cube(), [0, 5, 5, 0, 5, 0, 0, 5]).tolist()
    [0, 1, 1, 0, 1, 0, 0, 1]
    """
    edges, n = _edges_of(mesh)
    try:
        arr = np.asarray(labels)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"coloring could not be read as an array of labels: {exc}") from None
    if arr.dtype == object and arr.shape == (n,):
        try:  # e.g. a list of Python ints that numpy kept as objects
            conv = np.array(arr.tolist())
            if conv.dtype.kind in "iub":
                arr = conv
        except (TypeError, ValueError):
            pass
    if arr.shape != (n,):
        raise ParameterError(f"coloring must have one label per vertex, shape ({n},); got shape {arr.shape}")
    if arr.dtype == bool:
        arr = arr.astype(np.int64)
    if not np.issubdtype(arr.dtype, np.integer):
        # Whole-number floats and Python ints (those beyond 64 bits stay objects) are labelled as
        # they are: np.unique orders them exactly, where a cast to int64 would wrap the labels
        # beyond its range (1e20 becomes -2^63, with a warning) and merge distinct classes.
        floats = np.issubdtype(arr.dtype, np.floating)
        bad = None
        if floats and not (np.all(np.isfinite(arr)) and np.all(arr == np.round(arr))):
            bad = int(np.flatnonzero(~np.isfinite(arr) | (arr != np.round(arr)))[0])
        elif arr.dtype == object:  # the first element that is not an integer (Python's or numpy's)
            bad = next((i for i, x in enumerate(arr.tolist())
                        if isinstance(x, bool) or not isinstance(x, (int, np.integer))), None)
        elif not floats:
            bad = 0
        if bad is not None:
            raise ParameterError(
                # tolist(): a plain Python value (0.25, not np.float64(0.25)), also for objects
                f"coloring must hold integer labels; got dtype {arr.dtype} (vertex {bad}: {arr[bad:bad + 1].tolist()[0]!r})"
            )
    _, compact = np.unique(arr, return_inverse=True)
    compact = compact.reshape(-1).astype(np.int64)
    if edges.size:
        same = np.flatnonzero(compact[edges[:, 0]] == compact[edges[:, 1]])
        if same.size:
            i, j = (int(x) for x in edges[same[0]])
            raise ParameterError(
                f"invalid coloring: edge ({i}, {j}) joins two vertices of class {int(arr[i])} "
                f"({same.size} such edges); a class must be an independent set so that its "
                f"neighbours are held while it moves"
            )
    return compact


def color_classes(labels) -> list[np.ndarray]:
    """Vertex indices of each colour class, in label order.

    Parameters
    ----------
    labels : (n,) int64, values 0..K-1

    Returns
    -------
    list of K int64 arrays (sorted vertex indices)

    Examples
    --------
    >>> [c.tolist() for c in color_classes(np.array([0, 1, 1, 0, 1, 0, 0, 1]))]
    [[0, 3, 5, 6], [1, 2, 4, 7]]
    """
    labels = np.asarray(labels, np.int64)
    if labels.size == 0:
        return []
    order = np.argsort(labels, kind="stable")
    counts = np.bincount(labels)
    return [c for c in np.split(order, np.cumsum(counts)[:-1])]
