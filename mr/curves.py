"""Curve fairing with banded inverses, and curve subdivision built from it.

This is the curve half of Sadeghi & Samavati, "Local Fairing with Local Inverse" (GI 2013):

* §3.1 / §3.2: the classical averaging matrices — curve Laplacian smoothing ``S_l`` (Eq. 6),
  its operator ``K`` (Eq. 5) and Stam's chasing game ``S_c`` (Eq. 7). Their inverses are not
  banded (or they are singular).
* §3.3 / §4.1: products of block-diagonal factors ``F1 F2`` (Strang, Raghavan), which *do* have
  banded inverses; the corner-cutting atoms of Eq. 8.
* §4.2: the paper's fairing ``S = S1·S2`` (Eqs. 14–16) and its closed-form inverse, applied fast
  to ``(n, d)`` point arrays by :func:`fair` / :func:`unfair`.
* §4.3: the tensor-product (grid / terrain) version, :func:`fair_grid` / :func:`unfair_grid`.
* §5.2 and Appendix A: subdivision by duplication followed by averaging steps (``iterations``),
  :func:`subdivision_matrix` / :func:`subdivide` (Figure 8, Figure 14, Eq. 20).

Conventions
-----------
Points are rows: ``points`` is ``(n, d)`` float (``(n,)`` is accepted and returned as ``(n,)``).
Indices are 0-based, so "even points" are rows 0, 2, 4, ... and row 0 is the first row of Eq. 14.

``omega`` is the paper's *curve* ω of Eq. 14 (a moved point goes to
``ω x_{i-1} + (1-2ω) x_i + ω x_{i+1}``); it must lie in ``[0, 1/2)``. The *mesh* ω of Eq. 17 is
twice this value for a vertex with two neighbours.

Colour classes: class 1 = even points (moved by ``S1``), class 2 = odd points (moved by ``S2``).
Each class is moved with all its neighbours fixed, which is what makes every factor invertible
by a 3-point rule (``S1⁻¹`` on even rows is ``[-ω, 1, -ω] / (1-2ω)``).

**Order.** ``order="12"`` is the paper's ``S = S1·S2``. Applied to column vectors this means
``x ← S1 (S2 x)``: **S2 acts first** (odd points move, then even points move using the already
moved odd points). ``order="21"`` is ``S = S2·S1`` (even points first). With ω = 1/4,
``order="12"`` gives exactly Eq. 16.

**Closed curves with odd n.** An odd cycle has no 2-colouring: with parity classes, vertices
``n-1`` and ``0`` are both even and adjacent (the wrap-around edge), so they cannot be moved
concurrently with a local inverse. We give the **last vertex, n-1, a third colour class of its
own** (matrix ``S3``). It is the one vertex whose parity class breaks at the wrap edge; taking it
(rather than vertex 0) keeps vertex 0 in class 1 as in the first row of Eq. 14, and keeps the
classes of all other vertices identical to the even-n and open conventions. ``S3`` acts last:
``order="12"`` gives ``S = S3·S1·S2``, ``order="21"`` gives ``S = S3·S2·S1``.

**Open curves** use the paper's interpolating version (§4.3): the two end points are fixed,
interior even points are class 1, interior odd points class 2 (a path is always 2-colourable,
so any n ≥ 3 works).
"""

from __future__ import annotations

from functools import reduce

import numpy as np
import scipy.sparse as sp

from mr._core.sparse import repeated_product
from mr._core.validation import (as_matrix, as_points, check_choice, check_flag, check_in_range, check_int,
                                 check_output_size, check_real, finite_result, first_nonfinite_row,
                                 largest_magnitude, real_array)
from mr.conditioning import check_round_trip, inverse_result
from mr.errors import MeshError, ParameterError

__all__ = [
    "laplacian_operator",
    "laplacian_smoothing_matrix",
    "chasing_game_matrix",
    "CORNER_CUTTING_BLOCK",
    "block_diagonal_factors",
    "block_bidiagonal",
    "factor_block_bidiagonal",
    "has_banded_inverse",
    "corner_cutting_atoms",
    "colour_classes",
    "fairing_matrices",
    "fairing_matrix",
    "fairing_inverse",
    "cyclic_bandwidth",
    "CurveFairing",
    "fair",
    "unfair",
    "energy",
    "fair_grid",
    "unfair_grid",
    "subdivision_matrix",
    "subdivide",
]

#: The 2×2 block ``a = b`` of §4.1 (Figure 3): chase the first point to the midpoint with the
#: second, keep the second. ``F1``/``F2`` built from it are the corner-cutting atoms of Eq. 8.
CORNER_CUTTING_BLOCK = np.array([[0.5, 0.5], [0.0, 1.0]])


# --------------------------------------------------------------------------------------------
# validation
# --------------------------------------------------------------------------------------------


def _check_n(n, minimum, what="points"):
    """The number of curve points: an integer (else ParameterError); too small is a MeshError."""
    n = check_int(n, f"n (number of {what})", 0)
    if n < minimum:
        raise MeshError(f"n = {n} {what} is too few: this operator needs at least {minimum}")
    return n


def _check_curve(n, closed, minimum=3):
    """``(n, closed)`` of a curve operator: an int >= minimum and a bool."""
    return _check_n(n, minimum), check_flag(closed, "closed")


def check_curve_omega(omega):
    """The *curve* ω of Eq. 14 as a float in [0, 1/2), else ParameterError with the paper's reason.

    At ω = 1/2 a moved point lands on the midpoint of its neighbours, S1 and S2 are singular.

    Examples
    --------
    >>> check_curve_omega(0.25)
    0.25
    """
    def outside(w):
        if float(w) == 0.5:
            return ("omega = 1/2 makes the fairing singular (a moved point goes to the midpoint of its "
                    "neighbours and its own position is lost); use omega in [0, 1/2)")
        return f"omega must lie in [0, 1/2) (the curve omega of Eq. 14), got {float(w)!r}"

    return check_in_range(omega, "omega", low=0.0, high=0.5, why="the curve omega of Eq. 14", outside=outside)


_check_omega = check_curve_omega


def _check_order(order):
    return check_choice(order, "order (\"12\": S = S1·S2, S2 acts first)", ("12", "21"))


def _n_classes(n, closed):
    """Colour classes of a curve of n points: 3 for a closed odd curve, else 2 (module notes)."""
    return 3 if closed and n % 2 else 2


def _check_inverse(what, omega, iterations, sizes, closed, stacklevel):
    """The round-trip check of every curve inverse (:func:`mr.conditioning.check_round_trip`):
    curve ω is mesh ω / 2 (a point has two neighbours, each weighted ω; docs/design.md §6).

    ``sizes`` lists the curve length along each axis: one for a curve, two for a grid, whose
    inverse is a tensor product of curve inverses. Warns (ConditioningWarning) above 1e-9 and
    returns the estimate; ``stacklevel`` counts from the caller of this helper."""
    return check_round_trip(what, 2 * omega, iterations, [_n_classes(n, closed) for n in sizes],
                            omega_scale=0.5, stacklevel=stacklevel + 1, tensor=len(sizes) > 1,
                            inverse="the inverse S⁻¹ (Eqs. 14–16 undone)")


def _as_points(points, minimum, name="points"):
    """``(X, squeeze)``: finite float64 ``(n, d)`` points (``n >= minimum``), whether 1-D."""
    return as_points(points, None, name, minimum=minimum, row="point", error=MeshError)


# --------------------------------------------------------------------------------------------
# §3.1, §3.2: classical averaging matrices
# --------------------------------------------------------------------------------------------


