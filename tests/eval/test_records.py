import pytest

from dgnav.errors import DatasetError
from dgnav.eval.records import append_record, read_records, write_records


def test_read_records_cuts_a_torn_last_line(tmp_path):
    path = tmp_path / "records.jsonl"
    path.write_bytes(b'{"episode_id": "1"}\n{"episode_id": "2"}\n{"episode_id": "3", "met')
    assert [r["episode_id"] for r in read_records(path)] == ["1", "2"]
    assert path.read_bytes() == b'{"episode_id": "1"}\n{"episode_id": "2"}\n'
    assert read_records(tmp_path / "none.jsonl") == []


def test_a_damaged_line_with_records_after_it_is_an_error_and_the_file_is_kept(tmp_path):
    path = tmp_path / "records.jsonl"
    data = b'{"episode_id": "1"}\n{"episode_id": "2", "met\n{"episode_id": "3"}\n'
    path.write_bytes(data)
    with pytest.raises(DatasetError, match=r"records.jsonl: line 2 .*1 line\(s\) follow"):
        read_records(path)
    assert path.read_bytes() == data


def test_appended_and_written_records_read_back(tmp_path):
    path = tmp_path / "records.jsonl"
    append_record(path, {"episode_id": "1", "sigma": 0.5, "actions": [2, 3], "SPL": float("nan")})
    append_record(path, {"episode_id": "2", "sigma": 0.25, "actions": []})
    records = read_records(path)
    assert records == [{"episode_id": "1", "sigma": 0.5, "actions": [2, 3], "SPL": None},  # undefined metric
                       {"episode_id": "2", "sigma": 0.25, "actions": []}]
    merged = tmp_path / "merged.jsonl"
    write_records(merged, records[::-1])
    assert read_records(merged) == records[::-1]
    assert merged.read_bytes().endswith(b"\n")


def test_a_last_line_that_parses_but_has_no_line_end_is_torn_and_cut(tmp_path):
    """A writer killed just before its newline leaves a last line that is valid JSON: it is still a torn
    write (cut off, the episode redone), else the next append would glue two records onto one line."""
    path = tmp_path / "records.jsonl"
    path.write_bytes(b'{"episode_id": "1"}\n{"episode_id": "2"}')
    assert read_records(path) == [{"episode_id": "1"}]
    assert path.read_bytes() == b'{"episode_id": "1"}\n'
    append_record(path, {"episode_id": "2"})
    assert read_records(path) == [{"episode_id": "1"}, {"episode_id": "2"}]
