"""Route exports: GeoJSON, a CSV of stops, and an HTML map.

Every function takes a :class:`~sine_jax.Problem` and its routes (``m`` 0-based target arrays,
depots excluded) or a :class:`~sine_jax.solver.Result`, validates them with
:func:`sine_jax.validate`, and writes every node each robot passes
(:meth:`~sine_jax.Problem.route_nodes`): start → targets → end (back at the start on closed
routes, nothing more on open paths), or for free cycles first target → … → first target,
each leg drawn along :meth:`~sine_jax.Instance.leg_path` (a terrain's shortest paths, else
straight). Lat/lon instances (:func:`~sine_jax.problem.instance.is_latlon`: ``haversine``,
TSPLIB ``geo``, a lat/lon terrain) give coordinates in degrees and lengths in km; planar ones
their own coordinates and unit. Colours are :func:`sine_jax.plotting.route_colors`, as in
:func:`plot_routes`.
"""

from __future__ import annotations

import csv
import html
import io
import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import _deps
from .display import display_transform, route_colors, route_path
from .objectives import validate
from .problem.constraints import schedule
from .problem.instance import is_latlon, latlon_degrees, length_unit
from .problem.problem import Problem
from .solution_io import atomic_write_text


@dataclass(frozen=True)
class _Tour:
    robot: int
    nodes: np.ndarray  # every node passed (Problem.route_nodes): start, targets, end if any
    targets: np.ndarray
    legs: np.ndarray  # (len(nodes) - 1,) leg lengths in the export unit
    has_depot: bool

    @property
    def orders(self) -> list[int]:
        """Position of each of ``nodes`` in the route: 0 on the start and the end, 1.. on
        targets (a free cycle's return to its first target: 1 again)."""
        inner = list(range(1, self.targets.size + 1))
        if not self.has_depot:
            return [*inner, 1]
        return [0, *inner] + [0] * (self.nodes.size - 1 - self.targets.size)

    @property
    def kinds(self) -> list[str]:
        """``"depot"`` (the start, or the return to it), ``"target"``, or ``"end"`` (an end
        node other than the start) for each of ``nodes``."""
        out = ["target" if o else "depot" for o in self.orders]
        if self.has_depot and out[-1] == "depot" and self.nodes[-1] != self.nodes[0]:
            out[-1] = "end"
        return out

    @property
    def returns(self) -> bool:
        """The last node repeats the first (a closed route)."""
        return self.nodes.size > 1 and self.nodes[-1] == self.nodes[0]

    @property
    def length(self) -> float:
        return float(self.legs.sum())


def _stop_columns(problem: Problem, t: _Tour) -> dict[str, list]:
    """The fleet's columns of each of ``t.nodes`` (only those the problem has a field for):
    ``arrival``, ``begin`` (of service) and ``service`` (dwell) with dwell times or windows,
    ``demand`` and ``load`` (carried once served) with demands, ``prize`` with rewards. A
    start's values are those of leaving it, an end's (or a free cycle's return) of arriving."""
    out: dict[str, list] = {}
    nodes, r = t.nodes, t.targets
    head = int(t.has_depot)
    tail = nodes.size - head - r.size  # the end's row, if any
    if problem.service is not None or problem.windows is not None:
        sch = schedule(problem, t.robot, r, nodes)
        out["arrival"] = [sch.start] * head + sch.arrival.tolist() + [sch.finish] * tail
        out["begin"] = [sch.start] * head + sch.begin.tolist() + [sch.finish] * tail
        out["service"] = [0.0] * head + problem.service_times[r].tolist() + [0.0] * tail
    if problem.demands is not None:
        q = problem.demand[r]
        out["demand"] = [0.0] * head + q.tolist() + [0.0] * tail
        out["load"] = [0.0] * head + np.cumsum(q).tolist() + [float(q.sum())] * tail
    if problem.prizes is not None:
        out["prize"] = [0.0] * head + problem.prize[r].tolist() + [0.0] * tail
    return out


def _route_properties(problem: Problem, t: _Tour) -> dict:
    """A route's fleet properties, only those the problem has: ``time`` (its route time, with
    dwell times or windows), ``waiting`` (windows), ``load`` (demands), ``prize`` (rewards)."""
    out: dict = {}
    r = t.targets
    if problem.service is not None or problem.windows is not None:
        sch = schedule(problem, t.robot, r, t.nodes)
        out["time"] = sch.duration
        if problem.windows is not None:
            out["waiting"] = sch.waiting
    if problem.demands is not None:
        out["load"] = float(problem.demand[r].sum())
    if problem.prizes is not None:
        out["prize"] = float(problem.prize[r].sum())
    return out


