"""Quad tubes (``mr.remesh.tubes``): over thin protrusions in the hybrid remesher's patches
(``mr.remesh.hybrid``), and over whole closed parts Instant Meshes cannot remesh."""

from __future__ import annotations

import numpy as np
import pytest

import mr
from mr.remesh import hybrid, tubes
from mr.remesh.quality import irregular_fraction


def capsule(k=8, height=3.0, side_rings=6, cap_rings=4):
    """Triangles of a cylinder of radius 1 from z = 0 to ``height`` with a hemispherical cap
    on top, open at the bottom (rim: its first ``k`` vertices, by increasing angle), normals
    outwards; and the quad cylinder from z = -2 to 0 it continues (kept quads, sharing
    the rim's positions)."""
    t = 2 * np.pi * np.arange(2 * k) / (2 * k)  # the scan is finer than the quads
    rings = [np.stack([np.cos(t), np.sin(t), np.full(2 * k, z)], 1)
             for z in np.linspace(0, height, side_rings + 1)[1:]]
    for phi in np.linspace(0, np.pi / 2, cap_rings + 1)[1:-1]:
        rings.append(np.stack([np.cos(phi) * np.cos(t), np.cos(phi) * np.sin(t),
                               np.full(2 * k, height + np.sin(phi))], 1))
    ta = 2 * np.pi * np.arange(k) / k
    rim = np.stack([np.cos(ta), np.sin(ta), np.zeros(k)], 1)
    X = np.vstack([rim] + rings + [[[0.0, 0.0, height + 1.0]]])
    j = np.arange(2 * k)
    jn = (j + 1) % (2 * k)
    T = []
    # rim (k) to the first ring (2k): two triangles per rim edge
    i = np.arange(k)
    first = k
    T.append(np.stack([i, first + (2 * i + 1), first + 2 * i], 1))
    T.append(np.stack([i, (i + 1) % k, first + (2 * i + 1)], 1))
    T.append(np.stack([(i + 1) % k, first + (2 * i + 2) % (2 * k), first + (2 * i + 1)], 1))
    for r in range(len(rings) - 1):
        a, b = k + r * 2 * k, k + (r + 1) * 2 * k
        T.append(np.stack([a + j, a + jn, b + jn], 1))
        T.append(np.stack([a + j, b + jn, b + j], 1))
    top = k + (len(rings) - 1) * 2 * k
    T.append(np.stack([top + j, top + jn, np.full(2 * k, len(X) - 1)], 1))
    T = np.vstack(T)
    # the kept quads below: rings at z = -2, -1, 0 (the last one is the rim)
    Kv = np.vstack([np.stack([np.cos(ta), np.sin(ta), np.full(k, z)], 1) for z in (-2.0, -1.0, 0.0)])
    Kf = np.vstack([np.stack([r * k + i, r * k + (i + 1) % k, (r + 1) * k + (i + 1) % k, (r + 1) * k + i], 1)
                    for r in range(2)])
    return X, T, np.arange(k), mr.Mesh(Kv, Kf)


def test_capsule_mesh_is_an_oriented_disk():
    X, T, rim, kept = capsule()
    m = mr.Mesh(X, T)
    assert m.is_manifold and m.is_consistently_oriented
    assert m.n_vertices - m.n_edges + m.n_faces == 1
    assert sorted(np.unique(m.edges[m.boundary_edges])) == list(rim)
    assert kept.is_manifold and kept.is_consistently_oriented


@pytest.mark.parametrize("k", [4, 8, 12])
def test_tube_fills_a_capsule_with_oriented_quads(k):
    X, T, rim, kept = capsule(k)
    h = 2 * np.pi / k
    points, quads, why = tubes.tube_fill(X, T, rim, h)
    assert points is not None, why
    assert why.startswith("tube")
    # glue to the kept quads: the rim is their top ring (kept vertices 2k .. 3k-1)
    glob = np.where(quads < k, 2 * k + np.minimum(quads, k - 1), kept.n_vertices + quads - k)
    base = mr.Mesh(np.vstack([kept.vertices, points]), np.vstack([kept.faces, glob]))
    assert base.is_manifold and base.is_consistently_oriented
    assert set(base.face_sizes.tolist()) == {4}
    assert base.n_components == 1 and len(mr.remesh.instant.boundary_loops(base)) == 1
    # rings of valence 4 and a grid cap: 4 irregular interior vertices (its corners)
    interior = (base.vertex_face_count > 0) & ~base.is_boundary_vertex
    assert np.count_nonzero(base.valence[interior] != 4) == 4
    # the tube lies on the capsule: every new vertex within a small distance of it
    _, p = mr.remesh.closest_points(mr.Mesh(X, T), points)
    assert np.linalg.norm(p - points, axis=1).max() < 0.05
    # the normals point outwards (same side as the capsule's)
    N = mr.geometry.face_vector_areas(base)[kept.n_faces:]
    C = base.face_centroids()[kept.n_faces:]
    radial = C - np.array([0.0, 0.0, 1.5])
    assert np.all(np.einsum("ij,ij->i", N, radial) > 0)
    # rings about one edge length apart: as many as the capsule is long
    assert len(points) >= k * int(round(4.0 / h * 0.8))


