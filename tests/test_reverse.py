"""Reverse Catmull–Clark: unsubdivide, exact / least-squares / smooth reverse, detail frames."""

from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp

import mr
from mr import reverse as R
from mr import shapes
from mr.errors import MeshError, ParameterError, TopologyError
from mr.mesh import Mesh
from mr.reverse import (
    Details,
    exact_reverse_matrix,
    reverse_catmull_clark,
    reverse_positions,
    unsubdivide,
)
from mr.geometry import detail_frames, to_global, to_local, umbrella_energy
from mr.subdivision import CatmullClark


# ----------------------------------------------------------------------------- helpers
def _canon(faces):
    """Quads rotated to start at their smallest index, rows sorted (for set comparison)."""
    F = np.asarray(faces)
    s = np.argmin(F, axis=1)
    idx = (s[:, None] + np.arange(F.shape[1])) % F.shape[1]
    R = np.take_along_axis(F, idx, 1)
    return R[np.lexsort(R.T[::-1])]


def _same_polygons(a: Mesh, b: Mesh):
    """Same faces in the same order, each up to a cyclic rotation."""
    if a.n_faces != b.n_faces or not np.array_equal(a.face_sizes, b.face_sizes):
        return False
    for fa, fb in zip(a.face_list(), b.face_list()):  # small test meshes only
        k = len(fa)
        if not any(fa[i:] + fa[:i] == fb for i in range(k)):
            return False
    return True


def _join(*meshes):
    verts, faces, off = [], [], 0
    for m in meshes:
        verts.append(m.vertices)
        faces += [list(np.asarray(f) + off) for f in m.face_list()]
        off += m.n_vertices
    return Mesh(np.vstack(verts), faces)


def _honeycomb(nx=5, ny=4):
    """Open hexagonal patch: interior vertices of valence 3 far from any other valence."""
    centres = [(1.5 * i, np.sqrt(3) * (j + 0.5 * (i % 2))) for i in range(nx) for j in range(ny)]
    key, verts, faces = {}, [], []
    for cx, cy in centres:  # a handful of hexagons: a test fixture
        face = []
        for k in range(6):
            p = (cx + np.cos(np.pi * k / 3), cy + np.sin(np.pi * k / 3))
            kk = (round(p[0], 6), round(p[1], 6))
            if kk not in key:
                key[kk] = len(verts)
                verts.append([p[0], p[1], 0.1 * np.sin(p[0]) * np.cos(p[1])])
            face.append(key[kk])
        faces.append(face)
    return Mesh(np.array(verts), faces)


def _prism(k=3):
    t = np.arange(k) * 2 * np.pi / k
    v = np.concatenate([np.c_[np.cos(t), np.sin(t), np.zeros(k)], np.c_[np.cos(t), np.sin(t), np.ones(k)]])
    faces = [list(range(k))[::-1], list(range(k, 2 * k))] + [[i, (i + 1) % k, k + (i + 1) % k, k + i] for i in range(k)]
    return Mesh(v, faces)


def _wobble(mesh, seed=0, amount=0.05):
    rng = np.random.default_rng(seed)
    return mesh.with_vertices(mesh.vertices + amount * mesh.bbox_diagonal * rng.standard_normal(mesh.vertices.shape))


def _rel(a, b, scale):
    return float(np.abs(np.asarray(a) - np.asarray(b)).max() / scale)


BASES = {
    "cube": lambda: shapes.cube(),
    "affine cube": lambda: shapes.cube().with_vertices(shapes.cube().vertices @ np.array([[1, .3, .2], [0, 1.4, -.5], [.1, 0, .7]]) + [3, -1, 2]),
    "grid": lambda: _wobble(shapes.grid(5, 4), 1),
    "mixed tri/quad/pentagon": lambda: _wobble(shapes.mixed_patch(), 2, 0.02),
    "torus": lambda: _wobble(shapes.torus(8, 6), 3, 0.01),
    "tetrahedron": lambda: _wobble(shapes.tetrahedron(), 4),
    "triangular prism": lambda: _wobble(_prism(3), 5),
    "pentagonal prism": lambda: _wobble(_prism(5), 6),
    "honeycomb": lambda: _wobble(_honeycomb(), 7, 0.01),
    "components": lambda: _join(_wobble(shapes.mixed_patch(), 8, 0.02), shapes.cube(), _wobble(shapes.torus(6, 4), 9, 0.01), _wobble(shapes.tetrahedron(), 10)),
}


# ----------------------------------------------------------------------------- exact round trip
@pytest.mark.parametrize("boundary", ["edge", "corner"])
@pytest.mark.parametrize("name", list(BASES))
def test_exact_reverse_recovers_base(name, boundary):
    base = BASES[name]()
    fine = mr.catmull_clark(base, 1, boundary=boundary)
    us = unsubdivide(fine, boundary=boundary)
    assert us.coarse.n_vertices == base.n_vertices and us.coarse.n_faces == base.n_faces
    assert us.coarse.n_edges == base.n_edges
    # CC puts vertex points first, so the coarse numbering is the base numbering
    assert np.array_equal(us.vertex_of, np.arange(base.n_vertices))
    assert _same_polygons(us.coarse, base)
    assert np.array_equal(us.roles, CatmullClark(base).roles)
    assert set(us.labeling.tolist()) == {"primal"}
    coarse, det = reverse_catmull_clark(fine, boundary=boundary, unsubdivision=us)
    scale = base.bbox_diagonal
    if name == "cube":  # the cube is the minimum-norm solution of the singular system (see below)
        assert _rel(coarse.vertices, base.vertices, scale) < 1e-12
    assert _rel(coarse.vertices, base.vertices, scale) < 1e-12
    assert det.norm() / scale < 1e-12
    # lossless either way
    rec = us.apply(coarse.vertices) + det.to_global(fine, us.apply(coarse.vertices))
    assert _rel(rec, fine.vertices, scale) < 1e-12
    # the Mesh path: the fine faces with P̃ C
    sub = us.subdivide(coarse.vertices)
    assert isinstance(sub, Mesh) and np.array_equal(sub.faces, fine.faces)
    assert _rel(sub.vertices, us.apply(coarse.vertices), scale) == 0.0


