"""Study configs (TOML) and their expansion into batches of runs.

A config (see ``experiments/configs/``)::

    study = "tsplib"                 # results go to experiments/results/<study>/<budget>/
    kind = "tables"                  # report kind: tables | ablation | pareto | routes
    title = "..."
    instances = ["eil51", {name = "u200", generator = "uniform", n = 200, scale = 100.0}]
    robots = [2, 4, 8]
    algorithms = ["sine", "aco", ...]   # names not registered (yet) are skipped, with a note
    lams = [0.5]                        # λ values, batched

    [problem]                        # mode: free | shared | per_robot; bounds: balanced | none
    mode = "free"
    bounds = "balanced"

    [solver]                         # solve_batch keywords (partition, candidates, chunk)
    partition = "angle"

    [params.sine]                    # Params per algorithm ("*" = every algorithm);
    kappa = [0.0, 0.5, 1.0]          # list values are gridded inside one solve_batch call

    [budget.quick]                   # overrides of the preset (n_ants, n_iters, seeds,
    seeds = 10                       # time_limit, instances, robots, algorithms, lams)

    [report]                         # passed to the report (stored in every record)
    paper_scenario = "tsplib"

One *batch* = one ``solve_batch`` call: an instance × team size × algorithm × scalar
parameters, over all seeds × λ × gridded values. One *run* = one (seed, λ, grid value) of a
batch, one JSON line.
"""

from __future__ import annotations

import copy
import itertools
from dataclasses import dataclass, field
from pathlib import Path

from .instances import BOUNDS, MODES, normalize

try:
    import tomllib  # Python >= 3.11
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

#: Budget presets. ``smoke`` is for the tests (seconds); ``quick`` fits all studies in a few
#: hours on a 2-core CPU (6 seeds: the fewest for which a two-sided Wilcoxon test can reach
#: p < 0.05); ``paper`` is the paper's 50 ants × 1000 iterations (a GPU job).
BUDGETS: dict = {
    "smoke": {"n_ants": 4, "n_iters": 6, "seeds": 2},
    "quick": {"n_ants": 20, "n_iters": 100, "seeds": 6},
    "paper": {"n_ants": 50, "n_iters": 1000, "seeds": 10},
}
KINDS = ("tables", "ablation", "pareto", "routes")
_OVERRIDABLE = (
    "n_ants",
    "n_iters",
    "seeds",
    "time_limit",
    "instances",
    "robots",
    "algorithms",
    "lams",
    "params",
)


class ConfigError(ValueError):
    """A config (or run option) that cannot run: ``python -m experiments`` prints it as one line
    and exits 2, before any solving."""


@dataclass
class Batch:
    """One ``solve_batch`` call and the keys of its runs."""

    spec: dict
    robots: int
    algorithm: str
    scalars: dict
    grid: dict  # name -> list, in call order
    lams: list
    seeds: list
    runs: list = field(default_factory=list)  # [(key, seed, lam, {grid name: value})]


@dataclass
class Study:
    """A loaded config with a budget applied."""

    path: Path
    raw: str
    name: str
    kind: str
    title: str
    budget: str
    n_ants: int
    n_iters: int
    seeds: list
    time_limit: float | None
    instances: list
    robots: list
    algorithms: list
    lams: list
    params: dict
    problem: dict
    solver: dict
    report: dict
    description: str = ""


def _seeds(v) -> list:
    if isinstance(v, int):
        return list(range(v))
    if isinstance(v, list) and all(isinstance(s, int) and s >= 0 for s in v):
        return list(v)
    raise ConfigError(f"seeds: expected a count or a list of non-negative ints, got {v!r}")


