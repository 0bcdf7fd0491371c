"""Catmull–Clark: counts, topology, masks, boundary rules, and a slow reference."""

import numpy as np
import pytest
import scipy.sparse as sp

import mr
from mr import shapes
from mr.subdivision import CatmullClark


def reference_catmull_clark(vertices, faces, boundary="edge"):
    """Slow, readable Catmull–Clark straight from the rules (dicts and loops)."""
    V = np.asarray(vertices, float)
    n = len(V)
    edge_faces, vert_faces, nbrs = {}, {i: [] for i in range(n)}, {i: set() for i in range(n)}
    for fi, f in enumerate(faces):
        for a, b in zip(f, list(f[1:]) + [f[0]]):
            edge_faces.setdefault((min(a, b), max(a, b)), []).append(fi)
            nbrs[a].add(b)
            nbrs[b].add(a)
        for a in f:
            vert_faces[a].append(fi)
    edges = sorted(edge_faces)
    fp = np.array([V[list(f)].mean(0) for f in faces])
    ep = []
    for (a, b) in edges:
        fs = edge_faces[(a, b)]
        ep.append((V[a] + V[b] + fp[fs[0]] + fp[fs[1]]) / 4 if len(fs) == 2 else (V[a] + V[b]) / 2)
    vp = []
    for i in range(n):
        bn = [j for j in nbrs[i] if len(edge_faces[(min(i, j), max(i, j))]) == 1]
        k = len(nbrs[i])
        if not vert_faces[i]:
            vp.append(V[i])
        elif bn:
            if boundary == "corner" and len(vert_faces[i]) == 1:
                vp.append(V[i])
            else:
                vp.append(0.75 * V[i] + 0.125 * (V[bn[0]] + V[bn[1]]))
        else:
            vp.append((k - 2) / k * V[i] + sum(V[j] for j in nbrs[i]) / k**2 + sum(fp[f] for f in vert_faces[i]) / k**2)
    eidx = {e: i for i, e in enumerate(edges)}
    quads = []
    for fi, f in enumerate(faces):
        m = len(f)
        for c in range(m):
            v, nx, pv = f[c], f[(c + 1) % m], f[c - 1]
            quads.append([v, n + eidx[(min(v, nx), max(v, nx))], n + len(edges) + fi, n + eidx[(min(v, pv), max(v, pv))]])
    return np.vstack([np.array(vp), np.array(ep), fp]), np.array(quads)


SMALL = {
    "cube": shapes.cube(),
    "tetrahedron": shapes.tetrahedron(),
    "grid": shapes.grid(3, 2, height=lambda x, y: x * y),
    "torus": shapes.torus(5, 4),
    "mixed": shapes.mixed_patch(),
}


@pytest.mark.parametrize("name", sorted(SMALL))
@pytest.mark.parametrize("boundary", ["edge", "corner"])
def test_vectorized_equals_reference(name, boundary):
    m = SMALL[name]
    fine = mr.catmull_clark(m, 1, boundary)
    V_ref, Q_ref = reference_catmull_clark(m.vertices, m.face_list(), boundary)
    np.testing.assert_allclose(fine.vertices, V_ref, rtol=0, atol=1e-14)
    np.testing.assert_array_equal(fine.faces, Q_ref)


@pytest.mark.parametrize("name", sorted(SMALL))
def test_counts_euler_rows_and_matrix_path(name):
    m = SMALL[name]
    S = mr.catmull_clark_matrix(m)
    fine = mr.catmull_clark(m)
    assert isinstance(S, sp.csr_array) and S.shape == (fine.n_vertices, m.n_vertices)
    np.testing.assert_allclose(S @ m.vertices, fine.vertices, atol=1e-14)
    assert fine.n_vertices == m.n_vertices + m.n_edges + m.n_faces
    assert fine.n_faces == int(m.face_sizes.sum())
    assert np.all(fine.face_sizes == 4)
    assert fine.euler_characteristic == m.euler_characteristic
    assert fine.is_manifold and fine.n_components == m.n_components
    assert fine.is_consistently_oriented == m.is_consistently_oriented
    np.testing.assert_allclose(S.sum(axis=1), 1.0, atol=1e-15)
    # several levels: the composed matrices equal the level-by-level direct path
    V, mesh, P = m.vertices, m, None
    for _ in range(3):
        S = mr.catmull_clark_matrix(mesh)
        P = S if P is None else S @ P
        mesh = CatmullClark(mesh).fine
    direct = mr.catmull_clark(m, 3)
    np.testing.assert_allclose(P @ V, direct.vertices, atol=1e-13)
    np.testing.assert_array_equal(mesh.face_indices, direct.face_indices)


