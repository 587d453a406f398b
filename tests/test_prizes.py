"""Optional targets with rewards (``prizes`` / ``required``) solved by sine+: its local search
drops and inserts optional targets, scoring ``J − Σ reward visited`` — a reward just worth its
detour and one just not, a brute-force optimum, the budget form (a range that cannot reach
everything), invariants over many seeds, determinism, the moves themselves, and the refusals."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest
from fleet_cases import brute_force

import sine_jax as sj
from sine_jax.local_search.core import local_search
from sine_jax.local_search.form import build_ls_arrays, from_ls, to_ls
from sine_jax.priors import partition

QUICK = {"n_iters": 5, "n_ants": 8, "ils_steps": 40}


def visits_required(p: sj.Problem, routes) -> bool:
    seen = np.concatenate([np.asarray(r, dtype=np.int64) for r in routes] + [np.zeros(0, np.int64)])
    need = p.targets[p.required_mask[p.targets]]
    return set(need.tolist()) <= set(seen.tolist()) and len(seen) == len(set(seen.tolist()))


def random_problem(seed: int, mode: str, n: int = 20, m: int = 3, share: float = 0.5) -> sj.Problem:
    """Random points; a ``share`` of the targets optional, each with a reward of 0 … 40 (the
    square is 100 wide, so some are worth their detour and some are not)."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0, 100, (n, 2))
    depots = {"free": None, "shared": 0, "per_robot": list(range(m))}[mode]
    first = {"free": 0, "shared": 1, "per_robot": m}[mode]
    required = [True] * n
    for i in range(first, n):
        required[i] = bool(rng.random() >= share)
    if all(required[first:]):
        required[first] = False
    prizes = rng.uniform(0, 40, n).round(2)
    prizes[:first] = 0.0  # depots carry no reward
    prizes = prizes.tolist()
    return sj.Problem(sj.Instance.from_coords(xy), m, depots, prizes=prizes, required=required)


# ------------------------------------------------------------------ hand-checkable
def test_a_reward_just_worth_its_detour_and_one_just_not():
    """One robot at the origin must visit (10, 0) (a round trip of 20). Target 2 at (10, 3) adds
    3 + √109 − 10 = 3.440 to the route and pays 3.5: visited. Target 3 at (10, −3.2) adds
    3.2 + √110.24 − 10 = 3.700 and pays 3.6: left out (both add 7.140 for 7.1). J = 23.440 − 3.5."""
    inst = sj.Instance.from_coords([[0, 0], [10, 0], [10, 3], [10, -3.2]], name="detours")
    p = sj.Problem(inst, 1, 0, prizes=[0, 0, 3.5, 3.6], required=[True, True, False, False])
    for seed in range(3):
        r = sj.solve(p, lam=1.0, seed=seed, **QUICK)
        assert sorted(r.routes[0].tolist()) == [1, 2]
        assert r.objective == pytest.approx(10 + 3 + np.sqrt(109) - 3.5)
        assert r.evaluation.prize == pytest.approx(3.5)


def test_the_reward_counts_at_every_lambda():
    """λ = 0.5 weighs the longest route too: target 4 (a detour of 5.05 on the other robot's
    route, reward 4.0) is worth it there and not at λ = 1."""
    inst = sj.Instance.from_coords([[0, 0], [10, 0], [10, 3], [-10, 0], [-10, 4.2]], name="pz")
    p = sj.Problem(inst, 2, 0, prizes=[0, 0, 3.5, 0, 4.0], required=[True, True, False, True, False])
    one = sj.solve(p, lam=1.0, seed=0, **QUICK)
    half = sj.solve(p, lam=0.5, seed=0, **QUICK)
    assert 4 not in np.concatenate(one.routes).tolist() and 2 in np.concatenate(one.routes).tolist()
    assert {2, 4} <= set(np.concatenate(half.routes).tolist())
    for r, lam in ((one, 1.0), (half, 0.5)):
        assert r.objective == pytest.approx(sj.evaluate(p, r.routes, lam=lam).objective)


@pytest.mark.parametrize("lam", [1.0, 0.0])
def test_tiny_problem_reaches_the_brute_force_optimum(lam):
    rng = np.random.default_rng(7)
    inst = sj.Instance.from_coords(rng.uniform(0, 10, (7, 2)))
    p = sj.Problem(
        inst, 2, 0, prizes=[0, 0, 4, 0, 6, 2, 5], required=[True, True, False, True, False, False, False]
    )
    r = sj.solve(p, lam=lam, seed=0, n_iters=20, n_ants=8, ils_steps=80)
    assert visits_required(p, r.routes)
    assert r.objective == pytest.approx(brute_force(p, lam), rel=1e-9, abs=1e-9)


