"""Joint allocation (``partition="joint"``): each ant builds its ``m`` routes at once over the
shared set of unvisited targets, and who gets a target depends on λ.

Layout: every robot block holds *all* targets (slot ``s`` = the same target in every block, the
depot slot ``W−1`` is robot ``k``'s own depot), so pheromone, lengths and deposits stay the
block-local ``(m, W, W)`` arrays of the partitioned colony: ``τ_k`` is robot ``k``'s trail.

One construction step, per ant:

1. every robot ``k`` at slot ``i_k`` proposes a next target ``j_k`` exactly as in the
   partitioned colony (Gumbel-max over ``α·log τ_k + β·log η + γ·log ψ``, masked to the ant's
   unvisited targets; with candidate lists, among the unvisited of its ``K`` nearest);
2. its bid is the change of ``J`` the move would cause, read as
   ``Δ_k + (1 − λ)·L_k`` with ``Δ_k = d(i_k, j_k) + d(j_k, s_k) − d(i_k, s_k)`` the growth of
   its closed tour (``s_k`` its start / depot) and ``L_k`` its current closed length;
3. the lowest bid among the robots that may still take a target moves; the others wait.

So at λ = 1 allocation follows the cheapest extension (min-sum), at λ = 0 the robot whose tour
would be shortest after the move, i.e. essentially the shortest-so-far robot (min-max), and in
between the penalty ``(1 − λ)·L_k`` on long robots grows linearly. Size bounds: a robot at its
``hi`` never bids, and once the remaining targets only just cover the robots still below their
``lo``, only those bid. With candidate lists a robot whose candidates are all visited does not
bid; if no eligible robot of an ant can bid, each takes its nearest unvisited target as its
proposal (a dense pass, under a ``cond``). Free cycles: robot ``k`` starts at a uniformly random
target of its seed piece (the ``k``-th of ``m`` consecutive stretches of the Christofides tour),
so the starts are distinct and spread out.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from . import sampling as rng
from .sampling import NEG, argmax_last
from .types import ColonyConfig, ProblemArrays


def _starts(k_start, cfg: ColonyConfig, arrays: ProblemArrays, ant):
    """``(start, count, visited, n_steps, n_moves)``: each row's start slot and targets taken,
    the ants' visited flags (``ant``: each row's ant), the construction's steps and the moves it
    makes.

    Slots ``0..n_t-1`` hold the targets; the slots between them and the depot slot are padding
    (a bucketed width, :func:`sine_jax.layout.bucket`): visited from the start, never proposed.
    Free cycles: robot ``k`` starts at a uniformly random target of its seed piece (the ``k``-th
    stretch of the Christofides tour): distinct, and spread over the instance like the pieces.
    """
    A, m, W = cfg.n_ants, cfg.n_robots, cfg.width
    B = A * m
    S = W - int(cfg.has_depot)  # target slots 0..S-1
    n_t = arrays.size[0]
    pad = jnp.broadcast_to(~arrays.valid[0], (A, W))
    if cfg.has_depot:
        start = jnp.full((B,), W - 1, jnp.int32)
        count = jnp.zeros((B,), jnp.int32)
        return start, count, pad.at[:, W - 1].set(True), S, n_t
    piece = arrays.seed_tours  # (m, W) slots of each piece, -1 padding
    size = jnp.maximum((piece >= 0).sum(1), 1)
    u = jax.random.uniform(k_start, (A, m))
    pick = jnp.minimum((u * size).astype(jnp.int32), size - 1)
    start = piece[jnp.arange(m)[None, :], pick].reshape(B).astype(jnp.int32)
    count = jnp.ones((B,), jnp.int32)
    return start, count, pad.at[ant, start].set(True), S - m, n_t - m


def _propose(cfg: ColonyConfig, logit, cand, cl, cur, visited, ant, robot, g, greedy):
    """Each row's proposed next target (Gumbel-max over its unvisited targets, among its
    candidates with candidate lists) and whether it can bid (a candidate left)."""
    B = ant.shape[0]
    if cfg.n_cand > 0:
        c = cand[robot, cur]  # (B, K)
        vc = visited[ant[:, None], c]
        lc = jnp.where(vc, NEG, cl[robot, cur])
        j = argmax_last(lc + g)
        if cfg.greedy:
            j = jnp.where(greedy(), argmax_last(lc), j)
        prop = jnp.take_along_axis(c, j[:, None], 1)[:, 0]
        return prop, ~jnp.all(vc, axis=-1)
    row = jnp.where(visited[ant], NEG, logit[robot, cur])
    prop = argmax_last(row + g)
    if cfg.greedy:
        prop = jnp.where(greedy(), argmax_last(row), prop)
    return prop, jnp.ones((B,), bool)


def _eligible(cfg: ColonyConfig, count, lo_r, hi_r, remaining, ant):
    """Rows that may take a target under the size bounds: below ``hi``, and below ``lo`` once
    the remaining targets only just cover the robots still below theirs (per ant)."""
    A, m = cfg.n_ants, cfg.n_robots
    deficit = jnp.maximum(lo_r - count, 0).reshape(A, m).sum(1)[ant]
    return (count < hi_r) & ((remaining > deficit) | (count < lo_r))


def construct_joint(key, logit, cfg: ColonyConfig, arrays: ProblemArrays, greedy_q0=0.0, lam=1.0):
    """Build ``n_ants`` joint solutions: ``(n_ants, m, W)`` int32 local tours (slot 0 = start,
    ``-1`` padding), every target in exactly one robot's tour."""
    A, m, W = cfg.n_ants, cfg.n_robots, cfg.width
    B = A * m
    rows = jnp.arange(B)
    ant = rows // m
    robot = rows % m
    k_start, k_steps = jax.random.split(key)
    lo, hi = arrays.lo, arrays.hi
    D = arrays.dist  # (m, W, W)
    start, count, visited, n_steps, n_moves = _starts(k_start, cfg, arrays, ant)
    # position buffer: slot 0 = start
    tours = jnp.full((B, W), -1, jnp.int32).at[:, 0].set(start)
    length = jnp.zeros((B,), jnp.float32)  # closed length of the tour so far
    lo_r, hi_r = lo[robot], hi[robot]

    use_cand = cfg.n_cand > 0
    K = cfg.n_cand if use_cand else W
    cand = cl = None
    if use_cand:
        cand = arrays.cand[..., :K]  # (m, W, K)
        cl = jnp.take_along_axis(logit, cand, axis=2)  # (m, W, K)
    seed = rng.seed_words(k_steps)
    q_seed = rng.substream(seed, 0)
    lam = jnp.asarray(lam, jnp.float32)

    def step(carry, t):
        cur, count, length, visited, tours = carry
        g = rng.gumbel(seed, t, (B, K))
        prop, can = _propose(
            cfg,
            logit,
            cand,
            cl,
            cur,
            visited,
            ant,
            robot,
            g,
            lambda: rng.uniform(q_seed, t, (B,)) < greedy_q0,
        )
        eligible = _eligible(cfg, count, lo_r, hi_r, n_moves - t, ant)
        if use_cand:
            # an ant none of whose eligible robots can bid: nearest unvisited for all of them
            none = ~jnp.any((eligible & can).reshape(A, m), axis=1)[ant]

            def dense(prop):
                near = argmax_last(jnp.where(visited[ant], NEG, arrays.log_eta[robot, cur]))
                return jnp.where(none, near, prop)

            prop = jax.lax.cond(jnp.any(none & eligible), dense, lambda p: p, prop)
            can = can | none
        s0 = tours[:, 0]
        grow = D[robot, cur, prop] + D[robot, prop, s0] - D[robot, cur, s0]
        bid = jnp.where(eligible & can, grow + (1.0 - lam) * length, jnp.inf).reshape(A, m)
        win = jnp.argmin(bid, axis=1)  # (A,)
        moves = (robot == win[ant]) & (t < n_moves)
        nxt = jnp.where(moves, prop, cur)
        count = count + moves.astype(jnp.int32)
        length = length + jnp.where(moves, grow, 0.0)
        pos = count if cfg.has_depot else count - 1  # slot 0 holds the start
        tours = tours.at[rows, jnp.where(moves, pos, W)].set(nxt, mode="drop")
        mv_ant = jnp.where(moves, ant, A)
        visited = visited.at[mv_ant, nxt].set(True, mode="drop")
        return (nxt, count, length, visited, tours), None

    carry = (start, count, length, visited, tours)
    (_, _, _, _, tours), _ = jax.lax.scan(step, carry, jnp.arange(max(n_steps, 0)))
    return tours.reshape(A, m, W)
