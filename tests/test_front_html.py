"""The front explorer page: its embedded data and escaping, its errors, and the page in headless
Chromium — clicking a front point, moving the slider or clicking a table row redraws the routes."""

from __future__ import annotations

import html
import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest
from test_export import _chromium, leaflet_assets  # noqa: F401  (a fixture)

import sine_jax as sj
from sine_jax.front import Front, FrontPoint, write_front_html
from sine_jax.front.html import check_front_html

TITLE = "<script>alert(\"x\")</script> 'q' & ü ☃"


def _front(prob, route_sets, **meta) -> Front:
    pts = []
    for i, routes in enumerate(route_sets):
        ev = sj.evaluate(prob, routes)
        setting = {"lam": i / max(1, len(route_sets) - 1)} if i % 2 == 0 else {"eps": ev.max * 1.01}
        pts.append(
            FrontPoint(ev.total, ev.max, tuple(np.asarray(r) for r in routes), seed=i, source="t", **setting)
        )
    return Front(tuple(pts), prob, meta)  # kept as given, in order


def _planar():
    """The star of test_export with labels that need escaping; three route sets."""
    xy = [[0, 0], [10, 0], [10, 10], [0, 10], [-10, 5], [-5, -8], [5, -9]]
    labels = ["depot", "<b>x</b>", "y&z", "w", "v", "u", "t"]
    prob = sj.Problem(sj.Instance.from_coords(xy, name="star", labels=labels), 3, depots=0)
    sets = [[[1, 2, 3, 4], [5], [6]], [[1, 2, 3], [4, 5], [6]], [[1, 2], [3, 4], [5, 6]]]
    return prob, _front(prob, sets, algorithm="sine+", time_limit=2.0)


def _latlon():
    ll = [[48.85, 2.35], [51.51, -0.13], [52.52, 13.40], [41.90, 12.50], [40.42, -3.70], [45.46, 9.19]]
    inst = sj.Instance.from_latlon(
        ll, name="europe", labels=["Paris", "London", "Berlin", "Rome", "<i>M</i>", "Milan"]
    )
    prob = sj.Problem(inst, 2, depots=0)
    return prob, _front(prob, [[[1, 2], [3, 4, 5]], [[1, 4], [2, 3, 5]]])


def _data(page: str) -> dict:
    m = re.search(r'<script type="application/json" id="front-data">(.*?)</script>', page, re.S)
    assert m is not None
    return json.loads(m.group(1))


def test_planar_page_embeds_every_point_and_escapes(tmp_path):
    prob, f = _planar()
    page = f.write_html(tmp_path / "sub" / "front.html", title=TITLE).read_text()
    assert "<script>alert" not in page and f"<title>{html.escape(TITLE)}</title>" in page
    assert re.findall(r'(?:src|href)="([^"]+)"', page) == []  # loads nothing
    data = _data(page)
    assert len(data["points"]) == 3 and len(data["colours"]) == 3
    for p, d in zip(f, data["points"]):
        assert d["total"] == f"{p.total:.6g}" and d["max"] == f"{p.max:.6g}"
        assert [r[2] for r in d["routes"]] == [f"{x:.6g}" for x in sj.evaluate(prob, p.routes).lengths]
        assert d["svg"].startswith("<svg") and d["svg"].count('<path class="route"') == 3
        assert "&lt;b&gt;x&lt;/b&gt; · robot 0 · stop 1" in d["svg"] and "<b>x</b>" not in d["svg"]
    assert [d["lam"] for d in data["points"]] == ["0", "–", "1"]
    assert data["points"][1]["eps"] == f"{f[1].eps:.6g}"
    assert page.count('<circle class="pt" data-i=') == 3 and page.count('<tr data-i="') == 3
    assert "algorithm sine+ · time_limit 2" in page  # the meta line


def test_latlon_page_loads_leaflet_and_embeds_layers(tmp_path):
    import folium

    prob, f = _latlon()
    page = write_front_html(tmp_path / "map.html", f, title="é").read_text()
    links = dict(folium.Map.default_js + folium.Map.default_css)
    assert sorted(re.findall(r'(?:src|href)="([^"]+)"', page)) == sorted(
        [links["leaflet"], links["leaflet_css"]]
    )
    data = _data(page)
    lo, hi = data["bounds"]
    assert lo == pytest.approx([40.42, -3.70]) and hi == pytest.approx([52.52, 13.40])
    for p, d in zip(f, data["points"]):
        assert [len(ln["path"]) for ln in d["lines"]] == [
            len(r) + 2 for r in p.routes
        ]  # closed, from the depot
        assert (
            d["total"] == f"{p.total / 1000:.6g}"
            and d["routes"][0][2] == f"{sj.evaluate(prob, p.routes).lengths[0] / 1000:.6g}"
        )
        assert len(d["stops"]) == 5 and d["depots"][0][2] == "depot Paris · robots 0, 1"
    assert "&lt;i&gt;M&lt;/i&gt; · robot 1 · stop 2" in [s[3] for s in data["points"][0]["stops"]]
    assert "<th>total (km)</th>" in page and "<th>length (km)</th>" in page  # the unit, once per column
    local = write_front_html(tmp_path / "local.html", f, assets={"leaflet": "file:///l.js"}).read_text()
    assert 'src="file:///l.js"' in local and links["leaflet_css"] in local


