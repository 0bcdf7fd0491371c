"""Semi-sharp creases (docs/design.md §8): OpenSubdiv's masks, decay, exact reverse, fairing."""

import re

import numpy as np
import pytest

import mr
from mr import creases, shapes
from mr.creases import INFINITE
from mr.subdivision import CatmullClark


# ----------------------------------------------------------------------------- helpers
def noisy(mesh, seed=0, amount=0.05):
    rng = np.random.default_rng(seed)
    return mesh.with_vertices(mesh.vertices + amount * rng.standard_normal(mesh.vertices.shape))


def grid_with_crease_line(nu=4, nv=4, s=INFINITE):
    """Grid with a crease along the middle row of vertices (y = 0.5)."""
    g = shapes.grid(nu, nv)
    X = g.vertices
    e = g.edges
    mid = (np.abs(X[e[:, 0], 1] - 0.5) < 1e-9) & (np.abs(X[e[:, 1], 1] - 0.5) < 1e-9)
    return g.with_sharpness(edge_sharpness=(e[mid], s)), e[mid]


def two_components():
    a = shapes.cube()
    b = shapes.torus(4, 6)
    V = np.vstack([a.vertices, b.vertices + 5.0])
    F = a.face_list() + [list(np.asarray(f) + 8) for f in b.face_list()]
    return mr.Mesh(V, F)


def ngon_prism():
    """A pentagonal prism: two pentagons and five quads."""
    t = np.linspace(0, 2 * np.pi, 6)[:-1]
    V = np.concatenate([np.c_[np.cos(t), np.sin(t), np.zeros(5)], np.c_[np.cos(t), np.sin(t), np.ones(5)]])
    F = [[4, 3, 2, 1, 0], [5, 6, 7, 8, 9]] + [[i, (i + 1) % 5, 5 + (i + 1) % 5, 5 + i] for i in range(5)]
    return mr.Mesh(V, F)


def slow_vertex_point(mesh, v, boundary="edge"):
    """OpenSubdiv's ComputeVertexVertexMask for one vertex, written out from the source."""
    X = mesh.vertices
    E = mesh.edges
    inc = np.flatnonzero((E[:, 0] == v) | (E[:, 1] == v))
    nb = np.where(E[inc, 0] == v, E[inc, 1], E[inc, 0])
    s = np.array(mesh.edge_sharpness[inc])
    s[mesh.edge_face_count[inc] == 1] = INFINITE
    vs = float(mesh.vertex_sharpness[v])
    faces = np.flatnonzero([v in mesh.face(f) for f in range(mesh.n_faces)])
    fp = np.array([X[mesh.face(f)].mean(0) for f in faces])
    k = inc.size

    def dec(x):
        return 0.0 if x <= 1 else (INFINITE if x >= INFINITE else x - 1)

    def rule(vsh, es):
        n = int((es > 0).sum())
        return "corner" if vsh > 0 or n > 2 else ("crease" if n == 2 else "smooth")

    def mask(r, es):
        if r == "corner":
            return X[v]
        if r == "crease":
            a, b = nb[es > 0]
            return 0.75 * X[v] + 0.125 * (X[a] + X[b])
        return (k - 2) / k * X[v] + X[nb].sum(0) / k**2 + fp.sum(0) / k**2

    sc = np.array([dec(x) for x in s])
    pr, cr = rule(vs, s), rule(dec(vs), sc)
    if pr == cr or pr == "smooth":
        return mask(pr, s)
    tsum, tcnt = 0.0, 0
    if vs > 0 and dec(vs) <= 0:
        tsum, tcnt = vs, 1
    for x in s:
        if 0 < x <= 1:
            tsum += x
            tcnt += 1
    w = min(1.0, tsum / tcnt) if tcnt else 0.0
    return w * mask(pr, s) + (1 - w) * mask(cr, sc)


