"""hwround: learning roundabout insertion for autonomous cars, as a highway-env extension.

Packages: :mod:`hwround.config` (typed YAML configs), :mod:`hwround.scenarios` (roundabout geometry),
:mod:`hwround.traffic` (passive drivers and the simulator), :mod:`hwround.rendering` (offscreen frames).
"""

import os

# pygame prints a banner on import; a library should not write to stdout unasked.
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

__version__ = "0.1.0"
