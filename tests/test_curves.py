"""Tests of mr.curves: the curve half of "Local Fairing with Local Inverse" (§3, §4, App. A)."""

from fractions import Fraction
from math import comb

import warnings

import numpy as np
import pytest
import scipy.sparse as sp

import mr

from mr import curves as C
from mr.errors import MeshError, ParameterError

EPS = np.finfo(float).eps


# ------------------------------------------------------------------------------------------
# slow, readable references (Python loops; small inputs only)
# ------------------------------------------------------------------------------------------


def frac_fairing(n, w, order="12"):
    """S1, S2 and S of a closed curve (even n) in exact rational arithmetic, by the letter of
    Eqs. 14-15: S1 moves even rows, S2 odd rows, S = S1·S2 (or S2·S1)."""

    def atom(parity):
        A = [[Fraction(0)] * n for _ in range(n)]
        for i in range(n):
            if i % 2 == parity:
                A[i][(i - 1) % n] += w
                A[i][i] += 1 - 2 * w
                A[i][(i + 1) % n] += w
            else:
                A[i][i] = Fraction(1)
        return A

    def mul(A, B):
        return [[sum(A[i][k] * B[k][j] for k in range(n)) for j in range(n)] for i in range(n)]

    S1, S2 = atom(0), atom(1)
    return S1, S2, (mul(S1, S2) if order == "12" else mul(S2, S1))


def slow_fair(X, w, steps, closed, order="12"):
    """Point-by-point fairing: move one colour class at a time with its neighbours held."""
    X = [list(map(float, row)) for row in np.atleast_2d(np.asarray(X, float).T).T]
    n = len(X)
    classes = {1: [], 2: [], 3: []}
    for i in range(n):
        if not closed and i in (0, n - 1):
            continue
        if closed and n % 2 == 1 and i == n - 1:
            classes[3].append(i)
        else:
            classes[1 if i % 2 == 0 else 2].append(i)
    seq = [2, 1] if order == "12" else [1, 2]
    if closed and n % 2 == 1:
        seq.append(3)
    for _ in range(steps):
        for c in seq:
            new = {}
            for i in classes[c]:
                a, b = X[(i - 1) % n], X[(i + 1) % n]
                new[i] = [(1 - 2 * w) * X[i][k] + w * (a[k] + b[k]) for k in range(len(X[i]))]
            for i, v in new.items():
                X[i] = v
    return np.array(X)


def turning_angles(P):
    """Turning angle (radians) at every vertex of a closed polygon."""
    e = np.roll(P, -1, axis=0) - P
    e_prev = np.roll(e, 1, axis=0)
    cos = np.einsum("ij,ij->i", e, e_prev) / (
        np.linalg.norm(e, axis=1) * np.linalg.norm(e_prev, axis=1)
    )
    return np.arccos(np.clip(cos, -1, 1))


def sharp_polygon(per_edge=6):
    """A closed star-like polygon with sharp corners (Figure 2), points along its edges."""
    t = np.linspace(0, 2 * np.pi, 6, endpoint=False)
    r = np.where(np.arange(6) % 2 == 0, 1.0, 0.35)
    corners = np.c_[r * np.cos(t), r * np.sin(t)]
    s = np.linspace(0, 1, per_edge, endpoint=False)[:, None]
    nxt = np.roll(corners, -1, axis=0)
    return (corners[:, None, :] * (1 - s) + nxt[:, None, :] * s).reshape(-1, 2)


# ------------------------------------------------------------------------------------------
# Eq. 14-16: the matrices, exactly
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("n", [8, 10, 12])
def test_eq16_exact_rationals(n):
    S1q, S2q, Sq = frac_fairing(n, Fraction(1, 4))
    S1, S2 = C.fairing_matrices(n, 0.25)
    S = C.fairing_matrix(n, 0.25).toarray()
    # omega = 1/4 makes every entry dyadic, so the float matrix must equal the rationals exactly
    assert all(S[i, j] == float(Sq[i][j]) for i in range(n) for j in range(n))
    assert all(S1[i, j] == float(S1q[i][j]) for i in range(n) for j in range(n))
    assert all(S2[i, j] == float(S2q[i][j]) for i in range(n) for j in range(n))
    # Eq. 16 as printed: first row 5/8 1/8 1/16 ... 1/16 1/8, second row 1/4 1/2 1/4
    assert [Sq[0][j] for j in (0, 1, 2, n - 2, n - 1)] == [
        Fraction(5, 8), Fraction(1, 8), Fraction(1, 16), Fraction(1, 16), Fraction(1, 8)
    ]
    assert [Sq[1][j] for j in (0, 1, 2)] == [Fraction(1, 4), Fraction(1, 2), Fraction(1, 4)]
    assert [Sq[n - 1][j] for j in (n - 2, n - 1, 0)] == [Fraction(1, 4), Fraction(1, 2), Fraction(1, 4)]
    assert np.count_nonzero(S) == 5 * n // 2 + 3 * n // 2


