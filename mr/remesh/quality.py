"""Quality measures of a semi-regular remesh (issue 15's thresholds).

- :func:`irregular_fraction`: interior base vertices whose valence is not 4 (each one is an
  extraordinary point of every finer level); :func:`irregular_floor`: the fewest any all-quad
  base of the same topology has (a closed part of genus 0 has at least 4, 8 without
  valence-2 vertices);
- :func:`two_sided_distance`: scan → fine surface and fine → scan, relative to the scan's
  bounding-box diagonal;
- :func:`fold_fraction`: fine faces with a neighbour across an edge whose normal differs by
  more than ``angle`` degrees (a crumpled or folded surface; :class:`FoldedFaces` keeps them
  up to date as vertices move);
- :func:`folds_off_scan_folds`: the same, counting only fine folds that are not over a fold
  of the scan itself (a scan with edges sharper than ``angle`` — a thin wing, a low-poly leg —
  has folds a faithful fine mesh copies; :func:`fold_fraction` counts those too).

:data:`GOALS` are issue 15's thresholds on them; :func:`goals_met` counts the ones a result meets.
"""

from __future__ import annotations

import copy

import numpy as np

from ._project import closest_points
from .._core.sparse import segment_positions, slice_indices
from ..geometry import face_vector_areas, unit_vectors
from ..mesh import Mesh

__all__ = ["irregular_fraction", "irregular_floor", "quad_shape", "fold_fraction", "folded_faces", "FoldedFaces", "folds_off_scan_folds",
           "two_sided_distance", "quality", "GOALS", "goals_met"]

#: The most of each :func:`quality` measure a remeshed scan should have (issue 15): interior
#: irregular base vertices, mean and max two-sided distance over the bounding-box diagonal,
#: folded fine faces.
GOALS = {"irregular": 0.15, "distance_mean": 0.001, "distance_max": 0.005, "folded": 0.0005}


def _interior_vertices(mesh: Mesh) -> np.ndarray:
    """(n,) bool: vertices in a face and not on a boundary (the ones whose valence counts)."""
    return (mesh.vertex_face_count > 0) & ~mesh.is_boundary_vertex


def irregular_fraction(mesh: Mesh) -> float:
    """Fraction of the interior vertices (in a face, not on a boundary) with valence ≠ 4.

    Parameters
    ----------
    mesh : Mesh

    Returns
    -------
    float
        0.0 for a mesh with no interior vertex.

    Examples
    --------
    >>> import mr
    >>> from mr.remesh import irregular_fraction
    >>> irregular_fraction(mr.shapes.cube())  # every cube corner has valence 3
    1.0
    >>> irregular_fraction(mr.shapes.grid(4, 4))
    0.0
    """
    interior = _interior_vertices(mesh)
    if not interior.any():
        return 0.0
    return float(np.mean(mesh.valence[interior] != 4))


