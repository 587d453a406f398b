"""Solution JSON, per-robot TSPLIB tours, CSV readers, generators and resolve_instance."""

from __future__ import annotations

import json

import numpy as np
import pytest

import sine_jax as sj
from sine_jax.problem import generators
from sine_jax.problem.csv import read_csv


def _routes(prob: sj.Problem, seed: int = 0) -> list[np.ndarray]:
    """A random feasible solution: the targets shuffled and cut into m non-empty routes."""
    rng = np.random.default_rng(seed)
    t = rng.permutation(prob.targets)
    cuts = np.sort(rng.choice(np.arange(1, t.size), prob.n_robots - 1, replace=False))
    return np.split(t, cuts)


PROBLEMS = {
    "free": lambda inst: sj.Problem(inst, 3),
    "shared": lambda inst: sj.Problem(inst, 3, depots=0),
    "per_robot": lambda inst: sj.Problem(inst, 3, depots=[0, 5, 7]),
}


# ----------------------------------------------------------------------------- JSON
@pytest.mark.parametrize("mode", PROBLEMS)
def test_solution_json_round_trip(tmp_path, mode):
    """write_solution_json records evaluate()'s scores; read_solution_json gives the routes back."""
    prob = PROBLEMS[mode](sj.generators.uniform(20, seed=1))
    routes = _routes(prob)
    rec = sj.write_solution_json(
        tmp_path / "out" / "sol.json",
        prob,
        routes,
        lam=0.5,
        parameters={"alpha": np.float32(1.5)},
        seed=np.int64(3),
        algorithm="sine",
        history=np.arange(3.0),
    )
    ev = sj.evaluate(prob, routes, lam=0.5)
    back = sj.read_solution_json(tmp_path / "out" / "sol.json", problem=prob)
    assert rec["mode"] == mode and back["seed"] == 3 and back["parameters"] == {"alpha": 1.5}
    assert back["algorithm"] == "sine" and back["history"] == [0.0, 1.0, 2.0]
    np.testing.assert_allclose(back["lengths"], ev.lengths)
    assert back["total"] == ev.total and back["max"] == ev.max and back["objective"] == ev.objective
    assert [r.tolist() for r in back["routes"]] == [r.tolist() for r in routes]
    assert back["instance"]["name"] == "uniform-20-s1"


def test_solution_json_rejects_bad_input(tmp_path):
    """Infeasible routes, reserved info keys, foreign files and mismatching problems raise ValueError."""
    prob = sj.Problem(sj.generators.uniform(10), 2)
    routes = _routes(prob)
    with pytest.raises(ValueError, match="not visited"):
        sj.write_solution_json(tmp_path / "a.json", prob, [routes[0], routes[1][1:]])
    with pytest.raises(ValueError, match="reserved"):
        sj.write_solution_json(tmp_path / "a.json", prob, routes, total=3)
    (tmp_path / "b.json").write_text(json.dumps({"format": "other"}))
    with pytest.raises(ValueError, match="format"):
        sj.read_solution_json(tmp_path / "b.json")
    sj.write_solution_json(tmp_path / "c.json", prob, routes)
    with pytest.raises(ValueError, match=r"instance.n"):
        sj.read_solution_json(tmp_path / "c.json", problem=sj.Problem(sj.generators.uniform(11), 2))
    with pytest.raises(ValueError, match=r"instance.hash"):
        sj.read_solution_json(tmp_path / "c.json", problem=sj.Problem(sj.generators.uniform(10, seed=4), 2))


def test_solution_json_non_finite_values_become_null(tmp_path):
    """NaN / inf in run info are written as JSON null (the file stays strict JSON)."""
    prob = sj.Problem(sj.generators.uniform(6), 2)
    sj.write_solution_json(tmp_path / "s.json", prob, _routes(prob), runtime=float("nan"), best=np.inf)
    rec = json.loads((tmp_path / "s.json").read_text())
    assert rec["runtime"] is None and rec["best"] is None


