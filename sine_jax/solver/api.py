"""``solve`` and ``solve_batch``: prepare a problem, build the run's phases, run the one loop.

``solve_batch`` runs many seeds × parameter values in one compiled, ``vmap``-ed call (sharded
over ``jax.devices()``); ``solve`` is a batch of one (one seed, one value of each parameter,
on one device): one code path, one set of compiled programs. Both hand their phases to
:func:`sine_jax.solver.loop.run` (stopping on a criterion of :mod:`sine_jax.solver.stop` —
iterations, wall time, no improvement — or Ctrl-C, checked on the host between chunks) and
re-evaluate the answer on the host.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Sequence
from dataclasses import replace
from functools import partial
from typing import Any

import jax
import numpy as np

from .. import _device, _stop, sharding
from .. import algorithms as _alg
from ..algorithms.spec import AlgorithmSpec, Phase
from ..colony.types import as_params
from ..layout import Prepared, check_int, ls_options, prepare, with_local_search
from ..problem.constraints import refuse_unsupported
from ..problem.problem import Problem
from ..search import colony as colony_driver
from ..search.spec import Spec
from . import loop
from . import stop as stops
from .result import Result, check_range, result_from_routes
from .warm import check_initial, initial_partition, warm_phases


# ------------------------------------------------------------------------------ parameters
def params_for(spec: AlgorithmSpec, overrides: dict):
    """The run's Params (``spec``'s family, its defaults, then ``overrides``), every field
    validated by the family's own ranges (``checked``: ``ValueError`` naming the field and
    value)."""
    cls = spec.params
    for k in overrides:
        if k not in cls._fields:
            raise ValueError(
                f"params: unknown parameter {k!r} for {spec.name!r}; known: {', '.join(cls._fields)}"
            )
    return cls(**{**spec.defaults, **overrides}).checked()


def _prepared_for(
    spec: AlgorithmSpec, prepared, problem, n_ants, partition, candidates, seed, chunk, local_search
):
    """``prepared``, or a fresh preparation for ``spec``; with the ``local_search`` option
    attached for the one-phase algorithms; refuses joint allocation where ``spec`` cannot
    build through the shared construction (:func:`sine_jax.colony.construct.construct`) and
    refuses the fleet's constraints ``spec`` cannot search under (``refuse_unsupported``)."""
    refuse_unsupported(problem if prepared is None else prepared.problem, spec.name)
    if spec.pipeline is not None:
        if prepared is not None and prepared.arrays.ls is None:
            raise ValueError(f"prepared: {spec.name!r} needs its own preparation (sine_plus.prepare_plus)")
        return prepared or spec.pipeline.prepare(
            problem, n_ants, partition, candidates, seed=seed, chunk=chunk
        )
    sparse_ok = spec.kind == "colony" and colony_driver.supports_sparse(spec.engine)
    if prepared is not None and prepared.cfg.sparse and not sparse_ok:
        raise ValueError(
            f"prepared: built with the sparse layout, which {spec.name!r} cannot run (its update "
            f"reads the dense pheromone); use prepare(..., sparse=False)"
        )
    prep = prepared or prepare(
        problem,
        n_ants,
        partition,
        candidates,
        seed=seed,
        chunk=chunk,
        greedy=spec.greedy,
        sparse="auto" if sparse_ok else False,
    )
    if prep.cfg.joint:
        _check_joint(spec)
    return with_local_search(prep, ls_options(local_search))


def _default_partition(spec: AlgorithmSpec, problem: Problem, lams: Sequence[float]) -> str:
    """The algorithm's default partition — a fixed method, or chosen from the problem and the
    run's λ values (sine+) — or k-means where it needs coordinates the instance does not have
    (explicit weights: the angle partition is undefined there)."""
    method = spec.partition(problem, lams) if callable(spec.partition) else spec.partition
    if method == "angle" and problem.instance.coords is None:
        return "kmeans"
    return method


def _lams(spec: AlgorithmSpec, params: dict, lams: Sequence[float] | None = None) -> list[float]:
    """The λ values a run will use: ``lams``, else ``params["lam"]`` (a value or a list), else
    the family's default."""
    if lams is not None:
        return [float(v) for v in lams]
    lam = params.get("lam", spec.params(**spec.defaults).lam)
    return [float(v) for v in np.atleast_1d(np.asarray(lam, dtype=np.float64))]


