"""Local fairing with local inverse (mr.fairing; paper §5.1, Eq. 17–18, Figures 10–12)."""

import warnings

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse import csgraph

import mr
from mr import datasets
from mr.coloring import vertex_coloring
from mr.errors import MeshError, ParameterError, TopologyError
from mr.fairing import (
    AdaptiveFairing,
    LocalFairing,
    adaptive_fairing,
    coarseness,
    fair,
    fairing_weights,
)
from mr.geometry import umbrella_energy

EPS = np.finfo(float).eps


# ---------------------------------------------------------------------------- meshes


def open_patch(mesh, keep_fraction=0.6):
    """The faces of a real mesh below a height, vertices compacted: an open surface."""
    c = mesh.face_centroids()[:, 1]
    keep = c < np.quantile(c, keep_fraction)
    faces = mesh.padded_faces()[keep]
    used = np.unique(faces)
    remap = np.full(mesh.n_vertices, -1)
    remap[used] = np.arange(used.size)
    return mr.Mesh(mesh.vertices[used], remap[faces])


@pytest.fixture(scope="module")
def cc_bunny():
    """A Catmull–Clark level of a real quad scan: all quads, 2-colourable (2002 vertices)."""
    return mr.catmull_clark(datasets.quad_scan("bunny", 1000))


@pytest.fixture(scope="module")
def bone():
    return datasets.load_scan("bone")


@pytest.fixture(scope="module")
def bunny_tri():
    return datasets.load_scan("bunny", 3000)


@pytest.fixture(scope="module")
def open_cc(cc_bunny):
    m = open_patch(cc_bunny)
    assert not m.is_closed
    return m


def rel_err(A, B, mesh):
    return float(np.abs(np.asarray(A) - np.asarray(B)).max() / mesh.bbox_diagonal)


def reference_fairing(mesh, V, omega, iterations, labels, boundary="fixed"):
    """Slow readable reference: Python loops over classes and vertices, Eq. 17."""
    nbrs = [[] for _ in range(mesh.n_vertices)]
    for i, j in mesh.edges.tolist():
        nbrs[i].append(j)
        nbrs[j].append(i)
    bnd = mesh.is_boundary_vertex
    bnbrs = [[] for _ in range(mesh.n_vertices)]
    for e in mesh.boundary_edges.tolist():
        i, j = mesh.edges[e]
        bnbrs[i].append(j)
        bnbrs[j].append(i)
    P = np.array(V, float)
    for _ in range(iterations):
        for c in range(labels.max() + 1):
            old = P.copy()
            for v in np.flatnonzero(labels == c):
                ring = nbrs[v]
                if bnd[v]:
                    if boundary == "fixed":
                        continue
                    if boundary == "curve":
                        ring = bnbrs[v]
                if not ring:
                    continue
                M = old[ring].mean(axis=0)
                P[v] = (1 - omega) * old[v] + omega * M
    return P


# ---------------------------------------------------------------------------- round trips
# Fairing damps rough components by up to (1 - ω)^2 per red/green iteration, so the inverse has
# to amplify round-off by as much: the round trip can only be as good as eps × (1 - ω)^(-2 it).
# We assert 1e-12 wherever that bound allows it and the bound itself everywhere else.
def roundtrip_bound(omega, iterations):
    return max(1e-12, 10 * EPS * (1 - omega) ** (-2 * iterations))


