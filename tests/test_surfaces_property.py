"""Property-based: the surfaces added since the readers' suite never crash and never lie.

* terrain rasters (NaN, ±inf, negative and blocked cells, all blocked, one cell, huge and tiny
  extents, points on the edges and outside) through ``sj.Terrain(...).instance(points)``;
* fleet tables (zero, negative, huge, non-finite, non-numeric speeds and ranges, unknown range
  units, bad and good starts / ends) through ``sj.read_fleet_csv`` and ``sj.Problem``;
* ``ends`` of every kind through ``sj.Problem``;
* exports (GeoJSON, stops CSV, HTML) of instances whose labels hold commas, quotes, new lines,
  unicode and ``<script>``;
* solution JSONs edited by hand through ``sj.read_solution_json`` and ``sine-jax evaluate``.

Each gives a valid object (checked against what it claims) or a ``ValueError`` naming the
field at fault (and the file, where there is one); any other exception fails. Profiles as in
``test_readers_property.py``: ``HYPOTHESIS_PROFILE=ci`` (default) or ``long``.
"""

from __future__ import annotations

import csv
import json
import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import sine_jax as sj
from sine_jax import export
from sine_jax.cli import main

settings.register_profile(
    "surfaces-ci", max_examples=60, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck)
)
settings.register_profile(
    "surfaces-long", max_examples=1000, deadline=None, suppress_health_check=list(HealthCheck)
)
PROFILE = settings.get_profile(f"surfaces-{os.environ.get('HYPOTHESIS_PROFILE', 'ci')}")


@pytest.fixture(scope="module")
def workdir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("surfaces")


def _named(e: ValueError, *names: str) -> None:
    """A ValueError's message starts with (or names) one of ``names``: the field, or the file."""
    msg = str(e)
    assert any(n in msg for n in names), f"a ValueError naming none of {names}: {msg!r}"


# ------------------------------------------------------------------------------ terrain
CELLS = st.sampled_from([0.0, 1.0, 1.0, 1.0, 2.5, 1e6, np.nan, np.inf, -np.inf, -1.0, 0.5])
EXTENTS = st.sampled_from(
    [(0.0, 4.0, 0.0, 3.0), (-1e12, 1e12, -1e12, 1e12), (0.0, 1e-9, 0.0, 1e-9), (5.0, 5.0, 0.0, 1.0),
     (3.0, 1.0, 0.0, 1.0), (0.0, np.inf, 0.0, 1.0), (np.nan, 1.0, 0.0, 1.0), (-1e300, 1e300, 0.0, 1.0)]
)  # fmt: skip


@st.composite
def rasters(draw):
    rows, cols = draw(st.integers(1, 5)), draw(st.integers(1, 5))
    kind = draw(st.sampled_from(["costs", "mask", "blocked"]))
    if kind == "mask":
        grid = np.array(draw(st.lists(st.booleans(), min_size=rows * cols, max_size=rows * cols)))
    elif kind == "blocked":
        grid = np.zeros(rows * cols, bool)
    else:
        grid = np.array(draw(st.lists(CELLS, min_size=rows * cols, max_size=rows * cols)))
    extent = draw(EXTENTS)
    # points: inside, on the edges and corners, just outside, non-finite
    x0, x1, y0, y1 = extent
    fx = st.sampled_from([0.0, 0.5, 1.0, 0.25, 1.000001, -1e-9])
    n = draw(st.integers(1, 4))
    pts = [[x0 + draw(fx) * (x1 - x0), y0 + draw(fx) * (y1 - y0)] for _ in range(n)]
    if draw(st.booleans()):
        pts[0] = draw(st.sampled_from([[np.nan, 0.0], [np.inf, 0.0], [x1, y1], [x0, y0]]))
    return grid.reshape(rows, cols), extent, np.array(pts, dtype=float), draw(st.integers(0, 3))


@PROFILE
@given(rasters())
@example((np.full((1, 1), 1.0), (0.0, 1.0, 0.0, 1.0), np.array([[0.5, 0.5]]), 0))  # one cell
@example((np.full((2, 2), np.nan), (0.0, 2.0, 0.0, 2.0), np.array([[0.5, 0.5], [1.5, 1.5]]), 2))
@example((np.ones((3, 3)), (0.0, 3.0, 0.0, 3.0), np.array([[3.0, 3.0], [0.0, 0.0]]), 0))  # corners
def test_terrain_rasters(case):
    grid, extent, pts, snap = case
    try:
        terrain = sj.Terrain(grid, extent)
        inst = terrain.instance(pts, snap=snap, cache=False)
    except ValueError as e:
        _named(e, "mask", "extent", "points", "snap", "point", "terrain", "coords")
        return
    w = np.asarray(inst.weights)
    assert inst.n == len(pts) and w.shape == (len(pts), len(pts))
    assert np.all(np.isfinite(w)) and np.all(w >= 0) and np.all(np.diag(w) == 0)
    np.testing.assert_allclose(w, w.T, rtol=1e-9, atol=1e-9 * max(1.0, float(w.max())))