def _cyclic_offsets(n, offsets, values, rows=None):
    """csr_array with ``A[i, (i+o) % n] += v`` for each (o, v) and each row i in ``rows``."""
    rows = np.arange(n) if rows is None else np.asarray(rows)
    r = np.concatenate([rows] * len(offsets))
    c = np.concatenate([(rows + o) % n for o in offsets])
    v = np.concatenate([np.full(rows.size, float(val)) for val in values])
    return sp.csr_array(sp.coo_array((v, (r, c)), shape=(n, n)))


def laplacian_operator(n, closed=True):
    """Curve Laplacian operator ``K`` of Eq. 5 (Taubin), ``Δx = -K x`` (Eq. 4).

    Parameters
    ----------
    n : int
        Number of curve points, ``n >= 3``.
    closed : bool
        Periodic curve (Eq. 5). For an open curve the two end rows are zero (ends fixed, the
        convention of the interpolating fairing), interior rows are ``[-1/2, 1, -1/2]``.

    Returns
    -------
    K : (n, n) csr_array
        Symmetric for closed curves; singular in both cases (constants are in its null space
        for closed curves, ``K`` has zero end rows for open ones).

    Examples
    --------
    >>> laplacian_operator(4).toarray().tolist()
    [[1.0, -0.5, 0.0, -0.5], [-0.5, 1.0, -0.5, 0.0], [0.0, -0.5, 1.0, -0.5], [-0.5, 0.0, -0.5, 1.0]]
    >>> laplacian_operator(4, closed=False).toarray()[0].tolist()  # fixed end: zero row
    [0.0, 0.0, 0.0, 0.0]
    """
    n, closed = _check_curve(n, closed, 3)
    rows = np.arange(n) if closed else np.arange(1, n - 1)
    return _cyclic_offsets(n, (-1, 0, 1), (-0.5, 1.0, -0.5), rows)


def laplacian_smoothing_matrix(n, closed=True):
    """Curve Laplacian smoothing ``S_l = I - K`` of Eq. 6: every point to its neighbours' midpoint.

    ``n >= 3`` curve points; ``closed``: periodic (Eq. 6), else the end rows are the identity
    (ends fixed).

    Returns
    -------
    S_l : (n, n) csr_array

    Notes
    -----
    §3.1 says ``S_l`` is singular and that removing one 1/2 makes it invertible with a full
    inverse. What one finds: the eigenvalues of the closed ``S_l`` are ``cos(2πk/n)``, so it is
    singular exactly when ``4 | n`` (two-dimensional null space); there removing one entry
    leaves it singular. For other n it is already invertible, and with one entry removed its
    inverse is non-banded (non-zeros at every cyclic distance of one parity), about 50% (odd n)
    or 38% (n ≡ 2 mod 4) non-zero — not banded, but not 100% full either, because ``S_l`` only
    couples points of opposite parity. The anchored Laplacian (one row replaced by the identity)
    has a ~98%-full inverse.

    Examples
    --------
    >>> laplacian_smoothing_matrix(4).toarray()[0].tolist()
    [0.0, 0.5, 0.0, 0.5]
    """
    n, closed = _check_curve(n, closed, 3)
    if closed:
        return _cyclic_offsets(n, (-1, 1), (0.5, 0.5))
    interior = _cyclic_offsets(n, (-1, 1), (0.5, 0.5), np.arange(1, n - 1))
    ends = sp.coo_array((np.ones(2), ([0, n - 1], [0, n - 1])), shape=(n, n))
    return sp.csr_array(interior + ends)


def chasing_game_matrix(n, closed=True):
    """Stam's chasing game ``S_c`` of Eq. 7: every point to the midpoint with the next point.

    Parameters
    ----------
    n : int
        Number of curve points, ``n >= 2``.
    closed : bool
        Periodic (Eq. 7, with the 1/2 in the lower-left corner). Open: that corner entry is
        removed (the §3.2 variant with an upper-triangular inverse) and the last point, which
        has no successor, stays fixed (last row ``e_{n-1}``), so every row still sums to 1.

    Returns
    -------
    S_c : (n, n) csr_array
        Closed: singular for even n (the alternating vector is in its null space). Open:
        invertible, but its inverse is a full upper triangle (no local mask, §3.2).

    Examples
    --------
    >>> (2 * chasing_game_matrix(4).toarray()).astype(int).tolist()
    [[1, 1, 0, 0], [0, 1, 1, 0], [0, 0, 1, 1], [1, 0, 0, 1]]
    """
    n, closed = _check_curve(n, closed, 2)
    if closed:
        return _cyclic_offsets(n, (0, 1), (0.5, 0.5))
    rows = np.arange(n - 1)
    A = _cyclic_offsets(n, (0, 1), (0.5, 0.5), rows)
    return sp.csr_array(A + sp.coo_array(([1.0], ([n - 1], [n - 1])), shape=(n, n)))


# --------------------------------------------------------------------------------------------
# §3.3, §4.1: block-diagonal factors (Strang, Raghavan)
# --------------------------------------------------------------------------------------------


def _block(x, name):
    """A finite real 2×2 block as a fresh float64 array (strings, bools, objects refused, not cast)."""
    B = np.array(real_array(x, f"{name} (a 2×2 block)"))
    if B.shape != (2, 2):
        raise ParameterError(f"{name} must be a 2×2 block, got shape {B.shape}")
    if not np.isfinite(B).all():
        raise ParameterError(f"{name} = {B.tolist()} has non-finite entries")
    return B


def _check_block_n(n):
    n = _check_n(n, 4)
    if n % 2:
        raise MeshError(f"n = {n}: 2×2 block factors need an even n")
    return n


def block_diagonal_factors(a, b, n):
    """The block-diagonal factors ``F1`` and ``F2`` of §3.3.

    Parameters
    ----------
    a, b : (2, 2) array_like
        The repeated blocks.
    n : int
        Matrix size, even, ``n >= 4``.

    Returns
    -------
    F1 : (n, n) csr_array
        ``a`` repeated along the diagonal, on rows/columns ``(2k, 2k+1)``.
    F2 : (n, n) csr_array
        ``b`` shifted one down and one right, on rows/columns ``(2k+1, 2k+2)``, wrapping: the
        last block sits on ``(n-1, 0)``, so ``F2[0,0] = b22``, ``F2[0,n-1] = b21``,
        ``F2[n-1,0] = b12``, ``F2[n-1,n-1] = b11``, exactly as printed in §3.3.

    Notes
    -----
    ``F1 F2`` is :func:`block_bidiagonal` with ``R = a[:,0] b[1,:]ᵀ`` and
    ``R' = a[:,1] b[0,:]ᵀ``. If both blocks are invertible, ``(F1 F2)⁻¹ = F2⁻¹ F1⁻¹`` is again
    a product of block-diagonal factors (blocks ``b⁻¹``, ``a⁻¹``), hence banded.

    Examples
    --------
    >>> a = [[0.5, 0.5], [0.0, 1.0]]
    >>> F1, F2 = block_diagonal_factors(a, a, 4)
    >>> (2 * F1.toarray()).astype(int).tolist()
    [[1, 1, 0, 0], [0, 2, 0, 0], [0, 0, 1, 1], [0, 0, 0, 2]]
    >>> (2 * F2.toarray()).astype(int).tolist()  # the last block wraps to (3, 0)
    [[2, 0, 0, 0], [0, 1, 1, 0], [0, 0, 2, 0], [1, 0, 0, 1]]
    """
    a = _block(a, "a")
    b = _block(b, "b")
    n = _check_block_n(n)
    m = n // 2
    k = np.arange(m)
    p, q = np.meshgrid([0, 1], [0, 1], indexing="ij")  # block entry (p, q)
    r1 = (2 * k[:, None, None] + p).ravel()
    c1 = (2 * k[:, None, None] + q).ravel()
    F1 = sp.csr_array(sp.coo_array((np.tile(a.ravel(), m), (r1, c1)), shape=(n, n)))
    r2 = (2 * k[:, None, None] + 1 + p).ravel() % n
    c2 = (2 * k[:, None, None] + 1 + q).ravel() % n
    F2 = sp.csr_array(sp.coo_array((np.tile(b.ravel(), m), (r2, c2)), shape=(n, n)))
    F1.eliminate_zeros()
    F2.eliminate_zeros()
    return F1, F2


