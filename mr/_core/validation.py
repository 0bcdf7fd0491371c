"""Input checks shared by every module (one place decides what a valid argument is).

Strings, complex numbers, object arrays, bools where numbers are meant, wrong shapes and
NaN/inf are refused the same way everywhere, with a :class:`~mr.MeshError` subclass that names
the argument and the offending row, instead of being cast with a warning, truncated or
propagated into a result.
"""

from __future__ import annotations

import numbers

import numpy as np

from ..errors import MeshError, ParameterError


def real_array(values, what: str, *, error=ParameterError, kinds: str = "iuf") -> np.ndarray:
    """``values`` as a float64 array (no copy if already float64), or ``error`` naming ``what``.

    Parameters
    ----------
    values : array_like
    what : str
        Name of the argument, used in the message.
    error : type
        Exception class (a :class:`~mr.MeshError` subclass).
    kinds : str
        Accepted numpy dtype kinds (default: signed, unsigned, float; booleans are flags, not
        coordinates: ``"biuf"`` accepts them where a 0/1 pattern is meant).
    """
    if isinstance(values, (str, bytes)):
        raise error(f"{what} must be real numbers, got a string {values!r:.40}")
    try:
        arr = np.asarray(values)
    except (TypeError, ValueError) as exc:
        raise error(f"{what} must be real numbers: {exc}") from None
    if arr.dtype.kind not in kinds:
        raise error(f"{what} must be real numbers, got an array of dtype {arr.dtype}")
    return arr.astype(np.float64, copy=False)


def all_finite(arr: np.ndarray) -> bool:
    """Whether every value of ``arr`` is finite: one sum (NaN or inf if any value is) and, only
    if that sum is not finite, the element-wise test (the sum of large finite values may
    overflow on its own). Twice the speed of ``np.isfinite(arr).all()``, with no temporary.

    Examples
    --------
    >>> all_finite(np.array([1.0, 2.0])), all_finite(np.array([1e308, 1e308])), all_finite(np.array([0.0, np.nan]))
    (True, True, False)
    """
    with np.errstate(over="ignore", invalid="ignore"):
        if np.isfinite(np.add.reduce(arr, axis=None)):
            return True
    return bool(np.isfinite(arr).all())


def first_nonfinite_row(arr: np.ndarray) -> int | None:
    """Index of the first row of ``arr`` ((n,) or (n, d)) with a NaN or inf, or None."""
    if arr.size == 0:
        return None
    if all_finite(arr):  # flat test first: the per-row reduction is 10x slower
        return None
    fin = np.isfinite(arr)
    bad = ~fin if arr.ndim == 1 else ~fin.reshape(arr.shape[0], -1).all(axis=1)
    return int(np.flatnonzero(bad)[0])


#: Largest input magnitude no linear operator of the package can overflow on: their rows
#: add a handful of terms with weights of a few units before (or after) scaling, so sums of
#: values below this stay far inside float64 (whose largest value is 1.8e308).
SAFE_MAGNITUDE = 1e300


def largest_magnitude(arr: np.ndarray) -> float:
    """``max |arr|`` (0 for an empty array) without an array of absolute values."""
    if arr.size == 0:
        return 0.0
    return float(max(-arr.min(), arr.max()))


OVERFLOW_WHY = "its sums of neighbours pass the largest float64 (1.8e+308)"


def overflow_error(what: str, inputs, why: str = OVERFLOW_WHY) -> ParameterError:
    """The error of a result of finite ``inputs`` (an array or a tuple of arrays) that
    overflowed: it names their largest magnitude and ``why`` (for :func:`finite_result` and
    the fairing inverses)."""
    reach = max(largest_magnitude(x) for x in (inputs if isinstance(inputs, tuple) else (inputs,)))
    return ParameterError(f"{what} overflowed: its input reaches {reach:g} in magnitude, and {why}; scale the input down")


