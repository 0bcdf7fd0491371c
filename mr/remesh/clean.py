"""Cleaning of user input: reading, duplicates, non-manifold repairs, consistent orientation."""

from __future__ import annotations

import os

import numpy as np

from .._core.matching import match_face_pairs
from .._core.rows import row_items
from .._core.sparse import segment_positions
from .._core.validation import check_flag, check_mesh
from ..errors import MeshError, MeshFileError, ParameterError, TopologyError
from ..geometry import face_vector_areas
from ..mesh import Mesh, faces_repeating_a_vertex

__all__ = ["clean_scan", "orient_coherently", "weld_coincident"]


def _read_scan(path) -> Mesh:
    path = os.fspath(path)
    if not os.path.exists(path):
        raise FileNotFoundError(f"scan file {path!r} does not exist")
    try:
        from ..io import read_mesh  # the project's reader (polygons kept), when available
    except ImportError:  # pragma: no cover - io.py is optional for this module
        read_mesh = None
    if read_mesh is not None:
        return read_mesh(path)
    import pyvista as pv

    try:
        data = pv.read(path)
    except Exception as exc:  # VTK raises a variety of errors on unreadable files
        raise MeshFileError(f"could not read scan {path!r}: {exc}") from None
    return Mesh.from_pyvista(data)


def _as_scan(scan) -> Mesh:
    if isinstance(scan, Mesh):
        mesh = scan
    elif isinstance(scan, (str, os.PathLike)):
        mesh = _read_scan(scan)
    else:
        raise ParameterError(
            f"scan must be an mr.Mesh or a path to a mesh file, got {type(scan).__name__}"
        )
    if mesh.n_faces == 0:
        raise MeshError(f"the scan has no faces ({mesh.n_vertices} vertices); nothing to remesh")
    bad = ~np.isfinite(mesh.vertices).all(axis=1)
    if bad.any():  # (a mesh made with validate=False)
        v = int(np.flatnonzero(bad)[0])
        raise MeshError(f"the scan's vertex {v} has a non-finite coordinate {mesh.vertices[v].tolist()}")
    return mesh


def weld_coincident(mesh: Mesh):
    """Boundary vertices at exactly the same position merged into one: the split vertices an
    exporter writes along normal or texture seams (a quad soup: every face with its own
    corners) joined back into one surface.

    Only boundary vertices can be such copies (a vertex inside a surface merged with another
    would make it non-manifold), so a closed mesh costs one look at its boundary. The merge
    is kept only if every face keeps distinct corners and the result is manifold; else, or
    if no two coincide, the mesh comes back as it is. Merged vertices keep the first one's
    id and the rest are renumbered in order; edge and vertex sharpness follow them.

    Returns
    -------
    mesh : Mesh
    merged : int
        Vertices merged away (0: ``mesh`` itself).

    Examples
    --------
    >>> import mr
    >>> c = mr.shapes.cube()
    >>> soup = mr.Mesh(c.vertices[c.faces].reshape(-1, 3), np.arange(24).reshape(6, 4))  # faces apart
    >>> welded, merged = weld_coincident(soup)
    >>> welded.n_vertices, merged, welded.is_closed
    (8, 16, True)
    """
    n = mesh.n_vertices
    b = np.unique(mesh.edges[mesh.boundary_edges]) if mesh.boundary_edges.size else np.zeros(0, np.int64)
    if b.size < 2:
        return mesh, 0
    _, first, inv = np.unique(mesh.vertices[b], axis=0, return_index=True, return_inverse=True)
    if first.size == b.size:
        return mesh, 0
    rep = np.arange(n)
    rep[b] = b[first][inv.reshape(-1)]  # (b ascending: each position's smallest id)
    keep = rep == np.arange(n)
    remap = (np.cumsum(keep) - 1)[rep]
    es = vs = None
    if mesh.has_creases:
        sharp = np.flatnonzero(mesh.edge_sharpness > 0)
        if sharp.size:
            pairs = remap[mesh.edges[sharp]]
            key, at = np.unique(np.sort(pairs, axis=1), axis=0, return_inverse=True)
            value = np.zeros(len(key))
            np.maximum.at(value, at.reshape(-1), mesh.edge_sharpness[sharp])
            es = (key, value)
        vsh = np.zeros(int(keep.sum()))
        np.maximum.at(vsh, remap, mesh.vertex_sharpness)
        vs = vsh if vsh.any() else None
    try:
        welded = Mesh.from_flat(mesh.vertices[keep], remap[mesh.face_indices], mesh.face_offsets,
                                edge_sharpness=es, vertex_sharpness=vs)
    except MeshError:  # (a face would repeat a vertex, or a crease fall between two faces' seams)
        return mesh, 0
    if not welded.is_manifold:
        return mesh, 0
    return welded, n - welded.n_vertices