def test_relabelled_forward_faces_equal_fine_faces():
    """cc_to_fine maps CatmullClark(coarse).fine_faces onto the fine faces (up to rotation)."""
    base = _wobble(shapes.mixed_patch(), 11, 0.02)
    fine = mr.catmull_clark(base)
    rng = np.random.default_rng(0)
    p = rng.permutation(fine.n_vertices)  # new index of old vertex i is inv[i]
    inv = np.argsort(p)
    F = inv[fine.faces][rng.permutation(fine.n_faces)]
    F = np.take_along_axis(F, (rng.integers(0, 4, (F.shape[0], 1)) + np.arange(4)) % 4, 1)
    shuffled = Mesh(fine.vertices[p], F)
    us = unsubdivide(shuffled)
    relabelled = us.cc_to_fine[CatmullClark(us.coarse).fine_faces]
    assert np.array_equal(_canon(relabelled), _canon(shuffled.faces))
    assert np.array_equal(us.cc_to_fine[us.fine_to_cc], np.arange(fine.n_vertices))
    # roles agree with the construction, through the permutation
    assert np.array_equal(us.roles, CatmullClark(base).roles[p])
    # the coarse positions are the base (up to the coarse relabelling vertex_of)
    coarse, det = reverse_catmull_clark(shuffled, unsubdivision=us)
    orig_coarse_index = p[us.vertex_of]  # old fine index of the vertex point = base vertex
    assert _rel(coarse.vertices, base.vertices[orig_coarse_index], base.bbox_diagonal) < 1e-12
    assert det.norm() / base.bbox_diagonal < 1e-12


def test_parents_match_construction():
    base = _wobble(shapes.grid(3, 2), 12)
    fine = mr.catmull_clark(base)
    us = unsubdivide(fine)
    cc = CatmullClark(base)
    n, E = base.n_vertices, base.n_edges
    assert np.array_equal(us.parent, np.concatenate([np.arange(n), np.arange(E), np.arange(base.n_faces)]))
    ep = us.edge_parents
    assert np.array_equal(ep[n:n + E], base.edges) and np.all(ep[:n] == -1)
    assert np.array_equal(us.edge_point, n + np.arange(E))
    assert np.array_equal(us.face_point, n + E + np.arange(base.n_faces))
    assert np.array_equal(cc.fine_faces, us.subdivision.fine_faces)


def test_isolated_vertices_are_kept():
    base = _wobble(shapes.grid(2, 2), 13)
    v = np.vstack([base.vertices, [[5.0, 5.0, 5.0]]])
    with_iso = Mesh(v, base.faces)
    fine = mr.catmull_clark(with_iso)
    coarse, det = reverse_catmull_clark(fine)
    assert coarse.n_vertices == with_iso.n_vertices
    assert _rel(coarse.vertices, with_iso.vertices, with_iso.bbox_diagonal) < 1e-12


# ----------------------------------------------------------------------------- the matrix
def test_exact_matrix_is_left_inverse():
    """A P̃ = I for bases where P̃ is injective (k ≠ 3, valence-3 layers, boundaries)."""
    for name in ["mixed tri/quad/pentagon", "honeycomb", "tetrahedron", "torus"]:
        base = BASES[name]()
        us = unsubdivide(mr.catmull_clark(base))
        A = exact_reverse_matrix(us)
        I = (A @ us.subdivision_matrix()).toarray()
        assert np.abs(I - np.eye(base.n_vertices)).max() < 1e-12, name
        assert isinstance(A, sp.csr_array)


def test_a_deep_valence3_cluster_is_reversed_exactly_layer_by_layer():
    # a 30 x 24 honeycomb: valence-3 layers 12 deep from the rim, each row the previous layer's
    # rows averaged (the layers' rows are built as blocks: 13 s at 10,000 hexagons, now 3 s)
    base = _honeycomb(30, 24)
    us = unsubdivide(mr.catmull_clark(base))
    A = exact_reverse_matrix(us)
    P = us.subdivision_matrix()
    np.testing.assert_allclose((A @ P).toarray(), np.eye(base.n_vertices), rtol=0, atol=1e-12)
    fine = mr.catmull_clark(base)
    scale = np.abs(base.vertices).max()
    coarse, _ = mr.reverse_catmull_clark(fine)
    assert np.abs(coarse.vertices - base.vertices).max() < 1e-12 * scale


def test_exact_matrix_rows_are_local():
    """Rows of A touch only the fine points of the 1-ring (k ≠ 3): bandwidth independent of n."""
    nnz = []
    for n in (6, 12, 24):
        base = _wobble(shapes.torus(n, n), 14, 0.01)
        A = exact_reverse_matrix(unsubdivide(mr.catmull_clark(base)))
        nnz.append(np.diff(A.indptr).max())
    assert nnz[0] == nnz[1] == nnz[2] == 1 + 4 + 4


