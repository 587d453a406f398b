"""Host-side structural priors: MST, Christofides, bias matrices, partitions, candidates, cache."""

from __future__ import annotations

import ast
import itertools
import os
import subprocess
import sys
import threading
from functools import cache
from pathlib import Path

import networkx as nx
import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

import sine_jax as sj
from sine_jax import _cache as pcache
from sine_jax import plotting, priors

SHARED = Path(__file__).resolve().parents[2] / "shared"


def _data_dir() -> Path:
    from sine_jax.problem.tsplib import find_file

    try:
        return find_file("eil51").parent
    except FileNotFoundError:
        return SHARED / "tsplib"


DATA = _data_dir()
PKG = Path(priors.__file__).resolve().parent


def _paper_instances() -> list[str]:
    from experiments.paper import load_results  # the checkout's (tests/conftest.py puts it on the path)

    names = {k[1] for k in load_results() if k[0] == "tsplib"}
    # The tables also list an instance without a TSPLIB file ("unknown500"); keep real files.
    return sorted((n for n in names if (DATA / f"{n}.tsp").exists()), key=lambda n: (_dim(n), n))


def _dim(name: str) -> int:
    with open(DATA / f"{name}.tsp") as f:
        for line in f:
            if line.upper().startswith("DIMENSION"):
                return int(line.split(":")[1])
    raise AssertionError(name)


def _best() -> dict[str, float]:
    out = {}
    with open(DATA / "bestSolutions.txt") as f:
        for line in f:
            if ":" in line:
                k, v = line.split(":", 1)
                out[k.strip()] = float(v.split()[0])
    return out


PAPER = _paper_instances() if DATA.exists() else []
BEST = _best() if (DATA / "bestSolutions.txt").exists() else {}
needs_data = pytest.mark.skipif(len(PAPER) < 20, reason="TSPLIB data or paper tables missing")


@cache
def load(name: str, rounding: str = "exact") -> sj.Instance:
    return sj.load_tsplib(str(DATA / f"{name}.tsp"), rounding=rounding)


@pytest.fixture(autouse=True)
def _private_cache(tmp_path, monkeypatch):
    """Each test's priors in a fresh cache folder."""
    monkeypatch.setattr(pcache._STATE, "root", tmp_path / "cache")


def _nx_weight(inst: sj.Instance) -> float:
    """networkx Kruskal weight on the complete graph, zero-length edges included."""
    d = inst.dist
    iu, ju = np.triu_indices(inst.n, 1)
    g = nx.Graph()
    g.add_nodes_from(range(inst.n))
    g.add_weighted_edges_from(zip(iu.tolist(), ju.tolist(), d[iu, ju].tolist()))
    return nx.minimum_spanning_tree(g, algorithm="kruskal").size(weight="weight")


def _assert_spanning_tree(t: priors.SpanningTree, nodes) -> None:
    nodes = np.asarray(nodes)
    assert t.edges.shape == (len(nodes) - 1, 2)
    assert np.all(t.edges[:, 0] < t.edges[:, 1])
    assert np.isin(t.edges, nodes).all()
    g = nx.Graph(t.edges.tolist())
    g.add_nodes_from(nodes.tolist())
    assert nx.is_tree(g)


def _bottleneck_certificate(inst: sj.Instance, t: priors.SpanningTree) -> None:
    """Cycle property: every pair's distance >= the largest tree edge on its tree path."""
    n = inst.n
    d = inst.dist
    w = d[t.edges[:, 0], t.edges[:, 1]]
    comp = [[i] for i in range(n)]
    owner = np.arange(n)
    bott = np.zeros((n, n))
    for e in np.argsort(w, kind="stable"):
        a, b = owner[t.edges[e, 0]], owner[t.edges[e, 1]]
        assert a != b
        ca, cb = np.asarray(comp[a]), np.asarray(comp[b])
        bott[np.ix_(ca, cb)] = w[e]
        bott[np.ix_(cb, ca)] = w[e]
        comp[a].extend(comp[b])
        owner[cb] = a
        comp[b] = []
    assert np.all(d >= bott - 1e-9 * max(1.0, d.max()))


def _rand_inst(n=300, seed=0, dup=False, metric="euclidean", rounding="exact"):
    rng = np.random.default_rng(seed)
    xy = rng.random((n, 2)) * 1000
    if dup:
        xy = np.round(xy / 40) * 40  # many duplicate points
    return sj.Instance.from_coords(xy, metric=metric, rounding=rounding, name=f"rand{n}")