# ----------------------------------------------------------------------------- the mesh
def test_sharpness_on_the_mesh():
    c = shapes.cube()
    m = mr.Mesh(c.vertices, c.faces, edge_sharpness=([[1, 0], [0, 2]], [2.0, 12.0]),
                vertex_sharpness=([3], [1.5]))
    assert m.has_creases and not c.has_creases
    assert m.edge_sharpness.shape == (12,) and m.vertex_sharpness.shape == (8,)
    assert m.edge_sharpness[0] == 2.0 and m.edge_sharpness[1] == INFINITE  # clamped at 10
    assert m.vertex_sharpness[3] == 1.5
    for other in (m.with_vertices(2 * m.vertices), m.copy()):
        assert np.array_equal(other.edge_sharpness, m.edge_sharpness)
        assert np.array_equal(other.vertex_sharpness, m.vertex_sharpness)
    assert np.all(c.edge_sharpness == 0) and not c.has_creases  # nothing stored
    assert creases.from_blender(1.0) == 10.0 and creases.from_blender(0.5) == 2.5
    assert creases.to_blender(2.5) == 0.5


@pytest.mark.parametrize("kw, match", [
    (dict(edge_sharpness=([[0, 7]], [1.0])), "not an edge"),
    (dict(edge_sharpness=([[0, 1]], [-1.0])), "negative or NaN"),
    (dict(edge_sharpness=([[0, 1]], [np.nan])), "negative or NaN"),
    (dict(edge_sharpness=([0, 1, 2], [1.0, 2.0])), r"\(k, 2\)"),
    (dict(edge_sharpness=([[0, 1]], [1.0, 2.0])), "shape"),
    (dict(edge_sharpness=np.ones(5)), "shape"),
    (dict(edge_sharpness=([[0, 1], [1, 0]], 1.0)), "more than once"),
    (dict(edge_sharpness=([[0, 99]], [1.0])), "outside"),
    (dict(vertex_sharpness=([8], [1.0])), "outside"),
    (dict(vertex_sharpness=([0], ["x"])), "numbers"),
])
def test_bad_sharpness(kw, match):
    c = shapes.cube()
    with pytest.raises(mr.MeshError, match=match):
        mr.Mesh(c.vertices, c.faces, **kw)


def test_ply_round_trip_keeps_sharpness(tmp_path):
    c = shapes.cube().with_sharpness(edge_sharpness=([[0, 1], [2, 3]], [2.5, 10.0]),
                                     vertex_sharpness=([5], [0.75]))
    for binary in (True, False):
        p = tmp_path / f"c{binary}.ply"
        mr.write_mesh(p, c, binary=binary)
        back = mr.read_mesh(p)
        assert np.array_equal(back.edge_sharpness, c.edge_sharpness)
        assert np.array_equal(back.vertex_sharpness, c.vertex_sharpness)
    p = tmp_path / "plain.ply"
    mr.write_mesh(p, shapes.cube())
    assert b"element edge" not in p.read_bytes() and not mr.read_mesh(p).has_creases


# ----------------------------------------------------------------------------- subdivision
@pytest.mark.parametrize("levels", [1, 2, 3])
def test_all_sharp_cube_stays_a_cube(levels):
    c = shapes.cube().with_sharpness(edge_sharpness=np.full(12, INFINITE))
    f = mr.catmull_clark(c, levels)
    X = f.vertices
    assert np.allclose(np.abs(X).max(axis=1), 1.0, atol=1e-15)  # every point on the surface
    assert np.allclose(X[:8], c.vertices)  # corners fixed
    assert f.sharp_edges.size == 12 * 2**levels and np.all(f.edge_sharpness[f.sharp_edges] == INFINITE)


