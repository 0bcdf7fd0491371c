"""Whole-mesh passes on several threads give the serial bits (mr._core.parallel)."""

import numpy as np
import pytest
import scipy.sparse as sp

import mr
from mr._core import parallel
from mr.editor import editor as editor_module
from mr.geometry import VertexNormals, frame_coordinates, frame_vectors


@pytest.fixture
def small_split(monkeypatch):
    """Split even small inputs, so that meshes made in code take the threaded paths."""
    monkeypatch.setattr(parallel, "PARALLEL_ROWS", 16)
    monkeypatch.setattr(parallel, "PARALLEL_NNZ", 50)
    monkeypatch.setattr(editor_module, "PLAN_AHEAD_ROWS", 0)
    monkeypatch.setenv("MR_THREADS", "3")


def test_threads_from_the_environment(monkeypatch):
    monkeypatch.setenv("MR_THREADS", "2")
    assert parallel.threads() == 2
    for bad in ("0", "-1", "two"):
        monkeypatch.setenv("MR_THREADS", bad)
        with pytest.raises(mr.ParameterError, match="MR_THREADS"):
            parallel.threads()
    monkeypatch.delenv("MR_THREADS")
    assert parallel.threads() >= 1


def test_a_bad_thread_count_is_an_error_everywhere_not_a_different_answer(monkeypatch):
    # semi_regular's search for subdivision levels must not read it as "no more levels"
    fine = mr.datasets.load_data("bunny_semiregular")  # (its second level asks for threads)
    monkeypatch.setenv("MR_THREADS", "abc")
    for call in (lambda: mr.semi_regular(fine, levels=2), lambda: mr.Editor(fine, levels=2, prepare="auto")):
        with pytest.raises(mr.ParameterError, match="MR_THREADS"):
            call()
    monkeypatch.delenv("MR_THREADS")
    assert mr.semi_regular(fine, levels=2).method_used == "keep"


def test_for_blocks_covers_every_row_once(small_split):
    seen = np.zeros(1000, int)

    def count(sl):
        seen[sl] += 1

    parallel.for_blocks(seen.size, count)
    assert np.all(seen == 1)


def test_a_failing_block_raises(small_split):
    def fail(sl):
        if sl.start >= 500:
            raise ValueError("block failed")

    with pytest.raises(ValueError, match="block failed"):
        parallel.for_blocks(1000, fail)


@pytest.mark.parametrize("d", [None, 1, 3])
def test_product_is_the_scipy_product(small_split, d):
    rng = np.random.default_rng(3)
    M = sp.random_array((2000, 300), density=0.02, format="csr", rng=rng)
    M.indptr[700:900] = M.indptr[700]  # some empty rows in one range
    M = sp.csr_array((M.data[:M.indptr[-1]], M.indices[:M.indptr[-1]], M.indptr), shape=M.shape)
    X = rng.standard_normal(300 if d is None else (300, d))
    assert np.array_equal(parallel.product(M, X), M @ X)
    out = np.full((2000,) if d is None else (2000, d), np.nan)
    assert parallel.product(M, X, out=out) is out
    assert np.array_equal(out, M @ X)


@pytest.mark.parametrize("n", ["1", "3"])
def test_start_runs_the_job_and_reraises_at_its_result(small_split, monkeypatch, n):
    monkeypatch.setenv("MR_THREADS", n)
    assert parallel.start(lambda: 7).result() == 7
    job = parallel.start(lambda: 1 / 0)  # (serially too: not raised before result())
    with pytest.raises(ZeroDivisionError):
        job.result()


def _frames(mesh):
    N = VertexNormals(mesh)
    X = mesh.vertices
    sums = N.full(X)
    nb = np.asarray(mesh.first_neighbour, np.int32)
    target = X + np.random.default_rng(0).standard_normal(X.shape) * 1e-3
    positions = np.empty_like(X)
    local = frame_coordinates(X, sums, nb, 1.0, target, of_points=True, positions=positions)
    return sums, local, positions, frame_vectors(X, sums, nb, 1.0, local, add_positions=True)


