"""Build the benchmark (houses, R2R-style and RxR-style VLN-CE episode files, manifest).

Usage: python data_scripts/build_benchmark.py --profile quick [--seed 0] [--out DIR] [--workers 2] [--force]
(the same as ``dgnav build-benchmark ...``; ``dgnav dataset-stats --profile quick`` reports on it).
"""

import sys

from dgnav.cli import main

if __name__ == "__main__":
    sys.exit(main(["build-benchmark", *sys.argv[1:]]))
