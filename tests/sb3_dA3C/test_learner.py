"""The learner loop in-process, against a recording exchange: frozen copies, one update per episode, slots.

The env perturbs the global network at every step (as other learners' updates would), so a learner that
read the global network mid-episode would push a different gradient than the one recomputed here from the
copy it took at the episode's start.
"""

from __future__ import annotations

import copy
import dataclasses

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.utils import ConstantSchedule
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_dA3C.common.learner import LearnerSpec, Slot, run_learner


class RecordingExchange:
    """Global network + Adam in-process; records each pull (which copy, what parameters) and each push."""

    def __init__(self, spec: LearnerSpec, max_pushes: int) -> None:
        torch.manual_seed(0)
        self.global_policy = spec.make_policy()
        self.optimizer = torch.optim.Adam(self.global_policy.parameters(), lr=1e-2)
        self.max_pushes = max_pushes
        self.pulls: list[tuple[int, dict]] = []
        self.pushes: list[tuple[list, int]] = []
        self.reports = []

    def pull(self, local) -> None:
        snapshot = copy.deepcopy(self.global_policy.state_dict())
        local.load_state_dict(snapshot)
        self.pulls.append((id(local), snapshot))

    def push(self, worker, grads, episodes) -> None:
        self.pushes.append(([None if g is None else g.clone() for g in grads], episodes))
        for param, grad in zip(self.global_policy.parameters(), grads):
            param.grad = grad
        self.optimizer.step()

    def stopped(self) -> bool:
        return len(self.pushes) >= self.max_pushes

    def report(self, report) -> None:
        assert report.error is None, report.error
        self.reports.append(report)

    def perturb(self) -> None:
        with torch.no_grad():
            for param in self.global_policy.parameters():
                param.add_(0.01)


class Recorder(gym.Wrapper):
    """Records (observation, action, reward) per episode, and perturbs the global network at every step."""

    def __init__(self, env: gym.Env, exchange: RecordingExchange) -> None:
        super().__init__(env)
        self.exchange = exchange
        self.episodes: list[list[tuple]] = []

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.last_obs = obs
        self.episodes.append([])
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.episodes[-1].append((self.last_obs, np.asarray(action), reward))
        assert not truncated  # the recomputation below bootstraps from 0
        self.last_obs = obs
        self.exchange.perturb()
        return obs, reward, terminated, truncated, info


def cartpole_spec(n_steps=None) -> LearnerSpec:
    env = gym.make("CartPole-v1")
    return LearnerSpec(
        env_factory=None,
        policy_class=ActorCriticPolicy,
        policy_kwargs={},
        observation_space=env.observation_space,
        action_space=env.action_space,
        lr_schedule=ConstantSchedule(1e-2),
        n_steps=n_steps,
        gamma=0.99,
        ent_coef=0.01,
        vf_coef=0.5,
        max_grad_norm=40.0,
        seed=0,
    )


def _expected_grads(spec: LearnerSpec, snapshot: dict, segment: list[tuple]) -> list:
    slot = Slot(spec.make_policy())
    slot.policy.load_state_dict(snapshot)
    for obs, action, reward in segment:
        slot.record(obs, action, reward)
    grads, _ = slot.gradient(None, spec)
    return grads


def _assert_same(pushed: list, expected: list) -> None:
    assert len(pushed) == len(expected)
    for a, b in zip(pushed, expected):
        torch.testing.assert_close(a, b, rtol=0, atol=0)


def test_da3c_copy_stays_frozen_for_the_whole_episode():
    spec = cartpole_spec()
    exchange = RecordingExchange(spec, max_pushes=6)
    recorder = Recorder(gym.make("CartPole-v1"), exchange)
    spec = dataclasses.replace(spec, env_factory=lambda: recorder)
    run_learner(0, spec, exchange)
    # One pull at the start, then one after each update: never mid-episode.
    assert len(exchange.pulls) == len(exchange.pushes) + 1 == 7
    # One update per finished episode, each counting one episode.
    assert [episodes for _, episodes in exchange.pushes] == [1] * 6
    for k, (grads, _) in enumerate(exchange.pushes):
        snapshot = exchange.pulls[k][1]
        _assert_same(grads, _expected_grads(spec, snapshot, recorder.episodes[k]))
        # ... while the global network moved on under it during that episode.
        assert not torch.equal(snapshot["action_net.weight"], exchange.pulls[k + 1][1]["action_net.weight"])
    # The main process sees every step once, one report per update.
    assert sum(len(r.rewards) for r in exchange.reports) == sum(len(e) for e in recorder.episodes[:6])
    assert [r.updates for r in exchange.reports] == [1] * 6


