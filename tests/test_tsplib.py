"""TSPLIB95 reader: the library folder, each distance type, each explicit format, bad input."""

from __future__ import annotations

import gzip
import os
import re
import time
from pathlib import Path

import numpy as np
import pytest

import sine_jax as sj
from sine_jax.problem.tsplib import (
    EDGE_WEIGHT_FORMATS,
    TSPLIBError,
    data_dirs,
    load_tour,
    load_tsplib,
    parse_tsplib,
    write_tsplib,
)

DIRS = [d for d in data_dirs() if d.is_dir()]
TSP_FILES = sorted(p for d in DIRS for p in d.glob("*.tsp"))
TOUR_FILES = sorted(p for d in DIRS for p in d.glob("*.opt.tour"))
needs_data = pytest.mark.skipif(not TSP_FILES, reason="no TSPLIB folder ($SINE_JAX_DATA or ../shared/tsplib)")


def _best() -> dict[str, float]:
    out = {}
    for d in DIRS:
        f = d / "bestSolutions.txt"
        if f.is_file():
            for line in f.read_text().splitlines():
                if ":" in line:
                    name, value = line.split(":", 1)
                    out[name.strip()] = float(value.split()[0])
    return out


def _write(tmp_path: Path, text: str, name: str = "t.tsp") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def _tsp(ewt: str, body: str, n: int, extra: str = "") -> str:
    return f"NAME : t\nTYPE : TSP\nDIMENSION : {n}\nEDGE_WEIGHT_TYPE : {ewt}\n{extra}{body}EOF\n"


def _coords_text(ewt: str, xy) -> str:
    rows = "".join(f"{i + 1} {x} {y}\n" for i, (x, y) in enumerate(xy))
    return _tsp(ewt, "NODE_COORD_SECTION\n" + rows, len(xy))


def _held_karp(d: np.ndarray) -> float:
    """Optimal closed-tour length by dynamic programming (small n only)."""
    m = d.shape[0] - 1
    full = 1 << m
    dp = np.full((full, m), np.inf)
    dp[1 << np.arange(m), np.arange(m)] = d[0, 1:]
    inner = d[1:, 1:]
    bits = 1 << np.arange(m)
    for s in range(1, full):
        best = (dp[s][:, None] + inner).min(0)
        free = np.flatnonzero((s & bits) == 0)
        t = s | bits[free]
        dp[t, free] = np.minimum(dp[t, free], best[free])
    return float((dp[full - 1] + d[1:, 0]).min())


# ----------------------------------------------------------------------------- the folder
@needs_data
@pytest.mark.parametrize("tour_path", TOUR_FILES, ids=lambda p: p.name)
def test_opt_tour_length_equals_published_optimum(tour_path):
    """Every .opt.tour, measured with rounding='tsplib' via Instance.pair, has the optimum of
    bestSolutions.txt."""
    name = tour_path.name[: -len(".opt.tour")]
    best = _best()
    if name not in best:
        pytest.skip(f"{name} not in bestSolutions.txt")
    inst = load_tsplib(tour_path.with_name(name + ".tsp"), rounding="tsplib")
    tour = load_tour(tour_path)
    assert sorted(tour.tolist()) == list(range(inst.n))
    length = inst.pair(tour, np.roll(tour, -1)).sum()
    assert length == best[name]
    assert "dist" not in inst.__dict__


@needs_data
def test_every_tsp_file_parses_quickly_without_dense_matrix():
    """Every .tsp in the folder parses to n == DIMENSION, builds no dense matrix, all in a few seconds."""
    start = time.perf_counter()
    for p in TSP_FILES:
        inst = load_tsplib(p)
        dim = int(re.search(r"^DIMENSION\s*:\s*(\d+)", p.read_text(), re.M).group(1))
        assert inst.n == dim, p.name
        assert "dist" not in inst.__dict__
        assert inst.name == p.stem
        assert inst.meta["TYPE"].startswith("TSP")
    elapsed = time.perf_counter() - start
    print(f"parsed {len(TSP_FILES)} TSPLIB files in {elapsed:.2f} s")
    assert elapsed < 15.0