@dataclass(frozen=True)
class _Export:
    problem: Problem
    tours: list[_Tour]
    labels: list[str]
    xy: np.ndarray | None  # (n, 2): (lon, lat) degrees when geographic, else the instance's (x, y)
    geographic: bool

    def positions(self, points: np.ndarray) -> np.ndarray:
        """Positions in the instance's coordinate space as exported: (lon, lat) degrees when
        geographic, else as they are."""
        return latlon_degrees(self.problem.instance, points)[:, ::-1] if self.geographic else points

    def path(self, t: _Tour) -> np.ndarray:
        """``(p, 2)`` export positions along tour ``t``'s legs (:func:`route_path`)."""
        return self.positions(route_path(self.problem, t.robot, t.targets))

    @property
    def coords(self) -> np.ndarray:
        """``xy``, there unless :func:`_prepare` was told it need not be."""
        assert self.xy is not None
        return self.xy

    @property
    def unit(self) -> str:
        return "km" if self.geographic else ""

    def fmt(self, x: float) -> str:
        return f"{x:.4g} km" if self.geographic else f"{x:.4g}"

    def markers(self) -> dict[int, str]:
        """Depot and end node → its text: ``depot A · robots 0, 1`` for the robots starting
        there, ``end B · robot 2`` for those ending there (an end other than their start)."""
        roles: dict[int, dict[str, list[int]]] = {}
        for t in self.tours:
            if t.has_depot:
                roles.setdefault(int(t.nodes[0]), {}).setdefault("depot", []).append(t.robot)
                if t.kinds[-1] == "end":
                    roles.setdefault(int(t.nodes[-1]), {}).setdefault("end", []).append(t.robot)
        out = {}
        for v, kinds in roles.items():
            parts = []
            for kind, robots in kinds.items():
                s = "s" if len(robots) > 1 else ""
                parts.append(f"{kind} {html.escape(self.labels[v])} · robot{s} {', '.join(map(str, robots))}")
            out[v] = "; ".join(parts)
        return out


def _prepare(problem: Problem, routes_or_result, need_coords: bool = True) -> _Export:
    if not isinstance(problem, Problem):
        raise ValueError(f"problem: expected a Problem, got {type(problem).__name__}")
    routes = routes_or_result
    if hasattr(routes, "routes") and hasattr(routes, "params"):  # a Result
        routes = routes.routes
    rs = validate(problem, routes)
    inst = problem.instance
    if need_coords and inst.coords is None:
        raise ValueError(f"coords: instance {inst.name!r} has no coordinates (explicit weights only)")
    labels = inst.meta.get("labels")
    labels = [str(v) for v in (range(inst.n) if labels is None else labels)]
    if len(labels) != inst.n:
        raise ValueError(f"labels: instance meta has {len(labels)} labels for {inst.n} nodes")
    geographic = is_latlon(inst)
    scale = 1.0 / length_unit(inst)[1]  # metres → km; TSPLIB geo is in km
    tours = []
    for k, r in enumerate(rs):
        nodes = problem.route_nodes(k, r)
        legs = inst.pair(nodes[:-1], nodes[1:]) * scale
        tours.append(_Tour(k, nodes, np.asarray(r), legs, problem.depots is not None))
    xy = inst.coords
    if xy is not None and geographic:
        xy = latlon_degrees(inst)[:, ::-1]
    return _Export(problem, tours, labels, xy, geographic)


def _colours(m: int) -> list[str]:
    from matplotlib.colors import to_hex  # deferred: matplotlib (0.15 s), off `import sine_jax.front`

    return [to_hex(c) for c in route_colors(m)]


def _title(ex: _Export, title: str | None) -> str:
    if title is not None:
        return title
    lengths = [t.length for t in ex.tours]
    p = ex.problem
    return f"{p.instance.name}: {p.n_robots} robots, total {ex.fmt(sum(lengths))}, max {ex.fmt(max(lengths))}"


# ----------------------------------------------------------------------------- GeoJSON
def _feature(geometry: str, coordinates: list, **properties) -> dict:
    return {
        "type": "Feature",
        "geometry": {"type": geometry, "coordinates": coordinates},
        "properties": properties,
    }


