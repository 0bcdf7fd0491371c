"""Benchmark: banded Sadeghi–Samavati filter banks (mr.filters) against their peers.

Measures one decompose + reconstruct round trip (``C = A F, D = B F, F' = P C + Q D`` on
``(N, 3)`` points) for

* the trial filters (reverse Chaikin / cubic B-spline),
* the smooth filters ``A = S Ã, P = P̃ S⁻¹, B = T B̃, Q = Q̃ T⁻¹`` with the paper's ``S = S1·S2``,
* the Laplacian version (``S = I - λK``, dense ``S⁻¹``, so dense ``P``) where it fits in memory,

as ratios against a plain CSR matvec with the same number of non-zeros as the four smooth
filters together (the speed limit of any sparse implementation), all run in the same process.

Run ``.venv/bin/python bench/bench_filters.py``.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _util import best_of  # noqa: E402

from mr import filters as mf  # noqa: E402


def _round_trip(bank, F):
    C, D = bank.A @ F, bank.B @ F
    return bank.P @ C + bank.Q @ D


def _speed_limit(nnz, N, rng):
    """A random-pattern-free banded CSR matrix (N × N) with about ``nnz`` entries."""
    k = max(1, int(round(nnz / N)))
    offsets = np.arange(k) - k // 2
    rows = np.repeat(np.arange(N), k)
    cols = (rows + np.tile(offsets, N)) % N
    return sp.csr_array((rng.standard_normal(rows.size), (rows, cols)), shape=(N, N))


def main(quick: bool = False) -> str:
    rng = np.random.default_rng(0)
    sizes = [1024, 4096] if quick else [1024, 4096, 65536, 1 << 20]
    repeats = 3 if quick else 7
    lines = [
        "## Multiresolution filter banks (mr.filters)",
        "",
        "One decompose + reconstruct round trip on (N, 3) points (N = 2n fine points, periodic), "
        "best of several runs. `smooth` = paper's S = S1·S2 (ω = 1/4) on the coarse side and "
        "T = S1·S2 (ω = 0.3) on the details; `laplacian` = S = I − K/4 with its dense inverse "
        "(only at n = 1024: forming the dense inverse is O(n³)). Ratios are against one CSR matvec with the same number of non-zeros "
        "as the four smooth filters (the sparse speed limit), measured in the same run.",
        "",
        "| filters | n (coarse) | nnz(A,B,P,Q) | bandwidth A/B/P/Q | build ms | round trip ms | × CSR limit | rel. error |",
        "|---|---:|---:|---|---:|---:|---:|---:|",
    ]
    for kind in ("chaikin", "cubic_bspline"):
        for n in sizes:
            F = rng.standard_normal((2 * n, 3))
            t0 = time.perf_counter()
            trial = mf.trial_filters(kind, n)
            t_trial = time.perf_counter() - t0
            t0 = time.perf_counter()
            smooth = mf.smooth_filters(trial, omega=0.25, detail_omega=0.3)
            t_smooth = time.perf_counter() - t0
            banks = [("trial", trial, t_trial), ("smooth", smooth, t_smooth)]
            if n <= 1024:
                t0 = time.perf_counter()
                lap = mf.laplacian_filters(trial)
                banks.append(("laplacian", lap, time.perf_counter() - t0))
            nnz_s = sum(getattr(smooth, k).nnz for k in "ABPQ")
            L = _speed_limit(nnz_s, 2 * n, rng)
            t_lim = best_of(lambda: L @ F, repeats)[0]
            for name, bank, t_build in banks:
                t = best_of(lambda: _round_trip(bank, F), repeats)[0]
                err = np.abs(_round_trip(bank, F) - F).max() / np.abs(F).max()
                bw = bank.bandwidth()
                nnz = sum(getattr(bank, k).nnz for k in "ABPQ")
                lines.append(
                    f"| {kind} {name} | {n} | {nnz} | {bw['A']}/{bw['B']}/{bw['P']}/{bw['Q']} | "
                    f"{1e3 * t_build:.2f} | {1e3 * t:.3f} | {t / t_lim:.2f} | {err:.1e} |")
    lines += [
        "",
        "Surfaces: `surface_filters` on the real semi-regular bunny (data/bunny_semiregular.ply, "
        "one Catmull–Clark level: 19 202 fine → 4 802 coarse vertices); trial = exact reverse CC "
        "+ CC, smooth = A = S Ã, P = P̃ S⁻¹ with `LocalFairing` (mesh ω = 1/2). Same round trip "
        "and speed limit as above; support = max non-zeros per row / per column.",
        "",
        "| filters | build ms | nnz(A,B,P,Q) | support A | support P | round trip ms | × CSR limit | rel. error |",
        "|---|---:|---:|---|---|---:|---:|---:|",
    ]
    import pyvista as pv

    import mr

    fine = mr.Mesh.from_pyvista(pv.read(str(mr.datasets.data_path("bunny_semiregular.ply"))))
    F = np.array(fine.vertices)
    t0 = time.perf_counter()
    smooth = mf.surface_filters(fine, omega=0.5)
    t_build = time.perf_counter() - t0
    trial = smooth.meta["trial"]
    nnz_s = sum(getattr(smooth, k).nnz for k in "ABPQ")
    L = _speed_limit(nnz_s, F.shape[0], rng)
    t_lim = best_of(lambda: L @ F, repeats)[0]
    for name, bank, tb in (("trial", trial, None), ("smooth", smooth, t_build)):
        t = best_of(lambda: _round_trip(bank, F), repeats)[0]
        err = np.abs(_round_trip(bank, F) - F).max() / fine.bbox_diagonal
        sup = bank.support()
        nnz = sum(getattr(bank, k).nnz for k in "ABPQ")
        build = "—" if tb is None else f"{1e3 * tb:.1f}"
        lines.append(
            f"| bunny {name} | {build} | {nnz} | {sup['A']['row_max']}/{sup['A']['col_max']} | "
            f"{sup['P']['row_max']}/{sup['P']['col_max']} | {1e3 * t:.2f} | {t / t_lim:.2f} | {err:.1e} |")
    return "\n".join(lines)


if __name__ == "__main__":
    print(main())
