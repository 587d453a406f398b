"""The LS form's arrays, topology and score (:mod:`.core` describes the form): the pieces the
move scans (:mod:`.scan`) and the search (:mod:`.core`) share."""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from ..metric import pairs
from ..objectives import j_lambda

TIE = 1e-4  # weight of the total in the LS score (lexicographic tie-break at λ = 0)
EPS = 1e-6  # relative improvement below which a move is not taken


class LSArrays(NamedTuple):
    """Device arrays of the LS form."""

    D: jax.Array  # (N, N) float32 distances, depots copied per robot
    cand: jax.Array  # (N, K) int32 nearest targets of each node (never itself)
    cand_len: jax.Array  # (2, N, K) float32 the candidate edges' lengths: D[v, cand[v]], D[cand[v], v]
    is_target: jax.Array  # (N,) bool
    lo: jax.Array  # (m,) int32 min targets per robot
    hi: jax.Array  # (m,) int32 max targets per robot
    # None when every robot has speed 1 / no robot has a range (then the score is computed
    # exactly as without them, and nothing is spent on them):
    inv_speed: jax.Array | None = None  # (m,) float32 1 / v_k (time per unit of length)
    limit: jax.Array | None = None  # (m,) float32 most time per robot (objectives.device_limit)
    # None: ``hi`` is hard (a move past it is never made). Else the upper bounds are soft: each
    # target over ``hi`` adds this weight (in score units) to the score, and only the route
    # width bounds the sizes (HGS's penalised capacity; :func:`size_excess` reports the rest).
    size_weight: jax.Array | None = None  # () float32
    # None: range limits are lexicographic (a move past them is never made). Else they are
    # soft: each unit of time over a robot's limit adds this weight (in score units) to the
    # score (PyVRP's and HGS's penalised duration); :func:`excess` reports what is left over.
    range_weight: jax.Array | None = None  # () float32
    # None: every robot may hold every node. Else (m, N) bool: robot k may hold LS node v (its
    # skills cover the target's: Problem.allowed; depot copies and padding: every robot); a
    # move or kick that would put a node on a robot not allowed it is never made (skills).
    allowed: jax.Array | None = None  # (m, N) bool
    # None: no payload beyond the size bounds. Else (N,) float32 each LS node's demand (0 on
    # depot copies and padding) and (m,) float32 each robot's capacity: a move or kick that
    # would load a route past its capacity is never made (payloads: Problem.demands).
    load: jax.Array | None = None  # (N,) float32
    capacity: jax.Array | None = None  # (m,) float32
    # None: every target is visited. Else (N,) bool the LS nodes that are optional targets and
    # (N,) float32 their rewards (0 elsewhere): an optional target may sit on no route
    # (``rid = -1``), the local search drops and inserts them (:data:`~.moves.KIND` ``drop`` /
    # ``insert``), and the score counts the rewards of those on no route (:func:`unvisited`).
    optional: jax.Array | None = None  # (N,) bool
    prize: jax.Array | None = None  # (N,) float32


class LSState(NamedTuple):
    routes: jax.Array  # (m, L) int32
    cnt: jax.Array  # (m,) int32
    moves: jax.Array  # () int32 moves applied
    last_gain: jax.Array  # () float32 best score change of the last trip (< 0: improving)


def topology(routes: jax.Array, cnt: jax.Array, N: int):
    """``(succ, pred, pos, rid)``, each ``(N,)`` int32; nodes in no route map to themselves / -1."""
    ar = jnp.arange(N, dtype=jnp.int32)
    none = jnp.full(N, -1, jnp.int32)
    return topology_rows((ar, ar, none, none), routes, cnt, jnp.arange(routes.shape[0], dtype=jnp.int32), N)


