"""Fault injection for ``python -m experiments run``: a tiny study resumed again and again while
its runner subprocess is SIGKILLed at random points (during start-up, the resume scan, a
solve, or right after / during a write), plus one resume on a "full disk" (RLIMIT_FSIZE: the
kernel writes up to the limit, then fails with EFBIG, as ENOSPC would) and corrupt lines
appended to the results file. After every step nothing already on disk has changed (the old
file, up to its last newline, is a prefix of the new one) and no key has two valid records;
after a final uninterrupted resume the file holds exactly one valid record per planned run.

The random points come from ``SINE_JAX_FAULT_SEED`` when set, a fresh seed otherwise (printed
in every assertion message). The default variant kills 8 runs (~30-40 s on 2 shared cores);
``-m slow`` adds the 20-kill one.
"""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from experiments import config as C

ROOT = Path(__file__).resolve().parent.parent


CONFIG = """
study = "faults"
kind = "tables"
instances = {instances}
robots = [2, 3]
algorithms = ["sine", "aco"]
lams = [0.5]

[budget.smoke]
n_ants = 2
n_iters = 2
seeds = 2
"""
#: Appended half-way; each one must be skipped (with a warning) and kept, never counted.
CORRUPT = [b"[1,2]", b'"x"', b"3", b'{"key": "torn', b"\xff\xfe not json"]
#: A resume under a file-size limit: ``python -c _LIMITED LIMIT run ...``.
_LIMITED = (
    "import resource, runpy, sys; lim = int(sys.argv.pop(1)); "
    "resource.setrlimit(resource.RLIMIT_FSIZE, (lim, lim)); sys.argv[0] = 'experiments'; "
    "runpy.run_module('experiments', run_name='__main__', alter_sys=True)"
)


def _write_config(path: Path, n_instances: int) -> Path:
    path.write_text(CONFIG.format(instances=json.dumps([f"uniform-6-s{i}" for i in range(n_instances)])))
    return path


def _planned(cfg: Path) -> set:
    from sine_jax import algorithms as A

    batches, _ = C.expand(C.load(cfg, "smoke"), A.ALGORITHMS)
    return {r[0] for b in batches for r in b.runs}


def _env(tmp: Path) -> dict:
    # A persistent compilation cache (filled by the warm-up run) keeps each resume at ~2-3 s.
    return {
        **os.environ,
        "PYTHONPATH": str(ROOT),
        "JAX_PLATFORMS": "cpu",
        "JAX_COMPILATION_CACHE_DIR": str(tmp / "jax-cache"),
        "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS": "0",
        "JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES": "0",
    }


def _args(cfg: Path, out: Path) -> list:
    return ["run", str(cfg), "--budget", "smoke", "--out", str(out), "--no-progress"]


def _classify(data: bytes, planned: set, where: str) -> dict:
    """Check the complete lines of a results file: each is a valid record of a planned key
    (no key twice) or one of the injected corrupt lines. Returns {key: count}."""
    keys: dict = {}
    for i, line in enumerate(data.split(b"\n")[:-1]):  # after the last newline: a torn tail
        try:
            rec = json.loads(line)
        except ValueError:
            rec = None
        if isinstance(rec, dict) and isinstance(rec.get("key"), str):
            assert rec["key"] in planned, f"{where}: line {i + 1}: unplanned key {rec['key']}"
            keys[rec["key"]] = keys.get(rec["key"], 0) + 1
        else:
            assert line in CORRUPT, f"{where}: line {i + 1} is neither a record nor injected: {line[:80]!r}"
    dup = [k for k, n in keys.items() if n > 1]
    assert not dup, f"{where}: duplicated keys {dup}"
    return keys


def _wait(proc, until) -> None:
    while proc.poll() is None and not until():
        time.sleep(0.002)