def test_cube_corner_after_one_level_is_five_ninths():
    fine = mr.catmull_clark(shapes.cube(2.0))
    # the corner (1,1,1) of a [-1,1]^3 cube: (k-2)/k v + (Σ v_j + Σ f_j)/k² with k = 3
    np.testing.assert_allclose(np.abs(fine.vertices[:8]), 5 / 9, atol=1e-15)
    # edge points (±1, ±1, 0)·3/4 and face points at the face centres
    np.testing.assert_allclose(np.sort(np.abs(fine.vertices[8:20]), axis=1), [[0, 0.75, 0.75]] * 12, atol=1e-15)
    np.testing.assert_allclose(np.sort(np.abs(fine.vertices[20:]), axis=1), [[0, 0, 1]] * 6, atol=1e-15)


def test_boundary_rules_on_open_grid():
    g = shapes.grid(4, 3, height=lambda x, y: np.sin(3 * x) * y)
    cc = CatmullClark(g, "edge")
    fine = cc.subdivide()
    V = g.vertices
    b = g.is_boundary_vertex
    # boundary edge points are edge midpoints
    be = g.boundary_edges
    np.testing.assert_allclose(fine.vertices[g.n_vertices + be], V[g.edges[be]].mean(1), atol=1e-15)
    # the boundary of the fine mesh depends on boundary vertices only (B-spline crease)
    S = cc.matrix()
    fb = fine.is_boundary_vertex
    assert np.all(S[fb][:, ~b].toarray() == 0)
    # corner vertex (0) under "edge" follows 3/4 v + 1/8 (neighbours), under "corner" it stays
    corner = 0
    nb = g.adjacency[[corner]].indices
    np.testing.assert_allclose(fine.vertices[corner], 0.75 * V[corner] + 0.125 * V[nb].sum(0), atol=1e-15)
    fine_c = mr.catmull_clark(g, 1, "corner")
    np.testing.assert_array_equal(fine_c.vertices[corner], V[corner])
    # a valence-3 boundary vertex is not a corner: same under both rules
    v3 = int(np.flatnonzero(b & (g.valence == 3))[0])
    np.testing.assert_allclose(fine_c.vertices[v3], fine.vertices[v3], atol=0)


def test_high_valence_and_several_components():
    # a fan of 9 triangles around vertex 0 (valence 9) plus a disjoint cube
    k = 9
    ang = np.arange(k) * 2 * np.pi / k
    fan_v = np.vstack([[0, 0, 1], np.stack([np.cos(ang), np.sin(ang), 0 * ang], 1)])
    fan_f = [[0, 1 + i, 1 + (i + 1) % k] for i in range(k)]
    c = shapes.cube()
    verts = np.vstack([fan_v, c.vertices + 5])
    faces = fan_f + (c.faces + len(fan_v)).tolist()
    m = mr.Mesh(verts, faces)
    assert m.n_components == 2 and m.valence[0] == k
    fine = mr.catmull_clark(m, 2)
    assert fine.n_components == 2
    V_ref, _ = reference_catmull_clark(verts, faces)
    np.testing.assert_allclose(mr.catmull_clark(m).vertices, V_ref, atol=1e-14)


def test_isolated_vertex_stays():
    m = mr.Mesh(np.vstack([shapes.cube().vertices, [[9, 9, 9]]]), shapes.cube().faces)
    fine = mr.catmull_clark(m)
    np.testing.assert_array_equal(fine.vertices[8], [9, 9, 9])


def test_real_scan_quads(bunny_quads):
    fine = mr.catmull_clark(bunny_quads, 2)
    assert np.all(fine.face_sizes == 4)
    assert fine.euler_characteristic == bunny_quads.euler_characteristic
    S = mr.catmull_clark_matrix(bunny_quads)
    f1 = CatmullClark(bunny_quads).subdivide()
    np.testing.assert_allclose(S @ bunny_quads.vertices, f1.vertices, atol=1e-13 * bunny_quads.bbox_diagonal)
    np.testing.assert_allclose(S.sum(axis=1), 1, atol=1e-14)
    V_ref, _ = reference_catmull_clark(bunny_quads.vertices, bunny_quads.face_list())
    np.testing.assert_allclose(f1.vertices, V_ref, atol=1e-12 * bunny_quads.bbox_diagonal)


def _pymeshlab_cc(mesh):
    import pymeshlab

    ms = pymeshlab.MeshSet()
    ms.add_mesh(mesh.to_pymeshlab())
    ms.meshing_surface_subdivision_catmull_clark(iterations=1)  # its default is 2 levels
    return ms.current_mesh().vertex_matrix()


def _nearest(points, queries):
    from scipy.spatial import cKDTree

    return cKDTree(points).query(queries)[0]


