"""Vertex colourings (mr.coloring): red/green splits, greedy colourings, validation."""

from collections import deque
import re

import numpy as np
import pytest
import scipy.sparse as sp

import mr
from mr import datasets
from mr.coloring import (
    _smallest_missing,
    bipartite_coloring,
    check_coloring,
    color_classes,
    greedy_coloring,
    vertex_coloring,
)
from mr.errors import ParameterError, TopologyError


# ---------------------------------------------------------------------------- meshes made in code


def mixed_open_mesh():
    """Triangles, quads and a pentagon, with a boundary (an open fan around a pentagon)."""
    V = [[0, 0, 0], [1, 0, 0], [1.3, 0.9, 0], [0.5, 1.5, 0], [-0.3, 0.9, 0],  # pentagon 0..4
         [2, -0.5, 0], [2.2, 1.2, 0], [0.7, 2.5, 0], [-1.2, 1.5, 0], [-0.8, -0.7, 0], [0.5, -1, 0.2]]
    F = [[0, 1, 2, 3, 4], [1, 5, 6, 2], [2, 6, 7, 3], [3, 7, 8], [3, 8, 4], [4, 8, 9, 0], [0, 9, 10], [0, 10, 1]]
    return mr.Mesh(np.array(V, float), F)


def mixed_closed_mesh():
    """A closed cube-like mesh with triangles, quads and two pentagons (genus 0)."""
    V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1],
                  [0.5, 0.5, 1.2], [0.5, -0.2, 0.5], [1, 0.5, 0]], float)
    F = [[0, 3, 2, 10, 1], [1, 10, 2, 6, 5],  # pentagons (vertex 10 splits the edge 1-2)
         [4, 5, 8], [5, 6, 8], [6, 7, 8], [7, 4, 8],  # top: triangle fan
         [0, 1, 9], [1, 5, 9], [5, 4, 9], [4, 0, 9],  # front: triangle fan
         [2, 3, 7, 6], [3, 0, 4, 7]]
    return mr.Mesh(V, F)


def reference_bfs_parity(mesh):
    """Slow readable reference: BFS from the lowest vertex of each component, depth parity."""
    n = mesh.n_vertices
    nbrs = [[] for _ in range(n)]
    for i, j in mesh.edges.tolist():
        nbrs[i].append(j)
        nbrs[j].append(i)
    depth = [-1] * n
    for s in range(n):
        if depth[s] >= 0:
            continue
        depth[s] = 0
        q = deque([s])
        while q:
            v = q.popleft()
            for w in nbrs[v]:
                if depth[w] < 0:
                    depth[w] = depth[v] + 1
                    q.append(w)
    return np.array(depth) % 2


def assert_proper(mesh, labels):
    e = mesh.edges
    assert labels.dtype == np.int64
    assert labels.shape == (mesh.n_vertices,)
    assert not np.any(labels[e[:, 0]] == labels[e[:, 1]])
    k = labels.max() + 1
    assert set(np.unique(labels).tolist()) == set(range(k))  # labels 0..K-1, none missing


@pytest.fixture(scope="module")
def bunny_quads():
    return datasets.quad_scan("bunny", 1000)


@pytest.fixture(scope="module")
def triangle_scans():
    return {"bone": datasets.load_scan("bone"), "bunny": datasets.load_scan("bunny"),
            "airplane": datasets.load_scan("airplane")}


# ---------------------------------------------------------------------------- bipartite
def test_bipartite_matches_reference_bfs(bunny_quads):
    cc = mr.catmull_clark(bunny_quads)
    lab = vertex_coloring(cc, "bipartite")
    assert_proper(cc, lab)
    np.testing.assert_array_equal(lab, reference_bfs_parity(cc))
    assert abs(np.count_nonzero(lab == 0) - np.count_nonzero(lab == 1)) <= 0.1 * cc.n_vertices


@pytest.mark.parametrize("make", [mixed_open_mesh, mixed_closed_mesh, lambda: mr.shapes.torus(3, 5),
                                  lambda: datasets.load_scan("bone")])
def test_every_catmull_clark_mesh_is_two_colourable(make):
    base = make()
    fine = mr.catmull_clark(base)
    lab = vertex_coloring(fine, "bipartite")
    assert_proper(fine, lab)
    assert lab.max() == 1
    np.testing.assert_array_equal(lab, reference_bfs_parity(fine))
    # the classes are the paper's split: edge points versus vertex + face points (Fig. 11)
    roles = mr.CatmullClark(base).roles
    assert np.all((lab == lab[roles == 1][0]) == (roles == 1))


