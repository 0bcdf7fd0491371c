"""Semi-regular remeshing of triangle scans (docs/design.md §9).

The paper's editing pipeline (Figure 13) starts from a *fine mesh with subdivision
connectivity*: an all-quad mesh that is, topologically, Catmull–Clark of some coarse mesh, but
whose positions carry real detail that no subdivision produces. Scans are not like that, so
:func:`semi_regular` makes one from any triangle scan:

1. clean the scan (duplicate vertices and faces, null faces, unreferenced vertices; optionally
   pymeshlab's non-manifold repairs);
2. decimate it with pymeshlab's quadric edge collapse (``preservetopology``,
   ``preserveboundary``) — skipped when the scan is already coarse enough;
3. pair triangles into quads (``meshing_tri_to_quad_by_smart_triangle_pairing``): the *base*
   mesh, quad-dominant (triangles may remain; Catmull–Clark does not mind);
4. ``levels`` steps of Catmull–Clark (:func:`mr.catmull_clark`): all quads, subdivision
   connectivity;
5. move every fine vertex to its closest point on the original (cleaned, full-resolution) scan
   with VTK's static cell locator (``pyvista.PolyData.find_closest_cell(...,
   return_closest_point=True)``); fine vertices on a boundary go to the closest point of the
   scan's boundary curves, so open scans keep their rims.

The projection changes positions only, so ``result.fine`` has exactly the faces of
``mr.catmull_clark(result.base, levels, boundary)``; its geometry is the scan's.

Measured on pymeshlab's sample scans (see ``data/README.md``): bunny (56k triangles), 1200
base quads, 2 levels → 19 200 fine quads, mean projection distance 0.15 % of the bounding-box
diagonal, max 1.0 %, no face flipped by the projection, ~1 s of which decimation is ~0.6 s;
airplane, 8000 quads, 1 face flipped (0.0125 %); the bunny cut open at 30 % height, 8020
quads, 20 faces flipped (0.25 %), all within three rings of the rim.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field

import numpy as np

from ._core.validation import as_points, check_choice, check_flag, check_int, check_mesh, check_real
from .errors import MeshError, MeshFileError, ParameterError, TopologyError
from .geometry import face_vector_areas
from .mesh import Mesh
from .subdivision import BOUNDARY_RULES, catmull_clark

__all__ = ["SemiRegular", "semi_regular", "clean_scan", "pair_triangles", "closest_points"]


@dataclass(frozen=True, eq=False)
class SemiRegular:
    """Result of :func:`semi_regular`.

    Attributes
    ----------
    fine : Mesh
        All-quad fine mesh, faces identical to ``mr.catmull_clark(base, levels, boundary)``,
        vertices on the scan (when ``project=True``).
    base : Mesh
        The decimated, quad-dominant base mesh (positions: decimated scan vertices).
    levels : int
        Catmull–Clark levels between ``base`` and ``fine``.
    boundary : str
        Catmull–Clark boundary rule used (``"edge"`` or ``"corner"``).
    subdivided : Mesh
        ``mr.catmull_clark(base, levels, boundary)`` before projection (same faces as ``fine``);
        ``fine.vertices - subdivided.vertices`` is the real, non-subdivision detail.
    scan : Mesh
        The cleaned full-resolution triangle scan the fine vertices were projected onto.
    distance : (n_fine,) float
        Projection distance of every fine vertex, ``|fine - subdivided|`` (scan units).
    flipped : (m_fine,) bool
        Fine faces whose normal (cross product of the quad's diagonals) points against the
        normal of the same face on the unprojected subdivided surface.
    decimated : bool
        False when the scan had no more triangles than needed and decimation was skipped.
    repairs : tuple of str
        Cleaning/repair steps that changed the scan (e.g. ``"non-manifold vertices: 1 split"``).
    timings : dict
        Seconds spent in ``clean``, ``decimate``, ``pair``, ``subdivide``, ``project``.
    """

    fine: Mesh
    base: Mesh
    levels: int
    boundary: str
    subdivided: Mesh
    scan: Mesh
    distance: np.ndarray
    flipped: np.ndarray
    decimated: bool
    repairs: tuple = ()
    timings: dict = field(default_factory=dict)

    @property
    def flip_fraction(self) -> float:
        """Fraction of fine faces flipped by the projection (0 when nothing flips)."""
        return float(self.flipped.mean()) if self.flipped.size else 0.0

    @property
    def distance_stats(self) -> dict:
        """Projection distances: ``max``, ``mean``, ``rms``, ``p95`` in scan units, and the same
        relative to the scan's bounding-box diagonal (keys with a ``rel_`` prefix)."""
        d = self.distance
        if d.size == 0:
            stats = dict(max=0.0, mean=0.0, rms=0.0, p95=0.0)
        else:
            stats = dict(
                max=float(d.max()),
                mean=float(d.mean()),
                rms=float(np.sqrt(np.mean(d * d))),
                p95=float(np.percentile(d, 95)),
            )
        diag = self.scan.bbox_diagonal
        stats.update({f"rel_{k}": v / diag for k, v in list(stats.items())})
        return stats

    @property
    def rim_length_ratio(self) -> float:
        """Total boundary length of ``fine`` over that of ``scan`` (NaN for closed scans).

        Close to 1 when the fine rim follows the scan's rim; below 1 where it cuts across
        notches of the rim finer than the fine edges."""
        def rim(m):
            e = m.edges[m.boundary_edges]
            return float(np.linalg.norm(m.vertices[e[:, 0]] - m.vertices[e[:, 1]], axis=1).sum())

        total = rim(self.scan)
        return rim(self.fine) / total if total > 0 else float("nan")

    def summary(self) -> str:
        """One line with the counts, projection distances and flip fraction."""
        s = self.distance_stats
        sizes = np.bincount(self.base.face_sizes)
        mix = ", ".join(f"{c} {'tri' if k == 3 else 'quad' if k == 4 else f'{k}-gon'}s"
                        for k, c in enumerate(sizes) if c)
        return (
            f"scan {self.scan.n_vertices} v / {self.scan.n_faces} f -> base {self.base.n_vertices} v / "
            f"{self.base.n_faces} f ({mix}) -> {self.levels} CC level(s) -> fine "
            f"{self.fine.n_vertices} v / {self.fine.n_faces} quads; projection distance mean "
            f"{s['rel_mean']:.3%} max {s['rel_max']:.3%} of the bbox diagonal; "
            f"flipped faces {int(self.flipped.sum())} ({self.flip_fraction:.4%})"
        )


# ----------------------------------------------------------------------------- helpers
def closest_points(surface: Mesh, points):
    """Closest points on a triangle/polygon surface (VTK static cell locator, vectorized).

    Parameters
    ----------
    surface : Mesh
        The target surface (any polygons; VTK measures the distance to each cell).
    points : (p, 3) array_like of float
        Finite query points.

    Returns
    -------
    cells : (p,) int
        Index of the closest face of ``surface``.
    closest : (p, 3) float
        The closest point on that face.

    Raises
    ------
    ParameterError
        ``points`` is not a finite (p, 3) array.

    Examples
    --------
    >>> import mr
    >>> from mr.remesh import closest_points
    >>> cells, P = closest_points(mr.shapes.cube(), [[0.2, 0.1, 5.0]])
    >>> P.round(6).tolist()
    [[0.2, 0.1, 1.0]]
    """
    check_mesh(surface, "surface")
    pts, _ = as_points(points, what="points", row="point", error=ParameterError)
    if pts.shape[1] != 3:
        raise ParameterError(f"points must have shape (p, 3), got {np.shape(points)}")
    if pts.shape[0] == 0:
        return np.zeros(0, np.int64), np.zeros((0, 3))
    pd = surface.to_pyvista()
    cells, closest = pd.find_closest_cell(pts, return_closest_point=True)
    return np.asarray(cells, np.int64).reshape(-1), np.asarray(closest, np.float64).reshape(-1, 3)


def _closest_on_boundary(scan: Mesh, points):
    """Closest points on the boundary curves (boundary edges as VTK line cells) of ``scan``."""
    import pyvista as pv

    be = scan.edges[scan.boundary_edges]
    lines = pv.PolyData(np.asarray(scan.vertices), lines=np.insert(be, 0, 2, axis=1).ravel())
    _, closest = lines.find_closest_cell(np.asarray(points, np.float64).reshape(-1, 3), return_closest_point=True)
    return np.asarray(closest, np.float64).reshape(-1, 3)


def _read_scan(path) -> Mesh:
    path = os.fspath(path)
    if not os.path.exists(path):
        raise FileNotFoundError(f"scan file {path!r} does not exist")
    try:
        from .io import read_mesh  # the project's reader (polygons kept), when available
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
    return mesh


def _nonmanifold_counts(mesh: Mesh):
    ne = int(mesh.nonmanifold_edges.size)
    nv = 0 if ne else int(mesh.nonmanifold_vertices.size)
    return ne, nv


def clean_scan(scan, *, repair: bool = True):
    """Clean a triangle scan for decimation and projection, with pymeshlab.

    Polygons are fanned into triangles; duplicate vertices (exactly coincident points, as
    OBJ/PLY scans carry along texture seams), duplicate faces, zero-area faces and
    unreferenced vertices are removed. With ``repair=True`` non-manifold edges are repaired
    by removing faces (``meshing_repair_non_manifold_edges``) and non-manifold vertices by
    splitting them (``meshing_repair_non_manifold_vertices``), repeated until clean (at most
    3 rounds).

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
    repairs = []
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
    for _ in range(3):
        ne, nv = _nonmanifold_counts(out)
        if ne == 0 and nv == 0:
            break
        if not repair:
            out.require_manifold("semi_regular (repair=False)")
        before = counts()
        if ne:
            ms.meshing_repair_non_manifold_edges(method="Remove Faces")
            repairs.append(f"non-manifold edges: {ne} repaired by removing faces")
        ms.meshing_repair_non_manifold_vertices(vertdispratio=0)
        ms.meshing_remove_unreferenced_vertices()
        after = counts()
        if nv:
            repairs.append(f"non-manifold vertices: {nv} split ({after[0] - before[0]:+d} vertices)")
        m = ms.current_mesh()
        out = Mesh(m.vertex_matrix(), m.face_matrix(), validate=False)
    out.require_manifold("semi_regular (after pymeshlab's non-manifold repairs)")
    if out.n_faces == 0:
        raise MeshError("the scan has no faces left after the non-manifold repairs")
    return out, tuple(repairs)


def _check_params(target_faces, levels, boundary, pairing, tolerance, project, repair, preserve_boundary):
    """The arguments of :func:`semi_regular`, checked and normalised (ints, floats, bools)."""
    return (
        check_int(target_faces, "target_faces (fine quads wanted)", 1),
        check_int(levels, "levels (Catmull–Clark steps)", 1),
        check_choice(boundary, "boundary", BOUNDARY_RULES),
        check_choice(pairing, "pairing", PAIRINGS),
        check_real(tolerance, "tolerance", low=0.0, why="relative face-count slack"),
        check_flag(project, "project"),
        check_flag(repair, "repair"),
        check_flag(preserve_boundary, "preserve_boundary"),
    )


def pair_triangles(mesh: Mesh, *, max_rounds: int = 64) -> Mesh:
    """Join adjacent triangles into quads along existing edges (no edge flips).

    A vectorized greedy matching on the dual graph, used when pymeshlab's smart pairing (which
    also flips edges) returns a broken mesh. Every interior edge whose two triangles are
    consistently oriented and make a convex-ish quad (normals less than 60° apart) is scored by
    the quad's worst corner, ``min sin(angle)``; each round keeps the edges that score best
    among all candidate edges of both their triangles (ties: lower edge index), so the result
    is deterministic. Unpaired triangles stay triangles.

    Parameters
    ----------
    mesh : Mesh
        Manifold triangle mesh.
    max_rounds : int
        Matching rounds (each one pairs at least the best remaining edge; real meshes need ~10).

    Returns
    -------
    Mesh
        Same vertices; quads where triangles were paired, the remaining triangles after them.

    Examples
    --------
    >>> import mr
    >>> from mr.remesh import pair_triangles
    >>> square = mr.Mesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2], [0, 2, 3]])
    >>> pair_triangles(square).faces.tolist()  # the two triangles' union, orientation kept
    [[2, 3, 0, 1]]
    """
    check_mesh(mesh)
    max_rounds = check_int(max_rounds, "max_rounds", 1)
    if mesh.n_faces and not (mesh.is_uniform and mesh.face_sizes[0] == 3):
        raise MeshError("pair_triangles needs a triangle mesh; face sizes found: "
                        f"{np.unique(mesh.face_sizes).tolist()}")
    mesh.require_manifold("pair_triangles")
    V = mesh.vertices
    a = mesh.face_indices
    ec = mesh.edge_corners
    inner = np.flatnonzero(ec[:, 1] >= 0)
    h1, h2 = ec[inner, 0], ec[inner, 1]
    nxt, prv = mesh.next_corner, mesh.prev_corner
    # Opposite orientation across the edge is needed for the union to be an oriented quad.
    ok = a[h1] == a[nxt[h2]]
    qa, qb = a[h1], a[nxt[h1]]          # half-edge qa -> qb in face 1
    qc, qd = a[prv[h1]], a[prv[h2]]     # the two opposite corners
    quads = np.stack([qa, qd, qb, qc], axis=1)  # (a, d, b, c): keeps face 1's orientation
    P = V[quads]
    e_in = np.roll(P, 1, axis=1) - P
    e_out = np.roll(P, -1, axis=1) - P
    cross = np.linalg.norm(np.cross(e_out, e_in), axis=2)
    lens = np.linalg.norm(e_in, axis=2) * np.linalg.norm(e_out, axis=2)
    score = np.min(cross / np.maximum(lens, 1e-300), axis=1)
    n1 = np.cross(V[qb] - V[qa], V[qc] - V[qa])
    n2 = np.cross(V[qa] - V[qb], V[qd] - V[qb])
    cosn = np.einsum("ij,ij->i", n1, n2) / np.maximum(
        np.linalg.norm(n1, axis=1) * np.linalg.norm(n2, axis=1), 1e-300)
    ok &= (qc != qd) & (cosn > 0.5)
    f1, f2 = mesh.corner_face[h1], mesh.corner_face[h2]
    # rank edges by (score, -index) so every comparison below is strict
    order = np.lexsort((-np.arange(inner.size), np.where(ok, score, -np.inf)))
    rank = np.empty(inner.size, np.int64)
    rank[order] = np.arange(inner.size)
    matched = np.zeros(mesh.n_faces, bool)
    chosen = np.zeros(inner.size, bool)
    for _ in range(max_rounds):
        cand = ok & ~chosen & ~matched[f1] & ~matched[f2]
        if not cand.any():
            break
        best = np.full(mesh.n_faces, -1, np.int64)
        np.maximum.at(best, f1[cand], rank[cand])
        np.maximum.at(best, f2[cand], rank[cand])
        win = cand & (best[f1] == rank) & (best[f2] == rank)
        chosen |= win
        matched[f1[win]] = True
        matched[f2[win]] = True
    q = quads[chosen]
    t = mesh.faces[~matched]
    indices = np.concatenate([q.reshape(-1), t.reshape(-1)])
    offsets = np.concatenate([np.arange(len(q) + 1) * 4, 4 * len(q) + np.arange(1, len(t) + 1) * 3])
    return Mesh.from_flat(V, indices, offsets)


PAIRINGS = ("auto", "pymeshlab", "greedy")


def _manifold_triangles(ms) -> Mesh | None:
    """The MeshSet's current triangles as a Mesh, or None if they are not a clean manifold."""
    m = ms.current_mesh()
    tri = Mesh(m.vertex_matrix(), m.face_matrix(), validate=False)
    F = np.sort(tri.faces, axis=1)
    degenerate = (F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2])
    duplicate = np.unique(F, axis=0).shape[0] != F.shape[0]
    if degenerate.any() or duplicate or not tri.is_manifold:
        return None
    return tri


