"""Summaries of evaluation records (dgnav.eval.summary) on hand-built records."""

import json
import math

import pytest

from dgnav.errors import ConfigError, DatasetError
from dgnav.eval.summary import (
    compare_runs,
    compare_seed_means,
    format_summary,
    leaderboard,
    path_clusters,
    power_note,
    summarise_records,
    summarise_seeds,
)

KEYS = ("TL", "NE", "OSR", "SR", "SPL", "nDTW", "SDTW")


def record(episode, path, house, v):
    return {"episode_id": episode, "trajectory_id": path, "scene_id": house, "metrics": {k: v for k in KEYS},
            "num_nodes": 3, "steps": 10, "collisions": 0}


def test_summary_of_records_is_a_mean_in_percent():
    recs = [record(str(k), "1", "h", v) for k, v in enumerate((0.0, 1.0))]
    s = summarise_records(recs)
    assert s["SR"]["mean"] == 50.0 and s["TL"]["mean"] == 0.5 and s["episodes"] == 2
    assert json.dumps(s)


def test_the_summary_counts_paths_and_houses_and_resamples_paths():
    # 12 paths in 3 houses, 3 instructions each, every instruction of a path with the same outcome
    recs = [record(f"{p}_{i}", str(p), f"h{p % 3}", float(p < 4)) for p in range(12) for i in range(3)]
    s = summarise_records(recs)
    assert (s["episodes"], s["paths"], s["houses"]) == (36, 12, 3)
    assert s["SR_by_house"]["houses"] == 3 and s["SR_by_house"]["max"] == 50.0  # h0 holds paths 0 and 3 of 4
    naive = summarise_records([{**r, "trajectory_id": r["episode_id"]} for r in recs])
    assert naive["paths"] == 36
    assert s["SR"]["high"] - s["SR"]["low"] > 1.4 * (naive["SR"]["high"] - naive["SR"]["low"])
    seeds = summarise_seeds([s, s])
    assert (seeds["episodes"], seeds["paths"], seeds["houses"], seeds["seeds"]) == (36, 12, 3, 2)
    assert "SR_by_house" not in seeds
    with pytest.raises(ConfigError, match="different episodes"):
        summarise_seeds([s, summarise_records(recs[:-1])])
    # records of benchmark version 1 carry no path: each is its own cluster
    assert path_clusters([{"episode_id": "7", "scene_id": "h"}]) == ["episode/7"]


def test_compare_runs_pairs_shared_episodes():
    def recs(srs, ids):
        return [{"episode_id": i, "trajectory_id": i, "scene_id": "h",
                 "metrics": {"SR": s, "SPL": s, "nDTW": s, "NE": 1 - s}} for i, s in zip(ids, srs)]

    a = recs([0, 0, 1, 0], ["1", "2", "3", "4"])
    b = recs([1, 1, 1], ["1", "2", "3"])
    out = compare_runs(a, b)
    assert out["episodes"] == 3 and out["only_a"] == 1 and out["only_b"] == 0
    assert out["SR"]["diff"] == pytest.approx(200 / 3) and out["NE"]["diff"] == pytest.approx(-2 / 3)
    assert (out["paths"], out["houses"]) == (3, 1)


def test_compare_runs_by_house_resamples_and_flips_whole_houses():
    """Two houses, B better by 1 in every episode of house h1 and worse by 1 in house h2's: by path,
    4 clusters that disagree; by house, 2 clusters, the sign-flip's only outcomes are +-1 and 0 (p = 1)."""
    def recs(srs):
        return [{"episode_id": str(k), "trajectory_id": str(k), "scene_id": "h1" if k < 2 else "h2",
                 "metrics": {"SR": s}} for k, s in enumerate(srs)]

    a, b = recs([0, 0, 1, 1]), recs([1, 1, 0, 0])
    by_path, by_house = compare_runs(a, b, ("SR",)), compare_runs(a, b, ("SR",), by="house")
    assert by_path["clustered_by"] == "path" and by_house["clustered_by"] == "house"
    assert by_path["SR"]["clusters"] == 4 and by_house["SR"]["clusters"] == 2
    assert by_house["SR"]["diff"] == 0.0 and by_house["SR"]["p_value"] == pytest.approx(1.0)
    assert (by_house["paths"], by_house["houses"]) == (4, 2)
    with pytest.raises(ConfigError, match="by must be 'path' or 'house'"):
        compare_runs(a, b, by="episode")


