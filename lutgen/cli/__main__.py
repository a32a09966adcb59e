"""``python -m lutgen.cli``: the ``lutgen`` command."""

import sys

from . import main

sys.exit(main())