# ------------------------------------------------------------------------------ fleet tables
NUMBERS = st.sampled_from(
    ["", "1", "2.5", "0", "-1", "1e308", "1e400", "inf", "-inf", "nan", "abc", " 3 ", "0x10"]
)
NODES = st.sampled_from(
    ["0", "1", "2", "5", "-1", "99", "p0", "p3", "nope", "", "open", "start", "1.5", "True"]
)
RANGE_COLUMNS = st.sampled_from([[], ["max_length"], ["max_length_km"], ["max_length_m"], ["max_length_mi"],
                                 ["max_length", "max_length_km"]])  # fmt: skip


def _points(latlon: bool) -> sj.Instance:
    """Six labelled points: planar, or lat/lon degrees (haversine metres, shown in km)."""
    xy = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 4.0], [0.0, 4.0], [1.5, 2.0], [2.0, 1.0]])
    labels = [f"p{i}" for i in range(6)]
    if latlon:
        ll = np.c_[-74.6 + 0.01 * xy[:, 0], 164.2 + 0.01 * xy[:, 1]]
        return sj.Instance.from_coords(ll, metric="haversine", name="six-ll", labels=labels)
    return sj.Instance.from_coords(xy, name="six", labels=labels)


@PROFILE
@given(
    st.booleans(),
    RANGE_COLUMNS,
    st.booleans(),
    st.booleans(),
    st.lists(st.tuples(NODES, NODES, NUMBERS, NUMBERS), min_size=0, max_size=4),
)
def test_fleet_tables(workdir, latlon, ranges, with_end, with_speed, rows):
    inst = _points(latlon)
    header = ["robot", "start"] + (["end"] if with_end else []) + (["speed"] if with_speed else []) + ranges
    lines = [",".join(header)]
    for k, (start, end, speed, lim) in enumerate(rows):
        cells = {"robot": f"r{k}", "start": start, "end": end, "speed": speed}
        lines.append(",".join(cells.get(c, lim) for c in header))
    path = workdir / "fleet.csv"
    path.write_text("\n".join(lines) + "\n")
    try:
        fleet = sj.read_fleet_csv(path, inst)
    except ValueError as e:
        assert str(path) in str(e), e
        return
    n = fleet.pop("n_robots")
    depots = fleet.pop("depots")
    try:
        prob = sj.Problem(inst, n, depots, **fleet)
    except ValueError as e:
        _named(e, "depots", "ends", "speeds", "max_length", "robots", "n_robots", "targets", "bounds")
        return
    assert prob.n_robots == len(rows)
    if prob.speeds is not None:
        assert np.all(np.isfinite(prob.speed)) and np.all(prob.speed > 0)
    if prob.max_length is not None:
        assert np.all(np.asarray(prob.length_limit) > 0)


# ------------------------------------------------------------------------------ ends
END_ENTRIES = st.one_of(
    st.sampled_from(["start", "open", "START", "", "p1", "p9", "none"]),
    st.integers(-3, 8),
    st.sampled_from([1.5, True, None, float("nan")]),
)


@PROFILE
@given(
    st.one_of(
        st.sampled_from(["start", "open", "back", "", 3, None]),
        st.lists(END_ENTRIES, min_size=0, max_size=4).map(tuple),
    ),
    st.sampled_from([None, 0, (0, 1), (0, 0), (5, 4)]),
)
def test_ends(ends, depots):
    inst = _points(False)
    m = 2
    try:
        prob = sj.Problem(inst, m, depots, ends=ends)
    except ValueError as e:
        _named(e, "ends", "depots")
        return
    e = prob.robot_ends
    if e is None:  # free cycles, or every robot back at its start
        return
    assert e.shape == (m,)
    ends_kept = set(e[e >= 0].tolist()) - set(np.atleast_1d(prob.robot_depots).tolist())
    assert not ends_kept & set(prob.targets.tolist())  # an end node is not a target
    routes = np.array_split(prob.targets, m)
    ev = sj.evaluate(prob, routes)
    assert np.all(np.isfinite(ev.lengths)) and ev.total >= ev.max >= 0


# ------------------------------------------------------------------------------ exports
#: Labels built from the pieces an export must keep or escape.
SCRIPT, BOLD = "<script>alert(7)</script>", "<b>x</b>"
PIECES = [*"ab,\"'<>&;\n\r\t /=\\", "é", "☃", "\u202e", SCRIPT, BOLD]
LABELS = st.lists(st.sampled_from(PIECES), min_size=1, max_size=6).map("".join)


