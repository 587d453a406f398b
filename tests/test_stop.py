"""Stopping criteria (sine_jax.solver.stop): what each one stops, their ``|``, validation, and
the old ``n_iters`` / ``time_limit`` / ``patience`` arguments as the same objects."""

from __future__ import annotations

import numpy as np
import pytest

import sine_jax as sj
from sine_jax.algorithms.spec import Phase
from sine_jax.solver import loop
from sine_jax.solver import stop as stops
from sine_jax.solver.stop import AnyOf, MaxIterations, MaxRuntime, NoImprovement, Progress


def _phase(best: list[float], budget: int = 100) -> Phase:
    """A host-only phase of one run, one iteration per chunk, whose best-so-far after
    iteration ``i`` is ``best[i]`` (then its last value for ever)."""

    def run(i):
        b = best[min(i, len(best) - 1)]
        return i + 1, np.array([[[b, b, b]]])

    return Phase(run=run, budget=budget, length=1, snapshot=lambda s: s, routes=lambda s, b: [], name="t")


def _run(stop, best=(5.0, 4.0, 3.0, 2.0, 1.0), budget=100):
    return loop.run([_phase(list(best), budget)], 0, t0=0.0, stop=stop)


def test_max_iterations_runs_that_many_iterations():
    """MaxIterations(3) on a 12-target problem: three colony iterations, three history rows."""
    prob = sj.Problem(sj.generators.uniform(12, seed=1), 2)
    r = sj.solve(prob, "aco", n_ants=4, stop=sj.MaxIterations(3))
    assert r.n_iters == 3 and r.stop_reason == "n_iters"
    assert len(r.history["best"]) == 3


def test_no_improvement_counts_from_the_last_improvement():
    """Best 5, 4, 3, 2, 1 (improving at iterations 1..5), then flat: NoImprovement(4) stops
    once 4 iterations passed without improving, i.e. after iteration 9."""
    out = _run(NoImprovement(4))
    assert out.done == [9] and out.reason == "patience"
    assert _run(NoImprovement(1)).done == [6]


def test_a_combination_stops_on_the_first_that_holds():
    """``|``: whichever holds first ends the run and names its reason."""
    out = _run(MaxIterations(5) | NoImprovement(4))
    assert out.done == [5] and out.reason == "n_iters"
    out = _run(NoImprovement(4) | MaxIterations(50))
    assert out.done == [9] and out.reason == "patience"
    # the phase budget (here 7) ends a run that no criterion stopped
    assert _run(NoImprovement(40), budget=7).done == [7]


def test_or_builds_one_flat_combination():
    a, b, c = MaxIterations(3), MaxRuntime(2.0), NoImprovement(5)
    both = (a | b) | c
    assert isinstance(both, AnyOf) and both.criteria == (a, b, c) == (a | (b | c)).criteria
    assert stops.iterations(both) == 3 and stops.runtime(both) == 2.0
    assert stops.iterations(b) == stops.DEFAULT_N_ITERS and stops.runtime(a) is None
    assert stops.iterations(MaxIterations(9) | MaxIterations(4)) == 4


def test_max_runtime_reasons():
    """The time limit from the call's start; a phase's time share; the last phase's one step."""
    t = MaxRuntime(10.0)
    assert t.reason(Progress(phase=0, last=True, done=0, elapsed=50.0)) is None  # one step
    assert t.reason(Progress(phase=0, last=True, done=1, elapsed=10.0)) == "time_limit"
    assert t.reason(Progress(phase=0, last=True, done=1, elapsed=9.0)) is None
    # sine+'s colony phase, half the time: skipped once 5 s are spent, even before a step
    assert t.reason(Progress(phase=0, last=False, done=0, elapsed=5.5, time_share=0.5)) == "time_limit"
    # a chunk as long as the latest would end 2 s past: more than LATE_SLACK late, not started
    late = Progress(phase=0, last=True, done=3, elapsed=8.0, took=4.0, chunks=3)
    assert t.reason(late) == "time_limit"
    assert t.reason(Progress(phase=0, last=True, done=3, elapsed=8.0, took=2.5, chunks=3)) is None
    # iterations and no improvement count the first phase only
    assert MaxIterations(2).reason(Progress(phase=1, last=True, done=5, elapsed=0.0)) is None
    assert NoImprovement(2).reason(Progress(phase=1, last=True, done=5, elapsed=0.0, stalled=9)) is None


