import json

import pytest

from dgnav.agent.teacher_eval import oracle_factory
from dgnav.data.store import Benchmark
from dgnav.errors import ConfigError
from dgnav.eval.evaluate import EvalConfig, Models, evaluate
from dgnav.eval.records import read_records
from dgnav.eval.summary import leaderboard


def test_evaluation_resumes_without_losing_or_repeating_episodes(smoke_benchmark, tmp_path):
    root = smoke_benchmark[0]
    models = Models(oracle_factory(Benchmark(root)))
    first = evaluate(root, tmp_path, EvalConfig(policy="teacher", max_episodes=None), models, progress=False)
    all_ids = [r["episode_id"] for r in read_records(tmp_path / "records.jsonl")]
    n = first["episodes"]
    assert n == len(set(all_ids)) == len(Benchmark(root).episodes("R2R_CE", "val_unseen"))
    # simulate a kill after two episodes and a torn third line, then resume
    lines = (tmp_path / "records.jsonl").read_bytes().splitlines(keepends=True)
    (tmp_path / "records.jsonl").write_bytes(b"".join(lines[:2]) + lines[2][:40])
    again = evaluate(root, tmp_path, EvalConfig(policy="teacher"), models, progress=False)
    records = read_records(tmp_path / "records.jsonl")
    assert [r["episode_id"] for r in records] == all_ids
    assert again["SR"]["mean"] == pytest.approx(first["SR"]["mean"])
    assert again["SR"]["low"] <= again["SR"]["mean"] <= again["SR"]["high"]
    rec = records[0]
    assert {"trajectory", "actions", "sigmas", "gammas", "node_counts", "metrics", "steps", "collisions",
            "instruction"} <= set(rec)
    board = leaderboard(records)
    assert board[rec["episode_id"]][-1]["stop"] == rec["called_stop"]
    assert len(board[rec["episode_id"]][0]["position"]) == 3
    m, v = rec["metrics"], rec["vlnce_metrics"]  # VLN-CE's keys carry the same values
    assert (v["distance_to_goal"], v["success"], v["spl"], v["ndtw"], v["sdtw"], v["path_length"],
            v["oracle_success"]) == (m["NE"], m["SR"], m["SPL"], m["nDTW"], m["SDTW"], m["TL"], m["OSR"])
    from dgnav.stages.evaluation import write_leaderboard

    written = json.loads(write_leaderboard(tmp_path).read_text())
    assert written["metrics"]["success"] == pytest.approx(first["SR"]["mean"] / 100)
    assert written["episodes"][rec["episode_id"]] == json.loads(json.dumps(board[rec["episode_id"]]))
    with pytest.raises(ConfigError, match="another config"):
        evaluate(root, tmp_path, EvalConfig(policy="random"), models, progress=False)


def test_an_evaluation_folder_refuses_other_episodes(smoke_benchmark, tmp_path):
    import shutil

    from dgnav.data.episode import load_dataset, save_episodes

    root = tmp_path / "bench"
    shutil.copytree(smoke_benchmark[0], root)
    models = Models(oracle_factory(Benchmark(root)))
    cfg = EvalConfig(policy="random", max_episodes=2)
    evaluate(root, tmp_path / "eval", cfg, models, progress=False)
    split = Benchmark(root).split_path("R2R_CE", "val_unseen")
    episodes, vocab = load_dataset(split)
    save_episodes(split, episodes[::-1], vocab)  # the benchmark was rebuilt with other episodes
    with pytest.raises(ConfigError, match="other episodes"):
        evaluate(root, tmp_path / "eval", cfg, models, progress=False)


class OracleModels:
    """Picklable: builds the oracle waypoint sources in each worker."""

    def __init__(self, root):
        self.root = str(root)

    def __call__(self):
        return Models(oracle_factory(Benchmark(self.root)))


@pytest.mark.slow
def test_sharded_evaluation_merges_to_the_sequential_records(smoke_benchmark, tmp_path):
    from dgnav.eval.evaluate import evaluate_parallel

    root = smoke_benchmark[0]
    cfg = EvalConfig(policy="random", max_episodes=5)
    seq = evaluate(root, tmp_path / "seq", cfg, OracleModels(root)(), progress=False)
    par = evaluate_parallel(root, tmp_path / "par", cfg, OracleModels(root), workers=2, progress=False,
                            min_per_worker=1)
    a = read_records(tmp_path / "seq" / "records.jsonl")
    b = read_records(tmp_path / "par" / "records.jsonl")
    assert [r["episode_id"] for r in a] == [r["episode_id"] for r in b]
    assert [r["trajectory"] for r in a] == [r["trajectory"] for r in b]
    assert seq["SR"] == par["SR"]
    assert len(read_records(tmp_path / "par" / "shard_1" / "records.jsonl")) == 2


