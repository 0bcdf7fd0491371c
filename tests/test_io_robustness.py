"""Robustness of mr.io on real-world files: bytes of any encoding in comments and names, huge
coordinates in VTK/VTP files, malformed OFF count lines, and errors that name the line."""

import warnings

import numpy as np
import pytest

import mr
from mr import shapes

TRI_V = b"v 0 0 0\nv 1 0 0\nv 0 1 0\n"
TRI = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]


def _read(tmp_path, name, data):
    p = tmp_path / name
    p.write_bytes(data)
    return mr.read_mesh(p)


def _fails(tmp_path, name, data, match):
    with pytest.raises(mr.MeshFileError, match=match) as info:
        _read(tmp_path, name, data)
    return str(info.value)


# ---- bytes that are not UTF-8 (Windows-1252 exporters) in comments and names
@pytest.mark.parametrize(
    "name,data",
    [
        ("comment.obj", b"# exported by Caf\xe9 3D\n" + TRI_V + b"f 1 2 3\n"),
        ("group.obj", TRI_V + b"g Geh\xe4use\nf 1 2 3\n"),
        ("material.obj", b"mtllib M\xfcller.mtl\n" + TRI_V + b"usemtl Stra\xdfe\no \x93quoted\x94\nf 1 2 3\n"),
        ("trailing_comment.obj", b"v 0 0 0 # na\xefve\nv 1 0 0\nv 0 1 0\nf 1 2 3 # \xff\xfe\n"),
        ("crlf.obj", (b"# caf\xe9\n" + TRI_V + b"g \xe9t\xe9\nf 1 2 \\\n 3\n").replace(b"\n", b"\r\n")),
        ("utf8.obj", "# café\n".encode() + TRI_V + "g Gehäuse\nf 1 2 3\n".encode()),
        ("comment.off", b"OFF\n# caf\xe9\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"),
        ("trailing_comment.off", b"OFF # \xe9\n3 1 0 # \xe9\n0 0 0\n1 0 0 # \xe9\n0 1 0\n3 0 1 2\n"),
        ("comment.ply", b"ply\nformat ascii 1.0\ncomment Caf\xe9\nelement vertex 3\nproperty float x\nproperty float y\n"
                        b"property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
                        b"0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"),
    ],
)
def test_non_utf8_bytes_in_comments_and_names_are_read(tmp_path, name, data):
    m = _read(tmp_path, name, data)
    np.testing.assert_array_equal(m.vertices, TRI)
    assert m.face_list() == [[0, 1, 2]]


