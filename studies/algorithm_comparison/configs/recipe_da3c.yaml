# The algorithm comparison with the from-scratch recipe (python -m studies.algorithm_comparison --configs recipe):
# every recipe_* config shares the budget, the learners, the network, the task (train, levels mixed), the
# evaluations and every option of scratch_da3c that its algorithm can take: feature pre-training (24,000
# decisions of the untrained agent, 5,000 steps; SB3's policies through a temporary auxiliary head), held
# exploration [1, 8] (SB3's through the env: sb3_dA3C.common.held), GAE 0.95, learning rate 3e-4, entropy 0.01.
# Only sb3_dA3C's learners keep the auxiliary loss during RL (SB3's policies have no auxiliary head).
# One seed again:
#   hwround train --config studies/algorithm_comparison/configs/recipe_da3c.yaml --seed 0 --out runs/algorithm_comparison_recipe
name: recipe_da3c
description: "algorithm comparison with the from-scratch recipe: D-A3C (2 learners, one update per episode)"
algorithm:
  name: da3c
  learners: 2
  learning_rate: 3.0e-4
  gamma: 0.99
  gae_lambda: 0.95
  ent_coef: 0.01
  vf_coef: 0.5
  max_grad_norm: 0.5
  hold: [1, 8]
  aux_coef: 1.0
network:
  heads: []
task:
  scenario: train
  auxiliary_targets:
    enabled: true
pretraining:
  decisions: 24000
  hold: [1, 8]
  steps: 5000
level_mix: [low, medium, high]
frames: 500000
seed: 0
checkpoint_every: 25000
evaluation:
  every: 100000
  episodes: 50
  levels: [medium]
