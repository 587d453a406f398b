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