def test_crease_line_on_flat_grid_is_the_bspline_rule():
    g, line = grid_with_crease_line(4, 4)
    z = np.zeros(g.n_vertices)
    on = np.unique(line)
    z[on] = np.array([0.0, 1.0, 0.0, 2.0, 1.0])[np.argsort(g.vertices[on, 0])]
    g = g.with_vertices(np.c_[g.vertices[:, :2], z])
    cc = CatmullClark(g)
    F = cc.apply(g.vertices)
    xs = np.argsort(g.vertices[on, 0])
    pts = g.vertices[on][xs]
    # interior crease vertices: (a + 6v + b)/8; crease edge points: midpoints; ends are crease
    # vertices of the boundary (two sharp edges: boundary + crease → three → corner)
    for i in range(1, 4):
        assert np.allclose(F[on[xs][i]], (pts[i - 1] + 6 * pts[i] + pts[i + 1]) / 8, atol=1e-15)
    for e in line:
        j = int(np.flatnonzero((g.edges == e).all(1))[0])
        assert np.allclose(F[g.n_vertices + j], g.vertices[e].mean(0), atol=1e-15)
    assert np.allclose(F[on[xs][0]], pts[0]) and np.allclose(F[on[xs][-1]], pts[-1])  # corners


def test_single_sharp_edge_darts_and_corner_vertex():
    c = noisy(shapes.cube(), 1)
    m = c.with_sharpness(edge_sharpness=([[0, 1]], [INFINITE]), vertex_sharpness=([6], [INFINITE]))
    F = CatmullClark(m).apply(m.vertices)
    plain = CatmullClark(c).apply(c.vertices)
    assert np.allclose(F[0], plain[0]) and np.allclose(F[1], plain[1])  # darts: smooth rule
    j = int(np.flatnonzero((m.edges == [0, 1]).all(1))[0])
    assert np.allclose(F[8 + j], m.vertices[[0, 1]].mean(0))  # sharp edge point
    assert np.allclose(F[6], m.vertices[6])  # corner


@pytest.mark.parametrize("s", [0.5, 1.0, 1.5, 2.0, 3.25])
def test_semi_sharp_matches_opensubdiv_formulas(s):
    g, line = grid_with_crease_line(4, 4, s)
    g = noisy(g, 2)
    g = g.with_sharpness(edge_sharpness=g.edge_sharpness, vertex_sharpness=([12], [0.5]))
    F = CatmullClark(g).apply(g.vertices)
    for v in range(g.n_vertices):
        assert np.allclose(F[v], slow_vertex_point(g, v), atol=1e-14), v
    w_end, w_face = mr.subdivision.sharp_edge_point_weights(np.array([s]), np.array([True]))
    sig = min(s, 1.0)
    assert np.isclose(w_end[0], sig / 2 + (1 - sig) / 4) and np.isclose(w_face[0], (1 - sig) / 4)


def test_fractional_half_by_hand():
    """A crease of sharpness 0.5 through an interior valence-4 vertex, by hand."""
    g, line = grid_with_crease_line(2, 2, 0.5)
    X = noisy(g, 3).vertices
    g = g.with_vertices(X)
    v = 4  # the centre vertex
    nb = [1, 3, 5, 7]
    a, b = 3, 5  # its crease neighbours (y = 0.5)
    fp = [X[[0, 1, 4, 3]].mean(0), X[[1, 2, 5, 4]].mean(0), X[[3, 4, 7, 6]].mean(0), X[[4, 5, 8, 7]].mean(0)]
    smooth = 0.5 * X[v] + X[nb].sum(0) / 16 + np.sum(fp, 0) / 16
    crease = 0.75 * X[v] + (X[a] + X[b]) / 8
    # ComputeFractionalWeightAtVertex: two edges of s = 0.5 ≤ 1 → w = (0.5 + 0.5)/2 = 0.5
    expect = 0.5 * crease + 0.5 * smooth
    assert np.allclose(CatmullClark(g).apply(X)[v], expect, atol=1e-15)
    # edge point of the s = 0.5 edge (3, 4): 0.5 · midpoint + 0.5 · smooth
    j = int(np.flatnonzero((g.edges == [3, 4]).all(1))[0])
    smooth_e = (X[3] + X[4] + fp[0] + fp[2]) / 4
    assert np.allclose(CatmullClark(g).apply(X)[9 + j], 0.5 * X[[3, 4]].mean(0) + 0.5 * smooth_e, atol=1e-15)


