"""Atomic, deterministic file writing shared by every writer in dgnav."""

from __future__ import annotations

import gzip
import hashlib
import io
import json
import math
import os
import tempfile
from pathlib import Path


def atomic_write_bytes(path: str | Path, data: bytes, durable: bool = True) -> None:
    """Write ``data`` to ``path`` atomically: temp file in the same folder, fsync, os.replace.

    A reader (or a killed writer) never sees a half-written file. ``durable=False`` skips the fsync:
    the file is still whole after the writer is killed (the kernel holds what was written), but a
    power loss may leave it empty; for caches whose reader recomputes an unreadable entry (the
    instruction cache's 59k files in the quick recipe: the fsyncs were ~20 s of its preparation).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600 files; give the usual permissions
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            if durable:
                os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def dumps_json(obj) -> str:
    """Canonical JSON: sorted keys, compact separators (equal objects give equal bytes)."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=False, allow_nan=False)


def json_safe(obj):
    """A copy for JSON with NaN / inf floats replaced by None (metrics can be undefined)."""
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_safe(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def gzip_bytes(data: bytes) -> bytes:
    """Gzip with a fixed header (no file name, mtime 0), so output depends on data only."""
    buf = io.BytesIO()
    with gzip.GzipFile(filename="", mode="wb", fileobj=buf, mtime=0, compresslevel=6) as f:
        f.write(data)
    return buf.getvalue()


def write_json(path: str | Path, obj, compress: bool | None = None) -> None:
    """Atomically write canonical JSON; gzip when ``compress`` or the name ends in .gz."""
    data = dumps_json(obj).encode()
    if compress or (compress is None and str(path).endswith(".gz")):
        data = gzip_bytes(data)
    atomic_write_bytes(path, data)


def sha256_file(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()
