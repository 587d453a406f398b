"""How an algorithm plugs in: each registered algorithm is one object with a frozen, validated
config of the numbers it reads (checked once, as it is built), its own preparation and its
phases; each Params family checks its own ranges; sine+ is one such object, not hooks."""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import jax
import numpy as np
import pytest
from jax._src.interpreters import partial_eval as pe

import sine_jax as sj
from sine_jax.algorithms import sine_plus
from sine_jax.algorithms.config import AlgorithmConfig
from sine_jax.algorithms.spec import AlgorithmSpec
from sine_jax.colony.types import Params, as_params
from sine_jax.popsearch import GAParams, SAParams
from sine_jax.solver import api

NAMES = sorted(sj.ALGORITHMS)
PROB = sj.Problem(sj.generators.uniform(24, seed=7), n_robots=3, depots=0)
RUN = dict(seed=0, n_ants=8, n_iters=12, chunk=6)  # the golden file's short run


@pytest.mark.parametrize(
    ("params", "msg"),
    [
        (Params(rho=0.0), r"rho: must be finite and lie in \(0, 1\], got 0.0"),
        (Params(Q=0.0), r"Q: must be finite and lie in \[1e-30, 1e\+30\]"),
        (Params(lam=2.0), r"lam: must lie in \[0, 1\], got 2.0"),
        (GAParams(p_cross=1.5), r"p_cross: must be finite and lie in \[0, 1\], got 1.5"),
        (SAParams(accept0=1.0), r"accept0: must be finite and lie in \(0, 1\), got 1.0"),
        (SAParams(mu=-1.0), r"mu: must be >= 0, got -1.0"),
    ],
)
def test_each_params_family_checks_its_own_ranges(params, msg):
    with pytest.raises(ValueError, match=msg):
        params.checked()


def test_valid_params_pass_unchanged():
    for p in (Params(), GAParams(), SAParams(), Params(eps=float("inf"), rho=1.0)):
        assert p.checked() is p


def test_solve_refuses_a_value_out_of_its_familys_range():
    prob = sj.Problem(sj.generators.uniform(10, seed=1), 2)
    with pytest.raises(ValueError, match=r"p_mut: must be finite and lie in \[0, 1\]"):
        sj.solve(prob, "ga", n_ants=4, n_iters=2, p_mut=2.0)


def test_a_params_class_without_ranges_is_refused():
    class Bare(NamedTuple):
        lam: float = 0.5
        mu: float = 0.0

    with pytest.raises(ValueError, match="params: Bare has no checked"):
        AlgorithmSpec(name="bare", engine=sj.ALGORITHMS["aco"].engine, params=Bare)


def test_uses_must_be_fields_of_the_family():
    with pytest.raises(ValueError, match=r"\['p_cross'\] are not fields of Params"):
        AlgorithmSpec(name="x", engine=sj.ALGORITHMS["aco"].engine, params=Params, uses=("lam", "p_cross"))


# ------------------------------------------------------------------------------ configs
@pytest.mark.parametrize("name", NAMES)
def test_each_config_rejects_an_out_of_range_value_of_each_field(name):
    """Every field of every algorithm's config has a range (-1 lies outside each): building
    the config is a ValueError naming the field and the value."""
    cls = sj.ALGORITHMS[name].config
    assert issubclass(cls, AlgorithmConfig) and cls.algorithm == name and cls._fields
    for f in cls._fields:
        with pytest.raises(ValueError, match=rf"^{f}: must .*got -1\.0$"):
            cls(**{f: -1.0})
        with pytest.raises(ValueError, match=rf"^{f}: must be one number, got \[0\.5, 0\.5\]"):
            cls(**{f: [0.5, 0.5]})


@pytest.mark.parametrize("name", NAMES)
def test_each_config_refuses_a_field_it_does_not_read(name):
    spec = sj.ALGORITHMS[name]
    unread = [*sorted(set(spec.params._fields) - set(spec.config._fields)), "nope"]
    for k in unread:
        with pytest.raises(ValueError, match=rf"unknown parameter '{k}' for '{re_name(name)}'"):
            spec.config.from_kwargs({k: 0.5})
        with pytest.raises(TypeError):
            spec.config(**{k: 0.5})  # the dataclass itself has no such field


