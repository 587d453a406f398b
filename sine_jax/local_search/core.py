"""Local search on device: 2-opt, relocate and Or-opt (segments of 2–3, either orientation)
inside a route; relocate, swap, Or-opt and (with depots) 2-opt* between robots.

All moves are scored by the change of ``J = λ·Σ T_k + (1−λ)·max T_k`` over the robots' times
``T_k = L_k / v_k`` (plus a tiny tie-break on the total, so that at λ = 0 shortening a robot
that is not the longest still counts), are driven by candidate lists, respect per-robot size
bounds, and run in a fixed-shape ``lax.while_loop`` (best improvement, one move per trip,
capped). Range limits are lexicographic: a move that takes the routes further past their
limits is never made, one that brings them closer always beats one that does not, and among
the rest ``J`` decides (so a search that starts within the limits stays there).

Two options serve large, tightly bounded problems (sine+'s ILS turns them on where an upper
size bound binds): **soft upper bounds** (``LSArrays.size_weight``: a route may hold more
than ``hi`` targets, each one over costing that weight, as HGS penalises excess capacity), and
**don't-look bits** (``local_search(active=A)``: a trip scans the moves of ``A`` nodes whose
route neighbours changed, not all ``N``).

Representation ("LS form"): depots are given one private copy per robot (node ``n + k``), so
every route is a cycle over its own nodes and the three route shapes look the same:

* ``routes``: ``(m, L)`` int32 node ids, ``-1`` padding; with depots slot 0 holds robot
  ``k``'s depot copy and never moves;
* ``cnt``: ``(m,)`` int32 entries per route (depot copy included).

Distances ``D`` are travelled row → column, and arriving at robot ``k``'s depot copy is
arriving at its end (:func:`~sine_jax.problem.problem.slot_distances`): the closing leg of a
cycle is the leg to the end (0 on an open path). The moves keep the depot copy at slot 0 and
reverse only segments of targets, so each delta below reads every changed leg in its
direction of travel.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from .. import reduce
from ..metric import pairs
from ..objectives import j_lambda
from .moves import SEG_MAX, apply_move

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
    """``J(λ)`` of LS-form routes (their :func:`score` without the tie-break): what a search
    reports per round, comparable with the colony's objective."""
    t = route_lengths(arrays.D, routes, cnt)
    return j_lambda(t if arrays.inv_speed is None else t * arrays.inv_speed, lam)


def excess(times: jax.Array, arrays: LSArrays) -> jax.Array:
    """How far the routes' times go past their limits, summed over the last axis (0 within)."""
    if arrays.limit is None:
        return jnp.zeros(times.shape[:-1], times.dtype)
    return jnp.maximum(times - arrays.limit, 0.0).sum(-1)


def rank(lengths: jax.Array, arrays: LSArrays, lam) -> tuple[jax.Array, jax.Array]:
    """``(excess, score)`` of route lengths: what the search minimises, in that order."""
    t = lengths if arrays.inv_speed is None else lengths * arrays.inv_speed
    return excess(t, arrays), score(t, lam)


def size_excess(cnt: jax.Array, arrays: LSArrays, has_depot: bool) -> jax.Array:
    """Targets over the robots' upper bounds, summed (0 within them: what soft bounds allow)."""
    return jnp.maximum(cnt - int(has_depot) - arrays.hi, 0).sum(-1)


def lex_less(a: tuple, b: tuple) -> jax.Array:
    """``a < b`` for ``(excess, score)`` pairs: less excess first (beyond a relative 1e-6 of
    the scores), then a lower score."""
    tol = 1e-6 * jnp.maximum(jnp.abs(a[1]), jnp.abs(b[1]))
    return (a[0] < b[0] - tol) | ((a[0] <= b[0] + tol) & (a[1] < b[1]))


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
            gain = jnp.where(dex > tol, jnp.inf, jnp.where(dex < -tol, dex * EXCESS_SCALE, gain))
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


