import gzip
import json
import math

import numpy as np
import pytest

from dgnav.agent.graph_inputs import label_of, step_record, token_positions
from dgnav.agent.teacher import GeodesicTeacher
from dgnav.data.store import Benchmark
from dgnav.errors import ConfigError, DatasetError
from dgnav.mapping.topo_graph import TopoGraph
from dgnav.sim.navmesh import NavMesh
from dgnav.train.offline import CollectConfig, collect_rollouts, load_rollouts
from dgnav.train.relabel import (
    RelabelConfig,
    RelabelledStep,
    own_goal_agreement,
    recover_heading,
    relabel_goals,
    teacher_label,
)
from dgnav.train.relabel_units import PACK, with_relabelled
from dgnav.train.stage_a_training import PlannerTrainConfig
from dgnav.train.step_samples import StepSamples
from tests.conftest import make_scene


def walked_map(heading_rad: float):
    """Three visited nodes along a bent route and two ghosts around the last one."""
    g = TopoGraph()
    g.add_visited((1.0, 1.0))
    g.add_visited((3.0, 1.0), link_to=0)
    g.add_visited((3.5, 3.0), link_to=1)
    g.update(2, [(5.0, 3.0), (3.5, 4.2)], gamma_m=0.5, sources=[(2, 0), (2, 3)])
    position = (3.5, 3.0)
    return g, position, step_record(g, 2, position, heading_rad)


@pytest.mark.parametrize("heading_deg", [0.0, 37.0, -120.0, 179.0])
def test_token_positions_invert_the_position_features(heading_deg):
    g, position, rec = walked_map(math.radians(heading_deg))
    truth = np.concatenate([g.visited_positions(), g.ghost_positions()])
    assert np.allclose(token_positions(rec, position, math.radians(heading_deg)), truth, atol=1e-4)


@pytest.mark.parametrize("heading_deg", [0.0, 37.0, -120.0, 179.0])
def test_the_heading_is_recovered_from_the_visited_nodes(heading_deg):
    g, position, rec = walked_map(math.radians(heading_deg))
    got = recover_heading(rec, g.visited_positions(), start_heading_rad=0.3)
    assert abs((got - math.radians(heading_deg) + math.pi) % (2 * math.pi) - math.pi) < math.radians(0.25)
    assert recover_heading(rec, g.visited_positions()[:1], start_heading_rad=0.3) == 0.3  # at the start


def test_teacher_label_is_the_teachers_choice_on_the_map():
    nav = NavMesh.from_scene(make_scene())  # 6 x 4 m, no walls
    g, position, rec = walked_map(0.4)
    rec.position_xy = position
    ghosts = token_positions(rec, position, 0.4)[rec.num_visited:]
    for goal in [(5.5, 3.0), (3.5, 3.9), (3.4, 2.6)]:
        teacher = GeodesicTeacher(nav, goal)
        assert teacher_label(teacher, rec, ghosts) == label_of(rec, teacher.choose(g, position))
    assert teacher_label(GeodesicTeacher(nav, (3.4, 2.6)), rec, ghosts) == 0  # within 1.5 m: STOP


@pytest.fixture(scope="module")
def train_rollouts(smoke_benchmark, models, tmp_path_factory):
    root = smoke_benchmark[0]
    out = tmp_path_factory.mktemp("rollouts")
    cfg = CollectConfig(split="train", max_paths=4, shard_size=2, rollouts_per_path=2, max_planning_steps=4)
    return root, out, load_rollouts(collect_rollouts(root, out, *models, cfg, progress=False))


