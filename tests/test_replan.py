"""Replanning (``sj.replan``, ``sj.replan_batch``, ``sine-jax replan``) and the warm start it
runs on (``solve(..., initial=routes)``): the problem a state leaves, hand-checked on a line,
its invariants on a random instance, determinism, the command line's JSON, the ValueErrors."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

import sine_jax as sj
from sine_jax.cli import main
from sine_jax.solver.remaining import remaining_problem, warm_routes

STEPS = {"ils_steps": 5}  # a few ILS rounds: the line's optimum needs no more


@pytest.fixture
def line():
    """Depot 0 at x = 0, targets 1, 2 at x = 1, 2 and 3, 4 at x = −1, −2; robot 0 flies right,
    robot 1 left: each route is 4 long."""
    inst = sj.Instance.from_coords([[0, 0], [1, 0], [2, 0], [-1, 0], [-2, 0]], name="line")
    return sj.Problem(inst, 2, depots=0), [[1, 2], [3, 4]]


def test_failed_robot_targets_go_to_the_other(line):
    """Robot 1 fails at the depot: robot 0 flies both sides, 2 · (2 + 2) = 8 long (4 more); the
    targets 3 and 4 move from robot 1 to robot 0."""
    p, prev = line
    rr = sj.replan(p, prev, {"failed": [1]}, **STEPS)
    assert sorted(rr.routes[0].tolist()) == [1, 2, 3, 4] and rr.routes[1].size == 0
    assert rr.lengths[0] == pytest.approx(8.0) and np.isnan(rr.lengths[1])
    assert rr.previous_lengths.tolist() == pytest.approx([4.0, 4.0])
    assert rr.delta_lengths[0] == pytest.approx(4.0) and np.isnan(rr.delta_lengths[1])
    assert rr.moved == {3: (1, 0), 4: (1, 0)}
    assert rr.max_increase == pytest.approx(4.0)
    assert rr.problem.n_robots == 1 and rr.remaining.robots.tolist() == [0]


def test_position_range_and_determinism(line):
    """Robot 0 visited 1 and stands there with a range of 10: it starts at 1, ends at the depot
    with 10 − 1 = 9 left, and 1 → 2 → −1 → −2 → 0 is 7 (8 in all); the same call again gives
    the same routes."""
    p, prev = line
    p = p.replace(max_length=10.0)
    state = {"done": [1], "positions": [1, None], "failed": [1]}
    rr = sj.replan(p, prev, state, seed=3, **STEPS)
    rem = rr.remaining
    assert rem.travelled[0] == pytest.approx(1.0)
    assert rem.problem.max_length == pytest.approx((9.0,))
    assert int(rem.nodes[rem.problem.robot_depots[0]]) == 1 and int(rem.nodes[rem.problem.robot_ends[0]]) == 0
    assert sorted(rr.routes[0].tolist()) == [2, 3, 4]
    assert rr.result.lengths[0] == pytest.approx(7.0) and rr.lengths[0] == pytest.approx(8.0)
    again = sj.replan(p, prev, state, seed=3, **STEPS)
    assert [r.tolist() for r in again.routes] == [r.tolist() for r in rr.routes]


def test_batch_each_robot_lost_alone(line):
    """The default scenarios lose each robot alone; on the symmetric line both cost 4 more."""
    p, prev = line
    b = sj.replan_batch(p, prev, **STEPS)
    assert [sc["failed"] for sc in b.scenarios] == [[0], [1]]
    assert b.increases.tolist() == pytest.approx([4.0, 4.0])
    assert b.worst == pytest.approx(4.0) and b.mean == pytest.approx(4.0)


def test_invariants_on_a_random_instance():
    """Half of every route flown, robot 1 failed, a target removed and a point added: every
    target left is visited exactly once, by a robot that did not fail; none done or removed is;
    the new points are numbered from n; the search ends no worse than its warm start."""
    rng = np.random.default_rng(5)
    inst = sj.Instance.from_coords(rng.uniform(0, 100, (30, 2)), name="u30")
    p = sj.Problem(inst, 3, depots=0)
    prev = [list(range(1, 11)), list(range(11, 21)), list(range(21, 30))]
    done = [t for r in prev for t in r[:4]]
    state = {
        "done": done,
        "failed": [1],
        "removed": [29],
        "added": [[50.0, 50.0]],
        "positions": [4, None, None],
    }
    rr = sj.replan(p, prev, state, **STEPS)
    left = (set(range(1, 30)) - set(done) - {29}) | {30}
    visits = [int(t) for r in rr.routes for t in r]
    assert sorted(visits) == sorted(left)
    assert rr.routes[1].size == 0 and not set(visits) & (set(done) | {29})
    assert rr.remaining.points.tolist() == [[50.0, 50.0]] and int(rr.remaining.nodes[-1]) == 30
    start = warm_routes(rr.remaining, prev)
    warm = sj.evaluate(rr.problem, start, lam=rr.result.params["lam"]).objective
    assert rr.result.objective <= warm + 1e-6
    moved_from_1 = {t for t, (a, _) in rr.moved.items() if a == 1}
    assert moved_from_1 == set(range(15, 21))  # every target robot 1 had left


def test_warm_start_argument(line):
    """``solve(initial=...)`` starts sine+'s ILS at the given routes (its colony skipped); other
    algorithms and wrong routes are refused by name."""
    p, prev = line
    res = sj.solve(p, initial=prev, **STEPS)
    assert res.history["phase"].tolist() == ["ils"] * 5 and "ils_best" in res.history
    assert res.objective <= sj.evaluate(p, prev, lam=res.params["lam"]).objective + 1e-9
    with pytest.raises(ValueError, match=re.escape("initial: only 'sine+' with search='ils'")):
        sj.solve(p, "sine", initial=prev)
    with pytest.raises(ValueError, match=re.escape("initial: routes: expected 2 routes")):
        sj.solve(p, initial=prev[:1])


def test_remaining_problem_forms(line):
    """Open ends stay open, size bounds and the range lose what was flown, a point position is
    a new node (its distance flown included), free cycles pass through the positions."""
    p, prev = line
    rem = remaining_problem(p.replace(ends="open", max_targets=3), prev, {"done": [1]})
    assert rem.problem.ends == "open" and rem.problem.max_targets == (2, 3)
    assert rem.travelled.tolist() == pytest.approx([1.0, 0.0])
    rem = remaining_problem(p, prev, {"done": [1], "positions": [[1.5, 0.0], None]})
    assert rem.travelled[0] == pytest.approx(1.5) and int(rem.nodes[rem.problem.robot_depots[0]]) == p.n
    assert rem.problem.robot_ends.tolist() == [int(np.flatnonzero(rem.nodes == 0)[0])] * 2
    free = sj.Problem(p.instance, 2)
    assert remaining_problem(free, [[0, 1, 2], [3, 4]], {"done": [1]}).problem.depots is None
    rem = remaining_problem(free, [[0, 1, 2], [3, 4]], {"positions": [1, 3]})
    assert rem.problem.closed and rem.nodes[rem.problem.robot_depots].tolist() == [1, 3]


@pytest.mark.parametrize(
    ("state", "message"),
    [
        ({"failed": [5]}, "failed: 5 is not a robot of the problem (0..1)"),
        ({"failed": [0, 1]}, "failed: every robot (0, 1) failed"),
        ({"done": [0]}, "done: 0 is not a target"),
        ({"done": [9]}, "done: 9 is not a target"),
        ({"removed": ["x"]}, "removed: 'x' is not a target"),
        ({"positions": [1]}, "positions: expected one entry per robot (2), got 1"),
        ({"positions": [1, "a"]}, "positions[1]: expected a node id in [0, 5), an (x, y) point or null"),
        ({"added": [2]}, "added: node 2 is a target already"),
        ({"added": [0]}, "added: node 0 is where a robot starts or ends"),
        ({"where": 1}, "state: unknown field 'where'"),
        ({"done": [1, 2, 3]}, "state: 1 target(s) left for 2 robots"),
        ([1], "state: expected a dict"),
    ],
)
def test_bad_states_name_the_field(line, state, message):
    p, prev = line
    with pytest.raises(ValueError, match=re.escape(message)):
        sj.replan(p, prev, state)


def test_bad_problems_and_previous(line):
    """A range already flown, a point on explicit weights, time windows, size bounds the robots
    left cannot meet and a previous solution of another problem are refused by name."""
    p, prev = line
    with pytest.raises(ValueError, match=re.escape("max_length: robot 0 flew 4 of its 4")):
        sj.replan(p.replace(max_length=4.0), prev, {"done": [1, 2], "positions": [0, None]})
    explicit = sj.Problem(sj.Instance.from_matrix(p.instance.dist), 2, depots=0)
    with pytest.raises(ValueError, match=re.escape("positions[0]: the point [1.5, 0.0] needs distances")):
        sj.replan(explicit, prev, {"positions": [[1.5, 0.0], None]})
    timed = p.replace(windows=[(0.0, 100.0)] * 5)
    with pytest.raises(ValueError, match=re.escape("windows: replanning a problem with time windows")):
        sj.replan(timed, prev, {})
    balanced = sj.Problem.balanced(p.instance, 2, depots=0)  # 2 targets each: robot 0 cannot take 4
    with pytest.raises(
        ValueError, match=re.escape("max_targets: bounds sum to 2, fewer than the 4 targets (in the")
    ):
        sj.replan(balanced, prev, {"failed": [1]})
    with pytest.raises(ValueError, match=re.escape("previous: routes: expected 2 routes")):
        sj.replan(p, [[1, 2, 3, 4]], {})
    with pytest.raises(ValueError, match=re.escape("scenarios: a team of one robot")):
        sj.replan_batch(sj.Problem(p.instance, 1, depots=0), [[1, 2, 3, 4]])


def test_cli_round_trip(tmp_path, capsys):
    """``sine-jax replan`` on a saved solution writes what ``sj.replan`` returns; a bad state is
    one line on stderr and exit status 2."""
    inst = sj.resolve_instance("uniform-12")
    p = sj.Problem(inst, 2, depots=0)
    prev = [list(range(1, 7)), list(range(7, 12))]
    sj.write_solution_json(tmp_path / "sol.json", p, prev)
    state = {"done": [1, 2, 7], "failed": [1], "positions": [2, None]}
    (tmp_path / "state.json").write_text(json.dumps(state))
    out = tmp_path / "replan.json"
    argv = ["replan", str(tmp_path / "sol.json"), "--state", str(tmp_path / "state.json"), "--json", str(out)]
    assert main(argv) == 0
    rec = json.loads(out.read_text())
    rr = sj.replan(p, prev, state)
    assert rec["format"] == "sine_jax.replan/1" and rec["n_robots"] == 2
    assert [r["route"] for r in rec["robots"]] == [r.tolist() for r in rr.routes]
    assert rec["robots"][0]["length"] == pytest.approx(rr.lengths[0]) and rec["robots"][1]["failed"]
    assert rec["moved"] == {str(t): list(ab) for t, ab in rr.moved.items()}
    assert rec["done"] == [1, 2, 7] and rec["robots"][0]["start"] == 2
    (tmp_path / "bad.json").write_text(json.dumps({"failed": [4]}))
    capsys.readouterr()
    with pytest.raises(SystemExit) as e:
        main(["replan", str(tmp_path / "sol.json"), "--state", str(tmp_path / "bad.json")])
    err = capsys.readouterr().err
    assert e.value.code == 2 and err.count("\n") == 1 and "failed: 4 is not a robot" in err