# ------------------------------------------------------------------------------------------ MST
@needs_data
def test_mst_weight_equals_networkx_on_small_paper_instances():
    """MST weight equals networkx's Kruskal on the complete graph (paper instances, n <= 600)."""
    for name in [n for n in PAPER if _dim(n) <= 600]:
        inst = load(name)
        t = priors.mst(inst, cache=False)
        _assert_spanning_tree(t, np.arange(inst.n))
        assert t.weight == pytest.approx(_nx_weight(inst), rel=1e-12), name


@needs_data
def test_mst_is_minimal_on_all_paper_instances_by_certificate():
    """All 20 paper instances: dense MST passes the cycle-property certificate; sparse agrees."""
    assert len(PAPER) == 20
    for name in PAPER:
        inst = load(name)
        t = priors.mst(inst, cache=False)
        assert t.method == "dense" and t.exact
        _bottleneck_certificate(inst, t)
        sp = priors.mst(inst, method="sparse", cache=False)
        assert sp.method == "delaunay"
        assert sp.weight == pytest.approx(t.weight, rel=1e-12), name


@pytest.mark.slow
@needs_data
def test_mst_weight_equals_networkx_on_all_paper_instances():
    """MST weight equals networkx's Kruskal on the complete graph for all 20 paper instances."""
    for name in PAPER:
        for rounding in ("exact", "tsplib"):
            inst = load(name, rounding)
            assert priors.mst(inst, cache=False).weight == pytest.approx(_nx_weight(inst), rel=1e-12), name


def test_mst_duplicate_points_keep_zero_edges():
    """Duplicate points: zero-length edges are kept (dense and sparse), weight = networkx's."""
    inst = _rand_inst(400, dup=True)
    assert len(np.unique(inst.coords, axis=0)) < inst.n
    ref = _nx_weight(inst)
    for method in ("dense", "sparse"):
        t = priors.mst(inst, method=method, cache=False)
        _assert_spanning_tree(t, np.arange(inst.n))
        assert t.weight == pytest.approx(ref, rel=1e-12)


@pytest.mark.parametrize(
    "metric,rounding",
    [
        ("euclidean", "exact"),
        ("euclidean", "tsplib"),
        ("ceil", "tsplib"),
        ("att", "tsplib"),
        ("manhattan", "exact"),
        ("max", "tsplib"),
    ],
)
def test_mst_sparse_path_matches_dense(metric, rounding):
    """The Delaunay / kNN path gives a spanning tree of the dense MST's weight (duplicates too)."""
    inst = _rand_inst(700, seed=3, dup=True, metric=metric, rounding=rounding)
    dense = priors.mst(inst, method="dense", cache=False)
    sp = priors.mst(inst, method="sparse", cache=False)
    _assert_spanning_tree(sp, np.arange(inst.n))
    if metric in ("euclidean", "ceil", "att"):
        assert sp.exact and sp.weight == pytest.approx(dense.weight, rel=1e-12)
    else:
        assert not sp.exact and dense.weight <= sp.weight <= dense.weight * (1 + 1e-3)


def test_mst_sparse_path_on_the_sphere_and_on_a_line():
    """Haversine (cap and whole globe) and collinear points: sparse MST weight = dense MST."""
    rng = np.random.default_rng(1)
    cap = sj.Instance.from_latlon(np.c_[rng.uniform(-80, -65, 600), rng.uniform(-180, 180, 600)])
    globe = sj.Instance.from_latlon(
        np.c_[np.degrees(np.arcsin(rng.uniform(-1, 1, 500))), rng.uniform(-180, 180, 500)]
    )
    t = np.arange(120) % 17
    line = sj.Instance.from_coords(np.c_[3.0 * t, -2.0 * t + 1])
    for inst in (cap, globe, line):
        dense = priors.mst(inst, method="dense", cache=False)
        sp = priors.mst(inst, method="sparse", cache=False)
        _assert_spanning_tree(sp, np.arange(inst.n))
        assert sp.exact and sp.weight == pytest.approx(dense.weight, rel=1e-12)


