"""Pairs of faces that share no face, chosen by rank in a few vectorized rounds.

Triangle pairing (two triangles across an edge become a quad) and the dart dissolve (two
faces round a vertex become one) both pick, among candidate merges of two faces each, a set
in which no face is used twice. Each round takes every candidate whose rank is the highest
of those left at both its faces (the highest one left overall always qualifies, so every
round takes one at least), then drops the candidates at the faces taken: a greedy matching
by local maxima, with as many rounds as the longest chain of increasing ranks.
"""

from __future__ import annotations

import numpy as np

__all__ = ["match_face_pairs"]


def match_face_pairs(f1, f2, rank, n_faces: int, ok=None, max_rounds: int | None = None):
    """Candidates ``(f1[i], f2[i])`` that share no face, the higher ranks first.

    Parameters
    ----------
    f1, f2 : (k,) int
        The two faces of every candidate (different faces).
    rank : (k,) int
        Distinct ranks ``>= 0``; higher wins.
    n_faces : int
    ok : (k,) bool, optional
        The candidates that may be taken (default: all).
    max_rounds : int, optional
        Stop after this many rounds (default: until no candidate is left).

    Returns
    -------
    chosen : (k,) bool
        The candidates taken.
    matched : (n_faces,) bool
        The faces they use.

    Examples
    --------
    A chain of faces 0-1-2-3 with candidate merges (0, 1), (1, 2), (2, 3): the middle one
    ranks highest and blocks the other two.

    >>> chosen, matched = match_face_pairs(np.array([0, 1, 2]), np.array([1, 2, 3]), np.array([0, 2, 1]), 4)
    >>> chosen.tolist(), matched.tolist()
    ([False, True, False], [False, True, True, False])
    """
    f1, f2, rank = np.asarray(f1), np.asarray(f2), np.asarray(rank)
    left = np.ones(f1.size, bool) if ok is None else np.array(ok, bool)
    chosen = np.zeros(f1.size, bool)
    matched = np.zeros(n_faces, bool)
    best = np.full(n_faces, -1, np.int64)
    rounds = 0
    while left.any() and (max_rounds is None or rounds < max_rounds):
        a, b, r = f1[left], f2[left], rank[left]
        best[a] = best[b] = -1  # (only the faces still in play: a round costs what is left)
        np.maximum.at(best, a, r)
        np.maximum.at(best, b, r)
        win = left & (best[f1] == rank) & (best[f2] == rank)
        chosen |= win
        matched[f1[win]] = True
        matched[f2[win]] = True
        left &= ~win & ~matched[f1] & ~matched[f2]
        rounds += 1
    return chosen, matched
