"""Evaluation stages' table notes, on hand-made inputs."""

import math
from types import SimpleNamespace

import pytest
import torch

import dgnav.stages.evaluation as evaluation
from dgnav.model.graph_transformer import NodeGate
from dgnav.stages import node_gate_means, node_gate_note, node_gate_values


def test_the_node_gate_starts_at_sigmoid_minus_8_and_its_value_is_what_it_multiplies_by():
    gate = NodeGate(8)
    v = torch.randn(2, 3, 8)
    assert torch.allclose(gate.value(v), torch.full((2, 3, 8), 1 / (1 + math.exp(8))))
    with torch.no_grad():
        gate.mlp[-1].bias.fill_(0.0)
    assert torch.allclose(gate(v), v * 1.5)  # sigmoid(0) = 0.5


def test_the_gate_note_says_which_gates_did_not_move():
    start = 1 / (1 + math.exp(8))
    note = node_gate_note({"gating": start * 1.1, "gating_dropout": start * 3})
    assert "gating 3.69e-04 (not moved" in note and "gating_dropout 1.01e-03." in note
    assert node_gate_note({}) == ""


def test_the_power_note_reads_folders_and_takes_a_trained_rows_first_seed(tmp_path):
    import json

    from dgnav.stages import power_note_of

    def folder(name, srs):
        (tmp_path / name).mkdir()
        (tmp_path / name / "records.jsonl").write_text("".join(
            json.dumps({"episode_id": str(k), "trajectory_id": str(k), "scene_id": f"h{k % 2}",
                        "metrics": {"SR": s}}) + "\n" for k, s in enumerate(srs)))
        return tmp_path / name

    ref = [folder("a0", [1, 0] * 10), folder("a1", [0] * 20)]  # a trained row: its folders by seed
    other = folder("b", [1, 1, 0, 0] * 5)
    note = power_note_of(ref, [ref, other])  # the reference row itself is left out
    assert "20 episodes, 20 paths, 2 houses" in note and "points" in note
    assert note == power_note_of(ref[0], [other])


def test_the_paired_note_compares_each_row_with_the_reference_within_each_seed(tmp_path):
    import json

    from dgnav.stages import paired_note

    def folder(name, srs):
        (tmp_path / name).mkdir()
        (tmp_path / name / "records.jsonl").write_text("".join(
            json.dumps({"episode_id": str(k), "trajectory_id": str(k), "scene_id": f"h{k % 2}",
                        "metrics": {"SR": s, "SPL": s, "nDTW": 0.5, "NE": 3 - s}}) + "\n" for k, s in enumerate(srs)))
        return tmp_path / name

    ref = [folder("ref0", [0] * 20), folder("ref1", [1] * 20)]
    better = [folder("b0", [1] * 10 + [0] * 10), folder("b1", [1] * 20)]
    note = paired_note(("the reference", ref), {"better": better}, (0, 1))
    assert note.startswith("SR minus the reference, paired over paths (each training seed, then each episode's SR "
                           "averaged over the seeds;")
    assert "better +50.00 [" in note and "(seed 0)" in note  # seed 0: 10 of 20 won
    assert "better +0.00 [+0.00, +0.00], p 1.0000 (seed 1)" in note  # seed 1: identical
    assert "better +25.00 [" in note and "(mean of the 2 seeds)" in note  # per episode: 1 or 0.5 against 0.5
    assert "(seed" not in paired_note(("the reference", ref[:1]), {"better": better[:1]}, (0,))
    assert "left out" not in note
    short = [folder("s0", [1] * 18)]  # an evaluation that holds 18 of the 20 episodes
    assert "(on the 18 episodes both hold; 2 of one run only left out)" in paired_note(
        ("the reference", ref[:1]), {"short": short}, (0,))


