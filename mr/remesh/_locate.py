"""Where lines meet a triangle surface, for many lines at once (vectorized).

VTK casts one line per call (``vtkOBBTree.IntersectWithLine``, a Python loop over the
vertices of a fine mesh). :class:`TriangleLocator` casts all of them with numpy: candidate
triangles come from ``scipy.spatial.cKDTree`` queries of the triangle centroids at points
spaced along each segment, and every candidate is tested with the Möller–Trumbore
line–triangle intersection.
"""

from __future__ import annotations

import numpy as np

from ..geometry import unit_vectors

__all__ = ["TriangleLocator"]


def _dot(a, b):
    return np.einsum("ij,ij->i", a, b)


class TriangleLocator:
    """Line casts on a fixed triangle surface.

    Parameters
    ----------
    vertices : (n, 3) float
    triangles : (m, 3) int

    Examples
    --------
    >>> import mr
    >>> from mr.remesh._locate import TriangleLocator
    >>> c = mr.shapes.cube().triangulate()
    >>> cells, X, s = TriangleLocator(c.vertices, c.faces).cast([[0.2, 0.1, 0.5]], [[0, 0, 1.0]], 1.0)
    >>> X.round(6).tolist(), s.round(6).tolist()
    ([[0.2, 0.1, 1.0]], [0.5])
    """

    #: Nearest centroids per sample point of a segment, and the most samples per segment.
    K, SAMPLES = 6, 9
    #: Segments handled at once (bounds the candidate arrays).
    CHUNK = 20_000

    def __init__(self, vertices, triangles):
        from scipy.spatial import cKDTree

        V = np.asarray(vertices, np.float64)
        T = np.asarray(triangles, np.int64).reshape(-1, 3)
        self.A, self.B, self.C = V[T[:, 0]], V[T[:, 1]], V[T[:, 2]]
        cen = (self.A + self.B + self.C) / 3.0
        R = np.sqrt(np.max(np.stack([((X - cen) ** 2).sum(1) for X in (self.A, self.B, self.C)]), axis=0))
        N = np.cross(self.B - self.A, self.C - self.A)
        self.N = unit_vectors(N)
        self._tree = cKDTree(cen)
        # samples this far apart along a segment have every hit triangle of median size among
        # the nearest centroids of some sample
        self._spacing = 2.0 * max(float(np.median(R)), 1e-300) if len(T) else 1.0
        self.n_triangles = len(T)

    def _candidates(self, O, U, reach):
        """(segment, triangle) pairs: the nearest centroids of points spaced along each
        segment. Not exhaustive: a hit on a triangle much larger than its neighbours can be
        missed (the segment then counts as a miss)."""
        n = len(O)
        r = float(reach.max()) if n else 0.0
        m = int(np.clip(np.ceil(2 * r / self._spacing) + 1, 2, self.SAMPLES))
        s = np.linspace(-1.0, 1.0, m)
        X = O[:, None, :] + (s[None, :, None] * reach[:, None, None]) * U[:, None, :]
        k = min(self.K, self.n_triangles)
        _, nn = self._tree.query(X.reshape(-1, 3), k=k)
        nn = np.sort(nn.reshape(n, m * k), axis=1)
        keep = np.ones(nn.shape, bool)
        keep[:, 1:] = nn[:, 1:] != nn[:, :-1]  # each triangle once per segment
        q = np.broadcast_to(np.arange(n)[:, None], nn.shape)
        return q[keep], nn[keep]

    def cast(self, origins, directions, reach, *, facing=None):
        """Hits nearest to the origins of the segments ``origins + s * directions``, ``|s| <= reach``.

        Parameters
        ----------
        origins, directions : (p, 3) array_like of float
            Directions need not be unit length.
        reach : float or (p,) float
            Largest ``|s|``, in units of each direction's length.
        facing : float or None
            If given, only triangles whose unit normal has a dot product with the unit
            direction above this value count (0: the side the direction points out of, not
            the back of a thin sheet).

        Returns
        -------
        cells : (p,) int
            Hit triangle, -1 where the segment misses.
        points : (p, 3) float
            Hit points (the origin where there is no hit).
        s : (p,) float
            Line parameter of the hit (``inf`` where none).
        """
        O = np.asarray(origins, np.float64).reshape(-1, 3)
        D = np.asarray(directions, np.float64).reshape(-1, 3)
        L = np.maximum(np.linalg.norm(D, axis=1), 1e-300)
        dist = np.broadcast_to(np.asarray(reach, np.float64), (len(O),)) * L
        U = D / L[:, None]
        cells = np.full(len(O), -1, np.int64)
        along = np.full(len(O), np.inf)  # signed distance along U
        if self.n_triangles == 0:
            return cells, O.copy(), along
        for s0 in range(0, len(O), self.CHUNK):
            sl = slice(s0, s0 + self.CHUNK)
            Q, W, r = O[sl], U[sl], dist[sl]
            q, t = self._candidates(Q, W, r)
            u = W[q]
            e1, e2 = self.B[t] - self.A[t], self.C[t] - self.A[t]
            pv = np.cross(u, e2)
            det = _dot(e1, pv)
            with np.errstate(divide="ignore", invalid="ignore"):
                inv = 1.0 / det
                tv = Q[q] - self.A[t]
                bu = _dot(tv, pv) * inv
                qv = np.cross(tv, e1)
                bv = _dot(u, qv) * inv
                sv = _dot(e2, qv) * inv
                ok = (np.abs(det) > 1e-300) & (bu >= 0) & (bv >= 0) & (bu + bv <= 1) & (np.abs(sv) <= r[q])
            if facing is not None:
                ok &= _dot(self.N[t], u) > facing
            q, t, sv = q[ok], t[ok], sv[ok]
            if q.size == 0:
                continue
            order = np.lexsort((np.abs(sv), q))  # per segment, the hit nearest the origin first
            first = order[np.r_[True, q[order][1:] != q[order][:-1]]]
            cells[s0 + q[first]] = t[first]
            along[s0 + q[first]] = sv[first]
        hit = cells >= 0
        points = O.copy()
        points[hit] = O[hit] + along[hit, None] * U[hit]
        s = np.full(len(O), np.inf)
        s[hit] = along[hit] / L[hit]
        return cells, points, s
