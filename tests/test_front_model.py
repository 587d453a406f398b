"""The front as data: indicators (hypervolume, ε+ / ε×) checked by hand and by properties, the
``sine_jax.front/2`` JSON round trip, the older ``sine_jax.front/1`` files, bad files, plots."""

from __future__ import annotations

import json
import tempfile
from pathlib import Path
from types import SimpleNamespace

import matplotlib
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import sine_jax as sj
from sine_jax.front import (
    Front,
    FrontPoint,
    as_xy,
    epsilon_additive,
    epsilon_multiplicative,
    hypervolume,
    non_dominated,
    read_front_json,
    reference_point,
)
from sine_jax.solution_io import front_dict

matplotlib.use("Agg")

XY = [[0, 0], [10, 0], [10, 10], [0, 10], [-10, 5], [-5, -8], [5, -9]]
PROBLEM = sj.Problem(sj.Instance.from_coords(XY, name="star"), 3, depots=0)
TARGETS = list(range(1, 7))


def _point(routes, **kw) -> FrontPoint:
    ev = sj.evaluate(PROBLEM, routes)
    return FrontPoint(ev.total, ev.max, tuple(np.asarray(r, dtype=np.int64) for r in routes), **kw)


A = [[1, 2], [3, 4], [5, 6]]  # total 96.28, max 34.14
B = [[1], [2, 3, 4], [5, 6]]  # total 96.28, max 46.50: dominated by A
C = [[1, 2, 3, 4], [5], [6]]  # total 91.82, max 52.36
D = [[1, 2, 3], [4, 5], [6]]  # total 95.13, max 40


def _front() -> Front:
    """Four route sets of the star: three on the front, one dominated."""
    pts = [
        _point(A, lam=0.0, seed=1, source="lambda"),
        _point(D, lam=0.5, seed=2, source="lambda"),
        _point(C, eps=60.0, seed=3, source="epsilon"),
        _point(B, lam=0.25, seed=4, source="lambda"),
    ]
    return Front.from_points(pts, PROBLEM, {"algorithm": "test", "time_limit": 1.5})


pairs = st.lists(
    st.tuples(st.floats(0, 100, allow_nan=False), st.floats(0, 100, allow_nan=False)), min_size=1, max_size=12
)
positive_pairs = st.lists(st.tuples(st.floats(0.5, 100), st.floats(0.5, 100)), min_size=1, max_size=12)


def _weakly_dominates(a, b) -> bool:
    """Every point of ``b`` has a point of ``a`` no worse in both objectives (brute force)."""
    return all(any(p[0] <= q[0] and p[1] <= q[1] for p in a) for q in b)


# ----------------------------------------------------------------------------- by hand
def test_hypervolume_of_three_points_by_hand():
    """(1, 5), (2, 3), (4, 1) below (5, 6): strips 4·1 + 3·2 + 1·2 = 12 (the union of the boxes
    4 + 9 + 5 less their overlaps 3 and 3)."""
    pts = [(1, 5), (2, 3), (4, 1)]
    assert hypervolume(pts, (5, 6)) == 12.0
    assert hypervolume([*pts, (3, 4), (2, 3)], (5, 6)) == 12.0  # a dominated point, a duplicate
    assert hypervolume([*pts, (6, 0.5), (5, 0)], (5, 6)) == 12.0  # outside / on the reference
    assert hypervolume([], (5, 6)) == 0.0
    assert hypervolume(pts, (2, 6)) == 1.0  # only (1, 5) is below total 2


def test_epsilon_indicators_by_hand():
    a, b = [(1, 5), (4, 1)], [(2, 3)]
    assert epsilon_additive(a, b) == 2.0  # (1, 5) needs 2 in max, (4, 1) 2 in total
    assert epsilon_additive(b, a) == 2.0  # (2, 3) covers (1, 5) with 1, (4, 1) with 2
    assert epsilon_additive([(1, 1)], a + b) == 0.0
    assert epsilon_additive(a + b, [(1, 1)]) == 2.0  # the nearest, (2, 3), is 2 off in max
    assert epsilon_multiplicative(a, b) == pytest.approx(5 / 3)
    assert epsilon_multiplicative([(1, 1)], [(2, 4)]) == 0.5


