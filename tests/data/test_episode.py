import copy
import gzip
import json
import math

import pytest

from dgnav.data.episode import load_dataset, load_episodes, load_gt, save_episodes, save_gt
from dgnav.errors import DatasetError
from dgnav.sim.navmesh import NavMesh

# Two episodes in exactly the layout of VLN-CE's R2R-CE files (R2R_VLNCE_v1-3_preprocessed).
VLNCE_R2R = {
    "episodes": [
        {
            "episode_id": 1,
            "trajectory_id": 4,
            "scene_id": "mp3d/7y3sRwLe3Va/7y3sRwLe3Va.glb",
            "start_position": [-16.267200469970703, 0.1523057520389557, 0.7100499868392944],
            "start_rotation": [0, 0.3826834323650898, 0, 0.9238795325112867],
            "info": {"geodesic_distance": 6.426041126251221},
            "goals": [{"position": [-12.337299346923828, 0.1523057520389557, 4.2129998207092285],
                       "radius": 3.0}],
            "instruction": {
                "instruction_text": "Walk into the kitchen and stop by the fridge.",
                "instruction_tokens": [2384, 1215, 2202, 1258, 2300, 88, 2079, 346, 2202, 889, 15],
            },
            "reference_path": [[-16.267200469970703, 0.1523057520389557, 0.7100499868392944],
                               [-14.147, 0.1523, 2.5011], [-12.337299346923828, 0.1523057520389557,
                                                           4.2129998207092285]],
        },
        {
            "episode_id": 2,
            "trajectory_id": 4,
            "scene_id": "mp3d/7y3sRwLe3Va/7y3sRwLe3Va.glb",
            "start_position": [-16.267200469970703, 0.1523057520389557, 0.7100499868392944],
            "start_rotation": [0, 0, 0, 1],
            "info": {"geodesic_distance": 6.426041126251221},
            "goals": [{"position": [-12.337299346923828, 0.1523057520389557, 4.2129998207092285],
                       "radius": 3.0}],
            "instruction": {"instruction_text": "Go to the kitchen.", "instruction_tokens": [1, 2, 3]},
            "reference_path": [[-16.2672, 0.1523, 0.71005], [-12.3373, 0.1523, 4.213]],
        },
    ],
    "instruction_vocab": {"word_list": ["<PAD>", "<UNK>", "walk"], "word2idx_dict": {"<PAD>": 0},
                          "itos": ["<PAD>", "<UNK>", "walk"], "stoi": {"<PAD>": 0}, "num_vocab": 3,
                          "UNK_INDEX": 1, "PAD_INDEX": 0},
}


def write(path, obj):
    path.write_bytes(gzip.compress(json.dumps(obj).encode()))
    return path


def test_loads_a_real_vlnce_file(tmp_path):
    episodes, vocab = load_dataset(write(tmp_path / "val_unseen.json.gz", VLNCE_R2R))
    assert len(episodes) == 2 and vocab["num_vocab"] == 3
    ep = episodes[0]
    assert ep.episode_id == 1 and ep.trajectory_id == 4
    assert ep.geodesic_distance_m == pytest.approx(6.426041126251221)
    assert ep.goal_xy == pytest.approx((-12.337299346923828, -4.2129998207092285))
    assert ep.reference_path_xy.shape == (3, 2)
    # Identity rotation faces Habitat's -z, which is our +y.
    assert episodes[1].start_heading_rad == pytest.approx(math.pi / 2)
    task = ep.to_task()
    assert task.scene_id == "mp3d/7y3sRwLe3Va/7y3sRwLe3Va.glb" and task.episode_id == "1"


def test_save_is_deterministic_and_round_trips(tmp_path):
    episodes, vocab = load_dataset(write(tmp_path / "a.json.gz", VLNCE_R2R))
    save_episodes(tmp_path / "b.json.gz", episodes, vocab)
    save_episodes(tmp_path / "c.json.gz", episodes, vocab)
    assert (tmp_path / "b.json.gz").read_bytes() == (tmp_path / "c.json.gz").read_bytes()
    again, vocab2 = load_dataset(tmp_path / "b.json.gz")
    assert again == episodes and vocab2 == vocab
    assert not list(tmp_path.glob(".*.tmp"))  # no temp files left behind


