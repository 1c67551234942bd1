"""Train a planner from scratch on Stage A's train rollouts plus extra rollout shards.

    python experiments/train_agg.py CONFIG.yaml EXTRA_DIR [EXTRA_DIR ...] [--seed K]

The extra shards (e.g. from ``experiments/onpolicy_mix.py``) join the train split as Stage A
loads it; everything else is ``dgnav.stages.train_run``. The planner folder is the config's name,
so give the config a name of its own.

With relabelled goals (``train: {relabel_share: ...}``) the extra rollouts are not relabelled:
each collection's relabelling is checked against the rollouts it was made from, so the extras
join the train list after it (before the relabelled one-step rollouts are appended), each its own
training unit, with its ``progress_m`` along its path's reference for the sub-instruction pointer.
"""
import sys
from pathlib import Path

import dgnav.train.offline as offline
import dgnav.train.relabel_units as relabel_units
from dgnav.config import load_run_config
from dgnav.data.store import Benchmark
from dgnav.run_paths import RunPaths
from dgnav.stages import train_run
from dgnav.train.stage_a_data import attach_progress

LOAD_ROLLOUTS = offline.load_rollouts  # Stage A's loader, before main() wraps it


def load_extra(folders: list[Path]) -> list[dict]:
    out = []
    for folder in folders:
        more = LOAD_ROLLOUTS(sorted(folder.glob("shard_*.pt")))
        print(f"+ {len(more)} rollouts from {folder}", flush=True)
        out += more
    return out


def with_progress(rollouts: list[dict], dataset: str) -> list[dict]:
    """Each record's metres along its episode's reference path, as Stage A sets them."""
    attach_progress(rollouts, Benchmark(RunPaths("quick").benchmark).episodes(dataset, "train"))
    return rollouts


def main():
    args, seed = sys.argv[1:], None
    if "--seed" in args:
        i = args.index("--seed")
        seed, args = int(args[i + 1]), args[:i] + args[i + 2:]
    config, extra = args[0], [Path(a) for a in args[1:]]
    run = load_run_config(config)
    if run.train.relabel_share > 0:
        relabel = relabel_units.with_relabelled

        def with_extra(rollouts, steps, share, seed=0):
            more = with_progress(load_extra(extra), run.dataset)
            return relabel(rollouts + more, steps, share, seed)

        relabel_units.with_relabelled = with_extra  # stage_a_samples imports it at call time
    else:
        def load_with_extra(paths):
            paths = list(paths)
            out = LOAD_ROLLOUTS(paths)
            if paths and Path(paths[0]).parent.name == "train":
                out += load_extra(extra)
            return out

        offline.load_rollouts = load_with_extra  # stage_a_samples looks it up at call time
    print(train_run("quick", config, workers=2, progress=True, seed=seed), flush=True)


if __name__ == "__main__":
    main()
