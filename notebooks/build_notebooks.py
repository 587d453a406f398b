"""Regenerate the example notebooks: ``python notebooks/build_notebooks.py [NAME.ipynb ...]``.
Notebooks 01–03 are stored without outputs; 04 and 05 (:data:`STORED_OUTPUTS`) are executed
here and stored with them (only the named ones, when names are given).

The notebooks are the committed artefacts; this script is their source, so edits stay
reviewable as Python. Budgets are small: each notebook runs in well under a minute on a laptop
CPU (tests/test_notebooks.py executes them).
"""

from __future__ import annotations

from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

HERE = Path(__file__).resolve().parent

LOAD = """import numpy as np
import matplotlib.pyplot as plt
import sine_jax as sj
from sine_jax import plotting, priors
from sine_jax.solver import solve, solve_batch

try:  # TSPLIB's eil51 when the data folder is around, else a generated stand-in
    inst = sj.load_tsplib("eil51")
except OSError:
    inst = sj.resolve_instance("uniform-51")
inst"""

NB = {
    "01_quickstart.ipynb": [
        new_markdown_cell(
            "# Quick start\n\nLoad an instance, solve it for a team of robots, plot the routes and the "
            "convergence, and compare two algorithms. Budgets here are tiny (seconds); the paper uses "
            "50 ants × 1000 iterations."
        ),
        new_code_cell(LOAD),
        new_markdown_cell(
            "A `Problem` adds the team: here 4 robots on free cycles with ⌊n/m⌋..⌈n/m⌉ targets each "
            "(the paper's TSPLIB setting). `depots=0` would make every tour start and end at node 0."
        ),
        new_code_cell("problem = sj.Problem.balanced(inst, 4)\nproblem"),
        new_code_cell(
            'res = solve(problem, "sine", seed=0, n_ants=20, n_iters=60, lam=1.0)\n'
            "print(res.summary())\n"
            "res.lengths"
        ),
        new_markdown_cell("Every result re-scores on the host with `sj.evaluate`:"),
        new_code_cell(
            "ev = sj.evaluate(problem, res.routes, lam=1.0)\n"
            "assert np.isclose(ev.total, res.total) and np.isclose(ev.max, res.max)\n"
            "ev.total, ev.max, ev.objective"
        ),
        new_code_cell(
            "fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))\n"
            "plotting.plot_routes(problem, res.routes, ax=axes[0], backbone=True)\n"
            "plotting.plot_convergence(res, ax=axes[1], iter_best=True);"
        ),
        new_markdown_cell("## Two algorithms, same budget"),
        new_code_cell(
            "runs = {a: solve(problem, a, seed=0, n_ants=20, n_iters=60, lam=1.0) "
            "for a in ('sine', 'aco')}\n"
            "for a, r in runs.items():\n"
            "    print(f'{a:6s} total={r.total:8.1f} max={r.max:7.1f} "
            "J={r.objective:8.1f} time={r.runtime:5.1f}s')\n"
            "plotting.plot_convergence(runs);"
        ),
        new_markdown_cell(
            "The same from a shell: "
            "`sine-jax compare eil51 --robots 4 --balanced -a sine,aco --iters 60 --ants 20`; "
            "`sine-jax solve ... --json out.json --plot routes.png` writes the solution and the picture."
        ),
        new_code_cell(
            "import tempfile, os\n"
            "path = os.path.join(tempfile.mkdtemp(), 'solution.json')\n"
            "sj.write_solution_json(path, problem, runs['sine'].routes, lam=1.0, seed=0, algorithm='sine')\n"
            "sj.read_solution_json(path, problem)['total']"
        ),
    ],
    "02_priors.ipynb": [
        new_markdown_cell(
            "# Structural priors\n\nSINE biases its ants with structure computed once on the host: the MST "
            "backbone `T*`, a Christofides tour (the seed solution), a partition of the targets among "
            "the robots, and the backbone bias `ψ = ω` on MST edges."
        ),
        new_code_cell(LOAD + "\nproblem = sj.Problem.balanced(inst, 4)"),
        new_code_cell(
            "tree = priors.mst(problem)\n"
            "tour = priors.christofides(problem)\n"
            "print(f'MST weight {tree.weight:.1f} ({len(tree.edges)} edges)')\n"
            "print(f'Christofides tour {tour.length:.1f}  "
            "(≤ 1.5 × optimum; ratio to the MST {tour.length / tree.weight:.2f})')"
        ),
        new_code_cell(
            "one = sj.Problem(inst, 1)\n"
            "fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))\n"
            "plotting.plot_routes(one, [tour.tour], ax=axes[0], backbone=tree, "
            "title='Christofides tour over the MST')\n"
            "bias = priors.backbone_log_bias(problem, omega=2.0)\n"
            "axes[1].imshow(bias, cmap='Greys')\n"
            "axes[1].set_title('log ψ: log ω on backbone edges');"
        ),
        new_markdown_cell("## Partitions: which robot gets which targets"),
        new_code_cell(
            "fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))\n"
            "labels = {}\n"
            "for ax, method in zip(axes, ('angle', 'kmeans', 'mst')):\n"
            "    labels[method] = priors.partition(problem, method=method, seed=0)\n"
            "    plotting.plot_partition(problem, labels[method], ax=ax, title=method)\n"
            "{m: np.bincount(l[l >= 0]).tolist() for m, l in labels.items()}"
        ),
        new_markdown_cell(
            "## Does the bias help?\n\nThe same colony with the backbone prior on (`gamma=1`, `kappa=1`) and "
            "off (`gamma=0`, `kappa=0`), and with each partition, on one small batched budget."
        ),
        new_code_cell(
            "rows = []\n"
            "for method in ('angle', 'kmeans', 'mst'):\n"
            "    for g in (0.0, 1.0):\n"
            "        r = solve(problem, 'sine', seed=0, n_ants=10, n_iters=40, lam=1.0, "
            "partition=method, gamma=g, kappa=g)\n"
            "        rows.append((method, g, r.total, r.max))\n"
            "for m, g, t, mx in rows:\n"
            "    print(f'{m:7s} gamma=kappa={g:.0f}  total={t:8.1f}  max={mx:7.1f}')"
        ),
    ],
    "03_pareto.ipynb": [
        new_markdown_cell(
            "# The total-vs-max trade-off\n\n"
            "`J = λ·Σ L_k + (1−λ)·max L_k`. Sweeping λ traces the Pareto front of "
            "the two objectives; `sine_jax.pareto` runs the whole sweep as **one** `vmap`-ed call "
            "(`solve_batch`) and keeps the non-dominated points."
        ),
        new_code_cell(
            LOAD
            + "\nfrom sine_jax.pareto import pareto, non_dominated\nproblem = sj.Problem.balanced(inst, 4)"
        ),
        new_code_cell(
            "lams = np.linspace(0.0, 1.0, 5)\n"
            "runs = pareto(problem, 'sine', lams=lams, seed=0, n_ants=10, n_iters=40, all_points=True)\n"
            "front = non_dominated(runs)\n"
            "for p in runs:\n"
            '    print(f\'λ={p.lam:.2f} total={p.total:8.1f} max={p.max:7.1f} {"*" if p in front else ""}\')'
        ),
        new_markdown_cell(
            "With one fixed partition the robots' target sets do not depend on λ, so the front is "
            "narrow. Passing several partitions (`partition=['angle', 'kmeans', 'mst']`) makes each "
            "one more batched run, and all runs compete."
        ),
        new_code_cell(
            "runs2 = pareto(problem, 'sine', lams=lams, seed=0, n_ants=10, n_iters=40, "
            "partition=['angle', 'kmeans', 'mst'], all_points=True)\n"
            "front2 = non_dominated(runs2)\n"
            "[(p.lam, p.partition, round(p.total, 1), round(p.max, 1)) for p in front2]"
        ),
        new_markdown_cell(
            "The paper's published means for this instance and team size (when the results table "
            "is beside the checkout) go on the same axes."
        ),
        new_code_cell(
            "import sys, pathlib\n"
            "sys.path.insert(0, str(pathlib.Path(sj.__file__).resolve().parents[1]))  "
            "# the checkout: experiments/\n"
            "from experiments.paper import reference as paper_reference\n\n"
            "ref = paper_reference(inst.name, problem.n_robots)\n"
            "ax = plotting.plot_pareto(front2, reference={f'paper {k}': v for k, v in ref.items()} or None,\n"
            "                          dominated=[p for p in runs2 if p not in front2], "
            "label='sine λ × partition front')\n"
            "ref"
        ),
    ],
}


