"""TSPLIB95 readers (and a small writer) for symmetric TSP instances and tours.

Supported: ``TYPE: TSP`` with ``EDGE_WEIGHT_TYPE`` ``EUC_2D``, ``CEIL_2D``, ``MAN_2D``, ``MAX_2D``,
``GEO``, ``ATT`` and ``EXPLICIT`` in all nine ``EDGE_WEIGHT_FORMAT`` layouts; sections
``NODE_COORD_SECTION``, ``DISPLAY_DATA_SECTION``, ``EDGE_WEIGHT_SECTION``,
``FIXED_EDGES_SECTION`` and ``TOUR_SECTION``; keys with or without a space before the colon;
LF, CRLF or CR line ends; a leading UTF-8 byte-order mark; gzip-compressed files (several members
allowed). Every malformed input — a truncated or corrupt gzip stream included — is a
:class:`TSPLIBError` (a ``ValueError``) naming the file. Sections are parsed with numpy in one
pass (``np.array(text.split())``), and no dense matrix is built for coordinate types, so
``pla85900`` loads in well under a second.

Names are looked up in the folders of ``$SINE_JAX_DATA`` (``os.pathsep``-separated).
"""

from __future__ import annotations

import gzip
import os
import re
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from .instance import ROUNDINGS, Instance

#: TSPLIB ``EDGE_WEIGHT_TYPE`` → :class:`Instance` metric.
EDGE_WEIGHT_TYPES = {
    "EUC_2D": "euclidean",
    "CEIL_2D": "ceil",
    "MAN_2D": "manhattan",
    "MAX_2D": "max",
    "GEO": "geo",
    "ATT": "att",
    "EXPLICIT": "explicit",
}
#: Types the spec defines that this reader does not handle.
UNSUPPORTED_EDGE_WEIGHT_TYPES = ("EUC_3D", "MAN_3D", "MAX_3D", "XRAY1", "XRAY2", "SPECIAL")
#: Metric → ``EDGE_WEIGHT_TYPE`` (for :func:`write_tsplib`).
METRIC_TO_TSPLIB = {v: k for k, v in EDGE_WEIGHT_TYPES.items()}

EDGE_WEIGHT_FORMATS = (
    "FULL_MATRIX",
    "UPPER_ROW",
    "LOWER_ROW",
    "UPPER_DIAG_ROW",
    "LOWER_DIAG_ROW",
    "UPPER_COL",
    "LOWER_COL",
    "UPPER_DIAG_COL",
    "LOWER_DIAG_COL",
)
#: Column-wise formats of a symmetric matrix read as the transposed row-wise format.
_COL_AS_ROW = {
    "UPPER_COL": "LOWER_ROW",
    "LOWER_COL": "UPPER_ROW",
    "UPPER_DIAG_COL": "LOWER_DIAG_ROW",
    "LOWER_DIAG_COL": "UPPER_DIAG_ROW",
}
OTHER_PROBLEM_TYPES = ("ATSP", "SOP", "HCP", "CVRP", "TOUR")

#: Suffixes tried, in order, when a name is resolved.
TSP_SUFFIXES = ("", ".tsp", ".tsp.gz")
TOUR_SUFFIXES = ("", ".opt.tour", ".tour", ".opt.tour.gz", ".tour.gz")

# A keyword line: ``KEY``, ``KEY: value`` or ``KEY : value``. Data lines start with a digit,
# a sign or a dot, so they never match.
_KEYWORD = re.compile(r"^[ \t]*([A-Z][A-Z0-9_]*)[ \t\r]*(?::(.*))?$", re.M)


class TSPLIBError(ValueError):
    """Malformed or unsupported TSPLIB input. The message names the file, the field and the value."""


# ----------------------------------------------------------------------------- resolution
def data_dirs() -> list[Path]:
    """Folders searched for instance names: ``$SINE_JAX_DATA`` (``os.pathsep``-separated).

    When the variable is unset, ``../shared/tsplib`` next to the repository is used if it exists
    (the layout the Makefile assumes).
    """
    env = os.environ.get("SINE_JAX_DATA")
    if env is not None:
        return [Path(p).expanduser() for p in env.split(os.pathsep) if p]
    default = Path(__file__).resolve().parents[3] / "shared" / "tsplib"
    return [default] if default.is_dir() else []