@pytest.mark.parametrize("w", [Fraction(1, 8), Fraction(1, 5), Fraction(1, 3), Fraction(7, 16)])
@pytest.mark.parametrize("order", ["12", "21"])
def test_repeating_rows(w, order):
    n = 12
    S = C.fairing_matrix(n, float(w), order=order).toarray()
    five = [w * w, (1 - 2 * w) * w, 1 - 2 * w + 2 * w * w, (1 - 2 * w) * w, w * w]
    three = [w, 1 - 2 * w, w]
    _, _, Sq = frac_fairing(n, w, order)
    long_parity = 0 if order == "12" else 1  # the class that moves last gets the 5-point row
    for i in range(n):
        offs, row = ((-2, -1, 0, 1, 2), five) if i % 2 == long_parity else ((-1, 0, 1), three)
        expect = np.zeros(n)
        for o, v in zip(offs, row):
            expect[(i + o) % n] = float(v)
        np.testing.assert_allclose(S[i], expect, rtol=0, atol=1e-15)
        np.testing.assert_allclose(S[i], [float(v) for v in Sq[i]], rtol=0, atol=1e-15)
    np.testing.assert_allclose(S.sum(axis=1), 1.0, atol=1e-15)


def test_eq14_eq15_factors():
    n, w = 10, 0.3
    S1, S2 = (M.toarray() for M in C.fairing_matrices(n, w))
    assert S1[0, 0] == pytest.approx(1 - 2 * w) and S1[0, 1] == S1[0, n - 1] == w
    assert np.all(S1[1::2] == np.eye(n)[1::2])  # odd rows fixed
    assert np.all(S2[0::2] == np.eye(n)[0::2])  # even rows fixed
    assert S2[n - 1, 0] == S2[n - 1, n - 2] == w and S2[n - 1, n - 1] == pytest.approx(1 - 2 * w)
    np.testing.assert_allclose(C.fairing_matrix(n, w).toarray(), S1 @ S2, atol=1e-15)
    np.testing.assert_allclose(C.fairing_matrix(n, w, order="21").toarray(), S2 @ S1, atol=1e-15)


def test_inverse_closed_form_rows():
    n, w = 12, 0.3
    c = 1 - 2 * w
    Si = C.fairing_inverse(n, w).toarray()
    for i in range(n):
        if i % 2 == 0:
            offs, row = (-1, 0, 1), [-w / c, 1 / c, -w / c]
        else:
            offs, row = (-2, -1, 0, 1, 2), np.array([w * w, -w, c + 2 * w * w, -w, w * w]) / c**2
        expect = np.zeros(n)
        for o, v in zip(offs, row):
            expect[(i + o) % n] = v
        np.testing.assert_allclose(Si[i], expect, rtol=0, atol=1e-14)


# ------------------------------------------------------------------------------------------
# bandedness independent of n
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("n", [8, 10, 16, 64, 1000, 10**6])
def test_banded_inverse_independent_of_n(n):
    for w in (0.25,) if n == 10**6 else (0.1, 0.25, 0.45):
        S = C.fairing_matrix(n, w)
        Si = C.fairing_inverse(n, w)
        assert C.cyclic_bandwidth(S) == 2 and C.cyclic_bandwidth(Si) == 2
        assert S.nnz == Si.nnz == 4 * n
        R = Si @ S - sp.eye_array(n)
        assert abs(R).max() <= 1e-13
        assert abs(S @ Si - sp.eye_array(n)).max() <= 1e-13


@pytest.mark.parametrize("n", [7, 9, 33, 1001, 100001])
def test_odd_closed_third_colour(n):
    classes = C.colour_classes(n, closed=True)
    assert len(classes) == 3 and classes[2][0].tolist() == [n - 1]
    S = C.fairing_matrix(n, 0.25)
    Si = C.fairing_inverse(n, 0.25)
    assert C.cyclic_bandwidth(S) == C.cyclic_bandwidth(Si) == 3  # the same for every odd n
    assert abs(Si @ S - sp.eye_array(n)).max() <= 1e-13
    if n < 2000:  # dense checks on the small sizes only
        S1, S2, S3 = C.fairing_matrices(n, 0.25)
        moved3 = np.flatnonzero((S3 - sp.eye_array(n)).toarray().any(axis=1))
        assert moved3.tolist() == [n - 1]
        np.testing.assert_allclose(S.toarray(), (S3 @ S1 @ S2).toarray(), atol=1e-15)


@pytest.mark.parametrize("closed", [True, False])
def test_colour_classes_are_proper(closed):
    for n in range(3, 26):
        classes = C.colour_classes(n, closed)
        seen = np.concatenate([c[0] for c in classes])
        assert len(set(seen.tolist())) == seen.size  # disjoint
        expected = n if closed else n - 2  # open: the two ends are fixed
        assert seen.size == expected
        for idx, left, right in classes:
            s = set(idx.tolist())
            assert not s & set(left.tolist()) and not s & set(right.tolist())


