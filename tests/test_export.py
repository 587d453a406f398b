"""Route exports: GeoJSON, stops CSV and HTML maps — hand-checked values, and the pages opened
in headless Chromium (one drawn line per robot, the robots' colours on screen)."""

from __future__ import annotations

import csv
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path
from types import SimpleNamespace

import matplotlib.image as mpimg
import numpy as np
import pytest
from matplotlib.colors import to_hex, to_rgb

import sine_jax as sj
from sine_jax.plotting import route_colors
from sine_jax.problem.instance import EARTH_RADIUS_M

DEG_KM = math.radians(1.0) * EARTH_RADIUS_M / 1000  # 1° of a great circle, km
CHROMIUM = "/usr/bin/chromium"
ASSETS = {
    "leaflet": ("leaflet@1.9.4", "dist/leaflet.js"),
    "leaflet_css": ("leaflet@1.9.4", "dist/leaflet.css"),
}
ASSETS["jquery"] = ("jquery@3.7.1", "dist/jquery.min.js")  # folium's popups use jQuery
UNUSED = ["bootstrap", "bootstrap_css", "awesome_markers", "awesome_markers_css"]
UNUSED += ["awesome_markers_font_css", "awesome_rotate_css"]


def _latlon_problem():
    """Depots at (0°, 0°) and (0°, 10°); robot 0 runs along the equator to 2°E and back (4°),
    robot 1 north along the 10°E meridian to 1°N and back (2°)."""
    ll = [[0, 0], [0, 10], [0, 1], [0, 2], [1, 10]]
    inst = sj.Instance.from_latlon(ll, name="equator", labels=["A", "B", "c1", "c2", "n1"])
    return sj.Problem(inst, 2, depots=(0, 1)), [[2, 3], [4]]


def _planar_problem():
    """A shared depot at the origin: robot 0 goes 3 east, 4 north, 5 back (12); robot 1 4 north
    and back (8)."""
    inst = sj.Instance.from_coords([[0, 0], [3, 0], [3, 4], [0, 4]], name="triangle")
    return sj.Problem(inst, 2, depots=0), [[1, 2], [3]]


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


# ----------------------------------------------------------------------------- GeoJSON
def test_geojson_latlon_positions_lengths_and_stops():
    prob, routes = _latlon_problem()
    fc = sj.routes_geojson(prob, routes)
    assert fc["type"] == "FeatureCollection" and "crs" not in fc["properties"]
    lines = [f for f in fc["features"] if f["geometry"]["type"] == "LineString"]
    points = [f for f in fc["features"] if f["geometry"]["type"] == "Point"]
    assert [f["properties"]["robot"] for f in lines] == [0, 1]
    # [lon, lat], closed through the depot
    assert lines[0]["geometry"]["coordinates"] == [[0, 0], [1, 0], [2, 0], [0, 0]]
    assert lines[1]["geometry"]["coordinates"] == [[10, 0], [10, 1], [10, 0]]
    p0, p1 = lines[0]["properties"], lines[1]["properties"]
    assert (p0["stops"], p0["depot"], p0["n_stops"], p0["unit"]) == (["c1", "c2"], "A", 2, "km")
    assert (p1["stops"], p1["depot"], p1["n_stops"]) == (["n1"], "B", 1)
    assert [p0["length"], p1["length"]] == pytest.approx([4 * DEG_KM, 2 * DEG_KM], rel=1e-12)
    assert [p0["length"], p1["length"]] == pytest.approx(sj.evaluate(prob, routes).lengths / 1000, rel=1e-12)
    assert fc["properties"]["total"] == pytest.approx(6 * DEG_KM, rel=1e-12)
    targets = [f["properties"] for f in points if f["properties"]["kind"] == "target"]
    assert sorted(p["node"] for p in targets) == [2, 3, 4]  # every target once
    assert [(p["label"], p["robot"], p["order"]) for p in targets] == [
        ("c1", 0, 1),
        ("c2", 0, 2),
        ("n1", 1, 1),
    ]
    depots = [f for f in points if f["properties"]["kind"] == "depot"]
    assert [(f["properties"]["label"], f["properties"]["order"]) for f in depots] == [("A", 0), ("B", 0)]
    assert depots[1]["geometry"]["coordinates"] == [10, 0]
    json.dumps(fc, allow_nan=False)