def best_move(
    routes, cnt, arrays: LSArrays, lam, has_depot: bool, inter: bool, rows=None, topo=None, lengths=None
):
    """Score candidate moves; return ``(gain, cur, move, row_gain, bar)``: the best move as
    ``(kind, r, r2, i, j, v, w, seg, rev)`` and its ``gain``, the change of the LS score
    (negative = improving), the current score ``cur``, each scanned node's best gain and the
    gain below which the move is taken (``bar < 0``: float32 noise above it).

    ``rows``: ``(A,)`` the nodes whose moves are scanned (``-1``: none; default every node);
    ``topo``: the routes' :func:`topology` and ``lengths`` their :func:`route_lengths` when
    the caller has them.
    """
    D = arrays.D
    d = lambda x, y: pairs(D, x, y)  # noqa: E731
    N = arrays.cand.shape[0]
    m = routes.shape[0]
    succ, pred, pos, rid = topology(routes, cnt, N) if topo is None else topo
    need_legs = lengths is None or (inter and has_depot)  # 2-opt* reads the prefix lengths
    legs = route_legs(D, routes, cnt) if need_legs else None
    L = legs.sum(-1) if lengths is None else lengths
    n_t = cnt - int(has_depot)
    # Each distance is read once where it can be: what depends on the scanned node only is
    # computed per row (R,) and broadcast over its K candidates, the legs on the routes per
    # node (N,), the candidate edges are tabled (``cand_len``); only the distances between a
    # node's and a candidate's route neighbours are read per (row, candidate).
    ar = jnp.arange(N)
    a0 = ar if rows is None else jnp.maximum(rows, 0)  # (R,)
    out_leg = d(ar, succ)  # (N,) the leg leaving each node on its route (0 off the routes)
    in_leg = d(pred, ar)  # (N,) the leg arriving at it
    c = arrays.cand if rows is None else arrays.cand[a0]
    d_ac, d_ca = arrays.cand_len if rows is None else arrays.cand_len[:, a0]  # D[a, c], D[c, a]
    row = lambda v: v[:, None]  # noqa: E731  (R,) → broadcast over the candidates
    a = jnp.broadcast_to(row(a0), c.shape)
    ra0 = rid[a0] if rows is None else jnp.where(rows >= 0, rid[a0], -1)  # an unused row: no move
    ra, rc = jnp.broadcast_to(row(ra0), c.shape), rid[c]
    pa, pc = jnp.broadcast_to(row(pos[a0]), c.shape), pos[c]
    routed = (ra >= 0) & (rc >= 0)
    cur, top_i, new_score = score_changes(L, arrays, lam, n_t)
    # a route's most targets: its bound, or (soft bounds) what its row can hold
    soft = arrays.size_weight is not None
    cap = jnp.full_like(arrays.hi, routes.shape[1] - int(has_depot)) if soft else arrays.hi

    big = jnp.float32(jnp.inf)
    # --- 2-opt inside a route: make (a, c) an edge.
    same = routed & (ra == rc) & (a != c)
    first = pa < pc
    u = jnp.where(first, a, c)
    x = jnp.where(first, c, a)
    pu = jnp.minimum(pa, pc)
    su, sx = succ[u], succ[x]
    d_ux = jnp.where(first, d_ac, d_ca)
    d_succ = d_ux + d(su, sx) - out_leg[u] - out_leg[x]
    g_succ = jnp.where(same, new_score(ra, d_succ, ra, 0.0 * d_succ), big)
    qu, qx = pred[u], pred[x]
    d_pred = d_ux + d(qu, qx) - in_leg[u] - in_leg[x]
    ok_pred = same & ((pu >= 1) | (not has_depot))
    g_pred = jnp.where(ok_pred, new_score(ra, d_pred, ra, 0.0 * d_pred), big)

    # --- relocate target a to right after / before c (intra or, with inter, between robots).
    s_a0, q_a0 = succ[a0], pred[a0]
    sa_, qa_ = row(s_a0), row(q_a0)
    gain_rm = row(in_leg[a0] + out_leg[a0] - d(q_a0, s_a0))  # removal shortens ra by this
    target_a = row(arrays.is_target[a0])
    pc_ = pred[c]

    def reloc(anchor, ins):
        """Relocate a right after ``anchor`` (c or pred c), ``ins`` its insertion cost."""
        r_anc = rid[anchor]
        intra = r_anc == ra
        ok = routed & target_a & (anchor != a) & (anchor != qa_) & (r_anc >= 0)
        if inter:
            room = (n_t[ra] - 1 >= arrays.lo[ra]) & (n_t[r_anc] + 1 <= cap[r_anc])
            ok = ok & (intra | room)
        else:
            ok = ok & intra
        d_intra = ins - gain_rm
        one = jnp.ones_like(ra)
        g = jnp.where(
            intra,
            new_score(ra, d_intra, ra, 0.0 * d_intra),
            new_score(ra, -gain_rm, jnp.maximum(r_anc, 0), ins, -one, one),
        )
        return jnp.where(ok, g, big), anchor

    g_after, anc_after = reloc(c, d_ca + d(a, succ[c]) - out_leg[c])
    g_before, anc_before = reloc(pc_, d(pc_, a) + d_ac - in_leg[c])

    # (gain, kind, anchor, seg, rev) per move family; anchor None = the candidate c itself.
    fams = [
        (g_succ, 0, None, 1, 0),
        (g_pred, 1, None, 1, 0),
        (g_after, 2, anc_after, 1, 0),
        (g_before, 2, anc_before, 1, 0),
    ]
    if inter:
        # --- swap target a (robot ra) with target c (robot rc ≠ ra): a takes c's place.
        d_a = d(qa_, c) + d(c, sa_) - row(in_leg[a0]) - row(out_leg[a0])
        d_c = d(pc_, a) + d(a, succ[c]) - in_leg[c] - out_leg[c]
        ok_sw = routed & (ra != rc) & target_a & arrays.is_target[c]
        fams.append((jnp.where(ok_sw, new_score(ra, d_a, jnp.maximum(rc, 0), d_c), big), 3, None, 1, 0))

    if inter and has_depot:
        # --- 2-opt* between depot routes: a (robot ra) continues with c and the rest of c's
        # route (robot rc ≠ ra); pred(c) continues with what followed a. New edges (a, c) and
        # (pred c, succ a); each moved tail now closes at its new robot's depot.
        pp = jnp.arange(routes.shape[1])[None, :]
        # distance from the depot copy to slot p (the closing leg, at the last slot, never counts)
        P = jnp.cumsum(legs, axis=1) - legs
        node = jnp.where(pp < cnt[:, None], routes, N)
        Pn = jnp.zeros(N + 1, D.dtype).at[node.ravel()].set(P.ravel())[:N]
        end = routes[jnp.arange(m), jnp.maximum(cnt - 1, 0)]  # last node of each route
        dep = routes[:, 0]
        rA, rC = jnp.maximum(ra, 0), jnp.maximum(rc, 0)
        a_last = pa == cnt[rA] - 1
        close = d(end[:, None], dep[None, :])  # (m, m) from each route's last node to each depot
        new_a = Pn[a] + d_ac + (L[rC] - Pn[c] - close[rC, rC]) + close[rC, rA]
        tail_a = d(pc_, sa_) + (L[rA] - Pn[sa_] - close[rA, rA]) + close[rA, rC]
        new_c = Pn[pc_] + jnp.where(a_last, d(pc_, dep[rC]), tail_a)
        nt_a = pa + cnt[rC] - pc
        nt_c = pos[pc_] + cnt[rA] - pa - 1
        ok_st = routed & (ra != rc) & arrays.is_target[c]
        ok_st = (
            ok_st & (nt_a >= arrays.lo[rA]) & (nt_a <= cap[rA]) & (nt_c >= arrays.lo[rC]) & (nt_c <= cap[rC])
        )
        g_st = new_score(rA, new_a - L[rA], rC, new_c - L[rC], nt_a - n_t[rA], nt_c - n_t[rC])
        fams.append((jnp.where(ok_st, g_st, big), 5, None, 1, 0))

    # --- Or-opt: the segment a, succ(a)[, succ²(a)] (route order, no wrap past the route's
    # end, targets only) moves next to c: right after c (a beside c), or right after pred(c)
    # reversed (a beside c again); intra or, with inter, to c's robot.
    nodes = [a0]  # the segment, per row
    inner = jnp.zeros_like(out_leg[a0])  # the segment's own edges (they move with it)
    for seg in range(2, SEG_MAX + 1):
        nodes.append(succ[nodes[-1]])
        inner = inner + out_leg[nodes[-2]]
        e0 = nodes[-1]
        e = row(e0)
        rm = row(in_leg[a0] + out_leg[e0] - d(q_a0, succ[e0]))
        ok_seg = routed & target_a & (pa + seg <= cnt[ra]) & (cnt[ra] >= seg + 1)
        for anchor, rev in ((c, 0), (pc_, 1)):
            r_anc = rid[anchor]
            inside = anchor == qa_
            for x in nodes:
                inside = inside | (anchor == row(x))
            # the anchor's leg to its successor is c's out leg (after c) or c's in leg
            ins = d_ca + d(e, succ[c]) - out_leg[c] if rev == 0 else d(pc_, e) + d_ac - in_leg[c]
            intra = r_anc == ra
            ok = ok_seg & ~inside & (r_anc >= 0)
            if inter:
                room = (n_t[ra] - seg >= arrays.lo[ra]) & (
                    n_t[jnp.maximum(r_anc, 0)] + seg <= cap[jnp.maximum(r_anc, 0)]
                )
                ok = ok & (intra | room)
            else:
                ok = ok & intra
            sg = jnp.full_like(ra, seg)
            g = jnp.where(
                intra,
                new_score(ra, ins - rm, ra, 0.0 * rm),
                new_score(ra, -rm - row(inner), jnp.maximum(r_anc, 0), ins + row(inner), -sg, sg),
            )
            fams.append((jnp.where(ok, g, big), 4, anchor, seg, rev))

    G = jnp.stack([f[0] for f in fams])  # (T, R, K)
    # jnp.argmin(G) in two steps (the first family holding the least gain, then its first
    # entry): plain min reductions over the whole stack, an index search over one family only
    t = reduce.argmin(G.min(axis=(1, 2)), axis=0)
    ia, kc = jnp.unravel_index(reduce.argmin_flat(G[t]), G.shape[1:])
    gain = G[t, ia, kc]
    av, cv = a[ia, kc], c[ia, kc]
    # Decode the family into (kind, r, r2, i, j, v, w, seg, rev).
    pick = lambda vals: jnp.asarray(vals)[t]  # noqa: E731
    kind = pick([f[1] for f in fams]).astype(jnp.int32)
    anc = jnp.stack([(cv if f[2] is None else f[2][ia, kc]) for f in fams])[t]
    seg = pick([f[3] for f in fams]).astype(jnp.int32)
    rev = pick([f[4] for f in fams]).astype(jnp.int32)
    r = rid[av]
    r2 = jnp.where(kind == 3, rid[cv], rid[anc])
    i = jnp.where(kind <= 1, jnp.minimum(pos[av], pos[cv]), pos[av])
    j = jnp.select([kind <= 1, kind == 3], [jnp.maximum(pos[av], pos[cv]), pos[cv]], pos[anc])
    bar = take_bar(cur, r, r2, top_i, lam)
    return gain, cur, (kind, r, r2, i, j, av, cv, seg, rev), G.min(axis=(0, 2)), bar


