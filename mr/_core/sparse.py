"""Sparse assembly and CSR row access, written once for the whole package.

Operators are ``scipy.sparse.csr_array`` built from concatenated triplets (duplicates sum);
incremental updates touch a few rows of a CSR matrix through its ``indptr``/``indices``/``data``
arrays only, so their cost follows the rows, never the matrix.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np
import scipy.sparse as sp

try:  # scipy's CSR kernels: the × dense product and the row gather (what its ``@`` and ``M[rows]``
    # run after checking and converting operands)
    from scipy.sparse._sparsetools import csr_matvecs as _csr_matvecs, csr_row_index as _csr_row_index
    from scipy.sparse._sparsetools import csr_sort_indices as _csr_sort_indices
except ImportError:  # pragma: no cover - a scipy that moved them: products and gathers take the public path
    _csr_matvecs = _csr_row_index = _csr_sort_indices = None


def csr_from_triplets(rows, cols, vals, shape, *, keep_zeros: bool = False) -> sp.csr_array:
    """CSR matrix from COO triplets: duplicates summed, indices sorted, zeros dropped.

    Parameters
    ----------
    rows, cols, vals : array_like or sequence of array_like
        Triplets; a list/tuple of arrays is concatenated first.
    shape : (int, int)
    keep_zeros : bool
        Keep explicit zeros (a structural pattern, e.g. a stencil whose weight vanishes for
        one parameter value but not for others).

    Returns
    -------
    csr_array of float64, canonical (sorted indices, no duplicates).

    Examples
    --------
    >>> A = csr_from_triplets([0, 0, 1], [1, 1, 0], [1.0, 2.0, 0.5], (2, 2))
    >>> A.toarray().tolist()
    [[0.0, 3.0], [0.5, 0.0]]
    """
    if isinstance(rows, (list, tuple)):
        rows, cols, vals = (np.concatenate([np.asarray(a).ravel() for a in x]) if len(x) else np.zeros(0)
                            for x in (rows, cols, vals))
    rows = np.asarray(rows, dtype=np.int64).ravel()
    cols = np.asarray(cols, dtype=np.int64).ravel()
    vals = np.asarray(vals, dtype=np.float64).ravel()
    if not keep_zeros:
        keep = vals != 0
        rows, cols, vals = rows[keep], cols[keep], vals[keep]
    M = sp.coo_array((vals, (rows, cols)), shape=shape).tocsr()  # tocsr sums duplicates
    M.sort_indices()
    if not keep_zeros:
        M.eliminate_zeros()  # duplicates that cancel
    return M


def symmetric_from_edges(edges, n: int, weights=None, dtype=np.float64) -> sp.csr_array:
    """(n, n) symmetric matrix with ``weights[e]`` at (i, j) and (j, i) of every edge (i, j).

    Parameters
    ----------
    edges : (k, 2) int
        Undirected edges, each listed once.
    n : int
        Number of vertices.
    weights : (k,) float, optional
        Edge weights (default 1).
    dtype : numpy dtype

    Examples
    --------
    >>> symmetric_from_edges([[0, 1], [1, 2]], 3).toarray().astype(int).tolist()
    [[0, 1, 0], [1, 0, 1], [0, 1, 0]]
    """
    e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    w = np.ones(e.shape[0], dtype) if weights is None else np.asarray(weights, dtype)
    rows = np.concatenate([e[:, 0], e[:, 1]])
    cols = np.concatenate([e[:, 1], e[:, 0]])
    return sp.csr_array((np.concatenate([w, w]), (rows, cols)), shape=(n, n))


def group_rows(keys: np.ndarray, n: int, data=None) -> sp.csr_array:
    """(n, m) CSR whose row v holds, in increasing order, the positions i with ``keys[i] == v``:
    ``np.argsort(keys, kind="stable")`` as its indices, the group boundaries as its indptr.

    One counting sort: the CSR conversion of a CSC with one entry per column (35 ms for 1.2M
    keys against 150 ms for the stable argsort).

    Parameters
    ----------
    keys : (m,) int
        Values in ``0 .. n-1``.
    n : int
    data : (m,) array, optional
        Values carried along (default: int8 ones).

    Examples
    --------
    >>> g = group_rows(np.array([2, 0, 2, 1]), 3)
    >>> g.indices.tolist(), g.indptr.tolist()
    ([1, 3, 0, 2], [0, 1, 2, 4])
    """
    m = keys.size
    idx = np.int32 if max(m, n) < 2**31 - 1 else np.int64
    if data is None:
        data = np.ones(m, np.int8)
    return sp.csc_array((data, keys.astype(idx, copy=False), np.arange(m + 1, dtype=idx)), shape=(n, m)).tocsr()


def segment_positions(indptr: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Positions ``indptr[r] .. indptr[r+1]-1`` of every row in ``rows``, concatenated.

    The gather behind every row-subset operation on CSR arrays (and on any flat-with-offsets
    layout, such as a mesh's face corners); work proportional to the output.

    Examples
    --------
    >>> segment_positions(np.array([0, 2, 3, 6]), np.array([2, 0])).tolist()
    [3, 4, 5, 0, 1]
    """
    rows = np.asarray(rows)
    # intp positions: every gather through them is faster than through narrower ones
    starts = indptr.take(rows).astype(np.intp, copy=False)
    lens = indptr.take(rows + 1).astype(np.intp, copy=False)
    lens -= starts
    ends = lens.cumsum()
    total = int(ends[-1]) if ends.size else 0
    if total == 0:
        return np.zeros(0, np.int64)
    # run r starts at starts[r]; within a run positions go up by one
    starts += lens
    starts -= ends
    shift = starts.repeat(lens)
    shift += np.arange(total, dtype=shift.dtype)
    return shift


