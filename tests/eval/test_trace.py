"""dgnav.eval.trace: a traced episode is the evaluated one; when two traces' maps differ."""

from dgnav.agent.teacher_eval import oracle_factory
from dgnav.data.store import Benchmark
from dgnav.eval.evaluate import EvalConfig, Models, episode_subset, evaluate
from dgnav.eval.records import read_records
from dgnav.eval.trace import maps_differ, trace_episode


def test_a_traced_episode_repeats_its_evaluated_record(smoke_benchmark, tmp_path):
    """trace_episode indexes the episode within the config's subset (max_episodes) and seeds it with
    (seed, that index), as evaluate does: a random policy's traced walk is the recorded one. The
    subset's second episode is the split's seventh (12 episodes, 3 kept: 0, 6, 11)."""
    root = smoke_benchmark[0]
    models = Models(oracle_factory(Benchmark(root)))
    cfg = EvalConfig(policy="random", max_episodes=3, max_planning_steps=3, seed=1)
    subset = episode_subset(Benchmark(root).episodes("R2R_CE", "val_unseen"), 3)
    assert [str(e.episode_id) for e in subset] == ["1", "7", "12"]
    evaluate(root, tmp_path, cfg, models, progress=False)
    record = read_records(tmp_path / "records.jsonl")[1]
    traced = trace_episode(root, cfg, models, "7", snapshot_steps=1)
    assert traced["episode_id"] == record["episode_id"] == "7"
    assert traced["trajectory"] == record["trajectory"] and traced["actions"] == record["actions"]
    assert traced["instruction"] == record["instruction"]


def _trace(ghosts, snapshots=1):
    return {"step_snapshots": [{"visited": [[0, 0]], "ghosts": [{"position": p} for p in ghosts]}] * snapshots}


def test_maps_differ_by_more_than_a_centimetre_or_by_their_number_of_snapshots():
    """Ghosts 5 cm apart are different maps (the tolerance is 1 cm); a trace that ended after fewer
    snapshots built another map too."""
    assert maps_differ(_trace([[1.0, 1.0]]), _trace([[1.0, 1.05]]))
    assert not maps_differ(_trace([[1.0, 1.0]]), _trace([[1.0, 1.009]]))
    assert maps_differ(_trace([[1.0, 1.0]], snapshots=2), _trace([[1.0, 1.0]], snapshots=1))
    assert not maps_differ(_trace([[1.0, 1.0]], snapshots=3), _trace([[1.0, 1.0]], snapshots=4), steps=3)
