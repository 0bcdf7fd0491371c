"""Surface filter banks: the Sadeghi–Samavati construction for one Catmull–Clark level.

The curve construction of :mod:`mr.filters.curve` (Figure 1: ``A = S Ã``, ``P = P̃ S⁻¹``,
``B = T B̃``, ``Q = Q̃ T⁻¹``) with the exact reverse Catmull–Clark matrix as ``Ã``, the
Catmull–Clark matrix as ``P̃``, details on the fine vertices (all but one pivot per coarse
vertex) and :class:`mr.LocalFairing` as ``S`` — every operator sparse and local (bounded
non-zeros per row and column). docs/design.md §6 ("Multiresolution filters") has the formulas.

``omega`` in this module is the paper's *mesh* ω of Eq. 17, in ``[0, 1)`` (docs/design.md §3),
not the curve ω of :mod:`mr.filters.curve`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from mr._core.sparse import csr_from_triplets
from mr._core.validation import check_int
from mr.conditioning import check_mesh_omega
from mr.errors import ParameterError, TopologyError

from .curve import Filters, _compose, _pair

__all__ = ["SurfaceFilters", "surface_filters"]


@dataclass(frozen=True, eq=False)
class SurfaceFilters(Filters):
    """A biorthogonal filter bank for one level of a Catmull–Clark surface.

    Same algebra as :class:`Filters` (``A`` (n_c, n_f), ``B`` (n_d, n_f), ``P`` (n_f, n_c),
    ``Q`` (n_f, n_d), ``n_d = n_f - n_c``); bandwidth is replaced by :meth:`Filters.support`.

    Attributes
    ----------
    sites : (n_d,) int64
        Fine vertex of each detail (fine E and F points, plus a substitute at valence-3
        vertices; see :func:`surface_filters`).
    pivots : (n_c,) int64
        Fine vertex whose residual is *not* stored for each coarse vertex (its V point, or a
        substitute); that residual is the fixed combination ``Q`` gives.
    coarse : Mesh
        Coarse topology (positions: ``A @ fine.vertices``).
    unsubdivision : mr.reverse.Unsubdivision

    Examples
    --------
    >>> import mr
    >>> fine = mr.catmull_clark(mr.shapes.torus(4, 4), 1)
    >>> bank = surface_filters(fine)
    >>> bank.A.shape, bank.sites.shape, bank.pivots.shape, bank.coarse.n_vertices
    ((16, 64), (48,), (16,), 16)
    """

    sites: np.ndarray = None
    pivots: np.ndarray = None
    coarse: object = None
    unsubdivision: object = None

    def bandwidth(self, tol=0.0):
        """Not defined on a mesh (no expected diagonal): always raises; use :meth:`Filters.support`.

        Raises
        ------
        ParameterError
            Always.

        Examples
        --------
        >>> import mr
        >>> bank = surface_filters(mr.catmull_clark(mr.shapes.torus(4, 4), 1))
        >>> try:
        ...     bank.bandwidth()
        ... except ParameterError as e:
        ...     print(e)
        a surface filter bank has no expected diagonal; use support()
        """
        raise ParameterError("a surface filter bank has no expected diagonal; use support()")


def _block_inverse(M, max_block=256):
    """Inverse of a sparse matrix that is block diagonal up to a permutation (small blocks).

    The blocks are the connected components of the pattern graph of ``M``; they are inverted
    with one batched dense inverse per block size class (no loop over blocks). Raises
    ParameterError if a block is larger than ``max_block`` (the inverse would not be local)."""
    from scipy.sparse import csgraph

    M = sp.csr_array(M)
    n = M.shape[0]
    G = sp.csr_array((np.ones(M.nnz), M.indices, M.indptr), shape=M.shape)
    ncomp, lab = csgraph.connected_components(G + G.T, directed=False)
    sizes = np.bincount(lab, minlength=ncomp)
    if sizes.max() > max_block:
        raise ParameterError(f"the pivot block of the reverse matrix couples {sizes.max()} coarse "
                             f"vertices; its inverse would not be local")
    order = np.argsort(lab, kind="stable")
    start = np.zeros(ncomp + 1, np.int64)
    np.cumsum(sizes, out=start[1:])
    pos = np.empty(n, np.int64)
    pos[order] = np.arange(n) - start[lab[order]]
    C = M.tocoo()
    r, c, v = C.row.astype(np.int64), C.col.astype(np.int64), C.data
    rows, cols, vals = [], [], []
    for s in np.unique(sizes):  # one batch per block size: a handful of sizes
        comps = np.flatnonzero(sizes == s)
        slot = np.full(ncomp, -1, np.int64)
        slot[comps] = np.arange(comps.size)
        blocks = np.zeros((comps.size, s, s))
        keep = slot[lab[r]] >= 0
        np.add.at(blocks, (slot[lab[r[keep]]], pos[r[keep]], pos[c[keep]]), v[keep])
        inv = np.linalg.inv(blocks)
        members = order[(start[comps][:, None] + np.arange(s)[None, :]).ravel()].reshape(-1, s)
        rows.append(np.repeat(members, s, axis=1).ravel())
        cols.append(np.tile(members, (1, s)).ravel())
        vals.append(inv.ravel())
    return csr_from_triplets(rows, cols, vals, (n, n))


#: Relative tolerance under which two weights of a row of Ã count as equal when pivots are chosen.
_PIVOT_TIE = 1e-9


def _pivots(At, own, non_v):
    """One distinct pivot fine vertex per coarse vertex (row of ``Ã``).

    The own V point where the row reads it; otherwise (interior valence 3) a non-V fine vertex
    with the row's largest weight. Weights within ``_PIVOT_TIE`` (relative) of the row maximum
    are *ties*: the valence-3 rows of a symmetric configuration (a cube-like corner: 7/6 on
    each of the three edge points) are equal in exact arithmetic and differ only in rounding noise of the
    pseudo-inverse, so the choice must not depend on that noise. Among the tied candidates the
    pivots are an injective assignment (a maximum bipartite matching, deterministic), and only
    if the ties admit none, a maximum-weight one over all non-V entries of the rows.
    """
    from scipy.sparse import csgraph

    nc = At.shape[0]
    a_own = np.asarray(At[np.arange(nc), own]).ravel()
    piv = own.copy()
    sub = np.flatnonzero(np.abs(a_own) < 1e-12)
    if sub.size == 0:
        return piv
    C = sp.csr_array(At[sub])
    C.data = np.abs(C.data) * non_v[C.indices]  # never another vertex's V point
    C.eliminate_zeros()
    rows = np.repeat(np.arange(sub.size), np.diff(C.indptr))
    rmax = np.zeros(sub.size)
    np.maximum.at(rmax, rows, C.data)
    if np.any(rmax <= 0):
        v = int(sub[np.flatnonzero(rmax <= 0)[0]])
        raise ParameterError(f"coarse vertex {v}: its reverse row reads no fine vertex that can carry "
                             f"its residual; the trial detail basis cannot be built on this mesh")
    rows = np.repeat(np.arange(sub.size), np.diff(C.indptr))
    rel = C.data / rmax[rows]  # 1 at the row maximum
    top = rel >= 1.0 - _PIVOT_TIE
    T = sp.csr_array((np.ones(int(top.sum())), (rows[top], C.indices[top])), shape=C.shape)
    match = csgraph.maximum_bipartite_matching(T, perm_type="column")
    if np.any(match < 0):  # the ties alone cannot give distinct pivots: use every candidate
        cost = sp.csr_array((2.0 - rel, C.indices, C.indptr), shape=C.shape)  # in [1, 2): > 0
        try:
            _, match = csgraph.min_weight_full_bipartite_matching(cost)
        except ValueError:
            raise ParameterError("the valence-3 coarse vertices cannot get distinct pivot fine "
                                 "vertices; the trial detail basis cannot be built on this mesh") from None
    piv[sub] = match
    return piv


def surface_filters(fine_mesh, omega=0.5, iterations=1, S=None, T=None, coloring=None,
                    unsubdivision=None, boundary="edge"):
    """Sadeghi–Samavati filters for one Catmull–Clark level, with local operators only.

    Trial bank (fine geometry ``F`` with subdivision connectivity; ``n_f`` fine, ``n_c`` coarse
    vertices):

    * ``Ã`` = :func:`mr.reverse.exact_reverse_matrix` (``n_c × n_f``, docs/design.md §6), ``P̃`` = the
      Catmull–Clark matrix in fine order (``n_f × n_c``); ``Ã P̃ = I``.
    * Details live on ``n_f - n_c`` fine vertices ``J``: every fine vertex except one *pivot* per
      coarse vertex. The pivot is the V point where ``Ã`` reads it (every vertex except interior
      valence 3, whose row does not involve its own V point); for valence 3 the largest-weight
      fine vertex of its row that is not a V point. ``B̃ = E_Jᵀ (I - P̃Ã)``: the residual
      ``F - P̃ÃF`` at the sites. Since ``Ã (F - P̃ÃF) = 0`` the pivot residuals follow from the
      others: ``Q̃ = E_J - E_K Ã_K⁻¹ Ã_J`` with ``Ã_K`` the pivot columns of ``Ã`` — diagonal
      for the direct rows (docs/design.md §6: "fine V-point residual is a fixed combination of its
      neighbours' details": ``r_v' = (4 Σ r_e' - Σ r_f') / k²`` inside, ``(r_e1 + r_e2)/4`` on a
      boundary), small blocks around valence-3 vertices (inverted blockwise, exactly).
      Then ``[Ã; B̃][P̃ Q̃] = I`` (``ÃQ̃ = Ã_J - Ã_K Ã_K⁻¹ Ã_J = 0``, ``B̃P̃ = P̃_J - P̃_J ÃP̃ = 0``,
      ``B̃Q̃ = E_JᵀQ̃ - P̃_J ÃQ̃ = I``), square, hence also ``P̃Ã + Q̃B̃ = I``.

    Smoothing (Figure 1 with the paper's surface operator, §5.1–5.2): ``A = S Ã``,
    ``P = P̃ S⁻¹`` with ``S`` = :class:`mr.fairing.LocalFairing` on the coarse mesh; ``B = T B̃``,
    ``Q = Q̃ T⁻¹`` (identity ``T`` by default).

    Parameters
    ----------
    fine_mesh : Mesh
        Fine all-quad mesh with subdivision connectivity (e.g. ``data/bunny_semiregular.ply``).
    omega : float
        *Mesh* ω of Eq. 17, ``[0, 1)`` (passed to ``LocalFairing``).
    iterations : int
        ``LocalFairing`` iterations.
    S : (matrix, inverse) pair or object with ``matrix()``/``inverse_matrix()``, optional
        Replace the default ``LocalFairing(coarse, omega, iterations, coloring)``.
    T : same, optional
        Detail-side operator ``(n_d, n_d)``; identity by default.
    coloring : optional
        Passed to ``LocalFairing``.
    unsubdivision : mr.reverse.Unsubdivision, optional
        Reuse a computed coarse topology.
    boundary : {"edge", "corner"}
        Catmull–Clark boundary rule (for :func:`mr.reverse.unsubdivide`).

    Returns
    -------
    SurfaceFilters

    Raises
    ------
    TopologyError
        If the mesh has no subdivision connectivity, or a coarse component on which
        Catmull–Clark is not injective (closed, bipartite, every vertex of valence 3: the
        cube), where no biorthogonal bank exists.

    Examples
    --------
    >>> import mr
    >>> fine = mr.catmull_clark(mr.shapes.torus(4, 4), 1)
    >>> bank = surface_filters(fine, omega=0.5)
    >>> C, D = bank.decompose(fine.vertices)
    >>> C.shape, D.shape, bool(np.allclose(bank.reconstruct(C, D), fine.vertices))
    ((16, 3), (48, 3), True)
    """
    from mr.reverse import exact_reverse_matrix, unsubdivide
    from mr.reverse.rules import null_vectors

    # the parameters first: a refused call must not first spend the unsubdivision
    omega = check_mesh_omega(omega)
    iterations = check_int(iterations, "iterations")
    if unsubdivision is not None:
        from mr.reverse.connectivity import check_unsubdivision

        us = check_unsubdivision(unsubdivision, fine_mesh)
    else:
        us = unsubdivide(fine_mesh, boundary=boundary)
    singular = null_vectors(us.coarse)
    if singular:
        # P̃ has a null vector there, so no Ã with Ã P̃ = I exists: a bank would silently
        # reconstruct the wrong points (the min-norm reverse loses the alternating component)
        v = int(singular[0][0][0, 0])
        raise TopologyError(
            f"coarse vertex {v} lies on a closed component whose vertices all have valence 3 and whose "
            f"graph is bipartite (like a cube): Catmull–Clark is not injective there, so no biorthogonal "
            f"filter bank exists; mr.decompose reverses such meshes exactly (minimum-norm coarse points)")
    At = sp.csr_array(exact_reverse_matrix(us))
    At.eliminate_zeros()
    Pt = sp.csr_array(us.subdivision_matrix())
    nc, nf = At.shape
    piv = _pivots(At, np.asarray(us.vertex_of, np.int64), np.asarray(us.roles) != 0)
    is_piv = np.zeros(nf, bool)
    is_piv[piv] = True
    J = np.flatnonzero(~is_piv)
    nd = J.size
    AK = sp.csr_array(At[:, piv])
    AJ = sp.csr_array(At[:, J])
    AK_inv = _block_inverse(AK)
    # Q̃: identity on the sites, -Ã_K⁻¹ Ã_J on the pivots
    QK = sp.csr_array(-(AK_inv @ AJ))
    EJ = sp.csr_array((np.ones(nd), (J, np.arange(nd))), shape=(nf, nd))
    EK = sp.csr_array((np.ones(nc), (piv, np.arange(nc))), shape=(nf, nc))
    Qt = sp.csr_array(EJ + EK @ QK)
    Bt = sp.csr_array(EJ.T - Pt[J] @ At)
    for M in (Qt, Bt):
        M.data[np.abs(M.data) < 1e-15] = 0.0  # exact cancellations left as rounding noise
        M.eliminate_zeros()
    trial = SurfaceFilters(At, Bt, Pt, Qt, True, "reverse-CC", {}, J, piv, us.coarse, us)
    if S is None:
        from mr.fairing import LocalFairing

        S = LocalFairing(us.coarse, omega=omega, iterations=iterations, coloring=coloring)
        sname = f"LocalFairing(ω={float(omega):g}, it={iterations})"
    else:
        sname = "S"
    S_mat, S_inv = _pair(S, "S", nc)
    T_mat, T_inv = _pair(T, "T", nd) if T is not None else (None, None)
    base = _compose(trial, S_mat, S_inv, T_mat, T_inv, "", {})
    meta = {"S": S_mat, "S_inv": S_inv, "T": T_mat, "T_inv": T_inv, "trial": trial}
    return SurfaceFilters(base.A, base.B, base.P, base.Q, True, f"reverse-CC+{sname}", meta,
                          J, piv, us.coarse, us)