@pytest.mark.parametrize(
    "n_runs", [pytest.param(8, id="8-kills"), pytest.param(20, id="20-kills", marks=pytest.mark.slow)]
)
def test_kill9_full_disk_corrupt_lines(tmp_path, n_runs):
    """SIGKILL at random points of ``n_runs`` resumes, one full-disk resume, corrupt lines:
    nothing on disk is ever lost or rewritten, and the final resume leaves exactly one valid
    record per planned run."""
    seed = int(os.environ.get("SINE_JAX_FAULT_SEED", random.randrange(2**31)))
    rng = random.Random(seed)
    env = _env(tmp_path)
    # Warm-up: every compiled shape of the study (2 team sizes × 2 algorithms) into the cache.
    warm = _write_config(tmp_path / "warm.toml", 1)
    w = subprocess.run(
        [sys.executable, "-m", "experiments", *_args(warm, tmp_path / "warm")],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert w.returncode == 0, w.stderr
    cfg = _write_config(tmp_path / "faults.toml", 6)  # 6 instances × 2 teams × 2 algorithms × 2 seeds
    planned = _planned(cfg)
    assert len(planned) == 48
    out = tmp_path / "out"
    res = out / "results.jsonl"
    corrupt_at, full_at = n_runs // 2, n_runs // 2 + 1
    log = []
    for i in range(n_runs + 1):
        where = f"seed {seed}, step {i} ({log})"
        if i == corrupt_at:  # corrupt lines and a torn tail, as another writer / a bad disk might leave
            # Every kill so far may have come before the first write (a slow start-up): then the
            # out directory does not exist yet, and the corrupt lines start the file.
            out.mkdir(parents=True, exist_ok=True)
            with open(res, "ab") as f:
                f.write(b"\n".join(CORRUPT) + b"\n" + b'{"key": "half a record", "rou')
        before = res.read_bytes() if res.is_file() else b""
        keep = before[: before.rfind(b"\n") + 1]
        if i == full_at:
            n_done = len(_classify(before, planned, where))
            assert n_done < len(planned), f"{where}: nothing left to do before the full-disk step"
            limit = len(before) + 1500  # less than one batch of records (2 × ~1.5 kB)
            p = subprocess.run(
                [sys.executable, "-c", _LIMITED, str(limit), *_args(cfg, out)],
                cwd=ROOT,
                env=env,
                capture_output=True,
                text=True,
                timeout=300,
            )
            errors = [x for x in p.stderr.splitlines() if x.startswith("error:")]
            assert p.returncode == 3, f"{where}: {p.stderr}"
            assert len(errors) == 1 and "File too large" in errors[0], f"{where}: {p.stderr}"
            assert "Traceback" not in p.stderr, f"{where}: {p.stderr}"
            after = res.read_bytes()
            assert after.startswith(keep) and after.endswith(b"\n"), f"{where}: full disk tore the file"
            log.append("full")
        elif i < n_runs:
            proc = subprocess.Popen(
                [sys.executable, "-m", "experiments", *_args(cfg, out)],
                cwd=ROOT,
                env=env,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
            size0 = len(before)
            if rng.random() < 0.5:  # anywhere: start-up, imports, repair + resume scan, a solve
                t_kill = time.monotonic() + rng.uniform(0.0, 3.0)
                _wait(proc, lambda t=t_kill: time.monotonic() > t)
                how = "t"
            else:  # after this run's k-th write: while it solves / clears caches / writes again
                k = rng.choice([1, 2])
                grown = [size0]

                def written(k=k, grown=grown):
                    s = res.stat().st_size if res.is_file() else 0
                    if s > grown[-1]:
                        grown.append(s)
                    elif s < grown[-1]:  # the repair of a torn tail
                        grown[-1] = s
                    return len(grown) > k

                _wait(proc, written)
                time.sleep(rng.uniform(0.0, 0.4))
                how = f"w{k}"
            killed = proc.poll() is None
            if killed:
                proc.send_signal(signal.SIGKILL)
            rc = proc.wait(timeout=60)
            assert killed or rc == 0, f"{where}: an unkilled resume exited {rc}"
            assert proc.returncode == (-signal.SIGKILL if killed else 0)
            after = res.read_bytes() if res.is_file() else b""
            new = after.count(b"\n") - keep.count(b"\n")
            log.append(f"{how}{'k' if killed else 'x'}+{new}")
        else:  # the final, uninterrupted resume
            p = subprocess.run(
                [sys.executable, "-m", "experiments", *_args(cfg, out)],
                cwd=ROOT,
                env=env,
                capture_output=True,
                text=True,
                timeout=300,
            )
            assert p.returncode == 0, f"{where}: {p.stderr}"
            assert "(complete)" in p.stderr and "Traceback" not in p.stderr, p.stderr
            for n, line in enumerate(res.read_bytes().split(b"\n")):
                if line in CORRUPT:
                    assert f"{res}: line {n + 1}:" in p.stderr, f"{where}: no warning for line {n + 1}"
            after = res.read_bytes()
        assert after.startswith(keep), f"{where}: bytes already on disk changed"
        keys = _classify(after, planned, where)
    # with -s: t / w<k> = killed at a random time / after its k-th write; k killed, x exited; +lines
    print(f"seed {seed}: {log}")
    assert after.endswith(b"\n")
    assert set(keys) == planned and all(n == 1 for n in keys.values()), f"seed {seed}: {log}"
    assert sum("k+" in x for x in log) >= n_runs // 2, f"seed {seed}: too few kills landed: {log}"
    man = json.loads((out / "manifest.json").read_text())
    assert man["done_runs"] == man["planned_runs"] == 48
