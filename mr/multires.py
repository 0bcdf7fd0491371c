"""Multiresolution decomposition by repeated reverse Catmull–Clark (paper §5.2, Figure 13 a–b).

``decompose(fine, levels)`` peels ``levels`` Catmull–Clark levels off a fine quad mesh with
subdivision connectivity: at every level the fine mesh is unsubdivided
(:func:`mr.reverse.unsubdivide`), reversed (:func:`mr.reverse.reverse_catmull_clark`) and the
residual kept as :class:`~mr.reverse.Details`. :meth:`Multires.reconstruct` runs the pyramid
back up, ``F_{j+1} = P̃_j C_j + D_j``, and is lossless (to rounding) for any reverse method and
either detail frame; given edited coarse positions it returns the edited fine mesh, with local
frame details following the edit.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from ._core.scratch import Scratch
from ._core.validation import check_choice, check_int, real_array
from .errors import ROUND_TRIP_TOLERANCE, ConditioningWarning, MeshError, ParameterError, TopologyError
from .mesh import Mesh
from .reverse import DETAIL_FRAMES, REVERSE_METHODS, Details, Unsubdivision, fine_details, reverse_positions, unsubdivide
from .reverse.connectivity import sharpness_vertex_points

__all__ = ["Multires", "decompose", "reverse_levels"]


@dataclass(eq=False)
class Multires:
    """A Catmull–Clark multiresolution pyramid.

    Attributes
    ----------
    coarse : Mesh
        The coarsest mesh (reversed positions).
    details : list of Details
        One per level, **coarsest first, finest last**: ``details[j]`` lives on the vertices of
        ``unsubdivisions[j].fine`` (in that mesh's own vertex order).
    unsubdivisions : list of Unsubdivision
        Per level, coarsest first: the topology (coarse mesh, roles, permutation and the
        ``CatmullClark`` operator ``unsubdivisions[j].subdivision``).
    fine : Mesh
        The input mesh.
    method : str
        The reverse method used.

    Examples
    --------
    >>> import mr
    >>> fine = mr.catmull_clark(mr.shapes.torus(4, 6), 2)
    >>> mres = mr.decompose(fine, 2)
    >>> mres.levels, [m.n_vertices for m in mres.meshes]
    (2, [24, 96, 384])
    >>> [d.vectors.shape[0] for d in mres.details]  # coarsest first
    [96, 384]
    """

    coarse: Mesh
    details: list
    unsubdivisions: list
    fine: Mesh
    method: str
    # per level, the buffer P̃_j C_j is written into by reconstruct (memory the pyramid keeps,
    # 24 bytes per vertex of the level: see mr._core.scratch); decompose hands over the ones
    # it wrote its own P̃_j C_j into, so that a first reconstruction maps no fresh memory there
    _bases: list | None = field(default=None, repr=False)

    def __post_init__(self):
        if self._bases is None:
            self._bases = [Scratch() for _ in self.details]

    @property
    def levels(self) -> int:
        """Number of Catmull–Clark levels between :attr:`coarse` and :attr:`fine` (``len(details)``)."""
        return len(self.details)

    @property
    def operators(self) -> list:
        """The ``CatmullClark`` operator of every level, coarsest first."""
        return [u.subdivision for u in self.unsubdivisions]

    @property
    def meshes(self) -> list:
        """Topology (Mesh) of every level, coarsest first, ending with the fine mesh."""
        return [self.coarse] + [u.fine for u in self.unsubdivisions]

    def reconstruct(self, coarse=None, *, upto: int | None = None) -> Mesh:
        """Run the pyramid back up: ``F_{j+1} = P̃_j C_j + D_j``.

        Parameters
        ----------
        coarse : (n_coarse, 3) array_like of float, optional
            Edited coarse positions (default: :attr:`coarse`'s own).
        upto : int, optional
            Stop after this many levels (default: all, giving the fine mesh).

        Returns
        -------
        Mesh
            The fine mesh with the input's faces (identical arrays) and vertex order; exactly
            the input vertices (to rounding) if ``coarse`` is not given.

        Examples
        --------
        >>> import mr
        >>> fine = mr.catmull_clark(mr.shapes.torus(4, 6), 2)
        >>> mres = mr.decompose(fine, 2, "least-squares")
        >>> bool(np.allclose(mres.reconstruct().vertices, fine.vertices))
        True
        >>> mres.reconstruct(upto=1).n_vertices
        96
        """
        nc = self.coarse.n_vertices
        if coarse is None:
            C = self.coarse.vertices
        else:
            C = real_array(coarse, f"coarse (an ({nc}, 3) array)")
        if C.shape != (nc, 3):
            raise ParameterError(f"coarse must have shape {(nc, 3)}, got {C.shape}")
        n_up = self.levels if upto is None else check_int(upto, "upto", 0, self.levels)
        if n_up == 0:
            return self.coarse.with_vertices(C)
        for us, det, scratch in zip(self.unsubdivisions[:n_up], self.details[:n_up], self._bases):
            with scratch.lend((us.n_fine, 3)) as base:
                C = det.add_to(us.fine, us.apply(C, out=base))
        return us.fine.with_vertices(C, copy=False)  # (C is a fresh array: no copy)


def decompose(mesh: Mesh, levels=1, method: str = "exact", details: str = "local", *,
              lam: float = 0.3, boundary: str = "edge", prefer: str = "auto",
              edge_sharpness=None, vertex_sharpness=None) -> Multires:
    """Decompose a fine quad mesh into a coarse mesh plus per-level details (paper §5.2).

    Repeated :func:`~mr.reverse.reverse_catmull_clark`: ``F_{j+1} = P̃_j C_j + D_j`` at every
    level (docs/design.md §1, §7).

    Parameters
    ----------
    mesh : Mesh
        Fine all-quad mesh with ``levels`` levels of Catmull–Clark subdivision connectivity.
    levels : int >= 1 or "max"
        Levels to remove; ``"max"`` goes down until :func:`~mr.reverse.unsubdivide` fails or
        the coarse mesh is not all quads (a mesh with non-quad faces cannot be unsubdivided).
    method : {"exact", "least-squares", "smooth"}
        Reverse method per level (see :func:`~mr.reverse.reverse_catmull_clark`).
    details : {"local", "global"}
        Detail storage: local frames of the subdivided coarse surface (the default; they
        follow edits, docs/design.md §5) or global vectors.
    lam, boundary, prefer :
        Passed to the reverse / unsubdivide.
    edge_sharpness, vertex_sharpness : optional
        The creases of the **coarsest** mesh, as ``(pairs, values)`` / ``(ids, values)`` in the
        input mesh's vertex ids of the coarsest vertices (for a mesh made by
        ``catmull_clark(base, L)`` these are the base's own ids; docs/design.md §8). Every
        level's sharpness is then the larger of what its fine mesh shows and the given one
        decayed down the pyramid (``s − j`` at level j), so semi-sharp creases that decayed to
        0 before the fine level are reversed exactly. Without them each level reads its
        sharpness from the level above (see :func:`~mr.reverse.unsubdivide`). Needs an
        integer ``levels``.

    Returns
    -------
    Multires

    Raises
    ------
    TopologyError
        If an integer ``levels`` cannot be removed (naming the level and the failing face).

    Examples
    --------
    >>> import mr
    >>> mres = decompose(mr.catmull_clark(mr.shapes.cube(), 2), "max")
    >>> mres.levels, mres.coarse.n_vertices, mres.details[0].frame
    (2, 8, 'local')
    """
    check_choice(details, "details", DETAIL_FRAMES)
    dets: list[Details] = []
    unsubs: list[Unsubdivision] = []
    bases: list[Scratch] = []
    cur = mesh
    for us, C in reverse_levels(mesh, levels, method, lam=lam, boundary=boundary, prefer=prefer,
                                edge_sharpness=edge_sharpness, vertex_sharpness=vertex_sharpness):
        bases.append(Scratch())
        with bases[-1].lend((us.n_fine, 3)) as base:
            dets.append(fine_details(us, C, details, base_out=base))
        unsubs.append(us)
        cur = us.coarse.with_vertices(C)
    return Multires(coarse=cur, details=dets[::-1], unsubdivisions=unsubs[::-1], fine=mesh, method=method,
                    _bases=bases[::-1])


def reverse_levels(mesh: Mesh, levels=1, method: str = "exact", *, lam: float = 0.3, boundary: str = "edge",
                   prefer: str = "auto", edge_sharpness=None, vertex_sharpness=None, on_topology=None,
                   unsubdivision=None):
    """Peel Catmull–Clark levels off ``mesh``, finest first: the loop of :func:`decompose`.

    Yields each level's topology and reversed coarse positions as soon as they are known,
    without details, so that a caller building its own per-level state (the editor's pyramid)
    can release a level before the next one is made.

    Parameters
    ----------
    mesh, levels, method, lam, boundary, prefer, edge_sharpness, vertex_sharpness :
        As in :func:`decompose`.
    on_topology : callable, optional
        Called with each level's unsubdivision as soon as its topology is known, before its
        positions are reversed (the editor starts making the level's operators there, on
        another thread).
    unsubdivision : Unsubdivision, optional
        The finest level's topology found before over ``mesh`` itself, as this call would
        find it (what :func:`mr.semi_regular` found keeping a mesh): reversed instead of found
        again. (Only the finest: the next levels are found over reversed positions, and which
        of several valid labellings ``prefer="auto"`` takes depends on them.)

    Yields
    ------
    unsubdivision : Unsubdivision
        The level's topology; ``unsubdivision.fine`` carries the positions being reversed
        (``mesh`` itself first).
    C : (n_coarse, 3) float64
        The reversed positions of ``unsubdivision.coarse``: the fine positions of the next
        level.

    Raises
    ------
    TopologyError
        If an integer ``levels`` cannot be removed (naming the level and the failing face).

    Examples
    --------
    >>> import mr
    >>> fine = mr.catmull_clark(mr.shapes.torus(4, 6), 2)
    >>> [(us.n_fine, C.shape[0]) for us, C in reverse_levels(fine, 2)]
    [(384, 96), (96, 24)]
    """
    check_choice(method, "method", REVERSE_METHODS)
    want = None  # "max"
    if not (isinstance(levels, str) and levels == "max"):
        try:
            want = check_int(levels, "levels", 1)
        except ParameterError:
            raise ParameterError(f"levels must be a positive integer or 'max', got {levels!r}") from None
    given = None  # the levels' topology, when the coarsest creases are given, or found before
    if edge_sharpness is not None or vertex_sharpness is not None:
        if want is None:
            raise ParameterError("edge_sharpness/vertex_sharpness of the coarsest mesh need an integer levels")
        given = _topology_with_base_sharpness(mesh, want, boundary, prefer, edge_sharpness, vertex_sharpness)
    elif unsubdivision is not None and unsubdivision.fine is not mesh:
        raise ParameterError("unsubdivision must be the finest level found over this mesh")
    amplification = []
    cur = mesh
    while want is None or len(amplification) < want:
        if given is not None:
            us = given[len(amplification)]
            if amplification:  # its fine positions are the ones just reversed
                us.fine = cur
                us._cache.clear()
        elif unsubdivision is not None:
            us, unsubdivision = unsubdivision, None
        else:
            us = _unsubdivide_level(cur, len(amplification), want, levels, boundary, prefer)
            if us is None:
                break
        del cur
        if on_topology is not None:
            on_topology(us)
        C = reverse_positions(us, method, lam=lam)
        amplification.append(us.amplification)
        yield us, C
        cur = us.coarse.with_vertices(C)
        us = C = None  # the caller may release the level before the next one is made
    _warn_amplification(method, amplification)


def _unsubdivide_level(cur, n, want, levels, boundary, prefer, vertex_points=None):
    """The unsubdivision of ``cur``, the fine mesh of level ``n`` (0 = the input); None where
    ``levels="max"`` stops. ``vertex_points``: fine vertices that must be vertex points (the
    ones given creases name)."""
    if want is None and (cur.n_faces == 0 or np.any(cur.face_sizes != 4)):
        return None
    try:
        # where more levels are wanted, "auto" takes an all-quad coarse mesh when there is one
        # (on a noisy scan the dual with n-gons can have the smaller details, and then no
        # further level could be removed)
        us = unsubdivide(cur, prefer=prefer, boundary=boundary, vertex_points=vertex_points,
                         coarse_quads=want is None or n + 1 < want)
    except TopologyError as exc:
        if want is None and n:
            return None
        err = TopologyError(f"level {n + 1} of {levels}: {exc}")
        err.vertex_points = getattr(exc, "vertex_points", None)
        raise err from None
    return us


def _warn_amplification(method, amplification):
    if method == "exact" and amplification:
        # Rounding in the fine positions reaches the coarse ones amplified by Π ‖A_j‖∞; the
        # reconstruction stays exact regardless (the details absorb it).
        amp = float(np.prod(amplification))
        err = np.finfo(float).eps * amp
        if err > ROUND_TRIP_TOLERANCE:
            warnings.warn(
                f"decompose: {len(amplification)} levels of exact reverse amplify rounding by up to {amp:.3g} "
                f"(estimated coarse-position error {err:.1e} relative, above {ROUND_TRIP_TOLERANCE:g}); "
                f"reconstruct() is still exact, but coarse positions recovered from exact "
                f"Catmull–Clark data may be off by that much. Use fewer levels or method='least-squares'.",
                ConditioningWarning, stacklevel=3)


def _topology_with_base_sharpness(mesh, levels, boundary, prefer, edge_s, vertex_s):
    """The unsubdivisions of every level (finest first) with the coarsest creases given: the
    topology first, then the sharpness top-down (docs/design.md §8); the reverse follows."""
    from .creases import decrement, sharpness_array, sharpness_ids

    for given, what in ((edge_s, "edge_sharpness"), (vertex_s, "vertex_sharpness")):
        if given is not None and not (isinstance(given, (tuple, list)) and len(given) == 2):
            raise ParameterError(f"{what} must be a pair (ids, sharpness values), got {given!r:.60}")
    # 1. topology of every level (finest first); positions of the vertex points only. The
    # vertices the creases name must be vertex points at every level (the base's own vertices),
    # which fixes each level's labeling where several fit.
    unsubs: list[Unsubdivision] = []
    cur = mesh
    to_top = np.arange(mesh.n_vertices)
    named = sharpness_vertex_points(mesh.n_vertices, edge_s, vertex_s)
    given = named  # (their input ids, in the order of named)
    for j in range(levels):
        try:
            us = _unsubdivide_level(cur, j, levels, levels, boundary, prefer, named)
        except TopologyError as exc:
            if getattr(exc, "vertex_points", None) is None:
                raise
            a, b = (int(given[np.flatnonzero(named == v)[0]]) for v in exc.vertex_points)
            raise TopologyError(
                f"edge_sharpness/vertex_sharpness: vertices {a} and {b} of the input cannot both be "
                f"coarsest-level vertices (no labelling of level {j + 1} of {levels} makes both vertex "
                "points)") from None
        unsubs.append(us)
        to_top = to_top[us.vertex_of]
        if named is not None:  # (vertex points by construction: their coarse ids)
            at = np.full(us.n_fine, -1, np.int64)
            at[us.vertex_of] = np.arange(us.n_coarse)
            named = at[named]
        cur = us.coarse
    # 2. the coarsest sharpness: read, then the caller's (input ids -> coarsest ids)
    base = unsubs[-1].coarse
    from_top = np.full(mesh.n_vertices, -1, np.int64)
    from_top[to_top] = np.arange(base.n_vertices)

    def ids(a, what):
        a = sharpness_ids(a, what.split("_")[0])
        if a.size == 0:  # (none: [] or an empty float array, as a saved session writes them)
            return np.zeros((0, 2) if what == "edge_sharpness" else 0, np.int64)
        out = np.flatnonzero(((a < 0) | (a >= mesh.n_vertices)).reshape(-1))
        if out.size:
            raise MeshError(f"{what}: id {int(a.reshape(-1)[out[0]])} is not a vertex of the input mesh "
                            f"(0..{mesh.n_vertices - 1})")
        finer = np.flatnonzero((from_top[a] < 0).reshape(-1))
        if finer.size:
            raise MeshError(f"{what}: vertex {int(a.reshape(-1)[finer[0]])} of the input mesh is not a vertex of the "
                            f"coarsest level (the ids must be coarsest-level vertices)")
        return from_top[a]

    es, vs = np.array(base.edge_sharpness), np.array(base.vertex_sharpness)
    # the given sharpness raises what the levels show, never lowers it: a coarse edge below its
    # children's decayed sharpness is a pyramid no uniform creasing makes
    if edge_s is not None:
        pairs = ids(edge_s[0], "edge_sharpness")
        given = sharpness_array(base, (pairs, edge_s[1]), "edge", shown_ids=edge_s[0])
        sel = sharpness_array(base, (pairs, 1.0), "edge") > 0
        es[sel] = np.maximum(es[sel], given[sel])
    if vertex_s is not None:
        vid = ids(np.asarray(vertex_s[0]).reshape(-1), "vertex_sharpness")
        given = sharpness_array(base, (vid, vertex_s[1]), "vertex", shown_ids=np.asarray(vertex_s[0]).reshape(-1))
        vs[vid] = np.maximum(vs[vid], given[vid])
    # 3. top-down: level j+1 = max(read, decay of level j along the children)
    for j in range(levels - 1, -1, -1):
        us = unsubs[j]
        _set_coarse(us, us.coarse.with_sharpness(edge_sharpness=es, vertex_sharpness=vs))
        if j == 0:
            break
        nxt = unsubs[j - 1].coarse  # = us.fine's topology
        r, par = us.roles, us.parent
        fe = nxt.edges
        ra, rb = r[fe[:, 0]], r[fe[:, 1]]
        child = (ra + rb) == 1
        epnt = np.where(ra == 1, fe[:, 0], fe[:, 1])
        dec = np.zeros(nxt.n_edges)
        dec[child] = decrement(es)[par[epnt[child]]]
        vdec = np.where(r == 0, decrement(vs)[np.where(r == 0, par, 0)], 0.0)
        es = np.maximum(nxt.edge_sharpness, dec)
        vs = np.maximum(nxt.vertex_sharpness, vdec)
    return unsubs


def _set_coarse(us, coarse):
    us.coarse = coarse
    for key in ("subdivision", "rules"):
        us.__dict__.pop(key, None)
    us._cache.clear()
