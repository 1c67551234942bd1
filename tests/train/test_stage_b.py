import numpy as np
import pytest
import torch

from dgnav.checkpoint import load_checkpoint
from dgnav.errors import ConfigError
from dgnav.model.policy import DGNavPlanner
from dgnav.model.view_encoder import ViewEncoder, ViewEncoderConfig
from dgnav.train.stage_b import DAggerConfig, dagger
from tests.agent.test_map_agent import Episode, FanWaypoints
from tests.conftest import make_scene
from tests.train.test_stage_a_training import PLANNER


class Bench:
    """The two things dagger() asks of a benchmark, for the hand-built room."""

    def __init__(self):
        from dgnav.sim.navmesh import NavMesh

        self.spec = make_scene()
        self.nav = NavMesh.from_scene(self.spec)

    def scenes(self, ids):
        return {"test_room": self.spec}

    def navmesh(self, scene_id):
        return self.nav


def episodes():
    out = []
    for k, goal in enumerate([(5.0, 2.0), (1.0, 3.5), (4.0, 0.8)]):
        e = Episode()
        e.episode_id, e.goal_xy = f"e{k}", goal
        e.instruction = type("I", (), {"instruction_text": f"go {k}"})()
        out.append(e)
    return out


def words_of(texts):
    return [np.full((2, 384), float(t[-1]), np.float32) for t in texts]


def run(out_dir, iterations=3, kill_after=None, monkeypatch=None, val_every=0, rollout_envs=4, precision="fp32"):
    torch.manual_seed(0)
    planner = DGNavPlanner(PLANNER)
    encoder = ViewEncoder(ViewEncoderConfig(channels=(4,), feature_dim=8)).eval()
    cfg = DAggerConfig(iterations=iterations, episodes_per_iter=2, decay=1, updates_per_iter=2, batch_size=4,
                       max_planning_steps=5, val_every=val_every, val_episodes=2, rollout_envs=rollout_envs)
    if kill_after is not None:
        import dgnav.checkpoint as ck

        real, calls = ck.save_checkpoint, []

        def dies(path, state):
            calls.append(path)
            if len(calls) > kill_after:
                raise KeyboardInterrupt
            real(path, state)

        monkeypatch.setattr(ck, "save_checkpoint", dies)
    return dagger(planner, encoder, lambda s: FanWaypoints(), Bench(), episodes(), words_of, out_dir, cfg,
                  progress=False, val_episodes=episodes(), precision=precision)


def test_dagger_schedule_and_history(tmp_path):
    history = run(tmp_path)
    its = history["iterations"]
    assert [r["sample_ratio"] for r in its] == pytest.approx([0.75, 0.5625, 0.421875])
    assert all(r["steps"] > 0 for r in its)
    assert (tmp_path / "planner.pt").exists() and (tmp_path / "dagger_history.json").exists()


def test_batched_rollouts_give_the_rollouts_of_one_environment(tmp_path):
    one = run(tmp_path / "one", iterations=2, rollout_envs=1, val_every=1)
    three = run(tmp_path / "three", iterations=2, rollout_envs=3, val_every=1)
    keys = ("steps", "train_sr", "val_sr", "val_spl")
    assert [[r[k] for k in keys] for r in one["iterations"]] == [[r[k] for k in keys] for r in three["iterations"]]
    assert [r["loss"] for r in one["iterations"]] == pytest.approx([r["loss"] for r in three["iterations"]], abs=1e-5)


def test_dagger_resumes_at_the_next_iteration(tmp_path, monkeypatch):
    with pytest.raises(KeyboardInterrupt):
        run(tmp_path / "c", kill_after=1, monkeypatch=monkeypatch)
    monkeypatch.undo()
    with pytest.raises(ConfigError, match=r"another DAgger config \(differs at iterations\)"):
        run(tmp_path / "c", iterations=2)  # another config in the killed run's folder
    straight = run(tmp_path / "a")
    with pytest.raises(KeyboardInterrupt):
        run(tmp_path / "b", kill_after=1, monkeypatch=monkeypatch)
    monkeypatch.undo()
    assert load_checkpoint(tmp_path / "b" / "dagger_last.pt")["step"] == 1
    resumed = run(tmp_path / "b")
    assert [r["loss"] for r in resumed["iterations"]] == [r["loss"] for r in straight["iterations"]]
    a = load_checkpoint(tmp_path / "a" / "planner.pt")["model"]
    b = load_checkpoint(tmp_path / "b" / "planner.pt")["model"]
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_dagger_keeps_the_best_checkpoint_by_val_spl(tmp_path):
    history = run(tmp_path, iterations=3, val_every=2)
    its = history["iterations"]
    assert ["val_spl" in r for r in its] == [False, True, True]  # every 2nd iteration and the last
    best = max((r for r in its if "val_spl" in r), key=lambda r: r["val_spl"])
    assert history["best"] == {"iteration": best["iteration"], "val_spl": best["val_spl"]}
    final, kept = load_checkpoint(tmp_path / "planner.pt"), load_checkpoint(tmp_path / "dagger_best.pt")
    assert final["step"] == best["iteration"]
    assert all(torch.equal(final["model"][k], kept["model"][k]) for k in kept["model"])


def test_dagger_takes_the_precision_and_refuses_bf16_on_the_cpu(tmp_path):
    """bf16 reaches the rollouts' planner and the updates (autocast on CUDA); on the CPU it is refused
    before anything runs, where it used to be ignored."""
    with pytest.raises(ConfigError, match="'bf16' autocasts on CUDA only"):
        run(tmp_path, precision="bf16")
    assert not list(tmp_path.iterdir())


def test_the_ndtw_teacher_follows_the_dense_ground_truth_as_in_stage_a(tmp_path, monkeypatch):
    import dgnav.train.stage_b as stage_b
    from dgnav.agent.teacher import GeodesicTeacher

    followed = {}

    def recording(policy, navmesh, episode, reference_xy=None):
        followed[episode.episode_id] = (policy, reference_xy)
        return GeodesicTeacher(navmesh, episode.goal_xy)

    monkeypatch.setattr(stage_b, "make_teacher", recording)
    torch.manual_seed(0)
    cfg = DAggerConfig(iterations=1, episodes_per_iter=3, updates_per_iter=1, batch_size=4, max_planning_steps=3,
                       val_every=0, teacher="ndtw")
    dense = {"e0": np.array([[1.0, 1.0], [5.0, 2.0]]), "e2": np.array([[1.0, 1.0], [4.0, 0.8]])}
    dagger(DGNavPlanner(PLANNER), ViewEncoder(ViewEncoderConfig(channels=(4,), feature_dim=8)).eval(),
           lambda s: FanWaypoints(), Bench(), episodes(), words_of, tmp_path, cfg, progress=False, references=dense)
    assert sorted(followed) == ["e0", "e1", "e2"]
    assert followed["e0"][0] == "ndtw" and followed["e0"][1] is dense["e0"] and followed["e2"][1] is dense["e2"]
    assert followed["e1"][1] is None  # not in the references: its own reference path
