"""Simulated annealing, ``n_ants`` independent chains batched on device.

Kirkpatrick, Gelatt & Vecchi (1983). Each chain is a full solution on the fixed partition;
every (chain, robot) pair anneals its own tour. One solver *iteration* is one temperature
level of ``moves`` proposals per (chain, robot) (default: the block width ``W``, before
bucketing), all pairs
in parallel:

* move: with probability ½ a 2-opt move (reverse positions ``i..j``) or a relocate move (one
  target moved elsewhere in the same route), positions uniform; ``Δ`` from four / six distance
  look-ups; position 0 (the start, or the depot) stays fixed;
* Metropolis: accept when ``Δ ≤ 0`` or ``U < exp(−Δ/T)``;
* geometric cooling ``T_t = T0·r^(t/(T−1))`` with ``r = Params.temp_end`` (1e-3), i.e. a
  constant factor per level that ends at ``r·T0`` whatever the budget;
* ``T0`` per (chain, robot) from a pilot of 100 random moves of the initial tour:
  ``T0 = −mean(Δ⁺)/ln(p0)``, ``p0 = Params.accept0`` (0.8) the initial uphill acceptance.

Chains start from uniformly random tours. The best-so-far is checked at the end of each level
(its current solutions); lengths are re-summed exactly there, so accepted ``Δ`` do not drift.
Deterministic per seed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import jax
import jax.numpy as jnp

from .._ranges import Range, check_fields
from ..local_search.moves import relocate_apply, relocate_delta, two_opt_apply, two_opt_delta
from ..objectives import check_lam_mu, tour_lengths
from . import base
from .moves import genomes_to_tours, random_genomes

PILOT = 100


class SAState(NamedTuple):
    """Evolving arrays of one SA run (``best_*`` as in the colony State)."""

    tours: jax.Array  # (A, m, W) int32 current local tours of every chain
    lengths: jax.Array  # (A, m) float32
    temp0: jax.Array  # (A, m) float32 initial temperature per chain and robot
    best_tours: jax.Array  # (m, W) int32
    best_lengths: jax.Array  # (m,) float32
    best_obj: jax.Array  # () float32
    iteration: jax.Array  # () int32
    key: jax.Array


def _propose(key, tour, dist, k, L):
    """A random move of robot ``k``'s tour: ``(delta, new_tour, valid)``; ``dist (m, W, W)``."""

    def d(a, b):
        return dist[k, a, b]

    k_t, k_i, k_j = jax.random.split(key, 3)
    Lm1 = jnp.maximum(L - 1, 1)
    valid = L >= 3
    # 2-opt: i < j in [1, L-1]
    a = jax.random.randint(k_i, (), 1, jnp.maximum(L, 2))
    b = jax.random.randint(k_j, (), 1, jnp.maximum(L - 1, 2))
    b = jnp.where(b >= a, b + 1, b)
    i2, j2 = jnp.minimum(a, b), jnp.minimum(jnp.maximum(a, b), Lm1)
    # relocate: i in [1, L-1], j in [0, L-1] \ {i-1, i}
    ir = a
    rr = jax.random.randint(k_j, (), 0, jnp.maximum(L - 2, 1))
    jr = jnp.where(rr < ir - 1, rr, rr + 2)
    use_2opt = jax.random.bernoulli(k_t)
    Ls = jnp.maximum(L, 1)
    delta = jnp.where(use_2opt, two_opt_delta(tour, d, i2, j2, Ls), relocate_delta(tour, d, ir, jr, Ls))
    new = jnp.where(use_2opt, two_opt_apply(tour, i2, j2), relocate_apply(tour, ir, jr))
    return jnp.where(valid, delta, 0.0), new, valid


#: Range of every SAParams field but λ and μ (:data:`sine_jax._ranges.Range`).
SA_RANGES: dict[str, Range] = dict.fromkeys(("accept0", "temp_end"), (0.0, 1.0, True, True))


class SAParams(NamedTuple):
    """Tunable numbers of simulated annealing (a pytree of scalars)."""

    lam: jax.Array | float = 0.5  # λ of J = λ·Σ L + (1−λ)·max L
    mu: jax.Array | float = 0.0  # μ (overlap penalty; structurally 0 for partitioned tours)
    temp_end: jax.Array | float = 1e-3  # final / initial temperature (geometric cooling)
    accept0: jax.Array | float = 0.8  # initial acceptance rate of uphill moves (sets T0)

    def checked(self) -> SAParams:
        """These Params validated on the host (λ, μ and :data:`SA_RANGES`; ``ValueError``)."""
        check_lam_mu(self.lam, self.mu)
        check_fields(self, SA_RANGES)
        return self