def test_frames_and_normals_on_threads_equal_serial(small_split, monkeypatch):
    mesh = mr.catmull_clark(mr.datasets.load_data("bunny_base"), 1)
    threaded = _frames(mesh)
    monkeypatch.setenv("MR_THREADS", "1")
    serial = _frames(mesh)
    for a, b in zip(threaded, serial):
        assert np.array_equal(a, b)


def test_editor_on_threads_equals_serial(small_split, monkeypatch):
    """Build (operators made while the next level is reversed), edits planned ahead, undo and
    a full recompute."""
    fine = mr.catmull_clark(mr.shapes.torus(8, 6), 3)

    def run():
        ed = mr.Editor(fine, levels=3)
        ed.move([5], [0.1, 0.0, 0.05])
        ed.move([5], [0.1, 0.0, 0.05])  # (a drag: the kept plans)
        ed.move([40], [0.0, 0.02, 0.0], level=2)
        ed.move([0, 1, 2], [0.0, 0.0, 0.3])  # (most rows: full products on the way)
        ed.undo()
        return ed.level_vertices(3).copy(), ed.full_recompute().vertices

    threaded = run()
    monkeypatch.setenv("MR_THREADS", "1")
    serial = run()
    for a, b in zip(threaded, serial):
        assert np.array_equal(a, b)


def test_reconstruct_on_threads_equals_serial(small_split, monkeypatch):
    fine = mr.catmull_clark(mr.shapes.torus(8, 6), 2)
    fine = fine.with_vertices(fine.vertices + np.random.default_rng(2).standard_normal(fine.vertices.shape) * 1e-3)
    threaded = mr.decompose(fine, 2).reconstruct().vertices
    monkeypatch.setenv("MR_THREADS", "1")
    serial = mr.decompose(fine, 2).reconstruct().vertices
    assert np.array_equal(threaded, serial)
    assert np.allclose(threaded, fine.vertices, rtol=0, atol=1e-12)


def test_ahead_stops_its_producer_and_reraises(small_split):
    import time

    made = []

    def items():
        for k in range(100):
            made.append(k)
            time.sleep(0.001)
            yield k

    for k in parallel.ahead(items()):
        if k == 3:
            break
    stopped = len(made)  # the producer has finished when the loop ends ...
    time.sleep(0.02)
    assert len(made) == stopped < 100  # ... and makes nothing more

    def failing():
        yield 1
        raise ValueError("producer failed")

    with pytest.raises(ValueError, match="producer failed"):
        list(parallel.ahead(failing()))


def test_ahead_with_a_busy_pool(small_split):
    """The producer runs on the caller's thread when no pool thread is free to take it."""
    import threading

    release = threading.Event()
    blockers = [parallel.start(release.wait) for _ in range(parallel.threads())]
    assert list(parallel.ahead(iter(range(5)))) == list(range(5))
    release.set()
    for job in blockers:
        job.result()


def _threaded_paths_work():
    M = sp.random_array((2000, 300), density=0.02, format="csr", rng=0)
    X = np.ones((300, 3))
    return bool(np.array_equal(parallel.product(M, X), M @ X)) and list(parallel.ahead(iter(range(3)))) == [0, 1, 2]


def test_a_forked_child_gets_its_own_pool(small_split):
    """The at-fork hook drops the parent's pool (its threads do not exist in a child): a new
    one is made on demand. Checked directly, and in a real forked child where the OS forks."""
    import multiprocessing
    import os

    assert _threaded_paths_work()  # (the pool exists)
    old = parallel._pool
    parallel._forget_pool()
    assert parallel._pool is None and _threaded_paths_work() and parallel._pool is not old
    old.shutdown()
    if "fork" in multiprocessing.get_all_start_methods():
        pid = os.fork()
        if pid == 0:  # the child: every threaded path must work without the parent's threads
            ok = False
            try:
                ok = _threaded_paths_work()
            finally:
                os._exit(0 if ok else 1)
        _, status = os.waitpid(pid, 0)
        assert os.WEXITSTATUS(status) == 0