@pytest.mark.parametrize("n", [8, 9, 64, 10**5 + 1])
def test_open_curve_bandwidth_and_ends(n):
    S = C.fairing_matrix(n, 0.25, closed=False)
    Si = C.fairing_inverse(n, 0.25, closed=False)
    coo = sp.coo_array(S)
    assert np.abs(coo.row - coo.col).max() == 2  # banded without wrap-around
    coo = sp.coo_array(Si)
    assert np.abs(coo.row - coo.col).max() == 2
    assert abs(Si @ S - sp.eye_array(n)).max() <= 1e-13
    for r in (0, n - 1):
        row = S[[r], :].toarray().ravel()
        assert row[r] == 1 and np.count_nonzero(row) == 1


# ------------------------------------------------------------------------------------------
# §3.1-3.2 contrast: the classical operators have no banded inverse
# ------------------------------------------------------------------------------------------


def test_laplacian_and_chasing_matrices():
    n = 9
    K = C.laplacian_operator(n).toarray()
    Sl = C.laplacian_smoothing_matrix(n).toarray()
    Sc = C.chasing_game_matrix(n).toarray()
    np.testing.assert_array_equal(K, np.eye(n) - Sl)
    np.testing.assert_array_equal(K, K.T)
    np.testing.assert_array_equal(K @ np.ones(n), 0)
    assert K[0, 0] == 1 and K[0, 1] == K[0, n - 1] == -0.5  # Eq. 5
    assert np.all(np.diag(Sl) == 0) and Sl[0, n - 1] == Sl[n - 1, 0] == 0.5  # Eq. 6
    assert Sc[n - 1, 0] == 0.5 and Sc[0, 0] == Sc[0, 1] == 0.5  # Eq. 7
    for M in (Sl, Sc):
        np.testing.assert_array_equal(M.sum(axis=1), 1)
    Ko = C.laplacian_operator(n, closed=False).toarray()
    assert not Ko[0].any() and not Ko[-1].any()
    Sco = C.chasing_game_matrix(n, closed=False).toarray()
    assert Sco[n - 1, 0] == 0 and Sco[n - 1, n - 1] == 1
    inv = np.linalg.inv(Sco)  # §3.2: upper triangular and full — no local mask
    assert np.allclose(np.tril(inv, -1), 0)
    assert np.all(np.abs(np.triu(inv)[np.triu_indices(n)]) > 1e-12)


def test_laplacian_one_entry_removed_is_not_banded():
    # n = 64 (divisible by 4): S_l has a 2-D null space (eigenvalues cos(2πk/n) vanish at
    # k = n/4, 3n/4), so removing one entry leaves it singular — the §3.1 remark needs 4 ∤ n.
    Sl = C.laplacian_smoothing_matrix(64).toarray()
    assert np.linalg.matrix_rank(Sl) == 62
    T = Sl.copy()
    T[0, 63] = 0
    assert np.linalg.matrix_rank(T) < 64
    for n in (62, 63, 65, 66):
        T = C.laplacian_smoothing_matrix(n).toarray()
        T[0, n - 1] = 0
        inv = np.linalg.inv(T)
        fill = np.mean(np.abs(inv) > 1e-12)
        assert C.cyclic_bandwidth(inv, 1e-12) == n // 2  # non-zeros at the largest distance
        assert fill > 1 / 3  # a constant fraction: O(n²) non-zeros
    # the anchored Laplacian (differential coordinates, §2) has a ~98% full inverse at n = 64
    K = C.laplacian_operator(64).toarray()
    K[0] = 0
    K[0, 0] = 1
    assert np.mean(np.abs(np.linalg.inv(K)) > 1e-12) > 0.9
    # ... while the paper's S has 4 non-zeros per row in its inverse at every n
    Si = C.fairing_inverse(64).toarray()
    assert np.count_nonzero(Si) == 4 * 64


# ------------------------------------------------------------------------------------------
# §3.3 Raghavan's conditions
# ------------------------------------------------------------------------------------------


def test_block_factors_layout():
    a = np.array([[1.0, 2.0], [3.0, 4.0]])
    b = np.array([[5.0, 6.0], [7.0, 8.0]])
    F1, F2 = (M.toarray() for M in C.block_diagonal_factors(a, b, 6))
    np.testing.assert_array_equal(F1[2:4, 2:4], a)
    np.testing.assert_array_equal(F2[1:3, 1:3], b)
    assert (F2[0, 0], F2[0, 5], F2[5, 0], F2[5, 5]) == (8, 7, 6, 5)  # as printed in §3.3
    R = np.outer(a[:, 0], b[1])
    Rp = np.outer(a[:, 1], b[0])
    np.testing.assert_array_equal(F1 @ F2, C.block_bidiagonal(R, Rp, 6).toarray())


