"""JAX's persistent compilation cache: on by default under $SINE_JAX_CACHE/jax, off with
SINE_JAX_NO_CACHE, and a second process solving the same shapes compiles nothing new."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RUN = (
    "import sine_jax as sj; "
    "p = sj.Problem(sj.generators.uniform(14, seed=2), 2, depots=0); "
    "r = sj.solve(p, 'sine', n_ants=6, n_iters=4, chunk=2); "
    "print(sj.CACHE_DIR)"
)


def _run(env_extra: dict) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "JAX_COMPILATION_CACHE_DIR"}
    # Every program is written, however fast it compiled (a threshold would make the set of
    # entries depend on the machine's load).
    env["JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS"] = "0"
    env.update(env_extra)
    cmd = [sys.executable, "-c", RUN]
    return subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)


def _entries(d: Path) -> set[str]:
    return {p.name for p in d.iterdir() if p.is_file()} if d.exists() else set()


def test_second_process_reuses_the_cache(tmp_path):
    """The first process writes compiled programs into SINE_JAX_CACHE; a second one with the
    same shapes finds them all (no new entry is written)."""
    cache = tmp_path / "cache" / "jax"
    p1 = _run({"SINE_JAX_CACHE": str(tmp_path / "cache")})
    assert p1.returncode == 0, p1.stderr
    assert p1.stdout.strip() == str(cache)
    first = _entries(cache)
    assert first, "nothing was cached"
    p2 = _run({"SINE_JAX_CACHE": str(tmp_path / "cache")})
    assert p2.returncode == 0, p2.stderr
    assert _entries(cache) == first


def test_cache_can_be_switched_off(tmp_path):
    """SINE_JAX_NO_CACHE=1: no cache folder is configured."""
    p = _run({"SINE_JAX_NO_CACHE": "1", "SINE_JAX_CACHE": str(tmp_path / "c")})
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "None" and not (tmp_path / "c" / "jax").exists()


TRACE = """
import json, jax
from jax import monitoring
traced = []
def listen(ev, d, **kw):
    if ev.endswith("jaxpr_trace_duration"):
        traced.append(str(kw.get("fun_name", "")))
monitoring.register_event_duration_secs_listener(listen)
import sine_jax as sj
p = sj.Problem(sj.generators.uniform(14, seed=2), 2, depots=0)
r = sj.solve(p, 'sine+', n_ants=4, n_iters=2, ils_steps=3, lam=0.0)
print(json.dumps({"traced": traced, "routes": [x.tolist() for x in r.routes], "J": r.objective}))
"""


def _traced(env_extra: dict) -> dict:
    import json

    env = {k: v for k, v in os.environ.items() if k != "JAX_COMPILATION_CACHE_DIR"}
    env.update(env_extra)
    p = subprocess.run(
        [sys.executable, "-c", TRACE], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300
    )
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout.strip().splitlines()[-1])


def test_exported_ils_skips_tracing_in_a_second_process(tmp_path):
    """sine+'s ILS program is traced once and kept (jax.export) under the cache folder; a
    second process loads it instead of tracing, and gets exactly the routes of a run with
    every cache off."""
    env = {"SINE_JAX_CACHE": str(tmp_path / "cache")}
    first = _traced(env)
    assert "_ils_b" in first["traced"]
    assert list((tmp_path / "cache" / "exported").glob("ils_chunk-*.bin"))
    second = _traced(env)
    assert "_ils_b" not in second["traced"] and "_chunk_batch" in second["traced"]
    off = _traced({"SINE_JAX_NO_CACHE": "1"})
    assert "_ils_b" in off["traced"]
    assert second["routes"] == first["routes"] == off["routes"] and second["J"] == off["J"]
