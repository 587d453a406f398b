"""Terrain-aware distances: hand-checked shortest paths through a raster (a wall with one gap,
costs, lat/lon cell sizes), the errors, the metric's triangle inequality, and routes solved,
plotted and exported along their real paths."""

from __future__ import annotations

import json
import math
import pickle
import re

import matplotlib

matplotlib.use("Agg")

import itertools

import matplotlib.pyplot as plt
import numpy as np
import pytest

import sine_jax as sj
from sine_jax import terrain as T
from sine_jax.plotting import plot_routes
from sine_jax.problem.instance import EARTH_RADIUS_M, length_unit

SQ2 = math.sqrt(2.0)


def _wall_with_gap():
    """5×5 unit cells over [0, 5]²; column 2 is a wall except its top cell (row 4: y in [4, 5])."""
    m = np.ones((5, 5), bool)
    m[:4, 2] = False
    return sj.Terrain(m, (0, 5, 0, 5))


def _cell_ok(terrain, pts) -> np.ndarray:
    r, c, inside = terrain.cells(pts)
    return inside & terrain.passable[r, c]


def _polyline_length(p) -> float:
    return float(np.sqrt((np.diff(p, axis=0) ** 2).sum(1)).sum())


def _segments_stay_passable(terrain, path, k: int = 50) -> bool:
    """Points along every segment of ``path`` lie in traversable cells (corners cut: no)."""
    s = np.linspace(0.0, 1.0, k)[:, None]
    return all(_cell_ok(terrain, a + s * (b - a)).all() for a, b in itertools.pairwise(path))


# ----------------------------------------------------------------------------- hand-checked
def test_wall_with_one_gap_goes_through_the_gap():
    t = _wall_with_gap()
    inst = t.instance([[0.5, 0.5], [4.5, 0.5]], labels=["a", "b"], cache=False)
    # Up column 0 to row 3 (3), diagonally into row 4 (√2), through the gap and out (1 + 1),
    # diagonally down (√2) and down column 4 (3): no corner of the wall may be cut.
    assert inst.metric == "explicit" and inst.weights[0, 1] == pytest.approx(8 + 2 * SQ2)
    path = inst.leg_path(0, 1)
    assert path[0].tolist() == [0.5, 0.5] and path[-1].tolist() == [4.5, 0.5]
    assert [2.5, 4.5] in path.tolist()  # the gap cell's centre
    assert _cell_ok(t, path).all() and _segments_stay_passable(t, path)
    assert _polyline_length(path) == pytest.approx(inst.weights[0, 1])
    back = inst.leg_path(1, 0)
    assert back[0].tolist() == [4.5, 0.5] and _polyline_length(back) == pytest.approx(8 + 2 * SQ2)
    assert inst.meta["labels"] == ["a", "b"] and "latlon" not in inst.meta
    assert length_unit(inst) == ("", 1.0)


def test_points_off_centre_and_in_one_cell():
    t = _wall_with_gap()
    inst = t.instance([[0.2, 0.5], [4.5, 0.5], [0.8, 0.5]], cache=False)
    # 0.3 straight to the centre of cell (0, 0), then the gap path
    assert inst.weights[0, 1] == pytest.approx(0.3 + 8 + 2 * SQ2)
    assert inst.weights[0, 2] == pytest.approx(0.6)  # one cell: the straight segment
    assert inst.leg_path(0, 2).tolist() == [[0.2, 0.5], [0.8, 0.5]]
    assert inst.leg_path(0, 1)[:2].tolist() == [[0.2, 0.5], [0.5, 0.5]]


def test_cost_raster():
    # One row: every step is forced; a step costs its length times the mean of its cells' costs.
    row = sj.Terrain(np.array([[1.0, 1.0, 3.0, 1.0, 1.0]]), (0, 5, 0, 1))
    inst = row.instance([[0.5, 0.5], [4.5, 0.5]], cache=False)
    assert inst.weights[0, 1] == pytest.approx(1 + 2 + 2 + 1)
    # Three rows with a costly middle cell: around it diagonally (2 + 2√2) beats through it (13).
    cost = np.ones((3, 5))
    cost[1, 2] = 10.0
    inst = sj.Terrain(cost, (0, 5, 0, 3)).instance([[0.5, 1.5], [4.5, 1.5]], cache=False)
    assert inst.weights[0, 1] == pytest.approx(2 + 2 * SQ2)
    assert [2.5, 1.5] not in inst.leg_path(0, 1).tolist()
    # inf and nan cells are impassable
    cost[1, 2] = np.nan
    cost[:, 2] = [np.inf, np.nan, 1.0]
    inst = sj.Terrain(cost, (0, 5, 0, 3)).instance([[0.5, 1.5], [4.5, 1.5]], cache=False)
    assert [2.5, 2.5] in inst.leg_path(0, 1).tolist()  # the one open cell of column 2


