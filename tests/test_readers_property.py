"""Property-based: the instance readers never crash and never guess wrong.

Random bytes, and random mutations (truncation, byte flips, deleted / duplicated / swapped
lines, inserted garbage tokens) of small valid TSPLIB (``.tsp``, ``.tsp.gz``) and CSV files,
read through ``load_tsplib``, ``read_csv`` and ``resolve_instance``, give an :class:`Instance`
or a ``ValueError`` whose message names the file — any other exception fails. Unmutated files
read back exactly the instance that was written.

Profiles: ``HYPOTHESIS_PROFILE=ci`` (default; a few seconds) or ``long`` (2000 examples per
property); the ``-m slow`` variants always run the long profile. The profiles are registered
as ``readers-ci`` / ``readers-long`` and applied per test, so that they neither change nor
depend on the global profile other test files load.
"""

from __future__ import annotations

import gzip
import os
import string
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import sine_jax as sj
from sine_jax.problem.csv import read_csv
from sine_jax.problem.tsplib import write_tsplib

settings.register_profile(
    "readers-ci",
    max_examples=60,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile(
    "readers-long", max_examples=2000, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
LONG = settings.get_profile("readers-long")
PROFILE = settings.get_profile(f"readers-{os.environ.get('HYPOTHESIS_PROFILE', 'ci')}")

READERS = ("load_tsplib", "read_csv", "resolve_instance")
GARBAGE = (
    "nan", "inf", "-inf", "-1", "0", "-0", "1.5", "1e400", "-1e400", "99999999999999999999999",
    "1_0", "0x1f", "x", "y", "lat", "demand", ":", ",", ";", '"', "#", "\x00", "\ufeff", "é", "\r",
    "\t", "EOF", "NODE_COORD_SECTION", "EDGE_WEIGHT_SECTION", "DISPLAY_DATA_SECTION",
    "FIXED_EDGES_SECTION", "DIMENSION : 2", "DIMENSION : 0", "DIMENSION : 7", "TYPE : ATSP",
    "EDGE_WEIGHT_TYPE : EXPLICIT", "EDGE_WEIGHT_FORMAT : UPPER_ROW", "EDGE_WEIGHT_FORMAT : FULL_MATRIX",
)  # fmt: skip
_COORD_NAMES = {"x", "y", "lat", "latitude", "lon", "lng", "long", "longitude"}


@pytest.fixture(scope="module")
def workdir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("readers")


def _read(path: Path, reader: str):
    if reader == "load_tsplib":
        return sj.load_tsplib(path)
    if reader == "read_csv":
        return read_csv(path)
    return sj.resolve_instance(str(path))


def _instance_or_named_error(path: Path, reader: str, **kw) -> sj.Instance | None:
    """The instance read, or None after a ValueError naming the file; anything else fails."""
    try:
        inst = _read(path, reader) if not kw else read_csv(path, **kw)
    except ValueError as e:
        assert path.name in str(e), f"a ValueError that does not name the file: {e!r}"
        return None
    assert isinstance(inst, sj.Instance) and inst.n >= 1
    return inst


def _write(workdir: Path, name: str, data: bytes) -> Path:
    p = workdir / name
    p.write_bytes(data)
    return p


# ----------------------------------------------------------------------------- strategies
_finite = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)
_value = st.integers(-1000, 1000).map(float) | _finite
_label = st.text(string.ascii_letters, min_size=1, max_size=4).filter(
    lambda s: s.lower() not in ("nan", "inf", "infinity") and s.lower() not in _COORD_NAMES
)


def _points(n: int, lat: bool = False):
    if lat:
        return st.lists(st.tuples(st.floats(-90, 90), st.floats(-180, 180)), min_size=n, max_size=n)
    return st.lists(st.tuples(_value, _value), min_size=n, max_size=n)


@st.composite
def instances(draw) -> sj.Instance:
    """A small TSPLIB-writable instance: coordinates under a planar metric, or explicit weights."""
    n = draw(st.integers(1, 6))
    metric = draw(st.sampled_from(["euclidean", "ceil", "manhattan", "max", "att", "geo", "explicit"]))
    if metric != "explicit":
        return sj.Instance.from_coords(draw(_points(n)), metric=metric, name="t")
    w = np.array(draw(st.lists(st.integers(0, 1000) | _finite.map(abs), min_size=n * n, max_size=n * n)))
    w = np.triu(w.reshape(n, n).astype(float), 1)
    coords = draw(st.none() | _points(n))
    return sj.Instance.from_matrix(w + w.T, name="t", coords=coords)


@st.composite
def csv_files(draw) -> tuple[str, dict]:
    """A valid CSV text and what it holds: ``kind``, ``values``, ``labels`` and the ``format``
    argument that reads it (``"auto"`` unless the table is ambiguous without a header)."""
    kind = draw(st.sampled_from(["xy", "latlon", "matrix"]))
    n = draw(st.integers(1, 5))
    delim = draw(st.sampled_from([",", ";", "\t", " "]))
    with_header, with_labels = draw(st.booleans()), draw(st.booleans())
    labels = draw(st.lists(_label, min_size=n, max_size=n)) if with_labels else None
    fmt = "auto"
    extra = False
    if kind == "matrix":
        vals = np.array(draw(st.lists(st.integers(0, 99) | _finite.map(abs), min_size=n * n, max_size=n * n)))
        w = np.triu(vals.reshape(n, n).astype(float), 1)
        values = w + w.T
        table = [[repr(float(v)) for v in row] for row in values]
        header = None
        if with_header:
            names = labels or draw(st.lists(_label, min_size=n, max_size=n))
            corner = [""] if labels is not None and delim != " " and draw(st.booleans()) else []
            header = corner + names
        if labels is not None:
            table = [[lab, *row] for lab, row in zip(labels, table)]
        names_out = labels if labels is not None else (header[-n:] if header else None)
    else:
        values = np.array(draw(_points(n, lat=kind == "latlon")), dtype=float).reshape(n, 2)
        cols = ["x", "y"] if kind == "xy" else [draw(st.sampled_from(["lat", "latitude"])), "lon"]
        cols = draw(st.permutations(cols)) if with_header else cols
        columns = [(c, [repr(float(v)) for v in values[:, int(c in ("y", "lon"))]]) for c in cols]
        if labels is not None:
            lab_name = draw(st.sampled_from(["name", "id", "city", "label"]))
            columns.insert(draw(st.integers(0, 2)) if with_header else 0, (lab_name, labels))
        extra = with_header and draw(st.booleans())
        if extra:
            columns.append(("demand", [str(k) for k in range(n)]))
        header = [c for c, _ in columns] if with_header else None
        table = [[col[1][i] for col in columns] for i in range(n)]
        width = len(columns)
        if not with_header and kind == "latlon":
            fmt = "latlon"  # headerless lat, lon reads as x, y under auto, by design
        elif not with_header and (width == n or (labels is not None and width == n + 1)):
            fmt = "xy"  # a square table: auto reads it as a matrix, by design
        names_out = labels
    lines = ([delim.join(header)] if header is not None else []) + [delim.join(r) for r in table]
    if draw(st.booleans()):
        lines.insert(draw(st.integers(0, len(lines))), "# a comment")
    eol = draw(st.sampled_from(["\n", "\r\n", "\r"]))
    text = eol.join(lines) + eol
    return text, {"kind": kind, "values": values, "labels": names_out, "format": fmt, "extra": extra}


@st.composite
def mutations(draw, data: bytes) -> bytes:
    """``data`` after one to three random edits."""
    for _ in range(draw(st.integers(1, 3))):
        op = draw(st.sampled_from(["truncate", "flip", "delete", "duplicate", "swap", "insert"]))
        if op in ("truncate", "flip", "insert"):
            k = draw(st.integers(0, len(data)))
            if op == "truncate":
                data = data[:k]
            elif op == "flip" and k < len(data):
                data = data[:k] + bytes([data[k] ^ draw(st.integers(1, 255))]) + data[k + 1 :]
            elif op == "insert":
                sep = draw(st.sampled_from([" ", ",", "\n", ""]))
                tok = draw(st.sampled_from(GARBAGE) | st.text(max_size=6))
                data = data[:k] + (sep + tok + sep).encode() + data[k:]
            continue
        lines = data.split(b"\n")
        i, j = draw(st.integers(0, len(lines) - 1)), draw(st.integers(0, len(lines) - 1))
        if op == "delete":
            del lines[i]
        elif op == "duplicate":
            lines.insert(i, lines[i])
        else:
            lines[i], lines[j] = lines[j], lines[i]
        data = b"\n".join(lines)
    return data


# ----------------------------------------------------------------------------- properties
def _random_bytes(workdir, suffix, reader, data):
    p = _write(workdir, f"rand{suffix}", data)
    _instance_or_named_error(p, reader)


def _tsplib_round_trip_and_mutations(workdir, data):
    inst = data.draw(instances(), label="instance")
    suffix = data.draw(st.sampled_from([".tsp", ".tsp.gz"]), label="suffix")
    p = write_tsplib(workdir / f"t{suffix}", inst)
    back = sj.load_tsplib(p)
    assert back.metric == inst.metric and back.n == inst.n
    if inst.metric == "explicit":
        np.testing.assert_array_equal(back.weights, inst.weights)
    if inst.coords is not None:
        np.testing.assert_array_equal(back.coords, inst.coords)
    raw = p.read_bytes()
    if suffix == ".tsp.gz" and data.draw(st.booleans(), label="mutate the text, not the gzip bytes"):
        raw = gzip.compress(data.draw(mutations(gzip.decompress(raw)), label="mutated text"))
    else:
        raw = data.draw(mutations(raw), label="mutated bytes")
    p.write_bytes(raw)
    _instance_or_named_error(p, data.draw(st.sampled_from(["load_tsplib", "resolve_instance"])))


def _csv_round_trip_and_mutations(workdir, data):
    text, want = data.draw(csv_files(), label="csv")
    p = _write(workdir, "t.csv", text.encode())
    if want["extra"]:
        with pytest.raises(ValueError, match="'demand'") as info:
            read_csv(p, format=want["format"])
        assert p.name in str(info.value)
    inst = read_csv(p, format=want["format"], ignore_columns=want["extra"])
    kind = want["kind"]
    assert inst.metric == {"xy": "euclidean", "latlon": "haversine", "matrix": "explicit"}[kind], text
    got = inst.weights if kind == "matrix" else inst.coords
    np.testing.assert_array_equal(got, want["values"])
    assert inst.meta.get("labels") == want["labels"]
    if want["format"] == "auto":
        assert sj.resolve_instance(p, ignore_columns=want["extra"]).n == inst.n
    p.write_bytes(data.draw(mutations(text.encode()), label="mutated"))
    _instance_or_named_error(p, data.draw(st.sampled_from(["read_csv", "resolve_instance"])))
    _instance_or_named_error(p, "read_csv", format=data.draw(st.sampled_from(["xy", "latlon", "matrix"])))


_SUFFIXES = st.sampled_from(
    [(".tsp", "load_tsplib"), (".tsp.gz", "load_tsplib"), (".tsp", "resolve_instance")]
)
_CSV_SUFFIXES = st.sampled_from([(".csv", "read_csv"), (".csv", "resolve_instance")])
_BYTES = (
    st.binary(max_size=300)
    | st.text(max_size=200).map(str.encode)
    | st.binary(max_size=100).map(gzip.compress)
    | st.text(string.digits + " \n.-:,ENODIMSTX", max_size=200).map(str.encode)
)


@settings(PROFILE)
@given(where=_SUFFIXES | _CSV_SUFFIXES, data=_BYTES)
@example(where=(".tsp.gz", "load_tsplib"), data=gzip.compress(b"NAME : x\n")[:-4])  # truncated: EOFError
@example(where=(".tsp.gz", "load_tsplib"), data=gzip.compress(b"NAME : x\n") + b"junk")  # BadGzipFile
@example(where=(".csv", "read_csv"), data="x,y\ncafé,1\n".encode("latin-1"))  # UnicodeDecodeError
@example(where=(".csv", "read_csv"), data=b"x,y\n\x00,1\n")  # csv.Error: line contains NUL
def test_random_bytes(workdir, where, data):
    """Any bytes under any suffix: an Instance or a ValueError naming the file."""
    _random_bytes(workdir, where[0], where[1], data)


@settings(PROFILE)
@given(data=st.data())
def test_tsplib_round_trip_and_mutations(workdir, data):
    """A written TSPLIB file reads back exactly; any mutation of it reads or is a named ValueError."""
    _tsplib_round_trip_and_mutations(workdir, data)


@settings(PROFILE)
@given(data=st.data())
def test_csv_round_trip_and_mutations(workdir, data):
    """A valid CSV (x,y / lat,lon / matrix) reads back exactly under auto detection (or the format
    an ambiguous headerless table needs); any mutation reads or is a named ValueError."""
    _csv_round_trip_and_mutations(workdir, data)


@pytest.mark.slow
@settings(LONG)
@given(where=_SUFFIXES | _CSV_SUFFIXES, data=_BYTES)
def test_random_bytes_long(workdir, where, data):
    """test_random_bytes with the long profile."""
    _random_bytes(workdir, where[0], where[1], data)


@pytest.mark.slow
@settings(LONG)
@given(data=st.data())
def test_tsplib_round_trip_and_mutations_long(workdir, data):
    """test_tsplib_round_trip_and_mutations with the long profile."""
    _tsplib_round_trip_and_mutations(workdir, data)


@pytest.mark.slow
@settings(LONG)
@given(data=st.data())
def test_csv_round_trip_and_mutations_long(workdir, data):
    """test_csv_round_trip_and_mutations with the long profile."""
    _csv_round_trip_and_mutations(workdir, data)
