"""``python -m stimuli`` is the ``lipstim`` command."""

import sys

from stimuli.cli.main import main

sys.exit(main())
