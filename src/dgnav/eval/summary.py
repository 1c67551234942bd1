"""Summaries of evaluation records: VLN-CE means with bootstrap CIs, seeds, paired comparisons.

* :func:`summarise_records`: per-metric mean and bootstrap 95 % CI (success-type metrics in %),
  plus N_node, steps, collisions and the mean gamma_t, from ``records.jsonl`` lines only; the
  episodes, paths and houses it rests on, and SR's spread across houses.
* :func:`path_clusters`: the path of each record, the unit every interval and test resamples
  (:mod:`dgnav.eval.stats`).
* :func:`summarise_seeds`: several training seeds' summaries -> mean +- std across seeds.
* :func:`compare_runs`: paired difference of two evaluations on the episodes both hold.
* :func:`compare_seed_means`: the same for two trained rows over several seeds, each episode's
  value averaged over the seeds first.
* :func:`format_summary` (one line) and :func:`leaderboard` (VLN-CE leaderboard format).
"""

from __future__ import annotations

import numpy as np

from dgnav.agent.map_agent import SUMMARY_KEYS
from dgnav.errors import ConfigError, DatasetError
from dgnav.eval.stats import across_seeds, bootstrap_ci, house_spread

PERCENT = ("OSR", "SR", "SPL", "nDTW", "SDTW")
COUNT_KEYS = ("num_nodes", "steps", "collisions")  # per-episode counts, summarised like the metrics


def path_clusters(records: list[dict]) -> list[str]:
    """One cluster label per record: its path (scene and ``trajectory_id``); a record written
    before records carried the path (benchmark version 1) is its own cluster."""
    return [f"{r['scene_id']}/{r['trajectory_id']}" if "trajectory_id" in r else f"episode/{r['episode_id']}"
            for r in records]


def summarise_records(records: list[dict], n_boot: int = 2000) -> dict:
    """Means with path-cluster bootstrap 95 % CIs of the metrics (success-type in %) and of N_node,
    steps and collisions, plus the mean gamma_t over all steps; ``episodes``, ``paths`` and
    ``houses`` counted, and ``SR_by_house`` (:func:`~dgnav.eval.stats.house_spread`); computed from
    the records only."""
    if not records:
        return {"episodes": 0}
    clusters = path_clusters(records)
    out = {"episodes": len(records), "paths": len(set(clusters)), "houses": len({r["scene_id"] for r in records})}
    for k in SUMMARY_KEYS:
        scale = 100.0 if k in PERCENT else 1.0
        mean, lo, hi = bootstrap_ci([scale * r["metrics"][k] for r in records], clusters, n_boot)
        out[k] = {"mean": mean, "low": lo, "high": hi}
    for k in COUNT_KEYS:
        mean, lo, hi = bootstrap_ci([float(r[k]) for r in records], clusters, n_boot)
        out[k] = {"mean": mean, "low": lo, "high": hi}
    out["SR_by_house"] = house_spread([100.0 * r["metrics"]["SR"] for r in records],
                                      [r["scene_id"] for r in records])
    gammas = [g for r in records for g in r.get("gammas", ()) if g is not None]
    out["gamma_mean"] = float(np.mean(gammas)) if gammas else float("nan")
    return out


def summarise_seeds(summaries: list[dict]) -> dict:
    """One summary from the evaluations of several training seeds on the same episodes: each
    metric becomes ``{"mean", "std", "seeds"}``, the mean and sample std of the per-seed means
    (:func:`~dgnav.eval.stats.across_seeds`). One seed's summary is returned as it is (with its CIs)."""
    if not summaries:
        raise ConfigError("summarise_seeds needs at least one summary")
    if len(summaries) == 1:
        return summaries[0]
    counts = {key: [s.get(key, 0) for s in summaries] for key in ("episodes", "paths", "houses")}
    if any(len(set(v)) > 1 for v in counts.values()):
        raise ConfigError(f"summarise_seeds: the seeds were evaluated on different episodes ({counts}); "
                          "a mean over seeds needs the same episodes for each")
    out = {key: v[0] for key, v in counts.items()}
    out["seeds"] = len(summaries)
    for k, v in summaries[0].items():
        if isinstance(v, dict) and "mean" in v and k != "SR_by_house":
            mean, std = across_seeds([s[k]["mean"] for s in summaries])
            out[k] = {"mean": mean, "std": std, "seeds": len(summaries)}
        elif k == "gamma_mean":
            out[k] = float(np.mean([s[k] for s in summaries]))
    return out


def leaderboard(records: list[dict]) -> dict:
    """VLN-CE leaderboard style: {episode_id: [{"position": [x, height, z], "stop": bool}, ...]},
    positions in Habitat's frame (headings are not recorded per position)."""
    from dgnav.data.coords import to_habitat_position

    return {r["episode_id"]: [{"position": to_habitat_position(p),
                               "stop": i == len(r["trajectory"]) - 1 and r["called_stop"]}
                              for i, p in enumerate(r["trajectory"])] for r in records}


def format_summary(summary: dict) -> str:
    parts = [counted(summary) + (f" x {summary['seeds']} seeds" if "seeds" in summary else "")]
    for k in SUMMARY_KEYS:
        if k in summary:
            s = summary[k]
            spread = f"± {s['std']:.2f}" if "std" in s else f"[{s['low']:.2f}, {s['high']:.2f}]"
            parts.append(f"{k} {s['mean']:.2f} {spread}")
    if "num_nodes" in summary:
        parts.append(f"N_node {summary['num_nodes']['mean']:.2f}, steps {summary['steps']['mean']:.1f}")
    if np.isfinite(summary.get("gamma_mean", np.nan)):
        parts.append(f"mean gamma {summary['gamma_mean']:.3f} m")
    return "; ".join(parts)


