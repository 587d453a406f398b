"""``sine-jax front`` in-process: its table and outputs, which ``evaluate`` and ``plot`` read
back; bad input is one line on stderr and exit status 2, before any search starts."""

from __future__ import annotations

import csv
import json
import re
import sys

import matplotlib.image as mpimg
import numpy as np
import pytest

import sine_jax as sj
from sine_jax.cli import front as front_command
from sine_jax.cli import main
from sine_jax.cli.outputs import fmt
from sine_jax.front import Front, FrontPoint, read_front_json

PROBLEM = ["uniform-40", "--robots", "3", "--depot", "0"]


def _usage_error(capsys, argv: list) -> str:
    with pytest.raises(SystemExit) as e:
        main([str(a) for a in argv])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("sine-jax: error: ") and err.count("\n") == 1 and "Traceback" not in err
    return err


def _stops(path) -> dict[int, list[int]]:
    """Robot → its target nodes, in order, from a stops CSV."""
    out: dict[int, list[int]] = {}
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            if row["kind"] == "target":
                out.setdefault(int(row["robot"]), []).append(int(row["node"]))
    return out


def test_front_writes_a_table_and_files_that_evaluate_and_plot_read(tmp_path, capsys):
    out_dir = tmp_path / "new" / "folder"
    j, h, png = out_dir / "f.json", out_dir / "f.html", out_dir / "f.png"
    argv = ["front", *PROBLEM, "--time-limit", "3", "--points", "3", "--no-progress"]
    assert main([*argv, "--json", str(j), "--html", str(h), "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    problem = sj.Problem(sj.resolve_instance("uniform-40"), 3, depots=0)
    f = read_front_json(j, problem)  # validated, re-scored
    assert len(f) >= 1 and f.meta["algorithm"] == "sine+"
    assert re.search(r"^point\s+total\s+max\s+lam\s+eps\s+seed\s+source$", out, re.M)
    for i, p in enumerate(f):
        assert re.search(rf"^{i}\s+{re.escape(fmt(p.total))}\s+{re.escape(fmt(p.max))}\s", out, re.M), out
    assert f"{len(f)} non-dominated" in out and all(f"wrote {x}" in out for x in (j, h, png))
    assert h.read_text().count('<circle class="pt" data-i=') == len(f)
    assert mpimg.imread(png).ndim == 3

    scores = tmp_path / "scores.json"
    assert main(["evaluate", str(j), "--json", str(scores)]) == 0
    assert f"sine_jax.front/2  {len(f)} route set(s)" in capsys.readouterr().out
    runs = json.loads(scores.read_text())["runs"]
    assert [r["total"] for r in runs] == pytest.approx(f.totals.tolist(), rel=1e-12)
    assert [r["max"] for r in runs] == pytest.approx(f.maxes.tolist(), rel=1e-12)
    assert {r["algorithm"] for r in runs} == {"sine+"}

    k = len(f) - 1
    assert (
        main(
            [
                "plot",
                str(j),
                "--run",
                str(k),
                "--plot",
                str(tmp_path / "x.png"),
                "--csv",
                str(tmp_path / "s.csv"),
            ]
        )
        == 0
    )
    assert _stops(tmp_path / "s.csv") == {r: route.tolist() for r, route in enumerate(f[k].routes)}
    assert mpimg.imread(tmp_path / "x.png").ndim == 3


def _hand_front(tmp_path):
    """A front file of two hand-made route sets on uniform-12 (no search)."""
    problem = sj.Problem(sj.resolve_instance("uniform-12"), 2, depots=0)
    pts = []
    for routes, lam in (
        ([[1, 2, 3, 4, 5], [6, 7, 8, 9, 10, 11]], 1.0),
        ([[1, 2, 3], [4, 5, 6, 7, 8, 9, 10, 11]], None),
    ):
        ev = sj.evaluate(problem, routes)
        eps = None if lam is not None else ev.max
        pts.append(FrontPoint(ev.total, ev.max, tuple(np.asarray(r) for r in routes), lam=lam, eps=eps))
    return Front(tuple(pts), problem, {"algorithm": "hand"}).to_json(tmp_path / "hand.json")


def test_evaluate_and_plot_read_a_front_file(tmp_path, capsys):
    path = _hand_front(tmp_path)
    assert main(["evaluate", str(path)]) == 0
    out = capsys.readouterr().out
    rows = re.findall(r"^([01])\s+hand\s+0\s+(\S+)\s", out, re.M)
    assert rows == [("0", "1"), ("1", "1")]  # an ε point is scored with λ = 1 (the total)
    assert main(["evaluate", str(path), "--lam", "0", "--routes", "-q"]) == 0
    assert main(["plot", str(path), "--csv", str(tmp_path / "s.csv")]) == 0  # default: the first point
    assert _stops(tmp_path / "s.csv") == {0: [1, 2, 3, 4, 5], 1: [6, 7, 8, 9, 10, 11]}
    err = _usage_error(capsys, ["plot", path, "--run", "2", "--csv", tmp_path / "t.csv"])
    assert "run: 2 out of range [0, 2)" in err

    rec = json.loads(path.read_text())
    rec["points"][1]["max"] = 1.0
    path.write_text(json.dumps(rec))
    err = _usage_error(capsys, ["evaluate", path])
    assert f"{path}: points[1].max: the file has 1.0, its routes give" in err


@pytest.fixture
def no_search(monkeypatch):
    """Make a search an error: the checks must all come before it."""

    def search(*args, **kw):
        raise AssertionError("the search started before the input was checked")

    monkeypatch.setattr(front_command, "front", search)  # the function the command calls


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--points", "1"], "points: must be at least 2, got 1"),
        (["--time-limit", "0"], "time-limit: must be a finite number of seconds > 0, got 0.0"),
        (["--time-limit", "nan"], "time-limit: must be a finite number of seconds > 0, got nan"),
        (["--seeds", "1,x"], "seeds: expected comma-separated integers, got '1,x'"),
        (["--method", "pareto"], "argument --method: invalid choice: 'pareto'"),
        (["-a", "nope"], "algorithm: unknown algorithm 'nope'"),
        (["--json", "{file}/f.json"], "output: cannot write to folder"),
        (["--html", "{tmp}"], "is a folder, expected a file name"),
    ],
)
def test_bad_input_is_one_line_before_the_search(tmp_path, capsys, no_search, extra, message):
    (tmp_path / "file").write_text("")
    extra = [a.format(file=tmp_path / "file", tmp=tmp_path) for a in extra]
    assert message in _usage_error(capsys, ["front", *PROBLEM, *extra])


def test_latlon_html_needs_folium_before_the_search(tmp_path, capsys, no_search, monkeypatch):
    monkeypatch.setitem(sys.modules, "folium", None)
    argv = ["front", "geographic-20", "--robots", "2", "--depot", "0", "--html", tmp_path / "m.html"]
    assert "lat/lon maps need folium" in _usage_error(capsys, argv)
    assert "robots: --robots M is required" in _usage_error(capsys, ["front", "uniform-40"])
    assert not list(tmp_path.iterdir())
