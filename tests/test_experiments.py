"""experiments: config expansion, the crash-safe JSONL store, a smoke study end to end, its
report, and resuming after a truncated line or a SIGKILL with exactly one record per run."""

import csv
import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from experiments import config as C  # noqa: E402
from experiments import paper, runner, store  # noqa: E402
from experiments.report import report  # noqa: E402

SMOKE = """
study = "smoke"
kind = "tables"
title = "smoke test"
instances = ["uniform-12"]
robots = {robots}
algorithms = ["sine", "aco", "not-registered-yet"]
lams = [0.5]

[problem]
mode = "free"
bounds = "balanced"

[budget.smoke]
n_ants = 3
n_iters = 4
seeds = 2

[report]
layout = "by_instance"
paper_scenario = "tsplib"
"""


def _config(tmp: Path, robots="[2]", name="smoke.toml") -> Path:
    p = tmp / name
    p.write_text(SMOKE.format(robots=robots))
    return p


def _lines(path: Path) -> list:
    return [json.loads(x) for x in path.read_text().splitlines() if x.strip()]


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory):
    """One smoke study (uniform-12, m = 2, SINE and ACO, 2 seeds, 4 iterations)."""
    tmp = tmp_path_factory.mktemp("smoke")
    cfg = _config(tmp)
    out = tmp / "out"
    rc = runner.main(["run", str(cfg), "--budget", "smoke", "--out", str(out), "--no-progress"])
    return cfg, out, rc


def test_expand_keys_grid_and_skips(tmp_path):
    """Runs = seeds × λ × gridded params in solve_batch order, unique keys, unregistered
    algorithms skipped; budget overrides apply."""
    cfg = tmp_path / "c.toml"
    cfg.write_text(
        'study = "x"\nkind = "ablation"\ninstances = ["eil51"]\nrobots = [2, 4]\n'
        'algorithms = ["sine", "nope"]\n'
        "lams = [0.0, 1.0]\n[params.sine]\nkappa = [0.0, 5.0]\nalpha = 1.0\n[budget.quick]\nseeds = [3, 7]\n"
    )
    st = C.load(cfg, "quick")
    assert st.seeds == [3, 7] and st.n_ants == C.BUDGETS["quick"]["n_ants"]
    batches, skipped = C.expand(st, {"sine": None, "aco": None})
    assert skipped == ["nope"] and len(batches) == 2
    b = batches[0]
    assert b.scalars == {"alpha": 1.0} and b.grid == {"kappa": [0.0, 5.0]}
    assert [(s, lam, g["kappa"]) for _, s, lam, g in b.runs] == [
        (s, lam, k) for s in (3, 7) for lam in (0.0, 1.0) for k in (0.0, 5.0)
    ]
    keys = [r[0] for bb in batches for r in bb.runs]
    assert len(keys) == len(set(keys)) == 16
    assert "kappa=5" in keys[1] and "lam=0" in keys[0] and "seed=3" in keys[0]
    with pytest.raises(ValueError, match="budget"):
        C.load(cfg, "huge")


def test_store_repairs_truncated_tail(tmp_path):
    """A partial last line (a write cut by kill -9) is ignored by readers and cut off before
    the next append; duplicated keys are read once."""
    p = tmp_path / store.RESULTS
    p.write_text('{"key": "a", "v": 1}\n{"key": "b", "v": 2}\n{"key": "c", "v"')
    assert [r["key"] for r in store.read_records(p)] == ["a", "b"]
    with store.Store(tmp_path) as s:
        assert s.repaired == len('{"key": "c", "v"') and s.done == {"a", "b"}
        s.append([{"key": "c", "v": 3}, {"key": "a", "v": 9}])
    assert [r["key"] for r in _lines(p)] == ["a", "b", "c"]
    with open(p, "a") as f:
        f.write('{"key": "a", "v": 10}\n')
    assert [r["v"] for r in store.read_records(p)] == [1, 2, 3]
    assert store.repair(p) == 0


def test_store_lock(tmp_path):
    """Two runners on one folder: the second is refused."""
    with store.Store(tmp_path), pytest.raises(RuntimeError, match="another runner"), store.Store(tmp_path):
        pass


def test_smoke_run_end_to_end(smoke_run):
    """Every run is one complete JSON line with routes that partition the targets, scores
    consistent with the routes, versions and machine; a re-run writes nothing."""
    cfg, out, rc = smoke_run
    assert rc == 0
    recs = _lines(out / "results.jsonl")
    assert len(recs) == 4
    assert {r["algorithm"] for r in recs} == {"sine", "aco"} and {r["seed"] for r in recs} == {0, 1}
    for r in recs:
        for k in (
            "key",
            "instance",
            "robots",
            "algorithm",
            "parameters",
            "seed",
            "routes",
            "lengths",
            "total",
            "max",
            "objective",
            "runtime",
            "versions",
        ):
            assert k in r
        assert set(r["versions"]) >= {"sine_jax", "jax", "numpy"}
        assert sorted(x for rt in r["routes"] for x in rt) == list(range(12))
        assert [len(rt) for rt in r["routes"]] == [6, 6]
        assert r["total"] == pytest.approx(sum(r["lengths"])) and r["max"] == pytest.approx(max(r["lengths"]))
        assert r["objective"] == pytest.approx(0.5 * r["total"] + 0.5 * r["max"], rel=1e-6)
    man = json.loads((out / "manifest.json").read_text())
    assert man["skipped_algorithms"] == ["not-registered-yet"] and man["done_runs"] == 4
    s = runner.run(cfg, "smoke", out, progress=False)
    assert s["written"] == 0 and s["done"] == 4
    assert len(_lines(out / "results.jsonl")) == 4


