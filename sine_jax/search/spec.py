"""What the search drivers need from an algorithm: the engine :class:`Spec` (static, hashable)."""

from __future__ import annotations

from typing import Any, NamedTuple

from ..pheromone.base import Rule


class LocalSearch(NamedTuple):
    """The ``local_search=`` option's device functions, handed in by the algorithm
    (:mod:`sine_jax.local_search.hook`): the engine calls them when ``cfg.ls_ants > 0``.

    Attributes:
      improve: ``improve(tours, lengths, obj, arrays, params, cfg) -> (tours, lengths, obj)``:
        the iteration's best ants improved in place (they deposit).
      polish: ``polish(cands, best_tours, best_lengths, best_obj, arrays, params, cfg) ->
        (best_tours, best_lengths, best_obj)``: the best-so-far improved (``cands`` ``None``).
    """

    improve: Any
    polish: Any


class Spec(NamedTuple):
    """What the engine needs from an algorithm (static, hashable).

    The pheromone ``rule`` and the optional hooks are handed in by the algorithm
    (:mod:`sine_jax.algorithms`); the engine imports no rule and no local search. The hooks
    (all ``None`` by default, i.e. the plain colony of SINE / AS) let the baselines plug in
    without touching construction:

    * ``construct(key, state, arrays, params, cfg, n_iters) -> (tours, tau)``: replaces the
      roulette-wheel construction; returns ``(n_ants, m, W)`` tours and the pheromone after
      construction (ACS's local update changes τ while ants move; DL-ACO's colony axis).
    * ``tau_init(tau, arrays, params, cfg) -> tau``: transforms the default τ0 (MMAS starts at
      τ_max, ACS at 1/(n·L_nn), DL-ACO stacks one τ per sub-colony).
    * ``schedule(params, state, arrays, n_iters) -> params``: the Params this iteration's construction
      and update see (scheduled α, β, ε-greedy q0, entropy-controlled ρ); J uses the original.
    * ``driver``: an object with ``init_state``, ``iteration`` and ``run_chunk`` of the same
      signatures as :mod:`sine_jax.search.colony`'s, for searches that are not colonies (GA, SA).
    * ``improve(tours, lengths, obj, arrays, params, cfg) -> (tours, lengths, obj)``: a local
      search on the iteration's ants before they are scored into the best-so-far and deposit
      (sine+'s intra-route LS); ``None`` keeps the ``local_search=`` option's.
    * ``local_search``: the ``local_search=`` option's :class:`LocalSearch` functions
      (``None``: the option is refused).

    Every field is a value created once per registered algorithm, so a Spec is hashable and
    serves as a static argument of the compiled chunk.
    """

    rule: Rule
    seed_best: bool  # best-so-far starts at the Christofides seed solution
    seed_deposit: bool  # deposit the seed once at start (weight Params.seed_weight)
    construct: Any = None
    tau_init: Any = None
    schedule: Any = None
    driver: Any = None
    improve: Any = None
    local_search: LocalSearch | None = None
