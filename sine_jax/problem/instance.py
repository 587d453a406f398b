"""Host-side, immutable, validated problem instances.

An :class:`Instance` holds node coordinates (or an explicit weight matrix) and a metric.
The dense ``(n, n)`` distance matrix is only built on first use of :attr:`Instance.dist`,
so reading a 85 900-node TSPLIB file costs O(n) memory.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
from dataclasses import dataclass, field
from typing import Any

import numpy as np

#: Largest instance for which :attr:`Instance.dist` builds a dense matrix.
MAX_DENSE_NODES = 20_000
#: Largest coordinate magnitude: squared differences stay finite in float64 (and sums of
#: route lengths far from overflow).
MAX_COORD = 1e150

#: Metrics computed from coordinates. ``explicit`` uses the stored weight matrix.
COORD_METRICS = ("euclidean", "ceil", "manhattan", "max", "geo", "att", "haversine")
METRICS = (*COORD_METRICS, "explicit")
ROUNDINGS = ("exact", "tsplib")

EARTH_RADIUS_M = 6_371_008.8  # mean Earth radius (IUGG), metres, for haversine
_TSPLIB_PI = 3.141592
_TSPLIB_RRR = 6378.388


def _nint(x: np.ndarray) -> np.ndarray:
    """TSPLIB's ``nint``: ``(int)(x + 0.5)`` (truncation toward zero of x + 0.5)."""
    return np.trunc(x + 0.5)


def tsplib_geo_degrees(x: np.ndarray) -> np.ndarray:
    """TSPLIB GEO ``DDD.MM`` values (degrees and minutes) as decimal degrees."""
    deg = np.trunc(x)
    return deg + 5.0 * (x - deg) / 3.0


def _tsplib_geo_radians(x: np.ndarray) -> np.ndarray:
    """Convert TSPLIB GEO ``DDD.MM`` values to radians exactly as the spec's C code does
    (with its ``PI = 3.141592``)."""
    return _TSPLIB_PI * tsplib_geo_degrees(x) / 180.0


#: ``meta["length_unit"]`` values an explicit-weight instance may declare, and how its lengths are
#: shown: (display unit, divisor from the instance's unit). Haversine instances are in metres,
#: TSPLIB GEO ones in kilometres.
LENGTH_UNITS = {"m": ("km", 1000.0), "km": ("km", 1.0)}


def require_coords(inst: Instance, purpose: str) -> np.ndarray:
    """The instance's ``(n, 2)`` coordinates.

    Raises:
      ValueError: it has none (explicit weights without display data), naming ``purpose``.
    """
    if inst.coords is None:
        raise ValueError(f"problem: {inst.name} has no coordinates {purpose}")
    return inst.coords


def is_latlon(inst) -> bool:
    """Whether ``inst``'s coordinates are latitudes and longitudes: ``haversine`` (degrees),
    TSPLIB ``geo`` (``DDD.MM``), or explicit weights over (lat, lon) degrees marked
    ``meta["latlon"] = True`` (a lat/lon :class:`sine_jax.Terrain` metric). The one test the
    length units, the plots and the exports use."""
    return inst.metric in ("haversine", "geo") or bool(inst.meta.get("latlon", False))


def latlon_degrees(inst, points=None) -> np.ndarray:
    """``(p, 2)`` (latitude, longitude) decimal degrees of ``points`` — positions in
    ``inst``'s coordinate space, default its nodes' coordinates — for a lat/lon instance
    (:func:`is_latlon`; TSPLIB ``DDD.MM`` converted). ``ValueError`` for a planar one."""
    if not is_latlon(inst):
        raise ValueError(f"instance: {inst.name} is not a lat/lon instance (metric {inst.metric!r})")
    pts = np.asarray(inst.coords if points is None else points, dtype=np.float64)
    return tsplib_geo_degrees(pts) if inst.metric == "geo" else pts


def length_unit(inst) -> tuple[str, float]:
    """The unit lengths of ``inst`` are shown in, and the divisor from its own: haversine
    distances are metres (shown in km), TSPLIB GEO ones kilometres, explicit weights in the
    unit their ``meta["length_unit"]`` names (:data:`LENGTH_UNITS`: a lat/lon terrain's
    metres); others have the units of the coordinates (or weights), shown as they are
    (unit ``""``)."""
    base = {"haversine": "m", "geo": "km"}.get(inst.metric, inst.meta.get("length_unit"))
    return LENGTH_UNITS.get(str(base), ("", 1.0))


