"""Reader of capacitated VRP files with time windows in LKH-3's TSPLIB-style format.

The Solomon and Gehring–Homberger instances as LKH-3 distributes them (``TYPE : CVRPTW``):
the fleet's size ``VEHICLES`` and ``CAPACITY``, one ``SERVICE_TIME`` for every customer (or a
``SERVICE_TIME_SECTION``), ``NODE_COORD_SECTION``, ``DEMAND_SECTION``, ``TIME_WINDOW_SECTION``
and the depot (``DEPOT_SECTION``; node 1 without one). Distances as LKH-3 defines them with its
``SCALE`` (default 1): ``EXACT_2D`` the real Euclidean distance times the scale, ``FLOOR_2D``
``⌊scale · d⌋`` and ``EUC_2D`` ``⌊scale · d + 0.5⌋`` (LKH-3's ``Distance_FLOOR_2D`` /
``Distance_EUC_2D``); like LKH-3, the windows and the service times are multiplied by the scale
too, so that times and distances stay in one unit (tenths, for the Solomon files' ``SCALE : 10``).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .instance import Instance
from .problem import Problem
from .tsplib import TSPLIBError, _coords, _dimension, _numbers, _read_text, _split

#: The problem types read (a CVRP file has no windows).
VRP_TYPES = ("CVRPTW", "CVRP", "VRPTW")
#: The distance types read, as LKH-3 computes them (before its ``SCALE``).
VRP_WEIGHT_TYPES = ("EXACT_2D", "FLOOR_2D", "EUC_2D")


def _header_number(header: dict, key: str, source: str, default=None, integer: bool = False, lo=0.0):
    """A header field as a number ``>= lo`` (an integer with ``integer``), or ``default``."""
    raw = header.get(key)
    if raw is None:
        if default is None:
            raise TSPLIBError(f"{source}: {key}: missing")
        return default
    try:
        v = float(raw)
    except ValueError:
        v = float("nan")
    if not np.isfinite(v) or v < lo or (integer and v != int(v)):
        what = "an integer" if integer else "a number"
        raise TSPLIBError(f"{source}: {key}: expected {what} >= {lo:g}, got {raw!r}")
    return int(v) if integer else v


def _node_rows(sections: dict, key: str, n: int, cols: int, source: str) -> np.ndarray | None:
    """``(n, cols)`` values of a section of ``id v1 .. v_cols`` rows, in node order (every node
    once), or ``None`` when the file has no such section."""
    if key not in sections:
        return None
    body, line = sections[key]
    vals = _numbers(body, line, key, source)
    if vals.size != (cols + 1) * n:
        raise TSPLIBError(
            f"{source}: {key}: expected {cols + 1} numbers per node (id and {cols}) for DIMENSION {n} "
            f"= {(cols + 1) * n}, got {vals.size}"
        )
    rows = vals.reshape(n, cols + 1)
    ids = rows[:, 0]
    if not (np.all(ids == np.round(ids)) and np.all((ids >= 1) & (ids <= n))):
        k = int(np.argmin((ids == np.round(ids)) & (ids >= 1) & (ids <= n)))
        raise TSPLIBError(f"{source}: {key}: node id {ids[k]:g} is not an integer in [1, {n}]")
    order = ids.astype(np.int64) - 1
    if np.unique(order).size != n:
        dup = int(np.flatnonzero(np.bincount(order, minlength=n) > 1)[0]) + 1
        raise TSPLIBError(f"{source}: {key}: node id {dup} appears more than once")
    out = np.empty((n, cols))
    out[order] = rows[:, 1:]
    if not np.all(np.isfinite(out)):
        k = int(np.argmax(~np.isfinite(out).all(1)))
        raise TSPLIBError(f"{source}: {key}: node {k + 1} has a non-finite value {out[k].tolist()}")
    return out


def _depot(sections: dict, n: int, source: str) -> int:
    """The 0-based depot of a ``DEPOT_SECTION`` (ids ended by ``-1``); node 0 without one."""
    if "DEPOT_SECTION" not in sections:
        return 0
    body, line = sections["DEPOT_SECTION"]
    ids = _numbers(body, line, "DEPOT_SECTION", source, dtype=np.int64).tolist()
    if ids[-1:] == [-1]:
        ids = ids[:-1]
    if len(ids) != 1 or not 1 <= ids[0] <= n:
        raise TSPLIBError(f"{source}: DEPOT_SECTION: expected one depot id in [1, {n}] and -1, got {ids}")
    return int(ids[0]) - 1


def _instance(name: str, xy: np.ndarray, weight_type: str, scale: int, meta: dict) -> Instance:
    """The instance of LKH-3's distances: real ones from the (scaled) coordinates, integer ones
    as an explicit matrix with the file's coordinates to draw with."""
    if weight_type == "EXACT_2D":
        return Instance.from_coords(xy * scale, name=name, **meta)
    d = scale * np.sqrt(((xy[:, None, :] - xy[None, :, :]) ** 2).sum(-1))
    d = np.floor(d) if weight_type == "FLOOR_2D" else np.floor(d + 0.5)
    return Instance.from_matrix(d, name=name, coords=xy, **meta)