def test_corner_cutting_atoms():
    F1, F2 = (M.toarray() for M in C.corner_cutting_atoms(8))
    assert F1[0, 0] == F1[0, 1] == 0.5 and F1[1, 1] == 1 and np.count_nonzero(F1[1]) == 1
    assert F2[1, 1] == F2[1, 2] == 0.5 and F2[7, 7] == F2[7, 0] == 0.5 and F2[0, 0] == 1
    assert C.has_banded_inverse(C.CORNER_CUTTING_BLOCK, C.CORNER_CUTTING_BLOCK)
    inv = np.array([[2.0, -1.0], [0.0, 1.0]])
    G1, G2 = (M.toarray() for M in C.block_diagonal_factors(inv, inv, 8))
    np.testing.assert_array_equal(F1 @ G1, np.eye(8))
    np.testing.assert_array_equal(F2 @ G2, np.eye(8))


def test_raghavan_satisfied_gives_banded_inverse():
    rng = np.random.default_rng(7)
    for _ in range(20):
        a, b = rng.standard_normal((2, 2, 2))
        assert C.has_banded_inverse(a, b)
        widths = set()
        for n in (16, 32, 64):
            F1, F2 = C.block_diagonal_factors(a, b, n)
            M = (F1 @ F2).toarray()
            inv = np.linalg.inv(M)
            widths.add(C.cyclic_bandwidth(inv, 1e-9 * np.abs(inv).max()))
            G1, G2 = C.block_diagonal_factors(np.linalg.inv(a), np.linalg.inv(b), n)
            np.testing.assert_allclose((G2 @ G1).toarray(), inv, atol=1e-8 * np.abs(inv).max())
        assert len(widths) == 1 and widths.pop() <= 2


def test_raghavan_violated_gives_dense_or_no_inverse():
    rng = np.random.default_rng(3)
    n = 16
    for _ in range(10):
        R, Rp = rng.standard_normal((2, 2, 2))  # generic: rank 2
        with pytest.raises(ParameterError, match="rank"):
            C.factor_block_bidiagonal(R, Rp)
        inv = np.linalg.inv(C.block_bidiagonal(R, Rp, n).toarray())
        big = np.abs(inv) > 1e-10 * np.abs(inv).max()
        assert C.cyclic_bandwidth(inv, 1e-10 * np.abs(inv).max()) == n // 2
        assert big.mean() > 0.8
    # rank-1 R, R' factor and then invert bandedly
    for _ in range(10):
        u, v, u2, v2 = rng.standard_normal((4, 2))
        R, Rp = np.outer(u, v), np.outer(u2, v2)
        a, b = C.factor_block_bidiagonal(R, Rp)
        F1, F2 = C.block_diagonal_factors(a, b, n)
        np.testing.assert_allclose((F1 @ F2).toarray(), C.block_bidiagonal(R, Rp, n).toarray(), atol=1e-12)
    # singular blocks: condition fails and F1 F2 has no inverse at all
    a = np.array([[1.0, 2.0], [2.0, 4.0]])
    b = rng.standard_normal((2, 2))
    assert not C.has_banded_inverse(a, b)
    F1, F2 = C.block_diagonal_factors(a, b, n)
    assert np.linalg.matrix_rank((F1 @ F2).toarray()) < n
    with pytest.raises(ParameterError, match="det"):
        C.factor_block_bidiagonal(np.outer([1.0, 2.0], [1.0, 0.0]), np.outer([2.0, 4.0], [0.0, 1.0]))


# ------------------------------------------------------------------------------------------
# fair / unfair
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("closed", [True, False])
@pytest.mark.parametrize("order", ["12", "21"])
def test_fair_equals_matrix_and_reference(closed, order):
    rng = np.random.default_rng(11)
    for n in range(3, 15):
        for w in (0.1, 0.25, 0.4):
            X = rng.uniform(-1, 1, (n, 3))
            Y = C.fair(X, w, 1, closed, order)
            S = C.fairing_matrix(n, w, closed, order)
            assert np.abs(Y - S @ X).max() <= 1e-15
            assert np.abs(C.fair(X, w, 3, closed, order) - slow_fair(X, w, 3, closed, order)).max() <= 1e-15
            Si = C.fairing_inverse(n, w, closed, order)
            Z = C.unfair(X, w, 1, closed, order)
            assert np.abs(Z - Si @ X).max() <= 1e-15 * abs(Si).max() * 4


def test_fair_1d_and_does_not_modify_input():
    rng = np.random.default_rng(0)
    x = rng.standard_normal(20)
    x0 = x.copy()
    y = C.fair(x, iterations=2)
    assert y.shape == (20,)
    np.testing.assert_array_equal(x, x0)
    np.testing.assert_allclose(y, C.fair(x[:, None], iterations=2)[:, 0], atol=0)
    X = rng.standard_normal((21, 3))
    X0 = X.copy()
    for f in (C.fair, C.unfair):
        out = f(X, iterations=0)
        assert out is not X and np.shares_memory(out, X) is False
        f(X, iterations=3)
    C.subdivide(X, levels=0)[0, 0] = 99.0
    np.testing.assert_array_equal(X, X0)


