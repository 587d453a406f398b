"""What the GA and SA drivers share: best-so-far bookkeeping and the chunked scan."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from ..local_search.hook import polish_best
from ..objectives import device_objective
from ..search.scan import masked_scan
from ..search.state import keep_best


def track_best(state, tours: jax.Array, lengths: jax.Array, params, arrays, cfg=None):
    """Score ``(P, m, W)`` tours by ``J(λ)`` and fold the best into ``state``'s best-so-far.

    With ``local_search=`` (``cfg.ls_ants > 0``) the ``ls_ants`` best individuals and the
    best-so-far are improved by local search first (the population itself is left as is; the
    initial population is not searched, its best is at the first generation).
    Returns ``(best_tours, best_lengths, best_obj, (best_obj, mean_obj, iter_best_obj))``.
    """
    obj = device_objective(lengths, params, arrays.limit)
    bt, bl, bo, _, ib = keep_best(state.best_tours, state.best_lengths, state.best_obj, tours, lengths, obj)
    if cfg is not None and cfg.ls_ants > 0:
        # The pool is the top individuals (the iteration best among them) and the previous
        # best-so-far, each searched once; the raw iteration best still counts if the
        # search made it worse (the LS score's tie-break on the total may trade a hair of J).
        top = jnp.argsort(obj)[: min(cfg.ls_ants, obj.shape[0])]
        pt, pl, po = polish_best(
            tours[top], state.best_tours, state.best_lengths, state.best_obj, arrays, params, cfg
        )
        raw = bo < po
        bt, bl, bo = jnp.where(raw, bt, pt), jnp.where(raw, bl, pl), jnp.where(raw, bo, po)
    return bt, bl, bo, (bo, obj.mean(), obj[ib])


def run_chunk(iteration, state, arrays, params, n_iters, cfg, spec):
    """``cfg.chunk`` iterations of ``iteration`` in one ``lax.scan``; iterations at or past
    ``n_iters`` are no-ops (:func:`sine_jax.search.scan.masked_scan`)."""
    step = lambda s: iteration(s, arrays, params, n_iters, cfg, spec)  # noqa: E731
    return masked_scan(step, state, n_iters, cfg.chunk, cfg.lockstep)
