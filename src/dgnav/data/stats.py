"""Dataset report: counts and distributions per split, next to R2R-CE's published figures."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import numpy as np

from dgnav.data.episode import load_dataset
from dgnav.data.store import DATASETS, Benchmark
from dgnav.errors import DatasetError
from dgnav.eval.metrics import path_length

# From docs/design.md (R2R-CE, VLN-CE paper): episode counts, average geodesic distance.
R2R_CE_REFERENCE = {"train": 10819, "val_seen": 778, "val_unseen": 1839, "geodesic_mean_m": 10.0,
                    "instruction_words": "about 20-40 (R2R averages 29)", "scenes": "61 / 11 / 18"}


def _summary(values) -> str:
    v = np.asarray(values, float)
    if v.size == 0:
        return "-"
    return f"mean {v.mean():.1f}, median {np.median(v):.1f}, 5-95% {np.percentile(v, 5):.1f}-{np.percentile(v, 95):.1f}"


def dataset_stats(root: str | Path) -> dict:
    """Per dataset and split: counts, geodesic / path / instruction lengths, vocabulary, landmarks.
    ``root`` is a built benchmark (its manifest.json names the houses); a split folder without its
    episode file, or a benchmark with none, is a DatasetError naming the path."""
    bench = Benchmark(root)
    house_ids = sorted({h for houses in bench.manifest["scenes"].values() for h in houses})
    objects = {h: {(o.color, o.category) for o in bench.scene(h).objects} for h in house_ids}
    report = {}
    for dataset in DATASETS:
        for split_dir in sorted(p for p in (bench.root / dataset).glob("*") if p.is_dir()):
            split = split_dir.name
            path = split_dir / f"{split}.json.gz"
            if not path.exists():
                raise DatasetError(f"{split_dir}: a split folder without its episode file {path.name}")
            episodes, vocab = load_dataset(path)
            if vocab is not None and not isinstance(vocab.get("word_list"), list):
                raise DatasetError(f"{path}: field 'instruction_vocab.word_list': missing or not a list")
            words = [len(e.instruction.instruction_text.split()) for e in episodes]
            landmarks = Counter()
            for e in episodes:
                text = e.instruction.instruction_text.lower()
                for color, category in objects.get(e.scene_id, ()):
                    if f"{color} {category}" in text:
                        landmarks[category] += 1
            hubs = Counter((e.scene_id, e.info.get("start_hub")) for e in episodes)
            goals_per_hub = [len({tuple(e.goals[0].position) for e in episodes
                                  if (e.scene_id, e.info.get("start_hub")) == h}) for h in hubs]
            report[f"{dataset}/{split}"] = {
                "episodes": len(episodes),
                "trajectories": len({e.trajectory_id for e in episodes}),
                "scenes": len({e.scene_id for e in episodes}),
                "geodesic_m": _summary([e.geodesic_distance for e in episodes]),
                "reference_path_m": _summary([path_length(e.reference_path_xy) for e in episodes]),
                "instruction_words": _summary(words),
                "vocab_size": len(vocab["word_list"]) if vocab else 0,
                "goals_per_start_hub": _summary(goals_per_hub),
                "landmark_mentions": dict(landmarks.most_common(8)),
            }
    if not report:
        raise DatasetError(f"{bench.root}: no episode files under {' or '.join(DATASETS)}")
    return report


def format_stats(report: dict) -> str:
    lines = []
    for name, row in report.items():
        lines.append(f"{name}: {row['episodes']} episodes, {row['trajectories']} paths, {row['scenes']} scenes, "
                     f"vocab {row['vocab_size']}")
        for key in ("geodesic_m", "reference_path_m", "instruction_words", "goals_per_start_hub"):
            lines.append(f"    {key:20s} {row[key]}")
        lines.append(f"    {'landmark_mentions':20s} {json.dumps(row['landmark_mentions'])}")
    ref = R2R_CE_REFERENCE
    lines.append(f"R2R-CE for reference: train {ref['train']}, val_seen {ref['val_seen']}, val_unseen "
                 f"{ref['val_unseen']} episodes; scenes {ref['scenes']}; geodesic about {ref['geodesic_mean_m']:.0f} m "
                 f"on average; instructions {ref['instruction_words']} words")
    return "\n".join(lines)
