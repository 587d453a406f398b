"""The instance and the problem from the command's arguments, and the checks that come before
any work: output paths that can be written, the optional dependencies the outputs and the
terrain need."""

from __future__ import annotations

import os
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .. import _deps, _stop
from .._configure import configure
from ..display import latlon_bbox
from ..problem import Instance, Problem, read_fleet_csv, read_targets_csv, resolve_instance
from ..problem.instance import is_latlon, length_unit
from ..terrain import SNAP_CELLS, Terrain
from .base import UsageError, floats_per_robot, ints_per_robot, node


def read_instance(args) -> Instance:
    """The instance INSTANCE names, as read (before any ``--terrain``)."""
    return resolve_instance(
        args.instance,
        rounding=getattr(args, "rounding", "exact"),
        format=getattr(args, "format", "auto"),
        ignore_columns=getattr(args, "ignore_columns", False),
    )


def make_problem(args, inst: Instance | None = None) -> Problem:
    """The :class:`~sine_jax.Problem` described by the problem arguments, on ``inst`` (default:
    :func:`read_instance`). Team, depots, bounds and fleet are checked on the instance as read,
    then a ``--terrain`` replaces its distances: the long step, run through
    :func:`sine_jax._stop.call` (a signal abandons it)."""
    inst = read_instance(args) if inst is None else inst
    problem = _problem(args, inst)
    if not getattr(args, "terrain", None):
        return problem
    spec = {"kind": args.terrain, "resolution_km": args.terrain_km, "snap": args.terrain_snap}
    inst = _stop.call(terrain_instance, inst, spec)
    unit, scale = length_unit(inst)
    for s in inst.meta.get("snapped", []) if not getattr(args, "quiet", False) else []:
        who = f"{s['point']}" + (f" ({s['label']})" if s.get("label") else "")
        print(
            f"terrain: point {who} lies in an impassable cell; joined to the nearest open cell, "
            f"{s['offset'] / scale:.3g} {unit} away".rstrip(),
            file=sys.stderr,
        )
    return _problem(args, inst)


def _problem(args, inst: Instance) -> Problem:
    """The problem arguments' team, depots, bounds, fleet and targets table on ``inst``."""
    # Any: Problem takes lists and labels too (its fields are annotated as what it stores)
    depots: Any = (
        node(args.depot, "depot")
        if args.depot is not None
        else ([node(v, "depots") for v in args.depots.split(",")] if args.depots else None)
    )
    lo: Any = ints_per_robot(args.min_targets, "min-targets")
    hi: Any = ints_per_robot(args.max_targets, "max-targets")
    fleet = _fleet(args, inst)
    robots = fleet.pop("n_robots", args.robots)
    if "depots" in fleet:
        if args.robots is not None and args.robots != robots:
            raise UsageError(f"robots: --robots {args.robots} but --fleet lists {robots} robots")
        if depots is not None:
            raise UsageError("depots: --fleet gives every robot's start; drop --depot / --depots")
        depots = fleet.pop("depots")
    if robots is None:
        raise UsageError("robots: --robots M is required")
    if args.balanced:
        if lo is not None or hi is not None:
            raise UsageError("balanced: --balanced sets the bounds; drop --min-targets/--max-targets")
        base = Problem.balanced(inst, robots, depots)
        lo, hi = base.min_targets, base.max_targets
    # a capacity waits for the targets' demands (Problem refuses one without the other)
    later = {k: fleet.pop(k) for k in ("capacity",) if k in fleet}
    if not getattr(args, "targets", None):
        return Problem(inst, robots, depots, min_targets=lo, max_targets=hi, **fleet, **later)
    base = Problem(inst, robots, depots, min_targets=lo, max_targets=hi, **fleet)
    return base.replace(**read_targets_csv(args.targets, inst, fixed=base.fixed_nodes), **later)