def scatter_add_rows(idx: np.ndarray, W: np.ndarray, size: int) -> np.ndarray:
    """(size, d) sums of the rows of ``W`` (m, d) grouped by ``idx`` (one flat bincount, as
    fast as d column bincounts without strided copies)."""
    d = W.shape[1]
    flat = (idx.astype(np.int64)[:, None] * d + np.arange(d)).reshape(-1)
    return np.bincount(flat, weights=W.reshape(-1), minlength=size * d).reshape(size, d)


def repeated_product(A, k: int, B, *, keep_zeros: bool = False) -> sp.csr_array:
    """``A^k @ B`` as a canonical csr_array (k left products, never a matrix power of A alone).

    The one place where an operator applied ``k`` times (fairing iterations, averaging steps of
    a subdivision) is multiplied out; canonical means duplicates summed and indices sorted.

    Parameters
    ----------
    A : (n, n) sparse
    k : int
        Number of applications, ``>= 0`` (0 returns ``B``).
    B : (n, m) sparse
    keep_zeros : bool
        Keep explicit zeros (the structural pattern) instead of dropping them.

    Examples
    --------
    >>> import scipy.sparse as sp
    >>> A = sp.csr_array([[0.5, 0.5], [0.0, 1.0]])
    >>> repeated_product(A, 2, sp.eye_array(2, format="csr")).toarray().tolist()
    [[0.25, 0.75], [0.0, 1.0]]
    """
    M = B
    for _ in range(k):
        M = A @ M
    M = sp.csr_array(M)
    M.sum_duplicates()
    if not keep_zeros:
        M.eliminate_zeros()
    M.sort_indices()
    return M


# above this part of the range a byte mask and one scan beat sorting the candidates (the
# candidates of one edit are clustered, so the mask's scatter stays in cache; a hash set never wins)
MASK_FRACTION = 1 / 16


class RowSet:
    """Deduplicates row ids of a range ``0..n-1`` without hashing: by sorting the candidates,
    or, when they cover a large part of the range, with a scratch byte mask.

    Examples
    --------
    >>> RowSet(10).unique(np.array([7, 2, 7, 3, 2])).tolist()
    [2, 3, 7]
    """

    def __init__(self, n: int):
        self.n = n
        self._mask = None  # made on first use: most row sets never need it

    def unique(self, cand: np.ndarray) -> np.ndarray:
        """Sorted unique values of ``cand`` (ints in range), in time ∝ ``cand.size``
        (times log of it) and never more than one scan of the range.

        Examples
        --------
        >>> RowSet(5).unique(np.array([4, 4, 0])).tolist()
        [0, 4]
        """
        if cand.size == 0:
            return np.zeros(0, np.int64)
        if cand.size > MASK_FRACTION * self.n:
            if self._mask is None:
                self._mask = np.zeros(self.n, bool)
            self._mask[cand.astype(np.intp, copy=False)] = True  # intp: 2.4x faster than int32
            u = np.flatnonzero(self._mask)
            self._mask[u] = False
            return u
        s = np.sort(cand)
        keep = np.empty(s.size, bool)
        keep[0] = True
        np.not_equal(s[1:], s[:-1], out=keep[1:])
        return s[keep].astype(np.int64)