def topology_rows(topo, routes: jax.Array, cnt: jax.Array, rows: jax.Array, N: int):
    """``topo`` with the entries of the nodes of routes ``rows`` recomputed: :func:`topology`
    (all rows over the empty topology), or its update after a move that changed only routes
    ``rows`` (e.g. ``(r, r2)``; a move between two routes leaves every node it touched in one
    of them), ``O(|rows| · L)`` instead of ``O(m · L)``."""
    succ, pred, pos, rid = topo
    sub, sc = routes[rows], cnt[rows]
    L = routes.shape[1]
    p = jnp.arange(L)[None, :]
    valid = p < sc[:, None]
    nxt = jnp.where(p + 1 < sc[:, None], p + 1, 0)
    prv = jnp.where(p > 0, p - 1, jnp.maximum(sc[:, None] - 1, 0))
    node = jnp.where(valid, sub, N).ravel()  # N: dropped
    put = lambda a, v: a.at[node].set(v.ravel().astype(jnp.int32), mode="drop")  # noqa: E731
    return (
        put(succ, jnp.take_along_axis(sub, nxt, 1)),
        put(pred, jnp.take_along_axis(sub, prv, 1)),
        put(pos, jnp.broadcast_to(p, sub.shape)),
        put(rid, jnp.broadcast_to(rows[:, None], sub.shape)),
    )


def route_legs(D: jax.Array, routes: jax.Array, cnt: jax.Array) -> jax.Array:
    """``(m, L)`` length of the leg leaving each slot (the last real slot's leg closes the
    cycle; 0 on padding)."""
    _m, L = routes.shape
    p = jnp.arange(L)[None, :]
    valid = p < cnt[:, None]
    nxt = jnp.where(p + 1 < cnt[:, None], p + 1, 0)
    a = jnp.where(valid, routes, 0)
    b = jnp.where(valid, jnp.take_along_axis(routes, nxt, 1), 0)
    return jnp.where(valid, pairs(D, a, b), 0.0)


def route_lengths(D: jax.Array, routes: jax.Array, cnt: jax.Array) -> jax.Array:
    """``(m,)`` closed lengths in LS form."""
    return route_legs(D, routes, cnt).sum(-1)


def score(times: jax.Array, lam) -> jax.Array:
    """LS score over the last axis: ``J(λ) + TIE·Σ T``."""
    return j_lambda(times, lam) + TIE * times.sum(-1)


def best_objective(routes: jax.Array, cnt: jax.Array, arrays: LSArrays, lam) -> jax.Array:
    """``J(λ)`` of LS-form routes (their :func:`score` without the tie-break; plus the rewards
    left, :func:`unvisited`): what a search reports per round, comparable with the colony's
    objective (which visits every target)."""
    t = route_lengths(arrays.D, routes, cnt)
    t = t if arrays.inv_speed is None else t * arrays.inv_speed
    return j_lambda(t, lam) + unvisited(arrays, routes, cnt)


def excess(times: jax.Array, arrays: LSArrays) -> jax.Array:
    """How far the routes' times go past their limits, summed over the last axis (0 within)."""
    if arrays.limit is None:
        return jnp.zeros(times.shape[:-1], times.dtype)
    return jnp.maximum(times - arrays.limit, 0.0).sum(-1)


def rank(lengths: jax.Array, arrays: LSArrays, lam) -> tuple[jax.Array, jax.Array]:
    """``(excess, score)`` of route lengths: what the search minimises, in that order (without
    optional targets; with them :func:`rank_routes`)."""
    t = lengths if arrays.inv_speed is None else lengths * arrays.inv_speed
    return excess(t, arrays), score(t, lam)


def unvisited(arrays: LSArrays, routes: jax.Array, cnt: jax.Array) -> jax.Array:
    """The rewards of the optional targets on no route, summed (0 without
    :attr:`LSArrays.optional`): what the score adds to ``J`` for them — ``J − Σ reward
    visited`` up to the constant ``Σ reward``, the same units."""
    if arrays.prize is None:
        return jnp.float32(0.0)
    return arrays.prize.sum() - on_routes(arrays.prize, routes, cnt).sum()


def rank_routes(routes: jax.Array, cnt: jax.Array, arrays: LSArrays, lam) -> tuple[jax.Array, jax.Array]:
    """:func:`rank` of LS-form routes, their score counting the rewards left (:func:`unvisited`)."""
    ex, sc = rank(route_lengths(arrays.D, routes, cnt), arrays, lam)
    return ex, sc + unvisited(arrays, routes, cnt)


def size_excess(cnt: jax.Array, arrays: LSArrays, has_depot: bool) -> jax.Array:
    """Targets over the robots' upper bounds, summed (0 within them: what soft bounds allow)."""
    return jnp.maximum(cnt - int(has_depot) - arrays.hi, 0).sum(-1)


