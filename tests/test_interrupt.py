"""Stopping on signals (sine_jax._stop) wherever a run is: preparation, compilation, search,
writing — and the checks that fail a command before any of it.

The random moments come from ``SINE_JAX_FAULT_SEED`` when set, a fresh seed otherwise (printed
in every assertion message).
"""

from __future__ import annotations

import json
import os
import random
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import sine_jax as sj
from sine_jax import _stop

ROOT = Path(__file__).resolve().parent.parent
DATA = Path(os.environ.get("SINE_JAX_DATA", ROOT.parent / "shared" / "tsplib"))
NO_SOLUTION = "before a solution was found; nothing written"


def _env(cache: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("JAX_COMPILATION_CACHE_DIR", "SINE_JAX_NO_CACHE")}
    env.update(JAX_PLATFORMS="cpu", MPLBACKEND="Agg", SINE_JAX_CACHE=str(cache), SINE_JAX_DATA=str(DATA))
    env.pop("PYTHONPATH", None)
    return env


class _Child:
    """``python -m sine_jax.cli ARGS`` with its output read as it comes (``lines``: each with
    the second it arrived, from the start)."""

    def __init__(self, args: list[str], cache: Path) -> None:
        self.t0 = time.monotonic()
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "sine_jax.cli", *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            cwd=ROOT,
            env=_env(cache),
            # a shell's background job ignores SIGINT; the child must not inherit that
            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
        )
        self.out: list[tuple[float, str]] = []
        self.err: list[tuple[float, str]] = []
        self._readers = [
            threading.Thread(target=self._read, args=(s, lines), daemon=True)
            for s, lines in ((self.proc.stdout, self.out), (self.proc.stderr, self.err))
        ]
        for r in self._readers:
            r.start()

    def _read(self, stream, lines) -> None:
        buf = b""
        while chunk := stream.read1(4096):
            buf += chunk
            *done, buf = re.split(rb"[\r\n]", buf)
            lines.extend((time.monotonic() - self.t0, x.decode(errors="replace")) for x in done if x.strip())

    def when(self, pattern: str, timeout: float = 300) -> float:
        """The second the first stdout or stderr line matching ``pattern`` arrived."""
        rx = re.compile(pattern)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for t, line in self.out + self.err:
                if rx.search(line):
                    return t
            if self.proc.poll() is not None and not any(r.is_alive() for r in self._readers):
                break
            time.sleep(0.01)
        raise AssertionError(f"no line matching {pattern!r}: {self.text()}")

    def sleep_until(self, t: float) -> None:
        time.sleep(max(0.0, t - (time.monotonic() - self.t0)))

    def wait(self, timeout: float = 120) -> int:
        rc = self.proc.wait(timeout=timeout)
        for r in self._readers:
            r.join(timeout=5)
        return rc

    def text(self) -> str:
        return "\n".join(x for _, x in self.out) + "\n--- stderr\n" + "\n".join(x for _, x in self.err)


#: 20 s: a cold run on the loaded 2-core CI machine has spent up to ~14.5 s preparing and compiling
#: before its first solution, which left no search stage at a 14-s limit
SOLVE = ["solve", "uniform-600", "--robots", "3", "--iters", "100000", "--time-limit", "20"]


def _check_record(path: Path) -> dict:
    rec = json.loads(path.read_text())
    prob = sj.Problem(sj.resolve_instance("uniform-600"), 3)
    assert np.isclose(sj.evaluate(prob, rec["routes"], lam=rec["lam"]).objective, rec["objective"])
    return rec


