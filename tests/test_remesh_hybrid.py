"""Split-off tubes of the hybrid remesher (``mr.remesh.tubes.split_tubes``): a disk whose level
loops branch, or that is a wide band before a thin tube, gets rings of quads and a cap on
every tube-like piece beyond one level loop, the rest of it paired."""

from __future__ import annotations

import re

import numpy as np
import pytest

import mr
from mr.remesh import hybrid, instant, tubes
from mr.remesh.clean import orient_coherently


def _implicit(field, lo, hi, step):
    """The zero level of ``field`` over a grid as one oriented closed triangle surface."""
    import pyvista as pv

    n = np.round((np.asarray(hi) - lo) / step).astype(int) + 1
    g = pv.ImageData(dimensions=n, spacing=(step,) * 3, origin=lo)
    g.point_data["f"] = field(np.asarray(g.points))
    s = g.contour([0.0], scalars="f").triangulate().clean()
    m = mr.Mesh.from_pyvista(s.extract_largest().triangulate())
    return orient_coherently(m)[0]


def _capsules(P, segments, r):
    """Signed distance to a union of capsules (segments swept by a ball of radius ``r``)."""
    d = np.full(len(P), np.inf)
    for a, b in segments:  # (a few segments)
        a, b = np.asarray(a, float), np.asarray(b, float)
        s = np.clip((P - a) @ (b - a) / ((b - a) @ (b - a)), 0, 1)
        d = np.minimum(d, np.linalg.norm(P - a - s[:, None] * (b - a), axis=1))
    return d - r


def _disk(mesh, z0):
    """The part of ``mesh`` above ``z0`` (whole triangles) as a disk and its rim loop."""
    keep = mesh.vertices[mesh.faces][:, :, 2].min(axis=1) > z0
    faces = mesh.faces[keep]
    used, inv = np.unique(faces, return_inverse=True)
    disk = mr.Mesh(mesh.vertices[used], inv.reshape(-1, 3))
    loops = instant.boundary_loops(disk)
    assert len(loops) == 1 and disk.n_vertices - disk.n_edges + disk.n_faces == 1
    return disk, np.asarray(loops[0])


@pytest.fixture(scope="module")
def fork():
    """A trunk splitting into two arms (a Y of capsules), cut open at the trunk's foot."""
    segs = [((0, 0, -3), (0, 0, 0)), ((0, 0, 0), (-2.5, 0, 3.5)), ((0, 0, 0), (2.5, 0, 3.5))]
    m = _implicit(lambda P: _capsules(P, segs, 0.6), (-4, -1.5, -4.5), (4, 1.5, 5), 0.12)
    return _disk(m, -2.0)


def _assembled(V, rest, found):
    """The rest paired (its triangles as they are) and the tubes, glued on their rings."""
    pieces, n = [rest], len(V)
    for ring, points, quads in found:
        k = len(ring)
        ids = np.where(quads < k, ring[np.minimum(quads, k - 1)], n + quads - k)
        V = np.vstack([V, points])
        n += len(points)
        pieces.append(ids)
    tri = np.vstack([np.asarray(rest)[:, [0, 1, 2]]])
    quads = np.vstack(pieces[1:])
    idx = np.concatenate([tri.ravel(), quads.ravel()])
    off = np.concatenate([np.arange(len(tri) + 1) * 3, 3 * len(tri) + 4 * np.arange(1, len(quads) + 1)])
    used, idx = np.unique(idx, return_inverse=True)  # (the tubes' pieces' own vertices go)
    return mr.Mesh.from_flat(V[used], idx, off, validate=False)


def test_fork_is_not_one_tube(fork):
    disk, rim = fork
    h = 0.6
    points, _, why = tubes.tube_fill(disk.vertices, disk.faces, rim, h)
    assert points is None and "branching" in why