@pytest.mark.parametrize("w", [0.05, 0.1, 0.25, 0.3, 0.4, 0.45])
def test_round_trip_many_steps(w):
    """unfair(fair(x)) = x. Exact in exact arithmetic; in floating point the error is bounded
    by eps·cond(S^k) (the inverse undoes damping), which stays tiny for moderate k and grows
    geometrically with k — the local inverse is banded, not well conditioned."""
    rng = np.random.default_rng(5)
    n = 64
    X = rng.standard_normal((n, 3))
    S = C.fairing_matrix(n, w).toarray()
    for steps in (1, 2, 5, 10, 20):
        with warnings.catch_warnings(record=True) as rec:
            warnings.simplefilter("always")
            Y = C.unfair(C.fair(X, w, steps), w, steps)
        err = np.abs(Y - X).max() / np.abs(X).max()
        # never a silent miss: past 1e-9 the inverse has said so (mr.ConditioningWarning)
        assert err <= 1e-9 or any(issubclass(r.category, mr.ConditioningWarning) for r in rec)
        cond = np.linalg.cond(np.linalg.matrix_power(S, steps), p=np.inf)
        if cond > 1e15:
            break
        assert err <= 2 * EPS * cond
        if cond < 1e3:
            assert err <= 1e-12
    # the 1e-12 regime in numbers: ω = 1/4 for 8 steps, ω = 0.1 for 20 steps, ω = 0.4 for 3 steps
    for w2, k in ((0.25, 8), (0.1, 20), (0.4, 3)):
        Y = C.unfair(C.fair(X, w2, k), w2, k)
        assert np.abs(Y - X).max() / np.abs(X).max() <= 1e-12


@pytest.mark.parametrize("n", [3, 4, 5, 7, 100, 101])
@pytest.mark.parametrize("closed", [True, False])
def test_round_trip_shapes(n, closed):
    rng = np.random.default_rng(n)
    for d in (1, 2, 3, 5):
        X = rng.standard_normal((n, d))
        for order in ("12", "21"):
            Y = C.unfair(C.fair(X, 0.2, 4, closed, order), 0.2, 4, closed, order)
            assert np.abs(Y - X).max() <= 1e-12 * np.abs(X).max()


def test_curve_fairing_object():
    rng = np.random.default_rng(2)
    X = rng.standard_normal((50, 3))
    F = C.CurveFairing(50, 0.3, closed=True)
    np.testing.assert_allclose(F.apply(X, 3), C.fair(X, 0.3, 3), atol=1e-14)
    np.testing.assert_allclose(F.inverse(X, 2), C.unfair(X, 0.3, 2), atol=1e-13)
    assert abs(F.inverse_matrix() @ F.matrix() - sp.eye_array(50)).max() < 1e-13
    with pytest.raises(MeshError, match="n = 50"):
        F.apply(X[:40])


def _conditioning_warnings(call):
    """(result, [ConditioningWarning records]) of ``call()``, every warning recorded."""
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        out = call()
    return out, [r for r in rec if issubclass(r.category, mr.ConditioningWarning)]


def test_every_curve_inverse_warns_like_unfair():
    """unfair_grid and CurveFairing.inverse warn by the same rule as unfair (one check,
    mr.conditioning.check_round_trip), at the caller's line; the forward passes never warn."""
    G = np.random.default_rng(0).random((33, 33))
    Y, rec = _conditioning_warnings(lambda: C.fair_grid(G, 0.25, 15))
    assert rec == []
    R, rec = _conditioning_warnings(lambda: C.unfair_grid(Y, 0.25, 15))
    assert np.abs(R - G).max() / np.abs(G).max() > 1e-3  # the tester's case: far from exact
    assert len(rec) == 1 and str(rec[0].message).startswith("unfair_grid:")
    assert "classes per axis [2, 2]" in str(rec[0].message) and rec[0].filename == __file__
    x = np.random.default_rng(1).standard_normal((64, 3))
    cf = C.CurveFairing(64, 0.25)
    y, rec = _conditioning_warnings(lambda: cf.apply(x, 25))
    assert rec == []
    back, rec = _conditioning_warnings(lambda: cf.inverse(y, 25))
    assert np.abs(back - x).max() / np.abs(x).max() > 1e-6
    assert len(rec) == 1 and str(rec[0].message).startswith("CurveFairing.inverse:")
    assert rec[0].filename == __file__
    # the same operator as unfair, so the same estimate (the text after the operation's name)
    _, ref = _conditioning_warnings(lambda: C.unfair(y, 0.25, 25))
    assert str(rec[0].message).split(":", 1)[1] == str(ref[0].message).split(":", 1)[1]