def test_evaluate_many_evaluates_every_row_at_every_seed_in_seed_order(tmp_path, monkeypatch):
    import json

    import dgnav.stages.evaluation as evaluation

    calls = []

    def fake_evaluate_run(profile, name, gamma=None, **kwargs):  # one folder per planner and row
        calls.append((name, gamma))
        folder = tmp_path / f"{name}_{gamma}"
        folder.mkdir()
        sr = 1.0 if name.endswith("seed1") else 0.0
        (folder / "records.jsonl").write_text("".join(
            json.dumps({"episode_id": str(k), "trajectory_id": str(k), "scene_id": "h", "gammas": [gamma, None],
                        "metrics": {"SR": sr}}) + "\n" for k in range(4)))
        return {"episodes": 4, "paths": 4, "houses": 1, "SR": {"mean": 100 * sr}}, folder

    monkeypatch.setattr(evaluation, "evaluate_run", fake_evaluate_run)
    out = evaluation.evaluate_many("quick", "dgnav_reading", {"low": 0.25, "high": 0.5}, seeds=(0, 1))
    assert calls == [("dgnav_reading", 0.25), ("dgnav_reading_seed1", 0.25),
                     ("dgnav_reading", 0.5), ("dgnav_reading_seed1", 0.5)]
    assert [d.name for d in out["low"]["dirs"]] == ["dgnav_reading_0.25", "dgnav_reading_seed1_0.25"]
    assert out["high"]["gammas"] == [0.5] * 8  # every step of both seeds, the None left out
    assert out["low"]["summary"]["SR"] == {"mean": 50.0, "std": pytest.approx(70.7107, abs=1e-4), "seeds": 2}

class _Val:
    """Stage A samples stand-in: rollout i has 2 graph tokens, the second one padding when i is odd."""

    def __init__(self, n):
        self.rollouts, self.calls = list(range(n)), []

    def rollout_batch(self, ids):
        ids = list(ids)
        self.calls.append(ids)
        node_type = torch.tensor([[1, 3 if i % 2 else 2] for i in ids])  # NODE_PAD = 3
        return SimpleNamespace(node_type=node_type, ids=torch.tensor(ids, dtype=torch.float)), None

    def to(self, device):
        return self


class _Planner:
    """Gate = identity on tokens whose value is the rollout id (padding tokens hold -1)."""

    def __init__(self, gated=True):
        self.graph = SimpleNamespace(gate=SimpleNamespace(value=lambda v: v) if gated else None)

    def input_tokens(self, x):
        v = x.ids[:, None, None].repeat(1, 2, 3)  # (B, N=2, D=3)
        v[x.node_type == 3] = -1.0
        return "words", "word_valid", "pooled", v

    def eval(self):
        return self


def _expected(n):
    return torch.tensor([float(i) for i in range(n) for _ in range(3 if i % 2 else 6)])


def test_node_gate_values_takes_the_first_rollouts_real_tokens_in_batches_of_16():
    val = _Val(40)
    values = node_gate_values(_Planner(), val, rollouts=20)
    assert val.calls == [list(range(16)), list(range(16, 20))]
    assert torch.equal(values, _expected(20))  # no padding (-1), nothing past rollout 19
    few = _Val(5)
    assert torch.equal(node_gate_values(_Planner(), few), _expected(5)) and few.calls == [list(range(5))]
    assert node_gate_values(_Planner(), _Val(0)).numel() == 0


def test_node_gate_means_passes_its_rollouts_on_and_leaves_ungated_planners_out(monkeypatch):
    import dgnav.model.policy as policy

    val = _Val(40)
    monkeypatch.setattr(evaluation, "RunPaths", lambda profile: SimpleNamespace(planner=lambda name: name))
    monkeypatch.setattr(evaluation, "stage_a_samples", lambda *a, **k: (None, val))
    monkeypatch.setattr(policy, "load_planner", lambda path, device: _Planner(gated=path == "gating"))
    means = node_gate_means("quick", ["gating", "dgnav"], rollouts=4, device="cpu")
    assert means == {"gating": float(_expected(4).mean())}


def test_the_gate_note_counts_a_gate_that_shrank_as_moved():
    start = 1 / (1 + math.exp(8))
    assert "not moved" not in node_gate_note({"gating": start / 3})
    assert "not moved" in node_gate_note({"gating": start * 0.6})


def test_an_evaluations_folder_name_holds_every_setting_that_changes_its_records():
    """eval_tag: the subset size (_n<k>), the episode seed (_seed<k>), shuffled words and the teacher
    what-ifs each get their own folder; defaults add nothing (folders made before an option still match)."""
    from dgnav.mapping.adaptive import GammaConfig
    from dgnav.stages import eval_tag

    fixed = GammaConfig()
    assert eval_tag("R2R_CE", "val_unseen", fixed) == "R2R_CE_val_unseen_fixed0.5_learned"
    assert eval_tag("R2R_CE", "val_unseen", fixed, max_episodes=50, seed=2) == \
        "R2R_CE_val_unseen_fixed0.5_learned_n50_seed2"
    assert eval_tag("RxR_CE", "test", fixed, "oracle", shuffle=True, teacher_shadow=True, teacher_first=2,
                    teacher_mix=0.25) == "RxR_CE_test_fixed0.5_oracle_shuffled_shadow_teacher_first2_teacher_mix0.25"


