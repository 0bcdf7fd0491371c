"""Reading and writing polygon meshes: OBJ, PLY, OFF (numpy), VTK and VTP (pyvista).

Which library does what, and why (measured on pyvista 0.49 / VTK 9.7 and pymeshlab 2025.7):

* **VTK, VTP** go through pyvista: exact float64 and polygons both ways. The VTP writer records
  the range of the vertex lengths, which VTK's sum of squares overflows to ``inf`` beyond
  7.7e153 and its reader then rejects: we compute it (see :func:`_cache_points_norm_range`).
* **PLY**: VTK's reader returns float32 points even for ``double`` properties (errors of 2e-8
  on unit data, which breaks mr's 1e-12 round trips), and pymeshlab splits polygons into
  triangles with faux edges and rotates each polygon's first vertex; it also aborts the whole
  process (``buffer overflow detected``) on some malformed files. We write binary
  little-endian PLY with ``double`` coordinates and parse every PLY with numpy, list properties
  in any element (normals per vertex, texture coordinates per face) included.
* **OBJ**: VTK's reader splits vertices at texture seams (pymeshlab's textured bunny: 29,997
  points instead of 5,051) and its writer prints 15 significant digits. We parse and write OBJ
  with numpy (17 digits, exact round trip), ignoring texture and normal indices.
* **OFF**: pyvista has no OFF reader and pymeshlab's OFF import crashed (``std::bad_alloc``) on a
  3-face polygon file; we parse and write OFF with numpy.

Parsing is vectorized, with no Python loop per line, face or vertex. Text files are read as
bytes: numpy finds every word's byte range in a few passes, lines are told apart by their first
word, and numbers are decoded from a character matrix of the words they need (floats exactly:
see :func:`_parse_floats`); lines may end in ``\n``, ``\r\n`` or ``\r``, and a UTF-8 byte order
mark is skipped. Only ASCII is parsed, so comments and names (groups, materials) may hold bytes
of any encoding (Windows-1252 from exporters); a non-ASCII byte in a number or an OBJ keyword is
an error naming the line. Binary PLY is read with ``np.frombuffer`` (records with lists in runs
of equal counts: see :func:`_binary_list_records`).
"""

from __future__ import annotations

import itertools
import os
import re
import warnings
from pathlib import Path

import numpy as np

from ._core.files import atomic_path, path_kind
from ._core.validation import check_flag
from .errors import FormatWarning, MeshError, MeshFileError
from .mesh import Mesh

__all__ = ["read_mesh", "write_mesh", "mesh_format", "FORMATS"]

FORMATS = (".obj", ".ply", ".off", ".vtk", ".vtp")

_BOM = b"\xef\xbb\xbf"  # UTF-8 byte order mark


def _as_path(path) -> Path:
    import os

    if not isinstance(path, (str, os.PathLike)):
        raise MeshFileError(f"a mesh file path must be a str or os.PathLike, got {type(path).__name__}")
    return Path(path)


def mesh_format(path) -> str:
    """The format of a mesh file path, by its suffix (lower case, one of :data:`FORMATS`).

    Raises
    ------
    MeshFileError
        For any other suffix, naming the path and the formats.

    Examples
    --------
    >>> mesh_format("scan.PLY")
    '.ply'
    """
    s = Path(path).suffix.lower()
    if s not in FORMATS:
        raise MeshFileError(f"unsupported mesh format {s!r} for {path}; use one of {', '.join(FORMATS)}")
    return s


def read_mesh(path) -> Mesh:
    """Read a polygon mesh; quads and n-gons are kept as they are in the file.

    Parameters
    ----------
    path : str or Path
        ``.obj``, ``.ply``, ``.off``, ``.vtk`` or ``.vtp``.

    Returns
    -------
    Mesh

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    MeshFileError
        If the file is empty, truncated, not a mesh file, or refers to missing vertices.

    Examples
    --------
    >>> import mr
    >>> bunny = mr.read_mesh(mr.datasets.data_path("bunny_semiregular.ply"))
    >>> bunny.n_faces, int(bunny.face_sizes.max())
    (19200, 4)
    """
    path = _as_path(path)
    suffix = mesh_format(path)
    creases = None
    kind = path_kind(path, "mesh file")
    if kind is None:
        raise FileNotFoundError(f"no such mesh file: {path}")
    if kind == "folder":
        raise MeshFileError(f"{path} is a directory, not a mesh file")
    if path.stat().st_size == 0:
        raise MeshFileError(f"{path} is empty")
    try:
        if suffix in (".obj", ".off", ".ply"):
            data = path.read_bytes()
            if data.startswith(_BOM):
                # a UTF-8 byte order mark (Windows editors) would otherwise be part of the first
                # word: OBJ would miss its first 'v' line and shift every index
                data = data[len(_BOM):]
        if suffix == ".obj":
            verts, idx, off = _read_obj(data)
        elif suffix == ".off":
            verts, idx, off = _read_off(data)
        elif suffix == ".ply":
            verts, idx, off, creases = _read_ply(data)
        else:
            verts, idx, off = _read_vtk(path)
    except MeshFileError as exc:
        raise MeshFileError(f"{path}: {exc}") from None
    except MeshError:
        raise
    except (ValueError, IndexError, KeyError, OverflowError, UnicodeDecodeError, MemoryError) as exc:
        raise MeshFileError(f"{path}: not a valid {suffix[1:].upper()} mesh file ({exc})") from None
    try:
        mesh = Mesh.from_flat(verts, idx, off)
        if suffix == ".ply" and creases is not None:
            mesh = mesh.with_sharpness(**creases)
        return mesh
    except MeshError as exc:
        raise MeshFileError(f"{path}: {exc}") from None


def write_mesh(path, mesh: Mesh, *, binary: bool = True) -> None:
    """Write a mesh (polygons kept, coordinates exact to float64).

    Parameters
    ----------
    path : str or Path
        Format chosen by the suffix: ``.obj``, ``.ply``, ``.off``, ``.vtk``, ``.vtp``.
    mesh : Mesh
    binary : bool
        Binary PLY/VTK/VTP (default); ASCII otherwise. OBJ and OFF are always text, written
        with 17 significant digits so that they read back bit-identical. ASCII legacy VTK is
        lossy: VTK prints 11 significant digits (errors up to 5e-11 measured).

    Warns
    -----
    FormatWarning
        If ``mesh`` has creases and the format cannot hold them (all but PLY, which writes a
        ``crease`` vertex property and an ``edge`` element).

    Raises
    ------
    MeshError
        If ``mesh`` is not a Mesh or has no vertices (an empty mesh is written in no format:
        OBJ, VTK and VTP could not read it back), or a face has more than 255 vertices (PLY).
    MeshFileError
        If the file cannot be written (naming the path and the cause), or would not read back:
        a VTP with a vertex longer than the largest float64, or an ASCII VTK with a coordinate
        within 5e297 of it (printed to 11 digits, it rounds past it); PLY and OBJ keep both.
        The file is written to a temporary file in the same folder and renamed into place
        (docs/design.md §3, *Files*), so a failed write leaves the previous file intact. A
        symbolic link is written through: its target gets the new content and the link stays.

    Examples
    --------
    >>> import tempfile, pathlib, mr
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "cube.ply"
    >>> mr.write_mesh(p, mr.shapes.cube())
    >>> mr.read_mesh(p).n_faces
    6
    """
    if not isinstance(mesh, Mesh):
        raise MeshError(f"write_mesh needs an mr.Mesh, got {type(mesh).__name__}")
    binary = check_flag(binary, "binary")
    path = _as_path(path)
    suffix = mesh_format(path)
    if mesh.n_vertices == 0:
        # OBJ, VTK and VTP files without points read as "no vertices" (the readers cannot tell
        # them from truncated files), so no format writes one: every written file reads back
        raise MeshError(f"cannot write {path}: the mesh has no vertices (an empty mesh is not written in any format)")
    if suffix != ".ply" and mesh.has_creases:
        k, c = int(np.count_nonzero(mesh.edge_sharpness)), int(np.count_nonzero(mesh.vertex_sharpness))
        if k or c:
            warnings.warn(f"write_mesh: {path.name} ({suffix[1:].upper()}) cannot hold creases: the mesh's {k} sharp "
                          f"edge(s) and {c} sharp vertex(es) are not written (.ply keeps them)", FormatWarning,
                          stacklevel=2)
    if path.is_symlink():
        # write the link's target: the atomic rename would replace the link itself by a file
        path = Path(os.path.realpath(path))
    with atomic_path(path, "mesh file") as tmp:
        if suffix == ".obj":
            _write_text(tmp, _format_obj(mesh))
        elif suffix == ".off":
            _write_text(tmp, _format_off(mesh))
        elif suffix == ".ply":
            _write_ply(tmp, mesh, binary)
        else:
            _write_vtk(tmp, mesh, binary, suffix)


# ---------------------------------------------------------------------------------- text
# Text formats are parsed on the file's bytes. Every word is a byte range (start, end) found
# with a few numpy passes over the bytes, and numbers are decoded from a (words, width)
# character matrix, so the work per line or word is all inside numpy.

_WS = np.zeros(256, bool)
_WS[[9, 10, 11, 12, 13, 32]] = True  # the bytes that bytes.split() treats as whitespace
_BLANKS = bytes.maketrans(b"\t\r\v\f", b"    ")
_MAX_WORD = 400  # longer words are not numbers (keeps the character matrices small on garbage)
_CONTINUATION = re.compile(rb"\\[ \t\r\v\f]*\n")  # a backslash that ends its line (OBJ)


