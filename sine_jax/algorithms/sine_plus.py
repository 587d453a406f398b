"""``sine+``: SINE's structural prior, pushed well past the paper — a driver with two phases.

Pipeline (everything after the host priors runs on device, ``vmap``-ed over seeds × λ):

1. **Partition + priors (host).** Capacity-balanced k-means partition (within the problem's
   size bounds) and the MST backbone ``T*`` for ψ and κ, as in SINE; the seed solution is a
   Christofides tour of each subset (SINE shortcuts the tour of all nodes onto every subset:
   ``layout.prepare(seed_tours=...)``).
2. **Colony phase.** The colony engine with SINE's construction ``p ∝ τ^α η^β ψ^γ`` and its
   backbone deposit, plus an elitist deposit on the best-so-far (weight ``elite``), and each
   iteration's best ``n_ls`` ants improved by intra-route 2-opt / relocate before they deposit
   (the MMAS + local search recipe of Stützle & Hoos 2000): the engine's ``improve`` hook.
3. **ILS phase.** The best colony solution is handed to an iterated local search over the
   whole team (:mod:`sine_jax.local_search.ils`): 2-opt and relocate inside routes, relocate
   and swap between robots, all scored by ``J(λ)`` (the max term included), within the size
   bounds. This is what lets λ change the allocation, not only the score.

The colony works in SINE's block layout; the LS in the "flat slot" form (node id ``k·W + s``
= slot ``s`` of block ``k``), so the colony's tours enter the LS without copies. Both phases
run in the solver's one loop (:func:`sine_jax.solver.loop.run`), which shares ``time_limit``
between them: the colony stops once its share of it is spent (:func:`colony_share`: half, or a
tenth where the ILS's size bounds are soft), the ILS runs until it is spent.

``search="hgs"`` replaces the ILS phase by an HGS-style population search
(:mod:`sine_jax.local_search.population`); it loses to the ILS at equal time on a CPU
(benchmarks/RESULTS.md), so the ILS is the default.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from functools import partial
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from .. import _device, _exported
from ..colony.types import Params
from ..layout import Prepared, check_memory, nearest_slots, point_distances, prepare, use_points
from ..local_search.core import local_search
from ..local_search.form import flat_ends, flat_targets, slot_ls_arrays
from ..local_search.ils import ILSOptions, flat_start, ils_chunk, ils_init, ils_start, to_flat, to_local
from ..local_search.population import PopOptions, pop_chunk, pop_init
from ..metric import PointDistances
from ..objectives import device_objective, eps_limit, tour_lengths
from ..pheromone import rules as R
from ..pheromone.base import chain
from ..problem.problem import Problem
from ..search.spec import Spec
from ..sharding import to_host
from .colonies import LOCAL_SEARCH
from .spec import UNBOUNDED, AlgorithmSpec, Phase

N_CAND_LS = 10
#: Share of ``time_limit`` sine+'s colony phase may spend where the ILS keeps hard bounds
#: (min-max, free cycles, the paper's setting); the ILS gets the rest. Measured with seed 0
#: (RESULTS.md, HISTORY.md): at 120 s over LKH-3's 8 min-max cells half gave a mean gap of
#: +1.81 % and a tenth +2.85 %.
COLONY_SHARE = 0.5
#: The same share where the ILS's bounds are soft (:func:`soft_bounds`: the min-sum panels
#: with a binding upper bound): there the ILS, not the colony, finds the answer. Measured with
#: seed 0 (ad-hoc runs, RESULTS.md): pr1002 m = 4 at 120 s 290 184 with a tenth against
#: 302 587 with half; at 30 s rat99 m = 4, lin318 m = 4, rat783 m = 8 and pr1002 m = 4 no
#: worse with a tenth.
SOFT_COLONY_SHARE = 0.1
#: The share above LARGE_TARGETS targets: there an iteration's ants are far behind the
#: Christofides seed for longer than any budget lasts. Measured on uniform-100000 with 8 free
#: cycles (λ = 1, seed 0, 2026-12-17): about 10 s per iteration, the iteration's best ant 38 %
#: above the seed at the first iteration and still 23 % above it at the fourth. The ILS gets
#: (nearly) the whole budget.
LARGE_COLONY_SHARE = 0.05
LARGE_TARGETS = 20_000


class PlusOptions(NamedTuple):
    """Static options of sine+ (hashable)."""

    n_ls: int = 0  # iteration-best ants improved by intra-route LS (0 = off: the ILS does it)
    ls_moves: int = 64  # move cap of that LS per ant and iteration
    ils_steps: int | None = None  # ILS rounds, or hgs generations (None: time_limit, or default_ils_steps)
    ils_moves: int = 400  # move cap of each full LS
    kick: int = 4  # random relocations per perturbation
    kick_cross: int = 8  # longest segment of the cross-exchange kick between robots (0 = off)
    # None = automatic (:func:`ils_options`):
    soft: bool | None = None  # soft upper size bounds in the ILS (HGS's penalised capacity)
    active: int | None = None  # nodes the ILS's LS scans per trip (don't-look bits; 0 = every node)
    sweep: bool | None = None  # with ``active``: each LS ends with a sweep through every node
    or3: bool | None = None  # the ILS's LS also makes 3-opt moves inside a route (:func:`ils_options`)
    accept: float | None = None  # ILS rounds kick results up to this share above the best (0: the best)
    colony_share: float | None = None  # share of time_limit the colony may spend (:func:`colony_share`)
    search: str = "ils"  # the phase after the colony: "ils" (iterated LS) or "hgs" (a population)
    pop_size: int = 12  # search="hgs": members kept after each generation
    children: int = 4  # search="hgs": offspring per generation (made at once)
    # the ILS keeps each run's routes within its Params.eps (the front's ε-constraint; None:
    # where some run of the batch has a finite eps)
    eps_bound: bool | None = None


#: The searches after the colony (``PlusOptions.search``).
SEARCHES = ("ils", "hgs")
_SWITCHES = ("soft", "sweep", "or3", "eps_bound")  # the options that are True, False or None (automatic)
#: The options that are fractions: (lower test, upper test, the interval in words).
_SHARES = {
    "accept": (lambda v: v >= 0, lambda v: v < 1, "[0, 1)"),
    "colony_share": (lambda v: v > 0, lambda v: v <= 1, "(0, 1]"),
}


def parse_options(opts: dict) -> PlusOptions:
    """:class:`PlusOptions` from keywords (``ValueError`` naming a bad one)."""
    for k, v in opts.items():
        if k not in PlusOptions._fields:
            raise ValueError(f"{k}: unknown sine+ option; known: {', '.join(PlusOptions._fields)}")
        if k in ("ils_steps", "active", "accept", "colony_share") and v is None:
            continue
        if k == "search":
            if v not in SEARCHES:
                raise ValueError(f"search: must be one of {', '.join(SEARCHES)}, got {v!r}")
            continue
        if k in _SHARES:
            lo_ok, hi_ok, text = _SHARES[k]
            real = not isinstance(v, bool) and isinstance(v, (int, float, np.number))
            if not (real and lo_ok(v) and hi_ok(v)):
                raise ValueError(f"{k}: must be a number in {text}, got {v!r}")
            continue
        if k in _SWITCHES:
            if v is not None and not isinstance(v, (bool, np.bool_)):
                raise ValueError(f"{k}: must be True, False or None (automatic), got {v!r}")
            continue
        lo = 0 if k in ("kick", "kick_cross", "active") else 1
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
            raise ValueError(f"{k}: must be an integer >= {lo}, got {v!r}")

    def cast(k, v):
        if v is None or k == "search":
            return v
        return bool(v) if k in _SWITCHES else float(v) if k in _SHARES else int(v)

    return PlusOptions()._replace(**{k: cast(k, v) for k, v in opts.items()})


def default_ils_steps(problem: Problem) -> int:
    """ILS rounds of sine+ without a time limit: ``n_targets / 2``, at least 100, at most 1000."""
    return int(np.clip(problem.n_targets // 2, 100, 1000))


def plus_rule():
    """SINE's evaporation and backbone deposit + elitist deposit ``elite·Q/L_bs`` on the
    best-so-far (Dorigo's EAS term)."""
    return chain(R.evaporate(), R.deposit_all(backbone_boost=True), R.deposit_best())


class PlusImprove(NamedTuple):
    """The engine's ``improve`` hook: intra-route LS on the iteration's best ``n_ls`` ants in
    the flat-slot form over ``arrays.ls`` (a hashable value, so equal options share one
    compiled chunk)."""

    n_ls: int
    moves: int

    def __call__(self, tours, lengths, obj, arrays, params, cfg):
        if self.n_ls <= 0:
            return tours, lengths, obj
        W = cfg.width
        top = jnp.argsort(obj)[: self.n_ls]

        def improve(t):
            r, c = to_flat(t, W)
            s = local_search(r, c, arrays.ls, params.lam, cfg.has_depot, inter=False, max_moves=self.moves)
            return to_local(s.routes, W)

        better = jax.vmap(improve)(tours[top])
        tours = tours.at[top].set(better)
        lengths = lengths.at[top].set(tour_lengths(better, arrays))
        return tours, lengths, device_objective(lengths, params, arrays.limit)


_ENGINE = Spec(rule=plus_rule(), seed_best=True, seed_deposit=True, local_search=LOCAL_SEARCH)


def engine_for(opt: PlusOptions) -> Spec:
    """sine+'s engine spec under ``opt`` (the improve hook carries ``n_ls`` / ``ls_moves``)."""
    return _ENGINE._replace(improve=PlusImprove(opt.n_ls, opt.ls_moves))


def prepare_plus(
    problem: Problem, n_ants: int, partition="kmeans", candidates="auto", seed: int = 0, chunk: int = 25
) -> Prepared:
    """Host priors + block arrays (as SINE) + the flat-slot LS arrays in ``arrays.ls``.

    The ILS moves targets between robots within the problem's size bounds only: a route may
    grow past the colony's block width (:func:`route_width`)."""
    # own-block seed tours where the ILS keeps hard bounds (min-max, the paper's setting); where an
    # upper bound binds (soft bounds) the restricted tour stays: on PyVRP's pr1002 with 4 robots
    # at 120 s it gave 290 184 against 299 020
    seeds = "restricted" if soft_bounds(problem, PlusOptions()) else "auto"
    prep = prepare(problem, n_ants, partition, candidates, seed=seed, chunk=chunk, seed_tours=seeds)
    lay = prep.layout
    flat = lay.members.reshape(-1)
    # the ILS's distances from coordinates where an N × N matrix would be large (use_points)
    ls_points = use_points(problem, flat.size**2)
    on_points = isinstance(prep.arrays.dist, PointDistances)
    check_memory(
        problem,
        lay.width,
        n_ants,
        ls_nodes=flat.size,
        n_cand=prep.cfg.n_cand * prep.cfg.sparse,
        points=on_points,
        ls_points=ls_points,
    )
    slots = lay.members.shape[0] * (lay.width - int(lay.has_depot))  # target slots (one block)
    pts = (point_distances(problem, flat, 1.0), nearest_slots(problem, flat)) if ls_points else None
    ls = slot_ls_arrays(
        problem, flat, flat_targets(lay), n_cand=N_CAND_LS, capacity=slots, end_of=flat_ends(lay), points=pts
    )
    return replace(prep, arrays=prep.arrays._replace(ls=ls))


#: Nodes the ILS's local search scans per trip with soft bounds (don't-look bits).
ACTIVE = 32
#: Above this many LS nodes the ILS scans don't-look bits whatever the bounds, LARGE_ACTIVE
#: nodes per trip: a full scan costs O(N·K) per move, which at 100 000 targets leaves a few
#: moves per second (the min-max reason for full scans below does not weigh there).
LARGE_LS_NODES = 20_000
LARGE_ACTIVE = 256

#: With soft bounds, each ILS round kicks the latest result within this share above the best
#: (record-to-record travel), not the best itself: on four routes of 250 targets a pure descent
#: stalls in one deep local optimum. Ad-hoc runs (30 s, seed 0, not a benchmark) on the PyVRP
#: panel's pr1002 with 4 robots at a shared depot: 305 054 with 0, 301 063 with 0.003, 295 441
#: with 0.01, 299 312 with 0.02, 306 715 with 0.04; rat783 with 8 robots 11 619 with 0, 11 429
#: with 0.01. On min-max it was mixed (60 s: lin318 m = 3 +0.45 → +0.99 %, rat783 m = 10
#: +5.33 → +3.02 % over LKH-3), so hard-bounded problems keep the pure descent.
RECORD_DEVIATION = 0.01


def soft_bounds(problem: Problem, opt: PlusOptions) -> bool:
    """Whether the ILS treats the upper size bounds as soft (``opt.soft``; automatic: where
    one can bind — it is below what the other robots' lower bounds leave — and the bounds
    leave room, wider than the paper's ⌊n/m⌋..⌈n/m⌉)."""
    if opt.soft is not None:
        return bool(opt.soft)
    lo, hi = problem.bounds
    return bool((hi < _room(problem)).any()) and int((hi - lo).max()) > 1


def colony_share(problem: Problem, opt: PlusOptions | None) -> float:
    """The share of ``time_limit`` the colony phase may spend (``opt.colony_share``;
    automatic: :data:`LARGE_COLONY_SHARE` above :data:`LARGE_TARGETS` targets, else
    :data:`SOFT_COLONY_SHARE` where the ILS's bounds are soft, else :data:`COLONY_SHARE`)."""
    opt = PlusOptions() if opt is None else opt
    if opt.colony_share is not None:
        return opt.colony_share
    if problem.n_targets > LARGE_TARGETS:
        return LARGE_COLONY_SHARE
    return SOFT_COLONY_SHARE if soft_bounds(problem, opt) else COLONY_SHARE


def _room(problem: Problem) -> np.ndarray:
    """``(m,)`` the most targets each robot can hold: what the others' lower bounds leave."""
    lo = problem.bounds[0]
    return problem.n_targets - (lo.sum() - lo)


def ils_options(
    problem: Problem, opt: PlusOptions, n_nodes: int | None = None, timed: bool = False
) -> ILSOptions:
    """The ILS's static options, the automatic ones chosen from the problem (and ``n_nodes``,
    the LS form's node count, when known).

    Above :data:`LARGE_LS_NODES` LS nodes the local search scans :data:`LARGE_ACTIVE` dirty
    nodes per trip (don't-look bits, whatever the bounds). Below, with soft bounds
    (:func:`soft_bounds`) and more than ``4 · ACTIVE`` LS nodes the local
    search scans :data:`ACTIVE` dirty nodes per trip and ends when none is left (no final
    sweep); otherwise it scans every node on every trip (on small problems a full scan is
    cheap, and the don't-look search's program costs about 2 s more to compile cold). With
    soft bounds the ILS also accepts results up to :data:`RECORD_DEVIATION` above the best.
    Where it scans every node (hard bounds, up to :data:`LARGE_LS_NODES`) and runs a fixed
    number of rounds (not ``timed``: no time limit, or ``ils_steps`` given), its local search
    also makes 3-opt moves inside a route at its local optima (``or3``): in the paper's setting
    at seed 0 that turned d1291 with 2 robots from 54 125 to 53 450 and was never worse on the
    eight other cells with 2–4 robots tried; under a time limit its scans cost rounds (LKH-3's
    rat783 with 10 robots at 120 s: 1 336.77 with it, 1 317.42 without; pcb1173 with 5:
    12 596.22 and 12 563.50).

    Measured once (an ad-hoc script, not a benchmark of ``benchmarks/``) on rat783 with 8
    robots at a shared depot (≤ 98 targets each, λ = 1,
    300 rounds after one colony iteration; seed 0): full scans with hard bounds 12 453.5 in
    12.2 s, don't-look bits with hard bounds 12 189.9 in 7.2 s, with soft bounds and a sweep
    12 207.7 in 22.8 s, soft without the sweep 12 104.0 in 4.2 s. On min-max (lin318, 3
    robots, λ = 0, 600 rounds) don't-look bits lose: full 16 027 in 12.8 s, with a sweep
    16 176 in 11.8 s, without 16 886 in 4.5 s — gains there move with the longest route,
    which marks no node dirty."""
    soft = soft_bounds(problem, opt)
    large = n_nodes is None or n_nodes > 4 * ACTIVE
    auto = ACTIVE if soft and large else 0
    if n_nodes is not None and n_nodes > LARGE_LS_NODES:
        auto = LARGE_ACTIVE
    active = auto if opt.active is None else opt.active
    sweep = (not soft) if opt.sweep is None else opt.sweep
    accept = (RECORD_DEVIATION if soft else 0.0) if opt.accept is None else opt.accept
    or3 = (not soft and active == 0 and not timed) if opt.or3 is None else opt.or3
    return ILSOptions(opt.ils_moves, opt.kick, opt.kick_cross, soft, active, sweep, accept, or3)


def route_width(problem: Problem, soft: bool = False) -> int:
    """Entries per route in the ILS's LS form: the largest size the bounds allow (targets),
    plus the depot copy (the ILS rounds it up by :func:`sine_jax.layout.bucket` with a
    bucketed layout). With soft bounds a route may hold a tenth more (at least 2), within
    what the other robots' lower bounds leave."""
    top = int(np.max(problem.bounds[1]))
    if soft:
        top = min(top + max(2, -(-top // 10)), int(_room(problem).min()))
    return top + int(problem.mode != "free")


def _per_run(f, batched: bool, *xs):
    """``f`` over the leading (batch) axis of ``xs``: ``vmap`` -ed, or, for a batch of one
    (every ``solve`` call), on its one run with the axis kept outside. Tracing the ``vmap``
    of the ILS costs about five times its plain trace (1.5 s against 0.3 s at 50 targets on
    a CPU), which every process pays again, persistent cache or not."""
    if batched:
        return jax.vmap(f)(*xs)
    return jax.tree.map(lambda x: x[None], f(*jax.tree.map(lambda x: x[0], xs)))


def _run_ls(ls, p, bound: bool):
    """The LS arrays of one run: with ``bound``, its range tightened to its ε (``p.eps``)."""
    if not bound:
        return ls
    return ls._replace(limit=jnp.broadcast_to(eps_limit(ls.limit, p.eps), ls.lo.shape))


@partial(jax.jit, static_argnames=("width", "route_width", "batched", "bound"))
def _ils_init_b(keys, tours, ls, params, width, route_width, batched=True, bound=False):
    def one(k, t, p):
        return ils_init(k, t, _run_ls(ls, p, bound), p.lam, width, route_width)

    return _per_run(one, batched, keys, tours, params)


@partial(jax.jit, static_argnames=("batched", "bound"))
def _ils_start_b(keys, routes, cnt, ls, params, batched=True, bound=False):
    def one(k, r, c, p):
        return ils_start(k, r, c, _run_ls(ls, p, bound), p.lam)

    return _per_run(one, batched, keys, routes, cnt, params)


@partial(jax.jit, static_argnames=("has_depot", "opt", "length", "batched", "bound"), donate_argnums=(0,))
def _ils_b(st, ls, params, n_steps, has_depot, opt, length, batched=True, bound=False):
    def one(s, p):
        return ils_chunk(s, _run_ls(ls, p, bound), p.lam, n_steps, has_depot, opt, length)

    return _per_run(one, batched, st, params)


def eps_bound(opt: PlusOptions, params) -> bool:
    """Whether the ILS keeps routes within each run's ``Params.eps`` (``opt.eps_bound``;
    automatic: where some run of the batch ``params`` has a finite one)."""
    if opt.eps_bound is not None:
        return bool(opt.eps_bound)
    return bool(np.isfinite(np.asarray(params.eps)).any())


def ils_route_width(prep: Prepared, opt: PlusOptions) -> int:
    """Entries per route of the ILS's LS form for ``prep`` under ``opt``."""
    soft = ils_options(prep.problem, opt, int(prep.arrays.ls.cand.shape[0])).soft
    return max(prep.cfg.width, prep.layout.rounded(route_width(prep.problem, soft)))


def warm_start(prep: Prepared, params, keys, routes: list, opt: PlusOptions):
    """The ILS's first state at given solutions (a warm start, e.g. the front's neighbours):
    ``routes`` one list of ``m`` host target routes per run of the batch ``params`` / ``keys``
    (any allocation within the problem's bounds). Its rounds then run as :func:`phases`' ILS
    phase under the same ``opt``."""
    L = ils_route_width(prep, opt)
    flat = [prep.layout.to_flat(r, L) for r in routes]
    r = _device.put(np.stack([f[0] for f in flat]))
    c = _device.put(np.stack([f[1] for f in flat]))
    bound = eps_bound(opt, params)
    return _ils_start_b(keys, r, c, prep.arrays.ls, params, batched=keys.shape[0] > 1, bound=bound)


@partial(jax.jit, static_argnames=("width", "route_width", "has_depot", "opt", "batched"))
def _pop_init_b(keys, tours, ls, params, width, route_width, has_depot, opt, batched=True):
    def one(k, t, p):
        r, c = flat_start(t, width, route_width)
        return pop_init(k, r, c, ls, p.lam, has_depot, opt)

    return _per_run(one, batched, keys, tours, params)


@partial(jax.jit, static_argnames=("has_depot", "opt", "n_targets", "length", "batched"), donate_argnums=(0,))
def _pop_b(st, ls, params, n_steps, has_depot, opt, n_targets, length, batched=True):
    def one(s, p):
        return pop_chunk(s, ls, p.lam, n_steps, has_depot, opt, n_targets, length)

    return _per_run(one, batched, st, params)


def pop_options(iopt: ILSOptions, opt: PlusOptions) -> PopOptions:
    """The population search's static options: its size from ``opt``, its education's scan
    (full or don't-look bits) and its first population's kicks as the ILS's."""
    return PopOptions(
        size=opt.pop_size,
        children=opt.children,
        moves=opt.ils_moves,
        active=iopt.active,
        sweep=iopt.sweep,
        kick=opt.kick,
        kick_cross=opt.kick_cross,
    )


def _best_routes(st) -> tuple[np.ndarray, np.ndarray]:
    """An ILS / HGS state's best solutions on the host: ``(routes (B, m, L), counts (B, m))``."""
    return to_host(st.best_routes), to_host(st.best_cnt)


def phases(prep: Prepared, params, keys, opt: PlusOptions, time_limit: float | None = None) -> list[Phase]:
    """The ILS phase after the colony (batched over ``params`` / ``keys``); with
    ``search="hgs"`` the population search instead (:func:`_pop_phase`).

    With ``time_limit`` and no ``ils_steps`` it is anytime: one round per chunk (so the run
    ends within about one round of the budget) until the budget is spent; its programs are
    compiled here, up front, so that compilation is not paid after the colony's share of the
    budget. Without a time limit it runs :func:`default_ils_steps` rounds, 10 per chunk."""
    prog = ils_program(prep, params, keys, opt, time_limit)
    if isinstance(prog, Phase):
        return [prog]
    return [ils_phase(prog, params)]


class ILSProgram(NamedTuple):
    """sine+'s ILS compiled for one batch shape: what :func:`ils_phase` runs, for any values
    of the batch's Params (the same shapes: no recompilation).

    Attributes:
      init: ``(keys, colony best tours, ls, params) -> state`` (compiled).
      chunk: ``(state, ls, params, n_steps) -> (state, history)`` (compiled).
      keys: the batch's ILS keys. ls: the LS arrays. steps: rounds (budget); length: rounds per
      chunk; routes: ``(snapshot, b) -> host routes`` (the snapshot of :func:`_best_routes`);
      compiled: seconds spent compiling, or None.
    """

    init: Any
    chunk: Any
    keys: Any
    ls: Any
    steps: int
    length: int
    routes: Any
    compiled: float | None


def ils_phase(prog: ILSProgram, params) -> Phase:
    """The ILS as a :class:`Phase` of the solver's loop, for the batch's ``params``."""
    n_steps = np.int32(prog.steps)

    def start(colony):
        return prog.init(prog.keys, colony.best_tours, prog.ls, params)

    def run(st):
        st, hs = prog.chunk(st, prog.ls, params, n_steps)
        return st, to_host(hs)

    return Phase(
        run=run,
        budget=prog.steps,
        length=prog.length,
        snapshot=_best_routes,
        routes=prog.routes,
        name="ils",
        start=start,
        history="ils_best",
        compiled=prog.compiled,
    )


def ils_program(prep: Prepared, params, keys, opt: PlusOptions, time_limit: float | None = None):
    """The compiled ILS of :func:`phases` (an :class:`ILSProgram`; with ``search="hgs"`` the
    population search's :class:`Phase`)."""
    ls, cfg = prep.arrays.ls, prep.cfg
    members = prep.layout.members.reshape(-1)
    depots = Problem.depot_list(prep.problem.depots)
    if opt.ils_steps is not None:
        steps = opt.ils_steps
    else:
        steps = UNBOUNDED if time_limit is not None else default_ils_steps(prep.problem)
    iopt = ils_options(prep.problem, opt, int(ls.cand.shape[0]), timed=steps == UNBOUNDED)
    length = 1 if time_limit is not None else max(1, min(10, steps))
    n_steps = np.int32(steps)
    rw = ils_route_width(prep, opt)
    bound = eps_bound(opt, params)
    ils_keys = jax.vmap(lambda k: jax.random.fold_in(k, 7919))(keys)
    batched = keys.shape[0] > 1  # a batch of one runs unbatched (_per_run)

    def routes(snap, b):
        r, c = snap[0][b], snap[1][b]
        out = []
        for k in range(prep.problem.n_robots):
            g = members[r[k, : c[k]]]
            out.append(g[~np.isin(g, depots)].astype(np.int64))
        return out

    if opt.search == "hgs":
        return _pop_phase(prep, params, ils_keys, iopt, opt, steps, length, batched, routes)
    init: Any = partial(_ils_init_b, width=cfg.width, route_width=rw, batched=batched, bound=bound)
    chunk: Any = partial(
        _ils_b, has_depot=cfg.has_depot, opt=iopt, length=length, batched=batched, bound=bound
    )
    compiled = None
    if len(jax.devices()) == 1:  # compile now (one device: no shardings to match)
        tc = time.perf_counter()
        tours = jax.ShapeDtypeStruct((keys.shape[0], cfg.n_robots, cfg.width), jnp.int32)
        st = jax.eval_shape(init, ils_keys, tours, ls, params)
        init = _ils_init_b.lower(
            ils_keys, tours, ls, params, width=cfg.width, route_width=rw, batched=batched, bound=bound
        ).compile()
        static = {
            "has_depot": cfg.has_depot,
            "opt": iopt,
            "length": length,
            "batched": batched,
            "bound": bound,
        }
        chunk = _exported.compiled(_ils_b, "ils_chunk", (st, ls, params, n_steps), static)
        compiled = time.perf_counter() - tc  # the run's compile_time counts it

    return ILSProgram(init, chunk, ils_keys, ls, steps, length, routes, compiled)


#: Split's ``(m, T + 1, band)`` float32 tables alive at once per child (costs and one pass's
#: values, roughly), and the most bytes they may take over the batch.
SPLIT_TABLES = 3
SPLIT_BYTES_MAX = 4 * 2**30


def _pop_phase(prep: Prepared, params, keys, iopt, opt: PlusOptions, steps, length, batched, routes) -> Phase:
    """The population search (``search="hgs"``) as the phase after the colony: ``steps``
    generations (or until the time limit), ``length`` per chunk."""
    ls, cfg = prep.arrays.ls, prep.cfg
    popt = pop_options(iopt, opt)
    rw = max(cfg.width, prep.layout.rounded(route_width(prep.problem, False)))
    T, m = prep.problem.n_targets, prep.problem.n_robots
    table = SPLIT_TABLES * 4 * popt.children * keys.shape[0] * m * (T + 1) * min(T, rw - int(cfg.has_depot))
    if table > SPLIT_BYTES_MAX:
        raise ValueError(
            f"search: 'hgs' needs about {table / 2**30:.1f} GiB for Split's tables here (children × runs "
            f"× robots × (targets + 1) × route width floats, {SPLIT_TABLES} of them); the most is "
            f"{SPLIT_BYTES_MAX / 2**30:.0f} GiB: use search='ils', fewer children or size bounds"
        )
    n_steps = np.int32(steps)
    init: Any = partial(
        _pop_init_b, width=cfg.width, route_width=rw, has_depot=cfg.has_depot, opt=popt, batched=batched
    )
    static = {
        "has_depot": cfg.has_depot,
        "opt": popt,
        "n_targets": T,
        "length": length,
        "batched": batched,
    }
    chunk: Any = partial(_pop_b, **static)
    compiled = None
    if len(jax.devices()) == 1:  # compile now (one device: no shardings to match)
        tc = time.perf_counter()
        tours = jax.ShapeDtypeStruct((keys.shape[0], cfg.n_robots, cfg.width), jnp.int32)
        st = jax.eval_shape(init, keys, tours, ls, params)
        init = init.func.lower(keys, tours, ls, params, **init.keywords).compile()
        chunk = _pop_b.lower(st, ls, params, n_steps, **static).compile()
        compiled = time.perf_counter() - tc

    def run(st):
        st, hs = chunk(st, ls, params, n_steps)
        return st, to_host(hs)

    return Phase(
        run=run,
        budget=steps,
        length=length,
        snapshot=_best_routes,
        routes=routes,
        name="hgs",
        start=lambda colony: init(keys, colony.best_tours, ls, params),
        history="pop_best",
        compiled=compiled,
    )


#: Largest problem whose default partition may be the cut of the Christofides tour: the cut
#: reads a dense n × n matrix and its dynamic program costs m · n · (hi − lo) steps (at 10 000
#: targets and 8 robots, 26 s; at 20 000, 133 s: measured 2026-12-17).
SPLIT_MAX_TARGETS = 5000


def choose_partition(problem: Problem, lams) -> str:
    """sine+'s default partition, from the problem and the run's λ values.

    ``"split"`` — the Christofides tour cut into the routes of least total — where the total
    dominates J (every λ at or above ``1 / (m + 1)``: ``λ·Σ ≈ λ·m·max`` outweighs
    ``(1 − λ)·max``) and the robots' sizes may differ (free cycles or one shared depot, bounds
    wider than one target). Balanced k-means otherwise: per-robot depots (a cut of one tour
    ignores where each robot starts), sizes fixed to ⌊n/m⌋..⌈n/m⌉ (the paper's setting: a cut
    has nothing to choose), min-max (its ILS balances the routes from the compact k-means
    parts better than from the cut — measured on lin318, m = 3, λ = 0, 60 s: k-means +0.55 %,
    split-max +2.45 % over LKH-3; benchmarks/RESULTS.md), or a λ sweep across the threshold.
    Measured at λ = 1, 30 s (bounds 1 … ⌈n/m⌉, shared depot, m = 4): lin318 split 50 645 vs
    k-means 52 213; rat99 1 736.5 vs 1 750.5. Robot speeds or a range: k-means (its sizes
    follow the speeds: :func:`~sine_jax.priors.partitions.balanced_sizes`). Above
    :data:`SPLIT_MAX_TARGETS` targets: k-means.
    """
    lo, hi = problem.bounds
    if problem.mode == "per_robot" or int((hi - lo).max()) <= 1:
        return "kmeans"
    if problem.n_targets > SPLIT_MAX_TARGETS:
        return "kmeans"  # the cut's dense matrix and its O(m·n·w) dynamic program do not scale
    if problem.speeds is not None or problem.max_length is not None:
        return "kmeans"  # the cut prices routes by length alone: k-means' sizes follow the speeds
    edge = 1.0 / (problem.n_robots + 1)
    return "split" if all(lam >= edge for lam in lams) else "kmeans"


@dataclass(frozen=True)
class PlusPipeline:
    """sine+ as one :class:`~sine_jax.algorithms.spec.Pipeline`: :class:`PlusOptions`
    (:func:`parse_options`), :func:`prepare_plus`, :func:`engine_for`, :func:`phases` (the
    ILS or HGS phase) and :func:`colony_share`."""

    options: type = PlusOptions

    def parse(self, opts: dict) -> PlusOptions:
        return parse_options(opts)

    def prepare(self, problem, n_ants, partition, candidates, *, seed, chunk) -> Prepared:
        return prepare_plus(problem, n_ants, partition, candidates, seed=seed, chunk=chunk)

    def engine(self, opt: PlusOptions) -> Spec:
        return engine_for(opt)

    def phases(self, prep, params, keys, opt: PlusOptions, time_limit: float | None) -> list[Phase]:
        return phases(prep, params, keys, opt, time_limit)

    def colony_share(self, problem, opt: PlusOptions) -> float:
        return colony_share(problem, opt)


SPEC = AlgorithmSpec(
    name="sine+",
    engine=_ENGINE,
    params=Params,
    defaults={"elite": 5.0},
    faithful="ours",
    partition=choose_partition,
    chunk=25,
    pipeline=PlusPipeline(),
    doc=(
        "sine+ (ours): SINE's ψ/κ backbone prior and Christofides seed on a partition chosen "
        "from the problem (the Christofides tour cut for least total where the total dominates J "
        "and sizes may differ, balanced k-means otherwise); colony with elitist deposit "
        "(elite·Q/L_bs) and intra-route LS on the "
        "iteration's best ants; then iterated local search over the whole team (2-opt, "
        "relocate, swap between robots) under J(λ) and the size bounds; each ILS round kicks with a "
        "double bridge, random relocations and a cross-exchange of segments between robots "
        "(the move that changes the allocation when lo = hi). Extra keywords: "
        + ", ".join(PlusOptions._fields)
        + "."
    ),
)