def test_smoke_report(smoke_run):
    """The report: Markdown and LaTeX tables with the budget/machine header, the paper's
    consistency section, CSVs that parse."""
    _, out, _ = smoke_run
    files = report(out, figures=False)
    names = {Path(f).name for f in files}
    assert {"report.md", "report.tex", "cells.csv", "friedman.csv"} <= names
    md = (out / "report.md").read_text()
    assert "Total path length" in md and "Maximum single-robot path length" in md and "Friedman" in md
    assert "> Budget smoke: 3 ants × 4 iterations, 2 seeds per cell" in md and "no GPU" in md
    assert "not-registered-yet" in md
    tex = (out / "report.tex").read_text()
    assert r"\begin{tabular}" in tex and r"\textbf{" in tex
    text = (out / "cells.csv").read_text()
    assert text.startswith("table,row,column,mean,std")
    cells = list(csv.DictReader(io.StringIO(text)))
    sine = [c for c in cells if c["column"] == "SINE" and c["row"] == "uniform-12"]
    assert len(sine) == 2 and all(float(c["mean"]) > 0 and c["marker"] for c in sine)  # total, max
    from experiments.report import rank_figure

    png = rank_figure((out / "friedman.csv").read_text(), out / "friedman.png", "smoke")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 5000


def test_resume_after_truncated_line(smoke_run, tmp_path):
    """Cut the results after 1.5 records (as a kill mid-write would), re-run: exactly one
    record per run, the surviving record untouched."""
    cfg, out, _ = smoke_run
    lines = (out / "results.jsonl").read_text().splitlines(keepends=True)
    d = tmp_path / "cut"
    d.mkdir()
    (d / "results.jsonl").write_text(lines[0] + lines[1][: len(lines[1]) // 2])
    s = runner.run(cfg, "smoke", d, progress=False)
    assert s["done"] == 4
    recs = _lines(d / "results.jsonl")
    keys = [r["key"] for r in recs]
    assert len(keys) == len(set(keys)) == 4
    assert recs[0] == json.loads(lines[0])


def test_resume_after_sigkill(smoke_run, tmp_path):
    """A runner subprocess is SIGKILLed as soon as its first records are on disk; running the
    same command again finishes with exactly one record per run."""
    cfg = _config(tmp_path, robots="[2, 3]", name="kill.toml")
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "experiments",
            "run",
            str(cfg),
            "--budget",
            "smoke",
            "--out",
            str(out),
            "--no-progress",
        ],
        cwd=ROOT,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    res = out / "results.jsonl"
    t0 = time.time()
    try:
        while time.time() - t0 < 240:
            if res.is_file() and res.stat().st_size > 0:
                break
            if proc.poll() is not None:
                break
            time.sleep(0.05)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    before = store.read_records(res)
    assert 1 <= len(before) < 8, "the kill should land after the first batch and before the last"
    s = runner.run(cfg, "smoke", out, progress=False)
    recs = _lines(res)
    keys = [r["key"] for r in recs]
    assert len(keys) == len(set(keys)) == s["planned"] == 8
    assert {r["robots"] for r in recs} == {2, 3}
    assert all(np.isfinite(r["total"]) for r in recs)


def test_paper_reference_values():
    """49 paper cells are inconsistent; the ablation table has 3 sizes × 2 metrics × 7 κ × 3 m."""
    if paper.results_csv() is None:
        pytest.skip("paper_results.csv not found")
    cells = paper.inconsistent_cells()
    assert len(cells) == 49
    assert paper.is_inconsistent("tsplib", "pr76", 2, "sine")
    assert not paper.is_inconsistent("tsplib", "eil51", 2, "sine")
    assert paper.value("tsplib", "eil51", 2, "total", "sine") == (432.0, 6.96)
    assert paper.paper_id("eil51") == "C51"
    ab = paper.ablation()
    assert len(ab) == 126 and ab[(50, 2, "total", 0.0)] == (576.0, 21.0)


def test_antarctica_points_on_land():
    """Targets lie on land inside the box; the coastal starts are fixed across team sizes."""
    globe = pytest.importorskip("global_land_mask").globe
    from experiments import antarctica as A

    ll = A.sample_land(40, seed=3)
    la0, la1, lo0, lo1 = A.box()
    assert ll.shape == (40, 2) and np.all(globe.is_land(ll[:, 0], ll[:, 1]))
    assert np.all((ll[:, 0] >= la0) & (ll[:, 0] <= la1) & (ll[:, 1] >= lo0) & (ll[:, 1] <= lo1))
    np.testing.assert_array_equal(ll, A.sample_land(40, seed=3))
    i2, d2 = A.instance(20, 2)
    i8, d8 = A.instance(20, 8)
    assert d2 == [20, 21] and d8 == list(range(20, 28))
    np.testing.assert_array_equal(i2.coords[20:22], i8.coords[20:22])
    assert i8.metric == "haversine" and 1e3 < i8.dist[d8[0], d8[1]] < 2e5
    cp = A.coast_points()
    assert cp.shape == (8, 2) and np.all(globe.is_land(cp[:, 0], cp[:, 1]))


def test_ocean_ignores_lakes():
    """Only the largest water body is sea: a one-cell lake inside land is not coast."""
    from experiments.antarctica import ocean

    land = np.ones((6, 6), dtype=bool)
    land[:, :2] = False  # the sea on the left
    land[3, 4] = False  # a lake
    sea = ocean(land)
    assert sea[:, :2].all() and not sea[3, 4] and sea.sum() == 12