def test_without_folium_a_latlon_page_fails_before_any_work(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "folium", None)
    prob, f = _latlon()
    with pytest.raises(ImportError, match=r"pip install 'sine_jax\[geo\]'"):
        check_front_html(prob)
    with pytest.raises(ImportError, match=r"lat/lon pages need folium"):
        write_front_html(tmp_path / "m.html", f)
    assert not list(tmp_path.iterdir())
    write_front_html(tmp_path / "p.html", _planar()[1])  # the planar page needs no folium


def test_bad_input_is_a_value_error_naming_the_field(tmp_path):
    prob, f = _planar()
    with pytest.raises(ValueError, match=r"problem: the front has no problem"):
        write_front_html(tmp_path / "a.html", list(f))
    with pytest.raises(ValueError, match=r"problem: expected a Problem, got Instance"):
        write_front_html(tmp_path / "a.html", f, prob.instance)
    with pytest.raises(ValueError, match=r"front: has no points"):
        write_front_html(tmp_path / "a.html", Front((), prob))
    bad = Front((*f.points, FrontPoint(1.0, 1.0, ([1], [2], [3]))), prob)
    with pytest.raises(ValueError, match=r"front\[3\]\.routes: target 4 is not visited"):
        bad.write_html(tmp_path / "a.html")
    explicit = sj.Problem(sj.Instance.from_matrix([[0, 1], [1, 0]]), 1)
    with pytest.raises(ValueError, match=r"coords: instance 'matrix' has no coordinates"):
        write_front_html(tmp_path / "a.html", Front((FrontPoint(2.0, 2.0, ([0, 1],)),), explicit))
    lat = _latlon()[1]
    with pytest.raises(ValueError, match=r"assets: unknown resource 'jquery'"):
        write_front_html(tmp_path / "a.html", lat, assets={"jquery": "file:///j.js"})
    assert not list(tmp_path.iterdir())


# ----------------------------------------------------------------------------- browser
#: Appended to the page: record the state, click front point 2, move the slider to 1, click
#: table row 0 — recording after each — into <pre id="log"> for the DOM dump.
_ACTIONS = """<script>
(function () {
  var log = [];
  function state() {
    var paths = Array.prototype.map.call(document.querySelectorAll(%s), function (p) {
      return p.getAttribute("d"); });
    log.push({point: document.getElementById("map").getAttribute("data-point"),
      total: document.getElementById("v-total").textContent, paths: paths,
      sel: Array.prototype.map.call(document.querySelectorAll(".sel"), function (e) {
        return e.tagName.toLowerCase() + e.getAttribute("data-i"); })});
  }
  state();
  document.querySelector('circle.pt[data-i="2"]').dispatchEvent(new MouseEvent("click", {bubbles: true}));
  state();
  var s = document.getElementById("slider");
  s.value = "1";
  s.dispatchEvent(new Event("input", {bubbles: true}));
  state();
  document.querySelector('tr[data-i="0"]').click();
  state();
  var pre = document.createElement("pre");
  pre.id = "log";
  pre.textContent = JSON.stringify(log);
  document.body.appendChild(pre);
})();
</script></body>"""


def _states(tmp_path: Path, page: Path, paths_selector: str) -> list[dict]:
    text = page.read_text().replace("</body>", _ACTIONS % json.dumps(paths_selector), 1)
    clicked = page.with_name("clicked.html")
    clicked.write_text(text)
    dom = _chromium(tmp_path, clicked, "--dump-dom")
    m = re.search(r'<pre id="log">(.*?)</pre>', dom, re.S)
    assert m is not None, "the page's script did not run"
    return json.loads(html.unescape(m.group(1)))


def _check_states(states: list[dict], f: Front) -> None:
    assert [s["point"] for s in states] == ["0", "2", "1", "0"]
    assert [s["total"] for s in states] == [f"{f[i].total:.6g}" for i in (0, 2, 1, 0)]
    assert [s["sel"] for s in states[:2]] == [["circle0", "tr0"], ["circle2", "tr2"]]
    paths = [s["paths"] for s in states]
    assert all(len(p) == len(f[0].routes) for p in paths)
    assert paths[0] != paths[1] != paths[2] and paths[3] == paths[0]  # redrawn, and back


def test_planar_page_in_headless_chromium(tmp_path):
    f = _planar()[1]
    page = f.write_html(tmp_path / "front.html")
    states = _states(tmp_path, page, "#map path.route")
    _check_states(states, f)
    svg0 = _data(page.read_text())["points"][0]["svg"]
    assert states[0]["paths"] == re.findall(r'<path class="route" d="([^"]+)"', svg0)  # export's drawing


def test_leaflet_page_in_headless_chromium(tmp_path, leaflet_assets):  # noqa: F811
    prob, f = _latlon()
    f = Front((*f.points, f[0]), prob)  # three points: the third draws as the first
    local = {k: leaflet_assets[k] for k in ("leaflet", "leaflet_css")}  # offline Leaflet
    page = write_front_html(tmp_path / "map.html", f, assets=local)
    states = _states(tmp_path, page, "path.sine-jax-route")
    assert [s["point"] for s in states] == ["0", "2", "1", "0"]
    assert [s["total"] for s in states] == [f"{f[i].total / 1000:.6g}" for i in (0, 2, 1, 0)]
    paths = [s["paths"] for s in states]
    assert [len(p) for p in paths] == [2] * 4 and paths[1] == paths[0] != paths[2]
