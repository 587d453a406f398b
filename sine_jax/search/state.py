"""The best-so-far every driver keeps (colonies, GA, SA, sine+)."""

from __future__ import annotations

import jax.numpy as jnp


def keep_best(best_tours, best_lengths, best_obj, tours, lengths, obj):
    """Fold a batch of solutions ``(B, m, W)`` scored ``obj (B,)`` into the best-so-far.

    Returns ``(best_tours, best_lengths, best_obj, improved, ib)`` with ``ib`` the batch's best
    (strict improvement only: ties keep the earlier solution). Every driver uses it."""
    ib = jnp.argmin(obj)
    improved = obj[ib] < best_obj
    return (
        jnp.where(improved, tours[ib], best_tours),
        jnp.where(improved, lengths[ib], best_lengths),
        jnp.where(improved, obj[ib], best_obj),
        improved,
        ib,
    )
