"""What a registered algorithm is: :class:`AlgorithmSpec` (static data, created once), and
:class:`Pipeline`, what an algorithm whose run is more than the engine's chunks hands in."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Protocol

from ..search.spec import Spec


class Pipeline(Protocol):
    """An algorithm whose run is more than the engine's chunks (sine+: colony, then iterated
    local search), as one object: its static options, its preparation, the engine spec under
    those options and the phases after the first. The solver asks ``spec.pipeline`` for each
    and nothing else (:mod:`sine_jax.solver.api`).

    """

    @property
    def options(self) -> Any:
        """The NamedTuple class of the extra static keywords (sine+'s ``PlusOptions``)."""
        ...

    def parse(self, opts: dict) -> Any:
        """The keywords of :attr:`options` given to a call, validated (``ValueError`` naming
        a bad one), as an :attr:`options` value."""
        ...

    def prepare(self, problem, n_ants: int, partition, candidates, *, seed: int, chunk: int) -> Any:
        """The :class:`~sine_jax.layout.Prepared` arrays the pipeline runs on (replacing
        :func:`sine_jax.layout.prepare`)."""
        ...

    def engine(self, opt) -> Spec:
        """The engine :class:`~sine_jax.search.spec.Spec` of the first phase under ``opt``."""
        ...

    def phases(self, prep, params, keys, opt, time_limit: float | None) -> list[Phase]:
        """The phases after the first, run by the same loop (:func:`sine_jax.solver.loop.run`)."""
        ...

    def colony_share(self, problem, opt) -> float:
        """With a time limit, the share of it the first phase may spend."""
        ...


@dataclass(frozen=True, eq=False)
class AlgorithmSpec:
    """One registered algorithm: a configuration of shared pieces.

    Attributes:
      name: registry key.
      engine: the hashable engine :class:`~sine_jax.search.spec.Spec` (pheromone rule chain,
        seeding, construction / τ0 / schedule / improve hooks, or a population ``driver``);
        built once, so the jit cache hits on every later call.
      params: the family's Params class (:class:`~sine_jax.colony.types.Params` for colonies,
        :class:`~sine_jax.popsearch.ga.GAParams`, :class:`~sine_jax.popsearch.sa.SAParams`),
        each with its own ranges (``checked()``: the values validated on the host).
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
      pipeline: a :class:`Pipeline` (sine+: its options, preparation, engine spec and later
        phases), or ``None``: the run is :attr:`engine`'s chunks alone.
      ants: ``(minimum, multiple)``: ``n_ants`` must be at least the first and a multiple of
        the second (GA: more individuals than elites; DL-ACO: ants split into 2 colonies).
      joint: supports ``partition="joint"`` (built through the shared construction).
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
    pipeline: Pipeline | None = None
    ants: tuple[int, int] = (1, 1)
    joint: bool = True

    def __post_init__(self):
        if not callable(getattr(self.params, "checked", None)):
            raise ValueError(f"params: {self.params.__name__} has no checked() (its own ranges)")
        unknown = set(self.defaults) - set(self.params._fields)
        if unknown:
            raise ValueError(f"defaults: {sorted(unknown)} are not fields of {self.params.__name__}")
        object.__setattr__(self, "defaults", MappingProxyType(dict(self.defaults)))

    @property
    def options(self) -> Any:
        """The NamedTuple class of the pipeline's extra keywords (``None`` without one)."""
        return None if self.pipeline is None else self.pipeline.options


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
