"""Bad input to mr.analysis, mr.filters.curve and mr.curves: a clear mr.MeshError naming the
parameter and the value, before any work (never a raw numpy/scipy exception, never gigabytes)."""

import time

import numpy as np
import pytest

import mr
from mr import curves
from mr.filters import curve as fc

A = mr.analysis
MASK = A.chaikin_mask()
P8 = curves.subdivision_matrix(8, iterations=1, averaging="chasing", closed=True)
FAC = fc.filters_factory("chaikin")
C0, _DETAILS = fc.decompose_levels(np.random.default_rng(0).standard_normal((32, 2)), FAC, 2)
CIRCLE = np.c_[np.cos(np.linspace(0, 2 * np.pi, 16, endpoint=False)),
               np.sin(np.linspace(0, 2 * np.pi, 16, endpoint=False))]
BAD_3D = (np.zeros((8, 8, 1)), np.zeros((8, 8, 1)))

CASES = {
    # mr.analysis: argument checks
    "angle-decay-one-angle": (lambda: A.angle_decay_rate([1.0]), r"at least two angles.*got shape \(1,\)"),
    "angle-decay-last-0": (lambda: A.angle_decay_rate([1, .5, .25], last=0), r"last must be an integer >= 1, got 0"),
    "angle-decay-empty": (lambda: A.angle_decay_rate([]), r"at least two angles.*got shape \(0,\)"),
    "angle-decay-2d": (lambda: A.angle_decay_rate(np.ones((3, 3))), r"1-D sequence.*got shape \(3, 3\)"),
    "angle-decay-nan": (lambda: A.angle_decay_rate([1.0, np.nan]), r"angles: angle 1 has a non-finite"),
    "angle-decay-straight": (lambda: A.angle_decay_rate([0.0, 0.0]), r"angles\[0\] = 0\.0 .* positive earlier"),
    "biorthogonality-probes-huge": (lambda: fc.chaikin(8).biorthogonality_error(method="probe", probes=10**12),
                                    r"biorthogonality_error\(probes=1000000000000\) would need about"),
    "reference-table-levels-0": (lambda: A.reference_table(0), r"levels must be an integer >= 1, got 0"),
    "new-scheme-table-max-level-0": (lambda: A.new_scheme_table(max_level=0), r"max_level must be an integer >= 1, got 0"),
    "holder-data-levels-0": (lambda: A.holder_from_data(MASK, levels=0), r"levels must be an integer >= 2, got 0"),
    "holder-data-levels-neg": (lambda: A.holder_from_data(MASK, levels=-1), r"levels must be an integer >= 2, got -1"),
    "analyze-max-level-0": (lambda: A.analyze(MASK, max_level=0), r"max_level must be an integer >= 1, got 0"),
    "is-contractive-max-level-0": (lambda: A.is_contractive(MASK, max_level=0), r"max_level .* got 0"),
    "is-convergent-max-level-0": (lambda: A.is_convergent(MASK, max_level=0), r"max_level .* got 0"),
    "holder-exponent-max-level-0": (lambda: A.holder_exponent(MASK, max_level=0), r"max_level .* got 0"),
    "analyze-holder-level-0": (lambda: A.analyze(MASK, holder_level=0), r"holder_level must be an integer >= 1, got 0"),
    "scheme-norms-neg": (lambda: A.scheme_norms(MASK, -1), r"max_level must be an integer >= 1, got -1"),
    "scheme-norms-not-a-mask": (lambda: A.scheme_norms([1, 2, 1], 3), r"mask must be an mr.analysis.Mask, got list"),
    "continuity-order-neg": (lambda: A.continuity_order(MASK, -1), r"max_level must be an integer >= 1, got -1"),
    "power-symbol-float": (lambda: A.power_symbol(MASK, 1.5), r"L must be an integer >= 0, got 1.5"),
    "turning-angles-coincident": (lambda: A.turning_angles(np.zeros((4, 2))), r"all 4 points coincide"),
    "mask-from-matrix-nan": (lambda: A.mask_from_matrix(np.full((8, 4), np.nan)), r"P has a non-finite entry nan at \(0, 0\)"),
    "mask-from-matrix-string": (lambda: A.mask_from_matrix("x"), r"P must be real numbers, got a string 'x'"),
    "mask-from-matrix-none": (lambda: A.mask_from_matrix(None), r"P must be real numbers, got an array of dtype object"),
    "mask-from-matrix-3d": (lambda: A.mask_from_matrix(np.zeros((8, 4, 1))), r"P must be a 2-D real matrix, got shape \(8, 4, 1\)"),
    "mask-from-matrix-column": (lambda: A.mask_from_matrix(P8, column="x"), r"column must be an integer.*got 'x'"),
    "mask-from-matrix-column-out": (lambda: A.mask_from_matrix(P8, column=8), r"column must be an integer in -8..7, got 8"),
    "mask-from-matrix-tol": (lambda: A.mask_from_matrix(P8, tol=-1.0), r"tol must be a finite number in \[0, inf\), got -1.0"),
    "four-point-string": (lambda: A.four_point_mask("x"), r"w must be a real number.*got 'x'"),
    "affinity-sums-string": (lambda: A.affinity_sums("x"), r"mask must be an mr.analysis.Mask, got str"),
    "is-affine-none": (lambda: A.is_affine(None), r"mask must be an mr.analysis.Mask, got NoneType"),
    "factorize-tol-string": (lambda: A.factorize(MASK, tol="x"), r"tol must be a real number .*got 'x'"),
    "difference-mask-n-string": (lambda: A.difference_mask(MASK, "x"), r"n must be an integer >= 0, got 'x'"),
    "test-polygons-string": (lambda: A.test_polygons("x"), r"seed must be an integer >= 0, got 'x'"),
    "test-polygons-neg": (lambda: A.test_polygons(-1), r"seed must be an integer >= 0, got -1"),
    "mask-shifted-string": (lambda: MASK.shifted("x"), r"s \(the shift of the exponents\) must be an integer.*got 'x'"),
    "mask-scaled-string": (lambda: MASK.scaled("x"), r"factor must be a real number.*got 'x'"),
    "mask-isclose-string": (lambda: MASK.isclose("x"), r"other must be an mr.analysis.Mask, got str"),
    "mask-isclose-negative-tol": (lambda: MASK.isclose(MASK, tol=-1), r"tol must be a finite number in \[0, inf\), got -1"),
    "mask-symmetric-negative-tol": (lambda: MASK.is_symmetric(-1), r"tol must be a finite number in \[0, inf\), got -1"),
    "mask-symmetric-numpy-tol": (lambda: MASK.is_symmetric(np.float64(-0.5)), r"got -0.5$"),
    # mr.filters.curve
    "probes-0": (lambda: fc.chaikin(4).biorthogonality_error(method="probe", probes=0), r"probes must be an integer >= 1, got 0"),
    "probes-neg": (lambda: fc.chaikin(4).biorthogonality_error(method="probe", probes=-1), r"probes .* got -1"),
    "probes-float": (lambda: fc.chaikin(4).biorthogonality_error(method="probe", probes=1.5), r"probes .* got 1.5"),
    "probe-seed-string": (lambda: fc.chaikin(4).biorthogonality_error(method="probe", seed="x"), r"seed must be an integer >= 0, got 'x'"),
    "trial-filters-list": (lambda: fc.trial_filters(["chaikin"], 4), r"kind must be one of .*got \['chaikin'\]"),
    "filters-factory-list": (lambda: fc.filters_factory(kind=["chaikin"]), r"kind must be one of .*got \['chaikin'\]"),
    "smooth-S-strings": (lambda: fc.smooth_filters(fc.chaikin(8), S=("a", "b")), r"S must be real numbers, got a string 'a'"),
    "smooth-S-none": (lambda: fc.smooth_filters(fc.chaikin(8), S=(None, None)), r"S must be real numbers, got an array of dtype object"),
    "smooth-S-3d": (lambda: fc.smooth_filters(fc.chaikin(8), S=BAD_3D), r"S must be a 2-D real matrix, got shape \(8, 8, 1\)"),
    "smooth-T-strings": (lambda: fc.smooth_filters(fc.chaikin(8), T=("a", "b")), r"T must be real numbers, got a string 'a'"),
    "smooth-T-none": (lambda: fc.smooth_filters(fc.chaikin(8), T=(None, None)), r"T must be real numbers, got an array of dtype object"),
    "smooth-T-3d": (lambda: fc.smooth_filters(fc.chaikin(8), T=BAD_3D), r"T must be a 2-D real matrix, got shape \(8, 8, 1\)"),
    "detail-energy-none": (lambda: fc.detail_energy(None, CIRCLE), r"filters must be a Filters bank .*got NoneType"),
    "optimal-detail-omega-none": (lambda: fc.optimal_detail_omega(None, CIRCLE), r"trial must be a Filters bank .*got NoneType"),
    "optimal-detail-omega-order": (lambda: fc.optimal_detail_omega(fc.chaikin(8), CIRCLE, detail_order="x"), r"detail_order must be one of"),
    "filters-none": (lambda: fc.Filters(None, None, None, None), r"Filters.A must be a 2-D scipy.sparse matrix .*got NoneType"),
    "reconstruct-levels-none": (lambda: fc.reconstruct_levels(C0, None, FAC), r"details must be a list of detail arrays.*got NoneType"),
    "rect-bandwidth-none": (lambda: fc.rect_bandwidth(None), r"M must be real numbers, got an array of dtype object"),
    "rect-bandwidth-string": (lambda: fc.rect_bandwidth("x"), r"M must be real numbers, got a string 'x'"),
    "rect-bandwidth-1d": (lambda: fc.rect_bandwidth(np.ones(3)), r"M must be a 2-D real matrix, got shape \(3,\)"),
    "rect-bandwidth-nan": (lambda: fc.rect_bandwidth(np.array([[1.0, np.nan]])), r"M has a non-finite entry nan at \(0, 1\)"),
    "rect-bandwidth-factor": (lambda: fc.rect_bandwidth(np.eye(3), factor=0), r"factor must be an integer >= 1, got 0"),
    # mr.curves
    "cyclic-bandwidth-none": (lambda: curves.cyclic_bandwidth(None), r"A must be real numbers, got an array of dtype object"),
    "cyclic-bandwidth-string": (lambda: curves.cyclic_bandwidth("x"), r"A must be real numbers, got a string 'x'"),
    "cyclic-bandwidth-complex": (lambda: curves.cyclic_bandwidth(np.eye(2) * 1j), r"A must be real numbers, got an array of dtype complex"),
    "cyclic-bandwidth-tol": (lambda: curves.cyclic_bandwidth(np.eye(2), tol=-1), r"tol must be a finite number in \[0, inf\), got -1"),
}


