"""``python -m velogym.cli``."""

import sys

from velogym.cli.parser import main

sys.exit(main())
