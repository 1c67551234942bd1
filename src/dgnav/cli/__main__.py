import sys

from dgnav.cli import main

sys.exit(main())