def parse_vrptw(text: str, source: str = "<string>", vehicles: int | None = None) -> Problem:
    """A :class:`~sine_jax.Problem` from the text of an LKH-3 CVRPTW file (see the module).

    Args:
      text: the file's text.
      source: its name, in messages.
      vehicles: the team size (default: the file's ``VEHICLES``).
    Returns:
      the problem: ``VEHICLES`` robots from the depot, every customer a target, with the
      file's ``service``, ``windows`` (the depot's: the horizon), ``demands`` and
      ``capacity``, all in LKH-3's scaled units; ``instance.meta`` holds the header, the
      ``scale`` and the ``source``.
    Raises:
      TSPLIBError: (a ``ValueError``) naming the file and the field at fault; ``ValueError``
        from :class:`~sine_jax.Problem` when the constraints cannot be met.
    """
    header, sections = _split(text, source)
    kind = header.get("TYPE", "").split()[0] if header.get("TYPE") else ""
    if kind not in VRP_TYPES:
        raise TSPLIBError(f"{source}: TYPE: expected one of {VRP_TYPES}, got {header.get('TYPE')!r}")
    n = _dimension(header, source)
    wt = header.get("EDGE_WEIGHT_TYPE", "")
    if wt not in VRP_WEIGHT_TYPES:
        raise TSPLIBError(f"{source}: EDGE_WEIGHT_TYPE: expected one of {VRP_WEIGHT_TYPES}, got {wt!r}")
    if "NODE_COORD_SECTION" not in sections:
        raise TSPLIBError(f"{source}: NODE_COORD_SECTION: missing")
    scale = max(1, _header_number(header, "SCALE", source, default=1, integer=True))  # LKH-3: < 1 is 1
    m = vehicles if vehicles is not None else _header_number(header, "VEHICLES", source, integer=True, lo=1)
    xy = _coords(sections, "NODE_COORD_SECTION", n, source)
    depot = _depot(sections, n, source)
    demand = _node_rows(sections, "DEMAND_SECTION", n, 1, source)
    capacity = _header_number(header, "CAPACITY", source, default=-1.0 if demand is None else None, lo=1e-300)
    windows = _node_rows(sections, "TIME_WINDOW_SECTION", n, 2, source)
    service = _node_rows(sections, "SERVICE_TIME_SECTION", n, 1, source)
    flat = _header_number(header, "SERVICE_TIME", source, default=0.0)
    s = (np.full(n, flat) if service is None else service[:, 0]) * scale
    s[depot] = 0.0  # LKH-3: the depot has no service time
    meta = {"source": source, "vrptw": dict(header), "scale": scale}
    inst = _instance(header.get("NAME", Path(source).name) or "vrptw", xy, wt, scale, meta)
    return Problem(
        inst,
        int(m),
        depot,
        service=s if s.any() else None,
        windows=None if windows is None else windows * scale,
        demands=None if demand is None else _node_demands(demand, depot),
        capacity=None if demand is None else capacity,
    )


def load_vrptw(path: str | os.PathLike, vehicles: int | None = None) -> Problem:
    """Read an LKH-3 CVRPTW file (plain or gzip) as a :class:`~sine_jax.Problem`
    (:func:`parse_vrptw`): e.g. ``../shared/vrptw/Solomon_100/C101.100.10.vrptw``."""
    p = Path(path).expanduser()
    if not p.is_file():
        raise FileNotFoundError(f"{os.fspath(path)!r}: no such file")
    return parse_vrptw(_read_text(p), str(p), vehicles)


def _node_demands(demand: np.ndarray, depot: int) -> tuple[float, ...]:
    """Each node's demand (the file's first column; the depot's is 0)."""
    return tuple(np.where(np.arange(demand.shape[0]) == depot, 0.0, demand[:, 0]).tolist())