@needs_data
def test_name_lookup_in_data_dirs(monkeypatch, tmp_path):
    """A bare name resolves through $SINE_JAX_DATA (os.pathsep-separated, suffixes '', .tsp, .tsp.gz)."""
    src = TSP_FILES[0]
    (tmp_path / "zipped.tsp.gz").write_bytes(gzip.compress(src.read_bytes()))
    monkeypatch.setenv("SINE_JAX_DATA", f"{tmp_path}{os.pathsep}{src.parent}")
    a = sj.load_tsplib(src.stem)
    b = sj.load_tsplib("zipped")
    assert b.name == "zipped" and a.n == b.n and a.content_hash() == b.content_hash()
    if TOUR_FILES:
        t = TOUR_FILES[0]
        monkeypatch.setenv("SINE_JAX_DATA", str(t.parent))
        assert np.array_equal(sj.load_tour(t.name[: -len(".opt.tour")]), load_tour(t))


def test_missing_file_names_searched_folders(monkeypatch, tmp_path):
    """An unknown name raises FileNotFoundError listing the searched folders."""
    monkeypatch.setenv("SINE_JAX_DATA", str(tmp_path))
    with pytest.raises(FileNotFoundError, match=re.escape(str(tmp_path))):
        load_tsplib("no_such_instance_xyz")


def test_gzip_and_header_without_space(tmp_path):
    """A gzip file with 'KEY: value' headers (no space before the colon) and CRLF line ends parses."""
    text = (
        "NAME: g\r\nTYPE: TSP\r\nDIMENSION: 2\r\nEDGE_WEIGHT_TYPE: EUC_2D\r\n"
        "NODE_COORD_SECTION\r\n1 0 0\r\n2 3 4\r\nEOF\r\n"
    )
    p = tmp_path / "g.tsp.gz"
    p.write_bytes(gzip.compress(text.encode()))
    inst = load_tsplib(p)
    assert inst.name == "g" and inst.n == 2 and inst.pair(0, 1) == 5.0
    assert inst.meta["NAME"] == "g" and inst.meta["EDGE_WEIGHT_TYPE"] == "EUC_2D"


def test_header_fields_in_meta_and_shuffled_ids(tmp_path):
    """Header fields land in meta (repeated COMMENTs joined); node ids out of order are sorted."""
    text = (
        "NAME : m\nCOMMENT : first\nCOMMENT : second\nTYPE : TSP\nDIMENSION : 3\n"
        "EDGE_WEIGHT_TYPE : EUC_2D\nNODE_COORD_SECTION\n3 6 8\n1 0 0\n2 3 4\nEOF\n"
    )
    inst = load_tsplib(_write(tmp_path, text))
    assert inst.meta["COMMENT"] == "first\nsecond"
    assert inst.coords.tolist() == [[0, 0], [3, 4], [6, 8]]


def test_fixed_edges_section(tmp_path):
    """FIXED_EDGES_SECTION (terminated by -1) is kept 0-based in meta['FIXED_EDGES']."""
    text = _tsp("EUC_2D", "FIXED_EDGES_SECTION\n1 3\n-1\nNODE_COORD_SECTION\n1 0 0\n2 1 0\n3 2 0\n", 3)
    inst = load_tsplib(_write(tmp_path, text))
    assert inst.meta["FIXED_EDGES"].tolist() == [[0, 2]]


