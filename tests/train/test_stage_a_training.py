import math
from dataclasses import replace

import numpy as np
import pytest
import torch

from dgnav.agent.map_agent import MapAgentConfig, run_episode
from dgnav.agent.policies import PlannerPolicy, RandomGhostPolicy, RecordingTeacher
from dgnav.agent.teacher import GeodesicTeacher
from dgnav.errors import ConfigError, DgnavError
from dgnav.model.batch import collate
from dgnav.model.policy import DGNavPlanner, PlannerConfig, load_planner
from dgnav.model.view_encoder import ViewEncoder, ViewEncoderConfig
from dgnav.sim.env import EnvConfig, NavEnv
from dgnav.sim.navmesh import NavMesh
from dgnav.sim.world import WorldConfig
from dgnav.train.stage_a_training import PlannerTrainConfig, train_planner
from dgnav.train.step_metrics import evaluate_steps
from dgnav.train.step_samples import StepSamples
from tests.agent.test_map_agent import Episode, FanWaypoints
from tests.conftest import make_scene

PLANNER = PlannerConfig(hidden=32, heads=4, graph_layers=1, text_layers=1, pano_layers=1, view_dim=8, dropout=0.0)


@pytest.fixture(scope="module")
def rollouts():
    """Recorded teacher rollouts in an empty room, goals left and right (so the words matter)."""
    torch.manual_seed(0)
    encoder = ViewEncoder(ViewEncoderConfig(channels=(4,), feature_dim=8)).eval()
    scene = make_scene()
    nav = NavMesh.from_scene(scene)
    env = NavEnv(scene, EnvConfig(world=WorldConfig(resolution_px=8)))
    out = []
    for k, goal in enumerate([(5.0, 2.0), (1.0, 3.5), (5.0, 2.0), (1.0, 3.5)]):
        ep = Episode()
        ep.goal_xy, ep.episode_id = goal, f"e{k}"
        policy = RecordingTeacher(GeodesicTeacher(nav, goal), encoder, deviation_p=0.3 * (k % 2),
                                  rng=np.random.default_rng(k))
        rec = run_episode(env, ep, FanWaypoints(), policy, MapAgentConfig(max_planning_steps=6),
                          np.random.default_rng(k))
        out.append({"episode_id": ep.episode_id, "goal_xy": goal, "instructions": ["right" if goal[0] > 3 else "left"],
                    "views": policy.stacked().astype(np.float32), "records": policy.records, "record": rec})
    env.close()
    return out, encoder


def words():
    rng = np.random.default_rng(0)
    return {"right": rng.normal(size=(3, 384)).astype(np.float32), "left": rng.normal(size=(4, 384)).astype(np.float32)}


def test_recorded_labels_are_the_teachers_choices(rollouts):
    data, _ = rollouts
    first = data[0]
    assert len(first["records"]) == first["record"].planning_steps
    assert first["views"].shape == (first["record"].num_visited, 12, 8)
    labels = [r.label for r in first["records"]]
    assert labels[-1] == 0 and all(lab > 0 for lab in labels[:-1])  # ghosts, then STOP at the goal


@torch.no_grad()
def steps_one_at_a_time(model, data) -> list[list[torch.Tensor]]:
    """The planner's logits on every recorded step of each rollout, each step alone (no padding,
    no StepSamples): what evaluate_steps should agree with."""
    model.eval()
    return [[model(collate([r], [ro["views"]], [words()[ro["instructions"][0]]])[0])["logits"][0]
             for r in ro["records"]] for ro in data]