def _fleet(args, inst: Instance) -> dict[str, Any]:
    """The fleet keywords of :class:`~sine_jax.Problem` from ``--fleet`` (a table) or
    ``--ends`` / ``--speeds`` / ``--max-length`` (lengths in the unit they are shown in)."""
    flags = {k: getattr(args, k, None) for k in ("ends", "speeds", "max_length")}
    if getattr(args, "fleet", None):
        given = [f"--{k.replace('_', '-')}" for k, v in flags.items() if v is not None]
        if given:
            raise UsageError(f"fleet: --fleet gives every robot's {given[0][2:]}; drop {given[0]}")
        return read_fleet_csv(args.fleet, inst)
    out: dict[str, Any] = {}
    if flags["ends"] is not None:
        vals = [v.strip() for v in flags["ends"].split(",")]
        out["ends"] = vals[0] if vals in (["start"], ["open"]) else [node(v, "ends") for v in vals]
    if flags["speeds"] is not None:
        out["speeds"] = floats_per_robot(flags["speeds"], "speeds")
    if flags["max_length"] is not None:
        scale = length_unit(inst)[1]
        lim = floats_per_robot(flags["max_length"], "max-length")
        out["max_length"] = [v * scale for v in lim] if isinstance(lim, list) else lim * scale
    return out


def terrain_instance(inst: Instance, spec: dict) -> Instance:
    """``inst``'s points with shortest-path distances through a terrain (:class:`sine_jax.Terrain`):
    ``spec = {"kind": "land" | "sea" | a GeoTIFF path, "resolution_km": r, "box": …}`` — the
    land mask's cells of about ``r`` km over ``box`` (default: the points' bounding box, 10 %
    wider) or the GeoTIFF's raster. The spec (box filled in) is kept in
    ``meta["terrain_spec"]``, so a saved solution rebuilds the same instance."""
    kind = str(spec["kind"])
    spec = dict(spec)
    if kind in ("land", "sea"):
        if not is_latlon(inst) or inst.coords is None:
            raise UsageError(f"terrain: --terrain {kind} needs lat/lon points; {inst.name} is planar")
        box = tuple(spec.get("box") or latlon_bbox(Problem(inst, 1)))
        spec["box"] = list(box)
        km = float(spec.get("resolution_km") or 1.0)
        terrain = (Terrain.land if kind == "land" else Terrain.sea)(box, resolution_km=km)
    else:
        terrain = Terrain.from_geotiff(kind)
        spec["kind"] = os.path.abspath(kind)
    meta = inst.meta
    snap = spec.get("snap")
    snap = SNAP_CELLS if snap is None else int(snap)
    out = terrain.instance(inst.coords, labels=meta.get("labels"), name=inst.name, snap=snap)
    extra = {k: meta[k] for k in ("source",) if k in meta}
    return out.replace(meta={**out.meta, **extra, "terrain_spec": spec})


def check_outputs(*paths: str | None, dirs: tuple[str | None, ...] = ()) -> None:
    """Fail before a long run when an output file's folder, or an output folder, cannot be
    created or written (or names a folder where a file is expected, or a file where a folder is)."""
    for p in paths:
        if p is None or p == "-":
            continue
        if Path(p).is_dir():
            raise UsageError(f"output: {p} is a folder, expected a file name")
        _writable_folder(Path(p).expanduser().resolve().parent, f" for {p}")
    for d in dirs:
        if d is not None:
            _writable_folder(Path(d).expanduser(), "")


def _writable_folder(folder: Path, what: str) -> None:
    """Create ``folder`` (and its parents) and write and remove a file in it."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as e:
        raise UsageError(f"output: cannot write to folder {folder}{what} ({e.strerror or e})") from None


def check_needs(inst: Instance, args, plots: Sequence[str | None] = (), terrain: str | None = None) -> None:
    """Before any work, what the requested outputs and terrain need: coordinates to draw
    ``plots``, folium for a lat/lon ``--html`` map, global-land-mask or rasterio for the
    terrain (``terrain``, default ``--terrain``)."""
    if any(plots) and inst.coords is None:
        raise UsageError(
            f"plot: {inst.name} has explicit weights and no coordinates to draw; drop the plot option"
        )
    terrain = terrain or getattr(args, "terrain", None)
    needs = ["folium"] if getattr(args, "html", None) and is_latlon(inst) else []
    if terrain:
        needs.append("global_land_mask" if terrain in ("land", "sea") else "rasterio")
    for module in needs:
        try:
            _deps.require(module)
        except ImportError as e:
            raise UsageError(str(e)) from None


def setup() -> None:
    """The disk caches and XLA's CPU kernels (:func:`sine_jax.configure`), for a command about
    to compute: after its checks, before anything starts JAX's backend."""
    configure()
