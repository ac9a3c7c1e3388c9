"""``python -m catenary_pin.track``: the entry point of :mod:`catenary_pin.cli.track`.

The command (its parser, outputs, viewer and exit statuses) lives in the command-line layer,
above both the scenarios of this package and :mod:`catenary_pin.viz`; this file only runs it.
"""

import sys

from catenary_pin.cli.track import main

if __name__ == "__main__":
    sys.exit(main())