def test_latlon_cell_sizes_are_geodesic():
    # A row of 0.01° cells along the 60th parallel: each east step is cos(60°) of a degree's arc.
    lat0, lat1 = 59.995, 60.005
    t = sj.Terrain(np.ones((1, 100), bool), (lat0, lat1, 0.0, 1.0), latlon=True)
    inst = t.instance([[60.0, 0.005], [60.0, 0.995]], labels=["w", "e"], cache=False)
    along = EARTH_RADIUS_M * math.radians(0.99) * math.cos(math.radians(60.0))
    assert inst.weights[0, 1] == pytest.approx(along, rel=1e-4)  # 27.8 km, not the 55.1 km at the equator
    # A column along a meridian: a degree of latitude is the same everywhere.
    col = sj.Terrain(np.ones((100, 1), bool), (60.0, 61.0, 10.0, 10.01), latlon=True)
    north = col.instance([[60.005, 10.005], [60.995, 10.005]], cache=False)
    assert north.weights[0, 1] == pytest.approx(EARTH_RADIUS_M * math.radians(0.99), rel=1e-6)
    # Lat/lon with metres, shown in km, coords (lat, lon) as given
    assert inst.meta["latlon"] is True and inst.meta["length_unit"] == "m"
    assert length_unit(inst) == ("km", 1000.0) and inst.coords[1].tolist() == [60.0, 0.995]
    path = inst.leg_path(0, 1)
    assert path.shape == (100, 2) and np.allclose(path[:, 0], 60.0)


# ----------------------------------------------------------------------------- snapping
def test_a_point_one_cell_into_a_wall_snaps_to_the_cell_beside_it():
    t = _wall_with_gap()
    # (2.3, 0.5) is in the wall cell (row 0, column 2); the nearest open centre is (1.5, 0.5),
    # 0.8 away ((3.5, 0.5) is 1.2 away). From there: up column 1 to row 4 (4), east through the
    # gap to (3.5, 4.5) (2), diagonally down (√2) and down column 4 (3).
    inst = t.instance([[2.3, 0.5], [4.5, 0.5], [1.5, 0.5]], labels=["w", "b", "c"], cache=False)
    assert inst.weights[0, 1] == pytest.approx(0.8 + 9 + SQ2)
    assert inst.weights[0, 1] == pytest.approx(0.8 + inst.weights[2, 1])  # the offset + the path
    assert inst.weights[0, 2] == pytest.approx(0.8)  # one cell: the straight segment
    path = inst.leg_path(0, 1)
    assert path[:2].tolist() == [[2.3, 0.5], [1.5, 0.5]] and path[-1].tolist() == [4.5, 0.5]
    assert _cell_ok(t, path[1:]).all() and _segments_stay_passable(t, path[1:])
    assert _polyline_length(path) == pytest.approx(inst.weights[0, 1])
    assert inst.meta["snapped"] == [
        {"point": 0, "label": "w", "cell": [0, 1], "centre": [1.5, 0.5], "offset": pytest.approx(0.8)}
    ]
    assert inst.coords[0].tolist() == [2.3, 0.5]  # the point itself, not the centre
    assert "snapped" not in t.instance([[0.5, 0.5], [4.5, 0.5]], cache=False).meta
    rows, cols, moved = t.snap_cells([[2.3, 0.5], [4.5, 0.5], [2.7, 2.5]])
    assert rows.tolist() == [0, 0, 2] and cols.tolist() == [1, 4, 3] and moved.tolist() == [True, False, True]


