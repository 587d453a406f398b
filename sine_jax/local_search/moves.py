"""The one move table on device: each move's gain and its apply, written once.

**Gains** (:func:`two_opt_gain`, :func:`removal_gain` / :func:`insertion_cost` for relocate
and Or-opt, :func:`replace_cost` for swap) take the lengths of the legs a move removes and
adds, however the caller reads them (a ``(W, W)`` block matrix, the local search's candidate
table and route legs), so the local search (:func:`sine_jax.local_search.scan.best_move`),
simulated annealing (:func:`two_opt_delta`, :func:`relocate_delta` on one closed tour) and
DL-ACO's best-improvement 2-opt (:func:`two_opt_descent`) score a move the same way.

**Applies** on fixed-shape route rows (``-1`` padding): :data:`MOVES`, one entry per move kind
(row primitives: reverse a segment, move a segment, exchange tails, exchange segments), which
:func:`apply_move` dispatches on for the local search (:mod:`.core`) and the ILS kicks
(:mod:`.perturb`). Simulated annealing and DL-ACO apply the same 2-opt to one tour row
(:func:`two_opt_apply`); :func:`relocate_apply` is relocate on one closed tour row in a single
index remap (the annealer's hot loop; the route-table form moves a one-entry segment).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import jax
import jax.numpy as jnp

from .. import reduce

SEG_MAX = 3  # longest Or-opt segment


# --------------------------------------------------------------------------- gains
def two_opt_gain(d_ac, d_be, d_ab, d_ce):
    """Length change of 2-opt: the legs ``(a, b)`` and ``(c, e)`` of a route become ``(a, c)``
    and ``(b, e)`` (the path ``b … c`` between them reversed)."""
    return d_ac + d_be - d_ab - d_ce


def removal_gain(d_px, d_yq, d_pq):
    """Length saved by taking the path ``x … y`` (one node: ``x = y``) out from between ``p``
    and ``q``: the legs ``(p, x)`` and ``(y, q)`` become ``(p, q)``."""
    return d_px + d_yq - d_pq


def insertion_cost(d_ux, d_yv, d_uv):
    """Length added by putting the path ``x … y`` between ``u`` and ``v``: the leg ``(u, v)``
    becomes ``(u, x)`` and ``(y, v)``. Relocate / Or-opt inside a route change its length by
    ``insertion_cost − removal_gain``; between routes one loses the removal gain, the other
    gains the insertion cost."""
    return d_ux + d_yv - d_uv


def replace_cost(d_px, d_xq, d_pa, d_aq):
    """Length change of a route where ``x`` takes the place of ``a`` between ``p`` and ``q``
    (swap: once for each of the two routes)."""
    return d_px + d_xq - d_pa - d_aq


def reverse(row: jax.Array, s, e) -> jax.Array:
    """Reverse positions ``s..e`` of a row (index remap)."""
    idx = jnp.arange(row.shape[0])
    return row[jnp.where((idx >= s) & (idx <= e), s + e - idx, idx)]


def move_segment(routes, cnt, r, r2, i, j, seg, rev):
    """Move the ``seg`` entries at positions ``i..i+seg−1`` of route ``r`` to right after
    position ``j`` of route ``r2`` (``j`` as before the removal), reversed when ``rev``."""
    _m, L = routes.shape
    idx = jnp.arange(L)
    row = routes[r]
    k = jnp.arange(SEG_MAX)
    segv = row[jnp.minimum(i + jnp.where(rev > 0, seg - 1 - k, k), L - 1)]  # (SEG_MAX,) in new order
    src = jnp.minimum(jnp.where(idx >= i, idx + seg, idx), L - 1)
    removed = jnp.where(idx < cnt[r] - seg, row[src], -1)
    rs = routes.at[r].set(removed)
    c = cnt.at[r].add(-seg)
    jj = jnp.where((r2 == r) & (j > i), j - seg, j)
    row2 = rs[r2]
    shifted = row2[jnp.maximum(idx - seg, 0)]
    out = jnp.where(
        idx <= jj, row2, jnp.where(idx <= jj + seg, segv[jnp.clip(idx - jj - 1, 0, SEG_MAX - 1)], shifted)
    )
    out = jnp.where(idx < c[r2] + seg, out, -1)
    return rs.at[r2].set(out), c.at[r2].add(seg)


def exchange_tails(routes, cnt, r, r2, i, j):
    """2-opt*: route ``r`` keeps positions ``0..i`` and takes ``r2``'s positions ``j..``; route
    ``r2`` keeps ``0..j−1`` and takes ``r``'s ``i+1..``."""
    _m, L = routes.shape
    idx = jnp.arange(L)
    a, b = routes[r], routes[r2]
    n1 = i + 1 + cnt[r2] - j
    n2 = j + cnt[r] - i - 1
    new1 = jnp.where(idx <= i, a, b[jnp.clip(j + idx - i - 1, 0, L - 1)])
    new2 = jnp.where(idx < j, b, a[jnp.clip(i + 1 + idx - j, 0, L - 1)])
    new1 = jnp.where(idx < n1, new1, -1)
    new2 = jnp.where(idx < n2, new2, -1)
    return routes.at[r].set(new1).at[r2].set(new2), cnt.at[r].set(n1).at[r2].set(n2)