@pytest.mark.parametrize("name", list(CASES))
def test_bad_input_is_refused_by_name(name):
    call, match = CASES[name]
    with pytest.raises(mr.MeshError, match=match):
        call()


# what was asked, how large it would be, the largest allowed; refused before the work
MEMORY = {
    "power-symbol-40": (lambda: A.power_symbol(A.bspline_mask(3), 40), r"power_symbol with L = 40 would build about 4\.4e\+12 values"),
    "scheme-norms-40": (lambda: A.scheme_norms(MASK, max_level=40), r"scheme_norms with max_level = 40 would build"),
    "holder-from-data-60": (lambda: A.holder_from_data(MASK, levels=60), r"holder_from_data with levels = 60 would build"),
    "apply-mask-60": (lambda: A.apply_mask(np.zeros((4, 2)), MASK, levels=60), r"apply_mask of 4 points × 2 with levels = 60"),
    "analyze-holder-level-40": (lambda: A.analyze(MASK, holder_level=40), r"analyze with holder_level = 40"),
    "is-convergent-40": (lambda: A.is_convergent(MASK, 40), r"is_convergent with max_level = 40"),
    "linear-speed-60": (lambda: A.linear_speed_ratio(MASK, 60), r"linear_speed_ratio with levels = 60"),
    "turning-angles-60": (lambda: A.turning_angles(A.test_polygons()["square"], 60, MASK), r"turning_angles of 4 points × 2 with levels = 60"),
    "turning-angles-subdivide-60": (lambda: A.turning_angles(A.test_polygons()["star"], 60), r"turning_angles of 10 points × 2"),
    "huge-level-no-overflow": (lambda: A.scheme_norms(MASK, 10**9), r"max_level = 1000000000 would build about"),
}


