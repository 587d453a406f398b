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
        dep = jnp.full((*t.shape[:-1], 1), S, jnp.int32)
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
