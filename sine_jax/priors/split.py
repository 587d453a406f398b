"""Cuts of a giant tour into the robots' routes by dynamic programming (route first, cluster
second): :func:`cut_order` — the least total (or least longest) cut of a visiting order into
``m`` consecutive stretches with per-robot size bounds and an optional ε on every route's
length, which ``sj.front``'s ε-cuts use — and :func:`split_tour`, the cut of the Christofides
tour behind the ``split`` / ``split-max`` partitions (:mod:`sine_jax.priors.partitions`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .. import _stop
from ..problem.problem import Problem
from .initial_tour import christofides

#: free cycles try at most this many (rotation × DP) element operations before thinning rotations
SPLIT_WORK = 5e7


def _stretch_cost(i, j, pre, order, d, to_dep):
    """Length of the stretches ``order[i..j-1]`` (arrays ``i``, ``j``) closed through the depot
    (``to_dep`` = its distances to ``order``) or, without one, on themselves."""
    path = pre[j - 1] - pre[i]
    if to_dep is not None:
        return to_dep[i] + path + to_dep[j - 1]
    return path + d[order[j - 1], order[i]]


#: :func:`cut_order` works on blocks of this many stretch sizes at once (one array per block)
SPLIT_BLOCK = 128
#: … and keeps the blocks' stretch costs between robots while they hold at most this many floats
SPLIT_KEEP = 4_000_000


def _cost_blocks(pre, order, d, to_dep, s_lo: int, s_hi: int, eps: float):
    """Yield ``(sizes, costs)``: ``costs[j, t]`` the length of the stretch of ``sizes[t]``
    targets ending before position ``j`` (``inf`` where it does not fit or is over ``eps``),
    for blocks of :data:`SPLIT_BLOCK` sizes from ``s_lo`` on, until every stretch of the
    block is over ``eps`` on its path alone (then every longer one is too)."""
    n = order.size
    j = np.arange(n + 1)[:, None]
    for s0 in range(s_lo, s_hi + 1, SPLIT_BLOCK):
        size = np.arange(s0, min(s0 + SPLIT_BLOCK, s_hi + 1))
        i = j - size[None, :]
        ok = i >= 0
        ii, jj = np.where(ok, i, 0), np.where(ok, j, 1)
        if np.isfinite(eps) and (pre[jj - 1] - pre[ii])[ok].min(initial=np.inf) > eps:
            return
        c = _stretch_cost(ii, jj, pre, order, d, to_dep)
        yield size, np.where(ok & (c <= eps), c, np.inf)


def cut_order(
    d: np.ndarray,
    order: np.ndarray,
    dep: int | None,
    lo: np.ndarray,
    hi: np.ndarray,
    eps: float = np.inf,
    minmax: bool = False,
) -> tuple[float, list[np.ndarray]] | None:
    """The cut of ``order`` (every target once, in visiting order) into ``m = len(lo)``
    consecutive stretches, robot ``k``'s ``lo[k] … hi[k]`` targets long, each closed through
    depot ``dep`` (``None``: on itself), of least total (``minmax``: least longest) length with
    every stretch at most ``eps`` long (the ε-constraint; lengths in ``d``'s units), by dynamic
    programming over (stretches cut, targets covered), a block of sizes at a time (ties: the
    shortest stretch). Returns ``(value, stretches)`` (robot ``k``'s stretch ``k``), or ``None``
    when no cut fits."""
    n = order.size
    pre = np.concatenate([[0.0], np.cumsum(d[order[:-1], order[1:]])])  # path length 0..j
    to_dep = d[dep, order] if dep is not None else None
    s_lo, s_hi = max(int(lo.min()), 1), min(int(hi.max()), n)
    rows = np.arange(n + 1)

    def blocks():
        return _cost_blocks(pre, order, d, to_dep, s_lo, s_hi, eps)

    kept = list(blocks()) if (n + 1) * (s_hi - s_lo + 1) <= SPLIT_KEEP else None
    f = np.full(n + 1, np.inf)
    f[0] = 0.0
    args = []
    for k in range(len(lo)):
        _stop.check()
        g = np.full(n + 1, np.inf)
        a = np.zeros(n + 1, dtype=np.int64)
        for size, c in kept if kept is not None else blocks():
            sel = (size >= lo[k]) & (size <= hi[k])
            if not sel.any():
                continue
            size, c = size[sel], c[:, sel]
            prev = f[np.maximum(rows[:, None] - size[None, :], 0)]
            v = np.maximum(prev, c) if minmax else prev + c
            col = v.argmin(axis=1)
            best = v[rows, col]
            better = best < g
            g[better] = best[better]
            a[better] = size[col[better]]
        f = g
        args.append(a)
    if not np.isfinite(f[n]):
        return None
    cut, end = [], n
    for k in range(len(lo) - 1, -1, -1):
        size = int(args[k][end])
        cut.append(order[end - size : end])
        end -= size
    return float(f[n]), cut[::-1]


def size_bounds(problem: Problem, sizes=None) -> tuple[np.ndarray, np.ndarray]:
    """``(lo, hi)`` int64 targets per robot for a cut: the problem's bounds (``sizes`` exactly
    when given), at least one target each."""
    if sizes is None:
        lo, hi = problem.bounds
    else:
        lo = hi = np.asarray(sizes, dtype=np.int64)
    return np.maximum(lo, 1).astype(np.int64), np.asarray(hi).astype(np.int64)


def split_tour(
    problem: Problem, targets: np.ndarray, sizes, minmax: bool = False
) -> tuple[np.ndarray, float]:
    """Labels (over ``targets``) of the min-sum (``minmax``: min-max) cut of the Christofides
    tour (:mod:`sine_jax.priors.partitions`, ``split``), and the cut's value."""
    if problem.mode == "per_robot":
        raise ValueError(
            "method: 'split' / 'split-max' need free cycles or one shared depot, got per-robot depots"
        )
    m = problem.n_robots
    lo, hi = size_bounds(problem, sizes)
    tour = christofides(problem).tour
    d = problem.instance.distance_matrix()
    dep = problem.depot_list(problem.depots)[0] if problem.mode == "shared" else None
    if dep is not None:  # one order: the tour read from the depot on
        shifts: Sequence[int] = [int(np.flatnonzero(tour == dep)[0])]
    else:  # every rotation, thinned when the DP over all of them would cost too much
        w = int((hi - lo).max()) + 1
        shifts = range(0, tour.size, max(1, int(np.ceil(tour.size**2 * m * w / SPLIT_WORK))))
    best, best_cut = np.inf, None
    for r in shifts:
        order = np.roll(tour, -r)[1:] if dep is not None else np.roll(tour, -r)
        got = cut_order(d, order, dep, lo, hi, minmax=minmax)
        if got is not None and got[0] < best:
            best, best_cut = got
    if best_cut is None:
        raise ValueError(f"sizes: no split of the tour fits bounds {lo.tolist()}..{hi.tolist()}")
    local = np.empty(targets.size, dtype=np.int64)
    for k, nodes in enumerate(best_cut):  # every target lies in exactly one stretch
        local[np.searchsorted(targets, nodes)] = k
    return local, float(best)