def find_file(name_or_path: str | os.PathLike, suffixes: tuple[str, ...] = TSP_SUFFIXES) -> Path:
    """Resolve a path, or a name looked up (with each suffix) in the :func:`data_dirs` folders.

    Raises:
      FileNotFoundError: naming the candidates and the folders searched.
    """
    raw = os.fspath(name_or_path)
    if not raw:
        raise FileNotFoundError("name_or_path: empty instance name")
    p = Path(raw).expanduser()
    bases: list[Path | None] = [None]
    if not p.is_absolute():
        bases += data_dirs()
    for base in bases:
        for suf in suffixes:
            cand = Path(os.fspath(base / p if base is not None else p) + suf)
            if cand.is_file():
                return cand
    dirs = [str(b) for b in bases if b is not None]
    env = os.environ.get("SINE_JAX_DATA")
    where = "as an absolute path" if p.is_absolute() else f"as a path and in the data folders {dirs}"
    raise FileNotFoundError(
        f"{raw!r}: no such file (tried {where}, with suffixes {list(suffixes)}; "
        f"$SINE_JAX_DATA={env!r}, os.pathsep-separated folders)"
    )


_GZIP_MAGIC = b"\x1f\x8b"
_UTF8_BOM = b"\xef\xbb\xbf"


def _gunzip(data: bytes, source: str) -> bytes:
    """Decompress every gzip member of ``data``; a truncated or corrupt stream, or bytes after the
    last member that are neither another member nor zero padding, raise :class:`TSPLIBError`."""
    out = []
    while True:
        z = zlib.decompressobj(wbits=31)  # gzip container, header and CRC checked
        try:
            out.append(z.decompress(data))
        except zlib.error as e:
            raise TSPLIBError(f"{source}: gzip: corrupt compressed data ({e})") from None
        if not z.eof:
            raise TSPLIBError(
                f"{source}: gzip: truncated: the compressed data ends before the end-of-stream marker"
            )
        data = z.unused_data
        if data[:2] == _GZIP_MAGIC:
            continue
        if data.strip(b"\0"):
            raise TSPLIBError(
                f"{source}: gzip: {len(data)} bytes of trailing garbage after the compressed data"
            )
        return b"".join(out)


def _read_text(path: Path) -> str:
    """The text of a plain or gzip file: UTF-8 (Latin-1 when it is not), without a leading BOM."""
    source = str(path)
    data = path.read_bytes()
    if data[:2] == _GZIP_MAGIC:
        data = _gunzip(data, source)
    if data[:2] in (b"\xff\xfe", b"\xfe\xff"):
        raise TSPLIBError(f"{source}: file: UTF-16 text (byte-order mark); save it as ASCII or UTF-8")
    if data.startswith(_UTF8_BOM):
        data = data[len(_UTF8_BOM) :]
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return data.decode("latin-1")


def _stem(path: Path) -> str:
    name = path.name
    for suf in (".gz", ".tsp", ".tour", ".opt"):
        if name.endswith(suf) and len(name) > len(suf):
            name = name[: -len(suf)]
    return name


# ----------------------------------------------------------------------------- tokenising
def _split(text: str, source: str) -> tuple[dict[str, str], dict[str, tuple[str, int]]]:
    """Split a TSPLIB text into header fields and raw section bodies (with their line number).

    CRLF and CR line ends become LF first, and a leading byte-order mark is dropped.
    """
    text = text.removeprefix("\ufeff").replace("\r\n", "\n").replace("\r", "\n")
    header: dict[str, str] = {}
    sections: dict[str, tuple[str, int]] = {}
    matches = list(_KEYWORD.finditer(text))
    end_of_data = len(text)
    for k, mt in enumerate(matches):
        if mt.group(1) == "EOF":
            end_of_data = mt.start()
            matches = matches[:k]
            break
    first = matches[0].start() if matches else end_of_data
    if text[:first].strip():
        bad = text[:first].strip().splitlines()[0]
        raise TSPLIBError(f"{source}: line 1: expected a 'KEY: value' header line, got {bad[:60]!r}")
    line, counted = 1, 0
    for k, mt in enumerate(matches):
        key, value = mt.group(1), (mt.group(2) or "").strip()
        stop = matches[k + 1].start() if k + 1 < len(matches) else end_of_data
        body = text[mt.end() : stop]
        line += text.count("\n", counted, mt.start())
        counted = mt.start()
        if key.endswith("_SECTION"):
            if key in sections:
                raise TSPLIBError(f"{source}: line {line}: {key} appears twice")
            sections[key] = (value + body, line)
            continue
        if body.strip():
            bad = body.strip().splitlines()[0]
            raise TSPLIBError(
                f"{source}: line {line + 1}: unexpected text {bad[:60]!r} after header field {key}"
            )
        if mt.group(2) is None:
            raise TSPLIBError(f"{source}: line {line}: header field {key} has no ':' and no value")
        if key == "COMMENT" and key in header:
            header[key] += "\n" + value
        elif key in header and header[key] != value:
            raise TSPLIBError(
                f"{source}: line {line}: {key} given twice, as {header[key]!r} and as {value!r}"
            )
        else:
            header[key] = value
    return header, sections


