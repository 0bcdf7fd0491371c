"""Field-aligned quad remeshing with Instant Meshes (``pynanoinstantmeshes``), made robust.

Instant Meshes (Jakob, Tarini, Panozzo, Sorkine-Hornung, SIGGRAPH Asia 2015) optimizes a
4-RoSy orientation field and a 4-PoSy position field on the scan and extracts a pure-quad mesh
aligned with them: few irregular vertices (2–6 % of the interior vertices on pymeshlab's and
pyvista's sample meshes, against 41–59 % for paired decimated triangles). Its raw output is
not always a clean copy of the scan's topology: on pyvista's ant (15 closed components) it has
edges on 3 faces and spurious holes, on the cow it leaves small detached fragments, on open
scans it leaves holes of its own next to the real rims.

:func:`instant_base` therefore runs it **per connected component of the scan** and checks
every result against that component (:func:`check_against`): manifold, coherently oriented
(same side as the scan), one connected piece, the same Euler characteristic and the same number
of boundary loops. On the way it repairs what it can — faces on non-manifold edges removed,
degenerate faces dropped, detached fragments (< 10 % of the faces) dropped, holes that the scan
does not have filled with one polygon each. A component that still does not match is handed
back to the caller for the fallback (decimate and pair triangles), with the reason.
"""

from __future__ import annotations

import numpy as np

from ._project import closest_on_lines, closest_points
from ._quiet import quiet_fds
from .clean import orient_coherently
from ..errors import MeshError
from ..geometry import face_vector_areas
from ..mesh import Mesh

__all__ = ["available", "instant_quads", "instant_base", "boundary_loops", "check_against"]


def available() -> bool:
    """True if the Instant Meshes binding ``pynanoinstantmeshes`` can be imported.

    Examples
    --------
    >>> from mr.remesh import instant
    >>> isinstance(instant.available(), bool)
    True
    """
    try:
        import pynanoinstantmeshes  # noqa: F401
    except ImportError:
        return False
    return True


def instant_quads(mesh: Mesh, faces: int, *, crease_angle: float = 0.0, smooth_iterations: int = 2) -> Mesh:
    """Raw Instant Meshes output: a pure-quad mesh of about ``faces`` quads (not checked).

    Parameters
    ----------
    mesh : Mesh
        Triangle mesh.
    faces : int
        Wanted quads. Instant Meshes extracts a quad-dominant mesh of about ``faces / 4``
        faces and splits it once into pure quads, so the count is approximate (±5 %).
    crease_angle : float, default 0
        Dihedral angle (degrees) above which edges constrain the orientation field (0: none).
    smooth_iterations : int, default 2
        Instant Meshes' ``smooth_iter`` (tangential smoothing of the extracted mesh).

    Returns
    -------
    Mesh
        Instant Meshes' vertices and quads as returned (float32 → float64); may be
        non-manifold, have extra holes or pieces (see :func:`instant_base`).

    Examples
    --------
    >>> import mr
    >>> from mr.remesh import instant
    >>> q = instant.instant_quads(mr.datasets.load_scan("bunny", 4000), 400)
    >>> int(q.face_sizes.max()), 300 < q.n_faces < 500
    (4, True)
    """
    import pynanoinstantmeshes as pnim

    n = max(4, int(round(faces / 4)))
    with quiet_fds():
        V, F = pnim.remesh(np.ascontiguousarray(mesh.vertices, np.float32),
                           np.ascontiguousarray(mesh.faces, np.uint32), n,
                           creaseAngle=float(crease_angle), smooth_iter=int(smooth_iterations),
                           deterministic=True)
    V = np.asarray(V, np.float64).reshape(-1, 3)
    F = np.asarray(F, np.int64).reshape(-1, 4)
    return Mesh(V, F, validate=False)