def pair_distances(
    coords: np.ndarray, i: np.ndarray, j: np.ndarray, metric: str, rounding: str = "exact"
) -> np.ndarray:
    """Distances between coordinate rows ``i`` and ``j`` (broadcast), without a dense matrix.

    Args:
      coords: ``(n, 2)`` float array (x, y), or (lat, lon) in degrees for ``haversine`` and
        TSPLIB ``DDD.MM`` values for ``geo``.
      i, j: integer index arrays, broadcast against each other.
      metric: one of :data:`COORD_METRICS`.
      rounding: ``"tsplib"`` reproduces TSPLIB95's integer distance functions exactly;
        ``"exact"`` returns the real-valued distance of the same geometry.

    Returns:
      float64 array of the broadcast shape of ``i`` and ``j``.
    """
    a = coords[np.asarray(i)]
    b = coords[np.asarray(j)]
    tsplib = rounding == "tsplib"
    if metric in ("euclidean", "ceil"):
        d = np.sqrt(((a - b) ** 2).sum(-1))
        if tsplib:
            d = np.ceil(d) if metric == "ceil" else _nint(d)
        return d
    if metric == "manhattan":
        d = np.abs(a - b).sum(-1)
        return _nint(d) if tsplib else d
    if metric == "max":
        ad = np.abs(a - b)
        if tsplib:
            return np.maximum(_nint(ad[..., 0]), _nint(ad[..., 1]))
        return ad.max(-1)
    if metric == "att":
        r = np.sqrt(((a - b) ** 2).sum(-1) / 10.0)
        if tsplib:
            t = _nint(r)
            return np.where(t < r, t + 1.0, t)
        return r
    if metric == "geo":
        if tsplib:
            lat_a, lon_a = _tsplib_geo_radians(a[..., 0]), _tsplib_geo_radians(a[..., 1])
            lat_b, lon_b = _tsplib_geo_radians(b[..., 0]), _tsplib_geo_radians(b[..., 1])
            q1 = np.cos(lon_a - lon_b)
            q2 = np.cos(lat_a - lat_b)
            q3 = np.cos(lat_a + lat_b)
            arg = np.clip(0.5 * ((1.0 + q1) * q2 - (1.0 - q1) * q3), -1.0, 1.0)
            d = np.trunc(_TSPLIB_RRR * np.arccos(arg) + 1.0)
            # The spec's formula gives 1 for identical points; a node to itself is 0.
            return np.where(np.asarray(i) == np.asarray(j), 0.0, d)
        # Real-valued great-circle distance on the spec's sphere (km), DDD.MM read as degrees
        # and minutes.
        lat_a, lon_a = _tsplib_geo_radians(a[..., 0]), _tsplib_geo_radians(a[..., 1])
        lat_b, lon_b = _tsplib_geo_radians(b[..., 0]), _tsplib_geo_radians(b[..., 1])
        return _TSPLIB_RRR * _haversine_angle(lat_a, lon_a, lat_b, lon_b)
    if metric == "haversine":
        lat_a, lon_a = np.radians(a[..., 0]), np.radians(a[..., 1])
        lat_b, lon_b = np.radians(b[..., 0]), np.radians(b[..., 1])
        return EARTH_RADIUS_M * _haversine_angle(lat_a, lon_a, lat_b, lon_b)
    raise ValueError(f"metric: unknown metric {metric!r}; expected one of {COORD_METRICS}")


def _haversine_angle(lat_a, lon_a, lat_b, lon_b):
    h = np.sin((lat_b - lat_a) / 2) ** 2 + np.cos(lat_a) * np.cos(lat_b) * np.sin((lon_b - lon_a) / 2) ** 2
    return 2.0 * np.arcsin(np.sqrt(np.clip(h, 0.0, 1.0)))