def _decimate_and_pair(scan: Mesh, triangles: int | None, pairing: str, preserve_boundary: bool):
    """Quadric edge collapse to ``triangles`` (None: keep the scan), then pair into quads.

    Returns the base mesh, the two timings and a note (empty unless pymeshlab's pairing was
    replaced by :func:`pair_triangles`).

    Why ``pairing="auto"`` uses pymeshlab only on closed meshes: pymeshlab's smart pairing
    flips edges to reach an all-quad pairing, and (pymeshlab 2025.7.post1) (1) on the decimated
    cow the flips leave two triangles on the same three vertices (a folded, non-manifold
    pair), and (2) on a decimated open bunny (clipped at half height, 999 triangles,
    ``preserveboundary=False, boundaryweight=3``) its polygon extraction
    (``polygonal_face_list`` and the OBJ writer alike) runs away and exhausts memory
    (``std::bad_alloc``; the OBJ writer got the process killed). (1) is detected below; (2) cannot be detected
    from Python (the faux-edge flags are not exposed), so open meshes are paired with
    :func:`pair_triangles` unless ``pairing="pymeshlab"`` is asked for explicitly.
    """
    import pymeshlab

    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=np.asarray(scan.vertices), face_matrix=scan.faces.astype(np.int32)))
    t0 = time.perf_counter()
    if triangles is not None:
        ms.meshing_decimation_quadric_edge_collapse(
            targetfacenum=int(triangles), preservetopology=True, preserveboundary=bool(preserve_boundary)
        )
    tri = _manifold_triangles(ms)
    if tri is None:
        m = ms.current_mesh()
        Mesh(m.vertex_matrix(), m.face_matrix(), validate=False).require_manifold(
            "semi_regular: the decimated scan")
        raise TopologyError("semi_regular: pymeshlab's decimation produced degenerate or duplicate "
                            "triangles; try another target_faces")
    t1 = time.perf_counter()
    use_pymeshlab = pairing == "pymeshlab" or (pairing == "auto" and tri.is_closed)
    note = ""
    if use_pymeshlab:
        ms.meshing_tri_to_quad_by_smart_triangle_pairing()
        if _manifold_triangles(ms) is None:
            note = ("pymeshlab's smart pairing folded two triangles onto each other (non-manifold); "
                    "paired with pair_triangles instead")
        else:
            m = ms.current_mesh()
            try:
                base = Mesh(m.vertex_matrix(), m.polygonal_face_list())
                base.require_manifold("pymeshlab's smart triangle pairing")
            except MeshError as exc:
                note = f"pymeshlab's smart pairing gave a broken mesh ({exc}); paired with pair_triangles instead"
    if not use_pymeshlab or note:
        base = pair_triangles(tri)
    return base, t1 - t0, time.perf_counter() - t1, note