def test_open_mesh_boundary_is_coloured():
    m = mixed_open_mesh()
    assert not m.is_closed
    fine = mr.catmull_clark(m, 2)
    lab = vertex_coloring(fine)
    assert_proper(fine, lab)
    assert lab[fine.is_boundary_vertex].min() == 0 and lab[fine.is_boundary_vertex].max() == 1


def test_several_components_and_isolated_vertices():
    a = mr.shapes.torus(4, 6)
    b = mr.shapes.torus(6, 4)
    V = np.vstack([a.vertices, b.vertices + 10, [[50.0, 0, 0]]])
    F = np.vstack([a.faces, b.faces + a.n_vertices])
    m = mr.Mesh(V, F)
    lab = vertex_coloring(m)
    assert_proper(m, lab)
    assert lab[0] == 0 and lab[a.n_vertices] == 0  # each component's root is red
    assert lab[-1] in (0, 1)
    np.testing.assert_array_equal(lab, reference_bfs_parity(m))


def _named_edge(msg):
    i, j = map(int, re.search(r"edge \((\d+), (\d+)\)", msg).groups())
    return i, j


@pytest.mark.parametrize("make", [lambda: mr.shapes.torus(3, 3), lambda: mr.shapes.torus(4, 5),
                                  lambda: datasets.load_scan("bone"), mixed_open_mesh])
def test_odd_cycle_is_reported_with_an_edge_on_it(make):
    m = make()
    with pytest.raises(TopologyError, match="odd cycle") as info:
        vertex_coloring(m, "bipartite")
    i, j = _named_edge(str(info.value))
    assert m.adjacency[i, j] == 1
    # the reported cycle has odd length and consists of mesh edges
    length = int(re.search(r"odd cycle of length (\d+)", str(info.value)).group(1))
    assert length % 2 == 1
    # and greedy colours it
    lab = vertex_coloring(m, "greedy")
    assert_proper(m, lab)
    assert lab.max() + 1 <= m.valence.max() + 1


def test_torus_3x3_needs_three_colours():
    m = mr.shapes.torus(3, 3)
    lab = vertex_coloring(m, "greedy")
    assert_proper(m, lab)
    assert lab.max() + 1 >= 3


# ---------------------------------------------------------------------------- greedy
def test_smallest_missing_matches_reference():
    rng = np.random.default_rng(1)
    owner = rng.integers(0, 40, 300)
    colour = rng.integers(0, 6, 300)
    got = _smallest_missing(owner, colour, 45)
    for o in range(45):
        used = set(colour[owner == o].tolist())
        mex = next(c for c in range(10) if c not in used)
        assert got[o] == mex


def test_greedy_on_real_triangle_scans(triangle_scans):
    counts = {}
    for name, m in triangle_scans.items():
        lab = vertex_coloring(m, "greedy")
        assert_proper(m, lab)
        k = int(lab.max()) + 1
        counts[name] = (k, int(m.valence.max()))
        assert k <= m.valence.max() + 1
        assert k <= 6  # few in practice: 5 on these scans
        sizes = np.bincount(lab)
        assert np.all(np.diff(sizes) <= 0)  # numbered largest class first
    print("greedy colour counts (classes, max valence):", counts)


@pytest.mark.parametrize("field", ["random", "smooth", "ties"])
def test_jones_plassmann_is_greedy_in_priority_order(field):
    # each vertex takes the smallest colour of none of its higher-ranked neighbours: the
    # sequential greedy colouring by decreasing priority, however many rounds the order takes
    # (a smooth priority takes one per step of its gradient; they cost their winners' edges)
    m = mr.shapes.grid(40, 30).triangulate()
    x = m.vertices[:, 0] + 0.3 * m.vertices[:, 1]
    priority = {"random": np.random.default_rng(1).random(m.n_vertices), "smooth": x,
                "ties": np.round(x, 1)}[field]
    labels = greedy_coloring(m, priority=priority, seed=5, max_rounds=0)
    rank = np.empty(m.n_vertices, np.int64)
    rank[np.lexsort((np.random.default_rng(5).random(m.n_vertices), priority))] = np.arange(m.n_vertices)
    nbrs = [[] for _ in range(m.n_vertices)]
    for a, b in m.edges:
        nbrs[a].append(b)
        nbrs[b].append(a)
    sequential = np.full(m.n_vertices, -1)
    for v in np.argsort(-rank):  # (a loop over vertices: the test's reference)
        used = {sequential[u] for u in nbrs[v]}
        sequential[v] = next(c for c in range(len(used) + 1) if c not in used)
    # the same classes (greedy_coloring numbers them by size at the end)
    pairs = set(zip(labels.tolist(), sequential.tolist()))
    assert len(pairs) == len(set(labels.tolist())) == len(set(sequential.tolist()))


