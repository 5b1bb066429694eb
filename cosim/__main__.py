"""``python -m cosim`` is the ``parkcosim`` command."""

import sys

from cosim.cli import main

sys.exit(main())