def test_split_tubes_cuts_both_arms_of_a_fork(fork):
    disk, rim = fork
    h = 0.6
    V, rest, found, why = tubes.split_tubes(disk.vertices, disk.faces, rim, h)
    assert V is not None, why
    assert len(found) == 2 and "2 tube(s)" in why
    # the rest keeps the disk's rim and the tubes' first rings as its own rims
    r = mr.Mesh(V, rest, validate=False)
    assert r.is_manifold and r.is_consistently_oriented
    loops = instant.boundary_loops(r)
    assert len(loops) == 3
    assert any(set(l) == set(rim.tolist()) for l in loops)
    for ring, points, quads in found:
        assert any(set(l) == set(ring.tolist()) for l in loops)
        assert quads.shape[1] == 4 and len(ring) % 2 == 0 and len(ring) >= tubes.MIN_SPLIT_RING
        t = mr.Mesh(np.vstack([V[ring], points]), quads, validate=False)
        assert t.is_manifold and t.is_consistently_oriented
        assert t.n_vertices - t.n_edges + t.n_faces == 1  # a disk
        inner = ~t.is_boundary_vertex
        # a tube's vertices off its first ring all have valence 4 but the cap's 4 corners
        assert np.count_nonzero(t.valence[inner] != 4) <= 4
    # glued: one manifold, oriented disk with the original rim
    whole = _assembled(V, rest, found)
    assert whole.is_manifold and whole.is_consistently_oriented
    assert whole.n_vertices - whole.n_edges + whole.n_faces == 1
    # the arms are on the surface: every tube vertex near the disk
    from mr.remesh import closest_points

    _, P = closest_points(disk, whole.vertices)
    assert np.abs(P - whole.vertices).max() < 0.5 * h


def test_split_tubes_on_a_tube_with_a_wide_foot():
    """A cone-shaped foot (wider than a tube's ring can be) and a long thin tube: one tube."""
    def field(P):
        foot = np.maximum(np.hypot(P[:, 0], P[:, 1]) - (2.5 - 0.8 * (P[:, 2] + 3)), P[:, 2] - 0.0)
        foot = np.maximum(foot, -3 - P[:, 2])
        return np.minimum(foot, _capsules(P, [((0, 0, -1), (0, 0, 6))], 0.5))

    m = _implicit(field, (-3.2, -3.2, -3.6), (3.2, 3.2, 7), 0.15)
    disk, rim = _disk(m, -2.9)
    h = 0.5
    V, rest, found, why = tubes.split_tubes(disk.vertices, disk.faces, rim, h)
    assert V is not None and len(found) == 1, why
    ring, points, quads = found[0]
    # the tube reaches the tip
    assert np.vstack([V[ring], points])[:, 2].max() > 5.0
    assert _assembled(V, rest, found).is_manifold


def test_split_tubes_refuses_what_has_no_tube():
    # a square two edge lengths across: no room for a band of one edge length and a tube
    g = mr.shapes.grid(8, 8).triangulate()
    rim = np.asarray(instant.boundary_loops(g)[0])
    width = np.ptp(g.vertices[:, 0])
    V, rest, found, why = tubes.split_tubes(g.vertices, g.faces, rim, width / 2)
    assert V is None and rest is None and found == [] and why
    with pytest.raises(ValueError):
        tubes.split_tubes(g.vertices, g.faces, rim, 0.0)


