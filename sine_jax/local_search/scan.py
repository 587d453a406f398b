"""The move scans of the local search: the best move of every family over the candidate
lists (:func:`best_move`: 2-opt, relocate, swap, 2-opt*, Or-opt) and the best or-3opt move
(:func:`or3_move`), each move scored by the change of the LS score with the move table's
gains (:mod:`.moves`)."""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import jax
import jax.numpy as jnp

from .. import reduce
from ..metric import pairs
from .base import (
    LSArrays,
    carries,
    may_hold,
    prefix_loads,
    route_legs,
    route_loads,
    score_changes,
    suffix_barred,
    take_bar,
    topology,
)
from .moves import KIND, SEG_MAX, insertion_cost, removal_gain, replace_cost, two_opt_gain


class _Scan(NamedTuple):
    """What every move family of :func:`best_move` reads: the scanned rows ``a0 (R,)``, their
    candidates ``c (R, K)`` and the tables around them (trace-time values, not a pytree
    crossing a transform). Each distance is read once where it can be: what depends on the
    scanned node only per row ``(R,)`` (broadcast over its ``K`` candidates), the legs on the
    routes per node ``(N,)``, the candidate edges from ``cand_len``; only the distances between
    a node's and a candidate's route neighbours per (row, candidate)."""

    d: Callable  # d(x, y): the LS distance (:func:`~sine_jax.metric.pairs`)
    succ: jax.Array  # (N,) the routes' topology
    pred: jax.Array
    pos: jax.Array
    rid: jax.Array
    out_leg: jax.Array  # (N,) the leg leaving each node on its route (0 off the routes)
    in_leg: jax.Array  # (N,) the leg arriving at it
    a0: jax.Array  # (R,) the scanned nodes
    a: jax.Array  # (R, K) a0 broadcast over its candidates
    c: jax.Array  # (R, K) the candidates
    d_ac: jax.Array  # (R, K) D[a, c]
    d_ca: jax.Array  # (R, K) D[c, a]
    ra: jax.Array  # (R, K) a's route (-1: none; an unused row: none)
    rc: jax.Array  # (R, K) c's route
    pa: jax.Array  # (R, K) a's position
    pc: jax.Array  # (R, K) c's position
    pc_: jax.Array  # (R, K) pred c
    routed: jax.Array  # (R, K) both on a route
    target_a: jax.Array  # (R, 1) a is a target
    n_t: jax.Array  # (m,) targets per route
    cap: jax.Array  # (m,) a route's most targets: its bound, or (soft bounds) its row's room
    load: jax.Array | None  # (m,) each route's load (payloads: LSArrays.load; else None)
    new_score: Callable  # :func:`score_changes`'s new_score


def _row(v):
    """``(R,)`` → ``(R, 1)``: broadcast over the candidates."""
    return v[:, None]


def _scan(routes, cnt, arrays: LSArrays, lam, has_depot: bool, rows, topo, L):
    """The :class:`_Scan` of :func:`best_move`, with the current score and the routes by
    decreasing time ``(scan, cur, top_i)``."""
    D = arrays.D
    d = lambda x, y: pairs(D, x, y)  # noqa: E731
    N = arrays.cand.shape[0]
    succ, pred, pos, rid = topo
    n_t = cnt - int(has_depot)
    ar = jnp.arange(N)
    a0 = ar if rows is None else jnp.maximum(rows, 0)  # (R,)
    out_leg = d(ar, succ)
    in_leg = d(pred, ar)
    c = arrays.cand if rows is None else arrays.cand[a0]
    d_ac, d_ca = arrays.cand_len if rows is None else arrays.cand_len[:, a0]  # D[a, c], D[c, a]
    a = jnp.broadcast_to(_row(a0), c.shape)
    ra0 = rid[a0] if rows is None else jnp.where(rows >= 0, rid[a0], -1)  # an unused row: no move
    ra, rc = jnp.broadcast_to(_row(ra0), c.shape), rid[c]
    pa, pc = jnp.broadcast_to(_row(pos[a0]), c.shape), pos[c]
    routed = (ra >= 0) & (rc >= 0)
    cur, top_i, new_score = score_changes(L, arrays, lam, n_t)
    soft = arrays.size_weight is not None
    cap = jnp.full_like(arrays.hi, routes.shape[1] - int(has_depot)) if soft else arrays.hi
    sc = _Scan(
        d=d,
        succ=succ,
        pred=pred,
        pos=pos,
        rid=rid,
        out_leg=out_leg,
        in_leg=in_leg,
        a0=a0,
        a=a,
        c=c,
        d_ac=d_ac,
        d_ca=d_ca,
        ra=ra,
        rc=rc,
        pa=pa,
        pc=pc,
        pc_=pred[c],
        routed=routed,
        target_a=_row(arrays.is_target[a0]),
        n_t=n_t,
        cap=cap,
        load=route_loads(arrays, routes, cnt),
        new_score=new_score,
    )
    return sc, cur, top_i