def test_mst_helpers_and_subsets():
    """matrix / degree / neighbours are consistent; a node subset gets the subset's MST."""
    inst = _rand_inst(60, seed=5)
    t = priors.mst(inst, cache=False)
    m = t.matrix
    assert m.shape == (60, 60) and m.dtype == bool and np.array_equal(m, m.T) and m.sum() == 2 * 59
    assert np.array_equal(t.degree, m.sum(1))
    for i in (0, 17, 59):
        assert np.array_equal(t.neighbors(i), np.flatnonzero(m[i]))
    assert all(np.array_equal(a, np.flatnonzero(m[i])) for i, a in enumerate(t.adjacency_list()))
    assert np.array_equal(t.odd_vertices(), np.flatnonzero(t.degree % 2))
    sub = np.arange(0, 60, 3)
    ts = priors.mst(inst, nodes=sub, cache=False)
    _assert_spanning_tree(ts, sub)
    sub_inst = sj.Instance.from_coords(inst.coords[sub])
    assert ts.weight == pytest.approx(priors.mst(sub_inst, cache=False).weight)
    assert ts.matrix.shape == (60, 60)
    assert priors.mst(sj.Instance.from_coords([[0.0, 0.0]]), cache=False).edges.shape == (0, 2)


def test_mst_explicit_weights_match_networkx():
    """Explicit weight matrices (no coordinates) use the dense path and match networkx."""
    rng = np.random.default_rng(2)
    d = rng.integers(0, 50, (80, 80)).astype(float)
    d = np.triu(d, 1) + np.triu(d, 1).T
    inst = sj.Instance.from_matrix(d)
    assert priors.mst(inst, cache=False).weight == pytest.approx(_nx_weight(inst))
    with pytest.raises(ValueError, match="method"):
        priors.mst(inst, method="sparse")


# ---------------------------------------------------------------------------------- Christofides
def _assert_cycle(tour, nodes):
    tour = np.asarray(tour)
    assert tour.ndim == 1 and np.array_equal(np.sort(tour), np.sort(np.asarray(nodes)))


@needs_data
def test_christofides_within_three_halves_on_small_paper_instances():
    """n <= 300 paper instances: auto picks exact matching; tour valid and <= 1.5 x optimum."""
    names = [n for n in PAPER if _dim(n) <= 300 and n in BEST]
    assert len(names) >= 5
    for name in names:
        inst = load(name, "tsplib")
        c = priors.christofides(inst, cache=False)
        assert c.matching == "exact"
        _assert_cycle(c.tour, np.arange(inst.n))
        assert c.length == pytest.approx(priors.cycle_length(inst, c.tour))
        assert c.mst_weight <= c.length <= 1.5 * BEST[name], name
        assert c.length >= BEST[name]
        assert c.mst_weight + c.matching_weight >= c.length  # shortcutting never lengthens


@pytest.mark.slow
@needs_data
def test_christofides_exact_and_greedy_on_all_paper_instances():
    """Exact matching (n <= 600) within 1.5 x optimum; greedy on all 20: valid, <= 2 x optimum."""
    for name in PAPER:
        inst = load(name, "tsplib")
        matchings = ("exact", "greedy") if inst.n <= 600 else ("greedy",)
        for matching in matchings:
            c = priors.christofides(inst, matching=matching, cache=False)
            assert c.matching == matching
            _assert_cycle(c.tour, np.arange(inst.n))
            if name in BEST:
                bound = 1.5 if matching == "exact" else 2.0
                assert BEST[name] <= c.length <= bound * BEST[name], (name, matching)


def test_christofides_auto_threshold_and_greedy_fallback():
    """auto switches to greedy above AUTO_EXACT_MAX_ODD odd vertices; greedy tours are valid."""
    inst = _rand_inst(900, seed=4)
    t = priors.mst(inst, cache=False)
    assert t.odd_vertices().size > priors.AUTO_EXACT_MAX_ODD
    c = priors.christofides(inst, cache=False)
    assert c.matching == "greedy"
    _assert_cycle(c.tour, np.arange(inst.n))
    assert c.length <= 2.0 * t.weight  # greedy keeps the double-tree bound in practice
    small = _rand_inst(40, seed=4)
    assert priors.christofides(small, cache=False).matching == "exact"
    with pytest.raises(ValueError, match="matching"):
        priors.christofides(small, matching="blossom")


def test_christofides_small_and_degenerate_inputs():
    """1-3 nodes, all-duplicate points and node subsets give valid cycles."""
    for xy in ([[0, 0]], [[0, 0], [1, 1]], [[0, 0], [1, 0], [0, 1]], [[2, 2]] * 6):
        inst = sj.Instance.from_coords(np.asarray(xy, float))
        c = priors.christofides(inst, cache=False)
        _assert_cycle(c.tour, np.arange(inst.n))
    inst = _rand_inst(120, seed=8, dup=True)
    sub = np.arange(1, 120, 2)
    c = priors.christofides(inst, nodes=sub, cache=False)
    _assert_cycle(c.tour, sub)
    assert c.tour[0] == sub[0]