@pytest.mark.slow
def test_lockstep_evaluation_gives_the_sequential_records_and_summary(smoke_benchmark, tmp_path, monkeypatch):
    """Lockstep appends records as episodes finish (here out of order); the finished folder holds them in
    episode order, so the clustered bootstrap intervals equal the sequential run's, not just the means."""
    root = smoke_benchmark[0]
    cfg = EvalConfig(policy="random", max_episodes=12)
    seq = evaluate(root, tmp_path / "seq", cfg, OracleModels(root)(), progress=False)
    finished = []
    import dgnav.eval.evaluate as ev

    append = ev.append_record
    monkeypatch.setattr(ev, "append_record", lambda path, rec: (finished.append(rec["episode_id"]), append(path, rec)))
    lock = evaluate(root, tmp_path / "lock", cfg, OracleModels(root)(), progress=False, lockstep=3)
    a = read_records(tmp_path / "seq" / "records.jsonl")
    b = read_records(tmp_path / "lock" / "records.jsonl")
    assert len(a) == 12 and finished != [r["episode_id"] for r in a]  # they finished out of order
    assert [r["episode_id"] for r in a] == [r["episode_id"] for r in b]
    assert all(x["trajectory"] == y["trajectory"] and x["metrics"] == y["metrics"] for x, y in zip(a, b))
    assert seq == lock


def test_a_failing_worker_surfaces_its_traceback(smoke_benchmark, tmp_path):
    from dgnav.eval.evaluate import evaluate_parallel

    with pytest.raises(RuntimeError, match="model files are corrupt"):
        evaluate_parallel(smoke_benchmark[0], tmp_path, EvalConfig(policy="random", max_episodes=2),
                          Broken(smoke_benchmark[0]), workers=2, progress=False, min_per_worker=1)


class Broken(OracleModels):
    def __call__(self):
        raise RuntimeError("model files are corrupt")


def test_episode_subset_spreads_over_the_split():
    from dgnav.eval.evaluate import episode_subset

    eps = list(range(10))
    assert episode_subset(eps, None) == eps and episode_subset(eps, 50) == eps
    assert episode_subset(eps, 3) == [0, 4, 9] and episode_subset(eps, 1) == [0]


def test_episode_pickers_for_figures():
    from dgnav.eval.trace import contrasting_episode, dispersed_starts, maps_differ

    def rec(i, sr, ne, sigma):
        return {"episode_id": i, "metrics": {"SR": sr, "NE": ne}, "sigmas": [sigma]}

    a = [rec("1", 0, 5.0, 1.0), rec("2", 0, 4.0, 2.5), rec("3", 1, 1.0, float("nan"))]
    b = [rec("1", 1, 2.0, 1.0), rec("2", 1, 0.5, 2.5), rec("3", 1, 0.2, 0.1)]
    assert contrasting_episode(a, b) == "2"  # b succeeds where a fails, with the larger NE gain
    assert contrasting_episode(b, a) == "3"  # no win: the episode with no SR loss and the least NE lost
    assert dispersed_starts(a) == ["2", "1"]  # NaN sigmas are left out

    def trace(ghosts, visited=1):
        return {"step_snapshots": [{"visited": [[0, 0]] * visited, "ghosts": [{"position": p} for p in ghosts]}]}

    assert not maps_differ(trace([[1, 1], [2, 2]]), trace([[1, 1], [2, 2.005]]))  # within 1 cm
    assert maps_differ(trace([[1, 1], [2, 2]]), trace([[1, 1], [2, 2.5]]))  # a ghost merged elsewhere
    assert maps_differ(trace([[1, 1], [2, 2]]), trace([[1, 1]]))  # one ghost fewer
    assert maps_differ(trace([[1, 1]]), trace([[1, 1]], visited=2))


