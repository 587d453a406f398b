"""``sine+``: SINE's structural prior, pushed well past the paper.

Pipeline (everything after the host priors runs on device, ``vmap``-ed over seeds × λ):

1. **Partition + priors (host).** Capacity-balanced k-means partition (within the problem's
   size bounds), the MST backbone ``T*`` for ψ and κ, and the Christofides tour shortcut onto
   every subset as the seed solution — as in SINE.
2. **Colony with local search.** SINE's construction ``p ∝ τ^α η^β ψ^γ`` and its backbone
   deposit, plus an elitist deposit on the best-so-far (weight ``elite``), and each
   iteration's best ``n_ls`` ants improved by intra-route 2-opt / relocate before they deposit
   (the MMAS + local search recipe of Stützle & Hoos 2000).
3. **Joint allocation by local search.** The best colony solution is handed to an iterated
   local search over the whole team: 2-opt and relocate inside routes, relocate and swap
   between robots, all scored by ``J(λ)`` (the max term included), within the size bounds;
   perturbation = a double bridge on one route + ``kick`` random relocations / swaps with
   nearby robots, acceptance = improvement.
   This is what lets λ change the allocation, not only the score.

The colony phase works in SINE's block layout; the LS phase in the "flat slot" form (node id
``k·W + s`` = slot ``s`` of block ``k``), so the colony's tours enter the LS without copies.
"""

from __future__ import annotations

import time
from functools import partial
from typing import NamedTuple, Sequence

import jax
import jax.numpy as jnp
import numpy as np

from .colony.construct import construct, logits, tour_lengths
from .colony.engine import init_state, lockstep, masked_scan, objective
from .colony.types import ColonyConfig, Params, ProblemArrays, State, as_params
from .interrupt import alive, deferred_interrupt
from .local_search.core import LSArrays, _apply, local_search, route_lengths, score, topology
from .local_search.form import flat_targets, slot_ls_arrays
from .pheromone import rules as R
from .pheromone.base import Batch, chain
from .problem.problem import Problem

N_CAND_LS = 10


class PlusOptions(NamedTuple):
    """Static options of sine+ (hashable)."""

    n_ls: int = 0  # iteration-best ants improved by intra-route LS (0 = off: the ILS does it)
    ls_moves: int = 64  # move cap of that LS per ant and iteration
    ils_steps: int = 100  # iterated-local-search rounds after the colony
    ils_moves: int = 400  # move cap of each full LS
    kick: int = 4  # random relocations per perturbation
    kick_cross: int = 8  # longest segment of the cross-exchange kick between robots (0 = off)


def plus_rule():
    """SINE's evaporation and backbone deposit + elitist deposit ``elite·Q/L_bs`` on the
    best-so-far (Dorigo's EAS term)."""
    return chain(R.evaporate(), R.deposit_all(backbone_boost=True), R.deposit_best())


class _Spec(NamedTuple):
    rule: object
    seed_best: bool = True
    seed_deposit: bool = True
    construct: object = None
    tau_init: object = None
    schedule: object = None
    driver: object = None


_SPEC = _Spec(rule=plus_rule())


# ------------------------------------------------------------------------------ host prep
class PlusPrepared(NamedTuple):
    prep: object  # solver.Prepared
    ls: LSArrays
    members_flat: np.ndarray  # (m·W,) global node of each flat slot, -1 on padding


def prepare_plus(
    problem: Problem, n_ants: int, partition="kmeans", seed: int = 0, chunk: int = 50, candidates="auto"
) -> PlusPrepared:
    """Host priors + block arrays (as SINE) + the flat-slot LS arrays."""
    from .solver import prepare

    prep = prepare(problem, n_ants, partition, candidates, seed=seed, chunk=chunk)
    lay = prep.layout
    flat = lay.members.reshape(-1)
    # one block: the ILS moves targets between robots (a route must fit its W slots)
    ls = slot_ls_arrays(
        problem, flat, flat_targets(lay), n_cand=N_CAND_LS, max_route=lay.width - int(lay.has_depot)
    )
    return PlusPrepared(prep, ls, flat)


