"""Subdivision connectivity: :func:`unsubdivide` and its result :class:`Unsubdivision`.

Given the labelling (:mod:`mr.reverse.labelling`), everything is checked on the fine quads
alone (docs/design.md §6, "Unsubdivide"): quads are (V, E, F, E), edge points lie on one or two
coarse faces that traverse the coarse edge in opposite directions, face points close one fan,
coarse faces repeat no vertex, no two edge points join the same two coarse vertices, and every
vertex point has one fan of quads (so the coarse mesh is manifold and its Catmull–Clark faces
are the fine faces). These checks run once per edge point (its one or two e1- and e2-quads,
matched by face, give every quad its successor around the face point) and by walking all face
points, and all vertex fans, in lockstep — a handful of whole-array passes, with the corners
as contiguous int32 rows. Where several labellings fit (always for a closed component:
Catmull–Clark connectivity is self-dual; also the "shifted" labellings of a torus grid), the
one whose exact reverse leaves the smallest details wins. The coarse edge topology,
``CatmullClark(coarse)`` and the Catmull–Clark-order maps of :class:`Unsubdivision` are built
only when asked for.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph

from .._core.validation import as_points, check_choice, check_flag, check_mesh
from ..errors import ParameterError, TopologyError
from ..mesh import Mesh, bbox_diagonal, faces_repeating_a_vertex
from ..subdivision import BOUNDARY_RULES, CatmullClark
from .labelling import PREFER, Labels, estimate_scores, rotate_quads
from .rules import QuadRules

__all__ = ["Unsubdivision", "unsubdivide"]


class Unsubdivision:
    """Subdivision connectivity of a fine all-quad mesh (the result of :func:`unsubdivide`).

    The precompute class of the reverse (docs/design.md §3): :meth:`apply` maps coarse
    positions to fine positions ``P̃ C`` in the fine mesh's own vertex order, :meth:`subdivide`
    gives the fine Mesh. Everything a reverse needs is kept quad-locally (the fine quads
    rotated to (V, E, F, E) and their coarse corners, :attr:`rules`), so
    :func:`~mr.reverse.reverse_catmull_clark` and :meth:`apply` run without the coarse mesh's
    edge topology; the attributes in Catmull–Clark order (``subdivision``, ``parent``,
    ``edge_point``, ``cc_to_fine``, ``fine_to_cc``) are built on first use.

    Attributes
    ----------
    fine : Mesh
        The input fine mesh (unchanged).
    coarse : Mesh
        Coarse topology; its positions are the fine positions of the vertex points.
        Coarse vertex ``i`` is the ``i``-th vertex point in fine order, coarse face ``f`` the
        ``f``-th face point in fine order.
    subdivision : CatmullClark
        ``CatmullClark(coarse, boundary)``, the forward operator the reverse inverts; its fine
        vertex order is related to the fine mesh's by ``cc_to_fine`` / ``fine_to_cc``.
    roles : (n_fine,) int8
        0 vertex point, 1 edge point, 2 face point.
    parent : (n_fine,) int64
        The coarse element a fine vertex stands for: a coarse vertex (role 0), a coarse edge
        index into ``coarse.edges`` (role 1; its two coarse parents are ``coarse.edges[parent]``)
        or a coarse face (role 2; its parents are ``coarse.face(parent)``).
    vertex_of : (n_coarse,) int64
        Fine vertex point of each coarse vertex.
    edge_point : (n_edges,) int64
        Fine edge point of each coarse edge (``coarse.edges`` order).
    face_point : (n_faces,) int64
        Fine face point of each coarse face.
    cc_to_fine : (n_fine,) int64
        Fine index of every vertex in the order of ``CatmullClark(coarse)``: ``F_cc =
        F[cc_to_fine]`` and ``cc_to_fine[subdivision.fine_faces]`` equals ``fine.faces`` up to
        the face order and a cyclic rotation of each quad.
    fine_to_cc : (n_fine,) int64
        Inverse permutation: ``F = F_cc[fine_to_cc]``.
    component : (n_fine,) int64
        Connected component of every fine vertex (isolated vertices are their own component).
    labeling : (n_components,) str
        Which candidate was chosen per component: ``"primal"`` (the component's lowest-numbered
        fine vertex is a vertex point), ``"dual"`` (it is a face point) or ``"edge-swap"`` (it
        is an edge point, e.g. a shifted torus grid).
    boundary : str
        The boundary rule of ``subdivision``.
    quads : (m, 4) int64
        The fine quads rotated to (vertex point, edge point, face point, edge point).
    corner : (m,) int64
        The coarse corner (index into ``coarse.face_indices``) of every fine quad.
    rules : QuadRules
        The Catmull–Clark rules and their inverse on the rotated quads
        (:class:`mr.reverse.rules.QuadRules`).

    Examples
    --------
    >>> import mr
    >>> fine = mr.catmull_clark(mr.shapes.cube())
    >>> us = mr.unsubdivide(fine)
    >>> us.n_coarse, us.labeling.tolist()
    (8, ['primal'])
    >>> bool(np.allclose(us.apply(mr.shapes.cube().vertices), fine.vertices))
    True
    """

    # Built by unsubdivide (keyword-only: the quad data are internal and may change).
    def __init__(self, *, fine, coarse, roles, vertex_of, face_point, component, labeling, boundary,
                 corners, corner, tables):
        self.fine = fine
        self.coarse = coarse
        self.roles = roles
        self.vertex_of = vertex_of
        self.face_point = face_point
        self.component = component
        self.labeling = labeling
        self.boundary = boundary
        self._corners = corners  # (4, m): quads[:, j] as contiguous rows
        self.corner = corner
        # per-quad tables _build computed anyway (coarse vertex, face, next/previous coarse
        # neighbour, boundary edge points, quads per coarse vertex): the rules reuse them
        self._tables = tables
        self._cache = {}  # operators derived from the topology (memo)

    def __repr__(self):
        return (f"Unsubdivision(fine={self.n_fine} vertices, coarse={self.n_coarse} vertices / "
                f"{self.coarse.n_faces} faces, boundary={self.boundary!r})")

    @cached_property
    def quads(self) -> np.ndarray:
        return self._corners.T.astype(np.int64)

    @property
    def n_fine(self) -> int:
        return self.fine.n_vertices

    @property
    def n_coarse(self) -> int:
        return self.coarse.n_vertices

    # ------------------------------------------------------------ Catmull–Clark order (lazy)
    @cached_property
    def subdivision(self) -> CatmullClark:
        return CatmullClark(self.coarse, self.boundary)

    @cached_property
    def fine_to_cc(self) -> np.ndarray:
        c = self.coarse
        nV, E = c.n_vertices, c.n_edges
        ce = c.corner_edge
        Qr = self.quads
        out = np.empty(self.n_fine, np.int64)
        out[self.vertex_of] = np.arange(nV)
        out[self.face_point] = nV + E + np.arange(c.n_faces)
        out[Qr[:, 1]] = nV + ce[self.corner]
        # unsubdivide checked edge-point/coarse-edge uniqueness quad-locally; this is the same
        # statement in Catmull–Clark numbering (a bijection)
        if nV + E + c.n_faces != self.n_fine or np.any(out[Qr[:, 3]] != nV + ce[c.prev_corner[self.corner]]):
            raise TopologyError("internal: the relabelled Catmull–Clark faces differ from the fine faces")
        return out

    @cached_property
    def cc_to_fine(self) -> np.ndarray:
        out = np.empty(self.n_fine, np.int64)
        out[self.fine_to_cc] = np.arange(self.n_fine)
        return out

    @cached_property
    def parent(self) -> np.ndarray:
        nV, E = self.n_coarse, self.coarse.n_edges
        r = self.roles
        return self.fine_to_cc - np.where(r == 0, 0, np.where(r == 1, nV, nV + E))

    @cached_property
    def edge_point(self) -> np.ndarray:
        nV = self.n_coarse
        return self.cc_to_fine[nV:nV + self.coarse.n_edges]

    @property
    def edge_parents(self) -> np.ndarray:
        """(n_fine, 2) int64: the two coarse vertices of each edge point, −1 for other roles."""
        out = np.full((self.n_fine, 2), -1, np.int64)
        e = self.roles == 1
        out[e] = self.coarse.edges[self.parent[e]]
        return out

    def memo(self, key, make=None):
        """An operator derived from this topology, built once by ``make()`` and kept.

        Parameters
        ----------
        key : hashable
            What it is (e.g. ``"exact_reverse_matrix"``).
        make : callable, optional
            Builds it when it is not kept yet; None only looks it up.

        Returns
        -------
        object or None
            None if ``make`` is None and nothing is kept under ``key``.

        Examples
        --------
        >>> import mr
        >>> us = mr.unsubdivide(mr.catmull_clark(mr.shapes.cube()))
        >>> us.memo("answer") is None, us.memo("answer", lambda: 42), us.memo("answer")
        (True, 42, 42)
        """
        if key not in self._cache:
            if make is None:
                return None
            self._cache[key] = make()
        return self._cache[key]

    def subdivision_matrix(self) -> sp.csr_array:
        """P̃ in *fine* vertex order (with the coarse mesh's creases, docs/design.md §8).

        Returns
        -------
        (n_fine, n_coarse) csr_array
            ``F ≈ P̃ C`` (rows in the fine mesh's vertex order).

        Examples
        --------
        >>> import mr
        >>> mr.unsubdivide(mr.catmull_clark(mr.shapes.cube())).subdivision_matrix().shape
        (26, 8)
        """
        if self.coarse.has_creases:  # OpenSubdiv's creased masks: the CC operator, permuted
            return self.memo("subdivision_matrix", lambda: self.subdivision.matrix()[self.fine_to_cc])
        # from the quad tables unsubdivide built (no coarse edges, no second manifold check)
        return self.memo("subdivision_matrix", self.rules.matrix)

    @property
    def amplification(self) -> float:
        """‖A‖∞ of the exact reverse (max over coarse vertices of Σ |weights|), an upper bound
        of how much it amplifies a perturbation of the fine positions: ``(k + 5)/|k − 3|`` at
        interior valence ``k`` (9 at ``k = 4``, → 1 for large ``k``), 3 on a crease, 1 at a
        fixed vertex, growing by about 6 per breadth-first layer of interior valence-3
        vertices (docs/numerical_limits.md).

        Examples
        --------
        >>> import mr
        >>> mr.unsubdivide(mr.catmull_clark(mr.shapes.torus(4, 4))).amplification
        9.0
        """
        return self.memo("amplification", self._amplification)

    def _amplification(self) -> float:
        amp = None if self.coarse.has_creases else self.rules.amplification  # from the topology alone
        if amp is None:  # closed all-valence-3 components: their rows are in the matrix
            from .solvers import exact_reverse_matrix  # (solvers builds on this module)

            amp = float(abs(exact_reverse_matrix(self)).sum(axis=1).max(initial=1.0))
        return amp

    # ------------------------------------------------------------ quad-local rules
    @cached_property
    def rules(self) -> QuadRules:
        """The quad-local Catmull–Clark rules and their inverse (built on first use)."""
        return QuadRules(self.coarse, self.boundary, self._corners, self.vertex_of, self.face_point,
                         self._tables, self.n_fine)

    def apply(self, coarse_vertices, out: np.ndarray | None = None) -> np.ndarray:
        """Fine positions ``P̃ C`` in the fine mesh's vertex order (docs/design.md §6).

        Evaluated quad-locally (CSR products over the fine quads, the rules of
        :mod:`mr.subdivision`), so no coarse edge topology or operator is built; equal to
        ``subdivision_matrix() @ C`` to rounding.

        Parameters
        ----------
        coarse_vertices : (n_coarse,) or (n_coarse, d) array_like of float
        out : (n_fine, d) float64 array, optional
            Where to write the result (C-contiguous; a caller's work buffer, for 2-D input).

        Returns
        -------
        (n_fine,) or (n_fine, d) float64
            ``out`` if given.

        Examples
        --------
        >>> import mr
        >>> us = mr.unsubdivide(mr.catmull_clark(mr.shapes.cube()))
        >>> us.apply(np.ones(8)).shape
        (26,)
        """
        C, squeeze = as_points(coarse_vertices, self.n_coarse, "coarse vertices", row="coarse vertex",
                               error=ParameterError)
        if out is not None:
            want = (self.n_fine, C.shape[1])
            if squeeze or not isinstance(out, np.ndarray) or out.shape != want or out.dtype != np.float64 \
                    or not out.flags.c_contiguous:
                raise ParameterError(f"out must be a C-contiguous {want} float64 array for (n_coarse, d) "
                                     f"coarse vertices")
        if self.coarse.has_creases:  # OpenSubdiv's creased masks: the CC operator, permuted
            F = self.subdivision.apply(C)
            out = F[self.fine_to_cc] if out is None else np.take(F, self.fine_to_cc, axis=0, out=out)
        else:
            out = self.rules.subdivide(C, out=out)
        return out[:, 0] if squeeze else out

    def subdivide(self, coarse_vertices) -> Mesh:
        """The fine mesh for coarse positions ``coarse_vertices``: ``fine`` with ``P̃ C``.

        Parameters
        ----------
        coarse_vertices : (n_coarse, 3) array_like of float

        Returns
        -------
        Mesh
            The fine mesh's faces (the same arrays) with positions :meth:`apply` ``(C)``.

        Examples
        --------
        >>> import mr
        >>> fine = mr.catmull_clark(mr.shapes.cube())
        >>> us = mr.unsubdivide(fine)
        >>> us.subdivide(mr.shapes.cube().vertices).n_faces
        24
        """
        return self.fine.with_vertices(self.apply(coarse_vertices))


def check_unsubdivision(value, mesh=None, what: str = "unsubdivision") -> "Unsubdivision":
    """``value`` if it is an :class:`Unsubdivision` (of ``mesh``, when one is given: the same
    number of fine vertices and faces), else a ParameterError saying what it is.

    Examples
    --------
    >>> import mr
    >>> check_unsubdivision("x")
    Traceback (most recent call last):
    ...
    mr.errors.ParameterError: unsubdivision must be an mr.Unsubdivision (from mr.unsubdivide), got str
    """
    if not isinstance(value, Unsubdivision):
        raise ParameterError(f"{what} must be an mr.Unsubdivision (from mr.unsubdivide), got {type(value).__name__}")
    if mesh is not None and (check_mesh(mesh).n_vertices, mesh.n_faces) != (value.fine.n_vertices, value.fine.n_faces):
        raise ParameterError(f"{what} is of a mesh with {value.fine.n_vertices} vertices and {value.fine.n_faces} "
                             f"faces, not of this one ({mesh.n_vertices} vertices, {mesh.n_faces} faces)")
    return value


class _Fail(Exception):
    """Internal: a candidate labeling failed on some components (with a face and a reason)."""

    def __init__(self, quad_bad: np.ndarray, reasons: list[tuple[np.ndarray, str]]):
        self.quad_bad = quad_bad
        self.reasons = reasons


def unsubdivide(mesh: Mesh, *, prefer: str = "auto", vertex_points=None, boundary: str = "edge",
                edge_sharpness=None, vertex_sharpness=None, coarse_quads: bool = False) -> Unsubdivision:
    """Detect Catmull–Clark subdivision connectivity of an all-quad mesh (docs/design.md §6).

    The first step of the paper's Figure 13 pipeline (§5.2): the coarse topology whose
    Catmull–Clark subdivision has the fine mesh's connectivity.

    Parameters
    ----------
    mesh : Mesh
        Fine all-quad mesh (any number of components, boundaries; isolated vertices are kept
        as isolated coarse vertices).
    prefer : {"auto", "primal", "dual"}
        Where several labelings fit a component (always for a closed one: the dual base has
        the same Catmull–Clark connectivity; for torus grids also the shifted ones):
        ``"auto"`` picks the one whose exact reverse leaves the smallest details (ties: the
        order below). The candidates are ranked by that residual evaluated quad-locally on the
        edge and face points of a breadth-first ball (about 16k vertices in all) around each
        component's root, so only the winner is built (the estimate leaves out the vertex
        points' residuals, so candidates within a few per cent of each other may be ranked
        either way). The full exact reverses are compared instead where that estimate covers
        less than half of the points (interior valence 3 everywhere, e.g. the cube) and on
        meshes small enough that the ball is all of them. ``"primal"`` picks the one in which the component's lowest-numbered fine
        vertex is a vertex point (mr's and OpenSubdiv's fine order put vertex points first, so
        that is the original base of a mesh they subdivided); ``"dual"`` the one in which it
        is a face point. If the preferred one does not fit, the next fitting one in the order
        primal, dual, edge-swap is used.
    vertex_points : array_like of int, optional
        Fine vertices that must be vertex points (one per component is enough); overrides
        ``prefer`` for their components. Raises :class:`TopologyError` if no labeling fits.
    boundary : {"edge", "corner"}
        Boundary rule used for the ``"auto"`` comparison and stored ``subdivision``.
    edge_sharpness : ((k, 2) int, (k,) float), optional
        Coarse crease sharpness the fine mesh cannot show (docs/design.md §8): pairs of
        **fine** vertex ids of two vertex points joined by an edge point, and the sharpness of
        that coarse edge. Without it the coarse sharpness is read from the fine mesh alone: a
        fine edge of sharpness ``s > 0`` comes from a coarse edge of ``s + 1`` (infinite from
        infinite), and a fine smooth edge is taken as a smooth coarse edge — a coarse edge of
        sharpness in ``(0, 1]`` decayed to 0 and is recovered as 0, so the exact reverse then
        inverts the wrong (smooth) edge rule there and the details absorb the difference
        (still lossless). Given pairs replace what was read, and their ids fix the labeling
        (as ``vertex_points`` would, unless it is given): only labelings that make them vertex
        points are considered. For a mesh made by
        :func:`~mr.catmull_clark` the vertex points are the first fine vertices in the coarse
        order, so the coarse mesh's own pairs and ids work as they are.
    vertex_sharpness : ((k,) int, (k,) float), optional
        The same for vertex sharpness (fine ids of vertex points).
    coarse_quads : bool, default False
        With ``prefer="auto"``: rank only the labelings whose coarse mesh is all quads, in the
        components that have one (the others are used only if those fail to build), so that
        another level can be removed from the result. On a closed component the dual of a
        base with extraordinary vertices has n-gons: with this, it is not even scored.
        :func:`~mr.decompose` sets it on every level but the last.

    Returns
    -------
    Unsubdivision

    Raises
    ------
    TopologyError
        Naming a face where subdivision connectivity fails (not all quads, odd cycle, an edge
        point not on one or two coarse faces, a face point on the boundary, a non-manifold
        coarse mesh, ...).

    Examples
    --------
    >>> import mr
    >>> us = mr.unsubdivide(mr.catmull_clark(mr.shapes.torus(4, 6)))
    >>> us.coarse.n_vertices, us.coarse.n_faces
    (24, 24)
    """
    check_choice(prefer, "prefer", PREFER)
    check_choice(boundary, "boundary", BOUNDARY_RULES)
    coarse_quads = check_flag(coarse_quads, "coarse_quads")
    check_mesh(mesh)
    if mesh.n_faces == 0:
        raise TopologyError("unsubdivide needs at least one face; the mesh has none")
    sizes = mesh.face_sizes
    if np.any(sizes != 4):
        f = int(np.flatnonzero(sizes != 4)[0])
        raise TopologyError(
            f"face {f} has {int(sizes[f])} vertices; a Catmull–Clark mesh is all quads, so this "
            f"mesh has no subdivision connectivity (subdivide it once, or remesh it)"
        )
    forced_by = "vertex_points"
    if vertex_points is None and (edge_sharpness is not None or vertex_sharpness is not None):
        # the given creases name vertex points: only labelings that make them vertex points fit
        # (the smallest-details choice is made without the creases, and can pick another one)
        vertex_points = sharpness_vertex_points(mesh.n_vertices, edge_sharpness, vertex_sharpness)
        forced_by = "edge_sharpness/vertex_sharpness"
    try:
        res = _unsubdivide(mesh, prefer, vertex_points, boundary, forced_by, coarse_quads=coarse_quads)
    except TopologyError:
        # Name the basic defect if there is one (checked only on failure: the fine mesh's edge
        # topology is not needed on the success path, where the quad-local checks imply both).
        mesh.require_manifold("unsubdivide")
        mesh.require_consistent_orientation("unsubdivide")
        raise
    if edge_sharpness is not None or vertex_sharpness is not None:
        _override_sharpness(res, edge_sharpness, vertex_sharpness)
    return res


def sharpness_vertex_points(n: int, edge_sharpness, vertex_sharpness):
    """The fine vertex ids that given crease sharpness names (they must be vertex points), or
    None if it names none.

    Only well-formed ids in ``0 .. n - 1`` are taken: :func:`unsubdivide` reports malformed
    sharpness once the labeling is known, naming what is wrong.

    Examples
    --------
    >>> sharpness_vertex_points(10, ([[0, 1], [1, 2]], [1.0, 2.0]), None).tolist()
    [0, 1, 1, 2]
    """
    ids = []
    for given in (edge_sharpness, vertex_sharpness):
        if isinstance(given, (tuple, list)) and len(given) == 2:
            try:
                a = np.asarray(given[0])
            except ValueError:  # (ragged: reported by the check of the sharpness)
                continue
            if a.dtype.kind in "iu" and a.size and int(a.min()) >= 0 and int(a.max()) < n:
                ids.append(a.reshape(-1).astype(np.int64))
    return np.concatenate(ids) if ids else None


def _override_sharpness(res, edge_sharpness, vertex_sharpness):
    """Replace the coarse sharpness read from the fine mesh by the caller's (fine vertex ids)."""
    from ..creases import sharpness_array, sharpness_ids
    from ..errors import MeshError

    c = res.coarse
    cid = np.full(res.n_fine, -1, np.int64)
    cid[res.vertex_of] = np.arange(res.n_coarse)
    es, vs = np.array(c.edge_sharpness), np.array(c.vertex_sharpness)

    def to_coarse(ids, what):
        ids = np.asarray(ids)
        if ids.dtype.kind not in "iu" or np.any(ids < 0) or np.any(ids >= res.n_fine):
            raise MeshError(f"{what} ids must be fine vertex ids in 0..{res.n_fine - 1}")
        out = cid[ids]
        if np.any(out < 0):
            bad = ids.reshape(-1)[np.flatnonzero(out.reshape(-1) < 0)[0]]
            raise MeshError(f"{what}: fine vertex {int(bad)} is not a vertex point (an edge or face point "
                            f"of the coarse mesh)")
        return out

    if edge_sharpness is not None:
        if not (isinstance(edge_sharpness, (tuple, list)) and len(edge_sharpness) == 2):
            raise MeshError("edge_sharpness must be (edges, values) with edges as fine vertex ids of vertex points")
        pairs = sharpness_ids(edge_sharpness[0], "edge")
        if pairs.ndim != 2 or pairs.shape[1] != 2:
            raise MeshError(f"edge_sharpness edges must be a (k, 2) array, got shape {pairs.shape}")
        coarse_pairs = to_coarse(pairs, "edge_sharpness")
        given = sharpness_array(c, (coarse_pairs, edge_sharpness[1]), "edge", shown_ids=pairs)
        sel = np.zeros(c.n_edges, bool)
        sel[sharpness_array(c, (coarse_pairs, 1.0), "edge") > 0] = True
        es[sel] = given[sel]
    if vertex_sharpness is not None:
        if not (isinstance(vertex_sharpness, (tuple, list)) and len(vertex_sharpness) == 2):
            raise MeshError("vertex_sharpness must be (ids, values) with fine vertex ids of vertex points")
        fine_ids = sharpness_ids(vertex_sharpness[0], "vertex").reshape(-1)
        ids = to_coarse(fine_ids, "vertex_sharpness")
        given = sharpness_array(c, (ids, vertex_sharpness[1]), "vertex", shown_ids=fine_ids)
        vs[ids] = given[ids]
    res.coarse = c.with_sharpness(edge_sharpness=es, vertex_sharpness=vs)
    for key in ("subdivision", "rules"):
        res.__dict__.pop(key, None)
    res._cache.clear()


def _unsubdivide(mesh, prefer, vertex_points, boundary, forced_by="vertex_points", coarse_quads=False):
    n, m = mesh.n_vertices, mesh.n_faces
    Q = mesh.face_indices.reshape(m, 4)
    lab = Labels(Q, n)
    cands = lab.candidate_table(prefer, vertex_points, forced_by)  # (ncomp, 4, 2) preference order
    valid = lab.candidate_valid(cands)  # (ncomp, 4)
    if mesh.has_creases:
        valid = _sharpness_consistent(mesh, lab, cands, valid)
    # why candidates failed, as arrays (comp, x_is_lo, v_parity, face) per message; turned into
    # text only if a component ends up with no labeling
    reasons = [lab.bipartite_reasons(cands, valid)]
    # the candidates "auto" ranks: where another level is wanted, those that give an all-quad
    # coarse mesh if a component has one (the others stay as fallbacks, in preference order)
    ranked = valid
    if coarse_quads:
        quads = valid & lab.quad_coarse(cands)
        ranked = np.where(quads.any(axis=1)[:, None], quads, valid)

    def build_first(slot_choice):
        """Build with slot_choice per comp, demoting failing comps to their next valid slot."""
        choice = slot_choice.copy()
        for _ in range(4 * 2 + 1):
            none = ~valid[np.arange(lab.ncomp), choice]
            if np.any(none):
                return None, choice
            try:
                return _build(mesh, lab.QT, lab.roles(cands, choice), lab.vcomp, boundary), choice
            except _Fail as fail:
                bad_comp = np.zeros(lab.ncomp, bool)
                bad_comp[lab.vcomp[Q[fail.quad_bad, 0]]] = True
                for mask, msg in fail.reasons:
                    qs = np.flatnonzero(mask)
                    uc, first = np.unique(lab.vcomp[Q[qs, 0]], return_index=True)
                    cc_ = cands[uc, choice[uc]]
                    reasons.append((uc, cc_[:, 0], cc_[:, 1], qs[first], msg))
                bc = np.flatnonzero(bad_comp)
                valid[bc, choice[bc]] = False
                choice[bc] = _next_valid(valid[bc], choice[bc])
        return None, choice

    X = mesh.vertices
    # The candidates are ranked by sums of squared residuals, which overflow for positions
    # beyond ~1e154 (and underflow below ~1e-154): such a mesh is ranked at unit scale (the
    # ranking does not depend on it). Its extent from every k-th vertex is close enough for
    # that and for the tie slack, and costs 0.3 ms instead of 5 at 1M.
    extent = bbox_diagonal(X[::max(1, n // 65536)])
    rescaled = not 1e-100 < extent < 1e100
    if rescaled:  # (then no exact reverse of these positions is kept for the mesh's own)
        X = X / extent
        extent = 1.0
    full_eval = np.zeros(lab.ncomp, bool)
    if prefer == "auto" and ranked.sum(axis=1).max() <= 1:
        # one candidate to rank per component (a boundary, or all-quad coarse meshes wanted):
        # nothing to score; it goes first, the other valid ones after it in preference order
        perm = np.argsort(~ranked, axis=1, kind="stable")
        rows = np.arange(lab.ncomp)[:, None]
        cands, valid, ranked = cands[rows, perm], valid[rows, perm], ranked[rows, perm]
    elif prefer == "auto":
        # Rank the fitting candidates of every component by a cheap, quad-local version of
        # the exact-reverse residual (no coarse mesh needed); reorder the preference table by
        # it, so the first candidate that builds is the best one. Components where that
        # estimate covers too little (interior valence-3 vertices everywhere, e.g. the cube)
        # get the full comparison below.
        est = np.full((lab.ncomp, 4), np.inf)
        low_cover = np.zeros((lab.ncomp, 4), bool)

        def score(comps, Qs, whole, at, Xs, cs):
            slots = [slot for slot in range(4) if (ranked[:, slot] & comps).any()]  # ≤ 4 candidates
            if not slots:
                return
            rls = [lab.roles(cands, np.where(ranked[:, slot], slot, np.argmax(ranked, axis=1)), at=at)
                   for slot in slots]
            if at is not None:
                # the sample is small: score all candidates in one call on stacked copies of
                # it (component ids offset per candidate), not one call each
                S, ns, nc = len(slots), Xs.shape[0], lab.ncomp
                res = estimate_scores(
                    np.concatenate([Qs + j * ns for j in range(S)]), np.tile(whole, S),
                    np.concatenate(rls), np.tile(Xs, (S, 1)),
                    np.concatenate([cs + j * nc for j in range(S)]), S * nc, boundary)
                res = [tuple(r[j * nc:(j + 1) * nc] for r in res) for j in range(S)]
            else:
                res = [estimate_scores(Qs, whole, r, Xs, cs, lab.ncomp, boundary) for r in rls]
            for slot, (sc, cover, ok) in zip(slots, res):
                sel = ranked[:, slot] & comps
                est[sel, slot] = np.where(ok[sel], sc[sel], np.inf)
                low_cover[sel, slot] = cover[sel] < 0.5
                # (a failing estimate only ranks the candidate last: the build names the face)

        def ranking():
            floor = est.min(axis=1)
            key = np.where(est <= floor[:, None] * (1 + 1e-6) + tol[:, None], -1.0, est)
            return np.where(ranked, key, np.inf)

        # tie slack relative to the whole mesh (a flat sample may nearly tie)
        tol = 1e-24 * extent * extent * lab.comp_size
        Qs, sv, whole = lab.sample_quads()
        score(np.ones(lab.ncomp, bool), Qs, whole, sv, X[sv], lab.vcomp[sv])
        rank_key = ranking()
        # Several candidates tied on a sample that is not the whole component (a flat, regular
        # region fits every labeling): score those components on all their quads.
        tied = (rank_key == -1).sum(axis=1) >= 2
        partial = np.bincount(lab.vcomp[sv], minlength=lab.ncomp) < lab.comp_size
        if np.any(tied & partial):
            score(tied & partial, Q, np.ones(n, bool), None, X, lab.vcomp)
            rank_key = ranking()
        # The full comparison (the exact reverse of every fitting candidate) decides where the
        # estimate covers too little, and on small meshes, where the sample was the whole mesh
        # and building is cheap: the estimate leaves out the vertex points' residuals and can
        # misrank candidates within a few per cent (found by fuzzing small noisy meshes).
        small = Qs.shape[0] == m
        full_eval = ((low_cover & ranked).any(axis=1) | small) & (ranked.sum(axis=1) > 1)
        perm = np.argsort(rank_key, axis=1, kind="stable")
        rows = np.arange(lab.ncomp)[:, None]
        cands, valid, ranked = cands[rows, perm], valid[rows, perm], ranked[rows, perm]
    first_valid = _next_valid(valid, np.full(lab.ncomp, -1))
    if np.any(first_valid < 0):
        _raise_no_labeling(lab, np.flatnonzero(first_valid < 0)[0], reasons)
    res, choice = build_first(first_valid)
    if res is None:
        c = int(np.flatnonzero(~valid[np.arange(lab.ncomp), np.clip(choice, 0, 3)] | (choice < 0))[0])
        _raise_no_labeling(lab, c, reasons)
    if not full_eval.any():
        return _finish(res, lab)

    # Full comparison (only components flagged above): score every other fitting candidate by
    # the details of its exact reverse.
    scores = np.full((lab.ncomp, 4), np.inf)
    built = {tuple(choice.tolist()): res}
    scores[np.arange(lab.ncomp), choice] = _component_scores(res, X, lab, keep=not rescaled)
    tried = np.zeros((lab.ncomp, 4), bool)
    tried[np.arange(lab.ncomp), choice] = True
    for _ in range(3):
        pending = ranked & valid & ~tried & full_eval[:, None]
        has = pending.any(axis=1)
        if not has.any():
            break
        alt = choice.copy()
        alt[has] = np.argmax(pending[has], axis=1)
        tried[np.flatnonzero(has), alt[has]] = True
        res_alt, alt2 = build_first(alt)
        if res_alt is None:
            continue
        ok = valid[np.arange(lab.ncomp), alt2]
        sc = _component_scores(res_alt, X, lab, keep=not rescaled)
        sel = ok & has & (alt2 == alt)
        scores[np.flatnonzero(sel), alt2[sel]] = sc[sel]
        built[tuple(alt2.tolist())] = res_alt
    # smallest details; a later slot must win by a clear margin (ties -> preference order)
    floor = scores.min(axis=1)
    tol = 1e-24 * extent * extent * lab.comp_size
    slack = scores <= floor[:, None] * (1 + 1e-6) + tol[:, None]
    best = np.where(full_eval, np.argmax(slack, axis=1), choice)
    key = tuple(best.tolist())
    if key in built:
        return _finish(built[key], lab)
    res_best, best2 = build_first(best)
    if res_best is None or np.any(best2 != best):  # cannot happen: every slot was built once
        return _finish(res, lab)
    return _finish(res_best, lab)


def _sharpness_consistent(mesh, lab, cands, valid):
    """Drop the candidates under which a sharp fine edge is not (vertex point, edge point).

    Uniform creasing makes sharp fine edges only as children of coarse edges, so the labeling
    of a creased Catmull–Clark mesh is the one that puts a vertex point at one end of every
    sharp fine edge (this decides primal versus dual on a closed component). Components where
    no candidate fits keep all (the tags are then not those of a subdivision).
    """
    se = mesh.edges[mesh.sharp_edges]
    if se.size == 0:
        return valid
    ends = se.reshape(-1)
    comp = lab.vcomp[se[:, 0]]
    out = valid.copy()
    for slot in range(valid.shape[1]):
        choice = np.where(valid[:, slot], slot, np.argmax(valid, axis=1))
        r = lab.roles(cands, choice, at=ends).reshape(-1, 2).astype(np.int64)
        bad = (r[:, 0] + r[:, 1]) != 1
        badc = np.bincount(comp[bad], minlength=lab.ncomp) > 0
        out[badc, slot] = False
    keep = ~out.any(axis=1)
    out[keep] = valid[keep]
    return out


def _next_valid(valid_rows, after):
    """First valid slot strictly after ``after`` per row, else the first valid one, else −1."""
    k = valid_rows.shape[1]
    idx = np.arange(k)
    later = valid_rows & (idx[None, :] > after[:, None])
    out = np.where(later.any(1), np.argmax(later, 1), np.where(valid_rows.any(1), np.argmax(valid_rows, 1), -1))
    return out.astype(np.int64)


def _raise_no_labeling(lab, comp, reasons):
    comp = int(comp)
    items = []
    for cs, xs, vs, fs, msg in reasons:  # a handful of failure kinds
        for i in np.flatnonzero(cs == comp)[:4].tolist():
            nm = lab.cand_name(comp, (xs[i], vs[i]))
            items.append(({"primal": 0, "dual": 1}.get(nm, 2), int(fs[i]), msg, nm))
    items.sort()
    if items:
        s, f, msg, nm = items[0]
        seen, parts = {nm}, []
        for _, f2, m2, n2 in items[1:]:  # the first reason of every other labeling
            if n2 not in seen:
                seen.add(n2)
                parts.append(f"as {n2}: face {f2}: {m2}")
        others = "; ".join(parts)
        raise TopologyError(
            f"no Catmull–Clark subdivision connectivity (labeling as {nm}): face {f}: {msg}"
            + (f" (other labelings fail too: {others})" if others else "")
        )
    raise TopologyError(f"no Catmull–Clark labeling fits the component of fine vertex {int(lab.lowest[comp])}")


def _finish(res, lab):
    # name the chosen labeling by the role it gives the component's lowest fine vertex
    role_low = res.roles[lab.lowest]
    res.labeling = np.array(["primal", "edge-swap", "dual"])[role_low]
    res.component = lab.vcomp  # (the labelling is dropped after this: no copy needed)
    return res


def _build(mesh, QT, roles, vcomp, boundary):
    """Coarse mesh for one labeling (``QT`` (4, m): the fine quads' corners as rows); raises
    _Fail with the failing quads.

    Everything is checked on the fine quads (no fine or coarse edge topology): every edge
    point is the ``e1`` of one quad and the ``e2`` of one quad on each of its one or two
    coarse faces, the quads around a face point close one consistently oriented fan, a
    coarse face repeats no vertex, the two faces of a coarse edge traverse it in opposite
    directions, no two edge points join the same two coarse vertices, and the quads around a
    vertex point form one fan (no bowtie). Together these make the coarse mesh manifold,
    consistently oriented and its edges the edge points one to one.
    """
    n = mesh.n_vertices
    m = QT.shape[1]
    qi = QT.dtype  # quad ids in the corners' int type (int32 when they fit: half the traffic)
    ar = np.arange(m, dtype=qi)
    off = np.flatnonzero(roles.take(QT[0]) != 0)  # quads not starting at their vertex point
    if off.size:  # (none in a mesh mr's CatmullClark wrote)
        QT = QT.copy()
        QT[:, off] = rotate_quads(QT[:, off].T, roles).T
    v, e1, f, e2 = QT
    # (the colourings already make every quad (V, E, F, E): E alternates with V∪F, and V/F
    # parities differ along every V∪F diagonal, which candidate_valid checked)
    cnt1 = np.bincount(e1, minlength=n)
    cnt2 = np.bincount(e2, minlength=n)
    cntF = np.bincount(f, minlength=n)
    is_e = roles == 1
    bad_e = is_e & ((cnt1 != cnt2) | (cnt1 < 1) | (cnt1 > 2))
    bad_fp = (roles == 2) & (cntF < 3)
    if bad_e.any() or bad_fp.any():  # (per-quad masks only on failure)
        q_bad_e, q_bad_f = bad_e[e1] | bad_e[e2], bad_fp[f]
        raise _Fail(q_bad_e | q_bad_f, [
            (q_bad_e, "an edge point here does not lie on one or two coarse faces (it needs 2 or 4 quads, half of them on each side)"),
            (q_bad_f, "its face point has fewer than 3 quads (a coarse face needs 3 or more vertices)"),
        ])
    # Per edge point p: its e1-quads x1 ≤ x2 and e2-quads y1 ≤ y2 (one each on the boundary,
    # where x1 = x2). Around a face point, the quad after x is the e2-quad of x's e1 on the
    # same face, so matching p's e1- and e2-quads by face gives every quad its successor.
    qa1 = np.full(n, m, qi)
    np.minimum.at(qa1, e1, ar)
    qb1 = np.full(n, -1, qi)
    np.maximum.at(qb1, e1, ar)
    qa2 = np.full(n, m, qi)
    np.minimum.at(qa2, e2, ar)
    qb2 = np.full(n, -1, qi)
    np.maximum.at(qb2, e2, ar)
    ept = np.flatnonzero(is_e)
    x1, x2, y1, y2 = qa1[ept], qb1[ept], qa2[ept], qb2[ept]
    inner = x1 != x2  # two faces: an interior coarse edge
    # (np.take: gathers by int32 ids at about twice the speed of fancy indexing)
    fx1, fx2, fy1, fy2 = (f.take(x) for x in (x1, x2, y1, y2))
    straight = (fy1 == fx1) & (fy2 == fx2)
    crossed = (fy1 == fx2) & (fy2 == fx1)
    # (both at once only if both e1-quads are on one face: that face would use p twice)
    ok = np.where(inner, straight ^ crossed, fy1 == fx1)
    if not ok.all():
        bad = np.zeros(m, bool)
        bad[x1[~ok]] = bad[x2[~ok]] = True
        raise _Fail(bad, [(bad, "the quads around its face point do not close a consistently oriented fan (a face point on the boundary, or flipped quads)")])
    s1 = np.where(straight | ~inner, y1, y2)  # successor of x1 (same face)
    s2 = np.where(straight, y2, y1)  # successor of x2 (interior edges)
    succ = np.empty(m, qi)
    succ[x1] = s1
    closed = bool(inner.all())  # (no boundary: the interior-edge selections are everything)
    xi, si = (x2, s2) if closed else (x2[inner], s2[inner])
    succ[xi] = si
    # (succ is a bijection: every quad is the e1-quad and the e2-quad of exactly one point)
    is_v = roles == 0
    is_f = roles == 2
    vpts = np.flatnonzero(is_v)
    fpts = np.flatnonzero(is_f)
    nV, nF = vpts.size, fpts.size
    # coarse index of each vertex / face point (read only there), int32 like the corners
    vid = np.empty(n, qi)
    vid[vpts] = np.arange(nV)
    fid = np.empty(n, qi)
    fid[fpts] = np.arange(nF)
    sizes = cntF[fpts]
    offsets = np.zeros(nF + 1, np.int64)
    np.cumsum(sizes, out=offsets[1:])
    qv, qf = vid.take(v), fid.take(f)
    # Walk around all face points at once from their lowest quads, writing the coarse faces'
    # corners in order: one round per corner (as many as the largest face), the faces that
    # are done dropping out. A face point whose walk closes before all its quads are seen
    # has two fans.
    first = np.full(nF, m, qi)
    np.minimum.at(first, qf, ar)
    pos = np.empty(m, np.int64)  # coarse corner of every quad
    kmax = int(sizes.max(initial=0))
    uniform = nF > 0 and int(sizes.min()) == kmax  # (every level above the base: all quads)
    if uniform:  # every walk has kmax steps: the faces as a (nF, kmax) table, no compaction
        table = np.empty((nF, kmax), np.int64)
        cur = first
        early = np.zeros(nF, bool)
        for j in range(kmax):
            pos[cur] = np.arange(j, m, kmax)
            table[:, j] = qv.take(cur)
            cur = succ.take(cur)
            if j < kmax - 1:
                early |= cur == first  # a walk closing before kmax steps: two fans
        short = np.flatnonzero(early | (cur != first))
        face_indices = table.reshape(-1)
    else:
        face_indices = np.empty(m, np.int64)
        act, cur, at, left = np.arange(nF), first, offsets[:-1].copy(), sizes.copy()
        short = []
        for _ in range(kmax):  # (succ stays on the face: ≤ k rounds)
            if not act.size:
                break
            pos[cur] = at
            face_indices[at] = qv[cur]
            cur, at, left = succ[cur], at + 1, left - 1
            back = cur == first[act]
            short.append(act[back & (left > 0)])
            keep = ~back
            act, cur, at, left = act[keep], cur[keep], at[keep], left[keep]
        short.append(act)  # (empty: succ stays on its face and is injective, so every walk closes)
        short = np.concatenate(short)
    if short.size:
        bad_face = np.zeros(nF, bool)
        bad_face[short] = True
        q_bad = bad_face[qf]
        raise _Fail(q_bad, [(q_bad, "the quads around its face point form more than one fan (non-manifold)")])
    nb = qv.take(succ)  # the coarse vertex at the other end of e1
    repeats = faces_repeating_a_vertex(face_indices, offsets, sizes)  # (the Mesh check, on the coarse faces)
    if repeats.size:
        bad_face = np.zeros(nF, bool)
        bad_face[repeats] = True
        dup = bad_face[qf]
        raise _Fail(dup, [(dup, "its coarse face would use the same vertex twice")])
    # The coarse mesh must be manifold and its edges must be the edge points one to one; all
    # checked on the fine quads (no coarse edge topology: that is built only when asked for).
    a, b = qv.take(x1), nb.take(x1)  # the coarse edge of each edge point, as its first e1-quad runs it
    # the two faces of an interior edge traverse it in opposite directions
    flip = inner & ~((qv.take(x2) == b) & (nb.take(x2) == a))
    if np.any(flip):
        bad = np.zeros(m, bool)
        bad[x1[flip]] = bad[x2[flip]] = True
        raise _Fail(bad, [(bad, "its edge point's two coarse faces do not traverse the coarse edge in opposite directions (inconsistent orientation or a doubled face)")])
    key = np.minimum(a, b).astype(np.int64) * max(nV, 1) + np.maximum(a, b)
    order = np.argsort(key)
    ks = key[order]
    dd = np.flatnonzero(ks[1:] == ks[:-1])
    if dd.size:
        bad = np.zeros(m, bool)
        for j in (order[dd], order[dd + 1]):
            bad[x1[j]] = True
        raise _Fail(bad, [(bad, "two edge points join the same two coarse vertices (the coarse mesh would have a doubled edge with more than two faces)")])
    # one fan per vertex point: rotate around v from quad q across its e2 to the other
    # e1-quad of that edge point (the first is on q's own face): y = s1 goes to
    # x2, y = s2 to x1. The rotation is injective and splits each vertex's quads into its
    # fans (cycles, or chains from a quad with a boundary e1 to one with a boundary e2); the
    # coarse mesh is manifold at v iff the fan through one quad of v has all nq[v] of them.
    rot = np.full(m, -1, qi)
    rot[s1 if closed else s1[inner]] = xi
    rot[si] = x1 if closed else x1[inner]
    nq = np.bincount(qv, minlength=nV)
    bad_v = _fan_lengths(rot, qv, nq, x1[~inner]) != nq
    if np.any(bad_v):
        bad = bad_v[qv]
        raise _Fail(bad, [(bad, "the coarse mesh would have a non-manifold ('bowtie') vertex")])
    coarse = Mesh.from_flat(mesh.vertices[vpts], face_indices, offsets, validate=False)
    if mesh.has_creases:
        coarse = _coarse_sharpness(mesh, coarse, roles, vid, ept, a, b)
    if nV + ept.size + nF != n:  # cannot happen after the checks above (every vertex has a role)
        bad = np.ones(m, bool)
        raise _Fail(bad, [(bad, "the fine vertices do not split into vertex, edge and face points")])
    return Unsubdivision(
        fine=mesh, coarse=coarse, roles=roles, vertex_of=vpts, face_point=fpts, component=vcomp,
        labeling=np.array([]), boundary=boundary, corners=QT, corner=pos,
        tables=dict(qv=qv, qf=qf, nb_next=nb, succ=succ, rot=rot, quads_per_vertex=nq, corner=pos,
                    edge_points=ept, edge_quad_1=x1, edge_quad_2=x2, edge_ends=(a, b),
                    boundary_e1_quads=x1[~inner], boundary_e2_quads=y1[~inner],
                    boundary_e2_prev=a[~inner]),
    )


def _coarse_sharpness(fine, coarse, roles, vid, ept, a, b):
    """The coarse mesh with the sharpness the fine mesh's implies (docs/design.md §8).

    A fine edge (vertex point, edge point) of sharpness ``s`` is a child of the coarse edge of
    its edge point, which had ``s + 1`` (infinite: infinite); a vertex point of vertex
    sharpness ``s`` comes from a coarse vertex of ``s + 1``. The two children of an edge
    should agree; the larger value is kept. Sharp fine edges inside coarse faces (which
    uniform creasing never makes) are ignored.
    """
    from ..creases import INFINITE

    fe = fine.edges[fine.sharp_edges]
    s = fine.edge_sharpness[fine.sharp_edges]
    ra, rb = roles[fe[:, 0]], roles[fe[:, 1]]
    child = (ra + rb == 1)  # one vertex point, one edge point
    vp = np.where(ra == 0, fe[:, 0], fe[:, 1])[child]
    epnt = np.where(ra == 1, fe[:, 0], fe[:, 1])[child]
    s = s[child]
    idx = np.full(fine.n_vertices, -1, np.int64)
    idx[ept] = np.arange(ept.size)
    k = idx[epnt]
    up = np.where(s >= INFINITE, INFINITE, s + 1.0)
    val = np.zeros(ept.size)
    np.maximum.at(val, k, up)
    has = np.flatnonzero(val > 0)
    pairs = np.stack([a[has], b[has]], 1).astype(np.int64)
    vs = None
    if fine._vertex_sharpness is not None:
        fvs = fine.vertex_sharpness
        vpts = np.flatnonzero(roles == 0)
        cv = fvs[vpts]
        vs = np.zeros(coarse.n_vertices)
        vs[vid[vpts]] = np.where(cv >= INFINITE, INFINITE, np.where(cv > 0, cv + 1.0, 0.0))
    return coarse.with_sharpness(edge_sharpness=(pairs, val[has]), vertex_sharpness=vs)


def _fan_lengths(rot, qv, nq, chain_starts, max_steps=256):
    """(nV,) number of quads in the fan through one quad of every coarse vertex.

    ``rot`` (m,) is the rotation to the next quad around the same vertex (−1 at the end of
    a boundary chain), ``chain_starts`` the quads whose e1 is a boundary edge point (where a
    chain starts). Walks all vertices at once, one step per round, dropping a vertex when
    its walk closes its cycle or ends its chain, so the work is one gather per quad and the
    rounds are as many as the largest fan; beyond ``max_steps`` rounds the remaining
    vertices are counted by connected components of the rotation links instead.
    """
    nV, m = nq.size, rot.size
    start = np.full(nV, -1, rot.dtype)
    start[qv] = np.arange(m, dtype=rot.dtype)  # any quad of the vertex (for a cycle)
    starts_per_v = np.bincount(qv[chain_starts], minlength=nV)
    start[qv[chain_starts]] = chain_starts  # a boundary vertex: walk its chain from the start
    out = np.zeros(nV, np.int64)
    out[starts_per_v > 1] = -1  # two chains: two fans
    act = np.flatnonzero((nq > 0) & (starts_per_v <= 1))
    s0 = start[act]
    cur = rot[s0]
    for step in range(1, max_steps + 1):
        done = (cur == s0) | (cur < 0)
        if done.any():  # (drop the finished walks only when there are some)
            out[act[done]] = step
            keep = ~done
            if not keep.any():
                return out
            act, s0, cur = act[keep], s0[keep], cur[keep]
        cur = rot.take(cur)
    # very long fans: count them exactly by the weak components of the links
    has = rot >= 0
    links = sp.csr_array((np.ones(int(has.sum())), rot[has], np.concatenate([[0], np.cumsum(has)])), shape=(m, m))
    _, fan = csgraph.connected_components(links, directed=True, connection="weak")
    lo = np.full(nV, m, np.int64)
    np.minimum.at(lo, qv, fan)
    hi = np.full(nV, -1, np.int64)
    np.maximum.at(hi, qv, fan)
    out[act] = np.where(lo[act] == hi[act], nq[act], -1)
    return out


def _component_scores(res: Unsubdivision, X, lab, keep: bool = True) -> np.ndarray:
    """Σ |D|² of the exact reverse per component (the 'smallest details' criterion); with
    ``keep`` (``X`` are the mesh's own positions, not rescaled ones) the reverse is kept."""
    from .solvers import exact_reverse_matrix  # (solvers builds on this module)

    C = exact_reverse_matrix(res) @ X
    D = X - res.apply(C)
    if keep:
        res.memo("exact_positions", lambda: C)  # what reverse_positions would compute next
    return np.bincount(lab.vcomp, weights=np.einsum("ij,ij->i", D, D), minlength=lab.ncomp)
