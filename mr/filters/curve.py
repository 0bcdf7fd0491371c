"""Curve filter banks: the Sadeghi–Samavati construction (paper Fig. 1, §3–4, §5.2).

A *filter bank* is four sparse matrices: decomposition ``A`` (coarse, ``m × N``) and ``B``
(details, ``(N-m) × N``), reconstruction ``P`` (``N × m``) and ``Q`` (``N × (N-m)``), for ``N`` fine
points and ``m`` coarse points. It is *biorthogonal* when

    [A; B] [P  Q] = I        and        P A + Q B = I,

so ``C = A F``, ``D = B F`` and ``F = P C + Q D`` is lossless.

Figure 1 of the paper (Sadeghi & Samavati's MR framework [16, 17]) starts from *trial* filters
``Ã, B̃, P̃, Q̃`` (here: reverse Chaikin / reverse cubic B-spline, Bartels–Samavati style) and
replaces them by

    A = S Ã,   P = P̃ S⁻¹,   B = T B̃,   Q = Q̃ T⁻¹,

with ``S`` a fairing of the coarse points and ``T`` one of the details. Biorthogonality survives
for *any* invertible ``S`` and ``T``; bandedness survives only when ``S, S⁻¹, T, T⁻¹`` are all
banded. With the curve Laplacian smoothing of §3.1 ``S⁻¹`` (and hence ``P``) is dense — the
limitation §5.2 points out; with the paper's ``S = S1·S2`` (Eqs. 14–16) every filter is banded,
with bandwidth independent of ``n``.

Conventions
-----------
* Points are rows: ``F`` is ``(N, d)`` (or ``(N,)``); matrices are ``scipy.sparse.csr_array``.
* ``omega`` everywhere in this module is the paper's *curve* ω of Eq. 14, in ``[0, 1/2)``
  (see :mod:`mr.curves`; docs/design.md §3, §6).
* Periodic filters: ``m`` coarse points, ``N = 2m`` fine points, ``N - m = m`` details; index
  arithmetic is mod ``N`` (fine) and mod ``m`` (coarse / details).
* Open filters: the two fine end points equal the two coarse end points (interpolating ends).
  Chaikin: ``N = 2m``, ``m`` details. Cubic B-spline: ``N = 2m - 1``, ``m - 1`` details. The end
  rules are derived below (docstrings of :func:`chaikin` / :func:`cubic_bspline`) so that every
  identity holds *exactly*, not in least squares.

The periodic coefficients of docs/design.md §6 ("Multiresolution filters") were checked symbolically (in
the docstrings) and numerically (``tests/test_filters.py``): with its index conventions all four
identities hold exactly for both families; no index needed fixing.

Surfaces: :mod:`mr.filters.surface` (the same construction with local mesh operators).

Bandwidth of a rectangular filter (:meth:`Filters.bandwidth`) is measured around its "expected
diagonal": for a tall ``N × m`` matrix (``P``, ``Q``) entry ``(i, j)`` is at distance
``|i - 2j|``, for a wide ``m × N`` one (``A``, ``B``) ``|2i - j|``; for periodic banks the distance
is cyclic (``min(d mod N, N - d mod N)``). It is the width of the band a stencil occupies, so a
number that does not grow with ``n`` means a banded filter.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from mr import curves
from mr._core.sparse import csr_from_triplets
from mr._core.validation import (as_matrix, as_points, as_vector, check_choice, check_flag, check_int,
                                 check_output_size, check_real, finite_result)
from mr.errors import MeshError, ParameterError

__all__ = [
    "Filters",
    "chaikin",
    "cubic_bspline",
    "trial_filters",
    "smooth_filters",
    "laplacian_filters",
    "detail_energy",
    "optimal_detail_omega",
    "filters_factory",
    "decompose_levels",
    "reconstruct_levels",
    "rect_bandwidth",
    "scan_section",
]


# --------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------


_csr = csr_from_triplets  # (explicit zeros and exact cancellations dropped, indices sorted)


def _stencil_rows(row_idx, centre, offsets, weights, n_cols, cyclic):
    """Triplets of rows ``row_idx`` with ``weights[k]`` at column ``centre + offsets[k]``.

    ``centre`` is an int array like ``row_idx``; columns wrap mod ``n_cols`` when ``cyclic``."""
    row_idx = np.asarray(row_idx, dtype=np.int64)
    centre = np.asarray(centre, dtype=np.int64)
    r = np.repeat(row_idx[None, :], len(offsets), axis=0)
    c = centre[None, :] + np.asarray(offsets, dtype=np.int64)[:, None]
    if cyclic:
        c = c % n_cols
    v = np.repeat(np.asarray(weights, dtype=np.float64)[:, None], row_idx.size, axis=1)
    return r.ravel(), c.ravel(), v.ravel()


def _as_points(X, n_rows, name):
    """(k, d) float64 copy of X (never the caller's buffer) and whether it was 1-D."""
    return as_points(X, n_rows, name, row="point", copy=True, error=MeshError)


def _check_bank(bank, name):
    """``bank`` if it is a :class:`Filters` bank, else ParameterError naming ``name``."""
    if not isinstance(bank, Filters):
        raise ParameterError(f"{name} must be a Filters bank (e.g. chaikin(n), smooth_filters(...)), "
                             f"got {type(bank).__name__}")
    return bank


def _check_lam(lam, name="lam"):
    """λ of a damped Laplacian step ``I − λK`` (Eq. 5–6), in [0, 1/2) (invertible for every n)."""
    return check_real(lam, name, low=0.0, high=0.5, high_open=True, why="I - lam K is invertible")


def rect_bandwidth(M, cyclic=True, factor=None, tol=0.0):
    """Band width of a (possibly rectangular) matrix around its expected diagonal.

    Parameters
    ----------
    M : (R, C) sparse array or ndarray
    cyclic : bool
        Measure distances cyclically (periodic filters).
    factor : int, optional
        Expected-diagonal slope; default ``round(max(R, C) / min(R, C))`` (2 for every curve
        filter, 1 for square matrices).
    tol : float
        Entries with ``|M_ij| <= tol`` count as zero.

    Returns
    -------
    int
        ``max |i - k j|`` over non-zeros for tall ``M`` (``R >= C``), ``max |k i - j|`` for wide ``M``
        (cyclic: ``min(d mod L, L - d mod L)`` with ``L = max(R, C)``); 0 for a zero matrix.

    Raises
    ------
    ParameterError
        If ``M`` is not a 2-D matrix of finite real numbers, ``cyclic`` not a bool, ``factor``
        not an integer >= 1 or ``tol`` not a number >= 0.

    Examples
    --------
    >>> bank = chaikin(4)
    >>> rect_bandwidth(bank.P), rect_bandwidth(bank.P, cyclic=False)  # the wrap-around entry
    (2, 7)
    >>> rect_bandwidth(np.eye(4))
    0
    """
    cyclic = check_flag(cyclic, "cyclic")
    tol = check_real(tol, "tol", low=0.0)
    if factor is not None:
        factor = check_int(factor, "factor", 1)
    C = as_matrix(M, "M")
    R, Cn = C.shape
    keep = np.abs(C.data) > tol
    if not keep.any():
        return 0
    i = C.row[keep].astype(np.int64)
    j = C.col[keep].astype(np.int64)
    if factor is None:
        factor = max(1, int(round(max(R, Cn) / max(1, min(R, Cn)))))
    if R >= Cn:
        d, L = i - factor * j, R
    else:
        d, L = factor * i - j, Cn
    if cyclic:
        d = np.mod(d, L)
        d = np.minimum(d, L - d)
    else:
        d = np.abs(d)
    return int(d.max())


# --------------------------------------------------------------------------------------------
# the container
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Filters:
    """A biorthogonal filter bank ``A, B, P, Q`` (csr_array) for one level of a curve.

    Parameters
    ----------
    A : (m, N) csr_array
        Decomposition to coarse points, ``C = A F``.
    B : (N - m, N) csr_array
        Decomposition to details, ``D = B F``.
    P : (N, m) csr_array
        Reconstruction from coarse points (the subdivision).
    Q : (N, N - m) csr_array
        Reconstruction from details.
    closed : bool
        Periodic (cyclic bandwidth) or open.
    name : str
        Human-readable description ("chaikin", "cubic_bspline+S(0.25)", ...).

    Raises
    ------
    ParameterError
        If ``A``, ``B``, ``P`` or ``Q`` is not a 2-D scipy.sparse matrix, or their shapes do not
        fit together.

    Examples
    --------
    >>> bank = chaikin(4)
    >>> bank.A.shape, bank.B.shape, bank.P.shape, bank.Q.shape, bank.name
    ((4, 8), (4, 8), (8, 4), (8, 4), 'chaikin')
    """

    A: sp.csr_array
    B: sp.csr_array
    P: sp.csr_array
    Q: sp.csr_array
    closed: bool = True
    name: str = ""
    meta: dict = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self):
        for k in ("A", "B", "P", "Q"):
            M = getattr(self, k)
            if not sp.issparse(M) or len(M.shape) != 2:
                raise ParameterError(f"Filters.{k} must be a 2-D scipy.sparse matrix (a csr_array), got "
                                     f"{type(M).__name__}")
        m, N = self.A.shape
        if self.B.shape != (N - m, N) or self.P.shape != (N, m) or self.Q.shape != (N, N - m):
            raise ParameterError(
                f"inconsistent filter shapes A {self.A.shape}, B {self.B.shape}, P {self.P.shape}, "
                f"Q {self.Q.shape}: need A (m,N), B (N-m,N), P (N,m), Q (N,N-m)"
            )

    @property
    def n_fine(self) -> int:
        """``N``, the number of fine points."""
        return self.A.shape[1]

    @property
    def n_coarse(self) -> int:
        """``m``, the number of coarse points."""
        return self.A.shape[0]

    @property
    def n_details(self) -> int:
        """``N - m``, the number of detail vectors."""
        return self.B.shape[0]

    def decompose(self, F):
        """One level of decomposition.

        Parameters
        ----------
        F : (N, d) or (N,) array_like
            Fine points.

        Returns
        -------
        C : (m, d) ndarray
            Coarse points ``A F``.
        D : (N - m, d) ndarray
            Details ``B F``.

        Examples
        --------
        >>> C, D = chaikin(4).decompose(np.arange(8.0))
        >>> C.tolist(), D.tolist()
        ([3.5, 1.5, 3.5, 5.5], [-4.0, 0.0, 0.0, 0.0])
        """
        X, squeeze = _as_points(F, self.n_fine, "F")
        C, D = finite_result("decompose", lambda: (self.A @ X, self.B @ X), X)
        return (C[:, 0], D[:, 0]) if squeeze else (C, D)

    def reconstruct(self, C, D):
        """``F = P C + Q D`` : (N, d) ndarray (exact inverse of :meth:`decompose`).

        Examples
        --------
        >>> bank = chaikin(4)
        >>> C, D = bank.decompose(np.arange(8.0))
        >>> bank.reconstruct(C, D).tolist()
        [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]
        """
        Xc, squeeze = _as_points(C, self.n_coarse, "C")
        Xd, _ = _as_points(D, self.n_details, "D")
        if Xc.shape[1] != Xd.shape[1]:
            raise MeshError(f"C has {Xc.shape[1]} coordinates but D has {Xd.shape[1]}")
        F = finite_result("reconstruct", lambda: self.P @ Xc + self.Q @ Xd, (Xc, Xd))
        return F[:, 0] if squeeze else F

    def biorthogonality_error(self, method="auto", probes=4, seed=0):
        """Largest deviation from ``[A; B][P Q] = I`` and ``P A + Q B = I``.

        Parameters
        ----------
        method : {"auto", "sparse", "probe"}
            ``"sparse"`` forms the sparse products and returns the max abs entry of
            ``[A;B][P Q] - I`` and of ``PA + QB - I`` (exact; cheap for banded filters).
            ``"probe"`` applies both sides to ``probes`` random vectors and returns the max abs
            deviation relative to the max abs input (``O(nnz)`` and memory-light, the way to
            check dense filters — e.g. :func:`laplacian_filters` — at large n).
            ``"auto"``: sparse when the filters hold fewer than 5·10⁶ non-zeros.
        probes : int
            Number of random vectors of ``"probe"``, ``>= 1``.
        seed : int
            Seed of those vectors, ``>= 0``.

        Returns
        -------
        dict
            ``{"dual": float, "complete": float}``: ``dual`` for ``[A;B][P Q] - I`` (the four
            blocks ``AP - I, AQ, BP, BQ - I``), ``complete`` for ``PA + QB - I``.

        Raises
        ------
        ParameterError
            If ``method`` is not one of the above, ``probes`` not an integer >= 1 or ``seed``
            not an integer >= 0.

        Examples
        --------
        >>> chaikin(4).biorthogonality_error()
        {'dual': 0.0, 'complete': 0.0}
        >>> err = smooth_filters(chaikin(8)).biorthogonality_error(method="probe")
        >>> bool(max(err.values()) < 1e-12)
        True
        """
        if method not in ("auto", "sparse", "probe"):
            raise ParameterError(f'method must be "auto", "sparse" or "probe", got {method!r}')
        probes = check_int(probes, "probes", 1)
        seed = check_int(seed, "seed", 0)
        # the probe vectors: (N, probes) float64 twice at once, asked before they are drawn
        check_output_size(2.0 * self.A.shape[1] * probes, f"biorthogonality_error(probes={probes})", 8)
        nnz = self.A.nnz + self.B.nnz + self.P.nnz + self.Q.nnz
        if method == "auto":
            method = "sparse" if nnz < 5_000_000 else "probe"
        m, N = self.A.shape
        if method == "sparse":
            def dev(M, eye):
                M = sp.csr_array(M)
                if eye:
                    M = M - sp.eye_array(M.shape[0], format="csr")
                return float(np.abs(M.data).max()) if M.nnz else 0.0
            dual = max(dev(self.A @ self.P, True), dev(self.A @ self.Q, False),
                       dev(self.B @ self.P, False), dev(self.B @ self.Q, True))
            complete = dev(self.P @ self.A + self.Q @ self.B, True)
            return {"dual": dual, "complete": complete}
        rng = np.random.default_rng(seed)
        Xc = rng.standard_normal((m, probes))
        Xd = rng.standard_normal((N - m, probes))
        Xf = rng.standard_normal((N, probes))
        Fc, Fd = self.P @ Xc, self.Q @ Xd
        dual = max(
            np.abs(self.A @ Fc - Xc).max() / np.abs(Xc).max(),
            np.abs(self.B @ Fd - Xd).max() / np.abs(Xd).max(),
            np.abs(self.A @ Fd).max() / np.abs(Xd).max(),
            np.abs(self.B @ Fc).max() / np.abs(Xc).max(),
        )
        complete = np.abs(self.P @ (self.A @ Xf) + self.Q @ (self.B @ Xf) - Xf).max()
        return {"dual": float(dual), "complete": float(complete / np.abs(Xf).max())}

    def bandwidth(self, tol=0.0):
        """Band width of each filter around its expected diagonal (see :func:`rect_bandwidth`).

        Returns
        -------
        dict
            ``{"A": int, "B": int, "P": int, "Q": int}``; cyclic for closed banks.

        Examples
        --------
        >>> chaikin(8).bandwidth()
        {'A': 2, 'B': 2, 'P': 2, 'Q': 2}
        >>> smooth_filters(chaikin(8)).bandwidth()  # fairing widens A and P, independently of n
        {'A': 6, 'B': 2, 'P': 6, 'Q': 2}
        """
        return {k: rect_bandwidth(getattr(self, k), cyclic=self.closed, factor=2, tol=tol)
                for k in ("A", "B", "P", "Q")}

    def support(self):
        """Non-zeros per row and per column of each filter (the locality of a general sparse bank).

        Returns
        -------
        dict
            ``{"A": {"row_max", "row_mean", "col_max", "col_mean"}, "B": ..., ...}``.

        Examples
        --------
        >>> chaikin(8).support()["A"]
        {'row_max': 4, 'row_mean': 4.0, 'col_max': 2, 'col_mean': 2.0}
        """
        out = {}
        for k in ("A", "B", "P", "Q"):
            M = sp.csr_array(getattr(self, k))
            rows = np.diff(M.indptr)
            cols = np.bincount(M.indices, minlength=M.shape[1])
            out[k] = {"row_max": int(rows.max(initial=0)), "row_mean": float(rows.mean()),
                      "col_max": int(cols.max(initial=0)), "col_mean": float(cols.mean())}
        return out

    def density(self):
        """Fraction of non-zero entries of each filter: ``{"A": float, ...}``.

        Examples
        --------
        >>> chaikin(4).density()
        {'A': 0.5, 'B': 0.5, 'P': 0.5, 'Q': 0.5}
        """
        return {k: getattr(self, k).nnz / float(np.prod(getattr(self, k).shape))
                for k in ("A", "B", "P", "Q")}