# ------------------------------------------------------------------------------ device
def _to_flat(tours: jax.Array, W: int):
    """Local tours ``(m, W)`` → LS form ``(routes (m, W), cnt (m,))`` over flat slot ids."""
    m = tours.shape[0]
    ids = jnp.where(tours >= 0, tours + (jnp.arange(m) * W)[:, None], -1)
    return ids.astype(jnp.int32), (tours >= 0).sum(-1).astype(jnp.int32)


def _to_local(routes: jax.Array, W: int):
    m = routes.shape[0]
    return jnp.where(routes >= 0, routes - (jnp.arange(m) * W)[:, None], -1).astype(jnp.int32)


def plus_iteration(
    state: State,
    arrays: ProblemArrays,
    ls: LSArrays,
    params: Params,
    n_iters,
    cfg: ColonyConfig,
    opt: PlusOptions,
):
    """One colony iteration with intra-route LS on the iteration's best ``n_ls`` ants."""
    W = cfg.width
    key = jax.random.fold_in(state.key, state.iteration)
    tours = construct(key, logits(state.tau, arrays, params), cfg, arrays, params.q0, params.lam)
    lengths = tour_lengths(tours, arrays)
    obj = objective(lengths, params)
    if opt.n_ls > 0:
        top = jnp.argsort(obj)[: opt.n_ls]

        def improve(t):
            r, c = _to_flat(t, W)
            s = local_search(r, c, ls, params.lam, cfg.has_depot, inter=False, max_moves=opt.ls_moves)
            return _to_local(s.routes, W)

        better = jax.vmap(improve)(tours[top])
        tours = tours.at[top].set(better)
        lengths = lengths.at[top].set(tour_lengths(better, arrays))
        obj = objective(lengths, params)
    ib = jnp.argmin(obj)
    improved = obj[ib] < state.best_obj
    best_tours = jnp.where(improved, tours[ib], state.best_tours)
    best_lengths = jnp.where(improved, lengths[ib], state.best_lengths)
    best_obj = jnp.where(improved, obj[ib], state.best_obj)
    batch = Batch(tours, lengths, obj, best_tours, best_lengths, best_obj, improved, state.iteration, n_iters)
    tau, rs = _SPEC.rule.update(state.tau, state.rule_state, batch, arrays, params)
    new = State(tau, best_tours, best_lengths, best_obj, rs, state.iteration + 1, state.key)
    return new, (best_obj, obj.mean(), obj[ib])


def _colony_chunk(state, arrays, ls, params, n_iters, cfg, opt):
    step = lambda s: plus_iteration(s, arrays, ls, params, n_iters, cfg, opt)  # noqa: E731
    return masked_scan(step, state, n_iters, cfg.chunk)


class ILSState(NamedTuple):
    routes: jax.Array  # (m, W) int32 current solution, LS form over flat slots
    cnt: jax.Array  # (m,)
    best_routes: jax.Array  # (m, W)
    best_cnt: jax.Array  # (m,)
    best_score: jax.Array  # ()
    step: jax.Array  # () int32
    key: jax.Array