def finite_result(what: str, compute, inputs, why: str = OVERFLOW_WHY):
    """``compute()`` (an array or a tuple of arrays), checked: a ParameterError when it
    overflowed (a NaN or inf in a result of finite ``inputs``, an array or a tuple of arrays),
    naming the inputs' largest magnitude and ``why`` it overflows, instead of inf with a warning.

    Linear operators overflow only on inputs near float64's limit (:data:`SAFE_MAGNITUDE`):
    intermediate sums of neighbours pass 1.8e308 although the exact result may not.

    Examples
    --------
    >>> finite_result("fair", lambda: np.ones(2), np.ones(2)).tolist()
    [1.0, 1.0]
    >>> finite_result("fair", lambda: np.full(2, np.inf), np.full(2, 1e308))
    Traceback (most recent call last):
    ...
    mr.errors.ParameterError: fair overflowed: its input reaches 1e+308 in magnitude, and its sums of neighbours pass the largest float64 (1.8e+308); scale the input down
    """
    with np.errstate(over="ignore", invalid="ignore"):
        out = compute()
    if not all(all_finite(Y) for Y in (out if isinstance(out, tuple) else (out,))):
        raise overflow_error(what, inputs, why)
    return out


def first_row_beyond(arr: np.ndarray, bound: float) -> int | None:
    """Index of the first row of ``arr`` ((n, d)) with a value beyond ``±bound`` or not a
    number, or None.

    Examples
    --------
    >>> first_row_beyond(np.array([[1.0, 2.0], [0.0, -5.0], [np.nan, 0.0]]), 3.0)
    1
    >>> first_row_beyond(np.array([[np.nan, 0.0]]), 3.0), first_row_beyond(np.zeros((2, 2)), 3.0)
    (0, None)
    """
    if arr.size == 0:
        return None
    if -bound <= arr.min() and arr.max() <= bound:  # flat passes first: the per-row test is slower
        return None
    return int(np.flatnonzero(~(np.abs(arr) <= bound).reshape(arr.shape[0], -1).all(axis=1))[0])


def as_points(values, n: int | None = None, what: str = "points", *, minimum: int = 0,
              row: str = "vertex", copy: bool = False, error=MeshError) -> tuple[np.ndarray, bool]:
    """Per-point data as a finite float64 ``(n, d)`` array, and whether the input was 1-D.

    The one validation of per-vertex (per-point) arrays in the package: positions, offsets,
    curve points, filter coefficients.

    Parameters
    ----------
    values : (n,) or (n, d) array_like
    n : int, optional
        Required number of rows (None: any number ≥ ``minimum``).
    what : str
        Argument name for messages.
    minimum : int
        Smallest number of rows accepted when ``n`` is None.
    row : str
        What a row is called in messages ("vertex", "point", "row").
    copy : bool
        Always return a fresh C-contiguous array (never the caller's buffer).
    error : type
        Exception class raised.

    Returns
    -------
    X : (n, d) float64
    squeeze : bool
        True when ``values`` was 1-D (callers hand back the same shape).
    """
    arr = real_array(values, what, error=error)
    if arr.ndim not in (1, 2):
        raise error(f"{what} must have shape (n,) or (n, d), got {arr.shape}")
    squeeze = arr.ndim == 1
    X = arr[:, None] if squeeze else arr
    if n is not None and X.shape[0] != n:
        raise error(f"{what} must have {n} rows (one per {row}), got an array of shape {arr.shape}")
    if n is None and X.shape[0] < minimum:
        raise error(f"{what} has {X.shape[0]} {row}s; this operation needs at least {minimum}")
    if X.shape[1] == 0:
        raise error(f"{what} has shape {arr.shape}: each {row} needs at least one coordinate")
    X = np.array(X, order="C") if copy else np.ascontiguousarray(X)
    bad = first_nonfinite_row(X)
    if bad is not None:
        raise error(f"{what}: {row} {bad} has a non-finite coordinate {X[bad].tolist()}")
    return X, squeeze


