"""The pure parts of benchmarks/peers.py and benchmarks/_live_peers.py: the panel rule, decoding
and re-scoring peer answers, the store's resume state and the table on a tiny synthetic store;
one short live run per peer where that peer is installed here (skipped otherwise)."""

import argparse
import contextlib
import importlib.util
import io
import math
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

import sine_jax as sj
from benchmarks import _live_peers as L
from benchmarks import _peers_published, peers, report
from benchmarks.front import append

ROOT = Path(__file__).resolve().parents[1]


def _problem(n=9, m=2, **kw):
    rng = np.random.default_rng(3)
    inst = sj.Instance.from_coords(rng.uniform(0, 100, (n, 2)), name=f"u{n}")
    return sj.Problem(inst, m, depots=0, **kw)


def _printed(fn) -> str:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        fn()
    return out.getvalue()


# ------------------------------------------------------------------------------ panels
def test_held_out_rule_takes_the_middle_of_each_group_in_range():
    sizes = {f"i{n}": n for n in (150, 200, 201, 250, 300, 350, 400, 450, 500, 6001, 6002)}
    sizes["dropped"] = 260
    # in range (200 ≤ n − 1 ≤ 6000): 201 … 500 and 6001, less the excluded one
    got = peers.held_out_rule(sizes, excluded={"dropped": "test"}, stride=3)
    assert got == ["i250", "i400", "i6001"]  # groups (201, 250, 300), (350, 400, 450), (500, 6001)
    assert peers.held_out_rule(sizes, excluded={}, stride=1) == sorted(
        (k for k, n in sizes.items() if 201 <= n <= 6001), key=lambda k: (sizes[k], k)
    )
    with pytest.raises(ValueError, match="stride"):
        peers.held_out_rule(sizes, stride=0)


def test_held_out_rule_leaves_out_dev_instances():
    sizes = {"lin318": 318, "pcb1173": 1173, "x400": 400}
    assert peers.held_out_rule(sizes, excluded={}, stride=1) == ["x400"]


def test_held_out_instances_are_the_rule_on_the_data():
    sizes = peers.tsplib_sizes()
    if not set(peers.HELD_OUT_INSTANCES) <= set(sizes):
        pytest.skip("the TSPLIB folder ($SINE_JAX_DATA) is not here")
    assert tuple(peers.held_out_rule(sizes)) == peers.HELD_OUT_INSTANCES


#: Files that may name the held-out instances: the panel, its tests, its store and its reports.
PANEL_FILES = {
    "benchmarks/peers.py",
    "tests/test_peers_harness.py",
    "benchmarks/RESULTS.md",
    "docs/benchmarks/notes.md",
    "docs/benchmarks/tables.md",
    "docs/benchmarks/summary.md",
}


def test_held_out_instances_are_named_nowhere_else():
    """The rule's premise: no benchmark, experiment, test or document of the repository uses a
    held-out instance (one that starts to must change the rule, in the open)."""
    try:
        files = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True)
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    pattern = re.compile(r"\b(" + "|".join(peers.HELD_OUT_INSTANCES) + r")\b")
    hits = []
    for name in files.stdout.split():
        path = ROOT / name
        if name in PANEL_FILES or not path.is_file() or path.suffix in (".gz", ".png", ".npz"):
            continue
        try:
            text = path.read_text()
        except (UnicodeDecodeError, OSError):
            continue
        hits += [f"{name}: {m}" for m in sorted(set(pattern.findall(text)))]
    assert hits == []


def test_tsplib_sizes_reads_headers(tmp_path):
    (tmp_path / "a7.tsp").write_text("NAME : a7\nTYPE : TSP\nDIMENSION : 7\nNODE_COORD_SECTION\n1 0 0\n")
    (tmp_path / "b9.tsp").write_text("NAME: b9\nTYPE: ATSP\nDIMENSION: 9\nEDGE_WEIGHT_SECTION\n")
    assert peers.tsplib_sizes(str(tmp_path)) == {"a7": 7}
    assert peers.tsplib_sizes(str(tmp_path / "missing")) == {}