# --------------------------------------------------------------------------------------------
# trial filters (Bartels–Samavati reverse subdivision)
# --------------------------------------------------------------------------------------------


def chaikin(n, closed=True):
    """Trial filters of Chaikin subdivision and its reverse (Bartels–Samavati).

    Parameters
    ----------
    n : int
        Number of coarse points ``m``: ``n >= 2`` periodic, ``n >= 3`` open.
    closed : bool
        Periodic (``N = 2n``, ``n`` details) or open with interpolated ends (``N = 2n``,
        ``n`` details).

    Returns
    -------
    Filters
        ``A`` (n, N), ``B`` (n, N), ``P`` (N, n), ``Q`` (N, n), biorthogonal.

    Examples
    --------
    >>> bank = chaikin(8)
    >>> bank.biorthogonality_error()["dual"] == 0.0
    True

    Notes
    -----
    Periodic (docs/design.md §6, indices mod N = 2n / mod n):

    * ``P``: ``f_2i = ¾ c_i + ¼ c_{i+1}``, ``f_2i+1 = ¼ c_i + ¾ c_{i+1}``
    * ``A`` row i: ``[-¼, ¾, ¾, -¼]`` on ``f_{2i-2..2i+1}``
    * ``B`` row i: ``[¼, -¾, ¾, -¼]`` on ``f_{2i-2..2i+1}``
    * ``Q`` col j: ``[-¼, -¾, ¾, ¼]`` on rows ``2j-2..2j+1``

    Check of ``AP = I``: the four fine points hold ``c_{i-1}`` with ``(¾, ¼, 0, 0)``, ``c_i`` with
    ``(¼, ¾, ¾, ¼)`` and ``c_{i+1}`` with ``(0, 0, ¼, ¾)``, giving ``-3/16+3/16 = 0``,
    ``(-1+9+9-1)/16 = 1``, ``0``. ``BP = 0``, ``AQ = 0``, ``BQ = I`` follow the same way (all
    overlaps of neighbouring stencils cancel as ``±3/16``); ``PA + QB = I`` then holds because
    ``[A;B]`` and ``[P Q]`` are square.

    Open (derived here): ``f_0 = c_0``, ``f_{2i+1} = ¾c_i + ¼c_{i+1}``,
    ``f_{2i+2} = ¼c_i + ¾c_{i+1}`` (``i = 0..n-2``), ``f_{2n-1} = c_{n-1}``: the periodic rules
    shifted by one fine index. Interior rows/columns are the periodic ones shifted the same way
    (``A`` row i on ``f_{2i-1..2i+2}``, ``B`` row j / ``Q`` column j on ``f_{2j-1..2j+2}``,
    ``j = 1..n-2``). End rules (start; the end is the mirror image ``k → N-1-k``):

    * ``A`` row 0: ``c_0 = f_0``.
    * ``Q`` column 0: ``[¾, ¼]`` on ``f_1, f_2`` — the null vector of ``A`` supported there
      (``A`` row 1 gives ``-¼·¾ + ¾·¼ = 0``).
    * ``B`` row 0: ``[-1, 3/2, -½]`` on ``f_0..f_2``: ``BP = 0`` (``c_0: -1 + 9/8 - 1/8``,
      ``c_1: 3/8 - 3/8``), ``B Q_0 = 9/8 - 1/8 = 1``, ``B Q_1 = -3/8 + 3/8 = 0``.
    """
    closed = check_flag(closed, "closed")
    n = check_int(n, f"n (coarse points of a{' closed' if closed else 'n open'} Chaikin bank)",
                  2 if closed else 3)
    if closed:
        N = 2 * n
        i = np.arange(n)
        P = _csr(*zip(_stencil_rows(2 * i, i, (0, 1), (0.75, 0.25), n, True),
                      _stencil_rows(2 * i + 1, i, (0, 1), (0.25, 0.75), n, True)), (N, n))
        A = _csr(*zip(_stencil_rows(i, 2 * i, (-2, -1, 0, 1), (-0.25, 0.75, 0.75, -0.25), N,
                                    True)), (n, N))
        B = _csr(*zip(_stencil_rows(i, 2 * i, (-2, -1, 0, 1), (0.25, -0.75, 0.75, -0.25), N,
                                    True)), (n, N))
        Qt = _csr(*zip(_stencil_rows(i, 2 * i, (-2, -1, 0, 1), (-0.25, -0.75, 0.75, 0.25), N,
                                     True)), (n, N))
        return Filters(A, B, P, sp.csr_array(Qt.T), True, "chaikin")
    N = 2 * n
    i = np.arange(n - 1)
    mid = np.arange(1, n - 1)  # interior coarse rows of A / detail rows of B, columns of Q
    ends = ([0, N - 1], [0, n - 1], [1.0, 1.0])
    P = _csr(*zip(_stencil_rows(2 * i + 1, i, (0, 1), (0.75, 0.25), n, False),
                  _stencil_rows(2 * i + 2, i, (0, 1), (0.25, 0.75), n, False), ends), (N, n))
    A = _csr(*zip(_stencil_rows(mid, 2 * mid, (-1, 0, 1, 2), (-0.25, 0.75, 0.75, -0.25), N,
                                False), ([0, n - 1], [0, N - 1], [1.0, 1.0])), (n, N))
    # end rules: start and its mirror image (row r -> n-1-r, fine k -> N-1-k)
    b_start = ([0, 0, 0], [0, 1, 2], [-1.0, 1.5, -0.5])
    b_end = ([n - 1] * 3, [N - 1, N - 2, N - 3], [-1.0, 1.5, -0.5])
    B = _csr(*zip(_stencil_rows(mid, 2 * mid, (-1, 0, 1, 2), (0.25, -0.75, 0.75, -0.25), N,
                                False), b_start, b_end), (n, N))
    q_start = ([0, 0], [1, 2], [0.75, 0.25])
    q_end = ([n - 1] * 2, [N - 2, N - 3], [0.75, 0.25])
    Qt = _csr(*zip(_stencil_rows(mid, 2 * mid, (-1, 0, 1, 2), (-0.25, -0.75, 0.75, 0.25), N,
                                 False), q_start, q_end), (n, N))
    return Filters(A, B, P, sp.csr_array(Qt.T), False, "chaikin")