def test_vertex_rule_against_slow_reference():
    """The vectorized k ≠ 3 / boundary rows equal the docs/design.md §6 formulas written per vertex."""
    base = _wobble(shapes.mixed_patch(), 15, 0.02)
    fine = mr.catmull_clark(base)
    us = unsubdivide(fine)
    C = exact_reverse_matrix(us) @ fine.vertices
    X = fine.vertices
    m = base
    n, E = m.n_vertices, m.n_edges
    for v in range(n):  # slow readable reference
        ring_e = [e for e in range(E) if v in m.edges[e]]
        faces = sorted({int(f) for f in m.corner_face[m.face_indices == v]})
        k = len(ring_e)
        if m.is_boundary_vertex[v]:
            be = [e for e in ring_e if m.edge_face_count[e] == 1]
            ref = 2 * X[v] - 0.5 * (X[n + be[0]] + X[n + be[1]])
        elif k != 3:
            ref = k / (k - 3) * X[v] - 4 / (k * (k - 3)) * sum(X[n + e] for e in ring_e) + 1 / (k * (k - 3)) * sum(X[n + E + f] for f in faces)
        else:
            continue
        assert np.allclose(C[v], ref, atol=1e-13)


# ----------------------------------------------------------------------------- valence 3 / cube
def test_cube_null_space_and_minimum_norm():
    """CC is singular on the cube: C + t·s gives the same fine mesh; we return the min-norm C."""
    cube = shapes.cube()
    s = np.array([(-1) ** (i + j + k) for i in range(2) for j in range(2) for k in range(2)], float)
    t = np.array([0.3, -0.2, 0.5])
    moved = cube.with_vertices(cube.vertices + s[:, None] * t)
    f1, f2 = mr.catmull_clark(cube), mr.catmull_clark(moved)
    assert np.abs(f1.vertices - f2.vertices).max() < 1e-15  # not injective
    rng = np.random.default_rng(16)
    bumpy = cube.with_vertices(cube.vertices + 0.2 * rng.standard_normal((8, 3)))
    fine = mr.catmull_clark(bumpy)
    for method in ("exact", "least-squares"):
        C, det = reverse_catmull_clark(fine, method)
        diff = C.vertices - bumpy.vertices
        # the difference is a multiple of s, and C is orthogonal to s
        tt = s @ diff / 8
        assert np.abs(diff - s[:, None] * tt).max() < 1e-12
        assert np.abs(s @ C.vertices).max() < 1e-12
        assert det.norm() < 1e-12  # P̃ C = F exactly
    # a translated, scaled, sheared cube satisfies Σ s_i v_i = 0 and is recovered exactly
    A = np.array([[2, .5, 0], [0, 1, .3], [.2, 0, 3]])
    par = cube.with_vertices(cube.vertices @ A + 7)
    C, _ = reverse_catmull_clark(mr.catmull_clark(par))
    assert _rel(C.vertices, par.vertices, par.bbox_diagonal) < 1e-12


# ----------------------------------------------------------------------------- labelings
def test_torus_dual_and_shifted_labelings():
    base = _wobble(shapes.torus(8, 6), 17, 0.01)
    fine = mr.catmull_clark(base)
    auto = unsubdivide(fine)
    assert auto.labeling.tolist() == ["primal"]
    dual = unsubdivide(fine, prefer="dual")
    assert dual.labeling.tolist() == ["dual"]
    assert np.all(dual.roles[auto.roles == 0] == 2) and np.all(dual.roles[auto.roles == 2] == 0)
    Cd, Dd = reverse_catmull_clark(fine, details="global", unsubdivision=dual)
    Cp, Dp = reverse_catmull_clark(fine, details="global", unsubdivision=auto)
    assert Dp.norm() < 1e-12 * base.bbox_diagonal < Dd.norm()
    # lossless with the dual too
    rec = dual.apply(Cd.vertices) + Dd.vectors
    assert _rel(rec, fine.vertices, base.bbox_diagonal) < 1e-12
    # an edge point forced to be a vertex point: the shifted grid (torus grids allow it)
    e = int(np.flatnonzero(auto.roles == 1)[0])
    sh = unsubdivide(fine, vertex_points=[e])
    assert sh.roles[e] == 0 and sh.coarse.n_faces == base.n_faces
    # auto on the shuffled order still finds the primal base
    rng = np.random.default_rng(18)
    p = rng.permutation(fine.n_vertices)
    shuffled = Mesh(fine.vertices[p], np.argsort(p)[fine.faces])
    us = unsubdivide(shuffled)
    assert np.array_equal(us.roles, auto.roles[p])


def test_dual_of_closed_cube():
    """CC(cube) also has octahedron labeling; auto keeps the cube (zero details)."""
    cube = BASES["affine cube"]()
    fine = mr.catmull_clark(cube)
    us = unsubdivide(fine)
    assert us.coarse.n_vertices == 8 and us.labeling.tolist() == ["primal"]
    oct_ = unsubdivide(fine, prefer="dual")
    assert oct_.coarse.n_vertices == 6 and np.all(oct_.coarse.face_sizes == 3)


def test_open_mesh_has_no_dual():
    fine = mr.catmull_clark(BASES["grid"]())
    assert unsubdivide(fine, prefer="dual").labeling.tolist() == ["primal"]
    with pytest.raises(TopologyError, match="face"):
        unsubdivide(fine, vertex_points=[int(np.flatnonzero(CatmullClark(BASES['grid']()).roles == 2)[0])])


# ----------------------------------------------------------------------------- errors
def test_no_subdivision_connectivity_real_scan(bunny_quads):
    quads = Mesh(bunny_quads.vertices, [f for f in bunny_quads.face_list() if len(f) == 4])
    with pytest.raises(TopologyError, match=r"face \d+"):
        unsubdivide(quads)