# ----------------------------------------------------------------------------- distances
COORD_CASES = [
    # type, coordinates, pairs, tsplib values, exact values (all hand-computed from the spec)
    ("EUC_2D", [(0, 0), (3, 4), (1, 1)], [(0, 1), (0, 2), (1, 2)], [5, 1, 4], [5, np.sqrt(2), np.sqrt(13)]),
    ("CEIL_2D", [(0, 0), (3, 4), (1, 1)], [(0, 1), (0, 2), (1, 2)], [5, 2, 4], [5, np.sqrt(2), np.sqrt(13)]),
    ("MAN_2D", [(0, 0), (1.2, 2.1), (3, 4)], [(0, 1), (0, 2), (1, 2)], [3, 7, 4], [3.3, 7, 3.7]),
    ("MAX_2D", [(0, 0), (1.5, 1.4), (3, 4.6)], [(0, 1), (0, 2), (1, 2)], [2, 5, 3], [1.5, 4.6, 3.2]),
    # ATT: r = sqrt((dx²+dy²)/10), d = nint(r), +1 when nint(r) < r.
    (
        "ATT",
        [(0, 0), (10, 0), (0, 20), (30, 10)],
        [(0, 1), (0, 2), (0, 3)],
        [4, 7, 10],
        [np.sqrt(10), np.sqrt(40), 10.0],
    ),
    # GEO: DDD.MM; 0°30' of arc, 1° and 0°59' (a case where nint-ing the degrees would give 36).
    (
        "GEO",
        [(0, 0), (0.30, 0), (0, 1.0), (0, 0.59)],
        [(0, 1), (0, 2), (0, 3)],
        [56, 112, 110],
        [6378.388 * 3.141592 * 0.5 / 180, 6378.388 * 3.141592 / 180, 6378.388 * 3.141592 * (59 / 60) / 180],
    ),
]


@pytest.mark.parametrize("ewt,xy,pairs,tsplib,exact", COORD_CASES, ids=[c[0] for c in COORD_CASES])
def test_coordinate_distance_types_both_roundings(tmp_path, ewt, xy, pairs, tsplib, exact):
    """Each coordinate EDGE_WEIGHT_TYPE gives the spec's integers (tsplib) and the real value (exact)."""
    p = _write(tmp_path, _coords_text(ewt, xy))
    i, j = np.array(pairs).T
    t = load_tsplib(p, rounding="tsplib")
    e = load_tsplib(p, rounding="exact")
    assert t.pair(i, j).tolist() == tsplib
    np.testing.assert_allclose(e.pair(i, j), exact, rtol=1e-12)
    np.testing.assert_array_equal(t.dist[i, j], tsplib)
    np.testing.assert_array_equal(np.diag(t.dist), 0)


def test_geo_optima_burma14_ulysses16():
    """GEO with rounding='tsplib' reproduces the published optima of burma14 (3323) and ulysses16 (6859)."""
    burma14 = [(16.47, 96.10), (16.47, 94.44), (20.09, 92.54), (22.39, 93.37), (25.23, 97.24),
               (22.00, 96.05), (20.47, 97.02), (17.20, 96.29), (16.30, 97.38), (14.05, 98.12),
               (16.53, 97.38), (21.52, 95.59), (19.41, 97.13), (20.09, 94.55)]  # fmt: skip
    ulysses16 = [(38.24, 20.42), (39.57, 26.15), (40.56, 25.32), (36.26, 23.12), (33.48, 10.54),
                 (37.56, 12.19), (38.42, 13.11), (37.52, 20.44), (41.23, 9.10), (41.17, 13.05),
                 (36.08, -5.21), (38.47, 15.13), (38.15, 15.35), (37.51, 15.17), (35.49, 14.32),
                 (39.36, 19.56)]  # fmt: skip
    for xy, opt in ((burma14, 3323), (ulysses16, 6859)):
        inst = parse_tsplib(_coords_text("GEO", xy), rounding="tsplib")
        assert _held_karp(inst.dist) == opt