def test_train_planner_offline_and_act_with_it(rollouts, tmp_path):
    data, encoder = rollouts
    samples = StepSamples(data, words())
    cfg = PlannerTrainConfig(epochs=3, rollouts_per_batch=2, lr=1e-2, planner=PLANNER)
    history = train_planner(samples, samples, tmp_path, cfg, progress=False)
    assert len(history["epochs"]) == 3 and all(math.isfinite(r["train_loss"]) for r in history["epochs"])
    assert history["epochs"][-1]["train_loss"] < history["epochs"][0]["train_loss"]
    model = load_planner(tmp_path / "planner.pt")
    logits = steps_one_at_a_time(model, data)
    chosen = [[int(x.argmax()) for x in ro] for ro in logits]
    pairs = [(x, r.label) for ro, lo in zip(data, logits) for r, x in zip(ro["records"], lo)]
    loss = np.mean([-float(torch.log_softmax(x, -1)[label]) for x, label in pairs])
    accuracy = np.mean([int(x.argmax()) == label for x, label in pairs])
    stop_recall = np.mean([int(x.argmax()) == 0 for x, label in pairs if label == 0])
    assert any(c > 0 for cs in chosen for c in cs)  # it picks ghosts too: their token indices are checked
    last = history["epochs"][-1]
    assert (last["val_loss"], last["val_accuracy"], last["val_stop_recall"]) == pytest.approx(
        (loss, accuracy, stop_recall), abs=1e-5)
    again = evaluate_steps(model, samples)
    assert (again["loss"], again["accuracy"], again["stop_recall"]) == pytest.approx((loss, accuracy, stop_recall),
                                                                                     abs=1e-5)
    # the trained planner drives the map agent: from the rollouts' start with a rollout's words, its
    # moves are the planner's choices on that rollout's recorded steps while they follow the teacher's
    ends = []
    for k in (0, 1):  # "right", "left"
        scene = make_scene()
        env = NavEnv(scene, EnvConfig(world=WorldConfig(resolution_px=8)))
        policy = PlannerPolicy(model, encoder, words()[data[k]["instructions"][0]])
        rec = run_episode(env, Episode(), FanWaypoints(), policy,
                          MapAgentConfig(max_planning_steps=2), np.random.default_rng(0))
        env.close()
        for t, (r, token) in enumerate(zip(data[k]["records"], chosen[k])):
            own = -1 if token == 0 else r.ghost_ids[token - 1 - r.num_visited]
            assert rec.actions[t] == own, f"rollout {k}, step {t + 1}"
            if token != r.label or t + 1 == len(rec.actions):
                break  # off the recorded route from here, or the episode is over
        # called_stop is the STOP action, the planner's own or forced when the budget runs out: the
        # end reason tells them apart
        assert rec.called_stop and rec.planning_steps == len(rec.actions)
        assert rec.end_reason == ("stop" if rec.actions[-1] == -1 else "budget")
        assert rec.end_reason == "stop" or rec.planning_steps == 2
        assert 0.0 <= min(rec.stop_probs) <= max(rec.stop_probs) <= 1.0 and len(policy.views) == rec.num_visited
        ends.append(rec.end_reason)
    assert ends == ["budget", "stop"]  # "right": on to a ghost at the last step; "left": STOP at once


def test_each_rollout_draws_one_of_its_paths_instructions_per_epoch(rollouts):
    data, _ = rollouts
    extra = {t: np.full((3, 384), k, np.float32) for k, t in enumerate(["own b", "alt a", "alt b"], start=100)}
    data = [{**data[0], "instructions": ["right", "own b"]}] + data[1:]  # a path with two instructions
    samples = StepSamples(data, words() | extra, {data[0]["episode_id"]: ["alt a", "alt b"]})
    own = list(samples.words)  # before any draw: each path's first instruction
    assert own[0] is samples.options[0][0] and float(own[0][0, 0]) == float(words()["right"][0, 0])
    drawn = set()
    for epoch in range(20):
        samples.draw_instructions(seed=0, epoch=epoch)
        drawn.add("right" if samples.words[0] is own[0] else float(samples.words[0][0, 0]))
        assert all(samples.words[i] is own[i] for i in range(1, len(data)))  # one instruction, no alternatives
        first = samples.words[0]
        samples.draw_instructions(seed=0, epoch=epoch)  # a resumed epoch draws the same
        assert samples.words[0] is first
    assert drawn == {"right", 100.0, 101.0, 102.0}


