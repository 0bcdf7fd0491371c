"""Banded multiresolution filters (mr.filters): Sadeghi–Samavati construction, paper Fig. 1, §5.2."""

import numpy as np
import pytest
import scipy.sparse as sp

import mr
from mr import curves
from mr import filters as mf
from mr.errors import MeshError, ParameterError

KINDS = ["chaikin", "cubic_bspline"]


# ------------------------------------------------------------------------ slow references


def _reference_periodic(kind, n):
    """Dense A, B, P, Q written entry by entry from docs/design.md §6 (readable, O(n²))."""
    N = 2 * n
    A, B = np.zeros((n, N)), np.zeros((n, N))
    P, Q = np.zeros((N, n)), np.zeros((N, n))
    for i in range(n):
        if kind == "chaikin":
            P[2 * i, i] += 0.75
            P[2 * i, (i + 1) % n] += 0.25
            P[2 * i + 1, i] += 0.25
            P[2 * i + 1, (i + 1) % n] += 0.75
            for k, (a, b, q) in enumerate(zip([-.25, .75, .75, -.25], [.25, -.75, .75, -.25],
                                              [-.25, -.75, .75, .25])):
                A[i, (2 * i - 2 + k) % N] += a
                B[i, (2 * i - 2 + k) % N] += b
                Q[(2 * i - 2 + k) % N, i] += q
        else:
            P[2 * i, (i - 1) % n] += 1 / 8
            P[2 * i, i] += 3 / 4
            P[2 * i, (i + 1) % n] += 1 / 8
            P[2 * i + 1, i] += 0.5
            P[2 * i + 1, (i + 1) % n] += 0.5
            for k, a in enumerate([-.5, 2, -.5]):
                A[i, (2 * i - 1 + k) % N] += a
            for k, b in enumerate([.25, -1, 1.5, -1, .25]):
                B[i, (2 * i - 1 + k) % N] += b
            for k, q in enumerate([.25, 1, .25]):
                Q[(2 * i + k) % N, i] += q
    return A, B, P, Q


def _dense_errors(bank):
    A, B, P, Q = (getattr(bank, k).toarray() for k in "ABPQ")
    M = np.vstack([A, B]) @ np.hstack([P, Q])
    return (np.abs(M - np.eye(M.shape[0])).max(),
            np.abs(P @ A + Q @ B - np.eye(P.shape[0])).max())


# ------------------------------------------------------------------------ trial filters


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("n", [3, 5, 8, 33])
def test_trial_periodic_equals_design_reference(kind, n):
    bank = mf.trial_filters(kind, n, closed=True)
    for name, ref in zip("ABPQ", _reference_periodic(kind, n)):
        np.testing.assert_array_equal(getattr(bank, name).toarray(), ref, err_msg=name)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("closed", [True, False])
@pytest.mark.parametrize("n", [3, 4, 7, 64, 1001])
def test_trial_identities_hold_exactly(kind, closed, n):
    bank = mf.trial_filters(kind, n, closed)
    err = bank.biorthogonality_error("sparse")
    # dyadic coefficients: every identity holds exactly in floating point
    assert err["dual"] == 0.0 and err["complete"] == 0.0
    if n <= 64:
        assert max(_dense_errors(bank)) == 0.0