def _numbers(body: str, line: int, field: str, source: str, dtype=np.float64) -> np.ndarray:
    """Parse a whitespace-separated section; on a bad token, name it and its line."""
    try:
        return np.array(body.split(), dtype=dtype)
    except (ValueError, OverflowError):
        pass
    conv = float if dtype == np.float64 else int
    lim = np.iinfo(np.int64)
    for off, row in enumerate(body.split("\n")):
        for tok in row.split():
            try:
                v = conv(tok)
            except ValueError:
                what = "non-numeric" if conv is float else "non-integer"
                raise TSPLIBError(
                    f"{source}: line {line + off}: {field}: {what} token {tok[:40]!r}"
                ) from None
            if conv is int and not lim.min <= v <= lim.max:
                raise TSPLIBError(f"{source}: line {line + off}: {field}: integer {tok[:40]} is out of range")
    raise TSPLIBError(f"{source}: {field}: could not parse the section")  # pragma: no cover


def _dimension(header: dict[str, str], source: str) -> int:
    if "DIMENSION" not in header:
        raise TSPLIBError(f"{source}: DIMENSION: missing (every TSPLIB file must give its DIMENSION)")
    raw = header["DIMENSION"]
    try:
        n = int(raw)
    except ValueError:
        raise TSPLIBError(f"{source}: DIMENSION: expected a positive integer, got {raw!r}") from None
    if n < 1:
        raise TSPLIBError(f"{source}: DIMENSION: expected a positive integer, got {raw!r}")
    return n


def _coords(sections, key: str, n: int, source: str) -> np.ndarray:
    """``(n, 2)`` coordinates of a ``NODE_COORD_SECTION`` / ``DISPLAY_DATA_SECTION``, in id order."""
    body, line = sections[key]
    vals = _numbers(body, line, key, source)
    if vals.size != 3 * n:
        what = "truncated: too few" if vals.size < 3 * n else "too many"
        raise TSPLIBError(
            f"{source}: {key}: {what} numbers: expected 3 per node (id x y) for DIMENSION {n} "
            f"= {3 * n}, got {vals.size}"
        )
    rows = vals.reshape(n, 3)
    ids = rows[:, 0]
    xy = rows[:, 1:]
    bad = ~np.isfinite(xy).all(1)
    if bad.any():
        k = int(np.argmax(bad))
        raise TSPLIBError(f"{source}: {key}: node {ids[k]:g} has a non-finite coordinate {xy[k].tolist()}")
    expect = np.arange(1, n + 1)
    if not np.array_equal(ids, expect):
        ok = np.isfinite(ids) & (ids == np.round(ids)) & (ids >= 1) & (ids <= n)
        if not ok.all():
            k = int(np.argmin(ok))
            raise TSPLIBError(f"{source}: {key}: node id {ids[k]:g} is not an integer in [1, {n}]")
        order = ids.astype(np.int64) - 1
        if np.unique(order).size != n:
            dup = int(np.flatnonzero(np.bincount(order, minlength=n) > 1)[0]) + 1
            raise TSPLIBError(f"{source}: {key}: node id {dup} appears more than once")
        out = np.empty_like(xy)
        out[order] = xy
        xy = out
    return np.ascontiguousarray(xy)


def _num(v: float) -> str:
    """``v`` short (``%g``) when that is exact, else in full (two different values never print alike)."""
    s = f"{v:g}"
    return s if float(s) == v else repr(float(v))


def _triangle(n: int, fmt: str) -> tuple[np.ndarray, np.ndarray]:
    fmt = _COL_AS_ROW.get(fmt, fmt)
    if fmt == "UPPER_ROW":
        return np.triu_indices(n, 1)
    if fmt == "LOWER_ROW":
        return np.tril_indices(n, -1)
    if fmt == "UPPER_DIAG_ROW":
        return np.triu_indices(n, 0)
    if fmt == "LOWER_DIAG_ROW":
        return np.tril_indices(n, 0)
    raise AssertionError(fmt)  # pragma: no cover


