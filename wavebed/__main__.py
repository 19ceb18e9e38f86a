"""``python -m wavebed``: the same as the ``wavebed`` command."""

import sys

from wavebed.cli.commands import main

sys.exit(main())
