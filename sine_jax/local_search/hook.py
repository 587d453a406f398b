"""``local_search=`` inside any registered algorithm (device side).

Every iteration, the iteration's best ``cfg.ls_ants`` solutions are improved by
:func:`~sine_jax.local_search.core.local_search` under ``J(λ)`` (capped at ``cfg.ls_moves``
moves each), and so is the best-so-far. Colonies improve their ants in place, so the
pheromone update deposits the improved tours (the MMAS + LS recipe of Stützle & Hoos 2000);
the population searches (GA, SA) keep their population and improve the candidates for the
best-so-far. Moves between robots (relocate, swap, Or-opt, 2-opt*) are on with joint
allocation (``cfg.ls_inter``); with a fixed partition a robot can only hold its own subset, so
only the moves inside a route run.

The LS works on the colony's local tours through two maps built on the host
(:func:`~sine_jax.local_search.form.build_colony_ls`): ``arrays.ls_ids`` (local slot → LS node)
and ``arrays.ls_slot`` (LS node → local slot).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from ..objectives import device_objective, tour_lengths
from .core import local_search


def improve_tours(tours: jax.Array, arrays, lam, cfg) -> jax.Array:
    """``(B, m, W)`` local tours → the same tours after local search (never worse in J)."""
    ids_map = arrays.ls_ids

    def one(t):
        ids = jnp.where(t >= 0, jnp.take_along_axis(ids_map, jnp.maximum(t, 0), 1), -1)
        cnt = (t >= 0).sum(-1).astype(jnp.int32)
        s = local_search(ids, cnt, arrays.ls, lam, cfg.has_depot, inter=cfg.ls_inter, max_moves=cfg.ls_moves)
        return jnp.where(s.routes >= 0, arrays.ls_slot[jnp.maximum(s.routes, 0)], -1).astype(jnp.int32)

    return jax.vmap(one)(tours)


def _searched(tours, arrays, params, cfg):
    """``(B, m, W)`` tours after local search, with their lengths and J."""
    better = improve_tours(tours, arrays, params.lam, cfg)
    bl = tour_lengths(better, arrays)
    return better, bl, device_objective(bl, params, arrays.limit)


def improve_ants(tours, lengths, obj, arrays, params, cfg):
    """Improve the ``cfg.ls_ants`` best of ``(A, m, W)`` tours in place; returns
    ``(tours, lengths, obj)``."""
    n = min(cfg.ls_ants, tours.shape[0])
    top = jnp.argsort(obj)[:n]
    better, bl, bo = _searched(tours[top], arrays, params, cfg)
    keep = bo <= obj[top]  # the LS score carries a tiny tie-break on the total: guard J
    better = jnp.where(keep[:, None, None], better, tours[top])
    tours = tours.at[top].set(better)
    lengths = lengths.at[top].set(jnp.where(keep[:, None], bl, lengths[top]))
    obj = obj.at[top].set(jnp.where(keep, bo, obj[top]))
    return tours, lengths, obj


def polish_best(cands, best_tours, best_lengths, best_obj, arrays, params, cfg):
    """Local search on ``cands`` ``(B, m, W)`` (or ``None``) and the best-so-far; the best of them (by J)
    becomes the best-so-far if it is no worse. Returns ``(best_tours, best_lengths, best_obj)``."""
    pool = best_tours[None] if cands is None else jnp.concatenate([cands, best_tours[None]], axis=0)
    better, bl, bo = _searched(pool, arrays, params, cfg)
    i = jnp.argmin(bo)
    take = bo[i] <= best_obj
    return (
        jnp.where(take, better[i], best_tours),
        jnp.where(take, bl[i], best_lengths),
        jnp.where(take, bo[i], best_obj),
    )