@pytest.mark.parametrize(
    ("make", "msg"),
    [
        (lambda: MaxIterations(0), r"MaxIterations.iterations: must be an integer >= 1, got 0"),
        (lambda: MaxIterations(2.5), r"MaxIterations.iterations: must be an integer >= 1, got 2.5"),
        (lambda: NoImprovement(True), r"NoImprovement.iterations: must be an integer >= 1, got True"),
        (lambda: MaxRuntime(0), r"MaxRuntime.seconds: must be a number > 0, got 0"),
        (lambda: MaxRuntime(float("nan")), r"MaxRuntime.seconds: must be a number > 0, got nan"),
        (lambda: MaxRuntime("5"), r"MaxRuntime.seconds: must be a number > 0, got '5'"),
        (lambda: AnyOf(()), r"AnyOf.criteria: must be a non-empty sequence of criteria"),
        (lambda: AnyOf((MaxIterations(2), 3)), r"AnyOf.criteria: must be a non-empty sequence"),
    ],
)
def test_criteria_are_validated_when_made(make, msg):
    with pytest.raises(ValueError, match=msg):
        make()


def test_criteria_are_immutable_values():
    a = MaxIterations(3)
    assert a == MaxIterations(3) and hash(a) == hash(MaxIterations(3))
    with pytest.raises(AttributeError):
        a.iterations = 4  # type: ignore[misc]


def test_old_arguments_are_the_same_criteria():
    """n_iters / time_limit / patience map onto the objects; stop= with any of them is refused."""
    assert stops.from_arguments(None, None, None, None) == MaxIterations(stops.DEFAULT_N_ITERS)
    both = stops.from_arguments(7, 30.0, 4, None)
    assert both == MaxIterations(7) | NoImprovement(4) | MaxRuntime(30.0)
    with pytest.raises(ValueError, match="patience: must be an integer >= 1, got 0"):
        stops.from_arguments(7, None, 0, None)
    with pytest.raises(ValueError, match="time_limit: must be > 0 seconds"):
        stops.from_arguments(7, -1.0, None, None)
    with pytest.raises(ValueError, match="stop: give stop= or time_limit, not both"):
        stops.from_arguments(None, 5.0, None, MaxIterations(3))
    with pytest.raises(ValueError, match="stop: give stop= or n_iters, not both"):
        stops.from_arguments(20, None, None, MaxIterations(3))
    with pytest.raises(ValueError, match="stop: must be a stopping criterion"):
        stops.from_arguments(None, None, None, 3)


def test_solve_with_stop_equals_solve_with_the_old_arguments():
    prob = sj.Problem(sj.generators.uniform(12, seed=2), 2)
    old = sj.solve(prob, "aco", seed=3, n_ants=4, n_iters=6, patience=50, chunk=4)
    new = sj.solve(prob, "aco", seed=3, n_ants=4, stop=sj.MaxIterations(6) | sj.NoImprovement(50), chunk=4)
    assert [list(r) for r in old.routes] == [list(r) for r in new.routes]
    assert old.objective == new.objective
    np.testing.assert_array_equal(old.history["best"], new.history["best"])
    with pytest.raises(ValueError, match="stop: give stop= or time_limit"):
        sj.solve(prob, "aco", n_ants=4, time_limit=5.0, stop=sj.MaxIterations(3))


def test_front_takes_a_max_runtime():
    """sj.front(stop=…) needs a MaxRuntime (its time budget); the ε search stops on time only."""
    prob = sj.Problem(sj.generators.uniform(12, seed=2), 2)
    with pytest.raises(ValueError, match=r"stop: the front needs a finite sj\.MaxRuntime"):
        sj.front(prob, stop=sj.MaxIterations(5))
    with pytest.raises(ValueError, match=r"stop: the ε search stops on time only"):
        sj.front(prob, stop=sj.MaxRuntime(5.0) | sj.NoImprovement(3))
    with pytest.raises(ValueError, match="stop: give stop= or time_limit"):
        sj.front(prob, time_limit=5.0, stop=sj.MaxRuntime(5.0))
