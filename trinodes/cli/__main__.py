"""``python -m trinodes.cli``: the ``trinodes`` command."""

import sys

from . import main

sys.exit(main())