FIELD_CSV = HERE / "data" / "terra_nova_43.csv"

NB["04_field_latlon.ipynb"] = [
    new_markdown_cell(
        "# A field problem: lat/lon points, coastal starts, a λ front and exports\n\n"
        "43 points near Jang Bogo station (Terra Nova Bay, 74.6°S 164.2°E): 40 survey targets "
        "sampled on land and 3 coastal starts, in a CSV with `label, lat, lon` columns "
        "(`notebooks/data/terra_nova_43.csv`, made by `build_notebooks.py` from "
        "`experiments/antarctica.py`). Distances are great-circle (haversine) metres; lengths are "
        "shown in km. This notebook is stored with its outputs."
    ),
    new_code_cell(
        "%matplotlib inline\n"
        "import pathlib, tempfile\n"
        "import matplotlib.pyplot as plt\n"
        "import sine_jax as sj\n"
        "from sine_jax import plotting\n"
        "from sine_jax.pareto import non_dominated, pareto\n\n"
        "DATA = pathlib.Path(sj.__file__).resolve().parents[1] / 'notebooks' / 'data'\n"
        "inst = sj.resolve_instance(DATA / 'terra_nova_43.csv')\n"
        "inst, inst.meta['labels'][:5]"
    ),
    new_markdown_cell(
        "Three robots, each from its own coastal start, named by label (two robots could share "
        "one: `depots=['coast_1', 'coast_1', 'coast_2']`). λ = 0 minimises the longest route. "
        "`sine+` is the default algorithm; with a `time_limit` it searches until the budget is spent."
    ),
    new_code_cell(
        "problem = sj.Problem(inst, 3, depots=['coast_1', 'coast_2', 'coast_3'])\n"
        "res = sj.solve(problem, lam=0.0, time_limit=6, seed=0)\n"
        "print(res.summary('km', 1000.0))\n"
        "for k, r in enumerate(res.routes):\n"
        "    print(f'robot {k}: {len(r):2d} targets, {res.lengths[k] / 1000:6.2f} km:',\n"
        "          ' '.join(inst.meta['labels'][v] for v in r))"
    ),
    new_code_cell(
        "fig, ax = plt.subplots(figsize=(5.5, 5))\n"
        "plotting.plot_map_background(ax, plotting.latlon_bbox(problem))\n"
        "plotting.plot_routes(problem, res.routes, ax=ax, title='min-max, 3 robots');"
    ),
    new_markdown_cell(
        "## The trade-off between total and longest route\n\n"
        "`pareto` solves several λ in one batched run and keeps the non-dominated (total, max) points."
    ),
    new_code_cell(
        "pts = pareto(problem, lams=[0.0, 0.25, 0.5, 0.75, 1.0], seed=0, time_limit=12, all_points=True)\n"
        "front = non_dominated(pts)\n"
        "for p in sorted(front, key=lambda p: p.lam):\n"
        "    print(f'λ={p.lam:4.2f}  total {p.total / 1000:6.2f} km  max {p.max / 1000:6.2f} km')\n"
        "plotting.plot_pareto(front, title='Terra Nova Bay, 3 robots');"
    ),
    new_markdown_cell(
        "## Exports\n\n"
        "GeoJSON (a LineString per robot, a Point per stop; `[lon, lat]` as the format requires) "
        "for a GIS, a CSV of stops for a spreadsheet, an HTML map (Leaflet via folium; open it in a "
        "browser) and the solution JSON that `sine-jax evaluate` / `sine-jax plot` read back."
    ),
    new_code_cell(
        "out = pathlib.Path(tempfile.mkdtemp())\n"
        "sj.write_solution_json(out / 'field.json', problem, res)\n"
        "sj.write_geojson(out / 'field.geojson', problem, res)\n"
        "sj.write_stops_csv(out / 'stops.csv', problem, res)\n"
        "sj.write_html(out / 'field.html', problem, res)\n"
        "print(*(f'{p.name}: {p.stat().st_size} bytes' for p in sorted(out.iterdir())), sep='\\n')\n"
        "print(*(out / 'stops.csv').read_text().splitlines()[:5], sep='\\n')"
    ),
    new_markdown_cell(
        "The same in one shell command:\n\n"
        "```\n"
        "sine-jax solve notebooks/data/terra_nova_43.csv --robots 3 --depots coast_1,coast_2,coast_3 \\\n"
        "    --lam 0 --time-limit 60 --routes --json out/field.json --geojson out/field.geojson \\\n"
        "    --csv out/stops.csv --html out/field.html\n"
        "sine-jax evaluate out/field.json\n"
        "```"
    ),
]
NB["05_terrain.ipynb"] = [
    new_markdown_cell(
        "# Terrain: ground robots that cannot drive across the sea\n\n"
        "The 43 Terra Nova Bay points of `04_field_latlon.ipynb`, but the robots drive on land: "
        "every distance is the shortest path through the land cells of a 1 km raster "
        "(`sj.Terrain.land`, from `global-land-mask`), and every route is drawn along its path. "
        "This notebook is stored with its outputs."
    ),
    new_code_cell(
        "%matplotlib inline\n"
        "import pathlib\n"
        "import matplotlib.pyplot as plt\n"
        "import numpy as np\n"
        "import sine_jax as sj\n"
        "from sine_jax import plotting\n\n"
        "DATA = pathlib.Path(sj.__file__).resolve().parents[1] / 'notebooks' / 'data'\n"
        "field = sj.resolve_instance(DATA / 'terra_nova_43.csv')  # label, lat, lon: haversine\n"
        "labels = np.array(field.meta['labels'])\n"
        "box = plotting.latlon_bbox(sj.Problem(field, 1))  # the points' box, 10 % wider\n"
        "land = sj.Terrain.land(box, resolution_km=1.0)\n"
        "land"
    ),
    new_markdown_cell(
        "Build the terrain instance. A point in a sea cell of the raster (a coastal start a few "
        "hundred metres off the 1 km land) is *snapped*: joined straight to the nearest land cell "
        "within 2 cells (`snap=`). Points on land that no land path joins to the others are an error "
        "that names them — here `coast_2` and `t09` are on Inexpressible Island:"
    ),
    new_code_cell(
        "try:\n"
        "    land.instance(field.coords, labels=labels)\n"
        "except ValueError as e:\n"
        "    print(e)\n"
        "regions = land.point_regions(field.coords)  # 0: the largest connected land region\n"
        "print('off the mainland:', labels[regions != 0].tolist())"
    ),
    new_markdown_cell(
        "Keep the mainland points. The instance's weights are the land paths' lengths in metres "
        "(shown in km); `meta['snapped']` lists the snapped points."
    ),
    new_code_cell(
        "keep = regions == 0\n"
        "inst = land.instance(field.coords[keep], labels=labels[keep], name='terra-nova-land')\n"
        "print(inst)\n"
        "for s in inst.meta.get('snapped', []):\n"
        "    print(f\"snapped {s['label']}: {s['offset']:.0f} m to the land cell centred at \"\n"
        "          f\"{np.round(s['centre'], 4).tolist()}\")\n"
        "fig, ax = plt.subplots(figsize=(6, 4.2))\n"
        "la0, la1, lo0, lo1 = land.extent\n"
        "ax.imshow(land.passable, origin='lower', extent=(lo0, lo1, la0, la1), aspect='auto',\n"
        "          cmap='Greys', alpha=0.35)\n"
        "ax.plot(field.coords[keep, 1], field.coords[keep, 0], 'k.', label='kept')\n"
        "ax.plot(field.coords[~keep, 1], field.coords[~keep, 0], 'rx', ms=9, label='on the island')\n"
        "ax.set(xlabel='longitude (°)', ylabel='latitude (°)', title='the 1 km land raster')\n"
        "ax.legend(loc='lower right');"
    ),
    new_markdown_cell(
        "## Solve and draw the routes along their land paths\n\n"
        "Three robots, two from `coast_1` and one from `coast_3`, min-max (λ = 0), `sine+` for a few "
        "seconds. The plots and exports draw each leg along `inst.leg_path(i, j)`."
    ),
    new_code_cell(
        "problem = sj.Problem(inst, 3, depots=['coast_1', 'coast_1', 'coast_3'])\n"
        "res = sj.solve(problem, 'sine+', lam=0.0, time_limit=4, seed=0)\n"
        "print(res.summary('km', 1000.0))\n"
        "fig, ax = plt.subplots(figsize=(7, 4.6))\n"
        "plotting.plot_map_background(ax, plotting.latlon_bbox(problem))\n"
        "plotting.plot_routes(problem, res.routes, ax=ax, title='over land, 3 robots, min-max');"
    ),
    new_markdown_cell(
        "## Straight lines vs terrain\n\n"
        "The same points and starts with straight-line (haversine) distances, solved the same way; "
        "and the terrain routes measured in straight lines (the detour of the paths alone)."
    ),
    new_code_cell(
        "straight = sj.Instance.from_latlon(inst.coords, name='terra-nova-straight',\n"
        "                                   labels=inst.meta['labels'])\n"
        "sprob = sj.Problem(straight, 3, depots=['coast_1', 'coast_1', 'coast_3'])\n"
        "sres = sj.solve(sprob, 'sine+', lam=0.0, time_limit=4, seed=0)\n"
        "again = sj.evaluate(sprob, res.routes)  # the terrain routes, straight\n"
        "print(f\"{'':34s} {'total km':>9s} {'max km':>8s}\")\n"
        "for what, r in [('straight-line distances', sres), ('terrain distances', res),\n"
        "                ('terrain routes measured straight', again)]:\n"
        "    print(f'{what:34s} {r.total / 1000:9.1f} {r.max / 1000:8.1f}')\n"
        "i, j = (inst.meta['labels'].index(x) for x in ('coast_1', 'coast_3'))\n"
        "print(f'coast_1 → coast_3: {straight.dist[i, j] / 1000:.1f} km straight, '\n"
        "      f'{inst.weights[i, j] / 1000:.1f} km over land ({len(inst.leg_path(i, j))} vertices)')"
    ),
    new_markdown_cell(
        "## A fleet on land: open paths and speeds\n\n"
        "The robots need not drive back (`ends='open'`: each route ends at its last target), and "
        "the third robot is 1.5× as fast: J is then in time, `L_k / v_k`."
    ),
    new_code_cell(
        "fleet = sj.Problem(inst, 3, depots=['coast_1', 'coast_1', 'coast_3'], ends='open',\n"
        "                   speeds=[1.0, 1.0, 1.5])\n"
        "fres = sj.solve(fleet, 'sine+', lam=0.0, time_limit=4, seed=0)\n"
        "ev = sj.evaluate(fleet, fres.routes, lam=0.0)\n"
        "for k, r in enumerate(fres.routes):\n"
        "    print(f'robot {k} (speed {fleet.speeds[k]:g}): {len(r):2d} targets, '\n"
        "          f'{ev.lengths[k] / 1000:6.1f} km, time {ev.times[k] / 1000:6.1f} (km / speed)')\n"
        "fig, ax = plt.subplots(figsize=(7, 4.6))\n"
        "plotting.plot_map_background(ax, plotting.latlon_bbox(fleet))\n"
        "plotting.plot_routes(fleet, fres.routes, ax=ax, title='open paths, speeds 1, 1, 1.5');"
    ),
    new_markdown_cell(
        "The same from a shell (the terrain spec is kept in the JSON, so `evaluate` and `plot` "
        "rebuild the land instance):\n\n"
        "```\n"
        "sine-jax solve mainland.csv -m 3 --depots coast_1,coast_1,coast_3 --lam 0 --terrain land \\\n"
        "    --time-limit 30 --json out/land.json --plot out/land.png\n"
        "sine-jax evaluate out/land.json\n"
        "```"
    ),
]
NB["06_front.ipynb"] = [
    new_markdown_cell(
        "# The trade-off front of a field mission\n\n"
        "The 43 Terra Nova Bay points of `04_field_latlon.ipynb` (40 land targets, 3 robots, each "
        "from its own coastal start). A mission planner rarely wants only the shortest total or only "
        "the shortest longest route: `sj.front` computes the whole trade-off between the two in one "
        "batched, time-limited call — weighted sums `J(λ)` for the ends and ε-constraint searches "
        "(the least total with every route at most ε) in the front's largest gaps. Lengths in km. "
        "This notebook is stored with its outputs."
    ),
    new_code_cell(
        "%matplotlib inline\n"
        "import pathlib, tempfile\n"
        "import numpy as np\n"
        "import sine_jax as sj\n\n"
        "DATA = pathlib.Path(sj.__file__).resolve().parents[1] / 'notebooks' / 'data'\n"
        "inst = sj.resolve_instance(DATA / 'terra_nova_43.csv')\n"
        "problem = sj.Problem(inst, 3, depots=['coast_1', 'coast_2', 'coast_3'])\n"
        "fr = sj.front(problem, time_limit=30, points=8, seeds=(0,))\n"
        "meta = fr.meta\n"
        "print(f\"{len(fr)} non-dominated points of {meta['runs']} solutions in {meta['runtime']:.1f} s\")\n"
        "for p in fr:\n"
        "    how = f'ε = {p.eps / 1000:6.2f} km' if p.eps is not None else f'λ = {p.lam:.3f}'\n"
        "    print(f'total {p.total / 1000:7.2f} km   longest {p.max / 1000:6.2f} km   ({p.source}, {how})')"
    ),
    new_code_cell("fr.plot(title='Terra Nova Bay, 3 robots: total against the longest route');"),
    new_code_cell(
        "import matplotlib.pyplot as plt\n"
        "from sine_jax import plotting\n\n"
        "fig, axes = plt.subplots(1, 2, figsize=(10, 4.8))\n"
        "ends = ((axes[0], fr[0], 'least total'), (axes[1], fr[len(fr) - 1], 'least longest route'))\n"
        "for ax, p, name in ends:\n"
        "    plotting.plot_map_background(ax, plotting.latlon_bbox(problem))\n"
        "    plotting.plot_routes(problem, list(p.routes), ax=ax,\n"
        "                         title=f'{name}: {p.total / 1000:.1f} / {p.max / 1000:.1f} km')"
    ),
    new_markdown_cell(
        "## What one more kilometre of the longest route buys\n\n"
        "Between two neighbouring points of the front, the total saved per kilometre the longest "
        "route grows: the exchange rate a planner pays for fairness (or for finishing sooner)."
    ),
    new_code_cell(
        "t, m = fr.totals / 1000, fr.maxes / 1000  # sorted by total: the longest route shrinks\n"
        "for i in range(len(fr) - 1):\n"
        "    rate = (t[i + 1] - t[i]) / (m[i] - m[i + 1])\n"
        "    print(f'longest {m[i + 1]:6.2f} -> {m[i]:6.2f} km: total {t[i + 1]:7.2f} -> {t[i]:7.2f} km, '\n"
        "          f'{rate:5.2f} km of total per km of the longest route')\n"
        "fair = int(np.argmin(m))\n"
        "for more in (1.0, 2.0, 5.0):  # km more than the fairest plan's longest route\n"
        "    ok = np.flatnonzero(m <= m[fair] + more)\n"
        "    best = ok[np.argmin(t[ok])]\n"
        "    print(f'longest route up to {m[fair] + more:6.2f} km (+{more:.0f}): the least total found is '\n"
        "          f'{t[best]:7.2f} km, {t[fair] - t[best]:6.2f} km less than the fairest plan')"
    ),
    new_markdown_cell(
        "## The explorer page and the file\n\n"
        "`write_html` draws the front as points to click (or a slider), the chosen point's routes "
        "on a Leaflet map and a table of every point; `to_json` keeps every point's routes, and "
        "`sine-jax evaluate` / `sine-jax plot` read it back."
    ),
    new_code_cell(
        "out = pathlib.Path(tempfile.mkdtemp())\n"
        "fr.write_html(out / 'front.html')\n"
        "fr.to_json(out / 'front.json')\n"
        "back = sj.read_front_json(out / 'front.json', problem)\n"
        "print(*(f'{p.name}: {p.stat().st_size} bytes' for p in sorted(out.iterdir())), sep='\\n')\n"
        "print('read back:', len(back), 'points, the same scores:', np.allclose(back.totals, fr.totals))"
    ),
    new_markdown_cell(
        "The same from the shell:\n\n"
        "```\n"
        "sine-jax front notebooks/data/terra_nova_43.csv --robots 3 --depots coast_1,coast_2,coast_3 \\\n"
        "    --time-limit 60 --points 8 --json out/front.json --html out/front.html --plot out/front.png\n"
        "sine-jax evaluate out/front.json\n"
        "```"
    ),
]
#: Notebooks stored with their outputs (executed by ``main``); the others are stored stripped.
STORED_OUTPUTS = ("04_field_latlon.ipynb", "05_terrain.ipynb", "06_front.ipynb")