def test_snap_reach_and_the_strict_error():
    # One row: two open cells at the ends, 7 impassable between; (4.5, 0.5) is 4 cells from both.
    row = np.full((1, 9), np.inf)
    row[0, [0, 8]] = 1.0
    t = sj.Terrain(row, (0, 9, 0, 1))
    pts = [[4.5, 0.5], [0.2, 0.5], [8.5, 0.5]]
    with pytest.raises(ValueError, match=r"point 0 .* no traversable cell within 2 cells \(snap=2\)"):
        t.instance(pts, cache=False)
    with pytest.raises(ValueError, match=r"point 0 at \[4\.5, 0\.5\] \(row 0, column 4\) .*\(snap=0\)"):
        t.instance(pts, snap=0, cache=False)
    with pytest.raises(ValueError, match=r"point 2 cannot be reached from point 0"):  # 0 snapped to cell 0
        t.instance(pts, snap=4, cache=False)
    inst = t.instance(pts[:2], snap=4, cache=False)  # a tie (4 and 4): the first cell in row order
    assert inst.meta["snapped"][0]["cell"] == [0, 0] and inst.weights[0, 1] == pytest.approx(4 + 0.3)
    two = t.snap_cells([[4.5, 0.5], [3.5, 0.5], [9.5, 0.5]], snap=3)
    assert two[0].tolist() == [-1, 0, -1] and two[2].tolist() == [False, True, False]  # outside: -1
    for bad in (-1, 1.5, True, "2"):
        with pytest.raises(ValueError, match=r"snap: expected a whole number of cells"):
            t.instance(pts, snap=bad, cache=False)


def test_islands_are_named_and_largest_region_snaps_onto_the_main_one():
    m = np.zeros((5, 6), bool)
    m[:, :4] = True  # the mainland: columns 0-3
    m[2, 5] = True  # a one-cell island, two cells east of the mainland
    t = sj.Terrain(m, (0, 6, 0, 5))
    pts = [[0.5, 0.5], [3.5, 4.5], [5.5, 2.5], [1.5, 1.5]]
    labels = ["a", "b", "isle", "c"]
    with pytest.raises(
        ValueError,
        match=r"points: point 2 \('isle'\) cannot be reached from point 0 \('a'\): .* the 3 points of the "
        r"largest connected group \(1 other region.*Terrain\.largest_region",
    ):
        t.instance(pts, labels=labels, cache=False)
    assert t.point_regions(pts).tolist() == [0, 0, 1, 0]
    main = t.largest_region()
    assert not main.passable[2, 5] and main.passable[:, :4].all() and main.shape == t.shape
    assert main.point_regions(pts).tolist() == [0, 0, 0, 0]  # the island point snapped (2 cells)
    inst = main.instance(pts, labels=labels, cache=False)
    assert inst.meta["snapped"][0]["point"] == 2 and inst.meta["snapped"][0]["centre"] == [3.5, 2.5]
    assert inst.weights[2, 1] == pytest.approx(2.0 + 2.0)  # 2 straight to (3.5, 2.5), then up 2
    costs = sj.Terrain(np.where(m, 2.0, np.inf), (0, 6, 0, 5)).largest_region()
    assert costs.mask.dtype == np.float64 and np.isinf(costs.mask[2, 5]) and costs.mask[0, 0] == 2.0
    # several islands: every point off the largest group is named
    m2 = m.copy()
    m2[4, 5] = True
    with pytest.raises(
        ValueError, match=r"points 2 \('isle'\), 4 \('isle2'\) cannot be reached .*2 other regions"
    ):
        sj.Terrain(m2, (0, 6, 0, 5)).instance([*pts, [5.5, 4.5]], labels=[*labels, "isle2"], cache=False)


