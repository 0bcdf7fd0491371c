"""Mesh: construction, validation errors naming the element, cached vectorized topology."""

import numpy as np
import pytest

import mr
from mr import shapes


def slow_edges(faces):
    es = set()
    for f in faces:
        for a, b in zip(f, list(f[1:]) + [f[0]]):
            es.add((min(a, b), max(a, b)))
    return np.array(sorted(es))


@pytest.mark.parametrize("mesh", [shapes.cube(), shapes.mixed_patch(), shapes.torus(4, 3), shapes.grid(3, 2)], ids=str)
def test_topology_matches_slow_reference(mesh):
    faces = mesh.face_list()
    np.testing.assert_array_equal(mesh.edges, slow_edges(faces))
    # edge -> faces
    for e, (a, b) in enumerate(mesh.edges):
        fs = [f for f, face in enumerate(faces) if a in face and b in face and
              any({face[i], face[(i + 1) % len(face)]} == {a, b} for i in range(len(face)))]
        assert sorted(x for x in mesh.edge_faces[e] if x >= 0) == fs
    A = mesh.adjacency.toarray()
    assert (A == A.T).all() and A.trace() == 0
    np.testing.assert_array_equal(mesh.valence, A.sum(1))
    # corner -> edge consistency
    a, b = mesh.face_indices, mesh.face_indices[mesh.next_corner]
    np.testing.assert_array_equal(np.sort(mesh.edges[mesh.corner_edge], 1), np.sort(np.stack([a, b], 1), 1))
    # edge -> its half-edges: every corner is listed under its own edge, in its face
    ec = mesh.edge_corners
    for e in range(mesh.n_edges):
        hs = [c for c in range(mesh.n_corners) if mesh.corner_edge[c] == e]
        assert [h for h in ec[e] if h >= 0] == hs[:2]
        assert [mesh.corner_face[h] for h in hs[:2]] == [f for f in mesh.edge_faces[e] if f >= 0]


def test_counts_and_invariants():
    c = shapes.cube()
    assert (c.n_vertices, c.n_edges, c.n_faces) == (8, 12, 6)
    assert c.euler_characteristic == 2 and c.is_closed and c.is_manifold and c.is_consistently_oriented
    g = shapes.grid(3, 2)
    assert g.euler_characteristic == 1 and not g.is_closed
    assert g.is_boundary_vertex.sum() == 2 * (3 + 2)
    t = shapes.torus(4, 3)
    assert t.euler_characteristic == 0 and np.all(t.valence == 4)
    m = shapes.mixed_patch()
    assert sorted(np.unique(m.face_sizes).tolist()) == [3, 4, 5] and not m.is_uniform
    assert isinstance(c.faces, np.ndarray) and c.faces.shape == (6, 4)
    with pytest.raises(mr.TopologyError, match="sizes \\[3, 4, 5\\]"):  # one type: mixed meshes have no (m, k) form
        m.faces
    assert [len(f) for f in m.face_list()] == m.face_sizes.tolist()


def test_components_and_isolated():
    c = shapes.cube()
    v = np.vstack([c.vertices, c.vertices + 3, [[9, 9, 9]]])
    m = mr.Mesh(v, np.vstack([c.faces, c.faces + 8]))
    assert m.n_components == 3  # two cubes and an isolated vertex
    assert m.is_isolated.sum() == 1 and m.euler_characteristic == 4


def test_nonmanifold_detection():
    v = np.random.default_rng(1).random((6, 3))
    fin = mr.Mesh(v, [[0, 1, 2], [0, 1, 3], [0, 1, 4]])
    assert not fin.is_manifold and fin.nonmanifold_edges.tolist() == [0]
    bow = mr.Mesh(v[:5], [[0, 1, 2], [0, 3, 4]])
    assert bow.nonmanifold_vertices.tolist() == [0]
    # a closed fan is one fan, an open fan too
    assert shapes.cube().nonmanifold_vertices.size == 0 and shapes.grid(2, 2).nonmanifold_vertices.size == 0
    # inconsistent orientation is detected but not fatal
    flip = mr.Mesh(shapes.cube().vertices, np.vstack([shapes.cube().faces[:5], shapes.cube().faces[5:, ::-1]]))
    assert not flip.is_consistently_oriented and flip.is_manifold


def test_with_vertices_shares_topology_and_never_writes():
    c = shapes.cube()
    v = c.vertices.copy()
    c2 = c.with_vertices(v * 2)
    assert c2.edges is c.edges and c2.adjacency is c.adjacency  # one topology cache, shared
    with pytest.raises(ValueError):
        c.vertices[0, 0] = 1.0  # read-only
    src = np.zeros((4, 3))
    m = mr.Mesh(src, [[0, 1, 2, 3]])
    src[0, 0] = 5
    assert m.vertices[0, 0] == 0  # the mesh copied its input


