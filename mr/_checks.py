"""Input checks shared by the modules that take per-vertex data or small vectors.

One place decides what counts as "real numbers" (so that strings, complex numbers and object
arrays are refused the same way everywhere, instead of being cast with a warning or truncated).
"""

from __future__ import annotations

import numbers

import numpy as np

from .errors import ParameterError


def real_array(values, what: str, *, error=ParameterError, kinds: str = "biuf") -> np.ndarray:
    """``values`` as a float64 array (no copy if already float64), or ``error`` naming ``what``.

    Parameters
    ----------
    values : array_like
    what : str
        Name of the argument, used in the message.
    error : type
        Exception class (a :class:`~mr.MeshError` subclass).
    kinds : str
        Accepted numpy dtype kinds (default: bool, signed, unsigned, float).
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


def check_int(value, name: str, minimum: int = 0) -> int:
    """``value`` as a Python int ≥ ``minimum`` (bools and floats refused), else ParameterError."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral) or value < minimum:
        raise ParameterError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def check_flag(value, name: str) -> bool:
    """``value`` as a bool (True/False only), else ParameterError."""
    if not isinstance(value, (bool, np.bool_)):
        raise ParameterError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def first_nonfinite_row(arr: np.ndarray) -> int | None:
    """Index of the first row of ``arr`` ((n,) or (n, d)) with a NaN or inf, or None."""
    if arr.size == 0:
        return None
    fin = np.isfinite(arr)
    bad = ~fin if arr.ndim == 1 else ~fin.reshape(arr.shape[0], -1).all(axis=1)
    return int(np.flatnonzero(bad)[0]) if bad.any() else None