def _where(mask: np.ndarray) -> np.ndarray:
    """``np.flatnonzero(mask)``; about twice as fast (indexing an int32 range by the mask) when
    many entries are set, as for the word boundaries of a text file."""
    if mask.size < 2**31 and np.count_nonzero(mask) > mask.size // 32:
        return np.arange(mask.size, dtype=np.int32)[mask].astype(np.int64)
    return np.flatnonzero(mask)


class _Words:
    """The whitespace-separated words of a text file, as byte ranges.

    Parameters
    ----------
    data : bytes
        The file (or the part after a PLY header). Lines end in ``\n``, ``\r\n`` or ``\r``.
    continuation : bool
        Join a line that ends in a backslash with the next one (OBJ).
    line0 : int
        Number of lines before ``data`` in its file (a PLY header), for :meth:`line`.

    Any bytes are accepted: only ASCII bytes are ever parsed (numbers, keywords), so bytes of
    other encodings (Windows-1252 names from exporters, UTF-8) in comments and names, which are
    skipped, do no harm, and inside a number or keyword they make it a word that does not parse.

    Attributes
    ----------
    buf : (b,) uint8
        The text with comments (``#`` to the end of the line) removed, a blank prepended and
        a newline appended, so that every word has whitespace on both sides.
    start, end : (w,) int64
        Byte range ``buf[start:end]`` of each word.
    heads : (l,) int64
        Index of the first word of every non-empty line.

    Raises
    ------
    MeshFileError
        If the data holds NUL bytes near its start (a binary file).
    """

    def __init__(self, data: bytes, continuation: bool = False, line0: int = 0):
        if b"\x00" in data[:4096]:
            raise MeshFileError("binary data where text was expected")
        self.line0 = line0
        self._unjoined = None  # the text before continuations were joined, for line()
        if b"\r" in data and data.count(b"\r") != data.count(b"\r\n"):
            # lone CRs (classic Mac OS line ends) end lines: make every line end a \n before the
            # comments (which run to the end of their line) are cut; CRLF alone needs no copy,
            # its \r becomes a blank below
            data = data.replace(b"\r\n", b"\n").replace(b"\r", b"\n")
        if b"#" in data:
            data = re.sub(rb"#[^\n]*", b"", data)  # comments run to the end of their line
        if b"\r" in data or b"\t" in data:
            data = data.translate(_BLANKS)  # CRLF and tabs: one byte-table pass, then the fast space test
        if continuation and b"\\" in data:
            joined = _CONTINUATION.sub(b" ", data)
            if len(joined) != len(data):
                self._unjoined = data
            data = joined
        # zero padding: the character matrices read up to _MAX_WORD bytes past any word's start
        buf = np.frombuffer(b" " + data + b"\n" + bytes(_MAX_WORD + 1), np.uint8)
        n = len(data) + 2
        text = buf[:n]
        nl = np.flatnonzero(text == 10)
        word = text > 32
        if np.count_nonzero(~word) - np.count_nonzero(text == 32) != nl.size:
            word = ~_WS[text]  # control bytes other than whitespace stay inside words
        # text starts and ends with whitespace, so the changes alternate: start, end, start, ...
        edge = _where(word[1:] != word[:-1]) + 1
        self.buf = buf
        self.start = edge[0::2]
        self.end = edge[1::2]
        # first word of each non-empty line: word 0 and the first word after each newline
        first = np.searchsorted(self.start, nl)
        first = first[first < self.start.size]
        keep = np.ones(first.size, bool)
        keep[1:] = first[1:] != first[:-1]
        first = first[keep]
        if self.start.size and (first.size == 0 or first[0] != 0):  # (a one-line file has no word after a newline)
            first = np.append(0, first)
        self.heads = first

    @property
    def size(self) -> int:
        return self.start.size

    def text(self, k: int) -> str:
        """Word ``k`` as text (for messages; bytes that are not UTF-8 as ``\\xNN``)."""
        return self.buf[self.start[k] : self.end[k]].tobytes().decode("utf-8", errors="backslashreplace")

    def show(self, k: int, limit: int = 40) -> str:
        """Word ``k`` quoted for a message, cut to ``limit`` characters: its text if it is UTF-8,
        else its bytes (``'1\\xe9'``), so that the message shows the offending byte."""
        raw = self.buf[self.start[k] : self.end[k]].tobytes()
        try:
            return repr(raw.decode("utf-8")[:limit])
        except UnicodeDecodeError:
            return repr(raw[:limit])[1:]  # (the bytes' repr without its b prefix)

    def line(self, k: int) -> int:
        """1-based line number, in the file, of word ``k`` (for messages: a pass over the text
        before it)."""
        pos = int(self.start[k])
        joins = 0
        if self._unjoined is not None:
            # each joined continuation removed a newline and shrank the text by its length - 1:
            # count those that end before the word (its position in the joined text: pos - 1,
            # buf starts with a blank)
            spans = np.array([m.span() for m in _CONTINUATION.finditer(self._unjoined)], np.int64)
            joined_at = spans[:, 0] - np.append(0, np.cumsum(spans[:-1, 1] - spans[:-1, 0] - 1))
            joins = int(np.searchsorted(joined_at, pos - 1))
        return self.line0 + 1 + int(np.count_nonzero(self.buf[:pos] == 10)) + joins

    def non_ascii(self) -> np.ndarray:
        """Sorted indices of the words that hold a byte above 127 (comments are gone already)."""
        pos = np.flatnonzero(self.buf >= 128)
        return np.unique(np.searchsorted(self.start, pos, side="right") - 1)


def _char_matrix(buf: np.ndarray, start: np.ndarray, end: np.ndarray):
    """The bytes of each range ``buf[start:end]`` as rows of a zero-padded (n, W) uint8 matrix.

    Returns
    -------
    chars : (n, W) uint8
    inside : (n, W) bool
        Which entries are bytes of the range (the rest is padding).
    """
    length = end - start
    width = int(length.max()) if length.size else 0
    inside = np.arange(width) < length[:, None]
    # rows of a sliding window: one contiguous copy per word (buf ends in _MAX_WORD zero bytes)
    chars = np.lib.stride_tricks.sliding_window_view(buf, max(width, 1))[start, :width]
    chars *= inside
    return chars, inside


def _first_bad(tokens: np.ndarray, dtype) -> int:
    """Position of the first entry of a string array that does not parse as ``dtype``
    (bisection: O(log n) numpy conversions, used on the error path only)."""
    lo, hi = 0, tokens.size
    while hi - lo > 1:
        mid = (lo + hi) // 2
        try:
            tokens[lo:mid].astype(dtype)
            lo = mid
        except (ValueError, OverflowError):
            hi = mid
    return lo


def _char_columns(buf: np.ndarray, start: np.ndarray, end: np.ndarray):
    """:func:`_char_matrix` transposed to (W, n) (built column by column), so that the
    per-column steps and the reductions over a word's characters run along contiguous rows."""
    length = end - start
    width = int(length.max()) if length.size else 0
    inside = np.arange(width)[:, None] < length
    chars = np.empty((width, start.size), np.uint8)
    for j in range(width):  # one gather per character column (buf ends in _MAX_WORD zero bytes)
        np.take(buf, start + j, out=chars[j])
    chars *= inside
    return chars, inside


def _parse_ints(buf: np.ndarray, start: np.ndarray, end: np.ndarray):
    """Decimal integers ``[+-]digits`` in the byte ranges ``buf[start:end]``.

    Returns
    -------
    values : (n,) int64
    bad : int
        Index of the first range that is not an integer (in int64), or -1.
    """
    n = start.size
    length = end - start
    over = length > 19
    c, inside = _char_columns(buf, start, np.where(over, start, end))
    if c.shape[0] == 0:  # no words, or every word empty or too long
        return np.zeros(n, np.int64), (0 if n else -1)
    signed = (c[0] == 45) | (c[0] == 43)
    d = c - np.uint8(48)  # wraps around for bytes below '0', so digits are exactly d < 10
    digit = d < 10
    other = inside & ~digit
    other[0] &= ~signed
    ok = ~np.any(other, axis=0) & (length - signed >= 1) & (length - signed <= 18)
    values = np.zeros(n, np.int64)
    for j in range(c.shape[0]):  # one numpy step per character column (at most 19)
        values = np.where(digit[j], values * 10 + d[j], values)
    values = np.where(c[0] == 45, -values, values)
    bad = np.flatnonzero(~ok)
    # words the digit columns cannot hold (leading zeros, long forms of small numbers) are rare:
    # Python's int on just those
    for k in bad[length[bad] > 18].tolist():
        w = buf[start[k]:end[k]].tobytes()
        if not (w[1:] if w[:1] in (b"+", b"-") else w).isdigit():
            continue
        v = int(w)
        if -2**63 <= v < 2**63:
            values[k] = v
            ok[k] = True
    bad = np.flatnonzero(~ok)
    return values, (int(bad[0]) if bad.size else -1)


# words up to this many bytes share one character matrix; longer ones (rare: 17-digit repr
# output is 19-24 bytes) get their own, so one long word does not widen the matrix of millions
_SHORT_WORD = 24


