"""The registry of named algorithms: each one a configuration of shared pieces.

An entry says which pheromone rules run (a :func:`~sine_jax.pheromone.base.chain`), how
construction chooses (roulette wheel or with a greedy share), whether the Christofides seed
starts the best-so-far and is deposited, and its default :class:`~sine_jax.colony.Params`.
Tests, the CLI and the experiments loop over :data:`ALGORITHMS`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

from .pheromone import rules as R
from .pheromone.base import Rule, chain


@dataclass(frozen=True)
class AlgorithmSpec:
    """One registered algorithm.

    Attributes:
      name: registry key.
      rule: factory of the pheromone rule chain.
      defaults: Params overrides (on top of :class:`~sine_jax.colony.Params` defaults).
      seed_best: the Christofides seed solution starts as best-so-far.
      seed_deposit: deposit the seed solution once before the first iteration.
      greedy: compile in the pseudo-random-proportional choice (``Params.q0``).
      faithful: ``"paper"`` (the paper's own method), ``"source"`` (from the cited source),
        ``"substitute"`` (documented stand-in where the cited rule could not be found).
      doc: one paragraph with the formula and source.
      kind: ``"colony"`` (the ant-colony engine), ``"ga"`` or ``"sa"`` (population searches
        with their own device driver, same Result).
      construct, tau_init, schedule: optional engine hooks (see
        :class:`sine_jax.colony.engine.Spec`); ``None`` keeps the plain colony.
      driver: factory of a non-colony driver (GA, SA); ``None`` for colonies.
      runner: a whole host driver ``runner(problem, combos, **solve_options) -> [Result]``
        for pipelines that are more than one compiled loop (``sine+``); ``solve`` and
        ``solve_batch`` hand over to it; ``runner.options`` names its extra keywords.
      partition: default partition method when ``solve(partition=None)``.
    """

    name: str
    rule: Callable[[], Rule]
    defaults: dict = field(default_factory=dict)
    seed_best: bool = False
    seed_deposit: bool = False
    greedy: bool = False
    faithful: str = "source"
    doc: str = ""
    kind: str = "colony"
    construct: Callable | None = None
    tau_init: Callable | None = None
    schedule: Callable | None = None
    driver: Callable | None = None
    runner: Callable | None = None
    partition: str = "angle"


ALGORITHMS: dict[str, AlgorithmSpec] = {}


def register(spec: AlgorithmSpec) -> AlgorithmSpec:
    """Add ``spec`` to :data:`ALGORITHMS` (names are unique)."""
    if spec.name in ALGORITHMS:
        raise ValueError(f"algorithm: {spec.name!r} is already registered")
    ALGORITHMS[spec.name] = spec
    return spec


def get(name: str) -> AlgorithmSpec:
    """Look up an algorithm by name (``ValueError`` naming the known ones otherwise)."""
    try:
        return ALGORITHMS[name]
    except KeyError:
        raise ValueError(f"algorithm: unknown algorithm {name!r}; known: {', '.join(ALGORITHMS)}") from None


register(
    AlgorithmSpec(
        name="sine",
        rule=lambda: chain(R.evaporate(), R.deposit_all(backbone_boost=True)),
        defaults={},
        seed_best=True,
        seed_deposit=True,
        faithful="paper",
        doc=(
            "SINE (the paper): p_ij ∝ τ^α η^β ψ^γ with ψ = ω on MST backbone edges; "
            "τ ← (1−ρ)τ + Σ_k (Q/L_k)(1 + κ·1[(i,j) ∈ B_k]) over every ant's robot tours; "
            "best-so-far and one-off deposit seeded by the Christofides tour shortcut onto each "
            "robot's subset. Paper settings: 50 ants, 1000 iterations, α=1, β=2, ρ=0.1."
        ),
    )
)

register(
    AlgorithmSpec(
        name="aco",
        rule=lambda: chain(R.evaporate(), R.deposit_all(backbone_boost=False)),
        defaults={"gamma": 0.0, "kappa": 0.0},
        faithful="source",
        doc=(
            "Ant System (Dorigo, Maniezzo & Colorni 1996): p_ij ∝ τ^α η^β; "
            "τ ← (1−ρ)τ + Σ_k Q/L_k on every ant's tours. The paper's 'classical ACO'."
        ),
    )
)

