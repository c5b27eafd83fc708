"""``python -m asphalt_dem SUBCOMMAND ...``: the command table of :mod:`asphalt_dem.cli`."""
import sys

from .cli import main

sys.exit(main())
