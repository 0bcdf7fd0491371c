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


def path_kind(path, what: str = "file") -> str | None:
    """``"folder"``, ``"file"`` or None (nothing there) for ``path``; a :class:`~mr.MeshFileError`
    naming it where the system cannot even look (a name too long, a folder it may not read)
    instead of the raw OSError of ``Path.exists``.

    Examples
    --------
    >>> import tempfile
    >>> path_kind(tempfile.mkdtemp()), path_kind("no such file here")
    ('folder', None)
    >>> path_kind("a" * 300 + ".ply", "mesh file")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    mr.errors.MeshFileError: cannot use the mesh file aaa...: File name too long
    """
    target = Path(path)
    try:
        if target.is_dir():
            return "folder"
        return "file" if target.exists() else None
    except OSError as exc:
        name = str(target) if len(str(target)) <= 60 else str(target)[:57] + "..."
        raise MeshFileError(f"cannot use the {what} {name}: {exc.strerror or exc}") from None


def output_folder(path, what: str = "output folder") -> Path:
    """``path`` as an existing folder, made (with its parents) if needed; a
    :class:`~mr.MeshFileError` if it is a file or cannot be made.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> output_folder(pathlib.Path(tempfile.mkdtemp()) / "a" / "b").is_dir()
    True
    """
    target = Path(path)
    if path_kind(target, what) == "file":
        raise MeshFileError(f"cannot use {target} as the {what}: it is a file")
    try:
        target.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise MeshFileError(f"cannot make the {what} {target}: {exc.strerror or exc}") from None
    return target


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
    if path_kind(target, what) == "folder":
        raise MeshFileError(f"cannot write the {what} {target}: it is a folder")
    folder = target.parent if str(target.parent) else Path(".")
    if path_kind(folder, "folder") != "folder":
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