def test_sigint_twice_at_random_moments_of_a_cold_run(tmp_path):
    """SIGINT twice (0.05-0.4 s apart) at a random moment of each stage of a cold run (empty
    caches): preparation, compilation, search, writing. Every time the process exits within
    2 s of the first signal with status 130; where the run had a solution (search, writing) its
    JSON is there, whole and valid, else nothing is written and stderr is one line. The stages'
    times come from an uninterrupted cold run first (its stdout and its compile time); the search
    stage starts after that run's first solution."""
    seed = int(os.environ.get("SINE_JAX_FAULT_SEED", random.randrange(2**31)))
    rng = random.Random(seed)
    ref = _Child([*SOLVE, "--progress", "--json", str(tmp_path / "ref.json")], tmp_path / "c-ref")
    start, loop = ref.when(r"^Problem\("), ref.when(r"\b0it\b")
    assert ref.wait() == 0, ref.text()
    end = ref.when(r"^wrote ")
    solution = ref.when(r"\b[1-9][0-9]*it\b")  # the bar past 0 iterations: a chunk ended, a solution exists
    compile_time = _check_record(tmp_path / "ref.json")["compile_time"]
    prep = loop - compile_time  # the preparation ends about here; the compilation follows
    assert prep - start > 0.5 and compile_time > 2, (start, loop, compile_time)
    windows = {
        "preparation": (start + 0.1, start + 0.6 * (prep - start)),
        "compilation": (prep + 0.2 * compile_time, loop - 0.2 * compile_time),
        # from 1 s after the reference run's first solution (the signalled run is another cold
        # process: its first chunk can end a little later), to 1 s before its end
        "search": (max(loop + 0.5, solution + 1.0), end - 1.0),
    }
    assert windows["search"][0] < windows["search"][1], (solution, end)
    for stage in (*windows, "writing"):
        where = f"seed {seed}, {stage}"
        out = tmp_path / stage / "run.json"
        outs = [
            "--json",
            str(out),
            "--csv",
            str(out.with_suffix(".csv")),
            "--plot",
            str(out.with_suffix(".png")),
        ]
        child = _Child([*SOLVE, "--no-progress", *outs], tmp_path / f"c-{stage}")
        if stage == "writing":  # the JSON is written: the CSV, then the plot (~1 s) are next
            child.sleep_until(child.when(r"^wrote .*run\.json"))
        else:
            child.sleep_until(rng.uniform(*windows[stage]))
        first = time.monotonic()
        child.proc.send_signal(signal.SIGINT)
        time.sleep(rng.uniform(0.05, 0.4))
        child.proc.send_signal(signal.SIGINT)
        rc = child.wait()
        took = time.monotonic() - first
        text = child.text()
        print(f"{where}: SIGINT ×2 at {first - child.t0:.2f} s, exit {rc} {took:.2f} s after the first")
        assert rc == 130 and took < 2.0, f"{where}: exit {rc} after {took:.2f} s\n{text}"
        assert "Traceback" not in text, f"{where}\n{text}"
        solved = any(x.startswith("sine+ seed=0: total=") for _, x in child.out)
        if stage in ("search", "writing"):
            assert solved and _check_record(out)["routes"], f"{where}\n{text}"
        else:
            assert not solved and not out.exists(), f"{where}\n{text}"
            assert [x for _, x in child.err] == [f"sine-jax: interrupted (SIGINT) {NO_SOLUTION}"], where
        assert not list(out.parent.glob(".*.tmp")), where  # no partial file
        if out.with_suffix(".png").exists():  # written whole, or skipped after the second signal
            assert out.with_suffix(".png").stat().st_size > 5000, where


@pytest.mark.skipif(not (DATA / "pla33810.tsp").exists(), reason="pla33810 not in $SINE_JAX_DATA")
def test_sigterm_during_a_33810_target_preparation(tmp_path):
    """SIGTERM a random 1-6 s into the host preparation of pla33810 (an empty cache: it takes
    tens of seconds) → exit 143 within 5 s, one line on stderr, nothing written."""
    seed = int(os.environ.get("SINE_JAX_FAULT_SEED", random.randrange(2**31)))
    out = tmp_path / "o.json"
    child = _Child(["solve", "pla33810", "--robots", "4", "--iters", "2", "--json", str(out)], tmp_path / "c")
    child.sleep_until(child.when(r"^Problem\(pla33810") + random.Random(seed).uniform(1.0, 6.0))
    first = time.monotonic()
    child.proc.send_signal(signal.SIGTERM)
    rc = child.wait()
    took = time.monotonic() - first
    print(f"seed {seed}: SIGTERM at {first - child.t0:.2f} s, exit {rc} {took:.2f} s after it")
    assert rc == 143 and took < 5.0, f"seed {seed}: exit {rc} after {took:.2f} s\n{child.text()}"
    assert [x for _, x in child.err] == [f"sine-jax: interrupted (SIGTERM) {NO_SOLUTION}"], child.text()
    assert not out.exists() and not list(tmp_path.glob(".*.tmp"))


def test_a_missing_optional_package_fails_before_solving(tmp_path):
    """``--html`` of a lat/lon problem without folium (its import blocked) fails before
    anything is solved or written: one line naming folium, status 2. The process, interpreter
    start-up included, ends within a few seconds of its 20-s solve (about 0.5 s idle, 1.4 s
    seen under the parallel suite on 2 cores: the bound is loose so the test cannot flake)."""
    csv = tmp_path / "pts.csv"
    rows = (f"p{i},{-74.6 + 0.01 * i},{164.2 + 0.02 * (i % 3)}" for i in range(12))
    csv.write_text("label,lat,lon\n" + "\n".join(rows))
    outs = {ext: tmp_path / f"o.{ext}" for ext in ("json", "geojson", "csv", "html")}
    code = "import sys; sys.modules['folium'] = None; from sine_jax.cli import main; sys.exit(main())"
    args = ["solve", str(csv), "--robots", "2", "--time-limit", "20"]
    for ext, path in outs.items():
        args += [f"--{ext}", str(path)]
    t = time.monotonic()
    p = subprocess.run(
        [sys.executable, "-c", code, *args], capture_output=True, text=True, cwd=ROOT, timeout=60
    )
    took = time.monotonic() - t
    assert p.returncode == 2 and took < 5.0, (p.returncode, took, p.stderr)
    assert not any(path.exists() for path in outs.values())
    assert p.stderr.strip().splitlines() == [
        "sine-jax: error: write_html: lat/lon maps need folium: pip install 'sine_jax[geo]'"
    ]
    assert p.stdout == "" and not any(f.exists() for f in outs.values())


