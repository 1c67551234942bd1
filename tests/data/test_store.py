import gzip
import json
import os

import pytest

from dgnav.data import store
from dgnav.data.store import Benchmark
from dgnav.errors import DatasetError
from tests.data.test_episode import VLNCE_R2R


@pytest.fixture
def bench(tmp_path):
    (tmp_path / "manifest.json").write_text("{}")
    path = tmp_path / "R2R_CE" / "train" / "train.json.gz"
    path.parent.mkdir(parents=True)
    path.write_bytes(gzip.compress(json.dumps({**VLNCE_R2R, "instruction_vocab": {"word_list": ["a"]}}).encode()))
    return Benchmark(tmp_path), path


def test_a_split_is_parsed_once_per_file_version(bench, monkeypatch):
    b, path = bench
    calls = []
    parse = store.load_dataset
    monkeypatch.setattr(store, "load_dataset", lambda p: calls.append(p) or parse(p))
    first = b.episodes("R2R_CE", "train")
    assert [e.episode_id for e in Benchmark(b.root).episodes("R2R_CE", "train")] == [1, 2]  # a new Benchmark
    assert len(calls) == 1
    first.pop()  # the caller's list is its own
    assert len(b.episodes("R2R_CE", "train")) == 2
    b.vocab("R2R_CE")["word_list"].append("b")  # so is the vocab
    assert b.vocab("R2R_CE") == {"word_list": ["a"]} and len(calls) == 1
    data = {**VLNCE_R2R, "episodes": VLNCE_R2R["episodes"][:1]}
    path.write_bytes(gzip.compress(json.dumps(data).encode()))
    os.utime(path, ns=(0, 10 ** 18))  # a rewritten file (another size and time) is read again
    assert [e.episode_id for e in b.episodes("R2R_CE", "train")] == [1] and len(calls) == 2


def test_a_missing_split_names_its_file(bench):
    b, path = bench
    path.unlink()
    with pytest.raises(DatasetError, match="train.json.gz"):
        b.episodes("R2R_CE", "train")
