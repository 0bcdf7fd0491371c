"""Numerical limits of the exact inverses (docs/numerical_limits.md).

Fairing: the inverse (Eq. 18) re-amplifies what the fairing damped. With a 2-colouring the
rough red/green mode is damped by (1 − ω)² per pass, so ‖S⁻¹‖₂ ≈ c·(1 − ω)^(−2·it) with
c ∈ [1.03, 1.44] and the round trip loses ≈ eps·‖S⁻¹‖₂. LocalFairing/AdaptiveFairing estimate
this from ω, the passes and the number of classes and warn (ConditioningWarning) above 1e-9.

Reverse Catmull–Clark: the exact reverse matrix has ‖A‖∞ = (k + 5)/|k − 3| for an interior
valence k ≠ 3 (3 on a crease boundary); the coarse positions lose ≤ eps·∏‖A_j‖∞ over the
levels, the reconstruction of the pyramid none at all (the details absorb it).
"""

from __future__ import annotations

import math
import re
import warnings

import numpy as np
import pytest

import mr
from mr.errors import ConditioningWarning, ParameterError
from mr.conditioning import ROUND_TRIP_TOLERANCE, amplification_estimate, round_trip_error_estimate
from mr.reverse import exact_reverse_matrix, unsubdivide

EPS = np.finfo(np.float64).eps
OMEGAS = (0.5, 0.7, 0.9, 0.95, 0.99, 0.999)
ITERATIONS = (1, 2, 3, 5, 10)


def _tri_torus_3():
    """Triangulated 24×24 torus with its 3-colouring (every class step a clique-free chain)."""
    m = mr.shapes.torus(24, 24).triangulate()
    i, j = np.arange(m.n_vertices) % 24, np.arange(m.n_vertices) // 24
    for c in ((i + j) % 3, (i - j) % 3):
        try:
            return m, mr.check_coloring(m, c)
        except mr.MeshError:
            pass
    raise AssertionError("no 3-colouring found")


@pytest.fixture(scope="module")
def meshes(bunny_quads):
    tt, c3 = _tri_torus_3()
    return {
        # 2-colourable (the red/green split of Figure 11)
        "CC bunny": (mr.catmull_clark(bunny_quads), None),
        "grid 16": (mr.shapes.grid(16, 16), None),
        "torus 16": (mr.shapes.torus(16, 16), None),
        # three or more classes
        "bone scan (5 cl.)": (mr.datasets.load_scan("bone", 3000), None),
        "tri torus (3 cl.)": (tt, c3),
        "odd torus 15 (4 cl.)": (mr.shapes.torus(15, 15), None),
    }


def _measure(op, mesh):
    V = mesh.vertices
    R = np.random.default_rng(0).standard_normal(V.shape)
    return max(np.abs(op.inverse(op.apply(X)) - X).max() / np.abs(X).max() for X in (V, R))


def _build(mesh, omega, it, coloring):
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        op = mr.LocalFairing(mesh, omega, it, coloring=coloring)
    return op, [w for w in rec if issubclass(w.category, ConditioningWarning)]


@pytest.fixture(scope="module")
def table(meshes):
    rows = []
    for name, (mesh, col) in meshes.items():
        for w in OMEGAS:
            for it in ITERATIONS:
                op, warned = _build(mesh, w, it, col)
                rows.append(dict(mesh=name, omega=w, it=it, K=sum(c.size > 0 for c in op.classes), warned=len(warned),
                                 est=op.round_trip_error_estimate, err=_measure(op, mesh)))
    return rows


# ---------------------------------------------------------------------------- fairing
def test_estimate_bounds_measured_error(table):
    for r in table:
        assert r["err"] <= r["est"], r


def test_warning_iff_estimate_above_threshold_once(table):
    for r in table:
        assert r["warned"] == int(r["est"] > ROUND_TRIP_TOLERANCE), r


def test_warning_fires_when_round_trip_misses_1e9(table):
    """Both sides of the threshold. Any measured error above 1e-9 was warned about (the
    estimate bounds it); with a 2-colouring a warning means the error is within a factor 200
    of 1e-9 (measured/estimate lies in [0.008, 0.43]); with more classes the estimate is a
    conservative envelope, and a warning still means at least 1e-9/1e4 here."""
    for r in table:
        if r["err"] > ROUND_TRIP_TOLERANCE:
            assert r["warned"], r
        if r["warned"]:
            margin = 200 if r["K"] <= 2 else 1e4
            assert r["err"] > ROUND_TRIP_TOLERANCE / margin, r
        if r["K"] <= 2 and r["est"] < ROUND_TRIP_TOLERANCE / 200:
            assert r["err"] < ROUND_TRIP_TOLERANCE / 200 and not r["warned"], r
    # the table does cross the threshold on both sides for every mesh
    for name in {r["mesh"] for r in table}:
        sub = [r for r in table if r["mesh"] == name]
        assert any(r["warned"] for r in sub) and any(not r["warned"] for r in sub)
        assert any(r["err"] > 1e-9 for r in sub) and any(r["err"] < 1e-12 for r in sub)