def or3_move(arrays: LSArrays, lam, topo, lengths):
    """The best pure 3-opt move inside a route: cut after positions ``p < q < r``, so the route
    reads ``A B C D`` with ``B = p+1..q`` and ``C = q+1..r``, and reconnect as one of
    ``A C B D`` (variant 0: the two segments trade places, orientation kept; or-opt is its case
    ``|B| ≤ 3``), ``A C B' D`` (1), ``A C' B D`` (2) or ``A B' C' D`` (3), ``'`` reversed.

    Scanned over the candidate lists, ``O(4·N·K²)``: for the cut after ``a`` (position ``p``)
    and ``b = succ a``, the new edges at ``a`` and at ``b`` are candidate edges (one end a
    candidate of ``a``, the other of ``b``); the third closes the gap. Returns ``(gain, move,
    bar)`` as :func:`best_move` does (kind 6: positions ``i = p``, ``j = q``, ``v = r``,
    ``w`` the variant).
    """
    D = arrays.D
    d = lambda x, y: pairs(D, x, y)  # noqa: E731
    N = arrays.cand.shape[0]
    succ, pred, pos, rid = topo
    cur, top_i, new_score = score_changes(lengths, arrays, lam)
    ar = jnp.arange(N)
    b = succ
    out_leg = d(ar, succ)
    in_leg = d(pred, ar)
    x = arrays.cand[:, :, None]  # (N, K, 1) a candidate of a
    y = arrays.cand[b][:, None, :]  # (N, 1, K) a candidate of b
    ra = rid[:, None, None]
    p = pos[:, None, None]
    base = (ra >= 0) & (rid[x] == ra) & (rid[y] == ra) & (pos[b] == pos + 1)[:, None, None]
    d_ax = arrays.cand_len[0][:, :, None]  # D[a, x]
    d_yb = arrays.cand_len[1][b][:, None, :]  # D[y, b]
    d_by = arrays.cand_len[0][b][:, None, :]  # D[b, y]
    o_a = out_leg[:, None, None]
    px, py = pos[x], pos[y]
    # (delta, ok) per variant; where x and y sit in A B C D is in :func:`_or3_cuts`
    variants = [
        # 0 A C B D: x = C's first, y = C's last
        (d_ax + d_yb + d(pred[x], succ[y]) - o_a - in_leg[x] - out_leg[y], (px >= p + 2) & (py >= px)),
        # 1 A C B' D: x = C's first, y = D's first (b now joins it)
        (d_ax + d_by + d(pred[y], pred[x]) - o_a - in_leg[x] - in_leg[y], (px >= p + 2) & (py >= px + 1)),
        # 2 A C' B D: x = C's last, y = C's first
        (d_ax + d_yb + d(pred[y], succ[x]) - o_a - in_leg[y] - out_leg[x], (py >= p + 2) & (px >= py)),
        # 3 A B' C' D: x = B's last, y = C's last
        (d_ax + d_by + d(succ[x], succ[y]) - o_a - out_leg[x] - out_leg[y], (px >= p + 2) & (py >= px + 1)),
    ]
    r0 = jnp.maximum(ra, 0)

    def gain_of(delta, ok):
        return jnp.where(base & ok, new_score(r0, delta, r0, 0.0 * delta), jnp.inf)

    G = jnp.stack([gain_of(dl, ok) for dl, ok in variants])  # (4, N, K, K)
    t = reduce.argmin(G.min(axis=(1, 2, 3)), axis=0)
    ia, k1, k2 = jnp.unravel_index(reduce.argmin_flat(G[t]), G.shape[1:])
    q, r_end = _or3_cuts(t, pos[arrays.cand[ia, k1]], pos[arrays.cand[b[ia], k2]])
    r = rid[ia]
    i32 = lambda z: jnp.asarray(z, jnp.int32)  # noqa: E731
    mv = (i32(6), r, r, pos[ia], i32(q), i32(r_end), i32(t), i32(1), i32(0))
    return G[t, ia, k1, k2], mv, take_bar(cur, r, r, top_i, lam)


