"""Auxiliary prediction targets: what the simulator knows about the active's merge, for its features to predict.

A documented deviation from the paper, on the learner's side only: from the reward alone, the CNN
learns too slowly which pixels tell a free gap from a closing one, and every from-scratch learner settled on a
constant output state. A learner with ``algorithm.aux_coef > 0`` adds to its loss

    aux_coef * mean_t || W_aux phi(s_t) - y_t ||^2

where phi(s_t) are the network's shared features and y_t the targets below (UNREAL, Jaderberg et al. 2017,
trains features on auxiliary tasks the same way). The targets are never an input of the network, and never a
label for the action: the policy head still learns from the reward only. Evaluations never compute them.

The targets (each scaled to about [0, 1]; :data:`TARGETS` names them in order) describe the state after the
decision, 0.2 s ahead of the observation they are paired with: a prediction of the near future.
"""

from __future__ import annotations

import math

import numpy as np

from hwround.config.schema import AuxiliaryTargetsConfig

#: The targets, in order.
TARGETS = ("merge_lag", "zone_occupied", "stop_line_distance", "leader_gap")


def auxiliary_targets(
    lag: float, zone_occupied: bool, stop_line_distance: float, leader_gap: float, cfg: AuxiliaryTargetsConfig
) -> np.ndarray:
    """The targets of one decision (float32, in the order of :data:`TARGETS`):

    * merge_lag: min(lag, H) / H, the seconds until the next conflicting vehicle reaches the merge point
      (H = ``cfg.lag_horizon``; inf: none coming, 1);
    * zone_occupied: 1 while a conflicting vehicle is inside the conflict zone, else 0;
    * stop_line_distance: clip(d, -D, D) / D, metres from the front bumper to the yield line (negative past
      it; D = ``cfg.distance_scale``);
    * leader_gap: min(gap, D) / D, the bumper-to-bumper gap to the vehicle ahead (inf: none, 1).
    """
    horizon, scale = cfg.lag_horizon, cfg.distance_scale
    return np.array(
        [
            min(lag, horizon) / horizon,
            float(zone_occupied),
            max(-scale, min(stop_line_distance, scale)) / scale,
            min(leader_gap, scale) / scale if not math.isnan(leader_gap) else 1.0,
        ],
        dtype=np.float32,
    )
