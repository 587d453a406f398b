"""The fleet's constraints on a Problem (sine_jax.problem.constraints): validation, and
sj.evaluate's scores and checks under dwell times, windows, payloads, skills and rewards — each on
a case small enough to check by hand."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import sine_jax as sj
from sine_jax.problem.constraints import FIELDS

# depot 0 at the origin; targets on the axes: 1 at (1, 0), 2 at (-1, 0), 3 at (0, 2), 4 at (0, -2)
XY = [[0, 0], [1, 0], [-1, 0], [0, 2], [0, -2]]


def inst():
    return sj.Instance.from_coords(XY, name="cross")


def horizon(**wins):
    """Windows: the depot's horizon [0, 100], every target [0, inf] but those given."""
    w = [[0.0, 100.0]] + [[0.0, np.inf]] * 4
    for node, win in wins.items():
        w[int(node[1:])] = win
    return w


# ---------------------------------------------------------------------------------- the model
def test_plain_problem_is_unchanged():
    p = sj.Problem(inst(), 2, 0)
    assert p.constraints == ()
    assert all(getattr(p, f) is None for f in FIELDS)
    ev = sj.evaluate(p, [[1, 3], [2, 4]])
    assert ev.times.tolist() == ev.lengths.tolist()
    assert (ev.prize, ev.violations, ev.waiting, ev.loads) == (0.0, (), None, None)


def test_fields_are_normalised_and_immutable():
    p = sj.Problem(
        inst(), 2, 0, service=2, demands=[0, 1, 2, 3, 4], capacity=10, requires={3: "cam"},
        skills=[{"cam", "arm"}, None], prizes=1.5, required=[True, True, True, True, False],
    )  # fmt: skip
    assert p.service == (0.0, 2.0, 2.0, 2.0, 2.0)
    assert p.capacity == (10.0, 10.0)
    assert p.requires == (frozenset(),) * 3 + (frozenset({"cam"}), frozenset())
    assert p.skills == (frozenset({"cam", "arm"}), frozenset())
    assert p.prizes == (0.0, 1.5, 1.5, 1.5, 1.5) and p.required[4] is False
    assert p.allowed[:, 3].tolist() == [True, False]
    assert p.constraints == ("service", "demands", "capacity", "requires", "skills", "prizes", "required")
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.service = None  # type: ignore[misc]
    assert p.replace(service=None).constraints[0] == "demands"
    assert "constraints" in repr(p)


def test_required_true_and_no_skill_needs_are_no_constraint():
    p = sj.Problem(inst(), 2, 0, required=True, requires=[None] * 5, skills=["a", "b"])
    assert p.required is None and p.requires is None and p.constraints == ("skills",)


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(service=-1), r"service: node 1 has -1.0"),
        (dict(service=[1, 1, 1, 1, 1]), r"service: node 0 is a depot"),
        (dict(service=[1, 1]), r"service: expected .* one value per node \(5\)"),
        (dict(windows=[[0, 1]] * 4), r"windows: expected one \[early, late\] pair per node"),
        (dict(windows=horizon(n2=[5, 4])), r"windows: node 2 has \[5.0, 4.0\]"),
        (
            dict(windows=horizon(n1=[0, 0.5])),
            r"windows: target 1's window \[0, 0.5\] cannot be met: the earliest",
        ),
        (dict(windows=horizon(n3=[99, 100])), r"windows: target 3's .* cannot be back at its end"),
        (dict(demands=[0, 1, 1, 1, 1]), r"demands: given without capacity"),
        (dict(capacity=3), r"capacity: given without demands"),
        (dict(demands=[0, 1, 1, 1, 5], capacity=4), r"demands: target 4 has demand 5, above the capacity"),
        (dict(demands=3, capacity=5), r"demands: the required targets' demands sum to 12, more than .* 10"),
        (dict(capacity=0, demands=1), r"capacity: robot 0 has 0.0"),
        (dict(requires={3: "cam"}), r"requires: target 3 needs the skills \['cam'\], which no robot has"),
        (dict(requires={0: "cam"}, skills=["cam", None]), r"requires: node 0 is a depot"),
        (dict(requires={9: "cam"}), r"requires: key 9 is no node index"),
        (dict(skills=["cam"]), r"skills: expected one entry per robot \(2\), got 1"),
        (dict(skills=[3, None]), r"skills\[0\]: expected a skill name"),
        (dict(prizes=1), r"prizes: every target is required"),
        (dict(prizes=[0, 1, 2], required=False), r"prizes: expected .* one value per node"),
        (dict(required=[True, False]), r"required: expected True, False or one bool per node"),
    ],
)
def test_bad_constraints_are_refused_naming_the_field(kw, match):
    with pytest.raises(ValueError, match=match):
        sj.Problem(inst(), 2, 0, **kw)


