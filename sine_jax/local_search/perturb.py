"""ILS perturbations (kicks) on the LS form: random relocations / swaps with candidate
neighbours, a cross-exchange of segments between robots, the double bridge.

Each takes a key and returns new ``routes`` (and ``cnt``); all keep the per-robot size bounds,
the robots' skills (``LSArrays.allowed``) and capacities (``LSArrays.load``), and never move a
depot copy (slot 0 with depots).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from .base import carries, may_hold, route_loads
from .core import LSArrays, topology
from .moves import apply_move, drop_position, insert_node


def kick(key, routes, cnt, ls: LSArrays, has_depot: bool, n_kick: int):
    """``n_kick`` random moves: a target relocated next to one of its candidate neighbours, or
    swapped with it when the neighbour is another robot's, within the size bounds."""
    N, K = ls.cand.shape

    def one(i, carry):
        routes, cnt = carry
        k1, k2, k3 = jax.random.split(jax.random.fold_in(key, i), 3)
        _succ, pred, pos, rid = topology(routes, cnt, N)
        w = ls.is_target & (rid >= 0)
        v = jax.random.choice(k1, N, p=w / w.sum())
        c = ls.cand[v, jax.random.randint(k2, (), 0, K)]
        r, r2 = rid[v], rid[c]
        n_t = cnt - int(has_depot)
        # Relocate v after c, or swap v and c when they belong to different robots (swaps
        # keep the sizes, so they still move the boundary when the bounds are tight).
        swap = jax.random.bernoulli(k3) & (r != r2) & ls.is_target[c]
        ok_rel = (c != v) & (c != pred[v]) & (r2 >= 0)
        fits = may_hold(ls, jnp.maximum(r2, 0), v)  # skills: v may go to c's robot
        room = (n_t[r] - 1 >= ls.lo[r]) & (n_t[r2] + 1 <= ls.hi[r2])
        ok_rel = ok_rel & ((r == r2) | (room & fits))
        ok_swap = (r2 >= 0) & fits & may_hold(ls, jnp.maximum(r, 0), c)
        q = route_loads(ls, routes, cnt)
        if q is not None:  # payloads: the robot(s) receiving keep within capacity
            r_, r2_ = jnp.maximum(r, 0), jnp.maximum(r2, 0)
            dq = ls.load[c] - ls.load[v]
            ok_rel = ok_rel & ((r == r2) | carries(ls, r2_, q[r2_] + ls.load[v]))
            ok_swap = ok_swap & carries(ls, r_, q[r_] + dq) & carries(ls, r2_, q[r2_] - dq)
        ok = jnp.where(swap, ok_swap, ok_rel)
        kind = jnp.where(swap, 3, 2).astype(jnp.int32)
        nr, nc = apply_move(routes, cnt, kind, r, r2, pos[v], pos[c], v, c)
        return jnp.where(ok, nr, routes), jnp.where(ok, nc, cnt)

    return jax.lax.fori_loop(0, n_kick, one, (routes, cnt))


def prize_kick(key, routes, cnt, ls: LSArrays, has_depot: bool, n_kick: int):
    """``n_kick`` random toggles of optional targets (:attr:`LSArrays.optional`): one on a route
    leaves it (its robot above its least size), one on no route joins the route of one of its
    candidate neighbours right after it (within that robot's size bound, skills and capacity),
    so that the search also explores which rewards to collect."""
    N, K = ls.cand.shape
    assert ls.optional is not None

    def one(i, carry):
        routes, cnt = carry
        k1, k2 = jax.random.split(jax.random.fold_in(key, i))
        _succ, _pred, pos, rid = topology(routes, cnt, N)
        w = ls.optional.astype(jnp.float32)
        v = jax.random.choice(k1, N, p=w / jnp.maximum(w.sum(), 1.0))
        c = ls.cand[v, jax.random.randint(k2, (), 0, K)]
        r, rc = jnp.maximum(rid[v], 0), jnp.maximum(rid[c], 0)
        n_t = cnt - int(has_depot)
        on = rid[v] >= 0
        ok_drop = on & (n_t[r] - 1 >= ls.lo[r])
        ok_ins = ~on & (rid[c] >= 0) & (n_t[rc] + 1 <= ls.hi[rc]) & may_hold(ls, rc, v)
        q = route_loads(ls, routes, cnt)
        if q is not None:
            ok_ins = ok_ins & carries(ls, rc, q[rc] + ls.load[v])
        dropped = drop_position(routes, cnt, r, pos[v])
        inserted = insert_node(routes, cnt, rc, pos[c], v)
        nr = jnp.where(on, dropped[0], inserted[0])
        nc = jnp.where(on, dropped[1], inserted[1])
        ok = ls.optional[v] & jnp.where(on, ok_drop, ok_ins)
        return jnp.where(ok, nr, routes), jnp.where(ok, nc, cnt)

    return jax.lax.fori_loop(0, n_kick, one, (routes, cnt))


