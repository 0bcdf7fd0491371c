"""The ``mr`` command line: ``mr demo``, ``mr edit``, ``mr view``, ``mr figures``, ``mr analysis``."""

from __future__ import annotations

import argparse
import sys
import time


def progress_printer(stream=None, prefix="mr"):
    """A ``progress`` callable for :class:`mr.Editor`: print each build stage with the elapsed time.

    Parameters
    ----------
    stream : file, optional
        Where to print (default: ``sys.stderr`` at call time).
    prefix : str
        Put before each line.

    Returns
    -------
    callable(message: str)
        Prints ``"<prefix> [  1.23 s] <message>"`` (seconds since the printer was made), flushed.

    Examples
    --------
    >>> import io
    >>> out = io.StringIO(); say = progress_printer(out)
    >>> say("decompose"); out.getvalue()  # doctest: +ELLIPSIS
    'mr [   0.00 s] decompose\\n'
    """
    t0 = time.perf_counter()

    def say(message: str) -> None:
        print(f"{prefix} [{time.perf_counter() - t0:7.2f} s] {message}", file=stream or sys.stderr, flush=True)

    return say


def _timed(label, fn, log):
    t = time.perf_counter()
    out = fn()
    log.append((label, time.perf_counter() - t))
    print(f"  {label:<54s} {log[-1][1] * 1e3:9.1f} ms", flush=True)
    return out


def _demo(args):
    """Figure 13 on the bunny shipped in data/: decompose, fair, edit, inverse, reconstruct.

    Runs :func:`mr.editor.figure13` and draws it with :func:`mr.editor.render_figure13`
    (pyvista only: matplotlib, an optional extra, is not needed).
    """
    import mr
    from mr._core.files import output_folder
    from mr.editor import figure13, render_figure13

    out = output_folder(args.out, "demo's output folder")
    log = []
    print("Figure 13: multiresolution editing with local fairing and local inverse")
    d = figure13("bunny_semiregular", levels=args.levels, omega=args.omega,
                 iterations=args.iterations, timer=lambda label, fn: _timed(label, fn, log))
    fine, ed, edit = d["fine"], d["editor"], d["edit"]
    n, k = fine.n_vertices, d["moved"].size
    if not d["untouched_identical"]:
        raise AssertionError("vertices outside the support moved")
    print(f"  fine mesh: {fine}")
    print(f"  edited smooth-coarse vertices: {d['edited'].size} of {ed.smooth.n_vertices}")
    print(f"  coarse vertices changed by S^-1: {edit.coarse_changed.size}")
    print(f"  fine vertices changed: {k} of {n} ({100 * k / n:.1f}%); the other {n - k} are bit-identical")
    print(f"  the incremental update (timed above) equals the full recompute to {d['full_error']:.1e} (relative)")
    png = _timed("render panels a-f", lambda: render_figure13(d, out / "figure13.png"), log)
    mr.write_mesh(out / "edited.ply", ed.fine)
    ed.save(out / "session.npz")
    print(f"wrote {png}, {out / 'edited.ply'}, {out / 'session.npz'}")
    return 0


def _moves(raw):
    """The ``--move ID DX DY DZ`` arguments as (id, (3,) delta) pairs, checked before any work."""
    import numpy as np

    from mr.errors import ParameterError

    moves = []
    for mv in raw or []:
        try:
            vid, d = int(mv[0]), np.array([float(x) for x in mv[1:]])
        except ValueError:
            raise ParameterError(f"--move needs an integer vertex id and three numbers, got {' '.join(mv)!r}") from None
        if not np.isfinite(d).all():
            raise ParameterError(f"--move {' '.join(mv)}: the offset must be finite")
        moves.append((vid, d))
    return moves


def _check_output(path):
    """Refuse an output path that cannot be written before the build (its format and folder)."""
    from mr._core.files import check_destination
    from mr.io import mesh_format

    mesh_format(path)
    check_destination(path, "mesh file")


