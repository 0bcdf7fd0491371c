"""Tests of mr.analysis: Laurent analysis of the paper's subdivision schemes (Appendix A).

Calibration on schemes with known answers (B-splines from the chasing game, Chaikin, the
4-point scheme), Appendix A's Eqs. 20-22 reproduced exactly, and the paper's new schemes
measured both parametrically (symbol) and geometrically (turning angles).
"""

import math
import warnings

import numpy as np
import pytest
from numpy.polynomial import Polynomial

from mr import analysis as A
from mr import curves
from mr.errors import MeshError, ParameterError

OMEGAS = (0.125, 0.25, 0.375)


# ------------------------------------------------------------------ slow readable references --

def reference_matrix(n, steps, averaging="fairing", omega=0.25, order="12"):
    """Duplicate then average, written out row by row from Eqs. 7, 14, 15 (dense, periodic)."""
    N = 2 * n
    D = np.zeros((N, n))
    for i in range(n):
        D[2 * i, i] = D[2 * i + 1, i] = 1.0
    if averaging == "chasing":
        avg = np.zeros((N, N))
        for i in range(N):  # Eq. 7: each point to the midpoint with the next one
            avg[i, i] += 0.5
            avg[i, (i + 1) % N] += 0.5
    else:
        S1, S2 = np.eye(N), np.eye(N)
        for i in range(N):
            S = S1 if i % 2 == 0 else S2  # Eq. 14 moves even points, Eq. 15 odd points
            S[i, i] = 1 - 2 * omega
            S[i, (i - 1) % N] += omega
            S[i, (i + 1) % N] += omega
        avg = S1 @ S2 if order == "12" else S2 @ S1
    P = D
    for _ in range(steps):
        P = avg @ P
    return P


def mask_matrix(mask, n):
    """Periodic (2n, n) matrix P[m, j] = a_{m-2j}, entry by entry."""
    P = np.zeros((2 * n, n))
    for j in range(n):
        for k, a in zip(mask.exponents, mask.coefficients):
            P[(2 * j + k) % (2 * n), j] += a
    return P


def laurent_equal(a, b, tol=1e-15):
    return a.first == b.first and np.allclose(a.coefficients, b.coefficients, rtol=0, atol=tol)


def same_up_to_shift(a, b, tol=1e-15):
    return a.coefficients.size == b.coefficients.size and np.allclose(
        a.coefficients, b.coefficients, rtol=0, atol=tol)


# ------------------------------------------------------------------------- Appendix A exactly --

def test_eq20_rules_one_duplication_one_S():
    m = A.scheme_mask(1, "fairing", 0.25, "12")
    # f_{2i} = Σ_j a_{2i-2j} x_j: read the even rule on x_{i-1}, x_i, x_{i+1} = reversed exponents
    assert np.array_equal(m.even[::-1], [3 / 16, 3 / 4, 1 / 16])
    assert np.array_equal(m.odd[::-1], [3 / 4, 1 / 4])
    assert A.affinity_sums(m) == (1.0, 1.0) and A.is_affine(m)


def test_eq21_symbol_and_eq22_factorization():
    m = A.scheme_mask(1)
    # Eq. 21 up to the shift z^-2: p(z) = 1/16 + z/4 + 3z²/4 + 3z³/4 + 3z⁴/16
    assert m.first == -2
    assert m.polynomial == Polynomial([1 / 16, 1 / 4, 3 / 4, 3 / 4, 3 / 16])
    assert m(1.0) == 2.0 and m(-1.0) == 0.0
    # Eq. 22: p(z) = (1+z)·(1 + 3z + 9z² + 3z³)/16, exactly
    q = A.difference_mask(m)
    assert np.array_equal(q.coefficients, np.array([1, 3, 9, 3]) / 16) and q.first == -2
    assert Polynomial([1, 1]) * q.polynomial == m.polynomial
    assert q(1.0) == 1.0
    N, b = A.factorize(m)
    assert N == 1 and b(-1.0) == 0.25  # no second factor: not C¹ parametrically