def cross_kick(key, routes, cnt, ls: LSArrays, seg_max: int):
    """A random segment of one robot trades places with an equally long segment of another
    robot that starts at one of its candidate neighbours (1..``seg_max`` targets each). Sizes
    stay, so under tight per-robot bounds (the paper's ⌊n/m⌋..⌈n/m⌉) this is the kick that
    moves the allocation; the LS then repairs both routes. A no-op without such a neighbour."""
    N, K = ls.cand.shape
    _m, L = routes.shape
    k1, k2, k3 = jax.random.split(key, 3)
    _, _, pos, rid = topology(routes, cnt, N)
    w = ls.is_target & (rid >= 0)
    a = jax.random.choice(k1, N, p=w / w.sum())
    cands = ls.cand[a]
    other = (rid[cands] != rid[a]) & (rid[cands] >= 0) & ls.is_target[cands]
    ra0, rcs = jnp.maximum(rid[a], 0), jnp.maximum(rid[cands], 0)
    other = other & may_hold(ls, rcs, a) & may_hold(ls, ra0, cands)  # skills: a and c may trade
    c = cands[jnp.argmax(jnp.where(other, jax.random.uniform(k2, (K,)), -1.0))]
    ra, rc = jnp.maximum(rid[a], 0), jnp.maximum(rid[c], 0)
    i, j = pos[a], pos[c]
    seg = 1 + jax.random.randint(k3, (), 0, seg_max)
    seg = jnp.minimum(seg, jnp.minimum(cnt[ra] - i, cnt[rc] - j))  # no wrap past a route's end
    k = jnp.arange(seg_max)
    A = routes[ra, jnp.minimum(i + k, L - 1)]
    C = routes[rc, jnp.minimum(j + k, L - 1)]
    if ls.allowed is not None:  # skills: the segments end before the first node that may not trade
        fine = ls.allowed[rc, jnp.maximum(A, 0)] & ls.allowed[ra, jnp.maximum(C, 0)]
        seg = jnp.minimum(seg, jnp.where(fine.all(), seg_max, jnp.argmin(fine)))
    valid = (k < seg) & other.any()
    q = route_loads(ls, routes, cnt)
    if q is not None and ls.load is not None:  # payloads: both robots within capacity after the trade
        dq = jnp.where(valid, ls.load[jnp.maximum(C, 0)] - ls.load[jnp.maximum(A, 0)], 0.0).sum()
        valid = valid & carries(ls, ra, q[ra] + dq) & carries(ls, rc, q[rc] - dq)
    ia = jnp.where(valid, i + k, L)
    jc = jnp.where(valid, j + k, L)
    return routes.at[ra, ia].set(C, mode="drop").at[rc, jc].set(A, mode="drop")


def double_bridge(key, routes, cnt, has_depot: bool):
    """The classic ILS kick on one random route: segments ``A B C D → A C B D`` (3 random
    cuts; slot 0 stays, so a depot never moves). Routes shorter than 8 entries are left as is."""
    m, L = routes.shape
    k1, k2 = jax.random.split(key)
    r = jax.random.choice(k1, m, p=cnt / cnt.sum())
    c = cnt[r]
    u = jax.random.uniform(k2, (3,))
    cuts = jnp.sort(1 + (u * jnp.maximum(c - 1, 1)).astype(jnp.int32))
    p1, p2, p3 = cuts[0], cuts[1], cuts[2]
    q = jnp.arange(L)
    len_c = p3 - p2
    src = jnp.where(
        q < p1, q, jnp.where(q < p1 + len_c, p2 + (q - p1), jnp.where(q < p3, p1 + (q - p1 - len_c), q))
    )
    ok = (c >= 8) & (p1 < p2) & (p2 < p3)
    return routes.at[r].set(jnp.where(ok, routes[r][src], routes[r]))
