"""Small meshes made in code: the cube, grids, tori and mixed-polygon patches.

Used by tests, notebooks and benchmarks as inputs whose answers are known.
"""

from __future__ import annotations

import numpy as np

from ._core.validation import check_int
from .mesh import Mesh


__all__ = ["cube", "grid", "torus", "mixed_patch", "tetrahedron"]


def cube(size: float = 2.0) -> Mesh:
    """Closed quad cube centred at the origin, outward orientation, all vertices valence 3."""
    h = size / 2
    v = np.array([[x, y, z] for x in (-h, h) for y in (-h, h) for z in (-h, h)], float)
    f = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]]
    return Mesh(v, f)


def tetrahedron() -> Mesh:
    """Closed triangle mesh (every vertex valence 3; not 2-colourable)."""
    v = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], float)
    return Mesh(v, [[0, 1, 2], [0, 3, 1], [0, 2, 3], [1, 3, 2]])


def grid(nu: int, nv: int, size=(1.0, 1.0), height=None) -> Mesh:
    """Open (nu × nv)-quad planar grid (boundary everywhere around), optional height function.

    Parameters
    ----------
    nu, nv : int
        Quads along x and y; vertices ``(nu + 1) * (nv + 1)``, row-major in y then x.
    height : callable(x, y) -> z, optional
    """
    nu, nv = check_int(nu, "nu", 1), check_int(nv, "nv", 1)
    x, y = np.meshgrid(np.linspace(0, size[0], nu + 1), np.linspace(0, size[1], nv + 1))
    z = np.zeros_like(x) if height is None else height(x, y)
    v = np.stack([x.ravel(), y.ravel(), z.ravel()], 1)
    i, j = np.meshgrid(np.arange(nu), np.arange(nv))
    a = (j * (nu + 1) + i).ravel()
    f = np.stack([a, a + 1, a + nu + 2, a + nu + 1], 1)
    return Mesh(v, f)


def torus(nu: int, nv: int, R: float = 1.0, r: float = 0.4) -> Mesh:
    """Closed (nu × nv)-quad torus grid (valence 4 everywhere; 2-colourable iff nu, nv even)."""
    # fewer than 3 quads around a ring would repeat a vertex inside a face
    nu, nv = check_int(nu, "nu", 3), check_int(nv, "nv", 3)
    u, w = np.meshgrid(np.arange(nu) * 2 * np.pi / nu, np.arange(nv) * 2 * np.pi / nv)
    v = np.stack([(R + r * np.cos(w)) * np.cos(u), (R + r * np.cos(w)) * np.sin(u), r * np.sin(w)], -1)
    i, j = np.meshgrid(np.arange(nu), np.arange(nv))
    idx = lambda i, j: (j % nv) * nu + (i % nu)  # noqa: E731
    f = np.stack([idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)], -1).reshape(-1, 4)
    return Mesh(v.reshape(-1, 3), f)


def mixed_patch() -> Mesh:
    """Open patch with a triangle, quads and a pentagon (boundary, mixed face sizes)."""
    v = np.array(
        [[0, 0, 0], [1, 0, 0.1], [2, 0, 0], [0, 1, 0.2], [1, 1, 0.3], [2, 1, 0.1],
         [0.5, 2, 0], [1.5, 2.2, 0.2], [3, 0.5, 0.3], [3, 1.6, 0]], float)
    f = [[0, 1, 4, 3], [1, 2, 5, 4], [3, 4, 6], [4, 5, 9, 7, 6], [2, 8, 9, 5]]
    return Mesh(v, f)