def test_gt_round_trip(tmp_path):
    gt = {"1": {"locations": [[0.0, 0.0, 0.0], [0.25, 0.0, 0.0]], "actions": [1, 0], "forward_steps": 1}}
    save_gt(tmp_path / "gt.json.gz", gt)
    assert load_gt(tmp_path / "gt.json.gz") == gt


def mutate(fn):
    data = copy.deepcopy(VLNCE_R2R)
    fn(data)
    return data


EP = lambda d: d["episodes"][0]  # noqa: E731
MALFORMED = {
    "missing episodes": (lambda d: d.pop("episodes"), "episodes"),
    "episode not an object": (lambda d: d["episodes"].__setitem__(0, [1, 2]), "entry 0"),
    "missing episode_id": (lambda d: EP(d).pop("episode_id"), "episode_id"),
    "float episode_id": (lambda d: EP(d).__setitem__("episode_id", 1.5), "episode_id"),
    "empty scene_id": (lambda d: EP(d).__setitem__("scene_id", ""), "scene_id"),
    "short start_position": (lambda d: EP(d).__setitem__("start_position", [1.0, 2.0]), "start_position"),
    "string coordinate": (lambda d: EP(d)["start_position"].__setitem__(1, "0.1"), "start_position[1]"),
    "nan coordinate": (lambda d: EP(d)["start_position"].__setitem__(0, float("nan")), "start_position[0]"),
    "inf goal": (lambda d: EP(d)["goals"][0]["position"].__setitem__(2, float("inf")), "goals[0].position[2]"),
    "non-unit quaternion": (lambda d: EP(d).__setitem__("start_rotation", [0, 0.5, 0, 0.5]), "start_rotation"),
    "missing geodesic": (lambda d: EP(d)["info"].pop("geodesic_distance"), "info.geodesic_distance"),
    "negative geodesic": (lambda d: EP(d)["info"].__setitem__("geodesic_distance", -1.0), "info.geodesic"),
    "no goals": (lambda d: EP(d).__setitem__("goals", []), "goals"),
    "zero radius": (lambda d: EP(d)["goals"][0].__setitem__("radius", 0), "goals[0].radius"),
    "one-point path": (lambda d: EP(d).__setitem__("reference_path", [[0, 0, 0]]), "reference_path"),
    "empty instruction": (lambda d: EP(d)["instruction"].__setitem__("instruction_text", "  "),
                          "instruction.instruction_text"),
    "bad tokens": (lambda d: EP(d)["instruction"].__setitem__("instruction_tokens", ["walk"]),
                   "instruction.instruction_tokens"),
    "duplicate id": (lambda d: d["episodes"][1].__setitem__("episode_id", 1), "duplicate"),
    "duplicate id as a string": (lambda d: d["episodes"][1].__setitem__("episode_id", "1"), "duplicate"),
    "missing instruction": (lambda d: EP(d).pop("instruction"), "instruction"),
    "vocab not an object": (lambda d: d.__setitem__("instruction_vocab", [1]), "instruction_vocab"),
    # third mutation audit: the tolerance of the unit norm (1e-3), bools are not numbers or ids, the
    # trajectory id is checked as the episode id is, and a non-object names its own field
    "quaternion 1 % off unit": (lambda d: EP(d).__setitem__("start_rotation", [0, 0, 0, 1.01]), "start_rotation"),
    "bool coordinate": (lambda d: EP(d)["start_position"].__setitem__(0, True), "start_position[0]"),
    "bool episode_id": (lambda d: EP(d).__setitem__("episode_id", True), "episode_id"),
    "float trajectory_id": (lambda d: EP(d).__setitem__("trajectory_id", 4.5), "trajectory_id"),
    "info not an object": (lambda d: EP(d).__setitem__("info", [6.4]), "field 'info'"),
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_malformed_fields_raise_dataset_error(tmp_path, case):
    fn, needle = MALFORMED[case]
    path = write(tmp_path / "split.json.gz", mutate(fn))
    with pytest.raises(DatasetError) as info:
        load_episodes(path)
    msg = str(info.value)
    assert str(path) in msg and needle in msg
    if case not in ("missing episodes", "vocab not an object"):
        assert "episode" in msg
    else:  # a file-level field: no episode to name (it read "episode None")
        assert "episode" not in msg.replace("'episodes'", "")


def test_broken_files_raise_dataset_error(tmp_path):
    good = gzip.compress(json.dumps(VLNCE_R2R).encode())
    cases = {
        "plain.json.gz": json.dumps(VLNCE_R2R).encode(),  # not gzip
        "truncated.json.gz": good[: len(good) // 2],
        "garbage.json.gz": gzip.compress(b"{not json"),
        "latin1.json.gz": gzip.compress('{"episodes": ["caf\xe9"]}'.encode("latin-1")),
        "list.json.gz": gzip.compress(b"[1, 2]"),
    }
    for name, data in cases.items():
        (tmp_path / name).write_bytes(data)
        with pytest.raises(DatasetError, match=name):
            load_episodes(tmp_path / name)
    with pytest.raises(DatasetError, match="cannot read"):
        load_episodes(tmp_path / "missing.json.gz")
    (tmp_path / "gt.json.gz").write_bytes(gzip.compress(b'{"1": {"locations": [[0,0,0]], "actions": [7]}}'))
    with pytest.raises(DatasetError, match="actions"):
        load_gt(tmp_path / "gt.json.gz")


def scene_episode(start_xy, goal_xy, scene_id="test_room"):
    ep = copy.deepcopy(VLNCE_R2R["episodes"][0])
    ep["scene_id"] = scene_id
    ep["start_position"] = [start_xy[0], 0.0, -start_xy[1]]
    ep["goals"][0]["position"] = [goal_xy[0], 0.0, -goal_xy[1]]
    return {"episodes": [ep]}


def test_scene_checks(tmp_path, split_room):
    scenes = {"test_room": NavMesh.from_scene(split_room)}
    ok = write(tmp_path / "ok.json.gz", scene_episode((1.0, 2.0), (2.0, 1.0)))
    assert len(load_episodes(ok, scenes)) == 1
    cases = {
        "unknown.json.gz": (scene_episode((1.0, 2.0), (2.0, 1.0), "house_999"), "unknown scene"),
        "start.json.gz": (scene_episode((0.02, 2.0), (2.0, 1.0)), "start_position"),
        "goal.json.gz": (scene_episode((1.0, 2.0), (8.0, 1.0)), "not navigable"),
        "unreachable.json.gz": (scene_episode((1.0, 2.0), (5.0, 1.0)), "unreachable"),
    }
    for name, (data, needle) in cases.items():
        with pytest.raises(DatasetError, match=needle):
            load_episodes(write(tmp_path / name, data), scenes)



MALFORMED_GT = {  # str(episode_id) -> entry, and the field the error must name
    "empty locations": ({"locations": [], "actions": [0]}, "'locations'"),
    "two-coordinate location": ({"locations": [[0.0, 0.0]], "actions": [0]}, "'locations[0]'"),
    "bool action": ({"locations": [[0.0, 0.0, 0.0]], "actions": [True, 0]}, "'actions'"),
    "float action": ({"locations": [[0.0, 0.0, 0.0]], "actions": [1.0, 0]}, "'actions'"),
    "string forward_steps": ({"locations": [[0.0, 0.0, 0.0]], "actions": [0], "forward_steps": "many"},
                             "'forward_steps': expected an integer >= 0, got 'many'"),
    "negative forward_steps": ({"locations": [[0.0, 0.0, 0.0]], "actions": [0], "forward_steps": -1},
                               "'forward_steps'"),
}


@pytest.mark.parametrize("case", sorted(MALFORMED_GT))
def test_malformed_gt_entries_raise_dataset_error_naming_file_episode_and_field(tmp_path, case):
    entry, needle = MALFORMED_GT[case]
    path = write(tmp_path / "split_gt.json.gz", {"7": entry})
    with pytest.raises(DatasetError) as info:
        load_gt(path)
    msg = str(info.value)
    assert str(path) in msg and "episode '7'" in msg and needle in msg


def test_save_refuses_duplicate_episode_ids(tmp_path):
    """Saving two episodes with one id (as strings) would write a file load_dataset refuses."""
    episodes, _ = load_dataset(write(tmp_path / "a.json.gz", VLNCE_R2R))
    with pytest.raises(DatasetError, match="duplicate episode_id"):
        save_episodes(tmp_path / "b.json.gz", [episodes[0], episodes[0]])
    assert not (tmp_path / "b.json.gz").exists()