@pytest.mark.parametrize("name", ["torus", "cube", "grid"])
def test_against_pymeshlab(name):
    """What pymeshlab's (vcglib's) Catmull–Clark agrees with, and where it differs.

    Measured: face points and interior edge points agree (to pymeshlab's ~1e-7 float32
    round-off); its *vertex* points follow a different rule (cube corner 11/18 instead of the
    Catmull–Clark 5/9 = OpenSubdiv's value), and its boundary edge points are not midpoints.
    """
    m = {"torus": shapes.torus(6, 8), "cube": shapes.cube(), "grid": shapes.grid(4, 4, height=lambda x, y: x * x - y)}[name]
    theirs = _pymeshlab_cc(m)
    ours = mr.catmull_clark(m).vertices
    assert theirs.shape == ours.shape
    d = _nearest(theirs, ours)
    n, E = m.n_vertices, m.n_edges
    interior_edges = n + np.flatnonzero(m.edge_face_count == 2)
    assert d[n + E :].max() < 1e-6  # face points
    assert d[interior_edges].max() < 1e-6
    assert d[:n].max() > 1e-2  # vertex rule differs
    if name == "cube":
        np.testing.assert_allclose(theirs[np.argmax(theirs.sum(1))], 11 / 18, atol=1e-6)
        np.testing.assert_allclose(ours[np.argmax(ours.sum(1))], 5 / 9, atol=1e-15)


def test_one_api_shape():
    """docs/design.md §3: apply(V) gives positions of V's shape, subdivide(V) a Mesh on the fine
    topology, fine the topology alone."""
    m = SMALL["mixed"]
    cc = CatmullClark(m)
    V = m.vertices
    X = cc.apply(V)
    assert isinstance(X, np.ndarray) and X.shape == (cc.n_fine, 3)
    assert cc.apply(V[:, 0]).shape == (cc.n_fine,)
    np.testing.assert_allclose(cc.apply(V[:, 0]), X[:, 0], atol=0)
    fine = cc.subdivide(2 * V)
    assert isinstance(fine, mr.Mesh)
    np.testing.assert_allclose(fine.vertices, 2 * X, atol=1e-14)
    assert np.array_equal(cc.fine.face_indices, fine.face_indices)
    assert np.array_equal(cc.fine.faces, cc.fine_faces) and not cc.fine.vertices.any()
    np.testing.assert_allclose(cc.matrix().toarray(), mr.catmull_clark_matrix(m).toarray(), atol=0)


def test_rule_weights():
    """The rule constants of docs/design.md §6, from the one place that defines them."""
    from mr.subdivision import crease_point_weights, edge_point_weights, face_point_weight, vertex_point_weights

    assert face_point_weight(5) == 0.2
    assert [w.tolist() for w in edge_point_weights([True, False])] == [[0.25, 0.5], [0.25, 0.0]]
    for k in (2, 3, 4, 7):
        s, r, f = vertex_point_weights(k)
        assert (s, r, f) == pytest.approx(((k - 2) / k, 1 / k**2, 1 / k**2))
        assert s + k * r + k * f == pytest.approx(1.0)  # affine
    s, t = crease_point_weights()
    assert (s, t) == (0.75, 0.125) and s + 2 * t == 1.0


def test_bad_input():
    with pytest.raises(mr.MeshError, match="boundary"):
        mr.catmull_clark(shapes.cube(), 1, boundary="sharp")
    with pytest.raises(mr.MeshError, match="levels"):
        mr.catmull_clark(shapes.cube(), -1)
    # an edge shared by three faces
    v = np.random.default_rng(0).random((5, 3))
    m = mr.Mesh(v, [[0, 1, 2], [0, 1, 3], [0, 1, 4]])
    with pytest.raises(mr.TopologyError, match=r"edge \d+ .*shared by 3 faces"):
        mr.catmull_clark(m)
    # a bowtie vertex (two fans)
    v = np.random.default_rng(0).random((5, 3))
    m = mr.Mesh(v, [[0, 1, 2], [0, 3, 4]])
    with pytest.raises(mr.TopologyError, match="vertex 0"):
        mr.catmull_clark(m)


@pytest.mark.parametrize("boundary", ["edge", "corner"])
def test_creased_fine_sharpness_is_on_the_children_of_sharp_edges(boundary):
    """A fine edge (vertex point, edge point) of coarse edge e carries decrement(s_e); every
    other fine edge is smooth (the fine mesh aligns the children with its edges when read)."""
    from mr.creases import decrement

    rng = np.random.default_rng(3)
    for base in (shapes.torus(7, 5), shapes.grid(4, 3), shapes.mixed_patch(), shapes.cube()):
        es = np.where(rng.random(base.n_edges) < 0.4, rng.choice([0.5, 1.5, 10.0], base.n_edges), 0.0)
        cc = CatmullClark(base.with_sharpness(edge_sharpness=es), boundary)
        n = base.n_vertices
        want = {}
        for e, (a, b) in enumerate(base.edges):
            for v in (a, b):
                want[(min(v, n + e), max(v, n + e))] = float(decrement(np.array([es[e]]))[0])
        got = dict(zip(map(tuple, cc.fine.edges.tolist()), cc.fine.edge_sharpness.tolist()))
        assert all(got[k] == v for k, v in want.items())
        assert all(v == 0 for k, v in got.items() if k not in want)
        assert np.allclose(cc.matrix().sum(axis=1), 1.0)
