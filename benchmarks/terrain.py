"""Time to build the terrain metric (``sj.Terrain``) between targets on the land of the
Antarctic scenario's box (``experiments/antarctica.py``: ±0.3° × ±0.9° around 74°37.4′S
164°13.7′E).

    python benchmarks/terrain.py [--sizes 50,200,1000] [--resolutions 1] [--repeats 3]

For each resolution the raster is ``Terrain.land(box, resolution_km)`` (global-land-mask,
sampled at the cell centres; the first one includes importing the mask). Targets are uniform
in the largest connected land region (``Terrain.components() == 0``), seed 0: a cell drawn
uniformly, the point uniform inside it. (The scenario's own generator samples the mask at
the points themselves, so some of its points fall in cells whose centre is sea, and some on
islands and nunataks no ground path reaches: a ``ValueError`` for a terrain metric.)

Reported per resolution × size, cache off (``cache=False``): the median wall time of
``terrain.instance(points)`` — grid graph, Dijkstra from every target's cell
(``scipy.sparse.csgraph.dijkstra``), the distance matrix and the instance — the time to draw
``n`` legs (a random tour's, from the kept predecessors or recomputed per source), and the
largest distance.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from _common import commit  # noqa: E402

sys.path.insert(0, str(ROOT))


def land_points(terrain, n: int, seed: int = 0) -> np.ndarray:
    """``(n, 2)`` (lat, lon) points uniform in the largest connected region of ``terrain``."""
    rng = np.random.default_rng(seed)
    rows, cols = np.nonzero(terrain.components() == 0)
    k = rng.integers(len(rows), size=n)
    la0, la1, lo0, lo1 = terrain.extent
    nr, nc = terrain.shape
    lat = la0 + (rows[k] + rng.uniform(0.01, 0.99, n)) * (la1 - la0) / nr
    lon = lo0 + (cols[k] + rng.uniform(0.01, 0.99, n)) * (lo1 - lo0) / nc
    return np.stack([lat, lon], axis=1)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", default="50,200,1000", help="targets, comma-separated")
    ap.add_argument("--resolutions", default="1", help="raster cell sizes in km, comma-separated")
    ap.add_argument("--repeats", type=int, default=3, help="builds per cell (median)")
    args = ap.parse_args(argv)
    sizes = [int(x) for x in args.sizes.split(",") if x.strip()]
    resolutions = [float(x) for x in args.resolutions.split(",") if x.strip()]
    if not sizes or not resolutions or args.repeats < 1:
        ap.error("need at least one size, one resolution and one repeat")

    import scipy

    import sine_jax as sj
    from experiments.antarctica import box

    given = argv if argv is not None else sys.argv[1:]
    print("# Terrain metric build time (Antarctic box, land, cache off)")
    print()
    print(f"- machine: {platform.platform()}, {platform.machine()}, {os.cpu_count()} CPU cores")
    print(f"- python {platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__}")
    print(f"- commit {commit()}")
    print(f"- command: python benchmarks/{Path(__file__).name} {' '.join(given)}")
    print(f"- box (lat_min, lat_max, lon_min, lon_max): {tuple(round(v, 4) for v in box())}")
    print()
    print("| cell km | raster | land cells (largest region) | land s | targets | build s | legs s | max km |")
    print("|---:|---|---:|---:|---:|---:|---:|---:|")
    for res in resolutions:
        t0 = time.perf_counter()
        terrain = sj.Terrain.land(box(), resolution_km=res)
        t_land = time.perf_counter() - t0
        region = int((terrain.components() == 0).sum())
        for n in sizes:
            pts = land_points(terrain, n, seed=0)
            times = []
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                inst = terrain.instance(pts, cache=False)
                times.append(time.perf_counter() - t0)
            tour = np.random.default_rng(0).permutation(n)
            t0 = time.perf_counter()
            for a, b in zip(tour, np.roll(tour, -1)):
                inst.leg_path(a, b)
            t_legs = time.perf_counter() - t0
            rows, cols = terrain.shape
            print(
                f"| {res:g} | {rows}×{cols} | {region} | {t_land:.2f} | {n} | {statistics.median(times):.3f} "
                f"| {t_legs:.3f} | {inst.weights.max() / 1000:.1f} |",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