def test_a3c_pushes_every_n_steps():
    spec = cartpole_spec(n_steps=5)
    exchange = RecordingExchange(spec, max_pushes=40)
    spec = dataclasses.replace(spec, env_factory=lambda: gym.make("CartPole-v1"))
    run_learner(0, spec, exchange)
    lengths = [len(r.rewards) for r in exchange.reports]
    # Every segment has exactly n_steps steps, unless the episode ended first.
    assert all(n == 5 or (r.dones[-1] and n < 5) for n, r in zip(lengths, exchange.reports))
    assert sum(lengths) >= 5 * 40 - 5 * sum(e for _, e in exchange.pushes)
    assert len(exchange.pulls) == 41


def test_each_slot_of_a_vec_env_is_its_own_learner():
    """Two actives (slots) in one env: each keeps its own frozen copy, updated at its own episodes' ends."""
    spec = cartpole_spec()
    exchange = RecordingExchange(spec, max_pushes=8)
    recorders: list[Recorder] = []

    def factory():
        def one():
            recorders.append(Recorder(gym.make("CartPole-v1"), exchange))
            return recorders[-1]

        return DummyVecEnv([one, one])

    spec = dataclasses.replace(spec, env_factory=factory)
    run_learner(0, spec, exchange)
    slot_of = {exchange.pulls[0][0]: 0, exchange.pulls[1][0]: 1}  # the first pull of each slot's copy
    assert len(slot_of) == 2 and len(exchange.pulls) == 2 + len(exchange.pushes)
    snapshots = {0: exchange.pulls[0][1], 1: exchange.pulls[1][1]}
    finished = {0: 0, 1: 0}
    for (grads, episodes), (copy_id, next_snapshot) in zip(exchange.pushes, exchange.pulls[2:]):
        k = slot_of[copy_id]  # the slot that pushed is the one whose copy is refreshed right after
        _assert_same(grads, _expected_grads(spec, snapshots[k], recorders[k].episodes[finished[k]]))
        assert episodes == 1
        snapshots[k] = next_snapshot
        finished[k] += 1
    assert finished[0] > 0 and finished[1] > 0


def test_learner_errors_are_reported_not_raised():
    spec = dataclasses.replace(cartpole_spec(), env_factory=_raise)
    exchange = RecordingExchange(spec, max_pushes=1)
    exchange.report = lambda report: exchange.reports.append(report)
    run_learner(3, spec, exchange)
    (report,) = exchange.reports
    assert report.worker == 3 and "no such roundabout" in report.error


def _raise():
    raise FileNotFoundError("no such roundabout")


def test_box_actions_are_clipped_for_the_env_only():
    from sb3_dA3C.common.learner import _env_action

    space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    raw = np.array([1.7, -0.25], dtype=np.float32)
    np.testing.assert_array_equal(_env_action(raw, space), np.array([1.0, -0.25], dtype=np.float32))
    np.testing.assert_array_equal(raw, np.array([1.7, -0.25], dtype=np.float32))  # the loss keeps the sample


def test_anchor_pulls_the_gradient_towards_the_reference_policy():
    """With only the anchor term (no reward signal, no critic, no entropy), a step down the pushed gradient
    brings the policy's action probabilities closer to the reference's, on the states of the episode."""
    spec = dataclasses.replace(cartpole_spec(), ent_coef=0.0, vf_coef=0.0)
    torch.manual_seed(1)
    reference = spec.make_policy()
    with torch.no_grad():  # SB3 starts the action head near 0: make the reference clearly prefer some actions
        reference.action_net.weight.normal_(0.0, 1.0)
    policy = spec.make_policy()
    spec = dataclasses.replace(spec, anchor_coef=1.0, anchor_state=reference.state_dict())
    slot = Slot(policy, spec.make_anchor())
    env = gym.make("CartPole-v1")
    obs, _ = env.reset(seed=0)
    for _ in range(20):
        action = slot.act(obs)
        slot.record(obs, action, 0.0)  # zero rewards and returns: the policy-gradient term is -log p * (0 - V)
        obs, *_ = env.step(int(action))
    states = torch.as_tensor(np.stack(slot.observations))
    policy_only = dataclasses.replace(spec, anchor_coef=0.0)

    def kl() -> float:
        with torch.no_grad():
            p0 = reference.get_distribution(states).distribution.probs
            p = policy.get_distribution(states).distribution.probs
        return float((p0 * (p0.log() - p.log())).sum(-1).mean())

    before = kl()
    observations, actions = list(slot.observations), list(slot.actions)
    grads, parts = slot.gradient(None, spec)
    assert parts["anchor_kl"] == pytest.approx(before, rel=1e-5)
    # The same segment without the anchor: the difference of the two gradients is the anchor's alone.
    slot.observations, slot.actions, slot.rewards = observations, actions, [0.0] * len(actions)
    plain, _ = slot.gradient(None, policy_only)
    with torch.no_grad():
        for p, g, g0 in zip(policy.parameters(), grads, plain):
            p.sub_(0.5 * (g - g0))
    assert kl() < before