def cubic_bspline(n, closed=True):
    """Trial filters of cubic B-spline subdivision and its reverse (Bartels–Samavati).

    Parameters
    ----------
    n : int
        Number of coarse points ``m``: ``n >= 3``.
    closed : bool
        Periodic (``N = 2n``, ``n`` details) or open with interpolated ends
        (``N = 2n - 1``, ``n - 1`` details).

    Returns
    -------
    Filters
        Biorthogonal up to rounding; ``bank.bandwidth()`` does not grow with ``n``.

    Examples
    --------
    >>> import numpy as np
    >>> F = np.random.default_rng(1).standard_normal((16, 3))
    >>> C, D = cubic_bspline(8).decompose(F)
    >>> bool(np.allclose(cubic_bspline(8).reconstruct(C, D), F))
    True

    Notes
    -----
    The periodic rules of docs/design.md §6 (fine indices mod 2n, coarse and detail mod n):

    * ``P``: ``f_2i = ⅛c_{i-1} + ¾c_i + ⅛c_{i+1}``, ``f_2i+1 = ½(c_i + c_{i+1})``
    * ``A`` row i: ``[-½, 2, -½]`` on ``f_{2i-1..2i+1}``
    * ``B`` row i: ``[¼, -1, 3/2, -1, ¼]`` on ``f_{2i-1..2i+3}`` (detail i sits at ``f_{2i+1}``)
    * ``Q`` col j: ``[¼, 1, ¼]`` on rows ``2j..2j+2``

    ``AP = I``: ``c_{i±1}`` get ``-¼ + 2·⅛ = 0``, ``c_i`` gets ``-¼ + 3/2 - ¼ = 1``.
    ``BP = 0``: ``c_{i-1}``: ``¼·½ - ⅛ = 0``, ``c_i``: ``⅛ - ¾ + ¾ - ⅛ = 0`` (symmetric).
    ``AQ = 0``: ``2·¼ - ½ = 0``. ``BQ = I``: ``-¼ + 3/2 - ¼ = 1``, neighbours ``¼ - ¼ = 0``.

    Open (derived here): ``f_0 = c_0``, ``f_1 = ½(c_0+c_1)``, interior rules as periodic,
    ``f_{2n-2} = c_{n-1}`` (the "natural" end: the phantom point ``2c_0 - c_1``). Interior rows
    and columns are the periodic ones. End rules (start; the end is the mirror image):

    * ``A`` row 0: ``c_0 = f_0``; row 1 (``[-½, 2, -½]`` on ``f_1..f_3``) is unchanged because
      ``f_1`` follows the periodic edge rule.
    * ``Q`` column 0: ``[0, 1, ¼]`` on ``f_0..f_2`` (the periodic column without its entry on
      the interpolated end point: ``A`` row 0 then gives 0, row 1 gives ``-½ + 2·¼ = 0``).
    * ``B`` row 0: ``[-½, 5/4, -1, ¼]`` on ``f_0..f_3``, the unique row on that support with
      ``BP = 0`` and ``BQ = e_0``.
    """
    closed = check_flag(closed, "closed")
    n = check_int(n, "n (coarse points of a cubic B-spline bank)", 3)
    if closed:
        N = 2 * n
        i = np.arange(n)
        P = _csr(*zip(_stencil_rows(2 * i, i, (-1, 0, 1), (0.125, 0.75, 0.125), n, True),
                      _stencil_rows(2 * i + 1, i, (0, 1), (0.5, 0.5), n, True)), (N, n))
        A = _csr(*zip(_stencil_rows(i, 2 * i, (-1, 0, 1), (-0.5, 2.0, -0.5), N, True)), (n, N))
        B = _csr(*zip(_stencil_rows(i, 2 * i, (-1, 0, 1, 2, 3), (0.25, -1.0, 1.5, -1.0, 0.25),
                                    N, True)), (n, N))
        Qt = _csr(*zip(_stencil_rows(i, 2 * i, (0, 1, 2), (0.25, 1.0, 0.25), N, True)), (n, N))
        return Filters(A, B, P, sp.csr_array(Qt.T), True, "cubic_bspline")
    N = 2 * n - 1
    nd = n - 1
    mid = np.arange(1, n - 1)  # interior coarse points
    edges = np.arange(n - 1)  # every edge point f_{2i+1} is interior-rule
    P = _csr(*zip(_stencil_rows(2 * mid, mid, (-1, 0, 1), (0.125, 0.75, 0.125), n, False),
                  _stencil_rows(2 * edges + 1, edges, (0, 1), (0.5, 0.5), n, False),
                  ([0, N - 1], [0, n - 1], [1.0, 1.0])), (N, n))
    A = _csr(*zip(_stencil_rows(mid, 2 * mid, (-1, 0, 1), (-0.5, 2.0, -0.5), N, False),
                  ([0, n - 1], [0, N - 1], [1.0, 1.0])), (n, N))
    dmid = np.arange(1, nd - 1)  # details whose periodic B row fits inside the curve
    b_start = ([0] * 4, [0, 1, 2, 3], [-0.5, 1.25, -1.0, 0.25])
    b_end = ([nd - 1] * 4, [N - 1, N - 2, N - 3, N - 4], [-0.5, 1.25, -1.0, 0.25])
    B = _csr(*zip(_stencil_rows(dmid, 2 * dmid, (-1, 0, 1, 2, 3), (0.25, -1.0, 1.5, -1.0, 0.25),
                                N, False), b_start, b_end), (nd, N))
    q_start = ([0, 0], [1, 2], [1.0, 0.25])
    q_end = ([nd - 1] * 2, [N - 2, N - 3], [1.0, 0.25])
    Qt = _csr(*zip(_stencil_rows(dmid, 2 * dmid, (0, 1, 2), (0.25, 1.0, 0.25), N, False),
                   q_start, q_end), (nd, N))
    return Filters(A, B, P, sp.csr_array(Qt.T), False, "cubic_bspline")


