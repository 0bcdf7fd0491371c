"""IO: polygons and float64 coordinates survive every format; bad files give MeshFileError."""

import numpy as np
import pytest

import mr
from mr import shapes

FORMATS = [".obj", ".ply", ".off", ".vtk", ".vtp"]


@pytest.mark.parametrize("ext", FORMATS)
@pytest.mark.parametrize("binary", [True, False])
def test_round_trip_keeps_polygons_and_bits(tmp_path, ext, binary):
    m = shapes.mixed_patch()
    m = m.with_vertices(m.vertices + np.random.default_rng(0).random(m.vertices.shape) / 3)
    p = tmp_path / f"m{ext}"
    mr.write_mesh(p, m, binary=binary)
    r = mr.read_mesh(p)
    tol = 0 if (binary or ext in (".obj", ".off", ".ply")) else 1e-9  # ASCII legacy VTK prints 11 digits
    np.testing.assert_allclose(r.vertices, m.vertices, rtol=0, atol=tol)
    np.testing.assert_array_equal(r.face_indices, m.face_indices)
    np.testing.assert_array_equal(r.face_offsets, m.face_offsets)


@pytest.mark.parametrize("ext", FORMATS)
def test_real_quad_mesh_round_trip(tmp_path, ext, bunny_quads):
    fine = mr.catmull_clark(bunny_quads)
    p = tmp_path / f"bunny{ext}"
    mr.write_mesh(p, fine)
    r = mr.read_mesh(p)
    np.testing.assert_array_equal(r.vertices, fine.vertices)
    np.testing.assert_array_equal(r.faces, fine.faces)


def test_reads_pymeshlab_samples():
    from mr import datasets

    b = mr.read_mesh(datasets.scan_path("bunny"))
    assert b.n_faces == 56172 and b.is_manifold
    assert mr.read_mesh(datasets.scan_path("bone")).n_faces == 3022
    # textured OBJ: vertices are not split at texture seams (VTK's reader gives 29,997 points)
    import pymeshlab
    import pathlib

    tex = pathlib.Path(pymeshlab.__file__).parent / "tests" / "sample_meshes" / "bunny10k_textured.obj"
    t = mr.read_mesh(tex)
    assert t.n_vertices == 5051 and t.n_faces == 9999


def test_obj_features(tmp_path):
    p = tmp_path / "f.obj"
    p.write_text("# comment\nv 0 0 0\nv 1 0 0 # trailing\nv 1 1 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1 4//1\nf -4 -2 -1\n")
    m = mr.read_mesh(p)
    assert m.face_list() == [[0, 1, 2, 3], [0, 2, 3]]


def test_mixed_binary_ply_is_vectorized_and_exact(tmp_path):
    # faces of alternating sizes: walked in runs of equal size
    m = mr.catmull_clark(shapes.mixed_patch(), 1)
    tri = m.triangulate()
    mixed = mr.Mesh(tri.vertices, m.face_list()[:10] + tri.face_list()[:7] + m.face_list()[10:])
    p = tmp_path / "mixed.ply"
    mr.write_mesh(p, mixed)
    r = mr.read_mesh(p)
    assert r.face_list() == mixed.face_list()


@pytest.mark.parametrize("make", [lambda: mr.catmull_clark(shapes.torus(5, 4), 1),
                                  lambda: mr.catmull_clark(shapes.torus(5, 4), 1).triangulate()])
def test_uniform_binary_ply_faces_are_the_plain_records(tmp_path, make):
    """One record array for same-size faces: the bytes of [k, i0..ik-1] per face, and no edge
    topology computed for a mesh without creases."""
    import struct

    mesh = make().with_vertices(make().vertices)  # (a fresh topology cache)
    p = tmp_path / "u.ply"
    mr.write_mesh(p, mesh)
    assert "_edge_data" not in mesh._topology.__dict__
    faces = b"".join(struct.pack(f"<B{len(f)}i", len(f), *f) for f in mesh.face_list())
    data = p.read_bytes()
    assert data.endswith(faces)
    r = mr.read_mesh(p)
    assert np.array_equal(r.vertices, mesh.vertices) and r.face_list() == mesh.face_list()