def boundary_loops(mesh: Mesh):
    """Boundary loops of a manifold mesh as lists of vertices, each in the direction of its
    faces (so the reversed list is a face that closes the hole coherently); None if some
    boundary vertex starts two boundary edges (non-manifold boundary).

    Examples
    --------
    >>> import mr
    >>> from mr.remesh.instant import boundary_loops
    >>> [len(l) for l in boundary_loops(mr.shapes.grid(3, 2))]
    [10]
    """
    ec = mesh.edge_corners
    one = np.flatnonzero(ec[:, 1] < 0)
    c = ec[one, 0]
    a = mesh.face_indices
    u, v = a[c], a[mesh.next_corner[c]]
    if np.unique(u).size != u.size:
        return None
    nxt = dict(zip(u.tolist(), v.tolist()))
    loops, seen = [], set()
    for s in u.tolist():
        if s in seen:
            continue
        loop, x = [], s
        while x not in seen:
            seen.add(x)
            loop.append(x)
            x = nxt.get(x)
            if x is None:
                return None
        loops.append(loop)
    return loops


def _rebuild(V, faces):
    """Mesh from a list of faces over V, unreferenced vertices dropped."""
    if not faces:
        return Mesh(np.zeros((0, 3)), np.zeros((0, 3), np.int64), validate=False)
    flat = np.concatenate([np.asarray(f, np.int64) for f in faces])
    offsets = np.concatenate([[0], np.cumsum([len(f) for f in faces])])
    used, inv = np.unique(flat, return_inverse=True)
    return Mesh.from_flat(V[used], inv.astype(np.int64), offsets, validate=False)


def _drop_degenerate(q: Mesh):
    """Quads with a repeated vertex become triangles (or go); duplicate faces go."""
    faces, dropped = [], 0
    seen = set()
    for f in q.face_list():
        g = [x for i, x in enumerate(f) if x != f[i - 1]]
        key = tuple(sorted(g))
        if len(set(g)) < 3 or len(set(g)) != len(g) or key in seen:
            dropped += 1
            continue
        seen.add(key)
        faces.append(g)
    return _rebuild(q.vertices, faces), dropped


def _drop_nonmanifold_edges(q: Mesh):
    bad = q.nonmanifold_edges
    if bad.size == 0:
        return q, 0
    hit = np.zeros(q.n_faces, bool)
    hit[np.unique(q.corner_face[np.isin(q.corner_edge, bad)])] = True
    faces = [f for f, h in zip(q.face_list(), hit) if not h]
    return _rebuild(q.vertices, faces), int(hit.sum())


def _largest_piece(q: Mesh):
    k, lab = q.n_components, q.components
    if k <= 1:
        return q, 0, 0.0
    fl = lab[q.face_indices[q.face_offsets[:-1]]]
    sizes = np.bincount(fl, minlength=k)
    keep = int(np.argmax(sizes))
    rest = float(sizes.sum() - sizes[keep]) / sizes.sum()
    faces = [f for f, l in zip(q.face_list(), fl) if l == keep]
    return _rebuild(q.vertices, faces), int(k - 1), rest


def _fill_spurious_holes(q: Mesh, scan: Mesh):
    """Fill the loops of ``q`` that do not follow a boundary of ``scan`` (one polygon each)."""
    loops = boundary_loops(q)
    if loops is None:
        return None, 0
    if not loops:
        return q, 0
    if scan.boundary_edges.size:
        be = scan.edges[scan.boundary_edges]
        h = np.median(np.linalg.norm(q.vertices[q.edges[:, 0]] - q.vertices[q.edges[:, 1]], axis=1))
    fill = []
    for loop in loops:
        if scan.boundary_edges.size:
            P = q.vertices[loop]
            d = np.linalg.norm(closest_on_lines(scan.vertices, be, P) - P, axis=1)
            if np.median(d) <= 0.75 * h:
                continue  # a real rim of the scan
        fill.append(loop[::-1])
    if not fill:
        return q, 0
    return _rebuild(q.vertices, q.face_list() + fill), len(fill)


