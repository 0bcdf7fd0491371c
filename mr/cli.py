"""The ``mr`` command line: ``mr demo``, ``mr edit``, ``mr view``, ``mr figures``."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path


def _timed(label, fn, log):
    t = time.perf_counter()
    out = fn()
    log.append((label, time.perf_counter() - t))
    print(f"  {label:<44s} {log[-1][1] * 1e3:9.1f} ms", flush=True)
    return out


def _demo(args):
    """Figure 13 on the bunny shipped in data/: decompose, fair, edit, inverse, reconstruct."""
    import numpy as np

    import mr
    from mr.editor import Editor
    from mr.render import render_panels

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    log = []
    print("Figure 13: multiresolution editing with local fairing and local inverse")
    fine = _timed("(a) read data/bunny_semiregular.ply", lambda: mr.datasets.load_data("bunny_semiregular"), log)
    print(f"      fine mesh: {fine}")
    ed = _timed(f"(b,c) reverse CC x{args.levels} + local fairing", lambda: Editor(
        fine, levels=args.levels, omega=args.omega, iterations=args.iterations, details="local"), log)
    before = ed.fine.vertices.copy()
    coarse0, smooth0 = ed.coarse.copy(), ed.smooth.copy()
    # scripted edit: pull the smooth-coarse vertex at the top of the back outwards, with falloff
    n = ed.smooth_mesh.vertices
    center = int(np.argmax(n @ np.array([0.0, 1.0, -0.3])))
    normal = n[center] - n.mean(0)
    delta = 0.08 * fine.bbox_diagonal * normal / np.linalg.norm(normal)
    _timed(f"(d,e,f) edit vertex {center} (+2-ring falloff), S^-1, CC", lambda: ed.move_region(center, delta, 2.5), log)
    edit = ed.last_edit
    after = ed.fine.vertices
    moved = np.flatnonzero(np.any(after != before, axis=1))
    untouched = np.setdiff1d(np.arange(fine.n_vertices), edit.changed)
    assert np.array_equal(after[untouched], before[untouched]), "vertices outside the support moved"
    full = _timed("full recompute (for comparison)", ed.full_recompute, log)
    err = np.abs(full.vertices - after).max() / fine.bbox_diagonal
    print(f"  edited smooth-coarse vertices: {len(ed._history[-1][0])} of {ed.smooth.shape[0]}")
    print(f"  coarse vertices changed by S^-1: {edit.coarse_changed.size}")
    print(f"  fine vertices changed: {moved.size} of {fine.n_vertices} "
          f"({100 * moved.size / fine.n_vertices:.1f}%); the other {fine.n_vertices - moved.size} are bit-identical")
    print(f"  incremental update {edit.seconds * 1e3:.2f} ms; equals the full recompute to {err:.1e} (relative)")
    cm = ed.coarse_mesh
    highlight = np.zeros(fine.n_vertices)
    highlight[moved] = 1
    ed_ids = ed._history[-1][0]
    panels = [
        {"mesh": fine, "title": "(a) fine mesh"},
        {"mesh": cm.with_vertices(coarse0), "title": "(b) reverse Catmull-Clark"},
        {"mesh": cm.with_vertices(smooth0), "title": "(c) local fairing"},
        {"mesh": ed.smooth_mesh, "title": "(d) edited smooth mesh", "points": ed.smooth[ed_ids]},
        {"mesh": cm.with_vertices(ed.coarse), "title": "(e) local inverse"},
        {"mesh": ed.fine, "title": "(f) Catmull-Clark + details", "scalars": highlight, "cmap": ["#d8c9a8", "#e4572e"]},
    ]
    png = _timed("render panels a-f", lambda: render_panels(panels, out / "figure13.png", columns=3, size=(400, 380),
                                                          camera="xy"), log)
    mr.write_mesh(out / "edited.ply", ed.fine)
    ed.save(out / "session.npz")
    print(f"wrote {png}, {out / 'edited.ply'}, {out / 'session.npz'}")
    return 0


def _edit(args):
    import numpy as np

    import mr
    from mr.editor import Editor

    fine = mr.read_mesh(args.input)
    ed = Editor(fine, levels=args.levels, omega=args.omega, iterations=args.iterations)
    moves = args.move or []
    for mv in moves:
        vid, d = int(mv[0]), np.array([float(x) for x in mv[1:]])
        ed.move([vid], d)
        e = ed.last_edit
        print(f"moved smooth-coarse vertex {vid} by {d.tolist()}: {e.changed.size} fine vertices changed "
              f"in {e.seconds * 1e3:.2f} ms")
    mr.write_mesh(args.output, ed.fine)
    print(f"wrote {args.output}")
    return 0


def _view(args):
    import mr
    from mr.editor import Editor
    from mr.viewer import view

    ed = Editor(mr.read_mesh(args.input), levels=args.levels, omega=args.omega, iterations=args.iterations)
    if args.screenshot:
        v = view(ed, off_screen=True)
        v.screenshot(args.screenshot)
        print(f"wrote {args.screenshot}")
    else:
        view(ed)
    return 0


def _figures(args):
    from mr import figures

    for p in figures.write_all(args.out_dir):
        print(p)
    return 0


def main(argv=None):
    parser = argparse.ArgumentParser(prog="mr", description="multiresolution editing with local fairing and local inverse")
    sub = parser.add_subparsers(dest="command", required=True)
    d = sub.add_parser("demo", help="run the demo on the mesh shipped in data/ and write pictures")
    d.add_argument("--out", default="out/demo")
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--levels", type=int, default=2, help="Catmull-Clark levels to reverse")
    common.add_argument("--omega", type=float, default=0.5, help="mesh fairing omega (Eq. 17)")
    common.add_argument("--iterations", type=int, default=1, help="fairing iterations")
    d.add_argument("--levels", type=int, default=2)
    d.add_argument("--omega", type=float, default=0.5)
    d.add_argument("--iterations", type=int, default=1)
    d.set_defaults(func=_demo)
    e = sub.add_parser("edit", parents=[common], help="apply scripted moves to a mesh and write the result")
    e.add_argument("input")
    e.add_argument("output")
    e.add_argument("--move", nargs=4, action="append", metavar=("ID", "DX", "DY", "DZ"),
                   help="move smooth-coarse vertex ID by (DX, DY, DZ); repeatable")
    e.set_defaults(func=_edit)
    v = sub.add_parser("view", parents=[common], help="open the interactive editor")
    v.add_argument("input")
    v.add_argument("--screenshot", help="render off screen to this PNG instead of opening a window")
    v.set_defaults(func=_view)
    f = sub.add_parser("figures", help="write every figure of the paper as PNG")
    f.add_argument("out_dir")
    f.set_defaults(func=_figures)
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except Exception as exc:  # the CLI reports errors as one line, not a traceback
        from mr.errors import MeshError

        if isinstance(exc, (MeshError, FileNotFoundError)):
            print(f"mr: error: {exc}", file=sys.stderr)
            return 2
        raise


if __name__ == "__main__":
    sys.exit(main())