def block_bidiagonal(R, R_prime, n):
    """The cyclic banded matrix with blocks ``[R R']`` on every two rows (the shape of ``F1 F2``).

    Parameters
    ----------
    R, R_prime : (2, 2) array_like
    n : int
        Matrix size, even, ``n >= 4``.

    Returns
    -------
    M : (n, n) csr_array
        Rows ``(2k, 2k+1)`` hold ``R`` on columns ``(2k-1, 2k)`` and ``R'`` on columns
        ``(2k+1, 2k+2)`` (indices mod n).

    Examples
    --------
    >>> a = np.array([[0.5, 0.5], [0.0, 1.0]])
    >>> R, R_prime = np.outer(a[:, 0], a[1, :]), np.outer(a[:, 1], a[0, :])
    >>> F1, F2 = block_diagonal_factors(a, a, 4)
    >>> bool(np.allclose(block_bidiagonal(R, R_prime, 4).toarray(), (F1 @ F2).toarray()))
    True
    """
    R = _block(R, "R")
    Rp = _block(R_prime, "R_prime")
    n = _check_block_n(n)
    m = n // 2
    k = np.arange(m)
    p, q = np.meshgrid([0, 1], [0, 1], indexing="ij")
    rows = (2 * k[:, None, None] + p).ravel()
    rows = np.concatenate([rows, rows])
    cols = np.concatenate(
        [(2 * k[:, None, None] - 1 + q).ravel() % n, (2 * k[:, None, None] + 1 + q).ravel() % n]
    )
    vals = np.concatenate([np.tile(R.ravel(), m), np.tile(Rp.ravel(), m)])
    M = sp.csr_array(sp.coo_array((vals, (rows, cols)), shape=(n, n)))
    M.eliminate_zeros()
    return M


def _check_tol(tol):
    return check_real(tol, "tol", low=0.0, why="a relative tolerance")


def _normalised(M):
    """``(M / 2^e, e)`` with the largest entry of ``M / 2^e`` in [1/2, 1) (``(M, 0)`` if M = 0).

    A power of two scales exactly (no rounding, no overflow or underflow of normal entries), and
    makes the rank tests relative to the block's own size: the SVD or ``det`` of a block of size
    1e200 would overflow, and one of size 1e-13 would pass any absolute tolerance."""
    e = int(np.frexp(largest_magnitude(M))[1])
    return np.ldexp(M, -e), e


def _unit(v):
    """``v / |v|`` (zeros for v = 0), normalised by a power of two first so that |v|² cannot
    overflow or underflow."""
    w, _ = _normalised(v)
    return w / np.sqrt(w @ w) if w.any() else w


def _rank2x2(M, tol):
    """Numerical rank of a 2×2 block of size about 1 (a :func:`_normalised` block or an outer
    product of unit vectors), so that the tolerance is relative: singular values ``<= tol``
    (rank 0) or ``<= tol·s₀`` (rank 1) count as zero."""
    s = np.linalg.svd(M, compute_uv=False)
    if s[0] <= tol:
        return 0
    return 1 if s[1] <= tol * s[0] else 2


def has_banded_inverse(a, b, tol=1e-12):
    """Raghavan's conditions for ``F1 F2`` (blocks a, b) to have a banded inverse.

    ``rank R = rank R' = 1`` and ``det a ≠ 0``, ``det b ≠ 0`` (§3.3), with
    ``R = a[:,0] b[1,:]ᵀ`` and ``R' = a[:,1] b[0,:]ᵀ``.

    Parameters
    ----------
    a, b : (2, 2) array_like
        Finite real blocks.
    tol : float
        Relative tolerance for the rank and determinant tests, a finite number ``>= 0``. They
        are made on the columns of ``a`` and the rows of ``b`` scaled to length 1: ``det a``
        singular means ``|det a| <= tol·|a[:,0]|·|a[:,1]|`` (the sine of the angle between the
        columns), and likewise for the rows of ``b``. So the answer does not change when a block
        is scaled, nor when a column of ``a`` is scaled against the matching row of ``b`` (which
        leaves ``F1 F2`` as it is).

    Returns
    -------
    bool

    Raises
    ------
    ParameterError
        If a block is not a finite real 2×2 array, or ``tol`` is not a finite number ``>= 0``.

    Notes
    -----
    For a product of 2×2 block factors ``R`` and ``R'`` are outer products, so their rank is at
    most 1 and is exactly 1 whenever ``det a`` and ``det b`` are non-zero: the determinant
    conditions carry the test here. The rank conditions are what decide whether a *given*
    block-bidiagonal matrix factors at all — see :func:`factor_block_bidiagonal`. When the
    determinants vanish, ``F1 F2`` is singular (no inverse at all).

    Examples
    --------
    >>> a = [[0.5, 0.5], [0.0, 1.0]]
    >>> has_banded_inverse(a, a), has_banded_inverse([[1, 1], [1, 1]], a)  # det = 0: singular
    (True, False)
    """
    a = _block(a, "a")
    b = _block(b, "b")
    tol = _check_tol(tol)
    # unit columns of a and rows of b: F1 F2 depends on a and b only up to scaling a column
    # against its row, so the test must not depend on those sizes (nor overflow on them)
    a0, a1 = _unit(a[:, 0]), _unit(a[:, 1])
    b0, b1 = _unit(b[0]), _unit(b[1])
    R = np.outer(a0, b1)
    Rp = np.outer(a1, b0)
    dets_ok = (abs(np.linalg.det(np.column_stack([a0, a1]))) > tol
               and abs(np.linalg.det(np.vstack([b0, b1]))) > tol)
    return bool(dets_ok and _rank2x2(R, tol) == 1 and _rank2x2(Rp, tol) == 1)


