"""The active's insertion task (paper, Decision-Making Module), one job per module: output states and their
accelerations (``actions``), the reward terms (``reward``) and what they read from the traffic (``judging``), the
observation (``layers``, ``observation``, ``observer``), starts that fit (``spawn``), perception and Bezier path
noise (``noise``, ``path_noise``), the training-only auxiliary targets (``auxiliary``).

The gymnasium environment that assembles them is :class:`hwround.envs.RoundaboutInsertionEnv`.
"""

from hwround.task.actions import OutputState, command_acceleration
from hwround.task.path_noise import de_casteljau, perturb_polyline
from hwround.task.reward import r_danger, r_indecision, r_speed, r_terminal

__all__ = [
    "OutputState",
    "command_acceleration",
    "de_casteljau",
    "perturb_polyline",
    "r_danger",
    "r_indecision",
    "r_speed",
    "r_terminal",
]
