"""A run started from a given solution (``solve(..., initial=routes)``): sine+'s iterated
local search from those routes, without the colony phase.

The ILS is :func:`sine_jax.algorithms.sine_plus.ils_program` (the one sine+ runs after its
colony) started by :func:`sine_jax.algorithms.sine_plus.warm_start` (the one the front's ε
rounds use), so a warm run searches exactly as the second phase of a cold one.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np

from .. import _stop
from ..algorithms import sine_plus
from ..algorithms.spec import AlgorithmSpec, Phase
from ..objectives import validate
from ..problem.problem import Problem


def check_initial(spec: AlgorithmSpec, opt, problem: Problem, initial: Sequence) -> list[np.ndarray]:
    """``initial`` as ``m`` validated host routes of ``problem`` (every target once, within
    the size bounds; the range is the search's to keep, not checked here).

    Raises:
      ValueError: naming ``initial`` where ``spec`` cannot start from routes (only sine+ with
        ``search="ils"`` can), or the route at fault (:func:`sine_jax.validate`).
    """
    plus = isinstance(spec, sine_plus.PlusAlgorithm)
    if not plus or getattr(opt, "search", None) != "ils":
        raise ValueError(
            f"initial: only 'sine+' with search='ils' starts from given routes, not {spec.name!r}"
            + ("" if not plus else f" with search={opt.search!r}")
        )
    try:
        return validate(problem, initial, check_range=False)
    except ValueError as e:
        raise ValueError(f"initial: {e}") from None


def initial_partition(problem: Problem, routes: Sequence[np.ndarray]) -> np.ndarray:
    """``(n,)`` partition labels of ``routes`` (robot ``k`` on its route's targets, ``-1`` on
    the depots, the end nodes and any optional target left out): the blocks of the layout, so
    that the host spends no k-means on a split the search starts from anyway."""
    labels = np.full(problem.n, -1, dtype=np.int64)
    for k, r in enumerate(routes):
        labels[np.asarray(r, dtype=np.int64)] = k
    return labels


def warm_phases(prep, params, keys, opt, time_limit: float | None, routes: list, n_runs: int):
    """The run's one phase (sine+'s ILS) and its first state at ``routes`` for each of the
    ``n_runs`` runs of the batch ``params`` / ``keys``; the seconds compiling the start took."""
    prog = _stop.call(sine_plus.ils_program, prep, params, keys, opt, time_limit)
    tc = time.perf_counter()
    state = _stop.call(sine_plus.warm_start, prep, params, prog.keys, [routes] * n_runs, opt)
    phase: Phase = sine_plus.ils_phase(prog, params)
    return [phase], state, time.perf_counter() - tc
