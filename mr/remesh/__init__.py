"""Any mesh in: semi-regular hierarchies from scans and artists' base meshes (docs/design.md §9).

The paper's editing pipeline (Figure 13) starts from a *fine mesh with subdivision
connectivity*: an all-quad mesh that is, topologically, Catmull–Clark of some coarse mesh.
:func:`semi_regular` makes one from whatever the user has, and says what it did
(``result.method_used``, ``result.report``):

- ``"keep"``: the mesh already has subdivision connectivity (:func:`mr.unsubdivide`
  succeeds): it is the fine mesh as it is;
- ``"subdivide"``: an artist's quad-dominant mesh (quads, triangles, n-gons) is the base;
  ``levels`` Catmull–Clark steps make the fine mesh (the first one makes it all quads), no
  projection, so the coarsest editable level is exactly the artist's mesh;
- ``"remesh"``: a triangle scan is cleaned (:func:`clean_scan`: duplicates, non-manifold
  repairs, coherent orientation), remeshed into a field-aligned quad base with Instant Meshes
  (:mod:`mr.remesh.instant`, checked and repaired per component; a closed part it cannot
  remesh becomes a tube of quad rings, :mod:`mr.remesh.tubes`, anything else falls back to
  the decimate-and-pair path of :mod:`mr.remesh.pairing`; ``remesher="hybrid"`` patches the
  thin parts Instant Meshes loses with tubes or paired triangles instead,
  :mod:`mr.remesh.hybrid`), and
  subdivided one level at a time, each level fitted to the scan before the next step
  (closest points, or the scan along the normals where those are far; vertices pulled onto
  parts of the scan the surface misses; rim vertices on the scan's rim, feature-line
  vertices on its feature lines).

Quality measures (:mod:`mr.remesh.quality`) are on the result: ``result.quality()``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from .._core.validation import check_choice, check_flag, check_int, check_output_size, check_real
from ..errors import MeshError, ParameterError, TopologyError
from ..geometry import face_vector_areas
from ..creases import INFINITE
from ..mesh import Mesh, bbox_diagonal
from ..subdivision import BOUNDARY_RULES, catmull_clark
from . import instant, pairing, quality as _quality_mod, tubes
from ._project import closest_on_lines, closest_points, feature_edges
from .fitting import base_features, fit_levels, level_features, project_onto
from .unfold import UNFOLD_BUDGET
from .clean import _as_scan, clean_scan, fill_small_holes, orient_coherently, weld_coincident
from .pairing import PAIRINGS, decimate_and_pair, pair_triangles
from .quality import (fold_fraction, folded_faces, folds_off_scan_folds, irregular_floor, irregular_fraction,
                      two_sided_distance)

__all__ = ["SemiRegular", "semi_regular", "clean_scan", "orient_coherently", "weld_coincident", "pair_triangles",
           "closest_points", "closest_on_lines", "feature_edges", "irregular_fraction", "irregular_floor",
           "fold_fraction", "folded_faces", "folds_off_scan_folds", "two_sided_distance", "METHODS", "REMESHERS",
           "FEATURE_ANGLE"]

#: Values of ``semi_regular(method=...)``.
METHODS = ("auto", "remesh", "subdivide")
#: Values of ``semi_regular(remesher=...)``.
REMESHERS = ("auto", "instant", "hybrid", "pairing")
#: What a component Instant Meshes fails on becomes, as named in :attr:`SemiRegular.remesher`.
FALLBACKS = {"tube": "tubes of quad rings from tip to tip", "pairing": "paired triangles"}
#: Default dihedral threshold (degrees between face normals) of a feature line.
FEATURE_ANGLE = 60.0
#: Default Catmull–Clark levels of ``semi_regular`` (also what the editor builds over a mesh it
#: subdivides or remeshes when asked for ``levels="max"``: such a mesh has no levels of its own).
LEVELS = 2


@dataclass(frozen=True, eq=False)
class SemiRegular:
    """Result of :func:`semi_regular`.

    Attributes
    ----------
    fine : Mesh
        All-quad fine mesh, faces identical to ``mr.catmull_clark(base, levels, boundary)``.
    base : Mesh
        The coarsest level: the quad base of a remeshed scan, the artist's mesh itself
        (``"subdivide"``), or the unsubdivided connectivity (``"keep"``).
    levels : int
        Catmull–Clark levels between ``base`` and ``fine``.
    boundary : str
        Catmull–Clark boundary rule used (``"edge"`` or ``"corner"``).
    subdivided : Mesh
        ``mr.catmull_clark(base, levels, boundary)`` before projection (same faces as ``fine``).
    scan : Mesh
        The cleaned input the fine vertices were projected onto (the input itself for
        ``"subdivide"`` and ``"keep"``).
    distance : (n_fine,) float
        Projection distance of every fine vertex, ``|fine - subdivided|`` (scan units).
    flipped : (m_fine,) bool
        Fine faces whose normal points against the same face of the unprojected surface.
    decimated : bool
        Whether the scan was reduced (remeshed or decimated) to make the base.
    repairs : tuple of str
        Repairs of the input and of intermediate meshes, and fallbacks taken.
    timings : dict
        Seconds per stage.
    method_used : {"keep", "subdivide", "remesh"}
        What was done (see :func:`semi_regular`).
    remesher : str or None
        ``"instant"``, ``"hybrid"`` (lost parts patched) or ``"pairing"``, followed by what the
        components Instant Meshes failed on became: ``"+tube"`` (closed parts: tubes of quad
        rings from tip to tip) and ``"+pairing"`` (paired triangles); e.g.
        ``"instant+tube+pairing"``. Without a leading ``"instant"`` / ``"hybrid"`` every
        component fell back (``"tube"``, ``"pairing"``, ``"tube+pairing"``).
        None unless ``method_used == "remesh"``.
    feature_angle : float or None
        Dihedral threshold of the feature lines (None: none tagged).
    base_features : (k, 2) int
        Base edges (vertex pairs) on feature lines of the scan: the crease edges of the base.
    fine_features : (k', 2) int
        Their children in ``fine`` (each base feature edge gives ``2**levels`` fine edges).
    report : str
        What was done, in words, for the CLI to print.
    unsubdivision : Unsubdivision or None
        ``method_used == "keep"``: the finest level found (:func:`mr.unsubdivide` of ``fine``),
        which :class:`mr.Editor` reverses instead of finding it again (and then drops). None
        otherwise.

    Examples
    --------
    >>> import mr
    >>> r = mr.semi_regular(mr.shapes.cube(), 96, levels=1, method="subdivide")
    >>> r.method_used, r.base.n_faces, r.fine.n_faces, r.levels
    ('subdivide', 6, 24, 1)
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
    method_used: str = "remesh"
    remesher: str | None = None
    feature_angle: float | None = None
    base_features: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), np.int64))
    fine_features: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), np.int64))
    report: str = ""
    unsubdivision: object = field(default=None, repr=False)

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
            stats = dict(max=float(d.max()), mean=float(d.mean()), rms=float(np.sqrt(np.mean(d * d))),
                         p95=float(np.percentile(d, 95)))
        diag = self.scan.bbox_diagonal
        stats.update({f"rel_{k}": v / diag for k, v in list(stats.items())})
        return stats

    @property
    def rim_length_ratio(self) -> float:
        """Total boundary length of ``fine`` over that of ``scan`` (NaN for closed scans)."""
        def rim(m):
            e = m.edges[m.boundary_edges]
            return float(np.linalg.norm(m.vertices[e[:, 0]] - m.vertices[e[:, 1]], axis=1).sum())

        total = rim(self.scan)
        return rim(self.fine) / total if total > 0 else float("nan")

    @cached_property
    def _quality(self) -> dict:
        return _quality_mod.quality(self.scan, self.base, self.fine)

    def _replaced(self, **changes) -> "SemiRegular":
        """``dataclasses.replace`` keeping the quality measures if they were computed: they are
        relative (to the bounding-box diagonal, fractions), so a result moved, scaled or with
        another report measures the same (to rounding)."""
        out = replace(self, **changes)
        if "_quality" in self.__dict__:
            out.__dict__["_quality"] = self.__dict__["_quality"]
        return out

    def quality(self) -> dict:
        """Issue 15's measures (computed once): ``irregular`` (interior base vertices with
        valence ≠ 4), ``distance_mean`` / ``distance_max`` (two-sided scan ↔ fine distance over
        the bounding-box diagonal), ``folded`` (fraction of fine faces next to a face whose
        normal differs by more than 120°), ``folded_off_scan`` (the same, without the fine
        folds over a fold of the scan itself), ``base_faces``, ``fine_faces``.

        Examples
        --------
        >>> import mr
        >>> r = mr.semi_regular(mr.shapes.cube(), 96, levels=1, method="subdivide")
        >>> r.quality()["folded"]
        0.0
        """
        return dict(self._quality)

    def summary(self) -> str:
        """One line with the counts, projection distances and flip fraction.

        Examples
        --------
        >>> import mr
        >>> r = mr.semi_regular(mr.shapes.cube(), 96, levels=1, method="subdivide")
        >>> print(r.summary())  # doctest: +ELLIPSIS
        subdivide: input 8 v / 6 f -> base 8 v / 6 f (6 quads) -> 1 CC level(s) -> fine 26 v / 24 quads; ...
        """
        s = self.distance_stats
        sizes = np.bincount(self.base.face_sizes)
        mix = ", ".join(f"{c} {'tri' if k == 3 else 'quad' if k == 4 else f'{k}-gon'}s"
                        for k, c in enumerate(sizes) if c)
        return (
            f"{self.method_used}: input {self.scan.n_vertices} v / {self.scan.n_faces} f -> base "
            f"{self.base.n_vertices} v / {self.base.n_faces} f ({mix}) -> {self.levels} CC level(s) -> "
            f"fine {self.fine.n_vertices} v / {self.fine.n_faces} quads; projection distance mean "
            f"{s['rel_mean']:.3%} max {s['rel_max']:.3%} of the bbox diagonal; "
            f"flipped faces {int(self.flipped.sum())} ({self.flip_fraction:.4%})"
        )


