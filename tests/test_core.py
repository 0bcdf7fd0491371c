"""The shared helpers of mr/_core: row gathers and scatters, CSR row slices and set helpers,
and the mesh's vertex pass (incidence and first neighbours) against plain numpy references."""

import numpy as np
import pytest
import scipy.sparse as sp

import mr
from mr._core.rows import put_rows, take_rows
from mr._core import sparse
from mr._core.sparse import CsrRows, RowSet, csr_times, row_slices, segment_positions, slice_indices


@pytest.mark.parametrize("k", [0, 1, 7, 500])
def test_take_and_put_rows_equal_fancy_indexing(k):
    rng = np.random.default_rng(k)
    A = rng.normal(size=(1000, 3))
    rows = rng.choice(1000, k, replace=False)
    np.testing.assert_array_equal(take_rows(A, rows), A[rows])
    V = rng.normal(size=(k, 3))
    B, C = A.copy(), A.copy()
    put_rows(B, rows, V)
    C[rows] = V
    np.testing.assert_array_equal(B, C)


def test_put_rows_falls_back_where_a_row_view_is_impossible():
    rng = np.random.default_rng(1)
    base = rng.normal(size=(50, 6))
    for A, V in ((base[:, ::2], rng.normal(size=(4, 3))),             # strided target
                 (np.zeros((50, 3), np.float32), rng.normal(size=(4, 3))),  # other dtype (VTK float32)
                 (np.zeros((50, 3)), 2.5)):                              # broadcast value
        ref = A.copy()
        rows = np.array([3, 9, 0, 49])
        ref[rows] = V
        put_rows(A, rows, V)
        np.testing.assert_array_equal(A, ref)


@pytest.mark.parametrize("k", [0, 1, 3, 5999, 18000])
def test_row_slices_and_slice_indices_equal_scipy(k):
    M = sp.random_array((24000, 500), density=0.01, format="csr", rng=2)
    M.indices = M.indices.astype(np.int32)
    M.indptr = M.indptr.astype(np.int32)
    rows = np.sort(np.random.default_rng(k).choice(M.shape[0], k, replace=False))
    ref = M[rows]
    got = row_slices(M, rows)
    assert got.shape == ref.shape
    for a, b in ((got.indptr, ref.indptr), (got.indices, ref.indices), (got.data, ref.data)):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(slice_indices(M, rows), ref.indices)
    X = np.random.default_rng(3).normal(size=(500, 3))
    np.testing.assert_array_equal(got @ X, (M @ X)[rows])  # the same bits as the full product


def test_row_slices_unsorted_repeated_and_bad_rows():
    M = sp.random_array((50, 20), density=0.2, format="csr", rng=4)
    M.indices = M.indices.astype(np.int32)
    M.indptr = M.indptr.astype(np.int32)
    rows = np.array([7, 3, 7, 49, 0])
    got = row_slices(M, rows).tocsr()
    np.testing.assert_array_equal(got.toarray(), M[rows].toarray())
    for bad in ([50], [-1], [3, 60]):
        with pytest.raises(IndexError, match="row ids"):
            row_slices(M, np.array(bad))
    B = sp.csr_array((np.ones(M.nnz, bool), M.indices, M.indptr), shape=M.shape)  # (bool data: the incidences)
    np.testing.assert_array_equal(row_slices(B, rows).tocsr().toarray(), B[rows].toarray())


def test_scipys_kernel_is_found():
    # without it every small product takes scipy's public path: the same numbers, about a
    # quarter slower per editor edit
    assert sparse._csr_matvecs is not None and sparse._csr_row_index is not None


@pytest.mark.parametrize("index", [np.int32, np.int64])
def test_csr_times_gives_scipys_bits_for_every_operand(index):
    rng = np.random.default_rng(5)
    M = sp.random_array((400, 90), density=0.05, format="csr", rng=rng)
    M.indptr, M.indices = M.indptr.astype(index), M.indices.astype(index)
    X = rng.standard_normal((90, 3))
    args = (M.indptr, M.indices, M.data, M.shape)
    for Y in (X, np.asfortranarray(X), X[:, 1], X[:, :1], X.astype(np.float32), X.astype(np.int64)):
        ref = M @ Y
        got = csr_times(*args, Y)
        assert got.dtype == ref.dtype and np.array_equal(got, ref)
    out = np.full((400, 3), np.nan)
    assert csr_times(*args, X, out) is out and np.array_equal(out, M @ X)  # the kernel adds into a cleared out
    strided = np.full((400, 6), np.nan)[:, ::2]
    csr_times(*args, X, strided)
    assert np.array_equal(strided, M @ X)
    mixed = (M.indptr.astype(np.int64), M.indices.astype(np.int32), M.data, M.shape)
    assert np.array_equal(csr_times(*mixed, X), M @ X)
    assert np.array_equal(CsrRows(*args) @ X, M @ X) and CsrRows(*args).nnz == M.nnz
    assert (CsrRows(*args).tocsr() != M).nnz == 0
    with pytest.raises(ValueError, match="dimension mismatch"):
        csr_times(*args, X[:-1])
    with pytest.raises(ValueError, match="output of shape"):
        csr_times(*args, X, np.zeros((399, 3)))