def test_a_finished_folder_is_answered_whatever_the_worker_count(smoke_benchmark, tmp_path):
    from dgnav.eval.evaluate import evaluate_parallel

    root = smoke_benchmark[0]
    cfg = EvalConfig(policy="random", max_episodes=4)
    seq = evaluate(root, tmp_path, cfg, OracleModels(root)(), progress=False)
    before = (tmp_path / "records.jsonl").read_bytes()
    # Broken models: a worker started to evaluate anything would raise
    par = evaluate_parallel(root, tmp_path, cfg, Broken(root), workers=2, progress=False, min_per_worker=1)
    assert par == seq and not list(tmp_path.glob("shard_*"))
    meta_path = tmp_path / "eval_config.json"
    meta_path.write_text(json.dumps({**json.loads(meta_path.read_text()), "shard": [0, 2]}))  # as 2 workers claim it
    assert evaluate(root, tmp_path, cfg, Broken(root), progress=False) == seq  # nothing left to evaluate
    assert (tmp_path / "records.jsonl").read_bytes() == before
    with pytest.raises(ConfigError, match="another config"):  # another evaluation is still refused
        evaluate_parallel(root, tmp_path, EvalConfig(policy="teacher", max_episodes=4), Broken(root), workers=2,
                          progress=False, min_per_worker=1)


def test_bad_episodes_and_arguments_fail_before_anything_is_written(smoke_benchmark, tmp_path):
    import dataclasses
    import gzip
    import shutil

    from dgnav.data.episode import load_dataset, save_episodes
    from dgnav.errors import DatasetError

    root = tmp_path / "bench"
    shutil.copytree(smoke_benchmark[0], root)
    models, out = Models(oracle_factory(Benchmark(root))), tmp_path / "eval"
    with pytest.raises(ConfigError, match="max_episodes must be >= 1"):
        EvalConfig(max_episodes=0)
    with pytest.raises(ConfigError, match="lockstep must be >= 1"):
        evaluate(root, out, EvalConfig(policy="random"), models, progress=False, lockstep=0)
    bench = Benchmark(root)
    split, gt_path = bench.split_path("R2R_CE", "val_unseen"), bench.gt_path("R2R_CE", "val_unseen")
    episodes, vocab = load_dataset(split)
    gt = json.loads(gzip.decompress(gt_path.read_bytes()))
    del gt[str(episodes[1].episode_id)]  # a ground-truth path missing
    gt_path.write_bytes(gzip.compress(json.dumps(gt).encode()))
    with pytest.raises(DatasetError, match=r"val_unseen_gt.json.gz: no ground-truth path for 1 episode"):
        evaluate(root, out, EvalConfig(policy="random"), models, progress=False)
    far = dataclasses.replace(episodes[2], start_position=(500.0, 0.0, 500.0))  # outside the house
    save_episodes(split, episodes[:2] + [far] + episodes[3:], vocab)
    with pytest.raises(DatasetError, match=rf"val_unseen.json.gz: episode {far.episode_id!r}: field 'start_position'"):
        evaluate(root, out, EvalConfig(policy="random"), models, progress=False)
    assert not out.exists()


def test_eval_config_refuses_a_bad_budget_policy_or_dataset_and_takes_the_datasets_budget():
    """max_planning_steps 0 is no "use the default" (None is); a policy must be one of POLICIES; the
    budget is the config's when given, else 15 (R2R) / 25 (RxR)."""
    with pytest.raises(ConfigError, match="EvalConfig.max_planning_steps must be >= 1"):
        EvalConfig(max_planning_steps=0)
    with pytest.raises(ConfigError, match="EvalConfig.policy must be one of"):
        EvalConfig(policy="greedy")
    with pytest.raises(ConfigError, match=r"EvalConfig.dataset must be one of \('R2R_CE', 'RxR_CE'\), got 'R2R'"):
        EvalConfig(dataset="R2R")  # (it raised a bare KeyError from planning_steps)
    assert EvalConfig().planning_steps == 15 and EvalConfig(dataset="RxR_CE").planning_steps == 25
    assert EvalConfig(max_planning_steps=3).planning_steps == 3


def test_episode_subset_rounds_to_the_nearest_index():
    """linspace(0, n - 1, m) rounded, not truncated: 10 episodes, 5 kept -> 0, 2.25, 4.5, 6.75, 9 ->
    0, 2, 4, 7, 9 (4.5 rounds to even); 5 episodes, 4 kept -> 0, 1.33, 2.67, 4 -> 0, 1, 3, 4."""
    from dgnav.eval.evaluate import episode_subset

    assert episode_subset(list(range(10)), 5) == [0, 2, 4, 7, 9]
    assert episode_subset(list(range(5)), 4) == [0, 1, 3, 4]


