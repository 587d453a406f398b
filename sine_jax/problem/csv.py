"""CSV instance readers: planar coordinates, latitude / longitude, a distance matrix."""

from __future__ import annotations

import csv
import io
import os
from pathlib import Path
from typing import Any

import numpy as np

from .instance import Instance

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
                f"{p}: line {i + 1 + (header is not None)}: matrix row has {len(row)} values, "
                f"expected {n} (square)"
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
