"""Multiresolution decomposition (paper §5.2, Figure 13 a–b) on real semi-regular meshes."""

import numpy as np
import pytest

import mr
from mr import shapes
from mr.errors import ParameterError, TopologyError
from mr.mesh import Mesh
from mr.multires import Multires, decompose
from mr.geometry import umbrella_energy


@pytest.fixture(scope="session")
def scan_pd():
    from mr import datasets

    return datasets.load_scan("bunny").to_pyvista()


@pytest.fixture(scope="session")
def semi_regular(bunny_quads, scan_pd):
    """levels -> real semi-regular mesh: CC^levels of the quad bunny, every fine vertex moved
    to its closest point on the original scan (real, non-subdivision detail)."""
    out = {}
    for levels in (1, 2, 3):
        fine = mr.catmull_clark(bunny_quads, levels)
        _, pts = scan_pd.find_closest_cell(fine.vertices, return_closest_point=True)
        out[levels] = fine.with_vertices(pts)
    return out


def _canon_faces(m):
    F = np.asarray(m.faces)
    s = np.argmin(F, axis=1)
    return np.take_along_axis(F, (s[:, None] + np.arange(F.shape[1])) % F.shape[1], 1)


@pytest.mark.parametrize("levels", [1, 2, 3])
@pytest.mark.parametrize("method", ["exact", "least-squares", "smooth"])
@pytest.mark.parametrize("details", ["global", "local"])
def test_decompose_reconstruct_lossless(semi_regular, bunny_quads, levels, method, details):
    fine = semi_regular[levels]
    mres = decompose(fine, levels, method, details)
    assert isinstance(mres, Multires) and mres.levels == levels
    # the coarse mesh is the base it was built from (counts and faces, up to rotation)
    assert mres.coarse.n_vertices == bunny_quads.n_vertices
    assert mres.coarse.n_faces == bunny_quads.n_faces
    assert np.array_equal(_canon_faces(mres.coarse), _canon_faces(bunny_quads))
    rec = mres.reconstruct()
    assert np.array_equal(rec.faces, fine.faces)
    assert np.abs(rec.vertices - fine.vertices).max() / fine.bbox_diagonal < 1e-12
    # details: coarsest first, finest last, each on its level's vertices
    assert [d.vectors.shape[0] for d in mres.details] == [m.n_vertices for m in mres.meshes[1:]]
    assert mres.details[-1].vectors.shape[0] == fine.n_vertices
    assert mres.details[0].frame == details


def test_input_vertex_order_preserved(semi_regular):
    fine = semi_regular[2]
    rng = np.random.default_rng(0)
    p = rng.permutation(fine.n_vertices)
    shuffled = Mesh(fine.vertices[p], np.argsort(p)[fine.faces][rng.permutation(fine.n_faces)])
    for details in ("global", "local"):
        mres = decompose(shuffled, 2, "smooth", details)
        rec = mres.reconstruct()
        assert rec.faces is shuffled.faces or np.array_equal(rec.faces, shuffled.faces)
        assert np.abs(rec.vertices - shuffled.vertices).max() / fine.bbox_diagonal < 1e-12


def test_smooth_energy_and_detail_sizes(semi_regular):
    """One level on real data: smooth has the lowest coarse energy, least squares the smallest
    details, exact the largest energy (the exact inverse amplifies non-subdivision detail)."""
    fine = semi_regular[1]
    res = {m: decompose(fine, 1, m) for m in ("exact", "least-squares", "smooth")}
    E = {m: umbrella_energy(r.coarse) for m, r in res.items()}
    D = {m: r.details[0].norm() for m, r in res.items()}
    assert E["smooth"] < 0.7 * E["exact"]
    assert E["smooth"] < E["least-squares"]
    assert D["least-squares"] <= D["smooth"] and D["least-squares"] <= D["exact"]
    # the price of smoothness: details grow, but by well under 2x the least-squares optimum
    assert D["smooth"] < 2.0 * D["least-squares"]


def test_least_squares_is_optimal(semi_regular):
    """‖D‖ of least squares is the minimum: perturbing its coarse mesh only increases it."""
    fine = semi_regular[1]
    mres = decompose(fine, 1, "least-squares")
    us = mres.unsubdivisions[0]
    C = mres.coarse.vertices
    base = np.linalg.norm(fine.vertices - us.apply(C))
    rng = np.random.default_rng(1)
    for _ in range(3):
        dC = 1e-3 * fine.bbox_diagonal * rng.standard_normal(C.shape)
        assert np.linalg.norm(fine.vertices - us.apply(C + dC)) > base


def test_local_details_follow_rigid_edits(semi_regular):
    fine = semi_regular[2]
    R = np.linalg.qr(np.random.default_rng(2).standard_normal((3, 3)))[0]
    R *= np.sign(np.linalg.det(R))
    t = np.array([0.1, -0.2, 0.3])
    loc = decompose(fine, 2, "smooth", "local")
    glo = decompose(fine, 2, "smooth", "global")
    moved = loc.reconstruct(loc.coarse.vertices @ R.T + t)
    assert np.abs(moved.vertices - (fine.vertices @ R.T + t)).max() / fine.bbox_diagonal < 1e-10
    # global details do not rotate with the coarse mesh (only translate)
    moved_g = glo.reconstruct(glo.coarse.vertices @ R.T + t)
    assert np.abs(moved_g.vertices - (fine.vertices @ R.T + t)).max() / fine.bbox_diagonal > 1e-3
    shifted = glo.reconstruct(glo.coarse.vertices + t)
    assert np.abs(shifted.vertices - (fine.vertices + t)).max() / fine.bbox_diagonal < 1e-12


