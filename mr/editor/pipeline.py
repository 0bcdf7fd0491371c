"""The paper's Figure-13 pipeline, scripted: what ``mr demo`` runs and :mod:`mr.figures` draws.

(a) a fine mesh F; (b) reverse Catmull–Clark, coarse C̃ plus local-frame details; (c) local
fairing C = S C̃ (Eq. 17); (d) an edit of the smooth coarse mesh; (e) the local inverse
C̃' = S⁻¹ C' (Eq. 18); (f) Catmull–Clark plus details back to full resolution, updated
incrementally by :class:`mr.Editor` (docs/design.md §1, §7). :func:`figure13` computes it,
:func:`render_figure13` draws panels a–f with pyvista only (no matplotlib).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .editor import Editor

__all__ = ["figure13", "render_figure13"]

_RED = "#c0392b"
_HEAT = ("#e3d7bd", "#f5c26b", "#e4572e", "#7a1020")  # beige: did not move; dark red: moved most
_CAMERA = "xy"


def _untimed(label, fn):
    return fn()


def figure13(mesh="bunny_semiregular", levels: int = 2, omega: float = 0.5, iterations: int = 1, *,
             radius: float = 2.5, amount: float = 0.08, timer=None) -> dict:
    """Figure 13's pipeline (§5.2): build the editor, make the edit, check it.

    (a) the fine mesh F; (b) ``levels`` × reverse Catmull–Clark, coarse C̃ plus local-frame
    details (:func:`mr.decompose`); (c) local fairing C = S C̃ (Eq. 17, :class:`mr.LocalFairing`);
    (d) an edit of the smooth coarse mesh: the vertex farthest along ``(0, 1, −0.3)`` (on the
    bunny, the tip of an ear) and its rings within ``radius`` move by ``amount`` × the
    bounding-box diagonal along the direction from the centroid, with the falloff of
    :meth:`mr.Editor.move_region`; (e) the local inverse C̃' = S⁻¹ C' (Eq. 18); (f) Catmull–Clark
    plus details back to full resolution, updated incrementally.

    Parameters
    ----------
    mesh : str or Mesh
        A name for :func:`mr.datasets.load_data` (default: the shipped 19 202-vertex bunny) or
        an all-quad Mesh with ``levels`` levels of subdivision connectivity (e.g. the 8 002-vertex
        ``"airplane_semiregular"`` for a quicker run).
    levels, omega, iterations :
        Passed to :class:`mr.Editor` (``details="local"``; ``omega`` is the mesh ω of Eq. 17).
    radius : float
        Falloff radius of the edit in rings of the coarse mesh.
    amount : float
        Handle displacement as a fraction of the fine mesh's bounding-box diagonal.
    timer : callable, optional
        ``timer(label, fn) -> fn()``, called around each stage (the CLI prints timings with it).

    Returns
    -------
    dict
        ``fine`` (input Mesh), ``editor`` (:class:`mr.Editor` after the edit), ``coarse0``,
        ``smooth0`` (Meshes C̃ and C before the edit), ``center`` (int), ``delta`` ((3,)),
        ``edited`` (smooth-coarse ids moved), ``edit`` (:class:`mr.editor.EditResult`),
        ``before``, ``after`` ((n, 3) fine positions), ``displacement`` ((n,) ‖after − before‖),
        ``moved`` (fine ids whose position changed at all), ``untouched`` (fine ids outside the
        recomputed support), ``untouched_identical`` (bool: they are bit-identical),
        ``full_error`` (max |incremental − full recompute| / diagonal).

    Examples
    --------
    >>> d = figure13("airplane_semiregular")
    >>> d["untouched_identical"], bool(d["full_error"] < 1e-12)
    (True, True)
    """
    from ..datasets import load_data

    timer = timer or _untimed
    if isinstance(mesh, str):
        name = mesh
        mesh = timer(f"(a) read data/{name}.ply", lambda: load_data(name))
    fine = mesh
    ed = timer(f"(b,c) reverse CC x{levels} + local fairing", lambda: Editor(
        fine, levels=levels, omega=omega, iterations=iterations, details="local"))
    before = ed.fine.vertices
    coarse0, smooth0 = ed.coarse, ed.smooth
    S = smooth0.vertices
    center = int(np.argmax(S @ np.array([0.0, 1.0, -0.3])))
    out = S[center] - S.mean(axis=0)
    delta = amount * fine.bbox_diagonal * out / np.linalg.norm(out)
    timer(f"(d,e,f) edit vertex {center} (+{int(np.ceil(radius)) - 1}-ring falloff), S^-1, CC",
          lambda: ed.move_region(center, delta, radius))
    edit = ed.last_edit
    after = ed.fine.vertices
    moved = np.flatnonzero(np.any(after != before, axis=1))
    untouched = np.setdiff1d(np.arange(fine.n_vertices), edit.changed)
    full = timer("full recompute (for comparison)", ed.full_recompute)
    return dict(
        fine=fine, editor=ed, coarse0=coarse0, smooth0=smooth0, center=center, delta=delta,
        edited=np.flatnonzero(np.any(ed.smooth.vertices != S, axis=1)), edit=edit,
        before=before, after=after,
        displacement=np.linalg.norm(after - before, axis=1), moved=moved, untouched=untouched,
        untouched_identical=bool(np.array_equal(after[untouched], before[untouched])),
        full_error=float(np.abs(full.vertices - after).max() / fine.bbox_diagonal),
    )


def render_figure13(data: dict, path) -> Path:
    """Figure 13, panels a–f, as one PNG (pyvista off screen, :func:`mr.render.render_panels`).

    (a) fine mesh, (b) reverse Catmull–Clark (coarse C̃), (c) local fairing C = S C̃, (d) the
    edited smooth mesh (red: the moved vertices), (e) the local inverse S⁻¹ C' (Eq. 18),
    (f) Catmull–Clark plus details, fine vertices coloured by √displacement (beige:
    bit-identical, did not move).

    Parameters
    ----------
    data : dict
        A result of :func:`figure13`.
    path : str or Path
        The PNG to write (1200 × 500 pixels).

    Returns
    -------
    Path

    Examples
    --------
    >>> import tempfile, pathlib
    >>> png = render_figure13(figure13("airplane_semiregular"), pathlib.Path(tempfile.mkdtemp()) / "f13.png")
    >>> png.read_bytes()[:4] == b"\\x89PNG"
    True
    """
    from ..render import colormap, render_panels

    d = data
    ed = d["editor"]
    n, k = d["fine"].n_vertices, d["moved"].size
    # every moved vertex visibly off the background (0.3), then √ of the displacement: the
    # support's rim moves by ~1e-4 of the tip, invisible on a linear scale
    disp = d["displacement"]
    shade = np.zeros(n)
    if k:
        shade[d["moved"]] = 0.3 + 0.7 * np.sqrt(disp[d["moved"]] / disp.max())
    panels = [
        dict(mesh=d["fine"], title=f"(a) fine mesh, {n} vertices", edges=False),
        dict(mesh=d["coarse0"], title=f"(b) reverse Catmull-Clark x{ed.levels}"),
        dict(mesh=d["smooth0"], title="(c) local fairing S"),
        dict(mesh=ed.smooth, points=ed.smooth.vertices[d["edited"]], points_color=_RED,
             point_size=6, title=f"(d) edit: {d['edited'].size} smooth vertices"),
        dict(mesh=ed.coarse, title=f"(e) local inverse S^-1: {d['edit'].coarse_changed.size} change"),
        dict(mesh=ed.fine, colors=colormap(shade, _HEAT), edges=False,
             title=f"(f) CC + details: {k} of {n} move"),
    ]
    return render_panels(panels, path, size=(400, 250), camera=_CAMERA, zoom=1.3, columns=3)
