"""sine+'s phases after the colony, compiled per batch shape: the iterated local search
(:class:`ILSProgram`, :func:`ils_program`, :func:`ils_phase`, :func:`warm_start`) or, with
``search="hgs"``, the population search."""

from __future__ import annotations

import time
from functools import partial
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from .. import _device, _exported
from ..layout import Prepared
from ..local_search.ils import ILSOptions, flat_start, ils_chunk, ils_init, ils_start
from ..local_search.population import PopOptions, pop_chunk, pop_init
from ..objectives import eps_limit
from ..problem.problem import Problem
from ..sharding import to_host
from .plus_options import PlusOptions, default_ils_steps, ils_options, route_width
from .spec import UNBOUNDED, Phase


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
    """The population search's static options: its size from ``opt``; its education's move
    cap and scan (full or don't-look bits) and its first population's kicks those of the ILS
    (``iopt``, :func:`~.plus_options.ils_options` of ``opt``)."""
    as_ils = {f: getattr(iopt, f) for f in ("moves", "active", "sweep", "kick", "kick_cross")}
    return PopOptions(size=opt.pop_size, children=opt.children, **as_ils)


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
    if ls.allowed is not None:
        raise ValueError(
            "requires: not supported by algorithm 'sine+' with search='hgs' yet (its crossover and "
            "Split ignore the skills); use search='ils', the default"
        )
    if ls.load is not None:
        raise ValueError(
            "demands: not supported by algorithm 'sine+' with search='hgs' yet (its crossover and "
            "Split ignore the capacities); use search='ils', the default"
        )
    if ls.optional is not None:
        raise ValueError(
            "required: optional targets are not supported by algorithm 'sine+' with search='hgs' yet "
            "(its crossover and Split visit every target); use search='ils', the default"
        )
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
