"""The Figure-13 multiresolution editor with incremental local updates at every level (paper §5.2).

Pipeline (docs/design.md §1)::

    fine F ──reverse CC──▶ coarse C̃ (+ details D_j) ──local fairing S──▶ smooth C = S C̃
    edit C → C'  ──S⁻¹──▶ C̃' = S⁻¹ C'  ──CC + details──▶ F' = P̃ C̃' + D

Because S⁻¹ (:class:`mr.fairing.LocalFairing`, Eq. 18) and every Catmull–Clark matrix P̃_j are
local, an edit changes a bounded set of vertices on every level above it, and the editor
recomputes exactly those (:mod:`mr.editor.pyramid`, docs/design.md §7). Level 0 is the smooth
coarse mesh C, level ``levels`` the fine mesh; an edit at level j > 0 changes level j's
positions, keeps the levels below, and lets the details between level j − 1 and j absorb the
change, so a later edit at a coarser level carries it along (multiresolution sculpting).

The incremental state equals a full recompute bit for bit (row-subset CSR products add in the
order of the full product; frames are evaluated by the same code on the touched rows), and
vertices outside the support are never written.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy.sparse import csgraph

from .._core.parallel import ahead, product, start
from .._core.rows import put_rows
from .._core.sparse import symmetric_from_edges
from .._core.validation import (as_ids, check_choice, check_int, check_mesh, check_real,
                                first_nonfinite_row, first_row_beyond, real_array)
from ..errors import MeshError, MeshFileError, ParameterError, TopologyError
from ..conditioning import check_inverse_fits
from ..fairing import LocalFairing
from ..geometry import VertexNormals
from ..mesh import Mesh
from ..multires import reverse_levels
from ..subdivision import BOUNDARY_RULES
from .pyramid import CatmullClarkReach, Level, SparseRows

__all__ = ["Editor", "EditResult"]

DETAILS = ("local", "global")
PREPARE = ("keep", "auto", "remesh", "subdivide")
FALLOFFS = ("rings", "geodesic")


def _level_tables(fine: Mesh, local: bool):
    """What a level needs from its fine mesh alone: the normals' tables (local details), the
    first neighbours of the frames' tangents and the length scale."""
    normals = VertexNormals(fine) if local else None
    fine.first_neighbour  # (cached with the mesh, where Level reads it)
    return normals, fine.surface_diagonal()


def _own_sharpness(base: Mesh):
    """A mesh's own creases as ``(edge_sharpness, vertex_sharpness)`` pairs of its vertex ids
    (None where it has none): for the reverse of its Catmull–Clark subdivision, whose vertex
    points carry the base's ids."""
    es = vs = None
    if base.has_creases:
        sharp = np.flatnonzero(base.edge_sharpness > 0)
        if sharp.size:
            es = (base.edges[sharp], base.edge_sharpness[sharp])
        corner = np.flatnonzero(base.vertex_sharpness > 0)
        if corner.size:
            vs = (corner, base.vertex_sharpness[corner])
    return es, vs


class _PendingLevel:
    """A level's operators being made on the pool from its unsubdivision's topology: P̃, the
    reach and the fine mesh's tables (unless already being made: ``tables``, a job) as
    separate jobs, so that no pool thread waits for another; :meth:`result` puts them
    together on the caller's thread."""

    def __init__(self, us, local: bool, tables=None):
        self._fine, self._local = us.fine, local
        self._P = start(us.subdivision_matrix)
        self._reach = start(lambda: CatmullClarkReach(us))
        self._tables = tables if tables is not None else start(lambda: _level_tables(us.fine, local))

    def result(self) -> Level:
        normals, scale = self._tables.result()
        level = Level(self._P.result(), self._fine, self._local, scale, self._reach.result(), normals)
        self._fine = None
        return level

    def abandon(self) -> None:
        for job in (self._P, self._reach, self._tables):
            job.abandon()


# estimated fine rows of an edit from which the editor plans levels ahead on another thread
PLAN_AHEAD_ROWS = 20_000


@dataclass
class EditResult:
    """What an edit (or an undo/redo) changed and what it cost (:attr:`Editor.last_edit`).

    Attributes
    ----------
    level : int
        The level that was edited (0: the smooth coarse mesh, ``levels``: the fine mesh).
    ids : (k,) int64
        The edited vertices of that level. This and the other arrays are read-only views of
        the editor's own arrays (copy one to change it).
    changed_levels : list of (k_j,) int64
        For every level 0 … ``levels``, the sorted rows whose positions were recomputed
        (empty below the edited level).
    coarse_changed : (k0,) int64
        Coarse vertices (C̃ = S⁻¹ C', Eq. 18) recomputed by the local inverse (empty for an
        edit above level 0).
    seconds : float
        Wall time of the incremental update.

    Examples
    --------
    >>> import mr
    >>> ed = mr.Editor(mr.catmull_clark(mr.shapes.torus(6, 4)), levels=1)
    >>> res = ed.move([0], [0.0, 0.0, 0.1])
    >>> res.changed.size < ed.fine.n_vertices
    True
    >>> res.changed.flags.writeable  # (views of the editor's own arrays)
    False
    """

    level: int
    ids: np.ndarray
    changed_levels: list
    coarse_changed: np.ndarray
    seconds: float = 0.0

    def __post_init__(self):
        # read-only views: the arrays are the editor's own (an undo step's ids, the row sets a
        # drag reuses), which a caller sorting or shuffling them in place would corrupt
        self.ids = _read_only(self.ids)
        self.changed_levels = [_read_only(rows) for rows in self.changed_levels]
        self.coarse_changed = _read_only(self.coarse_changed)

    @property
    def changed(self) -> np.ndarray:
        """(k,) int64 fine vertices whose position was recomputed (the support of the edit)."""
        return self.changed_levels[-1]