def test_fill_of_a_split_patch_is_assembled_with_its_rings(fork):
    """hybrid's assembly with a split patch: the rings are shared by the paired rest and the
    tubes, and the base is one manifold, oriented mesh of quads and a few triangles."""
    disk, rim = fork
    X, T = disk.vertices, disk.faces
    # the kept quads: a band of quads below the rim (the rim is their top row)
    k = len(rim)
    below = X[rim] - [0, 0, 0.6]
    kept = mr.Mesh(np.vstack([X[rim], below]),
                   np.stack([np.arange(k), k + np.arange(k), k + (np.arange(k) + 1) % k, (np.arange(k) + 1) % k], 1))
    # the cap's vertex i is used[i] of [kept vertices, scan vertices]
    order = np.full(len(X), -1)
    order[rim] = np.arange(k)
    used = np.where(order >= 0, order, kept.n_vertices + np.cumsum(order < 0) - 1)
    cap = mr.Mesh(X, T, validate=False)
    fill, notes = hybrid._tubes(cap, used, kept.n_vertices, 0.6)
    assert len(fill.tubes) == 2 and fill.whole == 0 and len(fill.ring_points) > 0
    assert any("tube(s) cut off" in x and "the rest paired" in x for x in notes)
    quad_area = 0.36
    base, what = hybrid._assemble(kept, cap, fill, np.arange(k), quad_area, 1)
    assert base is not None, what
    assert "2 quad tube(s)" in what and "paired" in what
    assert base.is_manifold and base.is_consistently_oriented
    assert set(base.face_sizes.tolist()) <= {3, 4}
    # the tubes' vertices have valence 4 but their caps' corners: fewer irregular vertices
    # than pairing the whole patch
    paired, _ = hybrid._assemble(kept, cap, hybrid._Fill(), np.arange(k), quad_area, 1)
    assert paired is not None
    frac = mr.remesh.irregular_fraction
    assert frac(base) < 0.8 * frac(paired)


def test_tube_fill_may_fold_over_folds_of_the_scan(fork):
    """``over_folds`` lets quads fold where the caller says the scan does (a thin plate's
    rim), and only there: a test that says nowhere changes nothing."""
    disk, rim = fork
    X, T = disk.vertices, disk.faces
    h = 0.6
    f = tubes.distance_from_rim(X, T, rim)
    t = next(t for t in np.arange(1, f.max() / h) * h if tubes._split_at(X, T, rim, f, t, h, 1.0) is not None)
    V, rest, found, _ = tubes._split_at(X, T, rim, f, t, h, 1.0)
    ring, points, quads, _ = found[0]
    nowhere = tubes._split_at(X, T, rim, f, t, h, 1.0, over_folds=lambda P: np.zeros(len(P), bool))
    assert nowhere is not None
    np.testing.assert_array_equal(nowhere[2][0][2], quads)


def test_cows_hybrid_base_meets_the_irregular_goal_and_is_the_default_there():
    """pymeshlab's cow (Instant Meshes loses its tail, horns and hoof tips): its patches
    branch or have a wide root, and the tubes cut off them take the base under 15 %
    irregular vertices (17.5 % with whole-patch tubes only; 57 % paired). The default makes
    both bases and keeps this one: it meets all 4 quality goals, the paired one fewer (not the
    irregular vertices' goal)."""
    import os

    import pymeshlab

    cow = os.path.join(os.path.dirname(pymeshlab.__file__), "tests", "sample_meshes", "cow.obj")
    r = mr.semi_regular(cow, 20_000, 2)
    assert r.remesher == "hybrid" and "kept the patched one" in r.report
    assert re.search(r"meets 4 of the 4 quality goals, the paired one [0-3];", r.repairs[-1])
    notes = next(x for x in r.repairs if instant.PATCHED in x)
    assert "tube(s) cut off" in notes
    q = r.quality()
    assert q["irregular"] <= 0.15
    assert q["distance_mean"] <= 0.001 and q["distance_max"] <= 0.005
    # its darts (interior vertices of two faces: half its folds, 0.229 %) are dissolved;
    # 2 tips of thin parts that the dissolve left with two faces stay (dissolve_two_valent);
    # the scan folds itself (0.758 % of its triangles); the fine copies of those folds are
    # smoothed out off the scan within the distance budget (mr.remesh.unfold), and what smoothing
    # leaves is opened by a solve (fold_solve.open_folds): no fine face folds
    assert re.search(r"\d+ base vert(?:ex|ices) with two faces dissolved", r.report)
    b = r.base
    assert np.count_nonzero((b.vertex_face_count == 2) & ~b.is_boundary_vertex) <= 2
    assert q["folded"] == 0.0
    assert "moves off the scan" in r.report
    assert r.fine.is_manifold and np.all(r.fine.face_sizes == 4)


