"""Teacher-driven map agent on val_unseen: TL, NE, OSR, SR, SPL, nDTW, N_node, steps per gamma strategy.

Usage: python data_scripts/teacher_agent.py --profile quick [--waypoints oracle|CHECKPOINT] [--max-episodes N]
(the same as ``dgnav teacher-agent ...``).
"""

import sys

from dgnav.cli import main

if __name__ == "__main__":
    sys.exit(main(["teacher-agent", *sys.argv[1:]]))