def _or3_cuts(variant, px, py):
    """The cuts ``(q, r)`` of :func:`or3_move`'s ``variant`` whose candidates ``x`` and ``y``
    sit at positions ``px`` and ``py`` (``B = p+1..q``, ``C = q+1..r``; the roles of x and y
    as in the variants' comments there)."""
    q = jnp.stack([px - 1, px - 1, py - 1, px])[variant]
    r = jnp.stack([py, py - 1, px, py])[variant]
    return q, r


def local_search(
    routes,
    cnt,
    arrays: LSArrays,
    lam,
    has_depot: bool,
    inter: bool = True,
    max_moves: int = 1000,
    active: int = 0,
    dirty=None,
    sweep: bool = True,
    or3: bool = False,
):
    """Best-improvement local search to a local optimum (or ``max_moves``).

    Args:
      routes, cnt: LS form (see module doc).
      arrays: :class:`LSArrays`.
      lam: λ of the objective.
      has_depot: slot 0 of every route is a fixed depot copy.
      inter: allow moves between robots (relocate across, swap); else intra-route only.
      max_moves: cap on applied moves (static).
      active: 0 (default): every trip scans every node's moves. ``A > 0``: don't-look bits — a
        trip scans the moves of ``A`` nodes marked dirty (those whose route neighbours changed
        since they were last found without an improving move; ``dirty``: ``(N,)`` bool, the
        initial marks, default all; none: nothing changed, the routes are returned as they
        are; full scans ignore it) and makes the best one; once no node is dirty, every node is
        marked once more, and only a sweep through all of them that finds nothing ends the
        search. The result is a local optimum of the same neighbourhood, at a fraction of the
        cost per move when ``A ≪ N`` (and one scan program, so one compilation).
      or3: at each local optimum of these moves, also look for the best or-3opt move
        (:func:`or3_move`, ``O(N·K²)``, so scanned only there) and, if one improves, make it and
        search on (a variable-neighbourhood descent: the result is a local optimum of both).
    Returns:
      :class:`LSState` with the improved routes.
    """
    N = arrays.cand.shape[0]

    def basic(routes, cnt, moves0, dirty):
        if active <= 0 or active >= N:
            return _full_search(routes, cnt, arrays, lam, has_depot, inter, max_moves, moves0)
        return _active_search(
            routes, cnt, arrays, lam, has_depot, inter, max_moves, active, dirty, sweep, moves0
        )

    if not or3:
        return basic(routes, cnt, 0, dirty)
    dirty = jnp.ones(N, bool) if dirty is None else dirty

    def cond(c):
        return c[2] & (c[0].moves < max_moves)

    def body(c):
        s, dirty, _ = c
        s = basic(s.routes, s.cnt, s.moves, dirty)
        topo = topology(s.routes, s.cnt, N)
        gain, mv, bar = or3_move(arrays, lam, topo, route_lengths(arrays.D, s.routes, s.cnt))
        take = (gain < bar) & (s.moves < max_moves)
        routes, cnt, _, new_topo = _take_move(s.routes, s.cnt, mv, take, topo, N)
        s = LSState(routes, cnt, s.moves + take.astype(jnp.int32), jnp.where(take, gain, s.last_gain))
        return s, changed_nodes(topo, new_topo), take

    s0 = LSState(routes, cnt, jnp.int32(0), jnp.float32(-1.0))
    return jax.lax.while_loop(cond, body, (s0, dirty, jnp.bool_(True)))[0]