def test_a_range_that_cannot_reach_everything_takes_the_reward_it_can():
    """The budget form: every target optional, rewards far above the lengths, a range of 24.
    Without the range the robot (at the origin) takes all three (36.3 for 110); with it, not
    both 50s at (10, 0) and (0, 10) (10 + √200 + 10 = 34.1): one of them and the 10 at (0, −2)
    — (10, 0): 2 + √104 + 10 = 22.2, J = 22.2 − 60; (0, 10): 2 + 12 + 10 = 24, J = 24 − 60."""
    inst = sj.Instance.from_coords([[0, 0], [10, 0], [0, 10], [0, -2]], name="budget")
    free = sj.Problem(inst, 1, 0, prizes=[0, 50, 50, 10], required=[True, False, False, False])
    p = free.replace(max_length=24)
    assert sj.solve(free, lam=1.0, seed=0, **QUICK).evaluation.prize == pytest.approx(110.0)
    for lam in (1.0, 0.0):
        r = sj.solve(p, lam=lam, seed=0, **QUICK)
        ev = sj.evaluate(p, r.routes)
        assert ev.feasible and ev.max <= 24 and ev.prize == pytest.approx(60.0)
        assert sorted(r.routes[0].tolist()) == [1, 3] and ev.total == pytest.approx(12 + np.sqrt(104))


# ------------------------------------------------------------------ invariants
@pytest.mark.parametrize("mode", ["free", "shared", "per_robot"])
def test_every_run_visits_the_required_targets(mode):
    """Two random instances, 4 seeds × λ ∈ {0, 1} in one batch: every required target on a
    route, none twice, sj.evaluate finds nothing broken and the objective is its own."""
    for inst_seed in range(2):
        p = random_problem(inst_seed, mode)
        runs = sj.solve_batch(p, seeds=range(4), lams=[0.0, 1.0], **QUICK)
        assert len(runs) == 8
        skipped = 0
        for r in runs:
            assert visits_required(p, r.routes), (inst_seed, r.seed)
            ev = sj.evaluate(p, r.routes, lam=r.params["lam"])
            assert ev.violations == () and r.objective == pytest.approx(ev.objective)
            skipped += p.n_targets - sum(len(x) for x in r.routes)
        assert skipped > 0  # some reward is not worth its detour


def test_optional_targets_with_skills_payloads_and_speeds():
    rng = np.random.default_rng(3)
    p = random_problem(4, "per_robot", n=22).replace(
        speeds=[1.0, 2.0, 1.5],
        requires={5: "a", 9: "a"},
        skills=[None, "a", "a"],
        demands=tuple(rng.integers(1, 5, 22).astype(float) * (np.arange(22) >= 3)),
        capacity=40,
    )
    for lam in (0.0, 1.0):
        r = sj.solve(p, lam=lam, seed=1, **QUICK)
        assert visits_required(p, r.routes) and sj.evaluate(p, r.routes, check=False).feasible


def test_optional_targets_beyond_the_fleets_capacity_are_shed():
    """Capacities that hold 60 % of the demand, every target optional with a reward above any
    detour: the partition cannot fit them all, the search starts by shedding the ones of least
    reward per unit of demand and ends within every capacity."""
    rng = np.random.default_rng(9)
    n, m = 24, 3
    q = rng.integers(1, 6, n).astype(float)
    q[0] = 0.0
    cap = float(np.floor(q.sum() * 0.6 / m))
    p = sj.Problem(
        sj.Instance.from_coords(rng.uniform(0, 100, (n, 2))), m, 0,
        demands=tuple(q), capacity=cap, prizes=[0.0] + [500.0] * (n - 1), required=[True] + [False] * (n - 1),
    )  # fmt: skip
    for lam in (1.0, 0.0):
        r = sj.solve(p, lam=lam, seed=0, **QUICK)
        ev = sj.evaluate(p, r.routes)
        assert ev.feasible and all(q[x].sum() <= cap for x in r.routes)
        assert q[np.concatenate(r.routes)].sum() > 0.5 * m * cap  # rewards that high fill the robots