def test_decay_per_level():
    c = shapes.cube().with_sharpness(edge_sharpness=([[0, 1], [0, 2], [0, 4]], [1.0, 2.5, INFINITE]),
                                     vertex_sharpness=([7], [1.5]))
    f1 = mr.catmull_clark(c, 1)
    f2 = mr.catmull_clark(c, 2)
    f3 = mr.catmull_clark(c, 3)
    assert sorted(np.unique(f1.edge_sharpness).tolist()) == [0.0, 1.5, 10.0]  # 1 → 0 after one level
    assert sorted(np.unique(f2.edge_sharpness).tolist()) == [0.0, 0.5, 10.0]
    assert sorted(np.unique(f3.edge_sharpness).tolist()) == [0.0, 10.0]
    assert np.count_nonzero(f1.edge_sharpness == 1.5) == 2 and np.count_nonzero(f3.edge_sharpness == 10) == 8
    assert f1.vertex_sharpness[7] == 0.5 and not np.any(f2.vertex_sharpness)


@pytest.mark.parametrize("boundary", ["edge", "corner"])
def test_matrix_equals_direct_and_rows_sum_to_one(boundary):
    for m in (grid_with_crease_line(4, 3, 1.5)[0], ngon_prism().with_sharpness(edge_sharpness=([[0, 1], [1, 2]], [0.5, 2.0])),
              shapes.mixed_patch().with_sharpness(edge_sharpness=(shapes.mixed_patch().edges[:3], [0.3, 4.0, 10.0]))):
        m = noisy(m, 4)
        S = mr.catmull_clark_matrix(m, boundary)
        f = mr.catmull_clark(m, 1, boundary)
        assert np.allclose(S @ m.vertices, f.vertices, atol=1e-14)
        assert np.allclose(S.sum(axis=1), 1.0)


def test_crease_path_ending_on_boundary_is_a_corner():
    g, line = grid_with_crease_line(4, 4)
    rules = creases.vertex_rules(g)
    ends = [v for v in np.unique(line) if g.is_boundary_vertex[v]]
    assert len(ends) == 2 and np.all(rules.parent[ends] == creases.RULE_CORNER)
    inner = [v for v in np.unique(line) if not g.is_boundary_vertex[v]]
    assert np.all(rules.parent[inner] == creases.RULE_CREASE)


def test_uncreased_meshes_unchanged():
    t = noisy(shapes.torus(5, 6))
    a = mr.catmull_clark_matrix(t)
    b = mr.catmull_clark_matrix(t.with_sharpness(edge_sharpness=np.zeros(t.n_edges)))
    assert (a != b).nnz == 0


# ----------------------------------------------------------------------------- exact reverse
def creased_bases():
    cube = noisy(shapes.cube(), 5, 0.1)
    out = {
        "all-sharp cube": cube.with_sharpness(edge_sharpness=np.full(12, INFINITE)),
        "cube semi": cube.with_sharpness(edge_sharpness=([[0, 1], [0, 2], [1, 3]], [2.5, INFINITE, 1.5]),
                                         vertex_sharpness=([7], [3.0])),
        # all interior valence 3 and smooth/dart: Catmull–Clark is singular on the alternating
        # vector (mr.reverse), so the exact base is returned for a parallelepiped only
        "dart cube": shapes.cube().with_sharpness(edge_sharpness=([[0, 1]], [INFINITE])),
        "grid crease line": noisy(grid_with_crease_line(5, 4)[0], 6),
        "grid semi line": noisy(grid_with_crease_line(5, 4, 3.5)[0], 7),
        "n-gons": noisy(ngon_prism(), 8).with_sharpness(edge_sharpness=([[0, 1], [1, 2], [2, 7]], [INFINITE, 2.5, 3.0])),
    }
    two = two_components()
    two = two.with_vertices(np.r_[two.vertices[:8], noisy(two, 9).vertices[8:]])  # (the cube: as above)
    out["two components"] = two.with_sharpness(edge_sharpness=(np.array([[0, 1], [8, 9], [9, 10]]), [INFINITE, 2.0, 2.0]))
    t = noisy(shapes.torus(6, 8), 10)
    loop = t.edges[(t.edges[:, 1] - t.edges[:, 0] == 1) & (t.edges[:, 0] < 7)]
    out["torus crease loop"] = t.with_sharpness(edge_sharpness=(loop, INFINITE))
    return out