# ----------------------------------------------------------------------------- main entry
def semi_regular(
    scan,
    target_faces: int = 20_000,
    levels: int = 2,
    boundary: str = "edge",
    project: bool = True,
    *,
    repair: bool = True,
    pairing: str = "auto",
    preserve_boundary: bool = False,
    tolerance: float = 0.05,
) -> SemiRegular:
    """A fine all-quad mesh with subdivision connectivity and the geometry of a scan.

    Decimate → pair triangles into quads (base) → ``levels`` × Catmull–Clark → project every
    fine vertex onto the scan (docs/design.md §9; the input of the paper's Figure 13).

    Parameters
    ----------
    scan : Mesh or str or os.PathLike
        Triangle (or polygon) scan, closed or open, one or several components. Polygons are
        fanned into triangles. Paths are read with :func:`mr.read_mesh` (pyvista).
    target_faces : int, default 20000
        Wanted number of faces (quads) of the **fine** mesh, so ``semi_regular(bunny,
        20_000)`` is "a bunny of ~20k quads". The fine mesh of a base with ``c`` face corners
        has ``c * 4**(levels - 1)`` quads; a base of paired triangles has about 2 corners per
        decimated triangle, so the scan is decimated to ``target_faces / (2 * 4**(levels-1))``
        triangles, giving a base of about ``target_faces / 4**levels`` faces. When the pairing
        leaves triangles the count is off; if it is off by more than ``tolerance`` the
        decimation is redone once with a corrected target. If the scan has no more triangles
        than that, decimation is skipped and the fine mesh is smaller than asked
        (``result.decimated`` is False).
    levels : int >= 1, default 2
        Catmull–Clark steps from the base to the fine mesh (the first one turns the
        quad-dominant base into all quads).
    boundary : {"edge", "corner"}
        Catmull–Clark boundary rule (see :func:`mr.catmull_clark`).
    project : bool, default True
        Move the fine vertices to their closest points on the scan. Interior vertices go to
        the closest point of the surface, boundary vertices to the closest point of the
        scan's boundary curves (so the rim of an open scan stays on its rim). With False the
        fine mesh is the plain subdivision surface of the base.
    repair : bool, default True
        Repair non-manifold edges/vertices of the scan with pymeshlab; with False a
        non-manifold scan raises :class:`~mr.TopologyError`.
    pairing : {"auto", "pymeshlab", "greedy"}
        How triangles become quads: pymeshlab's smart pairing (flips edges, pairs everything
        on closed meshes), or :func:`pair_triangles` (greedy matching along existing edges;
        10–15 % of the triangles stay unpaired, so 20–27 % of the base faces are triangles). ``"auto"``: pymeshlab on closed bases, with
        the greedy pairing as fallback when pymeshlab's result is broken; greedy on open
        bases, where pymeshlab's polygon extraction can loop forever (see
        ``_decimate_and_pair``).
    preserve_boundary : bool, default False
        pymeshlab's ``preserveboundary``. True forbids collapsing *any* boundary vertex, so
        the base keeps the scan's rim at full resolution: on the bunny clipped at 30 % height,
        a 500-quad base then has 524 boundary edges (vs 92 with False) and the fine quads
        along the rim are 5× thinner than elsewhere. False (default) decimates the rim too;
        the boundary quadrics keep it close and the projection puts the fine rim back onto
        the scan's rim. (``preservetopology`` is always on.)
    tolerance : float, default 0.05
        Relative miss of ``target_faces`` that triggers one corrected decimation.

    Returns
    -------
    SemiRegular
        ``.fine``, ``.base``, ``.levels``, ``.subdivided``, ``.scan``, ``.distance``
        (projection distances), ``.flipped`` / ``.flip_fraction`` (faces whose normal the
        projection turned by more than 90°), ``.distance_stats``, ``.summary()``.

    Raises
    ------
    ParameterError
        ``scan`` is neither a Mesh nor a path, ``target_faces`` is not a positive integer,
        ``levels`` < 1, unknown ``boundary``.
    MeshError
        The scan has no faces. :class:`~mr.MeshFileError` for an unreadable file.
    FileNotFoundError
        ``scan`` is a path that does not exist.
    TopologyError
        The scan (or its decimation) is non-manifold and could not be repaired.

    Notes
    -----
    Closest-point projection is not a parametrization: where the scan has detail finer than
    the fine mesh, or the base is far from the scan (thin parts, deep concavities), nearby
    fine vertices may land on different sheets and fold faces. That is measured, not hidden:
    ``result.flipped`` marks those faces. On pymeshlab's sample scans at the sizes shipped in
    ``data/`` 0 % (bunny), 0.0125 % (airplane) and 0.25 % (open bunny, next to the cut) of the
    faces flip (see ``data/README.md``). Several components
    are decimated and subdivided separately by construction; a fine vertex projects onto
    whichever part of the scan is closest, which is its own component unless two components
    are closer than the projection distance.

    Examples
    --------
    >>> import mr
    >>> scan = mr.datasets.load_scan("bunny")
    >>> r = mr.semi_regular(scan, target_faces=2000, levels=1)
    >>> r.fine.is_uniform and int(r.fine.face_sizes[0]) == 4, r.flip_fraction < 0.01
    (True, True)
    >>> bool((mr.catmull_clark(r.base, 1).faces == r.fine.faces).all())
    True
    """
    target_faces, levels, boundary, pairing, tolerance, project, repair, preserve_boundary = _check_params(
        target_faces, levels, boundary, pairing, tolerance, project, repair, preserve_boundary)
    t0 = time.perf_counter()
    scan_mesh, repairs = clean_scan(scan, repair=repair)
    t_clean = time.perf_counter() - t0

    per_tri = 2 * 4 ** (levels - 1)  # fine quads per decimated triangle when all pair up
    want = max(1, int(round(target_faces / per_tri)))
    decimated = scan_mesh.n_faces > want
    base, t_dec, t_pair, note = _decimate_and_pair(scan_mesh, want if decimated else None, pairing, preserve_boundary)
    if decimated:
        got = int(base.n_corners) * 4 ** (levels - 1)
        if abs(got / target_faces - 1) > tolerance:
            # Pairing left triangles (open scans, odd counts): correct the target once.
            want2 = max(1, int(round(want * target_faces / got)))
            if want2 < scan_mesh.n_faces:
                base, t_dec2, t_pair2, note = _decimate_and_pair(scan_mesh, want2, pairing, preserve_boundary)
                t_dec += t_dec2
                t_pair += t_pair2
    base.require_manifold("semi_regular: the decimated, quad-paired base")
    if note:
        repairs = repairs + (note,)

    t1 = time.perf_counter()
    subdivided = catmull_clark(base, levels, boundary)
    t_sub = time.perf_counter() - t1

    t2 = time.perf_counter()
    if project:
        _, P = closest_points(scan_mesh, subdivided.vertices)
        on_rim = subdivided.is_boundary_vertex
        if on_rim.any() and scan_mesh.boundary_edges.size:
            P[on_rim] = _closest_on_boundary(scan_mesh, subdivided.vertices[on_rim])
        fine = subdivided.with_vertices(P)
        distance = np.linalg.norm(P - subdivided.vertices, axis=1)
        flipped = np.einsum("ij,ij->i", face_vector_areas(subdivided), face_vector_areas(fine)) < 0
    else:
        fine = subdivided
        distance = np.zeros(subdivided.n_vertices)
        flipped = np.zeros(subdivided.n_faces, bool)
    t_proj = time.perf_counter() - t2
    return SemiRegular(
        fine=fine,
        base=base,
        levels=levels,
        boundary=boundary,
        subdivided=subdivided,
        scan=scan_mesh,
        distance=distance,
        flipped=flipped,
        decimated=bool(decimated),
        repairs=repairs,
        timings=dict(clean=t_clean, decimate=t_dec, pair=t_pair, subdivide=t_sub, project=t_proj),
    )
