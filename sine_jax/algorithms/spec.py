"""What a registered algorithm is: :class:`AlgorithmSpec` (static data, created once)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

from ..search.spec import Spec


@dataclass(frozen=True, eq=False)
class AlgorithmSpec:
    """One registered algorithm: a configuration of shared pieces.

    Attributes:
      name: registry key.
      engine: the hashable engine :class:`~sine_jax.search.spec.Spec` (pheromone rule chain,
        seeding, construction / τ0 / schedule / improve hooks, or a population ``driver``);
        built once, so the jit cache hits on every later call.
      params: the family's Params class (:class:`~sine_jax.colony.types.Params` for colonies,
        :class:`~sine_jax.popsearch.ga.GAParams`, :class:`~sine_jax.popsearch.sa.SAParams`).
      defaults: overrides of that class's defaults.
      greedy: compile in the pseudo-random-proportional choice (``Params.q0``).
      faithful: ``"paper"`` (the paper's own method), ``"source"`` (from the cited source),
        ``"substitute"`` (documented stand-in where the cited rule could not be found),
        ``"ours"``.
      doc: one paragraph with the formula and source.
      kind: ``"colony"``, ``"ga"`` or ``"sa"`` (population searches with their own driver).
      partition: default partition method when ``solve(partition=None)``, or a function
        ``partition(problem, lams) -> method`` that picks it from the problem and the run's λ
        values (sine+: :func:`~sine_jax.algorithms.sine_plus.choose_partition`).
      chunk: default iterations per compiled chunk.
      options: a NamedTuple class of extra static keywords (sine+'s phases), or ``None``.
      parse_options: ``parse_options(dict) -> options``: those keywords validated (``ValueError``
        naming a bad one); set with ``options``.
      prepare: ``prepare(problem, n_ants, partition, candidates, seed, chunk) -> Prepared``
        replacing :func:`sine_jax.layout.prepare` (sine+ adds its LS arrays), or ``None``.
      phases: ``phases(prepared, params, keys, options, time_limit) -> [Phase]``: the stages after the
        colony phase (sine+'s iterated local search), run by the same loop; ``None`` for one.
      engine_for: ``engine_for(options) -> Spec``: the engine spec under given options
        (sine+'s improve hook carries its LS settings); ``None`` keeps :attr:`engine`.
      ants: ``(minimum, multiple)``: ``n_ants`` must be at least the first and a multiple of
        the second (GA: more individuals than elites; DL-ACO: ants split into 2 colonies).
      joint: supports ``partition="joint"`` (built through the shared construction).
      colony_share: with later ``phases`` and a ``time_limit``, the share of it the colony
        phase may spend (the later phases get the rest); or a function
        ``colony_share(problem, options) -> share`` (sine+:
        :func:`~sine_jax.algorithms.sine_plus.colony_share`).
    """

    name: str
    engine: Spec
    params: Any  # a NamedTuple class
    defaults: Mapping[str, float] = field(default_factory=dict)
    greedy: bool = False
    faithful: str = "source"
    doc: str = ""
    kind: str = "colony"
    partition: str | Callable[..., str] = "angle"
    chunk: int = 50
    options: Any = None  # a NamedTuple class
    parse_options: Callable[[dict], Any] | None = None
    prepare: Callable[..., Any] | None = None
    phases: Callable[..., list] | None = None
    engine_for: Callable[..., Spec] | None = None
    ants: tuple[int, int] = (1, 1)
    joint: bool = True
    colony_share: float | Callable[..., float] = 0.5

    def __post_init__(self):
        unknown = set(self.defaults) - set(self.params._fields)
        if unknown:
            raise ValueError(f"defaults: {sorted(unknown)} are not fields of {self.params.__name__}")
        object.__setattr__(self, "defaults", MappingProxyType(dict(self.defaults)))


#: A phase budget this large means "no budget": the phase runs until the time limit (the
#: progress bar then shows no total).
UNBOUNDED = 10**9


@dataclass(frozen=True)
class Phase:
    """One stage of a run, driven by the solver's loop (:func:`sine_jax.solver.loop.run`).

    Attributes:
      run: ``state -> (state, history)``: one compiled chunk of ``length`` iterations over the
        batch; ``history`` a numpy array ``(B, length, ...)`` whose column 0 (or whole, when
        it is ``(B, length)``) is the best-so-far objective (iterations past the budget are
        no-ops inside the chunk and are cut by the loop).
      budget: iterations (rounds) of this phase.
      length: iterations per chunk.
      snapshot: ``state -> host pytree``: the batch's best solutions as numpy arrays, taken
        after every chunk, so that a run stopped mid-chunk (whose donated state is gone)
        still has its latest answer.
      routes: ``(snapshot, b) -> [routes]``: batch member ``b``'s best solution as host routes.
      name: what ``Result.history["phase"]`` calls its entries (``"colony"``, ``"ils"`` …).
      start: ``previous phase's state -> this phase's first state`` (``None``: the first phase,
        whose state the solver initialises).
      time_share: the phase ends once this share of ``time_limit`` is spent.
      history: the key of its own history in ``Result.history`` (``"best"``: the first
        phase's ``mean / iter_best`` columns beside the run's record).
      compiled: wall seconds its programs took to compile ahead of time
        (``jit(...).lower(...).compile()``, when the phase was built), counted in the run's
        ``compile_time``; ``None``: they compile on their first call, and the loop counts the
        wall time of the phase's first ``start`` and ``run`` calls instead.
    """

    run: Callable[[Any], tuple[Any, Any]]
    budget: int
    length: int
    snapshot: Callable[[Any], Any]
    routes: Callable[[Any, int], list]
    name: str
    start: Callable[[Any], Any] | None = None
    time_share: float = 1.0
    history: str = "best"
    compiled: float | None = None