def _edit(args):
    import mr
    from mr.editor import Editor

    from mr._core.validation import check_int

    moves = _moves(args.move)
    # refused before the mesh is read (with --levels max the editor checks it after the build)
    check_int(args.level, "level", 0, args.levels if args.levels != "max" else None)
    _check_output(args.output)
    fine = mr.read_mesh(args.input)
    ed = Editor(fine, levels=args.levels, omega=args.omega, iterations=args.iterations,
                progress=progress_printer(), **_prepare(args))
    what = "smooth-coarse vertex" if args.level == 0 else f"vertex of level {args.level}"
    for vid, d in moves:
        ed.move([vid], d, level=args.level)
        e = ed.last_edit
        print(f"moved {what} {vid} by {d.tolist()}: {e.changed.size} fine vertices changed "
              f"in {e.seconds * 1e3:.2f} ms")
    mr.write_mesh(args.output, ed.fine)
    print(f"wrote {args.output}")
    return 0


def _view(args):
    import mr
    from mr._core.validation import check_int
    from mr.editor import Editor
    from mr.viewer import check_display, check_screenshot_path, check_start, view

    # everything that can be refused is, before the mesh is read and the editor built
    # (with --levels max the number is known after the build: the viewer checks the level then)
    check_start(args.level if args.levels != "max" else 0, args.brush,
                check_int(args.levels, "levels", 1) if args.levels != "max" else 1)
    if args.screenshot is not None:  # (an empty name is a bad path, not a request for a window)
        check_screenshot_path(args.screenshot)
    else:
        check_display()
    say = progress_printer()
    say(f"reading {args.input}")
    fine = mr.read_mesh(args.input)
    say(f"read {fine}; building the editor ({args.levels} levels)")
    ed = Editor(fine, levels=args.levels, omega=args.omega, iterations=args.iterations, progress=say,
                **_prepare(args))
    say("opening the viewer")
    kw = dict(level=args.level, brush=args.brush, up=args.up)
    if args.screenshot is not None:
        v = view(ed, off_screen=True, **kw)
        v.screenshot(args.screenshot)
        print(f"wrote {args.screenshot}")
    else:
        view(ed, **kw)
    return 0


def _levels(text: str):
    """``--levels``: a positive integer or ``max``."""
    if text.strip().lower() == "max":
        return "max"
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer or max, got {text!r}")
    return n


def _prepare(args) -> dict:
    """How a mesh without subdivision connectivity gets in (``mr.semi_regular``): ``--remesh N``
    remeshes to N fine quads, ``--subdivide`` makes the mesh itself the coarsest level, and
    otherwise ``auto`` keeps, subdivides or remeshes by what the mesh is."""
    if args.remesh is not None:
        return dict(prepare="remesh", target_faces=args.remesh)
    return dict(prepare="subdivide" if args.subdivide else "auto")


def _analysis(args):
    from mr.analysis import tables

    print(tables())
    return 0


def _figures(args):
    from mr import figures

    try:
        for p in figures.write_all(args.out_dir):
            print(p)
    except ModuleNotFoundError as exc:
        if (exc.name or "").partition(".")[0] != "matplotlib":  # the plots; not a library dependency
            raise
        print("mr figures draws its plots with matplotlib, which is not installed; "
              "install it with: pip install 'mr[notebooks]'", file=sys.stderr)
        return 2
    return 0