def irregular_floor(mesh: Mesh) -> float:
    """The fewest irregular interior vertices an all-quad mesh of ``mesh``'s topology can have,
    as a fraction of ``mesh``'s interior vertices: a floor for :func:`irregular_fraction`
    at this size.

    In a closed all-quad component ``4V − 2E = 4χ`` (``F = E/2`` in Euler's formula), that
    is ``Σ (4 − valence) = 4χ``. A vertex of valence 2 adds 2 to the sum, one of valence 3
    adds 1, so a component of Euler characteristic ``χ > 0`` has at least ``2χ`` irregular
    vertices (a sphere: 4 of valence 2, as in a pillow of two quads; ``4χ`` = 8 if every
    valence is at least 3, the corners of a cube), and one with ``χ < 0`` at least one of
    valence above 4. Open components and tori can be regular. A scan made of many small
    closed parts (a low-poly model's legs and antennae) has a floor no remesher can beat.

    Parameters
    ----------
    mesh : Mesh
        A manifold mesh (its faces need not be quads: the floor is that of a quad mesh with
        its components, closedness and Euler characteristics).

    Returns
    -------
    float
        0.0 for a mesh with no interior vertex.

    Raises
    ------
    TopologyError
        If ``mesh`` is not manifold (its components' Euler characteristics mean nothing).

    Examples
    --------
    >>> import mr
    >>> from mr.remesh import irregular_floor
    >>> irregular_floor(mr.shapes.cube())      # 4 of its 8 corners (valence 2 would do)
    0.5
    >>> irregular_floor(mr.catmull_clark(mr.shapes.cube(), 2))   # still 4, of 98
    0.04081632653061224
    >>> irregular_floor(mr.shapes.torus(8, 6)), irregular_floor(mr.shapes.grid(3, 3))
    (0.0, 0.0)
    """
    mesh.require_manifold("irregular_floor")
    interior = _interior_vertices(mesh)
    if not interior.any():
        return 0.0
    k, labels = mesh.n_components, mesh.components
    V = np.bincount(labels[mesh.vertex_face_count > 0], minlength=k)
    E = np.bincount(labels[mesh.edges[:, 0]], minlength=k)
    F = np.bincount(labels[mesh.face_indices[mesh.face_offsets[:-1]]], minlength=k)
    open_part = np.zeros(k, bool)
    open_part[labels[mesh.is_boundary_vertex]] = True
    chi = V - E + F
    need = np.where(open_part, 0, np.where(chi > 0, 2 * chi, (chi < 0).astype(np.int64)))
    return float(need.sum() / np.count_nonzero(interior))


def folded_faces(mesh: Mesh, angle: float = 120.0) -> np.ndarray:
    """(m,) bool: faces with an edge-neighbour whose normal is more than ``angle`` degrees off.

    Face normals are vector areas (for a quad: half the cross product of its diagonals).

    Parameters
    ----------
    mesh : Mesh
    angle : float, default 120

    Returns
    -------
    (m,) bool

    Examples
    --------
    >>> import mr
    >>> from mr.remesh import folded_faces
    >>> bool(folded_faces(mr.shapes.cube()).any())  # 90° between neighbours
    False
    """
    return FoldedFaces(mesh, mesh.vertices, angle).faces


class FoldedFaces:
    """:func:`folded_faces` for positions that change a few vertices at a time: after a move
    only the faces around the moved vertices and their edges are measured again (a full pass
    costs about 30 ms on 77k quads; the fitting's fold relaxation makes up to 80 of them).

    Parameters
    ----------
    mesh : Mesh
        The connectivity.
    P : (n, 3) float
        The positions to start from.
    angle : float, default 120

    Examples
    --------
    >>> import mr
    >>> cube = mr.shapes.cube()
    >>> folds = FoldedFaces(cube, cube.vertices)
    >>> P = cube.vertices.copy(); P[0] = -2 * P[0]        # a corner pushed through the cube
    >>> folds.moved(P, [0])
    >>> int(folds.faces.sum()) > 0, bool(np.array_equal(folds.faces, folded_faces(cube.with_vertices(P))))
    (True, True)
    """

    def __init__(self, mesh: Mesh, P, angle: float = 120.0):
        self.mesh = mesh
        self.normals = unit_vectors(face_vector_areas(mesh, P))
        self.edge_faces = mesh.edge_faces  # (E, 2), -1 where an edge has one face
        self.cos = np.cos(np.radians(angle))
        inner = np.flatnonzero(self.edge_faces[:, 1] >= 0)
        self.edge_bad = np.zeros(mesh.n_edges, bool)
        self.edge_bad[inner] = self._bent(inner)
        bent = self.edge_faces[inner[self.edge_bad[inner]]]
        self.count = np.bincount(bent.ravel(), minlength=mesh.n_faces)  # folded edges of every face

    def _bent(self, edges):
        """Whether the normals of the two faces of ``edges`` differ by more than the angle."""
        n1, n2 = (self.normals[self.edge_faces[edges, k]] for k in range(2))
        return np.einsum("ij,ij->i", n1, n2) < self.cos

    @property
    def faces(self) -> np.ndarray:
        """(m,) bool: the folded faces."""
        return self.count > 0

    def copy(self) -> "FoldedFaces":
        """A tracker that starts from this one's state (the topology shared)."""
        out = copy.copy(self)
        out.normals, out.edge_bad, out.count = self.normals.copy(), self.edge_bad.copy(), self.count.copy()
        return out

    def moved(self, P, vertices) -> None:
        """Measure again after ``vertices`` moved to their rows of ``P`` (n, 3)."""
        mesh = self.mesh
        faces = np.unique(slice_indices(mesh.vertex_face_incidence, np.asarray(vertices, np.int64)))
        self.normals[faces] = unit_vectors(face_vector_areas(mesh, P, faces))
        edges = np.unique(mesh.corner_edge[segment_positions(mesh.face_offsets, faces)])
        edges = edges[self.edge_faces[edges, 1] >= 0]
        new = self._bent(edges)
        delta = new.astype(np.int64) - self.edge_bad[edges]
        self.edge_bad[edges] = new
        for k in range(2):
            np.add.at(self.count, self.edge_faces[edges, k], delta)


