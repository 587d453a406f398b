"""Genetic algorithm on per-robot permutation genomes, batched on device.

Population ``P = n_ants`` (the paper: 50). On the fixed partition every robot's tour is its own
permutation genome, and since ``J`` is monotone in every ``L_k`` each robot's genomes are
selected by their own ``L_k`` (as the colonies rank per robot). One generation, per robot:

* elitism: the ``E = 2`` shortest genomes survive unchanged, at population slots 0 and 1 (so
  individual 0 combines every robot's best and is the population's best ``J``);
* ``P − E`` children: two parents by tournament (``k = 3``, smallest ``L_k`` wins), order
  crossover OX1 (Davis 1985) with probability ``Params.p_cross`` (0.8, the paper), otherwise a
  copy of the first parent; then inversion mutation (reverse a random segment, i.e. a 2-opt
  move) with probability ``Params.p_mut`` (0.2).

The initial population is uniformly random. History: best-so-far, mean and best ``J`` of each
generation. Deterministic per seed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import jax
import jax.numpy as jnp

from .._ranges import Range, check_fields
from ..objectives import check_lam_mu, tour_lengths
from . import base
from .moves import genomes_to_tours, inversion, ox1, random_genomes

#: Range of every GAParams field but λ and μ (:data:`sine_jax._ranges.Range`).
GA_RANGES: dict[str, Range] = dict.fromkeys(("p_cross", "p_mut"), (0.0, 1.0, False, False))


class GAParams(NamedTuple):
    """Tunable numbers of the GA (a pytree of scalars)."""

    lam: jax.Array | float = 0.5  # λ of J = λ·Σ L + (1−λ)·max L
    mu: jax.Array | float = 0.0  # μ (overlap penalty; structurally 0 for partitioned tours)
    p_cross: jax.Array | float = 0.8  # OX1 crossover probability
    p_mut: jax.Array | float = 0.2  # inversion-mutation probability per child and robot

    def checked(self) -> GAParams:
        """These Params validated on the host (λ, μ and :data:`GA_RANGES`; ``ValueError``)."""
        check_lam_mu(self.lam, self.mu)
        check_fields(self, GA_RANGES)
        return self


class GAState(NamedTuple):
    """Evolving arrays of one GA run (``best_*`` as in the colony State)."""

    pop: jax.Array  # (P, m, S) int32 genomes
    lengths: jax.Array  # (P, m) float32 robot tour lengths of the genomes
    best_tours: jax.Array  # (m, W) int32 local tours of the best-so-far solution
    best_lengths: jax.Array  # (m,) float32
    best_obj: jax.Array  # () float32
    iteration: jax.Array  # () int32
    key: jax.Array


@dataclass(frozen=True)
class GADriver:
    """Static GA settings (hashable): tournament size and elite count."""

    tournament: int = 3
    elites: int = 2

    def _check(self, cfg):
        if cfg.n_ants <= self.elites:
            raise ValueError(
                f"n_ants: the GA population needs more than {self.elites} individuals, got {cfg.n_ants}"
            )

    def _score(self, pop, arrays, cfg):
        tours = genomes_to_tours(pop, arrays.size, cfg.has_depot)
        return tours, tour_lengths(tours, arrays)

    def init_state(self, key, arrays, params, cfg, spec) -> GAState:
        """Random population, scored; best-so-far = its best individual."""
        self._check(cfg)
        S = cfg.width - int(cfg.has_depot)
        k0, k1 = jax.random.split(key)
        pop = random_genomes(k0, arrays.size, cfg.n_ants, S)
        tours, lengths = self._score(pop, arrays, cfg)
        inf = GAState(pop, lengths, tours[0], lengths[0], jnp.float32(jnp.inf), jnp.int32(0), k1)
        bt, bl, bo, _ = base.track_best(inf, tours, lengths, params, arrays)
        return inf._replace(best_tours=bt, best_lengths=bl, best_obj=bo)

    def iteration(self, state: GAState, arrays, params, n_iters, cfg, spec):
        """One generation. Returns ``(state, (best_obj, mean_obj, gen_best_obj))``."""
        P, m, _S = state.pop.shape
        E, C, k = self.elites, P - self.elites, self.tournament
        key = jax.random.fold_in(state.key, state.iteration)
        k_sel, k_cx, k_pc, k_mut, k_pm = jax.random.split(key, 5)
        r = jnp.arange(m)
        order = jnp.argsort(state.lengths, axis=0, stable=True)  # (P, m)
        elite = state.pop[order[:E], r]  # (E, m, S)
        cand = jax.random.randint(k_sel, (C, 2, k, m), 0, P)
        fit = state.lengths[cand, r]  # (C, 2, k, m)
        win = jnp.take_along_axis(cand, jnp.argmin(fit, axis=2)[:, :, None], axis=2)[:, :, 0]  # (C, 2, m)
        par = state.pop[win, r[None, None, :]]  # (C, 2, m, S)
        size = jnp.broadcast_to(arrays.size, (C, m))
        cx = jax.vmap(jax.vmap(ox1))(jax.random.split(k_cx, (C, m)), par[:, 0], par[:, 1], size)
        child = jnp.where((jax.random.uniform(k_pc, (C, m)) < params.p_cross)[..., None], cx, par[:, 0])
        mut = jax.vmap(jax.vmap(inversion))(jax.random.split(k_mut, (C, m)), child, size)
        child = jnp.where((jax.random.uniform(k_pm, (C, m)) < params.p_mut)[..., None], mut, child)
        pop = jnp.concatenate([elite, child], axis=0)
        tours, lengths = self._score(pop, arrays, cfg)
        bt, bl, bo, h = base.track_best(state, tours, lengths, params, arrays, cfg)
        return GAState(pop, lengths, bt, bl, bo, state.iteration + 1, state.key), h

    def run_chunk(self, state, arrays, params, n_iters, cfg, spec):
        """``cfg.chunk`` generations in one ``lax.scan``."""
        return base.run_chunk(self.iteration, state, arrays, params, n_iters, cfg, spec)