def test_panels_and_budget():
    held, dev = peers.panel_cells("held-out"), peers.panel_cells("dev")
    assert len(held) == len(peers.HELD_OUT_INSTANCES) * (len(peers.MINMAX_M) + len(peers.MINSUM_M))
    assert len(dev) == len(peers.MINSUM_CELLS) + len(peers.LKH3_MINMAX)
    names = [c.name for c in held + dev]
    assert len(names) == len(set(names))
    assert not {c.instance for c in held} & ({c.instance for c in dev} | set(peers.EXCLUDED))
    assert {c.split for c in held} == {"held-out"} and {c.split for c in dev} == {"dev"}
    assert peers.budget(1000) == 60.0 and peers.budget(1001) == 300.0
    mm = next(c for c in held if c.part == "minmax")
    ms = next(c for c in held if c.part == "minsum")
    assert peers.cell_peers(mm) == [L.LKH3]
    assert peers.cell_peers(ms) == [L.HGS, L.PYVRP]
    assert peers.cell_peers(ms, ["lkh3", "pyvrp"]) == [L.PYVRP, L.LKH3]
    with pytest.raises(ValueError, match="panel"):
        peers.panel_cells("tuned")
    with pytest.raises(SystemExit):
        peers.select_cells("held-out", "lin318-3")  # a dev cell
    both = peers.select_cells("held-out", f"{mm.instance},{ms.name}")
    assert len(both) == len(peers.MINMAX_M) + len(peers.MINSUM_M)  # the instance's cells


# ------------------------------------------------------------------------------ decode, re-score
def test_lkh3_decode_splits_at_the_depot_and_its_copies():
    prob = _problem(n=5, m=2)  # targets 1 … 4 as LKH-3 nodes 2 … 5; node 6 is the depot's copy
    routes = L.lkh3_decode([3, 6, 4, 5, 1, 2], prob)  # rotated to start at the depot (node 1)
    assert [r.tolist() for r in routes] == [[1, 2], [3, 4]]
    with pytest.raises(RuntimeError, match="routes"):
        L.lkh3_decode([1, 2, 3, 4, 5], prob)  # one route for two salesmen


def test_hgs_routes_map_and_pad():
    prob = _problem(n=6, m=3)  # targets 1 … 5 are HGS clients 1 … 5
    routes = L.hgs_routes([[2, 1], [5, 3, 4]], prob)
    assert [r.tolist() for r in routes] == [[2, 1], [5, 3, 4], []]


def test_applicability():
    assert L.hgs_applicable(_problem(min_targets=1, max_targets=5)) == ""
    assert "minimum" in L.hgs_applicable(_problem(min_targets=2, max_targets=5))
    per_robot = sj.Problem(_problem().instance, 2, depots=[0, 1])
    assert "depot" in L.hgs_applicable(per_robot)
    assert "depot" in L.lkh3_applicable(per_robot)


def test_rescore_checks_and_scores():
    prob = _problem(n=7, m=2, min_targets=1, max_targets=4)
    good = [np.array([1, 2, 3]), np.array([4, 5, 6])]
    ev = sj.evaluate(prob, good)
    run = L.rescore(L.PeerRun("x", "MINSUM", None, 1.0, routes=good, status="ok"), prob)
    assert run.status == "ok" and math.isclose(run.total, ev.total) and math.isclose(run.max, ev.max)
    run = L.rescore(L.PeerRun("x", "MINSUM", None, 1.0, routes=good, status="ok"), prob, eps=0.5 * ev.max)
    assert run.status == "infeasible" and "eps" in run.error
    short = [np.array([1, 2]), np.array([4, 5, 6])]  # target 3 missing
    run = L.rescore(L.PeerRun("x", "MINSUM", None, 1.0, routes=short, status="ok"), prob)
    assert run.status == "infeasible" and "sine_jax.evaluate" in run.error
    over = [np.array([1, 2, 3, 4, 5]), np.array([6])]  # above max_targets
    assert (
        L.rescore(L.PeerRun("x", "MINSUM", None, 1.0, routes=over, status="ok"), prob).status == "infeasible"
    )


