"""``python -m velogym.cli``."""

import sys

from velogym.cli.commands import main

sys.exit(main())
