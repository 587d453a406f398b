"""HOST driver: prepare a problem, run compiled chunks of iterations, stop, report.

``solve`` runs one colony; ``solve_batch`` runs many seeds × parameter values in one
compiled, ``vmap``-ed call. Stopping criteria (iterations, wall time, no improvement) are
checked on the host between chunks, so a run can be interrupted (Ctrl-C) and still return
the best solution found so far.
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass, field, replace
from functools import partial
from typing import Any, Sequence

import jax
import jax.numpy as jnp
import numpy as np

from . import algorithms as _alg
from . import sharding
from .colony import engine
from .colony.prepare import Layout, build_arrays, build_joint_layout, build_layout
from .colony.types import ColonyConfig, Params, ProblemArrays, as_params
from .interrupt import alive, deferred_interrupt
from .objectives import Evaluation, check_lam_mu, evaluate
from .problem.problem import Problem

#: Candidate lists are switched on automatically when a robot block is wider than this
#: (measured: see benchmarks/RESULTS.md, "construction modes").
AUTO_CAND_WIDTH = 128
DEFAULT_CAND = 20


@dataclass
class Result:
    """Outcome of one run.

    Attributes:
      routes: ``m`` int arrays of targets (depots excluded).
      lengths: ``(m,)`` float64 route lengths (re-evaluated on the host in float64).
      total, max, objective: scores of ``routes`` under the run's ``λ, μ``.
      history: ``{"best": (T,), "mean": (T,), "iter_best": (T,)}`` objective per iteration.
      runtime: wall seconds (compilation included; see ``compile_time``).
      n_iters: iterations run; stop_reason: ``"n_iters" | "time_limit" | "patience" |
        "interrupted"``.
    """

    routes: list
    lengths: np.ndarray
    total: float
    max: float
    objective: float
    history: dict
    runtime: float
    algorithm: str
    seed: int
    params: dict
    n_iters: int
    stop_reason: str = "n_iters"
    compile_time: float = 0.0
    evaluation: Evaluation | None = None
    extra: dict = field(default_factory=dict)

    def summary(self) -> str:
        return (
            f"{self.algorithm} seed={self.seed}: total={self.total:.2f} max={self.max:.2f} "
            f"J={self.objective:.2f} ({self.n_iters} it, {self.runtime:.1f}s, {self.stop_reason})"
        )


# ------------------------------------------------------------------------------ preparation
@dataclass(frozen=True)
class Prepared:
    """A problem made ready for the device: layout, arrays, static config."""

    problem: Problem
    layout: Layout
    arrays: ProblemArrays
    cfg: ColonyConfig
    priors: dict


def _check_int(name: str, v, lo: int = 1) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
        raise ValueError(f"{name}: must be an integer >= {lo}, got {v!r}")
    return int(v)


def prepare(
    problem: Problem,
    n_ants: int = 50,
    partition: str | np.ndarray = "angle",
    candidates: int | str = "auto",
    seed: int = 0,
    chunk: int = 50,
    greedy: bool = False,
) -> Prepared:
    """Compute the host priors and build the device arrays.

    Args:
      problem: the problem.
      n_ants: ants per iteration.
      partition: ``"angle"``, ``"kmeans"``, ``"mst"`` (see :func:`sine_jax.priors.partition`),
        an explicit ``(n,)`` label array (``-1`` on depots), or ``"joint"``: no fixed split,
        the ants allocate targets while they build (:mod:`sine_jax.colony.construct_joint`).
      candidates: candidate-list length ``K`` (0 = dense), or ``"auto"``: ``K = 20`` when a
        robot block is wider than :data:`AUTO_CAND_WIDTH`.
      seed: partition seed (k-means initialisation).
      chunk: iterations per compiled scan chunk.
      greedy: compile in the greedy choice (``Params.q0``).
    """
    from . import priors

    n_ants = _check_int("n_ants", n_ants)
    chunk = _check_int("chunk", chunk)
    mst = priors.mst(problem)
    ch = priors.christofides(problem)
    joint = isinstance(partition, str) and partition == "joint"
    if joint:
        if problem.mode == "free" and problem.n_targets < problem.n_robots:
            raise ValueError(
                f"partition: 'joint' with free cycles needs at least one target per robot, "
                f"got {problem.n_targets} targets for {problem.n_robots} robots"
            )
        labels = None
        layout = build_joint_layout(problem, order=ch.tour)
    else:
        if isinstance(partition, str):
            labels = priors.partition(problem, method=partition, seed=seed)
        else:
            labels = np.asarray(partition)
            if labels.shape != (problem.n,):
                raise ValueError(f"partition: expected {problem.n} labels, got shape {labels.shape}")
        _check_labels(problem, labels)
        layout = build_layout(problem, labels, order=ch.tour)
    if candidates == "auto":
        n_cand = DEFAULT_CAND if layout.width > AUTO_CAND_WIDTH else 0
    else:
        n_cand = _check_int("candidates", candidates, lo=0)
    arrays = build_arrays(problem, layout, mst.edges, n_cand)
    cfg = ColonyConfig(
        n_ants=n_ants,
        n_robots=problem.n_robots,
        width=layout.width,
        has_depot=layout.has_depot,
        n_cand=min(n_cand, int(arrays.cand.shape[-1])) if n_cand > 0 else 0,
        chunk=chunk,
        greedy=greedy,
        joint=joint,
    )
    return Prepared(problem, layout, arrays, cfg, {"mst": mst, "christofides": ch, "labels": labels})


def _prepared_for(
    spec: _alg.AlgorithmSpec, prepared, problem, n_ants, partition, candidates, seed, chunk, local_search=None
) -> Prepared:
    """``prepared``, or a fresh :func:`prepare` for ``spec``, with the ``local_search`` option
    attached; refuses joint allocation where ``spec`` cannot build through the shared
    construction (:func:`sine_jax.colony.construct`)."""
    from .colony.construct_acs import construct_acs

    prep = prepared or prepare(
        problem, n_ants, partition, candidates, seed=seed, chunk=chunk, greedy=spec.greedy
    )
    if prep.cfg.joint and (spec.kind != "colony" or spec.construct is construct_acs):
        raise ValueError(
            f"partition: 'joint' is not supported by {spec.name!r} (its own construction "
            f"or population search assumes a fixed split); use a partition method"
        )
    return with_local_search(prep, ls_options(local_search))


#: ``local_search=True``: the iteration's 2 best solutions (and the best-so-far), ≤ 100 moves each.
LS_DEFAULTS = {"ants": 2, "moves": 100}


def ls_options(local_search) -> dict | None:
    """Parse ``local_search=``: ``None`` / ``False`` (off), ``True`` (:data:`LS_DEFAULTS`), an
    int (that many iteration-best solutions), or a dict with ``ants``, ``moves`` and ``inter``
    (moves between robots; default: on with joint allocation, which it needs)."""
    if local_search is None or local_search is False:
        return None
    if local_search is True:
        return dict(LS_DEFAULTS)
    if isinstance(local_search, (int, np.integer)):
        return {**LS_DEFAULTS, "ants": _check_int("local_search", local_search)}
    if isinstance(local_search, dict):
        unknown = set(local_search) - {"ants", "moves", "inter"}
        if unknown:
            raise ValueError(f"local_search: unknown key(s) {sorted(unknown)}; known: ants, moves, inter")
        out = dict(LS_DEFAULTS)
        for k in ("ants", "moves"):
            if k in local_search:
                out[k] = _check_int(f"local_search.{k}", local_search[k])
        if "inter" in local_search:
            if not isinstance(local_search["inter"], (bool, np.bool_)):
                raise ValueError(f"local_search.inter: must be a bool, got {local_search['inter']!r}")
            out["inter"] = bool(local_search["inter"])
        return out
    raise ValueError(
        f"local_search: expected None, a bool, an int (solutions per iteration) or a dict "
        f"with ants / moves / inter, got {local_search!r}"
    )


def with_local_search(prep: Prepared, opts: dict | None) -> Prepared:
    """``prep`` with the local-search switches in its config and, when on, the LS arrays
    (:func:`sine_jax.local_search.form.build_colony_ls`) in its device arrays."""
    if opts is None:
        if prep.cfg.ls_ants == 0:
            return prep
        return replace(prep, cfg=replace(prep.cfg, ls_ants=0))
    inter = opts.get("inter", prep.cfg.joint)
    if inter and not prep.cfg.joint:
        raise ValueError(
            "local_search.inter: moves between robots need partition='joint' (a fixed "
            "partition keeps each robot's targets)"
        )
    arrays = prep.arrays
    if arrays.ls is None:
        from .local_search.form import build_colony_ls

        ls, ids, slot = build_colony_ls(prep.problem, prep.layout)
        arrays = arrays._replace(ls=ls, ls_ids=jnp.asarray(ids), ls_slot=jnp.asarray(slot))
    cfg = replace(prep.cfg, ls_ants=opts["ants"], ls_moves=opts["moves"], ls_inter=inter)
    return replace(prep, arrays=arrays, cfg=cfg)


def _check_labels(problem: Problem, labels: np.ndarray) -> None:
    m = problem.n_robots
    t = problem.targets
    lab = labels[t]
    if np.any((lab < 0) | (lab >= m)):
        bad = int(t[np.argmax((lab < 0) | (lab >= m))])
        raise ValueError(f"partition: target {bad} has label {labels[bad]}, expected 0..{m - 1}")
    counts = np.bincount(lab, minlength=m)
    lo, hi = problem.bounds
    for k in range(m):
        if not lo[k] <= counts[k] <= hi[k]:
            raise ValueError(
                f"partition: robot {k} gets {counts[k]} targets, outside the bounds [{lo[k]}, {hi[k]}]"
            )


# ------------------------------------------------------------------------------ compiled pieces
def _params_for(spec: _alg.AlgorithmSpec, overrides: dict) -> Params:
    fields = set(Params._fields)
    for k in overrides:
        if k not in fields:
            raise ValueError(f"params: unknown parameter {k!r}; known: {', '.join(Params._fields)}")
    vals = {**spec.defaults, **overrides}
    p = Params(**vals)
    for name in ("alpha", "beta", "gamma", "rho", "Q", "tau0"):
        v = np.asarray(getattr(p, name), dtype=float)
        if not np.all(np.isfinite(v)) or np.any(v < 0):
            raise ValueError(f"{name}: must be finite and >= 0, got {getattr(p, name)!r}")
    rho = np.asarray(p.rho, dtype=float)
    if np.any((rho <= 0) | (rho > 1)):
        raise ValueError(f"rho: must lie in (0, 1], got {p.rho!r}")
    if np.any(np.asarray(p.omega, dtype=float) <= 0):
        raise ValueError(f"omega: must be > 0, got {p.omega!r}")
    check_lam_mu(p.lam, p.mu)
    for name in ("q0", "p_best", "eps_start", "eps_end", "p_cross", "p_mut"):
        v = np.asarray(getattr(p, name), dtype=float)
        if not np.all(np.isfinite(v)) or np.any((v < 0) | (v > 1)):
            raise ValueError(f"{name}: must lie in [0, 1], got {getattr(p, name)!r}")
    for name in ("accept0", "temp_end"):
        v = np.asarray(getattr(p, name), dtype=float)
        if not np.all(np.isfinite(v)) or np.any((v <= 0) | (v >= 1)):
            raise ValueError(f"{name}: must lie in (0, 1), got {getattr(p, name)!r}")
    return p


def driver(spec: engine.Spec):
    """The search driver of an engine spec: the colony engine, or ``spec.driver`` (GA, SA),
    anything with ``init_state``, ``iteration`` and ``run_chunk`` of the engine's signatures."""
    return engine if spec.driver is None else spec.driver


