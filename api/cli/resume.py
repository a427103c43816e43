"""What makes ``spm-planner batch`` resumable: whole outputs, and a record of each request.

- ``write_whole(path, data)``: a file is written to a temporary file in its own directory, flushed
  to disk, then renamed over ``path`` (``os.replace``, atomic on one file system): ``path``
  either does not exist, or holds what an earlier run wrote, or all of ``data``; never part of
  it, whenever the batch is stopped. A run killed outright leaves at most a temporary file
  (``.NAME.*.tmp``), which the next run removes (``remove_temporaries``).
- ``request_key(raw, output)``: the sha256 of the canonical request (its JSON parsed and written
  again with sorted keys and no spaces; bytes that are not JSON as they are) and of the output
  format asked for. A request changed in any member, or asked in another format, has another key.
- ``Record``: after a request's output is written, ``DIR/.batch/NAME.json`` records its key,
  the output's name and sha256, and the summary row (written whole too, after the output).
  ``done(out, name, key)`` is the record of a request whose output can be kept: its record has
  the same key, its status is not one worth trying again (RETRIED: a plan cut by its time
  limit, or one whose solver process failed), and its output is there with the same sha256.
  A run with the same arguments skips those requests; any other is planned again.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

__all__ = [
    "RECORDS",
    "RETRIED",
    "Record",
    "done",
    "remove_stale",
    "remove_temporaries",
    "request_key",
    "write_whole",
]

RECORDS = ".batch"  # DIR/.batch/NAME.json: what an earlier run made of request NAME
RETRIED = frozenset({"time-limit", "error", "interrupted"})  # statuses planned again on a rerun
FILE_MODE = 0o666  # of a new output, before the umask (what open() would give)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_whole(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (see the module's docstring)."""
    descriptor, temporary = tempfile.mkstemp(
        dir=path.parent, prefix=f".{path.name}.", suffix=".tmp"
    )
    try:
        with os.fdopen(descriptor, "wb") as file:
            os.fchmod(file.fileno(), FILE_MODE & ~_umask())
            file.write(data)
            file.flush()
            os.fsync(file.fileno())
        os.replace(temporary, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(temporary)
        raise


def remove_temporaries(out: Path) -> int:
    """Remove the temporary files ``write_whole`` left in ``out`` and its records when a run was
    killed (SIGKILL, a power cut) in the middle of a write; how many."""
    removed = 0
    for folder in (out, out / RECORDS):
        for path in folder.glob(".*.tmp") if folder.is_dir() else ():
            with contextlib.suppress(OSError):
                path.unlink()
                removed += 1
    return removed


def request_key(raw: bytes, output: str | None) -> str:
    """The sha256 (hex) of the canonical request ``raw`` and the output asked for."""
    try:
        canonical = json.dumps(
            json.loads(raw), sort_keys=True, separators=(",", ":"), ensure_ascii=False
        ).encode()
    except ValueError:  # not JSON (or not UTF-8): the bytes as they are
        canonical = raw
    digest = hashlib.sha256(f"output={output or 'json'}\n".encode())
    digest.update(canonical)
    return digest.hexdigest()


def _sha256(path: Path) -> str | None:
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError:
        return None


@dataclass(frozen=True)
class Record:
    """What a run made of one request: its key, its output and the output's sha256, its row."""

    key: str  # request_key of the request
    output: str  # the output's file name in DIR
    output_sha256: str
    row: dict[str, Any]  # the request's row of summary.json

    @staticmethod
    def path(out: Path, name: str) -> Path:
        return out / RECORDS / f"{name}.json"

    def write(self, out: Path, name: str) -> None:
        """Keep the record of request ``name`` (after its output was written)."""
        path = self.path(out, name)
        path.parent.mkdir(exist_ok=True)
        write_whole(path, json.dumps(asdict(self), allow_nan=False).encode() + b"\n")

    @classmethod
    def read(cls, out: Path, name: str) -> Record | None:
        """The record of request ``name``, None if there is none that can be read."""
        try:
            data = json.loads(cls.path(out, name).read_bytes())
            return cls(data["key"], data["output"], data["output_sha256"], dict(data["row"]))
        except (OSError, ValueError, KeyError, TypeError):
            return None

    @classmethod
    def of_output(cls, key: str, target: Path, data: bytes, row: dict[str, Any]) -> Record:
        return cls(key, target.name, hashlib.sha256(data).hexdigest(), row)


def done(out: Path, name: str, key: str) -> Record | None:
    """The record of request ``name`` if its output can be kept (module docstring), else None."""
    record = Record.read(out, name)
    if record is None or record.key != key or record.row.get("status") in RETRIED:
        return None
    if Path(record.output).name != record.output:  # a record names a file of DIR, nothing else
        return None
    if _sha256(out / record.output) != record.output_sha256:
        return None
    return record


def remove_stale(out: Path, name: str, keep: str, candidates: tuple[str, ...]) -> None:
    """Remove the outputs of request ``name`` that an earlier run wrote and this one did not
    (``candidates``: the file names it may have had; ``keep``: the one written now)."""
    for candidate in candidates:
        if candidate != keep:
            with contextlib.suppress(FileNotFoundError):
                (out / candidate).unlink()