def test_the_log_holds_the_omegas_in_use_and_the_annealed_dropout(rollouts, tmp_path):
    data, _ = rollouts
    samples = StepSamples(data, words())
    anneal = replace(PLANNER, use_esem=False, geo_dropout_p=0.3)
    for epochs, expected in ((3, [0.0, 0.15, 0.3]), (1, [0.3])):  # one epoch: at p, not at 0
        cfg = PlannerTrainConfig(epochs=epochs, planner=anneal, geo_anneal=True)
        rows = train_planner(samples, samples, tmp_path / str(epochs), cfg, progress=False)["epochs"]
        assert [r["geo_dropout_p"] for r in rows] == pytest.approx(expected)
        omegas = sorted(k for k in rows[0] if k.startswith("omega"))
        assert omegas == [f"omega_inst_l{k}" for k in range(PLANNER.graph_layers)]  # E_sem is off: not logged


def test_pointer_targets_are_the_drawn_instructions_current_sub_instruction(rollouts, tmp_path, monkeypatch):
    data, _ = rollouts
    assert all(r.position_xy is not None for r in data[0]["records"])  # the recording teacher keeps them
    n = len(data[0]["records"])
    progress = [0.0] + [3.0] * (n - 1)  # the start, then past the first event
    first = {**data[0], "progress_m": progress}
    alt = {"alt": np.full((5, 384), 1.0, np.float32)}
    subs = {"alt": np.array([[1, 3, 0.0], [3, 5, 9.0]])}  # word pieces [1, 3) happen at 0 m, [3, 5) at 9 m
    samples = StepSamples([first] + data[1:], words() | alt, {first["episode_id"]: ["alt"]}, sub_instructions=subs)
    steps = samples.rollout_steps([0])
    assert samples.pointer_targets(steps).tolist() == [[-1, -1]] * n  # its own instruction: none known
    for epoch in range(20):  # until the path draws its paraphrase
        samples.draw_instructions(0, epoch)
        if samples.drawn[0] == 1:
            break
    assert samples.texts[0][samples.drawn[0]] == "alt"
    assert samples.pointer_targets(steps).tolist() == [[1, 3]] + [[3, 5]] * (n - 1)
    assert samples.pointer_targets(samples.rollout_steps([1])).tolist()[0] == [-1, -1]  # no progress recorded
    cfg = PlannerTrainConfig(epochs=1, planner=replace(PLANNER, sub_instruction_pointer=True), pointer_weight=0.5)
    assert cfg.to_dict()["pointer_weight"] == 0.5 and "pointer_weight" not in PlannerTrainConfig().to_dict()
    history = train_planner(samples, samples, tmp_path / "ptr", cfg, progress=False)
    assert math.isfinite(history["epochs"][-1]["val_loss"])

    # under torchrun each term's mean is weighed by this rank's share of the global batch's items
    from dgnav.train import distributed
    from dgnav.train.stage_a_loss import StageALoss

    model = DGNavPlanner(cfg.planner).eval()  # eval: no dropout, the same loss at every call
    units = list(range(len(samples.units)))
    spans = samples.pointer_targets(samples.unit_steps(units))
    terms = {w: float(StageALoss(model, samples, replace(cfg, pointer_weight=w))(units).detach()) for w in (0.0, 0.5)}
    asked = []
    monkeypatch.setattr(distributed, "share_factors", lambda counts: asked.append(counts) or [3.0, 0.5])
    weighed = float(StageALoss(model, samples, cfg)(units).detach())
    assert asked == [[len(spans), int((spans[:, 0] >= 0).sum())]] and 0 < asked[0][1] < asked[0][0]
    assert weighed == pytest.approx(3 * terms[0.0] + 0.5 * (terms[0.5] - terms[0.0]), rel=1e-5)
    with pytest.raises(ConfigError, match="pointer_weight"):
        PlannerTrainConfig(pointer_weight=-1.0)


