"""The front explorer: one self-contained HTML page of a trade-off front.

:func:`write_front_html` draws the front as clickable points in the (total, max) plane (an inline
SVG scatter), a slider over the points, the chosen point's routes — the SVG drawing of
:func:`sine_jax.export.write_html` for planar problems, a Leaflet map for lat/lon ones — its
numbers (total, max, λ or ε, seed, each route's stops and length, with units) and a table of
every point (click a row to choose it). All data sits in the page as JSON; the script is plain
JavaScript. Planar pages load nothing; lat/lon pages load Leaflet from the CDN that folium pins
(as the route maps of :mod:`sine_jax.export` do) and OpenStreetMap tiles.
"""

from __future__ import annotations

import html
import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..display import display_transform, route_path
from ..export import _SVG_CSS, _colours, _Export, _prepare, _svg_page
from ..problem.instance import is_latlon, length_unit
from ..problem.problem import Problem
from ..solution_io import atomic_write_text

#: The folium resources a lat/lon page loads (``assets`` may replace them).
LEAFLET_ASSETS = ("leaflet", "leaflet_css")


def point_label(p: Any, scale: float = 1.0) -> str:
    """A point's search setting: ``"ε=1234"`` (``ε`` divided by ``scale``, the display unit's
    divisor) for an ε-constraint point (``source == "epsilon"``, or no ``λ``), else ``"λ=0.25"``;
    ``""`` when it has neither."""
    lam, eps = getattr(p, "lam", None), getattr(p, "eps", None)
    if eps is not None and (lam is None or getattr(p, "source", "") == "epsilon"):
        return f"ε={float(eps) / scale:.4g}"
    return "" if lam is None else f"λ={float(lam):.3g}"


def display_unit(problem: Any) -> tuple[str, float]:
    """``(unit, divisor)`` lengths are shown in (:func:`~sine_jax.problem.instance.length_unit`:
    km for lat/lon instances); ``("", 1.0)`` without a problem."""
    return ("", 1.0) if problem is None else length_unit(problem.instance)


def _num(x: float | None) -> str:
    """A number as the page shows it (its unit is in the column's heading); ``–`` for none."""
    return "–" if x is None else f"{x:.6g}"


def _leaflet_links(assets: dict[str, str] | None) -> tuple[str, str]:
    """Leaflet's script and stylesheet URLs: folium's pinned CDN links, or ``assets``' own."""
    try:  # optional (the geo extra): only lat/lon pages need it
        import folium
    except ImportError:
        raise ImportError(
            "write_front_html: lat/lon pages need folium (for Leaflet): pip install 'sine_jax[geo]'"
        ) from None
    urls = {k: v for k, v in folium.Map.default_js + folium.Map.default_css if k in LEAFLET_ASSETS}
    unknown = sorted(set(assets or {}) - set(LEAFLET_ASSETS))
    if unknown:
        raise ValueError(
            f"assets: unknown resource {unknown[0]!r}; a front page loads {list(LEAFLET_ASSETS)}"
        )
    urls.update(assets or {})
    return urls["leaflet"], urls["leaflet_css"]


def check_front_html(problem: Any, assets: dict[str, str] | None = None) -> None:
    """Raise before any work when a front page of ``problem`` cannot be drawn.

    Raises:
      ValueError: ``problem`` is not a :class:`~sine_jax.Problem`, its instance has no
        coordinates, or ``assets`` names a resource other than :data:`LEAFLET_ASSETS`.
      ImportError: a lat/lon problem without folium installed.
    """
    if not isinstance(problem, Problem):
        raise ValueError(f"problem: expected a Problem, got {type(problem).__name__}")
    inst = problem.instance
    if inst.coords is None:
        raise ValueError(f"coords: instance {inst.name!r} has no coordinates (explicit weights only)")
    if is_latlon(inst):
        _leaflet_links(assets)


# ----------------------------------------------------------------------------- pieces
_W, _H, _LEFT, _RIGHT, _TOP, _BOTTOM = 440.0, 300.0, 64.0, 16.0, 12.0, 44.0  # scatter size, px