@pytest.fixture(scope="module")
def plate():
    """A thin plate (an ellipsoid 2 × 0.08 × 4) cut open at the bottom: an ear's shape, whose
    rim folds (its two sides meet at more than 120°)."""
    field = lambda P: P[:, 0] ** 2 + (P[:, 1] / 0.04) ** 2 + (P[:, 2] / 2.0) ** 2 - 1  # noqa: E731
    m = _implicit(field, (-1.2, -0.3, -2.2), (1.2, 0.3, 2.2), 0.02)
    return _disk(m, -1.0)


def test_tube_round_a_thin_plate_folds_only_where_the_scan_does(plate):
    """A tube round a thin plate folds as the plate's rim does: refused when no quad may fold,
    built when ``over_folds`` says the scan folds there, and found by ``split_tubes`` itself,
    which asks the scan's own folded triangles."""
    from mr.remesh.quality import folded_faces

    disk, rim = plate
    X, T = disk.vertices, disk.faces
    assert folded_faces(disk).any()  # the scan folds at its rim
    h, t = 0.5, 1.0
    f = tubes.distance_from_rim(X, T, rim)
    assert tubes._split_at(X, T, rim, f, t, h, 1.0) is None
    assert tubes._split_at(X, T, rim, f, t, h, 1.0, over_folds=lambda P: np.zeros(len(P), bool)) is None
    got = tubes._split_at(X, T, rim, f, t, h, 1.0, over_folds=lambda P: np.ones(len(P), bool))
    assert got is not None and len(got[2]) == 1
    V, rest, found, why = tubes.split_tubes(X, T, rim, h)
    assert V is not None and len(found) == 1, why
    ring, points, quads = found[0]
    P = np.vstack([V[ring], points])
    tube = mr.Mesh(P, quads)
    assert folded_faces(tube).any()  # it does fold, where the plate does
    assert P[:, 2].max() > 1.5  # and reaches the plate's tip (z = 2)


def test_tubes_name_malformed_input():
    g = mr.shapes.grid(4, 4).triangulate()
    X, T = g.vertices, g.faces
    rim = np.asarray(instant.boundary_loops(g)[0])
    for call in (tubes.split_tubes, tubes.tube_fill):
        with pytest.raises(mr.MeshError, match="triangle 3 .* outside"):
            bad = T.copy(); bad[3, 1] = len(X)  # noqa: E702
            call(X, bad, rim, 0.3)
        with pytest.raises(mr.MeshError, match=r"shape \(t, 3\)"):
            call(X, T[:, :2], rim, 0.3)
        with pytest.raises(mr.MeshError, match="rim entry 0"):
            call(X, T, np.r_[-1, rim[1:]], 0.3)
        with pytest.raises(mr.MeshError, match="integer"):
            call(X, T.astype(float), rim, 0.3)
        with pytest.raises(mr.MeshError, match=r"\(n, 3\)"):
            call(X[:, :2], T, rim, 0.3)
        with pytest.raises(mr.MeshError, match="edge length"):
            call(X, T, rim, "0.3")
        with pytest.raises(mr.MeshError, match="T could not be read"):
            call(X, [[0, 1, 2], [0, 1]], rim, 0.3)  # ragged
        with pytest.raises(mr.MeshError, match="small_loop"):
            call(X, T, rim, 0.3, small_loop="1")
    for step in (0, float("nan"), "1"):
        with pytest.raises(mr.MeshError, match="step"):
            tubes.split_tubes(X, T, rim, 0.3, step=step)
    with pytest.raises(mr.MeshError, match="min_shape"):
        tubes.tube_fill(X, T, rim, 0.3, min_shape="x")
    with pytest.raises(mr.MeshError, match="mr.Mesh"):
        tubes.closed_tube("a mesh", 10)
    with pytest.raises(mr.MeshError, match="faces"):
        tubes.closed_tube(g, "10")
    with pytest.raises(mr.MeshError, match="triangle 0"):
        tubes.distance_from_rim(X, T - 1, rim)
    with pytest.raises(mr.MeshError, match="even ring"):
        tubes.grid_cap(X[:5])