def _parse_floats(buf: np.ndarray, start: np.ndarray, end: np.ndarray):
    """float64 values of the decimal numbers in the byte ranges ``buf[start:end]``: numpy's
    string-to-float cast on their character matrix, correctly rounded (the bits of
    ``float()``; ``nan`` and ``inf`` included).

    Returns
    -------
    values : (n,) float64
    bad : int
        Index of the first range that is not a number, or -1.
    """
    n = start.size
    length = end - start
    values = np.empty(n)
    too_long = np.flatnonzero(length > _MAX_WORD)  # not numbers: the words before the first
    bad = int(too_long[0]) if too_long.size else n
    ok = np.arange(bad)
    underscores = bool(n) and bool((buf[int(start.min()):int(end.max())] == ord("_")).any())
    for group in (ok[length[ok] <= _SHORT_WORD], ok[length[ok] > _SHORT_WORD]):
        if group.size == 0:
            continue
        c, _ = _char_matrix(buf, start[group], end[group])
        if underscores:  # (the cast, like float(), reads "1_0" as 10: no mesh format writes one)
            under = np.flatnonzero((c == ord("_")).any(axis=1))
            if under.size:
                bad = min(bad, int(group[under[0]]))
        words = np.ascontiguousarray(c).view(f"S{max(c.shape[1], 1)}").reshape(-1)
        try:
            values[group] = words.astype(np.float64)
        except (ValueError, OverflowError):
            bad = min(bad, int(group[_first_bad(words, np.float64)]))
    return values, (bad if bad < n else -1)


def _floats(words: _Words, sel: np.ndarray, what: str, rows_per_item: int = 1) -> np.ndarray:
    """The words at positions ``sel`` as float64, or a MeshFileError naming the item (``what``
    and its index, ``rows_per_item`` words per item) and the line whose word is not a number."""
    values, bad = _parse_floats(words.buf, words.start[sel], words.end[sel])
    if bad >= 0:
        k = sel[bad]
        raise MeshFileError(f"{what} {bad // rows_per_item}: {words.show(k)} is not a number (line {words.line(k)})")
    return values


def _ints(words: _Words, sel: np.ndarray, what: str) -> np.ndarray:
    """The words at positions ``sel`` as int64, or a MeshFileError naming the item (``what``
    and its index) and the line whose word is not an integer."""
    values, bad = _parse_ints(words.buf, words.start[sel], words.end[sel])
    if bad >= 0:
        k = sel[bad]
        raise MeshFileError(f"{what} {bad}: {words.show(k)} is not an integer (line {words.line(k)})")
    return values


def _line_lengths(first: np.ndarray, n_words: int) -> np.ndarray:
    """Number of words on each line, from the index of each line's first word."""
    return np.diff(np.append(first, n_words))


def _read_obj(data: bytes):
    w = _Words(data, continuation=True)
    if w.size == 0:
        raise MeshFileError("no vertices")
    heads = w.heads  # first word of each non-empty line: its keyword
    if not data.isascii():
        # names and comments may hold any bytes (Windows-1252 from exporters), but a keyword
        # with a non-ASCII byte (a no-break space before 'v') would be an unknown keyword,
        # its line skipped and every later index shifted: an error instead
        odd = w.non_ascii()
        odd = odd[np.isin(odd, heads)]
        if odd.size:
            k = int(odd[0])
            raise MeshFileError(f"line {w.line(k)}: {w.show(k)} is not an OBJ keyword (it holds non-ASCII bytes)")
    n_words = _line_lengths(heads, w.size)
    key = w.buf[w.start[heads]]  # (a copy) first byte of each line's keyword
    key[w.end[heads] - w.start[heads] != 1] = 0  # only one-letter keywords matter: v and f
    vl = np.flatnonzero(key == ord("v"))  # the 'v' lines, as indices of non-empty lines
    nv = vl.size
    if nv == 0:
        raise MeshFileError("no 'v' lines")
    counts = n_words[vl] - 1
    if np.any(counts < 3):
        bad = int(np.flatnonzero(counts < 3)[0])
        raise MeshFileError(f"vertex {bad} has {counts[bad]} coordinates; expected 3 (truncated or malformed 'v' line "
                            f"{w.line(heads[vl[bad]])})")
    # a vertex line is "v x y z [w | r g b]"; keep the first three numbers
    verts = _floats(w, (heads[vl][:, None] + np.arange(1, 4)).reshape(-1), "vertex", 3).reshape(-1, 3)
    fl = np.flatnonzero((key == ord("f")) & (n_words > 1))  # 'f' lines with at least one corner
    if fl.size == 0:
        return verts, np.zeros(0, np.int64), np.zeros(1, np.int64)
    sizes = n_words[fl] - 1
    offsets = np.zeros(fl.size + 1, np.int64)
    np.cumsum(sizes, out=offsets[1:])
    corners = np.repeat(heads[fl] + 1 - offsets[:-1], sizes) + np.arange(offsets[-1])
    # "i/t/n" -> i: the index ends at the corner's first slash
    start, end = w.start[corners], w.end[corners]
    slash = np.flatnonzero(w.buf == ord("/")) if b"/" in data else np.zeros(0, np.int64)
    if slash.size:
        j = np.searchsorted(slash, start)
        first_slash = slash[np.minimum(j, slash.size - 1)]
        end = np.where((j < slash.size) & (first_slash < end), first_slash, end)
    idx, c = _parse_ints(w.buf, start, end)
    if c >= 0:
        f = int(np.searchsorted(offsets, c, side="right") - 1)
        raise MeshFileError(f"face {f}: vertex index {w.show(corners[c])} is not an integer (line {w.line(corners[c])})")
    if np.any(idx == 0):
        c = int(np.flatnonzero(idx == 0)[0])
        f = int(np.searchsorted(offsets, c, side="right") - 1)
        raise MeshFileError(f"face {f} uses vertex index 0; OBJ indices start at 1 (line {w.line(corners[c])})")
    # negative indices are relative to the vertices defined before the face
    if np.any(idx < 0):
        v_before = np.repeat(np.searchsorted(vl, fl), sizes)  # 'v' lines before each corner's face
        idx = np.where(idx < 0, v_before + idx, idx - 1)
    else:
        idx = idx - 1
    bad = (idx < 0) | (idx >= nv)
    if np.any(bad):
        c = int(np.flatnonzero(bad)[0])
        f = int(np.searchsorted(offsets, c, side="right") - 1)
        raise MeshFileError(
            f"face {f} refers to vertex {int(idx[c])} (0-based; {w.text(corners[c])[:40]} in the file, line "
            f"{w.line(corners[c])}), but the file defines {nv} vertices"
        )
    return verts, idx, offsets


def _read_off(data: bytes):
    w = _Words(data)
    if w.size == 0 or not w.text(0).endswith("OFF"):
        raise MeshFileError("missing 'OFF' header")
    if w.text(0) != "OFF":
        raise MeshFileError(f"OFF variant {w.text(0)!r} is not supported (plain OFF only)")
    if w.size < 2:
        raise MeshFileError("truncated header: expected 'n_vertices n_faces n_edges'")
    # the counts are one line (after 'OFF', on its line or the next): a line with fewer would
    # take the first vertex's numbers as counts, and every vertex after it would be misread
    line = int(np.searchsorted(w.heads, 1, side="right")) - 1  # the line of the first count
    n_counts = (int(w.heads[line + 1]) if line + 1 < w.heads.size else w.size) - 1
    if n_counts < 3:
        held = " ".join(w.text(k)[:20] for k in range(1, 1 + n_counts))
        raise MeshFileError(f"line {w.line(1)}: the count line {held!r} holds {n_counts} number{'s' * (n_counts != 1)}; "
                            f"expected 'n_vertices n_faces n_edges' (the edge count may be 0)")
    nv, nf = (int(x) for x in _ints(w, np.arange(1, 3), "header count"))
    if nv < 0 or nf < 0:
        raise MeshFileError(f"negative counts in header ({nv} vertices, {nf} faces)")
    n_body = w.size - 4
    if n_body < 3 * nv:
        raise MeshFileError(f"truncated: header announces {nv} vertices, file holds {n_body // 3}")
    # vertex lines may carry colours: take the first 3 numbers of each of the next nv lines
    first = np.append(4, w.heads[w.heads > 4]) if w.size > 4 else np.zeros(0, np.int64)
    if first.size < nv + nf:
        raise MeshFileError(
            f"truncated: header announces {nv} vertices and {nf} faces, file has {first.size} data lines"
        )
    line_len = _line_lengths(first, w.size)
    short = line_len[:nv] < 3
    if np.any(short):
        v = int(np.flatnonzero(short)[0])
        raise MeshFileError(f"vertex {v} has {line_len[v]} coordinates; expected 3 (truncated or malformed line "
                            f"{w.line(first[v])})")
    verts = _floats(w, (first[:nv, None] + np.arange(3)).reshape(-1), "vertex", 3).reshape(nv, 3)
    idx, offsets, _ = _counted_faces(w, first[nv : nv + nf], line_len[nv : nv + nf])
    return verts, idx, offsets