def test_the_colonys_own_local_search_keeps_every_target():
    """With the colony's intra-route LS on (``n_ls``) the drop and insert moves stay the ILS's:
    the colony's tours keep their targets, and the answer is a valid plan."""
    p = random_problem(6, "shared")
    r = sj.solve(p, lam=1.0, seed=0, n_ls=2, **QUICK)
    assert visits_required(p, r.routes) and sj.evaluate(p, r.routes).violations == ()


def test_same_seed_same_routes():
    p = random_problem(2, "shared")
    a = sj.solve(p, lam=0.5, seed=4, **QUICK)
    b = sj.solve(p, lam=0.5, seed=4, **QUICK)
    assert [r.tolist() for r in a.routes] == [r.tolist() for r in b.routes]


# ------------------------------------------------------------------ the moves
def _drop_insert_optimal(p: sj.Problem, routes, K: int = 8) -> bool:
    """At λ = 1: no optional target on a route saves more than its reward by leaving (its
    robot above its least size), and none on no route costs less than its reward to insert
    next to one of its ``K`` nearest targets on a route (the LS's candidate neighbours)."""
    D = p.instance.distance_matrix()
    lo, hi = p.bounds
    tol = 1e-4 * max(1.0, sj.evaluate(p, routes).total)
    where = {int(v): (k, i) for k, r in enumerate(routes) for i, v in enumerate(r)}
    for v in p.targets[~p.required_mask[p.targets]]:
        v = int(v)
        if v in where:
            k, i = where[v]
            nodes = p.route_nodes(k, list(routes[k]))
            a, b = nodes[i], nodes[i + 2]
            if len(routes[k]) > lo[k] and D[a, v] + D[v, b] - D[a, b] > p.prize[v] + tol:
                return False
            continue
        near = [int(c) for c in np.argsort(D[v]) if int(c) in where][:K]
        for c in near:
            k, i = where[c]
            if len(routes[k]) >= hi[k]:
                continue
            nodes = p.route_nodes(k, list(routes[k]))
            for a, b in ((nodes[i + 1], nodes[i + 2]), (nodes[i], nodes[i + 1])):  # after c, before c
                if D[a, v] + D[v, b] - D[a, b] < p.prize[v] - tol:
                    return False
    return True


def test_local_search_drops_what_does_not_pay_and_inserts_what_does():
    """From every target on a route (rewards 0 … 8: some do not pay), the LS ends where no
    single drop or insert improves, having dropped some and never a required one; from only
    the required targets (one kept where a route would be empty) it ends at such a point too."""
    for seed in range(3):
        p = random_problem(seed, "per_robot", n=26)
        p = p.replace(prizes=(np.asarray(p.prize) / 5).round(2).tolist())
        ls = build_ls_arrays(p, n_cand=8)
        lab = partition(p, "kmeans", seed=seed)
        routes = [np.flatnonzero(lab == k) for k in range(p.n_robots)]
        r, c = to_ls(p, routes, width=p.n)
        s = local_search(jnp.asarray(r), jnp.asarray(c), ls, 1.0, True, inter=True, max_moves=2000)
        out = from_ls(p, s.routes, s.cnt)
        assert visits_required(p, out) and _drop_insert_optimal(p, out)
        assert sj.evaluate(p, out).objective < sj.evaluate(p, routes).objective
        assert sum(len(x) for x in out) < p.n_targets  # something was dropped
        lean = [x[p.required_mask[x]] if p.required_mask[x].any() else x[:1] for x in out]
        r2, c2 = to_ls(p, lean, width=p.n)
        s2 = local_search(jnp.asarray(r2), jnp.asarray(c2), ls, 1.0, True, inter=True, max_moves=2000)
        back = from_ls(p, s2.routes, s2.cnt)
        assert visits_required(p, back) and _drop_insert_optimal(p, back)
        assert sj.evaluate(p, back).objective <= sj.evaluate(p, lean).objective


# ------------------------------------------------------------------ refusals
def test_what_does_not_search_optional_targets_is_refused():
    p = random_problem(0, "shared")
    with pytest.raises(ValueError, match=r"prizes: not supported by algorithm 'sine' yet"):
        sj.solve(p, "sine", n_iters=1, n_ants=4)
    with pytest.raises(ValueError, match=r"required: optional targets are not supported .* search='hgs'"):
        sj.solve(p, search="hgs", **QUICK)
    with pytest.raises(ValueError, match=r"required: the front trades total travel .* by sj.front"):
        sj.front(p, time_limit=1.0)