def lex_less(a: tuple, b: tuple) -> jax.Array:
    """``a < b`` for ``(excess, score)`` pairs: less excess first (beyond a relative 1e-6 of
    the scores), then a lower score."""
    tol = 1e-6 * jnp.maximum(jnp.abs(a[1]), jnp.abs(b[1]))
    return (a[0] < b[0] - tol) | ((a[0] <= b[0] + tol) & (a[1] < b[1]))


def keep_better(take, st, routes, cnt, score, excess) -> tuple[jax.Array, jax.Array, jax.Array, jax.Array]:
    """A search state's best-so-far ``(best_routes, best_cnt, best_score, best_excess)`` after
    a candidate ``(routes, cnt, score, excess)``: the candidate's where ``take`` (it is better,
    :func:`lex_less`), else ``st``'s own."""
    return (
        jnp.where(take, routes, st.best_routes),
        jnp.where(take, cnt, st.best_cnt),
        jnp.where(take, score, st.best_score),
        jnp.where(take, excess, st.best_excess),
    )


#: Gains of moves that reduce the range excess are that reduction times this: far below the
#: gain of any move that leaves the excess as it is (lexicographic order in one float32).
EXCESS_SCALE = 1e20


def score_changes(lengths, arrays: LSArrays, lam, n_t=None):
    """``(cur, top_i, new_score)`` of routes of these ``lengths``: the current score, the
    routes by decreasing time (the three longest) and ``new_score(r1, d1, r2, d2,
    s1=None, s2=None)``, the score change when routes ``r1`` / ``r2`` change length by ``d1``
    / ``d2`` (``r1 == r2``: one route by ``d1 + d2``; with soft bounds and ``n_t`` the routes'
    target counts, also size by ``s1`` / ``s2`` targets), range excess first
    (:data:`EXCESS_SCALE`). O(1) per move: a move changes at most two routes, so the new max
    is the larger of their new times and the longest of the other routes — the first of the
    three longest that is neither."""
    spd = arrays.inv_speed
    T = lengths if spd is None else lengths * spd
    cur = score(T, lam)
    tol = 1e-6 * jnp.abs(cur)
    t_max = T.max()
    top_v, top_i = jax.lax.top_k(T, min(3, T.shape[0]))

    def size_pen(r, ds):
        """Change of the soft-bound penalty when route ``r`` changes by ``ds`` targets."""
        over = lambda s: jnp.maximum(s - arrays.hi[r], 0)  # noqa: E731
        return arrays.size_weight * (over(n_t[r] + ds) - over(n_t[r])).astype(T.dtype)

    def new_score(r1, d1, r2, d2, s1=None, s2=None):
        same = r1 == r2
        t1 = T[r1] + (d1 + jnp.where(same, d2, 0.0)) * (1.0 if spd is None else spd[r1])
        t2 = jnp.where(same, -jnp.inf, T[r2] + d2 * (1.0 if spd is None else spd[r2]))
        rest = jnp.full_like(t1, -jnp.inf)
        for q in reversed(range(top_v.shape[0])):
            rest = jnp.where((top_i[q] != r1) & (top_i[q] != r2), top_v[q], rest)
        d_t = t1 - T[r1] + jnp.where(same, 0.0, t2 - T[r2])
        gain = (lam + TIE) * d_t + (1.0 - lam) * (jnp.maximum(rest, jnp.maximum(t1, t2)) - t_max)
        if arrays.limit is not None:
            lim = arrays.limit
            dex = jnp.maximum(t1 - lim[r1], 0.0) - jnp.maximum(T[r1] - lim[r1], 0.0)
            dex = dex + jnp.where(
                same, 0.0, jnp.maximum(t2 - lim[r2], 0.0) - jnp.maximum(T[r2] - lim[r2], 0.0)
            )
            if arrays.range_weight is None:
                gain = jnp.where(dex > tol, jnp.inf, jnp.where(dex < -tol, dex * EXCESS_SCALE, gain))
            else:
                gain = gain + arrays.range_weight * jnp.where(jnp.abs(dex) > tol, dex, 0.0)
        if arrays.size_weight is not None and s1 is not None:
            gain = gain + jnp.where(same, 0.0, size_pen(r1, s1) + size_pen(r2, s2))
        return gain

    return cur, top_i, new_score