def test_a_demand_only_an_unskilled_robot_could_carry_is_refused():
    """Target 3 needs a camera; the one robot with a camera carries too little for it."""
    with pytest.raises(
        ValueError, match=r"demands: target 3 .* every robot that may visit it \(the largest 2\)"
    ):
        sj.Problem(
            inst(), 2, 0, demands=[0, 1, 1, 3, 1], capacity=[2, 5], requires={3: "cam"}, skills=["cam", None]
        )


def test_windows_need_depots():
    with pytest.raises(ValueError, match=r"windows: need depots"):
        sj.Problem(inst(), 2, None, windows=horizon())


# ---------------------------------------------------------------------------------- evaluate
def test_service_time_adds_to_the_route_time():
    p = sj.Problem(inst(), 2, 0, service=[0, 3, 3, 0.5, 0.5])
    ev = sj.evaluate(p, [[1, 3], [2, 4]], lam=1.0)
    lengths = 1 + np.sqrt(5) + 2
    assert ev.lengths == pytest.approx([lengths, lengths])
    assert ev.times == pytest.approx([lengths + 3.5, lengths + 3.5])
    assert ev.objective == pytest.approx(2 * lengths + 7)
    assert ev.total == pytest.approx(2 * lengths)  # lengths stay distances


def test_service_time_over_speed_and_on_an_open_path():
    p = sj.Problem(inst(), 1, 0, ends="open", speeds=2.0, service=1.0, min_targets=4)
    ev = sj.evaluate(p, [[1, 2, 3, 4]])
    assert ev.lengths[0] == pytest.approx(1 + 2 + np.sqrt(5) + 4)  # no leg back
    assert ev.times[0] == pytest.approx(ev.lengths[0] / 2 + 4)  # dwell after the last target too


def test_a_window_forces_the_order():
    """Target 1 opens at 10, target 2 closes at 3: 1 then 2 arrives at 2 only at 12."""
    p = sj.Problem(inst(), 1, 0, windows=horizon(n1=[10, 20], n2=[0, 3]), max_targets=4)
    with pytest.raises(
        ValueError, match=r"routes\[0\]: arrives at target 2 at 12, after its window \[0, 3\]"
    ):
        sj.validate(p, [[1, 2, 3, 4]])
    bad = sj.evaluate(p, [[1, 2, 3, 4]], check=False)
    assert not bad.feasible and "target 2" in bad.violations[0]
    ev = sj.evaluate(p, [[2, 1, 3, 4]])
    # 2 at 1, 1 at 3 (wait to 10), 3 at 10 + √5, 4 at 14 + √5, back at 16 + √5
    assert ev.waiting == pytest.approx([7.0])
    assert ev.times == pytest.approx([16 + np.sqrt(5)])
    assert ev.lengths == pytest.approx([9 + np.sqrt(5)])
    assert ev.feasible


def test_the_depot_window_is_the_horizon():
    p = sj.Problem(inst(), 2, 0, windows=[[5, 12]] + [[0, np.inf]] * 4)
    ev = sj.evaluate(p, [[1, 2], [3, 4]], check=False)
    assert ev.times == pytest.approx([4.0, 8.0])  # both leave at 5: back at 9 and at 13
    assert len(ev.violations) == 1
    with pytest.raises(
        ValueError, match=r"routes\[1\]: back at its end \(node 0\) at 13, after its window closes at 12"
    ):
        sj.validate(p, [[1, 2], [3, 4]])
    p2 = p.replace(windows=[[5, 13]] + [[0, np.inf]] * 4)
    assert sj.evaluate(p2, [[1, 2], [3, 4]]).feasible


