"""Seeded instance generators and :func:`resolve_instance` (names → instances).

Generated instances are named by the spec that rebuilds them: ``"uniform-200"`` (seed 0),
``"uniform-200-s3"`` (seed 3), ``"clustered-200-k5-s1"`` (5 clusters, seed 1),
``"geographic-50"``. :func:`resolve_instance` maps such names back to the generators and any
other name or path to :func:`sine_jax.load_tsplib` (``.csv`` files to the CSV readers).
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable

import numpy as np

from .csv import FORMATS, read_csv
from .instance import Instance
from .tsplib import load_tsplib

_SPEC = re.compile(r"^(uniform|clustered|geographic)-(\d+)((?:-[a-z]\d+)*)$")
_OPTION_NAMES = {"s": "seed", "k": "n_clusters"}


def _name(kind: str, n: int, seed: int, **opts) -> str:
    parts = [f"{kind}-{n}"]
    parts += [f"-{k}{v}" for k, v in opts.items() if v is not None]
    if seed:
        parts.append(f"-s{seed}")
    return "".join(parts)


def _check_n_seed(n, seed) -> tuple[int, int]:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n: must be a positive integer, got {n!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed: must be a non-negative integer, got {seed!r}")
    return int(n), int(seed)


def uniform(
    n: int, seed: int = 0, scale: float = 1000.0, metric: str = "euclidean", rounding: str = "exact"
) -> Instance:
    """``n`` points uniform in the square ``[0, scale]²``.

    Args:
      n: number of nodes.
      seed: generator seed (``numpy.random.default_rng``).
      scale: side of the square.
      metric, rounding: as in :meth:`Instance.from_coords`.
    Returns:
      an :class:`Instance` named ``"uniform-{n}"`` (``"-s{seed}"`` appended for seed ≠ 0).
    """
    n, seed = _check_n_seed(n, seed)
    if not np.isfinite(scale) or scale <= 0:
        raise ValueError(f"scale: must be a positive number, got {scale!r}")
    xy = np.random.default_rng(seed).uniform(0.0, scale, size=(n, 2))
    return Instance.from_coords(
        xy,
        metric=metric,
        name=_name("uniform", n, seed),
        rounding=rounding,
        generator="uniform",
        seed=seed,
        scale=float(scale),
    )


def default_clusters(n: int) -> int:
    """Default cluster count of :func:`clustered`: about ``√n / 2``, at least 2 (at most n)."""
    return max(1, min(n, max(2, round(np.sqrt(n) / 2))))


def clustered(
    n: int,
    n_clusters: int | None = None,
    seed: int = 0,
    scale: float = 1000.0,
    spread: float = 0.05,
    metric: str = "euclidean",
    rounding: str = "exact",
) -> Instance:
    """``n`` points in Gaussian clusters.

    Cluster centres are uniform in ``[0.1·scale, 0.9·scale]²``; every point picks a cluster
    uniformly at random (each cluster gets at least one point) and is drawn from an isotropic
    Gaussian of standard deviation ``spread·scale`` around its centre.

    Args:
      n: number of nodes.
      n_clusters: number of clusters (default :func:`default_clusters`).
      seed: generator seed.
      scale: side of the square holding the centres.
      spread: cluster standard deviation as a fraction of ``scale``.
      metric, rounding: as in :meth:`Instance.from_coords`.
    Returns:
      an :class:`Instance` named ``"clustered-{n}"`` (``-k{n_clusters}`` when given,
      ``-s{seed}`` for seed ≠ 0); the cluster of each node in ``meta["labels"]``.
    """
    n, seed = _check_n_seed(n, seed)
    given = n_clusters is not None
    k = default_clusters(n) if n_clusters is None else n_clusters
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 1 <= k <= n:
        raise ValueError(f"n_clusters: must be an integer in [1, n={n}], got {n_clusters!r}")
    if not np.isfinite(scale) or scale <= 0:
        raise ValueError(f"scale: must be a positive number, got {scale!r}")
    if not np.isfinite(spread) or spread < 0:
        raise ValueError(f"spread: must be >= 0, got {spread!r}")
    k = int(k)
    rng = np.random.default_rng(seed)
    centres = rng.uniform(0.1 * scale, 0.9 * scale, size=(k, 2))
    labels = np.concatenate([np.arange(k), rng.integers(0, k, size=n - k)])
    rng.shuffle(labels)
    xy = centres[labels] + rng.normal(0.0, spread * scale, size=(n, 2))
    return Instance.from_coords(
        xy,
        metric=metric,
        name=_name("clustered", n, seed, k=k if given else None),
        rounding=rounding,
        generator="clustered",
        seed=seed,
        n_clusters=k,
        scale=float(scale),
        spread=float(spread),
        labels=labels,
        centres=centres,
    )


def geographic(
    n: int,
    seed: int = 0,
    lat: tuple[float, float] = (-80.0, -65.0),
    lon: tuple[float, float] = (-180.0, 180.0),
) -> Instance:
    """``n`` points uniform on the sphere within a latitude/longitude box; haversine metres.

    The default box is a band of Antarctica (the paper's field scenario). Points are uniform
    in area (``sin(lat)`` uniform), not in degrees.
    """
    n, seed = _check_n_seed(n, seed)
    (la0, la1), (lo0, lo1) = lat, lon
    if not -90 <= la0 < la1 <= 90 or not -180 <= lo0 < lo1 <= 180:
        raise ValueError(
            f"lat/lon: need -90 <= lat0 < lat1 <= 90 and -180 <= lon0 < lon1 <= 180, got {lat}, {lon}"
        )
    rng = np.random.default_rng(seed)
    s = rng.uniform(np.sin(np.radians(la0)), np.sin(np.radians(la1)), size=n)
    ll = np.stack([np.degrees(np.arcsin(s)), rng.uniform(lo0, lo1, size=n)], axis=1)
    return Instance.from_latlon(ll, name=_name("geographic", n, seed), generator="geographic", seed=seed)


GENERATORS: dict[str, Callable[..., Instance]] = {
    "uniform": uniform,
    "clustered": clustered,
    "geographic": geographic,
}


def parse_spec(spec: str) -> tuple[str, dict] | None:
    """``"clustered-200-k5-s3"`` → ``("clustered", {"n": 200, "n_clusters": 5, "seed": 3})``;
    ``None`` when ``spec`` is not a generator name."""
    mt = _SPEC.match(spec)
    if mt is None:
        return None
    kind, n, rest = mt.group(1), int(mt.group(2)), mt.group(3)
    kwargs: dict = {"n": n}
    for opt in filter(None, rest.split("-")):
        key = _OPTION_NAMES.get(opt[0])
        if key is None or (key == "n_clusters" and kind != "clustered") or key in kwargs:
            raise ValueError(f"instance: bad option {opt!r} in generator name {spec!r}")
        kwargs[key] = int(opt[1:])
    return kind, kwargs


def resolve_instance(
    spec, rounding: str = "exact", format: str = "auto", ignore_columns: bool = False
) -> Instance:
    """An :class:`Instance` from an instance, a generator name, a CSV path or a TSPLIB name/path.

    Args:
      spec: an :class:`Instance` (returned unchanged); ``"uniform-N[-sS]"``,
        ``"clustered-N[-kK][-sS]"``, ``"geographic-N[-sS]"``; a ``.csv`` path (see
        :func:`sine_jax.problem.csv.read_csv`); anything else goes to
        :func:`sine_jax.load_tsplib`.
      rounding: distance rounding for TSPLIB files and planar generators.
      format: how a ``.csv`` file is read: ``"auto"`` (default), ``"xy"``, ``"latlon"`` or
        ``"matrix"`` (see :func:`~sine_jax.problem.csv.read_csv`); any other than ``"auto"``
        for a spec that is not a ``.csv`` path is an error.
      ignore_columns: let a ``.csv`` file have columns the reader does not use.
    Returns:
      the instance, with ``meta["source"]``: the file's absolute path, or the name as given.
    """
    if format not in FORMATS:
        raise ValueError(f"format: must be one of {FORMATS}, got {format!r}")
    is_csv = isinstance(spec, (str, os.PathLike)) and os.fspath(spec).lower().endswith(".csv")
    if format != "auto" and not is_csv:
        raise ValueError(f"format: {format!r} applies to .csv files only, not to {spec!r}")
    if isinstance(spec, Instance):
        return spec
    if not isinstance(spec, (str, os.PathLike)):
        raise ValueError(f"instance: expected an Instance, a name or a path, got {type(spec).__name__}")
    s = os.fspath(spec)
    parsed = parse_spec(s) if isinstance(spec, str) else None
    if parsed is not None:
        kind, kwargs = parsed
        if kind != "geographic":
            kwargs["rounding"] = rounding
        inst = GENERATORS[kind](**kwargs)
    elif is_csv:
        inst = read_csv(s, format=format, ignore_columns=ignore_columns)
    else:
        inst = load_tsplib(s, rounding=rounding)
    # Where it came from, so that a saved solution can find it again (``sine-jax evaluate``):
    # a file as its absolute path, a generator or TSPLIB name as given.
    source = os.path.abspath(s) if os.path.isfile(s) else s
    return inst.replace(meta={**inst.meta, "source": source})