def _expected_weights(n: int, fmt: str) -> int:
    if fmt == "FULL_MATRIX":
        return n * n
    if "DIAG" in fmt:
        return n * (n + 1) // 2
    return n * (n - 1) // 2


def _weights(header, sections, n: int, source: str) -> np.ndarray:
    fmt = header.get("EDGE_WEIGHT_FORMAT")
    if fmt is None:
        raise TSPLIBError(f"{source}: EDGE_WEIGHT_FORMAT: missing (required for EDGE_WEIGHT_TYPE EXPLICIT)")
    if fmt not in EDGE_WEIGHT_FORMATS:
        raise TSPLIBError(
            f"{source}: EDGE_WEIGHT_FORMAT: unknown format {fmt!r}; "
            f"expected one of {list(EDGE_WEIGHT_FORMATS)}"
        )
    if "EDGE_WEIGHT_SECTION" not in sections:
        raise TSPLIBError(f"{source}: EDGE_WEIGHT_SECTION: missing (required for EDGE_WEIGHT_TYPE EXPLICIT)")
    body, line = sections["EDGE_WEIGHT_SECTION"]
    vals = _numbers(body, line, "EDGE_WEIGHT_SECTION", source)
    want = _expected_weights(n, fmt)
    if vals.size != want:
        what = "truncated: too few" if vals.size < want else "too many"
        raise TSPLIBError(
            f"{source}: EDGE_WEIGHT_SECTION: {what} weights for {fmt} with DIMENSION {n}: "
            f"expected {want}, got {vals.size}"
        )
    if not np.all(np.isfinite(vals)):
        k = int(np.argmax(~np.isfinite(vals)))
        raise TSPLIBError(f"{source}: EDGE_WEIGHT_SECTION: weight number {k + 1} is {vals[k]}, not finite")
    if fmt == "FULL_MATRIX":
        w = vals.reshape(n, n).copy()
        np.fill_diagonal(w, 0.0)
        asym = w != w.T
        if asym.any():
            i, j = np.argwhere(asym)[0]
            raise TSPLIBError(
                f"{source}: EDGE_WEIGHT_SECTION: FULL_MATRIX is asymmetric: d[{i + 1}][{j + 1}] = "
                f"{_num(w[i, j])} but d[{j + 1}][{i + 1}] = {_num(w[j, i])} (1-based row, column); "
                "only symmetric TSP is supported"
            )
    else:
        r, c = _triangle(n, fmt)
        w = np.zeros((n, n))
        w[r, c] = vals
        w[c, r] = vals
        np.fill_diagonal(w, 0.0)
    if np.any(w < 0):
        i, j = np.argwhere(w < 0)[0]
        raise TSPLIBError(
            f"{source}: EDGE_WEIGHT_SECTION: negative weight {w[i, j]:g} between nodes "
            f"{i + 1} and {j + 1} (1-based)"
        )
    return w


def _fixed_edges(sections, n: int, source: str) -> np.ndarray | None:
    if "FIXED_EDGES_SECTION" not in sections:
        return None
    body, line = sections["FIXED_EDGES_SECTION"]
    vals = _numbers(body, line, "FIXED_EDGES_SECTION", source, dtype=np.int64)
    stop = np.flatnonzero(vals == -1)
    vals = vals[: stop[0]] if stop.size else vals
    if vals.size % 2 or np.any((vals < 1) | (vals > n)):
        raise TSPLIBError(f"{source}: FIXED_EDGES_SECTION: expected pairs of node ids in [1, {n}]")
    return vals.reshape(-1, 2) - 1


