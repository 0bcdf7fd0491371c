"""The paper's figures, regenerated from the library (shared by the notebooks and ``mr figures``).

Sadeghi & Samavati, "Local Fairing with Local Inverse" (GI 2013). One function per figure,
``fig_<name>(path, ...) -> Path``, each writing one small PNG (at most 1200 × 500 pixels) to
``path`` (a str or Path; its folder is created) and returning ``path``:

=====================  ================================================================
function               what it shows
=====================  ================================================================
fig_matrices           Eqs. 5–8 and 16 as spy plots, with their inverses (dense vs banded)
fig_chasing_game       Figure 2: the chasing game ``S_c`` (Eq. 7) on a curve with sharp corners
fig_corner_cutting     Figures 3–6: the atoms F1, F2, F1·F2 (Eq. 8) and S1 (Eq. 14) on a polygon
fig_three_S            Figure 7: three applications of ``S`` (Eq. 16) on a coarse curve
fig_subdivision        Figure 8: duplication + 3×S, three levels, next to the cubic B-spline
fig_local_effect       Figure 14: one level of duplication + 1×S cuts a corner inside itself
fig_turning_angles     Appendix A, measured: turning angles → 0 (G¹), line speed not uniform
fig_terrain            Figure 9: a 53 × 53 terrain and two steps of the interpolating ``S``
fig_red_green          Figure 11: red/green fairing of a Catmull–Clark quad mesh (bunny)
fig_labelling          Figure 10: Eq. 17/18 at one vertex, and the red/green labelling behind them
fig_adaptive           Figure 12: adaptive fairing of a coarse triangle mesh and its inverse
fig_filters            Figure 1: multiresolution filters, Laplacian (dense) vs local fairing
fig_detail_side        Figure 1, detail side: B = T·B̃, Q = Q̃·T⁻¹ and the details' energy
fig_surface_filters    Figure 1 on a surface: one Catmull–Clark level of the bunny, trial vs S
fig_figure13           Figure 13: the editing pipeline a–f on the semi-regular bunny
=====================  ================================================================

:func:`write_all` writes all of them into a folder (about 10–20 s). Figure 13's pipeline is
:func:`mr.editor.figure13` (what ``mr demo`` runs); this module only draws it. Curves and
matrices are drawn with matplotlib's Agg canvas (no pyplot state, no display); meshes with
pyvista off screen through :func:`mr.render.render_panels`. Every figure is computed from ``mr`` (nothing is pasted), so a figure that looks wrong
points at a bug in the library.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from ._core.files import output_folder
from .render import render_panels

__all__ = [
    "FIGURES",
    "write_all",
    "fig_matrices",
    "fig_creases",
    "crease_bases",
    "fig_chasing_game",
    "fig_corner_cutting",
    "fig_three_S",
    "fig_subdivision",
    "fig_local_effect",
    "fig_turning_angles",
    "fig_terrain",
    "fig_red_green",
    "fig_labelling",
    "fig_adaptive",
    "fig_filters",
    "fig_detail_side",
    "fig_surface_filters",
    "fig_figure13",
    "sharp_curve",
    "coarse_curve",
    "terrain",
    "matrix_gallery",
    "faired_terrains",
    "red_green_data",
    "adaptive_data",
    "filter_banks",
    "labelling_data",
    "detail_side_data",
    "surface_filter_data",
]

DPI = 100
_GREY = "#9a9a9a"
_BLUE = "#1f4e9c"
_RED = "#c0392b"
_GREEN = "#1e8449"


# --------------------------------------------------------------------------------- helpers --

def _figure(width, height):
    """A matplotlib Figure on the Agg canvas (inches at DPI = 100: 12 × 5 is 1200 × 500 px)."""
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), dpi=DPI, layout="constrained")


def _save(fig, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    return path


def _closed(x):
    """Append the first point, for drawing a closed polygon."""
    return np.vstack([x, x[:1]])


def _curve_axes(ax, title):
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title, fontsize=10)


def sharp_curve(per_edge: int = 6) -> np.ndarray:
    """A closed five-pointed star with ``per_edge`` points on every edge (Figure 2's sharp curve).

    Returns
    -------
    (10 · per_edge, 2) float

    Examples
    --------
    >>> sharp_curve(6).shape
    (60, 2)
    """
    t = np.arange(10) * (2 * np.pi / 10) + np.pi / 2
    r = np.where(np.arange(10) % 2 == 0, 1.0, 0.42)
    corners = np.column_stack([r * np.cos(t), r * np.sin(t)])
    s = np.arange(per_edge)[:, None, None] / per_edge  # (per_edge, 1, 1)
    nxt = np.roll(corners, -1, axis=0)
    pts = corners[None] * (1 - s) + nxt[None] * s      # (per_edge, 10, 2)
    return pts.transpose(1, 0, 2).reshape(-1, 2)


def coarse_curve() -> np.ndarray:
    """A closed coarse control polygon with 10 points (Figures 7, 8): convex and concave corners.

    Returns
    -------
    (10, 2) float

    Examples
    --------
    >>> coarse_curve().shape
    (10, 2)
    """
    return np.array([[0.0, 0.0], [2.0, 0.2], [3.0, 1.5], [2.2, 2.3], [3.0, 3.5],
                     [1.6, 4.0], [0.5, 3.0], [-0.6, 3.6], [-1.2, 2.2], [-0.3, 1.3]])


def terrain(n: int = 53, seed: int = 3) -> np.ndarray:
    """A deterministic synthetic ``n × n`` coarse terrain (Figure 9's input): rough fractal noise.

    Spectral synthesis with amplitude ``1/f^1.2`` (a typical terrain spectrum) plus two ridges,
    so the coarse grid has both large hills and cell-to-cell roughness for S to remove. The
    paper's own terrain is not available; this one is generated, not measured.

    Returns
    -------
    (n, n) float
        Heights in roughly ``[-1, 1]`` on a unit-spaced grid.

    Examples
    --------
    >>> Z = terrain(21)
    >>> Z.shape, bool(np.abs(Z).max() <= 1.0)
    ((21, 21), True)
    """
    rng = np.random.default_rng(seed)
    f = np.fft.fftfreq(n)[:, None] ** 2 + np.fft.fftfreq(n)[None, :] ** 2
    f[0, 0] = 1.0
    amp = f ** (-0.6)
    amp[0, 0] = 0.0
    phase = rng.uniform(0, 2 * np.pi, size=(n, n))
    z = np.real(np.fft.ifft2(amp * np.exp(1j * phase)))
    u, v = np.meshgrid(np.linspace(-1, 1, n), np.linspace(-1, 1, n), indexing="ij")
    ridge = np.exp(-((u - 0.3 * v - 0.2) ** 2) / 0.02) + 0.6 * np.exp(-((v + 0.5) ** 2) / 0.03)
    z = z / np.abs(z).max() + 0.8 * ridge
    return z / np.abs(z).max()


# ---------------------------------------------------------------------------------- curves --

def _spy(ax, A, title, tol=1e-12):
    """Non-zero pattern of a (small, dense-able) matrix, with its fill in the title."""
    D = A.toarray() if sp.issparse(A) else np.asarray(A)
    mask = np.abs(D) > tol * np.abs(D).max()
    ax.imshow(mask, cmap="Greys", interpolation="nearest", vmin=0, vmax=1.4)
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(f"{title}\n{100 * mask.mean():.0f}% non-zero", fontsize=9)


def matrix_gallery(n: int = 22):
    """The matrices of §3–4 at size n and their inverses, for :func:`fig_matrices`.

    Parameters
    ----------
    n : int
        Even and not a multiple of 4 (there the periodic ``S_l`` is invertible, so removing
        one entry, as §3.1 suggests, gives a proper inverse; see
        :func:`mr.curves.laplacian_smoothing_matrix`).

    Returns
    -------
    list of (name, A, A_inverse)
        Dense inverses for the classical matrices (computed with ``numpy.linalg.inv``) and the
        closed-form banded inverses for ``F1 F2`` and ``S``.

    Examples
    --------
    >>> [name for name, _, _ in matrix_gallery(22)][-1]
    'S = S1·S2 (Eq. 16)'
    """
    from . import curves

    K = curves.laplacian_operator(n).toarray()
    K_anchor = K.copy()
    K_anchor[0] = 0.0
    K_anchor[0, 0] = 1.0  # one anchor point: the usual fix of the singular Laplacian (§2)
    Sl = curves.laplacian_smoothing_matrix(n).toarray()
    Sl[0, n - 1] = 0.0    # §3.1: "replacing one of the 1/2 entries with 0"
    Sc = curves.chasing_game_matrix(n, closed=False).toarray()  # §3.2: corner entry removed
    F1, F2 = curves.corner_cutting_atoms(n)
    Ainv = np.array([[2.0, -1.0], [0.0, 1.0]])  # block inverse of [[1/2, 1/2], [0, 1]]
    G1, G2 = curves.block_diagonal_factors(Ainv, Ainv, n)
    S = curves.fairing_matrix(n, 0.25)
    return [
        ("K anchored (Eq. 5)", K_anchor, np.linalg.inv(K_anchor)),
        ("S_l, one ½ removed (Eq. 6)", Sl, np.linalg.inv(Sl)),
        ("S_c, corner removed (Eq. 7)", Sc, np.linalg.inv(Sc)),
        ("F1·F2 (Eq. 8)", F1 @ F2, G2 @ G1),
        ("S = S1·S2 (Eq. 16)", S, curves.fairing_inverse(n, 0.25)),
    ]


def fig_matrices(path, n: int = 22) -> Path:
    """Spy plots of Eqs. 5–8 and 16 (top) and their inverses (bottom): dense versus banded.

    Parameters
    ----------
    path : str or Path
    n : int
        Matrix size (even, not a multiple of 4; see :func:`matrix_gallery`).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> fig_matrices(pathlib.Path(tempfile.mkdtemp()) / "matrices.png").suffix
    '.png'
    """
    gallery = matrix_gallery(n)
    fig = _figure(12, 5)
    axes = fig.subplots(2, len(gallery))
    for j, (name, A, Ai) in enumerate(gallery):
        _spy(axes[0, j], A, name)
        _spy(axes[1, j], Ai, "inverse")
    fig.suptitle(f"Smoothing matrices (n = {n}) and their inverses: only products of "
                 "block factors (F1·F2, S1·S2) keep a banded inverse", fontsize=11)
    return _save(fig, path)


def fig_chasing_game(path, iterations=(1, 4, 16)) -> Path:
    """Figure 2: the chasing game ``S_c`` (Eq. 7) applied to a curve with sharp corners.

    Parameters
    ----------
    path : str or Path
    iterations : sequence of int
        Numbers of applications of ``S_c`` shown, one panel each.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> fig_chasing_game(pathlib.Path(tempfile.mkdtemp()) / "chasing_game.png").suffix
    '.png'
    """
    from . import curves

    x = sharp_curve()
    Sc = curves.chasing_game_matrix(x.shape[0])
    fig = _figure(12, 4)
    axes = fig.subplots(1, len(iterations) + 1)
    ys = [x]
    for k in iterations:
        y = x
        for _ in range(k):
            y = Sc @ y
        ys.append(y)
    titles = ["sharp curve"] + [f"{k}× S_c" for k in iterations]
    for ax, y, t in zip(axes, ys, titles):
        ax.plot(*_closed(x).T, color=_GREY, lw=1)
        ax.plot(*_closed(y).T, color=_BLUE, lw=1.5, marker="o", ms=2.5)
        _curve_axes(ax, t)
    fig.suptitle("Figure 2 — chasing game: each point moves to the midpoint with the next one "
                 "(smooths, shrinks, drifts along the curve)", fontsize=11)
    return _save(fig, path)


def _atom_panel(ax, x, y, moved, title):
    ax.plot(*_closed(x).T, color=_GREY, lw=1, ls="--")
    ax.plot(*_closed(y).T, color=_BLUE, lw=1.6)
    fixed = ~moved
    ax.plot(*y[fixed].T, "o", color="black", ms=5, label="fixed")
    ax.plot(*y[moved].T, "o", mfc="white", mec=_RED, ms=5, mew=1.5, label="moved")
    for i in np.flatnonzero(moved):
        ax.annotate("", xy=y[i], xytext=x[i],
                    arrowprops=dict(arrowstyle="->", color=_RED, lw=0.8))
    _curve_axes(ax, title)


def fig_corner_cutting(path) -> Path:
    """Figures 3–6: the action of F1, F2 (Eq. 8), F1·F2 and S1 (Eq. 14) on a polygon.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> fig_corner_cutting(pathlib.Path(tempfile.mkdtemp()) / "corner_cutting.png").suffix
    '.png'
    """
    from . import curves

    t = np.arange(12) * (2 * np.pi / 12)
    r = np.where(np.arange(12) % 2 == 0, 1.0, 0.55)  # a 6-pointed star: sharp, alternating
    x = np.column_stack([r * np.cos(t), r * np.sin(t)])
    n = x.shape[0]
    F1, F2 = curves.corner_cutting_atoms(n)
    S1, S2 = curves.fairing_matrices(n, 0.25)
    even = np.arange(n) % 2 == 0
    fig = _figure(12, 3.6)
    axes = fig.subplots(1, 4)
    _atom_panel(axes[0], x, F1 @ x, even, "F1: even → midpoint with next (Fig. 3)")
    _atom_panel(axes[1], x, F2 @ x, ~even, "F2: odd → midpoint with next (Fig. 4)")
    y = F1 @ (F2 @ x)
    axes[2].plot(*_closed(x).T, color=_GREY, lw=1, ls="--")
    axes[2].plot(*_closed(y).T, color=_BLUE, lw=1.6, marker="o", ms=4)
    _curve_axes(axes[2], "F1·F2: uneven spacing (Fig. 5)")
    _atom_panel(axes[3], x, S1 @ x, even, "S1: even → along Laplacian (Fig. 6)")
    axes[0].legend(loc="lower left", fontsize=8, frameon=False)
    return _save(fig, path)


def fig_three_S(path, omega: float = 0.25) -> Path:
    """Figure 7: three applications of S (Eq. 16, ω = 1/4) on a coarse closed curve.

    Parameters
    ----------
    path : str or Path
    omega : float
        The curve ω of Eq. 14 (1/4 gives Eq. 16).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> fig_three_S(pathlib.Path(tempfile.mkdtemp()) / "three_S.png").suffix
    '.png'
    """
    from . import curves

    x = coarse_curve()
    fig = _figure(12, 3.8)
    axes = fig.subplots(1, 4)
    for k, ax in enumerate(axes):
        y = curves.fair(x, omega, iterations=k)
        ax.plot(*_closed(x).T, color=_GREY, lw=1, ls="--")
        ax.plot(*_closed(y).T, color=_BLUE, lw=1.6, marker="o", ms=4)
        _curve_axes(ax, "coarse curve" if k == 0 else f"{k}× S  (E = {curves.energy(y):.2f})")
    fig.suptitle(f"Figure 7 — S = S1·S2 (ω = {omega:g}) applied 0–3 times; "
                 f"E = Σ‖x_(i−1) − 2x_i "
                 f"+ x_(i+1)‖², coarse E = {curves.energy(x):.2f}", fontsize=11)
    return _save(fig, path)


def fig_subdivision(path) -> Path:
    """Figure 8: three levels of duplication + 3×S (ω = 1/4), next to the cubic B-spline.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> fig_subdivision(pathlib.Path(tempfile.mkdtemp()) / "subdivision.png").suffix
    '.png'
    """
    from . import curves

    x = coarse_curve()
    fig = _figure(12, 3.8)
    axes = fig.subplots(1, 4)
    for L, ax in zip((1, 2, 3), axes):
        y = curves.subdivide(x, levels=L, iterations=3)
        ax.plot(*_closed(x).T, color=_GREY, lw=1, marker="o", ms=3)
        ax.plot(*_closed(y).T, color=_BLUE, lw=1.4, marker="o", ms=2)
        _curve_axes(ax, f"dup + 3×S, level {L} ({y.shape[0]} pts)")
    y = curves.subdivide(x, levels=3, iterations=3, averaging="chasing")
    axes[3].plot(*_closed(x).T, color=_GREY, lw=1, marker="o", ms=3)
    axes[3].plot(*_closed(y).T, color=_GREEN, lw=1.4, marker="o", ms=2)
    _curve_axes(axes[3], "cubic B-spline (dup + 3×S_c), level 3")
    fig.suptitle("Figure 8 — the new subdivision scheme next to the cubic B-spline", fontsize=11)
    return _save(fig, path)


def fig_local_effect(path) -> Path:
    """Figure 14: one level of duplication + 1×S (Eq. 20): the new corner lies inside the old one.

    Left: a coarse corner a–b–c and the fine polygon; right: the mask of Eq. 20 (the fine points
    one coarse point influences), which is what makes the effect local.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> fig_local_effect(pathlib.Path(tempfile.mkdtemp()) / "local_effect.png").suffix
    '.png'
    """
    from . import analysis, curves

    x = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 1.6], [3.0, 0.0], [4.0, 0.0], [2.0, -2.0]])
    y = curves.subdivide(x, levels=1, iterations=1)
    fig = _figure(11, 4.2)
    ax, ax2 = fig.subplots(1, 2, width_ratios=[1.5, 1])
    ax.plot(*_closed(x).T, color=_GREY, lw=1.2, marker="o", ms=5)
    ax.plot(*_closed(y).T, color=_BLUE, lw=1.6, marker="o", ms=4)
    box = dict(boxstyle="round,pad=0.2", fc="white", ec=_GREY, lw=0.8)
    for lab, p, off in zip("abc", x[1:4], ((-4, 16), (12, 4), (0, 16))):
        ax.annotate(lab, p, textcoords="offset points", xytext=off, fontsize=13,
                    fontweight="bold", ha="center", va="center", bbox=box)
    # the fine corner nearest b: its vertex is the fine point closest to b
    d = int(np.argmin(np.linalg.norm(y - x[2], axis=1)))
    ax.plot(*y[d], "s", color=_RED, ms=7)
    ax.annotate("d", y[d], textcoords="offset points", xytext=(-16, -14), fontsize=13,
                fontweight="bold", color=_RED, ha="center", va="center",
                bbox=dict(boxstyle="round,pad=0.2", fc="white", ec=_RED, lw=0.8))
    ax.margins(0.1)
    _curve_axes(ax, "one step: corner ∠abc becomes the flatter ∠adc, inside ∠abc")
    m = analysis.scheme_mask(1)
    k = m.exponents
    ax2.stem(k, m.coefficients, basefmt=" ")
    for kk, c in zip(k, m.coefficients):
        ax2.annotate(f"{round(16 * c)}/16", (kk, c), textcoords="offset points", xytext=(0, 6),
                     ha="center", fontsize=9)
    ax2.set_ylim(0, 0.9)
    ax2.set_xticks(k)
    ax2.set_xlabel("fine index (relative to 2i)")
    ax2.set_title("mask of dup + 1×S: moving one coarse point\nmoves 5 fine points (Eq. 20)",
                  fontsize=10)
    return _save(fig, path)


def fig_turning_angles(path, levels: int = 8) -> Path:
    """Appendix A, measured: largest turning angle per level (→ 0: G¹) and the line speed.

    Left: the largest angle between consecutive edges of the subdivided star polygon, per level
    (``mr.analysis.turning_angles``); geometric decay means tangent-continuous limit curves.
    Right: ``max/min`` of the divided differences of a subdivided straight line
    (``mr.analysis.linear_speed_ratio``): 1 for parametrically C¹ schemes, growing without bound
    for the paper's schemes (their limit parametrization is not differentiable).

    Parameters
    ----------
    path : str or Path
    levels : int
        Subdivision levels measured.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> fig_turning_angles(pathlib.Path(tempfile.mkdtemp()) / "turning_angles.png").suffix
    '.png'
    """
    from . import analysis

    star = analysis.test_polygons()["star"]
    schemes = [(f"dup + {k}×S (ω=1/4)", analysis.scheme_mask(k), c)
               for k, c in zip((1, 2, 3), ("#c0392b", "#e67e22", "#8e44ad"))]
    refs = [("cubic B-spline", analysis.bspline_mask(3), _GREEN),
            ("degree-1 B-spline", analysis.bspline_mask(1), _GREY)]
    fig = _figure(12, 4.4)
    ax, ax2 = fig.subplots(1, 2)
    Ls = np.arange(levels + 1)
    for name, m, c in schemes + refs:
        a = np.degrees(analysis.turning_angles(star, levels, m))
        ax.semilogy(Ls, a, marker="o", ms=4, color=c,
                    label=f"{name}: ×{analysis.angle_decay_rate(a):.2f}/level")
    ax.set_xlabel("subdivision level")
    ax.set_ylabel("largest turning angle (degrees)")
    ax.set_title("turning angles → 0 geometrically: G¹ limit curves", fontsize=10)
    ax.legend(fontsize=8, frameon=False)
    ax.grid(alpha=0.3)
    for name, m, c in schemes + refs[:1]:
        s = analysis.linear_speed_ratio(m, levels)
        ax2.semilogy(np.arange(1, s.size + 1), s, marker="o", ms=4, color=c, label=name)
    ax2.set_xlabel("subdivision level")
    ax2.set_ylabel("max / min divided difference of a line")
    ax2.set_title("line speed grows: not parametrically C¹ (B-spline stays 1)", fontsize=10)
    ax2.legend(fontsize=8, frameon=False)
    ax2.grid(alpha=0.3)
    return _save(fig, path)


# ------------------------------------------------------------------------------- surfaces --

def _grid_mesh(Z):
    """A quad-grid Mesh with heights Z (nu, nv) on a unit-square footprint (x along u)."""
    from .shapes import grid

    nu, nv = Z.shape
    g = grid(nu - 1, nv - 1)  # vertex index = j·nu + i with x index i (= u), y index j (= v)
    V = g.vertices.copy()
    V[:, 2] = Z.T.ravel() * 0.25
    return g.with_vertices(V)


def faired_terrains(iterations=(1, 2), omega: float = 0.25):
    """Figure 9's data: the coarse terrain and ``fair_grid(terrain, ω, k, interpolating=True)``.

    Returns
    -------
    list of (nu, nv) float
        ``[terrain(), S^k terrain for k in iterations]``.

    Examples
    --------
    >>> [Z.shape for Z in faired_terrains()]
    [(53, 53), (53, 53), (53, 53)]
    """
    from . import curves

    Z = terrain()
    return [Z] + [curves.fair_grid(Z, omega, iterations=k, interpolating=True) for k in iterations]


def fig_terrain(path) -> Path:
    """Figure 9: (a) a 53 × 53 coarse terrain, (b), (c) one and two steps of interpolating S.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> fig_terrain(pathlib.Path(tempfile.mkdtemp()) / "terrain.png").suffix
    '.png'
    """
    Zs = faired_terrains()
    lo, hi = Zs[0].min(), Zs[0].max()
    cam = [(-0.55, -0.95, 1.35), (0.5, 0.5, 0.0), (0, 0, 1)]
    titles = ["(a) 53x53 coarse terrain", "(b) 1 step of interpolating S", "(c) 2 steps"]
    panels = [dict(mesh=_grid_mesh(Z), scalars=Z.T, cmap="gist_earth", clim=(lo, hi), title=t,
                   edges=True) for Z, t in zip(Zs, titles)]
    return render_panels(panels, path, size=(400, 330), camera=cam, zoom=1.0)


def red_green_data(iterations: int = 3, omega: float = 0.5):
    """Figure 11's data.

    Returns
    -------
    dict with ``fine`` (bunny_semiregular), ``fine_faired`` (``iterations`` × LocalFairing),
    ``coarse`` (Catmull–Clark of bunny_base), ``op`` (LocalFairing of ``coarse``),
    ``after_green``, ``after_red`` ((n, 3) positions after the first / second class step).

    Examples
    --------
    >>> d = red_green_data(iterations=1)
    >>> d["op"].n_classes
    2
    """
    from .datasets import load_data
    from .fairing import LocalFairing
    from .subdivision import catmull_clark

    fine = load_data("bunny_semiregular")
    fine_faired = fine.with_vertices(LocalFairing(fine, omega, iterations).apply())
    coarse = catmull_clark(load_data("bunny_base"))
    op = LocalFairing(coarse, omega, 1, coloring="bipartite")
    after_green = op.step(coarse.vertices, 0)
    after_red = op.step(after_green, 1)
    return dict(fine=fine, fine_faired=fine_faired, coarse=coarse, op=op,
                after_green=after_green, after_red=after_red)


_BUNNY_CAM = [(0.50, 0.40, 1.75), (0.31, 0.24, 0.31), (0.0, 1.0, 0.0)]


def fig_red_green(path) -> Path:
    """Figure 11: red/green local fairing on a Catmull–Clark quad mesh of the bunny.

    (a) the semi-regular bunny (19 202 quads), (b) after 3 iterations (ω = 0.5); (c) the CC
    mesh of the 1200-quad base, (d) green class moved (red dots: the fixed class), (e) red class
    moved (green dots: now fixed).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> fig_red_green(pathlib.Path(tempfile.mkdtemp()) / "red_green.png").suffix
    '.png'
    """
    d = red_green_data()
    coarse, op = d["coarse"], d["op"]
    green, red = op.classes[0], op.classes[1]
    # zoom (c)–(e) on the head, where the dots are readable
    head = [(0.05, 0.45, 1.05), (0.14, 0.38, 0.30), (0.0, 1.0, 0.0)]
    panels = [
        dict(mesh=d["fine"], title="(a) fine quad mesh", edges=False, camera=_BUNNY_CAM),
        dict(mesh=d["fine_faired"], title="(b) 3 red/green passes", edges=False,
             camera=_BUNNY_CAM),
        dict(mesh=coarse, title="(c) CC of coarse base", camera=head),
        dict(mesh=coarse.with_vertices(d["after_green"]), points=d["after_green"][red],
             points_color=_RED, point_size=6, title="(d) green moved", camera=head),
        dict(mesh=coarse.with_vertices(d["after_red"]), points=d["after_red"][green],
             points_color=_GREEN, point_size=6, title="(e) red moved", camera=head),
    ]
    # one-line titles (two lines ran into the ears and off the last panel); the dots are
    # the held class: red dots in (d), green dots in (e)
    return render_panels(panels, path, size=(240, 300), zoom=0.82)


def labelling_data(omega: float = 0.5, seed: int = 4):
    """Figure 10's data: one vertex with its 1-ring, and a red/green labelled quad patch.

    The patch is one Catmull–Clark step of :func:`mr.shapes.mixed_patch` (a triangle, quads
    and a pentagon, so it has vertices of valence 3 and 5), flattened to z = 0, with its
    interior vertices jittered so that one fairing step moves them visibly.

    Returns
    -------
    dict with ``P`` (2,), ``ring`` (k, 2) the neighbours N(P), ``faces_ring`` (k, 2) the
    diagonal points of the quads around P, ``M`` = M(P), ``V`` = V(P) (Eq. 17), ``P_back``
    (Eq. 18 applied to V), ``mesh`` (the patch), ``labels`` (0 green, 1 red), ``op``
    (:class:`mr.LocalFairing`, bipartite), ``after_green``, ``after_red`` ((n, 3) positions),
    ``restored`` (``op.inverse(after_red)``), ``omega``.

    Examples
    --------
    >>> d = labelling_data()
    >>> bool(np.allclose(d["P_back"], d["P"])), sorted(set(d["labels"].tolist()))
    (True, [0, 1])
    """
    from .coloring import vertex_coloring
    from .fairing import LocalFairing
    from .shapes import mixed_patch
    from .subdivision import catmull_clark

    rng = np.random.default_rng(seed)
    # (a) one vertex of valence 5 and the quads around it
    k = 5
    t = 2 * np.pi * np.arange(k) / k + 0.3
    ring = np.column_stack([np.cos(t), np.sin(t)]) * (1 + 0.15 * rng.standard_normal((k, 1)))
    mid = 2 * np.pi * (np.arange(k) + 0.5) / k + 0.3
    faces_ring = 1.45 * np.column_stack([np.cos(mid), np.sin(mid)])
    P = np.array([0.55, 0.45])
    M = ring.mean(axis=0)
    V = (1 - omega) * P + omega * M                        # Eq. 17
    P_back = V / (1 - omega) - omega / (1 - omega) * M     # Eq. 18
    # (b)–(d) a red/green labelled Catmull–Clark patch
    cc = catmull_clark(mixed_patch())
    X = cc.vertices.copy()
    X[:, 2] = 0.0
    interior = ~cc.is_boundary_vertex
    X[interior, :2] += 0.13 * rng.standard_normal((int(interior.sum()), 2))
    mesh = cc.with_vertices(X)
    labels = vertex_coloring(mesh, "bipartite")
    op = LocalFairing(mesh, omega, 1, coloring=labels)   # boundary vertices held
    after_green = op.step(X, 0)
    after_red = op.step(after_green, 1)
    return dict(P=P, ring=ring, faces_ring=faces_ring, M=M, V=V, P_back=P_back, mesh=mesh,
                labels=labels, classes=op.classes, op=op, after_green=after_green, after_red=after_red,
                restored=op.inverse(after_red), omega=omega)


def _patch_panel(ax, mesh, X, title, labels, moved=None, X_old=None):
    """A planar quad patch drawn in 2-D: edges, red/green vertices, arrows for moved ones."""
    from matplotlib.collections import LineCollection

    e = mesh.edges
    ax.add_collection(LineCollection(X[e][:, :, :2], colors=_GREY, linewidths=0.9))
    green, red = np.flatnonzero(labels == 0), np.flatnonzero(labels == 1)
    if X_old is not None and moved is not None:
        for i in moved:
            if np.linalg.norm(X[i, :2] - X_old[i, :2]) > 1e-9:
                ax.annotate("", xy=X[i, :2], xytext=X_old[i, :2],
                            arrowprops=dict(arrowstyle="-|>", color="black", lw=1.0,
                                            mutation_scale=9, shrinkA=0, shrinkB=3))
    ax.plot(*X[green, :2].T, "o", color=_GREEN, ms=5.5, mec="white", mew=0.6, ls="none")
    ax.plot(*X[red, :2].T, "s", color=_RED, ms=5, mec="white", mew=0.6, ls="none")
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title, fontsize=10)


def fig_labelling(path) -> Path:
    """Figure 10: the local fairing of one vertex (Eqs. 17, 18) and the labelling it needs.

    (a) vertex P, its neighbours N(P) (held), their average M(P) and V(P) on the segment from P
    to M(P); because N(P) is held, M(P) is known after the move and Eq. 18 recovers P.
    (b) a Catmull–Clark patch (valences 3, 4 and 5) labelled red/green: no edge joins two
    vertices of one colour, so all green vertices can move at once with their rings held;
    (c) the green step (arrows; red held), (d) the red step (green held). The inverse runs
    the steps backwards: red first, then green.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> fig_labelling(pathlib.Path(tempfile.mkdtemp()) / "labelling.png").suffix
    '.png'
    """
    from matplotlib.collections import LineCollection

    d = labelling_data()
    P, ring, fr, M, V, w = d["P"], d["ring"], d["faces_ring"], d["M"], d["V"], d["omega"]
    fig = _figure(12, 4.1)
    ax, bx, cx, dx = fig.subplots(1, 4, width_ratios=[1.05, 1, 1, 1])
    k = ring.shape[0]
    # the quads around P: P, ring[i], face point, ring[i+1]
    segs = [[P, ring[i]] for i in range(k)]
    segs += [[ring[i], fr[i]] for i in range(k)] + [[fr[i], ring[(i + 1) % k]] for i in range(k)]
    ax.add_collection(LineCollection(segs, colors=_GREY, linewidths=1))
    ax.plot(*fr.T, "o", color=_GREY, ms=4)
    ax.plot(*ring.T, "s", color=_RED, ms=7)
    ax.plot([P[0], M[0]], [P[1], M[1]], ls="--", color="black", lw=1)
    ax.plot(*M, "x", color="black", ms=9, mew=2)
    ax.plot(*P, "o", mfc="white", mec=_GREEN, ms=9, mew=2)
    ax.plot(*V, "o", color=_GREEN, ms=9)
    ax.annotate("", xy=V, xytext=P, arrowprops=dict(arrowstyle="->", color=_GREEN, lw=1.6,
                                                    shrinkA=5, shrinkB=5))
    for lab, p, off in (("P", P, (8, 6)), ("M(P)", M, (-12, -16)), ("V(P)", V, (-10, 10))):
        ax.annotate(lab, p, textcoords="offset points", xytext=off, fontsize=10,
                    bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.85))
    ax.annotate("N(P), held", ring[2], textcoords="offset points", xytext=(-20, -16),
                fontsize=9, color=_RED)
    ax.text(0.5, 0.02, f"M(P): average of N(P); ω = {w:g}\nEq. 17: V = (1−ω)P + ωM\n"
            "Eq. 18: P = (V − ωM)/(1−ω)",
            transform=ax.transAxes, ha="center", va="bottom", fontsize=9,
            bbox=dict(boxstyle="round", fc="white", ec=_GREY))
    ax.set_xlim(-1.75, 1.75)
    ax.set_ylim(-2.45, 1.75)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title("(a) one vertex, its ring held", fontsize=10)
    mesh, cls, lab = d["mesh"], d["classes"], d["labels"]
    X0, Xg, Xr = mesh.vertices, d["after_green"], d["after_red"]
    _patch_panel(bx, mesh, X0, f"(b) red/green labelling\n({np.count_nonzero(lab == 0)} green, "
                 f"{np.count_nonzero(lab == 1)} red; boundary held)", lab)
    _patch_panel(cx, mesh, Xg, "(c) green step: green move,\nred held", lab, moved=cls[0],
                 X_old=X0)
    _patch_panel(dx, mesh, Xr, "(d) red step: red move,\ngreen held", lab, moved=cls[1],
                 X_old=Xg)
    err = float(np.abs(d["restored"] - X0).max())
    dx.text(0.5, -0.04, f"inverse: red, then green; max error {err:.0e}", transform=dx.transAxes,
            ha="center", va="top", fontsize=9)
    return _save(fig, path)


def adaptive_data(threshold: float = 0.35, omega: float = 0.5, target_faces: int = 1000):
    """Figure 12's data: a coarse triangle bunny, one and two adaptive passes, the inverse.

    Returns
    -------
    dict with ``mesh`` (decimated pymeshlab bunny), ``one``, ``two`` (AdaptiveFairing with
    passes = 1, 2), ``restored`` (``two.inverse(two.faired)``), ``error`` (max |restored − V|
    relative to the bounding-box diagonal).

    Examples
    --------
    >>> bool(adaptive_data()["error"] < 1e-12)
    True
    """
    from .datasets import load_scan
    from .fairing import AdaptiveFairing

    mesh = load_scan("bunny", target_faces=target_faces)
    one = AdaptiveFairing(mesh, omega, threshold=threshold, iterations=1)
    two = AdaptiveFairing(mesh, omega, threshold=threshold, iterations=2)
    restored = two.inverse(two.faired)
    err = float(np.abs(restored - mesh.vertices).max() / mesh.bbox_diagonal)
    return dict(mesh=mesh, one=one, two=two, restored=restored, error=err)


def _umbrella(mesh, V):
    from .geometry import umbrella_energy

    return umbrella_energy(mesh, V)


def fig_adaptive(path) -> Path:
    """Figure 12: adaptive local fairing of a coarse triangle mesh (two passes) and its inverse.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> fig_adaptive(pathlib.Path(tempfile.mkdtemp()) / "adaptive.png").suffix
    '.png'
    """
    d = adaptive_data()
    mesh, one, two = d["mesh"], d["one"], d["two"]
    sel1, sel2 = one.selected[0], two.selected[1]
    e0 = _umbrella(mesh, mesh.vertices)
    panels = [
        dict(mesh=mesh, points=mesh.vertices[sel1], points_color=_RED, point_size=5,
             title=f"(a) {sel1.size} of {mesh.n_vertices} selected"),
        dict(mesh=mesh.with_vertices(one.faired),
             title=f"(b) 1 pass: energy {_umbrella(mesh, one.faired) / e0:.0%}"),
        dict(mesh=mesh.with_vertices(two.faired), points=two.faired[sel2], points_color=_RED,
             point_size=5, title=f"(c) 2nd pass, {sel2.size} more: "
             f"{_umbrella(mesh, two.faired) / e0:.0%}"),
        dict(mesh=mesh.with_vertices(d["restored"]),
             title=f"(d) inverse of (c): error {d['error']:.0e}"),
    ]
    return render_panels(panels, path, size=(300, 300), camera=_BUNNY_CAM, zoom=0.85)


# -------------------------------------------------------------------------------- filters --

def filter_banks(m: int = 16):
    """Figure 1's banks on a closed curve with ``m`` coarse points (``2m`` fine).

    Returns
    -------
    list of (name, Filters)
        Trial reverse Chaikin, its Laplacian-smoothed version (``S = I − K/4``, dense
        ``S⁻¹``), and its version with the paper's ``S = S1·S2`` (ω = 1/4, banded ``S⁻¹``).

    Examples
    --------
    >>> [name for name, _ in filter_banks(8)]
    ['trial Chaikin', 'Laplacian S', 'S = S1·S2']
    """
    from . import filters

    trial = filters.chaikin(m)
    return [("trial Chaikin", trial),
            ("Laplacian S", filters.laplacian_filters(trial, lam=0.25)),
            ("S = S1·S2", filters.smooth_filters(trial, omega=0.25))]


def fig_filters(path, m: int = 16) -> Path:
    """Figure 1: smooth multiresolution filters ``A = S·Ã``, ``P = P̃·S⁻¹`` (B, Q trial), as
    spy plots: with the Laplacian ``P`` is dense, with ``S = S1·S2`` every filter is banded.

    Parameters
    ----------
    path : str or Path
    m : int
        Coarse points of the closed curve (``2m`` fine).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> fig_filters(pathlib.Path(tempfile.mkdtemp()) / "filters.png").suffix
    '.png'
    """
    banks = filter_banks(m)
    fig = _figure(12, 5)
    axes = fig.subplots(len(banks), 4)
    for r, (name, F) in enumerate(banks):
        for c, key in enumerate("APBQ"):
            ax = axes[r, c]
            _spy(ax, getattr(F, key), key)
            if c == 0:
                ax.set_ylabel(name, fontsize=9)
    fig.suptitle(f"Figure 1 — multiresolution filters (m = {m} coarse, {2 * m} fine points): "
                 "A = S·Ã, P = P̃·S⁻¹; Laplacian S = I − K/4 has a dense inverse",
                 fontsize=11)
    return _save(fig, path)


def detail_side_data(m: int = 256, n_points: int = 512):
    """Figure 1's detail side on a real curve: ``B = T B̃``, ``Q = Q̃ T⁻¹`` with the paper's
    ``T = T1·T2`` (a curve fairing of the detail sequence) chosen to make the details small.

    The curve is a cross section of pymeshlab's bunny scan (:func:`mr.filters.scan_section`),
    ``n_points`` fine points; the trial bank is reverse Chaikin with ``m`` coarse points and
    ``S = S1·S2`` (ω = 1/4) on the coarse side. ``T``'s curve ω is
    :func:`mr.filters.optimal_detail_omega` for ``‖D‖²``.

    Returns
    -------
    dict with ``X`` (fine points), ``trial``, ``plain`` (S only, ``T = I``), ``bank`` (S and T),
    ``omega_T``, ``D0``, ``D`` (details of ``plain`` and ``bank``), ``norm0``, ``norm``
    (``‖D‖²``), ``rough0``, ``rough`` (:func:`mr.curves.energy` of the detail sequence),
    ``sweep`` ((ω_T values, ‖D‖² values)), ``error`` (max |reconstruct − X| / max |X|) and
    ``bandwidth`` (of A, B, P, Q).

    Examples
    --------
    >>> d = detail_side_data()
    >>> bool(d["norm"] < d["norm0"] and d["error"] < 1e-12)
    True
    """
    from . import curves, filters
    from .datasets import load_scan

    X = filters.scan_section(load_scan("bunny"), n_points=n_points)
    trial = filters.chaikin(m)
    w, norm, norm0 = filters.optimal_detail_omega(trial, X, omega=0.25)
    plain = filters.smooth_filters(trial, omega=0.25)
    bank = filters.smooth_filters(trial, omega=0.25, detail_omega=w)
    _, D0 = plain.decompose(X)
    C, D = bank.decompose(X)
    err = float(np.abs(bank.reconstruct(C, D) - X).max() / np.abs(X).max())
    ws = np.linspace(0.0, 0.49, 50)
    sweep = np.array([filters.detail_energy(filters.smooth_filters(trial, omega=0.25,
                                                                    detail_omega=x), X)
                      for x in ws])
    return dict(X=X, trial=trial, plain=plain, bank=bank, omega_T=w, D0=D0, D=D,
                norm0=norm0, norm=norm, rough0=curves.energy(D0), rough=curves.energy(D),
                sweep=(ws, sweep), error=err, bandwidth=bank.bandwidth())


def fig_detail_side(path) -> Path:
    """Figure 1, detail side: ``B = T·B̃`` and ``Q = Q̃·T⁻¹`` stay banded, and ``T`` makes the
    details of a real curve smaller (:func:`detail_side_data`).

    (a) spy plots of ``B̃``, ``B = T B̃``, ``Q = Q̃ T⁻¹`` (m = 16); (b) the detail vectors'
    lengths along a bunny cross section with ``T = I`` and with the optimal ``T``; (c) ``‖D‖²``
    against T's ω (0 is ``T = I``).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> fig_detail_side(pathlib.Path(tempfile.mkdtemp()) / "detail_side.png").suffix
    '.png'
    """
    from . import filters

    d = detail_side_data()
    small = filters.smooth_filters(filters.chaikin(16), omega=0.25, detail_omega=d["omega_T"])
    fig = _figure(12, 4.2)
    sub = fig.subfigures(1, 2, width_ratios=[1.0, 1.55])
    axs = sub[0].subplots(1, 3)
    _spy(axs[0], small.meta["trial"].B if "trial" in small.meta else filters.chaikin(16).B, "B̃")
    _spy(axs[1], small.B, "B = T·B̃")
    _spy(axs[2], small.Q, "Q = Q̃·T⁻¹")
    sub[0].suptitle("(a) detail filters, m = 16: banded", fontsize=10)
    bx, cx = sub[1].subplots(1, 2)
    n0 = np.linalg.norm(d["D0"], axis=1)
    n1 = np.linalg.norm(d["D"], axis=1)
    bx.semilogy(n0, lw=0.9, color=_GREY, label=f"T = I: ‖D‖² = {d['norm0']:.2e}")
    bx.semilogy(n1, lw=0.9, color=_BLUE, label=f"T (ω = {d['omega_T']:.3f}): {d['norm']:.2e}")
    bx.set_xlabel("detail index (bunny cross section, 256 details)")
    bx.set_ylabel("|d_i|")
    bx.set_ylim(max(1e-9, min(n0.min(), n1.min()) / 2), max(n0.max(), n1.max()) * 30)
    bx.legend(fontsize=8, frameon=True, loc="upper left", ncol=1)
    bx.set_title(f"(b) detail lengths: ‖D‖² × {d['norm'] / d['norm0']:.2f}, "
                 f"roughness × {d['rough'] / d['rough0']:.3f}", fontsize=10)
    ws, ys = d["sweep"]
    cx.plot(ws, ys, color=_BLUE)
    cx.plot([d["omega_T"]], [d["norm"]], "o", color=_RED)
    cx.annotate(f"optimum ω = {d['omega_T']:.3f}", (d["omega_T"], d["norm"]),
                textcoords="offset points", xytext=(-40, 25), fontsize=9, color=_RED,
                arrowprops=dict(arrowstyle="->", color=_RED, lw=0.8))
    cx.set_yscale("log")
    cx.set_xlabel("curve ω of T (0: T = I)")
    cx.set_ylabel("‖D‖² = ‖T B̃ X‖²")
    cx.set_title("(c) detail energy against T's ω", fontsize=10)
    cx.grid(alpha=0.3)
    fig.suptitle("Figure 1, detail side — B = T·B̃, Q = Q̃·T⁻¹ with T = T1·T2: banded, exact "
                 f"(reconstruction error {d['error']:.0e}), smaller details", fontsize=11)
    return _save(fig, path)


def surface_filter_data(omega: float = 0.5, mesh: str = "bunny_semiregular"):
    """Figure 1 on a surface: :func:`mr.filters.surface_filters` for the finest Catmull–Clark
    level of a real scan (the semi-regular bunny), against its trial (reverse-CC) bank.

    Returns
    -------
    dict with ``fine`` (Mesh), ``bank`` (:class:`mr.filters.SurfaceFilters`), ``trial`` (its
    trial bank), ``C_trial`` = ``Ã F``, ``C`` = ``A F`` (coarse positions), ``E_trial``, ``E``
    (umbrella energies of the coarse mesh), ``D`` (``B F``), ``residual`` ((n_f,) |F − P A F|
    = |Q D| per fine vertex), ``detail_norm`` (``‖D‖²``; the same for both banks, ``T = I``),
    ``error`` (max |reconstruct − F| / diagonal), ``biorthogonality`` and ``support`` (of the
    smooth bank: non-zeros per row and column of A, B, P, Q), ``support_trial``.

    Examples
    --------
    >>> d = surface_filter_data()  # doctest: +SKIP
    >>> d["E"] < d["E_trial"]  # doctest: +SKIP
    True
    """
    from .datasets import load_data
    from .filters import surface_filters
    from .geometry import umbrella_energy

    fine = load_data(mesh)
    bank = surface_filters(fine, omega=omega)
    trial = bank.meta["trial"]
    F = fine.vertices
    C_trial, C = trial.A @ F, bank.A @ F
    D = bank.B @ F
    resid = np.linalg.norm(F - bank.P @ C, axis=1)
    err = float(np.abs(bank.reconstruct(C, D) - F).max() / fine.bbox_diagonal)
    return dict(fine=fine, bank=bank, trial=trial, C_trial=C_trial, C=C,
                E_trial=umbrella_energy(bank.coarse, C_trial), E=umbrella_energy(bank.coarse, C),
                D=D, residual=resid, detail_norm=float(np.sum(D * D)),
                detail_norm_trial=float(np.sum((trial.B @ F) ** 2)), error=err,
                biorthogonality=bank.biorthogonality_error(), support=bank.support(),
                support_trial=trial.support(), omega=omega)


def fig_surface_filters(path) -> Path:
    """Figure 1 on a surface: one Catmull–Clark level of the bunny through trial and smooth
    filters (:func:`surface_filter_data`).

    (a) the fine mesh F, (b) the trial coarse mesh ``Ã F`` (exact reverse CC), (c) the smooth
    coarse mesh ``A F = S Ã F`` (S: local fairing, ω = 0.5), each with its umbrella energy;
    (d) the fine mesh coloured by the detail each vertex carries, ``|F − P A F| = |Q D|``.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> fig_surface_filters(pathlib.Path(tempfile.mkdtemp()) / "sf.png").suffix  # doctest: +SKIP
    '.png'
    """
    from .render import colormap

    d = surface_filter_data()
    fine, bank = d["fine"], d["bank"]
    coarse = bank.coarse
    r = d["residual"] / fine.bbox_diagonal
    hi = float(np.quantile(r, 0.99))
    head = [(0.05, 0.45, 1.05), (0.14, 0.38, 0.30), (0.0, 1.0, 0.0)]
    panels = [
        dict(mesh=fine, title=f"(a) fine F, {fine.n_vertices} vertices", edges=False),
        dict(mesh=coarse.with_vertices(d["C_trial"]), camera=head,
             title=f"(b) trial coarse: E {d['E_trial']:.4f}"),
        dict(mesh=coarse.with_vertices(d["C"]), camera=head,
             title=f"(c) smooth A F: E {d['E']:.4f}"),
        dict(mesh=fine, colors=colormap(r, ["#f4f1ea", "#e59a3a", "#9e1b1b"], (0.0, hi)),
             edges=False, title=f"(d) detail QD, up to {hi:.0e}"),
    ]
    return render_panels(panels, path, size=(300, 300), camera=_BUNNY_CAM, zoom=0.9)


# ------------------------------------------------------------------------------ editing --

def fig_figure13(path, mesh="bunny_semiregular", data=None) -> Path:
    """Figure 13: multiresolution editing with local fairing and local inverse, panels a–f.

    Draws :func:`mr.editor.figure13` (the pipeline ``mr demo`` runs) with
    :func:`mr.editor.render_figure13`: (a) fine mesh, (b) reverse Catmull–Clark, (c) local
    fairing C = S C̃ (Eq. 17), (d) the edited smooth mesh, (e) the local inverse S⁻¹ C' (Eq. 18),
    (f) Catmull–Clark plus details, coloured by √displacement.

    Parameters
    ----------
    path : str or Path
    mesh : str or Mesh
        Passed to :func:`mr.editor.figure13` (ignored if ``data`` is given).
    data : dict, optional
        A result of :func:`mr.editor.figure13`, to render without recomputing.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> fig_figure13(pathlib.Path(tempfile.mkdtemp()) / "f13.png", "airplane_semiregular").suffix
    '.png'
    """
    from .editor.pipeline import figure13, render_figure13

    return render_figure13(figure13(mesh) if data is None else data, path)


def crease_bases():
    """The cube variants of :func:`fig_creases` and notebook 08: ``[(title, mesh), ...]``.

    Smooth; all 12 edges infinitely sharp; all semi-sharp 1; all semi-sharp 2.5; the four top
    edges and one vertical edge infinitely sharp (a crease loop and a crease that ends in it).

    Examples
    --------
    >>> [t for t, _ in crease_bases()][:2]
    ['smooth', 'all sharp']
    """
    from . import shapes
    from .creases import INFINITE

    cube = shapes.cube()
    E = cube.edges
    V = cube.vertices
    top = np.flatnonzero((V[E[:, 0], 2] > 0) & (V[E[:, 1], 2] > 0))
    vert = np.flatnonzero(V[E[:, 0], 2] != V[E[:, 1], 2])[:1]
    some = np.zeros(cube.n_edges)
    some[np.r_[top, vert]] = INFINITE
    return [
        ("smooth", cube),
        ("all sharp", cube.with_sharpness(edge_sharpness=np.full(cube.n_edges, INFINITE))),
        ("all s = 1", cube.with_sharpness(edge_sharpness=np.full(cube.n_edges, 1.0))),
        ("all s = 2.5", cube.with_sharpness(edge_sharpness=np.full(cube.n_edges, 2.5))),
        ("top + 1 edge", cube.with_sharpness(edge_sharpness=some)),
    ]


def fig_creases(path, levels: int = 4) -> Path:
    """Semi-sharp creases (OpenSubdiv's uniform creasing): one cube, five crease sets,
    ``levels`` Catmull–Clark levels each (:func:`crease_bases`).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> fig_creases(pathlib.Path(tempfile.mkdtemp()) / "creases.png", levels=2).suffix
    '.png'
    """
    from .subdivision import catmull_clark

    panels = []
    for title, base in crease_bases():
        fine = catmull_clark(base, levels)
        panels.append(dict(mesh=fine, title=title, color="#9fb8d8", edges=False))
    return render_panels(panels, path, size=(230, 230), zoom=1.0)


# ---------------------------------------------------------------------------------- all ----

#: name -> figure function, in the order :func:`write_all` writes them.
FIGURES = {
    "matrices": fig_matrices,
    "chasing_game": fig_chasing_game,
    "corner_cutting": fig_corner_cutting,
    "three_S": fig_three_S,
    "subdivision": fig_subdivision,
    "local_effect": fig_local_effect,
    "turning_angles": fig_turning_angles,
    "terrain": fig_terrain,
    "labelling": fig_labelling,
    "red_green": fig_red_green,
    "adaptive": fig_adaptive,
    "filters": fig_filters,
    "detail_side": fig_detail_side,
    "surface_filters": fig_surface_filters,
    "figure13": fig_figure13,
    "creases": fig_creases,
}


def write_all(out_dir) -> list[Path]:
    """Write every figure as ``out_dir/<name>.png``.

    Parameters
    ----------
    out_dir : str or Path
        Created if missing.

    Returns
    -------
    list of Path
        The PNGs written, in :data:`FIGURES` order.

    Examples
    --------
    >>> import tempfile
    >>> paths = write_all(tempfile.mkdtemp())  # doctest: +SKIP
    >>> [p.name for p in paths][:2]  # doctest: +SKIP
    ['matrices.png', 'chasing_game.png']
    """
    os.environ.setdefault("PYVISTA_OFF_SCREEN", "true")
    out = output_folder(out_dir, "figures folder")
    return [fn(out / f"{name}.png") for name, fn in FIGURES.items()]
