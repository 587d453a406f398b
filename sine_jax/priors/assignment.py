"""Capacity-balanced assignment: each item to one group, group ``k`` receiving exactly
``sizes[k]`` items, at the smallest total cost — the assignment step of the balanced k-means of
:mod:`sine_jax.priors.partitions` (its module docstring describes the method)."""

from __future__ import annotations

import numpy as np

from .. import _stop

__all__ = ["balanced_assignment"]


def _regret_greedy(cost: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Feasible start: rows keep their cheapest column while it has room; in over-full columns
    the rows with the largest regret (second-best minus best cost) stay, the others then pick,
    by decreasing regret, their cheapest column with room left."""
    _N, m = cost.shape
    srt = np.sort(cost, axis=1)
    regret = srt[:, 1] - srt[:, 0]
    lab = np.argmin(cost, axis=1)
    cap = s.astype(np.int64).copy()
    free = []
    for k in range(m):
        rows = np.flatnonzero(lab == k)
        if rows.size > cap[k]:
            order = rows[np.lexsort((rows, -regret[rows]))]
            free.append(order[cap[k] :])
            rows = order[: cap[k]]
        cap[k] -= rows.size
    if free:
        rest = np.concatenate(free)
        rest = rest[np.lexsort((rest, -regret[rest]))]
        pref = np.argsort(cost[rest], axis=1, kind="stable")
        for i, row in zip(rest.tolist(), pref.tolist()):
            for k in row:
                if cap[k] > 0:
                    cap[k] -= 1
                    lab[i] = k
                    break
    return lab.astype(np.int64)


def balanced_assignment(cost: np.ndarray, sizes, max_iter: int = 1_000_000) -> np.ndarray:
    """Exact capacitated assignment: ``min Σ_i cost[i, lab_i]`` with ``sizes[k]`` rows per column.

    Column prices (a few dual ascent rounds) and a regret-greedy start on the priced costs, then
    negative-cycle cancelling on the ``m``-node exchange graph
    ``W[k, l] = min_{i in k} cost[i, l] - cost[i, k]`` (Bellman–Ford): the assignment is optimal
    exactly when ``W`` has no negative cycle.

    Args:
      cost: ``(N, m)`` float costs.
      sizes: ``(m,)`` positive column capacities summing to ``N``.
      max_iter: safety cap on cancelled cycles.
    Returns:
      ``(N,)`` int64 column of each row.
    """
    cost = np.asarray(cost, dtype=np.float64)
    s = np.asarray(sizes, dtype=np.int64)
    N, m = cost.shape
    if s.shape != (m,) or s.sum() != N or np.any(s < 0):
        raise ValueError(f"sizes: expected {m} non-negative capacities summing to {N}, got {s.tolist()}")
    if m == 1:
        return np.zeros(N, dtype=np.int64)
    # Prices change no optimal assignment (column sums are fixed) but make the start good.
    cost = cost - _column_prices(cost, s)[None, :]
    lab = _regret_greedy(cost, s)
    tol = 1e-12 * max(1.0, float(np.abs(cost).max()))
    w = np.full((m, m), np.inf)
    arg = np.zeros((m, m), dtype=np.int64)

    def refresh(k):
        idx = np.flatnonzero(lab == k)
        if idx.size == 0:
            w[k] = np.inf
            return
        sub = cost[idx] - cost[idx, k][:, None]
        a = np.argmin(sub, axis=0)
        w[k] = sub[a, np.arange(m)]
        w[k, k] = np.inf
        arg[k] = idx[a]

    for k in range(m):
        refresh(k)
    for _ in range(max_iter):
        _stop.check()
        cyc = _negative_cycle(w, tol)
        if cyc is None:
            break
        moves = [(arg[cyc[t], cyc[(t + 1) % len(cyc)]], cyc[(t + 1) % len(cyc)]) for t in range(len(cyc))]
        for i, l in moves:
            lab[i] = l
        for k in cyc:
            refresh(k)
    return lab


def _column_prices(cost: np.ndarray, s: np.ndarray, rounds: int | None = None) -> np.ndarray:
    """Dual prices ``p`` so that ``argmin_k cost[i, k] - p[k]`` (nearly) fills each column.

    Repeatedly lowers the price of the most over-full column just enough for its surplus rows
    (smallest margins to their second choice) to leave. A heuristic start, not needed for
    optimality.
    """
    _N, m = cost.shape
    p = np.zeros(m)
    scale = 1e-9 * max(1.0, float(np.abs(cost).max()))
    red = cost.copy()
    lab = np.argmin(red, axis=1)
    cnt = np.bincount(lab, minlength=m)
    for _ in range(rounds if rounds is not None else 20 * m):
        over = np.flatnonzero(cnt > s)
        if over.size == 0:
            break
        k = int(over[np.argmax(cnt[over] - s[over])])
        rows = np.flatnonzero(lab == k)
        r2 = red[rows]
        own = r2[:, k].copy()
        r2[:, k] = np.inf
        second = r2.argmin(1)
        margin = r2[np.arange(rows.size), second] - own
        excess = int(cnt[k] - s[k])
        step = np.partition(margin, excess - 1)[excess - 1] + scale
        p[k] -= step
        red[:, k] += step
        leave = margin < step
        lab[rows[leave]] = second[leave]
        cnt = np.bincount(lab, minlength=m)
    return p


def _negative_cycle(w: np.ndarray, tol: float):
    """A negative cycle (list of nodes) of the dense weight matrix ``w``, or None (Bellman–Ford)."""
    m = len(w)
    dist = np.zeros(m)
    pred = np.full(m, -1, dtype=np.int64)
    last = -1
    for _ in range(m):
        cand = dist[:, None] + w  # cand[k, l]: reach l via k
        best = np.argmin(cand, axis=0)
        val = cand[best, np.arange(m)]
        upd = val < dist - tol
        if not upd.any():
            return None
        dist[upd] = val[upd]
        pred[upd] = best[upd]
        last = int(np.flatnonzero(upd)[0])
    # Still relaxing after m rounds: walk back m steps to land on the cycle, then collect it.
    v = last
    for _ in range(m):
        v = int(pred[v])
    cyc = [v]
    u = int(pred[v])
    while u != v:
        cyc.append(u)
        u = int(pred[u])
    cyc.reverse()  # pred points backwards; reverse to follow edges k -> l
    total = sum(w[cyc[t], cyc[(t + 1) % len(cyc)]] for t in range(len(cyc)))
    return cyc if total < -tol else None