def _counted_faces(words: _Words, starts: np.ndarray, line_len: np.ndarray, floats: bool = False):
    """Faces written one per line as ``k i_0 .. i_k-1`` (OFF, ASCII PLY).

    Parameters
    ----------
    words : _Words
        The file's words.
    starts : (m,) int
        Position in ``words`` of each face line's first word (its size k).
    line_len : (m,) int
        Number of words from each face's first word to the end of its line.
    floats : bool
        The indices are declared as floats (a PLY list of float): parse them as numbers (the
        Mesh they make accepts whole numbers only, ``2.0`` but not ``2.5``, naming the face).

    Returns
    -------
    idx : (c,) int64 (float64 if ``floats``)
        Corner indices, face by face.
    offsets : (m + 1,) int64
    pos : (c,) int64
        Position in ``words`` of every corner.
    """
    sizes = _ints(words, starts, "face")
    if np.any(sizes < 3):
        f = int(np.flatnonzero(sizes < 3)[0])
        raise MeshFileError(f"face {f} has {sizes[f]} vertices (fewer than 3; line {words.line(starts[f])})")
    # a face's indices must stay on its own line (checked before allocating anything)
    short = line_len < sizes + 1
    if np.any(short):
        f = int(np.flatnonzero(short)[0])
        raise MeshFileError(
            f"face {f} announces {sizes[f]} vertices but its line holds {line_len[f] - 1} "
            f"(truncated or malformed line {words.line(starts[f])})"
        )
    offsets = np.zeros(sizes.size + 1, np.int64)
    np.cumsum(sizes, out=offsets[1:])
    pos = np.repeat(starts + 1 - offsets[:-1], sizes) + np.arange(offsets[-1])
    if floats:
        idx, bad = _parse_floats(words.buf, words.start[pos], words.end[pos])
        kind = "a number"
    else:
        idx, bad = _parse_ints(words.buf, words.start[pos], words.end[pos])
        kind = "an integer"
    if bad >= 0:
        # "corner c" (in mr's flat corner order) alone would send the reader counting indices
        # by hand: name the face, the corner within it and the line too
        f = int(np.searchsorted(offsets, bad, side="right") - 1)
        raise MeshFileError(f"corner {bad}: {words.show(pos[bad])} is not {kind} (face {f}, position {bad - offsets[f]} "
                            f"(0-based) in its list of {sizes[f]}; line {words.line(pos[bad])})")
    return idx, offsets, pos


def _format_obj(mesh: Mesh):
    """The OBJ text, as chunks."""
    yield "# written by mr\n"
    yield from _format_rows("v ", mesh.vertices)
    yield from _format_faces("f ", mesh, base=1)


def _format_off(mesh: Mesh):
    """The OFF text, as chunks. The edge count, which readers ignore, is written as 0:
    counting the edges of a large mesh would cost more than writing it."""
    yield f"OFF\n{mesh.n_vertices} {mesh.n_faces} 0\n"
    yield from _format_rows("", mesh.vertices)
    yield from _format_faces("", mesh, base=0, with_size=True)


# rows formatted per chunk of text: Python's % formatting of one format string for many rows
# runs in C (1.2M vertices in 2.5 s, where numpy's np.char took 70), and chunks keep the
# temporary strings and number objects small
TEXT_ROWS = 65536


def _format_rows(prefix: str, arr: np.ndarray, fields=None):
    """Rows of ``arr`` (k, d) as lines ``prefix a b c``, as chunks: each column in its
    ``fields`` format (default ``%.17g``, an exact round trip; an object array carries mixed
    ints and floats)."""
    if arr.size == 0:
        return
    fields = fields or ["%.17g"] * arr.shape[1]
    line = prefix.replace("%", "%%") + " ".join(fields) + "\n"
    for a in range(0, arr.shape[0], TEXT_ROWS):
        block = arr[a:a + TEXT_ROWS]
        yield (line * block.shape[0]) % tuple(block.ravel().tolist())


def _format_faces(prefix: str, mesh: Mesh, base: int, with_size: bool = False):
    """Faces as lines ``prefix [k] i0 .. ik-1`` (ids + ``base``), as chunks; one format string
    per face, picked by its size."""
    m = mesh.n_faces
    if m == 0:
        return
    sizes, off, idx = mesh.face_sizes, mesh.face_offsets, mesh.face_indices
    known = np.unique(sizes)
    lead = prefix.replace("%", "%%")
    formats = np.array([lead + (f"{k} " if with_size else "") + " ".join(["%d"] * int(k)) + "\n" for k in known],
                       dtype=object)
    which = np.searchsorted(known, sizes)
    for a in range(0, m, TEXT_ROWS):
        b = min(a + TEXT_ROWS, m)
        ids = idx[off[a]:off[b]] + base
        yield "".join(formats[which[a:b]].tolist()) % tuple(ids.tolist())


def _write_text(path: Path, chunks):
    with open(path, "w", encoding="ascii", newline="\n") as f:
        for chunk in chunks:
            f.write(chunk)


# ---------------------------------------------------------------------------------- PLY
_PLY_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2", "int16": "i2",
    "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}

# the elements mr reads: a second one of these would silently replace the first
_PLY_READ = ("vertex", "face", "edge")

# the end of the header is a line of its own: "comment end_header" or a property named
# end_header_x must not end it; any line ending (\n, \r\n, lone \r), or the end of the file
_END_HEADER = re.compile(rb"(?:\A|[\r\n])[ \t]*end_header[ \t]*(?:\r\n|\r|\n|\Z)")


def _parse_ply_header(raw: bytes):
    """Parse a PLY header.

    Returns
    -------
    fmt : str
        ``ascii``, ``binary_little_endian`` or ``binary_big_endian``.
    elements : list of (name, count, props)
        ``props`` lists ``(name, dtype)`` for a scalar property and
        ``(name, ("list", count_dtype, item_dtype))`` for a list (numpy type codes).
    body_start : int
        Byte where the data starts (after the ``end_header`` line).

    Raises
    ------
    MeshFileError
        If the magic or the ``end_header`` line is missing, a line is malformed, an element
        mr reads (vertex, face, edge) is declared twice, or an element declares a property twice.
    """
    m = _END_HEADER.search(raw) if raw.startswith(b"ply") else None
    if m is None:
        raise MeshFileError("missing 'ply' magic or 'end_header'")
    body_start = m.end()
    lines = raw[: m.start()].decode("ascii", errors="replace").splitlines()
    fmt = None
    elements = []  # (name, count, [(prop_name, dtype) | (prop_name, ("list", count_t, item_t))])
    seen = {}  # element name -> header line, for the duplicate check
    for no, line in enumerate(lines, 1):  # header lines: a handful
        parts = line.split()
        if not parts:
            continue
        if parts[0] == "format":
            fmt = parts[1] if len(parts) > 1 else None
        elif parts[0] == "element":
            if len(parts) != 3 or not parts[2].isdigit():
                raise MeshFileError(f"malformed PLY header line {line.strip()[:60]!r} (expected 'element <name> <count>')")
            if parts[1] in _PLY_READ and parts[1] in seen:
                raise MeshFileError(f"header line {no} declares a second '{parts[1]}' element (the first is on "
                                    f"line {seen[parts[1]]}); a PLY file has one '{parts[1]}' element")
            seen[parts[1]] = no
            elements.append((parts[1], int(parts[2]), []))
        elif parts[0] == "property":
            if not elements:
                raise MeshFileError("property before any element")
            types = parts[2:4] if len(parts) > 1 and parts[1] == "list" else parts[1:2]
            if len(parts) < (5 if parts[1:2] == ["list"] else 3) or any(t not in _PLY_TYPES for t in types):
                raise MeshFileError(f"malformed PLY header line {line.strip()[:60]!r} (unknown property type or missing name)")
            props = elements[-1][2]
            pname = parts[4] if parts[1] == "list" else parts[2]
            if any(p == pname for p, _ in props):
                raise MeshFileError(f"header line {no}: element '{elements[-1][0]}' declares property '{pname}' twice")
            if parts[1] == "list":
                props.append((pname, ("list", _PLY_TYPES[parts[2]], _PLY_TYPES[parts[3]])))
            else:
                props.append((pname, _PLY_TYPES[parts[1]]))
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise MeshFileError(f"unknown PLY format {fmt!r}")
    return fmt, elements, body_start


def _is_list(t) -> bool:
    return isinstance(t, tuple)


def _ply_index_list(props) -> str | None:
    """Name of the face element's vertex index list: ``vertex_indices`` (or ``vertex_index``),
    else its only list; None if it has no list."""
    lists = [p for p, t in props if _is_list(t)]
    for name in ("vertex_indices", "vertex_index"):
        if name in lists:
            return name
    if len(lists) > 1:
        raise MeshFileError(f"the face element has several lists ({', '.join(lists)}) and none is named vertex_indices")
    return lists[0] if lists else None


def _ply_wanted(name: str, count: int, props) -> set:
    """The properties of element ``name`` that mr reads (empty: the element is skipped).

    Vertex: x, y, z and crease; face: its vertex index list; edge: vertex1, vertex2 and crease
    (creases, when all three are there). Checked on the header, before any data is read.
    """
    pnames = {p for p, _ in props}
    if name == "vertex":
        if not {"x", "y", "z"} <= pnames:
            raise MeshFileError("vertex element lacks x, y, z")
        wanted = {"x", "y", "z"} | ({"crease"} & pnames)
    elif name == "edge" and {"vertex1", "vertex2", "crease"} <= pnames:
        wanted = {"vertex1", "vertex2", "crease"}
    elif name == "tristrips" and count:
        raise MeshFileError("the file holds triangle strips (element tristrips), which mr does not read: "
                            "write the mesh with a face element (pyvista: mesh.triangulate().save(...))")
    elif name == "face":
        index = _ply_index_list(props)
        if index is None:
            if count:
                raise MeshFileError("the face element has no vertex index list (property list ... vertex_indices)")
            return set()
        return {index}
    else:
        return set()
    for p, t in props:
        if p in wanted and _is_list(t):
            raise MeshFileError(f"{name} property '{p}' is a list; it must be a single number")
    return wanted