def test_greedy_matching_is_perfect_on_both_candidate_paths(monkeypatch):
    """Greedy matching pairs every vertex exactly once (all-pairs and kNN-candidate rounds)."""
    from sine_jax.priors import initial_tour

    inst = _rand_inst(600, seed=6, dup=True)
    odd = np.arange(0, 600, 2)[:300]
    full = priors.greedy_matching(inst, odd)
    monkeypatch.setattr(initial_tour, "GREEDY_ALL_PAIRS", 10)
    monkeypatch.setattr(initial_tour, "GREEDY_CANDIDATES", 2)
    knn = priors.greedy_matching(inst, odd)
    for pairs in (full, knn):
        assert pairs.shape == (150, 2)
        assert np.array_equal(np.sort(pairs.ravel()), np.sort(odd))
    with pytest.raises(ValueError, match="even"):
        priors.greedy_matching(inst, odd[:-1])


# -------------------------------------------------------------------------------- bias matrices
def test_backbone_log_bias_and_restricted_backbone():
    """log ψ is log ω exactly on MST edges; B_k keeps backbone edges inside one subset."""
    inst = _rand_inst(50, seed=9)
    prob = sj.Problem(inst, 3, depots=[0, 1, 2])
    t = priors.mst(prob, cache=False)
    lb = priors.backbone_log_bias(prob, 3.0)
    assert lb.dtype == np.float32 and lb.shape == (50, 50)
    assert np.array_equal(lb != 0, t.matrix)
    assert np.allclose(lb[t.matrix], np.log(3.0))
    assert np.array_equal(priors.backbone_log_bias(t, 1.0), np.zeros((50, 50), np.float32))
    with pytest.raises(ValueError, match="omega"):
        priors.backbone_log_bias(t, 0.0)
    labels = priors.partition(prob, "kmeans")
    b = priors.restricted_backbone(t, labels)
    i, j = np.nonzero(t.matrix)
    brute = np.zeros((50, 50), bool)
    keep = (labels[i] == labels[j]) & (labels[i] >= 0)
    brute[i[keep], j[keep]] = True
    assert np.array_equal(b, brute)
    bd = priors.restricted_backbone(t, labels, robot_depots=prob.robot_depots)
    dep = prob.robot_depots
    for a, c in zip(i, j):
        inside = labels[a] == labels[c] >= 0
        inside |= labels[c] >= 0 and dep[labels[c]] == a
        inside |= labels[a] >= 0 and dep[labels[a]] == c
        assert bd[a, c] == inside
    assert not bd[~t.matrix].any()


def test_tour_edges_and_shortcut_tour():
    """tour_edges marks exactly the cycle's edges; shortcut_tour keeps the subset in tour order."""
    tour = np.array([3, 0, 4, 1, 2])
    e = priors.tour_edges(tour, 6)
    want = {(3, 0), (0, 4), (4, 1), (1, 2), (2, 3)}
    assert e.sum() == 10 and np.array_equal(e, e.T)
    assert all(e[a, b] for a, b in want)
    assert priors.tour_edges([1, 4], 5).sum() == 2 and priors.tour_edges([2], 5).sum() == 0
    assert priors.shortcut_tour(tour, [2, 4, 3]).tolist() == [3, 4, 2]
    with pytest.raises(ValueError, match="not on the tour"):
        priors.shortcut_tour(tour, [5])
    inst = _rand_inst(80, seed=10)
    c = priors.christofides(inst, cache=False)
    sub = np.arange(0, 80, 4)
    r = priors.shortcut_tour(c.tour, sub)
    _assert_cycle(r, sub)
    assert priors.cycle_length(inst, r) <= c.length + 1e-9  # triangle inequality


# ----------------------------------------------------------------------------------- partitions
def _problems():
    inst = load("eil51") if DATA.exists() else _rand_inst(51, seed=11)
    big = _rand_inst(230, seed=12, dup=True)
    return {
        "free": sj.Problem(inst, 4),
        "shared": sj.Problem(inst, 3, depots=0),
        "per_robot": sj.Problem(inst, 3, depots=[1, 20, 40]),
        "bounded": sj.Problem(
            big, 4, depots=7, min_targets=[10, 10, 10, 90], max_targets=[30, 229, 229, 229]
        ),
        "free_big": sj.Problem(big, 8),
    }


