"""How much of a planner's SR difference between two splits is path length (docs/findings.md,
"Do the val_unseen figures hold in the test houses?").

    python experiments/split_shift.py EVAL_A EVAL_B [EVAL_A2 EVAL_B2 ...]

Each pair is two evaluation folders of one policy (e.g. ``runs/quick/eval/dgnav_reading/
R2R_CE_val_unseen_fixed0.5_learned`` and ``.../R2R_CE_test_fixed0.5_learned``). Per pair it prints
SR in each split with a 95 % interval of B - A from a bootstrap over each split's houses (the
splits share no house, so nothing is paired), SR by start-goal geodesic band (the bands are the terciles of both splits'
episodes together), and split A's SR standardised to split B's band shares: the SR split A would
give on paths as long as split B's, if SR within a band were the same. The difference between that
and B's SR is what path length does not explain.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from dgnav.data.store import Benchmark
from dgnav.eval.records import read_records


def split_records(folder: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(geodesic_m, SR, house) per episode of an evaluation folder, its episodes read from its benchmark."""
    meta = json.loads((folder / "eval_config.json").read_text())["config"]
    bench = Benchmark(folder.parents[2] / "benchmark")  # runs/<profile>/eval/<name>/<tag>
    geodesic = {str(e.episode_id): e.geodesic_distance for e in bench.episodes(meta["dataset"], meta["split"])}
    records = read_records(folder / "records.jsonl")
    return (np.array([geodesic[r["episode_id"]] for r in records]),
            np.array([100.0 * r["metrics"]["SR"] for r in records]), np.array([r["scene_id"] for r in records]))


def house_bootstrap(sr: np.ndarray, house: np.ndarray, rng, draws: int) -> np.ndarray:
    """SR (draws,) of ``draws`` resamplings of the split's houses, each with all its episodes."""
    ids = np.unique(house)
    sums = np.array([sr[house == h].sum() for h in ids])  # (H,)
    counts = np.array([(house == h).sum() for h in ids])
    pick = rng.integers(len(ids), size=(draws, len(ids)))  # (draws, H)
    return sums[pick].sum(1) / counts[pick].sum(1)


def compare(folder_a: Path, folder_b: Path) -> None:
    (ga, sa, ha), (gb, sb, hb) = split_records(folder_a), split_records(folder_b)
    rng = np.random.default_rng(0)
    diff = house_bootstrap(sb, hb, rng, 10000) - house_bootstrap(sa, ha, rng, 10000)
    low, high = np.percentile(diff, [2.5, 97.5])
    edges = np.quantile(np.concatenate([ga, gb]), [1 / 3, 2 / 3])
    band_a, band_b = np.digitize(ga, edges), np.digitize(gb, edges)  # 0, 1, 2
    names = [f"< {edges[0]:.1f} m", f"{edges[0]:.1f}-{edges[1]:.1f} m", f">= {edges[1]:.1f} m"]
    print(f"{folder_a}  vs  {folder_b}")
    print(f"  SR {sa.mean():.2f} ({len(sa)} episodes, geodesic mean {ga.mean():.1f} m) vs "
          f"{sb.mean():.2f} ({len(sb)}, {gb.mean():.1f} m); B - A {sb.mean() - sa.mean():+.2f} "
          f"[{low:+.2f}, {high:+.2f}] (houses resampled: {len(np.unique(ha))} / {len(np.unique(hb))})")
    for k, name in enumerate(names):
        a, b = sa[band_a == k], sb[band_b == k]
        print(f"  {name:>14}: A {a.mean():6.2f} ({len(a):3d})   B {b.mean():6.2f} ({len(b):3d})")
    share_b = np.array([np.mean(band_b == k) for k in range(3)])
    sr_a_in_band = np.array([sa[band_a == k].mean() for k in range(3)])
    print(f"  A standardised to B's bands: {float(share_b @ sr_a_in_band):.2f} (B: {sb.mean():.2f})")


if __name__ == "__main__":
    args = [Path(a) for a in sys.argv[1:]]
    if not args or len(args) % 2:
        sys.exit(__doc__)
    for a, b in zip(args[::2], args[1::2]):
        compare(a, b)