def test_an_empty_split_is_a_dataset_error_naming_its_file(tmp_path):
    from pathlib import Path

    from dgnav.errors import DatasetError
    from dgnav.eval.evaluate import checked_episodes

    class Empty:  # a Benchmark whose split holds no episode
        def episodes(self, dataset, split):
            return []

        def split_path(self, dataset, split):
            return Path("bench") / dataset / split / f"{split}.json.gz"

    with pytest.raises(DatasetError, match=r"val_unseen.json.gz: no episodes"):
        checked_episodes(Empty(), EvalConfig())


def test_a_resumed_random_evaluation_repeats_the_uninterrupted_one_in_episode_order(smoke_benchmark, tmp_path):
    """Episode k's seed is (seed, k), its subset index, and its record names its own instruction,
    whichever episodes were done before a kill; the finished file lists the subset in split order."""
    from dgnav.eval.evaluate import episode_subset

    root = smoke_benchmark[0]
    models = Models(oracle_factory(Benchmark(root)))
    cfg = EvalConfig(policy="random", max_episodes=4, max_planning_steps=3, seed=1)
    subset = episode_subset(Benchmark(root).episodes("R2R_CE", "val_unseen"), 4)
    evaluate(root, tmp_path / "a", cfg, models, progress=False)
    whole = read_records(tmp_path / "a" / "records.jsonl")
    assert [r["episode_id"] for r in whole] == [str(e.episode_id) for e in subset]
    assert [r["instruction"] for r in whole] == [e.instruction.instruction_text for e in subset]
    evaluate(root, tmp_path / "b", cfg, models, progress=False)
    path = tmp_path / "b" / "records.jsonl"
    lines = path.read_bytes().splitlines(keepends=True)
    path.write_bytes(b"".join(lines[:2]) + lines[2][:30])  # killed during the third episode's append
    evaluate(root, tmp_path / "b", cfg, models, progress=False)
    resumed = read_records(path)
    assert [r["episode_id"] for r in resumed] == [r["episode_id"] for r in whole]
    assert [r["instruction"] for r in resumed] == [r["instruction"] for r in whole]
    assert [r["trajectory"] for r in resumed] == [r["trajectory"] for r in whole]
    assert [r["actions"] for r in resumed] == [r["actions"] for r in whole]


def test_shuffled_instructions_are_other_paths_words_in_the_records(smoke_benchmark, tmp_path):
    """shuffle_instructions: each record's instruction is that of an episode on another path of the
    subset (a permutation of the subset's instructions)."""
    from dgnav.eval.evaluate import episode_subset

    root = smoke_benchmark[0]
    models = Models(oracle_factory(Benchmark(root)))
    subset = episode_subset(Benchmark(root).episodes("R2R_CE", "val_unseen"), 4)
    cfg = EvalConfig(policy="random", max_episodes=4, shuffle_instructions=True, max_planning_steps=1)
    evaluate(root, tmp_path, cfg, models, progress=False)
    records = read_records(tmp_path / "records.jsonl")
    path_of = {e.instruction.instruction_text: str(e.trajectory_id) for e in subset}
    assert sorted(r["instruction"] for r in records) == sorted(path_of)
    assert all(path_of[r["instruction"]] != str(e.trajectory_id) for r, e in zip(records, subset))


def test_a_folder_evaluated_with_other_checkpoints_is_refused(smoke_benchmark, tmp_path):
    """The model fingerprint (checkpoint sha256s) is part of an evaluation's claim: records made with
    one planner are never taken for another's."""
    root = smoke_benchmark[0]
    models = Models(oracle_factory(Benchmark(root)))
    cfg = EvalConfig(policy="random", max_episodes=1, max_planning_steps=1)
    evaluate(root, tmp_path, cfg, models, progress=False, fingerprint={"planner": "sha-a"})
    with pytest.raises(ConfigError, match=r"eval_config.json: this folder holds an evaluation.*\(differs at "
                                          r"models.planner\)"):
        evaluate(root, tmp_path, cfg, models, progress=False, fingerprint={"planner": "sha-b"})