def factor_block_bidiagonal(R, R_prime, tol=1e-12):
    """Factor ``block_bidiagonal(R, R')`` as ``F1 F2`` (Raghavan's 2×2 case), if possible.

    Parameters
    ----------
    R, R_prime : (2, 2) array_like
        Finite real blocks.
    tol : float
        Relative tolerance, a finite number ``>= 0``. ``R`` (and ``R'``) has rank 1 when its
        second singular value is ``<= tol`` times its first; the factors are singular when the
        column spaces of ``R`` and ``R'`` (or their row spaces) are parallel to within ``tol``
        (the sine of their angle). Both tests are unchanged when ``R`` or ``R'`` is scaled.

    Returns
    -------
    a, b : (2, 2) ndarray
        Blocks with ``block_diagonal_factors(a, b, n)`` multiplying to
        ``block_bidiagonal(R, R', n)`` for every even n. (The factorization is unique up to
        scaling columns of ``a`` against rows of ``b``.)

    Raises
    ------
    ParameterError
        If ``rank R ≠ 1`` or ``rank R' ≠ 1`` or the resulting ``det a`` or ``det b`` is zero:
        then the matrix has no banded inverse (it is singular, or its inverse is not banded).
        Also if a block is not a finite real 2×2 array or ``tol`` is not a finite number ``>= 0``.

    Examples
    --------
    >>> a0 = np.array([[0.5, 0.5], [0.0, 1.0]])
    >>> R, R_prime = np.outer(a0[:, 0], a0[1, :]), np.outer(a0[:, 1], a0[0, :])
    >>> a, b = factor_block_bidiagonal(R, R_prime)
    >>> F1, F2 = block_diagonal_factors(a, b, 6)
    >>> bool(np.allclose((F1 @ F2).toarray(), block_bidiagonal(R, R_prime, 6).toarray()))
    True
    """
    R = _block(R, "R")
    Rp = _block(R_prime, "R_prime")
    tol = _check_tol(tol)
    factors = []  # per block: (unit column, singular value of the normalised block, exponent, unit row)
    for name, M in (("R", R), ("R_prime", Rp)):
        Mn, e = _normalised(M)  # the rank is a property of each block at its own scale
        rk = _rank2x2(Mn, tol)
        if rk != 1:
            raise ParameterError(
                f"rank({name}) = {rk}, Raghavan's condition needs rank 1: "
                "this block-bidiagonal matrix has no banded inverse of this form"
            )
        U, s, Vt = np.linalg.svd(Mn)
        factors.append((U[:, 0], s[0], e, Vt[0]))
    (u, s, e, v), (u2, s2, e2, v2) = factors
    # R = a[:,0] b[1,:]ᵀ, R' = a[:,1] b[0,:]ᵀ. det a and det b on the unit vectors are the sines
    # of the angles between the column (row) spaces: free of the blocks' sizes, which only scale
    # the columns of a against the rows of b.
    det_a = np.linalg.det(np.column_stack([u, u2]))
    det_b = np.linalg.det(np.vstack([v2, v]))
    if not (abs(det_a) > tol and abs(det_b) > tol):
        raise ParameterError(
            f"det a = {det_a:.3g}, det b = {det_b:.3g} (of the unit columns of a and rows of b, so "
            f"at most 1 in size): the factors are singular, so the block-bidiagonal matrix is singular"
        )

    def column(unit, sv, e):
        # the block's size goes into a's column, as 2^e (exact); past 2^1022 that could overflow
        # (s₀ < 2), so two powers of two go to b's row instead
        ea = min(e, 1022)
        return np.ldexp(unit * sv, ea), e - ea

    (ca, ra), (ca2, ra2) = column(u, s, e), column(u2, s2, e2)
    a = np.column_stack([ca, ca2])
    b = np.vstack([np.ldexp(v2, ra2), np.ldexp(v, ra)])
    return a, b


def corner_cutting_atoms(n):
    """The corner-cutting atoms ``F1``, ``F2`` of Eq. 8 (blocks ``a = b = [[1/2,1/2],[0,1]]``).

    ``F1`` moves every even point to the midpoint with the next point and keeps odd points;
    ``F2`` does the same for odd points (wrapping). Block inverse ``[[2,-1],[0,1]]``.

    Parameters
    ----------
    n : int
        Even, ``n >= 4``.

    Returns
    -------
    F1, F2 : (n, n) csr_array

    Examples
    --------
    >>> F1, F2 = corner_cutting_atoms(4)
    >>> (2 * F1.toarray()).astype(int).tolist()  # even points to the midpoint with the next
    [[1, 1, 0, 0], [0, 2, 0, 0], [0, 0, 1, 1], [0, 0, 0, 2]]
    """
    return block_diagonal_factors(CORNER_CUTTING_BLOCK, CORNER_CUTTING_BLOCK, n)


# --------------------------------------------------------------------------------------------
# §4.2: the fairing S = S1·S2 and its inverse
# --------------------------------------------------------------------------------------------


def colour_classes(n, closed=True):
    """The colour classes of the curve fairing, in class order.

    Parameters
    ----------
    n : int
        Number of points, ``n >= 3``.
    closed : bool

    Returns
    -------
    classes : list of (idx, left, right) tuples of int ndarrays
        ``idx`` are the points moved by ``S_c`` (c = 1, 2[, 3]) and ``left``/``right`` their
        neighbours. Class 1: even points; class 2: odd points; for closed curves with odd n,
        class 1 stops at ``n-3`` and class 3 is the single vertex ``n-1`` (see module notes).
        Open curves: end points belong to no class (fixed).

    Examples
    --------
    >>> [idx.tolist() for idx, left, right in colour_classes(6)]
    [[0, 2, 4], [1, 3, 5]]
    >>> [idx.tolist() for idx, left, right in colour_classes(7)]  # odd n: a third class
    [[0, 2, 4], [1, 3, 5], [6]]
    >>> [idx.tolist() for idx, left, right in colour_classes(6, closed=False)]  # ends fixed
    [[2, 4], [1, 3]]
    """
    n, closed = _check_curve(n, closed, 3)
    i = np.arange(n)
    if closed:
        if n % 2 == 0:
            groups = [i[0::2], i[1::2]]
        else:
            groups = [i[0 : n - 1 : 2], i[1::2], np.array([n - 1])]
    else:
        inner = i[1 : n - 1]
        groups = [inner[inner % 2 == 0], inner[inner % 2 == 1]]
    return [(g, (g - 1) % n, (g + 1) % n) for g in groups]


def _atom(n, cls, alpha, beta):
    """Identity except rows ``idx``: ``alpha e_i + beta (e_left + e_right)``.

    Built directly in CSR form (1 entry on fixed rows, 3 on moved rows): O(n), no sorting of
    triplets, which matters at n = 10⁶."""
    idx, left, right = cls
    moved = np.zeros(n, dtype=bool)
    moved[idx] = True
    counts = np.where(moved, 3, 1)
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(counts, out=indptr[1:])
    nnz = int(indptr[-1])
    cols = np.empty(nnz, dtype=np.int64)
    vals = np.empty(nnz)
    fixed = np.flatnonzero(~moved)
    cols[indptr[fixed]] = fixed
    vals[indptr[fixed]] = 1.0
    start = indptr[idx]
    cols[start], cols[start + 1], cols[start + 2] = left, idx, right
    vals[start], vals[start + 1], vals[start + 2] = beta, alpha, beta
    A = sp.csr_array((vals, cols, indptr), shape=(n, n))
    A.sort_indices()  # the wrapped rows (0 and n-1) list their columns out of order
    A.eliminate_zeros()  # beta = 0 at omega = 0
    return A


def _coefficients(omega, inverse):
    """(alpha, beta) of a class update ``x_i ← alpha x_i + beta (x_left + x_right)``."""
    c = 1.0 - 2.0 * omega
    if inverse:
        return 1.0 / c, -omega / c  # Eq. 18 on a curve: [-ω, 1, -ω] / (1 - 2ω)
    return c, omega


def _sequence(n, closed, order):
    """Class numbers (1-based) in the order they are APPLIED to the points."""
    seq = [2, 1] if order == "12" else [1, 2]
    if closed and n % 2 == 1:
        seq.append(3)
    return seq


def fairing_matrices(n, omega=0.25, closed=True):
    """The atomic fairing factors ``S1`` (Eq. 14) and ``S2`` (Eq. 15) [and ``S3``].

    Parameters
    ----------
    n : int
        Number of points, ``n >= 3``.
    omega : float
        Curve ω of Eq. 14, in ``[0, 1/2)``.
    closed : bool
        Periodic or interpolating (ends fixed).

    Returns
    -------
    factors : tuple of (n, n) csr_array
        ``(S1, S2)``; for a closed curve with odd n, ``(S1, S2, S3)`` where ``S3`` moves only
        vertex ``n-1`` (the third colour class). ``S_c`` is the identity except on its class's
        rows, which are ``ω e_{i-1} + (1-2ω) e_i + ω e_{i+1}``.

    Examples
    --------
    >>> len(fairing_matrices(6)), len(fairing_matrices(7))
    (2, 3)
    >>> (4 * fairing_matrices(6)[0].toarray()[0]).tolist()  # row 0 of S1 at omega = 1/4
    [2.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    """
    n, closed = _check_curve(n, closed)
    w = _check_omega(omega)
    alpha, beta = _coefficients(w, False)
    return tuple(_atom(n, cls, alpha, beta) for cls in colour_classes(n, closed))