@pytest.mark.parametrize("name", list(MEMORY))
def test_output_size_guard_refuses_quickly(name):
    call, match = MEMORY[name]
    start = time.perf_counter()
    with pytest.raises(mr.ParameterError, match=match) as info:
        call()
    assert time.perf_counter() - start < 1.0
    assert f"the largest allowed is MAX_OUTPUT_SIZE = {A.MAX_OUTPUT_SIZE}" in str(info.value)


def test_output_size_guard_leaves_large_valid_requests_alone():
    # (ℓ-1)·2^L = 2·2^20 values: well inside the limit, and exactly what the loop computes
    assert A.scheme_norms(A.difference_mask(MASK), 20)[-1] == pytest.approx(2.0 ** -20)
    assert A.power_symbol(A.difference_mask(MASK), 12).coefficients.size == 2 * (2 ** 12 - 1) + 1
    assert A.apply_mask(np.zeros((4, 2)), MASK, levels=0).shape == (4, 2)
    assert A.linear_speed_ratio(MASK, 0).size == 0
    assert A.angle_decay_rate([1.0, 0.5], last=10) == 0.5  # last is clipped to the levels there are
    assert A.mask_from_matrix(P8, column=-1).isclose(A.mask_from_matrix(P8))


# ------------------------------------------------------------------------------------------
# values near the float64 limit: a ParameterError naming the input's size, never inf
# ------------------------------------------------------------------------------------------

