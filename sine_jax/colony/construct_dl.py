"""DL-ACO construction: parallel sub-colonies, then 2-opt on the iteration-best.

Design: the pheromone carries a leading colony axis, ``τ (C, m, W, W)``; the ``n_ants`` ants
are split into ``C`` equal groups, group ``c`` (ants ``c·A/C … (c+1)·A/C − 1``) building its
tours from ``τ_c`` with the ordinary roulette-wheel construction
(:func:`sine_jax.colony.construct.construct`, called once per colony). In the second layer
(iterations ``t ≥ T/2``) every colony holds the same τ (see
:func:`sine_jax.pheromone.baselines.dl_aco`), so the groups form one colony, and each robot's
iteration-best tour is improved by best-improvement 2-opt before it is scored and deposited.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from ..local_search.moves import two_opt_descent
from ..objectives import tour_lengths
from ..pheromone.baselines import layer2_start
from .construct import construct, logits
from .types import ColonyConfig, Params, ProblemArrays, State


def improve_iteration_best(tours: jax.Array, arrays: ProblemArrays, max_steps) -> jax.Array:
    """Replace robot ``k``'s tour of its iteration-best ant by its 2-opt local optimum."""
    _A, m, _W = tours.shape
    lengths = tour_lengths(tours, arrays)
    ib = jnp.argmin(lengths, axis=0)  # (m,)
    r = jnp.arange(m)
    best = tours[ib, r]  # (m, W)
    better = jax.vmap(two_opt_descent, in_axes=(0, 0, None))(best, arrays.dist, max_steps)
    return tours.at[ib, r].set(better)


def make_construct_dl(n_colonies: int = 2, two_opt_steps_per_width: int = 2):
    """The DL-ACO ``construct`` hook for ``n_colonies`` sub-colonies (2-opt capped at
    ``two_opt_steps_per_width·W`` moves per tour)."""

    def construct_dl(key, state: State, arrays: ProblemArrays, params: Params, cfg: ColonyConfig, n_iters):
        A, C = cfg.n_ants, n_colonies
        if A % C:
            raise ValueError(f"n_ants: DL-ACO splits the ants into {C} colonies; {A} is not divisible by {C}")
        sub = dataclasses.replace(cfg, n_ants=A // C)
        parts = [
            construct(
                jax.random.fold_in(key, c),
                logits(state.tau[c], arrays, params),
                sub,
                arrays,
                params.q0,
                params.lam,
            )
            for c in range(C)
        ]
        tours = jnp.concatenate(parts, axis=0)
        # the actual width (largest block + depot), not the bucketed W (sine_jax.layout.bucket)
        steps = two_opt_steps_per_width * (jnp.max(arrays.size) + int(cfg.has_depot))
        tours = jax.lax.cond(
            state.iteration >= layer2_start(n_iters),
            lambda t: improve_iteration_best(t, arrays, steps),
            lambda t: t,
            tours,
        )
        return tours, state.tau

    return construct_dl