# non-manifold repair rounds at most (each splits one more fan off every non-manifold vertex)
MAX_REPAIR_ROUNDS = 64


def _nonmanifold_counts(mesh: Mesh):
    ne = int(mesh.nonmanifold_edges.size)
    nv = 0 if ne else int(mesh.nonmanifold_vertices.size)
    return ne, nv


#: Largest sheet of faces removed as a fin (:func:`_remove_fins`): scanners and hand edits leave
#: fins of a few triangles; a larger sheet hanging off an edge (a panel glued on by one edge)
#: is left to pymeshlab's repair, which removes a face there.
MAX_FIN_FACES = 16


def _remove_fins(mesh: Mesh):
    """``mesh`` without the fins and flaps that hang off its non-manifold edges.

    At an edge with more than two faces, a face with a boundary edge of its own hangs off
    the surface (a fin: scanners and hand edits leave them; pymeshlab's
    ``meshing_repair_non_manifold_edges`` removes *some* face of the edge, often a surface
    face, which opens a closed scan). Such a face is a *flap* at that edge when its sheet
    (the faces joined to it across edges with exactly two faces) has fewer faces than the
    sheet of every face at the edge without a boundary edge. Where the faces that are not
    flaps are one or two (the edge becomes a rim or interior edge), the flaps' sheets of at
    most :data:`MAX_FIN_FACES` faces are removed whole (a fin of several triangles goes
    entirely, not leaving a triangle attached at a vertex), unless a sheet is itself surface
    (not a flap) at another non-manifold edge. Edges where nothing dangles (three sheets
    meeting), and larger sheets, are left to pymeshlab.

    Parameters
    ----------
    mesh : Mesh
        Triangle mesh, duplicates removed (``m`` faces, ``n`` vertices).

    Returns
    -------
    mesh : Mesh
        The mesh without the removed faces, unreferenced vertices dropped (the input itself
        if nothing is removed); vertex and face order otherwise kept.
    edges : int
        Non-manifold edges that became manifold.
    faces : int
        Faces removed.
    vertices : int
        Vertices removed.

    Examples
    --------
    >>> import mr
    >>> c = mr.shapes.cube().triangulate()
    >>> a, b = c.faces[0, :2]
    >>> fin = mr.Mesh(np.vstack([c.vertices, [[2.0, 2, 2]]]), np.vstack([c.faces, [[a, b, 8]]]))
    >>> out, edges, faces, vertices = _remove_fins(fin)
    >>> out.is_closed, out.n_faces, (edges, faces, vertices)
    (True, 12, (1, 1, 1))
    """
    import scipy.sparse as sp
    from scipy.sparse import csgraph

    count = mesh.edge_face_count
    nm = count > 2
    if not nm.any():
        return mesh, 0, 0, 0
    ce, cf = mesh.corner_edge, mesh.corner_face
    m, n_edges = mesh.n_faces, count.size
    has_rim = np.zeros(m, bool)
    has_rim[cf[count[ce] == 1]] = True
    # sheets: faces joined across edges with exactly two faces (non-manifold edges cut them)
    ec = mesh.edge_corners[count == 2]
    k, sheet = csgraph.connected_components(
        sp.coo_array((np.ones(len(ec)), (cf[ec[:, 0]], cf[ec[:, 1]])), shape=(m, m)), directed=False)
    size = np.bincount(sheet, minlength=k)
    at = np.flatnonzero(nm[ce])  # the corners (face incidences) of the non-manifold edges
    e, s = ce[at], sheet[cf[at]]
    dangles = has_rim[cf[at]]
    surface = np.full(n_edges, np.inf)  # the smallest surface sheet at each edge
    np.minimum.at(surface, e[~dangles], size[s[~dangles]])
    flap = dangles & (size[s] < surface[e])
    left = np.bincount(e[~flap], minlength=n_edges)
    fixed = (left >= 1) & (left <= 2)
    remove = np.zeros(k, bool)
    remove[s[flap & fixed[e] & (size[s] <= MAX_FIN_FACES)]] = True
    remove[s[~flap]] = False  # (a sheet that is surface at another non-manifold edge stays)
    if not remove.any():
        return mesh, 0, 0, 0
    keep = ~remove[sheet]
    F = mesh.faces[keep]
    used, inv = np.unique(F, return_inverse=True)
    out = Mesh(mesh.vertices[used], inv.reshape(F.shape), validate=False)
    return out, int(nm.sum() - out.nonmanifold_edges.size), int(m - keep.sum()), int(mesh.n_vertices - used.size)