def test_tube_rings_follow_the_rim_without_twist():
    X, T, rim, _ = capsule(8)
    points, quads, _ = tubes.tube_fill(X, T, rim, 2 * np.pi / 8)
    ring1 = points[:8]
    angle_rim = np.arctan2(X[rim, 1], X[rim, 0])
    angle_1 = np.arctan2(ring1[:, 1], ring1[:, 0])
    twist = (angle_1 - angle_rim + np.pi) % (2 * np.pi) - np.pi
    # well under half a step (pi / 8) round: the graph distance's level loops zigzag a little
    assert np.abs(twist).max() < 0.3


def peanut(n=64):
    """A flat disk shaped like a peanut (two lobes joined by a narrow waist) in the plane
    z = 0, normal +z: its distance from the rim has two maxima, so it is not a tube."""
    from scipy.spatial import Delaunay

    theta = 2 * np.pi * np.arange(n) / n

    def radius(th):
        return 2.0 + 1.6 * np.cos(2 * th)

    rim = np.stack([radius(theta) * np.cos(theta), radius(theta) * np.sin(theta)], 1)
    g = np.stack(np.meshgrid(np.linspace(-4, 4, 41), np.linspace(-3, 3, 31)), -1).reshape(-1, 2)
    r, th = np.hypot(g[:, 0], g[:, 1]), np.arctan2(g[:, 1], g[:, 0])
    inner = g[r < radius(th) - 0.25]
    P = np.vstack([rim, inner])
    tri = Delaunay(P).simplices
    C = P[tri].mean(axis=1)
    keep = np.hypot(C[:, 0], C[:, 1]) < radius(np.arctan2(C[:, 1], C[:, 0]))
    tri = tri[keep]
    a = P[tri]
    d1, d2 = a[:, 1] - a[:, 0], a[:, 2] - a[:, 0]
    ccw = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0] > 0
    tri[~ccw] = tri[~ccw][:, ::-1]
    return np.column_stack([P, np.zeros(len(P))]), tri, np.arange(n)


def test_branching_patch_is_refused():
    X, T, rim = peanut()
    points, quads, why = tubes.tube_fill(X, T, rim, 0.4)
    assert points is None and quads is None
    assert "branching" in why


def test_odd_rim_is_refused():
    X, T, rim, _ = capsule(8)
    points, _, why = tubes.tube_fill(X, T, rim[:7], 1.0)
    assert points is None and "even" in why


def test_iso_loops_run_with_the_rim():
    X, T, rim, _ = capsule(8)
    f = tubes.distance_from_rim(X, T, rim)
    loops = tubes.iso_loops(X, T, f, 1.5)
    assert len(loops) == 1
    L = loops[0]
    # anticlockwise seen from +z, like the rim (the capsule is on the rim's left)
    area_z = 0.5 * np.sum(L[:, 0] * np.roll(L[:, 1], -1) - np.roll(L[:, 0], -1) * L[:, 1])
    assert area_z > 0
    assert np.allclose(L[:, 2], L[0, 2], atol=0.6)


def test_grid_cap_has_four_corners_and_positive_quads():
    for k in (4, 6, 10, 16):
        t = 2 * np.pi * np.arange(k) / k
        ring = np.stack([np.cos(t), np.sin(t), np.zeros(k)], 1)
        points, quads, score = tubes.grid_cap(ring)
        assert quads.shape[1] == 4 and len(quads) >= k // 2 - 1
        assert score > 0
        m = mr.Mesh(np.vstack([ring, points]), quads)
        assert m.is_manifold and m.is_consistently_oriented
        assert m.n_vertices - m.n_edges + m.n_faces == 1
        # ring points with no inward edge: exactly the 4 grid corners
        assert np.count_nonzero(m.valence[:k] == 2) == 4
        assert np.all(mr.geometry.face_vector_areas(m)[:, 2] > 0)