HUGE = np.full(6, 1e308)
HUGE_GRID = np.full((4, 4), 1e308)
OVERFLOWS = {
    "fair": lambda: curves.fair(HUGE),
    "unfair": lambda: curves.unfair(HUGE),
    "fair_grid": lambda: curves.fair_grid(HUGE_GRID),
    "unfair_grid": lambda: curves.unfair_grid(HUGE_GRID),
    "subdivide": lambda: curves.subdivide(np.full(4, 1e308)),
    "subdivide-chasing": lambda: curves.subdivide(np.full(4, 1e308), averaging="chasing"),
    "CurveFairing.inverse": lambda: curves.CurveFairing(6).inverse(HUGE),
}


@pytest.mark.parametrize("name", list(OVERFLOWS))
def test_overflow_near_float64_limit_is_refused_naming_the_input_size(name):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no RuntimeWarning on the way to the error
        with pytest.raises(mr.ParameterError, match=r"overflowed: its input reaches 1e\+308 in magnitude"):
            OVERFLOWS[name]()


def test_curve_fairing_apply_is_checked_and_large_finite_inputs_stay_exact():
    cf = curves.CurveFairing(6)
    x = np.tile([1e300, -1e300], 3)  # finite result: returned as is
    assert np.isfinite(cf.apply(x)).all()
    assert np.array_equal(cf.apply(np.arange(6.0)), [1.125, 1.0, 2.0, 3.0, 3.625, 3.5])
    # the checks change no bits of ordinary inputs: compare with the unchecked matrix product
    y = np.random.default_rng(1).standard_normal((32, 3))
    assert np.array_equal(curves.fair(y), curves._apply(y, 0.25, 1, True, "12", False))
    assert np.array_equal(curves.unfair(y), curves._apply(y, 0.25, 1, True, "12", True))


def test_energy_beyond_float64_is_refused_and_scaled_energy_is_exact():
    with pytest.raises(mr.ParameterError, match=r"energy overflows float64 for this input.*about 1e321.*1e\+160"):
        curves.energy(np.array([0, 1e160, 0, 1e160]))
    # inside float64 although the squares (or 2x) overflow on the way: the right value, no warning
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert curves.energy(np.full(5, 1e308)) == 0.0  # a constant is perfectly fair
        assert curves.energy(np.ldexp([0.5, 0.75, 1.0, 1.25, 1.5], 1023), closed=False) == 0.0  # 2x overflows
    assert curves.energy(np.array([0, 1e153, 0, 1e153])) == pytest.approx(1.6e307, rel=1e-12)
    assert curves.energy([0.0, 1.0, 0.0, 1.0]) == 16.0


# ------------------------------------------------------------------------------------------
# Raghavan's conditions: relative to each block's own size, tol and the blocks checked
# ------------------------------------------------------------------------------------------

BLOCK = np.array([[0.5, 0.5], [0.0, 1.0]])
R_BLOCK, RP_BLOCK = np.outer(BLOCK[:, 0], BLOCK[1, :]), np.outer(BLOCK[:, 1], BLOCK[0, :])


@pytest.mark.parametrize("scale", [1e-13, 1e-200, 1e200, 1e-310, 1.7e308 / 1.0])
def test_has_banded_inverse_is_scale_invariant(scale):
    assert curves.has_banded_inverse(BLOCK * scale, BLOCK)
    assert curves.has_banded_inverse(BLOCK, BLOCK * scale)
    # a column of a scaled against the matching row of b leaves F1 F2 unchanged
    t = scale if 1e-300 < scale < 1e300 else 1e-100  # (1/t must be finite too)
    a, b = BLOCK.copy(), BLOCK.copy()
    a[:, 0] *= t
    b[1] /= t
    assert curves.has_banded_inverse(a, b)
    assert not curves.has_banded_inverse(np.ones((2, 2)) * scale, BLOCK)  # det = 0 at every scale