def clean_scan(scan, *, repair: bool = True):
    """Clean a triangle scan for decimation and projection, with pymeshlab.

    Polygons are fanned into triangles; duplicate vertices (exactly coincident points, as
    OBJ/PLY scans carry along texture seams), duplicate faces, zero-area faces and
    unreferenced vertices are removed. With ``repair=True`` the fins and flaps hanging off
    non-manifold edges (faces there with a boundary edge, see :func:`_remove_fins`) are
    removed first; the remaining non-manifold edges are repaired by removing faces
    (``meshing_repair_non_manifold_edges``) and non-manifold vertices by
    splitting them (``meshing_repair_non_manifold_vertices``, which splits off one fan a round),
    repeated while the rounds make progress (a vertex joining k fans takes k − 1 rounds).

    Parameters
    ----------
    scan : Mesh or path
    repair : bool

    Returns
    -------
    mesh : Mesh
        Manifold triangle mesh.
    repairs : tuple of str
        What changed, for the record.

    Raises
    ------
    TopologyError
        The scan stays non-manifold (``repair=False``, or the repairs did not converge).

    Examples
    --------
    >>> import mr
    >>> from mr.remesh import clean_scan
    >>> c = mr.shapes.cube()
    >>> twice = mr.Mesh(c.vertices, np.vstack([c.faces, c.faces]))  # every face twice
    >>> mesh, repairs = clean_scan(twice)
    >>> mesh.n_faces, repairs
    (12, ('duplicate faces removed: 0 vertices, 12 faces',))
    """
    import pymeshlab

    repair = check_flag(repair, "repair")
    mesh = _as_scan(scan)
    if not (mesh.is_uniform and mesh.face_sizes[0] == 3):
        mesh = mesh.triangulate()
    # defects are named in the input's own vertices and faces (the cleaned copy renumbers
    # them): a non-manifold edge or vertex when it may not be repaired, a non-orientable part
    if not repair and np.unique(np.sort(mesh.faces, axis=1), axis=0).shape[0] == mesh.n_faces:
        # (with duplicate faces, which the cleaning removes, the check waits for the cleaned copy)
        mesh.require_manifold("semi_regular (repair=False)")
    repairs = []
    if mesh.is_manifold and not mesh.is_consistently_oriented:  # (else the cleaned copy is, below)
        mesh = _oriented(mesh, repairs)
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=np.asarray(mesh.vertices), face_matrix=mesh.faces.astype(np.int32)))

    def counts():
        m = ms.current_mesh()
        return m.vertex_number(), m.face_number()

    for filt, what in (
        ("meshing_remove_duplicate_vertices", "duplicate vertices merged"),
        ("meshing_remove_duplicate_faces", "duplicate faces removed"),
        ("meshing_remove_null_faces", "zero-area faces removed"),
        ("meshing_remove_unreferenced_vertices", "unreferenced vertices removed"),
    ):
        before = counts()
        getattr(ms, filt)()
        after = counts()
        if after != before:
            repairs.append(f"{what}: {before[0] - after[0]} vertices, {before[1] - after[1]} faces")
    m = ms.current_mesh()
    if m.face_number() == 0:
        raise MeshError("the scan has no faces left after removing duplicate and zero-area faces")
    out = Mesh(m.vertex_matrix(), m.face_matrix(), validate=False)
    if repair:
        # fins first: pymeshlab's edge repair removes some face of a non-manifold edge, often
        # a surface face next to the fin (a closed scan comes out open)
        out, ne, nf, nv = _remove_fins(out)
        if nf:
            repairs.append(f"non-manifold edges: {ne} repaired by removing the faces hanging off them: "
                           f"{nv} vertices, {nf} faces")
            ms.add_mesh(pymeshlab.Mesh(vertex_matrix=out.vertices, face_matrix=out.faces.astype(np.int32)))
    last, last_counts, edge_rounds, vertex_rounds = None, None, [], []
    for _ in range(MAX_REPAIR_ROUNDS):
        ne, nv = _nonmanifold_counts(out)
        if (ne == 0 and nv == 0) or (last is not None and (ne, nv) >= last and counts() == last_counts):
            break  # (clean, or a round that changed nothing)
        last, last_counts = (ne, nv), counts()
        if not repair:
            out.require_manifold("semi_regular (repair=False)")
        before = counts()
        if ne:
            ms.meshing_repair_non_manifold_edges(method="Remove Faces")
            edge_rounds.append(ne)
        ms.meshing_repair_non_manifold_vertices(vertdispratio=0)
        ms.meshing_remove_unreferenced_vertices()
        after = counts()
        if nv:
            vertex_rounds.append((nv, after[0] - before[0]))
        m = ms.current_mesh()
        out = Mesh(m.vertex_matrix(), m.face_matrix(), validate=False)
    rounds = lambda k: f" in {k} rounds" if k > 1 else ""  # noqa: E731
    if edge_rounds:
        repairs.append(f"non-manifold edges: {edge_rounds[0]} repaired by removing faces{rounds(len(edge_rounds))}")
    if vertex_rounds:
        repairs.append(f"non-manifold vertices: {vertex_rounds[0][0]} split "
                       f"({sum(d for _, d in vertex_rounds):+d} vertices{rounds(len(vertex_rounds))})")
    out.require_manifold("semi_regular (after pymeshlab's non-manifold repairs)")
    if out.n_faces == 0:
        raise MeshError("the scan has no faces left after the non-manifold repairs")
    if not out.is_consistently_oriented:
        out = _oriented(out, repairs)
    return out, tuple(repairs)