def test_hybrid_patches_become_tubes_or_pairs():
    """hybrid's assembly: a tube-like patch of the cap is replaced by a tube, a branching one
    is decimated and paired, and the result is one manifold, oriented mesh."""
    X, T, rim, kept = capsule(8)
    k = 8
    n_kept = kept.n_vertices
    # the cap's vertex i is used[i] of [kept vertices, scan vertices]: the rim is kept's top ring
    used = np.concatenate([2 * k + np.arange(k), n_kept + np.arange(k, len(X))])
    cap = mr.Mesh(X, T, validate=False)
    found, notes = hybrid._tubes(cap, used, n_kept, 2 * np.pi / k)
    assert len(found.tubes) == 1 and found.whole == 1 and notes == [] and len(found.ring_points) == 0
    glob, points, quads, faces = found.tubes[0]
    assert faces.all()
    quad_area = 2 * np.pi / k
    base, what = hybrid._assemble(kept, cap, found, 2 * k + np.arange(k), quad_area, 1)
    assert base is not None and "tube" in what
    assert base.is_manifold and base.is_consistently_oriented
    assert set(base.face_sizes.tolist()) == {4}
    assert irregular_fraction(base) < 0.15


# ----------------------------------------------------------------------------- closed tubes
def _rod(bend: float = 0.0, flat: float = 1.0, n: int = 3):
    """Triangles of a rounded 6 x 1 x ``flat`` box (Catmull–Clark of a box), its long axis
    bent by ``bend`` radians over its length; outward normals."""
    box = mr.catmull_clark(mr.shapes.cube(), n).triangulate()
    V = box.vertices * [6.0, 1.0, flat]
    if bend:
        r = 6.0 / bend  # the long axis (x) on a circle of radius r in the x-y plane
        a = V[:, 0] / r
        V = np.stack([(r - V[:, 1]) * np.sin(a), r - (r - V[:, 1]) * np.cos(a), V[:, 2]], 1)
    return box.with_vertices(V)


def _check_closed_tube(part, base):
    assert base is not None
    assert np.all(base.face_sizes == 4) and base.is_closed and base.is_manifold and base.is_consistently_oriented
    assert int(np.count_nonzero(base.valence != 4)) == 8  # the caps' corners: 4χ = 8
    assert np.all(base.valence == 4) or set(np.unique(base.valence[base.valence != 4])) == {3}
    # oriented like the part (outward) and on it
    vol = tubes._signed_volume(base.vertices, base.triangulate().faces)
    assert vol * tubes._signed_volume(part.vertices, part.faces) > 0
    from mr.remesh import closest_points
    _, P = closest_points(part, base.vertices)
    assert np.abs(P - base.vertices).max() < 0.3  # every vertex near the surface (ring points are on it)


@pytest.mark.parametrize("bend, flat", [(0.0, 1.0), (2.0, 1.0), (1.0, 0.15)])
def test_closed_tube_of_straight_bent_and_flat_rods(bend, flat):
    part = _rod(bend, flat)
    base, note = tubes.closed_tube(part, 40)
    _check_closed_tube(part, base)
    assert note.startswith("a tube of") and 20 <= base.n_faces <= 120, note


def test_closed_tube_keeps_an_inward_orientation():
    part = _rod(1.0)
    part = mr.Mesh(part.vertices, part.faces[:, ::-1])
    base, _ = tubes.closed_tube(part, 40)
    assert base is not None
    assert tubes._signed_volume(base.vertices, base.triangulate().faces) < 0


def test_closed_tube_refuses_branching_and_non_spheres():
    # a T: two rods crossing (the level sets of the distance from one tip split in two)
    a, b = _rod(), _rod()
    Vb = b.vertices[:, [1, 0, 2]] + [0.0, 3.0, 0.0]
    joined = mr.Mesh(np.vstack([a.vertices, Vb]), np.vstack([a.faces, b.faces + a.n_vertices]))
    assert tubes.closed_tube(joined, 60)[0] is None  # two components: not one genus-0 part
    torus = mr.shapes.torus(16, 8).triangulate()
    base, note = tubes.closed_tube(torus, 40)
    assert base is None and "genus-0" in note
    disk = mr.shapes.grid(4, 4).triangulate()
    assert tubes.closed_tube(disk, 10)[0] is None  # open