def _take_move(routes, cnt, mv, take, topo, N: int):
    """Apply move ``mv`` where ``take``: only its two routes change, so only they are written
    back and their topology recomputed. Returns ``(routes, cnt, two, topo)``, ``two`` the
    ``(2,)`` routes it changed."""
    nr, nc = apply_move(routes, cnt, *mv)
    two = jnp.stack([mv[1], mv[2]]).astype(jnp.int32)
    routes = routes.at[two].set(jnp.where(take, nr[two], routes[two]))
    cnt = jnp.where(take, nc, cnt)
    return routes, cnt, two, topology_rows(topo, routes, cnt, two, N)


def _full_search(routes, cnt, arrays, lam, has_depot, inter, max_moves, moves0=0):
    N = arrays.cand.shape[0]

    def cond(c):
        s = c[0]
        return (s.moves < max_moves) & (s.last_gain < 0)

    def body(c):
        s, topo = c
        gain, _, mv, _, bar = best_move(s.routes, s.cnt, arrays, lam, has_depot, inter, topo=topo)
        take = gain < bar
        routes, cnt, _, topo = _take_move(s.routes, s.cnt, mv, take, topo, N)
        return LSState(routes, cnt, s.moves + take.astype(jnp.int32), jnp.where(take, gain, 0.0)), topo

    s0 = LSState(routes, cnt, jnp.asarray(moves0, jnp.int32), jnp.float32(-1.0))
    return jax.lax.while_loop(cond, body, (s0, topology(routes, cnt, N)))[0]


