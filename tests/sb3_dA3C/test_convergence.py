"""Convergence that cannot flake: the real learner loop of DA3C and A3C, one learner in one process with a
fixed seed, learns CartPole-v1, and the run repeats exactly."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import pytest
import torch
from test_learner import cartpole_spec

from sb3_dA3C.common.learner import LearnerSpec, run_learner

pytestmark = pytest.mark.slow


class LearningExchange:
    """One learner's global network and Adam in-process, with a deterministic 10-episode evaluation of the
    global network every ``every`` frames; stops at ``target`` or after ``budget`` frames."""

    def __init__(self, spec: LearnerSpec, lr: float, every: int, budget: int, target: float) -> None:
        self.global_policy = spec.make_policy()
        self.optimizer = torch.optim.Adam(self.global_policy.parameters(), lr=lr)
        self.every, self.budget, self.target = every, budget, target
        self.frames, self.next_at, self.evaluations = 0, every, []
        self.env = gym.make("CartPole-v1")

    def pull(self, local) -> None:
        local.load_state_dict(self.global_policy.state_dict())

    def push(self, worker, grads, episodes) -> None:
        for param, grad in zip(self.global_policy.parameters(), grads):
            param.grad = grad
        self.optimizer.step()

    def stopped(self) -> bool:
        return self.frames >= self.budget or max(self.evaluations, default=0.0) >= self.target

    def report(self, report) -> None:
        assert report.error is None, report.error
        self.frames += len(report.rewards)
        if self.frames >= self.next_at:
            self.next_at += self.every
            self.evaluations.append(self._evaluate())

    def _evaluate(self, episodes: int = 10) -> float:
        total = 0.0
        for k in range(episodes):
            obs, _ = self.env.reset(seed=10_000 + k)
            done = False
            while not done:
                action, _ = self.global_policy.predict(obs, deterministic=True)
                obs, reward, terminated, truncated, _ = self.env.step(int(action))
                total, done = total + reward, terminated or truncated
        return total / episodes


@pytest.mark.parametrize("n_steps", [None, 5], ids=["DA3C", "A3C"])
def test_one_learner_learns_cartpole_and_the_run_repeats_exactly(n_steps):
    """The real learner loop, in one process with a fixed seed: deterministic, so a convergence check that
    cannot flake. (Several asynchronous learners are not: ``benchmarks/cartpole_budget.py`` measures those.)"""

    def run(budget):
        torch.manual_seed(0)
        spec = dataclasses.replace(cartpole_spec(n_steps), env_factory=lambda: gym.make("CartPole-v1"))
        exchange = LearningExchange(spec, lr=1e-3, every=5_000, budget=budget, target=475)
        run_learner(0, spec, exchange)
        return exchange.evaluations

    evaluations = run(100_000)
    assert max(evaluations) >= 475, f"best {max(evaluations):.0f} in {5_000 * len(evaluations)} frames"
    assert run(10_000) == evaluations[:2]  # the same run again, as far as its first two evaluations