def routes_geojson(problem: Problem, routes_or_result) -> dict:
    """The routes as an RFC 7946 GeoJSON ``FeatureCollection``.

    One ``LineString`` per robot along its route's legs (their paths on a terrain; properties
    ``robot``, ``length``, ``unit``, ``n_stops``, ``stops`` — the target labels in visiting
    order — and ``depot``, its label or ``None``), then one ``Point`` per robot's depot, per
    target and per end node other than its depot (``label``, ``node``, ``robot``, ``order`` —
    1-based position in the route, 0 for a depot or an end — and ``kind``, ``"depot"``,
    ``"target"`` or ``"end"``); a shared depot has one point per robot. With the fleet's
    constraints, routes carry ``time``, ``waiting``, ``load`` and ``prize`` and points
    ``arrival``, ``begin``, ``service``, ``demand``, ``load`` and ``prize``, each where the
    problem has its field (dwell times or windows; windows; demands; rewards). Labels are the
    instance's ``meta["labels"]`` (CSV input) or the node ids.

    Lat/lon instances give ``[lon, lat]`` positions in degrees and lengths in km (unit
    ``"km"``). Planar instances give their coordinates as they are, lengths in the instance's
    unit (``""``), and say so in the collection's ``properties``: ``"crs": "planar"``.

    Args:
      problem: the problem the routes solve.
      routes_or_result: ``m`` 0-based target arrays (depots excluded) or a ``Result``.
    Returns:
      the JSON-ready dictionary.
    Raises:
      ValueError: infeasible routes (naming the route at fault), or an instance without
        coordinates.
    """
    ex = _prepare(problem, routes_or_result)
    lines, points = [], []
    for t in ex.tours:
        depot = ex.labels[t.nodes[0]] if t.has_depot else None
        stops = [ex.labels[v] for v in t.targets]
        props = dict(robot=t.robot, length=t.length, unit=ex.unit, n_stops=len(stops), stops=stops)
        props.update(_route_properties(problem, t))
        lines.append(_feature("LineString", ex.path(t).tolist(), **props, depot=depot))
        stops_at = slice(None, -1 if t.returns else None)  # every stop once: not the return
        cols = _stop_columns(problem, t)
        for j, (v, order, kind) in enumerate(zip(t.nodes[stops_at], t.orders[stops_at], t.kinds[stops_at])):
            point = dict(label=ex.labels[v], node=int(v), robot=t.robot, order=order, kind=kind)
            point.update({c: vals[j] for c, vals in cols.items()})
            points.append(_feature("Point", ex.coords[v].tolist(), **point))
    lengths = [t.length for t in ex.tours]
    props = {
        "instance": problem.instance.name,
        "n_robots": problem.n_robots,
        "mode": problem.mode,
        "unit": ex.unit,
        "total": sum(lengths),
        "max": max(lengths),
    }
    if not ex.geographic:
        props["crs"] = "planar"
    return {"type": "FeatureCollection", "properties": props, "features": lines + points}


def write_geojson(path: str | os.PathLike, problem: Problem, routes_or_result) -> Path:
    """Write :func:`routes_geojson` to ``path`` (atomically; parent folders are created).

    Returns:
      the path written.
    """
    fc = routes_geojson(problem, routes_or_result)
    return atomic_write_text(path, json.dumps(fc, indent=1, allow_nan=False) + "\n")


# ----------------------------------------------------------------------------- CSV
def write_stops_csv(path: str | os.PathLike, problem: Problem, routes_or_result) -> Path:
    """Write one CSV row per stop of each robot's route, in visiting order.

    Columns ``robot, order, label, node, kind, lat, lon, leg_length, unit`` — ``x, y`` instead
    of ``lat, lon`` for planar instances, no coordinate columns for an instance without
    coordinates. A tour with a depot starts with a depot row (``order`` 0, ``kind`` ``depot``)
    and ends with one when it returns there, with an ``end`` row (``order`` 0) at another end
    node, and at its last target on an open path; a free cycle ends with a row back at its
    first target (``order`` 1 again).
    ``leg_length`` is the distance from the previous row (0 on a robot's first row), so a
    robot's legs sum to its route length; km for lat/lon instances. With the fleet's
    constraints, more columns follow: ``arrival``, ``begin`` (of service) and ``service``
    (dwell) with dwell times or windows, ``demand`` and ``load`` (carried once served) with
    demands, ``prize`` with rewards (a start's row: when the robot leaves). RFC 4180: rows end in CR LF,
    and a label holding a comma, a quote or a line break is quoted.

    Args:
      path: output file (written atomically; parent folders are created).
      problem: the problem the routes solve.
      routes_or_result: ``m`` 0-based target arrays (depots excluded) or a ``Result``.
    Returns:
      the path written.
    Raises:
      ValueError: infeasible routes, naming the route at fault.
    """
    ex = _prepare(problem, routes_or_result, need_coords=False)
    xy_cols = [] if ex.xy is None else ["lat", "lon"] if ex.geographic else ["x", "y"]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\r\n")  # "\r" in a label is then quoted too
    fleet = list(_stop_columns(problem, ex.tours[0])) if ex.tours else []
    w.writerow(["robot", "order", "label", "node", "kind", *xy_cols, "leg_length", "unit", *fleet])
    for t in ex.tours:
        legs = [0.0, *t.legs.tolist()]
        cols = list(_stop_columns(problem, t).values())
        for j, (v, order, kind, leg) in enumerate(zip(t.nodes.tolist(), t.orders, t.kinds, legs)):
            xy = [] if ex.xy is None else ex.xy[v].tolist()[:: -1 if ex.geographic else 1]
            w.writerow([t.robot, order, ex.labels[v], v, kind, *xy, leg, ex.unit, *(c[j] for c in cols)])
    return atomic_write_text(path, buf.getvalue())