def test_no_subdivision_connectivity_random_quads():
    from scipy.spatial import Delaunay
    import pymeshlab

    rng = np.random.default_rng(19)
    P = rng.random((300, 2))
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(np.c_[P, np.zeros(len(P))], Delaunay(P).simplices))
    ms.meshing_tri_to_quad_by_smart_triangle_pairing()
    M = Mesh.from_pymeshlab(ms.current_mesh())
    quads = Mesh(M.vertices, [f for f in M.face_list() if len(f) == 4])
    with pytest.raises(TopologyError, match=r"face \d+"):
        unsubdivide(quads)


def test_error_messages():
    with pytest.raises(TopologyError, match="face 0 has 3 vertices"):
        unsubdivide(shapes.tetrahedron())
    # an odd cycle: a 3 x 3 torus grid
    with pytest.raises(TopologyError, match="odd cycle"):
        unsubdivide(shapes.torus(3, 4))
    # a quad grid that is not a CC mesh (5 x 5 quads: the classes do not alternate right)
    with pytest.raises(TopologyError, match=r"face \d+"):
        unsubdivide(shapes.grid(5, 5))
    with pytest.raises(ParameterError):
        unsubdivide(mr.catmull_clark(shapes.cube()), prefer="best")
    with pytest.raises(ParameterError):
        reverse_catmull_clark(mr.catmull_clark(shapes.cube()), method="magic")


# ----------------------------------------------------------------------------- methods and frames
def test_methods_details_ordering_on_exact_data():
    """On exact CC data all three recover... exact and LS exactly; smooth trades fit for energy."""
    base = BASES["torus"]()
    fine = mr.catmull_clark(base)
    us = unsubdivide(fine)
    Ce, De = reverse_catmull_clark(fine, "exact", unsubdivision=us)
    Cl, Dl = reverse_catmull_clark(fine, "least-squares", unsubdivision=us)
    Cs, Ds = reverse_catmull_clark(fine, "smooth", unsubdivision=us)
    assert _rel(Cl.vertices, base.vertices, base.bbox_diagonal) < 1e-10
    assert De.norm() < 1e-12 and Dl.norm() < 1e-10 < Ds.norm()
    assert umbrella_energy(Cs) < umbrella_energy(Ce)


def test_frames_orthonormal_and_inverse():
    base = _wobble(shapes.mixed_patch(), 20, 0.02)
    fine = mr.catmull_clark(base, 2)
    Fr = detail_frames(fine)
    assert np.abs(np.einsum("nij,nkj->nik", Fr, Fr) - np.eye(3)).max() < 1e-12
    assert np.allclose(np.linalg.det(Fr), 1.0)
    d = np.random.default_rng(21).standard_normal((fine.n_vertices, 3))
    assert np.abs(to_global(to_local(d, Fr), Fr) - d).max() < 1e-13
    # normals point outward-ish consistently: the local z is the area-weighted normal
    R = np.linalg.qr(np.random.default_rng(22).standard_normal((3, 3)))[0]
    R *= np.sign(np.linalg.det(R))
    Fr2 = detail_frames(fine.with_vertices(fine.vertices @ R.T))
    assert np.abs(Fr2 - Fr @ R.T).max() < 1e-10  # frames rotate with the surface


def test_local_details_roundtrip():
    base = BASES["honeycomb"]()
    fine = _wobble(mr.catmull_clark(base, 1), 23, 0.01)  # not exact CC: real details
    us = unsubdivide(fine)
    for method in ("exact", "least-squares", "smooth"):
        C, D = reverse_catmull_clark(fine, method, details="local", unsubdivision=us)
        base_f = us.apply(C.vertices)
        rec = base_f + D.to_global(fine, base_f)
        assert _rel(rec, fine.vertices, fine.bbox_diagonal) < 1e-12
        assert D.frame == "local"
    with pytest.raises(ParameterError):
        Details(np.zeros((3, 2)))


def test_quads_in_any_rotation_and_vertex_order():
    """Fine quads rotated by a random cyclic shift each and renumbered: same coarse mesh."""
    rng = np.random.default_rng(7)
    base = shapes.mixed_patch()
    fine = mr.catmull_clark(base, 1)
    Q = fine.faces
    shift = rng.integers(0, 4, Q.shape[0])
    Qr = np.take_along_axis(Q, (np.arange(4)[None, :] + shift[:, None]) % 4, axis=1)
    p = rng.permutation(fine.n_vertices)
    inv = np.empty_like(p)
    inv[p] = np.arange(p.size)
    rolled = Mesh(fine.vertices[p], inv[Qr])
    coarse, det = reverse_catmull_clark(rolled, details="global", prefer="primal", vertex_points=inv[:base.n_vertices])
    scale = base.bbox_diagonal
    assert coarse.n_faces == base.n_faces
    # vertex points are numbered in fine order: compare through the permutation
    us = unsubdivide(rolled, vertex_points=inv[:base.n_vertices])
    orig = p[us.vertex_of]  # original fine index = original coarse index
    assert np.abs(coarse.vertices - base.vertices[orig]).max() <= 1e-12 * scale
    assert det.norm() <= 1e-12 * scale
    assert np.abs(us.apply(coarse.vertices) + det.vectors - rolled.vertices).max() <= 1e-12 * scale


