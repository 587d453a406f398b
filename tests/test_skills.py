"""Skills (``requires`` / ``skills``) solved by sine+: the partition, the local search's moves
and kicks and the whole search keep every target with a robot that may visit it — a
hand-checkable instance, a brute-force optimum, invariants over many seeds and both ends of
λ, the front, determinism, and the refusals."""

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
from sine_jax.priors.skills import skill_sizes
from sine_jax.problem.constraints import assignable

QUICK = {"n_iters": 5, "n_ants": 8, "ils_steps": 40}


def pts(*xy) -> sj.Instance:
    return sj.Instance.from_coords([list(p) for p in xy], name="pts")


def keeps_skills(p: sj.Problem, routes) -> bool:
    ok = p.allowed
    return all(ok[k, np.asarray(r, dtype=np.int64)].all() for k, r in enumerate(routes))


def random_problem(seed: int, mode: str, n: int = 18, m: int = 3, share: float = 0.6) -> sj.Problem:
    """Random points, a random share of the targets needing one of three skills; robot 0 has
    ``a``, robot 1 ``b``, robot 2 ``a`` and ``c`` (so ``b`` targets are robot 1's alone)."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0, 100, (n, 2))
    depots = {"free": None, "shared": 0, "per_robot": list(range(m))}[mode]
    first = {"free": 0, "shared": 1, "per_robot": m}[mode]
    req = {i: str(rng.choice(["a", "b", "c"])) for i in range(first, n) if rng.random() < share}
    return sj.Problem(sj.Instance.from_coords(xy), m, depots, requires=req, skills=[{"a"}, {"b"}, {"a", "c"}])


# ------------------------------------------------------------------ hand-checkable
def test_a_skill_forces_a_target_away_from_the_nearest_robot():
    """Robot 0 starts at x = 0, robot 1 at x = 100; target 2 at x = 1 needs a camera, which only
    robot 1 has: it flies there (198 for its round trip), robot 0 keeps target 3 (x = 2: 4)."""
    inst = pts((0, 0), (100, 0), (1, 0), (2, 0), (99, 0))
    plain = sj.Problem(inst, 2, depots=(0, 1))
    p = plain.replace(requires={2: "camera"}, skills=[None, "camera"])
    free = sj.solve(plain, lam=1.0, seed=0, **QUICK)
    assert sorted(free.routes[0].tolist()) == [2, 3]  # without the skill robot 0 takes it
    for lam in (1.0, 0.0):
        r = sj.solve(p, lam=lam, seed=0, **QUICK)
        assert 2 in r.routes[1].tolist() and r.routes[0].tolist() == [3]
        assert r.lengths.tolist() == pytest.approx([4.0, 198.0])
        assert sj.evaluate(p, r.routes, check=False).feasible


@pytest.mark.parametrize("lam", [1.0, 0.0])
def test_tiny_problem_reaches_the_brute_force_optimum(lam):
    rng = np.random.default_rng(3)
    inst = sj.Instance.from_coords(rng.uniform(0, 10, (7, 2)))
    p = sj.Problem(inst, 2, 0, requires={1: "a", 2: "a", 3: "b"}, skills=[{"a"}, {"b"}])
    r = sj.solve(p, lam=lam, seed=0, n_iters=20, n_ants=8, ils_steps=60)
    assert keeps_skills(p, r.routes)
    assert r.objective == pytest.approx(brute_force(p, lam, lambda parts: keeps_skills(p, parts)), rel=1e-9)


# ------------------------------------------------------------------ invariants
@pytest.mark.parametrize("mode", ["free", "shared", "per_robot"])
def test_every_run_keeps_the_skills(mode):
    """Two random instances and skills, 4 seeds × λ ∈ {0, 1} in one batch each: every route keeps
    its robot's skills, and sj.evaluate finds nothing broken."""
    for inst_seed in range(2):
        p = random_problem(inst_seed, mode)
        runs = sj.solve_batch(p, seeds=range(4), lams=[0.0, 1.0], **QUICK)
        assert len(runs) == 8
        for r in runs:
            assert keeps_skills(p, r.routes), (inst_seed, r.seed, r.params["lam"])
            assert sj.evaluate(p, r.routes, check=False).violations == ()


