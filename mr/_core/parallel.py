"""Whole-mesh passes split over the machine's cores: row blocks and CSR row ranges.

numpy's ufuncs and gathers and scipy's CSR products release the GIL inside their loops, so
threads running them on disjoint row ranges run at the same time. Every row is computed by the
same operations in the same order whichever thread computes it, so a split pass gives the
serial pass's bits (tests compare them). Small inputs run serially: below a few tens of
thousands of rows a block's Python overhead, spent holding the GIL, outweighs its loops
(measured on 1.2M detail frames, 2 cores: 8,192-row blocks on two threads are no faster than
one thread, 32,768-row blocks 1.6x faster).

``MR_THREADS`` sets the number of threads (default: the cores this process may run on;
``MR_THREADS=1`` runs everything serially).
"""

from __future__ import annotations

import concurrent.futures
import contextvars
import os
import queue
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import scipy.sparse as sp

from ..errors import ParameterError
from .rows import BLOCK_ROWS, row_blocks
from .sparse import csr_times, into, row_range_product

__all__ = ["threads", "for_blocks", "for_parts", "product", "start", "ahead", "PARALLEL_ROWS", "PARALLEL_NNZ"]

# rows per block when blocks run on several threads (see the module docstring)
PARALLEL_ROWS = 32768
# non-zeros of a CSR matrix from which its products are split by rows, each range written
# straight into its rows of the result by scipy's kernel (a 500k-non-zero product of (n, 3)
# positions takes about 2.5 ms; 1.2M rows on 2 cores: 1.15x at one non-zero a row, 1.24x at
# 2, 1.41x at 4, 1.58x at 9)
PARALLEL_NNZ = 500_000

_pool: ThreadPoolExecutor | None = None
_pool_size = 0
_lock = threading.Lock()
_worker = threading.local()  # set in pool threads: a pass inside a pass runs serially


def threads() -> int:
    """Threads whole-mesh passes may use: ``MR_THREADS`` if set, else the usable cores.

    Examples
    --------
    >>> threads() >= 1
    True
    """
    value = os.environ.get("MR_THREADS", "").strip()
    if value:
        try:
            n = int(value)
        except ValueError:
            n = 0
        if n < 1:
            raise ParameterError(f"MR_THREADS must be a positive integer, got {value!r}")
        return n
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # (not on every platform)
        return os.cpu_count() or 1


def _executor(n: int) -> ThreadPoolExecutor:
    global _pool, _pool_size
    with _lock:
        if _pool is None or _pool_size != n:
            if _pool is not None:
                _pool.shutdown(wait=False)
            _pool = ThreadPoolExecutor(n, thread_name_prefix="mr", initializer=_mark_worker)
            _pool_size = n
        return _pool


def _mark_worker():
    _worker.inside = True


def _forget_pool():
    """In a forked child the parent's pool threads do not exist: start a new pool on demand."""
    global _pool, _pool_size, _lock
    _pool, _pool_size, _lock = None, 0, threading.Lock()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_pool)


def _serial() -> bool:
    return threads() == 1 or getattr(_worker, "inside", False)


def _submit(fn):
    """``fn`` on the pool, run in a copy of the caller's context (numpy's ``errstate`` lives
    there); None when the pool takes no more work (interpreter shutdown): run it here."""
    try:
        return _executor(threads()).submit(contextvars.copy_context().run, fn)
    except RuntimeError:
        return None


def _run(tasks) -> list:
    """Run the callables ``tasks``, on the pool and this thread; their results in order.

    This thread runs the first task and then every task no pool thread has started (the pool
    may be busy with :func:`start` jobs), so a pass never waits for a free thread. If a task
    raises, the others are cancelled or waited for before the exception propagates: nothing
    writes into the caller's arrays after it."""
    if len(tasks) <= 1 or _serial():
        return [task() for task in tasks]
    futures = [_submit(task) for task in tasks[1:]]
    try:
        results = [tasks[0]()]
        for task, f in zip(tasks[1:], futures):
            results.append(task() if f is None or f.cancel() else f.result())
    except BaseException:
        started = [f for f in futures if f is not None and not f.cancel()]
        concurrent.futures.wait(started)
        raise
    return results