@pytest.mark.parametrize("scale", [1e-13, 1e155, 1e-300, 1e300, 1.7e308, 1e-310])
def test_factor_block_bidiagonal_is_scale_invariant(scale):
    R, Rp = R_BLOCK * scale, RP_BLOCK * scale
    a, b = curves.factor_block_bidiagonal(R, Rp)
    assert np.isfinite(a).all() and np.isfinite(b).all()
    assert curves.has_banded_inverse(a, b)
    F1, F2 = curves.block_diagonal_factors(a, b, 6)
    ref = curves.block_bidiagonal(R, Rp, 6).toarray()
    assert np.abs((F1 @ F2).toarray() - ref).max() <= 1e-15 * np.abs(ref).max()
    a2, b2 = curves.factor_block_bidiagonal(R_BLOCK * scale, RP_BLOCK)  # one block scaled alone
    assert curves.has_banded_inverse(a2, b2)


BLOCK_CASES = {
    "hbi-tol-nan": (lambda: curves.has_banded_inverse(BLOCK, BLOCK, np.nan), r"tol must be a finite number .*got nan"),
    "hbi-tol-neg": (lambda: curves.has_banded_inverse(BLOCK, BLOCK, -1), r"tol must be a finite number .*got -1"),
    "hbi-tol-string": (lambda: curves.has_banded_inverse(BLOCK, BLOCK, "x"), r"tol must be a real number .*got 'x'"),
    "hbi-tol-inf": (lambda: curves.has_banded_inverse(BLOCK, BLOCK, np.inf), r"tol must be a finite number .*got inf"),
    "fbb-tol-nan": (lambda: curves.factor_block_bidiagonal(R_BLOCK, RP_BLOCK, np.nan), r"tol must be a finite number .*got nan"),
    "fbb-tol-neg": (lambda: curves.factor_block_bidiagonal(R_BLOCK, RP_BLOCK, -1), r"tol .*got -1"),
    "fbb-tol-string": (lambda: curves.factor_block_bidiagonal(R_BLOCK, RP_BLOCK, "x"), r"tol must be a real number .*got 'x'"),
    "hbi-strings": (lambda: curves.has_banded_inverse([["1", "2"], ["3", "4"]], BLOCK), r"a \(a 2×2 block\) must be real numbers, got an array of dtype <U1"),
    "hbi-string-b": (lambda: curves.has_banded_inverse(BLOCK, "ab"), r"b \(a 2×2 block\) must be real numbers, got a string 'ab'"),
    "hbi-none": (lambda: curves.has_banded_inverse([[1, None], [0, 1]], BLOCK), r"a \(a 2×2 block\) must be real numbers, got an array of dtype object"),
    "hbi-bool": (lambda: curves.has_banded_inverse(np.eye(2, dtype=bool), BLOCK), r"must be real numbers, got an array of dtype bool"),
    "hbi-shape": (lambda: curves.has_banded_inverse(np.eye(3), BLOCK), r"a must be a 2×2 block, got shape \(3, 3\)"),
    "fbb-strings": (lambda: curves.factor_block_bidiagonal([["1", "0"], ["0", "0"]], RP_BLOCK), r"R \(a 2×2 block\) must be real numbers"),
    "fbb-zero": (lambda: curves.factor_block_bidiagonal(np.zeros((2, 2)), RP_BLOCK), r"rank\(R\) = 0"),
    "fbb-rank-2": (lambda: curves.factor_block_bidiagonal(R_BLOCK, np.eye(2) * 1e-200), r"rank\(R_prime\) = 2"),
    "fbb-singular-huge": (lambda: curves.factor_block_bidiagonal(np.outer([1.0, 2.0], [1.0, 0.0]) * 1e300,
                                                                 np.outer([2.0, 4.0], [0.0, 1.0]) * 1e300),
                          r"det a = [-0-9.e]+, det b = 1 .*singular"),
    # 5: the grid's own shape, not the flattened (9, 0)
    "fair-grid-no-coordinates": (lambda: curves.fair_grid(np.zeros((3, 3, 0))), r"grid has shape \(3, 3, 0\): each grid point"),
    "unfair-grid-no-coordinates": (lambda: curves.unfair_grid(np.zeros((4, 3, 0))), r"grid has shape \(4, 3, 0\)"),
}


