"""Work buffers kept between calls, so that a whole-mesh pass writes into memory it already has.

A call that writes a new (n, 3) array of a million rows first has the kernel map 24 MB of
fresh pages. On this machine that is cheap when the memory was freed a moment before, and
several times dearer once it has been free for a second or two: its kernel reports free
pages to the hypervisor, which takes them back (``bench/bench_editor.py`` measures both, and a
reconstruction called after a rest). A reconstruction writes three (n, 3) arrays per level:
the subdivided positions, the face areas of their normals and the level's positions. The
first two are written into buffers their owner keeps (the pyramid, and the level's normals in
its mesh's topology cache: about 48 bytes per fine vertex over all levels, for as long as
they live); the positions, which the next level reads and the caller keeps, are new. Where
the maker of the pyramid wrote the same arrays already (``decompose`` computes every level's
``P̃ C`` and its normals for the details), it writes them into those buffers, so that even a
first reconstruction maps no fresh memory for them.
"""

from __future__ import annotations

import threading
from contextlib import contextmanager

import numpy as np

__all__ = ["Scratch"]


class Scratch:
    """One float64 work buffer, kept between calls and lent to one caller at a time.

    :meth:`lend` yields the kept buffer (made, or remade when the shape changes, on first
    use); a caller on another thread while it is lent gets a fresh array instead, so the
    owner stays safe to share between threads. The buffer is not pickled (a copy starts
    empty).

    Examples
    --------
    >>> s = Scratch()
    >>> with s.lend((4, 3)) as a:
    ...     a[...] = 1.0
    >>> with s.lend((4, 3)) as b:
    ...     b is a
    True
    >>> with s.lend((4, 3)) as b, s.lend((4, 3)) as c:  # lent twice at once: a fresh one
    ...     b is c
    False
    """

    __slots__ = ("_lock", "_buffer")

    def __init__(self):
        self._lock = threading.Lock()
        self._buffer = None

    @contextmanager
    def lend(self, shape):
        """The kept float64 buffer for the ``with`` block (its values undefined).

        Parameters
        ----------
        shape : tuple of int

        Yields
        ------
        ndarray
            The kept buffer of that shape, or a fresh one while it is lent elsewhere.
        """
        shape = tuple(int(s) for s in shape)
        if not self._lock.acquire(blocking=False):
            yield np.empty(shape)
            return
        try:
            if self._buffer is None or self._buffer.shape != shape:
                self._buffer = None  # (the old one is freed before the new one is made)
                self._buffer = np.empty(shape)
            yield self._buffer
        finally:
            self._lock.release()

    def __reduce__(self):
        return (Scratch, ())