# ------------------------------------------------------------------------------ store, table
def _row(kind, cell, seed, peer, status, value, part="minmax", wall=10.0, split="held-out"):
    metric = "max" if part == "minmax" else "total"
    r = {"kind": kind, "cell": cell, "instance": cell.split("-")[0], "n": 300, "targets": 299, "m": 3}
    r.update(part=part, depots="s", split=split, seed=seed, time=60.0, peer=peer, status=status, wall=wall)
    r.update(budget=60.0, routes=[[1]] if status in ("ok", "infeasible") else None, attempt="a")
    r.update({"max": None, "total": None})
    r[metric] = value
    return r


def _store(tmp_path) -> Path:
    store = tmp_path / "peers.jsonl.gz"
    rows = [
        # cell A: two seeds, ratios 0.9 and 1.0 -> geometric mean sqrt(0.9)
        _row("peer", "A-3", 0, L.LKH3, "ok", 100.0),
        _row("ours", "A-3", 0, L.LKH3, "ok", 90.0),
        _row("peer", "A-3", 1, L.LKH3, "ok", 100.0),
        _row("ours", "A-3", 1, L.LKH3, "ok", 100.0),
        # cell B: one compared seed (ratio 1.1), sine+ infeasible on seed 1, peer failed on seed 2
        _row("peer", "B-3", 0, L.LKH3, "ok", 200.0),
        _row("ours", "B-3", 0, L.LKH3, "ok", 220.0),
        _row("peer", "B-3", 1, L.LKH3, "ok", 200.0),
        _row("ours", "B-3", 1, L.LKH3, "infeasible", 150.0),
        _row("peer", "B-3", 2, L.LKH3, "failed", None),
        _row("ours", "B-3", 2, L.LKH3, "ok", 210.0),
        # a min-sum cell: HGS not applicable, PyVRP pending (cut off before sine+ ran)
        _row("peer", "C-3s", 0, L.HGS, "not applicable", None, part="minsum"),
        _row("peer", "C-3s", 0, L.PYVRP, "ok", 500.0, part="minsum", wall=61.5),
        # a run of another budget: not in the rule's table
        {**_row("peer", "A-3", 5, L.LKH3, "ok", 1.0), "time": 5.0},
        {**_row("ours", "A-3", 5, L.LKH3, "ok", 1000.0), "time": 5.0},
    ]
    for r in rows:
        append(store, r)
    with open(store, "ab") as f:  # a torn last member (an interrupted append) is dropped
        f.write(b"\x1f\x8b\x08\x00garbage")
    return store


def test_store_state_resumes(tmp_path):
    rows = peers.load(_store(tmp_path))
    assert len(rows) == 14  # the torn member dropped
    done, pending = peers.store_state(rows)
    assert ("A-3", 0, 60.0, L.LKH3) in done and ("B-3", 2, 60.0, L.LKH3) in done
    assert ("C-3s", 0, 60.0, L.HGS) in done  # not applicable: nothing to do
    assert list(pending) == [("C-3s", 0, 60.0, L.PYVRP)]  # only sine+ is left, with the peer's wall
    assert peers._given(pending[("C-3s", 0, 60.0, L.PYVRP)]) == 61.5
    assert peers._given({"routes": None, "wall": 0.2, "budget": 60.0}) == 60.0


