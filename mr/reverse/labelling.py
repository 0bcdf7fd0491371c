"""The labelling of a fine quad mesh: which fine vertices are vertex, edge and face points.

The fine vertices of a Catmull–Clark mesh are vertex points V, edge points E and face points F;
every fine quad is (V, E, F, E) (docs/design.md §6, "Unsubdivide"). E versus V∪F is a
2-colouring of the vertex graph, V versus F alternate along quad diagonals. :class:`Labels`
finds both colourings from the connected components of the *diagonal graph* (both diagonals of
every quad; one breadth-first search per diagonal component, depth parity by runs of the BFS
order, pointer jumping for trees deeper than 4096) and lists, per mesh component, the up to
2 × 2 candidate labellings. :func:`estimate_scores` ranks them for ``prefer="auto"`` by a
quad-local estimate of the exact reverse's residual on a breadth-first sample
(:meth:`Labels.sample_quads`), so that only the winner is built by
:func:`mr.reverse.connectivity.unsubdivide`.

These are the building blocks of :func:`~mr.reverse.unsubdivide`; they are not re-exported by
:mod:`mr.reverse`.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph

from ..errors import TopologyError
from ..subdivision import edge_point_weights, face_point_weight
from .._core.validation import as_ids
from .rules import inverse_crease_weights, inverse_interior_weights

__all__ = ["PREFER", "Labels", "estimate_scores", "rotate_quads"]

#: Choices of :func:`~mr.reverse.unsubdivide`'s ``prefer``.
PREFER = ("auto", "primal", "dual")


def rotate_quads(Q, roles):
    """Every quad rotated so that its vertex-point corner comes first: (v, e1, f, e2).

    Parameters
    ----------
    Q : (m, 4) int
        Fine quads.
    roles : (n,) int8
        0 vertex point, 1 edge point, 2 face point (a labelling in which every quad is
        (V, E, F, E) up to rotation).

    Returns
    -------
    (m, 4) int
        ``Q`` itself when no quad needs rotating, else a rotated copy.

    Examples
    --------
    >>> rotate_quads(np.array([[5, 6, 7, 8]]), np.array([0] * 5 + [2, 1, 0, 1], np.int8)).tolist()
    [[7, 8, 5, 6]]
    """
    R = roles[Q]
    off = np.flatnonzero(R[:, 0] != 0)  # quads not starting at their vertex point
    if off.size == 0:  # e.g. every mesh mr's CatmullClark wrote
        return Q
    Ro = R[off]
    s = np.where(Ro[:, 1] == 0, 1, np.where(Ro[:, 2] == 0, 2, 3))
    out = Q.copy()
    for sh in (1, 2, 3):  # one column permutation per shift
        rows = off[s == sh]
        out[rows] = Q[rows][:, [sh, (sh + 1) % 4, (sh + 2) % 4, (sh + 3) % 4]]
    return out


def estimate_scores(Q, whole, roles, X, comp, ncomp, boundary):
    """Quad-local exact-reverse residual of one labeling, per component, on a sample of quads.

    The direct reverse rules (interior k ≠ 3, boundary, corner) need only sums over the quads
    at a vertex point, and the residual at an edge point, ``4e' − Σ (v_q + f'_q)``, or a face
    point, ``f' − mean v_q``, only the quads around it; both are scatter-adds over the quads.
    ``Q`` is a breadth-first ball of quads per component (:meth:`Labels.sample_quads`);
    only points whose quads all lie in it (``whole``) are used, and points next to an
    interior valence-3 vertex are left out (``cover`` is the fraction of E/F points tested).

    Parameters
    ----------
    Q : (m, 4) int
        Sample quads (indices into the sample's vertices).
    whole : (n,) bool
        Sample vertices all of whose quads are in ``Q``.
    roles : (n,) int8
        The candidate labelling on the sample's vertices.
    X : (n, 3) float
        Fine positions of the sample's vertices.
    comp : (n,) int
        Component of every sample vertex; ``ncomp`` components in all.
    boundary : {"edge", "corner"}

    Returns
    -------
    score : (ncomp,) float
        Σ |residual|² of the exact reverse (the inverse rules of docs/design.md §6) at the
        tested edge and face points.
    cover : (ncomp,) float
        Fraction of E/F points tested.
    ok : (ncomp,) bool
        False where the edge-point counts already rule the labelling out.

    Examples
    --------
    >>> import mr
    >>> fine = mr.catmull_clark(mr.shapes.cube())
    >>> Q = fine.face_indices.reshape(-1, 4)
    >>> roles = mr.CatmullClark(mr.shapes.cube()).roles
    >>> score, cover, ok = estimate_scores(Q, np.ones(26, bool), roles, fine.vertices,
    ...                                    np.zeros(26, int), 1, "edge")
    >>> bool(ok[0]), float(cover[0])
    (True, 0.0)
    """
    n = roles.size
    Qr = rotate_quads(Q, roles)
    v, e1, f, e2 = np.ascontiguousarray(Qr.T)
    cnt1 = np.bincount(e1, minlength=n)
    cnt2 = np.bincount(e2, minlength=n)
    bad_e = (roles == 1) & whole & ((cnt1 != cnt2) | (cnt1 < 1) | (cnt1 > 2))
    bad_q = bad_e[e1] | bad_e[e2] | (roles[Qr] != np.array([0, 1, 2, 1], np.int8)).any(axis=1)
    ok = np.bincount(comp[v], weights=bad_q, minlength=ncomp) == 0
    bE = cnt1 == 1
    nq = np.bincount(v, minlength=n).astype(np.float64)
    b1, b2 = bE[e1], bE[e2]
    vb = np.bincount(v, weights=b1 | b2, minlength=n) > 0
    k = np.where(vb, nq + 1, nq)
    fixed = (roles == 0) & vb & (nq == 1) if boundary == "corner" else np.zeros(n, bool)
    crease = (roles == 0) & vb & ~fixed
    gen = (roles == 0) & ~vb & (nq > 0) & (k != 3)
    # an edge point cut by the sample looks like a boundary edge: its vertex points are unknown
    cut_q = ~whole[e1] | ~whole[e2]
    known = (fixed | crease | gen | ((roles == 0) & (nq == 0))) & whole
    known &= np.bincount(v, weights=cut_q, minlength=n) == 0
    # coordinates as rows (3, n): the per-coordinate bincounts then read contiguous arrays
    XT = np.ascontiguousarray(X.T)
    C = np.empty_like(XT)
    a, be, bf = inverse_interior_weights(k, gen)
    c_self, c_edge = inverse_crease_weights()
    Xe1, Xf, Xe2 = XT[:, e1], XT[:, f], XT[:, e2]
    for d in range(3):
        se = np.bincount(v, weights=Xe1[d], minlength=n)
        sf = np.bincount(v, weights=Xf[d], minlength=n)
        sb = np.bincount(v, weights=np.where(b1, Xe1[d], 0.0) + np.where(b2, Xe2[d], 0.0), minlength=n)
        C[d] = np.where(gen, a * XT[d] + be * se + bf * sf, np.where(crease, c_self * XT[d] + c_edge * sb, XT[d]))
    unk = (roles == 0) & ~known
    unk_q = unk[v].astype(np.float64)
    Cv = C[:, v]
    res2 = np.zeros(n)
    # face points
    cntF = np.bincount(f, minlength=n).astype(np.float64)
    tf = (roles == 2) & whole & (np.bincount(f, weights=unk_q, minlength=n) == 0) & (cntF > 0)
    # edge points: e' minus the forward edge rule (interior: the ends and face points of its
    # two e1-quads; boundary: the ends from its e1- and e2-quad), boundary residuals at half
    # weight
    te = (roles == 1) & whole & (np.bincount(e1, weights=unk_q, minlength=n) + np.bincount(e2, weights=unk_q, minlength=n) == 0)
    w_face = face_point_weight(np.maximum(cntF, 1))
    (w_end, w_ef), (w_bnd, _) = edge_point_weights(True), edge_point_weights(False)
    for d in range(3):
        rf = XT[d] - np.bincount(f, weights=Cv[d], minlength=n) * w_face
        sv1 = np.bincount(e1, weights=Cv[d], minlength=n)
        sf1 = np.bincount(e1, weights=Xf[d], minlength=n)
        s2 = sv1 + np.bincount(e2, weights=Cv[d], minlength=n)
        re = np.where(bE, 0.5 * (XT[d] - w_bnd * s2), XT[d] - (w_end * sv1 + w_ef * sf1))
        res2 += np.where(tf, rf * rf, 0.0) + np.where(te, re * re, 0.0)
    # (float even for an empty sample, where bincount would return integers)
    score = np.bincount(comp, weights=res2, minlength=ncomp).astype(np.float64)
    tested = np.bincount(comp, weights=(tf | te), minlength=ncomp).astype(np.float64)
    total = np.bincount(comp, weights=(roles != 0) & whole, minlength=ncomp).astype(np.float64)
    cover = np.divide(tested, total, out=np.ones_like(tested), where=total > 0)
    return score, cover, ok


def _odd_cycle(face: int, why: str):
    raise TopologyError(f"no Catmull–Clark subdivision connectivity: face {face}: {why}")


class Labels:
    """Colourings of the fine vertex graph shared by all candidate labellings.

    Parameters
    ----------
    Q : (m, 4) int
        The fine quads.
    n : int
        Number of fine vertices.

    Attributes
    ----------
    QT : (4, m) int32 or int64
        The quads' corners as contiguous rows.
    ncomp : int
        Number of mesh components.
    vcomp : (n,) int
        Mesh component of every fine vertex.
    lowest : (ncomp,) int
        Lowest-numbered fine vertex of every component.

    Raises
    ------
    TopologyError
        Naming a face where the vertex graph has an odd cycle.

    Examples
    --------
    >>> import mr
    >>> fine = mr.catmull_clark(mr.shapes.cube())
    >>> lab = Labels(fine.face_indices.reshape(-1, 4), fine.n_vertices)
    >>> lab.ncomp
    1
    """

    def __init__(self, Q, n):
        m = Q.shape[0]
        self.Q, self.n = Q, n
        # Diagonal graph: both diagonals of every quad.
        # (int32 indices and float64 data are what csgraph works in: no conversion copies)
        # (corners as contiguous rows: strided columns of Q gather several times slower)
        # (int32 when the ids fit: half the memory traffic of every gather and scatter, and
        # the index type csgraph and scipy.sparse work in)
        idx = np.int32 if max(n, 4 * m) < 2**31 - 1 else np.int64
        self.QT = QT = Q.T.astype(idx, order="C")
        r = QT.reshape(-1)
        c = QT[[2, 3, 0, 1]].reshape(-1)
        # Every corner slot s (of 4m) links vertex r[s] to the opposite corner c[s]. Grouping
        # the slots by vertex is one counting pass: the CSR conversion of the (n, 4) CSC whose
        # column j holds the j-th corners of all quads (repeats and all: the conversion only
        # scatters), carrying c as its data, leaves each vertex's diagonal neighbours in slot
        # order, repeats included (a breadth-first search reads the lists in any order, with
        # repeats), so no row is ever sorted or deduplicated. csgraph works on float64 weights
        # and takes explicit zeros as edges: untouched calloc'd zeros cost nothing.
        cols = np.arange(0, r.size + 1, m, dtype=idx) if m else np.zeros(5, idx)
        by_vertex = sp.csc_array((c, r, cols), shape=(n, 4)).tocsr()
        G = sp.csr_array((np.zeros(r.size), by_vertex.data, by_vertex.indptr), shape=(n, n))
        del by_vertex
        k, self.dlab, par, droot, self.balls = _diagonal_bfs(G, n)
        # The quad's two corner classes must be different diagonal components, and every
        # diagonal component must face exactly one other (E faces V∪F): the 2-colouring.
        # (np.take: gathers by int32 ids at about twice the speed of fancy indexing; from
        # int8 labels when there are few components, a table that stays in cache)
        dl = self.dlab.astype(np.int8) if k <= 127 else self.dlab
        la, lb = dl.take(QT[0]), dl.take(QT[1])
        del dl
        same = la == lb
        if np.any(same):
            f = int(np.flatnonzero(same)[0])
            _odd_cycle(f, f"adjacent corners {int(Q[f, 0])} and {int(Q[f, 1])} are joined by a path of "
                          f"quad diagonals, so the vertex graph has an odd cycle and cannot be split "
                          f"into edge points and vertex/face points")
        if k == 2:  # (one mesh component: its corners alternate, checked just above)
            partner = np.array([1, 0])
            bad = np.zeros(0, bool)
        else:
            partner = np.full(k, -1, np.int64)
            partner[la] = lb
            partner[lb] = la
            bad = (partner[la] != lb) | (partner[lb] != la)
        if np.any(bad):
            f = int(np.flatnonzero(bad)[0])
            _odd_cycle(f, "the vertex graph has an odd cycle through this face (its 2-colouring into "
                          "edge points and vertex/face points fails)")
        lo = np.where(partner >= 0, np.minimum(np.arange(k), partner), np.arange(k))
        ulo, comp_of_d = np.unique(lo, return_inverse=True)
        self.ncomp = ulo.size
        self.comp_of_d = comp_of_d
        self.is_lo_d = np.arange(k) == lo  # the lower-numbered of the two classes
        self.vcomp = comp_of_d.take(self.dlab)
        self.vis_lo = self.is_lo_d.take(self.dlab)
        self.degree = np.diff(G.indptr)  # quads per vertex (one diagonal per quad corner)
        isolated = self.degree == 0  # in no quad: no diagonals
        self.isolated = isolated
        self.comp_isolated = np.zeros(self.ncomp, bool)
        self.comp_isolated[self.vcomp[isolated]] = True
        self.par = par
        # A diagonal component is bipartite if no diagonal joins equal parities.
        bad02 = par.take(QT[0]) == par.take(QT[2])
        bad13 = par.take(QT[1]) == par.take(QT[3])
        self.d_bad_face = np.full(k, m, np.int64)
        np.minimum.at(self.d_bad_face, self.dlab[QT[0][bad02]], np.flatnonzero(bad02))
        np.minimum.at(self.d_bad_face, self.dlab[QT[1][bad13]], np.flatnonzero(bad13))
        self.m = m
        # diagonal component sizes: one BFS order per component on the fast path
        d_size = (np.array([o.size for o in self.balls]) if len(self.balls) == k
                  else np.bincount(self.dlab, minlength=k))
        self.comp_size = np.bincount(comp_of_d, weights=d_size, minlength=self.ncomp)
        # every root is the lowest vertex of its diagonal component (_diagonal_bfs)
        self.lowest = np.full(self.ncomp, n, np.int64)
        np.minimum.at(self.lowest, comp_of_d, droot)
        # the two diagonal components of each mesh component
        self.d_of = np.full((self.ncomp, 2), -1, np.int64)  # [lo class, hi class]
        self.d_of[comp_of_d, (~self.is_lo_d).astype(np.int64)] = np.arange(k)

    def candidate_table(self, prefer, vertex_points, forced_by="vertex_points"):
        """(ncomp, 4, 2) candidates (x_is_lo, v_parity) in preference order; ``forced_by``
        names the argument the ``vertex_points`` came from (in errors).

        Examples
        --------
        >>> import mr
        >>> fine = mr.catmull_clark(mr.shapes.cube())
        >>> lab = Labels(fine.face_indices.reshape(-1, 4), fine.n_vertices)
        >>> lab.candidate_table("primal", None).tolist()  # primal, dual, two edge swaps
        [[[1, 0], [1, 1], [0, 0], [0, 1]]]
        """
        u = self.lowest
        xu = self.vis_lo[u].astype(np.int64)
        pu = self.par[u].astype(np.int64)
        primal = np.stack([xu, pu], 1)
        dual = np.stack([xu, 1 - pu], 1)
        sw0 = np.stack([1 - xu, np.zeros_like(xu)], 1)
        sw1 = np.stack([1 - xu, np.ones_like(xu)], 1)
        order = [primal, dual, sw0, sw1] if prefer != "dual" else [dual, primal, sw0, sw1]
        cands = np.stack(order, 1)
        self.forced = np.zeros(self.ncomp, bool)
        self.prefer = prefer
        if vertex_points is not None:
            vp = np.unique(as_ids(vertex_points, self.n, f"{forced_by} (fine vertex ids)"))
            if vp.size == 0:
                vertex_points = None  # nothing forced
        if vertex_points is not None:
            cw = self.vcomp[vp]
            want = np.stack([self.vis_lo[vp].astype(np.int64), self.par[vp].astype(np.int64)], 1)
            # two vertex points in the same component must agree
            uc, first = np.unique(cw, return_index=True)
            agree = np.all(want == want[first][np.searchsorted(uc, cw)], axis=1)
            if not np.all(agree):
                v = int(vp[np.flatnonzero(~agree)[0]])
                u = int(vp[first][np.searchsorted(uc, self.vcomp[v])])
                err = TopologyError(f"{forced_by}: fine vertex {v} cannot be a vertex point together with "
                                    f"{u} (same component, different classes)")
                err.vertex_points = (u, v)  # (a caller that forced them under other ids renames them)
                raise err
            cands[uc] = want[first][:, None, :]
            cands[uc, 1:] = -1  # only the forced candidate
            self.forced[uc] = True
        return cands

    def sample_quads(self, size=16384):
        """Quads of a breadth-first ball around every component's root (for estimates).

        A prefix of each BFS order (one per diagonal component; with the super-root search, a
        prefix of its single order, which visits every root first and grows all balls
        together) is a ball around the root. Returns the quads with all corners in the ball
        (relabelled to the ball's vertices), the ball's vertices ``sv`` (ns,) and the (ns,)
        mask of those whose quads all made it.

        Examples
        --------
        >>> import mr
        >>> fine = mr.catmull_clark(mr.shapes.cube())
        >>> Qs, sv, whole = Labels(fine.face_indices.reshape(-1, 4), fine.n_vertices).sample_quads()
        >>> Qs.shape, sv.shape, bool(whole.all())  # a small mesh is sampled whole
        ((24, 4), (26,), True)
        """
        Q, n = self.Q, self.n
        K = int(min(n, max(size, 256 * self.ncomp)))
        QT = self.QT
        if K >= n:  # small mesh: all of it
            Qs = Q
        else:
            inball = np.zeros(n, bool)
            for order in self.balls:  # one BFS order per run (at most a handful)
                inball[order[: max(K // len(self.balls), 1)]] = True
            # quads with a diagonal in the ball (the balls of the two classes of a component
            # grow from different roots and need not overlap): such a quad has corner 0 or 1
            # in the ball, so test the diagonals only on those
            cand = np.flatnonzero(inball.take(QT[0]) | inball.take(QT[1]))
            c = QT[:, cand]
            Qs = Q[cand[(inball[c[0]] & inball[c[2]]) | (inball[c[1]] & inball[c[3]])]]
        # relabel the ball's vertices 0..ns-1 so the estimates cost O(ball), not O(n)
        sv, local = np.unique(Qs, return_inverse=True)
        degs = np.bincount(local.reshape(-1), minlength=sv.size)
        whole = self.degree[sv] == degs  # every quad of the vertex is in the sample
        return local.reshape(Qs.shape), sv, whole

    def cand_name(self, comp, cand):
        """Name of candidate ``cand = (x_is_lo, v_parity)`` of component ``comp``: ``"primal"``,
        ``"dual"`` or ``"edge-swap"``.

        Examples
        --------
        >>> import mr
        >>> fine = mr.catmull_clark(mr.shapes.cube())
        >>> lab = Labels(fine.face_indices.reshape(-1, 4), fine.n_vertices)
        >>> cands = lab.candidate_table("primal", None)
        >>> [lab.cand_name(0, c) for c in cands[0]]
        ['primal', 'dual', 'edge-swap', 'edge-swap']
        """
        u = self.lowest[comp]
        if int(self.vis_lo[u]) != int(cand[0]):
            return "edge-swap"
        return "primal" if int(self.par[u]) == int(cand[1]) else "dual"

    def candidate_valid(self, cands):
        """(ncomp, 4) bool: candidates whose V∪F class is 2-colourable along the quad diagonals.

        Empty slots (``-1``) are invalid; a component with isolated vertices keeps only its
        primal slot.

        Examples
        --------
        >>> import mr
        >>> fine = mr.catmull_clark(mr.shapes.cube())
        >>> lab = Labels(fine.face_indices.reshape(-1, 4), fine.n_vertices)
        >>> lab.candidate_valid(lab.candidate_table("primal", None)).tolist()
        [[True, True, False, False]]
        """
        xo = cands[:, :, 0]
        okslot = xo >= 0
        # the V∪F class of the candidate must be 2-colourable along diagonals
        cls = np.where(xo == 1, 0, 1)  # column of d_of: lo class is column 0
        d = self.d_of[np.arange(self.ncomp)[:, None], np.clip(cls, 0, 1)]
        ok = okslot & (d >= 0)
        dd = np.where(d >= 0, d, 0)
        ok &= self.d_bad_face[dd] >= self.m
        # isolated vertices: the (single) primal slot only
        iso = self.comp_isolated
        ok[iso] = False
        ok[iso, 0] = True
        return ok

    def quad_coarse(self, cands):
        """(ncomp, 4) bool: candidates under which every face point is on 4 fine quads.

        A face point's quads are the corners of its coarse face, so these are the candidates
        whose coarse mesh is all quads: the ones another level can be removed from. (A face
        point on fewer quads is on the boundary, which the build refuses anyway.)

        Examples
        --------
        >>> import mr
        >>> fine = mr.catmull_clark(mr.shapes.cube())
        >>> lab = Labels(fine.face_indices.reshape(-1, 4), fine.n_vertices)
        >>> lab.quad_coarse(lab.candidate_table("primal", None))[0, :2].tolist()  # the dual's face points are on 3
        [True, False]
        """
        # the few vertices on other than 4 quads (extraordinary vertex points, the boundary),
        # counted per (component, diagonal class, parity): one table for all candidates
        odd = np.flatnonzero((self.degree != 4) & ~self.isolated)
        key = (self.vcomp.take(odd).astype(np.int64) * 2 + self.vis_lo.take(odd)) * 2 + self.par.take(odd)
        count = np.bincount(key, minlength=4 * self.ncomp).reshape(self.ncomp, 2, 2)
        x, vp = cands[:, :, 0], cands[:, :, 1]
        filled = x >= 0
        # face points: the non-edge class (vis_lo == x) at the other parity than vertex points
        n_odd = count[np.arange(self.ncomp)[:, None], np.clip(x, 0, 1), 1 - np.clip(vp, 0, 1)]
        return filled & (n_odd == 0)

    def bipartite_reasons(self, cands, valid):
        """Candidates whose V∪F class is not 2-colourable, as (comps, x, vpar, faces, msg).

        Examples
        --------
        >>> import mr
        >>> fine = mr.catmull_clark(mr.shapes.cube())
        >>> lab = Labels(fine.face_indices.reshape(-1, 4), fine.n_vertices)
        >>> cands = lab.candidate_table("primal", None)
        >>> comps, x, vpar, faces, msg = lab.bipartite_reasons(cands, lab.candidate_valid(cands))
        >>> comps.tolist(), faces.tolist()  # the two edge swaps fail at face 4
        ([0, 0], [4, 4])
        """
        xo = cands[:, :, 0]
        cls = np.where(xo == 1, 0, 1)
        d = self.d_of[np.arange(self.ncomp)[:, None], np.clip(cls, 0, 1)]
        cs, ss = np.nonzero(~valid & (xo >= 0) & (d >= 0))
        f = self.d_bad_face[d[cs, ss]]
        keep = f < self.m
        cs, ss = cs[keep], ss[keep]
        return (cs, cands[cs, ss, 0], cands[cs, ss, 1], f[keep],
                "the vertex/face-point class is not 2-colourable along quad diagonals")

    def roles(self, cands, choice, at=None):
        """(n,) int8 roles of the chosen candidates (or only at the vertices ``at``).

        Examples
        --------
        >>> import mr
        >>> fine = mr.catmull_clark(mr.shapes.cube())
        >>> lab = Labels(fine.face_indices.reshape(-1, 4), fine.n_vertices)
        >>> roles = lab.roles(lab.candidate_table("primal", None), np.array([0]))
        >>> np.bincount(roles).tolist()  # 8 vertex, 12 edge and 6 face points
        [8, 12, 6]
        """
        c = cands[np.arange(self.ncomp), choice]  # (ncomp, 2)
        sel = slice(None) if at is None else at
        if self.ncomp == 1:  # (one component: its candidate's two numbers, no per-vertex gather)
            x, vp = bool(c[0, 0]), c[0, 1]
        else:
            vc = self.vcomp[sel]
            x = c[vc, 0].astype(bool)
            vp = c[vc, 1]
        nonE = self.vis_lo[sel] == x
        roles = np.where(nonE, np.where(self.par[sel] == vp, 0, 2), 1).astype(np.int8)
        roles[self.isolated[sel]] = 0
        return roles

def _bfs_parity(order, pred, par, offset=0, max_levels=4096):
    """Depth parity of a breadth-first order, written into ``par[order]`` (root: ``offset``).

    In BFS order the position of a vertex's parent never decreases, so the levels are
    consecutive runs found by one ``searchsorted`` each (a loop over levels, not vertices).
    Very deep trees (more than ``max_levels``) use pointer jumping over the parents instead.

    Returns False if the tree was too deep (``par`` untouched).
    """
    m = order.size
    pos = np.empty(pred.size, np.int64)  # (int64: searchsorted would convert int32 every level)
    pos[order] = np.arange(m)
    pp = pos.take(pred.take(order[1:]))  # parent position of order[1:], non-decreasing
    starts = [0, 1]
    while starts[-1] < m:
        if len(starts) > max_levels:
            return False
        starts.append(1 + int(np.searchsorted(pp, starts[-1], side="left")))
    starts = np.asarray(starts)
    lev = np.repeat(((np.arange(starts.size - 1) + offset) & 1).astype(np.int8), np.diff(starts))
    par[order] = lev
    return True


def _jump_parity(p, roots, n):
    """Depth parity below ``roots`` by pointer jumping over the parents ``p`` (log depth rounds)."""
    par = np.ones(n, np.int8)
    par[roots] = 0
    while True:
        pp = p[p]
        if np.array_equal(pp, p):
            return par
        par = par ^ par[p]
        p = pp


def _diagonal_bfs(G, n, max_runs=4):
    """Components, depth parities and roots of the diagonal graph.

    Fast path: a single-source breadth-first search per component, from its lowest vertex
    (a mesh component has two diagonal components, so a connected mesh takes two runs). With
    more than ``max_runs`` components, the components come from ``connected_components`` and
    one BFS from a super-root joined to every component's root grows all trees at once.

    Returns
    -------
    k : int, dlab : (n,) component labels, par : (n,) int8 depth parity in the BFS tree of its
    component (roots 0), roots : (k,) the root (lowest vertex) of each component, balls : list
    of BFS orders (for samples).
    """
    dlab = np.full(n, -1, np.int32 if n < 2**31 else np.int64)
    par = np.zeros(n, np.int8)
    p = None
    roots, balls = [], []
    nxt = 0
    for run in range(max_runs):
        order, pred = csgraph.breadth_first_order(G, nxt, directed=True, return_predecessors=True)
        dlab[order] = run
        if not _bfs_parity(order, pred, par):
            if p is None:
                p = np.arange(n, dtype=np.int64)
            p[order[1:]] = pred[order[1:]]
            par[order] = _jump_parity(p, np.array([nxt]), n)[order]
        roots.append(nxt)
        balls.append(order)
        unseen = dlab < 0
        nxt = int(np.argmax(unseen))  # the lowest vertex not reached yet
        if not unseen[nxt]:
            return run + 1, dlab, par, np.array(roots, np.int64), balls
    k, dl = csgraph.connected_components(G, directed=True, connection="weak")
    dlab = dl.astype(np.int64)
    droot = np.full(k, n, np.int64)
    np.minimum.at(droot, dlab, np.arange(n, dtype=np.int64))
    Gc = G.tocoo()
    rr = np.concatenate([Gc.row, np.full(k, n), droot])
    cc = np.concatenate([Gc.col, droot, np.full(k, n)])
    Ga = sp.csr_array((np.ones(rr.size), (rr, cc)), shape=(n + 1, n + 1))
    order, pred = csgraph.breadth_first_order(Ga, n, directed=True, return_predecessors=True)
    par_all = np.zeros(n + 1, np.int8)
    if _bfs_parity(order, pred, par_all, offset=1):  # the super-root is level 0: roots get 0
        par = par_all[:n]
    else:
        p = pred[:n].astype(np.int64)
        p[droot] = droot
        par = _jump_parity(p, droot, n)
    return k, dlab, par, droot, [order[1:]]
