"""dgnav.io: atomic writes, canonical JSON, deterministic gzip."""

import gzip
import json
import os

import pytest

from dgnav.io import atomic_write_bytes, dumps_json, gzip_bytes, json_safe, write_json


def test_an_atomic_write_gets_the_usual_permissions(tmp_path):
    """mkstemp makes 0600 files; the written file has 0666 less the umask (0644 under umask 022)."""
    old = os.umask(0o022)
    try:
        atomic_write_bytes(tmp_path / "a.txt", b"x")
    finally:
        os.umask(old)
    assert (tmp_path / "a.txt").stat().st_mode & 0o777 == 0o644


def test_a_failed_atomic_write_leaves_the_old_file_and_no_temp_file(tmp_path, monkeypatch):
    path = tmp_path / "a.json"
    path.write_bytes(b"old")

    def broken_replace(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", broken_replace)
    with pytest.raises(OSError, match="disk full"):
        atomic_write_bytes(path, b"new")
    assert path.read_bytes() == b"old" and sorted(p.name for p in tmp_path.iterdir()) == ["a.json"]


def test_json_safe_replaces_every_non_finite_float_in_lists_tuples_and_dicts():
    obj = {"a": (1.0, float("nan")), "b": [float("inf"), {"c": -float("inf")}], "d": 2}
    assert json_safe(obj) == {"a": [1.0, None], "b": [None, {"c": None}], "d": 2}
    assert dumps_json(json_safe(obj)) == '{"a":[1.0,null],"b":[null,{"c":null}],"d":2}'


def test_canonical_json_gives_equal_bytes_for_equal_objects():
    """Sorted keys, compact separators, UTF-8 kept: insertion order does not change the bytes (hashes
    of claimed configs rest on it)."""
    assert dumps_json({"b": 1, "a": {"y": "é", "x": [1, 2]}}) == '{"a":{"x":[1,2],"y":"é"},"b":1}'
    assert dumps_json({"b": 1, "a": 2}) == dumps_json({"a": 2, "b": 1})


def test_gzip_output_depends_on_the_data_only():
    """No file name and mtime 0 in the header (bytes 4-7), so a rebuilt file has the same sha256."""
    data = gzip_bytes(b"episodes")
    assert data[4:8] == b"\0\0\0\0" and gzip.decompress(data) == b"episodes"


def test_write_json_gzips_by_name_unless_told(tmp_path):
    write_json(tmp_path / "a.json.gz", {"k": 1})
    write_json(tmp_path / "b.json", {"k": 1})
    write_json(tmp_path / "c.json.gz", {"k": 1}, compress=False)
    write_json(tmp_path / "d.json", {"k": 1}, compress=True)
    assert gzip.decompress((tmp_path / "a.json.gz").read_bytes()) == b'{"k":1}'
    assert (tmp_path / "b.json").read_bytes() == (tmp_path / "c.json.gz").read_bytes() == b'{"k":1}'
    assert json.loads(gzip.decompress((tmp_path / "d.json").read_bytes())) == {"k": 1}
