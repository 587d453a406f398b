"""The colony driver: one iteration and a chunk of iterations, pure functions of explicit inputs.

Construction comes from :mod:`sine_jax.colony` (or the spec's ``construct`` hook); the
pheromone update (``spec.rule``) and the ``local_search=`` option's functions
(``spec.local_search``) are handed in by the algorithm through the :class:`~.spec.Spec`.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from ..colony.construct import construct, logits
from ..colony.types import ColonyConfig, Params, ProblemArrays, State
from ..objectives import device_objective, tour_lengths
from ..pheromone.base import Batch, add_edges, sparse_cand
from .scan import masked_scan
from .spec import LocalSearch, Spec
from .state import keep_best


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


def _local_search(spec: Spec) -> LocalSearch:
    """The spec's ``local_search=`` functions (``ValueError`` where the algorithm has none)."""
    if spec.local_search is None:
        raise ValueError("local_search: this algorithm's engine spec has no local search (Spec.local_search)")
    return spec.local_search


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
        tours, lengths, obj = _local_search(spec).improve(tours, lengths, obj, arrays, params, cfg)
    best_tours, best_lengths, best_obj, improved, ib = keep_best(
        state.best_tours, state.best_lengths, state.best_obj, tours, lengths, obj
    )
    if cfg.ls_ants > 0:  # ... and the best-so-far (continues where a capped LS stopped)
        best_tours, best_lengths, best_obj = _local_search(spec).polish(
            None, best_tours, best_lengths, best_obj, arrays, params, cfg
        )
        improved = best_obj < state.best_obj
    batch = Batch(tours, lengths, obj, best_tours, best_lengths, best_obj, improved, state.iteration, n_iters)
    tau, rs = spec.rule.update(tau, state.rule_state, batch, arrays, p)
    new = State(tau, best_tours, best_lengths, best_obj, rs, state.iteration + 1, state.key)
    return new, (best_obj, obj.mean(), obj[ib])


def run_chunk(state: State, arrays: ProblemArrays, params: Params, n_iters, cfg: ColonyConfig, spec: Spec):
    """``cfg.chunk`` iterations in one ``lax.scan`` (see :func:`masked_scan`)."""
    step = lambda s: iteration(s, arrays, params, n_iters, cfg, spec)  # noqa: E731
    return masked_scan(step, state, n_iters, cfg.chunk, cfg.lockstep)
