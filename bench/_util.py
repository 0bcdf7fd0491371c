"""Timing helpers shared by the benchmarks."""

from __future__ import annotations

import resource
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


def interleaved(fns, repeat=3, user_time=False):
    """Best wall time of each function and its last result, the functions run alternately in
    every repeat so that load from other processes and the allocator's state hit all alike.

    Parameters
    ----------
    fns : dict name -> callable, or list of callables
    user_time : bool
        Also return each function's best user CPU time (``getrusage``): it leaves out the
        kernel's time (page faults of fresh allocations), which on a virtual machine can swing
        the wall time by 2× from run to run.

    Returns
    -------
    (best, outs) or (best, outs, best_user) : dicts (for a dict) or lists (for a list), in the
    same keys/order
    """
    items = list(fns.items()) if isinstance(fns, dict) else list(enumerate(fns))
    best = {k: float("inf") for k, _ in items}
    user = {k: float("inf") for k, _ in items}
    outs = {k: None for k, _ in items}
    for _ in range(repeat):
        for k, fn in items:
            u = resource.getrusage(resource.RUSAGE_SELF).ru_utime
            t = time.perf_counter()
            outs[k] = fn()
            best[k] = min(best[k], time.perf_counter() - t)
            user[k] = min(user[k], resource.getrusage(resource.RUSAGE_SELF).ru_utime - u)
    res = (best, outs, user) if user_time else (best, outs)
    if isinstance(fns, dict):
        return res
    return tuple([r[k] for k, _ in items] for r in res)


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