def test_geojson_planar_shared_depot_and_result(tmp_path):
    prob, routes = _planar_problem()
    result = SimpleNamespace(routes=routes, params={"lam": 0.5})  # what a Result offers
    path = sj.write_geojson(tmp_path / "out" / "r.geojson", prob, result)
    fc = json.loads(path.read_text())
    assert fc == sj.routes_geojson(prob, routes)
    assert fc["properties"]["crs"] == "planar" and fc["properties"]["unit"] == ""
    lines = [f for f in fc["features"] if f["geometry"]["type"] == "LineString"]
    assert lines[0]["geometry"]["coordinates"] == [[0, 0], [3, 0], [3, 4], [0, 0]]
    assert [f["properties"]["length"] for f in lines] == pytest.approx([12, 8])
    depots = [f["properties"] for f in fc["features"] if f["properties"].get("kind") == "depot"]
    assert [(d["node"], d["robot"]) for d in depots] == [(0, 0), (0, 1)]  # a shared depot per robot


def test_geojson_free_cycle_closes_on_its_first_target():
    inst = sj.Instance.from_coords([[0, 0], [2, 0], [2, 2], [10, 0], [11, 0]])
    fc = sj.routes_geojson(sj.Problem(inst, 2), [[0, 1, 2], [3, 4]])
    lines = [f for f in fc["features"] if f["geometry"]["type"] == "LineString"]
    assert lines[0]["geometry"]["coordinates"] == [[0, 0], [2, 0], [2, 2], [0, 0]]
    assert lines[0]["properties"]["depot"] is None
    assert lines[1]["properties"]["length"] == pytest.approx(2.0)
    assert not any(f["properties"].get("kind") == "depot" for f in fc["features"])


def test_geojson_tsplib_geo_is_degrees_and_km():
    """TSPLIB ``geo`` coordinates are DDD.MM (16.30 = 16.5°); its distances are km already."""
    inst = sj.Instance.from_coords([[16.30, 96.06], [20.0, 97.30], [21.30, 95.59]], metric="geo")
    prob, routes = sj.Problem(inst, 1, depots=0), [[1, 2]]
    fc = sj.routes_geojson(prob, routes)
    line = np.array(fc["features"][0]["geometry"]["coordinates"])
    np.testing.assert_allclose(line[:2], [[96.1, 16.5], [97.5, 20.0]])
    assert fc["features"][0]["properties"]["length"] == pytest.approx(sj.evaluate(prob, routes).lengths[0])
    assert fc["properties"]["unit"] == "km"


# ----------------------------------------------------------------------------- CSV
def test_stops_csv_latlon(tmp_path):
    prob, routes = _latlon_problem()
    path = sj.write_stops_csv(tmp_path / "stops.csv", prob, routes)
    assert path.read_text().splitlines()[0] == "robot,order,label,node,kind,lat,lon,leg_length,unit"
    rows = _rows(path)
    assert [(r["robot"], r["order"], r["label"], r["kind"]) for r in rows] == [
        ("0", "0", "A", "depot"),
        ("0", "1", "c1", "target"),
        ("0", "2", "c2", "target"),
        ("0", "0", "A", "depot"),
        ("1", "0", "B", "depot"),
        ("1", "1", "n1", "target"),
        ("1", "0", "B", "depot"),
    ]
    assert [(float(r["lat"]), float(r["lon"])) for r in rows[4:6]] == [(0, 10), (1, 10)]
    legs = [float(r["leg_length"]) for r in rows]
    assert legs == pytest.approx(np.array([0, 1, 1, 2, 0, 1, 1]) * DEG_KM, rel=1e-12)
    lengths = sj.evaluate(prob, routes).lengths / 1000
    for k in range(2):
        assert sum(float(r["leg_length"]) for r in rows if r["robot"] == str(k)) == pytest.approx(lengths[k])
    assert {r["unit"] for r in rows} == {"km"}