def _oriented(mesh: Mesh, repairs: list) -> Mesh:
    """``mesh`` coherently oriented (:func:`orient_coherently`, naming its faces if it cannot
    be), the repair noted in ``repairs``."""
    n_bad = int(mesh.orientation_conflicts.size)
    out, flipped = orient_coherently(mesh, what="the scan")
    repairs.append(f"orientation: {flipped} faces reversed ({n_bad} edges had two faces traversing them the same way)")
    return out


def orient_coherently(mesh: Mesh, *, what: str = "the mesh"):
    """Reverse faces so that every interior edge is traversed once in each direction.

    Per connected component (through interior edges) a breadth-first search from the
    component's first face decides which faces to reverse; the component keeps the
    orientation of the majority of its faces.

    Parameters
    ----------
    mesh : Mesh
        Manifold mesh (every edge on at most two faces).
    what : str
        Name of the input for the error message.

    Returns
    -------
    mesh : Mesh
        Same vertices; some faces reversed (the input itself if nothing needed reversing).
    flipped : int
        Number of faces reversed.

    Raises
    ------
    TopologyError
        A component is non-orientable (a Möbius strip, a Klein bottle): no choice of face
        orientations is consistent; the message names one of its faces.

    Examples
    --------
    >>> import mr
    >>> import numpy as np
    >>> from mr.remesh import orient_coherently
    >>> c = mr.shapes.cube()
    >>> flip = mr.Mesh(c.vertices, np.vstack([c.faces[:5], c.faces[5:, ::-1]]))
    >>> fixed, n = orient_coherently(flip)
    >>> fixed.is_consistently_oriented, n
    (True, 1)
    """
    import scipy.sparse as sp
    from scipy.sparse import csgraph

    if mesh.is_consistently_oriented:
        return mesh, 0
    ec = mesh.edge_corners
    two = np.flatnonzero(ec[:, 1] >= 0)
    h1, h2 = ec[two, 0], ec[two, 1]
    a = mesh.face_indices
    f1, f2 = mesh.corner_face[h1], mesh.corner_face[h2]
    same = (a[h1] == a[h2]).astype(np.int8)  # 1: the faces disagree across this edge
    m = mesh.n_faces
    # signed dual graph: parity of a path = number of disagreeing edges along it (mod 2). One
    # link per pair of faces: two faces around a valence-2 vertex share two edges, and the
    # sparse constructor would add their weights (whether the two edges agree is checked below,
    # with every other edge)
    key = np.minimum(f1, f2).astype(np.int64) * m + np.maximum(f1, f2)
    one = np.unique(key, return_index=True)[1]
    g = sp.csr_array((np.concatenate([same[one], same[one]]) + 1,
                      (np.concatenate([f1[one], f2[one]]), np.concatenate([f2[one], f1[one]]))), shape=(m, m))
    k, comp = csgraph.connected_components(g, directed=False)
    # parity of every face = parity of its breadth-first tree path to its component's root,
    # summed by pointer jumping (log depth numpy steps instead of a loop over faces)
    # one search from a super-source joined to every component's root (a search per component
    # converted the whole graph each time: 30,000 components took 262 s)
    roots = np.unique(comp, return_index=True)[1]
    gc = g.tocoo()
    links = sp.csr_array((np.concatenate([gc.data, np.ones(roots.size, gc.data.dtype)]),
                          (np.concatenate([gc.row, np.full(roots.size, m)]), np.concatenate([gc.col, roots]))),
                         shape=(m + 1, m + 1))
    _, p = csgraph.breadth_first_order(links, m, directed=True, return_predecessors=True)
    pred = p[:m].astype(np.int64)
    pred[pred == m] = -1  # (the roots)
    child = np.flatnonzero(pred >= 0)
    flip = np.zeros(m, np.int8)
    flip[child] = (np.asarray(g[pred[child], child]).ravel() - 1).astype(np.int8)
    anc = np.where(pred >= 0, pred, np.arange(m))
    while True:
        up = anc[anc]
        if np.array_equal(up, anc):
            break
        flip ^= np.where(anc != np.arange(m), flip[anc], 0).astype(np.int8)
        anc = up
    ok = (flip[f1] ^ flip[f2]) == same
    if not ok.all():
        bad = int(f1[np.flatnonzero(~ok)[0]])
        raise TopologyError(
            f"{what} is non-orientable: the component of face {bad} has no consistent choice of "
            "face orientations (a Möbius strip or Klein bottle); cut it open along a seam "
            "before remeshing")
    # each component keeps the orientation of the majority of its faces
    count = np.bincount(comp, weights=flip, minlength=k)
    size = np.bincount(comp, minlength=k)
    flip = np.where(count[comp] * 2 > size[comp], 1 - flip, flip).astype(bool)
    offsets = mesh.face_offsets
    f = mesh.corner_face
    rev = offsets[f] + offsets[f + 1] - 1 - np.arange(a.size)  # the corner's mirror in its face
    idx = np.where(flip[f], a[rev], a)
    out = Mesh.from_flat(mesh.vertices, idx, offsets)
    if mesh.has_creases:  # (the same edges and vertices: their sharpness goes along)
        sharp = mesh.sharp_edges
        out = out.with_sharpness(edge_sharpness=(mesh.edges[sharp], mesh.edge_sharpness[sharp]),
                                 vertex_sharpness=np.array(mesh.vertex_sharpness))
    return out, int(flip.sum())




