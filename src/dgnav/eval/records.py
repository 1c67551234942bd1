"""The evaluation record file: ``records.jsonl``, one JSON line per finished episode.

Appends are flushed and fsynced line by line, so a killed writer leaves at most one torn last
line; :func:`read_records` cuts it off, which is how a killed evaluation resumes without losing
or repeating an episode (:mod:`dgnav.eval.evaluate`).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from dgnav.errors import DatasetError
from dgnav.io import atomic_write_bytes, dumps_json, json_safe


def read_records(path: str | Path) -> list[dict]:
    """Complete records of a records.jsonl ([] when there is no file yet); a torn last line
    (killed writer) is cut off the file. A line that is not a record with others after it is no
    torn write but damage: :class:`~dgnav.errors.DatasetError` naming the file and line, the file
    left as it is."""
    path = Path(path)
    if not path.exists():
        return []
    data = path.read_bytes()
    lines = data.splitlines(keepends=True)
    good_end, records = 0, []
    for number, line in enumerate(lines, 1):
        try:
            if not line.endswith(b"\n"):
                raise ValueError("no line end")
            records.append(json.loads(line))
        except ValueError as exc:  # json.JSONDecodeError and UnicodeDecodeError are ValueErrors
            if number < len(lines):
                raise DatasetError(f"{path}: line {number} is not a JSON record ({exc}), and {len(lines) - number} "
                                   f"line(s) follow it; a killed writer tears only the last line, so the file is "
                                   f"damaged and left as it is") from exc
            break
        good_end += len(line)
    if good_end != len(data):
        with open(path, "r+b") as f:
            f.truncate(good_end)
    return records


def append_record(path: str | Path, record: dict) -> None:
    """One record appended as a line, on disk before this returns."""
    with open(path, "ab") as f:
        f.write((dumps_json(json_safe(record)) + "\n").encode())
        f.flush()
        os.fsync(f.fileno())


def write_records(path: str | Path, records: list[dict]) -> None:
    """A whole record file written atomically (merged shards)."""
    atomic_write_bytes(path, "".join(dumps_json(json_safe(rec)) + "\n" for rec in records).encode())
