"""Off-screen pictures of meshes with pyvista (panels side by side, one PNG)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .mesh import Mesh

__all__ = ["render_panels"]


def render_panels(panels, path, *, columns=None, size=(420, 420), camera=None, edges=True):
    """Render meshes into one PNG, one panel per mesh, with titles.

    Parameters
    ----------
    panels : list of dict
        Each dict has ``mesh`` (Mesh) and optional ``title`` (str), ``scalars`` ((n,) float per
        vertex, coloured), ``color`` (str), ``points`` ((p, 3) float highlighted as spheres),
        ``points_color`` (str), ``cage`` (Mesh drawn as a wireframe).
    path : str or Path
        PNG file to write.
    columns : int, optional
        Panels per row (default: all in one row).
    size : (int, int)
        Pixel size of one panel.
    camera : list or str, optional
        pyvista camera position shared by all panels (default: the first mesh's isometric view).

    Returns
    -------
    Path
    """
    import pyvista as pv

    n = len(panels)
    cols = columns or n
    rows = int(np.ceil(n / cols))
    pl = pv.Plotter(off_screen=True, shape=(rows, cols), window_size=(size[0] * cols, size[1] * rows), border=False)
    for i, panel in enumerate(panels):
        pl.subplot(i // cols, i % cols)
        mesh: Mesh = panel["mesh"]
        pd = mesh.to_pyvista()
        kw = dict(show_edges=edges and mesh.n_faces < 40000, edge_color="#555555", line_width=0.5, smooth_shading=False)
        if panel.get("scalars") is not None:
            pd.point_data["s"] = np.asarray(panel["scalars"], float)
            pl.add_mesh(pd, scalars="s", cmap=panel.get("cmap", "viridis"), show_scalar_bar=False, **kw)
        else:
            pl.add_mesh(pd, color=panel.get("color", "#d8c9a8"), **kw)
        if panel.get("cage") is not None:
            pl.add_mesh(panel["cage"].to_pyvista(), style="wireframe", color="#1f4e9c", line_width=1.5)
        if panel.get("points") is not None and len(panel["points"]):
            pl.add_points(np.asarray(panel["points"], float), color=panel.get("points_color", "red"),
                          point_size=panel.get("point_size", 8), render_points_as_spheres=True)
        if panel.get("title"):
            pl.add_text(panel["title"], font_size=10, position="upper_edge")
        if camera is not None:
            pl.camera_position = camera
        else:
            pl.view_isometric()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    pl.screenshot(str(path))
    pl.close()
    return path