def changed_nodes(before, after) -> jax.Array:
    """``(N,)`` bool: nodes whose successor, predecessor or robot differ between two
    :func:`topology` results (the ends of every edge a move or kick changed)."""
    return (before[0] != after[0]) | (before[1] != after[1]) | (before[3] != after[3])


def _active_search(
    routes, cnt, arrays, lam, has_depot, inter, max_moves, A, dirty, final_sweep=True, moves0=0
):
    N = arrays.cand.shape[0]
    dirty = jnp.ones(N, bool) if dirty is None else dirty

    def cond(c):
        return (c[0].moves < max_moves) & c[-1]

    def body(c):
        s, dirty, topo, lengths, sweep, _ = c
        # No dirty node left: sweep every node once more (A at a time); a sweep that finds
        # nothing proves a local optimum and ends the search.
        done = ~dirty.any() & (sweep | (not final_sweep))
        fresh = ~dirty.any() & ~sweep & final_sweep
        dirty = dirty | fresh
        sweep = sweep | fresh
        rows = jnp.nonzero(dirty, size=A, fill_value=-1)[0].astype(jnp.int32)
        gain, _, mv, row_gain, bar = best_move(
            s.routes, s.cnt, arrays, lam, has_depot, inter, rows=rows, topo=topo, lengths=lengths
        )
        take = (gain < bar) & ~done
        # only the move's two routes change: their topology and lengths are recomputed
        routes, cnt, two, new_topo = _take_move(s.routes, s.cnt, mv, take, topo, N)
        # Scanned nodes without an improving move are clean (until a route neighbour changes).
        clean = jnp.zeros(N + 1, bool).at[jnp.where(rows >= 0, rows, N)].set(row_gain >= bar)[:N]
        lengths = lengths.at[two].set(route_lengths(arrays.D, routes[two], cnt[two]))
        dirty = (dirty & ~clean) | changed_nodes(topo, new_topo)
        st = LSState(routes, cnt, s.moves + take.astype(jnp.int32), jnp.where(take, gain, 0.0))
        return st, dirty, new_topo, lengths, sweep & ~take, ~done

    s0 = LSState(routes, cnt, jnp.asarray(moves0, jnp.int32), jnp.float32(-1.0))
    lengths0 = route_lengths(arrays.D, routes, cnt)
    init = (s0, dirty, topology(routes, cnt, N), lengths0, jnp.bool_(False), dirty.any())
    return jax.lax.while_loop(cond, body, init)[0]