def test_stops_csv_planar_free_cycle_and_no_coordinates(tmp_path):
    prob, routes = _planar_problem()
    rows = _rows(sj.write_stops_csv(tmp_path / "p.csv", prob, routes))
    assert list(rows[0]) == ["robot", "order", "label", "node", "kind", "x", "y", "leg_length", "unit"]
    assert [float(r["leg_length"]) for r in rows] == [0, 3, 4, 5, 0, 4, 4]
    # a free cycle ends back at its first target, so the legs still sum to the length
    free = sj.Problem(sj.Instance.from_coords([[0, 0], [3, 0], [3, 4], [9, 9]]), 2)
    rows = _rows(sj.write_stops_csv(tmp_path / "f.csv", free, [[0, 1, 2], [3]]))
    assert [(r["order"], r["node"], float(r["leg_length"])) for r in rows[:4]] == [
        ("1", "0", 0),
        ("2", "1", 3),
        ("3", "2", 4),
        ("1", "0", 5),
    ]
    # explicit weights without display coordinates: no coordinate columns
    d = np.array([[0, 2, 3], [2, 0, 4], [3, 4, 0]], float)
    text = sj.write_stops_csv(
        tmp_path / "m.csv", sj.Problem(sj.Instance.from_matrix(d), 1, depots=0), [[1, 2]]
    )
    assert text.read_text().splitlines() == [
        "robot,order,label,node,kind,leg_length,unit",
        "0,0,0,0,depot,0.0,",
        "0,1,1,1,target,2.0,",
        "0,2,2,2,target,4.0,",
        "0,0,0,0,depot,3.0,",
    ]


def test_open_paths_and_other_ends_have_no_closing_leg(tmp_path):
    """Robot 0 an open path from the depot, robot 1 from the depot to an end node: no leg
    back; the end is its own stop (kind ``end``) in the CSV, the GeoJSON and the SVG page."""
    inst = sj.Instance.from_coords([[0, 0], [3, 0], [0, 4], [3, 4]], labels=["D", "a", "b", "E"])
    prob = sj.Problem(inst, 2, depots=(0, 0), ends=("open", 3))
    routes = [[1], [2]]
    rows = _rows(sj.write_stops_csv(tmp_path / "e.csv", prob, routes))
    assert [(r["robot"], r["order"], r["label"], r["kind"], float(r["leg_length"])) for r in rows] == [
        ("0", "0", "D", "depot", 0),
        ("0", "1", "a", "target", 3),
        ("1", "0", "D", "depot", 0),
        ("1", "1", "b", "target", 4),
        ("1", "0", "E", "end", 3),
    ]
    fc = sj.routes_geojson(prob, routes)
    lines = [f for f in fc["features"] if f["geometry"]["type"] == "LineString"]
    assert [f["geometry"]["coordinates"] for f in lines] == [[[0, 0], [3, 0]], [[0, 0], [0, 4], [3, 4]]]
    assert [f["properties"]["length"] for f in lines] == [3, 7]
    kinds = [(f["properties"]["label"], f["properties"]["kind"]) for f in fc["features"][2:]]
    assert kinds == [("D", "depot"), ("a", "target"), ("D", "depot"), ("b", "target"), ("E", "end")]
    page = sj.write_html(tmp_path / "e.html", prob, routes).read_text()
    assert "<title>depot D · robots 0, 1</title>" in page and "<title>end E · robot 1</title>" in page