def rim_edges(mesh: Mesh):
    """Every boundary edge ``u → v`` in the direction of its face, the loop (connected part of
    the rim) it belongs to, and the number of loops; one home for the boundary's loops.

    Returns
    -------
    u, v : (r,) int64
        The rim edges' vertices.
    loop : (r,) int64
        Each rim edge's loop, 0 … k − 1 (a pinched rim, through a vertex that starts two rim
        edges, is one loop).
    k : int

    Examples
    --------
    >>> import mr
    >>> u, v, loop, k = rim_edges(mr.shapes.grid(3, 2))
    >>> len(u), k
    (10, 1)
    """
    import scipy.sparse as sp
    from scipy.sparse import csgraph

    ec = mesh.edge_corners
    c = ec[np.flatnonzero(ec[:, 1] < 0), 0]
    a = mesh.face_indices
    u, v = a[c], a[mesh.next_corner[c]]
    if u.size == 0:
        return u, v, np.zeros(0, np.int64), 0
    ends, inv = np.unique(np.concatenate([u, v]), return_inverse=True)
    iu, iv = inv[: u.size], inv[u.size:]
    k, label = csgraph.connected_components(
        sp.coo_array((np.ones(u.size), (iu, iv)), shape=(ends.size, ends.size)), directed=False)
    return u, v, label[iu].astype(np.int64), int(k)