def _consistency_meshes():
    rng = np.random.default_rng(11)
    g = shapes.grid(5, 4)
    for _ in range(100):  # a manifold random subset: holes, boundaries, maybe isolated vertices
        holes = Mesh(g.vertices, g.faces[np.sort(rng.permutation(g.n_faces)[:13])])
        if holes.is_manifold:
            break
    bases = {
        "cube": shapes.cube(), "tetra": shapes.tetrahedron(), "grid": shapes.grid(3, 2),
        "torus": shapes.torus(5, 6), "mixed": shapes.mixed_patch(), "holes": holes,
        "cube+grid": Mesh(np.vstack([shapes.cube().vertices, shapes.grid(2, 2).vertices + 5]),
                          [list(f) for f in shapes.cube().faces] + [list(f + 8) for f in shapes.grid(2, 2).faces]),
    }
    for name, b in bases.items():
        b = b.with_vertices(b.vertices + 0.05 * rng.standard_normal(b.vertices.shape))
        for levels in (1, 2):
            for rule in ("edge", "corner"):
                yield pytest.param(b, levels, rule, id=f"{name}-L{levels}-{rule}")


@pytest.mark.parametrize("base,levels,rule", list(_consistency_meshes()))
def test_quad_local_rules_equal_the_sparse_operators(base, levels, rule):
    """The quad-local reverse and P̃C (the fast path, no coarse topology) equal the sparse
    matrices built from the coarse topology (exact_reverse_matrix, CatmullClark) to rounding,
    on noisy (non-CC) positions, with boundaries, both boundary rules, isolated vertices
    excluded, several components and valence-3 layers."""
    coarse = base if levels == 1 else mr.catmull_clark(base, levels - 1, boundary=rule)
    fine = mr.catmull_clark(coarse, 1, boundary=rule)
    rng = np.random.default_rng(levels)
    F = fine.vertices + 0.01 * rng.standard_normal(fine.vertices.shape)
    us = unsubdivide(fine.with_vertices(F), prefer="primal", boundary=rule)
    scale = np.abs(F).max()
    # before the matrix exists, reverse_positions takes the quad-local path (the matrix only
    # for closed all-valence-3 components, the cube)
    C_fast = reverse_positions(us, vertices=F)
    C_mat = exact_reverse_matrix(us) @ F
    assert np.abs(C_fast - C_mat).max() <= 1e-13 * scale
    P = us.subdivision_matrix()
    assert np.abs(us.apply(C_mat) - P @ C_mat).max() <= 1e-13 * scale
    # ‖A‖∞ estimate: exact without interior valence 3, an upper bound with it
    norm = float(abs(exact_reverse_matrix(us)).sum(axis=1).max())
    c = us.coarse
    if not np.any(~c.is_boundary_vertex & (c.valence == 3) & (c.vertex_face_count > 0)):
        assert us.amplification == pytest.approx(norm, rel=1e-12)
    else:
        assert us.amplification >= norm * (1 - 1e-12)


