"""The paper's Antarctica field scenario, rebuilt from real land.

The paper (§4.2, Appendix) places its Antarctic environment at 74°37.4′S 164°13.7′E (Terra
Nova Bay, Victoria Land; Jang Bogo station), samples nodes "randomly nearby" on valid land,
starts the robots "at fixed locations along the coast", and uses haversine distances. Its
node coordinates were taken from Google Earth and are not published, so we regenerate the
scenario:

* **Targets**: rejection sampling, uniform in area, inside a box of ±``dlat``° × ±``dlon``°
  around the site (default ±0.3° × ±0.9°, about 67 km × 53 km), kept where
  ``global_land_mask.globe.is_land`` (GLOBE 1 km land mask; install the optional ``geo``
  extra). Seeded, so ``(n, seed)`` always gives the same points.
* **Robot starts**: the coastline is the set of land cells of a 400×400 grid over the box with
  a cell of the sea (the largest connected water body: lakes do not count) among their 4
  neighbours; :data:`N_COAST` = 8 fixed coastal points are chosen by
  farthest-point sampling starting from the coastal cell nearest the site. Robot ``k`` always
  starts (and ends) at coastal point ``k`` — per-robot depots, so a team of 2 uses the first
  two points of the same list a team of 8 uses.

The instance holds the ``n`` targets followed by the ``m`` start nodes; distances are haversine
metres (:meth:`sine_jax.Instance.from_latlon`). The paper reports its Antarctica lengths in
pixels of the satellite image (Appendix), so its numbers and ours differ in units and scale.

**Terrain variant** (``terrain="land"``, ``configs/antarctica_terrain.toml``): ground robots
drive over land only. :func:`land_terrain` is ``sj.Terrain.land`` over the same box at
``resolution_km`` (1 km, the land mask's own resolution); its largest connected land region
(:meth:`sine_jax.Terrain.components` label 0: the mainland; Inexpressible Island in the south
is a separate region) is where everything lies:

* targets: the same sampler, keeping only points whose raster cell is a mainland cell (a
  subsequence of the straight-line scenario's stream: mostly the same points);
* starts: the same farthest-point choice over the coastal cells whose terrain cell — or the
  cell :meth:`sine_jax.Terrain.snap_cells` snaps them to, a coastal point being at most a few
  hundred metres off the 1 km raster's land — is a mainland cell; the instance records the
  snapped ones (``meta["snapped"]``);
* distances: shortest paths over the land cells (:meth:`sine_jax.Terrain.instance`), or with
  ``distances="haversine"`` straight lines between the same points (the control).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

import sine_jax as sj

SITE = (-(74 + 37.4 / 60), 164 + 13.7 / 60)  # (lat, lon) degrees: 74°37.4′S 164°13.7′E
DLAT, DLON = 0.3, 0.9
N_COAST = 8


def _globe():
    try:
        from global_land_mask import globe
    except ImportError as e:  # pragma: no cover - depends on the optional extra
        raise ImportError(
            "the Antarctica scenario needs global-land-mask: pip install 'sine_jax[geo]'"
        ) from e
    return globe


def box(dlat: float = DLAT, dlon: float = DLON) -> tuple[float, float, float, float]:
    """``(lat_min, lat_max, lon_min, lon_max)`` around :data:`SITE`."""
    return SITE[0] - dlat, SITE[0] + dlat, SITE[1] - dlon, SITE[1] + dlon


@lru_cache(maxsize=4)
def land_terrain(resolution_km: float = 1.0, dlat: float = DLAT, dlon: float = DLON) -> sj.Terrain:
    """The land of :func:`box` as a :class:`sine_jax.Terrain` (cells of ``resolution_km``)."""
    _globe()
    return sj.Terrain.land(box(dlat, dlon), resolution_km=float(resolution_km))


@lru_cache(maxsize=4)
def _mainland(resolution_km: float, dlat: float, dlon: float) -> np.ndarray:
    return land_terrain(resolution_km, dlat, dlon).components() == 0


def on_mainland(points, resolution_km: float = 1.0, dlat: float = DLAT, dlon: float = DLON, snap: int = 0):
    """Bool per (lat, lon) point: its cell of :func:`land_terrain` — or the cell it snaps to within
    ``snap`` cells — belongs to the largest connected land region."""
    t = land_terrain(resolution_km, dlat, dlon)
    r, c, _ = t.snap_cells(points, snap)
    return (r >= 0) & _mainland(resolution_km, dlat, dlon)[np.maximum(r, 0), np.maximum(c, 0)]


def sample_land(
    n: int, seed: int = 0, dlat: float = DLAT, dlon: float = DLON, mainland_km: float | None = None
) -> np.ndarray:
    """``(n, 2)`` (lat, lon) points on land, uniform in area inside :func:`box`; with
    ``mainland_km``, only those in a mainland cell of :func:`land_terrain` at that resolution."""
    if not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n: must be a positive integer, got {n!r}")
    globe = _globe()
    la0, la1, lo0, lo1 = box(dlat, dlon)
    rng = np.random.default_rng(seed)
    s0, s1 = np.sin(np.radians(la0)), np.sin(np.radians(la1))
    out: list = []
    while sum(len(o) for o in out) < n:
        k = 4 * n
        lat = np.degrees(np.arcsin(rng.uniform(min(s0, s1), max(s0, s1), size=k)))
        lon = rng.uniform(lo0, lo1, size=k)
        keep = np.asarray(globe.is_land(lat, lon), dtype=bool)
        if mainland_km is not None:
            keep &= on_mainland(np.stack([lat, lon], axis=1), mainland_km, dlat, dlon)
        out.append(np.stack([lat[keep], lon[keep]], axis=1))
    return np.concatenate(out)[:n]


def ocean(land: np.ndarray) -> np.ndarray:
    """The largest 4-connected water body of a land grid (the sea; lakes and single-cell
    artefacts of the mask are not coast)."""
    from scipy import ndimage

    lab, n = ndimage.label(~land)
    if n == 0:
        return np.zeros_like(land)
    sizes = np.bincount(lab.ravel())[1:]
    return lab == 1 + int(np.argmax(sizes))


@lru_cache(maxsize=8)
def coast_points(
    k: int = N_COAST,
    dlat: float = DLAT,
    dlon: float = DLON,
    resolution: int = 400,
    mainland_km: float | None = None,
) -> np.ndarray:
    """``(k, 2)`` fixed (lat, lon) coastal points in :func:`box`, in farthest-point order; with
    ``mainland_km``, only those that lie in — or snap to (:data:`sine_jax.terrain.SNAP_CELLS`) —
    a mainland cell of :func:`land_terrain` at that resolution."""
    globe = _globe()
    la0, la1, lo0, lo1 = box(dlat, dlon)
    lat = np.linspace(la0, la1, resolution)
    lon = np.linspace(lo0, lo1, resolution)
    LAT, LON = np.meshgrid(lat, lon, indexing="ij")
    land = np.asarray(globe.is_land(LAT, LON), dtype=bool)
    sea = ocean(land)
    sea_nb = np.zeros_like(land)
    sea_nb[1:, :] |= sea[:-1, :]
    sea_nb[:-1, :] |= sea[1:, :]
    sea_nb[:, 1:] |= sea[:, :-1]
    sea_nb[:, :-1] |= sea[:, 1:]
    coast = land & sea_nb
    coast[[0, -1], :] = False  # the box edge is not a coast
    coast[:, [0, -1]] = False
    pts = np.stack([LAT[coast], LON[coast]], axis=1)
    if mainland_km is not None:
        from sine_jax.terrain import SNAP_CELLS

        pts = pts[on_mainland(pts, mainland_km, dlat, dlon, snap=SNAP_CELLS)]
    if len(pts) < k:
        raise ValueError(f"coast: only {len(pts)} coastal cells in the box, need {k}")
    # planar metric on the small box: longitude scaled by cos(lat)
    xy = np.stack([pts[:, 0], pts[:, 1] * np.cos(np.radians(SITE[0]))], axis=1)
    site = np.array([SITE[0], SITE[1] * np.cos(np.radians(SITE[0]))])
    chosen = [int(np.argmin(((xy - site) ** 2).sum(1)))]
    d = ((xy - xy[chosen[0]]) ** 2).sum(1)
    while len(chosen) < k:
        j = int(np.argmax(d))
        chosen.append(j)
        d = np.minimum(d, ((xy - xy[j]) ** 2).sum(1))
    return pts[chosen]


def instance(
    n: int,
    n_robots: int,
    seed: int = 0,
    name: str | None = None,
    dlat: float = DLAT,
    dlon: float = DLON,
    terrain: str | None = None,
    resolution_km: float = 1.0,
    distances: str | None = None,
):
    """The scenario for ``n`` targets and ``n_robots`` robots.

    Args:
      terrain: ``None`` (the paper's straight-line scenario) or ``"land"`` (ground robots:
        targets and starts on the mainland of :func:`land_terrain` at ``resolution_km``).
      distances: with ``terrain``: ``"terrain"`` (default: shortest paths over land) or
        ``"haversine"`` (straight lines between the same points: the control).
    Returns:
      ``(Instance, depots)``: ``n + m`` nodes (targets ``0..n-1``, robot ``k`` starts at node
      ``n + k``), metres; ``depots`` the list of the ``m`` start nodes.
    """
    m = int(n_robots)
    nm = name or (f"antarctica-{n}" + (f"-s{seed}" if seed else ""))
    meta = dict(generator="antarctica", seed=int(seed), site=SITE, n_targets=int(n))
    if terrain is None:
        if distances not in (None, "haversine"):
            raise ValueError(f"distances: {distances!r} needs terrain = 'land'")
        targets = sample_land(int(n), seed, dlat, dlon)
        starts = coast_points(max(N_COAST, m), dlat, dlon)[:m]
        ll = np.concatenate([targets, starts])
        return sj.Instance.from_latlon(ll, name=nm, **meta), list(range(int(n), int(n) + m))
    if terrain != "land":
        raise ValueError(f"terrain: the Antarctica scenario supports 'land' (ground robots), got {terrain!r}")
    if distances not in (None, "terrain", "haversine"):
        raise ValueError(f"distances: expected 'terrain' or 'haversine', got {distances!r}")
    km = float(resolution_km)
    targets = sample_land(int(n), seed, dlat, dlon, mainland_km=km)
    starts = coast_points(max(N_COAST, m), dlat, dlon, mainland_km=km)[:m]
    ll = np.concatenate([targets, starts])
    meta.update(terrain_kind="land", resolution_km=km)
    labels = [f"t{i + 1:02d}" for i in range(int(n))] + [f"start_{k}" for k in range(m)]
    if distances == "haversine":
        inst = sj.Instance.from_latlon(ll, name=nm, labels=labels, **meta)
    else:
        inst = land_terrain(km, dlat, dlon).instance(ll, labels=labels, name=nm)
        inst = inst.replace(meta={**inst.meta, **meta})
    return inst, list(range(int(n), int(n) + m))


def land_check(problem, routes, samples: int = 9) -> dict:
    """Whether the drawn routes stay on land: every vertex of each robot's path
    (:func:`sine_jax.plotting.route_path`, what the maps draw) tested with
    ``global_land_mask.globe.is_land``; on a terrain instance also every vertex that is not one
    of the route's stops (i.e. a cell centre) tested against the raster's traversable cells;
    and ``samples`` points inside every segment (straight in lat/lon) tested with the mask.

    Returns:
      ``{"paths", "vertices", "vertices_on_land", "stops_in_closed_cells", "centres_off_cells",
      "segment_points", "segment_points_on_land"}`` — counts; the two raster counts are ``None``
      on a straight-line instance.
    """
    from sine_jax.plotting import route_path

    globe = _globe()
    inst = problem.instance
    t = getattr(inst.legs, "terrain", None)
    out = dict.fromkeys(
        ("paths", "vertices", "vertices_on_land", "segment_points", "segment_points_on_land"), 0
    )
    out.update(stops_in_closed_cells=0 if t else None, centres_off_cells=0 if t else None)
    s = np.linspace(0.0, 1.0, samples + 2)[1:-1, None]
    for k, route in enumerate(routes):
        path = route_path(problem, k, np.asarray(route, dtype=np.int64))
        if len(path) < 2:
            continue
        stops = inst.coords[problem.route_nodes(k, np.asarray(route, dtype=np.int64))]
        is_stop = (path[:, None, :] == stops[None, :, :]).all(-1).any(1)
        out["paths"] += 1
        out["vertices"] += len(path)
        out["vertices_on_land"] += int(np.asarray(globe.is_land(path[:, 0], path[:, 1]), dtype=bool).sum())
        if t is not None:
            r, c, inside = t.cells(path)
            open_ = inside & t.passable[r, c]
            out["stops_in_closed_cells"] += int((is_stop & ~open_).sum())
            out["centres_off_cells"] += int((~is_stop & ~open_).sum())
        a, b = path[:-1], path[1:]
        pts = (a[None, :, :] + s[:, :, None] * (b - a)[None, :, :]).reshape(-1, 2)
        out["segment_points"] += len(pts)
        out["segment_points_on_land"] += int(
            np.asarray(globe.is_land(pts[:, 0], pts[:, 1]), dtype=bool).sum()
        )
    return out
