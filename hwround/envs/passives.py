"""The passives' multi-agent training env: every passive of a roundabout is a slot of an SB3 ``VecEnv``.

As the authors' passives (Bacchiani et al. 2019; the paper's Multi-agent A3C): one shared policy, one learner
slot per vehicle, all in the same roundabout, so what one learns changes what the others face. With sb3_dA3C
each slot keeps its own frozen copy of the network for its vehicle's whole episode (D-A3C) and sends its update
when that episode ends (:mod:`sb3_dA3C.common.learner`).

The roundabout holds exactly as many learned passives as the level's maximum (``max_vehicles``: 4 / 6 / 8 on
``train``; with several levels, as many slots as the largest, and the level drawn anew every ``level_period``
simulated seconds caps how many of them drive: the others wait off the map), each driven by its slot's action
through the :class:`~hwround.traffic.drivers.LearnedDriver` (the same observation the driver computes when it
drives on its own). A slot's episode is its vehicle's trip, from the
start of an approach to the end of its route (reach), a collision (crash: both vehicles leave) or its available
time running out (time-over: it leaves). Its slot then gets a new vehicle at a random entry with room; when no
entry has room, the slot waits off the map (an observation of zeros, ``on_road`` = 0, reward 0) and retries at
every decision.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from hwround.config.schema import DriverConfig, SimulationConfig
from hwround.envs.vec import OneWorldVecEnv
from hwround.scenarios import make_scenario
from hwround.traffic import TrafficSimulator
from hwround.traffic.drivers.learned import (
    CLIP,
    OBSERVATION_SIZE,
    LearnedDriver,
    available_time,
    cutting_in,
    desired_speed,
    step_rewards,
    terminal_reward,
)

#: The observation of a slot waiting off the map for room to appear.
OFF_MAP = np.zeros(OBSERVATION_SIZE, dtype=np.float32)
#: Simulated seconds between two draws of the level when several are mixed: a few trips each (30-60 s on train).
LEVEL_PERIOD = 300.0


class PassiveTrainingVecEnv(OneWorldVecEnv):
    """The learned passives of one roundabout as VecEnv slots (one decision period per step).

    :param scenario: a scenario name or path (``train``, ...); ``scenario_seed`` for procedural ones.
    :param level: the traffic level whose ``max_vehicles`` is the number of slots; several (the training
        config's ``level_mix``): one drawn uniformly every ``level_period`` simulated seconds.
    :param drivers: styles (aggressiveness U[...], target speeds, sizes) and ``drivers.learned`` (actions,
        observation scales, reward).
    :param simulation: the simulator's numerics (its decision frequency is the slots' step).
    :param seed: seed of the traffic (spawn entries, routes, styles).
    :param level_period: simulated seconds between two draws of the level (several levels only).
    """

    def __init__(
        self,
        scenario: str = "train",
        level: str | Sequence[str] = "high",
        drivers: DriverConfig | None = None,
        simulation: SimulationConfig | None = None,
        scenario_seed: int = 0,
        seed: int = 0,
        level_period: float = LEVEL_PERIOD,
    ) -> None:
        self.drivers = drivers or DriverConfig()
        self.learned = self.drivers.learned
        self.roundabout = make_scenario(scenario, seed=scenario_seed)
        self.levels = [level] if isinstance(level, str) else list(level)
        for name in self.levels:
            if name not in self.roundabout.levels:
                raise ValueError(f"traffic level {name!r} is not one of {list(self.roundabout.levels)}")
        if not self.levels or not level_period > 0.0:
            raise ValueError(f"need at least one level and level_period > 0 s, got {level!r} and {level_period!r}")
        self.level_period = float(level_period)
        self.level = self.levels[0]
        self._level_until = np.inf
        largest = max(self.levels, key=lambda name: self.roundabout.levels[name].max_vehicles)
        slots = self.roundabout.levels[largest].max_vehicles
        self.world = self
        self.driver = LearnedDriver(self.drivers)
        self.driver.given = {}
        self.sim = TrafficSimulator(
            self.roundabout,
            largest,
            self.drivers,
            simulation,
            policy=self.driver,
            seed=seed,
            extra_capacity=0,
            arrival_rates=np.zeros(self.roundabout.n_legs),  # no arrivals: the slots are the traffic
        )
        self.longest_route = float(self.sim.table.length.max())
        self.render_mode = None
        observation_space = gym.spaces.Box(-CLIP, CLIP, (OBSERVATION_SIZE,), np.float32)
        super().__init__(slots, observation_space, gym.spaces.Discrete(len(self.learned.accelerations)))
        self.ids = np.full(slots, -1, dtype=np.int64)  # the vehicle of each slot, -1 while off the map
        self.returns = np.zeros(slots)
        self.lengths = np.zeros(slots, dtype=np.int64)
        self._actions = np.ones(slots, dtype=np.int64)
        self._seed: int | None = seed
        self.rng = np.random.default_rng(seed)

    # ------------------------------------------------------------------------------------------ VecEnv

    def reset(self) -> np.ndarray:
        if self._seed is not None:
            self.rng = np.random.default_rng(self._seed)
            self.sim.reset(self._seed)
            self._seed = None
        else:
            self.sim.reset(int(self.rng.integers(2**31)))
        self.ids[:] = -1
        self.returns[:] = 0.0
        self.lengths[:] = 0
        self._draw_level()
        for k in range(self.num_envs):
            self._spawn(k)
        return self._observations()

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions, dtype=np.int64).reshape(self.num_envs)

    def step_wait(self):
        sim = self.sim
        self.driver.given = {int(i): int(a) for i, a in zip(self.ids, self._actions) if i >= 0}
        before = self._snapshot()
        crashed: set[int] = set()
        for _ in range(sim.decision_every):
            for a, b in sim.step():
                crashed.update((int(a), int(b)))
        rewards = self._step_rewards(before)
        dones = np.zeros(self.num_envs, dtype=bool)
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for k, vid in enumerate(self.ids):
            if vid < 0:
                continue
            outcome = self._outcome(int(vid), crashed)
            if outcome is None:
                continue
            _, _, aggressiveness, target = before[int(vid)]
            rewards[k] += terminal_reward(outcome, aggressiveness, self.learned.reward)
            dones[k] = True
            infos[k] = {
                "outcome": outcome,
                "is_success": outcome == "reach",
                "aggressiveness": aggressiveness,
                "target_speed": target,
            }
            if sim.has_vehicle(int(vid)):
                sim.remove_vehicle(int(vid))
        self.returns += rewards
        self.lengths += self.ids >= 0
        for k in np.flatnonzero(dones):
            # Its vehicle has left the road: a trip's end is terminal, so nothing reads this but SB3's checks.
            infos[k]["terminal_observation"] = OFF_MAP
            infos[k]["TimeLimit.truncated"] = False
            infos[k]["episode"] = {"r": float(self.returns[k]), "l": int(self.lengths[k]), "t": sim.time}
            self.returns[k], self.lengths[k] = 0.0, 0
            self.ids[k] = -1
        if sim.time >= self._level_until:
            self._draw_level()
        for k in np.flatnonzero(self.ids < 0):
            self._spawn(int(k))
        return self._observations(), rewards.astype(np.float32), dones, infos

    # ------------------------------------------------------------------------------------------ parts

    def _draw_level(self) -> None:
        """The level of the next ``level_period`` seconds (a single level: kept for good)."""
        if len(self.levels) > 1:
            self.level = self.levels[int(self.rng.integers(len(self.levels)))]
            self._level_until = self.sim.time + self.level_period

    def _spawn(self, k: int) -> None:
        """A new vehicle for slot ``k`` at a random entry with room (none, or the level's maximum on the road:
        the slot stays off the map)."""
        if int((self.ids >= 0).sum()) >= self.roundabout.levels[self.level].max_vehicles:
            return
        for leg in self.rng.permutation(self.roundabout.n_legs):
            vid = self.sim.spawn_at(int(leg))
            if vid is not None:
                self.ids[k] = vid
                return

    def _snapshot(self) -> dict[int, tuple[float, float, float, float]]:
        """Per live vehicle: arc length, arc length at which it leaves its route, aggressiveness, target speed."""
        sim, veh = self.sim, self.sim.live()
        end = sim.table.length[veh.route] - veh.length / 2
        return {
            int(i): (float(s), float(e), float(a), float(v))
            for i, s, e, a, v in zip(veh.id, veh.s, end, veh.aggressiveness, veh.target_speed)
        }

    def _outcome(self, vid: int, crashed: set[int]) -> str | None:
        if vid in crashed:
            return "crash"
        row = self.sim.find_row(vid)
        if row is None:
            return "reach"  # the simulator removes a vehicle at its route's end
        veh = self.sim.live()
        budget = available_time(self.sim.table.length[veh.route[row]], veh.target_speed[row], self.learned)
        return "time_over" if self.sim.time - veh.spawn_time[row] > budget else None

    def _step_rewards(self, before: dict[int, tuple[float, float, float, float]]) -> np.ndarray:
        """Each slot's reward for the decision period just simulated (terminal terms apart)."""
        sim, veh, t = self.sim, self.sim.live(), self.sim.table
        out = np.zeros(self.num_envs)
        live = [(k, int(vid)) for k, vid in enumerate(self.ids) if vid >= 0]
        rows = np.array([sim.find_row(vid) if sim.has_vehicle(vid) else -1 for _, vid in live], dtype=np.int64)
        slots = np.array([k for k, _ in live], dtype=np.int64)
        start = np.array([before[vid][0] for _, vid in live])
        on = rows >= 0
        # A vehicle gone at its route's end drove the rest of its route, and nothing else is charged.
        gone_progress = np.array([before[vid][1] for _, vid in live]) - start
        out[slots[~on]] = self.learned.reward.progress * gone_progress[~on] / self.longest_route
        if on.any():
            r = rows[on]
            cut = (
                cutting_in(self.driver.observe(sim.driver_view())[r], self.learned)
                if self.learned.reward.cut_in
                else None
            )
            desired = desired_speed(
                veh.target_speed[r], veh.lateral_acceleration[r], t.kappa_at(veh.route[r], sim.view.front[r])
            )
            out[slots[on]] = step_rewards(
                veh.s[r] - start[on],
                veh.v[r],
                desired,
                sim.view.leader_gap[r],
                veh.aggressiveness[r],
                self.longest_route,
                self.learned.reward,
                cut,
            )
        return out

    def _observations(self) -> np.ndarray:
        sim = self.sim
        all_obs = self.driver.observe(sim.driver_view())
        out = np.tile(OFF_MAP, (self.num_envs, 1))
        for k, vid in enumerate(self.ids):
            row = sim.find_row(int(vid)) if vid >= 0 else None
            if row is not None:
                out[k] = all_obs[row]
        return out

    # ------------------------------------------------------------------------------------------ the rest

    def close(self) -> None:
        pass
