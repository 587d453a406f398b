"""One colony iteration and a chunk of iterations, pure functions of explicit inputs."""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp

from ..local_search.hook import improve_ants, polish_best
from ..objectives import device_objective, tour_lengths
from ..pheromone.base import Batch, Rule, add_edges, sparse_cand
from .construct import construct, logits
from .types import ColonyConfig, Params, ProblemArrays, State


class Spec(NamedTuple):
    """What the engine needs from an algorithm (static, hashable).

    The optional hooks (all ``None`` by default, i.e. the plain colony of SINE / AS) let the
    baselines plug in without touching construction:

    * ``construct(key, state, arrays, params, cfg, n_iters) -> (tours, tau)``: replaces the
      roulette-wheel construction; returns ``(n_ants, m, W)`` tours and the pheromone after
      construction (ACS's local update changes τ while ants move; DL-ACO's colony axis).
    * ``tau_init(tau, arrays, params, cfg) -> tau``: transforms the default τ0 (MMAS starts at
      τ_max, ACS at 1/(n·L_nn), DL-ACO stacks one τ per sub-colony).
    * ``schedule(params, state, arrays, n_iters) -> params``: the Params this iteration's construction
      and update see (scheduled α, β, ε-greedy q0, entropy-controlled ρ); J uses the original.
    * ``driver``: an object with ``init_state``, ``iteration`` and ``run_chunk`` of the same
      signatures as this module's, for searches that are not colonies (GA, SA).
    * ``improve(tours, lengths, obj, arrays, params, cfg) -> (tours, lengths, obj)``: a local
      search on the iteration's ants before they are scored into the best-so-far and deposit
      (sine+'s intra-route LS); ``None`` keeps the ``local_search=`` option's
      (:mod:`sine_jax.local_search.hook`).

    Every field is a value created once per registered algorithm, so a Spec is hashable and
    serves as a static argument of the compiled chunk.
    """

    rule: Rule
    seed_best: bool  # best-so-far starts at the Christofides seed solution
    seed_deposit: bool  # deposit the seed once at start (weight Params.seed_weight)
    construct: Any = None
    tau_init: Any = None
    schedule: Any = None
    driver: Any = None
    improve: Any = None


def keep_best(best_tours, best_lengths, best_obj, tours, lengths, obj):
    """Fold a batch of solutions ``(B, m, W)`` scored ``obj (B,)`` into the best-so-far.

    Returns ``(best_tours, best_lengths, best_obj, improved, ib)`` with ``ib`` the batch's best
    (strict improvement only: ties keep the earlier solution). Every driver uses it."""
    ib = jnp.argmin(obj)
    improved = obj[ib] < best_obj
    return (
        jnp.where(improved, tours[ib], best_tours),
        jnp.where(improved, lengths[ib], best_lengths),
        jnp.where(improved, obj[ib], best_obj),
        improved,
        ib,
    )


def init_tau(arrays: ProblemArrays, params: Params, cfg: ColonyConfig, spec: Spec) -> jax.Array:
    """``τ0_k = tau0 · n_ants · Q / C^nn_k`` on every real edge of block ``k`` (the AS
    convention m/C^nn, Dorigo & Stützle 2004), plus the optional one-off seed deposit
    ``seed_weight · Q / L_seed,k`` on the Christofides seed tour's edges. In the sparse layout
    (``cfg.sparse``) the same values on the candidate entries only."""
    valid = arrays.valid
    if cfg.sparse:
        m, W, K = arrays.log_eta.shape
        both = valid[:, :, None] & jnp.take_along_axis(
            valid[:, None, :], arrays.cand[..., :K].reshape(m, 1, W * K), axis=2
        ).reshape(m, W, K)
    else:
        both = valid[:, :, None] & valid[:, None, :]
    t0 = params.tau0 * cfg.n_ants * params.Q / arrays.nn_lengths  # (m,)
    tau = jnp.where(both, t0[:, None, None], 1.0)
    if spec.seed_deposit:
        w = params.seed_weight * params.Q / jnp.maximum(arrays.seed_lengths, 1e-12)
        tau = add_edges(tau, arrays.seed_tours[None], w[None], cand=sparse_cand(tau, arrays))
    return tau.astype(jnp.float32)


def supports_sparse(spec: Spec) -> bool:
    """Whether the engine can run ``spec`` in the sparse layout: the shared construction, the
    default τ0, no schedule, and update rules that all work on it (:attr:`Rule.sparse`)."""
    return (
        spec.driver is None
        and spec.construct is None
        and spec.tau_init is None
        and spec.schedule is None
        and spec.rule.sparse
    )


