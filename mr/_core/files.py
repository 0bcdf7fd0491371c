"""Atomic file writes, written once for every writer of the package (docs/design.md §3, *Files*).

A file is written to a temporary file in the target's folder and renamed into place with
``os.replace`` (atomic on POSIX and Windows within one file system), so a failed or interrupted
save leaves the previous file intact and never a half-written target.
"""

from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

from ..errors import MeshError, MeshFileError


def _default_mode(target: Path) -> int:
    """Permissions for the new file: the old file's, else what ``open`` would give (0666 & ~umask)."""
    try:
        return target.stat().st_mode & 0o7777
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def check_destination(path, what: str = "file") -> Path:
    """``path`` as a Path, refused (:class:`~mr.MeshFileError`) if it cannot be written: a
    folder, or in a folder that does not exist. For callers that check every destination
    before they write any (or before hours of work).

    Examples
    --------
    >>> import tempfile
    >>> check_destination(tempfile.mkdtemp())  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    mr.errors.MeshFileError: cannot write the file ...: it is a folder
    """
    target = Path(path)
    if target.is_dir():
        raise MeshFileError(f"cannot write the {what} {target}: it is a folder")
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise MeshFileError(f"cannot write the {what} {target}: the folder {folder} does not exist")
    return target


@contextmanager
def atomic_path(path, what: str = "file"):
    """Yield a temporary path next to ``path``; on success rename it onto ``path``.

    The temporary name ends with the target's suffix in lower case, so writers that choose the
    format by the suffix (pyvista, which knows only lower-case suffixes) write the right format. If the body raises, the temporary file is removed
    and the target is left as it was: a :class:`~mr.MeshError` raised by the writer (bad input)
    propagates unchanged, any other exception becomes a :class:`~mr.MeshFileError` naming the
    path and the cause.

    Parameters
    ----------
    path : str or Path
        The file to (re)write.
    what : str
        What is written, for the message ("mesh file", "editing session").

    Yields
    ------
    Path
        The temporary file to write to (it exists, empty).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> target = pathlib.Path(tempfile.mkdtemp()) / "a.txt"
    >>> with atomic_path(target) as tmp:
    ...     _ = tmp.write_text("hello")
    >>> target.read_text()
    'hello'
    """
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    try:
        fd, name = tempfile.mkstemp(dir=folder, prefix=f".{target.name}.", suffix=".tmp" + target.suffix.lower())
    except OSError as exc:
        raise MeshFileError(f"could not write the {what} {target}: {exc.strerror or exc}") from exc
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        os.chmod(tmp, _default_mode(target))
        os.replace(tmp, target)
    except BaseException as exc:
        try:
            tmp.unlink()
        except FileNotFoundError:
            pass
        if isinstance(exc, MeshError) or not isinstance(exc, Exception):
            raise
        cause = exc.strerror if isinstance(exc, OSError) and exc.strerror else exc
        raise MeshFileError(f"could not write the {what} {target} ({type(exc).__name__}: {cause}); "
                            f"the previous file, if any, is unchanged") from exc
