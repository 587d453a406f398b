"""Local search on device: 2-opt, relocate and Or-opt (segments of 2–3, either orientation)
inside a route; relocate, swap, Or-opt and (with depots) 2-opt* between robots.

All moves are scored by the change of ``J = λ·Σ T_k + (1−λ)·max T_k`` over the robots' times
``T_k = L_k / v_k`` (plus a tiny tie-break on the total, so that at λ = 0 shortening a robot
that is not the longest still counts), are driven by candidate lists, respect per-robot size
bounds, and run in a fixed-shape ``lax.while_loop`` (best improvement, one move per trip,
capped). Range limits are lexicographic: a move that takes the routes further past their
limits is never made, one that brings them closer always beats one that does not, and among
the rest ``J`` decides (so a search that starts within the limits stays there). Skills are hard:
with ``LSArrays.allowed`` no move puts a node on a robot not allowed to hold it (a relocate or
Or-opt into its route, a swap, a 2-opt* handing it a tail: :func:`~.base.suffix_barred`).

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
reverse only segments of targets, so each delta reads every changed leg in its direction of
travel.

Modules: the move table (:mod:`.moves`: each move's gain and apply, shared with simulated
annealing and DL-ACO), the LS form's arrays, topology and score (:mod:`.base`), the move
scans (:mod:`.scan`: :func:`best_move`, :func:`or3_move`) and, here, the search; the names of
the first three are importable from here too.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from .base import (
    EPS,
    EXCESS_SCALE,
    TIE,
    LSArrays,
    LSState,
    best_objective,
    changed_nodes,
    excess,
    lex_less,
    rank,
    rank_routes,
    route_legs,
    route_lengths,
    score,
    score_changes,
    size_excess,
    take_bar,
    topology,
    topology_rows,
)
from .moves import KIND, apply_move
from .scan import best_move, or3_move

__all__ = [
    "EPS",
    "EXCESS_SCALE",
    "TIE",
    "LSArrays",
    "LSState",
    "best_move",
    "best_objective",
    "changed_nodes",
    "excess",
    "lex_less",
    "local_search",
    "or3_move",
    "rank",
    "rank_routes",
    "route_legs",
    "route_lengths",
    "score",
    "score_changes",
    "size_excess",
    "take_bar",
    "topology",
    "topology_rows",
]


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
    succ, pred, pos, rid = topology_rows(topo, routes, cnt, two, N)
    # a dropped target is on no route now: its entries as topology() has such nodes
    gone, v = take & (mv[0] == KIND["drop"]), mv[5]
    succ, pred = succ.at[v].set(jnp.where(gone, v, succ[v])), pred.at[v].set(jnp.where(gone, v, pred[v]))
    pos, rid = pos.at[v].set(jnp.where(gone, -1, pos[v])), rid.at[v].set(jnp.where(gone, -1, rid[v]))
    return routes, cnt, two, (succ, pred, pos, rid)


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