def _check_joint(spec: AlgorithmSpec) -> None:
    if not spec.joint:
        raise ValueError(
            f"partition: 'joint' is not supported by {spec.name!r} (its own construction "
            f"or population search assumes a fixed split); use a partition method"
        )


def check_settings(
    algorithm: str, n_ants: int = 50, partition=None, local_search=None, **params: Any
) -> None:
    """Every check of a run's settings that needs no prior or device work: the algorithm,
    its Params (scalars or lists: each value), its options, ``n_ants`` and joint allocation.
    ``solve`` and ``solve_batch`` call it first; a command that runs several algorithms calls
    it for each before the first solve."""
    spec = _alg.get(algorithm)
    n_ants = check_int("n_ants", n_ants)
    lo, mult = spec.ants
    if n_ants < lo or n_ants % mult:
        extra = f" and a multiple of {mult}" if mult > 1 else ""
        raise ValueError(f"n_ants: {spec.name!r} needs at least {lo} ants{extra}, got {n_ants}")
    if isinstance(partition, str) and partition == "joint":
        _check_joint(spec)
    params = dict(params)
    _options(spec, params, local_search)
    if spec.pipeline is None:
        ls_options(local_search)
    lists = {k: list(v) for k, v in params.items() if isinstance(v, (list, tuple, np.ndarray))}
    for k, v in lists.items():
        if not v:
            raise ValueError(f"{k}: need at least one value, got an empty list")
    first = {k: (lists[k][0] if k in lists else v) for k, v in params.items()}
    params_for(spec, first)
    for k, v in lists.items():
        for x in v[1:]:
            params_for(spec, {**first, k: x})


def _options(spec: AlgorithmSpec, params: dict, local_search):
    """Pop ``spec``'s pipeline options (sine+'s) out of ``params``; the ``local_search``
    option maps onto them (sine+'s per-iteration LS; its ILS always moves between robots)."""
    if spec.pipeline is None:
        return None
    opts = {k: params.pop(k) for k in list(params) if k in spec.pipeline.options._fields}
    ls = ls_options(local_search)
    if ls is not None:
        opts = {"n_ls": ls["ants"], "ls_moves": ls["moves"], **opts}
    return spec.pipeline.parse(opts)


# ------------------------------------------------------------------------------ compiled pieces
def driver(spec: Spec):
    """The search driver of an engine spec: the colony driver (:mod:`sine_jax.search.colony`),
    or ``spec.driver`` (GA, SA), anything with ``init_state``, ``iteration`` and ``run_chunk``
    of the colony driver's signatures."""
    return colony_driver if spec.driver is None else spec.driver


@partial(jax.jit, static_argnames=("cfg", "spec"))
def _init_batch(keys, arrays, params, cfg, spec):
    return jax.vmap(lambda k, p: driver(spec).init_state(k, arrays, p, cfg, spec))(keys, params)


@partial(jax.jit, static_argnames=("cfg", "spec"), donate_argnums=(0,))
def _chunk_batch(states, arrays, params, n_iters, cfg, spec):
    return jax.vmap(lambda s, p: driver(spec).run_chunk(s, arrays, p, n_iters, cfg, spec))(states, params)


def _colony_phase(prep: Prepared, name: str, run, n_iters: int, time_share: float) -> Phase:
    """The first phase of every algorithm: the engine's (or GA / SA's) chunks over the batch of
    runs (one run for ``solve``)."""
    return Phase(
        run=run,
        budget=n_iters,
        length=prep.cfg.chunk,
        snapshot=lambda st: sharding.to_host(st.best_tours),
        routes=lambda tours, b: prep.layout.to_routes(tours[b]),
        name=name,
        time_share=time_share,
    )


#: The iteration budget of :func:`solve` / :func:`solve_batch` (and ``sine-jax --iters``).
DEFAULT_N_ITERS = stops.DEFAULT_N_ITERS
#: Seeds are any integer in [0, SEED_LIMIT): both 32-bit halves go into the key, so no two alias.
SEED_LIMIT = 2**63


def check_seed(name: str, v) -> int:
    """A run seed: an integer in ``[0, 2⁶³)`` (``ValueError`` naming ``name`` otherwise)."""
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 0 <= int(v) < SEED_LIMIT:
        raise ValueError(f"{name}: must be an integer in [0, 2**63), got {v!r}")
    return int(v)