def exchange_segments(row: jax.Array, p, q, r, variant) -> jax.Array:
    """A pure 3-opt reconnection of ``A B C D`` (``B = p+1..q``, ``C = q+1..r``, ``p < q < r``):
    variant 0 ``A C B D``, 1 ``A C B' D``, 2 ``A C' B D``, 3 ``A B' C' D`` (``'`` reversed;
    an index remap)."""
    idx = jnp.arange(row.shape[0])
    swap = variant <= 2
    n1 = jnp.where(swap, r - q, q - p)  # length of the first of the two middle blocks
    k = idx - p - 1  # offset into the middle
    first, second = k < n1, k - n1
    # the first block: C (swap) or B; the second: B (swap) or C
    s1, e1 = jnp.where(swap, q + 1, p + 1), jnp.where(swap, r, q)
    s2, e2 = jnp.where(swap, p + 1, q + 1), jnp.where(swap, q, r)
    rev1 = (variant == 2) | (variant == 3)
    rev2 = (variant == 1) | (variant == 3)
    src1 = jnp.where(rev1, e1 - k, s1 + k)
    src2 = jnp.where(rev2, e2 - second, s2 + second)
    src = jnp.where((idx <= p) | (idx > r), idx, jnp.where(first, src1, src2))
    return row[src]


# --------------------------------------------------------------------------- applies
# Each takes the move's fields ``(routes, cnt, r, r2, i, j, v, w, seg, rev)`` (those of
# :func:`apply_move`) and returns the new ``(routes, cnt)``.
def _two_opt_succ(routes, cnt, r, r2, i, j, v, w, seg, rev):
    return routes.at[r].set(two_opt_apply(routes[r], i + 1, j)), cnt


def _two_opt_pred(routes, cnt, r, r2, i, j, v, w, seg, rev):
    return routes.at[r].set(two_opt_apply(routes[r], i, j - 1)), cnt


def _swap(routes, cnt, r, r2, i, j, v, w, seg, rev):
    return routes.at[r, i].set(w).at[r2, j].set(v), cnt


def _or_opt(routes, cnt, r, r2, i, j, v, w, seg, rev):
    return move_segment(routes, cnt, r, r2, i, j, seg, rev)


def _two_opt_star(routes, cnt, r, r2, i, j, v, w, seg, rev):
    return exchange_tails(routes, cnt, r, r2, i, j)


def _or3(routes, cnt, r, r2, i, j, v, w, seg, rev):
    return routes.at[r].set(exchange_segments(routes[r], i, j, v, w)), cnt


def _insert(routes, cnt, r, r2, i, j, v, w, seg, rev):
    return insert_node(routes, cnt, r2, j, v)


def _drop(routes, cnt, r, r2, i, j, v, w, seg, rev):
    return drop_position(routes, cnt, r, i)


def insert_node(routes, cnt, r, j, v):
    """Put node ``v`` (on no route) into route ``r`` right after its position ``j``."""
    L = routes.shape[1]
    idx = jnp.arange(L)
    row = routes[r]
    out = jnp.where(idx <= j, row, jnp.where(idx == j + 1, v, row[jnp.maximum(idx - 1, 0)]))
    return routes.at[r].set(jnp.where(idx < cnt[r] + 1, out, -1)), cnt.at[r].add(1)


def drop_position(routes, cnt, r, i):
    """Take position ``i`` out of route ``r`` (its node then sits on no route)."""
    L = routes.shape[1]
    idx = jnp.arange(L)
    row = routes[r]
    out = row[jnp.minimum(jnp.where(idx >= i, idx + 1, idx), L - 1)]
    return routes.at[r].set(jnp.where(idx < cnt[r] - 1, out, -1)), cnt.at[r].add(-1)


class Move(NamedTuple):
    """One entry of the move table: its name and its apply on route rows."""

    name: str
    apply: Callable


#: The move kinds, indexed by ``kind`` (the local search's moves, the kicks' relocations and
#: swaps). Relocate is Or-opt of one entry (``seg = 1``, ``rev = 0``), so it shares that apply.
MOVES: tuple[Move, ...] = (
    Move("2-opt-succ", _two_opt_succ),  # reverse positions i+1..j of route r
    Move("2-opt-pred", _two_opt_pred),  # reverse positions i..j−1 of route r
    Move("relocate", _or_opt),  # position i of r to right after position j of r2
    Move("swap", _swap),  # v (position i of r) and w (position j of r2) trade places
    Move("or-opt", _or_opt),  # seg entries from position i of r to after j of r2 (rev: reversed)
    Move("2-opt*", _two_opt_star),  # r continues after i with r2's tail from j
    Move("or-3opt", _or3),  # route r's positions i+1..j and j+1..v trade places, variant w
    Move("insert", _insert),  # v, an optional target on no route, to right after position j of r2
    Move("drop", _drop),  # position i of r (an optional target) to no route
)
KIND = {mv.name: k for k, mv in enumerate(MOVES)}
_APPLIES = tuple(dict.fromkeys(mv.apply for mv in MOVES))  # each apply once (one switch branch)
_BRANCH = tuple(_APPLIES.index(mv.apply) for mv in MOVES)