# ----------------------------------------------------------------------------- errors
def test_bad_points_name_the_point():
    t = _wall_with_gap()
    with pytest.raises(
        ValueError,
        match=r"points: point 1 \('b'\) at \[2\.5, 1\.5\] \(row 1, column 2\) lies in an impassable cell "
        r"\(snap=0\)",
    ):
        t.instance([[0.5, 0.5], [2.5, 1.5]], labels=["a", "b"], snap=0, cache=False)
    with pytest.raises(
        ValueError, match=r"points: point 0 \('a'\) at \[-0\.5, 0\.5\] lies outside the terrain's extent"
    ):
        t.instance([[-0.5, 0.5], [1.5, 1.5]], labels=["a", "b"], cache=False)
    with pytest.raises(
        ValueError, match=r"points: points 0 at \[-0\.5, 0\.5\], 2 at \[1\.5, 5\.5\] lie outside"
    ):
        t.instance([[-0.5, 0.5], [1.5, 1.5], [1.5, 5.5]], cache=False)
    m = np.ones((3, 3), bool)
    m[:, 1] = False  # a wall with no gap
    with pytest.raises(ValueError, match=r"point 1 \('far'\) cannot be reached from point 0 \('near'\)"):
        sj.Terrain(m, (0, 3, 0, 3)).instance([[0.5, 0.5], [2.5, 0.5]], labels=["near", "far"], cache=False)
    with pytest.raises(ValueError, match=r"point 2 cannot be reached from point 0"):
        sj.Terrain(m, (0, 3, 0, 3)).instance([[0.5, 0.5], [0.5, 2.5], [2.5, 0.5]], cache=False)
    with pytest.raises(ValueError, match=r"points: expected an \(n, 2\) array"):
        t.instance([1.0, 2.0], cache=False)
    with pytest.raises(ValueError, match=r"points: point 1 has a non-finite coordinate"):
        t.instance([[0.5, 0.5], [np.nan, 1.0]], cache=False)
    with pytest.raises(ValueError, match=r"labels: 1 labels for 2 points"):
        t.instance([[0.5, 0.5], [1.5, 0.5]], labels=["a"], cache=False)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(mask=np.ones(4, bool), extent=(0, 1, 0, 1)), r"mask: expected a 2-D"),
        (dict(mask=np.zeros((2, 2), bool), extent=(0, 1, 0, 1)), r"mask: no traversable cell"),
        (dict(mask=np.array([[1.0, 0.5]]), extent=(0, 1, 0, 1)), r"mask: cell \(0, 1\) has cost 0\.5"),
        (dict(mask=np.array([[1, 0]]), extent=(0, 1, 0, 1)), r"cost 0; .*pass a bool array"),
        (dict(mask=np.ones((2, 2), bool), extent=(0, 1, 1, 0)), r"extent: need min < max"),
        (dict(mask=np.ones((2, 2), bool), extent=(0, 1, 0)), r"extent: expected four"),
        (dict(mask=np.ones((2, 2), bool), extent=(-95, 0, 0, 1), latlon=True), r"extent: latitudes"),
        (dict(mask=np.ones((2, 2), bool), extent=(0, 1, 0, 1), latlon="yes"), r"latlon: must be a bool"),
    ],
)
def test_terrain_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        sj.Terrain(**kwargs)


def test_terrain_is_immutable():
    t = _wall_with_gap()
    with pytest.raises(ValueError):
        t.mask[0, 0] = False
    with pytest.raises(AttributeError):
        t.latlon = True  # type: ignore[misc]


# ----------------------------------------------------------------------------- properties
@pytest.mark.parametrize("seed", range(5))
def test_shortest_path_metric_properties(seed):
    """On random rasters with walls and costs: symmetric, the triangle inequality holds, and
    on unit costs every leg's polyline is as long as its distance and stays in open cells."""
    rng = np.random.default_rng(seed)
    open_ = rng.random((16, 20)) > 0.3
    for costs in (False, True):
        mask = np.where(open_, rng.uniform(1, 4, open_.shape), np.inf) if costs else open_
        t = sj.Terrain(mask, (0.0, 20.0, 0.0, 8.0))  # cells 1 × 0.5
        rr, cc = np.nonzero(t.components() == 0)
        k = rng.choice(len(rr), 14)
        pts = t.centres(rr[k], cc[k]) + rng.uniform(-0.45, 0.45, (14, 2)) * [1.0, 0.5]
        inst = t.instance(pts, cache=False)
        d = inst.weights
        assert np.array_equal(d, d.T) and np.all(np.diag(d) == 0)
        assert np.all(d[:, None, :] <= d[:, :, None] + d[None, :, :] + 1e-9)  # [i, j, k]: d_ik <= d_ij + d_jk
        straight = np.sqrt(((pts[:, None] - pts[None]) ** 2).sum(-1))
        assert np.all(d >= straight - 1e-9)  # costs >= 1: never shorter than the straight line
        for i, j in rng.integers(0, 14, (10, 2)):
            path = inst.leg_path(i, j)
            assert _cell_ok(t, path).all() and _segments_stay_passable(t, path, 9)
            if not costs:
                assert _polyline_length(path) == pytest.approx(d[i, j])


def test_components_rank_regions_by_size():
    m = np.zeros((3, 7), bool)
    m[:, :4] = True
    m[1, 6] = True
    m[0, 5] = m[2, 5] = True  # diagonal to (1, 6) only: no corner cutting, so separate cells
    comp = sj.Terrain(m, (0, 7, 0, 3)).components()
    assert (comp[:, :4] == 0).all() and comp[1, 6] > 0 and comp[0, 5] != comp[1, 6]
    assert (comp[~m] == -1).all()