def test_a_skill_forces_the_assignment():
    p = sj.Problem(inst(), 2, 0, requires={3: "cam", 4: ["cam", "arm"]}, skills=[{"cam", "arm"}, ["arm"]])
    with pytest.raises(
        ValueError, match=r"routes\[1\]: target 3 needs the skills \['cam'\], which robot 1 lacks"
    ):
        sj.validate(p, [[1, 4], [3, 2]])
    assert sj.evaluate(p, [[3, 4], [1, 2]]).feasible


def test_capacity_bounds_each_route_load():
    p = sj.Problem(inst(), 2, 0, demands=[0, 4, 1, 4, 1], capacity=[5, 6])
    with pytest.raises(ValueError, match=r"routes\[0\]: carries demands 8, above robot 0's capacity 5"):
        sj.validate(p, [[1, 3], [2, 4]])
    ev = sj.evaluate(p, [[1, 2], [3, 4]])
    assert ev.loads.tolist() == [5.0, 5.0]


def test_a_reward_just_worth_its_detour_and_one_just_not():
    """Target 4 costs a detour of 4 (out 2 and back 2): a reward of 4.5 pays for it, 3.5 does not."""
    for prize, worth in ((4.5, True), (3.5, False)):
        p = sj.Problem(inst(), 1, 0, prizes=[0, 0, 0, 0, prize], required=[True] * 4 + [False])
        visit, skip = sj.evaluate(p, [[1, 2, 3, 4]]), sj.evaluate(p, [[1, 2, 3]])
        assert visit.lengths[0] - skip.lengths[0] == pytest.approx(4.0)  # 3 → 4 → 0 for 3 → 0
        assert visit.prize == prize and skip.prize == 0.0
        assert visit.objective == pytest.approx(visit.lengths[0] - prize)
        assert (visit.objective < skip.objective) == worth


def test_required_targets_cannot_be_skipped():
    p = sj.Problem(inst(), 2, 0, prizes=1, required=[True, True, True, False, False])
    assert sj.evaluate(p, [[1], [2]]).prize == 2.0
    with pytest.raises(ValueError, match=r"routes: required target 2 is not visited"):
        sj.validate(p, [[1], [3]])
    ev = sj.evaluate(p, [[1], [3]], check=False)
    assert ev.violations == ("routes: required target 2 is not visited",)


def test_solvers_refuse_what_they_cannot_search_under():
    cases = [
        (dict(windows=horizon()), r"windows: not supported by algorithm 'sine' yet"),
        (dict(demands=[0, 1, 1, 1, 2], capacity=4), r"demands: not supported by algorithm 'sine' yet"),
        (dict(prizes=1, required=False), r"prizes: not supported"),
        (dict(requires={3: "a"}, skills=["a", "b"]), r"requires: not supported"),
        (
            dict(service=1.0, speeds=[1, 2]),
            r"service: not supported by algorithm 'sine' with robots of different",
        ),
        (dict(service=1.0, max_length=50), r"service: not supported by algorithm 'sine' with max_length"),
    ]
    for kw, match in cases:
        with pytest.raises(ValueError, match=match):
            sj.solve(sj.Problem(inst(), 2, 0, **kw), "sine", n_iters=1, n_ants=4)


def test_one_demand_per_target_makes_capacity_a_size_bound():
    p = sj.Problem(inst(), 2, 0, demands=2, capacity=[3, 8])
    assert p.bounds[1].tolist() == [1, 4]  # ⌊3 / 2⌋, ⌊8 / 2⌋ (of 4 targets)
    assert sj.Problem(inst(), 2, 0, demands=[0, 1, 2, 1, 1], capacity=3).bounds[1].tolist() == [4, 4]
    with pytest.raises(
        ValueError, match=r"capacity: robot 0 has capacity 1, below the demand of every target"
    ):
        sj.Problem(inst(), 2, 0, demands=2, capacity=[1, 10])
    with pytest.raises(
        ValueError, match=r"demands: every target has demand 2, so the robots carry 3 targets"
    ):
        sj.Problem(inst(), 2, 0, demands=2, capacity=[3, 5])  # 8 of demand fits 8 of capacity, not 4 targets
    res = sj.solve(p, "sine", n_ants=4, n_iters=3)
    ev = sj.evaluate(p, res.routes)
    assert ev.loads[0] <= 3 and len(res.routes[0]) == 1 and ev.feasible