# ----------------------------------------------------------------------------- errors
def test_bad_input_is_a_value_error_naming_the_field(tmp_path):
    prob, routes = _latlon_problem()
    with pytest.raises(ValueError, match=r"routes: target 4 is not visited"):
        sj.routes_geojson(prob, [[2], [3]])
    with pytest.raises(ValueError, match=r"routes: expected 2 routes"):
        sj.write_stops_csv(tmp_path / "x.csv", prob, [[2, 3, 4]])
    with pytest.raises(ValueError, match=r"routes\[0\]: holds depot node 0"):
        sj.write_html(tmp_path / "x.html", prob, [[0, 2, 3], [4]])
    with pytest.raises(ValueError, match=r"problem: expected a Problem"):
        sj.routes_geojson(prob.instance, routes)
    explicit = sj.Problem(sj.Instance.from_matrix([[0, 1], [1, 0]]), 1)
    for f in (sj.write_geojson, sj.write_html):
        with pytest.raises(ValueError, match=r"coords: instance 'matrix' has no coordinates"):
            f(tmp_path / "x", explicit, [[0, 1]])
    with pytest.raises(ValueError, match=r"assets: unknown resource 'leaflet.js'"):
        sj.write_html(tmp_path / "x.html", prob, routes, assets={"leaflet.js": "file:///x.js"})
    assert not list(tmp_path.iterdir())  # nothing written


def test_html_without_folium_says_how_to_install(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "folium", None)
    prob, routes = _latlon_problem()
    with pytest.raises(ImportError, match=r"pip install 'sine_jax\[geo\]'"):
        sj.write_html(tmp_path / "m.html", prob, routes)
    sj.write_html(tmp_path / "p.html", *_planar_problem())  # the SVG page needs no folium


def test_html_escapes_labels_and_title(tmp_path):
    inst = sj.Instance.from_coords([[0, 0], [1, 0], [1, 1]], labels=["d", "<b>x</b>", "y&z"])
    page = sj.write_html(
        tmp_path / "e.html", sj.Problem(inst, 1, depots=0), [[1, 2]], title="a<b"
    ).read_text()
    assert "<b>x</b>" not in page and "&lt;b&gt;x&lt;/b&gt; · robot 0 · stop 1" in page
    assert "y&amp;z" in page and "<title>a&lt;b</title>" in page


# ----------------------------------------------------------------------------- browser
@pytest.fixture(scope="session")
def leaflet_assets():
    """Local Leaflet and jQuery for offline maps, from npm, cached under
    ``~/.cache/sine_jax/test-assets/``: ``{folium resource name: file URL}``."""
    _need_chromium()
    cache = Path.home() / ".cache" / "sine_jax" / "test-assets"
    files = {
        name: cache / spec.replace("@", "-") / Path(member).name for name, (spec, member) in ASSETS.items()
    }
    if not all(p.is_file() for p in files.values()):
        npm = shutil.which("npm")
        if npm is None:
            pytest.skip("npm is missing: no local Leaflet for the offline map")
        cache.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=cache) as tmp:
            specs = sorted({spec for spec, _ in ASSETS.values()})
            subprocess.run(
                [npm, "pack", *specs, "--pack-destination", tmp], check=True, timeout=180, capture_output=True
            )
            for name, (spec, member) in ASSETS.items():
                pkg, version = spec.split("@")
                with tarfile.open(Path(tmp) / f"{pkg}-{version}.tgz") as tar:
                    data = tar.extractfile(f"package/{member}").read()
                files[name].parent.mkdir(exist_ok=True)
                part = Path(tmp) / name
                part.write_bytes(data)
                os.replace(part, files[name])  # atomic: parallel workers may race here
    return {name: p.as_uri() for name, p in files.items()} | dict.fromkeys(UNUSED)


def _need_chromium() -> None:
    if not os.access(CHROMIUM, os.X_OK):
        pytest.skip(f"{CHROMIUM} is missing (apt-get install chromium)")


