# The algorithm comparison (python -m studies.algorithm_comparison): A3C (learners update every 5 decisions, Mnih et al. 2016's t_max)
# from scratch on train at high traffic (at most 8 passives) as the paper, aggressiveness U[0, 1] for the active
# and the passives, the paper's reward and network. Every compare_* config shares the budget, the learners, the
# network and the common hyperparameters (the schema's defaults: learning rate 1e-4, gamma 0.99, entropy 0.01,
# value 0.5, clipping 0.5); only what is the algorithm's own differs. One seed again:
#   hwround train --config studies/algorithm_comparison/configs/compare_a3c.yaml --seed 0 --out runs/algorithm_comparison
name: compare_a3c
description: "algorithm comparison: A3C (learners update every 5 decisions, Mnih et al. 2016's t_max)"
algorithm:
  name: a3c
  learners: 2            # learner processes (da3c, a3c) or envs stepped together (a2c, ppo): one per core
  learning_rate: 1.0e-4
  gamma: 0.99
  ent_coef: 0.01
  vf_coef: 0.5
  max_grad_norm: 0.5
  n_steps: 5            # A3C's paper (t_max = 5)
network:
  heads: []              # linear policy and value heads on the shared features (A3C's network)
task:
  scenario: train
  level: high
level_mix: [high]
frames: 80000
seed: 0
checkpoint_every: 10000
evaluation:
  every: 80000          # once, at the end: the curves come from the training episodes (episodes.csv)
  episodes: 20           # best.zip and the run card only: the comparison evaluates by the protocol after the run
  levels: [high]