REMESH_BYTES_PER_QUAD = 1000
"""Memory a remesh needs per fine quad at the least (it peaked at 1.9–3.5 kB here): a
``target_faces`` whose quads this times would not fit in the machine's memory is refused
before the work."""

MIN_BASE_FACES = 4
"""Fewest base faces a remesh may ask for (``target_faces / 4**levels``): fewer would round the
base up, and the fine mesh with it to many times the quads asked for (500 quads at levels=12:
even a 6-face base makes 6·4¹² ≈ 10⁸ fine quads; it ran for minutes)."""

SMALL_HOLE_EDGES = 1.5
"""Holes of a scan whose rims are shorter than this many base edges are closed before remeshing
(:func:`mr.remesh.clean.fill_small_holes`): a base cannot keep them."""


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


def _concat(meshes):
    """One Mesh from several (vertices stacked, faces renumbered)."""
    if len(meshes) == 1:
        return meshes[0]
    V = np.vstack([m.vertices for m in meshes])
    shift = np.cumsum([0] + [m.n_vertices for m in meshes[:-1]])
    idx = np.concatenate([m.face_indices + s for m, s in zip(meshes, shift)])
    off = np.concatenate([[0]] + [m.face_offsets[1:] + o for m, o in
                                  zip(meshes, np.cumsum([0] + [m.n_corners for m in meshes[:-1]]))])
    return Mesh.from_flat(V, idx, off)


