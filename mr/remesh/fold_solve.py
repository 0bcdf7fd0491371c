"""Folds of a quad mesh opened by a small nonlinear least-squares solve.

Smoothing opens a fold by averaging; it cannot open one that the mesh's connectivity makes: a
wing tip one or two fine faces across, or a knife edge whose fine copy is folded across the
crease (pyvista's airplane, whose wings and tail turn by up to 164°). There, the neighbours of
the fold have to move *unevenly*: a narrow row of faces next to a knife edge rounds it in
three turns of about a third each, which no average finds.

:func:`open_folds` solves for the positions of a few vertices at once by
``scipy.optimize.least_squares`` (trust-region reflective, exact sparse Jacobian). Its
residuals are

* a hinge per edge between two of the faces around those vertices,
  ``HINGE_WEIGHT · max(0, cos(target) − n₁·n₂)``, with n the unit normals of the faces' vector
  areas (for a quad the cross product of its diagonals, as in
  :func:`mr.geometry.face_vector_areas`): zero unless the two faces turn by more than
  ``target``;
* a hinge per corner of those faces, the same with the corner's normal (the cross product of
  its two edges) against its face's and ``corner_target``: a fold opened by making a quad
  concave (a corner's normal against its face's) is no repair;
* and ``weight / h · (x − x₀)`` per coordinate, which keeps every vertex near where it was
  (h: a typical edge length).

Every normal is a cross product of two differences of positions, ``(p_b − p_a) × (p_d − p_c)``,
so one gradient serves both hinges.

What the solve may move, and whether its result is kept (distances to the scan), is the
caller's: :func:`mr.remesh.unfold.unfold` solves each cluster of the folds its smoothing
left and keeps the solutions within its distance budget.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ..geometry import cross_rows

__all__ = ["HINGE_WEIGHT", "open_folds"]

#: Weight of a hinge residual against the stay-near residuals (scaled by 1/h).
HINGE_WEIGHT = 10.0

#: Length (over h²) below which a cross product counts as degenerate: its length is raised to
#: this, so a collapsed face's gradient stays finite.
DEGENERATE = 1e-6


def _crosses(P, ends, floor: float = 1e-300):
    """Unit normals (m, 3), lengths (m,) and the factors u = p_b − p_a, w = p_d − p_c (m, 3) of
    the cross products ``u × w``, ``ends`` (m, 4) = (a, b, c, d); lengths below ``floor`` are
    raised to it (a degenerate face's normal is short, not infinite)."""
    u = P[ends[:, 1]] - P[ends[:, 0]]
    w = P[ends[:, 3]] - P[ends[:, 2]]
    a = cross_rows(u, w)
    length = np.maximum(np.linalg.norm(a, axis=1), floor)
    return a / length[:, None], length, u, w


def _cross_ends(quads):
    """(5k, 4) ``ends`` for :func:`_crosses`: the k faces' diagonals (p₂ − p₀) × (p₃ − p₁), then
    every face's corners in order, (p_next − p) × (p_prev − p)."""
    k = quads.shape[0]
    faces = quads[:, [0, 2, 1, 3]]
    corners = np.stack([quads, np.roll(quads, -1, axis=1), quads, np.roll(quads, 1, axis=1)], axis=-1)
    return np.vstack([faces, corners.reshape(4 * k, 4)])


def open_folds(P, quads, hinges, free, *, target: float = 100.0, corner_target: float = 75.0,
               weight: float = 0.3, h: float = 1.0, max_nfev: int = 100) -> np.ndarray:
    """New positions of the ``free`` vertices that open the hinges wider than ``target``.

    Parameters
    ----------
    P : (n, 3) float
        Positions; the vertices not in ``free`` stay.
    quads : (k, 4) int
        The faces whose normals the hinges compare (every face of a hinge).
    hinges : (e, 2) int
        Pairs of rows of ``quads`` that share an edge.
    free : (f,) int
        Vertices to solve for (vertices of ``quads``).
    target : float, default 100
        Largest turn between the normals of a hinge's faces (degrees) that costs nothing.
    corner_target : float, default 75
        Largest turn between a corner's normal and its face's that costs nothing (a concave
        corner turns by more than 90°).
    weight : float, default 0.3
        Weight of the stay-near residuals (per coordinate, divided by ``h``) against the hinges'
        ``HINGE_WEIGHT``.
    h : float, default 1
        A typical edge length: the scale of the moves.
    max_nfev : int, default 100
        Most residual evaluations of the solve.

    Returns
    -------
    (f, 3) float
        Positions of ``free`` (their rows of ``P`` where nothing needs to move).

    Examples
    --------
    Two quads folded onto each other along their shared edge open up:

    >>> import numpy as np
    >>> P = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.2, 0, 0.05], [0.2, 1, 0.05]])
    >>> quads = np.array([[0, 1, 2, 3], [1, 4, 5, 2]])    # the second folded back over the first
    >>> X = open_folds(P, quads, [[0, 1]], [4, 5])
    >>> Q = P.copy(); Q[[4, 5]] = X
    >>> n = _crosses(Q, _cross_ends(quads))[0]
    >>> bool(n[0] @ n[1] > np.cos(np.radians(120)))
    True
    """
    P = np.asarray(P, np.float64)
    quads = np.asarray(quads, np.int64).reshape(-1, 4)
    hinges = np.asarray(hinges, np.int64).reshape(-1, 2)
    free = np.asarray(free, np.int64).ravel()
    x0 = P[free].ravel()
    column = np.full(P.shape[0], -1, np.int64)
    column[free] = np.arange(free.size)
    ends = _cross_ends(quads)
    k = quads.shape[0]
    # pairs of cross products and the cosine each must reach: face against face across every
    # hinge, then every corner against its face
    pairs = np.vstack([hinges, np.stack([k + np.arange(4 * k), np.repeat(np.arange(k), 4)], axis=1)])
    cos = np.concatenate([np.full(hinges.shape[0], np.cos(np.radians(target))),
                          np.full(4 * k, np.cos(np.radians(corner_target)))])
    stay = weight / h
    floor = DEGENERATE * h * h
    i1, i2 = pairs[:, 0], pairs[:, 1]

    def positions(x):
        Q = P.copy()
        Q[free] = x.reshape(-1, 3)
        return Q

    last = {}

    def crosses_and_dots(x):
        # least_squares asks for the residuals and then the Jacobian at the same x: one evaluation
        if last.get("x") is None or not np.array_equal(last["x"], x):
            crosses = _crosses(positions(x), ends, floor)
            n = crosses[0]
            last.update(x=x.copy(), crosses=crosses, dots=np.einsum("ij,ij->i", n[i1], n[i2]))
        return last["crosses"], last["dots"]

    def residuals(x):
        dots = crosses_and_dots(x)[1]
        return np.concatenate([HINGE_WEIGHT * np.maximum(0.0, cos - dots), stay * (x - x0)])

    def jacobian(x):
        (n, length, u, w), dots = crosses_and_dots(x)
        # (a cross product raised to the floor has no gradient of the normal's form: its rows
        # are left out, a degenerate face is not what the solve steers by)
        sound = (length[i1] > floor) & (length[i2] > floor)
        active = np.flatnonzero((cos - dots > 0) & sound)
        rows, cols, vals = [], [], []
        for me, other in ((i1, i2), (i2, i1)):
            f, g = me[active], other[active]
            # d(n_f · n_g)/d a_f = (n_g − n_f (n_f · n_g)) / |a_f|, and a_f = u × w
            v = (n[g] - n[f] * dots[active, None]) / length[f, None]
            gu = cross_rows(w[f], v)   # d(v · a)/du
            gw = cross_rows(v, u[f])   # d(v · a)/dw
            for end, grad in ((1, gu), (0, -gu), (3, gw), (2, -gw)):
                col = column[ends[f, end]]
                ok = col >= 0
                rows.append(np.repeat(active[ok], 3))
                cols.append((3 * col[ok, None] + np.arange(3)).ravel())
                vals.append((-HINGE_WEIGHT * grad[ok]).ravel())  # the residual is cos − n_f · n_g
        m = pairs.shape[0]
        rows.append(m + np.arange(x0.size))
        cols.append(np.arange(x0.size))
        vals.append(np.full(x0.size, stay))
        # (duplicate entries, a corner's vertex at both ends of its factors, are summed)
        return sp.csr_array((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                            shape=(m + x0.size, x0.size))

    from scipy.optimize import least_squares

    if free.size == 0 or not np.any(residuals(x0)[:pairs.shape[0]] > 0):
        return P[free].copy()
    try:
        result = least_squares(residuals, x0, jac=jacobian, method="trf", max_nfev=max_nfev,
                               tr_solver="lsmr", x_scale=h, ftol=1e-4)
    except (ValueError, np.linalg.LinAlgError):  # a solve that breaks down moves nothing
        return P[free].copy()
    if not np.all(np.isfinite(result.x)):
        return P[free].copy()
    return result.x.reshape(-1, 3)
