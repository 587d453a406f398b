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
points). scipy is imported when a metric is built, never by ``import sine_jax``.
"""

from __future__ import annotations

import hashlib
import math
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import _cache, _deps, _stop
from .problem.instance import EARTH_RADIUS_M, MAX_COORD, Instance, pair_distances

#: Largest raster :meth:`Terrain.land` / :meth:`Terrain.sea` build (cells).
MAX_CELLS = 50_000_000
#: Bytes of shortest-path predecessors an instance keeps for its legs; above this they are
#: recomputed per source on demand.
PRED_BYTES = 256 * 2**20
#: Bytes of distance rows one Dijkstra batch holds.
BATCH_BYTES = 128 * 2**20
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
        try:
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
        try:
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
        from scipy.sparse import csr_matrix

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
        from scipy.sparse.csgraph import connected_components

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
        p = np.asarray(points, dtype=np.float64)
        if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] < 1:
            raise ValueError(f"points: expected an (n, 2) array with n >= 1, got shape {p.shape}")
        if not np.all(np.isfinite(p)):
            bad = int(np.argwhere(~np.isfinite(p))[0, 0])
            raise ValueError(f"points: point {bad} has a non-finite coordinate {p[bad].tolist()}")
        p = self._wrap(p)
        n = p.shape[0]
        if labels is not None:
            labels = [str(v) for v in labels]
            if len(labels) != n:
                raise ValueError(f"labels: {len(labels)} labels for {n} points")

        def who(i: int) -> str:
            return f"point {i}" + (f" ({labels[i]!r})" if labels is not None else "")

        def where(i: int) -> str:
            return f"{who(i)} at {p[i].tolist()}"

        r0, c0, inside = self.cells(p)
        if not inside.all():
            out = np.flatnonzero(~inside)
            raise ValueError(
                f"points: {_listing(out, where)} {_lies(out)} outside the terrain's extent {self.extent}"
            )
        r, c, moved = self._snap(p, r0, c0, inside, snap)
        if (r < 0).any():
            lost = np.flatnonzero(r < 0)
            within = (
                f", with no traversable cell within {snap} cell{'s' if snap > 1 else ''} (snap={snap})"
                if snap
                else " (snap=0)"
            )
            raise ValueError(
                f"points: {_listing(lost, lambda i: f'{where(i)} (row {r0[i]}, column {c0[i]})')} "
                f"{_lies(lost)} in {'an impassable cell' if len(lost) == 1 else 'impassable cells'}{within}"
            )
        h = hashlib.sha256(np.ascontiguousarray(p).tobytes())
        h.update(np.ascontiguousarray(np.stack([r, c])).tobytes())
        key = _cache.make_key(
            "terrain", self.content_hash(), points=h.hexdigest()[:16], n=n, v=_CACHE_VERSION
        )
        kept: dict[str, Any] = {}

        def compute() -> dict[str, np.ndarray]:
            d, legs = _shortest_paths(self, p, r, c, who)
            kept["legs"] = legs
            return {"weights": d}

        weights = _cache.arrays(key, compute, use=cache)["weights"]
        legs = kept.get("legs") or TerrainLegs(self, p, r, c)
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
        return Instance(name=name, coords=p, metric="explicit", weights=weights, meta=meta, legs=legs)


#: Points an error message names before "and k more".
_SHOW = 8


def _check_snap(snap) -> int:
    if isinstance(snap, (bool, np.bool_)) or not isinstance(snap, (int, np.integer)) or snap < 0:
        raise ValueError(f"snap: expected a whole number of cells >= 0, got {snap!r}")
    return int(snap)


def _lies(idx) -> str:
    return "lies" if len(idx) == 1 else "lie"


def _listing(idx, name) -> str:
    """``point 3 (…)`` / ``points 3 (…), 7 (…) and 2 more``: ``name(i)`` starts with "point "."""
    idx = [int(i) for i in idx]
    shown = [name(i) for i in idx[:_SHOW]]
    if len(idx) == 1:
        return shown[0]
    more = f" and {len(idx) - _SHOW} more" if len(idx) > _SHOW else ""
    return "points " + ", ".join(x.removeprefix("point ") for x in shown) + more


def _shortest_paths(terrain: Terrain, p, r, c, who) -> tuple[np.ndarray, TerrainLegs]:
    """The ``(n, n)`` point distances and their legs (Dijkstra from each distinct cell)."""
    from scipy.sparse.csgraph import dijkstra

    legs = TerrainLegs(terrain, p, r, c)
    g, nodes = legs.g, legs.node  # graph node of each point
    src, inv = np.unique(nodes, return_inverse=True)
    n_g = g.shape[0]
    keep_pred = len(src) * n_g <= PRED_BYTES
    pred = np.empty((len(src), n_g), dtype=np.uint8) if keep_pred else None
    cell_d = np.empty((len(src), len(src)))
    batch = max(1, BATCH_BYTES // max(12 * n_g, 1))
    for s in range(0, len(src), batch):
        _stop.check()
        d, pr = dijkstra(g, directed=True, indices=src[s : s + batch], return_predecessors=True)
        cell_d[s : s + batch] = d[:, src]
        if pred is not None:
            pred[s : s + batch] = legs.codes(pr)
    d = legs.offset[:, None] + cell_d[inv][:, inv] + legs.offset[None, :]
    same = inv[:, None] == inv[None, :]
    if same.any():  # two points in one cell: the straight segment
        si, sj = np.nonzero(same)
        d[si, sj] = terrain._step(legs.points[si], legs.points[sj]) * legs.cell_cost[si]
    if not np.isfinite(d).all():
        # reachability is an equivalence: group the points by the first point each reaches
        group = np.argmax(np.isfinite(d), axis=1)
        first, size = np.unique(group, return_counts=True)
        main = int(first[np.argmax(size)])  # the largest group (ties: the earliest point's)
        cut = np.flatnonzero(group != main)
        k = len(first) - 1
        raise ValueError(
            f"points: {_listing(cut, who)} cannot be reached from {who(main)}: no path through "
            f"traversable cells joins {'it' if len(cut) == 1 else 'them'} to the "
            f"{int(size.max())} point{'s' if size.max() > 1 else ''} of the largest connected group "
            f"({k} other region{'s' if k > 1 else ''}, e.g. an island; Terrain.point_regions() "
            f"labels each point's region, Terrain.largest_region() keeps only the largest)"
        )
    d = np.minimum(d, d.T)  # the graph is symmetric; this removes rounding differences
    np.fill_diagonal(d, 0.0)
    if pred is not None:
        legs.keep(src, pred)
    return d, legs


class TerrainLegs:
    """The shortest path of every leg of a terrain instance (its :attr:`Instance.legs`).

    ``legs(i, j)`` is the ``(p, 2)`` polyline from point ``i`` to point ``j``: the point, the
    centres of the cells the path passes, the other point (two points in one cell: the
    straight segment). Paths come from Dijkstra predecessors, one byte per cell and source
    (the direction to the predecessor) — those of the metric's own run while they fit
    :data:`PRED_BYTES`, else one single-source run per start point on demand (the most recent
    kept) — so the object stays small and picklable.
    """

    def __init__(self, terrain: Terrain, points: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> None:
        self.terrain = terrain
        self.g, cell_node = terrain.graph()
        self.points = np.asarray(points, dtype=np.float64)
        self.node = cell_node[rows, cols]
        rr, cc = np.nonzero(terrain.passable)  # graph node -> row, column
        self.centre = terrain.centres(rr, cc)  # (graph nodes, 2)
        # Cells numbered row by row in a grid one cell wider on each side, so that the 8
        # neighbour offsets (±1, ±w, ±w ± 1) are distinct and never wrap round a row.
        nr, nc = terrain.shape
        w = nc + 2
        self._flat = (rr + 1) * w + cc + 1  # graph node -> padded cell
        self._cell = np.full((nr + 2) * w, -1, dtype=np.int64)  # padded cell -> graph node
        self._cell[self._flat] = np.arange(len(rr))
        self._step_of = [(code // 3 - 1) * w + code % 3 - 1 for code in range(9)]
        self._code_of = np.full(2 * w + 3, 4, dtype=np.uint8)  # padded offset + w + 1 -> code
        self._code_of[np.asarray(self._step_of) + w + 1] = np.arange(9)
        self.cell_cost = terrain.cost[rows, cols]
        self.offset = terrain._step(self.points, self.centre[self.node]) * self.cell_cost
        self._src: dict[int, int] = {}
        self._pred: np.ndarray | None = None
        self._lazy: OrderedDict[int, np.ndarray] = OrderedDict()
        self._lazy_max = max(1, PRED_BYTES // max(self.g.shape[0], 1))

    def codes(self, pred: np.ndarray) -> np.ndarray:
        """Dijkstra predecessors (graph nodes, negative: none) as uint8 directions
        ``3·(dr + 1) + (dc + 1)`` from each cell to its predecessor (4: none)."""
        pred = np.atleast_2d(pred)
        w1 = (len(self._code_of) - 1) // 2  # w + 1
        to = self._flat[np.maximum(pred, 0)] - self._flat[None, :] + w1
        out = self._code_of[np.clip(to, 0, 2 * w1)]
        out[pred < 0] = 4
        return out

    def keep(self, sources: np.ndarray, codes: np.ndarray) -> None:
        """Keep the predecessor directions ``codes`` (:meth:`codes`) of graph nodes ``sources``."""
        self._src = {int(s): k for k, s in enumerate(sources)}
        self._pred = codes

    def _tree(self, s: int) -> np.ndarray:
        if self._pred is not None and s in self._src:
            return self._pred[self._src[s]]
        if s in self._lazy:
            self._lazy.move_to_end(s)
            return self._lazy[s]
        from scipy.sparse.csgraph import dijkstra

        _, pr = dijkstra(self.g, directed=True, indices=s, return_predecessors=True)
        tree = self._lazy[s] = self.codes(pr)[0]
        if len(self._lazy) > self._lazy_max:
            self._lazy.popitem(last=False)
        return tree

    def cells(self, i: int, j: int) -> np.ndarray:
        """Graph nodes (cells) of the path from point ``i``'s cell to point ``j``'s, in order."""
        a, b = int(self.node[i]), int(self.node[j])
        tree, cell, step = self._tree(a).data, self._cell.data, self._step_of  # memoryviews: fast scalars
        v, g = b, int(self._flat[b])
        path = [b]
        while v != a:
            code = tree[v]
            if code == 4:
                raise ValueError(f"legs: no path from point {i} to point {j}")
            g += step[code]
            v = cell[g]
            path.append(v)
        return np.asarray(path[::-1], dtype=np.int64)

    def __call__(self, i: int, j: int) -> np.ndarray:
        p = self.points
        if self.node[i] == self.node[j]:
            return p[[i, j]].copy()
        mid = self.centre[self.cells(i, j)]
        head = p[i : i + 1] if not np.array_equal(p[i], mid[0]) else p[:0]  # a point at its centre: once
        tail = p[j : j + 1] if not np.array_equal(p[j], mid[-1]) else p[:0]
        return np.concatenate([head, mid, tail])

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state["_lazy"] = OrderedDict()  # a cache, rebuilt on demand
        return state
