"""The append-only results file: one JSON object per line, one line per finished run.

Crash safety: a batch's lines are written with one ``write``, then ``flush`` + ``os.fsync``.
A process killed mid-write (even ``kill -9``) leaves at most one truncated last line;
:func:`repair` cuts it off before the next append (:class:`Store` does so on open), and
:func:`read_records` drops it when only reading. Records are keyed (``record["key"]``): a
re-run skips finished keys, and readers keep the first record of a key should one ever be
duplicated.
"""

from __future__ import annotations

import fcntl
import json
import os
import warnings
from pathlib import Path

RESULTS = "results.jsonl"


def repair(path: str | os.PathLike) -> int:
    """Truncate ``path`` after its last newline (drops a partial last line).

    Returns:
      the number of bytes removed (0 when the file ends cleanly or does not exist).
    """
    p = Path(path)
    if not p.is_file():
        return 0
    size = p.stat().st_size
    if size == 0:
        return 0
    with open(p, "rb+") as f:
        f.seek(-1, os.SEEK_END)
        if f.read(1) == b"\n":
            return 0
        # scan backwards for the last newline
        pos, block = size, 1 << 16
        cut = 0
        while pos > 0:
            start = max(0, pos - block)
            f.seek(start)
            chunk = f.read(pos - start)
            i = chunk.rfind(b"\n")
            if i >= 0:
                cut = start + i + 1
                break
            pos = start
        f.truncate(cut)
        f.flush()
        os.fsync(f.fileno())
    return size - cut


def read_records(path: str | os.PathLike, dedupe: bool = True) -> list[dict]:
    """All complete records of a results file (a truncated last line is dropped silently, a
    malformed line elsewhere with a warning; with ``dedupe`` the first record of a key wins)."""
    p = Path(path)
    if p.is_dir():
        p = p / RESULTS
    if not p.is_file():
        return []
    data = p.read_bytes()
    lines = data.split(b"\n")
    complete = lines[:-1]  # the part after the last newline is empty or truncated
    out, seen = [], set()
    for i, line in enumerate(complete):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            warnings.warn(f"{p}: line {i + 1} is not valid JSON; skipped", stacklevel=2)
            continue
        k = rec.get("key")
        if dedupe and k is not None:
            if k in seen:
                continue
            seen.add(k)
        out.append(rec)
    return out


class Store:
    """Appender for ``DIR/results.jsonl`` holding an exclusive lock on ``DIR/.lock``.

    Use as a context manager. ``done`` is the set of finished keys.
    """

    def __init__(self, directory: str | os.PathLike):
        self.dir = Path(directory)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.path = self.dir / RESULTS
        self._lock = None
        self._f = None
        self.done: set = set()
        self.repaired = 0

    def __enter__(self) -> Store:
        self._lock = open(self.dir / ".lock", "w")
        try:
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._lock.close()
            raise RuntimeError(f"{self.dir}: another runner is writing here (lock held on .lock)") from None
        self.repaired = repair(self.path)
        self.done = {r["key"] for r in read_records(self.path) if "key" in r}
        self._f = open(self.path, "a", encoding="utf-8")
        return self

    def append(self, records: list[dict]) -> None:
        """Write the records (one line each), flush and fsync; mark their keys done."""
        new = [r for r in records if r["key"] not in self.done]
        if not new:
            return
        text = "".join(json.dumps(r, separators=(",", ":"), allow_nan=True) + "\n" for r in new)
        self._f.write(text)
        self._f.flush()
        os.fsync(self._f.fileno())
        self.done.update(r["key"] for r in new)

    def __exit__(self, *exc) -> None:
        if self._f is not None:
            self._f.close()
        if self._lock is not None:
            fcntl.flock(self._lock, fcntl.LOCK_UN)
            self._lock.close()
