"""DL-ACO construction: parallel sub-colonies, then 2-opt on the iteration-best.

Design: the pheromone carries a leading colony axis, ``τ (C, m, W, W)``; the ``n_ants`` ants
are split into ``C`` equal groups, group ``c`` (ants ``c·A/C … (c+1)·A/C − 1``) building its
tours from ``τ_c`` with the ordinary roulette-wheel construction
(:func:`sine_jax.colony.construct.construct`, called once per colony). In the second layer
(iterations ``t ≥ T/2``) every colony holds the same τ (see
:func:`sine_jax.pheromone.baselines.dl_aco`), so the groups form one colony, and each robot's
iteration-best tour is improved by best-improvement 2-opt before it is scored and deposited.
The 2-opt and the layer boundary are the algorithm's, handed in (:func:`make_construct_dl`).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from .construct import construct, logits
from .types import ColonyConfig, Params, ProblemArrays, State


def make_construct_dl(improve, layer2_start, n_colonies: int = 2, two_opt_steps_per_width: int = 2):
    """The DL-ACO ``construct`` hook for ``n_colonies`` sub-colonies.

    Args:
      improve: ``improve(tours, arrays, max_steps) -> tours``: the second layer's local search
        (each robot's iteration-best tour by 2-opt), capped at ``max_steps`` moves per tour,
        ``two_opt_steps_per_width`` times the actual width.
      layer2_start: ``layer2_start(n_iters) -> iteration``: the second layer's first iteration
        (:func:`sine_jax.pheromone.baselines.layer2_start`).
      n_colonies: sub-colonies of the first layer.
      two_opt_steps_per_width: see ``improve``.
    """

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
            lambda t: improve(t, arrays, steps),
            lambda t: t,
            tours,
        )
        return tours, state.tau

    return construct_dl