def _decide(mesh: Mesh, levels: int, boundary: str, repairs=()):
    """("keep", unsubdivisions, coarse, mesh, repairs) / ("subdivide",) / ("remesh",) for
    ``method="auto"`` (``repairs``: those already made, kept with a "keep")."""
    from ..reverse import unsubdivide

    sizes = mesh.face_sizes
    repairs = tuple(repairs)

    def levels_kept(mesh):
        cur, found = mesh, []
        while len(found) < levels:
            try:
                # (an all-quad coarse mesh where more levels are wanted, as decompose takes)
                found.append(unsubdivide(cur, boundary=boundary, coarse_quads=len(found) + 1 < levels))
            except TopologyError:  # (no more levels; any other error is the caller's to see)
                break
            cur = found[-1].coarse
            if not (np.all(cur.face_sizes == 4)):
                break
        return found, cur

    if sizes.size and np.all(sizes == 4):
        # unsubdivide's quad-local checks imply a manifold, consistently oriented mesh where it
        # succeeds, so a mesh with subdivision connectivity needs no whole-mesh check (counting
        # fans of 1.2M quads took a second); the checks run where it fails
        found, cur = levels_kept(mesh)
        if found:
            return "keep", found, cur, mesh, repairs
        if mesh.is_manifold and not mesh.is_consistently_oriented:
            # a few flipped faces do not take a mesh's subdivision connectivity away
            try:
                mesh, n = orient_coherently(mesh, what="the input mesh")
                repairs += (f"orientation: {n} faces of the input reversed to agree with their neighbours",)
            except TopologyError:
                pass  # (non-orientable: subdivide or remesh say so)
            else:
                found, cur = levels_kept(mesh)
                if found:
                    return "keep", found, cur, mesh, repairs
    if sizes.size and np.mean(sizes != 3) >= 0.5:
        return ("subdivide",)
    return ("remesh",)


