"""The blocked frame and normal passes of mr.geometry against plain numpy references, and the
bit-identity of any subset of rows with the whole (which the editor's incremental updates
rely on), on meshes larger than one block."""

import numpy as np
import pytest

import mr
from mr._core.rows import BLOCK_ROWS
from mr.geometry import (VertexNormals, face_vector_areas, frame_coordinates, frame_vectors, tangent_frames,
                         unit_normals)


@pytest.fixture(scope="module")
def big():
    """A bumpy CC torus with more than two blocks of vertices."""
    mesh = mr.catmull_clark(mr.shapes.torus(48, 24), 2)
    assert mesh.n_vertices > 2 * BLOCK_ROWS
    X = mesh.vertices + np.random.default_rng(0).normal(scale=0.01, size=mesh.vertices.shape)
    return mesh, X


def _reference_frames(X, sums, neighbours, scale):
    """The frames of docs/design.md §5 written the plain way (np.cross, norms)."""
    ln = np.linalg.norm(sums, axis=1)
    n = sums / np.where(ln > 1e-14 * scale * scale, ln, np.inf)[:, None]
    n[ln <= 1e-14 * scale * scale] = (0.0, 0.0, 1.0)
    d = X[neighbours] - X
    t = d - np.sum(d * n, axis=1)[:, None] * n
    lt = np.linalg.norm(t, axis=1)
    bad = (lt <= 1e-12 * np.linalg.norm(d, axis=1)) | (lt == 0)
    ax = np.eye(3)[np.argmin(np.abs(n), axis=1)]
    t[bad] = (ax - np.sum(ax * n, axis=1)[:, None] * n)[bad]
    t /= np.linalg.norm(t, axis=1)[:, None]
    return t, np.cross(n, t), n


def test_frames_match_the_reference_including_degenerate_rows(big):
    mesh, X = big
    sums = VertexNormals(mesh).full(X)
    sums[5] = 0.0                                   # degenerate normal
    nb = mesh.first_neighbour
    X = X.copy()
    X[nb[7]] = X[7] + sums[7]                       # edge along the normal: degenerate tangent
    scale = mesh.bbox_diagonal
    got = tangent_frames(X, sums.copy(), nb, scale)
    want = _reference_frames(X, sums, nb, scale)
    for g, w in zip(got, want):
        np.testing.assert_allclose(g, w, rtol=0, atol=1e-14)
    assert got[2][5].tolist() == [0.0, 0.0, 1.0]
    assert abs(got[0][7] @ got[2][7]) < 1e-15