@pytest.mark.parametrize("method", ["angle", "kmeans", "mst"])
@pytest.mark.parametrize("case", ["free", "shared", "per_robot", "bounded", "free_big"])
def test_partition_exact_balanced_deterministic(method, case):
    """Each target in exactly one subset, -1 on depots, sizes as promised, same result twice."""
    prob = _problems()[case]
    labels = priors.partition(prob, method, seed=3)
    assert labels.shape == (prob.n,) and labels.dtype == np.int64
    dep = prob.depot_list(prob.depots)
    assert np.all(labels[dep] == -1)
    assert np.all((labels[prob.targets] >= 0) & (labels[prob.targets] < prob.n_robots))
    sizes = np.bincount(labels[prob.targets], minlength=prob.n_robots)
    assert np.array_equal(sizes, priors.balanced_sizes(prob))
    lo, hi = prob.bounds
    assert np.all((lo <= sizes) & (sizes <= hi))
    if case != "bounded":
        q = prob.n_targets // prob.n_robots
        assert set(sizes.tolist()) <= {q, q + 1}
    assert np.array_equal(labels, priors.partition(prob, method, seed=3))


def test_balanced_sizes_water_filling():
    """Balanced sizes: floor/ceil without binding bounds, most even sizes within bounds."""
    inst = _rand_inst(51, seed=0)
    assert priors.balanced_sizes(sj.Problem(inst, 4)).tolist() == [13, 13, 13, 12]
    assert priors.balanced_sizes(sj.Problem(inst, 5, depots=0)).tolist() == [10] * 5
    p = sj.Problem(inst, 3, min_targets=[5, 5, 25], max_targets=[12, 51, 51])
    assert priors.balanced_sizes(p).tolist() == [12, 14, 25]
    p = sj.Problem(inst, 3, min_targets=1, max_targets=[10, 30, 30])
    assert priors.balanced_sizes(p).tolist() == [10, 21, 20]
    with pytest.raises(ValueError, match="sizes"):
        priors.partition(sj.Problem(inst, 2), "angle", sizes=[30, 20])
    lab = priors.partition(sj.Problem(inst, 2), "angle", sizes=[40, 11])
    assert np.bincount(lab).tolist() == [40, 11]