# ----------------------------------------------------------------------------- HTML
def _legend(ex: _Export, title: str, colours: list[str], style: str) -> str:
    rows = "".join(
        f'<div><span style="display:inline-block;width:12px;height:12px;margin-right:6px;'
        f'background:{c}"></span>robot {t.robot} · {ex.fmt(t.length)} · {t.targets.size} '
        f"stop{'s' * (t.targets.size != 1)}</div>"
        for t, c in zip(ex.tours, colours)
    )
    return f'<div class="sine-jax-legend" style="{style}"><b>{html.escape(title)}</b>{rows}</div>'


def _leaflet_page(ex: _Export, title: str, assets: dict[str, str | None] | None) -> str:
    try:  # optional (the geo extra): only lat/lon maps need it
        import folium
    except ImportError:
        raise _deps.missing("folium") from None
    figure = folium.Figure(title=html.escape(title))
    fmap = folium.Map(tiles="OpenStreetMap", control_scale=True)
    fmap.add_to(figure)
    if assets is not None:
        links = dict(fmap.default_js + fmap.default_css)
        unknown = sorted(set(assets) - set(links))
        if unknown:
            raise ValueError(f"assets: unknown resource {unknown[0]!r}; folium's are {sorted(links)}")
        urls = {**links, **assets}  # an instance attribute: folium's class lists stay as they are
        fmap.default_js = [(name, u) for name, _ in fmap.default_js if (u := urls[name]) is not None]
        fmap.default_css = [(name, u) for name, _ in fmap.default_css if (u := urls[name]) is not None]
    colours = _colours(ex.problem.n_robots)
    to_display, _ = display_transform(ex.problem)  # longitudes unwrapped: a tour across ±180° stays short
    ll = to_display(np.asarray(ex.problem.instance.coords))[:, ::-1]  # Leaflet wants [lat, lon]
    latlon = ll.tolist()
    paths = [to_display(route_path(ex.problem, t.robot, t.targets))[:, ::-1] for t in ex.tours]
    for t, c, path in zip(ex.tours, colours, paths):
        folium.PolyLine(
            path.tolist(),
            color=c,
            weight=4,
            opacity=1.0,
            className="sine-jax-route",
            tooltip=f"robot {t.robot} · {ex.fmt(t.length)}",
        ).add_to(fmap)
        for i, v in enumerate(t.targets, 1):
            folium.CircleMarker(
                latlon[v],
                radius=5,
                color=c,
                weight=1,
                fill=True,
                fill_color=c,
                fill_opacity=1.0,
                popup=folium.Popup(f"{html.escape(ex.labels[v])} · robot {t.robot} · stop {i}"),
            ).add_to(fmap)
    for v, text in ex.markers().items():
        icon = folium.DivIcon(
            html='<div style="width:12px;height:12px;background:#000;border:2px solid #fff"></div>',
            icon_size=(16, 16),
            icon_anchor=(8, 8),
            class_name="sine-jax-depot",
        )
        tip = folium.Tooltip(text, permanent=True, direction="top")
        folium.Marker(latlon[v], icon=icon, tooltip=tip).add_to(fmap)
    style = (
        "position:fixed;top:12px;right:12px;z-index:9999;background:#fff;padding:6px 8px;"
        "border:1px solid #999;border-radius:4px;font:12px sans-serif"
    )
    figure.html.add_child(folium.Element(_legend(ex, title, colours, style)))
    every = np.concatenate([ll, *paths])
    fmap.fit_bounds([every.min(0).tolist(), every.max(0).tolist()], padding=(24, 24))
    return figure.render()