@partial(jax.jit, static_argnames=("cfg", "spec"))
def _init(key, arrays, params, cfg, spec):
    return driver(spec).init_state(key, arrays, params, cfg, spec)


@partial(jax.jit, static_argnames=("cfg", "spec"), donate_argnums=(0,))
def _chunk(state, arrays, params, n_iters, cfg, spec):
    return driver(spec).run_chunk(state, arrays, params, n_iters, cfg, spec)


@partial(jax.jit, static_argnames=("cfg", "spec"))
def _init_batch(keys, arrays, params, cfg, spec):
    return jax.vmap(lambda k, p: driver(spec).init_state(k, arrays, p, cfg, spec))(keys, params)


@partial(jax.jit, static_argnames=("cfg", "spec"), donate_argnums=(0,))
def _chunk_batch(states, arrays, params, n_iters, cfg, spec):
    with engine.lockstep():
        return jax.vmap(lambda s, p: driver(spec).run_chunk(s, arrays, p, n_iters, cfg, spec))(states, params)


_SPECS: dict = {}


def engine_spec(spec: _alg.AlgorithmSpec) -> engine.Spec:
    """The hashable engine spec of a registered algorithm (built once per name, so the jit
    cache hits on every later call)."""
    if spec.name not in _SPECS:
        _SPECS[spec.name] = engine.Spec(
            rule=spec.rule(),
            seed_best=spec.seed_best,
            seed_deposit=spec.seed_deposit,
            construct=spec.construct,
            tau_init=spec.tau_init,
            schedule=spec.schedule,
            driver=None if spec.driver is None else spec.driver(),
        )
    return _SPECS[spec.name]