def test_open_end_rules_as_documented():
    """The derived open end rules (docstrings of chaikin / cubic_bspline), read off the matrices."""
    ch = mf.chaikin(6, closed=False)
    np.testing.assert_array_equal(ch.B.toarray()[0, :4], [-1, 1.5, -0.5, 0])
    np.testing.assert_array_equal(ch.Q.toarray()[:4, 0], [0, 0.75, 0.25, 0])
    np.testing.assert_array_equal(ch.A.toarray()[0, :2], [1, 0])
    # mirror symmetry at the far end
    np.testing.assert_array_equal(ch.B.toarray()[-1, ::-1][:3], [-1, 1.5, -0.5])
    cu = mf.cubic_bspline(6, closed=False)
    assert cu.P.shape == (11, 6) and cu.B.shape == (5, 11)
    np.testing.assert_array_equal(cu.B.toarray()[0, :5], [-0.5, 1.25, -1, 0.25, 0])
    np.testing.assert_array_equal(cu.Q.toarray()[:4, 0], [0, 1, 0.25, 0])
    np.testing.assert_array_equal(cu.P.toarray()[0], np.eye(6)[0])
    np.testing.assert_array_equal(cu.P.toarray()[-1], np.eye(6)[-1])


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("closed", [True, False])
def test_trial_subdivision_is_affine(kind, closed):
    bank = mf.trial_filters(kind, 20, closed)
    np.testing.assert_allclose(bank.P.sum(axis=1), 1.0)
    np.testing.assert_allclose(bank.A.sum(axis=1), 1.0)
    np.testing.assert_allclose(bank.B.sum(axis=1), 0.0, atol=1e-15)  # details of constants: 0


# ------------------------------------------------------------------------ smoothing (Fig. 1)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("closed", [True, False])
@pytest.mark.parametrize("omega", [0.0, 0.1, 0.25, 0.45])
@pytest.mark.parametrize("order", ["12", "21"])
@pytest.mark.parametrize("detail_omega", [None, 0.3])
def test_smooth_filters_biorthogonal(kind, closed, omega, order, detail_omega):
    bank = mf.smooth_filters(mf.trial_filters(kind, 64, closed), omega=omega, order=order,
                             detail_omega=detail_omega)
    err = bank.biorthogonality_error("sparse")
    assert err["dual"] < 1e-12 and err["complete"] < 1e-12
    if omega == 0.25 and detail_omega is None:
        assert max(_dense_errors(bank)) < 1e-12


@pytest.mark.parametrize("kind", KINDS)
def test_smooth_filters_odd_n_and_explicit_operators(kind):
    trial = mf.trial_filters(kind, 51)  # odd closed n: S3 colour class
    fair = curves.CurveFairing(51, 0.2, True, "21")
    S_pair = (curves.fairing_matrix(51, 0.2, True, "21"), curves.fairing_inverse(51, 0.2, True, "21"))
    T_pair = (curves.fairing_matrix(51, 0.35), curves.fairing_inverse(51, 0.35))
    a = mf.smooth_filters(trial, S=fair, T=T_pair)
    b = mf.smooth_filters(trial, S=S_pair, detail_omega=0.35)
    for k in "ABPQ":
        assert abs(getattr(a, k) - getattr(b, k)).max() == 0.0
    assert max(a.biorthogonality_error().values()) < 1e-12
    with pytest.raises(ParameterError, match="not inverse"):
        mf.smooth_filters(trial, S=(S_pair[0], S_pair[0]))
    with pytest.raises(ParameterError, match="shape"):
        mf.smooth_filters(trial, S=(sp.eye_array(50), sp.eye_array(50)))
    with pytest.raises(ParameterError):
        mf.smooth_filters(trial, omega=0.5)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("closed", [True, False])
def test_biorthogonality_at_1e5_by_probing(kind, closed):
    n = 100_000
    bank = mf.smooth_filters(mf.trial_filters(kind, n, closed), omega=0.3, detail_omega=0.2)
    probe = bank.biorthogonality_error("probe", probes=3)
    assert probe["dual"] < 1e-12 and probe["complete"] < 1e-12
    exact = bank.biorthogonality_error("sparse")  # banded: the sparse products are cheap too
    assert exact["dual"] < 1e-12 and exact["complete"] < 1e-12


SIZES = [64, 256, 1024, 4096, 16384, 65536]


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("closed", [True, False])
def test_bandwidth_independent_of_n(kind, closed):
    widths = []
    for n in SIZES:
        trial = mf.trial_filters(kind, n, closed)
        widths.append((trial.bandwidth(),
                       mf.smooth_filters(trial, omega=0.25).bandwidth(),
                       mf.smooth_filters(trial, omega=0.25, detail_omega=0.3).bandwidth()))
    assert all(w == widths[0] for w in widths), widths
    t, s, st = widths[0]
    assert max(t.values()) <= 3 and max(s.values()) <= 6 and max(st.values()) <= 7
    # support grows by exactly S's bandwidth (2 coarse = 4 fine rows/columns) on the S side
    assert s["B"] == t["B"] and s["Q"] == t["Q"]


