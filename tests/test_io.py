"""IO: polygons and float64 coordinates survive every format; bad files give MeshFileError."""

import contextlib
import signal
import struct
import warnings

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


# ---- input robustness: every PLY is parsed by mr, odd but valid files read right, bad ones
# give a MeshFileError naming the item (never a crash, a hang, a warning or a wrong mesh)
SQUARE = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]


@contextlib.contextmanager
def _no_hang_no_warning(seconds=20):
    """Warnings are errors, and a loop that makes no progress fails instead of hanging."""
    import threading

    def _raise(signum, frame):
        raise TimeoutError(f"did not finish within {seconds} s (hang)")

    alarm = hasattr(signal, "SIGALRM") and threading.current_thread() is threading.main_thread()
    old = signal.signal(signal.SIGALRM, _raise) if alarm else None
    if alarm:
        signal.alarm(seconds)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            yield
    finally:
        if alarm:
            signal.alarm(0)
            signal.signal(signal.SIGALRM, old)


def _ply(fmt, vertex_props, face_props, extra=""):
    return (f"ply\nformat {fmt} 1.0\nelement vertex 4\n{vertex_props}element face 1\n{face_props}{extra}"
            "end_header\n").encode()


XYZ = "property float x\nproperty float y\nproperty float z\n"
INDEX = "property list uchar int vertex_indices\n"
VB = b"".join(struct.pack("<3f", *v) for v in SQUARE)  # the square's vertices, binary float32


def _read(tmp_path, data, name="m.ply"):
    p = tmp_path / name
    p.write_bytes(data)
    with _no_hang_no_warning():
        return mr.read_mesh(p)


def _fails(tmp_path, data, match, name="m.ply"):
    with pytest.raises(mr.MeshFileError, match=match):
        _read(tmp_path, data, name)