def fill_small_holes(mesh: Mesh, max_perimeter: float):
    """Close the holes of a manifold mesh whose rims are shorter than ``max_perimeter``: each
    by a fan of triangles from a new vertex at the rim's centroid, oriented with the faces.

    A base mesh cannot keep a hole whose rim is shorter than about one of its faces' edges (a
    real scan's small gaps, a few missing triangles): :func:`mr.semi_regular` closes such
    holes before remeshing, instead of a base whose decimation tears at them. Rims through a
    vertex that starts two rim edges (a pinched hole) are left open, and so is the rim of a
    part not much larger than a disc of that rim (area below perimeter² / π: a speck's outline
    is no hole).

    Parameters
    ----------
    mesh : Mesh
        Manifold mesh.
    max_perimeter : float
        Rims of at most this length are closed.

    Returns
    -------
    mesh : Mesh
        The mesh with the new vertices after its own and the fans' triangles after its faces
        (the input itself if no hole is closed).
    closed : int
        Number of holes closed.

    Examples
    --------
    >>> import mr
    >>> g = mr.shapes.grid(3, 3)  # the unit square in 3 × 3 quads
    >>> holed = mr.Mesh(g.vertices, np.delete(g.faces, 4, axis=0))  # the middle quad removed: a rim of 4/3
    >>> filled, n = fill_small_holes(holed, 2.0)
    >>> n, filled.n_faces, len(filled.boundary_edges)   # 4 triangles close it; the outer rim (4) stays
    (1, 12, 12)
    """
    u, v, loop, k = rim_edges(mesh)
    if k == 0:
        return mesh, 0
    a = mesh.face_indices
    X = mesh.vertices
    perimeter = np.bincount(loop, weights=np.linalg.norm(X[v] - X[u], axis=1), minlength=k)
    ids, starts = np.unique(u, return_counts=True)  # rim edges starting at each rim vertex
    pinched = np.zeros(k, bool)
    pinched[loop[np.isin(u, ids[starts > 1])]] = True
    small = (perimeter <= max_perimeter) & ~pinched
    if not small.any():
        return mesh, 0
    # the area of the part each rim bounds (the mesh component of its vertices)
    part = mesh.components
    areas = np.linalg.norm(face_vector_areas(mesh, X), axis=1)
    part_area = np.bincount(part[a[mesh.face_offsets[:-1]]], weights=areas, minlength=part.max() + 1)
    first_of_loop = np.zeros(k, np.int64)
    first_of_loop[loop] = u
    small &= part_area[part[first_of_loop]] > perimeter**2 / np.pi
    if not small.any():
        return mesh, 0
    new = np.full(k, -1, np.int64)
    new[small] = mesh.n_vertices + np.arange(int(small.sum()))
    size = np.bincount(loop, minlength=k)
    centre = np.stack([np.bincount(loop, weights=X[u, j], minlength=k) for j in range(3)], axis=1)
    centre = centre[small] / size[small, None]
    fan = np.flatnonzero(small[loop])
    tris = np.stack([v[fan], u[fan], new[loop[fan]]], axis=1)  # (traverses its rim edge v -> u)
    idx = np.concatenate([a, tris.reshape(-1)])
    offsets = np.concatenate([mesh.face_offsets, mesh.face_offsets[-1] + 3 * np.arange(1, len(tris) + 1)])
    return Mesh.from_flat(np.vstack([X, centre]), idx, offsets), int(small.sum())