# ------------------------------------------------------------------------------ solve
def _progress(total: int, enabled: bool | None, desc: str):
    if enabled is None:
        enabled = False
    if not enabled:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc, unit="it", leave=False)


def solve(
    problem: Problem,
    algorithm: str = "sine",
    seed: int = 0,
    n_ants: int = 50,
    n_iters: int = 1000,
    time_limit: float | None = None,
    patience: int | None = None,
    partition: str | np.ndarray | None = None,
    candidates: int | str = "auto",
    chunk: int = 50,
    progress: bool | None = None,
    prepared: Prepared | None = None,
    local_search: bool | int | dict | None = None,
    **params: Any,
) -> Result:
    """Solve ``problem`` with a registered algorithm.

    Args:
      problem: the :class:`~sine_jax.Problem`.
      algorithm: a name in :data:`sine_jax.ALGORITHMS`.
      seed: run seed (``seed → key`` happens here, once).
      n_ants: ants per iteration. n_iters: iteration budget.
      time_limit: wall seconds; checked between chunks of ``chunk`` iterations.
      patience: stop after this many iterations without improvement (checked per chunk).
      partition, candidates: see :func:`prepare`; ``partition=None`` takes the algorithm's
        default (``"angle"`` for the paper's methods, ``"kmeans"`` for ``sine+``).
      progress: show a progress bar (default off).
      prepared: reuse a :func:`prepare` result (skips the host priors).
      local_search: improve the iteration's best solutions and the best-so-far by local search
        under J(λ) every iteration (:mod:`sine_jax.local_search.hook`): ``True``, a number of
        solutions, or ``{"ants": 2, "moves": 100, "inter": ...}`` (see :func:`ls_options`).
        Works with every registered algorithm; moves between robots need
        ``partition="joint"``. Off by default (the paper's methods have none).
      **params: any :class:`~sine_jax.colony.Params` field (``lam``, ``alpha``, ``kappa`` …).
    Returns:
      a :class:`Result`.
    """
    t0 = time.perf_counter()
    spec = _alg.get(algorithm)
    seed = _check_int("seed", seed, lo=0)
    n_iters = _check_int("n_iters", n_iters)
    if time_limit is not None and not time_limit > 0:
        raise ValueError(f"time_limit: must be > 0 seconds, got {time_limit!r}")
    partition = spec.partition if partition is None else partition
    if spec.runner is not None:  # a host pipeline: one run is a batch of one
        return solve_batch(
            problem,
            algorithm,
            seeds=[seed],
            n_ants=n_ants,
            n_iters=n_iters,
            time_limit=time_limit,
            partition=partition,
            candidates=candidates,
            progress=progress,
            prepared=prepared,
            local_search=local_search,
            **params,
        )[0]
    p = _params_for(spec, params)
    prep = _prepared_for(spec, prepared, problem, n_ants, partition, candidates, seed, chunk, local_search)
    cfg, arrays, espec = prep.cfg, prep.arrays, engine_spec(spec)
    pj = as_params(p)
    key = jax.random.key(seed)
    state = _init(key, arrays, pj, cfg, espec)
    hist: list[np.ndarray] = []
    done, reason, last_improve, best_seen = 0, "n_iters", 0, np.inf
    bar = _progress(n_iters, progress, f"{algorithm}")
    tc = time.perf_counter()
    compile_time = 0.0
    stop = deferred_interrupt()
    try:
        with stop:
            while done < n_iters and not stop.hit:
                state, h = _chunk(state, arrays, pj, jnp.int32(n_iters), cfg, espec)
                h = np.stack([np.asarray(x) for x in h], axis=1)  # (chunk, 3)
                if not compile_time:
                    compile_time = time.perf_counter() - tc
                step = min(cfg.chunk, n_iters - done)
                h = h[:step]
                hist.append(h)
                for i, b in enumerate(h[:, 0]):
                    if not np.isfinite(best_seen) or b < best_seen - 1e-9 * abs(best_seen):
                        best_seen, last_improve = b, done + i + 1
                done += step
                if bar is not None:
                    bar.update(step)
                    bar.set_postfix(best=f"{best_seen:.4g}")
                if time_limit is not None and time.perf_counter() - t0 >= time_limit and done < n_iters:
                    reason = "time_limit"
                    break
                if patience is not None and done - last_improve >= patience and done < n_iters:
                    reason = "patience"
                    break
        if stop.hit:
            reason = "interrupted"
    except KeyboardInterrupt:  # a second Ctrl-C while a chunk ran
        reason = "interrupted"
        if not alive(state.best_tours):
            raise
    finally:
        if bar is not None:
            bar.close()
    H = np.concatenate(hist) if hist else np.zeros((0, 3))
    return _result(
        prep, spec, seed, p, state.best_tours, H, done, reason, time.perf_counter() - t0, compile_time
    )


