"""Ant Colony System construction: pseudo-random-proportional rule with a step-synchronous
local pheromone update (Dorigo & Gambardella 1997; ACOTSP ``choose_and_move_to_next``,
``local_acs_pheromone_update``; research note §5).

At every step each (ant, robot) row at slot ``i`` draws ``q ~ U(0, 1)``: if ``q < q0`` it
moves to ``argmax_j τ_ij^α η_ij^β`` (α = 1 in ACS), otherwise it samples ``j`` from the AS
distribution (Gumbel-max). Because the local update changes τ while the ants move, every step
reads its rows from the *current* τ (no precomputed logits).

Local update, step-synchronous: all ants move at once; if ``c`` of them traverse the same
undirected edge in this step, ``c`` sequential applications of ``τ ← (1 − ξ)τ + ξτ0`` equal
``τ0 + (1 − ξ)^c (τ − τ0)``, which is applied in closed form (exact and order-free). The one
difference from the sequential reading of the paper is that ant ``k+1`` does not see the edges
ant ``k`` takes later in its own tour; the ACS paper itself describes the ants as moving in
parallel. The closing edge (last target → start / depot) gets the same update after the last
step. Dense rows only (no candidate lists: W·B work per step). The local update's ``τ0`` is
the pheromone rule's, handed in by the algorithm (:func:`make_construct_acs`).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from . import sampling as rng
from .construct import _start
from .sampling import NEG, argmax_last
from .types import ColonyConfig, Params, ProblemArrays, State


def _local_update(tau, robot, u, v, active, tau0, xi):
    """Closed-form step-synchronous local update on edges ``(u_b, v_b)`` of block ``robot_b``."""
    B = u.shape[0]
    W = tau.shape[-1]
    lo, hi = jnp.minimum(u, v), jnp.maximum(u, v)
    key = jnp.where(active, (robot * W + lo) * W + hi, -1 - jnp.arange(B))
    c = (key[:, None] == key[None, :]).sum(-1).astype(jnp.float32)  # ants on the same edge
    old = tau[robot, u, v]
    t0 = tau0[robot]
    new = jnp.where(active, t0 + (1.0 - xi) ** c * (old - t0), old)
    return tau.at[robot, u, v].set(new).at[robot, v, u].set(new)


def make_construct_acs(tau0_of):
    """The ACS construction hook (:class:`~sine_jax.search.spec.Spec` ``construct``) with the
    local update's target ``τ0 = tau0_of(arrays, params)`` ``(m,)`` (the pheromone rule's,
    :func:`sine_jax.pheromone.baselines.acs_tau0`)."""

    def construct_acs(
        key, state: State, arrays: ProblemArrays, params: Params, cfg: ColonyConfig, n_iters=None
    ):
        """ACS construction.

        Args:
          key: this iteration's key.
          state: the colony state (``state.tau`` is read and locally updated).
          arrays, params, cfg: as for :func:`sine_jax.colony.construct.construct`;
            ``params.q0`` is the greedy probability, ``params.xi`` the local evaporation ξ.
          n_iters: unused.
        Returns:
          ``(tours (n_ants, m, W), tau (m, W, W))``: local tours (slot 0 = start, ``-1``
          padding) and the pheromone after all local updates.
        """
        return _construct(key, state, arrays, params, cfg, tau0_of(arrays, params))

    return construct_acs


def _construct(key, state: State, arrays: ProblemArrays, params: Params, cfg: ColonyConfig, tau0):
    """ACS construction with the local update's target ``tau0 (m,)``."""
    A, m, W = cfg.n_ants, cfg.n_robots, cfg.width
    B = A * m
    k_start, k_steps = jax.random.split(key)
    robot = jnp.arange(B) % m
    start = _start(k_start, cfg, arrays)
    rows = jnp.arange(B)
    visited = (~arrays.valid[robot]).at[rows, start].set(True)
    n_todo = arrays.size[robot] - (0 if cfg.has_depot else 1)
    seed = rng.seed_words(k_steps)
    q_seed = rng.substream(seed, 0)

    def step(carry, t):
        cur, visited, tau = carry
        row = params.alpha * jnp.log(tau[robot, cur]) + params.beta * arrays.log_eta[robot, cur]
        row = jnp.where(visited, NEG, row)
        g = rng.gumbel(seed, t, (B, W))  # the construction stream (colony/sampling.py)
        sampled = argmax_last(row + g)
        greedy = argmax_last(row)
        q = rng.uniform(q_seed, t, (B,))
        nxt = jnp.where(q < params.q0, greedy, sampled)
        moves = t < n_todo
        nxt = jnp.where(moves, nxt, cur)
        visited = visited.at[rows, nxt].set(True)
        tau = _local_update(tau, robot, cur, nxt, moves, tau0, params.xi)
        return (nxt, visited, tau), jnp.where(moves, nxt, -1)

    (last, _, tau), seq = jax.lax.scan(step, (start, visited, state.tau), jnp.arange(cfg.n_steps))
    tau = _local_update(tau, robot, last, start, last != start, tau0, params.xi)
    tours = jnp.concatenate([start[None], seq], axis=0).T
    return tours.reshape(A, m, W), tau
