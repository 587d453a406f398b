"""Pheromone rules and engine hooks of the paper's baselines.

Every rule works on the local-block pheromone ``τ (m, W, W)`` (DL-ACO: ``(C, m, W, W)``, one
block set per sub-colony) and is *per robot*: with a fixed partition the ``m`` sub-TSPs are
independent and ``J = λ·Σ L_k + (1−λ)·max L_k`` is monotone in every ``L_k``, so "iteration
best", "worst" and "best-so-far" are taken per robot by ``L_k`` (the view SINE's own deposit
``Q/L_k`` takes). Each rule keeps its own per-robot best-so-far (:class:`BestSoFar`); the
engine's best-so-far (by ``J``, the reported solution) is unchanged.

Formulas and sources are in each docstring and in ``docs/baselines.md``. ``ρ`` is always the
rate that is *lost* ("(1 − ρ) is kept").
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from .base import Batch, Rule, edge_deposit
from .rules import TAU_FLOOR

TINY_LEN = 1e-12


# --------------------------------------------------------------------------- helpers
class BestSoFar(NamedTuple):
    """Per-robot best tours seen by a rule."""

    tours: jax.Array  # (m, W) int32
    lengths: jax.Array  # (m,) float32 (+inf before the first iteration)


def layer2_start(n_iters) -> jax.Array:
    """First iteration of DL-ACO's second layer: ``⌊T/2⌋``."""
    return n_iters // 2


def best_init(arrays) -> BestSoFar:
    """Empty tracker (the seed tours are only placeholders; their length is +inf)."""
    return BestSoFar(arrays.seed_tours, jnp.full(arrays.size.shape, jnp.inf, jnp.float32))


def best_update(bs: BestSoFar, tours: jax.Array, lengths: jax.Array) -> tuple[BestSoFar, jax.Array]:
    """Replace robot ``k``'s best where ``lengths[k]`` is shorter; returns the tracker and the
    ``(m,)`` improved mask."""
    imp = lengths < bs.lengths
    return BestSoFar(jnp.where(imp[:, None], tours, bs.tours), jnp.where(imp, lengths, bs.lengths)), imp


