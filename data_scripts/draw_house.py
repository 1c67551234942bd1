"""Draw a generated house from above (rooms, doors, furniture, navigation graph) into a PNG.

Usage: python data_scripts/draw_house.py --seed 7 --out runs/figures/house_7.png [--shade]
(the same as ``dgnav house ...``).
"""

import sys

from dgnav.cli import main

if __name__ == "__main__":
    sys.exit(main(["house", *sys.argv[1:]]))