def _kick(key, routes, cnt, ls: LSArrays, has_depot: bool, n_kick: int):
    """``n_kick`` random moves: a target relocated next to one of its candidate neighbours, or
    swapped with it when the neighbour is another robot's, within the size bounds."""
    N, K = ls.cand.shape

    def one(i, carry):
        routes, cnt = carry
        k1, k2, k3 = jax.random.split(jax.random.fold_in(key, i), 3)
        succ, pred, pos, rid = topology(routes, cnt, N)
        w = ls.is_target & (rid >= 0)
        v = jax.random.choice(k1, N, p=w / w.sum())
        c = ls.cand[v, jax.random.randint(k2, (), 0, K)]
        r, r2 = rid[v], rid[c]
        n_t = cnt - int(has_depot)
        # Relocate v after c, or swap v and c when they belong to different robots (swaps
        # keep the sizes, so they still move the boundary when the bounds are tight).
        swap = jax.random.bernoulli(k3) & (r != r2) & ls.is_target[c]
        ok_rel = (c != v) & (c != pred[v]) & (r2 >= 0)
        ok_rel = ok_rel & ((r == r2) | ((n_t[r] - 1 >= ls.lo[r]) & (n_t[r2] + 1 <= ls.hi[r2])))
        ok = jnp.where(swap, r2 >= 0, ok_rel)
        kind = jnp.where(swap, 3, 2).astype(jnp.int32)
        nr, nc = _apply(routes, cnt, kind, r, r2, pos[v], pos[c], v, c)
        return jnp.where(ok, nr, routes), jnp.where(ok, nc, cnt)

    return jax.lax.fori_loop(0, n_kick, one, (routes, cnt))


def _cross_kick(key, routes, cnt, ls: LSArrays, seg_max: int):
    """A random segment of one robot trades places with an equally long segment of another
    robot that starts at one of its candidate neighbours (1..``seg_max`` targets each). Sizes
    stay, so under tight per-robot bounds (the paper's ⌊n/m⌋..⌈n/m⌉) this is the kick that
    moves the allocation; the LS then repairs both routes. A no-op without such a neighbour."""
    N, K = ls.cand.shape
    m, L = routes.shape
    k1, k2, k3 = jax.random.split(key, 3)
    _, _, pos, rid = topology(routes, cnt, N)
    w = ls.is_target & (rid >= 0)
    a = jax.random.choice(k1, N, p=w / w.sum())
    cands = ls.cand[a]
    other = (rid[cands] != rid[a]) & (rid[cands] >= 0) & ls.is_target[cands]
    c = cands[jnp.argmax(jnp.where(other, jax.random.uniform(k2, (K,)), -1.0))]
    ra, rc = jnp.maximum(rid[a], 0), jnp.maximum(rid[c], 0)
    i, j = pos[a], pos[c]
    seg = 1 + jax.random.randint(k3, (), 0, seg_max)
    seg = jnp.minimum(seg, jnp.minimum(cnt[ra] - i, cnt[rc] - j))  # no wrap past a route's end
    k = jnp.arange(seg_max)
    valid = (k < seg) & other.any()
    A = routes[ra, jnp.minimum(i + k, L - 1)]
    C = routes[rc, jnp.minimum(j + k, L - 1)]
    ia = jnp.where(valid, i + k, L)
    jc = jnp.where(valid, j + k, L)
    return routes.at[ra, ia].set(C, mode="drop").at[rc, jc].set(A, mode="drop")


def _double_bridge(key, routes, cnt, has_depot: bool):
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


def ils_init(key, tours, ls: LSArrays, lam, cfg: ColonyConfig) -> ILSState:
    """ILS state at the colony's best solution (its first round kicks and improves it)."""
    r, c = _to_flat(tours, cfg.width)
    sc = score(route_lengths(ls.D, r, c), lam)
    return ILSState(r, c, r, c, sc, jnp.int32(0), key)


def ils_chunk(st: ILSState, ls: LSArrays, lam, n_steps, cfg: ColonyConfig, opt: PlusOptions, length: int):
    """``length`` ILS rounds (kick → full LS → keep if better); rounds ≥ ``n_steps`` are no-ops."""

    def body(st: ILSState, _):
        def do(st):
            k = jax.random.fold_in(st.key, st.step)
            r = _double_bridge(jax.random.fold_in(k, 1), st.best_routes, st.best_cnt, cfg.has_depot)
            r, c = _kick(k, r, st.best_cnt, ls, cfg.has_depot, opt.kick)
            if opt.kick_cross > 0:
                r = _cross_kick(jax.random.fold_in(k, 2), r, c, ls, opt.kick_cross)
            s = local_search(r, c, ls, lam, cfg.has_depot, inter=True, max_moves=opt.ils_moves)
            sc = score(route_lengths(ls.D, s.routes, s.cnt), lam)
            take = sc < st.best_score
            return ILSState(
                s.routes,
                s.cnt,
                jnp.where(take, s.routes, st.best_routes),
                jnp.where(take, s.cnt, st.best_cnt),
                jnp.where(take, sc, st.best_score),
                st.step + 1,
                st.key,
            ), st.best_score

        def skip(st):
            return st, st.best_score

        return jax.lax.cond(st.step < n_steps, do, skip, st)

    return jax.lax.scan(body, st, None, length=length)