def as_matrix(values, what: str):
    """A real 2-D matrix (dense array_like or scipy.sparse) as a float64 ``scipy.sparse.coo_array``
    of finite entries, else ParameterError naming the shape, the dtype or the first non-finite
    entry. The one check of matrices handed in by the user (bandwidths, masks, filter pairs).

    Examples
    --------
    >>> as_matrix([[1, 0], [0, 2]], "A").nnz
    2
    >>> as_matrix([[1.0, float("nan")]], "A")
    Traceback (most recent call last):
    ...
    mr.errors.ParameterError: A has a non-finite entry nan at (0, 1)
    """
    import scipy.sparse as sp

    M = values if sp.issparse(values) else real_array(values, what, kinds="biuf")  # (a 0/1 pattern is a matrix)
    if len(M.shape) != 2 or M.dtype.kind not in "biuf":
        raise ParameterError(f"{what} must be a 2-D real matrix, got shape {M.shape} and dtype {M.dtype}")
    C = sp.coo_array(M, dtype=np.float64)
    bad = np.flatnonzero(~np.isfinite(C.data))
    if bad.size:
        k = int(bad[0])
        raise ParameterError(f"{what} has a non-finite entry {shown(C.data[k])} at ({int(C.row[k])}, {int(C.col[k])})")
    return C


