"""Off-screen pictures of meshes with pyvista: panels side by side, one small PNG.

The one home of off-screen mesh rendering: :mod:`mr.figures` (the paper's figures) and the
Figure-13 pipeline of ``mr demo`` (:mod:`mr.editor.pipeline`) both draw with
:func:`render_panels`. Nothing here imports matplotlib directly: per-vertex colours can be given
as RGB (:func:`colormap` interpolates a list of colours with numpy), so the demo needs pyvista
only. pyvista renders off screen on machines with no display (docs/design.md §9).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ._core.files import atomic_path

__all__ = ["render_panels", "colormap", "egl_without_display"]


def _hex_rgb(color: str) -> np.ndarray:
    c = color.lstrip("#")
    return np.array([int(c[i:i + 2], 16) for i in (0, 2, 4)], dtype=np.float64)


def colormap(values, colors, clim=(0.0, 1.0)) -> np.ndarray:
    """Per-value RGB colours, linear between equally spaced hex ``colors`` (no matplotlib).

    Parameters
    ----------
    values : (n,) float
    colors : sequence of str
        ``"#rrggbb"`` stops, the first at ``clim[0]``, the last at ``clim[1]``.
    clim : (float, float)
        Value range; values outside are clamped.

    Returns
    -------
    (n, 3) uint8

    Examples
    --------
    >>> colormap([0.0, 0.5, 1.0], ["#000000", "#ffffff"]).tolist()
    [[0, 0, 0], [128, 128, 128], [255, 255, 255]]
    """
    v = np.asarray(values, dtype=np.float64).ravel()
    lo, hi = clim
    t = np.clip((v - lo) / (hi - lo if hi > lo else 1.0), 0.0, 1.0)
    stops = np.array([_hex_rgb(c) for c in colors])
    x = np.linspace(0.0, 1.0, len(stops))
    rgb = np.column_stack([np.interp(t, x, stops[:, k]) for k in range(3)])
    return np.round(rgb).astype(np.uint8)


def _write_png(img, path: Path) -> None:
    """Write an (h, w, 3) uint8 image as a 256-colour palette PNG (renders shrink ~3×, which
    keeps every figure under 200 KB; shading gradients survive with median-cut colours)."""
    from PIL import Image  # a dependency of pyvista

    Image.fromarray(np.asarray(img, dtype=np.uint8)).quantize(colors=256, method=0).save(
        path, optimize=True)


def render_panels(panels, path, *, size=(300, 300), camera=None, zoom: float = 1.0,
                  columns: int | None = None) -> Path:
    """Render meshes off screen into one PNG, one panel per mesh, each with its title.

    Parameters
    ----------
    panels : list of dict
        Each dict has ``mesh`` (:class:`mr.Mesh`) and optional keys: ``title`` (str);
        ``colors`` ((n, 3) uint8 RGB per vertex, e.g. from :func:`colormap`); or ``scalars``
        ((n,) float per vertex) with ``cmap`` (a colormap name, drawn by pyvista) and ``clim``;
        else ``color`` (str, one colour); ``edges`` (bool, draw the edges, default True);
        ``points`` ((p, 3) float, highlighted as spheres) with ``points_color`` and
        ``point_size``; ``camera`` and ``zoom`` (override the shared ones).
    path : str or Path
        PNG file to write (its folder is created).
    size : (int, int)
        Pixel size of one panel.
    camera : list or str, optional
        pyvista camera position shared by the panels (default: isometric view of each).
    zoom : float
        Camera zoom shared by the panels.
    columns : int, optional
        Panels per row (default: all in one row).

    Returns
    -------
    Path
        ``path``, a palette PNG (small: pictures of the paper's figures stay under 200 KB).

    Examples
    --------
    >>> import tempfile, pathlib, mr
    >>> m = mr.shapes.torus(6, 4)
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "torus.png"
    >>> render_panels([dict(mesh=m, title="torus"),
    ...                dict(mesh=m, colors=colormap(m.vertices[:, 2], ["#1f4e9c", "#e4572e"], (-0.4, 0.4)))],
    ...               out, size=(160, 120)).stat().st_size > 0
    True
    """
    egl_without_display()
    import pyvista as pv

    pv.OFF_SCREEN = True
    cols = columns or len(panels)
    rows = -(-len(panels) // cols)
    pl = pv.Plotter(off_screen=True, shape=(rows, cols),
                    window_size=(size[0] * cols, size[1] * rows), border=False)
    try:
        for i, p in enumerate(panels):
            pl.subplot(i // cols, i % cols)
            pl.set_background("white")
            pd = p["mesh"].to_pyvista()
            kw = dict(show_edges=p.get("edges", True), edge_color="#444444", line_width=0.4,
                      smooth_shading=False, lighting=True)
            if p.get("colors") is not None:
                pd.point_data["rgb"] = np.asarray(p["colors"], dtype=np.uint8).reshape(-1, 3)
                pl.add_mesh(pd, scalars="rgb", rgb=True, **kw)
            elif p.get("scalars") is not None:
                pd.point_data["s"] = np.asarray(p["scalars"], float).ravel()
                pl.add_mesh(pd, scalars="s", cmap=p.get("cmap", "viridis"), clim=p.get("clim"),
                            show_scalar_bar=False, **kw)
            else:
                pl.add_mesh(pd, color=p.get("color", "#e3d7bd"), **kw)
            if p.get("points") is not None and len(p["points"]):
                pl.add_points(np.asarray(p["points"], float), color=p.get("points_color", "red"),
                              point_size=p.get("point_size", 5), render_points_as_spheres=True)
            if p.get("title"):
                pl.add_text(p["title"], font_size=9, position="upper_edge", color="black")
            cam = p.get("camera", camera)
            if cam is not None:
                pl.camera_position = cam
            else:
                pl.view_isometric()
            pl.camera.zoom(p.get("zoom", zoom))
        img = pl.screenshot(None, return_img=True)
    finally:
        pl.close()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path, "picture") as tmp:
        _write_png(img, tmp)
    return path


def egl_without_display() -> None:
    """With no X server, have VTK open its EGL window directly (off-screen rendering) instead
    of trying X first and failing over with a "bad X server connection" warning.

    Examples
    --------
    >>> egl_without_display()
    """
    import os

    if not os.environ.get("DISPLAY"):
        os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