def _product(n, omega, closed, order, inverse):
    classes = colour_classes(n, closed)
    alpha, beta = _coefficients(omega, inverse)
    seq = _sequence(n, closed, order)
    # The matrix of "apply seq[0], then seq[1], ..." is A_last ··· A_first; the inverse applies
    # the inverse atoms in reverse order, whose matrix is A_first⁻¹ ··· A_last⁻¹.
    mats = [_atom(n, classes[c - 1], alpha, beta) for c in seq]
    if not inverse:
        mats = mats[::-1]
    S = reduce(lambda x, y: x @ y, mats)
    S = sp.csr_array(S)
    S.eliminate_zeros()
    S.sort_indices()
    return S


def fairing_matrix(n, omega=0.25, closed=True, order="12"):
    """The paper's fairing matrix ``S = S1·S2`` (or ``S2·S1``), Eqs. 14–16.

    Parameters
    ----------
    n : int
        Number of points, ``n >= 3``.
    omega : float
        Curve ω of Eq. 14, in ``[0, 1/2)``.
    closed : bool
        Periodic, or interpolating (ends fixed, §4.3).
    order : {"12", "21"}
        ``"12"``: ``S = S1·S2`` — applied as ``x ← S1 (S2 x)``, so S2 (odd points) acts first.
        ``"21"``: ``S = S2·S1``. Closed odd n: ``S3·S1·S2`` / ``S3·S2·S1``.

    Returns
    -------
    S : (n, n) csr_array
        Closed, even n, order "12": even rows ``[ω², (1-2ω)ω, 1-2ω+2ω², (1-2ω)ω, ω²]``, odd rows
        ``[ω, 1-2ω, ω]``; at ω = 1/4 this is Eq. 16. Cyclic bandwidth 2 for every even n
        and 3 for every closed odd n ≥ 7 (the third class, vertex n-1); 2 for open curves.

    Examples
    --------
    >>> S = fairing_matrix(6)
    >>> (16 * S.toarray()[:2]).tolist()  # Eq. 16: even row, odd row
    [[10.0, 2.0, 1.0, 0.0, 1.0, 2.0], [4.0, 8.0, 4.0, 0.0, 0.0, 0.0]]
    """
    n, closed = _check_curve(n, closed)
    w = _check_omega(omega)
    order = _check_order(order)
    return _product(n, w, closed, order, inverse=False)


def fairing_inverse(n, omega=0.25, closed=True, order="12"):
    """``S⁻¹`` in closed form (never by inverting a matrix).

    ``S⁻¹ = S2⁻¹ S1⁻¹`` for order "12" (``S2⁻¹ S1⁻¹ S3⁻¹`` for closed odd n), each factor
    being the identity except on its class's rows, which are
    ``(e_i - ω e_{i-1} - ω e_{i+1}) / (1-2ω)`` (the curve form of Eq. 18).

    Parameters
    ----------
    n, omega, closed, order
        As in :func:`fairing_matrix`.

    Returns
    -------
    S_inv : (n, n) csr_array
        Closed, even n, order "12", with ``c = 1-2ω``: even rows ``[-ω, 1, -ω]/c``, odd rows
        ``[ω², -ω, c + 2ω², -ω, ω²]/c²``. Cyclic bandwidth 2 for every even n and 3 for
        every closed odd n ≥ 7, as for :func:`fairing_matrix`.

    Examples
    --------
    >>> S_inv = fairing_inverse(6)
    >>> bool(np.allclose((fairing_matrix(6) @ S_inv).toarray(), np.eye(6)))
    True
    >>> (2 * S_inv.toarray()[0]).tolist()  # even row [-ω, 1, -ω]/(1-2ω)
    [4.0, -1.0, 0.0, 0.0, 0.0, -1.0]
    """
    n, closed = _check_curve(n, closed)
    w = _check_omega(omega)
    order = _check_order(order)
    return _product(n, w, closed, order, inverse=True)


def cyclic_bandwidth(A, tol=0.0):
    """Cyclic bandwidth ``max min(|i-j|, n-|i-j|)`` over entries with ``|A_ij| > tol``.

    Parameters
    ----------
    A : (n, n) sparse array or ndarray
    tol : float
        Entries with magnitude ``<= tol`` count as zero.

    Returns
    -------
    int
        0 for a diagonal (or zero) matrix.

    Raises
    ------
    ParameterError
        If ``A`` is not a 2-D matrix of finite real numbers or ``tol`` is not a number >= 0.

    Examples
    --------
    >>> cyclic_bandwidth(fairing_matrix(6)), cyclic_bandwidth(fairing_inverse(6))
    (2, 2)
    >>> cyclic_bandwidth(np.eye(4))
    0
    """
    tol = check_real(tol, "tol", low=0.0)
    C = as_matrix(A, "A")
    n = C.shape[0]
    keep = np.abs(C.data) > tol
    if not keep.any():
        return 0
    d = np.abs(C.row[keep].astype(np.int64) - C.col[keep].astype(np.int64))
    return int(np.minimum(d, n - d).max())


# --------------------------------------------------------------------------------------------
# fast application: vectorized slicing on the de-interleaved even / odd points
# --------------------------------------------------------------------------------------------


def _void(X):
    """View a C-contiguous (n, k) float64 array as n opaque k*8-byte records. Strided copies of
    records are ~3× faster than of (n, 3) float rows, which is what makes the de-interleave
    cheap."""
    return X.view(np.dtype((np.void, X.shape[1] * X.itemsize)))[:, 0]


def _deinterleave(X):
    """Copy x[0::2] and x[1::2] of an (n, k) array into two contiguous arrays (one allocation)."""
    n, k = X.shape
    me = (n + 1) // 2
    V = _void(X)
    store = np.empty(n * k)
    E = store[: me * k].reshape(me, k)
    O = store[me * k :].reshape(n - me, k)
    _void(E)[:] = V[0::2]
    _void(O)[:] = V[1::2]
    return E, O


def _interleave(E, O, out):
    """Write E, O back to the even / odd rows of ``out`` (n, k); returns ``out``."""
    V = _void(out)
    V[0::2] = _void(E)
    V[1::2] = _void(O)
    return out


def _combine(target, left, right, alpha, beta, buf):
    """In place: target ← alpha·target + beta·(left + right). ``target`` never overlaps its
    neighbours (that is the colouring), so the in-place update is exact."""
    cnt = target.shape[0]
    if cnt == 0:
        return
    t = buf[:cnt]
    np.add(left, right, out=t)
    t *= beta
    target *= alpha
    target += t


def _move_class(c, E, O, n, closed, alpha, beta, buf):
    """Apply class c's update to the de-interleaved points E = x[0::2], O = x[1::2]."""
    me, mo = E.shape[0], O.shape[0]
    if c == 2:  # odd points x_{2j+1}: neighbours E[j], E[j+1] (wrapping to E[0] for even n)
        if n % 2:  # odd n: every odd point has both neighbours among E (open or closed)
            _combine(O, E[:mo], E[1 : mo + 1], alpha, beta, buf)
        else:
            _combine(O[: mo - 1], E[: mo - 1], E[1:mo], alpha, beta, buf)
            if closed:  # x_{n-1} with x_{n-2}, x_0
                _combine(O[mo - 1 :], E[me - 1 :], E[:1], alpha, beta, buf)
    elif c == 1:  # even points x_{2j}: neighbours O[j-1], O[j]
        if not closed:  # x_0 (and x_{n-1} for odd n) are fixed ends
            q = mo - 1
            _combine(E[1 : 1 + q], O[:q], O[1 : q + 1], alpha, beta, buf)
        elif n % 2 == 0:
            _combine(E[1:], O[:-1], O[1:], alpha, beta, buf)
            _combine(E[:1], O[mo - 1 :], O[:1], alpha, beta, buf)
        else:  # class 1 = E[0 .. me-2]; E[me-1] = x_{n-1} is class 3
            _combine(E[1 : me - 1], O[: mo - 1], O[1:mo], alpha, beta, buf)
            _combine(E[:1], E[me - 1 :], O[:1], alpha, beta, buf)
    else:  # class 3: x_{n-1} with x_{n-2} = O[-1] and x_0 = E[0]
        _combine(E[me - 1 :], O[mo - 1 :], E[:1], alpha, beta, buf)