_TRIALS = {"chaikin": chaikin, "cubic_bspline": cubic_bspline, "cubic": cubic_bspline}


def trial_filters(kind, n, closed=True):
    """``chaikin(n, closed)`` or ``cubic_bspline(n, closed)`` by name (``kind``).

    Examples
    --------
    >>> trial_filters("cubic_bspline", 4).name
    'cubic_bspline'
    >>> trial_filters("chaikin", 4).P.shape
    (8, 4)
    """
    kind = check_choice(kind, "kind", tuple(_TRIALS))
    return _TRIALS[kind](n, closed)


# --------------------------------------------------------------------------------------------
# Figure 1: smoothing the trial filters
# --------------------------------------------------------------------------------------------


def _pair(M, name, size):
    """``(M, M⁻¹)`` from a ``(matrix, inverse)`` pair or an object with ``matrix()`` and
    ``inverse_matrix()`` (:class:`mr.curves.CurveFairing`, :class:`mr.fairing.LocalFairing`);
    checked for shape and for being mutual inverses (on random vectors)."""
    if hasattr(M, "matrix") and hasattr(M, "inverse_matrix"):
        pair = (M.matrix(), M.inverse_matrix())
    elif isinstance(M, (tuple, list)) and len(M) == 2:
        pair = M
    else:
        raise ParameterError(
            f"{name} must be a (matrix, inverse) pair or an object with matrix() and "
            f"inverse_matrix() (e.g. mr.curves.CurveFairing), got {type(M).__name__}"
        )
    X, Xi = (sp.csr_array(as_matrix(x, what)) for x, what in zip(pair, (name, f"{name}⁻¹")))
    for mat, what in ((X, name), (Xi, f"{name}⁻¹")):
        if mat.shape != (size, size):
            raise ParameterError(f"{what} has shape {mat.shape}; it must be ({size}, {size})")
    v = np.random.default_rng(1).standard_normal((size, 2))
    err = max(np.abs(X @ (Xi @ v) - v).max(), np.abs(Xi @ (X @ v) - v).max())
    if not err <= 1e-8 * max(1.0, np.abs(v).max()):
        raise ParameterError(f"{name} and its inverse are not inverse to each other "
                             f"(max |{name}·{name}⁻¹·v - v| = {err:.3g})")
    return X, Xi