def test_two_colour_law(meshes):
    """‖S⁻¹‖₂ ≈ c (1 − ω)^(−2·it), c ∈ [1, 1.45], and the estimate is 2c(1 − ω)^(−2·it)."""
    mesh, _ = meshes["torus 16"]
    for w in (0.5, 0.9, 0.99):
        for it in (1, 3):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ConditioningWarning)
                op = mr.LocalFairing(mesh, w, it)
            s = np.linalg.norm(op.inverse_matrix().toarray(), 2)
            law = (1 - w) ** (-2 * it)
            assert 1.0 <= s / law <= 1.45
            assert 1.9 <= amplification_estimate(w, it, 2) / law <= 2.9


def test_no_warning_for_defaults(meshes):
    with warnings.catch_warnings():
        warnings.simplefilter("error", ConditioningWarning)
        for mesh, col in meshes.values():
            mr.LocalFairing(mesh)
            mr.LocalFairing(mesh, coloring=col)
            mr.AdaptiveFairing(mesh)
            mr.fair(mesh)
        # the paper's settings stay quiet: ω = 0.5 for 10 passes, ω = 0.9 once
        mr.LocalFairing(meshes["CC bunny"][0], 0.5, 10)
        mr.LocalFairing(meshes["bone scan (5 cl.)"][0], 0.5, 10)
        mr.LocalFairing(meshes["CC bunny"][0], 0.9, 2)


def test_warning_message_and_suggestion(meshes):
    mesh, _ = meshes["CC bunny"]
    with pytest.warns(ConditioningWarning) as rec:
        op = mr.LocalFairing(mesh, 0.99, 3)
    assert len(rec) == 1
    msg = str(rec[0].message)
    assert "amplifies rounding by about 10^" in msg and "omega <=" in msg and "pass(es)" in msg
    w_ok = float(msg.split("omega <= ")[1].split()[0])
    p_ok = int(msg.split("at most ")[1].split()[0])
    # apply/inverse do not warn again
    with warnings.catch_warnings():
        warnings.simplefilter("error", ConditioningWarning)
        op.inverse(op.apply())
        # the suggested settings are quiet and do round-trip to 1e-9
        for good in (mr.LocalFairing(mesh, w_ok, 3), mr.LocalFairing(mesh, 0.99, p_ok)):
            assert _measure(good, mesh) < ROUND_TRIP_TOLERANCE
    assert 0.9 < w_ok < 0.99 and p_ok == 1


def test_adaptive_fairing_warns_and_bounds(meshes):
    for name in ("CC bunny", "bone scan (5 cl.)"):
        mesh, _ = meshes[name]
        mask = np.ones(mesh.n_vertices, bool)
        for w, passes in ((0.5, 1), (0.9, 2), (0.99, 2)):
            with warnings.catch_warnings(record=True) as rec:
                warnings.simplefilter("always")
                op = mr.AdaptiveFairing(mesh, w, mask=mask, iterations=passes)
            warned = any(issubclass(x.category, ConditioningWarning) for x in rec)
            err = np.abs(op.inverse(op.faired) - mesh.vertices).max() / np.abs(mesh.vertices).max()
            assert err <= op.round_trip_error_estimate
            assert warned == (op.round_trip_error_estimate > ROUND_TRIP_TOLERANCE)
            if err > ROUND_TRIP_TOLERANCE:
                assert warned


@pytest.mark.parametrize("omega", [1.0, float("nan"), float("inf"), -0.1, 1.5, None, "x"])
def test_undefined_inverse_refused(omega):
    mesh = mr.shapes.torus(4, 4)
    with pytest.raises(ParameterError, match="omega"):
        mr.LocalFairing(mesh, omega)
    with pytest.raises(ParameterError, match="omega"):
        mr.AdaptiveFairing(mesh, omega)
    with pytest.raises(ParameterError, match="omega"):
        round_trip_error_estimate(omega)