def test_csr_times_refuses_arrays_the_kernel_would_read_out_of_bounds():
    # (the kernel reads its arrays unchecked: these crashed or read garbage before the checks)
    M = sp.random_array((200, 50), density=0.2, format="csr", rng=6)
    X = np.ones((50, 3))
    far = M.indptr.copy()
    far[-1] = 10**9
    for args in ((M.indptr[:11].copy(), M.indices, M.data), (M.indptr, M.indices, M.data[:5].copy()),
                 (far, M.indices, M.data), (M.indptr + 1, M.indices, M.data)):
        with pytest.raises(ValueError, match="not a CSR matrix"):
            csr_times(*args, M.shape, X)


def test_products_into_an_overlapping_output_and_of_other_operands_are_scipys():
    from mr._core import parallel

    rng = np.random.default_rng(7)
    M = sp.random_array((60, 60), density=0.1, format="csr", rng=rng)
    X = rng.standard_normal((60, 2))
    for f in (lambda Y: csr_times(M.indptr, M.indices, M.data, M.shape, Y, Y), lambda Y: parallel.product(M, Y, out=Y)):
        Y = X.copy()
        f(Y)
        assert np.array_equal(Y, M @ X)
    v = sp.csr_array(np.arange(5.0))  # a 1-D sparse array: scipy's own product
    assert np.array_equal(parallel.product(v, np.ones((5, 2))), v @ np.ones((5, 2)))


def test_segment_positions_and_rowset_against_references():
    rng = np.random.default_rng(4)
    lens = rng.integers(0, 5, 300)
    ptr = np.concatenate([[0], np.cumsum(lens)]).astype(np.int32)
    rows = rng.choice(300, 40, replace=False)
    ref = np.concatenate([np.arange(ptr[r], ptr[r + 1]) for r in rows])
    np.testing.assert_array_equal(segment_positions(ptr, rows), ref)
    assert segment_positions(ptr, np.zeros(0, np.int64)).size == 0
    s = RowSet(1000)
    for size in (0, 10, 5000):  # the sort path and the byte-mask path
        cand = rng.integers(0, 1000, size)
        np.testing.assert_array_equal(s.unique(cand), np.unique(cand))


def test_vertex_pass_matches_the_definitions_on_polygons_and_isolated_vertices():
    quads = mr.catmull_clark(mr.shapes.torus(5, 4))
    mixed = mr.shapes.mixed_patch()
    iso = mr.Mesh(np.vstack([mixed.vertices, [[9.0, 9.0, 9.0]]]), mixed.face_list())  # vertex 10 isolated
    for m in (quads, mixed, iso):
        a = m.face_indices
        first = np.full(m.n_vertices, a.size, np.int64)
        np.minimum.at(first, a, np.arange(a.size))
        has = first < a.size
        ref_nb = np.arange(m.n_vertices)
        ref_nb[has] = a[m.next_corner[first[has]]]
        np.testing.assert_array_equal(m.first_neighbour, ref_nb)
        ref_vf = sp.csr_array((np.ones(a.size), (a, m.corner_face)), shape=(m.n_vertices, m.n_faces))
        VF = m.vertex_face_incidence
        assert VF.has_sorted_indices and np.all(VF.data == 1.0)
        assert (VF != ref_vf).nnz == 0


def test_group_rows_is_a_stable_argsort():
    from mr._core.sparse import group_rows

    keys = np.random.default_rng(3).integers(0, 50, 1000)
    g = group_rows(keys, 60)
    assert np.array_equal(g.indices, np.argsort(keys, kind="stable"))
    assert np.array_equal(g.indptr, np.r_[0, np.cumsum(np.bincount(keys, minlength=60))])


def test_parameter_errors_show_numpy_scalars_as_plain_numbers():
    from mr._core.validation import check_choice, check_int, check_real

    for check, value, shown in ((lambda v: check_int(v, "level"), np.int64(-1), "got -1"),
                                (lambda v: check_real(v, "omega", low=0.0), np.float64("nan"), "got nan"),
                                (lambda v: check_choice(v, "method", ("a",)), np.str_("b"), "got 'b'")):
        with pytest.raises(mr.ParameterError) as err:
            check(value)
        assert str(err.value).endswith(shown) and "np." not in str(err.value)


def test_products_add_into_their_output():
    from mr._core.parallel import product

    rng = np.random.default_rng(5)
    for shape, X in (((300_000, 1000), rng.standard_normal((1000, 3))),   # split over the threads
                     ((40, 10), rng.standard_normal((10, 3))),             # one kernel call
                     ((40, 10), rng.standard_normal(10).astype(np.float32))):  # the public product
        M = sp.random_array(shape, density=0.004 if shape[0] > 1000 else 0.3, format="csr", rng=1)
        start = rng.standard_normal((shape[0],) + X.shape[1:])
        got = product(M, X, out=start.copy(), add=True)
        np.testing.assert_allclose(got, start + M @ X, rtol=1e-12, atol=1e-12)
    with pytest.raises(ValueError, match="needs an out"):
        product(M, X, add=True)