def apply_move(routes, cnt, kind, r, r2, i, j, v, w, seg=1, rev=0):
    """Apply one move of :data:`MOVES` (kind: 0 2-opt-succ, 1 2-opt-pred, 2 relocate, 3 swap,
    4 Or-opt: ``seg`` consecutive entries from position ``i`` of ``r`` to after ``j`` of ``r2``
    (``j`` as before the removal), 5 2-opt*: ``r`` continues after position ``i`` with ``r2``'s
    tail from position ``j``, 6 or-3opt: route ``r``'s positions ``i+1..j`` and ``j+1..v`` trade
    places, :func:`exchange_segments`, 7 insert: node ``v`` (on no route) to right after position
    ``j`` of ``r2``, 8 drop: position ``i`` of ``r`` to no route). ``v`` / ``w``: the nodes a swap
    exchanges."""
    branch = jnp.asarray(_BRANCH, jnp.int32)[kind]
    return jax.lax.switch(branch, _APPLIES, routes, cnt, r, r2, i, j, v, w, seg, rev)


# --------------------------------------------------------------------------- tour moves
def n_real(tour: jax.Array) -> jax.Array:
    """Real positions ``L`` of a local tour row."""
    return (tour >= 0).sum()


def two_opt_delta(tour, d, i, j, L):
    """Length change of reversing positions ``i..j`` (``1 ≤ i < j ≤ L−1``) of a closed tour;
    ``d(a, b)`` returns the distance between slots (a callable, so no matrix is gathered)."""
    a, b = tour[i - 1], tour[i]
    c, e = tour[j], tour[(j + 1) % L]
    return two_opt_gain(d(a, c), d(b, e), d(a, b), d(c, e))


def two_opt_apply(tour, i, j):
    """Reverse positions ``i..j`` of one tour row (the 2-opt move: :func:`reverse`)."""
    return reverse(tour, i, j)


def relocate_delta(tour, d, i, j, L):
    """Length change of moving the node at position ``i`` (``≥ 1``) to just after position
    ``j ∉ {i−1, i}`` (positions of the tour before the move); ``d`` as in :func:`two_opt_delta`."""
    x, p, q = tour[i], tour[i - 1], tour[(i + 1) % L]
    u, v = tour[j], tour[(j + 1) % L]
    return insertion_cost(d(u, x), d(x, v), d(u, v)) - removal_gain(d(p, x), d(x, q), d(p, q))


def relocate_apply(tour, i, j):
    """Move position ``i`` to just after position ``j`` (index remap)."""
    pos = jnp.arange(tour.shape[0])
    fwd = jnp.where((pos >= i) & (pos < j), pos + 1, jnp.where(pos == j, i, pos))  # j > i
    bwd = jnp.where(pos == j + 1, i, jnp.where((pos >= j + 2) & (pos <= i), pos - 1, pos))  # j < i
    return tour[jnp.where(j > i, fwd, bwd)]


def two_opt_descent(tour: jax.Array, d: jax.Array, max_steps: int | jax.Array) -> jax.Array:
    """Best-improvement 2-opt on one closed local tour until no move gains more than a relative
    1e-6 or ``max_steps`` moves were made. ``d`` is the block's ``(W, W)`` distance matrix."""
    W = tour.shape[0]
    L = n_real(tour)
    pos = jnp.arange(W)
    ii, jj = pos[:, None], pos[None, :]
    ok = (ii >= 1) & (jj > ii) & (jj <= L - 1)

    def gains(t):
        f = jnp.where(t >= 0, t, t[0])
        prev = f[jnp.maximum(pos - 1, 0)]
        nxt = f[(pos + 1) % jnp.maximum(L, 1)]
        g = two_opt_gain(
            d[prev[:, None], f[None, :]], d[f[:, None], nxt[None, :]], d[prev, f][:, None], d[f, nxt][None, :]
        )
        return jnp.where(ok, g, jnp.inf)

    def length(t):
        f = jnp.where(t >= 0, t, t[0])
        return d[f, jnp.roll(f, -1)].sum()

    def cond(c):
        _t, k, go = c
        return go & (k < max_steps)

    def body(c):
        t, k, _ = c
        g = gains(t)
        flat = reduce.argmin_flat(g)
        i, j = flat // W, flat % W
        better = g[i, j] < -1e-6 * jnp.maximum(length(t), 1e-12)
        return jnp.where(better, two_opt_apply(t, i, j), t), k + 1, better

    t, _, _ = jax.lax.while_loop(cond, body, (tour, jnp.int32(0), L >= 4))
    return t