def test_auto_scores_the_whole_component_when_the_sample_ties():
    """A flat regular region fits every labeling: if the sampled ball lies in one, the
    candidates tie and are re-scored on all quads (here the lowest fine vertex is a face
    point, so preference order alone would pick the wrong, 'primal', labeling)."""
    N = 80
    base = shapes.torus(N, N)
    i, j = np.arange(N * N) % N, np.arange(N * N) // N
    ii, jj = (i + N // 2) % N, (j + N // 2) % N  # the bump is far from vertex 0
    base = base.with_vertices(np.c_[ii * 1.0, jj * 1.0, np.where((ii < 10) & (jj < 10), np.sin(ii) * np.cos(jj), 0.0)])
    cc = CatmullClark(base)
    f = cc.subdivide()
    n, E, F = cc.n_coarse, cc.n_edges, cc.n_faces
    order = np.r_[n + E + np.arange(F), n + np.arange(E), np.arange(n)]  # face points first
    inv = np.empty_like(order)
    inv[order] = np.arange(order.size)
    fine = Mesh(f.vertices[order], inv[f.face_indices.reshape(-1, 4)])
    assert fine.n_vertices > 16384  # larger than the sample
    coarse, det = reverse_catmull_clark(fine)
    assert coarse.n_vertices == base.n_vertices
    assert det.norm() <= 1e-12 * np.sqrt(fine.n_vertices) * np.abs(fine.vertices).max()


@pytest.mark.parametrize("extra_components", [0, 5])
def test_deep_breadth_first_trees(extra_components):
    """A long strip (BFS depth > 4096: the pointer-jumping fallback), alone and among more than
    four components (the super-root BFS): exact reverse and correct coarse counts."""
    parts = [shapes.grid(3000, 1)] + [shapes.grid(2, 2)] * extra_components
    V, faces, off = [], [], 0
    for k, p in enumerate(parts):
        V.append(p.vertices + [0.0, 3.0 * k, 0.0])
        faces += [list(fc + off) for fc in p.faces]
        off += p.n_vertices
    base = Mesh(np.vstack(V), faces)
    rng = np.random.default_rng(2)
    base = base.with_vertices(base.vertices + 0.01 * rng.standard_normal(base.vertices.shape))
    fine = mr.catmull_clark(base, 1)
    coarse, det = reverse_catmull_clark(fine, prefer="primal")
    assert coarse.n_vertices == base.n_vertices and coarse.n_faces == base.n_faces
    assert np.abs(coarse.vertices - base.vertices).max() <= 1e-12 * np.abs(base.vertices).max()
    assert det.norm() <= 1e-12 * np.abs(fine.vertices).max() * np.sqrt(fine.n_vertices)


def test_fast_path_input_checks_and_amplification_from_topology():
    fine = mr.catmull_clark(shapes.mixed_patch(), 1)
    us = unsubdivide(fine)
    X = fine.vertices
    with pytest.raises(ParameterError, match=r"29 rows \(one per fine vertex\)"):
        reverse_positions(us, vertices=np.vstack([X, X[:5]]))
    with pytest.raises(MeshError, match="real numbers"):
        us.apply(us.coarse.vertices.astype(str))
    with pytest.raises(MeshError, match="vertex 2 has a non-finite"):
        us.apply(np.where(np.arange(us.n_coarse)[:, None] == 2, np.nan, us.coarse.vertices))
    with pytest.raises(MeshError, match="vertex 2 has a non-finite"):
        us.subdivide(np.where(np.arange(us.n_coarse)[:, None] == 2, np.nan, us.coarse.vertices))
    with pytest.raises(ParameterError, match="lam"):
        reverse_positions(us, "smooth", lam=-1.0)
    # 1-D data goes through with its shape
    assert us.apply(us.coarse.vertices[:, 0]).shape == (us.n_fine,)
    assert reverse_positions(us, vertices=X[:, 0]).shape == (us.n_coarse,)
    # vertex_points=[] forces nothing
    assert np.array_equal(unsubdivide(fine, vertex_points=[]).roles, us.roles)
    # the amplification bound needs no reverse to have run, and equals the matrix row sums here
    us2 = unsubdivide(fine)
    assert us2.amplification == pytest.approx(float(abs(exact_reverse_matrix(us2)).sum(axis=1).max()))


def _fan(k, closed):
    """k triangles around vertex 0: a closed disc (0 interior) or an open half disc (0 on the
    boundary), with a little height so nothing is flat."""
    t = np.linspace(0, 2 * np.pi if closed else np.pi, k + (0 if closed else 1), endpoint=not closed)
    ring = np.c_[np.cos(t), np.sin(t), 0.1 * np.sin(3 * t)]
    m = len(ring)
    return Mesh(np.vstack([[0, 0, 0.5], ring]), [[0, 1 + i, 1 + (i + 1) % m] for i in range(k)])


def _glued_at_vertex_point(a, b):
    """Two fine meshes glued at their vertex 0 (a vertex point of each)."""
    n = a.n_vertices
    V = np.vstack([a.vertices, b.vertices + [5.0, 0, 0]])
    F = np.vstack([a.faces, b.faces + n])
    F[F == n] = 0
    return Mesh(V, F)


@pytest.mark.parametrize("k", [5, 300])  # 300 quads around one vertex: past the 256-round walk
@pytest.mark.parametrize("closed", [True, False])
def test_one_long_fan_per_vertex_point(k, closed):
    """A coarse vertex with k quads in one fan (a cycle if interior, a chain on the boundary) is
    manifold however long the fan (the lockstep walk, and past 256 rounds the counting by
    connected components)."""
    base = _wobble(_fan(k, closed), 3, 0.01)
    fine = mr.catmull_clark(base)
    us = unsubdivide(fine, prefer="primal")
    assert us.coarse.n_vertices == base.n_vertices and us.coarse.valence[0] == base.valence[0]
    coarse, _ = reverse_catmull_clark(fine, unsubdivision=us)
    assert _rel(coarse.vertices, base.vertices, base.bbox_diagonal) < 1e-11


@pytest.mark.parametrize("k", [5, 300])
@pytest.mark.parametrize("closed_a, closed_b", [(True, True), (False, True), (False, False)])
def test_every_second_fan_is_found(k, closed_a, closed_b):
    """Two fans at one vertex point (two cycles, a chain and a cycle, two chains), short and
    past 256 rounds: no manifold coarse mesh exists, and the error names the fans."""
    a = mr.catmull_clark(_fan(k, closed_a))
    b = mr.catmull_clark(_fan(k + 1, closed_b))
    with pytest.raises(TopologyError, match="fans"):
        unsubdivide(_glued_at_vertex_point(a, b))


def test_fine_bowtie_is_named():
    """Two subdivided grids glued at one vertex point: no manifold coarse mesh exists."""
    a = mr.catmull_clark(shapes.grid(2, 2))
    n = a.n_vertices
    V = np.vstack([a.vertices, a.vertices + [5.0, 0, 0]])
    F = np.vstack([a.faces, a.faces + n])
    F[F == n] = 0  # vertex 0 of the second copy becomes vertex 0 of the first
    with pytest.raises(mr.TopologyError, match="fans"):
        R.unsubdivide(mr.Mesh(V, F))


def _cc_quads(faces, n):
    """The Catmull–Clark fine quads of any coarse face list (connectivity only, as in
    mr.subdivision: vertex points, then edge points, then face points), even for faces that
    repeat a vertex, which no Mesh accepts."""
    key = {}
    for f in faces:
        for a, b in zip(f, f[1:] + f[:1]):
            key.setdefault((min(a, b), max(a, b)), len(key))
    quads = []
    for fi, f in enumerate(faces):
        for c, v in enumerate(f):
            nx, pv = f[(c + 1) % len(f)], f[c - 1]
            quads.append([v, n + key[min(v, nx), max(v, nx)], n + len(key) + fi, n + key[min(v, pv), max(v, pv)]])
    return np.array(quads), n + len(key) + len(faces)


@pytest.mark.parametrize("p", [2, 3, 5])  # a 6-gon (mixed with triangles), 8-gon, 12-gon
def test_coarse_face_using_a_vertex_twice_is_named(p):
    """A closed coarse surface whose big face passes through vertex 0 twice (the faces of its
    two wedges at 0 fill the gaps, so the fine mesh is a manifold quad mesh): unsubdivide names
    the face, for small faces (shifted comparisons) and large ones (sorted pairs)."""
    a = list(range(1, p + 1))
    b = list(range(p + 1, 2 * p + 1))
    faces = [[0] + a + [0] + b, [0] + a[::-1], [0] + b[::-1]]
    Q, n = _cc_quads(faces, 2 * p + 1)
    fine = Mesh(np.random.default_rng(p).standard_normal((n, 3)), Q)
    assert fine.is_manifold and fine.is_consistently_oriented
    with pytest.raises(TopologyError, match="same vertex twice"):
        unsubdivide(fine, prefer="primal")


@pytest.mark.parametrize("k", [6, 9, 12])
def test_large_faces_without_repeats_pass(k):
    """No false alarm from the repeated-vertex test on big faces (k-gon prisms)."""
    base = _wobble(_prism(k), k)
    us = unsubdivide(mr.catmull_clark(base))
    assert _same_polygons(us.coarse, base)


@pytest.mark.parametrize("n, faces", [
    (9, [[2, 6, 8, 0], [1, 4, 8, 6], [3, 0, 8, 4]]),  # one subdivided triangle, isolated 5 and 7
    (10, [[8, 6, 3, 4], [7, 2, 3, 6], [5, 9, 3, 2], [0, 4, 3, 9]]),  # one quad, isolated 1 and 8
])
def test_auto_on_tiny_meshes_with_isolated_vertices(n, faces):
    """Found by differential fuzzing: the breadth-first sample of such meshes was empty and the
    'auto' ranking crashed with a numpy casting error."""
    V = np.random.default_rng(0).normal(size=(n, 3))
    us = unsubdivide(Mesh(V, faces), prefer="auto")
    assert us.n_coarse == 5 and us.coarse.n_faces == 1
    assert np.array_equal(us.roles, unsubdivide(Mesh(V, faces), prefer="primal").roles)


def test_auto_scores_everything_when_a_flat_sample_nearly_ties():
    """Found by differential fuzzing: a flat, regular sample around vertex 0 fits every labeling
    up to a 1e-6 bump; the tie slack must be relative to the whole mesh, so that the whole
    component is scored and the labeling with the smallest details wins (not the sample's)."""
    nu = 200
    j, i = np.divmod(np.arange(nu * nu), nu)
    ii, jj = np.meshgrid(np.arange(nu), np.arange(nu))
    idx = lambda a, b: (b % nu) * nu + (a % nu)  # noqa: E731
    F = np.stack([idx(ii, jj), idx(ii + 1, jj), idx(ii + 1, jj + 1), idx(ii, jj + 1)], -1).reshape(-1, 4)
    x = np.where(i < nu // 2, i, i - nu).astype(float)
    y = np.where(j < nu // 2, j, j - nu).astype(float)
    r = np.hypot(x, y)
    V = np.stack([x, y, np.where(r > 0.475 * nu, 50.0 * (r - 0.475 * nu) ** 2, 0.0)], 1)
    V[60 * nu + 190, 2] += 1.12e-6
    mesh = Mesh(V, F)
    auto = unsubdivide(mesh, prefer="auto")
    norms = {vp: reverse_catmull_clark(mesh, unsubdivision=unsubdivide(mesh, vertex_points=[vp]))[1].norm()
             for vp in (0, nu + 1, 1)}  # primal, dual, edge-swap
    _, D = reverse_catmull_clark(mesh, unsubdivision=auto)
    assert D.norm() == pytest.approx(min(norms.values()), rel=1e-9)


@pytest.mark.parametrize("name", ["auto_estimate_61v", "auto_estimate_120v"])
def test_auto_picks_the_smallest_details_where_the_estimate_is_close(name):
    """Found by differential fuzzing: on small noisy components the quad-local estimate (no
    vertex-point residuals) can rank close candidates wrongly; the full comparison decides."""
    z = np.load(Path(__file__).parent / "data" / f"{name}.npz")
    mesh = Mesh(z["vertices"], z["faces"])
    auto = unsubdivide(mesh, prefer="auto")
    _, D = reverse_catmull_clark(mesh, unsubdivision=auto)
    got = np.bincount(auto.component, weights=np.einsum("ij,ij->i", D.vectors, D.vectors))
    best = np.full(got.size, np.inf)
    for v in range(mesh.n_vertices):  # every fitting labeling, forced through one vertex point
        try:
            us = unsubdivide(mesh, vertex_points=[v])
        except TopologyError:
            continue
        _, Dv = reverse_catmull_clark(mesh, unsubdivision=us)
        d2 = np.bincount(us.component, weights=np.einsum("ij,ij->i", Dv.vectors, Dv.vectors))
        c = us.component[v]
        best[c] = min(best[c], d2[c])
    assert np.all(got <= best * (1 + 1e-9) + 1e-12)


def _pillow():
    """Two quads glued along their whole boundary: rows of P̃ repeat columns before summing."""
    return Mesh(np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0.]]), [[0, 1, 2, 3], [3, 2, 1, 0]])


