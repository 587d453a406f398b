"""The disk caches (sine_jax._cache): nothing before sine_jax.configure, then JAX's compiled
programs, the priors and sine+'s traced ILS program under one folder — shared by processes that
start at once, checksummed (a corrupt entry is recomputed with one warning), size-capped,
and harmless on a full disk."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from sine_jax import _cache

ROOT = Path(__file__).resolve().parents[1]

#: A child that configures the caches and solves: sine+ on 120 targets (its Christofides tours
#: are cached), with a tiny budget (what it compiles is the cost: ~11 s cold on 2 cores).
SOLVE = """
import json, sine_jax as sj
conf = sj.configure()
p = sj.Problem(sj.generators.uniform(121, seed=2), 3, depots=0)
r = sj.solve(p, n_ants=4, n_iters=2, ils_steps=2)
print(json.dumps({"cache": str(conf.cache), "routes": [x.tolist() for x in r.routes], "J": r.objective}))
"""


@pytest.fixture(scope="module")
def reference() -> dict:
    """SOLVE's result, solved here (whatever this process's cache holds: results do not
    depend on it)."""
    import sine_jax as sj

    p = sj.Problem(sj.generators.uniform(121, seed=2), 3, depots=0)
    r = sj.solve(p, n_ants=4, n_iters=2, ils_steps=2)
    return {"routes": [x.tolist() for x in r.routes], "J": r.objective}


def _same(result: dict, reference: dict) -> bool:
    return result["routes"] == reference["routes"] and result["J"] == reference["J"]


def _env(cache: Path | None = None, **extra) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("JAX_COMPILATION_CACHE_DIR", "SINE_JAX_NO_CACHE")}
    env.update(JAX_PLATFORMS="cpu", PYTHONPATH=str(ROOT))
    # Every program is written, however fast it compiled (a threshold would make the set of
    # entries depend on the machine's load).
    env["JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS"] = "0"
    if cache is not None:
        env["SINE_JAX_CACHE"] = str(cache)
    env.update(extra)
    return env


def _run(code: str, env: dict, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", code, *args], cwd=ROOT, env=env, capture_output=True, text=True, timeout=600
    )


def _result(p: subprocess.CompletedProcess) -> dict:
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout.strip().splitlines()[-1])


def _entries(folder: Path) -> set[str]:
    return {p.name for p in folder.iterdir() if p.is_file()} if folder.exists() else set()


def test_import_changes_nothing_outside_the_package(tmp_path):
    """``import sine_jax`` leaves XLA_FLAGS as it was, creates nothing under ~/.cache and does
    not import JAX; sine_jax.configure() is what sets them up."""
    code = (
        "import os, sys, sine_jax; print(os.environ.get('XLA_FLAGS'), 'jax' in sys.modules); "
        "sine_jax.solve; print('jax' in sys.modules)"
    )
    for flags in (None, "--xla_force_host_platform_device_count=2"):
        env = _env(HOME=str(tmp_path))
        env.pop("SINE_JAX_CACHE", None)
        env.pop("XLA_FLAGS", None)
        if flags:
            env["XLA_FLAGS"] = flags
        p = _run(code, env)
        assert p.returncode == 0, p.stderr
        assert p.stdout.split() == [str(flags), "False", "True"]
        assert not (tmp_path / ".cache").exists()
    p = _run("import os, sine_jax as sj; c = sj.configure(); print(c.cache, c.cpu_kernels)", env)
    assert p.stdout.split() == [str(tmp_path / ".cache" / "sine_jax"), "True"], p.stderr


def test_second_process_reuses_the_cache(tmp_path):
    """The first process writes compiled programs, priors and the traced ILS into the folder;
    a second one with the same shapes finds them all (no new entry), with the same result."""
    first = _result(_run(SOLVE, _env(tmp_path / "c")))
    assert first["cache"] == str(tmp_path / "c")
    entries = {d: _entries(tmp_path / "c" / d) for d in ("jax", "priors", "exported")}
    assert all(entries.values()), entries
    second = _result(_run(SOLVE, _env(tmp_path / "c")))
    assert {d: _entries(tmp_path / "c" / d) for d in entries} == entries
    assert second == first


def test_cache_can_be_switched_off(tmp_path):
    """SINE_JAX_NO_CACHE=1: configure() turns nothing on and nothing is written."""
    p = _result(_run(SOLVE, _env(tmp_path / "c", SINE_JAX_NO_CACHE="1")))
    assert p["cache"] == "None" and not (tmp_path / "c").exists()


TRACE = """
import json, jax
from jax import monitoring
traced = []
def listen(ev, d, **kw):
    if ev.endswith("jaxpr_trace_duration"):
        traced.append(str(kw.get("fun_name", "")))