def test_compare_seed_means_averages_each_episode_over_the_seeds_before_pairing():
    def recs(srs, ids="1234"):  # episodes 1, 2 on path p1; 3, 4 on path p2
        return [{"episode_id": i, "trajectory_id": "p1" if i in "12" else "p2", "scene_id": "h",
                 "metrics": {"SR": s}} for i, s in zip(ids, srs)]

    a = [recs([0, 0, 1, 1]), recs([0, 0, 0, 1])]  # seed means 0, 0, 0.5, 1
    b = [recs([1, 0, 1, 1]), recs([1, 1, 0, 1])]  # seed means 1, 0.5, 0.5, 1
    out = compare_seed_means(a, b)
    assert (out["episodes"], out["paths"], out["seeds"]) == (4, 2, 2)
    assert out["SR"]["diff"] == pytest.approx(37.5) and out["SR"]["clusters"] == 2
    assert compare_seed_means(a[:1], b[:1])["SR"]["diff"] == compare_runs(a[0], b[0], ("SR",))["SR"]["diff"]
    short = compare_seed_means(a, [b[0], recs([1, 1, 0], "123")])  # episode 4 missing at one seed
    assert short["episodes"] == 3 and short["SR"]["diff"] == pytest.approx(100 * (1 + 0.5 + 0) / 3)
    with pytest.raises(ConfigError, match="same, non-zero number of seeds"):
        compare_seed_means(a, b[:1])
    with pytest.raises(DatasetError, match="share no episode"):
        compare_seed_means(a[:1], [recs([1], "9")])


def test_the_power_note_gives_the_detectable_difference_of_the_comparisons():
    a = [record(str(k), str(k), f"h{k % 4}", float(k % 2)) for k in range(40)]
    b = [record(str(k), str(k), f"h{k % 4}", float(k % 4 < 2)) for k in range(40)]
    c = compare_runs(a, b)
    mde = c["SR"]["detectable"]
    assert mde == pytest.approx(2.8016 * c["SR"]["se"], rel=1e-3) and mde > 0
    note = power_note([c, None])
    assert f"about {mde:.1f} points" in note and "40 episodes, 40 paths, 4 houses" in note
    assert "never below 15.0 points" in note  # 6 discordant paths of 40
    assert power_note([]) == ""
    # rows that differ on 2 of 240 paths: the normal approximation says ~1 point, the sign-flip floor 2.5
    many = [record(str(k), str(k), f"h{k % 16}", 0.0) for k in range(240)]
    few = [record(str(k), str(k), f"h{k % 16}", float(k < 2)) for k in range(240)]
    close = compare_runs(many, few)
    assert close["SR"]["detectable"] < 2.5 and "about 2.5 points" in power_note([close])
    same = power_note([compare_runs(a, a)])  # rows that never disagree give no estimate, only the floor
    assert "agree on every path" in same and "under 15.0 points" in same and "about 0.0" not in same


def test_the_power_notes_floor_counts_episodes_where_a_path_has_several():
    # 10 paths x 3 instructions; b wins one episode on each of 6 paths: +20 points, and p < 0.05
    a = [record(f"{p}_{i}", str(p), "h", 0.0) for p in range(10) for i in range(3)]
    b = [record(f"{p}_{i}", str(p), "h", float(p < 6 and i == 0)) for p in range(10) for i in range(3)]
    c = compare_runs(a, b)
    assert c["SR"]["diff"] == pytest.approx(20.0) and c["SR"]["p_value"] < 0.05
    note = power_note([c])
    assert "never below 20.0 points" in note  # 6 of 30 episodes, not 6 of 10 paths (60 points)
    assert "under 20.0 points" in power_note([compare_runs(a, a)])