def main(argv=None) -> int:
    """The ``mr`` console script: ``mr demo``, ``mr edit``, ``mr view``, ``mr figures``.

    Parameters
    ----------
    argv : list of str, optional
        Arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit status: 0, or 2 after a one-line ``mr: error: ...`` for a bad mesh, file or
        parameter (:class:`mr.MeshError`, FileNotFoundError).

    Examples
    --------
    >>> import tempfile, pathlib, mr
    >>> out = pathlib.Path(tempfile.mkdtemp())
    >>> mr.write_mesh(out / "in.ply", mr.catmull_clark(mr.shapes.torus(6, 4)))
    >>> main(["edit", str(out / "in.ply"), str(out / "out.ply"), "--levels", "1",
    ...       "--move", "0", "0", "0", "0.1"])  # doctest: +ELLIPSIS
    moved smooth-coarse vertex 0 by [0.0, 0.0, 0.1]: ... fine vertices changed in ... ms
    wrote ...out.ply
    0
    """
    formats = "mesh formats: .obj .ply .off .vtk .vtp (by the file's suffix)"
    parser = argparse.ArgumentParser(prog="mr", description="multiresolution editing with local fairing and "
                                     "local inverse (Sadeghi & Samavati, GI 2013)", epilog=formats)
    sub = parser.add_subparsers(dest="command", required=True)
    d = sub.add_parser("demo", help="run the Figure-13 demo on the bunny shipped in data/ and write pictures",
                       description="Figure 13 on the shipped bunny: decompose, fair, edit, local inverse, reconstruct; "
                                   "writes figure13.png, edited.ply and session.npz")
    d.add_argument("--out", default="out/demo", help="folder for the pictures, the edited mesh and the session; default %(default)s")
    d.add_argument("--levels", type=int, default=2, help="Catmull-Clark levels to reverse; default %(default)s")
    d.add_argument("--omega", type=float, default=0.5, help="mesh fairing omega (Eq. 17); default %(default)s")
    d.add_argument("--iterations", type=int, default=1, help="fairing iterations; default %(default)s")
    d.set_defaults(func=_demo)
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--levels", type=_levels, default=2,
                        help="Catmull-Clark levels to reverse (a number, or max: as many as the mesh has, 2 over "
                             "a mesh that is subdivided or remeshed first); "
                             "default %(default)s")
    common.add_argument("--omega", type=float, default=0.5, help="mesh fairing omega (Eq. 17); default %(default)s")
    common.add_argument("--iterations", type=int, default=1, help="fairing iterations; default %(default)s")
    how = common.add_mutually_exclusive_group()
    how.add_argument("--remesh", type=int, metavar="N",
                     help="remesh the input into a semi-regular mesh of about N fine quads first "
                          "(default for a triangle mesh: 20000)")
    how.add_argument("--subdivide", action="store_true",
                     help="use the input itself as the coarsest level (an artist's base mesh)")
    e = sub.add_parser("edit", parents=[common], epilog=formats,
                       help="apply scripted moves to a mesh and write the result",
                       description="Build the editor of a mesh (kept, subdivided or remeshed by what it is), "
                                   "move vertices of one level and write the fine mesh.")
    e.add_argument("input", help="mesh to edit")
    e.add_argument("output", help="where to write the edited fine mesh")
    e.add_argument("--move", nargs=4, action="append", metavar=("ID", "DX", "DY", "DZ"),
                   help="move vertex ID of the edited level by (DX, DY, DZ); repeatable")
    e.add_argument("--level", type=int, default=0,
                   help="level the moves edit (0: the smooth coarse mesh, LEVELS: the fine mesh; the levels "
                        "between absorb a finer edit in their details); default %(default)s")
    e.set_defaults(func=_edit)
    v = sub.add_parser("view", parents=[common], epilog=formats,
                       help="open the interactive editor", description="Open the interactive editor of a mesh "
                       "(keys and mouse: shown in the window and in mr.viewer's documentation).")
    v.add_argument("input", help="mesh to edit")
    v.add_argument("--level", type=int, default=0, help="level edited first (0: the smooth coarse mesh); default %(default)s")
    v.add_argument("--brush", type=int, default=1, help="brush radius in rings (1: a single vertex); default %(default)s")
    v.add_argument("--up", choices=("x", "y", "z"), help="the model's up axis (default: guessed, y unless it stands along z)")
    v.add_argument("--screenshot", help="render off screen to this image (.png, .jpg, .bmp, .tif) instead of opening a window")
    v.set_defaults(func=_view)
    a = sub.add_parser("analysis", help="print the subdivision-scheme tables of docs/analysis.md (Appendix A)")
    a.set_defaults(func=_analysis)
    f = sub.add_parser("figures", help="write every figure of the paper as PNG")
    f.add_argument("out_dir", help="folder for the PNGs")
    f.set_defaults(func=_figures)
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except Exception as exc:  # the CLI reports errors as one line, not a traceback
        from mr.errors import MeshError

        # (OSError: what the system says of a path, a disk or a permission; not a bug of mr's)
        if isinstance(exc, (MeshError, OSError)):
            print(f"mr: error: {exc}", file=sys.stderr)
            return 2
        raise


if __name__ == "__main__":
    sys.exit(main())