def _read_only(rows: np.ndarray) -> np.ndarray:
    view = rows.view()
    view.flags.writeable = False
    return view


MAX_COORDINATE = 1e60
"""Largest coordinate an edit may give a vertex. The frames' normals sum cross products (squared
lengths, ~1e121 here) and normalise them (their squares, ~1e243), which overflow beyond about
1e77; details are offsets within the level, and subdivision averages: below this bound no
step of an update can overflow, so the bound is the whole check (no pass over the result)."""

OVERFLOWING_COORDINATE = 1e70
"""Coarse positions beyond this (what S⁻¹ gives, not what an edit may give: a mesh near
:data:`MAX_COORDINATE` reverses to coarse positions a little beyond it) make the frames
overflow: the local inverse amplified the faired positions (too many iterations at this ω)."""

MIN_DIAGONAL = 1e-60
"""Smallest bounding-box diagonal of a fine mesh the editor takes. The frames' normals are
normalised through squared lengths of sums of cross products (fourth powers of edge
lengths), which underflow below about 1e-77: every frame would then count as degenerate and
the details would stop turning with the surface (an edit of a bunny at 1e-90 differed from the
same edit at unit scale by 25 % of the edit). The margin leaves room for edges 1e-4 of it."""


@dataclass
class _Entry:
    """One undo step: the rows that define the state and their values before and after.

    Level 0 stores smooth positions; level j > 0 stores the detail rows of level j
    (local coordinates or global offsets), so that undo restores the state bit for bit."""

    level: int
    ids: np.ndarray
    old: np.ndarray
    new: np.ndarray