@pytest.mark.parametrize("name", list(creased_bases()))
@pytest.mark.parametrize("levels", [1, 2, 3])
@pytest.mark.parametrize("given", [False, True])
def test_cc_then_reverse_returns_the_creased_base(name, levels, given):
    base = creased_bases()[name]
    fine = mr.catmull_clark(base, levels)
    es, vs = base.edge_sharpness, base.vertex_sharpness
    # visible at the fine level: s > levels (infinite stays); otherwise the caller gives it
    visible = (es > levels) | (es >= INFINITE)
    all_visible = np.all(visible | (es == 0)) and np.all((vs > levels) | (vs == 0) | (vs >= INFINITE))
    if given:
        se = base.sharp_edges
        mres = mr.decompose(fine, levels, edge_sharpness=(base.edges[se], es[se]),
                            vertex_sharpness=(np.arange(base.n_vertices), vs))
    else:
        mres = mr.decompose(fine, levels)
    c = mres.coarse
    scale = base.bbox_diagonal
    assert np.allclose(mres.reconstruct().vertices, fine.vertices, atol=1e-12 * scale)  # always lossless
    assert np.array_equal(c.edge_sharpness[visible], es[visible])
    if not (given or all_visible):
        assert np.all(c.edge_sharpness[~visible] == 0)  # decayed: cannot be seen
        return
    assert np.array_equal(c.edge_sharpness, es) and np.array_equal(c.vertex_sharpness, vs)
    assert np.abs(c.vertices - base.vertices).max() <= 1e-12 * scale
    assert max(d.norm() for d in mres.details) <= 1e-12 * scale


@pytest.mark.parametrize("boundary", ["edge", "corner"])
def test_reverse_with_boundaries(boundary):
    base = noisy(grid_with_crease_line(4, 5, 2.0)[0], 11)
    fine = mr.catmull_clark(base, 2, boundary)
    mres = mr.decompose(fine, 2, boundary=boundary)
    assert np.abs(mres.coarse.vertices - base.vertices).max() <= 1e-12
    us = mres.unsubdivisions[0]
    S = us.subdivision_matrix()
    assert np.allclose(S @ mres.coarse.vertices, us.fine.vertices, atol=1e-12)


def test_decayed_crease_needs_the_caller():
    base = noisy(grid_with_crease_line(4, 4, 0.5)[0], 12)
    fine = mr.catmull_clark(base, 1)
    assert not fine.has_creases  # 0.5 decayed to 0: invisible at the fine level
    coarse, det = mr.reverse_catmull_clark(fine)
    assert det.norm() > 1e-6  # read as smooth: the details absorb the difference
    line = base.edges[base.sharp_edges]
    us = mr.unsubdivide(fine, edge_sharpness=(line, 0.5))
    coarse, det = mr.reverse_catmull_clark(fine, unsubdivision=us)
    assert np.abs(coarse.vertices - base.vertices).max() <= 1e-12 and det.norm() <= 1e-12
    assert np.array_equal(coarse.edge_sharpness, base.edge_sharpness)
    with pytest.raises(mr.MeshError, match="cannot be a vertex point together"):
        mr.unsubdivide(fine, edge_sharpness=([[0, fine.n_vertices - 1]], 1.0))
    # decompose passes it to the coarsest level
    fine2 = mr.catmull_clark(base, 2)
    mres = mr.decompose(fine2, 2, edge_sharpness=(line, 0.5))
    assert np.abs(mres.coarse.vertices - base.vertices).max() <= 1e-12