def _compose(trial, S, S_inv, T, T_inv, name, meta):
    """A = S Ã, P = P̃ S⁻¹, B = T B̃, Q = Q̃ T⁻¹ (Figure 1)."""
    A = sp.csr_array(S @ trial.A)
    P = sp.csr_array(trial.P @ S_inv)
    B = sp.csr_array(T @ trial.B) if T is not None else trial.B.copy()
    Q = sp.csr_array(trial.Q @ T_inv) if T is not None else trial.Q.copy()
    for M in (A, B, P, Q):
        M.eliminate_zeros()
        M.sort_indices()
    return Filters(A, B, P, Q, trial.closed, name, meta)


def smooth_filters(trial, S=None, T=None, omega=0.25, order="12", detail_omega=None,
                   detail_order="12"):
    """Sadeghi–Samavati smooth filters (Figure 1, §5.2) with the paper's banded fairing.

    ``A = S Ã``, ``P = P̃ S⁻¹``, ``B = T B̃``, ``Q = Q̃ T⁻¹``. Biorthogonality of the trial bank
    carries over for any invertible ``S``, ``T``:
    ``[SÃ; TB̃][P̃S⁻¹ Q̃T⁻¹] = diag(S, T) [Ã; B̃][P̃ Q̃] diag(S⁻¹, T⁻¹) = I`` and
    ``P̃S⁻¹SÃ + Q̃T⁻¹TB̃ = P̃Ã + Q̃B̃ = I``. With ``S = S1·S2`` (Eqs. 14–16, bandwidth 2 — 3 for a
    closed odd number of coarse points — and a banded inverse) every filter keeps a bandwidth
    independent of ``n``: closed Chaikin A/B/P/Q 6/2/6/2 for even n ≥ 6 and 7/2/7/2 for odd
    n ≥ 7; closed cubic B-spline 5/3/6/2 for even n ≥ 6 and 7/3/8/2 for odd n ≥ 9.

    Parameters
    ----------
    trial : Filters
        Trial bank, e.g. :func:`chaikin` / :func:`cubic_bspline`.
    S : (matrix, inverse) pair or object with ``matrix()``/``inverse_matrix()``, optional
        Coarse-side fairing, ``(m, m)``. Default: :func:`mr.curves.fairing_matrix` and
        :func:`mr.curves.fairing_inverse` with ``omega``, ``order`` and the trial's
        ``closed`` (open banks use the interpolating fairing, ends fixed, §4.3).
    T : same, optional
        Detail-side operator, ``(N - m, N - m)``. Default: identity, or the curve fairing with
        ``detail_omega`` / ``detail_order`` on the detail sequence when ``detail_omega`` is given.
    omega : float
        Curve ω (Eq. 14) of the default ``S``, in ``[0, 1/2)``.
    order : {"12", "21"}
        ``S = S1·S2`` or ``S2·S1``.
    detail_omega : float, optional
        Curve ω of a default ``T`` (see :func:`optimal_detail_omega` to choose it from data).
    detail_order : {"12", "21"}

    Returns
    -------
    Filters
        ``meta`` holds ``S``, ``S_inv``, ``T``, ``T_inv`` (``None`` for identity ``T``).

    Examples
    --------
    >>> bank = smooth_filters(chaikin(8), omega=0.25)
    >>> bank.name, sorted(bank.meta)
    ('chaikin+S12(ω=0.25)', ['S', 'S_inv', 'T', 'T_inv'])
    >>> bool(max(bank.biorthogonality_error().values()) < 1e-12)
    True
    """
    trial = _check_bank(trial, "trial")
    m, nd = trial.n_coarse, trial.n_details
    if S is None:
        S_pair = (curves.fairing_matrix(m, omega, trial.closed, order),
                  curves.fairing_inverse(m, omega, trial.closed, order))
        sname = f"S{order}(ω={float(omega):g})"
    else:
        S_pair = _pair(S, "S", m)
        sname = "S"
    if T is None and detail_omega is not None:
        if nd < 3:  # (the curve functions would name n but not the detail sequence)
            raise ParameterError(f"detail_omega: the detail sequence of {trial.name} has {nd} points, too few for a "
                                 f"curve fairing T (at least 3); leave detail_omega unset")
        T_pair = (curves.fairing_matrix(nd, detail_omega, trial.closed, detail_order),
                  curves.fairing_inverse(nd, detail_omega, trial.closed, detail_order))
        tname = f"+T{detail_order}(ω={float(detail_omega):g})"
    elif T is None:
        T_pair, tname = (None, None), ""
    else:
        T_pair, tname = _pair(T, "T", nd), "+T"
    meta = {"S": S_pair[0], "S_inv": S_pair[1], "T": T_pair[0], "T_inv": T_pair[1]}
    return _compose(trial, *S_pair, *T_pair, f"{trial.name}+{sname}{tname}", meta)


_DENSE_LIMIT = 8192