def _read_ply(raw: bytes):
    """Vertices, corner indices, face offsets and crease keywords (or None) of a PLY file.

    Every PLY is parsed here with numpy (lists anywhere included): nothing hands a file to a
    library that could crash the process on a malformed one.
    """
    fmt, elements, start = _parse_ply_header(raw)
    if "vertex" not in [e[0] for e in elements]:
        raise MeshFileError("no vertex element")
    if fmt == "ascii":
        head = raw[:start]
        # (lines of the header, so that messages name the file's lines: \n, \r\n or lone \r)
        tables = _read_ply_ascii(raw[start:], elements, head.count(b"\n") + head.count(b"\r") - head.count(b"\r\n"))
    else:
        tables = _read_ply_binary(raw, start, elements, "<" if fmt == "binary_little_endian" else ">")
    return _ply_arrays(tables)


def _ply_arrays(tables: dict):
    """Mesh arrays from the decoded PLY elements: ``tables[element][property]`` is an array
    (scalar property) or ``(values, offsets)`` (list)."""
    v = tables["vertex"]
    verts = np.stack([v["x"], v["y"], v["z"]], axis=1).astype(np.float64, copy=False)
    creases = {}
    if "crease" in v:
        creases["vertex"] = v["crease"].astype(np.float64)
    # (ids stored as floats go on as they are: the Mesh and its creases accept whole numbers
    # only and name the face or edge, where a cast here would truncate 2.9 to 2)
    idx, offsets = np.zeros(0, np.int64), np.zeros(1, np.int64)
    if tables.get("face"):
        ((idx, offsets),) = tables["face"].values()
    if tables.get("edge"):
        e = tables["edge"]
        creases["edge"] = (np.stack([e["vertex1"], e["vertex2"]], 1), e["crease"].astype(np.float64))
    return verts, idx, offsets, _crease_spec(creases)


def _crease_spec(creases):
    """Keyword arguments of Mesh.with_sharpness from a PLY file's crease data (None if none)."""
    if not creases:
        return None
    spec = {}
    if "edge" in creases:
        spec["edge_sharpness"] = creases["edge"]
    if "vertex" in creases:
        spec["vertex_sharpness"] = creases["vertex"]
    return spec


def _read_ply_binary(raw: bytes, pos: int, elements, order: str) -> dict:
    """The wanted properties (:func:`_ply_wanted`) of every element of a binary PLY body
    starting at byte ``pos``; ``order`` is ``<`` or ``>``."""
    tables = {}
    for name, count, props in elements:
        wanted = _ply_wanted(name, count, props)
        if any(_is_list(t) for _, t in props):
            table, pos = _binary_list_records(raw, pos, name, count, props, order, wanted,
                                              next((c for e, c, _ in elements if e == "vertex"), None))
        else:  # fixed-size records: one structured view of the whole element
            dt = np.dtype([(p, order + t) for p, t in props])
            nbytes = dt.itemsize * count
            if pos + nbytes > len(raw):
                raise MeshFileError(f"truncated: element '{name}' needs {nbytes} bytes, {len(raw) - pos} left")
            arr = np.frombuffer(raw, dtype=dt, count=count, offset=pos)
            table = {p: arr[p] for p in wanted}
            pos += nbytes
        if wanted:
            tables[name] = table
    return tables


def _list_count(value, ct: np.dtype, name: str, i: int, prop: str, least: int) -> int:
    """The count of list ``prop`` of record ``i`` as an int, checked: a float count must be a
    whole number (``int(3.5)`` would misplace every following record), and at least ``least``
    (3 for a face's vertex list, else 0)."""
    if ct.kind == "f" and not (np.isfinite(value) and value == np.floor(value)):
        raise MeshFileError(f"{name} {i}: list '{prop}' has count {value!s}, not a whole number")
    k = int(value)
    if k < least:
        if least == 3:
            raise MeshFileError(f"{name} {i} has {k} vertices (fewer than 3)")
        raise MeshFileError(f"{name} {i}: list '{prop}' has a negative count ({k})")
    return k