MATRIX = np.array([[0, 1, 2, 3], [1, 0, 4, 5], [2, 4, 0, 6], [3, 5, 6, 0]], dtype=float)
# Each format written out by hand from MATRIX (column formats read column by column).
EXPLICIT_CASES = {
    "FULL_MATRIX": "0 1 2 3\n1 0 4 5\n2 4 0 6\n3 5 6 0",
    "UPPER_ROW": "1 2 3\n4 5\n6",
    "LOWER_ROW": "1\n2 4\n3 5 6",
    "UPPER_DIAG_ROW": "0 1 2 3\n0 4 5\n0 6\n0",
    "LOWER_DIAG_ROW": "0\n1 0\n2 4 0\n3 5 6 0",
    "UPPER_COL": "1\n2 4\n3 5 6",
    "LOWER_COL": "1 2 3\n4 5\n6",
    "UPPER_DIAG_COL": "0\n1 0\n2 4 0\n3 5 6 0",
    "LOWER_DIAG_COL": "0 1 2 3\n0 4 5\n0 6\n0",
}


@pytest.mark.parametrize("fmt", EDGE_WEIGHT_FORMATS)
@pytest.mark.parametrize("rounding", ["exact", "tsplib"])
def test_explicit_formats(tmp_path, fmt, rounding):
    """All nine EDGE_WEIGHT_FORMATs of one symmetric 4×4 matrix read back the same matrix."""
    body = f"EDGE_WEIGHT_SECTION\n{EXPLICIT_CASES[fmt]}\n"
    inst = load_tsplib(_write(tmp_path, _tsp("EXPLICIT", body, 4, f"EDGE_WEIGHT_FORMAT : {fmt}\n")), rounding)
    assert inst.metric == "explicit" and inst.coords is None
    np.testing.assert_array_equal(inst.dist, MATRIX)
    assert inst.pair(1, 3) == 5


def test_explicit_diagonal_zeroed_and_display_coords(tmp_path):
    """Explicit diagonals (e.g. 9999) become 0, several weights per line, DISPLAY_DATA → coords."""
    body = (
        "EDGE_WEIGHT_SECTION\n9999 1 2 3 1 9999 4 5\n2 4 9999 6 3 5 6 9999\n"
        "DISPLAY_DATA_SECTION\n1 0 0\n2 1 0\n3 1 1\n4 0 1\n"
    )
    extra = "EDGE_WEIGHT_FORMAT: FULL_MATRIX\nDISPLAY_DATA_TYPE: TWOD_DISPLAY\n"
    inst = load_tsplib(_write(tmp_path, _tsp("EXPLICIT", body, 4, extra)))
    np.testing.assert_array_equal(inst.weights, MATRIX)
    assert inst.coords.tolist() == [[0, 0], [1, 0], [1, 1], [0, 1]]


def test_write_tsplib_round_trip(tmp_path):
    """write_tsplib then load_tsplib gives back the coordinates and the explicit weights."""
    a = sj.generators.uniform(7, seed=2)
    b = load_tsplib(write_tsplib(tmp_path / "u.tsp.gz", a))
    np.testing.assert_array_equal(a.coords, b.coords)
    m = sj.Instance.from_matrix(MATRIX, coords=np.zeros((4, 2)))
    m2 = load_tsplib(write_tsplib(tmp_path / "m.tsp", m))
    np.testing.assert_array_equal(m2.weights, MATRIX)


# ----------------------------------------------------------------------------- tours
def test_load_tour_several_ids_per_line_and_eof_terminated(tmp_path):
    """TOUR_SECTION: several ids per line, ends at -1 or EOF, 0-based result, partial tours allowed."""
    a = _write(
        tmp_path, "NAME : a\nTYPE : TOUR\nDIMENSION : 4\nTOUR_SECTION\n1 3\n2 4 -1\n-1\nEOF\n", "a.tour"
    )
    b = _write(tmp_path, "NAME: b\nTYPE: TOUR\nTOUR_SECTION\n4\n2\n1\n3\nEOF\n", "b.tour")
    assert load_tour(a).tolist() == [0, 2, 1, 3]
    assert load_tour(b).tolist() == [3, 1, 0, 2]
    partial = _write(tmp_path, "TYPE : TOUR\nDIMENSION : 9\nTOUR_SECTION\n9 2\n-1\nEOF\n", "c.tour")
    assert load_tour(partial).tolist() == [8, 1]  # one robot's tour: fewer nodes than DIMENSION