def _two_opt_families(sc: _Scan, has_depot: bool) -> list:
    """2-opt inside a route, making ``(a, c)`` an edge: with the successors (kind 0) or the
    predecessors (kind 1) of ``u, x`` (``a, c`` in route order)."""
    d, big = sc.d, jnp.float32(jnp.inf)
    same = sc.routed & (sc.ra == sc.rc) & (sc.a != sc.c)
    first = sc.pa < sc.pc
    u = jnp.where(first, sc.a, sc.c)
    x = jnp.where(first, sc.c, sc.a)
    pu = jnp.minimum(sc.pa, sc.pc)
    su, sx = sc.succ[u], sc.succ[x]
    d_ux = jnp.where(first, sc.d_ac, sc.d_ca)
    d_succ = two_opt_gain(d_ux, d(su, sx), sc.out_leg[u], sc.out_leg[x])
    g_succ = jnp.where(same, sc.new_score(sc.ra, d_succ, sc.ra, 0.0 * d_succ), big)
    qu, qx = sc.pred[u], sc.pred[x]
    d_pred = two_opt_gain(d_ux, d(qu, qx), sc.in_leg[u], sc.in_leg[x])
    ok_pred = same & ((pu >= 1) | (not has_depot))
    g_pred = jnp.where(ok_pred, sc.new_score(sc.ra, d_pred, sc.ra, 0.0 * d_pred), big)
    return [(g_succ, KIND["2-opt-succ"], None, 1, 0), (g_pred, KIND["2-opt-pred"], None, 1, 0)]


def _shift_gain(
    sc: _Scan, anchor, ins, rm, inner, seg: int, inside, ok, inter: bool, arrays: LSArrays, path: list
):
    """The gains of moving the path of ``seg`` targets from ``a`` (removal gain ``rm``; its own
    legs ``inner``, ``None`` for one target; its nodes ``path``) to right after ``anchor``
    (insertion cost ``ins``): inside ``a``'s route or, with ``inter``, to ``anchor``'s within
    the size bounds and where that robot may hold every node of the path (skills); ``inf``
    where not allowed (``ok``: the family's own conditions, ``inside``: the anchor is in the
    path or its predecessor)."""
    r_anc = sc.rid[anchor]
    intra = r_anc == sc.ra
    ok = ok & ~inside & (r_anc >= 0)
    if inter:
        r_to = jnp.maximum(r_anc, 0)
        room = (sc.n_t[sc.ra] - seg >= arrays.lo[sc.ra]) & (sc.n_t[r_to] + seg <= sc.cap[r_to])
        for x in path:
            room = room & may_hold(arrays, r_to, x)
        if sc.load is not None and arrays.load is not None:  # payloads: the path fits its new robot
            w = sc.load[r_to]
            for x in path:
                w = w + arrays.load[x]
            room = room & carries(arrays, r_to, w)
        ok = ok & (intra | room)
    else:
        ok = ok & intra
    s = jnp.full_like(sc.ra, seg)
    d_in = ins - rm
    r_to = jnp.maximum(r_anc, 0)
    if inner is None:  # relocate
        g_in = sc.new_score(sc.ra, d_in, sc.ra, 0.0 * d_in)
        g_out = sc.new_score(sc.ra, -rm, r_to, ins, -s, s)
    else:  # Or-opt: the path's own legs move with it
        g_in = sc.new_score(sc.ra, d_in, sc.ra, 0.0 * rm)
        g_out = sc.new_score(sc.ra, -rm - inner, r_to, ins + inner, -s, s)
    return jnp.where(ok, jnp.where(intra, g_in, g_out), jnp.float32(jnp.inf))