def test_any_rows_equal_those_rows_of_the_whole_bit_for_bit(big):
    mesh, X = big
    sums = VertexNormals(mesh).full(X)
    nb, scale = mesh.first_neighbour, mesh.bbox_diagonal
    rng = np.random.default_rng(1)
    local = rng.normal(size=X.shape)
    whole = frame_vectors(X, sums, nb, scale, local, add_positions=True)
    frames = tangent_frames(X, sums, nb, scale)
    for rows in (np.array([0]), np.sort(rng.choice(mesh.n_vertices, 3 * BLOCK_ROWS // 2, replace=False)),
                 np.arange(BLOCK_ROWS - 3, BLOCK_ROWS + 3)):
        part = frame_vectors(X, sums[rows], nb, scale, local[rows], rows, add_positions=True)
        assert np.array_equal(part, whole[rows])
        for a, b in zip(tangent_frames(X, sums[rows], nb, scale, rows), frames):
            assert np.array_equal(a, b[rows])


def test_coordinates_invert_vectors_and_give_the_same_positions(big):
    mesh, X = big
    sums = VertexNormals(mesh).full(X)
    nb, scale = mesh.first_neighbour, mesh.bbox_diagonal
    V = np.random.default_rng(2).normal(size=X.shape)
    positions = np.empty_like(V)
    local = frame_coordinates(X, sums, nb, scale, V, positions=positions)
    assert np.array_equal(positions, frame_vectors(X, sums, nb, scale, local, add_positions=True))
    # of points: the coordinates of their offsets, the same bits as from the offsets
    assert np.array_equal(frame_coordinates(X, sums, nb, scale, X + V, of_points=True),
                          frame_coordinates(X, sums, nb, scale, (X + V) - X))
    # orthonormal to rounding, amplified where the first edge is nearly along the normal
    np.testing.assert_allclose(frame_vectors(X, sums, nb, scale, local), V, rtol=0, atol=1e-13)
    t, b, n = tangent_frames(X, sums, nb, scale)
    np.testing.assert_allclose(local[:, 2], np.sum(V * n, axis=1), rtol=0, atol=1e-14)


def test_vertex_normals_renumbered_faces_sum_the_same_areas(big):
    mesh, X = big
    N = VertexNormals(mesh)
    sums = N.full(X)
    reference = mesh.vertex_face_incidence @ face_vector_areas(mesh, X)
    np.testing.assert_allclose(sums, reference, rtol=0, atol=1e-15 * np.abs(reference).max())
    Y = X.copy()
    moved = np.array([3, BLOCK_ROWS + 11])
    Y[moved] += 0.05
    rows, part = N.update(Y, moved)
    assert np.array_equal(part, VertexNormals(mesh).full(Y)[rows])


def test_row_sums_of_a_frames_pass_are_the_bits_of_the_whole_product(big):
    from mr.geometry import RowSums

    mesh, X = big
    N = VertexNormals(mesh)
    sums = N.evaluate(X)
    nb, scale = mesh.first_neighbour, mesh.bbox_diagonal
    local = np.random.default_rng(8).normal(size=X.shape)
    passes = (lambda S: frame_vectors(X, S, nb, scale, local, add_positions=True),
              lambda S: frame_coordinates(X, S, nb, scale, X + local, of_points=True),
              lambda S: np.stack(tangent_frames(X, S, nb, scale)))
    for _ in range(2):  # the second pass writes its areas into the buffer the first one made
        with N.row_sums(X) as by_rows:
            assert isinstance(by_rows, RowSums) and len(by_rows) == len(sums)
            sl = slice(7, BLOCK_ROWS + 13)
            assert np.array_equal(by_rows[sl], sums[sl]) and np.array_equal(by_rows[-3:], sums[-3:])
            for f in passes:
                assert np.array_equal(f(by_rows), f(sums))
    assert np.array_equal(N.full(X), sums)  # the stored state is its own
    with pytest.raises(ValueError, match="after their with block"):
        by_rows[0:1]  # its areas are lent again by the next pass
    assert np.array_equal(N.full(X, by_rows=True)[0:5], sums[:5]) and np.array_equal(N.areas, N._areas(X, None))
    with pytest.raises(ValueError, match="consecutive row ranges"):
        N.full(X, by_rows=True)[::2]


def test_unit_normals_blocks_equal_the_plain_formula(big):
    mesh, X = big
    sums = VertexNormals(mesh).full(X)
    sums[[2, BLOCK_ROWS + 1]] = 0.0
    want = sums / np.linalg.norm(sums, axis=1, keepdims=True).clip(1e-300)
    want[[2, BLOCK_ROWS + 1]] = (0.0, 0.0, 1.0)
    np.testing.assert_allclose(unit_normals(sums.copy(), 1.0), want, rtol=0, atol=1e-15)


def test_face_vector_areas_of_some_faces_are_those_of_the_whole_mesh():
    for mesh in (mr.catmull_clark(mr.shapes.torus(6, 4)), mr.shapes.mixed_patch()):
        X = mesh.vertices + np.random.default_rng(0).normal(scale=0.1, size=mesh.vertices.shape)
        faces = np.array([mesh.n_faces - 1, 0, 2])
        np.testing.assert_array_equal(face_vector_areas(mesh, X, faces), face_vector_areas(mesh, X)[faces])
    with pytest.raises(mr.MeshError, match="face ids"):
        face_vector_areas(mesh, faces=[mesh.n_faces])