def semi_regular(
    mesh,
    target_faces: int = 20_000,
    levels: int = LEVELS,
    boundary: str = "edge",
    project: bool = True,
    *,
    method: str = "auto",
    remesher: str = "auto",
    feature_angle: float | None = FEATURE_ANGLE,
    refine: bool = True,
    repair: bool = True,
    pairing: str = "auto",
    preserve_boundary: bool = False,
    tolerance: float = 0.05,
    progress=None,
) -> SemiRegular:
    """Any mesh in, an all-quad fine mesh with subdivision connectivity out.

    Parameters
    ----------
    mesh : Mesh or str or os.PathLike
        A triangle scan (closed or open, one or several components), an artist's
        quad-dominant base mesh (quads, triangles, n-gons), or a mesh that already has
        subdivision connectivity. Paths are read with :func:`mr.read_mesh`.
    target_faces : int, default 20000
        Wanted number of **fine** quads (``"remesh"`` only; the base gets about
        ``target_faces / 4**levels`` faces). Ignored by ``"subdivide"`` and ``"keep"``, whose
        size follows from the input.
    levels : int >= 1, default 2
        Catmull–Clark steps from the base to the fine mesh (``"keep"``: at most this many
        levels of subdivision connectivity are looked for).
    boundary : {"edge", "corner"}
        Catmull–Clark boundary rule (see :func:`mr.catmull_clark`).
    project : bool, default True
        ``"remesh"``: put the fine vertices on the scan (rim vertices on the scan's rim,
        feature vertices on its feature lines; see ``refine``). False: the plain subdivision
        surface.
    method : {"auto", "remesh", "subdivide"}
        ``"remesh"``: a scan (clean, quad-remesh, subdivide, project). ``"subdivide"``: the
        mesh is the base as it is (no projection; only an incoherent orientation is fixed, and
        reported). ``"auto"``: keep an all-quad mesh that :func:`mr.unsubdivide` accepts
        (``method_used == "keep"``), subdivide a mesh of which at least half the faces are not
        triangles, remesh the rest (triangle meshes).
    remesher : {"auto", "instant", "hybrid", "pairing"}
        How a scan becomes a quad base. ``"instant"``: Instant Meshes' field-aligned quads
        (``pynanoinstantmeshes``), per component, repaired and checked
        (:mod:`mr.remesh.instant`); a closed genus-0 component that fails becomes a tube of
        quad rings from tip to tip if it does not branch (:func:`mr.remesh.tubes.closed_tube`),
        any other falls back to pairing.
        ``"hybrid"``: as ``"instant"``, but a component whose quads lose thin parts of it (a
        tail, horns) keeps the quads elsewhere and gets those parts patched in, as tubes with
        a tip where they are tube-like (also the tubes cut off a patch that branches or
        folds), and with paired scan triangles elsewhere (see
        ``mr.remesh.instant.instant_base(patch=True)``: far fewer irregular vertices than
        pairing, more faces; on pymeshlab's cow half the folded fine faces, a larger max distance).
        ``"pairing"``: quadric decimation and triangle pairing (41–59 % irregular vertices).
        ``"auto"``: ``"instant"`` when the binding is installed, else ``"pairing"``; where
        Instant Meshes' quads had a component's topology but lost thin parts of it, so that
        it was paired, the ``"hybrid"`` base is made too (from the same Instant Meshes
        tries), both are fitted, and the one that meets more of
        :data:`mr.remesh.quality.GOALS` is kept (the paired one on a tie; the report says
        which). On pymeshlab's cow at 20 000 fine quads that takes about 5 s instead of 2
        and keeps the hybrid base (14.4 % irregular vertices instead of 57 %); at 8000 or
        fewer it keeps the paired one. Instant Meshes' quads change with the input's bits:
        the same cow moved or scaled (not by a power of 2) keeps the paired base.
    feature_angle : float or None, default 60
        Dihedral angle (degrees between adjacent face normals) above which scan edges are
        feature lines (``"remesh"``; only edges between smooth sides, whose triangles' other
        edges bend by less than a third of this or are as sharp themselves): Instant Meshes
        aligns its field to them, base edges on them are returned as ``result.base_features``
        (the crease edges of the base) and fine
        vertices on their children are projected onto the lines. None: no feature lines.
        ``"subdivide"`` tags base edges sharper than this angle only if it is given explicitly
        as a number other than the default.
    refine : bool, default True
        Fit level by level: every Catmull–Clark step of the fitted previous level is
        projected onto the scan (vertices the closest point moves far go along their normals
        instead), pulled onto parts of the scan it misses (thin tips, rim corners; the
        neighbourhood follows) and untangled where faces fold. A coarse level reaches into a
        thin part with a few large faces, so the fine level starts there (bunny: max distance
        0.21 % of the diagonal instead of 2.2 % for the plain projection). False: one
        closest-point projection of ``catmull_clark(base, levels)`` (what ``data/`` was made
        with).
    repair : bool, default True
        Repair non-manifold edges/vertices of a scan with pymeshlab; with False a non-manifold
        scan raises :class:`~mr.TopologyError`.
    pairing : {"auto", "pymeshlab", "greedy"}
        Triangle pairing of the ``"pairing"`` remesher (see :func:`mr.remesh.pairing.decimate_and_pair`).
    preserve_boundary : bool, default False
        pymeshlab's ``preserveboundary`` for the ``"pairing"`` remesher's decimation.
    tolerance : float, default 0.05
        ``"pairing"``: relative miss of ``target_faces`` that triggers one corrected decimation.
    progress : callable, optional
        ``progress(message)`` is called as each stage of a remesh starts (cleaning, the quad
        base, the fit), so that a caller can show where a long remesh is (:class:`mr.Editor`
        and ``mr edit`` / ``mr view`` pass theirs).

    Returns
    -------
    SemiRegular
        ``.fine``, ``.base``, ``.levels``, ``.method_used``, ``.remesher``, ``.report``,
        ``.base_features`` / ``.fine_features``, ``.quality()``, ``.distance``, ``.flipped``.

    Raises
    ------
    ParameterError
        Bad arguments, or a remesh to ``target_faces`` that this machine's memory could not
        hold (:data:`REMESH_BYTES_PER_QUAD` a fine quad at the least).
    MeshError
        The input has no faces; :class:`~mr.MeshFileError` for an unreadable file.
    FileNotFoundError
        ``mesh`` is a path that does not exist.
    TopologyError
        The input is non-manifold and ``repair=False`` (or ``method="subdivide"``), or it is
        non-orientable; the message names the input's edge, vertex or face.

    Examples
    --------
    >>> import mr
    >>> scan = mr.datasets.load_scan("bunny", 5000)
    >>> r = mr.semi_regular(scan, target_faces=4000, levels=1)
    >>> r.method_used, bool(r.fine.is_uniform and r.fine.face_sizes[0] == 4)
    ('remesh', True)
    >>> bool((mr.catmull_clark(r.base, 1).faces == r.fine.faces).all())
    True
    >>> mr.semi_regular(mr.shapes.cube(), levels=1).method_used  # a quad mesh is a base
    'subdivide'
    """
    target_faces, levels, boundary, pairing, tolerance, project, repair, preserve_boundary = _check_params(
        target_faces, levels, boundary, pairing, tolerance, project, repair, preserve_boundary)
    method = check_choice(method, "method", METHODS)
    remesher = check_choice(remesher, "remesher", REMESHERS)
    explicit_angle = feature_angle is not None and feature_angle != FEATURE_ANGLE
    if feature_angle is not None:
        feature_angle = check_real(feature_angle, "feature_angle", low=0.0, high=180.0,
                                   why="degrees between face normals")
    if progress is not None and not callable(progress):
        raise ParameterError(f"progress must be a callable taking a message, got {type(progress).__name__}")
    say = progress or (lambda message: None)
    t0 = time.perf_counter()
    src = _as_scan(mesh)
    welded, seams = src, ()
    if method != "remesh":  # (a remesh's cleaning merges duplicate vertices itself, and says so)
        welded, merged = weld_coincident(src)
        if merged:
            seams = (f"seams: {merged} duplicate boundary vertices merged, joining the faces that met there",)
    decision = _decide(welded, levels, boundary, seams) if method == "auto" else (method,)
    if decision[0] != "remesh":
        src = welded
    if decision[0] == "keep":
        _, found, coarse, fine, repairs = decision
        n, k = src.n_faces, len(found)
        return SemiRegular(
            fine=fine, base=coarse, levels=k, boundary=boundary, subdivided=fine, scan=src, unsubdivision=found[0],
            distance=np.zeros(src.n_vertices), flipped=np.zeros(n, bool), decimated=False, repairs=repairs,
            timings=dict(detect=time.perf_counter() - t0), method_used="keep",
            report=(f"kept: the mesh ({src.n_vertices} vertices, {n} quads) already has {k} level(s) "
                    f"of subdivision connectivity (base {coarse.n_faces} faces); "
                    + ("; ".join(repairs) if repairs else "nothing changed")))
    if decision[0] == "subdivide":
        return _subdivide(src, levels, boundary, feature_angle if explicit_angle else None, t0, seams)
    refine = check_flag(refine, "refine")
    if target_faces < MIN_BASE_FACES * 4 ** levels:  # (the base would round up to far more fine quads)
        most = max(0, int(np.floor(np.log(target_faces / MIN_BASE_FACES) / np.log(4))))
        raise ParameterError(f"target_faces={target_faces} at levels={levels} leaves {target_faces / 4 ** levels:.2g} "
                             f"base faces (a base needs at least {MIN_BASE_FACES}): use levels <= {most}"
                             + (f", or target_faces >= {MIN_BASE_FACES * 4 ** levels}" if levels <= 12 else ""))
    # refused before the work where the machine's memory cannot hold it (a 100M-quad request ran
    # for minutes into 9 GB and more): a remesh peaked at 1.9–3.5 kB a fine quad here (80k–320k
    # quads of pymeshlab's bunny, read to result), of which 1 kB is the bound
    check_output_size(target_faces, f"a remesh to target_faces={target_faces:,} fine quads", REMESH_BYTES_PER_QUAD,
                      limit_name="target_faces")
    frame = _unit_frame(src)
    if frame is not None:  # remeshed in a unit frame, the result put back where the scan is
        c, d = frame
        res = _remesh(src.with_vertices((src.vertices - c) / d), target_faces, levels, boundary, project,
                      remesher, feature_angle, repair, pairing, preserve_boundary, tolerance, t0, refine, say)
        back = {k: getattr(res, k).with_vertices(getattr(res, k).vertices * d + c)
                for k in ("fine", "base", "subdivided", "scan")}
        return res._replaced(distance=res.distance * d, **back)
    return _remesh(src, target_faces, levels, boundary, project, remesher, feature_angle, repair,
                   pairing, preserve_boundary, tolerance, t0, refine, say)