def test_levels_max(semi_regular, bunny_quads):
    mres = decompose(semi_regular[3], "max")
    assert mres.levels == 3 and mres.coarse.n_faces == bunny_quads.n_faces
    # a torus grid goes down until the coarse grid would be degenerate (2 x 2 has double edges)
    tor = mr.catmull_clark(shapes.torus(4, 4), 2)  # 16 x 16 -> 8 x 8 -> 4 x 4, stop
    m = decompose(tor, "max")
    assert m.levels == 2 and m.coarse.n_vertices == 16
    assert np.abs(m.reconstruct().vertices - tor.vertices).max() < 1e-12


def test_partial_reconstruct_and_edit(semi_regular):
    fine = semi_regular[2]
    mres = decompose(fine, 2, "exact", "global")
    mid = mres.reconstruct(upto=1)
    assert mid.n_vertices == mres.unsubdivisions[1].coarse.n_vertices
    # an edit of one coarse vertex changes only a bounded neighbourhood of the fine mesh
    C = mres.coarse.vertices.copy()
    C[0] += 0.01
    changed = np.any(mres.reconstruct(C).vertices != mres.reconstruct().vertices, axis=1)
    assert 0 < changed.sum() < 0.05 * fine.n_vertices


def test_errors(bunny_quads):
    with pytest.raises(TopologyError, match="level 1"):
        decompose(bunny_quads, 1)
    with pytest.raises(TopologyError, match="level 2"):
        decompose(mr.catmull_clark(bunny_quads, 1), 2)
    with pytest.raises(ParameterError):
        decompose(mr.catmull_clark(bunny_quads, 1), 0)
    with pytest.raises(ParameterError):
        decompose(mr.catmull_clark(bunny_quads, 1), 1, details="polar")
    mres = decompose(mr.catmull_clark(bunny_quads, 1), 1)
    with pytest.raises(ParameterError):
        mres.reconstruct(np.zeros((3, 3)))
    for upto in (-1, 2, 0.5, True):
        with pytest.raises(ParameterError, match="upto"):
            mres.reconstruct(upto=upto)


def test_default_details_are_local_and_levels_coarsest_first(semi_regular):
    """docs/design.md §3: details in local frames by default; per-level lists coarsest first."""
    fine = semi_regular[2]
    mres = decompose(fine, 2)
    assert [d.frame for d in mres.details] == ["local", "local"]
    sizes = [m.n_vertices for m in mres.meshes]
    assert sizes == sorted(sizes) and sizes[-1] == fine.n_vertices
    assert [u.fine.n_vertices for u in mres.unsubdivisions] == sizes[1:]
    assert [op.n_fine for op in mres.operators] == sizes[1:]


def test_more_levels_take_the_labelling_whose_coarse_mesh_is_all_quads():
    # a remeshed scan (its noisy fine mesh could make "auto" alone take the dual labelling,
    # with n-gons, which cannot be reversed a second time: tests/test_reverse.py makes one):
    # asking for two levels must find the quad base
    scan = mr.datasets.load_scan("bone", target_faces=3000)
    r = mr.semi_regular(scan, target_faces=6000, levels=2)
    mres = decompose(r.fine, 2)
    assert mres.levels == 2 and mres.coarse.n_faces == r.base.n_faces
    assert np.all(mres.coarse.face_sizes == 4)
    assert np.abs(mres.reconstruct().vertices - r.fine.vertices).max() < 1e-12 * r.fine.bbox_diagonal


def test_reconstruct_writes_its_levels_into_kept_buffers_and_stays_exact():
    # P̃_j C_j goes into a buffer the pyramid keeps (fresh memory costs more than the pass on
    # some machines): calls must not see each other's values, from one thread or several
    import pickle
    from concurrent.futures import ThreadPoolExecutor

    fine = mr.catmull_clark(mr.shapes.torus(8, 6), 3)
    fine = fine.with_vertices(fine.vertices + 0.01 * np.random.default_rng(3).normal(size=fine.vertices.shape))
    mres = mr.decompose(fine, 3)
    # decompose hands over the buffers it wrote its own P̃_j C_j into: a first call maps none
    kept = [s._buffer for s in mres._bases]
    assert [b.shape for b in kept] == [(us.n_fine, 3) for us in mres.unsubdivisions]
    first = mres.reconstruct().vertices
    assert all(s._buffer is b for s, b in zip(mres._bases, kept))
    again = mres.reconstruct().vertices
    assert first is not again and np.array_equal(first, again)
    assert np.abs(first - fine.vertices).max() <= 1e-12 * fine.bbox_diagonal
    edited = mres.coarse.vertices + 0.1
    want = mres.reconstruct(edited).vertices
    with ThreadPoolExecutor(4) as pool:
        outs = list(pool.map(lambda c: mres.reconstruct(c).vertices, [edited, mres.coarse.vertices] * 4))
    for i, out in enumerate(outs):
        assert np.array_equal(out, want if i % 2 == 0 else first)
    copy = pickle.loads(pickle.dumps(mres))
    assert np.array_equal(copy.reconstruct().vertices, first)


def test_unsubdivision_apply_into_out():
    us = mr.unsubdivide(mr.catmull_clark(mr.shapes.cube(), 1))
    C = np.random.default_rng(0).normal(size=(us.n_coarse, 3))
    out = np.empty((us.n_fine, 3))
    assert us.apply(C, out=out) is out and np.array_equal(out, us.apply(C))
    for bad in (np.empty((us.n_fine, 2)), np.empty((us.n_fine, 3), np.float32), np.empty((3, us.n_fine)).T):
        with pytest.raises(mr.ParameterError):
            us.apply(C, out=bad)
    with pytest.raises(mr.ParameterError):
        us.apply(C[:, 0], out=out)