def test_appendix_contractivity_claim_holds_at_L1():
    """Appendix A: S_q is contractive 'because the summation of the rows ... is less than one'."""
    q = A.difference_mask(A.scheme_mask(1))
    Sq = mask_matrix(q, 12)
    row_sums = np.abs(Sq).sum(axis=1)
    assert np.isclose(row_sums.max(), 10 / 16) and np.isclose(row_sums.min(), 6 / 16)
    norms = A.scheme_norms(q, 10)
    assert norms[0] == max(1 / 16 + 9 / 16, 3 / 16 + 3 / 16) == 0.625  # < 1 already at L = 1
    assert np.all(np.diff(norms) < 0) and norms[-1] < 0.006
    assert A.is_convergent(A.scheme_mask(1))


# ------------------------------------------------------------------------ masks and matrices --

@pytest.mark.parametrize("steps", [1, 2, 3, 4])
@pytest.mark.parametrize("order", ["12", "21"])
@pytest.mark.parametrize("omega", OMEGAS)
def test_scheme_mask_matches_readable_reference_and_is_stationary(steps, order, omega):
    m = A.scheme_mask(steps, "fairing", omega, order)
    n = 4 * steps + 6
    ref = reference_matrix(n, steps, "fairing", omega, order)
    assert np.allclose(mask_matrix(m, n), ref, rtol=0, atol=1e-15)  # the whole matrix, not a column
    P = curves.subdivision_matrix(n, iterations=steps, averaging="fairing", omega=omega, closed=True,
                                  order=order)
    assert np.allclose(P.toarray(), ref, rtol=0, atol=1e-15)
    assert laurent_equal(A.mask_from_matrix(ref, column=1), m)
    assert m.coefficients.size == 4 * steps + 1


@pytest.mark.parametrize("steps", [1, 2, 3, 4])
def test_order_21_is_the_mirror_of_order_12(steps):
    # reflecting the fine indices m -> -1-m swaps even and odd points, hence S1·S2 and S2·S1
    for omega in OMEGAS:
        a = A.scheme_mask(steps, "fairing", omega, "12")
        b = A.scheme_mask(steps, "fairing", omega, "21")
        assert np.array_equal(a.coefficients[::-1], b.coefficients)
        assert not a.is_symmetric()


def test_apply_mask_equals_curves_subdivide():
    pts = A.test_polygons()["random"]
    for steps, order, omega in [(1, "12", 0.25), (3, "21", 0.125), (2, "12", 0.375)]:
        m = A.scheme_mask(steps, "fairing", omega, order)
        ours = A.apply_mask(pts, m, levels=3)
        theirs = curves.subdivide(pts, levels=3, iterations=steps, averaging="fairing", omega=omega,
                                  closed=True, order=order)
        assert np.allclose(ours, theirs, rtol=0, atol=1e-12)
    assert pts.flags.writeable and np.array_equal(pts, A.test_polygons()["random"])


def test_mask_from_matrix_errors():
    with pytest.raises(ParameterError):
        A.mask_from_matrix(np.zeros((5, 3)))
    P = reference_matrix(8, 1)
    P[:, 5] *= 2  # one column differs: not a stationary scheme
    with pytest.raises(ParameterError, match="stationary"):
        A.mask_from_matrix(P, column=4)
    with pytest.raises(ParameterError, match="too wide"):
        A.mask_from_matrix(reference_matrix(4, 3))
    with pytest.raises(ParameterError):
        A.scheme_mask(0)
    with pytest.raises(ParameterError):
        A.Mask([0.0, 0.0])


# ---------------------------------------------------------------------------- Laurent algebra --

def test_factorize_recovers_planted_factors_and_respects_tolerance():
    rng = np.random.default_rng(3)
    b = A.Mask(rng.uniform(0.1, 1.0, size=5), first=-2)
    a = A.Mask((Polynomial([1, 1]) ** 3 * b.polynomial).coef, first=-2)
    N, bb = A.factorize(a)
    assert N == 3 and np.allclose(bb.coefficients, b.coefficients, rtol=0, atol=1e-13)
    perturbed = A.Mask(a.coefficients + np.r_[1e-6, np.zeros(a.coefficients.size - 1)], -2)
    assert A.factorize(perturbed)[0] == 0
    q, r = A.divide_by_one_plus_z(A.Mask([1.0, 2.0]))
    assert q is None and r == -1.0


