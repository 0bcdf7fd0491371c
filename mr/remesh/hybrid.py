"""Hybrid bases: Instant Meshes' quads where they cover the scan, paired triangles where not.

Instant Meshes extracts quads of one size. A part of a scan thinner than that size (a cow's
tail and horns at 1250 base quads) has no room for a ring of quads, and the extraction
detaches it or drops it; finer sizes lose it too. Decimate-and-pair adapts its triangle
sizes and keeps such parts, at the price of 40–60 % irregular vertices everywhere.
:func:`patch_lost_parts` keeps both where each is good: the quads far from the lost parts
stay, the quads near them are cut away, and every hole that leaves is filled with the scan's
own triangles beyond it (joined to the hole's rim by a strip of triangles), decimated to the
base's density with the rim fixed and paired into quads. Irregular vertices stay confined
to the patched parts. A patch that is a tube with a tip (one level loop of its distance from
the hole at every ring) is filled with rings of quads and a grid cap instead
(:mod:`mr.remesh.tubes`): 4 irregular vertices inside it instead of about half of them. A
patch that is not (it branches: a cow's head with horns and ears; it is a wide root before a
thin tail; its tube folds) has the tubes cut off it that a level loop of that distance
allows (:func:`mr.remesh.tubes.split_tubes`), and only the rest is paired. On pymeshlab's
cow at 20 000 fine quads this takes the hybrid base from 17.5 % irregular vertices to 14.4 %.
"""

from __future__ import annotations

import numpy as np

from ..geometry import face_vector_areas, median_edge_length
from ..mesh import Mesh
from . import instant
from .tubes import face_components, split_tubes, tube_fill, zip_loops
from ._project import closest_on_lines, closest_points, maybe_far

__all__ = ["patch_lost_parts"]

#: Faces per kept quad's area the paired patches are decimated again to when the first
#: decimation (two triangles per quad area) pairs into more. A quarter of the triangles find
#: no partner and stay triangles, so that gives about 1.2 faces per quad area, and about 2 in
#: 3 paired vertices are irregular. On pymeshlab's cow at 20 000 fine quads the correction
#: takes the hybrid base from 14.8 % irregular vertices to 14.4 %, with 0.111 % folded fine
#: faces instead of 0.124 % (correcting to 1.0 face per quad area: 13.6 %, but 0.130 %).
PAIRED_EXCESS = 1.1


def _decimate_keeping_rim(V, T, triangles: int):
    """Quadric decimation of the triangles ``T`` over ``V`` with the boundary vertices kept
    exactly; None if pymeshlab moved one or the result is not manifold."""
    import pymeshlab
    from scipy.spatial import cKDTree

    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=V, face_matrix=T.astype(np.int32)))
    if triangles < len(T):
        ms.meshing_decimation_quadric_edge_collapse(
            targetfacenum=int(triangles), preserveboundary=True, boundaryweight=10.0,
            preservetopology=True, autoclean=True)
    m = ms.current_mesh()
    out = Mesh(m.vertex_matrix(), m.face_matrix(), validate=False)
    if out.n_faces == 0 or not out.is_manifold:
        return None
    before = Mesh(V, T, validate=False)
    rim_in = V[before.is_boundary_vertex]
    rim_out = out.is_boundary_vertex
    d, _ = cKDTree(rim_in).query(out.vertices[rim_out])
    if rim_out.sum() != len(rim_in) or d.max() > 1e-9 * max(before.bbox_diagonal, 1e-300):
        return None
    return out