def test_estimate_is_cheap_and_finite_everywhere():
    assert round_trip_error_estimate(0.0, 100, 5) == pytest.approx(2 * EPS)
    assert amplification_estimate(0.5, 0, 2) == 1.0
    assert amplification_estimate(0.999, 10**6, 7) == math.inf  # overflow reported as inf
    a = [amplification_estimate(w, 3, 5) for w in (0.1, 0.5, 0.9, 0.99)]
    assert a == sorted(a)
    b = [amplification_estimate(0.7, it, 2) for it in range(1, 80, 7)]  # beyond 64: extrapolated
    assert b == sorted(b)


# ---------------------------------------------------------------------------- reverse CC
def _fan(k):
    """Disk of k quads around an interior centre of valence k (the rest is boundary)."""
    ang = np.arange(2 * k) * np.pi / k
    rad = np.where(np.arange(2 * k) % 2 == 0, 1.0, 1.4)
    ring = np.stack([rad * np.cos(ang), rad * np.sin(ang), 0.1 * np.cos(3 * ang)], 1)
    F = [[0, 1 + (2 * i) % (2 * k), 1 + (2 * i + 1) % (2 * k), 1 + (2 * i + 2) % (2 * k)] for i in range(k)]
    return mr.Mesh(np.vstack([[0, 0, 0.3], ring]), F)


@pytest.mark.parametrize("k", range(3, 13))
def test_exact_reverse_norm_per_valence(k):
    base = _fan(k)
    A = exact_reverse_matrix(unsubdivide(mr.catmull_clark(base)))
    rows = np.asarray(abs(A).sum(axis=1)).ravel()
    # centre row: (k + 5)/|k − 3| (weights k/(k−3), −4/(k(k−3)) ×k, 1/(k(k−3)) ×k);
    # valence 3 goes through a boundary neighbour: 6 + 3 = 9; crease rows: 2 + ½ + ½ = 3
    want = 9.0 if k == 3 else (k + 5) / abs(k - 3)
    assert rows[0] == pytest.approx(want)
    np.testing.assert_allclose(rows[1:], 3.0)


@pytest.mark.parametrize("k,levels", [(3, 3), (4, 3), (5, 3), (6, 2), (12, 2)])
def test_reverse_round_trip_bounded_by_norm_product(k, levels):
    base = _fan(k)
    X = base.vertices + np.random.default_rng(k).standard_normal(base.vertices.shape)
    base = base.with_vertices(X)
    fine = mr.catmull_clark(base, levels)
    m = mr.decompose(fine, levels)
    bound = EPS
    for us in m.unsubdivisions:
        bound *= float(np.asarray(abs(exact_reverse_matrix(us)).sum(axis=1)).max())
    err = np.abs(m.coarse.vertices - X).max() / np.abs(X).max()
    assert err <= bound < ROUND_TRIP_TOLERANCE
    # the pyramid itself is exact whatever ‖A‖ is: the details absorb the rounding of C
    noisy = fine.vertices + 0.01 * np.random.default_rng(0).standard_normal(fine.vertices.shape)
    m2 = mr.decompose(fine.with_vertices(noisy), levels)
    assert np.abs(m2.reconstruct().vertices - noisy).max() <= 4 * EPS * np.abs(noisy).max()


# ---------------------------------------------------------------------------- decompose
def test_decompose_warns_only_past_the_bound():
    """``decompose(method='exact')`` warns once ``eps × Π ‖A_j‖∞ > 1e-9`` (valence 4: 9 per
    level, so 7 levels of a 2×2 grid), and stays silent below; the bound holds."""
    base = mr.shapes.grid(2, 2)
    rng = np.random.default_rng(3)
    base = base.with_vertices(base.vertices + 0.01 * rng.standard_normal(base.vertices.shape))
    for levels, expect in ((6, False), (7, True)):
        fine = mr.catmull_clark(base, levels)
        with warnings.catch_warnings(record=True) as rec:
            warnings.simplefilter("always")
            d = mr.decompose(fine, levels)
        got = [w for w in rec if issubclass(w.category, mr.ConditioningWarning)]
        assert bool(got) == expect, (levels, [str(w.message) for w in rec])
        amp = np.prod([u.amplification for u in d.unsubdivisions])
        assert amp == pytest.approx(9.0**levels)
        err = np.abs(d.coarse.vertices - base.vertices).max() / np.abs(base.vertices).max()
        assert err <= EPS * amp
        assert np.abs(d.reconstruct().vertices - fine.vertices).max() <= 1e-12 * np.abs(fine.vertices).max()