def _result(prep, spec, seed, p: Params, best_tours, H, done, reason, runtime, compile_time) -> Result:
    routes = prep.layout.to_routes(np.asarray(best_tours))
    return result_from_routes(prep.problem, spec, seed, p, routes, H, done, reason, runtime, compile_time)


def result_from_routes(
    problem, spec, seed, p: Params, routes, H, done, reason, runtime, compile_time=0.0
) -> Result:
    """A :class:`Result` for host ``routes``, re-evaluated in float64 under the run's λ, μ.

    ``H`` is the ``(T, 3)`` per-iteration history (best, mean, iteration best)."""
    lam, mu = float(np.asarray(p.lam)), float(np.asarray(p.mu))
    ev = evaluate(problem, routes, lam=lam, mu=mu)
    params = {k: float(np.asarray(v)) for k, v in p._asdict().items()}
    return Result(
        routes=routes,
        lengths=ev.lengths,
        total=ev.total,
        max=ev.max,
        objective=ev.objective,
        history={"best": H[:, 0], "mean": H[:, 1], "iter_best": H[:, 2]},
        runtime=runtime,
        algorithm=spec.name,
        seed=seed,
        params=params,
        n_iters=done,
        stop_reason=reason,
        compile_time=compile_time,
        evaluation=ev,
    )


