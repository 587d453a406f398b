"""Terrain-aware distances: shortest paths through the traversable cells of a raster.

A :class:`Terrain` is a traversability raster over a planar or a lat/lon extent — a boolean
mask (``True``: traversable) or a cost per cell (a multiplier ≥ 1; ``inf`` / ``nan``:
impassable) — from an array, from ``global-land-mask`` (:meth:`Terrain.land` for ground
robots, :meth:`Terrain.sea` for marine ones) or from a GeoTIFF (:meth:`Terrain.from_geotiff`,
rasterio). :meth:`Terrain.instance` turns target points into an :class:`~sine_jax.Instance`
whose explicit weights are the shortest-path distances between them and whose
:meth:`~sine_jax.Instance.leg_path` is the path of every leg, so the plots and exports draw
routes along their real paths.

**Grid.** Row 0 is the southern (``y_min`` / ``lat_min``) edge, column 0 the western
(``x_min`` / ``lon_min``) one, as :func:`sine_jax.plotting.land_mask`. The graph joins each
traversable cell to its 8 neighbours, a diagonal step only where both cells it passes
between are traversable too (no corner cutting, so a path's segments stay inside traversable
cells). A step costs its length times the mean of the two cells' costs; lengths are between
cell centres — planar units, or great-circle metres for lat/lon (east–west steps shrink with
cos(latitude)).

**Points.** A point runs straight to its cell's centre (that length times the cell's cost),
then along the grid; two points in one cell are joined straight. A point in an impassable cell
(a coastal start a few hundred metres off a 1 km land mask) is *snapped*: joined straight to
the nearest traversable cell centre within ``snap`` cells (default :data:`SNAP_CELLS`; ``0``:
refused), recorded in ``inst.meta["snapped"]``. A leg's polyline starts and
ends at the exact points and passes every cell centre in between. Distances are a
shortest-path metric, so the triangle inequality holds and the MST, Christofides and
partitions work on them unchanged.

**Computation.** ``scipy.sparse.csgraph.dijkstra`` from the targets' cells only
(``indices=``) on the sparse grid graph of the traversable cells; the predecessors give the
paths (kept while small, else recomputed per leg on demand). The distance matrix is cached
on disk like the priors (:mod:`sine_jax._cache`, keyed by the raster, extent and
points; :mod:`sine_jax.terrain.legs`).
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from .. import _cache, _deps
from ..problem.instance import EARTH_RADIUS_M, MAX_COORD, Instance, pair_distances
from ._points import _check_labels, _check_points, _check_snap, _lies, _listing, _PointNames
from .legs import TerrainLegs, shortest_paths

#: Largest raster :meth:`Terrain.land` / :meth:`Terrain.sea` build (cells).
MAX_CELLS = 50_000_000
#: Default ``snap`` of :meth:`Terrain.instance`: a point in an impassable cell is joined to the
#: nearest traversable cell centre at most this many cells away (rows and columns).
SNAP_CELLS = 2
_CACHE_VERSION = 2
_KM_PER_DEG = math.radians(1.0) * EARTH_RADIUS_M / 1000.0


def _check_extent(extent, latlon: bool) -> tuple[float, float, float, float]:
    names = "(lat_min, lat_max, lon_min, lon_max)" if latlon else "(x_min, x_max, y_min, y_max)"
    try:
        vals = tuple(float(v) for v in extent)
    except (TypeError, ValueError):
        raise ValueError(f"extent: expected {names}, got {extent!r}") from None
    if len(vals) != 4 or not all(math.isfinite(v) for v in vals):
        raise ValueError(f"extent: expected four finite numbers {names}, got {extent!r}")
    if max(abs(v) for v in vals) > MAX_COORD:  # the points' own limit: distances would overflow
        raise ValueError(f"extent: beyond ±{MAX_COORD:g}, got {extent!r}; rescale the coordinates")
    a0, a1, b0, b1 = vals
    if not (a0 < a1 and b0 < b1):
        raise ValueError(f"extent: need min < max on both axes {names}, got {extent!r}")
    if latlon and not -90.0 <= a0 < a1 <= 90.0:
        raise ValueError(f"extent: latitudes must lie in [-90, 90], got {extent!r}")
    if latlon and b1 - b0 > 360.0:
        raise ValueError(f"extent: a longitude span above 360° ({b1 - b0:g}°), got {extent!r}")
    return vals


def _mask_array(mask) -> np.ndarray:
    """``mask`` as a read-only bool array, or a float64 cost array with ``inf`` for impassable."""
    a = np.asarray(mask)
    if a.ndim != 2 or min(a.shape) < 1:
        raise ValueError(f"mask: expected a 2-D (rows, cols) array, got shape {a.shape}")
    if a.dtype == bool:
        out = a.copy()
    else:
        if not (np.issubdtype(a.dtype, np.integer) or np.issubdtype(a.dtype, np.floating)):
            raise ValueError(f"mask: expected a bool mask or numeric costs, got dtype {a.dtype}")
        out = a.astype(np.float64)
        out[np.isnan(out)] = np.inf
        bad = ~(out >= 1.0)
        if bad.any():
            r, c = (int(v) for v in np.argwhere(bad)[0])
            raise ValueError(
                f"mask: cell ({r}, {c}) has cost {a[r, c].item()!r}; costs are multipliers >= 1 (inf or nan: "
                f"impassable); pass a bool array for a plain mask"
            )
    if not (out if out.dtype == bool else np.isfinite(out)).any():
        raise ValueError(f"mask: no traversable cell in the {a.shape[0]}×{a.shape[1]} raster")
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class Terrain:
    """A traversability raster over a planar or lat/lon extent. Immutable and validated.

    Args:
      mask: ``(rows, cols)`` bool array (``True``: traversable) or per-cell costs (floats
        ≥ 1, multiplying the length of a step in that cell; ``inf`` or ``nan``: impassable).
        Row 0 is the southern edge (``y_min`` / ``lat_min``), column 0 the western one.
      extent: ``(x_min, x_max, y_min, y_max)`` — or ``(lat_min, lat_max, lon_min, lon_max)``
        in degrees with ``latlon=True`` — the outer edges of the raster.
      latlon: the extent is latitudes and longitudes: steps are great-circle metres and the
        instances it builds take (lat, lon) points and show km.
    Raises:
      ValueError: naming the field and value.
    """

    mask: Any
    extent: tuple[float, float, float, float]
    latlon: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.latlon, (bool, np.bool_)):
            raise ValueError(f"latlon: must be a bool, got {self.latlon!r}")
        object.__setattr__(self, "latlon", bool(self.latlon))
        object.__setattr__(self, "mask", _mask_array(self.mask))
        object.__setattr__(self, "extent", _check_extent(self.extent, self.latlon))

    # ------------------------------------------------------------------ constructors
    @classmethod
    def land(cls, box, resolution_km: float = 1.0) -> Terrain:
        """Land cells of ``box = (lat_min, lat_max, lon_min, lon_max)`` from ``global-land-mask``
        (ground robots), sampled at the centres of cells about ``resolution_km`` on a side
        (east–west at the box's middle latitude). Needs ``pip install 'sine_jax[geo]'``."""
        return cls._globe(box, resolution_km, land=True)

    @classmethod
    def sea(cls, box, resolution_km: float = 1.0) -> Terrain:
        """Sea cells of ``box`` (marine robots): the complement of :meth:`land`."""
        return cls._globe(box, resolution_km, land=False)

    @classmethod
    def _globe(cls, box, resolution_km: float, land: bool) -> Terrain:
        la0, la1, lo0, lo1 = _check_extent(box, latlon=True)
        res = float(resolution_km)
        if not (math.isfinite(res) and res > 0):
            raise ValueError(f"resolution_km: must be positive and finite, got {resolution_km!r}")
        rows = max(1, math.ceil((la1 - la0) * _KM_PER_DEG / res))
        cos_mid = max(math.cos(math.radians((la0 + la1) / 2)), 1e-6)
        cols = max(1, math.ceil((lo1 - lo0) * _KM_PER_DEG * cos_mid / res))
        if rows * cols > MAX_CELLS:
            raise ValueError(
                f"resolution_km: {res:g} km gives {rows}×{cols} cells over {box!r}, above {MAX_CELLS}"
            )
        try:  # optional (the geo extra): Terrain.land / Terrain.sea only
            from global_land_mask import globe
        except ImportError:
            raise _deps.missing("global_land_mask") from None
        lat = la0 + (np.arange(rows) + 0.5) * (la1 - la0) / rows
        lon = lo0 + (np.arange(cols) + 0.5) * (lo1 - lo0) / cols
        lon = (lon + 180.0) % 360.0 - 180.0
        LAT, LON = np.meshgrid(lat, lon, indexing="ij")
        is_land = np.asarray(globe.is_land(LAT, LON), dtype=bool)
        return cls(is_land if land else ~is_land, (la0, la1, lo0, lo1), latlon=True)

    @classmethod
    def from_geotiff(cls, path, band: int = 1) -> Terrain:
        """A terrain from one band of a north-up GeoTIFF (``pip install 'sine_jax[geotiff]'``:
        rasterio). Nodata, non-finite and values ≤ 0 are impassable; other values are per-cell
        costs (≥ 1: a 0/1 raster is a plain mask). A geographic CRS gives a lat/lon terrain,
        any other (or none) a planar one in the CRS's units.

        Raises:
          ImportError: rasterio is not installed.
          ValueError: naming the file: unreadable, rotated, or costs below 1.
        """
        try:  # optional (the geotiff extra, a large wheel with GDAL): from_geotiff only
            import rasterio
        except ImportError:
            raise _deps.missing("rasterio") from None
        try:
            with rasterio.open(path) as src:
                if not 1 <= int(band) <= src.count:
                    raise ValueError(f"band: {path}: has bands 1..{src.count}, got {band!r}")
                data = src.read(int(band), masked=True)
                t = src.transform
                left, bottom, right, top = src.bounds
                geographic = bool(src.crs is not None and src.crs.is_geographic)
        except rasterio.errors.RasterioError as e:
            raise ValueError(f"path: {path}: cannot read a GeoTIFF ({e})") from None
        if t.b != 0 or t.d != 0:
            raise ValueError(
                f"path: {path}: a rotated or sheared raster (transform {tuple(t)[:6]}) is not supported"
            )
        values = np.ma.filled(data.astype(np.float64), np.nan)
        values[~(values > 0)] = np.inf  # nodata, nan and values <= 0: impassable
        if t.e < 0:  # north-up: row 0 is the top; ours is the southern edge
            values = values[::-1]
        try:
            if geographic:
                return cls(values, (bottom, top, left, right), latlon=True)
            return cls(values, (left, right, bottom, top))
        except ValueError as e:
            raise ValueError(f"path: {path}: {e}") from None

    # ------------------------------------------------------------------ geometry
    @property
    def shape(self) -> tuple[int, int]:
        """``(rows, cols)``."""
        return self.mask.shape

    @property
    def passable(self) -> np.ndarray:
        """``(rows, cols)`` bool: the traversable cells."""
        return self.mask if self.mask.dtype == bool else np.isfinite(self.mask)

    @property
    def cost(self) -> np.ndarray:
        """``(rows, cols)`` float64 cost multipliers (1 on a bool mask's cells, ``inf``: impassable)."""
        if self.mask.dtype == bool:
            return np.where(self.mask, 1.0, np.inf)
        return self.mask

    def _axes(self) -> tuple[np.ndarray, np.ndarray]:
        """Cell-centre coordinates: (row values: y / lat, column values: x / lon)."""
        rows, cols = self.shape
        if self.latlon:
            a0, a1, b0, b1 = self.extent  # lat, lon
            return a0 + (np.arange(rows) + 0.5) * (a1 - a0) / rows, b0 + (np.arange(cols) + 0.5) * (
                b1 - b0
            ) / cols
        x0, x1, y0, y1 = self.extent
        return y0 + (np.arange(rows) + 0.5) * (y1 - y0) / rows, x0 + (np.arange(cols) + 0.5) * (
            x1 - x0
        ) / cols

    def centres(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """``(p, 2)`` centres of cells ``(rows, cols)`` in the points' space: (x, y) planar,
        (lat, lon) degrees for lat/lon."""
        yv, xv = self._axes()
        y, x = yv[np.asarray(rows)], xv[np.asarray(cols)]
        return np.stack([y, x], axis=-1) if self.latlon else np.stack([x, y], axis=-1)

    def cells(self, points) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(rows, cols, inside)`` of each point's cell; ``inside`` is ``False`` outside the
        extent (its row and column then clipped). Points are (x, y), or (lat, lon) degrees
        (longitudes taken modulo 360 into the extent)."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        nr, nc = self.shape
        if self.latlon:
            a0, a1, b0, b1 = self.extent
            y = p[:, 0]
            x = b0 + (p[:, 1] - b0) % 360.0
        else:
            b0, b1, a0, a1 = self.extent
            x, y = p[:, 0], p[:, 1]
        inside = (y >= a0) & (y <= a1) & (x >= b0) & (x <= b1)
        r = np.clip(np.floor((y - a0) / (a1 - a0) * nr), 0, nr - 1).astype(np.int64)
        c = np.clip(np.floor((x - b0) / (b1 - b0) * nc), 0, nc - 1).astype(np.int64)
        return r, c, inside

    def _wrap(self, points: np.ndarray) -> np.ndarray:
        """Points with lat/lon longitudes moved by whole turns into the extent."""
        if not self.latlon:
            return points
        out = points.copy()
        b0 = self.extent[2]
        out[:, 1] = b0 + (points[:, 1] - b0) % 360.0
        return out

    def _step(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Straight lengths between point rows ``a`` and ``b`` (planar units, or metres)."""
        both = np.concatenate([a, b])
        i = np.arange(len(a))
        return pair_distances(both, i, i + len(a), "haversine" if self.latlon else "euclidean")

    def content_hash(self) -> str:
        """A stable hash of the raster, extent and kind (for caches)."""
        h = hashlib.sha256()
        h.update(f"{self.shape}|{self.mask.dtype}|{self.extent}|{self.latlon}".encode())
        h.update(np.ascontiguousarray(self.mask).tobytes())
        return h.hexdigest()[:24]

    def __repr__(self) -> str:
        kind = "lat/lon" if self.latlon else "planar"
        frac = float(self.passable.mean())
        return (
            f"Terrain({self.shape[0]}×{self.shape[1]} {kind}, extent={self.extent}, {frac:.0%} traversable)"
        )

    # ------------------------------------------------------------------ the graph
    def graph(self):
        """``(csr, node)``: the symmetric sparse grid graph over the traversable cells
        (``scipy.sparse.csr_matrix``, weights = step length × mean cost) and the ``(rows,
        cols)`` int64 map from cells to graph nodes (``-1``: impassable)."""
        nr, nc = self.shape
        ok = self.passable
        cost = self.cost
        node = np.full((nr, nc), -1, dtype=np.int64)
        node[ok] = np.arange(int(ok.sum()))
        yv, xv = self._axes()
        r0 = np.arange(nr)
        r1 = np.minimum(r0 + 1, nr - 1)
        if self.latlon:
            dlon = xv[1] - xv[0] if nc > 1 else 0.0
            zero = np.zeros(nr)
            here = np.stack([yv, zero], 1)
            east = self._step(here, np.stack([yv, zero + dlon], 1))  # per row: shrinks with cos(lat)
            north = self._step(here, np.stack([yv[r1], zero], 1))
            diag = self._step(here, np.stack([yv[r1], zero + dlon], 1))
        else:
            x0, x1, y0, y1 = self.extent
            dx, dy = (x1 - x0) / nc, (y1 - y0) / nr
            east, north, diag = np.full(nr, dx), np.full(nr, dy), np.full(nr, math.hypot(dx, dy))
        r, c = np.nonzero(ok)
        us, vs, ws = [], [], []
        for dr, dc, length in ((0, 1, east), (1, 0, north), (1, 1, diag), (1, -1, diag)):
            r2, c2 = r + dr, c + dc
            keep = (r2 < nr) & (c2 >= 0) & (c2 < nc)
            ra, ca, rb, cb = r[keep], c[keep], r2[keep], c2[keep]
            keep = ok[rb, cb]
            if dr and dc:  # a diagonal: both cells it passes between are traversable
                keep &= ok[ra, cb] & ok[rb, ca]
            ra, ca, rb, cb = ra[keep], ca[keep], rb[keep], cb[keep]
            w = length[ra] * 0.5 * (cost[ra, ca] + cost[rb, cb])
            a, b = node[ra, ca], node[rb, cb]
            us += [a, b]
            vs += [b, a]
            ws += [w, w]
        n = int(ok.sum())
        u, v, w = np.concatenate(us), np.concatenate(vs), np.concatenate(ws)
        return csr_matrix((w, (u, v)), shape=(n, n)), node

    def components(self) -> np.ndarray:
        """``(rows, cols)`` int64 label of each cell's connected region of the grid graph
        (``0`` the largest, ``1`` the next, …; ``-1`` impassable): targets must share one."""
        g, node = self.graph()
        _, lab = connected_components(g, directed=False)
        rank = np.argsort(np.argsort(-np.bincount(lab), kind="stable"), kind="stable")
        out = np.full(self.shape, -1, dtype=np.int64)
        out[node >= 0] = rank[lab]
        return out

    def largest_region(self) -> Terrain:
        """This terrain with only its largest connected region (:meth:`components` label 0)
        traversable: islands, lakes' shores and one-cell artefacts become impassable, so points
        on them are snapped onto the main region (within ``snap`` cells) or named in the error."""
        keep = self.components() == 0
        if self.mask.dtype == bool:
            return Terrain(keep, self.extent, self.latlon)
        return Terrain(np.where(keep, self.mask, np.inf), self.extent, self.latlon)

    def snap_cells(self, points, snap: int = SNAP_CELLS) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(rows, cols, moved)``: the cell each point is joined to. A point in a traversable
        cell keeps its own; one in an impassable cell gets the traversable cell whose centre is
        nearest it (straight length: planar, or great-circle) among those at most ``snap`` rows
        and columns away (``moved`` True); ``rows = cols = -1`` where there is none or the point
        lies outside the extent. Points as in :meth:`cells`."""
        snap = _check_snap(snap)
        p = self._wrap(np.asarray(points, dtype=np.float64).reshape(-1, 2))
        r, c, inside = self.cells(p)
        return self._snap(p, r, c, inside, snap)

    def _snap(self, p, r, c, inside, snap: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        ok = self.passable
        r, c = r.copy(), c.copy()
        moved = np.zeros(len(r), dtype=bool)
        for i in np.flatnonzero(~(inside & ok[r, c])):
            found = False
            if inside[i] and snap > 0:
                r0, c0 = max(int(r[i]) - snap, 0), max(int(c[i]) - snap, 0)
                rr, cc = np.nonzero(ok[r0 : int(r[i]) + snap + 1, c0 : int(c[i]) + snap + 1])
                if len(rr):
                    rr, cc = rr + r0, cc + c0
                    d = self._step(np.repeat(p[i : i + 1], len(rr), axis=0), self.centres(rr, cc))
                    k = int(np.argmin(d))  # ties: the first in row order, so always the same cell
                    r[i], c[i], moved[i], found = rr[k], cc[k], True, True
            if not found:
                r[i] = c[i] = -1
        return r, c, moved

    def point_regions(self, points, snap: int = SNAP_CELLS) -> np.ndarray:
        """The connected region (:meth:`components`: 0 the largest) of the cell each point is
        joined to (:meth:`snap_cells`), ``-1`` where none: the points of one instance must share
        a region, e.g. ``points[t.point_regions(points) == 0]``."""
        r, c, _ = self.snap_cells(points, snap)
        return np.where(r >= 0, self.components()[np.maximum(r, 0), np.maximum(c, 0)], -1)

    # ------------------------------------------------------------------ the metric
    def instance(
        self,
        points,
        labels: Sequence | None = None,
        name: str = "terrain",
        *,
        snap: int = SNAP_CELLS,
        cache: bool = True,
    ) -> Instance:
        """The :class:`~sine_jax.Instance` of shortest-path distances between ``points``.

        Args:
          points: ``(n, 2)`` target positions: (x, y) planar, (lat, lon) degrees for lat/lon
            (longitudes moved by whole turns into the extent, as the instance's coords).
          labels: ``n`` node labels (``inst.meta["labels"]``), used in error messages too.
          name: the instance name.
          snap: a point in an impassable cell is joined straight to the nearest traversable
            cell centre at most ``snap`` rows and columns away (:meth:`snap_cells`; the segment
            costs its length times that cell's cost, and the leg paths start at the exact
            point). ``0``: such a point is an error. Snapped points are listed in
            ``meta["snapped"]``: ``{"point", "label", "cell", "centre", "offset"}`` each
            (``offset``: the straight length to the centre, in the instance's units).
          cache: read and write the on-disk cache, when it is on (:func:`sine_jax.configure`).
        Returns:
          an explicit-metric instance: weights = the shortest-path matrix (planar units, or
          metres for lat/lon, marked ``meta["latlon"]`` and ``meta["length_unit"] = "m"``),
          coords = the points, ``leg_path(i, j)`` = the path of each leg.
        Raises:
          ValueError: points outside the extent, in an impassable cell with no traversable one
            within ``snap`` cells, or in regions not connected to the others (an island) —
            naming the points (index and label). :meth:`point_regions` labels each point's
            region and :meth:`largest_region` drops the others.
        """
        snap = _check_snap(snap)
        p = self._wrap(_check_points(points))
        names = _PointNames(p, _check_labels(labels, p.shape[0]))
        r, c, moved = self._cells_of(p, snap, names)
        legs: TerrainLegs | None = None

        def compute() -> dict[str, np.ndarray]:
            nonlocal legs
            d, legs = shortest_paths(self, p, r, c, names.who)
            return {"weights": d}

        weights = _cache.arrays(self._cache_key(p, r, c), compute, use=cache)["weights"]
        legs = legs or TerrainLegs(self, p, r, c)
        meta = self._meta(names.labels, legs, r, c, moved)
        return Instance(name=name, coords=p, metric="explicit", weights=weights, meta=meta, legs=legs)

    def _cells_of(self, p: np.ndarray, snap: int, names: _PointNames):
        """``(rows, cols, moved)`` of the points' cells, snapped (:meth:`_snap`) where impassable.

        Raises:
          ValueError: points outside the extent, or impassable with no traversable cell within
            ``snap`` cells, naming them.
        """
        r0, c0, inside = self.cells(p)
        if not inside.all():
            out = np.flatnonzero(~inside)
            listing = _listing(out, names.where)
            raise ValueError(f"points: {listing} {_lies(out)} outside the terrain's extent {self.extent}")
        r, c, moved = self._snap(p, r0, c0, inside, snap)
        if (r < 0).any():
            lost = np.flatnonzero(r < 0)
            within = (
                f", with no traversable cell within {snap} cell{'s' if snap > 1 else ''} (snap={snap})"
                if snap
                else " (snap=0)"
            )
            raise ValueError(
                f"points: {_listing(lost, lambda i: f'{names.where(i)} (row {r0[i]}, column {c0[i]})')} "
                f"{_lies(lost)} in {'an impassable cell' if len(lost) == 1 else 'impassable cells'}{within}"
            )
        return r, c, moved

    def _cache_key(self, p: np.ndarray, r: np.ndarray, c: np.ndarray) -> str:
        """The on-disk cache key of the distances between points ``p`` in cells ``(r, c)``."""
        h = hashlib.sha256(np.ascontiguousarray(p).tobytes())
        h.update(np.ascontiguousarray(np.stack([r, c])).tobytes())
        return _cache.make_key(
            "terrain", self.content_hash(), points=h.hexdigest()[:16], n=p.shape[0], v=_CACHE_VERSION
        )

    def _meta(self, labels, legs: TerrainLegs, r, c, moved) -> dict[str, Any]:
        """The instance's ``meta``: the terrain, labels, lat/lon units and the snapped points."""
        meta: dict[str, Any] = {"terrain": repr(self)}
        if labels is not None:
            meta["labels"] = labels
        if self.latlon:
            meta.update(latlon=True, length_unit="m")
        if moved.any():
            meta["snapped"] = [
                {
                    "point": int(i),
                    **({"label": labels[i]} if labels is not None else {}),
                    "cell": [int(r[i]), int(c[i])],
                    "centre": legs.centre[legs.node[i]].tolist(),
                    "offset": float(legs.offset[i]),
                }
                for i in np.flatnonzero(moved)
            ]
        return meta
