"""The fleet and terrain options of the command line (in-process ``main``)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import sine_jax as sj
from sine_jax.cli import main

BUDGET = ["--iters", "4", "--ants", "4", "--chunk", "2"]


def _points(tmp_path):
    rng = np.random.default_rng(0)
    xy = np.vstack([[50.0, 50.0], [0.0, 0.0], rng.uniform(0, 100, (14, 2))])
    path = tmp_path / "pts.csv"
    path.write_text("label,x,y\n" + "".join(f"p{i},{x},{y}\n" for i, (x, y) in enumerate(xy)))
    return path


def test_solve_with_ends_speeds_and_range_round_trips(tmp_path, capsys):
    pts = _points(tmp_path)
    out = tmp_path / "s.json"
    args = ["solve", str(pts), "-m", "2", "--depots", "p0,p0", "--ends", "open,p1", "--speeds", "1,2"]
    assert main([*args, "--max-length", "400", *BUDGET, "--json", str(out), "--routes"]) == 0
    text = capsys.readouterr().out
    assert "→ (open: ends here)" in text and "→ 1 (p1)" in text
    rec = json.loads(out.read_text())
    assert rec["ends"] == ["open", 1] and rec["speeds"] == [1.0, 2.0] and rec["max_length"] == [400.0, 400.0]
    inst = sj.read_csv_coords(pts)
    prob = sj.Problem(inst, 2, (0, 0), ends=["open", 1], speeds=[1, 2], max_length=400)
    ev = sj.evaluate(prob, rec["routes"], lam=rec["lam"])
    assert ev.objective == pytest.approx(rec["objective"])
    assert max(ev.lengths) <= 400
    assert main(["evaluate", str(out)]) == 0  # the problem is rebuilt from the file alone


def test_fleet_table(tmp_path, capsys):
    pts = _points(tmp_path)
    fleet = tmp_path / "fleet.csv"
    fleet.write_text("robot,start,end,speed,max_length\nalpha,p0,open,1,\nbeta,p1,start,2,500\n")
    assert main(["solve", str(pts), "--fleet", str(fleet), *BUDGET]) == 0
    kw = sj.read_fleet_csv(fleet, sj.read_csv_coords(pts))
    assert kw == {
        "n_robots": 2,
        "depots": ("p0", "p1"),
        "ends": ("open", "start"),
        "speeds": (1.0, 2.0),
        "max_length": (float("inf"), 500.0),
    }


BAD = {
    "ends without starts": ["--ends", "open"],
    "range out of reach": ["--depot", "0", "--max-length", "1"],
    "fleet and depots": ["--depot", "0", "--fleet", "FLEET"],
    "bad speeds": ["--depot", "0", "--speeds", "1,x"],
    "terrain on planar points": ["--depot", "0", "--terrain", "land"],
}


@pytest.mark.parametrize("extra", list(BAD.values()), ids=list(BAD))
def test_bad_fleet_input_is_one_line_exit_2(extra, tmp_path, capsys):
    pts = _points(tmp_path)
    fleet = tmp_path / "fleet.csv"
    fleet.write_text("start\np0\np1\n")
    extra = [str(fleet) if a == "FLEET" else a for a in extra]
    with pytest.raises(SystemExit) as e:
        main(["solve", str(pts), "-m", "2", *extra, *BUDGET])
    assert e.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("sine-jax: error: "), lines


def test_fleet_table_errors_name_the_line(tmp_path):
    pts = sj.read_csv_coords(_points(tmp_path))
    f = tmp_path / "f.csv"
    f.write_text("start,speed\np0,fast\n")
    with pytest.raises(ValueError, match=r"line 2: speed: non-numeric value 'fast'"):
        sj.read_fleet_csv(f, pts)
    f.write_text("start,colour\np0,red\n")
    with pytest.raises(ValueError, match=r"line 1: column 'colour'"):
        sj.read_fleet_csv(f, pts)
    f.write_text("start,max_length_km\np0,3\n")
    with pytest.raises(ValueError, match="lengths have no unit"):
        sj.read_fleet_csv(f, pts)