def _outcome(fn):
    """``(value, None)`` or ``(None, exception)`` of calling ``fn``."""
    try:
        return fn(), None
    except Exception as exc:  # (raised by the job's result(), where a threaded job's would be)
        return None, exc


class _Job:
    """A job of :func:`start`. On the pool, :meth:`result` runs it on the caller's thread if no
    pool thread has started it (so a pool thread waiting for a job never waits for a free
    thread); with one thread it runs at once. It runs once: its outcome (value or exception,
    raised by :meth:`result`) is kept, and its callable, with what it holds, dropped as soon as
    it runs."""

    def __init__(self, fn, *, now: bool = False):
        self._fn = fn
        self._lock = threading.Lock()
        self._kept = None
        self._future = None
        if now:
            self._kept = _outcome(self._work)
        else:
            self._future = _submit(self._work)

    def _work(self):
        fn, self._fn = self._fn, None
        return fn()

    def result(self):
        with self._lock:
            if self._kept is None:
                if self._future is None or self._future.cancel():
                    self._kept = _outcome(self._work)
                else:
                    self._kept = _outcome(self._future.result)
                self._future = None
        value, error = self._kept
        if error is not None:
            raise error
        return value

    def abandon(self):
        """Cancel the job if it has not started, else wait for it; its outcome is dropped."""
        with self._lock:
            if self._kept is None and self._future is not None and not self._future.cancel():
                concurrent.futures.wait([self._future])
            self._fn = None


def start(fn):
    """Run ``fn()`` on a pool thread while the caller goes on; ``.result()`` waits for it
    (and raises its exception), ``.abandon()`` cancels or waits for it without its outcome.

    With one thread ``fn`` runs at once. Its whole-mesh passes run serially on its thread,
    leaving the other threads to the caller.

    Examples
    --------
    >>> job = start(lambda: 6 * 7)
    >>> job.result()
    42
    """
    return _Job(fn, now=threads() == 1)


def for_blocks(k: int, fn) -> None:
    """Call ``fn(sl)`` for consecutive slices ``sl`` covering ``range(k)``.

    ``fn`` must write only its own rows: the slices run on several threads when ``k`` is large
    (:data:`PARALLEL_ROWS` rows each), else in order on this thread (:data:`BLOCK_ROWS` rows).

    Parameters
    ----------
    k : int
        Number of rows.
    fn : callable
        Called once per slice; its return value is ignored.

    Examples
    --------
    >>> out = np.zeros(100_000)
    >>> def square(sl):
    ...     out[sl] = np.arange(sl.start, sl.stop) ** 2.0
    >>> for_blocks(out.size, square)
    >>> bool(np.array_equal(out, np.arange(100_000) ** 2.0))
    True
    """
    if k < 2 * PARALLEL_ROWS or _serial():
        for sl in row_blocks(k, BLOCK_ROWS):
            fn(sl)
        return
    _run([lambda sl=sl: fn(sl) for sl in row_blocks(k, PARALLEL_ROWS)])