def _binary_list_records(raw: bytes, pos: int, name: str, count: int, props, order: str, wanted: set,
                         n_vertices=None):
    """Decode ``count`` binary records of element ``name`` that hold list properties, starting
    at byte ``pos``.

    A record's position depends on all earlier list counts, so we walk *runs* of records with
    equal counts: assume every following record has the current record's counts (hence its
    size), check the predicted count bytes of every list in one vectorized comparison each, and
    accept the records up to the first mismatch. That is one numpy step per run (one step for a
    quad mesh, also with per-face texture coordinates), and every step accepts at least the
    current record, whose counts are exact whole numbers by construction. Where the runs are
    short (a quad-dominant mesh with scattered triangles: a step per few faces),
    :func:`_chase_records` finds the remaining records in about √count steps.

    Returns
    -------
    table : dict
        For each property in ``wanted``: its values (scalar), or ``(values, offsets)`` (list;
        values as int64 or float64).
    pos : int
        The byte after the element.
    """
    data = np.frombuffer(raw, np.uint8)
    index = _ply_index_list(props) if name == "face" else None
    layout = [(p, np.dtype(order + t[1]), np.dtype(order + t[2])) if _is_list(t) else (p, np.dtype(order + t), None)
              for p, t in props]
    runs = []  # (first byte, records, counts of the lists in order)
    chased = None  # (starts, counts) of the records found by _chase_records, after the runs
    chase_bound = 0  # the record length the last failed chase allowed for (0: none tried)
    done = 0
    longest = 0  # the longest record walked (the chase's bound on where a block's first record starts)
    # records checked per step: doubles while runs fill it, and after a shorter run starts
    # from twice that run's length, so a step costs about its run (faces of alternating sizes
    # check a few records per step, not thousands)
    window = 4096
    while done < count:  # one iteration per run of records with the same list counts
        # (after a failed chase, again once a record longer than it allowed for has been walked:
        # one n-gon among alternating faces made the rest of the file one Python step a face)
        if (chased is None or (chased == () and longest > chase_bound)) and len(runs) >= CHASE_AFTER_RUNS \
                and count - done >= CHASE_MIN_RECORDS and done < CHASE_RUN_LENGTH * len(runs):
            # short runs (a quad-dominant mesh with scattered triangles): one step per run
            # would be one Python step per few faces; the chase takes the rest in blocks
            chased = _chase_records(data, pos, count - done, layout, index, max(2 * longest, 64), n_vertices)
            widest = _longest_record(layout)
            if chased is None and 2 * longest < widest <= CHASE_MAX_OFFSETS:
                # (an n-gon longer than any record walked so far: chase from every offset a
                # record can span, before walking the rest)
                chased = _chase_records(data, pos, count - done, layout, index, widest, n_vertices)
            if chased is not None:
                pos = chased[2]
                done = count
                break
            chased = ()  # (not chaseable: a record longer than the bound; walk on)
            chase_bound = max(2 * longest, 64, widest if widest <= CHASE_MAX_OFFSETS else 0)
        ks, at, off = [], [], 0
        for p, t, it in layout:
            if it is None:
                off += t.itemsize
                continue
            if pos + off + t.itemsize > len(raw):
                raise MeshFileError(f"truncated: {name} {done} of {count} is missing")
            k = _list_count(np.frombuffer(raw, t, 1, pos + off)[0], t, name, done, p, 3 if p == index else 0)
            ks.append(k)
            at.append((off, t))
            off += t.itemsize + k * it.itemsize
        rec = off
        fit = min(count - done, (len(raw) - pos) // rec, window)
        if fit == 0:
            raise MeshFileError(f"truncated: {name} {done} of {count} is cut off")
        heads = pos + rec * np.arange(fit)
        run = fit
        for (o, t), k in zip(at, ks):
            cnt = data[((heads[:run] + o)[:, None] + np.arange(t.itemsize)).reshape(-1)].view(t)
            bad = np.flatnonzero(cnt != k)
            if bad.size:
                run = int(bad[0])
        if run == 0:  # (cannot happen: record 0 is where the counts were read)
            raise MeshFileError(f"{name} {done}: list counts could not be decoded")
        window = 2 * window if run == fit else 2 * run + 8
        runs.append((pos, run, ks))
        longest = max(longest, rec)
        pos += run * rec
        done += run
    if not wanted:  # an element mr does not read: only its end was needed
        return {}, pos
    lists = [p for p, _, it in layout if it is not None]
    if chased:
        return _decode_records(data, *_with_runs(runs, layout, chased), layout, wanted, count), pos
    parts = {p: [] for p in wanted}
    record_types = {}  # one record dtype per distinct list counts (faces of alternating sizes reuse two)
    for start, run, ks in runs:
        key = tuple(ks)
        if key not in record_types:
            record_types[key] = _record_dtype(layout, wanted, dict(zip(lists, ks)))
        arr = np.frombuffer(raw, record_types[key], run, start)
        for p in wanted:
            if p in lists:  # a list: its items (integers widened to the mesh's int64 in the same copy)
                items = arr[p].astype(np.int64) if arr[p].dtype.kind in "iu" else np.ascontiguousarray(arr[p])
                parts[p].append(items.reshape(-1))
            else:
                parts[p].append(arr[p])
    table = {}
    for p in wanted:
        values = (np.concatenate(parts[p]) if len(parts[p]) > 1 else parts[p][0]) if runs else np.zeros(0)
        if p in lists:
            j = lists.index(p)
            sizes = np.repeat(np.asarray([ks[j] for _, _, ks in runs], np.int64),
                              np.asarray([run for _, run, _ in runs], np.int64))
            offsets = np.zeros(count + 1, np.int64)
            np.cumsum(sizes, out=offsets[1:])
            table[p] = (values, offsets)
        else:
            table[p] = values
    return table, pos


# The chase (_chase_records) takes over from the run walk after this many runs, if they average
# fewer than CHASE_RUN_LENGTH records and at least CHASE_MIN_RECORDS records are left (1M faces
# with 1 % scattered triangles: 20k runs, 1.9 s walked).
CHASE_AFTER_RUNS = 64
CHASE_RUN_LENGTH = 512
CHASE_MIN_RECORDS = 16384
CHASE_MAX_OFFSETS = 4096  # the widest records the chase takes (uchar-counted faces: 1,021 bytes)
CHASE_BLOCK_SCALE = 0.2  # blocks of 0.2 √count records (1M faces: 0.87 s at 0.2, 0.88 at 0.5, 1.1 at 0.05)


def _record_dtype(layout, wanted, counts: dict) -> np.dtype:
    """The structured dtype of one record whose lists have ``counts`` items (list name -> k):
    the ``wanted`` properties at their byte offsets, the record's whole size as itemsize."""
    fields, off = [], 0  # (name, format, byte offset) of the wanted properties
    for p, t, it in layout:
        if it is None:
            if p in wanted:
                fields.append((p, t, off))
            off += t.itemsize
        else:
            if p in wanted:
                fields.append((p, (it, (counts[p],)), off + t.itemsize))
            off += t.itemsize + counts[p] * it.itemsize
    names, formats, offsets = zip(*fields) if fields else ((), (), ())
    return np.dtype({"names": list(names), "formats": list(formats), "offsets": list(offsets), "itemsize": off})


def _bytes_at(data: np.ndarray, at: np.ndarray, size: int) -> np.ndarray:
    """(k, size) uint8: the ``size`` bytes from each offset ``at`` (k,), all inside ``data``;
    one row copy each from a strided view of every window (not a gather byte by byte)."""
    windows = np.lib.stride_tricks.as_strided(data, shape=(data.size - size + 1, size), strides=(1, 1),
                                              writeable=False)
    return windows[at]


def _longest_record(layout) -> int:
    """Bytes of the longest record the layout allows (every list at its count type's largest
    count; PLY's usual uchar counts: 255 items)."""
    size = 0
    for _, t, it in layout:
        size += t.itemsize
        if it is not None:
            most = np.iinfo(t).max if t.kind in "iu" else 2**31
            size += int(most) * it.itemsize
    return size


def _measure_records(data: np.ndarray, at: np.ndarray, layout, index, n_vertices=None):
    """Byte lengths (k,) int64 and list counts (k, n_lists) int64 of records starting at the
    byte offsets ``at`` (k,), and whether each can be a record: its counts lie in the file, are
    whole numbers (float counts) and reach the minimum (3 for a face's vertex list, else 0),
    and with ``n_vertices``, the first three vertex ids of a face are vertex ids."""
    length = np.zeros(at.size, np.int64)
    ok = np.ones(at.size, bool)
    ks = []
    for p, t, it in layout:
        if it is None:
            length += t.itemsize
            continue
        where = at + length
        inside = where + t.itemsize <= data.size
        ok &= inside
        where = np.where(inside, where, 0)
        # (one-byte counts, PLY's usual uchar: a plain gather)
        cnt = data.take(where).view(t) if t.itemsize == 1 else _bytes_at(data, where, t.itemsize).view(t).reshape(-1)
        if t.kind == "f":
            with np.errstate(invalid="ignore"):  # (chains out of step read any bytes: NaNs too)
                whole = np.isfinite(cnt) & (cnt == np.floor(cnt)) & (np.abs(cnt) < 2.0**40)
            ok &= whole
            cnt = np.where(whole, cnt, 0)
        k = cnt.astype(np.int64)
        ok &= k >= (3 if p == index else 0)
        if p == index and n_vertices is not None:
            # (a chain read out of step with the records reads parts of two ids as one: not an id)
            first = where + t.itemsize
            ok &= first + 3 * it.itemsize <= data.size
            ids = _bytes_at(data, np.where(ok, first, 0), 3 * it.itemsize).view(it)
            ok &= ((ids >= 0) & (ids < n_vertices)).all(axis=1)
        k = np.where(ok, k, 0)
        ks.append(k)
        length += t.itemsize + k * it.itemsize
    ok &= at + length <= data.size  # (the whole record, its last properties too)
    return length, np.stack(ks, axis=1), ok


def _chase_records(data: np.ndarray, pos: int, count: int, layout, index, max_len: int, n_vertices=None):
    """Start bytes and list counts of the ``count`` records from byte ``pos``, in a number of
    numpy steps that grows with the square root of ``count`` (not with its runs).

    The bytes from ``pos`` are cut into blocks. Pass 1 walks, in lockstep over all blocks at
    once, a chain of records from every offset below ``max_len`` into every block (the first
    record of a block starts within one record of its cut) to the block's end, dropping chains
    that read something that is not a record; pass 2 links the blocks, the exit of each one's
    chain from its true entry being the next one's entry, and walks the true chains again,
    keeping their records. Every record is read by the same rules as the run walk, so the
    results are the same.

    Returns
    -------
    (starts (count,) int64, counts (count, n_lists) int64, end) or None
        None if some record is longer than ``max_len`` or not readable (the run walk then
        goes on from where it was, and names the record).
    """
    min_len = sum(t.itemsize for _, t, _ in layout) + 3 * next(
        (it.itemsize for p, _, it in layout if p == index), 0)
    # blocks of about √count records: as many lockstep steps as records in a block
    block = max(4 * max_len, int(CHASE_BLOCK_SCALE * min_len * np.sqrt(count)))
    nb = max(1, -(-(data.size - pos) // block))
    cuts = pos + block * np.arange(nb + 1, dtype=np.int64)
    # pass 1: every chain's exit (the first record start at or after the next cut) and records
    chain = np.arange(nb * max_len, dtype=np.int64)  # (block, offset) as block * max_len + offset
    cur = cuts[chain // max_len] + chain % max_len
    live = cur < data.size
    chain, cur = chain[live], cur[live]
    exits = np.full(nb * max_len, -1, np.int64)
    records = np.zeros(nb * max_len, np.int64)
    # A chain that reaches where another one is, or where another one started, goes on as that
    # one (the chains of a block fall in step with its true one within a few records): it is
    # dropped, and its exit and records are the other's, plus the records it had walked more.
    parent = np.arange(nb * max_len, dtype=np.int64)
    extra = np.zeros(nb * max_len, np.int64)
    while chain.size:
        length, _, ok = _measure_records(data, cur, layout, index, n_vertices)
        chain, cur = chain[ok], cur[ok] + length[ok]
        records[chain] += 1
        out = (cur >= cuts[chain // max_len + 1]) | (cur >= data.size)
        exits[chain[out]] = cur[out]
        chain, cur = chain[~out], cur[~out]
        gone = np.zeros(chain.size, bool)
        rel = cur - cuts[chain // max_len]
        onto = np.flatnonzero(rel < max_len)  # onto the start of a chain of the same block
        if onto.size:
            met = chain[onto] - chain[onto] % max_len + rel[onto]
            parent[chain[onto]], extra[chain[onto]] = met, records[chain[onto]]
            gone[onto] = True
        order = np.argsort(cur, kind="stable")
        same = (cur[order][1:] == cur[order][:-1]) & ~gone[order][1:] & ~gone[order][:-1]
        if same.any():  # onto another chain
            head = np.maximum.accumulate(np.where(np.r_[True, ~same], np.arange(order.size), 0))
            g, m = chain[order[1:][same]], chain[order[head[1:][same]]]
            parent[g], extra[g] = m, records[g] - records[m]
            gone[order[1:][same]] = True
        chain, cur = chain[~gone], cur[~gone]
    # settle every dropped chain from the chain it met (pointer jumping: those may have met others)
    while True:
        up = parent[parent]
        if np.array_equal(up, parent):
            break
        extra += extra[parent]
        parent = up
    exits = exits[parent]
    records = records[parent] + extra
    # link the blocks from the true entry of the first
    entries, takes, total, at = [], [], 0, pos
    for b in range(nb):
        o = at - int(cuts[b])
        if not 0 <= o < max_len:
            return None
        c = b * max_len + o
        n = min(int(records[c]), count - total)
        entries.append(at)
        takes.append(n)
        total += n
        if total == count:
            break
        if exits[c] < 0:
            return None
        at = int(exits[c])
    if total < count:
        return None
    # pass 2: the true chains again, keeping their records (block-major, so in file order); pass 1
    # read every one of them (each chain's, or the one it went on as), so no vertex ids again
    entries, takes = np.asarray(entries, np.int64), np.asarray(takes, np.int64)
    steps = int(takes.max())
    starts = np.empty((entries.size, steps), np.int64)
    counts = np.empty((entries.size, steps, sum(it is not None for _, _, it in layout)), np.int64)
    cur, act = entries.copy(), np.arange(entries.size)
    for j in range(steps):
        act = act[takes[act] > j]
        length, ks, ok = _measure_records(data, cur[act], layout, index)
        if not ok.all():
            return None
        starts[act, j] = cur[act]
        counts[act, j] = ks
        cur[act] += length
    keep = np.arange(steps) < takes[:, None]
    end = int(cur[entries.size - 1])
    return starts[keep], counts[keep], end


def _with_runs(runs, layout, chased):
    """Start bytes and list counts of every record: the walked runs', then the chased ones."""
    if not runs:
        return chased[0], chased[1]
    ks = np.array([k for _, _, k in runs], np.int64)
    n = np.array([r for _, r, _ in runs], np.int64)
    size = sum(t.itemsize for _, t, _ in layout) + ks @ np.array([it.itemsize for _, _, it in layout if it is not None])
    first = np.repeat(np.array([s for s, _, _ in runs], np.int64), n)
    within = np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)
    starts = first + within * np.repeat(size, n)
    return np.concatenate([starts, chased[0]]), np.concatenate([np.repeat(ks, n, axis=0), chased[1]])


def _decode_records(data, starts, counts, layout, wanted, count):
    """The wanted properties of records at byte offsets ``starts`` (count,) with list counts
    ``counts`` (count, n_lists): one structured gather per distinct list counts (a few for any
    mesh: faces of 3 and 4 corners make two), written into each record's place."""
    lists = [p for p, _, it in layout if it is not None]
    # (the counts of a record as one number: a 1-D unique, where rows sort several times slower)
    key = counts[:, 0].copy()
    for j in range(1, counts.shape[1]):
        key = key * (int(counts[:, j].max()) + 1) + counts[:, j]
    _, first, which = np.unique(key, return_index=True, return_inverse=True)
    keys = counts[first]
    sizes = {p: counts[:, j] for j, p in enumerate(lists)}
    offsets = {p: np.concatenate([[0], np.cumsum(sizes[p])]) for p in lists}
    table = {}
    for p in wanted:
        if p in lists:
            it = next(it for q, _, it in layout if q == p)
            table[p] = np.empty(int(offsets[p][-1]), np.int64 if it.kind in "iu" else it.newbyteorder("="))
        else:
            t = next(t for q, t, _ in layout if q == p)
            table[p] = np.empty(count, t.newbyteorder("="))
    for g, key in enumerate(keys):
        rows = np.flatnonzero(which == g)
        kk = dict(zip(lists, key.tolist()))
        dt = _record_dtype(layout, wanted, kk)
        arr = _bytes_at(data, starts[rows], dt.itemsize).view(dt).reshape(-1)
        for p in wanted:
            if p in lists:
                k = kk[p]
                table[p][(offsets[p][rows, None] + np.arange(k)).reshape(-1)] = arr[p].reshape(-1)
            else:
                table[p][rows] = arr[p]
    return {p: (table[p], offsets[p]) if p in lists else table[p] for p in wanted}


def _read_ply_ascii(body: bytes, elements, header_lines: int = 0) -> dict:
    """The wanted properties (:func:`_ply_wanted`) of every element of an ASCII PLY body, one
    record per line (``header_lines`` lines after the file's start, for messages)."""
    w = _Words(body, line0=header_lines)
    first = w.heads
    line_len = _line_lengths(first, w.size)
    row = 0
    tables = {}
    for name, count, props in elements:
        if row + count > first.size:
            raise MeshFileError(f"truncated: element '{name}' announces {count} rows, {first.size - row} left")
        starts = first[row : row + count]
        lens = line_len[row : row + count]
        row += count
        wanted = _ply_wanted(name, count, props)
        if wanted:
            tables[name] = _ascii_records(w, name, props, wanted, starts, lens)
    return tables


def _ascii_records(w: _Words, name: str, props, wanted: set, starts: np.ndarray, lens: np.ndarray) -> dict:
    """The ``wanted`` properties of the ASCII records of element ``name`` (line ``r`` starts at
    word ``starts[r]`` and has ``lens[r]`` words).

    Without lists, property ``j`` is word ``j`` of every line. A list takes ``1 + count`` words,
    so the words of the properties after it move per line: the position of each property is
    an array over the lines, advanced one property at a time (a few numpy steps per property).
    """
    end = starts + lens
    table, col = {}, {}
    if not any(_is_list(t) for _, t in props):
        short = lens < len(props)
        if np.any(short):
            v = int(np.flatnonzero(short)[0])
            raise MeshFileError(f"{name} {v} has {lens[v]} values; the header declares {len(props)} (truncated or malformed "
                                f"line {w.line(starts[v])})")
        col = {p: starts + j for j, (p, _) in enumerate(props)}
    else:
        at = starts
        for j, (p, t) in enumerate(props):
            short = at >= end  # the property's (first) word is not on the line
            if np.any(short):
                v = int(np.flatnonzero(short)[0])
                raise MeshFileError(f"{name} {v} has {lens[v]} values, too few for its properties up to '{p}' "
                                    f"(truncated or malformed line {w.line(starts[v])})")
            if not _is_list(t):
                col[p] = at
                at = at + 1
            elif p in wanted:  # the face's vertex index list
                values, offsets, _ = _counted_faces(w, at, end - at, floats=np.dtype(t[2]).kind == "f")
                table[p] = (values, offsets)
                at = at + 1 + np.diff(offsets)
            else:  # a list mr does not read: only its count, to find the next property
                k, bad = _parse_ints(w.buf, w.start[at], w.end[at])
                if bad >= 0:
                    raise MeshFileError(f"{name} {bad}: list '{p}' count {w.show(at[bad])} is not an integer "
                                        f"(line {w.line(at[bad])})")
                if np.any(k < 0):
                    v = int(np.flatnonzero(k < 0)[0])
                    raise MeshFileError(f"{name} {v}: list '{p}' has a negative count ({k[v]}; line {w.line(starts[v])})")
                at = at + 1 + k
        short = at > end
        if np.any(short):
            v = int(np.flatnonzero(short)[0])
            raise MeshFileError(f"{name} {v} has {lens[v]} values; its lists need {at[v] - starts[v]} "
                                f"(truncated or malformed line {w.line(starts[v])})")
    if "x" in wanted:
        xyz = _floats(w, np.stack([col["x"], col["y"], col["z"]], axis=1).reshape(-1), name, 3).reshape(-1, 3)
        table.update(x=xyz[:, 0], y=xyz[:, 1], z=xyz[:, 2])
    for p in wanted - {"x", "y", "z"} - set(table):
        table[p] = _floats(w, col[p], f"{name} {p}")
    return table


def _write_ply(path: Path, mesh: Mesh, binary: bool):
    sizes = mesh.face_sizes
    if sizes.size and sizes.max() > 255:
        raise MeshError(f"face {int(np.argmax(sizes))} has {sizes.max()} vertices; PLY lists hold at most 255")
    vcrease = mesh._vertex_sharpness is not None
    sharp = mesh.sharp_edges
    header = (
        "ply\n"
        f"format {'binary_little_endian' if binary else 'ascii'} 1.0\n"
        "comment written by mr\n"
        f"element vertex {mesh.n_vertices}\n"
        "property double x\nproperty double y\nproperty double z\n"
        + ("property double crease\n" if vcrease else "")
        + f"element face {mesh.n_faces}\n"
        "property list uchar int vertex_indices\n"
        + (f"element edge {sharp.size}\nproperty int vertex1\nproperty int vertex2\nproperty double crease\n"
           if sharp.size else "")
        + "end_header\n"
    )
    V = np.c_[mesh.vertices, mesh.vertex_sharpness] if vcrease else mesh.vertices
    # (the edge topology only when there are sharp edges to write: on 4.9M quads it is seconds
    # and gigabytes of temporaries)
    ends, vals = (mesh.edges[sharp], mesh.edge_sharpness[sharp]) if sharp.size else (np.zeros((0, 2), np.int64), np.zeros(0))
    if not binary:
        edges = np.empty((vals.size, 3), object)  # (ids as ints, sharpness as its repr)
        edges[:, 0], edges[:, 1], edges[:, 2] = ends[:, 0].tolist(), ends[:, 1].tolist(), vals.tolist()
        _write_text(path, itertools.chain([header], _format_rows("", V), _format_faces("", mesh, 0, True),
                                          _format_rows("", edges, ["%d", "%d", "%r"])))
        return
    with open(path, "wb") as f:
        f.write(header.encode("ascii"))
        f.write(np.ascontiguousarray(V, dtype="<f8").data)  # (the buffer itself: no bytes copy)
        f.write(_ply_face_records(mesh, sizes).data)
        if sharp.size:
            rec = np.zeros(sharp.size, np.dtype([("a", "<i4"), ("b", "<i4"), ("s", "<f8")]))
            rec["a"], rec["b"], rec["s"] = ends[:, 0], ends[:, 1], vals
            f.write(rec.data)


def _ply_face_records(mesh: Mesh, sizes: np.ndarray) -> np.ndarray:
    """The binary PLY face list, ``[k, i0 .. ik-1]`` per face (uchar count, int32 indices), as
    one contiguous array: a record array when every face has the same size, else bytes
    scattered into place."""
    m = mesh.n_faces
    if m and mesh.is_uniform:
        k = int(sizes[0])
        rec = np.empty(m, np.dtype([("k", "u1"), ("i", "<i4", (k,))], align=False))
        rec["k"] = k
        rec["i"] = mesh.face_indices.reshape(m, k)
        return rec
    c = mesh.n_corners
    rec_start = mesh.face_offsets[:-1] * 4 + np.arange(m)  # byte offset of each face record
    buf = np.zeros(c * 4 + m, np.uint8)
    buf[rec_start] = sizes.astype(np.uint8)
    corner_byte = np.repeat(rec_start + 1, sizes) + 4 * mesh.corner_local
    idx_bytes = mesh.face_indices.astype("<i4").view(np.uint8).reshape(-1, 4)
    buf[(corner_byte[:, None] + np.arange(4)).reshape(-1)] = idx_bytes.reshape(-1)
    return buf


# ---------------------------------------------------------------------------------- VTK
def _write_vtk(path: Path, mesh: Mesh, binary: bool, suffix: str | None = None):
    """Legacy VTK or XML VTP (``suffix``, default the suffix of ``path``), through pyvista.

    Raises
    ------
    MeshFileError
        If VTK would write a file it cannot read back: a VTP with a vertex whose length is
        beyond float64, or an ASCII legacy VTK with a coordinate that rounds past it.
    """
    suffix = suffix or path.suffix.lower()
    if suffix == ".vtk" and not binary:
        _check_legacy_ascii_range(mesh.vertices)
    data = mesh.to_pyvista()
    if suffix == ".vtp":
        _cache_points_norm_range(data, mesh.vertices)
    if path.suffix.lower() == suffix:
        data.save(str(path), binary=binary)
    else:
        # the temporary file has the suffix of a symlink's target (m.vtk -> data.bin), and pyvista
        # picks its writer by the suffix: write a side file with the right one, then move it over
        side = path.with_name(path.name + suffix)
        try:
            data.save(str(side), binary=binary)
            os.replace(side, path)
        finally:
            side.unlink(missing_ok=True)
    if suffix == ".vtp":
        from vtkmodules.vtkCommonCore import vtkDataArray

        # (in case a VTK version recomputes the range instead of using the cache: a file that
        # would not read back is an error, and atomic_path leaves the previous file in place)
        info = data.GetPoints().GetData().GetInformation()
        if info.Has(vtkDataArray.L2_NORM_RANGE()) and not np.all(np.isfinite(info.Get(vtkDataArray.L2_NORM_RANGE()))):
            raise MeshFileError(f"VTK wrote an infinite range of vertex lengths, which it cannot read back; write "
                                f"{_EXACT_FORMATS} instead")


_EXACT_FORMATS = "PLY or OBJ, which keep every float64 bit-exact,"

# VTK computes a vector's length as sqrt(x² + y² + z²): the squares can overflow for coordinates
# beyond sqrt(max / 3) = 7.7e153 (with a margin for the sum's rounding)
_NORM_SAFE = 1e153


def _cache_points_norm_range(data, vertices: np.ndarray) -> None:
    """Store the range of the vertex lengths in the points array of ``data``, computed without
    overflow, where VTK's own would overflow.

    The XML writer records that range (the ``L2_NORM_RANGE`` information key) in the file, and
    the XML reader rejects the file when a value is ``inf``: VTK's sum of squares overflows for
    coordinates beyond 7.7e153, where the length itself is still finite. VTK uses a range cached
    after the array's last change instead of computing it.

    Raises
    ------
    MeshFileError
        If a vertex's length itself exceeds float64 (no range could be written), naming it.
    """
    if vertices.size == 0 or max(vertices.max(), -vertices.min()) <= _NORM_SAFE:
        return
    from vtkmodules.vtkCommonCore import vtkDataArray

    with np.errstate(over="ignore"):  # (hypot scales, so only a length beyond float64 is inf)
        norm = np.hypot(np.hypot(vertices[:, 0], vertices[:, 1]), vertices[:, 2])
    if not np.all(np.isfinite(norm)):
        v = int(np.flatnonzero(~np.isfinite(norm))[0])
        raise MeshFileError(f"vertex {v} at ({', '.join('%.17g' % x for x in vertices[v])}) is longer than the largest "
                            f"float64; a VTP file records the range of the vertex lengths and VTK could not read it back: "
                            f"write {_EXACT_FORMATS} instead")
    # the key is written with 11 significant digits: a length within 5e297 of the largest
    # float64 would be written rounded past it, so it is recorded as the 11-digit number below
    # (as close as the file's 11 digits are to any length)
    hi = min(float(norm.max()), _LARGEST_11_DIGITS)
    data.GetPoints().GetData().GetInformation().Set(vtkDataArray.L2_NORM_RANGE(), (float(norm.min()), hi), 2)


# VTK prints doubles in ASCII with "%.11g": the largest 11-digit number below the largest float64
# (1.7976931348623157e308); only a coordinate above it can be printed rounded past it
_LARGEST_11_DIGITS = 1.7976931348e308


def _check_legacy_ascii_range(vertices: np.ndarray) -> None:
    """VTK's legacy ASCII writer prints 11 significant digits, so a coordinate within 5e297 of
    the largest float64 is written rounded past it, and the reader drops every point ("No points
    read!"): refuse such a mesh, naming the vertex."""
    big = np.flatnonzero(np.abs(vertices.reshape(-1)) > _LARGEST_11_DIGITS)  # the only ones that can round up
    for k in big.tolist():  # (a handful at most)
        x = float(vertices.reshape(-1)[k])
        if not np.isfinite(float("%.11g" % x)):
            raise MeshFileError(f"vertex {k // 3} has coordinate {x!r}, which ASCII VTK writes rounded to 11 digits, "
                                f"beyond the largest float64, and cannot read back: write binary VTK, or "
                                f"{_EXACT_FORMATS} instead")


def _check_legacy_ascii_points(path: Path, finite: bool = False) -> None:
    """VTK's legacy ASCII reader fills a POINTS block cut short by the end of the file without
    any message; check that the file holds the announced number of coordinates.

    With ``finite`` (after VTK failed: it reads no points at all when one overflows, and says
    only "No points read!"), also check that every coordinate is a finite float64, naming the
    point of the first that is not.
    """
    with open(path, "rb") as f:
        head = f.read(256)
    lines = head.split(b"\n")
    if len(lines) < 3 or lines[2].strip().upper() != b"ASCII":
        return
    data = path.read_bytes()
    at = data.find(b"\nPOINTS ")
    if at < 0:
        return
    words = data[at + 1 :].split(maxsplit=3)
    if len(words) < 3 or not words[1].isdigit():
        raise MeshFileError("malformed POINTS header")
    n = int(words[1])
    body = words[3].split(maxsplit=3 * n) if len(words) > 3 else []
    coords = body[: 3 * n]
    if len(coords) < 3 * n:
        raise MeshFileError(f"truncated: POINTS announces {n} points, the file holds {len(coords) // 3}")
    last = coords[-1] if coords else b"0"
    trailing = len(body) == 3 * n  # the file ends right after the coordinates
    if trailing and not data.endswith((b"\n", b" ")):
        raise MeshFileError(f"truncated: the file ends inside point {n - 1} ({last.decode(errors='replace')!r})")
    if finite and coords:
        try:
            values = np.array(coords).astype(np.float64)  # (overflow gives inf)
        except ValueError:  # words that are not numbers: VTK's own message says enough
            return
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            k = int(bad[0])
            raise MeshFileError(f"point {k // 3}: coordinate {coords[k].decode(errors='backslashreplace')[:40]!r} is not "
                                f"a finite float64 (VTK reads no points then)")


def _read_vtk(path: Path):
    """Read legacy VTK / XML VTP with VTK's own readers, turning every VTK error or warning
    (truncated binary data, bad XML, size mismatches) into a MeshFileError.

    We call the readers directly instead of ``pyvista.read`` so that VTK's messages are caught
    (``pyvista.VtkErrorCatcher``) instead of printed to stderr and the log: VTK reports a
    truncated binary legacy file only as a warning and returns the points it got, which would
    otherwise be a silently wrong mesh.
    """
    import pyvista as pv

    if path.suffix.lower() == ".vtp":
        from vtkmodules.vtkIOXML import vtkXMLPolyDataReader as Reader
    else:
        from vtkmodules.vtkIOLegacy import vtkDataSetReader as Reader
    reader = Reader()
    reader.SetFileName(str(path))
    if path.suffix.lower() == ".vtk":
        reader.ReadAllScalarsOn()
    from vtkmodules.vtkCommonCore import vtkLogger

    if path.suffix.lower() == ".vtk":
        _check_legacy_ascii_points(path)
    # VTK also prints every message to stderr through vtkLogger: mute it while we read (the
    # messages are caught below and become the MeshFileError), then restore the cutoff
    cutoff = vtkLogger.GetCurrentVerbosityCutoff()
    vtkLogger.SetStderrVerbosity(vtkLogger.VERBOSITY_OFF)
    try:
        with pv.VtkErrorCatcher(send_to_logging=False) as catcher:
            reader.Update()
    finally:
        vtkLogger.SetStderrVerbosity(cutoff)
    if catcher.events:
        if path.suffix.lower() == ".vtk":
            _check_legacy_ascii_points(path, finite=True)
        msg = str(catcher.events[0].message if hasattr(catcher.events[0], "message") else catcher.events[0])
        msg = " ".join(msg.split())[:200]
        raise MeshFileError(f"VTK could not read it: truncated or corrupt ({msg})")
    out = reader.GetOutput()
    if out is None or out.GetNumberOfPoints() == 0:
        raise MeshFileError("no points (empty, truncated or not a VTK file)")
    data = pv.wrap(out)
    m = Mesh.from_pyvista(data, validate=False)
    return m.vertices, m.face_indices, m.face_offsets