# ---------------------------------------------------------------------------- curves
@pytest.mark.parametrize("steps,expect", [(5, False), (10, False), (20, True)])
def test_curve_unfair_warns_past_the_bound(steps, expect):
    """``curves.unfair`` warns when the mesh model at ω' = 2ω says the round trip misses 1e-9
    (ω = 1/4: 10 steps ≈ 5e-10 estimated, 20 steps ≈ 5e-4), and the estimate bounds the error."""
    from mr import curves

    rng = np.random.default_rng(5)
    x = rng.standard_normal((64, 3))
    y = curves.fair(x, 0.25, steps)
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        back = curves.unfair(y, 0.25, steps)
    got = [w for w in rec if issubclass(w.category, ConditioningWarning)]
    assert bool(got) == expect
    err = np.abs(back - x).max() / np.abs(x).max()
    assert err <= max(1e-15, round_trip_error_estimate(0.5, steps, 2))


def test_two_colour_constant_of_the_model():
    """amplification_estimate(ω, it, 2) = 2·c·(1 − ω)^(−2·it): c from 1.000 (ω = 0.01) to 1.400
    (ω = 0.99) over ω ∈ [0.01, 0.99] and 1–1000 iterations, increasing in ω, below √2 (its limit
    as ω → 1), 1.03–1.05 at ω = 0.5 — the numbers of the docstring."""
    from mr.conditioning import _log10_amplification  # in log space: 1000 passes overflow a double

    def c(w, it):
        return 10 ** (_log10_amplification(w, it, 2) - math.log10(2) + 2 * it * math.log10(1 - w))

    table = {(w, it): c(w, it) for w in np.round(np.r_[0.01, np.arange(0.05, 0.96, 0.05), 0.99], 2)
             for it in (1, 3, 29, 100, 1000)}
    values = np.array(list(table.values()))
    assert 1.0 <= values.min() < 1.0005 and 1.395 < values.max() < 1.405 < math.sqrt(2)
    assert 1.03 <= table[(0.5, 1)] <= table[(0.5, 1000)] <= 1.06
    per_w = [min(v for (w, _), v in table.items() if w == ww) for ww in (0.1, 0.5, 0.9, 0.99)]
    assert per_w == sorted(per_w)
    for it in (1, 5, 1000):  # the limit ω → 1
        assert 1.41 < c(0.9999, it) < math.sqrt(2)
    for (w, it), v in table.items():  # the public function agrees where it does not overflow
        if 2 * it * -math.log10(1 - w) < 300:
            assert amplification_estimate(w, it, 2) / (2 * (1 - w) ** (-2 * it)) == pytest.approx(v, rel=1e-9)


def test_tensor_estimate_is_the_product_of_the_axes():
    """check_round_trip(tensor=True) (curves.unfair_grid): ‖S_u^-p ⊗ S_v^-p‖₂ = ‖S_u^-p‖₂‖S_v^-p‖₂,
    so the estimate is eps × the product of the two axes' amplifications."""
    from mr.conditioning import check_round_trip

    for w, p, axes in ((0.5, 1, [2, 2]), (0.5, 3, [2, 3]), (0.3, 2, [3, 3])):
        est = check_round_trip("grid", w, p, axes, tensor=True)
        product = EPS * amplification_estimate(w, p, axes[0]) * amplification_estimate(w, p, axes[1])
        assert est == pytest.approx(product, rel=1e-12)
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        check_round_trip("grid", 0.5, 12, [2, 3], tensor=True, omega_scale=0.5)
    assert len(rec) == 1 and "classes per axis [2, 3]" in str(rec[0].message)


def test_an_inverse_that_would_overflow_is_refused_before_its_passes():
    import time

    fine = mr.catmull_clark(mr.shapes.torus(6, 4), 2)
    t = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConditioningWarning)
        with pytest.raises(ParameterError, match=r"iterations = 1000000 at omega = 0.5.*at most 14\d iterations fit"):
            mr.Editor(fine, levels=2, iterations=10**6)  # (minutes of passes before: 192 s)
        F = mr.LocalFairing(fine, 0.5, iterations=10**6)
        with pytest.raises(ParameterError, match=r"iterations = 1000000.*at most \d+ iterations fit"):
            F.inverse(fine.vertices)
        assert time.perf_counter() - t < 10
        # at the most that fit, the inverse still runs (its rounding is another matter: the warning)
        most = int(re.search(r"at most (\d+)", str(pytest.raises(ParameterError, F.inverse, fine.vertices).value)).group(1))
        G = mr.LocalFairing(fine, 0.5, iterations=most)
        assert np.isfinite(G.inverse(G.apply(fine.vertices))).all()
