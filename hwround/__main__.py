"""``python -m hwround``: the same as the ``hwround`` command."""

import sys

from hwround.cli import main

# The guard matters: the learners start by forkserver, which imports the main module again.
if __name__ == "__main__":
    sys.exit(main())