@pytest.mark.parametrize("interpolating", [True, False])
@pytest.mark.parametrize("shape", [(33, 33), (16, 21), (9, 12)])
def test_grid_inverse_never_misses_silently_and_is_quiet_when_exact(shape, interpolating):
    G = np.random.default_rng(7).standard_normal(shape)
    for w in (0.1, 0.25, 0.4):
        for it in (1, 2, 3, 5, 8, 12):
            R, rec = _conditioning_warnings(
                lambda: C.unfair_grid(C.fair_grid(G, w, it, interpolating), w, it, interpolating))
            err = np.abs(R - G).max() / np.abs(G).max()
            assert err <= 1e-9 or rec, (w, it, err)
            assert len(rec) <= 1
    # well conditioned: no warning at all (warnings are errors here)
    with warnings.catch_warnings():
        warnings.simplefilter("error", mr.ConditioningWarning)
        R = C.unfair_grid(C.fair_grid(G, 0.25, 2, interpolating), 0.25, 2, interpolating)
        assert np.abs(R - G).max() <= 1e-12 * np.abs(G).max()
        cf = C.CurveFairing(shape[0], 0.25, closed=not interpolating)
        X = np.random.default_rng(2).standard_normal((shape[0], 2))
        assert np.abs(cf.inverse(cf.apply(X, 3), 3) - X).max() <= 1e-12 * np.abs(X).max()


def test_curve_fairing_inverse_never_misses_silently():
    x = np.random.default_rng(3).standard_normal((65, 2))
    for closed in (True, False):
        for w in (0.25, 0.4):
            cf = C.CurveFairing(65, w, closed=closed)
            for it in (1, 5, 10, 20):
                back, rec = _conditioning_warnings(lambda: cf.inverse(cf.apply(x, it), it))
                err = np.abs(back - x).max() / np.abs(x).max()
                assert err <= 1e-9 or rec, (closed, w, it, err)


# ------------------------------------------------------------------------------------------
# errors
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("bad", [0.5, -0.01, 0.6, 1.0, float("nan"), float("inf"), "0.25", True, None])
def test_bad_omega(bad):
    X = np.zeros((8, 2))
    for call in (
        lambda: C.fair(X, bad),
        lambda: C.unfair(X, bad),
        lambda: C.fairing_matrix(8, bad),
        lambda: C.fairing_inverse(8, bad),
        lambda: C.fairing_matrices(8, bad),
        lambda: C.fair_grid(np.zeros((5, 5)), bad),
        lambda: C.subdivide(X, omega=bad),
    ):
        with pytest.raises(ParameterError, match="omega"):
            call()


def test_omega_half_message_says_singular():
    with pytest.raises(ParameterError, match="singular"):
        C.fair(np.zeros((8, 3)), 0.5)


def test_bad_parameters():
    X = np.zeros((8, 3))
    with pytest.raises(ParameterError, match="iterations"):
        C.fair(X, iterations=-1)
    with pytest.raises(ParameterError, match="iterations"):
        C.unfair(X, iterations=1.5)
    with pytest.raises(ParameterError, match="order"):
        C.fair(X, order="13")
    with pytest.raises(ParameterError, match="averaging"):
        C.subdivide(X, averaging="loop")
    with pytest.raises(ParameterError, match="levels"):
        C.subdivide(X, levels=-1)
    with pytest.raises(ParameterError, match="closed"):
        C.fair(X, closed="yes")
    with pytest.raises(ParameterError, match="2×2"):
        C.block_diagonal_factors(np.eye(3), np.eye(2), 8)
    with pytest.raises(MeshError, match="even"):
        C.block_diagonal_factors(np.eye(2), np.eye(2), 7)


def test_bad_points():
    with pytest.raises(MeshError, match="2 points"):
        C.fair(np.zeros((2, 3)))
    with pytest.raises(MeshError, match="too few"):
        C.fairing_matrix(2)
    with pytest.raises(MeshError, match="too few"):
        C.subdivision_matrix(1)
    X = np.zeros((10, 3))
    X[5, 1] = np.nan
    with pytest.raises(MeshError, match=r"point 5 has a non-finite"):
        C.fair(X)
    X[5, 1] = np.inf
    with pytest.raises(MeshError, match="non-finite"):
        C.energy(X)
    for bad in (np.zeros((4, 3, 2)), np.float64(1.0), np.zeros((5, 0)), "abc", [[1, 2], [3]],
                np.zeros((6, 2), dtype=complex), np.array(["a"] * 6)):
        with pytest.raises(MeshError):
            C.fair(bad)
    with pytest.raises(MeshError, match="too small"):
        C.fair_grid(np.zeros((2, 5)))
    with pytest.raises(MeshError, match="shape"):
        C.fair_grid(np.zeros((5, 5, 3, 1)))
    G = np.zeros((5, 6))
    G[2, 3] = np.nan
    with pytest.raises(MeshError, match=r"grid\[2, 3\]"):
        C.unfair_grid(G)


def test_errors_are_value_errors():
    with pytest.raises(ValueError):
        C.fair(np.zeros((8, 3)), 0.7)