def check_against(q: Mesh, scan: Mesh) -> str:
    """Why ``q`` is not a faithful quad copy of the connected ``scan`` ('' if it is): it must
    be a manifold, coherently oriented, connected mesh with the scan's Euler characteristic and
    number of boundary loops.

    Examples
    --------
    >>> import mr
    >>> from mr.remesh.instant import check_against
    >>> check_against(mr.shapes.cube(), mr.shapes.cube().triangulate())
    ''
    """
    if q.n_faces == 0:
        return "no faces"
    if not q.is_manifold:
        return f"{q.nonmanifold_edges.size} non-manifold edges, {q.nonmanifold_vertices.size} non-manifold vertices"
    if not q.is_consistently_oriented:
        return "incoherent orientation"
    if q.n_components != 1:
        return f"{q.n_components} pieces"
    if q.euler_characteristic != scan.euler_characteristic:
        return f"Euler characteristic {q.euler_characteristic} instead of {scan.euler_characteristic}"
    lq, ls = boundary_loops(q), boundary_loops(scan)
    if lq is None or ls is None or len(lq) != len(ls):
        return f"{'?' if lq is None else len(lq)} boundary loops instead of {'?' if ls is None else len(ls)}"
    return ""


def _same_side(q: Mesh, scan: Mesh) -> Mesh:
    """Reverse all faces of ``q`` if most of its normals point against the scan's."""
    C = q.face_centroids()
    cells, _ = closest_points(scan, C)
    dots = np.einsum("ij,ij->i", face_vector_areas(q), face_vector_areas(scan)[cells])
    if np.sum(dots < 0) <= dots.size / 2:
        return q
    idx = np.concatenate([np.asarray(f[::-1], np.int64) for f in q.face_list()])
    return Mesh.from_flat(q.vertices, idx, q.face_offsets)


def repair_quads(q: Mesh, scan: Mesh):
    """Repair raw Instant Meshes output of one connected ``scan`` component.

    Returns ``(mesh, notes, reason)``; ``reason`` is '' when the repaired mesh passes
    :func:`check_against`, else what is still wrong (the caller falls back).

    Examples
    --------
    >>> import mr
    >>> from mr.remesh.instant import repair_quads
    >>> m, notes, why = repair_quads(mr.shapes.cube(), mr.shapes.cube().triangulate())
    >>> why, notes
    ('', [])
    """
    notes = []
    q, n = _drop_degenerate(q)
    if n:
        notes.append(f"{n} degenerate faces dropped")
    for _ in range(3):
        q, n = _drop_nonmanifold_edges(q)
        if n:
            notes.append(f"{n} faces on non-manifold edges removed")
        if q.n_faces == 0:
            return q, notes, "no faces"
        q, k, rest = _largest_piece(q)
        if k:
            if rest > 0.1:
                return q, notes, f"{k + 1} pieces (the smaller ones hold {rest:.0%} of the faces)"
            notes.append(f"{k} detached fragments ({rest:.1%} of the faces) dropped")
        if q.nonmanifold_vertices.size:
            bad = np.isin(q.face_indices, q.nonmanifold_vertices)
            hit = np.unique(q.corner_face[bad])
            keep = np.ones(q.n_faces, bool)
            keep[hit] = False
            notes.append(f"{hit.size} faces at non-manifold vertices removed")
            q = _rebuild(q.vertices, [f for f, k2 in zip(q.face_list(), keep) if k2])
            continue
        filled, n = _fill_spurious_holes(q, scan)
        if filled is None:
            continue
        q = filled
        if n:
            notes.append(f"{n} holes the scan does not have filled")
        if q.is_manifold:
            break
    if q.is_manifold and not q.is_consistently_oriented:
        try:
            q, _ = orient_coherently(q)
        except MeshError:
            return q, notes, "non-orientable result"
    why = check_against(q, scan)
    if not why:
        q = _same_side(q, scan)
    return q, notes, why