def _counted(notes) -> list:
    """The notes in order of first appearance, repeats counted (``"… (× 12)"``): a scan of
    many specks gets one line per kind of repair, not one per speck.

    Examples
    --------
    >>> _counted(["a", "b", "a"])
    ['a (× 2)', 'b']
    """
    seen: dict = {}
    for note in notes:
        seen[note] = seen.get(note, 0) + 1
    return [note if k == 1 else f"{note} (× {k})" for note, k in seen.items()]


def _unit_frame(mesh: Mesh):
    """(centre, diagonal) of a scan far from the origin or of extreme size, else None.

    Instant Meshes works in float32 (a scan 10⁶ of its sizes from the origin, in world
    coordinates, has no digits left for its shape: its field grows without end), and
    pymeshlab's null-face test is absolute (a 10⁻¹²⁰-sized scan is all null faces): such a
    scan is remeshed centred and scaled to a unit diagonal. Scans of ordinary size near the
    origin are remeshed as they are (the same bits as ever).
    """
    lo, hi = mesh.vertices.min(axis=0), mesh.vertices.max(axis=0)
    c, d = 0.5 * lo + 0.5 * hi, bbox_diagonal(np.stack([lo, hi]))
    if d == 0.0 or (1e-4 <= d <= 1e6 and float(np.abs(c).max()) <= 100.0 * d):
        return None
    return c, d