# ----------------------------------------------------------------------------- tours
@pytest.mark.parametrize("mode", PROBLEMS)
def test_write_tours_round_trip(tmp_path, mode):
    """write_tours writes one TOUR file per robot, depot first, that load_tour reads back."""
    prob = PROBLEMS[mode](sj.generators.uniform(12, seed=2))
    routes = _routes(prob, seed=5)
    paths = sj.write_tours(tmp_path / "tours", prob, routes, prefix="run")
    assert [p.name for p in paths] == [f"run.robot{k}.tour" for k in range(3)]
    dep = prob.robot_depots
    for k, (p, r) in enumerate(zip(paths, routes, strict=True)):
        text = p.read_text()
        assert text.rstrip().endswith("-1\nEOF") and "TYPE : TOUR" in text
        want = r.tolist() if dep is None else [int(dep[k]), *r.tolist()]
        assert sj.load_tour(p).tolist() == want
        assert text.split("TOUR_SECTION\n")[1].split("\n")[0] == str(want[0] + 1)  # 1-based


# ----------------------------------------------------------------------------- CSV
def test_read_csv_coords_variants(tmp_path):
    """x,y CSVs with or without header, with a label column, ';' or whitespace separated, all parse."""
    want = [[0.0, 0.0], [3.0, 4.0], [6.5, 8.0]]
    files = {
        "plain.csv": "0,0\n3,4\n6.5,8\n",
        "header.csv": "x,y\n0,0\n3,4\n6.5,8\n",
        "labels.csv": "name;y;x\na;0;0\nb;4;3\nc;8;6.5\n",
        "noheader3.csv": "# comment\n1,0,0\n2,3,4\n3,6.5,8\n",
        "spaces.txt": "0 0\n3 4\n6.5 8\n",
    }
    for fname, text in files.items():
        (tmp_path / fname).write_text(text)
        inst = sj.read_csv_coords(tmp_path / fname)
        assert inst.coords.tolist() == want, fname
        assert inst.name == fname.split(".")[0]
    assert sj.read_csv_coords(tmp_path / "labels.csv").meta["labels"] == ["a", "b", "c"]
    assert sj.read_csv_coords(tmp_path / "header.csv", metric="manhattan").pair(0, 1) == 7


def test_read_csv_latlon(tmp_path):
    """lat/lon columns (any order, with labels) give a haversine instance in metres."""
    (tmp_path / "ll.csv").write_text("station,lon,lat\nA,0,0\nB,1,0\n")
    inst = sj.read_csv_latlon(tmp_path / "ll.csv")
    assert inst.metric == "haversine" and inst.coords.tolist() == [[0, 0], [0, 1]]
    np.testing.assert_allclose(inst.pair(0, 1), np.radians(1) * 6_371_008.8)
    assert read_csv(tmp_path / "ll.csv").metric == "haversine"
    (tmp_path / "bad.csv").write_text("lat,lon\n95,0\n0,0\n")
    with pytest.raises(ValueError, match="latitude of node 0 is 95"):
        sj.read_csv_latlon(tmp_path / "bad.csv")


def test_read_csv_matrix(tmp_path):
    """A square CSV matrix, bare or with header row and label column, gives an explicit instance."""
    m = [[0, 1, 2], [1, 0, 3], [2, 3, 0]]
    (tmp_path / "bare.csv").write_text("\n".join(",".join(map(str, r)) for r in m))
    (tmp_path / "lab.csv").write_text(
        ",a,b,c\n" + "\n".join(k + "," + ",".join(map(str, r)) for k, r in zip("abc", m, strict=True))
    )
    for f in ("bare.csv", "lab.csv"):
        inst = sj.read_csv_matrix(tmp_path / f)
        assert inst.metric == "explicit" and inst.dist.tolist() == m
    assert sj.read_csv_matrix(tmp_path / "lab.csv").meta["labels"] == ["a", "b", "c"]
    (tmp_path / "asym.csv").write_text("0,1\n2,0\n")
    with pytest.raises(ValueError, match="asymmetric"):
        sj.read_csv_matrix(tmp_path / "asym.csv")


