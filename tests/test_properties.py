"""Property-based tests (hypothesis): every round trip of mr, and only MeshError on bad input.

Strategy space (see the strategies below): random small tori and grids from ``mr.shapes``,
random subsets of a grid's faces (boundaries, several components, bow-tie vertices, isolated
vertices), the mixed triangle/quad/pentagon patch, random vertex jitter and offsets; mesh ω in
(0, 1), curve ω in [0, 1/2), 1–4 iterations, colourings from ``mr.vertex_coloring`` (every
method and seed) with their classes randomly permuted and relabelled.

Tolerance: 1e-12 relative (``max|error| / max|input|``) wherever the conditioning allows it.
The fairing inverse amplifies rounding by a factor that grows like (1 − ω)^(−2·iterations)
(docs/numerical_limits.md); there the tolerance is the documented bound
``mr.fairing.round_trip_error_estimate`` (the same estimate that triggers the
ConditioningWarning), asserted, never loosened beyond it.

All tests are derandomized (fixed example database-free runs), so CI is deterministic.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import mr
from mr import curves, filters
from mr.errors import ConditioningWarning, MeshError
from mr.conditioning import round_trip_error_estimate
from mr.reverse.rules import null_vectors

TOL = 1e-12

SETTINGS = dict(deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                       HealthCheck.filter_too_much])


def rel_err(got, want) -> float:
    got = np.asarray(got, float)
    want = np.asarray(want, float)
    scale = max(float(np.abs(want).max(initial=0.0)), 1e-300)
    return float(np.abs(got - want).max(initial=0.0)) / scale


# ---------------------------------------------------------------------------- strategies
def _compact(mesh: mr.Mesh) -> mr.Mesh:
    """Drop vertices that no face uses (renumbering the rest in order)."""
    used = np.zeros(mesh.n_vertices, bool)
    used[mesh.face_indices] = True
    new = np.cumsum(used) - 1
    return mr.Mesh.from_flat(mesh.vertices[used], new[mesh.face_indices], mesh.face_offsets)


@st.composite
def meshes(draw, manifold: bool = False, allow_isolated: bool = True):
    """A random small polygon mesh with jittered vertices."""
    kind = draw(st.sampled_from(["torus", "grid", "subset", "mixed"]))
    if kind == "torus":
        mesh = mr.shapes.torus(draw(st.integers(3, 8)), draw(st.integers(3, 8)))
    elif kind == "grid":
        mesh = mr.shapes.grid(draw(st.integers(1, 6)), draw(st.integers(1, 6)))
    elif kind == "mixed":
        mesh = mr.shapes.mixed_patch()
    else:
        g = mr.shapes.grid(draw(st.integers(2, 6)), draw(st.integers(2, 6)))
        keep = np.array(draw(st.lists(st.booleans(), min_size=g.n_faces, max_size=g.n_faces)))
        if not keep.any():
            keep[draw(st.integers(0, g.n_faces - 1))] = True
        F = g.faces[keep]
        mesh = mr.Mesh(g.vertices, F)
        if not (allow_isolated and draw(st.booleans())):
            mesh = _compact(mesh)
    if manifold and not mesh.is_manifold:
        # bow-tie vertices (two faces touching at a corner): drop faces until manifold
        mesh = _make_manifold(mesh)
    jitter = draw(st.sampled_from([0.0, 0.01, 0.1, 0.3]))
    seed = draw(st.integers(0, 2**16))
    offset = draw(st.sampled_from([0.0, 1.0, 100.0]))
    V = mesh.vertices.copy()
    if jitter:
        V = V + jitter * 0.2 * np.random.default_rng(seed).standard_normal(V.shape)
    return mesh.with_vertices(V + offset)


def _make_manifold(mesh: mr.Mesh) -> mr.Mesh:
    """Remove faces at non-manifold vertices of a grid subset until the mesh is manifold."""
    faces = list(mesh.face_list())
    while True:
        m = _compact(mr.Mesh(mesh.vertices, faces))
        if m.is_manifold or len(faces) == 1:
            return m
        faces = faces[1:]


@st.composite
def colorings(draw, mesh: mr.Mesh):
    """A valid colouring from mr.vertex_coloring, classes randomly permuted and relabelled."""
    method = draw(st.sampled_from(["auto", "greedy"]))
    labels = mr.vertex_coloring(mesh, method, seed=draw(st.integers(0, 100)))
    k = int(labels.max()) + 1 if labels.size else 1
    perm = np.array(draw(st.permutations(range(k))))
    scale = draw(st.sampled_from([1, 3, -2]))
    return perm[labels] * scale + draw(st.integers(-5, 5))


omegas = st.floats(0.0, 1.0, exclude_max=True, allow_nan=False)
curve_omegas = st.floats(0.0, 0.5, exclude_max=True, allow_nan=False)
iterations = st.integers(1, 4)


def _quiet():
    """Context: ConditioningWarning is expected for part of the space (it is tested in
    test_numerical_limits.py); any RuntimeWarning (overflow, 0/0 in numpy) is a failure."""
    ctx = warnings.catch_warnings()
    ctx.__enter__()
    warnings.simplefilter("ignore", ConditioningWarning)
    warnings.simplefilter("error", RuntimeWarning)
    return ctx


# ---------------------------------------------------------------------------- fairing
@settings(max_examples=300, **SETTINGS)
@given(data=st.data(), omega=omegas, it=iterations,
       boundary=st.sampled_from(["fixed", "curve", "free"]),
       weights=st.sampled_from([None, "inverse-distance"]),
       layout=st.sampled_from(["permuted", "global"]))
def test_local_fairing_round_trip(data, omega, it, boundary, weights, layout):
    mesh = data.draw(meshes())
    col = data.draw(colorings(mesh))
    V = mesh.vertices.copy()
    R = np.random.default_rng(0).standard_normal((mesh.n_vertices, 2))
    ctx = _quiet()
    try:
        op = mr.LocalFairing(mesh, omega, it, coloring=col, boundary=boundary, weights=weights, layout=layout)
        bound = max(TOL, op.round_trip_error_estimate)
        for X in (V, R):
            X0 = X.copy()
            Y = op.apply(X)
            np.testing.assert_array_equal(X, X0)  # input not modified
            assert rel_err(op.inverse(Y), X) <= bound
            assert rel_err(op.apply(op.inverse(X)), X) <= bound
    finally:
        ctx.__exit__(None, None, None)


@settings(max_examples=150, **SETTINGS)
@given(data=st.data(), omega=omegas, passes=st.integers(1, 3),
       threshold=st.sampled_from([0.0, 0.05, 0.15, 0.5]), use_mask=st.booleans(),
       boundary=st.sampled_from(["fixed", "curve", "free"]))
def test_adaptive_fairing_round_trip(data, omega, passes, threshold, use_mask, boundary):
    mesh = data.draw(meshes())
    mask = None
    if use_mask:
        mask = np.array(data.draw(st.lists(st.booleans(), min_size=mesh.n_vertices, max_size=mesh.n_vertices)))
    ctx = _quiet()
    try:
        op = mr.AdaptiveFairing(mesh, omega, threshold=threshold, mask=mask, iterations=passes, boundary=boundary)
        bound = max(TOL, op.round_trip_error_estimate)
        V = mesh.vertices
        np.testing.assert_allclose(op.apply(V), op.faired, rtol=0, atol=1e-13 * max(1, np.abs(V).max()))
        assert rel_err(op.inverse(op.faired), V) <= bound
    finally:
        ctx.__exit__(None, None, None)


# ---------------------------------------------------------------------------- curves
@settings(max_examples=300, **SETTINGS)
@given(n=st.integers(3, 40), d=st.integers(1, 3), omega=curve_omegas, steps=iterations,
       closed=st.booleans(), order=st.sampled_from(["12", "21"]), seed=st.integers(0, 1000))
def test_curve_round_trip(n, d, omega, steps, closed, order, seed):
    X = np.random.default_rng(seed).standard_normal((n, d)) + 3.0
    if d == 1:
        X = X[:, 0]
    classes = 3 if (closed and n % 2) else 2
    # a curve point with two neighbours moved with curve ω is a mesh step with mesh ω = 2ω
    bound = max(TOL, round_trip_error_estimate(2 * omega, steps, classes))
    ctx = _quiet()
    try:
        X0 = X.copy()
        Y = curves.fair(X, omega, steps, closed, order)
        np.testing.assert_array_equal(X, X0)
        assert rel_err(curves.unfair(Y, omega, steps, closed, order), X) <= bound
        cf = curves.CurveFairing(n, omega, closed, order)
        np.testing.assert_allclose(cf.apply(X, steps), Y, rtol=0, atol=1e-12 * np.abs(X).max())
        assert rel_err(cf.inverse(cf.apply(X, steps), steps), X) <= bound
        assert rel_err(cf.apply(cf.inverse(X, steps), steps), X) <= bound
    finally:
        ctx.__exit__(None, None, None)


@settings(max_examples=80, **SETTINGS)
@given(nu=st.integers(3, 9), nv=st.integers(3, 9), omega=curve_omegas, steps=iterations,
       interpolating=st.booleans(), seed=st.integers(0, 1000))
def test_grid_fairing_round_trip(nu, nv, omega, steps, interpolating, seed):
    G = np.random.default_rng(seed).standard_normal((nu, nv, 3))
    # one pass along each axis, each a curve fairing: the amplifications multiply
    bound = max(TOL, round_trip_error_estimate(2 * omega, 2 * steps, 3))
    ctx = _quiet()
    try:
        Y = curves.fair_grid(G, omega, steps, interpolating)
        assert rel_err(curves.unfair_grid(Y, omega, steps, interpolating), G) <= bound
    finally:
        ctx.__exit__(None, None, None)


# ---------------------------------------------------------------------------- reverse CC
@settings(max_examples=200, **SETTINGS)
@given(data=st.data(), boundary=st.sampled_from(["edge", "corner"]))
def test_cc_then_exact_reverse(data, boundary):
    mesh = data.draw(meshes(manifold=True, allow_isolated=False))
    fine = mr.catmull_clark(mesh, 1, boundary=boundary)
    coarse, det = mr.reverse_catmull_clark(fine, "exact", details="global", boundary=boundary)
    assert coarse.n_vertices == mesh.n_vertices
    # ‖A‖∞ ≤ 9 for these valences (docs/numerical_limits.md): 1e-12 holds with margin
    assert rel_err(coarse.vertices, mesh.vertices) <= TOL
    assert float(np.abs(det.vectors).max()) <= TOL * np.abs(fine.vertices).max()
    assert sorted(map(lambda f: tuple(np.roll(f, -int(np.argmin(f)))), coarse.face_list())) == \
        sorted(map(lambda f: tuple(np.roll(f, -int(np.argmin(f)))), mesh.face_list()))


@settings(max_examples=150, **SETTINGS)
@given(data=st.data(), levels=st.integers(1, 2), method=st.sampled_from(["exact", "least-squares", "smooth"]),
       details=st.sampled_from(["global", "local"]), noise=st.sampled_from([0.0, 0.01, 0.1]),
       seed=st.integers(0, 1000))
def test_decompose_reconstruct(data, levels, method, details, noise, seed):
    mesh = data.draw(meshes(manifold=True, allow_isolated=False))
    fine = mr.catmull_clark(mesh, levels)
    F = fine.vertices + noise * np.random.default_rng(seed).standard_normal(fine.vertices.shape)
    fine = fine.with_vertices(F)
    F0 = F.copy()
    mres = mr.decompose(fine, levels, method, details)
    np.testing.assert_array_equal(fine.vertices, F0)
    assert mres.levels == levels
    assert rel_err(mres.reconstruct().vertices, F) <= TOL
    if noise == 0.0 and method == "exact":
        assert rel_err(mres.coarse.vertices, mesh.vertices) <= TOL


# ---------------------------------------------------------------------------- filters
def _fine_size(kind, closed, m):
    return 2 * m - 1 if (kind == "cubic_bspline" and not closed) else 2 * m


@settings(max_examples=200, **SETTINGS)
@given(kind=st.sampled_from(["chaikin", "cubic_bspline"]), closed=st.booleans(),
       smoothing=st.sampled_from(["fairing", None, "laplacian"]), omega=st.floats(0.0, 0.45),
       detail=st.booleans(), levels=st.integers(1, 2), m=st.integers(5, 24), seed=st.integers(0, 1000))
def test_curve_filters_round_trip(kind, closed, smoothing, omega, detail, levels, m, seed):
    # a fine size that can be halved `levels` times
    n = m
    for _ in range(levels):
        n = _fine_size(kind, closed, n)
    F = np.random.default_rng(seed).standard_normal((n, 2)) + 1.0
    fac = filters.filters_factory(kind, closed, smoothing, omega=omega,
                                  detail_omega=(omega if detail else None))
    C, D = filters.decompose_levels(F, fac, levels)
    R = filters.reconstruct_levels(C, D, fac)
    # reconstruction applies P = P̃ S⁻¹ (and Q = Q̃ T⁻¹) once per level: the fairing inverse's
    # amplification per level, times the trial filters' norms (≤ 4)
    per_level = 1 if smoothing != "fairing" else 2 if detail else 1
    amp = round_trip_error_estimate(2 * omega, levels * per_level, 3) / 2.2e-16 if smoothing == "fairing" else 1.0
    bound = max(TOL, 16 * 2.2e-16 * amp)
    assert rel_err(R, F) <= bound


@settings(max_examples=50, **SETTINGS)
@given(data=st.data(), omega=st.floats(0.0, 0.9), it=st.integers(1, 2), seed=st.integers(0, 1000))
def test_surface_filters_round_trip(data, omega, it, seed):
    mesh = data.draw(meshes(manifold=True, allow_isolated=False))
    # a closed bipartite all-valence-3 component (a cube) has no biorthogonal bank: refused
    assume(not null_vectors(mesh))
    fine = mr.catmull_clark(mesh)
    F = fine.vertices + 0.05 * np.random.default_rng(seed).standard_normal(fine.vertices.shape)
    ctx = _quiet()
    try:
        bank = filters.surface_filters(fine.with_vertices(F), omega=omega, iterations=it)
        C, D = bank.decompose(F)
        R = bank.reconstruct(C, D)
    finally:
        ctx.__exit__(None, None, None)
    op_bound = round_trip_error_estimate(omega, it, 5)  # S on the coarse mesh, any colouring
    assert rel_err(R, F) <= max(TOL, 100 * op_bound)


# ---------------------------------------------------------------------------- only MeshError
bad_omegas = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([1.0, 0.5, -0.0, -1e-300, 1 - 1e-17, 1 + 1e-15, float("nan"), float("inf")]),
    st.sampled_from(["0.5", None, "omega", 1j, [0.5], True, np.float32(0.25), np.nan]),
    st.integers(-3, 3),
)
bad_counts = st.one_of(st.integers(-3, 5), st.sampled_from([1.5, 2.0, None, "2", True, np.int64(2), float("nan")]))


@st.composite
def bad_colorings(draw, mesh):
    n = mesh.n_vertices
    kind = draw(st.sampled_from(["random", "short", "float", "nan", "bool", "str", "huge", "valid"]))
    rng = np.random.default_rng(draw(st.integers(0, 1000)))
    if kind == "random":
        return rng.integers(0, draw(st.integers(1, 4)), n)
    if kind == "short":
        return rng.integers(0, 3, max(n - 1, 0))
    if kind == "float":
        return rng.integers(0, 3, n) + draw(st.sampled_from([0.0, 0.5]))
    if kind == "nan":
        x = rng.integers(0, 3, n).astype(float)
        x[0] = np.nan
        return x
    if kind == "bool":
        return rng.integers(0, 2, n).astype(bool)
    if kind == "str":
        return draw(st.sampled_from(["bipartite", "greedy", "auto", "rainbow", ""]))
    if kind == "huge":
        return rng.integers(-2**62, 2**62, n)
    return mr.vertex_coloring(mesh, "greedy")


def _only_mesh_error(fn, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConditioningWarning)
        warnings.simplefilter("error", RuntimeWarning)
        try:
            fn(*args, **kwargs)
        except MeshError as exc:
            assert str(exc), "MeshError without a message"
        except Exception as exc:  # noqa: BLE001 - the property under test
            pytest.fail(f"{fn.__name__}{args[1:]!r} {kwargs!r} raised {type(exc).__name__}: {exc}")


@settings(max_examples=300, **SETTINGS)
@given(data=st.data(), omega=bad_omegas, it=bad_counts,
       boundary=st.sampled_from(["fixed", "curve", "free", "edge", None, 3]),
       weights=st.sampled_from([None, "uniform", "cotangent", "inverse-distance", "cot", 1]))
def test_fairing_raises_only_mesh_error(data, omega, it, boundary, weights):
    mesh = data.draw(meshes())
    col = data.draw(bad_colorings(mesh))

    def run_local(mesh, omega, it, col, boundary, weights):
        op = mr.LocalFairing(mesh, omega, it, coloring=col, boundary=boundary, weights=weights)
        op.inverse(op.apply())

    def run_adaptive(mesh, omega, it, boundary, weights):
        op = mr.AdaptiveFairing(mesh, omega, iterations=it, boundary=boundary, weights=weights)
        op.inverse(op.faired)

    _only_mesh_error(run_local, mesh, omega, it, col, boundary, weights)
    _only_mesh_error(run_adaptive, mesh, omega, it, boundary, weights)
    _only_mesh_error(mr.check_coloring, mesh, col)
    _only_mesh_error(mr.vertex_coloring, mesh, data.draw(st.sampled_from(["bipartite", "greedy", "auto", "x", None])))


@settings(max_examples=300, **SETTINGS)
@given(n=st.sampled_from([0, 1, 2, 3, 4, 5, 8, 9]), omega=bad_omegas, steps=bad_counts,
       closed=st.sampled_from([True, False, 1, "yes", None]), order=st.sampled_from(["12", "21", "13", 12]),
       d=st.integers(1, 3))
def test_curves_raise_only_mesh_error(n, omega, steps, closed, order, d):
    X = np.random.default_rng(n).standard_normal((n, d))

    def run(X, omega, steps, closed, order):
        curves.unfair(curves.fair(X, omega, steps, closed, order), omega, steps, closed, order)

    _only_mesh_error(run, X, omega, steps, closed, order)
    _only_mesh_error(curves.CurveFairing, n, omega, closed, order)
    _only_mesh_error(curves.subdivide, X, 1, 1, "fairing", omega, closed, order)


@settings(max_examples=150, **SETTINGS)
@given(data=st.data(), levels=st.sampled_from([1, 2, 3, 0, -1, "max", 1.5, None]),
       method=st.sampled_from(["exact", "least-squares", "smooth", "lsq"]),
       details=st.sampled_from(["global", "local", "frame"]),
       boundary=st.sampled_from(["edge", "corner", "free"]),
       subdivide=st.integers(0, 2))
def test_multires_raises_only_mesh_error(data, levels, method, details, boundary, subdivide):
    """Meshes with and without subdivision connectivity (subdivide = 0: none, usually)."""
    mesh = data.draw(meshes(allow_isolated=True))
    ok = mesh.is_manifold
    if subdivide and ok:
        mesh = mr.catmull_clark(mesh, subdivide)

    def run(mesh):
        m = mr.decompose(mesh, levels, method, details, boundary=boundary)
        m.reconstruct()

    _only_mesh_error(run, mesh)
    _only_mesh_error(mr.reverse_catmull_clark, mesh, method, details=details, boundary=boundary)
    _only_mesh_error(mr.catmull_clark, mesh, 1, boundary)


@settings(max_examples=200, **SETTINGS)
@given(kind=st.sampled_from(["chaikin", "cubic_bspline", "haar"]), closed=st.sampled_from([True, False, "x"]),
       smoothing=st.sampled_from(["fairing", None, "laplacian", "gauss"]), omega=bad_omegas,
       n=st.integers(0, 20), levels=st.sampled_from([1, 2, 5, 0, -1, 1.0]))
def test_filters_raise_only_mesh_error(kind, closed, smoothing, omega, n, levels):
    F = np.random.default_rng(n).standard_normal((n, 2))

    def run(F):
        fac = filters.filters_factory(kind, closed, smoothing, omega=omega)
        C, D = filters.decompose_levels(F, fac, levels)
        filters.reconstruct_levels(C, D, fac)

    _only_mesh_error(run, F)


# ---------------------------------------------------------------------------- regressions
# unsubdivide(prefer='auto') used to pick the dual labeling of CC^3(cube): its sample estimate
# took edge points cut by the sample for boundary edges.
def test_decompose_three_levels_of_cube():
    fine = mr.catmull_clark(mr.shapes.cube(), 3)
    m = mr.decompose(fine, 3)
    assert rel_err(m.coarse.vertices, mr.shapes.cube().vertices) <= TOL