def test_table_on_a_synthetic_store(tmp_path):
    store = _store(tmp_path)
    text = _printed(lambda: peers.table(argparse.Namespace(store=str(store), time=None, panel="held-out")))
    head = next(line for line in text.splitlines() if line.startswith("- held-out min-max vs LKH-3"))
    g = math.sqrt(math.sqrt(0.9) * 1.1)  # cells A (sqrt 0.9) and B (1.1)
    assert f"sine+/peer {g:.4f}" in head and "over 2 cells, 3 runs a side" in head
    assert "worst cell B-3 1.1000" in head and "sine+ 1, peer 1" in head
    assert "| A-3 |" in text and "| 60 | LKH-3 | 2 of 2 |" in text  # the 5-s runs left out
    assert "vs HGS-CVRP" not in text  # not applicable on every seed: no line
    assert "vs PyVRP ILS: no cell with both sides feasible" in text
    t5 = _printed(lambda: peers.table(argparse.Namespace(store=str(store), time=5.0, panel="held-out")))
    assert "sine+/peer 1000.0000" in t5
    summary = report._live_headline("held-out")(text)
    assert summary.startswith("held-out min-max vs LKH-3") and "dev" not in summary


def test_dry_run_plans_what_is_not_stored(tmp_path):
    store = tmp_path / "none.jsonl.gz"
    cells = "tsp225-3,tsp225-3s"
    argv = ["run", "--cells", cells, "--seeds", "0,1", "--time", "5", "--store", str(store), "--dry-run"]
    text = _printed(lambda: peers.main(argv))
    assert "6 (peer, sine+) pairs" in text and not store.exists()
    assert text.count(" s HGS-CVRP") == 2 and text.count(" s LKH-3") == 2


def test_published_table_reads_the_old_store():
    store = ROOT / "benchmarks" / "peers_minsum.jsonl"
    if not store.is_file():
        pytest.skip("no old store")
    args = argparse.Namespace(time=30.0, figure=None)
    text = _printed(
        lambda: _peers_published.table(args, "minsum", store, peers.MINSUM_CELLS, peers.LKH3_MINMAX)
    )
    assert "geometric mean sine+/PyVRP" in text and "| eil51-2s |" in text


# ------------------------------------------------------------------------------ live, where installed
@pytest.mark.skipif(importlib.util.find_spec("hygese") is None, reason="hygese is not installed")
def test_hgs_cvrp_live():
    prob = _problem(n=13, m=3, min_targets=1, max_targets=4)
    run = L.hgs_cvrp(prob, 0.5, 0, slack=0.2)
    assert run.status == "ok", run.error
    assert math.isclose(run.total, sj.evaluate(prob, run.routes).total)
    assert math.isclose(run.total, run.info["cost"], rel_tol=1e-9)  # floats kept: HGS's own cost
    assert all(len(r) <= 4 for r in run.routes)


LKH3_BIN = L.lkh3_binary() or L.lkh3_binary(peers.LKH3_BUILT)


@pytest.mark.skipif(LKH3_BIN is None, reason="no LKH-3 binary ($LKH3_BIN, benchmarks/build_lkh3.sh)")
def test_lkh3_live():
    prob = _problem(n=13, m=3)
    run = L.lkh3_mtsp(prob, "MINMAX", 0.3, 0, LKH3_BIN)
    assert run.status == "ok", run.error
    assert math.isclose(run.max, sj.evaluate(prob, run.routes).max)


@pytest.mark.skipif(importlib.util.find_spec("pyvrp") is None, reason="pyvrp is not installed")
def test_pyvrp_live():
    prob = _problem(n=13, m=3, min_targets=1, max_targets=4)
    run = L.pyvrp_eps(prob, None, 0.5, 0)
    assert run.status == "ok", run.error
    assert len(run.routes) == 3 and all(1 <= len(r) <= 4 for r in run.routes)