@dataclass(frozen=True)
class SADriver:
    """Static SA settings (hashable): proposals per temperature level = ``moves_per_width·W``."""

    moves_per_width: int = 1

    def _rows(self, arrays, cfg):
        B = cfg.n_ants * cfg.n_robots
        robot = jnp.arange(B) % cfg.n_robots
        L = arrays.size[robot] + int(cfg.has_depot)
        return robot, L

    def init_state(self, key, arrays, params, cfg, spec) -> SAState:
        """Random tours; ``T0`` from the pilot; best-so-far = the best chain."""
        A, m, W = cfg.n_ants, cfg.n_robots, cfg.width
        S = W - int(cfg.has_depot)
        k0, k1, k2 = jax.random.split(key, 3)
        tours = genomes_to_tours(random_genomes(k0, arrays.size, A, S), arrays.size, cfg.has_depot)
        lengths = tour_lengths(tours, arrays)
        robot, L = self._rows(arrays, cfg)
        flat = tours.reshape(A * m, W)
        prop = jax.vmap(_propose, in_axes=(0, 0, None, 0, 0))

        def pilot(acc, t):
            dl, _, ok = prop(jax.random.split(jax.random.fold_in(k1, t), A * m), flat, arrays.dist, robot, L)
            up = (dl > 0) & ok
            return (acc[0] + jnp.where(up, dl, 0.0), acc[1] + up), None

        zero = jnp.zeros((A * m,), jnp.float32)
        (s_up, n_up), _ = jax.lax.scan(pilot, (zero, zero), jnp.arange(PILOT))
        t0 = jnp.where(n_up > 0, -(s_up / jnp.maximum(n_up, 1.0)) / jnp.log(params.accept0), 1.0).reshape(
            A, m
        )
        st = SAState(tours, lengths, t0, tours[0], lengths[0], jnp.float32(jnp.inf), jnp.int32(0), k2)
        bt, bl, bo, _ = base.track_best(st, tours, lengths, params, arrays)
        return st._replace(best_tours=bt, best_lengths=bl, best_obj=bo)

    def iteration(self, state: SAState, arrays, params, n_iters, cfg, spec):
        """One temperature level. Returns ``(state, (best_obj, mean_obj, level_best_obj))``."""
        A, m, W = cfg.n_ants, cfg.n_robots, cfg.width
        B = A * m
        robot, L = self._rows(arrays, cfg)
        f = jnp.clip(state.iteration / jnp.maximum(n_iters - 1, 1), 0.0, 1.0)
        temp = (state.temp0 * params.temp_end**f).reshape(B)
        key = jax.random.fold_in(state.key, state.iteration)
        # proposals per level follow the actual width (the largest block + depot), not the
        # bucketed W (sine_jax.layout.bucket): the scan's extra steps are no-ops
        n_moves = self.moves_per_width * W
        n_real = self.moves_per_width * (jnp.max(arrays.size) + int(cfg.has_depot))

        def step(carry, t):
            tours = carry
            kt = jax.random.fold_in(key, t)
            k_m, k_u = jax.random.split(kt)
            prop = jax.vmap(_propose, in_axes=(0, 0, None, 0, 0))
            delta, new, ok = prop(jax.random.split(k_m, B), tours, arrays.dist, robot, L)
            u = jax.random.uniform(k_u, (B,))
            acc = ok & ((delta <= 0) | (u < jnp.exp(-jnp.maximum(delta, 0.0) / jnp.maximum(temp, 1e-30))))
            acc = acc & (t < n_real)
            return jnp.where(acc[:, None], new, tours), None

        flat, _ = jax.lax.scan(step, state.tours.reshape(B, W), jnp.arange(n_moves))
        tours = flat.reshape(A, m, W)
        lengths = tour_lengths(tours, arrays)
        bt, bl, bo, h = base.track_best(state, tours, lengths, params, arrays, cfg)
        return SAState(tours, lengths, state.temp0, bt, bl, bo, state.iteration + 1, state.key), h

    def run_chunk(self, state, arrays, params, n_iters, cfg, spec):
        """``cfg.chunk`` temperature levels in one ``lax.scan``."""
        return base.run_chunk(self.iteration, state, arrays, params, n_iters, cfg, spec)
