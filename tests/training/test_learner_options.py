"""The learner-side options of learning from scratch, each against hand-computed values: exploration held in time
(``hold``), the auxiliary targets the env computes, and the auxiliary head and loss that read them."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3.common.policies import ActorCriticPolicy

from hwround.config.schema import AuxiliaryTargetsConfig
from hwround.task.auxiliary import TARGETS, auxiliary_targets
from sb3_dA3C import DA3C
from sb3_dA3C.common.learner import LearnerSpec, Slot
from sb3_dA3C.common.losses import actor_critic_loss, auxiliary_loss
from sb3_dA3C.common.policies import AuxiliaryMlpPolicy
from tests.envs.test_env import circulating, make_env, place_active, quiet
from tests.sb3_dA3C.test_learner import cartpole_spec as learner_spec


def _spec(policy_class=ActorCriticPolicy, policy_kwargs=None, **changes) -> LearnerSpec:
    # test_learner's CartPole spec, without clipping: the gradients below are compared to hand-derived ones.
    return dataclasses.replace(
        learner_spec(), policy_class=policy_class, policy_kwargs=policy_kwargs or {}, max_grad_norm=1e9, **changes
    )


# ---------------------------------------------------------------------------------------------- the loss


def test_held_steps_leave_the_policy_gradient_and_entropy_means():
    returns = torch.tensor([1.5, 1.0, 2.0])
    values = torch.tensor([1.0, 1.5, 1.0])
    log_probs = torch.log(torch.tensor([0.5, 0.25, 0.5]))
    entropy = torch.tensor([0.6, 0.3, 0.9])
    sampled = torch.tensor([1.0, 0.0, 1.0])  # step 1 held the action sampled at step 0
    _, parts = actor_critic_loss(log_probs, values, entropy, returns, 0.5, 0.01, sampled=sampled)
    # A = [0.5, -0.5, 1.0]: policy = -(ln .5 * .5 + ln .5 * 1) / 2; entropy = (0.6 + 0.9) / 2
    assert parts["policy_loss"] == pytest.approx(-(np.log(0.5) * 0.5 + np.log(0.5) * 1.0) / 2)
    assert parts["entropy_loss"] == pytest.approx(-0.75)
    assert parts["value_loss"] == pytest.approx((0.25 + 0.25 + 1.0) / 3)  # the critic learns every step
    every = actor_critic_loss(log_probs, values, entropy, returns, 0.5, 0.01, sampled=torch.ones(3))[1]
    assert every == actor_critic_loss(log_probs, values, entropy, returns, 0.5, 0.01)[1]
    nothing = actor_critic_loss(log_probs, values, entropy, returns, 0.5, 0.01, sampled=torch.zeros(3))[1]
    assert nothing["policy_loss"] == 0.0  # an A3C segment that only held: no division by zero


def test_auxiliary_loss_hand_values():
    predicted = torch.tensor([[0.5, 1.0], [0.0, 0.0]])
    targets = torch.tensor([[1.0, 1.0], [0.0, 2.0]])
    # (0.25 + 0) and (0 + 4), averaged over the 2 steps
    assert float(auxiliary_loss(predicted, targets)) == pytest.approx(2.125)
    returns, values, log_probs, entropy = torch.zeros(2), torch.zeros(2), torch.zeros(2), torch.zeros(2)
    loss, parts = actor_critic_loss(
        log_probs, values, entropy, returns, 0.5, 0.0, aux=(predicted, targets), aux_coef=0.4
    )
    assert parts["aux_loss"] == pytest.approx(2.125) and float(loss) == pytest.approx(0.4 * 2.125)


# ---------------------------------------------------------------------------------------------- the slot


def test_hold_keeps_each_sampled_action_for_its_drawn_length():
    spec = _spec()
    torch.manual_seed(0)
    slot = Slot(spec.make_policy(), hold=(3, 3), rng=np.random.default_rng(0))
    env = gym.make("CartPole-v1")
    obs, _ = env.reset(seed=0)
    actions, sampled = [], []
    for _ in range(9):
        actions.append(int(slot.act(obs)))
        sampled.append(slot.last_sampled)
    assert sampled == [True, False, False] * 3
    assert all(actions[k] == actions[k - k % 3] for k in range(9))
    slot.end_episode()  # a new episode samples at once
    slot.act(obs)
    assert slot.last_sampled


def test_hold_lengths_are_uniform_in_the_range():
    slot = Slot(_spec().make_policy(), hold=(1, 4), rng=np.random.default_rng(3))
    obs = np.zeros(4, dtype=np.float32)
    runs, length = [], 0
    for _ in range(4000):
        slot.act(obs)
        if slot.last_sampled and length:
            runs.append(length)
            length = 0
        length += 1
    counts = np.bincount(runs, minlength=5)[1:]
    assert set(runs) == {1, 2, 3, 4} and counts.min() > 0.8 * counts.mean()


def test_auxiliary_gradient_is_the_hand_derived_one_on_the_steps_with_targets():
    """The head's gradient is d/dW mean_t ||W phi_t + b - y_t||^2 = 2 mean_t (y_hat_t - y_t) phi_t^T over the
    steps that have targets (the last step, without one, is left out)."""
    spec = _spec(AuxiliaryMlpPolicy, {"auxiliary_targets": 2})
    torch.manual_seed(0)
    policy = spec.make_policy()
    with_aux = dataclasses.replace(spec, aux_coef=1.0)
    obs = np.random.default_rng(0).normal(size=(4, 4)).astype(np.float32)
    targets = [np.array([0.5, -1.0], np.float32), np.array([1.0, 0.0], np.float32), np.array([0.2, 0.3], np.float32)]
    slot = Slot(policy)
    for t in range(4):
        slot.record(obs[t], np.array(t % 2), 0.0, True, targets[t] if t < 3 else None)
    grads, parts = slot.gradient(None, with_aux)
    names = [name for name, _ in policy.named_parameters()]
    weight_grad = grads[names.index("aux_net.weight")]
    with torch.no_grad():
        phi = policy.extract_features(torch.as_tensor(obs[:3]))
        error = policy.aux_net(phi) - torch.as_tensor(np.stack(targets))
    torch.testing.assert_close(weight_grad, 2 * error.T @ phi / 3, rtol=1e-5, atol=1e-6)
    assert parts["aux_loss"] == pytest.approx(float(error.pow(2).sum(-1).mean()), rel=1e-5)
    # Without the weight the head gets no gradient, and the rest is the plain actor-critic gradient.
    for t in range(4):
        slot.record(obs[t], np.array(t % 2), 0.0, True, targets[t] if t < 3 else None)
    plain, parts = slot.gradient(None, spec)
    assert "aux_loss" not in parts and plain[names.index("aux_net.weight")] is None


# ---------------------------------------------------------------------------------------------- the targets


def test_auxiliary_targets_hand_values():
    cfg = AuxiliaryTargetsConfig(enabled=True, lag_horizon=10.0, distance_scale=50.0)
    np.testing.assert_allclose(auxiliary_targets(4.0, False, 25.0, 10.0, cfg), [0.4, 0.0, 0.5, 0.2])
    np.testing.assert_allclose(auxiliary_targets(np.inf, True, -80.0, np.inf, cfg), [1.0, 1.0, -1.0, 1.0])
    assert len(TARGETS) == 4 and auxiliary_targets(1.0, False, 0.0, 1.0, cfg).dtype == np.float32


def test_the_env_puts_the_targets_in_the_info_only_when_asked():
    env = make_env(auxiliary_targets={"enabled": True})
    env.reset(seed=0, options={"entry": 0, "exit": 1, "aggressiveness": 0.25, "target_speed": 10.0})
    quiet(env)
    place_active(env, 10.0)
    circulating(env, 6.0 * 3.0, 6.0)  # 3 s from the merge point at 6 m/s
    lag, occupied = env.merge_lag(env.actives[0])
    assert lag == pytest.approx(3.0) and not occupied
    _, _, _, _, info = env.step(1)  # Not Permitted: the active slows towards its line
    y = info["auxiliary_targets"]
    assert y.shape == (len(TARGETS),)
    assert y[0] == pytest.approx(env.merge_lag(env.actives[0])[0] / 10.0)
    assert y[2] == pytest.approx(env.distance_to_stop_line(env.actives[0]) / 50.0)
    assert y[3] == 1.0  # nothing ahead on the approach
    plain = make_env()
    plain.reset(seed=0)
    assert "auxiliary_targets" not in plain.step(0)[4]


# ---------------------------------------------------------------------------------------------- the algorithm


def test_da3c_with_an_auxiliary_head_saves_and_loads_it(tmp_path):
    model = DA3C("MlpPolicy", "CartPole-v1", aux_coef=0.5, aux_targets=3, hold=(2, 5), seed=0)
    assert isinstance(model.policy, AuxiliaryMlpPolicy) and model.policy.aux_net.out_features == 3
    model.save(tmp_path / "m.zip")
    loaded = DA3C.load(tmp_path / "m.zip")
    assert isinstance(loaded.policy, AuxiliaryMlpPolicy) and loaded.aux_coef == 0.5
    assert tuple(loaded.hold) == (2, 5)
    torch.testing.assert_close(loaded.policy.aux_net.weight, model.policy.aux_net.weight)
    obs = np.zeros(4, dtype=np.float32)
    assert loaded.predict(obs, deterministic=True)[0] == model.predict(obs, deterministic=True)[0]


@pytest.mark.parametrize(
    "kwargs, named",
    [
        ({"hold": (3, 1)}, "hold = (3, 1)"),
        ({"hold": (0, 2)}, "hold = (0, 2)"),
        ({"hold": 4}, "hold = 4"),
        ({"aux_coef": -1.0, "aux_targets": 2}, "aux_coef = -1.0"),
        ({"aux_coef": 1.0}, "aux_coef > 0 needs aux_targets"),
        ({"aux_targets": -2}, "aux_targets = -2"),
    ],
)
def test_bad_learner_options_are_named(kwargs, named):
    with pytest.raises(ValueError, match=named.replace("(", r"\(").replace(")", r"\)")):
        DA3C("MlpPolicy", "CartPole-v1", **kwargs)


# ---------------------------------------------------------------------------------------------- critic warm-up


def test_a_warming_critic_leaves_the_policy_where_it_is():
    returns = torch.tensor([1.5, 1.0, 2.0])
    values = torch.tensor([1.0, 1.5, 1.0])
    log_probs = torch.log(torch.tensor([0.5, 0.25, 0.5]))
    entropy = torch.tensor([0.6, 0.3, 0.9])
    loss, _ = actor_critic_loss(log_probs, values, entropy, returns, 0.5, 0.01, policy_coef=0.0)
    assert float(loss) == pytest.approx(0.5 * (0.25 + 0.25 + 1.0) / 3)  # the value term alone
    spec = _spec()
    torch.manual_seed(0)
    slot = Slot(spec.make_policy())
    obs = np.random.default_rng(1).normal(size=(3, 4)).astype(np.float32)
    for t in range(3):
        slot.record(obs[t], np.array(t % 2), 1.0)
    grads, _ = slot.gradient(None, spec, policy_learns=False)
    names = [name for name, _ in slot.policy.named_parameters()]
    # Zero for the policy head (Adam's moments start at 0, so it does not move), the critic's not.
    assert not grads[names.index("action_net.weight")].any() and grads[names.index("value_net.weight")].any()


def test_the_warm_up_counts_every_learners_frames_from_the_runs_start():
    spec = _spec(policy_warmup=1000, n_workers=2)
    assert not spec.policy_learns(499) and spec.policy_learns(500)
    resumed = dataclasses.replace(spec, frames_at_start=900)  # a resumed run goes on counting
    assert not resumed.policy_learns(49) and resumed.policy_learns(50)
    assert _spec().policy_learns(0)


# ---------------------------------------------------------------------------------------------- configs


@pytest.mark.parametrize(
    "changes, named",
    [
        ({"algorithm": {"aux_coef": 1.0}}, "task.auxiliary_targets.enabled"),
        ({"algorithm": {"name": "ppo", "aux_coef": 1.0}, "task": {"auxiliary_targets": {"enabled": True}}}, "aux_coef"),
        ({"algorithm": {"hold": [4, 2]}}, "hold"),
        ({"algorithm": {"name": "a2c", "policy_warmup": 1000}}, "policy_warmup"),
        ({"pretraining": {"decisions": 1000}}, "pretraining.decisions"),
        ({"pretraining": {"hold": [5, 2]}}, "hold"),
    ],
)
def test_training_configs_refuse_options_their_algorithm_lacks(tmp_path, changes, named):
    import yaml

    from hwround.config import ConfigError
    from hwround.training.run import load_train_config

    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump({"name": "c", **changes}))
    with pytest.raises(ConfigError, match=named):
        load_train_config(path)


def test_the_shipped_from_scratch_config_loads():
    from hwround.training.run import load_train_config

    cfg = load_train_config("scratch_da3c")
    assert cfg.algorithm.aux_coef > 0 and cfg.task.auxiliary_targets.enabled
    assert cfg.init_from is None and cfg.imitation.teacher is None and cfg.algorithm.anchor_coef == 0


# ---------------------------------------------------------------------------------------------- pre-training


def _pretraining_model_and_env(**task):
    from hwround.config.schema import PretrainingConfig
    from hwround.training.algorithms import build_model
    from hwround.training.run import load_train_config

    cfg = load_train_config("scratch_da3c")
    env = make_env(level="low", **task)
    return build_model(cfg), env, PretrainingConfig(decisions=240, steps=40, batch_size=16, seed=0)


def test_pretraining_fits_features_and_critic_and_leaves_the_policy_head_alone():
    from hwround.training.pretraining import collect_experience, pretrain

    model, env, cfg = _pretraining_model_and_env(auxiliary_targets={"enabled": True})
    experience = collect_experience(env, cfg, gamma=0.99, progress=False)
    assert len(experience) == 240 and experience.targets.shape == (240, len(TARGETS))
    # Uniform random output states, held: each of the three is in the vector's one-hot of the last action.
    assert set(np.argmax(experience.vector[:, 3:6], axis=1)) == {0, 1, 2}
    policy = model.policy
    head = {k: v.clone() for k, v in policy.state_dict().items() if k.startswith("action_net.")}
    critic = policy.value_net.weight.clone()
    metrics = pretrain(policy, experience, cfg, vf_coef=0.5, progress=False)
    for key, value in head.items():
        torch.testing.assert_close(policy.state_dict()[key], value, rtol=0, atol=0)
    assert not torch.equal(policy.value_net.weight, critic)
    assert set(metrics["r2_after"]) == {*TARGETS, "value"}
    # The distance to the yield line is plain in the path layer: a few steps already predict it better.
    assert metrics["r2_after"]["stop_line_distance"] > metrics["r2_before"]["stop_line_distance"]


def test_sb3s_policies_pretrain_through_a_temporary_auxiliary_head(tmp_path):
    import yaml

    from hwround.config.schema import PretrainingConfig
    from hwround.training.algorithms import build_model
    from hwround.training.pretraining import collect_experience, pretrain
    from hwround.training.run import load_train_config

    path = tmp_path / "a2c.yaml"
    config = {
        "name": "a2c",
        "algorithm": {"name": "a2c", "learners": 1, "hold": [1, 8]},
        "task": {"auxiliary_targets": {"enabled": True}},
        "pretraining": {"decisions": 240, "steps": 40, "batch_size": 16},
    }
    path.write_text(yaml.safe_dump(config))
    policy = build_model(load_train_config(path)).policy
    assert not hasattr(policy, "predict_auxiliary")
    experience = collect_experience(
        make_env(level="low", auxiliary_targets={"enabled": True}),
        PretrainingConfig(decisions=240, steps=40, batch_size=16, seed=0),
        gamma=0.99,
        progress=False,
    )
    names = [name for name, _ in policy.named_parameters()]
    head = {k: v.clone() for k, v in policy.state_dict().items() if k.startswith("action_net.")}
    metrics = pretrain(
        policy, experience, PretrainingConfig(decisions=240, steps=40, batch_size=16, seed=0), 0.5, progress=False
    )
    assert [name for name, _ in policy.named_parameters()] == names  # the temporary head is not kept
    for key, value in head.items():
        torch.testing.assert_close(policy.state_dict()[key], value, rtol=0, atol=0)
    assert metrics["r2_after"]["stop_line_distance"] > metrics["r2_before"]["stop_line_distance"]


def test_pretraining_needs_the_env_to_give_targets():
    from hwround.training.pretraining import collect_experience

    _, env, cfg = _pretraining_model_and_env()
    with pytest.raises(ValueError, match=r"task.auxiliary_targets.enabled"):
        collect_experience(env, cfg, gamma=0.99, progress=False)


# ---------------------------------------------------------------------------------------------- slim models


def test_a_slim_model_predicts_as_the_full_one_and_learns_on(tmp_path):
    from sb3_dA3C.common.model_file import ModelFileError, is_slim, write_slim_model

    model = DA3C("MlpPolicy", "CartPole-v1", n_workers=1, seed=0, anchor_coef=0.5)
    model.set_anchor()
    model.save(tmp_path / "full.zip")
    write_slim_model(tmp_path / "full.zip", tmp_path / "slim.zip")
    assert is_slim(tmp_path / "slim.zip") and not is_slim(tmp_path / "full.zip")
    assert (tmp_path / "slim.zip").stat().st_size < (tmp_path / "full.zip").stat().st_size / 2
    full, slim = DA3C.load(tmp_path / "full.zip"), DA3C.load(tmp_path / "slim.zip", env="CartPole-v1")
    obs = np.random.default_rng(0).normal(size=(16, 4)).astype(np.float32)
    np.testing.assert_array_equal(full.predict(obs, deterministic=True)[0], slim.predict(obs, deterministic=True)[0])
    assert full.anchor_set and not slim.anchor_set  # the slim file has no anchor copy: learn() takes the policy
    slim.learn(300)
    assert slim.anchor_set and slim.num_timesteps >= 300
    from stable_baselines3 import PPO

    PPO("MlpPolicy", "CartPole-v1", n_steps=64).save(tmp_path / "ppo.zip")
    with pytest.raises(ModelFileError, match="PPO"):
        write_slim_model(tmp_path / "ppo.zip", tmp_path / "ppo_slim.zip")


def test_shipped_models_are_slim():
    from hwround.config.shipped import model_dirs
    from sb3_dA3C.common.model_file import inspect_model_file, is_slim

    models = sorted(p for d in model_dirs() for p in d.glob("*.zip"))
    assert {"train_da3c_scratch", "passives_learned"} <= {p.stem for p in models}
    for path in models:
        if inspect_model_file(path).algorithm in ("DA3C", "A3C"):
            assert is_slim(path) and path.stat().st_size <= 4_000_000, path