def test_run_loop_stores_resumes_and_pairs_times(tmp_path, monkeypatch):
    """The run loop with stand-in solvers: every pair stored, a rerun runs nothing, a peer row
    without its sine+ row gets only sine+, with the peer's measured wall time."""
    prob = _problem(n=13, m=3, min_targets=1, max_targets=4)
    calls: list = []

    def fake_peer(peer, cell, prob_, T, seed, binary):
        calls.append(("peer", peer, seed))
        if peer == L.HGS:
            return L.PeerRun(peer, "MINSUM", None, T, status="failed", wall=0.1, error="crashed")
        routes = [np.arange(1, 5), np.arange(5, 9), np.arange(9, 13)]
        return L.rescore(L.PeerRun(peer, "eps", None, T, wall=T + 0.5, routes=routes, status="ok"), prob_)

    def fake_ours(prob_, lam, seconds, seed):
        calls.append(("ours", seconds, seed))
        return {
            "time_limit": seconds,
            "status": "ok",
            "wall": seconds,
            "routes": None,
            "total": 1.0,
            "max": 1.0,
        }

    monkeypatch.setattr(peers, "run_peer", fake_peer)
    monkeypatch.setattr(peers, "run_ours", fake_ours)
    monkeypatch.setattr(peers, "cell_problem", lambda cell: prob)
    store = tmp_path / "s.jsonl.gz"
    argv = [
        "run",
        "--cells",
        "tsp225-3s",
        "--seeds",
        "0",
        "--time",
        "2",
        "--store",
        str(store),
        "--no-warmup",
    ]
    _printed(lambda: peers.main(argv))
    # HGS failed without routes: sine+ gets the budget (2 s); PyVRP's wall was 2.5 s
    assert calls == [("peer", L.HGS, 0), ("ours", 2.0, 0), ("peer", L.PYVRP, 0), ("ours", 2.5, 0)]
    rows = peers.load(store)
    assert [r["kind"] for r in rows] == ["peer", "ours", "peer", "ours"]
    assert rows[2]["routes"] == [[1, 2, 3, 4], [5, 6, 7, 8], [9, 10, 11, 12]]
    calls.clear()
    _printed(lambda: peers.main(argv))
    assert calls == []  # everything stored
    append(store, {**rows[2], "seed": 1})  # a peer row of seed 1 cut off before its sine+ run
    _printed(lambda: peers.main([*argv[:4], "0,1", *argv[5:]]))
    assert calls == [("peer", L.HGS, 1), ("ours", 2.0, 1), ("ours", 2.5, 1)]


def test_warm_up_keeps_going_on_a_failure_and_stops_on_an_interrupt(monkeypatch):
    def broken(*a, **k):
        raise RuntimeError("no memory")

    monkeypatch.setattr(peers.sj, "solve", broken)
    out = peers.warm_up(_problem(), 0.0, 0)
    assert out["warmup_error"] == "RuntimeError: no memory" and out["warmup_wall"] >= 0
    monkeypatch.setattr(
        peers.sj, "solve", lambda *a, **k: argparse.Namespace(stop_reason="interrupted", runtime=0.5)
    )
    with pytest.raises(KeyboardInterrupt):
        peers.warm_up(_problem(), 0.0, 0)
    with pytest.raises(KeyboardInterrupt):
        peers.run_ours(_problem(), 0.0, 1.0, 0)


def test_pairs_match_the_sine_run_to_its_peer_run():
    first = {**_row("peer", "A-3", 0, L.LKH3, "ok", 100.0), "attempt": "x"}
    ours = {**_row("ours", "A-3", 0, L.LKH3, "ok", 90.0), "attempt": "x"}
    later = {**_row("peer", "A-3", 0, L.LKH3, "ok", 80.0), "attempt": "y"}  # a peer run with no sine+ run
    got = peers.pairs([first, ours, later])[("A-3", 0, 60.0, L.LKH3)]
    assert got["peer"] is first and got["ours"] is ours
    assert peers.pairs([first, later])[("A-3", 0, 60.0, L.LKH3)]["peer"] is later
