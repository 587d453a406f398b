"""Lower bounds and exact optima for free-cycle problems with size bounds (HOST: scipy, networkx).

A feasible solution of a free-cycle :class:`~sine_jax.Problem` whose robots all take at least three
targets is a *2-factor* of the complete graph on the targets — every target has two route edges —
made of exactly ``m`` cycles whose sizes lie in the robots' ``[min_targets, max_targets]``. So

* **the LP bound** (:func:`lower_bound`): minimise ``Σ d_e x_e`` over ``0 ≤ x ≤ 1`` with degree 2
  at every target and ``x(δ(S)) ≥ 2`` for every target set ``S`` whose size cannot be a union of
  whole routes (found by cutting planes: connected components and Gomory–Hu cuts of the LP's
  support) is at most the smallest total of any feasible solution; and
* **the exact optimum** (``exact=True``): the same model with integer ``x`` and a robot assignment
  ``y``, route edges only inside one robot, size bounds on each robot, and lazy cuts
  ``x(δ(C)) ≥ 2 (y_ik + y_jk − 1)`` for every extra cycle ``C`` a robot's edges close; a mixed
  integer program (scipy's HiGHS) that is practical up to about 100 targets and 2–4 robots.

Both answer "can any solution have a total below X?" — e.g. whether a published value is
reachable at all under the bounds — and, divided by ``m``, bound the max as well
(``max L_k ≥ Σ L_k / m``). The LP keeps the single Hamiltonian tour feasible, so it is never above
the Held–Karp bound of the TSP. Up to 100 targets it keeps every pair as a column;
above, it starts from 10 nearest neighbours and prices the other pairs in with the LP's duals
(pr1002 with 2 robots: 1–2 minutes on one CPU core).
"""

from __future__ import annotations

import dataclasses
import time

import networkx as nx
import numpy as np
import scipy.sparse as sp
from scipy.optimize import Bounds, LinearConstraint, linprog, milp

from . import _stop
from .problem import Problem

__all__ = ["Bound", "lower_bound", "union_sizes"]

MAX_LP_TARGETS = 450  # dense LP (every pair an LP column); larger problems price columns in
MAX_SPARSE_TARGETS = 5000


@dataclasses.dataclass(frozen=True)
class Bound:
    """What :func:`lower_bound` proved.

    Attributes:
      value: no feasible solution has a total route length below this.
      optimal: ``value`` is the optimum (``exact=True`` finished); ``routes`` then attains it.
      routes: the optimal routes (node ids, one array per robot) when ``optimal``, else ``None``.
      n_cuts: cutting planes added.
      rounds: LP / MIP solves.
      seconds: wall time.
    """

    value: float
    optimal: bool
    routes: list[np.ndarray] | None
    n_cuts: int
    rounds: int
    seconds: float

    def max_bound(self, n_robots: int) -> float:
        """A lower bound on ``max L_k``: the total bound over ``m``."""
        return self.value / n_robots