def dissolve_two_valent(mesh: Mesh, *, cascade: bool = False):
    """Remove the darts of a polygon mesh: merge the two faces round each interior vertex that
    has only two.

    Two quads that share two consecutive edges, ``(v, a, x, b)`` and ``(v, b, y, a)``, become
    the quad ``(a, x, b, y)`` (a quad and a triangle: a triangle; an n-gon and an m-gon: an
    ``(n + m − 4)``-gon). Such a vertex is a dart of the quad layout: its two faces lie
    folded onto each other at it, and after Catmull–Clark the fine faces round it fold (on
    pymeshlab's cow at 20 000 fine quads, dissolving its 6 darts took the folded fine faces
    from 66 to 32). A merge that would repeat a vertex in a face (two triangles, a pillow of
    two quads) or make a face on the same vertices as another one (a closed mesh of three
    faces) is not made.

    The two neighbours ``a`` and ``b`` lose an edge each, and one can be left with two faces.
    By default such a vertex stays: on the cow both were tips of thin parts (1.1 base edges
    off the plane of their merged face), and dissolving them too left part of the scan 1.9
    base edges from the base (and its fine mesh's max distance went 0.29 → 0.40 % of the
    diagonal, for 0.111 → 0.094 % folded fine faces).

    Parameters
    ----------
    mesh : Mesh
        Manifold, consistently oriented polygon mesh.
    cascade : bool, default False
        Dissolve the vertices a merge leaves with two faces as well.

    Returns
    -------
    mesh : Mesh
        The mesh without those vertices, the others in their order, the sharpness of every
        edge and vertex that stays kept (``mesh`` itself if nothing was merged).
    dissolved : int
        How many vertices were removed.

    Raises
    ------
    MeshError
        ``mesh`` is not manifold or not consistently oriented (the merge follows the faces'
        order round each vertex).

    Examples
    --------
    A square cut into two quads by a vertex ``v`` inside it (``v`` has two faces):

    >>> import numpy as np, mr
    >>> from mr.remesh.clean import dissolve_two_valent
    >>> X = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, 0.5, 0]])
    >>> out, k = dissolve_two_valent(mr.Mesh(X, [[4, 0, 1, 2], [4, 2, 3, 0]]))
    >>> k, out.face_list()
    (1, [[0, 1, 2, 3]])
    """
    check_mesh(mesh)
    check_flag(cascade, "cascade")
    mesh.require_manifold("dissolve_two_valent")
    mesh.require_consistent_orientation("dissolve_two_valent")
    eligible = None  # the input's darts (by their ids in the current mesh) unless cascading
    dissolved = 0
    while True:  # a round per layer of darts; every round removes one vertex at least
        # (an interior manifold vertex with two faces has two edges)
        darts = (mesh.vertex_face_count == 2) & ~mesh.is_boundary_vertex
        if eligible is None:
            eligible = darts.copy()
        if not cascade:
            darts &= eligible
        merges = _dart_merges(mesh, darts)
        if merges is None:
            break
        faces, merged, sizes, removed = merges
        keep_face = np.ones(mesh.n_faces, bool)
        keep_face[faces.ravel()] = False
        kept = np.flatnonzero(keep_face)
        keep_vertex = np.ones(mesh.n_vertices, bool)
        keep_vertex[removed] = False
        new_id = np.cumsum(keep_vertex) - 1
        idx = new_id[np.concatenate([mesh.face_indices[segment_positions(mesh.face_offsets, kept)], merged])]
        offsets = np.concatenate([[0], np.cumsum(np.concatenate([mesh.face_sizes[kept], sizes]))])
        sharp = mesh.sharp_edges if mesh.has_creases else None
        out = Mesh.from_flat(mesh.vertices[keep_vertex], idx, offsets, validate=False)
        if sharp is not None:  # every edge but the dissolved vertices' own stays, and its sharpness
            pairs = mesh.edges[sharp]
            stays = keep_vertex[pairs].all(axis=1)
            vs = np.flatnonzero(mesh.vertex_sharpness[keep_vertex] > 0)
            out = out.with_sharpness(edge_sharpness=(new_id[pairs[stays]], mesh.edge_sharpness[sharp][stays]),
                                     vertex_sharpness=(vs, mesh.vertex_sharpness[keep_vertex][vs]))
        mesh = out
        eligible = eligible[keep_vertex]
        dissolved += removed.size
    return mesh, dissolved


