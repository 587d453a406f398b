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
from ..algorithms.config import AlgorithmConfig
from ..algorithms.spec import AlgorithmSpec, Phase
from ..colony.types import as_params
from ..layout import Prepared
from ..problem.problem import Problem
from ..search import colony as colony_driver
from ..search.spec import Spec
from . import loop
from . import stop as stops
from .result import Result, check_range, result_from_routes
from .warm import check_initial, initial_partition, warm_phases


# ------------------------------------------------------------------------------ parameters
def params_for(spec: AlgorithmSpec, overrides: dict):
    """The device Params of one run: ``spec``'s config (:attr:`AlgorithmSpec.config`) from
    ``overrides``, validated once as it is built (``ValueError`` naming the field and value,
    or a field the algorithm does not read and the algorithm), as its family's pytree."""
    return spec.config.from_kwargs(overrides).params()


def _is_list(v) -> bool:
    return isinstance(v, (list, tuple, np.ndarray))


def _configs(spec: AlgorithmSpec, config: AlgorithmConfig | None, params: dict) -> list[AlgorithmConfig]:
    """One config per combination of the values in ``params`` (a list: each value; the
    last keyword varying fastest), from ``config`` (or the algorithm's defaults); each is
    validated once, as it is built."""
    cls = spec.config
    if config is not None and type(config) is not cls:
        raise ValueError(f"config: a {type(config).__name__}, not {spec.name!r}'s {cls.__name__}")
    cls.check_names(params)
    names, values = list(params), []
    for k, v in params.items():
        v = list(v) if _is_list(v) else [v]
        if not v:
            raise ValueError(f"{k}: need at least one value, got an empty list")
        values.append(v)
    if config is not None and not names:
        return [config]
    make = cls if config is None else config.replace
    return [make(**dict(zip(names, c))) for c in itertools.product(*values)]


def _settings(spec: AlgorithmSpec, n_ants, partition, local_search, config, params: dict, lams=None):
    """The checked settings of a run: ``(n_ants, options, configs)`` — the algorithm's
    options value (sine+'s; ``None`` for the others) and one config per combination of the
    list-valued Params keywords (``lams`` first)."""
    n_ants = spec.check_run(n_ants, partition, local_search)
    params = dict(params)
    names = spec.options._fields if spec.options is not None else ()
    opt = spec.parse_options({k: params.pop(k) for k in list(params) if k in names}, local_search)
    if lams is not None:
        if "lam" in params:
            raise ValueError("lams: give the λ values as lams= or as lam=, not both")
        params = {"lam": list(lams), **params}
    return n_ants, opt, _configs(spec, config, params)


def check_settings(
    algorithm: str,
    n_ants: int = 50,
    partition=None,
    local_search=None,
    config: AlgorithmConfig | None = None,
    **params: Any,
) -> None:
    """Every check of a run's settings that needs no prior or device work: the algorithm,
    its config (each value of the Params keywords, scalars or lists), its options,
    ``n_ants`` and joint allocation. ``solve_batch`` makes the same checks once, as it
    builds the run's configs; a command that runs several algorithms calls this for each
    before the first solve."""
    _settings(_alg.get(algorithm), n_ants, partition, local_search, config, params)


