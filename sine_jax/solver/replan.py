"""Replanning: a solved problem's routes after part of the plan was flown and the world changed
(targets visited, robots dropped out, targets added or removed), re-solved warm from them.

:func:`replan` builds the problem that is left (:func:`~sine_jax.solver.remaining.remaining_problem`):
the targets still to visit, the robots still flying, each **starting where it is** and
**ending where it would have ended** — per-robot starts and ends are the model's own fields
(``Problem.depots``, ``Problem.ends``), so this is exact. It is then solved by sine+'s iterated
local search started from the previous routes (:func:`sine_jax.solve` with ``initial=``): the
targets each surviving robot still had, in their order, and every other target (a failed
robot's, an added one) put in by cheapest insertion. The answer comes with what changed
(:class:`ReplanResult`). :func:`replan_batch` prices a set of failure scenarios (by default
each robot lost alone).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..problem.problem import Problem
from .api import solve
from .remaining import STATE_FIELDS, Remaining, previous_solution, remaining_problem, warm_routes
from .result import Result

__all__ = [
    "REPLAN_FORMAT",
    "STATE_FIELDS",
    "Remaining",
    "ReplanBatch",
    "ReplanResult",
    "remaining_problem",
    "replan",
    "replan_batch",
    "warm_routes",
]


# ------------------------------------------------------------------------------ replanning
@dataclass(frozen=True, eq=False)
class ReplanResult:
    """A replanned solution and how it differs from the previous one. Node ids are the
    original instance's (a new point ``i`` of ``remaining.points`` is ``n + i``), robot ids
    the original problem's. To replan again later: ``replan(rr.problem, rr.result, state)``,
    the state in the ids of ``rr.problem``.

    Attributes:
      result: the :class:`~sine_jax.Result` on ``remaining.problem`` (its node and robot ids).
      remaining: the problem that was left (:class:`Remaining`).
      routes: per original robot, the targets it still visits, in order (a failed robot: none).
      lengths: ``(m,)`` each robot's whole route: what it flew plus its new route (``nan``
        for a failed robot), in the instance's length units.
      previous_lengths: ``(m,)`` the previous solution's route lengths.
      delta_lengths: ``(m,)`` ``lengths − previous_lengths`` (``nan`` for a failed robot).
      moved: target → ``(previous robot, new robot)`` for every target left that changed robot.
    """

    result: Result
    remaining: Remaining
    routes: list
    lengths: np.ndarray
    previous_lengths: np.ndarray
    delta_lengths: np.ndarray
    moved: dict = field(default_factory=dict)

    @property
    def problem(self) -> Problem:
        """The problem that was solved (``remaining.problem``)."""
        return self.remaining.problem

    @property
    def max_increase(self) -> float:
        """The longest route's growth: ``max(lengths)`` (the robots left) less the previous
        longest route, in the instance's length units."""
        return float(np.nanmax(self.lengths) - np.max(self.previous_lengths))

    def record(self) -> dict:
        """A JSON-able record (``sine_jax.replan/1``): per original robot its start, new route,
        lengths and change, the targets that moved, the new points and the run's summary."""
        rem, res = self.remaining, self.result
        starts = rem.problem.robot_depots
        start_of = {
            int(k): (None if starts is None else int(rem.nodes[starts[j]])) for j, k in enumerate(rem.robots)
        }

        def num(x):
            return None if not np.isfinite(x) else float(x)

        return {
            "format": REPLAN_FORMAT,
            "robots": [
                {
                    "robot": k,
                    "failed": k not in start_of,
                    "start": start_of.get(k),
                    "route": [int(t) for t in r],
                    "travelled": num(rem.travelled[k]),
                    "length": num(self.lengths[k]),
                    "previous_length": float(self.previous_lengths[k]),
                    "delta_length": num(self.delta_lengths[k]),
                }
                for k, r in enumerate(self.routes)
            ],
            "moved": {str(t): list(ab) for t, ab in sorted(self.moved.items())},
            "points": rem.points.tolist(),
            "done": sorted(int(t) for t in rem.done),
            "max_increase": self.max_increase,
            "algorithm": res.algorithm,
            "seed": res.seed,
            "runtime": res.runtime,
            "stop_reason": res.stop_reason,
        }


#: ``ReplanResult.record()["format"]``.
REPLAN_FORMAT = "sine_jax.replan/1"


def _compare(rem: Remaining, prev_routes: list, prev_lengths: np.ndarray, res: Result) -> ReplanResult:
    """The :class:`ReplanResult` of ``res`` against the previous solution."""
    m = len(prev_routes)
    routes: list[np.ndarray] = [np.zeros(0, dtype=np.int64) for _ in range(m)]
    lengths = np.full(m, np.nan)
    for j, k in enumerate(rem.robots):
        routes[int(k)] = rem.nodes[np.asarray(res.routes[j], dtype=np.int64)]
        lengths[int(k)] = rem.travelled[int(k)] + float(res.lengths[j])
    before = {int(t): k for k, r in enumerate(prev_routes) for t in r}
    moved = {
        int(t): (before[int(t)], k)
        for k, r in enumerate(routes)
        for t in r
        if int(t) in before and before[int(t)] != k
    }
    return ReplanResult(res, rem, routes, lengths, prev_lengths, lengths - prev_lengths, moved)