def _chromium(tmp_path: Path, page: Path, *args: str) -> str:
    _need_chromium()
    profile = tempfile.mkdtemp(prefix="chromium-", dir=tmp_path)
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run"]
    cmd += ["--disable-background-networking", "--disable-component-update", "--disable-sync"]
    # no network here: every host lookup fails at once (tile requests would otherwise hang the
    # virtual-time budget on DNS)
    cmd += ["--host-resolver-rules=MAP * ~NOTFOUND"]
    cmd += [f"--user-data-dir={profile}", "--virtual-time-budget=5000", "--hide-scrollbars", *args]
    # chromium's complaints about dbus and the network on stderr are expected
    return subprocess.run(
        [*cmd, page.as_uri()], capture_output=True, text=True, timeout=60, check=True
    ).stdout


def _check_screenshot(tmp_path: Path, page: Path, colours: list[str]) -> None:
    shot = tmp_path / f"{page.stem}.png"
    _chromium(tmp_path, page, f"--screenshot={shot}", "--window-size=800,600")
    rgb = mpimg.imread(shot)[..., :3]
    assert rgb.shape[:2] == (600, 800)
    assert len(np.unique((rgb * 255).round().reshape(-1, 3), axis=0)) > 20, "a blank page"
    for c in colours:  # a legend swatch is 144 pixels: the lines give far more
        n = int((np.abs(rgb - np.array(to_rgb(c))).max(-1) < 0.03).sum())
        assert n > 300, f"robot colour {c}: only {n} pixels on screen"


def _three_robots_latlon():
    ll = [[48.85, 2.35], [51.51, -0.13], [52.52, 13.40], [41.90, 12.50], [40.42, -3.70], [45.46, 9.19]]
    ll += [[50.08, 14.44], [53.35, -6.26], [47.50, 19.04]]
    names = ["Paris", "London", "Berlin", "Rome", "Madrid", "Milan", "Prague", "Dublin", "Budapest"]
    inst = sj.Instance.from_latlon(ll, name="europe", labels=names)
    return sj.Problem(inst, 3, depots=0), [[2, 6, 8], [5, 3], [4, 7, 1]]


def test_leaflet_map_in_headless_chromium(tmp_path, leaflet_assets):
    prob, routes = _three_robots_latlon()
    page = sj.write_html(tmp_path / "map.html", prob, routes, assets=leaflet_assets)
    text = page.read_text()
    links = re.findall(r'<(?:script|link)[^>]* (?:src|href)="([^"]+)"', text)
    assert sorted(links) == sorted(u for u in leaflet_assets.values() if u)  # nothing from the network
    dom = _chromium(tmp_path, page, "--dump-dom")
    colours = [to_hex(c) for c in route_colors(3)]
    overlay = dom[dom.index("leaflet-overlay-pane") :]
    lines = re.findall(r'<path class="sine-jax-route leaflet-interactive" stroke="(#[0-9a-f]{6})"', overlay)
    assert lines == colours  # one drawn polyline per robot, in its colour
    circles = re.findall(
        r'<path class="leaflet-interactive" stroke="(#[0-9a-f]{6})"[^>]* d="M[^"]*a', overlay
    )
    assert sorted(circles) == sorted(c for c, r in zip(colours, routes) for _ in r)  # one per target
    assert "depot Paris · robots 0, 1, 2" in dom and "robot 2 ·" in dom  # depot label, legend
    _check_screenshot(tmp_path, page, colours)


def test_svg_page_in_headless_chromium(tmp_path):
    xy = [[0, 0], [10, 0], [10, 10], [0, 10], [-10, 5], [-5, -8], [5, -9]]
    prob = sj.Problem(sj.Instance.from_coords(xy, name="star"), 3, depots=0)
    routes = [[1, 2], [3, 4], [5, 6]]
    page = sj.write_html(tmp_path / "svg.html", prob, routes)
    dom = _chromium(tmp_path, page, "--dump-dom")
    colours = [to_hex(c) for c in route_colors(3)]
    assert re.findall(r'<path class="route" d="[^"]+" stroke="(#[0-9a-f]{6})"', dom) == colours
    assert dom.count("<circle") == 6 and "<title>depot 0 · robots 0, 1, 2</title>" in dom
    _check_screenshot(tmp_path, page, colours)
