"""The round-off model of local inverses (docs/design.md §6; docs/numerical_limits.md).

Local fairing (Eq. 17) damps rough components and its local inverse (Eq. 18) must amplify them
back, so a round trip ``inverse(apply(V))`` loses about ``eps × amplification``. This module
estimates that amplification from ω, the number of passes and the number of colour classes only
(tiny model matrices, never a matrix of the mesh's size), and emits the one
:class:`~mr.ConditioningWarning` of fairing when the estimate passes ``ROUND_TRIP_TOLERANCE``.

Both domains use it: :mod:`mr.fairing` with the *mesh* ω of Eq. 17, and :mod:`mr.curves` with
the *curve* ω of Eq. 14, which is the mesh model at mesh ω = 2 × curve ω (a curve point has two
neighbours, each weighted ω; docs/design.md §6).
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from ._core.validation import SAFE_MAGNITUDE, all_finite, check_in_range, check_int, largest_magnitude, overflow_error
from .errors import ROUND_TRIP_TOLERANCE, ConditioningWarning, MeshError, ParameterError

__all__ = [
    "amplification_estimate",
    "round_trip_error_estimate",
    "check_round_trip",
    "check_inverse_fits",
    "inverse_result",
    "check_mesh_omega",
    "ROUND_TRIP_TOLERANCE",
]


def check_mesh_omega(omega) -> float:
    """The *mesh* ω of Eq. 17 as a float in [0, 1), else ParameterError with the paper's reason.

    Examples
    --------
    >>> check_mesh_omega(0.5)
    0.5
    """
    return check_in_range(
        omega, "omega", low=0.0, high=1.0, why="the mesh omega of Eq. 17",
        outside=lambda w: (f"omega must satisfy 0 <= omega < 1 (Eq. 17; at omega = 1 a vertex lands on "
                           f"M(P) and Eq. 18 divides by zero), got {float(w)!r}"))


# (ROUND_TRIP_TOLERANCE, from mr.errors: the error above which construction warns)
_EPS = float(np.finfo(np.float64).eps)
#: Safety factor of the model over the measured amplification (docs/numerical_limits.md: the
#: largest measured ratio ‖S⁻¹‖₂(mesh) / model is 2.2, bone scan, ω = 0.9, 5 classes).
_MODEL_SAFETY = 2.0
#: Largest clique model evaluated (m × m matrices); more classes use this size.
_MAX_MODEL_CLASSES = 16
#: Passes multiplied out exactly; beyond that the growth is extrapolated with the spectral radius.
_EXACT_PASSES = 64


def _model_pass_inverse(m: int, omega: float, kind: str = "clique") -> np.ndarray:
    """(m', m') inverse of one fairing pass on a model graph of ``m`` colour classes.

    ``kind="clique"``, ``m >= 2``: the complete graph K_m, one vertex per class, each averaging
    the other m − 1 (m = 2 is the red/green pair of a bipartite mesh, whose rough mode is the
    one damped by (1 − ω)² per pass). ``kind="cycle"``, ``m >= 3``: the cycle C_m coloured
    0, 1, …, m − 1 in order, each vertex averaging its two neighbours — a wave that the
    sequential class steps chase round the cycle (Gauss–Seidel-like); on meshes whose greedy
    colouring is bipartite except along seams (an odd torus) it is the worse of the two at
    moderate ω. ``m = 1``: one moving vertex with one held neighbour. Built as the product of
    the inverse steps (Eq. 18), so it is exact for ω close to 1.
    """
    if m == 1:
        return np.array([[1.0 / (1.0 - omega), -omega / (1.0 - omega)], [0.0, 1.0]])
    if kind == "cycle":
        W = np.zeros((m, m))
        i = np.arange(m)
        W[i, (i + 1) % m] = 0.5
        W[i, (i - 1) % m] = 0.5
    else:
        W = (np.ones((m, m)) - np.eye(m)) / (m - 1)
    Minv = np.eye(m)
    for c in range(m):  # forward runs classes 0..m-1, so S⁻¹ = S_0⁻¹ S_1⁻¹ ... S_{m-1}⁻¹
        Si = np.eye(m)
        Si[c] = -omega / (1.0 - omega) * W[c]
        Si[c, c] = 1.0 / (1.0 - omega)
        Minv = Minv @ Si
    return Minv


def _log10_model_norm(m: int, omega: float, passes: int, kind: str = "clique") -> float:
    """log10 ‖(pass inverse of model m)^passes‖₂, with rescaling (no overflow)."""
    if passes == 0 or omega == 0.0:
        return 0.0
    Minv = _model_pass_inverse(m, omega, kind)
    P = np.eye(Minv.shape[0])
    log_scale = 0.0
    k = min(passes, _EXACT_PASSES)
    for _ in range(k):  # a handful of tiny matmuls
        P = P @ Minv
        s = np.linalg.norm(P, 2)
        P /= s
        log_scale += math.log10(s)
    if passes > k:
        rho = float(np.abs(np.linalg.eigvals(Minv)).max())
        log_scale += (passes - k) * math.log10(rho)
    return log_scale


def _log10_amplification(omega: float, passes: int, n_classes: int) -> float:
    if passes == 0 or n_classes == 0 or omega == 0.0:
        return 0.0
    if n_classes == 1:
        models = [(1, "clique")]
    else:
        top = min(n_classes, _MAX_MODEL_CLASSES)
        models = [(m, "clique") for m in range(2, top + 1)] + [(m, "cycle") for m in range(3, top + 1)]
    return math.log10(_MODEL_SAFETY) + max(_log10_model_norm(m, omega, passes, kind) for m, kind in models)


def amplification_estimate(omega: float, iterations: int = 1, n_classes: int = 2) -> float:
    """Estimated factor by which the fairing inverse (Eq. 18) amplifies rounding errors.

    A model, computed from ω, the number of passes and the number of colour classes only (no
    matrix of the mesh's size): twice the largest 2-norm of ``(pass inverse)^iterations`` over
    small model graphs with K classes — the cliques K_2 … K_K (one vertex per class, each
    averaging the others; K_2 is the red/green pair of a bipartite mesh) and the cycles
    C_3 … C_K coloured in order (see ``mr.conditioning._model_pass_inverse``). For a 2-colouring it equals
    ``2·c·(1 − ω)^(−2·iterations)`` — the rough red/green mode is damped by (1 − ω)² per pass
    and must be amplified back — with c measured from 1.000 (ω = 0.01) to 1.400 (ω = 0.99)
    over ω ∈ [0.01, 0.99] and 1–1000 iterations: c grows with ω (1.03–1.05 at ω = 0.5, 1.29
    at ω = 0.9) and tends to √2 as ω → 1, and hardly depends on the iterations. That c is
    within −2 % … +20 % of the measured ‖S⁻¹‖₂·(1 − ω)^(2·iterations) of 16×16 tori and
    grids, small Catmull–Clark meshes and the Catmull–Clark bunny (2002 vertices; ω = 0.1–0.99,
    1–5 iterations), so the estimate is 1.96–2.4 times the measured norm. With K ≥ 3 classes it is an upper
    envelope, conservative by up to 10^1.5 per pass at ω ≈ 0.9 on greedy-coloured scans
    (docs/numerical_limits.md); 16 classes at most are modelled.

    Parameters
    ----------
    omega : float
        Mesh ω of Eq. 17, 0 ≤ ω < 1.
    iterations : int
        Passes over all classes (for :class:`mr.AdaptiveFairing`: 1 per selection round).
    n_classes : int
        Number of classes with moving vertices (sequential steps per pass).

    Returns
    -------
    float
        ≥ 1; ``inf`` if it overflows a double.

    Examples
    --------
    >>> round(amplification_estimate(0.5, 1, 2))  # about 2·(1 − ω)^−2
    8
    """
    w = check_mesh_omega(omega)
    it = check_int(iterations, "iterations")
    k = check_int(n_classes, "n_classes")
    lg = _log10_amplification(w, it, k)
    return math.inf if lg > 308 else 10.0**lg


def round_trip_error_estimate(omega: float, iterations: int = 1, n_classes: int = 2) -> float:
    """Estimated relative error ``max|inverse(apply(V)) − V| / max|V|`` of a fairing round trip:
    ``eps × amplification_estimate(omega, iterations, n_classes)`` (eps = 2.2e-16).

    Measured errors on grids, tori, Catmull–Clark and triangle scans lie between 0.01 and 0.5
    times this estimate (docs/numerical_limits.md); construction of :class:`mr.LocalFairing` and
    :class:`mr.AdaptiveFairing` warns (:class:`~mr.ConditioningWarning`) when it exceeds
    ``ROUND_TRIP_TOLERANCE`` = 1e-9.

    Parameters
    ----------
    omega, iterations, n_classes
        As for :func:`amplification_estimate` (mesh ω of Eq. 17; a curve with curve ω
        corresponds to mesh ω = 2ω, docs/design.md §6).

    Returns
    -------
    float

    Examples
    --------
    >>> round_trip_error_estimate(0.5, 1, 2) < 1e-14
    True
    """
    return _EPS * amplification_estimate(omega, iterations, n_classes)


def _largest_ok(pred, lo: float, hi: float, rounds: int = 40) -> float:
    """Largest x in [lo, hi] with pred(x) (pred monotone: true then false), by bisection."""
    for _ in range(rounds):
        mid = 0.5 * (lo + hi)
        if pred(mid):
            lo = mid
        else:
            hi = mid
    return lo


def check_round_trip(what: str, omega: float, passes: int, classes_per_pass: list, *,
                     omega_scale: float = 1.0, stacklevel: int = 3, tensor: bool = False,
                     inverse: str = "the inverse (Eq. 18)") -> float:
    """Estimate the round-trip error of ``passes`` inverse passes; warn once above 1e-9.

    The one home of the rule: :class:`mr.LocalFairing`, :class:`mr.AdaptiveFairing`,
    ``curves.unfair``, ``curves.CurveFairing.inverse`` and ``curves.unfair_grid`` call it.

    The estimate is an upper one: it assumes the rounding errors line up with the mode the
    inverse amplifies most, while measured round trips land at 0.01–0.5 of it on meshes and
    curves and at 0.004–0.4 of it on tensor-product grids of 9 or more points a side
    (docs/numerical_limits.md; e.g. ``curves.unfair`` after 20 steps at curve ω = 1/4:
    estimate 5e-4, measured 5e-6). The warning says so.

    Parameters
    ----------
    what : str
        Operation named in the message ("LocalFairing", "unfair", ...).
    omega : float
        *Mesh* ω of Eq. 17 (a curve caller passes 2 × its curve ω).
    passes : int
        Passes of the inverse (iterations; for AdaptiveFairing the selection rounds).
    classes_per_pass : list of int
        Sequential steps of each pass (LocalFairing: the same K every pass).
    omega_scale : float
        Factor from the mesh ω to the ω the caller's user sees (curves: 1/2), used only in
        the message.
    stacklevel : int
        Passed to :func:`warnings.warn`.
    tensor : bool
        A tensor product of curve operators (``curves.unfair_grid``): ``classes_per_pass`` then
        holds one class count per axis, every axis runs ``passes`` passes, and the estimate is
        the product of the axes' estimates — the 2-norm of ``S_u^-p ⊗ S_v^-p`` is the product
        of the axes' norms.

    Returns
    -------
    float
        The estimate ``eps × amplification`` (``inf`` past double range).

    Examples
    --------
    >>> check_round_trip("LocalFairing", 0.5, 1, [2]) < 1e-14
    True
    >>> check_round_trip("unfair_grid", 0.5, 1, [2, 3], tensor=True) < 1e-13
    True
    """
    def log_est(w, p):
        if tensor:  # one curve operator per axis: the norms (and their estimates) multiply
            return math.log10(_EPS) + sum(_log10_amplification(w, p, k) for k in classes_per_pass)
        if len(set(classes_per_pass)) == 1:  # LocalFairing: K classes, p passes
            return math.log10(_EPS) + _log10_amplification(w, p, classes_per_pass[0])
        return math.log10(_EPS) + sum(_log10_amplification(w, 1, k) for k in classes_per_pass[:p])

    lg = log_est(omega, passes)
    est = math.inf if lg > 308 else 10.0**lg
    limit = math.log10(ROUND_TRIP_TOLERANCE)
    if lg > limit:
        w_ok = _largest_ok(lambda w: log_est(w, passes) <= limit, 0.0, omega, 30) * omega_scale
        p_ok = 0
        while p_ok < passes and log_est(omega, p_ok + 1) <= limit:
            p_ok += 1
        factor = f"10^{lg - math.log10(_EPS):.1f}"
        measured = "0.004-0.4" if tensor else "0.01-0.5"  # docs/numerical_limits.md
        if w_ok > 0:  # round the suggestion down (3 significant digits) so that it is quiet
            scale = 10.0 ** (2 - math.floor(math.log10(w_ok)))
            w_ok = math.floor(w_ok * scale) / scale
        warnings.warn(
            f"{what}: {inverse} amplifies rounding by about {factor}, so "
            f"inverse(apply(V)) may differ from V by up to about {est:.1e} relative (an upper "
            f"estimate: measured round trips land at {measured} of it), above "
            f"{ROUND_TRIP_TOLERANCE:g} (omega = {omega * omega_scale:g}, {passes} pass(es), classes per "
            f"{'axis' if tensor else 'pass'} {list(classes_per_pass) if tensor else sorted(set(classes_per_pass))}). "
            f"For an exact round trip "
            f"use omega <= {w_ok:.3g} "
            f"at this number of passes, or at most {p_ok} pass(es) at this omega "
            f"(docs/numerical_limits.md).",
            ConditioningWarning,
            stacklevel=stacklevel,
        )
    return est


#: How far the model's rounding estimate may pass the largest value an inverse can hold
#: before :func:`check_inverse_fits` refuses it: measured round trips land at 0.01–0.5 of it.
_MODEL_MARGIN = 100.0


def check_inverse_fits(what: str, omega: float, iterations: int, n_classes: int, values, limit: float) -> None:
    """Refuse, before any work, an inverse of ``values`` whose amplified rounding would overflow.

    The inverse of ``iterations`` passes amplifies the rounding of values of size
    ``magnitude = max|values|`` to about ``eps × amplification × magnitude`` (:func:`amplification_estimate`);
    past ``limit`` (times a margin of 100 for the estimate's excess) its result would be
    garbage or ±inf, which many iterations would take minutes to compute. The estimate grows
    with the classes, so a caller that does not know them yet passes 2 (a lower bound).

    Raises
    ------
    ParameterError
        Naming ``iterations`` and ``omega`` and the most iterations that fit at this ω.

    Examples
    --------
    >>> check_inverse_fits("Editor", 0.5, 10, 2, np.ones(3), 1e70)
    >>> check_inverse_fits("Editor", 0.5, 10**6, 2, np.ones(3), 1e70)
    Traceback (most recent call last):
    ...
    mr.errors.ParameterError: Editor: iterations = 1000000 at omega = 0.5: the local inverse (Eq. 18) would amplify rounding by about 10^602060.3 and overflow (beyond ±1e+70 for values of size 1); at this omega at most 145 iterations fit: use fewer iterations or a smaller omega
    """
    w = check_mesh_omega(omega)
    passes = check_int(iterations, "iterations")
    k = check_int(n_classes, "n_classes", 1)
    X = np.asarray(values)
    if X.size == 0:
        return
    magnitude = largest_magnitude(X)
    # (in logarithms: limit may be the largest double)
    room = math.log10(limit) + math.log10(_MODEL_MARGIN) - math.log10(max(magnitude, 1e-300)) - math.log10(_EPS)

    def fits(p):
        return _log10_amplification(w, p, k) <= room

    if fits(passes):
        return
    lo, hi = 0, passes  # fits(lo), not fits(hi): the most passes that fit, by bisection
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if fits(mid) else (lo, mid)
    raise ParameterError(
        f"{what}: iterations = {passes} at omega = {w:g}: the local inverse (Eq. 18) would amplify rounding by "
        f"about 10^{_log10_amplification(w, passes, k):.1f} and overflow (beyond ±{limit:g} for values of size "
        f"{magnitude:g}); at this omega at most {lo} iterations fit: use fewer iterations or a smaller omega")


def inverse_result(what: str, compute, inputs: np.ndarray | None = None):
    """``compute()``, the result of a fairing inverse, checked: a :class:`~mr.MeshError` if it
    is not finite.

    The inverse amplifies what the fairing damped by a factor that grows exponentially with
    the iterations (:func:`amplification_estimate`; :func:`check_round_trip` warns about the
    rounding long before): far enough (a cube faired 1000 times: about 10^602) its values
    overflow to ±inf. numpy's overflow warnings are held back and the result refused instead.
    Given the ``inputs``, an input beyond :data:`~mr._core.validation.SAFE_MAGNITUDE` that
    overflows is named as the cause instead (:func:`~mr._core.validation.finite_result`): a
    constant, which every fairing keeps, overflows there too.

    Examples
    --------
    >>> inverse_result("unfair", lambda: np.ones(3)).tolist()
    [1.0, 1.0, 1.0]
    >>> inverse_result("unfair", lambda: np.array([1.0, np.inf]))
    Traceback (most recent call last):
    ...
    mr.errors.MeshError: unfair: the inverse overflowed (1 of 2 values are not finite): it amplifies what the fairing damped exponentially in the iterations; use fewer iterations or a smaller omega
    """
    with np.errstate(over="ignore", invalid="ignore"):
        Y = compute()
    if all_finite(Y):
        return Y
    if inputs is not None and largest_magnitude(inputs) > SAFE_MAGNITUDE:  # (then it is the input's size)
        raise overflow_error(what, inputs)
    bad = int(np.count_nonzero(~np.isfinite(Y)))
    raise MeshError(f"{what}: the inverse overflowed ({bad} of {Y.size} values are not finite): it amplifies what "
                    f"the fairing damped exponentially in the iterations; use fewer iterations or a smaller omega")