def _subdivide(src: Mesh, levels, boundary, feature_angle, t0, repairs=()):
    src.require_manifold("semi_regular(method='subdivide') on the input mesh")
    repairs = tuple(repairs)
    base = src
    if not src.is_consistently_oriented:
        base, n = orient_coherently(src, what="the input mesh")
        repairs += (f"orientation: {n} faces of the input reversed to agree with their neighbours",)
    t1 = time.perf_counter()
    sharp = feature_edges(base, feature_angle) if feature_angle is not None else np.zeros(0, np.int64)
    feats = base.edges[sharp]
    if feats.size:
        # the feature edges become infinitely sharp creases of the base, as on the remesh path
        # (on top of the input's own sharpness, which is kept)
        es = np.array(base.edge_sharpness)
        es[sharp] = INFINITE
        base = base.with_sharpness(edge_sharpness=es, vertex_sharpness=np.array(base.vertex_sharpness))
    fine = catmull_clark(base, levels, boundary)
    sizes = np.bincount(base.face_sizes)
    names = {3: "triangle", 4: "quad"}
    mix = ", ".join(f"{c} {names.get(k, f'{k}-gon')}{'s' if c != 1 else ''}" for k, c in enumerate(sizes) if c)
    report = (f"subdivided: the input ({base.n_vertices} vertices; {mix}) is the base, "
              f"{levels} Catmull–Clark level(s) -> {fine.n_faces} quads (no projection)")
    if feats.size:
        report += f"; {len(feats)} edges sharper than {feature_angle:g}° tagged as infinitely sharp creases"
    if repairs:
        report += "; " + "; ".join(repairs)
    return SemiRegular(
        fine=fine, base=base, levels=levels, boundary=boundary, subdivided=fine, scan=src,
        distance=np.zeros(fine.n_vertices), flipped=np.zeros(fine.n_faces, bool), decimated=False,
        repairs=repairs, timings=dict(subdivide=time.perf_counter() - t1, total=time.perf_counter() - t0),
        method_used="subdivide", feature_angle=feature_angle, base_features=feats,
        fine_features=level_features(base, levels, boundary, feats), report=report)


def _pairing_base(scan_mesh, target_faces, levels, pairing, preserve_boundary, tolerance):
    """The decimate-and-pair base of the whole scan (the remesher before Instant Meshes)."""
    per_tri = 2 * 4 ** (levels - 1)  # fine quads per decimated triangle when all pair up
    want = max(1, int(round(target_faces / per_tri)))
    decimated = scan_mesh.n_faces > want
    base, t_dec, t_pair, note = decimate_and_pair(scan_mesh, want if decimated else None, pairing, preserve_boundary)
    if decimated:
        got = int(base.n_corners) * 4 ** (levels - 1)
        if abs(got / target_faces - 1) > tolerance:
            want2 = max(1, int(round(want * target_faces / got)))
            if want2 < scan_mesh.n_faces:
                base, t_dec2, t_pair2, note = decimate_and_pair(scan_mesh, want2, pairing, preserve_boundary)
                t_dec += t_dec2
                t_pair += t_pair2
    return base, decimated, t_dec, t_pair, note


