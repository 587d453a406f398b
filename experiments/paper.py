"""The paper's published numbers, for printing beside ours (never for tuning towards).

* ``paper_results.csv`` (``$SINE_JAX_PAPER_RESULTS``, else ``../shared/paper/`` beside the
  checkout): TSPLIB and Antarctica tables, mean and std per instance, team, metric, algorithm.
* ``experiments/paper_ablation.csv``: the κ-ablation table (paper Table "Effect of structural
  prior weight"), parsed from ``sine.tex`` once (see ``experiments/README.md``).
* :data:`PAPER_FRIEDMAN`: the two Friedman-ranking tables, transcribed from ``sine.tex``.

:func:`inconsistent_cells` lists the paper's cells whose mean max and mean total cannot come
from the same runs (``max < total / m`` or ``max > total``): 49 of them.
"""

from __future__ import annotations

import csv
import os
from functools import lru_cache
from pathlib import Path

HERE = Path(__file__).resolve().parent

#: registry name → the paper's column name
PAPER_NAMES = {
    "sine": "SINE",
    "aco": "ACO",
    "ar-aco": "AR-ACO",
    "dl-aco": "DL-ACO",
    "ie-aco": "IE-ACO",
    "smooth-aco": "Smooth ACO",
}

#: Friedman average ranks (lower is better) per metric, team size ("all" = the paper's
#: "Overall"), paper algorithm name; transcribed from sine.tex (tab:friedman_ranking_combined,
#: tab:max_friedman_ranking_combined).
PAPER_FRIEDMAN = {
    "total": {
        "SINE": {2: 1.12, 4: 1.15, 8: 1.23, "all": 1.17},
        "AR-ACO": {2: 3.08, 4: 2.58, 8: 2.62, "all": 2.73},
        "DL-ACO": {2: 2.64, 4: 2.73, 8: 3.04, "all": 2.80},
        "Smooth ACO": {2: 4.48, 4: 4.12, 8: 4.00, "all": 4.17},
        "ACO": {2: 3.84, 4: 4.50, 8: 4.58, "all": 4.34},
        "IE-ACO": {2: 5.84, 4: 5.92, 8: 5.54, "all": 5.78},
    },
    "max": {
        "SINE": {2: 1.35, 4: 1.21, 8: 1.53, "all": 1.36},
        "AR-ACO": {2: 2.40, 4: 2.60, 8: 2.70, "all": 2.57},
        "DL-ACO": {2: 2.83, 4: 2.60, 8: 2.78, "all": 2.73},
        "Smooth ACO": {2: 3.58, 4: 3.74, 8: 3.13, "all": 3.48},
        "ACO": {2: 4.85, 4: 4.90, 8: 4.98, "all": 4.91},
        "IE-ACO": {2: 6.00, 4: 5.95, 8: 5.90, "all": 5.95},
    },
}


def results_csv() -> Path | None:
    """Where ``paper_results.csv`` is (``None`` if nowhere)."""
    env = os.environ.get("SINE_JAX_PAPER_RESULTS")
    if env:
        return Path(env)
    root = HERE.parent
    for cand in (
        root.parent / "shared" / "paper" / "paper_results.csv",
        root / "shared" / "paper" / "paper_results.csv",
    ):
        if cand.is_file():
            return cand
    return None


@lru_cache(maxsize=4)
def load_results(path: str | None = None) -> dict:
    """``{(scenario, instance, robots, metric, algorithm): (mean, std)}`` plus
    ``{("id", instance): paper_id}``; empty when the file is missing."""
    p = Path(path) if path else results_csv()
    out: dict = {}
    if p is None or not p.is_file():
        return out
    with open(p, newline="") as f:
        for r in csv.DictReader(f):
            try:
                out[(r["scenario"], r["instance"], int(r["robots"]), r["metric"], r["algorithm"])] = (
                    float(r["mean"]),
                    float(r["std"]),
                )
            except (KeyError, ValueError):
                continue
            out[("id", r["instance"])] = r.get("paper_id", "")
    return out


def reference(instance: str, robots: int, path: str | None = None) -> dict[str, tuple[float, float]]:
    """The paper's published ``(mean total, mean max)`` per paper algorithm name for one
    instance and team (any scenario), for :func:`sine_jax.plotting.plot_pareto`'s
    ``reference``; empty when the file is missing or has no such cell."""
    vals: dict[str, dict[str, float]] = {}
    for k, v in load_results(path).items():
        if k[0] != "id" and k[1] == instance and k[2] == int(robots):
            vals.setdefault(k[4], {})[k[3]] = v[0]
    return {a: (v["total"], v["max"]) for a, v in vals.items() if "total" in v and "max" in v}


def value(scenario: str, instance: str, robots: int, metric: str, algorithm: str, path: str | None = None):
    """The paper's ``(mean, std)`` for a cell, or ``None`` (``algorithm``: registry name)."""
    name = PAPER_NAMES.get(algorithm)
    if name is None:
        return None
    return load_results(path).get((scenario, instance, int(robots), metric, name))


def paper_id(instance: str, path: str | None = None) -> str:
    """The paper's row label (``"C51"`` for eil51), or ``""``."""
    return load_results(path).get(("id", instance), "")


@lru_cache(maxsize=4)
def inconsistent_cells(path: str | None = None) -> tuple:
    """The paper's (scenario, instance, robots, algorithm) cells whose means are impossible
    for one set of runs: every run has ``total / m <= max <= total``, hence so do the means.

    Returns:
      a tuple of dicts with ``scenario, instance, robots, algorithm, total, max, reason``.
    """
    data = load_results(path)
    cells: dict = {}
    for k, v in data.items():
        if k[0] == "id":
            continue
        mean = v[0]
        sc, inst, m, metric, alg = k
        cells.setdefault((sc, inst, m, alg), {})[metric] = mean
    out = []
    for (sc, inst, m, alg), v in cells.items():
        if "total" not in v or "max" not in v:
            continue
        if v["max"] < v["total"] / m:
            reason = f"max {v['max']:.4g} < total/m = {v['total'] / m:.4g}"
        elif v["max"] > v["total"]:
            reason = f"max {v['max']:.4g} > total {v['total']:.4g}"
        else:
            continue
        out.append(
            dict(
                scenario=sc,
                instance=inst,
                robots=m,
                algorithm=alg,
                total=v["total"],
                max=v["max"],
                reason=reason,
            )
        )
    return tuple(out)


def is_inconsistent(scenario: str, instance: str, robots: int, algorithm: str) -> bool:
    """Whether :func:`inconsistent_cells` flags this cell (``algorithm``: registry name)."""
    name = PAPER_NAMES.get(algorithm)
    return any(
        c["scenario"] == scenario
        and c["instance"] == instance
        and c["robots"] == int(robots)
        and c["algorithm"] == name
        for c in inconsistent_cells()
    )


@lru_cache(maxsize=1)
def ablation() -> dict:
    """``{(n, robots, metric, kappa): (mean, std)}`` of the paper's κ-ablation table."""
    out: dict = {}
    p = HERE / "paper_ablation.csv"
    if not p.is_file():
        return out
    with open(p, newline="") as f:
        for r in csv.DictReader(f):
            out[(int(r["n"]), int(r["robots"]), r["metric"], float(r["kappa"]))] = (
                float(r["mean"]),
                float(r["std"]),
            )
    return out