@pytest.mark.parametrize(
    "name,data,match",
    [
        # inside a number: the item, the line and the offending byte
        ("num.obj", b"# \xe9\nv 0 0 0\nv 1 0 0\nv 0 1\xe9 0\nf 1 2 3\n", r"vertex 2: '1\\xe9' is not a number \(line 4\)"),
        ("idx.obj", TRI_V + b"g \xe9\nf 1 2 3\xe9\n", r"face 0: vertex index '3\\xe9' is not an integer \(line 5\)"),
        ("num.off", b"OFF\n3 1 0\n0 0 0\n1 \xe90 0\n0 1 0\n3 0 1 2\n", r"vertex 1: '\\xe90' is not a number \(line 4\)"),
        ("idx.off", b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 \xb2\n", r"corner 2: '\\xb2' is not an integer.*line 6"),
        ("utf8.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 ²\n".encode(), r"corner 2: '²' is not an integer.*line 6"),
        # inside a keyword: a no-break space (Windows-1252 or UTF-8) before 'v' would hide the
        # vertex (an unknown keyword) and shift every later index
        ("nbsp.obj", b"v 0 0 0\n\xa0v 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\n", r"line 2: '\\xa0v' is not an OBJ keyword"),
        ("nbsp8.obj", "v 0 0 0\nv 1 0 0\n\u00a0v 0 1 0\nv 1 1 0\nf 1 2 3\n".encode(), r"line 3: '\\xa0v' is not an OBJ keyword"),
        ("accent.obj", TRI_V + b"f\xe9 1 2 3\n", r"line 4: 'f\\xe9' is not an OBJ keyword"),
    ],
)
def test_non_ascii_bytes_in_numbers_and_keywords_name_the_line(tmp_path, name, data, match):
    msg = _fails(tmp_path, name, data, match)
    assert "codec" not in msg and "in position" not in msg  # (a decoder's byte offset)


def test_line_numbers_count_the_files_lines(tmp_path):
    # comments, blank lines, CRLF, lone CR and joined continuation lines all keep the count right
    base = b"# head\n\nv 0 0 0\nf 1 \\\n 2 \\\n 3\nv 1 0 0\nv 0 1 0\n\nv 1 x 0\n"
    _fails(tmp_path, "a.obj", base, r"vertex 3: 'x' is not a number \(line 10\)")
    _fails(tmp_path, "b.obj", base.replace(b"\n", b"\r\n"), r"vertex 3: 'x' is not a number \(line 10\)")
    _fails(tmp_path, "c.obj", base.replace(b"\n", b"\r"), r"vertex 3: 'x' is not a number \(line 10\)")
    _fails(tmp_path, "d.obj", TRI_V + b"f 1 \\\n 2 \\\n 0\n", r"face 0 uses vertex index 0.*line 6")
    _fails(tmp_path, "e.obj", TRI_V + b"f 1 \\\n 2 \\\n 7\n", r"face 0 refers to vertex 6 .*line 6")
    _fails(tmp_path, "f.obj", b"v 0 0\n", r"vertex 0 has 2 coordinates.*line 1")
    _fails(tmp_path, "g.off", b"OFF\n# c\n3 1 0\n0 0 0\n1 0\n0 1 0\n3 0 1 2\n", r"vertex 1 has 2 coordinates.*line 5")
    _fails(tmp_path, "h.off", b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n2 0 1\n", r"face 0 has 2 vertices.*line 6")
    _fails(tmp_path, "i.off", b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1\n", r"face 0 announces 3 vertices.*line 6")


# ---- OFF count line
@pytest.mark.parametrize(
    "data,line,held",
    [
        (b"OFF\n3 1\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", 2, "3 1"),
        (b"OFF\n# counts:\n3 1 # no edges\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", 3, "3 1"),
        (b"OFF 3 1\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", 1, "3 1"),
        (b"OFF\n3\n1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", 2, "3"),
        (b"OFF\r\n3 1\r\n0 0 0\r\n1 0 0\r\n0 1 0\r\n3 0 1 2\r\n", 2, "3 1"),
    ],
)
def test_off_count_line_without_edge_count_names_the_line(tmp_path, data, line, held):
    msg = _fails(tmp_path, "m.off", data, rf"line {line}: the count line '{held}' holds")
    assert "'n_vertices n_faces n_edges'" in msg and "coordinates" not in msg


def test_off_counts_on_the_header_line_still_read(tmp_path):
    for data in (b"OFF 3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"):
        m = _read(tmp_path, "m.off", data)
        np.testing.assert_array_equal(m.vertices, TRI)
    _fails(tmp_path, "t.off", b"OFF\n", "truncated header")


# ---- ASCII PLY: a bad index names the face, its corner and the file's line
PLY_HEAD = (b"ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
            b"element face 2\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n")


@pytest.mark.parametrize("word", [b"2.5", b"2.0", b"two", b"2\xe9"])
def test_ascii_ply_bad_index_names_face_and_corner(tmp_path, word):
    data = PLY_HEAD + b"3 0 1 2\n4 0 1 " + word + b" 3\n"
    _fails(tmp_path, "m.ply", data, r"corner 5: .* is not an integer \(face 1, position 2 \(0-based\) in its list of 4; "
                                    r"line 15\)")


def test_ascii_ply_short_record_names_the_line(tmp_path):
    _fails(tmp_path, "m.ply", PLY_HEAD.replace(b"1 1 0\n", b"1 1\n") + b"3 0 1 2\n3 0 2 3\n",
           r"vertex 2 has 2 values.*line 12")
    _fails(tmp_path, "n.ply", PLY_HEAD.replace(b"\n", b"\r\n") + b"3 0 1 2\r\n3 0 2 x\r\n", r"corner 5: 'x'.*line 15")


# ---- huge coordinates in VTK and VTP files
def _huge(scale=1e200):
    m = shapes.cube()
    return m.with_vertices(m.vertices * scale)


@pytest.mark.parametrize("binary", [True, False])
@pytest.mark.parametrize(
    "make",
    [lambda: _huge(1e200), lambda: _huge(1e154), lambda: _huge(-1e300),
     lambda: _set(shapes.cube(), (3, 1), np.finfo(float).max), lambda: _set(shapes.cube(), (5, 2), -1.79e308)],
)
def test_vtp_with_huge_coordinates_reads_back_exactly(tmp_path, binary, make):
    # the XML writer records the range of the vertex lengths, and VTK's sum of squares
    # overflowed to inf, which its reader then rejected
    m = make()
    p = tmp_path / "m.vtp"
    mr.write_mesh(p, m, binary=binary)
    assert b"inf" not in p.read_bytes().split(b"<AppendedData")[0]
    r = mr.read_mesh(p)
    np.testing.assert_array_equal(r.vertices, m.vertices)
    assert r.face_list() == m.face_list()


def _set(m, at, value):
    v = m.vertices.copy()
    v[at] = value
    return m.with_vertices(v)


def test_vtp_refuses_a_vertex_longer_than_float64_and_keeps_the_old_file(tmp_path):
    m = _set(_set(shapes.cube(), (6, 0), 1.5e308), (6, 1), 1.5e308)
    p = tmp_path / "m.vtp"
    mr.write_mesh(p, shapes.cube())
    before = p.read_bytes()
    with pytest.raises(mr.MeshFileError, match=r"vertex 6 at \(1.5e\+308, 1.5e\+308, .*PLY or OBJ"):
        mr.write_mesh(p, m)
    assert p.read_bytes() == before
    for ext in (".ply", ".obj", ".vtk"):  # the formats it suggests (and binary VTK) keep it exactly
        q = tmp_path / f"m{ext}"
        mr.write_mesh(q, m)
        np.testing.assert_array_equal(mr.read_mesh(q).vertices, m.vertices)


def test_ascii_vtk_refuses_coordinates_that_round_past_float64(tmp_path):
    m = _set(shapes.cube(), (3, 1), np.finfo(float).max)
    p = tmp_path / "m.vtk"
    with pytest.raises(mr.MeshFileError, match=r"vertex 3 has coordinate 1\.7976931348623157e\+308.*binary VTK"):
        mr.write_mesh(p, m, binary=False)
    assert not p.exists()
    mr.write_mesh(p, m)  # binary legacy VTK keeps it
    np.testing.assert_array_equal(mr.read_mesh(p).vertices, m.vertices)
    big = _set(shapes.cube(), (3, 1), 1.79e308)  # 11 digits still below the largest float64
    mr.write_mesh(p, big, binary=False)
    np.testing.assert_array_equal(mr.read_mesh(p).vertices, big.vertices)


def test_ascii_vtk_with_an_overflowing_coordinate_names_the_point(tmp_path):
    text = (b"# vtk DataFile Version 5.1\nvtk output\nASCII\nDATASET POLYDATA\nPOINTS 3 double\n"
            b"0 0 0 1 0 0 0 1.7976931349e+308 0\nPOLYGONS 2 3\nOFFSETS vtktypeint64\n0 3\n"
            b"CONNECTIVITY vtktypeint64\n0 1 2\n")
    _fails(tmp_path, "m.vtk", text, r"point 2: coordinate '1\.7976931349e\+308' is not a finite float64")
    m = _read(tmp_path, "ok.vtk", text.replace(b"1.7976931349e+308", b"1"))
    np.testing.assert_array_equal(m.vertices, TRI)


def test_creases_that_a_format_cannot_hold_are_warned_about_and_strips_are_refused(tmp_path):
    creased = mr.shapes.cube().with_sharpness(edge_sharpness=([[0, 1]], [2.0]))
    for suffix in (".obj", ".off", ".vtk", ".vtp"):
        with pytest.warns(mr.FormatWarning, match=rf"{suffix[1:].upper()}\) cannot hold creases: the mesh's 1 sharp edge"):
            mr.write_mesh(tmp_path / f"c{suffix}", creased)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        mr.write_mesh(tmp_path / "c.ply", creased)  # (PLY keeps them: no warning)
        mr.write_mesh(tmp_path / "plain.obj", mr.shapes.cube())
    assert mr.read_mesh(tmp_path / "c.ply").edge_sharpness.max() == 2.0
    strips = (b"ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
              b"element tristrips 1\nproperty list int int vertex_indices\nend_header\n"
              b"0 0 0\n1 0 0\n0 1 0\n1 1 0\n4 0 1 2 3\n")
    (tmp_path / "strips.ply").write_bytes(strips)
    with pytest.raises(mr.MeshFileError, match="strips.ply: the file holds triangle strips"):
        mr.read_mesh(tmp_path / "strips.ply")


def test_binary_ply_with_int_counts_and_one_long_polygon_is_read_in_blocks(tmp_path):
    # one 2000-gon among alternating quads and triangles, list counts stored as int: the chase
    # failed on the long record once and the rest was walked one face a step (1M faces: 26 s)
    n = 60_000
    sizes = np.where(np.arange(n) % 2, 3, 4)
    sizes[1000] = 2000
    V = np.random.default_rng(0).random((2001, 3)).astype("<f4")
    header = (f"ply\nformat binary_little_endian 1.0\nelement vertex {V.shape[0]}\nproperty float x\n"
              f"property float y\nproperty float z\nelement face {n}\nproperty list int int vertex_indices\n"
              f"end_header\n").encode()
    record = {k: np.array([k], "<i4").tobytes() + np.arange(k, dtype="<i4").tobytes() for k in (3, 4, 2000)}
    path = tmp_path / "long.ply"
    path.write_bytes(header + V.tobytes() + b"".join(record[k] for k in sizes.tolist()))
    mesh = mr.read_mesh(path)
    np.testing.assert_array_equal(mesh.face_sizes, sizes)
    np.testing.assert_array_equal(mesh.face(1000), np.arange(2000))
    np.testing.assert_array_equal(mesh.face(n - 1), np.arange(3))
