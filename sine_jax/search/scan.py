"""The chunked scan every driver runs: one compiled chunk serves every iteration budget."""

from __future__ import annotations

import jax
import jax.numpy as jnp


def masked_scan(step, state, n_iters, length: int, lockstep: bool = False):
    """``length`` calls of ``step(state) -> (state, (best, mean, iter_best))`` in one
    ``lax.scan``; calls once ``state.iteration >= n_iters`` are no-ops with NaN history, so one
    compiled chunk serves every budget. Shared by every driver (colonies, GA, SA, sine+).

    ``lockstep`` (static; ``ColonyConfig.lockstep``, set by ``solve_batch``): the runs of a
    ``vmap``-ed batch advance together, so every step is computed and kept with a ``where``
    instead of a ``cond``. Under ``vmap`` a ``cond`` with a batched predicate turns into that
    same select anyway, but it also marks every value the step closes over (the problem
    arrays) as batched, which defeats the construction's batch folding
    (``construct._folded``) and every inner ``cond``."""
    nan = jnp.float32(jnp.nan)

    def skip(s):
        return s, (s.best_obj, nan, nan)

    def body(s, _):
        if not lockstep:
            return jax.lax.cond(s.iteration < n_iters, step, skip, s)
        active = s.iteration < n_iters
        new, out = step(s)
        return jax.tree.map(lambda a, b: jnp.where(active, a, b), (new, out), skip(s))

    return jax.lax.scan(body, state, None, length=length)
