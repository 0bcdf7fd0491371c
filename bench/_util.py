"""Timing helpers shared by the benchmarks."""

from __future__ import annotations

import time
import tracemalloc


def best_of(fn, repeat=3):
    """Best wall time of ``repeat`` calls (seconds) and the last result."""
    best, out = float("inf"), None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def interleaved(fns, repeat=3):
    """Best wall time of each function and its last result, the functions run alternately in
    every repeat so that load from other processes and the allocator's state hit all alike.

    Parameters
    ----------
    fns : dict name -> callable, or list of callables

    Returns
    -------
    (best, outs) : dicts (for a dict) or lists (for a list), in the same keys/order
    """
    items = list(fns.items()) if isinstance(fns, dict) else list(enumerate(fns))
    best = {k: float("inf") for k, _ in items}
    outs = {k: None for k, _ in items}
    for _ in range(repeat):
        for k, fn in items:
            t = time.perf_counter()
            outs[k] = fn()
            best[k] = min(best[k], time.perf_counter() - t)
    if isinstance(fns, dict):
        return best, outs
    return [best[k] for k, _ in items], [outs[k] for k, _ in items]


def peak_memory(fn):
    """Peak traced allocation (bytes) of one call; numpy and scipy report to tracemalloc."""
    tracemalloc.start()
    tracemalloc.reset_peak()
    fn()
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return peak


def table(header, rows):
    """A Markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)