def seed_keys(seeds: Sequence[int]) -> jax.Array:
    """``(B,)`` PRNG keys, one per seed: key data ``[seed >> 32, seed & 0xFFFFFFFF]``, which is
    ``jax.random.key(seed)`` for seeds below 2³² and distinct for every seed below 2⁶³."""
    words = np.array([[s >> 32, s & 0xFFFFFFFF] for s in seeds], dtype=np.uint32)
    return jax.random.wrap_key_data(_device.put(words))


#: Ant-steps (ants × targets per iteration) a compiled chunk of colony iterations aims at: the
#: algorithm's chunk where iterations are small, fewer iterations per chunk where they are
#: not, so that the time limit (checked between chunks) is kept on large problems too. At
#: 100 000 targets and 50 ants one iteration is a chunk; up to 4 000 targets nothing changes.
CHUNK_ANT_STEPS = 5_000_000


def default_chunk(spec: AlgorithmSpec, problem: Problem, n_ants: int) -> int:
    """Iterations per compiled chunk when ``chunk`` is not given: the algorithm's
    (``spec.chunk``), at most :data:`CHUNK_ANT_STEPS` ant-steps, at least one."""
    if isinstance(n_ants, bool) or not isinstance(n_ants, (int, np.integer)):
        return spec.chunk  # not a count: refused where n_ants is checked
    per = max(1, int(n_ants) * problem.n_targets)
    return int(max(1, min(spec.chunk, CHUNK_ANT_STEPS // per)))


# ------------------------------------------------------------------------------ solve
def solve(
    problem: Problem,
    algorithm: str = "sine+",
    seed: int = 0,
    n_ants: int = 50,
    n_iters: int = DEFAULT_N_ITERS,
    time_limit: float | None = None,
    patience: int | None = None,
    partition: str | np.ndarray | None = None,
    partition_seed: int = 0,
    candidates: int | str = "auto",
    chunk: int | None = None,
    progress: bool | None = None,
    prepared: Prepared | None = None,
    local_search: bool | int | dict | None = None,
    stop: stops.Criterion | None = None,
    initial: Sequence | None = None,
    **params: Any,
) -> Result:
    """Solve ``problem`` with a registered algorithm.

    Args:
      problem: the :class:`~sine_jax.Problem`.
      algorithm: a name in :data:`sine_jax.ALGORITHMS` (default ``"sine+"``, the strongest;
        the paper's method is ``"sine"``).
      seed: run seed (``seed → key`` happens here, once).
      n_ants: ants per iteration. n_iters: iteration budget (``MaxIterations(n_iters)``).
      time_limit: wall seconds; checked between chunks of ``chunk`` iterations
        (``MaxRuntime(time_limit)``).
      patience: stop after this many iterations without improvement (checked per chunk;
        ``NoImprovement(patience)``).
      partition, candidates: see :func:`sine_jax.layout.prepare`; ``partition=None`` takes the
        algorithm's default (``"angle"`` for the paper's methods, ``"kmeans"`` for ``sine+``).
      partition_seed: seed of a randomised partition (k-means' start); separate from ``seed``
        so that a run gives the same result alone and in any batch.
      chunk: iterations per compiled chunk (``None``: the algorithm's default, 50; sine+ 25).
      progress: show a progress bar (default off).
      prepared: reuse a :func:`sine_jax.layout.prepare` result (skips the host priors).
      local_search: improve the iteration's best solutions and the best-so-far by local search
        under J(λ) every iteration (:mod:`sine_jax.local_search.hook`): ``True``, a number of
        solutions, or ``{"ants": 2, "moves": 100, "inter": ...}`` (see
        :func:`sine_jax.layout.ls_options`). Works with every registered algorithm; moves
        between robots need ``partition="joint"``. Off by default (the paper's methods have none).
      **params: any field of the algorithm's Params (``lam``, ``alpha``, ``kappa`` …), and
        sine+'s options (``ils_steps`` …).
      stop: a stopping criterion instead of ``n_iters`` / ``time_limit`` / ``patience``:
        ``sj.MaxIterations(n)``, ``sj.MaxRuntime(seconds)``, ``sj.NoImprovement(n)`` or any
        ``|`` of them (:mod:`sine_jax.solver.stop`); the iteration budget is its least
        ``MaxIterations``, else :data:`DEFAULT_N_ITERS`.
      initial: a solution to start from (``m`` routes; sine+ with ``search="ils"`` only): its
        iterated local search starts there, the colony skipped (``Result.n_iters``: its
        rounds; ``partition=None``: the routes' allocation). :func:`sine_jax.replan` uses it.
    Returns:
      a :class:`Result`.
    """
    seed = check_seed("seed", seed)
    spec = _alg.get(algorithm)
    for k, v in params.items():
        if k in spec.params._fields and isinstance(v, (list, tuple, np.ndarray)):
            raise ValueError(f"{k}: solve takes one value, got {v!r} (solve_batch runs a list)")
    return solve_batch(
        problem,
        algorithm,
        seeds=[seed],
        n_ants=n_ants,
        n_iters=n_iters,
        time_limit=time_limit,
        patience=patience,
        partition=partition,
        partition_seed=partition_seed,
        candidates=candidates,
        chunk=chunk,
        progress=progress,
        prepared=prepared,
        shard=False,
        local_search=local_search,
        stop=stop,
        initial=initial,
        **params,
    )[0]


def _results(
    prep: Prepared,
    spec: AlgorithmSpec,
    seeds,
    plist,
    out: loop.Outcome,
    runtime: float,
    prepare_time: float = 0.0,
) -> list[Result]:
    """One :class:`Result` per run from the loop's outcome: the latest answer, the run's
    best-so-far record (:meth:`loop.Outcome.record`), the first phase's other columns
    (``mean``, ``iter_best``) and each later phase's own history under its key."""
    assert out.answer is not None, "the loop returns only with an answer"
    ph, snap = out.answer
    # the first phase's (B, T, 3) columns; a warm start's first phase is the ILS (its own key)
    H = out.history[0] if out.phases and out.phases[0].history == "best" else None
    results = []
    for b, (seed, p) in enumerate(zip(seeds, plist)):
        h = H[b] if H is not None else np.zeros((0, 3))
        res = result_from_routes(
            prep.problem,
            spec,
            seed,
            p,
            ph.routes(snap, b),
            out.record(b),
            h,
            out.done[0] if out.done else 0,
            out.reason,
            runtime,
            out.compile_time,
            prepare_time,
        )
        for phn, hn in zip(out.phases, out.history):
            if hn is not None and phn.history != "best":
                res.history[phn.history] = hn[b]
        if out.signal is not None:
            res.extra["signal"] = out.signal
        results.append(res)
    return check_range(prep.problem, results)


def solve_batch(
    problem: Problem,
    algorithm: str = "sine+",
    seeds: Sequence[int] = (0,),
    lams: Sequence[float] | None = None,
    n_ants: int = 50,
    n_iters: int = DEFAULT_N_ITERS,
    time_limit: float | None = None,
    patience: int | None = None,
    partition: str | np.ndarray | None = None,
    partition_seed: int = 0,
    candidates: int | str = "auto",
    chunk: int | None = None,
    progress: bool | None = None,
    prepared: Prepared | None = None,
    shard: bool = True,
    local_search: bool | int | dict | None = None,
    stop: stops.Criterion | None = None,
    initial: Sequence | None = None,
    **params: Any,
) -> list[Result]:
    """Many runs in one compiled, ``vmap``-ed call: the grid seeds × lams × (any Params field
    given as a list). Returns one :class:`Result` per combination, seeds varying slowest.

    Each run equals ``solve(problem, algorithm, seed=s, lam=l, …)`` with the same settings.
    With several devices (``jax.devices()``) the batch axis is sharded over them (``shard``),
    with results identical to one device. ``patience`` (``NoImprovement``) stops once every
    run stalled; ``stop`` and ``initial`` (every run starts from the same routes) as in
    :func:`solve`.
    Changing parameter values does not recompile; the partition is shared (computed with
    ``partition_seed``, never with a run seed, so a run does not depend on its batch).
    """
    t0 = time.perf_counter()
    spec = _alg.get(algorithm)
    seeds = [check_seed("seeds", s) for s in seeds]
    if not seeds:
        raise ValueError("seeds: need at least one seed")
    partition_seed = check_seed("partition_seed", partition_seed)
    crit = stops.from_arguments(n_iters, time_limit, patience, stop)
    grid = {"lam": list(lams)} if lams is not None else {}
    check_settings(algorithm, n_ants, partition, local_search, **grid, **params)
    params = dict(params)
    opt = _options(spec, params, local_search)
    if initial is not None:
        initial = check_initial(spec, opt, problem if prepared is None else prepared.problem, initial)
    if partition is None and initial is not None and prepared is None:
        partition = initial_partition(problem, initial)
    elif partition is None:
        partition = _default_partition(spec, problem, _lams(spec, params, lams))
    chunk = default_chunk(spec, problem, n_ants) if chunk is None else chunk
    grid_names, grid_vals = [], []
    if lams is not None:
        grid_names.append("lam")
        grid_vals.append(list(lams))
    scalars = {}
    for k, v in params.items():
        if isinstance(v, (list, tuple, np.ndarray)):
            grid_names.append(k)
            grid_vals.append(list(v))
        else:
            scalars[k] = v
    combos = list(itertools.product(seeds, *grid_vals))
    plist = [params_for(spec, {**scalars, **dict(zip(grid_names, c[1:]))}) for c in combos]
    ls_opt = None if opt is not None else local_search
    with _stop.handling():
        tp = time.perf_counter()
        prep = _stop.call(
            _prepared_for, spec, prepared, problem, n_ants, partition, candidates, partition_seed, chunk,
            ls_opt,
        )  # fmt: skip
        prepare_time = time.perf_counter() - tp
        out = _run_batch(spec, prep, combos, plist, opt, crit, t0, progress, shard, initial)
    return _results(prep, spec, [c[0] for c in combos], plist, out, time.perf_counter() - t0, prepare_time)


def _run_batch(spec, prep, combos, plist, opt, crit: stops.Criterion, t0, progress, shard, initial=None):
    """The batch's device arrays, its phases (compiled through :func:`sine_jax._stop.call`)
    and the loop over them until ``crit`` holds (from ``initial``: sine+'s ILS alone,
    :mod:`.warm`)."""
    n_iters, time_limit = stops.iterations(crit), stops.runtime(crit)
    pipe = spec.pipeline
    espec = spec.engine if pipe is None else pipe.engine(opt)
    cfg, arrays = replace(prep.cfg, lockstep=True), prep.arrays
    # Pad the batch to a multiple of the device count and shard it (one device: unchanged).
    n_pad = sharding.padded_size(len(combos)) - len(combos) if shard else 0
    plist_p = plist + [plist[-1]] * n_pad
    seeds_p = [int(c[0]) for c in combos] + [int(combos[-1][0])] * n_pad
    pj = jax.tree.map(
        lambda *xs: _device.put(np.array(xs, dtype=np.float32)), *[as_params(p) for p in plist_p]
    )
    keys = seed_keys(seeds_p)
    pj, keys = sharding.put_batched((pj, keys), enabled=shard)
    arrays = sharding.put_replicated(arrays, enabled=shard)
    n_j = np.int32(n_iters)
    desc = spec.name if len(combos) == 1 else f"{spec.name} ×{len(combos)}"
    if initial is not None:
        prep_b = replace(prep, arrays=arrays)
        phases, states, tc = warm_phases(prep_b, pj, keys, opt, time_limit, initial, len(plist_p))
        return loop.run(phases, states, t0=t0, stop=crit, progress=progress, desc=desc, compile_time=tc)

    def run(states):
        states, h = _chunk_batch(states, arrays, pj, n_j, cfg, espec)
        return states, np.stack([sharding.to_host(x) for x in h], axis=-1)  # (B, chunk, 3)

    more = (
        []
        if pipe is None
        else _stop.call(pipe.phases, replace(prep, arrays=arrays), pj, keys, opt, time_limit)
    )
    share = pipe.colony_share(prep.problem, opt) if pipe is not None and more else 1.0
    phases = [_colony_phase(prep, spec.kind, run, n_iters, share), *more]
    tc = time.perf_counter()
    states = _stop.call(_init_batch, keys, arrays, pj, cfg, espec)  # its first call compiles (counted)
    return loop.run(
        phases,
        states,
        t0=t0,
        stop=crit,
        progress=progress,
        desc=desc,
        compile_time=time.perf_counter() - tc,
    )