# ----------------------------------------------------------------------------- public readers
def parse_tsplib(
    text: str, rounding: str = "exact", name: str | None = None, source: str = "<string>"
) -> Instance:
    """Build an :class:`Instance` from the text of a TSPLIB95 symmetric TSP file.

    Args:
      text: the file's contents.
      rounding: ``"exact"`` (real-valued distances) or ``"tsplib"`` (the spec's integer ones).
      name: instance name; defaults to the ``NAME`` field without a ``.tsp`` suffix.
      source: how error messages refer to the input (a file name).
    Returns:
      an :class:`Instance`; header fields are in ``meta`` (keys as in the file), and the fixed
      edges (0-based ``(k, 2)``), when present, in ``meta["FIXED_EDGES"]``.
    Raises:
      TSPLIBError: (a ``ValueError``) naming the field and the value at fault.
    """
    if rounding not in ROUNDINGS:
        raise ValueError(f"rounding: must be one of {ROUNDINGS}, got {rounding!r}")
    header, sections = _split(text, source)
    ptype = header.get("TYPE", "TSP")
    kind = ptype.split()[0].upper() if ptype.split() else ""
    if kind != "TSP":
        hint = " (use load_tour for tours)" if kind == "TOUR" else ""
        raise TSPLIBError(
            f"{source}: TYPE: {ptype!r} is not supported; only symmetric TSP files (TYPE: TSP) are{hint}"
        )
    n = _dimension(header, source)
    ewt = header.get("EDGE_WEIGHT_TYPE")
    if ewt is None:
        raise TSPLIBError(f"{source}: EDGE_WEIGHT_TYPE: missing")
    if ewt in UNSUPPORTED_EDGE_WEIGHT_TYPES:
        raise TSPLIBError(
            f"{source}: EDGE_WEIGHT_TYPE: {ewt!r} is unsupported; supported: {list(EDGE_WEIGHT_TYPES)}"
        )
    if ewt not in EDGE_WEIGHT_TYPES:
        raise TSPLIBError(
            f"{source}: EDGE_WEIGHT_TYPE: unknown type {ewt!r}; expected one of {list(EDGE_WEIGHT_TYPES)}"
        )
    nct = header.get("NODE_COORD_TYPE", "TWOD_COORDS")
    if nct == "THREED_COORDS":
        raise TSPLIBError(f"{source}: NODE_COORD_TYPE: {nct!r} is unsupported (2-D coordinates only)")
    metric = EDGE_WEIGHT_TYPES[ewt]
    meta: dict[str, Any] = dict(header)
    meta["source"] = source
    fixed = _fixed_edges(sections, n, source)
    if fixed is not None:
        meta["FIXED_EDGES"] = fixed
    if name is None:
        name = header.get("NAME", "").strip()
        name = name[:-4] if name.endswith(".tsp") else name
        name = name or "tsplib"
    if metric == "explicit":
        w = _weights(header, sections, n, source)
        coords = None
        if "DISPLAY_DATA_SECTION" in sections:
            coords = _coords(sections, "DISPLAY_DATA_SECTION", n, source)
        elif "NODE_COORD_SECTION" in sections:
            coords = _coords(sections, "NODE_COORD_SECTION", n, source)
        return _instance(
            source, name=name, coords=coords, metric="explicit", rounding=rounding, weights=w, meta=meta
        )
    if "NODE_COORD_SECTION" not in sections:
        raise TSPLIBError(f"{source}: NODE_COORD_SECTION: missing (required for EDGE_WEIGHT_TYPE {ewt})")
    xy = _coords(sections, "NODE_COORD_SECTION", n, source)
    return _instance(source, name=name, coords=xy, metric=metric, rounding=rounding, meta=meta)


def _instance(source: str, **fields) -> Instance:
    """An :class:`Instance`; its own validation errors are re-raised naming the file."""
    try:
        return Instance(**fields)
    except ValueError as e:
        raise TSPLIBError(f"{source}: {e}") from None


def load_tsplib(name_or_path: str | os.PathLike, rounding: str = "exact") -> Instance:
    """Load a TSPLIB95 symmetric TSP file (plain or gzip).

    Args:
      name_or_path: a path, or a name (``"eil51"``) looked up in the ``$SINE_JAX_DATA`` folders
        with the suffixes ``""``, ``".tsp"``, ``".tsp.gz"``.
      rounding: ``"exact"`` (real-valued, default) or ``"tsplib"`` (the spec's integer
        distance functions, which the published optima use).
    Returns:
      an :class:`Instance` named after the file (``linhp318.tsp`` → ``"linhp318"``, even though
      its NAME field says ``lin318``); no dense matrix is built.
    Raises:
      FileNotFoundError: the name resolves to no file (the message lists the folders searched).
      TSPLIBError: a ``ValueError`` naming the file, the field and the value at fault.
    """
    path = find_file(name_or_path, TSP_SUFFIXES)
    return parse_tsplib(_read_text(path), rounding=rounding, name=_stem(path), source=str(path))