def _matrix_meshes():
    g = shapes.grid(4, 3)
    iso = Mesh(np.vstack([g.vertices, [[9, 9, 9.]]]), [list(f) for f in g.faces])
    bases = {
        "grid": g, "torus": shapes.torus(5, 6), "cube": shapes.cube(), "tetra": shapes.tetrahedron(),
        "mixed": shapes.mixed_patch(), "prism5": _prism(5), "prism9": _prism(9), "honeycomb": _honeycomb(3, 3),
        "pillow": _pillow(), "isolated": iso,
        "components": _join(shapes.grid(2, 2), shapes.torus(4, 4), _prism(5)),
    }
    for name, b in bases.items():
        for levels in (1, 2):
            for rule in ("edge", "corner"):
                yield pytest.param(b, levels, rule, id=f"{name}-L{levels}-{rule}")


@pytest.mark.parametrize("base,levels,rule", list(_matrix_meshes()))
def test_subdivision_matrix_equals_the_catmull_clark_operator(base, levels, rule):
    """P̃ written from the quad tables (all-quad tables, or per-entry offsets for n-gon faces
    and isolated vertices) is the CatmullClark matrix in fine order: same pattern, values to
    rounding, canonical with truthful flags, int32; both writers agree wherever both apply,
    in mr's vertex order, in a shuffled one (rows permuted into fine order) and with the
    faces reordered and rotated (quads out of coarse corner order)."""
    coarse = base if levels == 1 else mr.catmull_clark(base, levels - 1, boundary=rule)
    fine = mr.catmull_clark(coarse, 1, boundary=rule)
    rng = np.random.default_rng(levels)
    p = rng.permutation(fine.n_vertices)
    inv = np.empty_like(p)
    inv[p] = np.arange(p.size)
    shuffled = Mesh(fine.vertices[p], inv[fine.faces])
    # faces reordered and each quad rotated too: the quads' coarse corners are out of order
    Q = fine.faces[rng.permutation(fine.n_faces)]
    Q = np.take_along_axis(Q, (np.arange(4) + rng.integers(0, 4, Q.shape[0])[:, None]) % 4, axis=1)
    rolled = Mesh(fine.vertices, Q)
    for mesh, vp in ((fine, np.arange(coarse.n_vertices)), (shuffled, inv[:coarse.n_vertices]),
                     (rolled, np.arange(coarse.n_vertices))):
        us = unsubdivide(mesh, vertex_points=vp, boundary=rule)
        P = us.subdivision_matrix()
        ref = sp.csr_array(us.subdivision.matrix()[us.fine_to_cc])
        ref.sum_duplicates()
        ref.eliminate_zeros()
        assert P.shape == ref.shape and P.indices.dtype == np.int32 and P.indptr.dtype == np.int32
        assert P.has_sorted_indices and P.has_canonical_format
        Q = P.copy()
        Q.has_sorted_indices = False
        Q.sort_indices()  # the flag is true: sorting changes nothing
        assert np.array_equal(Q.indices, P.indices)
        assert np.array_equal(P.indptr, ref.indptr) and np.array_equal(P.indices, ref.indices)
        assert np.abs(P.data - ref.data).max() <= 1e-15
        assert np.abs(P.sum(axis=1) - 1).max() <= 1e-14  # affine rules
        quads = (np.diff(us.coarse.face_offsets) == 4).all() and us.coarse.vertex_face_count.min() > 0
        if quads:
            G = us.rules._matrix_general()
            assert np.array_equal(G.indptr, P.indptr) and np.array_equal(G.indices, P.indices)
            assert np.abs(G.data - P.data).max() <= 1e-15