# ------------------------------------------------------------------------------------------
# energy decreases on real curves
# ------------------------------------------------------------------------------------------


def test_energy_decreases_sharp_polygon():
    P = sharp_polygon()  # Figure 2's kind of curve
    for w in (0.1, 0.25, 0.4):
        energies = [C.energy(C.fair(P, w, k)) for k in range(8)]
        assert all(b < a for a, b in zip(energies, energies[1:]))
    # the chasing game (Figure 2) also smooths it
    Sc = C.chasing_game_matrix(len(P))
    e = [C.energy(P), C.energy(Sc @ P), C.energy(Sc @ (Sc @ P))]
    assert e[0] > e[1] > e[2]
    # energy of a straight open line is zero and stays zero (S reproduces linear functions)
    L = np.c_[np.linspace(0, 1, 11), np.linspace(0, 2, 11)]
    assert C.energy(L, closed=False) < 1e-28
    np.testing.assert_allclose(C.fair(L, 0.3, 5, closed=False), L, atol=1e-15)


def bunny_outline():
    import pyvista as pv

    from mr import datasets

    mesh = pv.read(str(datasets.scan_path("bunny")))  # a required dependency: fail, never skip
    cut = mesh.slice(normal="z", origin=mesh.center).strip(join=True, max_length=10**6)
    lines = cut.lines
    loops, i = [], 0
    while i < len(lines):  # a handful of cells
        k = lines[i]
        loops.append(lines[i + 1 : i + 1 + k])
        i += k + 1
    loop = max(loops, key=len)
    assert loop[0] == loop[-1], "the planar cross-section should be a closed loop"
    return np.asarray(cut.points)[loop[:-1]].astype(float)


def test_energy_decreases_bunny_cross_section():
    P = bunny_outline()
    assert len(P) > 500
    energies = [C.energy(C.fair(P, 0.25, k)) for k in range(10)]
    assert all(b < a for a, b in zip(energies, energies[1:]))
    assert energies[-1] < 0.2 * energies[0]
    for steps in (1, 5):
        Y = C.unfair(C.fair(P, 0.25, steps), 0.25, steps)
        assert np.abs(Y - P).max() <= 1e-12 * np.abs(P).max()
    # the slice lies in a plane z = const, and fairing keeps it there (rows of S sum to 1)
    np.testing.assert_allclose(C.fair(P, 0.25, 3)[:, 2], P[0, 2], atol=1e-15)


# ------------------------------------------------------------------------------------------
# tensor-product surfaces (§4.3, Figure 9)
# ------------------------------------------------------------------------------------------


def grid_energy(G):
    G = G.reshape(G.shape[0], G.shape[1], -1)
    du = G[:-2] - 2 * G[1:-1] + G[2:]
    dv = G[:, :-2] - 2 * G[:, 1:-1] + G[:, 2:]
    return float((du**2).sum() + (dv**2).sum())


def test_fair_grid_terrain():
    rng = np.random.default_rng(9)
    T = rng.standard_normal((53, 53))  # Figure 9's 53 × 53 coarse terrain (random heights)
    T1 = C.fair_grid(T, 0.25, 1)
    T2 = C.fair_grid(T, 0.25, 2)
    assert grid_energy(T2) < grid_energy(T1) < grid_energy(T)
    for Tk in (T1, T2):  # interpolating: the whole boundary stays
        np.testing.assert_array_equal(Tk[[0, -1]], T[[0, -1]])
        np.testing.assert_array_equal(Tk[:, [0, -1]], T[:, [0, -1]])
    np.testing.assert_allclose(C.unfair_grid(T2, 0.25, 2), T, atol=1e-12)
    # reference: open-curve fairing of interior columns (u), then of interior rows (v)
    R = T.copy()
    for j in range(1, 52):
        R[:, j] = C.fair(R[:, j], 0.25, 1, closed=False)
    for i in range(1, 52):
        R[i, :] = C.fair(R[i, :], 0.25, 1, closed=False)
    np.testing.assert_allclose(T1, R, atol=1e-15)


def test_fair_grid_points_and_periodic():
    rng = np.random.default_rng(4)
    G = rng.standard_normal((12, 9, 3))
    for interp in (True, False):
        F = C.fair_grid(G, 0.3, 3, interpolating=interp)
        assert F.shape == G.shape
        np.testing.assert_allclose(C.unfair_grid(F, 0.3, 3, interpolating=interp), G, atol=1e-12)
    # periodic: S along u and along v, i.e. Su G Svᵀ for each coordinate
    Su = C.fairing_matrix(12, 0.3).toarray()
    Sv = C.fairing_matrix(9, 0.3).toarray()
    F = C.fair_grid(G, 0.3, 1, interpolating=False)
    np.testing.assert_allclose(F, np.einsum("ia,abk,jb->ijk", Su, G, Sv), atol=1e-14)
    # each coordinate is faired independently: (nu, nv, 3) equals three height fields
    for k in range(3):
        np.testing.assert_allclose(F[..., k], C.fair_grid(G[..., k], 0.3, 1, interpolating=False), atol=0)