def _voxels(cells):
    """The closed quad surface of a set of unit voxels (integer (i, j, k) triples, no two
    touching along an edge only), outward, as a triangle mesh subdivided to be smooth."""
    cells = {tuple(c) for c in cells}
    corners = {0: [(0, 0, 0), (0, 1, 0), (0, 1, 1), (0, 0, 1)], 1: [(0, 0, 0), (0, 0, 1), (1, 0, 1), (1, 0, 0)],
               2: [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]}
    ids, V, F = {}, [], []
    for c in sorted(cells):
        for axis in range(3):
            for side in (0, 1):
                nb = list(c)
                nb[axis] += 1 if side else -1
                if tuple(nb) in cells:
                    continue
                quad = []
                for off in corners[axis]:
                    p = list(np.add(c, off))
                    p[axis] = c[axis] + side
                    quad.append(ids.setdefault(tuple(p), len(ids)))
                F.append(quad[::-1] if side else quad)
    V = np.array(sorted(ids, key=ids.get), float)
    return mr.catmull_clark(mr.Mesh(V, np.array(F)), 2).triangulate()


def test_closed_tube_refuses_a_branching_part():
    bar = [(i, 0, 0) for i in range(9)]
    part = _voxels(bar)
    base, _ = tubes.closed_tube(part, 40)
    _check_closed_tube(part, base)  # the straight bar is a tube
    tee = _voxels(bar + [(4, j, 0) for j in range(1, 6)])  # a T: three arms
    base, note = tubes.closed_tube(tee, 60)
    assert base is None and "branching" in note, note


def test_ant_parts_become_tubes():
    import os

    from pyvista import examples

    ant = os.path.join(os.path.dirname(examples.__file__), "ant.ply")
    r = mr.semi_regular(ant, 20_000, levels=2)
    # the parts too small for field-aligned quads and the legs and antennae (thin bent plates
    # Instant Meshes breaks into pieces) get tubes; nothing is paired
    assert r.remesher == "instant+tube", r.report
    assert not any("paired instead" in x for x in r.repairs), r.repairs
    q = r.quality()
    assert q["irregular"] <= 0.15  # 29.1 % when the legs were paired
    assert q["distance_max"] <= 0.005
    np.testing.assert_array_equal(r.fine.faces, mr.catmull_clark(r.base, 2).faces)


def test_closed_tube_rings_do_not_twist_on_an_ellipsoid():
    # a small first ring far from the next loop: its closest points all land on one spot of
    # it, and the even spacing that follows must be turned to follow the ring, not start at
    # the closest point (which put a half turn between the first two rings)
    s = mr.catmull_clark(mr.shapes.cube(), 3).triangulate()
    V = s.vertices / np.linalg.norm(s.vertices, axis=1, keepdims=True) * [3.0, 1.0, 1.0]
    for faces in (6, 10, 20, 40):
        base, note = tubes.closed_tube(s.with_vertices(V), faces)
        assert base is not None, note
        assert mr.remesh.quality.quad_shape(base.vertices[base.faces]).min() > 0.3, (faces, note)


def test_closed_tube_needs_two_rings_and_bounds_its_work():
    import time

    s = mr.catmull_clark(mr.shapes.cube(), 2).triangulate()
    part = s.with_vertices(s.vertices * [3.0, 1.0, 1.0])
    base, note = tubes.closed_tube(part, 1)  # a share of 1: still a box, not two quads on 4 vertices
    assert base is not None and base.n_faces >= 6 and base.valence.min() >= 3, note
    t = time.perf_counter()
    sphere = mr.catmull_clark(mr.shapes.cube(), 3).triangulate()
    for faces in (1e3, 1e6):  # round: refused at once, not a tube of hundreds of ring points
        base, note = tubes.closed_tube(sphere, faces)
        assert base is None and ("round" in note or "rings" in note), note
    assert time.perf_counter() - t < 10
    for bad in (0, -1, float("nan")):
        assert tubes.closed_tube(part, bad)[0] is None
    assert tubes.closed_tube(part.with_vertices(np.zeros_like(part.vertices)), 40)[0] is None


def test_tube_fill_refuses_a_reversed_rim_and_bad_sizes():
    X, T, rim, _ = capsule(8)
    assert tube_fill_ok(X, T, rim)
    points, quads, why = tubes.tube_fill(X, T, rim[::-1], 1.0)
    assert points is None and "rim" in why
    for h in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError):
            tubes.tube_fill(X, T, rim, h)


def tube_fill_ok(X, T, rim):
    points, quads, why = tubes.tube_fill(X, T, rim, 1.0)
    return points is not None


def test_grid_cap_prefers_square_grids_on_round_rings():
    t = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    ring = np.stack([np.cos(t), np.sin(t), 0 * t], 1)
    points, quads, score = tubes.grid_cap(ring)
    assert len(points) > 0 and score > 0  # a grid with inner nodes, not a 1 x 7 strip of chords