@PROFILE
@given(st.lists(LABELS, min_size=5, max_size=5, unique=True), st.booleans())
@example(["a", "b", ",", '"', "\r"], False)  # a carriage return split the CSV's row
def test_exports_with_odd_labels(workdir, labels, latlon):
    """Every label comes back exactly from the stops CSV and the GeoJSON, and the HTML holds
    none of their tags (``<script>``, ``<b>``) unescaped."""
    xy = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 4.0], [0.0, 4.0], [1.5, 2.0]])
    if latlon:
        xy = np.c_[-74.6 + 0.01 * xy[:, 0], 164.2 + 0.01 * xy[:, 1]]
    inst = sj.Instance.from_coords(
        xy, metric="haversine" if latlon else "euclidean", name="odd", labels=labels
    )
    prob = sj.Problem(inst, 2, depots=0)
    routes = [np.array([1, 2]), np.array([3, 4])]
    rows = list(
        csv.DictReader(
            export.write_stops_csv(workdir / "s.csv", prob, routes).open(newline="", encoding="utf-8")
        )
    )
    assert {r["label"] for r in rows} == set(labels)
    gj = json.loads(export.write_geojson(workdir / "s.geojson", prob, routes).read_text(encoding="utf-8"))
    got = {f["properties"].get("label") for f in gj["features"] if f["geometry"]["type"] == "Point"}
    assert got == set(labels)
    if latlon and not sj._deps.available("folium"):
        return
    page = export.write_html(workdir / "s.html", prob, routes).read_text(encoding="utf-8")
    for lab in labels:
        if SCRIPT in lab or BOLD in lab:  # a label's tags: only ever escaped
            assert lab not in page, f"label {lab!r} unescaped in the HTML"


# ------------------------------------------------------------------------------ solution JSONs
@pytest.fixture(scope="module")
def saved(workdir):
    """A solution JSON of a small problem (written by sj.write_solution_json) and its problem."""
    prob = sj.Problem(sj.resolve_instance("uniform-9"), 2, depots=0)
    path = workdir / "solution.json"
    sj.write_solution_json(path, prob, [np.array([1, 2, 3, 4]), np.array([5, 6, 7, 8])], lam=0.5)
    return prob, json.loads(path.read_text())


VALUES = st.sampled_from(
    [None, 0, -1, 1.5, float("nan"), 1e400, "x", "", [], [[]], [1, 1], [[1, 2], [2]], [[99], [1]], [[-1]],
     [["1"], [2]], {"a": 1}, True, 10**30, [[1, 2, 3, 4], [5, 6, 7, 8]]]
)  # fmt: skip


@PROFILE
@given(st.data())
def test_solution_jsons_edited_by_hand(workdir, saved, data):
    prob, rec = saved
    rec = json.loads(json.dumps(rec))
    for _ in range(data.draw(st.integers(1, 3))):
        key = data.draw(st.sampled_from([*sorted(rec), "extra"]))
        action = data.draw(st.sampled_from(["set", "delete", "route"]))
        if action == "delete":
            rec.pop(key, None)
        elif action == "route" and isinstance(rec.get("routes"), list) and rec["routes"]:
            k = data.draw(st.integers(0, len(rec["routes"]) - 1))
            rec["routes"][k] = data.draw(VALUES)
        else:
            rec[key] = data.draw(VALUES)
    text = json.dumps(rec, allow_nan=True)
    if data.draw(st.booleans()):
        text = text[: data.draw(st.integers(0, len(text)))]  # cut by an editor's crash
    path = workdir / "edited.json"
    path.write_text(text)
    try:
        got = sj.read_solution_json(path, prob)
    except ValueError as e:
        assert "edited.json" in str(e), e
    else:
        ev = sj.evaluate(prob, got["routes"], lam=got["lam"], mu=got["mu"])  # the scores are its routes'
        assert ev.objective == got["objective"] and np.array_equal(ev.lengths, got["lengths"])
    code = _evaluate(path)
    assert code in (0, 2)


def _evaluate(path: Path) -> int:
    """``sine-jax evaluate FILE --instance uniform-9`` in this process: 0, or 2 after one line."""
    try:
        return main(["evaluate", str(path), "--instance", "uniform-9", "-q"])
    except SystemExit as e:
        return int(e.code or 0)


@pytest.mark.parametrize(
    ("edit", "field"),
    [
        ({"depots": float("inf")}, "depots"),  # int(inf): OverflowError
        ({"max_targets": 10**30}, "max_targets"),  # past int64: OverflowError
        ({"max_targets": [[1], [2]]}, "max_targets"),  # TypeError
        ({"lam": [1, 1]}, "lam"),  # one λ per file: TypeError in evaluate
        ({"lam": {"a": 1}}, "lam"),
        ({"routes": [["1"], [2]]}, "routes[0]"),  # strings: TypeError in the check
        ({"routes": [[1, [2]], [3]]}, "routes[0]"),  # ragged
        ({"lengths": [1, [2]]}, "lengths"),
        ({"depots": None}, "depots"),  # edited to null (a key edited away raised KeyError)
    ],
)
def test_hand_edits_the_fuzzer_found(workdir, saved, edit, field):
    """Edits that once escaped as TypeError / OverflowError / KeyError: a ValueError naming the
    file and the field, from the reader and from ``sine-jax evaluate`` (status 2)."""
    prob, rec = saved
    path = workdir / "edited.json"
    path.write_text(json.dumps({**rec, **edit}))
    with pytest.raises(ValueError, match=field.replace("[", "\\[")) as e:
        sj.read_solution_json(path, prob)
    assert "edited.json" in str(e.value)
    assert _evaluate(path) == 2
