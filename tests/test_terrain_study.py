"""The Antarctica study over land (experiments/configs/antarctica_terrain.toml): the terrain
scenario keeps its targets and starts on the mainland of the 1 km land raster, its control has
the same points with straight lines, every vertex of every drawn route lies on land, and a
small study runs and reports end to end (the straight-line vs terrain tables, the land check,
maps along the paths)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import sine_jax as sj

globe = pytest.importorskip("global_land_mask").globe

from experiments import antarctica as A  # noqa: E402  (after the importorskip)
from experiments import runner  # noqa: E402
from experiments.report import report  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def test_terrain_scenario_points_are_on_the_mainland():
    inst, dep = A.instance(30, 8, terrain="land")
    straight, _ = A.instance(30, 8)
    t = A.land_terrain(1.0)
    assert inst.metric == "explicit" and inst.meta["latlon"] and dep == list(range(30, 38))
    assert (t.point_regions(inst.coords[:30], snap=0) == 0).all()  # targets in mainland cells
    assert (t.point_regions(inst.coords[30:]) == 0).all()  # starts in or snapped to the mainland
    assert (t.point_regions(straight.coords[30:]) != 0).any()  # the straight-line study's are not
    assert np.all(globe.is_land(inst.coords[:, 0], inst.coords[:, 1]))
    # the same sampler: the mainland targets are a subsequence of the straight-line study's stream
    np.testing.assert_array_equal(inst.coords[:30], straight.coords[:30])  # all 30 are mainland here
    snapped = inst.meta.get("snapped", [])
    assert all(s["label"].startswith("start_") and s["offset"] < 2000 for s in snapped)
    # the control: the same points, haversine
    ctl, _ = A.instance(30, 8, terrain="land", distances="haversine")
    np.testing.assert_array_equal(ctl.coords, inst.coords)
    assert ctl.metric == "haversine" and ctl.meta["labels"] == inst.meta["labels"]
    assert np.all(inst.weights >= ctl.dist - 1e-6)  # a path over land is never shorter than the line
    # starts are a prefix of one list: a team of 2 uses the first two starts of a team of 8
    two, _ = A.instance(30, 2, terrain="land")
    np.testing.assert_array_equal(two.coords, inst.coords[:32])
    with pytest.raises(ValueError, match=r"terrain: .*'land'"):
        A.instance(30, 2, terrain="sea")
    with pytest.raises(ValueError, match=r"distances: 'terrain' needs terrain"):
        A.instance(30, 2, distances="terrain")


def test_every_vertex_of_every_drawn_path_lies_on_land():
    """A small terrain instance solved with sine+: every vertex the map draws lies on land
    (the mask) and every cell centre in a land cell; the straight-line control's vertices are
    only its stops (on land too), but its segments cross the sea."""
    inst, dep = A.instance(14, 3, terrain="land")
    prob = sj.Problem.balanced(inst, 3, dep)
    res = sj.solve(prob, "sine+", n_iters=5, ils_steps=20, seed=0)
    c = A.land_check(prob, res.routes)
    assert c["paths"] == 3 and c["vertices"] > 3 * (14 // 3 + 2)  # cell centres between the stops
    assert c["vertices_on_land"] == c["vertices"]
    assert c["centres_off_cells"] == 0 and c["stops_in_closed_cells"] == 0
    assert c["segment_points_on_land"] / c["segment_points"] > 0.99
    # the check sees what the plot draws
    from sine_jax.plotting import plot_routes

    ax = plot_routes(prob, res.routes)
    drawn = sum(len(line.get_xydata()) for line in ax.lines)
    assert drawn == c["vertices"]
    lonlat = np.concatenate([line.get_xydata() for line in ax.lines])
    assert np.all(globe.is_land(lonlat[:, 1], lonlat[:, 0]))
    import matplotlib.pyplot as plt

    plt.close(ax.figure)
    # a start snapped from a sea cell of the raster is a stop in a closed cell: counted, not hidden
    ctl, _ = A.instance(14, 3, terrain="land", distances="haversine")
    cc = A.land_check(sj.Problem.balanced(ctl, 3, dep), res.routes)
    assert cc["centres_off_cells"] is None and cc["vertices"] == 14 + 2 * 3
    assert cc["vertices_on_land"] == cc["vertices"] and cc["segment_points_on_land"] < cc["segment_points"]


STUDY = """
study = "terrain-smoke"
kind = "tables"
title = "terrain smoke"
instances = [
  {{name = "a14-terrain", generator = "antarctica", n = 14, terrain = "land", resolution_km = 1.0}},
  {{name = "a14-straight", generator = "antarctica", n = 14, terrain = "land", distances = "haversine"}},
]
robots = [2, 6]
algorithms = ["sine", "sine+"]
lams = [1.0]

[problem]
mode = "per_robot"
bounds = "balanced"

[budget.smoke]
n_ants = 3
n_iters = 3
seeds = 2

[report]
layout = "by_robots"
map_instance = ["a14-terrain"]
land_check = true
control = {{"a14-terrain" = "a14-straight"}}
straight_study = "{straight}"
straight_instance = {{"a14-terrain" = "a14-straight"}}
"""


def test_terrain_study_runs_and_reports(tmp_path):
    cfg = tmp_path / "t.toml"
    cfg.write_text(STUDY.format(straight="."))  # the "straight-line study": this folder itself
    out = tmp_path / "out"
    assert runner.main(["run", str(cfg), "--budget", "smoke", "--out", str(out), "--no-progress"]) == 0
    recs = [json.loads(x) for x in (out / "results.jsonl").read_text().splitlines()]
    assert len(recs) == 2 * 2 * 2 * 2 and {r["instance_spec"].get("terrain") for r in recs} == {"land"}
    files = {p.name for p in report(out)}
    assert {"routes_a14-terrain_m2.png", "routes_a14-terrain_m6.png"} <= files
    md = (out / "report.md").read_text()
    assert "### Straight line vs terrain on the same points: a14-terrain vs a14-straight, SINE+" in md
    assert "### Terrain / straight-line ratio" in md and "beside the straight-line study" in md
    rows = [ln for ln in md.splitlines() if ln.startswith("| a14-terrain maps")]
    assert len(rows) == 2
    for ln in rows:  # vertices == vertices on land, no cell centre off the land cells
        cells = [c.strip() for c in ln.strip("|").split("|")]
        assert cells[3] == cells[4] and cells[6] == "0"
    # m = 6 uses the start snapped from a sea cell: it is reported as a stop in a sea cell
    six = next(ln for ln in rows if "| 6 |" in ln)
    assert six.split("|")[6].strip() != "0"
    tex = (out / "report.tex").read_text()
    assert "tab:terrain-vs-straight-a14-terrain" in tex
    # ratios are terrain / straight >= 1 on the same points (a path is never shorter)
    table = md.split("### Straight line vs terrain")[1].split("###")[0]
    body = [ln for ln in table.splitlines() if ln.startswith("| 2 ") or ln.startswith("| 6 ")]
    assert len(body) == 2 and all(float(ln.split("|")[4]) >= 1.0 for ln in body)