def _span(v: np.ndarray) -> tuple[float, float]:
    lo, hi = float(v.min()), float(v.max())
    pad = (hi - lo) * 0.08 or max(abs(hi) * 0.05, 1.0)
    return lo - pad, hi + pad


def _scatter(x: np.ndarray, y: np.ndarray, tips: list[str], unit: str) -> str:
    """An SVG scatter of ``(x, y)`` = (total, max) in the display unit, joined in order, one
    ``<circle class="pt" data-i=…>`` per point (``tips``: their ``<title>`` text, escaped here)."""
    from matplotlib.ticker import MaxNLocator  # deferred: matplotlib (0.15 s), off the CLI's start-up

    (x0, x1), (y0, y1) = _span(x), _span(y)
    w, h = _W - _LEFT - _RIGHT, _H - _TOP - _BOTTOM

    def px(v, lo, hi):
        return _LEFT + (np.asarray(v) - lo) / (hi - lo) * w

    def py(v, lo, hi):
        return _TOP + (hi - np.asarray(v)) / (hi - lo) * h

    parts = [f'<rect x="{_LEFT}" y="{_TOP}" width="{w}" height="{h}" fill="#fff" stroke="#999"/>']
    for t in MaxNLocator(5).tick_values(x0, x1):
        if x0 <= t <= x1:
            parts.append(
                f'<text x="{px(t, x0, x1):.1f}" y="{_TOP + h + 16}" text-anchor="middle">{t:.6g}</text>'
            )
    for t in MaxNLocator(5).tick_values(y0, y1):
        if y0 <= t <= y1:
            parts.append(
                f'<text x="{_LEFT - 6}" y="{py(t, y0, y1) + 4:.1f}" text-anchor="end">{t:.6g}</text>'
            )
    u = f" ({html.escape(unit)})" if unit else ""
    parts.append(f'<text x="{_LEFT + w / 2}" y="{_H - 6}" text-anchor="middle">total Σ L_k{u}</text>')
    parts.append(
        f'<text transform="translate(14 {_TOP + h / 2}) rotate(-90)" text-anchor="middle">max L_k{u}</text>'
    )
    cx, cy = px(x, x0, x1), py(y, y0, y1)
    line = " ".join(f"{a:.2f},{b:.2f}" for a, b in zip(cx, cy))
    parts.append(f'<polyline points="{line}" fill="none" stroke="#1f77b4" stroke-width="1.5"/>')
    for i, (a, b, tip) in enumerate(zip(cx, cy, tips)):
        dot = f'<circle class="pt" data-i="{i}" cx="{a:.2f}" cy="{b:.2f}" r="6">'
        parts.append(f"{dot}<title>{html.escape(tip)}</title></circle>")
    return (
        f'<svg class="front" xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {_W:.0f} {_H:.0f}" '
        f'width="{_W:.0f}" height="{_H:.0f}">{"".join(parts)}</svg>'
    )


def _svg_drawing(ex: _Export) -> str:
    """The ``<svg>`` of :mod:`sine_jax.export`'s route page for one route set (its labels are
    escaped there, so the first ``<svg`` and the last ``</svg>`` delimit it)."""
    page = _svg_page(ex, "")
    return page[page.index("<svg") : page.rindex("</svg>") + len("</svg>")]


def _leaflet_layers(problem: Problem, ex: _Export, colours: list[str]) -> dict:
    """One point's map layers for the page's script: ``lines`` (``c`` colour, ``path`` of
    ``[lat, lon]``, ``tip``), ``stops`` ``[lat, lon, colour, popup]`` and ``depots`` ``[lat,
    lon, tooltip]``; the texts are HTML (escaped here), as Leaflet shows them."""
    to_display, _ = display_transform(problem)
    ll = to_display(np.asarray(problem.instance.coords))[:, ::-1].round(7)
    lines, stops = [], []
    for t, c in zip(ex.tours, colours):
        path = to_display(route_path(problem, t.robot, t.targets))[:, ::-1].round(7)
        lines.append({"c": c, "path": path.tolist(), "tip": f"robot {t.robot} · {ex.fmt(t.length)}"})
        for i, v in enumerate(t.targets.tolist(), 1):
            stops.append([*ll[v].tolist(), c, f"{html.escape(ex.labels[v])} · robot {t.robot} · stop {i}"])
    depots = [[*ll[v].tolist(), text] for v, text in ex.markers().items()]
    return {"lines": lines, "stops": stops, "depots": depots}


