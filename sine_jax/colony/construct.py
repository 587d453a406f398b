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
#: Stuck rows (every candidate visited) handled per step without a dense pass over all rows.
FALLBACK_ROWS = 8
#: Construction steps per loop trip (fewer loop overheads on CPU).
SCAN_UNROLL = 4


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
        K = cfg.n_cand
        # Per-iteration tables, flattened so each step does plain row gathers:
        # candidate slots and their log-desirabilities, row id = robot·W + slot.
        cand_f = arrays.cand.reshape(m * W, K)
        cl_f = jnp.take_along_axis(logit, arrays.cand, axis=2).reshape(m * W, K)
        logit_f = logit.reshape(m * W, W)
        # Bulk random numbers: one draw per iteration instead of one per step.
        noise = jax.random.gumbel(k_steps, (cfg.n_steps, B, K), jnp.float32)
        if cfg.greedy:
            u_greedy = jax.random.uniform(jax.random.fold_in(k_steps, 1), (cfg.n_steps, B))
        else:
            u_greedy = jnp.zeros((cfg.n_steps, 0))
        xs = (jnp.arange(cfg.n_steps), noise, u_greedy)
        F = min(B, FALLBACK_ROWS)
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
            rid = robot * W + cur
            c = cand_f[rid]  # (B, K)
            vc = jnp.take_along_axis(visited, c, axis=1)
            lc = jnp.where(vc, NEG, cl_f[rid])
            j = jnp.argmax(lc + g, axis=-1)
            if cfg.greedy:
                j = jnp.where(ug < greedy_q0, jnp.argmax(lc, axis=-1), j)
            pick = jnp.take_along_axis(c, j[:, None], 1)[:, 0]
            stuck = jnp.all(vc, axis=-1) & (t < n_todo)

            # Every candidate visited: take the best remaining slot by τ^α η^β ψ^γ (ACOTSP's
            # choose_best_next), deterministic. Only the (few) stuck rows pay the O(W) pass:
            # up to F rows directly, all rows under a cond when more are stuck at once.
            def few(_):
                idx = jnp.nonzero(stuck, size=F, fill_value=B)[0]
                safe = jnp.minimum(idx, B - 1)
                row = jnp.where(visited[safe], NEG, logit_f[rid[safe]])
                best = jnp.argmax(row, axis=-1).astype(jnp.int32)
                return pick.at[idx].set(best, mode="drop")

            def many(_):
                row = jnp.where(visited, NEG, logit_f[rid])
                return jnp.where(stuck, jnp.argmax(row, axis=-1).astype(jnp.int32), pick)

            n_stuck = stuck.sum()
            nxt = jax.lax.cond(
                n_stuck == 0,
                lambda _: pick,
                lambda _: jax.lax.cond(n_stuck <= F, few, many, None),
                None,
            )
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

    (_, _), seq = jax.lax.scan(step, (start, visited), xs, unroll=SCAN_UNROLL)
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