def _dart_merges(mesh: Mesh, darts):
    """One round of :func:`dissolve_two_valent`: ``(faces (k, 2), merged face indices, their
    sizes (k,), dissolved vertices (k,))`` for merges no two of which share a face, or None."""
    cand = np.flatnonzero(darts)
    if cand.size == 0:
        return None
    # the two corners at each dart, in face order (a manifold vertex with two faces has
    # exactly two corners)
    corners = np.flatnonzero(darts[mesh.face_indices])
    corners = corners[np.argsort(mesh.face_indices[corners], kind="stable")].reshape(-1, 2)
    faces = mesh.corner_face[corners]  # (k, 2)
    sizes = mesh.face_sizes[faces]
    local = mesh.corner_local[corners]
    offsets = mesh.face_offsets[faces]
    # the merged face: f1's corners after v up to the one before it (a .. b), then f2's
    # strictly between b and a
    L1, L2 = sizes[:, 0] - 1, sizes[:, 1] - 3
    new_sizes = L1 + L2
    new_off = np.concatenate([[0], np.cumsum(new_sizes)])
    merged = np.empty(int(new_off[-1]), np.int64)
    for part, (lengths, start) in enumerate(((L1, 1), (L2, 2))):  # (two parts)
        seg = np.repeat(np.arange(len(lengths)), lengths)
        j = np.arange(seg.size) - np.repeat(np.cumsum(lengths) - lengths, lengths)
        src = offsets[seg, part] + (local[seg, part] + start + j) % sizes[seg, part]
        merged[new_off[seg] + (0 if part == 0 else L1[seg]) + j] = mesh.face_indices[src]
    ok = (new_sizes >= 3) & (faces[:, 0] != faces[:, 1])
    ok[faces_repeating_a_vertex(merged, new_off, new_sizes)] = False
    ok &= ~_same_vertices_as_a_face(mesh, merged, new_off, new_sizes)
    # merges that share no face (:func:`match_face_pairs`). The ranks are hashed ids, so a
    # chain of darts numbered in order takes about log(k) rounds, not one per dart.
    hashed = np.arange(cand.size, dtype=np.uint64) * np.uint64(0x9E3779B97F4A7C15)  # (odd: a permutation)
    rank = np.empty(cand.size, np.int64)
    rank[np.argsort(hashed, kind="stable")] = np.arange(cand.size)[::-1]
    take, _ = match_face_pairs(faces[:, 0], faces[:, 1], rank, mesh.n_faces, ok)
    # two merges of a round may make faces on the same vertices (a face split by darts on
    # both sides): the first of them goes, the others wait for the next round's test
    take[np.flatnonzero(take)[_repeated_vertex_sets(merged, new_off, new_sizes, np.flatnonzero(take))]] = False
    if not take.any():
        return None
    seg = np.repeat(np.arange(cand.size), new_sizes)
    return faces[take], merged[take[seg]], new_sizes[take], cand[take]


def _vertex_set_keys(idx, offsets, rows, k: int) -> np.ndarray:
    """One opaque key per face ``rows`` of size ``k`` of a flat face table: its sorted vertices."""
    return row_items(np.sort(idx[offsets[rows][:, None] + np.arange(k)].astype(np.int64), axis=1))


def _same_vertices_as_a_face(mesh: Mesh, merged, offsets, sizes) -> np.ndarray:
    """(k,) bool: merged faces of at most 8 corners whose vertex set is that of a face of
    ``mesh`` (never one of the two they replace: those hold the dissolved vertex)."""
    out = np.zeros(sizes.size, bool)
    for k in np.unique(sizes[(sizes >= 3) & (sizes <= 8)]):  # (a few sizes)
        sel = np.flatnonzero(sizes == k)
        theirs = _vertex_set_keys(mesh.face_indices, mesh.face_offsets, np.flatnonzero(mesh.face_sizes == k), k)
        out[sel[np.isin(_vertex_set_keys(merged, offsets, sel, k), theirs)]] = True
    return out


def _repeated_vertex_sets(merged, offsets, sizes, rows) -> np.ndarray:
    """(len(rows),) bool: merged faces ``rows`` (of at most 8 corners) on the vertex set of
    an earlier one of them."""
    out = np.zeros(rows.size, bool)
    for k in np.unique(sizes[rows][(sizes[rows] >= 3) & (sizes[rows] <= 8)]):  # (a few sizes)
        sel = np.flatnonzero(sizes[rows] == k)
        _, first = np.unique(_vertex_set_keys(merged, offsets, rows[sel], k), return_index=True)
        later = np.ones(sel.size, bool)
        later[first] = False
        out[sel[later]] = True
    return out
