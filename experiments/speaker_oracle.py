"""How well do the words pick the goal, for an agent that knows the whole house and the speaker?

    python experiments/speaker_oracle.py [--split SPLIT] [--samples N] [--without CLASS ...]

Runs :func:`dgnav.eval.speaker_oracle.speaker_oracle` (its module doc says what the oracle knows and
does) on the quick benchmark's R2R episodes and prints SR with the true words and with the words
shuffled across paths (bootstrap 95 % intervals), the share of candidates that would succeed
(chance) and the true goal node's rank among the candidates. ``--without landmarks`` (colour and
object words), ``rooms`` or ``directions`` drops those words from the match. Run from the folder
holding runs/.
"""
import argparse

import numpy as np

from dgnav.eval.speaker_oracle import WORD_CLASSES, SpeakerOracleConfig, speaker_oracle
from dgnav.eval.stats import bootstrap_ci
from dgnav.run_paths import RunPaths


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--split", default="val_unseen")
    ap.add_argument("--samples", type=int, default=20)
    ap.add_argument("--without", nargs="*", default=[], choices=sorted(WORD_CLASSES))
    args = ap.parse_args()
    config = SpeakerOracleConfig(samples=args.samples, without=tuple(args.without))
    rows = speaker_oracle(RunPaths("quick").benchmark, args.split, config)
    for name in ("true", "shuffled"):
        mean, lo, hi = bootstrap_ci([r[name] for r in rows])
        print(f"{name} words: SR {100 * mean:.2f} % [{100 * lo:.2f}, {100 * hi:.2f}] of {len(rows)}")
    ranks = np.array([r["rank"] for r in rows])
    print(f"chance (a random candidate): {100 * np.mean([r['chance'] for r in rows]):.2f} %; "
          f"candidates per start: median {int(np.median([r['n'] for r in rows]))}")
    print(f"true goal node's rank: median {int(np.median(ranks))}, first at {100 * np.mean(ranks == 1):.1f} %, "
          f"top 3 at {100 * np.mean(ranks <= 3):.1f} %")


if __name__ == "__main__":
    main()