def as_vector(value, what: str, size: int = 3) -> np.ndarray:
    """A finite real ``(size,)`` vector (a fresh array), or ParameterError naming ``what``."""
    a = np.array(real_array(value, f"{what} (a ({size},) vector)"))
    if a.shape != (size,):
        raise ParameterError(f"{what} must be a real ({size},) vector, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ParameterError(f"{what} = {a.tolist()} is not finite")
    return a


def shown(value) -> str:
    """``repr`` of a value for an error message, numpy scalars as the Python numbers they are
    (``-1``, not ``np.int64(-1)``).

    Examples
    --------
    >>> shown(np.int64(-1)), shown(np.float64("nan")), shown("x")
    ('-1', 'nan', "'x'")
    """
    return repr(value.item() if isinstance(value, np.generic) else value)


def check_int(value, name: str, minimum: int = 0, maximum: int | None = None) -> int:
    """``value`` as a Python int in [minimum, maximum] (bools and floats refused), else ParameterError."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise ParameterError(f"{name} must be an integer >= {minimum}, got {shown(value)}")
    if value < minimum or (maximum is not None and value > maximum):
        span = f">= {minimum}" if maximum is None else f"in {minimum}..{maximum}"
        raise ParameterError(f"{name} must be an integer {span}, got {shown(value)}")
    return int(value)


def check_real(value, name: str, *, low: float | None = None, high: float | None = None,
               low_open: bool = False, high_open: bool = False, why: str = "") -> float:
    """``value`` as a finite float in the given interval (bools and strings refused), else ParameterError.

    Examples
    --------
    >>> check_real(0.5, "omega", low=0.0, high=1.0, high_open=True)
    0.5
    """
    lo = "-inf" if low is None else f"{low:g}"
    hi = "inf" if high is None else f"{high:g}"
    span = f"{'(' if low_open else '['}{lo}, {hi}{')' if high_open or high is None else ']'}"
    suffix = f" ({why})" if why else ""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise ParameterError(f"{name} must be a real number in {span}{suffix}, got {shown(value)}")
    v = float(value)
    ok = np.isfinite(v)
    if ok and low is not None:
        ok = v > low if low_open else v >= low
    if ok and high is not None:
        ok = v < high if high_open else v <= high
    if not ok:
        raise ParameterError(f"{name} must be a finite number in {span}{suffix}, got {shown(value)}")
    return v


def check_flag(value, name: str) -> bool:
    """``value`` as a bool (True/False only), else ParameterError."""
    if not isinstance(value, (bool, np.bool_)):
        raise ParameterError(f"{name} must be True or False, got {shown(value)}")
    return bool(value)


def check_choice(value, name: str, choices) -> str:
    """``value`` if it is one of ``choices`` (strings), else ParameterError listing them."""
    if not isinstance(value, str) or value not in choices:
        raise ParameterError(f"{name} must be one of {tuple(choices)}, got {shown(value)}")
    return value


def check_mesh(mesh, what: str = "mesh"):
    """``mesh`` if it is an :class:`mr.Mesh`, else MeshError saying how to make one."""
    from ..mesh import Mesh

    if not isinstance(mesh, Mesh):
        raise MeshError(f"{what} must be an mr.Mesh, got {type(mesh).__name__}; "
                        f"build one with mr.Mesh(vertices, faces)")
    return mesh


def as_ids(ids, n: int, what: str = "vertex ids") -> np.ndarray:
    """A 1-D int64 array of ids in ``0..n-1`` (a scalar becomes one id), else ParameterError naming the first bad id."""
    try:
        arr = np.atleast_1d(np.asarray(ids))
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"{what} could not be read as an integer array: {exc}") from None
    if arr.ndim != 1:
        raise ParameterError(f"{what} must be a 1-D list of ids, got shape {arr.shape}")
    if arr.size == 0:
        return np.zeros(0, np.int64)
    if arr.dtype.kind == "O" and all(isinstance(x, numbers.Integral) and not isinstance(x, bool) for x in arr):
        # Python ints beyond 64 bits (numpy keeps them as objects): out of range, whatever n is
        first = next(int(x) for x in arr if not 0 <= x < n)
        raise ParameterError(f"{what}: id {first} is out of range 0..{n - 1}")
    if arr.dtype.kind not in "iu":
        raise ParameterError(f"{what} must be integers, got dtype {arr.dtype}")
    bad = (arr < 0) | (arr >= n)
    if np.any(bad):
        raise ParameterError(f"{what}: id {int(arr[bad][0])} is out of range 0..{n - 1}")
    return arr.astype(np.int64)


def check_in_range(value, name: str, *, low: float, high: float, high_open: bool = True,
                   why: str = "", outside=None) -> float:
    """:func:`check_real`, but a finite real number outside the interval raises
    ``ParameterError(outside(value))``: the domain's own message (e.g. why ω = 1 is singular).

    Examples
    --------
    >>> check_in_range(0.25, "omega", low=0.0, high=0.5, outside=lambda w: f"omega {w} is too big")
    0.25
    """
    try:
        return check_real(value, name, low=low, high=high, high_open=high_open, why=why)
    except ParameterError:
        real = isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))
        if outside is None or not real or not np.isfinite(float(value)):
            raise
        raise ParameterError(outside(value)) from None


def check_output_size(count: float, what: str, bytes_each: int, *, limit_name: str | None = None) -> None:
    """ParameterError if an output of ``count`` items of about ``bytes_each`` bytes would not fit
    in this machine's memory (asked before the work, instead of running out of memory in it);
    with ``limit_name``, the message says how many items would fit (``use <limit_name> <= n``).

    Examples
    --------
    >>> check_output_size(1e3, "catmull_clark(levels=2): 1000 quads", 200)
    >>> check_output_size(4.0 ** 40, "catmull_clark(levels=40)", 200)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    mr.errors.ParameterError: catmull_clark(levels=40) would need about 2.4e+26 bytes; this machine has ...
    """
    import os

    need = float(count) * bytes_each
    try:
        have = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, ValueError, OSError):  # (no sysconf: Windows)
        have = 2.0 ** 40
    if need > have:
        fits = f": use {limit_name} <= {int(have // bytes_each):,}" if limit_name else ""
        raise ParameterError(f"{what} would need about {need:.2g} bytes; this machine has {have:.2g}{fits}")
