"""The append-only results file: one JSON object per line, one line per finished run.

Crash safety: a batch's lines are written with unbuffered ``os.write`` calls, then
``os.fsync``. A process killed mid-write (even ``kill -9``) leaves at most one truncated last
line; :func:`repair` cuts it off before the next append (:class:`Store` does so on open), and
:func:`read_records` drops it when only reading. A write that fails (a full disk: ``ENOSPC``,
a file-size limit: ``EFBIG``, an I/O error) or is interrupted is rolled back: the file is
truncated to its size before the batch, so every earlier record stays intact and no torn line
is left behind. Records are keyed (``record["key"]``): a re-run skips finished keys, and
readers keep the first record of a key should one ever be duplicated.

Bad lines (not JSON, not UTF-8, not a JSON object, no string ``key``) are skipped with a
:class:`BadRecordWarning` naming the file and the line number, and left in the file: nothing
already written is ever rewritten.
"""

from __future__ import annotations

import fcntl
import json
import os
import warnings
from pathlib import Path

RESULTS = "results.jsonl"
MANIFEST = "manifest.json"
#: At most this many bad lines of one file get a warning each; the rest are counted in one.
MAX_WARNINGS = 20


class BadRecordWarning(UserWarning):
    """A line of a results file (or a manifest) was skipped: named by file and line number."""


def _warn(msg: str) -> None:
    warnings.warn(msg, BadRecordWarning, stacklevel=3)


def _repair(path: Path) -> tuple[int, int]:
    """Truncate ``path`` after its last newline; returns (bytes removed, line number cut)."""
    if not path.is_file():
        return 0, 0
    size = path.stat().st_size
    if size == 0:
        return 0, 0
    with open(path, "rb+") as f:
        f.seek(-1, os.SEEK_END)
        if f.read(1) == b"\n":
            return 0, 0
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
        f.seek(0)
        line = 1
        while f.tell() < cut:
            line += f.read(min(1 << 20, cut - f.tell())).count(b"\n")
        f.truncate(cut)
        f.flush()
        os.fsync(f.fileno())
    return size - cut, line


def repair(path: str | os.PathLike) -> int:
    """Truncate ``path`` after its last newline (drops a partial last line).

    Returns:
      the number of bytes removed (0 when the file ends cleanly or does not exist).
    """
    return _repair(Path(path))[0]


def parse_line(line: bytes) -> tuple[dict | None, str]:
    """One line of a results file → (record, "") or (None, why it is not a record)."""
    try:
        rec = json.loads(line)
    except UnicodeDecodeError:
        return None, "not UTF-8"
    except (ValueError, RecursionError):
        return None, "not valid JSON"
    if not isinstance(rec, dict):
        return None, f"not a JSON object (a JSON {type(rec).__name__})"
    if not isinstance(rec.get("key"), str):
        return None, "a JSON object without a string 'key'"
    return rec, ""


def read_records(path: str | os.PathLike, dedupe: bool = True) -> list[dict]:
    """All valid records of a results file, in file order.

    A truncated last line (no newline: a write cut short) and every bad line elsewhere (see
    :func:`parse_line`) are skipped with a :class:`BadRecordWarning` naming the file and the
    line number. With ``dedupe`` the first record of a key wins.
    """
    p = Path(path)
    if p.is_dir():
        p = p / RESULTS
    if not p.is_file():
        return []
    lines = p.read_bytes().split(b"\n")
    out, seen, bad = [], set(), 0
    for i, line in enumerate(lines[:-1]):  # the part after the last newline: see below
        if not line.strip():
            continue
        rec, why = parse_line(line)
        if rec is None:
            bad += 1
            if bad <= MAX_WARNINGS:
                _warn(f"{p}: line {i + 1}: {why}; skipped")
            continue
        if dedupe:
            if rec["key"] in seen:
                continue
            seen.add(rec["key"])
        out.append(rec)
    if bad > MAX_WARNINGS:
        _warn(f"{p}: {bad - MAX_WARNINGS} more bad lines skipped")
    if lines[-1].strip():
        _warn(f"{p}: line {len(lines)}: truncated last line ({len(lines[-1])} bytes, no newline); skipped")
    return out


