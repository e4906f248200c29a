# The paper's agent: D-A3C on the training roundabout, aggressiveness U[0, 1] for the active and the passives,
# every traffic level mixed (low / medium / high, at most 4 / 6 / 8 passives). Train it again with
#   hwround train --config da3c_train
name: da3c_train
description: D-A3C on train (the shipped agent of Table 1)
algorithm:
  name: da3c
  learners: 2            # one per core of the 2-core machines this project trains on
  learning_rate: 1.0e-4
  gamma: 0.99
  ent_coef: 0.01
  vf_coef: 0.5
  max_grad_norm: 0.5
network:
  heads: []              # linear policy and value heads on the shared features (A3C's network)
task:
  scenario: train
level_mix: [low, medium, high]
frames: 1000000
seed: 0
checkpoint_every: 25000
evaluation:
  every: 50000
  episodes: 100
  levels: [medium]