def test_load_tour_bad_input(tmp_path):
    """A tour with a repeated node, an id beyond DIMENSION, a non-integer or a non-TOUR TYPE raises."""
    cases = {
        "appears more than once": "TYPE : TOUR\nTOUR_SECTION\n1 2 2\n-1\n",
        r"outside \[1, 3\]": "TYPE : TOUR\nDIMENSION : 3\nTOUR_SECTION\n1 2 4\n-1\n",
        "non-integer token '2.5'": "TYPE : TOUR\nTOUR_SECTION\n1 2.5 3\n-1\n",
        "TYPE: expected 'TOUR'": "TYPE : TSP\nTOUR_SECTION\n1 2 3\n-1\n",
    }
    for k, (msg, text) in enumerate(cases.items()):
        with pytest.raises(ValueError, match=msg):
            load_tour(_write(tmp_path, text, f"{k}.tour"))


# ----------------------------------------------------------------------------- bad input
GOOD_COORDS = "NODE_COORD_SECTION\n1 0 0\n2 3 4\n3 6 8\n"


def _raises(tmp_path, text, match):
    p = _write(tmp_path, text)
    with pytest.raises(ValueError, match=match) as info:
        load_tsplib(p)
    assert isinstance(info.value, TSPLIBError)
    assert str(p) in str(info.value)  # the message names the file


def test_bad_missing_dimension(tmp_path):
    """A file without DIMENSION is rejected, naming the field."""
    _raises(tmp_path, "NAME : x\nTYPE : TSP\nEDGE_WEIGHT_TYPE : EUC_2D\n" + GOOD_COORDS, "DIMENSION: missing")


def test_bad_dimension_value(tmp_path):
    """A non-integer DIMENSION is rejected, naming the value."""
    _raises(tmp_path, _tsp("EUC_2D", GOOD_COORDS, "three"), "DIMENSION: .*'three'")


def test_bad_truncated_coordinates(tmp_path):
    """Fewer coordinates than DIMENSION announces is reported as truncated."""
    _raises(
        tmp_path,
        _tsp("EUC_2D", "NODE_COORD_SECTION\n1 0 0\n2 3 4\n3 6\n", 3),
        "NODE_COORD_SECTION: truncated",
    )


def test_bad_truncated_weights(tmp_path):
    """Fewer explicit weights than the format needs is reported as truncated."""
    text = _tsp("EXPLICIT", "EDGE_WEIGHT_SECTION\n1 2 3 4 5\n", 4, "EDGE_WEIGHT_FORMAT : UPPER_ROW\n")
    _raises(tmp_path, text, "EDGE_WEIGHT_SECTION: truncated.*expected 6, got 5")


def test_bad_non_numeric_token(tmp_path):
    """A non-numeric token is named with its line number."""
    _raises(tmp_path, _tsp("EUC_2D", "NODE_COORD_SECTION\n1 0 0\n2 3 x4\n3 6 8\n", 3), r"line 7: .*'x4'")


def test_bad_unknown_edge_weight_type(tmp_path):
    """An unknown EDGE_WEIGHT_TYPE is named."""
    _raises(tmp_path, _tsp("EUC_7D", GOOD_COORDS, 3), "EDGE_WEIGHT_TYPE: unknown type 'EUC_7D'")


def test_bad_unsupported_edge_weight_type(tmp_path):
    """EUC_3D is a spec type this reader does not support; the message says so."""
    _raises(tmp_path, _tsp("EUC_3D", GOOD_COORDS, 3), "EDGE_WEIGHT_TYPE: 'EUC_3D' is unsupported")


def test_bad_unknown_edge_weight_format(tmp_path):
    """An unknown EDGE_WEIGHT_FORMAT is named."""
    text = _tsp("EXPLICIT", "EDGE_WEIGHT_SECTION\n1 2 3\n", 3, "EDGE_WEIGHT_FORMAT : DIAGONAL_SOUP\n")
    _raises(tmp_path, text, "EDGE_WEIGHT_FORMAT: unknown format 'DIAGONAL_SOUP'")