def quad_shape(Xq, normal=None) -> np.ndarray:
    """(q,) smallest scaled Jacobian of every quad: the sine of its corner angles, signed by
    the quad's normal (its vector area, or ``normal``); 1 for a rectangle, <= 0 for a concave,
    twisted or degenerate quad.

    Parameters
    ----------
    Xq : (q, 4, 3) float
        Corner positions, in order round every quad.
    normal : (3,) or (q, 3) float, optional
        The normal to sign by (default: each quad's vector area, the cross of its diagonals).

    Returns
    -------
    (q,) float

    Examples
    --------
    >>> import numpy as np
    >>> square = np.array([[[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]], float)
    >>> dart = np.array([[[0, 0, 0], [1, 0, 0], [0.2, 0.2, 0], [0, 1, 0]]], float)
    >>> quad_shape(square).round(6).tolist(), bool(quad_shape(dart)[0] < 0)
    ([1.0], True)
    """
    Xq = np.asarray(Xq, np.float64)
    N = np.cross(Xq[:, 2] - Xq[:, 0], Xq[:, 3] - Xq[:, 1]) if normal is None else np.broadcast_to(normal, (len(Xq), 3))
    N = unit_vectors(N)
    e_next = np.roll(Xq, -1, axis=1) - Xq
    e_prev = np.roll(Xq, 1, axis=1) - Xq
    c = np.einsum("qij,qj->qi", np.cross(e_next, e_prev), N)
    lengths = np.linalg.norm(e_next, axis=-1) * np.linalg.norm(e_prev, axis=-1)
    return (c / np.maximum(lengths, 1e-300)).min(axis=1)


def fold_fraction(mesh: Mesh, angle: float = 120.0) -> float:
    """Fraction of the faces that :func:`folded_faces` flags.

    Examples
    --------
    >>> import mr
    >>> from mr.remesh import fold_fraction
    >>> fold_fraction(mr.shapes.cube())
    0.0
    """
    f = folded_faces(mesh, angle)
    return float(f.mean()) if f.size else 0.0


def folds_off_scan_folds(scan: Mesh, fine: Mesh, angle: float = 120.0) -> float:
    """Fraction of the fine faces that are folded (:func:`folded_faces`) away from the scan's
    own folds.

    A folded fine face is over a fold of the scan when its centroid's closest scan triangle
    shares a vertex with a folded scan triangle (the scan's fold, within one ring of scan
    triangles). Those are copies of the scan's sharp edges; the rest are folds the remesh
    made. The denominator is all fine faces, as in :func:`fold_fraction`, so the two compare.

    Parameters
    ----------
    scan : Mesh
        Triangle surface.
    fine : Mesh
    angle : float, default 120

    Returns
    -------
    float

    Examples
    --------
    >>> import mr
    >>> from mr.remesh.quality import folds_off_scan_folds
    >>> c = mr.shapes.cube()
    >>> folds_off_scan_folds(c.triangulate(), mr.catmull_clark(c))
    0.0
    """
    f = folded_faces(fine, angle)
    if not f.any():
        return 0.0
    tri = scan if _is_tri(scan) else scan.triangulate()
    near = np.zeros(tri.n_vertices, bool)
    near[tri.faces[folded_faces(tri, angle)].ravel()] = True
    cells, _ = closest_points(tri, fine.face_centroids()[f])
    return float(np.sum(~near[tri.faces[cells]].any(axis=1))) / f.size