def patch_lost_parts(q: Mesh, scan: Mesh, *, reach: float = 1.5, far: float = 0.5, sharp: bool = True,
                     tube: bool = True):
    """``q`` with the parts of ``scan`` it lost patched in with paired scan triangles.

    Parameters
    ----------
    q : Mesh
        A checked quad mesh of the connected ``scan`` (same topology) that misses parts of
        it: scan vertices farther than ``far`` median edge lengths of ``q`` from it.
    scan : Mesh
        One connected, manifold, coherently oriented triangle component.
    reach : float, default 1.5
        Faces of ``q`` whose centroid is within this many edge lengths of a lost scan
        vertex are cut away (and the polygons ``q``'s repair filled holes with).
    far : float, default 0.5
        Scan vertices farther than this many edge lengths from ``q`` are lost.
    sharp : bool, default True
        Also patch the scan's folded triangles (rims sharper than a fold: thin ears, fins).
    tube : bool, default True
        Fill a patch that is a tube with a tip (its distance from the hole has one level loop
        at every ring) with rings of quads continuing the hole's rim and a grid cap
        (:func:`mr.remesh.tubes.tube_fill`) instead of paired triangles, and cut the tubes
        with tips off the other patches (:func:`mr.remesh.tubes.split_tubes`); the rest,
        and everything if the tubes make the result fail a check, is paired.

    Returns
    -------
    mesh : Mesh or None
        The hybrid base (``q``'s kept faces first, then the patches), or None if no patch
        fits (the caller falls back).
    why : str
        What was patched, or why nothing could be.

    Examples
    --------
    >>> import mr
    >>> from mr.remesh.hybrid import patch_lost_parts
    >>> c = mr.shapes.cube()
    >>> patch_lost_parts(c, c.triangulate())
    (None, 'nothing lost')
    """
    from scipy.spatial import cKDTree

    h = median_edge_length(q)
    tri = q.triangulate()
    check = maybe_far(tri, scan.vertices, far * h)
    _, p = closest_points(tri, scan.vertices[check])
    lost = check[np.linalg.norm(p - scan.vertices[check], axis=1) > far * h]
    if lost.size and sharp:
        # rims sharper than a fold (thin ears, fins) are thinner than a quad: quads wrap
        # across them and crumple when fitted, so they are patched with the lost parts
        from .quality import folded_faces
        lost = np.union1d(lost, scan.faces[folded_faces(scan)].ravel())
    if lost.size == 0:
        return None, "nothing lost"
    dc, _ = cKDTree(scan.vertices[lost]).query(q.face_centroids(), distance_upper_bound=reach * h)
    cut = np.isfinite(dc) | (q.face_sizes > 4)
    notes = []
    kept, why = instant._manifold(instant._keep_faces(q, ~cut), scan, notes, fill=False)
    if why or kept.n_faces == 0:
        return None, f"the quads left after the cut have {why or 'no faces'}"
    loops = instant.boundary_loops(kept)
    if not loops:
        return None, "the cut left no hole"
    if scan.boundary_edges.size:  # the scan's own rims are not holes to patch
        be = scan.edges[scan.boundary_edges]
        keep = []
        for loop in loops:  # a Python loop over the few boundary loops
            P = kept.vertices[loop]
            if np.median(np.linalg.norm(closest_on_lines(scan.vertices, be, P) - P, axis=1)) > 0.75 * h:
                keep.append(loop)
        loops = keep
        if not loops:
            return None, "the cut left no hole"
    # the scan faces beyond the holes: their closest point on the kept quads is on a hole's rim
    hole_edges = np.concatenate([np.stack([l, np.roll(l, -1)], 1) for l in map(np.asarray, loops)])
    C = scan.face_centroids()
    _, P = closest_points(kept.triangulate(), C)
    R = closest_on_lines(kept.vertices, hole_edges, C)
    d_surface, d_rim = np.linalg.norm(P - C, axis=1), np.linalg.norm(R - C, axis=1)
    beyond = d_rim <= d_surface + 1e-9 * h
    # islands of covered faces inside a patch belong to the patch
    lab = face_components(instant._keep_faces(scan, ~beyond)) if (~beyond).any() else np.zeros(0, np.int64)
    if lab.size:
        main = np.argmax(np.bincount(lab))
        covered = np.flatnonzero(~beyond)
        beyond[covered[lab != main]] = True
    if not beyond.any():
        return None, "no scan faces beyond the holes"
    for _ in range(4):
        # a patch touching itself at a vertex (a bowtie) takes in the faces around it
        patch_faces = scan.faces[beyond]
        patch = Mesh(scan.vertices, patch_faces, validate=False)
        bad = patch.nonmanifold_vertices
        if bad.size == 0:
            break
        beyond |= np.isin(scan.faces, bad).any(axis=1)
    if not patch.is_manifold:
        return None, "the scan beyond the holes is not a manifold patch"
    # every rim of the patch belongs to the hole nearest to it; where two rims claim one
    # hole the smaller piece goes back (scan faces just outside a rim, which the kept quads
    # cover); a hole no rim claims is closed by a fan of its own rim
    hole_id = np.repeat(np.arange(len(loops)), [len(l) for l in loops])
    for _ in range(4):
        piece = face_components(patch)
        rims = instant.boundary_loops(patch)
        if rims is None:
            return None, "the scan beyond the holes has a non-manifold rim"
        rim_v = np.concatenate([np.asarray(r, np.int64) for r in rims])
        rim_of = np.repeat(np.arange(len(rims)), [len(r) for r in rims])
        _, seg = closest_on_lines(kept.vertices, hole_edges, scan.vertices[rim_v], return_segments=True)
        votes = np.zeros((len(rims), len(loops)))
        np.add.at(votes, (rim_of, hole_id[seg]), 1.0)
        claim = np.argmax(votes, axis=1)
        if np.unique(claim).size == claim.size:
            break
        # the piece of every rim: the face of its first vertex's boundary edge
        vf = np.zeros(scan.n_vertices, np.int64)
        vf[patch.faces.ravel()] = np.repeat(np.arange(patch.n_faces), 3)
        rim_piece = piece[vf[rim_v[np.r_[0, np.cumsum([len(r) for r in rims])[:-1]]]]]
        size = np.bincount(piece)
        dup = np.flatnonzero(np.bincount(claim, minlength=len(loops)) > 1)
        drop = []
        for hole in dup:  # the few holes claimed twice
            rs = np.flatnonzero(claim == hole)
            pcs = rim_piece[rs]
            drop += pcs[np.argsort(size[pcs])[:-1]].tolist()
        keep = ~np.isin(piece, drop)
        if not keep.any():
            return None, "no scan faces beyond the holes"
        patch = Mesh(scan.vertices, patch.faces[keep], validate=False)
    else:
        return None, "the holes and the patch rims do not pair up"
    patch_faces = patch.faces
    n_kept = kept.n_vertices
    V = np.vstack([kept.vertices, scan.vertices])
    strips = []
    rim_for = dict(zip(claim.tolist(), range(len(rims))))
    for i, loop in enumerate(loops):  # the few holes
        a = np.asarray(loop[::-1], np.int64)  # the hole's rim, seen from the hole
        if i not in rim_for:
            strips.append(np.stack([np.full(len(a) - 2, a[0]), a[1:-1], a[2:]], 1))
            continue
        b = np.asarray(rims[rim_for[i]], np.int64)
        T = zip_loops(V[a], scan.vertices[b])
        ids = np.concatenate([a, n_kept + b])
        strips.append(ids[T])
    T = np.vstack(strips + [patch_faces + n_kept])
    used, inv = np.unique(T, return_inverse=True)
    T = inv.reshape(-1, 3)
    cap = Mesh(V[used], T, validate=False)
    if not (cap.is_manifold and cap.is_consistently_oriented):
        return None, "the strips between the holes and the patches fold"
    hole_v = np.concatenate([np.asarray(l, np.int64) for l in loops])
    quad_area = np.linalg.norm(face_vector_areas(q), axis=1).sum() / q.n_faces
    fill, tube_notes = _tubes(cap, used, n_kept, h) if tube else (_Fill(), [])
    base, made = _assemble(kept, cap, fill, hole_v, quad_area, len(loops))
    why = "" if base is None else instant.check_against(base, scan) or instant._coverage(base, scan)
    if fill.tubes and (base is None or why):
        # the tubes made the patched quads fail a check: pair every patch instead
        tube_notes.append(f"tubes dropped: the patched quads had {why or made}")
        fill = _Fill()
        base, made = _assemble(kept, cap, fill, hole_v, quad_area, len(loops))
        why = "" if base is None else instant.check_against(base, scan) or instant._coverage(base, scan)
    if base is None:
        return None, made
    if why:
        return None, f"the patched quads have {why}"
    said = f"; {'; '.join(tube_notes)}" if tube_notes else ""
    return base, (f"{lost.size} scan vertices Instant Meshes lost: {int(cut.sum())} quads near them cut, "
                  f"{len(loops)} hole(s) filled with {made}{said}")