def parse_tour(text: str, source: str = "<string>") -> np.ndarray:
    """0-based node ids of the first tour in a TSPLIB ``TOUR_SECTION`` text (see :func:`load_tour`)."""
    header, sections = _split(text, source)
    ptype = header.get("TYPE", "TOUR")
    if ptype.split() and ptype.split()[0].upper() != "TOUR":
        raise TSPLIBError(f"{source}: TYPE: expected 'TOUR', got {ptype!r}")
    if "TOUR_SECTION" not in sections:
        raise TSPLIBError(f"{source}: TOUR_SECTION: missing")
    body, line = sections["TOUR_SECTION"]
    vals = _numbers(body, line, "TOUR_SECTION", source, dtype=np.int64)
    stop = np.flatnonzero(vals == -1)
    tour = vals[: stop[0]] if stop.size else vals
    if tour.size == 0:
        raise TSPLIBError(f"{source}: TOUR_SECTION: the tour is empty")
    n = _dimension(header, source) if "DIMENSION" in header else None
    hi = n if n is not None else np.iinfo(np.int64).max
    bad = (tour < 1) | (tour > hi)
    if bad.any():
        rng = f"[1, {n}]" if n is not None else ">= 1"
        raise TSPLIBError(f"{source}: TOUR_SECTION: node id {int(tour[bad][0])} outside {rng}")
    uniq, counts = np.unique(tour, return_counts=True)
    if np.any(counts > 1):
        raise TSPLIBError(
            f"{source}: TOUR_SECTION: node id {int(uniq[counts > 1][0])} appears more than once"
        )
    return tour - 1


def load_tour(path: str | os.PathLike) -> np.ndarray:
    """Load a TSPLIB tour (``.tour`` / ``.opt.tour``, plain or gzip) as 0-based node ids.

    The ``TOUR_SECTION`` may hold several ids per line and ends at ``-1`` or at ``EOF``; only
    the first tour of the section is returned. Ids must be distinct and within ``[1, DIMENSION]``;
    a tour may visit fewer than ``DIMENSION`` nodes (one robot's tour, see
    :func:`sine_jax.write_tours`), so check completeness yourself where it matters.

    Args:
      path: a path, or a name looked up in the ``$SINE_JAX_DATA`` folders with the suffixes
        ``""``, ``".opt.tour"``, ``".tour"`` (and their ``.gz``).
    Returns:
      ``(k,)`` int64 array of 0-based node ids.
    """
    p = find_file(path, TOUR_SUFFIXES)
    return parse_tour(_read_text(p), source=str(p))


# ----------------------------------------------------------------------------- writer
def format_tsplib(inst: Instance, comment: str | None = None) -> str:
    """TSPLIB95 text of an instance (coordinate metrics except haversine; explicit as FULL_MATRIX)."""
    if inst.metric not in METRIC_TO_TSPLIB:
        raise ValueError(f"metric: {inst.metric!r} has no TSPLIB EDGE_WEIGHT_TYPE")
    lines = [f"NAME : {inst.name}", "TYPE : TSP"]
    if comment:
        lines.append(f"COMMENT : {comment}")
    lines += [f"DIMENSION : {inst.n}", f"EDGE_WEIGHT_TYPE : {METRIC_TO_TSPLIB[inst.metric]}"]
    ids = np.arange(1, inst.n + 1)
    if inst.weights is not None:  # the explicit metric
        lines.append("EDGE_WEIGHT_FORMAT : FULL_MATRIX")
        if inst.coords is not None:
            lines.append("DISPLAY_DATA_TYPE : TWOD_DISPLAY")
        lines.append("EDGE_WEIGHT_SECTION")
        lines += [" ".join(f"{v:.17g}" for v in row) for row in inst.weights]
        section = "DISPLAY_DATA_SECTION"
    else:
        section = "NODE_COORD_SECTION"
    if inst.coords is not None:
        lines.append(section)
        lines += [f"{i} {x:.17g} {y:.17g}" for i, (x, y) in zip(ids, inst.coords, strict=True)]
    lines.append("EOF")
    return "\n".join(lines) + "\n"


def write_tsplib(path: str | os.PathLike, inst: Instance, comment: str | None = None) -> Path:
    """Write an instance as a TSPLIB95 file (gzip when the path ends with ``.gz``); returns the path."""
    p = Path(path)
    text = format_tsplib(inst, comment).encode()
    p.write_bytes(gzip.compress(text) if p.name.endswith(".gz") else text)
    return p