def _apply(X, omega, iterations, closed, order, inverse):
    """Apply S (or S⁻¹) ``iterations`` times to a validated (n, k) float64 C array; returns new array."""
    n = X.shape[0]
    if iterations == 0 or omega == 0.0:
        return X.copy()
    alpha, beta = _coefficients(omega, inverse)
    seq = _sequence(n, closed, order)
    if inverse:
        seq = seq[::-1]
    E, O = _deinterleave(X)
    out = np.empty_like(X)
    # The scratch buffer borrows the output's memory (dead until the final interleave): one
    # allocation and one round of page faults fewer, ~25% of the one-step time at n = 10⁶.
    buf = out.reshape(-1)[: E.size].reshape(E.shape)
    for _ in range(iterations):
        for c in seq:
            _move_class(c, E, O, n, closed, alpha, beta, buf)
    return _interleave(E, O, out)


def _finish(Y, squeeze):
    return Y[:, 0] if squeeze else Y


def fair(points, omega=0.25, iterations=1, closed=True, order="12"):
    """Apply the local fairing ``S`` (Eqs. 14–16) ``iterations`` times to a curve.

    Implemented by moving every other point with numpy slicing (no matrix), which equals
    ``fairing_matrix(n, omega, closed, order) @ points`` to rounding (~1e-16 relative). At
    n = 10⁶ (3-D) one step costs ~1.5–1.8 CSR matvecs of S, with no setup; for many calls at
    one n, :class:`CurveFairing` (one matvec per step after a setup) is faster.

    Parameters
    ----------
    points : (n, d) or (n,) array_like
        Curve points, finite, ``n >= 3``.
    omega : float
        Curve ω of Eq. 14, in ``[0, 1/2)``.
    iterations : int
        Number of applications of S, ``>= 0``.
    closed : bool
        Periodic, or interpolating (end points fixed).
    order : {"12", "21"}
        ``"12"``: ``S = S1·S2``, odd points move first, then even points (``x ← S1 (S2 x)``).

    Returns
    -------
    faired : (n, d) or (n,) ndarray
        A new array (the input is not modified).

    Raises
    ------
    ParameterError
        If the result overflowed: values near the float64 limit (beyond ``SAFE_MAGNITUDE`` =
        1e300), whose sums of neighbours pass 1.8e308.

    Examples
    --------
    >>> import numpy as np
    >>> x = np.random.default_rng(0).standard_normal((16, 2))
    >>> y = fair(x, 0.25, iterations=2)
    >>> bool(np.abs(unfair(y, 0.25, iterations=2) - x).max() < 1e-12)
    True
    """
    w = _check_omega(omega)
    iterations = check_int(iterations, "iterations", 0)
    closed = check_flag(closed, "closed")
    order = _check_order(order)
    X, squeeze = _as_points(points, 3)
    # the sum of two neighbours is formed before it is scaled: near 1e308 it overflows
    return _finish(finite_result("fair", lambda: _apply(X, w, iterations, closed, order, inverse=False), X), squeeze)


def unfair(points, omega=0.25, iterations=1, closed=True, order="12"):
    """Undo :func:`fair` exactly: apply the local inverse ``S⁻¹`` ``iterations`` times.

    Each class is restored with the 3-point rule ``x_i = (x'_i - ω(x_{i-1} + x_{i+1}))/(1-2ω)``
    while its neighbours are held, in the reverse of the fairing order. Equals
    ``fairing_inverse(...) @ points`` to rounding.

    Parameters
    ----------
    points, omega, iterations, closed, order
        As in :func:`fair`.

    Returns
    -------
    restored : (n, d) or (n,) ndarray

    Examples
    --------
    >>> import numpy as np
    >>> x = np.arange(8.0)
    >>> bool(np.allclose(unfair(fair(x, 0.25, closed=False), 0.25, closed=False), x))
    True

    Warns
    -----
    ConditioningWarning
        When the estimated round-trip error ``eps × amplification(2ω, iterations)`` exceeds 1e-9
        (docs/numerical_limits.md).

    Notes
    -----
    Exact in exact arithmetic; in floating point the round trip ``unfair(fair(x, k), k)`` has
    error about ``eps · cond(S^k)``, because the inverse re-amplifies what S damped. Measured
    (n = 64, relative max error) at ω = 1/4: 1.5e-16 (k = 1), 1.3e-14 (5), 1.1e-11 (10),
    8e-6 (20); at ω = 0.4: 1e-15 (1), 1.4e-10 (5). The inverse is *banded*, not well
    conditioned: keep ω·k moderate when an exact recovery matters.
    """
    w = _check_omega(omega)
    iterations = check_int(iterations, "iterations", 0)
    closed = check_flag(closed, "closed")
    order = _check_order(order)
    X, squeeze = _as_points(points, 3)
    _check_inverse("unfair", w, iterations, [X.shape[0]], closed, stacklevel=3)
    # given X, an overflow of a huge input is blamed on its size, not on the iterations
    return _finish(inverse_result("unfair", lambda: _apply(X, w, iterations, closed, order, inverse=True), X),
                   squeeze)


def energy(points, closed=True):
    """Fairness energy: the sum of squared second differences ``Σ ‖x_{i-1} - 2x_i + x_{i+1}‖²``.

    Parameters
    ----------
    points : (n, d) or (n,) array_like
        ``n >= 3`` finite points.
    closed : bool
        Periodic (n terms) or open (the n-2 interior terms).

    Returns
    -------
    float

    Raises
    ------
    ParameterError
        If the energy itself is beyond the largest float64 (second differences of ~1e154 and
        more); an energy inside float64 is returned even when ``2x`` or the squares overflow on
        the way (the points are then rescaled by a power of two).

    Examples
    --------
    >>> energy([0.0, 1.0, 0.0, 1.0])  # closed: four second differences of size 2
    16.0
    >>> energy(np.arange(6.0), closed=False)  # a straight line is perfectly fair
    0.0
    """
    closed = check_flag(closed, "closed")
    X, _ = _as_points(points, 3)

    def second_differences_squared(Y):
        if closed:
            D = np.roll(Y, 1, axis=0) - 2.0 * Y + np.roll(Y, -1, axis=0)
        else:
            D = Y[:-2] - 2.0 * Y[1:-1] + Y[2:]
        return float(np.einsum("ij,ij->", D, D))

    with np.errstate(over="ignore", invalid="ignore"):
        e = second_differences_squared(X)
    if np.isfinite(e):  # (a scalar: the check costs nothing)
        return e
    # Overflowed somewhere: the squares (points past ~1e154), or 2x and the differences (~1e308,
    # where the true energy may even be 0). Redo it on the points scaled by a power of two, which
    # is exact, so that only the final rescaling can overflow: then the energy itself does.
    k = int(np.frexp(largest_magnitude(X))[1])
    with np.errstate(under="ignore"):
        e = second_differences_squared(np.ldexp(X, -k))
    with np.errstate(over="ignore"):
        scaled = float(np.ldexp(e, 2 * k))
    if np.isfinite(scaled):
        return scaled
    raise ParameterError(f"energy overflows float64 for this input: the sum of squared second differences is "
                         f"about 1e{np.log10(e) + 2 * k * np.log10(2.0):.0f} (the largest float64 is 1.8e+308); "
                         f"the points reach {largest_magnitude(X):g} in magnitude")


