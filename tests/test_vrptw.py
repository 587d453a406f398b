"""sj.load_vrptw: LKH-3's CVRPTW files (Solomon, Gehring–Homberger) as Problems — generated files
read back exactly (property-based), malformed ones refused naming the field, and a few of the real
files in ``$SINE_JAX_VRPTW`` (default ``../shared/vrptw`` next to the repository; skipped when
absent)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import sine_jax as sj
from sine_jax.problem.tsplib import TSPLIBError
from sine_jax.problem.vrptw import parse_vrptw

settings.register_profile(
    "vrptw-ci", max_examples=40, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)

VRPTW = Path(os.environ.get("SINE_JAX_VRPTW", Path(__file__).resolve().parents[2] / "shared" / "vrptw"))


def vrptw_text(
    xy, demand, windows, service, vehicles, capacity, weight="FLOOR_2D", scale=10, depot=1, order=None
):
    """An LKH-3 CVRPTW file (1-based ids; rows in ``order``)."""
    n = len(xy)
    order = list(range(n)) if order is None else order
    head = [
        "NAME : gen",
        "TYPE : CVRPTW",
        f"DIMENSION : {n}",
        f"VEHICLES : {vehicles}",
        f"CAPACITY : {capacity}",
        f"SERVICE_TIME : {service}",
        *([f"SCALE : {scale}"] if scale is not None else []),
        f"EDGE_WEIGHT_TYPE : {weight}",
        "NODE_COORD_SECTION",
        *(f"{i + 1} {xy[i][0]} {xy[i][1]}" for i in order),
        "DEMAND_SECTION",
        *(f"{i + 1} {demand[i]}" for i in order),
        "TIME_WINDOW_SECTION",
        *(f"{i + 1} {windows[i][0]} {windows[i][1]}" for i in order),
        "DEPOT_SECTION",
        f"{depot}",
        "-1",
        "EOF",
    ]
    return "\n".join(head) + "\n"


@st.composite
def instances(draw):
    n = draw(st.integers(3, 9))
    xy = draw(
        st.lists(st.tuples(st.integers(0, 60), st.integers(0, 60)), min_size=n, max_size=n, unique=True)
    )
    demand = [0, *draw(st.lists(st.integers(0, 9), min_size=n - 1, max_size=n - 1))]
    vehicles = draw(st.integers(1, n - 1))
    capacity = max(max(demand), -(-sum(demand) // vehicles), 1) + draw(st.integers(0, 5))
    horizon = 10_000
    windows = [(0, horizon)] + [(e, e + w) for e, w in draw(st.lists(
        st.tuples(st.integers(0, 200), st.integers(300, 2000)), min_size=n - 1, max_size=n - 1
    ))]  # fmt: skip
    return dict(
        xy=xy,
        demand=demand,
        windows=windows,
        service=draw(st.integers(0, 20)),
        vehicles=vehicles,
        capacity=capacity,
        weight=draw(st.sampled_from(["FLOOR_2D", "EXACT_2D", "EUC_2D"])),
        scale=draw(st.sampled_from([None, 1, 10, 100])),
        order=draw(st.permutations(range(n))),
    )


@settings(settings.get_profile("vrptw-ci"))
@given(instances())
def test_generated_files_read_back_exactly(case):
    p = parse_vrptw(vrptw_text(**case), "gen.vrptw")
    n, s = len(case["xy"]), case["scale"] or 1
    xy = np.array(case["xy"], dtype=float)
    d = s * np.sqrt(((xy[:, None] - xy[None]) ** 2).sum(-1))
    want = {"FLOOR_2D": np.floor(d), "EUC_2D": np.floor(d + 0.5), "EXACT_2D": d}[case["weight"]]
    got = p.instance.pair(np.arange(n)[:, None], np.arange(n)[None, :])
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-9)
    assert (p.n_robots, p.depots, p.n_targets) == (case["vehicles"], 0, n - 1)
    assert p.capacity == (float(case["capacity"]),) * case["vehicles"]
    assert p.demands == tuple(float(q) for q in case["demand"])
    assert p.time_windows.tolist() == (np.array(case["windows"], dtype=float) * s).tolist()
    service = [0.0] + [float(case["service"] * s)] * (n - 1)
    assert p.service_times.tolist() == (service if case["service"] else [0.0] * n)
    assert p.instance.meta["scale"] == s and p.instance.coords is not None


def test_every_customer_alone_keeps_its_window():
    """One robot per customer, straight there and back: feasible on a generated file whose windows
    all open early and close late."""
    xy = [(0, 0), (3, 4), (6, 8), (0, 5)]
    text = vrptw_text(xy, [0, 1, 2, 3], [(0, 1000), (0, 100), (0, 200), (50, 60)], 5, 3, 3)
    p = parse_vrptw(text)
    ev = sj.evaluate(p, [[1], [2], [3]])
    # tenths: 0→1 is 50, 0→2 100, 0→3 50; service 50; target 3 opens at 500
    assert ev.lengths.tolist() == [100.0, 200.0, 100.0]
    assert ev.times.tolist() == [150.0, 250.0, 600.0]
    assert ev.waiting.tolist() == [0.0, 0.0, 450.0]
    assert ev.loads.tolist() == [1.0, 2.0, 3.0]


@pytest.mark.parametrize(
    "edit, match",
    [
        (("TYPE : CVRPTW", "TYPE : TSP"), r"TYPE: expected one of"),
        (("EDGE_WEIGHT_TYPE : FLOOR_2D", "EDGE_WEIGHT_TYPE : GEO"), r"EDGE_WEIGHT_TYPE: expected one of"),
        (("VEHICLES : 2\n", ""), r"VEHICLES: missing"),
        (("VEHICLES : 2", "VEHICLES : 0"), r"VEHICLES: expected an integer >= 1, got '0'"),
        (("CAPACITY : 9", "CAPACITY : x"), r"CAPACITY: expected a number"),
        (("SCALE : 10", "SCALE : 2.5"), r"SCALE: expected an integer"),
        (("3 2\n", "3 x\n"), r"DEMAND_SECTION: non-numeric token 'x'"),
        (("3 0 100", "2 0 100"), r"TIME_WINDOW_SECTION: node id 2 appears more than once"),
        (("3 0 100", "3 0"), r"TIME_WINDOW_SECTION: expected 3 numbers per node"),
        (("DEPOT_SECTION\n1", "DEPOT_SECTION\n1 2"), r"DEPOT_SECTION: expected one depot id"),
        (("3 0 100", "3 0 1"), r"windows: target 2's window \[0, 10\] cannot be met"),
        (("3 2\n", "3 20\n"), r"demands: target 2 has demand 20"),
    ],
)
def test_malformed_files_are_refused_naming_the_field(edit, match):
    text = vrptw_text([(0, 0), (3, 4), (6, 8)], [0, 1, 2], [(0, 1000), (0, 100), (0, 100)], 5, 2, 9)
    assert edit[0] in text
    with pytest.raises(ValueError, match=match) as e:
        parse_vrptw(text.replace(edit[0], edit[1], 1), "bad.vrptw")
    if e.type is TSPLIBError:
        assert "bad.vrptw" in str(e.value)


def test_vehicles_override_and_missing_file(tmp_path):
    text = vrptw_text([(0, 0), (3, 4), (6, 8)], [0, 1, 2], [(0, 1000), (0, 100), (0, 100)], 5, 2, 9)
    (tmp_path / "a.vrptw").write_text(text)
    assert sj.load_vrptw(tmp_path / "a.vrptw", vehicles=1).n_robots == 1
    with pytest.raises(FileNotFoundError, match="no such file"):
        sj.load_vrptw(tmp_path / "b.vrptw")


# ---------------------------------------------------------------------------------- real files
def _real(name: str) -> Path:
    path = VRPTW / name
    if not path.is_file():
        pytest.skip(f"{path} not present (set SINE_JAX_VRPTW to the vrptw folder)")
    return path


def test_solomon_c101_in_lkh3_tenths():
    p = sj.load_vrptw(_real("Solomon_100/C101.100.10.vrptw"))
    assert (p.n, p.n_robots, p.depots, p.capacity[0]) == (101, 10, 0, 200.0)
    assert p.instance.pair(0, 1) == 186.0  # ⌊10·√(5² + 18²)⌋ = ⌊186.8⌋
    assert p.time_windows[0].tolist() == [0.0, 12360.0]  # the horizon, ×10
    assert p.time_windows[1].tolist() == [9120.0, 9670.0]
    assert p.service_times[0] == 0.0 and set(p.service_times[1:]) == {900.0}
    assert p.demand[:4].tolist() == [0.0, 10.0, 30.0, 10.0]


def test_homberger_real_distances():
    p = sj.load_vrptw(_real("Homberger_200/C1_2_1.200.20.vrptw"))
    assert (p.n, p.n_robots, p.instance.metric) == (201, 20, "euclidean")
    xy = p.instance.coords
    assert p.instance.pair(0, 1) == pytest.approx(float(np.hypot(*(xy[0] - xy[1]))))
    assert set(p.service_times[1:]) == {90.0}


@pytest.mark.parametrize("family", ["C1", "C2", "R1", "R2", "RC1", "RC2"])
def test_one_file_of_each_family_reads(family):
    folder = VRPTW / "Solomon_100"
    if not folder.is_dir():
        pytest.skip(f"{folder} not present")
    path = sorted(folder.glob(f"{family}0*.vrptw"))[0]
    p = sj.load_vrptw(path)
    assert p.n == 101 and p.constraints == ("service", "windows", "demands", "capacity")
    assert p.instance.meta["vrptw"]["NAME"] == path.name.split(".")[0]
