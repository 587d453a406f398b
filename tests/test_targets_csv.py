"""The targets table (``sj.read_targets_csv``, ``--targets``) and the fleet table's
``capacity`` / ``skills`` columns: round trips into Problem fields, bad input naming the file,
line, column and value, and the command line solving under skills."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

import sine_jax as sj
from sine_jax.cli import main

BUDGET = ["--iters", "4", "--ants", "4", "--chunk", "2"]


def _tsp(tmp_path, n: int = 12):
    """A small TSPLIB file: node 0 (TSPLIB's 1) in the middle, the others around it."""
    rng = np.random.default_rng(0)
    xy = np.vstack([[50, 50], rng.integers(0, 100, (n - 1, 2))])
    body = "".join(f"{i + 1} {x} {y}\n" for i, (x, y) in enumerate(xy))
    path = tmp_path / "tiny.tsp"
    head = f"NAME : tiny\nTYPE : TSP\nDIMENSION : {n}\nEDGE_WEIGHT_TYPE : EUC_2D\n"
    path.write_text(f"{head}NODE_COORD_SECTION\n{body}EOF\n")
    return path


def _labelled(n: int = 6) -> sj.Instance:
    xy = np.random.default_rng(1).uniform(0, 10, (n, 2))
    return sj.Instance.from_coords(xy, name="lab", labels=[f"p{i}" for i in range(n)])


# ------------------------------------------------------------------ round trips
def test_every_column_round_trips_into_the_problem_fields(tmp_path):
    inst = _labelled()
    f = tmp_path / "t.csv"
    f.write_text(
        "node,service,early,late,skills,reward,demand,required\n"
        "0,,0,100,,,,\n"  # the depot: its horizon
        "1,2.5,10,20,camera;arm,,1,\n"
        "p2,1,,inf,camera,,2,true\n"
        "4,,5,,,3.5,1,no\n"
    )
    kw = sj.read_targets_csv(f, inst, fixed=[0])
    assert kw["service"] == (0.0, 2.5, 1.0, 0.0, 0.0, 0.0)
    assert kw["windows"] == ((0, 100), (10, 20), (0, np.inf), (0, np.inf), (5, np.inf), (0, np.inf))
    assert kw["requires"] == {1: frozenset({"camera", "arm"}), 2: frozenset({"camera"})}
    assert kw["prizes"] == (0.0, 0.0, 0.0, 0.0, 3.5, 0.0)
    assert kw["demands"] == (0.0, 1.0, 2.0, 0.0, 1.0, 0.0)
    assert kw["required"] == (True, True, True, True, False, True)
    p = sj.Problem(inst, 2, 0, capacity=5, skills=[{"camera", "arm"}, "camera"], **kw)
    assert p.requires[1] == {"camera", "arm"} and p.prize[4] == 3.5 and p.time_windows[1].tolist() == [10, 20]


def test_missing_columns_set_nothing_and_space_separated_skills(tmp_path):
    f = tmp_path / "t.csv"
    f.write_text("node\tskills\n3\ta b\n")
    assert sj.read_targets_csv(f, _labelled()) == {"requires": {3: frozenset({"a", "b"})}}
    f.write_text("node,service\n3,1\n")
    assert sj.read_targets_csv(f, _labelled()) == {"service": (0.0, 0.0, 0.0, 1.0, 0.0, 0.0)}


def test_fleet_table_reads_capacity_and_skills(tmp_path):
    f = tmp_path / "fleet.csv"
    f.write_text("start,capacity,skills\np0,10,camera;arm\np0,,\n")
    kw = sj.read_fleet_csv(f, _labelled())
    assert kw["capacity"] == (10.0, np.inf)
    assert kw["skills"] == (frozenset({"camera", "arm"}), frozenset())
    f.write_text("start,capacity\np0,-1\n")
    with pytest.raises(ValueError, match=rf"{f}: line 2: capacity: '-1'; expected a number > 0"):
        sj.read_fleet_csv(f, _labelled())


BAD = {
    "unknown column": ("node,colour\n1,red\n", r"line 1: column 'colour': expected node, service"),
    "no node column": ("service\n1\n", r"line 1: column 'node': every row names its node"),
    "empty node": ("node,service\n,1\n", r"line 2: node: empty"),
    "node out of range": ("node,service\n1,1\n6,2\n", r"line 3: node: '6' is out of range \[0, 6\)"),
    "unknown label": ("node,service\nq9,1\n", r"line 2: node: no node has the label 'q9'"),
    "node twice": ("node,service\n1,1\np1,2\n", r"line 3: node: 'p1' is node 1, already on line 2"),
    "non-numeric": ("node,service\n1,slow\n", r"line 2: service: non-numeric value 'slow'"),
    "negative": ("node,reward\n1,-2\n", r"line 2: reward: '-2'; expected a finite number >= 0"),
    "window backwards": ("node,early,late\n2,9,3\n", r"line 2: early: '9' is after late '3'"),
    "early infinite": ("node,early\n2,inf\n", r"line 2: early: 'inf'; expected a finite number"),
    "bad flag": ("node,required\n2,maybe\n", r"line 2: required: 'maybe'; expected true or false"),
    "depot service": ("node,service\n0,4\n", r"line 2: service: node 0 is a depot or an end"),
    "ragged": ("node,service\n1,1,3\n", r"line 2: expected 2 columns, got 3"),
    "no rows": ("node,service\n", r"file: a header but no targets"),
}


@pytest.mark.parametrize("text, match", list(BAD.values()), ids=list(BAD))
def test_bad_targets_tables_name_the_file_line_column_and_value(text, match, tmp_path):
    f = tmp_path / "t.csv"
    f.write_text(text)
    with pytest.raises(ValueError, match=rf"^{f}: {match}"):
        sj.read_targets_csv(f, _labelled(), fixed=[0])


# ------------------------------------------------------------------ command line
def test_solve_with_a_targets_table_keeps_the_skills(tmp_path, capsys):
    """The nodes near the depot need a camera only robot 1 carries: the saved solution gives
    them to robot 1 and is valid under the problem rebuilt from the file alone."""
    tsp = _tsp(tmp_path)
    inst = sj.load_tsplib(tsp)
    near = [int(i) for i in np.argsort(inst.pair(np.zeros(inst.n, dtype=np.int64), np.arange(inst.n)))[1:4]]
    targets = tmp_path / "targets.csv"
    targets.write_text("node,skills,service\n" + "".join(f"{i},camera,2\n" for i in near))
    fleet = tmp_path / "fleet.csv"
    fleet.write_text("robot,start,skills\nplain,0,\ncam,0,camera\n")
    out = tmp_path / "s.json"
    args = ["solve", str(tsp), "--fleet", str(fleet), "--targets", str(targets), "--lam", "1", *BUDGET]
    assert main([*args, "--json", str(out)]) == 0
    rec = json.loads(out.read_text())
    assert set(near) <= set(rec["routes"][1])
    p = sj.Problem(inst, 2, (0, 0), requires={i: "camera" for i in near}, skills=[None, "camera"], service=[
        2.0 if i in near else 0.0 for i in range(inst.n)])  # fmt: skip
    ev = sj.evaluate(p, rec["routes"], lam=1.0, check=False)
    assert ev.feasible and ev.objective == pytest.approx(rec["objective"])
    capsys.readouterr()
    assert main(["evaluate", str(out)]) == 0  # the skills are in the file


def test_solve_with_demands_and_rewards_from_the_tables(tmp_path, capsys):
    """Demands and capacities from the two tables, every target optional with a small reward:
    the saved solution keeps the capacities, leaves some target out, and `evaluate` scores it
    from the file alone as the solve did."""
    tsp = _tsp(tmp_path)
    inst = sj.load_tsplib(tsp)
    rows = "".join(f"{i},{1 + i % 3},2,false\n" for i in range(1, inst.n))
    targets = tmp_path / "targets.csv"
    targets.write_text("node,demand,reward,required\n" + rows)
    fleet = tmp_path / "fleet.csv"
    cap = int(np.ceil(sum(1 + i % 3 for i in range(1, inst.n)) / 2 * 0.8))
    fleet.write_text(f"robot,start,capacity\na,0,{cap}\nb,0,{cap}\n")
    out = tmp_path / "s.json"
    args = ["solve", str(tsp), "--fleet", str(fleet), "--targets", str(targets), "--lam", "1", *BUDGET]
    assert main([*args, "--json", str(out)]) == 0
    rec = json.loads(out.read_text())
    q = np.array([0] + [1 + i % 3 for i in range(1, inst.n)], dtype=float)
    assert all(q[np.asarray(r, dtype=np.int64)].sum() <= cap for r in rec["routes"])
    assert sum(len(r) for r in rec["routes"]) < inst.n - 1  # the capacities leave some out
    capsys.readouterr()
    assert main(["evaluate", str(out)]) == 0


@pytest.mark.parametrize(
    "text, match",
    [
        ("node,skills\n3,laser\n", r"requires: target 3 needs the skills \['laser'\], which no robot has"),
        ("node,service\n1,oops\n", r"targets.csv: line 2: service: non-numeric value 'oops'"),
    ],
)
def test_bad_targets_on_the_command_line_are_one_line_exit_2(text, match, tmp_path, capsys):
    targets = tmp_path / "targets.csv"
    targets.write_text(text)
    with pytest.raises(SystemExit) as e:
        main(["solve", str(_tsp(tmp_path)), "-m", "2", "--depot", "0", "--targets", str(targets), *BUDGET])
    assert e.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("sine-jax: error: "), lines
    assert re.search(match, lines[0]), lines[0]