class LastCall:
    """The result of a function of an int array, remembered for the last argument.

    A drag in the viewer edits the same vertices at every mouse move, so every level of the
    editor is asked for the same rows again and again; the row sets and the slices they select
    depend on the topology only and are kept for the last set (a comparison costs O(k)).

    Examples
    --------
    >>> memo = LastCall()
    >>> memo.get(np.array([1, 2]), lambda: "made")
    'made'
    >>> memo.get(np.array([1, 2]), lambda: "made again")
    'made'
    """

    def __init__(self):
        self._key = None
        self._value = None

    def get(self, key: np.ndarray, make):
        """``make()``, or its result for the previous ``key`` if ``key`` has the same values."""
        if self._key is not None and self._key.shape == key.shape and np.array_equal(self._key, key):
            return self._value
        self._value = make()
        self._key = np.array(key, copy=True)
        return self._value


class SparseRows:
    """A CSR matrix with the pattern of its transpose, for row-subset products.

    Examples
    --------
    >>> M = SparseRows(csr_from_triplets([0, 1, 2], [0, 0, 1], [1.0, 2.0, 3.0], (3, 2)))
    >>> M.rows_of_columns(np.array([0])).tolist()
    [0, 1]
    """

    def __init__(self, M):
        M = sp.csr_array(M)
        M.sort_indices()
        self.M = M
        self.rows = RowSet(M.shape[0])

    @cached_property
    def pattern(self):
        """The transpose's pattern only (bool data): which rows read a column (made on first use)."""
        M = self.M
        return sp.csc_array(sp.csr_array((np.ones(M.nnz, bool), M.indices, M.indptr), shape=M.shape))

    @property
    def shape(self):
        return self.M.shape

    def rows_of_columns(self, cols: np.ndarray) -> np.ndarray:
        """Sorted rows with a non-zero in any of ``cols``."""
        return self.rows.unique(slice_indices(self.pattern, cols))

    def product(self, rows: np.ndarray, X: np.ndarray) -> np.ndarray:
        """``M[rows] @ X`` (bit-identical to those rows of the full product)."""
        return row_product(self.M, rows, X)

    def rows_matrix(self, rows: np.ndarray) -> CsrRows:
        """``M[rows]`` (its slices in order: products with it are bit-identical to those rows
        of the full product)."""
        return row_slices(self.M, rows)


def sort_row_range(indptr, indices, data, a: int, b: int) -> None:
    """Sort the columns of rows ``a .. b-1`` of the CSR arrays in place, their values with them
    (scipy's per-row sort, on those rows only: two threads can sort two ranges).

    Parameters
    ----------
    indptr : (n + 1,) int array
    indices, data : (nnz,) arrays
        Sorted in place within each of the rows.
    a, b : int
        The rows, ``0 <= a <= b <= n``.

    Examples
    --------
    >>> indptr, indices, data = np.array([0, 2, 4]), np.array([1, 0, 3, 2]), np.array([1.0, 2.0, 3.0, 4.0])
    >>> sort_row_range(indptr, indices, data, 1, 2)
    >>> indices.tolist(), data.tolist()
    ([1, 0, 2, 3], [1.0, 2.0, 4.0, 3.0])
    """
    n = len(indptr) - 1
    if not 0 <= a <= b <= n:  # (the kernel trusts its row count: rows beyond would corrupt memory)
        raise ValueError(f"rows {a} .. {b - 1} are not within the matrix's {n} rows")
    if b == a:
        return
    ptr = indptr[a:b + 1]
    if _csr_sort_indices is not None and ptr.dtype == indices.dtype and indices.dtype in (np.int32, np.int64):
        _csr_sort_indices(b - a, ptr, indices, data)  # (the kernel reads the absolute offsets in ptr)
        return
    # the public sort, on a copy (a scipy without the kernel, or index arrays of two types)
    s, e = int(ptr[0]), int(ptr[-1])
    part = sp.csr_array((data[s:e].copy(), indices[s:e].copy(), ptr - s), shape=(b - a, int(indices[s:e].max(initial=0)) + 1))
    part.sort_indices()
    indices[s:e], data[s:e] = part.indices, part.data


def slice_indices(M, rows: np.ndarray) -> np.ndarray:
    """The stored indices of the compressed slices ``rows`` of a CSR (CSC) matrix, concatenated:
    the columns (rows) those rows (columns) touch, with repeats.

    Examples
    --------
    >>> M = csr_from_triplets([0, 1, 1], [2, 0, 1], [1.0, 1.0, 1.0], (2, 3))
    >>> slice_indices(M, np.array([1])).tolist()
    [0, 1]
    """
    # the indices only: scipy's slicing would copy the values too
    return M.indices.take(segment_positions(M.indptr, rows))