def test_relabelled_goals_are_labelled_for_their_goal_and_resume(train_rollouts, tmp_path):
    root, folder, rollouts = train_rollouts
    bench = Benchmark(root)
    episodes = {str(e.episode_id): e for e in bench.episodes("R2R_CE", "train")}
    cfg = RelabelConfig(goals_per_step=2, chunk_size=3)
    steps = relabel_goals(root, "R2R_CE", rollouts, tmp_path / "r", cfg, folder / "collection.json", progress=False)
    labelled = sum(rec.label >= 0 for r in rollouts for rec in r["records"])
    assert own_goal_agreement(tmp_path / "r") == (labelled, labelled)  # recorded headings: every label matches
    assert labelled < len(steps) <= 2 * labelled and sorted({(s.rollout, s.step) for s in steps})
    differ = 0
    for s in steps:
        r, rec = rollouts[s.rollout], rollouts[s.rollout]["records"][s.step]
        nav = bench.navmesh(episodes[r["episode_id"]].scene_id)
        d = nav.distance_to_goal(rec.position_xy, s.goal_xy)
        assert cfg.min_goal_m - 0.3 <= d <= cfg.max_goal_m + 0.5  # geodesic range (grid field vs estimate)
        ghosts = token_positions(rec, rec.position_xy, rec.heading_rad)[rec.num_visited:]
        assert s.label == teacher_label(GeodesicTeacher(nav, s.goal_xy), rec, ghosts)
        assert s.text and all(0 <= a < b <= len(s.text) for a, b, _ in s.subs) and s.progress_m >= 0
        differ += s.label != rec.label
    assert differ > 0  # the new goals change the teacher's answer at some recorded states
    chunks = sorted((tmp_path / "r").glob("chunk_*.json.gz"))
    assert len(chunks) == math.ceil(len(rollouts) / 3)
    kept = chunks[0].stat().st_mtime_ns
    chunks[-1].unlink()  # as if killed before the last chunk
    assert relabel_goals(root, "R2R_CE", rollouts, tmp_path / "r", cfg, folder / "collection.json",
                         progress=False) == steps
    assert chunks[0].stat().st_mtime_ns == kept and own_goal_agreement(tmp_path / "r") == (labelled, labelled)
    old = json.loads(gzip.decompress(chunks[0].read_bytes()))  # a chunk written up to fa00987: with branch_from
    old["steps"] = [s | {"branch_from": None} for s in old["steps"]]
    chunks[0].write_bytes(gzip.compress(json.dumps(old).encode()))
    assert relabel_goals(root, "R2R_CE", rollouts, tmp_path / "r", cfg, folder / "collection.json",
                         progress=False) == steps
    with pytest.raises(ConfigError, match="another config"):
        relabel_goals(root, "R2R_CE", rollouts, tmp_path / "r", RelabelConfig(chunk_size=3),
                      folder / "collection.json", progress=False)
    with pytest.raises(ConfigError, match="R2R_CE"):
        relabel_goals(root, "RxR_CE", rollouts, tmp_path / "x", cfg, progress=False)


def test_rollouts_of_other_episodes_are_relabelled_from_those_episodes(train_rollouts, tmp_path):
    from dataclasses import replace

    root, folder, rollouts = train_rollouts
    cfg = RelabelConfig(chunk_size=3)
    mine = [{**r, "episode_id": f"aug{r['episode_id']}"} for r in rollouts]  # as augmented paths' rollouts
    episodes = [replace(e, episode_id=f"aug{e.episode_id}") for e in Benchmark(root).episodes("R2R_CE", "train")]
    with pytest.raises(DatasetError, match="not among the given train episodes"):
        relabel_goals(root, "R2R_CE", mine, tmp_path / "a", cfg, progress=False)
    steps = relabel_goals(root, "R2R_CE", mine, tmp_path / "b", cfg, progress=False, episodes=episodes)
    same = relabel_goals(root, "R2R_CE", rollouts, tmp_path / "c", cfg, progress=False)
    assert steps and steps == same  # the same episodes under other ids: the same relabelled steps