def instant_base(scan: Mesh, faces: int, *, crease_angle: float = 0.0, min_faces: int = 24):
    """Quad base of a clean manifold triangle ``scan`` by Instant Meshes, component by component.

    Parameters
    ----------
    scan : Mesh
        Clean, manifold, coherently oriented triangle mesh.
    faces : int
        Wanted base quads in all; each component gets a share proportional to its area.
    crease_angle : float
        Passed to :func:`instant_quads`.
    min_faces : int
        Components whose share is smaller are not remeshed (returned as failed).

    Returns
    -------
    parts : list of Mesh
        Checked quad meshes, one per component that succeeded.
    failed : list of (component_mesh, share, reason)
        Components left to the fallback.
    notes : list of str
        Repairs done.

    Examples
    --------
    >>> import mr
    >>> from mr.remesh.instant import instant_base
    >>> parts, failed, notes = instant_base(mr.datasets.load_scan("bone"), 400)
    >>> len(parts), failed
    (1, [])
    """
    pieces = _split_components(scan)
    areas = np.array([np.linalg.norm(face_vector_areas(p), axis=1).sum() for p in pieces])
    share = faces * areas / max(areas.sum(), 1e-300)
    parts, failed, notes = [], [], []
    for i, (piece, s) in enumerate(zip(pieces, share)):
        label = f"component {i}" if len(pieces) > 1 else "the scan"
        if s < min_faces:
            failed.append((piece, s, f"too small for field-aligned quads ({s:.0f} < {min_faces} faces)"))
            continue
        why, tried = "", []
        for scale in RETRY_SCALES:
            try:
                raw = instant_quads(piece, int(round(s * scale)), crease_angle=crease_angle)
            except Exception as exc:  # the binding raises RuntimeError and others
                why = f"Instant Meshes failed ({type(exc).__name__}: {exc})"
                continue
            q, n, why = repair_quads(raw, piece)
            if not why:
                why = _coverage(q, piece)
            if not why:
                break
            tried.append(f"x{scale:g}: {why}")
        if why:
            failed.append((piece, s, "Instant Meshes' quads have " + "; ".join(tried) if tried else why))
            continue
        if scale != 1:
            n = n + [f"remeshed with {scale:g}x the faces (coarser tries: {'; '.join(tried)})"]
        if n:
            notes.append(f"{label}: " + "; ".join(n))
        parts.append(q)
    return parts, failed, notes


#: Face-count factors Instant Meshes is tried with, in order, until its result passes the checks
#: (thin parts of a scan survive at finer resolutions).
RETRY_SCALES = (1.0, 1.3, 1.7)


def _coverage(q: Mesh, scan: Mesh) -> str:
    """'' if every scan vertex is within one median edge length of ``q`` (no part lost)."""
    X = q.vertices
    h = np.median(np.linalg.norm(X[q.edges[:, 0]] - X[q.edges[:, 1]], axis=1))
    _, p = closest_points(q.triangulate(), scan.vertices)
    d = np.linalg.norm(p - scan.vertices, axis=1)
    worst = float(d.max()) if d.size else 0.0
    return "" if worst <= h else f"a part of the scan {worst / h:.1f} edge lengths away from the quads"


def _split_components(mesh: Mesh):
    """The edge-connected components of ``mesh`` as separate meshes (in order of first face)."""
    k, lab = mesh.n_components, mesh.components
    if k <= 1:
        return [mesh]
    fl = lab[mesh.faces[:, 0]] if mesh.is_uniform else lab[mesh.face_indices[mesh.face_offsets[:-1]]]
    order = []
    for l in fl.tolist():
        if l not in order:
            order.append(l)
    faces = mesh.face_list()
    return [_rebuild(mesh.vertices, [f for f, x in zip(faces, fl) if x == l]) for l in order]
