"""A genetic search over whole-team solutions in the HGS style, on device: a population is a batch.

After Vidal's hybrid genetic search (HGS; Vidal 2022, "Hybrid genetic search for the CVRP:
open-source implementation and SWAP* neighborhood"; PyVRP is its maintained form), in the
LS form of :mod:`.core` and under ``J(λ)`` (the max term included), the size bounds, free
cycles, one shared depot or per-robot depots. One generation makes ``children`` offspring at
once (``vmap``):

1. **parents**: two binary tournaments on the *biased fitness* (below);
2. **order crossover** (OX, Davis 1985) of the parents' giant tours (their routes
   concatenated in robot order, depots left out): a random segment of the first parent stays
   in place, the other positions take the second parent's targets in its order;
3. **Split** (Prins 2004; Vidal's form): the child's giant tour cut into exactly ``m`` routes
   of sizes within the bounds by dynamic programming — a ``lax.scan`` over the robots of a
   ``(T + 1) × band`` table (end position × route size). ``J(λ)`` does not decompose, so
   Split solves the two extremes exactly and keeps the cut with the better ``J``: the least
   total, and the least total among the cuts of least max (a bottleneck pass finds that max,
   a second pass minimises the total under it);
4. **education**: the local search of :mod:`.core` (every move family, moves between robots
   included), starting from the targets whose neighbours differ from the first parent's when
   it uses don't-look bits;
5. **survivor selection**: the ``size + children`` individuals lose ``children`` members, one
   at a time: a clone (broken-pairs distance 0 to another member) while there is one, else
   the one of worst biased fitness. Biased fitness = ``rank(cost) + (1 − elite / n) ·
   rank(diversity)``, diversity = the mean broken-pairs distance to the ``close`` nearest
   members (the share of a solution's edges the other lacks, depots counted as one node).

The first population is the start solution (the colony's best) improved, and copies of it
kicked by one to three ILS perturbations (:mod:`.perturb`) and improved. Everything is a
fixed-shape array program, so a population runs ``vmap`` -ed over seeds × λ like the ILS.
What HGS has and this does not: penalised capacity during education (children here keep the
hard bounds: Split never leaves them), SWAP* and restarts.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from ..metric import pairs
from .base import (
    LSArrays,
    best_objective,
    changed_nodes,
    keep_better,
    lex_less,
    rank,
    route_lengths,
    topology,
)
from .core import local_search
from .perturb import cross_kick, double_bridge, kick


class PopOptions(NamedTuple):
    """Static options of the population search (hashable)."""

    size: int = 12  # members kept after each generation (HGS's μ)
    children: int = 4  # offspring per generation, made at once (HGS's λ, in batches)
    moves: int = 400  # move cap of each child's local search
    active: int = 0  # don't-look bits in education (0: full scans; as ILSOptions.active)
    sweep: bool = True  # with ``active``: end each education with a sweep through every node
    close: int = 3  # neighbours whose mean distance is a member's diversity
    elite: int = 4  # HGS's n_elite: members whose place the diversity term barely moves
    kick: int = 4  # random relocations of each perturbation of the first population
    kick_cross: int = 8  # longest segment of its cross-exchange kick (0 = off)


class PopState(NamedTuple):
    routes: jax.Array  # (P, m, L) int32 the members, LS form
    cnt: jax.Array  # (P, m)
    score: jax.Array  # (P,) LS score (core.score)
    excess: jax.Array  # (P,) range excess (core.excess)
    best_routes: jax.Array  # (m, L)
    best_cnt: jax.Array  # (m,)
    best_score: jax.Array  # ()
    best_excess: jax.Array  # ()
    step: jax.Array  # () int32 generations made
    key: jax.Array


# --- giant tours, crossover, Split -------------------------------------------------------


def giant_tour(routes: jax.Array, is_target: jax.Array, n_targets: int) -> jax.Array:
    """``(T,)`` the targets of ``routes`` (LS form) in robot order, then route order."""
    flat = routes.reshape(-1)
    ok = (flat >= 0) & is_target[jnp.maximum(flat, 0)]
    return flat[jnp.nonzero(ok, size=n_targets, fill_value=0)[0]]


def order_crossover(key, ga: jax.Array, gb: jax.Array, n_nodes: int) -> jax.Array:
    """OX: positions ``a..b-1`` of ``ga`` stay; from ``b`` on (wrapping) the other positions take
    ``gb``'s targets in ``gb``'s order read from ``b`` (wrapping), skipping those kept."""
    u = jax.random.randint(key, (2,), 0, ga.shape[0])
    return ox_at(ga, gb, u.min(), u.max() + 1, n_nodes)


def ox_at(ga: jax.Array, gb: jax.Array, a, b, n_nodes: int) -> jax.Array:
    """:func:`order_crossover` with the kept segment ``a..b-1`` given (``0 ≤ a < b ≤ T``)."""
    T = ga.shape[0]
    p = jnp.arange(T)
    seg = (p >= a) & (p < b)
    kept = jnp.zeros(n_nodes, bool).at[ga].set(seg)
    gbr = gb[(p + b) % T]
    fill = ~kept[gbr]
    dest = (b + jnp.cumsum(fill) - 1) % T
    child = jnp.where(seg, ga, -1)
    return child.at[jnp.where(fill, dest, T)].set(gbr, mode="drop")


def split_costs(g, D, heads, inv_speed, has_depot: bool, band: int):
    """``(m, T + 1, band)`` time of robot ``k``'s route over ``g[j − s .. j − 1]`` at
    ``[k, j, s − 1]`` (size ``s``), ``inf`` where ``j − s < 0``."""
    T = g.shape[0]
    legs = pairs(D, g[:-1], g[1:])
    P = jnp.concatenate([jnp.zeros(1, legs.dtype), jnp.cumsum(legs)])  # (T,) path length to g[t]
    J = jnp.arange(T + 1)[:, None]
    S = jnp.arange(1, band + 1)[None, :]
    valid = J - S >= 0
    i, last = jnp.clip(J - S, 0, T - 1), jnp.clip(J - 1, 0, T - 1)
    path = P[last] - P[i]
    if has_depot:
        out = pairs(D, heads[:, None], g[None, :])  # (m, T) depot → target
        back = pairs(D, g[None, :], heads[:, None])  # (m, T) target → depot (its end)
        cost = out[:, i] + path[None] + back[:, last]
    else:
        cost = jnp.broadcast_to(path + pairs(D, g[last], g[i]), (heads.shape[0], *path.shape))
    if inv_speed is not None:
        cost = cost * inv_speed[:, None, None]
    return jnp.where(valid[None], cost, jnp.inf)


def _split_dp(cost, lo, hi, cap, bottleneck: bool):
    """One pass of the Split DP over the robots: ``(value at T, (m, T + 1) best size)``.
    ``bottleneck``: the value is the least max of the routes' times, else their least total
    with every route at most ``cap``."""
    _m, T1, band = cost.shape
    S = jnp.arange(1, band + 1)[None, :]
    J = jnp.arange(T1)[:, None]
    i = jnp.clip(J - S, 0, T1 - 1)
    inf = jnp.float32(jnp.inf)

    def robot(dp, x):
        c, lo_k, hi_k = x
        ok = (lo_k <= S) & (hi_k >= S) & (c <= cap)
        v = jnp.maximum(dp[i], c) if bottleneck else dp[i] + c
        v = jnp.where(ok, v, inf)
        s = jnp.argmin(v, axis=1)
        return jnp.take_along_axis(v, s[:, None], 1)[:, 0], s + 1

    dp0 = jnp.full(T1, inf).at[0].set(0.0)
    dp, sizes = jax.lax.scan(robot, dp0, (cost, lo, hi))
    return dp[-1], sizes


def _cut(sizes, T: int):
    """``(m,)`` start and size of each robot's route from the DP's best sizes (backtracking)."""

    def back(j, s_k):
        s = s_k[j]
        return j - s, (j - s, s)

    _, (start, size) = jax.lax.scan(back, jnp.int32(T), sizes.astype(jnp.int32), reverse=True)
    return start, size


def split(g, ls: LSArrays, heads, lam, has_depot: bool, width: int):
    """The giant tour ``g`` cut into ``m`` routes (LS form ``(m, width)``, ``cnt``) within
    ``ls.lo .. ls.hi`` targets each: of the cut of least total and the cut of least total
    among those of least max, the one with the better ``J(λ)`` (module doc)."""
    T = g.shape[0]
    hd = int(has_depot)
    band = min(T, width - hd)
    cost = split_costs(g, ls.D, heads, ls.inv_speed, has_depot, band)
    top, _ = _split_dp(cost, ls.lo, ls.hi, jnp.inf, True)
    cands = []
    for cap in (jnp.inf, top * (1 + 1e-6)):
        _, sizes = _split_dp(cost, ls.lo, ls.hi, cap, False)
        cands.append(_cut(sizes, T))
    p = jnp.arange(width)[None, :]

    def build(start, size):
        t = start[:, None] + p - hd
        inside = (p >= hd) & (p - hd < size[:, None])
        r = jnp.where(inside, g[jnp.clip(t, 0, T - 1)], -1)
        if has_depot:
            r = r.at[:, 0].set(heads)
        return r.astype(jnp.int32), (size + hd).astype(jnp.int32)

    (r1, c1), (r2, c2) = (build(*c) for c in cands)
    k1, k2 = rank(route_lengths(ls.D, r1, c1), ls, lam), rank(route_lengths(ls.D, r2, c2), ls, lam)
    second = lex_less(k2, k1)
    return jnp.where(second, r2, r1), jnp.where(second, c2, c1)


# --- diversity and survivors --------------------------------------------------------------


def edges(routes, cnt, is_target, N: int):
    """``(succ, pred)`` with every non-target (a depot copy) as one node ``-2``."""
    succ, pred, _, _ = topology(routes, cnt, N)
    canon = lambda x: jnp.where(is_target[x], x, -2)  # noqa: E731
    return canon(succ), canon(pred)


def broken_pairs(ea, eb, is_target) -> jax.Array:
    """Share of the targets whose edges in ``a`` (to its successor) are not edges of ``b``
    either way: HGS's broken-pairs distance (0: the same edges)."""
    diff = (ea[0] != eb[0]) & (ea[0] != eb[1]) & is_target
    return diff.sum() / jnp.maximum(is_target.sum(), 1)