def _anchors(sc: _Scan) -> tuple:
    """The two places a single target ``a`` may go next to ``c``, each ``(anchor, insertion
    cost)``: right after ``c`` and right after ``pred c`` (relocate and insert)."""
    d = sc.d
    return (
        (sc.c, insertion_cost(sc.d_ca, d(sc.a, sc.succ[sc.c]), sc.out_leg[sc.c])),
        (sc.pc_, insertion_cost(d(sc.pc_, sc.a), sc.d_ac, sc.in_leg[sc.c])),
    )


def _relocate_families(sc: _Scan, inter: bool, arrays: LSArrays) -> list:
    """Relocate target ``a`` to right after ``c`` or right after ``pred c`` (intra or, with
    ``inter``, between robots)."""
    d = sc.d
    q_a0, s_a0 = sc.pred[sc.a0], sc.succ[sc.a0]
    rm = _row(removal_gain(sc.in_leg[sc.a0], sc.out_leg[sc.a0], d(q_a0, s_a0)))
    ok = sc.routed & sc.target_a
    qa_ = _row(q_a0)
    out = []
    for anchor, ins in _anchors(sc):
        inside = (anchor == sc.a) | (anchor == qa_)
        g = _shift_gain(sc, anchor, ins, rm, None, 1, inside, ok, inter, arrays, [sc.a])
        out.append((g, KIND["relocate"], anchor, 1, 0))
    return out


def _swap_family(sc: _Scan, arrays: LSArrays) -> tuple:
    """Swap target ``a`` (robot ``ra``) with target ``c`` (robot ``rc ≠ ra``): each takes the
    other's place."""
    d = sc.d
    qa_, sa_ = _row(sc.pred[sc.a0]), _row(sc.succ[sc.a0])
    d_a = replace_cost(d(qa_, sc.c), d(sc.c, sa_), _row(sc.in_leg[sc.a0]), _row(sc.out_leg[sc.a0]))
    d_c = replace_cost(d(sc.pc_, sc.a), d(sc.a, sc.succ[sc.c]), sc.in_leg[sc.c], sc.out_leg[sc.c])
    ok = sc.routed & (sc.ra != sc.rc) & sc.target_a & arrays.is_target[sc.c]
    ra, rc = jnp.maximum(sc.ra, 0), jnp.maximum(sc.rc, 0)
    ok = ok & may_hold(arrays, rc, sc.a) & may_hold(arrays, ra, sc.c)  # skills
    if sc.load is not None and arrays.load is not None:  # payloads: both within capacity after
        dq = arrays.load[sc.c] - arrays.load[sc.a]
        ok = ok & carries(arrays, ra, sc.load[ra] + dq) & carries(arrays, rc, sc.load[rc] - dq)
    g = jnp.where(ok, sc.new_score(sc.ra, d_a, rc, d_c), jnp.float32(jnp.inf))
    return g, KIND["swap"], None, 1, 0


