"""Tour construction on device: all ants × robots at once, ``lax.scan`` over steps.

Every (ant, robot) pair is one row of a flat batch ``B = n_ants · m`` (row ``b`` belongs to
robot ``b % m``). Rows are processed together rather than through ``vmap`` so that the
candidate-list fallback (a dense O(W) pass) runs under a batch-level ``lax.cond`` only on the
steps where some row needs it.

Sampling is Gumbel-max: ``argmax_j (logit_j + G_j)`` with ``G = −log(−log U)`` is an exact draw
from ``softmax(logit)`` restricted to the unmasked entries, i.e. the paper's roulette wheel
``p_ij ∝ τ^α η^β ψ^γ``.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from .types import ColonyConfig, Params, ProblemArrays

NEG = -jnp.inf


def logits(tau: jax.Array, arrays: ProblemArrays, params: Params) -> jax.Array:
    """``α·log τ + β·log η + γ·log ψ`` for every block: ``(m, W, W)`` float32.

    ``log ψ = log(ω)·1[(i, j) ∈ T*]`` (the paper's structural bias, eq. ψ).
    """
    log_psi = jnp.log(params.omega) * arrays.backbone
    return params.alpha * jnp.log(tau) + params.beta * arrays.log_eta + params.gamma * log_psi


def _start(key, cfg: ColonyConfig, arrays: ProblemArrays):
    """Start slot of every row: the depot slot, or a uniform random target of the subset."""
    B = cfg.n_ants * cfg.n_robots
    robot = jnp.arange(B) % cfg.n_robots
    if cfg.has_depot:
        return jnp.full((B,), cfg.width - 1, jnp.int32), robot
    u = jax.random.uniform(key, (B,))
    size = arrays.size[robot]
    start = jnp.minimum((u * size).astype(jnp.int32), size - 1)
    return start, robot


def construct(key: jax.Array, logit: jax.Array, cfg: ColonyConfig, arrays: ProblemArrays, greedy_q0=0.0):
    """Build ``n_ants`` solutions of ``m`` tours each.

    Args:
      key: PRNG key for this iteration's construction.
      logit: ``(m, W, W)`` log-desirabilities (see :func:`logits`).
      cfg: static config.
      arrays: prepared problem arrays.
      greedy_q0: probability of the pseudo-random-proportional greedy choice (ACS); 0 = pure
        roulette wheel (the paper).

    Returns:
      ``(n_ants, m, W)`` int32 local visiting orders: slot 0 is the start (the depot slot with
      depots), then the visited slots; ``-1`` after a robot's subset is exhausted.
    """
    A, m, W = cfg.n_ants, cfg.n_robots, cfg.width
    B = A * m
    k_start, k_steps = jax.random.split(key)
    start, robot = _start(k_start, cfg, arrays)
    rows = jnp.arange(B)
    visited = ~arrays.valid[robot]  # padding counts as visited
    visited = visited.at[rows, start].set(True)
    n_todo = arrays.size[robot] - (0 if cfg.has_depot else 1)  # steps that move

    use_cand = cfg.n_cand > 0
    if use_cand:
        # Bulk random numbers: one draw per iteration instead of one per step.
        noise = jax.random.gumbel(k_steps, (cfg.n_steps, B, cfg.n_cand), jnp.float32)
        u_greedy = jax.random.uniform(jax.random.fold_in(k_steps, 1), (cfg.n_steps if cfg.greedy else 1, B))
        if not cfg.greedy:
            u_greedy = jnp.broadcast_to(u_greedy, (cfg.n_steps, B))
        xs = (jnp.arange(cfg.n_steps), noise, u_greedy)
    else:
        xs = jnp.arange(cfg.n_steps)

    def dense_choice(cur, visited, t_key):
        row = logit[robot, cur]  # (B, W)
        row = jnp.where(visited, NEG, row)
        g = jax.random.gumbel(t_key, (B, W), jnp.float32)
        return jnp.argmax(row + g, axis=-1).astype(jnp.int32), jnp.argmax(row, axis=-1).astype(jnp.int32)

    def step(carry, x):
        cur, visited = carry
        if use_cand:
            t, g, ug = x
            c = arrays.cand[robot, cur]  # (B, K)
            lc = logit[robot[:, None], cur[:, None], c]  # (B, K)
            vc = visited[rows[:, None], c]
            lc = jnp.where(vc, NEG, lc)
            pick = jnp.take_along_axis(c, jnp.argmax(lc + g, axis=-1)[:, None], 1)[:, 0]
            greedy_c = jnp.take_along_axis(c, jnp.argmax(lc, axis=-1)[:, None], 1)[:, 0]
            stuck = jnp.all(vc, axis=-1)

            def fallback(_):
                # Every candidate visited: take the best remaining slot by τ^α η^β ψ^γ
                # (ACOTSP's choose_best_next), deterministic.
                row = jnp.where(visited, NEG, logit[robot, cur])
                return jnp.argmax(row, axis=-1).astype(jnp.int32)

            fb = jax.lax.cond(jnp.any(stuck & (t < n_todo)), fallback, lambda _: pick, None)
            if cfg.greedy:
                pick = jnp.where(ug < greedy_q0, greedy_c, pick)
            nxt = jnp.where(stuck, fb, pick)
        else:
            t = x
            sampled, greedy = dense_choice(cur, visited, jax.random.fold_in(k_steps, t))
            if not cfg.greedy:
                nxt = sampled
            else:
                ug = jax.random.uniform(jax.random.fold_in(k_steps, t + cfg.n_steps), (B,))
                nxt = jnp.where(ug < greedy_q0, greedy, sampled)
        moves = t < n_todo
        nxt = jnp.where(moves, nxt, cur)
        visited = visited.at[rows, nxt].set(True)
        return (nxt, visited), jnp.where(moves, nxt, -1)

    (_, _), seq = jax.lax.scan(step, (start, visited), xs)
    tours = jnp.concatenate([start[None], seq], axis=0).T  # (B, W)
    return tours.reshape(A, m, W)


def closed_legs(tours: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Edge endpoints ``(u, v)`` of the closed cycles of local tours ``(..., W)``.

    Padding (``-1``) is replaced by the start slot, so padded legs are self-loops
    ``(s, s)`` of length 0, and the last real slot closes back to the start.
    """
    first = tours[..., :1]
    f = jnp.where(tours >= 0, tours, first)
    return f, jnp.concatenate([f[..., 1:], first], axis=-1)


def tour_lengths(tours: jax.Array, arrays: ProblemArrays) -> jax.Array:
    """``(..., m)`` closed lengths of local tours ``(..., m, W)`` (depot legs included)."""
    u, v = closed_legs(tours)
    m = tours.shape[-2]
    k = jnp.arange(m)[:, None]
    return arrays.dist[k, u, v].sum(-1)