def distances(Ea, is_target, Eb=None) -> jax.Array:
    """``(P, Q)`` broken-pairs distances from members with edges ``Ea`` (``(P, N)`` each) to
    those with edges ``Eb`` (default ``Ea``: ``(P, P)``)."""
    Eb = Ea if Eb is None else Eb
    one = lambda a: jax.vmap(lambda b: broken_pairs(a, b, is_target))(Eb)  # noqa: E731
    return jax.vmap(one)(Ea)


_all_edges = jax.vmap(edges, (0, 0, None, None))  # (P, m, L) routes → (P, N) succ, pred
_all_lengths = jax.vmap(route_lengths, (None, 0, 0))  # (P, m, L) routes → (P, m) lengths


def _ranks(x, alive):
    """Rank of each alive entry of ``x`` (0: the smallest), over the alive ones, in [0, 1]."""
    n = alive.sum()
    r = jnp.argsort(jnp.argsort(jnp.where(alive, x, jnp.inf)))
    return r / jnp.maximum(n - 1, 1)


def biased_fitness(dist, cost_rank, alive, close: int, elite: int):
    """``(P,)`` HGS's biased fitness of the alive members (lower is better; ``inf`` if dead)
    and whether each has a clone among them."""
    P = dist.shape[0]
    n = alive.sum()
    other = alive[None, :] & alive[:, None] & ~jnp.eye(P, dtype=bool)
    dd = jnp.where(other, dist, jnp.inf)
    near = -jax.lax.top_k(-dd, min(close, P - 1))[0]
    div = jnp.where(jnp.isfinite(near), near, 0.0).sum(-1) / jnp.maximum(jnp.isfinite(near).sum(-1), 1)
    bf = _ranks(cost_rank, alive) + (1.0 - elite / jnp.maximum(n, 1)) * _ranks(-div, alive)
    clone = (dd <= 0.0).any(-1)
    return jnp.where(alive, bf, jnp.inf), clone & alive