@pytest.mark.parametrize("mask", [A.difference_mask(A.scheme_mask(1)), A.Mask([-1, 1, 8, 8, 1, -1], -3),
                                  A.Mask([0.3, -0.2, 0.7, 0.1], 1)])
def test_scheme_norms_equal_row_sums_of_explicit_matrix_powers(mask):
    n = 40  # large enough that no row wraps onto itself
    M = np.eye(n)
    norms = A.scheme_norms(mask, 4)
    for L in range(1, 5):
        M = mask_matrix(mask, M.shape[0]) @ M
        assert np.isclose(np.abs(M).sum(axis=1).max(), norms[L - 1], rtol=1e-12)
        sym = A.power_symbol(mask, L)
        col = M[:, n // 2]
        k = (np.flatnonzero(np.abs(col) > 1e-15) - 2 ** L * (n // 2))
        assert np.allclose(col[k + 2 ** L * (n // 2)], sym.coefficients[k - sym.first], rtol=1e-12)


# -------------------------------------------------------------------- calibration: known answers --

@pytest.mark.parametrize("k", [1, 2, 3, 4, 5])
def test_chasing_game_gives_bsplines_with_continuity_k_minus_1(k):
    m = A.scheme_mask(k, "chasing")
    row = np.array([math.comb(k + 1, j) for j in range(k + 2)]) / 2.0 ** k  # Pascal's triangle
    assert np.array_equal(m.coefficients, row) and m.is_symmetric()
    assert same_up_to_shift(m, A.bspline_mask(k))
    r = A.analyze(m)
    assert r.affine and r.convergent and r.factors == k + 1
    assert r.continuity == k - 1
    assert abs(r.holder - k) < 1e-9 and abs(r.holder_data - k) < 1e-9  # C^{k-1} with Lipschitz top derivative
    assert np.all(r.linear_speed == 1.0)


def test_four_point_is_c1_not_c2_and_chaikin_is_c1():
    r = A.analyze(A.four_point_mask())
    assert np.array_equal(r.mask.coefficients, np.array([-1, 0, 9, 16, 9, 0, -1]) / 16)
    assert r.factors == 4 and r.convergent and r.continuity == 1
    assert 1.7 < r.holder <= 2.0 and abs(r.holder_data - 2.0) < 0.05  # known Hölder exponent 2⁻
    rc = A.analyze(A.chaikin_mask())
    assert rc.continuity == 1 and rc.factors == 3 and abs(rc.holder - 2) < 1e-9
    # not affine -> divergent
    bad = A.analyze(A.Mask([0.5, 1.0, 0.25]))
    assert not bad.affine and not bad.convergent and bad.continuity == -1


def test_non_symmetric_mask_can_be_smooth():
    m = A.asymmetric_mask()
    assert not m.is_symmetric()
    r = A.analyze(m)
    assert r.factors == 3 and r.continuity == 2 and np.all(r.linear_speed == 1.0)
    assert A.scheme_norms(A.difference_mask(m, 2), 1)[0] == 0.5   # 2a/(1+z)²: C¹
    assert A.scheme_norms(A.difference_mask(m, 3), 1)[0] == 0.75  # 4a/(1+z)³ = (3+z)/4: C²


def test_report_prints_a_table():
    text = str(A.analyze(A.scheme_mask(1)))
    for word in ["mask a", "(1, 4, 12, 12, 3)/16", "affine", "N = 1", "(1, 3, 9, 3)/16", "C^0",
                 "Hölder"]:
        assert word in text


# --------------------------------------------------------------------- the paper's new schemes --

@pytest.mark.parametrize("steps", [1, 2, 3, 4])
@pytest.mark.parametrize("order", ["12", "21"])
@pytest.mark.parametrize("omega", OMEGAS)
def test_new_schemes_converge_but_are_only_c0_parametric(steps, order, omega):
    r = A.analyze(A.scheme_mask(steps, "fairing", omega, order), holder_level=10)
    assert r.affine and r.convergent
    assert r.factors == 1 and r.continuity == 0
    # exactly one factor (1+z): b(-1) = (1-2ω)^{2k} (observed identity, exact in dyadics)
    assert abs(r.factor_remainder) == (1 - 2 * omega) ** (2 * steps)
    assert 0 < r.holder < 1 and r.holder <= r.holder_data + 1e-9
    # the parametrization of a straight line does not become uniform: no derivative
    assert r.linear_speed[-1] > r.linear_speed[0] > 1.0
    # level 1 of a line: divided differences 1 ± (1-2ω)^{2k} (duplication's alternating part,
    # damped by (1-2ω)² per step of S)
    assert np.isclose(r.linear_speed[0], (1 + (1 - 2 * omega) ** (2 * steps)) / (1 - (1 - 2 * omega) ** (2 * steps)))
    # new edges are non-negative combinations of old edges (cone argument for G¹)
    assert r.difference_mask.coefficients.min() >= 0


def test_new_scheme_k1_holder_bracket():
    r = A.analyze(A.scheme_mask(1))
    assert 0.745 < r.holder < r.holder_data < 0.765


@pytest.mark.parametrize("steps,omega", [(1, 0.25), (1, 0.125), (2, 0.25), (4, 0.375)])
def test_new_schemes_turning_angles_go_to_zero(steps, omega):
    for name, pts in A.test_polygons().items():
        ang = A.turning_angles(pts, 8, iterations=steps, averaging="fairing", omega=omega, order="12")
        rate = A.angle_decay_rate(ang)
        assert rate < 0.75, (name, rate)
        assert np.all(ang[-4:] < ang[-5:-1])  # decreasing once the polygon is refined
        assert ang[-1] < 0.1 * ang[0]


def test_turning_angle_controls():
    sq = A.test_polygons()["square"]
    chaikin = A.turning_angles(sq, 8, A.chaikin_mask())
    assert np.allclose(chaikin[1:] / chaikin[:-1], 0.5, atol=0.1)
    assert abs(A.angle_decay_rate(chaikin) - 0.5) < 0.005
    linear = A.turning_angles(sq, 6, iterations=1, averaging="chasing")  # degree-1 B-spline: corners stay
    assert np.allclose(linear, np.pi / 2)
    # the same scheme through a Mask and through mr.curves gives the same angles
    m = A.scheme_mask(2, "fairing", 0.25, "21")
    assert np.allclose(A.turning_angles(sq, 5, m),
                       A.turning_angles(sq, 5, iterations=2, averaging="fairing", omega=0.25, order="21"))


def test_new_scheme_table_is_markdown():
    md = A.new_scheme_table(iterations=(1,), orders=("12",), omegas=(0.25,), levels=8)
    lines = md.splitlines()
    assert len(lines) == 3 and lines[0].startswith("| k | order | ω")
    assert "C^0" in lines[2] and "G¹" in lines[2]


# ------------------------------------------------------------------ printing and bad input --

def test_fraction_string_only_for_exact_dyadic_masks():
    """Dyadic = every entry exactly k/2^p (p <= MAX_DYADIC_POWER), decided on the float's own
    value; anything else is printed in decimals, never as a huge fraction that only looks exact."""
    assert A.Mask(np.ones(3) / 3).fraction_string() == "(0.333333, 0.333333, 0.333333)"
    assert A.Mask(np.ones(3) / 3).symbol_string() == "(0.333333 + 0.333333z + 0.333333z²)"
    m = A.scheme_mask(1, "fairing", 0.3)  # ω = 0.3 is no dyadic rational
    assert m.fraction_string() == "(0.09, 0.3, 0.7, 0.7, 0.21)"
    text = str(A.analyze(m))
    assert "(0.09, 0.3, 0.7, 0.7, 0.21), first exponent -2" in text and "/1073741824" not in text
    # the real dyadic masks print as before
    assert A.scheme_mask(1).fraction_string() == "(1, 4, 12, 12, 3)/16"
    assert A.scheme_mask(4, "fairing", 0.375).fraction_string().endswith("/16777216")  # p = 24
    assert A.four_point_mask().fraction_string() == "(-1, 0, 9, 16, 9, 0, -1)/16"
    # the bound on p, both sides, and one entry that is not dyadic spoils the mask
    p = A.MAX_DYADIC_POWER
    assert A.Mask([1.0, 2.0 ** -p]).fraction_string() == f"({2 ** p}, 1)/{2 ** p}"
    assert "/" not in A.Mask([1.0, 2.0 ** -(p + 1)]).fraction_string()
    assert A.Mask([0.5, 0.1]).fraction_string() == "(0.5, 0.1)"


def test_tables_still_match_docs_analysis_md():
    """docs/analysis.md's tables are `mr analysis` output (they did not change with the exact
    dyadic test: every mask printed there is exactly dyadic)."""
    from pathlib import Path

    doc = (Path(__file__).resolve().parent.parent / "docs" / "analysis.md").read_text(encoding="utf-8")
    rows = [ln for ln in A.tables().splitlines() if ln.startswith("|")]
    doc_rows = [ln for ln in doc.splitlines() if ln.startswith("|")]
    assert rows and all(r in doc_rows for r in rows)


@pytest.mark.parametrize("kwargs,pattern", [
    (dict(coefficients=[1, 1], first=0.5), r"first .* must be an integer .*got 0\.5"),
    (dict(coefficients=[1, 1], first=np.float64(1.5)), r"got 1\.5$"),
    (dict(coefficients=[1, 1], first="a"), r"first .* must be an integer .*got 'a'"),
    (dict(coefficients=[1, 1], first=True), r"first .* must be an integer"),
    (dict(coefficients=np.ones((2, 2))), r"must be a 1-D array, got shape \(2, 2\)"),
    (dict(coefficients=[]), r"must not be empty"),
    (dict(coefficients=[0.5, np.nan]), r"coefficient 1 has a non-finite"),
    (dict(coefficients="abc"), r"real numbers, got a string"),
    (dict(coefficients=[1j, 1]), r"real numbers, got an array of dtype complex"),
])
def test_mask_refuses_bad_input(kwargs, pattern):
    with pytest.raises(ParameterError, match=pattern):
        A.Mask(**kwargs)


def test_mask_accepts_integer_first_of_any_integer_type():
    assert A.Mask([1.0, 1.0], first=np.int64(-3)).first == -3
    assert A.Mask([0.0, 1.0, 1.0], first=-3).first == -2  # leading zeros trimmed


def test_linear_speed_ratio_and_apply_mask_refuse_bad_input():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no numpy divide-by-zero RuntimeWarning either
        with pytest.raises(ParameterError, match=r"not affine \(Σ a_even = 0\.2, Σ a_odd = 0\.2"):
            A.linear_speed_ratio(A.Mask([0.2, 0.2]))
        assert np.all(A.linear_speed_ratio(A.Mask([1.0, 1.0]), 3) == np.inf)  # duplication: speed 0
        with pytest.raises(MeshError, match=r"point 0 has a non-finite coordinate"):
            A.apply_mask(np.full((4, 2), np.nan), A.chaikin_mask())
        with pytest.raises(MeshError, match=r"point 2 has a non-finite"):
            A.turning_angles(np.array([[0, 0], [1, 0], [np.inf, 1], [0, 1.0]]), 2, A.chaikin_mask())
        with pytest.raises(ParameterError, match="must be an mr.analysis.Mask, got list"):
            A.apply_mask(np.ones((4, 2)), [0.25, 0.75, 0.75, 0.25])
        with pytest.raises(ParameterError, match="levels"):
            A.apply_mask(np.ones((4, 2)), A.chaikin_mask(), levels=1.5)
    x = np.ones((4, 2))
    out = A.apply_mask(x, A.chaikin_mask(), levels=0)
    assert out is not x and not np.shares_memory(out, x)