def test_lazy_legs_equal_kept_legs_and_pickle(monkeypatch):
    t = _wall_with_gap()
    pts = [[0.5, 0.5], [4.5, 0.5], [1.5, 3.5], [3.2, 2.7]]
    kept = t.instance(pts, cache=False)
    monkeypatch.setattr(T.legs, "PRED_BYTES", 0)  # predecessors too large to keep: recomputed per leg
    lazy = t.instance(pts, cache=False)
    assert lazy.legs._pred is None and kept.legs._pred is not None
    assert np.array_equal(lazy.weights, kept.weights)
    for i in range(4):
        for j in range(4):
            assert np.array_equal(lazy.leg_path(i, j), kept.leg_path(i, j))
    again = pickle.loads(pickle.dumps(lazy.legs))
    assert np.array_equal(again(0, 1), kept.leg_path(0, 1))


def test_cached_metric(tmp_path, monkeypatch):
    from sine_jax import _cache

    monkeypatch.setattr(_cache._STATE, "root", tmp_path)
    t = _wall_with_gap()
    pts = [[0.5, 0.5], [4.5, 0.5], [1.5, 3.5]]
    first = t.instance(pts)
    assert len(list((tmp_path / "priors").glob("terrain-*.bin"))) == 1
    calls = []
    monkeypatch.setattr(T, "shortest_paths", lambda *a: calls.append(a))
    hit = t.instance(pts)  # from the cache: no Dijkstra for the distances
    assert not calls and np.array_equal(hit.weights, first.weights)
    assert np.array_equal(hit.leg_path(0, 1), first.leg_path(0, 1))  # paths on demand
    other = sj.Terrain(np.ones((5, 5), bool), (0, 5, 0, 5))
    with pytest.raises(TypeError):  # a different raster is a different key: computed (stubbed)
        other.instance(pts)


# ----------------------------------------------------------------------------- routes
@pytest.fixture(scope="module")
def solved():
    """12 points on both sides of a wall with one gap, solved with sine+ for 2 robots."""
    m = np.ones((8, 10), bool)
    m[:7, 5] = False
    t = sj.Terrain(m, (0, 10, 0, 8))
    rng = np.random.default_rng(0)
    rr, cc = np.nonzero(m)
    k = rng.choice(len(rr), 12, replace=False)
    pts = t.centres(rr[k], cc[k]) + rng.uniform(-0.4, 0.4, (12, 2))
    inst = t.instance(pts, name="wall", cache=False)
    prob = sj.Problem(inst, 2, depots=0)
    res = sj.solve(prob, "sine+", n_iters=5, ils_steps=10, seed=0)
    return t, prob, res


def test_terrain_instance_solves(solved):
    _, prob, res = solved
    ev = sj.evaluate(prob, res.routes)
    assert ev.total == pytest.approx(res.total) and ev.max == pytest.approx(res.max)
    assert sorted(np.concatenate(res.routes).tolist()) == list(range(1, 12))
    assert sj.priors.mst(prob).weight > 0 and len(sj.priors.christofides(prob).tour) == 12


def test_plot_draws_routes_along_their_paths(solved, tmp_path):
    t, prob, res = solved
    ax = plot_routes(prob, res.routes)
    lines = [ln.get_xydata() for ln in ax.lines]
    assert len(lines) == 2
    for k, (xy, r) in enumerate(zip(lines, res.routes)):
        assert _cell_ok(t, xy).all()
        nodes = prob.route_nodes(k, r)
        assert len(xy) > len(nodes)  # cell centres between the stops
        assert _polyline_length(xy) == pytest.approx(res.lengths[k])  # unit costs: drawn = measured
    both = np.concatenate(lines)
    assert any(np.allclose(p, [5.5, 7.5]) for p in both)  # some leg crosses through the gap
    plt.close(ax.figure)


def test_geojson_and_csv_follow_the_paths(solved, tmp_path):
    t, prob, res = solved
    fc = sj.routes_geojson(prob, res)
    lines = [f for f in fc["features"] if f["geometry"]["type"] == "LineString"]
    for k, f in enumerate(lines):
        xy = np.asarray(f["geometry"]["coordinates"])
        assert _cell_ok(t, xy).all() and len(xy) > len(res.routes[k]) + 2
        assert _polyline_length(xy) == pytest.approx(f["properties"]["length"])
    sj.write_stops_csv(tmp_path / "s.csv", prob, res)
    rows = (tmp_path / "s.csv").read_text().splitlines()[1:]
    legs = [float(r.split(",")[-2]) for r in rows]
    assert sum(legs) == pytest.approx(res.total)
    page = sj.write_html(tmp_path / "m.html", prob, res).read_text()  # planar: the SVG page
    drawn = [d.count(" L") + 1 for d in re.findall(r'<path class="route" d="([^"]+)"', page)]
    assert drawn == [len(np.asarray(f["geometry"]["coordinates"])) for f in lines]