def test_every_success_type_metric_is_in_percent_and_the_distances_in_metres():
    """OSR, SR, SPL, nDTW and SDTW are scaled by 100; TL and NE stay in metres; the counts are means."""
    recs = [{**record(str(k), str(k), "h", v), "num_nodes": n, "steps": 2 * n, "collisions": k}
            for k, (v, n) in enumerate(((0.5, 3), (1.0, 5)))]
    s = summarise_records(recs, n_boot=50)
    assert {k: s[k]["mean"] for k in KEYS} == {"TL": 0.75, "NE": 0.75, "OSR": 75.0, "SR": 75.0, "SPL": 75.0,
                                                "nDTW": 75.0, "SDTW": 75.0}
    assert (s["num_nodes"]["mean"], s["steps"]["mean"], s["collisions"]["mean"]) == (4.0, 8.0, 0.5)


def test_gamma_mean_pools_every_step_and_skips_the_steps_without_one():
    """The mean over all steps of all records (not of per-record means); None entries are left out."""
    recs = [{**record("1", "1", "h", 1.0), "gammas": [0.2, None, 0.4]}, {**record("2", "2", "h", 1.0), "gammas": [0.9]}]
    assert summarise_records(recs, n_boot=10)["gamma_mean"] == pytest.approx(0.5)
    assert math.isnan(summarise_records([record("1", "1", "h", 1.0)], n_boot=10)["gamma_mean"])


def test_the_printed_summary_gives_the_map_size_and_the_mean_gamma_when_there_is_one():
    recs = [{**record("1", "1", "h", 1.0), "gammas": [0.25, 0.5]}, {**record("2", "2", "h", 0.0), "gammas": [0.5]}]
    text = format_summary(summarise_records(recs, n_boot=10))
    assert text.startswith("2 episodes, 2 paths, 1 houses; ")
    assert text.endswith("; N_node 3.00, steps 10.0; mean gamma 0.417 m")
    assert "gamma" not in format_summary(summarise_records([record("1", "1", "h", 1.0)], n_boot=10))


def test_seeds_average_their_gamma_means():
    seeds = [{"episodes": 2, "SR": {"mean": m, "low": 0.0, "high": 1.0}, "gamma_mean": g}
             for m, g in ((10.0, 0.2), (20.0, 0.4))]
    assert summarise_seeds(seeds)["gamma_mean"] == pytest.approx(0.3)


def test_the_leaderboard_marks_stop_at_the_last_position_of_a_run_that_called_it():
    """VLN-CE's format: every position of the trajectory, "stop" true only at the last one, and
    only if the agent called STOP; positions in Habitat's frame [x, height, -y]."""
    recs = [{"episode_id": "a", "trajectory": [[0.0, 0.0], [1.0, 2.0], [1.5, 2.0]], "called_stop": True},
            {"episode_id": "b", "trajectory": [[0.0, 0.0], [3.0, 4.0]], "called_stop": False}]
    board = leaderboard(recs)
    assert [p["stop"] for p in board["a"]] == [False, False, True] and [p["stop"] for p in board["b"]] == [False, False]
    assert board["a"][1]["position"][0] == pytest.approx(1.0) and board["a"][1]["position"][2] == pytest.approx(-2.0)


def test_the_power_note_gives_the_range_over_several_comparisons():
    """Comparisons that differ in their detectable difference: "about lo-hi points" (sorted)."""
    a = [record(str(k), str(k), "h", 0.0) for k in range(40)]
    wide = compare_runs(a, [record(str(k), str(k), "h", float(k % 2)) for k in range(40)])
    narrow = compare_runs(a, [record(str(k), str(k), "h", float(k < 10)) for k in range(40)])
    lo, hi = sorted((wide["SR"]["detectable"], narrow["SR"]["detectable"]))
    assert hi - lo > 1.0 and f"about {lo:.1f}-{hi:.1f} points" in power_note([wide, narrow])
