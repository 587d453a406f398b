"""Instance / Problem validation, host vs device objectives, and the dense-matrix limit."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import sine_jax as sj
import sine_jax.problem.instance as instance_mod


def _routes(prob: sj.Problem, rng: np.random.Generator) -> list[np.ndarray]:
    """A random feasible solution: the targets shuffled and cut into m non-empty routes."""
    t = rng.permutation(prob.targets)
    cuts = np.sort(rng.choice(np.arange(1, t.size), prob.n_robots - 1, replace=False))
    return np.split(t, cuts)


@pytest.fixture(scope="module")
def inst() -> sj.Instance:
    """A 12-node uniform instance."""
    return sj.generators.uniform(12, seed=0)


# ----------------------------------------------------------------------------- Instance
def test_hand_checkable_instance():
    """A 3-4-5 triangle: dist, pair and a one-robot evaluation are what the hand says."""
    i = sj.Instance.from_coords([[0, 0], [3, 0], [3, 4]])
    assert i.dist.tolist() == [[0, 3, 5], [3, 0, 4], [5, 4, 0]]
    assert i.pair([0, 1], [2, 2]).tolist() == [5, 4]
    ev = sj.evaluate(sj.Problem(i, 1), [[0, 1, 2]])
    assert (ev.total, ev.max, ev.objective, ev.overlap) == (12, 12, 12, 0)


def test_duplicate_points_are_legal():
    """Duplicate points build an instance with distance 0 between them; solutions evaluate."""
    i = sj.Instance.from_coords([[1, 1], [1, 1], [4, 5]])
    assert i.dist[0, 1] == 0 and i.pair(0, 2) == 5
    ev = sj.evaluate(sj.Problem(i, 2), [[0], [1, 2]])
    assert ev.lengths.tolist() == [0, 10]


def test_dense_matrix_limit(monkeypatch):
    """Asking .dist above MAX_DENSE_NODES raises a clear ValueError; pair() still works."""
    monkeypatch.setattr(instance_mod, "MAX_DENSE_NODES", 10)
    big = sj.generators.uniform(11)
    with pytest.raises(ValueError, match="11 nodes, above the dense-matrix limit of 10"):
        _ = big.dist
    assert big.pair(0, 1) > 0
    assert sj.generators.uniform(10).dist.shape == (10, 10)


def test_instance_is_read_only(inst):
    """coords and dist of an Instance cannot be written."""
    with pytest.raises(ValueError):
        inst.coords[0, 0] = 1.0
    with pytest.raises(ValueError):
        inst.dist[0, 1] = 1.0


# ----------------------------------------------------------------------------- Problem errors
@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"n_robots": 0}, "n_robots: must be >= 1, got 0"),
        ({"n_robots": 13}, "n_robots: 13 robots but only 12 targets"),
        ({"n_robots": 2, "depots": 12}, r"depots: node 12 out of range \[0, 12\)"),
        ({"n_robots": 2, "depots": [-1, 3]}, "depots: node -1 out of range"),
        ({"n_robots": 2, "depots": ["a", 3]}, "depots: 'a' is a label, but the instance has no node labels"),
        ({"n_robots": 2, "depots": [1, 2, 3]}, "depots: expected 2 depots"),
        ({"n_robots": 12, "depots": 0}, "n_robots: 12 robots but only 11 targets"),
        ({"n_robots": 2, "depots": [1.5, 2]}, "depots: must be an int or a sequence of ints, got 1.5"),
        ({"n_robots": 2, "depots": "a"}, "depots: 'a' is a label, but the instance has no node labels"),
        ({"n_robots": 2, "depots": True}, "depots: must be an int"),
    ],
    ids=[
        "no-robots",
        "more-robots-than-targets",
        "depot-out-of-range",
        "negative-depot",
        "label-without-labels",
        "wrong-depot-count",
        "robots-vs-targets-with-depot",
        "fractional-depot",
        "string-depot-without-labels",
        "bool-depot",
    ],
)
def test_problem_rejects(inst, kwargs, match):
    """Bad team sizes and depots raise ValueError naming the field and the value."""
    with pytest.raises(ValueError, match=match):
        sj.Problem(inst, **kwargs)


def test_problem_accepts_numpy_depots(inst):
    """numpy scalars, 0-d and 1-d arrays are valid depot specifications."""
    assert sj.Problem(inst, 2, depots=np.int64(3)).depots == 3
    assert sj.Problem(inst, 2, depots=np.array(3)).mode == "shared"
    assert sj.Problem(inst, 2, depots=np.array([1, 2])).depots == (1, 2)
    assert sj.Problem.balanced(inst, 2, depots=np.array(3)).bounds[0].tolist() == [5, 5]


# ----------------------------------------------------------------------------- evaluate errors
@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"lam": 1.5}, r"lam: must lie in \[0, 1\], got 1.5"),
        ({"lam": -0.1}, "lam: must lie"),
        ({"mu": -1.0}, "mu: must be >= 0, got -1.0"),
        ({"lam": float("nan")}, "lam"),
    ],
    ids=["lam-above-1", "lam-below-0", "mu-negative", "lam-nan"],
)
def test_evaluate_rejects_weights(inst, kwargs, match):
    """λ outside [0, 1] and μ < 0 are rejected by sj.evaluate."""
    prob = sj.Problem(inst, 2)
    with pytest.raises(ValueError, match=match):
        sj.evaluate(prob, [list(range(6)), list(range(6, 12))], **kwargs)


@pytest.mark.parametrize(
    "depots,routes,match",
    [
        (None, [[0, 1, 2, 3, 4], [5, 6, 7, 8, 9, 10]], "target 11 is not visited"),
        (None, [[0, 1, 2, 3, 4, 5], [5, 6, 7, 8, 9, 10, 11]], r"target 5 already visited by routes\[0\]"),
        (0, [[0, 1, 2, 3, 4, 5], [6, 7, 8, 9, 10, 11]], r"routes\[0\]: holds depot node 0"),
        (None, [list(range(12))], "expected 2 routes"),
        (None, [list(range(12)), []], r"routes\[1\]: route is empty"),
        (None, [list(range(11)), [12]], r"node 12 out of range"),
    ],
    ids=[
        "missing-target",
        "repeated-target",
        "depot-in-route",
        "wrong-route-count",
        "empty-route",
        "out-of-range",
    ],
)
def test_evaluate_rejects_infeasible_routes(inst, depots, routes, match):
    """Infeasible solutions raise ValueError naming the route or node at fault."""
    prob = sj.Problem(inst, 2, depots=depots)
    with pytest.raises(ValueError, match=match):
        sj.evaluate(prob, routes)


def test_evaluate_respects_size_bounds(inst):
    """A route outside min/max_targets is infeasible."""
    prob = sj.Problem(inst, 2, min_targets=5, max_targets=7)
    with pytest.raises(ValueError, match=r"routes\[0\]: visits 4 targets, outside the bounds \[5, 7\]"):
        sj.evaluate(prob, [list(range(4)), list(range(4, 12))])


# ----------------------------------------------------------------------------- host vs device
@pytest.mark.parametrize("depots", [None, 0, [0, 4, 9]], ids=["free", "shared", "per_robot"])
def test_host_and_device_evaluate_agree(inst, depots):
    """sj.evaluate and the device lengths / J of the colony's block form agree for random
    solutions inside a partition's blocks."""
    from sine_jax.colony.types import Params
    from sine_jax.layout import build_arrays, build_layout
    from sine_jax.objectives import device_objective, j_lambda, tour_lengths

    prob = sj.Problem(inst, 3, depots=depots)
    lab = sj.priors.partition(prob, "angle")
    layout = build_layout(prob, lab)
    arrays = build_arrays(prob, layout, sj.priors.mst(prob).edges, 0)
    dev = jax.jit(lambda t, lam: device_objective(tour_lengths(t, arrays), Params(lam=lam)))
    rng = np.random.default_rng(0)
    for _ in range(20):
        lam = float(rng.uniform())
        routes = [rng.permutation(layout.members[k][: layout.size[k]]) for k in range(3)]
        host = sj.evaluate(prob, routes, lam=lam)
        local = jnp.asarray(layout.to_local(routes))
        np.testing.assert_allclose(np.asarray(tour_lengths(local, arrays)), host.lengths, rtol=1e-5)
        np.testing.assert_allclose(float(dev(local, lam)), host.objective, rtol=1e-5)
        assert j_lambda(host.lengths, lam) == pytest.approx(host.objective, rel=1e-12)


def test_overlap_counts_shared_edges(inst):
    """Two routes that share an edge (check=False) have overlap 1 and pay μ once."""
    prob = sj.Problem(inst, 2)
    routes = [[1, 2, 3], [2, 1, 4]]
    host = sj.evaluate(prob, routes, mu=2.0, check=False)
    assert host.overlap == 1
    np.testing.assert_allclose(host.objective, host.total + 2.0, rtol=1e-12)


def test_coordinates_that_overflow_distances_are_refused():
    """Coordinates of ±1e308 would give infinite distances (and an MST weight of 0): refused,
    naming the node."""
    with pytest.raises(ValueError, match=r"coords: node 0 has coordinate .*beyond ±1e\+150"):
        sj.Instance.from_coords(np.array([[1e308, 0.0], [-1e308, 0.0], [0.0, 1.0]]))
    sj.Instance.from_coords(np.array([[1e149, 0.0], [-1e149, 0.0]]))  # wide but finite: accepted