def test_relabelled_steps_join_as_one_step_rollouts_in_packs(train_rollouts):
    _, _, rollouts = train_rollouts
    steps = [RelabelledStep(k % len(rollouts), 0, (0.0, 0.0), f"go to place {k}", 0, (), 0.5) for k in range(19)]
    joined, units = with_relabelled(rollouts, steps, share=1.0, seed=3)
    assert joined[:len(rollouts)] == rollouts and len(joined) == len(rollouts) + 19
    assert units[:len(rollouts)] == [[i] for i in range(len(rollouts))]
    packs = units[len(rollouts):]
    assert [len(p) for p in packs] == [PACK, PACK, 3]
    assert sorted(i for p in packs for i in p) == list(range(len(rollouts), len(joined)))
    new = joined[len(rollouts) + 4]
    src = rollouts[steps[4].rollout]["records"][0]
    assert new["instructions"] == ["go to place 4"] and new["records"][0].label == 0
    assert len(new["views"]) == src.num_visited and np.array_equal(new["records"][0].dist_m, src.dist_m)
    assert with_relabelled(rollouts, steps, share=1.0, seed=3)[1] == units  # the seed alone decides
    assert all(r["views_of"] == s.rollout for r, s in zip(joined[len(rollouts):], steps))
    half = with_relabelled(rollouts, steps, share=0.5, seed=3)[0]
    assert len(rollouts) < len(half) < len(joined)
    assert with_relabelled(rollouts, steps, share=0.0)[0] == rollouts
    # one share per step: the first ten kept as with 0.5 for all, the rest never
    per_step = with_relabelled(rollouts, steps, share=[0.5] * 10 + [0.0] * 9, seed=3)[0]
    place = [int(r["instructions"][0].split()[-1]) for r in half[len(rollouts):]]
    assert [int(r["instructions"][0].split()[-1]) for r in per_step[len(rollouts):]] == [k for k in place if k < 10]
    with pytest.raises(ConfigError, match="share"):
        with_relabelled(rollouts, steps, share=1.5)
    words = {t: np.ones((3, 384), np.float32) for r in joined for t in r["instructions"]}
    samples = StepSamples(joined, words, units=units)
    assert samples.unit_steps([len(rollouts)]) == [samples.steps_of[i][0] for i in packs[0]]
    inputs, labels = samples.batch(samples.unit_steps([len(rollouts) + 2]))
    assert inputs.words.shape[0] == 3 and labels.tolist() == [0, 0, 0]  # a pack: three steps, three instructions
    inputs, _ = samples.batch(samples.unit_steps([len(rollouts)]))  # a source's panoramas go in once
    sources = {joined[i]["views_of"] for i in packs[0]}
    assert len(sources) < PACK and len(inputs.views) == sum(rollouts[k]["records"][0].num_visited for k in sources)
    assert samples.describe_units([len(rollouts)]).count("#relabel") == PACK


def test_relabel_settings_are_validated_and_left_out_of_saved_configs_when_off():
    assert "relabel_share" not in PlannerTrainConfig().to_dict()
    assert PlannerTrainConfig(relabel_share=0.5).to_dict()["relabel_share"] == 0.5
    with pytest.raises(ConfigError, match="relabel_share"):
        PlannerTrainConfig(relabel_share=1.2)
    with pytest.raises(ConfigError, match="relabel"):
        PlannerTrainConfig(relabel_goals_per_step=0)
    with pytest.raises(ConfigError, match="min_goal_m"):
        RelabelConfig(min_goal_m=5.0, max_goal_m=2.0)