def survivors(dist, cost_rank, n_remove: int, close: int, elite: int):
    """``(P,)`` bool: who stays after removing ``n_remove`` members one at a time (a clone of
    worst cost while there is one, else the worst biased fitness)."""

    def drop(_, alive):
        bf, clone = biased_fitness(dist, cost_rank, alive, close, elite)
        worst_clone = jnp.argmax(jnp.where(clone, cost_rank, -1))
        worst = jnp.where(clone.any(), worst_clone, jnp.argmax(jnp.where(alive, bf, -jnp.inf)))
        return alive.at[worst].set(False)

    return jax.lax.fori_loop(0, n_remove, drop, jnp.ones(dist.shape[0], bool))


def _cost_rank(excess, score):
    """``(P,)`` position of each member in the order (excess, score)."""
    return jnp.argsort(jnp.lexsort((score, excess))).astype(jnp.float32)


# --- the search --------------------------------------------------------------------------


def _hard(ls: LSArrays) -> LSArrays:
    return ls._replace(size_weight=None)


def _educate(r, c, ls, lam, has_depot, opt: PopOptions, dirty=None):
    s = local_search(r, c, ls, lam, has_depot, True, opt.moves, opt.active, dirty, opt.sweep)
    return s.routes, s.cnt


def _best(routes, cnt, excess, score):
    b = jnp.lexsort((score, excess))[0]
    return routes[b], cnt[b], score[b], excess[b]