def pick(tours: jax.Array, lengths: jax.Array, idx: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Robot ``k``'s tour of ant ``idx[k]``: ``tours (A, m, W)``, ``lengths (A, m)`` →
    ``(m, W)``, ``(m,)``."""
    m = idx.shape[0]
    r = jnp.arange(m)
    return tours[idx, r], lengths[idx, r]


def iter_best(batch: Batch) -> tuple[jax.Array, jax.Array]:
    """Per-robot iteration-best tours and lengths (argmin over ants of ``L_k``)."""
    return pick(batch.tours, batch.lengths, jnp.argmin(batch.lengths, axis=0))


def iter_worst(batch: Batch) -> tuple[jax.Array, jax.Array]:
    """Per-robot iteration-worst tours and lengths."""
    return pick(batch.tours, batch.lengths, jnp.argmax(batch.lengths, axis=0))


def n_nodes(arrays) -> jax.Array:
    """``(m,)`` float32 real nodes per block (targets, plus the depot when there is one)."""
    return arrays.valid.sum(-1).astype(jnp.float32)


def real_edges(arrays) -> jax.Array:
    """``(m, W, W)`` bool: both endpoints real and distinct."""
    v = arrays.valid
    W = v.shape[-1]
    return v[:, :, None] & v[:, None, :] & ~jnp.eye(W, dtype=bool)[None]


def tour_edges(tours: jax.Array, width: int) -> jax.Array:
    """``(m, W, W)`` bool indicator of the (undirected) edges of one solution ``(m, W)``."""
    m = tours.shape[0]
    return edge_deposit(tours[None], jnp.ones((1, m), jnp.float32), width) > 0


def deposit(tours: jax.Array, weights: jax.Array, width: int) -> jax.Array:
    """``Σ w·E`` of one solution ``(m, W)`` with per-robot weights ``(m,)``."""
    return edge_deposit(tours[None], weights[None], width)


def safe_len(lengths: jax.Array) -> jax.Array:
    return jnp.maximum(lengths, TINY_LEN)


def mmas_bounds(best_len: jax.Array, arrays, params, scale=1.0) -> tuple[jax.Array, jax.Array]:
    """MAX–MIN trail limits per block (Stützle & Hoos 2000; ACOTSP ``update_trail_min``).

    ``τ_max = scale·Q / (ρ·L_bs)`` and
    ``τ_min = τ_max·(1 − p_dec) / ((avg − 1)·p_dec)``, ``p_dec = p_best^(1/n)``, ``avg = n/2``
    (``n`` = real nodes of the block; ``avg − 1`` floored at 1 and ``τ_min ≤ τ_max`` for tiny
    blocks). ``scale`` is 1 for a single depositing ant (MMAS).
    """
    tmax = scale * params.Q / (params.rho * safe_len(best_len))
    n = n_nodes(arrays)
    p_dec = params.p_best ** (1.0 / jnp.maximum(n, 1.0))
    avg = jnp.maximum(n / 2.0 - 1.0, 1.0)
    tmin = tmax * (1.0 - p_dec) / (avg * jnp.maximum(p_dec, 1e-12))
    tmin = jnp.minimum(jnp.maximum(tmin, TAU_FLOOR), tmax)
    return tmax, tmin


def clip_blocks(tau: jax.Array, lo: jax.Array, hi: jax.Array, arrays) -> jax.Array:
    """Clip every real edge of block ``k`` to ``[lo_k, hi_k]`` (padding entries untouched)."""
    c = jnp.clip(tau, lo[:, None, None], hi[:, None, None])
    return jnp.where(real_edges(arrays), c, tau)


def branching_factor(tau: jax.Array, arrays, lam: float = 0.05) -> jax.Array:
    """ACOTSP ``node_branching``: per block, the mean over real nodes ``i`` of
    ``#{j : τ_ij > τ_min,i + λ(τ_max,i − τ_min,i)}``, divided by 2 (so a converged matrix, two
    strong edges per node, gives 1). Returns ``(m,)``."""
    real = real_edges(arrays)
    big = jnp.where(real, tau, -jnp.inf).max(-1)
    small = jnp.where(real, tau, jnp.inf).min(-1)
    cut = small + lam * (big - small)
    cnt = (real & (tau > cut[..., None])).sum(-1).astype(jnp.float32)  # (m, W)
    rows = arrays.valid
    return jnp.where(rows, cnt, 0.0).sum(-1) / jnp.maximum(rows.sum(-1), 1) / 2.0


def row_entropy(tau: jax.Array, arrays) -> jax.Array:
    """Mean normalised row entropy of τ over all real rows, in ``[0, 1]`` (scalar).

    ``p_ij = τ_ij / Σ_{l≠i} τ_il`` over the real ``j ≠ i`` of the block,
    ``H_i = −Σ_j p_ij log p_ij / log(n − 1)``; blocks with fewer than 3 real nodes (no choice)
    are left out. (The "information entropy" of the paper's label.)
    """
    real = real_edges(arrays)
    t = jnp.where(real, tau, 0.0)
    p = t / jnp.maximum(t.sum(-1, keepdims=True), 1e-30)
    h = -jnp.where(p > 0, p * jnp.log(jnp.where(p > 0, p, 1.0)), 0.0).sum(-1)  # (m, W)
    n = n_nodes(arrays)
    norm = jnp.log(jnp.maximum(n - 1.0, 2.0))
    use = arrays.valid & (n >= 3)[:, None]
    hn = h / norm[:, None]
    return jnp.where(use, hn, 0.0).sum() / jnp.maximum(use.sum(), 1)


def _real_fill(tau: jax.Array, value: jax.Array, arrays) -> jax.Array:
    """τ with every real edge of block ``k`` set to ``value[k]``."""
    return jnp.where(real_edges(arrays), jnp.broadcast_to(value[:, None, None], tau.shape), tau)


# --------------------------------------------------------------------------- τ0 hooks
def tau_init_mmas(tau, arrays, params, cfg):
    """MMAS start ``τ0 = τ_max = Q / (ρ·L_nn)`` per block (ACOTSP: ``trail_0 = 1/(ρ·L_nn)``)."""
    return _real_fill(tau, params.Q / (params.rho * safe_len(arrays.nn_lengths)), arrays).astype(jnp.float32)


def acs_tau0(arrays, params) -> jax.Array:
    """ACS ``τ0 = Q / (n·L_nn)`` per block (Dorigo & Gambardella 1997): ``(m,)``."""
    return params.Q / (jnp.maximum(n_nodes(arrays), 1.0) * safe_len(arrays.nn_lengths))


def tau_init_acs(tau, arrays, params, cfg):
    """ACS start: every real edge at ``τ0 = Q / (n·L_nn)``."""
    return _real_fill(tau, acs_tau0(arrays, params), arrays).astype(jnp.float32)


def knn_mask(arrays, k: int = 10) -> jax.Array:
    """``(m, W, W)`` bool: ``j`` among the ``k`` nearest real neighbours of ``i`` or vice versa."""
    real = real_edges(arrays)
    W = real.shape[-1]
    kk = min(k, W - 1)
    d = jnp.where(real, arrays.dist, jnp.inf)
    _, idx = jax.lax.top_k(-d, kk)  # (m, W, kk)
    m = d.shape[0]
    hit = jnp.zeros((m, W, W), bool)
    mi = jnp.arange(m)[:, None, None]
    ii = jnp.arange(W)[None, :, None]
    hit = hit.at[mi, ii, idx].set(True)
    return (hit | jnp.swapaxes(hit, 1, 2)) & real


def tau_init_ieaco(tau, arrays, params, cfg):
    """IE-ACO non-uniform start (our TSP form):
    ``τ0_ij = τ_base·(1 + c·1[j ∈ kNN_10(i) or i ∈ kNN_10(j)])``, ``τ_base = Q/(ρ·L_nn)``,
    ``c = Params.knn_boost``."""
    base = params.Q / (params.rho * safe_len(arrays.nn_lengths))
    t = _real_fill(tau, base, arrays)
    return jnp.where(knn_mask(arrays), t * (1.0 + params.knn_boost), t).astype(jnp.float32)


# --------------------------------------------------------------------------- schedules
def progress(iteration, n_iters) -> jax.Array:
    """``t / (T − 1)`` in ``[0, 1]`` (0 for a one-iteration run)."""
    return jnp.clip(iteration / jnp.maximum(n_iters - 1, 1), 0.0, 1.0).astype(jnp.float32)


def schedule_ieaco(params, state, arrays, n_iters):
    """IE-ACO schedules (Li, Wei & Wu 2025 name the strategies,
    the closed forms are ours):

    * ε-greedy: ``ε_t = ε_s + (ε_e − ε_s)·t/(T−1)``, greedy share ``q0_t = 1 − ε_t``;
    * exponents: ``α_t = α + (α_e − α)·t/(T−1)``, ``β_t = β + (β_e − β)·t/(T−1)``;
    * entropy-controlled evaporation ``ρ_t = ρ_min + (ρ_max − ρ_min)·H̄(τ_t)``
      (:func:`row_entropy`; a flat matrix forgets fast, a converged one slowly).
    """
    f = progress(state.iteration, n_iters)
    eps = params.eps_start + (params.eps_end - params.eps_start) * f
    return params._replace(
        q0=1.0 - eps,
        alpha=params.alpha + (params.alpha_end - params.alpha) * f,
        beta=params.beta + (params.beta_end - params.beta) * f,
        rho=params.rho_min + (params.rho_max - params.rho_min) * row_entropy(state.tau, arrays),
    )


# --------------------------------------------------------------------------- rules
def rank_deposit() -> Rule:
    """AS_rank deposit (Bullnheimer, Hartl & Strauss 1999; ACOTSP ``ras_update``; note §3):

    ``Δτ = Σ_{r=1}^{w−1} (w − r)·Q/L_(r)·E_(r) + w·Q/L_bs·E_bs``, ``w = Params.n_rank`` (6),
    ranks per robot by ``L_k`` over this iteration's ants, ``bs`` the per-robot best-so-far.
    Use after :func:`~sine_jax.pheromone.rules.evaporate`.
    """

    def init(tau, arrays, params):
        return best_init(arrays)

    def update(tau, bs, batch: Batch, arrays, params):
        bs, _ = best_update(bs, *iter_best(batch))
        rank = jnp.argsort(jnp.argsort(batch.lengths, axis=0, stable=True), axis=0, stable=True)
        w = jnp.maximum(params.n_rank - 1.0 - rank, 0.0) * params.Q / safe_len(batch.lengths)
        W = tau.shape[-1]
        d = edge_deposit(batch.tours, w, W) + deposit(
            bs.tours, params.n_rank * params.Q / safe_len(bs.lengths), W
        )
        return tau + d, bs

    return Rule(init, update)


class MMASState(NamedTuple):
    best: BestSoFar  # per-robot best-so-far (sets τ_max)
    restart_best: BestSoFar  # per-robot best since the last restart
    since: jax.Array  # (m,) int32 iterations since the restart-best improved
    restarts: jax.Array  # (m,) int32 restarts so far (diagnostic)


def mmas(u_gb: int = 25, branch_fac: float = 1.00001, branch_lambda: float = 0.05) -> Rule:
    """MAX–MIN Ant System update (Stützle & Hoos 2000; ACOTSP ``mmas_update``,
    ``check_pheromone_trail_limits``, restart in ``search_control_and_statistics``; note §4).

    After evaporation: one ant per robot deposits ``Q/L_sel`` on its tour, ``sel`` = the
    iteration-best, or the restart-best every ``u_gb``-th iteration (``u_gb = 25``, ACOTSP
    without local search); then clip to ``[τ_min, τ_max]`` (:func:`mmas_bounds`, ``L_bs`` the
    per-robot best-so-far). Restart (PTS with δ = 1): block ``k`` is reset to ``τ_max`` when its
    λ-branching factor (λ = 0.05) is below 1.00001 and its restart-best has not improved for more
    than ``Params.stall`` iterations (ACOTSP: 250). Start at ``τ_max`` (:func:`tau_init_mmas`).
    """

    def init(tau, arrays, params):
        m = arrays.size.shape[0]
        z = jnp.zeros((m,), jnp.int32)
        return MMASState(best_init(arrays), best_init(arrays), z, z)

    def update(tau, st: MMASState, batch: Batch, arrays, params):
        ib_t, ib_l = iter_best(batch)
        best, _ = best_update(st.best, ib_t, ib_l)
        rb, rb_imp = best_update(st.restart_best, ib_t, ib_l)
        since = jnp.where(rb_imp, 0, st.since + 1)
        use_rb = (batch.iteration + 1) % u_gb == 0
        sel_t = jnp.where(use_rb, rb.tours, ib_t)
        sel_l = jnp.where(use_rb, rb.lengths, ib_l)
        W = tau.shape[-1]
        tau = tau + deposit(sel_t, params.Q / safe_len(sel_l), W)
        tmax, tmin = mmas_bounds(best.lengths, arrays, params)
        tau = clip_blocks(tau, tmin, tmax, arrays)
        stuck = (branching_factor(tau, arrays, branch_lambda) < branch_fac) & (since > params.stall)
        tau = jnp.where(stuck[:, None, None] & real_edges(arrays), tmax[:, None, None], tau)
        rb = BestSoFar(rb.tours, jnp.where(stuck, jnp.inf, rb.lengths))
        since = jnp.where(stuck, 0, since)
        return tau, MMASState(best, rb, since, st.restarts + stuck.astype(jnp.int32))

    return Rule(init, update)


def acs_global() -> Rule:
    """ACS global update (Dorigo & Gambardella 1997; ACOTSP ``global_acs_pheromone_update``;
    note §5): only on the per-robot best-so-far tour's edges,
    ``τ_ij ← (1 − ρ)·τ_ij + ρ·Q/L_bs``; no evaporation elsewhere (the local update
    ``τ ← (1 − ξ)τ + ξτ0`` runs during construction, :mod:`sine_jax.colony.construct_acs`)."""

    def init(tau, arrays, params):
        return best_init(arrays)

    def update(tau, bs, batch: Batch, arrays, params):
        bs, _ = best_update(bs, *iter_best(batch))
        e = tour_edges(bs.tours, tau.shape[-1])
        val = (1.0 - params.rho) * tau + params.rho * (params.Q / safe_len(bs.lengths))[:, None, None]
        return jnp.where(e, val, tau), bs

    return Rule(init, update)


def ieaco_update() -> Rule:
    """IE-ACO dynamic global update, our TSP form of Li, Wei & Wu (2025) strategy 5:

    after evaporation with the entropy-controlled ``ρ_t`` (:func:`schedule_ieaco`),
    ``τ ← τ + Q/L_ib·E_ib + Q/L_bs·E_bs``; then the Best–Worst AS penalty (Cordón et al. 2000,
    note §6) ``τ ← τ·(1 − ρ_t·E_iw·(1 − E_bs))`` on the iteration-worst tour's edges that are not
    in the best-so-far, and clipping to the MMAS limits ``[τ_min, τ_max]`` with ``ρ_t``. All per
    robot.
    """

    def init(tau, arrays, params):
        return best_init(arrays)

    def update(tau, best, batch: Batch, arrays, params):
        W = tau.shape[-1]
        ib_t, ib_l = iter_best(batch)
        best, _ = best_update(best, ib_t, ib_l)
        tau = (
            tau
            + deposit(ib_t, params.Q / safe_len(ib_l), W)
            + deposit(best.tours, params.Q / safe_len(best.lengths), W)
        )
        iw_t, _ = iter_worst(batch)
        bad = tour_edges(iw_t, W) & ~tour_edges(best.tours, W)
        tau = jnp.where(bad, tau * (1.0 - params.rho), tau)
        tmax, tmin = mmas_bounds(best.lengths, arrays, params)
        tau = clip_blocks(tau, tmin, tmax, arrays)
        return tau, best

    return Rule(init, update)


class SmoothState(NamedTuple):
    best: BestSoFar
    since: jax.Array  # (m,) int32 iterations since robot k's best-so-far improved
    smoothings: jax.Array  # (m,) int32 (diagnostic)


def smooth_bounds() -> Rule:
    """Bounded trails with pheromone-trail smoothing (PTS, Stützle & Hoos 2000) grafted on the
    AS deposit — our substitute for "Smooth ACO" (the cited rule was not found).

    After the AS update, clip to ``[τ_min, τ_max]`` with ``τ_max = A·Q/(ρ·L_bs)`` (the MMAS
    bound scaled to ``A`` depositing ants: the limit of a trail every ant deposits ``Q/L_bs``
    on) and ``τ_min`` from the MMAS formula; when robot ``k``'s best-so-far has not improved for
    ``Params.stall`` iterations (50), smooth its block, ``τ ← τ + δ·(τ_max − τ)`` (``δ =
    Params.delta`` = 0.5), and restart the count.
    """

    def init(tau, arrays, params):
        m = arrays.size.shape[0]
        z = jnp.zeros((m,), jnp.int32)
        return SmoothState(best_init(arrays), z, z)

    def update(tau, st: SmoothState, batch: Batch, arrays, params):
        best, imp = best_update(st.best, *iter_best(batch))
        since = jnp.where(imp, 0, st.since + 1)
        A = batch.tours.shape[0]
        tmax, tmin = mmas_bounds(best.lengths, arrays, params, scale=float(A))
        tau = clip_blocks(tau, tmin, tmax, arrays)
        do = since >= params.stall
        smoothed = tau + params.delta * (tmax[:, None, None] - tau)
        tau = jnp.where(do[:, None, None] & real_edges(arrays), smoothed, tau)
        since = jnp.where(do, 0, since)
        return tau, SmoothState(best, since, st.smoothings + do.astype(jnp.int32))

    return Rule(init, update)


def make_tau_init_dl(n_colonies: int = 2):
    """DL-ACO start: one copy of the AS τ0 per sub-colony, scaled to its ``A/C`` ants:
    ``τ (C, m, W, W)``."""

    def tau_init_dl(tau, arrays, params, cfg):
        return jnp.stack([tau / n_colonies] * n_colonies).astype(jnp.float32)

    return tau_init_dl


class DLState(NamedTuple):
    colony_best: BestSoFar  # tours (C, m, W), lengths (C, m): per-colony, per-robot best-so-far
    best: BestSoFar  # overall per-robot best-so-far


def dl_aco() -> Rule:
    """DL-ACO, our substitute built from documented parts (the cited paper, Yang et
    al. 2018, names the two layers but its equations were not found). Works on
    ``τ (C, m, W, W)``, ants split into ``C`` colonies (:mod:`sine_jax.colony.construct_dl`).

    * Layer 1, ``t < T/2`` — parallel elitist AS (PEACO ≈ island-model EAS, Dorigo et al.
      1996): per colony ``τ_c ← (1−ρ)τ_c + Σ_{a ∈ c} Q/L_a·E_a + e·Q/L_bs,c·E_bs,c``
      (``e = Params.elite``, default 25 = the colony size at 50 ants); every
      ``M = Params.migrate`` (20) iterations each colony also receives ``e·Q/L_gb·E_gb`` on the
      overall best. At the end of layer 1 every colony's τ becomes MMAS-style: ``τ_max`` on the
      overall best's edges, ``τ_min`` elsewhere (:func:`mmas_bounds`).
    * Layer 2, ``t ≥ T/2`` — local optimisation: one shared τ, iteration-best MMAS
      ``τ ← (1−ρ)τ + Q/L_ib·E_ib`` clipped to ``[τ_min, τ_max]``, where the iteration-best tour
      has been improved by 2-opt in construction.

    All bests are per robot.
    """

    def init(tau, arrays, params):
        C = tau.shape[0]
        b = best_init(arrays)
        cb = BestSoFar(jnp.stack([b.tours] * C), jnp.stack([b.lengths] * C))
        return DLState(cb, b)

    def update(tau, st: DLState, batch: Batch, arrays, params):
        C, m, W = tau.shape[0], tau.shape[1], tau.shape[-1]
        A = batch.tours.shape[0]
        tours = batch.tours.reshape(C, A // C, m, W)
        lengths = batch.lengths.reshape(C, A // C, m)
        idx = jnp.argmin(lengths, axis=1)  # (C, m)
        ci = jnp.arange(C)[:, None]
        r = jnp.arange(m)[None, :]
        c_t, c_l = tours[ci, idx, r], lengths[ci, idx, r]  # (C, m, W), (C, m)
        imp = c_l < st.colony_best.lengths
        cb = BestSoFar(
            jnp.where(imp[..., None], c_t, st.colony_best.tours), jnp.where(imp, c_l, st.colony_best.lengths)
        )
        ib_t, ib_l = iter_best(batch)
        best, _ = best_update(st.best, ib_t, ib_l)
        t = batch.iteration
        T1 = layer2_start(batch.n_iters)
        tmax, tmin = mmas_bounds(best.lengths, arrays, params)
        real = real_edges(arrays)
        gb_w = params.elite * params.Q / safe_len(best.lengths)

        def layer1(tau):
            ev = jnp.maximum((1.0 - params.rho) * tau, TAU_FLOOR)
            d = jax.vmap(edge_deposit, in_axes=(0, 0, None))(tours, params.Q / safe_len(lengths), W)
            d = d + jax.vmap(deposit, in_axes=(0, 0, None))(
                cb.tours, params.elite * params.Q / safe_len(cb.lengths), W
            )
            period = jnp.maximum(jnp.round(params.migrate), 1.0).astype(jnp.int32)
            mig = (t + 1) % period == 0
            d = d + jnp.where(mig, deposit(best.tours, gb_w, W), 0.0)[None]
            new = ev + d
            e = tour_edges(best.tours, W)
            start2 = jnp.where(real, jnp.where(e, tmax[:, None, None], tmin[:, None, None]), new[0])
            return jnp.where(t + 1 == T1, jnp.broadcast_to(start2, new.shape), new)

        def layer2(tau):
            t0 = jnp.maximum((1.0 - params.rho) * tau[0], TAU_FLOOR)
            t0 = clip_blocks(t0 + deposit(ib_t, params.Q / safe_len(ib_l), W), tmin, tmax, arrays)
            return jnp.broadcast_to(t0, tau.shape)

        tau = jax.lax.cond(t < T1, layer1, layer2, tau)
        return tau, DLState(cb, best)

    return Rule(init, update)