_SVG_SPAN, _SVG_PAD = 720.0, 16.0  # drawing size of the longer side and margin, px
_SVG_CSS = (
    "body{font:13px sans-serif;margin:12px}svg{max-width:100%;max-height:85vh;height:auto;"
    "background:#fafafa;border:1px solid #ddd}path.route{fill:none;stroke-width:3;"
    "stroke-linejoin:round}rect.depot{fill:#000;stroke:#fff;stroke-width:1.5}"
)


def _svg_page(ex: _Export, title: str) -> str:
    colours = _colours(ex.problem.n_robots)
    xy = ex.coords
    paths = [ex.path(t) for t in ex.tours]
    every = np.concatenate([xy, *paths])
    lo, hi = every.min(0), every.max(0)
    s = _SVG_SPAN / max(float((hi - lo).max()), 1e-300)

    def to_px(p: np.ndarray) -> np.ndarray:
        return np.column_stack([(p[:, 0] - lo[0]) * s, (hi[1] - p[:, 1]) * s]) + _SVG_PAD  # y up

    px = to_px(xy)
    w, h = (hi - lo) * s + 2 * _SVG_PAD
    parts = []
    for t, c, path in zip(ex.tours, colours, paths):
        d = "M" + " L".join(f"{x:.2f},{y:.2f}" for x, y in to_px(path))
        tip = f"robot {t.robot} · {ex.fmt(t.length)}"
        parts.append(f'<path class="route" d="{d}" stroke="{c}"><title>{tip}</title></path>')
    for t, c in zip(ex.tours, colours):
        for i, v in enumerate(t.targets, 1):
            tip = f"{html.escape(ex.labels[v])} · robot {t.robot} · stop {i}"
            x, y = px[v]
            parts.append(f'<circle cx="{x:.2f}" cy="{y:.2f}" r="4" fill="{c}"><title>{tip}</title></circle>')
    for v, tip in ex.markers().items():
        x, y = px[v] - 6
        parts.append(
            f'<rect class="depot" x="{x:.2f}" y="{y:.2f}" width="12" height="12"><title>{tip}</title></rect>'
        )
    svg = (
        f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {w:.0f} {h:.0f}" width="{w:.0f}" '
        f'height="{h:.0f}">{"".join(parts)}</svg>'
    )
    head = html.escape(title)
    legend = _legend(ex, title, colours, "margin-top:8px")
    return (
        f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>{head}</title>'
        f"<style>{_SVG_CSS}</style></head>\n<body>{svg}\n{legend}</body></html>\n"
    )


def write_html(
    path: str | os.PathLike,
    problem: Problem,
    routes_or_result,
    *,
    title: str | None = None,
    assets: dict[str, str | None] | None = None,
) -> Path:
    """Write the routes as an HTML page, one colour per robot.

    Lat/lon instances get an interactive Leaflet map (via folium, ``pip install
    'sine_jax[geo]'``) on OpenStreetMap tiles: a line per robot (tooltip: robot and length),
    a circle per target (popup: ``label · robot k · stop i``), depots as black squares labelled
    with their robots, a legend of each robot's colour, length and stop count, the view fitted
    to the nodes. Planar instances get a self-contained page with an inline SVG drawing: one
    ``<path>`` per robot and a ``<circle>`` per target, each with a ``<title>``, and the legend.

    Args:
      path: output file (written atomically; parent folders are created).
      problem: the problem the routes solve.
      routes_or_result: ``m`` 0-based target arrays (depots excluded) or a ``Result``.
      title: page title and legend heading (default: instance, team size, total and max).
      assets: for Leaflet maps, folium resource names mapped to the URLs to load instead
        (``{"leaflet": "file:///…/leaflet.js", "leaflet_css": "file:///…/leaflet.css"}``), or
        to ``None`` to leave a resource out. The map needs those two and ``jquery`` (folium's
        popups); folium's others — ``bootstrap``, ``bootstrap_css``, the ``awesome_markers*``
        and ``awesome_rotate_css`` files — serve features it does not use. Default: folium's
        CDN links. Tiles still come from OpenStreetMap. The SVG page loads nothing and
        ignores it.
    Returns:
      the path written.
    Raises:
      ValueError: infeasible routes, an instance without coordinates, an unknown asset name.
      ImportError: a lat/lon map without folium installed.
    """
    ex = _prepare(problem, routes_or_result)
    title = _title(ex, title)
    page = _leaflet_page(ex, title, assets) if ex.geographic else _svg_page(ex, title)
    return atomic_write_text(path, page)