def read_manifest(directory: str | os.PathLike) -> dict:
    """``DIR/manifest.json`` as a dict; ``{}`` when absent. One that is not a JSON object (a
    crash on a file system without ordered writes) is moved to ``manifest.json.corrupt`` with a
    :class:`BadRecordWarning`."""
    p = Path(directory) / MANIFEST
    if not p.is_file():
        return {}
    try:
        man = json.loads(p.read_bytes())
    except (ValueError, RecursionError):
        man = None
    if isinstance(man, dict):
        return man
    bad = p.with_name(MANIFEST + ".corrupt")
    os.replace(p, bad)
    _warn(f"{p}: not a JSON object; moved to {bad.name}, a new manifest is started")
    return {}


def write_json(path: str | os.PathLike, obj) -> None:
    """Write ``obj`` to ``path`` atomically (temporary file, fsync, rename); on an error the
    old file is left as it was and the temporary file removed."""
    p = Path(path)
    tmp = p.with_name(p.name + ".tmp")
    try:
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(json.dumps(obj, indent=1, default=str) + "\n")
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, p)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


class Store:
    """Appender for ``DIR/results.jsonl`` holding an exclusive lock on ``DIR/.lock``.

    Use as a context manager. ``done`` is the set of finished keys; ``repaired`` the bytes of a
    truncated last line cut off on open (with a :class:`BadRecordWarning`).
    """

    def __init__(self, directory: str | os.PathLike):
        self.dir = Path(directory)
        self.path = self.dir / RESULTS
        self._lock = None
        self._fd: int | None = None
        self.done: set = set()
        self.repaired = 0

    def __enter__(self) -> Store:
        self.dir.mkdir(parents=True, exist_ok=True)
        self._lock = open(self.dir / ".lock", "w")
        try:
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._lock.close()
            raise RuntimeError(f"{self.dir}: another runner is writing here (lock held on .lock)") from None
        try:
            self.repaired, line = _repair(self.path)
            if self.repaired:
                _warn(
                    f"{self.path}: line {line}: truncated last line ({self.repaired} bytes, "
                    "a write cut short); removed"
                )
            self.done = {r["key"] for r in read_records(self.path)}
            created = not self.path.exists()
            self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
            if created:  # make the new file's directory entry durable too
                dfd = os.open(self.dir, os.O_RDONLY)
                try:
                    os.fsync(dfd)
                finally:
                    os.close(dfd)
        except BaseException:
            self.__exit__()
            raise
        return self

    def append(self, records: list[dict]) -> None:
        """Write the records (one line each) and fsync; mark their keys done.

        All or nothing: if a write or the fsync fails (``OSError``, e.g. ``ENOSPC``) or is
        interrupted, the file is truncated back to its size before the call and the error
        re-raised (an ``OSError`` naming the file); no key is marked done.
        """
        if self._fd is None:
            raise RuntimeError(f"{self.path}: the store is not open")
        new = [r for r in records if r["key"] not in self.done]
        if not new:
            return
        data = "".join(json.dumps(r, separators=(",", ":"), allow_nan=True) + "\n" for r in new).encode()
        fd = self._fd
        start = os.fstat(fd).st_size
        try:
            view = memoryview(data)
            while view:
                n = os.write(fd, view)
                if n <= 0:
                    raise OSError(28, os.strerror(28))  # a device that accepts nothing
                view = view[n:]
            os.fsync(fd)
        except BaseException as e:
            try:
                os.ftruncate(fd, start)
                os.fsync(fd)
            except OSError:  # not a regular file (/dev/full) or the device is gone
                pass
            if isinstance(e, OSError) and e.filename is None:
                raise OSError(e.errno, e.strerror, str(self.path)) from e
            raise
        self.done.update(r["key"] for r in new)

    def __exit__(self, *exc) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None
        if self._lock is not None:
            fcntl.flock(self._lock, fcntl.LOCK_UN)
            self._lock.close()
            self._lock = None