def test_front_methods_and_reference_point():
    f = _front()
    assert [p.seed for p in f] == [3, 2, 1]  # by total; seed 4's point is dominated
    ref = reference_point(f, [(200.0, 10.0)])
    assert ref == pytest.approx((1.1 * 200.0, 1.1 * f.maxes.max()))
    assert reference_point(f, factor=1) == (f.totals.max(), f.maxes.max())
    assert f.hypervolume(ref) == hypervolume(f.points, ref) == hypervolume(as_xy(f), ref) > 0
    assert f.epsilon_additive(f) == 0.0 and f.epsilon_multiplicative(f) == 1.0
    shifted = [(t + 1, m + 2) for t, m in as_xy(f)]
    assert f.epsilon_additive(shifted) == -1.0
    assert f.epsilon_multiplicative([(t * 2, m * 2) for t, m in as_xy(f)]) == 0.5


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: hypervolume([(1, 2)], (1,)), r"ref: expected \(total_ref, max_ref\)"),
        (lambda: hypervolume([(1, 2)], (np.inf, 3)), r"ref: expected two finite numbers"),
        (lambda: hypervolume([(1, np.nan)], (5, 5)), r"points: every total and max must be finite"),
        (lambda: hypervolume([(1, 2, 3)], (5, 5)), r"points: expected .*shape \(1, 3\)"),
        (lambda: reference_point([(1, 2)], factor=0.9), r"factor: expected a finite number >= 1, got 0.9"),
        (lambda: reference_point(), r"fronts: need at least one point"),
        (lambda: reference_point([(1, 2)], []), None),
        (lambda: epsilon_additive([], [(1, 2)]), r"a: need at least one point"),
        (
            lambda: epsilon_multiplicative([(1, 2)], [(0, 2)]),
            r"b: every total and max must be finite and > 0",
        ),
    ],
)
def test_indicator_input_is_checked(call, message):
    if message is None:
        assert call() == pytest.approx((1.1, 2.2))
        return
    with pytest.raises(ValueError, match=message):
        call()


# ----------------------------------------------------------------------------- properties
@settings(max_examples=150, deadline=None)
@given(pts=pairs, data=st.data())
def test_hypervolume_properties(pts, data):
    ref = reference_point(pts)
    hv = hypervolume(pts, ref)
    subset = data.draw(st.lists(st.sampled_from(pts), max_size=len(pts)))
    assert hv >= hypervolume(subset, ref) - 1e-9 * max(1.0, hv)  # more points never dominate less
    i = data.draw(st.integers(0, len(pts) - 1))
    dt, dm = data.draw(st.floats(0, 50)), data.draw(st.floats(0, 50))
    assert hypervolume([*pts, (pts[i][0] + dt, pts[i][1] + dm)], ref) == hv  # a dominated point adds nothing
    assert hypervolume(
        non_dominated([SimpleNamespace(total=t, max=m) for t, m in pts]), ref
    ) == pytest.approx(hv)
    box = (ref[0] - min(t for t, _ in pts)) * (ref[1] - min(m for _, m in pts))
    assert 0.0 <= hv <= box + 1e-9 * max(1.0, box)  # inside the box of the ideal point


@settings(max_examples=150, deadline=None)
@given(a=pairs, b=pairs, c=st.floats(-10, 10))
def test_additive_epsilon_properties(a, b, c):
    assert epsilon_additive(a, a) == 0.0
    eps = epsilon_additive(a, b)
    assert (eps <= 0) == _weakly_dominates(a, b)
    assert epsilon_additive([(t - eps, m - eps) for t, m in a], b) <= 1e-9  # moved by ε, a covers b
    assert epsilon_additive([(t + c, m + c) for t, m in a], b) == pytest.approx(eps + c, abs=1e-9)
    if eps <= 0:  # a weakly dominates b: it dominates at least b's area
        ref = reference_point(a, b)
        assert hypervolume(a, ref) >= hypervolume(b, ref) - 1e-9 * hypervolume(a, ref)