def laplacian_filters(trial, lam=0.25, variant="damped", detail_lam=None):
    """The Figure-1 construction with curve *Laplacian* smoothing: what goes wrong (§1, §5.2).

    ``S_l`` of Eq. 6 is singular for closed curves with ``4 | n`` (eigenvalues ``cos 2πk/n``),
    so it has to be made invertible first. Two choices:

    * ``variant="damped"`` (default): ``S = I - λK = (1-λ) I + λ S_l`` (one explicit Laplacian
      step, K of Eq. 5). The eigenvalues of ``K`` lie in ``[0, 2]``, so ``S`` is invertible for
      every n when ``0 <= λ < 1/2``; it is banded (``[λ/2, 1-λ, λ/2]``) but its inverse is the
      dense Green's function of a tridiagonal matrix. For an open bank the end rows of ``K`` are
      zero (ends fixed).
    * ``variant="anchored"``: ``S_l`` with its first row replaced by ``e_0`` (the anchor point
      of §2 / [18], §3.1). Whether it is invertible depends on the parity of ``n`` (the number
      of coarse points), in opposite ways for closed and open banks; a singular case raises
      ``ParameterError`` saying which parity works:

      - closed: singular for **every even n**. ``S_l`` only couples points of opposite parity,
        so the matrix is ``[[D, M1], [M2, 0]]`` in (even, odd) blocks and the odd block ``M1``
        has the anchor's zero row; ``det = ±det M1 det M2 = 0`` whatever the anchor row says.
        For odd n it is invertible and its inverse does not decay at all (entries up to 2 at
        any distance; about 50% non-zero, the parity structure again).
      - open: singular for **every odd n** (its end rows are already ``e_0`` and
        ``e_{n-1}``, so the anchor changes nothing): rows 0, n − 1 and the (n − 1)/2 odd rows
        read only the (n + 1)/2 even points, (n + 3)/2 rows in an (n + 1)/2-dimensional
        space. Even n is invertible.

    ``S⁻¹`` is formed densely (``numpy.linalg.inv``) — that is the point: ``P = P̃ S⁻¹`` is dense
    and ``n`` is limited to 8192 coarse points. Biorthogonality still holds (to rounding).

    Note on "dense": for the damped variant the entries of ``S⁻¹`` decay geometrically with
    distance (ratio ``(1-λ - sqrt(1-2λ))/λ ≈ 0.17`` at λ = 1/4) — every entry is a non-zero
    float (``P`` of Chaikin at n = 256: 99.98% non-zero), but at a tolerance of 1e-12 the band
    is ~31 instead of 6; see :meth:`Filters.bandwidth` with ``tol``. The band at a tolerance
    grows like ``log(1/tol)``, and the *exact* inverse is full. In floating point the entries
    underflow to exact zero beyond a distance of ~420 coarse points (0.17^420 < 5e-324), so for
    ``n >= 1024`` the stored ``P`` has a band of 846 fine rows (41% non-zero at n = 2048) — a
    band set by the exponent range of doubles, not by the construction. The anchored variant
    is dense at any tolerance. (Coincidence worth knowing: at λ = 1/4, ``I - λK = [⅛, ¾, ⅛]`` is the
    cubic B-spline vertex mask, so the even rows of the cubic ``P = P̃ S⁻¹`` are unit vectors
    up to rounding.)

    Parameters
    ----------
    trial : Filters
    lam : float
        λ of the damped variant, ``[0, 1/2)``.
    variant : {"damped", "anchored"}
    detail_lam : float, optional
        If given, also smooth the details with the damped Laplacian (``T = I - λ_d K``), making
        ``Q`` dense as well.

    Returns
    -------
    Filters
        ``meta`` holds ``S``, ``S_inv`` (dense ndarray), ``T``, ``T_inv``.

    Examples
    --------
    >>> bank = laplacian_filters(chaikin(8))
    >>> bank.name, bool(max(bank.biorthogonality_error().values()) < 1e-12)
    ('chaikin+laplacian-damped', True)
    >>> bank.density()["P"] > 0.9  # S^-1 is dense, and so is P
    True
    """
    trial = _check_bank(trial, "trial")
    check_choice(variant, "variant", ("damped", "anchored"))
    m, nd = trial.n_coarse, trial.n_details
    if m > _DENSE_LIMIT:
        raise ParameterError(f"laplacian_filters forms S⁻¹ densely; n = {m} coarse points is "
                             f"above the limit {_DENSE_LIMIT}")

    def damped(n, lam_, name):
        lam_ = _check_lam(lam_, name)
        K = curves.laplacian_operator(n, trial.closed)
        return sp.csr_array(sp.eye_array(n, format="csr") - lam_ * K)

    if variant == "damped":
        S = damped(m, lam, "lam")
    else:
        S = curves.laplacian_smoothing_matrix(m, trial.closed).tolil()
        S[0, :] = 0.0
        S[0, 0] = 1.0
        S = sp.csr_array(S)
    Sd = S.toarray()
    with np.errstate(all="ignore"):
        try:
            S_inv = np.linalg.inv(Sd)
            bad = not np.isfinite(S_inv).all() or np.abs(Sd @ S_inv - np.eye(m)).max() > 1e-8
        except np.linalg.LinAlgError:
            bad = True
    if bad:
        kind = "closed" if trial.closed else "open"
        singular = "even" if trial.closed else "odd"  # the parity rule of the docstring
        if variant == "anchored" and m % 2 == (0 if trial.closed else 1):
            why = (f"the anchored S_l of {'a' if trial.closed else 'an'} {kind} curve is singular for "
                   f"every {singular} n; use a bank with an {'odd' if trial.closed else 'even'} "
                   f"number of coarse points or variant='damped'")
        else:  # (not expected: the damped S is invertible for 0 <= lam < 1/2)
            why = "use variant='damped' with 0 <= lam < 1/2"
        raise ParameterError(f"the {variant} Laplacian smoothing of this {kind} bank is singular for "
                             f"n = {m} coarse points: {why}")
    T = T_inv = None
    if detail_lam is not None:
        T = damped(nd, detail_lam, "detail_lam")
        T_inv = sp.csr_array(np.linalg.inv(T.toarray()))
    meta = {"S": S, "S_inv": S_inv, "T": T, "T_inv": T_inv}
    return _compose(trial, S, sp.csr_array(S_inv), T, T_inv,
                    f"{trial.name}+laplacian-{variant}", meta)


def detail_energy(filters, F, criterion="norm"):
    """Size of the details ``D = B F``.

    Parameters
    ----------
    filters : Filters
    F : (N, d) array_like
    criterion : {"norm", "energy"}
        ``"norm"``: ``‖D‖²`` (sum of squared detail vectors — what the least-squares
        framework of [16, 17] keeps small); ``"energy"``: :func:`mr.curves.energy` of the
        detail sequence (its roughness).

    Returns
    -------
    float

    Raises
    ------
    ParameterError
        If ``filters`` is not a :class:`Filters` bank or ``criterion`` not one of the above.

    Examples
    --------
    >>> t = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    >>> circle = np.c_[np.cos(t), np.sin(t)]
    >>> round(detail_energy(chaikin(8), circle), 6), round(detail_energy(chaikin(8), np.ones((16, 2))), 6)
    (0.001764, 0.0)
    """
    filters = _check_bank(filters, "filters")
    if criterion not in ("norm", "energy"):
        raise ParameterError(f'criterion must be "norm" or "energy", got {criterion!r}')
    _, D = filters.decompose(F)
    D = np.asarray(D, dtype=np.float64)
    if criterion == "norm":
        return float(np.sum(D * D))
    return curves.energy(D, filters.closed)


