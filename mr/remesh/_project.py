"""Closest points on surfaces and polylines, and feature edges (dihedral angle)."""

from __future__ import annotations

import numpy as np

from .._core.validation import as_points, check_mesh
from ..errors import ParameterError
from ..mesh import Mesh

__all__ = ["closest_points", "closest_on_lines", "feature_edges", "maybe_far"]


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
    # the same PolyData every time: pyvista keeps its cell locator with it (a 56k-triangle
    # scan: 10 ms to convert and build, asked about 30 times by one semi_regular call)
    pd = surface.derived_from_positions("pyvista", Mesh.to_pyvista)
    cells, closest = pd.find_closest_cell(pts, return_closest_point=True)
    return np.asarray(cells, np.int64).reshape(-1), np.asarray(closest, np.float64).reshape(-1, 3)


def closest_on_lines(vertices, edges, points, *, return_segments: bool = False):
    """Closest points on a set of segments ``vertices[edges]`` (VTK line cells).

    Parameters
    ----------
    vertices : (n, 3) float
    edges : (k, 2) int
        Segments; k ≥ 1.
    points : (p, 3) float
    return_segments : bool, default False
        Also return the index of the closest segment of every point.

    Returns
    -------
    (p, 3) float, or ((p, 3) float, (p,) int) with ``return_segments``

    Examples
    --------
    >>> import numpy as np
    >>> from mr.remesh import closest_on_lines
    >>> closest_on_lines(np.eye(3), [[0, 1]], [[1.0, 1.0, 0.0]]).tolist()
    [[0.5, 0.5, 0.0]]
    """
    import pyvista as pv

    edges = np.asarray(edges, np.int64).reshape(-1, 2)
    pts = np.asarray(points, np.float64).reshape(-1, 3)
    if pts.shape[0] == 0:
        return (np.zeros((0, 3)), np.zeros(0, np.int64)) if return_segments else np.zeros((0, 3))
    lines = pv.PolyData(np.asarray(vertices, np.float64), lines=np.insert(edges, 0, 2, axis=1).ravel())
    cells, closest = lines.find_closest_cell(pts, return_closest_point=True)
    closest = np.asarray(closest, np.float64).reshape(-1, 3)
    if return_segments:
        return closest, np.asarray(cells, np.int64).reshape(-1)
    return closest


def feature_edges(mesh: Mesh, angle: float) -> np.ndarray:
    """Interior edges whose two faces' normals differ by more than ``angle`` degrees.

    Parameters
    ----------
    mesh : Mesh
        Manifold mesh.
    angle : float
        Dihedral threshold in degrees (the angle between the face normals: 0 flat, 90 a cube
        edge).

    Returns
    -------
    (k,) int
        Indices into ``mesh.edges``.

    Examples
    --------
    >>> import mr
    >>> from mr.remesh import feature_edges
    >>> feature_edges(mr.shapes.cube(), 45.0).size  # all 12 cube edges
    12
    """
    from ..creases import dihedral_angles  # the one home of the dihedral angle

    return np.flatnonzero(dihedral_angles(mesh) > angle)


def maybe_far(surface: Mesh, points, radius: float) -> np.ndarray:
    """Indices of the points that may be farther than ``radius`` from ``surface``.

    Every other point is within ``radius`` of a point on the (fan-triangulated) surface — a
    vertex, an edge midpoint or a triangle centroid — so it is certainly near. A k-d tree
    query of those samples is much cheaper than exact closest points (VTK's locator answers
    one point per call), which the caller then needs for the returned points only.

    Parameters
    ----------
    surface : Mesh
    points : (p, 3) float
    radius : float

    Returns
    -------
    (k,) int

    Examples
    --------
    >>> import mr
    >>> from mr.remesh._project import maybe_far
    >>> maybe_far(mr.shapes.cube(), [[0.0, 0.0, 1.0], [0.0, 0.0, 3.0]], 0.5).tolist()
    [1]
    """
    from scipy.spatial import cKDTree

    pts = np.asarray(points, np.float64).reshape(-1, 3)
    if pts.shape[0] == 0:
        return np.zeros(0, np.int64)
    X = surface.vertices
    E = surface.edges
    tri = surface.triangulate()
    samples = np.vstack([X, 0.5 * (X[E[:, 0]] + X[E[:, 1]]), X[tri.faces].mean(axis=1)])
    d, _ = cKDTree(samples).query(pts, distance_upper_bound=radius)
    return np.flatnonzero(~np.isfinite(d))
