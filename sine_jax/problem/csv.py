"""CSV instance readers: planar coordinates, latitude / longitude, a distance matrix.

Every reader takes UTF-8 text (a leading byte-order mark is dropped), LF, CRLF or CR line ends,
``#`` comment lines and blank lines, and fields separated by commas, semicolons, tabs or
whitespace. Bad input — undecodable bytes, a ragged or non-numeric row, a column no reader uses,
a matrix that is not a distance matrix — is a ``ValueError`` naming the file and the line (or
the header field) at fault; line numbers count every line of the file.
"""

from __future__ import annotations

import csv
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .instance import Instance, length_unit

#: Values of ``format`` in :func:`read_csv`.
FORMATS = ("auto", "xy", "latlon", "matrix")

_LABEL_COLUMNS = ("id", "name", "label", "node", "index", "city", "")
_XY_NAMES = (("x",), ("y",))
_LATLON_NAMES = (("lat", "latitude"), ("lon", "lng", "long", "longitude"))
_DELIMITERS = (",", ";", "\t")
_UTF8_BOM = b"\xef\xbb\xbf"
# the same tolerance as Instance's own symmetry check
_SYM_RTOL = 1e-9


def _is_number(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


@dataclass
class _Table:
    """A parsed CSV: an optional header row and the data rows, each with its 1-based file line."""

    path: Path
    header: list[str] | None  # stripped, lower-case
    raw_header: list[str] | None  # stripped, as written (matrix labels)
    header_line: int
    rows: list[list[str]]
    lines: list[int]

    def fail(self, where: str, what: str) -> ValueError:
        return ValueError(f"{self.path}: {where}: {what}")


def _text(p: Path) -> str:
    data = p.read_bytes()
    if data[:2] in (b"\xff\xfe", b"\xfe\xff"):
        raise ValueError(f"{p}: file: UTF-16 text (byte-order mark); save it as UTF-8")
    data = data.removeprefix(_UTF8_BOM).replace(b"\r\n", b"\n").replace(b"\r", b"\n")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        line = data.count(b"\n", 0, e.start) + 1
        raise ValueError(
            f"{p}: line {line}: not UTF-8 text (byte 0x{data[e.start]:02x}); save the file as UTF-8"
        ) from None


def _delimiter(lines: list[str]) -> str | None:
    """The first of ``, ; tab`` on the first line (or, when it has none, on the next ones) that
    splits every line into as many fields; else the first of them there (the width check then
    names the ragged line); else ``None`` (whitespace-separated)."""
    cands = [d for d in _DELIMITERS if d in lines[0]]
    cands = cands or [d for d in _DELIMITERS if any(d in ln for ln in lines[:20])]  # a 1-cell header
    for d in cands:
        try:
            widths = {len(r) for r in csv.reader(lines, delimiter=d)}
        except csv.Error:
            continue
        if len(widths) == 1:
            return d
    return cands[0] if cands else None


def _load(p: Path) -> tuple[list[list[str]], list[int]]:
    kept = [
        (k + 1, ln)
        for k, ln in enumerate(_text(p).split("\n"))
        if ln.strip() and not ln.lstrip().startswith("#")
    ]
    if not kept:
        raise ValueError(f"{p}: file: no data rows")
    numbers = [k for k, _ in kept]
    lines = [ln for _, ln in kept]
    delim = _delimiter(lines)
    if delim is None:
        return [ln.split() for ln in lines], numbers
    rows = []
    for k, ln in kept:
        try:
            cells = next(csv.reader([ln], delimiter=delim))
        except csv.Error as e:
            raise ValueError(f"{p}: line {k}: {e}") from None
        rows.append([c.strip() for c in cells])
    return rows, numbers


def _has_header(rows: list[list[str]]) -> bool:
    """A first row of names only above a row with a number, or with a name (a non-numeric cell)
    over a number of the next row; or a matrix header with an empty corner cell (``,1,2,3``)."""
    r0 = rows[0]
    if not any(c and not _is_number(c) for c in r0):
        return (
            len(rows) > 1
            and len(r0) > 1
            and r0[0] == ""
            and all(r0[1:])
            and bool(rows[1])
            and rows[1][0] != ""
        )
    if len(rows) == 1:  # a lone row is a header only when it holds no number ("a,0,0" is data)
        return not any(_is_number(c) for c in r0)
    r1 = rows[1]
    if not any(_is_number(c) for c in r0) and any(_is_number(c) for c in r1):
        return True  # names over numbers, even when shifted by a label column ("a,b" over "a,0,1")
    return any(c and not _is_number(c) and j < len(r1) and _is_number(r1[j]) for j, c in enumerate(r0))


def _table(path: str | os.PathLike) -> _Table:
    p = Path(path)
    rows, lines = _load(p)
    header = raw = None
    header_line = 0
    if _has_header(rows):
        raw, header_line = rows[0], lines[0]
        header = [c.lower() for c in raw]
        rows, lines = rows[1:], lines[1:]
    if not rows:
        raise ValueError(f"{p}: file: a header but no data rows")
    return _Table(p, header, raw, header_line, rows, lines)


def _instance(p: Path, build, *args, **kwargs) -> Instance:
    """``build(*args, **kwargs)``; the Instance's own validation errors re-raised naming the file."""
    try:
        return build(*args, **kwargs)
    except ValueError as e:
        raise ValueError(f"{p}: {e}") from None


# ----------------------------------------------------------------------------- x, y and lat, lon
def _check_width(t: _Table) -> int:
    width = len(t.header) if t.header is not None else len(t.rows[0])
    for row, line in zip(t.rows, t.lines):
        if len(row) != width:
            shown = repr(row) if len(repr(row)) <= 80 else repr(row)[:77] + "..."
            raise t.fail(f"line {line}", f"expected {width} columns, got {len(row)}: {shown}")
    return width


def _pick(t: _Table, names, what: str, ignore_columns: bool) -> tuple[int, int, int | None]:
    """Column indices of the two value columns and of an optional label column."""
    width = _check_width(t)
    header = t.header
    if header is None:
        if width == 2:
            return 0, 1, None
        if width == 3:
            return 1, 2, 0
        raise t.fail("columns", f"expected 2 ({what}) or 3 (label, {what}) columns, got {width}")
    ia, ib = (next((j for j, h in enumerate(header) if h in options), None) for options in names)
    if ia is not None and ib is not None:
        a, b = ia, ib
        rest = [j for j in range(width) if j not in (a, b)]
        lab = next((j for j in rest if header[j] in _LABEL_COLUMNS), None)
        if lab is None:  # else a column of text (station names...) holds the labels
            lab = next((j for j in rest if any(not _is_number(row[j]) for row in t.rows)), None)
    else:
        for c in t.raw_header or ():
            if _is_number(c):
                raise t.fail(
                    f"line {t.header_line}",
                    f"header: {c!r} is a number, not a column name (is this line data with a "
                    f"non-numeric value?); expected columns {names[0][0]!r} and {names[1][0]!r}",
                )
        value_cols = [j for j, h in enumerate(header) if h not in _LABEL_COLUMNS]
        if len(value_cols) != 2:
            raise t.fail(
                "header", f"expected columns {names[0][0]!r} and {names[1][0]!r} ({what}), got {header}"
            )
        a, b = value_cols
        if ib == a or ia == b:  # the one recognised name keeps its meaning
            a, b = b, a
        lab = next((j for j in range(width) if j not in value_cols), None)
    unused = [header[j] for j in range(width) if j not in (a, b, lab)]
    if unused and not ignore_columns:
        used = f"{header[a]!r}, {header[b]!r}" + (
            f" and the label column {header[lab]!r}" if lab is not None else ""
        )
        raise t.fail(
            "header",
            f"column{'s' if len(unused) > 1 else ''} {', '.join(map(repr, unused))} not used (only "
            f"{used} are read); remove {'them' if len(unused) > 1 else 'it'} or pass ignore_columns=True "
            "(--ignore-columns)",
        )
    return a, b, lab


def _column(t: _Table, j: int) -> np.ndarray:
    col = t.header[j] if t.header is not None else f"column {j + 1}"
    out = np.empty(len(t.rows))
    for i, (row, line) in enumerate(zip(t.rows, t.lines)):
        try:
            out[i] = float(row[j])
        except ValueError:
            raise t.fail(f"line {line}", f"{col}: non-numeric value {row[j][:40]!r}") from None
        if not np.isfinite(out[i]):
            raise t.fail(f"line {line}", f"{col}: non-finite value {row[j]!r}")
    return out


def _pairs(t: _Table, names, what: str, ignore_columns: bool):
    a, b, lab = _pick(t, names, what, ignore_columns)
    va, vb = _column(t, a), _column(t, b)
    labels = [row[lab] for row in t.rows] if lab is not None else None
    return np.stack([va, vb], axis=1), labels, (a, b)


def _coords_instance(t: _Table, metric, name, rounding, ignore_columns) -> Instance:
    xy, labels, _ = _pairs(t, _XY_NAMES, "x, y", ignore_columns)
    meta: dict[str, Any] = {"source": str(t.path)}
    if labels is not None:
        meta["labels"] = labels
    return _instance(
        t.path, Instance.from_coords, xy, metric=metric, name=name or t.path.stem, rounding=rounding, **meta
    )


def _latlon_instance(t: _Table, name, ignore_columns) -> Instance:
    ll, labels, (a, b) = _pairs(t, _LATLON_NAMES, "lat, lon", ignore_columns)
    for k, (lim, what, j) in enumerate(((90, "latitude", a), (180, "longitude", b))):
        bad = np.abs(ll[:, k]) > lim
        if bad.any():
            i = int(np.argmax(bad))
            col = t.header[j] if t.header is not None else f"column {j + 1}"
            raise t.fail(
                f"line {t.lines[i]}", f"{col}: {what} of node {i} is {ll[i, k]:g}, outside [-{lim}, {lim}]"
            )
    meta: dict[str, Any] = {"source": str(t.path)}
    if labels is not None:
        meta["labels"] = labels
    return _instance(t.path, Instance.from_latlon, ll, name=name or t.path.stem, **meta)


def read_csv_coords(
    path: str | os.PathLike,
    metric: str = "euclidean",
    name: str | None = None,
    rounding: str = "exact",
    ignore_columns: bool = False,
) -> Instance:
    """Instance from a CSV of planar coordinates.

    Columns ``x, y`` — with an optional header and an optional label column (``id``/``name``/
    ``label``...; headerless files with three columns take the first as labels).

    Args:
      path: the CSV file.
      metric: a coordinate metric of :class:`Instance` (``euclidean`` by default).
      name: instance name (default: the file stem).
      rounding: ``"exact"`` or ``"tsplib"``.
      ignore_columns: read files with further columns (``demand``...); by default they are an
        error naming them.
    Returns:
      an :class:`Instance`; labels, if any, in ``meta["labels"]``.
    Raises:
      ValueError: naming the file and the line or header field at fault.
    """
    return _coords_instance(_table(path), metric, name, rounding, ignore_columns)


def read_csv_latlon(
    path: str | os.PathLike, name: str | None = None, ignore_columns: bool = False
) -> Instance:
    """Instance from a CSV of (latitude, longitude) in degrees; haversine distances in metres.

    Header names ``lat``/``latitude`` and ``lon``/``lng``/``long``/``longitude``; headerless
    files are ``lat, lon`` (or ``label, lat, lon``). Further columns are an error naming them
    unless ``ignore_columns``.
    """
    return _latlon_instance(_table(path), name, ignore_columns)


# ----------------------------------------------------------------------------- matrix
def _matrix_label_column(t: _Table) -> bool:
    n, width = len(t.rows), len(t.rows[0])
    if width != n + 1:
        return False
    if any(row and not _is_number(row[0]) for row in t.rows):
        return True
    # numeric row labels under a header that names them (",1,2,3" or "node,1,2,3")
    return t.header is not None and len(t.header) == n + 1 and t.header[0] in _LABEL_COLUMNS


def _is_square(t: _Table) -> bool:
    """n rows of n numbers (after an optional label column), under no header or one of n names."""
    n = len(t.rows)
    if any(len(row) != len(t.rows[0]) for row in t.rows):
        return False
    lab = _matrix_label_column(t)
    if len(t.rows[0]) - lab != n:
        return False
    if t.header is not None:
        if len(t.header) not in (n, n + 1):
            return False
        names = t.header[-n:]
        if len({_is_number(c) for c in names}) > 1:  # "0,abc": a data line with a typo, not names
            return False
    return all(_is_number(c) for row in t.rows for c in row[lab:])


def _matrix_values(t: _Table, lab: int, fail) -> np.ndarray:
    """The table's ``(n, n)`` distances after its ``lab`` label columns: square, numeric, finite,
    non-negative, with a zero diagonal (``fail(line, what)``: the error naming the line)."""
    n = len(t.rows)
    for row, line in zip(t.rows, t.lines):
        if len(row) - lab != n:
            raise fail(line, f"matrix row has {len(row) - lab} values, expected {n} (square)")
    w = np.empty((n, n))
    for i, (row, line) in enumerate(zip(t.rows, t.lines)):
        for j, c in enumerate(row[lab:]):
            try:
                w[i, j] = float(c)
            except ValueError:
                raise fail(line, f"d[{i + 1}][{j + 1}]: non-numeric value {c[:40]!r}") from None
            if not np.isfinite(w[i, j]):
                raise fail(line, f"d[{i + 1}][{j + 1}]: non-finite value {c!r}")
            if w[i, j] < 0:
                raise fail(line, f"d[{i + 1}][{j + 1}] = {c}: a distance cannot be negative")
        if w[i, i] != 0:
            raise fail(
                line, f"d[{i + 1}][{i + 1}] = {row[lab + i]}, expected 0 (a distance matrix's diagonal)"
            )
    return w


def _matrix_labels(t: _Table, lab: int, n: int) -> list[str] | None:
    """The nodes' names: the label column's, else the header's (which must then name the ``n``
    columns in the rows' order), else ``None``."""
    labels = [row[0] for row in t.rows] if lab else None
    if t.raw_header is None:
        return labels
    names = t.raw_header[-n:]
    if len(t.raw_header) not in (n, n + 1):
        raise t.fail(f"line {t.header_line}", f"header has {len(t.raw_header)} names for {n} matrix columns")
    if labels is None:
        return names
    if labels != names and sorted(labels) == sorted(names):
        raise t.fail(
            f"line {t.header_line}",
            "the column names are the row labels in another order; write the columns in the rows' order",
        )
    return labels


def _matrix_instance(t: _Table, name, hint: str = "") -> Instance:
    n = len(t.rows)
    lab = _matrix_label_column(t)

    def fail(line: int, what: str) -> ValueError:
        return t.fail(f"line {line}", what + hint)

    w = _matrix_values(t, lab, fail)
    asym = np.abs(w - w.T) > _SYM_RTOL * np.maximum(1.0, np.abs(w))
    if asym.any():
        i, j = (int(v) for v in np.argwhere(asym)[0])
        raise fail(
            t.lines[i],
            f"d[{i + 1}][{j + 1}] = {t.rows[i][lab + j]} but d[{j + 1}][{i + 1}] = {t.rows[j][lab + i]} "
            "(1-based row, column): the matrix is asymmetric; a distance matrix is symmetric",
        )
    labels = _matrix_labels(t, lab, n)
    meta: dict[str, Any] = {"source": str(t.path)}
    if labels is not None:
        meta["labels"] = labels
    return _instance(t.path, Instance.from_matrix, w, name=name or t.path.stem, **meta)


def read_csv_matrix(path: str | os.PathLike, name: str | None = None) -> Instance:
    """Instance from a CSV distance matrix (square, symmetric, non-negative, zero diagonal).

    An optional header row of node names and an optional first column of labels are
    recognised (the column when its cells are not numbers, or when the header names it).
    """
    return _matrix_instance(_table(path), name)


# ----------------------------------------------------------------------------- dispatch
def read_csv(
    path: str | os.PathLike, name: str | None = None, format: str = "auto", ignore_columns: bool = False
) -> Instance:
    """A CSV instance: planar points, lat / lon points or a distance matrix.

    Args:
      path: the CSV file.
      name: instance name (default: the file stem).
      format: ``"xy"`` (:func:`read_csv_coords`), ``"latlon"`` (:func:`read_csv_latlon`),
        ``"matrix"`` (:func:`read_csv_matrix`), or ``"auto"``: lat / lon when the header names a
        latitude column, x, y when it names ``x`` and ``y``; else a distance matrix when the
        table is square (n rows of n numbers after an optional label column, under no header
        or one of n names — so a headerless 3-column, 3-row file is a matrix, not label, x, y;
        pass ``format="xy"`` for that); else x, y.
      ignore_columns: read x, y / lat, lon files with further columns (``demand``,
        ``tw_start``...); by default they are an error naming them.
    Returns:
      an :class:`Instance`.
    Raises:
      ValueError: naming the file and the line or header field at fault.
    """
    if format not in FORMATS:
        raise ValueError(f"format: must be one of {FORMATS}, got {format!r}")
    t = _table(path)
    if format == "auto":
        head = t.header or []
        if any(h in _LATLON_NAMES[0] for h in head):
            format = "latlon"
        elif any(h in _XY_NAMES[0] for h in head) and any(h in _XY_NAMES[1] for h in head):
            format = "xy"
        elif _is_square(t):
            hint = (
                " (the table is square, so it was read as a distance matrix; for coordinates pass "
                "format='xy' or 'latlon' (--format xy))"
            )
            return _matrix_instance(t, name, hint)
        else:
            format = "xy"
    if format == "latlon":
        return _latlon_instance(t, name, ignore_columns)
    if format == "matrix":
        return _matrix_instance(t, name)
    return _coords_instance(t, "euclidean", name, "exact", ignore_columns)


# ----------------------------------------------------------------------------- fleets
#: Columns of a fleet table (:func:`read_fleet_csv`); ``max_length`` may carry a unit suffix.
FLEET_COLUMNS = (
    "start", "end", "speed", "max_length", "max_length_km", "max_length_m", "capacity", "skills", "robot"
)  # fmt: skip


def read_fleet_csv(path: str | os.PathLike, instance: Instance) -> dict[str, Any]:
    """A fleet table: one row per robot, under a header naming its columns.

    Columns: ``start`` (required: a node id or label), ``end`` (``start`` — the default —,
    ``open``, or a node), ``speed`` (default 1), ``max_length`` (in the unit lengths are shown
    in, km for lat/lon instances; ``max_length_km`` / ``max_length_m`` say it; empty or
    ``inf``: none), ``capacity`` (the payload it carries, against the targets' demands; empty
    or ``inf``: none), ``skills`` (its skills, separated by ``;`` or spaces: the targets'
    ``requires``) and an optional ``robot`` name column that is not read.

    Returns:
      the :class:`~sine_jax.Problem` keywords ``n_robots``, ``depots``, ``ends``, ``speeds``
      and ``max_length`` (in the instance's own length unit), and ``capacity`` / ``skills``
      where their columns are given.
    Raises:
      ValueError: naming the file, the line and the column at fault.
    """
    p = Path(path)
    rows, lines = _load(p)
    if not rows:
        raise ValueError(f"{p}: file: no header and no rows")
    header = [c.strip().lower() for c in rows[0]]
    t = _Table(p, header, rows[0], lines[0], rows[1:], lines[1:])
    if not t.rows:
        raise ValueError(f"{p}: file: a header but no robots")
    unknown = [c for c in header if c not in FLEET_COLUMNS]
    if unknown:
        raise t.fail(f"line {t.header_line}", f"column {unknown[0]!r}: expected {', '.join(FLEET_COLUMNS)}")
    if "start" not in header:
        raise t.fail(f"line {t.header_line}", "column 'start': every robot needs a start node")
    ranges = [c for c in header if c.startswith("max_length")]
    if len(ranges) > 1:
        raise t.fail(f"line {t.header_line}", f"columns {ranges}: give max_length once")
    _check_width(t)
    unit, scale = length_unit(instance)
    per_unit = {"max_length": 1.0, "max_length_km": 1.0, "max_length_m": 1e-3}
    if ranges and ranges[0] != "max_length" and unit != "km":
        raise t.fail(f"line {t.header_line}", f"column {ranges[0]!r}: {instance.name}'s lengths have no unit")

    def node(v: str) -> int | str:
        try:
            return int(v)
        except ValueError:
            return v

    col = {c: j for j, c in enumerate(header)}
    starts: list[int | str] = []
    ends: list[int | str] = []
    speeds: list[float] = []
    limits: list[float] = []
    for row, line in zip(t.rows, t.lines):
        cells = [c.strip() for c in row]
        if not cells[col["start"]]:
            raise t.fail(f"line {line}", "start: empty; every robot needs a start node")
        starts.append(node(cells[col["start"]]))
        e = cells[col["end"]] if "end" in col else ""
        ends.append("start" if e == "" else e.lower() if e.lower() in ("start", "open") else node(e))
        for name, out, default in (("speed", speeds, 1.0), (ranges[0] if ranges else "", limits, np.inf)):
            v = cells[col[name]] if name in col else ""
            try:
                x = default if v == "" else float(v)
            except ValueError:
                raise t.fail(f"line {line}", f"{name}: non-numeric value {v[:40]!r}") from None
            if name.startswith("max_length") and np.isfinite(x):
                x *= per_unit[name] * scale
            out.append(x)
    return {
        "n_robots": len(starts),
        "depots": tuple(starts),
        "ends": tuple(ends),
        "speeds": tuple(speeds) if any(s != 1.0 for s in speeds) else None,
        "max_length": tuple(limits) if any(np.isfinite(limits)) else None,
        **_payload_and_skills(t, col),
    }


def _payload_and_skills(t: _Table, col: dict[str, int]) -> dict[str, tuple]:
    """A fleet table's ``capacity`` (a number ``> 0``; empty or ``inf``: none) and ``skills``
    (names separated by ``;`` or spaces) per robot, for the columns it has."""
    out: dict[str, tuple] = {}
    if "capacity" in col:
        caps = []
        for row, line in zip(t.rows, t.lines):
            v = row[col["capacity"]].strip()
            try:
                x = np.inf if v == "" else float(v)
            except ValueError:
                raise t.fail(f"line {line}", f"capacity: non-numeric value {v[:40]!r}") from None
            if not x > 0:
                raise t.fail(
                    f"line {line}", f"capacity: {v[:40]!r}; expected a number > 0 (empty or inf: none)"
                )
            caps.append(x)
        out["capacity"] = tuple(caps)
    if "skills" in col:
        out["skills"] = tuple(
            frozenset(re.split(r"[;\s]+", row[col["skills"]].strip())) - {""} for row in t.rows
        )
    return out