def optimal_detail_omega(trial, F, S=None, omega=0.25, order="12", detail_order="12",
                         criterion="norm", bounds=(0.0, 0.499)):
    """The ω of the detail-side fairing ``T`` that minimises the detail energy on data ``F``.

    Minimises ``detail_energy(smooth_filters(trial, S, omega=omega, detail_omega=w), F)`` over
    ``w`` with :func:`scipy.optimize.minimize_scalar` (bounded method) on ``bounds``, a
    sub-interval of ``[0, 1/2)``. (The default upper bound stays below 1/2, where ``T`` becomes
    singular and ``Q = Q̃ T⁻¹`` blows up.)

    Parameters
    ----------
    trial : Filters
    F : (N, d) array_like
        Fine data.
    S, omega, order :
        The coarse-side fairing, as in :func:`smooth_filters` (it does not affect ``B``).
    detail_order : {"12", "21"}
    criterion : {"norm", "energy"}
        See :func:`detail_energy`.
    bounds : (float, float)

    Returns
    -------
    omega_T : float
    value : float
        The minimal detail energy.
    identity_value : float
        The detail energy with ``T = I`` (``omega_T = 0``), for comparison.

    Raises
    ------
    ParameterError
        If ``trial`` is not a :class:`Filters` bank, ``bounds`` not ``0 <= lo < hi < 1/2`` or
        ``criterion`` / ``detail_order`` not one of the above.

    Examples
    --------
    >>> t = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    >>> circle = np.c_[np.cos(t), np.sin(t)]
    >>> w, value, identity_value = optimal_detail_omega(chaikin(8), circle)
    >>> bool(0.0 <= w < 0.5), bool(value <= identity_value)
    (True, True)
    """
    from scipy.optimize import minimize_scalar

    trial = _check_bank(trial, "trial")
    try:
        lo, hi = (float(b) for b in bounds)
    except (TypeError, ValueError):
        raise ParameterError(f"bounds must be two numbers (lo, hi), got {bounds!r}") from None
    if not 0.0 <= lo < hi < 0.5:
        raise ParameterError(f"bounds must satisfy 0 <= lo < hi < 1/2, got ({lo!r}, {hi!r})")
    if criterion not in ("norm", "energy"):
        raise ParameterError(f'criterion must be "norm" or "energy", got {criterion!r}')
    check_choice(detail_order, "detail_order", ("12", "21"))
    X, _ = _as_points(F, trial.n_fine, "F")
    nd = trial.n_details
    D0 = trial.B @ X  # B = T B̃: only T changes with w, so apply T to fixed trial details

    def cost(w):
        T = curves.fairing_matrix(nd, float(w), trial.closed, detail_order)
        D = T @ D0
        return float(np.sum(D * D)) if criterion == "norm" else curves.energy(D, trial.closed)

    res = minimize_scalar(cost, bounds=(lo, hi), method="bounded", options={"xatol": 1e-7})
    w, val = float(res.x), float(res.fun)
    for edge in (lo, hi):  # the bounded method never evaluates the end points themselves
        v = cost(edge)
        if v < val:
            w, val = edge, v
    return w, val, cost(0.0)


# --------------------------------------------------------------------------------------------
# several levels
# --------------------------------------------------------------------------------------------


def filters_factory(kind="chaikin", closed=True, smoothing="fairing", omega=0.25, order="12",
                    detail_omega=None, lam=0.25):
    """A callable ``n_fine -> Filters`` for :func:`decompose_levels` / :func:`reconstruct_levels`.

    Parameters
    ----------
    kind : {"chaikin", "cubic_bspline"}
    closed : bool
    smoothing : {"fairing", "laplacian", None}
        ``"fairing"``: :func:`smooth_filters` with ``omega``, ``order``, ``detail_omega``;
        ``"laplacian"``: :func:`laplacian_filters` with ``lam``; ``None``: the trial bank.
    omega, order, detail_omega, lam :
        As in :func:`smooth_filters` / :func:`laplacian_filters`.

    Returns
    -------
    callable
        ``factory(n_fine) -> Filters``; raises ``MeshError`` if ``n_fine`` does not fit the
        scheme (periodic and open Chaikin need even ``N``; open cubic B-spline odd ``N``) or
        is below the smallest bank, named in fine points: 6 (closed Chaikin without smoothing:
        4; open cubic B-spline: 5, or 7 with ``detail_omega``).

    Examples
    --------
    >>> factory = filters_factory("chaikin")
    >>> bank = factory(16)
    >>> bank.name, bank.A.shape
    ('chaikin+S12(ω=0.25)', (8, 16))
    """
    kind = check_choice(kind, "kind", tuple(_TRIALS))
    if smoothing not in ("fairing", "laplacian", None):
        raise ParameterError(f'smoothing must be "fairing", "laplacian" or None, got {smoothing!r}')
    closed = check_flag(closed, "closed")
    odd = (not closed) and _TRIALS[kind] is cubic_bspline
    # check the parameters now, not at the first call deep inside decompose_levels
    if smoothing == "fairing":
        curves._check_omega(omega)
        curves._check_order(order)
        if detail_omega is not None:
            curves._check_omega(detail_omega)
    elif smoothing == "laplacian":
        _check_lam(lam)
    # The smallest bank, in coarse points m, and why: the inner operators would otherwise
    # refuse their own sizes (m coarse points, m or m - 1 details), not the caller's n_fine.
    trial_name = f"{'closed' if closed else 'open'} {'Chaikin' if kind == 'chaikin' else 'cubic B-spline'} trial bank"
    min_m, why = (2 if kind == "chaikin" and closed else 3), f"the {trial_name}"
    if smoothing is not None and min_m < 3:
        min_m, why = 3, f"the {'fairing' if smoothing == 'fairing' else 'Laplacian'} S of the coarse points"
    if smoothing == "fairing" and detail_omega is not None and odd:
        min_m, why = 4, "the detail fairing T (3 details; an open cubic bank has m - 1)"
    min_fine = 2 * min_m - 1 if odd else 2 * min_m
    label = f"filters_factory({kind!r}, closed={closed}, smoothing={smoothing!r})"

    def factory(n_fine):
        n_fine = check_int(n_fine, "n_fine (the number of fine points)", 0)
        if odd != (n_fine % 2 == 1):
            raise MeshError(f"{kind} ({'closed' if closed else 'open'}) needs an "
                            f"{'odd' if odd else 'even'} number of fine points, got {n_fine}")
        if n_fine < min_fine:
            raise MeshError(f"{label} needs at least {min_fine} fine points ({min_m} coarse points, the "
                            f"fewest {why} takes), got {n_fine} fine points")
        m = (n_fine + 1) // 2
        trial = _TRIALS[kind](m, closed)
        if smoothing is None:
            return trial
        if smoothing == "laplacian":
            return laplacian_filters(trial, lam=lam)
        return smooth_filters(trial, omega=omega, order=order, detail_omega=detail_omega)

    factory.kind, factory.closed, factory.smoothing = kind, closed, smoothing
    return factory


def decompose_levels(F, filters_factory, levels):
    """Multi-level decomposition ``F → (C_0, [D_0, ..., D_{L-1}])`` (Figure 1, applied L times).

    Parameters
    ----------
    F : (N, d) or (N,) array_like
        Finest points.
    filters_factory : callable
        ``n_fine -> Filters`` (see :func:`filters_factory`).
    levels : int
        Number of decomposition steps ``L``, ``>= 1``.

    Returns
    -------
    C : (m_0, d) ndarray
        Coarsest points (level 0).
    details : list of L ndarrays
        Coarsest first (docs/design.md §3, level order): ``details[j]`` lies between level j
        and level j + 1, so ``details[0]`` is the coarsest level's ``D = B F`` and
        ``details[-1]`` the finest one's (``(N - m, d)``).

    Examples
    --------
    >>> import numpy as np
    >>> F = np.random.default_rng(0).standard_normal((32, 2))
    >>> C, details = decompose_levels(F, filters_factory("chaikin"), 2)
    >>> C.shape, [D.shape for D in details]
    ((8, 2), [(8, 2), (16, 2)])
    """
    levels = check_int(levels, "levels", 1)
    if not callable(filters_factory):
        raise ParameterError(f"filters_factory must be a callable n_fine -> Filters, got {type(filters_factory).__name__}")
    X, squeeze = _as_points(F, None, "F")
    details = []
    for lvl in range(levels):  # a loop over levels, not over points
        try:
            bank = filters_factory(X.shape[0])
        except MeshError as exc:
            raise type(exc)(f"level {lvl + 1} of {levels} ({X.shape[0]} fine points): {exc}") from None
        X, D = bank.decompose(X)
        details.append(D[:, 0] if squeeze else D)
    details.reverse()  # computed finest first; handed back coarsest first
    return (X[:, 0] if squeeze else X), details


