"""Iterated local search over the whole team (sine+'s second phase), on device.

Each round kicks the current solution (double bridge on one route, random relocations / swaps,
optionally a cross-exchange between robots: :mod:`.perturb`), runs the full local search with
moves between robots under ``J(λ)`` and the size bounds, and keeps the result as the best if it
is better (less range excess, then a lower score). The current solution is the best, or with
``ILSOptions.accept`` (record-to-record travel) the latest result at most that share above the
best. With soft bounds (``ILSOptions.soft``) the LS may overfill routes at an adaptive price
and an overfull result is repaired at ten times that price; only results within the bounds
are kept. Each round's LS starts from the nodes the kick changed (don't-look bits,
``ILSOptions.active``). The state lives in the "flat slot" LS form (node id ``k·W + s`` = slot
``s`` of colony block ``k``), so a colony's tours enter it without copies.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from .base import keep_better, on_routes, route_loads
from .core import (
    EXCESS_SCALE,
    LSArrays,
    best_objective,
    changed_nodes,
    lex_less,
    local_search,
    rank_routes,
    route_lengths,
    size_excess,
    topology,
)
from .moves import drop_position
from .perturb import cross_kick, double_bridge, kick, prize_kick


class ILSOptions(NamedTuple):
    """Static options of one ILS round (hashable)."""

    moves: int = 400  # move cap of each full LS
    kick: int = 4  # random relocations per perturbation
    kick_cross: int = 8  # longest segment of the cross-exchange kick (0 = off)
    soft: bool = False  # soft upper size bounds in the LS, then a repair (HGS's penalised capacity)
    active: int = 0  # nodes scanned per LS trip (don't-look bits; 0: every node every trip)
    sweep: bool = True  # with ``active``: end each LS with a sweep through every node
    accept: float = 0.0  # record-to-record travel: rounds kick results up to this share above the best
    or3: bool = False  # the LS also makes 3-opt moves inside a route at its local optima (core.or3_move)
    soft_range: bool = False  # soft range limits in the LS (penalised time over them), then a repair


#: Soft bounds: the share of rounds whose LS should end within the bounds (the penalty weight
#: adapts towards it, as HGS's does towards its target of feasible individuals), the step of that
#: adaptation (in log weight per round) and the repair's weight (times the current one).
FEASIBLE_SHARE = 0.45
WEIGHT_STEP = 0.1
REPAIR_FACTOR = 10.0
#: Soft range limits: the first weight per unit of time over a limit (in score units: at λ = 1
#: one unit over costs as much as one unit more in total, PyVRP's starting duration penalty);
#: it adapts as the size weight does, and the repair pass is lexicographic (weight
#: :data:`~.core.EXCESS_SCALE`).
RANGE_WEIGHT = 1.0


def to_flat(tours: jax.Array, W: int):
    """Local tours ``(m, W)`` → LS form ``(routes (m, W), cnt (m,))`` over flat slot ids."""
    m = tours.shape[0]
    ids = jnp.where(tours >= 0, tours + (jnp.arange(m) * W)[:, None], -1)
    return ids.astype(jnp.int32), (tours >= 0).sum(-1).astype(jnp.int32)


def to_local(routes: jax.Array, W: int):
    """LS routes over flat slot ids (each robot inside its own block) → local tours."""
    m = routes.shape[0]
    return jnp.where(routes >= 0, routes - (jnp.arange(m) * W)[:, None], -1).astype(jnp.int32)


def flat_start(tours: jax.Array, width: int, route_width: int | None = None):
    """Local tours ``(m, W)`` → LS form with ``route_width`` ``L ≥ W`` entries per route (so
    routes can grow past the colony's block width up to the problem's bounds)."""
    r, c = to_flat(tours, width)
    if route_width is not None and route_width > r.shape[1]:
        r = jnp.pad(r, ((0, 0), (0, route_width - r.shape[1])), constant_values=-1)
    return r, c


class ILSState(NamedTuple):
    routes: jax.Array  # (m, L) int32 current solution (the one each round kicks), LS form over flat slots
    cnt: jax.Array  # (m,)
    best_routes: jax.Array  # (m, L)
    best_cnt: jax.Array  # (m,)
    best_score: jax.Array  # () LS score (core.score) of the best
    best_excess: jax.Array  # () its range excess (core.excess; 0 within the limits)
    step: jax.Array  # () int32
    key: jax.Array
    weight: jax.Array  # () float32 penalty per target over a bound (soft bounds; else unused)
    range_w: jax.Array  # () float32 penalty per unit of time over a limit (soft range; else unused)


def ils_init(key, tours, ls: LSArrays, lam, width: int, route_width: int | None = None) -> ILSState:
    """ILS state at a colony solution ``(m, W)`` of local tours (its first round kicks and
    improves it). ``route_width`` ``L ≥ W``: entries per route in the LS form, so routes can
    grow past the colony's block width up to the problem's bounds (``ls.hi``)."""
    r, c = flat_start(tours, width, route_width)
    return ils_start(key, r, c, ls, lam)


def shed(routes, cnt, ls: LSArrays):
    """Routes past a capacity (a colony's, whose partition could not fit the optional targets
    too) within it: while one is, drop from it the optional target of least reward per unit of
    demand (its robot above its least size). As is without payloads or optional targets."""
    if ls.load is None or ls.optional is None:
        return routes, cnt
    N = ls.cand.shape[0]
    assert ls.capacity is not None and ls.prize is not None

    def pick(r, c):
        _s, _p, pos, rid = topology(r, c, N)
        loads = route_loads(ls, r, c)
        n_t = on_routes(ls.is_target, r, c).sum(-1)
        k = jnp.maximum(rid, 0)
        may = ls.optional & (rid >= 0) & (loads[k] > ls.capacity[k]) & (n_t[k] - 1 >= ls.lo[k])
        worth = jnp.where(may, ls.prize / jnp.maximum(ls.load, 1e-12), jnp.inf)
        v = jnp.argmin(worth)
        return may.any(), rid[v], pos[v]

    def cond(carry):
        return pick(*carry)[0]

    def body(carry):
        r, c = carry
        _, k, i = pick(r, c)
        return drop_position(r, c, k, i)

    return jax.lax.while_loop(cond, body, (routes, cnt))


def ils_start(key, routes, cnt, ls: LSArrays, lam) -> ILSState:
    """ILS state at a solution already in LS form (``routes (m, L)``, ``cnt (m,)``): a colony's
    (:func:`ils_init`) or any earlier solution (a warm start); routes past a capacity first
    shed optional targets (:func:`shed`)."""
    r, c = shed(routes, cnt, ls)
    ex, sc = rank_routes(r, c, ls, lam)
    # first soft-bound weight: the mean distance from a target to its nearest candidate (a
    # typical insertion detour), in time where robots have speeds
    near = jnp.where(ls.is_target, ls.D[jnp.arange(ls.D.shape[0]), ls.cand[:, 0]], 0.0)
    w = near.sum() / jnp.maximum(ls.is_target.sum(), 1)
    if ls.inv_speed is not None:
        w = w * ls.inv_speed.mean()
    w = jnp.maximum(w, 1e-6).astype(jnp.float32)
    return ILSState(r, c, r, c, sc, ex, jnp.int32(0), key, w, jnp.float32(RANGE_WEIGHT))


def ils_chunk(st: ILSState, ls: LSArrays, lam, n_steps, has_depot: bool, opt: ILSOptions, length: int):
    """``length`` ILS rounds (kick → full LS → keep if better); rounds ≥ ``n_steps`` are no-ops.

    Returns ``(state, (length,) J(λ) of the best solution after each round)``."""

    def body(st: ILSState, _):
        def do(st):
            k = jax.random.fold_in(st.key, st.step)
            r = double_bridge(jax.random.fold_in(k, 1), st.routes, st.cnt, has_depot)
            r, c = kick(k, r, st.cnt, ls, has_depot, opt.kick)
            if opt.kick_cross > 0:
                r = cross_kick(jax.random.fold_in(k, 2), r, c, ls, opt.kick_cross)
            if ls.optional is not None:  # optional targets: toggle a few in or out
                r, c = prize_kick(jax.random.fold_in(k, 3), r, c, ls, has_depot, opt.kick)
            N = ls.cand.shape[0]
            # the kick's changes: the first LS trips scan only their ends (full scans need none)
            dirty = None
            if opt.active > 0:
                dirty = changed_nodes(topology(st.routes, st.cnt, N), topology(r, c, N))

            def search(r, c, arrays, dirty=None):
                return local_search(
                    r, c, arrays, lam, has_depot, True, opt.moves, opt.active, dirty, opt.sweep, opt.or3
                )

            # (without range limits, soft_range has nothing to price: no second pass)
            if opt.soft or (opt.soft_range and ls.limit is not None):
                r, c, weight, range_w, feasible = _soft_search(st, r, c, ls, has_depot, opt, dirty, search)
            else:
                s = search(r, c, ls, dirty)
                r, c = s.routes, s.cnt
                weight, range_w, feasible = st.weight, st.range_w, True
            ex, sc = rank_routes(r, c, ls, lam)
            take = feasible & lex_less((ex, sc), (st.best_excess, st.best_score))
            move = take  # accept = 0: only a new best moves on, so the current solution is the best
            if opt.accept > 0:
                # record-to-record travel (Dueck, 1993): the next round kicks this result if
                # it is at most ``accept`` above the best
                record = (st.best_excess, st.best_score * (1.0 + opt.accept))
                move = take | (feasible & lex_less((ex, sc), record))
            return ILSState(
                jnp.where(move, r, st.routes),
                jnp.where(move, c, st.cnt),
                *keep_better(take, st, r, c, sc, ex),
                st.step + 1,
                st.key,
                weight,
                range_w,
            )

        def skip(st):
            return st

        out = jax.lax.cond(st.step < n_steps, do, skip, st)
        return out, best_objective(out.best_routes, out.best_cnt, ls, lam)

    return jax.lax.scan(body, st, None, length=length)


def _over(r, c, ls: LSArrays, has_depot: bool, opt: ILSOptions):
    """``(m,)`` the routes over their soft size bounds and ``(m,)`` those over their soft range."""
    over_size = (c - int(has_depot) > ls.hi) if opt.soft else jnp.zeros(c.shape, bool)
    over_range = jnp.zeros(c.shape, bool)
    if opt.soft_range and ls.limit is not None:
        t = route_lengths(ls.D, r, c)
        t = t if ls.inv_speed is None else t * ls.inv_speed
        over_range = t > ls.limit * (1.0 + 1e-6)
    return over_size, over_range


def _violating(r, c, ls: LSArrays, has_depot: bool, opt: ILSOptions):
    """``(N,)`` the nodes of the routes over a soft bound (sizes or range)."""
    rid = topology(r, c, ls.cand.shape[0])[3]
    over_size, over_range = _over(r, c, ls, has_depot, opt)
    return (over_size | over_range)[jnp.maximum(rid, 0)] & (rid >= 0)


def _soft_search(st: ILSState, r, c, ls: LSArrays, has_depot: bool, opt: ILSOptions, dirty, search):
    """The round's LS with soft bounds (sizes, range or both): HGS's penalised constraints —
    the LS may overfill routes or run past their limits at a price; an infeasible result is
    repaired by a second pass at a higher price (sizes: :data:`REPAIR_FACTOR` times; range:
    lexicographic), the same program in a loop of two; each price adapts so that about
    :data:`FEASIBLE_SHARE` of the rounds end feasible by themselves.

    Returns ``(routes, cnt, size weight, range weight, feasible sizes)``."""

    def soft_pass(i, carry):
        r, c, over_s, over_r = carry
        arrays = ls
        if opt.soft:
            arrays = arrays._replace(size_weight=st.weight * jnp.where(i == 0, 1.0, REPAIR_FACTOR))
        if opt.soft_range and ls.limit is not None:
            arrays = arrays._replace(range_weight=jnp.where(i == 0, st.range_w, EXCESS_SCALE))
        marks = None
        if dirty is not None:
            go = (i == 0) | over_s | over_r
            marks = jnp.where(i == 0, dirty, _violating(r, c, ls, has_depot, opt)) & go
        s = search(r, c, arrays, marks)
        now_s, now_r = (x.any() for x in _over(s.routes, s.cnt, ls, has_depot, opt))
        return s.routes, s.cnt, jnp.where(i == 0, now_s, over_s), jnp.where(i == 0, now_r, over_r)

    no = jnp.bool_(False)
    r, c, over_s, over_r = jax.lax.fori_loop(0, 2, soft_pass, (r, c, no, no))

    def adapt(w, over):
        return w * jnp.exp(WEIGHT_STEP * (over.astype(jnp.float32) - (1.0 - FEASIBLE_SHARE)))

    weight = adapt(st.weight, over_s) if opt.soft else st.weight
    range_w = adapt(st.range_w, over_r) if opt.soft_range else st.range_w
    feasible = size_excess(c, ls, has_depot) == 0 if opt.soft else jnp.bool_(True)
    return r, c, weight, range_w, feasible