def union_sizes(n: int, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Boolean ``(n + 1,)``: ``s`` can be the size of a union of some (not all, not none) routes.

    Uses each count ``k`` of routes with the smallest lower and largest upper bound, a superset of
    the exact answer for per-robot bounds (so the cuts it allows stay valid).
    """
    m = len(lo)
    lo_min, hi_max = int(np.min(lo)), int(np.max(hi))
    ok = np.zeros(n + 1, dtype=bool)
    for k in range(1, m):
        a = max(k * lo_min, n - (m - k) * hi_max)
        b = min(k * hi_max, n - (m - k) * lo_min)
        if a <= b:
            ok[a : b + 1] = True
    return ok


def _check(problem: Problem) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if problem.mode != "free":
        raise ValueError(f"depots: lower_bound handles free cycles only, got mode {problem.mode!r}")
    for field in ("speeds", "max_length", *problem.constraints):  # and a fleet's constraints
        if getattr(problem, field) is not None:
            raise ValueError(
                f"{field}: lower_bound bounds the total length of identical robots; drop {field}"
            )
    lo, hi = problem.bounds
    if int(lo.min()) < 3:
        raise ValueError(
            f"min_targets: lower_bound needs every robot to take at least 3 targets, got {int(lo.min())}"
        )
    n = problem.n_targets
    if int(lo.sum()) > n or int(hi.sum()) < n:
        raise ValueError(
            f"min_targets/max_targets: no split of {n} targets fits bounds {lo.tolist()}..{hi.tolist()}"
        )
    return problem.targets, lo, hi


def _degree_matrix(iu: np.ndarray, ju: np.ndarray, n: int) -> sp.csr_matrix:
    """``(n, |E|)`` incidence of the edges ``(iu, ju)``: row ``i`` sums the edges at target ``i``."""
    ne = len(iu)
    cols = np.arange(ne)
    return sp.csr_matrix(
        (np.ones(2 * ne), (np.concatenate([iu, ju]), np.concatenate([cols, cols]))), shape=(n, ne)
    )


def _knn_keys(d: np.ndarray, k: int) -> np.ndarray:
    """Sorted keys ``i·n + j`` (``i < j``) of the edges to each target's ``k`` nearest neighbours."""
    n = d.shape[0]
    nn = np.argsort(d + np.diag(np.full(n, np.inf)), axis=1)[:, :k]
    a, b = np.repeat(np.arange(n), nn.shape[1]), nn.ravel()
    return np.unique(np.minimum(a, b) * n + np.maximum(a, b))


def _cut_row(S: np.ndarray, iu: np.ndarray, ju: np.ndarray, n: int) -> np.ndarray:
    inS = np.zeros(n, dtype=bool)
    inS[S] = True
    return (inS[iu] != inS[ju]).astype(np.float64)


def _lp_cuts(x: np.ndarray, iu, ju, n: int, feasible: np.ndarray, seen: set) -> list[np.ndarray]:
    """Sets ``S`` with ``x(δ(S)) < 2`` whose size cannot be a union of routes."""
    g = nx.Graph()
    g.add_nodes_from(range(n))
    sup = x > 1e-9
    for i, j, w in zip(iu[sup], ju[sup], x[sup]):
        g.add_edge(int(i), int(j), capacity=float(w))
    found: list[np.ndarray] = []

    def offer(S) -> None:
        S = np.sort(np.fromiter(S, dtype=np.int64))
        if len(S) > n // 2:  # the complement names the same cut
            S = np.setdiff1d(np.arange(n), S)
        key = S.tobytes()
        if 0 < len(S) < n and not feasible[len(S)] and key not in seen:
            seen.add(key)
            found.append(S)

    comps = list(nx.connected_components(g))
    if len(comps) > 1:
        for c in comps:
            offer(c)
        return found
    tree = nx.gomory_hu_tree(g)
    for u, v, w in list(tree.edges(data="weight")):
        if w < 2 - 1e-6:
            tree.remove_edge(u, v)
            side = nx.node_connected_component(tree, u)
            tree.add_edge(u, v, weight=w)
            offer(side)
    return found


def _cycles(succ_edges: list[tuple[int, int]], nodes) -> list[list[int]]:
    g = nx.Graph()
    g.add_nodes_from(nodes)
    g.add_edges_from(succ_edges)
    return [list(c) for c in nx.connected_components(g)]


def _route_order(nodes: list[int], edges: list[tuple[int, int]]) -> list[int]:
    g = nx.Graph()
    g.add_edges_from(edges)
    start = nodes[0]
    order, prev, cur = [start], None, start
    while True:
        nxt = [v for v in g.neighbors(cur) if v != prev]
        if not nxt or nxt[0] == start:
            break
        prev, cur = cur, nxt[0]
        order.append(cur)
    return order


def _reduced_costs(d: np.ndarray, res, M: np.ndarray | None) -> tuple[np.ndarray, float]:
    """The reduced cost of every pair under the LP solution ``res``'s duals (``M``: the cut
    sets' membership, ``None`` before the first cut; the diagonal ``inf``), and the Lagrangian
    bound they give."""
    n = d.shape[0]
    u = np.asarray(res.eqlin.marginals)
    w = -np.asarray(res.ineqlin.marginals) if M is not None else np.zeros(0)
    w = np.maximum(w, 0.0)
    # reduced costs of every pair: d_ij − u_i − u_j − (α_i + α_j − 2 G_ij), α = Mᵀw, G = Mᵀ diag(w) M
    rc = d - u[:, None] - u[None, :]
    if M is not None:
        Mf = M.astype(np.float64)
        alpha = Mf.T @ w
        rc -= alpha[:, None] + alpha[None, :] - 2.0 * (Mf.T * w) @ Mf
    np.fill_diagonal(rc, np.inf)
    neg = np.triu(rc, 1)
    lag = 2.0 * u.sum() + 2.0 * w.sum() + float(np.minimum(neg[np.triu_indices(n, 1)], 0.0).sum())
    return rc, lag


def _sparse_lp_bound(d, feasible, time_limit, t0, max_rounds, out, k=10):
    """The same LP over a growing edge set (``k`` nearest neighbours first, then columns priced in).

    Every round yields a valid bound from the duals (Lagrangian with the box ``0 ≤ x ≤ 1``):
    ``2 Σ u + 2 Σ w + Σ_e min(0, c_e − u_i − u_j − Σ_{S ∋ e} w_S)`` over *all* pairs, so stopping
    early (time, rounds) still gives a bound; once no column prices out it is the LP optimum.
    """
    n = d.shape[0]
    key = _knn_keys(d, k)
    sets: list[np.ndarray] = []  # cut membership (bool, n)
    seen: set = set()
    best, rounds = -np.inf, 0
    for rounds in range(1, max_rounds + 1):
        _stop.check()
        iu, ju = key // n, key % n
        c = d[iu, ju]
        ne = len(c)
        deg = _degree_matrix(iu, ju, n)
        if sets:
            M = np.array(sets)
            A_ub = sp.csr_matrix(-(M[:, iu] != M[:, ju]).astype(np.float64))
            b_ub = -2.0 * np.ones(len(sets))
        else:
            A_ub = b_ub = None
        res = linprog(
            c, A_ub=A_ub, b_ub=b_ub, A_eq=deg, b_eq=2.0 * np.ones(n), bounds=(0.0, 1.0), method="highs"
        )
        if res.status == 2:  # the sparse graph has no fractional 2-factor: widen it
            k *= 2
            key = np.union1d(key, _knn_keys(d, k))
            continue
        if res.status != 0:
            raise RuntimeError(f"LP bound failed: {res.message}")
        rc, lag = _reduced_costs(d, res, M if sets else None)
        best = max(best, lag)
        x = res.x
        ri, rj = np.nonzero(np.triu(rc < -1e-7, 1))
        fresh = ~np.isin(ri * n + rj, key)  # columns already in the LP may sit at x = 1
        ri, rj = ri[fresh], rj[fresh]
        new_cols = 0
        if len(ri):
            order = np.argsort(rc[ri, rj])[: 5 * n]
            key = np.union1d(key, ri[order] * n + rj[order])
            new_cols = len(order)
        new_cuts = _lp_cuts(x, iu, ju, n, feasible, seen) if new_cols == 0 else []
        for S in new_cuts:
            mem = np.zeros(n, dtype=bool)
            mem[S] = True
            sets.append(mem)
        out(
            f"sparse LP round {rounds}: {res.fun:.4f} on {ne} edges, bound {best:.4f}, "
            f"{new_cols} priced in, {len(new_cuts)} new cuts"
        )
        if new_cols == 0 and not new_cuts:
            return float(res.fun), len(sets), rounds
        if time_limit is not None and time.perf_counter() - t0 > time_limit:
            break
    return best, len(sets), rounds


def _dense_lp(c, deg, n, feasible, iu, ju, time_limit, t0, max_rounds, out):
    """The LP over every pair with cutting planes: ``(value, cut rows, rounds)``; a bound in its
    own right, and the warm set of cuts for the MIP."""
    seen: set = set()
    cuts: list[np.ndarray] = []
    value, rounds = -np.inf, 0
    for rounds in range(1, max_rounds + 1):
        _stop.check()
        A_ub = sp.vstack([sp.csr_matrix(-np.array(cuts))]) if cuts else None
        res = linprog(
            c,
            A_ub=A_ub,
            b_ub=-2.0 * np.ones(len(cuts)) if cuts else None,
            A_eq=deg,
            b_eq=2.0 * np.ones(n),
            bounds=(0.0, 1.0),
            method="highs",
        )
        if res.status != 0:
            raise RuntimeError(f"LP bound failed: {res.message}")
        value = float(res.fun)
        new = _lp_cuts(res.x, iu, ju, n, feasible, seen)
        out(f"LP round {rounds}: {value:.4f}, {len(new)} new cuts")
        if not new or (time_limit is not None and time.perf_counter() - t0 > time_limit):
            break
        cuts.extend(_cut_row(S, iu, ju, n) for S in new)
    return value, cuts, rounds


@dataclasses.dataclass
class _Rows:
    """A growing sparse constraint matrix ``lo ≤ A v ≤ hi`` in triplet form."""

    rows: list[int] = dataclasses.field(default_factory=list)
    cols: list[int] = dataclasses.field(default_factory=list)
    vals: list[float] = dataclasses.field(default_factory=list)
    lo: list[float] = dataclasses.field(default_factory=list)
    hi: list[float] = dataclasses.field(default_factory=list)

    def add(self, coef: dict[int, float], lo: float, hi: float) -> None:
        """Append the row ``lo ≤ Σ coef[j] v_j ≤ hi``."""
        r = len(self.lo)
        for j, v in coef.items():
            self.rows.append(r)
            self.cols.append(j)
            self.vals.append(v)
        self.lo.append(lo)
        self.hi.append(hi)

    def matrix(self, n_vars: int) -> sp.csr_matrix:
        """The rows as a ``(rows, n_vars)`` sparse matrix."""
        return sp.csr_matrix((self.vals, (self.rows, self.cols)), shape=(len(self.lo), n_vars))


@dataclasses.dataclass(frozen=True)
class _Model:
    """The exact model's variables: ``x`` (the ``ne`` pairs ``(iu, ju)``), then ``y`` (the robot of
    each target, ``n × m``, row-major)."""

    n: int
    m: int
    iu: np.ndarray
    ju: np.ndarray

    @property
    def ne(self) -> int:
        """Number of edge variables."""
        return len(self.iu)

    @property
    def ny(self) -> int:
        """Number of assignment variables."""
        return self.n * self.m

    def yv(self, i: int, k: int) -> int:
        """Column of ``y_ik``: target ``i`` on robot ``k``."""
        return self.ne + i * self.m + k


def _assignment_rows(model: _Model, lo: np.ndarray, hi: np.ndarray) -> _Rows:
    """Each target on one robot, the robots' size bounds, route edges only inside one robot, and
    (robots with the same bounds) symmetry breaking: target ``i`` on one of the first ``i + 1``."""
    n, m, yv = model.n, model.m, model.yv
    rows = _Rows()
    for i in range(n):  # each target on one robot
        rows.add({yv(i, k): 1.0 for k in range(m)}, 1.0, 1.0)
    for k in range(m):  # size bounds
        rows.add({yv(i, k): 1.0 for i in range(n)}, float(lo[k]), float(hi[k]))
    for e in range(model.ne):  # x_e = 1 ⇒ both ends on the same robot
        i, j = int(model.iu[e]), int(model.ju[e])
        for k in range(m):
            rows.add({e: 1.0, yv(i, k): 1.0, yv(j, k): -1.0}, -np.inf, 1.0)
            rows.add({e: 1.0, yv(i, k): -1.0, yv(j, k): 1.0}, -np.inf, 1.0)
    if bool(np.all(lo == lo[0]) and np.all(hi == hi[0])):  # interchangeable robots
        for i in range(min(n, m - 1)):
            rows.add({yv(i, k): 1.0 for k in range(i + 1, m)}, 0.0, 0.0)
    return rows


def _subtour_cuts(
    model: _Model, x: np.ndarray, robot: np.ndarray, feasible: np.ndarray
) -> tuple[list[list[int]], list[np.ndarray], list[float]]:
    """The MIP solution's routes when every robot's edges close one cycle, and the lazy cuts
    ``(rows, lower bounds)`` for every extra cycle: ``x(δ(C)) ≥ 2`` when ``|C|`` cannot be a union
    of routes, else ``x(δ(C)) − 2 y_ik − 2 y_jk ≥ −2`` for one target ``j`` of robot ``k``
    outside ``C``."""
    iu, ju, n, ny, yv = model.iu, model.ju, model.n, model.ny, model.yv
    chosen = [(int(iu[e]), int(ju[e])) for e in np.flatnonzero(x)]
    routes: list[list[int]] = []
    rows: list[np.ndarray] = []
    los: list[float] = []
    for k in range(model.m):
        members = [int(i) for i in np.flatnonzero(robot == k)]
        ek = [(i, j) for i, j in chosen if robot[i] == k]
        cyc = _cycles(ek, members)
        if len(cyc) == 1:
            routes.append(_route_order(members, ek))
            continue
        for C in cyc:
            row = np.concatenate([_cut_row(np.array(C), iu, ju, n), np.zeros(ny)])
            if not feasible[len(C)]:
                rows.append(row)
                los.append(2.0)
                continue
            i = C[0]
            for j in members:
                if j not in C:  # x(δ(C)) − 2 y_ik − 2 y_jk ≥ −2
                    r = row.copy()
                    r[yv(i, k)] -= 2.0
                    r[yv(j, k)] -= 2.0
                    rows.append(r)
                    los.append(-2.0)
                    break
    return routes, rows, los


def _mip(cost, fixed, base_hi, lazy, lazy_lo, n: int, time_limit, t0: float):
    """One MIP solve (HiGHS, binary variables) over the fixed rows ``fixed = (rows, lower
    bounds)`` (the assignment rows, whose upper bounds are ``base_hi``, then the ``n`` degree
    rows) and the lazy cuts so far, in what is left of the call's time budget."""
    rows, lo_fixed = fixed
    mats = [rows] + ([sp.csr_matrix(np.array(lazy))] if lazy else [])
    A = sp.vstack(mats).tocsr()
    lo_all = np.concatenate([lo_fixed, np.array(lazy_lo)])
    hi_all = np.concatenate([base_hi, 2.0 * np.ones(n), np.full(len(lazy), np.inf)])
    opts: dict[str, object] = {"disp": False}
    if time_limit is not None:  # what is left of the call's budget
        opts["time_limit"] = max(1.0, time_limit - (time.perf_counter() - t0))
    return milp(
        cost,
        constraints=LinearConstraint(A, lo_all, hi_all),
        integrality=np.ones(len(cost)),
        bounds=Bounds(0.0, 1.0),
        options=opts,
    )


def _exact(model, c, deg, cuts, lo, hi, feasible, targets, value, rounds, time_limit, t0, max_rounds, out):
    """The mixed-integer model solved with lazy subtour cuts, warm-started with the LP's cuts."""
    n, ne, ny = model.n, model.ne, model.ny
    nv = ne + ny
    fixed = _assignment_rows(model, lo, hi)
    base, base_lo, base_hi = fixed.matrix(nv), np.array(fixed.lo), np.array(fixed.hi)
    deg_full = sp.hstack([deg, sp.csr_matrix((n, ny))]).tocsr()
    cost = np.concatenate([c, np.zeros(ny)])
    lazy: list[np.ndarray] = [np.concatenate([r, np.zeros(ny)]) for r in cuts]
    lazy_lo: list[float] = [2.0] * len(cuts)
    best = value
    for r2 in range(1, max_rounds + 1):
        _stop.check()
        rounds += 1
        fixed = (sp.vstack([base, deg_full]), np.concatenate([base_lo, 2.0 * np.ones(n)]))
        res = _mip(cost, fixed, base_hi, lazy, lazy_lo, n, time_limit, t0)
        if res.x is None:
            out(f"MIP round {r2}: {res.message}")
            break
        # solved: the relaxation's optimum; stopped early: its dual bound (never the incumbent)
        dual = getattr(res, "mip_dual_bound", None)
        bound_now = float(res.fun) if res.status == 0 else (float(dual) if dual is not None else best)
        best = max(best, bound_now)
        x = np.round(res.x[:ne]).astype(int)
        robot = np.round(res.x[ne:]).reshape(n, model.m).astype(int).argmax(axis=1)
        routes, rows, los = _subtour_cuts(model, x, robot, feasible)
        lazy.extend(rows)
        lazy_lo.extend(los)
        out(f"MIP round {r2}: {res.fun:.4f} ({res.message.strip()}), {len(rows)} new cuts")
        if res.status != 0:
            break
        if not rows:
            sol = [targets[np.array(rt)] for rt in routes]
            return Bound(float(res.fun), True, sol, len(lazy), rounds, time.perf_counter() - t0)
        if time_limit is not None and time.perf_counter() - t0 > time_limit:
            break
    return Bound(best, False, None, len(lazy), rounds, time.perf_counter() - t0)


def lower_bound(
    problem: Problem,
    *,
    exact: bool = False,
    max_rounds: int = 200,
    time_limit: float | None = 600.0,
    sparse="auto",
    verbose: bool = False,
) -> Bound:
    """A lower bound on the total of any feasible solution of a free-cycle, size-bounded problem.

    Args:
      problem: free cycles (no depots) with every robot's ``min_targets ≥ 3`` (e.g.
        :meth:`Problem.balanced`); at most ``MAX_SPARSE_TARGETS`` targets (``MAX_LP_TARGETS``
        with ``exact=True``).
      exact: solve the mixed-integer model to optimality (returns the optimum and its routes;
        small instances only). Otherwise the LP bound with cutting planes.
      max_rounds: cutting-plane / lazy-cut rounds at most; stopping early still gives a valid
        bound (``optimal`` is then ``False``).
      time_limit: seconds for the whole call (MIP rounds get what is left), ``None`` for none.
      sparse: solve the LP over nearest-neighbour edges and price the other pairs in (``True``),
        over all pairs (``False``), or ``"auto"``: sparse above 100 targets (it reaches the same LP
        optimum, faster: pcb442 26 s instead of 174 s). Stopped early, it returns the best dual
        (Lagrangian) bound.
      verbose: print one line per round.
    Raises:
      ValueError: naming the field at fault (depots, min_targets, n_targets).
    """
    targets, lo, hi = _check(problem)
    n, m = len(targets), problem.n_robots
    limit = MAX_LP_TARGETS if exact else MAX_SPARSE_TARGETS
    if n > limit:
        raise ValueError(f"n_targets: lower_bound(exact={exact}) handles up to {limit} targets, got {n}")
    t0 = time.perf_counter()
    d = problem.instance.distance_matrix()[np.ix_(targets, targets)].astype(np.float64)

    def out(msg: str) -> None:
        if verbose:
            print(f"[bound {time.perf_counter() - t0:6.1f}s] {msg}", flush=True)

    feasible = union_sizes(n, lo, hi)
    if not exact and (sparse is True or (sparse == "auto" and n > 100)):
        value, n_cuts, rounds = _sparse_lp_bound(d, feasible, time_limit, t0, max_rounds, out)
        return Bound(value, False, None, n_cuts, rounds, time.perf_counter() - t0)
    iu, ju = np.triu_indices(n, 1)
    c = d[iu, ju]
    deg = _degree_matrix(iu, ju, n)
    value, cuts, rounds = _dense_lp(c, deg, n, feasible, iu, ju, time_limit, t0, max_rounds, out)
    if not exact:
        return Bound(value, False, None, len(cuts), rounds, time.perf_counter() - t0)
    model = _Model(n, m, iu, ju)
    return _exact(
        model, c, deg, cuts, lo, hi, feasible, targets, value, rounds, time_limit, t0, max_rounds, out
    )
