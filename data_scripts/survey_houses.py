"""Generate N consecutive seeds and print connectivity, retries and room/junction/category counts.

Usage: python data_scripts/survey_houses.py --n 100 [--start 0]   (same as ``dgnav survey-houses``)
"""

import sys

from dgnav.cli import main

if __name__ == "__main__":
    sys.exit(main(["survey-houses", *sys.argv[1:]]))