def row_product(M, rows, X) -> np.ndarray:
    """``M[rows] @ X`` for a CSR ``M``: the rows' slices copied in order (:func:`row_slices`),
    so the product adds the same terms in the same order as the full product (bit-identical
    rows); work ∝ their non-zeros.

    Examples
    --------
    >>> M = csr_from_triplets([0, 1, 1], [0, 0, 1], [1.0, 2.0, 3.0], (2, 2))
    >>> row_product(M, np.array([1]), np.ones((2, 1))).tolist()
    [[5.0]]
    """
    return row_slices(M, rows) @ X


def row_slices(M, rows: np.ndarray) -> CsrRows:
    """``M[rows]`` for a CSR ``M``, by scipy's row-gather kernel.

    ``M[rows]`` runs the same kernel after index checks, conversions and a sparse array's
    construction that cost as much as the gather itself: called directly it is 1.6–2× faster
    at every size (100 to 65k rows of a Catmull–Clark matrix), and faster than numpy gathers
    of the slices. The kernel reads unchecked, so the ids are checked here (one pass over them).

    Examples
    --------
    >>> M = csr_from_triplets([0, 1, 1], [0, 0, 1], [1.0, 2.0, 3.0], (2, 2))
    >>> row_slices(M, np.array([1])).tocsr().toarray().tolist()
    [[2.0, 3.0]]
    """
    ptr, idx = M.indptr, M.indices
    rows = np.asarray(rows)
    if _csr_row_index is None or ptr.dtype != idx.dtype or idx.dtype not in (np.int32, np.int64):
        sub = M[rows]
        return CsrRows(sub.indptr, sub.indices, sub.data, sub.shape)
    if rows.dtype.kind not in "iu":
        raise IndexError(f"row ids must be integers, got dtype {rows.dtype}")
    if rows.size and (rows.min() < 0 or rows.max() >= M.shape[0]):
        raise IndexError(f"row ids must be in 0..{M.shape[0] - 1}, got {int(rows.min())}..{int(rows.max())}")
    rows = rows.astype(idx.dtype, copy=False)
    lens = ptr.take(rows + 1)
    lens -= ptr.take(rows)
    sub_ptr = np.zeros(rows.size + 1, idx.dtype)
    lens.cumsum(out=sub_ptr[1:])
    nnz = int(sub_ptr[-1])
    indices, data = np.empty(nnz, idx.dtype), np.empty(nnz, M.data.dtype)
    _csr_row_index(rows.size, rows, ptr, idx, M.data, indices, data)
    return CsrRows(sub_ptr, indices, data, (rows.size, M.shape[1]))


class CsrRows:
    """A CSR matrix held as its three arrays, for products with dense blocks.

    ``A @ X`` runs the kernel that scipy's own CSR × dense product runs, so it adds the same
    terms in the same order (rows taken from a matrix give the bits of those rows of its full
    product), without making a scipy sparse array: the constructor's checks cost about 45 µs,
    a third of a product of 700 rows of positions, and an edit of the editor makes five.

    Parameters
    ----------
    indptr : (k + 1,) int
    indices, data : (nnz,) arrays
        Column indices (sorted in each row, within ``0 .. n_cols - 1``) and values.
    shape : (int, int)
        ``(k, n_cols)``.

    Examples
    --------
    >>> A = CsrRows(np.array([0, 1, 3]), np.array([0, 0, 1]), np.array([1.0, 2.0, 3.0]), (2, 2))
    >>> (A @ np.ones((2, 1))).tolist()
    [[1.0], [5.0]]
    """

    __slots__ = ("indptr", "indices", "data", "shape")
    # what :func:`mr._core.parallel.product` reads of a CSR matrix, to split its products by rows
    format, ndim = "csr", 2

    def __init__(self, indptr, indices, data, shape):
        self.indptr, self.indices, self.data = indptr, indices, data
        self.shape = (int(shape[0]), int(shape[1]))

    @property
    def nnz(self) -> int:
        return int(self.indptr[-1]) if self.shape[0] else 0

    @property
    def dtype(self):
        return self.data.dtype

    def tocsr(self) -> sp.csr_array:
        """The same matrix as a scipy CSR array (sharing the arrays)."""
        return sp.csr_array((self.data, self.indices, self.indptr), shape=self.shape, copy=False)

    def __matmul__(self, X):
        return csr_times(self.indptr, self.indices, self.data, self.shape, X)


