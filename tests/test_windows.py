"""Time-window segments on device (sine_jax.local_search.windows): a route's time warp is 0
exactly when the host schedule keeps every window, its duration is the host's less the waiting a
later departure avoids, and prefixes and suffixes concatenate to the whole route."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest

import sine_jax as sj
from sine_jax.local_search import windows as tw
from sine_jax.objectives import constraint_violations
from sine_jax.problem.problem import slot_distances


def case(seed: int, ends):
    rng = np.random.default_rng(seed)
    n, m = 9, 2
    xy = rng.uniform(0, 10, (n, 2))
    direct = np.hypot(*(xy - xy[0]).T) / 1.5  # every window reachable straight from the depot
    early = np.r_[0.0, direct[1:] + rng.uniform(0, 20, n - 1)]
    late = early + np.r_[200.0, rng.uniform(2, 25, n - 1)]
    service = np.r_[0.0, rng.uniform(0, 2, n - 1)]
    p = sj.Problem(
        sj.Instance.from_coords(xy), m, 0, ends=ends, service=service, windows=np.c_[early, late], speeds=1.5
    )
    perm = rng.permutation(p.targets)
    cut = int(rng.integers(1, perm.size))
    return p, [perm[:cut], perm[cut:]]


def device_form(p, routes, folded: bool):
    """Slots = nodes (slot k of robot k's start: node 0, shared), routes with their start slot first."""
    nodes = np.arange(p.n)
    end_of = np.full(p.n, -1)
    end_of[0] = 0  # one shared depot: every robot's end column is the same (ends alike per case)
    plain = p if folded else p.replace(service=None)
    T = slot_distances(plain, nodes, end_of) / p.speed[0]
    service, early, late = tw.slot_windows(p, nodes, folded=folded)
    P = max(len(r) for r in routes) + 1
    R = np.full((p.n_robots, P), -1, np.int32)
    for k, r in enumerate(routes):
        R[k, : len(r) + 1] = [0, *r]
    cnt = np.array([len(r) + 1 for r in routes], np.int32)
    e0, e1 = tw.end_windows(p)
    return jnp.asarray(R), jnp.asarray(cnt), jnp.asarray(T, jnp.float32), service, early, late, e0, e1


@pytest.mark.parametrize("ends", ["start", "open"])
@pytest.mark.parametrize("folded", [False, True])
def test_warp_is_zero_exactly_when_the_host_keeps_every_window(ends, folded):
    seen = set()
    for seed in range(40):
        p, routes = case(seed, ends)
        warp, dur = tw.route_warp(*device_form(p, routes, folded))
        ev = sj.evaluate(p, routes, check=False)
        late = [
            any(v.startswith(f"routes[{k}]:") for v in constraint_violations(p, routes)) for k in range(2)
        ]
        for k in range(2):
            assert (float(warp[k]) > 1e-3) == late[k], (seed, k, float(warp[k]))
            seen.add(late[k])
            if not late[k]:  # the least duration: the host's less the waiting a later start avoids
                assert float(dur[k]) <= ev.times[k] + 1e-3
                assert float(dur[k]) >= ev.times[k] - ev.waiting[k] - 1e-3
                if ev.waiting[k] == 0:
                    assert float(dur[k]) == pytest.approx(ev.times[k], rel=1e-5)
    assert seen == {True, False}  # both kinds of route were met


def test_prefixes_and_suffixes_concatenate_to_the_whole_route():
    p, routes = case(3, "start")
    form = device_form(p, routes, False)
    pre = tw.route_segments(*form)
    suf = tw.route_segments(*form, reverse=True)
    whole = tw.Segment(*(x[:, -1] for x in pre))
    for j in range(pre.duration.shape[1] - 1):
        split = tw.concat(tw.Segment(*(x[:, j] for x in pre)), tw.Segment(*(x[:, j + 1] for x in suf)))
        for a, b in zip(split, whole):
            np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-5, atol=1e-4)


def test_a_window_forces_the_order_on_device_too():
    """The host's hand case (tests/test_constraints.py): 1 opens at 10, 2 closes at 3."""
    xy = [[0, 0], [1, 0], [-1, 0], [0, 2], [0, -2]]
    w = [[0, 100], [10, 20], [0, 3], [0, np.inf], [0, np.inf]]
    p = sj.Problem(sj.Instance.from_coords(xy), 1, 0, windows=w, max_targets=4)
    bad = tw.route_warp(*device_form(p, [[1, 2, 3, 4]], False))
    good = tw.route_warp(*device_form(p, [[2, 1, 3, 4]], False))
    assert float(bad[0][0]) == pytest.approx(9.0)  # at 2 at 12 against its closing at 3
    assert float(good[0][0]) == 0.0
    # the host's 16 + √5 (leaving at 0) less 2: leaving at 2 reaches 2 as it closes at 3, and
    # the other 5 waited at 1 cannot be saved
    assert float(good[1][0]) == pytest.approx(14 + np.sqrt(5))
    late_open = p.replace(windows=[[0, 100], [10, 20], [0, 30], [0, np.inf], [0, np.inf]])
    assert float(tw.route_warp(*device_form(late_open, [[2, 1, 3, 4]], False))[1][0]) == pytest.approx(
        9 + np.sqrt(5)
    )  # 2 open until 30: leave at 7, no waiting