def test_collections_relabelled_together_write_what_each_writes_alone(train_rollouts, tmp_path):
    """relabel_collections groups the chunks of all collections by house (one worker, shared fields):
    the chunk files are byte for byte those of relabel_goals on each collection, and a folder
    relabelled from other rollouts is refused before anything is written."""
    from dataclasses import replace

    from dgnav.train.relabel import relabel_collections

    root, folder, rollouts = train_rollouts
    cfg = RelabelConfig(chunk_size=3)
    other = [{**r, "episode_id": f"aug{r['episode_id']}"} for r in rollouts[::-1]]  # another collection
    episodes = Benchmark(root).episodes("R2R_CE", "train")
    episodes += [replace(e, episode_id=f"aug{e.episode_id}") for e in episodes]
    alone = [relabel_goals(root, "R2R_CE", rs, tmp_path / "alone" / name, cfg, progress=False, episodes=episodes)
             for rs, name in ((rollouts, "a"), (other, "b"))]
    together = relabel_collections(root, "R2R_CE", [(rollouts, tmp_path / "both" / "a", None),
                                                    (other, tmp_path / "both" / "b", None)],
                                   cfg, workers=2, progress=False, episodes=episodes)
    assert together == alone and all(alone)
    for name in ("a", "b"):
        files = sorted(p.name for p in (tmp_path / "alone" / name).iterdir())
        assert files == sorted(p.name for p in (tmp_path / "both" / name).iterdir()) and len(files) > 2
        assert all((tmp_path / "alone" / name / f).read_bytes() == (tmp_path / "both" / name / f).read_bytes()
                   for f in files)
    with pytest.raises(ConfigError, match="another config"):
        relabel_collections(root, "R2R_CE", [(rollouts, tmp_path / "new", None), (other, tmp_path / "both" / "b",
                                                                                  folder / "collection.json")],
                            cfg, progress=False, episodes=episodes)
    assert not (tmp_path / "new").exists()


def test_walked_prefixes_are_the_walked_routes_of_each_prefix(room_with_wall):
    """WalkedPrefixes.upto(k) is walked_route of the first k + 1 positions, legs round the wall included."""
    from dgnav.train.relabel import WalkedPrefixes, walked_route

    nav = NavMesh.from_scene(room_with_wall)
    positions = np.array([[2.0, 1.0], [4.0, 1.0], [4.0, 1.0], [5.0, 3.0], [1.0, 3.5]])
    prefixes = WalkedPrefixes(nav, positions)
    for k in (3, 0, 1, 4, 2):  # out of order: the legs are computed once, whatever is asked first
        assert np.array_equal(prefixes.upto(k), walked_route(nav, positions[:k + 1])), k
    assert len(walked_route(nav, positions[:2])) > 2  # the first leg bends round the wall's end


def test_walked_legs_of_a_standstill_and_of_an_unreachable_position(split_room):
    """A move under 1 um adds no point; a move with no path adds its end alone (the route still gets there)."""
    from dgnav.train.relabel import walked_leg

    nav = NavMesh.from_scene(split_room)
    a = np.array([1.0, 2.0])
    assert walked_leg(nav, a, a.copy()).shape == (0, 2)
    assert walked_leg(nav, a, np.array([5.0, 2.0])).tolist() == [[5.0, 2.0]]  # beyond the dividing wall


def test_chunk_size_must_be_positive():
    with pytest.raises(ConfigError, match="chunk_size"):
        RelabelConfig(chunk_size=0)


def test_relabelled_goals_are_at_least_min_goal_m_away(train_rollouts, tmp_path):
    """Goals are drawn among nodes min_goal_m-max_goal_m of geodesic distance from the agent: with
    min_goal_m = 4 m, none is nearer (up to the grid field against the fast estimate, 0.3 m)."""
    root, _, rollouts = train_rollouts
    bench = Benchmark(root)
    episodes = {str(e.episode_id): e for e in bench.episodes("R2R_CE", "train")}
    cfg = RelabelConfig(min_goal_m=4.0, max_goal_m=12.0, chunk_size=3)
    steps = relabel_goals(root, "R2R_CE", rollouts, tmp_path / "r", cfg, progress=False)
    assert len(steps) > 10
    for s in steps:
        rec = rollouts[s.rollout]["records"][s.step]
        nav = bench.navmesh(episodes[rollouts[s.rollout]["episode_id"]].scene_id)
        assert 4.0 - 0.3 <= nav.distance_to_goal(rec.position_xy, s.goal_xy) <= 12.0 + 0.5
