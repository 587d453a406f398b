"""Property-based: random small problems (coordinates, team size, depots, size bounds, λ, μ)
through ``solve`` for every registered algorithm → a valid partition of the targets whose
reported lengths, total, max and J equal ``sj.evaluate`` in float64.

Shapes are drawn from a few sizes so that the compiled programs are reused across examples;
the default profile ("ci") keeps the file near 60 s on two cores, ``HYPOTHESIS_PROFILE=long``
(or ``-m slow``) runs many more examples.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import sine_jax as sj

COMMON = {"deadline": None, "suppress_health_check": [HealthCheck.too_slow]}
settings.register_profile("ci", max_examples=22, derandomize=True, **COMMON)
settings.register_profile("long", max_examples=400, **COMMON)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

ALGS = sorted(sj.ALGORITHMS)
LONG = os.environ.get("HYPOTHESIS_PROFILE") == "long"


@st.composite
def problems(draw):
    n = draw(st.sampled_from([9, 13] if LONG else [9]))
    m = draw(st.sampled_from([2, 3]))
    xy = draw(
        st.lists(
            st.tuples(st.floats(0, 1000, allow_nan=False), st.floats(0, 1000, allow_nan=False)),
            min_size=n,
            max_size=n,
        )
    )
    inst = sj.Instance.from_coords(np.asarray(xy, float), name="h")
    mode = draw(st.sampled_from(["free", "shared", "per-robot"]))
    depots = None if mode == "free" else (0 if mode == "shared" else list(range(m)))
    n_t = n - (0 if depots is None else (1 if mode == "shared" else m))
    balanced = draw(st.booleans())
    if balanced:
        return sj.Problem.balanced(inst, m, depots)
    hi = draw(st.integers(-(-n_t // m), n_t - (m - 1)))
    return sj.Problem(inst, m, depots, max_targets=hi)


def _check(prob, res):
    ev = sj.evaluate(prob, res.routes, lam=res.params["lam"], mu=res.params["mu"])  # validates
    np.testing.assert_allclose(res.lengths, ev.lengths, rtol=0, atol=0)
    assert res.total == ev.total and res.max == ev.max and res.objective == ev.objective
    lo, hi = prob.bounds
    sizes = [len(r) for r in res.routes]
    assert all(lo[k] <= sizes[k] <= hi[k] for k in range(prob.n_robots))
    assert sorted(np.concatenate(res.routes).tolist()) == sorted(prob.targets.tolist())


def _run(alg, prob, lam, seed):
    extra = {"ils_steps": 2} if alg == "sine+" else {}
    res = sj.solve(prob, alg, seed=seed, n_ants=4, n_iters=2, chunk=2, lam=lam, **extra)
    _check(prob, res)


@given(
    alg=st.sampled_from(ALGS),
    prob=problems(),
    lam=st.sampled_from([0.0, 0.5, 1.0]),
    seed=st.integers(0, 2**63 - 1),
)
def test_solve_gives_a_valid_partition_scored_as_evaluate(alg, prob, lam, seed):
    """Any algorithm, small problem, λ and seed: a valid solution within the bounds, scored
    exactly as ``sj.evaluate`` scores it."""
    _run(alg, prob, lam, seed)


@pytest.mark.slow
@pytest.mark.parametrize("alg", ALGS)
@settings(max_examples=60, **COMMON)
@given(prob=problems(), lam=st.floats(0, 1), seed=st.integers(0, 2**63 - 1))
def test_solve_property_long(alg, prob, lam, seed):
    """The same property, many examples per algorithm (``-m slow``)."""
    _run(alg, prob, lam, seed)