def test_balanced_assignment_is_optimal():
    """Capacitated assignment equals linear_sum_assignment on cluster slots (random costs)."""
    rng = np.random.default_rng(0)
    for trial in range(20):
        n, m = int(rng.integers(5, 60)), int(rng.integers(2, 7))
        cost = rng.random((n, m)) if trial % 2 else rng.integers(0, 4, (n, m)).astype(float)
        s = np.full(m, n // m)
        s[: n % m] += 1
        lab = priors.balanced_assignment(cost, s)
        assert np.array_equal(np.bincount(lab, minlength=m), s)
        r, c = linear_sum_assignment(np.repeat(cost, s, axis=1))
        assert cost[np.arange(n), lab].sum() == pytest.approx(cost[r, np.repeat(np.arange(m), s)[c]].sum())


def test_angle_cuts_fall_into_the_empty_directions():
    """Two arcs separated by empty sectors: a 2-way angle partition returns the two arcs."""
    a = np.radians(np.r_[np.linspace(0, 60, 10), np.linspace(180, 240, 10)])
    inst = sj.Instance.from_coords(np.c_[np.cos(a), np.sin(a)] * 100)
    lab = priors.partition(sj.Problem(inst, 2), "angle")
    assert len(set(lab[:10])) == 1 and len(set(lab[10:])) == 1 and lab[0] != lab[10]


def test_mst_partition_connected_when_possible():
    """Points on a path: the MST cut gives contiguous (connected) blocks, no fallback moves."""
    inst = sj.Instance.from_coords(np.c_[np.arange(23.0), np.zeros(23)])
    lab, info = priors.partition(sj.Problem(inst, 4), "mst", info=True)
    assert info == {"method": "mst", "disconnected_moves": 0}
    assert np.count_nonzero(np.diff(lab)) == 3


def test_per_robot_parts_are_matched_to_their_depots():
    """Per-robot depots: the part-to-robot matching is optimal on mean depot distance."""
    prob = _problems()["per_robot"]
    inst = prob.instance
    for method in ("angle", "kmeans", "mst"):
        lab = priors.partition(prob, method)
        dep = prob.robot_depots
        cost = np.array(
            [[inst.pair(dep[r], np.flatnonzero(lab == k)).mean() for r in range(3)] for k in range(3)]
        )
        mine = sum(cost[k, k] for k in range(3))
        assert (
            mine <= min(sum(cost[p[r], r] for r in range(3)) for p in itertools.permutations(range(3))) + 1e-9
        )


def test_partition_explicit_weights_without_coordinates():
    """Explicit weights, no coords: kmeans (via MDS) and mst work; angle raises ValueError."""
    xy = np.random.default_rng(13).random((40, 2))
    d = np.sqrt(((xy[:, None] - xy[None]) ** 2).sum(-1))
    prob = sj.Problem(sj.Instance.from_matrix(d), 4)
    for method in ("kmeans", "mst"):
        lab = priors.partition(prob, method)
        assert np.bincount(lab).tolist() == [10, 10, 10, 10]
    with pytest.raises(ValueError, match="angle"):
        priors.partition(prob, "angle")
    with pytest.raises(ValueError, match="method"):
        priors.partition(prob, "spectral")


def test_plot_partition_draws_with_agg():
    """plot_partition returns the Axes it drew on (Agg backend)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    prob = _problems()["shared"]
    fig, ax = plt.subplots()
    out = plotting.plot_partition(prob, priors.partition(prob, "angle"), ax=ax)
    assert out is ax and len(ax.collections) == prob.n_robots + 1
    plt.close(fig)


# ----------------------------------------------------------------------------------- candidates
def _brute_knn_dist(inst, k):
    d = np.array(inst.dist, dtype=float)
    np.fill_diagonal(d, np.inf)
    return np.sort(d, axis=1)[:, :k]


@pytest.mark.parametrize(
    "inst",
    [
        _rand_inst(150, seed=14),
        _rand_inst(150, seed=15, dup=True, rounding="tsplib"),
        _rand_inst(150, seed=16, metric="manhattan"),
        _rand_inst(150, seed=17, metric="max"),
        sj.Instance.from_latlon(
            np.c_[
                np.random.default_rng(18).uniform(-60, 60, 150),
                np.random.default_rng(19).uniform(-180, 180, 150),
            ]
        ),
    ],
    ids=["euclid", "tsplib-dup", "manhattan", "max", "haversine"],
)
def test_candidates_match_brute_force(inst):
    """k nearest neighbours (self excluded) have the brute-force distances, nearest first."""
    nb = priors.candidates(inst, k=12)
    assert nb.shape == (inst.n, 12) and nb.dtype == np.int32
    assert not np.any(nb == np.arange(inst.n)[:, None])
    assert all(len(set(r)) == 12 for r in nb.tolist())
    got = inst.pair(np.arange(inst.n)[:, None], nb)
    assert np.allclose(got, _brute_knn_dist(inst, 12))


def test_candidates_explicit_clip_and_backbone_union():
    """Explicit weights via dense rows; k clipped to n-1; backbone neighbours united, -1 padded."""
    rng = np.random.default_rng(20)
    d = rng.integers(1, 100, (30, 30)).astype(float)
    d = np.triu(d, 1) + np.triu(d, 1).T
    inst = sj.Instance.from_matrix(d)
    nb = priors.candidates(inst, k=5)
    assert np.allclose(inst.pair(np.arange(30)[:, None], nb), _brute_knn_dist(inst, 5))
    assert priors.candidates(inst, k=100).shape == (30, 29)
    t = priors.mst(inst, cache=False)
    nbb = priors.candidates(inst, k=2, include_backbone=True)
    assert nbb.shape[1] > 2 and np.array_equal(nbb[:, :2], priors.candidates(inst, k=2))
    for i in range(30):
        row = nbb[i][nbb[i] >= 0]
        assert len(set(row.tolist())) == row.size
        assert set(row.tolist()) == set(nb[i, :2].tolist()) | set(t.neighbors(i).tolist())
        assert np.all(nbb[i][row.size :] == -1)
    with pytest.raises(ValueError, match="k"):
        priors.candidates(inst, k=0)


# ---------------------------------------------------------------------------------------- cache
def test_cache_returns_identical_results_and_can_be_disabled(monkeypatch):
    """A second call reads the entry and returns identical arrays; with the cache off
    (``configure(cache=False)``) nothing is written."""
    inst = _rand_inst(120, seed=21)
    a = priors.christofides(inst)
    big = _rand_inst(400, seed=21)
    t1 = priors.mst(big)  # small trees are recomputed, not cached
    files = sorted(pcache.PRIORS.folder.glob("*.bin"))
    assert sorted(f.name.split("-")[0] for f in files) == ["christofides", "mst"]
    b = priors.christofides(inst)
    assert np.array_equal(a.tour, b.tour) and a.length == b.length and a.matching == b.matching
    t2, t3 = priors.mst(big), priors.mst(big, cache=False)
    assert (
        np.array_equal(t1.edges, t2.edges) and np.array_equal(t2.edges, t3.edges) and t1.weight == t2.weight
    )
    assert pcache.PRIORS.clear() == len(files)
    folder = pcache.PRIORS.folder
    monkeypatch.setattr(pcache._STATE, "root", None)
    priors.christofides(inst)
    assert not list(folder.glob("*.bin"))


def test_cache_key_depends_on_content_and_parameters():
    """Keys differ by instance content, prior name and parameters; corrupt entries are misses."""
    h1, h2 = _rand_inst(20, seed=1).content_hash(), _rand_inst(20, seed=2).content_hash()
    k = pcache.make_key("mst", h1, method="dense")
    assert k != pcache.make_key("mst", h2, method="dense")
    assert k != pcache.make_key("mst", h1, method="sparse") != pcache.make_key("tree", h1, method="dense")
    assert pcache.arrays(k, lambda: {"x": np.arange(3)})["x"].tolist() == [0, 1, 2]
    pcache.PRIORS.path(k).write_bytes(b"not an entry")
    with pytest.warns(pcache.CacheWarning):
        assert pcache.PRIORS.get(k) is None


_WRITER = """
import sys, numpy as np
from sine_jax import _cache as c
c.configure(sys.argv[1])
x = np.arange(200_000, dtype=np.int64) * 7
for _ in range(int(sys.argv[3])):
    c.PRIORS.put(sys.argv[2], x.tobytes())
    got = c.PRIORS.get(sys.argv[2])
    assert got is not None and np.array_equal(np.frombuffer(got, np.int64), x)
print("ok")
"""


def test_cache_survives_concurrent_writers(tmp_path):
    """Two processes and four threads writing one key: every read is complete and identical."""
    key = pcache.make_key("stress", "h", n=1)
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", _WRITER, str(pcache.root()), key, "25"],
            env=dict(os.environ, JAX_PLATFORMS="cpu"),
            stdout=subprocess.PIPE,
            text=True,
        )
        for _ in range(2)
    ]
    x = np.arange(200_000, dtype=np.int64) * 7
    errors = []

    def work():
        try:
            for _ in range(25):
                pcache.PRIORS.put(key, x.tobytes())
                got = pcache.PRIORS.get(key)
                assert got is not None and np.array_equal(np.frombuffer(got, np.int64), x)
        except Exception as e:  # pragma: no cover - reported below
            errors.append(e)

    threads = [threading.Thread(target=work) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    outs = [p.communicate(timeout=120)[0] for p in procs]
    assert not errors and all(p.returncode == 0 for p in procs) and outs == ["ok\n", "ok\n"]
    assert not list(pcache.PRIORS.folder.glob("*.tmp"))  # no temp files left behind


# ---------------------------------------------------------------------------------- layer rules
def test_priors_never_import_jax():
    """The priors package is host-only: no module imports jax."""
    for path in PKG.glob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [node.module or ""]
            else:
                continue
            assert not any(n == "jax" or n.startswith("jax.") for n in names), path.name


# ---------------------------------------------------------------------------------- split partition
def _split_cost(problem, labels):
    """Sum of the stretches of the Christofides tour that split's labels cut, as routes."""
    d = problem.instance.distance_matrix()
    tour = priors.christofides(problem).tour
    total = 0.0
    for k in range(problem.n_robots):
        nodes = [int(v) for v in tour if labels[v] == k]
        if problem.mode == "shared":
            nodes = [int(problem.depots), *nodes]
        total += (
            sum(d[nodes[i], nodes[(i + 1) % len(nodes)]] for i in range(len(nodes))) if len(nodes) > 1 else 0
        )
    return total


def test_split_hand_checked_two_spokes():
    # depot at the origin, 3 targets out on +x and 3 on -x: min-sum with 3 each serves one spoke per robot
    xy = [[0, 0], [10, 0], [11, 0], [12, 0], [-10, 0], [-11, 0], [-12, 0]]
    prob = sj.Problem(sj.Instance.from_coords(xy), 2, depots=0, min_targets=3, max_targets=3)
    lab, info = priors.partition(prob, method="split", info=True)
    assert lab[0] == -1
    assert len(set(lab[1:4])) == 1 and len(set(lab[4:7])) == 1 and lab[1] != lab[4]
    assert info["split_total"] == pytest.approx(48.0)
    assert np.array_equal(priors.partition(prob, method="split"), lab)  # info changes nothing


@pytest.mark.parametrize("seed", range(5))
def test_split_sizes_follow_bounds_and_beat_the_balanced_cut(seed):
    xy = np.random.default_rng(seed).uniform(0, 100, (31, 2))
    inst = sj.Instance.from_coords(xy)
    prob = sj.Problem(inst, 3, depots=0, min_targets=4, max_targets=20)
    lab, info = priors.partition(prob, method="split", info=True)
    counts = np.bincount(lab[lab >= 0], minlength=3)
    assert counts.sum() == 30 and counts.min() >= 4 and counts.max() <= 20
    got = info["split_total"]
    assert got == pytest.approx(_split_cost(prob, lab))
    # the balanced cut of the same tour (10 / 10 / 10 from the depot) is one of the DP's candidates
    tour = priors.christofides(prob).tour
    k0 = int(np.flatnonzero(tour == 0)[0])
    order = np.roll(tour, -k0)[1:]
    even = np.full(31, -1)
    for k in range(3):
        even[order[10 * k : 10 * k + 10]] = k
    assert got <= _split_cost(prob, even) + 1e-9
    # free cycles with exact sizes, over the tour's rotations
    free = sj.Problem.balanced(inst, 3)
    labf, info = priors.partition(free, method="split", info=True)
    assert sorted(np.bincount(labf, minlength=3).tolist()) == [10, 10, 11]
    assert info["split_total"] == pytest.approx(_split_cost(free, labf))


def test_split_max_minimises_the_longest_stretch():
    # depot at 0; spokes of lengths 3 and 1 targets far out on ±x: with 2 robots and bounds 1..3,
    # min-max gives each spoke its own robot, and its longest route is no longer than min-sum's
    xy = [[0, 0], [10, 0], [20, 0], [30, 0], [-10, 0]]
    prob = sj.Problem(sj.Instance.from_coords(xy), 2, depots=0, min_targets=1, max_targets=3)
    lab, info = priors.partition(prob, method="split-max", info=True)
    assert lab[1] == lab[2] == lab[3] != lab[4]
    assert info["split_max"] == pytest.approx(60.0)
    for seed in range(3):
        xy = np.random.default_rng(seed).uniform(0, 100, (25, 2))
        prob = sj.Problem(sj.Instance.from_coords(xy), 3, depots=0, min_targets=2, max_targets=20)
        d = prob.instance.distance_matrix()
        tour = priors.christofides(prob).tour

        def longest(lab, tour=tour, d=d):
            out = 0.0
            for k in range(3):
                nodes = [0, *[int(v) for v in tour if lab[v] == k]]
                out = max(out, sum(d[nodes[i], nodes[(i + 1) % len(nodes)]] for i in range(len(nodes))))
            return out

        mm, info = priors.partition(prob, method="split-max", info=True)
        assert info["split_max"] == pytest.approx(longest(mm))
        assert longest(mm) <= longest(priors.partition(prob, method="split")) + 1e-9


def test_split_refuses_per_robot_depots():
    xy = np.random.default_rng(0).uniform(0, 1, (10, 2))
    prob = sj.Problem(sj.Instance.from_coords(xy), 2, depots=(0, 1))
    with pytest.raises(ValueError, match="method"):
        priors.partition(prob, method="split")


@pytest.mark.parametrize("depots", [None, 0, (0, 1, 2)])
def test_block_seed_tours_are_each_blocks_own_christofides_tour(depots):
    """``seed_tours="blocks"``: each block's members (its seed tour) follow a Christofides tour
    of the block's targets and its depot, read from the depot on; the partition is the same as
    with SINE's restricted tour, and on this instance the seeds are shorter in total."""
    from sine_jax.layout import prepare

    inst = sj.generators.uniform(120, seed=3)
    prob = sj.Problem.balanced(inst, 3, depots=depots)
    blocks = prepare(prob, 4, "kmeans", seed_tours="blocks")
    restricted = prepare(prob, 4, "kmeans")
    np.testing.assert_array_equal(blocks.priors["labels"], restricted.priors["labels"])
    dep = prob.robot_depots
    for k in range(3):
        members = blocks.layout.members[k]
        own = members[(members >= 0) & ~np.isin(members, [] if dep is None else dep)]
        nodes = own if dep is None else np.union1d(own, [dep[k]])
        tour = priors.christofides(prob, nodes=np.sort(nodes)).tour
        if dep is not None:
            tour = np.roll(tour, -int(np.flatnonzero(tour == dep[k])[0]))[1:]
        np.testing.assert_array_equal(own, tour)
    assert float(blocks.arrays.seed_lengths.sum()) < float(restricted.arrays.seed_lengths.sum())
    # "auto": blocks of at most AUTO_CAND_WIDTH targets keep the restricted tour
    auto = prepare(prob, 4, "kmeans", seed_tours="auto")
    np.testing.assert_array_equal(auto.layout.members, restricted.layout.members)
    with pytest.raises(ValueError, match="seed_tours"):
        prepare(prob, 4, "kmeans", seed_tours="nearest")
