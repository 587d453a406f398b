"""Payloads (``demands`` / ``capacity``, demands that differ) solved by sine+: the partition's
repair, the local search's moves and kicks and the whole search keep every robot within its
capacity — a hand-checkable instance, a brute-force optimum, invariants over many seeds and both
ends of λ, the front, determinism, and the refusals."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from fleet_cases import brute_force

import sine_jax as sj
from sine_jax.local_search.core import local_search
from sine_jax.local_search.form import build_ls_arrays, from_ls, to_ls
from sine_jax.local_search.perturb import cross_kick, kick
from sine_jax.priors import partition
from sine_jax.priors.payload import respect_capacity
from sine_jax.problem.constraints import general_payload

QUICK = {"n_iters": 5, "n_ants": 8, "ils_steps": 40}


def loads(p: sj.Problem, routes) -> list[float]:
    return [float(p.demand[np.asarray(r, dtype=np.int64)].sum()) for r in routes]


def within(p: sj.Problem, routes) -> bool:
    return all(q <= c * (1 + 1e-9) for q, c in zip(loads(p, routes), p.capacities))


def random_problem(seed: int, mode: str, n: int = 20, m: int = 3, slack: float = 1.1) -> sj.Problem:
    """Random points and demands 1…9; capacities ``slack`` × an equal share (robot 0 a half
    share more, so that they differ)."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0, 100, (n, 2))
    depots = {"free": None, "shared": 0, "per_robot": list(range(m))}[mode]
    q = rng.integers(1, 10, n).astype(float)
    q[np.atleast_1d(depots) if depots is not None else []] = 0.0
    share = q.sum() / m * slack
    cap = [share * 1.5, share, share]
    return sj.Problem(sj.Instance.from_coords(xy), m, depots, demands=tuple(q), capacity=cap[:m])


# ------------------------------------------------------------------ hand-checkable
def test_a_capacity_forces_a_target_to_the_other_robot():
    """Two robots at x = 0; targets at x = 1, 2 (demand 3 each) and x = −1 (demand 1), capacity
    4: the targets on the right do not fit in one robot, so one of them rides with the left
    target. Without the capacity: routes of 4 (right) and 2 (left), 6 in all; with it: the route
    to x = 2 alone (4) and the one to x = 1 and x = −1 (4), 8 in all."""
    inst = sj.Instance.from_coords([[0, 0], [1, 0], [2, 0], [-1, 0]], name="line")
    plain = sj.Problem(inst, 2, 0)
    p = plain.replace(demands=(0, 3, 3, 1), capacity=4)
    assert general_payload(p)
    free = sj.solve(plain, lam=1.0, seed=0, **QUICK)
    assert sorted(free.lengths.tolist()) == pytest.approx([2.0, 4.0])
    for lam in (1.0, 0.0):
        r = sj.solve(p, lam=lam, seed=0, **QUICK)
        assert within(p, r.routes)
        assert sorted(r.lengths.tolist()) == pytest.approx([4.0, 4.0])
        assert sj.evaluate(p, r.routes, check=False).feasible


@pytest.mark.parametrize("lam", [1.0, 0.0])
def test_tiny_problem_reaches_the_brute_force_optimum(lam):
    rng = np.random.default_rng(5)
    inst = sj.Instance.from_coords(rng.uniform(0, 10, (8, 2)))
    p = sj.Problem(inst, 2, 0, demands=(0, 5, 1, 2, 4, 3, 1, 2), capacity=[10, 9])
    r = sj.solve(p, lam=lam, seed=0, n_iters=20, n_ants=8, ils_steps=80)
    assert within(p, r.routes)
    assert r.objective == pytest.approx(brute_force(p, lam, lambda parts: within(p, parts)), rel=1e-9)


# ------------------------------------------------------------------ invariants
@pytest.mark.parametrize("mode", ["free", "shared", "per_robot"])
def test_every_run_keeps_the_capacities(mode):
    """Two random instances, 4 seeds × λ ∈ {0, 1} in one batch each: every route within its
    robot's capacity, and sj.evaluate finds nothing broken."""
    for inst_seed in range(2):
        p = random_problem(inst_seed, mode, slack=1.03)
        runs = sj.solve_batch(p, seeds=range(4), lams=[0.0, 1.0], **QUICK)
        assert len(runs) == 8
        for r in runs:
            assert within(p, r.routes), (inst_seed, r.seed, r.params["lam"], loads(p, r.routes))
            assert sj.evaluate(p, r.routes, check=False).violations == ()


def test_capacities_with_skills_open_ends_and_speeds():
    p = random_problem(7, "per_robot", n=22).replace(
        ends="open", speeds=[1.0, 2.0, 1.5], requires={5: "a", 9: "a"}, skills=[None, "a", "a"]
    )
    for lam in (0.0, 1.0):
        r = sj.solve(p, lam=lam, seed=1, **QUICK)
        assert within(p, r.routes) and sj.evaluate(p, r.routes, check=False).feasible