def test_latlon_terrain_exports_and_open_paths(tmp_path):
    """A lat/lon terrain with a wall: the GeoJSON is [lon, lat] along the path in km, the plot
    in (lon, lat), and an open path has no closing leg."""
    m = np.ones((6, 6), bool)
    m[1:, 3] = False  # a wall with its gap in the northernmost row
    t = sj.Terrain(m, (-75.0, -74.94, 164.0, 164.06), latlon=True)
    pts = t.centres(np.array([0, 0, 2, 1]), np.array([0, 5, 5, 1]))
    inst = t.instance(pts, labels=["dep", "e0", "e1", "w"], cache=False)
    prob = sj.Problem(inst, 1, depots=0, ends="open")
    routes = [[3, 1, 2]]
    fc = sj.routes_geojson(prob, routes)
    line = fc["features"][0]
    lonlat = np.asarray(line["geometry"]["coordinates"])
    assert _cell_ok(t, lonlat[:, ::-1]).all() and lonlat[-1].tolist() == pts[2][::-1].tolist()
    assert line["properties"]["unit"] == "km" and "crs" not in fc["properties"]
    km = sj.evaluate(prob, routes).total / 1000
    assert line["properties"]["length"] == pytest.approx(km)
    assert [f["properties"]["kind"] for f in fc["features"][1:]] == ["depot", "target", "target", "target"]
    ax = plot_routes(prob, routes)
    xy = ax.lines[0].get_xydata()
    assert np.allclose(xy, lonlat) and ax.get_xlabel() == "longitude (°)" and "km" in ax.get_title()
    plt.close(ax.figure)
    assert json.loads(sj.write_geojson(tmp_path / "r.geojson", prob, routes).read_text()) == fc


# ----------------------------------------------------------------------------- sources
def test_land_and_sea_of_an_antarctic_box():
    pytest.importorskip("global_land_mask")
    from global_land_mask import globe

    site = (-(74 + 37.4 / 60), 164 + 13.7 / 60)
    box = (site[0] - 0.1, site[0] + 0.1, site[1] - 0.3, site[1] + 0.3)
    land = sj.Terrain.land(box, resolution_km=1.0)
    sea = sj.Terrain.sea(box, resolution_km=1.0)
    rows, cols = land.shape
    assert rows == math.ceil(0.2 * math.radians(1) * EARTH_RADIUS_M / 1000)  # 23 cells of ~0.97 km
    assert abs(cols - 0.6 * 111.195 * math.cos(math.radians(site[0]))) < 1.5
    assert land.latlon and land.extent == pytest.approx(box)
    assert np.array_equal(land.passable, ~sea.passable) and 0 < land.passable.mean() < 1
    # row 0 is the southern edge: the cell centres are where the mask was sampled
    r, c = np.nonzero(land.passable)
    ll = land.centres(r[:5], c[:5])
    assert globe.is_land(ll[:, 0], ll[:, 1]).all()
    with pytest.raises(ValueError, match=r"resolution_km: must be positive"):
        sj.Terrain.land(box, resolution_km=0)


def test_from_geotiff(tmp_path):
    rasterio = pytest.importorskip("rasterio")
    from rasterio.transform import Affine

    data = np.ones((4, 6), dtype=np.float32)
    data[0, :] = 2.0  # the top (northern) row: cost 2
    data[3, 0] = 0.0  # south-west corner: impassable (0)
    data[3, 1] = -9.0  # nodata
    path = tmp_path / "t.tif"
    profile = dict(driver="GTiff", height=4, width=6, count=1, dtype="float32", nodata=-9.0)
    profile.update(crs="EPSG:4326", transform=Affine(0.1, 0.0, 164.0, 0.0, -0.1, -74.6))  # north-up
    with rasterio.open(path, "w", **profile) as f:
        f.write(data, 1)
    t = sj.Terrain.from_geotiff(path)
    assert t.latlon and t.extent == pytest.approx((-75.0, -74.6, 164.0, 164.6))
    assert t.cost[3].tolist() == [2.0] * 6  # north is the last row here
    assert not t.passable[0, 0] and not t.passable[0, 1] and t.passable[0, 2]
    with pytest.raises(ValueError, match=r"path: .*nope\.tif"):
        sj.Terrain.from_geotiff(tmp_path / "nope.tif")