def test_greedy_is_deterministic_and_seedable():
    m = datasets.load_scan("bone")
    np.testing.assert_array_equal(vertex_coloring(m, "greedy"), vertex_coloring(m, "greedy"))
    other = vertex_coloring(m, "greedy", seed=3)
    assert_proper(m, other)


def test_greedy_on_quad_mesh_with_odd_cycles():
    m = mr.shapes.torus(5, 7)
    lab = greedy_coloring(m)
    assert_proper(m, lab)
    assert lab.max() + 1 == 3


def test_greedy_accepts_sparse_adjacency():
    m = mr.shapes.torus(3, 3)
    lab = greedy_coloring(sp.csr_array(m.adjacency))
    assert_proper(m, lab)


def test_auto_method():
    assert vertex_coloring(mr.shapes.torus(4, 4), "auto").max() == 1
    assert vertex_coloring(mr.shapes.torus(3, 3), "auto").max() >= 2


# ---------------------------------------------------------------------------- check_coloring
def test_check_coloring_accepts_and_compacts():
    m = mr.shapes.torus(4, 4)
    lab = vertex_coloring(m)
    np.testing.assert_array_equal(check_coloring(m, lab), lab)
    np.testing.assert_array_equal(check_coloring(m, 7 + 3 * lab), lab)
    np.testing.assert_array_equal(check_coloring(m, lab.astype(bool)), lab)
    np.testing.assert_array_equal(check_coloring(m, lab.astype(float)), lab)


def test_check_coloring_errors_name_the_problem():
    m = mr.shapes.torus(4, 4)
    lab = vertex_coloring(m)
    with pytest.raises(ParameterError, match=r"shape \(16,\)"):
        check_coloring(m, lab[:-1])
    with pytest.raises(ParameterError, match="integer"):
        check_coloring(m, lab + 0.5)
    with pytest.raises(ParameterError, match="integer"):
        check_coloring(m, np.array(["a"] * 16))
    bad = lab.copy()
    bad[0] = bad[1]
    with pytest.raises(ParameterError, match=r"edge \(0, 1\)") as info:
        check_coloring(m, bad)
    i, j = _named_edge(str(info.value))
    assert m.adjacency[i, j] == 1


@pytest.mark.parametrize("labels,pattern", [
    (np.zeros(16, np.int64), r"joins two vertices of class 0 \("),
    (np.full(16, 7, np.uint8), r"joins two vertices of class 7 \("),
    (np.full(16, 0.25), r"\(vertex 0: 0\.25\)$"),
    (np.array([0] * 15 + [np.nan]), r"\(vertex 15: nan\)$"),
    (np.array([0] * 3 + ["a"] + [0] * 12, dtype=object), r"\(vertex 3: 'a'\)$"),
])
def test_coloring_errors_show_plain_numbers(labels, pattern):
    """Messages show the label as the user wrote it, never numpy's repr (np.int64(0), np.float64(0.25))."""
    with pytest.raises(ParameterError, match=pattern) as info:
        check_coloring(mr.shapes.torus(4, 4), labels)
    assert "np." not in str(info.value)
    with pytest.raises(ParameterError, match=pattern):  # and through LocalFairing, the tester's call
        mr.LocalFairing(mr.shapes.torus(4, 4), coloring=labels)


def test_invalid_method():
    with pytest.raises(ParameterError, match="method"):
        vertex_coloring(mr.shapes.torus(4, 4), "red-green")


def test_color_classes_partition():
    m = datasets.load_scan("bone")
    lab = vertex_coloring(m, "greedy")
    cls = color_classes(lab)
    allv = np.sort(np.concatenate(cls))
    np.testing.assert_array_equal(allv, np.arange(m.n_vertices))
    for k, c in enumerate(cls):
        assert np.all(lab[c] == k)


def test_bipartite_on_large_grid_is_fast_enough():
    # 10^5 vertices: the BFS depth comes from pointer doubling, not a walk per vertex
    m = mr.shapes.torus(320, 320)
    lab = bipartite_coloring(m)
    i = np.arange(m.n_vertices)
    np.testing.assert_array_equal(lab, ((i // 320) + (i % 320)) % 2)