monitoring.register_event_duration_secs_listener(listen)
import sine_jax as sj
sj.configure()
p = sj.Problem(sj.generators.uniform(14, seed=2), 2, depots=0)
r = sj.solve(p, 'sine+', n_ants=4, n_iters=2, ils_steps=3, lam=0.0)
print(json.dumps({"traced": traced, "routes": [x.tolist() for x in r.routes], "J": r.objective}))
"""


def test_exported_ils_skips_tracing_in_a_second_process(tmp_path):
    """sine+'s ILS program is traced once and kept (jax.export) under the cache folder; a
    second process loads it instead of tracing, and gets exactly the routes of a run with
    every cache off. An entry of another package source is removed on first use."""
    stale = tmp_path / "cache" / "exported" / "ils_chunk-0123456789abcdef-00.bin"
    stale.parent.mkdir(parents=True)
    stale.write_bytes(b"an older version's program")
    first = _result(_run(TRACE, _env(tmp_path / "cache")))
    assert "_ils_b" in first["traced"] and not stale.exists()
    assert list((tmp_path / "cache" / "exported").glob("ils_chunk-*.bin"))
    second = _result(_run(TRACE, _env(tmp_path / "cache")))
    assert "_ils_b" not in second["traced"] and "_chunk_batch" in second["traced"]
    off = _result(_run(TRACE, _env(tmp_path / "cache", SINE_JAX_NO_CACHE="1")))
    assert "_ils_b" in off["traced"]
    assert second["routes"] == first["routes"] == off["routes"] and second["J"] == off["J"]


def _corrupt(path: Path) -> None:
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))


@pytest.mark.parametrize(
    "n_procs", [pytest.param(3, id="3-at-once"), pytest.param(8, id="8-at-once", marks=pytest.mark.slow)]
)
def test_processes_at_once_then_a_corrupt_entry_of_each_cache(tmp_path, reference, n_procs):
    """Processes started at once on one empty cache folder (3; 8 with ``-m slow``, ~2 min on 2
    cores: each compiles everything) all finish with the reference result and leave only whole
    entries (no temporary file). Then one entry of each cache is corrupted: one more process
    gets the same result, with exactly one warning per cache, and the entries are whole again."""
    cache = tmp_path / "c"
    env = _env(cache)
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", SOLVE],
            cwd=ROOT,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for _ in range(n_procs)
    ]
    outs = []
    for p in procs:
        so, se = p.communicate(timeout=900)
        outs.append(_result(subprocess.CompletedProcess(p.args, p.returncode, so, se)))
    assert all(_same(o, reference) for o in outs)
    assert not list(cache.rglob("*.tmp"))
    picked = {
        "jax": max((cache / "jax").glob("*.bin"), key=lambda f: f.stat().st_size),
        "priors": next((cache / "priors").glob("christofides-*.bin")),
        "exported": next((cache / "exported").glob("ils_chunk-*.bin")),
    }
    for f in picked.values():
        _corrupt(f)
    p = _run(SOLVE, env)
    assert _same(_result(p), reference)
    warned = [line for line in p.stderr.splitlines() if "is truncated or corrupt" in line]
    assert len(warned) == 3, p.stderr
    for name, f in picked.items():
        assert sum(str(f) in line for line in warned) == 1, (name, warned)
        assert f.read_bytes()[: len(_cache.MAGIC)] == _cache.MAGIC  # rewritten whole
    again = _run(SOLVE, env)  # read back without a warning
    assert _same(_result(again), reference) and "is truncated or corrupt" not in again.stderr


#: A child under a file-size limit (RLIMIT_FSIZE: writes past it fail with EFBIG, as ENOSPC
#: would on a full disk): argv[1] bytes.
LIMITED = "import resource, sys; n = int(sys.argv[1]); resource.setrlimit(resource.RLIMIT_FSIZE, (n, n))\n"


def test_full_disk_under_the_cache(tmp_path, reference):
    """Every cache write past 4 kB failing (a full disk) costs one warning per cache folder and
    nothing else: the reference result, and no larger entry or temporary file left behind."""
    p = _run(LIMITED + SOLVE, _env(tmp_path / "c"), "4096")
    assert p.returncode == 0 and "Traceback" not in p.stderr, p.stderr
    assert _same(_result(p), reference)
    warned = [line for line in p.stderr.splitlines() if "cannot write to" in line]
    assert 1 <= len(warned) <= 3 and len(set(warned)) == len(warned), p.stderr
    assert not [f for f in (tmp_path / "c").rglob("*") if f.is_file() and f.stat().st_size > 4096]
    assert not list((tmp_path / "c").rglob("*.tmp"))


# ------------------------------------------------------------------------------ in process
@pytest.fixture
def store_root(tmp_path):
    """The caches pointed at an empty folder for the test (then back to the suite's)."""
    before = (_cache.root(), _cache._STATE.max_bytes)
    _cache._STATE.root = tmp_path / "c"
    yield tmp_path / "c"
    _cache._STATE.root, _cache._STATE.max_bytes = before


def test_entries_are_checksummed(store_root):
    """A truncated or altered entry is a miss, removed with a warning; a whole one reads back."""
    s = _cache.PRIORS
    s.put("k", b"payload" * 100)
    assert s.get("k") == b"payload" * 100
    path = s.path("k")
    for damage in (lambda b: b[:-1], lambda b: b[:3], lambda b: b[:40] + b"X" + b[41:]):
        s.put("k", b"payload" * 100)
        path.write_bytes(damage(path.read_bytes()))
        with pytest.warns(_cache.CacheWarning, match="truncated or corrupt"):
            assert s.get("k") is None
        assert not path.exists()


def test_priors_archive_recomputed_when_not_an_archive(store_root):
    """A whole entry that is no .npz (another writer's bytes) is recomputed, with a warning."""
    _cache.PRIORS.put("mst-x-y", b"not an archive")
    with pytest.warns(_cache.CacheWarning, match="not a numpy archive"):
        got = _cache.arrays("mst-x-y", lambda: {"edges": np.arange(4)})
    assert got["edges"].tolist() == [0, 1, 2, 3]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert _cache.arrays("mst-x-y", lambda: pytest.fail("recomputed"))["edges"].tolist() == [0, 1, 2, 3]


def test_size_cap_prunes_the_least_recently_used(store_root):
    """Past the cap the least recently used entries go (a read counts as a use), down to
    PRUNE_TO of the cap, across the three folders."""
    _cache._STATE.max_bytes = 13_000
    for i, store in enumerate((_cache.JAX, _cache.PRIORS, _cache.EXPORTED, _cache.PRIORS)):
        store.put(f"e{i}", bytes(3000))
        t = 1_000_000 + i
        os.utime(store.path(f"e{i}"), (t, t))
    _cache.PRIORS.get("e1")  # used just now: kept
    _cache.JAX.put("e4", bytes(3000))  # 5 × 3 036 bytes > 13 000: the oldest go, down to 11 700
    left = sorted(p.name for p in store_root.rglob("*.bin"))
    assert left == ["e1.bin", "e3.bin", "e4.bin"]


@pytest.mark.parametrize(
    ("text", "size"),
    [("2G", 2 * 2**30), ("500M", 500 * 2**20), ("1.5GiB", 3 * 2**29), ("64k", 65536), ("123", 123), (0, 0)],
)
def test_parse_size(text, size):
    assert _cache.parse_size(text) == size


@pytest.mark.parametrize("text", ["", "lots", "-1", "2X", "1e9"])
def test_parse_size_refuses(text):
    with pytest.raises(ValueError, match="SINE_JAX_CACHE_MAX: expected a size"):
        _cache.parse_size(text)


def test_a_second_solve_in_a_process_reuses_the_compiled_ils(monkeypatch):
    """sine+'s ILS program is loaded (deserialized from the disk cache, or traced) once per
    shape and settings in a process: a second solve of the same shapes reuses the compiled
    program, with the result of a solve that kept nothing (``MEMORY_MAX = 0``)."""
    from jax import export

    import sine_jax as sj
    from sine_jax import _exported

    p = sj.Problem(sj.generators.uniform(14, seed=2), 2, depots=0)
    kw = dict(n_ants=4, n_iters=2, ils_steps=3, lam=0.0)

    def run():
        r = sj.solve(p, "sine+", **kw)
        return [x.tolist() for x in r.routes], r.objective

    run()  # the program on disk now, where the caches are on
    calls: list[str] = []
    load, deserialize = _exported._load_or_compile, export.deserialize
    monkeypatch.setattr(_exported, "_load_or_compile", lambda *a: calls.append("load") or load(*a))
    monkeypatch.setattr(export, "deserialize", lambda *a: calls.append("deserialize") or deserialize(*a))
    _exported.clear()
    first, second = run(), run()
    on_disk = _cache.EXPORTED.folder is not None
    assert calls == (["load", "deserialize"] if on_disk else ["load"])
    monkeypatch.setattr(_exported, "MEMORY_MAX", 0)  # keep nothing: every solve loads
    _exported.clear()
    calls.clear()
    off = [run(), run()]
    assert calls.count("load") == 2
    assert first == second == off[0] == off[1]