def re_name(name: str) -> str:
    return name.replace("+", r"\+")


def test_solve_refuses_an_option_the_algorithm_does_not_read_before_any_work(monkeypatch):
    monkeypatch.setattr(api, "_prepared_for", lambda *a: pytest.fail("prepared before the check"))
    with pytest.raises(ValueError, match=r"unknown parameter 'kappa' for 'acs'"):
        sj.solve(PROB, "acs", n_ants=8, n_iters=2, kappa=1.0)  # ACS has no backbone deposit
    with pytest.raises(ValueError, match=r"unknown parameter 'q0' for 'sine'"):
        sj.solve_batch(PROB, "sine", n_ants=8, n_iters=2, q0=[0.1, 0.2])  # no greedy choice


@pytest.mark.parametrize("name", NAMES)
def test_configs_are_frozen_hashable_and_build_the_flat_pytree(name):
    spec = sj.ALGORITHMS[name]
    a, b = spec.config(lam=0.25), spec.config(lam=0.25)
    assert a == b and hash(a) == hash(b) and {a: 1}[b] == 1
    assert a != spec.config(lam=0.75) and a.replace(lam=0.75) == spec.config(lam=0.75)
    with pytest.raises(dataclasses.FrozenInstanceError):
        a.lam = 0.5  # type: ignore[misc]
    p = a.params()
    assert type(p) is spec.params and p.lam == 0.25
    # the defaults are the algorithm's; the fields it does not read keep the values it fixes
    assert p == spec.params(**{**spec.defaults, "lam": 0.25})
    assert all(isinstance(getattr(a, f), float) for f in a._fields)


def _first_phase(spec: AlgorithmSpec):
    """``(run, p)``: the algorithm's first phase (init + one chunk of 12 iterations) on
    :data:`PROB` as a function of the Params leaves, and its default Params."""
    opt = spec.parse_options({})
    eng = spec.engine_for(opt)
    prep = spec.prepare(PROB, 8, spec.default_partition(PROB, [0.5]), "auto", seed=0, chunk=6)
    drv = api.driver(eng)
    p = as_params(spec.config().params())
    tree = jax.tree.structure(p)

    def run(*xs):
        pp = jax.tree.unflatten(tree, xs)
        s = drv.init_state(jax.random.key(0), prep.arrays, pp, prep.cfg, eng)
        return drv.run_chunk(s, prep.arrays, pp, np.int32(12), prep.cfg, eng)

    return run, p


@pytest.mark.parametrize("name", NAMES)
def test_each_config_lists_the_fields_its_programs_read(name):
    """A config's fields are the Params inputs left in the first phase's jaxpr after
    dead-code elimination, plus μ (it scores the answer on the host). ``q0`` reaches every
    colony's construction through a ``custom_vmap`` (opaque to the elimination); where it is
    no field, the compiled program's answer does not depend on it."""
    spec = sj.ALGORITHMS[name]
    run, p = _first_phase(spec)
    jaxpr = jax.make_jaxpr(run)(*p).jaxpr
    _, keep = pe.dce_jaxpr(jaxpr, [True] * len(jaxpr.outvars))
    read = {f for f, k in zip(p._fields, keep) if k} | {"mu"}
    if "q0" in read and "q0" not in spec.config._fields:
        go = jax.jit(run)
        (sa, ha), (sb, hb) = go(*p), go(*p._replace(q0=np.float32(0.9)))
        a, b = jax.tree.leaves((sa._replace(key=None), ha)), jax.tree.leaves((sb._replace(key=None), hb))
        assert len(a) > 3 and all(np.array_equal(x, y) for x, y in zip(a, b))
        read.discard("q0")
    assert set(spec.config._fields) == read