def test_sigma_stats_live_beside_the_profiles_runs_one_file_per_dispersion_mode():
    from pathlib import Path

    from dgnav.stages import sigma_stats_path

    assert sigma_stats_path("smoke") == Path("runs/smoke/sigma_stats.json")
    assert sigma_stats_path("smoke", "circular") == Path("runs/smoke/sigma_stats_circular.json")


def test_evaluate_run_claims_its_settings_and_files_a_baseline_under_its_policy(tmp_path, monkeypatch):
    """evaluate_run passes seed, subset and shuffle on to the evaluation, names the folder with
    eval_tag, files a non-planner policy under eval/<policy>/ (not under the planner's name) and
    writes summary.json and leaderboard.json there."""
    import json
    from pathlib import Path

    import dgnav.eval.evaluate as ev

    monkeypatch.chdir(tmp_path)
    (tmp_path / "runs" / "smoke" / "benchmark").mkdir(parents=True)
    (tmp_path / "runs" / "smoke" / "benchmark" / "manifest.json").write_text("{}")
    seen = {}

    class Spec:
        def __init__(self, profile, policy, name, waypoints, device, precision):
            seen["spec"] = (profile, policy, name, waypoints)

        def fingerprint(self):
            return {"predictor": "sha-p"}

    def fake_parallel(bench_root, out_dir, config, make_models, workers, progress, fingerprint, lockstep):
        seen.update(bench=Path(bench_root), out=Path(out_dir), config=config, fingerprint=fingerprint)
        Path(out_dir).mkdir(parents=True)
        return {"episodes": 0}

    monkeypatch.setattr(evaluation, "ModelSpec", Spec)
    monkeypatch.setattr(ev, "evaluate_parallel", fake_parallel)
    summary, out = evaluation.evaluate_run("smoke", "dgnav", policy="random", shuffle=True, max_episodes=4, seed=2,
                                           device="cpu", progress=False)
    assert out == Path("runs/smoke/eval/random/R2R_CE_val_unseen_fixed0.5_learned_shuffled_n4_seed2") == seen["out"]
    assert seen["bench"] == Path("runs/smoke/benchmark") and seen["fingerprint"] == {"predictor": "sha-p"}
    assert seen["spec"] == ("smoke", "random", "dgnav", "learned")
    config = seen["config"]
    assert (config.policy, config.seed, config.max_episodes, config.shuffle_instructions) == ("random", 2, 4, True)
    assert json.loads((out / "summary.json").read_text()) == summary == {"episodes": 0}
    assert (out / "leaderboard.json").exists()


def test_differing_traces_stops_at_the_first_episode_whose_maps_differ(monkeypatch):
    """The first episode (of at most ``tries``) whose traces under the gamma rows build different maps;
    the last one tried when none do."""
    def trace(ghost_y):
        return {"step_snapshots": [{"visited": [[0, 0]], "ghosts": [{"position": [1.0, ghost_y]}]}]}

    maps = {("1", "a"): 1.0, ("1", "b"): 1.0, ("2", "a"): 1.0, ("2", "b"): 2.0, ("3", "a"): 1.0, ("3", "b"): 3.0}
    tried = []

    def fake_trace(profile, name, episode_id, gamma, **kwargs):
        tried.append(episode_id)
        return trace(maps[episode_id, gamma])

    monkeypatch.setattr(evaluation, "trace_episode", fake_trace)
    episode, traces = evaluation.differing_traces("smoke", "dgnav", ["1", "2", "3"], {"fixed": "a", "dynamic": "b"})
    assert episode == "2" and tried == ["1", "1", "2", "2"]
    assert traces["dynamic"]["step_snapshots"][0]["ghosts"][0]["position"] == [1.0, 2.0]
    assert evaluation.differing_traces("smoke", "dgnav", ["1", "2", "3"], {"fixed": "a", "dynamic": "b"},
                                       tries=1)[0] == "1"  # none of those tried differ: the last one
