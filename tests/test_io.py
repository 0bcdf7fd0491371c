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