@pytest.mark.parametrize("name", list(BLOCK_CASES))
def test_bad_blocks_and_tolerances_are_refused_by_name(name):
    call, match = BLOCK_CASES[name]
    with pytest.raises(mr.MeshError, match=match):
        call()


def test_zero_tolerance_is_exact():
    assert curves.has_banded_inverse(BLOCK, BLOCK, 0)
    assert not curves.has_banded_inverse([[1.0, 2.0], [2.0, 4.0]], BLOCK, 0.0)


# ------------------------------------------------------------------------------------------
# check_coloring: integer labels of any size
# ------------------------------------------------------------------------------------------


def test_check_coloring_accepts_labels_beyond_int64():
    import warnings

    cube = mr.shapes.cube()
    c = mr.vertex_coloring(cube)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no "invalid value encountered in cast"
        assert np.array_equal(mr.check_coloring(cube, c * 1e20 + 1e19), c)
        assert np.array_equal(mr.check_coloring(cube, [int(x) * 10**30 - 5 for x in c]), c)
        assert np.array_equal(mr.check_coloring(cube, -1e300 * (1 - c)), c)
        with pytest.raises(mr.ParameterError, match=r"edge \(0, 1\) joins two vertices of class 100000000000000000000 "):
            mr.check_coloring(cube, np.full(8, 1e20))
        with pytest.raises(mr.ParameterError, match=r"class 1000000000000000000000000000000 "):
            mr.check_coloring(cube, [10**30] * 8)
    with pytest.raises(mr.ParameterError, match=r"integer labels; got dtype float64 \(vertex 3: 1e\+20\)|vertex 3: 0.5"):
        mr.check_coloring(cube, np.r_[c[:3] * 1e20, 0.5, c[4:]])
    with pytest.raises(mr.ParameterError, match=r"integer labels; got dtype object \(vertex 2: 'x'\)"):
        mr.check_coloring(cube, [10**30, 0, "x", 0, 0, 0, 0, 0])


# ------------------------------------------------------------------------------------------
# mask_from_matrix: every support shorter than 2n is read, as from a larger matrix
# ------------------------------------------------------------------------------------------

def _same_mask(m, ref):
    return m.first == ref.first and np.allclose(m.coefficients, ref.coefficients, rtol=0, atol=1e-15)


@pytest.mark.parametrize("n, iterations, averaging", [(8, 2, "fairing"), (4, 4, "chasing"), (5, 2, "fairing"),
                                                      (3, 3, "chasing"), (9, 4, "fairing"), (7, 11, "chasing")])
def test_mask_from_matrix_reads_supports_wider_than_n(n, iterations, averaging):
    small = A.mask_from_matrix(curves.subdivision_matrix(n, iterations, averaging=averaging))
    large = A.mask_from_matrix(curves.subdivision_matrix(64, iterations, averaging=averaging))
    assert large.coefficients.size > n  # the cases the old rule (support < n) refused
    assert _same_mask(small, large)
    for order in ("12", "21"):  # every column, and an off-centre (order "21") fairing
        P = curves.subdivision_matrix(n, iterations, averaging=averaging, order=order)
        ref = A.mask_from_matrix(curves.subdivision_matrix(64, iterations, averaging=averaging, order=order))
        assert all(_same_mask(A.mask_from_matrix(P, column=j), ref) for j in range(n))


def test_mask_from_matrix_refuses_what_one_column_cannot_tell():
    # 2n rows all non-zero: the coefficients overlap (13 of them in 8 rows)
    with pytest.raises(mr.ParameterError, match=r"too wide for n = 4: column 2 has no zero row among its 8"):
        A.mask_from_matrix(curves.subdivision_matrix(4, 3))
    # the 4-point mask (-1, 0, 9, 16, 9, 0, -1)/16 in 8 rows: its inner zeros look like the wrap
    four = A.four_point_mask()
    P = np.zeros((8, 4))
    for j in range(4):
        for k, c in zip(four.exponents, four.coefficients):
            P[(2 * j + k) % 8, j] += c
    with pytest.raises(mr.ParameterError, match=r"too wide for n = 4 to read unambiguously: .*3 runs of 1 zero rows"):
        A.mask_from_matrix(P)
    P10 = np.zeros((10, 5))
    for j in range(5):
        for k, c in zip(four.exponents, four.coefficients):
            P10[(2 * j + k) % 10, j] += c
    assert _same_mask(A.mask_from_matrix(P10), four)  # 7 < 2n = 10 coefficients, centred: read