def replan(
    problem: Problem,
    previous,
    state: Mapping | None = None,
    *,
    time_limit: float | None = None,
    seed: int = 0,
    **solve_kw: Any,
) -> ReplanResult:
    """Re-solve ``problem`` after part of ``previous`` was flown and ``state`` changed it.

    The problem left (:func:`remaining_problem`) keeps the model's own fields: robot ``k``
    starts at its position (``depots[k]``) and ends where its original route ended
    (``ends[k]``: its original depot, its end node, or ``"open"``), its range is what is left
    of ``max_length`` after the part of its route it flew (its start → its ``done`` targets in
    route order → its position), its size bounds and capacity less the targets it visited.
    Free cycles (no depots) stay free cycles without positions; with positions each robot's
    cycle passes through its position (its range is kept whole). Time windows are refused
    (the state holds no clock).

    It is solved warm: sine+'s iterated local search started at :func:`warm_routes` (the
    surviving robots' previous routes on the targets left, the others put in by cheapest
    insertion), through :func:`sine_jax.solve` with ``initial=``.

    Args:
      problem: the problem ``previous`` solved.
      previous: its solution: a :class:`~sine_jax.Result` or ``m`` routes of node ids.
      state: a dict (every field optional): ``positions`` — one entry per robot: its current
        node id, an ``(x, y)`` point (a new node; needs coordinates) or ``None`` (the last
        ``done`` target of its route, else its start); a position on a target counts it as
        visited. ``done`` — targets visited. ``failed`` — robots that dropped out. ``added`` —
        targets to add: node ids that are no target left, or ``(x, y)`` points (a new point
        takes the dwell time, demand and reward every original target shares, else none).
        ``removed`` — targets no longer to visit.
      time_limit: wall seconds of the search (compilation included; ``None``: sine+'s
        default number of ILS rounds).
      seed: the search's seed.
      **solve_kw: more arguments of :func:`sine_jax.solve` (``lam``, ``ils_steps`` …).
    Returns:
      a :class:`ReplanResult` (node ids the original instance's).
    Raises:
      ValueError: naming the field and value at fault (an unknown robot in ``failed``, a
        ``done`` node that is no target, every robot failed, ``positions`` of the wrong
        length …).
    """
    rem = remaining_problem(problem, previous, state)
    prev_routes, prev_lengths = previous_solution(problem, previous)
    start = warm_routes(rem, prev_routes)
    res = solve(rem.problem, seed=seed, time_limit=time_limit, initial=start, **solve_kw)
    return _compare(rem, prev_routes, prev_lengths, res)


@dataclass(frozen=True, eq=False)
class ReplanBatch:
    """Failure scenarios priced by :func:`replan_batch`.

    Attributes:
      scenarios: the states replanned (each with the common state merged in).
      results: one :class:`ReplanResult` per scenario.
      increases: ``(s,)`` each scenario's growth of the longest route
        (:attr:`ReplanResult.max_increase`), in the instance's length units.
      worst, mean: the largest and the mean of ``increases``.
    """

    scenarios: list
    results: list
    increases: np.ndarray
    worst: float
    mean: float


def replan_batch(
    problem: Problem,
    previous,
    scenarios: Sequence[Mapping] | None = None,
    *,
    state: Mapping | None = None,
    time_limit: float | None = None,
    seed: int = 0,
    **solve_kw: Any,
) -> ReplanBatch:
    """Replan under each of several scenarios and report how much the longest route grows.

    The scenarios are solved **one after another** (:func:`replan` each), not in one batched
    call: :func:`sine_jax.solve_batch` runs many seeds and parameter values of *one* problem,
    and each scenario is a problem of its own (other robots, other targets). Scenarios of the
    same size reuse the compiled programs of the first (the compile cache).

    Args:
      problem, previous: as for :func:`replan`.
      scenarios: states (as for :func:`replan`); default: each robot lost alone
        (``[{"failed": [k]} for k in range(m)]``).
      state: a common state merged under every scenario (a scenario's fields win), e.g. the
        ``done`` targets and ``positions`` at the moment of failure.
      time_limit: wall seconds per scenario (see :func:`replan`).
      seed, **solve_kw: as for :func:`replan`.
    Returns:
      a :class:`ReplanBatch` (worst and mean increase of the longest route).
    """
    if scenarios is None:
        if problem.n_robots < 2:
            raise ValueError("scenarios: a team of one robot has no robot to lose; give scenarios=[...]")
        scenarios = [{"failed": [k]} for k in range(problem.n_robots)]
    if isinstance(scenarios, Mapping) or not isinstance(scenarios, Sequence) or not scenarios:
        raise ValueError(f"scenarios: expected a non-empty list of states, got {scenarios!r}")
    merged = [{**(state or {}), **sc} if isinstance(sc, Mapping) else sc for sc in scenarios]
    results = [replan(problem, previous, sc, time_limit=time_limit, seed=seed, **solve_kw) for sc in merged]
    inc = np.array([r.max_increase for r in results])
    return ReplanBatch(merged, results, inc, float(inc.max()), float(inc.mean()))
