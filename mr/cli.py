"""The ``mr`` command line: ``mr demo``, ``mr subdivide``."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path


def _demo(args):
    import numpy as np

    import mr
    from mr import datasets
    from mr.render import render_panels

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    base = datasets.quad_scan("bunny", 1000)
    t1 = time.perf_counter()
    levels = [base] + [mr.catmull_clark(base, k) for k in (1, 2)]
    t2 = time.perf_counter()
    print(f"base: {base} ({t1 - t0:.2f} s)")
    for k, m in enumerate(levels[1:], 1):
        print(f"Catmull–Clark level {k}: {m}")
    print(f"subdivision: {t2 - t1:.3f} s")
    png = render_panels(
        [{"mesh": m, "title": f"level {k}" if k else "base (quad-paired scan)"} for k, m in enumerate(levels)],
        out / "catmull_clark.png",
    )
    mr.write_mesh(out / "bunny_cc2.ply", levels[-1])
    print(f"wrote {png} and {out / 'bunny_cc2.ply'}")
    del np
    return 0


def main(argv=None):
    parser = argparse.ArgumentParser(prog="mr", description="multiresolution editing with local fairing and local inverse")
    sub = parser.add_subparsers(dest="command", required=True)
    d = sub.add_parser("demo", help="run the demo on the mesh shipped in data/ and write pictures")
    d.add_argument("--out", default="out/demo")
    d.set_defaults(func=_demo)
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