def _remesh(src, target_faces, levels, boundary, project, remesher, feature_angle, repair,
            pairing_mode, preserve_boundary, tolerance, t0, refine=True, say=lambda message: None):
    """The remesh path of :func:`semi_regular`: clean the scan, make a quad base, fit it.

    With ``remesher="auto"``, where Instant Meshes' quads had a component's topology but lost
    thin parts of it (a tail, horns) at every size, so that it was paired, the hybrid base
    (those quads, the lost parts patched: :func:`mr.remesh.instant.patched_part`) is fitted
    too, and the one that meets more of :data:`mr.remesh.quality.GOALS` is kept (the paired
    one on a tie: on pymeshlab's cow at 20 000 fine quads the hybrid meets 3 of 4, the paired
    one 2; at 4000 and 8000 the paired one meets more).
    """
    say(f"cleaning the scan ({src.n_vertices:,} vertices, {src.n_faces:,} faces)")
    scan_mesh, repairs = clean_scan(src, repair=repair)
    repairs = list(repairs)
    # holes shorter than a base face's rim cannot stay holes in the base (its decimation tears
    # at them): they are closed, and said so
    area = float(np.linalg.norm(face_vector_areas(scan_mesh, scan_mesh.vertices), axis=1).sum())
    base_edge = np.sqrt(area / max(1.0, target_faces / 4 ** levels))
    scan_mesh, closed = fill_small_holes(scan_mesh, SMALL_HOLE_EDGES * base_edge)
    if closed:
        repairs.append(f"closed {closed} hole(s) of the scan with rims shorter than {SMALL_HOLE_EDGES:g} base edges "
                       f"({SMALL_HOLE_EDGES * base_edge:.3g}): a base cannot keep them")
    t_clean = time.perf_counter() - t0
    compare = remesher == "auto"
    if remesher == "auto":
        remesher = "instant" if instant.available() else "pairing"
    t1 = time.perf_counter()
    n_base = max(1, target_faces / 4 ** levels)
    parts_text = f" in {scan_mesh.n_components} components" if scan_mesh.n_components > 1 else ""
    if remesher == "pairing":
        say(f"quad base of about {n_base:,.0f} faces{parts_text}: quadric decimation and triangle pairing")
        base, decimated, t_dec, t_pair, note = _pairing_base(
            scan_mesh, target_faces, levels, pairing_mode, preserve_boundary, tolerance)
        bases = [(base, "pairing", [note] if note else [])]
        timings = dict(clean=t_clean, decimate=t_dec, pair=t_pair)
    else:
        say(f"quad base of about {n_base:,.0f} faces{parts_text}: Instant Meshes' field-aligned quads")
        bases = _instant_bases(scan_mesh, n_base, remesher, feature_angle, pairing_mode, preserve_boundary, compare)
        decimated = True
        timings = dict(clean=t_clean, remesh=time.perf_counter() - t1)
    fitted = [_fitted(scan_mesh, base, used, decimated, repairs + notes, dict(timings), target_faces, levels,
                      boundary, project, feature_angle, refine, t0, say)
              for base, used, notes in bases]
    if len(fitted) == 1:
        return fitted[0]
    paired, patched = fitted
    t_compare = time.perf_counter()
    met, met_alt = _quality_mod.goals_met(paired.quality()), _quality_mod.goals_met(patched.quality())
    keep = patched if met_alt > met else paired
    note = (f"compared with the base whose lost thin parts were patched ({patched.remesher}, {patched.base.n_faces} "
            f"faces): it meets {met_alt} of the {len(_quality_mod.GOALS)} quality goals, the paired one {met}; kept "
            f"the {'patched' if keep is patched else 'paired'} one")
    # (compare: the other base's fit and both bases' quality measures)
    other = patched if keep is paired else paired
    timings = dict(keep.timings, compare=other.timings["project"] + other.timings["subdivide"]
                   + time.perf_counter() - t_compare, total=time.perf_counter() - t0)
    return keep._replaced(repairs=keep.repairs + (note,), report=keep.report + f"\nrepair: {note}", timings=timings)


def _instant_bases(scan_mesh, n_base, remesher, feature_angle, pairing_mode, preserve_boundary, compare):
    """Instant Meshes' quads per component, failed components as closed tubes or paired:
    ``[(base, used, notes)]``, and with ``compare`` a second entry where the paired
    components whose quads only lost parts are patched instead (if any patch holds)."""
    parts, failed, notes = instant.instant_base(
        scan_mesh, n_base, crease_angle=feature_angle or 0.0, patch=remesher == "hybrid")
    used = "hybrid" if any(instant.PATCHED in note for note in notes) else "instant"
    fell = []  # per failed component: (its base, "tube" or "pairing", notes, (patch, note) or None)
    for piece, share, why, partial in failed:
        where = "the scan" if scan_mesh.n_components == 1 else f"a component of {piece.n_faces} triangles"
        # a closed genus-0 part that is not branching gets a tube of quad rings from tip to
        # tip with 8 irregular vertices, the fewest a quad mesh of it can have (pairing
        # leaves about half of them irregular)
        b, note = tubes.closed_tube(piece, share)
        if b is not None:
            fell.append((b, "tube", [f"{where}: {why}; {note} instead"], None))
            continue
        want = max(1, int(round(2 * share)))
        b, _, _, note = decimate_and_pair(piece, want if piece.n_faces > want else None,
                                          pairing_mode, preserve_boundary)
        said = [f"{where}: {why}; decimated and paired instead"] + ([note] if note else [])
        patch = None
        if compare and partial:
            q, what = instant.patched_part(piece, share, partial, where)
            if q is not None:
                patch = (q, what)
            else:
                said.append(f"{where}: its lost thin parts could not be patched instead ({what})")
        fell.append((b, "pairing", said, patch))

    def named(first, kinds):
        return "+".join(([first] if first else []) + [kind for kind in ("tube", "pairing") if kind in kinds])

    bases = [(_concat(parts + [b for b, _, _, _ in fell]), named(used if parts else None, [k for _, k, _, _ in fell]),
              notes + [x for _, _, said, _ in fell for x in said])]
    if any(patch for _, _, _, patch in fell):
        alt = [(patch[0], None, [patch[1]]) if patch else (b, kind, said) for b, kind, said, patch in fell]
        bases.append((_concat(parts + [b for b, _, _ in alt]), named("hybrid", [k for _, k, _ in alt if k]),
                      notes + [x for _, _, said in alt for x in said]))
    return bases


