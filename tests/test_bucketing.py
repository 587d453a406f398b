"""Shape buckets (``sine_jax.layout.bucket``): nearby problem sizes share compiled code, and
the padding slots they add never show up in a solution."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import max_traces
from test_compile_time import compile_events

import sine_jax as sj
from sine_jax.layout import bucket, prepare


def test_bucket_values():
    """Multiples of 8 up to 64, then 8 buckets per doubling; monotone, idempotent, and above 64
    less than 12.5 % of padding."""
    assert [bucket(n) for n in (1, 7, 8, 9, 17, 64)] == [8, 8, 8, 16, 24, 64]
    above = (65, 72, 73, 128, 129, 256, 257, 1001)
    assert [bucket(n) for n in above] == [72, 72, 80, 128, 144, 256, 288, 1024]
    ns = np.arange(1, 5000)
    b = np.array([bucket(int(n)) for n in ns])
    assert np.all(b >= ns) and np.all(np.diff(b) >= 0)
    assert all(bucket(int(x)) == x for x in np.unique(b))
    big = ns > 64
    assert np.max((b[big] - ns[big]) / ns[big]) < 0.125


def _balanced(n: int, m: int = 2, depots=0) -> sj.Problem:
    return sj.Problem.balanced(sj.generators.uniform(n, seed=n), m, depots=depots)


def test_layout_width_is_bucketed():
    """The block width is the bucket of the largest block + the depot slot; bucketed=False
    keeps the exact width."""
    p = _balanced(20)  # 19 targets: blocks of 9 and 10, + depot = 11
    assert prepare(p, n_ants=4).cfg.width == 16
    assert prepare(p, n_ants=4, bucketed=False).cfg.width == 11
    assert prepare(p, n_ants=4, partition="joint").cfg.width == 24  # 19 targets + depot


def test_nearby_sizes_compile_once():
    """17 and 20 nodes (16 / 19 targets, 2 robots, a shared depot) fall in one bucket: the
    second problem reuses every compiled program, for the colonies (traced once) and for
    sine+ (no backend compilation at all in its second run)."""
    small, large = _balanced(17), _balanced(20)
    kw = {"n_ants": 4, "n_iters": 4, "chunk": 2}
    with max_traces(1):
        a = sj.solve(small, "sine", **kw)
        b = sj.solve(large, "sine", **kw)
    assert sj.evaluate(small, a.routes, lam=0.5).objective == pytest.approx(a.objective)
    assert sj.evaluate(large, b.routes, lam=0.5).objective == pytest.approx(b.objective)
    sj.solve(small, "sine+", ils_steps=2, **kw)
    with compile_events() as seen:
        r = sj.solve(large, "sine+", ils_steps=2, **kw)
    assert not seen, f"recompiled: {seen}"
    sj.validate(large, r.routes)


PADDED = {
    "free": sj.Problem(sj.generators.uniform(13, seed=3), 3),
    "per-robot": sj.Problem(sj.generators.uniform(13, seed=4), 3, depots=[0, 1, 2]),
}


# Every algorithm once (free cycles and per-robot depots alternating; sine+ both).
CASES = [(a, sorted(PADDED)[i % 2]) for i, a in enumerate(sorted(sj.ALGORITHMS))]
CASES += [("sine+", m) for m in sorted(PADDED) if ("sine+", m) not in CASES]


@pytest.mark.parametrize(("name", "mode"), CASES)
def test_padded_runs_are_valid(name, mode):
    """On a layout that is mostly padding (blocks of ~4 targets in 8 slots), every algorithm
    returns a feasible solution over the real targets only, scored as ``sj.evaluate`` scores
    it; for the one-phase algorithms the device's best-so-far (float32) agrees too."""
    p = PADDED[mode]
    kw: dict = {"n_ants": 4, "n_iters": 6, "chunk": 3}
    if name == "sine+":
        kw["ils_steps"] = 3
    r = sj.solve(p, name, seed=1, **kw)
    routes = sj.validate(p, r.routes)  # each target once, no depot or padding, within bounds
    assert sorted(int(x) for rt in routes for x in rt) == sorted(int(t) for t in p.targets)
    ev = sj.evaluate(p, r.routes, lam=0.5)
    assert ev.objective == pytest.approx(r.objective, rel=1e-12)
    if name != "sine+":
        assert r.history["best"][-1] == pytest.approx(r.objective, rel=1e-4)


@pytest.mark.parametrize("name", ["sine", "mmas", "sa"])
def test_padded_joint_and_local_search(name):
    """Joint allocation on a bucketed width (padding between the targets and the depot slot)
    and local search: feasible solutions over the real targets."""
    p = sj.Problem(sj.generators.uniform(12, seed=6), 2, depots=0)  # 11 targets + depot in 16 slots
    partition = None if name == "sa" else "joint"
    r = sj.solve(p, name, n_ants=4, n_iters=4, chunk=2, partition=partition, local_search=True)
    sj.validate(p, r.routes)
    assert r.history["best"][-1] == pytest.approx(r.objective, rel=1e-4)
