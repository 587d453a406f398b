"""Solution writers/readers (JSON, TSPLIB tours per robot) and CSV instance readers.

The JSON solution format (``"format": "sine_jax.solution/1"``) holds 0-based routes as the
package uses them (depots excluded), the scores of :func:`sine_jax.objectives.evaluate`, and
whatever run information the caller passes (parameters, seed, algorithm, runtime, ...).
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .instance import Instance
from .problem import Problem, as_routes

SOLUTION_FORMAT = "sine_jax.solution/1"


# ----------------------------------------------------------------------------- JSON
def _jsonable(x: Any) -> Any:
    """numpy / tuples / non-finite floats → plain JSON values (NaN and ±inf become ``None``)."""
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        f = float(x)
        return f if math.isfinite(f) else None
    if x is None or isinstance(x, str):
        return x
    if isinstance(x, os.PathLike):
        return os.fspath(x)
    if hasattr(x, "_asdict"):  # NamedTuple (e.g. a Params pytree)
        return _jsonable(x._asdict())
    try:
        return _jsonable(np.asarray(x).tolist())  # jax arrays and other array-likes
    except Exception:  # noqa: BLE001 - last resort, keep the file writable
        return repr(x)


def solution_dict(
    problem: Problem,
    routes: Sequence,
    lam: float = 1.0,
    mu: float = 0.0,
    parameters: dict | None = None,
    seed: int | None = None,
    **info,
) -> dict:
    """The JSON-ready record of a solution (validated and scored by ``sine_jax.evaluate``)."""
    from ..objectives import evaluate  # lazy: objectives sits below problem/ in the layers

    ev = evaluate(problem, routes, lam=lam, mu=mu)
    rs = as_routes(routes)
    inst = problem.instance
    out = {
        "format": SOLUTION_FORMAT,
        "instance": {
            "name": inst.name,
            "n": inst.n,
            "metric": inst.metric,
            "rounding": inst.rounding,
            "hash": inst.content_hash(),
        },
        "n_robots": problem.n_robots,
        "mode": problem.mode,
        "depots": problem.depots,
        "min_targets": problem.min_targets,
        "max_targets": problem.max_targets,
        "routes": [r.tolist() for r in rs],
        "lengths": ev.lengths.tolist(),
        "total": ev.total,
        "max": ev.max,
        "objective": ev.objective,
        "overlap": ev.overlap,
        "lam": ev.lam,
        "mu": ev.mu,
        "parameters": dict(parameters) if parameters is not None else {},
        "seed": seed,
    }
    clash = set(info) & set(out)
    if clash:
        raise ValueError(f"info: keys {sorted(clash)} are reserved by the solution format")
    out.update(info)
    return _jsonable(out)


def write_solution_json(
    path: str | os.PathLike,
    problem: Problem,
    routes: Sequence,
    lam: float = 1.0,
    mu: float = 0.0,
    parameters: dict | None = None,
    seed: int | None = None,
    **info,
) -> dict:
    """Write a solution as JSON: routes, lengths, total, max, objective, overlap, parameters, seed.

    Args:
      path: output file (parent folders are created).
      problem: the problem the routes solve.
      routes: ``m`` 0-based target arrays (depots excluded), validated before writing.
      lam, mu: the objective's weights (the file records ``J(λ, μ)``).
      parameters: algorithm parameters to record.
      seed: the run's seed.
      **info: more JSON-able fields (``algorithm``, ``runtime``, ``history`` ...).
    Returns:
      the dictionary written.
    Raises:
      ValueError: the routes are infeasible, or ``info`` reuses a reserved key.
    """
    rec = solution_dict(problem, routes, lam=lam, mu=mu, parameters=parameters, seed=seed, **info)
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(json.dumps(rec, indent=1, allow_nan=False) + "\n")
    return rec


def read_solution_json(path: str | os.PathLike, problem: Problem | None = None) -> dict:
    """Read a file of :func:`write_solution_json`.

    Args:
      path: the JSON file.
      problem: when given, the routes are validated against it and the instance's size and
        geometry hash must match the file's.
    Returns:
      the record, with ``routes`` as a list of int64 arrays and ``lengths`` as a float array.
    Raises:
      ValueError: not a solution file, or it does not match ``problem``.
    """
    p = Path(path)
    try:
        rec = json.loads(p.read_text())
    except json.JSONDecodeError as e:
        raise ValueError(f"{p}: not valid JSON ({e})") from None
    if not isinstance(rec, dict) or rec.get("format") != SOLUTION_FORMAT:
        got = rec.get("format") if isinstance(rec, dict) else type(rec).__name__
        raise ValueError(f"{p}: format: expected {SOLUTION_FORMAT!r}, got {got!r}")
    if not isinstance(rec.get("routes"), list):
        raise ValueError(f"{p}: routes: expected a list of routes, got {rec.get('routes')!r}")
    rec["routes"] = as_routes(rec["routes"])
    rec["lengths"] = np.asarray(rec.get("lengths", []), dtype=np.float64)
    if problem is not None:
        inst = rec.get("instance", {})
        if inst.get("n") != problem.n:
            raise ValueError(f"{p}: instance.n: file has {inst.get('n')} nodes, the problem {problem.n}")
        h = problem.instance.content_hash()
        if inst.get("hash") not in (None, h):
            raise ValueError(f"{p}: instance.hash: {inst.get('hash')!r} does not match the problem's {h!r}")
        from ..objectives import validate

        validate(problem, rec["routes"])
    return rec


# ----------------------------------------------------------------------------- TSPLIB tours
def write_tours(
    directory: str | os.PathLike, problem: Problem, routes: Sequence, prefix: str | None = None
) -> list[Path]:
    """Write one TSPLIB ``TOUR`` file per robot: ``{prefix}.robot{k}.tour``.

    Each file lists 1-based node ids, the robot's depot first when there is one, ends with
    ``-1`` and ``EOF``. ``DIMENSION`` is the instance's node count, as in TSPLIB tour files
    (the tour itself visits only that robot's nodes; the ``COMMENT`` gives its size and length).
    :func:`sine_jax.load_tour` reads them back (0-based, depot first).

    Args:
      directory: output folder (created).
      problem: the problem (gives the depots).
      routes: ``m`` 0-based target arrays (validated).
      prefix: file-name prefix; defaults to the instance name.
    Returns:
      the ``m`` paths written, in robot order.
    """
    from ..objectives import evaluate

    ev = evaluate(problem, routes)
    rs = as_routes(routes)
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    prefix = prefix or problem.instance.name
    dep = problem.robot_depots
    paths = []
    for k, r in enumerate(rs):
        nodes = r if dep is None else np.concatenate([[dep[k]], r])
        name = f"{prefix}.robot{k}"
        lines = [
            f"NAME : {name}.tour",
            f"COMMENT : robot {k} of {problem.n_robots} on {problem.instance.name}, "
            f"{nodes.size} nodes, length {ev.lengths[k]:.17g}",
            "TYPE : TOUR",
            f"DIMENSION : {problem.n}",
            "TOUR_SECTION",
            *(str(int(v) + 1) for v in nodes),
            "-1",
            "EOF",
        ]
        p = d / f"{name}.tour"
        p.write_text("\n".join(lines) + "\n")
        paths.append(p)
    return paths


# ----------------------------------------------------------------------------- CSV
_LABEL_COLUMNS = ("id", "name", "label", "node", "index", "city", "")


def _is_number(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def _csv_rows(path: Path) -> list[list[str]]:
    text = path.read_text()
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise ValueError(f"{path}: file: no data rows")
    sample = "\n".join(lines[:20])
    try:
        dialect = csv.Sniffer().sniff(sample, delimiters=",;\t")
        delim = dialect.delimiter
    except csv.Error:
        delim = "," if "," in sample else None  # None: whitespace-separated
    if delim is None:
        return [ln.split() for ln in lines]
    return [[c.strip() for c in row] for row in csv.reader(io.StringIO("\n".join(lines)), delimiter=delim)]


def _table(path: Path, rows: list[list[str]]) -> tuple[list[str] | None, list[list[str]]]:
    """Split off a header row (one with a non-numeric, non-empty cell) and check the widths."""
    header = None
    if any(c and not _is_number(c) for c in rows[0]):
        header, rows = [c.strip().lower() for c in rows[0]], rows[1:]
    if not rows:
        raise ValueError(f"{path}: file: a header but no data rows")
    width = len(header) if header is not None else len(rows[0])
    for i, row in enumerate(rows):
        if len(row) != width:
            line = i + 1 + (header is not None)
            raise ValueError(f"{path}: line {line}: expected {width} columns, got {len(row)}: {row}")
    return header, rows


def _pick(path: Path, header, rows, names: tuple[tuple[str, ...], tuple[str, ...]], what: str):
    """Column indices of the two value columns and of an optional label column."""
    width = len(rows[0])
    if header is not None:
        idx = []
        for options in names:
            hit = [j for j, h in enumerate(header) if h in options]
            idx.append(hit[0] if hit else None)
        if None not in idx:
            lab = [j for j, h in enumerate(header) if h in _LABEL_COLUMNS and j not in idx]
            return idx[0], idx[1], (lab[0] if lab else None)
        value_cols = [j for j, h in enumerate(header) if h not in _LABEL_COLUMNS]
        if len(value_cols) == 2:
            lab = [j for j in range(width) if j not in value_cols]
            return value_cols[0], value_cols[1], (lab[0] if lab else None)
        raise ValueError(
            f"{path}: header: expected columns {names[0][0]!r} and {names[1][0]!r} ({what}), got {header}"
        )
    if width == 2:
        return 0, 1, None
    if width == 3:
        return 1, 2, 0
    raise ValueError(f"{path}: columns: expected 2 ({what}) or 3 (label, {what}) columns, got {width}")


def _column(path: Path, rows, j: int, header, offset: int) -> np.ndarray:
    out = np.empty(len(rows))
    for i, row in enumerate(rows):
        try:
            out[i] = float(row[j])
        except ValueError:
            col = header[j] if header is not None else f"column {j + 1}"
            raise ValueError(f"{path}: line {i + 1 + offset}: {col}: non-numeric value {row[j]!r}") from None
    return out


def _read_pairs(path, names, what):
    p = Path(path)
    header, rows = _table(p, _csv_rows(p))
    a, b, lab = _pick(p, header, rows, names, what)
    off = header is not None
    xy = np.stack([_column(p, rows, a, header, off), _column(p, rows, b, header, off)], axis=1)
    labels = [row[lab] for row in rows] if lab is not None else None
    return p, xy, labels


def read_csv_coords(
    path: str | os.PathLike, metric: str = "euclidean", name: str | None = None, rounding: str = "exact"
) -> Instance:
    """Instance from a CSV of planar coordinates.

    Columns ``x, y`` — with an optional header and an optional label column (``id``/``name``/
    ``label``...; headerless files with three columns take the first as labels). Commas,
    semicolons, tabs or whitespace separate the fields; ``#`` lines are comments.

    Args:
      path: the CSV file.
      metric: a coordinate metric of :class:`Instance` (``euclidean`` by default).
      name: instance name (default: the file stem).
      rounding: ``"exact"`` or ``"tsplib"``.
    Returns:
      an :class:`Instance`; labels, if any, in ``meta["labels"]``.
    """
    p, xy, labels = _read_pairs(path, (("x",), ("y",)), "x, y")
    meta = {"source": str(p)}
    if labels is not None:
        meta["labels"] = labels
    return Instance.from_coords(xy, metric=metric, name=name or p.stem, rounding=rounding, **meta)


def read_csv_latlon(path: str | os.PathLike, name: str | None = None) -> Instance:
    """Instance from a CSV of (latitude, longitude) in degrees; haversine distances in metres.

    Header names ``lat``/``latitude`` and ``lon``/``lng``/``long``/``longitude``; headerless
    files are ``lat, lon`` (or ``label, lat, lon``).
    """
    p, ll, labels = _read_pairs(path, (("lat", "latitude"), ("lon", "lng", "long", "longitude")), "lat, lon")
    meta = {"source": str(p)}
    if labels is not None:
        meta["labels"] = labels
    return Instance.from_latlon(ll, name=name or p.stem, **meta)


def read_csv_matrix(path: str | os.PathLike, name: str | None = None) -> Instance:
    """Instance from a CSV distance matrix (square, symmetric, non-negative, zero diagonal).

    An optional header row and an optional first column of labels are recognised (a row or
    column with non-numeric cells).
    """
    p = Path(path)
    rows = _csv_rows(p)
    header = None
    if any(c and not _is_number(c) for c in rows[0]) or (rows[0] and rows[0][0] == ""):
        header, rows = rows[0], rows[1:]
    labels = None
    if rows and any(row and not _is_number(row[0]) for row in rows):
        labels = [row[0] for row in rows]
        rows = [row[1:] for row in rows]
    n = len(rows)
    for i, row in enumerate(rows):
        if len(row) != n:
            raise ValueError(
                f"{p}: line {i + 1 + (header is not None)}: matrix row has {len(row)} values, expected {n} (square)"
            )
    w = np.empty((n, n))
    for i, row in enumerate(rows):
        for j, c in enumerate(row):
            try:
                w[i, j] = float(c)
            except ValueError:
                raise ValueError(
                    f"{p}: line {i + 1 + (header is not None)}: non-numeric value {c!r}"
                ) from None
    meta: dict[str, Any] = {"source": str(p)}
    if labels is None and header is not None and len(header) in (n, n + 1):
        labels = header[-n:]
    if labels is not None:
        meta["labels"] = labels
    return Instance.from_matrix(w, name=name or p.stem, **meta)


def read_csv(path: str | os.PathLike, name: str | None = None) -> Instance:
    """A CSV instance: lat/lon when the header names a latitude column, else planar x, y."""
    p = Path(path)
    rows = _csv_rows(p)
    head = [c.strip().lower() for c in rows[0]]
    if "lat" in head or "latitude" in head:
        return read_csv_latlon(p, name=name)
    return read_csv_coords(p, name=name)