def pop_init(key, routes, cnt, ls: LSArrays, lam, has_depot: bool, opt: PopOptions) -> PopState:
    """The first population from one solution in LS form (module doc): the solution
    improved, and copies of that kicked by one to three perturbations and improved."""
    ls = _hard(ls)
    full = opt._replace(active=0)
    routes, cnt = _educate(routes, cnt, ls, lam, has_depot, full)

    def member(i):
        k = jax.random.fold_in(key, i)

        def perturb(j, rc):
            r, c = rc
            kj = jax.random.fold_in(k, j)
            r = double_bridge(jax.random.fold_in(kj, 1), r, c, has_depot)
            r, c = kick(kj, r, c, ls, has_depot, opt.kick)
            if opt.kick_cross > 0:
                r = cross_kick(jax.random.fold_in(kj, 2), r, c, ls, opt.kick_cross)
            return r, c

        r, c = jax.lax.fori_loop(0, 1 + i % 3, perturb, (routes, cnt))
        return _educate(r, c, ls, lam, has_depot, full)

    R, C = jax.vmap(member)(jnp.arange(1, opt.size))
    R, C = jnp.concatenate([routes[None], R]), jnp.concatenate([cnt[None], C])
    ex, sc = rank(_all_lengths(ls.D, R, C), ls, lam)
    br, bc, bs, be = _best(R, C, ex, sc)
    return PopState(R, C, sc, ex, br, bc, bs, be, jnp.int32(0), key)


def pop_chunk(
    st: PopState, ls: LSArrays, lam, n_steps, has_depot: bool, opt: PopOptions, n_targets: int, length: int
):
    """``length`` generations; those ≥ ``n_steps`` are no-ops. Returns ``(state, (length,)
    J(λ) of the best solution after each generation)``."""
    ls = _hard(ls)
    N = ls.cand.shape[0]
    P, _m, L = st.routes.shape

    def generation(st: PopState):
        k = jax.random.fold_in(st.key, st.step)
        E = _all_edges(st.routes, st.cnt, ls.is_target, N)
        dist = distances(E, ls.is_target)
        bf, _ = biased_fitness(dist, _cost_rank(st.excess, st.score), jnp.ones(P, bool), opt.close, opt.elite)

        def tournament(kt):
            two = jax.random.randint(kt, (2,), 0, P)
            return jnp.where(bf[two[0]] <= bf[two[1]], two[0], two[1])

        def child(kc):
            k1, k2, k3 = jax.random.split(kc, 3)
            a, b = tournament(k1), tournament(k2)
            ga = giant_tour(st.routes[a], ls.is_target, n_targets)
            gb = giant_tour(st.routes[b], ls.is_target, n_targets)
            g = order_crossover(k3, ga, gb, N)
            r, c = split(g, ls, st.routes[a, :, 0], lam, has_depot, L)
            dirty = None
            if opt.active > 0:
                dirty = changed_nodes(topology(st.routes[a], st.cnt[a], N), topology(r, c, N))
            return _educate(r, c, ls, lam, has_depot, opt, dirty)

        cr, cc = jax.vmap(child)(jax.random.split(k, opt.children))
        cex, csc = rank(_all_lengths(ls.D, cr, cc), ls, lam)
        R = jnp.concatenate([st.routes, cr])
        C = jnp.concatenate([st.cnt, cc])
        ex = jnp.concatenate([st.excess, cex])
        sc = jnp.concatenate([st.score, csc])
        # the pool's distances: the members' block is ``dist``; only the children's are new
        Ec = _all_edges(cr, cc, ls.is_target, N)
        pool = jnp.block(
            [
                [dist, distances(E, ls.is_target, Ec)],
                [distances(Ec, ls.is_target, E), distances(Ec, ls.is_target)],
            ]
        )
        alive = survivors(pool, _cost_rank(ex, sc), opt.children, opt.close, opt.elite)
        keep = jnp.nonzero(alive, size=P, fill_value=0)[0]
        br, bc, bs, be = _best(cr, cc, cex, csc)
        take = lex_less((be, bs), (st.best_excess, st.best_score))
        return PopState(
            R[keep], C[keep], sc[keep], ex[keep], *keep_better(take, st, br, bc, bs, be), st.step + 1, st.key
        )

    def body(st, _):
        out = jax.lax.cond(st.step < n_steps, generation, lambda s: s, st)
        return out, best_objective(out.best_routes, out.best_cnt, ls, lam)

    return jax.lax.scan(body, st, None, length=length)