def test_solvers_search_under_dwell_times_folded_into_the_legs():
    """The device's J (float32, dwell times folded into the legs) is the host's J over route
    times, on closed routes and open paths: the fold holds Σ dwell exactly."""
    rng = np.random.default_rng(0)
    xy = rng.uniform(0, 10, (10, 2))
    service = np.r_[0, rng.uniform(0, 3, 9)]
    for ends in ("start", "open"):
        p = sj.Problem(sj.Instance.from_coords(xy), 2, 0, service=service, ends=ends, speeds=2.0)
        res = sj.solve(p, "sine", n_ants=4, n_iters=5, lam=0.3)
        ev = sj.evaluate(p, res.routes, lam=0.3)
        assert ev.times == pytest.approx(ev.lengths / 2 + [service[r].sum() for r in res.routes])
        assert res.objective == pytest.approx(ev.objective)
        assert res.history["best"][-1] == pytest.approx(ev.objective, rel=1e-5)


@pytest.mark.slow
def test_a_long_dwell_takes_a_robot_of_its_own_at_min_max():
    """Min-max over route times: target 1 dwells 10, so it goes alone (time 12) and the other
    robot takes the three others (4.83); without the dwell, two and two would be best."""
    p = sj.Problem(inst(), 2, 0, service=[0, 10, 0, 0, 0])
    res = sj.solve(p, "sine+", n_iters=10, lam=0.0, time_limit=20)
    assert sorted(map(len, res.routes)) == [1, 3] and [1] in [r.tolist() for r in res.routes]
    assert res.objective == pytest.approx(12.0)


# ---------------------------------------------------------------------------------- files
def fleet_problem():
    return sj.Problem(
        inst(), 2, 0, service=[0, 1, 1, 2, 2], windows=horizon(n1=[3, 9]), demands=[0, 1, 2, 3, 4],
        capacity=[5, 9], requires={4: "cam"}, skills=[None, ["cam", "arm"]], prizes=[0, 0, 0, 1, 2],
        required=[True, True, True, False, False],
    )  # fmt: skip


def test_solution_json_round_trip_carries_the_constraints(tmp_path):
    from sine_jax.solution_io import problem_constraints

    p = fleet_problem()
    rec = sj.write_solution_json(tmp_path / "s.json", p, [[2, 1], [4]])
    assert rec["windows"][0] == [0.0, 100.0] and rec["windows"][2] == [0.0, None]
    assert rec["requires"][4] == ["cam"] and rec["skills"][1] == ["arm", "cam"]
    # robot 0: 2 at 1 (dwell 1), 1 at 4 (dwell 1), back at 6; robot 1: 4 at 2, dwell 2, back at 6
    assert rec["times"] == pytest.approx([6.0, 6.0]) and rec["waiting"] == [0.0, 0.0]
    assert rec["loads"] == [3.0, 4.0] and rec["prize"] == 2.0
    assert rec["objective"] == pytest.approx(12.0 - 2.0)
    back = sj.read_solution_json(tmp_path / "s.json", p)
    assert back["prize"] == 2.0 and back["loads"].tolist() == [3.0, 4.0]
    rebuilt = sj.Problem(p.instance, 2, 0, **problem_constraints(rec))
    assert all(getattr(rebuilt, f) == getattr(p, f) for f in FIELDS)
    with pytest.raises(
        ValueError, match=r"s.json: capacity: the file has \[5.0, 9.0\], the problem \[5.0, 10.0\]"
    ):
        sj.read_solution_json(tmp_path / "s.json", p.replace(capacity=[5, 10]))
    with pytest.raises(ValueError, match=r"service: the file has"):
        sj.read_solution_json(tmp_path / "s.json", sj.Problem(p.instance, 2, 0))