def test_exact_reverse_matrix_inverts_creased_subdivision():
    for base in creased_bases().values():
        us = mr.unsubdivide(mr.catmull_clark(base))
        A = mr.exact_reverse_matrix(us)
        P = us.subdivision_matrix()
        AP = (A @ P).toarray()
        assert np.allclose(P @ AP, P.toarray(), atol=1e-12)  # P̃ A P̃ = P̃ always
        if not mr.reverse.rules.null_vectors(us.coarse):
            assert np.allclose(AP, np.eye(base.n_vertices), atol=1e-12)


def test_least_squares_with_creases():
    base = creased_bases()["cube semi"]
    fine = mr.catmull_clark(base)
    coarse, det = mr.reverse_catmull_clark(fine, "least-squares")
    assert np.abs(coarse.vertices - base.vertices).max() <= 1e-10


# ----------------------------------------------------------------------------- fairing
def test_fairing_respects_creases():
    base = noisy(grid_with_crease_line(6, 6)[0], 13)
    g = base.with_vertices(np.c_[base.vertices[:, :2], 0.1 * np.sin(7 * base.vertices[:, 0])])
    g = g.with_sharpness(edge_sharpness=g.edge_sharpness, vertex_sharpness=([24], [INFINITE]))
    op = mr.fairing.LocalFairing(g, 0.5, 2, boundary="curve")
    W = op.weights
    rules = creases.vertex_rules(g)
    E = g.edges
    for v in np.flatnonzero(rules.parent == creases.RULE_CREASE):
        if g.is_boundary_vertex[v]:
            continue
        cols = W.indices[W.indptr[v]:W.indptr[v + 1]]
        sharp_nb = np.unique(E[g.sharp_edges][(E[g.sharp_edges] == v).any(1)])
        assert set(cols.tolist()) == set(sharp_nb.tolist()) - {v}
    for v in np.flatnonzero(rules.parent == creases.RULE_CORNER):
        assert W.indptr[v + 1] == W.indptr[v]  # corners fixed
    # colouring constraint: no row reads its own class
    lab = op.coloring
    r = np.repeat(np.arange(g.n_vertices), np.diff(W.indptr))
    assert np.all(lab[r] != lab[W.indices])
    V = op.apply()
    assert np.allclose(V[24], g.vertices[24])
    assert np.abs(op.inverse(V) - g.vertices).max() <= 1e-12
    # a crease vertex stays on the plane of its crease line when the line is straight in z
    fl = g.with_vertices(np.c_[g.vertices[:, 0], g.vertices[:, 1], np.where(np.isin(np.arange(g.n_vertices), g.edges[g.sharp_edges]), 0.0, g.vertices[:, 2])])
    Vf = mr.fairing.LocalFairing(fl, 0.5, 3).apply()
    on = np.unique(fl.edges[fl.sharp_edges])
    assert np.allclose(Vf[on, 2], 0.0)


def test_fairing_round_trip_on_creased_cube():
    c = creased_bases()["cube semi"]
    fine = mr.catmull_clark(c, 2)
    op = mr.fairing.LocalFairing(fine, 0.4, 3)
    V = op.apply()
    assert np.abs(op.inverse(V) - fine.vertices).max() <= 1e-12 * fine.bbox_diagonal


# ----------------------------------------------------------------------------- tagging
def test_tag_sharp_edges():
    c = creases.tag_sharp_edges(shapes.cube())
    assert c.sharp_edges.size == 12 and np.all(c.edge_sharpness == INFINITE)
    f = mr.catmull_clark(c, 2)
    assert np.allclose(np.abs(f.vertices).max(axis=1), 1.0)
    t = creases.tag_sharp_edges(mr.catmull_clark(shapes.torus(8, 8), 1), angle=30)
    assert not t.has_creases
    half = creases.tag_sharp_edges(shapes.cube(), sharpness=2.0)
    assert np.all(half.edge_sharpness == 2.0)
    with pytest.raises(mr.ParameterError):
        creases.tag_sharp_edges(shapes.cube(), angle=-1)