def for_parts(k: int, fn, align: int = 1) -> None:
    """Call ``fn(sl)`` for one consecutive slice of ``range(k)`` per thread (one slice when
    ``k`` is small, below ``2 * PARALLEL_ROWS``), every slice but the last a multiple of
    ``align`` rows long: for streaming passes that want few, large pieces (a bounding box of
    1.2M rows: 3.2 ms in two halves, 6.2 in :func:`for_blocks`' blocks, 4.7 in one piece).

    Examples
    --------
    >>> seen = []
    >>> for_parts(10, lambda sl: seen.append((sl.start, sl.stop)))
    >>> seen
    [(0, 10)]
    """
    n = 1 if k < 2 * PARALLEL_ROWS or _serial() else threads()
    step = -(-k // n)
    step = -(-step // align) * align
    cuts = list(range(0, k, step)) + [k]
    _run([lambda a=a, b=b: fn(slice(a, b)) for a, b in zip(cuts[:-1], cuts[1:])])


def _row_ranges(M, parts: int) -> list:
    """``parts`` consecutive row ranges of CSR ``M`` with about equal non-zeros each."""
    cuts = np.searchsorted(M.indptr, np.linspace(0, M.nnz, parts + 1)[1:-1])
    bounds = np.unique(np.concatenate([[0], cuts, [M.shape[0]]]))
    return list(zip(bounds[:-1].tolist(), bounds[1:].tolist()))


def product(M, X: np.ndarray, out: np.ndarray | None = None, *, add: bool = False) -> np.ndarray:
    """``M @ X`` for a CSR matrix ``M`` and a dense ``X`` (n_cols,) or (n_cols, d), split by
    rows over the threads when ``M`` is large; the same bits as ``M @ X``.

    Parameters
    ----------
    M : scipy.sparse CSR array or matrix, or :class:`~mr._core.sparse.CsrRows`, (n, n_cols)
    X : (n_cols,) or (n_cols, d) array
    out : (n,) or (n, d) float64 array, optional
        Where to write the product (one overlapping ``X`` is written after the product).
    add : bool, default False
        ``out += M @ X`` without a temporary (:func:`~mr._core.sparse.csr_times`); the bits
        of the kernel adding every row's terms to ``out``'s value in order.

    Returns
    -------
    (n,) or (n, d) ndarray
        ``out`` if given.

    Examples
    --------
    >>> M = sp.random_array((300_000, 1000), density=0.004, format="csr", rng=0)
    >>> X = np.random.default_rng(1).standard_normal((1000, 3))
    >>> bool(np.array_equal(product(M, X), M @ X))
    True
    """
    if add and out is None:
        raise ValueError("add=True needs an out to add to")
    n = threads()
    if (M.format != "csr" or M.ndim != 2 or type(X) is not np.ndarray or X.ndim != 2
            or M.dtype != np.float64 or X.dtype != np.float64):  # (scipy picks other types' result type)
        return into(out, M @ X, add=add)
    split = (M.nnz >= PARALLEL_NNZ and not _serial() and X.shape[0] == M.shape[1]
             and (out is None or (out.shape == (M.shape[0], X.shape[1]) and not np.may_share_memory(out, X))))
    if not split:  # (csr_times names a shape that does not fit, and writes an overlapping out after the product)
        return csr_times(M.indptr, M.indices, M.data, M.shape, X, out, add=add)
    X = np.ascontiguousarray(X)  # (as scipy's product would; once, not once a range)
    if out is None:
        out = np.empty((M.shape[0],) + X.shape[1:])
    # each range straight into its rows of ``out`` (views of M's arrays, no sparse array made)
    _run([lambda a=a, b=b: row_range_product(M, a, b, X, out[a:b], add=add) for a, b in _row_ranges(M, n)])
    return out


def ahead(items):
    """Iterate over ``items`` with their production running ahead on a pool thread.

    The items are made in order by one pool thread while the caller consumes them; with one
    thread they are made lazily on the caller's. The producer has finished when the iteration
    ends, even if the caller stops early, so it never outlives its consumer's use of shared
    state.

    Examples
    --------
    >>> list(ahead(x * x for x in range(4)))
    [0, 1, 4, 9]
    """
    if _serial():
        yield from items
        return
    made = queue.SimpleQueue()
    stop = threading.Event()

    def produce():
        try:
            for item in items:
                made.put((True, item))
                if stop.is_set():
                    break
            made.put((False, None))
        except BaseException as exc:  # (handed to the consumer)
            made.put((None, exc))

    job = _submit(produce)
    if job is None:  # (the pool takes no more work: make the items here)
        produce()
    try:
        while True:
            try:
                ok, item = made.get(timeout=0.01)
            except queue.Empty:
                if job is not None and job.cancel():  # no pool thread took the producer: make the items here
                    produce()
                continue
            if ok is None:
                raise item
            if not ok:
                return
            yield item
    finally:
        stop.set()
        if job is not None and not job.cancelled():
            job.result()
