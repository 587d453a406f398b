"""Open paths, separate ends, robot speeds and range limits (hand-checkable instances, the
device forms against the host evaluation, and every algorithm on a fleet problem)."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest

import sine_jax as sj
from sine_jax.layout import prepare
from sine_jax.local_search.core import local_search, rank, route_lengths
from sine_jax.local_search.form import build_ls_arrays, from_ls, to_ls
from sine_jax.objectives import tour_lengths


def line(*xs) -> sj.Instance:
    return sj.Instance.from_coords([[x, 0.0] for x in xs], name="line")


# ------------------------------------------------------------------ hand-checkable
@pytest.mark.parametrize("alg", ["sine+", "sine"])
def test_open_path_on_four_points(alg):
    # depot at 0, targets at 1, 2, 3: the open path is 0 → 1 → 2 → 3 = 3 (closed: 6)
    inst = line(0, 1, 2, 3)
    p = sj.Problem(inst, 1, depots=0, ends="open")
    assert sj.evaluate(p, [[1, 2, 3]]).total == pytest.approx(3.0)
    assert sj.evaluate(p, [[3, 2, 1]]).total == pytest.approx(5.0)  # 3 out, then back to 1
    r = sj.solve(p, alg, n_iters=20, seed=0)
    assert r.total == pytest.approx(3.0)
    assert r.routes[0].tolist() == [1, 2, 3]
    # two robots from the depot at 0 over targets at -1, 1, 2: {-1} and {1, 2}: 1 + 2
    p2 = sj.Problem(line(0, -1, 1, 2), 2, depots=(0, 0), ends="open")
    r2 = sj.solve(p2, alg, lam=1.0, n_iters=20, seed=0)
    assert r2.total == pytest.approx(3.0)
    assert sorted(sorted(x.tolist()) for x in r2.routes) == [[1], [2, 3]]


def test_end_at_a_node():
    # start at 0, end at node 3 (x = 3): 0 → 1 → 2 → 3 is 3; node 3 is no target
    p = sj.Problem(line(0, 1, 2, 3), 1, depots=0, ends=[3])
    assert p.targets.tolist() == [1, 2]
    assert p.route_nodes(0, [1, 2]).tolist() == [0, 1, 2, 3]
    r = sj.solve(p, "sine+", n_iters=20, seed=0)
    assert r.total == pytest.approx(3.0) and r.routes[0].tolist() == [1, 2]
    with pytest.raises(ValueError, match="depot node 3"):
        sj.evaluate(p, [[1, 2, 3]])
    # per robot: one returns, one is open, one ends at a node
    inst = sj.Instance.from_coords([[0, 0], [10, 0], [1, 0], [2, 0], [0, 1], [0, 2]])
    p3 = sj.Problem(inst, 3, depots=(0, 0, 0), ends=["start", "open", 1])
    assert p3.robot_ends.tolist() == [0, -1, 1]
    ev = sj.evaluate(p3, [[4], [5], [2, 3]])
    assert ev.lengths.tolist() == pytest.approx([2.0, 2.0, 10.0])


def test_fleet_errors():
    inst = line(0, 1, 2, 3)
    with pytest.raises(ValueError, match=r"ends: .*needs a start per robot"):
        sj.Problem(inst, 1, ends="open")
    with pytest.raises(ValueError, match="ends: expected 2 entries"):
        sj.Problem(inst, 2, depots=0, ends=["open"])
    with pytest.raises(ValueError, match=r"ends\[0\]: node 9 out of range"):
        sj.Problem(inst, 1, depots=0, ends=[9])
    with pytest.raises(ValueError, match=r"speeds: robot 1 has 0\.0"):
        sj.Problem(inst, 2, depots=0, speeds=[1, 0])
    with pytest.raises(ValueError, match="speeds: expected one value per robot"):
        sj.Problem(inst, 2, depots=0, speeds=[1, 2, 3])
    with pytest.raises(ValueError, match="max_length: robot 0 has nan"):
        sj.Problem(inst, 1, depots=0, max_length=float("nan"))


def test_speeds_faster_robot_carries_twice():
    rng = np.random.default_rng(3)
    xy = np.vstack([[0.5, 0.5], rng.random((40, 2))])
    p = sj.Problem(sj.Instance.from_coords(xy), 2, depots=(0, 0), speeds=[1.0, 2.0])
    r = sj.solve(p, "sine+", lam=0.0, n_iters=100, seed=0)
    ratio = r.lengths[1] / r.lengths[0]
    assert 1.6 < ratio < 2.5, r.lengths
    ev = sj.evaluate(p, r.routes, lam=0.0)
    assert ev.times == pytest.approx(r.lengths / [1.0, 2.0])
    assert ev.objective == pytest.approx(ev.times.max())
    assert abs(ev.times[0] - ev.times[1]) < 0.15 * ev.times.max()


def test_range_infeasible_up_front():
    # a target 5 away: a closed route needs 10, an open one 5
    inst = line(0, 5, 1)
    with pytest.raises(ValueError, match="max_length: target 1 is out of every robot's range"):
        sj.Problem(inst, 1, depots=0, max_length=9.0)
    sj.Problem(inst, 1, depots=0, max_length=10.0)
    sj.Problem(inst, 1, depots=0, ends="open", max_length=5.0)
    with pytest.raises(ValueError, match="max_length: target 1"):
        sj.Problem(inst, 1, depots=0, ends="open", max_length=4.0)
    p = sj.Problem(inst, 1, depots=0, max_length=10.0)
    assert sj.evaluate(p, [[2, 1]]).total == pytest.approx(10.0)
    # free cycles: a target alone is a cycle of length 0, so no range refuses one up front
    free = sj.Problem(line(0, 5, 1, 7), 2, max_length=1.0)
    assert free.length_limit.tolist() == [1.0, 1.0] and free.mode == "free"


def test_range_that_binds():
    # Min-sum from a depot at the origin over a box of four targets at x = 3..5, y = ±1, and
    # one at (0, 1). Unconstrained, one robot takes the box (√10 + 2 + 2 + 2 + √10 = 12.32)
    # and the other (0, 1) (2.0). A range of 11.5 forbids that: the box must be split.
    xy = [[0, 0], [3, -1], [3, 1], [5, -1], [5, 1], [0, 1]]
    inst = sj.Instance.from_coords(xy)
    free = sj.solve(sj.Problem(inst, 2, depots=(0, 0)), "sine+", lam=1.0, n_iters=50, seed=0)
    assert free.total == pytest.approx(2 * np.sqrt(10) + 6 + 2)
    assert free.max == pytest.approx(2 * np.sqrt(10) + 6)
    p = sj.Problem(inst, 2, depots=(0, 0), max_length=11.5)
    r = sj.solve(p, "sine+", lam=1.0, n_iters=50, seed=0)
    assert r.max <= 11.5
    assert r.total > free.total + 1
    sj.evaluate(p, r.routes)  # validates the range
    # sine's fixed partition meets a looser range (the box alone: 12.32)
    loose = sj.Problem(inst, 2, depots=(0, 0), max_length=12.5)
    assert sj.solve(loose, "sine", lam=1.0, n_iters=20, seed=0).max <= 12.5


def test_no_solution_within_range_is_an_error_that_keeps_the_result():
    rng = np.random.default_rng(2)
    xy = np.vstack([[0.0, 0.0], rng.random((30, 2)) * 10])
    inst = sj.Instance.from_coords(xy)
    # every target is reachable alone, but two robots cannot cover all within this range
    reach = 2 * np.linalg.norm(xy[1:], axis=1).max()
    p = sj.Problem(inst, 2, depots=(0, 0), max_length=reach * 1.01)
    with pytest.raises(sj.InfeasibleError, match="max_length: the best solution found") as e:
        sj.solve(p, "sine", n_iters=5, seed=0)
    (res,) = e.value.results
    assert len(res.routes) == 2 and res.max > reach * 1.01


# ------------------------------------------------------------------ device forms
def fleet_problem(seed: int) -> sj.Problem:
    rng = np.random.default_rng(seed)
    n, m = int(rng.integers(8, 30)), int(rng.integers(1, 4))
    inst = sj.Instance.from_coords(rng.random((n, 2)) * 100)
    depots = tuple(int(d) for d in rng.choice(n, m))
    kinds = ["start", "open", int(rng.integers(n))]
    ends = [kinds[int(rng.integers(3))] for _ in range(m)]
    speeds = rng.uniform(0.5, 2.0, m).round(3)
    return sj.Problem(inst, m, depots, ends=ends, speeds=speeds)


@pytest.mark.parametrize("seed", range(8))
def test_device_forms_measure_routes_as_the_host(seed):
    p = fleet_problem(seed)
    prep = prepare(p, n_ants=4, partition="kmeans", seed=seed)
    routes = prep.layout.to_routes(np.asarray(prep.arrays.seed_tours))
    host = sj.evaluate(p, routes)
    dev = np.asarray(tour_lengths(prep.arrays.seed_tours, prep.arrays))
    np.testing.assert_allclose(dev, host.times, rtol=1e-5)  # block form: times
    # LS form: lengths, and a local search whose result the host agrees with
    ls = build_ls_arrays(p)
    r, c = to_ls(p, routes)
    np.testing.assert_allclose(
        np.asarray(route_lengths(ls.D, jnp.asarray(r), jnp.asarray(c))), host.lengths, 1e-5
    )
    st = local_search(jnp.asarray(r), jnp.asarray(c), ls, 0.5, has_depot=True, inter=True, max_moves=200)
    out = from_ls(p, st.routes, st.cnt)
    after = sj.evaluate(p, out, lam=0.5)
    _, score = rank(route_lengths(ls.D, st.routes, st.cnt), ls, 0.5)
    assert after.objective <= sj.evaluate(p, routes, lam=0.5).objective + 1e-6
    assert after.objective == pytest.approx(float(score) - 1e-4 * after.times.sum(), rel=1e-5)


def test_local_search_keeps_and_reaches_the_range():
    rng = np.random.default_rng(5)
    xy = np.vstack([[0.0, 0.0], rng.random((24, 2)) * 10])
    inst = sj.Instance.from_coords(xy)
    base = sj.Problem(inst, 2, depots=(0, 0))
    # a start past the range: everything on robot 0 but one target
    routes = [list(range(1, 24)), [24]]
    cap = 0.6 * sj.evaluate(base, routes).lengths[0]
    p = base.replace(max_length=cap)
    ls = build_ls_arrays(p)
    r, c = to_ls(p, routes)
    st = local_search(jnp.asarray(r), jnp.asarray(c), ls, 1.0, has_depot=True, inter=True, max_moves=500)
    out = from_ls(p, st.routes, st.cnt)
    assert sj.evaluate(p, out).max <= cap  # the search brought it within the range


@pytest.mark.parametrize("alg", sorted(sj.ALGORITHMS))
def test_every_algorithm_on_a_fleet_problem(alg):
    rng = np.random.default_rng(0)
    xy = np.vstack([[0.0, 0.0], [5.0, 5.0], rng.random((18, 2)) * 10])
    inst = sj.Instance.from_coords(xy)
    p = sj.Problem(
        inst, 3, depots=(0, 0, 1), ends=["open", 1, "start"], speeds=[1.0, 1.5, 2.0], max_length=60
    )
    r = sj.solve(p, alg, n_iters=3, n_ants=8, seed=0)
    ev = sj.evaluate(p, r.routes, lam=r.params["lam"])
    assert ev.objective == pytest.approx(r.objective)
    assert r.max <= 60