def take_bar(cur, r, r2, top_i, lam):
    """The gain a move of routes ``r`` / ``r2`` needs to be taken: EPS of the score, which is
    float32 noise for a move that changes the longest route; a move that leaves it alone
    changes the score by (λ + TIE)·d exactly (its max term is 0), so EPS of that share: else,
    at λ = 0, the tie-break on the total would count only for gains above EPS / TIE = 1 % of J."""
    touches = (r == top_i[0]) | (r2 == top_i[0])
    return -EPS * jnp.maximum(jnp.abs(cur), 1e-9) * jnp.where(touches, 1.0, jnp.minimum(lam + TIE, 1.0))


def may_hold(arrays: LSArrays, robot, node) -> jax.Array | bool:
    """Whether ``robot`` may hold ``node`` (broadcast arrays of robot indices ``≥ 0`` and LS
    nodes; ``True`` without :attr:`LSArrays.allowed`)."""
    if arrays.allowed is None:
        return True
    return arrays.allowed[robot, node]


def on_routes(values: jax.Array, routes: jax.Array, cnt: jax.Array) -> jax.Array:
    """``(m, L)``: the per-node ``values`` (``(N,)``) of each route entry, 0 on padding."""
    valid = jnp.arange(routes.shape[1])[None, :] < cnt[:, None]
    return jnp.where(valid, values[jnp.maximum(routes, 0)], 0)


def route_loads(arrays: LSArrays, routes: jax.Array, cnt: jax.Array) -> jax.Array | None:
    """``(m,)`` each route's load (the demands of its nodes, summed); ``None`` without
    :attr:`LSArrays.load`."""
    if arrays.load is None:
        return None
    return on_routes(arrays.load, routes, cnt).sum(-1)


def prefix_loads(arrays: LSArrays, routes: jax.Array, cnt: jax.Array) -> jax.Array | None:
    """``(N,)`` for each node on a route, the load of its route from the start up to and
    including it (0 off the routes; what a 2-opt* keeps of each route); ``None`` without
    :attr:`LSArrays.load`."""
    if arrays.load is None:
        return None
    N = arrays.cand.shape[0]
    q = jnp.cumsum(on_routes(arrays.load, routes, cnt), axis=1)
    dest = jnp.where(jnp.arange(routes.shape[1])[None, :] < cnt[:, None], routes, N).ravel()
    return jnp.zeros(N + 1, q.dtype).at[dest].set(q.ravel(), mode="drop")[:N]


def carries(arrays: LSArrays, robot, new_load) -> jax.Array | bool:
    """Whether ``robot``'s route may carry ``new_load`` (broadcast; ``True`` without
    :attr:`LSArrays.load`): at most its device capacity (:func:`~.form.slot_loads`)."""
    if arrays.load is None or arrays.capacity is None:
        return True
    return new_load <= arrays.capacity[robot]


def suffix_barred(arrays: LSArrays, routes: jax.Array, cnt: jax.Array) -> jax.Array | None:
    """``(m, N)`` int32: for each robot ``k`` and node ``v`` on a route, how many nodes after
    ``v`` on its route robot ``k`` may not hold (what a 2-opt* that hands that tail to ``k``
    would break; 0 off the routes); ``None`` without :attr:`LSArrays.allowed`. ``O(m² L)``."""
    if arrays.allowed is None:
        return None
    N = arrays.cand.shape[0]
    p = jnp.arange(routes.shape[1])[None, :]
    valid = p < cnt[:, None]
    node = jnp.where(valid, routes, 0)
    barred = (~arrays.allowed[:, node] & valid[None]).astype(jnp.int32)  # (m, m_routes, L)
    after = jnp.cumsum(barred[..., ::-1], axis=-1)[..., ::-1] - barred  # strictly after each slot
    dest = jnp.where(valid, routes, N).ravel()
    out = jnp.zeros((arrays.allowed.shape[0], N + 1), jnp.int32)
    return out.at[:, dest].set(after.reshape(after.shape[0], -1), mode="drop")[:, :N]


def changed_nodes(before, after) -> jax.Array:
    """``(N,)`` bool: nodes whose successor, predecessor or robot differ between two
    :func:`topology` results (the ends of every edge a move or kick changed)."""
    return (before[0] != after[0]) | (before[1] != after[1]) | (before[3] != after[3])