def test_with_vertices_without_a_copy_takes_only_a_fresh_float_array():
    c = shapes.cube()
    fresh = c.vertices * 2
    owned = c.with_vertices(fresh, copy=False)
    assert np.shares_memory(owned.vertices, fresh) and not fresh.flags.writeable
    ints = np.asarray(c.vertices * 2, dtype=np.int64)
    assert not np.shares_memory(c.with_vertices(ints, copy=False).vertices, ints)
    strided = np.asfortranarray(c.vertices * 2)
    assert not np.shares_memory(c.with_vertices(strided, copy=False).vertices, strided)
    bad = c.vertices * 2
    bad[3, 1] = np.nan
    with pytest.raises(mr.MeshError, match="vertex 3 has a non-finite"):
        c.with_vertices(bad, copy=False)
    with pytest.raises(mr.MeshError, match="shape"):
        c.with_vertices(np.zeros((3, 3)), copy=False)


@pytest.mark.parametrize(
    "verts,faces,match",
    [
        (np.zeros((3, 3)), [[0, 1, 5]], r"face 0 refers to vertex 5"),
        (np.zeros((3, 3)), [[0, 1, -1]], r"face 0 refers to vertex -1"),
        (np.zeros((4, 3)), [[0, 1, 2], [0, 1]], r"face 1 has 2 vertices"),
        (np.zeros((4, 3)), [[0, 1, 2], [0, 1, 1, 3]], r"face 1 uses vertex 1 more than once"),
        (np.array([[0, 0, 0], [1, np.nan, 0], [0, 1, 0]]), [[0, 1, 2]], r"vertex 1 has a non-finite"),
        (np.array([[0, 0, 0], [1, 0, 0], [0, np.inf, 0]]), [[0, 1, 2]], r"vertex 2 has a non-finite"),
        (np.zeros((3, 2)), [[0, 1, 2]], r"shape \(n, 3\)"),
        (np.zeros((3, 3)), np.zeros((2, 3, 1), int), r"shape"),
        (np.zeros((3, 3)), [[0, 1.5, 2]], r"integer"),
        (np.zeros((3, 3)), "abc", r"integer vertex indices"),
        ("xyz", [[0, 1, 2]], r"vertices"),
    ],
)
def test_bad_input_names_the_element(verts, faces, match):
    with pytest.raises(mr.MeshError, match=match):
        mr.Mesh(verts, faces)


def test_empty_mesh_is_allowed_and_consistent():
    m = mr.Mesh(np.zeros((0, 3)), [])
    assert m.n_vertices == 0 and m.n_faces == 0 and m.n_edges == 0 and m.n_components == 0


def test_pyvista_and_pymeshlab_bridges(bunny_quads):
    m = shapes.mixed_patch()
    back = mr.Mesh.from_pyvista(m.to_pyvista())
    np.testing.assert_array_equal(back.vertices, m.vertices)
    np.testing.assert_array_equal(back.face_indices, m.face_indices)
    pm = m.to_pymeshlab()
    again = mr.Mesh.from_pymeshlab(pm)
    # pymeshlab keeps polygons as faux-edge triangle fans and may rotate a polygon's start
    assert again.n_faces == m.n_faces
    for f in range(m.n_faces):
        a, b = m.face(f).tolist(), again.face(f).tolist()
        k = b.index(a[0])
        assert b[k:] + b[:k] == a
    assert bunny_quads.is_manifold and np.all(bunny_quads.face_sizes == 4)


def test_triangulate_and_padded():
    m = shapes.mixed_patch()
    t = m.triangulate()
    assert t.n_faces == int((m.face_sizes - 2).sum()) and t.euler_characteristic == m.euler_characteristic
    p = m.padded_faces()
    assert p.shape == (5, 5) and (p[2, 3:] == -1).all()


def test_float16_faces_are_read_without_a_cast_warning():
    import warnings

    cube = mr.shapes.cube()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m = mr.Mesh(cube.vertices, cube.faces.astype(np.float16))
    np.testing.assert_array_equal(m.faces, cube.faces)


