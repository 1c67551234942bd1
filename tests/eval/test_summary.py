"""Summaries of evaluation records (dgnav.eval.summary) on hand-built records."""

import json

import pytest

from dgnav.eval.summary import compare_runs, summarise_records


def test_summary_of_records_is_a_mean_in_percent():
    recs = [{"metrics": {k: v for k in ("TL", "NE", "OSR", "SR", "SPL", "nDTW", "SDTW")}, "num_nodes": 3,
             "steps": 10, "collisions": 0} for v in (0.0, 1.0)]
    s = summarise_records(recs)
    assert s["SR"]["mean"] == 50.0 and s["TL"]["mean"] == 0.5 and s["episodes"] == 2
    assert json.dumps(s)


def test_compare_runs_pairs_shared_episodes():
    def recs(srs, ids):
        return [{"episode_id": i, "metrics": {"SR": s, "SPL": s, "nDTW": s, "NE": 1 - s}} for i, s in zip(ids, srs)]

    a = recs([0, 0, 1, 0], ["1", "2", "3", "4"])
    b = recs([1, 1, 1], ["1", "2", "3"])
    out = compare_runs(a, b)
    assert out["episodes"] == 3 and out["only_a"] == 1 and out["only_b"] == 0
    assert out["SR"]["diff"] == pytest.approx(200 / 3) and out["NE"]["diff"] == pytest.approx(-2 / 3)
