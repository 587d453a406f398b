"""Instance specs of the configs → :class:`sine_jax.Problem`.

A spec is a string (a TSPLIB name or a generator name such as ``"uniform-200-s3"``, see
:func:`sine_jax.resolve_instance`) or a TOML inline table::

    {name = "uniform200-sq100", generator = "uniform", n = 200, seed = 0, scale = 100.0}
    {name = "antarctica-50", generator = "antarctica", n = 50, seed = 0}

``generator`` is ``uniform``, ``clustered``, ``geographic`` (keyword arguments of
:mod:`sine_jax.problem.generators`) or ``antarctica`` (:mod:`experiments.antarctica`: targets
on land near the paper's site plus one coastal start node per robot; ``terrain = "land"`` and
``resolution_km`` make it the ground-robot variant, distances along land paths —
``distances = "haversine"`` keeps straight lines between the same points)::

    {name = "antarctica-50-terrain", generator = "antarctica", n = 50, seed = 0, terrain = "land",
     resolution_km = 1.0}

The spec is stored with every result, so a report can rebuild the problem (for route maps)
from the JSONL alone.
"""

from __future__ import annotations

import json
from functools import lru_cache

import sine_jax as sj
from sine_jax.problem import generators as G

MODES = ("free", "shared", "per_robot")
BOUNDS = ("balanced", "none")


def normalize(spec) -> dict:
    """A spec as a plain dict with a ``name`` (raises ``ValueError`` on a bad spec)."""
    if isinstance(spec, str):
        return {"name": spec}
    if isinstance(spec, dict):
        d = dict(spec)
        if "generator" in d and d["generator"] not in (*G.GENERATORS, "antarctica"):
            raise ValueError(f"instance: unknown generator {d['generator']!r} in {spec!r}")
        if "name" not in d:
            if "generator" not in d:
                raise ValueError(f"instance: an inline table needs 'name' or 'generator', got {spec!r}")
            extra = "".join(f"-{k}{v}" for k, v in sorted(d.items()) if k not in ("generator", "n"))
            d["name"] = f"{d['generator']}-{d.get('n', '')}{extra}"
        return d
    raise ValueError(f"instance: expected a name or an inline table, got {spec!r}")


@lru_cache(maxsize=64)
def _instance(spec_json: str, robots: int, rounding: str):
    spec = json.loads(spec_json)
    gen = spec.get("generator")
    kw = {k: v for k, v in spec.items() if k not in ("name", "generator", "depots")}
    depots = spec.get("depots")
    if gen is None:
        inst = sj.resolve_instance(spec["name"], rounding=rounding)
    elif gen == "antarctica":
        from . import antarctica

        inst, depots = antarctica.instance(n_robots=robots, name=spec["name"], **kw)
    else:
        if gen in ("uniform", "clustered") and "rounding" not in kw:
            kw["rounding"] = rounding
        inst = G.GENERATORS[gen](**kw).replace(name=spec["name"])
    return inst, depots


def build_problem(
    spec, robots: int, mode: str = "free", bounds: str = "balanced", rounding: str = "exact"
) -> sj.Problem:
    """The :class:`~sine_jax.Problem` of one config cell.

    Args:
      spec: instance spec (see the module docstring).
      robots: team size ``m``.
      mode: ``free`` (no depot), ``shared`` (depot = the spec's ``depots`` or node 0),
        ``per_robot`` (the spec's/builder's ``m`` depots).
      bounds: ``balanced`` (⌊n_t/m⌋..⌈n_t/m⌉ targets per robot, the paper's setting) or
        ``none``.
      rounding: TSPLIB distance rounding (``exact`` or ``tsplib``).
    """
    if mode not in MODES:
        raise ValueError(f"mode: expected one of {MODES}, got {mode!r}")
    if bounds not in BOUNDS:
        raise ValueError(f"bounds: expected one of {BOUNDS}, got {bounds!r}")
    d = normalize(spec)
    inst, depots = _instance(json.dumps(d, sort_keys=True), int(robots), rounding)
    if mode == "free":
        dep = None
    elif mode == "shared":
        dep = int(depots) if isinstance(depots, int) else 0
    else:
        if depots is None or isinstance(depots, int):
            raise ValueError(
                f"mode: per_robot needs per-robot depots from the instance spec, {d['name']} has none"
            )
        dep = list(depots)[: int(robots)]
    if bounds == "balanced":
        return sj.Problem.balanced(inst, int(robots), dep)
    return sj.Problem(inst, int(robots), dep)