def test_a_failing_pass_leaves_no_block_running(small_split):
    import time

    finished = []

    def block(sl):
        if sl.start == 0:
            raise ValueError("first block failed")
        time.sleep(0.05)
        finished.append(sl.start)

    with pytest.raises(ValueError, match="first block failed"):
        parallel.for_blocks(200, block)
    done = len(finished)
    time.sleep(0.1)
    assert len(finished) == done  # nothing went on writing after the exception


def test_a_job_runs_once_and_drops_its_callable(small_split, monkeypatch):
    import threading

    monkeypatch.setenv("MR_THREADS", "2")
    release = threading.Event()
    blockers = [parallel.start(release.wait) for _ in range(2)]  # (the pool busy: the job runs inline)
    calls = []
    job = parallel.start(lambda: calls.append(1) or len(calls))
    assert [job.result(), job.result(), job.result()] == [1, 1, 1] and calls == [1]
    release.set()
    for b in blockers:
        b.result()
    import gc
    import weakref

    class Big:
        pass

    big = Big()
    ref = weakref.ref(big)
    job = parallel.start(lambda big=big: 5)
    del big
    assert job.result() == 5
    gc.collect()
    assert ref() is None  # (the finished job holds nothing of its callable)


def test_abandon_cancels_or_waits(small_split):
    import threading
    import time

    release = threading.Event()
    blockers = [parallel.start(release.wait) for _ in range(parallel.threads())]
    ran = []
    job = parallel.start(lambda: ran.append(1))
    job.abandon()  # (not started: cancelled)
    release.set()
    for b in blockers:
        b.result()
    time.sleep(0.05)
    assert ran == []
    slow = parallel.start(lambda: time.sleep(0.05) or ran.append(2))
    time.sleep(0.01)
    slow.abandon()  # (started: waited for)
    assert ran == [2]


def test_errstate_reaches_the_pool_threads(small_split):
    big = np.full(1000, 1e300)
    big[:16] = 1.0  # (the first block, which runs on this thread, does not overflow)

    def block(sl):
        big[sl] * 1e10

    import warnings

    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        with np.errstate(over="raise"):
            with pytest.raises(FloatingPointError):
                parallel.for_blocks(big.size, block)
    assert not [w for w in seen if issubclass(w.category, RuntimeWarning)]  # (no thread just warned)
    with np.errstate(over="ignore"):
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("error")
            parallel.for_blocks(big.size, block)


def test_product_of_other_dtypes_is_scipys(small_split):
    rng = np.random.default_rng(4)
    M = sp.random_array((2000, 300), density=0.02, format="csr", rng=rng)
    for Md, Xd in [(np.int8, np.float16), (np.float32, np.float32), (np.int64, np.int64)]:
        A = M.astype(Md) if Md is not np.int8 else sp.csr_array((np.ones(M.nnz, np.int8), M.indices, M.indptr), shape=M.shape)
        X = rng.standard_normal((300, 3)).astype(Xd)
        ref = A @ X
        got = parallel.product(A, X)
        assert got.dtype == ref.dtype and np.array_equal(got, ref)
    assert parallel._run([]) == []


