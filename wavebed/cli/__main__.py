"""``python -m wavebed.cli`` (what ``wavebed run`` starts its children with)."""

import sys

from wavebed.cli.commands import main

sys.exit(main())