def load(path: str | Path, budget: str = "quick") -> Study:
    """Read a config and apply a budget preset plus the config's ``[budget.<name>]`` overrides."""
    p = Path(path)
    raw = p.read_text()
    cfg = tomllib.loads(raw)
    if budget not in BUDGETS:
        raise ConfigError(f"budget: expected one of {', '.join(BUDGETS)}, got {budget!r}")
    b = dict(BUDGETS[budget])
    over = cfg.get("budget", {}).get(budget, {})
    for k in over:
        if k not in _OVERRIDABLE:
            raise ConfigError(f"budget.{budget}: unknown key {k!r}; known: {', '.join(_OVERRIDABLE)}")
    b.update(over)
    kind = cfg.get("kind", "tables")
    if kind not in KINDS:
        raise ConfigError(f"kind: expected one of {KINDS}, got {kind!r}")
    problem = {"mode": "free", "bounds": "balanced", "rounding": "exact", **cfg.get("problem", {})}
    if problem["mode"] not in MODES or problem["bounds"] not in BOUNDS:
        raise ConfigError(f"problem: mode must be one of {MODES} and bounds one of {BOUNDS}, got {problem}")
    for key in ("instances", "robots", "algorithms"):
        if key not in cfg and key not in b:
            raise ConfigError(f"{p.name}: missing {key!r}")
    params = copy.deepcopy(cfg.get("params", {}))
    for alg, vals in b.get("params", {}).items():
        params.setdefault(alg, {}).update(vals)
    return Study(
        path=p,
        raw=raw,
        name=cfg.get("study", p.stem),
        kind=kind,
        title=cfg.get("title", p.stem),
        description=cfg.get("description", ""),
        budget=budget,
        n_ants=int(b["n_ants"]),
        n_iters=int(b["n_iters"]),
        seeds=_seeds(b["seeds"]),
        time_limit=b.get("time_limit"),
        instances=[normalize(s) for s in b.get("instances", cfg.get("instances"))],
        robots=[int(m) for m in b.get("robots", cfg.get("robots"))],
        algorithms=list(b.get("algorithms", cfg.get("algorithms"))),
        lams=[float(v) for v in b.get("lams", cfg.get("lams", [0.5]))],
        params=params,
        problem=problem,
        solver=dict(cfg.get("solver", {})),
        report=dict(cfg.get("report", {})),
    )


def _num(v) -> str:
    return format(float(v), ".6g") if isinstance(v, (int, float)) and not isinstance(v, bool) else str(v)


def run_key(study: Study, spec: dict, m: int, alg: str, params: dict, lam: float, seed: int) -> str:
    """The unique, readable key of one run."""
    ps = ",".join(f"{k}={_num(v)}" for k, v in sorted(params.items()))
    pr = study.problem
    return "|".join(
        [
            spec["name"],
            f"m={m}",
            f"{pr['mode']},{pr['bounds']},{pr['rounding']}",
            alg,
            ps or "-",
            f"lam={_num(lam)}",
            f"seed={seed}",
            f"ants={study.n_ants}",
            f"iters={study.n_iters}",
        ]
    )


def alg_params(study: Study, alg: str) -> dict:
    """The config's parameters of one algorithm (``"*"`` first, then its own table)."""
    return {**study.params.get("*", {}), **study.params.get(alg, {})}


def expand(study: Study, registered) -> tuple[list[Batch], list[str]]:
    """All batches of a study, and the configured algorithms that are not registered.

    Args:
      registered: the names available (``sine_jax.algorithms.ALGORITHMS``).
    """
    algs = [a for a in study.algorithms if a in registered]
    skipped = [a for a in study.algorithms if a not in registered]
    batches = []
    for spec in study.instances:
        for m in study.robots:
            for alg in algs:
                ps = alg_params(study, alg)
                scalars = {k: v for k, v in ps.items() if not isinstance(v, list)}
                grid = {k: list(v) for k, v in ps.items() if isinstance(v, list)}
                b = Batch(spec, m, alg, scalars, grid, list(study.lams), list(study.seeds))
                for seed, lam, *gv in itertools.product(b.seeds, b.lams, *grid.values()):
                    g = dict(zip(grid, gv))
                    key = run_key(study, spec, m, alg, {**scalars, **g}, lam, seed)
                    b.runs.append((key, seed, lam, g))
                batches.append(b)
    return batches, skipped