class CurveFairing:
    """Precomputed curve fairing for repeated use at one size: ``S`` and ``S⁻¹`` as CSR.

    The one-off :func:`fair` / :func:`unfair` need no setup and move points by slicing; this
    object pays a setup (building both matrices, ~30–60 matvecs' worth at n = 10⁶) and then
    applies each step as one CSR matvec — the faster choice when the same n is faired many
    times.

    Parameters
    ----------
    n : int
        Number of points, ``n >= 3``.
    omega : float
        Curve ω of Eq. 14, in ``[0, 1/2)``.
    closed : bool
    order : {"12", "21"}
        As in :func:`fairing_matrix`.

    Examples
    --------
    >>> import numpy as np
    >>> cf = CurveFairing(16, 0.25)
    >>> x = np.random.default_rng(0).standard_normal((16, 3))
    >>> bool(np.allclose(cf.apply(x, iterations=2), fair(x, 0.25, iterations=2)))
    True
    """

    def __init__(self, n, omega=0.25, closed=True, order="12"):
        self.n = _check_n(n, 3)
        self.omega = _check_omega(omega)
        self.closed = check_flag(closed, "closed")
        self.order = _check_order(order)
        self._S = _product(self.n, self.omega, self.closed, self.order, inverse=False)
        self._S_inv = _product(self.n, self.omega, self.closed, self.order, inverse=True)

    def matrix(self):
        """``S`` : (n, n) csr_array (a copy).

        Examples
        --------
        >>> S = CurveFairing(6).matrix()
        >>> S.shape, bool(np.allclose(S.toarray(), fairing_matrix(6).toarray()))
        ((6, 6), True)
        """
        return self._S.copy()

    def inverse_matrix(self):
        """``S⁻¹`` : (n, n) csr_array in closed form (a copy).

        Examples
        --------
        >>> cf = CurveFairing(6)
        >>> bool(np.allclose((cf.matrix() @ cf.inverse_matrix()).toarray(), np.eye(6)))
        True
        """
        return self._S_inv.copy()

    def _run(self, M, points, iterations, inverse=False):
        iterations = check_int(iterations, "iterations", 0)
        X, squeeze = _as_points(points, 3)
        if X.shape[0] != self.n:
            raise MeshError(
                f"points has {X.shape[0]} rows, this CurveFairing was built for n = {self.n}"
            )
        if inverse:  # the same rule as unfair: S⁻¹ is the same operator, as a matrix
            _check_inverse("CurveFairing.inverse", self.omega, iterations, [self.n], self.closed,
                           stacklevel=4)
        def run():
            Y = X.copy() if iterations == 0 else X
            for _ in range(iterations):
                Y = M @ Y
            return Y

        Y = inverse_result("CurveFairing.inverse", run, X) if inverse else finite_result("CurveFairing.apply", run, X)
        return _finish(Y, squeeze)

    def apply(self, points, iterations=1):
        """``S^iterations @ points`` for (n, d) or (n,) points; a new array.

        Examples
        --------
        >>> CurveFairing(6).apply(np.arange(6.0)).tolist()
        [1.125, 1.0, 2.0, 3.0, 3.625, 3.5]
        """
        return self._run(self._S, points, iterations)

    def inverse(self, points, iterations=1):
        """``S^-iterations @ points`` for (n, d) or (n,) points; a new array.

        Warns
        -----
        ConditioningWarning
            As :func:`unfair` (the same rule and estimate): when the estimated round-trip
            error passes 1e-9 (docs/numerical_limits.md).

        Examples
        --------
        >>> cf = CurveFairing(6)
        >>> x = np.arange(6.0)
        >>> bool(np.allclose(cf.inverse(cf.apply(x, iterations=2), iterations=2), x))
        True
        """
        return self._run(self._S_inv, points, iterations, inverse=True)


# --------------------------------------------------------------------------------------------
# §4.3: tensor-product surfaces
# --------------------------------------------------------------------------------------------


def _as_grid(grid):
    """``(G, squeeze)``: a fresh finite float64 ``(nu, nv, d)`` grid and whether it was 2-D.

    The grid version of :func:`mr._core.validation.as_points`: the (nu·nv, d) rows are checked
    by it, and a bad row is named by its grid index."""
    G = real_array(grid, "grid", error=MeshError)
    if G.ndim not in (2, 3):
        raise MeshError(f"grid must have shape (nu, nv) or (nu, nv, d), got {G.shape}")
    squeeze = G.ndim == 2
    G = G[:, :, None] if squeeze else G
    nu, nv, d = G.shape
    if nu < 3 or nv < 3:
        raise MeshError(f"grid of shape {G.shape[:2]} is too small: need nu, nv >= 3")
    if d == 0:  # (here, not in as_points, which would name the flattened (nu·nv, 0) shape)
        raise MeshError(f"grid has shape {G.shape}: each grid point needs at least one coordinate")
    try:
        X, _ = as_points(G.reshape(nu * nv, d), what="grid", row="grid point", copy=True, error=MeshError)
    except MeshError as exc:
        bad = first_nonfinite_row(G.reshape(nu * nv, d)) if d else None
        if bad is None:
            raise
        iu, iv = divmod(bad, nv)
        raise MeshError(f"grid[{iu}, {iv}] = {G[iu, iv].tolist()} is not finite") from exc
    return X.reshape(nu, nv, d), squeeze


def _grid_pass(G, axis, omega, iterations, closed, order, inverse):
    """Apply the curve operator along ``axis`` (0 = u, 1 = v) to every curve of the grid; for
    the interpolating version only interior curves are touched, so the whole boundary stays."""
    nu, nv, d = G.shape
    if axis == 0:
        sub = G if closed else G[:, 1:-1]
        flat = np.ascontiguousarray(sub).reshape(nu, -1)
        out = _apply(flat, omega, iterations, closed, order, inverse).reshape(sub.shape)
        if closed:
            return out
        G = G.copy()
        G[:, 1:-1] = out
        return G
    sub = G if closed else G[1:-1]
    T = np.ascontiguousarray(sub.transpose(1, 0, 2))
    flat = T.reshape(nv, -1)
    out = _apply(flat, omega, iterations, closed, order, inverse).reshape(T.shape).transpose(1, 0, 2)
    if closed:
        return np.ascontiguousarray(out)
    G = G.copy()
    G[1:-1] = out
    return G


def _grid(grid, omega, iterations, interpolating, order, inverse):
    w = _check_omega(omega)
    iterations = check_int(iterations, "iterations", 0)
    interpolating = check_flag(interpolating, "interpolating")
    order = _check_order(order)
    G, squeeze = _as_grid(grid)
    closed = not interpolating
    if inverse:  # stack: check_round_trip ← _check_inverse ← _grid ← unfair_grid ← caller
        _check_inverse("unfair_grid", w, iterations, G.shape[:2], closed, stacklevel=4)
    def run(G):
        for _ in range(iterations):
            for ax in (1, 0) if inverse else (0, 1):
                G = _grid_pass(G, ax, w, 1, closed, order, inverse)
        return G

    # as for curves: a sum of two neighbours overflows near 1e308, and is then blamed on the input
    if inverse:
        G = inverse_result("unfair_grid", lambda: run(G), G)
    else:
        G = finite_result("fair_grid", lambda: run(G), G)
    return G[:, :, 0] if squeeze else G


