"""The actor-critic loss of A3C (Mnih et al. 2016, Algorithm S3), as D-A3C applies it to a whole episode.

For a segment s_0..s_{T-1} (a whole episode for D-A3C, ``n_steps`` for A3C) with rewards r_t:

    R_t = r_t + gamma * R_{t+1},   R_T = 0 if the episode terminated, V(s_T) if it was cut (truncated or
                                   the segment ended mid-episode: A3C's bootstrap)
    A_t = R_t - V(s_t)
    loss = -mean_t[ log pi(a_t | s_t) * A_t ]
           + vf_coef * mean_t[ (R_t - V(s_t))^2 ]
           - ent_coef * mean_t[ H(pi(. | s_t)) ]

The policy-gradient term uses A_t as a constant (no gradient through the critic). With ``gae_lambda`` < 1 the
targets R_t are TD(lambda) returns instead (:func:`lambda_returns`), and A_t = R_t - V(s_t) is then the
generalized advantage.

With an anchor (a frozen reference policy pi_0, for example a warm start by imitation) the loss gains

           + anchor_coef * mean_t[ KL(pi_0(. | s_t) || pi(. | s_t)) ]

on the states the learner visited: a pull back towards what pi_0 does where pi drifts from it, as the
behaviour-cloning term of DAPG (Rajeswaran et al. 2018) or the KL penalty of KL-regularised RL (Jaques et al.
2019), so that the policy gradient refines the reference policy rather than replacing it.

With temporally consistent exploration (an action sampled at step t and held for the next decisions), the
policy-gradient and entropy means run over the sampled steps only (m_t = 1 where a_t was sampled, 0 where it
was held): the policy is then a semi-MDP's, whose option lengths do not depend on theta,

           -sum_t m_t log pi(a_t | s_t) A_t / sum_t m_t  -  ent_coef * sum_t m_t H(pi(. | s_t)) / sum_t m_t

and R_t still sums every step's reward. With auxiliary targets y_t (simulator quantities a head W_aux on the
shared features phi predicts; UNREAL, Jaderberg et al. 2017) the loss gains

           + aux_coef * mean_t || W_aux phi(s_t) - y_t ||^2

over the steps that have targets: a training signal for the features only, never for the action.

A critic warm-up multiplies the policy-gradient and entropy terms by 0 for the first frames of a run: the
critic and the auxiliary head shape the shared features while the policy keeps its initial output.
"""

from __future__ import annotations

import numpy as np
import torch


def discounted_returns(rewards: np.ndarray, gamma: float, bootstrap: float) -> np.ndarray:
    """R_t = r_t + gamma * R_{t+1} with R_T = ``bootstrap`` (0 on termination, V(s_T) otherwise)."""
    returns = np.empty(len(rewards), dtype=np.float64)
    running = bootstrap
    for t in range(len(rewards) - 1, -1, -1):
        running = rewards[t] + gamma * running
        returns[t] = running
    return returns


def lambda_returns(rewards: np.ndarray, values: np.ndarray, gamma: float, lam: float, bootstrap: float) -> np.ndarray:
    """The TD(lambda) targets R^lambda_t = A_t + V(s_t), with A_t the generalized advantage (Schulman et al. 2016):

        delta_t = r_t + gamma * V(s_{t+1}) - V(s_t),   V(s_T) = ``bootstrap`` (0 on termination)
        A_t     = delta_t + gamma * lambda * A_{t+1},  A_T = 0

    lambda = 1 gives the discounted returns above (A3C's, the paper's); smaller lambdas lean on the critic:
    less variance, more bias.
    """
    advantages = np.empty(len(rewards), dtype=np.float64)
    running = 0.0
    next_value = bootstrap
    for t in range(len(rewards) - 1, -1, -1):
        delta = rewards[t] + gamma * next_value - values[t]
        running = delta + gamma * lam * running
        advantages[t] = running
        next_value = values[t]
    return advantages + values


def categorical_kl(reference_log_probs: torch.Tensor, log_probs: torch.Tensor) -> torch.Tensor:
    """KL(p_0 || p) = sum_a p_0(a) * (log p_0(a) - log p(a)) per row, from the log-probabilities of every action
    (rows: states; columns: actions)."""
    return (reference_log_probs.exp() * (reference_log_probs - log_probs)).sum(dim=-1)


def actor_critic_loss(
    log_probs: torch.Tensor,
    values: torch.Tensor,
    entropy: torch.Tensor,
    returns: torch.Tensor,
    vf_coef: float,
    ent_coef: float,
    anchor_kl: torch.Tensor | None = None,
    anchor_coef: float = 0.0,
    sampled: torch.Tensor | None = None,
    aux: tuple[torch.Tensor, torch.Tensor] | None = None,
    aux_coef: float = 0.0,
    policy_coef: float = 1.0,
) -> tuple[torch.Tensor, dict[str, float]]:
    """The loss above and its parts (policy, value, entropy, and the anchor's KL and the auxiliary error when
    given), for logging.

    ``anchor_kl`` holds KL(pi_0(. | s_t) || pi(. | s_t)) per step (:func:`categorical_kl`); ``sampled`` the
    mask m_t (None: every action was sampled); ``aux`` the auxiliary head's predictions and their targets.
    ``policy_coef`` scales the policy-gradient and entropy terms: 0 while the critic warms up (the policy
    does not move), 1 otherwise.
    """
    advantages = returns - values
    value_loss = advantages.pow(2).mean()
    if sampled is None:
        policy_loss = -(log_probs * advantages.detach()).mean()
        entropy_mean = entropy.mean()
    else:
        count = sampled.sum().clamp(min=1.0)  # an A3C segment may hold one action throughout
        policy_loss = -(sampled * log_probs * advantages.detach()).sum() / count
        entropy_mean = (sampled * entropy).sum() / count
    loss = policy_coef * (policy_loss - ent_coef * entropy_mean) + vf_coef * value_loss
    parts = {
        "policy_loss": float(policy_loss.detach()),
        "value_loss": float(value_loss.detach()),
        "entropy_loss": float(-entropy_mean.detach()),
    }
    if anchor_kl is not None:
        kl_mean = anchor_kl.mean()
        loss = loss + anchor_coef * kl_mean
        parts["anchor_kl"] = float(kl_mean.detach())
    if aux is not None:
        predicted, targets = aux
        aux_loss = auxiliary_loss(predicted, targets)
        loss = loss + aux_coef * aux_loss
        parts["aux_loss"] = float(aux_loss.detach())
    return loss, parts


def auxiliary_loss(predicted: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
    """mean_t || y_hat_t - y_t ||^2: squared errors summed over the targets, averaged over the steps."""
    return (predicted - targets).pow(2).sum(dim=-1).mean()