def init_state(key: jax.Array, arrays: ProblemArrays, params: Params, cfg: ColonyConfig, spec: Spec) -> State:
    """Initial state: τ0 (and seed deposit), best-so-far = seed solution or +inf."""
    tau = init_tau(arrays, params, cfg, spec)
    if spec.tau_init is not None:
        tau = spec.tau_init(tau, arrays, params, cfg)
    best_obj = (
        device_objective(arrays.seed_lengths, params, arrays.limit)
        if spec.seed_best
        else jnp.float32(jnp.inf)
    )
    return State(
        tau=tau,
        best_tours=arrays.seed_tours,
        best_lengths=arrays.seed_lengths,
        best_obj=jnp.asarray(best_obj, jnp.float32),
        rule_state=spec.rule.init(tau, arrays, params),
        iteration=jnp.int32(0),
        key=key,
    )


def iteration(state: State, arrays: ProblemArrays, params: Params, n_iters, cfg: ColonyConfig, spec: Spec):
    """One iteration: construct, score by J(λ), (local search,) keep the best-so-far, update τ.

    Returns ``(state, (best_obj, mean_obj, iter_best_obj))``.
    """
    key = jax.random.fold_in(state.key, state.iteration)
    p = params if spec.schedule is None else spec.schedule(params, state, arrays, n_iters)
    if spec.construct is None:
        tours = construct(key, logits(state.tau, arrays, p), cfg, arrays, p.q0, p.lam)
        tau = state.tau
    else:
        tours, tau = spec.construct(key, state, arrays, p, cfg, n_iters)
    lengths = tour_lengths(tours, arrays)  # (A, m)
    obj = device_objective(lengths, params, arrays.limit)  # (A,)
    if spec.improve is not None:
        tours, lengths, obj = spec.improve(tours, lengths, obj, arrays, params, cfg)
    elif cfg.ls_ants > 0:  # local_search=: improve the best ants in place (they deposit)
        tours, lengths, obj = improve_ants(tours, lengths, obj, arrays, params, cfg)
    best_tours, best_lengths, best_obj, improved, ib = keep_best(
        state.best_tours, state.best_lengths, state.best_obj, tours, lengths, obj
    )
    if cfg.ls_ants > 0:  # ... and the best-so-far (continues where a capped LS stopped)
        best_tours, best_lengths, best_obj = polish_best(
            None, best_tours, best_lengths, best_obj, arrays, params, cfg
        )
        improved = best_obj < state.best_obj
    batch = Batch(tours, lengths, obj, best_tours, best_lengths, best_obj, improved, state.iteration, n_iters)
    tau, rs = spec.rule.update(tau, state.rule_state, batch, arrays, p)
    new = State(tau, best_tours, best_lengths, best_obj, rs, state.iteration + 1, state.key)
    return new, (best_obj, obj.mean(), obj[ib])


def masked_scan(step, state, n_iters, length: int, lockstep: bool = False):
    """``length`` calls of ``step(state) -> (state, (best, mean, iter_best))`` in one
    ``lax.scan``; calls once ``state.iteration >= n_iters`` are no-ops with NaN history, so one
    compiled chunk serves every budget. Shared by every driver (colonies, GA, SA, sine+).

    ``lockstep`` (static; ``ColonyConfig.lockstep``, set by ``solve_batch``): the runs of a
    ``vmap``-ed batch advance together, so every step is computed and kept with a ``where``
    instead of a ``cond``. Under ``vmap`` a ``cond`` with a batched predicate turns into that
    same select anyway, but it also marks every value the step closes over (the problem
    arrays) as batched, which defeats the construction's batch folding
    (``construct._folded``) and every inner ``cond``."""
    nan = jnp.float32(jnp.nan)

    def skip(s):
        return s, (s.best_obj, nan, nan)

    def body(s, _):
        if not lockstep:
            return jax.lax.cond(s.iteration < n_iters, step, skip, s)
        active = s.iteration < n_iters
        new, out = step(s)
        return jax.tree.map(lambda a, b: jnp.where(active, a, b), (new, out), skip(s))

    return jax.lax.scan(body, state, None, length=length)


def run_chunk(state: State, arrays: ProblemArrays, params: Params, n_iters, cfg: ColonyConfig, spec: Spec):
    """``cfg.chunk`` iterations in one ``lax.scan`` (see :func:`masked_scan`)."""
    step = lambda s: iteration(s, arrays, params, n_iters, cfg, spec)  # noqa: E731
    return masked_scan(step, state, n_iters, cfg.chunk, cfg.lockstep)
