"""Stopping criteria: small immutable objects the one host loop checks between chunks.

In the manner of PyVRP's ``pyvrp.stop``: :class:`MaxIterations`, :class:`MaxRuntime` and
:class:`NoImprovement`, combined with ``|`` into an :class:`AnyOf` (stop as soon as any one
holds)::

    sj.solve(problem, stop=sj.MaxIterations(2000) | sj.MaxRuntime(30) | sj.NoImprovement(200))

Each is validated when it is made (``ValueError`` naming the field and the value) and asked by
:func:`sine_jax.solver.loop.run` before every chunk, with the loop's :class:`Progress`; the
first to hold names the run's ``stop_reason``. ``solve``'s ``n_iters``, ``time_limit`` and
``patience`` are the same objects (:func:`from_arguments`). Ctrl-C is not a criterion: it is
handled by :mod:`sine_jax._stop` (signals) and stops every run.

The iteration budget is also the horizon the device schedules see (SA's cooling, IE-ACO's
schedules, DL-ACO's layers), so a run always has one: the least :class:`MaxIterations` of the
stop, else :data:`DEFAULT_N_ITERS`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: A chunk is not started when, taking as long as the phase's latest chunk, it would end more
#: than this many seconds after the phase's share of the time limit (measured from the second
#: chunk on: the first one compiles).
LATE_SLACK = 1.0
#: The iteration budget of a run whose stop names none (and of ``sine-jax --iters``).
DEFAULT_N_ITERS = 1000


@dataclass(frozen=True)
class Progress:
    """Where a run stands before its next chunk (what a criterion may read).

    Attributes:
      phase: the phase's index (0: the colony, GA or SA phase; 1: sine+'s ILS).
      last: the phase is the run's last.
      done: iterations (rounds) the phase has run.
      elapsed: wall seconds since the call's start (preparation and compilation count).
      time_share: the share of a time limit the phase may spend (:attr:`Phase.time_share`).
      took: wall seconds of the phase's latest chunk (0 before the first).
      chunks: chunks the phase has run.
      stalled: iterations every run of the batch has gone without improving its best
        (the first phase; ``None`` before its first chunk and in later phases).
    """

    phase: int
    last: bool
    done: int
    elapsed: float
    time_share: float = 1.0
    took: float = 0.0
    chunks: int = 0
    stalled: int | None = None


class Criterion:
    """A stopping criterion: an immutable value whose :meth:`reason` says whether to stop.

    ``a | b`` is the criterion that holds when either does (:class:`AnyOf`)."""

    def reason(self, p: Progress) -> str | None:
        """The run's ``stop_reason`` when the criterion holds at ``p``, else ``None``."""
        raise NotImplementedError

    def parts(self) -> tuple[Criterion, ...]:
        """The single criteria this one is made of (itself, for a single one)."""
        return (self,)

    def __or__(self, other: Criterion) -> AnyOf:
        if not isinstance(other, Criterion):
            return NotImplemented
        return AnyOf(self.parts() + other.parts())


def _count(owner: str, field: str, v) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
        raise ValueError(f"{owner}.{field}: must be an integer >= 1, got {v!r}")
    return int(v)


@dataclass(frozen=True)
class MaxIterations(Criterion):
    """Stop the first phase after ``iterations`` iterations (colony iterations, GA
    generations, SA temperature levels): the run's iteration budget, which the device
    schedules see as their horizon."""

    iterations: int

    def __post_init__(self):
        object.__setattr__(self, "iterations", _count("MaxIterations", "iterations", self.iterations))

    def reason(self, p: Progress) -> str | None:
        return "n_iters" if p.phase == 0 and p.done >= self.iterations else None


@dataclass(frozen=True)
class MaxRuntime(Criterion):
    """Stop after ``seconds`` of wall time since the call's start (preparation and
    compilation count).

    A phase with a ``time_share`` below 1 (sine+'s colony phase) ends once that share is
    spent; a chunk that, taking as long as the latest one, would end more than
    :data:`LATE_SLACK` past the share is not started (large problems, chunks of seconds:
    at most about that much late, up to one chunk early); the last phase always makes one
    step, so a run whose preparation used the whole budget still has an answer."""

    seconds: float

    def __post_init__(self):
        v = self.seconds
        if isinstance(v, bool) or not isinstance(v, (int, float, np.number)) or not v > 0:
            raise ValueError(f"MaxRuntime.seconds: must be a number > 0, got {v!r}")
        object.__setattr__(self, "seconds", float(v))

    def reason(self, p: Progress) -> str | None:
        end = p.time_share * self.seconds
        late = p.elapsed >= end or (p.chunks > 1 and p.elapsed + p.took > end + LATE_SLACK)
        return "time_limit" if late and not (p.last and p.done == 0) else None


