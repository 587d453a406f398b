"""Pheromone update rules. Each docstring carries its formula and source."""

from __future__ import annotations

import jax.numpy as jnp

from .base import Batch, Rule, add_edges, sparse_cand, stateless

TAU_FLOOR = 1e-30  # keeps log τ finite


def evaporate() -> Rule:
    """``τ ← (1 − ρ)·τ`` on every edge (Dorigo et al. 1996; SINE eq. τ(t+1), first term)."""

    def f(tau, batch: Batch, arrays, params):
        return jnp.maximum((1.0 - params.rho) * tau, TAU_FLOOR)

    return stateless(f, sparse=True)


def deposit_all(backbone_boost: bool = True) -> Rule:
    """Every ant's every robot tour deposits ``(Q / L_k)·(1 + κ·1[(i,j) ∈ B_k])``.

    SINE eq. (Δτ^k_ij), with ``B_k = T* ∩ (V_k × V_k)`` the MST backbone restricted to robot
    ``k``'s subset. The paper's Algorithm 2 writes the factor as ``1 + α·1[(i,j) ∈ T*]``; its
    text (and eq. Δτ) means κ, which we keep separate from the pheromone exponent α. With
    ``backbone_boost=False`` (or κ = 0) this is the Ant System deposit ``Q / L_k``.
    """

    def f(tau, batch: Batch, arrays, params):
        w = params.Q / jnp.maximum(batch.lengths, 1e-12)
        factor = 1.0 + params.kappa * arrays.backbone if backbone_boost else None
        return add_edges(tau, batch.tours, w, factor, sparse_cand(tau, arrays))

    return stateless(f, sparse=True)


def deposit_best() -> Rule:
    """Elitist deposit on the best-so-far solution: ``+ e·Q / L^bs_k`` on each robot tour's
    edges, ``e = Params.elite`` (Dorigo, Maniezzo & Colorni 1996, the EAS term)."""

    def f(tau, batch: Batch, arrays, params):
        w = params.elite * params.Q / jnp.maximum(batch.best_lengths, 1e-12)
        return add_edges(tau, batch.best_tours[None], w[None], cand=sparse_cand(tau, arrays))

    return stateless(f, sparse=True)
