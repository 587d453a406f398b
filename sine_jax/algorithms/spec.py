"""What a registered algorithm is: :class:`AlgorithmSpec`, one object (static data, created
once) with its typed configuration (:attr:`AlgorithmSpec.config`), its preparation of a
problem (:meth:`AlgorithmSpec.prepare`) and its phases; and :class:`Phase`, one stage of a run."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

from ..layout import Prepared, check_int, ls_options, prepare, with_local_search
from ..problem.constraints import refuse_unsupported
from ..problem.problem import Problem
from ..search import colony as colony_driver
from ..search.spec import Spec
from .config import AlgorithmConfig, config_type


@dataclass(frozen=True, eq=False)
class AlgorithmSpec:
    """One registered algorithm: a configuration of shared pieces, and the object the solver
    asks for everything algorithm-specific — its :attr:`config` type, :meth:`check_run`,
    :meth:`prepare`, :meth:`engine_for`, :meth:`phases` and :meth:`colony_share`. An
    algorithm whose run is more than the engine's chunks (sine+: colony, then iterated local
    search) is a subclass that overrides them
    (:class:`~sine_jax.algorithms.sine_plus.PlusAlgorithm`).

    Attributes:
      name: registry key.
      engine: the hashable engine :class:`~sine_jax.search.spec.Spec` (pheromone rule chain,
        seeding, construction / τ0 / schedule / improve hooks, or a population ``driver``);
        built once, so the jit cache hits on every later call.
      params: the family's Params class, the device pytree its programs take
        (:class:`~sine_jax.colony.types.Params` for colonies,
        :class:`~sine_jax.popsearch.ga.GAParams`, :class:`~sine_jax.popsearch.sa.SAParams`),
        each with its own ranges (``checked()``).
      defaults: overrides of that class's defaults (of fields in ``uses``: the config's
        defaults; of others: values the algorithm fixes).
      uses: the Params fields the algorithm reads (its programs, and λ, μ that score its
        answer): the fields of :attr:`config`. ``None``: every field of ``params``.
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
      ants: ``(minimum, multiple)``: ``n_ants`` must be at least the first and a multiple of
        the second (GA: more individuals than elites; DL-ACO: ants split into 2 colonies).
      joint: supports ``partition="joint"`` (built through the shared construction).
      config: (made from the above) the frozen, validated config dataclass of the fields in
        ``uses`` (:func:`~sine_jax.algorithms.config.config_type`): ``spec.config(rho=0.3)``.
    """

    name: str
    engine: Spec
    params: Any  # a NamedTuple class
    defaults: Mapping[str, float] = field(default_factory=dict)
    uses: tuple[str, ...] | None = None
    greedy: bool = False
    faithful: str = "source"
    doc: str = ""
    kind: str = "colony"
    partition: str | Callable[..., str] = "angle"
    chunk: int = 50
    ants: tuple[int, int] = (1, 1)
    joint: bool = True
    config: type[AlgorithmConfig] = field(init=False, repr=False)

    def __post_init__(self):
        if not callable(getattr(self.params, "checked", None)):
            raise ValueError(f"params: {self.params.__name__} has no checked() (its own ranges)")
        uses = tuple(self.params._fields) if self.uses is None else tuple(self.uses)
        object.__setattr__(self, "uses", uses)
        object.__setattr__(self, "config", config_type(self.name, self.params, uses, self.defaults))
        object.__setattr__(self, "defaults", MappingProxyType(dict(self.defaults)))

    @property
    def options(self) -> Any:
        """The NamedTuple class of the algorithm's extra static keywords (sine+'s
        ``PlusOptions``), ``None`` where it has none."""
        return None

    def parse_options(self, kw: dict, local_search=None) -> Any:
        """The :attr:`options` value of the keywords ``kw`` (and the ``local_search``
        option where it maps onto them); ``None`` without options."""
        return None

    def check_run(self, n_ants, partition=None, local_search=None) -> int:
        """``n_ants`` (checked against :attr:`ants`), after refusing joint allocation where
        the algorithm cannot do it and a bad ``local_search`` option (``ValueError``)."""
        n_ants = check_int("n_ants", n_ants)
        lo, mult = self.ants
        if n_ants < lo or n_ants % mult:
            extra = f" and a multiple of {mult}" if mult > 1 else ""
            raise ValueError(f"n_ants: {self.name!r} needs at least {lo} ants{extra}, got {n_ants}")
        if isinstance(partition, str) and partition == "joint":
            self._check_joint()
        ls_options(local_search)
        return n_ants

    def _check_joint(self) -> None:
        if not self.joint:
            raise ValueError(
                f"partition: 'joint' is not supported by {self.name!r} (its own construction "
                f"or population search assumes a fixed split); use a partition method"
            )

    def default_partition(self, problem: Problem, lams) -> str:
        """The partition when ``solve(partition=None)``: :attr:`partition` (or what it picks
        from the problem and the run's λ values), k-means where the angle partition needs
        coordinates the instance does not have (explicit weights)."""
        method = self.partition(problem, lams) if callable(self.partition) else self.partition
        if method == "angle" and problem.instance.coords is None:
            return "kmeans"
        return method

    def prepare(
        self, problem: Problem, n_ants: int, partition, candidates, *, seed: int, chunk: int,
        local_search=None, prepared: Prepared | None = None,
    ) -> Prepared:  # fmt: skip
        """The host arrays the algorithm runs on: ``prepared`` (checked to fit), or
        :func:`~sine_jax.layout.prepare`'s (sparse where the engine can run it), with the
        ``local_search`` option attached. Refuses the fleet's constraints the algorithm
        cannot search under and joint allocation where it cannot build through the shared
        construction."""
        refuse_unsupported(problem if prepared is None else prepared.problem, self.name)
        sparse_ok = self.kind == "colony" and colony_driver.supports_sparse(self.engine)
        if prepared is not None and prepared.cfg.sparse and not sparse_ok:
            raise ValueError(
                f"prepared: built with the sparse layout, which {self.name!r} cannot run (its "
                f"update reads the dense pheromone); use prepare(..., sparse=False)"
            )
        prep = prepared or prepare(
            problem, n_ants, partition, candidates, seed=seed, chunk=chunk, greedy=self.greedy,
            sparse="auto" if sparse_ok else False,
        )  # fmt: skip
        if prep.cfg.joint:
            self._check_joint()
        return with_local_search(prep, ls_options(local_search))

    def engine_for(self, opt) -> Spec:
        """The engine spec of the first phase under the options ``opt``."""
        return self.engine

    def phases(self, prep: Prepared, params, keys, opt, time_limit: float | None) -> list[Phase]:
        """The phases after the first (the engine's chunks), run by the same loop
        (:func:`sine_jax.solver.loop.run`): none here."""
        return []

    def colony_share(self, problem: Problem, opt) -> float:
        """With a time limit, the share of it the first phase may spend."""
        return 1.0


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
