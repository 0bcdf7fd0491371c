"""Benchmark: local fairing and its local inverse on a long 3-D curve (mr.curves).

Measured side by side in one process, best of several interleaved repeats:

* the speed limit: one plain CSR matvec ``S @ X`` of the same size (the fairing matrix itself
  applied to the (n, 3) array);
* ``fair`` / ``unfair`` (one-off, slicing, no setup) and ``CurveFairing.apply`` / ``.inverse``
  (precomputed S and S⁻¹, one matvec each; its setup is timed separately);
* what the paper replaces — undoing Laplacian smoothing with a sparse direct solve
  (``scipy.sparse.linalg.splu`` factor + solve, and solve alone with a prefactored matrix):
  (a) anchored Laplacian smoothing ``I - K/2`` with point 0 fixed (the anchor of §2),
  (b) the §3.1 remark: ``S_l`` with one 1/2 removed (n + 2 points, because for 4 | n it stays
  singular).

Run: ``.venv/bin/python bench/bench_curves.py`` (``main(quick=True)`` for a smoke test).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from _util import interleaved  # noqa: E402

from mr import curves as C  # noqa: E402


def _curve(n):
    """A closed noisy trefoil knot, (n, 3)."""
    t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    X = np.c_[np.sin(t) + 2 * np.sin(2 * t), np.cos(t) - 2 * np.cos(2 * t), -np.sin(3 * t)]
    return X + 1e-3 * np.random.default_rng(0).standard_normal(X.shape)


def main(quick=False):
    n = 100_000 if quick else 1_000_000
    repeats = 3 if quick else 7
    X = _curve(n)
    omega = 0.25

    t0 = time.perf_counter()
    F = C.CurveFairing(n, omega)
    setup = time.perf_counter() - t0
    S = F._S

    # (a) anchored Laplacian smoothing A = I - K/2, row 0 = e_0; its inverse is ~98% dense
    K = C.laplacian_operator(n)
    A = sp.lil_array(sp.eye_array(n) - 0.5 * K)
    A[0, :] = 0
    A[0, 0] = 1.0
    A = sp.csc_array(A)
    YA = A @ X
    luA = spla.splu(A)
    # (b) S_l with the corner 1/2 removed, at m = n + 2 (m ≡ 2 mod 4: invertible)
    m = n + 2
    Sl = sp.lil_array(C.laplacian_smoothing_matrix(m))
    Sl[0, m - 1] = 0.0
    Sl = sp.csc_array(Sl)
    Xm = _curve(m)
    YB = Sl @ Xm
    luB = spla.splu(Sl)

    Y = C.fair(X, omega)
    cases = {
        "matvec": lambda: S @ X,
        "fair": lambda: C.fair(X, omega),
        "unfair": lambda: C.unfair(Y, omega),
        "fair+unfair": lambda: C.unfair(C.fair(X, omega), omega),
        "apply+inverse": lambda: F.inverse(F.apply(X)),
        "splu anchored (factor+solve)": lambda: spla.splu(A).solve(YA),
        "splu anchored (solve)": lambda: luA.solve(YA),
        "spsolve anchored": lambda: spla.spsolve(A, YA),
        "splu S_l-1 (factor+solve)": lambda: spla.splu(Sl).solve(YB),
        "splu S_l-1 (solve)": lambda: luB.solve(YB),
    }
    best, _ = interleaved(cases, repeats)
    ref = best["matvec"]

    scale = np.abs(X).max()
    err_fair = np.abs(C.unfair(C.fair(X, omega), omega) - X).max() / scale
    err_obj = np.abs(F.inverse(F.apply(X)) - X).max() / scale
    err_fair_vs_S = np.abs(C.fair(X, omega) - S @ X).max() / scale
    err_A = np.abs(luA.solve(YA) - X).max() / scale
    err_B = np.abs(luB.solve(YB) - Xm).max() / np.abs(Xm).max()

    rows = [
        ("matvec", "one CSR matvec `S @ X` (speed limit)", "—"),
        ("fair", "`fair` (slicing, no setup)", f"{err_fair_vs_S:.1e} vs `S @ X`"),
        ("unfair", "`unfair` (slicing, no setup)", ""),
        ("fair+unfair", "`unfair(fair(X))`", f"{err_fair:.1e} round trip"),
        ("apply+inverse", "`CurveFairing`: `S⁻¹ @ (S @ X)`", f"{err_obj:.1e} round trip"),
        ("splu anchored (factor+solve)", "undo anchored `I - K/2`: splu + solve", f"{err_A:.1e}"),
        ("splu anchored (solve)", "… solve only (prefactored)", ""),
        ("spsolve anchored", "… `spsolve`", ""),
        ("splu S_l-1 (factor+solve)", "undo `S_l` minus one entry (n+2): splu + solve", f"{err_B:.1e}"),
        ("splu S_l-1 (solve)", "… solve only (prefactored)", ""),
    ]
    lines = [
        "## Curve fairing: local fairing and local inverse vs sparse solves",
        "",
        f"Closed 3-D curve, n = {n:,} points, ω = {omega} (Eq. 16), best of {repeats} "
        "interleaved runs. Ratio = time / one CSR matvec of the fairing matrix on the same "
        f"(n, 3) array. `CurveFairing` setup (building S and S⁻¹): {setup * 1e3:.0f} ms "
        f"= {setup / ref:.0f}× matvec. Errors are max-abs, relative to max |x|.",
        "",
        "| operation | ms | × matvec | error |",
        "|---|---:|---:|---|",
    ]
    for key, label, err in rows:
        lines.append(f"| {label} | {best[key] * 1e3:.1f} | {best[key] / ref:.2f} | {err} |")
    goal = best["fair+unfair"] / ref
    lines += [
        "",
        f"fair+unfair / matvec = {goal:.2f} (goal ≤ 3); with precomputed matrices "
        f"{best['apply+inverse'] / ref:.2f}. Undoing by a prefactored sparse solve costs "
        f"{best['splu anchored (solve)'] / best['unfair']:.1f}× `unfair`, factor + solve "
        f"{best['splu anchored (factor+solve)'] / best['unfair']:.0f}×.",
    ]
    return "\n".join(lines)


if __name__ == "__main__":
    print(main(quick="--quick" in sys.argv))
