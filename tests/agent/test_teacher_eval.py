import pytest

from dgnav.agent.map_agent import MapAgentConfig, summarise
from dgnav.agent.teacher_eval import format_table, oracle_factory, run_teacher, unique_paths
from dgnav.data.store import Benchmark
from dgnav.errors import DatasetError
from dgnav.mapping.adaptive import calibrate, table_iii_configs, table_iv_configs


def test_teacher_with_oracle_waypoints_succeeds_on_smoke_val_unseen(smoke_benchmark):
    bench = Benchmark(smoke_benchmark[0])
    episodes = unique_paths(bench.episodes("R2R_CE", "val_unseen"))
    assert len({e.trajectory_id for e in episodes}) == len(episodes)
    records = run_teacher(bench, episodes, oracle_factory(bench), MapAgentConfig(), "R2R_CE", "val_unseen",
                          progress=False)
    s = summarise(records)
    assert s["episodes"] == len(episodes)
    assert s["SR"] >= 75.0  # the oracle upper bound navigates
    assert all(r.num_nodes == r.num_visited + r.num_ghosts for r in records)
    assert all(0.0 <= r.metrics["nDTW"] <= 1.0 for r in records)
    stats = calibrate([s for r in records for s in r.sigmas] * 4)
    configs = table_iv_configs(stats)
    assert set(configs) == {"fixed 0.25", "fixed 0.40", "fixed 0.50", "random", "dynamic"}
    assert configs["dynamic"].sigma_med == stats.sigma_med and configs["dynamic"].strategy == "conditional_linear"
    assert [c.strategy for c in table_iii_configs(stats).values()] == [
        "global_linear", "conditional_linear", "sigmoid", "exponential"]
    assert "fixed 0.25" in format_table({"fixed 0.25": s})


def test_benchmark_store_errors(smoke_benchmark, tmp_path):
    with pytest.raises(DatasetError, match="manifest"):
        Benchmark(tmp_path)
    bench = Benchmark(smoke_benchmark[0])
    with pytest.raises(DatasetError, match="unknown split"):
        bench.scene_ids("nope")
    with pytest.raises(DatasetError, match="missing"):
        bench.scene("house_999999")
    assert bench.scene_ids("val_seen") == bench.scene_ids("train")
    gt = bench.gt_locations("R2R_CE", "val_unseen")
    ep = bench.episodes("R2R_CE", "val_unseen")[0]
    assert gt[str(ep.episode_id)].shape[1] == 2
