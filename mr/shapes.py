"""Small meshes made in code: the cube, grids, tori and mixed-polygon patches.

Used by tests, notebooks and benchmarks as inputs whose answers are known.
"""

from __future__ import annotations

import numpy as np

from ._core.validation import as_vector, check_int, check_real
from .errors import ParameterError
from .mesh import Mesh


__all__ = ["cube", "grid", "torus", "mixed_patch", "tetrahedron"]


def cube(size: float = 2.0) -> Mesh:
    """Closed quad cube centred at the origin, outward orientation, all vertices valence 3.

    Parameters
    ----------
    size : float > 0, default 2.0
        Edge length (the default cube spans [-1, 1]³).

    Returns
    -------
    Mesh
        8 vertices, 6 quads.

    Examples
    --------
    >>> from mr import shapes
    >>> c = shapes.cube()
    >>> c.n_vertices, c.n_faces, c.valence.tolist() == [3] * 8, c.euler_characteristic
    (8, 6, True, 2)
    """
    h = check_real(size, "size", low=0.0, low_open=True) / 2
    v = np.array([[x, y, z] for x in (-h, h) for y in (-h, h) for z in (-h, h)], float)
    f = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]]
    return Mesh(v, f)


def tetrahedron() -> Mesh:
    """Closed triangle mesh (every vertex valence 3; not 2-colourable).

    Returns
    -------
    Mesh
        4 vertices, 4 triangles.

    Examples
    --------
    >>> from mr import shapes
    >>> t = shapes.tetrahedron()
    >>> t.n_edges, t.is_closed, t.is_consistently_oriented
    (6, True, True)
    """
    v = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], float)
    return Mesh(v, [[0, 1, 2], [0, 3, 1], [0, 2, 3], [1, 3, 2]])


def grid(nu: int, nv: int, size=(1.0, 1.0), height=None) -> Mesh:
    """Open (nu × nv)-quad planar grid (boundary everywhere around), optional height function.

    Parameters
    ----------
    nu, nv : int >= 1
        Quads along x and y; vertices ``(nu + 1) * (nv + 1)``, row-major in y then x.
    size : (float, float), default (1.0, 1.0)
        Extent along x and y.
    height : callable(x, y) -> z, optional
        Heights on the (nv + 1, nu + 1) arrays of x and y (default: flat, z = 0).

    Returns
    -------
    Mesh

    Examples
    --------
    >>> from mr import shapes
    >>> g = shapes.grid(3, 2, height=lambda x, y: x * y)
    >>> g.n_vertices, g.n_faces, g.boundary_edges.size, float(g.vertices[-1, 2])
    (12, 6, 10, 1.0)
    """
    nu, nv = check_int(nu, "nu", 1), check_int(nv, "nv", 1)
    sx, sy = as_vector(size, "size", 2)
    x, y = np.meshgrid(np.linspace(0, sx, nu + 1), np.linspace(0, sy, nv + 1))
    if height is not None and not callable(height):
        raise ParameterError(f"height must be a function of (x, y) arrays, got {type(height).__name__}")
    z = np.zeros_like(x) if height is None else np.broadcast_to(height(x, y), x.shape)
    v = np.stack([x.ravel(), y.ravel(), np.ravel(z)], 1)
    i, j = np.meshgrid(np.arange(nu), np.arange(nv))
    a = (j * (nu + 1) + i).ravel()
    f = np.stack([a, a + 1, a + nu + 2, a + nu + 1], 1)
    return Mesh(v, f)


def torus(nu: int, nv: int, R: float = 1.0, r: float = 0.4) -> Mesh:
    """Closed (nu × nv)-quad torus grid (valence 4 everywhere; 2-colourable iff nu, nv even).

    Parameters
    ----------
    nu, nv : int >= 3
        Quads around the big and the small circle (fewer than 3 would repeat a vertex in a face).
    R, r : float
        Radii of the big and the small circle.

    Returns
    -------
    Mesh

    Examples
    --------
    >>> from mr import shapes
    >>> t = shapes.torus(4, 3)
    >>> t.n_faces, t.euler_characteristic, set(t.valence.tolist())
    (12, 0, {4})
    """
    nu, nv = check_int(nu, "nu", 3), check_int(nv, "nv", 3)
    R, r = check_real(R, "R"), check_real(r, "r")
    u, w = np.meshgrid(np.arange(nu) * 2 * np.pi / nu, np.arange(nv) * 2 * np.pi / nv)
    v = np.stack([(R + r * np.cos(w)) * np.cos(u), (R + r * np.cos(w)) * np.sin(u), r * np.sin(w)], -1)
    i, j = np.meshgrid(np.arange(nu), np.arange(nv))
    idx = lambda i, j: (j % nv) * nu + (i % nu)  # noqa: E731
    f = np.stack([idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)], -1).reshape(-1, 4)
    return Mesh(v.reshape(-1, 3), f)


def mixed_patch() -> Mesh:
    """Open patch with a triangle, quads and a pentagon (boundary, mixed face sizes).

    Returns
    -------
    Mesh
        10 vertices; faces of sizes 4, 4, 3, 5, 4 (``faces`` raises: use ``face_list()``).

    Examples
    --------
    >>> from mr import shapes
    >>> p = shapes.mixed_patch()
    >>> p.face_sizes.tolist(), p.is_closed
    ([4, 4, 3, 5, 4], False)
    """
    v = np.array(
        [[0, 0, 0], [1, 0, 0.1], [2, 0, 0], [0, 1, 0.2], [1, 1, 0.3], [2, 1, 0.1],
         [0.5, 2, 0], [1.5, 2.2, 0.2], [3, 0.5, 0.3], [3, 1.6, 0]], float)
    f = [[0, 1, 4, 3], [1, 2, 5, 4], [3, 4, 6], [4, 5, 9, 7, 6], [2, 8, 9, 5]]
    return Mesh(v, f)