def _prepared_for(
    spec: AlgorithmSpec, prepared, problem, n_ants, partition, candidates, seed, chunk, local_search
) -> Prepared:
    """``spec.prepare``: ``prepared``, or the algorithm's fresh preparation of ``problem``."""
    return spec.prepare(
        problem, n_ants, partition, candidates, seed=seed, chunk=chunk, local_search=local_search,
        prepared=prepared,
    )  # fmt: skip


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
    config: AlgorithmConfig | None = None,
    **params: Any,
) -> Result:
    """Solve ``problem`` with a registered algorithm.

    Args:
      problem: the :class:`~sine_jax.Problem`.
      algorithm: a name in :data:`sine_jax.ALGORITHMS` (default ``"sine+"``, the strongest;
        the paper's method is ``"sine"``).
      seed: run seed (``seed → key`` happens here, once). n_ants: ants per iteration.
        n_iters: iteration budget (``MaxIterations``).
      time_limit: wall seconds, checked between chunks (``MaxRuntime``). patience: stop after
        this many iterations without improvement, checked per chunk (``NoImprovement``).
      partition, candidates: see :func:`sine_jax.layout.prepare`; ``partition=None`` takes the
        algorithm's default (``"angle"`` for the paper's methods, ``"kmeans"`` for ``sine+``).
      partition_seed: seed of a randomised partition (k-means' start), not ``seed``: a run
        gives the same result alone and in any batch.
      chunk: iterations per compiled chunk (``None``: the algorithm's default, 50; sine+ 25).
        progress: a progress bar (default off). prepared: a :func:`~sine_jax.layout.prepare`
        result to reuse (skips the host priors).
      local_search: improve the iteration's best solutions and the best-so-far by local search
        under J(λ) every iteration (:mod:`sine_jax.local_search.hook`): ``True``, a number of
        solutions, or ``{"ants": 2, "moves": 100, "inter": ...}`` (:func:`~sine_jax.layout.ls_options`);
        any algorithm; moves between robots need ``partition="joint"``. Off by default.
      config: the algorithm's frozen, validated config
        (``sj.ALGORITHMS[algorithm].config(rho=0.3)``); ``**params`` change its fields.
      **params: any field of the algorithm's config (``spec.config._fields``: ``lam``,
        ``alpha``, ``kappa`` … — only those it reads; another is a ``ValueError`` naming it),
        and sine+'s options (``ils_steps`` …).
      stop: a stopping criterion instead of ``n_iters`` / ``time_limit`` / ``patience``:
        ``sj.MaxIterations(n)``, ``sj.MaxRuntime(seconds)``, ``sj.NoImprovement(n)`` or any
        ``|`` of them (:mod:`sine_jax.solver.stop`; the budget: its least ``MaxIterations``).
      initial: ``m`` routes to start from (sine+ with ``search="ils"``): its ILS starts there,
        no colony (``n_iters``: its rounds); :func:`sine_jax.replan` uses it.
    Returns:
      a :class:`Result`.
    """
    seed = check_seed("seed", seed)
    spec = _alg.get(algorithm)
    for k, v in params.items():
        if k in spec.config._fields and _is_list(v):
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
        config=config,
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
    config: AlgorithmConfig | None = None,
    **params: Any,
) -> list[Result]:
    """Many runs in one compiled, ``vmap``-ed call: the grid seeds × lams × (any Params field
    given as a list). Returns one :class:`Result` per combination, seeds varying slowest.

    Each run equals ``solve(problem, algorithm, seed=s, lam=l, …)`` with the same settings.
    With several devices (``jax.devices()``) the batch axis is sharded over them (``shard``),
    with results identical to one device. ``patience`` (``NoImprovement``) stops once every
    run stalled; ``stop``, ``config`` and ``initial`` (every run starts from the same
    routes) as in :func:`solve` (keywords and ``lams`` given as lists sweep the config's
    fields).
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
    n_ants, opt, configs = _settings(spec, n_ants, partition, local_search, config, params, lams)
    if initial is not None:
        initial = check_initial(spec, opt, problem if prepared is None else prepared.problem, initial)
    if partition is None and initial is not None and prepared is None:
        partition = initial_partition(problem, initial)
    elif partition is None:
        partition = spec.default_partition(problem, [c.lam for c in configs])
    chunk = default_chunk(spec, problem, n_ants) if chunk is None else chunk
    run_seeds = [s for s in seeds for _ in configs]
    plist = [c.params() for _ in seeds for c in configs]  # the device pytrees, not checked again
    with _stop.handling():
        tp = time.perf_counter()
        prep = _stop.call(
            _prepared_for, spec, prepared, problem, n_ants, partition, candidates, partition_seed, chunk,
            local_search,
        )  # fmt: skip
        prepare_time = time.perf_counter() - tp
        out = _run_batch(spec, prep, run_seeds, plist, opt, crit, t0, progress, shard, initial)
    return _results(prep, spec, run_seeds, plist, out, time.perf_counter() - t0, prepare_time)


def _run_batch(
    spec: AlgorithmSpec, prep, seeds, plist, opt, crit: stops.Criterion, t0, progress, shard, initial=None
):
    """The batch's device arrays, the algorithm's phases (compiled through
    :func:`sine_jax._stop.call`) and the loop over them until ``crit`` holds (from
    ``initial``: sine+'s ILS alone, :mod:`.warm`)."""
    n_iters, time_limit = stops.iterations(crit), stops.runtime(crit)
    espec = spec.engine_for(opt)
    cfg, arrays = replace(prep.cfg, lockstep=True), prep.arrays
    # Pad the batch to a multiple of the device count and shard it (one device: unchanged).
    n_pad = sharding.padded_size(len(seeds)) - len(seeds) if shard else 0
    plist_p = plist + [plist[-1]] * n_pad
    seeds_p = [int(s) for s in seeds] + [int(seeds[-1])] * n_pad
    pj = jax.tree.map(
        lambda *xs: _device.put(np.array(xs, dtype=np.float32)), *[as_params(p) for p in plist_p]
    )
    keys = seed_keys(seeds_p)
    pj, keys = sharding.put_batched((pj, keys), enabled=shard)
    arrays = sharding.put_replicated(arrays, enabled=shard)
    n_j = np.int32(n_iters)
    desc = spec.name if len(seeds) == 1 else f"{spec.name} ×{len(seeds)}"
    if initial is not None:
        prep_b = replace(prep, arrays=arrays)
        phases, states, tc = warm_phases(prep_b, pj, keys, opt, time_limit, initial, len(plist_p))
        return loop.run(phases, states, t0=t0, stop=crit, progress=progress, desc=desc, compile_time=tc)

    def run(states):
        states, h = _chunk_batch(states, arrays, pj, n_j, cfg, espec)
        return states, np.stack([sharding.to_host(x) for x in h], axis=-1)  # (B, chunk, 3)

    more = _stop.call(spec.phases, replace(prep, arrays=arrays), pj, keys, opt, time_limit)
    share = spec.colony_share(prep.problem, opt) if more else 1.0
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
