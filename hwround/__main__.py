"""``python -m hwround``: the same as the ``hwround`` command."""

import sys

from hwround.cli import main

sys.exit(main())