@pytest.mark.parametrize("m", [6, 7, 8, 9, 64, 65, 1024, 1025])
def test_smooth_bandwidth_for_even_and_odd_n(m):
    """Closed banks: the band depends on the parity of m, not on its size. Odd m needs S's third
    colour class (vertex m-1 alone, mr.curves), whose row reaches one coarse point further."""
    S, Si = curves.fairing_matrix(m), curves.fairing_inverse(m)
    assert curves.cyclic_bandwidth(S) == curves.cyclic_bandwidth(Si) == (2 if m % 2 == 0 else 3)
    chaikin = mf.smooth_filters(mf.chaikin(m), omega=0.25).bandwidth()
    cubic = mf.smooth_filters(mf.cubic_bspline(m), omega=0.25).bandwidth()
    if m % 2 == 0:
        assert chaikin == {"A": 6, "B": 2, "P": 6, "Q": 2}
        assert cubic == {"A": 5, "B": 3, "P": 6, "Q": 2}
    else:
        assert chaikin == {"A": 7, "B": 2, "P": 7, "Q": 2}
        assert cubic == ({"A": 7, "B": 3, "P": 7, "Q": 2} if m == 7 else {"A": 7, "B": 3, "P": 8, "Q": 2})


@pytest.mark.parametrize("kind", KINDS)
def test_anchored_laplacian_names_the_singular_parity(kind):
    """Closed anchored S_l is singular for every even n, open for every odd n; the message says
    which case it is and which parity works, and that advice is right."""
    for n in (5, 6, 7, 8, 9):
        for closed in (True, False):
            trial = mf.trial_filters(kind, n, closed)
            singular = (n % 2 == 0) if closed else (n % 2 == 1)
            if not singular:
                bank = mf.laplacian_filters(trial, variant="anchored")
                assert max(bank.biorthogonality_error().values()) < 1e-10
                continue
            kind_word, bad, good = ("closed", "even", "odd") if closed else ("open", "odd", "even")
            with pytest.raises(ParameterError, match=rf"{kind_word} bank is singular for n = {n} coarse points.*"
                                                     rf"{kind_word} curve is singular for every {bad} n; "
                                                     rf"use a bank with an {good} number of coarse points"):
                mf.laplacian_filters(trial, variant="anchored")


def test_laplacian_version_has_dense_P():
    n = 256
    trial = mf.chaikin(n)
    lap = mf.laplacian_filters(trial, lam=0.25)
    ours = mf.smooth_filters(trial, omega=0.25)
    assert lap.density()["P"] > 0.99  # measured 0.99976
    assert ours.density()["P"] < 0.03
    assert lap.bandwidth()["P"] == n  # the largest cyclic distance there is
    assert ours.bandwidth()["P"] == 6
    err = lap.biorthogonality_error("sparse")
    assert err["dual"] < 1e-12 and err["complete"] < 1e-12
    # the damped inverse decays geometrically: numerically banded at a tolerance, and the
    # band at a tolerance grows as the tolerance shrinks (never a fixed band)
    assert 6 < lap.bandwidth(tol=1e-8)["P"] < lap.bandwidth(tol=1e-14)["P"] < n
    # anchored S_l (odd n: even n is singular) has an inverse that does not decay at all
    anch = mf.laplacian_filters(mf.chaikin(255), variant="anchored")
    assert anch.bandwidth(tol=0.1)["P"] >= 250
    assert max(anch.biorthogonality_error().values()) < 1e-12
    with pytest.raises(ParameterError, match="even"):
        mf.laplacian_filters(mf.chaikin(254), variant="anchored")
    # the dense version grows with n, ours does not
    assert mf.laplacian_filters(mf.chaikin(64)).bandwidth()["P"] == 64


# ------------------------------------------------------------------------ several levels