def test_open_ends_and_speeds_keep_the_skills():
    p = random_problem(7, "per_robot", n=20).replace(ends="open", speeds=[1.0, 2.0, 1.5])
    for lam in (0.0, 1.0):
        r = sj.solve(p, lam=lam, seed=1, **QUICK)
        assert keeps_skills(p, r.routes) and sj.evaluate(p, r.routes, check=False).feasible


def test_same_seed_same_routes():
    p = random_problem(2, "shared")
    a = sj.solve(p, lam=0.5, seed=4, **QUICK)
    b = sj.solve(p, lam=0.5, seed=4, **QUICK)
    assert [r.tolist() for r in a.routes] == [r.tolist() for r in b.routes]


def test_front_points_keep_the_skills():
    p = random_problem(5, "shared", n=24)
    f = sj.front(p, time_limit=1e4, points=4, seeds=(0,), n_iters=3, ils_steps=6)
    assert len(f) >= 1
    for q in f:
        assert keeps_skills(p, q.routes)
        ev = sj.evaluate(p, list(q.routes), check=False)
        assert ev.feasible and ev.total == pytest.approx(q.total)


def test_replan_after_a_failure_keeps_the_skills():
    """Robots 0 and 1 have skill ``a``, robot 2 none: when robot 0 drops out its ``a`` targets
    can only go to robot 1."""
    rng = np.random.default_rng(4)
    inst = sj.Instance.from_coords(rng.uniform(0, 100, (16, 2)))
    need = {i: "a" for i in range(1, 16) if rng.random() < 0.4}
    p = sj.Problem(inst, 3, 0, requires=need, skills=["a", "a", None])
    res = sj.solve(p, lam=1.0, seed=0, **QUICK)
    rr = sj.replan(p, res, {"failed": [0]}, ils_steps=20)
    assert rr.routes[0].size == 0 and keeps_skills(p, rr.routes)
    assert set(need) <= set(rr.routes[1].tolist())
    assert sorted(np.concatenate(rr.routes).tolist()) == p.targets.tolist()


# ------------------------------------------------------------------ the parts
@pytest.mark.parametrize("mode", ["free", "shared", "per_robot"])
def test_every_partition_method_keeps_the_skills_and_the_bounds(mode):
    methods = ["angle", "kmeans", "mst"] + ([] if mode == "per_robot" else ["split", "split-max"])
    for seed in range(4):
        p = random_problem(seed, mode, n=30)
        t, (lo, hi) = p.targets, p.bounds
        for method in methods:
            lab = partition(p, method, seed=seed)[t]
            sizes = np.bincount(lab, minlength=p.n_robots)
            assert p.allowed[lab, t].all(), (seed, method)
            assert np.all((lo <= sizes) & (sizes <= hi)), (seed, method, sizes)


def test_partition_is_unchanged_where_it_keeps_the_skills():
    p = random_problem(0, "shared", share=0.0)  # no target needs a skill: requires is None
    assert p.requires is None
    q = p.replace(requires={1: "a"}, skills=[{"a"}] * 3)  # every robot may visit everything
    for method in ("angle", "kmeans", "split"):
        assert partition(p, method).tolist() == partition(q, method).tolist()


def test_skill_sizes_are_closest_to_the_wanted_ones():
    ok = np.array([[1, 1, 1, 0, 0, 0, 0, 0, 0, 0], [1] * 10], dtype=bool)
    assert skill_sizes(ok, [1, 1], [9, 9], want=[5, 5]).tolist() == [3, 7]
    assert skill_sizes(ok, [5, 5], [5, 5], want=[5, 5]) is None
    assert skill_sizes(ok, [1, 1], [9, 9], want=[2, 8]).tolist() == [2, 8]


def test_assignable_agrees_with_the_integer_program():
    """The host feasibility flow (problem layer, no scipy) against the sizes' integer program."""
    rng = np.random.default_rng(0)
    seen = set()
    for _ in range(300):
        m, n_t = int(rng.integers(1, 5)), int(rng.integers(1, 12))
        ok = rng.random((m, n_t)) < rng.uniform(0.2, 0.9)
        lo = rng.integers(0, 4, m)
        hi = lo + rng.integers(0, 6, m)
        must = rng.random(n_t) < 0.8
        want = skill_sizes(ok, lo, hi, must=must)
        assert assignable(ok, lo, hi, must) == (want is not None), (ok, lo, hi, must)
        seen.add(want is not None)
    assert seen == {True, False}