@pytest.mark.parametrize("ext", [".obj", ".off"])
def test_text_writers_in_chunks_are_exact_and_skip_the_edges(tmp_path, monkeypatch, ext):
    """Chunks of a few rows (faces of three sizes across their boundaries) give the whole
    file; OFF's edge count, which readers ignore, is 0 and no edge topology is computed."""
    from mr import io as mio

    monkeypatch.setattr(mio, "TEXT_ROWS", 4)
    base = shapes.mixed_patch()
    mesh = base.with_vertices(base.vertices * 1.2345678901234567 - 0.1)
    p = tmp_path / f"m{ext}"
    mr.write_mesh(p, mesh)
    assert "_edge_data" not in mesh._topology.__dict__
    r = mr.read_mesh(p)
    assert np.array_equal(r.vertices, mesh.vertices) and r.face_list() == mesh.face_list()
    if ext == ".off":
        assert p.read_text().splitlines()[1] == f"{mesh.n_vertices} {mesh.n_faces} 0"


@pytest.mark.parametrize(
    "name,content,match",
    [
        ("empty.obj", b"", "empty"),
        ("garbage.ply", bytes(range(256)) * 4, "ply"),
        ("garbage.obj", b"\x00\x01\x02binary", "binary"),
        ("novert.obj", b"f 1 2 3\n", "no 'v' lines"),
        ("badidx.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "face 0 refers to vertex 8"),
        ("trunc.off", b"OFF\n4 2 0\n0 0 0\n1 0 0\n", "truncated"),
        ("short.off", b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n4 0 1 2\n", "truncated"),
        ("hdr.off", b"COFFX 1 2\n", "OFF"),
        ("trunc.ply", b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty double x\nproperty double y\nproperty double z\nend_header\n" + b"\x00" * 20, "truncated"),
        ("nonfinite.obj", b"v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "vertex 0 has a non-finite"),
        ("x.stl", b"solid", "unsupported mesh format"),
    ],
)
def test_bad_files(tmp_path, name, content, match):
    p = tmp_path / name
    p.write_bytes(content)
    with pytest.raises(mr.MeshFileError, match=match):
        mr.read_mesh(p)


def test_truncated_binary_ply_faces(tmp_path):
    p = tmp_path / "t.ply"
    mr.write_mesh(p, shapes.cube())
    data = p.read_bytes()
    (tmp_path / "cut.ply").write_bytes(data[:-7])
    with pytest.raises(mr.MeshFileError, match="truncated|could not read"):
        mr.read_mesh(tmp_path / "cut.ply")


def test_missing_file():
    with pytest.raises(FileNotFoundError):
        mr.read_mesh("/nonexistent/mesh.obj")


def test_write_rejects_non_mesh(tmp_path):
    with pytest.raises(mr.MeshError, match="mr.Mesh"):
        mr.write_mesh(tmp_path / "a.obj", np.zeros((3, 3)))


@pytest.mark.parametrize("ext", FORMATS)
def test_failed_write_leaves_the_old_file_intact(tmp_path, monkeypatch, ext):
    """Regression: write_mesh wrote straight into the target; a write that fails half way
    must leave the previous file, raise MeshFileError naming path and cause, and no temp file."""
    from mr import io

    p = tmp_path / f"m{ext}"
    mr.write_mesh(p, shapes.cube())
    old = p.read_bytes()

    def broken(path, *args):
        with open(path, "wb") as f:
            f.write(b"half a file")
        raise OSError(28, "No space left on device")

    writer = {".obj": "_write_text", ".off": "_write_text", ".ply": "_write_ply"}.get(ext, "_write_vtk")
    monkeypatch.setattr(io, writer, broken)
    with pytest.raises(mr.MeshFileError, match=rf"m\{ext}.*No space left on device"):
        mr.write_mesh(p, shapes.torus(6, 4))
    assert p.read_bytes() == old
    assert [x.name for x in tmp_path.iterdir()] == [p.name]
    monkeypatch.undo()
    mr.write_mesh(p, shapes.torus(6, 4))  # a good write replaces it
    assert mr.read_mesh(p).n_vertices == 24


def test_write_keeps_permissions_and_refuses_a_missing_folder(tmp_path):
    import os
    import stat

    p = tmp_path / "m.obj"
    mr.write_mesh(p, shapes.cube())
    os.chmod(p, 0o640)
    mr.write_mesh(p, shapes.cube())
    assert stat.S_IMODE(p.stat().st_mode) == 0o640
    with pytest.raises(mr.MeshFileError, match="no_such_folder"):
        mr.write_mesh(tmp_path / "no_such_folder" / "m.obj", shapes.cube())


# ---- the numpy text parsers: exact floats, every OBJ face form, errors that name the item
TRICKY = ["0", "-0", "-0.0", "+1.5", "-.5", "1.", ".25", "1e5", "1E-5", "-2.5e+3", "007", "1e22", "1e23",
          "9007199254740993", "9007199254740992", "0.1", "0.30000000000000004", "123456789012345678",
          "1234567890123456789", "5e-324", "2.2250738585072014e-308", "1.7976931348623157e308",
          "4.9406564584124654e-324", "nan", "inf", "-inf", "1e-400", "0.000000000000000000001",
          "3.14159265358979323846264338327950288", "1e0004", "1e-22", "123.456e-20", "8.5e15"]


def _bits(a):
    return np.asarray(a, np.float64).view(np.int64)


def test_float_parser_matches_python_float_bit_for_bit():
    from mr import io

    rng = np.random.default_rng(7)
    x = rng.standard_normal(3000) * 10.0 ** rng.integers(-30, 30, 3000)
    words = list(TRICKY)
    for fmt in ("{!r}", "{:.6f}", "{:.9g}", "{:.15e}", "{:.3E}", "{:.17g}", "{:.1f}", "{:.12f}"):
        words += [fmt.format(float(v)) for v in x]
    words += [str(int(v)) for v in rng.integers(-10**15, 10**15, 200)]
    text = (" ".join(words) + "\n").encode()
    w = io._Words(text)
    got, bad = io._parse_floats(w.buf, w.start, w.end)
    assert bad == -1
    want = np.array([float(s) for s in words])
    np.testing.assert_array_equal(_bits(got), _bits(want))


@pytest.mark.parametrize("ext", [".obj", ".off", ".ply"])
@pytest.mark.parametrize("fmt", ["{!r}", "{:.6f}", "{:.8e}", "{:.5g}"])
def test_text_files_read_the_exact_floats_of_their_digits(tmp_path, ext, fmt):
    rng = np.random.default_rng(1)
    v = rng.standard_normal((500, 3)) * 10.0 ** rng.integers(-8, 8, (500, 3))
    txt = [[fmt.format(float(a)) for a in row] for row in v]
    faces = "".join(f"{i} {i + 1} {i + 2}\n" for i in range(0, 497))
    rows = "".join(" ".join(r) + "\n" for r in txt)
    if ext == ".obj":
        body = rows.replace("\n", "\nv ")
        body = "v " + body[:-2] + "".join(f"f {i + 1} {i + 2} {i + 3}\n" for i in range(497))
    elif ext == ".off":
        body = f"OFF\n500 497 0\n{rows}" + "".join(f"3 {f}" for f in faces.splitlines(True))
    else:
        body = ("ply\nformat ascii 1.0\nelement vertex 500\nproperty double x\nproperty double y\nproperty double z\n"
                "element face 497\nproperty list uchar int vertex_indices\nend_header\n" + rows
                + "".join(f"3 {f}" for f in faces.splitlines(True)))
    p = tmp_path / f"m{ext}"
    p.write_text(body)
    m = mr.read_mesh(p)
    np.testing.assert_array_equal(_bits(m.vertices), _bits([[float(a) for a in r] for r in txt]))
    assert m.n_faces == 497


def test_obj_face_forms_and_layout(tmp_path):
    # slash forms, negative indices (also with slashes), mixed sizes, tabs, CRLF, leading blanks,
    # trailing comments, vertex colours / w column, blank and unknown lines, a continued line
    p = tmp_path / "forms.obj"
    p.write_bytes(
        b"# header\r\n"
        b"mtllib x.mtl\r\n"
        b"v 0 0 0 1\r\n"
        b"  v\t1 0 0 0.5 0.5 0.5\r\n"
        b"v 1 1 0 # a comment\r\n"
        b"vt 0 0\r\nvn 0 0 1\r\n"
        b"v 0 1 0\r\n"
        b"\r\n"
        b"f 1/1/1 2/1/1 3/1/1 4/1/1\r\n"
        b"g part\r\n"
        b"f -4//-1 -2//-1 -1//-1\r\n"
        b"v 2 0 0\r\n"
        b"f 2/1 5/1 \\\r\n 3/1\r\n"
        b"s off\r\n"
        b"f 1 2 5 3 4\r\n"
        b"l 1 2\r\n"
    )
    m = mr.read_mesh(p)
    np.testing.assert_array_equal(m.vertices, [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 0, 0]])
    assert m.face_list() == [[0, 1, 2, 3], [0, 2, 3], [1, 4, 2], [0, 1, 4, 2, 3]]


def test_large_obj_round_trip_is_exact(tmp_path):
    rng = np.random.default_rng(3)
    m = mr.catmull_clark(shapes.mixed_patch(), 3)
    m = m.with_vertices(rng.standard_normal(m.vertices.shape) * 10.0 ** rng.integers(-12, 12, m.vertices.shape))
    for ext in (".obj", ".off"):
        mr.write_mesh(tmp_path / f"big{ext}", m, binary=False)
        r = mr.read_mesh(tmp_path / f"big{ext}")
        np.testing.assert_array_equal(_bits(r.vertices), _bits(m.vertices))
        assert r.face_list() == m.face_list()


OBJ4 = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\n"
OFF4 = "OFF\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n"
PLY4 = ("ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
        "element face 2\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n"
        "3 0 1 2\n3 0 2 3\n")


@pytest.mark.parametrize(
    "name,text,match",
    [
        ("a.obj", OBJ4.replace("v 1 1 0", "v 1 1.5.2 0"), r"vertex 2: '1\.5\.2' is not a number"),
        ("b.obj", OBJ4.replace("v 1 1 0", "v 1 1e 0"), r"vertex 2: '1e' is not a number"),
        ("c.obj", OBJ4.replace("v 0 1 0", "v 0 1 " + "9" * 500), r"vertex 3: '9{40}' is not a number"),
        ("d.obj", OBJ4.replace("f 1 3 4", "f 1 3/1 4x/2"), r"face 1: vertex index '4x/2' is not an integer"),
        ("e.obj", OBJ4.replace("f 1 3 4", "f 1 3 /4"), r"face 1: vertex index '/4' is not an integer"),
        ("f.obj", OBJ4.replace("f 1 3 4", "f 1 3 -"), r"face 1: vertex index '-' is not an integer"),
        ("g.obj", OBJ4.replace("f 1 3 4", "f 1 3 " + "1" * 30), r"face 1: vertex index '1{30}' is not an integer"),
        ("h.obj", OBJ4.replace("f 1 3 4", "f 1 3 -5"), r"face 1 refers to vertex -1 .*-5 in the file"),
        ("i.obj", OBJ4.replace("v 1 0 0", "v 1 \x01 0"), r"vertex 1: '\\x01' is not a number"),
        ("j.obj", OBJ4.replace("v 1 1 0", "v 1"), r"vertex 2 has 1 coordinates"),
        ("a.off", OFF4.replace("1 1 0", "1 one 0"), r"vertex 2: 'one' is not a number"),
        ("b.off", OFF4.replace("3 0 2 3", "3 0 2.0 3"), r"corner 4: '2\.0' is not an integer"),
        ("c.off", OFF4.replace("3 0 2 3", "x 0 2 3"), r"face 1: 'x' is not an integer"),
        ("a.ply", PLY4.replace("1 1 0", "1 1 zero"), r"vertex 2: 'zero' is not a number"),
        ("b.ply", PLY4.replace("3 0 2 3", "3 0 2 three"), r"corner 5: 'three' is not an integer"),
    ],
)
def test_malformed_text_names_the_item(tmp_path, name, text, match):
    p = tmp_path / name
    p.write_text(text)
    with pytest.raises(mr.MeshFileError, match=match):
        mr.read_mesh(p)


@pytest.mark.parametrize("order", ["<", ">"])
def test_binary_ply_face_properties_around_the_list(tmp_path, order):
    # scanner PLYs (pymeshlab's range maps) carry per-face flags and quality next to the list
    faces = [[0, 1, 2], [0, 2, 3, 4], [1, 2, 3], [4, 3, 2, 1, 0], [0, 1, 2]]
    v = np.random.default_rng(2).random((5, 3))
    fmt = "binary_little_endian" if order == "<" else "binary_big_endian"
    head = (f"ply\nformat {fmt} 1.0\nelement camera 1\nproperty float view_px\nproperty int w\n"
            "element vertex 5\nproperty double x\nproperty double y\nproperty double z\nproperty uchar red\n"
            "element face 5\nproperty short tag\nproperty list uchar int vertex_indices\n"
            "property int flags\nproperty float quality\nend_header\n").encode()
    body = np.array([1.5], order + "f4").tobytes() + np.array([7], order + "i4").tobytes()
    vrec = np.zeros(5, [("p", order + "f8", (3,)), ("r", "u1")])
    vrec["p"] = v
    body += vrec.tobytes()
    for k, f in enumerate(faces):
        body += (np.array([k], order + "i2").tobytes() + bytes([len(f)]) + np.array(f, order + "i4").tobytes()
                 + np.array([99], order + "i4").tobytes() + np.array([0.5], order + "f4").tobytes())
    p = tmp_path / "scan.ply"
    p.write_bytes(head + body)
    m = mr.read_mesh(p)
    np.testing.assert_array_equal(m.vertices, v)
    assert m.face_list() == faces
    p.write_bytes(head + body[:-3])
    with pytest.raises(mr.MeshFileError, match="truncated"):
        mr.read_mesh(p)


def test_long_mantissas_and_exponents_match_python_float():
    from mr import io

    rng = np.random.default_rng(11)
    w = rng.integers(1, 10**19, 60000, dtype=np.uint64)
    w[:20000] = rng.integers(2**53, 10**17, 20000, dtype=np.uint64)  # 17-digit repr mantissas
    q = rng.integers(-330, 300, w.size)
    q[:20000] = rng.integers(-25, 25, 20000)
    ties = np.array([2**53 + 1, 2**53 + 3, 2**54 + 2, 2**63 + 2**10, 18014398509481985], np.uint64)
    w = np.concatenate([w, ties, ties])
    q = np.concatenate([q, np.zeros(ties.size, np.int64), np.full(ties.size, 1)])
    words = [f"{int(a)}e{int(b)}" for a, b in zip(w, q)]
    text = io._Words(" ".join(words).encode())
    got, bad = io._parse_floats(text.buf, text.start, text.end)
    want = np.array([float(x) for x in words])
    assert bad == -1
    np.testing.assert_array_equal(_bits(got), _bits(want))


def test_one_line_files_and_zero_padded_indices(tmp_path):
    # a file whose only words are on its first line (no word follows a newline)
    (tmp_path / "one.obj").write_text("v 1 2 3\n")
    (tmp_path / "one_no_newline.obj").write_text("v 1 2 3")
    (tmp_path / "one.ply").write_text(
        "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
        "element face 0\nproperty list uchar int vertex_indices\nend_header\n1 2 3\n")
    for name in ("one.obj", "one_no_newline.obj", "one.ply"):
        m = mr.read_mesh(tmp_path / name)
        assert m.n_faces == 0
        np.testing.assert_array_equal(m.vertices, [[1.0, 2.0, 3.0]])
    # indices longer than the digit columns (leading zeros) are still integers
    (tmp_path / "lz.obj").write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 0000000000000000001 2 3 +00000000000000000004\n")
    np.testing.assert_array_equal(mr.read_mesh(tmp_path / "lz.obj").faces, [[0, 1, 2, 3]])
    (tmp_path / "bad.obj").write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 00000000000000000003_0\n")
    with pytest.raises(mr.MeshFileError, match="not an integer"):
        mr.read_mesh(tmp_path / "bad.obj")


def test_a_failed_pymeshlab_load_keeps_the_working_directory(tmp_path):
    import os
    import struct

    # a binary PLY with a second list property goes to pymeshlab, which cannot read it
    hdr = ("ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
           "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
           "property list uchar float texcoord\nend_header\n").encode()
    body = b"".join(struct.pack("<3f", *v) for v in [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)])
    body += struct.pack("<B4i", 4, 0, 1, 2, 3) + struct.pack("<B8f", 8, *range(8))
    (tmp_path / "tex.ply").write_bytes(hdr + body)
    before = os.getcwd()
    with pytest.raises(mr.MeshFileError):
        mr.read_mesh(tmp_path / "tex.ply")
    assert os.getcwd() == before