@pytest.mark.parametrize("kind,closed,N", [("chaikin", True, 1024), ("cubic_bspline", True, 1024),
                                           ("chaikin", False, 1024),
                                           ("cubic_bspline", False, 1025)])
@pytest.mark.parametrize("smoothing", [None, "fairing", "laplacian"])
def test_multilevel_round_trip(kind, closed, N, smoothing):
    if smoothing == "laplacian":  # dense S⁻¹: keep the O(n³) inverse small
        N = N // 4 + (N % 2)
    rng = np.random.default_rng(3)
    F = rng.standard_normal((N, 3))
    fac = mf.filters_factory(kind, closed, smoothing=smoothing, omega=0.3, detail_omega=0.2)
    C, details = mf.decompose_levels(F, fac, 4)
    assert len(details) == 4 and details[0].shape[0] < details[-1].shape[0]  # coarsest first
    R = mf.reconstruct_levels(C, details, fac)
    assert np.abs(R - F).max() <= 1e-12 * np.abs(F).max()
    F1 = F[:, 0]  # 1-D input comes back 1-D
    C1, d1 = mf.decompose_levels(F1, fac, 2)
    assert C1.ndim == 1 and np.abs(mf.reconstruct_levels(C1, d1, fac) - F1).max() < 1e-12


def test_factory_checks_sizes():
    with pytest.raises(MeshError, match="odd"):
        mf.filters_factory("cubic_bspline", closed=False)(1024)
    with pytest.raises(MeshError, match="even"):
        mf.filters_factory("chaikin")(1025)
    with pytest.raises(ParameterError):
        mf.filters_factory("quintic")
    bank = mf.chaikin(8)
    with pytest.raises(MeshError, match="rows"):
        bank.decompose(np.zeros((15, 3)))
    with pytest.raises(MeshError, match="non-finite"):
        bank.decompose(np.full((16, 3), np.nan))
    with pytest.raises(ParameterError):
        mf.chaikin(1)


@pytest.mark.parametrize("kind,closed,smoothing,detail_omega,smallest", [
    ("chaikin", True, "fairing", None, 6), ("chaikin", True, None, None, 4),
    ("chaikin", False, "fairing", None, 6), ("chaikin", False, "laplacian", None, 6),
    ("cubic_bspline", True, "fairing", 0.2, 6), ("cubic_bspline", False, None, None, 5),
    ("cubic_bspline", False, "fairing", 0.2, 7)])
def test_factory_too_small_is_named_in_fine_points(kind, closed, smoothing, detail_omega, smallest):
    """A too small level names the caller's n_fine and the smallest one that works, never the
    inner operators' own sizes (coarse points, details)."""
    fac = mf.filters_factory(kind, closed, smoothing=smoothing, detail_omega=detail_omega)
    fac(smallest)  # the smallest bank is built
    step = 2  # the parity the scheme accepts
    for n_fine in range(smallest - step, 0, -step):
        with pytest.raises(MeshError, match=rf"at least {smallest} fine points .*got {n_fine} fine points"):
            fac(n_fine)


def test_decompose_levels_too_deep_names_the_level_in_fine_points():
    F = np.random.default_rng(0).standard_normal((8, 2))
    with pytest.raises(MeshError, match=r"level 2 of 2 \(4 fine points\): .*needs at least 6 fine points "
                                        r"\(3 coarse points.*\), got 4 fine points"):
        mf.decompose_levels(F, mf.filters_factory("chaikin"), 2)


def test_trial_banks_name_n_as_coarse_points():
    with pytest.raises(ParameterError, match=r"n \(coarse points of an open Chaikin bank\) must be an integer >= 3, got 2"):
        mf.chaikin(2, closed=False)
    with pytest.raises(ParameterError, match=r"coarse points of a cubic B-spline bank"):
        mf.cubic_bspline(2)