@partial(jax.jit, static_argnames=("cfg",))
def _init_b(keys, arrays, params, cfg):
    return jax.vmap(lambda k, p: init_state(k, arrays, p, cfg, _SPEC))(keys, params)


@partial(jax.jit, static_argnames=("cfg", "opt"), donate_argnums=(0,))
def _colony_b(states, arrays, ls, params, n_iters, cfg, opt):
    with lockstep():
        return jax.vmap(lambda s, p: _colony_chunk(s, arrays, ls, p, n_iters, cfg, opt))(states, params)


@partial(jax.jit, static_argnames=("cfg", "opt"))
def _ils_init_b(keys, tours, ls, params, cfg, opt):
    return jax.vmap(lambda k, t, p: ils_init(k, t, ls, p.lam, cfg))(keys, tours, params)


@partial(jax.jit, static_argnames=("cfg", "opt", "length"), donate_argnums=(0,))
def _ils_b(st, ls, params, n_steps, cfg, opt, length):
    return jax.vmap(lambda s, p: ils_chunk(s, ls, p.lam, n_steps, cfg, opt, length))(st, params)


# ------------------------------------------------------------------------------ host driver
def run_plus(
    problem: Problem,
    combos: Sequence[tuple[int, Params]],
    n_ants: int = 50,
    n_iters: int = 200,
    time_limit: float | None = None,
    partition="kmeans",
    candidates="auto",
    chunk: int = 25,
    progress: bool | None = None,
    prepared: PlusPrepared | None = None,
    options: PlusOptions | None = None,
    spec=None,
    **opts,
):
    """Run sine+ for every ``(seed, params)`` combo in one batched computation.

    ``time_limit`` (seconds, whole batch) is shared between the phases: the colony gets its
    iterations unless half the budget is gone, the ILS runs until the budget is spent.
    """
    from .solver import _result, result_from_routes

    t0 = time.perf_counter()
    opt = options or PlusOptions()
    for k, v in opts.items():
        if k not in PlusOptions._fields:
            raise ValueError(f"{k}: unknown sine+ option; known: {', '.join(PlusOptions._fields)}")
        lo = 0 if k in ("kick", "kick_cross") else 1
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
            raise ValueError(f"{k}: must be an integer >= {lo}, got {v!r}")
    opt = opt._replace(**{k: int(v) for k, v in opts.items()})
    if prepared is not None and not isinstance(prepared, PlusPrepared):
        raise ValueError("prepared: sine+ needs a plus.prepare_plus(...) result")
    pp = prepared or prepare_plus(
        problem, n_ants, partition, seed=combos[0][0], chunk=chunk, candidates=candidates
    )
    prep, ls = pp.prep, pp.ls
    cfg, arrays = prep.cfg, prep.arrays
    pj = jax.tree.map(
        lambda *xs: jnp.asarray(np.array(xs, dtype=np.float32)), *[as_params(p) for _, p in combos]
    )
    keys = jax.vmap(jax.random.key)(jnp.asarray([s for s, _ in combos], dtype=jnp.uint32))
    states = _init_b(keys, arrays, pj, cfg)
    hist, done, reason = [], 0, "n_iters"
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=n_iters + opt.ils_steps, desc="sine+", unit="it", leave=False)
    stop = deferred_interrupt()
    ist, ils_hist = None, []
    try:
        with stop:
            while done < n_iters and not stop.hit:
                states, h = _colony_b(states, arrays, ls, pj, jnp.int32(n_iters), cfg, opt)
                h = np.stack([np.asarray(x) for x in h], axis=-1)
                step = min(cfg.chunk, n_iters - done)
                hist.append(h[:, :step])
                done += step
                if bar is not None:
                    bar.update(step)
                if time_limit is not None and time.perf_counter() - t0 >= 0.5 * time_limit:
                    reason = "time_limit"
                    break
            if not stop.hit:  # (a Ctrl-C in the colony phase keeps the colony's best as is)
                ils_keys = jax.vmap(lambda k: jax.random.fold_in(k, 7919))(keys)
                ist = _ils_init_b(ils_keys, states.best_tours, ls, pj, cfg, opt)
            ils_len = max(1, min(10, opt.ils_steps))
            ils_done = 0
            while ils_done < opt.ils_steps and not stop.hit:
                if time_limit is not None and time.perf_counter() - t0 >= time_limit:
                    reason = "time_limit"
                    break
                ist, hs = _ils_b(ist, ls, pj, jnp.int32(opt.ils_steps), cfg, opt, ils_len)
                step = min(ils_len, opt.ils_steps - ils_done)
                ils_hist.append(np.asarray(hs)[:, :step])
                ils_done += step
                if bar is not None:
                    bar.update(step)
        if stop.hit:
            reason = "interrupted"
    except KeyboardInterrupt:  # a second Ctrl-C while a chunk ran
        reason = "interrupted"
        if ist is not None and not alive(ist.best_routes):
            ist = None
        if ist is None and not alive(states.best_tours):
            raise
    finally:
        if bar is not None:
            bar.close()
    H = np.concatenate(hist, axis=1) if hist else np.zeros((len(combos), 0, 3))
    runtime = time.perf_counter() - t0
    out = []
    routes_b = np.asarray(ist.best_routes) if ist is not None else None
    cnt_b = np.asarray(ist.best_cnt) if ist is not None else None
    from .algorithms import get

    spec = spec or get("sine+")
    for b, (seed, p) in enumerate(combos):
        if routes_b is not None:
            routes = []
            for k in range(problem.n_robots):
                ids = routes_b[b, k, : cnt_b[b, k]]
                g = pp.members_flat[ids]
                routes.append(g[~np.isin(g, Problem.depot_list(problem.depots))].astype(np.int64))
            res = result_from_routes(problem, spec, seed, p, routes, H[b], done, reason, runtime)
        else:
            res = _result(
                prep, spec, seed, p, np.asarray(states.best_tours)[b], H[b], done, reason, runtime, 0.0
            )
        if ils_hist:
            res.history["ils_best"] = np.concatenate(ils_hist, axis=1)[b]
        out.append(res)
    return out


run_plus.options = PlusOptions._fields


def _register():
    from .algorithms import ALGORITHMS, AlgorithmSpec, register

    if "sine+" in ALGORITHMS:
        return
    register(
        AlgorithmSpec(
            name="sine+",
            rule=plus_rule,
            defaults={"elite": 5.0},
            seed_best=True,
            seed_deposit=True,
            faithful="ours",
            runner=run_plus,
            partition="kmeans",
            doc=(
                "sine+ (ours): SINE's ψ/κ backbone prior and Christofides seed on a balanced k-means "
                "partition; colony with elitist deposit (elite·Q/L_bs) and intra-route LS on the "
                "iteration's best ants; then iterated local search over the whole team (2-opt, "
                "relocate, swap between robots) under J(λ) and the size bounds; each ILS round kicks with a "
                "double bridge, random relocations and a cross-exchange of segments between robots "
                "(the move that changes the allocation when lo = hi). Extra keywords: "
                + ", ".join(PlusOptions._fields)
                + "."
            ),
        )
    )


_register()