@dataclass(frozen=True)
class NoImprovement(Criterion):
    """Stop the first phase once every run of the batch has gone ``iterations`` iterations
    without improving its best objective (relative tolerance 1e-9; checked per chunk, so up
    to one chunk more)."""

    iterations: int

    def __post_init__(self):
        object.__setattr__(self, "iterations", _count("NoImprovement", "iterations", self.iterations))

    def reason(self, p: Progress) -> str | None:
        held = p.phase == 0 and p.stalled is not None and p.stalled >= self.iterations
        return "patience" if held else None


@dataclass(frozen=True)
class AnyOf(Criterion):
    """Stop when any of ``criteria`` holds (PyVRP's ``MultipleCriteria``); the first in
    order that holds names the reason. ``a | b | c`` builds one, flat."""

    criteria: tuple[Criterion, ...]

    def __post_init__(self):
        crit = tuple(self.criteria) if isinstance(self.criteria, (list, tuple)) else None
        if not crit or not all(isinstance(c, Criterion) for c in crit):
            raise ValueError(
                f"AnyOf.criteria: must be a non-empty sequence of criteria, got {self.criteria!r}"
            )
        object.__setattr__(self, "criteria", tuple(q for c in crit for q in c.parts()))

    def reason(self, p: Progress) -> str | None:
        for c in self.criteria:
            r = c.reason(p)
            if r is not None:
                return r
        return None

    def parts(self) -> tuple[Criterion, ...]:
        return self.criteria


def check(name: str, stop) -> Criterion:
    """``stop`` if it is a :class:`Criterion` (``ValueError`` naming ``name`` otherwise)."""
    if not isinstance(stop, Criterion):
        raise ValueError(f"{name}: must be a stopping criterion (sj.MaxIterations, …), got {stop!r}")
    return stop


def iterations(stop: Criterion) -> int:
    """The run's iteration budget: the least :class:`MaxIterations` of ``stop``, else
    :data:`DEFAULT_N_ITERS`."""
    counts = [c.iterations for c in stop.parts() if isinstance(c, MaxIterations)]
    return min(counts) if counts else DEFAULT_N_ITERS


def runtime(stop: Criterion) -> float | None:
    """The least :class:`MaxRuntime` of ``stop`` in seconds (``None``: no time limit)."""
    secs = [c.seconds for c in stop.parts() if isinstance(c, MaxRuntime)]
    return min(secs) if secs else None


def from_arguments(
    n_iters: int | None, time_limit: float | None, patience: int | None, stop: Criterion | None
) -> Criterion:
    """The one criterion of a call: ``stop``, or ``n_iters`` / ``time_limit`` / ``patience``
    as ``MaxIterations(n_iters) | NoImprovement(patience) | MaxRuntime(time_limit)`` (each
    checked under its own argument's name; ``n_iters`` ``None`` is :data:`DEFAULT_N_ITERS`).
    ``stop`` with a ``time_limit``, a ``patience`` or an ``n_iters`` other than the default
    is refused (``ValueError``)."""
    if stop is not None:
        legacy = (("n_iters", None if n_iters == DEFAULT_N_ITERS else n_iters), ("time_limit", time_limit))
        given = [k for k, v in (*legacy, ("patience", patience)) if v is not None]
        if given:
            raise ValueError(f"stop: give stop= or {' / '.join(given)}, not both")
        return check("stop", stop)
    n = DEFAULT_N_ITERS if n_iters is None else n_iters
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n_iters: must be an integer >= 1, got {n!r}")
    parts: list[Criterion] = [MaxIterations(int(n))]
    if patience is not None:
        if isinstance(patience, bool) or not isinstance(patience, (int, np.integer)) or patience < 1:
            raise ValueError(f"patience: must be an integer >= 1, got {patience!r}")
        parts.append(NoImprovement(int(patience)))
    if time_limit is not None:
        if (
            isinstance(time_limit, bool)
            or not isinstance(time_limit, (int, float, np.number))
            or not time_limit > 0
        ):
            raise ValueError(f"time_limit: must be > 0 seconds, got {time_limit!r}")
        parts.append(MaxRuntime(float(time_limit)))
    return AnyOf(tuple(parts)) if len(parts) > 1 else parts[0]


__all__ = [
    "DEFAULT_N_ITERS",
    "LATE_SLACK",
    "AnyOf",
    "Criterion",
    "MaxIterations",
    "MaxRuntime",
    "NoImprovement",
    "Progress",
    "from_arguments",
    "iterations",
    "runtime",
]
