import gzip
import json
import os
import re

import pytest

from dgnav.data import store
from dgnav.data.store import Benchmark
from dgnav.errors import DatasetError, SceneError
from tests.data.test_episode import VLNCE_R2R

SCENE = VLNCE_R2R["episodes"][0]["scene_id"]


@pytest.fixture
def bench(tmp_path):
    (tmp_path / "manifest.json").write_text(json.dumps({"scenes": {"train": [SCENE], "val_unseen": [], "test": []}}))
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


def test_an_episode_in_a_house_the_manifest_does_not_give_its_split_names_file_and_episode(bench):
    b, path = bench
    (b.root / "manifest.json").write_text(json.dumps({"scenes": {"train": ["house_000000"]}}))
    with pytest.raises(DatasetError, match=r"train.json.gz: episode 1: field 'scene_id': .* not a train house"):
        Benchmark(b.root).episodes("R2R_CE", "train")


@pytest.mark.parametrize("text", ["{not json", "[]", "{}", '{"scenes": {"train": "house"}}'])
def test_a_malformed_manifest_is_a_dataset_error_naming_it(tmp_path, text):
    (tmp_path / "manifest.json").write_text(text)
    with pytest.raises(DatasetError, match="manifest.json"):
        Benchmark(tmp_path).scene_ids("train")


def test_an_unreadable_scene_or_navgraph_file_is_a_scene_error_naming_it(bench):
    b, _ = bench
    (b.root / "scenes").mkdir()
    (b.root / "scenes" / "house_1.json.gz").write_bytes(b"not gzip")
    (b.root / "scenes" / "house_1.navgraph.json.gz").write_bytes(gzip.compress(b"{}"))
    with pytest.raises(SceneError, match=r"house_1.json.gz: .*BadGzipFile"):
        b.scene("house_1")
    with pytest.raises(SceneError, match=r"house_1.navgraph.json.gz: KeyError\('scene_id'\)"):
        b.navgraph("house_1")


def test_val_seen_is_played_in_the_train_houses_and_an_unknown_split_names_the_benchmark(bench):
    b, _ = bench
    assert b.scene_ids("val_seen") == b.scene_ids("train") == [SCENE]  # the manifest lists no val_seen
    with pytest.raises(DatasetError, match=re.escape(f"{b.root}: unknown split 'val_x'")):
        b.scene_ids("val_x")
    with pytest.raises(DatasetError, match="unknown dataset 'R2R'"):
        b.split_path("R2R", "train")


def test_navmeshes_are_cached_per_agent_radius(bench):
    """The same house at another agent radius is another navmesh (a cache by house alone would hand
    the first radius's out for every radius)."""
    from tests.conftest import make_scene

    b, _ = bench
    (b.root / "scenes").mkdir()
    (b.root / "scenes" / "room_a.json.gz").write_bytes(gzip.compress(make_scene(scene_id="room_a").to_json().encode()))
    thin, wide = b.navmesh("room_a", 0.1), b.navmesh("room_a", 0.3)
    assert (thin.agent_radius_m, wide.agent_radius_m) == (0.1, 0.3)
    assert b.navmesh("room_a", 0.1) is thin and b.navmesh("room_a") is thin  # 0.1 m by default
    assert wide.navigable.sum() < thin.navigable.sum()


def test_ground_truth_locations_are_a_read_only_view_in_the_floor_frame(bench):
    """str(episode_id) -> (K, 2) floor points (Habitat [x, h, z] -> (x, -z)); callers cannot change the copy kept."""
    b, path = bench
    gt = {"1": {"locations": [[1.0, 0.0, -2.0], [3.0, 0.0, -4.0]], "actions": [1, 0], "forward_steps": 1}}
    b.gt_path("R2R_CE", "train").write_bytes(gzip.compress(json.dumps(gt).encode()))
    got = b.gt_locations("R2R_CE", "train")
    assert got["1"].tolist() == [[1.0, 2.0], [3.0, 4.0]]
    with pytest.raises(TypeError):
        got["1"] = None
    assert b.gt_locations("R2R_CE", "train")["1"].shape == (2, 2)