# ------------------------------------------------------------------------------ the API boundary
@pytest.mark.parametrize("name", ["acs", "sine", "ga"])
def test_a_config_gives_the_runs_of_the_keywords(name):
    spec = sj.ALGORITHMS[name]
    kw = {"acs": {"rho": 0.3, "q0": 0.5}, "sine": {"kappa": 2.0}, "ga": {"p_mut": 0.4}}[name]
    cfg = spec.config(lam=0.5, **kw)
    a = sj.solve(PROB, name, **RUN, lam=0.5, **kw)
    b = sj.solve(PROB, name, **RUN, config=cfg)
    c = sj.solve(PROB, name, **RUN, config=spec.config(lam=0.5), **kw)  # keywords change a config
    for r in (b, c):
        assert [list(x) for x in r.routes] == [list(x) for x in a.routes]
        assert r.objective == a.objective and r.params == a.params
    with pytest.raises(ValueError, match=r"config: a SaConfig, not"):
        sj.solve(PROB, name, **RUN, config=sj.ALGORITHMS["sa"].config())


def test_each_distinct_config_is_checked_once(monkeypatch):
    """A batch of seeds × λ × a gridded field validates each distinct parameter combination
    once (the configs are built once, at the API boundary; the device pytrees are not
    checked again), and a given config not at all."""
    calls = []
    real = Params.checked

    def counted(self):
        calls.append((float(self.lam), float(self.kappa)))
        return real(self)

    monkeypatch.setattr(Params, "checked", counted)
    runs = sj.solve_batch(PROB, "sine", seeds=[0, 1], lams=[0.0, 1.0], kappa=[0.5, 2.0], n_ants=8, n_iters=2)
    assert len(runs) == 8
    assert sorted(calls) == [(0.0, 0.5), (0.0, 2.0), (1.0, 0.5), (1.0, 2.0)]
    cfg = sj.ALGORITHMS["sine"].config(lam=0.3)
    calls.clear()
    sj.solve(PROB, "sine", n_ants=8, n_iters=2, config=cfg)
    assert calls == []
    sj.solve_batch(PROB, "sine", n_ants=8, n_iters=2, config=cfg, kappa=[0.5, 2.0])  # a config swept
    assert calls == [(0.3, 0.5), (0.3, 2.0)]
    calls.clear()
    api.check_settings("sine", 8, lam=[0.1, 0.2])
    assert calls == [(0.1, 1.0), (0.2, 1.0)]


# ------------------------------------------------------------------------------ algorithm objects
def test_sine_plus_is_one_algorithm_object():
    """sine+'s options, preparation, engine spec and later phases come from one object (a
    subclass of AlgorithmSpec); no other algorithm has options or later phases."""
    spec = sj.ALGORITHMS["sine+"]
    assert isinstance(spec, sine_plus.PlusAlgorithm)
    assert spec.options is sine_plus.PlusOptions
    others = [s for n, s in sj.ALGORITHMS.items() if n != "sine+"]
    assert all(type(s) is AlgorithmSpec and s.options is None for s in others)
    opt = spec.parse_options({"ils_steps": 3, "n_ls": 2})
    assert opt == sine_plus.PlusOptions(ils_steps=3, n_ls=2)
    assert spec.engine_for(opt).improve == sine_plus.PlusImprove(2, opt.ls_moves)
    assert spec.parse_options({}, local_search={"ants": 3, "moves": 9})[:2] == (3, 9)
    with pytest.raises(ValueError, match=r"nope: unknown sine\+ option"):
        spec.parse_options({"nope": 1})


def test_prepare_is_the_algorithms_own():
    """``prepare(problem)`` on the algorithm objects: sine+'s adds the ILS's arrays; a plain
    colony's has none, and refuses sine+'s preparation nowhere but where it cannot run it."""
    plus, aco = sj.ALGORITHMS["sine+"], sj.ALGORITHMS["aco"]
    p = plus.prepare(PROB, 8, "kmeans", "auto", seed=0, chunk=6)
    q = aco.prepare(PROB, 8, "angle", "auto", seed=0, chunk=6)
    assert p.arrays.ls is not None and q.arrays.ls is None
    assert plus.prepare(PROB, 8, "kmeans", "auto", seed=0, chunk=6, prepared=p) is p
    with pytest.raises(ValueError, match=r"prepared: 'sine\+' needs its own preparation"):
        plus.prepare(PROB, 8, "kmeans", "auto", seed=0, chunk=6, prepared=q)
    assert aco.phases(q, None, None, None, None) == [] and aco.colony_share(PROB, None) == 1.0
