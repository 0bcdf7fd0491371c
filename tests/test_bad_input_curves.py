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