def reconstruct_levels(C, details, filters_factory):
    """Inverse of :func:`decompose_levels` (exact to rounding): ``F = P C + Q D`` level by level.

    Parameters
    ----------
    C : (m_0, d) or (m_0,) array_like
        Coarsest points.
    details : list of arrays
        As returned by :func:`decompose_levels`, coarsest first (anything but a sequence of
        arrays raises ``ParameterError``). A level whose sizes do not match the factory's bank
        (e.g. details finest first) raises ``MeshError`` naming the level.
    filters_factory : callable
        The same factory; each level's fine size is ``len(C) + len(D)``.

    Returns
    -------
    F : (N, d) ndarray

    Examples
    --------
    >>> import numpy as np
    >>> F = np.random.default_rng(0).standard_normal((32, 2))
    >>> fac = filters_factory("cubic_bspline")
    >>> C, details = decompose_levels(F, fac, 3)
    >>> bool(np.abs(reconstruct_levels(C, details, fac) - F).max() < 1e-12)
    True
    """
    if not callable(filters_factory):
        raise ParameterError(f"filters_factory must be a callable n_fine -> Filters, got {type(filters_factory).__name__}")
    if isinstance(details, (str, bytes)) or not hasattr(details, "__len__"):
        raise ParameterError(f"details must be a list of detail arrays, coarsest first (as decompose_levels "
                             f"returns them), got {type(details).__name__}")
    X, squeeze = _as_points(C, None, "C")
    levels = len(details)
    for lvl, D in enumerate(details):
        where = f"level {lvl + 1} of {levels} (details[{lvl}])"
        Dx, _ = _as_points(D, None, f"details[{lvl}]")
        n_fine = X.shape[0] + Dx.shape[0]
        try:
            bank = filters_factory(n_fine)
        except MeshError as exc:
            raise type(exc)(f"{where}: {X.shape[0]} coarse points + {Dx.shape[0]} details = {n_fine} "
                            f"fine points: {exc}") from None
        if (bank.n_coarse, bank.n_details) != (X.shape[0], Dx.shape[0]):
            # the usual cause: details finest first, so the sizes pair up with the wrong level
            raise MeshError(
                f"{where}: {X.shape[0]} coarse points and {Dx.shape[0]} details make {n_fine} fine points, "
                f"but the bank for {n_fine} fine points has {bank.n_coarse} coarse points and "
                f"{bank.n_details} details; details must be coarsest first (details[0] next to C), "
                f"as decompose_levels returns them")
        X = bank.reconstruct(X, Dx)
    return X[:, 0] if squeeze else X


# --------------------------------------------------------------------------------------------
# real curves: a closed cross-section of a scan
# --------------------------------------------------------------------------------------------


def scan_section(mesh, n_points=512, normal="z", origin=None):
    """A closed curve cut from a surface scan, ordered and resampled uniformly by arc length.

    Parameters
    ----------
    mesh : Mesh
        A triangle/polygon mesh (e.g. ``mr.datasets.load_scan("bunny")``).
    n_points : int
        Number of output points (even, for the periodic filters).
    normal : str or (3,) array_like
        Plane normal, passed to ``pyvista.PolyData.slice``.
    origin : (3,) array_like, optional
        A point of the plane; default the centre of the bounding box.

    Returns
    -------
    (n_points, 3) ndarray
        The largest closed loop of the section, starting at its first vertex, uniformly
        resampled (linear interpolation along the polyline).

    Notes
    -----
    The section's segments form a graph; its largest connected component must be a cycle
    (every vertex of degree 2). ``scipy.sparse.csgraph.depth_first_order`` then walks it in
    order — vectorized, no Python loop over points.

    Examples
    --------
    >>> import mr
    >>> rounded_cube = mr.catmull_clark(mr.shapes.cube(), 2)
    >>> loop = scan_section(rounded_cube, 16)  # the plane z = 0 through the centre
    >>> loop.shape, bool(np.allclose(loop[:, 2], 0.0))
    ((16, 3), True)
    """
    from scipy.sparse import csgraph

    n_points = check_int(n_points, "n_points", 4)
    axes = ("x", "y", "z", "-x", "-y", "-z")
    if isinstance(normal, str):
        if normal.lower() not in axes:
            raise ParameterError(f"normal must be one of {axes} or a (3,) vector, got {normal!r}")
    else:
        nrm = as_vector(normal, "normal")
        if not np.any(nrm):
            raise ParameterError("normal must be a non-zero (3,) vector")
        normal = nrm
    if origin is not None:
        origin = as_vector(origin, "origin")
    if not hasattr(mesh, "to_pyvista"):
        import pyvista as pv

        if not isinstance(mesh, pv.DataSet):
            raise MeshError(f"scan_section needs an mr.Mesh (or a pyvista mesh), got {type(mesh).__name__}")
    pd = mesh.to_pyvista() if hasattr(mesh, "to_pyvista") else mesh
    sl = pd.slice(normal=normal, origin=origin) if origin is not None else pd.slice(normal=normal)
    sl = sl.clean()
    cells = sl.GetLines()
    if cells.GetNumberOfCells() == 0:
        raise MeshError("the plane does not cut the mesh (empty section)")
    # polylines as (offsets, connectivity) arrays: every consecutive pair inside a cell is a
    # segment (vtkCutter emits 2-point lines, but stripped polylines work the same way)
    import pyvista as pv

    offs = np.asarray(pv.convert_array(cells.GetOffsetsArray()), dtype=np.int64)
    conn = np.asarray(pv.convert_array(cells.GetConnectivityArray()), dtype=np.int64)
    first = np.arange(conn.size - 1)
    inside = np.ones(conn.size - 1, dtype=bool)
    inside[offs[1:-1] - 1] = False  # a pair straddling two cells is no segment
    seg = np.column_stack([conn[first[inside]], conn[first[inside] + 1]])
    seg = seg[seg[:, 0] != seg[:, 1]]
    npt = sl.n_points
    G = sp.coo_array((np.ones(2 * len(seg)), (np.r_[seg[:, 0], seg[:, 1]],
                                              np.r_[seg[:, 1], seg[:, 0]])), shape=(npt, npt))
    G = sp.csr_array(G)
    G.data[:] = 1.0
    ncomp, lab = csgraph.connected_components(G, directed=False)
    big = np.argmax(np.bincount(lab))
    verts = np.flatnonzero(lab == big)
    deg = np.diff(G.indptr)[verts]
    if not np.all(deg == 2):
        bad = verts[deg != 2][0]
        raise MeshError(f"the largest section component is not a simple closed loop "
                        f"(point {bad} has {deg[deg != 2][0]} neighbours)")
    order, _ = csgraph.depth_first_order(G, verts[0], directed=False)
    X = np.asarray(sl.points, dtype=np.float64)[order]
    seglen = np.linalg.norm(np.roll(X, -1, axis=0) - X, axis=1)
    s = np.r_[0.0, np.cumsum(seglen)]
    Xc = np.vstack([X, X[:1]])
    t = np.arange(n_points) * (s[-1] / n_points)
    return np.column_stack([np.interp(t, s, Xc[:, k]) for k in range(3)])