# ------------------------------------------------------------------------------ in process
@pytest.fixture
def defaults():
    """The signals' default handlers for the test (a pytest-xdist worker has its own), which
    _stop.handling() takes over."""
    before = {s: signal.signal(s, default) for s, default in _stop.SIGNALS.items()}
    yield
    for s, old in before.items():
        signal.signal(s, old)


@pytest.fixture
def handled(defaults):
    """Inside _stop.handling(); ``signal(name)`` delivers a signal to this process."""
    with _stop.handling():
        yield lambda name: os.kill(os.getpid(), getattr(signal, name))


def _spin(seconds: float, stopped: threading.Event | None = None) -> str:
    """Busy host work for ``seconds`` that checks for a stop (``stopped`` set when it ends)."""
    end = time.monotonic() + seconds
    try:
        while time.monotonic() < end:
            _stop.check()
        return "done"
    finally:
        if stopped is not None:
            stopped.set()


def test_a_step_gets_the_grace_time_then_is_abandoned(handled):
    """After the first signal a step that returns within GRACE seconds keeps its result; one
    that does not (and never checks) is abandoned, Interrupted naming the signal."""
    threading.Timer(0.1, handled, ("SIGTERM",)).start()
    assert _stop.call(time.sleep, 0.3) is None and _stop.requested() == "SIGTERM"
    with pytest.raises(_stop.Interrupted) as e:
        _stop.call(time.sleep, 0.01)  # a stop requested before it starts: it does not start
    assert e.value.signal == "SIGTERM"


def test_a_step_that_cannot_check_is_abandoned_after_the_grace_time(handled):
    """A step in C code (a sleep here) past GRACE seconds after the first signal: Interrupted."""
    threading.Timer(0.1, handled, ("SIGINT",)).start()
    t = time.monotonic()
    with pytest.raises(_stop.Interrupted) as e:
        _stop.call(time.sleep, 3.0)
    took = time.monotonic() - t
    assert e.value.signal == "SIGINT" and 0.1 + _stop.GRACE <= took < 0.1 + _stop.GRACE + 0.3


def _signals_at(handled, *ats: float) -> list[threading.Timer]:
    """SIGINTs delivered at ``ats`` seconds from now; join the timers before the test ends, so
    that no signal reaches a later test (outside the handler, a SIGINT raises there)."""
    timers = [threading.Timer(at, handled, ("SIGINT",)) for at in ats]
    for tm in timers:
        tm.start()
    return timers


def test_a_second_signal_abandons_at_once(handled):
    timers = _signals_at(handled, 0.1, 0.15)  # apart: two signals pending at once are delivered as one
    t = time.monotonic()
    with pytest.raises(_stop.Interrupted):
        _stop.call(time.sleep, 3.0)
    assert time.monotonic() - t < 0.15 + _stop.GRACE / 2 and _stop.hurried()
    for tm in timers:
        tm.join()


def test_a_checking_step_stops_itself_and_so_does_an_abandoned_one(handled):
    """A step that checks raises Interrupted at its next check. One abandoned by a second
    signal is told to stop, and does at its next check instead of running on."""
    threading.Timer(0.1, handled, ("SIGINT",)).start()
    t = time.monotonic()
    with pytest.raises(_stop.Interrupted):
        _stop.call(_spin, 30.0)
    assert time.monotonic() - t < 0.3
    with _stop.handling():  # nested: the record of the signal stays
        pass
    stopped = threading.Event()
    _stop._REC.clear()  # a fresh record: the step runs until abandoned
    timers = _signals_at(handled, 0.1, 0.15)
    with pytest.raises(_stop.Interrupted):
        _stop.call(_spin, 30.0, stopped)
    assert stopped.wait(1.0)
    for tm in timers:
        tm.join()


def test_handling_restores_the_handlers_and_forgets(defaults):
    before = {s: signal.getsignal(s) for s in _stop.SIGNALS}
    with _stop.handling():
        assert all(signal.getsignal(s) is not h for s, h in before.items())
        with _stop.handling():  # nested: the outer one's record
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.01)
        assert _stop.requested() == "SIGINT"
    assert {s: signal.getsignal(s) for s in _stop.SIGNALS} == before and _stop.requested() is None
    _stop.check()  # outside: nothing requested, nothing raised
    assert _stop.call(sum, [1, 2]) == 3  # and steps run in place


def test_solve_interrupted_before_a_solution_raises(defaults, small_problem, monkeypatch):
    """A signal during solve's preparation: Interrupted (a KeyboardInterrupt), no result."""
    from sine_jax.solver import api

    real = api._prepared_for

    def slow(*a, **k):
        os.kill(os.getpid(), signal.SIGINT)
        return _spin(5.0) and real(*a, **k)

    monkeypatch.setattr(api, "_prepared_for", slow)
    with pytest.raises(KeyboardInterrupt) as e:
        sj.solve(small_problem, "sine", n_ants=4, n_iters=2)
    assert isinstance(e.value, _stop.Interrupted) and e.value.signal == "SIGINT"