def _two_opt_star_family(sc: _Scan, routes, cnt, legs, L, arrays: LSArrays) -> tuple:
    """2-opt* between depot routes: ``a`` (robot ``ra``) continues with ``c`` and the rest of
    ``c``'s route (robot ``rc ≠ ra``); ``pred c`` continues with what followed ``a``. New edges
    ``(a, c)`` and ``(pred c, succ a)``; each moved tail now closes at its new robot's depot."""
    d, N, m = sc.d, arrays.cand.shape[0], routes.shape[0]
    a, c, pa, pc, pc_ = sc.a, sc.c, sc.pa, sc.pc, sc.pc_
    sa_ = _row(sc.succ[sc.a0])
    pp = jnp.arange(routes.shape[1])[None, :]
    # distance from the depot copy to slot p (the closing leg, at the last slot, never counts)
    P = jnp.cumsum(legs, axis=1) - legs
    node = jnp.where(pp < cnt[:, None], routes, N)
    Pn = jnp.zeros(N + 1, arrays.D.dtype).at[node.ravel()].set(P.ravel())[:N]
    end = routes[jnp.arange(m), jnp.maximum(cnt - 1, 0)]  # last node of each route
    dep = routes[:, 0]
    rA, rC = jnp.maximum(sc.ra, 0), jnp.maximum(sc.rc, 0)
    a_last = pa == cnt[rA] - 1
    close = d(end[:, None], dep[None, :])  # (m, m) from each route's last node to each depot
    new_a = Pn[a] + sc.d_ac + (L[rC] - Pn[c] - close[rC, rC]) + close[rC, rA]
    tail_a = d(pc_, sa_) + (L[rA] - Pn[sa_] - close[rA, rA]) + close[rA, rC]
    new_c = Pn[pc_] + jnp.where(a_last, d(pc_, dep[rC]), tail_a)
    nt_a = pa + cnt[rC] - pc
    nt_c = sc.pos[pc_] + cnt[rA] - pa - 1
    lo, cap, n_t = arrays.lo, sc.cap, sc.n_t
    ok = sc.routed & (sc.ra != sc.rc) & arrays.is_target[c]
    ok = ok & (nt_a >= lo[rA]) & (nt_a <= cap[rA]) & (nt_c >= lo[rC]) & (nt_c <= cap[rC])
    Qn = prefix_loads(arrays, routes, cnt)
    if Qn is not None and sc.load is not None:  # payloads: each route's kept part plus the tail it takes
        ok = ok & carries(arrays, rA, Qn[a] + sc.load[rC] - Qn[pc_])
        ok = ok & carries(arrays, rC, Qn[pc_] + sc.load[rA] - Qn[a])
    barred = suffix_barred(arrays, routes, cnt)
    if barred is not None:  # skills: robot rC takes a's tail, robot rA takes c and its tail
        ok = ok & (barred[rC, a] == 0) & (barred[rA, c] == 0) & may_hold(arrays, rA, c)
    g = sc.new_score(rA, new_a - L[rA], rC, new_c - L[rC], nt_a - n_t[rA], nt_c - n_t[rC])
    return jnp.where(ok, g, jnp.float32(jnp.inf)), KIND["2-opt*"], None, 1, 0


