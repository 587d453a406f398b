"""The paper's Antarctica field scenario, rebuilt from real land.

The paper (§4.2, Appendix) places its Antarctic environment at 74°37.4′S 164°13.7′E (Terra
Nova Bay, Victoria Land; Jang Bogo station), samples nodes "randomly nearby" on valid land,
starts the robots "at fixed locations along the coast", and uses haversine distances. Its
node coordinates were taken from Google Earth and are not published, so we regenerate the
scenario:

* **Targets**: rejection sampling, uniform in area, inside a box of ±``dlat``° × ±``dlon``°
  around the site (default ±0.3° × ±0.9°, about 67 km × 53 km), kept where
  ``global_land_mask.globe.is_land`` (GLOBE 1 km land mask; install the optional ``geo``
  extra). Seeded, so ``(n, seed)`` always gives the same points.
* **Robot starts**: the coastline is the set of land cells of a 400×400 grid over the box with
  a cell of the sea (the largest connected water body: lakes do not count) among their 4
  neighbours; :data:`N_COAST` = 8 fixed coastal points are chosen by
  farthest-point sampling starting from the coastal cell nearest the site. Robot ``k`` always
  starts (and ends) at coastal point ``k`` — per-robot depots, so a team of 2 uses the first
  two points of the same list a team of 8 uses.

The instance holds the ``n`` targets followed by the ``m`` start nodes; distances are haversine
metres (:meth:`sine_jax.Instance.from_latlon`). The paper reports its Antarctica lengths in
pixels of the satellite image (Appendix), so its numbers and ours differ in units and scale.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

import sine_jax as sj

SITE = (-(74 + 37.4 / 60), 164 + 13.7 / 60)  # (lat, lon) degrees: 74°37.4′S 164°13.7′E
DLAT, DLON = 0.3, 0.9
N_COAST = 8


def _globe():
    try:
        from global_land_mask import globe
    except ImportError as e:  # pragma: no cover - depends on the optional extra
        raise ImportError(
            "the Antarctica scenario needs global-land-mask: pip install 'sine_jax[geo]'"
        ) from e
    return globe


def box(dlat: float = DLAT, dlon: float = DLON) -> tuple[float, float, float, float]:
    """``(lat_min, lat_max, lon_min, lon_max)`` around :data:`SITE`."""
    return SITE[0] - dlat, SITE[0] + dlat, SITE[1] - dlon, SITE[1] + dlon


def sample_land(n: int, seed: int = 0, dlat: float = DLAT, dlon: float = DLON) -> np.ndarray:
    """``(n, 2)`` (lat, lon) points on land, uniform in area inside :func:`box`."""
    if not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n: must be a positive integer, got {n!r}")
    globe = _globe()
    la0, la1, lo0, lo1 = box(dlat, dlon)
    rng = np.random.default_rng(seed)
    s0, s1 = np.sin(np.radians(la0)), np.sin(np.radians(la1))
    out: list = []
    while sum(len(o) for o in out) < n:
        k = 4 * n
        lat = np.degrees(np.arcsin(rng.uniform(min(s0, s1), max(s0, s1), size=k)))
        lon = rng.uniform(lo0, lo1, size=k)
        keep = np.asarray(globe.is_land(lat, lon), dtype=bool)
        out.append(np.stack([lat[keep], lon[keep]], axis=1))
    return np.concatenate(out)[:n]


def ocean(land: np.ndarray) -> np.ndarray:
    """The largest 4-connected water body of a land grid (the sea; lakes and single-cell
    artefacts of the mask are not coast)."""
    from scipy import ndimage

    lab, n = ndimage.label(~land)
    if n == 0:
        return np.zeros_like(land)
    sizes = np.bincount(lab.ravel())[1:]
    return lab == 1 + int(np.argmax(sizes))


@lru_cache(maxsize=8)
def coast_points(
    k: int = N_COAST, dlat: float = DLAT, dlon: float = DLON, resolution: int = 400
) -> np.ndarray:
    """``(k, 2)`` fixed (lat, lon) coastal points in :func:`box`, in farthest-point order."""
    globe = _globe()
    la0, la1, lo0, lo1 = box(dlat, dlon)
    lat = np.linspace(la0, la1, resolution)
    lon = np.linspace(lo0, lo1, resolution)
    LAT, LON = np.meshgrid(lat, lon, indexing="ij")
    land = np.asarray(globe.is_land(LAT, LON), dtype=bool)
    sea = ocean(land)
    sea_nb = np.zeros_like(land)
    sea_nb[1:, :] |= sea[:-1, :]
    sea_nb[:-1, :] |= sea[1:, :]
    sea_nb[:, 1:] |= sea[:, :-1]
    sea_nb[:, :-1] |= sea[:, 1:]
    coast = land & sea_nb
    coast[[0, -1], :] = False  # the box edge is not a coast
    coast[:, [0, -1]] = False
    pts = np.stack([LAT[coast], LON[coast]], axis=1)
    if len(pts) < k:
        raise ValueError(f"coast: only {len(pts)} coastal cells in the box, need {k}")
    # planar metric on the small box: longitude scaled by cos(lat)
    xy = np.stack([pts[:, 0], pts[:, 1] * np.cos(np.radians(SITE[0]))], axis=1)
    site = np.array([SITE[0], SITE[1] * np.cos(np.radians(SITE[0]))])
    chosen = [int(np.argmin(((xy - site) ** 2).sum(1)))]
    d = ((xy - xy[chosen[0]]) ** 2).sum(1)
    while len(chosen) < k:
        j = int(np.argmax(d))
        chosen.append(j)
        d = np.minimum(d, ((xy - xy[j]) ** 2).sum(1))
    return pts[chosen]


def instance(
    n: int, n_robots: int, seed: int = 0, name: str | None = None, dlat: float = DLAT, dlon: float = DLON
):
    """The scenario for ``n`` targets and ``n_robots`` robots.

    Returns:
      ``(Instance, depots)``: ``n + m`` nodes (targets ``0..n-1``, robot ``k`` starts at node
      ``n + k``), haversine metres; ``depots`` the list of the ``m`` start nodes.
    """
    m = int(n_robots)
    targets = sample_land(int(n), seed, dlat, dlon)
    starts = coast_points(max(N_COAST, m), dlat, dlon)[:m]
    ll = np.concatenate([targets, starts])
    nm = name or (f"antarctica-{n}" + (f"-s{seed}" if seed else ""))
    inst = sj.Instance.from_latlon(
        ll, name=nm, generator="antarctica", seed=int(seed), site=SITE, n_targets=int(n)
    )
    return inst, list(range(int(n), int(n) + m))