def _quiet_fairing(mesh, omega, iterations):
    """LocalFairing whose ConditioningWarning (asserted in test_numerical_limits) is expected:
    these tests check the error against the bound instead."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", mr.ConditioningWarning)
        return LocalFairing(mesh, omega, iterations)


@pytest.mark.parametrize("iterations", [1, 3, 10])
@pytest.mark.parametrize("omega", [0.1, 0.25, 0.5, 0.75, 0.9])
def test_roundtrip_cc_scan(cc_bunny, omega, iterations):
    f = _quiet_fairing(cc_bunny, omega, iterations)
    assert f.n_classes == 2
    V = cc_bunny.vertices
    err = rel_err(f.inverse(f.apply(V)), V, cc_bunny)
    assert err <= roundtrip_bound(omega, iterations)
    if iterations <= 3 and omega <= 0.75 or iterations == 1 or omega <= 0.25:
        assert err <= 1e-12


@pytest.mark.parametrize("name", ["bone", "bunny_tri"])
@pytest.mark.parametrize("omega,iterations", [(0.5, 1), (0.5, 10), (0.9, 1), (0.9, 3), (0.25, 10)])
def test_roundtrip_triangle_scans_greedy(name, omega, iterations, request):
    m = request.getfixturevalue(name)
    f = _quiet_fairing(m, omega, iterations)  # not bipartite: greedy colouring
    assert 3 <= f.n_classes <= 6
    V = m.vertices
    err = rel_err(f.inverse(f.apply(V)), V, m)
    assert err <= roundtrip_bound(omega, iterations)
    if (omega, iterations) in {(0.5, 1), (0.9, 1), (0.25, 10)}:
        assert err <= 1e-12


def test_error_growth_table(cc_bunny, bone):
    """The measured round-trip errors (printed with -s; quoted in the LocalFairing docstring)."""
    rows = []
    for m, name in [(cc_bunny, "cc-bunny"), (bone, "bone")]:
        for it in (1, 3, 10):
            errs = []
            for om in (0.1, 0.25, 0.5, 0.75, 0.9):
                with warnings.catch_warnings():  # the ill-conditioned ones warn (test_numerical_limits)
                    warnings.simplefilter("ignore", mr.ConditioningWarning)
                    f = LocalFairing(m, om, it)
                errs.append(rel_err(f.inverse(f.apply(m.vertices)), m.vertices, m))
            rows.append((name, it, errs))
    for name, it, errs in rows:
        print(name, it, " ".join(f"{e:.1e}" for e in errs))
    # error grows with ω and iterations (amplification per step up to (1 + ω)/(1 − ω))
    cc10 = rows[2][2]
    assert cc10[-1] > cc10[0]


def test_inverse_of_apply_and_apply_of_inverse(cc_bunny):
    f = LocalFairing(cc_bunny, 0.5, 2)
    rng = np.random.default_rng(0)
    X = rng.normal(size=(cc_bunny.n_vertices, 3))
    assert np.abs(f.apply(f.inverse(X)) - X).max() <= 1e-12 * np.abs(X).max()
    assert np.abs(f.inverse(f.apply(X)) - X).max() <= 1e-12 * np.abs(X).max()


def test_layouts_are_bit_identical(cc_bunny, bone, open_cc):
    """layout is performance only: both layouts sum every row in the same order, so apply,
    inverse and the single steps agree bit for bit (2 classes, 5 greedy classes, a boundary,
    geometric weights; the tester's catmull_clark(torus(20, 20)) differed in 1217 entries)."""
    cases = [(mr.catmull_clark(mr.shapes.torus(20, 20), 1), {}), (cc_bunny, {}), (bone, {}),
             (bone, {"weights": "inverse-distance"}), (open_cc, {"boundary": "curve"})]
    X = np.random.default_rng(4).standard_normal((max(m.n_vertices for m, _ in cases), 2))
    for m, kw in cases:
        for omega, it in ((0.4, 3), (0.5, 1), (0.9, 2)):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", mr.ConditioningWarning)
                a = LocalFairing(m, omega, it, layout="permuted", **kw)
                b = LocalFairing(m, omega, it, layout="global", **kw)
            for V in (m.vertices, X[: m.n_vertices]):
                np.testing.assert_array_equal(a.apply(V), b.apply(V))
                np.testing.assert_array_equal(a.inverse(V), b.inverse(V))
                for k in range(a.n_classes):
                    np.testing.assert_array_equal(a.step(V, k), b.step(V, k))
                    np.testing.assert_array_equal(a.step(V, k, inverse=True), b.step(V, k, inverse=True))
        assert abs(a.matrix() - b.matrix()).max() == 0


# ---------------------------------------------------------------------------- vs reference
@pytest.mark.parametrize("boundary", ["fixed", "curve", "free"])
def test_matches_slow_reference(boundary):
    base = datasets.load_scan("bone", 200)
    patch = open_patch(mr.catmull_clark(base))
    for m, method in [(patch, "bipartite"), (open_patch(base), "greedy")]:
        lab = vertex_coloring(m, method)
        f = LocalFairing(m, 0.3, 2, coloring=lab, boundary=boundary)
        ref = reference_fairing(m, m.vertices, 0.3, 2, lab, boundary)
        np.testing.assert_allclose(f.apply(m.vertices), ref, rtol=0, atol=1e-14 * m.bbox_diagonal)


# ---------------------------------------------------------------------------- matrices
@pytest.mark.parametrize("name", ["cc_bunny", "bone"])
def test_matrices(name, request):
    m = request.getfixturevalue(name)
    f = LocalFairing(m, 0.6, 2)
    S, Si = f.matrix(), f.inverse_matrix()
    assert isinstance(S, sp.csr_array) and isinstance(Si, sp.csr_array)
    V = m.vertices
    assert rel_err(S @ V, f.apply(V), m) <= 1e-14
    assert rel_err(Si @ V, f.inverse(V), m) <= 1e-13
    eye = sp.eye_array(m.n_vertices)
    assert abs(Si @ S - eye).max() <= 1e-12
    assert abs(S @ Si - eye).max() <= 1e-12
    # affine: rows sum to one, so translations are reproduced
    np.testing.assert_allclose(S.sum(axis=1), 1, atol=1e-14)
    np.testing.assert_allclose(Si.sum(axis=1), 1, atol=1e-12)


# ---------------------------------------------------------------------------- locality
def ring_distance(mesh, v):
    return csgraph.shortest_path(mesh.adjacency, indices=v, unweighted=True, directed=False)


@pytest.mark.parametrize("name,iterations", [("cc_bunny", 1), ("cc_bunny", 3), ("bone", 2)])
def test_local_inverse_of_an_edit(name, iterations, request):
    m = request.getfixturevalue(name)
    f = LocalFairing(m, 0.5, iterations)
    smooth = f.apply(m.vertices)
    v = 123
    edited = smooth.copy()
    edited[v] += [0.0, 0.0, 0.05 * m.bbox_diagonal]
    changed = np.flatnonzero(np.abs(f.inverse(edited) - f.inverse(smooth)).max(axis=1) > 0)
    dist = ring_distance(m, v)
    radius = f.n_classes * iterations
    assert radius == f.radius
    assert dist[changed].max() <= radius
    assert changed.size < 0.25 * m.n_vertices
    assert dist[changed].max() >= 1  # the edit does spread (it is not a no-op)
    # the forward operator is local in the same way
    fchanged = np.flatnonzero(np.abs(f.apply(edited) - f.apply(smooth)).max(axis=1) > 0)
    assert dist[fchanged].max() <= radius


def test_bandwidth_independent_of_mesh_size():
    """nnz per row and per column of S and S⁻¹ is the same on 32² (10³) and 320² (10⁵) grids."""
    stats = {}
    for k in (32, 320):
        m = mr.shapes.torus(k, k)
        f = LocalFairing(m, 0.5, 2)
        Si = f.inverse_matrix()
        S = f.matrix()
        rows = np.diff(Si.indptr)
        cols = np.diff(sp.csc_array(Si).indptr)
        stats[k] = (rows.max(), cols.max(), np.diff(S.indptr).max(), m.n_vertices)
    print("max nnz per row/col of S^-1, per row of S:", stats)
    assert stats[32][:3] == stats[320][:3]
    assert stats[32][0] <= 2 * (2 * 4) ** 2  # within the radius-4 diamond, far below n


def test_bandwidth_on_real_meshes(cc_bunny):
    f = LocalFairing(cc_bunny, 0.5, 1)
    Si = f.inverse_matrix()
    # every non-zero of row i lies within n_classes × iterations rings of i
    r = np.repeat(np.arange(Si.shape[0]), np.diff(Si.indptr))
    for i in (0, 500, 1500):
        dist = ring_distance(cc_bunny, i)
        assert dist[Si.indices[r == i]].max() <= 2
    assert np.diff(Si.indptr).max() < 60


# ---------------------------------------------------------------------------- fairness
@pytest.mark.parametrize("name", ["cc_bunny", "bone", "bunny_tri"])
def test_umbrella_energy_drops(name, request):
    m = request.getfixturevalue(name)
    E0 = umbrella_energy(m)
    E = [umbrella_energy(m, LocalFairing(m, 0.5, it).apply(m.vertices)) for it in (1, 2, 5)]
    assert E[0] < 0.85 * E0
    assert E[0] > E[1] > E[2]
    print(name, "umbrella energy", E0, "->", E)


def test_red_green_two_steps(cc_bunny):
    """Figure 11 (d)/(e): the first step moves one class with the other held, then vice versa."""
    f = LocalFairing(cc_bunny, 0.5, 1)
    V = cc_bunny.vertices
    red, green = f.classes
    step1 = f.step(V, 0)
    assert np.array_equal(step1[green], V[green])  # exactly unchanged
    assert np.all(np.any(step1[red] != V[red], axis=1))
    step2 = f.step(step1, 1)
    assert np.array_equal(step2[red], step1[red])
    assert np.all(np.any(step2[green] != step1[green], axis=1))
    np.testing.assert_array_equal(step2, f.apply(V))
    # each step is undone by Eq. 18 for that class alone
    np.testing.assert_allclose(f.step(step2, 1, inverse=True), step1, atol=1e-15 * cc_bunny.bbox_diagonal)


def test_fair_function(cc_bunny):
    out = fair(cc_bunny, 0.5, 2)
    assert isinstance(out, mr.Mesh)
    np.testing.assert_array_equal(out.vertices, LocalFairing(cc_bunny, 0.5, 2).apply(cc_bunny.vertices))


# ---------------------------------------------------------------------------- boundaries etc.
def test_boundary_fixed_curve_free(open_cc):
    m = open_cc
    b = m.is_boundary_vertex
    V = m.vertices
    fixed = LocalFairing(m, 0.5, 2).apply(V)
    assert np.array_equal(fixed[b], V[b])
    assert np.all(np.any(fixed[~b & ~m.is_isolated] != V[~b & ~m.is_isolated], axis=1))
    for mode in ("curve", "free"):
        f = LocalFairing(m, 0.5, 3, boundary=mode)
        out = f.apply(V)
        assert np.all(np.any(out[b] != V[b], axis=1))
        assert rel_err(f.inverse(out), V, m) <= 1e-12
    # "curve": after one step a boundary vertex lies on the segment-average of its two
    # boundary neighbours (held during its step): check through the matrix rows
    S = LocalFairing(m, 0.5, 1, boundary="curve").step(V, 0)
    W = fairing_weights(m, boundary="curve")
    bv = np.flatnonzero(b)
    assert np.all(np.diff(W[bv].indptr) == 2)  # two boundary neighbours each
    moved = bv[LocalFairing(m, 0.5, 1, boundary="curve").coloring[bv] == 0]
    np.testing.assert_allclose(S[moved], 0.5 * V[moved] + 0.5 * (W[moved] @ V), atol=1e-15)


def test_free_boundary_shrinks_border_fixed_does_not(open_cc):
    m = open_cc
    tri = m.triangulate().faces

    def area(P):
        return 0.5 * np.linalg.norm(np.cross(P[tri[:, 1]] - P[tri[:, 0]], P[tri[:, 2]] - P[tri[:, 0]]), axis=1).sum()

    def border_length(P):
        e = m.edges[m.boundary_edges]
        return np.linalg.norm(P[e[:, 0]] - P[e[:, 1]], axis=1).sum()

    out = {mode: LocalFairing(m, 0.5, 5, boundary=mode).apply() for mode in ("fixed", "curve", "free")}
    assert border_length(out["fixed"]) == border_length(m.vertices)
    assert border_length(out["curve"]) < 0.8 * border_length(m.vertices)  # the zigzag cut is faired
    # the surface shrinks from its border only when the boundary is free
    assert area(out["free"]) < area(out["curve"]) < area(out["fixed"]) < area(m.vertices)


def test_isolated_vertices_stay_put(cc_bunny):
    V = np.vstack([cc_bunny.vertices, [[5.0, 5.0, 5.0]]])
    m = mr.Mesh(V, cc_bunny.faces)
    f = LocalFairing(m, 0.5, 3)
    out = f.apply(V)
    assert np.array_equal(out[-1], V[-1])
    assert rel_err(f.inverse(out), V, m) <= 1e-13


def test_does_not_modify_input_and_accepts_1d(cc_bunny):
    f = LocalFairing(cc_bunny, 0.5, 2)
    V = np.array(cc_bunny.vertices)
    keep = V.copy()
    f.apply(V)
    f.inverse(V)
    np.testing.assert_array_equal(V, keep)
    x = V[:, 0].copy()
    np.testing.assert_allclose(f.apply(x), f.apply(V)[:, 0], atol=1e-15)
    assert f.apply(x).shape == x.shape
    # Fortran-ordered and more columns work too
    X = np.asfortranarray(np.hstack([V, V]))
    np.testing.assert_allclose(f.apply(X)[:, 3:], f.apply(V), atol=1e-15)


def test_user_coloring(cc_bunny, bone):
    lab = vertex_coloring(bone, "greedy")
    f = LocalFairing(bone, 0.5, 1, coloring=lab[::-1].copy() * 0 + lab)
    assert f.n_classes == lab.max() + 1
    # a valid 2-colouring given explicitly, and swapped
    red = vertex_coloring(cc_bunny)
    a = LocalFairing(cc_bunny, 0.5, 1, coloring=red).apply()
    b = LocalFairing(cc_bunny, 0.5, 1, coloring=1 - red).apply()
    assert not np.array_equal(a, b)  # the order of the classes matters (S1 S2 ≠ S2 S1)
    f = LocalFairing(cc_bunny, 0.5, 1, coloring="greedy")
    assert rel_err(f.inverse(f.apply()), cc_bunny.vertices, cc_bunny) < 1e-14


def test_bipartite_required_when_asked(bone):
    with pytest.raises(TopologyError, match="odd cycle"):
        LocalFairing(bone, 0.5, coloring="bipartite")
    odd = mr.shapes.torus(3, 3)
    with pytest.raises(TopologyError, match="odd cycle"):
        LocalFairing(odd, 0.5, coloring="bipartite")
    f = LocalFairing(odd, 0.5, 2)  # default falls back to the greedy colouring
    assert f.n_classes == 3
    assert rel_err(f.inverse(f.apply()), odd.vertices, odd) <= 1e-14


# ---------------------------------------------------------------------------- weights
@pytest.mark.parametrize("kind", ["uniform", "cotangent", "inverse-distance"])
def test_weights_rows_and_roundtrip(bone, kind):
    W = fairing_weights(bone, kind)
    assert W.min() >= 0
    np.testing.assert_allclose(W.sum(axis=1), 1, atol=1e-14)
    assert W.diagonal().max() == 0
    f = LocalFairing(bone, 0.5, 3, weights=kind)
    V = bone.vertices
    out = f.apply(V)
    assert rel_err(f.inverse(out), V, bone) <= 1e-12
    assert umbrella_energy(bone, out) < umbrella_energy(bone)
    # frozen weights: the operator is linear in V (it does not recompute weights from V)
    rng = np.random.default_rng(2)
    X, Y = rng.normal(size=V.shape), rng.normal(size=V.shape)
    np.testing.assert_allclose(f.apply(2 * X - 3 * Y), 2 * f.apply(X) - 3 * f.apply(Y), atol=1e-12)


def test_explicit_weights_with_curve_boundary(open_cc):
    W = fairing_weights(open_cc, "inverse-distance", boundary="free")
    a = fairing_weights(open_cc, W, boundary="curve")
    b = fairing_weights(open_cc, "inverse-distance", boundary="curve")
    assert abs(a - b).max() <= 1e-14
    bv = np.flatnonzero(open_cc.is_boundary_vertex)
    np.testing.assert_array_equal(np.diff(a[bv].indptr), 2)
    f = LocalFairing(open_cc, 0.5, 2, weights=W, boundary="curve")
    assert rel_err(f.inverse(f.apply()), open_cc.vertices, open_cc) <= 1e-12


def test_cotangent_needs_triangles(cc_bunny):
    with pytest.raises(ParameterError, match="triangle"):
        LocalFairing(cc_bunny, weights="cotangent")
    f = LocalFairing(cc_bunny, 0.5, 2, weights="inverse-distance")
    assert rel_err(f.inverse(f.apply()), cc_bunny.vertices, cc_bunny) <= 1e-12


def test_explicit_weights(bone):
    W = fairing_weights(bone, "inverse-distance")
    f = LocalFairing(bone, 0.5, 2, weights=W)
    g = LocalFairing(bone, 0.5, 2, weights="inverse-distance")
    np.testing.assert_allclose(f.apply(), g.apply(), atol=1e-15)
    Wl = sp.lil_array(W)
    bad = Wl.copy()
    bad[0, 0] = 0.1
    with pytest.raises(ParameterError, match="diagonal"):
        LocalFairing(bone, weights=sp.csr_array(bad))
    bad = sp.csr_array(W * 1.0)
    bad.data[0] = -bad.data[0]
    with pytest.raises(ParameterError, match="negative"):
        LocalFairing(bone, weights=bad)
    with pytest.raises(ParameterError, match=r"row 0 sums to 2\.0; every row must sum to 1") as info:
        LocalFairing(bone, weights=sp.csr_array(2 * W))
    assert "np." not in str(info.value)  # a plain number, not numpy's repr np.float64(2.0)
    far = int(np.argmax(ring_distance(bone, 0)))
    bad = sp.lil_array(W)
    bad[0, far] = 0.5
    with pytest.raises(ParameterError, match="not on a mesh edge"):
        LocalFairing(bone, weights=sp.csr_array(bad))
    with pytest.raises(ParameterError, match="shape"):
        LocalFairing(bone, weights=sp.eye_array(3, format="csr"))
    with pytest.raises(ParameterError, match="weights"):
        LocalFairing(bone, weights="laplace")


# ---------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("omega", [1.0, 1.5, -0.1, float("nan"), float("inf"), "half", None])
def test_bad_omega(cc_bunny, omega):
    with pytest.raises(ParameterError, match="omega"):
        LocalFairing(cc_bunny, omega)


def test_omega_zero_is_identity(cc_bunny):
    f = LocalFairing(cc_bunny, 0.0, 3)
    np.testing.assert_array_equal(f.apply(), cc_bunny.vertices)


@pytest.mark.parametrize("it", [-1, 1.5, "2", True])
def test_bad_iterations(cc_bunny, it):
    with pytest.raises(ParameterError, match="iterations"):
        LocalFairing(cc_bunny, 0.5, it)


def test_bad_positions_and_options(cc_bunny):
    f = LocalFairing(cc_bunny, 0.5)
    n = cc_bunny.n_vertices
    with pytest.raises(MeshError, match=rf"{n} rows"):
        f.apply(np.zeros((n - 1, 3)))
    with pytest.raises(MeshError, match="shape"):
        f.inverse(np.zeros((n, 3, 1)))
    V = np.array(cc_bunny.vertices)
    V[17, 1] = np.nan
    with pytest.raises(MeshError, match="vertex 17"):
        f.apply(V)
    V[17, 1] = np.inf
    with pytest.raises(MeshError, match="vertex 17"):
        f.inverse(V)
    with pytest.raises(ParameterError, match="boundary"):
        LocalFairing(cc_bunny, boundary="clamped")
    with pytest.raises(ParameterError, match=r"edge \("):
        LocalFairing(cc_bunny, coloring=np.zeros(n, int))
    with pytest.raises(ParameterError, match="shape"):
        LocalFairing(cc_bunny, coloring=np.zeros(3, int))
    with pytest.raises(MeshError, match="Mesh"):
        LocalFairing(cc_bunny.vertices)
    with pytest.raises(ParameterError, match="class index"):
        f.step(cc_bunny.vertices, 5)


# ---------------------------------------------------------------------------- adaptive (Fig. 12)
@pytest.mark.parametrize("iterations", [1, 3])
def test_adaptive_fairing(bunny_tri, iterations):
    m = bunny_tri
    A = AdaptiveFairing(m, 0.5, threshold=0.15, iterations=iterations)
    assert len(A.selected) == iterations
    V = m.vertices
    np.testing.assert_array_equal(A.apply(), A.faired)
    assert rel_err(A.inverse(A.faired), V, m) <= 1e-12
    # only selected vertices moved; each stack entry is an independent set
    sel = np.unique(np.concatenate(A.selected))
    moved = np.flatnonzero(np.any(A.faired != V, axis=1))
    assert np.all(np.isin(moved, sel))
    adj = m.adjacency
    for s in A.stack:
        assert adj[s][:, s].nnz == 0
    # the selection is the coarse part, and fairing reduces the energy there
    assert np.all(A.coarseness_before[A.selected[0]] > 0.15)
    assert umbrella_energy(m, A.faired) < umbrella_energy(m)
    assert A.coarseness_after[A.selected[0]].mean() < A.coarseness_before[A.selected[0]].mean()
    # the stack is frozen: a fixed linear operator with an exact inverse
    S, Si = A.matrix(), A.inverse_matrix()
    assert rel_err(S @ V, A.faired, m) <= 1e-14
    assert abs(Si @ S - sp.eye_array(m.n_vertices)).max() <= 1e-12
    # ordered by coarseness: the first set is the coarsest on average
    means = [A.coarseness_before[s].mean() for s in A.stack[: len(A.stack) // iterations]]
    assert means[0] == max(means)


def test_adaptive_mask_and_function(cc_bunny):
    m = cc_bunny
    mask = m.vertices[:, 1] > np.median(m.vertices[:, 1])
    A = AdaptiveFairing(m, 0.4, mask=mask, iterations=2)
    faired = adaptive_fairing(m, 0.4, mask=mask, iterations=2)  # the one-off returns a Mesh
    assert isinstance(faired, mr.Mesh) and np.array_equal(faired.faces, m.faces)
    np.testing.assert_array_equal(faired.vertices, A.faired)
    moved = np.any(A.faired != m.vertices, axis=1)
    assert np.all(mask[moved]) and moved.sum() > 0.9 * mask.sum()
    assert rel_err(A.inverse(A.faired), m.vertices, m) <= 1e-12
    with pytest.raises(ParameterError, match="mask"):
        AdaptiveFairing(m, mask=np.ones(3, bool))
    with pytest.raises(ParameterError, match="omega"):
        AdaptiveFairing(m, 1.0)
    with pytest.raises(ParameterError, match="threshold"):
        AdaptiveFairing(m, threshold=float("nan"))


def test_coarseness_zero_on_flat_regular_grid():
    i, j = np.meshgrid(np.arange(6), np.arange(6), indexing="ij")
    P = np.stack([i, j, 0 * i], -1).reshape(-1, 3).astype(float)
    idx = lambda a, b: a * 6 + b  # noqa: E731
    F = np.stack([idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)], -1)[:-1, :-1].reshape(-1, 4)
    m = mr.Mesh(P, F)
    c = coarseness(m)
    assert np.allclose(c[~m.is_boundary_vertex], 0)
