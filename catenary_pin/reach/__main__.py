"""``python -m catenary_pin.reach``: the entry point of :mod:`catenary_pin.cli.reach`.

The command (its parser, cluster handling, pictures and exit statuses) lives in the command-line
layer, above both the maps of this package and :mod:`catenary_pin.viz`; this file only runs it.
"""

import sys

from catenary_pin.cli.reach import main

if __name__ == "__main__":
    sys.exit(main())