def test_reconstruct_levels_names_the_level_and_the_order():
    F = np.random.default_rng(0).standard_normal((32, 2))
    fac = mf.filters_factory("chaikin")
    C, details = mf.decompose_levels(F, fac, 2)
    with pytest.raises(MeshError, match=r"level 1 of 2 \(details\[0\]\): 8 coarse points and 16 details .*"
                                        r"coarsest first"):
        mf.reconstruct_levels(C, details[::-1], fac)
    with pytest.raises(MeshError, match=r"level 2 of 2 \(details\[1\]\).*even number of fine points"):
        mf.reconstruct_levels(C, [details[0], details[1][:-1]], fac)
    with pytest.raises(MeshError, match=r"details\[1\]: point 3 has a non-finite"):
        bad = details[1].copy()
        bad[3, 0] = np.nan
        mf.reconstruct_levels(C, [details[0], bad], fac)
    with pytest.raises(ParameterError, match="callable"):
        mf.reconstruct_levels(C, details, "chaikin")


# ------------------------------------------------------------------------ real curves


@pytest.fixture(scope="module")
def bunny_section():
    """A real closed curve: the z-section through the middle of pymeshlab's bunny scan."""
    return mf.scan_section(mr.datasets.load_scan("bunny"), n_points=512, normal="z")


def test_scan_section_is_an_ordered_closed_loop(bunny_section):
    X = bunny_section
    steps = np.linalg.norm(np.roll(X, -1, axis=0) - X, axis=1)
    # uniform arc-length resampling of an ordered loop: every step (the closing one too) is
    # at most the sampling step; a mis-ordered walk would jump across the section
    assert steps.max() <= 1.01 * steps.mean()
    assert steps.max() < 0.02 * np.ptp(X, axis=0).max()
    assert np.ptp(X[:, 2]) < 1e-12  # planar