class Editor:
    """Edit a fine quad mesh through a smooth coarse mesh with local fairing and local inverse.

    The paper's Figure 13 (§5.2): ``levels`` × reverse Catmull–Clark gives the coarse mesh C̃
    and details D; the local fairing S (Eq. 17) gives the smooth mesh C = S C̃ the user edits;
    an edit C' goes back through the local inverse C̃' = S⁻¹ C' (Eq. 18) and Catmull–Clark plus
    details F' = P̃ C̃' + D, updated incrementally (docs/design.md §1, §7).

    Parameters
    ----------
    fine_mesh : Mesh
        All-quad mesh with subdivision connectivity (e.g. from :func:`mr.semi_regular`).
    levels : int or "max"
        Catmull–Clark levels to peel off (:func:`mr.decompose`); ``"max"``: as many as the mesh
        has (over a mesh that ``prepare`` subdivides or remeshes, :data:`mr.remesh.LEVELS`).
    omega : float
        Mesh ω of the local fairing (Eq. 17), 0 ≤ ω < 1.
    iterations : int
        Fairing iterations (each moves every colour class once).
    details : {"local", "global"}
        Keep details in local frames of the subdivided surface (they turn with an edit,
        docs/design.md §5) or as global vectors.
    method : {"exact", "least-squares", "smooth"}
        Reverse Catmull–Clark method.
    coloring : (n_coarse,) int array_like or str, optional
        Vertex colouring of the coarse mesh for the fairing, or a method of
        :func:`mr.vertex_coloring` (default: bipartite if possible). Saved with the session.
    progress : callable, optional, keyword-only
        Called with a message (str) at each build stage (the CLI and the viewer print them).
    prepare : {"keep", "auto", "remesh", "subdivide"}, keyword-only
        ``"keep"`` (default): ``fine_mesh`` must have subdivision connectivity. Otherwise the
        mesh goes through :func:`mr.semi_regular` with this method first — ``"auto"`` keeps a
        mesh that has it, subdivides a quad-dominant polygon mesh (its coarsest level is then
        exactly that mesh) and remeshes a triangle scan; what was done is in
        :attr:`preparation` and reported through ``progress``.
    target_faces : int, optional, keyword-only
        Fine quads of a remesh (:func:`mr.semi_regular`'s ``target_faces``; its default
        otherwise).
    boundary : {"edge", "corner"}, keyword-only
        Catmull–Clark boundary rule of the fine mesh (:func:`mr.catmull_clark`); with a
        ``prepare`` other than ``"keep"``, the preparation's.
    edge_sharpness, vertex_sharpness : pair, optional, keyword-only
        Crease sharpness of the coarsest mesh that the fine mesh cannot show (a semi-sharp
        crease of sharpness ``s <= levels`` has faded to 0 there; docs/design.md §8), as in
        :func:`mr.decompose`: ``(ids, values)`` with fine vertex ids of the coarsest vertices
        (for a mesh made by :func:`mr.catmull_clark`, the base's own ids). With
        ``prepare="subdivide"`` (or ``"auto"`` subdividing) the input's own sharpness is
        used when these are not given, so the coarsest level is exactly the input, creases
        included.

    Attributes
    ----------
    input : Mesh
        The fine mesh the editor was built from (after :attr:`preparation`, if any).
    preparation : SemiRegular or None
        What ``prepare`` did (``.method_used``, ``.report``); None for ``prepare="keep"``.
    fairing : LocalFairing
        S and S⁻¹ on the coarse topology.
    params : dict
        ``levels``, ``omega``, ``iterations``, ``details``, ``method`` (``levels`` as a
        number), ``boundary``, and the given ``edge_sharpness``/``vertex_sharpness`` (as
        lists) if any: what a saved session rebuilds the editor with.
    last_edit : EditResult or None
        What the last edit, undo or redo changed; None before the first one.

    Examples
    --------
    >>> import mr
    >>> fine = mr.catmull_clark(mr.shapes.torus(6, 4), 2)
    >>> ed = mr.Editor(fine, levels=2, omega=0.5)
    >>> ed.smooth.n_vertices, ed.fine.n_vertices
    (24, 384)
    >>> _ = ed.move([3], [0.0, 0.0, 0.2])        # move one smooth-coarse vertex
    >>> bool(np.abs(ed.fine.vertices - ed.full_recompute().vertices).max() < 1e-12)
    True
    >>> _ = ed.undo()
    >>> ed.can_undo, ed.can_redo
    (False, True)
    """

    def __init__(self, fine_mesh: Mesh, levels=1, omega: float = 0.5, iterations: int = 1,
                 details: str = "local", method: str = "exact", coloring=None, *, progress=None,
                 prepare: str = "keep", target_faces: int | None = None, boundary: str = "edge",
                 edge_sharpness=None, vertex_sharpness=None):
        check_mesh(fine_mesh, "fine_mesh")
        prepare = check_choice(prepare, "prepare", PREPARE)
        details = check_choice(details, "details", DETAILS)
        boundary = check_choice(boundary, "boundary", BOUNDARY_RULES)
        # validate before anything is built; reverse_levels checks levels and method
        omega = check_real(omega, "omega", low=0.0, high=1.0, high_open=True, why="the mesh ω of Eq. 17")
        iterations = check_int(iterations, "iterations")
        if progress is not None and not callable(progress):
            raise ParameterError(f"progress must be a callable taking a message, got {type(progress).__name__}")
        say = progress or (lambda message: None)
        if target_faces is not None:
            check_int(target_faces, "target_faces", 1)
            if prepare in ("keep", "subdivide"):
                raise ParameterError(f"target_faces is the size of a remesh (prepare='auto' or 'remesh'); with "
                                     f"prepare={prepare!r} nothing is remeshed")
        self.preparation = None
        if prepare != "keep":
            fine_mesh, levels = self._prepare(fine_mesh, levels, prepare, target_faces, boundary, say)
            boundary = self.preparation.boundary
            if edge_sharpness is None and vertex_sharpness is None and self.preparation.method_used == "subdivide":
                edge_sharpness, vertex_sharpness = _own_sharpness(self.preparation.base)
        V = fine_mesh.vertices
        # refused before the build: an S⁻¹ whose amplified rounding overflows (the estimate's
        # lower bound, two colour classes; thousands of iterations would take minutes for nothing)
        check_inverse_fits("Editor", omega, iterations, 2, V, OVERFLOWING_COORDINATE)
        k = first_row_beyond(V, MAX_COORDINATE)  # (two flat passes: ~3 ms at 1.2M)
        if k is not None:
            raise MeshError(f"fine_mesh vertex {k} is at {V[k].tolist()}, beyond ±{MAX_COORDINATE:g}, the largest "
                            f"coordinate the editor handles (its frames square areas, whose squares would "
                            f"overflow): scale the mesh down")
        if V.size and fine_mesh.bbox_diagonal < MIN_DIAGONAL:
            raise MeshError(f"fine_mesh's bounding-box diagonal is {fine_mesh.bbox_diagonal:g}, below {MIN_DIAGONAL:g}, "
                            f"the smallest the editor handles (its frames square areas, whose squares would "
                            f"underflow): scale the mesh up")
        self.input = fine_mesh
        # The pyramid is built in two passes. Finest first, each level is reversed and its
        # operators made, then its unsubdivision (the meshes and their topology caches) is
        # released. A level's operators need only its topology: they are made on other
        # threads from the moment it is known, while its positions and the next levels are
        # reversed. Then coarsest first, each level's details are fitted to its reversed
        # positions over the level above as the editor computes it, so the state is exactly
        # a full update's.
        say(f"reverse Catmull-Clark ({levels} levels) of {fine_mesh.n_faces:,} faces")
        local = details == "local"
        pending, targets, topology = [], [fine_mesh.vertices], fine_mesh  # (levels="max" may find none)
        found = None  # the finest level semi_regular found keeping the mesh: not found again
        if self.preparation is not None and self.preparation.unsubdivision is not None:
            found = self.preparation.unsubdivision
            self.preparation = self.preparation._replaced(unsubdivision=None)  # (released after its level)
            # (the same call as reverse_levels makes: the same positions, boundary and coarse_quads)
            if not (levels == self.preparation.levels and edge_sharpness is None and vertex_sharpness is None
                    and found.fine is fine_mesh):
                found = None
        # the finest level's normal tables need only the input's faces: made while it is unsubdivided
        fine_tables = start(lambda: _level_tables(fine_mesh, local))

        def operators(us):
            where = f"{levels - len(pending)} of {levels}" if levels != "max" else f"{len(pending) + 1} from the fine mesh"
            say(f"operators of level {where} ({us.n_fine:,} vertices)")
            pending.append(_PendingLevel(us, local, fine_tables if us.fine is fine_mesh else None))

        built, creases = [], []
        try:
            for us, C in reverse_levels(fine_mesh, levels, method, boundary=boundary, edge_sharpness=edge_sharpness,
                                        vertex_sharpness=vertex_sharpness, on_topology=operators,
                                        unsubdivision=found):
                targets.append(C)
                topology = us.coarse
                creases.append(_own_sharpness(topology))  # (the levels' meshes are rebuilt from faces alone)
                us = None
            # levels="max" is stored as the number of levels found, so a saved session reloads the same
            self.params = dict(levels=len(pending), omega=omega, iterations=iterations, details=details, method=method,
                               boundary=boundary)
            for key, given in (("edge_sharpness", edge_sharpness), ("vertex_sharpness", vertex_sharpness)):
                if given is not None:  # (as JSON lists: a saved session rebuilds with them)
                    self.params[key] = [np.asarray(part).tolist() for part in given]
            self._topology = topology.with_vertices(targets.pop())  # its positions are C̃ before any edit
            say(f"local fairing of the {self._topology.n_vertices:,}-vertex coarse mesh")
            self.fairing = LocalFairing(self._topology, omega=omega, iterations=iterations, coloring=coloring)
            self._S_inv = SparseRows(self.fairing.inverse_matrix())
            self._smooth = self.fairing.apply(self._topology.vertices)
            self._coarse = product(self._S_inv.M, self._smooth)
            # the inverse amplifies what the fairing damped: far enough (or to ±inf), the frames of
            # the levels above would overflow (NaN fine positions, blamed on the input)
            v = first_row_beyond(self._coarse, OVERFLOWING_COORDINATE)
            if v is not None:
                raise MeshError(f"the editor's local inverse S⁻¹ puts coarse vertex {v} at {self._coarse[v].tolist()}, "
                                f"beyond ±{OVERFLOWING_COORDINATE:g}, where the frames overflow: it amplifies what the "
                                f"fairing damped exponentially in the iterations ({iterations} at omega = {omega:g}); "
                                f"use fewer iterations or a smaller omega")
            say("details and positions of every level")
            # coarsest first, each level as soon as its operators are made (the finest ones,
            # the largest, are still being made while the coarser levels are fitted)
            X = self._coarse
            while pending:
                lvl = pending[-1].result()
                pending.pop()
                lvl.fit(X, targets.pop())
                X = lvl.positions
                built.append(lvl)
        except BaseException:  # (no job may go on working on the input's caches after the error)
            for job in pending + [fine_tables]:
                job.abandon()
            raise
        del fine_tables
        self._levels: list[Level] = built
        self._level_topology: dict = {0: self._topology}
        # each intermediate level's creases (finest first above: level len - 1 - i), for its mesh
        self._level_creases = {len(creases) - 1 - i: c for i, c in enumerate(creases) if c != (None, None)}
        self._history: list = []
        self._future: list = []
        self.last_edit: EditResult | None = None
        self._cache = {}

    def _prepare(self, mesh, levels, prepare, target_faces, boundary, say):
        """Any mesh in (issue 15): a mesh with subdivision connectivity as it is, else through
        :func:`mr.semi_regular` (``"auto"`` subdivides a quad-dominant base, remeshes a scan)."""
        from ..remesh import LEVELS, semi_regular

        # "max": as many as a kept mesh has; a mesh subdivided or remeshed first has none of its
        # own, and gets semi_regular's default
        n_levels = LEVELS if levels == "max" else check_int(levels, "levels", 1)
        kw = {} if target_faces is None else dict(target_faces=target_faces)  # (checked by __init__)
        say(f"preparing {mesh} for editing ({prepare})")
        self.preparation = semi_regular(mesh, levels=n_levels, method=prepare, boundary=boundary, progress=say, **kw)
        for line in str(self.preparation.report).splitlines():
            say(line)
        kept = self.preparation.levels
        if self.preparation.method_used == "keep" and levels != "max" and kept < n_levels:
            raise TopologyError(
                f"the mesh has {kept} level(s) of Catmull–Clark subdivision connectivity, {n_levels} asked: "
                f"use levels={kept} (mr edit/view: --levels {kept}), or build {n_levels} levels over the mesh "
                f"itself with prepare='subdivide' (--subdivide) or over a remesh with prepare='remesh' (--remesh N)")
        return self.preparation.fine, levels if self.preparation.method_used == "keep" else self.preparation.levels

    # ------------------------------------------------------------------ state
    @property
    def levels(self) -> int:
        """Number of Catmull–Clark levels: edits go to levels 0 (smooth coarse) … ``levels`` (fine)."""
        return len(self._levels)

    def _level_index(self, level) -> int:
        return check_int(level, "level", 0, self.levels)

    def level_vertices(self, level: int) -> np.ndarray:
        """Current positions of ``level``, a read-only view (no copy).

        Parameters
        ----------
        level : int
            0 (the smooth coarse mesh C) … :attr:`levels` (the fine mesh).

        Returns
        -------
        (n_level, 3) float64

        Examples
        --------
        >>> import mr
        >>> ed = mr.Editor(mr.catmull_clark(mr.shapes.torus(6, 4), 2), levels=2)
        >>> [ed.level_vertices(j).shape[0] for j in range(ed.levels + 1)]
        [24, 96, 384]
        """
        j = self._level_index(level)
        return _read_only(self._smooth if j == 0 else self._levels[j - 1].positions)

    def level_mesh(self, level: int) -> Mesh:
        """The mesh of ``level`` with its current positions (a copy).

        Level 0 is :attr:`smooth`, level :attr:`levels` has the faces of the input (:attr:`fine`).

        Examples
        --------
        >>> import mr
        >>> ed = mr.Editor(mr.catmull_clark(mr.shapes.torus(6, 4), 2), levels=2)
        >>> ed.level_mesh(1).n_faces
        96
        """
        j = self._level_index(level)
        if j == 0:
            return self.smooth
        if j == self.levels:
            return self.fine
        return self._topology_of(j).with_vertices(self._levels[j - 1].positions)

    def _topology_of(self, j: int) -> Mesh:
        """The faces (and creases) of level j as a Mesh (made on first use; its positions are not
        meaningful)."""
        if j == self.levels and j > 0:
            return self.input
        if j not in self._level_topology:
            lvl = self._levels[j - 1]
            es, vs = self._level_creases.get(j, (None, None))
            self._level_topology[j] = Mesh.from_flat(np.zeros((lvl.n, 3)), lvl.face_indices, lvl.face_offsets,
                                                     validate=False, edge_sharpness=es, vertex_sharpness=vs)
        return self._level_topology[j]

    @property
    def smooth(self) -> Mesh:
        """The smooth coarse mesh C = S C̃ a user edits (Figure 13 (c)/(d)); positions via
        ``.vertices`` (n_coarse, 3), read-only: edit with :meth:`move` / :meth:`set`.

        Shares the topology of :attr:`coarse` (a copy of the positions only)."""
        if self._cache.get("smooth") is None:
            self._cache["smooth"] = self._topology.with_vertices(self._smooth)
        return self._cache["smooth"]

    @property
    def coarse(self) -> Mesh:
        """The coarse mesh C̃ = S⁻¹ C after the last edit (Figure 13 (b)/(e)); positions via
        ``.vertices`` (n_coarse, 3)."""
        if self._cache.get("coarse") is None:
            self._cache["coarse"] = self._topology.with_vertices(self._coarse)
        return self._cache["coarse"]

    @property
    def fine(self) -> Mesh:
        """The current fine mesh F' = P̃ C̃' + D (Figure 13 (f); input faces and vertex order).

        A copy made on first access after an edit; :meth:`level_vertices` gives a view."""
        if self._cache.get("fine") is None:
            X = self._levels[-1].positions if self._levels else self._coarse
            self._cache["fine"] = self.input.with_vertices(X)
        return self._cache["fine"]

    @property
    def can_undo(self) -> bool:
        """True if there is an edit to undo."""
        return bool(self._history)

    @property
    def can_redo(self) -> bool:
        """True if there is an undone edit to redo (a new edit clears the redo stack)."""
        return bool(self._future)

    def _full_update(self):
        """Recompute every level from the smooth positions and the details."""
        self._cache = {}
        product(self._S_inv.M, self._smooth, out=self._coarse)
        X = self._coarse
        for lvl in self._levels:
            lvl.full(X)
            X = lvl.positions

    def full_recompute(self) -> Mesh:
        """The fine mesh recomputed from scratch from :attr:`smooth` and the current details.

        S⁻¹ on every coarse vertex (the local inverse of Eq. 18 as the sparse matrix
        :meth:`mr.LocalFairing.inverse_matrix`, whose rows every edit applies), then every
        level's full product and frames; the editor's state is not touched. The incremental
        state equals it bit for bit, at any ω and number of iterations (the class-by-class
        sweep of :meth:`mr.LocalFairing.inverse` gives the same numbers up to its rounding,
        which grows with ω: 9e-12 of the diagonal at ω = 0.9 and 3 iterations).

        Returns
        -------
        Mesh
            Same faces and vertex order as :attr:`fine`.

        Examples
        --------
        >>> import mr
        >>> ed = mr.Editor(mr.catmull_clark(mr.shapes.torus(6, 4)), levels=1)
        >>> ed.full_recompute().n_vertices == ed.fine.n_vertices
        True
        """
        X = product(self._S_inv.M, self._smooth)
        for lvl in self._levels:
            X = lvl.evaluate(X)
        return self.input.with_vertices(X, copy=self.levels == 0)  # (a fresh array from the levels)

    # ------------------------------------------------------------------ edits
    def _ids(self, ids, level: int = 0) -> np.ndarray:
        n = self.level_vertices(level).shape[0]
        return as_ids(ids, n, "coarse vertex ids" if level == 0 else f"vertex ids of level {level}")

    def set(self, ids, positions, *, level: int = 0) -> EditResult:
        """Move vertices ``ids`` of ``level`` to ``positions`` and update every level above.

        Parameters
        ----------
        ids : (k,) int array_like
            Vertex ids of that level (a repeated id: the last position wins).
        positions : (k, 3) or (3,) float
            New positions (a (3,) vector moves every id to the same point).
        level : int, keyword-only
            0 (the smooth coarse mesh C, through the local inverse S⁻¹ of Eq. 18) …
            :attr:`levels` (the fine mesh). Above 0, the details between level − 1 and level
            absorb the change (docs/design.md §7).

        Returns
        -------
        EditResult
            Also kept as :attr:`last_edit`; the mesh is :attr:`fine` (or :meth:`level_mesh`).

        Examples
        --------
        >>> import mr
        >>> ed = mr.Editor(mr.catmull_clark(mr.shapes.torus(6, 4)), levels=1)
        >>> ed.set([0], [1.5, 0.0, 0.0]).level
        0
        """
        j = self._level_index(level)
        ids = self._ids(ids, j)
        return self._set(j, ids, _as_rows(positions, ids.size, "positions", ids, j))

    def _set(self, j: int, ids: np.ndarray, pos: np.ndarray) -> EditResult:
        """:meth:`set` on validated arguments (level index, int64 ids, finite (k, 3) rows)."""
        if ids.size == 0:
            self.last_edit = self._result(j, ids, time.perf_counter())
            return self.last_edit
        if ids.size > 1:  # duplicates: the last one wins, as with numpy assignment
            _, last = np.unique(ids[::-1], return_index=True)
            keep = ids.size - 1 - last
            ids, pos = ids[keep], pos[keep]
        k = first_row_beyond(pos, MAX_COORDINATE)
        if k is not None:
            raise ParameterError(f"vertex {int(ids[k])} of level {j} would move to {pos[k].tolist()}, beyond "
                                 f"±{MAX_COORDINATE:g} (the frames square areas, whose squares would overflow)")
        if j == 0:
            entry = _Entry(0, ids, self._smooth[ids].copy(), pos)
        else:
            lvl = self._levels[j - 1]
            entry = _Entry(j, ids, lvl.details[ids].copy(), lvl.details_for(ids, pos))
        self._history.append(entry)
        self._future.clear()
        self.last_edit = self._restore(entry, entry.new)  # an edit is a redo of its own entry
        return self.last_edit

    def move(self, ids, delta, *, level: int = 0) -> EditResult:
        """Translate vertices ``ids`` of ``level`` by ``delta`` and update every level above.

        Parameters
        ----------
        ids : (k,) int array_like
        delta : (3,) or (k, 3) float
        level : int, keyword-only
            0 (smooth coarse, the default) … :attr:`levels` (fine); see :meth:`set`.

        Returns
        -------
        EditResult

        Examples
        --------
        >>> import mr
        >>> ed = mr.Editor(mr.catmull_clark(mr.shapes.torus(6, 4), 2), levels=2)
        >>> res = ed.move([0, 1], [0.0, 0.0, 0.1])                 # smooth coarse vertices
        >>> res = ed.move([5], [0.0, 0.02, 0.0], level=1)         # a vertex of level 1
        >>> res.changed_levels[0].size, res.level
        (0, 1)
        """
        j = self._level_index(level)
        ids = self._ids(ids, j)
        d = _as_rows(delta, ids.size, "delta", ids, j)
        d += self.level_vertices(j)[ids]
        return self._set(j, ids, d)

    def move_region(self, center: int, delta, radius: float, falloff: str = "rings", *,
                    level: int = 0) -> EditResult:
        """Move a neighbourhood of ``center`` with a smooth falloff (Figure 13 (d)).

        Parameters
        ----------
        center : int
            Vertex of ``level`` that moves by the full ``delta``.
        delta : (3,) float
        radius : float
            In rings (``falloff="rings"``) or in length units along edges (``"geodesic"``,
            Dijkstra over edge lengths of that level's current mesh).
        falloff : {"rings", "geodesic"}
            Weight ``(1 − (d/r)²)²`` of the distance d, zero at and beyond the radius.
        level : int, keyword-only
            0 (smooth coarse, the default) … :attr:`levels` (fine).

        Returns
        -------
        EditResult
            One undo step.

        Examples
        --------
        >>> import mr
        >>> ed = mr.Editor(mr.catmull_clark(mr.shapes.torus(8, 6)), levels=1)
        >>> res = ed.move_region(0, [0.0, 0.0, 0.1], radius=2)   # the vertex and its 1-ring
        >>> res.ids.size
        5
        """
        j = self._level_index(level)
        X = self.level_vertices(j)
        n = X.shape[0]
        c = check_int(center, "center (a vertex id of the edited level)", 0, n - 1)
        radius = check_real(radius, "radius", low=0.0, low_open=True)
        falloff = check_choice(falloff, "falloff", FALLOFFS)
        delta = _as_rows(delta, 1, "delta", [c], j)[0]
        topo = self._topology_of(j)
        if falloff == "rings":
            W = topo.adjacency.astype(np.float64)
        else:
            e = topo.edges
            W = symmetric_from_edges(e, n, np.linalg.norm(X[e[:, 0]] - X[e[:, 1]], axis=1))
        d = csgraph.dijkstra(W, indices=c, limit=radius)  # explores only within radius
        ids = np.flatnonzero(d < radius)
        w = (1 - (d[ids] / radius) ** 2) ** 2
        return self._set(j, ids, X[ids] + w[:, None] * delta[None, :])

    def _propagate(self, level: int, ids: np.ndarray, t0: float) -> EditResult:
        """Recompute the levels above ``level`` from its changed rows ``ids``."""
        changed = [np.zeros(0, np.int64)] * (self.levels + 1)
        changed[level] = ids
        coarse_rows = np.zeros(0, np.int64)
        if level == 0:
            # local inverse: the rows of S⁻¹ reading an edited column (Eq. 18)
            coarse_rows = self._S_inv.rows_of_columns(ids)
            put_rows(self._coarse, coarse_rows, self._S_inv.product(coarse_rows, self._smooth))
            X, cols = self._coarse, coarse_rows
        else:
            X, cols = self._levels[level - 1].positions, ids

        def plans(cols):
            """Every level's plan, from topology alone, until one takes the full product."""
            for k in range(level, self.levels):
                plan = self._levels[k].plan(cols)
                yield plan
                if plan.touched is None:
                    return
                cols = plan.touched

        # The levels' plans are made on another thread while the levels below them compute,
        # when the edit is large enough to pay for the handoffs (a small edit's plans take
        # less than the GIL passing between two threads: 1.9 against 2.8 ms for one coarse
        # vertex of a levels=2 editor on 1.2M quads). The rows grow about sevenfold a level
        # (a fourfold refinement and a ring around it: 13 coarse rows, 665 fine rows two levels up).
        k = level
        large = cols.size * 7.0 ** (self.levels - level) >= PLAN_AHEAD_ROWS
        for plan in (ahead if large else iter)(plans(cols)):
            cols = self._levels[k].apply(X, plan)
            X = self._levels[k].positions
            changed[k + 1] = cols
            k += 1
        for k in range(k, self.levels):  # after a full product: the rows that changed
            cols = self._levels[k].update(X, cols)
            X = self._levels[k].positions
            changed[k + 1] = cols
        return EditResult(level=level, ids=ids, changed_levels=changed, coarse_changed=coarse_rows,
                          seconds=time.perf_counter() - t0)

    def _result(self, level, ids, t0):
        return EditResult(level=level, ids=ids, changed_levels=[np.zeros(0, np.int64)] * (self.levels + 1),
                          coarse_changed=np.zeros(0, np.int64), seconds=time.perf_counter() - t0)

    def _restore(self, entry: _Entry, values: np.ndarray) -> EditResult:
        """Put ``values`` (an entry's old or new rows) back and update the levels above."""
        t = time.perf_counter()
        self._cache = {}
        if entry.level == 0:
            self._smooth[entry.ids] = values
        else:
            self._levels[entry.level - 1].set_details(entry.ids, values)
        return self._propagate(entry.level, entry.ids, t)

    def undo(self) -> EditResult | None:
        """Undo the last edit; None if there is nothing to undo.

        Returns
        -------
        EditResult or None
            What the undo recomputed (also :attr:`last_edit`); the state is bit-identical to
            the one before the edit.

        Examples
        --------
        >>> import mr
        >>> ed = mr.Editor(mr.catmull_clark(mr.shapes.torus(6, 4)), levels=1)
        >>> before = ed.fine.vertices
        >>> _ = ed.move([0], [0.0, 0.0, 0.1])
        >>> _ = ed.undo()
        >>> bool(np.array_equal(ed.fine.vertices, before)), ed.undo()
        (True, None)
        """
        if not self._history:
            return None
        entry = self._history.pop()
        self._future.append(entry)
        self.last_edit = self._restore(entry, entry.old)
        return self.last_edit

    def redo(self) -> EditResult | None:
        """Redo the last undone edit; None if there is nothing to redo.

        Examples
        --------
        >>> import mr
        >>> ed = mr.Editor(mr.catmull_clark(mr.shapes.torus(6, 4)), levels=1)
        >>> _ = ed.move([0], [0.0, 0.0, 0.1]); after = ed.fine.vertices
        >>> _ = ed.undo(); _ = ed.redo()
        >>> bool(np.array_equal(ed.fine.vertices, after))
        True
        """
        if not self._future:
            return None
        entry = self._future.pop()
        self._history.append(entry)
        self.last_edit = self._restore(entry, entry.new)
        return self.last_edit

    def _replace_history(self, history: list, future: list) -> None:
        """Start from the built state, put every undo step's new rows back in order, recompute
        the levels once and take the given undo and redo stacks (:mod:`mr.editor.session`).

        Every step's rows before it must be, bit for bit, what the steps before it leave (undo
        steps in order, then the redo steps in the order a redo takes them): a step that does
        not fit would make undo or redo put foreign values in (MeshFileError).
        """
        def rows(e):
            return self._smooth if e.level == 0 else self._levels[e.level - 1].details

        def fit(steps, what):
            for k, e in steps:
                if not np.array_equal(rows(e)[e.ids], e.old):
                    raise MeshFileError(f"{what} step {k}: its rows before the edit are not the state the steps "
                                        f"before it leave (a session whose history was changed)")
                rows(e)[e.ids] = e.new

        fit(enumerate(history), "undo")
        kept = [(e, rows(e)[e.ids].copy()) for e in future]
        try:  # (the redo steps are checked by taking them, then put back)
            fit(((len(future) - 1 - k, e) for k, e in enumerate(reversed(future))), "redo")
        finally:
            for e, old in kept:
                rows(e)[e.ids] = old
        self._history, self._future = list(history), list(future)
        self._full_update()

    # ------------------------------------------------------------------ sessions
    def save(self, path):
        """Save the editing session atomically (format: :mod:`mr.editor.session`).

        Parameters
        ----------
        path : str or Path
            ``.npz`` is appended if the name does not end with it.

        Returns
        -------
        Path
            The file written.

        Examples
        --------
        >>> import tempfile, pathlib, mr
        >>> ed = mr.Editor(mr.catmull_clark(mr.shapes.torus(6, 4)), levels=1)
        >>> p = ed.save(pathlib.Path(tempfile.mkdtemp()) / "session")
        >>> p.name
        'session.npz'
        """
        from .session import save_session

        return save_session(self, path)

    @classmethod
    def load(cls, path) -> "Editor":
        """Load a session written by :meth:`save`: the same state, history and redo stack.

        Parameters
        ----------
        path : str or Path

        Returns
        -------
        Editor

        Raises
        ------
        FileNotFoundError
            If there is no such file.
        MeshFileError
            If the file is not an intact session (checksum, structure, values).

        Examples
        --------
        >>> import tempfile, pathlib, mr
        >>> ed = mr.Editor(mr.catmull_clark(mr.shapes.torus(6, 4)), levels=1)
        >>> _ = ed.move([0], [0.0, 0.0, 0.1])
        >>> back = mr.Editor.load(ed.save(pathlib.Path(tempfile.mkdtemp()) / "s.npz"))
        >>> bool(np.array_equal(back.fine.vertices, ed.fine.vertices)), back.can_undo
        (True, True)
        """
        from .session import load_session

        return load_session(path, cls)


def _as_rows(values, k: int, name: str, ids=None, level: int = 0) -> np.ndarray:
    """``values`` as a fresh finite (k, 3) float array; (3,) and (1, 3) broadcast to k rows
    (errors name the vertex of ``ids`` at ``level``)."""
    arr = np.array(real_array(values, f"{name} (shape (3,) or ({k}, 3))"))
    if arr.shape in ((3,), (1, 3)):
        arr = np.repeat(arr.reshape(1, 3), k, axis=0)
    if arr.shape != (k, 3):
        raise ParameterError(f"{name} must have shape (3,) or ({k}, 3), got {arr.shape}")
    r = first_nonfinite_row(arr)
    if r is not None:
        who = (f"row {r}" if ids is None else f"coarse vertex {int(ids[r])}" if level == 0
               else f"vertex {int(ids[r])} of level {level}")
        raise ParameterError(f"{name} must be finite: {who} would move to/by {arr[r].tolist()}")
    return arr
