"""``python -m ride_comfort_node.cli``: the ``ride-comfort`` command."""

import sys

from ride_comfort_node.cli import main

sys.exit(main())