@pytest.mark.parametrize("ptype", ["ATSP", "CVRP", "HCP", "SOP", "TOUR"])
def test_bad_problem_type(tmp_path, ptype):
    """TYPE other than TSP (ATSP, CVRP, HCP, SOP, TOUR) is rejected, naming the value."""
    text = f"NAME : x\nTYPE : {ptype}\nDIMENSION : 3\nEDGE_WEIGHT_TYPE : EUC_2D\n{GOOD_COORDS}EOF\n"
    _raises(tmp_path, text, f"TYPE: '{ptype}' is not supported")


def test_bad_nan_coordinate(tmp_path):
    """A NaN coordinate is rejected, naming the node."""
    _raises(
        tmp_path, _tsp("EUC_2D", "NODE_COORD_SECTION\n1 0 0\n2 nan 4\n3 6 8\n", 3), "node 2 has a non-finite"
    )


def test_bad_negative_weight(tmp_path):
    """A negative explicit weight is rejected, naming the nodes."""
    text = _tsp("EXPLICIT", "EDGE_WEIGHT_SECTION\n1 -2 3\n", 3, "EDGE_WEIGHT_FORMAT : UPPER_ROW\n")
    _raises(tmp_path, text, "negative weight -2 between nodes 1 and 3")


def test_bad_asymmetric_full_matrix(tmp_path):
    """An asymmetric FULL_MATRIX is rejected (only symmetric TSP), naming both entries."""
    text = _tsp(
        "EXPLICIT", "EDGE_WEIGHT_SECTION\n0 1 2\n1 0 3\n2 4 0\n", 3, "EDGE_WEIGHT_FORMAT : FULL_MATRIX\n"
    )
    _raises(tmp_path, text, r"asymmetric: d\[2\]\[3\] = 3 but d\[3\]\[2\] = 4 \(1-based")
    # values that agree to 6 digits are still printed apart (not "is 1 but ... is 1")
    text = _tsp(
        "EXPLICIT",
        "EDGE_WEIGHT_SECTION\n0 1 2\n1.0000001 0 3\n2 3 0\n",
        3,
        "EDGE_WEIGHT_FORMAT : FULL_MATRIX\n",
    )
    _raises(tmp_path, text, r"d\[1\]\[2\] = 1 but d\[2\]\[1\] = 1\.0000001 ")


def test_bad_duplicate_node_id(tmp_path):
    """A node id used twice in NODE_COORD_SECTION is rejected."""
    _raises(
        tmp_path,
        _tsp("EUC_2D", "NODE_COORD_SECTION\n1 0 0\n1 3 4\n3 6 8\n", 3),
        "node id 1 appears more than once",
    )


def test_bad_missing_section_and_garbage_header(tmp_path):
    """A missing NODE_COORD_SECTION and a header line without a colon are both named."""
    _raises(tmp_path, _tsp("EUC_2D", "", 3), "NODE_COORD_SECTION: missing")
    _raises(tmp_path, "NAME x\nTYPE : TSP\n", "expected a 'KEY: value' header line")


def test_bad_rounding_argument(tmp_path):
    """An unknown rounding is rejected before reading."""
    with pytest.raises(ValueError, match="rounding"):
        load_tsplib(_write(tmp_path, _tsp("EUC_2D", GOOD_COORDS, 3)), rounding="floor")


def test_duplicate_points_are_legal(tmp_path):
    """Two nodes at the same place parse, with distance 0 under both roundings."""
    p = _write(tmp_path, _tsp("EUC_2D", "NODE_COORD_SECTION\n1 1 1\n2 1 1\n3 4 5\n", 3))
    for rounding in ("exact", "tsplib"):
        inst = load_tsplib(p, rounding)
        assert inst.pair(0, 1) == 0 and inst.dist[0, 2] == 5


# ----------------------------------------------------------------------------- bytes on disk
def _gz_bytes() -> bytes:
    return gzip.compress(_tsp("EUC_2D", GOOD_COORDS, 3).encode())


