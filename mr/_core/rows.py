"""Row gathers and scatters of (n, d) arrays, the inner loop of every incremental update.

``X[rows]`` on a 2-D array goes through numpy's general fancy indexing, which handles one
element at a time; ``np.take(X, rows, axis=0)`` copies whole rows and is 2–2.5× faster on a
million (n, 3) rows, and a scatter through a one-item-per-row view of the rows (``np.put``) is
2–3× faster than ``X[rows] = V``. Both give the same bits (they are copies).
"""

from __future__ import annotations

import numpy as np

__all__ = ["take_rows", "put_rows", "row_items", "row_blocks", "BLOCK_ROWS"]


def take_rows(A: np.ndarray, rows) -> np.ndarray:
    """``A[rows]`` for an (n, d) (or (n,)) array, as a new array.

    Examples
    --------
    >>> take_rows(np.arange(6.0).reshape(3, 2), np.array([2, 0])).tolist()
    [[4.0, 5.0], [0.0, 1.0]]
    """
    # the method: np.take's Python wrapper costs as much as a small take; intp indices: numpy
    # casts narrower ones element by element inside the gather (a 1.3x slower take)
    return A.take(np.asarray(rows).astype(np.intp, copy=False), axis=0)


_ROW_DTYPES: dict = {}  # opaque row dtypes by width: making one costs more than the view itself


def row_items(A: np.ndarray):
    """A 1-D view of C-contiguous ``A`` with one opaque item per row (None if not possible):
    rows compared, sorted or looked up as single values.

    Examples
    --------
    >>> A = np.array([[1, 2], [3, 4], [1, 2]])
    >>> items = row_items(A)
    >>> items.shape, bool(items[0] == items[2]), bool(items[0] == items[1])
    ((3,), True, False)
    """
    if A.ndim != 2 or not A.flags.c_contiguous:
        return None
    width = A.shape[1] * A.itemsize
    row = _ROW_DTYPES.get(width)
    if row is None:
        row = _ROW_DTYPES[width] = np.dtype((np.void, width))
    return A.view(row).ravel()


def put_rows(A: np.ndarray, rows, values) -> None:
    """``A[rows] = values`` in place (rows without repeats; ``values`` (k, d) or broadcastable).

    Examples
    --------
    >>> A = np.zeros((3, 2))
    >>> put_rows(A, np.array([2]), np.array([[1.0, 2.0]]))
    >>> A.tolist()
    [[0.0, 0.0], [0.0, 0.0], [1.0, 2.0]]
    """
    target = row_items(A)
    values = np.asarray(values)
    if target is not None and values.shape == (len(rows), A.shape[1]) and values.dtype == A.dtype:
        source = row_items(np.ascontiguousarray(values))
        np.put(target, np.asarray(rows).astype(np.intp, copy=False), source)
    else:
        A[rows] = values


# rows per block of a blocked pass: the temporaries of a block stay in the caches, where each
# of the dozens of numpy passes of a frame costs a third of what it costs over a whole level
# (measured on 1.2M rows, 2 cores: 8192 rows per block is the fastest of 1k-32k)
BLOCK_ROWS = 8192


def row_blocks(k: int, size: int = BLOCK_ROWS):
    """Consecutive slices covering ``range(k)``, each at most ``size`` long.

    Examples
    --------
    >>> [(s.start, s.stop) for s in row_blocks(5, 2)]
    [(0, 2), (2, 4), (4, 5)]
    """
    for a in range(0, k, size):
        yield slice(a, min(a + size, k))