@settings(max_examples=100, deadline=None)
@given(a=positive_pairs, b=positive_pairs)
def test_multiplicative_epsilon_properties(a, b):
    assert epsilon_multiplicative(a, a) == 1.0
    eps = epsilon_multiplicative(a, b)
    assert (eps <= 1) == _weakly_dominates(a, b)
    assert epsilon_multiplicative([(t / eps, m / eps) for t, m in a], b) == pytest.approx(1.0)


# ----------------------------------------------------------------------------- JSON
@st.composite
def fronts(draw) -> Front:
    pts = []
    for _ in range(draw(st.integers(1, 5))):
        order = draw(st.permutations(TARGETS))
        cuts = sorted(draw(st.lists(st.integers(1, 5), min_size=2, max_size=2, unique=True)))
        routes = [order[: cuts[0]], order[cuts[0] : cuts[1]], order[cuts[1] :]]
        lam = draw(st.none() | st.floats(0, 1))
        eps = draw(st.none() | st.floats(1e-3, 1e6))
        seed = draw(st.integers(-(2**31), 2**31))
        pts.append(_point(routes, lam=lam, eps=eps, seed=seed, source=draw(st.text(max_size=8))))
    scalars = st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False, allow_infinity=False)
    meta = draw(st.dictionaries(st.text(max_size=6), scalars | st.text(max_size=6), max_size=4))
    return Front.from_points(pts, PROBLEM, meta)


@settings(max_examples=40, deadline=None)
@given(f=fronts())
def test_json_round_trip(f):
    with tempfile.TemporaryDirectory() as tmp:
        path = f.to_json(Path(tmp) / "sub" / "front.json")
        rec = json.loads(path.read_text())
        g = read_front_json(path, PROBLEM)
        assert Front.read_json(path).problem is None
    assert rec["format"] == "sine_jax.front/2" and rec["instance"]["hash"] == PROBLEM.instance.content_hash()
    assert g.problem is PROBLEM and g.meta == f.meta and len(g) == len(f)
    for p, q in zip(f, g):
        assert (q.total, q.max, q.lam, q.eps, q.seed, q.source) == (
            p.total,
            p.max,
            p.lam,
            p.eps,
            p.seed,
            p.source,
        )
        assert [r.tolist() for r in q.routes] == [r.tolist() for r in p.routes]
        assert all(r.dtype == np.int64 for r in q.routes)


def test_reads_the_older_front_1_files(tmp_path):
    """A ``sine-jax pareto --json`` file: its front points, source ``lambda``, the algorithm."""
    runs = [
        SimpleNamespace(lam=lam, seed=7, total=p.total, max=p.max, objective=0.0, routes=p.routes)
        for lam, p in ((0.0, _point(A)), (1.0, _point(C)), (0.5, _point(B)))
    ]
    path = tmp_path / "old.json"
    path.write_text(json.dumps(front_dict(PROBLEM, "sine+", runs[:2], runs)))
    f = read_front_json(path, PROBLEM)
    assert [(p.lam, p.seed, p.source) for p in f] == [(1.0, 7, "lambda"), (0.0, 7, "lambda")]  # by total
    assert [r.tolist() for r in f[1].routes] == A
    assert f.meta == {"algorithm": "sine+", "method": "lambda", "runs": 3, "format": "sine_jax.front/1"}


def _tamper(rec: dict, key: str, value) -> None:
    target = rec["points"][1] if key.startswith("points[1].") else rec
    target[key.removeprefix("points[1].")] = value