def test_repeated_vertex_check_matches_a_face_by_face_reference():
    # the check compares each corner with the next ones of its face (sorting only faces of
    # more than 8 corners); against a set per face on random faces of 3 to 13 corners
    from mr.mesh import faces_repeating_a_vertex

    rng = np.random.default_rng(3)
    for trial in range(200):
        m = int(rng.integers(1, 30))
        sizes = rng.integers(3, 14, m) if trial % 3 else np.full(m, int(rng.integers(3, 10)))
        offsets = np.concatenate([[0], np.cumsum(sizes)])
        idx = rng.integers(0, int(rng.integers(3, 60)), offsets[-1])
        want = [f for f in range(m) if len(set(idx[offsets[f]:offsets[f + 1]].tolist())) < sizes[f]]
        assert faces_repeating_a_vertex(idx, offsets, sizes).tolist() == want


def test_derived_from_positions_is_kept_per_mesh_object():
    c = mr.shapes.cube()
    calls = []
    make = lambda m: calls.append(1) or float(m.vertices[:, 0].max())  # noqa: E731
    assert c.derived_from_positions("x", make) == 1.0
    assert c.derived_from_positions("x", make) == 1.0 and len(calls) == 1
    moved = c.with_vertices(c.vertices + 1.0)  # same faces, other positions: computed anew
    assert moved.derived_from_positions("x", make) == 2.0 and len(calls) == 2


def test_edge_ids_find_pairs_in_either_order_and_refuse_the_rest():
    m = mr.shapes.mixed_patch()
    E = m.edges
    assert np.array_equal(m.edge_ids(E[:, ::-1]), np.arange(m.n_edges))
    n = m.n_vertices
    # not edges: a pair of vertices no edge joins, ids out of range (whose keys could alias edges)
    joined = {tuple(e) for e in E.tolist()}
    apart = next((i, j) for i in range(n) for j in range(i + 1, n) if (i, j) not in joined)
    far = [apart, [E[0, 0], E[0, 1] + n], [-1, 0], [n, n + 1]]
    assert m.edge_ids(far).tolist() == [-1] * 4
    assert m.edge_ids(np.zeros((0, 2), int)).shape == (0,)
    assert mr.Mesh(np.zeros((3, 3)), np.zeros((0, 3), int)).edge_ids([[0, 1]]).tolist() == [-1]


def test_cached_topology_is_read_only_so_no_mesh_can_change_another():
    t = mr.shapes.torus(4, 4)
    twin = t.with_vertices(t.vertices * 2)  # (shares the topology cache)
    for name in ("edges", "valence", "boundary_edges", "is_boundary_vertex", "edge_faces", "edge_corners",
                 "corner_edge", "face_sizes", "first_neighbour", "edge_face_count", "vertex_face_count",
                 "next_corner", "prev_corner", "corner_face"):
        value = getattr(t, name)
        with pytest.raises(ValueError, match="read-only"):
            value[...] = 0
    for name in ("adjacency", "vertex_face_incidence"):
        with pytest.raises(ValueError, match="read-only"):
            getattr(t, name).data[...] = 0
    assert twin.valence.min() == 4 and mr.LocalFairing(twin, 0.5).apply().shape == (16, 3)


@pytest.mark.parametrize("threads", ["1", "3"])
def test_bbox_diagonal_is_the_extent_of_every_row(monkeypatch, threads):
    """Wide-row reductions, one piece per thread, C- and F-ordered and strided arrays, rows
    that are no multiple of the folded width; the same float as numpy's per-column extent."""
    import math

    from mr._core import parallel
    from mr.mesh import bbox_diagonal

    monkeypatch.setenv("MR_THREADS", threads)
    monkeypatch.setattr(parallel, "PARALLEL_ROWS", 64)
    rng = np.random.default_rng(5)

    def extent(X):
        d = math.hypot(*(float(h) - float(l) for l, h in zip(X.min(0), X.max(0)))) if len(X) else 0.0
        return d if d > 0 else 1.0

    for n in (0, 1, 255, 256, 257, 1000, 4097):
        for d in (1, 3):
            X = rng.standard_normal((n, d)) * 10.0 ** rng.uniform(-5, 5)
            if n > 3:
                X[rng.integers(n)] = 1e3  # (the extreme rows anywhere)
            for Y in (X, np.asfortranarray(X), np.repeat(X, 2, axis=0)[::2]):
                assert bbox_diagonal(Y) == extent(X)
    seen = []
    parallel.for_parts(1000, lambda sl: seen.append((sl.start, sl.stop)), 256)
    assert seen[0][0] == 0 and seen[-1][1] == 1000
    assert all(a == b for (_, a), (b, _) in zip(seen, seen[1:]))  # consecutive, covering
    assert all((stop - start) % 256 == 0 for start, stop in seen[:-1])
    assert len(seen) == 1 if threads == "1" else 2 <= len(seen) <= 3  # (1000 rows in 256-row multiples: 512 + 488)