class _Fill:
    """How the patches of a hybrid base are filled besides pairing.

    ``tubes``: ``[(ring, points, quads, faces)]``, ``ring`` the ids of a tube's first ring in
    the base (ids below the kept quads' vertex count are theirs; from there on, rows of
    ``ring_points``), ``faces`` the mask of the patch faces (of ``cap``) the tube replaces;
    ``ring_points``: the rings split-off tubes start from (:func:`mr.remesh.tubes.split_tubes`);
    ``extra``: triangles to pair in place of the replaced faces (ids into the patch triangles'
    vertices, then ``ring_points``); ``whole``: how many patches a tube fills alone."""

    def __init__(self):
        self.tubes, self.ring_points, self.extra, self.whole = [], np.zeros((0, 3)), np.zeros((0, 3), np.int64), 0


def _tubes(cap: Mesh, used, n_kept: int, h: float):
    """Quad tubes for the patches of ``cap`` that are tube-like (:func:`mr.remesh.tubes.tube_fill`)
    or have tube-like parts (:func:`mr.remesh.tubes.split_tubes`): a :class:`_Fill` and notes
    on the patches left to pairing.

    ``cap`` is the triangles filling the holes (strips and scan triangles), its vertex ``i``
    being ``used[i]`` of the kept quads' vertices followed by the scan's (``n_kept`` of the
    former); a patch is one of its edge-connected components."""

    lab = face_components(cap)
    fill, notes = _Fill(), []
    rings, extra, n_ring = [], [], 0
    for c in range(int(lab.max()) + 1):  # a Python loop over the few patches
        mask = lab == c
        faces = cap.faces[mask]
        ids, inv = np.unique(faces, return_inverse=True)
        sub = Mesh(cap.vertices[ids], inv.reshape(-1, 3), validate=False)
        loops = instant.boundary_loops(sub)
        chi = sub.n_vertices - sub.n_edges + sub.n_faces
        if loops is None or len(loops) != 1 or chi != 1:
            notes.append(f"a patch with {0 if loops is None else len(loops)} rim(s) and Euler characteristic "
                         f"{chi} paired (not a disk)")
            continue
        rim = np.asarray(loops[0], np.int64)
        glob = used[ids[rim]]
        if np.any(glob >= n_kept):  # (the rim is not all the hole's: no tube can continue it)
            notes.append("a patch whose rim is not a hole's paired")
            continue
        points, quads, why = tube_fill(sub.vertices, sub.faces, rim, h)
        if points is not None:
            fill.tubes.append((glob, points, quads, mask))
            fill.whole += 1
            continue
        # not one tube: tubes cut off it where its level loops allow, the rest paired
        V, rest, split, said = split_tubes(sub.vertices, sub.faces, rim, h)
        if V is None:
            notes.append(f"a patch paired: {why}")
            continue
        m = sub.n_vertices
        fill.tubes += [(n_kept + n_ring + ring - m, points, quads, mask) for ring, points, quads in split]
        rings.append(V[m:])
        # the rest's ids: the patch's own vertices as cap's, its rings' after all of cap's
        extra.append(np.where(rest < m, ids[np.minimum(rest, m - 1)], cap.n_vertices + n_ring + rest - m))
        n_ring += len(V) - m
        notes.append(f"a patch with {said}, the rest paired (as one tube: {why})")
    if rings:
        fill.ring_points, fill.extra = np.vstack(rings), np.vstack(extra)
    return fill, notes