def fair_grid(grid, omega=0.25, iterations=1, interpolating=True, order="12"):
    """Tensor-product fairing (§4.3, Figure 9): S along u (axis 0), then along v (axis 1).

    Parameters
    ----------
    grid : (nu, nv) or (nu, nv, d) array_like
        A height field (terrain) or a grid of points; ``nu, nv >= 3``.
    omega : float
        Curve ω of Eq. 14, in ``[0, 1/2)``.
    iterations : int
        Number of (u then v) fairing iterations.
    interpolating : bool
        True: the paper's interpolating version — the whole boundary (first/last row and
        column) is fixed; u-curves are faired as open curves on interior columns, v-curves on
        interior rows. False: periodic in both directions (a torus-like grid), every row and
        column is faired as a closed curve (then the u and v passes commute).
    order : {"12", "21"}
        Order of the colour classes along each curve, as in :func:`fair`.

    Returns
    -------
    faired : ndarray, same shape as ``grid``

    Raises
    ------
    ParameterError
        If the result overflowed: values near the float64 limit (beyond ``SAFE_MAGNITUDE`` =
        1e300), whose sums of neighbours pass 1.8e308.

    Examples
    --------
    >>> import numpy as np
    >>> Z = np.random.default_rng(0).random((9, 9))
    >>> bool(np.abs(unfair_grid(fair_grid(Z, 0.25, 2), 0.25, 2) - Z).max() < 1e-12)
    True
    """
    return _grid(grid, omega, iterations, interpolating, order, inverse=False)


def unfair_grid(grid, omega=0.25, iterations=1, interpolating=True, order="12"):
    """Undo :func:`fair_grid` exactly (per step: undo v, then undo u, each with local S⁻¹).

    Parameters and returns as in :func:`fair_grid`.

    Warns
    -----
    ConditioningWarning
        When the estimated round-trip error passes 1e-9. The inverse is the tensor product of
        the u and v curve inverses, so its amplification is the product of theirs, each
        estimated as :func:`unfair` estimates it (docs/numerical_limits.md).

    Examples
    --------
    >>> Z = np.arange(25.0).reshape(5, 5) ** 2
    >>> bool(np.allclose(unfair_grid(fair_grid(Z, 0.25)), Z))
    True
    """
    return _grid(grid, omega, iterations, interpolating, order, inverse=True)


# --------------------------------------------------------------------------------------------
# §5.2, Appendix A: subdivision = duplication + averaging steps
# --------------------------------------------------------------------------------------------


def _check_averaging(averaging):
    return check_choice(averaging, "averaging", ("fairing", "chasing"))


def _duplication(n):
    rows = np.arange(2 * n)
    return sp.csr_array(sp.coo_array((np.ones(2 * n), (rows, rows // 2)), shape=(2 * n, n)))


def subdivision_matrix(n, iterations=1, averaging="fairing", omega=0.25, closed=True, order="12"):
    """Subdivision matrix of "duplicate, then ``iterations`` averaging steps" (Stam; §5.2, App. A).

    Parameters
    ----------
    n : int
        Number of coarse points, ``n >= 2``.
    iterations : int
        Number of averaging steps on the fine level, ``>= 0`` (0 = pure duplication).
    averaging : {"fairing", "chasing"}
        ``"fairing"``: ``fairing_matrix(2n, omega, closed, order)`` (the paper's new schemes;
        iterations=1, ω=1/4 is Eq. 20 with masks ``[3/16, 3/4, 1/16]`` and ``[3/4, 1/4]``).
        ``"chasing"``: ``chasing_game_matrix(2n, closed)``; iterations=k gives the degree-k uniform
        B-spline (columns are Pascal rows ``binomial(k+1, j)/2^k``), shifted by k/2 fine steps.
    omega, order
        For ``averaging="fairing"`` only; as in :func:`fairing_matrix`.
    closed : bool
        Closed: point ``x_i`` is copied to fine indices ``2i`` and ``2i+1``.
        Open: the same ``(2n, n)`` shape; the fine curve starts and ends with copies of the
        coarse ends. The interpolating fairing keeps both fine ends fixed, so both coarse end
        points are interpolated. The open chasing game keeps only the last point (it has no
        successor), so the last end is interpolated and the first one is cut like a corner.

    Returns
    -------
    P : (2n, n) csr_array
        Rows sum to 1 (affine). Fine points = ``P @ coarse``.

    Examples
    --------
    >>> P = subdivision_matrix(8, iterations=1)          # Eq. 20 at ω = 1/4
    >>> P.shape, sorted(P.toarray()[2][P.toarray()[2] > 0].tolist())
    ((16, 8), [0.0625, 0.1875, 0.75])
    """
    n = _check_n(n, 2, "coarse points")
    iterations = check_int(iterations, "iterations", 0)
    averaging = _check_averaging(averaging)
    w = _check_omega(omega)
    closed = check_flag(closed, "closed")
    order = _check_order(order)
    P = _duplication(n)
    if iterations == 0:
        return P
    if averaging == "fairing":
        A = fairing_matrix(2 * n, w, closed, order)
    else:
        A = chasing_game_matrix(2 * n, closed)
    return repeated_product(A, iterations, P)


def _chase(X, iterations, closed):
    """Chasing game, in place on a fresh (m, k) array: x_i ← (x_i + x_{i+1})/2."""
    for _ in range(iterations):
        last = X[-1].copy()
        first = X[0].copy()
        X[:-1] += X[1:]  # reads X[i+1] before it is overwritten: numpy handles the overlap
        X[:-1] *= 0.5
        if closed:
            X[-1] = 0.5 * (last + first)
    return X


def subdivide(points, levels=1, iterations=1, averaging="fairing", omega=0.25, closed=True, order="12"):
    """Subdivide a curve ``levels`` times with "duplicate + ``iterations`` averaging steps".

    Each level equals ``subdivision_matrix(n, iterations, averaging, omega, closed, order) @ points``
    (to rounding), but is applied by slicing. Figure 8 is ``subdivide(x, levels=3, iterations=3)``;
    Figure 14 (the local effect of one step) is ``subdivide(x, levels=1, iterations=1)``.

    Parameters
    ----------
    points : (n, d) or (n,) array_like
        ``n >= 2`` finite coarse points.
    levels : int
        Number of subdivision levels, ``>= 0``; the result has ``n · 2**levels`` points.
    iterations, averaging, omega, closed, order
        As in :func:`subdivision_matrix`.

    Returns
    -------
    fine : (n · 2**levels, d) or (n · 2**levels,) ndarray

    Raises
    ------
    ParameterError
        If the result overflowed: values near the float64 limit (beyond ``SAFE_MAGNITUDE`` =
        1e300), whose sums of neighbours pass 1.8e308.

    Examples
    --------
    >>> import numpy as np
    >>> square = np.array([[0.0, 0], [1, 0], [1, 1], [0, 1]])
    >>> subdivide(square, levels=3, iterations=3).shape   # Figure 8
    (32, 2)
    """
    levels = check_int(levels, "levels", 0)
    iterations = check_int(iterations, "iterations", 0)
    averaging = _check_averaging(averaging)
    w = _check_omega(omega)
    closed = check_flag(closed, "closed")
    order = _check_order(order)
    X, squeeze = _as_points(points, 2)
    check_output_size(X.size * 2.0 ** levels, f"subdivide(levels={levels}) of {X.shape[0]} points", 24)

    def run():
        Y = X.copy() if levels == 0 else X  # never hand back (a view of) the caller's buffer
        for _ in range(levels):
            Y = np.repeat(Y, 2, axis=0)
            if averaging == "fairing":
                Y = _apply(Y, w, iterations, closed, order, inverse=False)
            else:
                Y = _chase(Y, iterations, closed)
        return Y

    # both averagings add two neighbours before halving or weighting them: near 1e308 that overflows
    return _finish(finite_result("subdivide", run, X), squeeze)