def _fitted(scan_mesh, base, used, decimated, repairs, timings, target_faces, levels, boundary, project,
            feature_angle, refine, t0, say):
    """The :class:`SemiRegular` of a quad ``base`` of ``scan_mesh``: features tagged,
    subdivided, fitted to the scan, reported."""
    base.require_manifold("semi_regular: the quad base")  # never fails for a checked base
    base_feats, lines = (base_features(base, scan_mesh, feature_angle) if feature_angle is not None
                         else (np.zeros((0, 2), np.int64), np.zeros((0, 2), np.int64)))
    if len(base_feats):  # the feature lines become infinitely sharp creases of the base
        base = base.with_sharpness(edge_sharpness=(base_feats, INFINITE))
    t2 = time.perf_counter()
    subdivided = catmull_clark(base, levels, boundary)
    fine_feats = level_features(base, levels, boundary, base_feats)
    timings["subdivide"] = time.perf_counter() - t2
    t3 = time.perf_counter()
    untangled = attracted = unfolded = 0
    if project:
        say(f"{levels} Catmull–Clark level(s) of the {base.n_faces:,}-face base, "
            f"{'fitted level by level' if refine else 'projected'} to the scan")
        if refine:
            fine, _, (attracted, untangled, unfolded) = fit_levels(base, scan_mesh, levels, boundary, base_feats, lines)
            P = fine.vertices
        else:
            P = project_onto(subdivided, scan_mesh, fine_feats, lines)
        fine = subdivided.with_vertices(P)
        distance = np.linalg.norm(P - subdivided.vertices, axis=1)
        flipped = np.einsum("ij,ij->i", face_vector_areas(subdivided), face_vector_areas(fine)) < 0
    else:
        fine = subdivided
        distance = np.zeros(subdivided.n_vertices)
        flipped = np.zeros(subdivided.n_faces, bool)
    timings["project"] = time.perf_counter() - t3
    timings["total"] = time.perf_counter() - t0
    how = {**FALLBACKS, "instant": "Instant Meshes' field-aligned quads", "pairing": "decimated and paired triangles",
           "hybrid": "Instant Meshes' field-aligned quads, lost thin parts patched with tubes or paired triangles",
           }.get(used.split("+")[0], used)
    fallbacks = used.split("+")[1:]
    if fallbacks:
        how += " (some components: " + ", ".join(FALLBACKS[x] for x in fallbacks) + ")"
    lines_txt = [
        f"remeshed: scan {scan_mesh.n_vertices} vertices / {scan_mesh.n_faces} triangles "
        f"({scan_mesh.n_components} component(s), {'closed' if scan_mesh.is_closed else 'open'}) -> base "
        f"{base.n_faces} faces ({how}, {irregular_fraction(base):.1%} irregular interior vertices) -> "
        f"{levels} Catmull–Clark level(s) -> {fine.n_faces} quads"
        + (" projected onto the scan" if project else ""),
    ]
    if len(base_feats):
        lines_txt.append(f"feature lines (> {feature_angle:g}°): {len(base_feats)} base edges tagged")
    if attracted:
        lines_txt.append(f"{attracted} fine vertices pulled onto parts of the scan the fine surface missed")
    if untangled:
        lines_txt.append(f"fold repair: {untangled} fine vertex moves")
    if unfolded:
        lines_txt.append(f"{unfolded} fine vertex moves off the scan (within {UNFOLD_BUDGET:.2%} of the diagonal, "
                         "of the scan and of its feature lines) to smooth out folds the scan has itself")
    repairs = _counted(repairs)
    lines_txt += [f"repair: {r}" for r in repairs]
    if fine.n_faces > 2 * target_faces:
        lines_txt.append(f"note: {fine.n_faces} fine quads, {fine.n_faces / target_faces:.1f}× the {target_faces} asked "
                         f"for: every one of the scan's {scan_mesh.n_components} component(s) needs a base of its own "
                         "(weld the scan's vertices if its parts should be one surface)")
    return SemiRegular(
        fine=fine, base=base, levels=levels, boundary=boundary, subdivided=subdivided, scan=scan_mesh,
        distance=distance, flipped=flipped, decimated=bool(decimated), repairs=tuple(repairs),
        timings=timings, method_used="remesh", remesher=used, feature_angle=feature_angle,
        base_features=base_feats, fine_features=fine_feats, report="\n".join(lines_txt))