def _assemble(kept: Mesh, cap: Mesh, fill: _Fill, hole_v, quad_area: float, n_holes: int):
    """The hybrid base: ``kept``'s faces, then the paired patches (the faces of ``cap`` no
    tube replaces and ``fill.extra``, decimated with their rims kept and paired), then the
    tubes; ``(mesh, what)`` or ``(None, why)``."""
    from scipy.spatial import cKDTree

    from .pairing import pair_triangles

    n_kept = kept.n_vertices
    tubes, R = fill.tubes, fill.ring_points
    pieces_V, pieces_idx, pieces_off = [kept.vertices, R], [kept.face_indices], [kept.face_offsets]
    n_v, n_c = n_kept + len(R), int(kept.face_offsets[-1])
    rest = np.ones(cap.n_faces, bool)
    for _, _, _, faces in tubes:
        rest &= ~faces
    what = []
    if rest.any() or len(fill.extra):
        used, inv = np.unique(np.vstack([cap.faces[rest], fill.extra]), return_inverse=True)
        left = Mesh(np.vstack([cap.vertices, R])[used], inv.reshape(-1, 3), validate=False)
        area = np.linalg.norm(face_vector_areas(left), axis=1).sum()
        want = max(n_holes - fill.whole, int(round(2 * area / quad_area)))
        dec = _decimate_keeping_rim(left.vertices, left.faces, want)
        if dec is None:
            return None, "the patches could not be decimated with their rims kept"
        paired = pair_triangles(dec)
        excess = paired.n_faces * quad_area / max(area, 1e-300)
        if excess > PAIRED_EXCESS:
            # one correction to the quads' density (the triangles left unpaired made it denser)
            dec2 = _decimate_keeping_rim(left.vertices, left.faces,
                                         max(n_holes - fill.whole, int(round(want * PAIRED_EXCESS / excess))))
            if dec2 is not None:
                paired = pair_triangles(dec2)
        # glue: the patches' rim vertices are the kept quads' hole vertices and the rings'
        _, k = cKDTree(np.vstack([kept.vertices[hole_v], R])).query(paired.vertices)
        glue = np.concatenate([hole_v, n_kept + np.arange(len(R))])
        rim = paired.is_boundary_vertex
        new_id = np.full(paired.n_vertices, -1, np.int64)
        new_id[rim] = glue[k[rim]]
        new_id[~rim] = n_v + np.arange(int((~rim).sum()))
        pieces_V.append(paired.vertices[~rim])
        pieces_idx.append(new_id[paired.face_indices])
        pieces_off.append(n_c + paired.face_offsets[1:])
        n_v += int((~rim).sum())
        n_c += int(paired.face_offsets[-1])
        what.append(f"{paired.n_faces} paired faces")
    for glob, points, quads, _ in tubes:  # the few tubes
        k = len(glob)
        ids = np.where(quads < k, glob[np.minimum(quads, k - 1)], n_v + quads - k)
        pieces_V.append(points)
        pieces_idx.append(ids.ravel())
        pieces_off.append(n_c + 4 * np.arange(1, len(quads) + 1))
        n_v += len(points)
        n_c += 4 * len(quads)
    if tubes:
        what.append(f"{len(tubes)} quad tube(s) of {sum(len(t[2]) for t in tubes)} quads")
    pieces_off[0] = np.asarray(pieces_off[0])
    base = Mesh.from_flat(np.vstack(pieces_V), np.concatenate(pieces_idx),
                          np.concatenate(pieces_off), validate=False)
    return base, " and ".join(what)