def _bounds(layers: list[dict]) -> list[list[float]]:
    """``[[south, west], [north, east]]`` of every point's lines."""
    every = np.concatenate([np.asarray(ln["path"]).reshape(-1, 2) for p in layers for ln in p["lines"]])
    return [every.min(0).tolist(), every.max(0).tolist()]


def _point_data(points: Sequence, exports: list[_Export], scale: float) -> list[dict]:
    """Each point's numbers as the page shows them: formatted, lengths in the display unit
    (divided by ``scale``; the unit is in the headings)."""
    out = []
    for p, ex in zip(points, exports):
        lam, eps = getattr(p, "lam", None), getattr(p, "eps", None)
        routes = [[str(t.robot), str(t.targets.size), _num(t.length)] for t in ex.tours]
        out.append(
            {
                "setting": point_label(p, scale) or "–",
                "total": _num(p.total / scale),
                "max": _num(p.max / scale),
                "lam": _num(None if lam is None else float(lam)),
                "eps": _num(None if eps is None else float(eps) / scale),
                "seed": str(getattr(p, "seed", "–")),
                "source": str(getattr(p, "source", "") or "–"),
                "routes": routes,
            }
        )
    return out


_TABLE_KEYS = ("total", "max", "lam", "eps", "seed", "source")


def _points_table(data: list[dict], unit: str) -> str:
    u = f" ({unit})" if unit else ""
    heads = ["point", f"total{u}", f"max{u}", "λ", f"ε{u}", "seed", "source"]
    head = "".join(f"<th>{html.escape(h)}</th>" for h in heads)
    rows = "".join(
        f'<tr data-i="{i}"><td>{i}</td>'
        + "".join(f"<td>{html.escape(d[k])}</td>" for k in _TABLE_KEYS)
        + "</tr>"
        for i, d in enumerate(data)
    )
    return f'<table class="points"><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>'


def _script_json(data: Any) -> str:
    """``data`` as JSON that is safe inside ``<script type="application/json">`` (no ``<``,
    ``>`` or ``&``; non-ASCII escaped)."""
    text = json.dumps(data, ensure_ascii=True, allow_nan=False, separators=(",", ":"))
    return text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


def _summary(front: Any, problem: Problem) -> str:
    meta = getattr(front, "meta", None) or {}
    items = [f"{problem.instance.name}, {problem.n_robots} robots, {problem.mode}"]
    items += [f"{k} {v:.6g}" if isinstance(v, float) else f"{k} {v}" for k, v in meta.items() if _scalar(v)]
    return " · ".join(items)


def _scalar(v: Any) -> bool:
    return isinstance(v, (str, int, float))


# ----------------------------------------------------------------------------- the page
_CSS = (  # after export's _SVG_CSS on planar pages (which styles its drawing), alone on map pages
    "body{font:13px sans-serif;margin:12px}h1{font-size:16px;margin:0 0 4px}"
    "p.meta{color:#555;margin:0 0 10px}"
    ".grid{display:flex;flex-wrap:wrap;gap:16px;align-items:flex-start}.side{flex:0 0 auto;width:440px}"
    "#map{flex:1 1 480px;min-width:320px}#map.leaflet{height:78vh;border:1px solid #ddd}"
    "svg.front{max-width:100%;height:auto;background:#fafafa;border:1px solid #ddd}"
    "svg.front text{font:11px sans-serif;fill:#333}"
    "circle.pt{fill:#1f77b4;stroke:#fff;stroke-width:1.5;cursor:pointer}"
    "circle.pt.sel{fill:#d62728;r:8px}input#slider{width:100%}"
    "table{border-collapse:collapse;margin-top:8px}"
    "td,th{padding:2px 8px;text-align:right;border-bottom:1px solid #eee}"
    "table.numbers th{text-align:left}table.points tbody tr{cursor:pointer}"
    "table.points tr.sel{background:#fde2e2}"
    "span.sw{display:inline-block;width:10px;height:10px;margin-right:4px}"
)