def test_threaded_passes_work_at_interpreter_exit(tmp_path):
    import subprocess
    import sys

    code = (
        "import atexit, numpy as np, mr\n"
        "from mr._core import parallel\n"
        "parallel.PARALLEL_ROWS, parallel.PARALLEL_NNZ = 16, 50\n"
        "m = mr.catmull_clark(mr.shapes.torus(40, 40), 2)\n"
        "mr.geometry.vertex_normals(m)\n"  # (the pool exists)
        "def late():\n"
        "    s = mr.geometry.vertex_normals(m)\n"
        "    print('ok', s.shape)\n"
        "atexit.register(late)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and "ok (25600, 3)" in out.stdout, out.stderr


def test_a_failing_build_leaves_no_level_job_running(small_split, monkeypatch):
    """The levels' jobs are cancelled or waited for before the build's error propagates."""
    import time

    from mr.editor import editor as ed_mod

    ends = []

    def slowly(make):
        def slow(*args):
            time.sleep(0.3)
            made = make(*args)
            ends.append(time.perf_counter())
            return made
        return slow

    # every job of a level: its P̃, its reach and its fine mesh's tables
    monkeypatch.setattr(ed_mod, "CatmullClarkReach", slowly(ed_mod.CatmullClarkReach))
    monkeypatch.setattr(ed_mod, "_level_tables", slowly(ed_mod._level_tables))
    monkeypatch.setattr(mr.reverse.Unsubdivision, "subdivision_matrix", slowly(mr.reverse.Unsubdivision.subdivision_matrix))
    fine = mr.catmull_clark(mr.shapes.torus(8, 6), 1)  # the 8×6 torus reverses once more: levels=3 fails at the third
    with pytest.raises(mr.TopologyError):
        mr.Editor(fine, levels=3)
    failed_at = time.perf_counter()
    time.sleep(0.5)
    assert all(t <= failed_at for t in ends)


def test_a_level_plan_gathers_its_rows_of_P_on_another_thread_with_the_same_arrays(small_split, monkeypatch):
    """A level of the editor gathers its rows of P̃ alongside the normals' incidence rows
    (VertexNormals.plan_alongside): the same plan, array for array, as one thread makes."""
    fine = mr.catmull_clark(mr.shapes.torus(8, 6), 2)
    changed = np.arange(0, fine.n_vertices, 7)

    def plan():
        lvl = mr.Editor(fine, levels=1)._levels[0]  # (its own tables: no plan kept from before)
        normals, P_rows = lvl.normals.plan_alongside(changed, None, lvl.P.rows_matrix)
        return normals, P_rows, lvl

    threaded, P_threaded, lvl = plan()
    monkeypatch.setenv("MR_THREADS", "1")
    serial, P_serial, _ = plan()
    pairs = [(threaded.faces, serial.faces), (threaded.rows, serial.rows)]
    pairs += [(getattr(a, k), getattr(b, k)) for a, b in [(threaded.rows_faces, serial.rows_faces), (P_threaded, P_serial)]
              for k in ("indptr", "indices", "data")]
    for a, b in pairs:
        assert a.dtype == b.dtype and np.array_equal(a, b)
    assert np.array_equal(P_threaded.tocsr().toarray(), lvl.P.M[threaded.rows].toarray())
    assert np.array_equal(threaded.rows, lvl.normals.plan(changed).rows)


@pytest.mark.parametrize("mesh", ["open bunny", "creased torus", "closed bunny", "pillow"])
def test_subdivision_matrix_written_on_two_threads_equals_one_thread(small_split, monkeypatch, mesh):
    """P̃'s V rows and its E and F rows are written and sorted on two threads
    (QuadRules._matrix_quads): the same arrays as on one thread (the pillow's rows repeat
    columns, which are merged after the threads' sorts)."""
    if mesh == "pillow":  # (two quads glued along their whole boundary)
        fine = mr.catmull_clark(mr.Mesh(np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0.0]]),
                                        [[0, 1, 2, 3], [3, 2, 1, 0]]), 1)
    elif mesh == "creased torus":
        base = mr.shapes.torus(6, 4)
        fine = mr.catmull_clark(base.with_sharpness(edge_sharpness=(base.edges[:5], 2.0)), 2)
    else:
        name = "bunny_open_base" if mesh == "open bunny" else "bunny_base"
        fine = mr.catmull_clark(mr.datasets.load_data(name), 2)

    def matrix():
        return mr.unsubdivide(fine).rules.matrix()

    threaded = matrix()
    monkeypatch.setenv("MR_THREADS", "1")
    serial = matrix()
    for name in ("indptr", "indices", "data"):
        a, b = getattr(threaded, name), getattr(serial, name)
        assert a.dtype == b.dtype and np.array_equal(a, b)
    assert threaded.has_canonical_format
    fresh = sp.csr_array((threaded.data, threaded.indices, threaded.indptr), shape=threaded.shape)
    assert fresh.has_sorted_indices  # (scipy's own check of the arrays, not the flag we set)
