"""Round trips of what the command line writes, and the fleet details of a field problem:
labels in the JSON, depots named by label, robots sharing a depot; ``sine-jax evaluate`` and
``sine-jax plot`` on every JSON the CLI writes; one ``n_iters`` default for the API and the CLI."""

from __future__ import annotations

import inspect
import json
import os

import numpy as np
import pytest

import sine_jax as sj
from sine_jax import cli as C
from sine_jax.cli.options import run_kwargs

BUDGET = ["--iters", "3", "--ants", "4", "--chunk", "3", "--no-progress"]
ROWS = [
    ("base_a", -74.60, 164.10),
    ("base_b", -74.70, 164.40),
    ("p1", -74.55, 164.00),
    ("p2", -74.58, 164.25),
    ("p3", -74.62, 164.35),
    ("p4", -74.66, 164.15),
    ("p5", -74.72, 164.30),
    ("p6", -74.50, 164.20),
    ("p7", -74.68, 164.05),
]


@pytest.fixture
def field_csv(tmp_path):
    p = tmp_path / "field.csv"
    p.write_text("name,lat,lon\n" + "".join(f"{n},{a},{b}\n" for n, a, b in ROWS))
    return p


def _run(capfd, *argv) -> tuple[int, str, str]:
    try:
        rc = C.main([str(a) for a in argv])
    except SystemExit as e:
        rc = e.code
    out = capfd.readouterr()
    return rc, out.out, out.err


def test_depots_by_label_and_shared_depots(field_csv):
    """A depot may be named by its label; two robots may start from the same depot; an unknown
    or repeated label is a ValueError naming the field."""
    inst = sj.resolve_instance(str(field_csv))
    prob = sj.Problem(inst, 3, depots=("base_a", "base_a", "base_b"))
    assert prob.depots == (0, 0, 1) and prob.mode == "per_robot" and prob.n_targets == 7
    assert sj.Problem(inst, 2, depots="base_b").depots == 1
    with pytest.raises(ValueError, match="depots: no node has the label 'nowhere'"):
        sj.Problem(inst, 2, depots=("base_a", "nowhere"))
    twice = inst.replace(meta={**inst.meta, "labels": ["x"] * inst.n})
    with pytest.raises(ValueError, match=r"depots: 9 nodes \(\[0, 1, 2, 3, 4\]\) have the label 'x'"):
        sj.Problem(twice, 2, depots="x")


@pytest.mark.parametrize("algorithm", ["sine", "sine+", "ga", "sa"])
def test_robots_sharing_a_depot_get_valid_routes(algorithm):
    """Robots 0 and 1 share depot 0: every family returns a valid partition, scored as
    ``evaluate`` scores it, with the shared depot at both ends of both routes."""
    rng = np.random.default_rng(3)
    inst = sj.Instance.from_coords(rng.uniform(0, 100, (14, 2)), name="share14")
    prob = sj.Problem(inst, 3, depots=(0, 0, 1))
    res = sj.solve(prob, algorithm, n_iters=3, n_ants=4, seed=0)
    ev = sj.evaluate(prob, res.routes, lam=0.5)
    assert sorted(np.concatenate(res.routes).tolist()) == list(range(2, 14))
    assert ev.objective == pytest.approx(res.objective, rel=1e-5)


def test_solve_json_evaluate_plot_round_trip(field_csv, tmp_path, capfd):
    """solve --json records labels, depot labels and the instance's source; evaluate rebuilds
    the problem from the file alone and gives the same lengths; --lam rescoring; plot writes
    the PNG; the file reads back with sj.read_json against the problem."""
    out = tmp_path / "sol.json"
    rc, _, err = _run(
        capfd, "solve", field_csv, "-m", "3", "--depots", "base_a,base_a,base_b", "--lam", "0",
        *BUDGET, "--json", out, "--routes",
    )  # fmt: skip
    assert rc == 0, err
    rec = json.loads(out.read_text())
    assert rec["instance"]["source"] == str(field_csv.resolve())
    assert rec["depots"] == [0, 0, 1] and rec["depot_labels"] == ["base_a", "base_a", "base_b"]
    labels = [n for n, _, _ in ROWS]
    assert rec["route_labels"] == [[labels[v] for v in r] for r in rec["routes"]]
    rc, text, err = _run(capfd, "evaluate", out, "--json", "-")
    assert rc == 0, err
    ev = json.loads(text)["runs"][0]
    assert ev["lengths"] == pytest.approx(rec["lengths"], rel=1e-12) and ev["lam"] == 0.0
    rc, text, _ = _run(capfd, "evaluate", out, "--lam", "1", "--routes")
    assert rc == 0 and f"{rec['total'] / 1000:.6g}" in text and "0 (base_a) → " in text
    png, page, gj, stops = (tmp_path / f"sol.{x}" for x in ("png", "html", "geojson", "csv"))
    rc, _, err = _run(capfd, "plot", out, "--plot", png, "--html", page, "--geojson", gj, "--csv", stops)
    assert rc == 0 and png.stat().st_size > 1000, err
    feats = json.loads(gj.read_text())["features"]
    lines = [f for f in feats if f["geometry"]["type"] == "LineString"]
    assert [f["properties"]["stops"] for f in lines] == rec["route_labels"]
    assert [f["properties"]["length"] for f in lines] == pytest.approx([x / 1000 for x in rec["lengths"]])
    assert "leaflet" in page.read_text(encoding="utf-8").lower()
    assert stops.read_text().splitlines()[0].startswith("robot,order,label,node")
    umask = os.umask(0)
    os.umask(umask)
    assert {p.stat().st_mode & 0o777 for p in (out, page, gj, stops)} == {0o666 & ~umask}
    prob = sj.Problem(sj.resolve_instance(str(field_csv)), 3, depots=(0, 0, 1))
    back = sj.read_json(out, prob)
    assert [r.tolist() for r in back["routes"]] == rec["routes"]


