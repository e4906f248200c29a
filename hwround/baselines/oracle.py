"""``oracle``: the benchmark's ceiling, a planner with perfect foresight (privileged and non-causal).

At each decision it copies the env (:meth:`RoundaboutInsertionEnv.snapshot`, exact: the copy's future is the
env's own for the same actions) and drives the copy with a plan to the episode's end:

1. *go*: Permitted from now on;
2. *creep, then go* (``oracle``'s default plans): Caution for one decision, then Permitted: Caution moves up
   with a queue where Not Permitted at rest never does.

It takes the first action of the first plan whose copy reaches, and otherwise waits (Not Permitted). Once a
plan has reached, following it is certain to reach (the env is deterministic given the actions), so the oracle
commits to it and plans no more, unless the action taken was not its own: then it plans again, so that it can
label the states another driver reaches (DAgger's teacher). While no plan reaches it looks again every
``look_every`` decisions, waiting in between: a coarser look costs reach, never safety.

So the oracle enters at the first moment from which going (or creeping, then going) reaches: no wait-then-go
policy does better on the same episode, whatever it sees. Its failures are episodes where no such entry
reaches within the available time (plans outside this family, e.g. stopping again after the line, are not
tried). :attr:`OraclePolicy.last_episode` says which plan reached and how many rollouts it took.
"""

from __future__ import annotations

from dataclasses import dataclass

from hwround.baselines.base import NP, BaselinePolicy, P
from hwround.task.actions import OutputState

C = int(OutputState.CAUTION)
#: The plans, as (actions taken first, the action held after them).
PLANS: dict[str, tuple[tuple[int, ...], int]] = {"go": ((), P), "creep": ((C,), P)}


@dataclass
class OracleEpisode:
    """What the oracle did in the current episode: rollouts run, the plan it committed to and when."""

    rollouts: int = 0
    rollout_decisions: int = 0
    committed_plan: str | None = None
    committed_at: int | None = None


class OraclePolicy(BaselinePolicy):
    """Perfect foresight on env snapshots (see the module). ``oracle`` or ``oracle:<decisions between looks>``.

    :param look_every: decisions between two looks while no plan reaches (1: every decision).
    :param plans: names of :data:`PLANS` tried in order.
    """

    uses_observation = False
    name = "oracle"

    def __init__(self, look_every: int = 1, env=None, seed: int = 0, plans: tuple[str, ...] = ("go", "creep")):
        super().__init__(env, seed)
        if int(look_every) != look_every or look_every < 1:
            raise ValueError(f"oracle look_every = {look_every!r} is not allowed; allowed: an integer >= 1")
        unknown = [p for p in plans if p not in PLANS]
        if unknown or not plans:
            raise ValueError(f"oracle plans {list(plans)} are not allowed; allowed: a list of {sorted(PLANS)}")
        self.look_every, self.plans = int(look_every), tuple(plans)
        self._episode_key: tuple[int, int] | None = None
        self._queue: list[int] = []  # the committed plan's actions still to take
        self._held: int | None = None  # and the action held after them
        self._since_look = 0
        self._said: int | None = None  # the action it last returned
        self.last_episode = OracleEpisode()

    def act(self, active: int = 0) -> int:
        env = self.env
        if env is None:
            raise ValueError("oracle needs the env it plans on: make_policy('oracle', env)")
        self._new_episode_check(env, active)
        if self._held is not None and env.actives[active].last_action != self._said:
            # Another driver took another action (the oracle labels a student's states, DAgger): the committed
            # plan is no longer the future; plan again from here.
            self._queue, self._held, self._since_look = [], None, 0
        self._said = self._decide(env, active)
        return self._said

    def _decide(self, env, active: int) -> int:
        if self._held is not None:
            return self._queue.pop(0) if self._queue else self._held
        if self._since_look % self.look_every == 0:
            for name in self.plans:
                first, held = PLANS[name]
                if self._reaches(env, active, [*first], held):
                    self._commit(name, [*first], held, env, active)
                    return self._queue.pop(0) if self._queue else held
        self._since_look += 1
        return NP

    # ------------------------------------------------------------------------------------------ planning

    def _new_episode_check(self, env, k: int) -> None:
        """A new active (a reset, or the next episode of continuous traffic) starts a new plan."""
        active = env.actives[k]
        key = (id(active), active.vehicle_id)
        if key != self._episode_key:
            self._episode_key = key
            self._queue, self._held, self._since_look = [], None, 0
            self.last_episode = OracleEpisode()

    def _reaches(self, env, k: int, first: list[int], held: int) -> bool:
        """Whether a copy of ``env`` driven by the plan (``first``, then ``held``) ends active ``k``'s episode
        with a reach; the other actives keep their last output state."""
        copy = env.snapshot()
        copy.set_observation_enabled(False)  # dynamics only: the images are not read
        others = [a.last_action if a.last_action is not None else NP for a in copy.actives]
        steps = 0
        while copy.actives[k].outcome is None:
            actions = list(others)
            actions[k] = first[steps] if steps < len(first) else held
            copy.step_actives(actions)
            steps += 1
        self.last_episode.rollouts += 1
        self.last_episode.rollout_decisions += steps
        return copy.actives[k].outcome == "reach"

    def _commit(self, name: str, first: list[int], held: int, env, k: int) -> None:
        self._queue, self._held = list(first), held
        self.last_episode.committed_plan = name
        self.last_episode.committed_at = env.actives[k].decisions