def _or_opt_families(sc: _Scan, cnt, inter: bool, arrays: LSArrays) -> list:
    """Or-opt: the path ``a, succ(a)[, succ²(a)]`` (route order, no wrap past the route's end,
    targets only) moves next to ``c``: right after ``c`` (``a`` beside ``c``), or right after
    ``pred c`` reversed (``a`` beside ``c`` again); intra or, with ``inter``, to ``c``'s robot."""
    d, a0 = sc.d, sc.a0
    qa_ = _row(sc.pred[a0])
    nodes = [a0]  # the path, per row
    inner = jnp.zeros_like(sc.out_leg[a0])  # the path's own edges (they move with it)
    out = []
    for seg in range(2, SEG_MAX + 1):
        nodes.append(sc.succ[nodes[-1]])
        inner = inner + sc.out_leg[nodes[-2]]
        e0 = nodes[-1]
        e = _row(e0)
        rm = _row(removal_gain(sc.in_leg[a0], sc.out_leg[e0], d(sc.pred[a0], sc.succ[e0])))
        ok = sc.routed & sc.target_a & (sc.pa + seg <= cnt[sc.ra]) & (cnt[sc.ra] >= seg + 1)
        for anchor, rev in ((sc.c, 0), (sc.pc_, 1)):
            inside = anchor == qa_
            for x in nodes:
                inside = inside | (anchor == _row(x))
            # the anchor's leg to its successor is c's out leg (after c) or c's in leg
            if rev == 0:
                ins = insertion_cost(sc.d_ca, d(e, sc.succ[sc.c]), sc.out_leg[sc.c])
            else:
                ins = insertion_cost(d(sc.pc_, e), sc.d_ac, sc.in_leg[sc.c])
            path = [_row(x) for x in nodes]
            g = _shift_gain(sc, anchor, ins, rm, _row(inner), seg, inside, ok, inter, arrays, path)
            out.append((g, KIND["or-opt"], anchor, seg, rev))
    return out


def _insert_family(sc: _Scan, arrays: LSArrays) -> list:
    """Insert ``a``, an optional target on no route, right after ``c`` or right after ``pred c``
    (``c``'s robot, within its size bound, skills and capacity): the route's score change less
    ``a``'s reward (:attr:`LSArrays.optional`)."""
    big = jnp.float32(jnp.inf)
    assert arrays.optional is not None and arrays.prize is not None
    rc = jnp.maximum(sc.rc, 0)
    off = _row(sc.rid[sc.a0] < 0)  # on no route (an unused row's stand-in node too: a real move)
    ok = off & (sc.rc >= 0) & _row(arrays.optional[sc.a0]) & (sc.n_t[rc] + 1 <= arrays.hi[rc])
    ok = ok & may_hold(arrays, rc, sc.a)
    if sc.load is not None and arrays.load is not None:
        ok = ok & carries(arrays, rc, sc.load[rc] + arrays.load[sc.a])
    reward = _row(arrays.prize[sc.a0])
    out = []
    for anchor, ins in _anchors(sc):
        g = sc.new_score(rc, ins, rc, 0.0 * ins) - reward
        out.append((jnp.where(ok, g, big), KIND["insert"], anchor, 1, 0))
    return out


def _drop_family(sc: _Scan, arrays: LSArrays) -> tuple:
    """Take ``a``, an optional target on a route, off it (its robot above its least size): the
    route's score change plus ``a``'s reward. One entry per scanned row (its first candidate's
    column)."""
    assert arrays.optional is not None and arrays.prize is not None
    d, a0 = sc.d, sc.a0
    rm = removal_gain(sc.in_leg[a0], sc.out_leg[a0], d(sc.pred[a0], sc.succ[a0]))  # (R,)
    ra = jnp.maximum(sc.ra[:, 0], 0)
    ok = (sc.ra[:, 0] >= 0) & arrays.optional[a0] & (sc.n_t[ra] - 1 >= arrays.lo[ra])
    g = jnp.where(ok, sc.new_score(ra, -rm, ra, 0.0 * rm) + arrays.prize[a0], jnp.float32(jnp.inf))
    first = jnp.arange(sc.c.shape[1])[None, :] == 0
    return jnp.where(first, _row(g), jnp.float32(jnp.inf)), KIND["drop"], None, 1, 0