def solve_batch(
    problem: Problem,
    algorithm: str = "sine",
    seeds: Sequence[int] = (0,),
    lams: Sequence[float] | None = None,
    n_ants: int = 50,
    n_iters: int = 1000,
    time_limit: float | None = None,
    partition: str | np.ndarray | None = None,
    candidates: int | str = "auto",
    chunk: int = 50,
    progress: bool | None = None,
    prepared: Prepared | None = None,
    shard: bool = True,
    local_search: bool | int | dict | None = None,
    **params: Any,
) -> list[Result]:
    """Many runs in one compiled, ``vmap``-ed call: the grid seeds × lams × (any Params field
    given as a list). Returns one :class:`Result` per combination, seeds varying slowest.

    Each run equals ``solve(problem, algorithm, seed=s, lam=l, …)`` with the same settings.
    With several devices (``jax.devices()``) the batch axis is sharded over them (``shard``),
    with results identical to one device.
    Changing parameter values does not recompile; the partition is shared (computed with the
    first seed).
    """
    t0 = time.perf_counter()
    spec = _alg.get(algorithm)
    seeds = [_check_int("seeds", s, lo=0) for s in seeds]
    if not seeds:
        raise ValueError("seeds: need at least one seed")
    n_iters = _check_int("n_iters", n_iters)
    if time_limit is not None and not time_limit > 0:
        raise ValueError(f"time_limit: must be > 0 seconds, got {time_limit!r}")
    partition = spec.partition if partition is None else partition
    opts = {}
    if spec.runner is not None:
        opts = {k: params.pop(k) for k in list(params) if k in spec.runner.options}
        ls = ls_options(local_search)
        if ls is not None:  # sine+: its per-iteration LS (its ILS always moves between robots)
            opts = {"n_ls": ls["ants"], "ls_moves": ls["moves"], **opts}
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
    plist = [_params_for(spec, {**scalars, **dict(zip(grid_names, c[1:]))}) for c in combos]
    if spec.runner is not None:
        return spec.runner(
            problem,
            [(c[0], p) for c, p in zip(combos, plist)],
            n_ants=n_ants,
            n_iters=n_iters,
            time_limit=time_limit,
            partition=partition,
            candidates=candidates,
            progress=progress,
            prepared=prepared,
            **opts,
        )
    prep = _prepared_for(
        spec, prepared, problem, n_ants, partition, candidates, seeds[0], chunk, local_search
    )
    cfg, arrays, espec = prep.cfg, prep.arrays, engine_spec(spec)
    # Pad the batch to a multiple of the device count and shard it (one device: unchanged).
    n_pad = sharding.padded_size(len(combos)) - len(combos) if shard else 0
    plist_p = plist + [plist[-1]] * n_pad
    seeds_p = [c[0] for c in combos] + [combos[-1][0]] * n_pad
    pj = jax.tree.map(
        lambda *xs: jnp.asarray(np.array(xs, dtype=np.float32)), *[as_params(p) for p in plist_p]
    )
    keys = jax.vmap(jax.random.key)(jnp.asarray(seeds_p, dtype=jnp.uint32))
    pj, keys = sharding.put_batched((pj, keys), enabled=shard)
    arrays = sharding.put_replicated(arrays, enabled=shard)
    states = _init_batch(keys, arrays, pj, cfg, espec)
    hist, done, reason = [], 0, "n_iters"
    bar = _progress(n_iters, progress, f"{algorithm} ×{len(combos)}")
    tc = time.perf_counter()
    compile_time = 0.0
    stop = deferred_interrupt()
    try:
        with stop:
            while done < n_iters and not stop.hit:
                states, h = _chunk_batch(states, arrays, pj, jnp.int32(n_iters), cfg, espec)
                h = np.stack([np.asarray(x) for x in h], axis=-1)  # (B, chunk, 3)
                if not compile_time:
                    compile_time = time.perf_counter() - tc
                step = min(cfg.chunk, n_iters - done)
                hist.append(h[:, :step])
                done += step
                if bar is not None:
                    bar.update(step)
                if time_limit is not None and time.perf_counter() - t0 >= time_limit and done < n_iters:
                    reason = "time_limit"
                    break
        if stop.hit:
            reason = "interrupted"
    except KeyboardInterrupt:  # a second Ctrl-C while a chunk ran
        reason = "interrupted"
        if not alive(states.best_tours):
            raise
    finally:
        if bar is not None:
            bar.close()
    H = np.concatenate(hist, axis=1) if hist else np.zeros((len(combos), 0, 3))
    best = np.asarray(states.best_tours)
    runtime = time.perf_counter() - t0
    return [
        _result(prep, spec, c[0], plist[i], best[i], H[i], done, reason, runtime, compile_time)
        for i, c in enumerate(combos)
    ]