def counted(summary: dict) -> str:
    """"240 episodes, 240 paths, 16 houses" (what a summary or comparison rests on)."""
    keys = [k for k in ("episodes", "paths", "houses") if k in summary]
    return ", ".join(f"{summary[k]} {k}" for k in keys)


def power_note(comparisons: list[dict], metric: str = "SR") -> str:
    """A table's power note from its paired comparisons (:func:`compare_runs` of rows against a
    reference row): the smallest ``metric`` difference detectable at 80 % power and the 5 % level
    (two-sided, paired, paths as clusters), as the range over the comparisons whose rows disagree
    somewhere. Rows that agree on every path give no estimate; the note then says so, with the floor
    any such test has: a sign-flip test on paths reaches p < 0.05 only with 6 or more discordant
    paths (2 x 0.5^6 = 0.031), each of which differs on at least one episode, so no difference under
    6 / episodes can be detected (6 / paths where a path has one episode), and a smaller
    normal-approximation estimate (rows that differ on a few paths only) is reported as that floor."""
    found = [c for c in comparisons if c and metric in c]
    if not found:
        return ""
    floor = 100.0 * 6 / max(found[0]["episodes"], 1)  # 6 paths differing on one episode each
    mde = sorted(max(c[metric]["detectable"], floor) for c in found if c[metric]["se"] > 0)  # none below the floor
    where = f"on these {counted(found[0])}"
    if not mde:
        return (f"Power: the rows compared agree on every path {where}, so their discordance gives no estimate "
                f"of the smallest detectable {metric} difference; no difference under {floor:.1f} points (6 "
                f"discordant paths) can reach p < 0.05 here.")
    span = f"{mde[0]:.1f}" if mde[-1] - mde[0] < 0.05 else f"{mde[0]:.1f}-{mde[-1]:.1f}"
    return (f"Power: {where}, a paired {metric} difference smaller than about {span} points "
            f"would be missed more than 20 % of the time (80 % power, 5 % level, two-sided; from the discordance "
            f"observed between the rows compared, paths resampled whole; never below {floor:.1f} points, "
            f"6 discordant paths).")


def compare_runs(records_a: list[dict], records_b: list[dict], metrics=("SR", "SPL", "nDTW", "NE"),
                 by: str = "path") -> dict:
    """Paired comparison (b - a) on the episodes both runs hold, per metric (success-type in %),
    resampling and sign-flipping whole paths (``by="house"``: whole houses, for a difference that is
    to hold over new houses, with as many clusters as houses); each metric's entry also gives the
    smallest difference detectable at 80 % power (``detectable``, :func:`~dgnav.eval.stats.paired_comparison`)."""
    if by not in ("path", "house"):
        raise ConfigError(f"compare_runs: by must be 'path' or 'house', got {by!r}")
    from dgnav.eval.stats import paired_comparison

    a = {r["episode_id"]: r for r in records_a}
    b = {r["episode_id"]: r for r in records_b}
    common = sorted(set(a) & set(b))
    if not common:
        raise DatasetError("compare_runs: the two runs share no episode")
    paths = path_clusters([a[e] for e in common])
    clusters = paths if by == "path" else [a[e]["scene_id"] for e in common]
    out = {"episodes": len(common), "paths": len(set(paths)), "houses": len({a[e]["scene_id"] for e in common}),
           "clustered_by": by, "only_a": len(set(a) - set(b)), "only_b": len(set(b) - set(a))}
    for k in metrics:
        scale = 100.0 if k in PERCENT else 1.0
        out[k] = paired_comparison([scale * a[e]["metrics"][k] for e in common],
                                   [scale * b[e]["metrics"][k] for e in common], clusters)
    return out


def compare_seed_means(runs_a: list[list[dict]], runs_b: list[list[dict]], metric: str = "SR") -> dict:
    """Paired comparison (b - a) of two rows evaluated at the same training seeds (records by seed,
    in the same seed order): each episode's ``metric`` (success-type in %) is averaged over the
    seeds on each side, then compared as :func:`compare_runs` does, paths resampled and
    sign-flipped whole, on the episodes every run holds. It conditions on these seeds: it tests
    the rows' difference averaged over them, not over a new draw of seeds."""
    from dgnav.eval.stats import paired_comparison

    if not runs_a or len(runs_a) != len(runs_b):
        raise ConfigError(f"compare_seed_means needs the same, non-zero number of seeds on each side, "
                          f"got {len(runs_a)} and {len(runs_b)}")
    by_id = [{r["episode_id"]: r for r in records} for records in (*runs_a, *runs_b)]
    common = sorted(set.intersection(*(set(d) for d in by_id)))
    if not common:
        raise DatasetError("compare_seed_means: the runs share no episode")
    scale = 100.0 if metric in PERCENT else 1.0

    def seed_mean(runs: list[dict]) -> list[float]:
        return [scale * float(np.mean([run[e]["metrics"][metric] for run in runs])) for e in common]

    n = len(runs_a)
    clusters = path_clusters([by_id[0][e] for e in common])
    return {"episodes": len(common), "paths": len(set(clusters)), "seeds": n,
            metric: paired_comparison(seed_mean(by_id[:n]), seed_mean(by_id[n:]), clusters)}