# ------------------------------------------------------------------------------------------
# subdivision (§5.2, Appendix A, Figures 8 and 14)
# ------------------------------------------------------------------------------------------


def test_appendix_a_masks():
    n = 8
    P = C.subdivision_matrix(n, iterations=1, averaging="fairing", omega=0.25).toarray()
    assert P.shape == (2 * n, n)
    for i in range(n):
        even = {(i - 1) % n: 3 / 16, i: 3 / 4, (i + 1) % n: 1 / 16}
        odd = {i: 3 / 4, (i + 1) % n: 1 / 4}
        for r, mask in ((2 * i, even), (2 * i + 1, odd)):
            expect = np.zeros(n)
            for j, v in mask.items():
                expect[j] = v
            np.testing.assert_array_equal(P[r], expect)  # exact dyadic rationals, Eq. 20
    # columns: the Laurent coefficients of Eq. 21, p = {1/16, 1/4, 3/4, 3/4, 3/16}
    for j in range(n):
        col = P[:, j]
        rows = [(2 * j + o) % (2 * n) for o in (-2, -1, 0, 1, 2)]
        np.testing.assert_array_equal(col[rows], [1 / 16, 1 / 4, 3 / 4, 3 / 4, 3 / 16])
        assert np.count_nonzero(col) == 5
    # affine: even and odd masks each sum to 1
    np.testing.assert_array_equal(P.sum(axis=1), 1)


@pytest.mark.parametrize("k", range(0, 7))
def test_chasing_gives_bspline_masks(k):
    n = 12
    P = C.subdivision_matrix(n, iterations=k, averaging="chasing").toarray()
    pascal = np.array([comb(k + 1, j) for j in range(k + 2)]) / 2**k
    for j in range(n):
        col = P[:, j]
        rows = [(2 * j - k + t) % (2 * n) for t in range(k + 2)]  # shifted by k/2 fine steps
        np.testing.assert_array_equal(col[rows], pascal)
        assert np.count_nonzero(col) == k + 2
    np.testing.assert_allclose(P.sum(axis=1), 1, atol=1e-15)


@pytest.mark.parametrize("closed", [True, False])
@pytest.mark.parametrize("averaging", ["fairing", "chasing"])
def test_subdivide_equals_matrix(closed, averaging):
    rng = np.random.default_rng(8)
    X = rng.uniform(-1, 1, (7, 3))
    for steps in (0, 1, 2, 3):
        for order in ("12", "21"):
            Y = X
            for _ in range(3):
                Y = C.subdivision_matrix(len(Y), steps, averaging, 0.3, closed, order) @ Y
            Z = C.subdivide(X, 3, steps, averaging, 0.3, closed, order)
            assert Z.shape == (56, 3)
            np.testing.assert_allclose(Z, Y, atol=1e-14)
    if not closed and averaging == "fairing":  # open fairing schemes interpolate both ends
        Z = C.subdivide(X, 2, 3, averaging, 0.3, closed)
        np.testing.assert_array_equal(Z[[0, -1]], X[[0, -1]])
    if not closed and averaging == "chasing":
        Z = C.subdivide(X, 2, 3, averaging, 0.3, closed)
        np.testing.assert_array_equal(Z[-1], X[-1])


def test_figure8_square():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    fine = C.subdivide(square, levels=3, iterations=3)  # Figure 8: duplication + three S, 3 levels
    assert fine.shape == (32, 2)
    assert turning_angles(fine).max() < 0.5 * turning_angles(square).max()
    # the largest turning angle decreases level by level
    maxima = [turning_angles(C.subdivide(square, levels=k, iterations=3)).max() for k in range(1, 6)]
    assert all(b < a for a, b in zip(maxima, maxima[1:]))


def test_figure14_local_effect():
    rng = np.random.default_rng(1)
    X = rng.standard_normal((10, 2))
    base = C.subdivide(X, levels=1, iterations=1)
    j = 4
    Xp = X.copy()
    Xp[j] += [0.3, -0.2]
    changed = np.flatnonzero(np.abs(C.subdivide(Xp, levels=1, iterations=1) - base).max(axis=1) > 0)
    assert changed.tolist() == list(range(2 * j - 2, 2 * j + 3))  # the 5-row column support
    # corner cutting (App. A, de Boor): odd fine points 3/4 x_i + 1/4 x_{i+1} lie on the old
    # edges, even ones inside the old corner, and the corners get flatter
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    fine = C.subdivide(square, 1, 1)
    a, b = square, np.roll(square, -1, axis=0)
    np.testing.assert_allclose(fine[1::2], 0.75 * a + 0.25 * b, atol=1e-15)
    assert np.all((fine > 0) & (fine < 1) | np.isin(fine, [0.0, 1.0]))
    assert turning_angles(fine).max() < np.pi / 2