def _ls_case(seed: int):
    """A per-robot problem with skills, an eligible start in LS form and its arrays."""
    p = random_problem(seed, "per_robot", n=26)
    lab = partition(p, "kmeans", seed=seed)
    routes = [np.flatnonzero(lab == k) for k in range(p.n_robots)]
    ls = build_ls_arrays(p, n_cand=8)
    r, c = to_ls(p, routes, width=p.n)
    return p, ls, jnp.asarray(r), jnp.asarray(c)


@pytest.mark.parametrize("lam", [0.0, 1.0])
def test_local_search_moves_between_robots_only_where_skills_allow(lam):
    for seed in range(3):
        p, ls, r, c = _ls_case(seed)
        start = sj.evaluate(p, from_ls(p, r, c), lam=lam).objective
        s = local_search(r, c, ls, lam, True, inter=True, max_moves=500)
        routes = from_ls(p, s.routes, s.cnt)
        assert keeps_skills(p, routes)
        assert sj.evaluate(p, routes, lam=lam).objective <= start + 1e-6
        free = local_search(r, c, ls._replace(allowed=None), lam, True, inter=True, max_moves=500)
        if seed == 0:  # the mask is what keeps them: without it the search breaks the skills
            assert not keeps_skills(p, from_ls(p, free.routes, free.cnt))


def test_kicks_keep_the_skills():
    p, ls, r, c = _ls_case(1)

    @jax.jit
    def kicked(key):
        r2, c2 = kick(key, r, c, ls, True, 6)
        return cross_kick(jax.random.fold_in(key, 1), r2, c2, ls, 8), c2

    for i in range(40):
        r3, c3 = kicked(jax.random.PRNGKey(i))
        assert keeps_skills(p, from_ls(p, r3, c3)), i


# ------------------------------------------------------------------ refusals
def test_problems_the_skills_and_bounds_cannot_meet_are_refused():
    xy = np.random.default_rng(0).uniform(0, 10, (11, 2))
    need = {i: "a" for i in range(3, 11)}
    with pytest.raises(
        ValueError, match=r"requires: robot 1 \(skills \[\]\) may visit 2 targets, fewer than"
    ):
        sj.Problem(sj.Instance.from_coords(xy), 2, 0, min_targets=5, requires=need, skills=["a", None])
    need = {i: "a" for i in range(1, 8)}  # robot 0 must take 7 targets but may take 5 at most
    with pytest.raises(ValueError, match=r"requires: no assignment of the targets"):
        sj.Problem(sj.Instance.from_coords(xy), 2, 0, max_targets=5, requires=need, skills=["a", None])


def test_what_does_not_keep_skills_is_refused():
    p = random_problem(0, "shared")
    with pytest.raises(ValueError, match=r"requires: not supported by algorithm 'sine' yet"):
        sj.solve(p, "sine", n_iters=1, n_ants=4)
    with pytest.raises(ValueError, match=r"search='hgs'"):
        sj.solve(p, search="hgs", **QUICK)
    with pytest.raises(ValueError, match=r"partition: 'joint' does not keep the robots' skills"):
        sj.solve(p, partition="joint", **QUICK)
    lab = np.zeros(p.n, dtype=np.int64) - 1
    lab[p.targets] = np.arange(p.n_targets) % 3
    bad = int(p.targets[~p.allowed[lab[p.targets], p.targets]][0])
    with pytest.raises(ValueError, match=rf"partition: target {bad} is given to robot \d, which lacks"):
        sj.solve(p, partition=lab, **QUICK)
    t = p.targets[~p.allowed[0, p.targets]][0]
    routes = [[int(t)], [], []]
    others = [int(i) for i in p.targets if i != t]
    routes[1], routes[2] = others[::2], others[1::2]
    with pytest.raises(ValueError, match=rf"initial: routes\[0\]: target {int(t)} needs the skills"):
        sj.solve(p, initial=routes, ils_steps=2)