@pytest.mark.parametrize("kind", KINDS)
def test_real_curve_smooth_coarse_and_exact(kind, bunny_section):
    F = bunny_section
    trial = mf.trial_filters(kind, F.shape[0] // 2)
    e_trial = curves.energy(trial.A @ F)
    for omega in (0.1, 0.25, 0.4):
        bank = mf.smooth_filters(trial, omega=omega)
        C, D = bank.decompose(F)
        assert curves.energy(C) < 0.85 * e_trial  # measured 0.49–0.80 of the trial energy
        R = bank.reconstruct(C, D)
        assert np.abs(R - F).max() <= 1e-12 * np.abs(F).max()
    # the damped Laplacian also smooths; it just is not banded
    lap = mf.laplacian_filters(trial)
    assert curves.energy(lap.A @ F) < e_trial
    # a detail-side T with the optimal ω shrinks the details
    w, val, ident = mf.optimal_detail_omega(trial, F)
    assert 0.0 < w < 0.5 and val < 0.5 * ident  # measured ω ≈ 0.36–0.39, 2.7–3.8× smaller
    bank = mf.smooth_filters(trial, omega=0.25, detail_omega=w)
    assert mf.detail_energy(bank, F) == pytest.approx(val, rel=1e-10)
    assert np.abs(bank.reconstruct(*bank.decompose(F)) - F).max() <= 1e-12 * np.abs(F).max()


def test_real_curve_multilevel(bunny_section):
    F = bunny_section
    fac_s = mf.filters_factory("cubic_bspline", omega=0.25)
    fac_t = mf.filters_factory("cubic_bspline", smoothing=None)
    Cs, ds = mf.decompose_levels(F, fac_s, 3)
    Ct, _ = mf.decompose_levels(F, fac_t, 3)
    assert Cs.shape == (64, 3) and curves.energy(Cs) < curves.energy(Ct)
    assert np.abs(mf.reconstruct_levels(Cs, ds, fac_s) - F).max() <= 1e-12 * np.abs(F).max()


# ------------------------------------------------------------------------ surfaces


@pytest.fixture(scope="module")
def bunny_semiregular():
    import pyvista as pv

    return mr.Mesh.from_pyvista(pv.read(str(mr.datasets.data_path("bunny_semiregular.ply"))))


def test_surface_filters_exact_and_local(bunny_semiregular):
    fine = bunny_semiregular
    bank = mf.surface_filters(fine, omega=0.5)
    trial = bank.meta["trial"]
    assert bank.A.shape == (4802, 19202) and bank.B.shape == (14400, 19202)
    for b in (trial, bank):
        err = b.biorthogonality_error("sparse")
        assert err["dual"] < 1e-12 and err["complete"] < 1e-12
    F = fine.vertices
    C, D = bank.decompose(F)
    assert np.abs(bank.reconstruct(C, D) - F).max() <= 1e-12 * fine.bbox_diagonal
    # details sit on fine E and F points except at substituted pivots (valence 3)
    roles = bank.unsubdivision.roles
    assert np.mean(roles[bank.sites] != 0) > 0.97
    # smoothing lowers the coarse umbrella energy (paper Fig. 13 b → c)
    from mr.geometry import umbrella_energy

    assert umbrella_energy(bank.coarse, bank.A @ F) < umbrella_energy(bank.coarse, trial.A @ F)
    # bounded support: nnz per row / column far below the size and set by valence only
    sup = bank.support()
    for k in "ABPQ":
        assert sup[k]["row_max"] < 300 and sup[k]["col_max"] < 300, (k, sup[k])
    # an edit of one smooth coarse vertex moves a bounded set of fine vertices
    assert bank.P[:, [100]].nnz <= sup["P"]["col_max"] < 0.02 * fine.n_vertices


def test_surface_support_independent_of_size():
    """Torus grids (all valence 4): identical nnz per row/column at two resolutions."""
    sups = []
    for nu in (16, 24):
        fine = mr.catmull_clark(mr.shapes.torus(nu, nu), 1)
        bank = mf.surface_filters(fine, omega=0.5, iterations=2)
        assert max(bank.biorthogonality_error().values()) < 1e-12
        sups.append({k: (v["row_max"], v["col_max"]) for k, v in bank.support().items()})
    assert sups[0] == sups[1]


def test_surface_filters_open_mesh():
    import pyvista as pv

    fine = mr.Mesh.from_pyvista(pv.read(str(mr.datasets.data_path("bunny_open_semiregular.ply"))))
    bank = mf.surface_filters(fine, omega=0.4)
    F = fine.vertices
    assert max(bank.biorthogonality_error().values()) < 1e-12
    assert np.abs(bank.reconstruct(*bank.decompose(F)) - F).max() <= 1e-12 * fine.bbox_diagonal
    with pytest.raises(ParameterError):
        bank.bandwidth()


def test_biorthogonality_error_detects_a_wrong_coefficient():
    good = mf.cubic_bspline(32)
    A = good.A.copy()
    A.data[A.data == 2.0] = 2.01  # a mistyped centre weight
    bad = mf.Filters(A, good.B, good.P, good.Q, True, "broken")
    for method in ("sparse", "probe"):
        assert bad.biorthogonality_error(method)["dual"] > 1e-3
    op = mf.cubic_bspline(8, closed=False)  # P (15, 8), Q (15, 7)
    with pytest.raises(ParameterError, match="shapes"):
        mf.Filters(op.A, op.B, op.Q, op.P)


def test_surface_filters_refuse_a_mesh_where_catmull_clark_is_not_injective():
    # the CC cube: P̃ has the alternating null vector, so no Ã with Ã P̃ = I exists and a bank
    # would reconstruct arbitrary fine points wrongly; a triangular prism (valence 3 but not
    # bipartite) is injective and gets an exact bank
    with pytest.raises(mr.TopologyError, match=r"coarse vertex 0 .* not injective"):
        mf.surface_filters(mr.catmull_clark(mr.shapes.cube()))
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [0, 1, 1]], float)
    prism = mr.catmull_clark(mr.Mesh(v, [[0, 2, 1], [3, 4, 5], [0, 1, 4, 3], [1, 2, 5, 4], [2, 0, 3, 5]]))
    bank = mf.surface_filters(prism, omega=0.3)
    X = np.random.default_rng(0).normal(size=prism.vertices.shape)
    assert np.abs(bank.reconstruct(*bank.decompose(X)) - X).max() < 1e-12
    assert max(bank.biorthogonality_error().values()) < 1e-12
