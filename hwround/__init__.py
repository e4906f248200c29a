"""hwround: learning roundabout insertion for autonomous cars, as a highway-env extension.

Packages: :mod:`hwround.config` (typed YAML configs), :mod:`hwround.scenarios` (roundabout geometry),
:mod:`hwround.traffic` (passive drivers and the simulator), :mod:`hwround.task` (the active's task),
:mod:`hwround.envs` (gymnasium envs), :mod:`hwround.baselines`, :mod:`hwround.evaluation` (the paper's protocol),
:mod:`hwround.rendering` (offscreen frames and videos).

``import hwround`` registers the gymnasium ids ``hwround/RoundaboutInsertion-{train,campus,random}-v0``.
"""

import os

# pygame prints a banner on import; a library should not write to stdout unasked.
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

__version__ = "0.1.0"

from hwround.registration import ENV_IDS, register_envs

register_envs()

__all__ = ["ENV_IDS", "__version__", "register_envs"]