def write_field_csv() -> None:
    """The 43-point field CSV: 3 coastal starts then 40 land targets (seed 0) of the Antarctica
    scenario (``experiments/antarctica.py``; needs the ``geo`` extra)."""
    import sys

    sys.path.insert(0, str(HERE.parent))
    from experiments import antarctica

    starts, targets = antarctica.coast_points(3), antarctica.sample_land(40, seed=0)
    rows = [f"coast_{k + 1},{a:.6f},{b:.6f}" for k, (a, b) in enumerate(starts)]
    rows += [f"t{i + 1:02d},{a:.6f},{b:.6f}" for i, (a, b) in enumerate(targets)]
    FIELD_CSV.parent.mkdir(exist_ok=True)
    FIELD_CSV.write_text("label,lat,lon\n" + "\n".join(rows) + "\n")


def main(names: list[str] | None = None) -> None:
    """Write every notebook, or only ``names`` (``python notebooks/build_notebooks.py
    05_terrain.ipynb``: a stored notebook is re-executed only when it is named or none are)."""
    import os
    import sys

    from nbclient import NotebookClient

    unknown = sorted(set(names or ()) - set(NB))
    if unknown:
        raise SystemExit(f"build_notebooks: no notebook {', '.join(unknown)}; known: {', '.join(NB)}")
    write_field_csv()
    for name, cells in NB.items():
        if names and name not in names:
            continue
        nb = new_notebook(cells=cells)
        for i, cell in enumerate(nb.cells):  # stable ids: a rebuild changes only what was edited
            cell.id = f"{Path(name).stem[:2]}-{i:02d}"
        nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
        nb.metadata["language_info"] = {"name": "python"}
        if name in STORED_OUTPUTS:
            os.environ["PATH"] = os.path.dirname(sys.executable) + os.pathsep + os.environ["PATH"]
            NotebookClient(
                nb, kernel_name="python3", timeout=300, resources={"metadata": {"path": str(HERE)}}
            ).execute()
        nbformat.validate(nb)
        nbformat.write(nb, HERE / name)
        print(f"wrote {HERE / name}")


if __name__ == "__main__":
    import sys

    main(sys.argv[1:] or None)