def test_bad_truncated_gzip(tmp_path):
    """A truncated .tsp.gz is a TSPLIBError naming the file (not an EOFError)."""
    p = tmp_path / "cut.tsp.gz"
    data = _gz_bytes()
    for cut in (len(data) - 1, len(data) - 9, len(data) // 2, 3):
        p.write_bytes(data[:cut])
        with pytest.raises(TSPLIBError, match=r"cut\.tsp\.gz: gzip: (truncated|corrupt)"):
            load_tsplib(p)


def test_bad_gzip_trailing_garbage_and_corruption(tmp_path):
    """Garbage after the gzip stream, or a flipped byte in it, is a TSPLIBError naming the file;
    a second gzip member and zero padding are legal."""
    p = tmp_path / "g.tsp.gz"
    data = _gz_bytes()
    p.write_bytes(data + b"garbage")
    with pytest.raises(TSPLIBError, match=r"g\.tsp\.gz: gzip: 7 bytes of trailing garbage"):
        load_tsplib(p)
    flipped = bytearray(data)
    flipped[len(data) // 2] ^= 0xFF
    p.write_bytes(bytes(flipped))
    with pytest.raises(TSPLIBError, match=r"g\.tsp\.gz: gzip: corrupt"):
        load_tsplib(p)
    half = _tsp("EUC_2D", GOOD_COORDS, 3).encode()
    p.write_bytes(gzip.compress(half[:40]) + gzip.compress(half[40:]) + b"\0" * 8)
    assert load_tsplib(p).n == 3


def test_bom_and_cr_only_line_ends(tmp_path):
    """A UTF-8 BOM before the first keyword is stripped; CR-only line ends parse like LF."""
    text = _tsp("EUC_2D", GOOD_COORDS, 3)
    p = tmp_path / "b.tsp"
    p.write_bytes(b"\xef\xbb\xbf" + text.encode())
    assert load_tsplib(p).dist[0, 2] == 10
    p.write_bytes(gzip.compress(b"\xef\xbb\xbf" + text.encode()))
    assert load_tsplib(p).n == 3
    p.write_bytes(text.replace("\n", "\r").encode())
    inst = load_tsplib(p)
    assert inst.n == 3 and inst.meta["NAME"] == "t" and inst.dist[0, 1] == 5
    assert parse_tsplib("\ufeff" + text.replace("\n", "\r")).n == 3
    bad = text.replace("\n", "\r").replace("1 0 0", "1 0 x")
    with pytest.raises(TSPLIBError, match="line 6: NODE_COORD_SECTION: non-numeric token 'x'"):
        parse_tsplib(bad)


def test_bad_conflicting_repeated_header_field(tmp_path):
    """A header field given twice with different values is ambiguous; the same value twice is fine."""
    text = _tsp("EUC_2D", GOOD_COORDS, 3)
    _raises(
        tmp_path, text.replace("DIMENSION : 3\n", "DIMENSION : 3\nDIMENSION : 4\n"), "DIMENSION given twice"
    )
    p = _write(tmp_path, text.replace("DIMENSION : 3\n", "DIMENSION : 3\nDIMENSION: 3\n"))
    assert load_tsplib(p).n == 3


def test_bad_huge_integer_tokens(tmp_path):
    """An id too large for int64 in FIXED_EDGES_SECTION or TOUR_SECTION is a TSPLIBError."""
    big = "9" * 30
    text = _tsp("EUC_2D", GOOD_COORDS + f"FIXED_EDGES_SECTION\n1 {big}\n-1\n", 3)
    _raises(tmp_path, text, "FIXED_EDGES_SECTION")
    p = tmp_path / "x.tour"
    p.write_text(f"TYPE : TOUR\nDIMENSION : 3\nTOUR_SECTION\n1\n{big}\n-1\nEOF\n")
    with pytest.raises(TSPLIBError, match=r"x\.tour: line 5: TOUR_SECTION"):
        load_tour(p)