@dataclass(frozen=True, eq=False)
class Instance:
    """A set of ``n`` nodes with a symmetric distance function. Immutable and validated.

    Build one with :meth:`from_coords`, :meth:`from_latlon`, :meth:`from_matrix`,
    :func:`sine_jax.load_tsplib` or a generator name (``"uniform-200"``).

    Attributes:
      name: instance name.
      coords: ``(n, 2)`` float64 coordinates, or ``None`` (explicit weights without display
        data). For ``haversine`` these are (lat, lon) in degrees.
      metric: one of :data:`METRICS`.
      rounding: ``"exact"`` (real-valued) or ``"tsplib"`` (the spec's integer functions).
      weights: ``(n, n)`` float64 explicit weight matrix when ``metric == "explicit"``.
      meta: free-form metadata (TSPLIB header fields, generator parameters).
      legs: the geometry of every leg when it is not a straight line (a terrain metric's
        shortest paths: :class:`sine_jax.terrain.Terrain`): a callable ``(i, j) → (p, 2)``
        array of points in the coordinates' space, from node ``i`` to node ``j``; ``None``:
        straight legs. Read it through :meth:`leg_path`.
    """

    name: str
    coords: np.ndarray | None = None  # (n, 2)
    metric: str = "euclidean"
    rounding: str = "exact"
    weights: np.ndarray | None = None  # (n, n), only for metric == "explicit"
    meta: dict[str, Any] = field(default_factory=dict)
    legs: Any = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"name: must be a non-empty string, got {self.name!r}")
        if self.metric not in METRICS:
            raise ValueError(f"metric: unknown metric {self.metric!r}; expected one of {METRICS}")
        if self.rounding not in ROUNDINGS:
            raise ValueError(f"rounding: must be one of {ROUNDINGS}, got {self.rounding!r}")
        if self.coords is not None:
            c = np.array(self.coords, dtype=np.float64)
            if c.ndim != 2 or c.shape[1] != 2:
                raise ValueError(f"coords: expected shape (n, 2), got {c.shape}")
            if not np.all(np.isfinite(c)):
                bad = int(np.argwhere(~np.isfinite(c))[0, 0])
                raise ValueError(f"coords: node {bad} has a non-finite coordinate {c[bad].tolist()}")
            if c.size and np.abs(c).max() > MAX_COORD:
                bad = int(np.argmax(np.abs(c).max(1)))
                raise ValueError(
                    f"coords: node {bad} has coordinate {c[bad].tolist()}, beyond ±{MAX_COORD:g}: "
                    f"distances would overflow float64; rescale the coordinates"
                )
            c.setflags(write=False)
            object.__setattr__(self, "coords", c)
        if self.metric == "explicit":
            if self.weights is None:
                raise ValueError("weights: metric 'explicit' needs a weight matrix, got None")
            w = np.array(self.weights, dtype=np.float64)
            _validate_matrix(w)
            w.setflags(write=False)
            object.__setattr__(self, "weights", w)
            if self.coords is not None and self.coords.shape[0] != w.shape[0]:
                raise ValueError(f"coords: {self.coords.shape[0]} display coordinates for {w.shape[0]} nodes")
        else:
            if self.coords is None:
                raise ValueError(f"coords: metric {self.metric!r} needs coordinates, got None")
            if self.weights is not None:
                raise ValueError(f"weights: only metric 'explicit' takes weights, not {self.metric!r}")
        if self.n < 1:
            raise ValueError(f"n: an instance needs at least one node, got {self.n}")

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_coords(
        cls, xy, metric: str = "euclidean", name: str = "coords", rounding: str = "exact", **meta
    ) -> Instance:
        """Instance from ``(n, 2)`` planar coordinates.

        Args:
          xy: array-like ``(n, 2)``.
          metric: ``euclidean`` (default), ``ceil``, ``manhattan``, ``max``, ``att``, ``geo``.
          name: instance name.
          rounding: ``"exact"`` or ``"tsplib"``.
        Returns:
          a validated :class:`Instance`.
        """
        if metric not in COORD_METRICS:
            raise ValueError(f"metric: unknown coordinate metric {metric!r}; expected one of {COORD_METRICS}")
        return cls(
            name=name,
            coords=np.asarray(xy, dtype=np.float64),
            metric=metric,
            rounding=rounding,
            meta=dict(meta),
        )

    @classmethod
    def from_latlon(cls, latlon, name: str = "latlon", **meta) -> Instance:
        """Instance from ``(n, 2)`` (latitude, longitude) in degrees; haversine metres."""
        ll = np.asarray(latlon, dtype=np.float64)
        if ll.ndim == 2 and ll.shape[1] == 2 and np.all(np.isfinite(ll)):
            if np.any(np.abs(ll[:, 0]) > 90):
                bad = int(np.argmax(np.abs(ll[:, 0]) > 90))
                raise ValueError(f"latlon: latitude of node {bad} is {ll[bad, 0]}, outside [-90, 90]")
            if np.any(np.abs(ll[:, 1]) > 180):
                bad = int(np.argmax(np.abs(ll[:, 1]) > 180))
                raise ValueError(f"latlon: longitude of node {bad} is {ll[bad, 1]}, outside [-180, 180]")
        return cls(name=name, coords=ll, metric="haversine", meta=dict(meta))

    @classmethod
    def from_matrix(cls, d, name: str = "matrix", coords=None, **meta) -> Instance:
        """Instance from an explicit symmetric, non-negative ``(n, n)`` distance matrix."""
        return cls(
            name=name,
            coords=coords,
            metric="explicit",
            weights=np.asarray(d, dtype=np.float64),
            meta=dict(meta),
        )

    def replace(self, **changes) -> Instance:
        """A validated copy with some fields changed."""
        return dataclasses.replace(self, **changes)

    def leg_path(self, i: int, j: int) -> np.ndarray:
        """``(p, 2)`` float64 polyline of the leg from node ``i`` to node ``j`` in the
        coordinates' space (first point node ``i``, last node ``j``): :attr:`legs`' path, or
        the straight segment. ``ValueError`` without coordinates."""
        if self.coords is None:
            raise ValueError(f"coords: {self.name} has no coordinates to draw legs with")
        if self.legs is not None:
            return np.asarray(self.legs(int(i), int(j)), dtype=np.float64)
        return self.coords[[int(i), int(j)]].copy()

    # ------------------------------------------------------------------ distances
    @property
    def n(self) -> int:
        """Number of nodes."""
        if self.weights is not None:
            return int(self.weights.shape[0])
        assert self.coords is not None  # weights or coords: checked at construction
        return int(self.coords.shape[0])

    def pair(self, i, j) -> np.ndarray:
        """Distances between node index arrays ``i`` and ``j`` (broadcast), no dense matrix."""
        i = np.asarray(i)
        j = np.asarray(j)
        if self.weights is not None:  # the explicit metric (weights set: checked at construction)
            return self.weights[i, j]
        assert self.coords is not None  # weights or coords: checked at construction
        return pair_distances(self.coords, i, j, self.metric, self.rounding)

    def distance_matrix(self, max_nodes: int | None = None) -> np.ndarray:
        """Dense ``(n, n)`` float64 distance matrix (a new array).

        Raises:
          ValueError: when ``n`` exceeds ``max_nodes`` (default :data:`MAX_DENSE_NODES`).
        """
        limit = MAX_DENSE_NODES if max_nodes is None else max_nodes
        if self.n > limit:
            raise ValueError(
                f"n: {self.name} has {self.n} nodes, above the dense-matrix limit of {limit} "
                f"({self.n**2 * 8 / 2**30:.1f} GiB); use candidate lists or Instance.pair()"
            )
        if self.metric == "explicit":
            return np.array(self.weights)
        idx = np.arange(self.n)
        out = np.empty((self.n, self.n), dtype=np.float64)
        block = max(1, 4_000_000 // max(self.n, 1))
        for s in range(0, self.n, block):
            rows = idx[s : s + block]
            out[s : s + block] = self.pair(rows[:, None], idx[None, :])
        np.fill_diagonal(out, 0.0)
        return out

    @functools.cached_property
    def dist(self) -> np.ndarray:
        """Dense ``(n, n)`` float64 distance matrix, built on first use and cached (read-only)."""
        d = self.distance_matrix()
        d.setflags(write=False)
        return d

    def __repr__(self) -> str:
        return f"Instance(name={self.name!r}, n={self.n}, metric={self.metric!r}, rounding={self.rounding!r})"

    def content_hash(self) -> str:
        """A stable hash of the geometry (coords/weights, metric, rounding) for caches."""
        h = hashlib.sha256()
        h.update(f"{self.metric}|{self.rounding}|{self.n}".encode())
        if self.metric == "explicit":
            h.update(np.ascontiguousarray(self.weights).tobytes())
        else:
            h.update(np.ascontiguousarray(self.coords).tobytes())
        return h.hexdigest()[:24]


def _validate_matrix(w: np.ndarray) -> None:
    if w.ndim != 2 or w.shape[0] != w.shape[1]:
        raise ValueError(f"weights: expected a square (n, n) matrix, got shape {w.shape}")
    if not np.all(np.isfinite(w)):
        i, j = np.argwhere(~np.isfinite(w))[0]
        raise ValueError(f"weights: entry ({i}, {j}) is {w[i, j]}, not finite")
    if np.any(w < 0):
        i, j = np.argwhere(w < 0)[0]
        raise ValueError(f"weights: entry ({i}, {j}) is negative ({w[i, j]})")
    asym = np.abs(w - w.T)
    if np.any(asym > 1e-9 * np.maximum(1.0, np.abs(w))):
        i, j = np.argwhere(asym > 1e-9 * np.maximum(1.0, np.abs(w)))[0]
        raise ValueError(f"weights: matrix is asymmetric at ({i}, {j}): {w[i, j]} vs {w[j, i]}")
    if np.any(np.diag(w) != 0):
        i = int(np.argmax(np.diag(w) != 0))
        raise ValueError(f"weights: diagonal entry ({i}, {i}) is {w[i, i]}, expected 0")