def _pick(fams: list, sc: _Scan):
    """The best of the families' gains ``(T, R, K)``: ``(gain, move, row_gain)``, the move as
    ``(kind, r, r2, i, j, v, w, seg, rev)`` and each scanned row's best gain."""
    G = jnp.stack([f[0] for f in fams])  # (T, R, K)
    # jnp.argmin(G) in two steps (the first family holding the least gain, then its first
    # entry): plain min reductions over the whole stack, an index search over one family only
    t = reduce.argmin(G.min(axis=(1, 2)), axis=0)
    ia, kc = jnp.unravel_index(reduce.argmin_flat(G[t]), G.shape[1:])
    gain = G[t, ia, kc]
    av, cv = sc.a[ia, kc], sc.c[ia, kc]
    # Decode the family into (kind, r, r2, i, j, v, w, seg, rev).
    pick = lambda vals: jnp.asarray(vals)[t]  # noqa: E731
    kind = pick([f[1] for f in fams]).astype(jnp.int32)
    anc = jnp.stack([(cv if f[2] is None else f[2][ia, kc]) for f in fams])[t]
    seg = pick([f[3] for f in fams]).astype(jnp.int32)
    rev = pick([f[4] for f in fams]).astype(jnp.int32)
    rid, pos = sc.rid, sc.pos
    r = rid[av]
    two_opt, swap = kind <= KIND["2-opt-pred"], kind == KIND["swap"]
    r2 = jnp.where(swap, rid[cv], rid[anc])
    # insert / drop change one route: an inserted node has none yet, a dropped one none after
    r = jnp.where(kind == KIND["insert"], r2, r)
    r2 = jnp.where(kind == KIND["drop"], r, r2)
    i = jnp.where(two_opt, jnp.minimum(pos[av], pos[cv]), pos[av])
    j = jnp.select([two_opt, swap], [jnp.maximum(pos[av], pos[cv]), pos[cv]], pos[anc])
    return gain, (kind, r, r2, i, j, av, cv, seg, rev), G.min(axis=(0, 2))


def best_move(
    routes, cnt, arrays: LSArrays, lam, has_depot: bool, inter: bool, rows=None, topo=None, lengths=None
):
    """Score candidate moves; return ``(gain, cur, move, row_gain, bar)``: the best move as
    ``(kind, r, r2, i, j, v, w, seg, rev)`` and its ``gain``, the change of the LS score
    (negative = improving), the current score ``cur``, each scanned node's best gain and the
    gain below which the move is taken (``bar < 0``: float32 noise above it).

    ``rows``: ``(A,)`` the nodes whose moves are scanned (``-1``: none; default every node);
    ``topo``: the routes' :func:`topology` and ``lengths`` their :func:`route_lengths` when
    the caller has them. The families, in this order (the first of equal gains wins): 2-opt
    (successors, predecessors), relocate (after c, after pred c), swap and 2-opt* (``inter``;
    2-opt* with depots), Or-opt (2 and 3 targets, both anchors), and with optional targets
    (:attr:`LSArrays.optional`, ``inter``) insert (both anchors) and drop; each move's gain is
    the table's (:mod:`.moves`).
    """
    N = arrays.cand.shape[0]
    topo = topology(routes, cnt, N) if topo is None else topo
    legs: jax.Array | None = None  # 2-opt* reads the prefix lengths
    if lengths is None:
        legs = route_legs(arrays.D, routes, cnt)
        L = legs.sum(-1)
    else:
        legs = route_legs(arrays.D, routes, cnt) if inter and has_depot else None
        L = lengths
    sc, cur, top_i = _scan(routes, cnt, arrays, lam, has_depot, rows, topo, L)
    fams = _two_opt_families(sc, has_depot) + _relocate_families(sc, inter, arrays)
    if inter:
        fams.append(_swap_family(sc, arrays))
    if inter and has_depot:
        fams.append(_two_opt_star_family(sc, routes, cnt, legs, L, arrays))
    fams += _or_opt_families(sc, cnt, inter, arrays)
    if inter and arrays.optional is not None:  # optional targets in and out (the ILS: a colony's
        fams += _insert_family(sc, arrays)  # intra-route LS keeps every target of its tours)
        fams.append(_drop_family(sc, arrays))
    gain, move, row_gain = _pick(fams, sc)
    return gain, cur, move, row_gain, take_bar(cur, move[1], move[2], top_i, lam)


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