_JS = """(function () {
  "use strict";
  var D = JSON.parse(document.getElementById("front-data").textContent);
  var mapEl = document.getElementById("map"), slider = document.getElementById("slider");
  var lmap = null, layer = null, offline = Boolean(D.bounds) && typeof L === "undefined";
  if (offline) {
    mapEl.textContent = "The map needs Leaflet, which did not load (offline?); the numbers are below.";
  } else if (D.bounds) {
    lmap = L.map(mapEl);
    L.tileLayer("https://tile.openstreetmap.org/{z}/{x}/{y}.png", {
      maxZoom: 19, attribution: "&copy; OpenStreetMap contributors"}).addTo(lmap);
    L.control.scale().addTo(lmap);
    lmap.fitBounds(D.bounds, {padding: [24, 24]});
  }
  function draw(p) {
    if (offline) { return; }
    if (!lmap) { mapEl.innerHTML = p.svg; return; }
    if (layer) { layer.remove(); }
    layer = L.layerGroup().addTo(lmap);
    p.lines.forEach(function (l) {
      L.polyline(l.path, {color: l.c, weight: 4, opacity: 1, className: "sine-jax-route"})
        .bindTooltip(l.tip).addTo(layer);
    });
    p.stops.forEach(function (s) {
      L.circleMarker([s[0], s[1]], {radius: 5, color: s[2], weight: 1, fillColor: s[2], fillOpacity: 1})
        .bindPopup(s[3]).addTo(layer);
    });
    p.depots.forEach(function (d) {
      var icon = L.divIcon({className: "sine-jax-depot", iconSize: [16, 16], iconAnchor: [8, 8],
        html: '<div style="width:12px;height:12px;background:#000;border:2px solid #fff"></div>'});
      L.marker([d[0], d[1]], {icon: icon})
        .bindTooltip(d[2], {permanent: true, direction: "top"}).addTo(layer);
    });
  }
  function select(i) {
    i = Math.max(0, Math.min(D.points.length - 1, Math.round(i)));
    var p = D.points[i];
    mapEl.setAttribute("data-point", String(i));
    slider.value = String(i);
    document.querySelectorAll("[data-i]").forEach(function (el) {
      el.classList.toggle("sel", Number(el.getAttribute("data-i")) === i);
    });
    document.getElementById("v-point").textContent = String(i);
    D.keys.forEach(function (k) { document.getElementById("v-" + k).textContent = p[k]; });
    var body = document.getElementById("route-rows");
    body.textContent = "";
    p.routes.forEach(function (r, k) {
      var tr = document.createElement("tr");
      r.forEach(function (v, j) {
        var td = document.createElement("td");
        if (j === 0) {
          var sw = document.createElement("span");
          sw.className = "sw";
          sw.style.background = D.colours[k];
          td.appendChild(sw);
        }
        td.appendChild(document.createTextNode(v));
        tr.appendChild(td);
      });
      body.appendChild(tr);
    });
    draw(p);
  }
  document.querySelectorAll("[data-i]").forEach(function (el) {
    el.addEventListener("click", function () { select(Number(el.getAttribute("data-i"))); });
  });
  slider.addEventListener("input", function () { select(Number(slider.value)); });
  select(0);
})();
"""


def _side(scatter: str, n_points: int, unit: str) -> str:
    """The left column: the scatter, the slider, the chosen point's numbers and routes."""
    u = f" ({html.escape(unit)})" if unit else ""
    names = {"total": f"total{u}", "max": f"max{u}", "lam": "λ", "eps": f"ε{u}"}
    names |= {"seed": "seed", "source": "source"}
    rows = '<tr><th>point</th><td id="v-point"></td></tr>'
    rows += "".join(f'<tr><th>{n}</th><td id="v-{k}"></td></tr>' for k, n in names.items())
    return (
        f'<div class="side">{scatter}'
        f'<label>point <input type="range" id="slider" min="0" max="{n_points - 1}" value="0"></label>'
        f'<table class="numbers">{rows}</table>'
        f"<table><thead><tr><th>robot</th><th>stops</th><th>length{u}</th></tr></thead>"
        '<tbody id="route-rows"></tbody></table></div>'
    )


