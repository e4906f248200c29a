"""Returns, advantages and losses of a hand-made 3-step episode against hand-computed values."""

import numpy as np
import pytest
import torch

from sb3_dA3C.common.losses import actor_critic_loss, discounted_returns, lambda_returns


def test_returns_terminated_and_bootstrapped():
    r = np.array([1.0, 0.0, 2.0])
    # gamma 0.5, terminated: R2 = 2, R1 = 0 + 0.5 * 2 = 1, R0 = 1 + 0.5 * 1 = 1.5
    np.testing.assert_allclose(discounted_returns(r, 0.5, 0.0), [1.5, 1.0, 2.0])
    # truncated, V(s_3) = 4: R2 = 2 + 0.5 * 4 = 4, R1 = 2, R0 = 2
    np.testing.assert_allclose(discounted_returns(r, 0.5, 4.0), [2.0, 2.0, 4.0])


def test_loss_hand_values():
    returns = torch.tensor([1.5, 1.0, 2.0])
    values = torch.tensor([1.0, 1.5, 1.0], requires_grad=True)
    log_probs = torch.log(torch.tensor([0.5, 0.25, 0.5])).requires_grad_()
    entropy = torch.tensor([0.6, 0.6, 0.9])
    loss, parts = actor_critic_loss(log_probs, values, entropy, returns, vf_coef=0.5, ent_coef=0.01)
    # A = [0.5, -0.5, 1.0]
    # policy = -mean(log p * A) = -(ln .5 * .5 + ln .25 * -.5 + ln .5 * 1) / 3
    policy = -(np.log(0.5) * 0.5 + np.log(0.25) * -0.5 + np.log(0.5) * 1.0) / 3
    value = (0.25 + 0.25 + 1.0) / 3
    assert parts["policy_loss"] == pytest.approx(policy)
    assert parts["value_loss"] == pytest.approx(value)
    assert parts["entropy_loss"] == pytest.approx(-0.7)
    assert float(loss) == pytest.approx(policy + 0.5 * value - 0.01 * 0.7)
    loss.backward()
    # d loss / d V_t = vf_coef * 2 * (V_t - R_t) / T ; the policy term does not reach the critic.
    np.testing.assert_allclose(
        values.grad.numpy(), 0.5 * 2 * (values.detach().numpy() - returns.numpy()) / 3, rtol=1e-6
    )


def test_lambda_returns_hand_values():
    r = np.array([1.0, 0.0, 2.0])
    v = np.array([0.5, 1.0, 1.5])
    # gamma 0.5, lambda 0.5, terminated: deltas 1 + 0.5 * 1 - 0.5 = 1.0, 0 + 0.5 * 1.5 - 1 = -0.25, 2 - 1.5 = 0.5
    # A2 = 0.5, A1 = -0.25 + 0.25 * 0.5 = -0.125, A0 = 1.0 + 0.25 * -0.125 = 0.96875; R = A + V
    np.testing.assert_allclose(lambda_returns(r, v, 0.5, 0.5, 0.0), [1.46875, 0.875, 2.0])
    # lambda 1 is the discounted return, whatever the critic says
    np.testing.assert_allclose(lambda_returns(r, v, 0.5, 1.0, 4.0), discounted_returns(r, 0.5, 4.0))
    # lambda 0 is the one-step TD target r + gamma V(s')
    np.testing.assert_allclose(lambda_returns(r, v, 0.5, 0.0, 0.0), [1.5, 0.75, 2.0])


def test_categorical_kl_hand_values():
    from sb3_dA3C.common.losses import categorical_kl

    p0 = torch.log(torch.tensor([[0.5, 0.5, 0.0 + 1e-12], [1 / 3, 1 / 3, 1 / 3]]))
    p = torch.log(torch.tensor([[0.25, 0.75, 1e-12], [1 / 3, 1 / 3, 1 / 3]]))
    kl = categorical_kl(p0, p)
    # 0.5 ln(0.5/0.25) + 0.5 ln(0.5/0.75) = 0.5 ln 2 + 0.5 ln(2/3); identical rows: 0
    assert float(kl[0]) == pytest.approx(0.5 * np.log(2) + 0.5 * np.log(2 / 3), abs=1e-6)
    assert float(kl[1]) == pytest.approx(0.0, abs=1e-7)


def test_loss_with_anchor_adds_its_weighted_kl():
    returns = torch.tensor([1.0, 0.0])
    values = torch.tensor([0.5, 0.5])
    log_probs = torch.log(torch.tensor([0.5, 0.5]))
    entropy = torch.tensor([0.7, 0.7])
    plain, _ = actor_critic_loss(log_probs, values, entropy, returns, vf_coef=0.5, ent_coef=0.01)
    kl = torch.tensor([0.2, 0.4])
    anchored, parts = actor_critic_loss(log_probs, values, entropy, returns, 0.5, 0.01, kl, anchor_coef=0.5)
    assert parts["anchor_kl"] == pytest.approx(0.3)
    assert float(anchored) == pytest.approx(float(plain) + 0.5 * 0.3)