def test_exports_carry_the_schedule_and_loads(tmp_path):
    p = fleet_problem()
    routes = [[2, 1], [4]]
    fc = sj.routes_geojson(p, routes)
    line = fc["features"][0]["properties"]
    assert (line["time"], line["waiting"], line["load"], line["prize"]) == (6.0, 0.0, 3.0, 0.0)
    pts = [
        f["properties"]
        for f in fc["features"]
        if f["geometry"]["type"] == "Point" and f["properties"]["robot"] == 0
    ]
    assert [(q["node"], q["arrival"], q["begin"], q["service"], q["load"]) for q in pts] == [
        (0, 0.0, 0.0, 0.0, 0.0),
        (2, 1.0, 1.0, 1.0, 2.0),
        (1, 4.0, 4.0, 1.0, 3.0),
    ]
    text = sj.write_stops_csv(tmp_path / "s.csv", p, routes).read_text()
    rows = [r.split(",") for r in text.splitlines()]
    assert rows[0][-6:] == ["arrival", "begin", "service", "demand", "load", "prize"]
    assert rows[3][-6:] == ["4.0", "4.0", "1.0", "1.0", "3.0", "0.0"]  # robot 0 at target 1
    assert rows[4][4] == "depot" and rows[4][-6:-4] == ["6.0", "6.0"]  # back at the depot at 6
    plain = sj.write_stops_csv(tmp_path / "p.csv", sj.Problem(inst(), 2, 0), [[2, 1], [3, 4]]).read_text()
    assert plain.splitlines()[0].endswith("leg_length,unit")


# ---------------------------------------------------------------------------------- property
FIELD_NAMES = (*FIELDS, "max_targets", "n_robots")


@st.composite
def constrained(draw):
    n = draw(st.integers(3, 7))
    xy = draw(st.lists(st.tuples(st.integers(0, 9), st.integers(0, 9)), min_size=n, max_size=n))
    m = draw(st.integers(1, n - 1))
    maybe = lambda s: draw(st.one_of(st.none(), s))  # noqa: E731
    nums = st.lists(st.one_of(st.floats(-1, 20), st.just(float("nan"))), min_size=n, max_size=n)
    kw = dict(
        service=maybe(st.one_of(st.floats(-1, 5), nums.map(lambda v: [0.0, *v[1:]]))),
        windows=maybe(st.lists(st.tuples(st.floats(0, 30), st.floats(0, 60)), min_size=n, max_size=n)),
        demands=maybe(nums.map(lambda v: [0.0, *v[1:]])),
        capacity=maybe(st.floats(0.5, 40)),
        requires=maybe(st.dictionaries(st.integers(1, n - 1), st.sampled_from(["a", "b", ("a", "b")]))),
        skills=maybe(st.lists(st.sampled_from([None, "a", "b", ("a", "b")]), min_size=m, max_size=m)),
        prizes=maybe(st.floats(0, 5)),
        required=maybe(st.one_of(st.booleans(), st.lists(st.booleans(), min_size=n, max_size=n))),
    )
    return xy, m, {k: v for k, v in kw.items() if v is not None}, draw(st.randoms(use_true_random=False))


@settings(max_examples=60, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(constrained())
def test_any_constraints_give_a_problem_or_a_value_error_naming_a_field(case):
    xy, m, kw, rnd = case
    try:
        p = sj.Problem(sj.Instance.from_coords(xy), m, 0, **kw)
    except ValueError as e:
        assert str(e).split(":")[0].split("[")[0] in FIELD_NAMES, str(e)
        return
    targets = list(map(int, p.targets))
    rnd.shuffle(targets)
    keep = [t for t in targets if p.required_mask[t] or rnd.random() < 0.5]
    if len(keep) < m:
        return
    routes = [keep[k::m] for k in range(m)]
    ev = sj.evaluate(p, routes, check=False)
    try:
        sj.validate(p, routes)
        assert ev.feasible
    except ValueError as e:
        assert not ev.feasible or "bounds" in str(e), (str(e), ev.violations)


def test_lower_bound_refuses_the_constraints():
    p = sj.Problem(sj.Instance.from_coords(np.random.default_rng(0).uniform(0, 9, (9, 2))), 2, min_targets=3,
                   prizes=1, required=[True] * 8 + [False])  # fmt: skip
    with pytest.raises(ValueError, match=r"prizes: lower_bound bounds the total length of identical robots"):
        sj.lower_bound(p)