def csr_times(indptr, indices, data, shape, X, out=None, *, add: bool = False) -> np.ndarray:
    """``A @ X`` for the CSR matrix ``A = (data, indices, indptr)`` of ``shape`` and a dense
    ``X``: the bits of scipy's product.

    float64 operands with a 2-D ``X`` go straight to scipy's CSR × dense kernel (the
    ``csr_matvecs`` its ``@`` calls for (n, d) blocks after its checks, which this function
    repeats), writing into ``out`` without a copy; anything else, and an ``out`` that may
    overlap ``X``, goes through the public product.

    Parameters
    ----------
    indptr, indices, data : arrays of a valid CSR matrix
    shape : (int, int)
        ``(k, n_cols)``.
    X : (n_cols,) or (n_cols, d) array
    out : (k,) or (k, d) float64 array, optional
        Where to write the product (one overlapping ``X`` is written after the product).
    add : bool, default False
        Add the product to ``out`` instead (scipy's kernel adds every row's terms to its
        start value in order: ``out`` needs no zeroing and no temporary holds the product).

    Returns
    -------
    (k,) or (k, d) ndarray
        ``out`` if given.

    Examples
    --------
    >>> csr_times(np.array([0, 2]), np.array([0, 1]), np.array([1.0, 2.0]), (1, 2), np.eye(2)).tolist()
    [[1.0, 2.0]]
    """
    X = np.asarray(X)
    k, n_cols = shape
    if X.shape[:1] != (n_cols,):
        raise ValueError(f"dimension mismatch: a ({k}, {n_cols}) matrix times an array of shape {X.shape}")
    if out is not None and out.shape != (k,) + X.shape[1:]:
        raise ValueError(f"output of shape {out.shape} for a product of shape {(k,) + X.shape[1:]}")
    # the checks of scipy's constructor that the kernel, which reads the arrays unchecked, needs
    if (indptr.shape != (k + 1,) or indices.shape != data.shape or indices.ndim != 1
            or (k and (indptr[0] != 0 or indptr[-1] > indices.size))):
        raise ValueError(f"not a CSR matrix of shape {shape}: indptr of shape {indptr.shape} "
                         f"(from {indptr[:1].tolist()} to {indptr[-1:].tolist()}), {indices.size} indices, "
                         f"{data.size} values")
    fast = (_csr_matvecs is not None and X.ndim == 2 and X.dtype == np.float64 and data.dtype == np.float64
            and (out is None or (out.dtype == np.float64 and out.flags.c_contiguous
                                 and not np.may_share_memory(out, X))))
    if add and out is None:
        raise ValueError("add=True needs an out to add to")
    if not fast:
        return into(out, CsrRows(indptr, indices, data, shape).tocsr() @ X, add=add)
    X = np.ascontiguousarray(X)  # (as scipy's product does)
    if out is None:
        out = np.zeros((k, X.shape[1]))
    elif not add:
        out[...] = 0.0  # the kernel adds into its output
    _csr_matvecs(k, n_cols, X.shape[1], indptr, indices, data, X.reshape(-1), out.reshape(-1))
    return out


def row_range_product(M, a: int, b: int, X, out=None, *, add: bool = False) -> np.ndarray:
    """Rows ``a .. b-1`` of ``M @ X`` for a CSR ``M``, from views of its arrays (nothing is
    copied): the bits of those rows of the whole product.

    Examples
    --------
    >>> M = csr_from_triplets([0, 1, 2], [0, 1, 1], [1.0, 2.0, 3.0], (3, 2))
    >>> row_range_product(M, 1, 3, np.ones((2, 1))).tolist()
    [[2.0], [3.0]]
    """
    ptr = M.indptr
    s, e = int(ptr[a]), int(ptr[b])
    return csr_times(ptr[a:b + 1] - s, M.indices[s:e], M.data[s:e], (b - a, M.shape[1]), X, out, add=add)


def into(out, result, *, add: bool = False):
    """``result``, or ``out`` with ``result`` written (``add``: added) into it if given (the
    ``out=`` and ``add=`` of the products).

    Examples
    --------
    >>> into(None, 3), into(np.zeros(2), np.ones(2)).tolist(), into(np.ones(2), np.ones(2), add=True).tolist()
    (3, [1.0, 1.0], [2.0, 2.0])
    """
    if out is None:
        return result
    if add:
        out += result
    else:
        out[...] = result
    return out