@pytest.mark.parametrize("levels", [1, 2])
@pytest.mark.parametrize("s", [1.0, 1.5, 2.0])
def test_given_sharpness_fixes_the_labeling(levels, s):
    # A torus has several fitting labelings; without its faded creases the smallest-details
    # choice is another one, in which the base's own ids are not vertex points. The given
    # sharpness names vertex points, so only labelings that make them so are considered.
    t = noisy(shapes.torus(8, 6), 13)
    line = t.edges[:10]
    fine = mr.catmull_clark(t.with_sharpness(edge_sharpness=(line, s)), levels)
    mres = mr.decompose(fine, levels, edge_sharpness=(line, [s] * len(line)))
    assert np.abs(mres.coarse.vertices - t.vertices).max() <= 1e-12 * t.bbox_diagonal
    np.testing.assert_array_equal(mres.coarse.face_indices, t.face_indices)
    assert max(d.norm() for d in mres.details) <= 1e-12 * t.bbox_diagonal
    if levels == 1:
        us = mr.unsubdivide(fine, edge_sharpness=(line, s))
        assert us.labeling.tolist() == ["primal"]
        # ids that no labeling makes vertex points together (a vertex and an edge point) are
        # named as the sharpness' fault
        with pytest.raises(mr.TopologyError, match="edge_sharpness/vertex_sharpness: fine vertex"):
            mr.unsubdivide(fine, vertex_sharpness=([0, t.n_vertices], [1.0, 1.0]))


def test_crease_ids_that_cannot_be_coarse_vertices_are_named_in_the_callers_ids():
    fine = mr.catmull_clark(shapes.torus(6, 4), 2)
    with pytest.raises(mr.TopologyError, match=r"edge_sharpness/vertex_sharpness: vertices 0 and 24 of the input "
                                               r"cannot both be coarsest-level vertices .*level 2 of 2"):
        mr.decompose(fine, 2, vertex_sharpness=([0, 24], [1.0, 1.0]))
    # no creases given as empty arrays (a saved session writes them as []) is no creases
    m = mr.decompose(fine, 2, edge_sharpness=([], []))
    assert not m.coarse.has_creases


def test_sharpness_messages_name_the_offending_id_and_value():
    fine = mr.catmull_clark(mr.shapes.torus(6, 4), 2)
    with pytest.raises(mr.MeshError, match=r"vertex_sharpness: id 1000000 is not a vertex of the input mesh \(0\.\.383\)"):
        mr.decompose(fine, 2, vertex_sharpness=(np.array([10**6]), np.array([1.0])))
    with pytest.raises(mr.MeshError, match=r"edge_sharpness value nan \(entry 0\) is negative or NaN"):
        mr.decompose(fine, 2, edge_sharpness=(np.array([[0, 1]]), np.array([np.nan])))


def test_malformed_sharpness_is_a_mesh_error_naming_it():
    cube = mr.shapes.cube()
    fine = mr.catmull_clark(mr.shapes.torus(6, 5), 1)
    ragged = ([[0, 1], [2]], [1.0, 1.0])
    for call in (lambda: mr.Mesh(cube.vertices, cube.faces, edge_sharpness=ragged),
                 lambda: cube.with_sharpness(edge_sharpness=ragged),
                 lambda: mr.unsubdivide(fine, edge_sharpness=ragged),
                 lambda: mr.decompose(fine, 1, edge_sharpness=ragged)):
        with pytest.raises(mr.MeshError, match=r"\(k, 2\) vertex pairs of equal length, got \[\[0, 1\], \[2\]\]"):
            call()
    with pytest.raises(mr.MeshError, match="an \\(12,\\) array of numbers, got ndarray of dtype complex128"):
        mr.Mesh(cube.vertices, cube.faces, edge_sharpness=np.full(12, 1 + 2j))  # (was cast, dropping 2j)
    with pytest.raises(mr.MeshError, match="id 18446744073709551615 is not a vertex"):
        mr.Mesh(cube.vertices, cube.faces, edge_sharpness=(np.array([[0, 2 ** 64 - 1]], np.uint64), [1.0]))
    with pytest.raises(mr.MeshError, match="sharpness must be 0 \\(smooth\\) or more, got -1.0"):
        mr.creases.to_blender(-1.0)