def test_an_anchor_needs_a_reference_and_a_weight():
    spec = cartpole_spec()
    assert spec.make_anchor() is None
    reference = spec.make_policy()
    assert dataclasses.replace(spec, anchor_state=reference.state_dict()).make_anchor() is None  # weight 0
    anchor = dataclasses.replace(spec, anchor_coef=0.1, anchor_state=reference.state_dict()).make_anchor()
    assert all(not p.requires_grad for p in anchor.parameters())


@pytest.mark.parametrize("chunk", [16, 5])
def test_images_go_through_the_learner_in_channels_last_memory_with_the_same_numbers(chunk, monkeypatch):
    """A learner stacks image observations into channels-last memory and holds its copy's convolutions so (the
    fast layout for oneDNN's CPU convolutions), and runs the features extractor over the episode in chunks
    (here one chunk of 12 steps, and chunks of 5, 5, 2): its gradient is the one of the plain layout, in one
    batch, to float precision."""
    from sb3_dA3C.common import learner
    from sb3_dA3C.common.learner import _stack, _to_tensor

    monkeypatch.setattr(learner, "FEATURE_CHUNK", chunk)
    from hwround.task.network import InsertionExtractor

    space = gym.spaces.Dict(
        {
            "image": gym.spaces.Box(0, 255, (8, 84, 84), dtype=np.uint8),
            "vector": gym.spaces.Box(-10, 10, (6,), dtype=np.float32),
        }
    )
    rng = np.random.default_rng(0)
    steps = [space.sample() | {"image": rng.integers(0, 256, (8, 84, 84), dtype=np.uint8)} for _ in range(12)]
    batch = _to_tensor(_stack(steps), batched=True)
    assert batch["image"].is_contiguous(memory_format=torch.channels_last)
    assert torch.equal(batch["image"], torch.as_tensor(np.stack([s["image"] for s in steps])))
    assert _to_tensor(steps[0])["image"].is_contiguous(memory_format=torch.channels_last)
    spec = dataclasses.replace(
        cartpole_spec(),
        observation_space=space,
        action_space=gym.spaces.Discrete(3),
        policy_class=__import__("stable_baselines3.common.policies", fromlist=["x"]).MultiInputActorCriticPolicy,
        policy_kwargs={"features_extractor_class": InsertionExtractor},
    )
    torch.manual_seed(0)
    policy = spec.make_policy()
    plain = copy.deepcopy(policy)  # contiguous weights, fed contiguous tensors below
    slot = Slot(policy)
    assert slot.policy.features_extractor.cnn[0].weight.is_contiguous(memory_format=torch.channels_last)
    actions = [np.int64(k % 3) for k in range(len(steps))]
    for obs, action in zip(steps, actions):
        slot.record(obs, action, 0.1)
    grads, _ = slot.gradient(None, spec)
    # The same loss by the plain layout.
    contiguous = {key: torch.as_tensor(np.stack([s[key] for s in steps])) for key in ("image", "vector")}
    values, log_prob, entropy = plain.evaluate_actions(contiguous, torch.as_tensor(np.array(actions)))
    from sb3_dA3C.common.losses import actor_critic_loss, discounted_returns

    returns = torch.as_tensor(discounted_returns(np.full(len(steps), 0.1), spec.gamma, 0.0), dtype=torch.float32)
    loss, _ = actor_critic_loss(log_prob, values.flatten(), entropy, returns, spec.vf_coef, spec.ent_coef)
    loss.backward()
    torch.nn.utils.clip_grad_norm_(plain.parameters(), spec.max_grad_norm)
    for got, param in zip(grads, plain.parameters()):
        assert got.is_contiguous()  # pushed in the global network's layout
        torch.testing.assert_close(got, param.grad, rtol=1e-4, atol=1e-6)


@pytest.mark.parametrize("shared", [True, False])
def test_chunked_features_are_the_batch_features_chunk_by_chunk(shared):
    """The gradient pass's features extractor runs 5, 5, 2 observations at a time (12, chunks of 5), and the
    features are those of the whole batch at once; with separate actor and critic extractors, both of them."""
    from sb3_dA3C.common.learner import chunked_features

    spec = dataclasses.replace(cartpole_spec(), policy_kwargs={"share_features_extractor": shared})
    policy = spec.make_policy()
    obs = torch.as_tensor(np.random.default_rng(0).normal(size=(12, 4)), dtype=torch.float32)
    sizes = []
    extract = policy.extract_features

    def counted(batch, *args):
        sizes.append(len(batch))
        return extract(batch, *args)

    policy.extract_features = counted
    got = chunked_features(policy, obs, chunk=5)
    assert sizes == [5, 5, 2]
    want = extract(obs)
    for part_got, part_want in zip(got if not shared else [got], want if not shared else [want]):
        torch.testing.assert_close(part_got, part_want)