def _dual_preferring_mesh():
    """A twice-subdivided cube with random positions on which "auto" takes the dual labelling
    (triangles around the cube's valence-3 corners: smaller details, found by trying seeds)."""
    fine = mr.catmull_clark(shapes.cube(), 2)
    return fine.with_vertices(np.random.default_rng(4).normal(size=fine.vertices.shape))


def test_coarse_quads_ranks_only_labellings_whose_coarse_mesh_is_all_quads():
    # coarse_quads takes the quad base where "auto" alone takes the dual, and leaves a
    # component that has no all-quad labelling (a subdivided tetrahedron: every face point on
    # 3 quads) to "auto"
    fine = _dual_preferring_mesh()
    tet = mr.catmull_clark(Mesh(np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]) * 5 + 20,
                                [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]))
    both = Mesh(np.vstack([fine.vertices, tet.vertices]),
                np.vstack([fine.face_indices.reshape(-1, 4), tet.face_indices.reshape(-1, 4) + fine.n_vertices]))
    auto = unsubdivide(both)
    quads = unsubdivide(both, coarse_quads=True)
    assert auto.labeling[0] == "dual" and np.any(auto.coarse.face_sizes == 3)
    assert list(quads.labeling) == ["primal", auto.labeling[1]]
    assert np.array_equal(quads.roles[:fine.n_vertices], unsubdivide(fine, prefer="primal").roles)
    assert np.array_equal(quads.roles[fine.n_vertices:], auto.roles[fine.n_vertices:])
    sizes = np.sort(quads.coarse.face_sizes)
    assert sizes[:4].tolist() == [3, 3, 3, 3] and np.all(sizes[4:] == 4)  # the tetrahedron's own base
    # decompose asks for it on every level but the last, so two levels come off
    mres = mr.decompose(fine, 2)
    assert np.all(mres.meshes[1].face_sizes == 4) and mres.coarse.n_faces == 6
    assert np.abs(mres.reconstruct().vertices - fine.vertices).max() < 1e-12 * fine.bbox_diagonal


def test_semi_regular_keeps_every_level_of_a_mesh_whose_auto_labelling_is_the_dual():
    # semi_regular's "keep" path counts the levels as decompose finds them (all-quad levels)
    fine = _dual_preferring_mesh()
    r = mr.semi_regular(fine, levels=2)
    assert r.method_used == "keep" and r.levels == 2 and r.base.n_faces == 6
    ed = mr.Editor(fine, levels=2, prepare="auto")
    assert ed.levels == 2 and np.all(ed.level_mesh(0).face_sizes == 4)


@pytest.mark.parametrize("bad", ["no", np.array([1, 0]), 1])
def test_coarse_quads_must_be_a_flag(bad):
    with pytest.raises(ParameterError, match="coarse_quads must be True or False"):
        unsubdivide(mr.catmull_clark(shapes.cube()), coarse_quads=bad)