def test_binary_ply_garbage_with_a_vertex_list_is_an_error_not_a_crash(tmp_path):
    """Regression: lists outside the face element went to pymeshlab, which aborted the process
    (``*** buffer overflow detected ***``) on this file. In a subprocess, so that a crash fails
    the test instead of killing the run; pymeshlab is never loaded to read a PLY."""
    import subprocess
    import sys

    hdr = (b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty list uchar float n\n" + XYZ.encode()
           + b"element face 1\n" + INDEX.encode() + b"end_header\n")
    p = tmp_path / "c.ply"
    p.write_bytes(hdr + b"\xff" * 40)
    code = ("import sys, mr\n"
            "try:\n    mr.read_mesh(sys.argv[1])\nexcept mr.MeshFileError as e:\n    print('MeshFileError:', e)\n"
            "print('pymeshlab loaded' if 'pymeshlab' in sys.modules else 'pymeshlab not loaded')\n")
    r = subprocess.run([sys.executable, "-c", code, str(p)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "MeshFileError:" in r.stdout and "truncated: vertex 0 of 3" in r.stdout, r.stdout
    assert "pymeshlab not loaded" in r.stdout


@pytest.mark.parametrize("count,match", [(3.5, r"face 0: list 'vertex_indices' has count 3\.5, not a whole number"),
                                         (float("nan"), r"face 0: list 'vertex_indices' has count nan"),
                                         (float("inf"), r"face 0: list 'vertex_indices' has count inf"),
                                         (-4.0, r"face 0 has -4 vertices")])
def test_binary_ply_float_face_count_must_be_whole(tmp_path, count, match):
    """Regression: a float count 3.5 made the face walk loop forever (int(3.5) records of 3
    never matched the 3.5 in the file: no progress)."""
    head = _ply("binary_little_endian", XYZ, "property list float int vertex_indices\n")
    _fails(tmp_path, head + VB + struct.pack("<f4i", count, 0, 1, 2, 3), match)
    m = _read(tmp_path, head + VB + struct.pack("<f4i", 4.0, 0, 1, 2, 3))  # a whole float count is fine
    assert m.face_list() == [[0, 1, 2, 3]]


@pytest.mark.parametrize("bad,match", [(2.9, r"face 0 has a non-integer vertex index 2\.9"),
                                       (float("nan"), r"face 0 has a non-integer vertex index nan"),
                                       (1e30, r"face 0 refers to vertex 1(\.0*\d*)?e\+30, which is out of range")])
def test_binary_ply_float_vertex_indices_must_be_whole(tmp_path, bad, match):
    """Regression: float indices were truncated (2.9 -> 2) and NaN leaked a cast RuntimeWarning."""
    head = _ply("binary_little_endian", XYZ, "property list uchar float vertex_indices\n")
    _fails(tmp_path, head + VB + struct.pack("<B3f", 3, 0, 1, bad), match)
    assert _read(tmp_path, head + VB + struct.pack("<B3f", 3, 0, 1, 2.0)).face_list() == [[0, 1, 2]]
    # the ASCII reader applies the same rule to a float index list
    ascii_head = _ply("ascii", XYZ, "property list uchar float vertex_indices\n")
    square = "".join(f"{x} {y} {z}\n" for x, y, z in SQUARE)
    _fails(tmp_path, ascii_head + (square + "3 0 1 2.9\n").encode(), r"face 0 has a non-integer vertex index 2\.9")
    assert _read(tmp_path, ascii_head + (square + "3 0 1.0 2\n").encode()).face_list() == [[0, 1, 2]]


def test_ascii_ply_lists_anywhere_in_an_element(tmp_path):
    """Regression: the ASCII reader took word j of a line as property j, so a list before x
    shifted the coordinates (wrong vertices, no error)."""
    head = _ply("ascii", "property list uchar float n\n" + XYZ + "property uchar red\n",
                "property uchar flags\n" + INDEX + "property list uchar float texcoord\nproperty float quality\n")
    body = b"2 5 5 0 0 0 7\n1 5 1 0 0 7\n0 1 1 0 7\n3 5 5 5 0 1 0 7\n9 4 0 1 2 3 8 0 0 1 0 1 1 0 1 0.5\n"
    m = _read(tmp_path, head + body)
    np.testing.assert_array_equal(m.vertices, SQUARE)
    assert m.face_list() == [[0, 1, 2, 3]]
    # a line too short for what its lists announce is named
    _fails(tmp_path, head + body.replace(b"3 5 5 5 0 1 0 7", b"3 5 5 5 0 1"), r"vertex 3 has 6 values")
    _fails(tmp_path, head + body.replace(b"\n9 4 0 1 2 3 8", b"\n9 4 0 1 2 3 9"), r"face 0 has 16 values, too few for its properties up to 'quality'")
    _fails(tmp_path, head + body.replace(b"0 1 1 0 7", b"-1 1 1 0 7"), r"vertex 2: list 'n' has a negative count")


@pytest.mark.parametrize("fmt", ["ascii", "binary_little_endian"])
@pytest.mark.parametrize("element", ["vertex", "face"])
def test_ply_duplicate_element_is_refused(tmp_path, fmt, element):
    """Regression: a second face (or vertex) element silently replaced the first."""
    face = "element face 1\n" + INDEX
    vertex = "element vertex 4\n" + XYZ
    second = face if element == "face" else vertex
    head = f"ply\nformat {fmt} 1.0\n{vertex}{face}{second}end_header\n".encode()
    if fmt == "ascii":
        body = "".join(f"{x} {y} {z}\n" for x, y, z in SQUARE) + "3 0 1 2\n"
        body += "3 2 3 0\n" if element == "face" else body[: body.index("3 0 1 2")]
        body = body.encode()
    else:
        body = VB + struct.pack("<B3i", 3, 0, 1, 2) + (struct.pack("<B3i", 3, 2, 3, 0) if element == "face" else VB)
    first = 7 if element == "face" else 3
    _fails(tmp_path, head + body, rf"header line 9 declares a second '{element}' element \(the first is on line {first}\)")


def test_ply_duplicate_property_is_refused(tmp_path):
    head = _ply("ascii", XYZ + "property float x\n", INDEX)
    _fails(tmp_path, head + b"0 0 0 1\n" * 4 + b"3 0 1 2\n", r"element 'vertex' declares property 'x' twice")


@pytest.mark.parametrize("fmt", ["ascii", "binary_little_endian"])
@pytest.mark.parametrize("a,b,match", [(0.7, 1.2, r"edge sharpness id 0\.(7|6999\d*) \(edge 0, end 1\) is not a whole number"),
                                       (0.0, float("nan"), r"edge sharpness id nan \(edge 0, end 2\) is not a whole number"),
                                       (1e30, 1.0, r"edge sharpness id 1(\.0*\d*)?e\+30 \(edge 0, end 1\) is not a whole number")])
def test_ply_crease_edge_ids_must_be_whole(tmp_path, fmt, a, b, match):
    """Regression: float edge ids were truncated (0.7, 1.2 -> edge (0, 1)); NaN and 1e30 leaked
    a cast RuntimeWarning."""
    edge = "element edge 1\nproperty float vertex1\nproperty float vertex2\nproperty float crease\n"
    head = _ply(fmt, XYZ, INDEX, edge)

    def body(u, v):
        if fmt == "ascii":
            return ("".join(f"{x} {y} {z}\n" for x, y, z in SQUARE) + f"4 0 1 2 3\n{u!r} {v!r} 2.5\n").encode()
        return VB + struct.pack("<B4i", 4, 0, 1, 2, 3) + struct.pack("<3f", u, v, 2.5)

    _fails(tmp_path, head + body(a, b), match)
    m = _read(tmp_path, head + body(1.0, 2.0))
    assert m.edge_sharpness[np.flatnonzero(m.edge_sharpness)].tolist() == [2.5]
    assert m.edges[np.flatnonzero(m.edge_sharpness)].tolist() == [[1, 2]]


@pytest.mark.parametrize("ending", ["\n", "\r\n", "\r"])
def test_ply_end_header_is_a_line_of_its_own(tmp_path, ending):
    """Regression: the header ended at the first ``end_header`` bytes, also inside a comment."""
    text = ("ply\nformat ascii 1.0\ncomment end_header\ncomment not the end_header\nelement vertex 3\n" + XYZ
            + "element face 1\n" + INDEX + "end_header  \n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")
    m = _read(tmp_path, text.replace("\n", ending).encode())
    assert m.n_vertices == 3 and m.face_list() == [[0, 1, 2]]
    binary = _ply("binary_little_endian", XYZ, INDEX).replace(b"ply\n", b"ply\ncomment end_header\n")
    assert _read(tmp_path, binary + VB + struct.pack("<B4i", 4, 0, 1, 2, 3)).face_list() == [[0, 1, 2, 3]]


TEXT_SQUARES = {
    ".obj": "v 0 0 0\n# a square\nv 1 0 0 # second\nv 1 1 0\nv 0 1 0\nf 1 2 \\\n3 4\n",
    ".off": "OFF\n# a square\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n",
    ".ply": ("ply\nformat ascii 1.0\ncomment a square\nelement vertex 4\n" + XYZ + "element face 1\n" + INDEX
             + "end_header\n0 0 0\n1 0 0 # second\n1 1 0\n0 1 0\n4 0 1 2 3\n"),
}


@pytest.mark.parametrize("ext", list(TEXT_SQUARES))
@pytest.mark.parametrize("ending", ["\n", "\r\n", "\r"])
@pytest.mark.parametrize("bom", [b"", b"\xef\xbb\xbf"])
def test_text_line_endings_and_byte_order_mark(tmp_path, ext, ending, bom):
    """Regression: CR-only line ends (classic Mac OS) read as one line (OBJ: 1 vertex, no face),
    and a UTF-8 byte order mark hid the first OBJ vertex (every index shifted)."""
    data = bom + TEXT_SQUARES[ext].replace("\n", ending).encode()
    m = _read(tmp_path, data, "m" + ext)
    np.testing.assert_array_equal(m.vertices, SQUARE)
    assert m.face_list() == [[0, 1, 2, 3]]


@pytest.mark.parametrize("ext", [".vtk", ".vtp"])
def test_vtk_triangle_strips_become_triangles(tmp_path, ext):
    """Regression: strips were ignored (a stripped sphere read as 0 faces). Every second
    triangle of a strip is flipped, as VTK defines strips: the result is VTK's own
    triangulation, consistently oriented; polygons stay as they are."""
    import pyvista as pv

    sphere = pv.Sphere(theta_resolution=8, phi_resolution=8)
    strips = sphere.strip()
    assert strips.n_strips == 18 and strips.face_offsets.tolist() == [0]  # strips only, no polygons
    p = tmp_path / f"s{ext}"
    strips.save(p)
    m = _read(tmp_path, p.read_bytes(), p.name)

    def canon(mesh):  # each triangle from its smallest vertex (orientation kept)
        return sorted(tuple(np.roll(f, -int(np.argmin(f)))) for f in mesh.face_list())

    assert m.n_faces == sphere.n_cells and m.is_closed and m.is_consistently_oriented
    assert canon(m) == canon(mr.Mesh.from_pyvista(sphere)) == canon(mr.Mesh.from_pyvista(strips.triangulate()))
    # polygons and strips in one file: the polygons first, as they are
    quad = pv.PolyData(np.array(SQUARE, float) + [5, 0, 0], faces=[4, 0, 1, 2, 3])
    # (the first strip repeats a point, as strips do to turn: its two flat triangles are left out)
    both = pv.PolyData(np.vstack([np.array(SQUARE, float), quad.points]), faces=[4, 4, 5, 6, 7],
                       strips=[5, 0, 1, 3, 3, 2, 3, 1, 2, 3])
    both.save(p)
    m = _read(tmp_path, p.read_bytes(), p.name)
    assert m.face_list() == [[4, 5, 6, 7], [0, 1, 3], [1, 2, 3]] and m.is_consistently_oriented


def test_write_through_a_symlink_keeps_the_link(tmp_path):
    """Regression: the atomic rename replaced a symlink by a regular file and left its target
    unchanged; the target is written (atomically), the link stays."""
    import os

    for ext, target_name in ((".ply", "data.ply"), (".vtk", "data.bin"), (".obj", "sub/data.obj")):
        target = tmp_path / target_name
        target.parent.mkdir(exist_ok=True)
        mr.write_mesh(target, shapes.cube()) if target.suffix == ext else target.write_bytes(b"old")
        link = tmp_path / f"link{ext}"
        os.symlink(target, link)
        mr.write_mesh(link, shapes.torus(6, 4))
        assert link.is_symlink() and os.readlink(link) == str(target)
        assert mr.read_mesh(link).n_vertices == 24
        assert not [x.name for x in target.parent.iterdir() if x.name.startswith(".")]  # no temporary files left


@pytest.mark.parametrize("ext", FORMATS)
def test_an_empty_mesh_is_not_written(tmp_path, ext):
    """One rule for all formats: OBJ, VTK and VTP files without vertices cannot be read back,
    so no format writes a mesh without vertices (and the old file stays)."""
    p = tmp_path / f"e{ext}"
    with pytest.raises(mr.MeshError, match=r"has no vertices"):
        mr.write_mesh(p, mr.Mesh(np.zeros((0, 3)), []))
    assert not p.exists() and not list(tmp_path.iterdir())
    # a mesh with vertices and no faces still round-trips in every format
    pts = mr.Mesh(np.arange(12.0).reshape(4, 3), [])
    mr.write_mesh(p, pts)
    r = mr.read_mesh(p)
    assert r.n_faces == 0 and np.array_equal(r.vertices, pts.vertices)


@pytest.mark.parametrize("bad", ["x", 3, None, np.zeros((3, 3))])
def test_bridges_name_what_they_got(bad):
    """Regression: Mesh.from_pyvista("x") and Mesh.from_pymeshlab("x") raised AttributeError."""
    name = type(bad).__name__
    with pytest.raises(mr.MeshError, match=rf"from_pyvista needs a pyvista\.PolyData.*got {name}"):
        mr.Mesh.from_pyvista(bad)
    with pytest.raises(mr.MeshError, match=rf"from_pymeshlab needs a pymeshlab\.Mesh, got {name}"):
        mr.Mesh.from_pymeshlab(bad)
    import pymeshlab

    with pytest.raises(mr.MeshError, match=r"pass ms\.current_mesh\(\)"):
        mr.Mesh.from_pymeshlab(pymeshlab.MeshSet())


@pytest.mark.parametrize("order", ["<", ">"])
def test_binary_ply_lists_anywhere_read_right(tmp_path, order):
    """Regression: a second face list (texture coordinates) made pymeshlab refuse quads
    ("Face with more than 3 vertices") and a vertex list gave "Unexpected EOF"; mr reads both,
    with faces of changing sizes (one run of records per size), and keeps the working folder."""
    import os

    fmt = "binary_little_endian" if order == "<" else "binary_big_endian"
    head = _ply(fmt, "property list uchar float normal\n" + XYZ.replace("float", "double"), "property uchar flags\n"
                + INDEX + "property list uchar float texcoord\nproperty float quality\n").replace(b"face 1", b"face 3")
    v = np.random.default_rng(4).random((4, 3))
    body = b"".join(struct.pack(f"{order}B3f3d", 3, 0, 0, 1, *p) for p in v)
    faces = [[0, 1, 2, 3], [0, 1, 2], [3, 2, 1, 0]]
    for f in faces:
        body += struct.pack(f"{order}BB{len(f)}i", 5, len(f), *f)
        body += struct.pack(f"{order}B{2 * len(f)}f", 2 * len(f), *range(2 * len(f))) + struct.pack(f"{order}f", 0.5)
    before = os.getcwd()
    m = _read(tmp_path, head + body)
    assert os.getcwd() == before
    np.testing.assert_array_equal(m.vertices, v)
    assert m.face_list() == faces
    _fails(tmp_path, head + body[:-5], r"truncated: face 2 of 3 is cut off")
    # a list count no record can hold (garbage) is a truncation, found without reading past the end
    bad = head + body.replace(struct.pack(f"{order}B3f", 3, 0, 0, 1), struct.pack(f"{order}B3f", 255, 0, 0, 1), 1)
    _fails(tmp_path, bad, r"truncated: vertex 0 of 4 is cut off")


def test_a_number_with_an_underscore_is_not_a_number(tmp_path):
    # numpy's float cast, like float(), reads "1_0" as 10; names may still hold underscores
    p = tmp_path / "u.obj"
    p.write_text("o part_1\nv 1_0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    with pytest.raises(mr.MeshFileError, match=r"vertex 0: '1_0' is not a number"):
        mr.read_mesh(p)
    p.write_text("o part_1\nv 10 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    assert mr.read_mesh(p).vertices[0].tolist() == [10.0, 0.0, 0.0]


@pytest.mark.parametrize("order", ["<", ">"])
@pytest.mark.parametrize("count_type", ["B", "f"])
def test_binary_ply_faces_of_scattered_sizes_are_chased_exactly(tmp_path, monkeypatch, order, count_type):
    """A quad-dominant mesh with scattered triangles and n-gons: after a few runs of equal sizes
    the records are found block by block (io._chase_records) instead of one numpy step per run
    (1M faces, 1 % triangles: 20k runs). Same result as the walk, with a per-face flag before
    the list, a texture-coordinate list after it, a float count type and an edge element after
    the faces; a damaged record deep in the chased part is named as the walk names it."""
    from mr import io

    rng = np.random.default_rng(7)
    n, m = 499, 20_000  # (n prime: the faces below repeat no vertex)
    sizes = np.where(rng.random(m) < 0.1, rng.integers(3, 7, m), 4)
    step = rng.integers(1, 50, m)
    faces = [[(s + j * d) % n for j in range(k)] for s, d, k in zip(rng.integers(0, n, m).tolist(), step.tolist(),
                                                                    sizes.tolist())]
    fmt = "binary_little_endian" if order == "<" else "binary_big_endian"
    ctype = {"B": "uchar", "f": "float"}[count_type]
    head = (f"ply\nformat {fmt} 1.0\nelement vertex {n}\n{XYZ}element face {m}\nproperty uchar flags\n"
            f"property list {ctype} int vertex_indices\nproperty list uchar float texcoord\n"
            f"element edge 1\nproperty int vertex1\nproperty int vertex2\nproperty double crease\nend_header\n").encode()
    V = rng.random((n, 3)).astype(np.float32)
    body = V.astype(order + "f4").tobytes()
    body += b"".join(struct.pack(f"{order}B{count_type}{len(f)}iB{len(f)}f", 1, len(f), *f, len(f), *([0.5] * len(f)))
                     for f in faces)
    a, b = faces[0][:2]
    body += struct.pack(f"{order}iid", a, b, 2.0)
    calls = []
    chase = io._chase_records
    monkeypatch.setattr(io, "_chase_records", lambda *args: calls.append(1) or chase(*args))
    m1 = _read(tmp_path, head + body)
    assert calls, "the chase was not used"
    assert m1.face_list() == faces and np.array_equal(m1.vertices, V.astype(np.float64))
    assert m1.edge_sharpness.max() == 2.0
    monkeypatch.setattr(io, "CHASE_AFTER_RUNS", 10**9)  # the walk alone
    m2 = _read(tmp_path, head + body)
    assert m2.face_list() == faces and np.array_equal(m2.edge_sharpness, m1.edge_sharpness)
    # a vertex list cut to 2 corners in face 15000: the same error from both
    at = len(head) + len(V.astype(order + "f4").tobytes()) + sum(
        1 + 4 + 4 * len(f) + 1 + 4 * len(f) if count_type == "f" else 1 + 1 + 4 * len(f) + 1 + 4 * len(f)
        for f in faces[:15_000])
    bad = bytearray(head + body)
    bad[at + 1:at + 1 + struct.calcsize(count_type)] = struct.pack(order + count_type, 2)
    monkeypatch.setattr(io, "CHASE_AFTER_RUNS", 64)
    _fails(tmp_path, bytes(bad), "face 15000 has 2 vertices")


def test_the_chase_reads_float_counts_without_warnings(tmp_path, monkeypatch):
    # chains out of step with the records read any bytes as float counts, NaNs included:
    # a valid file must read without a RuntimeWarning (warnings are errors in _read)
    from mr import io

    monkeypatch.setattr(io, "CHASE_AFTER_RUNS", 2)
    monkeypatch.setattr(io, "CHASE_MIN_RECORDS", 5)
    rng = np.random.default_rng(5)
    for trial in range(40):
        m, n = int(rng.integers(50, 400)), 97
        faces = [[int((s + j * d) % n) for j in range(k)] for s, d, k in
                 zip(rng.integers(0, n, m), rng.integers(1, 9, m), np.where(rng.random(m) < 0.3, 3, 4))]
        head = (f"ply\nformat binary_little_endian 1.0\nelement vertex {n}\n{XYZ}element face {m}\n"
                "property list float float vertex_indices\nend_header\n").encode()
        body = rng.random((n, 3)).astype("<f4").tobytes()
        body += b"".join(struct.pack(f"<f{len(f)}f", len(f), *f) for f in faces)
        assert _read(tmp_path, head + body).face_list() == faces


def test_a_long_face_after_the_chase_starts_is_chased_from_wider_offsets():
    # the chase looks for a block's first record within max_len bytes of the cut; a face far
    # longer than those walked before it can straddle a cut: a chase over every offset a record
    # can span (io._longest_record) then finds the same records as the walk
    from mr import io

    rng = np.random.default_rng(8)
    n, m = 500, 6000
    sizes = np.where(rng.random(m) < 0.2, 3, 4)
    sizes[3000:3010] = 150  # ten 150-gons together: 6 kB of long records, across several cuts
    faces = [rng.integers(0, n, k).tolist() for k in sizes]
    body = b"".join(struct.pack(f"<B{len(f)}i", len(f), *f) for f in faces)
    data = np.frombuffer(body, np.uint8)
    layout = [("vertex_indices", np.dtype("<u1"), np.dtype("<i4"))]
    narrow = io._chase_records(data, 0, m, layout, "vertex_indices", 64, n)
    wide = io._chase_records(data, 0, m, layout, "vertex_indices", io._longest_record(layout), n)
    assert narrow is None and io._longest_record(layout) == 1 + 255 * 4
    starts, counts, end = wide
    assert end == len(body) and counts[:, 0].tolist() == sizes.tolist()
    assert starts.tolist() == np.concatenate([[0], np.cumsum(1 + 4 * sizes)[:-1]]).tolist()