@pytest.mark.parametrize(
    "key, value, message",
    [
        ("points[1].total", "x", r"points\[1\]\.total: expected a finite number >= 0, got 'x'"),
        ("points[1].total", 1.0, r"points\[1\]\.total: the file has 1\.0, its routes give"),
        ("points[1].lam", 2, r"points\[1\]\.lam: expected a number in \[0, 1\] or null, got 2"),
        ("points[1].eps", 0, r"points\[1\]\.eps: expected a number > 0 or null"),
        ("points[1].seed", 1.5, r"points\[1\]\.seed: expected an integer, got 1\.5"),
        ("points[1].source", 3, r"points\[1\]\.source: expected a string, got 3"),
        ("points[1].routes", [[0, 1], [2, 3, 4], [5, 6]], r"points\[1\]\.routes\[0\]: holds depot node 0"),
        ("points[1].routes", A, r"points\[1\]\.total: the file has 95\.13.*, its routes give 96\.28"),
        ("points[1].routes", [[1.5]], r"points\[1\]\.routes\[0\]: node ids must be integers"),
        ("points", {}, r"points: expected a list"),
        ("meta", [], r"meta: expected an object"),
        ("n_robots", 2, r"n_robots: the file has 2, the problem 3"),
        ("format", "sine_jax.front/9", r"format: expected one of"),
    ],
)
def test_bad_files_name_the_file_and_the_field(tmp_path, key, value, message):
    path = _front().to_json(tmp_path / "f.json")
    rec = json.loads(path.read_text())
    _tamper(rec, key, value)
    path.write_text(json.dumps(rec))
    with pytest.raises(ValueError, match=rf"{path}: {message}"):
        read_front_json(path, PROBLEM)


def test_other_files_are_not_fronts(tmp_path):
    path = tmp_path / "sol.json"
    sj.write_solution_json(path, PROBLEM, [[1, 2], [3, 4], [5, 6]])
    with pytest.raises(ValueError, match=rf"{path}: format: expected 'sine_jax.front/2' or"):
        read_front_json(path)
    (tmp_path / "bad.json").write_text("{")
    with pytest.raises(ValueError, match=r"bad.json: not valid JSON"):
        read_front_json(tmp_path / "bad.json")


def test_writing_needs_a_problem_and_valid_routes(tmp_path):
    f = _front()
    with pytest.raises(ValueError, match=r"problem: the front has no problem"):
        Front.from_points(f.points).to_json(tmp_path / "a.json")
    bad = Front.from_points([*f.points, FrontPoint(1.0, 1.0, ([1], [2], [3]))], PROBLEM)
    with pytest.raises(ValueError, match=r"points\[0\]\.routes: target 4 is not visited"):
        bad.to_json(tmp_path / "b.json")
    assert not list(tmp_path.iterdir())
    other = sj.Problem(sj.Instance.from_coords(XY, name="star"), 3, depots=1)
    with pytest.raises(ValueError, match=r"points\[0\]\.routes\[0\]: holds depot node 1"):
        f.to_json(tmp_path / "c.json", problem=other)


# ----------------------------------------------------------------------------- plot
def test_plot_labels_points_with_lambda_or_epsilon():
    inst = sj.Instance.from_latlon([[0, 0], [0, 1], [1, 0], [1, 1]], name="square")
    prob = sj.Problem(inst, 2, depots=0)
    a, b = sj.evaluate(prob, [[1], [2, 3]]), sj.evaluate(prob, [[3], [1, 2]])
    pts = [
        FrontPoint(a.total, a.max, ([1], [2, 3]), lam=0.25),
        FrontPoint(b.total, b.max, ([3], [1, 2]), lam=1.0, eps=300_000.0, source="epsilon"),
    ]
    f = Front(tuple(pts), prob)  # as given, dominated or not
    ax = f.plot(title="square", color="tab:red")
    x, y = ax.lines[0].get_data()
    assert sorted(x) == pytest.approx(sorted(f.totals / 1000))  # km
    assert sorted(y) == pytest.approx(sorted(f.maxes / 1000))
    assert [t.get_text() for t in ax.texts] == ["λ=0.25", "ε=300"]  # ε in km; λ for the other
    assert ax.get_xlabel().endswith("(km)") and ax.lines[0].get_color() == "tab:red"
    assert ax.get_title() == "square"
    matplotlib.pyplot.close(ax.figure)