def test_sharpness_errors_name_the_ids_the_caller_gave():
    torus = mr.shapes.torus(6, 5)
    for levels in (1, 2):
        fine = mr.catmull_clark(torus, levels)
        perm = np.random.default_rng(levels).permutation(fine.n_vertices)
        inv = np.argsort(perm)
        shuffled = mr.Mesh(fine.vertices[perm], inv[fine.faces])
        pair = [int(inv[0]), int(inv[2])]  # two base vertices that are not joined by an edge
        call = (lambda: mr.unsubdivide(shuffled, edge_sharpness=([pair], [0.5]))) if levels == 1 else \
               (lambda: mr.decompose(shuffled, 2, edge_sharpness=([pair], [0.5])))
        with pytest.raises(mr.MeshError, match=re.escape(f"{pair} (entry 0) is not an edge of the mesh")):
            call()


def test_given_coarsest_sharpness_raises_what_the_levels_show_never_lowers_it():
    torus = mr.shapes.torus(6, 5)
    sharp = torus.edges[:6]
    base = torus.with_sharpness(edge_sharpness=(sharp, 10.0))
    fine = mr.catmull_clark(base, 2)
    # (given 0.5 under children that stay at 10 replaced it: coarse positions off by 0.128)
    mres = mr.decompose(fine, 2, edge_sharpness=(sharp[:1], [0.5]))
    assert np.array_equal(mres.coarse.edge_sharpness, base.edge_sharpness)
    assert np.abs(mres.coarse.vertices - base.vertices).max() < 1e-13
    raised = mr.decompose(mr.catmull_clark(torus, 2), 2, edge_sharpness=(sharp[:1], [2.5]))
    assert raised.coarse.edge_sharpness.max() == 2.5


def test_every_editor_level_mesh_keeps_its_creases():
    torus = mr.shapes.torus(6, 5)
    base = torus.with_sharpness(edge_sharpness=(torus.edges[:6], 3.5))
    ed = mr.Editor(base, levels=3, prepare="subdivide")
    assert [ed.level_mesh(j).edge_sharpness.max() for j in range(4)] == [3.5, 2.5, 1.5, 0.5]
    for j in range(1, 3):  # (nothing edited: each level is the Catmull–Clark of the one below)
        np.testing.assert_allclose(mr.catmull_clark(ed.level_mesh(j)).vertices, ed.level_mesh(j + 1).vertices,
                                   rtol=0, atol=1e-14)


def test_a_reverse_refuses_a_boundary_rule_its_unsubdivision_does_not_have():
    fine = mr.catmull_clark(mr.shapes.grid(3, 3), 1, boundary="corner")
    with pytest.raises(mr.ParameterError, match="made with boundary='edge'"):
        mr.reverse_catmull_clark(fine, boundary="corner", unsubdivision=mr.unsubdivide(fine))
    coarse, details = mr.reverse_catmull_clark(fine, unsubdivision=mr.unsubdivide(fine, boundary="corner"))
    assert details.norm() < 1e-13
    with pytest.raises(mr.ParameterError, match="leave vertex_points out"):
        mr.reverse_catmull_clark(fine, vertex_points=[0], unsubdivision=mr.unsubdivide(fine))
