"""Iterated local search over the whole team (sine+'s second phase), on device.

Each round kicks the best solution (double bridge on one route, random relocations / swaps,
optionally a cross-exchange between robots: :mod:`.perturb`), runs the full local search with
moves between robots under ``J(λ)`` and the size bounds, and keeps the result if it is better
(acceptance = improvement: less range excess, then a lower score). The state lives in the
"flat slot" LS form (node id ``k·W + s`` = slot ``s`` of colony block ``k``), so a colony's
tours enter it without copies.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from .core import LSArrays, lex_less, local_search, rank, route_lengths
from .perturb import cross_kick, double_bridge, kick


class ILSOptions(NamedTuple):
    """Static options of one ILS round (hashable)."""

    moves: int = 400  # move cap of each full LS
    kick: int = 4  # random relocations per perturbation
    kick_cross: int = 8  # longest segment of the cross-exchange kick (0 = off)


def to_flat(tours: jax.Array, W: int):
    """Local tours ``(m, W)`` → LS form ``(routes (m, W), cnt (m,))`` over flat slot ids."""
    m = tours.shape[0]
    ids = jnp.where(tours >= 0, tours + (jnp.arange(m) * W)[:, None], -1)
    return ids.astype(jnp.int32), (tours >= 0).sum(-1).astype(jnp.int32)


def to_local(routes: jax.Array, W: int):
    """LS routes over flat slot ids (each robot inside its own block) → local tours."""
    m = routes.shape[0]
    return jnp.where(routes >= 0, routes - (jnp.arange(m) * W)[:, None], -1).astype(jnp.int32)


class ILSState(NamedTuple):
    routes: jax.Array  # (m, L) int32 current solution, LS form over flat slots
    cnt: jax.Array  # (m,)
    best_routes: jax.Array  # (m, L)
    best_cnt: jax.Array  # (m,)
    best_score: jax.Array  # () LS score (core.score) of the best
    best_excess: jax.Array  # () its range excess (core.excess; 0 within the limits)
    step: jax.Array  # () int32
    key: jax.Array


def ils_init(key, tours, ls: LSArrays, lam, width: int, route_width: int | None = None) -> ILSState:
    """ILS state at a colony solution ``(m, W)`` of local tours (its first round kicks and
    improves it). ``route_width`` ``L ≥ W``: entries per route in the LS form, so routes can
    grow past the colony's block width up to the problem's bounds (``ls.hi``)."""
    r, c = to_flat(tours, width)
    if route_width is not None and route_width > r.shape[1]:
        r = jnp.pad(r, ((0, 0), (0, route_width - r.shape[1])), constant_values=-1)
    ex, sc = rank(route_lengths(ls.D, r, c), ls, lam)
    return ILSState(r, c, r, c, sc, ex, jnp.int32(0), key)


def ils_chunk(st: ILSState, ls: LSArrays, lam, n_steps, has_depot: bool, opt: ILSOptions, length: int):
    """``length`` ILS rounds (kick → full LS → keep if better); rounds ≥ ``n_steps`` are no-ops.

    Returns ``(state, (length,) best score before each round)``."""

    def body(st: ILSState, _):
        def do(st):
            k = jax.random.fold_in(st.key, st.step)
            r = double_bridge(jax.random.fold_in(k, 1), st.best_routes, st.best_cnt, has_depot)
            r, c = kick(k, r, st.best_cnt, ls, has_depot, opt.kick)
            if opt.kick_cross > 0:
                r = cross_kick(jax.random.fold_in(k, 2), r, c, ls, opt.kick_cross)
            s = local_search(r, c, ls, lam, has_depot, inter=True, max_moves=opt.moves)
            ex, sc = rank(route_lengths(ls.D, s.routes, s.cnt), ls, lam)
            take = lex_less((ex, sc), (st.best_excess, st.best_score))
            return ILSState(
                s.routes,
                s.cnt,
                jnp.where(take, s.routes, st.best_routes),
                jnp.where(take, s.cnt, st.best_cnt),
                jnp.where(take, sc, st.best_score),
                jnp.where(take, ex, st.best_excess),
                st.step + 1,
                st.key,
            ), st.best_score

        def skip(st):
            return st, st.best_score

        return jax.lax.cond(st.step < n_steps, do, skip, st)

    return jax.lax.scan(body, st, None, length=length)
