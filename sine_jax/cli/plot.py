"""``sine-jax plot``: a saved solution as PNG / HTML / GeoJSON / CSV."""

from __future__ import annotations

from .base import UsageError
from .outputs import route_outputs, write_route_outputs
from .problems import check_outputs
from .saved import load_saved, solutions


def run(args) -> int:
    """``sine-jax plot``: a saved solution as PNG / HTML / GeoJSON / CSV (``--run K``: which
    run or point; default the lowest J of a compare file, a front file's first point)."""
    outs = route_outputs(args)
    if not any(outs):
        raise UsageError("output: give at least one of --plot, --html, --geojson, --csv")
    check_outputs(*outs)
    problem, rec = load_saved(args, outs)
    sols = solutions(rec)
    if args.run is not None:
        if not 0 <= args.run < len(sols):
            raise UsageError(f"run: {args.run} out of range [0, {len(sols)}) for {args.solution}")
        sol = sols[args.run]
    elif rec.get("front"):
        sol = rec["front"][0]
    elif "points" in rec:  # a front file: its first point (least total)
        sol = sols[0]
    else:
        sol = min(sols, key=lambda r: r.get("objective", 0.0))
    write_route_outputs(problem, sol["routes"], args)
    return 0
