"""Silence C/C++ libraries that print to the process's stdout/stderr (Instant Meshes does)."""

from __future__ import annotations

import contextlib
import os
import sys


@contextlib.contextmanager
def quiet_fds():
    """Redirect file descriptors 1 and 2 to ``os.devnull`` for the duration of the block.

    Python-level ``sys.stdout``/``sys.stderr`` are flushed first so nothing already printed is
    lost. Falls back to doing nothing where the descriptors cannot be duplicated.
    """
    for s in (sys.stdout, sys.stderr):
        try:
            s.flush()
        except Exception:  # pragma: no cover - a closed stream
            pass
    try:
        saved = [os.dup(1), os.dup(2)]
    except OSError:  # pragma: no cover - no real descriptors (embedded interpreters)
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, devnull):
            os.close(fd)