def two_sided_distance(scan: Mesh, fine: Mesh) -> dict:
    """Distances between two surfaces, both ways, relative to ``scan``'s bounding-box diagonal.

    ``scan → fine``: every scan vertex to the fine surface; ``fine → scan``: every fine vertex
    and face centroid to the scan. Closest points are exact point–triangle distances (VTK's
    static cell locator on the triangulated surfaces).

    Parameters
    ----------
    scan, fine : Mesh

    Returns
    -------
    dict
        ``mean`` (the larger of the two one-sided means), ``max`` (the Hausdorff distance of
        the samples), ``scan_to_fine_mean``, ``scan_to_fine_max``, ``fine_to_scan_mean``,
        ``fine_to_scan_max``; all divided by the diagonal.

    Examples
    --------
    >>> import mr
    >>> from mr.remesh import two_sided_distance
    >>> c = mr.shapes.cube()
    >>> two_sided_distance(c, c)["max"] < 1e-12
    True
    """
    diag = scan.bbox_diagonal
    _, p = closest_points(fine.triangulate(), scan.vertices)
    d_sf = np.linalg.norm(p - scan.vertices, axis=1)
    q = np.vstack([fine.vertices, fine.face_centroids()])
    _, p = closest_points(scan.triangulate() if not _is_tri(scan) else scan, q)
    d_fs = np.linalg.norm(p - q, axis=1)
    out = dict(
        scan_to_fine_mean=float(d_sf.mean()), scan_to_fine_max=float(d_sf.max()),
        fine_to_scan_mean=float(d_fs.mean()), fine_to_scan_max=float(d_fs.max()),
    )
    out = {k: v / diag for k, v in out.items()}
    out["mean"] = max(out["scan_to_fine_mean"], out["fine_to_scan_mean"])
    out["max"] = max(out["scan_to_fine_max"], out["fine_to_scan_max"])
    return out


def _is_tri(m: Mesh) -> bool:
    return m.n_faces > 0 and m.is_uniform and int(m.face_sizes[0]) == 3


def quality(scan: Mesh, base: Mesh, fine: Mesh, *, fold_angle: float = 120.0) -> dict:
    """All of issue 15's measures in one dict: ``irregular`` (base), ``distance_mean``,
    ``distance_max`` (two-sided, relative), ``folded`` (fraction of fine faces),
    ``folded_off_scan`` (folded fine faces not over a fold of the scan,
    :func:`folds_off_scan_folds`), counts.

    Examples
    --------
    >>> import mr
    >>> from mr.remesh.quality import quality
    >>> c = mr.shapes.cube()
    >>> q = quality(c, c, mr.catmull_clark(c))
    >>> q["irregular"], q["folded"]
    (1.0, 0.0)
    """
    d = two_sided_distance(scan, fine)
    return dict(
        base_faces=int(base.n_faces), fine_faces=int(fine.n_faces),
        irregular=irregular_fraction(base), distance_mean=d["mean"], distance_max=d["max"],
        folded=fold_fraction(fine, fold_angle),
        folded_off_scan=folds_off_scan_folds(scan, fine, fold_angle),
    )


def goals_met(measures: dict) -> int:
    """How many of :data:`GOALS` the measures of :func:`quality` meet (0 … 4).

    Examples
    --------
    >>> goals_met(dict(irregular=0.57, distance_mean=0.0004, distance_max=0.0025, folded=0.0022))
    2
    """
    return sum(int(measures[name] <= most) for name, most in GOALS.items())