def test_read_csv_bad_input(tmp_path):
    """Non-numeric cells, ragged rows, unknown headers and non-square matrices name the line."""
    cases = {
        "line 3: y: non-numeric value 'abc'": ("coords", "x,y\n0,0\n1,abc\n"),
        "line 2: expected 2 columns": ("coords", "x,y\n0,0,5\n"),
        "header: expected columns 'x' and 'y'": ("coords", "a,b,c\n1,2,3\n"),
        "expected 2 .* or 3": ("coords", "1,2,3,4\n"),
        "expected 2 \\(square\\)": ("matrix", "0,1,2\n1,0,3\n"),
    }
    for k, (msg, (kind, text)) in enumerate(cases.items()):
        p = tmp_path / f"{k}.csv"
        p.write_text(text)
        reader = sj.read_csv_coords if kind == "coords" else sj.read_csv_matrix
        with pytest.raises(ValueError, match=msg):
            reader(p)


# ----------------------------------------------------------------------------- generators
def test_generators_are_seeded_and_named():
    """Same seed ⇒ same points; names encode the spec (seed 0 omitted)."""
    a, b, c = generators.uniform(50, seed=3), generators.uniform(50, seed=3), generators.uniform(50)
    assert np.array_equal(a.coords, b.coords) and not np.array_equal(a.coords, c.coords)
    assert (a.name, c.name) == ("uniform-50-s3", "uniform-50")
    assert a.coords.min() >= 0 and a.coords.max() <= 1000
    k = generators.clustered(200, seed=1)
    assert k.name == "clustered-200-s1" and k.n == 200
    assert np.bincount(k.meta["labels"]).size == k.meta["n_clusters"] == generators.default_clusters(200)
    assert generators.clustered(30, n_clusters=4).name == "clustered-30-k4"
    g = generators.geographic(20, seed=2)
    assert g.metric == "haversine" and (g.coords[:, 0] >= -80).all() and (g.coords[:, 0] <= -65).all()


def test_clustered_points_are_clustered():
    """Clustered points sit close to their centres (spread·scale) compared with the square's size."""
    k = generators.clustered(400, n_clusters=5, seed=0, spread=0.02)
    off = k.coords - k.meta["centres"][k.meta["labels"]]
    assert np.sqrt((off**2).sum(1)).mean() < 0.05 * 1000


def test_generator_bad_arguments():
    """Bad n, seed, cluster count or option in a generator name raise ValueError naming it."""
    with pytest.raises(ValueError, match="n: must be a positive integer"):
        generators.uniform(0)
    with pytest.raises(ValueError, match="seed"):
        generators.uniform(5, seed=-1)
    with pytest.raises(ValueError, match="n_clusters"):
        generators.clustered(5, n_clusters=6)
    with pytest.raises(ValueError, match="bad option 'k3'"):
        sj.resolve_instance("uniform-20-k3")


def test_resolve_instance():
    """Generator names go to the generators, an Instance passes through, other names to load_tsplib."""
    inst = sj.generators.uniform(10)
    assert sj.resolve_instance(inst) is inst
    assert np.array_equal(
        sj.resolve_instance("uniform-200-s3").coords, generators.uniform(200, seed=3).coords
    )
    assert sj.resolve_instance("clustered-200").name == "clustered-200"
    assert sj.resolve_instance("clustered-60-s2-k3").name == "clustered-60-k3-s2"
    assert sj.resolve_instance("uniform-20", rounding="tsplib").rounding == "tsplib"
    with pytest.raises(FileNotFoundError):
        sj.resolve_instance("uniform_200")
    with pytest.raises(ValueError, match="instance"):
        sj.resolve_instance(3.5)