def test_a_planner_saved_before_text_layer_existed_reads_minilms_last_layer(tmp_path):
    from dgnav.checkpoint import save_checkpoint
    from dgnav.model.policy import DGNavPlanner

    model = DGNavPlanner(PLANNER)
    old_config = {k: v for k, v in PLANNER.to_dict().items() if k != "text_layer"}
    save_checkpoint(tmp_path / "old.pt", {"kind": "planner", "model": model.state_dict(), "model_config": old_config,
                                          "step": 0})
    assert load_planner(tmp_path / "old.pt").config.text_layer == -1
    save_checkpoint(tmp_path / "new.pt", {"kind": "planner", "model": model.state_dict(),
                                          "model_config": PLANNER.to_dict(), "step": 0})
    assert load_planner(tmp_path / "new.pt").config.text_layer == PLANNER.text_layer == 0


# an epoch of skipped batches steps the schedule on purpose: torch's order warning is not raised
@pytest.mark.filterwarnings("error:Detected call of `lr_scheduler.step\\(\\)` before")
def test_non_finite_losses_stop_the_run_naming_episodes(rollouts, tmp_path, monkeypatch):
    data, _ = rollouts
    samples = StepSamples(data, words())
    import dgnav.train.stage_a_loss as objective

    monkeypatch.setattr(objective.F, "cross_entropy", lambda *a, **k: torch.tensor(float("nan"), requires_grad=True))
    with pytest.raises(DgnavError, match="non-finite losses in a row.*episodes e"):
        train_planner(samples, samples, tmp_path, PlannerTrainConfig(epochs=2, rollouts_per_batch=1, planner=PLANNER),
                      progress=False)


def test_random_policy_chooses_ghosts_or_stop():
    from dgnav.mapping.topo_graph import TopoGraph

    g = TopoGraph()
    g.add_visited((0.0, 0.0))
    g.update(0, [(1.0, 0.0), (0.0, 1.0)], 0.5)
    picks = {RandomGhostPolicy(np.random.default_rng(s)).decide(g, 0, (0, 0), 0.0)[0] for s in range(30)}
    assert picks == {0, 1, None}


def test_select_best_keeps_the_lowest_validation_loss(rollouts, tmp_path):
    data, _ = rollouts
    samples = StepSamples(data, words())
    cfg = PlannerTrainConfig(epochs=3, rollouts_per_batch=2, lr=1e-3, planner=PLANNER, select_best=True)
    history = train_planner(samples, samples, tmp_path, cfg, progress=False)
    losses = [r["val_loss"] for r in history["epochs"]]
    assert history["best"]["epoch"] == 1 + losses.index(min(losses))
    from dgnav.checkpoint import load_checkpoint

    assert load_checkpoint(tmp_path / "planner.pt")["step"] == history["best"]["epoch"]


def test_recorded_steps_tell_whose_label_goes_back(rollouts):
    data, _ = rollouts
    samples = StepSamples(data, words())
    back = torch.tensor([data[i]["records"][j].goes_back for i, j in samples.index])

    def left_on_the_map(records, j):  # the other reading: the labelled ghost was on the map a step ago
        rec = records[j]
        g = rec.label - 1 - rec.num_visited
        return j > 0 and 0 <= g and rec.ghost_ids[g] in records[j - 1].ghost_ids
    assert back.tolist() == [left_on_the_map(data[i]["records"], j) for i, j in samples.index]
    assert 0 < int(back.sum()) < len(samples)  # the deviating rollouts go back at least once


def test_augmented_paths_are_checked_and_left_out_of_saved_configs_at_zero():
    assert "augment_paths" not in PlannerTrainConfig().to_dict()
    assert PlannerTrainConfig(augment_paths=5).to_dict()["augment_paths"] == 5
    with pytest.raises(ConfigError, match="augment_paths must be >= 0"):
        PlannerTrainConfig(augment_paths=-1)
