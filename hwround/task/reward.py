"""The paper's reward, term by term (section Reward): r_t = r_danger + r_terminal + r_indecision + r_speed.

Every term is a small pure function of the quantities the paper names; ``alpha = 1 - aggressiveness``, clipped
at 0 (:func:`alpha`).
"""

from __future__ import annotations

from hwround.config.schema import RewardConfig
from hwround.task.actions import OutputState

OUTCOMES = ("reach", "crash", "time_over")


def alpha(aggressiveness: float) -> float:
    """alpha = max(0, 1 - aggressiveness): how much danger costs this driver.

    The paper trains with aggressiveness in [0, 1], where alpha = 1 - aggressiveness in [0, 1]. Its evaluation
    sweeps beyond (-1 to 2); there, a timid driver (aggressiveness < 0) weighs danger more (alpha > 1), but
    alpha is clipped at 0 above aggressiveness 1, so that no aggressiveness the env accepts makes a crash pay
    (at aggressiveness 2, 1 - 2 = -1 would turn -beta - gamma * alpha into +1.6) or tailgating earn reward.
    """
    return max(0.0, 1.0 - aggressiveness)


def safety_distance_violated(gap_to_leader: float, speed: float, cfg: RewardConfig) -> bool:
    """d_s: the gap to the passive in front is shorter than the distance the active travels in 1 s."""
    return gap_to_leader < speed * cfg.safety_time


def cuts_in_front(distance_of_passive_behind: float, passive_speed: float, cfg: RewardConfig) -> bool:
    """c_f: the active is inside the region a circulating passive travels in 3 s (measured along its path)."""
    return 0.0 <= distance_of_passive_behind < passive_speed * cfg.cut_in_time


def r_danger(aggressiveness: float, d_s: bool, c_f: bool, cfg: RewardConfig) -> float:
    """r_danger = -w_ds * alpha * d_s - w_cf * alpha * c_f."""
    a = alpha(aggressiveness)
    return -cfg.w_safety_distance * a * float(d_s) - cfg.w_cut_in * a * float(c_f)


def r_terminal(outcome: str | None, aggressiveness: float, cfg: RewardConfig) -> float:
    """+1 on a reach, -beta - gamma * alpha on a crash, -1 on a time-over, 0 while the episode goes on."""
    if outcome is None:
        return 0.0
    if outcome == "reach":
        return cfg.reach
    if outcome == "crash":
        return -cfg.crash_base - cfg.crash_alpha * alpha(aggressiveness)
    if outcome == "time_over":
        return cfg.time_over
    raise ValueError(f"unknown outcome {outcome!r}; allowed: {OUTCOMES} or None")


def r_indecision(second_to_last: int, last: int, cfg: RewardConfig) -> float:
    """Penalty for leaving Permitted: L2 = Permitted and L1 = Caution or Not Permitted."""
    if second_to_last != OutputState.PERMITTED:
        return 0.0
    if last == OutputState.CAUTION:
        return cfg.permitted_to_caution
    if last == OutputState.NOT_PERMITTED:
        return cfg.permitted_to_not_permitted
    return 0.0


def r_speed(speed: float, target_speed: float, cfg: RewardConfig) -> float:
    """r_speed = psi * speed / target speed."""
    return cfg.speed * speed / target_speed