def test_resolve_instance_reads_tsplib_and_csv(tmp_path):
    """A .tsp path and a .csv path resolve through the matching reader."""
    p = tmp_path / "x.tsp"
    sj.problem.write_tsplib(p, generators.uniform(5))
    assert sj.resolve_instance(str(p)).n == 5
    (tmp_path / "pts.csv").write_text("x,y\n0,0\n1,1\n")
    assert sj.resolve_instance(tmp_path / "pts.csv").n == 2


# ----------------------------------------------------------------------------- CSV: format, columns, bytes
def _csv(tmp_path, text: str, name: str = "t.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def _closed_tour(inst: sj.Instance, order) -> float:
    return float(sum(inst.pair(a, b) for a, b in zip(order, [*order[1:], order[0]])))


MATRIX3 = [[0, 5, 4], [5, 0, 6], [4, 6, 0]]  # every 3-node tour has length 15


def test_read_csv_auto_detects_a_square_matrix(tmp_path):
    """A headerless 3-column square table is a distance matrix (tour 15), not label + x, y (17.99);
    a header row of n names and a label column are recognised too."""
    rows = "\n".join(",".join(map(str, r)) for r in MATRIX3) + "\n"
    files = {
        "bare.csv": rows,
        "head.csv": "a,b,c\n" + rows,
        "lab.csv": ",a,b,c\n" + "".join(f"{k},{','.join(map(str, r))}\n" for k, r in zip("abc", MATRIX3)),
    }
    for fname, text in files.items():
        p = _csv(tmp_path, text, fname)
        for inst in (read_csv(p), sj.resolve_instance(p), sj.resolve_instance(str(p), format="matrix")):
            assert inst.metric == "explicit" and inst.dist.tolist() == MATRIX3, fname
            assert _closed_tour(inst, [0, 1, 2]) == 15
    assert read_csv(tmp_path / "head.csv").meta["labels"] == ["a", "b", "c"]
    # asked for explicitly, the same table is label + x, y
    xy = read_csv(tmp_path / "bare.csv", format="xy")
    assert xy.metric == "euclidean" and xy.coords.tolist() == [[5, 4], [0, 6], [6, 0]]
    assert sj.resolve_instance(tmp_path / "bare.csv", format="xy").metric == "euclidean"


def test_read_csv_square_table_that_is_no_matrix_says_so(tmp_path):
    """A square table with a non-zero diagonal is read as a matrix and rejected, naming the entry,
    the line and the way out (format='xy'); coordinate headers still win over squareness."""
    p = _csv(tmp_path, "1,0,0\n2,3,4\n3,6,8\n")
    with pytest.raises(ValueError, match=r"t\.csv: line 1: d\[1\]\[1\] = 1, expected 0.*format='xy'"):
        read_csv(p)
    assert read_csv(p, format="xy").coords.tolist() == [[0, 0], [3, 4], [6, 8]]
    q = _csv(tmp_path, "x,y\n0,0\n1,1\n", "xy.csv")  # 2 x 2 under a coordinate header: points
    assert read_csv(q).coords.tolist() == [[0, 0], [1, 1]]


def test_read_csv_matrix_asymmetry_names_both_entries(tmp_path):
    """The asymmetry message gives both values and 1-based positions (and the file and line)."""
    p = _csv(tmp_path, "0,1,2\n3,0,4\n2,4,0\n")
    with pytest.raises(ValueError, match=r"t\.csv: line 1: d\[1\]\[2\] = 1 but d\[2\]\[1\] = 3 \(1-based"):
        read_csv(p)
    with pytest.raises(ValueError, match=r"t\.csv: line 2: d\[2\]\[1\]: non-finite value 'nan'"):
        read_csv(_csv(tmp_path, "0,1\nnan,0\n"))


def test_read_csv_format_argument(tmp_path):
    """format='latlon' / 'matrix' force a reader; a bad format or a format for a non-CSV is an error."""
    p = _csv(tmp_path, "0,0\n0,1\n2,2\n")
    ll = read_csv(p, format="latlon")
    assert ll.metric == "haversine" and ll.coords.tolist() == [[0, 0], [0, 1], [2, 2]]
    with pytest.raises(ValueError, match=r"t\.csv: .*square"):
        read_csv(p, format="matrix")
    with pytest.raises(ValueError, match="format: must be one of"):
        read_csv(p, format="tsv")
    with pytest.raises(ValueError, match="format: must be one of"):
        sj.resolve_instance(p, format="tsv")
    with pytest.raises(ValueError, match=r"format: 'xy' applies to \.csv"):
        sj.resolve_instance("uniform-5", format="xy")


def test_read_csv_unused_columns_are_an_error(tmp_path):
    """Columns that no reader uses (demand, tw_start) are named, unless ignore_columns=True."""
    p = _csv(tmp_path, "id,x,y,demand,tw_start\n1,0,0,3,0\n2,3,4,5,10\n")
    with pytest.raises(ValueError, match=r"t\.csv: header: .*'demand', 'tw_start'.*ignore_columns"):
        read_csv(p)
    with pytest.raises(ValueError, match="demand"):
        sj.resolve_instance(p)
    with pytest.raises(ValueError, match="demand"):
        sj.read_csv_coords(p)
    inst = read_csv(p, ignore_columns=True)
    assert inst.coords.tolist() == [[0, 0], [3, 4]] and inst.meta["labels"] == ["1", "2"]
    assert sj.resolve_instance(p, ignore_columns=True).n == 2
    q = _csv(tmp_path, "name,lat,lon,x\nA,0,0,1\nB,1,0,2\n", "ll.csv")
    with pytest.raises(ValueError, match="'x'"):
        read_csv(q)
    assert read_csv(q, ignore_columns=True).metric == "haversine"


def test_read_csv_encodings(tmp_path):
    """A UTF-8 BOM is stripped (so 'lat' is still recognised); Latin-1 bytes are a ValueError naming
    the file and the line, not a UnicodeDecodeError; a NUL byte too (not a csv.Error)."""
    p = tmp_path / "bom.csv"
    p.write_bytes(b"\xef\xbb\xbflat,lon\n0,0\n1,0\n")
    assert read_csv(p).metric == "haversine"
    p.write_bytes(b"\xef\xbb\xbf0,3,4\n3,0,5\n4,5,0\n")
    assert read_csv(p).metric == "explicit"
    q = tmp_path / "latin.csv"
    q.write_bytes("name,x,y\na,0,0\ncafé,1,1\n".encode("latin-1"))
    with pytest.raises(ValueError, match=r"latin\.csv: line 3: not UTF-8"):
        read_csv(q)
    with pytest.raises(ValueError, match=r"latin\.csv"):
        sj.resolve_instance(q)
    r = tmp_path / "nul.csv"
    r.write_bytes(b'x,y\n0,0\n"1\x00",1\n')
    with pytest.raises(ValueError, match=r"nul\.csv: line 3"):
        read_csv(r)


def test_read_csv_errors_name_the_file_line(tmp_path):
    """Line numbers count comments and blank lines; latitude range and non-finite values name the file."""
    p = _csv(tmp_path, "# a comment\n\nx,y\n0,0\n# another\n1,abc\n")
    with pytest.raises(ValueError, match=r"t\.csv: line 6: y: non-numeric value 'abc'"):
        read_csv(p)
    with pytest.raises(ValueError, match=r"t\.csv: line 3: x: non-finite value 'inf'"):
        read_csv(_csv(tmp_path, "x,y\n0,0\ninf,1\n"))
    with pytest.raises(ValueError, match=r"t\.csv: line 2: lat: latitude of node 0 is 95"):
        read_csv(_csv(tmp_path, "lat,lon\n95,0\n0,0\n"))
    with pytest.raises(ValueError, match=r"t\.csv: line 1: .*'0'.*number"):  # data with a typo, no header
        read_csv(_csv(tmp_path, "0,abc\n1,2\n3,4\n"))


def test_read_csv_cr_only_line_ends(tmp_path):
    """Old-Mac CR-only line ends split lines like LF and CRLF."""
    p = tmp_path / "cr.csv"
    p.write_bytes(b"x,y\r0,0\r3,4\r")
    assert read_csv(p).coords.tolist() == [[0, 0], [3, 4]]


def test_cli_format_and_ignore_columns(tmp_path, capsys):
    """--format and --ignore-columns reach the reader; a bad CSV is one stderr line and exit 2."""
    from sine_jax import cli
    from sine_jax.cli.problems import make_problem

    sq = _csv(tmp_path, "\n".join(",".join(map(str, r)) for r in MATRIX3) + "\n", "sq.csv")
    args = cli.build_parser().parse_args(["solve", str(sq), "-m", "1"])
    assert make_problem(args).instance.metric == "explicit"
    args = cli.build_parser().parse_args(["solve", str(sq), "-m", "1", "--format", "xy"])
    assert make_problem(args).instance.metric == "euclidean"
    extra = _csv(tmp_path, "x,y,demand\n0,0,1\n3,4,2\n5,5,1\n", "extra.csv")
    args = cli.build_parser().parse_args(["solve", str(extra), "-m", "1", "--ignore-columns"])
    assert make_problem(args).instance.n == 3
    with pytest.raises(SystemExit) as info:
        cli.main(["solve", str(extra), "-m", "1"])
    assert info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "extra.csv" in err and "demand" in err


def test_read_csv_single_labelled_row_is_data(tmp_path):
    """A lone 'label, lat, lon' row is one node, not a header without data (found by hypothesis)."""
    p = _csv(tmp_path, "A,0.0,0.0\n")
    inst = read_csv(p, format="latlon")
    assert inst.n == 1 and inst.meta["labels"] == ["A"]
    assert read_csv(p, format="xy").coords.tolist() == [[0, 0]]
    with pytest.raises(ValueError, match=r"t\.csv: file: a header but no data rows"):
        read_csv(_csv(tmp_path, "x,y\n"))


def test_read_csv_one_node_matrix_with_names(tmp_path):
    """A header of names above label + value rows, one cell wide, still sets the delimiter and
    the header (found by hypothesis: 'A' then 'A<tab>0.0' was read as one ragged column)."""
    for sep in ("\t", ",", ";", " "):
        inst = read_csv(_csv(tmp_path, f"A\nA{sep}0.0\n"))
        assert inst.metric == "explicit" and inst.n == 1 and inst.meta["labels"] == ["A"]
    two = read_csv(_csv(tmp_path, "a;b\na;0;2\nb;2;0\n"))
    assert two.dist.tolist() == [[0, 2], [2, 0]] and two.meta["labels"] == ["a", "b"]


def test_solution_json_round_trip_of_a_result(tmp_path):
    """write_solution_json(path, problem, result) records the run's λ, seed, algorithm and
    settings; reading it back against another problem (depots, team size) is refused."""
    inst = sj.generators.uniform(14, seed=3)
    prob = sj.Problem(inst, 2, depots=0)
    res = sj.solve(prob, "sine", seed=4, n_ants=4, n_iters=3, lam=0.0)
    rec = sj.write_solution_json(tmp_path / "r.json", prob, res)
    assert rec["lam"] == 0.0 and rec["seed"] == 4 and rec["algorithm"] == "sine" and rec["n_iters"] == 3
    back = sj.read_solution_json(tmp_path / "r.json", prob)
    assert back["objective"] == pytest.approx(res.objective) and back["lam"] == 0.0
    for other, field in (
        (sj.Problem(inst, 2, depots=1), "depots"),
        (sj.Problem(inst, 3, depots=0), "n_robots"),
    ):
        with pytest.raises(ValueError, match=field):
            sj.read_solution_json(tmp_path / "r.json", other)
