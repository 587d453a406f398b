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

from . import rng
from .types import ColonyConfig, Params, ProblemArrays

NEG = -jnp.inf
#: Stuck rows (every candidate visited) handled per step without a dense pass over all rows.
FALLBACK_ROWS = 8
#: Construction steps per loop trip (fewer loop overheads on CPU).
SCAN_UNROLL = 4
#: Largest Gumbel-noise buffer (steps × rows × width entries) drawn in bulk per iteration.
BULK_NOISE_MAX = 1 << 23


def argmax_last(x: jax.Array) -> jax.Array:
    """int32 index of the maximum along the last axis (first one on ties)."""
    return jnp.argmax(x, axis=-1).astype(jnp.int32)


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
    seed = rng.seed_words(k_steps)
    if use_cand:
        K = cfg.n_cand
        # Per-iteration tables, flattened so each step does plain row gathers:
        # candidate slots and their log-desirabilities, row id = robot·W + slot.
        cand = arrays.cand[..., :K]
        cand_f = cand.reshape(m * W, K)
        cl_f = jnp.take_along_axis(logit, cand, axis=2).reshape(m * W, K)
        ext_f = arrays.cand.reshape(m * W, -1)
        leta_f = arrays.log_eta.reshape(m * W, W)
        F = min(B, FALLBACK_ROWS)
    # Gumbel noise for all steps in one fused kernel (cheaper than per step on the CPU), unless
    # the buffer would be large (dense construction on big blocks): then per step.
    width = cfg.n_cand if use_cand else W
    bulk = cfg.n_steps * B * width <= BULK_NOISE_MAX
    if bulk:
        noise = rng.gumbel(seed, 0, (cfg.n_steps, B, width))
        xs = (jnp.arange(cfg.n_steps), noise)
    else:
        xs = (jnp.arange(cfg.n_steps), jnp.zeros((cfg.n_steps, 0)))

    def noise_at(t, g):
        return g if bulk else rng.gumbel(seed, t + 1, (B, width))

    def rid_of(cur):
        return cur if m == 1 else robot * W + cur

    def step(carry, x):
        cur, visited = carry
        t, g = x
        g = noise_at(t, g)
        if cfg.greedy:
            ug = rng.uniform(seed, t + cfg.n_steps + 1, (B,))
        if use_cand:
            rid = rid_of(cur)
            c = cand_f[rid]  # (B, K)
            vc = jnp.take_along_axis(visited, c, axis=1)
            lc = jnp.where(vc, NEG, cl_f[rid])
            j = argmax_last(lc + g)
            if cfg.greedy:
                j = jnp.where(ug < greedy_q0, argmax_last(lc), j)
            pick = jnp.take_along_axis(c, j[:, None], 1)[:, 0]
            stuck = jnp.all(vc, axis=-1) & (t < n_todo)

            # Every candidate visited: take the nearest unvisited slot (the rule; ACOTSP
            # also leaves its candidate list only when it is exhausted). Up to F stuck rows look
            # it up on every step, unconditionally, in the longer distance-sorted list
            # ``arrays.cand`` (K2 ≥ K entries: F × K2 gathers). Only on steps where that leaves a
            # row unresolved (more than F stuck, or all K2 nearest visited) a cond runs the K2
            # lookup for every row and then a dense O(W) pass for the rows still without a slot.
            def lookup(sel):
                e = ext_f[rid[sel]]  # (R, K2)
                ve = visited[sel[:, None], e]
                first = jnp.take_along_axis(e, argmax_last(~ve)[:, None], 1)[:, 0]
                return first, jnp.all(ve, axis=-1)

            def dense_rows(sel):
                return argmax_last(jnp.where(visited[sel], NEG, leta_f[rid[sel]]))

            idx = jnp.nonzero(stuck, size=F, fill_value=B)[0]
            first, lost = lookup(jnp.minimum(idx, B - 1))
            nxt = pick.at[idx].set(first, mode="drop")
            todo = stuck.at[idx].set(lost, mode="drop")

            def slow(nxt):
                first, lost = lookup(rows)
                nxt = jnp.where(todo & ~lost, first, nxt)
                rem = todo & lost
                idx = jnp.nonzero(rem, size=F, fill_value=B)[0]
                nxt = nxt.at[idx].set(dense_rows(jnp.minimum(idx, B - 1)), mode="drop")
                return jax.lax.cond(
                    rem.sum() > F, lambda n: jnp.where(rem, dense_rows(rows), n), lambda n: n, nxt
                )

            nxt = jax.lax.cond(jnp.any(todo), slow, lambda n: n, nxt)
        else:
            row = jnp.where(visited, NEG, logit[robot, cur])  # (B, W)
            sampled, greedy = argmax_last(row + g), argmax_last(row)
            nxt = jnp.where(ug < greedy_q0, greedy, sampled) if cfg.greedy else sampled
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