def test_every_cli_json_reads_back(tmp_path, capfd):
    """pareto, compare and info --json files read back with sj.read_json (routes as arrays,
    checked against the problem); evaluate and plot accept the pareto and compare files."""
    tiny = ["uniform-10", "-m", "2", "--depot", "0"]
    front, comp, info = tmp_path / "front.json", tmp_path / "compare.json", tmp_path / "info.json"
    assert _run(capfd, "pareto", *tiny, "-a", "sine", "--lams", "0,1", *BUDGET, "--json", front)[0] == 0
    assert _run(capfd, "compare", *tiny, "-a", "sine,aco", *BUDGET, "--json", comp)[0] == 0
    assert _run(capfd, "info", "uniform-10", "--json", info)[0] == 0
    prob = sj.Problem(sj.resolve_instance("uniform-10"), 2, depots=0)
    f = sj.read_json(front, prob)
    assert f["format"] == "sine_jax.front/1" and len(f["runs"]) == 2
    assert all(isinstance(r, np.ndarray) for p in f["runs"] for r in p["routes"])
    c = sj.read_json(comp, prob)
    assert [r["algorithm"] for r in c["runs"]] == ["sine", "aco"]
    assert sj.read_json(info)["format"] == "sine_jax.info/1"
    rc, text, err = _run(capfd, "evaluate", comp)
    assert rc == 0 and "sine" in text and "aco" in text, err
    rc, _, err = _run(capfd, "plot", front, "--run", "1", "--plot", tmp_path / "f.png")
    assert rc == 0, err
    with pytest.raises(ValueError, match="n_robots: the file has 2, the problem 3"):
        sj.read_json(comp, prob.replace(n_robots=3))


def test_saved_file_errors(field_csv, tmp_path, capfd):
    """A moved instance, another instance's geometry, a route that is not a partition and a
    run index out of range: one line on stderr, exit 2, no traceback."""
    out = tmp_path / "sol.json"
    assert _run(capfd, "solve", field_csv, "-m", "2", "--depot", "base_a", *BUDGET, "--json", out)[0] == 0
    rec = json.loads(out.read_text())
    moved = dict(rec, instance={**rec["instance"], "source": str(tmp_path / "gone.csv")})
    bad = tmp_path / "moved.json"
    bad.write_text(json.dumps(moved))
    cases = [
        (["evaluate", bad], "give it with --instance"),
        (["evaluate", bad, "--instance", field_csv], None),
        (["evaluate", out, "--instance", "uniform-9"], "instance.hash"),
        (["plot", out, "--run", "3", "--plot", tmp_path / "x.png"], "run: 3 out of range"),
        (["plot", out], "output: give at least one of"),
    ]
    torn = dict(rec, routes=[rec["routes"][0], rec["routes"][0]])
    (tmp_path / "torn.json").write_text(json.dumps(torn))
    cases.append((["evaluate", tmp_path / "torn.json"], "routes"))
    for argv, match in cases:
        rc, _, err = _run(capfd, *argv)
        if match is None:
            assert rc == 0, err
            continue
        assert rc == 2 and match in err and "Traceback" not in err, (argv, err)
        assert len(err.strip().splitlines()) == 1, err


def test_one_iteration_default_for_api_and_cli():
    """The CLI's iteration budget defaults to the API's (no second constant)."""
    args = C.build_parser().parse_args(["solve", "uniform-10", "-m", "2"])
    default = inspect.signature(sj.solve).parameters["n_iters"].default
    assert default == sj.solver.DEFAULT_N_ITERS
    assert run_kwargs(args)["n_iters"] == default
    assert inspect.signature(sj.solve_batch).parameters["n_iters"].default == default


def test_solve_and_solve_batch_share_their_keywords(monkeypatch):
    """``solve`` is ``solve_batch`` of one run with its own explicit signature: every keyword
    but ``seed`` is one of ``solve_batch``'s (same default, annotation and order; the batch
    adds ``seeds``, ``lams`` and ``shard``), and ``solve`` hands each one on unchanged."""
    from sine_jax.solver import api

    one = inspect.signature(sj.solve).parameters
    many = inspect.signature(sj.solve_batch).parameters
    shared = [k for k in one if k != "seed"]
    assert set(many) - set(shared) == {"seeds", "lams", "shard"}
    assert [k for k in many if k in one] == shared
    for k in shared:
        a, b = one[k], many[k]
        assert (a.default, a.annotation, a.kind) == (b.default, b.annotation, b.kind), k
    seen = {}
    monkeypatch.setattr(api, "solve_batch", lambda *a, **kw: seen.update(kw, args=a) or ["result"])
    given = {k: object() for k in shared if k not in ("problem", "algorithm", "params")}
    assert sj.solve("P", "sine", seed=3, rho=0.2, **given) == "result"
    assert seen.pop("args") == ("P", "sine")
    assert seen == {**given, "seeds": [3], "shard": False, "rho": 0.2}