def _page(front: Any, problem: Problem, points: list, exports: list[_Export], title, assets) -> str:
    """The whole page: data for every point (and its map layers or SVG drawing), then HTML."""
    unit, scale = display_unit(problem)
    colours = _colours(problem.n_robots)
    data: dict[str, Any] = {"keys": list(_TABLE_KEYS), "colours": colours}
    data["points"] = _point_data(points, exports, scale)
    head = ""
    if is_latlon(problem.instance):
        js, css = _leaflet_links(assets)
        head = f'<link rel="stylesheet" href="{html.escape(css)}"><script src="{html.escape(js)}"></script>'
        layers = [_leaflet_layers(problem, ex, colours) for ex in exports]
        data["bounds"] = _bounds(layers)
        for d, layer in zip(data["points"], layers):
            d.update(layer)
    else:
        for d, ex in zip(data["points"], exports):
            d["svg"] = _svg_drawing(ex)
    inst = problem.instance
    name = f"{inst.name}: {problem.n_robots} robots, {len(points)}-point front" if title is None else title
    tips = [
        f"{i}: {d['setting']} · total {d['total']} · max {d['max']}" for i, d in enumerate(data["points"])
    ]
    x = np.array([p.total for p in points], dtype=np.float64) / scale
    y = np.array([p.max for p in points], dtype=np.float64) / scale
    t = html.escape(str(name))
    return (
        f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>{t}</title>{head}'
        f"<style>{_CSS if head else _SVG_CSS + _CSS}</style></head>\n<body><h1>{t}</h1>"
        f'<p class="meta">{html.escape(_summary(front, problem))}</p><div class="grid">'
        f"{_side(_scatter(x, y, tips, unit), len(points), unit)}"
        f'<div id="map" class="{"leaflet" if head else "svg"}" data-point="0"></div></div>'
        f"{_points_table(data['points'], unit)}\n"
        f'<script type="application/json" id="front-data">{_script_json(data)}</script>\n'
        f"<script>{_JS}</script></body></html>\n"
    )


def write_front_html(
    path: str | os.PathLike,
    front: Any,
    problem: Problem | None = None,
    title: str | None = None,
    *,
    assets: dict[str, str] | None = None,
) -> Path:
    """Write the front explorer page of ``front`` (see the module's description).

    Args:
      path: output file (written atomically; parent folders are created).
      front: a :class:`~sine_jax.Front` (or any sequence of points with ``total``, ``max``,
        ``routes`` and optionally ``lam``, ``eps``, ``seed``, ``source``; ``meta`` is shown).
      problem: the problem the routes solve (default: ``front.problem``).
      title: page title and heading (default: instance, team size and point count); escaped.
      assets: for lat/lon pages, ``{"leaflet": url, "leaflet_css": url}`` to load Leaflet
        from instead of folium's CDN links (e.g. local files for offline use).
    Returns:
      the path written.
    Raises:
      ValueError: no problem, a front without points, routes that do not solve the problem,
        an instance without coordinates, an unknown asset name.
      ImportError: a lat/lon problem without folium installed (checked before any work).
    """
    problem = getattr(front, "problem", None) if problem is None else problem
    if problem is None:
        raise ValueError("problem: the front has no problem; pass problem=")
    check_front_html(problem, assets)
    points = list(front)
    if not points:
        raise ValueError("front: has no points to show")
    exports = []
    for i, p in enumerate(points):
        try:
            exports.append(_prepare(problem, p.routes))
        except ValueError as e:
            raise ValueError(f"front[{i}].{e}") from None
    page = _page(front, problem, points, exports, title, assets)
    return atomic_write_text(path, page)