def test_same_seed_same_routes():
    p = random_problem(2, "shared")
    a = sj.solve(p, lam=0.5, seed=4, **QUICK)
    b = sj.solve(p, lam=0.5, seed=4, **QUICK)
    assert [r.tolist() for r in a.routes] == [r.tolist() for r in b.routes]


def test_front_points_keep_the_capacities():
    p = random_problem(5, "shared", n=24)
    f = sj.front(p, time_limit=1e4, points=4, seeds=(0,), n_iters=3, ils_steps=6)
    assert len(f) >= 1
    for q in f:
        assert within(p, q.routes)
        ev = sj.evaluate(p, list(q.routes), check=False)
        assert ev.feasible and ev.total == pytest.approx(q.total)


# ------------------------------------------------------------------ the parts
@pytest.mark.parametrize("mode", ["free", "shared", "per_robot"])
def test_every_partition_method_keeps_the_capacities_and_the_bounds(mode):
    methods = ["angle", "kmeans", "mst"] + ([] if mode == "per_robot" else ["split", "split-max"])
    for seed in range(4):
        p = random_problem(seed, mode, n=30, slack=1.02)
        t, (lo, hi) = p.targets, p.bounds
        for method in methods:
            lab = partition(p, method, seed=seed)
            parts = [np.flatnonzero(lab == k) for k in range(p.n_robots)]
            sizes = np.bincount(lab[t], minlength=p.n_robots)
            assert within(p, parts), (seed, method, loads(p, parts))
            assert np.all((lo <= sizes) & (sizes <= hi)), (seed, method, sizes)


def test_labels_within_the_capacities_are_kept():
    p = random_problem(0, "shared", slack=3.0)  # any labels fit
    t = p.targets
    lab = np.arange(t.size) % p.n_robots
    assert respect_capacity(p, t, lab).tolist() == lab.tolist()


def test_equal_demands_stay_a_size_bound():
    inst = sj.Instance.from_coords(np.random.default_rng(0).uniform(0, 10, (9, 2)))
    p = sj.Problem(inst, 2, 0, demands=(0,) + (2.0,) * 8, capacity=10)
    assert not general_payload(p) and p.bounds[1].tolist() == [5, 5]
    assert build_ls_arrays(p).load is None


def _ls_case(seed: int):
    """A per-robot problem with payloads, a start within the capacities in LS form, its arrays."""
    p = random_problem(seed, "per_robot", n=26, slack=1.05)
    lab = partition(p, "kmeans", seed=seed)
    routes = [np.flatnonzero(lab == k) for k in range(p.n_robots)]
    ls = build_ls_arrays(p, n_cand=8)
    r, c = to_ls(p, routes, width=p.n)
    return p, ls, jnp.asarray(r), jnp.asarray(c)


@pytest.mark.parametrize("lam", [0.0, 1.0])
def test_local_search_moves_between_robots_only_within_capacity(lam):
    broke = False
    for seed in range(3):
        p, ls, r, c = _ls_case(seed)
        start = sj.evaluate(p, from_ls(p, r, c), lam=lam).objective
        s = local_search(r, c, ls, lam, True, inter=True, max_moves=500)
        routes = from_ls(p, s.routes, s.cnt)
        assert within(p, routes)
        assert sj.evaluate(p, routes, lam=lam).objective <= start + 1e-6
        free = local_search(r, c, ls._replace(load=None, capacity=None), lam, True, inter=True, max_moves=500)
        broke |= not within(p, from_ls(p, free.routes, free.cnt))
    assert broke  # the check is what keeps them: without it the search overloads a robot


def test_kicks_keep_the_capacities():
    p, ls, r, c = _ls_case(1)

    @jax.jit
    def kicked(key):
        r2, c2 = kick(key, r, c, ls, True, 6)
        return cross_kick(jax.random.fold_in(key, 1), r2, c2, ls, 8), c2

    for i in range(40):
        r3, c3 = kicked(jax.random.PRNGKey(i))
        assert within(p, from_ls(p, r3, c3)), i


# ------------------------------------------------------------------ refusals
def test_what_does_not_keep_capacities_is_refused():
    p = random_problem(0, "shared")
    with pytest.raises(ValueError, match=r"demands: not supported by algorithm 'sine' yet"):
        sj.solve(p, "sine", n_iters=1, n_ants=4)
    with pytest.raises(ValueError, match=r"demands: not supported by algorithm 'sine\+' with search='hgs'"):
        sj.solve(p, search="hgs", **QUICK)
    with pytest.raises(ValueError, match=r"partition: 'joint' does not keep the robots' capacities"):
        sj.solve(p, partition="joint", **QUICK)
    lab = np.full(p.n, -1, dtype=np.int64)
    lab[p.targets] = 1
    lab[p.targets[:2]] = [0, 2]
    msg = r"partition: robot 1 is given targets of demand [\d.]+ in all, above"
    with pytest.raises(ValueError, match=msg):
        sj.solve(p, partition=lab, **QUICK)
    routes = [list(p.targets[:-2]), [int(p.targets[-2])], [int(p.targets[-1])]]
    with pytest.raises(ValueError, match=r"initial: routes\[0\]: carries demands"):
        sj.solve(p, initial=routes, ils_steps=2)
