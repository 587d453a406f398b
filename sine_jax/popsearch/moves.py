"""Batched permutation operators on local tours (pure jnp; DEVICE).

A local tour is a ``(W,)`` int32 row in the colony's format: slot ids, position 0 the start
(the depot slot ``W−1`` with depots), ``-1`` padding after the ``L`` real positions
(``L = size`` for free cycles, ``size + 1`` with a depot), closed implicitly. All moves keep
position 0 fixed, so the depot stays first. A *genome* (GA) is the ``(S,)`` order of a robot's
``s`` target slots, padded with the identity (``g[p] = p`` for ``p ≥ s``).

Every function works on one row and is ``vmap``-ed by its callers; random positions come from
the key passed in, so everything is deterministic per key.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp


# --------------------------------------------------------------------------- genomes
def random_genomes(key, size: jax.Array, n: int, S: int) -> jax.Array:
    """``(n, m, S)`` uniformly random genomes: robot ``k``'s first ``size[k]`` positions hold a
    permutation of ``0..size[k]−1``, the rest the identity."""
    m = size.shape[0]
    pos = jnp.arange(S)
    u = jax.random.uniform(key, (n, m, S))
    u = jnp.where(pos[None, None, :] < size[None, :, None], u, 2.0 + pos)  # padding sorts last, in order
    return jnp.argsort(u, axis=-1).astype(jnp.int32)


def genomes_to_tours(genomes: jax.Array, size: jax.Array, has_depot: bool) -> jax.Array:
    """``(..., m, S)`` genomes → ``(..., m, W)`` local tours (depot slot ``W−1 = S`` first)."""
    S = genomes.shape[-1]
    pos = jnp.arange(S)
    t = jnp.where(pos < size[:, None], genomes, -1)
    if has_depot:
        dep = jnp.full(t.shape[:-1] + (1,), S, jnp.int32)
        t = jnp.concatenate([dep, t], axis=-1)
    return t.astype(jnp.int32)


def ox1(key, p1: jax.Array, p2: jax.Array, s) -> jax.Array:
    """Order crossover OX1 (Davis 1985) of two genomes of length ``s`` (``(S,)`` rows) at a
    random segment ``0 ≤ a < b ≤ s`` (see :func:`ox1_segment`)."""
    s = jnp.maximum(s, 1)
    kx, ky = jax.random.split(key)
    x = jax.random.randint(kx, (), 0, s)
    y = jax.random.randint(ky, (), 0, s)
    return ox1_segment(p1, p2, s, jnp.minimum(x, y), jnp.maximum(x, y) + 1)


def ox1_segment(p1: jax.Array, p2: jax.Array, s, a, b) -> jax.Array:
    """OX1 with the segment ``[a, b)``: copy ``p1[a:b]``; fill the other positions, cyclically
    from ``b``, with ``p2``'s remaining elements in ``p2``'s cyclic order from ``b``."""
    S = p1.shape[0]
    s = jnp.maximum(s, 1)
    pos = jnp.arange(S)
    seg = (pos >= a) & (pos < b)
    in_seg = jnp.zeros((S,), bool).at[p1].set(seg)  # value v is in the copied segment
    q = p2[(b + pos) % s]
    keep = (pos < s) & ~in_seg[q]
    kept = q[jnp.argsort(~keep, stable=True)]
    cnt = s - (b - a)
    dest = jnp.where(pos < cnt, (b + pos) % s, S)
    child = jnp.where(seg, p1, pos)
    return child.at[dest].set(kept, mode="drop").astype(jnp.int32)


def inversion(key, g: jax.Array, s) -> jax.Array:
    """Inversion mutation: reverse ``g[a..b]`` for random ``0 ≤ a ≤ b < s``."""
    S = g.shape[0]
    s = jnp.maximum(s, 1)
    kx, ky = jax.random.split(key)
    x = jax.random.randint(kx, (), 0, s)
    y = jax.random.randint(ky, (), 0, s)
    a, b = jnp.minimum(x, y), jnp.maximum(x, y)
    pos = jnp.arange(S)
    return g[jnp.where((pos >= a) & (pos <= b), a + b - pos, pos)]


# --------------------------------------------------------------------------- tour moves
def n_real(tour: jax.Array) -> jax.Array:
    """Real positions ``L`` of a local tour row."""
    return (tour >= 0).sum()


def two_opt_delta(tour, d, i, j, L):
    """Length change of reversing positions ``i..j`` (``1 ≤ i < j ≤ L−1``) of a closed tour;
    ``d(a, b)`` returns the distance between slots (a callable, so no matrix is gathered)."""
    a, b = tour[i - 1], tour[i]
    c, e = tour[j], tour[(j + 1) % L]
    return d(a, c) + d(b, e) - d(a, b) - d(c, e)


def two_opt_apply(tour, i, j):
    """Reverse positions ``i..j`` (index remap)."""
    pos = jnp.arange(tour.shape[0])
    return tour[jnp.where((pos >= i) & (pos <= j), i + j - pos, pos)]


def relocate_delta(tour, d, i, j, L):
    """Length change of moving the node at position ``i`` (``≥ 1``) to just after position
    ``j ∉ {i−1, i}`` (positions of the tour before the move); ``d`` as in :func:`two_opt_delta`."""
    x, p, q = tour[i], tour[i - 1], tour[(i + 1) % L]
    u, v = tour[j], tour[(j + 1) % L]
    return d(p, q) - d(p, x) - d(x, q) + d(u, x) + d(x, v) - d(u, v)


def relocate_apply(tour, i, j):
    """Move position ``i`` to just after position ``j`` (index remap)."""
    pos = jnp.arange(tour.shape[0])
    fwd = jnp.where((pos >= i) & (pos < j), pos + 1, jnp.where(pos == j, i, pos))  # j > i
    bwd = jnp.where(pos == j + 1, i, jnp.where((pos >= j + 2) & (pos <= i), pos - 1, pos))  # j < i
    return tour[jnp.where(j > i, fwd, bwd)]


def two_opt_descent(tour: jax.Array, d: jax.Array, max_steps: int) -> jax.Array:
    """Best-improvement 2-opt on one closed local tour until no move gains more than a relative
    1e-6 or ``max_steps`` moves were made. ``d`` is the block's ``(W, W)`` distance matrix."""
    W = tour.shape[0]
    L = n_real(tour)
    pos = jnp.arange(W)
    ii, jj = pos[:, None], pos[None, :]
    ok = (ii >= 1) & (jj > ii) & (jj <= L - 1)

    def gains(t):
        f = jnp.where(t >= 0, t, t[0])
        prev = f[jnp.maximum(pos - 1, 0)]
        nxt = f[(pos + 1) % jnp.maximum(L, 1)]
        g = (
            d[prev[:, None], f[None, :]]
            + d[f[:, None], nxt[None, :]]
            - d[prev, f][:, None]
            - d[f, nxt][None, :]
        )
        return jnp.where(ok, g, jnp.inf)

    def length(t):
        f = jnp.where(t >= 0, t, t[0])
        return d[f, jnp.roll(f, -1)].sum()

    def cond(c):
        t, k, go = c
        return go & (k < max_steps)

    def body(c):
        t, k, _ = c
        g = gains(t)
        flat = jnp.argmin(g)
        i, j = flat // W, flat % W
        better = g[i, j] < -1e-6 * jnp.maximum(length(t), 1e-12)
        return jnp.where(better, two_opt_apply(t, i, j), t), k + 1, better

    t, _, _ = jax.lax.while_loop(cond, body, (tour, jnp.int32(0), L >= 4))
    return t
