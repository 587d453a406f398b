"""The :class:`Result` of a run, re-evaluated on the host in float64."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..objectives import Evaluation, evaluate, range_excess


class InfeasibleError(ValueError):
    """A run found no solution within the robots' ``max_length``. ``results`` holds what it
    found (the routes past the range included), so nothing of the run is lost."""

    def __init__(self, message: str, results: list):
        super().__init__(message)
        self.results = results


def check_range(problem, results: list) -> list:
    """``results``, or :class:`InfeasibleError` when one of them has a route past its range."""
    for res in results:
        over = range_excess(problem, res.lengths)
        if np.any(over > 0):
            k = int(np.argmax(over))
            lim = problem.length_limit[k]
            raise InfeasibleError(
                f"max_length: the best solution found (seed {res.seed}) has robot {k} at "
                f"{res.lengths[k]:.6g}, past its max_length {lim:.6g}; no solution within the range "
                f"was found (more time, more robots or a longer range may help)",
                results,
            )
    return results


@dataclass
class Result:
    """Outcome of one run.

    Attributes:
      routes: ``m`` int arrays of targets (depots excluded).
      lengths: ``(m,)`` float64 route lengths (re-evaluated on the host in float64).
      total, max, objective: scores of ``routes`` under the run's ``λ, μ``.
      history: the run's record, one entry per iteration or round of every phase in turn
        (sine+: the colony's iterations, then the ILS's rounds): ``"best"`` the best-so-far
        objective (each phase's own, in its float32 arithmetic), ``"time"`` the wall seconds
        since the call started at which the entry's chunk ended (a chunk's entries share its
        stamp), ``"phase"`` the phase's name (``"colony"``, ``"ga"``, ``"sa"``, ``"ils"``,
        ``"hgs"``). Beside it, per phase: ``"mean"`` and ``"iter_best"`` (the first phase's
        iteration mean and best) and a later phase's own best-so-far (``"ils_best"``,
        ``"pop_best"``).
      runtime: wall seconds of the whole call (host priors and compilation included).
      n_iters: iterations run; stop_reason: ``"n_iters" | "time_limit" | "patience" |
        "interrupted"``.
      compile_time: wall seconds of the run's compilation, every phase's (sine+: the
        colony's and the ILS's): the first call of each compiled program (initial state,
        first chunk; that chunk's own run included) or its ahead-of-time
        ``lower().compile()``. It includes tracing and compiling, or loading from the
        persistent cache (:mod:`sine_jax._cache`); part of ``runtime``.
      prepare_time: wall seconds of the host preparation (priors, partition, device arrays;
        0 with ``prepared=``); part of ``runtime``. The search is the rest:
        ``runtime − prepare_time − compile_time``.
    """

    routes: list
    lengths: np.ndarray
    total: float
    max: float
    objective: float
    history: dict
    runtime: float
    algorithm: str
    seed: int
    params: dict
    n_iters: int
    stop_reason: str = "n_iters"
    compile_time: float = 0.0
    evaluation: Evaluation | None = None
    prepare_time: float = 0.0
    extra: dict = field(default_factory=dict)

    def summary(self, unit: str = "", scale: float = 1.0) -> str:
        """One line: total, max and J (divided by ``scale``, labelled ``unit``), iterations,
        seconds and the stop reason."""
        u = f" {unit}" if unit else ""
        return (
            f"{self.algorithm} seed={self.seed}: total={self.total / scale:.2f}{u} "
            f"max={self.max / scale:.2f}{u} J={self.objective / scale:.2f}{u} "
            f"({self.n_iters} it, {self.runtime:.1f} s, {self.stop_reason})"
        )


def result_from_routes(
    problem, spec, seed, p, routes, record, H, done, reason, runtime, compile_time=0.0, prepare_time=0.0
) -> Result:
    """A :class:`Result` for host ``routes``, re-evaluated in float64 under the run's λ, μ.

    ``record`` is the run's ``{"best", "time", "phase"}`` (:meth:`~sine_jax.solver.loop.Outcome.record`),
    ``H`` the first phase's ``(T, 3)`` per-iteration history (best, mean, iteration best)."""
    lam, mu = float(np.asarray(p.lam)), float(np.asarray(p.mu))
    ev = evaluate(problem, routes, lam=lam, mu=mu, check_range=False)
    params = {k: float(np.asarray(v)) for k, v in p._asdict().items()}
    return Result(
        routes=routes,
        lengths=ev.lengths,
        total=ev.total,
        max=ev.max,
        objective=ev.objective,
        history={**record, "mean": H[:, 1], "iter_best": H[:, 2]},
        runtime=runtime,
        algorithm=spec.name,
        seed=seed,
        params=params,
        n_iters=done,
        stop_reason=reason,
        compile_time=compile_time,
        evaluation=ev,
        prepare_time=prepare_time,
    )
