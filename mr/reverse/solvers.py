"""The reverse solvers: exact (the local inverse), least squares, smooth (docs/design.md §6).

:func:`reverse_catmull_clark` is the one-off function (a fine Mesh in, ``(coarse, details)``
out, in the order of ``F = P̃ C + D``); :func:`reverse_positions` the array path on a
precomputed :class:`~mr.reverse.Unsubdivision`; :func:`exact_reverse_matrix` the exact reverse
as a sparse matrix.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse import linalg as spla

from .._core.validation import as_points, check_choice, check_real, finite_result
from ..errors import ParameterError
from ..geometry import local_coordinates, umbrella_operator
from ..subdivision import BOUNDARY_RULES
from .connectivity import Unsubdivision, check_unsubdivision, unsubdivide
from .details import DETAIL_FRAMES, Details
from .rules import exact_matrix, null_vectors

__all__ = ["exact_reverse_matrix", "fine_details", "reverse_catmull_clark", "reverse_positions", "REVERSE_METHODS"]

#: Choices of :func:`reverse_catmull_clark`'s ``method``.
REVERSE_METHODS = ("exact", "least-squares", "smooth")


def exact_reverse_matrix(unsub: Unsubdivision) -> sp.csr_array:
    """The local inverse of the Catmull–Clark rules as a sparse matrix (docs/design.md §6).

    Rows per coarse vertex ``v`` (``v'``, ``e'_j``, ``f'_j`` its fine vertex, edge and face
    points; ``k`` its valence):

    * interior, ``k ≠ 3``: ``v = k/(k−3) v' − 4/(k(k−3)) Σ e'_j + 1/(k(k−3)) Σ f'_j``
      (eliminate ``Σ v_j = 4 Σ e'_j − k v − 2 Σ f'_j`` from the vertex rule);
    * boundary: ``v = 2 v' − (e'_1 + e'_2)/2``; fixed corner (``boundary="corner"``) and
      isolated: ``v = v'``;
    * interior ``k = 3``: the mean over already recovered neighbours ``a`` of
      ``4 e'_{va} − f'_1 − f'_2 − a``, in breadth-first layers (rows composed sparsely);
    * closed components with only interior valence-3 vertices: the minimum-norm least-squares
      solution of the edge relations ``v_i + v_j = 4 e'_ij − f'_1 − f'_2`` (:mod:`mr.reverse`:
      Catmull–Clark is singular there when the component is bipartite);
    * a coarse mesh with creases: the inverse of OpenSubdiv's blended masks
      (:func:`mr.reverse.rules.creased_inverse_weights`; crease ``v = 2v' − (e'_a + e'_b)/2``,
      corner ``v = v'``, docs/design.md §8).

    The weights are those of :mod:`mr.reverse.rules`; the matrix is built once per
    Unsubdivision and kept.

    Parameters
    ----------
    unsub : Unsubdivision

    Returns
    -------
    (n_coarse, n_fine) csr_array
        ``C = A @ F`` with ``F`` in the fine mesh's own vertex order; ``A P̃ = I`` except on the
        null space described above.

    Examples
    --------
    >>> import mr
    >>> us = mr.unsubdivide(mr.catmull_clark(mr.shapes.torus(4, 4)))
    >>> A = exact_reverse_matrix(us)
    >>> A.shape, bool(np.allclose((A @ us.subdivision_matrix()).toarray(), np.eye(16)))
    ((16, 64), True)
    """
    check_unsubdivision(unsub, what="exact_reverse_matrix's argument")
    return unsub.memo("exact_reverse_matrix",
                      lambda: exact_matrix(unsub.coarse, unsub.boundary, unsub.cc_to_fine))


def reverse_catmull_clark(mesh, method: str = "exact", *, details: str = "local", lam: float = 0.3,
                          boundary: str | None = None, prefer: str = "auto", vertex_points=None,
                          unsubdivision: Unsubdivision | None = None):
    """Reverse one level of Catmull–Clark: coarse mesh plus the details that make it lossless.

    The first step of the paper's Figure 13 pipeline (§5.2, Figure 13 a→b): ``F = P̃ C + D``
    exactly (docs/design.md §1, §6).

    Parameters
    ----------
    mesh : Mesh
        Fine all-quad mesh with subdivision connectivity (ignored if ``unsubdivision`` given).
    method : {"exact", "least-squares", "smooth"}
        ``"exact"``: the local inverse of the rules, :func:`exact_reverse_matrix` (zero details
        on exact Catmull–Clark data). ``"least-squares"``: ``min ‖P̃ C − F‖`` (normal equations,
        sparse LU): the smallest details of all. ``"smooth"``: Sadeghi & Samavati's smooth
        reverse, ``min ‖P̃ C − F‖² + lam ‖L C‖²`` with ``L`` the uniform (umbrella) Laplacian of
        the coarse mesh — a coarse mesh with lower energy (better for editing, paper Fig. 1)
        for slightly larger details. Solved globally here (their filters are local
        approximations of the same objective).
    details : {"local", "global"}
        Store ``D = F − P̃ C`` in the local frames (:func:`~mr.geometry.detail_frames`,
        docs/design.md §5) of the subdivided coarse surface ``P̃ C``, so that details follow an
        edit (the default), or as global vectors.
    lam : float >= 0
        Smoothness weight of ``"smooth"``; the range [0.25, 0.5] of Sadeghi & Samavati, default
        0.3.
    boundary, prefer, vertex_points :
        Passed to :func:`~mr.reverse.unsubdivide` (``boundary`` None: ``"edge"``).
    unsubdivision : Unsubdivision, optional
        Reuse a topology computed before: its boundary rule is the reverse's (a different
        ``boundary``, or ``vertex_points``, given with it is refused: it would be ignored).

    Returns
    -------
    coarse : Mesh
        ``unsubdivision.coarse`` topology with the reversed positions ``C`` (n_coarse, 3).
    details : Details
        In the fine mesh's own vertex order; ``F = P̃ C + D`` to rounding.

    Examples
    --------
    >>> import mr
    >>> base = mr.shapes.torus(4, 6)
    >>> coarse, details = reverse_catmull_clark(mr.catmull_clark(base))
    >>> bool(np.allclose(coarse.vertices, base.vertices)), details.frame, details.norm() < 1e-12
    (True, 'local', True)
    """
    check_choice(method, "method", REVERSE_METHODS)
    check_choice(details, "details", DETAIL_FRAMES)
    lam = check_real(lam, "lam", low=0.0)
    if boundary is not None:
        check_choice(boundary, "boundary", BOUNDARY_RULES)
    if unsubdivision is None:
        us = unsubdivide(mesh, prefer=prefer, vertex_points=vertex_points, boundary=boundary or "edge")
    else:
        us = check_unsubdivision(unsubdivision)
        if boundary is not None and boundary != us.boundary:
            raise ParameterError(f"boundary={boundary!r}, but the unsubdivision given was made with "
                                 f"boundary={us.boundary!r} (its rule is the reverse's): leave boundary out, or "
                                 f"unsubdivide with boundary={boundary!r}")
        if vertex_points is not None:
            raise ParameterError("vertex_points choose the labelling of a new unsubdivision; the one given "
                                 "already has its labelling: leave vertex_points out")
    C = reverse_positions(us, method, lam=lam)
    return us.coarse.with_vertices(C), fine_details(us, C, details)


def fine_details(unsub: Unsubdivision, C: np.ndarray, details: str = "local", *, base_out=None) -> Details:
    """The details ``D = F − P̃ C`` of the fine positions ``F`` over coarse positions ``C``.

    Parameters
    ----------
    unsub : Unsubdivision
        Its fine mesh carries ``F``.
    C : (n_coarse, 3) float
        Coarse positions (any, not only the reversed ones: the details absorb the difference).
    details : {"local", "global"}
        Local frames of ``P̃ C`` (:func:`~mr.geometry.detail_frames`) or global vectors.
    base_out : (n_fine, 3) float64 array, optional
        Where to write ``P̃ C`` (a work buffer the caller keeps, so that a reconstruction
        later writes into memory already mapped: :class:`mr.Multires`).

    Returns
    -------
    Details
        In the fine mesh's vertex order.

    Examples
    --------
    >>> import mr
    >>> fine = mr.catmull_clark(mr.shapes.torus(4, 6))
    >>> us = mr.unsubdivide(fine)
    >>> d = fine_details(us, reverse_positions(us))
    >>> d.frame, d.norm() < 1e-12
    ('local', True)
    """
    check_choice(details, "details", DETAIL_FRAMES)
    base = unsub.apply(C, out=base_out)
    D = unsub.fine.vertices - base
    if details == "local":
        D = local_coordinates(unsub.fine, D, base, out=D)
    D.setflags(write=False)  # (Details keeps a read-only array as it is: no copy)
    return Details(D, details)


def reverse_positions(unsub: Unsubdivision, method: str = "exact", *, lam: float = 0.3, vertices=None) -> np.ndarray:
    """Coarse positions of fine positions by ``method`` (the array path of the reverse).

    Parameters
    ----------
    unsub : Unsubdivision
    method : {"exact", "least-squares", "smooth"}
        As in :func:`reverse_catmull_clark`.
    lam : float >= 0
        Smoothness weight of ``"smooth"``.
    vertices : (n_fine,) or (n_fine, d) array_like of float, optional
        Fine positions in the fine mesh's order (default: the fine mesh's own).

    Returns
    -------
    (n_coarse,) or (n_coarse, d) float64

    Examples
    --------
    >>> import mr
    >>> base = mr.shapes.grid(3, 2)
    >>> us = mr.unsubdivide(mr.catmull_clark(base))
    >>> bool(np.allclose(reverse_positions(us), base.vertices))
    True
    """
    check_unsubdivision(unsub, what="reverse_positions' unsub")
    check_choice(method, "method", REVERSE_METHODS)
    lam = check_real(lam, "lam", low=0.0)
    if vertices is None:
        F = unsub.fine.vertices
    else:
        F, squeeze = as_points(vertices, unsub.n_fine, "vertices", row="fine vertex", error=ParameterError)
        if squeeze:
            return reverse_positions(unsub, method, lam=lam, vertices=F)[:, 0]
    if method == "exact" and vertices is None and unsub.memo("exact_positions") is not None:
        return unsub.memo("exact_positions").copy()
    # (fine positions near float64's limit overflow in the rules' sums: refused, not inf)
    return finite_result("the reverse Catmull–Clark", lambda: _solve(unsub, method, lam, F), F)


def _solve(unsub, method, lam, F):
    """:func:`reverse_positions` of checked fine positions ``F``."""
    if method == "exact":
        if unsub.memo("exact_reverse_matrix") is None and not unsub.coarse.has_creases:
            # quad-local evaluation of the same rules; None only for closed all-valence-3
            # components, which need the matrix's minimum-norm rows
            C = unsub.rules.exact(F)
            if C is not None:
                return C
        return exact_reverse_matrix(unsub) @ F
    P, lu = unsub.memo(("solve", method, lam), lambda: _factor(unsub, method, lam))
    return lu.solve(P.T @ F[unsub.cc_to_fine])


def _factor(unsub, method, lam):
    """P̃ (CC order) and the LU factors of the normal equations of ``method``."""
    P = unsub.subdivision.matrix()  # CC order
    N = (P.T @ P).tocsc()
    if method == "smooth":
        L = umbrella_operator(unsub.coarse)
        N = (N + lam * (L.T @ L)).tocsc()
    else:
        # P̃ is singular on closed bipartite all-valence-3 components: add s sᵀ there,
        # which selects the minimum-norm solution (s ⟂ C), as the exact reverse does.
        for verts, vec in null_vectors(unsub.coarse):  # batches of equal-size components
            outer = vec[:, :, None] * vec[:, None, :]
            rr = np.broadcast_to(verts[:, :, None], outer.shape).reshape(-1)
            cc_ = np.broadcast_to(verts[:, None, :], outer.shape).reshape(-1)
            N = N + sp.coo_array((outer.reshape(-1), (rr, cc_)), shape=N.shape)
        N = sp.csc_array(N)
    return P, spla.splu(N)
