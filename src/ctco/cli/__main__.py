"""``python -m ctco.cli``."""

import sys

from ctco.cli import main

sys.exit(main())
